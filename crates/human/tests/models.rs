//! Physics of the seated human models: static apparent mass, natural frequencies against an
//! independent eigensolution, transmissibility against the paper's eq. 20, cushions.

use faer::linalg::solvers::Solve;
use faer::{Mat, Side, c64};
use rotorvib_devices::{Device, DeviceError};
use rotorvib_human::*;
use std::f64::consts::PI;

fn cx(re: f64, im: f64) -> c64 {
    c64::new(re, im)
}

/// The paper's eq. 20 matrices, written out from Table 1 (not from the network).
fn paper_matrices() -> (Mat<f64>, Mat<f64>, Mat<f64>) {
    let (m1, m2, m3, m4) = (36.00, 5.50, 15.00, 4.17);
    let (c1, c2, c3, c4, c31) = (2475.00, 330.00, 909.09, 200.00, 250.00);
    let (k1, k2, k3, k4, k31) = (49341.60, 20000.00, 192000.00, 10000.00, 134400.00);
    let m = Mat::from_fn(4, 4, |i, j| if i == j { [m1, m2, m3, m4][i] } else { 0.0 });
    let c = faer::mat![
        [c1 + c2 + c31, -c2, -c31, 0.0],
        [-c2, c2 + c3, -c3, 0.0],
        [-c31, -c3, c31 + c3 + c4, -c4],
        [0.0, 0.0, -c4, c4],
    ];
    let k = faer::mat![
        [k1 + k2 + k31, -k2, -k31, 0.0],
        [-k2, k2 + k3, -k3, 0.0],
        [-k31, -k3, k31 + k3 + k4, -k4],
        [0.0, 0.0, -k4, k4],
    ];
    (m, c, k)
}

#[test]
fn wan_schimmels_static_apparent_mass_is_its_total_mass() {
    let pilot = SeatedOccupant::new(&wan_schimmels(), None).unwrap();
    let total = 36.00 + 5.50 + 15.00 + 4.17;
    assert_eq!(pilot.role(), rotorvib_devices::Role::Fixture);
    // Re AM(ω) = M + a ω² + O(ω⁴): Richardson extrapolation from ω and 2ω. (Much lower ω loses
    // digits: K ∝ ω² is the small difference of O(k₁) terms.)
    let am = apparent_mass(&pilot, &[0.05, 0.1]).unwrap();
    let limit = (4.0 * am[0].re - am[1].re) / 3.0;
    assert!(
        (limit - total).abs() < 1e-8 * total,
        "extrapolated {limit} vs {total}"
    );
    assert!((am[0].re - total).abs() < 1e-4 * total && am[0].im.abs() < 1e-2 * total);
    assert!((pilot.added_mass_kg() - total).abs() < 1e-12);
    let br = SeatedOccupant::new(&boileau_rakheja(), None).unwrap();
    let am = apparent_mass(&br, &[0.05, 0.1]).unwrap();
    assert!(((4.0 * am[0].re - am[1].re) / 3.0 - 55.2).abs() < 1e-8 * 55.2);
}

