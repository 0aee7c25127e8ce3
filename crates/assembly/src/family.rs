//! Plant families over a 1-D parameter grid (forward speed, rotor speed, …) and their
//! interpolation.
//!
//! A family is `G_k = (A_k, B_k, C_k, D_k)` at grid values `p_0 < p_1 < … < p_{N−1}`, every
//! plant with the same input and output channels (names, quantities, order). At any `p` it is
//! evaluated as a weighted sum over the grid, `X(p) = Σ_k w_k(p) X_k`, with the weights of
//! piecewise-linear interpolation or of the not-a-knot cubic spline through the grid values
//! (interpolation error O(h²) and O(h⁴) in the grid step h for smooth dependence). The weights
//! are exact unit vectors at a grid point, so a grid point returns its plant exactly.
//!
//! Two things can be interpolated:
//!
//! * the **frequency response** `G(jω; p) = Σ w_k(p) G_k(jω)` (always defined). It is accurate
//!   only while every lightly damped mode moves, between neighbouring grid points, by less than
//!   its half-power bandwidth `2ζω_n`: otherwise the interpolant shows two half-height peaks
//!   instead of one moving peak. [`PlantFamily::new`] matches the lightly damped modes of
//!   neighbours (nearest pole) and an evaluation in an interval where a mode moves further returns
//!   [`FamilyWarning::ModeMovesTooFar`];
//! * the **matrices** `A(p) = Σ w_k(p) A_k` etc., which needs a consistent state basis: the same
//!   state dimension (an error otherwise) and states that mean the same thing at every grid point.
//!   The check, per neighbouring pair: for every simple, non-rigid eigenvalue λ_i of `A_k`
//!   matched with the nearest one of `A_{k+1}`, the modal input and output maps
//!   `X_i = [v_i w_iᴴ B; (C v_i w_iᴴ)ᵀ]` (with `w_iᴴ v_i = 1`, so X_i does not depend on how
//!   the eigenvector is scaled, but does depend on the state basis) must have cosine
//!   `Re⟨X_i, X'_i⟩ / (‖X_i‖ ‖X'_i‖)` of at least [`FamilyOptions::min_basis_cosine`]. A mode
//!   whose states changed sign (a flipped mode shape: same transfer function, opposite B and C
//!   rows) gives a cosine near −1; a permuted or rotated basis gives cosines near 0. Failing
//!   pairs give [`FamilyWarning::InconsistentBasis`] when the matrices are interpolated in that
//!   interval. Eigenvalues closer than 10⁻⁶·|λ| to another (a repeated or defective eigenvalue,
//!   whose projector is not unique) and rigid-body eigenvalues are not checked.
//!
//! Outside the grid the value is either clamped to the nearest end (the end plant is returned)
//! or extrapolated with the end interval's polynomial, as [`OutsideGrid`] says; both give
//! [`FamilyWarning::OutsideGrid`].

use faer::linalg::solvers::Solve;
use faer::{Mat, c64};
use rotorvib_ss::{FrequencyResponse, FrfOptions, SsError, StateSpace, num};
use thiserror::Error;

/// Errors of plant families.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum FamilyError {
    /// Fewer than two grid points, or as many values as plants differ.
    #[error("plant family over '{parameter}': {reason}")]
    BadGrid {
        /// The parameter name.
        parameter: String,
        /// What is wrong.
        reason: String,
    },
    /// A plant's channels differ from those of the first grid point.
    #[error(
        "plant family over '{parameter}': the plant at grid point {index} ({parameter} = {value}) differs from the first: {reason}"
    )]
    Mismatch {
        /// The parameter name.
        parameter: String,
        /// 0-based grid index.
        index: usize,
        /// The parameter value there.
        value: f64,
        /// What differs.
        reason: String,
    },
    /// The matrices cannot be interpolated: state dimensions differ.
    #[error(
        "plant family over '{parameter}': the matrices cannot be interpolated, the plant at grid point {index} ({parameter} = {value}) has {n} states and the first {expected}"
    )]
    StateDimension {
        /// The parameter name.
        parameter: String,
        /// 0-based grid index.
        index: usize,
        /// The parameter value there.
        value: f64,
        /// Its state count.
        n: usize,
        /// The first plant's state count.
        expected: usize,
    },
    /// The evaluation point is not finite.
    #[error("plant family over '{parameter}': evaluation at {value} (not a finite number)")]
    BadValue {
        /// The parameter name.
        parameter: String,
        /// The value asked for.
        value: f64,
    },
    /// An error of the state-space core, with the grid point it occurred at.
    #[error("plant family over '{parameter}', {location}: {source}")]
    Ss {
        /// The parameter name.
        parameter: String,
        /// Where: `grid point 2 (speed_m_s = 20)` or `interpolated plant at speed_m_s = 25`.
        location: String,
        /// The error.
        source: SsError,
    },
}

