//! Running a validated [`Model`]: the analyses, their summary and their tables.
//!
//! Nothing here writes files: [`run`] returns the summary (serialisable to the `summary.json`
//! contract of DESIGN.md) and one table per analysis; the binary writes them atomically.

use crate::loops::{ClosedLoop, LoopError, closed_loop_poles};
use crate::model::{Analysis, AnalysisKind, LoadCase, Model};
use faer::c64;
use rayon::prelude::*;
use rotorvib_devices::{Device, PeriodicDevice};
use rotorvib_io::{CsvCell, CsvTable};
use rotorvib_objective::ParameterWeights;
use rotorvib_objective::{PerformanceIndex, SensorWeights};
use rotorvib_ss::{FrequencyResponse, FrfOptions, Parallelism, Quantity, SsError, stability};
use serde::Serialize;
use std::collections::BTreeMap;
use std::f64::consts::PI;
use thiserror::Error;

/// A run that could not complete.
#[derive(Debug, Error)]
pub enum RunError {
    /// A modes analysis failed (its message names the analysis).
    #[error(transparent)]
    Modes(#[from] crate::modes::ModesError),
    /// The plant's frequency response failed (a load frequency on a pole, for instance).
    #[error("analysis '{analysis}': {source}")]
    Plant {
        /// The analysis.
        analysis: String,
        /// The cause.
        source: SsError,
    },
    /// A device loop could not be closed.
    #[error("analysis '{analysis}': {source}")]
    Loop {
        /// The analysis.
        analysis: String,
        /// The cause.
        source: LoopError,
    },
    /// The performance index could not be formed.
    #[error("analysis '{analysis}': {reason}")]
    Objective {
        /// The analysis.
        analysis: String,
        /// Why.
        reason: String,
    },
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Rotor data.
    pub rotor: RotorSummary,
    /// One entry per analysis, in file order.
    pub analyses: Vec<AnalysisSummary>,
}

/// The rotor in `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct RotorSummary {
    /// N_b.
    pub blades: u32,
    /// Ω, rad/s.
    pub omega_rad_s: f64,
    /// N_b·Ω/(2π), Hz.
    pub nb_per_rev_hz: f64,
}

/// One analysis in `summary.json`: `name`, `kind`, and the fields of its kind.
#[derive(Debug, Clone, Serialize)]
pub struct AnalysisSummary {
    /// The analysis name.
    pub name: String,
    /// Its kind.
    pub kind: String,
    /// The CSV table written for it.
    pub table: String,
    /// Harmonic: one record per load case and device set.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub records: Option<Vec<HarmonicRecord>>,
    /// Sweep: the frequency range, Hz, and the number of points.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sweep: Option<SweepSummary>,
    /// Stability: the verdict of the plant.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stability: Option<StabilityDetail>,
    /// Tune and robust-tune: the optimum.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tuning: Option<TuningSummary>,
    /// Rpm: J and PI over the rotor-speed band.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rpm: Option<Vec<RpmRecord>>,
    /// Modes: the first elastic frequencies of the full and reduced structure models.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub modes: Option<crate::modes::ModesSummary>,
    /// Parameter: J and PI over the family's parameter.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub parameter: Option<Vec<ParameterRecord>>,
}

/// One point of a parameter analysis.
#[derive(Debug, Clone, Serialize)]
pub struct ParameterRecord {
    /// Load case.
    pub load_case: String,
    /// Devices of the set (empty: nominal).
    pub devices: Vec<String>,
    /// The parameter's name.
    pub parameter: String,
    /// Its value.
    pub value: f64,
    /// Load frequency, Hz.
    pub freq_hz: f64,
    /// J with the devices (the nominal's J₀ for the nominal).
    pub j: f64,
    /// J₀ at this value.
    pub j0: f64,
    /// PI, percent.
    pub pi_percent: f64,
    /// Warnings of the interpolation at this value (outside the grid, modes moving too far).
    pub warnings: Vec<String>,
}

/// The result of a tuning study.
#[derive(Debug, Clone, Serialize)]
pub struct TuningSummary {
    /// The tuned device set.
    pub device_set: String,
    /// `single-frequency` or `rotor-speed-band` with its half-width and statistic.
    pub objective: String,
    /// The optimum.
    pub parameters: Vec<TunedValue>,
    /// J at the optimum (for a band: its worst case or mean).
    pub j: f64,
    /// J₀ (same statistic, nominal plant with fixtures).
    pub j0: f64,
    /// J at the start.
    pub j_start: f64,
    /// PI at the optimum, percent.
    pub pi_percent: f64,
    /// Mass added by the set's treatments, kg.
    pub added_mass_kg: f64,
    /// Objective evaluations.
    pub evaluations: usize,
    /// Evaluations that failed (ill-posed loop, singular device) and were skipped.
    pub failed_evaluations: usize,
    /// Whether the search converged.
    pub converged: bool,
    /// The search method.
    pub method: String,
}

/// One tuned parameter.
#[derive(Debug, Clone, Serialize)]
pub struct TunedValue {
    /// Device.
    pub device: String,
    /// Parameter.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Optimum.
    pub value: f64,
    /// Start.
    pub start: f64,
    /// Bounds.
    pub lower: f64,
    /// Bounds.
    pub upper: f64,
}

/// J and PI at one rotor speed for one load case and device set.
#[derive(Debug, Clone, Serialize)]
pub struct RpmRecord {
    /// Load case.
    pub load_case: String,
    /// Device set (`nominal` for fixtures only).
    pub devices: String,
    /// Rotor speed, rpm.
    pub rpm: f64,
    /// Load frequency, Hz.
    pub freq_hz: f64,
    /// J.
    pub j: f64,
    /// J₀ at the same speed.
    pub j0: f64,
    /// PI, percent.
    pub pi_percent: f64,
}

/// A harmonic record: one load case and one device set.
#[derive(Debug, Clone, Serialize)]
pub struct HarmonicRecord {
    /// Load case name.
    pub load_case: String,
    /// Devices in the set (empty: the nominal plant alone).
    pub devices: Vec<String>,
    /// Load frequency, Hz.
    pub freq_hz: f64,
    /// Per sensor: peak amplitudes (SI) nominal and with the devices, and their ratio.
    pub sensors: Vec<SensorRecord>,
    /// J with the devices.
    pub j: f64,
    /// J₀ of the nominal plant.
    pub j0: f64,
    /// PI = (J/J₀ − 1)·100 %.
    pub pi_percent: f64,
    /// Mass added by treatments, kg.
    pub added_mass_kg: f64,
    /// Device parameters, `device.parameter` → value (SI).
    pub parameters: BTreeMap<String, f64>,
    /// Closed-loop stability.
    pub stability: StabilitySummary,
    /// A set with a periodic device: the harmonic balance's convergence in N.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub harmonic_balance: Option<HarmonicBalance>,
}

/// The harmonic-balance closure of a periodic device (Wereley's harmonic transfer functions).
#[derive(Debug, Clone, Serialize)]
pub struct HarmonicBalance {
    /// The N of the harmonics n = −N…N finally used.
    pub harmonics: usize,
    /// Whether raising N changed the response at the load frequency by less than 1e-9.
    pub converged: bool,
    /// The relative change of the last step of N.
    pub last_relative_change: f64,
    /// The index n of a harmonic that landed on ν = 0 (even N_b), if any, and what was done.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub zero_harmonic: Option<String>,
}

/// One sensor of a harmonic record.
#[derive(Debug, Clone, Serialize)]
pub struct SensorRecord {
    /// Full channel name.
    pub channel: String,
    /// Its direction.
    pub axis: String,
    /// Peak amplitude of the nominal plant.
    pub nominal: f64,
    /// Peak amplitude with the devices.
    pub with_devices: f64,
    /// with_devices / nominal (null when the nominal is zero).
    pub ratio: Option<f64>,
}

/// The stability fields of a harmonic record.
#[derive(Debug, Clone, Serialize)]
pub struct StabilitySummary {
    /// No elastic or device pole in the right half-plane.
    pub stable: bool,
    /// Least damping ratio of the elastic and device poles.
    pub min_damping_ratio: Option<f64>,
    /// Unstable poles `[re, im]`, rad/s (empty when stable); for a periodic loop the unstable
    /// Floquet exponents ln(μ)/T.
    pub unstable_poles: Vec<[f64; 2]>,
    /// A periodic loop (an anisotropic mast absorber in the set): the largest modulus of the
    /// Floquet multipliers of its elastic and device modes (stable when < 1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_floquet_multiplier: Option<f64>,
}

