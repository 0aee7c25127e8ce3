//! From a parsed scenario to a validated model: rotor, plant, load cases, sensors, analyses.
//!
//! Validation collects every problem it can find (missing files, unknown channels, bad values)
//! with its place, and reports them together: a user fixes a scenario in one round.

use crate::devices::{DeviceRecipe, PRESETS};
use crate::diag::{Diagnostic, Diagnostics, format_diagnostics};
use crate::schema::{AnalysisSpec, ChannelSpec, DeviceSpec, PlantSpec, ScenarioSpec};
use crate::structure::{StructureError, StructureModel, load_structure};
use faer::{Mat, c64};
use rotorvib_devices::{Element, Role, SpringProps, TerminalAxis};
use rotorvib_human::CushionConfig;
use rotorvib_io::Matrix;
use rotorvib_objective::Iso2631Weighting;
use rotorvib_ss::{Channel, Quantity, StateSpace};
use std::collections::HashSet;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use thiserror::Error;
use toml::Spanned;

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
        self.blades as f64 * self.omega_rad_s / (2.0 * PI)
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

/// A performance sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensor {
    /// Output index in the plant.
    pub output: usize,
    /// Weight in J = Σ wᵢ|zᵢ|².
    pub weight: f64,
    /// ISO 2631-1 frequency weighting hᵢ(ω) of the sensor: J sums wᵢ|hᵢ(ω) zᵢ|².
    pub iso_weighting: Option<Iso2631Weighting>,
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
}

/// A tuning study.
#[derive(Debug, Clone, PartialEq)]
pub struct TuneSpec {
    /// The device set (index into [`Model::device_sets`]).
    pub set: usize,
    /// Variables: (device index, parameter, lower, upper, start, logarithmic).
    pub variables: Vec<(usize, String, f64, f64, Option<f64>, bool)>,
    /// Robust over rotor speed: (half-width as a fraction of Ω₀, samples, worst case or mean).
    pub robust: Option<(f64, usize, bool)>,
    /// Robust over a family plant's parameter: (values, worst case or mean).
    pub over_parameter: Option<(Vec<f64>, bool)>,
    /// Multi-start points.
    pub starts: usize,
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
        }
    }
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
}

impl Model {
    /// Indices of the fixture devices (present in every configuration).
    pub fn fixtures(&self) -> Vec<usize> {
        (0..self.devices.len())
            .filter(|&i| self.devices[i].role == Role::Fixture)
            .collect()
    }
}

/// The analysis kinds a scenario may name, with their keys (for `rotorvib list`).
pub const ANALYSIS_KINDS: [(&str, &str); 8] = [
    (
        "parameter",
        "family plants: J, J0 and PI at each load case's frequency over parameter values, nominal and every device set; keys: values (default the grid), load_cases, device_sets",
    ),
    (
        "tune",
        "tune device parameters on J at the load frequency; keys: device_set, tune = [{ device, parameter, lower, upper, start, scale }], load_cases, starts",
    ),
    (
        "robust-tune",
        "tune on the worst case (or mean) of J over Ω₀(1 ± δ); keys: as tune, plus speed_band_percent (5), samples (11), statistic (worst|mean); or over = \"parameter\" with values (a family plant's parameter)",
    ),
    (
        "rpm",
        "J and PI of every device set over a rotor-speed band; keys: speed_band_percent (5), samples (11), load_cases",
    ),
    (
        "harmonic",
        "response at each load case's frequency (N_b/rev by default) at every sensor; keys: load_cases",
    ),
    (
        "sweep",
        "response over a band; keys: freq_hz = [lo, hi] (Hz), points (400), log (true), outputs, load_cases",
    ),
    (
        "stability",
        "poles, natural frequencies, damping ratios and the verdict (rigid-body poles apart)",
    ),
    (
        "modes",
        "normal modes of a structure plant, full and Craig–Bampton reduced; keys: cb_modes = [N, …] (default [])",
    ),
];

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
    if let Some(n) = &spec.name
        && (n.get_ref().is_empty()
            || n.get_ref().contains(['/', '\\'])
            || n.get_ref().starts_with('.'))
    {
        d.at(
            &n.span(),
            format!(
                "scenario name '{}' must be non-empty, without slashes and not start with a dot (it names the result folder)",
                n.get_ref()
            ),
        );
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
    let sensors = validate_sensors(&spec, &built.channels, &built.axes, &mut d);
    let devices = validate_devices(&spec, &built.channels, rotor, &mut d);
    let device_sets = validate_device_sets(&spec, &devices, &mut d);
    let parameter_costs = validate_parameter_costs(&spec, &devices, &mut d);
    let analyses = validate_analyses(
        &spec,
        &built.channels,
        built.structure.as_ref(),
        &load_cases,
        &sensors,
        &device_sets,
        &devices,
        &mut d,
    );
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
        analyses,
        parameter_costs,
        flight_states: built.flight_states,
        family: built.family,
        family_eval: built.family_eval,
        warnings: built.warnings,
    })
}

fn parse_axis(s: &str) -> TerminalAxis {
    match s {
        "x" => TerminalAxis::X,
        "y" => TerminalAxis::Y,
        "z" => TerminalAxis::Z,
        other => TerminalAxis::Along(other.to_string()),
    }
}

fn table_numbers(
    t: &toml::Table,
    what: &str,
    span: &std::ops::Range<usize>,
    d: &mut Diagnostics,
) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    for (k, v) in t {
        let x = match v {
            toml::Value::Float(f) => Some(*f),
            toml::Value::Integer(i) => Some(*i as f64),
            _ => None,
        };
        match x {
            Some(x) if x.is_finite() => out.push((k.clone(), x)),
            _ => d.at(span, format!("{what}.{k} must be a finite number, got {v}")),
        }
    }
    out
}

fn network_of(
    dv: &DeviceSpec,
    labels: &[String],
    d: &mut Diagnostics,
) -> Option<(Vec<String>, Vec<String>, Vec<Element>)> {
    let name = dv.name.get_ref();
    let internal: Vec<String> = dv
        .internal
        .as_ref()
        .map(|v| v.iter().map(|s| s.get_ref().clone()).collect())
        .unwrap_or_default();
    let all: Vec<String> = labels
        .iter()
        .cloned()
        .chain(internal.iter().cloned())
        .collect();
    let Some(elements) = &dv.elements else {
        d.at(
            &dv.preset.span(),
            format!("device '{name}': a network needs elements = [...]"),
        );
        return None;
    };
    let dof = |s: &str, span: &std::ops::Range<usize>, d: &mut Diagnostics| -> Option<usize> {
        let i = all.iter().position(|l| l == s);
        if i.is_none() {
            d.at(
                span,
                format!(
                    "device '{name}': no DOF named '{s}' (DOFs: {})",
                    all.join(", ")
                ),
            );
        }
        i
    };
    let mut out = Vec::new();
    for e in elements {
        let e = e.get_ref();
        let en = e.name.get_ref().clone();
        let num = |v: &Option<Spanned<f64>>| v.as_ref().map(|x| *x.get_ref());
        match e.kind.get_ref().as_str() {
            "mass" => {
                let (Some(dd), Some(m)) = (&e.dof, num(&e.mass_kg)) else {
                    d.at(&e.kind.span(), format!("device '{name}', element '{en}': a mass needs dof and mass_kg"));
                    continue;
                };
                if let Some(i) = dof(dd.get_ref(), &dd.span(), d) {
                    out.push(Element::mass(en, i, m));
                }
            }
            "spring" | "damper" => {
                let Some(b) = &e.between else {
                    d.at(&e.kind.span(), format!("device '{name}', element '{en}': needs between = [dof, dof|\"ground\"]"));
                    continue;
                };
                let v = b.get_ref();
                if v.len() != 2 {
                    d.at(&b.span(), format!("device '{name}', element '{en}': between takes two DOFs"));
                    continue;
                }
                let a = dof(&v[0], &b.span(), d);
                let bb = if v[1] == "ground" { Some(None) } else { dof(&v[1], &b.span(), d).map(Some) };
                let (Some(a), Some(bb)) = (a, bb) else { continue };
                if e.kind.get_ref() == "spring" {
                    let Some(k) = num(&e.stiffness_n_per_m) else {
                        d.at(&e.kind.span(), format!("device '{name}', element '{en}': a spring needs stiffness_n_per_m"));
                        continue;
                    };
                    let mut sp = SpringProps::elastic(k);
                    if let Some(eta) = num(&e.loss_factor) {
                        sp = sp.with_loss_factor(eta);
                    }
                    if let Some(c) = num(&e.damping_n_s_per_m) {
                        sp = sp.with_viscous(c);
                    }
                    out.push(Element::spring(en, a, bb, sp));
                } else {
                    let Some(c) = num(&e.damping_n_s_per_m) else {
                        d.at(&e.kind.span(), format!("device '{name}', element '{en}': a damper needs damping_n_s_per_m"));
                        continue;
                    };
                    out.push(Element::damper(en, a, bb, c));
                }
            }
            "lever" => {
                let (Some(c), Some(m)) = (&e.coefficients, num(&e.mass_kg)) else {
                    d.at(&e.kind.span(), format!("device '{name}', element '{en}': a lever needs mass_kg and coefficients = {{ dof = a, … }}"));
                    continue;
                };
                let mut coeffs = Vec::new();
                for (k, v) in table_numbers(c.get_ref(), "coefficients", &c.span(), d) {
                    if let Some(i) = dof(&k, &c.span(), d) {
                        coeffs.push((i, v));
                    }
                }
                out.push(Element::constrained_mass(en, m, coeffs));
            }
            other => d.at(&e.kind.span(), format!("device '{name}', element '{en}': unknown kind '{other}' (mass, spring, damper, lever)")),
        }
    }
    Some((labels.to_vec(), internal, out))
}

