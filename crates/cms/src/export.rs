//! The modal state-space export with named force inputs and motion outputs.

use crate::elements::{cross3, norm3, scale3, sub3};
use crate::linalg::Chol;
use crate::modes::Modes;
use crate::{CmsError, Dof, ModesConfig, System};
use faer::{Mat, MatRef};
use rotorvib_ss::{Channel, Quantity, StateSpace};

/// A point of a component: node `grid` plus a rigid offset, m (the point moves with the node:
/// `u_p = t + θ × offset`).
#[derive(Debug, Clone, PartialEq)]
pub struct PointRef {
    /// Component name.
    pub component: String,
    /// Node id.
    pub grid: u64,
    /// Offset from the node, global axes, m.
    pub offset_m: [f64; 3],
}

impl PointRef {
    /// The node itself (no offset).
    pub fn node(component: &str, grid: u64) -> PointRef {
        PointRef {
            component: component.to_string(),
            grid,
            offset_m: [0.0; 3],
        }
    }
}

/// Which time derivative an output carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Measure {
    /// Displacement (m) or rotation (rad).
    Displacement,
    /// Velocity (m/s) or angular velocity (rad/s).
    Velocity,
    /// Acceleration (m/s²) or angular acceleration (rad/s²).
    Acceleration,
}

/// What an output measures.
#[derive(Debug, Clone, PartialEq)]
pub enum OutputKind {
    /// Translation of a point along a direction (normalised here; a strut's axis, or x/y/z).
    Translation {
        /// The point.
        point: PointRef,
        /// Direction, global axes, any length.
        direction: [f64; 3],
    },
    /// Rotation of a node about an axis.
    Rotation {
        /// The point (its offset does not change a rigid rotation).
        point: PointRef,
        /// Axis, global axes, any length.
        axis: [f64; 3],
    },
    /// Relative axial motion `(u_b − u_a)·e`, `e` the unit vector from a to b (extension
    /// positive).
    RelativeAxial {
        /// First end.
        a: PointRef,
        /// Second end.
        b: PointRef,
    },
}

/// An output channel.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputSpec {
    /// Channel name (unique).
    pub name: String,
    /// What is measured.
    pub kind: OutputKind,
    /// Displacement, velocity or acceleration.
    pub measure: Measure,
}

fn axis_vector(axis: char) -> Option<[f64; 3]> {
    match axis {
        'x' => Some([1.0, 0.0, 0.0]),
        'y' => Some([0.0, 1.0, 0.0]),
        'z' => Some([0.0, 0.0, 1.0]),
        _ => None,
    }
}

impl OutputSpec {
    /// A translation of node `grid` along x, y or z, named `node{grid}.{d|v|a}{axis}`
    /// (`node101.az`).
    ///
    /// # Errors
    /// [`CmsError::Channel`] for an axis other than x, y, z.
    pub fn node_translation(
        component: &str,
        grid: u64,
        axis: char,
        measure: Measure,
    ) -> Result<OutputSpec, CmsError> {
        let prefix = match measure {
            Measure::Displacement => "d",
            Measure::Velocity => "v",
            Measure::Acceleration => "a",
        };
        let name = format!("node{grid}.{prefix}{axis}");
        let direction = axis_vector(axis).ok_or_else(|| CmsError::Channel {
            channel: name.clone(),
            reason: format!("axis `{axis}` is not x, y or z"),
        })?;
        Ok(OutputSpec {
            name,
            kind: OutputKind::Translation {
                point: PointRef::node(component, grid),
                direction,
            },
            measure,
        })
    }

    /// A rotation of node `grid` about x, y or z, named `node{grid}.{r|vr|ar}{axis}`
    /// (`node101.rx`: rotation; `vrx`: angular velocity; `arx`: angular acceleration).
    ///
    /// # Errors
    /// [`CmsError::Channel`] for an axis other than x, y, z.
    pub fn node_rotation(
        component: &str,
        grid: u64,
        axis: char,
        measure: Measure,
    ) -> Result<OutputSpec, CmsError> {
        let prefix = match measure {
            Measure::Displacement => "r",
            Measure::Velocity => "vr",
            Measure::Acceleration => "ar",
        };
        let name = format!("node{grid}.{prefix}{axis}");
        let a = axis_vector(axis).ok_or_else(|| CmsError::Channel {
            channel: name.clone(),
            reason: format!("axis `{axis}` is not x, y or z"),
        })?;
        Ok(OutputSpec {
            name,
            kind: OutputKind::Rotation {
                point: PointRef::node(component, grid),
                axis: a,
            },
            measure,
        })
    }
}