/// Non-fatal findings of an evaluation, returned with the value (never printed).
#[derive(Debug, Clone, PartialEq)]
pub enum FamilyWarning {
    /// The value lies outside the grid.
    OutsideGrid {
        /// The value asked for.
        value: f64,
        /// The grid's first value.
        lo: f64,
        /// The grid's last value.
        hi: f64,
        /// What was done.
        behaviour: OutsideGrid,
    },
    /// A lightly damped mode moves by more than its half-power bandwidth in the interval used.
    ModeMovesTooFar {
        /// Parameter value of the interval's left end.
        from_value: f64,
        /// Parameter value of the interval's right end.
        to_value: f64,
        /// Natural frequency at the left end, Hz.
        freq_from_hz: f64,
        /// Natural frequency of the matched pole at the right end, Hz.
        freq_to_hz: f64,
        /// |Δω_n|, rad/s.
        shift_rad_s: f64,
        /// The smaller half-power bandwidth 2ζω_n of the two, rad/s.
        bandwidth_rad_s: f64,
    },
    /// The state bases of two neighbouring plants do not match (matrix interpolation only).
    InconsistentBasis {
        /// Parameter value of the interval's left end.
        from_value: f64,
        /// Parameter value of the interval's right end.
        to_value: f64,
        /// Natural frequency of the worst-matching mode at the left end, Hz.
        mode_freq_hz: f64,
        /// Its cosine.
        cosine: f64,
        /// The threshold it fell below.
        min_cosine: f64,
    },
}

impl std::fmt::Display for FamilyWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FamilyWarning::OutsideGrid {
                value,
                lo,
                hi,
                behaviour,
            } => write!(
                f,
                "value {} lies outside the grid [{}, {}]: {}",
                num(*value),
                num(*lo),
                num(*hi),
                match behaviour {
                    OutsideGrid::Clamp => "clamped to the nearest end",
                    OutsideGrid::Extrapolate => "extrapolated from the end interval",
                }
            ),
            FamilyWarning::ModeMovesTooFar {
                from_value,
                to_value,
                freq_from_hz,
                freq_to_hz,
                shift_rad_s,
                bandwidth_rad_s,
            } => write!(
                f,
                "between {from_value} and {to_value} a mode moves from {freq_from_hz:.4} Hz to {freq_to_hz:.4} Hz ({shift_rad_s:.3e} rad/s), more than its half-power bandwidth {bandwidth_rad_s:.3e} rad/s: the interpolated response is not accurate there, refine the grid"
            ),
            FamilyWarning::InconsistentBasis {
                from_value,
                to_value,
                mode_freq_hz,
                cosine,
                min_cosine,
            } => write!(
                f,
                "between {from_value} and {to_value} the state bases differ (mode at {mode_freq_hz:.4} Hz: cosine {cosine:.3} < {min_cosine}): the interpolated matrices are not meaningful"
            ),
        }
    }
}

/// A value with the warnings found while computing it.
#[derive(Debug, Clone)]
pub struct Interpolated<T> {
    /// The value.
    pub value: T,
    /// Warnings (empty when every check passed).
    pub warnings: Vec<FamilyWarning>,
}

