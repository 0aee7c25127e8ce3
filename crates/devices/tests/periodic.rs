//! The anisotropic mast absorber: harmonic closure against direct time integration and against
//! the time-invariant closure, the free-free DC gauge, and Floquet stability.

use faer::{Mat, c64};
use rotorvib_devices::*;
use rotorvib_ss::{Channel, Quantity, StateSpace};
use std::convert::Infallible;
use std::f64::consts::PI;

fn cx(re: f64, im: f64) -> c64 {
    c64::new(re, im)
}

/// A hub of mass `mh` on springs `kh = [kx, ky]` and dampers `ch` to ground, loaded and sensed
/// at the absorber point: z = y = hub displacement, w and u both hub forces.
#[derive(Clone, Copy)]
struct Hub {
    mh: f64,
    kh: [f64; 2],
    ch: [f64; 2],
}

impl Hub {
    fn blocks(&self, w: f64) -> PlantBlocks {
        let g = Mat::from_fn(2, 2, |i, j| {
            if i == j {
                cx(1.0, 0.0) / cx(self.kh[i] - w * w * self.mh, w * self.ch[i])
            } else {
                cx(0.0, 0.0)
            }
        });
        PlantBlocks {
            g_zw: g.clone(),
            g_zu: g.clone(),
            g_yw: g.clone(),
            g_yu: g,
        }
    }
    fn state_space(&self) -> StateSpace {
        let mut a = Mat::<f64>::zeros(4, 4);
        let mut b = Mat::<f64>::zeros(4, 2);
        let mut c = Mat::<f64>::zeros(2, 4);
        for i in 0..2 {
            a[(i, 2 + i)] = 1.0;
            a[(2 + i, i)] = -self.kh[i] / self.mh;
            a[(2 + i, 2 + i)] = -self.ch[i] / self.mh;
            b[(2 + i, i)] = 1.0 / self.mh;
            c[(i, i)] = 1.0;
        }
        StateSpace::new(
            a,
            b,
            c,
            Mat::zeros(2, 2),
            vec![
                Channel::new("hub.fx", Quantity::Force),
                Channel::new("hub.fy", Quantity::Force),
            ],
            vec![
                Channel::new("hub.x", Quantity::Displacement),
                Channel::new("hub.y", Quantity::Displacement),
            ],
        )
        .unwrap()
    }
}

#[derive(Clone, Copy)]
struct Absorber {
    m: f64,
    k: [f64; 2],
    c: [f64; 2],
    rotor: f64,
}

impl Absorber {
    fn device(&self) -> AnisotropicMva {
        AnisotropicMva::new(AnisotropicMvaConfig {
            mass_kg: self.m,
            stiffness_x_n_per_m: self.k[0],
            stiffness_y_n_per_m: self.k[1],
            damping_x_n_s_per_m: self.c[0],
            damping_y_n_s_per_m: self.c[1],
            rotor_speed_rad_s: self.rotor,
        })
        .unwrap()
    }
}

