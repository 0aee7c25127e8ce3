//! The typed errors of the crate.

use crate::Dof;
use thiserror::Error;

/// Everything that can go wrong while building, reducing, joining or exporting a structure.
///
/// Messages start lower-case and name the element, node, DOF or component concerned.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum CmsError {
    /// A node id is defined twice.
    #[error("node {id} is defined twice")]
    DuplicateNode {
        /// The node id.
        id: u64,
    },
    /// An element, constraint or channel refers to a node that does not exist.
    #[error("{what} refers to node {node}, which is not defined")]
    UnknownNode {
        /// The referring item (`beam 3`, `mass 7`).
        what: String,
        /// The missing node id.
        node: u64,
    },
    /// A physical value is out of range (non-positive length, negative mass, NaN…).
    #[error("{what}: {reason}")]
    BadValue {
        /// The item (`beam 3`, `node 12`).
        what: String,
        /// What is wrong with it.
        reason: String,
    },
    /// Two items of the same kind share an id.
    #[error("{kind} id {id} is used twice")]
    DuplicateElement {
        /// Element kind (`beam`, `rod`…).
        kind: &'static str,
        /// The repeated id.
        id: u64,
    },
    /// A DOF is dependent in two rigid links, or in a link and a single-point constraint.
    #[error("dof {dof} is constrained twice ({first} and {second})")]
    DoubleConstraint {
        /// The DOF.
        dof: Dof,
        /// The first constraint.
        first: String,
        /// The second constraint.
        second: String,
    },
    /// Rigid links form a cycle (a dependent DOF depends on itself).
    #[error("rigid links form a cycle through dof {dof}")]
    ConstraintCycle {
        /// A DOF on the cycle.
        dof: Dof,
    },
    /// A NASTRAN component string is malformed.
    #[error("line {line}: {reason}")]
    Parse {
        /// 1-based line number in the text given.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// A matrix has the wrong shape.
    #[error("matrix {name} is {rows}x{cols}, expected {expected}")]
    Dimension {
        /// Matrix name (`K`, `M`).
        name: &'static str,
        /// Rows found.
        rows: usize,
        /// Columns found.
        cols: usize,
        /// What was expected.
        expected: String,
    },
    /// A matrix entry is NaN or infinite.
    #[error("matrix {name} has a non-finite entry at ({row}, {col})")]
    NonFinite {
        /// Matrix name.
        name: &'static str,
        /// 1-based row.
        row: usize,
        /// 1-based column.
        col: usize,
    },
    /// A matrix is not symmetric beyond the rounding of its source.
    #[error(
        "matrix {name} is not symmetric: entry ({row}, {col}) differs from its transpose by {rel_diff:.3e} relative"
    )]
    Asymmetric {
        /// Matrix name.
        name: &'static str,
        /// 1-based row.
        row: usize,
        /// 1-based column.
        col: usize,
        /// |a_ij − a_ji| / max|a|.
        rel_diff: f64,
    },
    /// The DOF map does not fit the matrix, or names a DOF twice.
    #[error("dof map: {reason}")]
    DofMap {
        /// What is wrong.
        reason: String,
    },
    /// A DOF asked for (boundary, residual vector, channel) is not a coordinate of the component.
    #[error("dof {dof} of component `{component}` is {reason}")]
    UnknownDof {
        /// The component.
        component: String,
        /// The DOF.
        dof: Dof,
        /// Why it cannot be used (`not in the model`, `removed as it has neither stiffness nor mass`).
        reason: String,
    },
    /// The mass matrix is not positive definite on the DOFs that carry mass.
    #[error(
        "mass matrix of `{component}` is not positive definite on its massive DOFs (pivot at {dof})"
    )]
    MassNotDefinite {
        /// The component.
        component: String,
        /// The DOF (or coordinate) where the Cholesky factorisation failed.
        dof: String,
    },
    /// Stiffness is singular on DOFs that have to be condensed or inverted.
    #[error("{context} of `{component}` is singular: {motion}")]
    Singular {
        /// The component.
        component: String,
        /// Which matrix (`interior stiffness K_ii`, `stiffness of the massless DOFs`).
        context: String,
        /// The unrestrained motion, named.
        motion: String,
    },
    /// More fixed-interface modes were asked for than the interior has.
    #[error(
        "component `{component}`: {requested} modes asked for, but the interior has only {available} DOFs with mass"
    )]
    TooManyModes {
        /// The component.
        component: String,
        /// Modes requested.
        requested: usize,
        /// Interior DOFs with mass.
        available: usize,
    },
    /// The symmetric eigensolver did not converge.
    #[error("eigensolver did not converge for `{component}`")]
    Eigen {
        /// The component.
        component: String,
    },
    /// A component name is unknown or repeated in an assembly.
    #[error("component `{name}` {reason}")]
    Component {
        /// The name.
        name: String,
        /// What is wrong.
        reason: String,
    },
    /// Two nodes both match one node within the coordinate tolerance.
    #[error(
        "node {node} of `{component}` matches several nodes of `{other}` within {tol_m} m ({first} and {second})"
    )]
    AmbiguousMatch {
        /// The component.
        component: String,
        /// Its node.
        node: u64,
        /// The other component.
        other: String,
        /// The tolerance.
        tol_m: f64,
        /// The first candidate.
        first: u64,
        /// The second candidate.
        second: u64,
    },
    /// An output or input needs a DOF whose motion is undefined (removed with no stiffness
    /// and no mass, such as the rotations of a rod-only node).
    #[error(
        "channel `{channel}` needs dof {dof} of `{component}`, which was removed (it has neither stiffness nor mass)"
    )]
    UndefinedMotion {
        /// The channel.
        channel: String,
        /// The component.
        component: String,
        /// The DOF.
        dof: Dof,
    },
    /// A channel specification is invalid.
    #[error("channel `{channel}`: {reason}")]
    Channel {
        /// The channel name (or its default name).
        channel: String,
        /// What is wrong.
        reason: String,
    },
    /// The state-space constructor rejected the result.
    #[error("state space: {0}")]
    StateSpace(String),
}
