//! Running a validated [`Model`]: the analyses, their summary and their tables.
//!
//! Nothing here writes files: [`run`] returns the summary (serialisable to the `summary.json`
//! contract of docs/outputs.md) and one table per analysis; the binary writes them atomically.

use crate::loops::LoopError;
use crate::model::{AnalysisKind, Model};
use rotorvib_io::CsvTable;
use rotorvib_ss::{FrequencyResponse, FrfOptions, Parallelism, SsError};
use serde::Serialize;
use thiserror::Error;

pub use crate::analysis::harmonic::{HarmonicBalance, HarmonicRecord, SensorRecord};
pub use crate::analysis::parameter::ParameterRecord;
pub use crate::analysis::rpm::RpmRecord;
pub use crate::analysis::stability::{StabilityDetail, StabilitySummary};
pub use crate::analysis::study::StudyRunner;
pub use crate::analysis::sweep::{SweepCurve, SweepData, SweepPeak, SweepSummary};
pub use crate::analysis::tune::{TunedValue, TuningSummary};
use crate::analysis::*;

pub mod report;
pub use report::{ReportItem, ReportOptions};

/// A run that could not complete. Causes are boxed to keep the error small; each stays the
/// [`std::error::Error::source`] of its variant.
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
    /// The performance index could not be formed (an invalid weight, a zero J₀).
    #[error("analysis '{analysis}': {source}")]
    Objective {
        /// The analysis.
        analysis: String,
        /// The cause.
        source: Box<rotorvib_objective::ObjectiveError>,
    },
    /// A tuning study failed.
    #[error("analysis '{analysis}': {source}")]
    Tuning {
        /// The analysis.
        analysis: String,
        /// The cause.
        source: Box<crate::tuning::TuningError>,
    },
    /// A device of the scenario could not be built.
    #[error("device '{device}': {source}")]
    Build {
        /// The device.
        device: String,
        /// The cause.
        source: Box<crate::devices::RecipeError>,
    },
    /// A device refused a value or failed to respond during an analysis (its internal motion,
    /// its harmonic closure, its Floquet check, a rotor speed it cannot follow).
    #[error("analysis '{analysis}': {what} of device '{device}': {source}")]
    Device {
        /// The analysis.
        analysis: String,
        /// The device.
        device: String,
        /// What was asked of it.
        what: &'static str,
        /// The cause.
        source: Box<rotorvib_devices::DeviceError>,
    },
    /// The harmonic closure of a periodic device failed.
    #[error("analysis '{analysis}': harmonic closure of device '{device}': {source}")]
    HarmonicClosure {
        /// The analysis.
        analysis: String,
        /// The device.
        device: String,
        /// The cause.
        source: Box<rotorvib_devices::HarmonicError<LoopError>>,
    },
    /// The plant family could not be evaluated at a parameter value.
    #[error("analysis '{analysis}': {source}")]
    Family {
        /// The analysis.
        analysis: String,
        /// The cause.
        source: Box<crate::family::FamilyError>,
    },
    /// A study cannot draw, run or summarise its samples (the reason names the sample and its
    /// drawn values where one failed).
    #[error("analysis '{analysis}': {reason}")]
    Study {
        /// The study analysis.
        analysis: String,
        /// What is wrong.
        reason: String,
    },
    /// A harmonic-control analysis cannot be set up or solved (the reason names the actuators).
    #[error("analysis '{analysis}': {reason}")]
    Control {
        /// The analysis.
        analysis: String,
        /// What is wrong.
        reason: String,
    },
    /// The run was cancelled ([`crate::cancel::request`]) while this analysis ran or before it
    /// started; nothing it computed is returned.
    #[error("analysis '{analysis}': interrupted")]
    Cancelled {
        /// The analysis that stopped.
        analysis: String,
    },
    /// A sweep's `normalize_by` channel is exactly zero at a frequency, so the ratios to it do
    /// not exist.
    #[error(
        "analysis '{analysis}': normalize_by channel '{channel}' is exactly zero at {omega_rad_s} rad/s"
    )]
    ZeroReference {
        /// The analysis.
        analysis: String,
        /// The reference channel.
        channel: String,
        /// The frequency, rad/s.
        omega_rad_s: f64,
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
    /// A structure plant's export: modes, residual pseudo-modes, and its truncation error at
    /// N_b/rev against the full model (absent for other plants).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub structure_plant: Option<crate::structure::ExportSummary>,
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
    /// Study: its header, the statistics of its rows and the histogram.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub study: Option<crate::analysis::study::StudySummary>,
    /// Harmonic control: one record per load case and configuration.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub control: Option<Vec<crate::analysis::acsr::ControlRecord>>,
    /// Feedback control: one record per load case and configuration.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub feedback: Option<Vec<crate::analysis::feedback::FeedbackRecord>>,
}

