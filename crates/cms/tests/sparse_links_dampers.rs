//! The sparse Craig–Bampton path on element models with rigid links and discrete dampers,
//! against the dense path on the same model (small enough for both; the sparse path forced).

#[path = "common/fuselage.rs"]
mod fuselage;

use faer::Mat;
use fuselage::{fuselage, node_id};
use rotorvib_cms::{
    BushingLocation, CbConfig, CbResult, ComponentSet, Coord, Damper, DamperKind, Dof, LumpedMass,
    ModeSelection, Model, Rbe2, craig_bampton, craig_bampton_sparse,
};

/// Seat rail points: two offset nodes 0.25 m inside the barrel above ring 5, tied to it by
/// rigid links (dependent nodes), one carrying a 20 kg seat mass.
const RAIL_A: u64 = 90_001;
const RAIL_B: u64 = 90_002;

fn model(dampers: bool, links: bool) -> Model {
    let mut m = fuselage(8, 10, 0.3);
    if links {
        for (id, pos) in [(RAIL_A, 2usize), (RAIL_B, 7usize)] {
            let host = m
                .nodes
                .iter()
                .find(|n| n.id == node_id(5, pos))
                .unwrap()
                .xyz_m;
            m.nodes.push(rotorvib_cms::Node::new(
                id,
                [host[0] + 0.1, 0.75 * host[1], 0.75 * host[2]],
            ));
            m.rbe2.push(Rbe2 {
                id,
                independent: node_id(5, pos),
                dependent: vec![id],
                components: ComponentSet::ALL,
            });
        }
        m.masses.push(LumpedMass::point(9_001, RAIL_A, 20.0));
    }
    if dampers {
        // A dashpot across the barrel, a grounded 6×6 damper at the tail ring, and (with the
        // links) a dashpot from a rail point to the floor ring: C acts through the links.
        m.dampers.push(Damper {
            id: 1,
            a: node_id(3, 0),
            b: Some(node_id(6, 5)),
            kind: DamperKind::Axial { c_n_s_m: 300.0 },
        });
        let mut b = [[0.0; 6]; 6];
        for (i, v) in [40.0, 60.0, 80.0, 0.5, 0.7, 0.9].into_iter().enumerate() {
            b[i][i] = v;
        }
        b[0][1] = 10.0;
        b[1][0] = 10.0;
        m.dampers.push(Damper {
            id: 2,
            a: node_id(7, 3),
            b: None,
            kind: DamperKind::Bushing {
                damping: Box::new(b),
                location: BushingLocation::NodeA,
            },
        });
        if links {
            m.dampers.push(Damper {
                id: 3,
                a: RAIL_B,
                b: Some(node_id(4, 1)),
                kind: DamperKind::Axial { c_n_s_m: 125.0 },
            });
        }
    }
    m
}

fn cfg(boundary: Vec<Dof>, residual: Vec<Dof>) -> CbConfig {
    CbConfig {
        boundary,
        modes: ModeSelection::Count(30),
        residual_dofs: residual,
        rigid_threshold_hz: 1e-2,
    }
}

/// Ring 0's translations and x rotation (40 DOFs), then `extra`.
fn boundary(extra: &[Dof]) -> Vec<Dof> {
    let mut b: Vec<Dof> = (0..10)
        .flat_map(|p| [1u8, 2, 3, 4].map(|c| Dof::new(node_id(0, p), c)))
        .collect();
    b.extend_from_slice(extra);
    b
}

fn max_abs(a: &Mat<f64>) -> f64 {
    (0..a.ncols())
        .flat_map(|j| (0..a.nrows()).map(move |i| (i, j)))
        .fold(0.0f64, |s, (i, j)| s.max(a[(i, j)].abs()))
}

fn max_rel(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
    assert_eq!((a.nrows(), a.ncols()), (b.nrows(), b.ncols()));
    let mut d = 0.0f64;
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            d = d.max((a[(i, j)] - b[(i, j)]).abs());
        }
    }
    d / max_abs(a)
}

/// `T X Tᵀ` on the coordinates of the component that was reduced: independent of the signs
/// and of any rotation of the mode basis, so the dense and sparse reductions must agree.
fn expanded(r: &CbResult, x: &Mat<f64>) -> Mat<f64> {
    &r.transformation * x * r.transformation.transpose()
}

