//! Centrifugal (or bifilar) pendulum absorbers on the rotor hub, tuned in the rotating frame
//! and seen by the hub in the fixed frame through the multiblade transform.
//!
//! A pendulum of length L pivoted at the distance R from the rotor axis on the spinning hub
//! has, with the hub fixed, the rotating-frame natural frequency
//!
//! ```text
//! in plane:      ω = Ω √(R/L)          out of plane:  ω = Ω √(1 + R/L)
//! ```
//!
//! so it stays tuned to the same multiple of the rotor speed at any Ω. N_p ≥ 3 equal pendulums
//! equally spaced round the hub, transformed to multiblade coordinates (collective, cyclic 1c/1s,
//! reactionless), give a time-invariant device: the in-plane cyclic pair acts on hub x, y with
//! the clamped-hub fixed-frame frequencies ω + Ω (forward whirl) and |ω − Ω| (for ω > Ω a
//! backward whirl), the out-of-plane collective acts on hub z at ω itself. Hence an in-plane set
//! tuned to (N_b − 1)Ω absorbs the forward-whirling N_b/rev hub motion and one tuned to
//! (N_b + 1)Ω the backward-whirling one: the (N_b ± 1)/rev in-plane blade loads that make the
//! N_b/rev hub vibration. Derivation: docs/rotor-multiblade.md, part 2.
//!
//! The bob is a point mass (a bifilar pendulum's bob translates without rotating, which is
//! exactly this; for a simple pendulum with a bob of radius of gyration ρ replace mL² by
//! m(L² + ρ²) — not modelled). Small angles; the hub does not tilt or yaw.

use crate::device::{Bounds, Device, Parameter, Realization, Role, Terminal, TerminalAxis};
use crate::error::DeviceError;
use faer::{Mat, MatMut, c64};

/// A 4×4 coefficient block (its leading n×n part is used).
type Block = [[f64; 4]; 4];

/// The plane in which the pendulums swing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PendulumPlane {
    /// In the plane of rotation (about an axis parallel to the shaft): frequency Ω√(R/L),
    /// terminals `[hub_x, hub_y]`, internal `[pendulum_1c, pendulum_1s]` (rad).
    InPlane,
    /// Out of the plane of rotation (about a tangential axis): frequency Ω√(1 + R/L), terminal
    /// `[hub_z]`, internal `[pendulum_0]` (rad). The cyclic out-of-plane coordinates act on the
    /// hub tilt only, which this device has no terminal for.
    OutOfPlane,
}

/// The direction of rotation, seen from above (looking down the shaft along −z).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpinDirection {
    /// From +x towards +y.
    CounterClockwiseFromAbove,
    /// From +x towards −y.
    ClockwiseFromAbove,
}

/// Configuration of a [`HubPendulumSet`].
#[derive(Debug, Clone, PartialEq)]
pub struct HubPendulumConfig {
    /// N_p ≥ 3 equal pendulums, equally spaced round the hub.
    pub pendulums: usize,
    /// In-plane or out-of-plane swing.
    pub plane: PendulumPlane,
    /// m: the mass of each bob, kg (> 0).
    pub bob_mass_kg: f64,
    /// R: the distance of each pivot from the rotor axis, m (> 0).
    pub pivot_radius_m: f64,
    /// L: the pendulum length, pivot to bob centre, m (> 0). For a bifilar pendulum the effective
    /// length, hole diameter minus pin diameter.
    pub length_m: f64,
    /// c: the viscous damping at each pivot, N·m·s/rad (≥ 0).
    pub pivot_damping_n_m_s_per_rad: f64,
    /// Ω, rad/s (> 0).
    pub rotor_speed_rad_s: f64,
    /// Direction of rotation.
    pub spin: SpinDirection,
}

