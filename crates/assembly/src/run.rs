//! Running a validated [`Model`]: the analyses, their summary and their tables.
//!
//! Nothing here writes files: [`run`] returns the summary (serialisable to the `summary.json`
//! contract of DESIGN.md) and one table per analysis; the binary writes them atomically.

use crate::loops::{ClosedLoop, LoopError, closed_loop_poles};
use crate::model::{Analysis, AnalysisKind, LoadCase, Model};
use faer::c64;
use rayon::prelude::*;
use rotorvib_devices::Device;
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
    /// Unstable poles `[re, im]`, rad/s (empty when stable).
    pub unstable_poles: Vec<[f64; 2]>,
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
                let (s, table) = stability_table(model, &frf);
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
    devices: Vec<Box<dyn Device>>,
}

impl Built {
    fn new(model: &Model) -> Result<Self, RunError> {
        let devices = model
            .devices
            .iter()
            .map(|d| {
                d.recipe
                    .build(model.rotor.omega_rad_s)
                    .map_err(|e| RunError::Objective {
                        analysis: format!("device '{}'", d.recipe.name),
                        reason: e.to_string(),
                    })
            })
            .collect::<Result<_, _>>()?;
        Ok(Built { devices })
    }

    fn refs(&self, members: &[usize]) -> Vec<(usize, &dyn Device)> {
        members
            .iter()
            .map(|&i| (i, self.devices[i].as_ref()))
            .collect()
    }
}

/// One configuration of an analysis: the baseline (fixtures only) or fixtures + a device set.
struct Config {
    label: Vec<String>,
    members: Vec<usize>,
    treatments: Vec<usize>,
}

