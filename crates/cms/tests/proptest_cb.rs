//! Property tests of the Craig–Bampton reduction on random spring–mass chains (seeded,
//! reproducible).
//!
//! A chain of `n` masses `m_i ∈ [0.5, 5]` kg on the x translations of grids 1…n, springs
//! `k_i ∈ [1e3, 1e5]` N/m between neighbours and, for a grounded chain, one to ground at grid 1.
//! The boundary is a random non-empty set of grids. The properties are theorems about the
//! reduction, checked against the unreduced model:
//!
//! - keeping every fixed-interface mode makes `T` square and invertible, so the reduced model
//!   has exactly the full model's eigenvalues;
//! - a truncated reduction is a Rayleigh–Ritz projection on `r` vectors, so by the Cauchy
//!   interlacing theorem `λ_i ≤ λ̂_i ≤ λ_{i+n−r}`;
//! - rigid translation (every boundary DOF moved by one, interior following through Ψ) carries
//!   the whole mass: `R̂ᵀ M̂ R̂ = Σ m_i`;
//! - at ω = 0 the reduction is exact: the boundary flexibility of the reduced model, `K̂_bb⁻¹`,
//!   is the boundary block of the full model's flexibility `(K⁻¹)_bb` (grounded chains).

use faer::Mat;
use faer::linalg::solvers::Solve;
use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence, RngSeed};
use rotorvib_cms::{
    CbConfig, Component, Dof, ModeSelection, ModesConfig, craig_bampton, normal_modes,
};

/// A chain: stiffness, mass, DOFs, masses.
struct Chain {
    k: Mat<f64>,
    m: Mat<f64>,
    dofs: Vec<Dof>,
    masses: Vec<f64>,
}

fn chain(masses: &[f64], springs: &[f64], ground: Option<f64>) -> Chain {
    let n = masses.len();
    let mut k = Mat::<f64>::zeros(n, n);
    for (i, &s) in springs.iter().enumerate() {
        k[(i, i)] += s;
        k[(i + 1, i + 1)] += s;
        k[(i, i + 1)] -= s;
        k[(i + 1, i)] -= s;
    }
    if let Some(g) = ground {
        k[(0, 0)] += g;
    }
    let m = Mat::<f64>::from_fn(n, n, |i, j| if i == j { masses[i] } else { 0.0 });
    Chain {
        k,
        m,
        dofs: (1..=n as u64).map(|g| Dof::new(g, 1)).collect(),
        masses: masses.to_vec(),
    }
}

/// Masses, springs, ground spring and boundary grid choices for a chain of 3 to 7 masses.
fn chain_strategy() -> impl Strategy<Value = (Vec<f64>, Vec<f64>, Option<f64>, Vec<bool>)> {
    (3usize..8).prop_flat_map(|n| {
        (
            proptest::collection::vec(0.5f64..5.0, n),
            proptest::collection::vec(1.0e3f64..1.0e5, n - 1),
            proptest::option::of(1.0e3f64..1.0e5),
            // At least one boundary grid and one interior grid.
            proptest::collection::vec(any::<bool>(), n)
                .prop_filter("a boundary and an interior", |b| {
                    b.iter().any(|&x| x) && b.iter().any(|&x| !x)
                }),
        )
    })
}

fn config() -> Config {
    Config {
        cases: 256,
        rng_seed: RngSeed::Fixed(0x00cb_2026_1214),
        failure_persistence: Some(Box::new(FileFailurePersistence::Off)),
        ..Config::default()
    }
}

fn reduce(c: &Chain, boundary: &[bool], modes: usize) -> rotorvib_cms::CbResult {
    let comp =
        Component::from_matrices("chain", c.k.clone(), c.m.clone(), c.dofs.clone(), &[]).unwrap();
    let cfg = CbConfig {
        boundary: c
            .dofs
            .iter()
            .zip(boundary)
            .filter(|(_, b)| **b)
            .map(|(d, _)| *d)
            .collect(),
        modes: ModeSelection::Count(modes),
        residual_dofs: vec![],
        rigid_threshold_hz: 1e-3,
    };
    craig_bampton(&comp, &cfg).unwrap()
}

fn eigenvalues(comp: &Component) -> Vec<f64> {
    normal_modes(
        comp,
        &ModesConfig {
            rigid_threshold_hz: 1e-3,
        },
    )
    .unwrap()
    .lambda
}

