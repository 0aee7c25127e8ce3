//! The analyses a scenario can ask for: one module per kind, each with its validation (the
//! kind's own keys) and its run, and the registry [`ANALYSIS_KINDS`] that the validator and
//! `rotorvib list` read.
//!
//! Adding a kind is one module (its `KIND` entry, its validation and its run) plus its
//! registration here: a variant of [`AnalysisKind`], its entry in [`ANALYSIS_KINDS`] and its arm
//! in the run dispatch.

pub mod acsr;
mod common;
pub mod feedback;
pub mod harmonic;
pub mod modes;
pub mod parameter;
pub mod rpm;
mod sensors;
pub mod stability;
pub mod study;
pub mod sweep;
pub mod tune;

pub(crate) use acsr::*;
pub(crate) use common::*;
pub(crate) use feedback::*;
pub(crate) use harmonic::*;
pub(crate) use parameter::*;
pub(crate) use rpm::*;
pub(crate) use sensors::SensorMap;
pub(crate) use stability::*;
pub(crate) use study::{StudyRunner, carry_over, run_study};
pub(crate) use sweep::*;
pub(crate) use tune::*;

use crate::diag::Diagnostics;
use crate::model::{Analysis, DeviceSet, LoadCase, Model, ScenarioDevice, Sensor};
use crate::plant::PlantChannels;
use crate::run::{AnalysisSummary, Progress, RunError, RunOptions, RunOutput};
use crate::schema::{AnalysisSpec, ScenarioSpec};
use crate::structure::StructureModel;
use rotorvib_io::CsvTable;
use rotorvib_ss::FrequencyResponse;

/// What an analysis computes.
#[derive(Debug, Clone, PartialEq)]
pub enum AnalysisKind {
    /// The response at each load case's frequency at every sensor.
    Harmonic,
    /// The response over a frequency band.
    Sweep {
        /// Frequencies, rad/s.
        omegas_rad_s: Vec<f64>,
        /// Output indices recorded.
        outputs: Vec<usize>,
        /// Position in `outputs` of the channel that divides the device internal outputs.
        normalize_by: Option<usize>,
    },
    /// Poles, damping and the stability verdict.
    Stability,
    /// Tuning of device parameters on J (the tuned values carry over to later analyses).
    Tune(TuneSpec),
    /// J and PI over a rotor-speed band: the load frequency moves with Ω.
    Rpm {
        /// Half-width of the band, fraction of Ω₀.
        halfwidth: f64,
        /// Number of rotor speeds.
        samples: usize,
    },
    /// Normal modes of a structure plant: the full model, then its Craig–Bampton reductions
    /// (see [`crate::modes::modes_table`]).
    Modes {
        /// Fixed-interface mode counts of the reductions tabulated after the full model.
        cb_modes: Vec<usize>,
    },
    /// J and PI at each load case's frequency over parameter values of a family plant.
    Parameter {
        /// The parameter values.
        values: Vec<f64>,
    },
    /// A design study: samples of scenario quantities, a harmonic or tune analysis on each.
    Study(crate::model::study::StudySpec),
    /// Optimal harmonic control by force actuators (T-matrix method), alone and with each
    /// device set.
    HarmonicControl(ControlSpec),
    /// Feedback controllers K(s) closed on the plant with each device set: responses, J and
    /// closed-loop stability.
    FeedbackControl(FeedbackSpec),
}

/// A tuning study.
#[derive(Debug, Clone, PartialEq)]
pub struct TuneSpec {
    /// The device set (index into [`Model::device_sets`]).
    pub set: usize,
    /// The tuned parameters, in the scenario's order.
    pub variables: Vec<TuneVariable>,
    /// Robust over rotor speed: (half-width as a fraction of Ω₀, samples, worst case or mean).
    pub robust: Option<(f64, usize, bool)>,
    /// Robust over a family plant's parameter: (values, worst case or mean).
    pub over_parameter: Option<(Vec<f64>, bool)>,
    /// Multi-start points.
    pub starts: usize,
}

/// One `tune = [{ device, parameter, lower, upper, start, scale }]` entry, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct TuneVariable {
    /// The device (index into [`Model::devices`]).
    pub device: usize,
    /// The device's parameter.
    pub parameter: String,
    /// Lower bound, SI.
    pub lower: f64,
    /// Upper bound, SI.
    pub upper: f64,
    /// Start, SI; `None` starts from the device's value.
    pub start: Option<f64>,
    /// The search coordinate (`log`, the default, or `linear`).
    pub scale: crate::tuning::VariableScale,
}

impl AnalysisKind {
    /// The kind's name in scenarios and summaries.
    pub fn name(&self) -> &'static str {
        match self {
            AnalysisKind::Harmonic => "harmonic",
            AnalysisKind::Sweep { .. } => "sweep",
            AnalysisKind::Stability => "stability",
            AnalysisKind::Tune(t) if t.robust.is_some() || t.over_parameter.is_some() => {
                "robust-tune"
            }
            AnalysisKind::Tune(_) => "tune",
            AnalysisKind::Rpm { .. } => "rpm",
            AnalysisKind::Modes { .. } => "modes",
            AnalysisKind::Parameter { .. } => "parameter",
            AnalysisKind::Study(_) => "study",
            AnalysisKind::HarmonicControl(_) => "harmonic_control",
            AnalysisKind::FeedbackControl(_) => "feedback_control",
        }
    }
}

