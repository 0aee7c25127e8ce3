//! An N_b-blade rotor with the first flap and lag mode of each blade, in multiblade (Coleman)
//! coordinates, coupled to the fixed-frame hub DOFs.
//!
//! Derivation: docs/rotor-multiblade.md (Lagrange in the rotating frame, then the Coleman
//! transform). In short, with ψ_k = Ωt + 2πk/N_b the azimuth of blade k (measured in the direction
//! of rotation from the hub x axis), β_k the flap angle (up positive) and ζ_k the lag angle
//! (positive against the rotation) about hinges at the offset e, and the blade's mass moments
//! about its hinge M_b = ∫m dr, S_b = ∫m r dr, I_b = ∫m r² dr, the blade equations in the rotating
//! frame are
//!
//! ```text
//! I_b β̈_k + C_β β̇_k + (K_β + Ω²(I_b + e S_b)) β_k + S_b z̈_h                 = I_1 (g̈_k + Ω² g_k)
//! I_b ζ̈_k + C_ζ ζ̇_k + (K_ζ + Ω² e S_b) ζ_k − S_b (ẍ_h, ÿ_h)·e_t(ψ_k)        = 0
//! ```
//!
//! (g_k = a·e_t(ψ_k) the hub tilt seen by blade k, I_1 = I_b + e S_b), and the hub force the rotor
//! needs is `f_A = N_b M_b ḧ + c̈` with `c = S_b Σ_k (−ζ_k e_t(ψ_k) + β_k e_z)` the first moment of
//! the blades. With `β_k = β_0 + Σ_n (β_nc cos nψ_k + β_ns sin nψ_k) + β_d (−1)^k` the equations
//! become time invariant for N_b ≥ 3 (for N_b = 2 the cyclic pair does not exist and the rotor
//! stays periodic). Only β_0 (with hub z), β_1c, β_1s (with the hub tilt) and ζ_1c, ζ_1s (with hub
//! x, y) load the hub; ζ_0 would load the shaft torsion, which is not modelled, and the
//! differential coordinates are reactionless.
//!
//! Not modelled: steady coning and precone (they add the flap–lag Coriolis coupling 2Ωβ₀β̇ ζ),
//! pitch–flap and pitch–lag coupling, aerodynamics (the Lock number: add aerodynamic damping to
//! the damping ratios if needed), the shaft torsion (hub yaw) and higher blade modes.

use crate::ModalModel;
use faer::linalg::solvers::Solve;
use faer::{Mat, MatMut, Side, c64};
use rotorvib_ss::{Channel, Quantity, StateSpace};
use std::f64::consts::PI;
use thiserror::Error;

/// What can go wrong when a rotor model is built or used.
///
/// Messages start lower-case and name the parameter, DOF or frequency concerned.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum RotorError {
    /// Fewer than three blades.
    #[error(
        "a {blades}-bladed rotor is refused: a two-bladed rotor stays periodic in multiblade coordinates (and a one-bladed rotor has no cyclic coordinates at all), so only rotors with 3 or more blades have a time-invariant fixed-frame model"
    )]
    TooFewBlades {
        /// The number of blades given.
        blades: usize,
    },
    /// A parameter is out of its physical range.
    #[error("rotor parameter `{name}` = {value}: {reason}")]
    BadParameter {
        /// The parameter (its config field name).
        name: &'static str,
        /// The value given.
        value: f64,
        /// Why it is not acceptable.
        reason: String,
    },
    /// A frequency argument is not usable.
    #[error("frequency {omega_rad_s} rad/s: {reason}")]
    BadFrequency {
        /// The frequency.
        omega_rad_s: f64,
        /// Why.
        reason: &'static str,
    },
    /// The multiblade block is singular at ω: an undamped rotor resonance (hub fixed) lies there.
    #[error(
        "the rotor's multiblade dynamic stiffness is singular at {omega_rad_s} rad/s: an undamped rotor mode with the hub fixed lies at this frequency (coordinate `{coordinate}`)"
    )]
    SingularInternal {
        /// The frequency, rad/s.
        omega_rad_s: f64,
        /// The multiblade coordinate whose pivot vanished.
        coordinate: String,
    },
    /// A vector or matrix argument has the wrong size.
    #[error("{what} has {given} entries/rows, expected {expected}")]
    Dimension {
        /// Which argument.
        what: &'static str,
        /// The size given.
        given: usize,
        /// The size expected.
        expected: usize,
    },
    /// A hub DOF index points outside the structure or is repeated.
    #[error("hub dof `{dof}`: index {index} {reason}")]
    HubIndex {
        /// The rotor hub DOF (`hub.x`).
        dof: String,
        /// The index given.
        index: usize,
        /// What is wrong.
        reason: String,
    },
    /// A channel or DOF name is wrong.
    #[error("channel `{channel}`: {reason}")]
    Channel {
        /// The channel (or DOF) name.
        channel: String,
        /// What is wrong.
        reason: String,
    },
    /// The mass matrix of a second-order model is not positive definite.
    #[error(
        "the mass matrix over the dofs [{dofs}] is not positive definite: give the hub a mass of its own (or couple the rotor to a structure) before forming a state space"
    )]
    MassNotDefinite {
        /// The DOF names.
        dofs: String,
    },
    /// The state-space constructor rejected the result.
    #[error("state space: {0}")]
    StateSpace(String),
}

// ---------------------------------------------------------------------------------------------
// Coleman transform

/// One multiblade harmonic: the column of the Coleman matrix it multiplies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MultibladeHarmonic {
    /// Collective, `1` (β_0).
    Collective,
    /// Cyclic cosine of order n, `cos nψ_k` (β_nc).
    Cosine(usize),
    /// Cyclic sine of order n, `sin nψ_k` (β_ns).
    Sine(usize),
    /// Differential (alternating) coordinate of an even rotor, `(−1)^k` (β_d = β_{N_b/2}).
    Differential,
}

impl MultibladeHarmonic {
    /// The suffix used in coordinate names: `0`, `1c`, `1s`, `2c`, …, `d`.
    pub fn suffix(self) -> String {
        match self {
            MultibladeHarmonic::Collective => "0".into(),
            MultibladeHarmonic::Cosine(n) => format!("{n}c"),
            MultibladeHarmonic::Sine(n) => format!("{n}s"),
            MultibladeHarmonic::Differential => "d".into(),
        }
    }

    /// The cyclic order n (0 for collective and differential, whose columns do not depend on
    /// time).
    pub fn order(self) -> usize {
        match self {
            MultibladeHarmonic::Cosine(n) | MultibladeHarmonic::Sine(n) => n,
            _ => 0,
        }
    }

    /// `T_kj(ψ)` for blade k of `blades` and its first and second derivatives with respect to ψ.
    fn column_value(self, k: usize, blades: usize, psi_rad: f64) -> [f64; 3] {
        let psi_k = psi_rad + 2.0 * PI * k as f64 / blades as f64;
        match self {
            MultibladeHarmonic::Collective => [1.0, 0.0, 0.0],
            MultibladeHarmonic::Differential => {
                [if k.is_multiple_of(2) { 1.0 } else { -1.0 }, 0.0, 0.0]
            }
            MultibladeHarmonic::Cosine(n) => {
                let (s, c) = (n as f64 * psi_k).sin_cos();
                let nf = n as f64;
                [c, -nf * s, -nf * nf * c]
            }
            MultibladeHarmonic::Sine(n) => {
                let (s, c) = (n as f64 * psi_k).sin_cos();
                let nf = n as f64;
                [s, nf * c, -nf * nf * s]
            }
        }
    }
}

/// The multiblade harmonics of an N_b-blade rotor, in the order used everywhere here:
/// collective, `1c, 1s, 2c, 2s, …` up to `(N_b − 1)/2`, then the differential one for even N_b.
///
/// ```
/// use rotorvib_cms::{MultibladeHarmonic as H, multiblade_harmonics};
/// assert_eq!(multiblade_harmonics(4), vec![H::Collective, H::Cosine(1), H::Sine(1), H::Differential]);
/// assert_eq!(multiblade_harmonics(5).len(), 5);
/// ```
pub fn multiblade_harmonics(blades: usize) -> Vec<MultibladeHarmonic> {
    let mut h = Vec::with_capacity(blades);
    if blades == 0 {
        return h;
    }
    h.push(MultibladeHarmonic::Collective);
    for n in 1..=(blades - 1) / 2 {
        h.push(MultibladeHarmonic::Cosine(n));
        h.push(MultibladeHarmonic::Sine(n));
    }
    if blades.is_multiple_of(2) {
        h.push(MultibladeHarmonic::Differential);
    }
    h
}

/// The Coleman transform at one azimuth: blade coordinates `β_rot = T(ψ) β_mb`.
#[derive(Debug, Clone, PartialEq)]
pub struct ColemanTransform {
    /// The harmonics (columns of T), see [`multiblade_harmonics`].
    pub harmonics: Vec<MultibladeHarmonic>,
    /// `T(ψ)`, N_b × N_b: row k is blade k, `T_kj = 1, cos nψ_k, sin nψ_k, (−1)^k`.
    pub t: Mat<f64>,
    /// The inverse, written out (not computed): rows `1/N_b`, `(2/N_b) cos nψ_k`,
    /// `(2/N_b) sin nψ_k`, `(1/N_b)(−1)^k`, i.e. `T⁻¹ = D⁻¹Tᵀ` with `D = TᵀT = diag(N_b, N_b/2, …,
    /// N_b)`.
    pub t_inv: Mat<f64>,
    /// `dT/dψ` (the time derivative is `Ω dT/dψ`).
    pub dt_dpsi: Mat<f64>,
    /// `d²T/dψ²`.
    pub d2t_dpsi2: Mat<f64>,
}