/// N_p hub-mounted centrifugal pendulums as a time-invariant fixed-frame device.
///
/// In-plane (DOFs `[x, y, φ_1c, φ_1s]`, φ positive against the rotation, equations premultiplied
/// by Tᵀ so that M is symmetric; n = N_p):
///
/// ```text
/// M = [[n m, 0, 0, n m L/2], [0, n m, −n m L/2, 0], [0, −n m L/2, n m L²/2, 0], [n m L/2, 0, 0, n m L²/2]]
/// C = (n/2) [[0, 0], [0, [[c, 2ΩmL²], [−2ΩmL², c]]]]
/// K = (n/2) [[0, 0], [0, [[mL²(ω_p² − Ω²), Ωc], [−Ωc, mL²(ω_p² − Ω²)]]]],  ω_p² = Ω² R/L
/// ```
///
/// Out-of-plane (DOFs `[z, θ_0]`): `M = n[[m, mL], [mL, mL²]]`, `C = n[[0, 0], [0, c]]`,
/// `K = n[[0, 0], [0, mL²ω_p²]]`, ω_p² = Ω²(1 + R/L). The dynamic stiffness is the Schur
/// complement on the terminals, `f_A = K(ω) y`; the bobs' mass is included (K → −ω² n m at
/// high frequency). Added mass: n m. Parameters: `bob_mass_kg`, `length_m`, `pivot_radius_m`,
/// `pivot_damping_n_m_s_per_rad` (tunable), `rotor_speed_rad_s` (not tunable). Role: treatment.
///
/// ```
/// use rotorvib_devices::*;
/// // Five pendulums tuned to 4/rev in the rotating frame: they absorb 5/rev forward whirl.
/// let omega = 31.416;
/// let l = pendulum_length_m(PendulumPlane::InPlane, 4.0, 0.4).unwrap();
/// let set = HubPendulumSet::new(HubPendulumConfig {
///     pendulums: 5, plane: PendulumPlane::InPlane, bob_mass_kg: 2.0, pivot_radius_m: 0.4,
///     length_m: l, pivot_damping_n_m_s_per_rad: 0.0, rotor_speed_rad_s: omega,
///     spin: SpinDirection::CounterClockwiseFromAbove,
/// }).unwrap();
/// assert!((set.rotating_frequency_rad_s() - 4.0 * omega).abs() < 1e-9);
/// let (forward, backward) = set.fixed_frame_frequencies_rad_s();
/// assert!((forward - 5.0 * omega).abs() < 1e-9 && (backward - 3.0 * omega).abs() < 1e-9);
/// ```
#[derive(Debug, Clone)]
pub struct HubPendulumSet {
    cfg: HubPendulumConfig,
    terminals: Vec<Terminal>,
}

/// The rotating-frame natural frequency of an in-plane centrifugal pendulum with the hub fixed,
/// `ω = Ω√(R/L)`, rad/s.
///
/// ```
/// assert!((rotorvib_devices::in_plane_pendulum_omega(10.0, 0.4, 0.1) - 20.0).abs() < 1e-12);
/// ```
pub fn in_plane_pendulum_omega(rotor_speed_rad_s: f64, pivot_radius_m: f64, length_m: f64) -> f64 {
    rotor_speed_rad_s * (pivot_radius_m / length_m).sqrt()
}

/// The rotating-frame natural frequency of an out-of-plane centrifugal pendulum with the hub
/// fixed, `ω = Ω√(1 + R/L)`, rad/s.
///
/// ```
/// assert!((rotorvib_devices::out_of_plane_pendulum_omega(10.0, 0.3, 0.1) - 20.0).abs() < 1e-12);
/// ```
pub fn out_of_plane_pendulum_omega(
    rotor_speed_rad_s: f64,
    pivot_radius_m: f64,
    length_m: f64,
) -> f64 {
    rotor_speed_rad_s * (1.0 + pivot_radius_m / length_m).sqrt()
}

