//! Interconnection in state space (python-control's `append`, `series`, `parallel`,
//! `feedback`) and the frequency-domain closure of a frequency-dependent device loop.
//!
//! The closure follows the device convention (docs/theory.md): the plant's inputs are split into
//! exogenous loads `w` and device forces `u`, its outputs into performance sensors `z` and device
//! terminals `y`; a device returns `f_A = K(ω) y` and the plant receives `−f_A` on `u`, so
//!
//! ```text
//! y = (I + G_yu K)⁻¹ G_yw w,      z = G_zw w − G_zu K y.
//! ```

use crate::closure::{ClosureScratch, LoopCache};
use crate::{Channel, SsError, StateSpace};
use faer::linalg::matmul::matmul;
use faer::linalg::solvers::DenseSolveCore;
use faer::{Accum, Mat, MatRef, Par, c64};

fn mul(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    let mut out = Mat::<f64>::zeros(a.nrows(), b.ncols());
    matmul(out.as_mut(), Accum::Replace, a, b, 1.0, Par::Seq);
    out
}

fn blkdiag(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    let mut out = Mat::<f64>::zeros(a.nrows() + b.nrows(), a.ncols() + b.ncols());
    out.as_mut()
        .submatrix_mut(0, 0, a.nrows(), a.ncols())
        .copy_from(a);
    out.as_mut()
        .submatrix_mut(a.nrows(), a.ncols(), b.nrows(), b.ncols())
        .copy_from(b);
    out
}

fn concat<T: Clone>(a: &[T], b: &[T]) -> Vec<T> {
    a.iter().chain(b).cloned().collect()
}

/// Block-diagonal combination: states, inputs and outputs of `s1` then `s2`.
///
/// # Errors
/// [`SsError::DuplicateChannel`] if the two share a channel name.
pub fn append(s1: &StateSpace, s2: &StateSpace) -> Result<StateSpace, SsError> {
    StateSpace::new(
        blkdiag(s1.a().as_ref(), s2.a().as_ref()),
        blkdiag(s1.b().as_ref(), s2.b().as_ref()),
        blkdiag(s1.c().as_ref(), s2.c().as_ref()),
        blkdiag(s1.d().as_ref(), s2.d().as_ref()),
        concat(s1.inputs(), s2.inputs()),
        concat(s1.outputs(), s2.outputs()),
    )
}

/// Series connection `y = G₂ G₁ u`: every output of `s1` drives the input of `s2` with the same
/// position. The result has the inputs of `s1` and the outputs of `s2`; states `[x₁; x₂]`:
///
/// ```text
/// A = [[A₁, 0], [B₂C₁, A₂]],  B = [B₁; B₂D₁],  C = [D₂C₁, C₂],  D = D₂D₁.
/// ```
///
/// # Errors
/// [`SsError::Incompatible`] if `s1` has not as many outputs as `s2` has inputs.
pub fn series(s1: &StateSpace, s2: &StateSpace) -> Result<StateSpace, SsError> {
    if s1.n_outputs() != s2.n_inputs() {
        return Err(SsError::Incompatible {
            reason: format!(
                "series: the first system has {} outputs, the second {} inputs",
                s1.n_outputs(),
                s2.n_inputs()
            ),
        });
    }
    let (n1, n2) = (s1.n_states(), s2.n_states());
    let mut a = blkdiag(s1.a().as_ref(), s2.a().as_ref());
    let b2c1 = mul(s2.b().as_ref(), s1.c().as_ref());
    a.as_mut()
        .submatrix_mut(n1, 0, n2, n1)
        .copy_from(b2c1.as_ref());
    let m = s1.n_inputs();
    let mut b = Mat::<f64>::zeros(n1 + n2, m);
    b.as_mut()
        .submatrix_mut(0, 0, n1, m)
        .copy_from(s1.b().as_ref());
    b.as_mut()
        .submatrix_mut(n1, 0, n2, m)
        .copy_from(mul(s2.b().as_ref(), s1.d().as_ref()).as_ref());
    let p = s2.n_outputs();
    let mut c = Mat::<f64>::zeros(p, n1 + n2);
    c.as_mut()
        .submatrix_mut(0, 0, p, n1)
        .copy_from(mul(s2.d().as_ref(), s1.c().as_ref()).as_ref());
    c.as_mut()
        .submatrix_mut(0, n1, p, n2)
        .copy_from(s2.c().as_ref());
    let d = mul(s2.d().as_ref(), s1.d().as_ref());
    StateSpace::new(a, b, c, d, s1.inputs().to_vec(), s2.outputs().to_vec())
}

