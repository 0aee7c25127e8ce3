//! Dense helpers shared by the kernels: norms, a condition estimate, balancing, products.

use crate::{SsError, StateSpace};
use faer::linalg::matmul::matmul;
use faer::prelude::*;
use faer::{Accum, Mat, MatRef, Par};

/// Estimates `‖X⁻¹‖₁` from an LU of `X` (Hager–Higham, a few solves).
pub(super) fn inv_norm1_estimate(lu: &faer::linalg::solvers::PartialPivLu<f64>, n: usize) -> f64 {
    if n == 0 {
        return 0.0;
    }
    let mut x = Mat::<f64>::from_fn(n, 1, |_, _| 1.0 / n as f64);
    let mut est = 0.0;
    let mut last_j = usize::MAX;
    for _ in 0..5 {
        lu.solve_in_place(x.as_mut());
        let y_norm: f64 = (0..n).map(|i| x[(i, 0)].abs()).sum();
        if y_norm <= est {
            break;
        }
        est = y_norm;
        let mut z = Mat::<f64>::from_fn(n, 1, |i, _| if x[(i, 0)] >= 0.0 { 1.0 } else { -1.0 });
        lu.solve_transpose_in_place(z.as_mut());
        let (mut j, mut zmax) = (0, -1.0);
        for i in 0..n {
            if z[(i, 0)].abs() > zmax {
                zmax = z[(i, 0)].abs();
                j = i;
            }
        }
        if j == last_j {
            break;
        }
        last_j = j;
        x = Mat::<f64>::zeros(n, 1);
        x[(j, 0)] = 1.0;
    }
    // Higham's alternating-sign vector guards against the estimator's known failure cases.
    let mut v = Mat::<f64>::from_fn(n, 1, |i, _| {
        let s = if i % 2 == 0 { 1.0 } else { -1.0 };
        s * (1.0 + i as f64 / (n.max(2) - 1) as f64)
    });
    lu.solve_in_place(v.as_mut());
    let alt = 2.0 * (0..n).map(|i| v[(i, 0)].abs()).sum::<f64>() / (3.0 * n as f64);
    est.max(alt)
}

/// Whether `A` is singular to working precision (reciprocal 1-norm condition below 10⁻¹⁰, from
/// one LU: a few per cent of an eigendecomposition). A singular `A` has an eigenvalue at 0, and
/// on a plant in physical coordinates that is a rigid-body mode, a Jordan block: a hint of what
/// to compute, never a verdict on the kernel.
pub(super) fn singular_hint(a: MatRef<'_, f64>) -> bool {
    let n = a.nrows();
    if n == 0 {
        return false;
    }
    let lu = a.partial_piv_lu();
    let kappa = norm1(a) * inv_norm1_estimate(&lu, n);
    !(kappa.is_finite() && kappa < 1e10)
}

pub(super) fn norm1(a: MatRef<'_, f64>) -> f64 {
    (0..a.ncols())
        .map(|j| (0..a.nrows()).map(|i| a[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// Diagonal balancing by powers of two (EISPACK `balanc`, LAPACK `dgebal` without
/// permutations): `A ← S⁻¹AS`, `B ← S⁻¹B`, `C ← CS`, iterated until no row/column pair gains
/// more than 5 %. Exact in floating point, the transfer function is unchanged, and the
/// eigenvalue, eigenvector and Hessenberg computations that follow see comparable row and column
/// norms: badly scaled physical-coordinate plants (a 20 kg seat on a 2500 kg airframe) keep
/// their accuracy.
pub(super) fn balance(sys: &StateSpace) -> Result<StateSpace, SsError> {
    let mut a = sys.a().clone();
    let mut b = sys.b().clone();
    let mut c = sys.c().clone();
    let n = a.nrows();
    let radix = 2.0f64;
    let b2 = radix * radix;
    for _ in 0..100 {
        let mut converged = true;
        for i in 0..n {
            let (mut col, mut row) = (0.0f64, 0.0f64);
            for j in 0..n {
                if j != i {
                    col += a[(j, i)].abs();
                    row += a[(i, j)].abs();
                }
            }
            if col == 0.0 || row == 0.0 {
                continue;
            }
            let total = col + row;
            let mut f = 1.0;
            let mut g = row / radix;
            while col < g && f < 1e150 {
                f *= radix;
                col *= b2;
            }
            g = row * radix;
            while col >= g && f > 1e-150 {
                f /= radix;
                col /= b2;
            }
            if (col + row) / f < 0.95 * total {
                converged = false;
                let inv = 1.0 / f;
                for j in 0..n {
                    a[(i, j)] *= inv;
                    a[(j, i)] *= f;
                }
                for j in 0..b.ncols() {
                    b[(i, j)] *= inv;
                }
                for r in 0..c.nrows() {
                    c[(r, i)] *= f;
                }
            }
        }
        if converged {
            break;
        }
    }
    StateSpace::new(
        a,
        b,
        c,
        sys.d().clone(),
        sys.inputs().to_vec(),
        sys.outputs().to_vec(),
    )
}

pub(super) fn mat_mul(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    let mut out = Mat::<f64>::zeros(a.nrows(), b.ncols());
    matmul(out.as_mut(), Accum::Replace, a, b, 1.0, Par::Seq);
    out
}

pub(super) fn frob(a: MatRef<'_, f64>) -> f64 {
    let mut s = 0.0;
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            s += a[(i, j)] * a[(i, j)];
        }
    }
    s.sqrt()
}

/// Inverse of a 1×1 or 2×2 real matrix, `None` when singular to working precision.
pub(super) fn small_inverse(d: MatRef<'_, f64>) -> Option<Mat<f64>> {
    match d.nrows() {
        1 => (d[(0, 0)] != 0.0).then(|| Mat::from_fn(1, 1, |_, _| 1.0 / d[(0, 0)])),
        _ => {
            let det = d[(0, 0)] * d[(1, 1)] - d[(0, 1)] * d[(1, 0)];
            let scale = frob(d).powi(2);
            if det.abs() <= 1e-300 || det.abs() <= f64::EPSILON * scale * 1e-3 {
                return None;
            }
            Some(faer::mat![
                [d[(1, 1)] / det, -d[(0, 1)] / det],
                [-d[(1, 0)] / det, d[(0, 0)] / det]
            ])
        }
    }
}
