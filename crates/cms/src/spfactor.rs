//! Sparse symmetric kernels of the sparse Craig–Bampton reduction: a stiffness–mass pair on one
//! lower-triangular pattern with one fill-reducing (AMD) symbolic analysis, the numeric
//! Cholesky factorisation `K − σM = L Lᵀ` with its multi-right-hand-side solve, the inertia of
//! an indefinite `K − σM` from a Bunch–Kaufman `L B Lᵀ` (Sylvester's law: the number of
//! negative eigenvalues of `B` is the number of eigenvalues of `K φ = λ M φ` below σ), and the
//! sparse–dense products.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{LltError, LltRegularization};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LltRef, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::sparse::linalg::matmul::sparse_dense_matmul;
use faer::sparse::{SparseColMat, SparseColMatRef, SymbolicSparseColMat};
use faer::{Accum, Conj, Mat, MatMut, MatRef, Side};

/// Compressed sparse column matrix of the crate's sparse path.
pub(crate) type Csc = SparseColMat<usize, f64>;

/// Counts of negative, zero and positive eigenvalues of a symmetric matrix.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Inertia {
    pub negative: usize,
    pub zero: usize,
    pub positive: usize,
}

/// K and M (interior blocks, symmetric) on the union of their lower patterns, analysed once.
#[derive(Debug)]
pub(crate) struct SymPair {
    pattern: SymbolicSparseColMat<usize>,
    k_vals: Vec<f64>,
    m_vals: Vec<f64>,
    symbolic: SymbolicCholesky<usize>,
}

/// A numeric factorisation `K − σM = L Lᵀ` of a [`SymPair`].
#[derive(Debug)]
pub(crate) struct Factor<'a> {
    pair: &'a SymPair,
    values: Vec<f64>,
}

/// Why a factorisation failed.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum FactorError {
    /// A pivot was not positive: the matrix is not positive definite; the index is the
    /// row (in the pair's own order) where elimination met it.
    NotDefinite(usize),
    /// Memory for the factor could not be reserved.
    OutOfMemory,
}

fn reserve(len: usize) -> Result<Vec<f64>, FactorError> {
    let mut v = Vec::new();
    v.try_reserve_exact(len)
        .map_err(|_| FactorError::OutOfMemory)?;
    v.resize(len, 0.0);
    Ok(v)
}

