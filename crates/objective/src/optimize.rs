//! Derivative-free minimisers for tuning: bounded Nelder–Mead with restarts, seeded multi-start, and a
//! bracketing search (grid scan + Brent) for one parameter.
//!
//! All work on a closure `FnMut(&[f64]) -> f64` (or, through the `try_` variants, one returning
//! `Result<f64, E>`, whose first error stops the search and is returned with the point that caused it).
//! A NaN objective is treated as +∞ (the point is rejected, never chosen). Every search is
//! deterministic: the same closure, start, bounds, configuration and seed give the same evaluations in
//! the same order.
//!
//! **Bounds by reflection.** Nelder–Mead runs on unconstrained z, each coordinate measured in
//! units of its range, and x_i = l_i + (u_i − l_i) tri(z_i) with the triangle wave tri (1 at
//! z = 1, 0 at z = 0 and 2, period 2): a trial point beyond a bound is its mirror image inside, so
//! every trial lies in [l, u]. The map keeps a unit slope everywhere, so a start on a bound, or a
//! simplex near one, sees the objective's own slope and leaves the bound when the optimum is
//! inside; an optimum on a bound is a kink (a V in z) that the simplex closes on. (A smooth map such
//! as x = l + (u − l)(1 + sin z)/2 flattens the objective at every bound: there dx/dz = 0, a
//! simplex near a bound shrinks in x without the objective telling it to move, and the search
//! stops there although the optimum is inside.) The normalisation also puts every parameter on the
//! same scale.
//!
//! **The reported optimum is checked.** A local run that has converged is restarted from its best
//! point with a fresh simplex until two runs agree; then the point is compared with its 2n
//! neighbours x ± h e_i (h = 10⁻³ of each range, inside the box). A better neighbour restarts
//! the search from it, so a point that only looks stationary (a simplex collapsed near a bound or
//! on a ridge) is not reported. Multi-start ends with one such confirmed search from the best of its
//! runs.
//!
//! **Nelder–Mead** (the Lagarias et al. 1998 form of the steps; for n > 2 the dimension-adaptive
//! coefficients of Gao & Han 2012: reflection 1, expansion 1 + 2/n, contraction 0.75 − 1/(2n),
//! shrink 1 − 1/n; for n ≤ 2 the classic 1, 2, ½, ½). A local run stops when the simplex, measured in
//! x relative to each parameter's range, is smaller than `x_tolerance` (or, if `f_tolerance_abs` > 0,
//! when the spread of its values is at most that), or when it has collapsed in z. It is then
//! restarted from its best point with a fresh simplex (Nelder–Mead can stall on a non-stationary
//! point, a known failure that restarts cure); the search has converged when a restart moves the best
//! point by less than 10·`x_tolerance` (relative) or improves the value by less than
//! `f_tolerance_abs + f_tolerance_rel·|f|`.
//!
//! **Multi-start** runs Nelder–Mead from the given start and from `starts − 1` further points drawn
//! by Latin-hypercube sampling of the box with a seeded ChaCha8 generator; the best run wins.
//!
//! **One parameter**: an optional scan of a uniform (or logarithmic) grid over [l, u], so that a
//! multimodal objective is bracketed around its global minimum, then Brent's minimiser (golden
//! section with parabolic interpolation, Brent 1973 `localmin`) on the grid cell pair around the best
//! grid point.

use std::convert::Infallible;

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use thiserror::Error;

/// One parameter's bounds.
#[derive(Debug, Clone, PartialEq)]
pub struct Bound {
    /// Parameter name (`msa1.stiffness_n_m`), used in error messages.
    pub name: String,
    /// Lower bound (finite).
    pub lower: f64,
    /// Upper bound (finite, > lower).
    pub upper: f64,
}

impl Bound {
    /// A named bound.
    pub fn new(name: impl Into<String>, lower: f64, upper: f64) -> Self {
        Self {
            name: name.into(),
            lower,
            upper,
        }
    }
}

/// Validated bounds of all parameters: finite, lower < upper.
///
/// # Example
/// ```
/// use rotorvib_objective::optimize::{Bound, Bounds};
/// let b = Bounds::new(vec![Bound::new("k_n_m", 1e3, 1e5)]).unwrap();
/// assert_eq!(b.len(), 1);
/// assert!(Bounds::new(vec![Bound::new("k_n_m", 1e5, 1e3)]).is_err());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Bounds {
    bounds: Vec<Bound>,
}

impl Bounds {
    /// Validates the bounds.
    ///
    /// # Errors
    /// [`OptimizeError::NoParameters`] for an empty list; [`OptimizeError::InvalidBound`] naming the
    /// parameter whose bounds are not finite or not lower < upper.
    pub fn new(bounds: Vec<Bound>) -> Result<Self, OptimizeError> {
        if bounds.is_empty() {
            return Err(OptimizeError::NoParameters);
        }
        for b in &bounds {
            if !(b.lower.is_finite() && b.upper.is_finite() && b.lower < b.upper) {
                return Err(OptimizeError::InvalidBound {
                    name: b.name.clone(),
                    lower: b.lower,
                    upper: b.upper,
                });
            }
        }
        Ok(Self { bounds })
    }

    /// Number of parameters.
    pub fn len(&self) -> usize {
        self.bounds.len()
    }

    /// Always false (an empty set is rejected).
    pub fn is_empty(&self) -> bool {
        self.bounds.is_empty()
    }

    /// The bounds.
    pub fn as_slice(&self) -> &[Bound] {
        &self.bounds
    }

    fn check_point(&self, x: &[f64]) -> Result<(), OptimizeError> {
        if x.len() != self.len() {
            return Err(OptimizeError::DimensionMismatch {
                expected: self.len(),
                found: x.len(),
            });
        }
        for (b, &v) in self.bounds.iter().zip(x) {
            if !(v.is_finite() && v >= b.lower && v <= b.upper) {
                return Err(OptimizeError::StartOutsideBounds {
                    name: b.name.clone(),
                    value: v,
                    lower: b.lower,
                    upper: b.upper,
                });
            }
        }
        Ok(())
    }

