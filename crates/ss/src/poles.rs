//! Poles, natural frequencies, damping ratios and the stability verdict.
//!
//! For a pole λ = σ + jω_d: natural frequency ω_n = |λ|, damping ratio ζ = −σ/|λ|. Poles with
//! `|λ|` below a threshold are rigid-body poles: they are reported apart and do not enter the
//! verdict or the least damping (a free airframe's rigid-body and flight poles say nothing about
//! an absorber). The verdict: stable when no other pole has a positive real part beyond the
//! rounding level `10⁻⁹·max(1, |λ|)`; poles within that level of the axis are "marginal".

use crate::freqresp::real_eigen_values;
use crate::{SsError, StateSpace};
use faer::c64;

/// The eigenvalues of A, in the eigensolver's order (conjugate pairs adjacent, positive
/// imaginary part first).
///
/// # Errors
/// [`SsError::EigenFailed`] if the solver does not converge.
///
/// ```
/// use faer::mat;
/// use rotorvib_ss::{poles, StateSpace};
/// let sys = StateSpace::unnamed(mat![[0.0, 1.0], [-4.0, -0.4]], mat![[0.0], [1.0]], mat![[1.0, 0.0]], mat![[0.0]]).unwrap();
/// let p = poles(&sys).unwrap();
/// // λ = −0.2 ± j√(4 − 0.04)
/// assert!((p[0].re + 0.2).abs() < 1e-12 && (p[0].im.abs() - 3.96f64.sqrt()).abs() < 1e-12);
/// ```
pub fn poles(sys: &StateSpace) -> Result<Vec<c64>, SsError> {
    real_eigen_values(sys.a().as_ref())
}

/// Where a pole is judged to come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PoleClass {
    /// `|λ|` below the rigid-body threshold.
    RigidBody,
    /// Everything else: elastic, device and actuator poles.
    Elastic,
}

/// One pole with its modal figures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoleInfo {
    /// The eigenvalue, rad/s.
    pub value: c64,
    /// Natural frequency `|λ|/(2π)`, Hz.
    pub natural_freq_hz: f64,
    /// Damping ratio `−Re λ/|λ|` (0 for a pole at exactly 0).
    pub damping_ratio: f64,
    /// Classification.
    pub class: PoleClass,
}

/// Natural frequency, damping ratio and class of every pole.
///
/// `rigid_body_threshold_rad_s`: poles with `|λ|` below it are [`PoleClass::RigidBody`]; a pole at
/// exactly 0 gets damping ratio 0.
pub fn damp(poles: &[c64], rigid_body_threshold_rad_s: f64) -> Vec<PoleInfo> {
    poles
        .iter()
        .map(|&l| {
            let wn = l.norm();
            PoleInfo {
                value: l,
                natural_freq_hz: wn / (2.0 * std::f64::consts::PI),
                damping_ratio: if wn > 0.0 { -l.re / wn } else { 0.0 },
                class: if wn < rigid_body_threshold_rad_s {
                    PoleClass::RigidBody
                } else {
                    PoleClass::Elastic
                },
            }
        })
        .collect()
}

/// The stability verdict of a set of poles.
#[derive(Debug, Clone, PartialEq)]
pub struct Stability {
    /// No elastic pole in the right half-plane (beyond rounding).
    pub stable: bool,
    /// The least damping ratio among elastic poles (None if there are none).
    pub min_damping_ratio: Option<f64>,
    /// The least-damped elastic pole.
    pub least_damped: Option<PoleInfo>,
    /// Elastic poles with a positive real part, most unstable first.
    pub unstable: Vec<PoleInfo>,
    /// Elastic poles on the imaginary axis to rounding (undamped modes).
    pub marginal: Vec<PoleInfo>,
    /// Rigid-body poles, reported apart.
    pub rigid_body: Vec<PoleInfo>,
    /// The rigid-body threshold used, rad/s.
    pub rigid_body_threshold_rad_s: f64,
}

/// Judges stability (see the module documentation).
///
/// ```
/// use faer::c64;
/// use rotorvib_ss::stability;
/// let s = stability(&[c64::new(-0.1, 10.0), c64::new(-0.1, -10.0), c64::new(0.0, 0.0)], 0.06);
/// assert!(s.stable && s.rigid_body.len() == 1);
/// assert!((s.min_damping_ratio.unwrap() - 0.1 / 10.0005f64).abs() < 1e-6);
/// ```
pub fn stability(poles: &[c64], rigid_body_threshold_rad_s: f64) -> Stability {
    let infos = damp(poles, rigid_body_threshold_rad_s);
    let mut unstable = Vec::new();
    let mut marginal = Vec::new();
    let mut rigid = Vec::new();
    let mut least: Option<PoleInfo> = None;
    for p in infos {
        if p.class == PoleClass::RigidBody {
            rigid.push(p);
            continue;
        }
        let tol = 1e-9 * p.value.norm().max(1.0);
        if p.value.re > tol {
            unstable.push(p);
        } else if p.value.re.abs() <= tol {
            marginal.push(p);
        }
        if least.is_none_or(|l| p.damping_ratio < l.damping_ratio) {
            least = Some(p);
        }
    }
    unstable.sort_by(|a, b| b.value.re.total_cmp(&a.value.re));
    Stability {
        stable: unstable.is_empty(),
        min_damping_ratio: least.map(|l| l.damping_ratio),
        least_damped: least,
        unstable,
        marginal,
        rigid_body: rigid,
        rigid_body_threshold_rad_s,
    }
}
