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

use crate::diag::{Diagnostic, format_diagnostics};
use rotorvib_cms::{
    CbConfig, CmsError, Component, Damping, ExportConfig, InputSpec, JoinConfig, ModalModel,
    ModeSelection, Modes, ModesConfig, OutputSpec, System, assemble, craig_bampton,
    export_state_space,
};
use rotorvib_ss::StateSpace;
use serde::Deserialize;
use std::path::PathBuf;
use toml::Spanned;

mod elements;
mod load;
#[cfg(test)]
mod tests;
use elements::*;
use load::*;
pub use load::{load_structure, read_dof_map_source, read_matrix_source};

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
    /// Axial viscous damping in parallel with the rod, N·s/m (a dashpot; none when omitted).
    pub c_n_s_m: Option<Spanned<f64>>,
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
    /// Diagonal viscous damping tx, ty, tz, rx, ry, rz (N·s/m, N·m·s/rad) in parallel with the
    /// stiffness, at the same point (a CBUSH's B); none when omitted.
    pub c: Option<Spanned<Vec<f64>>>,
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
    /// Add residual vectors for the forces (the static flexibility of the truncated modes as
    /// extra pseudo-modes); off when omitted.
    pub residual_vectors: Option<Spanned<bool>>,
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
    /// The finite elements it was built from (`kind = "elements"`), kept so that a design
    /// study can rebuild it with changed element properties; `None` for a matrix component.
    pub elements: Option<rotorvib_cms::Model>,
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
    /// Residual vectors for the forces in the exported plant.
    pub residual_vectors: bool,
    /// What the last export of the plant found (set by the scenario's plant builder).
    pub export_summary: Option<ExportSummary>,
    /// Output channels.
    pub outputs: Vec<OutputSpec>,
    /// Axis name of each output (`x`, `y`, `z`, `axial`, or the sensor's `axis`).
    pub output_axes: Vec<String>,
    /// Input channels.
    pub inputs: Vec<InputSpec>,
}

/// What the export of a structure plant found, for the run's output and `summary.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ExportSummary {
    /// Modes kept (rigid-body modes included).
    pub modes: usize,
    /// Residual pseudo-modes added after them.
    pub residual_pseudo_modes: usize,
    /// The plant carries a full modal damping matrix (discrete dampers).
    pub damping_matrix: bool,
    /// The truncation error against the full model at each frequency checked (N_b/rev).
    pub truncation_error: Vec<TruncationErrorSummary>,
}

/// One frequency of [`ExportSummary::truncation_error`].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TruncationErrorSummary {
    /// Frequency, Hz.
    pub freq_hz: f64,
    /// `‖G − G_full‖_F / ‖G_full‖_F` over every sensor and force.
    pub rel_error: f64,
    /// `max |G_ij − G_full,ij| / max |G_full,ij|`.
    pub max_entry_rel_error: f64,
}

impl ExportSummary {
    /// The summary of an exported plant.
    pub fn of(mm: &ModalModel) -> ExportSummary {
        ExportSummary {
            modes: mm.omega_rad_s.len() - mm.n_residual,
            residual_pseudo_modes: mm.n_residual,
            damping_matrix: mm.damping_matrix.is_some(),
            truncation_error: mm
                .truncation_error
                .iter()
                .map(|t| TruncationErrorSummary {
                    freq_hz: t.freq_hz,
                    rel_error: t.rel_error,
                    max_entry_rel_error: t.max_entry_rel_error,
                })
                .collect(),
        }
    }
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
    #[error("{source}")]
    Matrix {
        /// The matrix source as given (`k.op4:KAA`).
        source_spec: String,
        /// What went wrong (names the file and the place).
        source: Box<MatrixReadError>,
    },
}

