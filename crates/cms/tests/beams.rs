//! Finite elements against closed forms, rigid-body invariance and the mass checks.

mod common;
use common::*;
use rotorvib_cms::*;
use std::f64::consts::PI;

fn elastic_omegas(c: &Component) -> Vec<f64> {
    let modes = normal_modes(
        c,
        &ModesConfig {
            rigid_threshold_hz: 1e-3,
        },
    )
    .unwrap();
    (0..modes.len())
        .filter(|&i| !modes.rigid[i])
        .map(|i| modes.omega_rad_s[i])
        .collect()
}

/// Cantilever bending (deflection along y, bending about z): ω_n = (β_nL)² √(EI_z/(ρAL⁴)),
/// converging from above (consistent mass) like h⁴.
#[test]
fn cantilever_bending_converges_to_closed_form() {
    let l: f64 = 2.0;
    let beta_l = [1.875104068711961, 4.694091132974175, 7.854757438237613];
    let c0 = (E * iz() / (RHO * area() * l.powi(4))).sqrt();
    let mut prev = [f64::INFINITY; 3];
    for n in [4usize, 8, 16] {
        let mut m = beam_line(n, l, [0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 1);
        restrict_to(&mut m, "26");
        clamp(&mut m, 1);
        let c = m.build("cantilever").unwrap();
        let w = elastic_omegas(&c);
        for k in 0..3 {
            let exact = beta_l[k] * beta_l[k] * c0;
            let err = rel(w[k], exact);
            println!("cantilever bending n={n} mode {}: rel err {err:.3e}", k + 1);
            assert!(
                w[k] >= exact * (1.0 - 1e-12),
                "consistent mass gives an upper bound"
            );
            assert!(err < prev[k], "error decreases with the element count");
            // Cubic Hermite elements converge like h⁴: halving h divides the error by ~16.
            if prev[k].is_finite() {
                assert!(prev[k] / err > 12.0, "ratio {}", prev[k] / err);
            }
            prev[k] = err;
        }
    }
    assert!(
        prev[0] < 2e-7 && prev[1] < 1e-5 && prev[2] < 1e-4,
        "{prev:?}"
    );
}

/// Free-free bending: two rigid-body modes (ty, rz) found as such, then (β_nL)² with
/// β_nL = 4.7300, 7.8532, 10.9956.
#[test]
fn free_free_bending_with_rigid_modes() {
    let l: f64 = 2.0;
    let beta_l = [4.730040744862704, 7.853204624095838, 10.99560783800167];
    let c0 = (E * iy() / (RHO * area() * l.powi(4))).sqrt();
    let mut prev = [f64::INFINITY; 3];
    for n in [4usize, 8, 16] {
        // Bending in the x–z plane (w, θy) uses Iy.
        let mut m = beam_line(n, l, [0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 1);
        restrict_to(&mut m, "35");
        let c = m.build("free").unwrap();
        let modes = normal_modes(
            &c,
            &ModesConfig {
                rigid_threshold_hz: 1e-2,
            },
        )
        .unwrap();
        assert_eq!(modes.n_rigid(), 2);
        for i in 0..2 {
            assert!(
                modes.rigid_fit[i].unwrap() < 1e-6,
                "{:?}",
                modes.rigid_fit[i]
            );
        }
        for k in 0..3 {
            let exact = beta_l[k] * beta_l[k] * c0;
            let err = rel(modes.omega_rad_s[k + 2], exact);
            println!("free-free bending n={n} mode {}: rel err {err:.3e}", k + 1);
            // Asymptotically h⁴ (the 4-element mesh is still pre-asymptotic for mode 3).
            if n == 16 {
                assert!(prev[k] / err > 10.0, "ratio {}", prev[k] / err);
            }
            prev[k] = err;
        }
    }
    assert!(
        prev[0] < 1e-5 && prev[1] < 1e-4 && prev[2] < 3e-4,
        "{prev:?}"
    );
}

/// Fixed-free torsion ω_n = (2n−1)π/(2L) √(GJ/(ρI_p)) and axial ω_n = (2n−1)π/(2L) √(E/ρ):
/// linear elements converge like h².
#[test]
fn torsion_and_axial_converge() {
    let l = 1.5;
    let ip = iy() + iz();
    for (free, speed, label) in [
        ("4", (G * jt() / (RHO * ip)).sqrt(), "torsion"),
        ("1", (E / RHO).sqrt(), "axial"),
    ] {
        let mut prev = [f64::INFINITY; 2];
        for n in [4usize, 8, 16, 32] {
            let mut m = beam_line(n, l, [0.0; 3], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], 1);
            restrict_to(&mut m, free);
            clamp(&mut m, 1);
            let w = elastic_omegas(&m.build(label).unwrap());
            for k in 0..2 {
                let exact = (2 * k + 1) as f64 * PI / (2.0 * l) * speed;
                let err = rel(w[k], exact);
                println!("{label} n={n} mode {}: rel err {err:.3e}", k + 1);
                assert!(err < prev[k]);
                // h² convergence: halving h divides the error by about 4.
                if prev[k].is_finite() {
                    let ratio = prev[k] / err;
                    assert!((3.5..4.5).contains(&ratio), "{label} ratio {ratio}");
                }
                prev[k] = err;
            }
        }
        assert!(prev[0] < 1e-3, "{label} {prev:?}");
    }
}

/// The same cantilever along an inclined axis, with a rotated orientation vector, has the
/// same spectrum (the 3D transformation is a rotation), and both bending planes use the
/// right second moment.
#[test]
fn inclined_beam_has_same_spectrum() {
    let l: f64 = 1.2;
    let n = 6;
    let mut a = beam_line(n, l, [0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 1);
    clamp(&mut a, 1);
    let dir = [1.0 / 3.0, 2.0 / 3.0, 2.0 / 3.0];
    // A vector normal to dir: (2, -1, 0)/√5 -> the image of local y.
    let mut b = beam_line(n, l, [0.3, -0.2, 1.0], dir, [2.0, -1.0, 0.0], 1);
    clamp(&mut b, 1);
    let wa = elastic_omegas(&a.build("a").unwrap());
    let wb = elastic_omegas(&b.build("b").unwrap());
    assert_eq!(wa.len(), wb.len());
    for (x, y) in wa.iter().zip(&wb) {
        assert!(rel(*y, *x) < 1e-9, "{x} vs {y}");
    }
    // First mode bends about the weak axis (Iz < Iy): deflection along local y.
    let exact_z = 1.875104068711961f64.powi(2) * (E * iz() / (RHO * area() * l.powi(4))).sqrt();
    let exact_y = 1.875104068711961f64.powi(2) * (E * iy() / (RHO * area() * l.powi(4))).sqrt();
    assert!(rel(wa[0], exact_z) < 1e-4);
    assert!(wa.iter().any(|w| rel(*w, exact_y) < 1e-4));
}

/// A free 3D frame of beams, an inclined rod, an offset bushing between non-coincident nodes,
/// offset masses and a rigid link: K R = 0 to rounding, six rigid-body modes, and the mass,
/// CG and inertia equal the sums computed by hand.
#[test]
fn free_structure_rigid_invariance_and_mass_properties() {
    let mut m = beam_line(3, 1.0, [0.0; 3], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], 1);
    m.rho_zero();
    m.nodes.push(Node::new(10, [0.5, 0.8, 0.3]));
    m.nodes.push(Node::new(11, [1.2, 0.9, -0.4]));
    m.nodes.push(Node::new(12, [0.4, -0.5, 0.2]));
    m.rods.push(Rod {
        id: 1,
        a: 2,
        b: 10,
        stiffness: RodStiffness::Spring { k_n_m: 3e6 },
        mass: RodMass::None,
    });
    m.rods.push(Rod {
        id: 2,
        a: 3,
        b: 10,
        stiffness: RodStiffness::Material {
            e_pa: 70e9,
            area_m2: 1e-4,
        },
        mass: RodMass::None,
    });
    // Rods from three non-collinear points (node 12 hangs off the axis on the rigid link), so
    // node 10 cannot spin about the beam axis.
    m.rods.push(Rod {
        id: 3,
        a: 12,
        b: 10,
        stiffness: RodStiffness::Spring { k_n_m: 2e6 },
        mass: RodMass::None,
    });
    let mut ks = [[0.0; 6]; 6];
    for i in 0..6 {
        ks[i][i] = [1e6, 2e6, 3e6, 1e4, 2e4, 3e4][i];
    }
    ks[0][1] = 4e5;
    ks[1][0] = 4e5;
    m.bushings.push(Bushing {
        id: 1,
        a: 4,
        b: Some(11),
        stiffness: ks,
        location: BushingLocation::Point([1.1, 0.4, -0.1]),
    });
    m.rbe2.push(Rbe2 {
        id: 1,
        independent: 2,
        dependent: vec![12],
        components: ComponentSet::ALL,
    });
    let j = [[0.3, 0.01, 0.0], [0.01, 0.2, 0.02], [0.0, 0.02, 0.4]];
    m.masses.push(LumpedMass {
        id: 1,
        node: 11,
        mass_kg: 5.0,
        inertia_kg_m2: j,
        offset_m: [0.1, 0.2, -0.3],
    });
    m.masses.push(LumpedMass::point(2, 12, 2.0));
    m.masses.push(LumpedMass::point(3, 10, 1.5));
    m.masses.push(LumpedMass::point(4, 1, 1.0));
    let c = m.build("frame").unwrap();
    let chk = c.check();
    assert!(
        chk.rigid_body_residual.unwrap() < 1e-13,
        "{:?}",
        chk.rigid_body_residual
    );
    assert!(chk.mass_psd);
    // Node 2 carries only a point mass through an offset link: rank 3 on its six DOFs, so
    // three massless directions that are not single DOFs.
    assert_eq!(chk.massless_directions, 3);
    // Node 10 is held by rods only: its rotations have neither stiffness nor mass.
    for comp in 4..=6 {
        assert!(c.report().removed.contains(&Dof::new(10, comp)));
    }
    assert_eq!(c.report().dependent.len(), 6);
    let mp = chk.mass.unwrap();
    let pts = [
        (5.0, [1.3, 1.1, -0.7]),
        (2.0, [0.4, -0.5, 0.2]),
        (1.5, [0.5, 0.8, 0.3]),
        (1.0, [0.0, 0.0, 0.0]),
    ];
    let mtot: f64 = pts.iter().map(|p| p.0).sum();
    assert!(rel(mp.mass_kg, mtot) < 1e-14);
    let mut cg = [0.0; 3];
    for (mm, x) in pts {
        for a in 0..3 {
            cg[a] += mm * x[a] / mtot;
        }
    }
    let mut inertia = j;
    for (mm, x) in pts {
        let d = [x[0] - cg[0], x[1] - cg[1], x[2] - cg[2]];
        let d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        for a in 0..3 {
            for b in 0..3 {
                inertia[a][b] += mm * (if a == b { d2 } else { 0.0 } - d[a] * d[b]);
            }
        }
    }
    for a in 0..3 {
        assert!((mp.cg_m[a] - cg[a]).abs() < 1e-13);
        for b in 0..3 {
            assert!((mp.inertia_cg_kg_m2[a][b] - inertia[a][b]).abs() < 1e-12);
        }
    }
    // Massless beam rotations at nodes 1, 3, 4 (point masses, no beam density) are condensed.
    let modes = normal_modes(
        &c,
        &ModesConfig {
            rigid_threshold_hz: 1e-2,
        },
    )
    .unwrap();
    assert_eq!(modes.n_rigid(), 6, "{:?}", &modes.freq_hz[..8]);
    for i in 0..6 {
        assert!(modes.rigid_fit[i].unwrap() < 1e-6);
    }
}

/// A spring–mass chain whose middle node is massless: the massless DOF is condensed (two
/// springs in series) and the frequency is √(k_eq/m).
#[test]
fn massless_dof_is_condensed() {
    let mut m = Model {
        nodes: vec![
            Node::new(1, [0.0; 3]),
            Node::new(2, [1.0, 0.0, 0.0]),
            Node::new(3, [2.0, 0.0, 0.0]),
        ],
        ..Model::default()
    };
    for (id, a, b, k) in [(1, 1, 2, 1000.0), (2, 2, 3, 3000.0)] {
        m.rods.push(Rod {
            id,
            a,
            b,
            stiffness: RodStiffness::Spring { k_n_m: k },
            mass: RodMass::None,
        });
    }
    m.masses.push(LumpedMass::point(1, 3, 2.0));
    restrict_to(&mut m, "1");
    clamp(&mut m, 1);
    let c = m.build("chain").unwrap();
    assert_eq!(c.report().massless, vec![Dof::new(2, 1)]);
    let modes = normal_modes(
        &c,
        &ModesConfig {
            rigid_threshold_hz: 1e-3,
        },
    )
    .unwrap();
    assert_eq!(modes.len(), 1);
    let keq: f64 = 1.0 / (1.0 / 1000.0 + 1.0 / 3000.0);
    assert!(rel(modes.omega_rad_s[0], (keq / 2.0).sqrt()) < 1e-13);
    // The massless node moves as the static share of the spring chain: u2/u3 = k2/(k1+k2).
    let s = &modes.shapes;
    assert!(rel(s[(0, 0)] / s[(1, 0)], 3000.0 / 4000.0) < 1e-12);
}

/// Validation errors name the element and the node.
#[test]
fn validation_errors_name_the_culprit() {
    let mut m = beam_line(2, 1.0, [0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 1);
    m.beams[1].b = 99;
    let e = m.build("x").unwrap_err();
    assert_eq!(
        e,
        CmsError::UnknownNode {
            what: "beam 2".into(),
            node: 99
        }
    );
    let mut m = beam_line(2, 1.0, [0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], 1);
    let e = m.build("x").unwrap_err().to_string();
    assert!(e.contains("beam 1") && e.contains("parallel"), "{e}");
    m.beams[0].orientation = [0.0, 1.0, 0.0];
    m.beams[1].orientation = [0.0, 1.0, 0.0];
    m.rbe2.push(Rbe2 {
        id: 5,
        independent: 1,
        dependent: vec![2],
        components: ComponentSet::ALL,
    });
    m.rbe2.push(Rbe2 {
        id: 6,
        independent: 3,
        dependent: vec![2],
        components: ComponentSet::TRANSLATIONS,
    });
    let e = m.build("x").unwrap_err().to_string();
    assert!(e.contains("rbe2 5") && e.contains("rbe2 6"), "{e}");
    let mut m = beam_line(1, 1.0, [0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 1);
    m.masses.push(LumpedMass::point(3, 1, -1.0));
    let e = m.build("x").unwrap_err().to_string();
    assert!(e.starts_with("mass 3") && e.contains("mass_kg"), "{e}");
}

/// A matrix component from NASTRAN-like input: the DOF map is checked, zero rows removed.
#[test]
fn matrix_component_autospc_and_errors() {
    use faer::Mat;
    let mut k = Mat::<f64>::zeros(3, 3);
    let mut m = Mat::<f64>::zeros(3, 3);
    k[(0, 0)] = 2.0;
    m[(0, 0)] = 1.0;
    m[(2, 2)] = 1.0;
    let dofs = vec![Dof::new(1, 1), Dof::new(1, 4), Dof::new(2, 3)];
    let c = Component::from_matrices("m", k.clone(), m.clone(), dofs, &[]).unwrap();
    assert_eq!(c.report().removed, vec![Dof::new(1, 4)]);
    assert_eq!(c.n_coords(), 2);
    let e = Component::from_matrices("m", k.clone(), m.clone(), vec![Dof::new(1, 7); 3], &[])
        .unwrap_err()
        .to_string();
    assert!(e.contains("outside 1-6"), "{e}");
    k[(0, 2)] = 1.0;
    let e = Component::from_matrices(
        "m",
        k,
        m,
        vec![Dof::new(1, 1), Dof::new(1, 4), Dof::new(2, 3)],
        &[],
    )
    .unwrap_err();
    assert!(matches!(e, CmsError::Asymmetric { name: "K", .. }), "{e}");
}

trait RhoZero {
    fn rho_zero(&mut self);
}
impl RhoZero for Model {
    /// Massless beams, so every mass in the frame test is a lumped one.
    fn rho_zero(&mut self) {
        for b in &mut self.beams {
            b.rho_kg_m3 = 0.0;
        }
    }
}

/// Chained rigid links resolve (a dependent node of one link is the independent node of the
/// next), a cycle is an error naming a DOF, and the chained offset mass lands where the
/// geometry says.
#[test]
fn rigid_link_chains_and_cycles() {
    let mut m = beam_line(2, 1.0, [0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 1);
    m.nodes.push(Node::new(10, [1.0, 0.5, 0.0]));
    m.nodes.push(Node::new(11, [1.0, 0.5, 0.7]));
    m.rbe2.push(Rbe2 {
        id: 1,
        independent: 2,
        dependent: vec![10],
        components: ComponentSet::ALL,
    });
    m.rbe2.push(Rbe2 {
        id: 2,
        independent: 10,
        dependent: vec![11],
        components: ComponentSet::ALL,
    });
    m.masses.push(LumpedMass::point(1, 11, 4.0));
    let c = m.build("chain").unwrap();
    assert_eq!(c.report().dependent.len(), 12);
    let beam_mass = RHO * area() * 1.0;
    let mp = c.mass_properties().unwrap();
    assert!(rel(mp.mass_kg, beam_mass + 4.0) < 1e-13);
    let cg_z = 4.0 * 0.7 / (beam_mass + 4.0);
    assert!((mp.cg_m[2] - cg_z).abs() < 1e-13);
    // Node 11 recovers as the rigid image of node 2: u11_x = u2_x + θy·0.7 − θz·0.5.
    let r = c.recovery_row(Dof::new(11, 1)).unwrap();
    let i = |comp| c.coord_index(Dof::new(2, comp)).unwrap();
    assert!((r[i(1)] - 1.0).abs() < 1e-15);
    assert!((r[i(5)] - 0.7).abs() < 1e-15);
    assert!((r[i(6)] + 0.5).abs() < 1e-15);
    m.rbe2.push(Rbe2 {
        id: 3,
        independent: 11,
        dependent: vec![2],
        components: ComponentSet::parse("1").unwrap(),
    });
    let e = m.build("cycle").unwrap_err();
    assert!(matches!(e, CmsError::ConstraintCycle { .. }), "{e}");
}

/// The mode descriptions name the dominant motion (what `rotorvib modes` prints).
#[test]
fn mode_descriptions_name_the_dominant_motion() {
    let mut m = beam_line(8, 2.0, [0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 1);
    clamp(&mut m, 1);
    let c = m.build("cantilever").unwrap();
    let modes = normal_modes(
        &c,
        &ModesConfig {
            rigid_threshold_hz: 1e-3,
        },
    )
    .unwrap();
    // Weak axis first: bending with deflection along y (Iz < Iy), then along z.
    assert!(
        modes.description[0].starts_with("ty "),
        "{}",
        modes.description[0]
    );
    assert!(
        modes.description[1].starts_with("tz "),
        "{}",
        modes.description[1]
    );
    // The kinetic energy of the first cantilever mode sits near the free end (node 9; with
    // consistent mass the tip node carries half an element, so node 8 may lead).
    let d = &modes.description[0];
    assert!(d.contains("node 8") || d.contains("node 9"), "{d}");
}

#[test]
fn boundary_parse_errors_carry_the_line() {
    let e = parse_boundary("101 123456\n\n205 1237\n").unwrap_err();
    assert_eq!(
        e,
        CmsError::Parse {
            line: 3,
            reason: "component string `1237` has `7`; only digits 1-6 are allowed".into()
        }
    );
    let e = parse_boundary("101 12 305\n").unwrap_err().to_string();
    assert!(e.starts_with("line 1:"), "{e}");
    let d = parse_boundary("7 3, 8 21 $ comment\n").unwrap();
    assert_eq!(d, vec![Dof::new(7, 3), Dof::new(8, 1), Dof::new(8, 2)]);
}

/// A fine mesh (200 elements, 1206 DOFs) of a free inclined beam keeps its six rigid-body
/// modes below the design's 0.01 Hz threshold, and its first elastic mode matches the closed
/// form: the eigenproblem's accuracy does not degrade with λ_max/λ_1 (here ≈ 5e10).
#[test]
fn fine_mesh_keeps_rigid_modes_and_low_mode_accuracy() {
    let l: f64 = 10.0;
    let m = beam_line(200, l, [0.0; 3], [0.6, 0.0, 0.8], [0.0, 1.0, 0.0], 1);
    let c = m.build("fine").unwrap();
    let modes = normal_modes(
        &c,
        &ModesConfig {
            rigid_threshold_hz: 0.01,
        },
    )
    .unwrap();
    assert_eq!(modes.n_rigid(), 6, "{:?}", &modes.freq_hz[..8]);
    let max_rigid = modes.freq_hz[..6].iter().cloned().fold(0.0, f64::max);
    let exact = 4.730040744862704f64.powi(2) * (E * iz() / (RHO * area() * l.powi(4))).sqrt();
    let err = rel(modes.omega_rad_s[6], exact);
    println!(
        "fine mesh: largest rigid-body frequency {max_rigid:.3e} Hz, first elastic rel err {err:.3e}, lambda ratio {:.1e}",
        modes.lambda.last().unwrap() / modes.lambda[6]
    );
    assert!(max_rigid < 1e-3);
    assert!(err < 1e-8);
}