fn validate_devices(
    spec: &ScenarioSpec,
    ch: &PlantChannels,
    rotor: Option<Rotor>,
    d: &mut Diagnostics,
) -> Vec<ScenarioDevice> {
    let mut out = Vec::new();
    let mut names = HashSet::new();
    for dv in &spec.devices {
        let span = dv.span();
        let dv = dv.get_ref();
        let name = dv.name.get_ref().clone();
        if !names.insert(name.clone()) {
            d.at(&dv.name.span(), format!("device '{name}' is defined twice"));
        }
        let preset = dv.preset.get_ref().clone();
        if !PRESETS.iter().any(|p| p.0 == preset) {
            d.at(
                &dv.preset.span(),
                format!(
                    "device '{name}': unknown preset '{preset}' (one of {})",
                    PRESETS.map(|p| p.0).join(", ")
                ),
            );
            continue;
        }
        let axis = parse_axis(dv.axis.as_ref().map_or(
            match preset.as_str() {
                "msa" => "strut",
                "hub-pendulums" => "in-plane",
                _ => "z",
            },
            |a| a.get_ref().as_str(),
        ));
        let params = table_numbers(&dv.params, &format!("device '{name}': params"), &span, d);
        let cushion = dv.cushion.as_ref().map(|c| {
            let c = c.get_ref();
            CushionConfig {
                stiffness_n_per_m: *c.stiffness_n_per_m.get_ref(),
                damping_n_s_per_m: *c.damping_n_s_per_m.get_ref(),
                top_mass_kg: c.top_mass_kg.as_ref().map_or(0.5, |m| *m.get_ref()),
            }
        });
        if cushion.is_some() && !matches!(preset.as_str(), "wan-schimmels" | "boileau-rakheja") {
            d.at(
                &dv.name.span(),
                format!("device '{name}': a cushion belongs to an occupant preset"),
            );
        }
        let mut ties = Vec::new();
        let mut labels = Vec::new();
        for (k, t) in dv.terminals.iter().enumerate() {
            let t = t.get_ref();
            labels.push(
                t.label
                    .as_ref()
                    .map_or(format!("t{}", k + 1), |l| l.get_ref().clone()),
            );
            let mo = ch.output(t.motion.get_ref());
            match mo {
                None => d.at(&t.motion.span(), format!("device '{name}': no plant output named '{}'", t.motion.get_ref())),
                Some(i) if !ch.outputs[i].quantity.is_motion() => d.at(
                    &t.motion.span(),
                    format!("device '{name}': output '{}' carries {}, not a motion (displacement, velocity or acceleration)", t.motion.get_ref(), ch.outputs[i].quantity),
                ),
                _ => {}
            }
            let fi = ch.input(t.force.get_ref());
            match fi {
                None => d.at(
                    &t.force.span(),
                    format!(
                        "device '{name}': no plant input named '{}'",
                        t.force.get_ref()
                    ),
                ),
                Some(i) if !ch.inputs[i].quantity.is_load() => d.at(
                    &t.force.span(),
                    format!(
                        "device '{name}': input '{}' carries {}, not a force or moment",
                        t.force.get_ref(),
                        ch.inputs[i].quantity
                    ),
                ),
                _ => {}
            }
            if let (Some(a), Some(b)) = (mo, fi) {
                ties.push((a, b));
            }
        }
        let network = if preset == "network" {
            network_of(dv, &labels, d)
        } else {
            None
        };
        let recipe = DeviceRecipe {
            name: name.clone(),
            preset: preset.clone(),
            axis,
            params,
            cushion,
            network,
            ties,
        };
        let omega = rotor.map_or(1.0, |r| r.omega_rad_s);
        let info = if recipe.is_periodic() {
            recipe
                .build_periodic(omega)
                .map(|dev| (dev.terminals().to_vec(), dev.role(), dev.added_mass_kg()))
        } else {
            recipe
                .build(omega)
                .map(|dev| (dev.terminals().to_vec(), dev.role(), dev.added_mass_kg()))
        };
        match info {
            Ok((terminals, role, added_mass_kg)) => {
                let n = terminals.len();
                if dv.terminals.len() != n {
                    d.at(
                        &dv.name.span(),
                        format!(
                            "device '{name}': the {preset} preset has {n} terminals ({}), {} given",
                            terminals
                                .iter()
                                .map(|t| t.label.clone())
                                .collect::<Vec<_>>()
                                .join(", "),
                            dv.terminals.len()
                        ),
                    );
                } else if recipe.ties.len() == n {
                    out.push(ScenarioDevice {
                        role,
                        added_mass_kg,
                        periodic: recipe.is_periodic(),
                        recipe,
                    });
                }
            }
            Err(e) => d.at(&dv.name.span(), format!("device '{name}': {e}")),
        }
    }
    out
}

fn validate_device_sets(
    spec: &ScenarioSpec,
    devices: &[ScenarioDevice],
    d: &mut Diagnostics,
) -> Vec<DeviceSet> {
    let mut out = Vec::new();
    let mut names = HashSet::new();
    for s in &spec.device_sets {
        let s = s.get_ref();
        let name = s.name.get_ref().clone();
        if !names.insert(name.clone()) {
            d.at(
                &s.name.span(),
                format!("device set '{name}' is defined twice"),
            );
        }
        let mut members = Vec::new();
        for m in &s.devices {
            match devices.iter().position(|x| x.recipe.name == *m.get_ref()) {
                Some(i) if devices[i].role == Role::Fixture => d.at(
                    &m.span(),
                    format!("device set '{name}': '{}' is a fixture, present in every configuration; list treatments only", m.get_ref()),
                ),
                Some(i) => members.push(i),
                None => {
                    if !spec.devices.iter().any(|x| x.get_ref().name.get_ref() == m.get_ref()) {
                        d.at(&m.span(), format!("device set '{name}': no device named '{}'", m.get_ref()));
                    }
                }
            }
        }
        if members.iter().filter(|&&i| devices[i].periodic).count() > 1 {
            d.at(
                &s.name.span(),
                format!(
                    "device set '{name}': at most one periodic device (anisotropic-mva) per set"
                ),
            );
        }
        out.push(DeviceSet { name, members });
    }
    if spec.device_sets.is_empty() {
        let treatments: Vec<usize> = (0..devices.len())
            .filter(|&i| devices[i].role == Role::Treatment)
            .collect();
        if !treatments.is_empty() {
            out.push(DeviceSet {
                name: "all-treatments".into(),
                members: treatments,
            });
        }
    }
    out
}

fn positive_finite(d: &mut Diagnostics, v: &Spanned<f64>, what: &str) -> Option<f64> {
    let x = *v.get_ref();
    if x.is_finite() && x > 0.0 {
        Some(x)
    } else {
        d.at(
            &v.span(),
            format!("{what} must be a positive finite number, got {x}"),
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

/// Reads a matrix named `file.mtx` or `file.op4:NAME`, relative to `base`.
fn read_matrix(
    base: &Path,
    spec: &Spanned<String>,
    key: &str,
    d: &mut Diagnostics,
) -> Option<Mat<f64>> {
    let s = spec.get_ref();
    let (path_part, op4_name) = match s.rsplit_once(':') {
        Some((p, n)) if p.to_ascii_lowercase().ends_with(".op4") => (p, Some(n)),
        _ => (s.as_str(), None),
    };
    let path = base.join(path_part);
    let lower = path_part.to_ascii_lowercase();
    let result = if lower.ends_with(".op4") {
        match op4_name {
            Some(n) => rotorvib_io::read_op4_matrix(&path, n),
            None => {
                d.at(
                    &spec.span(),
                    format!(
                        "plant.{key}: an OP4 file holds several matrices: name one as '{s}:NAME'"
                    ),
                );
                return None;
            }
        }
    } else if lower.ends_with(".mtx") || lower.ends_with(".mm") {
        rotorvib_io::read_matrix_market(&path)
    } else {
        d.at(
            &spec.span(),
            format!(
                "plant.{key}: '{s}' is neither a Matrix Market (.mtx) nor an OP4 (.op4:NAME) file"
            ),
        );
        return None;
    };
    match result {
        Ok(Matrix::Real(m)) => Some(m),
        Ok(Matrix::Complex(_)) => {
            d.at(
                &spec.span(),
                format!(
                    "plant.{key}: {} holds complex values; a plant is real",
                    path.display()
                ),
            );
            None
        }
        Err(e) => {
            d.at(&spec.span(), format!("plant.{key}: {e}"));
            None
        }
    }
}

fn default_axis(name: &str) -> String {
    let last = name.rsplit('.').next().unwrap_or(name);
    match last.chars().last() {
        Some(c @ ('x' | 'y' | 'z')) if last.len() >= 2 => c.to_string(),
        _ => "none".into(),
    }
}

fn parse_channel_list(
    list: &[Spanned<ChannelSpec>],
    kind: &str,
    d: &mut Diagnostics,
) -> Vec<(Channel, String)> {
    let mut out = Vec::new();
    let mut seen = HashSet::new();
    for c in list {
        let c = c.get_ref();
        let name = c.name.get_ref();
        if !seen.insert(name.clone()) {
            d.at(
                &c.name.span(),
                format!("{kind} channel '{name}' is listed twice"),
            );
        }
        if name.is_empty() || name.chars().any(|ch| ch.is_whitespace() || ch == ',') {
            d.at(
                &c.name.span(),
                format!("{kind} channel name '{name}' must be non-empty, without spaces or commas"),
            );
        }
        let q = match Quantity::parse(c.quantity.get_ref()) {
            Some(q) => q,
            None => {
                d.at(
                    &c.quantity.span(),
                    format!(
                        "{kind} channel '{name}': unknown quantity '{}' (one of {})",
                        c.quantity.get_ref(),
                        Quantity::ALL.map(|q| q.name()).join(", ")
                    ),
                );
                Quantity::Signal
            }
        };
        let axis = c
            .axis
            .as_ref()
            .map(|a| a.get_ref().clone())
            .unwrap_or_else(|| default_axis(name));
        out.push((Channel::new(name.clone(), q), axis));
    }
    out
}

fn read_channel_file(
    base: &Path,
    spec: &Spanned<String>,
    kind: &str,
    d: &mut Diagnostics,
) -> Vec<(Channel, String)> {
    let path = base.join(spec.get_ref());
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) => {
            d.at(
                &spec.span(),
                format!("{kind}s_file: cannot read {}: {e}", path.display()),
            );
            return Vec::new();
        }
    };
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') || (i == 0 && t.starts_with("name,")) {
            continue;
        }
        let f: Vec<&str> = t.split(',').map(str::trim).collect();
        if f.len() < 2 || f.len() > 3 {
            d.at(
                &spec.span(),
                format!(
                    "{}:{}: expected name,quantity[,axis]",
                    path.display(),
                    i + 1
                ),
            );
            continue;
        }
        match Quantity::parse(f[1]) {
            Some(q) => {
                let axis = f
                    .get(2)
                    .map(|s| s.to_string())
                    .unwrap_or_else(|| default_axis(f[0]));
                out.push((Channel::new(f[0], q), axis));
            }
            None => d.at(
                &spec.span(),
                format!("{}:{}: unknown quantity '{}'", path.display(), i + 1, f[1]),
            ),
        }
    }
    out
}

/// The plant's channels, known even when its matrices could not be read, so that every
/// reference to a channel is still checked.
struct PlantChannels {
    inputs: Vec<Channel>,
    outputs: Vec<Channel>,
}

