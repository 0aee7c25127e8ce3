//! The T-matrix optimum, its iterative update and the limited optimum against closed forms on a
//! two-mass plant and against the KKT conditions.

use faer::{Mat, c64};
use rotorvib_control::{ActuatorLag, ControlError, ControlProblem};

/// Two masses: k1, c1 from ground to m1; k2, c2 from m1 to m2. Receptance G(ω) = (K − ω²M +
/// jωC)⁻¹ written out as the 2 × 2 inverse.
fn receptance(omega: f64) -> [[c64; 2]; 2] {
    let (m1, m2, k1, k2, c1, c2) = (40.0, 8.0, 4.0e6, 6.0e5, 300.0, 60.0);
    let jw = c64::new(0.0, omega);
    let d11 = c64::new(k1 + k2 - omega * omega * m1, 0.0) + jw * (c1 + c2);
    let d22 = c64::new(k2 - omega * omega * m2, 0.0) + jw * c2;
    let d12 = c64::new(-k2, 0.0) - jw * c2;
    let det = d11 * d22 - d12 * d12;
    [[d22 / det, -d12 / det], [-d12 / det, d11 / det]]
}

/// Accelerations of both masses (m/s²) per unit force on mass `j`: −ω² G[:, j].
fn accel_column(omega: f64, j: usize) -> [c64; 2] {
    let g = receptance(omega);
    [g[0][j] * (-omega * omega), g[1][j] * (-omega * omega)]
}

const OMEGA: f64 = 2.0 * std::f64::consts::PI * 25.0;
const LOAD_N: f64 = 1200.0;

fn rel(a: c64, b: c64) -> f64 {
    (a - b).norm() / b.norm().max(1e-300)
}

#[test]
fn one_actuator_optimum_equals_the_closed_form() {
    // Load on m1, actuator on m2, sensors both accelerations with weights 1 and 3.
    let z0: Vec<c64> = accel_column(OMEGA, 0).iter().map(|x| x * LOAD_N).collect();
    let t_col = accel_column(OMEGA, 1);
    let w = [1.0, 3.0];
    for r in [0.0, 1e-9, 1e-6] {
        let t = Mat::from_fn(2, 1, |i, _| t_col[i]);
        let p = ControlProblem::new(t, z0.clone(), w.to_vec(), vec![r]).unwrap();
        let s = p.optimum().unwrap();
        // u* = −Σ wᵢ T̄ᵢ z0ᵢ / (Σ wᵢ|Tᵢ|² + r), J* = Σ wᵢ|z0ᵢ|² − |Σ wᵢ T̄ᵢ z0ᵢ|² / (Σ wᵢ|Tᵢ|² + r).
        let num: c64 = (0..2).map(|i| t_col[i].conj() * z0[i] * w[i]).sum();
        let den: f64 = (0..2).map(|i| w[i] * t_col[i].norm_sqr()).sum::<f64>() + r;
        let u_cf = -num / den;
        let j0: f64 = (0..2).map(|i| w[i] * z0[i].norm_sqr()).sum();
        let j_cf = j0 - num.norm_sqr() / den;
        assert!(rel(s.u[0], u_cf) < 1e-12, "u* {} vs {}", s.u[0], u_cf);
        assert!(
            (s.cost.total() - j_cf).abs() <= 1e-12 * j0,
            "J* {} vs {}",
            s.cost.total(),
            j_cf
        );
        assert!(s.cost.total() < j0);
    }
}