/// A load on a point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Load {
    /// A force along a direction (normalised here): the input is the force in N.
    Force([f64; 3]),
    /// A moment about an axis (normalised here): the input is the moment in N·m.
    Moment([f64; 3]),
}

/// An input channel: a force or moment at a point. A force at an offset point also loads the
/// node's rotations (`m = offset × F`).
#[derive(Debug, Clone, PartialEq)]
pub struct InputSpec {
    /// Channel name (unique).
    pub name: String,
    /// Where it acts.
    pub point: PointRef,
    /// What it is.
    pub load: Load,
}

impl InputSpec {
    /// A force on node `grid` along x, y or z, named `node{grid}.f{axis}` (`node101.fz`).
    ///
    /// # Errors
    /// [`CmsError::Channel`] for an axis other than x, y, z.
    pub fn node_force(component: &str, grid: u64, axis: char) -> Result<InputSpec, CmsError> {
        Self::node_load(component, grid, axis, true)
    }

    /// A moment on node `grid` about x, y or z, named `node{grid}.m{axis}` (`node101.mx`).
    ///
    /// # Errors
    /// [`CmsError::Channel`] for an axis other than x, y, z.
    pub fn node_moment(component: &str, grid: u64, axis: char) -> Result<InputSpec, CmsError> {
        Self::node_load(component, grid, axis, false)
    }

    fn node_load(
        component: &str,
        grid: u64,
        axis: char,
        is_force: bool,
    ) -> Result<InputSpec, CmsError> {
        let name = format!("node{grid}.{}{axis}", if is_force { "f" } else { "m" });
        let v = axis_vector(axis).ok_or_else(|| CmsError::Channel {
            channel: name.clone(),
            reason: format!("axis `{axis}` is not x, y or z"),
        })?;
        Ok(InputSpec {
            name,
            point: PointRef::node(component, grid),
            load: if is_force {
                Load::Force(v)
            } else {
                Load::Moment(v)
            },
        })
    }
}

/// Modal damping.
#[derive(Debug, Clone, PartialEq)]
pub enum Damping {
    /// The same damping ratio ζ for every mode.
    Uniform(f64),
    /// One ζ per kept mode, in ascending frequency order (rigid-body modes included).
    PerMode(Vec<f64>),
    /// Rayleigh `C = αM + βK`: `2ζ_iω_i = α + βω_i²`.
    Rayleigh {
        /// α, 1/s.
        alpha_per_s: f64,
        /// β, s.
        beta_s: f64,
    },
}

/// Export configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct ExportConfig {
    /// Keep the modes up to this frequency, Hz (rigid-body modes are always kept).
    pub cutoff_hz: f64,
    /// Modal damping.
    pub damping: Damping,
    /// Modes below this frequency are rigid-body modes (ω set to exactly 0), Hz.
    pub rigid_threshold_hz: f64,
    /// Add residual vectors for the inputs (NASTRAN's RESVEC): the static flexibility of the
    /// truncated modes at every input, as extra pseudo-modes after the kept modes.
    pub residual_vectors: bool,
    /// Frequencies at which the plant is compared with the full model (every mode of the
    /// system, solved densely), Hz; the result is [`ModalModel::truncation_error`].
    pub error_freq_hz: Vec<f64>,
}

/// The truncation error of the exported plant at one frequency: `G` the plant's transfer
/// matrix (outputs × inputs, with their measures), `G_full` that of the full model
/// `(K − ω²M + jω(C + C_modal))⁻¹` on every coordinate of the system, with `C_modal` the
/// modal damping of every mode written physically (`M Φ diag(2ζω) Φᵀ M`, a `PerMode` list
/// giving ζ = 0 to the modes past it).
#[derive(Debug, Clone, PartialEq)]
pub struct TruncationError {
    /// Frequency, Hz.
    pub freq_hz: f64,
    /// `‖G − G_full‖_F / ‖G_full‖_F`.
    pub rel_error: f64,
    /// `max |G_ij − G_full,ij| / max |G_full,ij|`.
    pub max_entry_rel_error: f64,
}