/// The pendulum length that tunes a pendulum pivoted at R to `order_per_rev` times the rotor
/// speed in the rotating frame, m: in plane `L = R/p²`, out of plane `L = R/(p² − 1)`.
///
/// # Errors
/// [`DeviceError::Tuning`] for a non-positive or non-finite R or p, or p ≤ 1 out of plane (an
/// out-of-plane pendulum cannot be tuned below 1/rev).
///
/// ```
/// use rotorvib_devices::{PendulumPlane, pendulum_length_m};
/// assert!((pendulum_length_m(PendulumPlane::InPlane, 4.0, 0.32).unwrap() - 0.02).abs() < 1e-15);
/// assert!((pendulum_length_m(PendulumPlane::OutOfPlane, 3.0, 0.32).unwrap() - 0.04).abs() < 1e-15);
/// ```
pub fn pendulum_length_m(
    plane: PendulumPlane,
    order_per_rev: f64,
    pivot_radius_m: f64,
) -> Result<f64, DeviceError> {
    if !(order_per_rev.is_finite() && order_per_rev > 0.0) {
        return Err(DeviceError::Tuning {
            reason: format!(
                "the tuning order must be positive, got {}/rev",
                rotorvib_ss::num(order_per_rev)
            ),
        });
    }
    if !(pivot_radius_m.is_finite() && pivot_radius_m > 0.0) {
        return Err(DeviceError::Tuning {
            reason: format!(
                "the pivot radius must be positive, got {} m",
                rotorvib_ss::num(pivot_radius_m)
            ),
        });
    }
    let p2 = order_per_rev * order_per_rev;
    match plane {
        PendulumPlane::InPlane => Ok(pivot_radius_m / p2),
        PendulumPlane::OutOfPlane => {
            if order_per_rev <= 1.0 {
                Err(DeviceError::Tuning {
                    reason: format!(
                        "an out-of-plane pendulum has ω = Ω√(1 + R/L) > Ω: it cannot be tuned to {order_per_rev}/rev"
                    ),
                })
            } else {
                Ok(pivot_radius_m / (p2 - 1.0))
            }
        }
    }
}

impl HubPendulumSet {
    /// Builds the set.
    ///
    /// # Errors
    /// [`DeviceError::Unsupported`] for fewer than 3 pendulums (with two the set stays periodic
    /// in the fixed frame); [`DeviceError::OutOfBounds`] for a non-positive mass, radius, length
    /// or speed or a negative damping.
    pub fn new(cfg: HubPendulumConfig) -> Result<Self, DeviceError> {
        if cfg.pendulums < 3 {
            return Err(DeviceError::Unsupported {
                reason: format!(
                    "a hub pendulum set needs at least 3 equally spaced pendulums to be time invariant in the fixed frame, got {}",
                    cfg.pendulums
                ),
            });
        }
        let terminals = match cfg.plane {
            PendulumPlane::InPlane => vec![
                Terminal::new("hub_x", TerminalAxis::X),
                Terminal::new("hub_y", TerminalAxis::Y),
            ],
            PendulumPlane::OutOfPlane => vec![Terminal::new("hub_z", TerminalAxis::Z)],
        };
        let s = HubPendulumSet { cfg, terminals };
        for p in s.parameters() {
            p.bounds.check(&p.name, p.value)?;
        }
        Ok(s)
    }

    /// The configuration (with any parameter changes).
    pub fn config(&self) -> &HubPendulumConfig {
        &self.cfg
    }

    /// The rotating-frame natural frequency with the hub fixed, rad/s (undamped):
    /// Ω√(R/L) in plane, Ω√(1 + R/L) out of plane.
    pub fn rotating_frequency_rad_s(&self) -> f64 {
        let c = &self.cfg;
        match c.plane {
            PendulumPlane::InPlane => {
                in_plane_pendulum_omega(c.rotor_speed_rad_s, c.pivot_radius_m, c.length_m)
            }
            PendulumPlane::OutOfPlane => {
                out_of_plane_pendulum_omega(c.rotor_speed_rad_s, c.pivot_radius_m, c.length_m)
            }
        }
    }

    /// The fixed-frame natural frequencies with the hub fixed, rad/s (undamped): in plane
    /// `(ω_p + Ω, |ω_p − Ω|)`, the first whirling forward (with the rotor), the second backward
    /// when ω_p > Ω; out of plane `(ω_p, ω_p)`.
    pub fn fixed_frame_frequencies_rad_s(&self) -> (f64, f64) {
        let wp = self.rotating_frequency_rad_s();
        let w = self.cfg.rotor_speed_rad_s;
        match self.cfg.plane {
            PendulumPlane::InPlane => (wp + w, (wp - w).abs()),
            PendulumPlane::OutOfPlane => (wp, wp),
        }
    }

