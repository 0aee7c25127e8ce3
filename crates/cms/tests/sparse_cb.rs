//! The sparse Craig–Bampton path against the dense one and against closed forms.

mod common;
#[path = "common/fuselage.rs"]
mod fuselage;

use faer::Mat;
use faer::sparse::{SparseColMat, Triplet};
use fuselage::{fuselage, node_id};
use rotorvib_cms::{
    CbConfig, CmsError, Dof, ModeSelection, Node, SparseComponent, craig_bampton,
    craig_bampton_auto, craig_bampton_sparse,
};

fn no_progress() -> impl FnMut(rotorvib_cms::CbStage, usize, usize) {
    |_, _, _| {}
}

/// The fuselage frame as sparse matrices and as the dense component of the same matrices.
fn frame(rings: usize, per_ring: usize) -> (SparseComponent, rotorvib_cms::Component) {
    let model = fuselage(rings, per_ring, 0.3);
    let (k, m, dofs) = model.sparse_matrices().unwrap();
    let nodes: Vec<Node> = model.nodes.clone();
    let sc = SparseComponent::from_matrices("frame", k.clone(), m.clone(), dofs.clone(), &nodes)
        .unwrap();
    let dc =
        rotorvib_cms::Component::from_matrices("frame", k.to_dense(), m.to_dense(), dofs, &nodes)
            .unwrap();
    (sc, dc)
}

/// Every DOF of the nodes of ring 0 (the boundary of the tests): 6 × per_ring DOFs.
fn ring_boundary(per_ring: usize, comps: &[u8]) -> Vec<Dof> {
    (0..per_ring)
        .flat_map(|p| comps.iter().map(move |&c| Dof::new(node_id(0, p), c)))
        .collect()
}

fn cfg(boundary: Vec<Dof>, modes: ModeSelection, residual: Vec<Dof>) -> CbConfig {
    CbConfig {
        boundary,
        modes,
        residual_dofs: residual,
        rigid_threshold_hz: 1e-2,
    }
}

fn max_rel(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
    let scale = (0..a.ncols())
        .flat_map(|j| (0..a.nrows()).map(move |i| (i, j)))
        .fold(0.0f64, |s, (i, j)| s.max(a[(i, j)].abs()));
    let mut d = 0.0f64;
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            d = d.max((a[(i, j)] - b[(i, j)]).abs());
        }
    }
    d / scale
}

