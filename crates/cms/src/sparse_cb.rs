//! Craig–Bampton reduction of a large component whose K and M stay sparse from the files to the
//! reduced model.
//!
//! With boundary b and interior i:
//!
//! 1. one fill-reducing (AMD) symbolic analysis of the union pattern of `K_ii` and `M_ii`, and
//!    one numeric Cholesky factorisation `K_ii = L Lᵀ`;
//! 2. the constraint modes `Ψ = −K_ii⁻¹ K_ib` by one multi-right-hand-side solve;
//! 3. the fixed-interface modes by shift-invert block Lanczos on that same factorisation
//!    (operator `K_ii⁻¹ M_ii`, full reorthogonalisation in M);
//! 4. a Sturm-sequence check: the inertia of `K_ii − σ M_ii` from a Bunch–Kaufman `L B Lᵀ`,
//!    σ in the gap above the last kept mode, must count exactly the modes found below σ (a
//!    missed mode makes the basis grow until it is found);
//! 5. the reduced pair from sparse–dense products only (`K_bi Ψ`, `M_ii Ψ`, `Φᵀ M_ib`), never
//!    a dense n × n matrix.
//!
//! Memory is `O(nnz(L) + n_i·(modes + boundary + Lanczos basis))`. Components up to
//! [`DENSE_CB_MAX_DOFS`] coordinates go through the dense [`crate::craig_bampton`] instead
//! ([`craig_bampton_auto`] chooses).

use crate::cb::{
    DampingProduct, ReducedParts, boundary_centroid, finish_reduction, is_dependent,
    residual_loads, residual_vectors, split_boundary,
};
use crate::component::{ASYMMETRY_TOL, AUTOSPC_TOL, MassProperties};
use crate::lanczos::{BlockLanczos, LanczosError, true_residual};
use crate::linalg::{MASSLESS_TOL, rigid_row};
use crate::spfactor::{Csc, FactorError, SymPair, spmm, spmm_t, sub_dense, sub_sparse};
use crate::{CbConfig, CbResult, CmsError, Component, Coord, Dof, DofStatus, ModeSelection, Node};
use faer::sparse::{SparseColMat, SparseColMatRef, SymbolicSparseColMat};
use faer::{Mat, MatRef};
use std::f64::consts::PI;

/// Components with at most this many coordinates are reduced densely by
/// [`craig_bampton_auto`] (a dense symmetric eigensolver is then faster than Lanczos and gives
/// every fixed-interface frequency); larger ones by the sparse path.
pub const DENSE_CB_MAX_DOFS: usize = 2000;

/// Block size of the Lanczos iteration (clusters of up to this many equal eigenvalues are
/// found in one block; larger ones through the random refill of vanishing directions).
const LANCZOS_BLOCK: usize = 8;

/// Relative residual `‖K⁻¹M x − θ x‖_M / θ` at which a Ritz pair counts as converged.
const LANCZOS_TOL: f64 = 1e-10;

/// A component given by sparse K and M (both triangles stored), an optional sparse viscous
/// damping C of discrete dampers, and a DOF map (with the rigid links of an element model:
/// [`crate::Model::build_sparse`]).
#[derive(Debug, Clone)]
pub struct SparseComponent {
    /// DOF map, recovery rows, geometry and report (its dense K and M are empty).
    meta: Component,
    k: Csc,
    m: Csc,
    c: Option<Csc>,
}

/// A stage of the sparse reduction, for progress reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CbStage {
    /// Ordering (AMD), symbolic analysis and Cholesky factorisation of `K_ii`.
    Factorization,
    /// `Ψ = −K_ii⁻¹ K_ib`.
    ConstraintModes,
    /// Shift-invert block Lanczos (progress: converged modes of those wanted).
    Lanczos,
    /// Inertia of `K_ii − σM_ii`.
    SturmCheck,
    /// Residual vectors, reduced matrices and checks.
    Assembly,
}

impl std::fmt::Display for CbStage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            CbStage::Factorization => "factorisation",
            CbStage::ConstraintModes => "constraint modes",
            CbStage::Lanczos => "Lanczos",
            CbStage::SturmCheck => "Sturm check",
            CbStage::Assembly => "assembly",
        })
    }
}

