//! Craig–Bampton: exactness with all modes, upper bounds, rigid-body mass, residual vectors,
//! errors.

mod common;
use common::*;
use faer::Mat;
use faer::prelude::Solve;
use rotorvib_cms::*;

/// A free 3D component: a 10-element beam along an inclined axis, an offset mass on a rigid
/// link, a branch on an offset bushing with a lumped mass with inertia.
fn component() -> Component {
    let dir = [0.6, 0.0, 0.8];
    let mut m = beam_line(10, 2.0, [0.0; 3], dir, [0.0, 1.0, 0.0], 1);
    m.nodes.push(Node::new(50, [0.7, 0.3, 0.9]));
    m.nodes.push(Node::new(51, [1.0, -0.4, 1.2]));
    m.rbe2.push(Rbe2 {
        id: 1,
        independent: 4,
        dependent: vec![50],
        components: ComponentSet::ALL,
    });
    m.masses.push(LumpedMass::point(1, 50, 3.0));
    m.bushings.push(Bushing::diagonal(
        1,
        8,
        Some(51),
        [2e6, 3e6, 1e6, 2e4, 1e4, 3e4],
        BushingLocation::Midpoint,
    ));
    m.masses.push(LumpedMass {
        id: 2,
        node: 51,
        mass_kg: 4.0,
        inertia_kg_m2: [[0.1, 0.0, 0.0], [0.0, 0.2, 0.0], [0.0, 0.0, 0.15]],
        offset_m: [0.05, 0.0, -0.02],
    });
    m.build("frame").unwrap()
}

fn cfg(boundary: Vec<Dof>, modes: ModeSelection) -> CbConfig {
    CbConfig {
        boundary,
        modes,
        residual_dofs: vec![],
        rigid_threshold_hz: 1e-2,
    }
}

fn boundary() -> Vec<Dof> {
    parse_boundary("1 123456\n11 123\n").unwrap()
}

#[test]
fn all_modes_reproduce_the_full_model() {
    let c = component();
    let full = normal_modes(
        &c,
        &ModesConfig {
            rigid_threshold_hz: 1e-2,
        },
    )
    .unwrap();
    assert_eq!(full.n_rigid(), 6);
    let ni = c.n_coords() - 9;
    let cb = craig_bampton(&c, &cfg(boundary(), ModeSelection::Count(ni))).unwrap();
    assert_eq!(cb.n_modes, ni);
    let red = normal_modes(
        &cb.reduced,
        &ModesConfig {
            rigid_threshold_hz: 1e-2,
        },
    )
    .unwrap();
    assert_eq!(red.n_rigid(), 6);
    for i in 0..6 {
        assert!(red.rigid_fit[i].unwrap() < 1e-6, "{:?}", red.rigid_fit[i]);
    }
    assert_eq!(red.len(), full.len());
    let lmax = full.lambda.last().copied().unwrap();
    let n = c.n_coords() as f64;
    let mut worst = 0.0f64;
    for i in 6..full.len() {
        let tol = 1e-8f64.max(10.0 * n * f64::EPSILON * lmax / full.lambda[i]);
        let err = rel(red.lambda[i], full.lambda[i]);
        worst = worst.max(err / tol);
        assert!(err < tol, "mode {i}: {err:.3e} > {tol:.3e}");
    }
    println!("all-modes CB: worst error/tolerance = {worst:.3e}");
    assert!(cb.check.rigid_mass_rel_error.unwrap() < 1e-12);
    assert!(cb.check.reduced_rigid_body_residual.unwrap() < 1e-12);
    assert_eq!(cb.check.reduced_rigid_modes, 6);
}

