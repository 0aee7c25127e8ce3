//! From a parsed scenario to a validated model: rotor, plant, load cases, sensors, analyses.
//!
//! Validation collects every problem it can find (missing files, unknown channels, bad values)
//! with its place, and reports them together: a user fixes a scenario in one round.

use crate::devices::DeviceRecipe;
use crate::diag::{Diagnostic, Diagnostics, format_diagnostics};
use crate::schema::ScenarioSpec;
use crate::structure::StructureModel;
use faer::c64;
use rotorvib_devices::Role;
use rotorvib_objective::Iso2631Weighting;
use rotorvib_ss::StateSpace;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use thiserror::Error;
use toml::Spanned;

pub use crate::analysis::{ANALYSIS_KINDS, AnalysisKind, TuneSpec, TuneVariable};
mod actuators;
mod analyses;
mod controllers;
mod devices;
mod files;
mod loads;
pub mod names;
pub mod study;
use crate::plant::*;
use actuators::*;
pub use actuators::{Actuator, ActuatorSpec};
use analyses::*;
use controllers::*;
pub use controllers::{Controller, ControllerSpec, ControllerTarget};
use devices::*;
use loads::*;

/// A scenario that could not be loaded.
#[derive(Debug, Error)]
pub enum ScenarioError {
    /// The TOML text does not parse, or a key is unknown: parsing stops at the first.
    #[error("{}:{line}:{col}: {message}", file.display())]
    Syntax {
        /// The scenario file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        col: usize,
        /// The parser's message.
        message: String,
    },
    /// Validation found problems: all of them, each with its place.
    #[error("{}{} problem{} in {}", format_diagnostics(file, items), items.len(), if items.len() == 1 { "" } else { "s" }, file.display())]
    Invalid {
        /// The scenario file.
        file: PathBuf,
        /// The problems, in file order.
        items: Vec<Diagnostic>,
    },
}

/// The rotor: number of blades and speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rotor {
    /// N_b.
    pub blades: u32,
    /// Ω, rad/s.
    pub omega_rad_s: f64,
}

impl Rotor {
    /// The blade-passage frequency N_b·Ω/(2π), Hz.
    pub fn nb_per_rev_hz(&self) -> f64 {
        rotorvib_ss::hz_of_rad_s(self.blades as f64 * self.omega_rad_s)
    }
}

/// A harmonic load case on plant inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadCase {
    /// Name.
    pub name: String,
    /// Load frequency ω, rad/s.
    pub omega_rad_s: f64,
    /// `(input index, peak phasor A e^{jφ})` pairs, N or N·m.
    pub forces: Vec<(usize, c64)>,
}

/// What a performance sensor measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensorChannel {
    /// A plant output (its index).
    Plant(usize),
    /// The acceleration of an internal DOF of a fixture device (an occupant's body part,
    /// `pilot.head.az`): `device` indexes [`Model::devices`], `part` the device's
    /// `internal_outputs()`. It follows from the device's terminal motion at ω (see
    /// docs/objective.md), so it exists in every configuration, the baseline included.
    Internal {
        /// Index into [`Model::devices`] (a fixture).
        device: usize,
        /// Index into the device's internal outputs.
        part: usize,
    },
}

/// A performance sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensor {
    /// What it measures.
    pub channel: SensorChannel,
    /// Full channel name (`ckpt1.az`, `pilot.head.az`).
    pub name: String,
    /// Its direction (x, y, z or a named direction; a body part takes its seat terminal's).
    pub axis: String,
    /// Weight in J = Σ wᵢ|zᵢ|².
    pub weight: f64,
    /// ISO 2631-1 frequency weighting hᵢ(ω) of the sensor: J sums wᵢ|hᵢ(ω) zᵢ|².
    pub iso_weighting: Option<Iso2631Weighting>,
}

impl Sensor {
    /// The plant output it reads, if it reads one (`None` for a body part).
    pub fn plant_output(&self) -> Option<usize> {
        match self.channel {
            SensorChannel::Plant(o) => Some(o),
            SensorChannel::Internal { .. } => None,
        }
    }
}

/// One diagonal entry of the parameter cost R: `weight · (value / reference)²`, charged to every
/// configuration that contains the device.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterCost {
    /// Index into [`Model::devices`].
    pub device: usize,
    /// Parameter name.
    pub parameter: String,
    /// Dimensionless weight (≥ 0).
    pub weight: f64,
    /// Reference value, SI (> 0).
    pub reference: f64,
}