/// A finished run: the summary and one table per analysis (file name, table).
#[derive(Debug, Clone)]
pub struct RunOutput {
    /// `summary.json`.
    pub summary: Summary,
    /// `(file name, table)` per analysis.
    pub tables: Vec<(String, CsvTable)>,
    /// The report for people (the binary formats it): warnings, one item per harmonic record
    /// and tuning, one per analysis of the other kinds.
    pub report: Vec<ReportItem>,
    /// The complex responses of every sweep analysis, in file order (for plots and UFF files).
    pub sweeps: Vec<SweepData>,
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
    let threads = match opts.parallelism {
        Parallelism::Sequential => 1,
        _ => rayon::current_num_threads(),
    };
    let rows =
        |plan: &crate::analysis::study::StudyPlan| plan.run_samples(0..plan.samples(), threads);
    run_with_studies(
        model_in,
        opts,
        progress,
        &StudyRunner {
            rows: &rows,
            studies_only: false,
        },
    )
}

/// [`run_with_progress`], with the rows of every study from `runner` (a slice of them for a
/// shard, or rows computed elsewhere); with [`StudyRunner::studies_only`] only the studies are
/// reported (the tune analyses before them still run: a study starts from their optimum).
///
/// # Errors
/// As [`run`], and the runner's.
pub fn run_with_studies(
    model_in: &Model,
    opts: &RunOptions,
    progress: &(dyn Fn(Progress<'_>) + Sync),
    runner: &StudyRunner<'_>,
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
            structure_plant: model
                .structure
                .as_ref()
                .and_then(|s| s.export_summary.clone()),
        },
        tables: Vec::new(),
        report: Vec::new(),
        sweeps: Vec::new(),
    };
    out.report
        .extend(model.warnings.iter().map(|w| ReportItem::Warning {
            analysis: None,
            message: w.clone(),
        }));
    if let Some(s) = &out.summary.structure_plant {
        out.report.push(ReportItem::StructurePlant(s.clone()));
    }
    let analyses = model.analyses.clone();
    for (index, a) in analyses.iter().enumerate() {
        let is_study = matches!(a.kind, AnalysisKind::Study(_));
        if runner.studies_only && !is_study && !matches!(a.kind, AnalysisKind::Tune(_)) {
            continue;
        }
        let steps = match &a.kind {
            AnalysisKind::Sweep { omegas_rad_s, .. } => {
                let (_, sets) = configs(model, a);
                (omegas_rad_s.len() * a.load_cases.len() * (sets.len() + 1)) as u64
            }
            _ => 1,
        };
        crate::cancel::check(&a.name)?;
        progress(Progress::Analysis {
            index,
            count: analyses.len(),
            name: &a.name,
            steps,
        });
        let table_name = crate::model::names::table_file_name(&a.name);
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
            study: None,
            control: None,
            feedback: None,
        };
        // An analysis with sensors of its own weighs them in place of the scenario's.
        let scenario_sensors = a
            .sensors
            .as_ref()
            .map(|own| std::mem::replace(&mut model.sensors, own.clone()));
        let table = run_kind(
            &mut RunCx {
                model,
                frf: &frf,
                built: &mut built,
                opts,
                progress,
                out: &mut out,
                studies: runner,
            },
            a,
            &mut summary,
        )?;
        crate::cancel::check(&a.name)?;
        if !matches!(a.kind, AnalysisKind::Sweep { .. }) {
            progress(Progress::Step { n: 1 });
        }
        if runner.studies_only && !is_study {
            if let Some(s) = scenario_sensors {
                model.sensors = s;
            }
            continue;
        }
        report::items_for(model, index, &summary, &model.report, &mut out.report);
        if let AnalysisKind::Tune(t) = &a.kind
            && t.robust.is_some()
        {
            robust_at_nominal(model, a, t.set, &frf, &built, &mut out.report)?;
        }
        if let Some(s) = scenario_sensors {
            model.sensors = s;
        }
        out.summary.analyses.push(summary);
        out.tables.push((table_name, table));
    }
    Ok(out)
}

/// A robust tuning trades the nominal speed for the band: when the tuned set is worse than no
/// device at the nominal speed (PI > 0 there), the report says so.
fn robust_at_nominal(
    model: &Model,
    a: &crate::model::Analysis,
    set: usize,
    frf: &FrequencyResponse,
    built: &Built,
    out: &mut Vec<ReportItem>,
) -> Result<(), RunError> {
    let at_nominal = crate::model::Analysis {
        name: a.name.clone(),
        kind: AnalysisKind::Harmonic,
        load_cases: a.load_cases.clone(),
        device_sets: vec![set],
        sensors: a.sensors.clone(),
    };
    let (records, _) = harmonic(model, &at_nominal, frf, built)?;
    for r in records.iter().filter(|r| r.pi_percent > 0.0) {
        out.push(ReportItem::WorseAtNominal {
            analysis: a.name.clone(),
            device_set: model.device_sets[set].name.clone(),
            load_case: r.load_case.clone(),
            pi_percent: r.pi_percent,
        });
    }
    Ok(())
}