/// The exported plant with its modal data.
#[derive(Debug, Clone)]
pub struct ModalModel {
    /// `ẋ = Ax + Bu`, `y = Cx + Du`; states `(η_1, η̇_1, η_2, η̇_2, …)`.
    pub state_space: StateSpace,
    /// ω of each kept mode, rad/s (exactly 0 for rigid-body modes).
    pub omega_rad_s: Vec<f64>,
    /// ζ of each kept mode (Rayleigh: `(α/ω + βω)/2`, infinite for a rigid-body mode with
    /// α ≠ 0; see `two_zeta_omega`).
    pub zeta: Vec<f64>,
    /// `2ζω` of each kept mode, 1/s (the A-matrix entry, finite for rigid-body modes).
    pub two_zeta_omega: Vec<f64>,
    /// Rigid-body flags of the kept modes.
    pub rigid: Vec<bool>,
    /// The modal weight of every output on every kept mode (p × modes): the output's
    /// displacement or rotation per unit modal coordinate, whatever its measure (so an
    /// acceleration output is `Σ wᵢ η̈ᵢ`, rigid-body modes included).
    pub output_weights: Mat<f64>,
    /// The full modal solution the kept modes come from.
    pub modes: Modes,
    /// Number of residual pseudo-modes: the last `n_residual` entries of the modal data (their
    /// ω is the pseudo-frequency of the residual shape).
    pub n_residual: usize,
    /// The modal damping matrix `Ψᵀ C Ψ + diag(2ζω)` over the plant's modes and pseudo-modes
    /// Ψ (1/s) when the structure has discrete dampers (C ≠ 0); `None` when damping is modal
    /// only and A is block-diagonal.
    pub damping_matrix: Option<Mat<f64>>,
    /// The truncation error at each of [`ExportConfig::error_freq_hz`].
    pub truncation_error: Vec<TruncationError>,
    /// Non-fatal notes of the export (residual vectors dropped as already spanned).
    pub notes: Vec<String>,
}

/// Row over the global coordinates of the translation of `p` along unit `e`:
/// `u_p·e = e·t + θ·(offset × e)`.
fn translation_row(
    sys: &System,
    p: &PointRef,
    e: [f64; 3],
    channel: &str,
) -> Result<Vec<f64>, CmsError> {
    let c = sys.component_index(&p.component)?;
    let rxe = cross3(p.offset_m, e);
    let mut row = vec![0.0; sys.n_coords()];
    let coefs = [e[0], e[1], e[2], rxe[0], rxe[1], rxe[2]];
    add_rows(sys, c, p, &coefs, channel, &mut row)?;
    Ok(row)
}

fn rotation_row(
    sys: &System,
    p: &PointRef,
    a: [f64; 3],
    channel: &str,
) -> Result<Vec<f64>, CmsError> {
    let c = sys.component_index(&p.component)?;
    let mut row = vec![0.0; sys.n_coords()];
    add_rows(
        sys,
        c,
        p,
        &[0.0, 0.0, 0.0, a[0], a[1], a[2]],
        channel,
        &mut row,
    )?;
    Ok(row)
}

fn add_rows(
    sys: &System,
    c: usize,
    p: &PointRef,
    coefs: &[f64; 6],
    channel: &str,
    row: &mut [f64],
) -> Result<(), CmsError> {
    let comp = &sys.components[c];
    for (k, &w) in coefs.iter().enumerate() {
        if w == 0.0 {
            continue;
        }
        let dof = Dof::new(p.grid, k as u8 + 1);
        let r = comp.recovery_row(dof).map_err(|e| match e {
            CmsError::UnknownDof { reason, .. } if reason.starts_with("removed") => {
                CmsError::UndefinedMotion {
                    channel: channel.into(),
                    component: comp.name().to_string(),
                    dof,
                }
            }
            CmsError::UnknownDof { reason, .. } => CmsError::Channel {
                channel: channel.into(),
                reason: format!("dof {dof} of `{}` is {reason}", comp.name()),
            },
            other => other,
        })?;
        for (j, v) in r.into_iter().enumerate() {
            row[sys.local[c][j]] += w * v;
        }
    }
    Ok(())
}

