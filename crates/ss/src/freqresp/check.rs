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
    /// The rounding floor of the first correction, per frequency (when asked for): the
    /// correction a residual made only of rounding errors of size
    /// `ε(|B| + |ω||X| + |A||X|)` would give.
    pub(super) floor: Option<Vec<Mat<c64>>>,
}

impl Refined {
    /// The structurally zero channels (`zeros`, output-major) set to their exact value `D`,
    /// with no correction and no floor: they take no part in the check.
    pub(super) fn mask(&mut self, zeros: &[bool], d: &Mat<f64>) {
        let each = |g: &mut Mat<c64>, value: bool| {
            let m = g.ncols();
            for (idx, _) in zeros.iter().enumerate().filter(|(_, z)| **z) {
                let (i, j) = (idx / m, idx % m);
                g[(i, j)] = c64::new(if value { d[(i, j)] } else { 0.0 }, 0.0);
            }
        };
        self.g.iter_mut().for_each(|g| each(g, true));
        for step in &mut self.steps {
            step.iter_mut().for_each(|g| each(g, false));
        }
        if let Some(f) = &mut self.floor {
            f.iter_mut().for_each(|g| each(g, false));
        }
    }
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
        with_floor: bool,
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
        let mut floor = None;
        for step in 0..steps {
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
            if step == 0 && with_floor {
                // |A|(|Xr| + |Xi|) and the componentwise rounding bound of the residual, with
                // fixed pseudo-random signs so that its image through the solve is typical.
                let abs_a = Mat::<f64>::from_fn(n, n, |i, j| self.a[(i, j)].abs());
                let ax = Mat::<f64>::from_fn(n, cols, |i, c| xr[(i, c)].abs() + xi[(i, c)].abs());
                let aax = mat_mul(abs_a.as_ref(), ax.as_ref());
                let mut rng = crate::synth::SplitMix64::new(0x00F1_0012);
                let eps = f64::EPSILON;
                let mut nr = Mat::<f64>::zeros(n, cols);
                for (k, &w) in omegas.iter().enumerate() {
                    for j in 0..m {
                        let c = k * m + j;
                        for i in 0..n {
                            let sign = if rng.next_u64() & 1 == 0 { 1.0 } else { -1.0 };
                            nr[(i, c)] = sign
                                * eps
                                * (self.b[(i, j)].abs() + w.abs() * ax[(i, c)] + aax[(i, c)]);
                        }
                    }
                }
                let z = self.basis.solve(nr);
                let mut fr = Mat::<f64>::zeros(n, cols);
                let mut fi = Mat::<f64>::zeros(n, cols);
                for (k, &w) in omegas.iter().enumerate() {
                    kernel.solve_into(
                        c64::new(0.0, w),
                        z.as_ref().subcols(k * m, m),
                        None,
                        fr.as_mut().subcols_mut(k * m, m),
                        fi.as_mut().subcols_mut(k * m, m),
                        &mut scratch,
                    );
                }
                floor = Some(response(&fr, &fi, false));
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
            floor,
        }
    }
}

/// Per-frequency errors relative to each channel's peak over the batch (`peaks`): the size of
/// the corrections `dg`, `max_ij |δG_ij(ω_k)| / peak_ij`, and their excess over three times
/// the channel's rounding floor (`floors`, largest over the batch), which no double-precision
/// solve can resolve: `max_ij (|δG_ij(ω_k)| − 3·floor_ij)⁺ / peak_ij`.
pub(super) fn relative_errors(
    dg: &[Mat<c64>],
    peaks: &Mat<f64>,
    floors: Option<&Mat<f64>>,
) -> (Vec<f64>, Vec<f64>) {
    let mut raw = Vec::with_capacity(dg.len());
    let mut excess = Vec::with_capacity(dg.len());
    for e in dg {
        let (mut worst, mut worst_excess) = (0.0f64, 0.0f64);
        for i in 0..e.nrows() {
            for j in 0..e.ncols() {
                let v = e[(i, j)].norm();
                let peak = peaks[(i, j)].max(f64::MIN_POSITIVE);
                if !v.is_finite() {
                    worst = f64::INFINITY;
                    worst_excess = f64::INFINITY;
                    continue;
                }
                let fl = floors.map_or(0.0, |f| 3.0 * f[(i, j)]);
                worst = worst.max(v / peak);
                worst_excess = worst_excess.max((v - fl).max(0.0) / peak);
            }
        }
        raw.push(worst);
        excess.push(worst_excess);
    }
    (raw, excess)
}

/// Below this fraction of the largest peak in its row or column, a channel is measured against
/// that fraction instead of its own peak: a coupling that is structurally zero (an input and an
/// output on unconnected parts of a free-free structure) has no peak to be relative to.
pub(super) const NEGLIGIBLE_CHANNEL: f64 = 1e-6;

/// Each channel's largest magnitude over a batch of responses, raised to
/// [`NEGLIGIBLE_CHANNEL`] times the largest peak of its row or column.
pub(super) fn channel_peaks(g: &[Mat<c64>]) -> Mat<f64> {
    let (p, m) = g.first().map_or((0, 0), |x| (x.nrows(), x.ncols()));
    let raw = Mat::from_fn(p, m, |i, j| {
        g.iter().map(|x| x[(i, j)].norm()).fold(0.0, f64::max)
    });
    let row: Vec<f64> = (0..p)
        .map(|i| (0..m).map(|j| raw[(i, j)]).fold(0.0, f64::max))
        .collect();
    let col: Vec<f64> = (0..m)
        .map(|j| (0..p).map(|i| raw[(i, j)]).fold(0.0, f64::max))
        .collect();
    Mat::from_fn(p, m, |i, j| {
        raw[(i, j)].max(NEGLIGIBLE_CHANNEL * row[i].max(col[j]))
    })
}

/// Each channel's largest magnitude (no floor): for the rounding floors.
pub(super) fn channel_max(g: &[Mat<c64>]) -> Mat<f64> {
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
