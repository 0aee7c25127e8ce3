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

use faer::linalg::solvers::Solve;
use faer::{Mat, Side};
use rotorvib_ss::{Channel, Quantity, StateSpace};
use std::f64::consts::PI;
use thiserror::Error;

mod coupling;
mod model;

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
/// convention (docs/theory.md) of a terminal force. The cyclic blocks of order n are, per unit N_b/2,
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

pub(super) fn bad(name: &'static str, value: f64, reason: impl Into<String>) -> RotorError {
    RotorError::BadParameter {
        name,
        value,
        reason: reason.into(),
    }
}

pub(super) fn check_blade(b: &BladeProperties) -> Result<(), RotorError> {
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
