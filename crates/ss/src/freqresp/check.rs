//! The a-posteriori accuracy check of a fast kernel, and the repair by iterative refinement.
//!
//! A fast kernel solves `(sI − A) X = B` in its own basis `T` (eigenvectors, the block-diagonal
//! basis, or the orthogonal Hessenberg basis): `X₀ = T Y₀`, `Y₀ = K(s)⁻¹ T⁻¹ B`. One step of
//! iterative refinement against `A` itself,
//!
//! `r = B − (sI − A) X₀`,  `δY = K(s)⁻¹ T⁻¹ r`,  `δG = (C T) δY`,
//!
//! costs O(n²·m) per frequency (products with `A`, `T` and `T⁻¹` on the m columns), and `δG`
//! estimates the error of `G₀ = C X₀ + D` to first order: the residual is computed against the
//! original `A`, so any loss in the basis (a poorly conditioned `T`, a cluster that does not
//! quite decouple) shows up in it. `G₁ = G₀ + δG` is the repaired response. All frequencies of a
//! check or a repaired chunk are stacked as columns so that the products run as matrix products.

use super::Kernel;
use super::linalg::mat_mul;
use faer::linalg::matmul::matmul;
use faer::linalg::solvers::PartialPivLu;
use faer::prelude::*;
use faer::{Accum, Mat, Par, c64};

/// How the kernel's coordinates map back to those of `A`: `x = T y`.
#[derive(Debug, Clone)]
pub(super) enum Basis {
    /// A general basis with its LU (eigen and block-diagonal paths).
    General { t: Mat<f64>, lu: PartialPivLu<f64> },
    /// An orthogonal basis, `T⁻¹ = Qᵀ` (Hessenberg path).
    Orthogonal { q: Mat<f64> },
}

impl Basis {
    fn t(&self) -> &Mat<f64> {
        match self {
            Basis::General { t, .. } => t,
            Basis::Orthogonal { q } => q,
        }
    }

    /// `T⁻¹ z`.
    fn solve(&self, z: Mat<f64>) -> Mat<f64> {
        match self {
            Basis::General { lu, .. } => {
                let mut z = z;
                lu.solve_in_place(z.as_mut());
                z
            }
            Basis::Orthogonal { q } => mat_mul(q.as_ref().transpose(), z.as_ref()),
        }
    }
}

/// What refinement needs: the (balanced) `A` and `B` the kernel was built from, and its basis.
#[derive(Debug, Clone)]
pub(super) struct Refiner {
    pub(super) a: Mat<f64>,
    pub(super) b: Mat<f64>,
    pub(super) basis: Basis,
}

/// The responses at a batch of frequencies after refinement, with the corrections.
#[derive(Debug, Clone)]
pub(super) struct Refined {
    /// The correction of each refinement step, per frequency.
    pub(super) steps: Vec<Vec<Mat<c64>>>,
    /// The response after all steps.
    pub(super) g: Vec<Mat<c64>>,
}

impl Refiner {
    /// The refiner restricted to the inputs `inputs` (the basis and `A` are shared facts).
    pub(super) fn restricted(&self, inputs: &[usize]) -> Refiner {
        Refiner {
            a: self.a.clone(),
            b: Mat::from_fn(self.b.nrows(), inputs.len(), |i, j| self.b[(i, inputs[j])]),
            basis: self.basis.clone(),
        }
    }

