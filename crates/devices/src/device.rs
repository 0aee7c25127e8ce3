//! The [`Device`] trait and the small types that describe a device to the assembly.

use crate::error::DeviceError;
use faer::{Mat, MatMut, c64};

/// The direction along which a terminal's motion and force act.
#[derive(Debug, Clone, PartialEq)]
pub enum TerminalAxis {
    /// The global x axis.
    X,
    /// The global y axis.
    Y,
    /// The global z axis (vertical).
    Z,
    /// A named direction defined by the structure, e.g. `"strut axis"`: the plant channel the
    /// terminal is tied to is the projection of nodal motion on it.
    Along(String),
}

impl TerminalAxis {
    /// The axis as a scenario or a caller writes it: `x`, `y` and `z` are the global axes, any
    /// other non-empty text names a direction the structure defines (`strut1`, `in-plane`).
    /// This is the one rule every front end (scenario files, the Python package) parses by.
    ///
    /// # Errors
    /// [`TerminalAxisError`] for an empty (or all-blank) text.
    ///
    /// ```
    /// use rotorvib_devices::TerminalAxis;
    /// assert_eq!(TerminalAxis::parse("z").unwrap(), TerminalAxis::Z);
    /// assert_eq!(TerminalAxis::parse("strut1").unwrap(), TerminalAxis::Along("strut1".into()));
    /// assert!(TerminalAxis::parse(" ").is_err());
    /// ```
    pub fn parse(text: &str) -> Result<TerminalAxis, TerminalAxisError> {
        Ok(match text {
            "x" => TerminalAxis::X,
            "y" => TerminalAxis::Y,
            "z" => TerminalAxis::Z,
            t if t.trim().is_empty() => {
                return Err(TerminalAxisError {
                    text: text.to_string(),
                });
            }
            other => TerminalAxis::Along(other.to_string()),
        })
    }

    /// The axis as [`TerminalAxis::parse`] reads it: `x`, `y`, `z` or the direction's name.
    pub fn name(&self) -> &str {
        match self {
            TerminalAxis::X => "x",
            TerminalAxis::Y => "y",
            TerminalAxis::Z => "z",
            TerminalAxis::Along(n) => n,
        }
    }
}

impl std::str::FromStr for TerminalAxis {
    type Err = TerminalAxisError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        TerminalAxis::parse(s)
    }
}

impl std::fmt::Display for TerminalAxis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A terminal axis that cannot be read: the text is empty.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "terminal axis '{text}' is empty: give x, y, z or the name of a direction (strut1, in-plane)"
)]
pub struct TerminalAxisError {
    /// The text as given.
    pub text: String,
}

/// One terminal of a device: a point (and direction) where it touches the plant.
///
/// The assembly ties each terminal to a plant output (its absolute displacement, or a
/// velocity or acceleration converted exactly by `(jω)^k`) and a plant input (the force the
/// device exerts, with the sign convention f = f_H − f_A).
#[derive(Debug, Clone, PartialEq)]
pub struct Terminal {
    /// A short label, unique within the device (`"end1"`, `"seat"`, `"hub_x"`).
    pub label: String,
    /// The direction of the terminal's motion and force.
    pub axis: TerminalAxis,
}

impl Terminal {
    /// A terminal with a label and an axis.
    pub fn new(label: impl Into<String>, axis: TerminalAxis) -> Self {
        Terminal {
            label: label.into(),
            axis,
        }
    }
}

/// What a device is for: this decides whether it belongs to the baseline.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// An absorber or isolator under evaluation: it is absent in the baseline J₀ and its mass
    /// counts as added mass.
    Treatment,
    /// Something always present (an occupant, a cushion): part of the baseline for J₀ and the
    /// ratios; its mass is not added mass.
    Fixture,
}

/// The physical range of a parameter: `min ≤ value ≤ max`, or `min < value` when
/// `lower_open` (a mass must be strictly positive).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Lower bound.
    pub min: f64,
    /// Upper bound (may be `f64::INFINITY`).
    pub max: f64,
    /// Whether `min` itself is excluded.
    pub lower_open: bool,
}

