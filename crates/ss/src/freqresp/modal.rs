//! The block kernel shared by the modal, eigen and block-diagonal paths:
//! `G(s) = L blkdiag((sI − A_k)⁻¹) R + D` with 1×1 and 2×2 real blocks `A_k` (and, for the
//! block-diagonal path, small dense cluster blocks), evaluated one frequency at a time or as the
//! batched residue product of a whole chunk of frequencies.

use super::FrfScratch;
use faer::linalg::matmul::matmul;
use faer::prelude::*;
use faer::{Accum, Mat, MatMut, MatRef, Par, c64};

/// A real block of the block-diagonal form with its eigenvalues.
#[derive(Debug, Clone, Copy)]
pub(super) enum Block {
    /// `[a]` at column `at`.
    One { at: usize, a: f64 },
    /// `[[a, b], [c, d]]` at columns `at, at+1`, with eigenvalues `l1, l2`.
    Two {
        at: usize,
        a: f64,
        b: f64,
        c: f64,
        d: f64,
        l1: c64,
        l2: c64,
    },
}

/// Block-diagonal kernel: `G(s) = L blkdiag((sI − A_k)⁻¹) R + D`.
#[derive(Debug, Clone)]
pub(super) struct BlockModel {
    pub(super) blocks: Vec<Block>,
    /// Small dense diagonal blocks `(at, A_k)`, solved by a complex LU per frequency.
    pub(super) dense: Vec<(usize, Mat<f64>)>,
    pub(super) l: Mat<f64>,
    pub(super) r: Mat<f64>,
}

pub(super) fn stable_quadratic_roots(tr: f64, det: f64) -> (c64, c64) {
    // Roots of λ² − tr λ + det = 0 without cancellation.
    let half = 0.5 * tr;
    let disc = half * half - det;
    if disc >= 0.0 {
        let sq = disc.sqrt();
        let big = if half >= 0.0 { half + sq } else { half - sq };
        if big == 0.0 {
            (c64::new(0.0, 0.0), c64::new(0.0, 0.0))
        } else {
            (c64::new(big, 0.0), c64::new(det / big, 0.0))
        }
    } else {
        let im = (-disc).sqrt();
        (c64::new(half, im), c64::new(half, -im))
    }
}

/// Splits a square matrix into 1×1 and 2×2 diagonal blocks if every other entry is zero.
pub(super) fn detect_blocks(a: MatRef<'_, f64>) -> Option<Vec<Block>> {
    let n = a.nrows();
    let mut blocks = Vec::new();
    let mut i = 0;
    while i < n {
        let two = i + 1 < n && (a[(i + 1, i)] != 0.0 || a[(i, i + 1)] != 0.0);
        let size = if two { 2 } else { 1 };
        // Every entry of these rows and columns outside the block must be zero.
        for r in i..i + size {
            for j in 0..n {
                if (j < i || j >= i + size) && (a[(r, j)] != 0.0 || a[(j, r)] != 0.0) {
                    return None;
                }
            }
        }
        if two {
            let (aa, bb, cc, dd) = (a[(i, i)], a[(i, i + 1)], a[(i + 1, i)], a[(i + 1, i + 1)]);
            let (l1, l2) = stable_quadratic_roots(aa + dd, aa * dd - bb * cc);
            blocks.push(Block::Two {
                at: i,
                a: aa,
                b: bb,
                c: cc,
                d: dd,
                l1,
                l2,
            });
        } else {
            blocks.push(Block::One {
                at: i,
                a: a[(i, i)],
            });
        }
        i += size;
    }
    Some(blocks)
}

pub(super) fn block_poles(blocks: &[Block]) -> Vec<c64> {
    let mut v = Vec::new();
    for b in blocks {
        match *b {
            Block::One { a, .. } => v.push(c64::new(a, 0.0)),
            Block::Two { l1, l2, .. } => {
                v.push(l1);
                v.push(l2);
            }
        }
    }
    v
}

impl BlockModel {
    /// `(sI − A_k)⁻¹` entries of block `k` as `[m00, m01, m10, m11]` (or `[1/(s−a)]`).
    #[inline]
    fn inv2(s: c64, a: f64, b: f64, c: f64, d: f64, l1: c64, l2: c64) -> [c64; 4] {
        let det = (s - l1) * (s - l2);
        let inv = det.inv();
        [(s - d) * inv, inv * b, inv * c, (s - a) * inv]
    }