/// What the sparse path did, for the check report.
#[derive(Debug, Clone, PartialEq)]
pub struct SparseCbStats {
    /// Interior DOFs.
    pub n_interior: usize,
    /// Stored entries of `K_ii` (lower triangle and diagonal, union with `M_ii`'s pattern).
    pub nnz_interior: usize,
    /// Stored entries of the Cholesky factor L (after the AMD ordering).
    pub nnz_factor: usize,
    /// Size of the final Lanczos basis.
    pub lanczos_dim: usize,
    /// Block solves with the factorisation in the Lanczos iteration.
    pub lanczos_solves: usize,
    /// The Sturm shift σ, as a frequency `√σ / 2π`, Hz.
    pub sturm_shift_hz: f64,
    /// Negative eigenvalues of `K_ii − σ M_ii` (fixed-interface modes below the shift).
    pub sturm_count: usize,
    /// Sturm checks made (more than one when a mode had been missed and was then found).
    pub sturm_checks: usize,
    /// `max ‖K_ii φ − λ M_ii φ‖ / ‖λ M_ii φ‖` over the kept modes.
    pub max_mode_residual: f64,
}

fn nonfinite(name: &'static str, a: SparseColMatRef<'_, usize, f64>) -> Result<(), CmsError> {
    for j in 0..a.ncols() {
        for (&i, v) in a.row_idx_of_col_raw(j).iter().zip(a.val_of_col(j)) {
            if !v.is_finite() {
                return Err(CmsError::NonFinite {
                    name,
                    row: i + 1,
                    col: j + 1,
                });
            }
        }
    }
    Ok(())
}

/// The transpose of a CSC matrix (sorted columns).
fn transpose(a: SparseColMatRef<'_, usize, f64>) -> Csc {
    let (nr, nc) = (a.nrows(), a.ncols());
    let mut cnt = vec![0usize; nr + 1];
    for j in 0..nc {
        for &i in a.row_idx_of_col_raw(j) {
            cnt[i + 1] += 1;
        }
    }
    for i in 0..nr {
        cnt[i + 1] += cnt[i];
    }
    let nnz = cnt[nr];
    let mut rows = vec![0usize; nnz];
    let mut vals = vec![0.0; nnz];
    let mut next = cnt.clone();
    for j in 0..nc {
        for (&i, &v) in a.row_idx_of_col_raw(j).iter().zip(a.val_of_col(j)) {
            rows[next[i]] = j;
            vals[next[i]] = v;
            next[i] += 1;
        }
    }
    SparseColMat::new(
        SymbolicSparseColMat::new_checked(nc, nr, cnt, None, rows),
        vals,
    )
}

/// `(A + Aᵀ)/2` and the largest relative asymmetry `|a_ij − a_ji| / max|a|` with its place.
pub(crate) fn symmetrized(a: SparseColMatRef<'_, usize, f64>) -> (Csc, f64, usize, usize) {
    let n = a.ncols();
    let at = transpose(a);
    let amax = a.val().iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut col_ptr = Vec::with_capacity(n + 1);
    let mut rows = Vec::with_capacity(a.compute_nnz());
    let mut vals = Vec::with_capacity(a.compute_nnz());
    col_ptr.push(0);
    let mut worst = (0.0f64, 0usize, 0usize);
    for j in 0..n {
        let (ar, av) = (a.row_idx_of_col_raw(j), a.val_of_col(j));
        let (tr, tv) = (at.row_idx_of_col_raw(j), at.val_of_col(j));
        let (mut x, mut y) = (0, 0);
        while x < ar.len() || y < tr.len() {
            let ra = ar.get(x).copied().unwrap_or(usize::MAX);
            let rt = tr.get(y).copied().unwrap_or(usize::MAX);
            let r = ra.min(rt);
            let va = if ra == r { av[x] } else { 0.0 };
            let vt = if rt == r { tv[y] } else { 0.0 };
            if ra == r {
                x += 1;
            }
            if rt == r {
                y += 1;
            }
            if amax > 0.0 {
                let d = (va - vt).abs() / amax;
                if d > worst.0 {
                    worst = (d, r.max(j), r.min(j));
                }
            }
            rows.push(r);
            vals.push(0.5 * (va + vt));
        }
        col_ptr.push(rows.len());
    }
    let s = SparseColMat::new(
        SymbolicSparseColMat::new_checked(n, n, col_ptr, None, rows),
        vals,
    );
    (s, worst.0, worst.1, worst.2)
}

