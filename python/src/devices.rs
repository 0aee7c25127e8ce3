//! Devices and the performance index from Python: a preset built by name from the registry
//! that the scenario validator reads, its dynamic stiffness K(ω), and J, J₀ and PI for given
//! phasors.

use crate::convert::{cmat_to_py, cvec_from_py, vec_from_py};
use crate::errors;
use faer::{Mat, c64};
use numpy::ndarray::Array3;
use numpy::{AllowTypeChange, IntoPyArray, PyArrayLike2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rotorvib_devices::{
    BuiltPreset, CushionConfig, Device, PresetDescriptor, PresetInput, Role, TerminalAxis,
    find_preset,
};
use rotorvib_objective::{ParameterCost, ParameterWeights, PerformanceIndex, SensorWeights};

fn role_name(r: Role) -> &'static str {
    match r {
        Role::Treatment => "treatment",
        Role::Fixture => "fixture",
    }
}

fn descriptor_to_py<'py>(py: Python<'py>, p: &PresetDescriptor) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("name", p.name)?;
    d.set_item("summary", p.summary)?;
    d.set_item("role", p.role.name())?;
    d.set_item("terminals", p.terminals.to_vec())?;
    d.set_item("periodic", p.periodic)?;
    let params = PyList::empty(py);
    for q in p.parameters {
        let e = PyDict::new(py);
        e.set_item("name", q.name)?;
        e.set_item("unit", q.unit)?;
        e.set_item("min", q.bounds.min)?;
        e.set_item("max", q.bounds.max)?;
        e.set_item("lower_open", q.bounds.lower_open)?;
        e.set_item(
            "default",
            match q.presence {
                rotorvib_devices::Presence::Default(v) => Some(v),
                _ => None,
            },
        )?;
        e.set_item(
            "required",
            matches!(q.presence, rotorvib_devices::Presence::Required),
        )?;
        e.set_item("tunable", q.tunable)?;
        params.append(e)?;
    }
    d.set_item("parameters", params)?;
    Ok(d)
}

