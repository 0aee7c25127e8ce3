//! The Hessenberg path: `A = Q H Qᵀ` once (orthogonal, always safe), then per frequency one
//! structured solve of `(sI − H) X = QᵀB` for all m right-hand sides at once, and `G = (CQ) X + D`.
//!
//! The solve eliminates the subdiagonal of `M = sI − H` by column operations from the bottom
//! right (Gaussian elimination with partial pivoting between adjacent columns, that is GEPP on
//! `Mᵀ`, backward stable with growth at most n on a Hessenberg matrix). After the operation that
//! zeroes `M[k, k−1]`, column `k` of the triangular factor `R` is final, so the back substitution
//! for all right-hand sides runs in the same pass: `M` is never stored. Each frequency reads the
//! packed columns of `H` once (n²/2 numbers) and does `(m + 1)·n²/2` complex multiply-adds on
//! contiguous split real/imaginary vectors, with per-thread scratch of O(n·m) and no allocation
//! once the scratch has its size. SLICOT's TB05AD does the same O(n²·m) work through a stored
//! complex Hessenberg LU.

use super::FrfScratch;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::{Mat, MatMut, MatRef, Par, c64};
use pulp::{Simd, WithSimd};

/// Hessenberg kernel: `G(s) = (CQ)(sI − H)⁻¹(QᵀB) + D`.
#[derive(Debug, Clone)]
pub(super) struct HessModel {
    n: usize,
    /// Columns of `H`, packed: column j holds rows `0..=min(j + 1, n − 1)`.
    h_cols: Vec<f64>,
    /// Start of column j in `h_cols`.
    col_at: Vec<usize>,
    /// `CQ`, p×n.
    pub(super) cq: Mat<f64>,
    /// `CQ` row-major, for contiguous inner products.
    cq_rows: Vec<f64>,
    /// `QᵀB`, n×m.
    pub(super) qtb: Mat<f64>,
}

/// Per-thread work vectors of the Hessenberg solve (part of [`FrfScratch`]).
#[derive(Debug, Clone, Default)]
pub(super) struct HessScratch {
    /// Right-hand sides, then solutions: `x[j·n + i]`, real and imaginary parts.
    pub(super) xr: Vec<f64>,
    pub(super) xi: Vec<f64>,
    /// The carried column and the fresh column of the elimination.
    cr: Vec<f64>,
    ci: Vec<f64>,
    fr: Vec<f64>,
    fi: Vec<f64>,
    /// Multipliers and swaps of the column operations.
    mult: Vec<c64>,
    swap: Vec<bool>,
}

impl HessScratch {
    fn size(&mut self, n: usize, m: usize) {
        if self.cr.len() != n {
            self.cr = vec![0.0; n];
            self.ci = vec![0.0; n];
            self.fr = vec![0.0; n];
            self.fi = vec![0.0; n];
            self.mult = vec![c64::new(0.0, 0.0); n];
            self.swap = vec![false; n];
        }
        if self.xr.len() != n * m {
            self.xr = vec![0.0; n * m];
            self.xi = vec![0.0; n * m];
        }
    }
}

/// `y[..] −= (ar + j·ai)·(pr[..] + j·pi[..])` on split vectors, in the SIMD width of `simd`.
#[inline(always)]
fn caxpy_neg<S: Simd>(
    simd: S,
    yr: &mut [f64],
    yi: &mut [f64],
    ar: f64,
    ai: f64,
    pr: &[f64],
    pi: &[f64],
) {
    let n = yr.len();
    let (yr_h, yr_t) = S::as_mut_simd_f64s(yr);
    let (yi_h, yi_t) = S::as_mut_simd_f64s(&mut yi[..n]);
    let (pr_h, pr_t) = S::as_simd_f64s(&pr[..n]);
    let (pi_h, pi_t) = S::as_simd_f64s(&pi[..n]);
    let (var, vai) = (simd.splat_f64s(ar), simd.splat_f64s(ai));
    for (((y_r, y_i), &p_r), &p_i) in yr_h.iter_mut().zip(yi_h.iter_mut()).zip(pr_h).zip(pi_h) {
        *y_r = simd.mul_add_f64s(vai, p_i, simd.negate_mul_add_f64s(var, p_r, *y_r));
        *y_i = simd.negate_mul_add_f64s(vai, p_r, simd.negate_mul_add_f64s(var, p_i, *y_i));
    }
    for (((y_r, y_i), &p_r), &p_i) in yr_t.iter_mut().zip(yi_t.iter_mut()).zip(pr_t).zip(pi_t) {
        *y_r -= ar * p_r - ai * p_i;
        *y_i -= ar * p_i + ai * p_r;
    }
}

