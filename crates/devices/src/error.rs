//! Typed errors of the device library.

use rotorvib_ss::num;
use thiserror::Error;

/// Everything that can go wrong when a device is built, changed or evaluated.
///
/// Messages start lower-case and name the element, parameter or frequency at fault, so a
/// caller can prefix its own context (a scenario entry, a file and line).
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DeviceError {
    /// A physical value that must be non-negative is negative.
    #[error("element '{element}': {property} is {}, it must not be negative", num(*value))]
    Negative {
        /// The element (or parameter) name.
        element: String,
        /// Which property (`mass_kg`, `stiffness_n_per_m`, …).
        property: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A value is NaN or infinite.
    #[error("element '{element}': {property} is {}, it must be a finite number", num(*value))]
    NonFinite {
        /// The element (or parameter) name.
        element: String,
        /// Which property.
        property: &'static str,
        /// The offending value.
        value: f64,
    },
    /// An element refers to a DOF the network does not have.
    #[error(
        "element '{element}' refers to DOF {dof}, but the network has only {n_dofs} DOFs (0-based)"
    )]
    DofOutOfRange {
        /// The element name.
        element: String,
        /// The 0-based DOF index given.
        dof: usize,
        /// How many DOFs exist.
        n_dofs: usize,
    },
    /// A two-node element connects a DOF to itself.
    #[error("element '{element}' connects DOF {dof} to itself")]
    SameDof {
        /// The element name.
        element: String,
        /// The DOF.
        dof: usize,
    },
    /// A constrained (lever) mass has no kinematic coefficients.
    #[error("element '{element}': a constrained mass needs at least one (DOF, coefficient) pair")]
    EmptyLever {
        /// The element name.
        element: String,
    },
    /// Two elements share a name.
    #[error("element name '{element}' is used twice")]
    DuplicateElement {
        /// The repeated name.
        element: String,
    },
    /// A network without terminals cannot be attached to anything.
    #[error("a device network needs at least one terminal DOF")]
    NoTerminals,
    /// A parameter name is not known to the device.
    #[error("unknown parameter '{name}' (known: {known})")]
    UnknownParameter {
        /// The name asked for.
        name: String,
        /// The names the device has, comma separated.
        known: String,
    },
    /// A parameter value lies outside its physical bounds.
    #[error("parameter '{name}' = {} lies outside its physical bounds [{}, {}]{open}", num(*value), num(*min), num(*max), open = if *lower_open { " (lower bound excluded)" } else { "" })]
    OutOfBounds {
        /// The parameter name.
        name: String,
        /// The offending value.
        value: f64,
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
        /// Whether the lower bound itself is excluded (a mass must be > 0).
        lower_open: bool,
    },
    /// A frequency is NaN or infinite (or negative where only ω ≥ 0 is meaningful).
    #[error("frequency {} rad/s is not valid here: {reason}", num(*omega_rad_s))]
    BadFrequency {
        /// The offending value.
        omega_rad_s: f64,
        /// Why it is not valid.
        reason: &'static str,
    },
    /// The internal block D_ii(ω) is singular: an undamped internal resonance lies at ω.
    #[error(
        "the internal dynamic stiffness is singular at {} rad/s ({} Hz): an undamped internal resonance (DOF '{dof}') lies at this frequency",
        num(*omega_rad_s),
        num(rotorvib_ss::hz_of_rad_s(*omega_rad_s))
    )]
    SingularInternal {
        /// The frequency, rad/s.
        omega_rad_s: f64,
        /// The internal DOF whose pivot vanished.
        dof: String,
    },
    /// The caller's output buffer has the wrong shape.
    #[error("output buffer is {rows}x{cols}, the device has {expected} terminals")]
    BufferShape {
        /// Rows given.
        rows: usize,
        /// Columns given.
        cols: usize,
        /// Terminal count.
        expected: usize,
    },
    /// A terminal motion vector has the wrong length.
    #[error("terminal motion has {given} entries, the device has {expected} terminals")]
    TerminalCount {
        /// Entries given.
        given: usize,
        /// Terminal count.
        expected: usize,
    },
    /// A structural loss factor has no causal time-domain realization.
    #[error(
        "element '{element}' has structural loss factor {}, which has no causal realization; use realization_at(ω) for the equivalent viscous damping c = ηk/ω at the frequency of interest",
        num(*loss_factor)
    )]
    NoCausalRealization {
        /// The element with the loss factor.
        element: String,
        /// Its loss factor η.
        loss_factor: f64,
    },
    /// The device offers no time-domain realization at all.
    #[error("device {device} offers no time-domain realization")]
    NoRealization {
        /// The device (its debug name).
        device: String,
    },
    /// A state-space form needs an invertible internal mass matrix.
    #[error(
        "the internal mass matrix is singular (DOF '{dof}' carries no inertia): no state-space form with terminal motion as input exists"
    )]
    SingularInternalMass {
        /// The internal DOF without inertia.
        dof: String,
    },
    /// An analysis cannot be carried out on the given plant/device combination.
    #[error("analysis not possible: {reason}")]
    Unsupported {
        /// Why.
        reason: String,
    },
    /// A tuning formula has no solution for the given data.
    #[error("tuning: {reason}")]
    Tuning {
        /// Why.
        reason: String,
    },
    /// A state-space plant could not be built (from `rotorvib-ss`).
    #[error("state space: {0}")]
    StateSpace(#[from] rotorvib_ss::SsError),
}

/// Checks a value that must be finite and non-negative.
pub(crate) fn check_nonneg(
    element: &str,
    property: &'static str,
    value: f64,
) -> Result<(), DeviceError> {
    if !value.is_finite() {
        return Err(DeviceError::NonFinite {
            element: element.to_string(),
            property,
            value,
        });
    }
    if value < 0.0 {
        return Err(DeviceError::Negative {
            element: element.to_string(),
            property,
            value,
        });
    }
    Ok(())
}

/// Checks a value that must be finite and strictly positive.
pub(crate) fn check_positive(
    name: &str,
    property: &'static str,
    value: f64,
) -> Result<(), DeviceError> {
    check_nonneg(name, property, value)?;
    if value == 0.0 {
        return Err(DeviceError::OutOfBounds {
            name: format!("{name}.{property}"),
            value,
            min: 0.0,
            max: f64::INFINITY,
            lower_open: true,
        });
    }
    Ok(())
}