/// presets() -> list of dict
///
/// Every device preset a scenario may name (`preset = "…"`), the occupants included: name,
/// summary, role, terminals in documented order, whether it is periodic, and its parameters
/// (name with the unit in it, SI unit, bounds, default, required, tunable).
#[pyfunction]
pub fn presets(py: Python<'_>) -> PyResult<Bound<'_, PyList>> {
    let list = PyList::empty(py);
    for p in rotorvib_human::all_presets() {
        list.append(descriptor_to_py(py, &p)?)?;
    }
    Ok(list)
}

/// A device built from a preset: `rotorvib.Device(preset, params, axis="z",
/// rotor_speed_rad_s=0.0, cushion=None)`.
#[pyclass(name = "Device", module = "rotorvib")]
#[derive(Debug)]
pub struct PyDevice {
    preset: &'static str,
    built: BuiltPreset,
}

impl PyDevice {
    fn frequency(&self) -> PyResult<&dyn Device> {
        self.built.as_device().ok_or_else(|| {
            errors::plain(
                "DeviceError",
                format!(
                    "the {} preset is periodic (it couples ω to ω ± 2nΩ): it has no K(ω); scenarios evaluate it by the harmonic closure",
                    self.preset
                ),
            )
        })
    }
}

#[pymethods]
impl PyDevice {
    /// Device(preset, params, axis="z", rotor_speed_rad_s=0.0, cushion=None)
    ///
    /// `params` maps parameter names (units in the names: `beater_mass_kg`,
    /// `spring_stiffness_n_per_m`) to SI values, as a scenario's `params` table; `axis` is the
    /// terminals' direction (x, y, z or a named direction such as a strut); the rotor speed
    /// Ω (rad/s) matters for presets that rotate with the mast; `cushion` (occupant presets
    /// only) is a dict with stiffness_n_per_m, damping_n_s_per_m and top_mass_kg.
    ///
    /// Raises DeviceError for an unknown preset or parameter, a missing one or a value outside
    /// its physical range.
    #[new]
    #[pyo3(signature = (preset, params, axis="z", rotor_speed_rad_s=0.0, cushion=None))]
    fn new(
        preset: &str,
        params: &Bound<'_, PyAny>,
        axis: &str,
        rotor_speed_rad_s: f64,
        cushion: Option<std::collections::HashMap<String, f64>>,
    ) -> PyResult<Self> {
        let params: Vec<(String, f64)> = match params.cast::<PyDict>() {
            Ok(d) => d
                .iter()
                .map(|(k, v)| Ok((k.extract::<String>()?, v.extract::<f64>()?)))
                .collect::<PyResult<_>>(),
            Err(_) => params.extract(),
        }
        .map_err(|e| {
            errors::plain(
                "DeviceError",
                format!("params: give a dict of parameter names to SI values ({e})"),
            )
        })?;
        let all = rotorvib_human::all_presets();
        let Some(desc) = find_preset(&all, preset) else {
            let known: Vec<&str> = all.iter().map(|p| p.name).collect();
            return Err(errors::plain(
                "DeviceError",
                format!(
                    "no device preset named '{preset}' (known: {})",
                    known.join(", ")
                ),
            ));
        };
        if desc.name == "network" {
            return Err(errors::plain(
                "DeviceError",
                "the network preset takes its terminals, internal DOFs and elements from a scenario's [[devices]] table: load the scenario instead",
            ));
        }
        let cushion = match cushion {
            None => None,
            Some(c) => {
                let get = |k: &str| {
                    c.get(k)
                        .copied()
                        .ok_or_else(|| errors::plain("DeviceError", format!("cushion: give {k}")))
                };
                if let Some(k) = c.keys().find(|k| {
                    !["stiffness_n_per_m", "damping_n_s_per_m", "top_mass_kg"].contains(&k.as_str())
                }) {
                    return Err(errors::plain(
                        "DeviceError",
                        format!(
                            "cushion: unknown key '{k}' (known: stiffness_n_per_m, damping_n_s_per_m, top_mass_kg)"
                        ),
                    ));
                }
                Some(CushionConfig {
                    stiffness_n_per_m: get("stiffness_n_per_m")?,
                    damping_n_s_per_m: get("damping_n_s_per_m")?,
                    top_mass_kg: get("top_mass_kg")?,
                })
            }
        };
        let ax =
            TerminalAxis::parse(axis).map_err(|e| errors::plain("DeviceError", e.to_string()))?;
        let mut input = PresetInput::new(&params, &ax, rotor_speed_rad_s);
        input.cushion = cushion;
        let built = desc
            .build(&input)
            .map_err(|e| errors::plain("DeviceError", e.to_string()))?;
        Ok(PyDevice {
            preset: desc.name,
            built,
        })
    }

    /// The preset name.
    #[getter]
    fn preset(&self) -> &'static str {
        self.preset
    }

    /// Whether the device is periodic (no K(ω); see the harmonic closure).
    #[getter]
    fn periodic(&self) -> bool {
        matches!(self.built, BuiltPreset::Periodic(_))
    }

    /// The terminal labels, in the preset's documented order (the rows and columns of K).
    #[getter]
    fn terminals(&self) -> PyResult<Vec<String>> {
        Ok(self
            .frequency()?
            .terminals()
            .iter()
            .map(|t| t.label.clone())
            .collect())
    }

    /// The mass the device brings, kg (counted as added mass for a treatment only).
    #[getter]
    fn added_mass_kg(&self) -> PyResult<f64> {
        Ok(self.frequency()?.added_mass_kg())
    }

    /// "treatment" or "fixture".
    #[getter]
    fn role(&self) -> PyResult<&'static str> {
        Ok(role_name(self.frequency()?.role()))
    }

    /// The parameters with their current values: [{"name", "value", "unit", "min", "max",
    /// "tunable"}], SI.
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for p in self.frequency()?.parameters() {
            let d = PyDict::new(py);
            d.set_item("name", &p.name)?;
            d.set_item("value", p.value)?;
            d.set_item("unit", p.unit)?;
            d.set_item("min", p.bounds.min)?;
            d.set_item("max", p.bounds.max)?;
            d.set_item("tunable", p.tunable)?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// set_parameter(name, value): changes one parameter (SI); raises DeviceError for an
    /// unknown name or a value outside its bounds (the device is then unchanged).
    fn set_parameter(&mut self, name: &str, value: f64) -> PyResult<()> {
        match &mut self.built {
            BuiltPreset::Frequency(d) => d
                .set_parameter(name, value)
                .map_err(|e| errors::plain("DeviceError", e.to_string())),
            BuiltPreset::Periodic(_) => Err(self
                .frequency()
                .err()
                .unwrap_or_else(|| errors::plain("DeviceError", "periodic device"))),
        }
    }

    /// dynamic_stiffness(omega)
    ///
    /// K(ω), N/m (N·m/rad on rotation terminals), the force the device needs to follow the
    /// motion y of its terminals, f_A = K y (the plant receives f = f_H − f_A). For a number
    /// ω (rad/s) a complex (n_t, n_t) array; for an array of ω, shape (len(omega), n_t, n_t).
    ///
    /// Raises DeviceError for a non-finite ω or an undamped internal resonance exactly at ω.
    fn dynamic_stiffness<'py>(
        &self,
        py: Python<'py>,
        omega: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let dev = self.frequency()?;
        let err = |e: rotorvib_devices::DeviceError| errors::plain("DeviceError", e.to_string());
        if let Ok(w) = omega.extract::<f64>() {
            let k = dev.dynamic_stiffness(w).map_err(err)?;
            return Ok(cmat_to_py(py, &k).into_any());
        }
        let ws = vec_from_py(omega, "omega", "DeviceError")?;
        let n = dev.terminals().len();
        let mut data = Vec::with_capacity(ws.len() * n * n);
        let mut k = Mat::<c64>::zeros(n, n);
        for &w in &ws {
            dev.dynamic_stiffness_into(w, k.as_mut()).map_err(err)?;
            for i in 0..n {
                for j in 0..n {
                    data.push(k[(i, j)]);
                }
            }
        }
        let arr = Array3::from_shape_vec((ws.len(), n, n), data)
            .map_err(|e| errors::plain("DeviceError", e.to_string()))?;
        Ok(arr.into_pyarray(py).into_any())
    }

    fn __repr__(&self) -> String {
        format!("Device('{}')", self.preset)
    }
}

