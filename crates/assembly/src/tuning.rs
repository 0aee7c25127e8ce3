//! Device tuning on cached plant blocks: J(g) at one frequency, over a frequency band, or over a
//! rotor-speed band, minimised over chosen device parameters g within bounds.
//!
//! **Why cached blocks.** The nominal plant is never rebuilt. Its four loop blocks
//! `G_zw, G_zu, G_yw, G_yu` (outputs `[z performance; y device terminals]`, inputs
//! `[w loads; u device forces]`) are evaluated once at every frequency an objective needs
//! ([`PlantBlocks::evaluate`]) and `G_zw w`, `G_yw w` once per load case. One evaluation of the
//! objective then only rebuilds the device matrix and solves the small loop (DESIGN.md):
//!
//! ```text
//! K_tot(ω; g)[u_a, y_b] += K_d(ω; g)[a, b]           (each device d scattered by its terminals)
//! (I + G_yu K_tot) y = G_yw w                          (ny × ny complex LU, partial pivoting)
//! z = G_zw w − G_zu (K_tot y)
//! J(ω) = Σ_c w_c z_cᴴ W z_c + gᵀ R g                  (PerformanceIndex::evaluate_flat)
//! ```
//!
//! with `y` in terminal **displacement** (the device convention `f_A = K y`; the plant receives
//! `f = f_H − f_A`). A plant whose terminal outputs are velocities or accelerations is converted
//! exactly, row by row, by `(jω)^k` ([`scale_terminal_rows`]).
//!
//! **Baseline.** J₀ is the same index with every [`Role::Treatment`] removed (`K = 0` for them)
//! and every [`Role::Fixture`] (occupants, cushions) kept in the loop; it carries no parameter
//! cost. Band objectives reduce the per-sample values by [`band_value`] (worst case or
//! trapezoidal mean): `J = band(J(ω_k))`, `J₀ = band(J₀(ω_k))`, `PI = (J/J₀ − 1)·100 %`.
//!
//! **Robust over rotor speed.** For Ω ∈ [Ω₀(1 − δ), Ω₀(1 + δ)] the load frequency `N_b Ω` moves
//! with Ω; each sample is evaluated at its own `ω_k = N_b Ω_k`, and a device with a parameter
//! `rotor_speed_rad_s` (the isotropic mast absorber's rotating damping) is given `Ω_k` there. The
//! load phasors are held fixed over the band (scale them per case if the loads grow with Ω²).
//!
//! **Search coordinates.** A [`VariableScale::Logarithmic`] variable (stiffnesses, masses that
//! span decades) is searched in `s = ln x` with bounds `[ln l, ln u]`, so a simplex step is a
//! relative change and a grid is geometric; a linear one (damping that may reach 0, lever
//! ratios) in `x` itself. One variable: grid scan plus Brent's method; several: bounded
//! Nelder–Mead from the start and from seeded Latin-hypercube starts. An evaluation that fails
//! (an ill-posed loop `I + G_yu K` at some ω, a device with an undamped internal resonance exactly
//! at ω) counts as +∞; the search goes on and the report says how many failed.
//!
//! **When not to use it.** Periodic devices (the anisotropic mast absorber) couple ω to ω ± 2nΩ
//! and are not a `K(ω)`: they need the harmonic closure of `rotorvib-devices`. Closed-loop
//! stability is not checked here: the tuned devices stay available ([`TuningProblem::devices`])
//! for the stability analysis from their realizations.

use faer::{Mat, c64};
use rotorvib_devices::{Device, DeviceError, Role};
use rotorvib_objective::optimize::{
    Bound, Bounds, GridSpacing, MultiStartConfig, OptimizeError, ScalarConfig, minimize_scalar,
    multi_start,
};
use rotorvib_objective::{
    BandStatistic, FrequencyWeighting, ObjectiveError, ParameterWeights, PerformanceIndex,
    SensorWeights, band_value, pi_percent,
};
use rotorvib_ss::{
    FrequencyResponse, ILL_POSED_RCOND, LoopBlocks, Parallelism, Quantity, SsError, StateSpace,
};
use thiserror::Error;

/// Name of the device parameter that follows the rotor speed of a sample.
pub const ROTOR_SPEED_PARAMETER: &str = "rotor_speed_rad_s";

/// Errors of the tuning engine. Messages name the device, parameter, case or frequency at fault.
#[derive(Debug, Error)]
pub enum TuningError {
    /// The plant could not be evaluated (a frequency on a pole, an unknown channel, a quantity
    /// that is not a motion).
    #[error("plant: {0}")]
    Plant(#[from] SsError),
    /// A device failed to evaluate or to accept a parameter.
    #[error("device {device} '{name}': {source}")]
    Device {
        /// Index of the device in the problem.
        device: usize,
        /// Its name.
        name: String,
        /// What the device reported.
        source: DeviceError,
    },
    /// The performance index could not be formed.
    #[error("objective: {0}")]
    Objective(#[from] ObjectiveError),
    /// The search could not be set up.
    #[error("search: {0}")]
    Optimize(#[from] OptimizeError),
    /// The loop `I + G_yu K` is numerically singular at ω.
    #[error("the device loop is ill-posed at {omega_rad_s} rad/s (pivot ratio {pivot_ratio:e})")]
    IllPosedLoop {
        /// The frequency, rad/s.
        omega_rad_s: f64,
        /// Smallest LU pivot over the largest entry of `I + G_yu K`.
        pivot_ratio: f64,
    },
    /// A terminal refers to a plant row or column that does not exist, or the tie lists do not
    /// match the device's terminals.
    #[error("device {device} '{name}': {reason}")]
    BadTie {
        /// Index of the device.
        device: usize,
        /// Its name.
        name: String,
        /// What is wrong.
        reason: String,
    },
    /// A tuning variable is invalid (unknown device, parameter not tunable, bounds outside the
    /// physical range, a logarithmic variable with a non-positive bound).
    #[error("tuning variable '{variable}': {reason}")]
    BadVariable {
        /// `device_name.parameter`.
        variable: String,
        /// What is wrong.
        reason: String,
    },
    /// A value given to the engine is out of its domain.
    #[error("{name} = {value} is invalid: {reason}")]
    InvalidValue {
        /// What the value is.
        name: String,
        /// The value.
        value: f64,
        /// What is required.
        reason: &'static str,
    },
    /// Shapes do not fit (a load vector, a block, the weights).
    #[error("{0}")]
    Shape(String),
    /// A sample frequency of the objective has no cached plant blocks.
    #[error(
        "no cached plant blocks at {omega_rad_s} rad/s (evaluate the plant at the objective's frequencies)"
    )]
    MissingFrequency {
        /// The frequency, rad/s.
        omega_rad_s: f64,
    },
    /// The baseline (fixtures only) loop failed at a sample: J₀ is undefined.
    #[error("baseline (fixtures only) at {omega_rad_s} rad/s: {reason}")]
    Baseline {
        /// The frequency, rad/s.
        omega_rad_s: f64,
        /// Why.
        reason: String,
    },
    /// Every evaluation of the search failed.
    #[error("every one of the {evaluations} evaluations failed; last failure: {last}")]
    NoFeasiblePoint {
        /// Evaluations tried.
        evaluations: usize,
        /// The last failure.
        last: String,
    },
}

/// Which plant channels play which part in the loop (indices into the plant's outputs and
/// inputs). `y_outputs[i]` and `u_inputs[j]` are the rows and columns devices tie to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LoopPartition {
    /// Performance outputs z.
    pub z_outputs: Vec<usize>,
    /// Device-terminal outputs y (any motion quantity; converted to displacement).
    pub y_outputs: Vec<usize>,
    /// Exogenous load inputs w.
    pub w_inputs: Vec<usize>,
    /// Device force inputs u.
    pub u_inputs: Vec<usize>,
}

