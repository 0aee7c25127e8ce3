//! Frequency response `G(jω) = C (jωI − A)⁻¹ B + D`, prepared once and evaluated at many ω.
//!
//! [`FrequencyResponse::prepare`] chooses one of five kernels (the [`FrfPath`]) and records why;
//! each kernel lives in its own module:
//!
//! * **Modal** (`modal`) — `A` is block-diagonal with 1×1 and 2×2 blocks (the modal form the
//!   structural export writes). No preparation; each block is inverted exactly.
//! * **Eigen** (`eigen`) — a dense `A` brought to real block-diagonal form `A = T Λ T⁻¹` by its
//!   real eigenvectors (`T = [v_r v_i …]`), then the block kernel on `C T`, `T⁻¹ B`.
//! * **BlockDiagonal** (`blockdiag`) — eigenvectors for the well-conditioned eigenvalues and one
//!   small dense block for the ill-conditioned ones (rigid-body Jordan blocks, near-defective
//!   clusters).
//! * **Hessenberg** (`hessenberg`) — `A = Q H Qᵀ` (orthogonal, always safe) and an O(n²·m)
//!   structured solve of `(jωI − H) X = QᵀB` per frequency, all m right-hand sides in one pass.
//! * **DenseLu** (`dense`) — a full complex LU of `jωI − A` per frequency: the reference.
//!
//! **The choice is made by measured accuracy** (`check`). The eigen kernel (then the
//! block-diagonal one) is prepared and then checked a posteriori at a handful of fragile
//! frequencies — the ends of the band, the most lightly damped resonances, midpoints between the
//! closest resonances — by one step of iterative refinement against `A` itself: the correction
//! `δG` is the kernel's error to first order. A kernel is accepted when `|δG|` stays within
//! [`FrfOptions::check_tolerance`] (10⁻⁹) of each channel's peak at the check frequencies. The
//! condition estimate of the eigenvector basis is reported as a hint only: it depends on how the
//! basis columns are scaled and on the spread of the natural frequencies, the error does not.
//! When the block-diagonal kernel fails the check only at some frequencies (displacements of a
//! free-free plant near ω = 0), the sweep repairs every frequency below the flagged ones by the
//! same refinement step, reusing the kernel's factorisation; otherwise the Hessenberg kernel is
//! taken. The [`PrepReport`] carries the measured error and the check frequencies.
//!
//! **Channels without a response.** When no chain of nonzero entries of `A` leads from an input
//! to an output (the two sit on unconnected parts of a free-free structure), `G_ij ≡ D_ij`
//! exactly (`structure`). Every kernel writes those channels exactly, as a dense LU would, and
//! the check leaves them out: the rounding noise the eigen and Hessenberg bases leave there,
//! about 10⁻¹³ of the neighbouring channels, has no peak of its own to be measured against and
//! would otherwise refuse kernels that are accurate on every channel with a response.
//!
//! The left eigenvectors (for the block-diagonal kernel) are computed with the right ones, from
//! the same Schur form, when `A` is singular to working precision (rigid-body modes), so that a
//! free-free plant costs one eigendecomposition.
//!
//! For the block kernels a whole sweep is a matrix product: every 2×2 block contributes
//! `(s P_k + Q_k)/((s − λ_k)(s − λ̄_k))` with real residues `P_k = L_k R_k`,
//! `Q_k = L_k adj₀(A_k) R_k`, so `G(s_f) − D = Σ_t c_t(s_f) Res_t` is an F×n coefficient matrix
//! times an n×(p·m) real residue matrix, in real arithmetic (docs/theory.md).
//!
//! A frequency on a pole (`|jω − λ| ≤ 10⁻¹⁰·max(1, |λ|)`, rigid-body poles taken as exactly 0)
//! is [`SsError::PoleOnAxis`]. Sweeps run in parallel over fixed chunks of frequencies, so one
//! thread and many give identical numbers.

mod blockdiag;
mod check;
mod dense;
mod eigen;
mod hessenberg;
mod linalg;
mod modal;
mod structure;

pub(crate) use eigen::real_eigen_values;

