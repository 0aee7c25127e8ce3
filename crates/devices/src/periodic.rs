//! Periodic devices (the anisotropic mast absorber), their harmonic-balance closure on the
//! plant's frequency response, and their Floquet stability check.
//!
//! A periodic network has constant M and coefficients periodic with fundamental Ω_p:
//! `C(t) = Σ_k C_k e^{jkΩ_p t}`, `K(t) = Σ_k K_k e^{jkΩ_p t}`. For DOF motion
//! `x(t) = Σ_m X_m e^{jν_m t}`, ν_m = ω + mΩ_p, the force harmonic at ν_n is
//! `F_n = Σ_m H_{n−m}(ν_m) X_m` with `H_k(ν) = K_k + jνC_k − δ_{k0} ν² M` (docs/devices.md).

use crate::device::{Bounds, Parameter, Role, Terminal, TerminalAxis};
use crate::error::DeviceError;
use crate::linalg::solve_in_place;
use faer::{Mat, MatMut, c64};
use rotorvib_ss::{Quantity, StateSpace};
use std::f64::consts::PI;

/// A linear time-periodic device: the interface of the harmonic closure and the Floquet check.
///
/// Time origin: the rotor azimuth is ψ = Ωt with ψ = 0 at t = 0, so the response depends on the
/// load's phase relative to the rotor.
pub trait PeriodicDevice: Send + Sync + std::fmt::Debug {
    /// The terminals, in documented order (n_t).
    fn terminals(&self) -> &[Terminal];
    /// Labels of the internal DOFs (n_i).
    fn internal_outputs(&self) -> Vec<String>;
    /// The fundamental Ω_p (rad/s) of the coefficients (2Ω for the mast absorber).
    fn fundamental_rad_s(&self) -> f64;
    /// The highest harmonic P of Ω_p present in C(t), K(t).
    fn max_coefficient_harmonic(&self) -> usize;
    /// Writes `H_k(ν) = K_k + jνC_k − δ_{k0}ν²M` (n×n, n = n_t + n_i, DOFs terminals first):
    /// the block that maps the DOF harmonic at ν to the force harmonic at ν + kΩ_p. Zero for
    /// |k| > P. `out` must be n×n (an internal invariant: the closure allocates it).
    fn harmonic_coefficient_into(&self, k: i32, nu_rad_s: f64, out: MatMut<'_, c64>);
    /// The real time-domain matrices `(M, C(t), K(t))` at time t (s), n×n.
    fn matrices_at(&self, t_s: f64) -> (Mat<f64>, Mat<f64>, Mat<f64>);
    /// Parameters with units, bounds and tunable flags.
    fn parameters(&self) -> Vec<Parameter>;
    /// Changes one parameter.
    ///
    /// # Errors
    /// [`DeviceError::UnknownParameter`] or [`DeviceError::OutOfBounds`].
    fn set_parameter(&mut self, name: &str, value: f64) -> Result<(), DeviceError>;
    /// The mass the device brings, kg.
    fn added_mass_kg(&self) -> f64;
    /// Treatment or fixture.
    fn role(&self) -> Role;
}

/// Configuration of an anisotropic mast vibration absorber.
#[derive(Debug, Clone, PartialEq)]
pub struct AnisotropicMvaConfig {
    /// Absorber mass m, kg (> 0).
    pub mass_kg: f64,
    /// Beam stiffness along the rotating x axis, N/m (> 0).
    pub stiffness_x_n_per_m: f64,
    /// Beam stiffness along the rotating y axis, N/m (> 0).
    pub stiffness_y_n_per_m: f64,
    /// Beam damping along rotating x, N s/m (≥ 0).
    pub damping_x_n_s_per_m: f64,
    /// Beam damping along rotating y, N s/m (≥ 0).
    pub damping_y_n_s_per_m: f64,
    /// Rotor speed Ω, rad/s (> 0), counter-clockwise from x to y.
    pub rotor_speed_rad_s: f64,
}

/// The mast vibration absorber with k_x ≠ k_y (paper §3.3, eq. 21 corrected): terminals
/// `[hub_x, hub_y]`, internal `[absorber_x, absorber_y]`, all inertial. With r = q − h the
/// absorber's displacement from the hub and R(ψ) the rotation by ψ = Ωt, the beam force on
/// the absorber is `−R K_d Rᵀ r − R C_d d/dt(Rᵀ r) = −S(t) r − C(t) ṙ` with
///
/// ```text
/// S(t) = R (K_d − Ω C_d J) Rᵀ,  C(t) = R C_d Rᵀ,  K_d = diag(k_x, k_y), C_d = diag(c_x, c_y)
/// R Y Rᵀ = (a I + b J) + Re/Im parts at e^{±j2ψ}: (z/2)[[1, −j], [−j, −1]] e^{j2ψ} + c.c.,
/// a = (Y₀₀+Y₁₁)/2, b = (Y₁₀−Y₀₁)/2, z = (Y₀₀−Y₁₁)/2 + j(Y₀₁+Y₁₀)/2
/// ```
///
/// so Ω_p = 2Ω and P = 1; for Y = K_d this is k̄I + Δk[[cos2ψ, sin2ψ], [sin2ψ, −cos2ψ]].
/// The device force is `f_A = −(S r + C ṙ) = m q̈`. Added mass: m. Parameters: `mass_kg`,
/// `stiffness_x_n_per_m`, `stiffness_y_n_per_m`, `damping_x_n_s_per_m`, `damping_y_n_s_per_m`
/// (tunable), `rotor_speed_rad_s`.
#[derive(Debug, Clone)]
pub struct AnisotropicMva {
    cfg: AnisotropicMvaConfig,
    terminals: Vec<Terminal>,
}

impl AnisotropicMva {
    /// Builds the absorber.
    ///
    /// # Errors
    /// [`DeviceError::OutOfBounds`] for a non-positive mass, stiffness or rotor speed;
    /// [`DeviceError::Negative`] for negative damping.
    pub fn new(cfg: AnisotropicMvaConfig) -> Result<Self, DeviceError> {
        let s = AnisotropicMva {
            cfg,
            terminals: vec![
                Terminal::new("hub_x", TerminalAxis::X),
                Terminal::new("hub_y", TerminalAxis::Y),
            ],
        };
        for p in s.parameters() {
            p.bounds.check(&p.name, p.value)?;
        }
        Ok(s)
    }