    fn to_z(&self, x: &[f64], z: &mut [f64]) {
        for ((b, &xi), zi) in self.bounds.iter().zip(x).zip(z.iter_mut()) {
            *zi = ((xi - b.lower) / (b.upper - b.lower)).clamp(0.0, 1.0);
        }
    }

    fn to_x(&self, z: &[f64], x: &mut [f64]) {
        for ((b, &zi), xi) in self.bounds.iter().zip(z).zip(x.iter_mut()) {
            let v = b.lower + (b.upper - b.lower) * triangle(zi);
            // Rounding can leave v an ulp outside; the contract is x ∈ [l, u].
            *xi = v.clamp(b.lower, b.upper);
        }
    }
}

/// The triangle wave of period 2 with tri(0) = 0, tri(1) = 1: the mirror image in [0, 1].
fn triangle(z: f64) -> f64 {
    let r = z.rem_euclid(2.0);
    if r <= 1.0 { r } else { 2.0 - r }
}

/// Errors of the search set-up.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum OptimizeError {
    /// No parameters to optimise.
    #[error("no parameters to optimise")]
    NoParameters,
    /// A parameter's bounds are not finite or not ordered.
    #[error("bounds of parameter {name} must be finite with lower < upper, got [{lower}, {upper}]")]
    InvalidBound {
        /// Parameter name.
        name: String,
        /// Lower bound given.
        lower: f64,
        /// Upper bound given.
        upper: f64,
    },
    /// The start lies outside the bounds (or is not finite).
    #[error("start value {value} of parameter {name} is outside its bounds [{lower}, {upper}]")]
    StartOutsideBounds {
        /// Parameter name.
        name: String,
        /// Start value given.
        value: f64,
        /// Lower bound.
        lower: f64,
        /// Upper bound.
        upper: f64,
    },
    /// The start has the wrong number of entries.
    #[error("start has {found} entries, the bounds {expected}")]
    DimensionMismatch {
        /// Number of bounds.
        expected: usize,
        /// Entries in the start.
        found: usize,
    },
    /// A configuration value is out of its domain.
    #[error("configuration {name} = {value} is invalid: {reason}")]
    InvalidConfig {
        /// Field name.
        name: &'static str,
        /// Value given.
        value: f64,
        /// What is required.
        reason: &'static str,
    },
}

/// Errors of a search over a fallible objective.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum TryOptimizeError<E: std::error::Error + 'static> {
    /// The set-up is invalid.
    #[error(transparent)]
    Setup(#[from] OptimizeError),
    /// The objective failed; the search stopped there.
    #[error("objective failed at evaluation {evaluation} (x = {point:?}): {source}")]
    Objective {
        /// 1-based number of the failing evaluation.
        evaluation: usize,
        /// The point at which it failed.
        point: Vec<f64>,
        /// The objective's error.
        source: E,
    },
}

fn infallible<T>(r: Result<T, TryOptimizeError<Infallible>>) -> Result<T, OptimizeError> {
    r.map_err(|e| match e {
        TryOptimizeError::Setup(e) => e,
        TryOptimizeError::Objective { source, .. } => match source {},
    })
}

/// Settings of the bounded Nelder–Mead search. `Default` gives the values listed per field.
#[derive(Debug, Clone, PartialEq)]
pub struct NelderMeadConfig {
    /// Edge of the initial simplex as a fraction of each parameter's range; 0.1 by default.
    pub initial_step: f64,
    /// Simplex size for convergence, relative to each parameter's range (u − l); 1e-9 by default.
    pub x_tolerance: f64,
    /// Absolute value tolerance (objective units): a local run also stops when the spread of the
    /// simplex values is at most this, and a restart that improves less confirms convergence;
    /// 0 (unused) by default.
    pub f_tolerance_abs: f64,
    /// Relative improvement below which a restart confirms convergence; 1e-12 by default.
    pub f_tolerance_rel: f64,
    /// Evaluation budget of one search, restarts included; 20 000 by default.
    pub max_evaluations: usize,
    /// Restarts from the best point after a local run stops (the neighbour check's restarts
    /// included); 6 by default.
    pub max_restarts: usize,
}

impl Default for NelderMeadConfig {
    fn default() -> Self {
        Self {
            initial_step: 0.1,
            x_tolerance: 1e-9,
            f_tolerance_abs: 0.0,
            f_tolerance_rel: 1e-12,
            max_evaluations: 20_000,
            max_restarts: 6,
        }
    }
}

impl NelderMeadConfig {
    fn validate(&self) -> Result<(), OptimizeError> {
        let pos = |name, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(OptimizeError::InvalidConfig {
                    name,
                    value: v,
                    reason: "must be finite and positive",
                })
            }
        };
        let nonneg = |name, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(OptimizeError::InvalidConfig {
                    name,
                    value: v,
                    reason: "must be finite and non-negative",
                })
            }
        };
        pos("initial_step", self.initial_step)?;
        pos("x_tolerance", self.x_tolerance)?;
        nonneg("f_tolerance_abs", self.f_tolerance_abs)?;
        nonneg("f_tolerance_rel", self.f_tolerance_rel)?;
        if self.max_evaluations == 0 {
            return Err(OptimizeError::InvalidConfig {
                name: "max_evaluations",
                value: 0.0,
                reason: "must be at least 1",
            });
        }
        Ok(())
    }
}

/// The outcome of a multi-parameter search.
#[derive(Debug, Clone, PartialEq)]
pub struct OptimizationResult {
    /// The best point found (within the bounds).
    pub x: Vec<f64>,
    /// The objective there.
    pub value: f64,
    /// Objective evaluations used.
    pub evaluations: usize,
    /// True when the convergence test passed within the budget (see the module docs).
    pub converged: bool,
    /// Restarts performed.
    pub restarts: usize,
}

/// Wraps the objective: counts evaluations, maps NaN to +∞, keeps the first error.
struct Counted<F> {
    f: F,
    evaluations: usize,
    max: usize,
}

impl<F> Counted<F> {
    fn exhausted(&self) -> bool {
        self.evaluations >= self.max
    }
}

