//! Normal modes of a component or an assembled system, with rigid-body modes classified.

use crate::component::rigid_residual;
use crate::linalg;
use crate::{CmsError, Component, Coord, System, component_name};
use faer::{Mat, MatRef};
use std::collections::HashMap;

/// How modes are classified.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModesConfig {
    /// Modes below this frequency are rigid-body modes, Hz (e.g. 0.01 Hz; stated in reports).
    pub rigid_threshold_hz: f64,
}

/// Normal modes `K φ = ω² M φ`, M-orthonormal (`Φᵀ M Φ = I`, `Φᵀ K Φ = diag(ω²)`).
#[derive(Debug, Clone)]
pub struct Modes {
    /// Eigenvalues λ = ω², rad²/s², ascending (rigid-body ones may be ±rounding).
    pub lambda: Vec<f64>,
    /// Circular frequencies `√max(λ, 0)`, rad/s.
    pub omega_rad_s: Vec<f64>,
    /// Frequencies, Hz.
    pub freq_hz: Vec<f64>,
    /// Mode shapes on the coordinates (n × modes).
    pub shapes: Mat<f64>,
    /// True for modes classified as rigid-body (below the threshold).
    pub rigid: Vec<bool>,
    /// The threshold used, Hz.
    pub rigid_threshold_hz: f64,
    /// For each rigid-body mode, `‖φ − R c‖_M / ‖φ‖_M` with `R c` its M-projection on the
    /// geometric rigid-body motions (rounding level when it is a true rigid motion); `None` for
    /// elastic modes or without geometry.
    pub rigid_fit: Vec<Option<f64>>,
    /// `K R = 0` residual of the structure (see [`crate::ComponentCheck::rigid_body_residual`]);
    /// `None` without geometry.
    pub rigid_body_residual: Option<f64>,
    /// Dominant motion of each mode: the DOF type with the largest share of kinetic energy
    /// and the node (or component mode) that carries most of it, e.g. `tz 83% (node 12)`.
    pub description: Vec<String>,
}

impl Modes {
    /// Number of modes.
    pub fn len(&self) -> usize {
        self.lambda.len()
    }
    /// True if there are no modes.
    pub fn is_empty(&self) -> bool {
        self.lambda.is_empty()
    }
    /// Number of rigid-body modes.
    pub fn n_rigid(&self) -> usize {
        self.rigid.iter().filter(|r| **r).count()
    }
}

/// One coordinate's grouping for descriptions: its DOF type and its owner.
pub(crate) struct CoordInfo {
    pub group: String,
    pub owner: String,
}

pub(crate) fn coord_info(component: Option<&str>, c: &Coord) -> CoordInfo {
    let prefix = component.map(|s| format!("{s} ")).unwrap_or_default();
    match c {
        Coord::Physical(d) => CoordInfo {
            group: component_name(d.component).to_string(),
            owner: format!("{prefix}node {}", d.grid),
        },
        Coord::Modal(i) => CoordInfo {
            group: "component modes".into(),
            owner: format!("{prefix}mode {}", i + 1),
        },
        Coord::Residual(i) => CoordInfo {
            group: "component modes".into(),
            owner: format!("{prefix}residual vector {}", i + 1),
        },
    }
}

