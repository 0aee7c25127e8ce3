//! Small dense complex kernels on row-major slices: the partial elimination that condenses a
//! network onto its terminals, and a pivoted solve. They work on caller storage so the hot path
//! allocates nothing, and they report a vanishing pivot instead of producing inf/NaN.

use faer::c64;

/// Relative pivot threshold: a pivot below `PIVOT_RTOL · scale` is treated as zero. An exact
/// undamped resonance leaves a pivot of a few ulps of the diagonal; a frequency 1e-11 away from
/// it leaves ~2e-11 of it, so the threshold separates "on" from "near".
pub(crate) const PIVOT_RTOL: f64 = 1e-12;

/// Eliminates rows/columns `nt..n` of the n×n row-major matrix `d` with partial pivoting
/// restricted to those rows, leaving the Schur complement `D_tt − D_ti D_ii⁻¹ D_it` in the
/// leading `nt × nt` block. `scale` is the magnitude against which pivots are judged.
///
/// Returns `Err(p)` with the internal position `p − nt` whose pivot vanished.
pub(crate) fn condense_in_place(
    d: &mut [c64],
    n: usize,
    nt: usize,
    scale: f64,
) -> Result<(), usize> {
    let tol = PIVOT_RTOL * scale;
    for p in nt..n {
        // Pivot search among the remaining internal rows: permuting internal equations does
        // not change the Schur complement.
        let mut best = p;
        let mut best_abs = d[p * n + p].norm();
        for r in (p + 1)..n {
            let a = d[r * n + p].norm();
            if a > best_abs {
                best = r;
                best_abs = a;
            }
        }
        if best_abs.is_nan() || best_abs <= tol {
            return Err(p - nt);
        }
        if best != p {
            for j in 0..n {
                d.swap(p * n + j, best * n + j);
            }
        }
        let piv = d[p * n + p];
        let inv = c64::new(1.0, 0.0) / piv;
        let rows = (0..nt).chain((p + 1)..n);
        for r in rows {
            let f = d[r * n + p] * inv;
            if f == c64::new(0.0, 0.0) {
                continue;
            }
            for j in (0..nt).chain((p + 1)..n) {
                let v = d[p * n + j];
                d[r * n + j] -= f * v;
            }
        }
    }
    Ok(())
}

/// Solves `A X = B` in place (A: n×n row-major, destroyed; B: n×nrhs row-major, overwritten
/// by X) by Gaussian elimination with partial pivoting. `scale` judges pivots as above.
///
/// Returns `Err(p)` with the column whose pivot vanished.
pub(crate) fn solve_in_place(
    a: &mut [c64],
    n: usize,
    b: &mut [c64],
    nrhs: usize,
    scale: f64,
) -> Result<(), usize> {
    let tol = PIVOT_RTOL * scale;
    for p in 0..n {
        let mut best = p;
        let mut best_abs = a[p * n + p].norm();
        for r in (p + 1)..n {
            let v = a[r * n + p].norm();
            if v > best_abs {
                best = r;
                best_abs = v;
            }
        }
        if best_abs.is_nan() || best_abs <= tol {
            return Err(p);
        }
        if best != p {
            for j in 0..n {
                a.swap(p * n + j, best * n + j);
            }
            for j in 0..nrhs {
                b.swap(p * nrhs + j, best * nrhs + j);
            }
        }
        let inv = c64::new(1.0, 0.0) / a[p * n + p];
        for r in (p + 1)..n {
            let f = a[r * n + p] * inv;
            if f == c64::new(0.0, 0.0) {
                continue;
            }
            for j in (p + 1)..n {
                let v = a[p * n + j];
                a[r * n + j] -= f * v;
            }
            for j in 0..nrhs {
                let v = b[p * nrhs + j];
                b[r * nrhs + j] -= f * v;
            }
        }
    }
    for p in (0..n).rev() {
        let inv = c64::new(1.0, 0.0) / a[p * n + p];
        for j in 0..nrhs {
            let mut s = b[p * nrhs + j];
            for c in (p + 1)..n {
                s -= a[p * n + c] * b[c * nrhs + j];
            }
            b[p * nrhs + j] = s * inv;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solve_reproduces_a_known_solution() {
        // A x = b with x = [1, -2j, 3] for a non-symmetric complex A needing a pivot swap.
        let a0 = [
            c64::new(0.0, 0.0),
            c64::new(2.0, 1.0),
            c64::new(1.0, 0.0),
            c64::new(3.0, 0.0),
            c64::new(1.0, 0.0),
            c64::new(0.0, -1.0),
            c64::new(1.0, 1.0),
            c64::new(0.0, 0.0),
            c64::new(4.0, 0.0),
        ];
        let x = [c64::new(1.0, 0.0), c64::new(0.0, -2.0), c64::new(3.0, 0.0)];
        let mut b = [c64::new(0.0, 0.0); 3];
        for i in 0..3 {
            for j in 0..3 {
                b[i] += a0[i * 3 + j] * x[j];
            }
        }
        let mut a = a0;
        solve_in_place(&mut a, 3, &mut b, 1, 4.0).unwrap();
        for i in 0..3 {
            assert!((b[i] - x[i]).norm() < 1e-14);
        }
    }

    #[test]
    fn singular_pivot_is_reported() {
        let mut a = [
            c64::new(1.0, 0.0),
            c64::new(2.0, 0.0),
            c64::new(2.0, 0.0),
            c64::new(4.0, 0.0),
        ];
        let mut b = [c64::new(1.0, 0.0), c64::new(1.0, 0.0)];
        assert_eq!(solve_in_place(&mut a, 2, &mut b, 1, 4.0), Err(1));
    }
}