impl LoopPartition {
    /// The partition from channel names.
    ///
    /// # Errors
    /// [`TuningError::Plant`] naming an unknown channel.
    pub fn by_name(
        sys: &StateSpace,
        z_outputs: &[&str],
        y_outputs: &[&str],
        w_inputs: &[&str],
        u_inputs: &[&str],
    ) -> Result<Self, TuningError> {
        Ok(LoopPartition {
            z_outputs: sys.output_indices(z_outputs)?,
            y_outputs: sys.output_indices(y_outputs)?,
            w_inputs: sys.input_indices(w_inputs)?,
            u_inputs: sys.input_indices(u_inputs)?,
        })
    }
}

/// Multiplies row `i` of `G_yw` and `G_yu` by `factors[i]`: converts terminal outputs to
/// displacement, e.g. `1/(jω)²` for an acceleration row (see `Quantity::conversion_factor`).
///
/// # Errors
/// [`TuningError::Shape`] if `factors` has not one entry per terminal row.
///
/// ```
/// use faer::{Mat, c64};
/// use rotorvib_assembly::tuning::scale_terminal_rows;
/// use rotorvib_ss::LoopBlocks;
/// let one = |r, c| Mat::<c64>::from_fn(r, c, |_, _| c64::new(1.0, 0.0));
/// let mut b = LoopBlocks { gzw: one(1, 1), gzu: one(1, 1), gyw: one(1, 1), gyu: one(1, 1) };
/// scale_terminal_rows(&mut b, &[c64::new(-0.25, 0.0)]).unwrap(); // acceleration → displacement at ω = 2
/// assert_eq!(b.gyu[(0, 0)], c64::new(-0.25, 0.0));
/// ```
pub fn scale_terminal_rows(blocks: &mut LoopBlocks, factors: &[c64]) -> Result<(), TuningError> {
    let ny = blocks.gyu.nrows();
    if factors.len() != ny || blocks.gyw.nrows() != ny {
        return Err(TuningError::Shape(format!(
            "terminal conversion: {} factors for {ny} terminal rows",
            factors.len()
        )));
    }
    for (i, &f) in factors.iter().enumerate() {
        for j in 0..blocks.gyw.ncols() {
            blocks.gyw[(i, j)] *= f;
        }
        for j in 0..blocks.gyu.ncols() {
            blocks.gyu[(i, j)] *= f;
        }
    }
    Ok(())
}

/// The loop blocks of the nominal plant at a set of frequencies, terminal rows in displacement.
#[derive(Debug, Clone)]
pub struct PlantBlocks {
    omegas_rad_s: Vec<f64>,
    blocks: Vec<LoopBlocks>,
}

impl PlantBlocks {
    /// Evaluates the plant once at `omegas_rad_s` on `[z; y] × [w; u]` (the prepared `frf` is
    /// restricted, sharing its preparation) and converts the terminal rows from the channel's
    /// quantity to displacement at each ω.
    ///
    /// # Errors
    /// [`TuningError::Plant`] for a frequency on a pole, an index out of range or a terminal
    /// output that is not a translational or rotational motion; [`TuningError::Shape`] if `frf`
    /// and `sys` disagree in size.
    pub fn evaluate(
        sys: &StateSpace,
        frf: &FrequencyResponse,
        partition: &LoopPartition,
        omegas_rad_s: &[f64],
        par: Parallelism,
    ) -> Result<Self, TuningError> {
        if frf.n_outputs() != sys.n_outputs() || frf.n_inputs() != sys.n_inputs() {
            return Err(TuningError::Shape(format!(
                "frequency response is {}x{}, the plant {}x{}",
                frf.n_outputs(),
                frf.n_inputs(),
                sys.n_outputs(),
                sys.n_inputs()
            )));
        }
        let outputs: Vec<usize> = partition
            .z_outputs
            .iter()
            .chain(&partition.y_outputs)
            .copied()
            .collect();
        let inputs: Vec<usize> = partition
            .w_inputs
            .iter()
            .chain(&partition.u_inputs)
            .copied()
            .collect();
        let sub = frf.restrict(&outputs, &inputs)?;
        let grid = sub.sweep(omegas_rad_s, par)?;
        let quantities: Vec<Quantity> = partition
            .y_outputs
            .iter()
            .map(|&i| sys.outputs()[i].quantity)
            .collect();
        let (nz, nw) = (partition.z_outputs.len(), partition.w_inputs.len());
        let mut blocks = Vec::with_capacity(omegas_rad_s.len());
        let mut factors = vec![c64::new(0.0, 0.0); quantities.len()];
        for (k, &w) in omegas_rad_s.iter().enumerate() {
            let mut b = LoopBlocks::split(grid.at(k).as_ref(), nz, nw);
            for (f, q) in factors.iter_mut().zip(&quantities) {
                *f = q.conversion_factor(Quantity::Displacement, w)?;
            }
            scale_terminal_rows(&mut b, &factors)?;
            blocks.push(b);
        }
        Ok(PlantBlocks {
            omegas_rad_s: omegas_rad_s.to_vec(),
            blocks,
        })
    }

    /// Blocks computed elsewhere (terminal rows already in displacement), one per frequency.
    ///
    /// # Errors
    /// [`TuningError::Shape`] for a count mismatch or blocks of inconsistent shapes;
    /// [`TuningError::InvalidValue`] for a non-finite frequency.
    pub fn from_blocks(
        omegas_rad_s: Vec<f64>,
        blocks: Vec<LoopBlocks>,
    ) -> Result<Self, TuningError> {
        if omegas_rad_s.len() != blocks.len() || blocks.is_empty() {
            return Err(TuningError::Shape(format!(
                "{} frequencies for {} loop blocks (at least one each)",
                omegas_rad_s.len(),
                blocks.len()
            )));
        }
        if let Some(&w) = omegas_rad_s.iter().find(|w| !w.is_finite()) {
            return Err(TuningError::InvalidValue {
                name: "plant block frequency (rad/s)".into(),
                value: w,
                reason: "must be finite",
            });
        }
        let b0 = &blocks[0];
        let (nz, nw, ny, nu) = (
            b0.gzw.nrows(),
            b0.gzw.ncols(),
            b0.gyu.nrows(),
            b0.gyu.ncols(),
        );
        for (k, b) in blocks.iter().enumerate() {
            let ok = b.gzw.nrows() == nz
                && b.gzw.ncols() == nw
                && b.gzu.nrows() == nz
                && b.gzu.ncols() == nu
                && b.gyw.nrows() == ny
                && b.gyw.ncols() == nw
                && b.gyu.nrows() == ny
                && b.gyu.ncols() == nu;
            if !ok {
                return Err(TuningError::Shape(format!(
                    "loop blocks at frequency {k} do not match nz = {nz}, nw = {nw}, ny = {ny}, nu = {nu}"
                )));
            }
        }
        Ok(PlantBlocks {
            omegas_rad_s,
            blocks,
        })
    }

    /// The frequencies, rad/s.
    pub fn omegas_rad_s(&self) -> &[f64] {
        &self.omegas_rad_s
    }