fn objective_err(e: rotorvib_objective::ObjectiveError) -> PyErr {
    errors::plain("ObjectiveError", e.to_string())
}

/// The performance index J = Σ_c w_c y_cᴴ W y_c + gᴴ R g, J₀ of the nominal responses and
/// PI = (J/J₀ − 1)·100 %: `rotorvib.PerformanceIndex(weights, nominal, case_weights=None,
/// parameter_costs=None, labels=None)`.
#[pyclass(name = "PerformanceIndex", module = "rotorvib", frozen)]
#[derive(Debug)]
pub struct PyPerformanceIndex {
    index: PerformanceIndex,
    n: usize,
    cases: usize,
}

/// Responses as one vector per case: a 1-D array (one case) or a 2-D array (cases × sensors).
fn case_rows(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<Vec<c64>>> {
    if let Ok(a) = obj.extract::<PyArrayLike2<'_, c64, AllowTypeChange>>() {
        let v = a.as_array();
        return Ok(v.rows().into_iter().map(|r| r.to_vec()).collect());
    }
    Ok(vec![cvec_from_py(obj, what, "ObjectiveError")?])
}

#[pymethods]
impl PyPerformanceIndex {
    /// PerformanceIndex(weights, nominal, case_weights=None, parameter_costs=None, labels=None)
    ///
    /// `weights`: W, a 1-D array of sensor weights (diagonal, each ≥ 0, units that make J
    /// dimensionless, e.g. (s²/m)² for accelerations) or a Hermitian positive semidefinite 2-D
    /// array. `nominal`: the nominal plant's sensor phasors (peak, SI), a 1-D array for one
    /// load case or a 2-D array of one row per case; J₀ is formed from them. `case_weights`:
    /// w_c ≥ 0 per case (default 1 each). `parameter_costs`: a list of (name, weight,
    /// reference) giving R = diag(weight / reference²) over the parameters g passed to
    /// evaluate. `labels` name the sensors in messages.
    ///
    /// Raises ObjectiveError for a bad weight, a length mismatch, a non-finite nominal
    /// response or J₀ = 0.
    #[new]
    #[pyo3(signature = (weights, nominal, case_weights=None, parameter_costs=None, labels=None))]
    fn new(
        weights: &Bound<'_, PyAny>,
        nominal: &Bound<'_, PyAny>,
        case_weights: Option<Vec<f64>>,
        parameter_costs: Option<Vec<(String, f64, f64)>>,
        labels: Option<Vec<String>>,
    ) -> PyResult<Self> {
        let labels: Option<Vec<&str>> = labels
            .as_ref()
            .map(|l| l.iter().map(String::as_str).collect());
        let w = if let Ok(a) = weights.extract::<PyArrayLike2<'_, c64, AllowTypeChange>>() {
            let v = a.as_array();
            let m = Mat::from_fn(v.nrows(), v.ncols(), |i, j| v[[i, j]]);
            match &labels {
                Some(l) => SensorWeights::full_labelled(m, l),
                None => SensorWeights::full(m),
            }
        } else {
            let d = vec_from_py(weights, "weights", "ObjectiveError")?;
            match &labels {
                Some(l) => SensorWeights::diagonal_labelled(&d, l),
                None => SensorWeights::diagonal(&d),
            }
        }
        .map_err(objective_err)?;
        let n = w.len();
        let rows = case_rows(nominal, "nominal")?;
        let cases = rows.len();
        let case_weights = case_weights.unwrap_or_else(|| vec![1.0; cases]);
        let r = match parameter_costs {
            None => ParameterWeights::zero(0),
            Some(costs) => {
                let costs: Vec<ParameterCost> = costs
                    .into_iter()
                    .map(|(name, weight, reference)| ParameterCost {
                        name,
                        weight,
                        reference,
                    })
                    .collect();
                ParameterWeights::diagonal(&costs).map_err(objective_err)?
            }
        };
        let refs: Vec<&[c64]> = rows.iter().map(Vec::as_slice).collect();
        let index = PerformanceIndex::new(w, r, &case_weights, &refs).map_err(objective_err)?;
        Ok(PyPerformanceIndex { index, n, cases })
    }

    /// J₀, the weighted nominal objective (dimensionless).
    #[getter]
    fn j0(&self) -> f64 {
        self.index.j0()
    }

    /// Number of sensors n.
    #[getter]
    fn nsensors(&self) -> usize {
        self.n
    }

    /// Number of load cases.
    #[getter]
    fn ncases(&self) -> usize {
        self.cases
    }

    /// evaluate(responses, g=None) -> dict
    ///
    /// J, J₀ and PI for the sensor phasors `responses` (as `nominal`: 1-D for one case, 2-D
    /// one row per case) and the parameter values g (SI, in the order of parameter_costs):
    /// {"j", "j0", "sensor_part", "parameter_part", "pi_percent"}.
    #[pyo3(signature = (responses, g=None))]
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        responses: &Bound<'py, PyAny>,
        g: Option<Vec<f64>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let rows = case_rows(responses, "responses")?;
        let refs: Vec<&[c64]> = rows.iter().map(Vec::as_slice).collect();
        let v = self
            .index
            .evaluate(&refs, &g.unwrap_or_default())
            .map_err(objective_err)?;
        let d = PyDict::new(py);
        d.set_item("j", v.j)?;
        d.set_item("j0", v.j0)?;
        d.set_item("sensor_part", v.sensor_part)?;
        d.set_item("parameter_part", v.parameter_part)?;
        d.set_item("pi_percent", v.pi_percent)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "PerformanceIndex({} sensors, {} load cases, J0 = {:e})",
            self.n,
            self.cases,
            self.index.j0()
        )
    }
}
