//! Modal truncation with residual vectors, and discrete dampers, in the state-space export.

mod common;
use common::*;
use faer::prelude::Solve;
use faer::{Mat, c64};
use rotorvib_cms::*;
use rotorvib_ss::{FrequencyResponse, FrfOptions, FrfPath, StateSpace};
use std::f64::consts::PI;

/// G(jω) = C (jωI − A)⁻¹ B + D by a dense complex LU.
fn harmonic(ss: &StateSpace, w: f64) -> Mat<c64> {
    let n = ss.n_states();
    let a = Mat::from_fn(n, n, |i, j| {
        c64::new(0.0, if i == j { w } else { 0.0 }) - c64::new(ss.a()[(i, j)], 0.0)
    });
    let b = Mat::from_fn(n, ss.n_inputs(), |i, j| c64::new(ss.b()[(i, j)], 0.0));
    let x = a.partial_piv_lu().solve(&b);
    let c = Mat::from_fn(ss.n_outputs(), n, |i, j| c64::new(ss.c()[(i, j)], 0.0));
    let d = Mat::from_fn(ss.n_outputs(), ss.n_inputs(), |i, j| {
        c64::new(ss.d()[(i, j)], 0.0)
    });
    c * x + d
}

/// The undamped full model by a dense solve on every coordinate: `−ω² · row (K − ω²M)⁻¹ g`
/// for acceleration rows, `row (K − ω²M)⁻¹ g` for displacement rows.
fn full_undamped(sys: &System, out: &[(u64, u8, bool)], inp: &[(u64, u8)], w: f64) -> Mat<f64> {
    let z = sys.k() - sys.m() * faer::Scale(w * w);
    let n = sys.n_coords();
    let g = Mat::from_fn(n, inp.len(), |a, j| {
        sys.recovery_row("beam", Dof::new(inp[j].0, inp[j].1))
            .unwrap()[a]
    });
    let x = z.partial_piv_lu().solve(&g);
    Mat::from_fn(out.len(), inp.len(), |o, j| {
        let r = sys
            .recovery_row("beam", Dof::new(out[o].0, out[o].1))
            .unwrap();
        let v: f64 = (0..n).map(|a| r[a] * x[(a, j)]).sum();
        if out[o].2 { -w * w * v } else { v }
    })
}

fn rel_err(a: &Mat<c64>, b: &Mat<f64>) -> f64 {
    let mut num = 0.0f64;
    let mut den = 0.0f64;
    for i in 0..b.nrows() {
        for j in 0..b.ncols() {
            num += (a[(i, j)] - c64::new(b[(i, j)], 0.0)).norm_sqr();
            den += b[(i, j)] * b[(i, j)];
        }
    }
    (num / den).sqrt()
}