    /// The rotating-frame relative stiffness `K_d − Ω C_d J` and damping `C_d`.
    fn frame_matrices(&self) -> ([[f64; 2]; 2], [[f64; 2]; 2]) {
        let c = &self.cfg;
        let w = c.rotor_speed_rad_s;
        (
            [
                [c.stiffness_x_n_per_m, w * c.damping_x_n_s_per_m],
                [-w * c.damping_y_n_s_per_m, c.stiffness_y_n_per_m],
            ],
            [[c.damping_x_n_s_per_m, 0.0], [0.0, c.damping_y_n_s_per_m]],
        )
    }
}

/// Harmonic k ∈ {−1, 0, 1} (of e^{j2ψ}) of R(ψ) Y R(ψ)ᵀ.
fn rotated_harmonic(y: &[[f64; 2]; 2], k: i32) -> [[c64; 2]; 2] {
    let a = 0.5 * (y[0][0] + y[1][1]);
    let b = 0.5 * (y[1][0] - y[0][1]);
    let z = c64::new(0.5 * (y[0][0] - y[1][1]), 0.5 * (y[0][1] + y[1][0]));
    let j = c64::new(0.0, 1.0);
    let one = c64::new(1.0, 0.0);
    match k {
        0 => [
            [c64::new(a, 0.0), c64::new(-b, 0.0)],
            [c64::new(b, 0.0), c64::new(a, 0.0)],
        ],
        1 => {
            let h = z * 0.5;
            [[h, -j * h], [-j * h, -one * h]]
        }
        -1 => {
            let h = z.conj() * 0.5;
            [[h, j * h], [j * h, -one * h]]
        }
        _ => [[c64::new(0.0, 0.0); 2]; 2],
    }
}

impl PeriodicDevice for AnisotropicMva {
    fn terminals(&self) -> &[Terminal] {
        &self.terminals
    }
    fn internal_outputs(&self) -> Vec<String> {
        vec!["absorber_x".into(), "absorber_y".into()]
    }
    fn fundamental_rad_s(&self) -> f64 {
        2.0 * self.cfg.rotor_speed_rad_s
    }
    fn max_coefficient_harmonic(&self) -> usize {
        1
    }
    fn harmonic_coefficient_into(&self, k: i32, nu_rad_s: f64, mut out: MatMut<'_, c64>) {
        assert!(
            out.nrows() == 4 && out.ncols() == 4,
            "harmonic block must be 4x4"
        );
        for i in 0..4 {
            for j in 0..4 {
                out[(i, j)] = c64::new(0.0, 0.0);
            }
        }
        let (x, cd) = self.frame_matrices();
        let sk = rotated_harmonic(&x, k);
        let ck = rotated_harmonic(&cd, k);
        let jn = c64::new(0.0, nu_rad_s);
        for i in 0..2 {
            for j in 0..2 {
                let v = sk[i][j] + jn * ck[i][j];
                out[(2 + i, 2 + j)] += v;
                out[(i, j)] += v;
                out[(2 + i, j)] -= v;
                out[(i, 2 + j)] -= v;
            }
        }
        if k == 0 {
            let w2m = nu_rad_s * nu_rad_s * self.cfg.mass_kg;
            out[(2, 2)] -= c64::new(w2m, 0.0);
            out[(3, 3)] -= c64::new(w2m, 0.0);
        }
    }
    fn matrices_at(&self, t_s: f64) -> (Mat<f64>, Mat<f64>, Mat<f64>) {
        let psi = self.cfg.rotor_speed_rad_s * t_s;
        let (cs, sn) = (psi.cos(), psi.sin());
        let r = [[cs, -sn], [sn, cs]];
        let rot = |y: &[[f64; 2]; 2]| {
            let mut o = [[0.0; 2]; 2];
            for i in 0..2 {
                for j in 0..2 {
                    for a in 0..2 {
                        for b in 0..2 {
                            o[i][j] += r[i][a] * y[a][b] * r[j][b];
                        }
                    }
                }
            }
            o
        };
        let (x, cd) = self.frame_matrices();
        let (s, c) = (rot(&x), rot(&cd));
        let stamp = |blk: &[[f64; 2]; 2]| {
            let mut m = Mat::<f64>::zeros(4, 4);
            for i in 0..2 {
                for j in 0..2 {
                    let v = blk[i][j];
                    m[(2 + i, 2 + j)] += v;
                    m[(i, j)] += v;
                    m[(2 + i, j)] -= v;
                    m[(i, 2 + j)] -= v;
                }
            }
            m
        };
        let mut m = Mat::<f64>::zeros(4, 4);
        m[(2, 2)] = self.cfg.mass_kg;
        m[(3, 3)] = self.cfg.mass_kg;
        (m, stamp(&c), stamp(&s))
    }
    fn parameters(&self) -> Vec<Parameter> {
        let c = &self.cfg;
        let p = |name: &str, value, unit, tunable, bounds| Parameter {
            name: name.into(),
            value,
            unit,
            tunable,
            bounds,
        };
        vec![
            p("mass_kg", c.mass_kg, "kg", true, Bounds::POSITIVE),
            p(
                "stiffness_x_n_per_m",
                c.stiffness_x_n_per_m,
                "N/m",
                true,
                Bounds::POSITIVE,
            ),
            p(
                "stiffness_y_n_per_m",
                c.stiffness_y_n_per_m,
                "N/m",
                true,
                Bounds::POSITIVE,
            ),
            p(
                "damping_x_n_s_per_m",
                c.damping_x_n_s_per_m,
                "N s/m",
                true,
                Bounds::NON_NEGATIVE,
            ),
            p(
                "damping_y_n_s_per_m",
                c.damping_y_n_s_per_m,
                "N s/m",
                true,
                Bounds::NON_NEGATIVE,
            ),
            p(
                "rotor_speed_rad_s",
                c.rotor_speed_rad_s,
                "rad/s",
                false,
                Bounds::POSITIVE,
            ),
        ]
    }
    fn set_parameter(&mut self, name: &str, value: f64) -> Result<(), DeviceError> {
        let params = self.parameters();
        let Some(p) = params.iter().find(|p| p.name == name) else {
            return Err(DeviceError::UnknownParameter {
                name: name.into(),
                known: params
                    .iter()
                    .map(|p| p.name.clone())
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        };
        p.bounds.check(name, value)?;
        let c = &mut self.cfg;
        match name {
            "mass_kg" => c.mass_kg = value,
            "stiffness_x_n_per_m" => c.stiffness_x_n_per_m = value,
            "stiffness_y_n_per_m" => c.stiffness_y_n_per_m = value,
            "damping_x_n_s_per_m" => c.damping_x_n_s_per_m = value,
            "damping_y_n_s_per_m" => c.damping_y_n_s_per_m = value,
            _ => c.rotor_speed_rad_s = value,
        }
        Ok(())
    }
    fn added_mass_kg(&self) -> f64 {
        self.cfg.mass_kg
    }
    fn role(&self) -> Role {
        Role::Treatment
    }
}

// ---------------------------------------------------------------------------------------------
// Harmonic closure

/// The plant's frequency-response blocks at one frequency ν ≥ 0 (the loop partition of docs/theory.md: inputs
/// [w exogenous loads, u device forces], outputs [z performance sensors, y device terminal
/// displacements]).
#[derive(Debug, Clone, PartialEq)]
pub struct PlantBlocks {
    /// z from w, n_z × n_w.
    pub g_zw: Mat<c64>,
    /// z from u, n_z × n_t.
    pub g_zu: Mat<c64>,
    /// y from w, n_t × n_w.
    pub g_yw: Mat<c64>,
    /// y from u, n_t × n_t (displacement per force, m/N).
    pub g_yu: Mat<c64>,
}

/// What to do with a harmonic that lands on ν = 0 (for even N_b at ω = N_bΩ with Ω_p = 2Ω).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ZeroHarmonicPolicy {
    /// The plant has a finite static compliance: evaluate it at ν = 0.
    Evaluate,
    /// The plant is free-free (rigid-body poles at 0): its compliance at 0 is infinite, so the
    /// terminals' DC displacement is a rigid-body offset. It is fixed to zero (a gauge), the
    /// plant's DC equation is dropped and the plant is not evaluated at 0; the device's DC force
    /// then follows from its own internal equations (zero for an ungrounded device such as the
    /// mast absorber), and z at ν = 0 is reported as zero.
    FreeFree,
}

/// Settings of [`harmonic_response`].
#[derive(Debug, Clone, PartialEq)]
pub struct HarmonicConfig {
    /// The largest N tried (harmonics n = −N…N).
    pub max_harmonics: usize,
    /// Convergence: stop when raising N by one changes the physical phasors of y and z at +ω by
    /// less than this, relative to their largest magnitude.
    pub rel_tol: f64,
    /// Treatment of a harmonic at ν = 0.
    pub zero_harmonic: ZeroHarmonicPolicy,
}

/// One harmonic of the (analytic-signal) closed-loop response.
#[derive(Debug, Clone, PartialEq)]
pub struct HarmonicComponent {
    /// Index n: frequency ν = ω + nΩ_p.
    pub n: i32,
    /// ν, rad/s (may be negative).
    pub omega_rad_s: f64,
    /// Terminal displacements, m (n_t).
    pub y: Vec<c64>,
    /// Internal DOF displacements, m (n_i).
    pub internal: Vec<c64>,
    /// Performance outputs (n_z), in the units of the plant's z channels.
    pub z: Vec<c64>,
}

/// Where a harmonic landed on ν = 0 and what was done.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZeroHarmonicReport {
    /// Its index n.
    pub n: i32,
    /// The policy applied.
    pub policy: ZeroHarmonicPolicy,
}

/// The result of [`harmonic_response`].
///
/// The load `w(t) = Re(W e^{jωt})` is the real part of the analytic input `W e^{jωt}`; the
/// periodic system has real coefficients, so the real response is the real part of the
/// analytic response `Σ_n X_n e^{j(ω+nΩ_p)t}`. Its phasor at a frequency ν ≥ 0 is
/// `Σ_{ν_n = ν} X_n + Σ_{ν_n = −ν} conj(X_n)` ([`HarmonicResponse::phasor_at`]): real-linear in W.
#[derive(Debug, Clone, PartialEq)]
pub struct HarmonicResponse {
    /// The load frequency ω, rad/s.
    pub omega_rad_s: f64,
    /// The device's fundamental Ω_p, rad/s.
    pub fundamental_rad_s: f64,
    /// The N finally used.
    pub harmonics: usize,
    /// The smallest N tried: `⌈2ω/Ω_p⌉` (N_b for ω = N_bΩ), so that −ω is in the set.
    pub min_harmonics: usize,
    /// Whether the convergence test passed before `max_harmonics`.
    pub converged: bool,
    /// The relative change of the last step of N.
    pub last_relative_change: f64,
    /// All harmonics n = −N…N.
    pub components: Vec<HarmonicComponent>,
    /// The physical phasor of y at +ω (n_t).
    pub y_at_omega: Vec<c64>,
    /// The physical phasor of z at +ω (n_z).
    pub z_at_omega: Vec<c64>,
    /// A harmonic on ν = 0, if one occurred.
    pub zero_harmonic: Option<ZeroHarmonicReport>,
    /// How many distinct frequencies the plant was evaluated at.
    pub plant_evaluations: usize,
}

impl HarmonicResponse {
    /// The physical phasors `(y, internal, z)` at ν ≥ 0 (rad/s): the sum of the components at
    /// +ν and the conjugates of those at −ν (matched to 1e-9 relative), or `None` if no
    /// harmonic lies at ±ν. At ν = 0 the physical signal is the constant `Re X`, returned as a
    /// real phasor.
    pub fn phasor_at(&self, nu_rad_s: f64) -> Option<(Vec<c64>, Vec<c64>, Vec<c64>)> {
        let tol = 1e-9 * self.omega_rad_s.abs().max(self.fundamental_rad_s.abs());
        let mut out: Option<(Vec<c64>, Vec<c64>, Vec<c64>)> = None;
        for c in &self.components {
            let pos = (c.omega_rad_s - nu_rad_s).abs() <= tol;
            let neg = (c.omega_rad_s + nu_rad_s).abs() <= tol && nu_rad_s.abs() > tol;
            if !(pos || neg) {
                continue;
            }
            let f = |v: &c64| if pos { *v } else { v.conj() };
            let o = out.get_or_insert_with(|| {
                (
                    vec![c64::new(0.0, 0.0); c.y.len()],
                    vec![c64::new(0.0, 0.0); c.internal.len()],
                    vec![c64::new(0.0, 0.0); c.z.len()],
                )
            });
            o.0.iter_mut().zip(&c.y).for_each(|(a, b)| *a += f(b));
            o.1.iter_mut()
                .zip(&c.internal)
                .for_each(|(a, b)| *a += f(b));
            o.2.iter_mut().zip(&c.z).for_each(|(a, b)| *a += f(b));
        }
        if nu_rad_s.abs() <= tol
            && let Some(o) = out.as_mut()
        {
            for v in o.0.iter_mut().chain(o.1.iter_mut()).chain(o.2.iter_mut()) {
                v.im = 0.0;
            }
        }
        out
    }
}

/// Errors of the harmonic closure; `E` is the plant evaluator's error type.
#[derive(Debug, thiserror::Error)]
pub enum HarmonicError<E: std::error::Error + 'static> {
    /// A device or input problem.
    #[error(transparent)]
    Device(#[from] DeviceError),
    /// The plant evaluator failed.
    #[error("plant evaluation failed at {omega_rad_s} rad/s: {error}")]
    Plant {
        /// The (non-negative) frequency asked for.
        omega_rad_s: f64,
        /// The evaluator's error.
        #[source]
        error: E,
    },
    /// The plant's blocks do not fit the device and the load.
    #[error("plant block {block} is {rows}x{cols}, expected {expected}")]
    PlantShape {
        /// Which block.
        block: &'static str,
        /// Rows.
        rows: usize,
        /// Columns.
        cols: usize,
        /// The shape it must have.
        expected: String,
    },
    /// The harmonic-balance matrix is singular (the closed loop resonates undamped at ω).
    #[error(
        "the harmonic balance at {omega_rad_s} rad/s with N = {harmonics} is singular: the periodic closed loop has an undamped resonance there"
    )]
    Singular {
        /// The load frequency.
        omega_rad_s: f64,
        /// The N in use.
        harmonics: usize,
    },
}