/// Parallel connection `y = (G₁ + G₂) u`: same inputs, outputs summed. Channels are those of
/// `s1`.
///
/// # Errors
/// [`SsError::Incompatible`] if the input or output counts differ.
pub fn parallel(s1: &StateSpace, s2: &StateSpace) -> Result<StateSpace, SsError> {
    if s1.n_inputs() != s2.n_inputs() || s1.n_outputs() != s2.n_outputs() {
        return Err(SsError::Incompatible {
            reason: format!(
                "parallel: {}x{} and {}x{} systems",
                s1.n_outputs(),
                s1.n_inputs(),
                s2.n_outputs(),
                s2.n_inputs()
            ),
        });
    }
    let b = Mat::<f64>::from_fn(s1.n_states() + s2.n_states(), s1.n_inputs(), |i, j| {
        if i < s1.n_states() {
            s1.b()[(i, j)]
        } else {
            s2.b()[(i - s1.n_states(), j)]
        }
    });
    let c = Mat::<f64>::from_fn(s1.n_outputs(), s1.n_states() + s2.n_states(), |i, j| {
        if j < s1.n_states() {
            s1.c()[(i, j)]
        } else {
            s2.c()[(i, j - s1.n_states())]
        }
    });
    let d = Mat::<f64>::from_fn(s1.n_outputs(), s1.n_inputs(), |i, j| {
        s1.d()[(i, j)] + s2.d()[(i, j)]
    });
    StateSpace::new(
        blkdiag(s1.a().as_ref(), s2.a().as_ref()),
        b,
        c,
        d,
        s1.inputs().to_vec(),
        s1.outputs().to_vec(),
    )
}

/// The sign of a feedback connection.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FeedbackSign {
    /// `u₁ = r − y₂` (python-control's default, `sign = −1`).
    Negative,
    /// `u₁ = r + y₂`.
    Positive,
}

impl FeedbackSign {
    fn value(self) -> f64 {
        match self {
            FeedbackSign::Negative => -1.0,
            FeedbackSign::Positive => 1.0,
        }
    }
}