/// Builds the Coleman transform of an N_b-blade rotor at the azimuth ψ of blade 0, rad
/// (ψ_k = ψ + 2πk/N_b). Defined for any N_b ≥ 1; only for N_b ≥ 3 does it make an isotropic rotor
/// time invariant.
///
/// # Errors
/// [`RotorError::TooFewBlades`] for N_b = 0; [`RotorError::BadParameter`] for a non-finite ψ.
///
/// ```
/// let ct = rotorvib_cms::coleman_transform(3, 0.3).unwrap();
/// let id = &ct.t_inv * &ct.t;
/// assert!((id[(1, 1)] - 1.0).abs() < 1e-14 && id[(1, 2)].abs() < 1e-14);
/// ```
pub fn coleman_transform(blades: usize, psi_rad: f64) -> Result<ColemanTransform, RotorError> {
    if blades == 0 {
        return Err(RotorError::TooFewBlades { blades });
    }
    if !psi_rad.is_finite() {
        return Err(RotorError::BadParameter {
            name: "psi_rad",
            value: psi_rad,
            reason: "the azimuth must be finite".into(),
        });
    }
    let harmonics = multiblade_harmonics(blades);
    let nb = blades as f64;
    let vals = |d: usize| {
        Mat::from_fn(blades, blades, |k, j| {
            harmonics[j].column_value(k, blades, psi_rad)[d]
        })
    };
    let t = vals(0);
    let t_inv = Mat::from_fn(blades, blades, |j, k| {
        let w = match harmonics[j] {
            MultibladeHarmonic::Collective | MultibladeHarmonic::Differential => 1.0 / nb,
            _ => 2.0 / nb,
        };
        w * t[(k, j)]
    });
    Ok(ColemanTransform {
        t,
        t_inv,
        dt_dpsi: vals(1),
        d2t_dpsi2: vals(2),
        harmonics,
    })
}

// ---------------------------------------------------------------------------------------------
// Configuration

/// The first flap and lag mode of one blade, as a comprehensive code or a blade model gives them,
/// in the equivalent-hinge form: a rigid blade on flap and lag hinges at the offset e with
/// hinge springs and dampers that reproduce the rotating natural frequencies and damping ratios.
#[derive(Debug, Clone, PartialEq)]
pub struct BladeProperties {
    /// M_b = ∫ m dr: the blade mass outboard of the hinge, kg (> 0).
    pub mass_kg: f64,
    /// S_b = ∫ m r dr: the first mass moment about the hinge (r from the hinge), kg·m (> 0);
    /// S_b / M_b is the distance of the blade's centre of mass from the hinge.
    pub first_moment_kg_m: f64,
    /// I_b = ∫ m r² dr: the flap (and lag) inertia about the hinge, kg·m² (> 0, with
    /// S_b² ≤ M_b I_b as for any mass distribution).
    pub inertia_kg_m2: f64,
    /// e: the distance of the hinges from the rotor axis, m (≥ 0). For a hingeless or bearingless
    /// blade, the equivalent hinge offset that matches the mode shape's hub loads.
    pub hinge_offset_m: f64,
    /// ν_β: the first flap frequency in the rotating frame at the config's rotor speed, Hz
    /// (including the centrifugal stiffening; at least Ω√(1 + e S_b/I_b)/2π, the articulated
    /// value).
    pub flap_freq_hz: f64,
    /// ν_ζ: the first lag frequency in the rotating frame at the config's rotor speed, Hz (at
    /// least Ω√(e S_b/I_b)/2π; below Ω/2π the rotor is soft in-plane).
    pub lag_freq_hz: f64,
    /// Flap damping ratio ξ_β at that speed (structural and, if wanted, aerodynamic), ≥ 0.
    pub flap_damping_ratio: f64,
    /// Lag damping ratio ξ_ζ at that speed (the lag damper), ≥ 0.
    pub lag_damping_ratio: f64,
}

/// Which way the rotor turns, seen from above (looking down the shaft along −z).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RotationSense {
    /// From +x towards +y (most American helicopters).
    CounterClockwiseFromAbove,
    /// From +x towards −y (most European helicopters).
    ClockwiseFromAbove,
}

/// Which fixed-frame hub DOFs the rotor is coupled to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HubDofs {
    /// Hub translations x, y, z (in-plane forces from cyclic lag, vertical from collective flap).
    Translations,
    /// Translations and the hub tilt about x (roll) and y (pitch): hub moments from cyclic flap,
    /// the rotor's gyroscopic moments.
    TranslationsAndTilt,
}

/// Whether the rotor model carries the blades' rigid inertia at the hub.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BladeInertiaAtHub {
    /// The rotor model carries all of the blades' inertia: mass N_b M_b on x, y, z and the
    /// diametral inertia N_b I_0/2 about x, y (I_0 the blade's inertia about the rotor axis).
    Included,
    /// The structure already has the blades lumped at the hub (mass N_b M_b and, with tilt, the
    /// diametral inertia N_b I_0/2 about x and y): the rotor model omits these rigid terms and
    /// adds only the blade dynamics and the gyroscopic moments, so that the sum is right.
    AlreadyInStructure,
}

/// A rotor for [`RotorModel::new`].
#[derive(Debug, Clone, PartialEq)]
pub struct RotorConfig {
    /// N_b ≥ 3 identical, equally spaced blades.
    pub blades: usize,
    /// The blade (each blade is the same: an isotropic rotor).
    pub blade: BladeProperties,
    /// Ω, rad/s (> 0): the speed at which the blade frequencies are given and the model is built.
    pub rotor_speed_rad_s: f64,
    /// Direction of rotation.
    pub rotation: RotationSense,
    /// Hub DOFs coupled.
    pub hub_dofs: HubDofs,
    /// Blade inertia at the hub.
    pub blade_inertia_at_hub: BladeInertiaAtHub,
}

/// Which blade motion a multiblade coordinate describes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BladeMotion {
    /// Flap β (out of plane, up positive), rad.
    Flap,
    /// Lag ζ (in plane, positive against the rotation), rad.
    Lag,
}

/// A multiblade coordinate of the model.
#[derive(Debug, Clone, PartialEq)]
pub struct MultibladeCoordinate {
    /// `beta_0`, `beta_1c`, `zeta_1s`, `beta_d`, …
    pub name: String,
    /// Flap or lag.
    pub motion: BladeMotion,
    /// Its harmonic.
    pub harmonic: MultibladeHarmonic,
    /// Whether it loads the hub DOFs of the model (β_0 with z; β_1c, β_1s with the tilt;
    /// ζ_1c, ζ_1s with x, y).
    pub loads_hub: bool,
}

/// A second-order model `M q̈ + C q̇ + K q = f` with named DOFs.
#[derive(Debug, Clone, PartialEq)]
pub struct SecondOrderModel {
    /// Mass matrix (kg, kg·m, kg·m² by DOF type).
    pub m: Mat<f64>,
    /// Damping and gyroscopic matrix (not symmetric).
    pub c: Mat<f64>,
    /// Stiffness, centrifugal and circulatory matrix (not symmetric when damped).
    pub k: Mat<f64>,
    /// DOF names, in order.
    pub dofs: Vec<String>,
}

/// An input of [`SecondOrderModel::state_space`]: the input u (N or N·m) enters the equations as
/// the generalized force `f = w u`.
#[derive(Debug, Clone, PartialEq)]
pub struct DofLoad {
    /// Channel name.
    pub name: String,
    /// `Quantity::Force` or `Quantity::Moment`.
    pub quantity: Quantity,
    /// w, one weight per DOF.
    pub weights: Vec<f64>,
}

/// An output of [`SecondOrderModel::state_space`]: `y = wᵀq`, or its first or second time
/// derivative according to the quantity (displacement or rotation; velocity or angular
/// velocity; acceleration or angular acceleration).
#[derive(Debug, Clone, PartialEq)]
pub struct DofOutput {
    /// Channel name.
    pub name: String,
    /// What is measured; it selects the derivative.
    pub quantity: Quantity,
    /// w, one weight per DOF.
    pub weights: Vec<f64>,
}

impl SecondOrderModel {
    fn empty() -> SecondOrderModel {
        SecondOrderModel {
            m: Mat::zeros(0, 0),
            c: Mat::zeros(0, 0),
            k: Mat::zeros(0, 0),
            dofs: Vec::new(),
        }
    }

    /// The index of a named DOF.
    pub fn dof_index(&self, name: &str) -> Option<usize> {
        self.dofs.iter().position(|d| d == name)
    }

    /// The unit weight vector of a named DOF (for [`DofLoad`] and [`DofOutput`]).
    ///
    /// # Errors
    /// [`RotorError::Channel`] if no DOF has that name.
    pub fn unit_weights(&self, dof: &str) -> Result<Vec<f64>, RotorError> {
        let i = self.dof_index(dof).ok_or_else(|| RotorError::Channel {
            channel: dof.to_string(),
            reason: format!("no dof of that name (dofs: {})", self.dofs.join(", ")),
        })?;
        Ok((0..self.dofs.len())
            .map(|j| if j == i { 1.0 } else { 0.0 })
            .collect())
    }