impl SymPair {
    /// `k` and `m` are full symmetric n×n matrices (both triangles stored, sorted columns).
    pub(crate) fn new(
        k: SparseColMatRef<'_, usize, f64>,
        m: SparseColMatRef<'_, usize, f64>,
    ) -> Result<SymPair, FactorError> {
        let n = k.nrows();
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut rows = Vec::new();
        let mut kv = Vec::new();
        let mut mv = Vec::new();
        col_ptr.push(0usize);
        for j in 0..n {
            let (kr, kx) = (k.row_idx_of_col_raw(j), k.val_of_col(j));
            let (mr, mx) = (m.row_idx_of_col_raw(j), m.val_of_col(j));
            let (mut a, mut b) = (
                kr.partition_point(|&r| r < j),
                mr.partition_point(|&r| r < j),
            );
            while a < kr.len() || b < mr.len() {
                let ra = kr.get(a).copied().unwrap_or(usize::MAX);
                let rb = mr.get(b).copied().unwrap_or(usize::MAX);
                let r = ra.min(rb);
                rows.push(r);
                kv.push(if ra == r { kx[a] } else { 0.0 });
                mv.push(if rb == r { mx[b] } else { 0.0 });
                if ra == r {
                    a += 1;
                }
                if rb == r {
                    b += 1;
                }
            }
            col_ptr.push(rows.len());
        }
        let pattern = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, rows);
        let symbolic = factorize_symbolic_cholesky(
            pattern.as_ref(),
            Side::Lower,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams {
                // The inertia needs the supernodal Bunch–Kaufman kernel.
                supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
                ..Default::default()
            },
        )
        .map_err(|_| FactorError::OutOfMemory)?;
        Ok(SymPair {
            pattern,
            k_vals: kv,
            m_vals: mv,
            symbolic,
        })
    }

    /// Order of the matrices.
    pub(crate) fn n(&self) -> usize {
        self.pattern.nrows()
    }

    /// Stored entries of the lower pattern.
    pub(crate) fn pattern_nnz(&self) -> usize {
        self.k_vals.len()
    }

    /// Stored entries of the factor L.
    pub(crate) fn factor_nnz(&self) -> usize {
        self.symbolic.len_val()
    }

    fn shifted(&self, sigma: f64) -> Vec<f64> {
        if sigma == 0.0 {
            return self.k_vals.clone();
        }
        self.k_vals
            .iter()
            .zip(&self.m_vals)
            .map(|(k, m)| k - sigma * m)
            .collect()
    }

    /// Cholesky factorisation of `K − σM`.
    pub(crate) fn cholesky(&self, sigma: f64) -> Result<Factor<'_>, FactorError> {
        let vals = self.shifted(sigma);
        let a = SparseColMatRef::new(self.pattern.as_ref(), &vals);
        let par = faer::get_global_parallelism();
        let mut values = reserve(self.symbolic.len_val())?;
        let mut mem = MemBuffer::try_new(
            self.symbolic
                .factorize_numeric_llt_scratch::<f64>(par, Default::default()),
        )
        .map_err(|_| FactorError::OutOfMemory)?;
        let res = self.symbolic.factorize_numeric_llt(
            &mut values,
            a,
            Side::Lower,
            LltRegularization::default(),
            par,
            MemStack::new(&mut mem),
            Default::default(),
        );
        match res {
            Ok(_) => Ok(Factor { pair: self, values }),
            Err(LltError::NonPositivePivot { index }) => {
                let orig = match self.symbolic.perm() {
                    Some(p) => p.arrays().0.get(index).copied().unwrap_or(index),
                    None => index,
                };
                Err(FactorError::NotDefinite(orig))
            }
        }
    }

    /// Inertia of `K − σM` from an intranodal Bunch–Kaufman `L B Lᵀ` (1×1 and 2×2 pivots).
    pub(crate) fn inertia(&self, sigma: f64) -> Result<Inertia, FactorError> {
        let n = self.n();
        let vals = self.shifted(sigma);
        let a = SparseColMatRef::new(self.pattern.as_ref(), &vals);
        let par = faer::get_global_parallelism();
        let mut values = reserve(self.symbolic.len_val())?;
        let mut subdiag = reserve(n)?;
        let mut pf = vec![0usize; n];
        let mut pi = vec![0usize; n];
        let mut mem = MemBuffer::try_new(
            self.symbolic
                .factorize_numeric_intranode_lblt_scratch::<f64>(par, Default::default()),
        )
        .map_err(|_| FactorError::OutOfMemory)?;
        let _ = self.symbolic.factorize_numeric_intranode_lblt(
            &mut values,
            &mut subdiag,
            &mut pf,
            &mut pi,
            a,
            Side::Lower,
            par,
            MemStack::new(&mut mem),
            Default::default(),
        );
        // The diagonal of B, in elimination order.
        let mut diag = vec![0.0f64; n];
        match self.symbolic.raw() {
            SymbolicCholeskyRaw::Supernodal(sn) => {
                let (begin, end) = (sn.supernode_begin(), sn.supernode_end());
                let ptr = sn.col_ptr_for_val();
                for s in 0..sn.n_supernodes() {
                    let (s0, s1) = (begin[s], end[s]);
                    let ncols = s1 - s0;
                    let nrows = (ptr[s + 1] - ptr[s]) / ncols.max(1);
                    for c in 0..ncols {
                        diag[s0 + c] = values[ptr[s] + c * nrows + c];
                    }
                }
            }
            SymbolicCholeskyRaw::Simplicial(sp) => {
                // Unpivoted LDLᵀ: the diagonal entry is the first of each column.
                let cp = sp.col_ptr();
                for j in 0..n {
                    diag[j] = values[cp[j]];
                }
                subdiag.iter_mut().for_each(|s| *s = 0.0);
            }
        }
        let scale = diag.iter().fold(0.0f64, |m, d| m.max(d.abs()));
        let tiny = scale * f64::EPSILON * n as f64;
        let mut inertia = Inertia {
            negative: 0,
            zero: 0,
            positive: 0,
        };
        let count = |v: f64, inertia: &mut Inertia| {
            if v.abs() <= tiny {
                inertia.zero += 1;
            } else if v < 0.0 {
                inertia.negative += 1;
            } else {
                inertia.positive += 1;
            }
        };
        let mut j = 0;
        while j < n {
            if j + 1 < n && subdiag[j] != 0.0 {
                let (a, b, c) = (diag[j], subdiag[j], diag[j + 1]);
                // Eigenvalues of [[a, b], [b, c]].
                let mean = 0.5 * (a + c);
                let rad = (0.25 * (a - c) * (a - c) + b * b).sqrt();
                count(mean - rad, &mut inertia);
                count(mean + rad, &mut inertia);
                j += 2;
            } else {
                count(diag[j], &mut inertia);
                j += 1;
            }
        }
        Ok(inertia)
    }
}