    /// The blocks, one per frequency.
    pub fn blocks(&self) -> &[LoopBlocks] {
        &self.blocks
    }

    fn find(&self, omega_rad_s: f64) -> Option<usize> {
        self.omegas_rad_s
            .iter()
            .position(|&w| (w - omega_rad_s).abs() <= 1e-12 * omega_rad_s.abs().max(1.0))
    }
}

/// One sample of an objective: where it sits on the band axis, its frequency and (for a
/// rotor-speed band) its rotor speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SamplePoint {
    /// Abscissa of the band statistic: ω (rad/s) for a frequency band, Ω (rad/s) for a
    /// rotor-speed band.
    pub abscissa: f64,
    /// The load frequency ω, rad/s.
    pub omega_rad_s: f64,
    /// The rotor speed Ω of the sample, rad/s, where the objective fixes one.
    pub rotor_speed_rad_s: Option<f64>,
}

/// A rotor-speed band: Ω ∈ [Ω₀(1 − δ), Ω₀(1 + δ)], load at `harmonic·Ω`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotorSpeedBand {
    /// Nominal rotor speed Ω₀, rad/s (> 0).
    pub nominal_rad_s: f64,
    /// Relative half-width δ (0 < δ < 1; 0.05 typical).
    pub relative_halfwidth: f64,
    /// Harmonic order of the load, the blade count N_b for N_b/rev (> 0).
    pub harmonic: f64,
    /// Number of equally spaced rotor speeds, ends included (≥ 2).
    pub samples: usize,
    /// Worst case or mean over the band.
    pub statistic: BandStatistic,
}

/// What is minimised.
#[derive(Debug, Clone, PartialEq)]
pub enum TuningObjective {
    /// J at one frequency (the paper's J at N_b/rev), rad/s.
    SingleFrequency {
        /// The load frequency, rad/s.
        omega_rad_s: f64,
    },
    /// The worst case or mean of J over frequencies (strictly increasing, rad/s).
    Band {
        /// The frequencies, rad/s.
        omegas_rad_s: Vec<f64>,
        /// Worst case or trapezoidal mean.
        statistic: BandStatistic,
    },
    /// The worst case or mean of J over a rotor-speed band.
    RotorSpeed(RotorSpeedBand),
    /// The worst case or mean of J at one frequency over the values of a plant parameter: the
    /// [`PlantBlocks`] hold one plant's blocks per value, in the order of `values`.
    Parameter {
        /// The parameter values (strictly increasing: the abscissae of the mean).
        values: Vec<f64>,
        /// The load frequency, rad/s.
        omega_rad_s: f64,
        /// Worst case or trapezoidal mean.
        statistic: BandStatistic,
    },
}

impl TuningObjective {
    /// The samples of the objective.
    ///
    /// # Errors
    /// [`TuningError::InvalidValue`] for a non-finite or non-positive frequency or rotor speed,
    /// δ ∉ (0, 1), fewer than two rotor-speed samples, an empty band, or band frequencies that
    /// do not increase strictly.
    ///
    /// ```
    /// use rotorvib_assembly::tuning::{RotorSpeedBand, TuningObjective};
    /// use rotorvib_objective::BandStatistic;
    /// let o = TuningObjective::RotorSpeed(RotorSpeedBand {
    ///     nominal_rad_s: 10.0, relative_halfwidth: 0.05, harmonic: 5.0, samples: 3,
    ///     statistic: BandStatistic::WorstCase,
    /// });
    /// let s = o.samples().unwrap();
    /// assert!((s[0].omega_rad_s - 47.5).abs() < 1e-12 && (s[2].omega_rad_s - 52.5).abs() < 1e-12);
    /// ```
    pub fn samples(&self) -> Result<Vec<SamplePoint>, TuningError> {
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(TuningError::InvalidValue {
                    name: name.into(),
                    value: v,
                    reason: "must be finite and positive",
                })
            }
        };
        match self {
            TuningObjective::SingleFrequency { omega_rad_s } => {
                positive("objective frequency (rad/s)", *omega_rad_s)?;
                Ok(vec![SamplePoint {
                    abscissa: *omega_rad_s,
                    omega_rad_s: *omega_rad_s,
                    rotor_speed_rad_s: None,
                }])
            }
            TuningObjective::Band { omegas_rad_s, .. } => {
                if omegas_rad_s.is_empty() {
                    return Err(TuningError::InvalidValue {
                        name: "band frequencies".into(),
                        value: 0.0,
                        reason: "at least one frequency is needed",
                    });
                }
                for (k, &w) in omegas_rad_s.iter().enumerate() {
                    positive(&format!("band frequency {k} (rad/s)"), w)?;
                    if k > 0 && w <= omegas_rad_s[k - 1] {
                        return Err(TuningError::InvalidValue {
                            name: format!("band frequency {k} (rad/s)"),
                            value: w,
                            reason: "band frequencies must increase strictly",
                        });
                    }
                }
                Ok(omegas_rad_s
                    .iter()
                    .map(|&w| SamplePoint {
                        abscissa: w,
                        omega_rad_s: w,
                        rotor_speed_rad_s: None,
                    })
                    .collect())
            }
            TuningObjective::Parameter {
                values,
                omega_rad_s,
                ..
            } => {
                positive("load frequency (rad/s)", *omega_rad_s)?;
                if values.len() < 2
                    || values.iter().any(|v| !v.is_finite())
                    || values.windows(2).any(|w| w[0] >= w[1])
                {
                    return Err(TuningError::InvalidValue {
                        name: "parameter values".into(),
                        value: values.len() as f64,
                        reason: "at least two, finite and strictly increasing",
                    });
                }
                Ok(values
                    .iter()
                    .map(|&v| SamplePoint {
                        abscissa: v,
                        omega_rad_s: *omega_rad_s,
                        rotor_speed_rad_s: None,
                    })
                    .collect())
            }
            TuningObjective::RotorSpeed(b) => {
                positive("nominal rotor speed (rad/s)", b.nominal_rad_s)?;
                positive("load harmonic order", b.harmonic)?;
                if !(b.relative_halfwidth > 0.0 && b.relative_halfwidth < 1.0) {
                    return Err(TuningError::InvalidValue {
                        name: "rotor-speed band half-width".into(),
                        value: b.relative_halfwidth,
                        reason: "must lie in (0, 1)",
                    });
                }
                if b.samples < 2 {
                    return Err(TuningError::InvalidValue {
                        name: "rotor-speed samples".into(),
                        value: b.samples as f64,
                        reason: "at least the two ends of the band are needed",
                    });
                }
                let lo = b.nominal_rad_s * (1.0 - b.relative_halfwidth);
                let hi = b.nominal_rad_s * (1.0 + b.relative_halfwidth);
                Ok((0..b.samples)
                    .map(|k| {
                        let om = lo + (hi - lo) * k as f64 / (b.samples - 1) as f64;
                        SamplePoint {
                            abscissa: om,
                            omega_rad_s: b.harmonic * om,
                            rotor_speed_rad_s: Some(om),
                        }
                    })
                    .collect())
            }
        }
    }

    /// The load frequencies the plant must be evaluated at, rad/s.
    ///
    /// # Errors
    /// As [`TuningObjective::samples`].
    pub fn omegas_rad_s(&self) -> Result<Vec<f64>, TuningError> {
        Ok(self.samples()?.iter().map(|s| s.omega_rad_s).collect())
    }

    fn statistic(&self) -> BandStatistic {
        match self {
            TuningObjective::SingleFrequency { .. } => BandStatistic::WorstCase,
            TuningObjective::Band { statistic, .. } => *statistic,
            TuningObjective::RotorSpeed(b) => b.statistic,
            TuningObjective::Parameter { statistic, .. } => *statistic,
        }
    }
}