/// Feedback connection with python-control's semantics: `u₁ = r ± y₂`, `u₂ = y₁`, output `y₁`.
/// `s2` may be a static gain (no states, see [`static_gain`]). With σ = ±1 the sign:
///
/// ```text
/// u₁ = F (r + σ D₂ C₁ x₁ + σ C₂ x₂),   F = (I − σ D₂ D₁)⁻¹
/// ẋ₁ = A₁x₁ + B₁u₁,   ẋ₂ = A₂x₂ + B₂(C₁x₁ + D₁u₁),   y = C₁x₁ + D₁u₁.
/// ```
///
/// The result keeps the channels of `s1`.
///
/// # Errors
/// [`SsError::Incompatible`] if `s2` is not `m₁ × p₁`-shaped (inputs = outputs of `s1`, outputs =
/// inputs of `s1`); [`SsError::IllPosedLoop`] if `I − σD₂D₁` is singular.
///
/// ```
/// use faer::mat;
/// use rotorvib_ss::{feedback, static_gain, FeedbackSign, StateSpace};
/// // 1/(s + 1) with unit negative feedback is 1/(s + 2).
/// let g = StateSpace::unnamed(mat![[-1.0]], mat![[1.0]], mat![[1.0]], mat![[0.0]]).unwrap();
/// let k = static_gain(mat![[1.0]]).unwrap();
/// let cl = feedback(&g, &k, FeedbackSign::Negative).unwrap();
/// assert_eq!(cl.a()[(0, 0)], -2.0);
/// ```
pub fn feedback(
    s1: &StateSpace,
    s2: &StateSpace,
    sign: FeedbackSign,
) -> Result<StateSpace, SsError> {
    let (n1, n2) = (s1.n_states(), s2.n_states());
    let (m1, p1) = (s1.n_inputs(), s1.n_outputs());
    if s2.n_inputs() != p1 || s2.n_outputs() != m1 {
        return Err(SsError::Incompatible {
            reason: format!(
                "feedback: the loop system is {}x{}, expected {}x{} (outputs x inputs)",
                s2.n_outputs(),
                s2.n_inputs(),
                m1,
                p1
            ),
        });
    }
    let sg = sign.value();
    let d2d1 = mul(s2.d().as_ref(), s1.d().as_ref());
    let e = Mat::<f64>::from_fn(m1, m1, |i, j| f64::from(i == j) - sg * d2d1[(i, j)]);
    let rcond = rcond_real(e.as_ref());
    if rcond < 1e-13 {
        return Err(SsError::IllPosedLoop {
            omega_rad_s: f64::INFINITY,
            rcond,
        });
    }
    let f = e.partial_piv_lu().inverse();
    // u₁ = F r + F σ D₂ C₁ x₁ + F σ C₂ x₂ = F r + Kx x, Kx = [σ F D₂ C₁, σ F C₂].
    let fd2c1 = mul(mul(f.as_ref(), s2.d().as_ref()).as_ref(), s1.c().as_ref());
    let fc2 = mul(f.as_ref(), s2.c().as_ref());
    let kx = Mat::<f64>::from_fn(m1, n1 + n2, |i, j| {
        sg * if j < n1 {
            fd2c1[(i, j)]
        } else {
            fc2[(i, j - n1)]
        }
    });
    // y₁ = C₁x₁ + D₁u₁ = [C₁, 0] x + D₁ Kx x + D₁ F r.
    let d1kx = mul(s1.d().as_ref(), kx.as_ref());
    let cy = Mat::<f64>::from_fn(p1, n1 + n2, |i, j| {
        d1kx[(i, j)] + if j < n1 { s1.c()[(i, j)] } else { 0.0 }
    });
    let dy = mul(s1.d().as_ref(), f.as_ref());
    // ẋ = [A₁ 0; 0 A₂] x + [B₁; B₂D₁] u₁ + [0; B₂C₁] x₁.
    let mut a = blkdiag(s1.a().as_ref(), s2.a().as_ref());
    let bu = Mat::<f64>::from_fn(
        n1 + n2,
        m1,
        |i, j| {
            if i < n1 { s1.b()[(i, j)] } else { 0.0 }
        },
    );
    let b2d1 = mul(s2.b().as_ref(), s1.d().as_ref());
    let mut bu = bu;
    bu.as_mut()
        .submatrix_mut(n1, 0, n2, m1)
        .copy_from(b2d1.as_ref());
    let b2c1 = mul(s2.b().as_ref(), s1.c().as_ref());
    {
        let mut blk = a.as_mut().submatrix_mut(n1, 0, n2, n1);
        for i in 0..n2 {
            for j in 0..n1 {
                blk[(i, j)] += b2c1[(i, j)];
            }
        }
    }
    matmul(
        a.as_mut(),
        Accum::Add,
        bu.as_ref(),
        kx.as_ref(),
        1.0,
        Par::Seq,
    );
    let b = mul(bu.as_ref(), f.as_ref());
    StateSpace::new(a, b, cy, dy, s1.inputs().to_vec(), s1.outputs().to_vec())
}

/// Reciprocal 1-norm condition number of a small real matrix (explicit inverse).
fn rcond_real(m: MatRef<'_, f64>) -> f64 {
    let n = m.nrows();
    if n == 0 {
        return 1.0;
    }
    let inv = m.partial_piv_lu().inverse();
    let n1 = |x: MatRef<'_, f64>| {
        (0..n)
            .map(|j| (0..n).map(|i| x[(i, j)].abs()).sum::<f64>())
            .fold(0.0, f64::max)
    };
    let r = 1.0 / (n1(m) * n1(inv.as_ref()));
    if r.is_finite() { r } else { 0.0 }
}

/// The four plant blocks of a device loop at one frequency.
#[derive(Debug, Clone)]
pub struct LoopBlocks {
    /// `G_zw`: performance outputs from loads (nz×nw).
    pub gzw: Mat<c64>,
    /// `G_zu`: performance outputs from device forces (nz×nu).
    pub gzu: Mat<c64>,
    /// `G_yw`: device terminals from loads (ny×nw).
    pub gyw: Mat<c64>,
    /// `G_yu`: device terminals from device forces (ny×nu).
    pub gyu: Mat<c64>,
}

/// The closed-loop response of one load vector.
#[derive(Debug, Clone)]
pub struct ClosedResponse {
    /// Performance outputs `z` (nz).
    pub z: Vec<c64>,
    /// Device terminal motions `y` (ny).
    pub y: Vec<c64>,
}

impl LoopBlocks {
    /// Splits a full `G = [[G_zw, G_zu], [G_yw, G_yu]]` evaluated on the outputs `[z; y]` and
    /// inputs `[w; u]` (in that order) with `nz` performance outputs and `nw` loads.
    ///
    /// # Panics
    /// If `nz` or `nw` exceed the matrix (a programming error).
    pub fn split(g: MatRef<'_, c64>, nz: usize, nw: usize) -> LoopBlocks {
        let (p, m) = (g.nrows(), g.ncols());
        assert!(nz <= p && nw <= m);
        LoopBlocks {
            gzw: g.submatrix(0, 0, nz, nw).to_owned(),
            gzu: g.submatrix(0, nw, nz, m - nw).to_owned(),
            gyw: g.submatrix(nz, 0, p - nz, nw).to_owned(),
            gyu: g.submatrix(nz, nw, p - nz, m - nw).to_owned(),
        }
    }