/// Interpolation weights at one parameter value.
#[derive(Debug, Clone, PartialEq)]
pub struct Weights {
    /// `(grid index, w_k)` for every nonzero weight; `Σ w_k = 1`.
    pub weights: Vec<(usize, f64)>,
    /// The grid interval `[p_i, p_{i+1}]` containing the value (the end interval outside).
    pub interval: usize,
}

/// Interpolation in the parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interpolation {
    /// Piecewise linear between neighbours: error O(h²).
    Linear,
    /// Not-a-knot cubic spline through all grid points (a parabola for three points, linear for
    /// two): error O(h⁴).
    Cubic,
}

/// Behaviour outside the grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutsideGrid {
    /// Use the nearest end value (the end plant, exactly).
    Clamp,
    /// Continue the end interval's linear or cubic piece.
    Extrapolate,
}

/// How to evaluate a family.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EvalOptions {
    /// Interpolation method.
    pub method: Interpolation,
    /// Outside-grid behaviour.
    pub outside: OutsideGrid,
}

/// How a family is prepared and checked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FamilyOptions {
    /// Frequency-response preparation of every plant (its rigid-body threshold also excludes
    /// rigid-body poles from the checks).
    pub frf: FrfOptions,
    /// Modes with damping ratio below this are lightly damped and checked for movement (0.2 is
    /// a usual choice for structural modes).
    pub light_damping_max: f64,
    /// Least accepted cosine between matched modal maps of neighbours (0.9 is a usual choice).
    pub min_basis_cosine: f64,
}

/// A family of plants over a parameter grid, prepared for evaluation.
#[derive(Debug, Clone)]
pub struct PlantFamily {
    parameter: String,
    grid: Vec<f64>,
    plants: Vec<StateSpace>,
    frfs: Vec<FrequencyResponse>,
    /// Second-derivative map of the not-a-knot spline: `M = S f` (n×n).
    spline: Mat<f64>,
    /// Per interval, the modes that move too far.
    mode_warnings: Vec<Vec<FamilyWarning>>,
    /// Per interval, the basis warning (None when consistent); empty if dimensions differ.
    basis_warnings: Vec<Option<FamilyWarning>>,
    same_dimension: Option<usize>,
    opts: FamilyOptions,
}

fn channel_diff(first: &StateSpace, other: &StateSpace) -> Option<String> {
    for (kind, a, b) in [
        ("input", first.inputs(), other.inputs()),
        ("output", first.outputs(), other.outputs()),
    ] {
        if a.len() != b.len() {
            return Some(format!("it has {} {kind}s instead of {}", b.len(), a.len()));
        }
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            if x != y {
                return Some(format!(
                    "{kind} {} is '{}' ({}) instead of '{}' ({})",
                    i + 1,
                    y.name,
                    y.quantity,
                    x.name,
                    x.quantity
                ));
            }
        }
    }
    None
}

/// Not-a-knot spline: the matrix S with `M = S f` (second derivatives at the nodes).
fn spline_matrix(x: &[f64]) -> Mat<f64> {
    let n = x.len();
    if n < 3 {
        return Mat::zeros(n, n);
    }
    let h: Vec<f64> = (0..n - 1).map(|i| x[i + 1] - x[i]).collect();
    let mut t = Mat::<f64>::zeros(n, n);
    let mut r = Mat::<f64>::zeros(n, n);
    for i in 1..n - 1 {
        t[(i, i - 1)] = h[i - 1];
        t[(i, i)] = 2.0 * (h[i - 1] + h[i]);
        t[(i, i + 1)] = h[i];
        r[(i, i - 1)] = 6.0 / h[i - 1];
        r[(i, i)] = -6.0 / h[i - 1] - 6.0 / h[i];
        r[(i, i + 1)] = 6.0 / h[i];
    }
    if n == 3 {
        // One parabola: constant second derivative.
        t[(0, 0)] = 1.0;
        t[(0, 1)] = -1.0;
        t[(2, 1)] = 1.0;
        t[(2, 2)] = -1.0;
    } else {
        // Third derivative continuous at x_1 and x_{n−2}.
        t[(0, 0)] = -h[1];
        t[(0, 1)] = h[0] + h[1];
        t[(0, 2)] = -h[0];
        t[(n - 1, n - 3)] = -h[n - 2];
        t[(n - 1, n - 2)] = h[n - 3] + h[n - 2];
        t[(n - 1, n - 1)] = -h[n - 3];
    }
    t.partial_piv_lu().solve(&r)
}