/// One load case: the load phasors w (peak, SI: N or N m, in the order of the w inputs) and
/// its weight in J.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadCase {
    /// Name, for messages.
    pub name: String,
    /// Weight w_c ≥ 0.
    pub weight: f64,
    /// Load phasors, one per w input.
    pub load: Vec<c64>,
}

/// A device attached to the plant: terminal `a` moves with terminal row `terminal_rows[a]` (an
/// index into y) and pushes on force column `force_columns[a]` (an index into u).
#[derive(Debug)]
pub struct AttachedDevice {
    /// Name, for messages and reports (`msa1`).
    pub name: String,
    /// The device.
    pub device: Box<dyn Device>,
    /// y row of each terminal, in the device's terminal order.
    pub terminal_rows: Vec<usize>,
    /// u column of each terminal, in the device's terminal order.
    pub force_columns: Vec<usize>,
}

/// How a variable is searched.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VariableScale {
    /// In x itself (damping that may reach 0, lever ratios).
    Linear,
    /// In ln x (stiffnesses and masses spanning decades); bounds must be positive.
    Logarithmic,
}

/// A device parameter to tune.
#[derive(Debug, Clone, PartialEq)]
pub struct TuningVariable {
    /// Index of the device in the problem.
    pub device: usize,
    /// The device's parameter name (`spring_stiffness_n_per_m`).
    pub parameter: String,
    /// Lower bound, SI (inside the parameter's physical bounds).
    pub lower: f64,
    /// Upper bound, SI.
    pub upper: f64,
    /// Start value, SI; `None` takes the device's current value (e.g. a preset built by its
    /// tuning formula, `Msa::tuned`).
    pub start: Option<f64>,
    /// Search coordinate.
    pub scale: VariableScale,
}

/// Everything a [`TuningProblem`] is built from.
#[derive(Debug)]
pub struct TuningSetup {
    /// Cached plant blocks at (at least) the objective's frequencies.
    pub plant: PlantBlocks,
    /// The objective.
    pub objective: TuningObjective,
    /// Load cases (at least one with positive weight).
    pub cases: Vec<LoadCase>,
    /// Devices, treatments and fixtures.
    pub devices: Vec<AttachedDevice>,
    /// W over the z outputs.
    pub sensor_weights: SensorWeights,
    /// Per-sensor frequency weightings hᵢ (ISO 2631-1): each sample's W is `Hᴴ W H` at its own
    /// ω ([`SensorWeights::iso_weighted`]); empty for none.
    pub sensor_filters: Vec<Option<FrequencyWeighting>>,
    /// R over the tuning variables (in their SI units), `ParameterWeights::zero(n)` for none.
    pub parameter_weights: ParameterWeights,
    /// The tuning variables (may be empty for evaluation only).
    pub variables: Vec<TuningVariable>,
}

/// One evaluation of the objective.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evaluation {
    /// J (band statistic of the per-sample values), dimensionless.
    pub j: f64,
    /// J₀ (same statistic, fixtures only, no parameter cost).
    pub j0: f64,
    /// PI = (J/J₀ − 1)·100 %.
    pub pi_percent: f64,
}

/// Settings of a tuning search.
#[derive(Debug, Clone, PartialEq)]
pub struct TuningConfig {
    /// Several variables: multi-start Nelder–Mead (starts, seed, local settings).
    pub multi_start: MultiStartConfig,
    /// One variable: grid scan + Brent. For a logarithmic variable the grid is uniform in ln x
    /// (the `spacing` field applies to linear variables only).
    pub scalar: ScalarConfig,
}

/// One tuned parameter in a report.
#[derive(Debug, Clone, PartialEq)]
pub struct TunedParameter {
    /// Device index.
    pub device: usize,
    /// Device name.
    pub device_name: String,
    /// Parameter name.
    pub name: String,
    /// SI unit.
    pub unit: &'static str,
    /// Optimum, SI.
    pub value: f64,
    /// Start value, SI.
    pub start: f64,
    /// Bounds, SI.
    pub lower: f64,
    /// Bounds, SI.
    pub upper: f64,
}

/// Which search ran.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SearchMethod {
    /// Grid scan + Brent (one variable).
    ScalarBrent,
    /// Multi-start bounded Nelder–Mead with this many starts.
    NelderMead {
        /// Number of starts.
        starts: usize,
    },
}

/// The outcome of [`TuningProblem::tune`].
#[derive(Debug, Clone, PartialEq)]
pub struct TuningReport {
    /// The optimum, one entry per variable.
    pub parameters: Vec<TunedParameter>,
    /// J at the optimum.
    pub j: f64,
    /// J₀.
    pub j0: f64,
    /// PI at the optimum, %.
    pub pi_percent: f64,
    /// J at the start.
    pub j_start: f64,
    /// Mass of the treatments at the optimum, kg (fixtures not counted).
    pub added_mass_kg: f64,
    /// Objective evaluations of the search.
    pub evaluations: usize,
    /// Evaluations that failed (ill-posed loop or singular device) and counted as +∞.
    pub failed_evaluations: usize,
    /// The last failure, if any.
    pub last_failure: Option<String>,
    /// Whether the search's convergence test passed.
    pub converged: bool,
    /// The search used.
    pub method: SearchMethod,
}

/// Per-frequency data of a sample, laid out for the hot loop (column-major, flat).
#[derive(Debug, Clone)]
struct Sample {
    point: SamplePoint,
    /// G_yu, ny × nu.
    gyu: Vec<c64>,
    /// G_zu, nz × nu.
    gzu: Vec<c64>,
    /// G_yw w_c, ny × cases.
    gyw_w: Vec<c64>,
    /// G_zw w_c, nz × cases.
    gzw_w: Vec<c64>,
    index: Option<PerformanceIndex>,
}

#[derive(Debug, Clone)]
struct ResolvedVariable {
    device: usize,
    parameter: String,
    unit: &'static str,
    lower: f64,
    upper: f64,
    start: f64,
    scale: VariableScale,
}

impl ResolvedVariable {
    fn to_search(&self, x: f64) -> f64 {
        match self.scale {
            VariableScale::Linear => x,
            VariableScale::Logarithmic => x.ln(),
        }
    }
    fn to_physical(&self, s: f64) -> f64 {
        let x = match self.scale {
            VariableScale::Linear => s,
            VariableScale::Logarithmic => s.exp(),
        };
        x.clamp(self.lower, self.upper)
    }
}

#[derive(Debug, Clone)]
struct Scratch {
    kd: Vec<Mat<c64>>,
    lhs: Vec<c64>,
    piv: Vec<usize>,
    y: Vec<c64>,
    ku: Vec<c64>,
    z: Vec<c64>,
    sample_j: Vec<f64>,
    x: Vec<f64>,
}