use crate::{SsError, StateSpace};
use blockdiag::block_diagonal;
use check::{Basis, Refiner, channel_max, channel_peaks, check_frequencies, relative_errors};
use dense::DenseModel;
use eigen::{eigen_kernel, real_evd};
use faer::prelude::*;
use faer::{Mat, MatMut, MatRef, c64};
use hessenberg::{HessModel, HessScratch, hessenberg};
use linalg::{balance, mat_mul, singular_hint};
use modal::{BlockModel, block_poles, detect_blocks};
use rayon::prelude::*;
use std::time::Instant;
use structure::structural_zeros;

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
    /// Largest accepted error of a fast kernel at the check frequencies, relative to each
    /// channel's peak there (default 10⁻⁹, a tenth of the accuracy the sweep promises).
    pub check_tolerance: f64,
    /// The band the sweep will cover, rad/s (lowest, highest): the check looks at its ends.
    /// `None`: from half the smallest to 1.5 times the largest `|λ|` of the flexible poles.
    pub check_band_rad_s: Option<(f64, f64)>,
    /// Poles with `|λ|` below this (rad/s) are classified as rigid-body and treated as exact
    /// zeros in the pole-on-axis test.
    pub rigid_body_threshold_rad_s: f64,
    /// Balance A by exact power-of-two scaling before the eigen, block-diagonal and Hessenberg
    /// kernels (recommended; the dense reference never balances).
    pub balance: bool,
    /// Threads of the O(n³) reductions of the preparation (the eigendecomposition and the
    /// Hessenberg reduction): 1 (the default) runs them on the calling thread, so that the
    /// numbers never depend on the machine; 0 uses every thread of the current rayon pool, any
    /// other count that many. More than one thread shortens the preparation of a large plant
    /// (it dominates from n ≈ 400 on) and may change the last bits of the results.
    pub prepare_threads: usize,
}

impl FrfOptions {
    /// Automatic kernel choice, check tolerance 10⁻⁹, band from the poles, rigid-body threshold
    /// 2π·0.01 rad/s, balancing on.
    pub fn auto() -> Self {
        FrfOptions {
            path: PathChoice::Auto,
            check_tolerance: 1e-9,
            check_band_rad_s: None,
            rigid_body_threshold_rad_s: 2.0 * std::f64::consts::PI * 0.01,
            balance: true,
            prepare_threads: 1,
        }
    }

    /// These options with `threads` for the reductions of the preparation (see
    /// [`FrfOptions::prepare_threads`]).
    pub fn with_prepare_threads(self, threads: usize) -> Self {
        FrfOptions {
            prepare_threads: threads,
            ..self
        }
    }

    /// The faer parallelism of the preparation's reductions.
    fn eigen_parallelism(&self) -> faer::Par {
        match self.prepare_threads {
            1 => faer::Par::Seq,
            k => faer::Par::rayon(k),
        }
    }

    /// [`FrfOptions::auto`] with a forced kernel.
    pub fn forced(path: FrfPath) -> Self {
        FrfOptions {
            path: PathChoice::Force(path),
            ..FrfOptions::auto()
        }
    }

    /// These options with the band the sweep covers (its lowest and highest ω, rad/s).
    pub fn with_band(self, omegas_rad_s: &[f64]) -> Self {
        let lo = omegas_rad_s.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = omegas_rad_s
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        FrfOptions {
            check_band_rad_s: (lo.is_finite() && hi.is_finite()).then_some((lo, hi)),
            ..self
        }
    }
}

/// The a-posteriori accuracy check of a kernel (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct AccuracyCheck {
    /// The kernel that was checked.
    pub path: FrfPath,
    /// The check frequencies, rad/s.
    pub omegas_rad_s: Vec<f64>,
    /// The largest error found (the size of the refinement correction), relative to the
    /// channel's peak at the check frequencies.
    pub error: f64,
    /// The rounding floor of that measurement, relative to the channel's peak: what a residual
    /// made only of rounding errors would show. An error within three floors is as good as any
    /// double-precision solve of the same problem (the resolvent's own conditioning).
    pub rounding_floor: f64,
    /// The verdict's figure: the largest excess of the error over three rounding floors,
    /// relative to the channel's peak. The kernel passes when it is within `tolerance`.
    pub excess: f64,
    /// The frequency of that largest error, rad/s.
    pub worst_omega_rad_s: f64,
    /// The tolerance it was held to.
    pub tolerance: f64,
    /// Every frequency below this (rad/s) is repaired by one refinement step in the sweep.
    pub repaired_below_rad_s: Option<f64>,
    /// The largest error at the check frequencies after that repair (the next step's size).
    pub error_after_repair: Option<f64>,
}

