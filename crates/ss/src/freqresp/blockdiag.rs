//! The block-diagonal path: eigenvectors for the well-conditioned eigenvalues and one dense block
//! for the ill-conditioned ones (rigid-body Jordan blocks, near-defective clusters).

use super::eigen::{RealEvd, real_evd};
use super::linalg::{frob, inv_norm1_estimate, mat_mul, norm1, small_inverse};
use super::modal::{Block, BlockModel};
use crate::{SsError, StateSpace};
use faer::linalg::matmul::matmul;
use faer::linalg::solvers::PartialPivLu;
use faer::prelude::*;
use faer::{Accum, Mat, Par, c64};

/// Individual eigenvalue (or eigenvalue-pair) condition above which an eigenvalue joins the
/// dense cluster block of the block-diagonal kernel.
/// A defective double eigenvalue computed in floating point has a condition near
/// `1/√(ε‖A‖)` (10⁵–10⁸); healthy modes of structural plants, even in physical coordinates, stay
/// near 1–10³.
const EIGENVALUE_CONDITION_LIMIT: f64 = 1e4;

/// A basis condition beyond which no refinement can recover the response (`ε·κ` near 10⁻⁴):
/// the block-diagonal form is refused outright. Below it the accuracy check decides.
const HOPELESS_CONDITION: f64 = 1e12;

/// The block-diagonal kernel, its basis `T` with the LU, the basis condition estimate and the
/// cluster size.
pub(super) type BlockDiagonal = (BlockModel, Mat<f64>, PartialPivLu<f64>, f64, usize);

/// Largest cluster the block-diagonal kernel keeps as one dense block.
const MAX_CLUSTER: usize = 64;