/// A tuning problem: cached plant blocks, load cases, devices, weights and variables.
///
/// ```
/// use faer::{mat, c64};
/// use rotorvib_assembly::tuning::*;
/// use rotorvib_devices::{SpringProps, TerminalAxis, Tma, TmaConfig};
/// use rotorvib_objective::{ParameterWeights, SensorWeights, optimize::*};
/// use rotorvib_ss::{Channel, FrequencyResponse, FrfOptions, Parallelism, Quantity, StateSpace};
/// // 1-DOF primary m = 1 kg, k = 1 N/m, c = 0.02 N s/m; load and absorber on the same mass.
/// let sys = StateSpace::new(
///     mat![[0.0, 1.0], [-1.0, -0.02]], mat![[0.0, 0.0], [1.0, 1.0]],
///     mat![[1.0, 0.0], [1.0, 0.0]], mat![[0.0, 0.0], [0.0, 0.0]],
///     vec![Channel::new("w", Quantity::Force), Channel::new("u", Quantity::Force)],
///     vec![Channel::new("z", Quantity::Displacement), Channel::new("y", Quantity::Displacement)],
/// ).unwrap();
/// let frf = FrequencyResponse::prepare(&sys, &FrfOptions::auto()).unwrap();
/// let part = LoopPartition::by_name(&sys, &["z"], &["y"], &["w"], &["u"]).unwrap();
/// let objective = TuningObjective::SingleFrequency { omega_rad_s: 2.0 };
/// let plant = PlantBlocks::evaluate(&sys, &frf, &part, &objective.omegas_rad_s().unwrap(), Parallelism::Sequential).unwrap();
/// let tma = Tma::new(TmaConfig { mass_kg: 0.1, spring: SpringProps::elastic(0.3), axis: TerminalAxis::Z }).unwrap();
/// let mut p = TuningProblem::new(TuningSetup {
///     plant, objective,
///     cases: vec![LoadCase { name: "hub".into(), weight: 1.0, load: vec![c64::new(1.0, 0.0)] }],
///     devices: vec![AttachedDevice { name: "tma".into(), device: Box::new(tma), terminal_rows: vec![0], force_columns: vec![0] }],
///     sensor_weights: SensorWeights::diagonal(&[1.0]).unwrap(),
///     sensor_filters: Vec::new(),
///     parameter_weights: ParameterWeights::zero(1),
///     variables: vec![TuningVariable { device: 0, parameter: "stiffness_n_per_m".into(), lower: 0.1, upper: 1.0,
///                                      start: None, scale: VariableScale::Logarithmic }],
/// }).unwrap();
/// let cfg = TuningConfig {
///     multi_start: MultiStartConfig { starts: 1, seed: 1, local: NelderMeadConfig::default() },
///     scalar: ScalarConfig { grid_points: 21, spacing: GridSpacing::Linear, x_tolerance: 1e-12, max_evaluations: 500 },
/// };
/// let r = p.tune(&cfg).unwrap();
/// // The undamped absorber blocks the mass at ω = √(k_a/m_a): k_a = 0.1·2² = 0.4 N/m.
/// assert!((r.parameters[0].value - 0.4).abs() < 1e-6 && r.pi_percent < -99.999);
/// ```
#[derive(Debug)]
pub struct TuningProblem {
    samples: Vec<Sample>,
    statistic: BandStatistic,
    abscissae: Vec<f64>,
    devices: Vec<AttachedDevice>,
    /// Original rotor speed of each device that has the parameter.
    rotor_speed: Vec<Option<f64>>,
    variables: Vec<ResolvedVariable>,
    ny: usize,
    nu: usize,
    nz: usize,
    n_cases: usize,
    j0: f64,
    scratch: Scratch,
}

impl TuningProblem {
    /// Validates the setup, precomputes `G_yw w`, `G_zw w` per case and sample, and J₀ with the
    /// fixtures in the loop.
    ///
    /// # Errors
    /// [`TuningError::MissingFrequency`] if a sample frequency has no cached blocks;
    /// [`TuningError::Shape`] for load vectors or weights of the wrong size;
    /// [`TuningError::BadTie`] for terminal ties out of range or of the wrong count;
    /// [`TuningError::BadVariable`] for an unknown device or parameter, a parameter that is not
    /// tunable, bounds outside its physical range or a start outside the bounds;
    /// [`TuningError::Baseline`] if the fixtures' loop fails at a sample;
    /// [`TuningError::Objective`] if J₀ is zero or a weight is invalid.
    pub fn new(setup: TuningSetup) -> Result<Self, TuningError> {
        let TuningSetup {
            plant,
            objective,
            cases,
            mut devices,
            sensor_weights,
            sensor_filters,
            parameter_weights,
            variables,
        } = setup;
        let points = objective.samples()?;
        let b0 = &plant.blocks[0];
        let (nz, nw, ny, nu) = (
            b0.gzw.nrows(),
            b0.gzw.ncols(),
            b0.gyu.nrows(),
            b0.gyu.ncols(),
        );
        if cases.is_empty() {
            return Err(TuningError::Shape("no load case given".into()));
        }
        for c in &cases {
            if c.load.len() != nw {
                return Err(TuningError::Shape(format!(
                    "load case '{}' has {} load phasors, the plant {nw} load inputs",
                    c.name,
                    c.load.len()
                )));
            }
        }
        if sensor_weights.len() != nz {
            return Err(TuningError::Shape(format!(
                "sensor weights cover {} outputs, the plant has {nz} performance outputs",
                sensor_weights.len()
            )));
        }
        if !sensor_filters.is_empty() && sensor_filters.len() != nz {
            return Err(TuningError::Shape(format!(
                "sensor frequency weightings cover {} outputs, the plant has {nz} performance outputs",
                sensor_filters.len()
            )));
        }
        if parameter_weights.len() != variables.len() {
            return Err(TuningError::Shape(format!(
                "parameter weights cover {} parameters, {} tuning variables are given",
                parameter_weights.len(),
                variables.len()
            )));
        }
        for (d, dev) in devices.iter().enumerate() {
            let nt = dev.device.terminals().len();
            let bad = |reason: String| TuningError::BadTie {
                device: d,
                name: dev.name.clone(),
                reason,
            };
            if dev.terminal_rows.len() != nt || dev.force_columns.len() != nt {
                return Err(bad(format!(
                    "{nt} terminals, but {} terminal rows and {} force columns are tied",
                    dev.terminal_rows.len(),
                    dev.force_columns.len()
                )));
            }
            if let Some(&r) = dev.terminal_rows.iter().find(|&&r| r >= ny) {
                return Err(bad(format!(
                    "terminal row {r} does not exist (the plant has {ny} terminal outputs)"
                )));
            }
            if let Some(&c) = dev.force_columns.iter().find(|&&c| c >= nu) {
                return Err(bad(format!(
                    "force column {c} does not exist (the plant has {nu} device force inputs)"
                )));
            }
        }
        let mut resolved = Vec::with_capacity(variables.len());
        for v in &variables {
            resolved.push(resolve_variable(v, &devices)?);
        }
        for v in &resolved {
            set_param(&mut devices, v.device, &v.parameter, v.start)?;
        }
        let rotor_speed = devices
            .iter()
            .map(|d| {
                d.device
                    .parameters()
                    .iter()
                    .find(|p| p.name == ROTOR_SPEED_PARAMETER)
                    .map(|p| p.value)
            })
            .collect();
        let n_cases = cases.len();
        let mut samples = Vec::with_capacity(points.len());
        let per_sample = matches!(objective, TuningObjective::Parameter { .. });
        if per_sample && plant.blocks.len() != points.len() {
            return Err(TuningError::Shape(format!(
                "{} parameter values for {} plant blocks",
                points.len(),
                plant.blocks.len()
            )));
        }
        for (ks, p) in points.iter().enumerate() {
            let k = if per_sample {
                ks
            } else {
                plant
                    .find(p.omega_rad_s)
                    .ok_or(TuningError::MissingFrequency {
                        omega_rad_s: p.omega_rad_s,
                    })?
            };
            let b = &plant.blocks[k];
            let flat = |m: &Mat<c64>| {
                let mut v = Vec::with_capacity(m.nrows() * m.ncols());
                for j in 0..m.ncols() {
                    for i in 0..m.nrows() {
                        v.push(m[(i, j)]);
                    }
                }
                v
            };
            let times_load = |m: &Mat<c64>| {
                let mut v = vec![c64::new(0.0, 0.0); m.nrows() * n_cases];
                for (c, case) in cases.iter().enumerate() {
                    for i in 0..m.nrows() {
                        v[c * m.nrows() + i] =
                            (0..m.ncols()).map(|j| m[(i, j)] * case.load[j]).sum();
                    }
                }
                v
            };
            samples.push(Sample {
                point: *p,
                gyu: flat(&b.gyu),
                gzu: flat(&b.gzu),
                gyw_w: times_load(&b.gyw),
                gzw_w: times_load(&b.gzw),
                index: None,
            });
        }
        let scratch = Scratch {
            kd: devices
                .iter()
                .map(|d| {
                    let n = d.device.terminals().len();
                    Mat::zeros(n, n)
                })
                .collect(),
            lhs: vec![c64::new(0.0, 0.0); ny * ny],
            piv: vec![0; ny],
            y: vec![c64::new(0.0, 0.0); ny * n_cases],
            ku: vec![c64::new(0.0, 0.0); nu],
            z: vec![c64::new(0.0, 0.0); nz * n_cases],
            sample_j: vec![0.0; points.len()],
            x: resolved.iter().map(|v| v.start).collect(),
        };
        let mut problem = TuningProblem {
            abscissae: points.iter().map(|p| p.abscissa).collect(),
            statistic: objective.statistic(),
            samples,
            devices,
            rotor_speed,
            variables: resolved,
            ny,
            nu,
            nz,
            n_cases,
            j0: 0.0,
            scratch,
        };
        // J₀: fixtures in the loop, treatments removed, no parameter cost.
        let weights: Vec<f64> = cases.iter().map(|c| c.weight).collect();
        let mut j0_samples = Vec::with_capacity(problem.samples.len());
        for k in 0..problem.samples.len() {
            let omega = problem.samples[k].point.omega_rad_s;
            problem
                .close_sample(k, false)
                .map_err(|e| TuningError::Baseline {
                    omega_rad_s: omega,
                    reason: e.to_string(),
                })?;
            let w_k = if sensor_filters.is_empty() {
                sensor_weights.clone()
            } else {
                sensor_weights.iso_weighted(&sensor_filters, omega)?
            };
            let index = PerformanceIndex::new_flat(
                w_k,
                parameter_weights.clone(),
                &weights,
                &problem.scratch.z,
            )?;
            j0_samples.push(index.j0());
            problem.samples[k].index = Some(index);
        }
        problem.restore_rotor_speed();
        problem.j0 = band_value(problem.statistic, &problem.abscissae, &j0_samples)?;
        Ok(problem)
    }