/// Lightly damped, non-rigid poles in the upper half-plane: (λ, ω_n, ζ).
fn light_modes(frf: &FrequencyResponse, zmax: f64) -> Vec<(c64, f64, f64)> {
    frf.poles()
        .iter()
        .filter(|p| !p.rigid_body && p.value.im > 0.0)
        .map(|p| {
            let wn = p.value.norm();
            (p.value, wn, -p.value.re / wn)
        })
        .filter(|&(_, _, z)| z < zmax)
        .collect()
}

fn upper_poles(frf: &FrequencyResponse) -> Vec<c64> {
    frf.poles()
        .iter()
        .filter(|p| !p.rigid_body && p.value.im > 0.0)
        .map(|p| p.value)
        .collect()
}

fn mode_checks(
    a: &FrequencyResponse,
    b: &FrequencyResponse,
    pa: f64,
    pb: f64,
    zmax: f64,
) -> Vec<FamilyWarning> {
    let mut out = Vec::new();
    let two_pi = 2.0 * std::f64::consts::PI;
    for (x, y, px, py) in [(a, b, pa, pb), (b, a, pb, pa)] {
        let cand = upper_poles(y);
        for (lam, wn, z) in light_modes(x, zmax) {
            let Some(&mu) = cand
                .iter()
                .min_by(|p, q| (**p - lam).norm().total_cmp(&(**q - lam).norm()))
            else {
                continue;
            };
            let wn2 = mu.norm();
            let z2 = -mu.re / wn2;
            let bw = (2.0 * z * wn).min(2.0 * z2 * wn2);
            let shift = (wn2 - wn).abs();
            if shift >= bw {
                let (fl, fr) = if px < py { (wn, wn2) } else { (wn2, wn) };
                let w = FamilyWarning::ModeMovesTooFar {
                    from_value: px.min(py),
                    to_value: px.max(py),
                    freq_from_hz: fl / two_pi,
                    freq_to_hz: fr / two_pi,
                    shift_rad_s: shift,
                    bandwidth_rad_s: bw,
                };
                if !out.contains(&w) {
                    out.push(w);
                }
            }
        }
    }
    out
}

