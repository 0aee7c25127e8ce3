//! Rigid-link dependent nodes as Craig–Bampton boundary DOFs.

mod common;
use common::*;
use rotorvib_cms::*;

/// A beam of 4 elements along x with an attachment point 0.3 m above its end node 5, tied
/// rigidly: `dependent_attachment` makes node 10 the RBE2-dependent node (independent 5), the
/// other model the reverse (node 10 independent, node 5 dependent). The same constraint, so
/// the same structure.
fn model(dependent_attachment: bool) -> Component {
    let mut m = beam_line(4, 2.0, [0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 1);
    m.nodes.push(Node::new(10, [2.0, 0.0, 0.3]));
    m.masses.push(LumpedMass::point(1, 10, 3.0));
    let (ind, dep) = if dependent_attachment {
        (5, 10)
    } else {
        (10, 5)
    };
    m.rbe2.push(Rbe2 {
        id: 1,
        independent: ind,
        dependent: vec![dep],
        components: ComponentSet::ALL,
    });
    m.build("beam").unwrap()
}

fn reduce(c: &Component) -> CbResult {
    let cfg = CbConfig {
        boundary: parse_boundary("10 123456\n1 123").unwrap(),
        modes: ModeSelection::Count(6),
        residual_dofs: vec![Dof::new(3, 3)],
        rigid_threshold_hz: 1e-2,
    };
    craig_bampton(c, &cfg).unwrap()
}

/// The interface node 10 is RBE2-dependent in one model and independent in the other: the
/// reduced boundary blocks, the fixed-interface frequencies and the reduced free-free
/// frequencies agree to rounding, the boundary coordinates are node 10's DOFs in both, and a
/// second component joins to the dependent node by id.
#[test]
fn a_dependent_interface_node_reduces_like_the_equivalent_independent_one() {
    let dep = model(true);
    let ind = model(false);
    assert!(dep.coord_index(Dof::new(10, 1)).is_none());
    let (a, b) = (reduce(&dep), reduce(&ind));
    assert_eq!(a.reduced.coords()[..9], b.reduced.coords()[..9]);
    assert_eq!(a.reduced.coords()[0], Coord::Physical(Dof::new(10, 1)));
    let nb = 9;
    let kmax = (0..nb)
        .map(|i| b.reduced.k()[(i, i)].abs())
        .fold(0.0, f64::max);
    let mmax = (0..nb)
        .map(|i| b.reduced.m()[(i, i)].abs())
        .fold(0.0, f64::max);
    for i in 0..nb {
        for j in 0..nb {
            let (ka, kb) = (a.reduced.k()[(i, j)], b.reduced.k()[(i, j)]);
            let (ma, mb) = (a.reduced.m()[(i, j)], b.reduced.m()[(i, j)]);
            assert!((ka - kb).abs() <= 1e-9 * kmax, "K({i},{j}) {ka} vs {kb}");
            assert!((ma - mb).abs() <= 1e-9 * mmax, "M({i},{j}) {ma} vs {mb}");
        }
    }
    for (fa, fb) in a
        .fixed_interface_freq_hz
        .iter()
        .zip(&b.fixed_interface_freq_hz)
    {
        assert!((fa - fb).abs() <= 1e-9 * fb, "{fa} vs {fb}");
    }
    for (fa, fb) in a
        .check
        .reduced_free_freq_hz
        .iter()
        .zip(&b.check.reduced_free_freq_hz)
        .skip(6)
    {
        assert!((fa - fb).abs() <= 1e-8 * fb, "{fa} vs {fb}");
    }
    // Recovery of the dependent node and of an interior node is that of the other model.
    for dof in [Dof::new(10, 3), Dof::new(5, 3), Dof::new(3, 2)] {
        let (ra, rb) = (
            a.reduced.recovery_row(dof).unwrap(),
            b.reduced.recovery_row(dof).unwrap(),
        );
        for q in 0..nb {
            assert!(
                (ra[q] - rb[q]).abs() <= 1e-9,
                "{dof} {q}: {} vs {}",
                ra[q],
                rb[q]
            );
        }
    }
    // A spring-mass joined to node 10 by id: the assembly sees node 10 as a coordinate.
    let mut s = Model {
        nodes: vec![
            Node::new(10, [2.0, 0.0, 0.3]),
            Node::new(11, [2.0, 0.0, 0.3]),
        ],
        ..Model::default()
    };
    s.bushings.push(Bushing::diagonal(
        1,
        10,
        Some(11),
        [1e5; 6],
        BushingLocation::NodeA,
    ));
    s.masses.push(LumpedMass::point(1, 11, 1.0));
    let mut sa = s.clone();
    sa.masses.push(LumpedMass::point(2, 10, 0.0));
    let join = JoinConfig {
        matching: NodeMatching::ById,
        joints: vec![],
    };
    let fa = assemble(vec![a.reduced.clone(), sa.build("seat").unwrap()], &join)
        .unwrap()
        .modes(&ModesConfig {
            rigid_threshold_hz: 1e-2,
        })
        .unwrap();
    let fb = assemble(vec![b.reduced.clone(), sa.build("seat").unwrap()], &join)
        .unwrap()
        .modes(&ModesConfig {
            rigid_threshold_hz: 1e-2,
        })
        .unwrap();
    assert_eq!(fa.len(), fb.len());
    for (x, y) in fa.freq_hz.iter().zip(&fb.freq_hz).skip(6) {
        assert!((x - y).abs() <= 1e-8 * y, "{x} vs {y}");
    }
}

/// A dependent DOF whose independent DOFs are all on the boundary already cannot be a boundary
/// DOF of its own: the error names it.
#[test]
fn a_redundant_dependent_boundary_dof_is_an_error() {
    let dep = model(true);
    let cfg = CbConfig {
        boundary: parse_boundary("5 123456\n10 3").unwrap(),
        modes: ModeSelection::Count(2),
        residual_dofs: vec![],
        rigid_threshold_hz: 1e-2,
    };
    let e = craig_bampton(&dep, &cfg).unwrap_err().to_string();
    assert!(e.contains("10.3") && e.contains("rigid link"), "{e}");
}