/// The fields of a sweep analysis.
#[derive(Debug, Clone, Serialize)]
pub struct SweepSummary {
    /// Lowest frequency, Hz.
    pub freq_lo_hz: f64,
    /// Highest frequency, Hz.
    pub freq_hi_hz: f64,
    /// Number of frequencies.
    pub points: usize,
    /// Per load case and output: the peak amplitude and its frequency.
    pub peaks: Vec<SweepPeak>,
}

/// The largest response of one output to one load case over a sweep.
#[derive(Debug, Clone, Serialize)]
pub struct SweepPeak {
    /// Load case.
    pub load_case: String,
    /// Configuration: `nominal` or the treatments, joined by `+`.
    pub devices: String,
    /// Output channel.
    pub channel: String,
    /// Peak amplitude (SI).
    pub peak: f64,
    /// Where, Hz.
    pub at_hz: f64,
}

/// The fields of a stability analysis.
#[derive(Debug, Clone, Serialize)]
pub struct StabilityDetail {
    /// Verdict on the elastic poles.
    pub stable: bool,
    /// Least damping ratio of the elastic poles.
    pub min_damping_ratio: Option<f64>,
    /// Natural frequency of the least-damped elastic pole, Hz.
    pub least_damped_freq_hz: Option<f64>,
    /// Unstable elastic poles `[re, im]`, rad/s.
    pub unstable_poles: Vec<[f64; 2]>,
    /// Number of rigid-body poles (reported apart).
    pub rigid_body_poles: usize,
    /// The rigid-body threshold, Hz.
    pub rigid_body_threshold_hz: f64,
    /// Flight-mechanics poles `[re, im]`, rad/s (interconnect plants with a flight block):
    /// reported apart, out of the verdict.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub flight_poles: Vec<[f64; 2]>,
}

/// A finished run: the summary and one table per analysis (file name, table).
#[derive(Debug, Clone)]
pub struct RunOutput {
    /// `summary.json`.
    pub summary: Summary,
    /// `(file name, table)` per analysis.
    pub tables: Vec<(String, CsvTable)>,
    /// A terminal summary: one line per load case and device set.
    pub lines: Vec<String>,
    /// The complex responses of every sweep analysis, in file order (for plots and UFF files).
    pub sweeps: Vec<SweepData>,
}

/// The complex responses of one sweep analysis.
///
/// For each configuration (`nominal`, then each device set), load case and channel, the
/// steady-state peak phasor z(ω) of the channel under the load case's harmonic forces at every
/// frequency: the same numbers as the analysis's CSV table (`re`, `im`), unrounded.
#[derive(Debug, Clone)]
pub struct SweepData {
    /// The analysis name.
    pub analysis: String,
    /// The frequencies, Hz, ascending.
    pub freq_hz: Vec<f64>,
    /// One curve per configuration, load case and channel.
    pub curves: Vec<SweepCurve>,
}

/// One response curve of a sweep: one configuration, load case and channel.
#[derive(Debug, Clone)]
pub struct SweepCurve {
    /// Configuration: `nominal` or the treatments joined by `+`.
    pub devices: String,
    /// Load case.
    pub load_case: String,
    /// Channel: a plant output, or a device's internal output `device.part.az`.
    pub channel: String,
    /// The channel's quantity (device internal outputs are accelerations).
    pub quantity: Quantity,
    /// Its direction (`x`, `y`, `z`, or `-` when unknown).
    pub axis: String,
    /// Whether the channel is a device's internal output rather than a plant output.
    pub internal: bool,
    /// Peak phasor per frequency (SI units of `quantity`), same length as `freq_hz`.
    pub values: Vec<c64>,
}

/// Progress of a run, reported to a [`run_with_progress`] observer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Progress<'a> {
    /// Analysis `index` (0-based) of `count`, named `name`, starts; it has `steps` steps
    /// (frequency evaluations for a sweep, 1 otherwise).
    Analysis {
        /// 0-based position in the scenario.
        index: usize,
        /// Number of analyses.
        count: usize,
        /// Its name.
        name: &'a str,
        /// Its steps.
        steps: u64,
    },
    /// `n` steps of the current analysis are done (called from worker threads).
    Step {
        /// Steps done since the last report.
        n: u64,
    },
}

/// How a run is carried out.
#[derive(Debug, Clone, Copy)]
pub struct RunOptions {
    /// Sweeps sequentially or on the rayon pool (identical numbers either way).
    pub parallelism: Parallelism,
}

fn load_vector(lc: &LoadCase, m: usize) -> Vec<c64> {
    let mut w = vec![c64::new(0.0, 0.0); m];
    for &(i, a) in &lc.forces {
        w[i] += a;
    }
    w
}

/// Runs every analysis of `model`.
///
/// # Errors
/// [`RunError`] naming the analysis when the plant cannot be evaluated where asked.
pub fn run(model_in: &Model, opts: &RunOptions) -> Result<RunOutput, RunError> {
    run_with_progress(model_in, opts, &|_| {})
}

