//! Device tuning on cached plant blocks: J(g) at one frequency, over a frequency band, or over a
//! rotor-speed band, minimised over chosen device parameters g within bounds.
//!
//! **Why cached blocks.** The nominal plant is never rebuilt. Its four loop blocks
//! `G_zw, G_zu, G_yw, G_yu` (outputs `[z performance; y device terminals]`, inputs
//! `[w loads; u device forces]`) are evaluated once at every frequency an objective needs
//! ([`PlantBlocks::evaluate`]) and `G_zw w`, `G_yw w` once per load case. One evaluation of the
//! objective then only rebuilds the device matrix and solves the small loop (docs/theory.md):
//!
//! ```text
//! K_tot(ω; g)[u_a, y_b] += K_d(ω; g)[a, b]           (each device d scattered by its terminals)
//! (I + G_yu K_tot) y = G_yw w                          (the kernel's ny × ny complex LU)
//! z = G_zw w − G_zu (K_tot y)
//! J(ω) = Σ_c w_c z_cᴴ W z_c + gᵀ R g                  (PerformanceIndex::evaluate_flat)
//! ```
//!
//! with `y` in terminal **displacement** or rotation (the device convention `f_A = K y`; the plant
//! receives `f = f_H − f_A`). The closure is rotorvib-ss's loop-closure kernel
//! ([`rotorvib_ss::LoopCache`]): it converts a terminal measuring velocity, acceleration, angular
//! velocity or angular acceleration exactly, and refuses an ill-posed `I + G_yu K` by its one rule.
//!
//! **Baseline.** J₀ is the same index with every [`Role::Treatment`](rotorvib_devices::Role::Treatment) removed (`K = 0` for them)
//! and every [`Role::Fixture`](rotorvib_devices::Role::Fixture) (occupants, cushions) kept in the loop; it carries no parameter
//! cost. Band objectives reduce the per-sample values by [`band_value`](rotorvib_objective::band_value) (worst case or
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

use faer::c64;
use rotorvib_devices::{Device, DeviceError};
use rotorvib_objective::optimize::{MultiStartConfig, OptimizeError, ScalarConfig};
use rotorvib_objective::{
    BandStatistic, FrequencyWeighting, ObjectiveError, ParameterWeights, SensorWeights,
};
use rotorvib_ss::{FrequencyResponse, LoopBlocks, Parallelism, Quantity, SsError, StateSpace};
use thiserror::Error;

mod params;
mod problem;
pub use params::{ParameterSlot, TunedParameters};
pub use problem::TuningProblem;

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
    /// The device loop could not be closed: `I + G_yu K` is ill-posed at ω (the kernel's rule,
    /// see `rotorvib_ss::closure`), or a device's ties do not fit the loop.
    #[error("device loop: {0}")]
    Loop(SsError),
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
    #[error("{name} = {} is invalid: {reason}", rotorvib_ss::num(*value))]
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
        "no cached plant blocks at {} rad/s (evaluate the plant at the objective's frequencies)",
        rotorvib_ss::num(*omega_rad_s)
    )]
    MissingFrequency {
        /// The frequency, rad/s.
        omega_rad_s: f64,
    },
    /// The baseline (fixtures only) loop failed at a sample: J₀ is undefined.
    #[error("baseline (fixtures only) at {} rad/s: {source}", rotorvib_ss::num(*omega_rad_s))]
    Baseline {
        /// The frequency, rad/s.
        omega_rad_s: f64,
        /// Why: the failure of the fixtures' loop (a device or the loop closure).
        source: Box<TuningError>,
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

/// The loop blocks of the nominal plant at a set of frequencies, as the plant gives them, with
/// the quantity each terminal row measures (the loop-closure kernel converts it to displacement).
#[derive(Debug, Clone)]
pub struct PlantBlocks {
    omegas_rad_s: Vec<f64>,
    blocks: Vec<LoopBlocks>,
    terminals: Vec<Quantity>,
}

impl PlantBlocks {
    /// Evaluates the plant once at `omegas_rad_s` on `[z; y] × [w; u]` (the prepared `frf` is
    /// restricted, sharing its preparation), recording the quantity of each terminal output.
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
        for &q in &quantities {
            rotorvib_ss::displacement_like(q)?;
        }
        let (nz, nw) = (partition.z_outputs.len(), partition.w_inputs.len());
        let blocks = (0..omegas_rad_s.len())
            .map(|k| LoopBlocks::split(grid.at(k).as_ref(), nz, nw))
            .collect();
        Ok(PlantBlocks {
            omegas_rad_s: omegas_rad_s.to_vec(),
            blocks,
            terminals: quantities,
        })
    }

    /// Blocks computed elsewhere, one per frequency, with the quantity each terminal row
    /// measures (`terminals`, one per row of `G_yu`).
    ///
    /// # Errors
    /// [`TuningError::Shape`] for a count mismatch or blocks of inconsistent shapes;
    /// [`TuningError::InvalidValue`] for a non-finite frequency; [`TuningError::Plant`] for a
    /// terminal quantity that is not a motion.
    pub fn from_blocks(
        omegas_rad_s: Vec<f64>,
        blocks: Vec<LoopBlocks>,
        terminals: Vec<Quantity>,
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
        if terminals.len() != ny {
            return Err(TuningError::Shape(format!(
                "{} terminal quantities for {ny} terminal rows",
                terminals.len()
            )));
        }
        for &q in &terminals {
            rotorvib_ss::displacement_like(q)?;
        }
        Ok(PlantBlocks {
            omegas_rad_s,
            blocks,
            terminals,
        })
    }

    /// The frequencies, rad/s.
    pub fn omegas_rad_s(&self) -> &[f64] {
        &self.omegas_rad_s
    }

    /// The blocks, one per frequency, terminal rows in the quantity of [`PlantBlocks::terminals`].
    pub fn blocks(&self) -> &[LoopBlocks] {
        &self.blocks
    }

    /// The quantity each terminal row measures.
    pub fn terminals(&self) -> &[Quantity] {
        &self.terminals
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
    /// R over g = [tuning variables, then `fixed_parameters`] (in their SI units),
    /// `ParameterWeights::zero(n)` for none.
    pub parameter_weights: ParameterWeights,
    /// The tuning variables (may be empty for evaluation only).
    pub variables: Vec<TuningVariable>,
    /// Values (SI) of parameters that R charges but the search does not move (a cost on an
    /// untuned parameter of the set): the tail of g, constant over the search.
    pub fixed_parameters: Vec<f64>,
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

/// One tuned parameter in a report: an entry of [`TuningReport::optimum`] with its start.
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
    pub optimum: TunedParameters,
    /// The start of the search.
    pub start: TunedParameters,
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

impl TuningReport {
    /// Each variable's optimum with its start, unit and bounds, in slot order.
    pub fn parameters(&self) -> Vec<TunedParameter> {
        self.optimum
            .iter()
            .zip(self.start.values())
            .map(|((v, value), &start)| TunedParameter {
                device: v.device,
                device_name: v.device_name.clone(),
                name: v.parameter.clone(),
                unit: v.unit,
                value,
                start,
                lower: v.lower,
                upper: v.upper,
            })
            .collect()
    }
}
