//! `rotorvib.StateSpace`: a plant `ẋ = Ax + Bu`, `y = Cx + Du` with named channels, its
//! frequency response through the kernel of `rotorvib frf`, its poles and python-control's
//! interconnections.

use crate::convert::{mat_from_py, mat_to_py};
use crate::errors;
use faer::Mat;
use numpy::ndarray::{Array1, Array3};
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayLike1};
use pyo3::prelude::*;
use rotorvib_ss::{
    Channel, FeedbackSign, FrequencyResponse, FrfOptions, FrfPath, Parallelism, Quantity,
    StateSpace,
};

/// A continuous-time plant ẋ = Ax + Bu, y = Cx + Du (SI units; ω in rad/s) whose every input
/// and output is a named channel.
#[pyclass(name = "StateSpace", module = "rotorvib", frozen)]
#[derive(Debug, Clone)]
pub struct PyStateSpace {
    pub(crate) sys: StateSpace,
}

/// One channel description from Python: `"name"` or `("name", "quantity")`.
fn channel(item: &Bound<'_, PyAny>, kind: &str) -> PyResult<Channel> {
    if let Ok(name) = item.extract::<String>() {
        return Ok(Channel::new(name, Quantity::Signal));
    }
    let (name, q): (String, String) = item.extract().map_err(|_| {
        errors::plain(
            "StateSpaceError",
            format!("{kind} channel {item}: give a name or a (name, quantity) pair"),
        )
    })?;
    let quantity = Quantity::parse(&q).ok_or_else(|| {
        errors::plain(
            "StateSpaceError",
            format!(
                "{kind} channel '{name}': '{q}' is not a quantity (force, moment, displacement, velocity, acceleration, rotation, angular_velocity, angular_acceleration, signal)"
            ),
        )
    })?;
    Ok(Channel::new(name, quantity))
}

fn channels(
    list: Option<&Bound<'_, PyAny>>,
    n: usize,
    prefix: &str,
    kind: &str,
) -> PyResult<Vec<Channel>> {
    match list {
        None => Ok(Channel::numbered(prefix, n, Quantity::Signal)),
        Some(l) => l
            .try_iter()?
            .map(|item| channel(&item?, kind))
            .collect::<PyResult<Vec<_>>>(),
    }
}

/// The kernel choice of `rotorvib frf --path`.
fn frf_options(path: &str) -> PyResult<FrfOptions> {
    if path == "auto" {
        return Ok(FrfOptions::auto());
    }
    FrfPath::parse(path).map(FrfOptions::forced).ok_or_else(|| {
        errors::plain(
            "StateSpaceError",
            format!(
                "path '{path}' is not one of auto, modal, eigen, block-diagonal, hessenberg, dense-lu"
            ),
        )
    })
}

impl PyStateSpace {
    pub(crate) fn wrap(sys: StateSpace) -> Self {
        PyStateSpace { sys }
    }
}

/// `other` as a state space: a `StateSpace`, or a gain (a number or a 2-D array) as a static
/// system of the shape `rows × cols` when it is a number.
fn as_system(other: &Bound<'_, PyAny>, rows: usize, cols: usize) -> PyResult<StateSpace> {
    if let Ok(s) = other.cast::<PyStateSpace>() {
        return Ok(s.get().sys.clone());
    }
    let k = if let Ok(g) = other.extract::<f64>() {
        Mat::from_fn(rows, cols, |i, j| if i == j { g } else { 0.0 })
    } else {
        mat_from_py(other, "K")?
    };
    rotorvib_ss::static_gain(k).map_err(|e| errors::ss(&e))
}

#[pymethods]
impl PyStateSpace {
    /// StateSpace(A, B, C, D=None, inputs=None, outputs=None)
    ///
    /// A (n×n), B (n×m), C (p×n), D (p×m, zero when None): real arrays. `inputs` and `outputs`
    /// name the channels: strings, or (name, quantity) pairs with a quantity among force,
    /// moment, displacement, velocity, acceleration, rotation, angular_velocity,
    /// angular_acceleration, signal (the default; `u1…um`, `y1…yp` when None).
    ///
    /// Raises StateSpaceError for a wrong shape (naming the matrix), a NaN or infinite entry
    /// (naming the matrix, row and column, 1-based) or a bad channel list.
    #[new]
    #[pyo3(signature = (a, b, c, d=None, inputs=None, outputs=None))]
    fn new(
        a: &Bound<'_, PyAny>,
        b: &Bound<'_, PyAny>,
        c: &Bound<'_, PyAny>,
        d: Option<&Bound<'_, PyAny>>,
        inputs: Option<&Bound<'_, PyAny>>,
        outputs: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let a = mat_from_py(a, "A")?;
        let b = mat_from_py(b, "B")?;
        let c = mat_from_py(c, "C")?;
        let d = match d {
            Some(d) if !d.is_none() => mat_from_py(d, "D")?,
            _ => Mat::zeros(c.nrows(), b.ncols()),
        };
        let sys = StateSpace::unnamed(a, b, c, d).map_err(|e| errors::ss(&e))?;
        let ins = channels(inputs, sys.n_inputs(), "u", "input")?;
        let outs = channels(outputs, sys.n_outputs(), "y", "output")?;
        let sys = sys.with_channels(ins, outs).map_err(|e| errors::ss(&e))?;
        Ok(PyStateSpace { sys })
    }