impl Bounds {
    /// `(0, ∞)`: masses and tuning stiffnesses.
    pub const POSITIVE: Bounds = Bounds {
        min: 0.0,
        max: f64::INFINITY,
        lower_open: true,
    };
    /// `[0, ∞)`: damping coefficients and loss factors.
    pub const NON_NEGATIVE: Bounds = Bounds {
        min: 0.0,
        max: f64::INFINITY,
        lower_open: false,
    };
    /// Any finite real number (a lever ratio).
    pub const REAL: Bounds = Bounds {
        min: f64::NEG_INFINITY,
        max: f64::INFINITY,
        lower_open: false,
    };

    /// True if `value` is finite and inside the bounds.
    pub fn contains(&self, value: f64) -> bool {
        value.is_finite()
            && value <= self.max
            && if self.lower_open {
                value > self.min
            } else {
                value >= self.min
            }
    }

    /// `Ok(())` if `value` is inside, else [`DeviceError::OutOfBounds`] naming `name`.
    ///
    /// # Errors
    /// [`DeviceError::OutOfBounds`] when `value` is not finite or outside.
    pub fn check(&self, name: &str, value: f64) -> Result<(), DeviceError> {
        if self.contains(value) {
            Ok(())
        } else {
            Err(DeviceError::OutOfBounds {
                name: name.to_string(),
                value,
                min: self.min,
                max: self.max,
                lower_open: self.lower_open,
            })
        }
    }
}

/// A named physical parameter of a device with its unit and bounds.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// The name used by [`Device::set_parameter`] (`"beater_mass_kg"`).
    pub name: String,
    /// Current value, SI.
    pub value: f64,
    /// SI unit (`"kg"`, `"N/m"`, `"N s/m"`, `"1"` for dimensionless).
    pub unit: &'static str,
    /// Whether a tuner may change it (design variables are tunable; a human body's
    /// parameters are data and are not).
    pub tunable: bool,
    /// Physical bounds; a tuner's own bounds must lie inside them.
    pub bounds: Bounds,
}

/// A second-order realization of a network device: `M ẍ + C ẋ + K x = [f_A; 0]` over the
/// DOF vector `x = [terminals (first n_t); internal]`.
///
/// Its dynamic stiffness is the Schur complement of `D(ω) = K + jωC − ω²M` on the terminal
/// block; [`Realization::state_space`] gives a first-order form with terminal displacement,
/// velocity and acceleration as inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct Realization {
    /// Mass matrix, n×n, kg.
    pub m: Mat<f64>,
    /// Viscous damping matrix, n×n, N s/m.
    pub c: Mat<f64>,
    /// Stiffness matrix, n×n, N/m.
    pub k: Mat<f64>,
    /// Number of terminal DOFs (the leading rows and columns).
    pub n_terminals: usize,
    /// Labels of the internal DOFs, in order.
    pub internal_labels: Vec<String>,
    /// `None` for an exact realization; `Some(ω)` when structural loss factors were replaced by
    /// the equivalent viscous damping `c = ηk/ω` at this frequency (rad/s), which matches the
    /// device at ω only.
    pub equivalent_at_omega_rad_s: Option<f64>,
}