/// The solve of [`HessModel::solve_in_place`], dispatched once per frequency to the widest SIMD
/// instruction set of the machine.
struct Solve<'a> {
    model: &'a HessModel,
    s: c64,
    m: usize,
    sc: &'a mut HessScratch,
}

impl WithSimd for Solve<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        self.model.solve_with(simd, self.s, self.m, self.sc);
    }
}

/// `Σ a·(br + j·bi)` with four lanes.
#[inline]
fn rdot2(a: &[f64], br: &[f64], bi: &[f64]) -> (f64, f64) {
    let n = a.len();
    let (br, bi) = (&br[..n], &bi[..n]);
    let mut re = [0.0f64; 4];
    let mut im = [0.0f64; 4];
    let chunks = n / 4;
    for c in 0..chunks {
        let o = 4 * c;
        for l in 0..4 {
            re[l] += a[o + l] * br[o + l];
            im[l] += a[o + l] * bi[o + l];
        }
    }
    let mut r = (re[0] + re[1]) + (re[2] + re[3]);
    let mut i = (im[0] + im[1]) + (im[2] + im[3]);
    for k in 4 * chunks..n {
        r += a[k] * br[k];
        i += a[k] * bi[k];
    }
    (r, i)
}

impl HessModel {
    /// The kernel from `H` (upper Hessenberg, entries below the subdiagonal ignored), `CQ`, `QᵀB`.
    pub(super) fn new(h: MatRef<'_, f64>, cq: Mat<f64>, qtb: Mat<f64>) -> Self {
        let n = h.nrows();
        let mut h_cols = Vec::with_capacity(n * (n + 3) / 2);
        let mut col_at = Vec::with_capacity(n);
        for j in 0..n {
            col_at.push(h_cols.len());
            for i in 0..(j + 2).min(n) {
                h_cols.push(h[(i, j)]);
            }
        }
        let cq_rows = (0..cq.nrows() * n).map(|k| cq[(k / n, k % n)]).collect();
        HessModel {
            n,
            h_cols,
            col_at,
            cq,
            cq_rows,
            qtb,
        }
    }

    /// The same kernel on the outputs `rows` and inputs `cols` (indices into C and B).
    pub(super) fn restricted(&self, outputs: &[usize], inputs: &[usize]) -> Self {
        let n = self.n;
        let cq = Mat::from_fn(outputs.len(), n, |i, j| self.cq[(outputs[i], j)]);
        let qtb = Mat::from_fn(n, inputs.len(), |i, j| self.qtb[(i, inputs[j])]);
        let cq_rows = (0..cq.nrows() * n).map(|k| cq[(k / n, k % n)]).collect();
        HessModel {
            n,
            h_cols: self.h_cols.clone(),
            col_at: self.col_at.clone(),
            cq,
            cq_rows,
            qtb,
        }
    }

    /// Loads column `j` of `M = sI − H`, rows `0..len`, into `(r, i)`.
    #[inline]
    fn load_col(&self, j: usize, len: usize, s: c64, r: &mut [f64], i: &mut [f64]) {
        let col = &self.h_cols[self.col_at[j]..self.col_at[j] + len];
        for (dst, &h) in r[..len].iter_mut().zip(col) {
            *dst = -h;
        }
        i[..len].fill(0.0);
        r[j] += s.re;
        i[j] += s.im;
    }

