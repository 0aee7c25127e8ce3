//! Frequency response `G(jω) = C (jωI − A)⁻¹ B + D`, prepared once and evaluated at many ω.
//!
//! [`FrequencyResponse::prepare`] chooses one of four kernels (the [`FrfPath`]) and records why:
//!
//! * **Modal** — `A` is block-diagonal with 1×1 and 2×2 blocks (the modal form the structural
//!   export writes, or any real Jordan-like form). No preparation; each block is inverted exactly.
//! * **Eigen** — a dense `A` is brought to real block-diagonal form `A = T Λ T⁻¹` from its real
//!   eigenvectors (`T = [v_r v_i …]`, `Λ = blkdiag([[σ, β], [−β, σ]], …)`), when the 1-norm
//!   condition estimate of `T` is below [`FrfOptions::max_eigvec_condition`]. Then it is the
//!   modal kernel on `C T`, `T⁻¹ B`.
//! * **Hessenberg** — `A = Q H Qᵀ` with `H` upper Hessenberg (orthogonal, always safe), and an
//!   O(n²) structured LU of `jωI − H` per frequency (Laub's method, as SLICOT TB05AD). Taken when
//!   the eigenvector basis is poor (defective or clustered eigenvalues, rigid-body Jordan blocks).
//! * **DenseLu** — a full complex LU of `jωI − A` per frequency: the reference for tests.
//!
//! For the block kernels a whole sweep is a matrix product: every 2×2 block contributes
//! `(s P_k + Q_k)/((s − λ_k)(s − λ̄_k))` with real residues `P_k = L_k R_k`,
//! `Q_k = L_k adj₀(A_k) R_k`, so `G(s_f) − D = Σ_t c_t(s_f) Res_t` is an F×n coefficient matrix
//! times an n×(p·m) real residue matrix, in real arithmetic (docs/theory.md).
//!
//! A frequency on a pole (`|jω − λ| ≤ 10⁻¹⁰·max(1, |λ|)`, rigid-body poles taken as exactly 0)
//! is [`SsError::PoleOnAxis`]. Sweeps run in parallel over fixed chunks of frequencies, so one
//! thread and many give identical numbers.

use crate::{SsError, StateSpace};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::matmul::matmul;
use faer::prelude::*;
use faer::{Accum, Mat, MatMut, MatRef, Par, c64};
use rayon::prelude::*;
use std::time::Instant;

/// Relative distance to a pole below which a frequency counts as lying on it.
pub const POLE_TOLERANCE: f64 = 1e-10;

/// Frequencies per parallel work item of a sweep (fixed, so results do not depend on threads).
const CHUNK: usize = 32;

/// Largest residue matrix (entries) the batched sweep builds; larger plants use the factored
/// per-frequency form, which needs no residues.
const MAX_RESIDUE_ENTRIES: usize = 1 << 25;

/// The kernel used to evaluate a frequency response.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FrfPath {
    /// Block-diagonal `A` (1×1 and 2×2 blocks) taken as given.
    Modal,
    /// Real eigendecomposition to block-diagonal form.
    Eigen,
    /// Eigendecomposition for the well-conditioned eigenvalues, with the ill-conditioned ones
    /// (defective or clustered, such as rigid-body Jordan blocks) kept together in one small
    /// dense block that is solved exactly at each frequency.
    BlockDiagonal,
    /// Hessenberg reduction and a structured solve per frequency.
    Hessenberg,
    /// Dense complex LU per frequency (reference).
    DenseLu,
}

impl FrfPath {
    /// Lower-case name for reports (`"eigen"`).
    pub fn name(self) -> &'static str {
        match self {
            FrfPath::Modal => "modal",
            FrfPath::Eigen => "eigen",
            FrfPath::BlockDiagonal => "block-diagonal",
            FrfPath::Hessenberg => "hessenberg",
            FrfPath::DenseLu => "dense-lu",
        }
    }

    /// Parses [`FrfPath::name`].
    pub fn parse(s: &str) -> Option<FrfPath> {
        match s {
            "modal" => Some(FrfPath::Modal),
            "eigen" => Some(FrfPath::Eigen),
            "block-diagonal" => Some(FrfPath::BlockDiagonal),
            "hessenberg" => Some(FrfPath::Hessenberg),
            "dense-lu" | "dense" => Some(FrfPath::DenseLu),
            _ => None,
        }
    }
}

/// How the kernel is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PathChoice {
    /// Modal if `A` is block-diagonal, else eigen if its basis is well conditioned, else Hessenberg.
    Auto,
    /// Exactly this kernel (Modal on a non-block-diagonal `A` is an error).
    Force(FrfPath),
}

/// Options of [`FrequencyResponse::prepare`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrfOptions {
    /// Kernel selection.
    pub path: PathChoice,
    /// Largest accepted 1-norm condition estimate of the eigenvector basis for the eigen path.
    /// The error of an eigen-path response grows like `ε·κ(T)`; rigid-body Jordan blocks give
    /// κ ≈ 10⁷ and must be refused.
    pub max_eigvec_condition: f64,
    /// Poles with `|λ|` below this (rad/s) are classified as rigid-body and treated as exact
    /// zeros in the pole-on-axis test.
    pub rigid_body_threshold_rad_s: f64,
    /// Balance A by exact power-of-two scaling before the eigen, block-diagonal and Hessenberg
    /// kernels (recommended; the dense reference never balances).
    pub balance: bool,
}