#[test]
fn sparse_path_equals_dense_path() {
    let (sc, dc) = frame(8, 10);
    assert_eq!(sc.n_coords(), 480);
    // 40 boundary DOFs: the translations and one rotation of ring 0.
    let c = cfg(
        ring_boundary(10, &[1, 2, 3, 4]),
        ModeSelection::Count(30),
        vec![],
    );
    let dense = craig_bampton(&dc, &c).unwrap();
    let (sparse, stats) = craig_bampton_sparse(&sc, &c, &mut no_progress()).unwrap();
    assert_eq!(sparse.n_modes, 30);
    assert_eq!(stats.sturm_count, sparse.fixed_interface_freq_hz.len());
    for (a, b) in dense
        .check
        .fixed_base_freq_hz
        .iter()
        .zip(&sparse.check.fixed_base_freq_hz)
    {
        assert!(
            (a - b).abs() <= 1e-9 * a,
            "fixed-interface frequency {a} vs {b}"
        );
    }
    // Every mode the sparse path reports (all those below its Sturm shift) is a dense mode.
    for (a, b) in dense
        .fixed_interface_freq_hz
        .iter()
        .zip(&sparse.fixed_interface_freq_hz)
    {
        assert!((a - b).abs() <= 1e-9 * a);
    }
    let nb = 40;
    // Boundary blocks do not depend on the mode basis.
    let kd = dense.reduced.k().subrows(0, nb).subcols(0, nb).to_owned();
    let ks = sparse.reduced.k().subrows(0, nb).subcols(0, nb).to_owned();
    assert!(max_rel(&kd, &ks) < 1e-9, "K_bb {}", max_rel(&kd, &ks));
    let md = dense.reduced.m().subrows(0, nb).subcols(0, nb).to_owned();
    let ms = sparse.reduced.m().subrows(0, nb).subcols(0, nb).to_owned();
    assert!(max_rel(&md, &ms) < 1e-9, "M_bb {}", max_rel(&md, &ms));
    // Modal blocks: diag(ω²) equal; M_bq M_qb is independent of the signs of the modes.
    for q in 0..30 {
        let (a, b) = (
            dense.reduced.k()[(nb + q, nb + q)],
            sparse.reduced.k()[(nb + q, nb + q)],
        );
        assert!((a - b).abs() <= 1e-9 * a);
    }
    let cross = |r: &rotorvib_cms::CbResult| {
        let mbq = r.reduced.m().subrows(0, nb).subcols(nb, 30).to_owned();
        &mbq * mbq.transpose()
    };
    assert!(max_rel(&cross(&dense), &cross(&sparse)) < 1e-8);
    // Same physical response: the transformations span the same space, so T Tᵀ restricted to
    // the boundary columns (the constraint modes Ψ) agrees.
    let psi_d = dense.transformation.subcols(0, nb).to_owned();
    let psi_s = sparse.transformation.subcols(0, nb).to_owned();
    assert!(max_rel(&psi_d, &psi_s) < 1e-9);
    assert!(
        stats.max_mode_residual < 1e-8,
        "{}",
        stats.max_mode_residual
    );
    // Mass checks agree.
    let (fd, fs) = (
        dense.check.full_mass.unwrap(),
        sparse.check.full_mass.unwrap(),
    );
    assert!((fd.mass_kg - fs.mass_kg).abs() < 1e-9 * fd.mass_kg);
    assert!(sparse.check.rigid_mass_rel_error.unwrap() < 1e-9);
}

#[test]
fn cutoff_selection_matches_dense() {
    let (sc, dc) = frame(6, 8);
    let c = cfg(
        ring_boundary(8, &[1, 2, 3, 4, 5, 6]),
        ModeSelection::CutoffHz(150.0),
        vec![],
    );
    let dense = craig_bampton(&dc, &c).unwrap();
    let (sparse, stats) = craig_bampton_sparse(&sc, &c, &mut no_progress()).unwrap();
    assert!(dense.n_modes > 3);
    assert_eq!(dense.n_modes, sparse.n_modes);
    assert!(stats.sturm_shift_hz > 150.0);
    for (a, b) in dense
        .check
        .fixed_base_freq_hz
        .iter()
        .zip(&sparse.check.fixed_base_freq_hz)
    {
        assert!((a - b).abs() <= 1e-9 * a);
    }
}

#[test]
fn auto_choice_gives_the_same_frequencies() {
    let (sc, _) = frame(5, 8);
    let c = cfg(
        ring_boundary(8, &[1, 2, 3]),
        ModeSelection::Count(10),
        vec![],
    );
    let (auto, stats) = craig_bampton_auto(&sc, &c, &mut no_progress()).unwrap();
    assert!(stats.is_none(), "240 DOFs are reduced densely");
    let (sparse, _) = craig_bampton_sparse(&sc, &c, &mut no_progress()).unwrap();
    for (a, b) in auto
        .check
        .fixed_base_freq_hz
        .iter()
        .zip(&sparse.check.fixed_base_freq_hz)
    {
        assert!((a - b).abs() <= 1e-9 * a);
    }
}