    /// `G` at `omegas` by the kernel, then `steps` steps of refinement against `A`.
    pub(super) fn refine(
        &self,
        kernel: &Kernel,
        d: &Mat<f64>,
        omegas: &[f64],
        steps: usize,
    ) -> Refined {
        let n = self.a.nrows();
        let m = self.b.ncols();
        let f = omegas.len();
        let cols = m * f;
        let (r_basis, l) = match kernel {
            Kernel::Block(bm) => (&bm.r, &bm.l),
            Kernel::Hess(hm) => (&hm.qtb, &hm.cq),
            Kernel::Dense(_) => unreachable!("the dense reference is not refined"),
        };
        let p = l.nrows();
        let mut yr = Mat::<f64>::zeros(n, cols);
        let mut yi = Mat::<f64>::zeros(n, cols);
        let mut scratch = super::FrfScratch::default();
        for (k, &w) in omegas.iter().enumerate() {
            let s = c64::new(0.0, w);
            kernel.solve_into(
                s,
                r_basis.as_ref(),
                None,
                yr.as_mut().subcols_mut(k * m, m),
                yi.as_mut().subcols_mut(k * m, m),
                &mut scratch,
            );
        }
        let response = |yr: &Mat<f64>, yi: &Mat<f64>, with_d: bool| -> Vec<Mat<c64>> {
            let gr = mat_mul(l.as_ref(), yr.as_ref());
            let gi = mat_mul(l.as_ref(), yi.as_ref());
            (0..f)
                .map(|k| {
                    Mat::from_fn(p, m, |i, j| {
                        let dd = if with_d { d[(i, j)] } else { 0.0 };
                        c64::new(gr[(i, k * m + j)] + dd, gi[(i, k * m + j)])
                    })
                })
                .collect()
        };
        let g0 = response(&yr, &yi, true);
        let t = self.basis.t();
        let mut all_steps = Vec::with_capacity(steps);
        for _ in 0..steps {
            // X = T Y, residual B − (sI − A) X = B + ωXᵢ + AXᵣ + j(−ωXᵣ + AXᵢ).
            let xr = mat_mul(t.as_ref(), yr.as_ref());
            let xi = mat_mul(t.as_ref(), yi.as_ref());
            let mut rr = Mat::<f64>::zeros(n, cols);
            let mut ri = Mat::<f64>::zeros(n, cols);
            matmul(
                rr.as_mut(),
                Accum::Replace,
                self.a.as_ref(),
                xr.as_ref(),
                1.0,
                Par::Seq,
            );
            matmul(
                ri.as_mut(),
                Accum::Replace,
                self.a.as_ref(),
                xi.as_ref(),
                1.0,
                Par::Seq,
            );
            for (k, &w) in omegas.iter().enumerate() {
                for j in 0..m {
                    let c = k * m + j;
                    for i in 0..n {
                        rr[(i, c)] += self.b[(i, j)] + w * xi[(i, c)];
                        ri[(i, c)] -= w * xr[(i, c)];
                    }
                }
            }
            let zr = self.basis.solve(rr);
            let zi = self.basis.solve(ri);
            let mut dyr = Mat::<f64>::zeros(n, cols);
            let mut dyi = Mat::<f64>::zeros(n, cols);
            for (k, &w) in omegas.iter().enumerate() {
                let s = c64::new(0.0, w);
                kernel.solve_into(
                    s,
                    zr.as_ref().subcols(k * m, m),
                    Some(zi.as_ref().subcols(k * m, m)),
                    dyr.as_mut().subcols_mut(k * m, m),
                    dyi.as_mut().subcols_mut(k * m, m),
                    &mut scratch,
                );
            }
            all_steps.push(response(&dyr, &dyi, false));
            yr += &dyr;
            yi += &dyi;
        }
        let g = if steps == 0 {
            g0
        } else {
            response(&yr, &yi, true)
        };
        Refined {
            steps: all_steps,
            g,
        }
    }
}

/// Per-frequency error of `g` against the corrections `dg`, relative to each channel's peak over
/// the batch (`peaks`): `max_ij |δG_ij(ω_k)| / peak_ij`.
pub(super) fn relative_errors(dg: &[Mat<c64>], peaks: &Mat<f64>) -> Vec<f64> {
    dg.iter()
        .map(|e| {
            let mut worst = 0.0f64;
            for i in 0..e.nrows() {
                for j in 0..e.ncols() {
                    let v = e[(i, j)].norm();
                    if !v.is_finite() {
                        return f64::INFINITY;
                    }
                    if v > 0.0 {
                        worst = worst.max(v / peaks[(i, j)].max(f64::MIN_POSITIVE));
                    }
                }
            }
            worst
        })
        .collect()
}

/// Each channel's largest magnitude over a batch of responses.
pub(super) fn channel_peaks(g: &[Mat<c64>]) -> Mat<f64> {
    let (p, m) = g.first().map_or((0, 0), |x| (x.nrows(), x.ncols()));
    Mat::from_fn(p, m, |i, j| {
        g.iter().map(|x| x[(i, j)].norm()).fold(0.0, f64::max)
    })
}

/// Where the check looks: the ends of the band, two interior points, the three most lightly
/// damped resonances in the band, and the midpoints of the two closest pairs of resonances.
/// `poles` are the plant's eigenvalues (rigid-body ones excluded by the caller); the result is
/// sorted and free of duplicates.
pub(super) fn check_frequencies(poles: &[c64], band: (f64, f64)) -> Vec<f64> {
    let (lo, hi) = band;
    let mut w = vec![lo, hi];
    if lo > 0.0 && hi > lo {
        let r = hi / lo;
        w.push(lo * r.powf(1.0 / 3.0));
        w.push(lo * r.powf(2.0 / 3.0));
    } else if hi > lo {
        w.push(lo + (hi - lo) / 3.0);
        w.push(lo + 2.0 * (hi - lo) / 3.0);
    }
    let mut res: Vec<(f64, f64)> = poles
        .iter()
        .filter(|l| l.im > 0.0 && l.im >= lo && l.im <= hi)
        .map(|l| (l.im, -l.re / l.norm()))
        .collect();
    let mut by_damping = res.clone();
    by_damping.sort_by(|a, b| a.1.total_cmp(&b.1));
    w.extend(by_damping.iter().take(3).map(|r| r.0));
    res.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut gaps: Vec<(f64, f64)> = res
        .windows(2)
        .filter(|p| p[1].0 > p[0].0)
        .map(|p| ((p[1].0 - p[0].0) / p[1].0, 0.5 * (p[0].0 + p[1].0)))
        .collect();
    gaps.sort_by(|a, b| a.0.total_cmp(&b.0));
    w.extend(gaps.iter().take(2).map(|g| g.1));
    w.retain(|x| x.is_finite() && *x >= 0.0);
    w.sort_by(f64::total_cmp);
    w.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * a.abs().max(1.0));
    w
}