fn unit(v: [f64; 3], channel: &str) -> Result<[f64; 3], CmsError> {
    let n = norm3(v);
    if !(n.is_finite() && n > 0.0) {
        return Err(CmsError::Channel {
            channel: channel.into(),
            reason: "direction must be finite and non-zero".into(),
        });
    }
    Ok(scale3(v, 1.0 / n))
}

fn point_xyz(sys: &System, p: &PointRef, channel: &str) -> Result<[f64; 3], CmsError> {
    let c = sys.component_index(&p.component)?;
    let x = sys.components[c]
        .node_xyz(p.grid)
        .ok_or_else(|| CmsError::Channel {
            channel: channel.into(),
            reason: format!(
                "node {} of `{}` has no coordinates; a relative axial channel needs them",
                p.grid, p.component
            ),
        })?;
    Ok([
        x[0] + p.offset_m[0],
        x[1] + p.offset_m[1],
        x[2] + p.offset_m[2],
    ])
}

/// Exports a modal state space of the system.
///
/// Modes `K φ = ω² M φ` (M-orthonormal) up to `cutoff_hz`, rigid-body modes included with ω
/// set to exactly 0. Per mode, `η̈ + 2ζω η̇ + ω² η = φᵀ g u`, with states ordered
/// `(η_i, η̇_i)`, so A is block-diagonal with blocks `[[0, 1], [−ω_i², −2ζ_iω_i]]`. An output
/// with recovery row c (through the Craig–Bampton transformation, so interior points are exact
/// to the modes kept) gives displacement `Σ cφ_i η_i`, velocity `Σ cφ_i η̇_i`, acceleration
/// `Σ cφ_i(−ω_i² η_i − 2ζ_iω_i η̇_i) + Σ cφ_i φ_iᵀ g u` (the D term).
///
/// With `residual_vectors`, the static flexibility of the truncated elastic modes at the
/// inputs is added as pseudo-modes after the kept ones (see `residual_shapes`): the same 2×2
/// blocks, so the plant stays proper for every measure. With discrete dampers in the system
/// (C ≠ 0) the modal damping is the full matrix `C_q = ΨᵀCΨ + diag(2ζω)` over the modes and
/// pseudo-modes Ψ, A's velocity rows read `−C_q` and A is no longer block-diagonal
/// ([`ModalModel::damping_matrix`]). At each of `error_freq_hz` the plant is compared with the
/// full model ([`TruncationError`]).
///
/// # Errors
/// [`CmsError::Channel`] for a bad direction or node, [`CmsError::UndefinedMotion`] for a
/// channel on a removed DOF, [`CmsError::BadValue`] for bad damping or cutoff (a `PerMode`
/// list of the wrong length names both counts), the errors of the eigenproblem, and
/// [`CmsError::StateSpace`] for duplicate or invalid channel names.
///
/// ```
/// use rotorvib_cms::*;
/// // 1 kg on 100 N/m in x (ω = 10 rad/s), stiffer in y and z.
/// let mut model = Model::default();
/// model.nodes = vec![Node::new(1, [0.0; 3])];
/// model.bushings.push(Bushing::diagonal(1, 1, None, [100.0, 1e4, 1e4, 0.0, 0.0, 0.0], BushingLocation::NodeA));
/// model.masses.push(LumpedMass::point(1, 1, 1.0));
/// let sys = System::single(model.build("sdof").unwrap());
/// let out = OutputSpec::node_translation("sdof", 1, 'x', Measure::Displacement).unwrap();
/// let inp = InputSpec::node_force("sdof", 1, 'x').unwrap();
/// let cfg = ExportConfig { cutoff_hz: 1e3, damping: Damping::Uniform(0.02), rigid_threshold_hz: 1e-3,
///     residual_vectors: false, error_freq_hz: vec![] };
/// let mm = export_state_space(&sys, &[out], &[inp], &cfg).unwrap();
/// // x, y, z modes (the rotations have neither stiffness nor mass and are removed).
/// assert_eq!(mm.state_space.n_states(), 6);
/// assert!((mm.omega_rad_s[0] - 10.0).abs() < 1e-10);
/// ```
pub fn export_state_space(
    system: &System,
    outputs: &[OutputSpec],
    inputs: &[InputSpec],
    cfg: &ExportConfig,
) -> Result<ModalModel, CmsError> {
    if !(cfg.cutoff_hz.is_finite() && cfg.cutoff_hz >= 0.0) {
        return Err(CmsError::BadValue {
            what: "state-space export".into(),
            reason: format!("cutoff_hz must be non-negative, got {}", cfg.cutoff_hz),
        });
    }
    let modes = system.modes(&ModesConfig {
        rigid_threshold_hz: cfg.rigid_threshold_hz,
    })?;
    for &f in &cfg.error_freq_hz {
        if !(f.is_finite() && f > 0.0) {
            return Err(CmsError::BadValue {
                what: "state-space export".into(),
                reason: format!("a truncation-error frequency must be positive, got {f} Hz"),
            });
        }
    }
    let kept: Vec<usize> = (0..modes.len())
        .filter(|&i| modes.rigid[i] || modes.freq_hz[i] <= cfg.cutoff_hz)
        .collect();
    let nk = kept.len();
    // Physical rows.
    let mut out_rows = Vec::with_capacity(outputs.len());
    let mut out_ch = Vec::with_capacity(outputs.len());
    for o in outputs {
        let (row, rotational) = match &o.kind {
            OutputKind::Translation { point, direction } => {
                let e = unit(*direction, &o.name)?;
                (translation_row(system, point, e, &o.name)?, false)
            }
            OutputKind::Rotation { point, axis } => {
                let e = unit(*axis, &o.name)?;
                (rotation_row(system, point, e, &o.name)?, true)
            }
            OutputKind::RelativeAxial { a, b } => {
                let xa = point_xyz(system, a, &o.name)?;
                let xb = point_xyz(system, b, &o.name)?;
                let e = unit(sub3(xb, xa), &o.name).map_err(|_| CmsError::Channel {
                    channel: o.name.clone(),
                    reason: "the two points coincide: no axis".into(),
                })?;
                let ra = translation_row(system, a, e, &o.name)?;
                let rb = translation_row(system, b, e, &o.name)?;
                (rb.iter().zip(&ra).map(|(p, q)| p - q).collect(), false)
            }
        };
        let q = match (o.measure, rotational) {
            (Measure::Displacement, false) => Quantity::Displacement,
            (Measure::Velocity, false) => Quantity::Velocity,
            (Measure::Acceleration, false) => Quantity::Acceleration,
            (Measure::Displacement, true) => Quantity::Rotation,
            (Measure::Velocity, true) => Quantity::AngularVelocity,
            (Measure::Acceleration, true) => Quantity::AngularAcceleration,
        };
        out_rows.push(row);
        out_ch.push(Channel::new(o.name.clone(), q));
    }
    let mut in_rows = Vec::with_capacity(inputs.len());
    let mut in_ch = Vec::with_capacity(inputs.len());
    for inp in inputs {
        let (row, q) = match inp.load {
            Load::Force(d) => (
                translation_row(system, &inp.point, unit(d, &inp.name)?, &inp.name)?,
                Quantity::Force,
            ),
            Load::Moment(d) => (
                rotation_row(system, &inp.point, unit(d, &inp.name)?, &inp.name)?,
                Quantity::Moment,
            ),
        };
        in_rows.push(row);
        in_ch.push(Channel::new(inp.name.clone(), q));
    }
    let n = system.n_coords();
    let rows_out = Mat::from_fn(out_rows.len(), n, |r, c| out_rows[r][c]);
    let g = Mat::from_fn(n, in_rows.len(), |r, c| in_rows[c][r]);
    let phik = Mat::from_fn(n, nk, |a, c| modes.shapes[(a, kept[c])]);
    let mut notes = Vec::new();
    let (xr, lam_r) = if cfg.residual_vectors {
        residual_shapes(system, &modes, g.as_ref(), phik.as_ref(), &mut notes)?
    } else {
        (Mat::zeros(n, 0), Vec::new())
    };
    let nr = lam_r.len();
    let nt = nk + nr;
    let phi = Mat::from_fn(n, nt, |a, c| {
        if c < nk {
            phik[(a, c)]
        } else {
            xr[(a, c - nk)]
        }
    });
    drop(phik);
    let mut omega: Vec<f64> = kept
        .iter()
        .map(|&i| {
            if modes.rigid[i] {
                0.0
            } else {
                modes.omega_rad_s[i]
            }
        })
        .collect();
    omega.extend(lam_r.iter().map(|l| l.max(0.0).sqrt()));
    let (zeta, tzw) = modal_damping(&cfg.damping, &omega, nk, cfg.cutoff_hz)?;
    // Discrete dampers: the modal damping matrix over the plant's modes and pseudo-modes.
    let cmat = system.c().map(|c| {
        let mut x = phi.transpose() * c * &phi;
        crate::linalg::symmetrize(&mut x);
        for i in 0..nt {
            x[(i, i)] += tzw[i];
        }
        x
    });
    let cphi = &rows_out * &phi; // p × nt
    let phitb = phi.transpose() * &g; // nt × m
    let (p, m) = (outputs.len(), inputs.len());
    let mut a = Mat::zeros(2 * nt, 2 * nt);
    let mut b = Mat::zeros(2 * nt, m);
    let mut c = Mat::zeros(p, 2 * nt);
    let mut d = Mat::zeros(p, m);
    for i in 0..nt {
        a[(2 * i, 2 * i + 1)] = 1.0;
        a[(2 * i + 1, 2 * i)] = -omega[i] * omega[i];
        match &cmat {
            None => a[(2 * i + 1, 2 * i + 1)] = -tzw[i],
            Some(cm) => {
                for j in 0..nt {
                    a[(2 * i + 1, 2 * j + 1)] = -cm[(i, j)];
                }
            }
        }
        for j in 0..m {
            b[(2 * i + 1, j)] = phitb[(i, j)];
        }
    }
    for (o, spec) in outputs.iter().enumerate() {
        for i in 0..nt {
            let v = cphi[(o, i)];
            match spec.measure {
                Measure::Displacement => c[(o, 2 * i)] = v,
                Measure::Velocity => c[(o, 2 * i + 1)] = v,
                Measure::Acceleration => {
                    c[(o, 2 * i)] = -omega[i] * omega[i] * v;
                    match &cmat {
                        None => c[(o, 2 * i + 1)] = -tzw[i] * v,
                        Some(cm) => {
                            for j in 0..nt {
                                c[(o, 2 * j + 1)] -= v * cm[(i, j)];
                            }
                        }
                    }
                    for j in 0..m {
                        d[(o, j)] += v * phitb[(i, j)];
                    }
                }
            }
        }
    }
    let measures: Vec<Measure> = outputs.iter().map(|o| o.measure).collect();
    let truncation_error = if cfg.error_freq_hz.is_empty() {
        Vec::new()
    } else {
        let full = FullModel::new(system, &modes, &kept, &cfg.damping, rows_out, g)?;
        let plant = ModalPieces {
            omega: &omega,
            tzw: &tzw,
            cmat: cmat.as_ref(),
            cphi: &cphi,
            phitb: &phitb,
        };
        cfg.error_freq_hz
            .iter()
            .map(|&f| full.error_at(&plant, &measures, f))
            .collect::<Result<Vec<_>, _>>()?
    };
    let state_space = StateSpace::new(a, b, c, d, in_ch, out_ch)
        .map_err(|e| CmsError::StateSpace(e.to_string()))?;
    let mut rigid: Vec<bool> = kept.iter().map(|&i| modes.rigid[i]).collect();
    rigid.extend(std::iter::repeat_n(false, nr));
    Ok(ModalModel {
        state_space,
        omega_rad_s: omega,
        zeta,
        two_zeta_omega: tzw,
        rigid,
        output_weights: cphi,
        modes,
        n_residual: nr,
        damping_matrix: cmat,
        truncation_error,
        notes,
    })
}