impl PlantChannels {
    fn input(&self, name: &str) -> Option<usize> {
        self.inputs.iter().position(|c| c.name == name)
    }
    fn output(&self, name: &str) -> Option<usize> {
        self.outputs.iter().position(|c| c.name == name)
    }
}

struct BuiltPlant {
    plant: Option<StateSpace>,
    channels: PlantChannels,
    axes: Vec<String>,
    rigid_rad_s: f64,
    structure: Option<StructureModel>,
    flight_states: Vec<std::ops::Range<usize>>,
    family: Option<crate::family::PlantFamily>,
    family_eval: crate::family::EvalOptions,
    warnings: Vec<String>,
}

fn build_plant(
    p: &PlantSpec,
    whole: &std::ops::Range<usize>,
    base: &Path,
    rotor: Option<Rotor>,
    d: &mut Diagnostics,
) -> BuiltPlant {
    let mut built = BuiltPlant {
        plant: None,
        channels: PlantChannels {
            inputs: Vec::new(),
            outputs: Vec::new(),
        },
        axes: Vec::new(),
        rigid_rad_s: 2.0 * PI * 0.01,
        structure: None,
        flight_states: Vec::new(),
        family: None,
        family_eval: crate::family::EvalOptions {
            method: crate::family::Interpolation::Cubic,
            outside: crate::family::OutsideGrid::Clamp,
        },
        warnings: Vec::new(),
    };
    match p.kind.get_ref().as_str() {
        "state-space" => {
            if let Some(s) = &p.structure {
                d.at(
                    &s.span(),
                    "plant.structure belongs to kind = \"structure\"; a state-space plant takes a, b, c (or mat) and its channels",
                );
            }
        }
        "structure" => {
            build_structure_plant(p, whole, base, rotor, d, &mut built);
            return built;
        }
        "interconnect" => {
            build_interconnect_plant(p, whole, base, rotor, d, &mut built);
            return built;
        }
        "family" => {
            build_family_plant(p, whole, base, rotor, d, &mut built);
            return built;
        }
        other => {
            d.at(
                &p.kind.span(),
                format!(
                    "plant.kind '{other}' is not known (supported: \"state-space\", \"structure\", \"interconnect\", \"family\")"
                ),
            );
            return built;
        }
    }
    let need = |m: &Option<Spanned<String>>, key: &str, d: &mut Diagnostics| -> Option<Mat<f64>> {
        match m {
            Some(s) => read_matrix(base, s, key, d),
            None => {
                d.at(
                    whole,
                    format!("plant.{key} is missing: a state-space plant needs a, b and c"),
                );
                None
            }
        }
    };
    let (a, b, c, dm) = if let Some(mat) = &p.mat {
        for (k, v) in [("a", &p.a), ("b", &p.b), ("c", &p.c), ("d", &p.d)] {
            if let Some(v) = v {
                d.at(
                    &v.span(),
                    format!(
                        "plant.{k}: give the matrices either in plant.mat or as files, not both"
                    ),
                );
            }
        }
        let path = base.join(mat.get_ref());
        // A file that cannot be read is one problem, not one per variable.
        let file_failed = std::cell::Cell::new(false);
        let get = |name: &str, required: bool, d: &mut Diagnostics| -> Option<Mat<f64>> {
            if file_failed.get() {
                return None;
            }
            match rotorvib_io::read_mat_matrix(&path, name) {
                Ok(Matrix::Real(m)) => Some(m),
                Ok(Matrix::Complex(_)) => {
                    d.at(
                        &mat.span(),
                        format!(
                            "plant.mat: variable {name} in {} is complex; a plant is real",
                            path.display()
                        ),
                    );
                    None
                }
                Err(rotorvib_io::IoError::MatrixNotFound { .. }) if !required => None,
                Err(e @ rotorvib_io::IoError::MatrixNotFound { .. }) => {
                    d.at(&mat.span(), format!("plant.mat: {e}"));
                    None
                }
                Err(e) => {
                    file_failed.set(true);
                    d.at(&mat.span(), format!("plant.mat: {e}"));
                    None
                }
            }
        };
        (
            get("A", true, d),
            get("B", true, d),
            get("C", true, d),
            get("D", false, d),
        )
    } else {
        (
            need(&p.a, "a", d),
            need(&p.b, "b", d),
            need(&p.c, "c", d),
            p.d.as_ref().and_then(|s| read_matrix(base, s, "d", d)),
        )
    };
    let inputs = match (&p.inputs, &p.inputs_file) {
        (Some(l), None) => parse_channel_list(l, "input", d),
        (None, Some(f)) => read_channel_file(base, f, "input", d),
        (Some(_), Some(f)) => {
            d.at(
                &f.span(),
                "give the input channels once: inputs or inputs_file",
            );
            Vec::new()
        }
        (None, None) => {
            d.at(
                whole,
                "plant inputs are missing: give inputs = [{ name, quantity }, …] or inputs_file",
            );
            Vec::new()
        }
    };
    let outputs = match (&p.outputs, &p.outputs_file) {
        (Some(l), None) => parse_channel_list(l, "output", d),
        (None, Some(f)) => read_channel_file(base, f, "output", d),
        (Some(_), Some(f)) => {
            d.at(
                &f.span(),
                "give the output channels once: outputs or outputs_file",
            );
            Vec::new()
        }
        (None, None) => {
            d.at(
                whole,
                "plant outputs are missing: give outputs = [{ name, quantity }, …] or outputs_file",
            );
            Vec::new()
        }
    };
    let rigid_hz = match &p.rigid_body_threshold_hz {
        Some(v) => positive_finite(d, v, "plant.rigid_body_threshold_hz").unwrap_or(0.01),
        None => 0.01,
    };
    built.rigid_rad_s = 2.0 * PI * rigid_hz;
    built.axes = outputs.iter().map(|(_, a)| a.clone()).collect();
    built.channels = PlantChannels {
        inputs: inputs.iter().map(|x| x.0.clone()).collect(),
        outputs: outputs.iter().map(|x| x.0.clone()).collect(),
    };
    let (Some(a), Some(b), Some(c)) = (a, b, c) else {
        return built;
    };
    let dm = dm.unwrap_or_else(|| Mat::zeros(c.nrows(), b.ncols()));
    if inputs.len() != b.ncols() {
        d.at(
            whole,
            format!(
                "the plant has {} inputs (columns of B) but {} input channels are named",
                b.ncols(),
                inputs.len()
            ),
        );
        return built;
    }
    if outputs.len() != c.nrows() {
        d.at(
            whole,
            format!(
                "the plant has {} outputs (rows of C) but {} output channels are named",
                c.nrows(),
                outputs.len()
            ),
        );
        return built;
    }
    let key_of = |name: &str| -> Option<&Spanned<String>> {
        match name {
            "A" => p.a.as_ref(),
            "B" => p.b.as_ref(),
            "C" => p.c.as_ref(),
            "D" => p.d.as_ref(),
            _ => None,
        }
    };
    match StateSpace::new(
        a,
        b,
        c,
        dm,
        inputs.into_iter().map(|x| x.0).collect(),
        outputs.into_iter().map(|x| x.0).collect(),
    ) {
        Ok(ss) => {
            built.plant = Some(ss);
            built
        }
        // A duplicated channel name was already reported at its place in the list.
        Err(rotorvib_ss::SsError::DuplicateChannel { .. }) => built,
        Err(e) => {
            let span = match &e {
                rotorvib_ss::SsError::Dimension { name, .. }
                | rotorvib_ss::SsError::NonFinite { name, .. } => {
                    key_of(name).map(|s| s.span()).unwrap_or(whole.clone())
                }
                _ => whole.clone(),
            };
            d.at(&span, format!("the plant matrices do not fit: {e}"));
            built
        }
    }
}