fn diagonal(a: SparseColMatRef<'_, usize, f64>) -> Vec<f64> {
    (0..a.ncols())
        .map(|j| {
            let r = a.row_idx_of_col_raw(j);
            match r.binary_search(&j) {
                Ok(p) => a.val_of_col(j)[p],
                Err(_) => 0.0,
            }
        })
        .collect()
}

impl SparseComponent {
    /// A component from sparse assembled matrices (both triangles stored, as the sparse
    /// readers return them), the DOF of each row, and the node coordinates (empty if unknown).
    /// The checks are those of [`Component::from_matrices`]: shape, finiteness, symmetry to
    /// 1e-6 relative (the small asymmetry of printed files removed by `(A + Aᵀ)/2` and
    /// reported), DOFs with neither stiffness nor mass removed and reported; nothing is made
    /// dense.
    ///
    /// # Errors
    /// As [`Component::from_matrices`].
    pub fn from_matrices(
        name: &str,
        k: SparseColMat<usize, f64>,
        m: SparseColMat<usize, f64>,
        dofs: Vec<Dof>,
        nodes: &[Node],
    ) -> Result<SparseComponent, CmsError> {
        Self::from_matrices_with_damping(name, k, m, None, dofs, nodes)
    }

    /// As [`SparseComponent::from_matrices`], with the viscous damping matrix C of discrete
    /// dampers (N·s/m, N·m·s/rad; NASTRAN's `BAA`) on the same rows: checked like K (square,
    /// the same size, finite, symmetric to 1e-6 relative, non-negative diagonal), carried
    /// through the reduction as `Ĉ = TᵀCT` by sparse products.
    ///
    /// # Errors
    /// As [`Component::from_matrices`]; [`CmsError::BadValue`] for a damping matrix of another
    /// size or with a negative diagonal entry (naming its row); [`CmsError::Component`] for
    /// damping on a DOF with neither stiffness nor mass.
    pub fn from_matrices_with_damping(
        name: &str,
        k: SparseColMat<usize, f64>,
        m: SparseColMat<usize, f64>,
        c: Option<SparseColMat<usize, f64>>,
        dofs: Vec<Dof>,
        nodes: &[Node],
    ) -> Result<SparseComponent, CmsError> {
        let n =
            crate::component::check_square_pair((k.nrows(), k.ncols()), (m.nrows(), m.ncols()))?;
        let geo = crate::component::check_dofs_and_nodes(n, &dofs, nodes)?;
        nonfinite("K", k.as_ref())?;
        nonfinite("M", m.as_ref())?;
        let (k, ka, ki, kj) = symmetrized(k.as_ref());
        if ka > ASYMMETRY_TOL {
            return Err(CmsError::Asymmetric {
                name: "K",
                row: ki + 1,
                col: kj + 1,
                rel_diff: ka,
            });
        }
        let (m, ma, mi, mj) = symmetrized(m.as_ref());
        if ma > ASYMMETRY_TOL {
            return Err(CmsError::Asymmetric {
                name: "M",
                row: mi + 1,
                col: mj + 1,
                rel_diff: ma,
            });
        }
        let c = match c {
            None => None,
            Some(c) => {
                if (c.nrows(), c.ncols()) != (n, n) {
                    return Err(CmsError::BadValue {
                        what: "damping matrix C".into(),
                        reason: format!(
                            "it is {}×{}, but K and M are {n}×{n}",
                            c.nrows(),
                            c.ncols()
                        ),
                    });
                }
                nonfinite("C", c.as_ref())?;
                let (c, ca, ci, cj) = symmetrized(c.as_ref());
                if ca > ASYMMETRY_TOL {
                    return Err(CmsError::Asymmetric {
                        name: "C",
                        row: ci + 1,
                        col: cj + 1,
                        rel_diff: ca,
                    });
                }
                if let Some((j, v)) = diagonal(c.as_ref())
                    .into_iter()
                    .enumerate()
                    .find(|&(_, v)| v < 0.0)
                {
                    return Err(CmsError::BadValue {
                        what: format!("damping matrix C, row {} (dof {})", j + 1, dofs[j]),
                        reason: format!(
                            "diagonal entry {v} is negative; a damper dissipates energy"
                        ),
                    });
                }
                Some(c)
            }
        };
        let rows = (0..n).map(|j| vec![(j, 1.0)]).collect();
        let status = vec![DofStatus::Kept; n];
        Self::prepare(
            name,
            (k, m, c),
            dofs.clone(),
            dofs,
            rows,
            status,
            geo,
            (Vec::new(), Vec::new()),
            (ka, ma),
        )
    }