impl Factor<'_> {
    /// Solves `(K − σM) X = B` in place (B is n × k, any k).
    pub(crate) fn solve_in_place(&self, rhs: MatMut<'_, f64>) {
        let par = faer::get_global_parallelism();
        let sym = &self.pair.symbolic;
        let llt = LltRef::new(sym, &self.values);
        let mut mem = MemBuffer::new(sym.solve_in_place_scratch::<f64>(rhs.ncols(), par));
        llt.solve_in_place_with_conj(Conj::No, rhs, par, MemStack::new(&mut mem));
    }
}

/// `A X` for sparse A (the full symmetric matrix) and dense X.
pub(crate) fn spmm(a: SparseColMatRef<'_, usize, f64>, x: MatRef<'_, f64>) -> Mat<f64> {
    let mut out = Mat::zeros(a.nrows(), x.ncols());
    sparse_dense_matmul(
        out.as_mut(),
        Accum::Replace,
        a,
        x,
        1.0,
        faer::get_global_parallelism(),
    );
    out
}

/// `Aᵀ X` for sparse A (n × m) and dense X (n × k): an m × k dense matrix.
pub(crate) fn spmm_t(a: SparseColMatRef<'_, usize, f64>, x: MatRef<'_, f64>) -> Mat<f64> {
    let mut out = Mat::zeros(a.ncols(), x.ncols());
    for c in 0..x.ncols() {
        let xc = x.col(c);
        for j in 0..a.ncols() {
            let mut s = 0.0;
            for (&r, &v) in a.row_idx_of_col_raw(j).iter().zip(a.val_of_col(j)) {
                s += v * xc[r];
            }
            out[(j, c)] = s;
        }
    }
    out
}

/// The block `A[rows, cols]` of a sparse matrix (sorted columns), `rows` given as a map from
/// the full index to the block index (`usize::MAX` = not in the block).
pub(crate) fn sub_sparse(
    a: SparseColMatRef<'_, usize, f64>,
    row_map: &[usize],
    nrows: usize,
    cols: &[usize],
) -> Csc {
    let mut col_ptr = Vec::with_capacity(cols.len() + 1);
    let mut rows = Vec::new();
    let mut vals = Vec::new();
    col_ptr.push(0);
    for &j in cols {
        for (&r, &v) in a.row_idx_of_col_raw(j).iter().zip(a.val_of_col(j)) {
            let rr = row_map[r];
            if rr != usize::MAX {
                rows.push(rr);
                vals.push(v);
            }
        }
        col_ptr.push(rows.len());
    }
    // Row maps are increasing in the full index, so the block's columns stay sorted.
    let symbolic = SymbolicSparseColMat::new_checked(nrows, cols.len(), col_ptr, None, rows);
    SparseColMat::new(symbolic, vals)
}