/// One analysis to run.
#[derive(Debug, Clone, PartialEq)]
pub struct Analysis {
    /// Unique name.
    pub name: String,
    /// What it computes.
    pub kind: AnalysisKind,
    /// Load case indices it runs.
    pub load_cases: Vec<usize>,
    /// Device set indices it compares with the nominal plant.
    pub device_sets: Vec<usize>,
    /// Its own performance sensors, in place of [`Model::sensors`] (`None`: the scenario's).
    pub sensors: Option<Vec<Sensor>>,
}

/// A device of the scenario: its recipe and its role.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioDevice {
    /// How to build it and where it is attached.
    pub recipe: DeviceRecipe,
    /// Treatment or fixture (fixtures are in every configuration, the baseline included).
    pub role: Role,
    /// Its added mass, kg, as built from the scenario.
    pub added_mass_kg: f64,
    /// A periodic device (the anisotropic mast absorber): evaluated by the harmonic closure.
    pub periodic: bool,
    /// Its parameters as built from the scenario (names, values, units, bounds), read by the
    /// validation of tuning variables, costs and studies without building it again.
    pub parameters: Vec<rotorvib_devices::Parameter>,
}

/// A named set of treatments evaluated together.
#[derive(Debug, Clone, PartialEq)]
pub struct DeviceSet {
    /// Name.
    pub name: String,
    /// Indices into [`Model::devices`] (treatments only).
    pub members: Vec<usize>,
}

/// A validated scenario, ready to run.
#[derive(Debug, Clone)]
pub struct Model {
    /// Scenario name.
    pub name: String,
    /// The scenario file.
    pub file: PathBuf,
    /// The rotor.
    pub rotor: Rotor,
    /// The nominal plant.
    pub plant: StateSpace,
    /// The structure a `kind = "structure"` plant was exported from (for the `modes` analysis).
    pub structure: Option<StructureModel>,
    /// Each output channel's axis (x, y, z or a named direction).
    pub output_axes: Vec<String>,
    /// Rigid-body threshold, rad/s.
    pub rigid_body_threshold_rad_s: f64,
    /// Load cases.
    pub load_cases: Vec<LoadCase>,
    /// Performance sensors.
    pub sensors: Vec<Sensor>,
    /// Devices (treatments and fixtures).
    pub devices: Vec<ScenarioDevice>,
    /// Device sets.
    pub device_sets: Vec<DeviceSet>,
    /// Force actuators for harmonic control.
    pub actuators: Vec<Actuator>,
    /// Linear feedback controllers K(s) from sensors to actuators.
    pub controllers: Vec<Controller>,
    /// Analyses, in file order.
    pub analyses: Vec<Analysis>,
    /// The diagonal parameter cost R of the objective (empty: R = 0).
    pub parameter_costs: Vec<ParameterCost>,
    /// A family plant over a parameter grid (`kind = "family"`); `plant` is its member at the
    /// family's value.
    pub family: Option<crate::family::PlantFamily>,
    /// The family's interpolation.
    pub family_eval: crate::family::EvalOptions,
    /// Warnings of the family's checks, reported by every run.
    pub warnings: Vec<String>,
    /// Plant states of flight-mechanics subsystems (interconnect plants): their poles are
    /// flight poles, reported apart from the elastic and device poles and out of the verdict.
    pub flight_states: Vec<std::ops::Range<usize>>,
    /// Every data file the scenario reads (matrices, channel lists, structures and their
    /// matrices), the scenario file itself not included: a run refuses a result folder that
    /// holds any of them.
    pub data_files: Vec<PathBuf>,
    /// How the run's report is made (`[report]`).
    pub report: crate::run::ReportOptions,
}

impl Model {
    /// Indices of the fixture devices (present in every configuration).
    pub fn fixtures(&self) -> Vec<usize> {
        (0..self.devices.len())
            .filter(|&i| self.devices[i].role == Role::Fixture)
            .collect()
    }
}

