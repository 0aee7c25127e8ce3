//! Assembly of components: two halves equal the whole, CB halves, partial joints, reports.

mod common;
use common::*;
use rotorvib_cms::*;

const DIR: [f64; 3] = [0.0, 0.6, 0.8];
const ORIENT: [f64; 3] = [1.0, 0.0, 0.0];

fn whole() -> Component {
    let mut m = beam_line(8, 2.4, [0.0; 3], DIR, ORIENT, 1);
    m.masses.push(LumpedMass::point(1, 3, 1.5));
    m.build("whole").unwrap()
}

/// Half `first` (elements `first..first+4`, nodes renumbered by `id_shift`).
fn half(name: &str, first: usize, id_shift: u64, with_mass: bool) -> Component {
    let full = beam_line(8, 2.4, [0.0; 3], DIR, ORIENT, 1);
    let mut m = Model::default();
    for nd in &full.nodes[first..=first + 4] {
        m.nodes.push(Node::new(nd.id + id_shift, nd.xyz_m));
    }
    for b in &full.beams[first..first + 4] {
        let mut b = b.clone();
        b.a += id_shift;
        b.b += id_shift;
        m.beams.push(b);
    }
    if with_mass {
        m.masses.push(LumpedMass::point(1, 3 + id_shift, 1.5));
    }
    m.build(name).unwrap()
}

fn modes_cfg() -> ModesConfig {
    ModesConfig {
        rigid_threshold_hz: 1e-2,
    }
}

#[test]
fn two_halves_equal_the_whole() {
    let w = whole();
    let a = half("a", 0, 0, true);
    let b = half("b", 4, 0, false);
    let sys = assemble(
        vec![a, b],
        &JoinConfig {
            matching: NodeMatching::ById,
            joints: vec![],
        },
    )
    .unwrap();
    assert_eq!(sys.n_coords(), w.n_coords());
    // Same matrices entry by entry, through the DOF labels.
    let coords = sys.coords();
    let idx: Vec<usize> = coords
        .iter()
        .map(|(_, c)| w.coords().iter().position(|x| x == c).unwrap())
        .collect();
    let kmax = w.k().norm_max();
    let mmax = w.m().norm_max();
    for i in 0..sys.n_coords() {
        for j in 0..sys.n_coords() {
            assert!((sys.k()[(i, j)] - w.k()[(idx[i], idx[j])]).abs() <= 1e-13 * kmax);
            assert!((sys.m()[(i, j)] - w.m()[(idx[i], idx[j])]).abs() <= 1e-13 * mmax);
        }
    }
    let fw = normal_modes(&w, &modes_cfg()).unwrap();
    let fs = sys.modes(&modes_cfg()).unwrap();
    assert_eq!(fs.n_rigid(), 6);
    assert!(sys.check().rigid_body_residual.unwrap() < 1e-13);
    for i in 6..fw.len() {
        assert!(rel(fs.freq_hz[i], fw.freq_hz[i]) < 1e-10);
    }
    assert_eq!(sys.report().joined.len(), 1);
}

#[test]
fn nodes_matched_by_coordinates() {
    let w = whole();
    let a = half("a", 0, 0, true);
    let b = half("b", 4, 100, false);
    let sys = assemble(
        vec![a, b],
        &JoinConfig {
            matching: NodeMatching::ByCoordinates { tol_m: 1e-6 },
            joints: vec![],
        },
    )
    .unwrap();
    let j = &sys.report().joined;
    assert_eq!(j.len(), 1);
    assert_eq!((j[0].1, j[0].3), (5, 105));
    assert_eq!(j[0].4, ComponentSet::ALL);
    let fw = normal_modes(&w, &modes_cfg()).unwrap();
    let fs = sys.modes(&modes_cfg()).unwrap();
    for i in 6..fw.len() {
        assert!(rel(fs.freq_hz[i], fw.freq_hz[i]) < 1e-10);
    }
    // A tolerance wide enough to reach two nodes is an error, not a guess.
    let e = assemble(
        vec![half("a", 0, 0, true), half("b", 4, 100, false)],
        &JoinConfig {
            matching: NodeMatching::ByCoordinates { tol_m: 0.35 },
            joints: vec![],
        },
    )
    .unwrap_err();
    assert!(matches!(e, CmsError::AmbiguousMatch { .. }), "{e}");
}

