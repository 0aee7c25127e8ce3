//! The physical tests of the tuning engine: a 1-DOF undamped primary (mass M, stiffness K) with a
//! damped tuned-mass absorber (mass m_a = μM, stiffness k_a, damper c_a).
//!
//! Non-dimensional: r = ω/ω_p, f = ω_a/ω_p (ω_p² = K/M, ω_a² = k_a/m_a) and Den Hartog's damping
//! ratio ζ = c_a/(2 m_a ω_p), referred to the primary's frequency as in his book. For a force F on the
//! primary, X/X_st (X_st = F/K) = N/D with
//!   N = f² − r² + 2jζr,
//!   D = (1 − r²)(f² − r²) − μf²r² + 2jζr(1 − r² − μr²).
//! Den Hartog (fixed points of equal height): f = 1/(1 + μ), ζ² = 3μ/(8(1 + μ)³), peak √(1 + 2/μ).
//! The exact minimax (Nishihara & Asami 2002) has, in the absorber's own damping ratio
//! ζ_a = c_a/(2 m_a ω_a) = ζ/f, ζ_a = ¼·√((8 + 9μ − 4√(4 + 3μ))/(1 + μ)).

use faer::c64;
use rotorvib_objective::optimize::{
    Bound, Bounds, MultiStartConfig, NelderMeadConfig, multi_start, nelder_mead,
};
use rotorvib_objective::{ParameterWeights, PerformanceIndex, SensorWeights};

fn x_over_xst(r: f64, f: f64, zeta: f64, mu: f64) -> c64 {
    let n = c64::new(f * f - r * r, 2.0 * zeta * r);
    let d = c64::new(
        (1.0 - r * r) * (f * f - r * r) - mu * f * f * r * r,
        2.0 * zeta * r * (1.0 - r * r - mu * r * r),
    );
    n / d
}

/// Direct solve of the dimensional 2-DOF system [[K + z − ω²M, −z], [−z, z − ω²m_a]] [X, X_a] = [F, 0],
/// z = k_a + jωc_a, by Cramer's rule.
fn x_direct(omega: f64, m: f64, k: f64, ma: f64, ka: f64, ca: f64, force: f64) -> c64 {
    let z = c64::new(ka, omega * ca);
    let a11 = z + (k - omega * omega * m);
    let a22 = z - omega * omega * ma;
    let det = a11 * a22 - z * z;
    a22 * force / det
}

#[test]
fn closed_form_frf_matches_direct_solve() {
    let (m, k, mu): (f64, f64, f64) = (120.0, 3.0e6, 0.07);
    let ma = mu * m;
    let wp = (k / m).sqrt();
    let (f, zeta): (f64, f64) = (0.93, 0.11);
    let ka = ma * (f * wp).powi(2);
    let ca = 2.0 * zeta * ma * wp;
    for i in 1..200 {
        let r = i as f64 * 0.01;
        let a = x_over_xst(r, f, zeta, mu);
        let b = x_direct(r * wp, m, k, ma, ka, ca, 1.0) * k;
        assert!((a - b).norm() < 1e-12 * b.norm(), "r = {r}: {a} vs {b}");
    }
}

/// Peak of |X/X_st| over r ∈ [0.5, 1.5]: a 4001-point grid, then golden-section refinement of every
/// local maximum of the grid to 1e-12 in r.
fn band_peak(f: f64, zeta: f64, mu: f64) -> f64 {
    let m = 4001;
    let r_of = |i: usize| 0.5 + i as f64 / (m - 1) as f64;
    let h: Vec<f64> = (0..m)
        .map(|i| x_over_xst(r_of(i), f, zeta, mu).norm())
        .collect();
    let mut peak = h[0].max(h[m - 1]);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for i in 1..m - 1 {
        if h[i] >= h[i - 1] && h[i] >= h[i + 1] {
            let (mut a, mut b) = (r_of(i - 1), r_of(i + 1));
            let val = |r: f64| x_over_xst(r, f, zeta, mu).norm();
            let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
            let (mut fc, mut fd) = (val(c), val(d));
            while b - a > 1e-12 {
                if fc > fd {
                    b = d;
                    d = c;
                    fd = fc;
                    c = b - g * (b - a);
                    fc = val(c);
                } else {
                    a = c;
                    c = d;
                    fc = fd;
                    d = a + g * (b - a);
                    fd = val(d);
                }
            }
            peak = peak.max(fc.max(fd)).max(h[i]);
        }
    }
    peak
}