/// Modal maps `[v wᴴ B; (C v wᴴ)ᵀ]` flattened, per checkable eigenvalue: (λ, map).
///
/// The left eigenvectors come from the eigendecomposition of Aᵀ (matched by eigenvalue), not
/// from V⁻¹: a defective part of A (rigid-body Jordan blocks) makes V singular but leaves the
/// simple eigenvalues' right and left eigenvectors well defined.
fn modal_maps(sys: &StateSpace, rigid_threshold: f64) -> Option<Vec<(c64, Vec<c64>)>> {
    let n = sys.n_states();
    let evd = sys.a().eigen().ok()?;
    let evl = sys.a().transpose().to_owned().eigen().ok()?;
    let v = evd.U();
    let u = evl.U();
    let s: Vec<c64> = (0..n).map(|i| evd.S()[i]).collect();
    let sl: Vec<c64> = (0..n).map(|i| evl.S()[i]).collect();
    let (m, p) = (sys.n_inputs(), sys.n_outputs());
    let mut out = Vec::new();
    for i in 0..n {
        let lam = s[i];
        if lam.im < 0.0 || lam.norm() < rigid_threshold {
            continue;
        }
        let sep = (0..n)
            .filter(|&j| j != i)
            .map(|j| (s[j] - lam).norm())
            .fold(f64::INFINITY, f64::min);
        if sep <= 1e-6 * lam.norm().max(1e-300) {
            continue;
        }
        let Some(jl) =
            (0..n).min_by(|&a, &b| (sl[a] - lam).norm().total_cmp(&(sl[b] - lam).norm()))
        else {
            continue;
        };
        // wᴴ = uᵀ/(uᵀv): uᵀA = λuᵀ.
        let dot: c64 = (0..n).map(|r| u[(r, jl)] * v[(r, i)]).sum();
        let nu: f64 = (0..n).map(|r| u[(r, jl)].norm_sqr()).sum::<f64>().sqrt();
        let nv: f64 = (0..n).map(|r| v[(r, i)].norm_sqr()).sum::<f64>().sqrt();
        let well_defined = dot.norm() > 1e-10 * nu * nv;
        if !well_defined {
            continue;
        }
        let w: Vec<c64> = (0..n).map(|r| u[(r, jl)] / dot).collect();
        let wb: Vec<c64> = (0..m)
            .map(|j| (0..n).map(|r| w[r] * sys.b()[(r, j)]).sum())
            .collect();
        let cv: Vec<c64> = (0..p)
            .map(|r| (0..n).map(|k| v[(k, i)] * sys.c()[(r, k)]).sum())
            .collect();
        let mut x = Vec::with_capacity(n * (m + p));
        for r in 0..n {
            for j in 0..m {
                x.push(v[(r, i)] * wb[j]);
            }
        }
        for r in 0..p {
            for j in 0..n {
                x.push(cv[r] * w[j]);
            }
        }
        if x.iter().all(|z| z.re.is_finite() && z.im.is_finite()) {
            out.push((lam, x));
        }
    }
    Some(out)
}

fn basis_check(
    a: &StateSpace,
    b: &StateSpace,
    pa: f64,
    pb: f64,
    opts: &FamilyOptions,
) -> Option<FamilyWarning> {
    let thr = opts.frf.rigid_body_threshold_rad_s;
    let (Some(ma), Some(mb)) = (modal_maps(a, thr), modal_maps(b, thr)) else {
        return Some(FamilyWarning::InconsistentBasis {
            from_value: pa,
            to_value: pb,
            mode_freq_hz: f64::NAN,
            cosine: f64::NAN,
            min_cosine: opts.min_basis_cosine,
        });
    };
    let mut worst: Option<(f64, f64)> = None;
    for (lam, x) in &ma {
        let Some((_, y)) = mb
            .iter()
            .min_by(|p, q| (p.0 - lam).norm().total_cmp(&(q.0 - lam).norm()))
        else {
            continue;
        };
        let nx: f64 = x.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
        let ny: f64 = y.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
        if nx == 0.0 || ny == 0.0 {
            continue;
        }
        let dot: f64 = x.iter().zip(y).map(|(p, q)| (p.conj() * q).re).sum();
        let cos = dot / (nx * ny);
        if worst.is_none_or(|(c, _)| cos < c) {
            worst = Some((cos, lam.norm() / (2.0 * std::f64::consts::PI)));
        }
    }
    match worst {
        Some((c, f)) if c < opts.min_basis_cosine => Some(FamilyWarning::InconsistentBasis {
            from_value: pa,
            to_value: pb,
            mode_freq_hz: f,
            cosine: c,
            min_cosine: opts.min_basis_cosine,
        }),
        _ => None,
    }
}