/// One analysis kind as a scenario names it: its name, what it computes with its keys, and the
/// validation of its own keys.
#[derive(Clone, Copy)]
pub struct AnalysisKindInfo {
    /// The kind's name (`kind = "…"` in `[[analyses]]`).
    pub name: &'static str,
    /// What it computes, and its keys with their defaults (for `rotorvib list`).
    pub help: &'static str,
    /// Validates the kind's own keys of one `[[analyses]]` entry.
    pub(crate) validate: KindValidator,
}

impl std::fmt::Debug for AnalysisKindInfo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AnalysisKindInfo")
            .field("name", &self.name)
            .finish_non_exhaustive()
    }
}

/// The validation of a kind's own keys: the kind with its typed values, or `None` after
/// reporting every problem to `d`.
pub(crate) type KindValidator =
    fn(&KindCx<'_>, &AnalysisSpec, &str, &mut Diagnostics) -> Option<AnalysisKind>;

/// What the validation of one analysis may read: the scenario and what was validated before it.
#[derive(Clone, Copy)]
pub(crate) struct KindCx<'a> {
    pub(crate) spec: &'a ScenarioSpec,
    pub(crate) plant: &'a PlantChannels,
    pub(crate) structure: Option<&'a StructureModel>,
    pub(crate) loads: &'a [LoadCase],
    /// The analysis' own load cases (indices into `loads`).
    pub(crate) load_cases: &'a [usize],
    pub(crate) sensors: &'a [Sensor],
    pub(crate) sets: &'a [DeviceSet],
    pub(crate) devices: &'a [ScenarioDevice],
    pub(crate) actuators: &'a [crate::model::Actuator],
}

/// The registry of analysis kinds: the validator and `rotorvib list` read it.
pub const ANALYSIS_KINDS: &[AnalysisKindInfo] = &[
    parameter::KIND,
    tune::KIND,
    tune::ROBUST_KIND,
    rpm::KIND,
    harmonic::KIND,
    sweep::KIND,
    stability::KIND,
    modes::KIND,
    study::KIND,
    acsr::KIND,
    feedback::KIND,
];

/// What an analysis's run may read and change: the model (a tuning writes its optimum into the
/// device recipes for the analyses after it), the plant's prepared frequency response, the built
/// devices and the run's output.
pub(crate) struct RunCx<'a> {
    pub(crate) model: &'a mut Model,
    pub(crate) frf: &'a FrequencyResponse,
    pub(crate) built: &'a mut Built,
    pub(crate) opts: &'a RunOptions,
    pub(crate) progress: &'a (dyn Fn(Progress<'_>) + Sync),
    pub(crate) out: &'a mut RunOutput,
    pub(crate) studies: &'a StudyRunner<'a>,
}

/// Runs one analysis: its summary entry is filled in `summary`, its table returned.
pub(crate) fn run_kind(
    cx: &mut RunCx<'_>,
    a: &Analysis,
    summary: &mut AnalysisSummary,
) -> Result<CsvTable, RunError> {
    let RunCx {
        model,
        frf,
        built,
        opts,
        progress,
        out,
        studies,
    } = cx;
    let frf = *frf;
    Ok(match &a.kind {
        AnalysisKind::Harmonic => {
            let (records, table) = harmonic(model, a, frf, built)?;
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
                frf,
                built,
                (omegas_rad_s, outputs, *normalize_by),
                opts,
                progress,
            )?;
            summary.sweep = Some(s);
            out.sweeps.push(data);
            table
        }
        AnalysisKind::Stability => {
            let (s, table) = stability_table(model, a, frf)?;
            summary.stability = Some(s);
            table
        }
        AnalysisKind::Tune(t) => {
            // The run's devices are tuned in place and stay at the optimum; the recipes learn
            // it too, for what reads them after (studies, the summary).
            let (s, table) = tune(model, a, t, frf, built, opts, &mut out.report)?;
            carry_over(model, &s);
            summary.tuning = Some(s);
            table
        }
        AnalysisKind::Rpm { halfwidth, samples } => {
            let (s, table) = rpm(model, a, frf, built, *halfwidth, *samples)?;
            summary.rpm = Some(s);
            table
        }
        AnalysisKind::Parameter { values } => {
            let (r, table) = parameter_study(model, a, built, values, &mut out.report)?;
            summary.parameter = Some(r);
            table
        }
        AnalysisKind::HarmonicControl(spec) => {
            let (records, table) = harmonic_control(model, a, spec, frf, built)?;
            summary.control = Some(records);
            table
        }
        AnalysisKind::FeedbackControl(spec) => {
            let (records, table) = feedback_control(model, a, spec, frf, built)?;
            summary.feedback = Some(records);
            table
        }
        AnalysisKind::Modes { .. } => {
            let (m, table) = crate::modes::modes_table(model, a)?;
            summary.modes = Some(m);
            table
        }
        AnalysisKind::Study(s) => {
            let (r, table) = run_study(model, a, s, studies)?;
            summary.study = Some(r);
            table
        }
    })
}