/// The closed-loop steady-state response of a plant with a periodic device to a load at ω,
/// by harmonic balance over ν_n = ω + nΩ_p, n = −N…N (Wereley's harmonic transfer functions).
///
/// Unknowns per harmonic: the terminal displacements y_n and the device's internal DOFs q_n
/// (kept as unknowns: condensing them would make the device dense across harmonics). With
/// x_n = [y_n; q_n], `H_k` from [`PeriodicDevice::harmonic_coefficient_into`] and the plant's
/// blocks at ν_n (`plant(|ν_n|)`, conjugated for ν_n < 0, since G(−jν) = conj G(jν) for a real
/// plant):
///
/// ```text
/// y_n + G_yu(ν_n) Σ_m [H_{n−m}(ν_m) x_m]_t = G_yw(ν_n) w_n        (w_0 = W, others 0)
///       Σ_m [H_{n−m}(ν_m) x_m]_i = 0
/// z_n = G_zw(ν_n) w_n − G_zu(ν_n) [Σ_m H_{n−m}(ν_m) x_m]_t
/// ```
///
/// N starts at `⌈2ω/Ω_p⌉` (so that −ω is in the set: N_b for ω = N_bΩ, Ω_p = 2Ω) and grows by
/// one until the physical phasors at +ω change by less than `rel_tol`; each frequency is
/// evaluated once. A harmonic on ν = 0 follows `config.zero_harmonic` and is reported.
///
/// # Errors
/// [`HarmonicError::Device`] for ω ≤ 0, a wrong load length, Ω_p ≤ 0, or `max_harmonics` below the
/// minimum; [`HarmonicError::Plant`] / [`HarmonicError::PlantShape`] from the evaluator;
/// [`HarmonicError::Singular`] for a singular balance.
///
/// ```
/// use faer::{Mat, c64};
/// use rotorvib_devices::*;
/// // A 10 kg hub on 1e4 N/m springs in x and y, with a 1 kg anisotropic absorber, Ω = 10 rad/s.
/// let mva = AnisotropicMva::new(AnisotropicMvaConfig {
///     mass_kg: 1.0, stiffness_x_n_per_m: 900.0, stiffness_y_n_per_m: 800.0,
///     damping_x_n_s_per_m: 2.0, damping_y_n_s_per_m: 2.0, rotor_speed_rad_s: 10.0,
/// }).unwrap();
/// let plant = |w: f64| -> Result<PlantBlocks, std::convert::Infallible> {
///     let g = c64::new(1.0, 0.0) / c64::new(1.0e4 - 10.0 * w * w, 20.0 * w);
///     let d = Mat::from_fn(2, 2, |i, j| if i == j { g } else { c64::new(0.0, 0.0) });
///     Ok(PlantBlocks { g_zw: d.clone(), g_zu: d.clone(), g_yw: d.clone(), g_yu: d })
/// };
/// let cfg = HarmonicConfig { max_harmonics: 20, rel_tol: 1e-10, zero_harmonic: ZeroHarmonicPolicy::Evaluate };
/// let r = harmonic_response(&mva, &plant, 30.0, &[c64::new(1.0, 0.0), c64::new(0.0, 0.0)], &cfg).unwrap();
/// assert!(r.converged && r.harmonics >= 3);
/// ```
pub fn harmonic_response<D, F, E>(
    device: &D,
    plant: &F,
    omega_rad_s: f64,
    load: &[c64],
    config: &HarmonicConfig,
) -> Result<HarmonicResponse, HarmonicError<E>>
where
    D: PeriodicDevice + ?Sized,
    F: Fn(f64) -> Result<PlantBlocks, E>,
    E: std::error::Error + 'static,
{
    if !(omega_rad_s.is_finite() && omega_rad_s > 0.0) {
        return Err(DeviceError::BadFrequency {
            omega_rad_s,
            reason: "the load frequency of a harmonic closure must be positive",
        }
        .into());
    }
    let wp = device.fundamental_rad_s();
    if !(wp.is_finite() && wp > 0.0) {
        return Err(DeviceError::BadFrequency {
            omega_rad_s: wp,
            reason: "the device's fundamental must be positive",
        }
        .into());
    }
    let nt = device.terminals().len();
    let ni = device.internal_outputs().len();
    let nb = nt + ni;
    let p = device.max_coefficient_harmonic() as i32;
    let n_min = ((2.0 * omega_rad_s / wp) * (1.0 - 1e-12)).ceil().max(1.0) as usize;
    if config.max_harmonics < n_min {
        return Err(DeviceError::Unsupported {
            reason: format!(
                "max_harmonics = {} is below the minimum N = {n_min} needed to reach −ω",
                config.max_harmonics
            ),
        }
        .into());
    }
    let zero_tol = 1e-9 * omega_rad_s.max(wp);
    let nmax = config.max_harmonics as i32;
    // Plant blocks cached by n (index n + nmax); evaluated lazily.
    let mut cache: Vec<Option<PlantBlocks>> = vec![None; (2 * nmax + 1) as usize];
    let mut evaluations = 0usize;
    let mut nw: Option<usize> = None;
    let mut nz = 0usize;
    let mut prev: Option<(Vec<c64>, Vec<c64>)> = None;
    let mut last_change = f64::INFINITY;
    let mut zero_report = None;
    let mut h = Mat::<c64>::zeros(nb, nb);

    for nn in n_min..=config.max_harmonics {
        let n_i = nn as i32;
        let nh = 2 * nn + 1;
        // Make sure the blocks exist for all harmonics.
        for n in -n_i..=n_i {
            let nu = omega_rad_s + n as f64 * wp;
            let is_zero = nu.abs() <= zero_tol;
            if is_zero {
                zero_report = Some(ZeroHarmonicReport {
                    n,
                    policy: config.zero_harmonic,
                });
                if config.zero_harmonic == ZeroHarmonicPolicy::FreeFree {
                    continue;
                }
            }
            let slot = &mut cache[(n + nmax) as usize];
            if slot.is_none() {
                let nu_abs = if is_zero { 0.0 } else { nu.abs() };
                let mut b = plant(nu_abs).map_err(|error| HarmonicError::Plant {
                    omega_rad_s: nu_abs,
                    error,
                })?;
                evaluations += 1;
                check_blocks(&b, nt, load.len())?;
                if nw.is_none() {
                    nw = Some(b.g_yw.ncols());
                    nz = b.g_zw.nrows();
                }
                if nu < 0.0 {
                    for m in [&mut b.g_zw, &mut b.g_zu, &mut b.g_yw, &mut b.g_yu] {
                        for j in 0..m.ncols() {
                            for i in 0..m.nrows() {
                                m[(i, j)] = m[(i, j)].conj();
                            }
                        }
                    }
                }
                *slot = Some(b);
            }
        }
        let dim = nh * nb;
        let mut a = vec![c64::new(0.0, 0.0); dim * dim];
        let mut rhs = vec![c64::new(0.0, 0.0); dim];
        let mut scale = 1.0f64;
        for n in -n_i..=n_i {
            let row0 = (n + n_i) as usize * nb;
            let nu_n = omega_rad_s + n as f64 * wp;
            let free_dc =
                nu_n.abs() <= zero_tol && config.zero_harmonic == ZeroHarmonicPolicy::FreeFree;
            let blocks = cache[(n + nmax) as usize].as_ref();
            for m in (n - p).max(-n_i)..=(n + p).min(n_i) {
                let col0 = (m + n_i) as usize * nb;
                let nu_m = omega_rad_s + m as f64 * wp;
                device.harmonic_coefficient_into(n - m, nu_m, h.as_mut());
                // Internal rows: Σ H_i x = 0.
                for i in 0..ni {
                    for j in 0..nb {
                        a[(row0 + nt + i) * dim + col0 + j] += h[(nt + i, j)];
                        scale = scale.max(h[(nt + i, j)].norm());
                    }
                }
                if free_dc {
                    continue;
                }
                // Terminal rows: G_yu H_t x.
                let g = &blocks
                    .expect("plant blocks cached for every non-gauged harmonic")
                    .g_yu;
                for i in 0..nt {
                    for j in 0..nb {
                        let mut s = c64::new(0.0, 0.0);
                        for l in 0..nt {
                            s += g[(i, l)] * h[(l, j)];
                        }
                        a[(row0 + i) * dim + col0 + j] += s;
                    }
                }
            }
            for i in 0..nt {
                a[(row0 + i) * dim + row0 + i] += c64::new(1.0, 0.0);
            }
            if n == 0 && !free_dc {
                let g = &blocks.expect("plant blocks cached").g_yw;
                for i in 0..nt {
                    rhs[row0 + i] = (0..load.len()).map(|l| g[(i, l)] * load[l]).sum();
                }
            }
        }
        let mut x = rhs;
        solve_in_place(&mut a, dim, &mut x, 1, scale).map_err(|_| HarmonicError::Singular {
            omega_rad_s,
            harmonics: nn,
        })?;
        // Outputs.
        let mut components = Vec::with_capacity(nh);
        for n in -n_i..=n_i {
            let row0 = (n + n_i) as usize * nb;
            let nu_n = omega_rad_s + n as f64 * wp;
            let free_dc =
                nu_n.abs() <= zero_tol && config.zero_harmonic == ZeroHarmonicPolicy::FreeFree;
            let mut fa = vec![c64::new(0.0, 0.0); nt];
            for m in (n - p).max(-n_i)..=(n + p).min(n_i) {
                let col0 = (m + n_i) as usize * nb;
                device.harmonic_coefficient_into(n - m, omega_rad_s + m as f64 * wp, h.as_mut());
                for i in 0..nt {
                    for j in 0..nb {
                        fa[i] += h[(i, j)] * x[col0 + j];
                    }
                }
            }
            let mut z = vec![c64::new(0.0, 0.0); nz];
            if !free_dc {
                let b = cache[(n + nmax) as usize]
                    .as_ref()
                    .expect("plant blocks cached");
                for r in 0..nz {
                    let mut s = c64::new(0.0, 0.0);
                    for l in 0..nt {
                        s -= b.g_zu[(r, l)] * fa[l];
                    }
                    if n == 0 {
                        for l in 0..load.len() {
                            s += b.g_zw[(r, l)] * load[l];
                        }
                    }
                    z[r] = s;
                }
            }
            components.push(HarmonicComponent {
                n,
                omega_rad_s: nu_n,
                y: x[row0..row0 + nt].to_vec(),
                internal: x[row0 + nt..row0 + nb].to_vec(),
                z,
            });
        }
        let mut resp = HarmonicResponse {
            omega_rad_s,
            fundamental_rad_s: wp,
            harmonics: nn,
            min_harmonics: n_min,
            converged: false,
            last_relative_change: last_change,
            components,
            y_at_omega: Vec::new(),
            z_at_omega: Vec::new(),
            zero_harmonic: zero_report,
            plant_evaluations: evaluations,
        };
        let (y0, _, z0) = resp
            .phasor_at(omega_rad_s)
            .expect("the n = 0 harmonic is always present");
        resp.y_at_omega = y0.clone();
        resp.z_at_omega = z0.clone();
        if let Some((py, pz)) = &prev {
            let mag = y0
                .iter()
                .chain(&z0)
                .map(|v| v.norm())
                .fold(0.0, f64::max)
                .max(f64::MIN_POSITIVE);
            let diff = y0
                .iter()
                .zip(py)
                .chain(z0.iter().zip(pz))
                .map(|(a, b)| (a - b).norm())
                .fold(0.0, f64::max);
            last_change = diff / mag;
            resp.last_relative_change = last_change;
            if last_change <= config.rel_tol {
                resp.converged = true;
                return Ok(resp);
            }
        }
        if nn == config.max_harmonics {
            return Ok(resp);
        }
        prev = Some((y0, z0));
    }
    unreachable!("the loop returns at max_harmonics")
}