fn block(a: &Mat<f64>, nb: usize) -> Mat<f64> {
    a.subrows(0, nb).subcols(0, nb).to_owned()
}

/// Both reductions of the same element model: dense (`Model::build`) and sparse
/// (`Model::build_sparse`, `craig_bampton_sparse`), with the same configuration.
fn both(model: &Model, c: &CbConfig) -> (CbResult, CbResult) {
    let dense = craig_bampton(&model.build("frame").unwrap(), c).unwrap();
    let sc = model.build_sparse("frame").unwrap();
    let (sparse, _) = craig_bampton_sparse(&sc, c, &mut |_, _, _| {}).unwrap();
    (dense, sparse)
}

/// RBE2-dependent rail points on the boundary: the sparse path changes coordinates as the
/// dense one does (same pivots), so the boundary coordinates are the rail points' own DOFs in
/// both, and K̂_bb, M̂_bb, the fixed-interface frequencies and the reduced model expanded to
/// the component's coordinates agree to 1e-9; the rail points' recovery is exact.
#[test]
fn dependent_boundary_dofs_on_the_sparse_path_equal_the_dense_path() {
    let m = model(false, true);
    let rail: Vec<Dof> = [RAIL_A, RAIL_B]
        .iter()
        .flat_map(|&g| [1u8, 2, 3].map(|c| Dof::new(g, c)))
        .collect();
    let c = cfg(boundary(&rail), vec![Dof::new(node_id(6, 4), 2)]);
    let sc = m.build_sparse("frame").unwrap();
    assert!(sc.n_coords() > 400);
    let (dense, sparse) = both(&m, &c);
    let nb = c.boundary.len();
    assert_eq!(dense.reduced.coords()[..nb], sparse.reduced.coords()[..nb]);
    assert_eq!(
        sparse.reduced.coords()[40],
        Coord::Physical(Dof::new(RAIL_A, 1))
    );
    assert_eq!(dense.full_coords, sparse.full_coords);
    assert_eq!(sparse.residual_freq_hz.len(), 1);
    let kbb = max_rel(
        &block(dense.reduced.k(), nb),
        &block(sparse.reduced.k(), nb),
    );
    let mbb = max_rel(
        &block(dense.reduced.m(), nb),
        &block(sparse.reduced.m(), nb),
    );
    assert!(kbb < 1e-9, "K_bb {kbb:e}");
    assert!(mbb < 1e-9, "M_bb {mbb:e}");
    for (a, b) in dense
        .check
        .fixed_base_freq_hz
        .iter()
        .zip(&sparse.check.fixed_base_freq_hz)
    {
        assert!((a - b).abs() <= 1e-9 * a, "fixed-interface {a} vs {b}");
    }
    for (a, b) in dense.residual_freq_hz.iter().zip(&sparse.residual_freq_hz) {
        assert!((a - b).abs() <= 1e-9 * a, "residual {a} vs {b}");
    }
    let ke = max_rel(
        &expanded(&dense, dense.reduced.k()),
        &expanded(&sparse, sparse.reduced.k()),
    );
    let me = max_rel(
        &expanded(&dense, dense.reduced.m()),
        &expanded(&sparse, sparse.reduced.m()),
    );
    assert!(ke < 1e-9, "T K̂ Tᵀ {ke:e}");
    assert!(me < 1e-9, "T M̂ Tᵀ {me:e}");
    // Recovery: a rail point's boundary DOF is its own coordinate; its rotations (dependent,
    // not on the boundary) are recovered through the link as on the dense path.
    let unit = sparse.reduced.recovery_row(Dof::new(RAIL_B, 2)).unwrap();
    let at = sparse
        .reduced
        .coord_index(Dof::new(RAIL_B, 2))
        .expect("a boundary coordinate");
    for (j, v) in unit.iter().enumerate() {
        let want = if j == at { 1.0 } else { 0.0 };
        assert!((v - want).abs() < 1e-12, "recovery of 90002.2 at {j}: {v}");
    }
    for d in [Dof::new(RAIL_A, 5), Dof::new(node_id(5, 2), 1)] {
        let (rd, rs) = (
            dense.reduced.recovery_row(d).unwrap(),
            sparse.reduced.recovery_row(d).unwrap(),
        );
        let scale = rd.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        for j in 0..nb {
            assert!(
                (rd[j] - rs[j]).abs() <= 1e-9 * scale,
                "recovery of {d} at {j}"
            );
        }
    }
    // The rigid-body mass of the whole component (seat included) is kept.
    assert!(sparse.check.rigid_mass_rel_error.unwrap() < 1e-9);
    let (fd, fs) = (
        dense.check.full_mass.unwrap(),
        sparse.check.full_mass.unwrap(),
    );
    assert!((fd.mass_kg - fs.mass_kg).abs() < 1e-12 * fd.mass_kg);
}

