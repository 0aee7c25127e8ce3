//! Structures in TOML: finite-element or matrix components, their Craig–Bampton settings, the
//! assembly, damping, sensors and forces; validated with every error's place, then built into
//! a `rotorvib-cms` [`System`], its modes, its Craig–Bampton reductions and the modal
//! [`StateSpace`].
//!
//! The keys and their units are documented in docs/structure-format.md. Every table denies
//! unknown keys, so a misspelt key stops parsing with its line and column; values whose place a
//! later validation error must name are [`Spanned`]. Tagged and untagged enums are avoided on
//! purpose (serde buffers their content and the spans would be lost): variants are chosen by a
//! `kind` string and checked by hand.
//!
//! What is validated at load time (all problems reported together): values (positive, finite,
//! the right number of entries), references (element nodes, joint and channel components and
//! nodes, boundary DOFs), files (matrices and DOF maps, read through `rotorvib-io`) and each
//! component's own build (`Model::build`, `Component::from_matrices`). What needs an
//! eigenproblem (a singular interior stiffness, too many modes asked for, a channel on a DOF that
//! has neither stiffness nor mass) is found when the system is built, and reported as
//! [`StructureError::Build`] with the component or channel it concerns.

use crate::diag::{Diagnostic, Diagnostics, format_diagnostics};
use faer::Mat;
use rotorvib_cms::{
    Beam, Bushing, BushingLocation, CbConfig, CmsError, Component, ComponentSet, Damping, Dof,
    ExportConfig, InputSpec, JoinConfig, Joint, Load, LumpedMass, Measure, ModalModel,
    ModeSelection, Model, Modes, ModesConfig, Node, NodeMatching, OutputKind, OutputSpec, PointRef,
    Rbe2, Rod, RodMass, RodStiffness, Spc, System, assemble, craig_bampton, export_state_space,
    parse_boundary,
};
use rotorvib_io::Matrix;
use rotorvib_ss::StateSpace;
use serde::Deserialize;
use std::collections::{BTreeSet, HashMap, HashSet};
use std::ops::Range;
use std::path::{Path, PathBuf};
use toml::Spanned;

// ---------------------------------------------------------------------------------------------
// Schema
// ---------------------------------------------------------------------------------------------

/// A whole structure file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StructureSpec {
    /// Structure name (default: the file stem).
    pub name: Option<Spanned<String>>,
    /// Modes below this frequency are rigid-body modes, Hz (default 0.01 Hz).
    pub rigid_threshold_hz: Option<Spanned<f64>>,
    /// The components.
    #[serde(default)]
    pub components: Vec<Spanned<ComponentSpec>>,
    /// How the components are joined (needed with two components or more).
    pub assembly: Option<Spanned<AssemblySpec>>,
    /// Modal damping of the exported plant.
    pub damping: Option<Spanned<DampingSpec>>,
    /// Export settings of the modal plant.
    pub export: Option<Spanned<ExportSpec>>,
    /// Output channels.
    #[serde(default)]
    pub sensors: Vec<Spanned<SensorSpec>>,
    /// Input channels.
    #[serde(default)]
    pub forces: Vec<Spanned<ForceSpec>>,
}

/// `[[components]]`: finite elements (`kind = "elements"`) or matrices (`kind = "matrices"`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ComponentSpec {
    /// Unique component name.
    pub name: Spanned<String>,
    /// `"elements"` or `"matrices"`.
    pub kind: Spanned<String>,
    /// Nodes (required for elements; optional coordinates for matrices).
    #[serde(default)]
    pub nodes: Vec<Spanned<NodeSpec>>,
    /// Beams.
    #[serde(default)]
    pub beams: Vec<Spanned<BeamSpec>>,
    /// Rods and struts.
    #[serde(default)]
    pub rods: Vec<Spanned<RodSpec>>,
    /// Bushings.
    #[serde(default)]
    pub bushings: Vec<Spanned<BushingSpec>>,
    /// Lumped masses.
    #[serde(default)]
    pub masses: Vec<Spanned<MassSpec>>,
    /// Rigid links.
    #[serde(default)]
    pub rbe2: Vec<Spanned<Rbe2Spec>>,
    /// Single-point constraints.
    #[serde(default)]
    pub spcs: Vec<Spanned<SpcSpec>>,
    /// Stiffness matrix file (`file.mtx` or `file.op4:NAME`), matrices only.
    pub k: Option<Spanned<String>>,
    /// Mass matrix file, matrices only.
    pub m: Option<Spanned<String>>,
    /// DOF-map CSV (`grid,component` per matrix row), matrices only.
    pub dof_map: Option<Spanned<String>>,
    /// Craig–Bampton settings.
    pub cb: Option<Spanned<CbSpec>>,
}

/// `[[components.nodes]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NodeSpec {
    /// Node id (≥ 1).
    pub id: Spanned<u64>,
    /// Position, global axes, m.
    pub xyz_m: Spanned<Vec<f64>>,
}

/// `[[components.beams]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BeamSpec {
    /// Element id.
    pub id: Spanned<u64>,
    /// End nodes `[a, b]`.
    pub nodes: Spanned<Vec<u64>>,
    /// Young's modulus, Pa.
    pub e_pa: Spanned<f64>,
    /// Shear modulus, Pa.
    pub g_pa: Spanned<f64>,
    /// Density, kg/m³ (0 for a massless beam).
    pub rho_kg_m3: Spanned<f64>,
    /// Area, m².
    pub area_m2: Spanned<f64>,
    /// Second moment for bending in the local x–z plane, m⁴.
    pub iy_m4: Spanned<f64>,
    /// Second moment for bending in the local x–y plane, m⁴.
    pub iz_m4: Spanned<f64>,
    /// Torsion constant, m⁴.
    pub j_m4: Spanned<f64>,
    /// Orientation vector (defines local y), global axes.
    pub orientation: Spanned<Vec<f64>>,
}

/// `[[components.rods]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RodSpec {
    /// Element id.
    pub id: Spanned<u64>,
    /// End nodes `[a, b]`.
    pub nodes: Spanned<Vec<u64>>,
    /// Axial stiffness, N/m (or give `e_pa` and `area_m2`).
    pub k_n_m: Option<Spanned<f64>>,
    /// Young's modulus, Pa.
    pub e_pa: Option<Spanned<f64>>,
    /// Area, m².
    pub area_m2: Option<Spanned<f64>>,
    /// Total mass, kg (massless when omitted).
    pub mass_kg: Option<Spanned<f64>>,
    /// `"consistent"` or `"lumped"` (required with `mass_kg`).
    pub mass_model: Option<Spanned<String>>,
}

/// `[[components.bushings]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BushingSpec {
    /// Element id.
    pub id: Spanned<u64>,
    /// `[a]` (to ground) or `[a, b]`.
    pub nodes: Spanned<Vec<u64>>,
    /// Diagonal stiffness tx, ty, tz, rx, ry, rz (N/m, N·m/rad); or give `stiffness`.
    pub k: Option<Spanned<Vec<f64>>>,
    /// Full symmetric 6×6 stiffness, global axes.
    pub stiffness: Option<Spanned<Vec<Vec<f64>>>>,
    /// `"node_a"`, `"midpoint"` or `"point"` (default: midpoint between two nodes, node a when
    /// grounded).
    pub location: Option<Spanned<String>>,
    /// The point where the stiffness acts, m (with `location = "point"`).
    pub point_m: Option<Spanned<Vec<f64>>>,
}

/// `[[components.masses]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MassSpec {
    /// Element id.
    pub id: Spanned<u64>,
    /// Node it is attached to.
    pub node: Spanned<u64>,
    /// Mass, kg.
    pub mass_kg: Spanned<f64>,
    /// Inertia about its own centre, global axes, 3×3, kg·m² (zero when omitted).
    pub inertia_kg_m2: Option<Spanned<Vec<Vec<f64>>>>,
    /// Offset of its centre from the node, m (zero when omitted).
    pub offset_m: Option<Spanned<Vec<f64>>>,
}

/// `[[components.rbe2]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rbe2Spec {
    /// Element id.
    pub id: Spanned<u64>,
    /// Independent node.
    pub independent: Spanned<u64>,
    /// Dependent nodes.
    pub dependent: Spanned<Vec<u64>>,
    /// Dependent components, NASTRAN notation (`123456` or `"123456"`).
    pub components: Spanned<toml::Value>,
}

/// `[[components.spcs]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpcSpec {
    /// The node.
    pub node: Spanned<u64>,
    /// Fixed components, NASTRAN notation.
    pub components: Spanned<toml::Value>,
}

/// `[components.cb]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CbSpec {
    /// Boundary DOFs: `grid components` lines, as one string or a list of strings.
    pub boundary: Spanned<toml::Value>,
    /// Number of fixed-interface modes kept (or give `cutoff_hz`).
    pub modes: Option<Spanned<i64>>,
    /// Keep the fixed-interface modes up to this frequency, Hz.
    pub cutoff_hz: Option<Spanned<f64>>,
    /// DOFs that get a residual vector, same notation as `boundary`.
    pub residual: Option<Spanned<toml::Value>>,
}

/// `[assembly]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AssemblySpec {
    /// `"id"`, `"coordinates"` or `"explicit"`.
    pub matching: Spanned<String>,
    /// Tolerance for `matching = "coordinates"`, m.
    pub tol_m: Option<Spanned<f64>>,
    /// Explicit (possibly partial) joints.
    #[serde(default)]
    pub joints: Vec<Spanned<JointSpec>>,
}

/// `[[assembly.joints]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointSpec {
    /// First component.
    pub a: Spanned<String>,
    /// Its node.
    pub node_a: Spanned<u64>,
    /// Second component.
    pub b: Spanned<String>,
    /// Its node.
    pub node_b: Spanned<u64>,
    /// Joined components, NASTRAN notation (`123` for a strut end carrying forces only).
    pub components: Spanned<toml::Value>,
}

/// `[damping]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DampingSpec {
    /// `"uniform"`, `"per_mode"` or `"rayleigh"`.
    pub kind: Spanned<String>,
    /// ζ of every mode (uniform).
    pub zeta: Option<Spanned<f64>>,
    /// ζ per kept mode, ascending frequency (per_mode).
    pub zetas: Option<Spanned<Vec<f64>>>,
    /// Rayleigh α, 1/s.
    pub alpha_per_s: Option<Spanned<f64>>,
    /// Rayleigh β, s.
    pub beta_s: Option<Spanned<f64>>,
}

