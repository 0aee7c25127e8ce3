//! Typed errors of the state-space core.

use num_complex::Complex64;
use thiserror::Error;

/// Everything that can go wrong in `rotorvib-ss`.
///
/// Messages start lower-case and name the thing that is wrong, so that a caller can
/// prefix them with its own context (a file name, a scenario entry).
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SsError {
    /// A matrix has the wrong shape for its role.
    #[error("matrix {name} is {rows}x{cols}, expected {expected}")]
    Dimension {
        /// Which matrix (`A`, `B`, `C`, `D`, or a block name).
        name: &'static str,
        /// Its row count.
        rows: usize,
        /// Its column count.
        cols: usize,
        /// The shape it must have, in words (`"3x3"`, `"n x m = 4x2"`).
        expected: String,
    },
    /// A matrix entry is NaN or infinite.
    #[error("matrix {name} has a non-finite entry {value} at row {row}, column {col} (1-based)")]
    NonFinite {
        /// Which matrix.
        name: &'static str,
        /// 1-based row.
        row: usize,
        /// 1-based column.
        col: usize,
        /// The offending value.
        value: f64,
    },
    /// The number of channel descriptions does not match the matrix.
    #[error("{kind} channel list has {given} names but the plant has {expected} {kind}s")]
    ChannelCount {
        /// `"input"` or `"output"`.
        kind: &'static str,
        /// How many names were given.
        given: usize,
        /// How many the matrices imply.
        expected: usize,
    },
    /// Two channels share a name.
    #[error("{kind} channel name '{name}' is used twice")]
    DuplicateChannel {
        /// `"input"` or `"output"`.
        kind: &'static str,
        /// The repeated name.
        name: String,
    },
    /// A channel name is empty or contains white space or a comma.
    #[error(
        "{kind} channel name '{name}' is not valid: names are non-empty and have no white space or commas"
    )]
    BadChannelName {
        /// `"input"` or `"output"`.
        kind: &'static str,
        /// The offending name.
        name: String,
    },
    /// A channel named by the caller does not exist.
    #[error("no {kind} channel named '{name}'")]
    UnknownChannel {
        /// `"input"` or `"output"`.
        kind: &'static str,
        /// The name asked for.
        name: String,
    },
    /// Two quantities cannot be converted into each other.
    #[error("cannot convert {from} into {to}")]
    QuantityMismatch {
        /// The quantity the channel has.
        from: &'static str,
        /// The quantity asked for.
        to: &'static str,
    },
    /// A frequency is not finite or is negative where that is not allowed.
    #[error("frequency {omega_rad_s} rad/s is not a finite number")]
    BadFrequency {
        /// The offending value.
        omega_rad_s: f64,
    },
    /// A frequency lies on (or numerically on) a pole of the plant: G(jω) does not exist.
    #[error(
        "frequency {} rad/s ({} Hz) lies on the pole {} of the plant: the response is singular there",
        crate::num(*omega_rad_s),
        crate::num(crate::hz_of_rad_s(*omega_rad_s)),
        crate::numbers::complex(*pole)
    )]
    PoleOnAxis {
        /// The frequency asked for, rad/s.
        omega_rad_s: f64,
        /// The pole it hits.
        pole: Complex64,
    },
    /// `I + G_yu K` (or `I ∓ D₁D₂` for a state-space feedback) is singular.
    #[error(
        "the feedback loop is ill-posed at {} rad/s: I + G K is singular (reciprocal condition {rcond:.3e})",
        crate::num(*omega_rad_s)
    )]
    IllPosedLoop {
        /// The frequency, rad/s (`f64::INFINITY` for the static, D-matrix test).
        omega_rad_s: f64,
        /// Estimated reciprocal condition number of the loop matrix.
        rcond: f64,
    },
    /// The eigendecomposition of A failed to converge.
    #[error("the eigenvalue solver did not converge on A ({n}x{n})")]
    EigenFailed {
        /// The state dimension.
        n: usize,
    },
    /// A frequency grid is empty or malformed.
    #[error("frequency grid: {reason}")]
    BadGrid {
        /// What is wrong with it.
        reason: String,
    },
    /// Two systems cannot be combined.
    #[error("cannot connect: {reason}")]
    Incompatible {
        /// Why.
        reason: String,
    },
}