    /// J₀ of the problem (fixtures only).
    pub fn j0(&self) -> f64 {
        self.j0
    }

    /// The devices, with the parameters of the last evaluation (the optimum after
    /// [`TuningProblem::tune`]): for the closed-loop stability analysis.
    pub fn devices(&self) -> &[AttachedDevice] {
        &self.devices
    }

    /// Gives the devices back.
    pub fn into_devices(self) -> Vec<AttachedDevice> {
        self.devices
    }

    /// Per-sample J of the last evaluation, in sample order.
    pub fn sample_values(&self) -> &[f64] {
        &self.scratch.sample_j
    }

    /// The samples of the objective.
    pub fn sample_points(&self) -> Vec<SamplePoint> {
        self.samples.iter().map(|s| s.point).collect()
    }

    /// The start values of the variables, SI.
    pub fn start(&self) -> Vec<f64> {
        self.variables.iter().map(|v| v.start).collect()
    }

    /// Mass of the treatments, kg, with the current parameters.
    pub fn added_mass_kg(&self) -> f64 {
        self.devices
            .iter()
            .filter(|d| d.device.role() == Role::Treatment)
            .map(|d| d.device.added_mass_kg())
            .sum()
    }

    /// Evaluates J, J₀ and PI with the variables set to `x` (SI, one per variable).
    /// Allocation-free after construction.
    ///
    /// # Errors
    /// [`TuningError::Shape`] for a wrong-length `x`; [`TuningError::BadVariable`] for a value
    /// outside a variable's bounds; [`TuningError::Device`] when a device rejects a value or is
    /// singular at a sample frequency; [`TuningError::IllPosedLoop`].
    pub fn evaluate(&mut self, x: &[f64]) -> Result<Evaluation, TuningError> {
        if x.len() != self.variables.len() {
            return Err(TuningError::Shape(format!(
                "{} values for {} tuning variables",
                x.len(),
                self.variables.len()
            )));
        }
        for (v, &xi) in self.variables.iter().zip(x) {
            if !(xi.is_finite() && xi >= v.lower && xi <= v.upper) {
                return Err(TuningError::BadVariable {
                    variable: format!("{}.{}", self.devices[v.device].name, v.parameter),
                    reason: format!("value {xi} lies outside [{}, {}]", v.lower, v.upper),
                });
            }
        }
        self.scratch.x.copy_from_slice(x);
        self.evaluate_current()
    }

    /// As [`TuningProblem::evaluate`] with every treatment removed (fixtures kept) and no
    /// parameter cost: equals J₀, PI = 0.
    ///
    /// # Errors
    /// As [`TuningProblem::evaluate`].
    pub fn evaluate_without_treatments(&mut self) -> Result<Evaluation, TuningError> {
        let zeros = vec![0.0; self.variables.len()];
        for k in 0..self.samples.len() {
            let r = self.close_sample(k, false);
            if let Err(e) = r {
                self.restore_rotor_speed();
                return Err(e);
            }
            let index = self.samples[k].index.as_ref().expect("built in new");
            self.scratch.sample_j[k] = index.evaluate_flat(&self.scratch.z, &zeros)?.sensor_part;
        }
        self.restore_rotor_speed();
        let j = band_value(self.statistic, &self.abscissae, &self.scratch.sample_j)?;
        Ok(Evaluation {
            j,
            j0: self.j0,
            pi_percent: pi_percent(j, self.j0),
        })
    }

    /// Closed-loop performance outputs z (nz per case, case after case) at sample `k` with the
    /// current parameters (treatments included).
    ///
    /// # Errors
    /// As [`TuningProblem::evaluate`]; [`TuningError::Shape`] for `k` out of range.
    pub fn closed_response(&mut self, k: usize) -> Result<Vec<c64>, TuningError> {
        if k >= self.samples.len() {
            return Err(TuningError::Shape(format!(
                "sample {k} does not exist ({} samples)",
                self.samples.len()
            )));
        }
        let r = self.close_sample(k, true);
        self.restore_rotor_speed();
        r?;
        Ok(self.scratch.z.clone())
    }