    /// `Y = blkdiag((sI − A_k)⁻¹) Z` for a complex `Z = zr + j·zi` (`zi = None`: real), n×m.
    pub(super) fn solve_into(
        &self,
        s: c64,
        zr: MatRef<'_, f64>,
        zi: Option<MatRef<'_, f64>>,
        mut yr: MatMut<'_, f64>,
        mut yi: MatMut<'_, f64>,
    ) {
        let m = zr.ncols();
        let zi_at = |i: usize, j: usize| zi.map_or(0.0, |z| z[(i, j)]);
        for blk in &self.blocks {
            match *blk {
                Block::One { at, a } => {
                    let h = (s - a).inv();
                    for j in 0..m {
                        let z = c64::new(zr[(at, j)], zi_at(at, j));
                        let y = h * z;
                        yr[(at, j)] = y.re;
                        yi[(at, j)] = y.im;
                    }
                }
                Block::Two {
                    at,
                    a,
                    b,
                    c,
                    d,
                    l1,
                    l2,
                } => {
                    let [m00, m01, m10, m11] = Self::inv2(s, a, b, c, d, l1, l2);
                    for j in 0..m {
                        let r0 = c64::new(zr[(at, j)], zi_at(at, j));
                        let r1 = c64::new(zr[(at + 1, j)], zi_at(at + 1, j));
                        let y0 = m00 * r0 + m01 * r1;
                        let y1 = m10 * r0 + m11 * r1;
                        yr[(at, j)] = y0.re;
                        yi[(at, j)] = y0.im;
                        yr[(at + 1, j)] = y1.re;
                        yi[(at + 1, j)] = y1.im;
                    }
                }
            }
        }
        for (at, a_s) in &self.dense {
            let k = a_s.nrows();
            let lhs = Mat::<c64>::from_fn(k, k, |i, j| {
                let v = c64::new(-a_s[(i, j)], 0.0);
                if i == j { v + s } else { v }
            });
            let mut y =
                Mat::<c64>::from_fn(k, m, |i, j| c64::new(zr[(at + i, j)], zi_at(at + i, j)));
            lhs.partial_piv_lu().solve_in_place(y.as_mut());
            for i in 0..k {
                for j in 0..m {
                    yr[(at + i, j)] = y[(i, j)].re;
                    yi[(at + i, j)] = y[(i, j)].im;
                }
            }
        }
    }

    /// `G(s) = L Y + D` with `Y = blkdiag((sI − A_k)⁻¹) R`, written into `out`.
    pub(super) fn eval_into(
        &self,
        s: c64,
        d: &Mat<f64>,
        mut out: MatMut<'_, c64>,
        sc: &mut FrfScratch,
    ) {
        let (n, m) = (self.r.nrows(), self.r.ncols());
        let p = self.l.nrows();
        if sc.yr.nrows() != n || sc.yr.ncols() != m {
            sc.yr = Mat::zeros(n, m);
            sc.yi = Mat::zeros(n, m);
        }
        if sc.gr.nrows() != p || sc.gr.ncols() != m {
            sc.gr = Mat::zeros(p, m);
            sc.gi = Mat::zeros(p, m);
        }
        self.solve_into(s, self.r.as_ref(), None, sc.yr.as_mut(), sc.yi.as_mut());
        matmul(
            sc.gr.as_mut(),
            Accum::Replace,
            self.l.as_ref(),
            sc.yr.as_ref(),
            1.0,
            Par::Seq,
        );
        matmul(
            sc.gi.as_mut(),
            Accum::Replace,
            self.l.as_ref(),
            sc.yi.as_ref(),
            1.0,
            Par::Seq,
        );
        for i in 0..p {
            for j in 0..m {
                out[(i, j)] = c64::new(sc.gr[(i, j)] + d[(i, j)], sc.gi[(i, j)]);
            }
        }
    }