    /// Solves `(sI − H) X = Z` in place on `sc.xr`, `sc.xi` (m right-hand sides of length n,
    /// stored one after another). `s` must not be an eigenvalue of `H`.
    pub(super) fn solve_in_place(&self, s: c64, m: usize, sc: &mut HessScratch) {
        pulp::Arch::new().dispatch(Solve {
            model: self,
            s,
            m,
            sc,
        });
    }

    #[inline(always)]
    fn solve_with<S: Simd>(&self, simd: S, s: c64, m: usize, sc: &mut HessScratch) {
        let n = self.n;
        if n == 0 {
            return;
        }
        let HessScratch {
            xr,
            xi,
            cr,
            ci,
            fr,
            fi,
            mult,
            swap,
        } = sc;
        // The carried column starts as column n−1 of M (all n rows).
        self.load_col(n - 1, n, s, cr, ci);
        for k in (1..n).rev() {
            // Fresh column k−1 has rows 0..=k; the carried column k has rows 0..=k too (its row
            // k+1 entry was eliminated by the previous step).
            self.load_col(k - 1, k + 1, s, fr, fi);
            let a = c64::new(cr[k], ci[k]);
            let b = c64::new(fr[k], fi[k]);
            let swapped = b.norm_sqr() > a.norm_sqr();
            if swapped {
                std::mem::swap(cr, fr);
                std::mem::swap(ci, fi);
            }
            // Now (cr, ci) is the pivot column: column k of R. (fr, fi) becomes column k−1.
            let piv = c64::new(cr[k], ci[k]);
            let oth = c64::new(fr[k], fi[k]);
            let l = if oth.re == 0.0 && oth.im == 0.0 {
                c64::new(0.0, 0.0)
            } else {
                oth / piv
            };
            mult[k] = l;
            swap[k] = swapped;
            let pinv = piv.inv();
            let (pr, pi) = (&cr[..k], &ci[..k]);
            for j in 0..m {
                let (xr_j, xi_j) = (&mut xr[j * n..j * n + k + 1], &mut xi[j * n..j * n + k + 1]);
                let y = c64::new(xr_j[k], xi_j[k]) * pinv;
                xr_j[k] = y.re;
                xi_j[k] = y.im;
                caxpy_neg(simd, &mut xr_j[..k], &mut xi_j[..k], y.re, y.im, pr, pi);
            }
            if l.re != 0.0 || l.im != 0.0 {
                caxpy_neg(simd, &mut fr[..k], &mut fi[..k], l.re, l.im, pr, pi);
            }
            // The new carried column is column k−1.
            std::mem::swap(cr, fr);
            std::mem::swap(ci, fi);
        }
        let pinv = c64::new(cr[0], ci[0]).inv();
        for j in 0..m {
            let y = c64::new(xr[j * n], xi[j * n]) * pinv;
            xr[j * n] = y.re;
            xi[j * n] = y.im;
        }
        // X = E_{n−1} ⋯ E_1 Y with E_k = P_k F_k: y_k −= l_k y_{k−1}, then the swap.
        for j in 0..m {
            let (xr_j, xi_j) = (&mut xr[j * n..(j + 1) * n], &mut xi[j * n..(j + 1) * n]);
            for k in 1..n {
                let l = mult[k];
                let y0 = c64::new(xr_j[k - 1], xi_j[k - 1]);
                let y1 = c64::new(xr_j[k], xi_j[k]) - l * y0;
                if swap[k] {
                    xr_j[k] = y0.re;
                    xi_j[k] = y0.im;
                    xr_j[k - 1] = y1.re;
                    xi_j[k - 1] = y1.im;
                } else {
                    xr_j[k] = y1.re;
                    xi_j[k] = y1.im;
                }
            }
        }
    }