/// `[export]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExportSpec {
    /// Keep the modes of the assembly up to this frequency, Hz.
    pub cutoff_hz: Spanned<f64>,
}

/// `[[sensors]]`: an output channel.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// Channel name (unique).
    pub name: Spanned<String>,
    /// `"translation"`, `"rotation"` or `"relative_axial"`.
    pub kind: Spanned<String>,
    /// Component of the (first) point.
    pub component: Spanned<String>,
    /// Node of the (first) point.
    pub node: Spanned<u64>,
    /// Rigid offset of the point from the node, m.
    pub offset_m: Option<Spanned<Vec<f64>>>,
    /// `"x"`, `"y"`, `"z"` (optionally signed) or a vector (translation and rotation).
    pub direction: Option<Spanned<toml::Value>>,
    /// `"displacement"`, `"velocity"` or `"acceleration"`.
    pub measure: Spanned<String>,
    /// Component of the second point (relative_axial; default: `component`).
    pub component_b: Option<Spanned<String>>,
    /// Node of the second point (relative_axial).
    pub node_b: Option<Spanned<u64>>,
    /// Offset of the second point, m (relative_axial).
    pub offset_b_m: Option<Spanned<Vec<f64>>>,
    /// Axis name reported for this channel (default: x, y or z for those directions, `axial`
    /// for relative motion, `dir` otherwise).
    pub axis: Option<Spanned<String>>,
}

/// `[[forces]]`: an input channel.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceSpec {
    /// Channel name (unique).
    pub name: Spanned<String>,
    /// `"force"` or `"moment"`.
    pub kind: Spanned<String>,
    /// Component.
    pub component: Spanned<String>,
    /// Node.
    pub node: Spanned<u64>,
    /// Rigid offset of the point of application, m.
    pub offset_m: Option<Spanned<Vec<f64>>>,
    /// `"x"`, `"y"`, `"z"` (optionally signed) or a vector.
    pub direction: Spanned<toml::Value>,
}

// ---------------------------------------------------------------------------------------------
// Validated model
// ---------------------------------------------------------------------------------------------

/// One validated component with its Craig–Bampton settings.
#[derive(Debug, Clone)]
pub struct StructureComponent {
    /// The built component (full, unreduced).
    pub component: Component,
    /// Craig–Bampton settings, if the file gives them.
    pub cb: Option<CbConfig>,
}

/// A validated structure, ready to be reduced, assembled and exported.
#[derive(Debug, Clone)]
pub struct StructureModel {
    /// Structure name.
    pub name: String,
    /// The structure file.
    pub file: PathBuf,
    /// Rigid-body threshold, Hz.
    pub rigid_threshold_hz: f64,
    /// Components, in file order.
    pub components: Vec<StructureComponent>,
    /// How they are joined.
    pub join: JoinConfig,
    /// Modal damping (needed for the plant).
    pub damping: Option<Damping>,
    /// Export cutoff, Hz (needed for the plant).
    pub cutoff_hz: Option<f64>,
    /// Output channels.
    pub outputs: Vec<OutputSpec>,
    /// Axis name of each output (`x`, `y`, `z`, `axial`, or the sensor's `axis`).
    pub output_axes: Vec<String>,
    /// Input channels.
    pub inputs: Vec<InputSpec>,
}

/// Which components are reduced when the system is built.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reduction {
    /// No reduction: every component full.
    Full,
    /// Components with a `cb` table are reduced as it says.
    AsSpecified,
    /// Components with a `cb` table are reduced with this many fixed-interface modes (its
    /// boundary and residual DOFs, its mode selection replaced).
    Modes(usize),
}

/// One row of the mode table of [`mode_table`].
#[derive(Debug, Clone, PartialEq)]
pub struct ModeRow {
    /// `full` or `cb-N`.
    pub model: String,
    /// 1-based mode index, ascending frequency.
    pub index: usize,
    /// Frequency, Hz.
    pub freq_hz: f64,
    /// Dominant motion (`tz 83% (node 12)`), `rigid:` prefixed for rigid-body modes.
    pub description: String,
}

/// Errors of structure files.
#[derive(Debug, thiserror::Error)]
pub enum StructureError {
    /// The TOML text does not parse, or a key is unknown: parsing stops at the first.
    #[error("{}:{line}:{col}: {message}", file.display())]
    Syntax {
        /// The structure file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        col: usize,
        /// The parser's message.
        message: String,
    },
    /// Validation found problems: all of them, each with its place.
    #[error("{}{} problem{} in {}", format_diagnostics(file, items), items.len(), if items.len() == 1 { "" } else { "s" }, file.display())]
    Invalid {
        /// The structure file.
        file: PathBuf,
        /// The problems, in file order.
        items: Vec<Diagnostic>,
    },
    /// Reduction, assembly, eigenproblem or export failed.
    #[error("{}: {context}: {source}", file.display())]
    Build {
        /// The structure file.
        file: PathBuf,
        /// What was being done (`craig-bampton reduction of component "frame"`).
        context: String,
        /// The cause.
        source: Box<CmsError>,
    },
    /// Something the operation needs is not in the file.
    #[error("{}: {what}", file.display())]
    Missing {
        /// The structure file.
        file: PathBuf,
        /// What is missing.
        what: String,
    },
    /// A matrix could not be read.
    #[error("{message}")]
    Matrix {
        /// The matrix source as given (`k.op4:KAA`).
        source_spec: String,
        /// What went wrong (names the file and the place).
        message: String,
    },
}

// ---------------------------------------------------------------------------------------------
// Loading and validation
// ---------------------------------------------------------------------------------------------

fn span<T>(s: &Spanned<T>) -> Range<usize> {
    s.span()
}

fn pos_finite(d: &mut Diagnostics, v: &Spanned<f64>, what: &str) -> f64 {
    let x = *v.get_ref();
    if !(x.is_finite() && x > 0.0) {
        d.at(
            &span(v),
            format!("{what} must be positive and finite, got {x}"),
        );
    }
    x
}

fn nonneg_finite(d: &mut Diagnostics, v: &Spanned<f64>, what: &str) -> f64 {
    let x = *v.get_ref();
    if !(x.is_finite() && x >= 0.0) {
        d.at(
            &span(v),
            format!("{what} must be non-negative and finite, got {x}"),
        );
    }
    x
}

fn vec3(d: &mut Diagnostics, v: &Spanned<Vec<f64>>, what: &str) -> Option<[f64; 3]> {
    let x = v.get_ref();
    if x.len() != 3 {
        d.at(
            &span(v),
            format!("{what} needs 3 values (x, y, z), got {}", x.len()),
        );
        return None;
    }
    if x.iter().any(|e| !e.is_finite()) {
        d.at(&span(v), format!("{what} must be finite"));
        return None;
    }
    Some([x[0], x[1], x[2]])
}

fn component_set(
    d: &mut Diagnostics,
    v: &Spanned<toml::Value>,
    what: &str,
) -> Option<ComponentSet> {
    let text = match v.get_ref() {
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::String(s) => s.clone(),
        other => {
            d.at(
                &span(v),
                format!(
                    "{what} must be NASTRAN components like 123456 (an integer or a string), got a {}",
                    other.type_str()
                ),
            );
            return None;
        }
    };
    match ComponentSet::parse(&text) {
        Ok(s) if !s.is_empty() => Some(s),
        Ok(_) => {
            d.at(&span(v), format!("{what} is empty"));
            None
        }
        Err(e) => {
            d.at(&span(v), format!("{what}: {}", strip_line(&e)));
            None
        }
    }
}

/// The reason of a `CmsError::Parse` without its `line 1:` prefix (the place is given by the
/// span instead).
fn strip_line(e: &CmsError) -> String {
    match e {
        CmsError::Parse { reason, .. } => reason.clone(),
        other => other.to_string(),
    }
}

/// Reads DOF lists given as one string of `grid components` lines or a list of such strings.
fn dof_list(d: &mut Diagnostics, v: &Spanned<toml::Value>, what: &str) -> Option<Vec<Dof>> {
    let lines: Vec<String> = match v.get_ref() {
        toml::Value::String(s) => s.lines().map(String::from).collect(),
        toml::Value::Array(a) => {
            let mut out = Vec::new();
            for (i, e) in a.iter().enumerate() {
                match e {
                    toml::Value::String(s) => out.push(s.clone()),
                    other => {
                        d.at(
                            &span(v),
                            format!(
                                "{what}: entry {} must be a string like \"101 123456\", got a {}",
                                i + 1,
                                other.type_str()
                            ),
                        );
                        return None;
                    }
                }
            }
            out
        }
        other => {
            d.at(
                &span(v),
                format!(
                    "{what} must be `grid components` lines (a string or a list of strings), got a {}",
                    other.type_str()
                ),
            );
            return None;
        }
    };
    match parse_boundary(&lines.join("\n")) {
        Ok(dofs) => Some(dofs),
        Err(CmsError::Parse { line, reason }) => {
            d.at(&span(v), format!("{what}, line {line}: {reason}"));
            None
        }
        Err(e) => {
            d.at(&span(v), format!("{what}: {e}"));
            None
        }
    }
}

fn axis_of(name: &str) -> Option<[f64; 3]> {
    let (sign, rest) = match name.strip_prefix('-') {
        Some(r) => (-1.0, r),
        None => (1.0, name.strip_prefix('+').unwrap_or(name)),
    };
    match rest {
        "x" => Some([sign, 0.0, 0.0]),
        "y" => Some([0.0, sign, 0.0]),
        "z" => Some([0.0, 0.0, sign]),
        _ => None,
    }
}