/// What [`FrequencyResponse::prepare`] did, for the caller to show.
#[derive(Debug, Clone, PartialEq)]
pub struct PrepReport {
    /// The kernel in use.
    pub path: FrfPath,
    /// The 1-norm condition estimate of the eigenvector basis (or the block-diagonal basis),
    /// where one was computed: a hint, never the verdict.
    pub eigvec_condition: Option<f64>,
    /// Why the automatic choice left the eigen path, if it did.
    pub fallback_reason: Option<String>,
    /// Size of the dense cluster block of the block-diagonal kernel.
    pub cluster_size: Option<usize>,
    /// The accuracy check of the kernel in use (none for the modal and dense kernels, which are
    /// exact by construction, and for plants without states or channels).
    pub check: Option<AccuracyCheck>,
    /// Checks of kernels that were tried and refused.
    pub refused: Vec<AccuracyCheck>,
    /// Number of states n.
    pub n_states: usize,
    /// Wall time of the preparation, s.
    pub seconds: f64,
    /// Where that time went: each stage of the preparation in the order it ran, with its wall
    /// time in s (for example `("eigendecomposition", 2.1)`).
    pub stages: Vec<(&'static str, f64)>,
    /// Number of input/output channels without a response (no chain of nonzero entries of `A`
    /// from the input to the output), written exactly as `D`.
    pub zero_channels: usize,
}

/// The stage clock of a preparation.
struct Stages {
    last: Instant,
    laps: Vec<(&'static str, f64)>,
}

impl Stages {
    fn new() -> Self {
        Stages {
            last: Instant::now(),
            laps: Vec::new(),
        }
    }