    /// Shared tail of the builders: removes DOFs with neither stiffness nor mass (a physical
    /// DOF whose recovery row touches one is removed too) and reports them. `kmc` are
    /// symmetric; `coords_dofs[j]` labels their column j; `rows[p]` expresses `phys[p]` over
    /// those columns; `constrained` are the fixed and rigid-link dependent DOFs; `asym` the
    /// asymmetry removed from K and M.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn prepare(
        name: &str,
        kmc: (Csc, Csc, Option<Csc>),
        coords_dofs: Vec<Dof>,
        phys: Vec<Dof>,
        rows: Vec<Vec<(usize, f64)>>,
        mut status: Vec<DofStatus>,
        geo: std::collections::BTreeMap<u64, [f64; 3]>,
        constrained: (Vec<Dof>, Vec<Dof>),
        asym: (f64, f64),
    ) -> Result<SparseComponent, CmsError> {
        let (k, m, c) = kmc;
        nonfinite("K", k.as_ref())?;
        nonfinite("M", m.as_ref())?;
        let n = k.nrows();
        let kd = diagonal(k.as_ref());
        let md = diagonal(m.as_ref());
        let kmax = kd.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let mmax = md.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let no_k = |j: usize| kd[j].abs() <= AUTOSPC_TOL * kmax;
        let no_m = |j: usize| md[j].abs() <= MASSLESS_TOL * mmax;
        let keep: Vec<usize> = (0..n).filter(|&j| !(no_k(j) && no_m(j))).collect();
        let mut new_index = vec![usize::MAX; n];
        for (r, &j) in keep.iter().enumerate() {
            new_index[j] = r;
        }
        // A damper on a DOF with neither stiffness nor mass would make it a first-order
        // coordinate, which the modal model cannot carry: say so rather than drop the damper.
        if let Some(c) = &c
            && let Some((j, _)) = diagonal(c.as_ref())
                .into_iter()
                .enumerate()
                .find(|&(j, v)| v != 0.0 && new_index[j] == usize::MAX)
        {
            return Err(CmsError::Component {
                name: name.to_string(),
                reason: format!(
                    "dof {} carries damping but neither stiffness nor mass; give it a stiffness or a mass",
                    coords_dofs[j]
                ),
            });
        }
        let removed: Vec<Dof> = (0..n)
            .filter(|&j| new_index[j] == usize::MAX)
            .map(|j| coords_dofs[j])
            .collect();
        let (k, m, c) = if removed.is_empty() {
            (k, m, c)
        } else {
            let cut = |a: &Csc| sub_sparse(a.as_ref(), &new_index, keep.len(), &keep);
            (cut(&k), cut(&m), c.as_ref().map(cut))
        };
        let massless: Vec<Dof> = keep
            .iter()
            .filter(|&&j| md[j] <= MASSLESS_TOL * mmax || mmax == 0.0)
            .map(|&j| coords_dofs[j])
            .collect();
        let mut new_rows = Vec::with_capacity(rows.len());
        for (p, row) in rows.into_iter().enumerate() {
            let mut nr = Vec::with_capacity(row.len());
            for (j, v) in row {
                if new_index[j] == usize::MAX {
                    if v != 0.0 {
                        status[p] = DofStatus::Removed;
                    }
                } else {
                    nr.push((new_index[j], v));
                }
            }
            if status[p] == DofStatus::Removed {
                nr.clear();
            }
            new_rows.push(nr);
        }
        let coords = keep
            .iter()
            .map(|&j| Coord::Physical(coords_dofs[j]))
            .collect();
        let phys_index = phys.iter().enumerate().map(|(i, d)| (*d, i)).collect();
        let meta = Component {
            name: name.to_string(),
            k: Mat::zeros(0, 0),
            m: Mat::zeros(0, 0),
            c: None,
            coords,
            nodes: geo,
            phys,
            phys_index,
            rows: new_rows,
            status,
            basis: None,
            report: crate::PrepReport {
                removed,
                massless,
                fixed: constrained.0,
                dependent: constrained.1,
                k_asymmetry: asym.0,
                m_asymmetry: asym.1,
            },
        };
        Ok(SparseComponent { meta, k, m, c })
    }

    /// The component with rigid-link dependent DOFs of `dofs` made coordinates, each in place
    /// of one coordinate it depends on (the same pivots and `q = E q'` as the dense path, see
    /// [`crate::craig_bampton`]): `K' = EᵀKE`, `M' = EᵀME`, `C' = EᵀCE` by sparse products
    /// (E differs from the identity only in p sparse rows), and every recovery row `r`
    /// becomes `r E`, so nothing n × n is formed.
    fn with_dependent_coords(&self, dofs: &[Dof]) -> Result<SparseComponent, CmsError> {
        let Some(swap) = self.meta.dependent_swap(dofs)? else {
            return Ok(self.clone());
        };
        let n = self.meta.coords.len();
        let mut erow: Vec<Option<Vec<(usize, f64)>>> = vec![None; n];
        for (k, &pk) in swap.pivots.iter().enumerate() {
            erow[pk] = Some(
                (0..n)
                    .filter(|&j| swap.w[(k, j)] != 0.0)
                    .map(|j| (j, swap.w[(k, j)]))
                    .collect(),
            );
        }
        let unit = |i: usize| -> std::borrow::Cow<'_, [(usize, f64)]> {
            match &erow[i] {
                Some(r) => std::borrow::Cow::Borrowed(r.as_slice()),
                None => std::borrow::Cow::Owned(vec![(i, 1.0)]),
            }
        };
        let congruence = |a: &Csc| -> Csc {
            let mut trip = Vec::with_capacity(a.compute_nnz());
            for j in 0..n {
                let ej = unit(j);
                for (&i, &v) in a.row_idx_of_col_raw(j).iter().zip(a.val_of_col(j)) {
                    for &(r, er) in unit(i).iter() {
                        for &(c, ec) in ej.iter() {
                            trip.push(faer::sparse::Triplet::new(r, c, er * v * ec));
                        }
                    }
                }
            }
            let out = SparseColMat::try_new_from_triplets(n, n, &trip)
                .expect("congruence indices lie inside the matrix");
            symmetrized(out.as_ref()).0
        };
        let mut meta = self.meta.clone();
        for (k, &pk) in swap.pivots.iter().enumerate() {
            meta.coords[pk] = Coord::Physical(swap.new_dofs[k]);
        }
        for row in meta.rows.iter_mut() {
            if row.iter().all(|&(j, _)| erow[j].is_none()) {
                continue;
            }
            let mut acc: std::collections::BTreeMap<usize, f64> = Default::default();
            for &(j, v) in row.iter() {
                for &(c, e) in unit(j).iter() {
                    *acc.entry(c).or_insert(0.0) += v * e;
                }
            }
            *row = acc.into_iter().collect();
        }
        Ok(SparseComponent {
            meta,
            k: congruence(&self.k),
            m: congruence(&self.m),
            c: self.c.as_ref().map(congruence),
        })
    }

    /// Number of coordinates (DOFs kept).
    pub fn n_coords(&self) -> usize {
        self.k.nrows()
    }

    /// Stored entries of K and of M (both triangles).
    pub fn nnz(&self) -> (usize, usize) {
        (self.k.compute_nnz(), self.m.compute_nnz())
    }

    /// What preparation found (removed and massless DOFs, asymmetry).
    pub fn report(&self) -> &crate::PrepReport {
        &self.meta.report
    }

    /// True when the component carries discrete dampers (a damping matrix C).
    pub fn has_damping(&self) -> bool {
        self.c.is_some()
    }

    /// The same component with dense K, M and C (for small components).
    pub fn to_dense(&self) -> Component {
        let mut c = self.meta.clone();
        c.k = self.k.to_dense();
        c.m = self.m.to_dense();
        c.c = self.c.as_ref().map(|x| x.to_dense());
        c
    }

    fn rigid_vectors(&self, p: [f64; 3]) -> Option<Mat<f64>> {
        let coords = self.meta.coords();
        let mut r = Mat::zeros(coords.len(), 6);
        for (i, c) in coords.iter().enumerate() {
            if let Coord::Physical(d) = c {
                let x = self.meta.node_xyz(d.grid)?;
                let row = rigid_row(d.component, x, p);
                for j in 0..6 {
                    r[(i, j)] = row[j];
                }
            }
        }
        Some(r)
    }

    fn mass_about(&self, p: [f64; 3]) -> Option<MassProperties> {
        let r = self.rigid_vectors(p)?;
        let mr = spmm(self.m.as_ref(), r.as_ref());
        let rm = r.transpose() * &mr;
        let mut a = [[0.0; 6]; 6];
        for i in 0..6 {
            for j in 0..6 {
                a[i][j] = 0.5 * (rm[(i, j)] + rm[(j, i)]);
            }
        }
        Some(MassProperties::from_rigid_mass(a))
    }
}

