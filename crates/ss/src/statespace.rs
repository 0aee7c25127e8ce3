//! The validated state-space plant `ẋ = Ax + Bu`, `y = Cx + Du` with named channels.

use crate::channel::{indices_of, validate_channels};
use crate::{Channel, Quantity, SsError};
use faer::Mat;

/// A continuous-time linear time-invariant plant with real matrices and named channels:
///
/// ```text
/// ẋ = A x + B u      A: n×n, B: n×m
/// y = C x + D u      C: p×n, D: p×m
/// ```
///
/// Every input and output is a [`Channel`] with a unique name and a [`Quantity`]. The
/// constructor checks shapes, finiteness and names once; everything that takes a
/// `&StateSpace` can rely on them.
///
/// ```
/// use faer::mat;
/// use rotorvib_ss::{Channel, Quantity, StateSpace};
/// // A 1-DOF oscillator (m = 1 kg, k = 4 N/m, c = 0.4 N s/m): states [x, ẋ], force in, displacement out.
/// let a = mat![[0.0, 1.0], [-4.0, -0.4]];
/// let b = mat![[0.0], [1.0]];
/// let c = mat![[1.0, 0.0]];
/// let d = mat![[0.0]];
/// let sys = StateSpace::new(
///     a, b, c, d,
///     vec![Channel::new("f", Quantity::Force)],
///     vec![Channel::new("x", Quantity::Displacement)],
/// ).unwrap();
/// assert_eq!((sys.n_states(), sys.n_inputs(), sys.n_outputs()), (2, 1, 1));
/// ```
#[derive(Debug, Clone)]
pub struct StateSpace {
    a: Mat<f64>,
    b: Mat<f64>,
    c: Mat<f64>,
    d: Mat<f64>,
    inputs: Vec<Channel>,
    outputs: Vec<Channel>,
}

fn check_shape(name: &'static str, m: &Mat<f64>, rows: usize, cols: usize) -> Result<(), SsError> {
    if m.nrows() != rows || m.ncols() != cols {
        return Err(SsError::Dimension {
            name,
            rows: m.nrows(),
            cols: m.ncols(),
            expected: format!("{rows}x{cols}"),
        });
    }
    Ok(())
}

/// Returns an error for the first non-finite entry, scanning column by column.
pub(crate) fn check_finite(name: &'static str, m: &Mat<f64>) -> Result<(), SsError> {
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            let v = m[(i, j)];
            if !v.is_finite() {
                return Err(SsError::NonFinite {
                    name,
                    row: i + 1,
                    col: j + 1,
                    value: v,
                });
            }
        }
    }
    Ok(())
}

/// `(A, B, C, D, inputs, outputs)`, as returned by [`StateSpace::into_parts`].
pub type Parts = (
    Mat<f64>,
    Mat<f64>,
    Mat<f64>,
    Mat<f64>,
    Vec<Channel>,
    Vec<Channel>,
);

impl StateSpace {
    /// Builds and validates a plant.
    ///
    /// # Errors
    /// [`SsError::Dimension`] if A is not square or B, C, D do not fit it;
    /// [`SsError::NonFinite`] for a NaN or infinite entry; [`SsError::ChannelCount`],
    /// [`SsError::DuplicateChannel`] or [`SsError::BadChannelName`] for the channel lists.
    pub fn new(
        a: Mat<f64>,
        b: Mat<f64>,
        c: Mat<f64>,
        d: Mat<f64>,
        inputs: Vec<Channel>,
        outputs: Vec<Channel>,
    ) -> Result<Self, SsError> {
        let n = a.nrows();
        if a.ncols() != n {
            return Err(SsError::Dimension {
                name: "A",
                rows: a.nrows(),
                cols: a.ncols(),
                expected: "square".into(),
            });
        }
        if b.nrows() != n {
            return Err(SsError::Dimension {
                name: "B",
                rows: b.nrows(),
                cols: b.ncols(),
                expected: format!("{n} rows (the states of A)"),
            });
        }
        let m = b.ncols();
        if c.ncols() != n {
            return Err(SsError::Dimension {
                name: "C",
                rows: c.nrows(),
                cols: c.ncols(),
                expected: format!("{n} columns (the states of A)"),
            });
        }
        let p = c.nrows();
        check_shape("D", &d, p, m)?;
        for (name, mat) in [("A", &a), ("B", &b), ("C", &c), ("D", &d)] {
            check_finite(name, mat)?;
        }
        if inputs.len() != m {
            return Err(SsError::ChannelCount {
                kind: "input",
                given: inputs.len(),
                expected: m,
            });
        }
        if outputs.len() != p {
            return Err(SsError::ChannelCount {
                kind: "output",
                given: outputs.len(),
                expected: p,
            });
        }
        validate_channels("input", &inputs)?;
        validate_channels("output", &outputs)?;
        Ok(StateSpace {
            a,
            b,
            c,
            d,
            inputs,
            outputs,
        })
    }