/// `copies` identical spring–mass chains of `len` masses, each held at its first mass: every
/// fixed-interface frequency of one chain appears `copies` times. Chain j has masses m_i = i
/// (i = 1..len) and springs k between neighbours.
fn chains(copies: usize, len: usize, k: f64) -> (SparseComponent, Vec<Dof>, Mat<f64>, Mat<f64>) {
    let n = copies * len;
    let mut kt = Vec::new();
    let mut mt = Vec::new();
    let mut kd = Mat::zeros(n, n);
    let mut md = Mat::zeros(n, n);
    for c in 0..copies {
        for i in 0..len {
            let a = c * len + i;
            mt.push(Triplet::new(a, a, (i + 1) as f64));
            md[(a, a)] = (i + 1) as f64;
            if i + 1 < len {
                let b = a + 1;
                for (r, s, v) in [(a, a, k), (b, b, k), (a, b, -k), (b, a, -k)] {
                    kt.push(Triplet::new(r, s, v));
                    kd[(r, s)] += v;
                }
            }
        }
    }
    let ks = SparseColMat::try_new_from_triplets(n, n, &kt).unwrap();
    let ms = SparseColMat::try_new_from_triplets(n, n, &mt).unwrap();
    let dofs: Vec<Dof> = (0..n).map(|a| Dof::new(a as u64 + 1, 1)).collect();
    let boundary: Vec<Dof> = (0..copies)
        .map(|c| Dof::new((c * len) as u64 + 1, 1))
        .collect();
    let sc = SparseComponent::from_matrices("chains", ks, ms, dofs, &[]).unwrap();
    (sc, boundary, kd, md)
}

#[test]
fn lanczos_finds_repeated_eigenvalues_beyond_the_block_size() {
    // 12 identical chains (multiplicity 12 > block size 8) of 30 masses.
    let (sc, boundary, kd, md) = chains(12, 30, 1e4);
    let c = cfg(boundary.clone(), ModeSelection::Count(30), vec![]);
    let (sparse, stats) = craig_bampton_sparse(&sc, &c, &mut no_progress()).unwrap();
    let dc = rotorvib_cms::Component::from_matrices(
        "chains",
        kd,
        md,
        (0..360).map(|a| Dof::new(a as u64 + 1, 1)).collect(),
        &[],
    )
    .unwrap();
    let dense = craig_bampton(&dc, &c).unwrap();
    // The lowest 30 are the first chain mode ×12, the second ×12 and 6 of the third.
    let f = &sparse.check.fixed_base_freq_hz;
    assert!((f[0] - f[11]).abs() <= 1e-9 * f[0]);
    assert!((f[12] - f[23]).abs() <= 1e-9 * f[12]);
    assert!(f[12] > f[11] * 1.5);
    for (a, b) in dense.check.fixed_base_freq_hz.iter().zip(f) {
        assert!((a - b).abs() <= 1e-9 * a, "{a} vs {b}");
    }
    // The Sturm shift lies above the whole third cluster (36 modes below it).
    assert_eq!(stats.sturm_count, 36);
}

#[test]
fn lanczos_separates_a_tight_cluster() {
    // Two chains whose springs differ by 1e-7: pairs of eigenvalues 1e-7 apart.
    let (sa, boundary, kd, md) = chains(2, 40, 1e4);
    let _ = sa;
    let n = 80;
    let mut kd = kd;
    for i in 40..n {
        for j in 40..n {
            kd[(i, j)] *= 1.0 + 1e-7;
        }
    }
    let dofs: Vec<Dof> = (0..n).map(|a| Dof::new(a as u64 + 1, 1)).collect();
    let ks = {
        let mut t = Vec::new();
        for j in 0..n {
            for i in 0..n {
                if kd[(i, j)] != 0.0 {
                    t.push(Triplet::new(i, j, kd[(i, j)]));
                }
            }
        }
        SparseColMat::try_new_from_triplets(n, n, &t).unwrap()
    };
    let ms = SparseColMat::try_new_from_triplets(
        n,
        n,
        &(0..n)
            .map(|a| Triplet::new(a, a, md[(a, a)]))
            .collect::<Vec<_>>(),
    )
    .unwrap();
    let sc = SparseComponent::from_matrices("pair", ks, ms, dofs.clone(), &[]).unwrap();
    let dc = rotorvib_cms::Component::from_matrices("pair", kd, md, dofs, &[]).unwrap();
    let c = cfg(boundary, ModeSelection::Count(10), vec![]);
    let dense = craig_bampton(&dc, &c).unwrap();
    let (sparse, _) = craig_bampton_sparse(&sc, &c, &mut no_progress()).unwrap();
    for (a, b) in dense
        .check
        .fixed_base_freq_hz
        .iter()
        .zip(&sparse.check.fixed_base_freq_hz)
    {
        assert!((a - b).abs() <= 1e-10 * a, "{a} vs {b}");
    }
    let f = &sparse.check.fixed_base_freq_hz;
    let split = (f[1] - f[0]) / f[0];
    assert!(split > 1e-8 && split < 1e-7, "{split}");
}