/// Craig–Bampton by the dense path when the component has at most [`DENSE_CB_MAX_DOFS`]
/// coordinates, by the sparse path ([`craig_bampton_sparse`]) otherwise; the statistics are
/// those of the sparse path (`None` for the dense one).
///
/// # Errors
/// As [`crate::craig_bampton`] and [`craig_bampton_sparse`].
pub fn craig_bampton_auto(
    component: &SparseComponent,
    cfg: &CbConfig,
    progress: &mut dyn FnMut(CbStage, usize, usize),
) -> Result<(CbResult, Option<SparseCbStats>), CmsError> {
    if component.n_coords() <= DENSE_CB_MAX_DOFS {
        let dense = component.to_dense();
        Ok((crate::craig_bampton(&dense, cfg)?, None))
    } else {
        let (r, s) = craig_bampton_sparse(component, cfg, progress)?;
        Ok((r, Some(s)))
    }
}

/// Where to put the Sturm shift: the gap above the `nk` lowest of the converged eigenvalues
/// `lam` (ascending, a converged prefix), and not below `floor` (the cutoff, so that the
/// count proves that no mode below the cutoff was missed). Returns `(σ, modes expected below
/// σ)`, or `None` when more converged eigenvalues are needed to find a gap.
fn sturm_shift(lam: &[f64], nk: usize, all_found: bool, floor: f64) -> Option<(f64, usize)> {
    if nk == 0 {
        return match lam.first() {
            Some(&l) => Some((0.5 * (floor.min(l) + l), 0)),
            None if all_found => Some((floor.max(1.0), 0)),
            None => None,
        };
    }
    let mut j = nk;
    while j < lam.len() && lam[j] - lam[j - 1] <= 1e-6 * lam[j].abs() {
        j += 1;
    }
    if j < lam.len() {
        Some((0.5 * (lam[j - 1].max(floor.min(lam[j])) + lam[j]), j))
    } else if all_found {
        Some((
            2.0 * lam[lam.len() - 1].max(floor).max(f64::MIN_POSITIVE),
            lam.len(),
        ))
    } else {
        None
    }
}