    /// A plant with default channel names `u1…um` (quantity [`Quantity::Signal`]) and `y1…yp`
    /// (also `Signal`), for matrices that come without names.
    ///
    /// # Errors
    /// As [`StateSpace::new`].
    pub fn unnamed(a: Mat<f64>, b: Mat<f64>, c: Mat<f64>, d: Mat<f64>) -> Result<Self, SsError> {
        let (m, p) = (b.ncols(), c.nrows());
        Self::new(
            a,
            b,
            c,
            d,
            Channel::numbered("u", m, Quantity::Signal),
            Channel::numbered("y", p, Quantity::Signal),
        )
    }

    /// The state matrix A (n×n).
    pub fn a(&self) -> &Mat<f64> {
        &self.a
    }
    /// The input matrix B (n×m).
    pub fn b(&self) -> &Mat<f64> {
        &self.b
    }
    /// The output matrix C (p×n).
    pub fn c(&self) -> &Mat<f64> {
        &self.c
    }
    /// The feedthrough matrix D (p×m).
    pub fn d(&self) -> &Mat<f64> {
        &self.d
    }
    /// Number of states n.
    pub fn n_states(&self) -> usize {
        self.a.nrows()
    }
    /// Number of inputs m.
    pub fn n_inputs(&self) -> usize {
        self.b.ncols()
    }
    /// Number of outputs p.
    pub fn n_outputs(&self) -> usize {
        self.c.nrows()
    }
    /// The input channels, in column order of B and D.
    pub fn inputs(&self) -> &[Channel] {
        &self.inputs
    }
    /// The output channels, in row order of C and D.
    pub fn outputs(&self) -> &[Channel] {
        &self.outputs
    }

    /// Index of the input channel called `name`.
    ///
    /// # Errors
    /// [`SsError::UnknownChannel`] if there is none.
    pub fn input_index(&self, name: &str) -> Result<usize, SsError> {
        Ok(indices_of("input", &self.inputs, &[name])?[0])
    }

    /// Index of the output channel called `name`.
    ///
    /// # Errors
    /// [`SsError::UnknownChannel`] if there is none.
    pub fn output_index(&self, name: &str) -> Result<usize, SsError> {
        Ok(indices_of("output", &self.outputs, &[name])?[0])
    }

    /// Indices of several input channels, in the order given.
    ///
    /// # Errors
    /// [`SsError::UnknownChannel`] for the first name that does not exist.
    pub fn input_indices(&self, names: &[&str]) -> Result<Vec<usize>, SsError> {
        indices_of("input", &self.inputs, names)
    }

    /// Indices of several output channels, in the order given.
    ///
    /// # Errors
    /// [`SsError::UnknownChannel`] for the first name that does not exist.
    pub fn output_indices(&self, names: &[&str]) -> Result<Vec<usize>, SsError> {
        indices_of("output", &self.outputs, names)
    }

    /// The sub-plant from the named inputs to the named outputs (same states), in the
    /// order given: B's columns, C's rows and D's block are selected.
    ///
    /// # Errors
    /// [`SsError::UnknownChannel`] for a name that does not exist; [`SsError::DuplicateChannel`]
    /// if a name is asked for twice.
    pub fn select(&self, outputs: &[&str], inputs: &[&str]) -> Result<StateSpace, SsError> {
        let oi = self.output_indices(outputs)?;
        let ii = self.input_indices(inputs)?;
        self.select_indices(&oi, &ii)
    }

    /// [`StateSpace::select`] by indices.
    ///
    /// # Errors
    /// [`SsError::UnknownChannel`] for an index out of range; [`SsError::DuplicateChannel`] if an
    /// index repeats.
    pub fn select_indices(
        &self,
        outputs: &[usize],
        inputs: &[usize],
    ) -> Result<StateSpace, SsError> {
        for &i in inputs {
            if i >= self.n_inputs() {
                return Err(SsError::UnknownChannel {
                    kind: "input",
                    name: format!("#{}", i + 1),
                });
            }
        }
        for &o in outputs {
            if o >= self.n_outputs() {
                return Err(SsError::UnknownChannel {
                    kind: "output",
                    name: format!("#{}", o + 1),
                });
            }
        }
        let n = self.n_states();
        let b = Mat::from_fn(n, inputs.len(), |i, j| self.b[(i, inputs[j])]);
        let c = Mat::from_fn(outputs.len(), n, |i, j| self.c[(outputs[i], j)]);
        let d = Mat::from_fn(outputs.len(), inputs.len(), |i, j| {
            self.d[(outputs[i], inputs[j])]
        });
        StateSpace::new(
            self.a.clone(),
            b,
            c,
            d,
            inputs.iter().map(|&i| self.inputs[i].clone()).collect(),
            outputs.iter().map(|&o| self.outputs[o].clone()).collect(),
        )
    }

    /// The same plant with its channels renamed or requalified.
    ///
    /// # Errors
    /// As [`StateSpace::new`] for the channel lists.
    pub fn with_channels(
        self,
        inputs: Vec<Channel>,
        outputs: Vec<Channel>,
    ) -> Result<Self, SsError> {
        StateSpace::new(self.a, self.b, self.c, self.d, inputs, outputs)
    }

    /// Consumes the plant and returns `(A, B, C, D, inputs, outputs)`.
    pub fn into_parts(self) -> Parts {
        (self.a, self.b, self.c, self.d, self.inputs, self.outputs)
    }
}
