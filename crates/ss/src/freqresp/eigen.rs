//! The eigen path: faer's real eigendecomposition `A = V Λ V⁻¹`, with `V = [v_r v_i …]` real and
//! `Λ` real block-diagonal, turned into the block kernel on `C V`, `V⁻¹ B`.

use super::linalg::{inv_norm1_estimate, mat_mul, norm1};
use super::modal::{Block, BlockModel};
use crate::SsError;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::solvers::PartialPivLu;
use faer::prelude::*;
use faer::{Mat, MatRef, Par, c64};

/// faer's real eigensolver on `a` with parallelism `par`: real and imaginary parts of the eigenvalues and,
/// where asked, the right and left eigenvector matrices, packed `[v_r, v_i]` per conjugate pair.
pub(super) struct RealEvd {
    pub(super) re: Vec<f64>,
    pub(super) im: Vec<f64>,
    pub(super) right: Option<Mat<f64>>,
    pub(super) left: Option<Mat<f64>>,
}

pub(super) fn real_evd(
    a: MatRef<'_, f64>,
    right: bool,
    left: bool,
    par: Par,
) -> Result<RealEvd, SsError> {
    use faer::linalg::evd::ComputeEigenvectors as Want;
    let n = a.nrows();
    if n != a.ncols() {
        return Err(SsError::Dimension {
            name: "A",
            rows: n,
            cols: a.ncols(),
            expected: "square".into(),
        });
    }
    let mut ur = right.then(|| Mat::<f64>::zeros(n, n));
    let mut ul = left.then(|| Mat::<f64>::zeros(n, n));
    let mut s_re = faer::diag::Diag::<f64>::zeros(n);
    let mut s_im = faer::diag::Diag::<f64>::zeros(n);
    if n > 0 {
        let want = |w: bool| if w { Want::Yes } else { Want::No };
        let scratch = faer::linalg::evd::evd_scratch::<f64>(
            n,
            want(left),
            want(right),
            par,
            Default::default(),
        );
        let mut mem = MemBuffer::new(scratch);
        faer::linalg::evd::evd_real(
            a,
            s_re.as_mut(),
            s_im.as_mut(),
            ul.as_mut().map(|m| m.as_mut()),
            ur.as_mut().map(|m| m.as_mut()),
            par,
            MemStack::new(&mut mem),
            Default::default(),
        )
        .map_err(|_| SsError::EigenFailed { n })?;
    }
    Ok(RealEvd {
        re: (0..n).map(|i| s_re[i]).collect(),
        im: (0..n).map(|i| s_im[i]).collect(),
        right: ur,
        left: ul,
    })
}

/// Eigenvalues only (sequential).
pub(crate) fn real_eigen_values(a: MatRef<'_, f64>) -> Result<Vec<c64>, SsError> {
    let e = real_evd(a, false, false, Par::Seq)?;
    Ok(e.re
        .iter()
        .zip(&e.im)
        .map(|(&r, &i)| c64::new(r, i))
        .collect())
}

/// The eigen kernel from the real eigendecomposition (`re`, `im`, right vectors `u` of `A`):
/// blocks `[[σ, β], [−β, σ]]` per conjugate pair, `L = C U`, `R = U⁻¹ B`. Returns the kernel,
/// the LU of `U` and the 1-norm condition estimate of `U` (infinite when `U` is singular).
pub(super) fn eigen_kernel(
    b: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    re: &[f64],
    im: &[f64],
    u: &Mat<f64>,
) -> (BlockModel, PartialPivLu<f64>, f64) {
    let n = u.nrows();
    let lu = u.partial_piv_lu();
    let kappa = norm1(u.as_ref()) * inv_norm1_estimate(&lu, n);
    let kappa = if kappa.is_finite() {
        kappa
    } else {
        f64::INFINITY
    };
    let mut blocks = Vec::with_capacity(n);
    let mut j = 0;
    while j < n {
        if im[j] != 0.0 && j + 1 < n {
            let (s, b) = (re[j], im[j]);
            blocks.push(Block::Two {
                at: j,
                a: s,
                b,
                c: -b,
                d: s,
                l1: c64::new(s, b),
                l2: c64::new(s, -b),
            });
            j += 2;
        } else {
            blocks.push(Block::One { at: j, a: re[j] });
            j += 1;
        }
    }
    let mut r = b.to_owned();
    lu.solve_in_place(r.as_mut());
    let l = mat_mul(c, u.as_ref());
    (
        BlockModel {
            blocks,
            dense: Vec::new(),
            l,
            r,
        },
        lu,
        kappa,
    )
}