/// A direction: `"x"`, `"-z"`, … or a 3-vector; returns the vector and the axis name (`x`, `y`,
/// `z` for those, `dir` for a general vector).
fn direction(
    d: &mut Diagnostics,
    v: &Spanned<toml::Value>,
    what: &str,
) -> Option<([f64; 3], String)> {
    match v.get_ref() {
        toml::Value::String(s) => match axis_of(s) {
            Some(a) => Some((a, s.trim_start_matches(['-', '+']).to_string())),
            None => {
                d.at(
                    &span(v),
                    format!("{what} `{s}` is not x, y or z (or a vector [x, y, z])"),
                );
                None
            }
        },
        toml::Value::Array(a) => {
            let xs: Option<Vec<f64>> = a
                .iter()
                .map(|e| match e {
                    toml::Value::Float(f) => Some(*f),
                    toml::Value::Integer(i) => Some(*i as f64),
                    _ => None,
                })
                .collect();
            match xs {
                Some(x) if x.len() == 3 && x.iter().all(|e| e.is_finite()) => {
                    let n = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
                    if n == 0.0 {
                        d.at(&span(v), format!("{what} is the zero vector"));
                        return None;
                    }
                    let e = [x[0], x[1], x[2]];
                    let name = axis_name(e).unwrap_or("dir").to_string();
                    Some((e, name))
                }
                _ => {
                    d.at(
                        &span(v),
                        format!("{what} must be x, y, z or 3 finite numbers"),
                    );
                    None
                }
            }
        }
        other => {
            d.at(
                &span(v),
                format!(
                    "{what} must be x, y, z or a vector [x, y, z], got a {}",
                    other.type_str()
                ),
            );
            None
        }
    }
}

/// `x`, `y` or `z` when the vector lies along that axis.
fn axis_name(e: [f64; 3]) -> Option<&'static str> {
    let nz: Vec<usize> = (0..3).filter(|&i| e[i] != 0.0).collect();
    match nz.as_slice() {
        [0] => Some("x"),
        [1] => Some("y"),
        [2] => Some("z"),
        _ => None,
    }
}

/// Splits `file.op4:NAME` into the path and the matrix name; `file.mtx` has no name.
pub fn split_matrix_source(spec: &str) -> (&str, Option<&str>) {
    if let Some((path, name)) = spec.rsplit_once(':') {
        let lower = path.to_ascii_lowercase();
        if lower.ends_with(".op4") && !name.is_empty() && !name.contains(['/', '\\']) {
            return (path, Some(name));
        }
    }
    (spec, None)
}

/// Reads a real matrix from `file.mtx` (Matrix Market) or `file.op4:NAME` (NASTRAN OP4, ASCII
/// or binary), the path relative to `base`.
///
/// # Errors
/// [`StructureError::Matrix`] naming the file (and the line or record) when it cannot be read,
/// holds complex values, is an `.op4` file without `:NAME`, or has another extension.
///
/// ```no_run
/// use rotorvib_assembly::structure::read_matrix_source;
/// let k = read_matrix_source("frame.op4:KAA", std::path::Path::new("data")).unwrap();
/// assert_eq!(k.nrows(), k.ncols());
/// ```
pub fn read_matrix_source(spec: &str, base: &Path) -> Result<Mat<f64>, StructureError> {
    let (p, name) = split_matrix_source(spec);
    let path = base.join(p);
    let err = |message: String| StructureError::Matrix {
        source_spec: spec.to_string(),
        message,
    };
    let lower = p.to_ascii_lowercase();
    let m = if let Some(name) = name {
        rotorvib_io::read_op4_matrix(&path, name).map_err(|e| err(e.to_string()))?
    } else if lower.ends_with(".op4") {
        return Err(err(format!(
            "{}: an OP4 file holds several matrices: write `{}:NAME`",
            path.display(),
            p
        )));
    } else if lower.ends_with(".mtx") || lower.ends_with(".mm") {
        rotorvib_io::read_matrix_market(&path).map_err(|e| err(e.to_string()))?
    } else {
        return Err(err(format!(
            "{}: unknown matrix format (expected file.mtx or file.op4:NAME)",
            path.display()
        )));
    };
    match m {
        Matrix::Real(m) => Ok(m),
        Matrix::Complex(_) => Err(err(format!(
            "{}: the matrix must be real, the file holds complex values",
            path.display()
        ))),
    }
}

/// Reads a DOF-map CSV (`grid,component` per matrix row) relative to `base`.
///
/// # Errors
/// [`StructureError::Matrix`] with the file and line of the problem.
pub fn read_dof_map_source(spec: &str, base: &Path) -> Result<Vec<Dof>, StructureError> {
    let path = base.join(spec);
    rotorvib_io::read_dof_map(&path)
        .map(|v| v.into_iter().map(|(g, c)| Dof::new(g, c)).collect())
        .map_err(|e| StructureError::Matrix {
            source_spec: spec.to_string(),
            message: e.to_string(),
        })
}

/// Parses and validates a structure file.
///
/// `file` names the file in messages and is the base of the relative paths of matrix files;
/// `text` is its content. Every component is built (finite elements assembled, matrices read
/// and checked), so what [`build_system`] and the export still check is only what needs an
/// eigenproblem.
///
/// # Errors
/// [`StructureError::Syntax`] for a TOML error or an unknown key (the first one, with
/// file:line:col); [`StructureError::Invalid`] with every validation problem otherwise.
///
/// ```
/// use rotorvib_assembly::structure::load_structure;
/// let text = r#"
/// [[components]]
/// name = "sdof"
/// kind = "elements"
/// nodes = [{ id = 1, xyz_m = [0.0, 0.0, 0.0] }]
/// bushings = [{ id = 1, nodes = [1], k = [100.0, 1e4, 1e4, 0.0, 0.0, 0.0] }]
/// masses = [{ id = 1, node = 1, mass_kg = 1.0 }]
/// "#;
/// let s = load_structure(std::path::Path::new("sdof.toml"), text).unwrap();
/// assert_eq!(s.components.len(), 1);
/// ```
pub fn load_structure(file: &Path, text: &str) -> Result<StructureModel, StructureError> {
    let spec: StructureSpec =
        crate::diag::parse_toml(text).map_err(|(place, message)| StructureError::Syntax {
            file: file.to_path_buf(),
            line: place.line,
            col: place.col,
            message,
        })?;
    let mut d = Diagnostics::new(file, text);
    let base = file.parent().map(Path::to_path_buf).unwrap_or_default();
    let name = spec
        .name
        .as_ref()
        .map(|n| n.get_ref().clone())
        .unwrap_or_else(|| {
            file.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "structure".into())
        });
    let rigid_threshold_hz = match &spec.rigid_threshold_hz {
        Some(v) => pos_finite(&mut d, v, "rigid_threshold_hz"),
        None => 0.01,
    };
    if spec.components.is_empty() {
        d.general("no [[components]]: a structure needs at least one component");
    }
    let mut components: Vec<Option<StructureComponent>> = Vec::new();
    let mut names: HashMap<String, usize> = HashMap::new();
    // Physical DOFs (kept) of each component, for references.
    let mut grids: Vec<Option<BTreeSet<u64>>> = Vec::new();
    for (ci, cs) in spec.components.iter().enumerate() {
        let c = cs.get_ref();
        let cname = c.name.get_ref().clone();
        if cname.is_empty() {
            d.at(&span(&c.name), "component name must not be empty");
        }
        if names.insert(cname.clone(), ci).is_some() {
            d.at(
                &span(&c.name),
                format!("component `{cname}` is defined twice"),
            );
        }
        let built = build_component(&mut d, cs, &base, rigid_threshold_hz);
        grids.push(built.as_ref().map(|b| {
            b.component
                .physical_dofs()
                .iter()
                .map(|(dof, _)| dof.grid)
                .collect()
        }));
        components.push(built);
    }
    let join = validate_assembly(&mut d, &spec, &names, &grids);
    let damping = spec
        .damping
        .as_ref()
        .and_then(|ds| validate_damping(&mut d, ds));
    let cutoff_hz = spec
        .export
        .as_ref()
        .map(|e| nonneg_finite(&mut d, &e.get_ref().cutoff_hz, "export.cutoff_hz"));
    let mut channel_names: HashSet<String> = HashSet::new();
    let mut outputs = Vec::new();
    let mut output_axes = Vec::new();
    for s in &spec.sensors {
        if let Some((o, axis)) = validate_sensor(&mut d, s, &names, &grids, &mut channel_names) {
            outputs.push(o);
            output_axes.push(axis);
        }
    }
    let mut inputs = Vec::new();
    let mut input_names: HashSet<String> = HashSet::new();
    for f in &spec.forces {
        if let Some(i) = validate_force(&mut d, f, &names, &grids, &mut input_names) {
            inputs.push(i);
        }
    }
    if !d.is_empty() {
        return Err(StructureError::Invalid {
            file: file.to_path_buf(),
            items: d.into_items(),
        });
    }
    Ok(StructureModel {
        name,
        file: file.to_path_buf(),
        rigid_threshold_hz,
        components: components
            .into_iter()
            .map(|c| c.expect("validated"))
            .collect(),
        join: join.expect("validated"),
        damping,
        cutoff_hz,
        outputs,
        output_axes,
        inputs,
    })
}

fn two_nodes(
    d: &mut Diagnostics,
    v: &Spanned<Vec<u64>>,
    what: &str,
    known: &HashSet<u64>,
) -> Option<(u64, u64)> {
    let n = v.get_ref();
    if n.len() != 2 {
        d.at(
            &span(v),
            format!("{what} needs 2 nodes [a, b], got {}", n.len()),
        );
        return None;
    }
    let mut ok = true;
    for g in n {
        if !known.contains(g) {
            d.at(
                &span(v),
                format!("{what} refers to node {g}, which is not defined"),
            );
            ok = false;
        }
    }
    if n[0] == n[1] {
        d.at(&span(v), format!("{what} joins node {} to itself", n[0]));
        ok = false;
    }
    ok.then_some((n[0], n[1]))
}

fn node_ref(d: &mut Diagnostics, v: &Spanned<u64>, what: &str, known: &HashSet<u64>) -> bool {
    if known.contains(v.get_ref()) {
        true
    } else {
        d.at(
            &span(v),
            format!(
                "{what} refers to node {}, which is not defined",
                v.get_ref()
            ),
        );
        false
    }
}

fn matrix3(d: &mut Diagnostics, v: &Spanned<Vec<Vec<f64>>>, what: &str) -> Option<[[f64; 3]; 3]> {
    let x = v.get_ref();
    if x.len() != 3 || x.iter().any(|r| r.len() != 3) {
        d.at(
            &span(v),
            format!("{what} must be a 3×3 matrix [[..], [..], [..]]"),
        );
        return None;
    }
    let mut m = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = x[i][j];
        }
    }
    Some(m)
}