#[test]
fn two_actuators_cancel_the_load_and_the_weighted_optimum_equals_cramer() {
    let z0: Vec<c64> = accel_column(OMEGA, 0).iter().map(|x| x * LOAD_N).collect();
    let (c0, c1) = (accel_column(OMEGA, 0), accel_column(OMEGA, 1));
    let t = Mat::from_fn(2, 2, |i, j| if j == 0 { c0[i] } else { c1[i] });
    // No effort weight: T is square and invertible, the force on m1 cancels the load exactly.
    let p = ControlProblem::new(t.clone(), z0.clone(), vec![1.0, 1.0], vec![0.0, 0.0]).unwrap();
    let s = p.optimum().unwrap();
    assert!((s.u[0] - c64::new(-LOAD_N, 0.0)).norm() < 1e-12 * LOAD_N);
    assert!(s.u[1].norm() < 1e-12 * LOAD_N);
    let j0 = p.cost(&[c64::new(0.0, 0.0); 2]).total();
    assert!(s.cost.total() < 1e-24 * j0);
    // With an effort weight: H = TᴴT + r I and b = Tᴴz0 solved by the 2 × 2 inverse.
    let r = [2e-9, 5e-9];
    let p = ControlProblem::new(t.clone(), z0.clone(), vec![1.0, 1.0], r.to_vec()).unwrap();
    let s = p.optimum().unwrap();
    let h = |i: usize, j: usize| -> c64 {
        (0..2).map(|k| t[(k, i)].conj() * t[(k, j)]).sum::<c64>()
            + if i == j {
                c64::new(r[i], 0.0)
            } else {
                c64::new(0.0, 0.0)
            }
    };
    let b = |i: usize| -> c64 { (0..2).map(|k| t[(k, i)].conj() * z0[k]).sum() };
    let det = h(0, 0) * h(1, 1) - h(0, 1) * h(1, 0);
    let u0 = -(h(1, 1) * b(0) - h(0, 1) * b(1)) / det;
    let u1 = -(h(0, 0) * b(1) - h(1, 0) * b(0)) / det;
    // Normwise: the force on m2 is five orders below the one on m1.
    let unorm = (u0.norm_sqr() + u1.norm_sqr()).sqrt();
    let (e0, e1) = ((s.u[0] - u0).norm() / unorm, (s.u[1] - u1).norm() / unorm);
    assert!(e0 < 1e-12 && e1 < 1e-12, "{e0:e} {e1:e}");
    let j_cf = j0
        + 2.0 * (b(0).conj() * u0 + b(1).conj() * u1).re
        + (u0.conj() * (h(0, 0) * u0 + h(0, 1) * u1) + u1.conj() * (h(1, 0) * u0 + h(1, 1) * u1))
            .re;
    assert!((s.cost.total() - j_cf).abs() <= 1e-12 * j0);
}

#[test]
fn an_actuator_that_moves_nothing_without_effort_weight_is_singular() {
    let t = Mat::from_fn(2, 2, |i, j| {
        if j == 0 {
            c64::new(1.0 + i as f64, 0.5)
        } else {
            c64::new(0.0, 0.0)
        }
    });
    let p = ControlProblem::new(t, vec![c64::new(1.0, 0.0); 2], vec![1.0; 2], vec![0.0; 2]);
    assert_eq!(p.unwrap().optimum().unwrap_err(), ControlError::Singular);
    let bad = ControlProblem::new(
        Mat::zeros(2, 1),
        vec![c64::new(1.0, 0.0); 2],
        vec![1.0, -1.0],
        vec![0.0],
    );
    assert!(matches!(bad, Err(ControlError::Value { index: 1, .. })));
}

/// A deterministic generator of test matrices (no seeding crate needed for a few numbers).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64) / ((1u64 << 53) as f64) * 2.0 - 1.0
    }
    fn c(&mut self) -> c64 {
        c64::new(self.next(), self.next())
    }
}

#[test]
fn scalar_iteration_spectral_radius_equals_the_closed_form_and_decides_convergence() {
    let z0: Vec<c64> = accel_column(OMEGA, 0).iter().map(|x| x * LOAD_N).collect();
    let tc = accel_column(OMEGA, 1);
    let w = [1.0, 2.0];
    let r = 1e-8;
    let t = Mat::from_fn(2, 1, |i, _| tc[i]);
    let p = ControlProblem::new(t, z0.clone(), w.to_vec(), vec![r]).unwrap();
    for (gain, phase_deg, beta) in [
        (1.0, 0.0, 1.0),
        (1.3, 40.0, 0.5),
        (0.8, 80.0, 1.0),
        (1.0, 120.0, 0.5),
        (1.0, 180.0, 0.3),
        (0.5, 0.0, 1.5),
    ] {
        let e = c64::from_polar(gain, phase_deg * std::f64::consts::PI / 180.0);
        let th = Mat::from_fn(2, 1, |i, _| tc[i] * e);
        let it = p.iterate(&th, beta, 300).unwrap();
        let cross: c64 = (0..2)
            .map(|i| th[(i, 0)].conj() * w[i] * tc[i])
            .sum::<c64>()
            + r;
        let hh: f64 = (0..2).map(|i| w[i] * th[(i, 0)].norm_sqr()).sum::<f64>() + r;
        let rho = (c64::new(1.0, 0.0) - cross * (beta / hh)).norm();
        assert!(
            (it.spectral_radius - rho).abs() < 1e-12 * rho.max(1.0),
            "rho {} vs {}",
            it.spectral_radius,
            rho
        );
        let fixed = it.fixed_point.clone().unwrap();
        let err = (it.u[0] - fixed[0]).norm() / fixed[0].norm();
        // Error after k steps: ρᵏ |u_fix| exactly (an affine scalar map from u₀ = 0).
        let expected = rho.powi(300);
        if rho < 1.0 {
            assert!(err <= expected * 1.0001 + 1e-12, "rho {rho}: error {err}");
        } else {
            assert!(
                (err / expected - 1.0).abs() < 1e-6,
                "rho {rho}: error {err} vs {expected}"
            );
        }
    }
}