/// ζ and `2ζω` of every mode of the plant (`nk` kept modes, then the residual pseudo-modes).
fn modal_damping(
    damping: &Damping,
    omega: &[f64],
    nk: usize,
    cutoff_hz: f64,
) -> Result<(Vec<f64>, Vec<f64>), CmsError> {
    let bad = |reason: String| CmsError::BadValue {
        what: "damping".into(),
        reason,
    };
    match damping {
        Damping::Uniform(z) => {
            if !(z.is_finite() && *z >= 0.0) {
                return Err(bad(format!("ζ must be non-negative, got {z}")));
            }
            Ok(omega.iter().map(|w| (*z, 2.0 * z * w)).unzip())
        }
        Damping::PerMode(zs) => {
            if zs.len() != omega.len() {
                let nr = omega.len() - nk;
                let extra = if nr > 0 {
                    format!(" and {nr} residual pseudo-modes after them")
                } else {
                    String::new()
                };
                return Err(bad(format!(
                    "{} damping ratios given for {nk} kept modes (cutoff {cutoff_hz} Hz){extra}",
                    zs.len(),
                )));
            }
            if let Some(z) = zs.iter().find(|z| !(z.is_finite() && **z >= 0.0)) {
                return Err(bad(format!("ζ must be non-negative, got {z}")));
            }
            Ok(zs.iter().zip(omega).map(|(z, w)| (*z, 2.0 * z * w)).unzip())
        }
        Damping::Rayleigh {
            alpha_per_s,
            beta_s,
        } => {
            if !(alpha_per_s.is_finite()
                && beta_s.is_finite()
                && *alpha_per_s >= 0.0
                && *beta_s >= 0.0)
            {
                return Err(bad("Rayleigh α and β must be non-negative".into()));
            }
            Ok(omega
                .iter()
                .map(|w| {
                    let c = alpha_per_s + beta_s * w * w;
                    let z = if *w > 0.0 {
                        c / (2.0 * w)
                    } else if c == 0.0 {
                        0.0
                    } else {
                        f64::INFINITY
                    };
                    (z, c)
                })
                .unzip())
        }
    }
}