pub(crate) fn compute_modes(
    name: &str,
    k: MatRef<'_, f64>,
    m: MatRef<'_, f64>,
    labels: &[String],
    info: &[CoordInfo],
    r: Option<MatRef<'_, f64>>,
    cfg: &ModesConfig,
) -> Result<Modes, CmsError> {
    if !(cfg.rigid_threshold_hz.is_finite() && cfg.rigid_threshold_hz >= 0.0) {
        return Err(CmsError::BadValue {
            what: "modes configuration".into(),
            reason: format!(
                "rigid_threshold_hz must be non-negative, got {}",
                cfg.rigid_threshold_hz
            ),
        });
    }
    let eig = linalg::gen_eig(k, m, name, labels)?;
    let nm = eig.lambda.len();
    let omega: Vec<f64> = eig.lambda.iter().map(|&l| l.max(0.0).sqrt()).collect();
    let freq: Vec<f64> = omega
        .iter()
        .map(|w| w / (2.0 * std::f64::consts::PI))
        .collect();
    let rigid: Vec<bool> = freq.iter().map(|&f| f < cfg.rigid_threshold_hz).collect();
    let phi = eig.phi;
    // Rigid fit: project each rigid mode on span(R) in the M inner product.
    let mut rigid_fit = vec![None; nm];
    if let Some(r) = r {
        let rtmr = r.transpose() * m * r;
        // R may be rank-deficient on a component with few DOFs (a single node's translations):
        // regularise by dropping the null directions of RᵀMR.
        let evd = rtmr.self_adjoint_eigen(faer::Side::Lower).ok();
        if let Some(evd) = evd {
            let smax = (0..6).map(|i| evd.S()[i].abs()).fold(0.0, f64::max);
            let keep: Vec<usize> = (0..6).filter(|&i| evd.S()[i] > 1e-10 * smax).collect();
            let v = evd.U();
            let rb = r * Mat::from_fn(6, keep.len(), |i, j| {
                v[(i, keep[j])] / evd.S()[keep[j]].sqrt()
            });
            // rb is M-orthonormal: projection is rb rbᵀ M φ.
            for i in 0..nm {
                if !rigid[i] {
                    continue;
                }
                let p = phi.col(i).to_owned();
                let pm = Mat::from_fn(p.nrows(), 1, |a, _| p[a]);
                let mp = m * &pm;
                let coef = rb.transpose() * &mp;
                let res = &pm - &rb * &coef;
                let num = (res.transpose() * m * &res)[(0, 0)].max(0.0).sqrt();
                let den = (pm.transpose() * &mp)[(0, 0)].max(f64::MIN_POSITIVE).sqrt();
                rigid_fit[i] = Some(num / den);
            }
        }
    }
    let rigid_body_residual = r.map(|r| rigid_residual(k, r));
    // Group indices once, so each mode costs O(n).
    let mut group_names: Vec<String> = Vec::new();
    let mut owner_names: Vec<String> = Vec::new();
    let mut group_of = Vec::with_capacity(info.len());
    let mut owner_of = Vec::with_capacity(info.len());
    {
        let mut gi: HashMap<&str, usize> = HashMap::new();
        let mut oi: HashMap<&str, usize> = HashMap::new();
        for inf in info {
            let g = *gi.entry(inf.group.as_str()).or_insert_with(|| {
                group_names.push(inf.group.clone());
                group_names.len() - 1
            });
            let o = *oi.entry(inf.owner.as_str()).or_insert_with(|| {
                owner_names.push(inf.owner.clone());
                owner_names.len() - 1
            });
            group_of.push(g);
            owner_of.push(o);
        }
    }
    let mut description = Vec::with_capacity(nm);
    let mphi = m * &phi;
    let mut gsum = vec![0.0; group_names.len()];
    let mut osum = vec![0.0; owner_names.len()];
    for i in 0..nm {
        gsum.iter_mut().for_each(|v| *v = 0.0);
        osum.iter_mut().for_each(|v| *v = 0.0);
        let mut total = 0.0;
        for a in 0..phi.nrows() {
            let e = phi[(a, i)] * mphi[(a, i)];
            total += e;
            gsum[group_of[a]] += e;
            osum[owner_of[a]] += e;
        }
        let best = (0..gsum.len()).max_by(|&a, &b| gsum[a].total_cmp(&gsum[b]));
        let owner = (0..osum.len()).max_by(|&a, &b| osum[a].total_cmp(&osum[b]));
        let kind = if rigid[i] { "rigid-body, " } else { "" };
        description.push(match (best, owner) {
            (Some(g), Some(o)) if total > 0.0 => format!(
                "{kind}{} {:.0}% (largest at {})",
                group_names[g],
                100.0 * gsum[g] / total,
                owner_names[o]
            ),
            _ => format!("{kind}no kinetic energy"),
        });
    }
    Ok(Modes {
        lambda: eig.lambda,
        omega_rad_s: omega,
        freq_hz: freq,
        shapes: phi,
        rigid,
        rigid_threshold_hz: cfg.rigid_threshold_hz,
        rigid_fit,
        rigid_body_residual,
        description,
    })
}

/// Normal modes of a component.
///
/// The whole spectrum of the dense problem is computed (one per DOF with mass); massless DOFs
/// are condensed statically and recovered. Rigid-body modes are those below
/// `cfg.rigid_threshold_hz` and are checked against the geometric rigid-body motions.
///
/// # Errors
/// [`CmsError::MassNotDefinite`], [`CmsError::Singular`] (massless DOFs without stiffness),
/// [`CmsError::Eigen`], [`CmsError::BadValue`] for a negative threshold.
///
/// ```
/// use rotorvib_cms::{normal_modes, Bushing, BushingLocation, LumpedMass, Model, ModesConfig, Node};
/// // 1 kg on a 1 N/m grounded spring in x (and stiff in the other directions): ω = 1 rad/s.
/// let mut model = Model::default();
/// model.nodes = vec![Node::new(1, [0.0; 3])];
/// model.bushings.push(Bushing::diagonal(1, 1, None, [1.0, 1e6, 1e6, 0.0, 0.0, 0.0], BushingLocation::NodeA));
/// model.masses.push(LumpedMass::point(1, 1, 1.0));
/// let c = model.build("sdof").unwrap();
/// let modes = normal_modes(&c, &ModesConfig { rigid_threshold_hz: 1e-3 }).unwrap();
/// assert!((modes.omega_rad_s[0] - 1.0).abs() < 1e-10);
/// ```
pub fn normal_modes(component: &Component, cfg: &ModesConfig) -> Result<Modes, CmsError> {
    let labels = component.labels();
    let info: Vec<CoordInfo> = component
        .coords()
        .iter()
        .map(|c| coord_info(None, c))
        .collect();
    let r = component.rigid_body_vectors([0.0; 3]);
    compute_modes(
        component.name(),
        component.k().as_ref(),
        component.m().as_ref(),
        &labels,
        &info,
        r.as_ref().map(|r| r.as_ref()),
        cfg,
    )
}

impl System {
    /// Normal modes of the assembled system (see [`normal_modes`]).
    ///
    /// # Errors
    /// As [`normal_modes`].
    pub fn modes(&self, cfg: &ModesConfig) -> Result<Modes, CmsError> {
        let labels = self.labels();
        let info: Vec<CoordInfo> = self
            .coords
            .iter()
            .map(|(c, coord)| {
                let nm = if self.components.len() > 1 {
                    Some(self.components[*c].name())
                } else {
                    None
                };
                coord_info(nm, coord)
            })
            .collect();
        let r = self.rigid_body_vectors([0.0; 3]);
        compute_modes(
            "assembly",
            self.k.as_ref(),
            self.m.as_ref(),
            &labels,
            &info,
            r.as_ref().map(|r| r.as_ref()),
            cfg,
        )
    }
}