#[test]
fn multi_actuator_iteration_converges_exactly_when_rho_is_below_one() {
    let mut g = Lcg(7);
    let (p_n, m_n) = (6, 3);
    let t = Mat::from_fn(p_n, m_n, |_, _| g.c());
    let z0: Vec<c64> = (0..p_n).map(|_| g.c()).collect();
    let w: Vec<f64> = (0..p_n).map(|_| 1.0 + g.next().abs()).collect();
    let p = ControlProblem::new(t.clone(), z0, w, vec![0.01; m_n]).unwrap();
    let star = p.optimum().unwrap();
    // A perfect model with β = 1 lands on u* in one step.
    let it = p.iterate(&t, 1.0, 1).unwrap();
    assert!(it.spectral_radius < 1e-12);
    for j in 0..m_n {
        assert!((it.u[j] - star.u[j]).norm() < 1e-12 * star.u[j].norm().max(1e-3));
    }
    // A mismatched model: per column a gain and phase error.
    let errs = [
        c64::from_polar(1.2, 0.5),
        c64::from_polar(0.7, -0.9),
        c64::from_polar(1.0, 1.2),
    ];
    let th = Mat::from_fn(p_n, m_n, |i, j| t[(i, j)] * errs[j] + g.c() * 0.05);
    let mut seen = (false, false);
    for beta in [0.1, 0.3, 0.6, 1.0, 1.5, 2.0, 3.0] {
        let it = p.iterate(&th, beta, 400).unwrap();
        let fixed = it.fixed_point.clone().unwrap();
        let nf = fixed.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
        let e = (0..m_n)
            .map(|j| (it.u[j] - fixed[j]).norm_sqr())
            .sum::<f64>()
            .sqrt()
            / nf;
        let rho = it.spectral_radius;
        if rho < 0.97 {
            seen.0 = true;
            assert!(e < 1e-4, "beta {beta}: rho {rho} < 1 but error {e}");
        } else if rho > 1.03 {
            seen.1 = true;
            assert!(e > 1e2, "beta {beta}: rho {rho} > 1 but error {e}");
        }
    }
    assert!(seen.0 && seen.1, "the gains cover both sides of rho = 1");
}

#[test]
fn one_limited_actuator_takes_the_optimum_scaled_onto_its_limit() {
    let z0: Vec<c64> = accel_column(OMEGA, 0).iter().map(|x| x * LOAD_N).collect();
    let tc = accel_column(OMEGA, 1);
    let t = Mat::from_fn(2, 1, |i, _| tc[i]);
    let p = ControlProblem::new(t, z0, vec![1.0, 1.0], vec![0.0]).unwrap();
    let star = p.optimum().unwrap();
    let f = 0.4 * star.u[0].norm();
    let l = p.limited_optimum(&[f]).unwrap();
    // J = h|u − u*|² + J*: the nearest point of the disk to u*.
    let expect = star.u[0] * (f / star.u[0].norm());
    assert!(rel(l.solution.u[0], expect) < 1e-9);
    assert!(l.active[0] && l.multipliers[0] > 0.0);
    // A limit above |u*| leaves the optimum unchanged.
    let l = p.limited_optimum(&[2.0 * star.u[0].norm()]).unwrap();
    assert_eq!(l.iterations, 0);
    assert!(rel(l.solution.u[0], star.u[0]) < 1e-15);
}