/// Direct RK4 integration of hub + rotating anisotropic absorber, written from scratch: the beam
/// acts in the frame rotated by ψ = Ωt on ρ = Rᵀ(q − h) and its rate dρ/dt.
fn integrate(
    hub: Hub,
    ab: Absorber,
    omega: f64,
    load: [c64; 2],
    settle_s: f64,
    periods: usize,
    base_period_s: f64,
    h: f64,
) -> (Vec<f64>, Vec<[f64; 4]>) {
    let rhs = |t: f64, s: &[f64; 8]| -> [f64; 8] {
        let (cs, sn) = ((ab.rotor * t).cos(), (ab.rotor * t).sin());
        let r = [s[4] - s[0], s[5] - s[1]];
        let rd = [s[6] - s[2], s[7] - s[3]];
        // ρ = Rᵀ r, ρ̇ = Rᵀ ṙ + (dRᵀ/dt) r
        let rho = [cs * r[0] + sn * r[1], -sn * r[0] + cs * r[1]];
        let rhod = [
            cs * rd[0] + sn * rd[1] + ab.rotor * (-sn * r[0] + cs * r[1]),
            -sn * rd[0] + cs * rd[1] + ab.rotor * (-cs * r[0] - sn * r[1]),
        ];
        let fr = [
            -ab.k[0] * rho[0] - ab.c[0] * rhod[0],
            -ab.k[1] * rho[1] - ab.c[1] * rhod[1],
        ];
        let fabs = [cs * fr[0] - sn * fr[1], sn * fr[0] + cs * fr[1]];
        let e = cx((omega * t).cos(), (omega * t).sin());
        let f = [(load[0] * e).re, (load[1] * e).re];
        let mut d = [0.0; 8];
        for i in 0..2 {
            d[i] = s[2 + i];
            d[2 + i] = (f[i] - hub.ch[i] * s[2 + i] - hub.kh[i] * s[i] - fabs[i]) / hub.mh;
            d[4 + i] = s[6 + i];
            d[6 + i] = fabs[i] / ab.m;
        }
        d
    };
    let mut s = [0.0f64; 8];
    let mut t = 0.0;
    let n_settle = (settle_s / h).round() as usize;
    let steps_per_period = (base_period_s / h).round() as usize;
    let h = base_period_s / steps_per_period as f64;
    let n_total = n_settle + periods * steps_per_period;
    let mut times = Vec::new();
    let mut samples = Vec::new();
    for k in 0..n_total {
        if k >= n_settle {
            times.push(t);
            samples.push([s[0], s[1], s[4], s[5]]);
        }
        let add = |a: &[f64; 8], b: &[f64; 8], f: f64| {
            let mut o = [0.0; 8];
            for i in 0..8 {
                o[i] = a[i] + f * b[i];
            }
            o
        };
        let k1 = rhs(t, &s);
        let k2 = rhs(t + 0.5 * h, &add(&s, &k1, 0.5 * h));
        let k3 = rhs(t + 0.5 * h, &add(&s, &k2, 0.5 * h));
        let k4 = rhs(t + h, &add(&s, &k3, h));
        for i in 0..8 {
            s[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        t += h;
    }
    (times, samples)
}

/// Phasor X(ν) of x(t) = Re(X e^{jνt}) + other harmonics, over whole periods.
fn fourier(times: &[f64], samples: &[[f64; 4]], nu: f64) -> [c64; 4] {
    let mut out = [cx(0.0, 0.0); 4];
    let n = times.len() as f64;
    for (t, s) in times.iter().zip(samples) {
        let e = cx((nu * t).cos(), -(nu * t).sin());
        for i in 0..4 {
            out[i] += e * s[i];
        }
    }
    let f = if nu == 0.0 { 1.0 } else { 2.0 };
    out.map(|v| v * (f / n))
}

fn check_against_time_integration(
    nb: usize,
    zero_policy: ZeroHarmonicPolicy,
    min_conjugate_ratio: f64,
) -> f64 {
    let rotor = 10.0;
    let omega = nb as f64 * rotor;
    let hub = Hub {
        mh: 10.0,
        kh: [10.0 * 25.0f64.powi(2), 10.0 * 33.0f64.powi(2)],
        ch: [2.0 * 0.05 * 10.0 * 25.0, 2.0 * 0.05 * 10.0 * 33.0],
    };
    let ab = Absorber {
        m: 1.0,
        k: [900.0, 650.0],
        c: [3.0, 2.0],
        rotor,
    };
    let load = [cx(40.0, 15.0), cx(-10.0, 25.0)];
    let plant = |w: f64| -> Result<PlantBlocks, Infallible> { Ok(hub.blocks(w)) };
    let cfg = HarmonicConfig {
        max_harmonics: 30,
        rel_tol: 1e-12,
        zero_harmonic: zero_policy,
    };
    let r = harmonic_response(&ab.device(), &plant, omega, &load, &cfg).unwrap();
    assert!(r.converged, "not converged: {}", r.last_relative_change);
    assert!(r.harmonics >= nb && r.min_harmonics == nb);
    let (times, samples) = integrate(hub, ab, omega, load, 40.0, 3, 2.0 * PI / rotor, 2.0e-4);
    let mut worst = 0.0f64;
    // Every response frequency (N_b + 2n)Ω ≥ 0 that carries energy.
    for q in 0..=(nb + 4) {
        let nu = q as f64 * rotor;
        let Some((y, internal, _)) = r.phasor_at(nu) else {
            continue;
        };
        let direct = fourier(&times, &samples, nu);
        let harm = [y[0], y[1], internal[0], internal[1]];
        let scale = r.y_at_omega.iter().map(|v| v.norm()).fold(0.0, f64::max);
        for i in 0..4 {
            let e = (direct[i] - harm[i]).norm() / scale;
            worst = worst.max(e);
            assert!(
                e < 1e-6,
                "N_b = {nb}, ν = {nu}, dof {i}: direct {} vs harmonic {} (rel {e:e})",
                direct[i],
                harm[i]
            );
        }
    }
    // The harmonic at −ω (n = −N_b) folds into the phasor at +ω.
    let c = r.components.iter().find(|c| c.n == -(nb as i32)).unwrap();
    assert!((c.omega_rad_s + omega).abs() < 1e-9);
    let ratio = c.y.iter().map(|v| v.norm()).fold(0.0, f64::max) / r.y_at_omega[0].norm();
    println!("N_b = {nb}: |y(n = −N_b)|/|y(ω)| = {ratio:e}");
    assert!(ratio >= min_conjugate_ratio);
    worst
}

#[test]
fn harmonic_response_matches_time_integration_odd_blade_count() {
    let e = check_against_time_integration(3, ZeroHarmonicPolicy::Evaluate, 1e-10);
    println!("N_b = 3: worst relative difference {e:e}");
}

#[test]
fn harmonic_response_matches_time_integration_one_per_rev_with_strong_conjugate_coupling() {
    // ω = Ω: the n = −1 harmonic lies at −ω, one coupling step away.
    let e = check_against_time_integration(1, ZeroHarmonicPolicy::Evaluate, 1e-4);
    println!("N_b = 1: worst relative difference {e:e}");
}

#[test]
fn harmonic_response_matches_time_integration_even_blade_count_with_dc_harmonic() {
    // A grounded hub does not move at DC and the absorber's mean stiffness is isotropic, so the
    // chain of harmonics is cut at ν = 0: nothing reaches −ω (checked against the integration).
    let e = check_against_time_integration(4, ZeroHarmonicPolicy::Evaluate, 0.0);
    println!("N_b = 4: worst relative difference {e:e}");
}

#[test]
fn isotropic_absorber_through_the_harmonic_closure_equals_the_lti_closure() {
    let rotor = 31.4;
    let hub = Hub {
        mh: 200.0,
        kh: [2.0e7, 3.0e7],
        ch: [4.0e3, 5.0e3],
    };
    let ab = Absorber {
        m: 20.0,
        k: [4.9e5, 4.9e5],
        c: [150.0, 150.0],
        rotor,
    };
    let iso = IsotropicMva::new(IsotropicMvaConfig {
        mass_kg: 20.0,
        stiffness_n_per_m: 4.9e5,
        rotating_damping_n_s_per_m: 150.0,
        rotor_speed_rad_s: rotor,
    })
    .unwrap();
    let plant = |w: f64| -> Result<PlantBlocks, Infallible> { Ok(hub.blocks(w)) };
    let cfg = HarmonicConfig {
        max_harmonics: 12,
        rel_tol: 1e-12,
        zero_harmonic: ZeroHarmonicPolicy::Evaluate,
    };
    let w = 5.0 * rotor;
    let load = [cx(1.0e3, 0.0), cx(0.0, 5.0e2)];
    let r = harmonic_response(&ab.device(), &plant, w, &load, &cfg).unwrap();
    // LTI: y = (I + G K)⁻¹ G W.
    let g = hub.blocks(w).g_yu;
    let k = iso.dynamic_stiffness(w).unwrap();
    let a = Mat::from_fn(
        2,
        2,
        |i, j| if i == j { cx(1.0, 0.0) } else { cx(0.0, 0.0) },
    ) + &g * &k;
    let gw = [g[(0, 0)] * load[0], g[(1, 1)] * load[1]];
    let det = a[(0, 0)] * a[(1, 1)] - a[(0, 1)] * a[(1, 0)];
    let y = [
        (a[(1, 1)] * gw[0] - a[(0, 1)] * gw[1]) / det,
        (a[(0, 0)] * gw[1] - a[(1, 0)] * gw[0]) / det,
    ];
    for i in 0..2 {
        assert!((r.y_at_omega[i] - y[i]).norm() < 1e-10 * y[0].norm().max(y[1].norm()));
    }
    // No energy at the other harmonics.
    for c in &r.components {
        if c.n != 0 {
            assert!(c.y.iter().all(|v| v.norm() < 1e-12 * y[0].norm()));
        }
    }
}

#[test]
fn free_free_gauge_is_the_limit_of_a_vanishing_hub_stiffness() {
    let rotor = 10.0;
    let ab = Absorber {
        m: 1.0,
        k: [1700.0, 1400.0],
        c: [3.0, 3.0],
        rotor,
    };
    let omega = 4.0 * rotor;
    let load = [cx(10.0, 0.0), cx(0.0, 10.0)];
    let free = Hub {
        mh: 10.0,
        kh: [0.0, 0.0],
        ch: [20.0, 20.0],
    };
    let plant_free = |w: f64| -> Result<PlantBlocks, Infallible> {
        assert!(w > 0.0, "the free-free plant must not be evaluated at 0");
        Ok(free.blocks(w))
    };
    let cfg = |p| HarmonicConfig {
        max_harmonics: 20,
        rel_tol: 1e-12,
        zero_harmonic: p,
    };
    let rf = harmonic_response(
        &ab.device(),
        &plant_free,
        omega,
        &load,
        &cfg(ZeroHarmonicPolicy::FreeFree),
    )
    .unwrap();
    assert_eq!(
        rf.zero_harmonic,
        Some(ZeroHarmonicReport {
            n: -2,
            policy: ZeroHarmonicPolicy::FreeFree
        })
    );
    let mut prev = f64::INFINITY;
    for eps in [1e-1, 1e-3, 1e-5] {
        let soft = Hub {
            kh: [eps, eps],
            ..free
        };
        let plant = |w: f64| -> Result<PlantBlocks, Infallible> { Ok(soft.blocks(w)) };
        let rs = harmonic_response(
            &ab.device(),
            &plant,
            omega,
            &load,
            &cfg(ZeroHarmonicPolicy::Evaluate),
        )
        .unwrap();
        let d = (0..2)
            .map(|i| (rs.y_at_omega[i] - rf.y_at_omega[i]).norm())
            .fold(0.0, f64::max)
            / rf.y_at_omega[0].norm();
        assert!(
            d < prev,
            "no convergence to the free-free limit: {d} after {prev}"
        );
        prev = d;
    }
    assert!(
        prev < 1e-6,
        "soft-hub response differs from the free-free gauge by {prev}"
    );
}

#[test]
fn harmonic_closure_rejects_bad_input() {
    let ab = Absorber {
        m: 1.0,
        k: [900.0, 650.0],
        c: [3.0, 2.0],
        rotor: 10.0,
    };
    let hub = Hub {
        mh: 10.0,
        kh: [6000.0, 9000.0],
        ch: [20.0, 20.0],
    };
    let plant = |w: f64| -> Result<PlantBlocks, Infallible> { Ok(hub.blocks(w)) };
    let cfg = HarmonicConfig {
        max_harmonics: 2,
        rel_tol: 1e-10,
        zero_harmonic: ZeroHarmonicPolicy::Evaluate,
    };
    // N must reach N_b = 5 for ω = 5Ω.
    assert!(
        harmonic_response(
            &ab.device(),
            &plant,
            50.0,
            &[cx(1.0, 0.0), cx(0.0, 0.0)],
            &cfg
        )
        .is_err()
    );
    let cfg = HarmonicConfig {
        max_harmonics: 8,
        ..cfg
    };
    // Wrong load length.
    let e = harmonic_response(&ab.device(), &plant, 50.0, &[cx(1.0, 0.0)], &cfg).unwrap_err();
    assert!(matches!(e, HarmonicError::PlantShape { block: "g_yw", .. }));
    // ω must be positive.
    assert!(
        harmonic_response(
            &ab.device(),
            &plant,
            0.0,
            &[cx(1.0, 0.0), cx(0.0, 0.0)],
            &cfg
        )
        .is_err()
    );
}

fn lti_max_multiplier(hub: Hub, iso: &IsotropicMva, period: f64) -> f64 {
    // Closed loop M ẍ + C ẋ + K x = 0 over [hub x, hub y, absorber x, absorber y].
    let r = iso.realization().unwrap();
    let mut m = r.m.clone();
    let mut c = r.c.clone();
    let mut k = r.k.clone();
    for i in 0..2 {
        m[(i, i)] += hub.mh;
        c[(i, i)] += hub.ch[i];
        k[(i, i)] += hub.kh[i];
    }
    let mut a = Mat::<f64>::zeros(8, 8);
    for i in 0..4 {
        a[(i, 4 + i)] = 1.0;
        for j in 0..4 {
            a[(4 + i, j)] = -k[(i, j)] / m[(i, i)];
            a[(4 + i, 4 + j)] = -c[(i, j)] / m[(i, i)];
        }
    }
    let ev = a.eigenvalues().unwrap();
    ev.iter().map(|l| (l.re * period).exp()).fold(0.0, f64::max)
}

#[test]
fn floquet_multipliers_of_an_isotropic_loop_are_exponentials_of_its_poles() {
    let rotor = 10.0;
    let hub = Hub {
        mh: 10.0,
        kh: [6250.0, 9000.0],
        ch: [25.0, 30.0],
    };
    let ab = Absorber {
        m: 1.0,
        k: [800.0, 800.0],
        c: [2.0, 2.0],
        rotor,
    };
    let iso = IsotropicMva::new(IsotropicMvaConfig {
        mass_kg: 1.0,
        stiffness_n_per_m: 800.0,
        rotating_damping_n_s_per_m: 2.0,
        rotor_speed_rad_s: rotor,
    })
    .unwrap();
    let cfg = FloquetConfig {
        min_steps: 200,
        max_step_norm: 0.02,
    };
    let f = floquet_multipliers(&hub.state_space(), &[0, 1], &[0, 1], &ab.device(), &cfg).unwrap();
    assert!((f.period_s - PI / rotor).abs() < 1e-15);
    let expected = lti_max_multiplier(hub, &iso, f.period_s);
    assert!(
        (f.max_floquet_multiplier - expected).abs() < 1e-8,
        "{} vs {expected}",
        f.max_floquet_multiplier
    );
    assert!(f.max_floquet_multiplier < 1.0);
    println!(
        "isotropic Floquet: {} vs exp(λT) {expected}, {} steps",
        f.max_floquet_multiplier, f.steps
    );
}

#[test]
fn anisotropic_absorber_is_unstable_between_its_two_frequencies() {
    // A stiff hub (100 rad/s, 100× the absorber mass): the classic rotating anisotropic
    // oscillator is unstable for √(k_x/m) < Ω < √(k_y/m), here 10 < Ω < 20 rad/s; outside
    // that band an undamped absorber is neutrally stable (|μ| = 1).
    let hub = Hub {
        mh: 100.0,
        kh: [1.0e6, 1.0e6],
        ch: [100.0, 100.0],
    };
    let cfg = FloquetConfig {
        min_steps: 500,
        max_step_norm: 0.5,
    };
    let max_mu = |rotor: f64, c: f64| {
        let ab = Absorber {
            m: 1.0,
            k: [100.0, 400.0],
            c: [c, c],
            rotor,
        };
        floquet_multipliers(&hub.state_space(), &[0, 1], &[0, 1], &ab.device(), &cfg)
            .unwrap()
            .max_floquet_multiplier
    };
    let (sub, mid, sup) = (max_mu(5.0, 0.0), max_mu(15.0, 0.0), max_mu(30.0, 0.0));
    assert!((sub - 1.0).abs() < 1e-6, "Ω = 5: {sub}");
    assert!(mid > 1.5, "Ω = 15: {mid}");
    assert!((sup - 1.0).abs() < 1e-6, "Ω = 30: {sup}");
    // Rotating (internal) damping stabilises below the critical speeds and destabilises above
    // them when the stationary side barely moves (Kimball's internal-damping instability).
    let (sub_d, sup_d) = (max_mu(5.0, 0.05), max_mu(30.0, 0.05));
    assert!(sub_d < 1.0 - 1e-4, "Ω = 5 damped: {sub_d}");
    assert!(sup_d > 1.0 + 1e-4, "Ω = 30 damped: {sup_d}");
    println!(
        "max |μ|: Ω = 5: {sub}, 15: {mid}, 30: {sup}; with rotating damping Ω = 5: {sub_d}, 30: {sup_d}"
    );
}