    /// The second-order matrices over `[terminals; internal]` (see the type's documentation),
    /// in fixed arrays (the leading n×n block, n = 4 in plane, 2 out of plane) so that the
    /// evaluation of K(ω) allocates nothing.
    fn coefficients(&self) -> (Block, Block, Block, usize) {
        let c = &self.cfg;
        let n = c.pendulums as f64;
        let (m, l, r, cp, w) = (
            c.bob_mass_kg,
            c.length_m,
            c.pivot_radius_m,
            c.pivot_damping_n_m_s_per_rad,
            c.rotor_speed_rad_s,
        );
        let mut mm = [[0.0; 4]; 4];
        let mut cc = [[0.0; 4]; 4];
        let mut kk = [[0.0; 4]; 4];
        match c.plane {
            PendulumPlane::InPlane => {
                let h = 0.5 * n;
                mm[0][0] = n * m;
                mm[1][1] = n * m;
                mm[0][3] = h * m * l;
                mm[3][0] = h * m * l;
                mm[1][2] = -h * m * l;
                mm[2][1] = -h * m * l;
                mm[2][2] = h * m * l * l;
                mm[3][3] = h * m * l * l;
                cc[2][2] = h * cp;
                cc[3][3] = h * cp;
                cc[2][3] = h * 2.0 * w * m * l * l;
                cc[3][2] = -h * 2.0 * w * m * l * l;
                // m L² ω_p² − Ω² m L² = Ω² m L (R − L).
                let kd = h * w * w * m * l * (r - l);
                kk[2][2] = kd;
                kk[3][3] = kd;
                kk[2][3] = h * w * cp;
                kk[3][2] = -h * w * cp;
                if c.spin == SpinDirection::ClockwiseFromAbove {
                    // Mirror image in the xz plane: y → −y.
                    for a in [&mut mm, &mut cc, &mut kk] {
                        for j in 0..4 {
                            a[1][j] = -a[1][j];
                            a[j][1] = -a[j][1];
                        }
                    }
                }
                (mm, cc, kk, 4)
            }
            PendulumPlane::OutOfPlane => {
                mm[0][0] = n * m;
                mm[0][1] = n * m * l;
                mm[1][0] = n * m * l;
                mm[1][1] = n * m * l * l;
                cc[1][1] = n * cp;
                kk[1][1] = n * w * w * m * l * (l + r);
                (mm, cc, kk, 2)
            }
        }
    }

    /// `D(ω) = K + jωC − ω²M`, n×n row-major in a fixed buffer.
    fn dynamic_matrix(&self, omega_rad_s: f64) -> ([c64; 16], usize) {
        let (m, c, k, n) = self.coefficients();
        let mut d = [c64::new(0.0, 0.0); 16];
        for i in 0..n {
            for j in 0..n {
                d[i * n + j] = c64::new(
                    k[i][j] - omega_rad_s * omega_rad_s * m[i][j],
                    omega_rad_s * c[i][j],
                );
            }
        }
        (d, n)
    }

    /// `D_ii⁻¹` (1×1 or 2×2), or the internal label whose pivot vanished.
    fn internal_inverse(
        &self,
        d: &[c64; 16],
        n: usize,
        omega_rad_s: f64,
    ) -> Result<[c64; 4], DeviceError> {
        let nt = self.terminals.len();
        let ni = n - nt;
        let scale = d.iter().map(|v| v.norm()).fold(0.0, f64::max);
        let tol = 1e-12 * scale;
        let singular = |dof: &str| DeviceError::SingularInternal {
            omega_rad_s,
            dof: dof.to_string(),
        };
        let at = |i: usize, j: usize| d[(nt + i) * n + nt + j];
        if ni == 1 {
            let a = at(0, 0);
            if a.norm() <= tol {
                return Err(singular("pendulum_0"));
            }
            Ok([
                c64::new(1.0, 0.0) / a,
                c64::new(0.0, 0.0),
                c64::new(0.0, 0.0),
                c64::new(0.0, 0.0),
            ])
        } else {
            let (a, b, c, e) = (at(0, 0), at(0, 1), at(1, 0), at(1, 1));
            let det = a * e - b * c;
            // The determinant is quadratic in the entries: compare with the scale squared.
            if det.norm() <= tol * scale {
                return Err(singular("pendulum_1c"));
            }
            let inv = c64::new(1.0, 0.0) / det;
            Ok([e * inv, -b * inv, -c * inv, a * inv])
        }
    }
}