fn build_component(
    d: &mut Diagnostics,
    cs: &Spanned<ComponentSpec>,
    base: &Path,
    rigid_threshold_hz: f64,
) -> Option<StructureComponent> {
    let c = cs.get_ref();
    let cname = c.name.get_ref().clone();
    let before = d_len(d);
    // Nodes (both kinds).
    let mut nodes = Vec::new();
    let mut known = HashSet::new();
    for n in &c.nodes {
        let ns = n.get_ref();
        let id = *ns.id.get_ref();
        if id == 0 {
            d.at(
                &span(&ns.id),
                format!("component `{cname}`: node id must be at least 1"),
            );
        }
        if !known.insert(id) {
            d.at(
                &span(&ns.id),
                format!("component `{cname}`: node {id} is defined twice"),
            );
        }
        if let Some(x) = vec3(d, &ns.xyz_m, &format!("node {id} xyz_m")) {
            nodes.push(Node::new(id, x));
        }
    }
    let kind = c.kind.get_ref().as_str();
    let component = match kind {
        "elements" => {
            for (key, given) in [
                ("k", c.k.is_some()),
                ("m", c.m.is_some()),
                ("dof_map", c.dof_map.is_some()),
            ] {
                if given {
                    d.at(
                        &span(cs),
                        format!("component `{cname}`: `{key}` belongs to kind = \"matrices\""),
                    );
                }
            }
            if c.nodes.is_empty() {
                d.at(&span(cs), format!("component `{cname}` has no nodes"));
            }
            let model = element_model(d, c, &cname, nodes, &known);
            match (model, d_len(d) == before) {
                (Some(model), true) => match model.build(&cname) {
                    Ok(comp) => Some(comp),
                    Err(e) => {
                        d.at(&span(cs), format!("component `{cname}`: {e}"));
                        None
                    }
                },
                _ => None,
            }
        }
        "matrices" => {
            let elements = !c.beams.is_empty()
                || !c.rods.is_empty()
                || !c.bushings.is_empty()
                || !c.masses.is_empty()
                || !c.rbe2.is_empty()
                || !c.spcs.is_empty();
            if elements {
                d.at(
                    &span(cs),
                    format!("component `{cname}`: elements belong to kind = \"elements\" (a matrix component takes k, m, dof_map and optional nodes)"),
                );
            }
            let mut read = |key: &str, v: &Option<Spanned<String>>| -> Option<Mat<f64>> {
                match v {
                    None => {
                        d.at(
                            &span(cs),
                            format!("component `{cname}`: `{key}` (the matrix file) is missing"),
                        );
                        None
                    }
                    Some(s) => match read_matrix_source(s.get_ref(), base) {
                        Ok(m) => Some(m),
                        Err(e) => {
                            d.at(&span(s), format!("{key}: {e}"));
                            None
                        }
                    },
                }
            };
            let k = read("k", &c.k);
            let m = read("m", &c.m);
            let dofs = match &c.dof_map {
                None => {
                    d.at(
                        &span(cs),
                        format!(
                            "component `{cname}`: `dof_map` (the grid,component CSV) is missing"
                        ),
                    );
                    None
                }
                Some(s) => match read_dof_map_source(s.get_ref(), base) {
                    Ok(v) => Some(v),
                    Err(e) => {
                        d.at(&span(s), format!("dof_map: {e}"));
                        None
                    }
                },
            };
            match (k, m, dofs, d_len(d) == before) {
                (Some(k), Some(m), Some(dofs), true) => {
                    match Component::from_matrices(&cname, k, m, dofs, &nodes) {
                        Ok(comp) => Some(comp),
                        Err(e) => {
                            d.at(&span(cs), format!("component `{cname}`: {e}"));
                            None
                        }
                    }
                }
                _ => None,
            }
        }
        other => {
            d.at(
                &span(&c.kind),
                format!("component `{cname}`: unknown kind `{other}` (expected \"elements\" or \"matrices\")"),
            );
            None
        }
    };
    let cb =
        c.cb.as_ref()
            .and_then(|cb| validate_cb(d, cb, &cname, component.as_ref(), rigid_threshold_hz));
    if c.cb.is_some() && cb.is_none() {
        return None;
    }
    component.map(|component| StructureComponent { component, cb })
}

fn d_len(d: &Diagnostics) -> usize {
    d.clone().into_items().len()
}

fn element_model(
    d: &mut Diagnostics,
    c: &ComponentSpec,
    cname: &str,
    nodes: Vec<Node>,
    known: &HashSet<u64>,
) -> Option<Model> {
    let mut model = Model {
        nodes,
        ..Model::default()
    };
    for b in &c.beams {
        let bs = b.get_ref();
        let id = *bs.id.get_ref();
        let what = format!("beam {id}");
        let ends = two_nodes(d, &bs.nodes, &what, known);
        let e = pos_finite(d, &bs.e_pa, &format!("{what}: e_pa"));
        let g = pos_finite(d, &bs.g_pa, &format!("{what}: g_pa"));
        let rho = nonneg_finite(d, &bs.rho_kg_m3, &format!("{what}: rho_kg_m3"));
        let a = pos_finite(d, &bs.area_m2, &format!("{what}: area_m2"));
        let iy = pos_finite(d, &bs.iy_m4, &format!("{what}: iy_m4"));
        let iz = pos_finite(d, &bs.iz_m4, &format!("{what}: iz_m4"));
        let j = pos_finite(d, &bs.j_m4, &format!("{what}: j_m4"));
        let o = vec3(d, &bs.orientation, &format!("{what}: orientation"));
        if let (Some((na, nb)), Some(o)) = (ends, o) {
            model
                .beams
                .push(Beam::new(id, na, nb, e, g, rho, a, iy, iz, j, o));
        }
    }
    for r in &c.rods {
        let rs = r.get_ref();
        let id = *rs.id.get_ref();
        let what = format!("rod {id}");
        let ends = two_nodes(d, &rs.nodes, &what, known);
        let stiffness = match (&rs.k_n_m, &rs.e_pa, &rs.area_m2) {
            (Some(k), None, None) => Some(RodStiffness::Spring {
                k_n_m: pos_finite(d, k, &format!("{what}: k_n_m")),
            }),
            (None, Some(e), Some(a)) => Some(RodStiffness::Material {
                e_pa: pos_finite(d, e, &format!("{what}: e_pa")),
                area_m2: pos_finite(d, a, &format!("{what}: area_m2")),
            }),
            _ => {
                d.at(
                    &span(r),
                    format!("{what}: give either k_n_m or both e_pa and area_m2"),
                );
                None
            }
        };
        let mass = match (&rs.mass_kg, &rs.mass_model) {
            (None, None) => Some(RodMass::None),
            (Some(mk), Some(model)) => {
                let mass_kg = nonneg_finite(d, mk, &format!("{what}: mass_kg"));
                match model.get_ref().as_str() {
                    "consistent" => Some(RodMass::Consistent { mass_kg }),
                    "lumped" => Some(RodMass::Lumped { mass_kg }),
                    other => {
                        d.at(
                            &span(model),
                            format!(
                                "{what}: mass_model `{other}` is not \"consistent\" or \"lumped\""
                            ),
                        );
                        None
                    }
                }
            }
            (Some(mk), None) => {
                d.at(
                    &span(mk),
                    format!("{what}: mass_kg needs mass_model = \"consistent\" or \"lumped\""),
                );
                None
            }
            (None, Some(model)) => {
                d.at(&span(model), format!("{what}: mass_model without mass_kg"));
                None
            }
        };
        if let (Some((a, b)), Some(stiffness), Some(mass)) = (ends, stiffness, mass) {
            model.rods.push(Rod {
                id,
                a,
                b,
                stiffness,
                mass,
            });
        }
    }
    for bsp in &c.bushings {
        let bs = bsp.get_ref();
        let id = *bs.id.get_ref();
        let what = format!("bushing {id}");
        let n = bs.nodes.get_ref();
        let ends = match n.as_slice() {
            [a] => {
                let ok = known.contains(a);
                if !ok {
                    d.at(
                        &span(&bs.nodes),
                        format!("{what} refers to node {a}, which is not defined"),
                    );
                }
                ok.then_some((*a, None))
            }
            [_, _] => two_nodes(d, &bs.nodes, &what, known).map(|(a, b)| (a, Some(b))),
            _ => {
                d.at(
                    &span(&bs.nodes),
                    format!(
                        "{what} needs [a] (to ground) or [a, b], got {} nodes",
                        n.len()
                    ),
                );
                None
            }
        };
        let stiffness = match (&bs.k, &bs.stiffness) {
            (Some(k), None) => {
                let kv = k.get_ref();
                if kv.len() != 6 || kv.iter().any(|x| !x.is_finite()) {
                    d.at(
                        &span(k),
                        format!("{what}: k needs 6 finite values (tx, ty, tz, rx, ry, rz)"),
                    );
                    None
                } else {
                    let mut s = [[0.0; 6]; 6];
                    for i in 0..6 {
                        s[i][i] = kv[i];
                    }
                    Some(s)
                }
            }
            (None, Some(sm)) => {
                let x = sm.get_ref();
                if x.len() != 6 || x.iter().any(|r| r.len() != 6) {
                    d.at(&span(sm), format!("{what}: stiffness must be a 6×6 matrix"));
                    None
                } else {
                    let mut s = [[0.0; 6]; 6];
                    for i in 0..6 {
                        for j in 0..6 {
                            s[i][j] = x[i][j];
                        }
                    }
                    Some(s)
                }
            }
            _ => {
                d.at(
                    &span(bsp),
                    format!("{what}: give either k (6 diagonal values) or stiffness (6×6)"),
                );
                None
            }
        };
        let grounded = matches!(ends, Some((_, None)));
        let location = match (
            bs.location.as_ref().map(|l| l.get_ref().as_str()),
            &bs.point_m,
        ) {
            (None, None) => Some(if grounded {
                BushingLocation::NodeA
            } else {
                BushingLocation::Midpoint
            }),
            (Some("node_a"), None) => Some(BushingLocation::NodeA),
            (Some("midpoint"), None) => Some(BushingLocation::Midpoint),
            (Some("point"), Some(p)) => {
                vec3(d, p, &format!("{what}: point_m")).map(BushingLocation::Point)
            }
            (Some("point"), None) => {
                d.at(
                    &span(bsp),
                    format!("{what}: location = \"point\" needs point_m"),
                );
                None
            }
            (_, Some(p)) if bs.location.as_ref().map(|l| l.get_ref().as_str()) != Some("point") => {
                d.at(
                    &span(p),
                    format!("{what}: point_m needs location = \"point\""),
                );
                None
            }
            (Some(other), _) => {
                d.at(
                    &span(bs.location.as_ref().expect("given")),
                    format!(
                        "{what}: location `{other}` is not \"node_a\", \"midpoint\" or \"point\""
                    ),
                );
                None
            }
            _ => None,
        };
        if let (Some((a, b)), Some(stiffness), Some(location)) = (ends, stiffness, location) {
            model.bushings.push(Bushing {
                id,
                a,
                b,
                stiffness,
                location,
            });
        }
    }
    for msp in &c.masses {
        let ms = msp.get_ref();
        let id = *ms.id.get_ref();
        let what = format!("mass {id}");
        let ok = node_ref(d, &ms.node, &what, known);
        let mass_kg = nonneg_finite(d, &ms.mass_kg, &format!("{what}: mass_kg"));
        let inertia = match &ms.inertia_kg_m2 {
            Some(i) => matrix3(d, i, &format!("{what}: inertia_kg_m2")),
            None => Some([[0.0; 3]; 3]),
        };
        let offset = match &ms.offset_m {
            Some(o) => vec3(d, o, &format!("{what}: offset_m")),
            None => Some([0.0; 3]),
        };
        if let (true, Some(inertia_kg_m2), Some(offset_m)) = (ok, inertia, offset) {
            model.masses.push(LumpedMass {
                id,
                node: *ms.node.get_ref(),
                mass_kg,
                inertia_kg_m2,
                offset_m,
            });
        }
    }
    for rsp in &c.rbe2 {
        let rs = rsp.get_ref();
        let id = *rs.id.get_ref();
        let what = format!("rbe2 {id}");
        let mut ok = node_ref(d, &rs.independent, &what, known);
        for g in rs.dependent.get_ref() {
            if !known.contains(g) {
                d.at(
                    &span(&rs.dependent),
                    format!("{what} refers to node {g}, which is not defined"),
                );
                ok = false;
            }
        }
        if rs.dependent.get_ref().is_empty() {
            d.at(
                &span(&rs.dependent),
                format!("{what} has no dependent nodes"),
            );
            ok = false;
        }
        let comps = component_set(d, &rs.components, &format!("{what}: components"));
        if let (true, Some(components)) = (ok, comps) {
            model.rbe2.push(Rbe2 {
                id,
                independent: *rs.independent.get_ref(),
                dependent: rs.dependent.get_ref().clone(),
                components,
            });
        }
    }
    for ssp in &c.spcs {
        let ss = ssp.get_ref();
        let what = format!("spc on node {}", ss.node.get_ref());
        let ok = node_ref(d, &ss.node, &what, known);
        let comps = component_set(d, &ss.components, &format!("{what}: components"));
        if let (true, Some(components)) = (ok, comps) {
            model.spcs.push(Spc {
                node: *ss.node.get_ref(),
                components,
            });
        }
    }
    let _ = cname;
    Some(model)
}