/// The dense block `A[rows, cols]` (for the small boundary blocks).
pub(crate) fn sub_dense(
    a: SparseColMatRef<'_, usize, f64>,
    row_map: &[usize],
    nrows: usize,
    cols: &[usize],
) -> Mat<f64> {
    let mut out = Mat::zeros(nrows, cols.len());
    for (c, &j) in cols.iter().enumerate() {
        for (&r, &v) in a.row_idx_of_col_raw(j).iter().zip(a.val_of_col(j)) {
            let rr = row_map[r];
            if rr != usize::MAX {
                out[(rr, c)] = v;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::sparse::Triplet;

    /// A free–free beam-like chain with a grounded spring (K SPD), consistent-like banded M.
    fn pair(n: usize) -> (Csc, Csc, Mat<f64>, Mat<f64>) {
        let mut kt = Vec::new();
        let mut mt = Vec::new();
        let mut kd = Mat::zeros(n, n);
        let mut md = Mat::zeros(n, n);
        let push = |t: &mut Vec<Triplet<usize, usize, f64>>, d: &mut Mat<f64>, i, j, v| {
            t.push(Triplet::new(i, j, v));
            d[(i, j)] += v;
        };
        // Two-node element [[a, b], [b, a]] between nodes i and j.
        let elem = |t: &mut Vec<_>, d: &mut Mat<f64>, i: usize, j: usize, a: f64, b: f64| {
            push(t, d, i, i, a);
            push(t, d, j, j, a);
            push(t, d, i, j, b);
            push(t, d, j, i, b);
        };
        for i in 0..n {
            let k = 1e3 * (1.0 + 0.37 * (i as f64).sin());
            let m = 1.0 + 0.5 * (0.7 * i as f64).cos();
            // Grounding spring and lumped mass.
            push(&mut kt, &mut kd, i, i, 0.01 * k);
            push(&mut mt, &mut md, i, i, m);
            if i + 1 < n {
                elem(&mut kt, &mut kd, i, i + 1, k, -k);
                elem(&mut mt, &mut md, i, i + 1, m / 3.0, m / 6.0);
            }
            if i + 7 < n {
                // A second neighbour makes the pattern less trivial for the ordering.
                elem(&mut kt, &mut kd, i, i + 7, 0.05 * k, -0.05 * k);
            }
        }
        let k = SparseColMat::try_new_from_triplets(n, n, &kt).unwrap();
        let m = SparseColMat::try_new_from_triplets(n, n, &mt).unwrap();
        (k, m, kd, md)
    }

    #[test]
    fn sturm_count_equals_the_dense_eigenvalue_count() {
        let n = 120;
        let (k, m, kd, md) = pair(n);
        let sp = SymPair::new(k.as_ref(), m.as_ref()).unwrap();
        let labels: Vec<String> = (0..n).map(|i| i.to_string()).collect();
        let eig = crate::linalg::gen_eig(kd.as_ref(), md.as_ref(), "pair", &labels).unwrap();
        let lam = &eig.lambda;
        // Shifts between eigenvalues, at quarter points of gaps, and beyond the spectrum.
        for s in [0.3, 1.7, 5.0, 11.0, 40.0, 77.5] {
            let sigma = lam[0] * s;
            let expect = lam.iter().filter(|&&l| l < sigma).count();
            let inertia = sp.inertia(sigma).unwrap();
            assert_eq!(inertia.negative, expect, "σ = {sigma}");
            assert_eq!(inertia.negative + inertia.zero + inertia.positive, n);
        }
        for j in [0usize, 9, 50, 118] {
            let sigma = 0.75 * lam[j] + 0.25 * lam[j + 1];
            assert_eq!(sp.inertia(sigma).unwrap().negative, j + 1);
        }
        let top = 2.0 * lam[n - 1];
        assert_eq!(sp.inertia(top).unwrap().negative, n);
    }

    #[test]
    fn cholesky_solves_and_rejects_an_indefinite_matrix() {
        let n = 60;
        let (k, m, kd, _) = pair(n);
        let sp = SymPair::new(k.as_ref(), m.as_ref()).unwrap();
        let f = sp.cholesky(0.0).unwrap();
        let b = Mat::from_fn(n, 3, |i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0);
        let mut x = b.clone();
        f.solve_in_place(x.as_mut());
        let r = &kd * &x - &b;
        let rmax = (0..3)
            .flat_map(|j| (0..n).map(move |i| (i, j)))
            .fold(0.0f64, |a, (i, j)| a.max(r[(i, j)].abs()));
        assert!(rmax < 1e-9, "{rmax}");
        // Above the lowest eigenvalue K − σM is indefinite.
        let labels: Vec<String> = (0..n).map(|i| i.to_string()).collect();
        let (_, _, kd2, md2) = pair(n);
        let lam0 = crate::linalg::gen_eig(kd2.as_ref(), md2.as_ref(), "p", &labels)
            .unwrap()
            .lambda[0];
        assert!(matches!(
            sp.cholesky(2.0 * lam0),
            Err(FactorError::NotDefinite(_))
        ));
    }
}