fn check_blocks<E: std::error::Error + 'static>(
    b: &PlantBlocks,
    nt: usize,
    nw: usize,
) -> Result<(), HarmonicError<E>> {
    let nz = b.g_zw.nrows();
    let checks: [(&'static str, &Mat<c64>, usize, usize); 4] = [
        ("g_yu", &b.g_yu, nt, nt),
        ("g_yw", &b.g_yw, nt, nw),
        ("g_zw", &b.g_zw, nz, nw),
        ("g_zu", &b.g_zu, nz, nt),
    ];
    for (name, m, r, c) in checks {
        if m.nrows() != r || m.ncols() != c {
            return Err(HarmonicError::PlantShape {
                block: name,
                rows: m.nrows(),
                cols: m.ncols(),
                expected: format!("{r}x{c} (terminals {nt}, loads {nw})"),
            });
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Floquet stability

/// Settings of [`floquet_multipliers`].
#[derive(Debug, Clone, PartialEq)]
pub struct FloquetConfig {
    /// The fewest Magnus steps per period.
    pub min_steps: usize,
    /// The largest `h·max_t ‖A_cl(t) − A_cl(0)‖_∞` (balanced) allowed per step: the time-varying
    /// part's size per step (0.05 resolves it to about 1e-9).
    pub max_step_norm: f64,
}

/// Floquet multipliers of a periodic closed loop.
#[derive(Debug, Clone, PartialEq)]
pub struct FloquetResult {
    /// Eigenvalues of the monodromy matrix Φ(T).
    pub multipliers: Vec<c64>,
    /// max |μ|: the loop is asymptotically stable when it is < 1.
    pub max_floquet_multiplier: f64,
    /// The period T = 2π/Ω_p, s (π/Ω for the mast absorber).
    pub period_s: f64,
    /// Magnus steps used over the period.
    pub steps: usize,
}

/// Floquet multipliers of a plant closed by a periodic device, from the monodromy matrix over
/// one period T = 2π/Ω_p (Φ̇ = A_cl(t) Φ, Φ(0) = I), integrated by the fourth-order Magnus
/// method with exact matrix exponentials (two Gauss points and their commutator per step), after
/// a constant power-of-two diagonal balancing of A_cl. A time-invariant loop is propagated exactly
/// (μ = e^{λT}); the step count resolves the time-varying part only.
///
/// The plant `ẋ = A x + B u`, `y = C x` is given with the indices of the device's force inputs
/// and terminal displacement outputs (in the device's terminal order), u = −f_A. The device's
/// terminal DOFs must carry no mass (true for the mast absorber: its mass is internal), so
/// `f_A = C_t(t)[ẏ; q̇] + K_t(t)[y; q]`, with `ẏ = C A x + C B u` (the algebraic loop through
/// `C B` is solved at each instant) and `M_ii q̈ = −(C_i(t)[ẏ; q̇] + K_i(t)[y; q])`. Closed-loop
/// states: `[x; q; q̇]`.
///
/// Cost: O(steps · n³) for n closed-loop states; meant for reduced plants.
///
/// # Errors
/// [`DeviceError::TerminalCount`] for index lists of the wrong length;
/// [`DeviceError::StateSpace`] for an index out of range; [`DeviceError::Unsupported`] (with the
/// reason) if an output is not a displacement, an input not a force, D ≠ 0 on those channels,
/// the device has terminal mass or a singular internal mass, or the eigenvalue solver fails.
pub fn floquet_multipliers<D: PeriodicDevice + ?Sized>(
    plant: &StateSpace,
    force_inputs: &[usize],
    displacement_outputs: &[usize],
    device: &D,
    config: &FloquetConfig,
) -> Result<FloquetResult, DeviceError> {
    let nt = device.terminals().len();
    let ni = device.internal_outputs().len();
    for l in [force_inputs.len(), displacement_outputs.len()] {
        if l != nt {
            return Err(DeviceError::TerminalCount {
                given: l,
                expected: nt,
            });
        }
    }
    let sub = plant.select_indices(displacement_outputs, force_inputs)?;
    let bad = |reason: String| DeviceError::Unsupported { reason };
    for ch in sub.outputs() {
        if ch.quantity != Quantity::Displacement {
            return Err(bad(format!(
                "terminal output '{}' is {}, expected displacement",
                ch.name, ch.quantity
            )));
        }
    }
    for ch in sub.inputs() {
        if ch.quantity != Quantity::Force {
            return Err(bad(format!(
                "device input '{}' is {}, expected force",
                ch.name, ch.quantity
            )));
        }
    }
    if (0..nt).any(|i| (0..nt).any(|j| sub.d()[(i, j)] != 0.0)) {
        return Err(bad(
            "the terminal displacement outputs have feedthrough D ≠ 0 from the device forces"
                .into(),
        ));
    }
    let wp = device.fundamental_rad_s();
    if !(wp.is_finite() && wp > 0.0) {
        return Err(DeviceError::BadFrequency {
            omega_rad_s: wp,
            reason: "the device's fundamental must be positive",
        });
    }
    let period = 2.0 * PI / wp;
    let (m0, _, _) = device.matrices_at(0.0);
    for i in 0..nt {
        for j in 0..nt + ni {
            if m0[(i, j)] != 0.0 || m0[(j, i)] != 0.0 {
                return Err(bad("the periodic device has mass on a terminal DOF; the Floquet closure needs terminal accelerations, which it does not model".into()));
            }
        }
    }
    let mii = Mat::from_fn(ni, ni, |i, j| m0[(nt + i, nt + j)]);
    let mii_inv = invert_small(&mii)
        .ok_or_else(|| bad("the periodic device's internal mass matrix is singular".into()))?;
    let (a, b, c) = (sub.a(), sub.b(), sub.c());
    let nx = a.nrows();
    let ca = c * a; // nt × nx
    let cb = c * b; // nt × nt
    let ncl = nx + 2 * ni;
    let build = |t: f64| -> Result<Mat<f64>, DeviceError> {
        let (_, cm, km) = device.matrices_at(t);
        // f_A = L [ (C_tt CA + K_tt C) x + K_ti q + C_ti q̇ ],  L = (I + C_tt CB)⁻¹.
        let ctt = Mat::from_fn(nt, nt, |i, j| cm[(i, j)]);
        let ktt = Mat::from_fn(nt, nt, |i, j| km[(i, j)]);
        let lmat = Mat::from_fn(nt, nt, |i, j| if i == j { 1.0 } else { 0.0 }) + &ctt * &cb;
        let l = invert_small(&lmat).ok_or_else(|| {
            bad(format!(
                "the device-plant velocity loop is singular at t = {t} s"
            ))
        })?;
        let fx = &l * &(&ctt * &ca + &ktt * c);
        let fq = &l * &Mat::from_fn(nt, ni, |i, j| km[(i, nt + j)]);
        let fv = &l * &Mat::from_fn(nt, ni, |i, j| cm[(i, nt + j)]);
        // ẏ = CA x − CB f_A
        let yx = &ca - &cb * &fx;
        let yq = -(&cb * &fq);
        let yv = -(&cb * &fv);
        let cit = Mat::from_fn(ni, nt, |i, j| cm[(nt + i, j)]);
        let kit = Mat::from_fn(ni, nt, |i, j| km[(nt + i, j)]);
        let cii = Mat::from_fn(ni, ni, |i, j| cm[(nt + i, nt + j)]);
        let kii = Mat::from_fn(ni, ni, |i, j| km[(nt + i, nt + j)]);
        // q̈ = −Mii⁻¹ (C_it ẏ + C_ii q̇ + K_it C x + K_ii q)
        let ax = -(&mii_inv * &(&cit * &yx + &kit * c));
        let aq = -(&mii_inv * &(&cit * &yq + &kii));
        let av = -(&mii_inv * &(&cit * &yv + &cii));
        let bx = b * &fx;
        let bq = b * &fq;
        let bv = b * &fv;
        let mut acl = Mat::<f64>::zeros(ncl, ncl);
        for i in 0..nx {
            for j in 0..nx {
                acl[(i, j)] = a[(i, j)] - bx[(i, j)];
            }
            for j in 0..ni {
                acl[(i, nx + j)] = -bq[(i, j)];
                acl[(i, nx + ni + j)] = -bv[(i, j)];
            }
        }
        for i in 0..ni {
            acl[(nx + i, nx + ni + i)] = 1.0;
            for j in 0..nx {
                acl[(nx + ni + i, j)] = ax[(i, j)];
            }
            for j in 0..ni {
                acl[(nx + ni + i, nx + j)] = aq[(i, j)];
                acl[(nx + ni + i, nx + ni + j)] = av[(i, j)];
            }
        }
        Ok(acl)
    };
    // A constant diagonal similarity D⁻¹ A(t) D (powers of two, exact) leaves the multipliers
    // unchanged and brings ‖A‖ down to about its spectral radius: a plant in modal form has
    // entries ω² against 1, so the unbalanced norm would ask for ω_max·T/h steps too many.
    let scale = balancing_scale(&build(0.0)?);
    let build = |t: f64| -> Result<Mat<f64>, DeviceError> {
        let m = build(t)?;
        Ok(Mat::from_fn(ncl, ncl, |i, j| {
            m[(i, j)] * scale[j] / scale[i]
        }))
    };
    // Fourth-order Magnus steps with exact exponentials: the constant part of A_cl (the plant,
    // stiff elastic modes included) is propagated exactly whatever h, so the step only has to
    // resolve the device's variation at Ω_p. h is set by the varying part's balanced ∞-norm.
    let a_ref = build(0.0)?;
    let mut var_norm = 0.0f64;
    let mut samples = Vec::with_capacity(8);
    for s in 1..8 {
        samples.push(build(period * s as f64 / 8.0)?);
    }
    for m in &samples {
        for i in 0..ncl {
            var_norm = var_norm.max((0..ncl).map(|j| (m[(i, j)] - a_ref[(i, j)]).abs()).sum());
        }
    }
    let steps = config
        .min_steps
        .max((period * var_norm / config.max_step_norm.max(1e-6)).ceil() as usize)
        .max(1);
    let hstep = period / steps as f64;
    let (g1, g2) = (0.5 - 3f64.sqrt() / 6.0, 0.5 + 3f64.sqrt() / 6.0);
    let comm = 3f64.sqrt() / 12.0 * hstep * hstep;
    let mut phi = Mat::from_fn(ncl, ncl, |i, j| if i == j { 1.0 } else { 0.0 });
    for s in 0..steps {
        let t = s as f64 * hstep;
        let a1 = build(t + g1 * hstep)?;
        let a2 = build(t + g2 * hstep)?;
        let omega = (&a1 + &a2) * (0.5 * hstep) + (&a2 * &a1 - &a1 * &a2) * comm;
        phi = expm(&omega) * &phi;
    }
    let multipliers = phi.eigenvalues().map_err(|_| {
        bad("the eigenvalue solver did not converge on the monodromy matrix".into())
    })?;
    let max_floquet_multiplier = multipliers.iter().map(|m| m.norm()).fold(0.0, f64::max);
    Ok(FloquetResult {
        multipliers,
        max_floquet_multiplier,
        period_s: period,
        steps,
    })
}

/// Inverse of a small well-conditioned matrix through the pivoted solve (None if singular).
/// Osborne's diagonal balancing in powers of two: `d` with the off-diagonal row and column
/// 1-norms of D⁻¹AD about equal (Parlett–Reinsch), for the step-size rule of the Floquet check.
fn balancing_scale(a: &Mat<f64>) -> Vec<f64> {
    let n = a.nrows();
    let mut d = vec![1.0f64; n];
    for _ in 0..64 {
        let mut changed = false;
        for i in 0..n {
            let (mut c, mut r) = (0.0f64, 0.0f64);
            for j in 0..n {
                if j != i {
                    c += (a[(j, i)] * d[i] / d[j]).abs();
                    r += (a[(i, j)] * d[j] / d[i]).abs();
                }
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let mut f = 1.0f64;
            let s = c + r;
            let (mut cc, mut rr) = (c, r);
            while cc < rr / 2.0 {
                cc *= 2.0;
                rr /= 2.0;
                f *= 2.0;
            }
            while cc >= rr * 2.0 {
                cc /= 2.0;
                rr *= 2.0;
                f /= 2.0;
            }
            if (cc + rr) < 0.95 * s {
                d[i] *= f;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    d
}

/// e^X by scaling and squaring of a degree-18 Taylor polynomial (‖X/2^s‖₁ ≤ 1/2: truncation
/// below 1e-21 relative), Horner's scheme.
fn expm(x: &Mat<f64>) -> Mat<f64> {
    let n = x.nrows();
    let norm = (0..n)
        .map(|j| (0..n).map(|i| x[(i, j)].abs()).sum::<f64>())
        .fold(0.0f64, f64::max);
    let s = if norm > 0.5 {
        (norm / 0.5).log2().ceil() as i32
    } else {
        0
    };
    let y = x * (0.5f64).powi(s);
    let eye = Mat::<f64>::from_fn(n, n, |i, j| if i == j { 1.0 } else { 0.0 });
    let mut e = eye.clone();
    for k in (1..=18).rev() {
        e = &eye + (&y * &e) * (1.0 / k as f64);
    }
    for _ in 0..s {
        e = &e * &e;
    }
    e
}

fn invert_small(m: &Mat<f64>) -> Option<Mat<f64>> {
    let n = m.nrows();
    if n == 0 {
        return Some(Mat::zeros(0, 0));
    }
    let mut a: Vec<c64> = (0..n * n)
        .map(|k| c64::new(m[(k / n, k % n)], 0.0))
        .collect();
    let mut b: Vec<c64> = (0..n * n)
        .map(|k| c64::new(if k / n == k % n { 1.0 } else { 0.0 }, 0.0))
        .collect();
    let scale = a.iter().map(|v| v.norm()).fold(0.0, f64::max);
    solve_in_place(&mut a, n, &mut b, n, scale).ok()?;
    Some(Mat::from_fn(n, n, |i, j| b[i * n + j].re))
}