fn validate_cb(
    d: &mut Diagnostics,
    cbs: &Spanned<CbSpec>,
    cname: &str,
    component: Option<&Component>,
    rigid_threshold_hz: f64,
) -> Option<CbConfig> {
    let cb = cbs.get_ref();
    let boundary = dof_list(
        d,
        &cb.boundary,
        &format!("component `{cname}`: cb.boundary"),
    );
    let residual = match &cb.residual {
        Some(r) => dof_list(d, r, &format!("component `{cname}`: cb.residual")),
        None => Some(Vec::new()),
    };
    let modes = match (&cb.modes, &cb.cutoff_hz) {
        (Some(n), None) => {
            if *n.get_ref() < 0 {
                d.at(
                    &span(n),
                    format!(
                        "component `{cname}`: cb.modes must be 0 or more, got {}",
                        n.get_ref()
                    ),
                );
                None
            } else {
                Some(ModeSelection::Count(*n.get_ref() as usize))
            }
        }
        (None, Some(f)) => Some(ModeSelection::CutoffHz(pos_finite(
            d,
            f,
            &format!("component `{cname}`: cb.cutoff_hz"),
        ))),
        (Some(n), Some(_)) => {
            d.at(
                &span(n),
                format!("component `{cname}`: give cb.modes or cb.cutoff_hz, not both"),
            );
            None
        }
        (None, None) => {
            d.at(
                &span(cbs),
                format!("component `{cname}`: cb needs modes (a count) or cutoff_hz"),
            );
            None
        }
    };
    if let (Some(c), Some(b)) = (component, &boundary) {
        let dofs: HashSet<Dof> = c.physical_dofs().iter().map(|(dof, _)| *dof).collect();
        for dof in b {
            match c.coord_index(*dof) {
                Some(_) => {}
                None if dofs.contains(dof) => d.at(
                    &span(&cb.boundary),
                    format!("component `{cname}`: boundary dof {dof} is not free (fixed, dependent, or removed for lack of stiffness and mass)"),
                ),
                None => d.at(
                    &span(&cb.boundary),
                    format!("component `{cname}`: boundary dof {dof} is not in the component"),
                ),
            }
        }
        if b.is_empty() {
            d.at(
                &span(&cb.boundary),
                format!("component `{cname}`: cb.boundary is empty"),
            );
        }
    }
    if let (Some(c), Some(r)) = (component, &residual) {
        for dof in r {
            if c.coord_index(*dof).is_none() {
                d.at(
                    &span(cb.residual.as_ref().expect("given")),
                    format!(
                        "component `{cname}`: residual dof {dof} is not a free dof of the component"
                    ),
                );
            }
        }
    }
    Some(CbConfig {
        boundary: boundary?,
        modes: modes?,
        residual_dofs: residual?,
        rigid_threshold_hz,
    })
}

fn validate_assembly(
    d: &mut Diagnostics,
    spec: &StructureSpec,
    names: &HashMap<String, usize>,
    grids: &[Option<BTreeSet<u64>>],
) -> Option<JoinConfig> {
    let Some(asp) = &spec.assembly else {
        if spec.components.len() > 1 {
            d.general("several components but no [assembly] table: say how they are joined (matching = \"id\", \"coordinates\" or \"explicit\")");
            return None;
        }
        return Some(JoinConfig {
            matching: NodeMatching::ExplicitOnly,
            joints: vec![],
        });
    };
    let a = asp.get_ref();
    let matching = match (a.matching.get_ref().as_str(), &a.tol_m) {
        ("id", None) => Some(NodeMatching::ById),
        ("explicit", None) => Some(NodeMatching::ExplicitOnly),
        ("coordinates", Some(t)) => Some(NodeMatching::ByCoordinates {
            tol_m: pos_finite(d, t, "assembly.tol_m"),
        }),
        ("coordinates", None) => {
            d.at(
                &span(&a.matching),
                "assembly: matching = \"coordinates\" needs tol_m",
            );
            None
        }
        ("id" | "explicit", Some(t)) => {
            d.at(
                &span(t),
                "assembly: tol_m belongs to matching = \"coordinates\"",
            );
            None
        }
        (other, _) => {
            d.at(
                &span(&a.matching),
                format!(
                    "assembly: matching `{other}` is not \"id\", \"coordinates\" or \"explicit\""
                ),
            );
            None
        }
    };
    let mut joints = Vec::new();
    let mut ok = true;
    for js in &a.joints {
        let j = js.get_ref();
        let mut end = |c: &Spanned<String>, n: &Spanned<u64>| -> bool {
            match names.get(c.get_ref()) {
                None => {
                    d.at(
                        &span(c),
                        format!("joint: unknown component `{}`", c.get_ref()),
                    );
                    false
                }
                Some(&ci) => match &grids[ci] {
                    Some(g) if !g.contains(n.get_ref()) => {
                        d.at(
                            &span(n),
                            format!(
                                "joint: component `{}` has no node {}",
                                c.get_ref(),
                                n.get_ref()
                            ),
                        );
                        false
                    }
                    _ => true,
                },
            }
        };
        let ea = end(&j.a, &j.node_a);
        let eb = end(&j.b, &j.node_b);
        let comps = component_set(d, &j.components, "joint: components");
        match (ea && eb, comps) {
            (true, Some(components)) => joints.push(Joint {
                component_a: j.a.get_ref().clone(),
                node_a: *j.node_a.get_ref(),
                component_b: j.b.get_ref().clone(),
                node_b: *j.node_b.get_ref(),
                components,
            }),
            _ => ok = false,
        }
    }
    if ok {
        matching.map(|matching| JoinConfig { matching, joints })
    } else {
        None
    }
}