    /// The state matrix A (n×n), a copy.
    #[getter(A)]
    fn a<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        mat_to_py(py, self.sys.a())
    }
    /// The input matrix B (n×m), a copy.
    #[getter(B)]
    fn b<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        mat_to_py(py, self.sys.b())
    }
    /// The output matrix C (p×n), a copy.
    #[getter(C)]
    fn c<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        mat_to_py(py, self.sys.c())
    }
    /// The feedthrough matrix D (p×m), a copy.
    #[getter(D)]
    fn d<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        mat_to_py(py, self.sys.d())
    }
    /// Number of states n.
    #[getter]
    fn nstates(&self) -> usize {
        self.sys.n_states()
    }
    /// Number of inputs m.
    #[getter]
    fn ninputs(&self) -> usize {
        self.sys.n_inputs()
    }
    /// Number of outputs p.
    #[getter]
    fn noutputs(&self) -> usize {
        self.sys.n_outputs()
    }
    /// Input channel names, in order.
    #[getter]
    fn inputs(&self) -> Vec<String> {
        self.sys.inputs().iter().map(|c| c.name.clone()).collect()
    }
    /// Output channel names, in order.
    #[getter]
    fn outputs(&self) -> Vec<String> {
        self.sys.outputs().iter().map(|c| c.name.clone()).collect()
    }
    /// Input channel quantities (force, moment, ..., signal), in order.
    #[getter]
    fn input_quantities(&self) -> Vec<&'static str> {
        self.sys
            .inputs()
            .iter()
            .map(|c| c.quantity.name())
            .collect()
    }
    /// Output channel quantities (displacement, acceleration, ..., signal), in order.
    #[getter]
    fn output_quantities(&self) -> Vec<&'static str> {
        self.sys
            .outputs()
            .iter()
            .map(|c| c.quantity.name())
            .collect()
    }

    /// frequency_response(omega, path="auto")
    ///
    /// G(jω) = C(jωI − A)⁻¹B + D at every ω of `omega` (rad/s, finite, ≥ 0): a complex128
    /// array of shape (len(omega), p, m), entry [k, i, j] from input j to output i at omega[k].
    /// Computed by the same prepared kernel as `rotorvib frf` (`path` as its --path), on all
    /// cores, the GIL released; the numbers equal the CLI's to the last bit.
    ///
    /// Raises FrequencyError for a frequency on a pole (within 1e-10 relative) or not finite.
    #[pyo3(signature = (omega, path="auto"))]
    fn frequency_response<'py>(
        &self,
        py: Python<'py>,
        omega: PyArrayLike1<'py, f64, AllowTypeChange>,
        path: &str,
    ) -> PyResult<Bound<'py, PyArray3<num_complex::Complex64>>> {
        let omegas: Vec<f64> = omega.as_array().to_vec();
        if omegas.is_empty() {
            return Err(errors::plain(
                "FrequencyError",
                "frequency_response: omega is empty",
            ));
        }
        let opts = frf_options(path)?;
        let sys = &self.sys;
        let grid = py
            .detach(|| {
                let frf = FrequencyResponse::prepare(sys, &opts.with_band(&omegas))?;
                frf.sweep(&omegas, Parallelism::Rayon)
            })
            .map_err(|e| errors::ss(&e))?;
        let shape = (omegas.len(), grid.n_outputs(), grid.n_inputs());
        let data = grid.as_slice().to_vec();
        let arr = Array3::from_shape_vec(shape, data)
            .map_err(|e| errors::plain("StateSpaceError", e.to_string()))?;
        Ok(arr.into_pyarray(py))
    }

    /// The poles, eigenvalues of A (rad/s, complex), as a complex128 array of length n.
    fn poles<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<Bound<'py, PyArray1<num_complex::Complex64>>> {
        let sys = &self.sys;
        let p = py
            .detach(|| rotorvib_ss::poles(sys))
            .map_err(|e| errors::ss(&e))?;
        Ok(Array1::from_vec(p).into_pyarray(py))
    }

    /// feedback(other=1, sign=-1)
    ///
    /// python-control's feedback: u = r + sign·y₂, y₂ = other(y), output y; `other` a
    /// StateSpace with p inputs and m outputs, or a gain (a number: that gain on every
    /// channel; an m×p array). Keeps this system's channels.
    ///
    /// Raises StateSpaceError when the shapes do not fit, FrequencyError when I − sign·D₂D₁ is
    /// singular (an ill-posed loop).
    #[pyo3(signature = (other=None, sign=-1))]
    fn feedback(
        &self,
        py: Python<'_>,
        other: Option<&Bound<'_, PyAny>>,
        sign: i32,
    ) -> PyResult<Self> {
        let sign = match sign {
            -1 => FeedbackSign::Negative,
            1 => FeedbackSign::Positive,
            s => {
                return Err(errors::plain(
                    "StateSpaceError",
                    format!("feedback: sign must be -1 or 1, got {s}"),
                ));
            }
        };
        let (m, p) = (self.sys.n_inputs(), self.sys.n_outputs());
        let k = match other {
            Some(o) if !o.is_none() => as_system(o, m, p)?,
            _ => as_system(&1.0f64.into_pyobject(py)?.into_any(), m, p)?,
        };
        rotorvib_ss::feedback(&self.sys, &k, sign)
            .map(Self::wrap)
            .map_err(|e| errors::ss(&e))
    }

    /// append(other): the block-diagonal system, states, inputs and outputs of this one then
    /// `other` (channel names must differ).
    fn append(&self, other: &PyStateSpace) -> PyResult<Self> {
        rotorvib_ss::append(&self.sys, &other.sys)
            .map(Self::wrap)
            .map_err(|e| errors::ss(&e))
    }

    /// series(other): y = G_other G_self u, this system's outputs driving `other`'s inputs in
    /// order (python-control's `series(self, other)`, i.e. `other * self`). Inputs of this
    /// system, outputs of `other`.
    fn series(&self, other: &PyStateSpace) -> PyResult<Self> {
        rotorvib_ss::series(&self.sys, &other.sys)
            .map(Self::wrap)
            .map_err(|e| errors::ss(&e))
    }

    /// select(outputs, inputs): the subsystem of the named channels, in the order given.
    fn select(&self, outputs: Vec<String>, inputs: Vec<String>) -> PyResult<Self> {
        let o: Vec<&str> = outputs.iter().map(String::as_str).collect();
        let i: Vec<&str> = inputs.iter().map(String::as_str).collect();
        self.sys
            .select(&o, &i)
            .map(Self::wrap)
            .map_err(|e| errors::ss(&e))
    }

    /// to_control() -> control.StateSpace
    ///
    /// The same system as a python-control StateSpace (continuous time), with the channel
    /// names as its input and output labels. Needs python-control (`pip install control`).
    fn to_control<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let control = py.import("control").map_err(|e| {
            errors::plain(
                "StateSpaceError",
                format!("to_control needs python-control (pip install control): {e}"),
            )
        })?;
        let kw = pyo3::types::PyDict::new(py);
        kw.set_item("inputs", self.inputs())?;
        kw.set_item("outputs", self.outputs())?;
        control.call_method(
            "ss",
            (
                mat_to_py(py, self.sys.a()),
                mat_to_py(py, self.sys.b()),
                mat_to_py(py, self.sys.c()),
                mat_to_py(py, self.sys.d()),
            ),
            Some(&kw),
        )
    }

    /// StateSpace.from_control(sys) -> StateSpace
    ///
    /// A continuous-time python-control StateSpace (anything with A, B, C, D and, optionally,
    /// input_labels and output_labels) as a rotorvib StateSpace; its labels become the channel
    /// names. Raises StateSpaceError for a discrete-time system.
    #[staticmethod]
    fn from_control(sys: &Bound<'_, PyAny>) -> PyResult<Self> {
        if let Ok(dt) = sys.getattr("dt") {
            let continuous = dt.is_none() || dt.extract::<f64>().is_ok_and(|v| v == 0.0);
            if !continuous {
                return Err(errors::plain(
                    "StateSpaceError",
                    format!(
                        "from_control: the system is discrete-time (dt = {dt}); rotorvib plants are continuous"
                    ),
                ));
            }
        }
        let a = mat_from_py(&sys.getattr("A")?, "A")?;
        let b = mat_from_py(&sys.getattr("B")?, "B")?;
        let c = mat_from_py(&sys.getattr("C")?, "C")?;
        let d = mat_from_py(&sys.getattr("D")?, "D")?;
        let base = StateSpace::unnamed(a, b, c, d).map_err(|e| errors::ss(&e))?;
        let labels = |attr: &str| -> PyResult<Option<Bound<'_, PyAny>>> {
            match sys.getattr(attr) {
                Ok(v) if !v.is_none() => Ok(Some(v)),
                _ => Ok(None),
            }
        };
        let ins = channels(
            labels("input_labels")?.as_ref(),
            base.n_inputs(),
            "u",
            "input",
        )?;
        let outs = channels(
            labels("output_labels")?.as_ref(),
            base.n_outputs(),
            "y",
            "output",
        )?;
        let sys = base.with_channels(ins, outs).map_err(|e| errors::ss(&e))?;
        Ok(Self::wrap(sys))
    }

    fn __repr__(&self) -> String {
        format!(
            "StateSpace({} states, {} inputs, {} outputs)",
            self.sys.n_states(),
            self.sys.n_inputs(),
            self.sys.n_outputs()
        )
    }
}