/// The block-diagonal kernel: eigenvectors for the well-conditioned eigenvalues, one orthonormal
/// basis `S` of the invariant subspace of the ill-conditioned ones (the oblique projection of a
/// fixed pseudo-random block along the good eigenvectors, using the left eigenvectors), and the
/// similarity `T = [V_good, S]`:
///
/// `T⁻¹ A T = blkdiag(Λ_good, A_S)`, `A_S = (T⁻¹ A S)_{bottom}`.
///
/// Returns `None` (and the reason) when the cluster is empty or too large, when `T` is poorly
/// conditioned, or when the decoupling residual `(T⁻¹ A S)_{top}` is not negligible.
///
/// `evd` is the real eigendecomposition of `sys.a()` with both eigenvector matrices; it is
/// computed here (with parallelism `par`) when it lacks the left ones.
pub(super) fn block_diagonal(
    sys: &StateSpace,
    evd: &RealEvd,
    par: Par,
) -> Result<Result<BlockDiagonal, String>, SsError> {
    let a = sys.a().as_ref();
    let n = a.nrows();
    let own;
    let evd = if evd.right.is_some() && evd.left.is_some() {
        evd
    } else {
        own = real_evd(a, true, true, par)?;
        &own
    };
    let (re, im) = (&evd.re, &evd.im);
    let (ur, ul) = (
        evd.right.as_ref().expect("asked for"),
        evd.left.as_ref().expect("asked for"),
    );
    // Walk the eigenvalue blocks, classify each by its condition number.
    let mut good: Vec<(usize, usize)> = Vec::new();
    let mut bad: Vec<(usize, usize)> = Vec::new();
    let mut dinv: Vec<Mat<f64>> = Vec::new();
    let mut j = 0;
    while j < n {
        let sz = if im[j] != 0.0 && j + 1 < n { 2 } else { 1 };
        let vb = ur.as_ref().subcols(j, sz);
        let yb = ul.as_ref().subcols(j, sz);
        let mut d = Mat::<f64>::zeros(sz, sz);
        matmul(
            d.as_mut(),
            Accum::Replace,
            yb.transpose(),
            vb,
            1.0,
            Par::Seq,
        );
        let cond = small_inverse(d.as_ref())
            .map(|di| {
                let k = frob(vb) * frob(yb) * frob(di.as_ref()) / sz as f64;
                (k, di)
            })
            .filter(|(k, _)| k.is_finite() && *k <= EIGENVALUE_CONDITION_LIMIT);
        match cond {
            Some((_, di)) => {
                good.push((j, sz));
                dinv.push(di);
            }
            None => bad.push((j, sz)),
        }
        j += sz;
    }
    let k: usize = bad.iter().map(|b| b.1).sum();
    if k == 0 {
        return Ok(Err(
            "no individually ill-conditioned eigenvalue to cluster".into()
        ));
    }
    if k > MAX_CLUSTER.max(n / 8) {
        return Ok(Err(format!(
            "{k} ill-conditioned eigenvalues: too many for one dense block"
        )));
    }
    let ng = n - k;
    // Oblique projector P = I − Σ V_b D_b⁻¹ Y_bᵀ onto the cluster's invariant subspace.
    let project = |z: &mut Mat<f64>| {
        for ((at, sz), di) in good.iter().zip(&dinv) {
            let vb = ur.as_ref().subcols(*at, *sz);
            let yb = ul.as_ref().subcols(*at, *sz);
            let mut t = Mat::<f64>::zeros(*sz, z.ncols());
            matmul(
                t.as_mut(),
                Accum::Replace,
                yb.transpose(),
                z.as_ref(),
                1.0,
                Par::Seq,
            );
            let t2 = mat_mul(di.as_ref(), t.as_ref());
            matmul(z.as_mut(), Accum::Add, vb, t2.as_ref(), -1.0, Par::Seq);
        }
    };
    let mut rng = crate::synth::SplitMix64::new(0x5EED_B10C);
    let mut z = Mat::<f64>::from_fn(n, k, |_, _| rng.normal());
    project(&mut z);
    let z = z.qr().compute_thin_Q();
    let mut z = z;
    project(&mut z);
    let s_basis = z.qr().compute_thin_Q();
    // T = [V_good, S].
    let mut t = Mat::<f64>::zeros(n, n);
    let mut blocks = Vec::with_capacity(good.len());
    let mut col = 0;
    for &(at, sz) in &good {
        t.as_mut()
            .subcols_mut(col, sz)
            .copy_from(ur.as_ref().subcols(at, sz));
        if sz == 2 {
            let (sr, b) = (re[at], im[at]);
            blocks.push(Block::Two {
                at: col,
                a: sr,
                b,
                c: -b,
                d: sr,
                l1: c64::new(sr, b),
                l2: c64::new(sr, -b),
            });
        } else {
            blocks.push(Block::One { at: col, a: re[at] });
        }
        col += sz;
    }
    t.as_mut().subcols_mut(ng, k).copy_from(s_basis.as_ref());
    let lu = t.partial_piv_lu();
    let kappa = norm1(t.as_ref()) * inv_norm1_estimate(&lu, n);
    if !kappa.is_finite() || kappa > HOPELESS_CONDITION {
        return Ok(Err(format!(
            "block-diagonal basis condition {kappa:.3e} exceeds {HOPELESS_CONDITION:.0e}"
        )));
    }
    let mut x = mat_mul(a, s_basis.as_ref());
    lu.solve_in_place(x.as_mut());
    let top = frob(x.as_ref().subrows(0, ng));
    if top > 1e-9 * frob(a) {
        return Ok(Err(format!(
            "the cluster does not decouple (residual {top:.3e})"
        )));
    }
    let a_s = x.as_ref().subrows(ng, k).to_owned();
    let mut r = sys.b().clone();
    lu.solve_in_place(r.as_mut());
    let l = mat_mul(sys.c().as_ref(), t.as_ref());
    Ok(Ok((
        BlockModel {
            blocks,
            dense: vec![(ng, a_s)],
            l,
            r,
        },
        t,
        lu,
        kappa,
        k,
    )))
}