fn validate_damping(d: &mut Diagnostics, ds: &Spanned<DampingSpec>) -> Option<Damping> {
    let s = ds.get_ref();
    let extra = |d: &mut Diagnostics, key: &str, given: bool, kind: &str| {
        if given {
            d.at(
                &span(ds),
                format!("damping: `{key}` does not belong to kind = \"{kind}\""),
            );
        }
    };
    let zeta_ok = |d: &mut Diagnostics, v: &Spanned<f64>, what: &str| -> f64 {
        let z = *v.get_ref();
        if !(z.is_finite() && z >= 0.0) {
            d.at(
                &span(v),
                format!("{what} must be non-negative and finite, got {z}"),
            );
        }
        z
    };
    match s.kind.get_ref().as_str() {
        "uniform" => {
            extra(d, "zetas", s.zetas.is_some(), "uniform");
            extra(d, "alpha_per_s", s.alpha_per_s.is_some(), "uniform");
            extra(d, "beta_s", s.beta_s.is_some(), "uniform");
            match &s.zeta {
                Some(z) => Some(Damping::Uniform(zeta_ok(d, z, "damping.zeta"))),
                None => {
                    d.at(&span(ds), "damping: kind = \"uniform\" needs zeta");
                    None
                }
            }
        }
        "per_mode" => {
            extra(d, "zeta", s.zeta.is_some(), "per_mode");
            extra(d, "alpha_per_s", s.alpha_per_s.is_some(), "per_mode");
            extra(d, "beta_s", s.beta_s.is_some(), "per_mode");
            match &s.zetas {
                Some(z) => {
                    if z.get_ref().iter().any(|x| !(x.is_finite() && *x >= 0.0)) {
                        d.at(
                            &span(z),
                            "damping.zetas must all be non-negative and finite",
                        );
                    }
                    Some(Damping::PerMode(z.get_ref().clone()))
                }
                None => {
                    d.at(
                        &span(ds),
                        "damping: kind = \"per_mode\" needs zetas (one per kept mode)",
                    );
                    None
                }
            }
        }
        "rayleigh" => {
            extra(d, "zeta", s.zeta.is_some(), "rayleigh");
            extra(d, "zetas", s.zetas.is_some(), "rayleigh");
            match (&s.alpha_per_s, &s.beta_s) {
                (Some(a), Some(b)) => Some(Damping::Rayleigh {
                    alpha_per_s: nonneg_finite(d, a, "damping.alpha_per_s"),
                    beta_s: nonneg_finite(d, b, "damping.beta_s"),
                }),
                _ => {
                    d.at(
                        &span(ds),
                        "damping: kind = \"rayleigh\" needs alpha_per_s and beta_s",
                    );
                    None
                }
            }
        }
        other => {
            d.at(
                &span(&s.kind),
                format!("damping: unknown kind `{other}` (expected \"uniform\", \"per_mode\" or \"rayleigh\")"),
            );
            None
        }
    }
}

/// Checks a point reference: the component exists and has the node.
fn point_ref(
    d: &mut Diagnostics,
    comp: &Spanned<String>,
    node: &Spanned<u64>,
    offset: &Option<Spanned<Vec<f64>>>,
    what: &str,
    names: &HashMap<String, usize>,
    grids: &[Option<BTreeSet<u64>>],
) -> Option<PointRef> {
    let mut ok = true;
    match names.get(comp.get_ref()) {
        None => {
            d.at(
                &span(comp),
                format!("{what}: unknown component `{}`", comp.get_ref()),
            );
            ok = false;
        }
        Some(&ci) => {
            if let Some(g) = &grids[ci]
                && !g.contains(node.get_ref())
            {
                d.at(
                    &span(node),
                    format!(
                        "{what}: component `{}` has no node {}",
                        comp.get_ref(),
                        node.get_ref()
                    ),
                );
                ok = false;
            }
        }
    }
    let offset_m = match offset {
        Some(o) => vec3(d, o, &format!("{what}: offset")),
        None => Some([0.0; 3]),
    };
    match (ok, offset_m) {
        (true, Some(offset_m)) => Some(PointRef {
            component: comp.get_ref().clone(),
            grid: *node.get_ref(),
            offset_m,
        }),
        _ => None,
    }
}

fn channel_name(
    d: &mut Diagnostics,
    n: &Spanned<String>,
    seen: &mut HashSet<String>,
    what: &str,
) -> bool {
    let s = n.get_ref();
    if s.is_empty() {
        d.at(&span(n), format!("{what} name must not be empty"));
        return false;
    }
    if !seen.insert(s.clone()) {
        d.at(&span(n), format!("{what} `{s}` is defined twice"));
        return false;
    }
    true
}

fn validate_sensor(
    d: &mut Diagnostics,
    ss: &Spanned<SensorSpec>,
    names: &HashMap<String, usize>,
    grids: &[Option<BTreeSet<u64>>],
    seen: &mut HashSet<String>,
) -> Option<(OutputSpec, String)> {
    let s = ss.get_ref();
    let what = format!("sensor `{}`", s.name.get_ref());
    let name_ok = channel_name(d, &s.name, seen, "sensor");
    let measure = match s.measure.get_ref().as_str() {
        "displacement" => Some(Measure::Displacement),
        "velocity" => Some(Measure::Velocity),
        "acceleration" => Some(Measure::Acceleration),
        other => {
            d.at(
                &span(&s.measure),
                format!("{what}: measure `{other}` is not \"displacement\", \"velocity\" or \"acceleration\""),
            );
            None
        }
    };
    let a = point_ref(d, &s.component, &s.node, &s.offset_m, &what, names, grids);
    let kind = s.kind.get_ref().as_str();
    let b_given = s.component_b.is_some() || s.node_b.is_some() || s.offset_b_m.is_some();
    let (kind, axis) = match kind {
        "translation" | "rotation" => {
            if b_given {
                d.at(&span(ss), format!("{what}: component_b, node_b and offset_b_m belong to kind = \"relative_axial\""));
            }
            let dir = match &s.direction {
                Some(v) => direction(d, v, &format!("{what}: direction")),
                None => {
                    d.at(
                        &span(ss),
                        format!("{what}: kind = \"{kind}\" needs direction"),
                    );
                    None
                }
            };
            match (a, dir) {
                (Some(point), Some((e, axis))) => {
                    let k = if kind == "translation" {
                        OutputKind::Translation {
                            point,
                            direction: e,
                        }
                    } else {
                        OutputKind::Rotation { point, axis: e }
                    };
                    (Some(k), axis)
                }
                _ => (None, String::new()),
            }
        }
        "relative_axial" => {
            if let Some(v) = &s.direction {
                d.at(&span(v), format!("{what}: relative_axial acts along the line from node to node_b: no direction"));
            }
            let b = match &s.node_b {
                Some(nb) => {
                    let cb = s.component_b.as_ref().unwrap_or(&s.component);
                    point_ref(d, cb, nb, &s.offset_b_m, &what, names, grids)
                }
                None => {
                    d.at(
                        &span(ss),
                        format!("{what}: kind = \"relative_axial\" needs node_b"),
                    );
                    None
                }
            };
            match (a, b) {
                (Some(a), Some(b)) => (
                    Some(OutputKind::RelativeAxial { a, b }),
                    "axial".to_string(),
                ),
                _ => (None, String::new()),
            }
        }
        other => {
            d.at(
                &span(&s.kind),
                format!("{what}: unknown kind `{other}` (expected \"translation\", \"rotation\" or \"relative_axial\")"),
            );
            (None, String::new())
        }
    };
    let axis = s.axis.as_ref().map(|a| a.get_ref().clone()).unwrap_or(axis);
    match (name_ok, kind, measure) {
        (true, Some(kind), Some(measure)) => Some((
            OutputSpec {
                name: s.name.get_ref().clone(),
                kind,
                measure,
            },
            axis,
        )),
        _ => None,
    }
}

fn validate_force(
    d: &mut Diagnostics,
    fs: &Spanned<ForceSpec>,
    names: &HashMap<String, usize>,
    grids: &[Option<BTreeSet<u64>>],
    seen: &mut HashSet<String>,
) -> Option<InputSpec> {
    let f = fs.get_ref();
    let what = format!("force `{}`", f.name.get_ref());
    let name_ok = channel_name(d, &f.name, seen, "force");
    let point = point_ref(d, &f.component, &f.node, &f.offset_m, &what, names, grids);
    let dir = direction(d, &f.direction, &format!("{what}: direction"));
    let load = match (f.kind.get_ref().as_str(), dir) {
        ("force", Some((e, _))) => Some(Load::Force(e)),
        ("moment", Some((e, _))) => Some(Load::Moment(e)),
        ("force" | "moment", None) => None,
        (other, _) => {
            d.at(
                &span(&f.kind),
                format!("{what}: unknown kind `{other}` (expected \"force\" or \"moment\")"),
            );
            None
        }
    };
    match (name_ok, point, load) {
        (true, Some(point), Some(load)) => Some(InputSpec {
            name: f.name.get_ref().clone(),
            point,
            load,
        }),
        _ => None,
    }
}

// ---------------------------------------------------------------------------------------------
// Building
// ---------------------------------------------------------------------------------------------

impl StructureModel {
    fn build_err(&self, context: String) -> impl FnOnce(CmsError) -> StructureError + '_ {
        move |source| StructureError::Build {
            file: self.file.clone(),
            context,
            source: Box::new(source),
        }
    }

    /// The rigid-body classification used for every eigenproblem.
    pub fn modes_config(&self) -> ModesConfig {
        ModesConfig {
            rigid_threshold_hz: self.rigid_threshold_hz,
        }
    }

    /// True when at least one component has Craig–Bampton settings.
    pub fn has_reductions(&self) -> bool {
        self.components.iter().any(|c| c.cb.is_some())
    }
}

/// Builds the assembled [`System`]: each component full or reduced by Craig–Bampton as
/// `reduction` says, then joined (`K = Σ L_cᵀ K_c L_c`, `M = Σ L_cᵀ M_c L_c`).
///
/// # Errors
/// [`StructureError::Build`] naming the component for a failed reduction (a boundary that does
/// not hold the interior, more modes than the interior has) or the assembly.
pub fn build_system(
    model: &StructureModel,
    reduction: Reduction,
) -> Result<System, StructureError> {
    let mut comps = Vec::with_capacity(model.components.len());
    for sc in &model.components {
        let reduced = match (&sc.cb, reduction) {
            (None, _) | (_, Reduction::Full) => sc.component.clone(),
            (Some(cfg), Reduction::AsSpecified) => {
                craig_bampton(&sc.component, cfg)
                    .map_err(model.build_err(format!(
                        "craig-bampton reduction of component `{}`",
                        sc.component.name()
                    )))?
                    .reduced
            }
            (Some(cfg), Reduction::Modes(n)) => {
                let cfg = CbConfig {
                    modes: ModeSelection::Count(n),
                    ..cfg.clone()
                };
                craig_bampton(&sc.component, &cfg)
                    .map_err(model.build_err(format!(
                        "craig-bampton reduction of component `{}` with {n} modes",
                        sc.component.name()
                    )))?
                    .reduced
            }
        };
        comps.push(reduced);
    }
    if comps.len() == 1 && model.join.joints.is_empty() {
        return Ok(System::single(comps.pop().expect("one component")));
    }
    assemble(comps, &model.join).map_err(model.build_err("assembly".into()))
}

/// Normal modes of the structure, full or reduced (see [`build_system`]).
///
/// # Errors
/// As [`build_system`], plus the eigenproblem's errors as [`StructureError::Build`].
pub fn structure_modes(
    model: &StructureModel,
    reduction: Reduction,
) -> Result<Modes, StructureError> {
    let sys = build_system(model, reduction)?;
    sys.modes(&model.modes_config())
        .map_err(model.build_err("normal modes".into()))
}

