//! The modal state-space export: static response, harmonic equilibrium, CB recovery.

mod common;
use common::*;
use faer::prelude::Solve;
use faer::{Mat, c64};
use rotorvib_cms::*;

const DIR: [f64; 3] = [0.8, 0.0, 0.6];

fn cantilever(n: usize) -> Component {
    let mut m = beam_line(n, 1.5, [0.0; 3], DIR, [0.0, 1.0, 0.0], 1);
    clamp(&mut m, 1);
    m.masses.push(LumpedMass {
        id: 1,
        node: n as u64 + 1,
        mass_kg: 2.0,
        inertia_kg_m2: [[0.01, 0.0, 0.0], [0.0, 0.02, 0.0], [0.0, 0.0, 0.01]],
        offset_m: [0.0, 0.1, 0.0],
    });
    m.build("cant").unwrap()
}

/// G(0) = D − C A⁻¹ B by a dense LU of A.
fn static_gain(ss: &rotorvib_ss::StateSpace) -> Mat<f64> {
    let x = ss.a().partial_piv_lu().solve(ss.b());
    ss.d() - ss.c() * &x
}

/// G(jω) = C (jωI − A)⁻¹ B + D by a dense complex LU.
fn harmonic(ss: &rotorvib_ss::StateSpace, w: f64) -> Mat<c64> {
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

fn pt(grid: u64, offset: [f64; 3]) -> PointRef {
    PointRef {
        component: "cant".into(),
        grid,
        offset_m: offset,
    }
}

/// With every mode kept, the exported plant's static gain equals K⁻¹ for displacements,
/// rotations, offset points, direction vectors and relative axial motion; acceleration
/// outputs have zero static gain (their D cancels the modal sum).
#[test]
fn static_response_equals_stiffness_solve() {
    let c = cantilever(6);
    let sys = System::single(c.clone());
    let outputs = vec![
        OutputSpec::node_translation("cant", 7, 'x', Measure::Displacement).unwrap(),
        OutputSpec::node_translation("cant", 7, 'y', Measure::Displacement).unwrap(),
        OutputSpec::node_translation("cant", 7, 'z', Measure::Displacement).unwrap(),
        OutputSpec::node_rotation("cant", 4, 'y', Measure::Displacement).unwrap(),
        OutputSpec {
            name: "floor.dir".into(),
            kind: OutputKind::Translation {
                point: pt(5, [0.0, 0.3, -0.1]),
                direction: [0.2, 1.0, -0.4],
            },
            measure: Measure::Displacement,
        },
        OutputSpec {
            name: "strut.axial".into(),
            kind: OutputKind::RelativeAxial {
                a: pt(3, [0.0; 3]),
                b: pt(7, [0.1, 0.2, 0.0]),
            },
            measure: Measure::Displacement,
        },
        OutputSpec::node_translation("cant", 7, 'y', Measure::Acceleration).unwrap(),
    ];
    let inputs = vec![
        InputSpec {
            name: "tip.f".into(),
            point: pt(7, [0.0; 3]),
            load: Load::Force([0.3, 1.0, -0.2]),
        },
        InputSpec::node_moment("cant", 4, 'z').unwrap(),
        InputSpec {
            name: "arm.f".into(),
            point: pt(6, [0.0, 0.4, 0.0]),
            load: Load::Force([0.0, 0.0, 1.0]),
        },
    ];
    let mm = export_state_space(
        &sys,
        &outputs,
        &inputs,
        &ExportConfig {
            cutoff_hz: 1e12,
            damping: Damping::Uniform(0.02),
            rigid_threshold_hz: 1e-3,
            residual_vectors: false,
            error_freq_hz: Vec::new(),
        },
    )
    .unwrap();
    assert_eq!(mm.state_space.n_states(), 2 * c.n_coords());
    let g0 = static_gain(&mm.state_space);
    // Reference: the physical loads and outputs built by hand on the coordinates.
    let n = c.n_coords();
    let idx = |g: u64, comp: u8| c.coord_index(Dof::new(g, comp)).unwrap();
    let norm = |v: [f64; 3]| {
        let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        [v[0] / l, v[1] / l, v[2] / l]
    };
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    // Translation of node g at offset r along e: e·t + (r × e)·θ.
    let trans = |g: u64, r: [f64; 3], e: [f64; 3]| {
        let mut v = vec![0.0; n];
        let rxe = cross(r, e);
        for k in 0..3 {
            v[idx(g, k as u8 + 1)] += e[k];
            v[idx(g, k as u8 + 4)] += rxe[k];
        }
        v
    };
    let x = |g: u64| c.node_xyz(g).unwrap();
    let p7 = [x(7)[0] + 0.1, x(7)[1] + 0.2, x(7)[2]];
    let ax = norm([p7[0] - x(3)[0], p7[1] - x(3)[1], p7[2] - x(3)[2]]);
    let mut rot4 = vec![0.0; n];
    rot4[idx(4, 5)] = 1.0;
    let t7 = trans(7, [0.1, 0.2, 0.0], ax);
    let t3 = trans(3, [0.0; 3], ax);
    let crow: Vec<Vec<f64>> = vec![
        trans(7, [0.0; 3], [1.0, 0.0, 0.0]),
        trans(7, [0.0; 3], [0.0, 1.0, 0.0]),
        trans(7, [0.0; 3], [0.0, 0.0, 1.0]),
        rot4,
        trans(5, [0.0, 0.3, -0.1], norm([0.2, 1.0, -0.4])),
        t7.iter().zip(&t3).map(|(a, b)| a - b).collect(),
    ];
    let mut mz4 = vec![0.0; n];
    mz4[idx(4, 6)] = 1.0;
    let loads: Vec<Vec<f64>> = vec![
        trans(7, [0.0; 3], norm([0.3, 1.0, -0.2])),
        mz4,
        trans(6, [0.0, 0.4, 0.0], [0.0, 0.0, 1.0]),
    ];
    let f = Mat::from_fn(n, 3, |i, j| loads[j][i]);
    let u = c.k().partial_piv_lu().solve(&f);
    let mut worst = 0.0f64;
    for (o, row) in crow.iter().enumerate() {
        for j in 0..3 {
            let want: f64 = (0..n).map(|i| row[i] * u[(i, j)]).sum();
            let scale = (0..n).map(|i| u[(i, j)].abs()).fold(0.0, f64::max);
            let err = (g0[(o, j)] - want).abs() / scale;
            worst = worst.max(err);
            assert!(err < 1e-9, "output {o} input {j}: {} vs {want}", g0[(o, j)]);
        }
    }
    println!("static gain vs K⁻¹: worst relative error {worst:.3e}");
    for j in 0..3 {
        assert!(g0[(6, j)].abs() < 1e-9 * mm.state_space.d()[(6, j)].abs().max(1e-3));
    }
    // A is block-diagonal with [[0, 1], [−ω², −2ζω]] blocks.
    let a = mm.state_space.a();
    for i in 0..c.n_coords() {
        let w = mm.omega_rad_s[i];
        assert_eq!(a[(2 * i, 2 * i + 1)], 1.0);
        assert_eq!(a[(2 * i + 1, 2 * i)], -w * w);
        assert!((a[(2 * i + 1, 2 * i + 1)] + 0.04 * w).abs() < 1e-12 * w);
    }
}

/// Substituting the computed harmonic response into M a + C v + K d gives back the force
/// (Rayleigh damping C = αM + βK, every mode kept, every DOF an output).
#[test]
fn harmonic_response_satisfies_equilibrium() {
    let c = cantilever(3);
    let sys = System::single(c.clone());
    let mut outputs = Vec::new();
    for co in c.coords() {
        let Coord::Physical(d) = co else {
            unreachable!()
        };
        for measure in [Measure::Displacement, Measure::Acceleration] {
            let axis = ['x', 'y', 'z'][((d.component - 1) % 3) as usize];
            let spec = if d.component <= 3 {
                OutputSpec::node_translation("cant", d.grid, axis, measure)
            } else {
                OutputSpec::node_rotation("cant", d.grid, axis, measure)
            };
            outputs.push(spec.unwrap());
        }
    }
    let inputs = vec![
        InputSpec {
            name: "tip.f".into(),
            point: pt(4, [0.0; 3]),
            load: Load::Force([0.3, 1.0, -0.2]),
        },
        InputSpec::node_moment("cant", 2, 'x').unwrap(),
    ];
    let (alpha, beta) = (0.8, 2e-5);
    let mm = export_state_space(
        &sys,
        &outputs,
        &inputs,
        &ExportConfig {
            cutoff_hz: 1e12,
            damping: Damping::Rayleigh {
                alpha_per_s: alpha,
                beta_s: beta,
            },
            rigid_threshold_hz: 1e-3,
            residual_vectors: false,
            error_freq_hz: Vec::new(),
        },
    )
    .unwrap();
    let n = c.n_coords();
    let w = 2.0 * std::f64::consts::PI * 37.0;
    let g = harmonic(&mm.state_space, w);
    let jw = c64::new(0.0, w);
    for j in 0..2 {
        let d: Vec<c64> = (0..n).map(|i| g[(2 * i, j)]).collect();
        let a: Vec<c64> = (0..n).map(|i| g[(2 * i + 1, j)]).collect();
        let v: Vec<c64> = d.iter().map(|x| jw * x).collect();
        // Acceleration output equals (jω)² d: the D term is consistent.
        for i in 0..n {
            assert!((a[i] - jw * jw * d[i]).norm() <= 1e-8 * (a[i].norm() + 1e-12));
        }
        let mut res_max = 0.0f64;
        let mut f_max = 0.0f64;
        for r in 0..n {
            let mut s = c64::new(0.0, 0.0);
            for k in 0..n {
                let (mk, kk) = (c.m()[(r, k)], c.k()[(r, k)]);
                s += a[k] * mk + v[k] * (alpha * mk + beta * kk) + d[k] * kk;
            }
            let fr = if j == 0 {
                let e = [0.3, 1.0, -0.2];
                let l = (0.09f64 + 1.0 + 0.04).sqrt();
                match c.coords()[r] {
                    Coord::Physical(dd) if dd.grid == 4 && dd.component <= 3 => {
                        e[dd.component as usize - 1] / l
                    }
                    _ => 0.0,
                }
            } else {
                match c.coords()[r] {
                    Coord::Physical(dd) if dd.grid == 2 && dd.component == 4 => 1.0,
                    _ => 0.0,
                }
            };
            res_max = res_max.max((s - fr).norm());
            f_max = f_max.max(fr.abs());
        }
        println!(
            "harmonic equilibrium residual (input {j}): {:.3e}",
            res_max / f_max
        );
        assert!(res_max < 1e-8 * f_max);
    }
}

/// A clamped beam reduced by Craig–Bampton to its tip (all modes): the static response of an
/// interior point recovered through the transformation equals the full model's; with two
/// modes and a residual vector at that point, its static response to its own load is exact.
#[test]
fn recovery_through_craig_bampton_is_exact() {
    let c = cantilever(8);
    let full = System::single(c.clone());
    let out = vec![
        OutputSpec::node_translation("cant", 5, 'y', Measure::Displacement).unwrap(),
        OutputSpec::node_translation("cant", 9, 'z', Measure::Displacement).unwrap(),
    ];
    let inp = vec![
        InputSpec::node_force("cant", 5, 'y').unwrap(),
        InputSpec::node_force("cant", 9, 'z').unwrap(),
    ];
    let ecfg = ExportConfig {
        cutoff_hz: 1e12,
        damping: Damping::Uniform(0.01),
        rigid_threshold_hz: 1e-3,
        residual_vectors: false,
        error_freq_hz: Vec::new(),
    };
    let g_full = static_gain(
        &export_state_space(&full, &out, &inp, &ecfg)
            .unwrap()
            .state_space,
    );
    let b = parse_boundary("9 123456").unwrap();
    let ni = c.n_coords() - 6;
    for (modes, resid) in [(ni, vec![]), (2, vec![Dof::new(5, 2)])] {
        let cb = craig_bampton(
            &c,
            &CbConfig {
                boundary: b.clone(),
                modes: ModeSelection::Count(modes),
                residual_dofs: resid.clone(),
                rigid_threshold_hz: 1e-3,
            },
        )
        .unwrap();
        let red = System::single(cb.reduced);
        let g = static_gain(
            &export_state_space(&red, &out, &inp, &ecfg)
                .unwrap()
                .state_space,
        );
        let pairs: Vec<(usize, usize)> = if resid.is_empty() {
            vec![(0, 0), (0, 1), (1, 0), (1, 1)]
        } else {
            // The interior point under its own load, and everything at the boundary.
            vec![(0, 0), (1, 1)]
        };
        for (o, j) in pairs {
            let scale = g_full[(0, j)].abs().max(g_full[(1, j)].abs());
            let err = (g[(o, j)] - g_full[(o, j)]).abs() / scale;
            println!("cb recovery modes={modes} ({o},{j}): rel err {err:.3e}");
            assert!(err < 1e-9, "modes={modes} ({o},{j}) {err:e}");
        }
    }
}

/// A free structure keeps its six rigid-body modes as exact zero-frequency blocks.
#[test]
fn free_free_export_keeps_rigid_modes() {
    let m = beam_line(4, 1.0, [0.0; 3], DIR, [0.0, 1.0, 0.0], 1);
    let sys = System::single(m.build("cant").unwrap());
    let mm = export_state_space(
        &sys,
        &[OutputSpec::node_translation("cant", 5, 'z', Measure::Acceleration).unwrap()],
        &[InputSpec::node_force("cant", 1, 'z').unwrap()],
        &ExportConfig {
            cutoff_hz: 500.0,
            damping: Damping::Uniform(0.02),
            rigid_threshold_hz: 1e-2,
            residual_vectors: false,
            error_freq_hz: Vec::new(),
        },
    )
    .unwrap();
    assert_eq!(mm.rigid.iter().filter(|r| **r).count(), 6);
    let a = mm.state_space.a();
    for i in 0..6 {
        assert_eq!(a[(2 * i + 1, 2 * i)], 0.0);
        assert_eq!(a[(2 * i + 1, 2 * i + 1)], 0.0);
    }
    assert!(mm.omega_rad_s[6] > 0.0);
    assert!(mm.modes.freq_hz[mm.omega_rad_s.len()] > 500.0);
    // The acceleration feedthrough of a free body at high frequency is its mass-line:
    // D = Σ cφ φᵀ b over the kept modes, not zero.
    assert!(mm.state_space.d()[(0, 0)].abs() > 0.0);
}

#[test]
fn channel_errors() {
    // Node 2 of a rod has no rotations (neither stiffness nor mass).
    let mut m = Model {
        nodes: vec![Node::new(1, [0.0; 3]), Node::new(2, [1.0, 0.0, 0.0])],
        ..Model::default()
    };
    m.rods.push(Rod {
        id: 1,
        a: 1,
        b: 2,
        stiffness: RodStiffness::Spring { k_n_m: 1e3 },
        mass: RodMass::Lumped { mass_kg: 2.0 },
    });
    let sys = System::single(m.build("cant").unwrap());
    let ecfg = ExportConfig {
        cutoff_hz: 100.0,
        damping: Damping::Uniform(0.02),
        rigid_threshold_hz: 1e-2,
        residual_vectors: false,
        error_freq_hz: Vec::new(),
    };
    let inp = [InputSpec::node_force("cant", 1, 'x').unwrap()];
    let e = export_state_space(
        &sys,
        &[OutputSpec::node_rotation("cant", 2, 'z', Measure::Displacement).unwrap()],
        &inp,
        &ecfg,
    )
    .unwrap_err();
    assert!(matches!(e, CmsError::UndefinedMotion { .. }), "{e}");
    let out = [OutputSpec::node_translation("cant", 2, 'x', Measure::Displacement).unwrap()];
    let e = export_state_space(
        &sys,
        &out,
        &inp,
        &ExportConfig {
            damping: Damping::PerMode(vec![0.01]),
            ..ecfg.clone()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("1 damping ratios given for"), "{e}");
    assert!(OutputSpec::node_translation("cant", 2, 'q', Measure::Displacement).is_err());
    let mm = export_state_space(&sys, &out, &inp, &ecfg).unwrap();
    // A free rod: rigid translations plus one axial mode, ω² = k (1/m1 + 1/m2), 1 kg per end.
    let w = mm.omega_rad_s.iter().cloned().fold(0.0, f64::max);
    assert!(rel(w, (2e3f64).sqrt()) < 1e-12);
    assert_eq!(mm.state_space.outputs()[0].name, "node2.dx");
    assert_eq!(
        mm.state_space.outputs()[0].quantity,
        rotorvib_ss::Quantity::Displacement
    );
}