fn full_eigenvalues(c: &Chain) -> Vec<f64> {
    let comp =
        Component::from_matrices("chain", c.k.clone(), c.m.clone(), c.dofs.clone(), &[]).unwrap();
    eigenvalues(&comp)
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn all_modes_kept_reproduce_the_full_eigenvalues(
        (masses, springs, ground, boundary) in chain_strategy()
    ) {
        let c = chain(&masses, &springs, ground);
        let n_interior = boundary.iter().filter(|b| !**b).count();
        let cb = reduce(&c, &boundary, n_interior);
        prop_assert_eq!(cb.reduced.n_coords(), masses.len());
        let full = full_eigenvalues(&c);
        let red = eigenvalues(&cb.reduced);
        let scale = full.last().copied().unwrap();
        for (a, b) in full.iter().zip(&red) {
            prop_assert!((a - b).abs() <= 1e-9 * scale, "full {:?} reduced {:?}", full, red);
        }
    }

    #[test]
    fn truncated_eigenvalues_interlace_the_full_ones(
        (masses, springs, ground, boundary) in chain_strategy(), keep in 0usize..4
    ) {
        let c = chain(&masses, &springs, ground);
        let n = masses.len();
        let n_interior = boundary.iter().filter(|b| !**b).count();
        let keep = keep.min(n_interior);
        let cb = reduce(&c, &boundary, keep);
        let r = cb.reduced.n_coords();
        prop_assert_eq!(r, n - n_interior + keep);
        let full = full_eigenvalues(&c);
        let red = eigenvalues(&cb.reduced);
        prop_assert_eq!(red.len(), r);
        let tol = 1e-9 * full.last().copied().unwrap();
        for i in 0..r {
            prop_assert!(red[i] >= full[i] - tol, "λ̂_{} = {} below λ_{} = {}", i, red[i], i, full[i]);
            prop_assert!(red[i] <= full[i + n - r] + tol, "λ̂_{} = {} above λ_{} = {}", i, red[i], i + n - r, full[i + n - r]);
        }
    }

    #[test]
    fn rigid_translation_carries_the_whole_mass(
        (masses, springs, _ground, boundary) in chain_strategy(), keep in 0usize..3
    ) {
        // Free-free: the rigid translation is a motion of the boundary alone.
        let c = chain(&masses, &springs, None);
        let n_interior = boundary.iter().filter(|b| !**b).count();
        let cb = reduce(&c, &boundary, keep.min(n_interior));
        let nb = boundary.iter().filter(|b| **b).count();
        let mhat = cb.reduced.m();
        let mut rigid = 0.0;
        for i in 0..nb {
            for j in 0..nb {
                rigid += mhat[(i, j)];
            }
        }
        let total: f64 = c.masses.iter().sum();
        prop_assert!((rigid - total).abs() <= 1e-12 * total, "{} vs {}", rigid, total);
        // And the reduced stiffness does not resist it: K̂ R̂ = 0.
        let khat = cb.reduced.k();
        let kscale = springs.iter().cloned().fold(0.0, f64::max);
        for i in 0..cb.reduced.n_coords() {
            let row: f64 = (0..nb).map(|j| khat[(i, j)]).sum();
            prop_assert!(row.abs() <= 1e-9 * kscale, "K̂R̂ row {} = {}", i, row);
        }
    }

    #[test]
    fn static_condensation_is_exact_at_zero_frequency(
        (masses, springs, ground, boundary) in chain_strategy(), keep in 0usize..3
    ) {
        let ground = ground.unwrap_or(2.0e4);
        let c = chain(&masses, &springs, Some(ground));
        let n = masses.len();
        let n_interior = boundary.iter().filter(|b| !**b).count();
        let cb = reduce(&c, &boundary, keep.min(n_interior));
        let b_idx: Vec<usize> = (0..n).filter(|&i| boundary[i]).collect();
        let nb = b_idx.len();
        let flex = c.k.partial_piv_lu().solve(&Mat::<f64>::identity(n, n));
        let kbb = Mat::<f64>::from_fn(nb, nb, |i, j| cb.reduced.k()[(i, j)]);
        let red_flex = kbb.partial_piv_lu().solve(&Mat::<f64>::identity(nb, nb));
        let scale = (0..n).map(|i| flex[(i, i)]).fold(0.0, f64::max);
        for (a, &i) in b_idx.iter().enumerate() {
            for (b, &j) in b_idx.iter().enumerate() {
                prop_assert!((flex[(i, j)] - red_flex[(a, b)]).abs() <= 1e-10 * scale,
                    "flexibility ({}, {}): full {} reduced {}", i, j, flex[(i, j)], red_flex[(a, b)]);
            }
        }
        // The recovered interior motion under a boundary load is the full static solution.
        let t = &cb.transformation;
        let load = Mat::<f64>::from_fn(n, 1, |i, _| if i == b_idx[0] { 1.0 } else { 0.0 });
        let u_full = c.k.partial_piv_lu().solve(&load);
        let ub = Mat::<f64>::from_fn(nb, 1, |a, _| red_flex[(a, 0)]);
        let mut q = Mat::<f64>::zeros(t.ncols(), 1);
        for a in 0..nb {
            q[(a, 0)] = ub[(a, 0)];
        }
        let u_red = t * &q;
        for i in 0..n {
            prop_assert!((u_full[(i, 0)] - u_red[(i, 0)]).abs() <= 1e-10 * scale,
                "static displacement {}: full {} reduced {}", i, u_full[(i, 0)], u_red[(i, 0)]);
        }
    }
}