/// The mode table of `rotorvib modes`: every mode of the full model (`full`), then those of the
/// Craig–Bampton reductions with each count in `cb_modes` (`cb-N`), so that convergence can be
/// read down the table (reduced frequencies are upper bounds of the full ones).
///
/// # Errors
/// [`StructureError::Missing`] when `cb_modes` is not empty but no component has a `cb` table
/// (no boundary to reduce to); otherwise as [`structure_modes`].
///
/// ```
/// use rotorvib_assembly::structure::{load_structure, mode_table};
/// // Two 1 kg masses in x: 100 N/m to ground, 100 N/m between them; mass 1 is the boundary.
/// // (Coincident nodes: the bushings have no offsets, so the rotations carry nothing.)
/// let text = r#"
/// [[components]]
/// name = "pair"
/// kind = "elements"
/// nodes = [{ id = 1, xyz_m = [0.0, 0.0, 0.0] }, { id = 2, xyz_m = [0.0, 0.0, 0.0] }]
/// bushings = [{ id = 1, nodes = [1], k = [100.0, 1e6, 1e6, 0.0, 0.0, 0.0] },
///             { id = 2, nodes = [1, 2], k = [100.0, 1e6, 1e6, 0.0, 0.0, 0.0] }]
/// masses = [{ id = 1, node = 1, mass_kg = 1.0 }, { id = 2, node = 2, mass_kg = 1.0 }]
/// [components.cb]
/// boundary = "1 123"
/// modes = 1
/// "#;
/// let s = load_structure(std::path::Path::new("pair.toml"), text).unwrap();
/// let rows = mode_table(&s, &[0, 3]).unwrap();
/// let full: Vec<f64> = rows.iter().filter(|r| r.model == "full").map(|r| r.freq_hz).collect();
/// let guyan: Vec<f64> = rows.iter().filter(|r| r.model == "cb-0").map(|r| r.freq_hz).collect();
/// // x modes of the chain: ω² = (3 ∓ √5)/2 · 100 (rad/s)²; Guyan's first is an upper bound.
/// let w1 = ((3.0 - 5f64.sqrt()) / 2.0 * 100.0).sqrt() / (2.0 * std::f64::consts::PI);
/// assert!((full[0] - w1).abs() < 1e-9 * w1);
/// assert!(guyan[0] >= full[0]);
/// ```
pub fn mode_table(
    model: &StructureModel,
    cb_modes: &[usize],
) -> Result<Vec<ModeRow>, StructureError> {
    if !cb_modes.is_empty() && !model.has_reductions() {
        return Err(StructureError::Missing {
            file: model.file.clone(),
            what: "reductions were asked for, but no component has a [components.cb] table (its boundary dofs)".into(),
        });
    }
    let mut rows = Vec::new();
    let mut push = |label: String, m: &Modes| {
        for i in 0..m.len() {
            let desc = if m.rigid[i] {
                format!("rigid: {}", m.description[i])
            } else {
                m.description[i].clone()
            };
            rows.push(ModeRow {
                model: label.clone(),
                index: i + 1,
                freq_hz: m.freq_hz[i],
                description: desc,
            });
        }
    };
    let full = structure_modes(model, Reduction::Full)?;
    push("full".into(), &full);
    for &n in cb_modes {
        let m = structure_modes(model, Reduction::Modes(n))?;
        push(format!("cb-{n}"), &m);
    }
    Ok(rows)
}

/// The modal state space of the structure with its sensors and forces: components reduced as
/// their `cb` tables say, assembled, modes kept up to `export.cutoff_hz`, damped as `[damping]`
/// says (see `rotorvib_cms::export_state_space`).
///
/// # Errors
/// [`StructureError::Missing`] without `[export]`, `[damping]`, sensors or forces;
/// [`StructureError::Build`] for a failed reduction, assembly, eigenproblem or channel.
pub fn export_structure(model: &StructureModel) -> Result<ModalModel, StructureError> {
    let missing = |what: &str| StructureError::Missing {
        file: model.file.clone(),
        what: what.to_string(),
    };
    let cutoff_hz = model
        .cutoff_hz
        .ok_or_else(|| missing("the plant needs an [export] table with cutoff_hz"))?;
    let damping = model
        .damping
        .clone()
        .ok_or_else(|| missing("the plant needs a [damping] table"))?;
    if model.outputs.is_empty() {
        return Err(missing("the plant needs at least one [[sensors]] entry"));
    }
    if model.inputs.is_empty() {
        return Err(missing("the plant needs at least one [[forces]] entry"));
    }
    let sys = build_system(model, Reduction::AsSpecified)?;
    let cfg = ExportConfig {
        cutoff_hz,
        damping,
        rigid_threshold_hz: model.rigid_threshold_hz,
    };
    export_state_space(&sys, &model.outputs, &model.inputs, &cfg)
        .map_err(model.build_err("state-space export".into()))
}

/// The structure as a plant for the scenario layer: the exported [`StateSpace`] (inputs the
/// `[[forces]]`, outputs the `[[sensors]]`, in file order) and the axis name of each output
/// (`x`, `y`, `z`, `axial`, `dir`, or the sensor's `axis`).
///
/// # Errors
/// As [`export_structure`].
///
/// ```
/// use rotorvib_assembly::structure::{load_structure, structure_plant};
/// let text = r#"
/// [[components]]
/// name = "sdof"
/// kind = "elements"
/// nodes = [{ id = 1, xyz_m = [0.0, 0.0, 0.0] }]
/// bushings = [{ id = 1, nodes = [1], k = [100.0, 1e4, 1e4, 0.0, 0.0, 0.0] }]
/// masses = [{ id = 1, node = 1, mass_kg = 1.0 }]
/// [damping]
/// kind = "uniform"
/// zeta = 0.02
/// [export]
/// cutoff_hz = 100.0
/// [[sensors]]
/// name = "m.ax"
/// kind = "translation"
/// component = "sdof"
/// node = 1
/// direction = "x"
/// measure = "acceleration"
/// [[forces]]
/// name = "m.fx"
/// kind = "force"
/// component = "sdof"
/// node = 1
/// direction = "x"
/// "#;
/// let s = load_structure(std::path::Path::new("sdof.toml"), text).unwrap();
/// let (plant, axes) = structure_plant(&s).unwrap();
/// assert_eq!(axes, ["x"]);
/// // x, y and z modes (the rotations have neither stiffness nor mass and are removed).
/// assert_eq!(plant.n_states(), 6);
/// // Acceleration per force at high frequency: 1/m = 1 (m/s²)/N, the feedthrough D.
/// assert!((plant.d()[(0, 0)] - 1.0).abs() < 1e-12);
/// ```
pub fn structure_plant(
    model: &StructureModel,
) -> Result<(StateSpace, Vec<String>), StructureError> {
    let mm = export_structure(model)?;
    Ok((mm.state_space, model.output_axes.clone()))
}

#[cfg(test)]
mod tests {
    use super::*;

    const CANTILEVER: &str = r#"
name = "bar"
[[components]]
name = "bar"
kind = "elements"
nodes = [
  { id = 1, xyz_m = [0.0, 0.0, 0.0] },
  { id = 2, xyz_m = [0.5, 0.0, 0.0] },
  { id = 3, xyz_m = [1.0, 0.0, 0.0] },
]
spcs = [{ node = 1, components = 123456 }]
[[components.beams]]
id = 1
nodes = [1, 2]
e_pa = 210e9
g_pa = 81e9
rho_kg_m3 = 7850.0
area_m2 = 1e-4
iy_m4 = 8.33e-10
iz_m4 = 8.33e-10
j_m4 = 1.4e-9
orientation = [0.0, 0.0, 1.0]
[[components.beams]]
id = 2
nodes = [2, 3]
e_pa = 210e9
g_pa = 81e9
rho_kg_m3 = 7850.0
area_m2 = 1e-4
iy_m4 = 8.33e-10
iz_m4 = 8.33e-10
j_m4 = 1.4e-9
orientation = [0.0, 0.0, 1.0]
"#;

    fn load(text: &str) -> Result<StructureModel, StructureError> {
        load_structure(Path::new("s.toml"), text)
    }

    fn lines(e: &StructureError) -> Vec<(usize, String)> {
        match e {
            StructureError::Invalid { items, .. } => items
                .iter()
                .map(|d| (d.place.map_or(0, |p| p.line), d.message.clone()))
                .collect(),
            other => panic!("expected validation errors, got {other}"),
        }
    }

    #[test]
    fn cantilever_loads_and_has_twelve_free_dofs() {
        let s = load(CANTILEVER).unwrap();
        assert_eq!(s.name, "bar");
        // 3 nodes × 6 dofs, node 1 clamped.
        assert_eq!(s.components[0].component.n_coords(), 12);
        assert!(s.components[0].cb.is_none());
    }

    #[test]
    fn unknown_key_is_a_syntax_error_with_its_line() {
        let text = CANTILEVER.replace(
            "orientation = [0.0, 0.0, 1.0]\n[[components.beams]]",
            "orientation = [0.0, 0.0, 1.0]\nyoung = 3\n[[components.beams]]",
        );
        let e = load(&text).unwrap_err();
        let line = text.lines().position(|l| l.starts_with("young")).unwrap() + 1;
        match e {
            StructureError::Syntax {
                line: l, message, ..
            } => {
                assert_eq!(l, line);
                assert!(message.contains("young"), "{message}");
            }
            other => panic!("{other}"),
        }
    }

    #[test]
    fn every_validation_problem_is_reported_at_its_line() {
        let text = CANTILEVER
            .replacen("nodes = [1, 2]", "nodes = [1, 9]", 1)
            .replacen("e_pa = 210e9", "e_pa = -1.0", 1)
            .replace("components = 123456", "components = 1237");
        let e = load(&text).unwrap_err();
        let got = lines(&e);
        let line_of = |pat: &str| text.lines().position(|l| l.contains(pat)).unwrap() + 1;
        assert!(
            got.iter().any(|(l, m)| *l == line_of("nodes = [1, 9]")
                && m.contains("node 9, which is not defined")),
            "{got:?}"
        );
        assert!(
            got.iter()
                .any(|(l, m)| *l == line_of("e_pa = -1.0") && m.contains("e_pa must be positive")),
            "{got:?}"
        );
        assert!(
            got.iter()
                .any(|(l, m)| *l == line_of("components = 1237") && m.contains("spc")),
            "{got:?}"
        );
        assert_eq!(got.len(), 3, "{got:?}");
    }