/// `[plant] kind = "structure"`: reads and validates the structure file, exports its modal
/// plant and takes its channels. Problems inside the structure file are reported with the
/// structure file's own `file:line:col`, anchored at the scenario's `structure` key.
fn build_structure_plant(
    p: &PlantSpec,
    whole: &std::ops::Range<usize>,
    base: &Path,
    rotor: Option<Rotor>,
    d: &mut Diagnostics,
    built: &mut BuiltPlant,
) {
    let state_space_keys = [
        ("a", p.a.as_ref().map(|s| s.span())),
        ("b", p.b.as_ref().map(|s| s.span())),
        ("c", p.c.as_ref().map(|s| s.span())),
        ("d", p.d.as_ref().map(|s| s.span())),
        ("mat", p.mat.as_ref().map(|s| s.span())),
        (
            "inputs",
            p.inputs.as_ref().and_then(|v| v.first()).map(|s| s.span()),
        ),
        (
            "outputs",
            p.outputs.as_ref().and_then(|v| v.first()).map(|s| s.span()),
        ),
        ("inputs_file", p.inputs_file.as_ref().map(|s| s.span())),
        ("outputs_file", p.outputs_file.as_ref().map(|s| s.span())),
    ];
    for (key, span) in state_space_keys {
        if let Some(span) = span {
            d.at(
                &span,
                format!(
                    "plant.{key} belongs to a state-space plant; a structure plant takes its matrices and channels from the structure file"
                ),
            );
        }
    }
    let rigid_hz = p
        .rigid_body_threshold_hz
        .as_ref()
        .map(|v| positive_finite(d, v, "plant.rigid_body_threshold_hz"));
    let Some(rel) = &p.structure else {
        d.at(
            whole,
            "plant.structure is missing: a structure plant needs structure = \"file.toml\"",
        );
        return;
    };
    let path = base.join(rel.get_ref());
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) => {
            d.at(
                &rel.span(),
                format!("plant.structure: cannot read {}: {e}", path.display()),
            );
            return;
        }
    };
    let model = match load_structure(&path, &text) {
        Ok(m) => m,
        Err(e) => {
            report_structure_error(&e, &rel.span(), d);
            return;
        }
    };
    built.rigid_rad_s = 2.0
        * PI
        * match rigid_hz {
            Some(Some(hz)) => hz,
            Some(None) => 0.01,
            None => model.rigid_threshold_hz,
        };
    // The channels are known from the file even if the export fails, so that every reference
    // to them is still checked.
    built.channels = PlantChannels {
        inputs: model
            .inputs
            .iter()
            .map(|i| Channel {
                name: i.name.clone(),
                quantity: match i.load {
                    rotorvib_cms::Load::Force(_) => Quantity::Force,
                    rotorvib_cms::Load::Moment(_) => Quantity::Moment,
                },
            })
            .collect(),
        outputs: model
            .outputs
            .iter()
            .map(|o| {
                let rot = matches!(o.kind, rotorvib_cms::OutputKind::Rotation { .. });
                Channel {
                    name: o.name.clone(),
                    quantity: match (o.measure, rot) {
                        (rotorvib_cms::Measure::Displacement, false) => Quantity::Displacement,
                        (rotorvib_cms::Measure::Velocity, false) => Quantity::Velocity,
                        (rotorvib_cms::Measure::Acceleration, false) => Quantity::Acceleration,
                        (rotorvib_cms::Measure::Displacement, true) => Quantity::Rotation,
                        (rotorvib_cms::Measure::Velocity, true) => Quantity::AngularVelocity,
                        (rotorvib_cms::Measure::Acceleration, true) => {
                            Quantity::AngularAcceleration
                        }
                    },
                }
            })
            .collect(),
    };
    built.axes = model.output_axes.clone();
    let rotor_cfg = p
        .rotor
        .as_ref()
        .filter(|r| r.get_ref().enabled.unwrap_or(true))
        .and_then(|r| rotor_config(r, rotor, &built.channels, d).map(|c| (r, c)));
    match crate::structure::export_structure(&model) {
        Ok(mm) => {
            let mut axes = model.output_axes.clone();
            if let (Some(f), Some(_)) = (&p.flight, &rotor_cfg) {
                d.at(
                    &f.span(),
                    "plant.flight and plant.rotor cannot be combined yet: the rotor's coupling makes the plant non-modal, and the flight substitution needs the modal plant",
                );
            }
            let ss = match rotor_cfg {
                None if p.flight.is_some() => {
                    let f = p.flight.as_ref().expect("given");
                    match flight_substitution(&mm, f, built.rigid_rad_s, d) {
                        Some(sub) => {
                            built.flight_states = vec![sub.flight_states.clone()];
                            axes = sub
                                .plant
                                .outputs()
                                .iter()
                                .map(|c| {
                                    model
                                        .outputs
                                        .iter()
                                        .position(|o| o.name == c.name)
                                        .map_or_else(|| default_axis(&c.name), |i| axes[i].clone())
                                })
                                .collect();
                            Some(sub.plant)
                        }
                        None => None,
                    }
                }
                None => Some(mm.state_space),
                Some((r, (cfg, hub))) => {
                    let hub: Vec<&str> = hub.iter().map(String::as_str).collect();
                    match rotorvib_cms::RotorModel::new(cfg)
                        .and_then(|rm| rm.attach_to_modal_plant(&mm, &hub, "rotor"))
                    {
                        Ok(ss) => {
                            // The multiblade coordinates are outputs too (rad).
                            axes.extend(
                                ss.outputs()[axes.len()..]
                                    .iter()
                                    .map(|c| c.name.trim_start_matches("rotor.").to_string()),
                            );
                            Some(ss)
                        }
                        Err(e) => {
                            d.at(&r.span(), format!("plant.rotor: {e}"));
                            None
                        }
                    }
                }
            };
            if let Some(ss) = ss {
                built.channels = PlantChannels {
                    inputs: ss.inputs().to_vec(),
                    outputs: ss.outputs().to_vec(),
                };
                built.axes = axes;
                built.plant = Some(ss);
            }
        }
        Err(e) => report_structure_error(&e, &rel.span(), d),
    }
    built.structure = Some(model);
}