impl FrfOptions {
    /// Automatic kernel choice, `κ(T) ≤ 10⁵`, rigid-body threshold 2π·0.01 rad/s, balancing on.
    pub fn auto() -> Self {
        FrfOptions {
            path: PathChoice::Auto,
            max_eigvec_condition: 1e5,
            rigid_body_threshold_rad_s: 2.0 * std::f64::consts::PI * 0.01,
            balance: true,
        }
    }

    /// [`FrfOptions::auto`] with a forced kernel.
    pub fn forced(path: FrfPath) -> Self {
        FrfOptions {
            path: PathChoice::Force(path),
            ..FrfOptions::auto()
        }
    }
}

/// What [`FrequencyResponse::prepare`] did, for the caller to show.
#[derive(Debug, Clone, PartialEq)]
pub struct PrepReport {
    /// The kernel in use.
    pub path: FrfPath,
    /// The 1-norm condition estimate of the eigenvector basis, where one was computed.
    pub eigvec_condition: Option<f64>,
    /// Why the automatic choice left the eigen path, if it did.
    pub fallback_reason: Option<String>,
    /// Size of the dense cluster block of the block-diagonal kernel.
    pub cluster_size: Option<usize>,
    /// Number of states n.
    pub n_states: usize,
    /// Wall time of the preparation, s.
    pub seconds: f64,
}

/// How a sweep is run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Parallelism {
    /// On the calling thread.
    Sequential,
    /// On the current rayon thread pool (set its size with `rayon::ThreadPoolBuilder`).
    Rayon,
}

/// One pole of the plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pole {
    /// The eigenvalue of A, rad/s.
    pub value: c64,
    /// Whether `|λ|` is below the rigid-body threshold.
    pub rigid_body: bool,
}

/// A real block of the block-diagonal form with its eigenvalues.
#[derive(Debug, Clone, Copy)]
enum Block {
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
struct BlockModel {
    blocks: Vec<Block>,
    /// Small dense diagonal blocks `(at, A_k)`, solved by a complex LU per frequency.
    dense: Vec<(usize, Mat<f64>)>,
    l: Mat<f64>,
    r: Mat<f64>,
}

/// Hessenberg kernel: `G(s) = (CQ)(sI − H)⁻¹(QᵀB) + D`, `H` stored row-major.
#[derive(Debug, Clone)]
struct HessModel {
    h: Vec<f64>,
    cq: Mat<f64>,
    /// `CQ` again, row-major, for contiguous inner products.
    cq_rows: Vec<f64>,
    qtb: Mat<f64>,
}

/// Dense reference kernel.
#[derive(Debug, Clone)]
struct DenseModel {
    a: Mat<f64>,
    b: Mat<f64>,
    c: Mat<f64>,
}

#[derive(Debug, Clone)]
enum Kernel {
    Block(BlockModel),
    Hess(HessModel),
    Dense(DenseModel),
}

/// A prepared, immutable (`Sync`) frequency-response evaluator of a [`StateSpace`].
///
/// ```
/// use faer::mat;
/// use rotorvib_ss::{Channel, FrequencyResponse, FrfOptions, Quantity, StateSpace};
/// // m = 1 kg, k = 4 N/m, c = 0.4 N s/m; x/f = 1/(k − ω²m + jωc).
/// let sys = StateSpace::new(
///     mat![[0.0, 1.0], [-4.0, -0.4]], mat![[0.0], [1.0]], mat![[1.0, 0.0]], mat![[0.0]],
///     vec![Channel::new("f", Quantity::Force)], vec![Channel::new("x", Quantity::Displacement)],
/// ).unwrap();
/// let frf = FrequencyResponse::prepare(&sys, &FrfOptions::auto()).unwrap();
/// let g = frf.eval(1.0).unwrap();
/// let exact = 1.0 / faer::c64::new(4.0 - 1.0, 0.4);
/// assert!((g[(0, 0)] - exact).norm() < 1e-14);
/// ```
#[derive(Debug, Clone)]
pub struct FrequencyResponse {
    n: usize,
    p: usize,
    m: usize,
    d: Mat<f64>,
    poles: Vec<Pole>,
    kernel: Kernel,
    report: PrepReport,
}

/// The response of a sweep: `F` frequencies × `p` outputs × `m` inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct FrfGrid {
    omegas_rad_s: Vec<f64>,
    p: usize,
    m: usize,
    /// Frequency-major, then output, then input.
    data: Vec<c64>,
}

impl FrfGrid {
    /// The frequencies, rad/s.
    pub fn omegas_rad_s(&self) -> &[f64] {
        &self.omegas_rad_s
    }
    /// Number of outputs.
    pub fn n_outputs(&self) -> usize {
        self.p
    }
    /// Number of inputs.
    pub fn n_inputs(&self) -> usize {
        self.m
    }
    /// `G_{out,inp}(jω_k)`.
    pub fn get(&self, k: usize, out: usize, inp: usize) -> c64 {
        self.data[(k * self.p + out) * self.m + inp]
    }
    /// The p×m matrix at frequency index `k`.
    pub fn at(&self, k: usize) -> Mat<c64> {
        Mat::from_fn(self.p, self.m, |i, j| self.get(k, i, j))
    }
    /// The raw data, frequency-major, then output, then input.
    pub fn as_slice(&self) -> &[c64] {
        &self.data
    }
}