#[test]
fn reduced_frequencies_are_upper_bounds_monotone_in_mode_count() {
    let c = component();
    let full = normal_modes(
        &c,
        &ModesConfig {
            rigid_threshold_hz: 1e-2,
        },
    )
    .unwrap();
    let mut prev: Option<Vec<f64>> = None;
    for nm in [0usize, 2, 5, 10, 20, 40] {
        let cb = craig_bampton(&c, &cfg(boundary(), ModeSelection::Count(nm))).unwrap();
        // Rigid-body mass is preserved at every truncation.
        assert!(cb.check.rigid_mass_rel_error.unwrap() < 1e-12);
        let f = &cb.check.reduced_free_freq_hz;
        assert_eq!(f.len(), 9 + nm);
        for i in 6..f.len() {
            assert!(f[i] >= full.freq_hz[i] * (1.0 - 1e-9), "nm={nm} mode {i}");
            if let Some(p) = &prev
                && i < p.len()
            {
                assert!(f[i] <= p[i] * (1.0 + 1e-9), "monotone: nm={nm} mode {i}");
            }
        }
        println!(
            "cb nm={nm}: first elastic {:.4} Hz vs full {:.4} Hz",
            f[6], full.freq_hz[6]
        );
        prev = Some(f.clone());
    }
}

#[test]
fn cutoff_selects_modes_and_counts_are_checked() {
    let c = component();
    let cb = craig_bampton(&c, &cfg(boundary(), ModeSelection::CutoffHz(300.0))).unwrap();
    assert!(
        cb.fixed_interface_freq_hz[..cb.n_modes]
            .iter()
            .all(|&f| f <= 300.0)
    );
    assert!(cb.fixed_interface_freq_hz[cb.n_modes] > 300.0);
    let ni = c.n_coords() - 9;
    let e = craig_bampton(&c, &cfg(boundary(), ModeSelection::Count(ni + 1))).unwrap_err();
    assert_eq!(
        e,
        CmsError::TooManyModes {
            component: "frame".into(),
            requested: ni + 1,
            available: ni
        }
    );
}

/// Holding a free component at one node's translations leaves its rotations about that node
/// free: the error names them.
#[test]
fn singular_interior_names_the_free_motion() {
    let c = component();
    let e = craig_bampton(
        &c,
        &cfg(parse_boundary("1 123").unwrap(), ModeSelection::Count(2)),
    )
    .unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, CmsError::Singular { .. }));
    for axis in ["rotation about x", "rotation about y", "rotation about z"] {
        assert!(msg.contains(axis), "{msg}");
    }
    assert!(msg.contains("3 free motion"), "{msg}");
    let e = craig_bampton(&c, &cfg(vec![Dof::new(99, 1)], ModeSelection::Count(2))).unwrap_err();
    assert!(e.to_string().contains("99.1"), "{e}");
}

/// A spring–mass chain with lumped masses held at its first mass: the effective masses of all
/// fixed-interface modes add up to the interior mass.
#[test]
fn effective_mass_sums_to_interior_mass() {
    let mut m = Model::default();
    let masses = [1.0, 2.0, 3.0, 1.5, 0.5];
    for i in 0..5 {
        m.nodes.push(Node::new(i + 1, [i as f64, 0.0, 0.0]));
        m.masses
            .push(LumpedMass::point(i + 1, i + 1, masses[i as usize]));
    }
    for i in 0..4 {
        m.rods.push(Rod {
            id: i + 1,
            a: i + 1,
            b: i + 2,
            stiffness: RodStiffness::Spring {
                k_n_m: 1000.0 * (i + 1) as f64,
            },
            mass: RodMass::None,
        });
    }
    restrict_to(&mut m, "1");
    let c = m.build("chain").unwrap();
    let cb = craig_bampton(&c, &cfg(vec![Dof::new(1, 1)], ModeSelection::Count(4))).unwrap();
    let total: f64 = masses.iter().sum();
    let last = cb.check.effective_mass.last().unwrap();
    let interior: f64 = masses[1..].iter().sum();
    assert!(rel(last.cumulative_fraction[0], interior / total) < 1e-12);
    let sum: f64 = cb
        .check
        .effective_mass
        .iter()
        .map(|r| r.effective_mass[0])
        .sum();
    assert!(rel(sum, interior) < 1e-12);
}