impl<F, E> Counted<F>
where
    F: FnMut(&[f64]) -> Result<f64, E>,
    E: std::error::Error + 'static,
{
    fn eval(&mut self, x: &[f64]) -> Result<f64, TryOptimizeError<E>> {
        self.evaluations += 1;
        match (self.f)(x) {
            Ok(v) if v.is_nan() => Ok(f64::INFINITY),
            Ok(v) => Ok(v),
            Err(source) => Err(TryOptimizeError::Objective {
                evaluation: self.evaluations,
                point: x.to_vec(),
                source,
            }),
        }
    }
}

/// Minimises `f` over the box `bounds` from `start` by bounded Nelder–Mead with restarts.
///
/// # Errors
/// [`OptimizeError`] for an invalid configuration or a start outside the bounds.
///
/// # Example
/// ```
/// use rotorvib_objective::optimize::{nelder_mead, Bound, Bounds, NelderMeadConfig};
/// let bounds = Bounds::new(vec![Bound::new("a", -5.0, 5.0), Bound::new("b", -5.0, 5.0)]).unwrap();
/// let r = nelder_mead(|x| (x[0] - 1.0).powi(2) + (x[1] + 2.0).powi(2), &[0.0, 0.0], &bounds, &NelderMeadConfig::default()).unwrap();
/// assert!(r.converged && (r.x[0] - 1.0).abs() < 1e-6 && (r.x[1] + 2.0).abs() < 1e-6);
/// ```
pub fn nelder_mead(
    mut f: impl FnMut(&[f64]) -> f64,
    start: &[f64],
    bounds: &Bounds,
    config: &NelderMeadConfig,
) -> Result<OptimizationResult, OptimizeError> {
    infallible(try_nelder_mead(
        |x| Ok::<f64, Infallible>(f(x)),
        start,
        bounds,
        config,
    ))
}

/// As [`nelder_mead`] for a fallible objective: the first error stops the search.
///
/// # Errors
/// [`TryOptimizeError::Setup`] for an invalid set-up; [`TryOptimizeError::Objective`] with the
/// objective's error and the failing point.
pub fn try_nelder_mead<E: std::error::Error + 'static>(
    f: impl FnMut(&[f64]) -> Result<f64, E>,
    start: &[f64],
    bounds: &Bounds,
    config: &NelderMeadConfig,
) -> Result<OptimizationResult, TryOptimizeError<E>> {
    config.validate()?;
    bounds.check_point(start)?;
    let mut counted = Counted {
        f,
        evaluations: 0,
        max: config.max_evaluations,
    };
    nelder_mead_counted(&mut counted, start, bounds, config)
}

fn nelder_mead_counted<F, E>(
    counted: &mut Counted<F>,
    start: &[f64],
    bounds: &Bounds,
    config: &NelderMeadConfig,
) -> Result<OptimizationResult, TryOptimizeError<E>>
where
    F: FnMut(&[f64]) -> Result<f64, E>,
    E: std::error::Error + 'static,
{
    let mut best_x = start.to_vec();
    let mut best_f = counted.eval(&best_x)?;
    let mut restarts = 0;
    let mut converged = false;
    let mut first = true;
    loop {
        let local = local_nelder_mead(counted, &best_x, best_f, bounds, config)?;
        let moved = best_x
            .iter()
            .zip(&local.x)
            .zip(bounds.as_slice())
            .map(|((a, b), bd)| (a - b).abs() / (bd.upper - bd.lower))
            .fold(0.0, f64::max);
        let improvement = best_f - local.value;
        let f_tol = config.f_tolerance_abs + config.f_tolerance_rel * local.value.abs();
        if local.value <= best_f {
            best_x.clone_from(&local.x);
            best_f = local.value;
        }
        if local.budget_exhausted {
            break;
        }
        // The first run has nothing to be compared with; afterwards a restart that neither moves the
        // point nor improves the value confirms the optimum. Without restarts, the local test decides.
        let confirmed = if first {
            config.max_restarts == 0
        } else {
            moved <= 10.0 * config.x_tolerance || improvement <= f_tol
        };
        if local.converged && confirmed {
            // Two runs agree: the point must also beat its neighbours, else search on from the
            // best neighbour.
            match better_neighbour(counted, &best_x, best_f, bounds, f_tol)? {
                Neighbour::None => {
                    converged = true;
                    break;
                }
                Neighbour::Exhausted => break,
                Neighbour::Better(x, f) => {
                    best_x = x;
                    best_f = f;
                    first = true;
                }
            }
        } else {
            first = false;
        }
        if restarts >= config.max_restarts {
            break;
        }
        restarts += 1;
    }
    Ok(OptimizationResult {
        x: best_x,
        value: best_f,
        evaluations: counted.evaluations,
        converged: converged && best_f.is_finite(),
        restarts,
    })
}

enum Neighbour {
    None,
    Exhausted,
    Better(Vec<f64>, f64),
}

/// Relative step of the neighbour check, as a fraction of each range.
const NEIGHBOUR_STEP: f64 = 1e-3;

/// The best of the 2n coordinate neighbours `x ± h e_i` inside the box, if it beats `fx` by more
/// than `f_tol`.
fn better_neighbour<F, E>(
    counted: &mut Counted<F>,
    x: &[f64],
    fx: f64,
    bounds: &Bounds,
    f_tol: f64,
) -> Result<Neighbour, TryOptimizeError<E>>
where
    F: FnMut(&[f64]) -> Result<f64, E>,
    E: std::error::Error + 'static,
{
    let mut best: Option<(Vec<f64>, f64)> = None;
    let mut trial = x.to_vec();
    for (i, b) in bounds.as_slice().iter().enumerate() {
        let h = NEIGHBOUR_STEP * (b.upper - b.lower);
        for v in [x[i] - h, x[i] + h] {
            if v < b.lower || v > b.upper {
                continue;
            }
            if counted.exhausted() {
                return Ok(Neighbour::Exhausted);
            }
            trial[i] = v;
            let f = counted.eval(&trial)?;
            if f < fx - f_tol && best.as_ref().is_none_or(|(_, fb)| f < *fb) {
                best = Some((trial.clone(), f));
            }
        }
        trial[i] = x[i];
    }
    Ok(match best {
        Some((x, f)) => Neighbour::Better(x, f),
        None => Neighbour::None,
    })
}

struct LocalResult {
    x: Vec<f64>,
    value: f64,
    converged: bool,
    budget_exhausted: bool,
}