/// A beam of 24 elements along x, bending in x–z only (the other DOFs fixed), clamped at node
/// 1 or free-free; forces at the tip and at a quarter point, acceleration and displacement
/// outputs there.
fn beam(clamped: bool) -> System {
    let mut m = beam_line(24, 2.0, [0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 1);
    restrict_to(&mut m, "35");
    if clamped {
        clamp(&mut m, 1);
    }
    System::single(m.build("beam").unwrap())
}

fn export(sys: &System, cutoff_hz: f64, residual: bool, f_hz: f64) -> ModalModel {
    let outputs = vec![
        OutputSpec::node_translation("beam", 25, 'z', Measure::Acceleration).unwrap(),
        OutputSpec::node_translation("beam", 7, 'z', Measure::Acceleration).unwrap(),
        OutputSpec::node_translation("beam", 25, 'z', Measure::Displacement).unwrap(),
        OutputSpec::node_translation("beam", 13, 'z', Measure::Displacement).unwrap(),
    ];
    let inputs = vec![
        InputSpec::node_force("beam", 25, 'z').unwrap(),
        InputSpec::node_force("beam", 7, 'z').unwrap(),
    ];
    let cfg = ExportConfig {
        cutoff_hz,
        damping: Damping::Uniform(0.0),
        rigid_threshold_hz: 1e-2,
        residual_vectors: residual,
        error_freq_hz: vec![f_hz],
    };
    export_state_space(sys, &outputs, &inputs, &cfg).unwrap()
}

const OUT: [(u64, u8, bool); 4] = [(25, 3, true), (7, 3, true), (25, 3, false), (13, 3, false)];
const INP: [(u64, u8); 2] = [(25, 3), (7, 3)];

/// Residual vectors at the inputs cut the error at the evaluation frequency by orders of
/// magnitude against plain truncation, on a clamped and on a free-free beam (inertia relief),
/// measured against an independent dense solve of the full model; the reported error is that
/// same number; the plant stays a state space with a finite D (acceleration outputs proper).
#[test]
fn residual_vectors_cut_the_truncation_error_by_orders_of_magnitude() {
    for clamped in [true, false] {
        let sys = beam(clamped);
        let modes = sys
            .modes(&ModesConfig {
                rigid_threshold_hz: 1e-2,
            })
            .unwrap();
        let elastic: Vec<f64> = (0..modes.len())
            .filter(|&i| !modes.rigid[i])
            .map(|i| modes.freq_hz[i])
            .collect();
        // Keep three elastic modes; evaluate between the second and the third.
        let cutoff = 0.5 * (elastic[2] + elastic[3]);
        let f = 0.5 * (elastic[1] + elastic[2]);
        let w = 2.0 * PI * f;
        let full = full_undamped(&sys, &OUT, &INP, w);
        let plain = export(&sys, cutoff, false, f);
        let resv = export(&sys, cutoff, true, f);
        assert_eq!(plain.n_residual, 0);
        assert_eq!(resv.n_residual, 2, "one pseudo-mode per independent input");
        assert_eq!(
            resv.state_space.n_states(),
            plain.state_space.n_states() + 4
        );
        // Pseudo-modes lie above the cutoff.
        for wr in &resv.omega_rad_s[resv.omega_rad_s.len() - 2..] {
            assert!(*wr > 2.0 * PI * cutoff, "{wr}");
        }
        let e_plain = rel_err(&harmonic(&plain.state_space, w), &full);
        let e_resv = rel_err(&harmonic(&resv.state_space, w), &full);
        assert!(e_plain > 1e-3, "clamped {clamped}: plain {e_plain}");
        assert!(
            e_resv < 1e-2 * e_plain,
            "clamped {clamped}: {e_resv} vs plain {e_plain}"
        );
        for (mm, e) in [(&plain, e_plain), (&resv, e_resv)] {
            let r = &mm.truncation_error[0];
            assert!((r.freq_hz - f).abs() < 1e-12 * f);
            assert!(
                (r.rel_error - e).abs() <= 1e-6 * e + 1e-12,
                "{} vs {e}",
                r.rel_error
            );
        }
        let d = resv.state_space.d();
        assert!((0..4).all(|o| (0..2).all(|j| d[(o, j)].is_finite())));
        // Displacement rows have no feedthrough: the residual flexibility is carried by states.
        assert!((2..4).all(|o| (0..2).all(|j| d[(o, j)] == 0.0)));
    }
}

/// On the clamped beam the static displacement response with residual vectors equals the
/// stiffness solve `row K⁻¹ g` (the residual shapes carry exactly the truncated flexibility),
/// while plain truncation misses part of it.
#[test]
fn residual_vectors_make_the_static_response_exact() {
    let sys = beam(true);
    let f_low = 1e-3;
    let full = full_undamped(&sys, &OUT, &INP, 0.0);
    let resv = export(&sys, 20.0, true, f_low);
    let plain = export(&sys, 20.0, false, f_low);
    let ss = &resv.state_space;
    let x = ss.a().partial_piv_lu().solve(ss.b());
    let g0 = ss.d() - ss.c() * &x;
    let xp = plain
        .state_space
        .a()
        .partial_piv_lu()
        .solve(plain.state_space.b());
    let g0p = plain.state_space.d() - plain.state_space.c() * &xp;
    for o in 2..4 {
        for j in 0..2 {
            let want = full[(o, j)];
            assert!(
                (g0[(o, j)] - want).abs() <= 1e-9 * want.abs(),
                "{o},{j}: {} vs {want}",
                g0[(o, j)]
            );
        }
    }
    assert!((g0p[(2, 0)] - full[(2, 0)]).abs() > 1e-4 * full[(2, 0)].abs());
}

/// Two masses in x on coincident nodes, m₁ = 2 kg grounded by k₁ = 2e4 N/m, m₂ = 1 kg tied to
/// m₁ by k₂ = 1e4 N/m and a dashpot c = 30 N·s/m (y and z stiff, rotations free of stiffness
/// and mass, so removed). With no modal damping the plant equals the closed form
/// `H = (K + jωC − ω²M)⁻¹`: `H₂₁ = (k₂ + jωc)/det`, `H₁₁ = (k₂ − ω²m₂ + jωc)/det`; it is not
/// block-diagonal, and the frequency response takes a non-modal kernel.
#[test]
fn a_dashpot_between_two_masses_matches_the_closed_form() {
    let (m1, m2, k1, k2, c) = (2.0, 1.0, 2e4, 1e4, 30.0);
    let mut model = Model {
        nodes: vec![Node::new(1, [0.0; 3]), Node::new(2, [0.0; 3])],
        ..Model::default()
    };
    model.bushings.push(Bushing::diagonal(
        1,
        1,
        None,
        [k1, 1e7, 1e7, 0.0, 0.0, 0.0],
        BushingLocation::NodeA,
    ));
    model.bushings.push(Bushing::diagonal(
        2,
        1,
        Some(2),
        [k2, 1e7, 1e7, 0.0, 0.0, 0.0],
        BushingLocation::NodeA,
    ));
    let mut cm = [[0.0; 6]; 6];
    cm[0][0] = c;
    model.dampers.push(Damper {
        id: 1,
        a: 1,
        b: Some(2),
        kind: DamperKind::Bushing {
            damping: Box::new(cm),
            location: BushingLocation::NodeA,
        },
    });
    model.masses.push(LumpedMass::point(1, 1, m1));
    model.masses.push(LumpedMass::point(2, 2, m2));
    let sys = System::single(model.build("pair").unwrap());
    let outputs = vec![
        OutputSpec::node_translation("pair", 1, 'x', Measure::Displacement).unwrap(),
        OutputSpec::node_translation("pair", 2, 'x', Measure::Displacement).unwrap(),
        OutputSpec::node_translation("pair", 2, 'x', Measure::Acceleration).unwrap(),
    ];
    let inputs = vec![InputSpec::node_force("pair", 1, 'x').unwrap()];
    let cfg = ExportConfig {
        cutoff_hz: 1e6,
        damping: Damping::Uniform(0.0),
        rigid_threshold_hz: 1e-3,
        residual_vectors: false,
        error_freq_hz: vec![15.0],
    };
    let mm = export_state_space(&sys, &outputs, &inputs, &cfg).unwrap();
    let cmat = mm
        .damping_matrix
        .as_ref()
        .expect("a damper gives a damping matrix");
    // Φᵀ C Φ couples the two x modes.
    let off = (0..cmat.nrows())
        .flat_map(|i| {
            (0..cmat.ncols())
                .filter(move |&j| j != i)
                .map(move |j| (i, j))
        })
        .map(|(i, j)| cmat[(i, j)].abs())
        .fold(0.0, f64::max);
    assert!(off > 1.0, "{off}");
    // Every mode kept: the full model's error is rounding.
    assert!(mm.truncation_error[0].rel_error < 1e-10);
    let frf = FrequencyResponse::prepare(&mm.state_space, &FrfOptions::auto()).unwrap();
    assert_ne!(frf.path(), FrfPath::Modal);
    for f in [1.0, 11.25, 16.0, 22.5, 40.0] {
        let w = 2.0 * PI * f;
        let j = c64::new(0.0, w);
        let z11 = c64::new(k1 + k2 - w * w * m1, 0.0) + j * c;
        let z22 = c64::new(k2 - w * w * m2, 0.0) + j * c;
        let z12 = c64::new(-k2, 0.0) - j * c;
        let det = z11 * z22 - z12 * z12;
        let want = [z22 / det, -z12 / det, -z12 / det * (-w * w)];
        let got = frf.eval(w).unwrap();
        let direct = harmonic(&mm.state_space, w);
        for o in 0..3 {
            let e = (got[(o, 0)] - want[o]).norm() / want[o].norm();
            assert!(e < 1e-9, "f {f} output {o}: {} vs {}", got[(o, 0)], want[o]);
            let e2 = (direct[(o, 0)] - want[o]).norm() / want[o].norm();
            assert!(e2 < 1e-9, "f {f} output {o}: {e2}");
        }
    }
}

/// A damper alone on a DOF with neither stiffness nor mass is refused, and an axial damper
/// needs two distinct nodes.
#[test]
fn damper_errors_name_the_element() {
    let mut model = Model {
        nodes: vec![Node::new(1, [0.0; 3]), Node::new(2, [1.0, 0.0, 0.0])],
        ..Model::default()
    };
    model.bushings.push(Bushing::diagonal(
        1,
        1,
        None,
        [1e4, 1e4, 1e4, 0.0, 0.0, 0.0],
        BushingLocation::NodeA,
    ));
    model.masses.push(LumpedMass::point(1, 1, 1.0));
    model.dampers.push(Damper {
        id: 7,
        a: 1,
        b: None,
        kind: DamperKind::Axial { c_n_s_m: 3.0 },
    });
    let e = model.build("x").unwrap_err().to_string();
    assert!(e.contains("damper 7") && e.contains("two nodes"), "{e}");
    model.dampers[0].b = Some(2);
    // Node 2 has no stiffness or mass: its x DOF would carry the damper only.
    let e = model.build("x").unwrap_err().to_string();
    assert!(e.contains("dof 2.1") && e.contains("damping"), "{e}");
}