impl Device for HubPendulumSet {
    fn dynamic_stiffness_into(
        &self,
        omega_rad_s: f64,
        mut out: MatMut<'_, c64>,
    ) -> Result<(), DeviceError> {
        if !omega_rad_s.is_finite() {
            return Err(DeviceError::BadFrequency {
                omega_rad_s,
                reason: "it must be finite",
            });
        }
        let nt = self.terminals.len();
        if out.nrows() != nt || out.ncols() != nt {
            return Err(DeviceError::BufferShape {
                rows: out.nrows(),
                cols: out.ncols(),
                expected: nt,
            });
        }
        let (d, n) = self.dynamic_matrix(omega_rad_s);
        let ni = n - nt;
        let inv = self.internal_inverse(&d, n, omega_rad_s)?;
        for i in 0..nt {
            for j in 0..nt {
                let mut v = d[i * n + j];
                for p in 0..ni {
                    for q in 0..ni {
                        v -= d[i * n + nt + p] * inv[p * ni + q] * d[(nt + q) * n + j];
                    }
                }
                out[(i, j)] = v;
            }
        }
        Ok(())
    }

    fn terminals(&self) -> &[Terminal] {
        &self.terminals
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
            p("bob_mass_kg", c.bob_mass_kg, "kg", true, Bounds::POSITIVE),
            p("length_m", c.length_m, "m", true, Bounds::POSITIVE),
            p(
                "pivot_radius_m",
                c.pivot_radius_m,
                "m",
                true,
                Bounds::POSITIVE,
            ),
            p(
                "pivot_damping_n_m_s_per_rad",
                c.pivot_damping_n_m_s_per_rad,
                "N m s/rad",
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
            "bob_mass_kg" => c.bob_mass_kg = value,
            "length_m" => c.length_m = value,
            "pivot_radius_m" => c.pivot_radius_m = value,
            "pivot_damping_n_m_s_per_rad" => c.pivot_damping_n_m_s_per_rad = value,
            _ => c.rotor_speed_rad_s = value,
        }
        Ok(())
    }

    fn added_mass_kg(&self) -> f64 {
        self.cfg.pendulums as f64 * self.cfg.bob_mass_kg
    }

    fn role(&self) -> Role {
        Role::Treatment
    }

    fn internal_outputs(&self) -> Vec<String> {
        match self.cfg.plane {
            PendulumPlane::InPlane => vec!["pendulum_1c".into(), "pendulum_1s".into()],
            PendulumPlane::OutOfPlane => vec!["pendulum_0".into()],
        }
    }

    /// The multiblade pendulum angles (rad): `x_i = −D_ii⁻¹ D_it y`.
    fn internal_motion(
        &self,
        omega_rad_s: f64,
        y_terminal: &[c64],
    ) -> Result<Vec<c64>, DeviceError> {
        let nt = self.terminals.len();
        if y_terminal.len() != nt {
            return Err(DeviceError::TerminalCount {
                given: y_terminal.len(),
                expected: nt,
            });
        }
        if !omega_rad_s.is_finite() {
            return Err(DeviceError::BadFrequency {
                omega_rad_s,
                reason: "it must be finite",
            });
        }
        let (d, n) = self.dynamic_matrix(omega_rad_s);
        let ni = n - nt;
        let inv = self.internal_inverse(&d, n, omega_rad_s)?;
        let rhs: Vec<c64> = (0..ni)
            .map(|p| (0..nt).map(|j| d[(nt + p) * n + j] * y_terminal[j]).sum())
            .collect();
        Ok((0..ni)
            .map(|p| -(0..ni).map(|q| inv[p * ni + q] * rhs[q]).sum::<c64>())
            .collect())
    }

    fn realization(&self) -> Result<Realization, DeviceError> {
        let (m, c, k, n) = self.coefficients();
        let mat = |a: &Block| Mat::from_fn(n, n, |i, j| a[i][j]);
        Ok(Realization {
            m: mat(&m),
            c: mat(&c),
            k: mat(&k),
            n_terminals: self.terminals.len(),
            internal_labels: self.internal_outputs(),
            equivalent_at_omega_rad_s: None,
        })
    }
}