/// An optional keyword: absent gives the first of `choices`; a word not among them is reported at
/// its place (`key 'word' is not a or b`) and gives `None`.
fn choice<T: Copy>(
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

/// `kind = "interconnect"`: subsystems (plants of their own, servo actuators, flight-mechanics
/// blocks) joined by named signals (`rotorvib_ss::interconnect`).
fn build_interconnect_plant(
    p: &PlantSpec,
    whole: &std::ops::Range<usize>,
    base: &Path,
    rotor: Option<Rotor>,
    d: &mut Diagnostics,
    built: &mut BuiltPlant,
) {
    use rotorvib_ss::{
        ActuatorBandwidth, AlgebraicLoopPolicy, Connection, ImplicitConnections, InterconnectSpec,
        ServoActuator, Subsystem,
    };
    let Some(subs) = &p.subsystems else {
        d.at(
            whole,
            "plant.subsystems is missing: an interconnect plant needs [[plant.subsystems]]",
        );
        return;
    };
    let mut systems = Vec::new();
    let mut axes: std::collections::HashMap<String, String> = std::collections::HashMap::new();
    let mut ok = true;
    let mut rigid = None;
    let mut flight_names = Vec::new();
    let mut nested_flight: Vec<(String, std::ops::Range<usize>)> = Vec::new();
    for sub in subs {
        let s = sub.get_ref();
        let name = s.name.get_ref().clone();
        let given = [s.plant.is_some(), s.servo.is_some(), s.flight.is_some()]
            .iter()
            .filter(|&&b| b)
            .count();
        if given != 1 {
            d.at(
                &s.name.span(),
                format!(
                    "subsystem '{name}': give exactly one of plant, servo or flight, got {given}"
                ),
            );
            ok = false;
            continue;
        }
        let system = if let Some(sp) = &s.plant {
            let inner = sp.get_ref();
            if inner.kind.get_ref() == "interconnect" {
                d.at(
                    &inner.kind.span(),
                    format!("subsystem '{name}': an interconnect plant cannot be nested"),
                );
                ok = false;
                continue;
            }
            let b = build_plant(inner, &sp.span(), base, rotor, d);
            rigid = Some(rigid.map_or(b.rigid_rad_s, |r: f64| r.max(b.rigid_rad_s)));
            // A structure with [plant.flight] brings its flight states (shifted after the join).
            nested_flight.extend(b.flight_states.iter().map(|r| (name.clone(), r.clone())));
            if let Some(ss) = &b.plant {
                for (c, a) in ss.outputs().iter().zip(&b.axes) {
                    axes.insert(c.name.clone(), a.clone());
                }
            }
            b.plant
        } else if let Some(sv) = &s.servo {
            let v = sv.get_ref();
            let q = match &v.output_quantity {
                None => Some(Quantity::Signal),
                Some(q) => {
                    let r = Quantity::parse(q.get_ref());
                    if r.is_none() {
                        d.at(
                            &q.span(),
                            format!(
                                "subsystem '{name}': output_quantity '{}' is not a quantity",
                                q.get_ref()
                            ),
                        );
                    }
                    r
                }
            };
            let bw = positive_finite(
                d,
                &v.bandwidth_hz,
                &format!("subsystem '{name}': bandwidth_hz"),
            );
            let zeta = *v.damping_ratio.get_ref();
            if !(zeta.is_finite() && zeta > 0.0) {
                d.at(
                    &v.damping_ratio.span(),
                    format!("subsystem '{name}': damping_ratio must be positive, got {zeta}"),
                );
            }
            match (q, bw) {
                (Some(q), Some(bw)) if zeta.is_finite() && zeta > 0.0 => {
                    match rotorvib_ss::servo_actuator(&ServoActuator {
                        command: Channel::new(v.command.get_ref().clone(), Quantity::Signal),
                        output: Channel::new(v.output.get_ref().clone(), q),
                        bandwidth: ActuatorBandwidth::Hz(bw),
                        damping_ratio: zeta,
                        gain: v.gain.as_ref().map_or(1.0, |g| *g.get_ref()),
                    }) {
                        Ok(ss) => Some(ss),
                        Err(e) => {
                            d.at(&sv.span(), format!("subsystem '{name}': {e}"));
                            None
                        }
                    }
                }
                _ => None,
            }
        } else {
            let f = s.flight.as_ref().expect("given");
            flight_names.push(name.clone());
            flight_block_of(&name, f, d)
        };
        match system {
            Some(ss) => systems.push(Subsystem::new(name, ss)),
            None => ok = false,
        }
    }
    let implicit = choice(
        p.implicit.as_ref(),
        "plant.implicit",
        &[
            ("by-name", ImplicitConnections::ByName),
            ("explicit", ImplicitConnections::ExplicitOnly),
        ],
        d,
    )
    .unwrap_or(ImplicitConnections::ByName);
    let algebraic_loops = choice(
        p.algebraic_loops.as_ref(),
        "plant.algebraic_loops",
        &[
            ("reject", AlgebraicLoopPolicy::Reject),
            ("solve", AlgebraicLoopPolicy::SolveWellPosed),
        ],
        d,
    )
    .unwrap_or(AlgebraicLoopPolicy::Reject);
    let connections: Vec<Connection> = p
        .connections
        .iter()
        .flatten()
        .map(|c| {
            let c = c.get_ref();
            Connection::with_gain(
                c.from.get_ref().clone(),
                c.to.get_ref().clone(),
                c.gain.as_ref().map_or(1.0, |g| *g.get_ref()),
            )
        })
        .collect();
    if !ok {
        return;
    }
    let spec = InterconnectSpec {
        subsystems: systems,
        connections,
        sums: p.sums.clone().unwrap_or_default(),
        implicit,
        algebraic_loops,
        inputs: p.external_inputs.clone(),
        outputs: p.external_outputs.clone(),
    };
    match rotorvib_ss::interconnect(&spec) {
        Ok(ic) => {
            built.flight_states = flight_names
                .iter()
                .filter_map(|n| ic.states_of(n))
                .chain(nested_flight.iter().filter_map(|(n, r)| {
                    ic.states_of(n)
                        .map(|at| at.start + r.start..at.start + r.end)
                }))
                .collect();
            let ss = ic.plant;
            built.axes = ss
                .outputs()
                .iter()
                .map(|c| {
                    axes.get(&c.name)
                        .cloned()
                        .unwrap_or_else(|| default_axis(&c.name))
                })
                .collect();
            built.channels = PlantChannels {
                inputs: ss.inputs().to_vec(),
                outputs: ss.outputs().to_vec(),
            };
            if let Some(r) = rigid {
                built.rigid_rad_s = r;
            }
            if let Some(v) = &p.rigid_body_threshold_hz
                && let Some(hz) = positive_finite(d, v, "plant.rigid_body_threshold_hz")
            {
                built.rigid_rad_s = 2.0 * PI * hz;
            }
            built.plant = Some(ss);
        }
        Err(e) => d.at(whole, format!("plant (interconnect): {e}")),
    }
}

/// `kind = "family"`: one plant per grid value of a parameter (`rotorvib_assembly::family`).
fn build_family_plant(
    p: &PlantSpec,
    whole: &std::ops::Range<usize>,
    base: &Path,
    rotor: Option<Rotor>,
    d: &mut Diagnostics,
    built: &mut BuiltPlant,
) {
    use crate::family::{FamilyOptions, Interpolation, PlantFamily};
    let (Some(param), Some(grid), Some(points)) = (&p.parameter, &p.grid, &p.points) else {
        d.at(
            whole,
            "a family plant needs parameter = \"name\", grid = [values] and one [[plant.points]] per grid value",
        );
        return;
    };
    let g = grid.get_ref().clone();
    if g.len() != points.len() {
        d.at(
            &grid.span(),
            format!(
                "plant.grid has {} values but {} [[plant.points]] are given",
                g.len(),
                points.len()
            ),
        );
        return;
    }
    built.family_eval.method = choice(
        p.interpolation.as_ref(),
        "plant.interpolation",
        &[
            ("cubic", Interpolation::Cubic),
            ("linear", Interpolation::Linear),
        ],
        d,
    )
    .unwrap_or(Interpolation::Cubic);
    let mut plants = Vec::new();
    let mut first: Option<BuiltPlant> = None;
    for pt in points {
        let inner = pt.get_ref();
        if matches!(inner.kind.get_ref().as_str(), "family") {
            d.at(&inner.kind.span(), "a family's point cannot be a family");
            return;
        }
        let b = build_plant(inner, &pt.span(), base, rotor, d);
        match &b.plant {
            Some(ss) => plants.push(ss.clone()),
            None => return,
        }
        if first.is_none() {
            first = Some(b);
        }
    }
    let first = first.expect("at least one point");
    let mut frf = rotorvib_ss::FrfOptions::auto();
    frf.rigid_body_threshold_rad_s = first.rigid_rad_s;
    let opts = FamilyOptions {
        frf,
        light_damping_max: 0.2,
        min_basis_cosine: 0.9,
    };
    let family = match PlantFamily::new(param.get_ref(), g.clone(), plants, &opts) {
        Ok(f) => f,
        Err(e) => {
            d.at(whole, format!("plant (family): {e}"));
            return;
        }
    };
    let value = p.value.as_ref().map_or(g[0], |v| *v.get_ref());
    let at = g.iter().position(|x| *x == value);
    let plant = match at {
        Some(k) => family.plants()[k].clone(),
        None => match family.state_space(value, &built.family_eval) {
            Ok(i) => {
                built
                    .warnings
                    .extend(i.warnings.iter().map(|w| w.to_string()));
                i.value
            }
            Err(e) => {
                let span = p.value.as_ref().map_or(whole.clone(), |v| v.span());
                d.at(
                    &span,
                    format!("plant.value {value}: {e} (choose a grid value, or plants with a consistent state basis)"),
                );
                return;
            }
        },
    };
    built
        .warnings
        .extend(family.mode_warnings().iter().map(|w| w.to_string()));
    built.channels = first.channels;
    built.axes = first.axes;
    built.rigid_rad_s = first.rigid_rad_s;
    built.plant = Some(plant);
    built.family = Some(family);
}

/// A flight-mechanics subsystem from its derivative tables.
fn flight_block_of(
    name: &str,
    f: &Spanned<crate::schema::FlightSpec>,
    d: &mut Diagnostics,
) -> Option<StateSpace> {
    let model = flight_model_of(name, f, d)?;
    match rotorvib_ss::flight_block(&model) {
        Ok(ss) => Some(ss),
        Err(e) => {
            d.at(&f.span(), format!("subsystem '{name}': {e}"));
            None
        }
    }
}

/// The flight model of a `flight` table.
fn flight_model_of(
    name: &str,
    f: &Spanned<crate::schema::FlightSpec>,
    d: &mut Diagnostics,
) -> Option<rotorvib_ss::blocks::FlightModel> {
    use rotorvib_ss::blocks::{ControlDerivatives, FlightModel, Lateral, Longitudinal, Trim};
    let v = f.get_ref();
    let mut ok = true;
    let mut take = |t: &Spanned<toml::Table>, keys: &[&str], d: &mut Diagnostics| -> Vec<f64> {
        for k in t.get_ref().keys() {
            if !keys.contains(&k.as_str()) {
                d.at(
                    &t.span(),
                    format!(
                        "subsystem '{name}': unknown derivative '{k}' (one of {})",
                        keys.join(", ")
                    ),
                );
                ok = false;
            }
        }
        keys.iter()
            .map(|k| match t.get_ref().get(*k) {
                Some(toml::Value::Float(x)) => *x,
                Some(toml::Value::Integer(i)) => *i as f64,
                Some(_) => {
                    d.at(
                        &t.span(),
                        format!("subsystem '{name}': derivative '{k}' must be a number"),
                    );
                    ok = false;
                    0.0
                }
                None => {
                    d.at(
                        &t.span(),
                        format!("subsystem '{name}': derivative '{k}' is missing"),
                    );
                    ok = false;
                    0.0
                }
            })
            .collect()
    };
    let lon = take(
        &v.longitudinal,
        &[
            "x_u", "x_w", "x_q", "z_u", "z_w", "z_q", "m_u", "m_w", "m_q",
        ],
        d,
    );
    let lat = v.lateral.as_ref().map(|t| {
        take(
            t,
            &[
                "y_v", "y_p", "y_r", "l_v", "l_p", "l_r", "n_v", "n_p", "n_r",
            ],
            d,
        )
    });
    let mut controls = Vec::new();
    for c in &v.controls {
        let t = c.get_ref();
        let Some(toml::Value::String(ch)) = t.get("channel") else {
            d.at(
                &c.span(),
                format!("subsystem '{name}': a control needs channel = \"name\""),
            );
            ok = false;
            continue;
        };
        let num = |k: &str| match t.get(k) {
            Some(toml::Value::Float(x)) => *x,
            Some(toml::Value::Integer(i)) => *i as f64,
            _ => 0.0,
        };
        for k in t.keys() {
            if !["channel", "x", "y", "z", "l", "m", "n"].contains(&k.as_str()) {
                d.at(
                    &c.span(),
                    format!("subsystem '{name}': control '{ch}': unknown key '{k}'"),
                );
                ok = false;
            }
        }
        controls.push(ControlDerivatives {
            channel: Channel::new(ch.clone(), Quantity::Signal),
            x: num("x"),
            y: num("y"),
            z: num("z"),
            l: num("l"),
            m: num("m"),
            n: num("n"),
        });
    }
    if !ok {
        return None;
    }
    let model = FlightModel {
        name: name.to_string(),
        trim: Trim {
            u0_m_s: *v.u0_m_s.get_ref(),
            w0_m_s: v.w0_m_s.as_ref().map_or(0.0, |x| *x.get_ref()),
            theta0_rad: v.theta0_rad.as_ref().map_or(0.0, |x| *x.get_ref()),
            gravity_m_s2: v.gravity_m_s2.as_ref().map_or(9.80665, |x| *x.get_ref()),
        },
        longitudinal: Longitudinal {
            x_u: lon[0],
            x_w: lon[1],
            x_q: lon[2],
            z_u: lon[3],
            z_w: lon[4],
            z_q: lon[5],
            m_u: lon[6],
            m_w: lon[7],
            m_q: lon[8],
        },
        lateral: lat.map(|l| Lateral {
            y_v: l[0],
            y_p: l[1],
            y_r: l[2],
            l_v: l[3],
            l_p: l[4],
            l_r: l[5],
            n_v: l[6],
            n_p: l[7],
            n_r: l[8],
        }),
        controls,
    };
    Some(model)
}

/// `[plant.flight]`: the flight block on the rigid-body modal coordinates of the exported modal
/// plant. The rigid mode shapes at the reference point give, mass-normalised, the rigid mass
/// matrix there (M = Ψ⁻ᵀΨ⁻¹) and from its coupling block the CG (M_θt = m[c×], c = CG − point).
fn flight_substitution(
    mm: &rotorvib_cms::ModalModel,
    f: &Spanned<crate::schema::StructureFlightSpec>,
    rigid_rad_s: f64,
    d: &mut Diagnostics,
) -> Option<rotorvib_ss::Substituted> {
    use rotorvib_ss::{RigidModeMap, RigidSubstitution};
    let s = f.get_ref();
    let ss = &mm.state_space;
    let rigid: Vec<usize> = (0..mm.rigid.len()).filter(|&i| mm.rigid[i]).collect();
    if rigid.len() != 6 {
        d.at(
            &f.span(),
            format!(
                "plant.flight: the structure has {} rigid-body modes; a flight block replaces exactly 6 (a free-free structure)",
                rigid.len()
            ),
        );
        return None;
    }
    let names = s.reference_outputs.get_ref();
    let want = [
        Quantity::Displacement,
        Quantity::Displacement,
        Quantity::Displacement,
        Quantity::Rotation,
        Quantity::Rotation,
        Quantity::Rotation,
    ];
    let mut rows = Vec::new();
    for (k, n) in names.iter().enumerate() {
        match ss.outputs().iter().position(|c| c.name == *n) {
            Some(o) if k < 6 && ss.outputs()[o].quantity == want[k] => rows.push(o),
            _ => {
                d.at(
                    &s.reference_outputs.span(),
                    format!(
                        "plant.flight.reference_outputs: give the displacements x, y, z and rotations x, y, z of one point; '{n}' is not the {}",
                        if k < 6 { want[k].to_string() } else { "one too many".into() }
                    ),
                );
                return None;
            }
        }
    }
    if rows.len() != 6 {
        d.at(
            &s.reference_outputs.span(),
            format!(
                "plant.flight.reference_outputs: give 6 outputs, got {}",
                rows.len()
            ),
        );
        return None;
    }
    let psi_node = Mat::<f64>::from_fn(6, 6, |i, j| mm.output_weights[(rows[i], rigid[j])]);
    // M at the point, structural axes: Ψ⁻ᵀ Ψ⁻¹ (the rigid modes are mass-normalised).
    let Some(inv) = inverse_of(&psi_node) else {
        d.at(&s.reference_outputs.span(), "plant.flight.reference_outputs: the rigid-body mode shapes at this point are singular (the six outputs do not span the rigid motions)");
        return None;
    };
    let m_node = inv.transpose() * &inv;
    let mass = m_node[(0, 0)];
    let c = [
        m_node[(5, 1)] / mass,
        m_node[(3, 2)] / mass,
        m_node[(4, 0)] / mass,
    ];
    let node_minus_cg = [-c[0], -c[1], -c[2]];
    let r = s
        .structure_to_body
        .as_ref()
        .map_or([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]], |v| {
            *v.get_ref()
        });
    let err = |e: String, d: &mut Diagnostics| d.at(&f.span(), format!("plant.flight: {e}"));
    let psi_cg = match RigidModeMap::shapes_at_cg(&psi_node, node_minus_cg, r) {
        Ok(p) => p,
        Err(e) => {
            err(e.to_string(), d);
            return None;
        }
    };
    // The rigid mass matrix at the CG in body axes, from the same mass-normalised shapes.
    let Some(inv_cg) = inverse_of(&psi_cg) else {
        err("the rigid-body shapes at the CG are singular".into(), d);
        return None;
    };
    let m_cg = inv_cg.transpose() * &inv_cg;
    let map = match RigidModeMap::from_shapes_at_cg(psi_cg, &m_cg) {
        Ok(m) => m,
        Err(e) => {
            err(e.to_string(), d);
            return None;
        }
    };
    let model = flight_model_of("flight", &s.derivatives, d)?;
    // ∂y/∂η̈_r: the export's modal weights on the rigid modes, for the acceleration outputs.
    let accel = Mat::<f64>::from_fn(ss.n_outputs(), 6, |o, j| match ss.outputs()[o].quantity {
        Quantity::Acceleration | Quantity::AngularAcceleration => mm.output_weights[(o, rigid[j])],
        _ => 0.0,
    });
    match rotorvib_ss::substitute_rigid_body(
        ss,
        &RigidSubstitution {
            flight: model,
            map,
            rigid_threshold_rad_s: rigid_rad_s,
            rigid_accel_rows: accel,
        },
    ) {
        Ok(sub) => Some(sub),
        Err(e) => {
            err(e.to_string(), d);
            None
        }
    }
}