/// Parses and validates a scenario. `file` names the scenario in messages and anchors relative
/// paths; `text` is its content (the caller reads the file).
///
/// # Errors
/// [`ScenarioError::Syntax`] for a TOML error or an unknown key (the first one);
/// [`ScenarioError::Invalid`] with every validation problem otherwise.
pub fn load_scenario(file: &Path, text: &str) -> Result<Model, ScenarioError> {
    let spec: ScenarioSpec =
        crate::diag::parse_toml(text).map_err(|(place, message)| ScenarioError::Syntax {
            file: file.to_path_buf(),
            line: place.line,
            col: place.col,
            message,
        })?;
    let mut d = Diagnostics::new(file, text);
    let base = file.parent().map(Path::to_path_buf).unwrap_or_default();
    let name = spec
        .name
        .as_ref()
        .map(|n| n.get_ref().clone())
        .unwrap_or_else(|| {
            file.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "scenario".into())
        });
    if let Some(n) = &spec.name {
        names::check_name(&mut d, &n.span(), "scenario name", n.get_ref());
    }
    let rotor = validate_rotor(&spec, &mut d);
    let built = build_plant(
        spec.plant.get_ref(),
        &spec.plant.span(),
        &base,
        rotor,
        &mut d,
    );
    let load_cases = validate_loads(&spec, &built.channels, rotor, &mut d);
    let devices = validate_devices(&spec, &built.channels, rotor, &mut d);
    let sensors = validate_sensors(&spec, &built.channels, &built.axes, &devices, rotor, &mut d);
    let device_sets = validate_device_sets(&spec, &devices, &mut d);
    let actuators = validate_actuators(&spec, &built.channels, &mut d);
    let controllers = validate_controllers(&spec, &base, &built.channels, &actuators, &mut d);
    let parameter_costs = validate_parameter_costs(&spec, &devices, &mut d);
    let analyses = validate_analyses(
        &spec,
        &built.channels,
        built.structure.as_ref(),
        &load_cases,
        &sensors,
        &device_sets,
        &devices,
        &actuators,
        &mut d,
    );
    let analyses = validate_analysis_sensors(
        &spec,
        analyses,
        &built.channels,
        &built.axes,
        &devices,
        rotor,
        &mut d,
    );
    names::check_output_collisions(&spec, &analyses, &load_cases, &mut d);
    let report = validate_report(&spec, &mut d);
    if let (Some(plant), true) = (&built.plant, d.is_empty()) {
        check_sweeps_from_zero(&spec, &analyses, plant, built.rigid_rad_s, &mut d);
    }
    let (Some(plant), true) = (built.plant, d.is_empty()) else {
        return Err(ScenarioError::Invalid {
            file: file.to_path_buf(),
            items: d.into_items(),
        });
    };
    Ok(Model {
        name,
        file: file.to_path_buf(),
        rotor: rotor.expect("validated"),
        plant,
        structure: built.structure,
        output_axes: built.axes,
        rigid_body_threshold_rad_s: built.rigid_rad_s,
        load_cases,
        sensors,
        devices,
        device_sets,
        actuators,
        controllers,
        analyses,
        parameter_costs,
        flight_states: built.flight_states,
        family: built.family,
        family_eval: built.family_eval,
        warnings: built.warnings,
        data_files: files::data_files(&spec, &base),
        report,
    })
}

/// A sweep that starts at 0 Hz on a plant with a pole at 0 (a free-free structure's rigid-body
/// modes, an integrator) would stop at its first point: refused here, at the sweep's `freq_hz`,
/// so that `check` says what `run` would. The plant's poles are computed only when some sweep
/// starts at 0 Hz.
fn check_sweeps_from_zero(
    spec: &ScenarioSpec,
    analyses: &[Analysis],
    plant: &StateSpace,
    rigid_rad_s: f64,
    d: &mut Diagnostics,
) {
    let from_zero: Vec<&Analysis> = analyses
        .iter()
        .filter(|a| {
            matches!(&a.kind, AnalysisKind::Sweep { omegas_rad_s, .. } if omegas_rad_s.first() == Some(&0.0))
        })
        .collect();
    if from_zero.is_empty() {
        return;
    }
    let Ok(poles) = rotorvib_ss::poles(plant) else {
        return;
    };
    let zero = poles.iter().filter(|p| p.norm() < rigid_rad_s).count();
    if zero == 0 {
        return;
    }
    for a in from_zero {
        let Some(span) = spec
            .analyses
            .iter()
            .map(|s| s.get_ref())
            .find(|s| s.name.get_ref() == &a.name)
            .and_then(|s| s.freq_hz.as_ref().map(|f| f.span()))
        else {
            continue;
        };
        d.at(
            &span,
            format!(
                "analysis '{}': the sweep starts at 0 Hz, where the plant has {zero} pole{} (rigid-body modes, below {} Hz): the response there is infinite; start the sweep above 0 Hz",
                a.name,
                if zero == 1 { "" } else { "s" },
                crate::diag::num(rigid_rad_s / (2.0 * PI))
            ),
        );
    }
}