/// A vibration-reduction device or a fixture attached to the plant through its terminals.
///
/// Convention (the paper's Fig. 2, docs/theory.md): the device's dynamic stiffness K(ω) gives the
/// force `f_A = K y` it needs to follow the terminal displacement phasors y (n_t); the plant
/// receives `f = f_H − f_A`. A plain spring k between two terminals gives
/// `K = k[[1, −1], [−1, 1]]`; a rigid mass m on one terminal gives `K = −ω²m`.
///
/// One method is required for the physics, [`Device::dynamic_stiffness_into`], which writes
/// into a caller buffer and must not allocate (it is the tuner's hot path); the rest describe
/// the device or have provided defaults.
pub trait Device: Send + Sync + std::fmt::Debug {
    /// Writes K(ω) (n_t × n_t, N/m, complex) into `out`.
    ///
    /// # Errors
    /// [`DeviceError::BufferShape`] if `out` is not n_t × n_t, [`DeviceError::BadFrequency`]
    /// for a non-finite ω, [`DeviceError::SingularInternal`] if an undamped internal resonance
    /// lies exactly at ω.
    fn dynamic_stiffness_into(
        &self,
        omega_rad_s: f64,
        out: MatMut<'_, c64>,
    ) -> Result<(), DeviceError>;

    /// The terminals, in the documented order of the device.
    fn terminals(&self) -> &[Terminal];

    /// All parameters with their current values, units, bounds and tunable flags.
    fn parameters(&self) -> Vec<Parameter>;

    /// Changes one parameter. Cheap: no re-allocation, the next evaluation sees the value.
    ///
    /// # Errors
    /// [`DeviceError::UnknownParameter`], or [`DeviceError::OutOfBounds`] for a value outside
    /// the parameter's physical bounds (the device is then unchanged).
    fn set_parameter(&mut self, name: &str, value: f64) -> Result<(), DeviceError>;

    /// The mass the device brings, kg. The objective counts it as added mass only for a
    /// [`Role::Treatment`].
    fn added_mass_kg(&self) -> f64;

    /// Treatment or fixture.
    fn role(&self) -> Role;

    /// K(ω) in a new matrix (see [`Device::dynamic_stiffness_into`]).
    ///
    /// # Errors
    /// As [`Device::dynamic_stiffness_into`].
    fn dynamic_stiffness(&self, omega_rad_s: f64) -> Result<Mat<c64>, DeviceError> {
        let n = self.terminals().len();
        let mut k = Mat::<c64>::zeros(n, n);
        self.dynamic_stiffness_into(omega_rad_s, k.as_mut())?;
        Ok(k)
    }

    /// Names of the internal motions [`Device::internal_motion`] returns (empty by default).
    fn internal_outputs(&self) -> Vec<String> {
        Vec::new()
    }

    /// Displacement phasors of the internal DOFs (m) for terminal displacements `y_terminal`
    /// at ω, in the order of [`Device::internal_outputs`]. Empty by default.
    ///
    /// # Errors
    /// [`DeviceError::TerminalCount`] for a wrong-length `y_terminal`; as
    /// [`Device::dynamic_stiffness_into`] otherwise.
    fn internal_motion(
        &self,
        omega_rad_s: f64,
        y_terminal: &[c64],
    ) -> Result<Vec<c64>, DeviceError> {
        let _ = omega_rad_s;
        if y_terminal.len() != self.terminals().len() {
            return Err(DeviceError::TerminalCount {
                given: y_terminal.len(),
                expected: self.terminals().len(),
            });
        }
        Ok(Vec::new())
    }

    /// The exact second-order realization for closed-loop stability, if the device is causal.
    ///
    /// # Errors
    /// [`DeviceError::NoCausalRealization`] when a structural loss factor is present;
    /// [`DeviceError::NoRealization`] when the device offers none (the default).
    fn realization(&self) -> Result<Realization, DeviceError> {
        let name = format!("{self:?}");
        Err(DeviceError::NoRealization {
            device: name.split(['(', ' ', '{']).next().unwrap_or("").to_string(),
        })
    }

    /// A realization valid at ω: the exact one where it exists, otherwise one with each
    /// structural loss factor η replaced by the equivalent viscous damping `c = ηk/ω`, flagged in
    /// [`Realization::equivalent_at_omega_rad_s`].
    ///
    /// # Errors
    /// As [`Device::realization`] (the default has no equivalent either).
    fn realization_at(&self, omega_rad_s: f64) -> Result<Realization, DeviceError> {
        let _ = omega_rad_s;
        self.realization()
    }
}
