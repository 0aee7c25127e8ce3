//! Channels that are identically zero by the structure of the plant.
//!
//! `C (sI − A)⁻¹ B = Σ_k C A^k B / s^{k+1}`: when no chain of nonzero entries of `A` leads from
//! a state driven by input `j` (a nonzero of `B[:, j]`) to a state read by output `i` (a nonzero
//! of `C[i, :]`), every term `C_i A^k B_j` is an exact zero and `G_ij(s) ≡ D_ij` at every
//! frequency. This is the case of an input and an output on unconnected parts of a structure
//! (the free parts of a free-free model). A direct dense LU keeps those zeros; kernels that mix
//! the states (eigenvectors, the orthogonal Hessenberg basis) return rounding noise of the size
//! of the row's and column's other channels instead. The noise is not an error of the kernel
//! on any channel that has a response, but a channel without a response has no peak to measure
//! it against: the kernels therefore write those channels exactly and the accuracy check leaves
//! them out.

use faer::MatRef;

/// `mask[i·m + j]` is true when output `i` cannot see input `j` through `A` (see the module
/// documentation). Costs one pass over `A` and a graph search per input, O(m·nnz(A)).
pub(super) fn structural_zeros(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
) -> Vec<bool> {
    let n = a.nrows();
    let (p, m) = (c.nrows(), b.ncols());
    // Successors of state k: the states l with A[l, k] ≠ 0 (ẋ_l depends on x_k).
    let mut start = Vec::with_capacity(n + 1);
    let mut next = Vec::new();
    start.push(0);
    for k in 0..n {
        for l in 0..n {
            if a[(l, k)] != 0.0 {
                next.push(l);
            }
        }
        start.push(next.len());
    }
    let mut mask = vec![false; p * m];
    let mut seen = vec![false; n];
    let mut stack = Vec::with_capacity(n);
    for j in 0..m {
        seen.iter_mut().for_each(|s| *s = false);
        stack.clear();
        for k in 0..n {
            if b[(k, j)] != 0.0 {
                seen[k] = true;
                stack.push(k);
            }
        }
        while let Some(k) = stack.pop() {
            for &l in &next[start[k]..start[k + 1]] {
                if !seen[l] {
                    seen[l] = true;
                    stack.push(l);
                }
            }
        }
        for i in 0..p {
            mask[i * m + j] = !(0..n).any(|k| seen[k] && c[(i, k)] != 0.0);
        }
    }
    mask
}