/// Why a matrix (or DOF map) of a structure file could not be read: the reader's own error,
/// kept whole as the cause.
#[derive(Debug, thiserror::Error)]
pub enum MatrixReadError {
    /// The reference names no known format, or a multi-matrix file without the matrix.
    #[error(transparent)]
    Reference(#[from] rotorvib_io::MatrixSourceError),
    /// The file could not be read or parsed (the error names the file and the place).
    #[error(transparent)]
    Read(#[from] rotorvib_io::IoError),
    /// The file holds a complex matrix where a real one is needed.
    #[error("{}: the matrix must be real, the file holds complex values", path.display())]
    Complex {
        /// The file.
        path: PathBuf,
    },
}

// ---------------------------------------------------------------------------------------------
// Loading and validation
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
    let comps = model
        .components
        .iter()
        .enumerate()
        .map(|(i, sc)| reduce_component(model, i, &sc.component, reduction))
        .collect::<Result<Vec<_>, _>>()?;
    assemble_components(model, comps)
}

/// Component `index` of `model` as [`build_system`] uses it: `component` (the model's own, or
/// one rebuilt with changed element properties) reduced by the component's Craig–Bampton
/// settings as `reduction` says, or returned whole.
///
/// # Errors
/// [`StructureError::Build`] naming the component for a failed reduction.
pub fn reduce_component(
    model: &StructureModel,
    index: usize,
    component: &Component,
    reduction: Reduction,
) -> Result<Component, StructureError> {
    Ok(match (&model.components[index].cb, reduction) {
        (None, _) | (_, Reduction::Full) => component.clone(),
        (Some(cfg), Reduction::AsSpecified) => {
            craig_bampton(component, cfg)
                .map_err(model.build_err(format!(
                    "craig-bampton reduction of component `{}`",
                    component.name()
                )))?
                .reduced
        }
        (Some(cfg), Reduction::Modes(n)) => {
            let cfg = CbConfig {
                modes: ModeSelection::Count(n),
                ..cfg.clone()
            };
            craig_bampton(component, &cfg)
                .map_err(model.build_err(format!(
                    "craig-bampton reduction of component `{}` with {n} modes",
                    component.name()
                )))?
                .reduced
        }
    })
}

/// Joins the (reduced) components of `model`, one per component in file order, as its
/// `[assembly]` says.
///
/// # Errors
/// [`StructureError::Build`] for a failed assembly.
pub fn assemble_components(
    model: &StructureModel,
    mut comps: Vec<Component>,
) -> Result<System, StructureError> {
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
/// says (see `rotorvib_cms::export_state_space`), with residual vectors for the forces when
/// `[export] residual_vectors = true`, and the truncation error against the full model at each
/// of `error_freq_hz` (Hz; a scenario passes N_b/rev).
///
/// # Errors
/// [`StructureError::Missing`] without `[export]`, `[damping]`, sensors or forces;
/// [`StructureError::Build`] for a failed reduction, assembly, eigenproblem or channel.
pub fn export_structure(
    model: &StructureModel,
    error_freq_hz: &[f64],
) -> Result<ModalModel, StructureError> {
    let missing = |what: &str| StructureError::Missing {
        file: model.file.clone(),
        what: what.to_string(),
    };
    // Checked before the reductions and the eigenproblem, which cost far more.
    if model.cutoff_hz.is_none() {
        return Err(missing("the plant needs an [export] table with cutoff_hz"));
    }
    if model.damping.is_none() {
        return Err(missing("the plant needs a [damping] table"));
    }
    if model.outputs.is_empty() {
        return Err(missing("the plant needs at least one [[sensors]] entry"));
    }
    if model.inputs.is_empty() {
        return Err(missing("the plant needs at least one [[forces]] entry"));
    }
    let sys = build_system(model, Reduction::AsSpecified)?;
    export_system(model, &sys, error_freq_hz)
}

/// The modal state space of an assembled `sys` of `model` (see [`export_structure`]), with the
/// model's sensors, forces, damping and cutoff, and the truncation error at each of
/// `error_freq_hz` (Hz; none for an empty slice).
///
/// # Errors
/// As [`export_structure`].
pub fn export_system(
    model: &StructureModel,
    sys: &System,
    error_freq_hz: &[f64],
) -> Result<ModalModel, StructureError> {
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
    let cfg = ExportConfig {
        cutoff_hz,
        damping,
        rigid_threshold_hz: model.rigid_threshold_hz,
        residual_vectors: model.residual_vectors,
        error_freq_hz: error_freq_hz.to_vec(),
    };
    export_state_space(sys, &model.outputs, &model.inputs, &cfg)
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
    let mm = export_structure(model, &[])?;
    Ok((mm.state_space, model.output_axes.clone()))
}
