//! ISO 2631-1 / ISO 8041 frequency weightings against the standard's tabulated values (magnitude) and
//! against two independent evaluations of the phase.

use std::f64::consts::PI;

use faer::c64;
use rotorvib_objective::{
    FrequencyWeighting, Harmonic, Iso2631Weighting, ParameterWeights, PerformanceIndex,
    SensorWeights, TriaxialWeighting,
};

/// ISO 8041-1:2017 Annex B, Tables B.2–B.8: design-goal weighting factors at the one-third-octave
/// band centres f = 10^(n/10) Hz, printed to 4 significant figures (band number n, factor).
/// Transcribed from the standard (via the phonometry project's reference data, which cross-checks
/// each row against the printed dB column).
const ANNEX_B: &[(Iso2631Weighting, &[(i32, f64)])] = &[
    (
        Iso2631Weighting::Wc,
        &[
            (-10, 0.06238),
            (-9, 0.09858),
            (-8, 0.1551),
            (-7, 0.2415),
            (-6, 0.3669),
            (-5, 0.5302),
            (-4, 0.7042),
            (-3, 0.8442),
            (-2, 0.9292),
            (-1, 0.9716),
            (0, 0.991),
            (1, 1.0),
            (2, 1.006),
            (3, 1.012),
            (4, 1.017),
            (5, 1.023),
            (6, 1.024),
            (7, 1.013),
            (8, 0.9739),
            (9, 0.8941),
            (10, 0.7762),
            (11, 0.6425),
            (12, 0.5166),
            (13, 0.4098),
            (14, 0.3236),
            (15, 0.2549),
            (16, 0.2002),
            (17, 0.1557),
            (18, 0.1182),
            (19, 0.08538),
            (20, 0.05665),
            (21, 0.03394),
            (22, 0.01868),
            (23, 0.009772),
            (24, 0.004987),
            (25, 0.002518),
            (26, 0.001266),
        ],
    ),
    (
        Iso2631Weighting::Wd,
        &[
            (-10, 0.06242),
            (-9, 0.09867),
            (-8, 0.1553),
            (-7, 0.242),
            (-6, 0.3682),
            (-5, 0.533),
            (-4, 0.7097),
            (-3, 0.854),
            (-2, 0.9443),
            (-1, 0.9914),
            (0, 1.011),
            (1, 1.007),
            (2, 0.9707),
            (3, 0.8913),
            (4, 0.7733),
            (5, 0.6398),
            (6, 0.5143),
            (7, 0.4081),
            (8, 0.3226),
            (9, 0.255),
            (10, 0.2017),
            (11, 0.1597),
            (12, 0.1266),
            (13, 0.1004),
            (14, 0.07958),
            (15, 0.06299),
            (16, 0.04965),
            (17, 0.03872),
            (18, 0.02946),
            (19, 0.0213),
            (20, 0.01414),
            (21, 0.008478),
            (22, 0.004668),
            (23, 0.002442),
            (24, 0.001246),
            (25, 0.0006293),
            (26, 0.0003164),
        ],
    ),
    (
        Iso2631Weighting::We,
        &[
            (-10, 0.06252),
            (-9, 0.09893),
            (-8, 0.156),
            (-7, 0.2435),
            (-6, 0.3715),
            (-5, 0.5394),
            (-4, 0.7198),
            (-3, 0.8635),
            (-2, 0.9389),
            (-1, 0.9423),
            (0, 0.8798),
            (1, 0.7683),
            (2, 0.6372),
            (3, 0.5127),
            (4, 0.407),
            (5, 0.3218),
            (6, 0.2543),
            (7, 0.2012),
            (8, 0.1594),
            (9, 0.1263),
            (10, 0.1002),
            (11, 0.07954),
            (12, 0.06314),
            (13, 0.05011),
            (14, 0.03975),
            (15, 0.03147),
            (16, 0.02481),
            (17, 0.01935),
            (18, 0.01473),
            (19, 0.01065),
            (20, 0.007071),
            (21, 0.004239),
            (22, 0.002334),
            (23, 0.001221),
            (24, 0.0006232),
            (25, 0.0003147),
            (26, 0.0001582),
        ],
    ),
    (
        Iso2631Weighting::Wf,
        &[
            (-17, 0.02407),
            (-16, 0.03803),
            (-15, 0.06021),
            (-14, 0.09619),
            (-13, 0.1575),
            (-12, 0.2675),
            (-11, 0.4537),
            (-10, 0.6951),
            (-9, 0.9),
            (-8, 1.004),
            (-7, 0.9928),
            (-6, 0.8501),
            (-5, 0.6149),
            (-4, 0.3884),
            (-3, 0.2225),
            (-2, 0.1157),
            (-1, 0.05434),
            (0, 0.02352),
            (1, 0.009705),
            (2, 0.003916),
            (3, 0.001566),
        ],
    ),
    (
        Iso2631Weighting::Wj,
        &[
            (-10, 0.03099),
            (-9, 0.04897),
            (-8, 0.07703),
            (-7, 0.1199),
            (-6, 0.1821),
            (-5, 0.263),
            (-4, 0.3489),
            (-3, 0.4176),
            (-2, 0.4585),
            (-1, 0.4776),
            (0, 0.4844),
            (1, 0.4851),
            (2, 0.4832),
            (3, 0.4819),
            (4, 0.4889),
            (5, 0.5246),
            (6, 0.6251),
            (7, 0.7948),
            (8, 0.947),
            (9, 1.016),
            (10, 1.03),
            (11, 1.026),
            (12, 1.019),
            (13, 1.012),
            (14, 1.006),
            (15, 1.0),
            (16, 0.9911),
            (17, 0.972),
            (18, 0.9304),
            (19, 0.8465),
            (20, 0.7075),
            (21, 0.5338),
            (22, 0.37),
            (23, 0.2437),
            (24, 0.1565),
            (25, 0.09951),
            (26, 0.06297),
        ],
    ),
    (
        Iso2631Weighting::Wk,
        &[
            (-10, 0.03121),
            (-9, 0.04931),
            (-8, 0.07756),
            (-7, 0.1207),
            (-6, 0.1832),
            (-5, 0.2644),
            (-4, 0.3504),
            (-3, 0.4188),
            (-2, 0.4588),
            (-1, 0.4767),
            (0, 0.4825),
            (1, 0.4846),
            (2, 0.4935),
            (3, 0.5308),
            (4, 0.6335),
            (5, 0.8071),
            (6, 0.9648),
            (7, 1.039),
            (8, 1.054),
            (9, 1.037),
            (10, 0.9884),
            (11, 0.8989),
            (12, 0.7743),
            (13, 0.6373),
            (14, 0.5103),
            (15, 0.4031),
            (16, 0.316),
            (17, 0.2451),
            (18, 0.1857),
            (19, 0.1339),
            (20, 0.08873),
            (21, 0.05311),
            (22, 0.02922),
            (23, 0.01528),
            (24, 0.007795),
            (25, 0.003935),
            (26, 0.001978),
        ],
    ),
];