    /// The first-order form `ẋ = Ax + Bu`, `y = Cx + Du` of `M q̈ + C q̇ + K q = W u`, states
    /// `x = [q; q̇]`:
    ///
    /// ```text
    /// A = [[0, I], [−M⁻¹K, −M⁻¹C]],  B = [0; M⁻¹W]
    /// displacement row [w, 0], velocity row [0, w], acceleration row [−wM⁻¹K, −wM⁻¹C] with D = wM⁻¹W
    /// ```
    ///
    /// # Errors
    /// [`RotorError::Dimension`] for a weight vector of the wrong length;
    /// [`RotorError::Channel`] for an input that is not a force or moment or an output that is
    /// not a motion; [`RotorError::MassNotDefinite`] if M is not positive definite (the hub has
    /// no mass of its own, or a centrally hinged rotor's tilt); [`RotorError::StateSpace`] for
    /// duplicate channel names.
    pub fn state_space(
        &self,
        inputs: &[DofLoad],
        outputs: &[DofOutput],
    ) -> Result<StateSpace, RotorError> {
        let n = self.m.nrows();
        for (what, w) in inputs
            .iter()
            .map(|i| ("input weights", &i.weights))
            .chain(outputs.iter().map(|o| ("output weights", &o.weights)))
        {
            if w.len() != n {
                return Err(RotorError::Dimension {
                    what,
                    given: w.len(),
                    expected: n,
                });
            }
        }
        for i in inputs {
            if !matches!(i.quantity, Quantity::Force | Quantity::Moment) {
                return Err(RotorError::Channel {
                    channel: i.name.clone(),
                    reason: format!("an input must be a force or a moment, not {}", i.quantity),
                });
            }
        }
        let mut order = Vec::with_capacity(outputs.len());
        for o in outputs {
            order.push(match o.quantity {
                Quantity::Displacement | Quantity::Rotation => 0,
                Quantity::Velocity | Quantity::AngularVelocity => 1,
                Quantity::Acceleration | Quantity::AngularAcceleration => 2,
                other => {
                    return Err(RotorError::Channel {
                        channel: o.name.clone(),
                        reason: format!("an output must be a motion, not {other}"),
                    });
                }
            });
        }
        let llt = self
            .m
            .llt(Side::Lower)
            .map_err(|_| RotorError::MassNotDefinite {
                dofs: self.dofs.join(", "),
            })?;
        let p = inputs.len();
        let rhs = Mat::from_fn(n, 2 * n + p, |i, j| {
            if j < n {
                self.k[(i, j)]
            } else if j < 2 * n {
                self.c[(i, j - n)]
            } else {
                inputs[j - 2 * n].weights[i]
            }
        });
        let x = llt.solve(&rhs); // M⁻¹ [K C W]
        let a = Mat::from_fn(2 * n, 2 * n, |i, j| {
            if i < n {
                if j == n + i { 1.0 } else { 0.0 }
            } else {
                -x[(i - n, j)]
            }
        });
        let b = Mat::from_fn(
            2 * n,
            p,
            |i, j| if i < n { 0.0 } else { x[(i - n, 2 * n + j)] },
        );
        let mut c = Mat::<f64>::zeros(outputs.len(), 2 * n);
        let mut d = Mat::<f64>::zeros(outputs.len(), p);
        for (r, (o, &ord)) in outputs.iter().zip(&order).enumerate() {
            for l in 0..n {
                let w = o.weights[l];
                if w == 0.0 {
                    continue;
                }
                match ord {
                    0 => c[(r, l)] += w,
                    1 => c[(r, n + l)] += w,
                    _ => {
                        for j in 0..2 * n {
                            c[(r, j)] -= w * x[(l, j)];
                        }
                        for j in 0..p {
                            d[(r, j)] += w * x[(l, 2 * n + j)];
                        }
                    }
                }
            }
        }
        let ic = inputs
            .iter()
            .map(|i| Channel::new(i.name.clone(), i.quantity))
            .collect();
        let oc = outputs
            .iter()
            .map(|o| Channel::new(o.name.clone(), o.quantity))
            .collect();
        StateSpace::new(a, b, c, d, ic, oc).map_err(|e| RotorError::StateSpace(e.to_string()))
    }
}

/// Channel name prefixes of [`RotorModel::hub_impedance_state_space`].
#[derive(Debug, Clone, PartialEq)]
pub struct RotorChannelNames {
    /// Prefix of the hub channels (`node101` gives `node101.dx`, `node101.fx`, as in the
    /// structural export).
    pub hub_prefix: String,
    /// Prefix of the multiblade coordinate outputs (`rotor` gives `rotor.beta_1c`).
    pub rotor_prefix: String,
}

// ---------------------------------------------------------------------------------------------
// The model

/// The rotor in multiblade coordinates with its fixed-frame hub DOFs.
///
/// DOFs `[hub; β_mb; ζ_mb]`: hub `hub.x, hub.y, hub.z` (m) and, with tilt, `hub.rx, hub.ry`
/// (rad, small rotations about the fixed x and y axes), then the N_b flap and N_b lag multiblade
/// coordinates (rad) in the order of [`multiblade_harmonics`]. The equations are the Coleman
/// transform of the rotating-frame Lagrange equations premultiplied by Tᵀ (so M is symmetric;
/// the cyclic rows carry a factor N_b/2, the collective and differential ones N_b):
///
/// ```text
/// M q̈ + C(Ω) q̇ + K(Ω) q = [f_A; 0]
/// ```
///
/// where f_A (N, N·m) is the force and moment the hub must apply to the rotor, the device
/// convention (DESIGN.md) of a terminal force. The cyclic blocks of order n are, per unit N_b/2,
/// `I_b(q̈_nc + 2nΩq̇_ns − n²Ω²q_nc) + C(q̇_nc + nΩq_ns) + K_r q_nc` (and the sine row with the signs
/// of Ω reversed), K_r = K_β + Ω²(I_b + eS_b) for flap and K_ζ + Ω²eS_b for lag;
/// docs/rotor-multiblade.md gives every entry.
///
/// ```
/// use rotorvib_cms::*;
/// let cfg = RotorConfig {
///     blades: 4,
///     blade: BladeProperties {
///         mass_kg: 60.0, first_moment_kg_m: 120.0, inertia_kg_m2: 330.0, hinge_offset_m: 0.3,
///         flap_freq_hz: 5.6, lag_freq_hz: 3.2, flap_damping_ratio: 0.02, lag_damping_ratio: 0.1,
///     },
///     rotor_speed_rad_s: 27.0,
///     rotation: RotationSense::CounterClockwiseFromAbove,
///     hub_dofs: HubDofs::Translations,
///     blade_inertia_at_hub: BladeInertiaAtHub::Included,
/// };
/// let rotor = RotorModel::new(cfg).unwrap();
/// assert_eq!(rotor.matrices().m.nrows(), 3 + 8);
/// // The rotor is isotropic: K_xx = K_yy at any ω.
/// let k = rotor.dynamic_stiffness(40.0).unwrap();
/// assert!((k[(0, 0)] - k[(1, 1)]).norm() < 1e-9 * k[(0, 0)].norm());
/// ```
#[derive(Debug, Clone)]
pub struct RotorModel {
    cfg: RotorConfig,
    /// Hinge springs K_β, K_ζ, N·m/rad.
    k_flap: f64,
    k_lag: f64,
    /// Hinge dampers C_β, C_ζ, N·m·s/rad.
    c_flap: f64,
    c_lag: f64,
    hub_names: Vec<String>,
    coords: Vec<MultibladeCoordinate>,
    model: SecondOrderModel,
    coupled: SecondOrderModel,
}

/// Physical hinge data, independent of Ω.
#[derive(Debug, Clone, Copy)]
struct Hinges {
    k_flap: f64,
    k_lag: f64,
    c_flap: f64,
    c_lag: f64,
}

fn bad(name: &'static str, value: f64, reason: impl Into<String>) -> RotorError {
    RotorError::BadParameter {
        name,
        value,
        reason: reason.into(),
    }
}

fn check_blade(b: &BladeProperties) -> Result<(), RotorError> {
    let pos = |name, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(bad(name, v, "must be finite and positive"))
        }
    };
    let nonneg = |name, v: f64| {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(bad(name, v, "must be finite and non-negative"))
        }
    };
    pos("blade.mass_kg", b.mass_kg)?;
    pos("blade.first_moment_kg_m", b.first_moment_kg_m)?;
    pos("blade.inertia_kg_m2", b.inertia_kg_m2)?;
    nonneg("blade.hinge_offset_m", b.hinge_offset_m)?;
    pos("blade.flap_freq_hz", b.flap_freq_hz)?;
    pos("blade.lag_freq_hz", b.lag_freq_hz)?;
    nonneg("blade.flap_damping_ratio", b.flap_damping_ratio)?;
    nonneg("blade.lag_damping_ratio", b.lag_damping_ratio)?;
    let s2 = b.first_moment_kg_m * b.first_moment_kg_m;
    if s2 > b.mass_kg * b.inertia_kg_m2 * (1.0 + 1e-12) {
        return Err(bad(
            "blade.first_moment_kg_m",
            b.first_moment_kg_m,
            format!(
                "S_b² = {s2} exceeds M_b I_b = {}: no mass distribution has these moments",
                b.mass_kg * b.inertia_kg_m2
            ),
        ));
    }
    Ok(())
}