    fn evaluate_current(&mut self) -> Result<Evaluation, TuningError> {
        for i in 0..self.variables.len() {
            let (d, xi) = (self.variables[i].device, self.scratch.x[i]);
            let name = std::mem::take(&mut self.variables[i].parameter);
            let r = set_param(&mut self.devices, d, &name, xi);
            self.variables[i].parameter = name;
            r?;
        }
        let mut result = Ok(());
        for k in 0..self.samples.len() {
            if let Err(e) = self.close_sample(k, true) {
                result = Err(e);
                break;
            }
            let index = self.samples[k].index.as_ref().expect("built in new");
            self.scratch.sample_j[k] = index.evaluate_flat(&self.scratch.z, &self.scratch.x)?.j;
        }
        self.restore_rotor_speed();
        result?;
        let j = band_value(self.statistic, &self.abscissae, &self.scratch.sample_j)?;
        Ok(Evaluation {
            j,
            j0: self.j0,
            pi_percent: pi_percent(j, self.j0),
        })
    }

    fn restore_rotor_speed(&mut self) {
        if self
            .samples
            .iter()
            .all(|s| s.point.rotor_speed_rad_s.is_none())
        {
            return;
        }
        for (d, om) in self.rotor_speed.iter().enumerate() {
            if let Some(om) = om {
                // The value was accepted by the device when it was built.
                let _ = self.devices[d]
                    .device
                    .set_parameter(ROTOR_SPEED_PARAMETER, *om);
            }
        }
    }

    /// Closes the loop at sample `k` for every case, writing z into the scratch.
    fn close_sample(&mut self, k: usize, treatments: bool) -> Result<(), TuningError> {
        let (ny, nu, nz, nc) = (self.ny, self.nu, self.nz, self.n_cases);
        let s = &self.samples[k];
        let omega = s.point.omega_rad_s;
        let sc = &mut self.scratch;
        // lhs = I + G_yu K, column-major ny × ny.
        sc.lhs.iter_mut().for_each(|v| *v = c64::new(0.0, 0.0));
        for i in 0..ny {
            sc.lhs[i * ny + i] = c64::new(1.0, 0.0);
        }
        let mut any = false;
        for (d, dev) in self.devices.iter_mut().enumerate() {
            if !treatments && dev.device.role() == Role::Treatment {
                continue;
            }
            if let (Some(om), Some(_)) = (s.point.rotor_speed_rad_s, self.rotor_speed[d]) {
                dev.device
                    .set_parameter(ROTOR_SPEED_PARAMETER, om)
                    .map_err(|source| TuningError::Device {
                        device: d,
                        name: dev.name.clone(),
                        source,
                    })?;
            }
            dev.device
                .dynamic_stiffness_into(omega, sc.kd[d].as_mut())
                .map_err(|source| TuningError::Device {
                    device: d,
                    name: dev.name.clone(),
                    source,
                })?;
            any = true;
            let kd = &sc.kd[d];
            for (b, &yb) in dev.terminal_rows.iter().enumerate() {
                let col = &mut sc.lhs[yb * ny..(yb + 1) * ny];
                for (a, &ua) in dev.force_columns.iter().enumerate() {
                    let kab = kd[(a, b)];
                    let g = &s.gyu[ua * ny..(ua + 1) * ny];
                    for i in 0..ny {
                        col[i] += g[i] * kab;
                    }
                }
            }
        }
        if !any {
            sc.z.copy_from_slice(&s.gzw_w);
            return Ok(());
        }
        let ratio = lu_in_place(&mut sc.lhs, ny, &mut sc.piv);
        if ratio.is_nan() || ratio <= ILL_POSED_RCOND {
            return Err(TuningError::IllPosedLoop {
                omega_rad_s: omega,
                pivot_ratio: ratio,
            });
        }
        sc.y.copy_from_slice(&s.gyw_w);
        for c in 0..nc {
            lu_solve(&sc.lhs, ny, &sc.piv, &mut sc.y[c * ny..(c + 1) * ny]);
        }
        sc.z.copy_from_slice(&s.gzw_w);
        for c in 0..nc {
            let y = &sc.y[c * ny..(c + 1) * ny];
            sc.ku.iter_mut().for_each(|v| *v = c64::new(0.0, 0.0));
            for (d, dev) in self.devices.iter().enumerate() {
                if !treatments && dev.device.role() == Role::Treatment {
                    continue;
                }
                let kd = &sc.kd[d];
                for (a, &ua) in dev.force_columns.iter().enumerate() {
                    let mut acc = c64::new(0.0, 0.0);
                    for (b, &yb) in dev.terminal_rows.iter().enumerate() {
                        acc += kd[(a, b)] * y[yb];
                    }
                    sc.ku[ua] += acc;
                }
            }
            let z = &mut sc.z[c * nz..(c + 1) * nz];
            for j in 0..nu {
                let f = sc.ku[j];
                if f == c64::new(0.0, 0.0) {
                    continue;
                }
                let g = &s.gzu[j * nz..(j + 1) * nz];
                for i in 0..nz {
                    z[i] -= g[i] * f;
                }
            }
        }
        Ok(())
    }

    /// Minimises the objective over the variables: one variable by grid scan + Brent, several by
    /// multi-start Nelder–Mead. The devices are left at the optimum.
    ///
    /// # Errors
    /// [`TuningError::Optimize`] for no variables or an invalid configuration;
    /// [`TuningError::NoFeasiblePoint`] if every evaluation failed; the optimum's own
    /// evaluation errors.
    pub fn tune(&mut self, config: &TuningConfig) -> Result<TuningReport, TuningError> {
        let n = self.variables.len();
        if n == 0 {
            return Err(OptimizeError::NoParameters.into());
        }
        let start = self.start();
        let j_start = self.evaluate(&start).map(|e| e.j).unwrap_or(f64::INFINITY);
        let vars = self.variables.clone();
        let mut failed = 0usize;
        let mut last_failure: Option<String> = None;
        let mut objective = |s: &[f64], this: &mut TuningProblem| -> f64 {
            for i in 0..n {
                this.scratch.x[i] = vars[i].to_physical(s[i]);
            }
            match this.evaluate_current() {
                Ok(e) => e.j,
                Err(e) => {
                    failed += 1;
                    last_failure = Some(e.to_string());
                    f64::INFINITY
                }
            }
        };
        let (s_best, evaluations, converged, method) = if n == 1 {
            let v = &vars[0];
            let mut cfg = config.scalar.clone();
            if v.scale == VariableScale::Logarithmic {
                cfg.spacing = GridSpacing::Linear;
            }
            let r = minimize_scalar(
                |s| objective(&[s], self),
                v.to_search(v.lower),
                v.to_search(v.upper),
                &cfg,
            )?;
            (
                vec![r.x],
                r.evaluations,
                r.converged,
                SearchMethod::ScalarBrent,
            )
        } else {
            let bounds = Bounds::new(
                vars.iter()
                    .map(|v| {
                        Bound::new(
                            format!("{}.{}", self.devices[v.device].name, v.parameter),
                            v.to_search(v.lower),
                            v.to_search(v.upper),
                        )
                    })
                    .collect(),
            )?;
            let s0: Vec<f64> = vars
                .iter()
                .map(|v| {
                    let b = (v.to_search(v.lower), v.to_search(v.upper));
                    v.to_search(v.start).clamp(b.0, b.1)
                })
                .collect();
            let r = multi_start(|s| objective(s, self), &s0, &bounds, &config.multi_start)?;
            (
                r.best.x,
                r.evaluations,
                r.best.converged,
                SearchMethod::NelderMead {
                    starts: config.multi_start.starts,
                },
            )
        };
        let x: Vec<f64> = vars
            .iter()
            .zip(&s_best)
            .map(|(v, &s)| v.to_physical(s))
            .collect();
        if failed >= evaluations {
            return Err(TuningError::NoFeasiblePoint {
                evaluations,
                last: last_failure.unwrap_or_default(),
            });
        }
        let e = self.evaluate(&x)?;
        let parameters = vars
            .iter()
            .zip(&x)
            .map(|(v, &value)| TunedParameter {
                device: v.device,
                device_name: self.devices[v.device].name.clone(),
                name: v.parameter.clone(),
                unit: v.unit,
                value,
                start: v.start,
                lower: v.lower,
                upper: v.upper,
            })
            .collect();
        Ok(TuningReport {
            parameters,
            j: e.j,
            j0: e.j0,
            pi_percent: e.pi_percent,
            j_start,
            added_mass_kg: self.added_mass_kg(),
            evaluations,
            failed_evaluations: failed,
            last_failure,
            converged,
            method,
        })
    }
}