/// The inverse of a small matrix, `None` when it is singular to working accuracy
/// (‖A A⁻¹ − I‖ > 1e-8).
fn inverse_of(a: &Mat<f64>) -> Option<Mat<f64>> {
    let n = a.nrows();
    let inv = faer::linalg::solvers::DenseSolveCore::inverse(&a.full_piv_lu());
    let r = a * &inv;
    let ok = (0..n).all(|i| {
        (0..n).all(|j| {
            let e = r[(i, j)] - if i == j { 1.0 } else { 0.0 };
            e.is_finite() && e.abs() <= 1e-8
        })
    });
    ok.then_some(inv)
}

/// The rotor of `[plant.rotor]` with N_b and Ω from `[rotor]`, and its hub outputs.
fn rotor_config(
    r: &Spanned<crate::schema::RotorPlantSpec>,
    rotor: Option<Rotor>,
    channels: &PlantChannels,
    d: &mut Diagnostics,
) -> Option<(rotorvib_cms::RotorConfig, Vec<String>)> {
    use rotorvib_cms::{BladeInertiaAtHub, BladeProperties, HubDofs, RotationSense, RotorConfig};
    let s = r.get_ref();
    let hub = s.hub_outputs.get_ref().clone();
    let hub_dofs = match hub.len() {
        3 => Some(HubDofs::Translations),
        5 => Some(HubDofs::TranslationsAndTilt),
        n => {
            d.at(
                &s.hub_outputs.span(),
                format!("plant.rotor.hub_outputs: give 3 (x, y, z displacements) or 5 (and the rotations about x and y), got {n}"),
            );
            None
        }
    };
    let mut ok = hub_dofs.is_some();
    for (k, h) in hub.iter().enumerate() {
        let want = if k < 3 {
            Quantity::Displacement
        } else {
            Quantity::Rotation
        };
        match channels.outputs.iter().find(|c| c.name == *h) {
            Some(c) if c.quantity == want => {}
            Some(c) => {
                d.at(
                    &s.hub_outputs.span(),
                    format!(
                        "plant.rotor.hub_outputs: '{h}' is {}, expected {want}",
                        c.quantity
                    ),
                );
                ok = false;
            }
            None => {
                d.at(
                    &s.hub_outputs.span(),
                    format!("plant.rotor.hub_outputs: no structure output named '{h}'"),
                );
                ok = false;
            }
        }
    }
    let rotation = choice(
        s.rotation.as_ref(),
        "plant.rotor.rotation",
        &[
            (
                "counter-clockwise",
                RotationSense::CounterClockwiseFromAbove,
            ),
            ("clockwise", RotationSense::ClockwiseFromAbove),
        ],
        d,
    );
    ok &= rotation.is_some();
    let inertia = choice(
        s.blade_inertia.as_ref(),
        "plant.rotor.blade_inertia",
        &[
            ("in-structure", BladeInertiaAtHub::AlreadyInStructure),
            ("added", BladeInertiaAtHub::Included),
        ],
        d,
    );
    ok &= inertia.is_some();
    let (Some(rotor), Some(hub_dofs), Some(rotation), Some(inertia), true) =
        (rotor, hub_dofs, rotation, inertia, ok)
    else {
        return None;
    };
    let cfg = RotorConfig {
        blades: rotor.blades as usize,
        blade: BladeProperties {
            mass_kg: *s.blade_mass_kg.get_ref(),
            first_moment_kg_m: *s.blade_first_moment_kg_m.get_ref(),
            inertia_kg_m2: *s.blade_inertia_kg_m2.get_ref(),
            hinge_offset_m: *s.hinge_offset_m.get_ref(),
            flap_freq_hz: *s.flap_freq_hz.get_ref(),
            lag_freq_hz: *s.lag_freq_hz.get_ref(),
            flap_damping_ratio: *s.flap_damping_ratio.get_ref(),
            lag_damping_ratio: *s.lag_damping_ratio.get_ref(),
        },
        rotor_speed_rad_s: rotor.omega_rad_s,
        rotation,
        hub_dofs,
        blade_inertia_at_hub: inertia,
    };
    Some((cfg, hub))
}

/// One scenario diagnostic per problem of a structure file, at the scenario's `structure` key,
/// each message carrying the structure file's own place.
fn report_structure_error(e: &StructureError, at: &std::ops::Range<usize>, d: &mut Diagnostics) {
    match e {
        StructureError::Invalid { file, items } => {
            for it in items {
                let place = it
                    .place
                    .map(|p| format!(":{}:{}", p.line, p.col))
                    .unwrap_or_default();
                d.at(
                    at,
                    format!("plant.structure: {}{place}: {}", file.display(), it.message),
                );
            }
        }
        other => d.at(at, format!("plant.structure: {other}")),
    }
}

fn validate_loads(
    spec: &ScenarioSpec,
    plant: &PlantChannels,
    rotor: Option<Rotor>,
    d: &mut Diagnostics,
) -> Vec<LoadCase> {
    let mut out = Vec::new();
    let mut names = HashSet::new();
    for lc in &spec.load_cases {
        let l = lc.get_ref();
        if !names.insert(l.name.get_ref().clone()) {
            d.at(
                &l.name.span(),
                format!("load case '{}' is defined twice", l.name.get_ref()),
            );
        }
        let omega = match (&l.per_rev, &l.freq_hz) {
            (Some(_), Some(f)) => {
                d.at(
                    &f.span(),
                    format!(
                        "load case '{}': give per_rev or freq_hz, not both",
                        l.name.get_ref()
                    ),
                );
                None
            }
            (Some(pr), None) => {
                positive_finite(d, pr, "per_rev").and_then(|k| rotor.map(|r| k * r.omega_rad_s))
            }
            (None, Some(f)) => positive_finite(d, f, "freq_hz").map(|f| 2.0 * PI * f),
            (None, None) => rotor.map(|r| r.blades as f64 * r.omega_rad_s),
        };
        let mut forces = Vec::new();
        if l.forces.is_empty() {
            d.at(
                &lc.span(),
                format!("load case '{}' has no forces", l.name.get_ref()),
            );
        }
        for f in &l.forces {
            let f = f.get_ref();
            let ch = f.channel.get_ref();
            let idx = match plant.input(ch) {
                Some(i) => {
                    let q = plant.inputs[i].quantity;
                    if !q.is_load() {
                        d.at(
                            &f.channel.span(),
                            format!(
                                "load case '{}': input '{ch}' carries {q}, not a force or moment",
                                l.name.get_ref()
                            ),
                        );
                    }
                    Some(i)
                }
                None => {
                    d.at(
                        &f.channel.span(),
                        format!(
                            "load case '{}': no plant input named '{ch}'",
                            l.name.get_ref()
                        ),
                    );
                    None
                }
            };
            let amp = *f.amplitude.get_ref();
            if !amp.is_finite() || amp < 0.0 {
                d.at(
                    &f.amplitude.span(),
                    format!("amplitude must be finite and non-negative, got {amp}"),
                );
            }
            let phase = f.phase_deg.as_ref().map_or(0.0, |p| *p.get_ref());
            if !phase.is_finite() {
                d.at(
                    &f.phase_deg.as_ref().expect("finite check").span(),
                    "phase_deg must be finite",
                );
            }
            if let Some(i) = idx {
                forces.push((i, c64::from_polar(amp, phase.to_radians())));
            }
        }
        if let Some(w) = omega {
            out.push(LoadCase {
                name: l.name.get_ref().clone(),
                omega_rad_s: w,
                forces,
            });
        }
    }
    out
}

fn validate_sensors(
    spec: &ScenarioSpec,
    plant: &PlantChannels,
    axes: &[String],
    d: &mut Diagnostics,
) -> Vec<Sensor> {
    // The objective's default weighting of acceleration sensors.
    let seated = choice(
        spec.objective
            .as_ref()
            .and_then(|o| o.get_ref().iso_weighting.as_ref()),
        "[objective] iso_weighting",
        &[("none", false), ("seated", true)],
        d,
    )
    .unwrap_or(false);
    let mut out = Vec::new();
    let mut seen = HashSet::new();
    for s in &spec.sensors {
        let s = s.get_ref();
        let ch = s.channel.get_ref();
        if !seen.insert(ch.clone()) {
            d.at(&s.channel.span(), format!("sensor '{ch}' is listed twice"));
        }
        let weight = match &s.weight {
            Some(w) if !w.get_ref().is_finite() || *w.get_ref() < 0.0 => {
                d.at(
                    &w.span(),
                    format!(
                        "sensor '{ch}': weight must be finite and non-negative, got {}",
                        w.get_ref()
                    ),
                );
                1.0
            }
            Some(w) => *w.get_ref(),
            None => 1.0,
        };
        let Some(i) = plant.output(ch) else {
            d.at(&s.channel.span(), format!("no plant output named '{ch}'"));
            continue;
        };
        let quantity = plant.outputs[i].quantity;
        let iso_weighting = match &s.iso_weighting {
            Some(v) => {
                let name = v.get_ref();
                let w = if name.eq_ignore_ascii_case("none") {
                    None
                } else {
                    let found = Iso2631Weighting::ALL
                        .into_iter()
                        .find(|w| w.name().eq_ignore_ascii_case(name));
                    if found.is_none() {
                        d.at(
                            &v.span(),
                            format!(
                                "sensor '{ch}': iso_weighting '{name}' is not one of Wk, Wd, Wc, We, Wj, Wf, none"
                            ),
                        );
                    }
                    found
                };
                let wanted = match w {
                    Some(Iso2631Weighting::We) => Some(Quantity::AngularAcceleration),
                    Some(_) => Some(Quantity::Acceleration),
                    None => None,
                };
                if let Some(q) = wanted
                    && q != quantity
                {
                    d.at(
                        &v.span(),
                        format!(
                            "sensor '{ch}': ISO 2631-1 weighting {} applies to {q}, but the channel is {quantity}",
                            w.expect("given").name()
                        ),
                    );
                }
                w
            }
            None if seated && quantity == Quantity::Acceleration => {
                match axes.get(i).map(String::as_str).unwrap_or("") {
                    "z" => Some(Iso2631Weighting::Wk),
                    "x" | "y" => Some(Iso2631Weighting::Wd),
                    _ => None,
                }
            }
            None => None,
        };
        out.push(Sensor {
            output: i,
            weight,
            iso_weighting,
        });
    }
    if spec.sensors.is_empty() {
        // Every output is a sensor with weight 1.
        out = (0..plant.outputs.len())
            .map(|i| Sensor {
                output: i,
                weight: 1.0,
                iso_weighting: None,
            })
            .collect();
    }
    out
}