#[test]
fn wan_schimmels_natural_frequencies_match_an_independent_eigensolution() {
    // Fixed base (seat blocked): K φ = ω² M φ via M = LLᵀ, L⁻¹KL⁻ᵀ, self-adjoint eigen.
    let (m, _, k) = paper_matrices();
    let l = m.llt(Side::Lower).unwrap().L().to_owned();
    // L⁻¹ by forward substitution, then C = L⁻¹ K L⁻ᵀ.
    let mut li = Mat::<f64>::zeros(4, 4);
    for col in 0..4 {
        for i in 0..4 {
            let rhs = if i == col { 1.0 } else { 0.0 };
            let s: f64 = (0..i).map(|j| l[(i, j)] * li[(j, col)]).sum();
            li[(i, col)] = (rhs - s) / l[(i, i)];
        }
    }
    let a = &li * &k * li.transpose();
    let eig = a.self_adjoint_eigenvalues(Side::Lower).unwrap();
    let mut expected: Vec<f64> = eig.iter().map(|l| l.sqrt()).collect();
    expected.sort_by(|a, b| a.partial_cmp(b).unwrap());

    // Network: the undamped occupant's seat stiffness K(ω) has a pole at each fixed-base natural
    // frequency. Find sign changes of 1/K(ω) on a grid, keep those where |K| blows up, bisect.
    let mut pilot = SeatedOccupant::new(&wan_schimmels(), None).unwrap();
    for c in [
        "c1_n_s_per_m",
        "c2_n_s_per_m",
        "c3_n_s_per_m",
        "c4_n_s_per_m",
        "c31_n_s_per_m",
    ] {
        pilot.set_parameter(c, 0.0).unwrap();
    }
    let inv_k = |w: f64| -> Option<f64> {
        match pilot.dynamic_stiffness(w) {
            Ok(k) => Some(1.0 / k[(0, 0)].re),
            Err(DeviceError::SingularInternal { .. }) => Some(0.0),
            Err(e) => panic!("{e}"),
        }
    };
    let mut found = Vec::new();
    // Fine grid to 100 Hz: the 36.7 Hz mode has a seat-force zero only 0.006 rad/s below it
    // (it barely moves the seat), and a coarser grid steps over the pole–zero pair.
    let grid: Vec<f64> = (1..=250_000)
        .map(|i| 2.0 * PI * 0.0004 * i as f64)
        .collect();
    for pair in grid.windows(2) {
        let (a, b) = (inv_k(pair[0]).unwrap(), inv_k(pair[1]).unwrap());
        if a.signum() == b.signum() {
            continue;
        }
        let (mut lo, mut hi, mut flo) = (pair[0], pair[1], a);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            let fm = inv_k(mid).unwrap();
            if fm == 0.0 {
                lo = mid;
                hi = mid;
                break;
            }
            if fm.signum() == flo.signum() {
                lo = mid;
                flo = fm;
            } else {
                hi = mid;
            }
            if hi - lo < 1e-13 * hi {
                break;
            }
        }
        let w = 0.5 * (lo + hi);
        // A pole (1/K → 0 at the crossing), not a zero of K (1/K → ∞: an antiresonance of the
        // seat force).
        let at = inv_k(w).unwrap().abs();
        if at < 1e-6 * a.abs().min(b.abs()) {
            found.push(w);
        }
    }
    assert_eq!(
        found.len(),
        4,
        "poles found: {found:?}, eigen: {expected:?}"
    );
    for (f, e) in found.iter().zip(&expected) {
        assert!(
            (f - e).abs() < 1e-8 * e,
            "network pole {f} rad/s vs eigenvalue {e} rad/s"
        );
    }
    println!(
        "Wan–Schimmels fixed-base natural frequencies (Hz): {:?}",
        expected.iter().map(|w| w / (2.0 * PI)).collect::<Vec<_>>()
    );
}

#[test]
fn wan_schimmels_transmissibility_matches_the_papers_eq_20() {
    let pilot = SeatedOccupant::new(&wan_schimmels(), None).unwrap();
    let (m, c, k) = paper_matrices();
    let (k1, c1) = (49341.60, 2475.00);
    let grid: Vec<f64> = [0.5, 2.0, 4.5, 8.0, 25.0, 60.0]
        .iter()
        .map(|f| 2.0 * PI * f)
        .collect();
    let curves = all_transmissibilities(&pilot, &grid).unwrap();
    assert_eq!(
        curves.iter().map(|c| c.0.as_str()).collect::<Vec<_>>(),
        ["pelvis", "viscera", "chest", "head"]
    );
    for (iw, &w) in grid.iter().enumerate() {
        let d = Mat::from_fn(4, 4, |i, j| {
            cx(k[(i, j)] - w * w * m[(i, j)], w * c[(i, j)])
        });
        let mut fb = Mat::<c64>::zeros(4, 1);
        fb[(0, 0)] = cx(k1, w * c1); // z0 = 1
        let z = d.partial_piv_lu().solve(&fb);
        for p in 0..4 {
            let t = curves[p].1[iw];
            assert!(
                (t - z[(p, 0)]).norm() < 1e-11 * z[(p, 0)].norm().max(1e-3),
                "{} at {w}: {t} vs {}",
                curves[p].0,
                z[(p, 0)]
            );
        }
    }
    let head = seat_to_head(&pilot, &grid).unwrap();
    assert_eq!(head, curves[3].1);
}