fn set_param(
    devices: &mut [AttachedDevice],
    d: usize,
    name: &str,
    value: f64,
) -> Result<(), TuningError> {
    let dev = &mut devices[d];
    dev.device
        .set_parameter(name, value)
        .map_err(|source| TuningError::Device {
            device: d,
            name: dev.name.clone(),
            source,
        })
}

fn resolve_variable(
    v: &TuningVariable,
    devices: &[AttachedDevice],
) -> Result<ResolvedVariable, TuningError> {
    let Some(dev) = devices.get(v.device) else {
        return Err(TuningError::BadVariable {
            variable: format!("#{}.{}", v.device, v.parameter),
            reason: format!(
                "device {} does not exist ({} devices)",
                v.device,
                devices.len()
            ),
        });
    };
    let label = format!("{}.{}", dev.name, v.parameter);
    let bad = |reason: String| TuningError::BadVariable {
        variable: label.clone(),
        reason,
    };
    let params = dev.device.parameters();
    let Some(p) = params.iter().find(|p| p.name == v.parameter) else {
        let known: Vec<&str> = params.iter().map(|p| p.name.as_str()).collect();
        return Err(bad(format!(
            "the device has no such parameter (known: {})",
            known.join(", ")
        )));
    };
    if !p.tunable {
        return Err(bad("the parameter is not tunable".into()));
    }
    if !(v.lower.is_finite() && v.upper.is_finite() && v.lower < v.upper) {
        return Err(bad(format!(
            "bounds [{}, {}] must be finite with lower < upper",
            v.lower, v.upper
        )));
    }
    if !(p.bounds.contains(v.lower) && p.bounds.contains(v.upper)) {
        return Err(bad(format!(
            "bounds [{}, {}] leave the physical range [{}, {}]",
            v.lower, v.upper, p.bounds.min, p.bounds.max
        )));
    }
    if v.scale == VariableScale::Logarithmic && v.lower <= 0.0 {
        return Err(bad(format!(
            "a logarithmic variable needs a positive lower bound, got {}",
            v.lower
        )));
    }
    let start = v.start.unwrap_or(p.value);
    if !(start.is_finite() && start >= v.lower && start <= v.upper) {
        return Err(bad(format!(
            "start {start} lies outside the bounds [{}, {}]",
            v.lower, v.upper
        )));
    }
    Ok(ResolvedVariable {
        device: v.device,
        parameter: v.parameter.clone(),
        unit: p.unit,
        lower: v.lower,
        upper: v.upper,
        start,
        scale: v.scale,
    })
}

/// In-place LU with partial pivoting of the column-major n × n matrix `a` (L unit lower, U
/// upper, both in `a`). Returns min |U_ii| / max |a_ij| (0 for a singular matrix): a cheap
/// singularity test, not a condition estimate.
fn lu_in_place(a: &mut [c64], n: usize, piv: &mut [usize]) -> f64 {
    let amax = a.iter().map(|v| v.norm()).fold(0.0, f64::max);
    if !(amax > 0.0 && amax.is_finite()) {
        return 0.0;
    }
    let mut umin = f64::INFINITY;
    for k in 0..n {
        let mut p = k;
        let mut best = a[k * n + k].norm_sqr();
        for i in k + 1..n {
            let v = a[k * n + i].norm_sqr();
            if v > best {
                best = v;
                p = i;
            }
        }
        piv[k] = p;
        if best == 0.0 {
            return 0.0;
        }
        if p != k {
            for j in 0..n {
                a.swap(j * n + k, j * n + p);
            }
        }
        let inv = c64::new(1.0, 0.0) / a[k * n + k];
        umin = umin.min(best.sqrt());
        for i in k + 1..n {
            a[k * n + i] *= inv;
        }
        for j in k + 1..n {
            let akj = a[j * n + k];
            if akj == c64::new(0.0, 0.0) {
                continue;
            }
            let (left, right) = a.split_at_mut(j * n);
            let lk = &left[k * n..k * n + n];
            let cj = &mut right[..n];
            for i in k + 1..n {
                cj[i] -= lk[i] * akj;
            }
        }
    }
    umin / amax
}

/// Solves with the factors of [`lu_in_place`], overwriting `b`.
fn lu_solve(lu: &[c64], n: usize, piv: &[usize], b: &mut [c64]) {
    for k in 0..n {
        b.swap(k, piv[k]);
    }
    for k in 0..n {
        let bk = b[k];
        for i in k + 1..n {
            b[i] -= lu[k * n + i] * bk;
        }
    }
    for k in (0..n).rev() {
        b[k] /= lu[k * n + k];
        let bk = b[k];
        for i in 0..k {
            b[i] -= lu[k * n + i] * bk;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lu_reconstructs_solution() {
        let n = 7;
        let a: Vec<c64> = (0..n * n)
            .map(|t| {
                let (i, j) = (t % n, t / n);
                c64::new(
                    ((i * 7 + j * 3) % 11) as f64 - 5.0,
                    ((i + 2 * j) % 5) as f64 * 0.3,
                )
            })
            .collect();
        let x: Vec<c64> = (0..n).map(|i| c64::new(i as f64, 1.0 - i as f64)).collect();
        let mut b = vec![c64::new(0.0, 0.0); n];
        for j in 0..n {
            for i in 0..n {
                b[i] += a[j * n + i] * x[j];
            }
        }
        let mut lu = a.clone();
        let mut piv = vec![0; n];
        assert!(lu_in_place(&mut lu, n, &mut piv) > 1e-6);
        lu_solve(&lu, n, &piv, &mut b);
        for i in 0..n {
            assert!(
                (b[i] - x[i]).norm() < 1e-12 * 10.0,
                "{i}: {} vs {}",
                b[i],
                x[i]
            );
        }
    }

    #[test]
    fn lu_flags_singular_matrix() {
        // Rank one: columns proportional.
        let n = 3;
        let a: Vec<c64> = (0..9)
            .map(|t| c64::new(((t % 3) + 1) as f64 * ((t / 3) + 1) as f64, 0.0))
            .collect();
        let mut lu = a;
        let mut piv = vec![0; n];
        assert!(lu_in_place(&mut lu, n, &mut piv) < ILL_POSED_RCOND);
    }
}