    /// Real residues, one row per term (`T` rows × `p·m` columns, output-major):
    /// a 1×1 block gives `L_k R_k`; a 2×2 block gives `P_k = L_k R_k` and
    /// `Q_k = L_k adj₀(A_k) R_k` with `adj₀ = [[−d, b], [c, −a]]`.
    pub(super) fn residues(&self) -> Mat<f64> {
        let (p, m) = (self.l.nrows(), self.r.ncols());
        let terms: usize = self
            .blocks
            .iter()
            .map(|b| match b {
                Block::One { .. } => 1,
                Block::Two { .. } => 2,
            })
            .sum();
        let mut res = Mat::<f64>::zeros(terms, p * m);
        let mut t = 0;
        for blk in &self.blocks {
            match *blk {
                Block::One { at, .. } => {
                    for i in 0..p {
                        let li = self.l[(i, at)];
                        for j in 0..m {
                            res[(t, i * m + j)] = li * self.r[(at, j)];
                        }
                    }
                    t += 1;
                }
                Block::Two { at, a, b, c, d, .. } => {
                    for i in 0..p {
                        let (l0, l1) = (self.l[(i, at)], self.l[(i, at + 1)]);
                        // adj₀ᵀ applied on the left: (l adj₀) = [−d l0 + c l1, b l0 − a l1].
                        let (q0, q1) = (-d * l0 + c * l1, b * l0 - a * l1);
                        for j in 0..m {
                            let (r0, r1) = (self.r[(at, j)], self.r[(at + 1, j)]);
                            res[(t, i * m + j)] = l0 * r0 + l1 * r1;
                            res[(t + 1, i * m + j)] = q0 * r0 + q1 * r1;
                        }
                    }
                    t += 2;
                }
            }
        }
        res
    }

    /// One chunk of a batched sweep: coefficients `c_t(s_f)` (F×T, split into real and imaginary
    /// parts) times the residues (T×pm), plus D.
    pub(super) fn sweep_chunk(
        &self,
        omegas: &[f64],
        res: &Mat<f64>,
        d: &Mat<f64>,
        out: &mut [c64],
    ) {
        let (p, m) = (self.l.nrows(), self.r.ncols());
        let f = omegas.len();
        let t_count = res.nrows();
        let mut cr = Mat::<f64>::zeros(f, t_count);
        let mut ci = Mat::<f64>::zeros(f, t_count);
        for (k, &om) in omegas.iter().enumerate() {
            let s = c64::new(0.0, om);
            let mut t = 0;
            for blk in &self.blocks {
                match *blk {
                    Block::One { a, .. } => {
                        let h = (s - a).inv();
                        cr[(k, t)] = h.re;
                        ci[(k, t)] = h.im;
                        t += 1;
                    }
                    Block::Two { l1, l2, .. } => {
                        let inv = ((s - l1) * (s - l2)).inv();
                        let c1 = s * inv;
                        cr[(k, t)] = c1.re;
                        ci[(k, t)] = c1.im;
                        cr[(k, t + 1)] = inv.re;
                        ci[(k, t + 1)] = inv.im;
                        t += 2;
                    }
                }
            }
        }
        let mut gr = Mat::<f64>::zeros(f, p * m);
        let mut gi = Mat::<f64>::zeros(f, p * m);
        matmul(
            gr.as_mut(),
            Accum::Replace,
            cr.as_ref(),
            res.as_ref(),
            1.0,
            Par::Seq,
        );
        matmul(
            gi.as_mut(),
            Accum::Replace,
            ci.as_ref(),
            res.as_ref(),
            1.0,
            Par::Seq,
        );
        for k in 0..f {
            for i in 0..p {
                for j in 0..m {
                    let c = i * m + j;
                    out[(k * p + i) * m + j] = c64::new(gr[(k, c)] + d[(i, j)], gi[(k, c)]);
                }
            }
        }
        // Dense cluster blocks: L_S (sI − A_S)⁻¹ R_S, added frequency by frequency.
        for (at, a_s) in &self.dense {
            let ks = a_s.nrows();
            let lhs0 = Mat::<c64>::from_fn(ks, ks, |i, j| c64::new(-a_s[(i, j)], 0.0));
            for (kf, &om) in omegas.iter().enumerate() {
                let mut lhs = lhs0.clone();
                for i in 0..ks {
                    lhs[(i, i)] += c64::new(0.0, om);
                }
                let mut y = Mat::<c64>::from_fn(ks, m, |i, j| c64::new(self.r[(at + i, j)], 0.0));
                lhs.partial_piv_lu().solve_in_place(y.as_mut());
                for i in 0..p {
                    for j in 0..m {
                        let mut acc = c64::new(0.0, 0.0);
                        for l in 0..ks {
                            acc += y[(l, j)] * self.l[(i, at + l)];
                        }
                        out[(kf * p + i) * m + j] += acc;
                    }
                }
            }
        }
    }
}