/// Craig–Bampton halves joined at node 5: all modes kept reproduce the whole beam; truncated
/// modes give upper bounds. Interface DOFs left open are reported.
#[test]
fn cb_halves_assemble_to_the_whole() {
    let w = whole();
    let fw = normal_modes(&w, &modes_cfg()).unwrap();
    let lmax = *fw.lambda.last().unwrap();
    let n = w.n_coords() as f64;
    for keep in [None, Some(6usize)] {
        let reduce = |c: Component| {
            let ni = c.n_coords() - 6;
            craig_bampton(
                &c,
                &CbConfig {
                    boundary: parse_boundary("5 123456").unwrap(),
                    modes: ModeSelection::Count(keep.unwrap_or(ni)),
                    residual_dofs: vec![],
                    rigid_threshold_hz: 1e-2,
                },
            )
            .unwrap()
            .reduced
        };
        let sys = assemble(
            vec![
                reduce(half("a", 0, 0, true)),
                reduce(half("b", 4, 0, false)),
            ],
            &JoinConfig {
                matching: NodeMatching::ById,
                joints: vec![],
            },
        )
        .unwrap();
        assert!(sys.report().unmatched.is_empty());
        let fs = sys.modes(&modes_cfg()).unwrap();
        assert_eq!(fs.n_rigid(), 6);
        assert!(sys.check().rigid_body_residual.unwrap() < 1e-12);
        for i in 6..fs.len() {
            match keep {
                None => {
                    let tol = 1e-8f64.max(10.0 * n * f64::EPSILON * lmax / fw.lambda[i]);
                    assert!(rel(fs.lambda[i], fw.lambda[i]) < tol, "mode {i}");
                }
                Some(_) => assert!(fs.freq_hz[i] >= fw.freq_hz[i] * (1.0 - 1e-9)),
            }
        }
        if keep.is_some() {
            println!(
                "cb halves, 6 modes each: first elastic {:.5} Hz vs {:.5} Hz",
                fs.freq_hz[6], fw.freq_hz[6]
            );
        }
    }
    // An interface node joined to nothing is reported.
    let a = craig_bampton(
        &half("a", 0, 0, true),
        &CbConfig {
            boundary: parse_boundary("5 123456\n1 123").unwrap(),
            modes: ModeSelection::Count(4),
            residual_dofs: vec![],
            rigid_threshold_hz: 1e-2,
        },
    )
    .unwrap()
    .reduced;
    let sys = assemble(
        vec![a, half("b", 4, 0, false)],
        &JoinConfig {
            matching: NodeMatching::ById,
            joints: vec![],
        },
    )
    .unwrap();
    let un = &sys.report().unmatched;
    assert_eq!(un.len(), 3);
    assert!(un.iter().all(|(c, d)| c == "a" && d.grid == 1));
}

/// A hinge that carries forces only: joining translations leaves three relative rotations
/// free, so the free-free assembly has 6 rigid-body modes plus 3 mechanism modes, and the
/// released DOFs are reported.
#[test]
fn partial_joint_releases_rotations() {
    let sys = assemble(
        vec![half("a", 0, 0, true), half("b", 4, 0, false)],
        &JoinConfig {
            matching: NodeMatching::ById,
            joints: vec![Joint {
                component_a: "a".into(),
                node_a: 5,
                component_b: "b".into(),
                node_b: 5,
                components: ComponentSet::TRANSLATIONS,
            }],
        },
    )
    .unwrap();
    assert_eq!(sys.n_coords(), whole().n_coords() + 3);
    assert_eq!(sys.report().released.len(), 6);
    let fs = sys.modes(&modes_cfg()).unwrap();
    assert_eq!(fs.n_rigid(), 9);
    assert!(sys.check().rigid_body_residual.unwrap() < 1e-13);
    let e = assemble(
        vec![half("a", 0, 0, true), half("b", 4, 0, false)],
        &JoinConfig {
            matching: NodeMatching::ById,
            joints: vec![Joint {
                component_a: "a".into(),
                node_a: 5,
                component_b: "c".into(),
                node_b: 5,
                components: ComponentSet::TRANSLATIONS,
            }],
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("`c`"), "{e}");
}