impl RotorModel {
    /// Builds the model at the config's rotor speed.
    ///
    /// The hinge springs follow from the rotating frequencies, `K_β = I_b ν_β² − Ω²(I_b + eS_b)`,
    /// `K_ζ = I_b ν_ζ² − Ω² e S_b`, the dampers from the ratios, `C = 2ξ ν I_b`.
    ///
    /// # Errors
    /// [`RotorError::TooFewBlades`] for N_b < 3; [`RotorError::BadParameter`] for a non-positive
    /// mass property or speed, negative offset or damping, S_b² > M_b I_b, or a rotating
    /// frequency below its centrifugal minimum (a negative hinge spring), naming the field.
    pub fn new(cfg: RotorConfig) -> Result<RotorModel, RotorError> {
        if cfg.blades < 3 {
            return Err(RotorError::TooFewBlades { blades: cfg.blades });
        }
        check_blade(&cfg.blade)?;
        let w = cfg.rotor_speed_rad_s;
        if !(w.is_finite() && w > 0.0) {
            return Err(bad("rotor_speed_rad_s", w, "must be finite and positive"));
        }
        let b = &cfg.blade;
        let es = b.hinge_offset_m * b.first_moment_kg_m;
        let nu_f = 2.0 * PI * b.flap_freq_hz;
        let nu_l = 2.0 * PI * b.lag_freq_hz;
        let min_f = w * (1.0 + es / b.inertia_kg_m2).sqrt();
        let min_l = w * (es / b.inertia_kg_m2).sqrt();
        // A frequency given to a few digits may undershoot the articulated value by rounding.
        let spring = |nu: f64, min: f64, name: &'static str, hz: f64| {
            let k = b.inertia_kg_m2 * (nu * nu - min * min);
            if k < -1e-6 * b.inertia_kg_m2 * min * min {
                Err(bad(
                    name,
                    hz,
                    format!(
                        "below the centrifugal minimum {:.6} Hz at Ω = {w} rad/s (it would need a negative hinge spring)",
                        min / (2.0 * PI)
                    ),
                ))
            } else {
                Ok(k.max(0.0))
            }
        };
        let hinges = Hinges {
            k_flap: spring(nu_f, min_f, "blade.flap_freq_hz", b.flap_freq_hz)?,
            k_lag: spring(nu_l, min_l, "blade.lag_freq_hz", b.lag_freq_hz)?,
            c_flap: 2.0 * b.flap_damping_ratio * nu_f * b.inertia_kg_m2,
            c_lag: 2.0 * b.lag_damping_ratio * nu_l * b.inertia_kg_m2,
        };
        Ok(Self::with_hinges(cfg, hinges))
    }

    /// The same rotor (same hinge springs and dampers) at another speed Ω, rad/s: the rotating
    /// frequencies follow Ω through the centrifugal stiffening, and the config's frequencies and
    /// damping ratios are updated to the values at the new speed.
    ///
    /// # Errors
    /// [`RotorError::BadParameter`] for a non-finite or non-positive speed.
    pub fn with_rotor_speed(&self, omega_rad_s: f64) -> Result<RotorModel, RotorError> {
        if !(omega_rad_s.is_finite() && omega_rad_s > 0.0) {
            return Err(bad(
                "rotor_speed_rad_s",
                omega_rad_s,
                "must be finite and positive",
            ));
        }
        let mut cfg = self.cfg.clone();
        cfg.rotor_speed_rad_s = omega_rad_s;
        let h = Hinges {
            k_flap: self.k_flap,
            k_lag: self.k_lag,
            c_flap: self.c_flap,
            c_lag: self.c_lag,
        };
        let b = &mut cfg.blade;
        let es = b.hinge_offset_m * b.first_moment_kg_m;
        let w2 = omega_rad_s * omega_rad_s;
        let nu_f = ((h.k_flap + w2 * (b.inertia_kg_m2 + es)) / b.inertia_kg_m2).sqrt();
        let nu_l = ((h.k_lag + w2 * es) / b.inertia_kg_m2).sqrt();
        b.flap_freq_hz = nu_f / (2.0 * PI);
        b.lag_freq_hz = nu_l / (2.0 * PI);
        b.flap_damping_ratio = h.c_flap / (2.0 * nu_f * b.inertia_kg_m2);
        b.lag_damping_ratio = if nu_l > 0.0 {
            h.c_lag / (2.0 * nu_l * b.inertia_kg_m2)
        } else {
            0.0
        };
        Ok(Self::with_hinges(cfg, h))
    }

    fn with_hinges(cfg: RotorConfig, h: Hinges) -> RotorModel {
        let hub_names: Vec<String> = match cfg.hub_dofs {
            HubDofs::Translations => vec!["hub.x", "hub.y", "hub.z"],
            HubDofs::TranslationsAndTilt => vec!["hub.x", "hub.y", "hub.z", "hub.rx", "hub.ry"],
        }
        .into_iter()
        .map(String::from)
        .collect();
        let tilt = cfg.hub_dofs == HubDofs::TranslationsAndTilt;
        let mut coords = Vec::with_capacity(2 * cfg.blades);
        for (motion, sym) in [(BladeMotion::Flap, "beta"), (BladeMotion::Lag, "zeta")] {
            for hm in multiblade_harmonics(cfg.blades) {
                let loads_hub = match (motion, hm) {
                    (BladeMotion::Flap, MultibladeHarmonic::Collective) => true,
                    (
                        BladeMotion::Flap,
                        MultibladeHarmonic::Cosine(1) | MultibladeHarmonic::Sine(1),
                    ) => tilt,
                    (
                        BladeMotion::Lag,
                        MultibladeHarmonic::Cosine(1) | MultibladeHarmonic::Sine(1),
                    ) => true,
                    _ => false,
                };
                coords.push(MultibladeCoordinate {
                    name: format!("{sym}_{}", hm.suffix()),
                    motion,
                    harmonic: hm,
                    loads_hub,
                });
            }
        }
        let mut r = RotorModel {
            cfg,
            k_flap: h.k_flap,
            k_lag: h.k_lag,
            c_flap: h.c_flap,
            c_lag: h.c_lag,
            hub_names,
            coords,
            model: SecondOrderModel::empty(),
            coupled: SecondOrderModel::empty(),
        };
        r.model = r.closed_form();
        r.coupled = r.reduce_to_hub_coupled();
        r
    }

    /// The configuration (after [`RotorModel::with_rotor_speed`], with the frequencies and damping
    /// ratios at the new speed).
    pub fn config(&self) -> &RotorConfig {
        &self.cfg
    }

    /// Ω, rad/s.
    pub fn rotor_speed_rad_s(&self) -> f64 {
        self.cfg.rotor_speed_rad_s
    }

    /// The hinge springs `(K_β, K_ζ)`, N·m/rad (independent of Ω).
    pub fn hinge_stiffness_n_m_per_rad(&self) -> (f64, f64) {
        (self.k_flap, self.k_lag)
    }

    /// The hinge dampers `(C_β, C_ζ)`, N·m·s/rad (independent of Ω).
    pub fn hinge_damping_n_m_s_per_rad(&self) -> (f64, f64) {
        (self.c_flap, self.c_lag)
    }

    /// The rotating-frame undamped natural frequencies `(ν_β, ν_ζ)` at the model's Ω, rad/s.
    pub fn rotating_frequencies_rad_s(&self) -> (f64, f64) {
        let b = &self.cfg.blade;
        let w2 = self.cfg.rotor_speed_rad_s.powi(2);
        let es = b.hinge_offset_m * b.first_moment_kg_m;
        (
            ((self.k_flap + w2 * (b.inertia_kg_m2 + es)) / b.inertia_kg_m2).sqrt(),
            ((self.k_lag + w2 * es) / b.inertia_kg_m2).sqrt(),
        )
    }

    /// Names of the hub DOFs (`hub.x`, `hub.y`, `hub.z`[, `hub.rx`, `hub.ry`]).
    pub fn hub_dofs(&self) -> &[String] {
        &self.hub_names
    }

    /// The multiblade coordinates (flap then lag, in the order of [`multiblade_harmonics`]).
    pub fn coordinates(&self) -> &[MultibladeCoordinate] {
        &self.coords
    }

    /// The full model over `[hub; β_mb; ζ_mb]`.
    pub fn matrices(&self) -> &SecondOrderModel {
        &self.model
    }

    fn n_hub(&self) -> usize {
        self.hub_names.len()
    }

    /// The signs that map the counter-clockwise model onto the configured sense: a clockwise
    /// rotor is the mirror image in the xz plane, y → −y, and the rotation vector (an axial
    /// vector) maps as (r_x, r_y) → (−r_x, r_y).
    fn hub_signs(&self) -> [f64; 5] {
        match self.cfg.rotation {
            RotationSense::CounterClockwiseFromAbove => [1.0; 5],
            RotationSense::ClockwiseFromAbove => [1.0, -1.0, 1.0, -1.0, 1.0],
        }
    }

    fn mirror(&self, m: &mut SecondOrderModel) {
        let s = self.hub_signs();
        let nh = self.n_hub();
        let n = m.m.nrows();
        for mat in [&mut m.m, &mut m.c, &mut m.k] {
            for i in 0..n {
                for j in 0..n {
                    let si = if i < nh { s[i] } else { 1.0 };
                    let sj = if j < nh { s[j] } else { 1.0 };
                    mat[(i, j)] *= si * sj;
                }
            }
        }
    }

    /// Blade constants: (M_b, S_b, I_b, e, I_0 = ∫m(e+r)², I_1 = I_b + eS_b, S_0 = eM_b + S_b).
    fn blade_constants(&self) -> [f64; 7] {
        let b = &self.cfg.blade;
        let e = b.hinge_offset_m;
        let (mb, sb, ib) = (b.mass_kg, b.first_moment_kg_m, b.inertia_kg_m2);
        [
            mb,
            sb,
            ib,
            e,
            e * e * mb + 2.0 * e * sb + ib,
            ib + e * sb,
            e * mb + sb,
        ]
    }

    /// The closed-form multiblade equations (docs/rotor-multiblade.md, eqs. MB-1 to MB-6).
    fn closed_form(&self) -> SecondOrderModel {
        let nh = self.n_hub();
        let nbl = self.cfg.blades;
        let n = nh + 2 * nbl;
        let nb = nbl as f64;
        let w = self.cfg.rotor_speed_rad_s;
        let [mb, sb, ib, e, i0, i1, _s0] = self.blade_constants();
        let tilt = nh == 5;
        let mut m = Mat::<f64>::zeros(n, n);
        let mut c = Mat::<f64>::zeros(n, n);
        let mut k = Mat::<f64>::zeros(n, n);
        if self.cfg.blade_inertia_at_hub == BladeInertiaAtHub::Included {
            for i in 0..3 {
                m[(i, i)] = nb * mb;
            }
            if tilt {
                m[(3, 3)] = 0.5 * nb * i0;
                m[(4, 4)] = 0.5 * nb * i0;
            }
        }
        if tilt {
            // Gyroscopic moments of the spinning blades: J_z Ω with J_z = N_b I_0.
            c[(3, 4)] = nb * i0 * w;
            c[(4, 3)] = -nb * i0 * w;
        }
        let harm = multiblade_harmonics(nbl);
        for (block, (kr, cr)) in [
            (self.k_flap + w * w * i1, self.c_flap),
            (self.k_lag + w * w * e * sb, self.c_lag),
        ]
        .into_iter()
        .enumerate()
        {
            let off = nh + block * nbl;
            for (j, h) in harm.iter().enumerate() {
                let q = off + j;
                let nf = h.order() as f64;
                let s = match h {
                    MultibladeHarmonic::Collective | MultibladeHarmonic::Differential => nb,
                    _ => 0.5 * nb,
                };
                m[(q, q)] = s * ib;
                c[(q, q)] = s * cr;
                k[(q, q)] = s * (kr - nf * nf * w * w * ib);
                if let MultibladeHarmonic::Cosine(_) = h {
                    let qs = q + 1; // the sine partner follows its cosine
                    c[(q, qs)] = s * 2.0 * nf * w * ib;
                    c[(qs, q)] = -s * 2.0 * nf * w * ib;
                    k[(q, qs)] = s * nf * w * cr;
                    k[(qs, q)] = -s * nf * w * cr;
                }
            }
        }
        // Hub couplings (Tᵀ scaling).
        let beta0 = nh;
        m[(2, beta0)] = nb * sb;
        m[(beta0, 2)] = nb * sb;
        let (z1c, z1s) = (nh + nbl + 1, nh + nbl + 2);
        m[(0, z1s)] = 0.5 * nb * sb;
        m[(z1s, 0)] = 0.5 * nb * sb;
        m[(1, z1c)] = -0.5 * nb * sb;
        m[(z1c, 1)] = -0.5 * nb * sb;
        if tilt {
            let (b1c, b1s) = (nh + 1, nh + 2);
            let h = 0.5 * nb * i1;
            m[(3, b1s)] = h;
            m[(b1s, 3)] = h;
            m[(4, b1c)] = -h;
            m[(b1c, 4)] = -h;
            let g = nb * w * i1;
            c[(b1c, 3)] = g;
            c[(3, b1c)] = -g;
            c[(b1s, 4)] = g;
            c[(4, b1s)] = -g;
        }
        let mut dofs = self.hub_names.clone();
        dofs.extend(self.coords.iter().map(|q| q.name.clone()));
        let mut out = SecondOrderModel { m, c, k, dofs };
        self.mirror(&mut out);
        out
    }

    /// The periodic rotating-frame equations at the azimuth ψ of blade 0 (rad), over
    /// `[hub; β_0…β_{N_b−1}; ζ_0…ζ_{N_b−1}]` (blade angles, rad), built from the Lagrangian
    /// `L = ½q̇ᵀM(ψ)q̇ + q̇ᵀG(ψ)q + ½qᵀ(K_T(ψ) − K_V)q` with Rayleigh damping on the hinges:
    /// `M q̈ + (Ṁ + G − Gᵀ + C_h) q̇ + (Ġ − K_T + K_V) q = [f_A; 0]`. This is the model before the
    /// Coleman transform; [`RotorModel::multiblade_from_rotating`] transforms it.
    pub fn rotating_frame_matrices(&self, psi_rad: f64) -> SecondOrderModel {
        let nh = self.n_hub();
        let nbl = self.cfg.blades;
        let n = nh + 2 * nbl;
        let w = self.cfg.rotor_speed_rad_s;
        let [mb, sb, ib, e, i0, i1, s0] = self.blade_constants();
        let tilt = nh == 5;
        // Value and ψ-derivative of every coefficient.
        let mut mv = Mat::<f64>::zeros(n, n);
        let mut md = Mat::<f64>::zeros(n, n);
        let mut gv = Mat::<f64>::zeros(n, n);
        let mut gd = Mat::<f64>::zeros(n, n);
        let mut kt = Mat::<f64>::zeros(n, n);
        let add = |a: &mut Mat<f64>, i: usize, j: usize, v: f64| a[(i, j)] += v;
        for kb in 0..nbl {
            let psi = psi_rad + 2.0 * PI * kb as f64 / nbl as f64;
            let (s, cs) = psi.sin_cos();
            // e_r = (c, s), e_t = (−s, c); d/dψ e_r = e_t, d/dψ e_t = −e_r.
            let er = [cs, s];
            let et = [-s, cs];
            let (bq, zq) = (nh + kb, nh + nbl + kb);
            for i in 0..3 {
                add(&mut mv, i, i, mb);
            }
            add(&mut mv, bq, bq, ib);
            add(&mut mv, zq, zq, ib);
            // Blade first moment: ḣ·d/dt(S_b(−ζ e_t + β e_z)).
            for i in 0..2 {
                add(&mut mv, i, zq, -sb * et[i]);
                add(&mut mv, zq, i, -sb * et[i]);
                add(&mut md, i, zq, sb * er[i]);
                add(&mut md, zq, i, sb * er[i]);
                add(&mut gv, i, zq, sb * w * er[i]);
                add(&mut gd, i, zq, sb * w * et[i]);
            }
            add(&mut mv, 2, bq, sb);
            add(&mut mv, bq, 2, sb);
            // Centrifugal softening terms of T.
            add(&mut kt, bq, bq, -w * w * i1);
            add(&mut kt, zq, zq, -w * w * e * sb);
            if tilt {
                for i in 0..2 {
                    let ai = 3 + i;
                    for j in 0..2 {
                        let aj = 3 + j;
                        // ½ I_0 ġ², ġ = e_tᵀȧ − Ω e_rᵀa.
                        add(&mut mv, ai, aj, i0 * et[i] * et[j]);
                        add(&mut md, ai, aj, -i0 * (er[i] * et[j] + et[i] * er[j]));
                        add(&mut gv, ai, aj, -i0 * w * et[i] * er[j]);
                        add(&mut gd, ai, aj, -i0 * w * (-er[i] * er[j] + et[i] * et[j]));
                        // ½ I_0 Ω²(e_rᵀa)² − ½ I_0 Ω² g².
                        add(
                            &mut kt,
                            ai,
                            aj,
                            i0 * w * w * (er[i] * er[j] - et[i] * et[j]),
                        );
                    }
                    // −I_1 ġ β̇.
                    add(&mut mv, ai, bq, -i1 * et[i]);
                    add(&mut mv, bq, ai, -i1 * et[i]);
                    add(&mut md, ai, bq, i1 * er[i]);
                    add(&mut md, bq, ai, i1 * er[i]);
                    add(&mut gv, bq, ai, i1 * w * er[i]);
                    add(&mut gd, bq, ai, i1 * w * et[i]);
                    // Ω² I_1 β g.
                    add(&mut kt, bq, ai, w * w * i1 * et[i]);
                    add(&mut kt, ai, bq, w * w * i1 * et[i]);
                    // −S_0 ġ ż_h.
                    add(&mut mv, 2, ai, -s0 * et[i]);
                    add(&mut mv, ai, 2, -s0 * et[i]);
                    add(&mut md, 2, ai, s0 * er[i]);
                    add(&mut md, ai, 2, s0 * er[i]);
                    add(&mut gv, 2, ai, s0 * w * er[i]);
                    add(&mut gd, 2, ai, s0 * w * et[i]);
                }
            }
        }
        if self.cfg.blade_inertia_at_hub == BladeInertiaAtHub::AlreadyInStructure {
            let nb = nbl as f64;
            for i in 0..3 {
                mv[(i, i)] -= nb * mb;
            }
            if tilt {
                mv[(3, 3)] -= 0.5 * nb * i0;
                mv[(4, 4)] -= 0.5 * nb * i0;
            }
        }
        let mut c = Mat::<f64>::zeros(n, n);
        let mut k = Mat::<f64>::zeros(n, n);
        for i in 0..n {
            for j in 0..n {
                c[(i, j)] = w * md[(i, j)] + gv[(i, j)] - gv[(j, i)];
                k[(i, j)] = w * gd[(i, j)] - kt[(i, j)];
            }
        }
        for kb in 0..nbl {
            let (bq, zq) = (nh + kb, nh + nbl + kb);
            c[(bq, bq)] += self.c_flap;
            c[(zq, zq)] += self.c_lag;
            k[(bq, bq)] += self.k_flap;
            k[(zq, zq)] += self.k_lag;
        }
        let mut dofs = self.hub_names.clone();
        for sym in ["flap", "lag"] {
            dofs.extend((0..nbl).map(|kb| format!("blade{kb}.{sym}")));
        }
        let mut out = SecondOrderModel { m: mv, c, k, dofs };
        self.mirror(&mut out);
        out
    }

    /// The Coleman transform of [`RotorModel::rotating_frame_matrices`] at ψ, computed
    /// numerically: with `q_rot = T q_mb`, `T = blkdiag(I_hub, T_N(ψ), T_N(ψ))`, `Ṫ = Ω dT/dψ`,
    ///
    /// ```text
    /// M_mb = TᵀMT,  C_mb = Tᵀ(2MṪ + CT),  K_mb = Tᵀ(MT̈ + CṪ + KT).
    /// ```
    ///
    /// For N_b ≥ 3 it does not depend on ψ and equals [`RotorModel::matrices`]; it exists to show
    /// that (the tests evaluate it at several ψ).
    pub fn multiblade_from_rotating(&self, psi_rad: f64) -> SecondOrderModel {
        let rot = self.rotating_frame_matrices(psi_rad);
        let nh = self.n_hub();
        let nbl = self.cfg.blades;
        let n = nh + 2 * nbl;
        let w = self.cfg.rotor_speed_rad_s;
        let ct = coleman_transform(nbl, psi_rad).expect("blades ≥ 3 and ψ finite");
        let embed = |b: &Mat<f64>, hub: f64| {
            let mut t = Mat::<f64>::zeros(n, n);
            for i in 0..nh {
                t[(i, i)] = hub;
            }
            for blk in 0..2 {
                let o = nh + blk * nbl;
                for i in 0..nbl {
                    for j in 0..nbl {
                        t[(o + i, o + j)] = b[(i, j)];
                    }
                }
            }
            t
        };
        let t = embed(&ct.t, 1.0);
        let td = embed(&ct.dt_dpsi, 0.0) * w;
        let tdd = embed(&ct.d2t_dpsi2, 0.0) * (w * w);
        let tt = t.transpose();
        let m = tt * &rot.m * &t;
        let c = tt * (&rot.m * &td * 2.0 + &rot.c * &t);
        let k = tt * (&rot.m * &tdd + &rot.c * &td + &rot.k * &t);
        SecondOrderModel {
            m,
            c,
            k,
            dofs: self.model.dofs.clone(),
        }
    }

    /// The indices (into [`RotorModel::matrices`]) of the multiblade coordinates that load the
    /// hub.
    pub fn hub_loading_indices(&self) -> Vec<usize> {
        let nh = self.n_hub();
        self.coords
            .iter()
            .enumerate()
            .filter(|(_, q)| q.loads_hub)
            .map(|(j, _)| nh + j)
            .collect()
    }

    /// The model reduced to the hub DOFs and the hub-loading coordinates (the others are exactly
    /// decoupled from the hub: they neither load it nor are excited by it), hub DOFs first.
    pub fn hub_coupled_model(&self) -> &SecondOrderModel {
        &self.coupled
    }

    fn reduce_to_hub_coupled(&self) -> SecondOrderModel {
        let mut keep: Vec<usize> = (0..self.n_hub()).collect();
        keep.extend(self.hub_loading_indices());
        let pick =
            |a: &Mat<f64>| Mat::from_fn(keep.len(), keep.len(), |i, j| a[(keep[i], keep[j])]);
        SecondOrderModel {
            m: pick(&self.model.m),
            c: pick(&self.model.c),
            k: pick(&self.model.k),
            dofs: keep.iter().map(|&i| self.model.dofs[i].clone()).collect(),
        }
    }

    /// Writes the rotor's dynamic stiffness at the hub, `K(ω) = D_hh − D_hq D_qq⁻¹ D_qh` with
    /// `D = K + jωC − ω²M` (n_hub × n_hub, complex; N/m, N/rad, N·m/m, N·m/rad by entry), into
    /// `out`: the force `f_A = K(ω) y` the hub must apply to move the rotor with the hub
    /// displacement phasors y (the device convention of DESIGN.md).
    ///
    /// # Errors
    /// [`RotorError::Dimension`] for a wrong buffer, [`RotorError::BadFrequency`] for a
    /// non-finite ω, [`RotorError::SingularInternal`] at an undamped hub-fixed rotor resonance.
    pub fn dynamic_stiffness_into(
        &self,
        omega_rad_s: f64,
        mut out: MatMut<'_, c64>,
    ) -> Result<(), RotorError> {
        let nh = self.n_hub();
        if out.nrows() != nh || out.ncols() != nh {
            return Err(RotorError::Dimension {
                what: "dynamic stiffness buffer",
                given: out.nrows().max(out.ncols()),
                expected: nh,
            });
        }
        let (d, n) = self.coupled_dynamic(omega_rad_s)?;
        let ni = n - nh;
        let (dii, mut x) = split_solve_inputs(&d, n, nh);
        let coupled = self.hub_loading_indices();
        solve_dense(dii, ni, &mut x, nh).map_err(|p| RotorError::SingularInternal {
            omega_rad_s,
            coordinate: self.model.dofs[coupled[p]].clone(),
        })?;
        for i in 0..nh {
            for j in 0..nh {
                let mut v = d[i * n + j];
                for p in 0..ni {
                    v -= d[i * n + nh + p] * x[p * nh + j];
                }
                out[(i, j)] = v;
            }
        }
        Ok(())
    }

    /// [`RotorModel::dynamic_stiffness_into`] in a new matrix.
    ///
    /// # Errors
    /// As [`RotorModel::dynamic_stiffness_into`].
    pub fn dynamic_stiffness(&self, omega_rad_s: f64) -> Result<Mat<c64>, RotorError> {
        let nh = self.n_hub();
        let mut k = Mat::<c64>::zeros(nh, nh);
        self.dynamic_stiffness_into(omega_rad_s, k.as_mut())?;
        Ok(k)
    }

    /// The multiblade coordinate phasors (rad) of the hub-loading coordinates, in the order of
    /// [`RotorModel::hub_loading_indices`], for hub displacement phasors `y_hub` at ω:
    /// `q = −D_qq⁻¹ D_qh y`. The other coordinates are not excited by the hub (zero).
    ///
    /// # Errors
    /// [`RotorError::Dimension`] for a wrong-length `y_hub`; as
    /// [`RotorModel::dynamic_stiffness_into`] otherwise.
    pub fn internal_motion(&self, omega_rad_s: f64, y_hub: &[c64]) -> Result<Vec<c64>, RotorError> {
        let nh = self.n_hub();
        if y_hub.len() != nh {
            return Err(RotorError::Dimension {
                what: "hub motion",
                given: y_hub.len(),
                expected: nh,
            });
        }
        let (d, n) = self.coupled_dynamic(omega_rad_s)?;
        let ni = n - nh;
        let (dii, x) = split_solve_inputs(&d, n, nh);
        let mut rhs: Vec<c64> = (0..ni)
            .map(|p| -(0..nh).map(|j| x[p * nh + j] * y_hub[j]).sum::<c64>())
            .collect();
        let coupled = self.hub_loading_indices();
        solve_dense(dii, ni, &mut rhs, 1).map_err(|p| RotorError::SingularInternal {
            omega_rad_s,
            coordinate: self.model.dofs[coupled[p]].clone(),
        })?;
        Ok(rhs)
    }

    /// `D(ω) = K + jωC − ω²M` of the hub-coupled model, row-major, and its size.
    fn coupled_dynamic(&self, omega_rad_s: f64) -> Result<(Vec<c64>, usize), RotorError> {
        if !omega_rad_s.is_finite() {
            return Err(RotorError::BadFrequency {
                omega_rad_s,
                reason: "it must be finite",
            });
        }
        let red = self.hub_coupled_model();
        let n = red.m.nrows();
        let w = omega_rad_s;
        let mut d = vec![c64::new(0.0, 0.0); n * n];
        for i in 0..n {
            for j in 0..n {
                d[i * n + j] = c64::new(red.k[(i, j)] - w * w * red.m[(i, j)], w * red.c[(i, j)]);
            }
        }
        Ok((d, n))
    }

    /// A state-space form of the rotor as seen by the hub, in the device convention: inputs the
    /// hub displacements, velocities and accelerations `[y; ẏ; ÿ]` (3·n_hub), outputs the hub
    /// forces `f_A` the hub applies to the rotor (n_hub) and the hub-loading multiblade
    /// coordinates (rad). States `[q; q̇]` of those coordinates:
    ///
    /// ```text
    /// q̈ = −M_qq⁻¹ (K_qq q + C_qq q̇ + K_qh y + C_qh ẏ + M_qh ÿ)
    /// f_A = K_hh y + C_hh ẏ + M_hh ÿ + K_hq q + C_hq q̇ + M_hq q̈
    /// ```
    ///
    /// so `f_A(jω) = K(ω) y` ([`RotorModel::dynamic_stiffness`]). Channels, with `h` the hub
    /// prefix and `r` the rotor prefix: inputs `h.dx h.dy h.dz [h.rx h.ry]`, `h.vx … [h.vrx
    /// h.vry]`, `h.ax … [h.arx h.ary]`; outputs `h.fx h.fy h.fz [h.mx h.my]`, then `r.beta_0`,
    /// `r.zeta_1c`, …. To close it with an airframe plant whose inputs are the hub forces: the
    /// plant receives `f = f_H − f_A`.
    ///
    /// # Errors
    /// [`RotorError::StateSpace`] if the channel names collide or the constructor rejects the
    /// matrices.
    pub fn hub_impedance_state_space(
        &self,
        names: &RotorChannelNames,
    ) -> Result<StateSpace, RotorError> {
        let red = self.hub_coupled_model();
        let nt = self.n_hub();
        let n = red.m.nrows();
        let ni = n - nt;
        let blk = |a: &Mat<f64>, r0: usize, nr: usize, c0: usize, nc: usize| {
            Mat::from_fn(nr, nc, |i, j| a[(r0 + i, c0 + j)])
        };
        let mii = blk(&red.m, nt, ni, nt, ni);
        let llt = mii
            .llt(Side::Lower)
            .expect("the multiblade mass block is diagonal and positive");
        // M_qq⁻¹ [K_qq C_qq K_qh C_qh M_qh]
        let rhs = Mat::from_fn(ni, 2 * ni + 3 * nt, |i, j| {
            let (src, col) = if j < ni {
                (&red.k, nt + j)
            } else if j < 2 * ni {
                (&red.c, nt + j - ni)
            } else if j < 2 * ni + nt {
                (&red.k, j - 2 * ni)
            } else if j < 2 * ni + 2 * nt {
                (&red.c, j - 2 * ni - nt)
            } else {
                (&red.m, j - 2 * ni - 2 * nt)
            };
            src[(nt + i, col)]
        });
        let x = llt.solve(&rhs);
        let mut a = Mat::<f64>::zeros(2 * ni, 2 * ni);
        let mut b = Mat::<f64>::zeros(2 * ni, 3 * nt);
        let mut c = Mat::<f64>::zeros(nt + ni, 2 * ni);
        let mut d = Mat::<f64>::zeros(nt + ni, 3 * nt);
        for i in 0..ni {
            a[(i, ni + i)] = 1.0;
            for j in 0..2 * ni {
                a[(ni + i, j)] = -x[(i, j)];
            }
            for j in 0..3 * nt {
                b[(ni + i, j)] = -x[(i, 2 * ni + j)];
            }
            c[(nt + i, i)] = 1.0;
        }
        let mhq = blk(&red.m, 0, nt, nt, ni);
        let mx = &mhq * &x;
        for i in 0..nt {
            for j in 0..ni {
                c[(i, j)] = red.k[(i, nt + j)] - mx[(i, j)];
                c[(i, ni + j)] = red.c[(i, nt + j)] - mx[(i, ni + j)];
            }
            for j in 0..nt {
                d[(i, j)] = red.k[(i, j)] - mx[(i, 2 * ni + j)];
                d[(i, nt + j)] = red.c[(i, j)] - mx[(i, 2 * ni + nt + j)];
                d[(i, 2 * nt + j)] = red.m[(i, j)] - mx[(i, 2 * ni + 2 * nt + j)];
            }
        }
        let h = &names.hub_prefix;
        let axes = ["x", "y", "z", "x", "y"];
        let mut inputs = Vec::with_capacity(3 * nt);
        for (tp, rp, qt, qr) in [
            ("d", "r", Quantity::Displacement, Quantity::Rotation),
            ("v", "vr", Quantity::Velocity, Quantity::AngularVelocity),
            (
                "a",
                "ar",
                Quantity::Acceleration,
                Quantity::AngularAcceleration,
            ),
        ] {
            for (i, ax) in axes.iter().enumerate().take(nt) {
                inputs.push(if i < 3 {
                    Channel::new(format!("{h}.{tp}{ax}"), qt)
                } else {
                    Channel::new(format!("{h}.{rp}{ax}"), qr)
                });
            }
        }
        let mut outputs: Vec<Channel> = axes
            .iter()
            .enumerate()
            .take(nt)
            .map(|(i, ax)| {
                if i < 3 {
                    Channel::new(format!("{h}.f{ax}"), Quantity::Force)
                } else {
                    Channel::new(format!("{h}.m{ax}"), Quantity::Moment)
                }
            })
            .collect();
        outputs.extend(
            red.dofs[nt..]
                .iter()
                .map(|q| Channel::new(format!("{}.{q}", names.rotor_prefix), Quantity::Rotation)),
        );
        StateSpace::new(a, b, c, d, inputs, outputs)
            .map_err(|e| RotorError::StateSpace(e.to_string()))
    }

    /// Couples the rotor to a structure given by its second-order matrices (n × n; `c` may be
    /// zero) at the hub DOFs `hub_indices` (one structure DOF index per rotor hub DOF, in the
    /// order of [`RotorModel::hub_dofs`], the structure's DOF along the same global axis):
    /// returns `(n + n_q) × (n + n_q)` matrices with the hub-loading multiblade coordinates
    /// appended after the structure's DOFs:
    ///
    /// ```text
    /// M' = [[M + Lᵀ M_hh L, Lᵀ M_hq], [M_qh L, M_qq]]   (and the same for C', K')
    /// ```
    ///
    /// with L the Boolean map from structure DOFs to the hub DOFs. The structure's own mass at the
    /// hub must not contain the blades when the config says [`BladeInertiaAtHub::Included`].
    ///
    /// # Errors
    /// [`RotorError::Dimension`] for non-square or mismatched matrices or a wrong number of
    /// indices; [`RotorError::HubIndex`] for an index out of range or repeated.
    pub fn couple_to_structure(
        &self,
        m: &Mat<f64>,
        c: &Mat<f64>,
        k: &Mat<f64>,
        hub_indices: &[usize],
    ) -> Result<SecondOrderModel, RotorError> {
        let n = m.nrows();
        for (what, a) in [
            ("structure mass", m),
            ("structure damping", c),
            ("structure stiffness", k),
        ] {
            if a.nrows() != n || a.ncols() != n {
                return Err(RotorError::Dimension {
                    what,
                    given: a.nrows().max(a.ncols()),
                    expected: n,
                });
            }
        }
        let nt = self.n_hub();
        if hub_indices.len() != nt {
            return Err(RotorError::Dimension {
                what: "hub dof indices",
                given: hub_indices.len(),
                expected: nt,
            });
        }
        for (i, &ix) in hub_indices.iter().enumerate() {
            if ix >= n {
                return Err(RotorError::HubIndex {
                    dof: self.hub_names[i].clone(),
                    index: ix,
                    reason: format!("is outside the {n}-dof structure"),
                });
            }
            if hub_indices[..i].contains(&ix) {
                return Err(RotorError::HubIndex {
                    dof: self.hub_names[i].clone(),
                    index: ix,
                    reason: "is used for two hub dofs".into(),
                });
            }
        }
        let l = Mat::from_fn(nt, n, |i, j| if hub_indices[i] == j { 1.0 } else { 0.0 });
        self.couple_to_structure_map(m, c, k, &l)
    }

    /// Couples the rotor to a structure whose hub motion is a linear map of its coordinates,
    /// `y_hub = L q` (L: n_hub × n, e.g. the hub rows Φ_h of a modal structure, or recovery rows
    /// of a reduced one): returns the `(n + n_q)`-DOF model
    ///
    /// ```text
    /// M' = [[M + Lᵀ M_hh L, Lᵀ M_hq], [M_qh L, M_qq]]   (and the same for C', K')
    /// ```
    ///
    /// with the hub-loading multiblade coordinates q appended (DOF names `structure.{i}`, then
    /// `beta_0`, …). This is the virtual-work coupling: the hub force f_A acts on the structure as
    /// the generalized force `−Lᵀ f_A`. With the structure's own damping zero pass a zero `c`.
    ///
    /// # Errors
    /// [`RotorError::Dimension`] for non-square or mismatched matrices or an L of the wrong
    /// shape; [`RotorError::BadParameter`] for a non-finite entry of L.
    ///
    /// ```
    /// use faer::Mat;
    /// use rotorvib_cms::*;
    /// let rotor = RotorModel::new(RotorConfig {
    ///     blades: 3,
    ///     blade: BladeProperties {
    ///         mass_kg: 50.0, first_moment_kg_m: 100.0, inertia_kg_m2: 260.0, hinge_offset_m: 0.2,
    ///         flap_freq_hz: 5.0, lag_freq_hz: 2.5, flap_damping_ratio: 0.02, lag_damping_ratio: 0.1,
    ///     },
    ///     rotor_speed_rad_s: 30.0,
    ///     rotation: RotationSense::CounterClockwiseFromAbove,
    ///     hub_dofs: HubDofs::Translations,
    ///     blade_inertia_at_hub: BladeInertiaAtHub::Included,
    /// }).unwrap();
    /// // One structural mode whose shape moves the hub by (0.1, 0.2, 0.3) m per unit η.
    /// let m = Mat::from_fn(1, 1, |_, _| 1.0);
    /// let k = Mat::from_fn(1, 1, |_, _| 400.0);
    /// let l = Mat::from_fn(3, 1, |i, _| 0.1 * (i + 1) as f64);
    /// let s = rotor.couple_to_structure_map(&m, &Mat::zeros(1, 1), &k, &l).unwrap();
    /// assert_eq!(s.dofs, vec!["structure.0", "beta_0", "zeta_1c", "zeta_1s"]);
    /// // The blades' rigid mass 150 kg is seen through the mode: 1 + 150·(0.01 + 0.04 + 0.09).
    /// assert!((s.m[(0, 0)] - 22.0).abs() < 1e-12);
    /// ```
    pub fn couple_to_structure_map(
        &self,
        m: &Mat<f64>,
        c: &Mat<f64>,
        k: &Mat<f64>,
        hub_map: &Mat<f64>,
    ) -> Result<SecondOrderModel, RotorError> {
        let n = m.nrows();
        for (what, a) in [
            ("structure mass", m),
            ("structure damping", c),
            ("structure stiffness", k),
        ] {
            if a.nrows() != n || a.ncols() != n {
                return Err(RotorError::Dimension {
                    what,
                    given: a.nrows().max(a.ncols()),
                    expected: n,
                });
            }
        }
        let nt = self.n_hub();
        if hub_map.nrows() != nt || hub_map.ncols() != n {
            return Err(RotorError::Dimension {
                what: "hub map L (rows: hub dofs, columns: structure dofs)",
                given: if hub_map.nrows() != nt {
                    hub_map.nrows()
                } else {
                    hub_map.ncols()
                },
                expected: if hub_map.nrows() != nt { nt } else { n },
            });
        }
        for i in 0..nt {
            for j in 0..n {
                if !hub_map[(i, j)].is_finite() {
                    return Err(bad(
                        "hub_map",
                        hub_map[(i, j)],
                        format!("entry ({i}, {j}) for `{}` is not finite", self.hub_names[i]),
                    ));
                }
            }
        }
        let red = self.hub_coupled_model();
        let nr = red.m.nrows();
        let ni = nr - nt;
        // E = blkdiag(L, I): rotor DOFs = E [q_structure; q_mb].
        let e = Mat::from_fn(nr, n + ni, |i, j| {
            if i < nt {
                if j < n { hub_map[(i, j)] } else { 0.0 }
            } else if j == n + i - nt {
                1.0
            } else {
                0.0
            }
        });
        let grow = |s: &Mat<f64>, rr: &Mat<f64>| {
            let mut o = e.transpose() * rr * &e;
            for i in 0..n {
                for j in 0..n {
                    o[(i, j)] += s[(i, j)];
                }
            }
            o
        };
        let mut dofs: Vec<String> = (0..n).map(|i| format!("structure.{i}")).collect();
        dofs.extend(red.dofs[nt..].iter().cloned());
        Ok(SecondOrderModel {
            m: grow(m, &red.m),
            c: grow(c, &red.c),
            k: grow(k, &red.k),
            dofs,
        })
    }
}

