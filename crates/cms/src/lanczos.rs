//! Shift-invert block Lanczos for the lowest modes of `K φ = λ M φ` (K, M symmetric, K positive
//! definite after the shift, M positive semidefinite).
//!
//! The operator is `S = K⁻¹ M`, self-adjoint in the M-inner product `⟨x, y⟩ = xᵀ M y`, whose
//! largest eigenvalues `θ = 1/λ` are the wanted ones. Blocks of `p` M-orthonormal vectors are
//! built by `W = S Q_j`, two passes of classical block Gram–Schmidt against every earlier
//! vector (full reorthogonalisation in M) and a modified Gram–Schmidt of the block itself, so
//! `S Q = Q_+ H` holds with H the (m + p) × m matrix of the coefficients. A direction that
//! vanishes in the block (an invariant subspace was found, or a repeated eigenvalue of
//! multiplicity above p) is replaced by a random vector orthogonalised against all the others,
//! which keeps that relation exact, so clusters and repeated eigenvalues are found without
//! restarts. Ritz pairs come from the symmetric part of the leading m × m block of H; the
//! residual of a Ritz pair `x = Q y` is `‖S x − θ x‖_M = ‖R y_last‖` with R the last
//! subdiagonal block.

use crate::spfactor::{Factor, spmm};
use faer::sparse::SparseColMatRef;
use faer::{Mat, MatRef, Side};

/// Ritz values `lambda` (ascending) and whether each has converged (relative residual
/// estimate `‖S x − θ x‖_M / θ` below the tolerance).
#[derive(Debug, Clone)]
pub(crate) struct RitzPairs {
    pub lambda: Vec<f64>,
    pub converged: Vec<bool>,
}

/// Why the iteration stopped without what was asked.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum LanczosError {
    /// The basis reached its size limit first.
    NotConverged { dim: usize, converged: usize },
    /// An eigenproblem of the projected matrix failed.
    Projected,
}

/// Ritz values (ascending λ), relative residual estimates, coefficient vectors.
type Ritz = (Vec<f64>, Vec<f64>, Mat<f64>);

/// The block Lanczos state (the basis grows as more modes are asked for).
#[derive(Debug)]
pub(crate) struct BlockLanczos<'a> {
    factor: &'a Factor<'a>,
    m: SparseColMatRef<'a, usize, f64>,
    n: usize,
    /// M-orthonormal basis, first `dim` columns used.
    q: Mat<f64>,
    /// Coefficients: `S Q[:, ..applied] = Q[:, ..dim] H[..dim, ..applied]`.
    h: Mat<f64>,
    dim: usize,
    /// Columns of Q the operator has been applied to.
    applied: usize,
    /// Start of the last block the operator was applied to.
    last_block: usize,
    rng: u64,
    tol: f64,
    /// Number of operator applications (block solves), for the progress report.
    pub steps: usize,
}

fn splitmix(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
}