/// Keeping two modes stiffens the tip of a clamped beam under a tip load; a residual vector
/// at the tip makes the static tip response exact.
#[test]
fn residual_vector_restores_static_flexibility() {
    let mut m = beam_line(12, 2.0, [0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 1);
    m.masses.push(LumpedMass::point(1, 7, 2.0));
    let c = m.build("beam").unwrap();
    let b = parse_boundary("1 123456").unwrap();
    // Exact static response with the boundary held: K_ii u_i = g_i.
    let tip = Dof::new(13, 2);
    let interior: Vec<usize> = (0..c.n_coords())
        .filter(|&j| !matches!(c.coords()[j], Coord::Physical(d) if d.grid == 1))
        .collect();
    let kii = Mat::from_fn(interior.len(), interior.len(), |a, bb| {
        c.k()[(interior[a], interior[bb])]
    });
    let ti = interior
        .iter()
        .position(|&j| c.coords()[j] == Coord::Physical(tip))
        .unwrap();
    let mut g = Mat::<f64>::zeros(interior.len(), 1);
    g[(ti, 0)] = 1.0;
    let exact = kii.partial_piv_lu().solve(&g)[(ti, 0)];
    let static_tip = |cb: &CbResult| {
        // Boundary held: q = K_qq⁻¹ Tqᵀ g, u_tip = T_tip,q q.
        let nb = 6;
        let red = &cb.reduced;
        let row = red.recovery_row(tip).unwrap();
        let mut u = 0.0;
        for q in nb..red.n_coords() {
            u += row[q] * row[q] / red.k()[(q, q)];
        }
        u
    };
    let mut cf = cfg(b.clone(), ModeSelection::Count(2));
    let plain = craig_bampton(&c, &cf).unwrap();
    cf.residual_dofs = vec![tip, Dof::new(1, 3)];
    let corrected = craig_bampton(&c, &cf).unwrap();
    let e0 = rel(static_tip(&plain), exact);
    let e1 = rel(static_tip(&corrected), exact);
    println!("tip static error: 2 modes {e0:.3e}, 2 modes + residual vector {e1:.3e}");
    assert!(static_tip(&plain) < exact, "truncation stiffens the tip");
    assert!(e0 > 1e-3);
    assert!(e1 < 1e-9);
    assert_eq!(corrected.residual_freq_hz.len(), 1);
    assert!(corrected.residual_freq_hz[0] > corrected.fixed_interface_freq_hz[1]);
    assert!(corrected.check.notes.iter().any(|n| n.contains("1.3")));
    // With every mode kept the residual vector adds nothing and is dropped, with a note.
    let all = craig_bampton(
        &c,
        &CbConfig {
            modes: ModeSelection::Count(c.n_coords() - 6),
            ..cf.clone()
        },
    )
    .unwrap();
    assert!(all.residual_freq_hz.is_empty());
    assert!(all.check.notes.iter().any(|n| n.contains("dropped")));
    // The residual vector is M- and K-orthogonal to the kept modes: blocks stay diagonal.
    let red = &corrected.reduced;
    for a in 6..red.n_coords() {
        for bb in 6..red.n_coords() {
            if a != bb {
                assert_eq!(red.k()[(a, bb)], 0.0);
                assert_eq!(red.m()[(a, bb)], 0.0);
            }
        }
    }
    // Check it through T: Tᵀ M T reproduces the reduced mass (residual block orthogonality).
    let t = &corrected.transformation;
    let mt = t.transpose() * c.m() * t;
    for a in 6..red.n_coords() {
        for bb in 6..red.n_coords() {
            let want = if a == bb { 1.0 } else { 0.0 };
            assert!(
                (mt[(a, bb)] - want).abs() < 1e-10,
                "{a} {bb} {}",
                mt[(a, bb)]
            );
        }
    }
}

#[test]
fn from_matrices_matches_from_elements() {
    let c = component();
    let dofs: Vec<Dof> = c
        .coords()
        .iter()
        .map(|co| match co {
            Coord::Physical(d) => *d,
            _ => unreachable!(),
        })
        .collect();
    let cb1 = craig_bampton(&c, &cfg(boundary(), ModeSelection::Count(8))).unwrap();
    let cb2 = craig_bampton_matrices(
        "frame",
        c.k().clone(),
        c.m().clone(),
        dofs,
        &c.nodes(),
        &cfg(boundary(), ModeSelection::Count(8)),
    )
    .unwrap();
    for (a, b) in cb1
        .fixed_interface_freq_hz
        .iter()
        .zip(&cb2.fixed_interface_freq_hz)
    {
        assert!(rel(*b, *a) < 1e-12);
    }
    assert!(cb2.check.rigid_mass_rel_error.unwrap() < 1e-12);
}

/// A massless interior DOF (a spring junction) is condensed inside the fixed-interface
/// eigenproblem; it does not count as an available mode, and the all-mode reduction still
/// reproduces the full model.
#[test]
fn massless_interior_dof() {
    let mut m = Model::default();
    for i in 0..4u64 {
        m.nodes.push(Node::new(i + 1, [i as f64, 0.0, 0.0]));
    }
    for (id, a, b, k) in [(1, 1, 2, 1000.0), (2, 2, 3, 3000.0), (3, 3, 4, 2000.0)] {
        m.rods.push(Rod {
            id,
            a,
            b,
            stiffness: RodStiffness::Spring { k_n_m: k },
            mass: RodMass::None,
        });
    }
    m.masses.push(LumpedMass::point(1, 1, 1.0));
    m.masses.push(LumpedMass::point(2, 3, 2.0));
    m.masses.push(LumpedMass::point(3, 4, 0.5));
    restrict_to(&mut m, "1");
    let c = m.build("chain").unwrap();
    assert_eq!(c.report().massless, vec![Dof::new(2, 1)]);
    let full = normal_modes(
        &c,
        &ModesConfig {
            rigid_threshold_hz: 1e-3,
        },
    )
    .unwrap();
    let e = craig_bampton(&c, &cfg(vec![Dof::new(1, 1)], ModeSelection::Count(3))).unwrap_err();
    assert!(
        matches!(e, CmsError::TooManyModes { available: 2, .. }),
        "{e}"
    );
    let cb = craig_bampton(&c, &cfg(vec![Dof::new(1, 1)], ModeSelection::Count(2))).unwrap();
    let red = normal_modes(
        &cb.reduced,
        &ModesConfig {
            rigid_threshold_hz: 1e-3,
        },
    )
    .unwrap();
    assert_eq!(red.n_rigid(), 1);
    for i in 1..full.len() {
        assert!(rel(red.lambda[i], full.lambda[i]) < 1e-12);
    }
    // The massless junction is recovered through the transformation: its motion in the first
    // elastic mode equals the full model's (up to sign).
    let row = cb.reduced.recovery_row(Dof::new(2, 1)).unwrap();
    let u_red: f64 = (0..cb.reduced.n_coords())
        .map(|q| row[q] * red.shapes[(q, 1)])
        .sum();
    let j = c.coord_index(Dof::new(2, 1)).unwrap();
    assert!(rel(u_red.abs(), full.shapes[(j, 1)].abs()) < 1e-10);
}

#[test]
fn guyan_reduction_to_one_node_of_a_free_component_keeps_its_rigid_body_modes() {
    // Reduced to one node with no modes, a free component is a rigid body: its reduced
    // stiffness is zero to rounding, and the check must find six rigid-body modes and the
    // full component's mass, not a "negative stiffness".
    let c = component();
    let r = craig_bampton(
        &c,
        &cfg(
            parse_boundary("1 123456\n").unwrap(),
            ModeSelection::Count(0),
        ),
    )
    .unwrap();
    assert_eq!(r.check.reduced_rigid_modes, 6);
    assert!(r.check.reduced_free_freq_hz.iter().all(|&f| f < 1e-2));
    let rel = r.check.rigid_mass_rel_error.unwrap();
    assert!(rel < 1e-9, "rigid-body mass relative error {rel:e}");
}