fn configs(model: &Model, a: &Analysis) -> (Config, Vec<Config>) {
    let fixtures = model.fixtures();
    let base = Config {
        label: Vec::new(),
        members: fixtures.clone(),
        treatments: Vec::new(),
    };
    let sets = a
        .device_sets
        .iter()
        .map(|&si| {
            let set = &model.device_sets[si];
            let mut members = fixtures.clone();
            members.extend(&set.members);
            Config {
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

fn harmonic(
    model: &Model,
    a: &Analysis,
    frf: &FrequencyResponse,
    built: &Built,
    lines: &mut Vec<String>,
) -> Result<(Vec<HarmonicRecord>, CsvTable), RunError> {
    let plant = &model.plant;
    let sensor_rows: Vec<usize> = model.sensors.iter().map(|s| s.output).collect();
    let weights: Vec<f64> = model.sensors.iter().map(|s| s.weight).collect();
    let w_sensors = SensorWeights::diagonal(&weights).map_err(|e| RunError::Objective {
        analysis: a.name.clone(),
        reason: e.to_string(),
    })?;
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
    let base_verdict = stability(&base_stab.0, model.rigid_body_threshold_rad_s);
    let mut set_loops = Vec::new();
    for c in &sets {
        let l =
            ClosedLoop::new(model, frf, &c.members, &sensor_rows).map_err(|e| loop_err(a, e))?;
        let (poles, eq) = closed_loop_poles(model, &l.layout, &built.refs(&c.members), stab_omega)
            .map_err(|e| loop_err(a, e))?;
        set_loops.push((l, stability(&poles, model.rigid_body_threshold_rad_s), eq));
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
        let index =
            PerformanceIndex::new_flat(w_sensors.clone(), ParameterWeights::zero(0), &[1.0], &z0)
                .map_err(|e| RunError::Objective {
                analysis: a.name.clone(),
                reason: e.to_string(),
            })?;
        let freq_hz = lc.omega_rad_s / (2.0 * PI);
        let mut cases: Vec<(&Config, Vec<c64>, &rotorvib_ss::Stability)> = Vec::new();
        if sets.is_empty() {
            cases.push((&base, z0.clone(), &base_verdict));
        }
        for (c, (l, verdict, _)) in sets.iter().zip(&set_loops) {
            let (z, _) = l
                .response(model, &built.refs(&c.members), &w, lc.omega_rad_s)
                .map_err(|e| loop_err(a, e))?;
            cases.push((c, z, verdict));
        }
        for (c, z, verdict) in cases {
            let value = index
                .evaluate_flat(&z, &[])
                .map_err(|e| RunError::Objective {
                    analysis: a.name.clone(),
                    reason: e.to_string(),
                })?;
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
                .map(|&i| built.devices[i].added_mass_kg())
                .fold(0.0, |s, m| s + m);
            let mut parameters = BTreeMap::new();
            for &i in &c.treatments {
                for p in built.devices[i].parameters() {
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
                if verdict.stable {
                    format!("stable (ζmin {:.4})", verdict.min_damping_ratio.unwrap_or(f64::NAN))
                } else {
                    format!("UNSTABLE ({} poles)", verdict.unstable.len())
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
                    unstable_poles: verdict
                        .unstable
                        .iter()
                        .map(|p| [p.value.re, p.value.im])
                        .collect(),
                },
            });
        }
    }
    Ok((records, table))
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
    let objective = match t.robust {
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
    };
    let omegas = objective.omegas_rad_s().map_err(terr)?;
    let plant = PlantBlocks::evaluate(&model.plant, frf, &partition, &omegas, opts.parallelism)
        .map_err(terr)?;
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
    let setup = TuningSetup {
        plant,
        objective,
        cases,
        devices,
        sensor_weights: SensorWeights::diagonal(&weights).map_err(|e| RunError::Objective {
            analysis: a.name.clone(),
            reason: e.to_string(),
        })?,
        parameter_weights: ParameterWeights::zero(t.variables.len()),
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
    let report = problem.tune(&config).map_err(terr)?;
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
    let objective = match t.robust {
        None => "single-frequency".to_string(),
        Some((h, n, worst)) => format!(
            "rotor-speed-band ±{:.1} % ({n} speeds, {})",
            h * 100.0,
            if worst { "worst case" } else { "mean" }
        ),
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
    let weights: Vec<f64> = model.sensors.iter().map(|s| s.weight).collect();
    let w_sensors = SensorWeights::diagonal(&weights).map_err(|e| RunError::Objective {
        analysis: a.name.clone(),
        reason: e.to_string(),
    })?;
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
            for d in built.devices.iter_mut() {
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
                w_sensors.clone(),
                ParameterWeights::zero(0),
                &[1.0],
                &z0,
            )
            .map_err(|e| RunError::Objective {
                analysis: a.name.clone(),
                reason: e.to_string(),
            })?;
            let mut push = |label: String, z: &[c64]| -> Result<(), RunError> {
                let v = index
                    .evaluate_flat(z, &[])
                    .map_err(|e| RunError::Objective {
                        analysis: a.name.clone(),
                        reason: e.to_string(),
                    })?;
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
            push("nominal".into(), &z0)?;
            for (c, l) in sets.iter().zip(&set_loops) {
                let (z, _) = l
                    .response(model, &built.refs(&c.members), &w, om)
                    .map_err(|e| loop_err(a, e))?;
                push(c.label.join("+"), &z)?;
            }
        }
    }
    // Back to the nominal rotor speed.
    for d in built.devices.iter_mut() {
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
                built.devices[di]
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
                        if built.devices[di].internal_outputs().is_empty() {
                            continue;
                        }
                        let yd = l
                            .terminal_displacements(model, di, &y, om)
                            .map_err(|e| loop_err(a, e))?;
                        let x = built.devices[di].internal_motion(om, &yd).map_err(|e| {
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

fn stability_table(model: &Model, frf: &FrequencyResponse) -> (StabilityDetail, CsvTable) {
    let poles: Vec<c64> = frf.poles().iter().map(|p| p.value).collect();
    let v = stability(&poles, model.rigid_body_threshold_rad_s);
    let mut table = CsvTable::new([
        "re_rad_s",
        "im_rad_s",
        "natural_freq_hz",
        "damping_ratio",
        "class",
    ]);
    for p in rotorvib_ss::damp(&poles, model.rigid_body_threshold_rad_s) {
        table.rows.push(vec![
            CsvCell::Real(p.value.re),
            CsvCell::Real(p.value.im),
            CsvCell::Real(p.natural_freq_hz),
            CsvCell::Real(p.damping_ratio),
            CsvCell::Text(
                match p.class {
                    rotorvib_ss::PoleClass::RigidBody => "rigid-body",
                    rotorvib_ss::PoleClass::Elastic => "elastic",
                }
                .into(),
            ),
        ]);
    }
    (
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
        },
        table,
    )
}