/// One Nelder–Mead run in z from a start with known value.
fn local_nelder_mead<F, E>(
    counted: &mut Counted<F>,
    start: &[f64],
    f_start: f64,
    bounds: &Bounds,
    config: &NelderMeadConfig,
) -> Result<LocalResult, TryOptimizeError<E>>
where
    F: FnMut(&[f64]) -> Result<f64, E>,
    E: std::error::Error + 'static,
{
    let n = bounds.len();
    let nf = n as f64;
    let (alpha, gamma, rho, sigma) = if n > 2 {
        (1.0, 1.0 + 2.0 / nf, 0.75 - 0.5 / nf, 1.0 - 1.0 / nf)
    } else {
        (1.0, 2.0, 0.5, 0.5)
    };
    let ranges: Vec<f64> = bounds
        .as_slice()
        .iter()
        .map(|b| b.upper - b.lower)
        .collect();

    // Vertices in z, their images in x and their values.
    let mut z = vec![vec![0.0; n]; n + 1];
    let mut x = vec![vec![0.0; n]; n + 1];
    let mut fv = vec![0.0; n + 1];
    bounds.to_z(start, &mut z[0]);
    x[0].copy_from_slice(start);
    fv[0] = f_start;
    for i in 0..n {
        let mut zi = z[0].clone();
        // Step away from the nearer bound, into the box.
        zi[i] += if z[0][i] > 0.5 {
            -config.initial_step
        } else {
            config.initial_step
        };
        z[i + 1] = zi;
    }
    for v in 1..=n {
        if counted.exhausted() {
            return Ok(best_of(&x, &fv, false, true));
        }
        let (zv, xv) = (&z[v], &mut x[v]);
        bounds.to_x(zv, xv);
        fv[v] = counted.eval(&x[v])?;
    }

    let mut order: Vec<usize> = (0..=n).collect();
    let mut centroid = vec![0.0; n];
    let mut zr = vec![0.0; n];
    let mut xr = vec![0.0; n];
    let mut ze = vec![0.0; n];
    let mut xe = vec![0.0; n];
    let mut zc = vec![0.0; n];
    let mut xc = vec![0.0; n];
    loop {
        // A stable sort breaks ties by vertex slot, so the order (and the run) is deterministic.
        order.sort_by(|&a, &b| fv[a].total_cmp(&fv[b]));
        let (b, w, sw) = (order[0], order[n], order[n - 1]);
        // Convergence in x relative to the ranges, and the spread of values.
        let x_size = (0..=n)
            .map(|v| {
                (0..n)
                    .map(|i| (x[v][i] - x[b][i]).abs() / ranges[i])
                    .fold(0.0, f64::max)
            })
            .fold(0.0, f64::max);
        let spread = fv[w] - fv[b];
        // The size test alone decides (a relative value test never passes where the minimum is 0);
        // an explicit absolute value tolerance may stop earlier.
        if x_size <= config.x_tolerance
            || (config.f_tolerance_abs > 0.0 && spread <= config.f_tolerance_abs)
        {
            return Ok(best_of(&x, &fv, true, false));
        }
        let z_size = (0..=n)
            .map(|v| {
                (0..n)
                    .map(|i| (z[v][i] - z[b][i]).abs())
                    .fold(0.0, f64::max)
            })
            .fold(0.0, f64::max);
        if z_size <= 1e-14 * (1.0 + z[b].iter().fold(0.0f64, |m, v| m.max(v.abs()))) {
            // Collapsed without meeting the value criterion: let the caller restart.
            return Ok(best_of(&x, &fv, false, false));
        }
        if counted.exhausted() {
            return Ok(best_of(&x, &fv, false, true));
        }
        centroid.fill(0.0);
        for &v in &order[..n] {
            for i in 0..n {
                centroid[i] += z[v][i] / nf;
            }
        }
        for i in 0..n {
            zr[i] = centroid[i] + alpha * (centroid[i] - z[w][i]);
        }
        bounds.to_x(&zr, &mut xr);
        let fr = counted.eval(&xr)?;
        if fr < fv[b] {
            if counted.exhausted() {
                accept(&mut z[w], &mut x[w], &mut fv[w], &zr, &xr, fr);
                continue;
            }
            for i in 0..n {
                ze[i] = centroid[i] + gamma * (zr[i] - centroid[i]);
            }
            bounds.to_x(&ze, &mut xe);
            let fe = counted.eval(&xe)?;
            if fe < fr {
                accept(&mut z[w], &mut x[w], &mut fv[w], &ze, &xe, fe);
            } else {
                accept(&mut z[w], &mut x[w], &mut fv[w], &zr, &xr, fr);
            }
            continue;
        }
        if fr < fv[sw] {
            accept(&mut z[w], &mut x[w], &mut fv[w], &zr, &xr, fr);
            continue;
        }
        if counted.exhausted() {
            continue;
        }
        let outside = fr < fv[w];
        for i in 0..n {
            zc[i] = if outside {
                centroid[i] + rho * (zr[i] - centroid[i])
            } else {
                centroid[i] + rho * (z[w][i] - centroid[i])
            };
        }
        bounds.to_x(&zc, &mut xc);
        let fc = counted.eval(&xc)?;
        if (outside && fc <= fr) || (!outside && fc < fv[w]) {
            accept(&mut z[w], &mut x[w], &mut fv[w], &zc, &xc, fc);
            continue;
        }
        // Shrink towards the best vertex.
        for &v in &order[1..] {
            if counted.exhausted() {
                break;
            }
            for i in 0..n {
                z[v][i] = z[b][i] + sigma * (z[v][i] - z[b][i]);
            }
            let (zv, xv) = (&z[v], &mut x[v]);
            bounds.to_x(zv, xv);
            fv[v] = counted.eval(&x[v])?;
        }
    }
}

fn accept(z: &mut [f64], x: &mut [f64], f: &mut f64, zn: &[f64], xn: &[f64], fnew: f64) {
    z.copy_from_slice(zn);
    x.copy_from_slice(xn);
    *f = fnew;
}