/// Discrete dampers on the sparse path: C stays sparse and `Ĉ = Tᵀ(C T)` is formed from a
/// sparse–dense product; Ĉ_bb and the reduced damping expanded to the component's
/// coordinates equal the dense path's `TᵀCT` to 1e-9, with and without rigid links on the
/// boundary; without links Ĉ_bb also equals `[I; Ψ]ᵀ C [I; Ψ]` formed densely from the
/// unreduced component's C; and Ĉ is positive semidefinite (dampers only dissipate).
#[test]
fn dampers_on_the_sparse_path_equal_the_dense_path() {
    for links in [false, true] {
        let m = model(true, links);
        let extra: Vec<Dof> = if links {
            vec![Dof::new(RAIL_A, 3), Dof::new(RAIL_B, 3)]
        } else {
            vec![]
        };
        let c = cfg(boundary(&extra), vec![Dof::new(node_id(7, 3), 1)]);
        let sc = m.build_sparse("frame").unwrap();
        assert!(sc.has_damping());
        let (dense, sparse) = both(&m, &c);
        let nb = c.boundary.len();
        let (cd, cs) = (
            dense.reduced.c().expect("dense Ĉ"),
            sparse.reduced.c().expect("sparse Ĉ"),
        );
        assert_eq!((cs.nrows(), cs.ncols()), (nb + 31, nb + 31));
        let cbb = max_rel(&block(cd, nb), &block(cs, nb));
        assert!(cbb < 1e-9, "links {links}: C_bb {cbb:e}");
        let ce = max_rel(&expanded(&dense, cd), &expanded(&sparse, cs));
        assert!(ce < 1e-9, "links {links}: T Ĉ Tᵀ {ce:e}");
        if !links {
            // Without the coordinate change, T is over the unreduced component's coordinates.
            let full = m.build("frame").unwrap();
            let tb = sparse.transformation.subcols(0, nb).to_owned();
            let direct = tb.transpose() * full.c().unwrap() * &tb;
            let e = max_rel(&direct, &block(cs, nb));
            assert!(e < 1e-9, "[I; Ψ]ᵀ C [I; Ψ] {e:e}");
        }
        // Ĉ is symmetric positive semidefinite (dampers only dissipate).
        let ev = cs.self_adjoint_eigen(faer::Side::Lower).unwrap();
        let smax = (0..ev.S().dim()).map(|i| ev.S()[i]).fold(0.0, f64::max);
        for i in 0..ev.S().dim() {
            assert!(ev.S()[i] > -1e-10 * smax, "negative damping {}", ev.S()[i]);
        }
    }
}

/// A damping matrix on a DOF that has neither stiffness nor mass is refused by the sparse
/// builder as by the dense one, and a damping matrix of the wrong size names both sizes.
#[test]
fn bad_damping_matrices_are_refused() {
    let m = model(false, false);
    let (k, mm, dofs) = m.sparse_matrices().unwrap();
    let n = k.nrows();
    let small = faer::sparse::SparseColMat::<usize, f64>::try_new_from_triplets(
        n - 1,
        n - 1,
        &[faer::sparse::Triplet::new(0, 0, 1.0)],
    )
    .unwrap();
    let e = rotorvib_cms::SparseComponent::from_matrices_with_damping(
        "frame",
        k.clone(),
        mm.clone(),
        Some(small),
        dofs.clone(),
        &[],
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains(&format!("{}×{}", n - 1, n - 1)), "{e}");
    let negative = faer::sparse::SparseColMat::<usize, f64>::try_new_from_triplets(
        n,
        n,
        &[faer::sparse::Triplet::new(3, 3, -2.0)],
    )
    .unwrap();
    let e = rotorvib_cms::SparseComponent::from_matrices_with_damping(
        "frame",
        k,
        mm,
        Some(negative),
        dofs.clone(),
        &[],
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("row 4") && e.contains("negative"), "{e}");
}