/// Static flexibility at a DOF of the reduced model with the boundary clamped:
/// `Σ_q r_q² / λ_q` over the modal and residual coordinates (K̂_qq is diagonal).
fn reduced_flexibility(r: &rotorvib_cms::CbResult, d: Dof, nb: usize) -> f64 {
    let row = r.reduced.recovery_row(d).unwrap();
    (nb..row.len())
        .map(|q| row[q] * row[q] / r.reduced.k()[(q, q)])
        .sum()
}

#[test]
fn residual_vectors_restore_the_static_flexibility() {
    let (sc, dc) = frame(8, 8);
    let boundary = ring_boundary(8, &[1, 2, 3, 4, 5, 6]);
    let load = Dof::new(node_id(7, 3), 2);
    // Exact flexibility g_iᵀ K_ii⁻¹ g_i from a dense solve of the clamped interior.
    let cols: Vec<usize> = (0..dc.n_coords())
        .filter(|&j| !boundary.iter().any(|d| dc.coord_index(*d) == Some(j)))
        .collect();
    let kii = Mat::from_fn(cols.len(), cols.len(), |a, b| dc.k()[(cols[a], cols[b])]);
    let li = cols
        .iter()
        .position(|&j| dc.coord_index(load) == Some(j))
        .unwrap();
    let mut g = Mat::zeros(cols.len(), 1);
    g[(li, 0)] = 1.0;
    let x = faer::linalg::solvers::Solve::solve(&kii.llt(faer::Side::Lower).unwrap(), &g);
    let exact = x[(li, 0)];
    let nb = boundary.len();
    let plain = cfg(boundary.clone(), ModeSelection::Count(10), vec![]);
    let (without, _) = craig_bampton_sparse(&sc, &plain, &mut no_progress()).unwrap();
    let with_cfg = cfg(boundary, ModeSelection::Count(10), vec![load]);
    let (with, _) = craig_bampton_sparse(&sc, &with_cfg, &mut no_progress()).unwrap();
    let e0 = (reduced_flexibility(&without, load, nb) - exact).abs() / exact;
    let e1 = (reduced_flexibility(&with, load, nb) - exact).abs() / exact;
    assert!(e0 > 1e-4, "truncation leaves a static error: {e0}");
    assert!(e1 < 1e-10, "residual vector makes it exact: {e1}");
    // Same as the dense path's residual vector.
    let dense = craig_bampton(&dc, &with_cfg).unwrap();
    let (a, b) = (dense.residual_freq_hz[0], with.residual_freq_hz[0]);
    assert!((a - b).abs() < 1e-9 * a);
}

#[test]
fn a_boundary_that_does_not_hold_the_interior_is_named() {
    let (sc, _) = frame(4, 6);
    // Only the x translations of ring 0: the frame can still turn and slide.
    let c = cfg(ring_boundary(6, &[1]), ModeSelection::Count(5), vec![]);
    match craig_bampton_sparse(&sc, &c, &mut no_progress()) {
        Err(CmsError::Singular { motion, .. }) => {
            assert!(motion.contains("does not hold the interior"), "{motion}")
        }
        other => panic!("expected a singular K_ii, got {other:?}"),
    }
}

#[test]
fn too_many_modes_is_an_error() {
    let (sc, boundary, _, _) = chains(2, 5, 1e3);
    let c = cfg(boundary, ModeSelection::Count(9), vec![]);
    assert!(matches!(
        craig_bampton_sparse(&sc, &c, &mut no_progress()),
        Err(CmsError::TooManyModes { available: 8, .. })
    ));
}