/// Residual shapes for the loads `g` (n × m): the static response of the elastic modes,
/// `x = K⁺ g` minus its part on the kept modes, M-orthonormalised and diagonalised among
/// themselves (see `cb::residual_vectors`, which they share).
///
/// A free structure has a singular K: the load is first made self-equilibrated (inertia
/// relief, `g_e = g − M Φ_r Φ_rᵀ g` with the M-orthonormal rigid-body modes Φ_r) and solved on
/// `A = K + M Φ_r Φ_rᵀ M`, which is positive definite and equals K on the elastic modes
/// (`A φ = ω² M φ`) and M on the rigid ones, so `A⁻¹ g_e = Σ_elastic φ φᵀ g / ω²` exactly.
fn residual_shapes(
    system: &System,
    modes: &Modes,
    g: MatRef<'_, f64>,
    phik: MatRef<'_, f64>,
    notes: &mut Vec<String>,
) -> Result<(Mat<f64>, Vec<f64>), CmsError> {
    let (k, m) = (system.k(), system.m());
    let n = system.n_coords();
    let rig: Vec<usize> = (0..modes.len()).filter(|&i| modes.rigid[i]).collect();
    let phir = Mat::from_fn(n, rig.len(), |a, c| modes.shapes[(a, rig[c])]);
    let mphir = m * &phir;
    let a = k + &mphir * mphir.transpose();
    let labels = system.labels();
    let chol = Chol::new(a.as_ref()).map_err(|j| CmsError::Singular {
        component: "assembled system".into(),
        context: "stiffness of the residual vectors (K plus the rigid-body modes' mass)".into(),
        motion: format!(
            "{} is not held by the stiffness nor a rigid-body mode (a mechanism above rigid_threshold_hz)",
            labels.get(j).map_or("a coordinate", String::as_str)
        ),
    })?;
    let solve = |x: MatRef<'_, f64>| {
        let fe = x - &mphir * (phir.transpose() * x);
        chol.solve(fe.as_ref())
    };
    let (xr, lam) = crate::cb::residual_vectors(
        "state-space export",
        g.to_owned(),
        &solve,
        &|x| k * x,
        &|x| m * x,
        phik,
        notes,
    )?;
    Ok((xr, lam))
}