#[test]
fn band_minimax_finds_den_hartog_optimum() {
    let config = MultiStartConfig {
        starts: 4,
        seed: 2026,
        local: NelderMeadConfig::default(),
    };
    for mu in [0.05, 0.1] {
        let bounds = Bounds::new(vec![
            Bound::new("frequency_ratio", 0.8, 1.1),
            Bound::new("zeta", 0.02, 0.4),
        ])
        .unwrap();
        // Start from the naive tuning f = 1 with light damping.
        let r = multi_start(
            |p| band_peak(p[0], p[1], mu),
            &[1.0, 0.05],
            &bounds,
            &config,
        )
        .unwrap();
        let (f, zeta) = (r.best.x[0], r.best.x[1]);
        let f_dh = 1.0 / (1.0 + mu);
        let zeta_dh = (3.0 * mu / (8.0 * (1.0 + mu).powi(3))).sqrt();
        let zeta_a_exact =
            0.25 * ((8.0 + 9.0 * mu - 4.0 * (4.0 + 3.0 * mu).sqrt()) / (1.0 + mu)).sqrt();
        let peak_fixed_points = (1.0 + 2.0 / mu).sqrt();
        let df = f / f_dh - 1.0;
        let dz = zeta / zeta_dh - 1.0;
        let dza = (zeta / f) / zeta_a_exact - 1.0;
        eprintln!(
            "mu = {mu}: f = {f:.7} (Den Hartog {f_dh:.7}, {:+.4} %), zeta = {zeta:.6} (Den Hartog {zeta_dh:.6}, {:+.3} %), \
             zeta_a = {:.7} (Nishihara-Asami {zeta_a_exact:.7}, {:+.2e} %), peak {:.6} (fixed points {peak_fixed_points:.6}), \
             {} evaluations, converged {}",
            100.0 * df,
            100.0 * dz,
            zeta / f,
            100.0 * dza,
            r.best.value,
            r.evaluations,
            r.best.converged
        );
        assert!(r.best.converged);
        assert!(df.abs() < 1e-3, "frequency ratio {f} vs Den Hartog {f_dh}");
        assert!(dz.abs() < 1e-2, "damping {zeta} vs Den Hartog {zeta_dh}");
        // Tighter, against the exact minimax damping.
        assert!(
            dza.abs() < 1e-4,
            "absorber damping ratio {} vs exact {zeta_a_exact}",
            zeta / f
        );
        // Every curve passes through the two fixed points, so no tuning beats their height, and
        // the minimax peak lies just above it.
        assert!(r.best.value >= peak_fixed_points * (1.0 - 1e-9));
        assert!(r.best.value < peak_fixed_points * 1.002);
        // Den Hartog's own tuning is no better than the optimum found.
        assert!(band_peak(f_dh, zeta_dh, mu) >= r.best.value);
    }
}

#[test]
fn single_frequency_objective_converges_to_undamped_absorber() {
    // A primary at 20 Hz, the load at 25 Hz (N_b/rev of the default rotor), a 5 % absorber.
    let m = 100.0;
    let omega_p = 2.0 * std::f64::consts::PI * 20.0;
    let k = m * omega_p * omega_p;
    let ma = 5.0;
    let omega0 = 2.0 * std::f64::consts::PI * 25.0;
    let ka_target = ma * omega0 * omega0;
    let force = 1000.0;
    // J = |X|² at ω₀ (W = 1 m⁻²), J₀ of the primary alone, through the crate's index.
    let x0 = c64::new(force / (k - omega0 * omega0 * m), 0.0);
    let index = PerformanceIndex::new(
        SensorWeights::diagonal_labelled(&[1.0], &["primary.x"]).unwrap(),
        ParameterWeights::zero(2),
        &[1.0],
        &[&[x0]],
    )
    .unwrap();
    let objective = |p: &[f64]| {
        let y = [x_direct(omega0, m, k, ma, p[0], p[1], force)];
        // R = 0: the parameters carry no cost here.
        index.evaluate(&[&y], p).unwrap().j
    };
    let bounds = Bounds::new(vec![
        Bound::new("k_a_n_m", 0.5 * ka_target, 2.0 * ka_target),
        Bound::new("c_a_n_s_m", 0.0, 200.0),
    ])
    .unwrap();
    let r = nelder_mead(
        objective,
        &[0.8 * ka_target, 50.0],
        &bounds,
        &NelderMeadConfig::default(),
    )
    .unwrap();
    let zeta_a = r.x[1] / (2.0 * ma * omega0);
    let pi = index
        .evaluate(
            &[&[x_direct(omega0, m, k, ma, r.x[0], r.x[1], force)]],
            &r.x,
        )
        .unwrap()
        .pi_percent;
    eprintln!(
        "single frequency: k_a = {:.6} N/m (target m_a*w0^2 = {ka_target:.6}, rel. error {:.2e}), c_a = {:.3e} N s/m (zeta_a = {zeta_a:.2e}), PI = {pi:.8} %, {} evaluations, converged {}",
        r.x[0],
        r.x[0] / ka_target - 1.0,
        r.x[1],
        r.evaluations,
        r.converged
    );
    assert!(r.converged);
    assert!((r.x[0] / ka_target - 1.0).abs() < 1e-6);
    assert!(zeta_a < 1e-6);
    assert!(pi < -99.9999);
}