fn best_of(x: &[Vec<f64>], f: &[f64], converged: bool, budget_exhausted: bool) -> LocalResult {
    let (b, _) = f
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .expect("a simplex has vertices");
    LocalResult {
        x: x[b].clone(),
        value: f[b],
        converged,
        budget_exhausted,
    }
}

/// Settings of a multi-start search.
#[derive(Debug, Clone, PartialEq)]
pub struct MultiStartConfig {
    /// Number of local searches, the given start included (≥ 1).
    pub starts: usize,
    /// Seed of the ChaCha8 generator that draws the other starts.
    pub seed: u64,
    /// Settings of each local search (its budget is per start).
    pub local: NelderMeadConfig,
}

/// The outcome of a multi-start search.
#[derive(Debug, Clone, PartialEq)]
pub struct MultiStartResult {
    /// The best result: the best local run (ties: the earliest start), confirmed by one more
    /// search from its point when there were several starts.
    pub best: OptimizationResult,
    /// Every local result, in start order (the given start first).
    pub runs: Vec<OptimizationResult>,
    /// The starts used, the given one first.
    pub starts: Vec<Vec<f64>>,
    /// Total evaluations over all starts and the confirming search.
    pub evaluations: usize,
    /// Evaluations of the confirming search from the best run (0 for a single start).
    pub confirmation_evaluations: usize,
}

/// The starts of a multi-start search: `start`, then `count − 1` Latin-hypercube points of the box
/// drawn with ChaCha8 seeded by `seed` (each parameter's range cut into count − 1 equal strata, one
/// point per stratum, strata paired across parameters by seeded shuffles).
///
/// # Errors
/// As [`nelder_mead`] for the start; [`OptimizeError::InvalidConfig`] for `count = 0`.
pub fn latin_hypercube_starts(
    start: &[f64],
    bounds: &Bounds,
    count: usize,
    seed: u64,
) -> Result<Vec<Vec<f64>>, OptimizeError> {
    if count == 0 {
        return Err(OptimizeError::InvalidConfig {
            name: "starts",
            value: 0.0,
            reason: "must be at least 1",
        });
    }
    bounds.check_point(start)?;
    let m = count - 1;
    let n = bounds.len();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut columns: Vec<Vec<f64>> = Vec::with_capacity(n);
    for b in bounds.as_slice() {
        let mut strata: Vec<usize> = (0..m).collect();
        strata.shuffle(&mut rng);
        let col = strata
            .into_iter()
            .map(|s| {
                let u: f64 = rng.random();
                b.lower + (b.upper - b.lower) * (s as f64 + u) / m as f64
            })
            .collect();
        columns.push(col);
    }
    let mut starts = vec![start.to_vec()];
    for k in 0..m {
        starts.push((0..n).map(|i| columns[i][k]).collect());
    }
    Ok(starts)
}

/// Minimises `f` by Nelder–Mead from the given start and from seeded Latin-hypercube starts.
///
/// # Errors
/// As [`nelder_mead`]; [`OptimizeError::InvalidConfig`] for `starts = 0`.
///
/// # Example
/// ```
/// use rotorvib_objective::optimize::{multi_start, Bound, Bounds, MultiStartConfig, NelderMeadConfig};
/// // A tilted double well: the start lies in the worse basin (near x = 2), the global minimum is near x = −2.
/// let f = |x: &[f64]| (x[0] * x[0] - 4.0).powi(2) + x[0];
/// let bounds = Bounds::new(vec![Bound::new("x", -3.0, 3.0)]).unwrap();
/// let cfg = MultiStartConfig { starts: 6, seed: 7, local: NelderMeadConfig::default() };
/// let r = multi_start(f, &[2.0], &bounds, &cfg).unwrap();
/// assert!(r.best.x[0] < -1.9 && r.runs[0].x[0] > 1.9);
/// ```
pub fn multi_start(
    mut f: impl FnMut(&[f64]) -> f64,
    start: &[f64],
    bounds: &Bounds,
    config: &MultiStartConfig,
) -> Result<MultiStartResult, OptimizeError> {
    infallible(try_multi_start(
        |x| Ok::<f64, Infallible>(f(x)),
        start,
        bounds,
        config,
    ))
}

/// As [`multi_start`] for a fallible objective.
///
/// # Errors
/// [`TryOptimizeError::Setup`] or the objective's first error.
pub fn try_multi_start<E: std::error::Error + 'static>(
    mut f: impl FnMut(&[f64]) -> Result<f64, E>,
    start: &[f64],
    bounds: &Bounds,
    config: &MultiStartConfig,
) -> Result<MultiStartResult, TryOptimizeError<E>> {
    config.local.validate()?;
    let starts = latin_hypercube_starts(start, bounds, config.starts, config.seed)?;
    let mut runs = Vec::with_capacity(starts.len());
    let mut evaluations = 0;
    for s in &starts {
        let mut counted = Counted {
            f: &mut f,
            evaluations: 0,
            max: config.local.max_evaluations,
        };
        let r =
            nelder_mead_counted(&mut counted, s, bounds, &config.local).map_err(|e| match e {
                TryOptimizeError::Objective {
                    evaluation,
                    point,
                    source,
                } => TryOptimizeError::Objective {
                    evaluation: evaluations + evaluation,
                    point,
                    source,
                },
                other => other,
            })?;
        evaluations += r.evaluations;
        runs.push(r);
    }
    let mut best = runs
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.value.total_cmp(&b.1.value).then(a.0.cmp(&b.0)))
        .map(|(_, r)| r.clone())
        .expect("at least one start");
    // One more confirmed search from the best run: it must agree with it (or improve on it).
    let mut confirmation_evaluations = 0;
    if best.value.is_finite() && config.starts > 1 {
        let mut counted = Counted {
            f: &mut f,
            evaluations: 0,
            max: config.local.max_evaluations,
        };
        let base = evaluations;
        let r =
            nelder_mead_counted(&mut counted, &best.x, bounds, &config.local).map_err(
                |e| match e {
                    TryOptimizeError::Objective {
                        evaluation,
                        point,
                        source,
                    } => TryOptimizeError::Objective {
                        evaluation: base + evaluation,
                        point,
                        source,
                    },
                    other => other,
                },
            )?;
        evaluations += r.evaluations;
        confirmation_evaluations = r.evaluations;
        if r.value <= best.value {
            best = OptimizationResult {
                evaluations: best.evaluations + r.evaluations,
                restarts: best.restarts + r.restarts + 1,
                ..r
            };
        }
    }
    Ok(MultiStartResult {
        best,
        runs,
        starts,
        evaluations,
        confirmation_evaluations,
    })
}

