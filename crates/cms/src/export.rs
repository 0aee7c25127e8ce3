//! The modal state-space export with named force inputs and motion outputs.

use crate::elements::{cross3, norm3, scale3, sub3};
use crate::modes::Modes;
use crate::{CmsError, Dof, ModesConfig, System};
use faer::Mat;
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
/// let cfg = ExportConfig { cutoff_hz: 1e3, damping: Damping::Uniform(0.02), rigid_threshold_hz: 1e-3 };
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
    let kept: Vec<usize> = (0..modes.len())
        .filter(|&i| modes.rigid[i] || modes.freq_hz[i] <= cfg.cutoff_hz)
        .collect();
    let nk = kept.len();
    let omega: Vec<f64> = kept
        .iter()
        .map(|&i| {
            if modes.rigid[i] {
                0.0
            } else {
                modes.omega_rad_s[i]
            }
        })
        .collect();
    let (zeta, tzw): (Vec<f64>, Vec<f64>) = match &cfg.damping {
        Damping::Uniform(z) => {
            if !(z.is_finite() && *z >= 0.0) {
                return Err(CmsError::BadValue {
                    what: "damping".into(),
                    reason: format!("ζ must be non-negative, got {z}"),
                });
            }
            omega.iter().map(|w| (*z, 2.0 * z * w)).unzip()
        }
        Damping::PerMode(zs) => {
            if zs.len() != nk {
                return Err(CmsError::BadValue {
                    what: "damping".into(),
                    reason: format!(
                        "{} damping ratios given for {nk} kept modes (cutoff {} Hz)",
                        zs.len(),
                        cfg.cutoff_hz
                    ),
                });
            }
            if let Some(z) = zs.iter().find(|z| !(z.is_finite() && **z >= 0.0)) {
                return Err(CmsError::BadValue {
                    what: "damping".into(),
                    reason: format!("ζ must be non-negative, got {z}"),
                });
            }
            zs.iter()
                .zip(&omega)
                .map(|(z, w)| (*z, 2.0 * z * w))
                .unzip()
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
                return Err(CmsError::BadValue {
                    what: "damping".into(),
                    reason: "Rayleigh α and β must be non-negative".into(),
                });
            }
            omega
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
                .unzip()
        }
    };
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
    let phi = Mat::from_fn(n, nk, |a, c| modes.shapes[(a, kept[c])]);
    let rows_mat = |rows: &[Vec<f64>]| Mat::from_fn(rows.len(), n, |r, c| rows[r][c]);
    let cphi = rows_mat(&out_rows) * &phi; // p × nk
    let phitb = phi.transpose() * rows_mat(&in_rows).transpose(); // nk × m
    let (p, m) = (outputs.len(), inputs.len());
    let mut a = Mat::zeros(2 * nk, 2 * nk);
    let mut b = Mat::zeros(2 * nk, m);
    let mut c = Mat::zeros(p, 2 * nk);
    let mut d = Mat::zeros(p, m);
    for i in 0..nk {
        a[(2 * i, 2 * i + 1)] = 1.0;
        a[(2 * i + 1, 2 * i)] = -omega[i] * omega[i];
        a[(2 * i + 1, 2 * i + 1)] = -tzw[i];
        for j in 0..m {
            b[(2 * i + 1, j)] = phitb[(i, j)];
        }
    }
    for (o, spec) in outputs.iter().enumerate() {
        for i in 0..nk {
            let v = cphi[(o, i)];
            match spec.measure {
                Measure::Displacement => c[(o, 2 * i)] = v,
                Measure::Velocity => c[(o, 2 * i + 1)] = v,
                Measure::Acceleration => {
                    c[(o, 2 * i)] = -omega[i] * omega[i] * v;
                    c[(o, 2 * i + 1)] = -tzw[i] * v;
                    for j in 0..m {
                        d[(o, j)] += v * phitb[(i, j)];
                    }
                }
            }
        }
    }
    let state_space = StateSpace::new(a, b, c, d, in_ch, out_ch)
        .map_err(|e| CmsError::StateSpace(e.to_string()))?;
    let rigid = kept.iter().map(|&i| modes.rigid[i]).collect();
    Ok(ModalModel {
        state_space,
        omega_rad_s: omega,
        zeta,
        two_zeta_omega: tzw,
        rigid,
        output_weights: cphi,
        modes,
    })
}