    /// Ends the stage `name` now.
    fn lap(&mut self, name: &'static str) {
        let now = Instant::now();
        self.laps.push((name, (now - self.last).as_secs_f64()));
        self.last = now;
    }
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

#[derive(Debug, Clone)]
enum Kernel {
    Block(BlockModel),
    Hess(HessModel),
    Dense(DenseModel),
}

impl Kernel {
    /// `Y = K(s)⁻¹ Z` in the kernel's own coordinates (block and Hessenberg kernels).
    fn solve_into(
        &self,
        s: c64,
        zr: MatRef<'_, f64>,
        zi: Option<MatRef<'_, f64>>,
        yr: MatMut<'_, f64>,
        yi: MatMut<'_, f64>,
        sc: &mut FrfScratch,
    ) {
        match self {
            Kernel::Block(bm) => bm.solve_into(s, zr, zi, yr, yi),
            Kernel::Hess(hm) => hm.solve_into(s, zr, zi, yr, yi, &mut sc.hess),
            Kernel::Dense(_) => unreachable!("the dense kernel has no basis"),
        }
    }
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
    /// Refinement of the frequencies below the bound, rad/s (see [`AccuracyCheck`]).
    repair: Option<(Refiner, f64)>,
    /// Output-major p×m: channels that are identically `D` by the plant's structure (no chain
    /// of nonzeros of `A` from the input to the output), written exactly.
    zero_channels: Vec<bool>,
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
    hess: HessScratch,
}

impl Default for FrfScratch {
    fn default() -> Self {
        FrfScratch {
            yr: Mat::zeros(0, 0),
            yi: Mat::zeros(0, 0),
            gr: Mat::zeros(0, 0),
            gi: Mat::zeros(0, 0),
            hess: HessScratch::default(),
        }
    }
}

/// The outcome of checking one prepared kernel.
struct Verdict {
    check: AccuracyCheck,
    /// Per check frequency, its error.
    errors: Vec<f64>,
}

/// Runs the accuracy check of `kernel` at `omegas` (empty: nothing to check, error 0).
fn run_check(
    path: FrfPath,
    kernel: &Kernel,
    refiner: &Refiner,
    d: &Mat<f64>,
    omegas: &[f64],
    tol: f64,
    zeros: &[bool],
) -> Verdict {
    let mut check = AccuracyCheck {
        path,
        omegas_rad_s: omegas.to_vec(),
        error: 0.0,
        rounding_floor: 0.0,
        excess: 0.0,
        worst_omega_rad_s: omegas.first().copied().unwrap_or(0.0),
        tolerance: tol,
        repaired_below_rad_s: None,
        error_after_repair: None,
    };
    if omegas.is_empty() || d.nrows() * d.ncols() == 0 || refiner.a.nrows() == 0 {
        return Verdict {
            check,
            errors: vec![0.0; omegas.len()],
        };
    }
    let mut r = refiner.refine(kernel, d, omegas, 1, true);
    r.mask(zeros, d);
    let peaks = channel_peaks(&r.g);
    let floors = r.floor.as_ref().map(|f| channel_max(f));
    let (raw, excess) = relative_errors(&r.steps[0], &peaks, floors.as_ref());
    if let Some(f) = &floors {
        let mut worst = 0.0f64;
        for i in 0..f.nrows() {
            for j in 0..f.ncols() {
                worst = worst.max(f[(i, j)] / peaks[(i, j)].max(f64::MIN_POSITIVE));
            }
        }
        check.rounding_floor = worst;
    }
    check.error = raw.iter().copied().fold(0.0, f64::max);
    check.excess = excess.iter().copied().fold(0.0, f64::max);
    let by = if check.excess > 0.0 { &excess } else { &raw };
    let k = (0..by.len())
        .max_by(|&a, &b| by[a].total_cmp(&by[b]))
        .unwrap_or(0);
    check.worst_omega_rad_s = omegas[k];
    let errors = excess;
    Verdict { check, errors }
}

/// For a kernel that failed its check at some frequencies: the bound below which the sweep
/// refines (the geometric midpoint between the highest flagged check frequency and the next
/// one, or infinity), and the error left after that repair at the flagged frequencies.
fn plan_repair(
    kernel: &Kernel,
    refiner: &Refiner,
    d: &Mat<f64>,
    v: &Verdict,
    zeros: &[bool],
) -> (f64, f64) {
    let w = &v.check.omegas_rad_s;
    let flagged: Vec<usize> = (0..w.len())
        .filter(|&k| v.errors[k] > v.check.tolerance)
        .collect();
    let last = *flagged.last().expect("a failed check flags a frequency");
    let below = if last + 1 < w.len() {
        (w[last] * w[last + 1])
            .sqrt()
            .max(0.5 * (w[last] + w[last + 1]))
    } else {
        f64::INFINITY
    };
    let fw: Vec<f64> = flagged.iter().map(|&k| w[k]).collect();
    let mut r = refiner.refine(kernel, d, &fw, 2, true);
    r.mask(zeros, d);
    // Peaks from every check frequency (the refined values are the better estimate).
    let mut all = refiner.refine(kernel, d, w, 1, false);
    all.mask(zeros, d);
    let peaks = channel_peaks(&all.g);
    let floors = r.floor.as_ref().map(|f| channel_max(f));
    let after = relative_errors(&r.steps[1], &peaks, floors.as_ref())
        .1
        .into_iter()
        .fold(0.0f64, f64::max);
    (below, after)
}

impl FrequencyResponse {
    /// Prepares the evaluator (see the module documentation for the kernels and the check).
    ///
    /// # Errors
    /// [`SsError::EigenFailed`] if the eigenvalue solver does not converge;
    /// [`SsError::Incompatible`] if the modal kernel is forced on an `A` that is not
    /// block-diagonal, or the block-diagonal kernel is forced where it does not apply.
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
            check: None,
            refused: Vec::new(),
            n_states: n,
            seconds: 0.0,
            stages: Vec::new(),
            zero_channels: 0,
        };
        let mut clock = Stages::new();
        let forced = match opts.path {
            PathChoice::Auto => None,
            PathChoice::Force(p) => Some(p),
        };
        let zeros = structural_zeros(sys.a().as_ref(), sys.b().as_ref(), sys.c().as_ref());
        report.zero_channels = zeros.iter().filter(|&&z| z).count();
        clock.lap("structure");
        let rigid = |l: c64| l.norm() < opts.rigid_body_threshold_rad_s;
        let make_poles = |v: Vec<c64>| -> Vec<Pole> {
            v.into_iter()
                .map(|l| Pole {
                    value: l,
                    rigid_body: rigid(l),
                })
                .collect()
        };
        let done = |kernel: Kernel,
                    poles: Vec<Pole>,
                    d: Mat<f64>,
                    mut report: PrepReport,
                    clock: Stages,
                    repair: Option<(Refiner, f64)>| {
            report.seconds = start.elapsed().as_secs_f64();
            report.stages = clock.laps;
            FrequencyResponse {
                n,
                p,
                m,
                d,
                poles,
                kernel,
                report,
                repair,
                zero_channels: zeros.clone(),
            }
        };