#[test]
fn asymmetric_sparse_matrix_is_rejected_with_its_place() {
    let t = [
        Triplet::new(0, 0, 2.0),
        Triplet::new(1, 1, 2.0),
        Triplet::new(0, 1, -1.0),
        Triplet::new(1, 0, -1.5),
    ];
    let k = SparseColMat::try_new_from_triplets(2, 2, &t).unwrap();
    let m = SparseColMat::try_new_from_triplets(
        2,
        2,
        &[Triplet::new(0, 0, 1.0), Triplet::new(1, 1, 1.0)],
    )
    .unwrap();
    let dofs = vec![Dof::new(1, 1), Dof::new(2, 1)];
    match SparseComponent::from_matrices("x", k, m, dofs, &[]) {
        Err(CmsError::Asymmetric {
            name: "K",
            row: 2,
            col: 1,
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
}

#[test]
fn files_read_sparse_go_through_the_sparse_path_and_agree_with_dense() {
    // 2304 DOFs (above the dense limit), written as Matrix Market and as sparse OP4.
    let model = fuselage(12, 32, 0.3);
    let (k, m, dofs) = model.sparse_matrices().unwrap();
    let full = |a: &SparseColMat<usize, f64>| {
        let mut t = rotorvib_io::Triplets::new(a.nrows(), a.ncols());
        for j in 0..a.ncols() {
            for (&i, &v) in a.row_idx_of_col_raw(j).iter().zip(a.val_of_col(j)) {
                t.entries.push((i, j, v));
            }
        }
        rotorvib_io::SparseMatrix::Real(t)
    };
    let dir = tempfile::tempdir().unwrap();
    let (kp, mp, op4) = (
        dir.path().join("k.mtx"),
        dir.path().join("m.mtx"),
        dir.path().join("km.op4"),
    );
    let sym = rotorvib_io::MmSymmetry::Symmetric;
    rotorvib_io::write_matrix_market_sparse(&kp, &full(&k), sym).unwrap();
    rotorvib_io::write_matrix_market_sparse(&mp, &full(&m), sym).unwrap();
    rotorvib_io::write_op4_sparse(
        &op4,
        &[("KAA", &full(&k)), ("MAA", &full(&m))],
        rotorvib_io::Op4WriteOptions {
            encoding: rotorvib_io::Op4Encoding::Ascii,
            storage: rotorvib_io::Op4Storage::Sparse,
            precision: rotorvib_io::Op4Precision::Double,
        },
    )
    .unwrap();
    let boundary: Vec<Dof> = [(3usize, 0usize), (3, 16), (9, 8), (9, 24)]
        .iter()
        .flat_map(|&(r, p)| (1..=6).map(move |c| Dof::new(node_id(r, p), c)))
        .collect();
    let c = cfg(boundary, ModeSelection::Count(30), vec![]);
    let mut freqs = Vec::new();
    for (ka, ma) in [
        (
            rotorvib_io::read_sparse_real(&kp, None),
            rotorvib_io::read_sparse_real(&mp, None),
        ),
        (
            rotorvib_io::read_sparse_real(&op4, Some("KAA")),
            rotorvib_io::read_sparse_real(&op4, Some("MAA")),
        ),
    ] {
        let sc = SparseComponent::from_matrices(
            "f",
            ka.unwrap(),
            ma.unwrap(),
            dofs.clone(),
            &model.nodes,
        )
        .unwrap();
        assert_eq!(sc.n_coords(), 2304);
        let (r, stats) = craig_bampton_auto(&sc, &c, &mut no_progress()).unwrap();
        let stats = stats.expect("above 2000 DOFs the sparse path is taken");
        assert!(stats.nnz_factor > 0 && stats.sturm_count >= 30);
        freqs.push(r.check.fixed_base_freq_hz.clone());
    }
    let dc =
        rotorvib_cms::Component::from_matrices("f", k.to_dense(), m.to_dense(), dofs, &model.nodes)
            .unwrap();
    let dense = craig_bampton(&dc, &c).unwrap();
    for f in &freqs {
        for (a, b) in dense.check.fixed_base_freq_hz.iter().zip(f) {
            assert!((a - b).abs() <= 1e-9 * a, "{a} vs {b}");
        }
    }
}