/// Per-thread scratch for [`FrequencyResponse::eval_into`].
#[derive(Debug, Clone)]
pub struct FrfScratch {
    yr: Mat<f64>,
    yi: Mat<f64>,
    gr: Mat<f64>,
    gi: Mat<f64>,
    wr: Vec<f64>,
    wi: Vec<f64>,
    xr: Vec<f64>,
    xi: Vec<f64>,
}

impl Default for FrfScratch {
    fn default() -> Self {
        FrfScratch {
            yr: Mat::zeros(0, 0),
            yi: Mat::zeros(0, 0),
            gr: Mat::zeros(0, 0),
            gi: Mat::zeros(0, 0),
            wr: Vec::new(),
            wi: Vec::new(),
            xr: Vec::new(),
            xi: Vec::new(),
        }
    }
}

fn stable_quadratic_roots(tr: f64, det: f64) -> (c64, c64) {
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
fn detect_blocks(a: MatRef<'_, f64>) -> Option<Vec<Block>> {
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

fn block_poles(blocks: &[Block]) -> Vec<c64> {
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

/// Estimates `‖X⁻¹‖₁` from an LU of `X` (Hager–Higham, a few solves).
fn inv_norm1_estimate(lu: &faer::linalg::solvers::PartialPivLu<f64>, n: usize) -> f64 {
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

fn norm1(a: MatRef<'_, f64>) -> f64 {
    (0..a.ncols())
        .map(|j| (0..a.nrows()).map(|i| a[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// faer's real eigensolver on `a` (sequential): real and imaginary parts of the eigenvalues and,
/// where asked, the right and left eigenvector matrices, packed `[v_r, v_i]` per conjugate pair.
struct RealEvd {
    re: Vec<f64>,
    im: Vec<f64>,
    right: Option<Mat<f64>>,
    left: Option<Mat<f64>>,
}

fn real_evd(a: MatRef<'_, f64>, right: bool, left: bool) -> Result<RealEvd, SsError> {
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
        let par = Par::Seq;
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

/// Individual eigenvalue (or eigenvalue-pair) condition above which an eigenvalue joins the
/// dense cluster block of the block-diagonal kernel.
/// A defective double eigenvalue computed in floating point has a condition near
/// `1/√(ε‖A‖)` (10⁵–10⁸); healthy modes of structural plants, even in physical coordinates, stay
/// near 1–10³.
const EIGENVALUE_CONDITION_LIMIT: f64 = 1e4;

/// Largest cluster the block-diagonal kernel keeps as one dense block.
const MAX_CLUSTER: usize = 64;

fn frob(a: MatRef<'_, f64>) -> f64 {
    let mut s = 0.0;
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            s += a[(i, j)] * a[(i, j)];
        }
    }
    s.sqrt()
}

/// Inverse of a 1×1 or 2×2 real matrix, `None` when singular to working precision.
fn small_inverse(d: MatRef<'_, f64>) -> Option<Mat<f64>> {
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

/// The block-diagonal kernel: eigenvectors for the well-conditioned eigenvalues, one orthonormal
/// basis `S` of the invariant subspace of the ill-conditioned ones (the oblique projection of a
/// fixed pseudo-random block along the good eigenvectors, using the left eigenvectors), and the
/// similarity `T = [V_good, S]`:
///
/// `T⁻¹ A T = blkdiag(Λ_good, A_S)`, `A_S = (T⁻¹ A S)_{bottom}`.
///
/// Returns `None` (and the reason) when the cluster is empty or too large, when `T` is poorly
/// conditioned, or when the decoupling residual `(T⁻¹ A S)_{top}` is not negligible.
fn block_diagonal(
    sys: &StateSpace,
    opts: &FrfOptions,
) -> Result<Result<(BlockModel, f64, usize), String>, SsError> {
    let a = sys.a().as_ref();
    let n = a.nrows();
    let evd = real_evd(a, true, true)?;
    let (re, im) = (evd.re, evd.im);
    let (ur, ul) = (evd.right.expect("asked for"), evd.left.expect("asked for"));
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
    if !kappa.is_finite() || kappa > opts.max_eigvec_condition {
        return Ok(Err(format!(
            "block-diagonal basis condition {kappa:.3e} exceeds {:.1e}",
            opts.max_eigvec_condition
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
        kappa,
        k,
    )))
}

/// Diagonal balancing by powers of two (EISPACK `balanc`, LAPACK `dgebal` without
/// permutations): `A ← S⁻¹AS`, `B ← S⁻¹B`, `C ← CS`, iterated until no row/column pair gains
/// more than 5 %. Exact in floating point, the transfer function is unchanged, and the
/// eigenvalue, eigenvector and Hessenberg computations that follow see comparable row and column
/// norms: badly scaled physical-coordinate plants (a 20 kg seat on a 2500 kg airframe) keep
/// their accuracy.
fn balance(sys: &StateSpace) -> Result<StateSpace, SsError> {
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

/// Eigenvalues only.
pub(crate) fn real_eigen_values(a: MatRef<'_, f64>) -> Result<Vec<c64>, SsError> {
    let e = real_evd(a, false, false)?;
    Ok(e.re
        .iter()
        .zip(&e.im)
        .map(|(&r, &i)| c64::new(r, i))
        .collect())
}

/// Hessenberg reduction `A = Q H Qᵀ`; returns `(H, Q)`.
fn hessenberg(a: MatRef<'_, f64>) -> (Mat<f64>, Mat<f64>) {
    let n = a.nrows();
    let mut h = a.to_owned();
    let mut q = Mat::<f64>::identity(n, n);
    if n < 3 {
        return (h, q);
    }
    let par = Par::Seq;
    let bs = faer::linalg::qr::no_pivoting::factor::recommended_block_size::<f64>(n - 1, n - 1);
    let hess_req = faer::linalg::evd::hessenberg::hessenberg_in_place_scratch::<f64>(
        n,
        bs,
        par,
        Default::default(),
    );
    let apply_req =
        faer::linalg::householder::apply_block_householder_sequence_on_the_right_in_place_scratch::<
            f64,
        >(n - 1, bs, n - 1);
    let mut mem = MemBuffer::new(hess_req.or(apply_req));
    let mut householder = Mat::<f64>::zeros(bs, n - 1);
    faer::linalg::evd::hessenberg::hessenberg_in_place(
        h.as_mut(),
        householder.as_mut(),
        par,
        MemStack::new(&mut mem),
        Default::default(),
    );
    faer::linalg::householder::apply_block_householder_sequence_on_the_right_in_place_with_conj(
        h.as_ref().submatrix(1, 0, n - 1, n - 1),
        householder.as_ref(),
        faer::Conj::No,
        q.as_mut().submatrix_mut(1, 1, n - 1, n - 1),
        par,
        MemStack::new(&mut mem),
    );
    for j in 0..n {
        for i in j + 2..n {
            h[(i, j)] = 0.0;
        }
    }
    (h, q)
}

fn mat_mul(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    let mut out = Mat::<f64>::zeros(a.nrows(), b.ncols());
    matmul(out.as_mut(), Accum::Replace, a, b, 1.0, Par::Seq);
    out
}

impl FrequencyResponse {
    /// Prepares the evaluator (see the module documentation for the kernels).
    ///
    /// # Errors
    /// [`SsError::EigenFailed`] if the eigenvalue solver does not converge;
    /// [`SsError::Incompatible`] if the modal kernel is forced on an `A` that is not
    /// block-diagonal.
    pub fn prepare(sys_in: &StateSpace, opts: &FrfOptions) -> Result<Self, SsError> {
        let start = Instant::now();
        let sys = sys_in;
        let a = sys.a().as_ref();
        let (n, p, m) = (sys.n_states(), sys.n_outputs(), sys.n_inputs());
        let mut report = PrepReport {
            path: FrfPath::DenseLu,
            eigvec_condition: None,
            fallback_reason: None,
            cluster_size: None,
            n_states: n,
            seconds: 0.0,
        };
        let forced = match opts.path {
            PathChoice::Auto => None,
            PathChoice::Force(p) => Some(p),
        };
        let rigid = |l: c64| l.norm() < opts.rigid_body_threshold_rad_s;
        let make_poles = |v: Vec<c64>| -> Vec<Pole> {
            v.into_iter()
                .map(|l| Pole {
                    value: l,
                    rigid_body: rigid(l),
                })
                .collect()
        };

        // Modal: block-diagonal A needs nothing but its blocks.
        if matches!(forced, None | Some(FrfPath::Modal)) {
            if let Some(blocks) = detect_blocks(a) {
                report.path = FrfPath::Modal;
                let poles = make_poles(block_poles(&blocks));
                report.seconds = start.elapsed().as_secs_f64();
                return Ok(FrequencyResponse {
                    n,
                    p,
                    m,
                    d: sys.d().clone(),
                    poles,
                    kernel: Kernel::Block(BlockModel {
                        blocks,
                        dense: Vec::new(),
                        l: sys.c().clone(),
                        r: sys.b().clone(),
                    }),
                    report,
                });
            } else if forced == Some(FrfPath::Modal) {
                return Err(SsError::Incompatible {
                    reason: "the modal kernel needs a block-diagonal A (1x1 and 2x2 blocks)".into(),
                });
            }
        }

        // Every other path works on the balanced plant (same transfer function).
        let balanced = if opts.balance {
            balance(sys_in)?
        } else {
            sys_in.clone()
        };
        let sys = &balanced;
        let a = sys.a().as_ref();
        // Every other path needs the poles; the eigen path also needs the vectors.
        let evd = real_evd(a, true, false)?;
        let (re, im, u) = (evd.re, evd.im, evd.right.expect("asked for"));
        let eig: Vec<c64> = re.iter().zip(&im).map(|(&r, &i)| c64::new(r, i)).collect();
        let poles = make_poles(eig);

        let want_eigen = matches!(forced, None | Some(FrfPath::Eigen));
        let want_eigen = want_eigen && forced != Some(FrfPath::BlockDiagonal);
        if want_eigen {
            let lu = u.partial_piv_lu();
            let kappa = norm1(u.as_ref()) * inv_norm1_estimate(&lu, n);
            let kappa = if kappa.is_finite() {
                kappa
            } else {
                f64::INFINITY
            };
            report.eigvec_condition = Some(kappa);
            if forced == Some(FrfPath::Eigen) || kappa <= opts.max_eigvec_condition {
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
                let mut r = sys.b().clone();
                lu.solve_in_place(r.as_mut());
                let l = mat_mul(sys.c().as_ref(), u.as_ref());
                report.path = FrfPath::Eigen;
                report.seconds = start.elapsed().as_secs_f64();
                return Ok(FrequencyResponse {
                    n,
                    p,
                    m,
                    d: sys.d().clone(),
                    poles,
                    kernel: Kernel::Block(BlockModel {
                        blocks,
                        dense: Vec::new(),
                        l,
                        r,
                    }),
                    report,
                });
            }
            report.fallback_reason = Some(format!(
                "eigenvector basis condition {kappa:.3e} exceeds {:.1e}",
                opts.max_eigvec_condition
            ));
        }

        if matches!(forced, None | Some(FrfPath::BlockDiagonal)) {
            match block_diagonal(sys, opts)? {
                Ok((bm, kappa, k)) => {
                    report.path = FrfPath::BlockDiagonal;
                    report.eigvec_condition = Some(kappa);
                    report.cluster_size = Some(k);
                    report.seconds = start.elapsed().as_secs_f64();
                    return Ok(FrequencyResponse {
                        n,
                        p,
                        m,
                        d: sys.d().clone(),
                        poles,
                        kernel: Kernel::Block(bm),
                        report,
                    });
                }
                Err(why) => {
                    if forced == Some(FrfPath::BlockDiagonal) {
                        return Err(SsError::Incompatible {
                            reason: format!("the block-diagonal kernel does not apply: {why}"),
                        });
                    }
                    let prev = report.fallback_reason.take().unwrap_or_default();
                    report.fallback_reason =
                        Some(format!("{prev}; block-diagonal form refused: {why}"));
                }
            }
        }

        if forced == Some(FrfPath::DenseLu) {
            report.path = FrfPath::DenseLu;
            report.seconds = start.elapsed().as_secs_f64();
            return Ok(FrequencyResponse {
                n,
                p,
                m,
                d: sys.d().clone(),
                poles,
                kernel: Kernel::Dense(DenseModel {
                    a: sys_in.a().clone(),
                    b: sys_in.b().clone(),
                    c: sys_in.c().clone(),
                }),
                report,
            });
        }

        let (h, q) = hessenberg(a);
        let qtb = mat_mul(q.as_ref().transpose(), sys.b().as_ref());
        let cq = mat_mul(sys.c().as_ref(), q.as_ref());
        let mut hrow = vec![0.0; n * n];
        for i in 0..n {
            for j in i.saturating_sub(1)..n {
                hrow[i * n + j] = h[(i, j)];
            }
        }
        report.path = FrfPath::Hessenberg;
        report.seconds = start.elapsed().as_secs_f64();
        Ok(FrequencyResponse {
            n,
            p,
            m,
            d: sys.d().clone(),
            poles,
            kernel: Kernel::Hess(HessModel::new(hrow, cq, qtb)),
            report,
        })
    }

    /// What the preparation chose and measured.
    pub fn report(&self) -> &PrepReport {
        &self.report
    }

    /// The kernel in use.
    pub fn path(&self) -> FrfPath {
        self.report.path
    }

    /// The poles (eigenvalues of A) with their rigid-body classification.
    pub fn poles(&self) -> &[Pole] {
        &self.poles
    }

    /// Number of outputs p.
    pub fn n_outputs(&self) -> usize {
        self.p
    }

    /// Number of inputs m.
    pub fn n_inputs(&self) -> usize {
        self.m
    }

    /// Number of states n.
    pub fn n_states(&self) -> usize {
        self.n
    }

    /// Checks that `omega_rad_s` is finite and not on a pole.
    ///
    /// # Errors
    /// [`SsError::BadFrequency`] or [`SsError::PoleOnAxis`].
    pub fn check_frequency(&self, omega_rad_s: f64) -> Result<(), SsError> {
        if !omega_rad_s.is_finite() {
            return Err(SsError::BadFrequency { omega_rad_s });
        }
        let s = c64::new(0.0, omega_rad_s);
        for p in &self.poles {
            let lam = if p.rigid_body {
                c64::new(0.0, 0.0)
            } else {
                p.value
            };
            if (s - lam).norm() <= POLE_TOLERANCE * lam.norm().max(1.0) {
                return Err(SsError::PoleOnAxis {
                    omega_rad_s,
                    pole: p.value,
                });
            }
        }
        Ok(())
    }

    /// `G(jω)` as a new p×m matrix.
    ///
    /// # Errors
    /// As [`FrequencyResponse::check_frequency`].
    pub fn eval(&self, omega_rad_s: f64) -> Result<Mat<c64>, SsError> {
        let mut out = Mat::<c64>::zeros(self.p, self.m);
        let mut scratch = FrfScratch::default();
        self.eval_into(omega_rad_s, out.as_mut(), &mut scratch)?;
        Ok(out)
    }

    /// `G(jω)` written into `out` (p×m), reusing `scratch` (no allocation after the first call).
    ///
    /// # Errors
    /// As [`FrequencyResponse::check_frequency`].
    ///
    /// # Panics
    /// If `out` is not p×m (a programming error, not a user input).
    pub fn eval_into(
        &self,
        omega_rad_s: f64,
        mut out: MatMut<'_, c64>,
        scratch: &mut FrfScratch,
    ) -> Result<(), SsError> {
        assert!(
            out.nrows() == self.p && out.ncols() == self.m,
            "output shape"
        );
        self.check_frequency(omega_rad_s)?;
        let s = c64::new(0.0, omega_rad_s);
        match &self.kernel {
            Kernel::Block(bm) => bm.eval_into(s, &self.d, out.rb_mut(), scratch),
            Kernel::Hess(hm) => hm.eval_into(s, self.n, &self.d, out.rb_mut(), scratch),
            Kernel::Dense(dm) => {
                let g = dm.eval(s, &self.d);
                out.copy_from(g.as_ref());
            }
        }
        Ok(())
    }

    /// `G(jω_k)` at every frequency.
    ///
    /// Block kernels use the batched residue product when the residue matrix (n×p·m) fits
    /// in memory. Frequencies are processed in fixed chunks, sequentially or on the rayon pool;
    /// the numbers do not depend on the choice.
    ///
    /// # Errors
    /// The first frequency (in the order given) that is not finite or lies on a pole: nothing
    /// is evaluated then.
    pub fn sweep(&self, omegas_rad_s: &[f64], par: Parallelism) -> Result<FrfGrid, SsError> {
        for &w in omegas_rad_s {
            self.check_frequency(w)?;
        }
        let (p, m) = (self.p, self.m);
        let f = omegas_rad_s.len();
        let mut data = vec![c64::new(0.0, 0.0); f * p * m];
        let residues = match &self.kernel {
            Kernel::Block(bm)
                if bm.blocks.len() * 2 * p * m <= MAX_RESIDUE_ENTRIES && p * m > 0 =>
            {
                Some(bm.residues())
            }
            _ => None,
        };
        let work = |(ci, chunk): (usize, &mut [c64])| {
            let w = &omegas_rad_s[ci * CHUNK..(ci * CHUNK + chunk.len() / (p * m).max(1)).min(f)];
            match (&self.kernel, &residues) {
                (Kernel::Block(bm), Some(res)) => bm.sweep_chunk(w, res, &self.d, chunk),
                _ => {
                    let mut scratch = FrfScratch::default();
                    let mut g = Mat::<c64>::zeros(p, m);
                    for (k, &om) in w.iter().enumerate() {
                        // Frequencies were checked above.
                        let s = c64::new(0.0, om);
                        match &self.kernel {
                            Kernel::Block(bm) => bm.eval_into(s, &self.d, g.as_mut(), &mut scratch),
                            Kernel::Hess(hm) => {
                                hm.eval_into(s, self.n, &self.d, g.as_mut(), &mut scratch)
                            }
                            Kernel::Dense(dm) => g = dm.eval(s, &self.d),
                        }
                        for i in 0..p {
                            for j in 0..m {
                                chunk[(k * p + i) * m + j] = g[(i, j)];
                            }
                        }
                    }
                }
            }
        };
        if p * m > 0 {
            let chunks = data.chunks_mut(CHUNK * p * m).enumerate();
            match par {
                Parallelism::Sequential => chunks.for_each(work),
                Parallelism::Rayon => chunks.collect::<Vec<_>>().into_par_iter().for_each(work),
            }
        }
        Ok(FrfGrid {
            omegas_rad_s: omegas_rad_s.to_vec(),
            p,
            m,
            data,
        })
    }

    /// The evaluator restricted to some outputs and inputs (indices, in the order given), sharing
    /// the preparation: the basis of the kernel is kept, only `L`, `R` and `D` are selected.
    ///
    /// # Errors
    /// [`SsError::UnknownChannel`] for an index out of range.
    pub fn restrict(
        &self,
        outputs: &[usize],
        inputs: &[usize],
    ) -> Result<FrequencyResponse, SsError> {
        if let Some(&o) = outputs.iter().find(|&&o| o >= self.p) {
            return Err(SsError::UnknownChannel {
                kind: "output",
                name: format!("#{}", o + 1),
            });
        }
        if let Some(&i) = inputs.iter().find(|&&i| i >= self.m) {
            return Err(SsError::UnknownChannel {
                kind: "input",
                name: format!("#{}", i + 1),
            });
        }
        let rows = |x: &Mat<f64>| Mat::from_fn(outputs.len(), x.ncols(), |i, j| x[(outputs[i], j)]);
        let cols = |x: &Mat<f64>| Mat::from_fn(x.nrows(), inputs.len(), |i, j| x[(i, inputs[j])]);
        let kernel = match &self.kernel {
            Kernel::Block(bm) => Kernel::Block(BlockModel {
                blocks: bm.blocks.clone(),
                dense: bm.dense.clone(),
                l: rows(&bm.l),
                r: cols(&bm.r),
            }),
            Kernel::Hess(hm) => {
                Kernel::Hess(HessModel::new(hm.h.clone(), rows(&hm.cq), cols(&hm.qtb)))
            }
            Kernel::Dense(dm) => Kernel::Dense(DenseModel {
                a: dm.a.clone(),
                b: cols(&dm.b),
                c: rows(&dm.c),
            }),
        };
        Ok(FrequencyResponse {
            n: self.n,
            p: outputs.len(),
            m: inputs.len(),
            d: Mat::from_fn(outputs.len(), inputs.len(), |i, j| {
                self.d[(outputs[i], inputs[j])]
            }),
            poles: self.poles.clone(),
            kernel,
            report: self.report.clone(),
        })
    }
}

impl BlockModel {
    /// `(sI − A_k)⁻¹` entries of block `k` as `[m00, m01, m10, m11]` (or `[1/(s−a)]`).
    #[inline]
    fn inv2(s: c64, a: f64, b: f64, c: f64, d: f64, l1: c64, l2: c64) -> [c64; 4] {
        let det = (s - l1) * (s - l2);
        let inv = det.inv();
        [(s - d) * inv, inv * b, inv * c, (s - a) * inv]
    }

    fn eval_into(&self, s: c64, d: &Mat<f64>, mut out: MatMut<'_, c64>, sc: &mut FrfScratch) {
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
        for blk in &self.blocks {
            match *blk {
                Block::One { at, a } => {
                    let h = (s - a).inv();
                    for j in 0..m {
                        let r = self.r[(at, j)];
                        sc.yr[(at, j)] = h.re * r;
                        sc.yi[(at, j)] = h.im * r;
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
                        let (r0, r1) = (self.r[(at, j)], self.r[(at + 1, j)]);
                        let y0 = m00 * r0 + m01 * r1;
                        let y1 = m10 * r0 + m11 * r1;
                        sc.yr[(at, j)] = y0.re;
                        sc.yi[(at, j)] = y0.im;
                        sc.yr[(at + 1, j)] = y1.re;
                        sc.yi[(at + 1, j)] = y1.im;
                    }
                }
            }
        }
        for (at, a_s) in &self.dense {
            let y = self.dense_solve(s, *at, a_s);
            for i in 0..a_s.nrows() {
                for j in 0..m {
                    sc.yr[(at + i, j)] = y[(i, j)].re;
                    sc.yi[(at + i, j)] = y[(i, j)].im;
                }
            }
        }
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

    /// `(sI − A_S)⁻¹ R_S` for the dense block at row `at` (complex LU of size k).
    fn dense_solve(&self, s: c64, at: usize, a_s: &Mat<f64>) -> Mat<c64> {
        let k = a_s.nrows();
        let m = self.r.ncols();
        let lhs = Mat::<c64>::from_fn(k, k, |i, j| {
            let v = c64::new(-a_s[(i, j)], 0.0);
            if i == j { v + s } else { v }
        });
        let mut y = Mat::<c64>::from_fn(k, m, |i, j| c64::new(self.r[(at + i, j)], 0.0));
        lhs.partial_piv_lu().solve_in_place(y.as_mut());
        y
    }

    /// Real residues, one row per term (`T` rows × `p·m` columns, output-major):
    /// a 1×1 block gives `L_k R_k`; a 2×2 block gives `P_k = L_k R_k` and
    /// `Q_k = L_k adj₀(A_k) R_k` with `adj₀ = [[−d, b], [c, −a]]`.
    fn residues(&self) -> Mat<f64> {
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
    fn sweep_chunk(&self, omegas: &[f64], res: &Mat<f64>, d: &Mat<f64>, out: &mut [c64]) {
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
            for (kf, &om) in omegas.iter().enumerate() {
                let y = self.dense_solve(c64::new(0.0, om), *at, a_s);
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

/// `Σ (ar + j ai)(br + j bi)` over equal-length slices, with four independent lanes so that the
/// compiler can vectorise the reduction.
#[inline]
fn cdot(ar: &[f64], ai: &[f64], br: &[f64], bi: &[f64]) -> (f64, f64) {
    let n = ar.len();
    let (ar, ai, br, bi) = (&ar[..n], &ai[..n], &br[..n], &bi[..n]);
    let mut re = [0.0f64; 4];
    let mut im = [0.0f64; 4];
    let chunks = n / 4;
    for c in 0..chunks {
        let o = 4 * c;
        for l in 0..4 {
            let (xr, xi, yr, yi) = (ar[o + l], ai[o + l], br[o + l], bi[o + l]);
            re[l] += xr * yr - xi * yi;
            im[l] += xr * yi + xi * yr;
        }
    }
    let mut r = (re[0] + re[1]) + (re[2] + re[3]);
    let mut i = (im[0] + im[1]) + (im[2] + im[3]);
    for k in 4 * chunks..n {
        r += ar[k] * br[k] - ai[k] * bi[k];
        i += ar[k] * bi[k] + ai[k] * br[k];
    }
    (r, i)
}

/// `(Σ a·br, Σ a·bi)` with four lanes.
#[inline]
fn rdot2(a: &[f64], br: &[f64], bi: &[f64]) -> (f64, f64) {
    let n = a.len();
    let (br, bi) = (&br[..n], &bi[..n]);
    let mut re = [0.0f64; 4];
    let mut im = [0.0f64; 4];
    let chunks = n / 4;
    for c in 0..chunks {
        let o = 4 * c;
        for l in 0..4 {
            re[l] += a[o + l] * br[o + l];
            im[l] += a[o + l] * bi[o + l];
        }
    }
    let mut r = (re[0] + re[1]) + (re[2] + re[3]);
    let mut i = (im[0] + im[1]) + (im[2] + im[3]);
    for k in 4 * chunks..n {
        r += a[k] * br[k];
        i += a[k] * bi[k];
    }
    (r, i)
}

impl HessModel {
    fn new(h: Vec<f64>, cq: Mat<f64>, qtb: Mat<f64>) -> Self {
        let n = cq.ncols();
        let cq_rows = (0..cq.nrows() * n).map(|k| cq[(k / n, k % n)]).collect();
        HessModel {
            h,
            cq,
            cq_rows,
            qtb,
        }
    }

    /// Solves `(sI − H) X = QᵀB` by Gaussian elimination with adjacent-row pivoting (O(n²) for
    /// the factorisation, O(n²) per column for the back substitution), then `G = (CQ) X + D`.
    ///
    /// Complex numbers are kept as separate real and imaginary arrays (row-major `W`, one
    /// contiguous vector per right-hand side), so that the inner products vectorise.
    fn eval_into(
        &self,
        s: c64,
        n: usize,
        d: &Mat<f64>,
        mut out: MatMut<'_, c64>,
        sc: &mut FrfScratch,
    ) {
        let m = self.qtb.ncols();
        let p = self.cq.nrows();
        sc.wr.clear();
        sc.wr.extend(self.h.iter().map(|&h| -h));
        sc.wi.clear();
        sc.wi.resize(n * n, 0.0);
        for i in 0..n {
            sc.wr[i * n + i] += s.re;
            sc.wi[i * n + i] += s.im;
        }
        // Right-hand sides, RHS-major: x[j*n + i].
        sc.xr.clear();
        sc.xr
            .extend((0..n * m).map(|idx| self.qtb[(idx % n, idx / n)]));
        sc.xi.clear();
        sc.xi.resize(n * m, 0.0);
        let (wr, wi, xr, xi) = (&mut sc.wr, &mut sc.wi, &mut sc.xr, &mut sc.xi);
        for k in 0..n.saturating_sub(1) {
            let (k0, k1) = (k * n, (k + 1) * n);
            let piv2 = wr[k0 + k] * wr[k0 + k] + wi[k0 + k] * wi[k0 + k];
            let sub2 = wr[k1 + k] * wr[k1 + k] + wi[k1 + k] * wi[k1 + k];
            if sub2 > piv2 {
                for j in k..n {
                    wr.swap(k0 + j, k1 + j);
                    wi.swap(k0 + j, k1 + j);
                }
                for j in 0..m {
                    xr.swap(j * n + k, j * n + k + 1);
                    xi.swap(j * n + k, j * n + k + 1);
                }
            }
            let piv = c64::new(wr[k0 + k], wi[k0 + k]);
            let sub = c64::new(wr[k1 + k], wi[k1 + k]);
            if sub.re == 0.0 && sub.im == 0.0 {
                continue;
            }
            let l = sub / piv;
            let (lr, li) = (l.re, l.im);
            {
                let (tr, br) = wr.split_at_mut(k1);
                let (ti, bi) = wi.split_at_mut(k1);
                let (r0r, r0i) = (&tr[k0 + k + 1..k0 + n], &ti[k0 + k + 1..k0 + n]);
                let (r1r, r1i) = (&mut br[k + 1..n], &mut bi[k + 1..n]);
                for (((a_r, a_i), &b_r), &b_i) in
                    r1r.iter_mut().zip(r1i.iter_mut()).zip(r0r).zip(r0i)
                {
                    *a_r -= lr * b_r - li * b_i;
                    *a_i -= lr * b_i + li * b_r;
                }
                br[k] = 0.0;
                bi[k] = 0.0;
            }
            for j in 0..m {
                let (b_r, b_i) = (xr[j * n + k], xi[j * n + k]);
                xr[j * n + k + 1] -= lr * b_r - li * b_i;
                xi[j * n + k + 1] -= lr * b_i + li * b_r;
            }
        }
        // Back substitution, one right-hand side at a time: rows of W against x below.
        for j in 0..m {
            let (xr_j, xi_j) = (&mut xr[j * n..(j + 1) * n], &mut xi[j * n..(j + 1) * n]);
            for i in (0..n).rev() {
                let (dr, di) = cdot(
                    &wr[i * n + i + 1..i * n + n],
                    &wi[i * n + i + 1..i * n + n],
                    &xr_j[i + 1..],
                    &xi_j[i + 1..],
                );
                let num = c64::new(xr_j[i] - dr, xi_j[i] - di);
                let v = num / c64::new(wr[i * n + i], wi[i * n + i]);
                xr_j[i] = v.re;
                xi_j[i] = v.im;
            }
        }
        // G = (CQ) X + D.
        for j in 0..m {
            let (xr_j, xi_j) = (&xr[j * n..(j + 1) * n], &xi[j * n..(j + 1) * n]);
            for i in 0..p {
                let row = &self.cq_rows[i * n..(i + 1) * n];
                let (acc_r, acc_i) = rdot2(row, xr_j, xi_j);
                out[(i, j)] = c64::new(d[(i, j)] + acc_r, acc_i);
            }
        }
    }
}

impl DenseModel {
    fn eval(&self, s: c64, d: &Mat<f64>) -> Mat<c64> {
        let n = self.a.nrows();
        let sia = Mat::<c64>::from_fn(n, n, |i, j| {
            let v = c64::new(-self.a[(i, j)], 0.0);
            if i == j { v + s } else { v }
        });
        let mut x = Mat::<c64>::from_fn(n, self.b.ncols(), |i, j| c64::new(self.b[(i, j)], 0.0));
        if n > 0 {
            sia.partial_piv_lu().solve_in_place(x.as_mut());
        }
        let cc = Mat::<c64>::from_fn(self.c.nrows(), n, |i, j| c64::new(self.c[(i, j)], 0.0));
        let mut g = Mat::<c64>::from_fn(d.nrows(), d.ncols(), |i, j| c64::new(d[(i, j)], 0.0));
        matmul(
            g.as_mut(),
            Accum::Add,
            cc.as_ref(),
            x.as_ref(),
            c64::new(1.0, 0.0),
            Par::Seq,
        );
        g
    }
}