impl RotorModel {
    /// Attaches the rotor to an exported modal plant (the airframe from
    /// [`crate::export_state_space`]) and returns the plant with the rotor in it: the same input
    /// and output channels, in the same order, followed by the hub-loading multiblade coordinate
    /// outputs `{rotor_prefix}.beta_0`, … (rad).
    ///
    /// The plant's modal coordinates η (M = I, C = diag(2ζω), K = diag(ω²)) are coupled to the
    /// rotor by [`RotorModel::couple_to_structure_map`] with the hub map read from the plant's
    /// hub output rows, `hub_outputs` naming its displacement (x, y, z) and rotation (rx, ry)
    /// channels of the hub node in the order of [`RotorModel::hub_dofs`] (global axes). Each
    /// input's modal weights are the plant's B rows, each output's its C rows (an acceleration
    /// output's weights are recovered from `−ω²` and `−2ζω` and checked against its D), and the
    /// result is formed by [`SecondOrderModel::state_space`]. With the blades already lumped at
    /// the hub of the airframe model, build the rotor with [`BladeInertiaAtHub::AlreadyInStructure`].
    ///
    /// # Errors
    /// [`RotorError::Channel`] for an unknown or non-motion hub output, a wrong number of hub
    /// outputs, an acceleration output whose modal weight cannot be recovered (an undamped
    /// rigid-body mode) or a plant that is not in the exported modal form;
    /// [`RotorError::StateSpace`] for a rotor channel name that collides with a plant channel.
    pub fn attach_to_modal_plant(
        &self,
        plant: &ModalModel,
        hub_outputs: &[&str],
        rotor_prefix: &str,
    ) -> Result<StateSpace, RotorError> {
        let ss = &plant.state_space;
        let nm = plant.omega_rad_s.len();
        let err = |channel: &str, reason: String| RotorError::Channel {
            channel: channel.to_string(),
            reason,
        };
        if ss.n_states() != 2 * nm || plant.two_zeta_omega.len() != nm {
            return Err(err(
                "plant",
                format!(
                    "{} states for {nm} modes: not the exported modal form",
                    ss.n_states()
                ),
            ));
        }
        let a = ss.a();
        for i in 0..nm {
            let w2 = plant.omega_rad_s[i] * plant.omega_rad_s[i];
            let ok = a[(2 * i, 2 * i + 1)] == 1.0
                && (a[(2 * i + 1, 2 * i)] + w2).abs() <= 1e-12 * w2.max(1.0)
                && (a[(2 * i + 1, 2 * i + 1)] + plant.two_zeta_omega[i]).abs()
                    <= 1e-12 * plant.two_zeta_omega[i].abs().max(1.0);
            if !ok {
                return Err(err(
                    "plant",
                    format!("mode {i}: A is not the block [[0, 1], [−ω², −2ζω]] of its modal data"),
                ));
            }
        }
        let nt = self.n_hub();
        if hub_outputs.len() != nt {
            return Err(err(
                "hub outputs",
                format!(
                    "{} given, the rotor has {nt} hub dofs ({})",
                    hub_outputs.len(),
                    self.hub_names.join(", ")
                ),
            ));
        }
        let mut l = Mat::<f64>::zeros(nt, nm);
        for (h, name) in hub_outputs.iter().enumerate() {
            let o = ss
                .output_index(name)
                .map_err(|e| err(name, e.to_string()))?;
            let q = ss.outputs()[o].quantity;
            let want = if h < 3 {
                Quantity::Displacement
            } else {
                Quantity::Rotation
            };
            if q != want {
                return Err(err(
                    name,
                    format!(
                        "hub output for `{}` must be a {want}, it is a {q}",
                        self.hub_names[h]
                    ),
                ));
            }
            for i in 0..nm {
                l[(h, i)] = ss.c()[(o, 2 * i)];
            }
        }
        let eye = Mat::<f64>::identity(nm, nm);
        let cs = Mat::from_fn(
            nm,
            nm,
            |i, j| {
                if i == j { plant.two_zeta_omega[i] } else { 0.0 }
            },
        );
        let ks = Mat::from_fn(nm, nm, |i, j| {
            if i == j {
                plant.omega_rad_s[i] * plant.omega_rad_s[i]
            } else {
                0.0
            }
        });
        let coupled = self.couple_to_structure_map(&eye, &cs, &ks, &l)?;
        let n = coupled.m.nrows();
        let inputs: Vec<DofLoad> = ss
            .inputs()
            .iter()
            .enumerate()
            .map(|(j, ch)| DofLoad {
                name: ch.name.clone(),
                quantity: ch.quantity,
                weights: (0..n)
                    .map(|i| if i < nm { ss.b()[(2 * i + 1, j)] } else { 0.0 })
                    .collect(),
            })
            .collect();
        let mut outputs = Vec::with_capacity(ss.n_outputs() + n - nm);
        for (o, ch) in ss.outputs().iter().enumerate() {
            let c = ss.c();
            let mut w = vec![0.0; n];
            match ch.quantity {
                Quantity::Displacement | Quantity::Rotation => {
                    for i in 0..nm {
                        w[i] = c[(o, 2 * i)];
                    }
                }
                Quantity::Velocity
                | Quantity::AngularVelocity
                | Quantity::Acceleration
                | Quantity::AngularAcceleration => {
                    // The export's own modal weights (an acceleration row of an undamped
                    // rigid-body mode is zero and would not give them back).
                    if plant.output_weights.nrows() != ss.n_outputs()
                        || plant.output_weights.ncols() != nm
                    {
                        return Err(err(
                            &ch.name,
                            "the modal model's output weights do not match its plant: not the exported modal form".into(),
                        ));
                    }
                    for i in 0..nm {
                        w[i] = plant.output_weights[(o, i)];
                    }
                }
                other => {
                    return Err(err(&ch.name, format!("a plant output cannot be a {other}")));
                }
            }
            outputs.push(DofOutput {
                name: ch.name.clone(),
                quantity: ch.quantity,
                weights: w,
            });
        }
        for (q, name) in coupled.dofs.iter().enumerate().skip(nm) {
            outputs.push(DofOutput {
                name: format!("{rotor_prefix}.{name}"),
                quantity: Quantity::Rotation,
                weights: (0..n).map(|i| if i == q { 1.0 } else { 0.0 }).collect(),
            });
        }
        coupled.state_space(&inputs, &outputs)
    }
}