    /// `G(s) = (CQ)(sI − H)⁻¹(QᵀB) + D` into `out`.
    pub(super) fn eval_into(
        &self,
        s: c64,
        d: &Mat<f64>,
        mut out: MatMut<'_, c64>,
        sc: &mut FrfScratch,
    ) {
        let n = self.n;
        let m = self.qtb.ncols();
        let p = self.cq.nrows();
        let hs = &mut sc.hess;
        hs.size(n, m);
        for j in 0..m {
            for i in 0..n {
                hs.xr[j * n + i] = self.qtb[(i, j)];
            }
            hs.xi[j * n..(j + 1) * n].fill(0.0);
        }
        self.solve_in_place(s, m, hs);
        for j in 0..m {
            let (xr_j, xi_j) = (&hs.xr[j * n..(j + 1) * n], &hs.xi[j * n..(j + 1) * n]);
            for i in 0..p {
                let row = &self.cq_rows[i * n..(i + 1) * n];
                let (acc_r, acc_i) = rdot2(row, xr_j, xi_j);
                out[(i, j)] = c64::new(d[(i, j)] + acc_r, acc_i);
            }
        }
    }

    /// `Y = (sI − H)⁻¹ Z` for a complex n×m `Z` (used by the accuracy check).
    pub(super) fn solve_into(
        &self,
        s: c64,
        zr: MatRef<'_, f64>,
        zi: Option<MatRef<'_, f64>>,
        mut yr: MatMut<'_, f64>,
        mut yi: MatMut<'_, f64>,
        hs: &mut HessScratch,
    ) {
        let n = self.n;
        let m = zr.ncols();
        hs.size(n, m);
        for j in 0..m {
            for i in 0..n {
                hs.xr[j * n + i] = zr[(i, j)];
                hs.xi[j * n + i] = zi.map_or(0.0, |z| z[(i, j)]);
            }
        }
        self.solve_in_place(s, m, hs);
        for j in 0..m {
            for i in 0..n {
                yr[(i, j)] = hs.xr[j * n + i];
                yi[(i, j)] = hs.xi[j * n + i];
            }
        }
    }
}

/// Hessenberg reduction `A = Q H Qᵀ` with parallelism `par`; returns `(H, Q)`.
pub(super) fn hessenberg(a: MatRef<'_, f64>, par: Par) -> (Mat<f64>, Mat<f64>) {
    let n = a.nrows();
    let mut h = a.to_owned();
    let mut q = Mat::<f64>::identity(n, n);
    if n < 3 {
        return (h, q);
    }
    let bs = faer::linalg::qr::no_pivoting::factor::recommended_block_size::<f64>(n - 1, n - 1);
    let hess_req = faer::linalg::evd::hessenberg::hessenberg_in_place_scratch::<f64>(
        n,
        bs,
        par,
        Default::default(),
    );
    let apply_req =
        faer::linalg::householder::apply_block_householder_sequence_on_the_right_in_place_scratch::<
            f64,
        >(n - 1, bs, n - 1);
    let mut mem = MemBuffer::new(hess_req.or(apply_req));
    let mut householder = Mat::<f64>::zeros(bs, n - 1);
    faer::linalg::evd::hessenberg::hessenberg_in_place(
        h.as_mut(),
        householder.as_mut(),
        par,
        MemStack::new(&mut mem),
        Default::default(),
    );
    faer::linalg::householder::apply_block_householder_sequence_on_the_right_in_place_with_conj(
        h.as_ref().submatrix(1, 0, n - 1, n - 1),
        householder.as_ref(),
        faer::Conj::No,
        q.as_mut().submatrix_mut(1, 1, n - 1, n - 1),
        par,
        MemStack::new(&mut mem),
    );
    for j in 0..n {
        for i in j + 2..n {
            h[(i, j)] = 0.0;
        }
    }
    (h, q)
}