fn validate_report(spec: &ScenarioSpec, d: &mut Diagnostics) -> crate::run::ReportOptions {
    let mut opts = crate::run::ReportOptions::default();
    if let Some(f) = spec
        .report
        .as_ref()
        .and_then(|r| r.get_ref().significant_fraction.as_ref())
    {
        let x = *f.get_ref();
        if (0.0..=1.0).contains(&x) {
            opts.significant_fraction = x;
        } else {
            d.at(
                &f.span(),
                format!(
                    "report.significant_fraction is {}: it must lie in [0, 1]",
                    crate::diag::num(x)
                ),
            );
        }
    }
    opts
}

pub(crate) fn positive_finite(d: &mut Diagnostics, v: &Spanned<f64>, what: &str) -> Option<f64> {
    let x = *v.get_ref();
    if x.is_finite() && x > 0.0 {
        Some(x)
    } else {
        d.at(
            &v.span(),
            format!(
                "{what} must be a positive finite number, got {}",
                crate::diag::num(x)
            ),
        );
        None
    }
}

fn validate_rotor(spec: &ScenarioSpec, d: &mut Diagnostics) -> Option<Rotor> {
    let r = spec.rotor.get_ref();
    let blades = *r.blades.get_ref();
    let blades_ok = if !(2..=64).contains(&blades) {
        d.at(
            &r.blades.span(),
            format!("rotor.blades is {blades}: a rotor has 2 to 64 blades"),
        );
        None
    } else {
        Some(blades as u32)
    };
    let omega = match (&r.rpm, &r.omega_rad_s) {
        (Some(rpm), None) => positive_finite(d, rpm, "rotor.rpm").map(|v| v * 2.0 * PI / 60.0),
        (None, Some(w)) => positive_finite(d, w, "rotor.omega_rad_s"),
        (Some(rpm), Some(_)) => {
            d.at(
                &rpm.span(),
                "give the rotor speed once: rpm or omega_rad_s, not both",
            );
            None
        }
        (None, None) => {
            d.at(
                &spec.rotor.span(),
                "the rotor speed is missing: give rpm or omega_rad_s",
            );
            None
        }
    };
    // No rotor turns faster than 100 000 rpm; beyond that the number is a unit slip, and the
    // analyses would fail later with far less clear messages.
    const MAX_OMEGA_RAD_S: f64 = 100_000.0 * 2.0 * PI / 60.0;
    let omega = match omega {
        Some(w) if w > MAX_OMEGA_RAD_S => {
            let span = r
                .rpm
                .as_ref()
                .or(r.omega_rad_s.as_ref())
                .map(|v| v.span())
                .unwrap_or_else(|| spec.rotor.span());
            d.at(
                &span,
                format!(
                    "the rotor speed {:.6e} rad/s ({:.6e} rpm) is beyond any rotor (at most 100 000 rpm): check the unit",
                    w,
                    w * 60.0 / (2.0 * PI)
                ),
            );
            None
        }
        other => other,
    };
    Some(Rotor {
        blades: blades_ok?,
        omega_rad_s: omega?,
    })
}

/// An optional keyword: absent gives the first of `choices`; a word not among them is reported at
/// its place (`key 'word' is not a or b`) and gives `None`.
pub(crate) fn choice<T: Copy>(
    v: Option<&Spanned<String>>,
    key: &str,
    choices: &[(&str, T)],
    d: &mut Diagnostics,
) -> Option<T> {
    let Some(v) = v else {
        return Some(choices[0].1);
    };
    let found = choices
        .iter()
        .find(|(w, _)| w == v.get_ref())
        .map(|(_, t)| *t);
    if found.is_none() {
        d.at(
            &v.span(),
            format!(
                "{key} '{}' is not {}",
                v.get_ref(),
                choices.iter().map(|c| c.0).collect::<Vec<_>>().join(" or ")
            ),
        );
    }
    found
}