/// Splits the row-major `d` (n×n, first nt terminal) into the internal block and the column
/// block `D_qh` (ni × nt, row-major).
fn split_solve_inputs(d: &[c64], n: usize, nt: usize) -> (Vec<c64>, Vec<c64>) {
    let ni = n - nt;
    let mut dii = vec![c64::new(0.0, 0.0); ni * ni];
    let mut dih = vec![c64::new(0.0, 0.0); ni * nt];
    for i in 0..ni {
        for j in 0..ni {
            dii[i * ni + j] = d[(nt + i) * n + nt + j];
        }
        for j in 0..nt {
            dih[i * nt + j] = d[(nt + i) * n + j];
        }
    }
    (dii, dih)
}

/// Solves `A X = B` in place (A n×n row-major, B n×nrhs row-major) by Gaussian elimination with
/// partial pivoting; `Err(p)` if pivot p vanishes relative to the largest entry of A.
fn solve_dense(mut a: Vec<c64>, n: usize, b: &mut [c64], nrhs: usize) -> Result<(), usize> {
    let scale = a.iter().map(|v| v.norm()).fold(0.0, f64::max);
    let tol = 1e-13 * scale;
    let mut perm: Vec<usize> = (0..n).collect();
    for p in 0..n {
        let (mut best, mut best_abs) = (p, a[p * n + p].norm());
        for r in (p + 1)..n {
            let v = a[r * n + p].norm();
            if v > best_abs {
                best = r;
                best_abs = v;
            }
        }
        if best_abs.is_nan() || best_abs <= tol {
            return Err(perm[p]);
        }
        if best != p {
            for j in 0..n {
                a.swap(p * n + j, best * n + j);
            }
            for j in 0..nrhs {
                b.swap(p * nrhs + j, best * nrhs + j);
            }
            perm.swap(p, best);
        }
        let inv = c64::new(1.0, 0.0) / a[p * n + p];
        for r in (p + 1)..n {
            let f = a[r * n + p] * inv;
            if f == c64::new(0.0, 0.0) {
                continue;
            }
            for j in p..n {
                let v = a[p * n + j];
                a[r * n + j] -= f * v;
            }
            for j in 0..nrhs {
                let v = b[p * nrhs + j];
                b[r * nrhs + j] -= f * v;
            }
        }
    }
    for p in (0..n).rev() {
        let inv = c64::new(1.0, 0.0) / a[p * n + p];
        for j in 0..nrhs {
            let mut v = b[p * nrhs + j];
            for q in (p + 1)..n {
                v -= a[p * n + q] * b[q * nrhs + j];
            }
            b[p * nrhs + j] = v * inv;
        }
    }
    Ok(())
}