fn validate_parameter_costs(
    spec: &ScenarioSpec,
    devices: &[ScenarioDevice],
    d: &mut Diagnostics,
) -> Vec<ParameterCost> {
    let Some(obj) = &spec.objective else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let mut seen = HashSet::new();
    for c in &obj.get_ref().parameter_costs {
        let c = c.get_ref();
        let (dev, par) = (c.device.get_ref(), c.parameter.get_ref());
        if !seen.insert((dev.clone(), par.clone())) {
            d.at(
                &c.parameter.span(),
                format!("parameter cost '{dev}.{par}' is given twice"),
            );
        }
        let (w, r) = (*c.weight.get_ref(), *c.reference.get_ref());
        if !(w.is_finite() && w >= 0.0) {
            d.at(
                &c.weight.span(),
                format!(
                    "parameter cost '{dev}.{par}': weight must be finite and non-negative, got {w}"
                ),
            );
        }
        if !(r.is_finite() && r > 0.0) {
            d.at(
                &c.reference.span(),
                format!(
                    "parameter cost '{dev}.{par}': reference must be finite and positive, got {r}"
                ),
            );
        }
        let Some(di) = devices.iter().position(|x| x.recipe.name == *dev) else {
            d.at(
                &c.device.span(),
                format!("parameter cost: no device named '{dev}'"),
            );
            continue;
        };
        if devices[di].role == Role::Fixture {
            d.at(
                &c.device.span(),
                format!("parameter cost: device '{dev}' is a fixture (part of the baseline), not a treatment"),
            );
        }
        if let Ok(params) = devices[di].recipe.parameters(1.0)
            && !params.iter().any(|p| p.name == *par)
        {
            d.at(
                &c.parameter.span(),
                format!(
                    "parameter cost: device '{dev}' has no parameter '{par}' (it has {})",
                    params
                        .iter()
                        .map(|p| p.name.clone())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            );
        }
        out.push(ParameterCost {
            device: di,
            parameter: par.clone(),
            weight: w,
            reference: r,
        });
    }
    out
}

#[allow(clippy::too_many_arguments)]
fn validate_analyses(
    spec: &ScenarioSpec,
    plant: &PlantChannels,
    structure: Option<&StructureModel>,
    loads: &[LoadCase],
    sensors: &[Sensor],
    sets: &[DeviceSet],
    devices: &[ScenarioDevice],
    d: &mut Diagnostics,
) -> Vec<Analysis> {
    let mut out = Vec::new();
    let mut names = HashSet::new();
    if spec.analyses.is_empty() {
        d.general("the scenario has no [[analyses]]: nothing to compute");
    }
    for a in &spec.analyses {
        let a: &AnalysisSpec = a.get_ref();
        let name = a.name.get_ref();
        if !names.insert(name.clone()) {
            d.at(
                &a.name.span(),
                format!("analysis '{name}' is defined twice"),
            );
        }
        if name.is_empty() || name.contains(['/', '\\']) || name.starts_with('.') {
            d.at(&a.name.span(), format!("analysis name '{name}' must be non-empty, without slashes, and not start with a dot (it names a file)"));
        }
        let load_cases: Vec<usize> = match &a.load_cases {
            None => (0..loads.len()).collect(),
            Some(list) => list
                .iter()
                .filter_map(|l| {
                    let i = loads.iter().position(|c| c.name == *l.get_ref());
                    if i.is_none() {
                        d.at(
                            &l.span(),
                            format!("analysis '{name}': no load case named '{}'", l.get_ref()),
                        );
                    }
                    i
                })
                .collect(),
        };
        let device_sets: Vec<usize> = match &a.device_sets {
            None => (0..sets.len()).collect(),
            Some(list) => list
                .iter()
                .filter_map(|l| {
                    let i = sets.iter().position(|c| c.name == *l.get_ref());
                    if i.is_none()
                        && !spec
                            .device_sets
                            .iter()
                            .any(|s| s.get_ref().name.get_ref() == l.get_ref())
                    {
                        d.at(
                            &l.span(),
                            format!("analysis '{name}': no device set named '{}'", l.get_ref()),
                        );
                    }
                    i
                })
                .collect(),
        };
        let kind = match a.kind.get_ref().as_str() {
            "harmonic" => {
                if spec.load_cases.is_empty() {
                    d.at(
                        &a.kind.span(),
                        format!("analysis '{name}': a harmonic analysis needs [[load_cases]]"),
                    );
                }
                Some(AnalysisKind::Harmonic)
            }
            "stability" => Some(AnalysisKind::Stability),
            "parameter" => {
                let plant = spec.plant.get_ref();
                if plant.kind.get_ref() != "family" {
                    d.at(
                        &a.kind.span(),
                        format!("analysis '{name}': a parameter analysis needs a family plant (plant.kind = \"family\")"),
                    );
                    None
                } else if spec.load_cases.is_empty() {
                    d.at(
                        &a.kind.span(),
                        format!("analysis '{name}': a parameter analysis needs [[load_cases]]"),
                    );
                    None
                } else {
                    let values = match (&a.values, &plant.grid) {
                        (Some(v), _) => v.get_ref().clone(),
                        (None, Some(g)) => g.get_ref().clone(),
                        (None, None) => Vec::new(),
                    };
                    if let Some(v) = &a.values
                        && (v.get_ref().is_empty() || v.get_ref().iter().any(|x| !x.is_finite()))
                    {
                        d.at(
                            &v.span(),
                            format!("analysis '{name}': values must be a non-empty list of finite numbers"),
                        );
                    }
                    Some(AnalysisKind::Parameter { values })
                }
            }
            "modes" => validate_modes(spec, a, name, structure, d),
            "rpm" => {
                let halfwidth = band_fraction(a, name, d);
                let samples = sample_count(a, name, d);
                if spec.load_cases.is_empty() {
                    d.at(
                        &a.kind.span(),
                        format!("analysis '{name}': an rpm analysis needs [[load_cases]]"),
                    );
                }
                match (halfwidth, samples) {
                    (Some(h), Some(n)) => Some(AnalysisKind::Rpm {
                        halfwidth: h,
                        samples: n,
                    }),
                    _ => None,
                }
            }
            "tune" | "robust-tune" => {
                validate_tune(spec, a, name, loads, &load_cases, sets, devices, d)
            }
            "sweep" => {
                let range = match &a.freq_hz {
                    Some(r) => {
                        let v = r.get_ref();
                        if v.len() != 2
                            || !v.iter().all(|x| x.is_finite() && *x >= 0.0)
                            || v[1] <= v[0]
                        {
                            d.at(&r.span(), format!("analysis '{name}': freq_hz must be [lo, hi] with 0 <= lo < hi (Hz), got {v:?}"));
                            None
                        } else {
                            Some((v[0], v[1]))
                        }
                    }
                    None => {
                        d.at(
                            &a.kind.span(),
                            format!("analysis '{name}': a sweep needs freq_hz = [lo, hi]"),
                        );
                        None
                    }
                };
                let points = match &a.points {
                    Some(p) if *p.get_ref() < 2 || *p.get_ref() > 1_000_000 => {
                        d.at(
                            &p.span(),
                            format!(
                                "analysis '{name}': points must be between 2 and 1000000, got {}",
                                p.get_ref()
                            ),
                        );
                        None
                    }
                    Some(p) => Some(*p.get_ref() as usize),
                    None => Some(400),
                };
                let log = a.log.unwrap_or(true);
                if let (Some((lo, _)), true) = (range, log)
                    && lo <= 0.0
                {
                    d.at(
                        &a.freq_hz.as_ref().expect("range given").span(),
                        format!("analysis '{name}': a log sweep needs lo > 0"),
                    );
                }
                let outputs: Vec<usize> = match &a.outputs {
                    None => sensors.iter().map(|s| s.output).collect(),
                    Some(list) => list
                        .iter()
                        .filter_map(|o| {
                            let i = plant.output(o.get_ref());
                            if i.is_none() {
                                d.at(
                                    &o.span(),
                                    format!(
                                        "analysis '{name}': no plant output named '{}'",
                                        o.get_ref()
                                    ),
                                );
                            }
                            i
                        })
                        .collect(),
                };
                if spec.load_cases.is_empty() {
                    d.at(
                        &a.kind.span(),
                        format!(
                            "analysis '{name}': a sweep needs [[load_cases]] to drive the plant"
                        ),
                    );
                }
                let normalize_by = a.normalize_by.as_ref().and_then(|n| {
                    let pos = plant
                        .output(n.get_ref())
                        .and_then(|o| outputs.iter().position(|&x| x == o));
                    if pos.is_none() {
                        d.at(
                            &n.span(),
                            format!(
                                "analysis '{name}': normalize_by '{}' must be one of the sweep's outputs",
                                n.get_ref()
                            ),
                        );
                    }
                    pos
                });
                match (range, points) {
                    (Some((lo, hi)), Some(n)) => {
                        let omegas = (0..n)
                            .map(|k| {
                                let t = k as f64 / (n - 1) as f64;
                                let f = if log && lo > 0.0 {
                                    lo * (hi / lo).powf(t)
                                } else {
                                    lo + (hi - lo) * t
                                };
                                2.0 * PI * f
                            })
                            .collect();
                        Some(AnalysisKind::Sweep {
                            omegas_rad_s: omegas,
                            outputs,
                            normalize_by,
                        })
                    }
                    _ => None,
                }
            }
            other => {
                d.at(
                    &a.kind.span(),
                    format!(
                        "analysis '{name}': unknown kind '{other}' (one of {})",
                        ANALYSIS_KINDS.map(|k| k.0).join(", ")
                    ),
                );
                None
            }
        };
        if let (Some(c), false) = (&a.cb_modes, a.kind.get_ref() == "modes") {
            d.at(
                &c.span(),
                format!("analysis '{name}': cb_modes belongs to a modes analysis"),
            );
        }
        if let Some(kind) = &kind {
            // Periodic devices have a harmonic closure, not a K(ω): harmonic analyses only.
            let used: Vec<usize> = match kind {
                AnalysisKind::Harmonic | AnalysisKind::Stability | AnalysisKind::Modes { .. } => {
                    Vec::new()
                }
                AnalysisKind::Tune(t) => vec![t.set],
                _ => device_sets.clone(),
            };
            for si in used {
                if let Some(&pi) = sets[si].members.iter().find(|&&i| devices[i].periodic) {
                    d.at(
                        &a.kind.span(),
                        format!(
                            "analysis '{name}': device set '{}' holds the periodic device '{}', which only harmonic analyses evaluate (give this analysis device_sets without it)",
                            sets[si].name, devices[pi].recipe.name
                        ),
                    );
                }
            }
        }
        if let Some(kind) = kind {
            out.push(Analysis {
                name: name.clone(),
                kind,
                load_cases,
                device_sets,
            });
        }
    }
    out
}

fn validate_modes(
    spec: &ScenarioSpec,
    a: &AnalysisSpec,
    name: &str,
    structure: Option<&StructureModel>,
    d: &mut Diagnostics,
) -> Option<AnalysisKind> {
    if spec.plant.get_ref().kind.get_ref() != "structure" {
        d.at(
            &a.kind.span(),
            format!(
                "analysis '{name}': a modes analysis needs a structure plant ([plant] kind = \"structure\")"
            ),
        );
        return None;
    }
    let mut cb_modes = Vec::new();
    if let Some(c) = &a.cb_modes {
        for &n in c.get_ref() {
            if !(0..=100_000).contains(&n) {
                d.at(
                    &c.span(),
                    format!("analysis '{name}': cb_modes entries must be mode counts between 0 and 100000, got {n}"),
                );
                return None;
            }
            if cb_modes.contains(&(n as usize)) {
                d.at(
                    &c.span(),
                    format!("analysis '{name}': cb_modes lists {n} twice"),
                );
                return None;
            }
            cb_modes.push(n as usize);
        }
        if let Some(s) = structure
            && !cb_modes.is_empty()
            && !s.has_reductions()
        {
            d.at(
                &c.span(),
                format!(
                    "analysis '{name}': cb_modes needs a component with a [components.cb] table (its boundary) in {}",
                    s.file.display()
                ),
            );
            return None;
        }
    }
    Some(AnalysisKind::Modes { cb_modes })
}

fn band_fraction(a: &AnalysisSpec, name: &str, d: &mut Diagnostics) -> Option<f64> {
    match &a.speed_band_percent {
        None => Some(0.05),
        Some(p) if p.get_ref().is_finite() && *p.get_ref() > 0.0 && *p.get_ref() < 100.0 => {
            Some(p.get_ref() / 100.0)
        }
        Some(p) => {
            d.at(
                &p.span(),
                format!(
                    "analysis '{name}': speed_band_percent must lie in (0, 100), got {}",
                    p.get_ref()
                ),
            );
            None
        }
    }
}

fn sample_count(a: &AnalysisSpec, name: &str, d: &mut Diagnostics) -> Option<usize> {
    match &a.samples {
        None => Some(11),
        Some(p) if (2..=10_000).contains(p.get_ref()) => Some(*p.get_ref() as usize),
        Some(p) => {
            d.at(
                &p.span(),
                format!(
                    "analysis '{name}': samples must be between 2 and 10000, got {}",
                    p.get_ref()
                ),
            );
            None
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn validate_tune(
    spec: &ScenarioSpec,
    a: &AnalysisSpec,
    name: &str,
    loads: &[LoadCase],
    load_cases: &[usize],
    sets: &[DeviceSet],
    devices: &[ScenarioDevice],
    d: &mut Diagnostics,
) -> Option<AnalysisKind> {
    let robust = a.kind.get_ref() == "robust-tune";
    if spec.load_cases.is_empty() {
        d.at(
            &a.kind.span(),
            format!("analysis '{name}': tuning needs [[load_cases]]"),
        );
    }
    let freqs: Vec<f64> = load_cases.iter().map(|&i| loads[i].omega_rad_s).collect();
    if freqs
        .windows(2)
        .any(|w| (w[0] - w[1]).abs() > 1e-9 * w[0].abs())
    {
        d.at(&a.kind.span(), format!("analysis '{name}': the tuned load cases must share one frequency (run one tuning per frequency)"));
    }
    let set = match &a.device_set {
        Some(s) => {
            let i = sets.iter().position(|x| x.name == *s.get_ref());
            if i.is_none() {
                d.at(
                    &s.span(),
                    format!("analysis '{name}': no device set named '{}'", s.get_ref()),
                );
            }
            i
        }
        None if sets.is_empty() => {
            d.at(
                &a.kind.span(),
                format!("analysis '{name}': there is no device set to tune"),
            );
            None
        }
        None => Some(0),
    };
    let Some(vars) = &a.tune else {
        d.at(&a.kind.span(), format!("analysis '{name}': give the variables: tune = [{{ device, parameter, lower, upper }}, …]"));
        return None;
    };
    let mut variables = Vec::new();
    for v in vars {
        let v = v.get_ref();
        let dev = devices
            .iter()
            .position(|x| x.recipe.name == *v.device.get_ref());
        let Some(di) = dev else {
            d.at(
                &v.device.span(),
                format!(
                    "analysis '{name}': no device named '{}'",
                    v.device.get_ref()
                ),
            );
            continue;
        };
        if let Some(si) = set
            && !sets[si].members.contains(&di)
        {
            d.at(
                &v.device.span(),
                format!(
                    "analysis '{name}': device '{}' is not a treatment of the tuned set",
                    v.device.get_ref()
                ),
            );
        }
        let (lo, hi) = (*v.lower.get_ref(), *v.upper.get_ref());
        let log = match v.scale.as_ref().map(|s| s.get_ref().as_str()) {
            None | Some("log") => true,
            Some("linear") => false,
            Some(other) => {
                d.at(
                    &v.scale.as_ref().expect("given").span(),
                    format!("analysis '{name}': scale '{other}' is not log or linear"),
                );
                true
            }
        };
        if !(lo.is_finite() && hi.is_finite() && lo < hi) || (log && lo <= 0.0) {
            d.at(&v.lower.span(), format!("analysis '{name}': bounds [{lo}, {hi}] must be finite with lower < upper (and lower > 0 on a log scale)"));
        }
        let start = v.start.as_ref().map(|s| *s.get_ref());
        if let Some(s0) = start
            && !(lo..=hi).contains(&s0)
        {
            d.at(
                &v.start.as_ref().expect("given").span(),
                format!("analysis '{name}': start {s0} lies outside [{lo}, {hi}]"),
            );
        }
        if let Ok(params) = devices[di].recipe.parameters(1.0)
            && !params.iter().any(|p| p.name == *v.parameter.get_ref())
        {
            d.at(
                &v.parameter.span(),
                format!(
                    "analysis '{name}': device '{}' has no parameter '{}' (it has {})",
                    v.device.get_ref(),
                    v.parameter.get_ref(),
                    params
                        .iter()
                        .map(|p| p.name.clone())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            );
        }
        variables.push((di, v.parameter.get_ref().clone(), lo, hi, start, log));
    }
    let over_parameter = match a.over.as_ref().map(|o| (o.get_ref().as_str(), o.span())) {
        None | Some(("rotor-speed", _)) => false,
        Some(("parameter", span)) => {
            if !robust {
                d.at(
                    &span,
                    format!("analysis '{name}': over belongs to a robust-tune"),
                );
            }
            if spec.plant.get_ref().kind.get_ref() != "family" {
                d.at(&span, format!("analysis '{name}': over = \"parameter\" needs a family plant (plant.kind = \"family\")"));
            }
            true
        }
        Some((other, span)) => {
            d.at(
                &span,
                format!("analysis '{name}': over '{other}' is not rotor-speed or parameter"),
            );
            false
        }
    };
    let worst_stat = match a.statistic.as_ref().map(|s| s.get_ref().as_str()) {
        None | Some("worst") => true,
        Some("mean") => false,
        Some(_) => true,
    };
    let over_parameter = if over_parameter && robust {
        let values = match (&a.values, &spec.plant.get_ref().grid) {
            (Some(v), _) => v.get_ref().clone(),
            (None, Some(g)) => g.get_ref().clone(),
            (None, None) => Vec::new(),
        };
        if values.len() < 2
            || values.windows(2).any(|w| w[0] >= w[1])
            || values.iter().any(|v| !v.is_finite())
        {
            d.at(&a.kind.span(), format!("analysis '{name}': the parameter values of a robust tune must be at least two finite, strictly increasing numbers"));
        }
        Some((values, worst_stat))
    } else {
        None
    };
    let robust_spec = if robust && over_parameter.is_none() {
        let h = band_fraction(a, name, d)?;
        let n = sample_count(a, name, d)?;
        let worst = match a.statistic.as_ref().map(|s| s.get_ref().as_str()) {
            None | Some("worst") => true,
            Some("mean") => false,
            Some(other) => {
                d.at(
                    &a.statistic.as_ref().expect("given").span(),
                    format!("analysis '{name}': statistic '{other}' is not worst or mean"),
                );
                true
            }
        };
        Some((h, n, worst))
    } else {
        None
    };
    let starts = match &a.starts {
        None => 4,
        Some(s) if (1..=1000).contains(s.get_ref()) => *s.get_ref() as usize,
        Some(s) => {
            d.at(
                &s.span(),
                format!(
                    "analysis '{name}': starts must be between 1 and 1000, got {}",
                    s.get_ref()
                ),
            );
            4
        }
    };
    Some(AnalysisKind::Tune(TuneSpec {
        set: set?,
        variables,
        robust: robust_spec,
        over_parameter,
        starts,
    }))
}