        // Modal: block-diagonal A needs nothing but its blocks.
        if matches!(forced, None | Some(FrfPath::Modal)) {
            if let Some(blocks) = detect_blocks(a) {
                report.path = FrfPath::Modal;
                let poles = make_poles(block_poles(&blocks));
                let kernel = Kernel::Block(BlockModel {
                    blocks,
                    dense: Vec::new(),
                    l: sys.c().clone(),
                    r: sys.b().clone(),
                });
                return Ok(done(kernel, poles, sys.d().clone(), report, clock, None));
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
        let d = sys.d().clone();
        clock.lap("balancing");
        // Every other path needs the poles; the eigen path also needs the vectors.
        // The block-diagonal kernel needs the left eigenvectors too; they come from the same
        // Schur form for about a fifth of its cost. They are computed with the right ones when
        // that kernel is forced, or when A is singular (rigid-body modes: the eigen kernel will
        // likely fail its check); otherwise a second decomposition follows if it is needed.
        let want_left = match forced {
            Some(FrfPath::BlockDiagonal) => true,
            None => singular_hint(a),
            Some(_) => false,
        };
        clock.lap("singularity test");
        let evd = real_evd(a, true, want_left, opts.eigen_parallelism())?;
        clock.lap("eigendecomposition");
        let (re, im) = (&evd.re, &evd.im);
        let u = evd.right.as_ref().expect("asked for");
        let eig: Vec<c64> = re.iter().zip(im).map(|(&r, &i)| c64::new(r, i)).collect();
        let poles = make_poles(eig);

        // Where the fast kernels are checked.
        let flexible: Vec<c64> = poles
            .iter()
            .filter(|p| !p.rigid_body)
            .map(|p| p.value)
            .collect();
        let band = opts.check_band_rad_s.unwrap_or_else(|| {
            let lo = flexible
                .iter()
                .map(|l| l.norm())
                .fold(f64::INFINITY, f64::min);
            let hi = flexible.iter().map(|l| l.norm()).fold(0.0, f64::max);
            if lo.is_finite() {
                (0.5 * lo, (1.5 * hi).max(lo))
            } else {
                (0.0, 1.0)
            }
        });
        let on_pole = |w: f64| {
            let s = c64::new(0.0, w);
            poles.iter().any(|p| {
                let lam = if p.rigid_body {
                    c64::new(0.0, 0.0)
                } else {
                    p.value
                };
                (s - lam).norm() <= 1e3 * POLE_TOLERANCE * lam.norm().max(1.0)
            })
        };
        let check_w: Vec<f64> = check_frequencies(&flexible, band)
            .into_iter()
            .filter(|&w| !on_pole(w))
            .collect();
        let tol = opts.check_tolerance;
        let mut reasons: Vec<String> = Vec::new();

        let want_eigen = matches!(forced, None | Some(FrfPath::Eigen));
        if want_eigen {
            let (bm, lu, kappa) = eigen_kernel(sys.b().as_ref(), sys.c().as_ref(), re, im, u);
            report.eigvec_condition = Some(kappa);
            clock.lap("eigen kernel");
            if kappa.is_finite() || forced == Some(FrfPath::Eigen) {
                let kernel = Kernel::Block(bm);
                let refiner = Refiner {
                    a: sys.a().clone(),
                    b: sys.b().clone(),
                    basis: Basis::General { t: u.clone(), lu },
                };
                let v = run_check(FrfPath::Eigen, &kernel, &refiner, &d, &check_w, tol, &zeros);
                clock.lap("check");
                if forced == Some(FrfPath::Eigen) || v.check.excess <= tol {
                    report.path = FrfPath::Eigen;
                    report.check = Some(v.check);
                    return Ok(done(kernel, poles, d, report, clock, None));
                }
                reasons.push(format!(
                    "eigen: check error {:.2e} of the channel peak at {:.4} Hz, {:.2e} beyond the \
                     rounding floor, exceeds {tol:.0e} (eigenvector basis condition {kappa:.3e})",
                    v.check.error,
                    v.check.worst_omega_rad_s / (2.0 * std::f64::consts::PI),
                    v.check.excess,
                ));
                report.refused.push(v.check);
            } else {
                reasons.push(
                    "eigen: the eigenvector basis is singular (condition estimate not finite)"
                        .into(),
                );
            }
        }

        if matches!(forced, None | Some(FrfPath::BlockDiagonal)) {
            let form = block_diagonal(sys, &evd, opts.eigen_parallelism())?;
            clock.lap("block-diagonal kernel");
            match form {
                Ok((bm, t, lu, kappa, k)) => {
                    let kernel = Kernel::Block(bm);
                    let refiner = Refiner {
                        a: sys.a().clone(),
                        b: sys.b().clone(),
                        basis: Basis::General { t, lu },
                    };
                    let mut v = run_check(
                        FrfPath::BlockDiagonal,
                        &kernel,
                        &refiner,
                        &d,
                        &check_w,
                        tol,
                        &zeros,
                    );
                    clock.lap("check");
                    let accept = |report: &mut PrepReport, check: AccuracyCheck| {
                        report.path = FrfPath::BlockDiagonal;
                        report.eigvec_condition = Some(kappa);
                        report.cluster_size = Some(k);
                        report.check = Some(check);
                    };
                    if v.check.excess <= tol {
                        accept(&mut report, v.check);
                        report.fallback_reason = (!reasons.is_empty()).then(|| reasons.join("; "));
                        return Ok(done(kernel, poles, d, report, clock, None));
                    }
                    let (below, after) = plan_repair(&kernel, &refiner, &d, &v, &zeros);
                    clock.lap("repair check");
                    v.check.repaired_below_rad_s = Some(below);
                    v.check.error_after_repair = Some(after);
                    if after <= tol || forced == Some(FrfPath::BlockDiagonal) {
                        accept(&mut report, v.check);
                        report.fallback_reason = (!reasons.is_empty()).then(|| reasons.join("; "));
                        return Ok(done(
                            kernel,
                            poles,
                            d,
                            report,
                            clock,
                            Some((refiner, below)),
                        ));
                    }
                    reasons.push(format!(
                        "block-diagonal: check error {:.2e} ({:.2e} beyond the rounding floor) at \
                         {:.4} Hz, {after:.2e} after refinement, exceeds {tol:.0e}",
                        v.check.error,
                        v.check.excess,
                        v.check.worst_omega_rad_s / (2.0 * std::f64::consts::PI)
                    ));
                    report.refused.push(v.check);
                }
                Err(why) => {
                    if forced == Some(FrfPath::BlockDiagonal) {
                        return Err(SsError::Incompatible {
                            reason: format!("the block-diagonal kernel does not apply: {why}"),
                        });
                    }
                    reasons.push(format!("block-diagonal form refused: {why}"));
                }
            }
        }
        report.fallback_reason = (!reasons.is_empty()).then(|| reasons.join("; "));

        if forced == Some(FrfPath::DenseLu) {
            report.path = FrfPath::DenseLu;
            let kernel = Kernel::Dense(DenseModel {
                a: sys_in.a().clone(),
                b: sys_in.b().clone(),
                c: sys_in.c().clone(),
            });
            return Ok(done(kernel, poles, sys_in.d().clone(), report, clock, None));
        }

        let (h, q) = hessenberg(a, opts.eigen_parallelism());
        let qtb = mat_mul(q.as_ref().transpose(), sys.b().as_ref());
        let cq = mat_mul(sys.c().as_ref(), q.as_ref());
        let kernel = Kernel::Hess(HessModel::new(h.as_ref(), cq, qtb));
        clock.lap("hessenberg kernel");
        let refiner = Refiner {
            a: sys.a().clone(),
            b: sys.b().clone(),
            basis: Basis::Orthogonal { q },
        };
        let v = run_check(
            FrfPath::Hessenberg,
            &kernel,
            &refiner,
            &d,
            &check_w,
            tol,
            &zeros,
        );
        report.path = FrfPath::Hessenberg;
        report.check = Some(v.check);
        clock.lap("check");
        Ok(done(kernel, poles, d, report, clock, None))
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
        if let Some((refiner, below)) = &self.repair
            && omega_rad_s < *below
        {
            let g = refiner
                .refine(&self.kernel, &self.d, &[omega_rad_s], 1, false)
                .g;
            out.copy_from(g[0].as_ref());
            self.write_zero_channels(out.rb_mut());
            return Ok(());
        }
        let s = c64::new(0.0, omega_rad_s);
        match &self.kernel {
            Kernel::Block(bm) => bm.eval_into(s, &self.d, out.rb_mut(), scratch),
            Kernel::Hess(hm) => hm.eval_into(s, &self.d, out.rb_mut(), scratch),
            Kernel::Dense(dm) => {
                let g = dm.eval(s, &self.d);
                out.copy_from(g.as_ref());
            }
        }
        self.write_zero_channels(out);
        Ok(())
    }

    /// Writes `D` exactly into the structurally zero channels of one p×m response.
    fn write_zero_channels(&self, mut out: MatMut<'_, c64>) {
        for (idx, _) in self.zero_channels.iter().enumerate().filter(|(_, z)| **z) {
            let (i, j) = (idx / self.m, idx % self.m);
            out[(i, j)] = c64::new(self.d[(i, j)], 0.0);
        }
    }

    /// `G(jω_k)` at every frequency.
    ///
    /// Block kernels use the batched residue product when the residue matrix (n×p·m) fits
    /// in memory. Frequencies are processed in fixed chunks, sequentially or on the rayon pool
    /// (one scratch per worker, no allocation per frequency); the numbers do not depend on the
    /// choice. Frequencies below a repair bound (see [`AccuracyCheck`]) get one refinement step.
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
        let work = |scratch: &mut (FrfScratch, Mat<c64>), (ci, chunk): (usize, &mut [c64])| {
            let w = &omegas_rad_s[ci * CHUNK..(ci * CHUNK + chunk.len() / (p * m).max(1)).min(f)];
            match (&self.kernel, &residues) {
                (Kernel::Block(bm), Some(res)) => bm.sweep_chunk(w, res, &self.d, chunk),
                _ => {
                    let (sc, g) = scratch;
                    if g.nrows() != p || g.ncols() != m {
                        *g = Mat::<c64>::zeros(p, m);
                    }
                    for (k, &om) in w.iter().enumerate() {
                        // Frequencies were checked above.
                        let s = c64::new(0.0, om);
                        match &self.kernel {
                            Kernel::Block(bm) => bm.eval_into(s, &self.d, g.as_mut(), sc),
                            Kernel::Hess(hm) => hm.eval_into(s, &self.d, g.as_mut(), sc),
                            Kernel::Dense(dm) => *g = dm.eval(s, &self.d),
                        }
                        for i in 0..p {
                            for j in 0..m {
                                chunk[(k * p + i) * m + j] = g[(i, j)];
                            }
                        }
                    }
                }
            }
            if let Some((refiner, below)) = &self.repair {
                let idx: Vec<usize> = (0..w.len()).filter(|&k| w[k] < *below).collect();
                if !idx.is_empty() {
                    let ws: Vec<f64> = idx.iter().map(|&k| w[k]).collect();
                    let g = refiner.refine(&self.kernel, &self.d, &ws, 1, false).g;
                    for (t, &k) in idx.iter().enumerate() {
                        for i in 0..p {
                            for j in 0..m {
                                chunk[(k * p + i) * m + j] = g[t][(i, j)];
                            }
                        }
                    }
                }
            }
            for k in 0..w.len() {
                for (idx, _) in self.zero_channels.iter().enumerate().filter(|(_, z)| **z) {
                    let (i, j) = (idx / m, idx % m);
                    chunk[(k * p + i) * m + j] = c64::new(self.d[(i, j)], 0.0);
                }
            }
        };
        if p * m > 0 {
            let chunks = data.chunks_mut(CHUNK * p * m).enumerate();
            let init = || (FrfScratch::default(), Mat::<c64>::zeros(p, m));
            match par {
                Parallelism::Sequential => {
                    let mut sc = init();
                    chunks.for_each(|c| work(&mut sc, c));
                }
                Parallelism::Rayon => chunks
                    .collect::<Vec<_>>()
                    .into_par_iter()
                    .for_each_init(init, work),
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
            Kernel::Hess(hm) => Kernel::Hess(hm.restricted(outputs, inputs)),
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
            repair: self
                .repair
                .as_ref()
                .map(|(r, below)| (r.restricted(inputs), *below)),
            zero_channels: outputs
                .iter()
                .flat_map(|&o| {
                    inputs
                        .iter()
                        .map(move |&i| self.zero_channels[o * self.m + i])
                })
                .collect(),
        })
    }
}