/// Spacing of the coarse scan of [`minimize_scalar`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GridSpacing {
    /// x_k = l + (u − l)·k/(N − 1).
    Linear,
    /// x_k = l·(u/l)^(k/(N − 1)), for 0 < l (stiffnesses, masses spanning decades).
    Logarithmic,
}

/// Settings of the one-parameter search.
#[derive(Debug, Clone, PartialEq)]
pub struct ScalarConfig {
    /// Points of the coarse scan over [l, u], ends included: 0 for none (Brent on the whole
    /// interval, which finds a local minimum only), otherwise ≥ 3.
    pub grid_points: usize,
    /// Spacing of the scan.
    pub spacing: GridSpacing,
    /// Brent's tolerance, relative to u − l (≥ √ε·|x| is added, as Brent prescribes).
    pub x_tolerance: f64,
    /// Evaluation budget, the scan included.
    pub max_evaluations: usize,
}

/// The outcome of the one-parameter search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScalarResult {
    /// The best point evaluated.
    pub x: f64,
    /// The objective there.
    pub value: f64,
    /// Evaluations used.
    pub evaluations: usize,
    /// True when Brent's termination test passed within the budget.
    pub converged: bool,
}

/// Minimises `f` on [lower, upper]: optional grid scan, then Brent's method on the two grid cells
/// around the best grid point. The result is the best point evaluated.
///
/// # Errors
/// [`OptimizeError::InvalidBound`] for a bad interval (or lower ≤ 0 with logarithmic spacing);
/// [`OptimizeError::InvalidConfig`] for `grid_points` 1 or 2, a non-positive tolerance or a budget
/// smaller than the scan + 1.
///
/// # Example
/// ```
/// use rotorvib_objective::optimize::{minimize_scalar, GridSpacing, ScalarConfig};
/// // cos has minima at π and 3π on [0, 12]; 3π is lower because of the tilt.
/// let cfg = ScalarConfig { grid_points: 25, spacing: GridSpacing::Linear, x_tolerance: 1e-10, max_evaluations: 200 };
/// let r = minimize_scalar(|x| x.cos() - 0.01 * x, 0.0, 12.0, &cfg).unwrap();
/// assert!((r.x - (3.0 * std::f64::consts::PI + (-0.01f64).asin().abs())).abs() < 1e-6);
/// ```
pub fn minimize_scalar(
    mut f: impl FnMut(f64) -> f64,
    lower: f64,
    upper: f64,
    config: &ScalarConfig,
) -> Result<ScalarResult, OptimizeError> {
    infallible(try_minimize_scalar(
        |x| Ok::<f64, Infallible>(f(x)),
        lower,
        upper,
        config,
    ))
}