    #[test]
    fn cb_needs_exactly_one_mode_selection_and_known_boundary() {
        let text = format!(
            "{CANTILEVER}[components.cb]\nboundary = [\"2 123456\", \"7 1\"]\nmodes = 2\ncutoff_hz = 10.0\n"
        );
        let got = lines(&load(&text).unwrap_err());
        assert!(got.iter().any(|(_, m)| m.contains("not both")), "{got:?}");
        assert!(
            got.iter()
                .any(|(_, m)| m.contains("dof 7.1 is not in the component")
                    || m.contains("7") && m.contains("not in the component")),
            "{got:?}"
        );
    }

    #[test]
    fn channels_must_name_known_components_and_nodes() {
        let text = format!(
            "{CANTILEVER}[[sensors]]\nname = \"tip\"\nkind = \"translation\"\ncomponent = \"bar\"\nnode = 8\ndirection = \"q\"\nmeasure = \"acceleration\"\n[[forces]]\nname = \"f\"\nkind = \"force\"\ncomponent = \"frame\"\nnode = 3\ndirection = [0, 0, 0]\n"
        );
        let got = lines(&load(&text).unwrap_err());
        let msgs: Vec<&str> = got.iter().map(|(_, m)| m.as_str()).collect();
        assert!(msgs.iter().any(|m| m.contains("has no node 8")), "{msgs:?}");
        assert!(
            msgs.iter().any(|m| m.contains("`q` is not x, y or z")),
            "{msgs:?}"
        );
        assert!(
            msgs.iter().any(|m| m.contains("unknown component `frame`")),
            "{msgs:?}"
        );
        assert!(msgs.iter().any(|m| m.contains("zero vector")), "{msgs:?}");
    }

    #[test]
    fn cb_with_all_modes_reproduces_the_full_frequencies() {
        // Boundary at the middle node; the interior (tip node) has 6 dofs with mass.
        let text = format!("{CANTILEVER}[components.cb]\nboundary = \"2 123456\"\nmodes = 6\n");
        let s = load(&text).unwrap();
        let full = structure_modes(&s, Reduction::Full).unwrap();
        let red = structure_modes(&s, Reduction::AsSpecified).unwrap();
        assert_eq!(full.len(), red.len());
        for (a, b) in full.freq_hz.iter().zip(&red.freq_hz) {
            assert!((a - b).abs() <= 1e-8 * a, "{a} vs {b}");
        }
        // Guyan (0 modes): every frequency an upper bound.
        let g = structure_modes(&s, Reduction::Modes(0)).unwrap();
        for (i, f) in g.freq_hz.iter().enumerate() {
            assert!(*f >= full.freq_hz[i] * (1.0 - 1e-10));
        }
    }

    #[test]
    fn the_documented_example_loads_and_exports() {
        let doc = include_str!("../../../docs/structure-format.md");
        let start = doc.find("```toml\n").unwrap() + 8;
        let end = start + doc[start..].find("```").unwrap();
        let s = load(&doc[start..end]).unwrap();
        assert!(s.components[0].cb.is_some());
        let (ss, axes) = structure_plant(&s).unwrap();
        assert_eq!(axes, vec!["z".to_string()]);
        assert_eq!(ss.outputs()[0].name, "tip.az");
        assert_eq!(ss.inputs()[0].name, "tip.fz");
    }

    #[test]
    fn a_matrix_component_reads_its_files_relative_to_the_structure() {
        let dir = tempfile::tempdir().unwrap();
        // Two masses (1 kg, 2 kg) on springs 100 N/m (to ground) and 50 N/m (between).
        std::fs::write(
            dir.path().join("k.mtx"),
            "%%MatrixMarket matrix array real general\n2 2\n150\n-50\n-50\n50\n",
        )
        .unwrap();
        std::fs::write(
            dir.path().join("m.mtx"),
            "%%MatrixMarket matrix array real general\n2 2\n1\n0\n0\n2\n",
        )
        .unwrap();
        std::fs::write(dir.path().join("dofs.csv"), "grid,component\n1,3\n2,3\n").unwrap();
        let text = r#"
[[components]]
name = "pair"
kind = "matrices"
k = "k.mtx"
m = "m.mtx"
dof_map = "dofs.csv"
"#;
        let file = dir.path().join("pair.toml");
        let s = load_structure(&file, text).unwrap();
        let modes = structure_modes(&s, Reduction::Full).unwrap();
        // det(K − λM) = 2λ² − 350λ + 5000 = 0.
        let disc = (350.0f64 * 350.0 - 4.0 * 2.0 * 5000.0).sqrt();
        let want = [(350.0 - disc) / 4.0, (350.0 + disc) / 4.0];
        for (l, w) in modes.lambda.iter().zip(want) {
            assert!((l - w).abs() < 1e-10 * w, "{l} vs {w}");
        }
        // A wrong OP4 reference and a missing map are both reported, each at its key.
        let bad = text
            .replace("k.mtx", "k.op4")
            .replace("dofs.csv", "nodofs.csv");
        let got = lines(&load_structure(&file, &bad).unwrap_err());
        assert!(
            got.iter().any(|(l, m)| *l == 5 && m.contains(":NAME")),
            "{got:?}"
        );
        assert!(
            got.iter().any(|(l, m)| *l == 7 && m.contains("nodofs.csv")),
            "{got:?}"
        );
    }

    #[test]
    fn damping_kinds_and_their_keys_are_checked() {
        let base = format!("{CANTILEVER}[damping]\n");
        let ok = load(&format!(
            "{base}kind = \"rayleigh\"\nalpha_per_s = 0.1\nbeta_s = 1e-4\n"
        ))
        .unwrap();
        assert_eq!(
            ok.damping,
            Some(Damping::Rayleigh {
                alpha_per_s: 0.1,
                beta_s: 1e-4
            })
        );
        let got = lines(
            &load(&format!(
                "{base}kind = \"uniform\"\nzeta = -0.1\nbeta_s = 1.0\n"
            ))
            .unwrap_err(),
        );
        let msgs: Vec<&str> = got.iter().map(|(_, m)| m.as_str()).collect();
        assert!(
            msgs.iter().any(|m| m.contains("`beta_s` does not belong")),
            "{msgs:?}"
        );
        assert!(
            msgs.iter()
                .any(|m| m.contains("damping.zeta must be non-negative")),
            "{msgs:?}"
        );
        let got = lines(&load(&format!("{base}kind = \"per_mode\"\n")).unwrap_err());
        assert!(got[0].1.contains("needs zetas"), "{got:?}");
    }

    #[test]
    fn rods_and_bushings_need_one_stiffness_form() {
        let text = r#"
[[components]]
name = "strut"
kind = "elements"
nodes = [{ id = 1, xyz_m = [0.0, 0.0, 0.0] }, { id = 2, xyz_m = [0.0, 0.0, 1.0] }]
rods = [{ id = 1, nodes = [1, 2], k_n_m = 1e6, e_pa = 7e10 }]
bushings = [{ id = 1, nodes = [2], location = "point" }, { id = 2, nodes = [1, 2], k = [1.0, 2.0] }]
masses = [{ id = 1, node = 2, mass_kg = 3.0, mass_model = "x" }]
"#;
        // `mass_model` is not a key of masses: a syntax error at its line.
        match load(text).unwrap_err() {
            StructureError::Syntax { line, message, .. } => {
                assert_eq!(line, 8);
                assert!(message.contains("mass_model"), "{message}");
            }
            other => panic!("{other}"),
        }
        let text = text.replace(", mass_model = \"x\"", "");
        let got = lines(&load(&text).unwrap_err());
        let msgs: Vec<&str> = got.iter().map(|(_, m)| m.as_str()).collect();
        assert!(
            msgs.iter()
                .any(|m| m.contains("rod 1: give either k_n_m or both")),
            "{msgs:?}"
        );
        assert!(
            msgs.iter().any(|m| m.contains("bushing 1: give either k")),
            "{msgs:?}"
        );
        assert!(
            msgs.iter().any(|m| m.contains("bushing 2: k needs 6")),
            "{msgs:?}"
        );
        assert!(got.iter().all(|(l, _)| *l == 6 || *l == 7), "{got:?}");
    }

    #[test]
    fn plant_of_a_spring_mass_has_the_closed_form_static_gain() {
        // 2 kg on 800 N/m in x: ω = 20 rad/s; static displacement per newton 1/800 m.
        let text = r#"
[[components]]
name = "sdof"
kind = "elements"
nodes = [{ id = 1, xyz_m = [0.0, 0.0, 0.0] }]
bushings = [{ id = 1, nodes = [1], k = [800.0, 1e5, 1e5, 0.0, 0.0, 0.0] }]
masses = [{ id = 1, node = 1, mass_kg = 2.0 }]
[damping]
kind = "uniform"
zeta = 0.05
[export]
cutoff_hz = 1000.0
[[sensors]]
name = "m.dx"
kind = "translation"
component = "sdof"
node = 1
direction = "x"
measure = "displacement"
[[forces]]
name = "m.fx"
kind = "force"
component = "sdof"
node = 1
direction = "x"
"#;
        let s = load(text).unwrap();
        let mm = export_structure(&s).unwrap();
        assert!((mm.omega_rad_s[0] - 20.0).abs() < 1e-9);
        let (ss, axes) = structure_plant(&s).unwrap();
        assert_eq!(axes, vec!["x".to_string()]);
        // Static gain −C A⁻¹ B + D over the 2×2 blocks: Σ c_i b_i / ω_i².
        let (a, b, c) = (ss.a(), ss.b(), ss.c());
        let mut g = ss.d()[(0, 0)];
        for i in (0..ss.n_states()).step_by(2) {
            let w2 = -a[(i + 1, i)];
            g += c[(0, i)] * b[(i + 1, 0)] / w2;
        }
        assert!((g - 1.0 / 800.0).abs() < 1e-12, "{g}");
    }
}