impl<'a> BlockLanczos<'a> {
    /// A new iteration for `S = factor⁻¹ M` with block size `p` and relative residual
    /// tolerance `tol`, started from a deterministic pseudo-random block.
    pub(crate) fn new(
        factor: &'a Factor<'a>,
        m: SparseColMatRef<'a, usize, f64>,
        p: usize,
        tol: f64,
    ) -> BlockLanczos<'a> {
        let n = m.nrows();
        let p = p.clamp(1, n.max(1));
        let cap = (4 * p).min(n);
        let mut lz = BlockLanczos {
            factor,
            m,
            n,
            q: Mat::zeros(n, cap),
            h: Mat::zeros(cap, cap),
            dim: 0,
            applied: 0,
            last_block: 0,
            rng: 0x5EED_2026,
            tol,
            steps: 0,
        };
        let mut w = Mat::zeros(n, p);
        for j in 0..p {
            for i in 0..n {
                w[(i, j)] = lz.random();
            }
        }
        let norms = vec![f64::INFINITY; p];
        let _ = lz.append_block(w, &norms, p);
        lz
    }

    fn random(&mut self) -> f64 {
        splitmix(&mut self.rng)
    }

    /// Size of the basis.
    pub(crate) fn dim(&self) -> usize {
        self.dim
    }

    fn ensure_capacity(&mut self, cols: usize) {
        if cols > self.q.ncols() {
            let new = cols.max(2 * self.q.ncols()).min(self.n);
            self.q.resize_with(self.n, new, |_, _| 0.0);
        }
        if cols > self.h.nrows() {
            let new = cols.max(2 * self.h.nrows()).min(self.n);
            self.h.resize_with(new, new, |_, _| 0.0);
        }
    }

    /// Orthogonalises W (n × k) against the basis, two passes in M; returns the coefficients.
    fn project_out(&self, w: &mut Mat<f64>) -> Mat<f64> {
        let k = w.ncols();
        let mut c = Mat::zeros(self.dim, k);
        if self.dim == 0 {
            return c;
        }
        let q = self.q.subcols(0, self.dim);
        for _ in 0..2 {
            let mw = spmm(self.m, w.as_ref());
            let ci = q.transpose() * &mw;
            *w -= q * &ci;
            c += &ci;
        }
        c
    }

    fn m_norm(&self, v: MatRef<'_, f64>) -> (f64, Mat<f64>) {
        let mv = spmm(self.m, v);
        let nn = (v.col(0).transpose() * mv.col(0)).max(0.0).sqrt();
        (nn, mv)
    }

    /// M-orthonormalises the columns of `w` (already orthogonal to the basis) among themselves
    /// and appends at most `room` of them; returns R with `W = Q_new R` (rows: the appended
    /// columns). A direction whose norm fell below 1e-10 of `norm0` is replaced by a random
    /// vector orthogonal to everything (its column of R stays zero), so the block keeps its
    /// size. Columns beyond `room` are dropped (their remainder lies in the basis when the
    /// basis is the whole space).
    fn append_block(&mut self, mut w: Mat<f64>, norm0: &[f64], room: usize) -> Mat<f64> {
        let k = w.ncols();
        let room = room.min(self.n - self.dim).min(k);
        self.ensure_capacity(self.dim + room);
        let start = self.dim;
        let mut r = Mat::zeros(room, k);
        let mut mq: Mat<f64> = Mat::zeros(self.n, room);
        for c in 0..k {
            let added = self.dim - start;
            for _pass in 0..2 {
                for prev in 0..added {
                    let coef = mq.col(prev).transpose() * w.col(c);
                    r[(prev, c)] += coef;
                    let qp = self.q.col(start + prev);
                    let mut wc = w.col_mut(c);
                    wc -= faer::Scale(coef) * qp;
                }
            }
            if added == room {
                continue;
            }
            let (nrm, mw) = self.m_norm(w.col(c).as_mat());
            if nrm > 1e-10 * norm0[c] && nrm > 0.0 {
                r[(added, c)] = nrm;
                let inv = faer::Scale(1.0 / nrm);
                self.q.col_mut(self.dim).copy_from(w.col(c) * inv);
                mq.col_mut(added).copy_from(mw.col(0) * inv);
                self.dim += 1;
            } else {
                // Replace the vanished direction by a random one orthogonal to everything.
                let mut v = Mat::zeros(self.n, 1);
                for i in 0..self.n {
                    v[(i, 0)] = self.random();
                }
                let _ = self.project_out(&mut v);
                let (nv, mv) = self.m_norm(v.as_ref());
                if nv > 0.0 {
                    let inv = faer::Scale(1.0 / nv);
                    self.q.col_mut(self.dim).copy_from(v.col(0) * inv);
                    mq.col_mut(added).copy_from(mv.col(0) * inv);
                    self.dim += 1;
                }
            }
        }
        let added = self.dim - start;
        r.subrows(0, added).to_owned()
    }

    /// One block step: `W = S Q_last`, orthogonalised; at most `room` new columns appended.
    fn step(&mut self, room: usize) {
        let (b0, b1) = (self.applied, self.dim);
        if b1 == b0 {
            return;
        }
        let mut w = spmm(self.m, self.q.subcols(b0, b1 - b0));
        self.factor.solve_in_place(w.as_mut());
        self.steps += 1;
        let k = b1 - b0;
        let mw = spmm(self.m, w.as_ref());
        let norm0: Vec<f64> = (0..k)
            .map(|c| (w.col(c).transpose() * mw.col(c)).max(0.0).sqrt())
            .collect();
        let c = self.project_out(&mut w);
        let r = self.append_block(w, &norm0, room);
        for jc in 0..k {
            for i in 0..c.nrows() {
                self.h[(i, b0 + jc)] = c[(i, jc)];
            }
            for i in 0..r.nrows() {
                self.h[(b1 + i, b0 + jc)] = r[(i, jc)];
            }
        }
        self.last_block = b0;
        self.applied = b1;
    }

    /// Rayleigh–Ritz on the columns the operator was applied to: eigenvalues λ = 1/θ ascending
    /// (θ ≤ 0, the infinite eigenvalues of massless directions, left out), the relative residual
    /// of each and the Ritz vectors' coefficients.
    fn ritz(&self) -> Result<Ritz, LanczosError> {
        let m = self.applied;
        let t = Mat::from_fn(m, m, |i, j| 0.5 * (self.h[(i, j)] + self.h[(j, i)]));
        let e = t
            .self_adjoint_eigen(Side::Lower)
            .map_err(|_| LanczosError::Projected)?;
        let (u, s) = (e.U(), e.S());
        let mut idx: Vec<usize> = (0..m).filter(|&j| s[j] > 0.0).collect();
        idx.sort_by(|&a, &b| s[b].total_cmp(&s[a]));
        let mut lam = Vec::with_capacity(idx.len());
        let mut res = Vec::with_capacity(idx.len());
        let mut y = Mat::zeros(m, idx.len());
        for (c, &j) in idx.iter().enumerate() {
            let theta = s[j];
            let mut r2 = 0.0;
            for i in m..self.dim {
                let mut v = 0.0;
                for l in self.last_block..m {
                    v += self.h[(i, l)] * u[(l, j)];
                }
                r2 += v * v;
            }
            lam.push(1.0 / theta);
            res.push(r2.sqrt() / theta);
            y.col_mut(c).copy_from(u.col(j));
        }
        Ok((lam, res, y))
    }

    /// Grows the basis until `done(pairs)` holds (checked after each block step), or the
    /// operator has been applied to `max_dim` columns (or to the whole space). A later call
    /// with a larger `max_dim` continues where this one stopped.
    pub(crate) fn run(
        &mut self,
        max_dim: usize,
        done: &mut dyn FnMut(&RitzPairs) -> bool,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<RitzPairs, LanczosError> {
        loop {
            if self.applied == self.dim {
                let (lam, res, _) = self.ritz()?;
                let nconv = res.iter().take_while(|&&r| r <= self.tol).count();
                let exhausted = self.dim == self.n;
                let pairs = RitzPairs {
                    converged: res.iter().map(|&r| exhausted || r <= self.tol).collect(),
                    lambda: lam,
                };
                if done(&pairs) {
                    return Ok(pairs);
                }
                return Err(LanczosError::NotConverged {
                    dim: self.dim,
                    converged: if exhausted { pairs.lambda.len() } else { nconv },
                });
            }
            if self.applied >= max_dim {
                let nconv = self
                    .ritz()?
                    .1
                    .iter()
                    .take_while(|&&r| r <= self.tol)
                    .count();
                return Err(LanczosError::NotConverged {
                    dim: self.applied,
                    converged: nconv,
                });
            }
            self.step(self.n - self.dim);
            let (lam, res, _) = self.ritz()?;
            let exhausted = self.applied == self.n;
            let converged: Vec<bool> = res.iter().map(|&r| exhausted || r <= self.tol).collect();
            let pairs = RitzPairs {
                lambda: lam,
                converged,
            };
            let nconv = pairs.converged.iter().take_while(|&&c| c).count();
            progress(nconv, self.dim);
            if done(&pairs) {
                return Ok(pairs);
            }
        }
    }

    /// The lowest `k` Ritz vectors (n × k, M-orthonormal) with their eigenvalues.
    pub(crate) fn vectors(&self, k: usize) -> Result<(Vec<f64>, Mat<f64>), LanczosError> {
        let (lam, _, y) = self.ritz()?;
        let k = k.min(lam.len());
        let q = self.q.subcols(0, self.applied);
        let x = q * y.subcols(0, k);
        Ok((lam[..k].to_vec(), x))
    }
}

/// `max_j ‖K x_j − λ_j M x_j‖ / (λ_j ‖M x_j‖)`, the true relative residual of eigenpairs.
pub(crate) fn true_residual(
    k: SparseColMatRef<'_, usize, f64>,
    m: SparseColMatRef<'_, usize, f64>,
    lambda: &[f64],
    x: MatRef<'_, f64>,
) -> f64 {
    let kx = spmm(k, x);
    let mx = spmm(m, x);
    let mut worst = 0.0f64;
    for j in 0..x.ncols() {
        let mut num = 0.0f64;
        let mut den = 0.0f64;
        for i in 0..x.nrows() {
            num += (kx[(i, j)] - lambda[j] * mx[(i, j)]).powi(2);
            den += (lambda[j] * mx[(i, j)]).powi(2);
        }
        if den > 0.0 {
            worst = worst.max((num / den).sqrt());
        }
    }
    worst
}