/// [`run`], reporting its progress to `progress` (called from worker threads during sweeps).
///
/// # Errors
/// As [`run`].
pub fn run_with_progress(
    model_in: &Model,
    opts: &RunOptions,
    progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<RunOutput, RunError> {
    // Tuning analyses write their optimum into the device recipes for the analyses after them.
    let mut model_owned = model_in.clone();
    let model = &mut model_owned;
    let mut frf_opts = FrfOptions::auto();
    frf_opts.rigid_body_threshold_rad_s = model.rigid_body_threshold_rad_s;
    let frf = FrequencyResponse::prepare(&model.plant, &frf_opts).map_err(|e| RunError::Plant {
        analysis: "(plant preparation)".into(),
        source: e,
    })?;
    let mut built = Built::new(model)?;
    let mut out = RunOutput {
        summary: Summary {
            scenario: model.name.clone(),
            rotor: RotorSummary {
                blades: model.rotor.blades,
                omega_rad_s: model.rotor.omega_rad_s,
                nb_per_rev_hz: model.rotor.nb_per_rev_hz(),
            },
            analyses: Vec::new(),
        },
        tables: Vec::new(),
        lines: Vec::new(),
        sweeps: Vec::new(),
    };
    out.lines
        .extend(model.warnings.iter().map(|w| format!("warning: {w}")));
    let analyses = model.analyses.clone();
    for (index, a) in analyses.iter().enumerate() {
        let steps = match &a.kind {
            AnalysisKind::Sweep { omegas_rad_s, .. } => {
                let (_, sets) = configs(model, a);
                (omegas_rad_s.len() * a.load_cases.len() * (sets.len() + 1)) as u64
            }
            _ => 1,
        };
        progress(Progress::Analysis {
            index,
            count: analyses.len(),
            name: &a.name,
            steps,
        });
        let table_name = format!("{}.csv", a.name);
        let mut summary = AnalysisSummary {
            name: a.name.clone(),
            kind: a.kind.name().into(),
            table: table_name.clone(),
            records: None,
            sweep: None,
            stability: None,
            tuning: None,
            rpm: None,
            modes: None,
            parameter: None,
        };
        let table = match &a.kind {
            AnalysisKind::Harmonic => {
                let (records, table) = harmonic(model, a, &frf, &built, &mut out.lines)?;
                summary.records = Some(records);
                table
            }
            AnalysisKind::Sweep {
                omegas_rad_s,
                outputs,
                normalize_by,
            } => {
                let (s, table, data) = sweep(
                    model,
                    a,
                    &frf,
                    &built,
                    (omegas_rad_s, outputs, *normalize_by),
                    opts,
                    progress,
                )?;
                summary.sweep = Some(s);
                out.sweeps.push(data);
                table
            }
            AnalysisKind::Stability => {
                let (s, table) = stability_table(model, a, &frf)?;
                summary.stability = Some(s);
                table
            }
            AnalysisKind::Tune(t) => {
                let (s, table) = tune(model, a, t, &frf, opts, &mut out.lines)?;
                // Carry the optimum over to the analyses that follow.
                for p in &s.parameters {
                    let di = model
                        .devices
                        .iter()
                        .position(|d| d.recipe.name == p.device)
                        .expect("tuned devices exist");
                    model.devices[di]
                        .recipe
                        .params
                        .push((p.name.clone(), p.value));
                }
                built = Built::new(model)?;
                summary.tuning = Some(s);
                table
            }
            AnalysisKind::Rpm { halfwidth, samples } => {
                let (s, table) = rpm(model, a, &frf, &mut built, *halfwidth, *samples)?;
                summary.rpm = Some(s);
                table
            }
            AnalysisKind::Parameter { values } => {
                let (r, table) = parameter_study(model, a, &built, values, &mut out.lines)?;
                summary.parameter = Some(r);
                table
            }
            AnalysisKind::Modes { .. } => {
                let (m, table) = crate::modes::modes_table(model, a)?;
                summary.modes = Some(m);
                table
            }
        };
        if !matches!(a.kind, AnalysisKind::Sweep { .. }) {
            progress(Progress::Step { n: 1 });
        }
        out.summary.analyses.push(summary);
        out.tables.push((table_name, table));
    }
    Ok(out)
}

/// The devices of a model, built once per run.
struct Built {
    /// Frequency-response devices (`None` at a periodic device's index).
    devices: Vec<Option<Box<dyn Device>>>,
    /// Periodic devices (`None` elsewhere).
    periodic: Vec<Option<Box<dyn PeriodicDevice>>>,
}

impl Built {
    fn new(model: &Model) -> Result<Self, RunError> {
        let mut out = Built {
            devices: Vec::new(),
            periodic: Vec::new(),
        };
        for d in &model.devices {
            let err = |e: crate::devices::RecipeError| RunError::Objective {
                analysis: format!("device '{}'", d.recipe.name),
                reason: e.to_string(),
            };
            if d.periodic {
                out.devices.push(None);
                out.periodic.push(Some(
                    d.recipe
                        .build_periodic(model.rotor.omega_rad_s)
                        .map_err(err)?,
                ));
            } else {
                out.devices
                    .push(Some(d.recipe.build(model.rotor.omega_rad_s).map_err(err)?));
                out.periodic.push(None);
            }
        }
        Ok(out)
    }

    /// The frequency-response devices among `members` (configurations keep periodic ones apart).
    fn refs(&self, members: &[usize]) -> Vec<(usize, &dyn Device)> {
        members
            .iter()
            .filter_map(|&i| self.devices[i].as_deref().map(|d| (i, d)))
            .collect()
    }

    /// A frequency-response device of a configuration's `members` (never a periodic one).
    fn lti(&self, i: usize) -> &dyn Device {
        self.devices[i]
            .as_deref()
            .expect("configuration members are frequency-response devices")
    }

    fn added_mass_kg(&self, i: usize) -> f64 {
        match (&self.devices[i], &self.periodic[i]) {
            (Some(d), _) => d.added_mass_kg(),
            (_, Some(p)) => p.added_mass_kg(),
            _ => 0.0,
        }
    }

    fn parameters(&self, i: usize) -> Vec<rotorvib_devices::Parameter> {
        match (&self.devices[i], &self.periodic[i]) {
            (Some(d), _) => d.parameters(),
            (_, Some(p)) => p.parameters(),
            _ => Vec::new(),
        }
    }
}

/// One configuration of an analysis: the baseline (fixtures only) or fixtures + a device set.
struct Config {
    label: Vec<String>,
    /// Fixtures and frequency-response treatments: closed as K(ω).
    members: Vec<usize>,
    /// Every treatment of the set (added mass, parameters).
    treatments: Vec<usize>,
    /// The set's periodic device, closed by harmonic balance on the loop of `members`.
    periodic: Option<usize>,
}

fn configs(model: &Model, a: &Analysis) -> (Config, Vec<Config>) {
    let fixtures = model.fixtures();
    let base = Config {
        label: Vec::new(),
        members: fixtures.clone(),
        treatments: Vec::new(),
        periodic: None,
    };
    let sets = a
        .device_sets
        .iter()
        .map(|&si| {
            let set = &model.device_sets[si];
            let mut members = fixtures.clone();
            members.extend(set.members.iter().filter(|&&i| !model.devices[i].periodic));
            Config {
                periodic: set
                    .members
                    .iter()
                    .copied()
                    .find(|&i| model.devices[i].periodic),
                label: set
                    .members
                    .iter()
                    .map(|&i| model.devices[i].recipe.name.clone())
                    .collect(),
                members,
                treatments: set.members.clone(),
            }
        })
        .collect();
    (base, sets)
}

fn loop_err(a: &Analysis, e: LoopError) -> RunError {
    RunError::Loop {
        analysis: a.name.clone(),
        source: e,
    }
}

/// W at ω: each sensor's weight times |hᵢ(ω)|², hᵢ its ISO 2631-1 weighting (1 where none).
fn sensor_weights_at(
    model: &Model,
    omega_rad_s: f64,
    a: &Analysis,
) -> Result<SensorWeights, RunError> {
    let weights: Vec<f64> = model
        .sensors
        .iter()
        .map(|s| {
            s.weight
                * s.iso_weighting
                    .map_or(1.0, |w| w.filter().magnitude(omega_rad_s).powi(2))
        })
        .collect();
    SensorWeights::diagonal(&weights).map_err(|e| RunError::Objective {
        analysis: a.name.clone(),
        reason: e.to_string(),
    })
}

/// The parameter cost gᵀRg of the treatments `members` (diagonal R of `[objective]`), skipping
/// the entries `skip` says are charged elsewhere (the tuned variables).
fn parameter_cost(
    model: &Model,
    members: &[usize],
    device: impl Fn(usize) -> Option<Vec<rotorvib_devices::Parameter>>,
    skip: impl Fn(usize, &str) -> bool,
) -> f64 {
    model
        .parameter_costs
        .iter()
        .filter(|c| members.contains(&c.device) && !skip(c.device, &c.parameter))
        .filter_map(|c| {
            let params = device(c.device)?;
            let v = params.iter().find(|p| p.name == c.parameter)?.value;
            Some(c.weight * (v / c.reference).powi(2))
        })
        .sum()
}

fn harmonic(
    model: &Model,
    a: &Analysis,
    frf: &FrequencyResponse,
    built: &Built,
    lines: &mut Vec<String>,
) -> Result<(Vec<HarmonicRecord>, CsvTable), RunError> {
    let plant = &model.plant;
    let sensor_rows: Vec<usize> = model.sensors.iter().map(|s| s.output).collect();
    let (base, sets) = configs(model, a);
    let stab_omega = model.rotor.blades as f64 * model.rotor.omega_rad_s;
    let base_loop =
        ClosedLoop::new(model, frf, &base.members, &sensor_rows).map_err(|e| loop_err(a, e))?;
    let base_stab = closed_loop_poles(
        model,
        &base_loop.layout,
        &built.refs(&base.members),
        stab_omega,
    )
    .map_err(|e| loop_err(a, e))?;
    let base_verdict = Verdict::from(&stability(&base_stab.0, model.rigid_body_threshold_rad_s));
    let mut set_loops = Vec::new();
    for c in &sets {
        if let Some(pdi) = c.periodic {
            // The loop measures the sensors and the periodic device's terminals.
            let mut rows = sensor_rows.clone();
            rows.extend(model.devices[pdi].recipe.ties.iter().map(|t| t.0));
            let l = ClosedLoop::new(model, frf, &c.members, &rows).map_err(|e| loop_err(a, e))?;
            let verdict = periodic_stability(model, a, built, c, pdi, stab_omega)?;
            set_loops.push((l, verdict));
        } else {
            let l = ClosedLoop::new(model, frf, &c.members, &sensor_rows)
                .map_err(|e| loop_err(a, e))?;
            let (poles, _) =
                closed_loop_poles(model, &l.layout, &built.refs(&c.members), stab_omega)
                    .map_err(|e| loop_err(a, e))?;
            set_loops.push((
                l,
                Verdict::from(&stability(&poles, model.rigid_body_threshold_rad_s)),
            ));
        }
    }
    let mut table = CsvTable::new([
        "load_case",
        "devices",
        "freq_hz",
        "channel",
        "axis",
        "nominal",
        "with_devices",
        "ratio",
    ]);
    let mut records = Vec::new();
    for &lci in &a.load_cases {
        let lc = &model.load_cases[lci];
        let w = load_vector(lc, plant.n_inputs());
        let (z0, _) = base_loop
            .response(model, &built.refs(&base.members), &w, lc.omega_rad_s)
            .map_err(|e| loop_err(a, e))?;
        let w_sensors = sensor_weights_at(model, lc.omega_rad_s, a)?;
        let index = PerformanceIndex::new_flat(w_sensors, ParameterWeights::zero(0), &[1.0], &z0)
            .map_err(|e| RunError::Objective {
            analysis: a.name.clone(),
            reason: e.to_string(),
        })?;
        let freq_hz = lc.omega_rad_s / (2.0 * PI);
        let mut cases: Vec<(&Config, Vec<c64>, &Verdict, Option<HarmonicBalance>)> = Vec::new();
        if sets.is_empty() {
            cases.push((&base, z0.clone(), &base_verdict, None));
        }
        for (c, (l, verdict)) in sets.iter().zip(&set_loops) {
            if let Some(pdi) = c.periodic {
                let (z, hb) =
                    periodic_response(model, a, frf, built, l, c, pdi, &w, lc.omega_rad_s)?;
                cases.push((c, z, verdict, Some(hb)));
            } else {
                let (z, _) = l
                    .response(model, &built.refs(&c.members), &w, lc.omega_rad_s)
                    .map_err(|e| loop_err(a, e))?;
                cases.push((c, z, verdict, None));
            }
        }
        for (c, z, verdict, balance) in cases {
            let mut value = index
                .evaluate_flat(&z, &[])
                .map_err(|e| RunError::Objective {
                    analysis: a.name.clone(),
                    reason: e.to_string(),
                })?;
            let cost = parameter_cost(
                model,
                &c.treatments,
                |i| Some(built.parameters(i)),
                |_, _| false,
            );
            value.j += cost;
            value.pi_percent = rotorvib_objective::pi_percent(value.j, value.j0);
            let sensors: Vec<SensorRecord> = sensor_rows
                .iter()
                .zip(z0.iter().zip(&z))
                .map(|(&o, (n0, zi))| {
                    let (nominal, with) = (n0.norm(), zi.norm());
                    SensorRecord {
                        channel: plant.outputs()[o].name.clone(),
                        axis: model.output_axes[o].clone(),
                        nominal,
                        with_devices: with,
                        ratio: (nominal > 0.0).then(|| with / nominal),
                    }
                })
                .collect();
            let devices_label = if c.label.is_empty() {
                "nominal".to_string()
            } else {
                c.label.join("+")
            };
            for s in &sensors {
                table.rows.push(vec![
                    CsvCell::Text(lc.name.clone()),
                    CsvCell::Text(devices_label.clone()),
                    CsvCell::Real(freq_hz),
                    CsvCell::Text(s.channel.clone()),
                    CsvCell::Text(s.axis.clone()),
                    CsvCell::Real(s.nominal),
                    CsvCell::Real(s.with_devices),
                    s.ratio.map_or(CsvCell::Text(String::new()), CsvCell::Real),
                ]);
            }
            let added: f64 = c
                .treatments
                .iter()
                .map(|&i| built.added_mass_kg(i))
                .fold(0.0, |s, m| s + m);
            let mut parameters = BTreeMap::new();
            for &i in &c.treatments {
                for p in built.parameters(i) {
                    parameters.insert(
                        format!("{}.{}", model.devices[i].recipe.name, p.name),
                        p.value,
                    );
                }
            }
            let worst = sensors
                .iter()
                .filter_map(|s| s.ratio.map(|r| (r, &s.channel)))
                .max_by(|x, y| x.0.total_cmp(&y.0))
                .map(|(r, ch)| format!("{ch} x{r:.3}"))
                .unwrap_or_default();
            let ratios: Vec<f64> = sensors.iter().filter_map(|s| s.ratio).collect();
            let mean = if ratios.is_empty() {
                f64::NAN
            } else {
                ratios.iter().sum::<f64>() / ratios.len() as f64
            };
            lines.push(format!(
                "{:<14} {:<16} {:<22} worst {:<24} mean x{:<7.3} PI {:>+8.2} %  added {:>6.1} kg  {}",
                a.name,
                lc.name,
                truncate(&devices_label, 22),
                worst,
                mean,
                value.pi_percent,
                added,
                match (verdict.stable, verdict.max_floquet_multiplier) {
                    (true, Some(mu)) => format!("stable (Floquet |μ|max {mu:.4})"),
                    (true, None) => format!(
                        "stable (ζmin {:.4})",
                        verdict.min_damping_ratio.unwrap_or(f64::NAN)
                    ),
                    (false, _) => format!("UNSTABLE ({} poles)", verdict.unstable.len()),
                }
            ));
            records.push(HarmonicRecord {
                load_case: lc.name.clone(),
                devices: c.label.clone(),
                freq_hz,
                sensors,
                j: value.j,
                j0: value.j0,
                pi_percent: value.pi_percent,
                added_mass_kg: added,
                parameters,
                stability: StabilitySummary {
                    stable: verdict.stable,
                    min_damping_ratio: verdict.min_damping_ratio,
                    unstable_poles: verdict.unstable.clone(),
                    max_floquet_multiplier: verdict.max_floquet_multiplier,
                },
                harmonic_balance: balance,
            });
        }
    }
    Ok((records, table))
}

/// J and PI over the values of a family plant's parameter: at each value the frequency response
/// is interpolated between the grid's plants (`PlantFamily::frequency_response`) and every
/// configuration's loop is closed on it.
fn parameter_study(
    model: &Model,
    a: &Analysis,
    built: &Built,
    values: &[f64],
    lines: &mut Vec<String>,
) -> Result<(Vec<ParameterRecord>, CsvTable), RunError> {
    use rotorvib_ss::LoopBlocks;
    let family = model.family.as_ref().expect("validated: a family plant");
    let ferr = |e: String| RunError::Objective {
        analysis: a.name.clone(),
        reason: e,
    };
    let sensor_rows: Vec<usize> = model.sensors.iter().map(|s| s.output).collect();
    let nz = sensor_rows.len();
    let m = model.plant.n_inputs();
    let (base, sets) = configs(model, a);
    let mut all = vec![base];
    all.extend(sets);
    let layouts: Vec<crate::loops::Layout> = all
        .iter()
        .map(|c| crate::loops::Layout::new(model, &c.members))
        .collect();
    let mut table = CsvTable::new([
        "load_case",
        "devices",
        family.parameter(),
        "freq_hz",
        "j",
        "j0",
        "pi_percent",
    ]);
    let mut records = Vec::new();
    for &lci in &a.load_cases {
        let lc = &model.load_cases[lci];
        let w = load_vector(lc, m);
        let om = lc.omega_rad_s;
        let mut worst_pi: Vec<(f64, f64)> = vec![(f64::NEG_INFINITY, 0.0); all.len()];
        for &v in values {
            let g = family
                .frequency_response(v, &[om], &model.family_eval)
                .map_err(|e| ferr(e.to_string()))?;
            let warnings: Vec<String> = g.warnings.iter().map(|w| w.to_string()).collect();
            let g = &g.value[0];
            let index = sensor_weights_at(model, om, a)?;
            let mut j0 = f64::NAN;
            for (ci, (c, layout)) in all.iter().zip(&layouts).enumerate() {
                let rows: Vec<usize> = sensor_rows
                    .iter()
                    .chain(&layout.y_outputs)
                    .copied()
                    .collect();
                let cols: Vec<usize> = (0..m).chain(layout.u_inputs.iter().copied()).collect();
                let sub = faer::Mat::from_fn(rows.len(), cols.len(), |i, j| g[(rows[i], cols[j])]);
                let blocks = LoopBlocks::split(sub.as_ref(), nz, m);
                let k = crate::loops::k_total(model, layout, &built.refs(&c.members), om)
                    .map_err(|e| loop_err(a, e))?;
                let r = blocks
                    .close(k.as_ref(), &w, om)
                    .map_err(|e| loop_err(a, e.into()))?;
                let jz = index
                    .quadratic_form(&r.z)
                    .map_err(|e| ferr(e.to_string()))?;
                if ci == 0 {
                    j0 = jz;
                }
                let cost = parameter_cost(
                    model,
                    &c.treatments,
                    |i| Some(built.parameters(i)),
                    |_, _| false,
                );
                let j = jz + cost;
                let pi = rotorvib_objective::pi_percent(j, j0);
                if pi > worst_pi[ci].0 {
                    worst_pi[ci] = (pi, v);
                }
                let label = if c.label.is_empty() {
                    "nominal".to_string()
                } else {
                    c.label.join("+")
                };
                table.rows.push(vec![
                    CsvCell::Text(lc.name.clone()),
                    CsvCell::Text(label),
                    CsvCell::Real(v),
                    CsvCell::Real(om / (2.0 * PI)),
                    CsvCell::Real(j),
                    CsvCell::Real(j0),
                    CsvCell::Real(pi),
                ]);
                records.push(ParameterRecord {
                    load_case: lc.name.clone(),
                    devices: c.label.clone(),
                    parameter: family.parameter().to_string(),
                    value: v,
                    freq_hz: om / (2.0 * PI),
                    j,
                    j0,
                    pi_percent: pi,
                    warnings: warnings.clone(),
                });
            }
            for w in &warnings {
                lines.push(format!(
                    "{:<14} warning at {} = {v}: {w}",
                    a.name,
                    family.parameter()
                ));
            }
        }
        for (c, (pi, v)) in all.iter().zip(&worst_pi).skip(1) {
            lines.push(format!(
                "{:<14} {:<16} {:<22} worst PI {:>+8.2} % at {} = {v}",
                a.name,
                lc.name,
                truncate(&c.label.join("+"), 22),
                pi,
                family.parameter()
            ));
        }
    }
    Ok((records, table))
}

/// A closed-loop verdict as reported in a harmonic record.
struct Verdict {
    stable: bool,
    min_damping_ratio: Option<f64>,
    unstable: Vec<[f64; 2]>,
    max_floquet_multiplier: Option<f64>,
}

impl From<&rotorvib_ss::Stability> for Verdict {
    fn from(s: &rotorvib_ss::Stability) -> Self {
        Verdict {
            stable: s.stable,
            min_damping_ratio: s.min_damping_ratio,
            unstable: s
                .unstable
                .iter()
                .map(|p| [p.value.re, p.value.im])
                .collect(),
            max_floquet_multiplier: None,
        }
    }
}

/// The response at the sensors of a configuration whose set holds the periodic device `pdi`:
/// the frequency-response members are closed as K(ν) at every harmonic ν = ω + 2nΩ, the
/// periodic device by harmonic balance on that loop (`rotorvib_devices::harmonic_response`).
/// `l` measures the sensors, then the periodic device's terminals.
#[allow(clippy::too_many_arguments)]
fn periodic_response(
    model: &Model,
    a: &Analysis,
    frf: &FrequencyResponse,
    built: &Built,
    l: &ClosedLoop,
    c: &Config,
    pdi: usize,
    w: &[c64],
    omega_rad_s: f64,
) -> Result<(Vec<c64>, HarmonicBalance), RunError> {
    use rotorvib_devices::{HarmonicConfig, PlantBlocks, ZeroHarmonicPolicy, harmonic_response};
    let dev = built.periodic[pdi].as_deref().expect("a periodic device");
    let refs = built.refs(&c.members);
    let nz = model.sensors.len();
    let ties = &model.devices[pdi].recipe.ties;
    let nt = ties.len();
    let m = model.plant.n_inputs();
    let mut rhs = vec![w.to_vec()];
    for &(_, input) in ties {
        let mut e = vec![c64::new(0.0, 0.0); m];
        e[input] = c64::new(1.0, 0.0);
        rhs.push(e);
    }
    // The loop's blocks at ν ≥ 0 with the load as the single exogenous input: only n = 0 carries
    // it, so G_zw W suffices.
    let plant = |nu: f64| -> Result<PlantBlocks, LoopError> {
        let r = l.responses(model, &refs, &rhs, nu)?;
        let conv: Vec<c64> = ties
            .iter()
            .map(|&(o, _)| {
                let q = model.plant.outputs()[o].quantity;
                q.conversion_factor(crate::loops::displacement_of(q), nu)
            })
            .collect::<Result<_, _>>()?;
        Ok(PlantBlocks {
            g_zw: faer::Mat::from_fn(nz, 1, |i, _| r[0][i]),
            g_zu: faer::Mat::from_fn(nz, nt, |i, j| r[1 + j][i]),
            g_yw: faer::Mat::from_fn(nt, 1, |i, _| r[0][nz + i] * conv[i]),
            g_yu: faer::Mat::from_fn(nt, nt, |i, j| r[1 + j][nz + i] * conv[i]),
        })
    };
    let free_free = frf
        .poles()
        .iter()
        .any(|p| p.value.norm() < model.rigid_body_threshold_rad_s);
    let config = HarmonicConfig {
        max_harmonics: 4 * model.rotor.blades as usize + 24,
        rel_tol: 1e-9,
        zero_harmonic: if free_free {
            ZeroHarmonicPolicy::FreeFree
        } else {
            ZeroHarmonicPolicy::Evaluate
        },
    };
    let r = harmonic_response(dev, &plant, omega_rad_s, &[c64::new(1.0, 0.0)], &config).map_err(
        |e| RunError::Objective {
            analysis: a.name.clone(),
            reason: format!(
                "harmonic closure of device '{}': {e}",
                model.devices[pdi].recipe.name
            ),
        },
    )?;
    let balance = HarmonicBalance {
        harmonics: r.harmonics,
        converged: r.converged,
        last_relative_change: r.last_relative_change,
        zero_harmonic: r.zero_harmonic.map(|z| {
            format!(
                "n = {}: {}",
                z.n,
                match z.policy {
                    ZeroHarmonicPolicy::FreeFree =>
                        "free-free plant, rigid-body offset fixed to zero",
                    ZeroHarmonicPolicy::Evaluate => "static compliance evaluated",
                }
            )
        }),
    };
    Ok((r.z_at_omega, balance))
}

/// Floquet stability of a configuration with the periodic device `pdi`: the frequency-response
/// members closed from their realizations, the periodic device integrated over its period.
/// Multipliers whose exponent ln(μ)/T lies below the rigid-body threshold (rigid-body modes,
/// the integrators of derivative channels) are left out of the verdict, as poles are.
fn periodic_stability(
    model: &Model,
    a: &Analysis,
    built: &Built,
    c: &Config,
    pdi: usize,
    omega_rad_s: f64,
) -> Result<Verdict, RunError> {
    use rotorvib_devices::{FloquetConfig, floquet_multipliers};
    let mut with_p = c.members.clone();
    with_p.push(pdi);
    let layout = crate::loops::Layout::new(model, &with_p);
    let (cl, _) =
        crate::loops::closed_loop_system(model, &layout, &built.refs(&c.members), omega_rad_s)
            .map_err(|e| loop_err(a, e))?;
    let (_, ty, _) = layout
        .terminals
        .iter()
        .find(|(i, _, _)| *i == pdi)
        .expect("the periodic device is in the layout");
    let rows: Vec<usize> = ty.iter().map(|&p| 3 * p).collect();
    let ties = &model.devices[pdi].recipe.ties;
    let plant = &model.plant;
    let outputs: Vec<rotorvib_ss::Channel> = ties
        .iter()
        .map(|&(o, _)| {
            rotorvib_ss::Channel::new(
                format!("{}.displacement", plant.outputs()[o].name),
                Quantity::Displacement,
            )
        })
        .collect();
    let ss = rotorvib_ss::StateSpace::new(
        cl.a().clone(),
        cl.b().clone(),
        faer::Mat::from_fn(rows.len(), cl.n_states(), |i, j| cl.c()[(rows[i], j)]),
        faer::Mat::from_fn(rows.len(), plant.n_inputs(), |i, j| cl.d()[(rows[i], j)]),
        plant.inputs().to_vec(),
        outputs,
    )
    .map_err(|e| RunError::Plant {
        analysis: a.name.clone(),
        source: e,
    })?;
    let inputs: Vec<usize> = ties.iter().map(|t| t.1).collect();
    let outs: Vec<usize> = (0..ties.len()).collect();
    let dev = built.periodic[pdi].as_deref().expect("a periodic device");
    let f = floquet_multipliers(
        &ss,
        &inputs,
        &outs,
        dev,
        &FloquetConfig {
            min_steps: 256,
            max_step_norm: 0.25,
        },
    )
    .map_err(|e| RunError::Objective {
        analysis: a.name.clone(),
        reason: format!(
            "Floquet check of device '{}': {e}",
            model.devices[pdi].recipe.name
        ),
    })?;
    let t = f.period_s;
    let mut max_mu = 0.0f64;
    let mut unstable = Vec::new();
    for mu in &f.multipliers {
        let exponent = c64::new(mu.norm().ln() / t, mu.arg() / t);
        if exponent.norm() < model.rigid_body_threshold_rad_s {
            continue;
        }
        max_mu = max_mu.max(mu.norm());
        if mu.norm() >= 1.0 {
            unstable.push([exponent.re, exponent.im]);
        }
    }
    Ok(Verdict {
        stable: unstable.is_empty(),
        min_damping_ratio: None,
        unstable,
        max_floquet_multiplier: Some(max_mu),
    })
}

fn tune(
    model: &Model,
    a: &Analysis,
    t: &crate::model::TuneSpec,
    frf: &FrequencyResponse,
    opts: &RunOptions,
    lines: &mut Vec<String>,
) -> Result<(TuningSummary, CsvTable), RunError> {
    use crate::tuning::{
        AttachedDevice, LoadCase as TLoad, LoopPartition, PlantBlocks, RotorSpeedBand,
        TuningConfig, TuningObjective, TuningProblem, TuningSetup, TuningVariable, VariableScale,
    };
    use rotorvib_objective::optimize::{
        GridSpacing, MultiStartConfig, NelderMeadConfig, ScalarConfig,
    };
    let terr = |e: crate::tuning::TuningError| RunError::Objective {
        analysis: a.name.clone(),
        reason: e.to_string(),
    };
    let set = &model.device_sets[t.set];
    let mut members = model.fixtures();
    members.extend(&set.members);
    let layout = crate::loops::Layout::new(model, &members);
    let m = model.plant.n_inputs();
    let sensor_rows: Vec<usize> = model.sensors.iter().map(|s| s.output).collect();
    let partition = LoopPartition {
        z_outputs: sensor_rows.clone(),
        y_outputs: layout.y_outputs.clone(),
        w_inputs: (0..m).collect(),
        u_inputs: layout.u_inputs.clone(),
    };
    let omega0 = model.load_cases[a.load_cases[0]].omega_rad_s;
    let objective = match (&t.over_parameter, t.robust) {
        (Some((values, worst)), _) => TuningObjective::Parameter {
            values: values.clone(),
            omega_rad_s: omega0,
            statistic: if *worst {
                rotorvib_objective::BandStatistic::WorstCase
            } else {
                rotorvib_objective::BandStatistic::Mean
            },
        },
        (None, robust) => match robust {
            None => TuningObjective::SingleFrequency {
                omega_rad_s: omega0,
            },
            Some((h, n, worst)) => TuningObjective::RotorSpeed(RotorSpeedBand {
                nominal_rad_s: model.rotor.omega_rad_s,
                relative_halfwidth: h,
                harmonic: omega0 / model.rotor.omega_rad_s,
                samples: n,
                statistic: if worst {
                    rotorvib_objective::BandStatistic::WorstCase
                } else {
                    rotorvib_objective::BandStatistic::Mean
                },
            }),
        },
    };
    let plant = match &t.over_parameter {
        None => {
            let omegas = objective.omegas_rad_s().map_err(terr)?;
            PlantBlocks::evaluate(&model.plant, frf, &partition, &omegas, opts.parallelism)
                .map_err(terr)?
        }
        Some((values, _)) => {
            // One plant per parameter value, interpolated from the family at ω₀.
            let family = model.family.as_ref().expect("validated: a family plant");
            let rows: Vec<usize> = partition
                .z_outputs
                .iter()
                .chain(&partition.y_outputs)
                .copied()
                .collect();
            let cols: Vec<usize> = partition
                .w_inputs
                .iter()
                .chain(&partition.u_inputs)
                .copied()
                .collect();
            let factors: Vec<c64> = partition
                .y_outputs
                .iter()
                .map(|&o| {
                    model.plant.outputs()[o]
                        .quantity
                        .conversion_factor(Quantity::Displacement, omega0)
                })
                .collect::<Result<_, _>>()
                .map_err(|e| RunError::Plant {
                    analysis: a.name.clone(),
                    source: e,
                })?;
            let mut blocks = Vec::with_capacity(values.len());
            for &v in values {
                let g = family
                    .frequency_response(v, &[omega0], &model.family_eval)
                    .map_err(|e| RunError::Objective {
                        analysis: a.name.clone(),
                        reason: e.to_string(),
                    })?;
                for w in &g.warnings {
                    lines.push(format!(
                        "{:<14} warning at {} = {v}: {w}",
                        a.name,
                        family.parameter()
                    ));
                }
                let sub = faer::Mat::from_fn(rows.len(), cols.len(), |i, j| {
                    g.value[0][(rows[i], cols[j])]
                });
                let mut b = rotorvib_ss::LoopBlocks::split(
                    sub.as_ref(),
                    partition.z_outputs.len(),
                    partition.w_inputs.len(),
                );
                crate::tuning::scale_terminal_rows(&mut b, &factors).map_err(terr)?;
                blocks.push(b);
            }
            PlantBlocks::from_blocks(vec![omega0; values.len()], blocks).map_err(terr)?
        }
    };
    let mut devices = Vec::new();
    for (di, ty, tu) in &layout.terminals {
        devices.push(AttachedDevice {
            name: model.devices[*di].recipe.name.clone(),
            device: model.devices[*di]
                .recipe
                .build(model.rotor.omega_rad_s)
                .map_err(|e| RunError::Objective {
                    analysis: a.name.clone(),
                    reason: e.to_string(),
                })?,
            terminal_rows: ty.clone(),
            force_columns: tu.clone(),
        });
    }
    let variables = t
        .variables
        .iter()
        .map(|(di, p, lo, hi, start, log)| TuningVariable {
            device: layout
                .terminals
                .iter()
                .position(|(i, _, _)| i == di)
                .expect("tuned devices are in the loop"),
            parameter: p.clone(),
            lower: *lo,
            upper: *hi,
            start: *start,
            scale: if *log {
                VariableScale::Logarithmic
            } else {
                VariableScale::Linear
            },
        })
        .collect();
    let nc = a.load_cases.len() as f64;
    let cases = a
        .load_cases
        .iter()
        .map(|&i| TLoad {
            name: model.load_cases[i].name.clone(),
            weight: 1.0 / nc,
            load: load_vector(&model.load_cases[i], m),
        })
        .collect();
    let weights: Vec<f64> = model.sensors.iter().map(|s| s.weight).collect();
    let oerr = |e: rotorvib_objective::ObjectiveError| RunError::Objective {
        analysis: a.name.clone(),
        reason: e.to_string(),
    };
    // R over the tuned variables; costs on untuned parameters of the set are a constant of J.
    let tuned_cost = |di: usize, p: &str| {
        model
            .parameter_costs
            .iter()
            .find(|c| c.device == di && c.parameter == p)
    };
    let costs: Vec<rotorvib_objective::ParameterCost> = t
        .variables
        .iter()
        .map(|(di, p, ..)| {
            let c = tuned_cost(*di, p);
            rotorvib_objective::ParameterCost {
                name: format!("{}.{p}", model.devices[*di].recipe.name),
                weight: c.map_or(0.0, |c| c.weight),
                reference: c.map_or(1.0, |c| c.reference),
            }
        })
        .collect();
    let is_tuned = |di: usize, p: &str| t.variables.iter().any(|(d, q, ..)| *d == di && q == p);
    let sensor_filters = if model.sensors.iter().any(|s| s.iso_weighting.is_some()) {
        model
            .sensors
            .iter()
            .map(|s| s.iso_weighting.map(|w| w.filter()))
            .collect()
    } else {
        Vec::new()
    };
    let setup = TuningSetup {
        plant,
        objective,
        cases,
        devices,
        sensor_weights: SensorWeights::diagonal(&weights).map_err(oerr)?,
        sensor_filters,
        parameter_weights: ParameterWeights::diagonal(&costs).map_err(oerr)?,
        variables,
    };
    let mut problem = TuningProblem::new(setup).map_err(terr)?;
    let config = TuningConfig {
        multi_start: MultiStartConfig {
            starts: t.starts,
            seed: 20_261_213,
            local: NelderMeadConfig::default(),
        },
        scalar: ScalarConfig {
            grid_points: 61,
            spacing: GridSpacing::Linear,
            x_tolerance: 1e-10,
            max_evaluations: 2000,
        },
    };
    let mut report = problem.tune(&config).map_err(terr)?;
    let constant = parameter_cost(
        model,
        &set.members,
        |i| {
            let k = layout.terminals.iter().position(|(d, _, _)| *d == i)?;
            Some(problem.devices()[k].device.parameters())
        },
        is_tuned,
    );
    report.j += constant;
    report.j_start += constant;
    report.pi_percent = rotorvib_objective::pi_percent(report.j, report.j0);
    let parameters: Vec<TunedValue> = report
        .parameters
        .iter()
        .map(|p| TunedValue {
            device: p.device_name.clone(),
            name: p.name.clone(),
            unit: p.unit.to_string(),
            value: p.value,
            start: p.start,
            lower: p.lower,
            upper: p.upper,
        })
        .collect();
    let mut table = CsvTable::new([
        "device",
        "parameter",
        "unit",
        "start",
        "optimum",
        "lower",
        "upper",
    ]);
    for p in &parameters {
        table.rows.push(vec![
            CsvCell::Text(p.device.clone()),
            CsvCell::Text(p.name.clone()),
            CsvCell::Text(p.unit.clone()),
            CsvCell::Real(p.start),
            CsvCell::Real(p.value),
            CsvCell::Real(p.lower),
            CsvCell::Real(p.upper),
        ]);
    }
    let objective = match (&t.over_parameter, t.robust) {
        (Some((values, worst)), _) => format!(
            "parameter {} over {} values in [{}, {}] ({})",
            model.family.as_ref().map_or("", |f| f.parameter()),
            values.len(),
            values.first().copied().unwrap_or(f64::NAN),
            values.last().copied().unwrap_or(f64::NAN),
            if *worst { "worst case" } else { "mean" }
        ),
        (None, robust) => match robust {
            None => "single-frequency".to_string(),
            Some((h, n, worst)) => format!(
                "rotor-speed-band ±{:.1} % ({n} speeds, {})",
                h * 100.0,
                if worst { "worst case" } else { "mean" }
            ),
        },
    };
    lines.push(format!(
        "{:<14} tuned {:<16} {} evaluations{}  PI {:+.2} % (start {:+.2} %)  added {:.1} kg  {}",
        a.name,
        set.name,
        report.evaluations,
        if report.failed_evaluations > 0 {
            format!(" ({} failed)", report.failed_evaluations)
        } else {
            String::new()
        },
        report.pi_percent,
        rotorvib_objective::pi_percent(report.j_start, report.j0),
        report.added_mass_kg,
        parameters
            .iter()
            .map(|p| format!("{}.{} = {:.5e}", p.device, p.name, p.value))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    Ok((
        TuningSummary {
            device_set: set.name.clone(),
            objective,
            parameters,
            j: report.j,
            j0: report.j0,
            j_start: report.j_start,
            pi_percent: report.pi_percent,
            added_mass_kg: report.added_mass_kg,
            evaluations: report.evaluations,
            failed_evaluations: report.failed_evaluations,
            converged: report.converged,
            method: format!("{:?}", report.method),
        },
        table,
    ))
}

fn rpm(
    model: &Model,
    a: &Analysis,
    frf: &FrequencyResponse,
    built: &mut Built,
    halfwidth: f64,
    samples: usize,
) -> Result<(Vec<RpmRecord>, CsvTable), RunError> {
    let sensor_rows: Vec<usize> = model.sensors.iter().map(|s| s.output).collect();
    let (base, sets) = configs(model, a);
    let omega0 = model.rotor.omega_rad_s;
    let mut records = Vec::new();
    let mut table = CsvTable::new([
        "load_case",
        "devices",
        "rpm",
        "freq_hz",
        "j",
        "j0",
        "pi_percent",
    ]);
    let base_loop =
        ClosedLoop::new(model, frf, &base.members, &sensor_rows).map_err(|e| loop_err(a, e))?;
    let set_loops: Vec<ClosedLoop> = sets
        .iter()
        .map(|c| ClosedLoop::new(model, frf, &c.members, &sensor_rows).map_err(|e| loop_err(a, e)))
        .collect::<Result<_, _>>()?;
    for &lci in &a.load_cases {
        let lc = &model.load_cases[lci];
        let per_rev = lc.omega_rad_s / omega0;
        let w = load_vector(lc, model.plant.n_inputs());
        for k in 0..samples {
            let omega_rotor =
                omega0 * (1.0 - halfwidth + 2.0 * halfwidth * k as f64 / (samples - 1) as f64);
            let om = per_rev * omega_rotor;
            // Devices that turn with the rotor follow its speed.
            for d in built.devices.iter_mut().flatten() {
                if d.parameters()
                    .iter()
                    .any(|p| p.name == crate::tuning::ROTOR_SPEED_PARAMETER)
                {
                    d.set_parameter(crate::tuning::ROTOR_SPEED_PARAMETER, omega_rotor)
                        .map_err(|e| RunError::Objective {
                            analysis: a.name.clone(),
                            reason: e.to_string(),
                        })?;
                }
            }
            let (z0, _) = base_loop
                .response(model, &built.refs(&base.members), &w, om)
                .map_err(|e| loop_err(a, e))?;
            let index = PerformanceIndex::new_flat(
                sensor_weights_at(model, om, a)?,
                ParameterWeights::zero(0),
                &[1.0],
                &z0,
            )
            .map_err(|e| RunError::Objective {
                analysis: a.name.clone(),
                reason: e.to_string(),
            })?;
            let mut push = |label: String, z: &[c64], cost: f64| -> Result<(), RunError> {
                let mut v = index
                    .evaluate_flat(z, &[])
                    .map_err(|e| RunError::Objective {
                        analysis: a.name.clone(),
                        reason: e.to_string(),
                    })?;
                v.j += cost;
                v.pi_percent = rotorvib_objective::pi_percent(v.j, v.j0);
                let rpm = omega_rotor * 60.0 / (2.0 * PI);
                table.rows.push(vec![
                    CsvCell::Text(lc.name.clone()),
                    CsvCell::Text(label.clone()),
                    CsvCell::Real(rpm),
                    CsvCell::Real(om / (2.0 * PI)),
                    CsvCell::Real(v.j),
                    CsvCell::Real(v.j0),
                    CsvCell::Real(v.pi_percent),
                ]);
                records.push(RpmRecord {
                    load_case: lc.name.clone(),
                    devices: label,
                    rpm,
                    freq_hz: om / (2.0 * PI),
                    j: v.j,
                    j0: v.j0,
                    pi_percent: v.pi_percent,
                });
                Ok(())
            };
            push("nominal".into(), &z0, 0.0)?;
            for (c, l) in sets.iter().zip(&set_loops) {
                let (z, _) = l
                    .response(model, &built.refs(&c.members), &w, om)
                    .map_err(|e| loop_err(a, e))?;
                let cost = parameter_cost(
                    model,
                    &c.treatments,
                    |i| Some(built.parameters(i)),
                    |_, _| false,
                );
                push(c.label.join("+"), &z, cost)?;
            }
        }
    }
    // Back to the nominal rotor speed.
    for d in built.devices.iter_mut().flatten() {
        if d.parameters()
            .iter()
            .any(|p| p.name == crate::tuning::ROTOR_SPEED_PARAMETER)
        {
            let _ = d.set_parameter(crate::tuning::ROTOR_SPEED_PARAMETER, omega0);
        }
    }
    Ok((records, table))
}

/// Performance outputs and device internal accelerations at one frequency.
type Responses = (Vec<c64>, Vec<c64>);

fn truncate(s: &str, n: usize) -> String {
    if s.chars().count() <= n {
        s.to_string()
    } else {
        let mut t: String = s.chars().take(n - 1).collect();
        t.push('…');
        t
    }
}

fn sweep(
    model: &Model,
    a: &Analysis,
    frf: &FrequencyResponse,
    built: &Built,
    (omegas, outputs, normalize_by): (&[f64], &[usize], Option<usize>),
    opts: &RunOptions,
    progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<(SweepSummary, CsvTable, SweepData), RunError> {
    let plant = &model.plant;
    let mut data = SweepData {
        analysis: a.name.clone(),
        freq_hz: omegas.iter().map(|w| w / (2.0 * PI)).collect(),
        curves: Vec::new(),
    };
    let (base, sets) = configs(model, a);
    let mut table = CsvTable::new([
        "load_case",
        "devices",
        "freq_hz",
        "channel",
        "re",
        "im",
        "abs",
    ]);
    let mut peaks = Vec::new();
    // With normalize_by, every other recorded output of the reference's quantity is also divided
    // by it (the seat's acceleration over the floor's: the transmissibility of Figs. 9–12).
    let ratio_outputs: Vec<usize> = match normalize_by {
        Some(pos) => (0..outputs.len())
            .filter(|&i| {
                i != pos
                    && plant.outputs()[outputs[i]].quantity
                        == plant.outputs()[outputs[pos]].quantity
            })
            .collect(),
        None => Vec::new(),
    };
    let mut all = vec![base];
    all.extend(sets);
    for c in &all {
        let l = ClosedLoop::new(model, frf, &c.members, outputs).map_err(|e| loop_err(a, e))?;
        let refs = built.refs(&c.members);
        let label = if c.label.is_empty() {
            "nominal".to_string()
        } else {
            c.label.join("+")
        };
        // Internal outputs of every device in the configuration (occupant body parts, beaters).
        let internals: Vec<(usize, String)> = c
            .members
            .iter()
            .flat_map(|&di| {
                built
                    .lti(di)
                    .internal_outputs()
                    .into_iter()
                    .map(move |n| (di, format!("{}.{n}.az", model.devices[di].recipe.name)))
            })
            .collect();
        for &lci in &a.load_cases {
            let lc = &model.load_cases[lci];
            let w = load_vector(lc, plant.n_inputs());
            let per_freq: Vec<Result<Responses, RunError>> = {
                let eval = |&om: &f64| -> Result<Responses, RunError> {
                    let (z, y) = l
                        .response(model, &refs, &w, om)
                        .map_err(|e| loop_err(a, e))?;
                    let mut acc = Vec::new();
                    for &di in &c.members {
                        if built.lti(di).internal_outputs().is_empty() {
                            continue;
                        }
                        let yd = l
                            .terminal_displacements(model, di, &y, om)
                            .map_err(|e| loop_err(a, e))?;
                        let x = built.lti(di).internal_motion(om, &yd).map_err(|e| {
                            RunError::Objective {
                                analysis: a.name.clone(),
                                reason: format!("device '{}': {e}", model.devices[di].recipe.name),
                            }
                        })?;
                        acc.extend(x.into_iter().map(|v| v * (-om * om)));
                    }
                    // Internal outputs relative to the reference channel (Figs. 9–12).
                    if let Some(pos) = normalize_by {
                        let r = z[pos];
                        if r.norm() == 0.0 {
                            return Err(RunError::Objective {
                                analysis: a.name.clone(),
                                reason: format!(
                                    "normalize_by channel '{}' is exactly zero at {} rad/s",
                                    plant.outputs()[outputs[pos]].name,
                                    om
                                ),
                            });
                        }
                        let ratios: Vec<c64> = acc.iter().map(|v| v / r).collect();
                        acc.extend(ratios);
                        // Recorded outputs of the reference's quantity (seat to floor).
                        acc.extend(ratio_outputs.iter().map(|&i| z[i] / r));
                    }
                    progress(Progress::Step { n: 1 });
                    Ok((z, acc))
                };
                match opts.parallelism {
                    Parallelism::Sequential => omegas.iter().map(eval).collect(),
                    Parallelism::Rayon => omegas.par_iter().map(eval).collect(),
                }
            };
            let reference = normalize_by.map(|pos| plant.outputs()[outputs[pos]].name.clone());
            let names: Vec<String> = outputs
                .iter()
                .map(|&o| plant.outputs()[o].name.clone())
                .chain(internals.iter().map(|(_, n)| n.clone()))
                .chain(
                    reference
                        .iter()
                        .flat_map(|r| internals.iter().map(move |(_, n)| format!("{n}/{r}"))),
                )
                .chain(reference.iter().flat_map(|r| {
                    ratio_outputs
                        .iter()
                        .map(move |&i| format!("{}/{r}", plant.outputs()[outputs[i]].name))
                }))
                .collect();
            let first = data.curves.len();
            for (i, n) in names.iter().enumerate() {
                let internal = i >= outputs.len();
                let ratio = i >= outputs.len() + internals.len();
                data.curves.push(SweepCurve {
                    devices: label.clone(),
                    load_case: lc.name.clone(),
                    channel: n.clone(),
                    quantity: if ratio {
                        Quantity::Signal
                    } else if internal {
                        Quantity::Acceleration
                    } else {
                        plant.outputs()[outputs[i]].quantity
                    },
                    axis: if internal {
                        "z".to_string()
                    } else {
                        model.output_axes[outputs[i]].clone()
                    },
                    internal,
                    values: Vec::with_capacity(omegas.len()),
                });
            }
            let mut best = vec![(0.0f64, 0.0f64); names.len()];
            for (k, r) in per_freq.into_iter().enumerate() {
                let (z, acc) = r?;
                let f_hz = omegas[k] / (2.0 * PI);
                for (i, v) in z.iter().chain(&acc).enumerate() {
                    data.curves[first + i].values.push(*v);
                    if v.norm() > best[i].0 {
                        best[i] = (v.norm(), f_hz);
                    }
                    table.rows.push(vec![
                        CsvCell::Text(lc.name.clone()),
                        CsvCell::Text(label.clone()),
                        CsvCell::Real(f_hz),
                        CsvCell::Text(names[i].clone()),
                        CsvCell::Real(v.re),
                        CsvCell::Real(v.im),
                        CsvCell::Real(v.norm()),
                    ]);
                }
            }
            for (i, n) in names.iter().enumerate() {
                peaks.push(SweepPeak {
                    load_case: lc.name.clone(),
                    devices: label.clone(),
                    channel: n.clone(),
                    peak: best[i].0,
                    at_hz: best[i].1,
                });
            }
        }
    }
    Ok((
        SweepSummary {
            freq_lo_hz: omegas.first().copied().unwrap_or(0.0) / (2.0 * PI),
            freq_hi_hz: omegas.last().copied().unwrap_or(0.0) / (2.0 * PI),
            points: omegas.len(),
            peaks,
        },
        table,
        data,
    ))
}

fn stability_table(
    model: &Model,
    a: &Analysis,
    frf: &FrequencyResponse,
) -> Result<(StabilityDetail, CsvTable), RunError> {
    let all: Vec<c64> = frf.poles().iter().map(|p| p.value).collect();
    let flight = crate::loops::flight_poles(model, &model.plant).map_err(|e| loop_err(a, e))?;
    let is_flight = |p: &c64| {
        flight
            .iter()
            .any(|f| (f - p).norm() <= 1e-8 * p.norm().max(1.0))
    };
    let poles: Vec<c64> = all.iter().copied().filter(|p| !is_flight(p)).collect();
    let v = stability(&poles, model.rigid_body_threshold_rad_s);
    let mut table = CsvTable::new([
        "re_rad_s",
        "im_rad_s",
        "natural_freq_hz",
        "damping_ratio",
        "class",
    ]);
    for p in rotorvib_ss::damp(&all, model.rigid_body_threshold_rad_s) {
        table.rows.push(vec![
            CsvCell::Real(p.value.re),
            CsvCell::Real(p.value.im),
            CsvCell::Real(p.natural_freq_hz),
            CsvCell::Real(p.damping_ratio),
            CsvCell::Text(
                if is_flight(&p.value) {
                    "flight"
                } else {
                    match p.class {
                        rotorvib_ss::PoleClass::RigidBody => "rigid-body",
                        rotorvib_ss::PoleClass::Elastic => "elastic",
                    }
                }
                .into(),
            ),
        ]);
    }
    Ok((
        StabilityDetail {
            stable: v.stable,
            min_damping_ratio: v.min_damping_ratio,
            least_damped_freq_hz: v.least_damped.map(|p| p.natural_freq_hz),
            unstable_poles: v
                .unstable
                .iter()
                .map(|p| [p.value.re, p.value.im])
                .collect(),
            rigid_body_poles: v.rigid_body.len(),
            rigid_body_threshold_hz: model.rigid_body_threshold_rad_s / (2.0 * PI),
            flight_poles: flight.iter().map(|p| [p.re, p.im]).collect(),
        },
        table,
    ))
}