    /// Closes the loop with the device matrix `k` (nu×ny) for the load vector `w` (nw):
    /// `y = (I + G_yu K)⁻¹ G_yw w`, `z = G_zw w − G_zu K y`, by the kernel of
    /// [`crate::closure`] (terminal rows taken as displacement). Allocates per call: hot loops
    /// cache a [`LoopCache`] and close with [`LoopCache::begin`].
    ///
    /// # Errors
    /// [`SsError::Incompatible`] for wrong shapes; [`SsError::IllPosedLoop`] (with
    /// `omega_rad_s`) if `I + G_yu K` is singular.
    pub fn close(
        &self,
        k: MatRef<'_, c64>,
        w: &[c64],
        omega_rad_s: f64,
    ) -> Result<ClosedResponse, SsError> {
        let (ny, nu) = (self.gyu.nrows(), self.gyu.ncols());
        if k.nrows() != nu || k.ncols() != ny || w.len() != self.gzw.ncols() {
            return Err(SsError::Incompatible {
                reason: format!(
                    "loop closure: K is {}x{} (expected {nu}x{ny}), load has {} entries (expected {})",
                    k.nrows(),
                    k.ncols(),
                    w.len(),
                    self.gzw.ncols()
                ),
            });
        }
        let wv = Mat::<c64>::from_fn(w.len(), 1, |i, _| w[i]);
        let cache = LoopCache::from_displacement_blocks(self, wv.as_ref(), omega_rad_s)?;
        let mut scratch = ClosureScratch::for_cache(&cache);
        let out = close_dense(&cache, &mut scratch, k)?;
        Ok(ClosedResponse {
            z: out.z(0).to_vec(),
            y: out.y(0).to_vec(),
        })
    }

    /// The closed-loop transfer matrix `T_zw = G_zw − G_zu K (I + G_yu K)⁻¹ G_yw` (nz×nw).
    ///
    /// # Errors
    /// As [`LoopBlocks::close`].
    pub fn closed_transfer(
        &self,
        k: MatRef<'_, c64>,
        omega_rad_s: f64,
    ) -> Result<Mat<c64>, SsError> {
        let (ny, nu, nw) = (self.gyu.nrows(), self.gyu.ncols(), self.gzw.ncols());
        if k.nrows() != nu || k.ncols() != ny {
            return Err(SsError::Incompatible {
                reason: format!(
                    "loop closure: K is {}x{} (expected {nu}x{ny})",
                    k.nrows(),
                    k.ncols()
                ),
            });
        }
        let cache = LoopCache::from_displacement_blocks(
            self,
            Mat::<c64>::identity(nw, nw).as_ref(),
            omega_rad_s,
        )?;
        let mut scratch = ClosureScratch::for_cache(&cache);
        let out = close_dense(&cache, &mut scratch, k)?;
        let nz = self.gzw.nrows();
        Ok(Mat::from_fn(nz, nw, |i, j| out.z(j)[i]))
    }
}

/// Closes `cache` with a dense device matrix `k` (nu × ny) tied one to one to the loop channels.
fn close_dense<'a>(
    cache: &'a LoopCache,
    scratch: &'a mut ClosureScratch,
    k: MatRef<'_, c64>,
) -> Result<crate::closure::ClosedView<'a>, SsError> {
    let rows: Vec<usize> = (0..k.nrows()).collect();
    let cols: Vec<usize> = (0..k.ncols()).collect();
    let mut closing = cache.begin(scratch);
    if k.nrows() > 0 && k.ncols() > 0 {
        closing.add_device(k, &cols, &rows)?;
    }
    closing.finish()
}

/// A static gain as a state-space system with no states (channels named `u…`/`y…`).
///
/// # Errors
/// [`SsError::NonFinite`] for a non-finite gain.
pub fn static_gain(k: Mat<f64>) -> Result<StateSpace, SsError> {
    let (p, m) = (k.nrows(), k.ncols());
    StateSpace::new(
        Mat::zeros(0, 0),
        Mat::zeros(0, m),
        Mat::zeros(p, 0),
        k,
        Channel::numbered("u", m, crate::Quantity::Signal),
        Channel::numbered("y", p, crate::Quantity::Signal),
    )
}