/// The plant's modal data, for its transfer matrix at one frequency.
struct ModalPieces<'a> {
    omega: &'a [f64],
    tzw: &'a [f64],
    cmat: Option<&'a Mat<f64>>,
    cphi: &'a Mat<f64>,
    phitb: &'a Mat<f64>,
}

/// The full model of the system for the truncation error: K, M, the physical damping plus
/// every mode's modal damping, and the output and input rows.
struct FullModel<'a> {
    k: &'a Mat<f64>,
    m: &'a Mat<f64>,
    c: Mat<f64>,
    rows_out: Mat<f64>,
    g: Mat<f64>,
}

impl<'a> FullModel<'a> {
    fn new(
        system: &'a System,
        modes: &Modes,
        kept: &[usize],
        damping: &Damping,
        rows_out: Mat<f64>,
        g: Mat<f64>,
    ) -> Result<FullModel<'a>, CmsError> {
        let n = system.n_coords();
        let nm = modes.len();
        let omega: Vec<f64> = (0..nm)
            .map(|i| {
                if modes.rigid[i] {
                    0.0
                } else {
                    modes.omega_rad_s[i]
                }
            })
            .collect();
        // Every mode's 2ζω; a per-mode list covers the kept modes only, the others get none.
        let coef: Vec<f64> = match damping {
            Damping::PerMode(zs) => {
                let mut c = vec![0.0; nm];
                for (pos, &i) in kept.iter().enumerate() {
                    c[i] = 2.0 * zs.get(pos).copied().unwrap_or(0.0) * omega[i];
                }
                c
            }
            other => modal_damping(other, &omega, nm, 0.0)?.1,
        };
        let mphi = system.m() * &modes.shapes;
        let scaled = Mat::from_fn(n, nm, |a, j| mphi[(a, j)] * coef[j]);
        let mut c = &scaled * mphi.transpose();
        if let Some(cp) = system.c() {
            c += cp;
        }
        Ok(FullModel {
            k: system.k(),
            m: system.m(),
            c,
            rows_out,
            g,
        })
    }

    fn error_at(
        &self,
        plant: &ModalPieces<'_>,
        measures: &[Measure],
        freq_hz: f64,
    ) -> Result<TruncationError, CmsError> {
        use faer::c64;
        use faer::linalg::solvers::Solve;
        let w = 2.0 * std::f64::consts::PI * freq_hz;
        let n = self.k.nrows();
        let z = Mat::<c64>::from_fn(n, n, |i, j| {
            c64::new(self.k[(i, j)] - w * w * self.m[(i, j)], w * self.c[(i, j)])
        });
        let rhs = Mat::<c64>::from_fn(n, self.g.ncols(), |i, j| c64::new(self.g[(i, j)], 0.0));
        let x = z.partial_piv_lu().solve(&rhs);
        let rows = Mat::<c64>::from_fn(self.rows_out.nrows(), n, |i, j| {
            c64::new(self.rows_out[(i, j)], 0.0)
        });
        let full = &rows * &x;
        let nt = plant.omega.len();
        let zq = Mat::<c64>::from_fn(nt, nt, |i, j| {
            let damp = match plant.cmat {
                Some(cm) => cm[(i, j)],
                None if i == j => plant.tzw[i],
                None => 0.0,
            };
            let stiff = if i == j {
                plant.omega[i] * plant.omega[i] - w * w
            } else {
                0.0
            };
            c64::new(stiff, w * damp)
        });
        let rq = Mat::<c64>::from_fn(nt, plant.phitb.ncols(), |i, j| {
            c64::new(plant.phitb[(i, j)], 0.0)
        });
        let hq = zq.partial_piv_lu().solve(&rq);
        let cq = Mat::<c64>::from_fn(plant.cphi.nrows(), nt, |i, j| {
            c64::new(plant.cphi[(i, j)], 0.0)
        });
        let trunc = &cq * &hq;
        let (mut num, mut den, mut dmax, mut fmax) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for (o, meas) in measures.iter().enumerate() {
            let s = match meas {
                Measure::Displacement => c64::new(1.0, 0.0),
                Measure::Velocity => c64::new(0.0, w),
                Measure::Acceleration => c64::new(-w * w, 0.0),
            };
            for j in 0..full.ncols() {
                let f = full[(o, j)] * s;
                let t = trunc[(o, j)] * s;
                let e = (t - f).norm();
                num += e * e;
                den += f.norm_sqr();
                dmax = dmax.max(e);
                fmax = fmax.max(f.norm());
            }
        }
        let ratio = |a: f64, b: f64| if b > 0.0 { a / b } else { a };
        Ok(TruncationError {
            freq_hz,
            rel_error: ratio(num.sqrt(), den.sqrt()),
            max_entry_rel_error: ratio(dmax, fmax),
        })
    }
}