fn peak_hz(dev: &dyn Device) -> f64 {
    let grid: Vec<f64> = (1..=2000).map(|i| 2.0 * PI * 0.01 * i as f64).collect();
    let am = apparent_mass(dev, &grid).unwrap();
    let (i, _) = am
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.norm().partial_cmp(&b.1.norm()).unwrap())
        .unwrap();
    grid[i] / (2.0 * PI)
}

#[test]
fn both_models_put_the_apparent_mass_resonance_where_seated_humans_have_it() {
    // Seated subjects' vertical apparent mass peaks at about 4–6 Hz (ISO 5982, Boileau & Rakheja).
    let ws = SeatedOccupant::new(&wan_schimmels(), None).unwrap();
    let br = SeatedOccupant::new(&boileau_rakheja(), None).unwrap();
    let (fw, fb) = (peak_hz(&ws), peak_hz(&br));
    println!("apparent-mass peak: Wan–Schimmels {fw:.2} Hz, Boileau–Rakheja {fb:.2} Hz");
    assert!((3.0..7.0).contains(&fw), "Wan–Schimmels peak at {fw} Hz");
    assert!((3.0..7.0).contains(&fb), "Boileau–Rakheja peak at {fb} Hz");
}

#[test]
fn cushion_adds_its_mass_and_a_rigid_cushion_changes_nothing() {
    let model = wan_schimmels();
    let bare = SeatedOccupant::new(&model, None).unwrap();
    let soft = SeatedOccupant::new(
        &model,
        Some(CushionConfig {
            stiffness_n_per_m: 8.0e4,
            damping_n_s_per_m: 600.0,
            top_mass_kg: 1.5,
        }),
    )
    .unwrap();
    assert_eq!(soft.internal_outputs()[0], "cushion_top");
    let am = apparent_mass(&soft, &[0.05, 0.1]).unwrap();
    assert!(((4.0 * am[0].re - am[1].re) / 3.0 - (model.total_mass_kg() + 1.5)).abs() < 1e-7);
    let rigid = SeatedOccupant::new(
        &model,
        Some(CushionConfig {
            stiffness_n_per_m: 1.0e13,
            damping_n_s_per_m: 0.0,
            top_mass_kg: 0.0,
        }),
    )
    .unwrap();
    let grid = [2.0 * PI * 3.0, 2.0 * PI * 12.0];
    let a = seat_to_head(&bare, &grid).unwrap();
    let b = seat_to_head(&rigid, &grid).unwrap();
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).norm() < 1e-6 * x.norm());
    }
    // A soft cushion isolates the head above its own resonance.
    let hi = [2.0 * PI * 20.0];
    assert!(
        seat_to_head(&soft, &hi).unwrap()[0].norm() < seat_to_head(&bare, &hi).unwrap()[0].norm()
    );
    assert!(
        soft.parameters()
            .iter()
            .any(|p| p.name == "cushion_stiffness_n_per_m" && p.tunable)
    );
    assert!(bare.parameters().iter().all(|p| !p.tunable));
}

#[test]
fn curve_errors_are_typed() {
    let pilot = SeatedOccupant::new(&wan_schimmels(), None).unwrap();
    assert!(matches!(
        transmissibility(&pilot, "knee", &[1.0]),
        Err(HumanError::UnknownOutput { .. })
    ));
    assert!(matches!(
        apparent_mass(&pilot, &[0.0]),
        Err(HumanError::BadFrequency { .. })
    ));
    let msa = rotorvib_devices::Msa::new(rotorvib_devices::MsaConfig {
        beater_mass_kg: 1.0,
        spring: rotorvib_devices::SpringProps::elastic(1.0),
        axis: rotorvib_devices::TerminalAxis::Z,
    })
    .unwrap();
    assert!(matches!(
        apparent_mass(&msa, &[1.0]),
        Err(HumanError::NotSingleTerminal { n_terminals: 2 })
    ));
    let e = SeatedOccupant::new(
        &wan_schimmels(),
        Some(CushionConfig {
            stiffness_n_per_m: -1.0,
            damping_n_s_per_m: 0.0,
            top_mass_kg: 0.0,
        }),
    )
    .unwrap_err();
    assert!(e.to_string().contains("cushion_stiffness_n_per_m"));
}