/// Half a unit of the 4th significant digit of `v`.
fn half_ulp4(v: f64) -> f64 {
    0.5 * 10f64.powi(v.log10().floor() as i32 - 3)
}

#[test]
fn magnitudes_match_iso_8041_annex_b() {
    let mut checked = 0;
    let mut worst = 0.0f64;
    for (w, table) in ANNEX_B {
        let filter = w.filter();
        assert!(table.len() >= 5);
        for &(n, expected) in table.iter() {
            let f_hz = 10f64.powf(n as f64 / 10.0);
            let got = filter.response_hz(f_hz).norm();
            // Agreement to the printed precision: within half a unit of the last printed digit
            // (plus 1e-12 for the rounding of the printed value itself).
            let err = (got - expected).abs();
            worst = worst.max(err / half_ulp4(expected));
            assert!(
                err <= half_ulp4(expected) + 1e-12,
                "{} at {f_hz:.5} Hz (n = {n}): {got:.6} vs table {expected}",
                w.name()
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 206);
    // Measured: the worst deviation is 0.998 of half a unit (0.499 of a unit) in the 4th
    // significant digit (Wd, n = 7: 0.4081499 against the printed 0.4081), i.e. every value rounds to
    // the printed one.
    eprintln!("worst table deviation: {worst:.3} of half a unit in the 4th significant digit");
    assert!(worst < 1.0);
}

#[test]
fn brief_values() {
    let at =
        |w: Iso2631Weighting, n: i32| w.filter().response_hz(10f64.powf(n as f64 / 10.0)).norm();
    assert!((at(Iso2631Weighting::Wk, 8) - 1.054).abs() < 5e-4);
    assert!((at(Iso2631Weighting::Wk, 14) - 0.5103).abs() < 5e-5);
    assert!((at(Iso2631Weighting::Wd, 0) - 1.011).abs() < 5e-4);
    assert!((at(Iso2631Weighting::Wd, 10) - 0.2017).abs() < 5e-5);
}

/// The same transfer function as real-coefficient polynomials N(s)/D(s), multiplied out here and
/// evaluated by Horner's rule: an evaluation path independent of the crate's factor-by-factor one.
fn polynomial_response(p: &rotorvib_objective::WeightingParameters, omega: f64) -> c64 {
    fn mul(a: &[f64], b: &[f64]) -> Vec<f64> {
        let mut c = vec![0.0; a.len() + b.len() - 1];
        for (i, x) in a.iter().enumerate() {
            for (j, y) in b.iter().enumerate() {
                c[i + j] += x * y;
            }
        }
        c
    }
    // Coefficients in ascending powers of s.
    let w = |f: f64| 2.0 * PI * f;
    let q = 1.0 / 2f64.sqrt();
    let mut num = vec![p.gain];
    let mut den = vec![1.0];
    let (w1, w2) = (w(p.f1_hz), w(p.f2_hz));
    num = mul(&num, &[0.0, 0.0, 1.0]);
    den = mul(&den, &[w1 * w1, w1 / q, 1.0]);
    num = mul(&num, &[w2 * w2]);
    den = mul(&den, &[w2 * w2, w2 / q, 1.0]);
    if p.f3_hz.is_finite() {
        num = mul(&num, &[1.0, 1.0 / w(p.f3_hz)]);
    }
    if p.f4_hz.is_finite() {
        let w4 = w(p.f4_hz);
        den = mul(&den, &[1.0, 1.0 / (p.q4 * w4), 1.0 / (w4 * w4)]);
    }
    if p.f5_hz.is_finite() {
        let (w5, w6) = (w(p.f5_hz), w(p.f6_hz));
        num = mul(&num, &[w5 * w5, w5 / p.q5, 1.0]);
        den = mul(&den, &[w6 * w6, w6 / p.q6, 1.0]);
    }
    let s = c64::new(0.0, omega);
    let horner = |c: &[f64]| {
        c.iter()
            .rev()
            .fold(c64::new(0.0, 0.0), |acc, &k| acc * s + k)
    };
    horner(&num) / horner(&den)
}

#[test]
fn complex_response_matches_multiplied_out_polynomials() {
    for w in Iso2631Weighting::ALL {
        let filter = w.filter();
        for k in -40..=30 {
            let f_hz = 10f64.powf(k as f64 / 10.0);
            let omega = 2.0 * PI * f_hz;
            let a = filter.response(omega);
            let b = polynomial_response(filter.parameters(), omega);
            assert!(
                (a - b).norm() <= 1e-9 * b.norm(),
                "{} at {f_hz} Hz: {a} vs {b}",
                w.name()
            );
            let dphi = (a.arg() - b.arg() + PI).rem_euclid(2.0 * PI) - PI;
            assert!(dphi.abs() < 1e-9, "{} phase at {f_hz} Hz", w.name());
        }
    }
}

/// Phase of a minimum-phase transfer function from its magnitude alone (Bode's gain–phase relation):
/// φ(ω₀) = (1/π) ∫ (d ln|H|/du) ln coth(|u|/2) du, u = ln(ω/ω₀).
/// The log singularity at u = 0 is removed by subtracting the slope at 0, whose integral against
/// ln coth(|u|/2) over the real line is π²/2.
fn bode_phase(filter: &FrequencyWeighting, omega0: f64) -> f64 {
    let log_mag = |u: f64| filter.magnitude(omega0 * u.exp()).ln();
    let slope = |u: f64| {
        let h = 1e-5;
        (log_mag(u + h) - log_mag(u - h)) / (2.0 * h)
    };
    let s0 = slope(0.0);
    let u_max = 30.0;
    let m = 120_000; // even, for Simpson's rule on [−u_max, u_max]
    let h = 2.0 * u_max / m as f64;
    let integrand = |u: f64| {
        if u == 0.0 {
            0.0
        } else {
            (slope(u) - s0) * (1.0 / (0.5 * u.abs()).tanh()).ln()
        }
    };
    let mut sum = integrand(-u_max) + integrand(u_max);
    for i in 1..m {
        let u = -u_max + i as f64 * h;
        sum += integrand(u) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    (sum * h / 3.0 + s0 * PI * PI / 2.0) / PI
}

#[test]
fn phase_satisfies_bode_gain_phase_relation() {
    // Every factor is minimum phase (poles and zeros in the left half plane, the high-pass double
    // zero at the origin), so the phase follows from the magnitude alone.
    let mut worst = 0.0f64;
    for w in Iso2631Weighting::ALL {
        let filter = w.filter();
        let freqs: &[f64] = if w == Iso2631Weighting::Wf {
            &[0.05, 0.1, 0.2, 0.5, 1.0]
        } else {
            &[0.5, 2.0, 6.31, 25.0, 80.0]
        };
        for &f_hz in freqs {
            let omega = 2.0 * PI * f_hz;
            let bode = bode_phase(&filter, omega);
            let direct = filter.phase_rad(omega);
            let d = (bode - direct + PI).rem_euclid(2.0 * PI) - PI;
            worst = worst.max(d.abs());
            assert!(
                d.abs() < 1e-8,
                "{} at {f_hz} Hz: Bode {bode} vs direct {direct}",
                w.name()
            );
        }
    }
    eprintln!("worst Bode-phase deviation: {worst:e} rad");
}

#[test]
fn phase_of_wd_at_its_corners_from_the_factors() {
    // At f = f₄ = 2 Hz the transition factor of Wd is (1 + j)/(j/Q₄): phase π/4 − π/2 = −π/4;
    // the band-limiting factors add −atan2 terms computed here from their definitions.
    let wd = Iso2631Weighting::Wd.filter();
    let omega = 2.0 * PI * 2.0;
    let w1 = 2.0 * PI * 0.4;
    let w2 = 2.0 * PI * 100.0;
    let q = 1.0 / 2f64.sqrt();
    let hp = PI - (omega * w1 / q).atan2(w1 * w1 - omega * omega);
    let lp = -(omega * w2 / q).atan2(w2 * w2 - omega * omega);
    let expected = hp + lp - PI / 4.0;
    let d = (wd.phase_rad(omega) - expected + PI).rem_euclid(2.0 * PI) - PI;
    assert!(d.abs() < 1e-12, "{d}");
}

#[test]
fn weighted_rms_and_total_value() {
    let omega = 2.0 * PI * 25.0;
    let wk = Iso2631Weighting::Wk.filter();
    let wd = Iso2631Weighting::Wd.filter();
    let h = |a: f64, ph: f64| {
        [Harmonic {
            omega_rad_s: omega,
            amplitude: c64::from_polar(a, ph),
        }]
    };
    // Two harmonics add in quadrature.
    let two = [
        Harmonic {
            omega_rad_s: omega,
            amplitude: c64::new(0.3, 0.4),
        },
        Harmonic {
            omega_rad_s: 2.0 * omega,
            amplitude: c64::new(0.0, 1.0),
        },
    ];
    let a = wk.weighted_rms(&two).unwrap();
    let expected = ((0.5 * wk.magnitude(omega)).powi(2) + wk.magnitude(2.0 * omega).powi(2)).sqrt()
        / 2f64.sqrt();
    assert!((a - expected).abs() < 1e-15);
    // a_v for a seated person (health: k_x = k_y = 1.4).
    let t = TriaxialWeighting::seat_surface_health()
        .total_value(&h(0.2, 0.1), &h(0.1, 2.0), &h(1.0, -1.0))
        .unwrap();
    let ax = wd.magnitude(omega) * 0.2 / 2f64.sqrt();
    let ay = wd.magnitude(omega) * 0.1 / 2f64.sqrt();
    let az = wk.magnitude(omega) / 2f64.sqrt();
    assert!((t.a_v - (1.96 * ax * ax + 1.96 * ay * ay + az * az).sqrt()).abs() < 1e-15);
}

#[test]
fn weighted_j_with_k_squared_over_two_is_a_v_squared() {
    // Three sensor axes at the seat surface; J with W = diag(k²/2) on the ISO-weighted phasors is a_v².
    let omega = 2.0 * PI * 25.0;
    let seat = TriaxialWeighting::seat_surface_health();
    let y = [
        c64::new(0.05, -0.02),
        c64::new(0.01, 0.03),
        c64::new(0.4, 0.2),
    ];
    let w = SensorWeights::diagonal_labelled(
        &seat.a_v_squared_weights(),
        &["seat.ax", "seat.ay", "seat.az"],
    )
    .unwrap();
    assert!(
        seat.a_v_squared_weights()
            .iter()
            .zip([0.98, 0.98, 0.5])
            .all(|(a, b)| (a - b).abs() < 1e-15)
    );
    let filters = seat.filters().map(Some);
    let ww = w.iso_weighted(&filters, omega).unwrap();
    let j = ww.quadratic_form(&y).unwrap();
    let one = |a: c64| {
        [Harmonic {
            omega_rad_s: omega,
            amplitude: a,
        }]
    };
    let t = seat
        .total_value(&one(y[0]), &one(y[1]), &one(y[2]))
        .unwrap();
    assert!(
        (j - t.a_v * t.a_v).abs() < 1e-15 * j.max(1e-300) * 10.0,
        "{j} vs {}",
        t.a_v * t.a_v
    );
    // An unweighted body-part output beside them: weight 1, no filter.
    let w = SensorWeights::diagonal(&[1.0, 1.0]).unwrap();
    let ww = w
        .iso_weighted(&[Some(Iso2631Weighting::Wk.filter()), None], omega)
        .unwrap();
    let d = ww.as_diagonal().unwrap();
    assert!((d[0] - Iso2631Weighting::Wk.filter().magnitude(omega).powi(2)).abs() < 1e-15);
    assert_eq!(d[1], 1.0);
    // And the index built on it reports PI of the weighted J.
    let index = PerformanceIndex::new(
        ww,
        ParameterWeights::zero(0),
        &[1.0],
        &[&[c64::new(1.0, 0.0), c64::new(1.0, 0.0)]],
    )
    .unwrap();
    assert!(index.j0() > 1.0);
}