#[test]
fn limited_optimum_meets_the_kkt_conditions_and_beats_every_feasible_sample() {
    let mut g = Lcg(11);
    let (p_n, m_n) = (8, 4);
    for case in 0..5 {
        let t = Mat::from_fn(p_n, m_n, |_, _| g.c());
        let z0: Vec<c64> = (0..p_n).map(|_| g.c() * 3.0).collect();
        let p =
            ControlProblem::new(t.clone(), z0.clone(), vec![1.0; p_n], vec![1e-3; m_n]).unwrap();
        let star = p.optimum().unwrap();
        let limits: Vec<f64> = (0..m_n)
            .map(|j| star.u[j].norm() * (0.2 + 0.9 * g.next().abs()))
            .collect();
        let l = p.limited_optimum(&limits).unwrap();
        let u = &l.solution.u;
        // KKT: (Hu + b)ⱼ + μⱼuⱼ = 0, μⱼ ≥ 0, |uⱼ| ≤ Fⱼ, μⱼ(|uⱼ| − Fⱼ) = 0.
        let z = p.response(u);
        for j in 0..m_n {
            let grad: c64 = (0..p_n).map(|k| t[(k, j)].conj() * z[k]).sum::<c64>() + u[j] * 1e-3;
            let scale = (0..p_n)
                .map(|k| t[(k, j)].norm() * z0[k].norm())
                .sum::<f64>();
            assert!(
                (grad + u[j] * l.multipliers[j]).norm() < 1e-8 * scale,
                "case {case} actuator {j}: stationarity"
            );
            assert!(l.multipliers[j] >= 0.0);
            assert!(u[j].norm() <= limits[j] * (1.0 + 1e-9));
            if l.multipliers[j] > 0.0 {
                assert!((u[j].norm() / limits[j] - 1.0).abs() < 1e-9);
            }
        }
        let jl = l.solution.cost.total();
        assert!(jl >= star.cost.total() * (1.0 - 1e-12));
        for _ in 0..300 {
            let v: Vec<c64> = (0..m_n)
                .map(|j| {
                    let x = g.c();
                    let x = if x.norm() > 1.0 { x / x.norm() } else { x };
                    x * limits[j]
                })
                .collect();
            assert!(p.cost(&v).total() >= jl * (1.0 - 1e-12));
        }
    }
}

/// C (jωI − A)⁻¹ B + D of a realization with at most two states, by Cramer's rule.
fn realized_gain(r: &[Mat<f64>; 4], omega: f64) -> c64 {
    let [a, b, c, d] = r;
    let s = c64::new(0.0, omega);
    let n = a.nrows();
    let x: Vec<c64> = match n {
        0 => Vec::new(),
        1 => vec![c64::new(b[(0, 0)], 0.0) / (s - a[(0, 0)])],
        _ => {
            // (sI − A) x = b for 2×2.
            let (p, q, r2, t) = (s - a[(0, 0)], -a[(0, 1)], -a[(1, 0)], s - a[(1, 1)]);
            let det = p * t - q * r2;
            let (b0, b1) = (c64::new(b[(0, 0)], 0.0), c64::new(b[(1, 0)], 0.0));
            vec![(b0 * t - q * b1) / det, (p * b1 - r2 * b0) / det]
        }
    };
    (0..n).map(|i| x[i] * c[(0, i)]).sum::<c64>() + d[(0, 0)]
}

#[test]
fn lag_realizations_reproduce_the_lag_gains() {
    let lags = [
        ActuatorLag::Ideal,
        ActuatorLag::FirstOrder {
            corner_rad_s: 2.0 * std::f64::consts::PI * 40.0,
        },
        ActuatorLag::SecondOrder {
            natural_rad_s: 2.0 * std::f64::consts::PI * 60.0,
            damping_ratio: 0.7,
        },
    ];
    for lag in lags {
        let r = lag.realization();
        for omega in [0.0, 10.0, 125.66, 377.0, 2000.0] {
            let h = lag.gain(omega);
            let e = (realized_gain(&r, omega) - h).norm() / h.norm();
            assert!(e < 1e-12, "{lag:?} at {omega} rad/s: error {e:e}");
        }
    }
}