/// As [`minimize_scalar`] for a fallible objective.
///
/// # Errors
/// [`TryOptimizeError::Setup`] or the objective's first error.
pub fn try_minimize_scalar<E: std::error::Error + 'static>(
    mut f: impl FnMut(f64) -> Result<f64, E>,
    lower: f64,
    upper: f64,
    config: &ScalarConfig,
) -> Result<ScalarResult, TryOptimizeError<E>> {
    let name = "x".to_string();
    if !(lower.is_finite() && upper.is_finite() && lower < upper) {
        return Err(OptimizeError::InvalidBound { name, lower, upper }.into());
    }
    if config.spacing == GridSpacing::Logarithmic && lower <= 0.0 {
        return Err(OptimizeError::InvalidBound { name, lower, upper }.into());
    }
    if config.grid_points == 1 || config.grid_points == 2 {
        return Err(OptimizeError::InvalidConfig {
            name: "grid_points",
            value: config.grid_points as f64,
            reason: "must be 0 (no scan) or at least 3",
        }
        .into());
    }
    if !(config.x_tolerance.is_finite() && config.x_tolerance > 0.0) {
        return Err(OptimizeError::InvalidConfig {
            name: "x_tolerance",
            value: config.x_tolerance,
            reason: "must be finite and positive",
        }
        .into());
    }
    if config.max_evaluations < config.grid_points + 1 {
        return Err(OptimizeError::InvalidConfig {
            name: "max_evaluations",
            value: config.max_evaluations as f64,
            reason: "must exceed the number of grid points",
        }
        .into());
    }
    let mut counted = Counted {
        f: |x: &[f64]| f(x[0]),
        evaluations: 0,
        max: config.max_evaluations,
    };
    let mut best = (f64::NAN, f64::INFINITY);
    let eval =
        |c: &mut Counted<_>, x: f64, best: &mut (f64, f64)| -> Result<f64, TryOptimizeError<E>> {
            let v = c.eval(&[x])?;
            if v < best.1 || best.0.is_nan() {
                *best = (x, v);
            }
            Ok(v)
        };

    let (a, b) = if config.grid_points >= 3 {
        let m = config.grid_points;
        let grid: Vec<f64> = (0..m)
            .map(|k| {
                let t = k as f64 / (m - 1) as f64;
                let v = match config.spacing {
                    GridSpacing::Linear => lower + (upper - lower) * t,
                    GridSpacing::Logarithmic => lower * (upper / lower).powf(t),
                };
                v.clamp(lower, upper)
            })
            .collect();
        let mut best_k = 0;
        let mut best_v = f64::INFINITY;
        for (k, &x) in grid.iter().enumerate() {
            let v = eval(&mut counted, x, &mut best)?;
            if v < best_v {
                best_v = v;
                best_k = k;
            }
        }
        (
            grid[best_k.saturating_sub(1)],
            grid[(best_k + 1).min(m - 1)],
        )
    } else {
        (lower, upper)
    };

    // Brent (1973) localmin on [a, b].
    let golden = 0.5 * (3.0 - 5f64.sqrt());
    let eps = f64::EPSILON.sqrt();
    let tol = config.x_tolerance * (upper - lower);
    let (mut a, mut b) = (a, b);
    let mut x = a + golden * (b - a);
    let (mut w, mut v) = (x, x);
    let mut fx = eval(&mut counted, x, &mut best)?;
    let (mut fw, mut fv) = (fx, fx);
    let mut d = 0.0f64;
    let mut e = 0.0f64;
    let mut converged = false;
    loop {
        let xm = 0.5 * (a + b);
        let tol1 = eps * x.abs() + tol / 3.0;
        let tol2 = 2.0 * tol1;
        if (x - xm).abs() <= tol2 - 0.5 * (b - a) {
            converged = true;
            break;
        }
        if counted.exhausted() {
            break;
        }
        let mut golden_step = true;
        if e.abs() > tol1 {
            let r = (x - w) * (fx - fv);
            let mut q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            } else {
                q = -q;
            }
            let e_old = e;
            if p.abs() < (0.5 * q * e_old).abs() && p > q * (a - x) && p < q * (b - x) {
                e = d;
                d = p / q;
                let u = x + d;
                if (u - a) < tol2 || (b - u) < tol2 {
                    d = if xm >= x { tol1 } else { -tol1 };
                }
                golden_step = false;
            }
        }
        if golden_step {
            e = if x >= xm { a - x } else { b - x };
            d = golden * e;
        }
        let u = if d.abs() >= tol1 {
            x + d
        } else if d > 0.0 {
            x + tol1
        } else {
            x - tol1
        };
        let fu = eval(&mut counted, u, &mut best)?;
        if fu <= fx {
            if u >= x {
                a = x;
            } else {
                b = x;
            }
            v = w;
            fv = fw;
            w = x;
            fw = fx;
            x = u;
            fx = fu;
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if fu <= fw || w == x {
                v = w;
                fv = fw;
                w = u;
                fw = fu;
            } else if fu <= fv || v == x || v == w {
                v = u;
                fv = fu;
            }
        }
    }
    Ok(ScalarResult {
        x: best.0,
        value: best.1,
        evaluations: counted.evaluations,
        converged: converged && best.1.is_finite(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rosenbrock(x: &[f64]) -> f64 {
        100.0 * (x[1] - x[0] * x[0]).powi(2) + (1.0 - x[0]).powi(2)
    }

    #[test]
    fn rosenbrock_2d() {
        let bounds =
            Bounds::new(vec![Bound::new("x", -2.0, 2.0), Bound::new("y", -1.0, 3.0)]).unwrap();
        let r = nelder_mead(
            rosenbrock,
            &[-1.2, 1.0],
            &bounds,
            &NelderMeadConfig::default(),
        )
        .unwrap();
        assert!(r.converged, "{r:?}");
        assert!(
            (r.x[0] - 1.0).abs() < 1e-6 && (r.x[1] - 1.0).abs() < 1e-6,
            "{r:?}"
        );
        assert!(r.value < 1e-12, "{r:?}");
    }

    #[test]
    fn quadratic_4d_with_optimum_on_bounds() {
        // Unconstrained minimum at c = (2, −3, 0.5, 10); the box cuts parameters 0, 1 and 3,
        // so the constrained optimum of this separable quadratic is the clamp of c.
        let c = [2.0, -3.0, 0.5, 10.0];
        let s = [1.0, 4.0, 0.25, 1e-2];
        let f = |x: &[f64]| (0..4).map(|i| s[i] * (x[i] - c[i]).powi(2)).sum::<f64>();
        let bounds = Bounds::new(vec![
            Bound::new("a", -1.0, 1.0),
            Bound::new("b", -2.0, 2.0),
            Bound::new("c", 0.0, 1.0),
            Bound::new("d", 0.0, 5.0),
        ])
        .unwrap();
        let r = nelder_mead(
            f,
            &[0.0, 0.0, 0.9, 1.0],
            &bounds,
            &NelderMeadConfig::default(),
        )
        .unwrap();
        let expected = [1.0, -2.0, 0.5, 5.0];
        assert!(r.converged, "{r:?}");
        for i in 0..4 {
            assert!(
                (r.x[i] - expected[i]).abs()
                    < 1e-6 * (bounds.as_slice()[i].upper - bounds.as_slice()[i].lower),
                "{r:?}"
            );
            assert!(r.x[i] >= bounds.as_slice()[i].lower && r.x[i] <= bounds.as_slice()[i].upper);
        }
        let f_opt = f(&expected);
        assert!(
            (r.value - f_opt).abs() < 1e-9 * f_opt,
            "{} vs {f_opt}",
            r.value
        );
    }

    #[test]
    fn deterministic_for_a_seed() {
        let bounds =
            Bounds::new(vec![Bound::new("x", -2.0, 2.0), Bound::new("y", -1.0, 3.0)]).unwrap();
        let cfg = MultiStartConfig {
            starts: 5,
            seed: 42,
            local: NelderMeadConfig::default(),
        };
        let a = multi_start(rosenbrock, &[0.0, 0.0], &bounds, &cfg).unwrap();
        let b = multi_start(rosenbrock, &[0.0, 0.0], &bounds, &cfg).unwrap();
        assert_eq!(a, b);
        let c = multi_start(
            rosenbrock,
            &[0.0, 0.0],
            &bounds,
            &MultiStartConfig {
                seed: 43,
                ..cfg.clone()
            },
        )
        .unwrap();
        assert_ne!(a.starts, c.starts);
        assert_eq!(a.starts[0], vec![0.0, 0.0]);
        assert_eq!(
            a.evaluations,
            a.runs.iter().map(|r| r.evaluations).sum::<usize>() + a.confirmation_evaluations
        );
    }

    #[test]
    fn latin_hypercube_has_one_point_per_stratum() {
        let bounds =
            Bounds::new(vec![Bound::new("x", 0.0, 10.0), Bound::new("y", -1.0, 1.0)]).unwrap();
        let s = latin_hypercube_starts(&[5.0, 0.0], &bounds, 11, 3).unwrap();
        assert_eq!(s.len(), 11);
        for (i, b) in bounds.as_slice().iter().enumerate() {
            let mut strata: Vec<usize> = s[1..]
                .iter()
                .map(|p| ((p[i] - b.lower) / (b.upper - b.lower) * 10.0) as usize)
                .collect();
            strata.sort();
            assert_eq!(strata, (0..10).collect::<Vec<_>>());
        }
    }

    #[test]
    fn multi_start_escapes_a_local_minimum() {
        // Rastrigin-like in 2-D: many local minima, the global one at the origin.
        let f = |x: &[f64]| {
            20.0 + x
                .iter()
                .map(|v| v * v - 10.0 * (2.0 * std::f64::consts::PI * v).cos())
                .sum::<f64>()
        };
        let bounds =
            Bounds::new(vec![Bound::new("x", -2.5, 2.5), Bound::new("y", -2.5, 2.5)]).unwrap();
        let single = nelder_mead(f, &[2.0, -2.0], &bounds, &NelderMeadConfig::default()).unwrap();
        assert!(
            single.value > 1.0,
            "the test needs a start outside the global basin: {single:?}"
        );
        let cfg = MultiStartConfig {
            starts: 40,
            seed: 1,
            local: NelderMeadConfig::default(),
        };
        let r = multi_start(f, &[2.0, -2.0], &bounds, &cfg).unwrap();
        assert!(r.best.value < 1e-10, "{:?}", r.best);
    }

    #[test]
    fn start_errors_are_typed() {
        let bounds = Bounds::new(vec![Bound::new("k_n_m", 1.0, 2.0)]).unwrap();
        let e = nelder_mead(|x| x[0], &[3.0], &bounds, &NelderMeadConfig::default()).unwrap_err();
        assert!(e.to_string().contains("k_n_m"), "{e}");
        assert!(matches!(
            nelder_mead(|x| x[0], &[1.0, 1.0], &bounds, &NelderMeadConfig::default()),
            Err(OptimizeError::DimensionMismatch { .. })
        ));
        assert!(Bounds::new(vec![Bound::new("m", 0.0, f64::INFINITY)]).is_err());
    }

    #[derive(Debug, Error)]
    #[error("singular loop")]
    struct Singular;

    #[test]
    fn objective_error_stops_the_search() {
        let bounds = Bounds::new(vec![Bound::new("x", -1.0, 1.0)]).unwrap();
        let mut calls = 0;
        let e = try_nelder_mead(
            |x: &[f64]| {
                calls += 1;
                if calls == 5 {
                    Err(Singular)
                } else {
                    Ok(x[0] * x[0])
                }
            },
            &[0.5],
            &bounds,
            &NelderMeadConfig::default(),
        )
        .unwrap_err();
        assert!(
            matches!(e, TryOptimizeError::Objective { evaluation: 5, .. }),
            "{e}"
        );
    }

    #[test]
    fn without_restarts_the_local_test_decides() {
        let bounds =
            Bounds::new(vec![Bound::new("x", -2.0, 2.0), Bound::new("y", -1.0, 3.0)]).unwrap();
        let cfg = NelderMeadConfig {
            max_restarts: 0,
            ..NelderMeadConfig::default()
        };
        let r = nelder_mead(
            |x| (x[0] - 0.5).powi(2) + 3.0 * (x[1] - 0.25).powi(2),
            &[-1.0, 2.0],
            &bounds,
            &cfg,
        )
        .unwrap();
        assert!(r.converged && r.restarts == 0, "{r:?}");
        assert!(
            (r.x[0] - 0.5).abs() < 1e-7 && (r.x[1] - 0.25).abs() < 1e-7,
            "{r:?}"
        );
    }

    #[test]
    fn budget_exhaustion_is_reported() {
        let bounds =
            Bounds::new(vec![Bound::new("x", -2.0, 2.0), Bound::new("y", -1.0, 3.0)]).unwrap();
        let cfg = NelderMeadConfig {
            max_evaluations: 30,
            ..NelderMeadConfig::default()
        };
        let r = nelder_mead(rosenbrock, &[-1.2, 1.0], &bounds, &cfg).unwrap();
        assert!(!r.converged);
        assert!(r.evaluations <= 30);
    }

    #[test]
    fn scalar_finds_global_minimum_of_multimodal_function() {
        // f has local minima near x = 1, 3, 5, 7, 9 (|sin(πx/2)|-like wells); the global one is at 7.3.
        let f = |x: f64| {
            -(-(x - 7.3).powi(2) / 0.02).exp() - 0.5 * (std::f64::consts::PI * x).cos().powi(2)
        };
        let cfg = ScalarConfig {
            grid_points: 201,
            spacing: GridSpacing::Linear,
            x_tolerance: 1e-12,
            max_evaluations: 400,
        };
        let r = minimize_scalar(f, 0.0, 10.0, &cfg).unwrap();
        assert!(r.converged);
        // Independent check: the best of a 10⁶-point grid.
        let (mut bx, mut bf) = (0.0, f64::INFINITY);
        for i in 0..=1_000_000 {
            let x = 10.0 * i as f64 / 1e6;
            if f(x) < bf {
                bf = f(x);
                bx = x;
            }
        }
        assert!((r.x - bx).abs() < 2e-5, "{} vs {bx}", r.x);
        assert!(r.value <= bf + 1e-12);
        // Without the scan, Brent alone stops in a local minimum.
        let local = minimize_scalar(
            f,
            0.0,
            10.0,
            &ScalarConfig {
                grid_points: 0,
                ..cfg.clone()
            },
        )
        .unwrap();
        assert!(local.value > bf + 1e-3, "{local:?}");
    }

    #[test]
    fn scalar_minimum_on_a_bound_and_log_grid() {
        let cfg = ScalarConfig {
            grid_points: 11,
            spacing: GridSpacing::Logarithmic,
            x_tolerance: 1e-12,
            max_evaluations: 200,
        };
        let r = minimize_scalar(|x| x, 1e2, 1e6, &cfg).unwrap();
        assert_eq!(r.x, 1e2);
        // Minimum of (ln x − ln 3e4)² at 3e4.
        let r = minimize_scalar(|x: f64| (x.ln() - 3e4f64.ln()).powi(2), 1e2, 1e6, &cfg).unwrap();
        assert!((r.x / 3e4 - 1.0).abs() < 1e-6, "{r:?}");
        assert!(minimize_scalar(|x| x, 0.0, 1.0, &cfg).is_err());
    }
}