impl PlantFamily {
    /// Builds a family: checks the grid (at least two finite, strictly increasing values, one
    /// plant each) and the channels (identical to the first plant's), prepares every plant's
    /// frequency response and runs the mode-movement and (for equal state dimensions) basis
    /// checks of every interval.
    ///
    /// # Errors
    /// [`FamilyError::BadGrid`] for the grid; [`FamilyError::Mismatch`] naming the first grid
    /// point whose channels differ; [`FamilyError::Ss`] if a preparation fails.
    ///
    /// ```
    /// use faer::mat;
    /// use rotorvib_assembly::family::*;
    /// use rotorvib_ss::{Channel, FrfOptions, Quantity, StateSpace};
    /// // m = 1 kg, c = 0.4 N s/m, k(p) = 4 + p N/m on the grid p = 0, 1.
    /// let osc = |k: f64| StateSpace::new(mat![[0.0, 1.0], [-k, -0.4]], mat![[0.0], [1.0]],
    ///     mat![[1.0, 0.0]], mat![[0.0]], vec![Channel::new("f", Quantity::Force)],
    ///     vec![Channel::new("x", Quantity::Displacement)]).unwrap();
    /// let opts = FamilyOptions { frf: FrfOptions::auto(), light_damping_max: 0.2, min_basis_cosine: 0.9 };
    /// let fam = PlantFamily::new("k_offset", vec![0.0, 1.0], vec![osc(4.0), osc(5.0)], &opts).unwrap();
    /// let eval = EvalOptions { method: Interpolation::Linear, outside: OutsideGrid::Clamp };
    /// let mid = fam.state_space(0.5, &eval).unwrap();
    /// assert_eq!(mid.value.a()[(1, 0)], -4.5);
    /// ```
    pub fn new(
        parameter: &str,
        grid: Vec<f64>,
        plants: Vec<StateSpace>,
        opts: &FamilyOptions,
    ) -> Result<Self, FamilyError> {
        let bad = |reason: String| FamilyError::BadGrid {
            parameter: parameter.to_string(),
            reason,
        };
        if grid.len() != plants.len() {
            return Err(bad(format!(
                "{} grid values but {} plants",
                grid.len(),
                plants.len()
            )));
        }
        if grid.len() < 2 {
            return Err(bad(format!(
                "at least two grid points are needed, got {}",
                grid.len()
            )));
        }
        for (i, &g) in grid.iter().enumerate() {
            if !g.is_finite() {
                return Err(bad(format!("grid value {i} is {}", num(g))));
            }
            if i > 0 && g <= grid[i - 1] {
                return Err(bad(format!(
                    "grid values must increase strictly: value {i} ({}) follows {}",
                    num(g),
                    num(grid[i - 1])
                )));
            }
        }
        if !(opts.light_damping_max.is_finite() && opts.light_damping_max > 0.0) {
            return Err(bad(format!(
                "light_damping_max must be positive, got {}",
                num(opts.light_damping_max)
            )));
        }
        if !opts.min_basis_cosine.is_finite() || opts.min_basis_cosine.abs() > 1.0 {
            return Err(bad(format!(
                "min_basis_cosine must lie in [-1, 1], got {}",
                num(opts.min_basis_cosine)
            )));
        }
        for (i, p) in plants.iter().enumerate().skip(1) {
            if let Some(reason) = channel_diff(&plants[0], p) {
                return Err(FamilyError::Mismatch {
                    parameter: parameter.to_string(),
                    index: i,
                    value: grid[i],
                    reason,
                });
            }
        }
        let frfs = plants
            .iter()
            .enumerate()
            .map(|(i, p)| {
                FrequencyResponse::prepare(p, &opts.frf).map_err(|e| FamilyError::Ss {
                    parameter: parameter.to_string(),
                    location: format!("grid point {i} ({parameter} = {})", grid[i]),
                    source: e,
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let n0 = plants[0].n_states();
        let same_dimension = plants.iter().all(|p| p.n_states() == n0).then_some(n0);
        let mut mode_warnings = Vec::new();
        let mut basis_warnings = Vec::new();
        for k in 0..grid.len() - 1 {
            mode_warnings.push(mode_checks(
                &frfs[k],
                &frfs[k + 1],
                grid[k],
                grid[k + 1],
                opts.light_damping_max,
            ));
            if same_dimension.is_some() {
                basis_warnings.push(basis_check(
                    &plants[k],
                    &plants[k + 1],
                    grid[k],
                    grid[k + 1],
                    opts,
                ));
            }
        }
        Ok(PlantFamily {
            parameter: parameter.to_string(),
            spline: spline_matrix(&grid),
            grid,
            plants,
            frfs,
            mode_warnings,
            basis_warnings,
            same_dimension,
            opts: *opts,
        })
    }

    /// The parameter's name (with its unit, e.g. `speed_m_s`).
    pub fn parameter(&self) -> &str {
        &self.parameter
    }

    /// The grid values.
    pub fn grid(&self) -> &[f64] {
        &self.grid
    }

    /// The plants, one per grid value.
    pub fn plants(&self) -> &[StateSpace] {
        &self.plants
    }

    /// The options the family was built with.
    pub fn options(&self) -> &FamilyOptions {
        &self.opts
    }

    /// Every mode-movement warning of the grid, interval by interval.
    pub fn mode_warnings(&self) -> Vec<FamilyWarning> {
        self.mode_warnings.iter().flatten().cloned().collect()
    }

    /// Every basis warning of the grid (empty when the state dimensions differ: then the
    /// matrices cannot be interpolated at all).
    pub fn basis_warnings(&self) -> Vec<FamilyWarning> {
        self.basis_warnings.iter().flatten().cloned().collect()
    }

    /// The interpolation weights `w_k(p)` (sparse: grid index and weight) and the interval
    /// used, with the outside-grid warning if any.
    ///
    /// At a grid point the weights are exactly one 1. Linear: `1 − t, t` on the interval
    /// containing p. Cubic: `s(p) = a f_i + b f_{i+1} + (a³ − a) h²/6 M_i + (b³ − b) h²/6 M_{i+1}`
    /// (`a = (p_{i+1} − p)/h`, `b = 1 − a`, `M = S f` the not-a-knot second derivatives).
    ///
    /// # Errors
    /// [`FamilyError::BadValue`] for a non-finite value.
    pub fn weights(
        &self,
        value: f64,
        opts: &EvalOptions,
    ) -> Result<Interpolated<Weights>, FamilyError> {
        if !value.is_finite() {
            return Err(FamilyError::BadValue {
                parameter: self.parameter.clone(),
                value,
            });
        }
        let g = &self.grid;
        let n = g.len();
        let (lo, hi) = (g[0], g[n - 1]);
        let mut warnings = Vec::new();
        let mut p = value;
        if p < lo || p > hi {
            warnings.push(FamilyWarning::OutsideGrid {
                value,
                lo,
                hi,
                behaviour: opts.outside,
            });
            if opts.outside == OutsideGrid::Clamp {
                p = p.clamp(lo, hi);
            }
        }
        if let Some(k) = g.iter().position(|&x| x == p) {
            let interval = k.min(n - 2);
            return Ok(Interpolated {
                value: Weights {
                    weights: vec![(k, 1.0)],
                    interval,
                },
                warnings,
            });
        }
        let i = match g.iter().position(|&x| x > p) {
            Some(0) => 0,
            Some(j) => j - 1,
            None => n - 2,
        };
        let h = g[i + 1] - g[i];
        let b = (p - g[i]) / h;
        let a = 1.0 - b;
        let mut w = vec![0.0; n];
        w[i] += a;
        w[i + 1] += b;
        if opts.method == Interpolation::Cubic && n >= 3 {
            let (ca, cb) = ((a * a * a - a) * h * h / 6.0, (b * b * b - b) * h * h / 6.0);
            for k in 0..n {
                w[k] += ca * self.spline[(i, k)] + cb * self.spline[(i + 1, k)];
            }
        }
        Ok(Interpolated {
            value: Weights {
                weights: w
                    .into_iter()
                    .enumerate()
                    .filter(|&(_, x)| x != 0.0)
                    .collect(),
                interval: i,
            },
            warnings,
        })
    }

    /// The interpolated frequency response `G(jω; p) = Σ w_k(p) G_k(jω)` at each ω (one p×m
    /// matrix per frequency), with the warnings of the interval used (mode movement, outside
    /// grid).
    ///
    /// # Errors
    /// [`FamilyError::BadValue`] for a non-finite p; [`FamilyError::Ss`] if a frequency is not
    /// finite or lies on a pole of a plant with nonzero weight.
    pub fn frequency_response(
        &self,
        value: f64,
        omegas_rad_s: &[f64],
        opts: &EvalOptions,
    ) -> Result<Interpolated<Vec<Mat<c64>>>, FamilyError> {
        let Interpolated {
            value: Weights {
                weights: w,
                interval,
            },
            mut warnings,
        } = self.weights(value, opts)?;
        warnings.extend(self.mode_warnings[interval].iter().cloned());
        let (p, m) = (self.plants[0].n_outputs(), self.plants[0].n_inputs());
        let mut out = vec![Mat::<c64>::zeros(p, m); omegas_rad_s.len()];
        for &(k, wk) in &w {
            for (f, &om) in omegas_rad_s.iter().enumerate() {
                let g = self.frfs[k].eval(om).map_err(|e| FamilyError::Ss {
                    parameter: self.parameter.clone(),
                    location: format!("grid point {k} ({} = {})", self.parameter, self.grid[k]),
                    source: e,
                })?;
                if w.len() == 1 {
                    out[f] = g;
                } else {
                    for j in 0..m {
                        for i in 0..p {
                            out[f][(i, j)] += g[(i, j)] * wk;
                        }
                    }
                }
            }
        }
        Ok(Interpolated {
            value: out,
            warnings,
        })
    }

    /// The interpolated plant `(Σ w_k A_k, Σ w_k B_k, Σ w_k C_k, Σ w_k D_k)` with the channels of
    /// the family, and the warnings of the interval used (basis consistency, outside grid).
    ///
    /// # Errors
    /// [`FamilyError::StateDimension`] when the plants do not all have the same state count;
    /// [`FamilyError::BadValue`] for a non-finite p.
    pub fn state_space(
        &self,
        value: f64,
        opts: &EvalOptions,
    ) -> Result<Interpolated<StateSpace>, FamilyError> {
        if self.same_dimension.is_none() {
            let n0 = self.plants[0].n_states();
            let (index, p) = self
                .plants
                .iter()
                .enumerate()
                .find(|(_, p)| p.n_states() != n0)
                .expect("some plant differs when the dimension is not common");
            return Err(FamilyError::StateDimension {
                parameter: self.parameter.clone(),
                index,
                value: self.grid[index],
                n: p.n_states(),
                expected: n0,
            });
        }
        let Interpolated {
            value: Weights {
                weights: w,
                interval,
            },
            mut warnings,
        } = self.weights(value, opts)?;
        if w.len() == 1 {
            return Ok(Interpolated {
                value: self.plants[w[0].0].clone(),
                warnings,
            });
        }
        if let Some(bw) = &self.basis_warnings[interval] {
            warnings.push(bw.clone());
        }
        let first = &self.plants[0];
        let blend = |get: &dyn Fn(&StateSpace) -> &Mat<f64>| {
            let m0 = get(first);
            let mut out = Mat::<f64>::zeros(m0.nrows(), m0.ncols());
            for &(k, wk) in &w {
                let mk = get(&self.plants[k]);
                for j in 0..out.ncols() {
                    for i in 0..out.nrows() {
                        out[(i, j)] += wk * mk[(i, j)];
                    }
                }
            }
            out
        };
        let sys = StateSpace::new(
            blend(&|s| s.a()),
            blend(&|s| s.b()),
            blend(&|s| s.c()),
            blend(&|s| s.d()),
            first.inputs().to_vec(),
            first.outputs().to_vec(),
        )
        .map_err(|e| FamilyError::Ss {
            parameter: self.parameter.clone(),
            location: format!("interpolated plant at {} = {value}", self.parameter),
            source: e,
        })?;
        Ok(Interpolated {
            value: sys,
            warnings,
        })
    }
}