/// Sparse Craig–Bampton reduction (see the module documentation). The result has the same
/// form as [`crate::craig_bampton`]'s; its `fixed_interface_freq_hz` lists the modes computed
/// (every mode below the Sturm shift, which lies just above the last kept one), not every mode
/// of the interior. `progress(stage, done, total)` is called as the work proceeds.
///
/// # Errors
/// [`CmsError::UnknownDof`]; [`CmsError::Singular`] naming a DOF where the factorisation of
/// `K_ii` failed (the boundary does not hold the interior); [`CmsError::TooManyModes`];
/// [`CmsError::BadValue`] for a bad cutoff; [`CmsError::Eigen`] when the iteration does not
/// converge or the Sturm count contradicts it.
pub fn craig_bampton_sparse(
    component: &SparseComponent,
    cfg: &CbConfig,
    progress: &mut dyn FnMut(CbStage, usize, usize),
) -> Result<(CbResult, SparseCbStats), CmsError> {
    // Rigid-link dependent boundary DOFs become coordinates in place of independent ones.
    let swapped;
    let component = if cfg
        .boundary
        .iter()
        .any(|d| is_dependent(&component.meta, *d))
    {
        swapped = component.with_dependent_coords(&cfg.boundary)?;
        &swapped
    } else {
        component
    };
    let meta = &component.meta;
    let name = meta.name().to_string();
    let (b, i) = split_boundary(meta, &cfg.boundary)?;
    if let ModeSelection::CutoffHz(f) = cfg.modes
        && !(f.is_finite() && f >= 0.0)
    {
        return Err(CmsError::BadValue {
            what: format!("craig-bampton of `{name}`"),
            reason: format!("cutoff must be a non-negative frequency in Hz, got {f}"),
        });
    }
    let n = meta.n_coords();
    let ni = i.len();
    let mut imap = vec![usize::MAX; n];
    for (a, &j) in i.iter().enumerate() {
        imap[j] = a;
    }
    let mut bmap = vec![usize::MAX; n];
    for (a, &j) in b.iter().enumerate() {
        bmap[j] = a;
    }
    let (k, m) = (component.k.as_ref(), component.m.as_ref());
    let kii = sub_sparse(k, &imap, ni, &i);
    let mii = sub_sparse(m, &imap, ni, &i);
    let kib = sub_sparse(k, &imap, ni, &b);
    let mib = sub_sparse(m, &imap, ni, &b);
    let ilabel = |a: usize| meta.coords()[i[a]].to_string();
    let oom = |what: &str| CmsError::Component {
        name: name.clone(),
        reason: format!("cannot reserve the memory for {what}"),
    };

    // 1. Factorisation.
    progress(CbStage::Factorization, 0, 1);
    let pair = SymPair::new(kii.as_ref(), mii.as_ref()).map_err(|_| oom("the ordering"))?;
    let factor = pair.cholesky(0.0).map_err(|e| match e {
        FactorError::NotDefinite(a) => CmsError::Singular {
            component: name.clone(),
            context: "interior stiffness K_ii".into(),
            motion: format!(
                "the boundary does not hold the interior: the Cholesky factorisation met a non-positive pivot at {} (a mechanism or rigid-body motion reaches it)",
                ilabel(a)
            ),
        },
        FactorError::OutOfMemory => oom("the factor of K_ii"),
    })?;
    progress(CbStage::Factorization, 1, 1);

    // 2. Constraint modes.
    progress(CbStage::ConstraintModes, 0, 1);
    let mut psi = sub_dense(k, &imap, ni, &b);
    factor.solve_in_place(psi.as_mut());
    psi *= faer::Scale(-1.0);
    progress(CbStage::ConstraintModes, 1, 1);

    // 3–4. Lanczos and the Sturm check.
    let massive = diagonal(mii.as_ref()).iter().filter(|&&v| v > 0.0).count();
    let mut want = match cfg.modes {
        ModeSelection::Count(c) => {
            if c > massive {
                return Err(CmsError::TooManyModes {
                    component: name,
                    requested: c,
                    available: massive,
                });
            }
            c + 1
        }
        ModeSelection::CutoffHz(_) => 20,
    }
    .min(ni);
    let lam_cut = match cfg.modes {
        ModeSelection::CutoffHz(f) => Some((2.0 * PI * f).powi(2)),
        ModeSelection::Count(_) => None,
    };
    let mut lz = BlockLanczos::new(&factor, mii.as_ref(), LANCZOS_BLOCK, LANCZOS_TOL);
    let mut sturm_checks = 0usize;
    // Basis size allowed before the wanted modes must have converged; grown when they have not.
    let mut budget = (3 * want + 4 * LANCZOS_BLOCK).min(ni);
    let (nk, lam_found, sigma, sturm_count) = loop {
        budget = budget.max(3 * want + 4 * LANCZOS_BLOCK).min(ni);
        let target = want;
        let mut done = |p: &crate::lanczos::RitzPairs| {
            let pc = p.converged.iter().take_while(|&&c| c).count();
            match lam_cut {
                None => pc >= target.min(p.lambda.len()) && pc >= target.min(massive),
                Some(lc) => {
                    pc >= target.min(massive)
                        && (pc == massive || p.lambda[..pc].iter().any(|&l| l > lc))
                }
            }
        };
        progress(CbStage::Lanczos, 0, want);
        let pairs = match lz.run(budget, &mut done, &mut |c, _| {
            progress(CbStage::Lanczos, c.min(target), target)
        }) {
            Ok(p) => p,
            Err(LanczosError::NotConverged { dim, .. }) if dim < ni => {
                // Allow a larger basis.
                budget += (budget / 2).max(4 * LANCZOS_BLOCK);
                continue;
            }
            Err(_) => {
                return Err(CmsError::Eigen {
                    component: name.clone(),
                });
            }
        };
        let pc = pairs.converged.iter().take_while(|&&c| c).count();
        let lam: Vec<f64> = pairs.lambda[..pc].to_vec();
        let all_found = pc >= massive || lz.dim() >= ni;
        let nk = match cfg.modes {
            ModeSelection::Count(c) => c,
            ModeSelection::CutoffHz(f) => {
                let lc = (2.0 * PI * f).powi(2);
                lam.iter().filter(|&&l| l <= lc).count()
            }
        };
        let Some((sigma, expect)) = sturm_shift(&lam, nk, all_found, lam_cut.unwrap_or(0.0)) else {
            want = pc + LANCZOS_BLOCK;
            continue;
        };
        progress(CbStage::SturmCheck, 0, 1);
        sturm_checks += 1;
        let inertia = pair
            .inertia(sigma)
            .map_err(|_| oom("the Sturm check factor"))?;
        progress(CbStage::SturmCheck, 1, 1);
        if inertia.negative == expect {
            break (nk, lam[..expect].to_vec(), sigma, inertia.negative);
        }
        if inertia.negative > expect && sturm_checks < 6 && lz.dim() < ni {
            // A mode below σ was missed: grow the basis until it converges.
            want = inertia.negative + 1 + LANCZOS_BLOCK;
            continue;
        }
        return Err(CmsError::Eigen {
            component: name.clone(),
        });
    };
    let (lam_k, phik) = lz.vectors(nk).map_err(|_| CmsError::Eigen {
        component: name.clone(),
    })?;
    let max_mode_residual = true_residual(kii.as_ref(), mii.as_ref(), &lam_k, phik.as_ref());
    let stats = SparseCbStats {
        n_interior: ni,
        nnz_interior: pair.pattern_nnz(),
        nnz_factor: pair.factor_nnz(),
        lanczos_dim: lz.dim(),
        lanczos_solves: lz.steps,
        sturm_shift_hz: sigma.max(0.0).sqrt() / (2.0 * PI),
        sturm_count,
        sturm_checks,
        max_mode_residual,
    };
    drop(lz);

    // 5. Residual vectors, reduced blocks and checks.
    progress(CbStage::Assembly, 0, 1);
    let (loads, mut notes) = residual_loads(meta, cfg, &i)?;
    let solve = |x: MatRef<'_, f64>| {
        let mut y = x.to_owned();
        factor.solve_in_place(y.as_mut());
        y
    };
    let (xr, lam_r) = residual_vectors(
        &name,
        loads,
        &solve,
        &|x| spmm(kii.as_ref(), x),
        &|x| spmm(mii.as_ref(), x),
        phik.as_ref(),
        &mut notes,
    )?;
    let nq = nk + xr.ncols();
    let phiq = Mat::from_fn(ni, nq, |r, c| {
        if c < nk {
            phik[(r, c)]
        } else {
            xr[(r, c - nk)]
        }
    });
    drop(phik);
    drop(xr);
    let mut lam = lam_k;
    lam.extend_from_slice(&lam_r);
    let nb = b.len();
    let kbb = sub_dense(k, &bmap, nb, &b);
    let mbb = sub_dense(m, &bmap, nb, &b);
    let mut kbb_hat = &kbb + spmm_t(kib.as_ref(), psi.as_ref());
    crate::linalg::symmetrize(&mut kbb_hat);
    let mii_psi = spmm(mii.as_ref(), psi.as_ref());
    let mib_psi = spmm_t(mib.as_ref(), psi.as_ref());
    let mut mbb_hat = &mbb + &mib_psi + mib_psi.transpose() + psi.transpose() * &mii_psi;
    crate::linalg::symmetrize(&mut mbb_hat);
    let mqb = phiq.transpose() * &mii_psi + spmm_t(mib.as_ref(), phiq.as_ref()).transpose();
    drop(mii_psi);
    let p = boundary_centroid(meta, &b).unwrap_or([0.0; 3]);
    let full_mass = component
        .mass_about(p)
        .map(|fm| (fm, component.mass_about([0.0; 3])));
    let scale = (
        k.val().iter().fold(0.0f64, |a, v| a.max(v.abs())),
        m.val().iter().fold(0.0f64, |a, v| a.max(v.abs())),
    );
    let parts = ReducedParts {
        b,
        i,
        psi,
        phiq,
        lam,
        n_modes: nk,
        kbb_hat,
        mbb_hat,
        mqb,
        fixed_interface_freq_hz: lam_found
            .iter()
            .map(|&l| l.max(0.0).sqrt() / (2.0 * PI))
            .collect(),
        notes,
    };
    let c_mul = component
        .c
        .as_ref()
        .map(|c| move |x: MatRef<'_, f64>| spmm(c.as_ref(), x));
    let result = finish_reduction(
        meta,
        cfg,
        parts,
        full_mass,
        scale,
        c_mul.as_ref().map(|f| f as &DampingProduct<'_>),
    )?;
    progress(CbStage::Assembly, 1, 1);
    Ok((result, stats))
}
