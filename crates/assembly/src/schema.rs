//! The TOML schema of a scenario, as serde structures.
//!
//! Every table denies unknown keys, so a misspelt key stops parsing with its line and column.
//! Values whose place a later validation error must name are [`Spanned`]. Tagged enums are
//! avoided on purpose: serde buffers their content and the spans would be lost. The keys and
//! their units are documented in docs/scenario-format.md.

use serde::Deserialize;
use toml::Spanned;

/// A whole scenario file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSpec {
    /// Scenario name (default: the file stem); names the result folder.
    pub name: Option<Spanned<String>>,
    /// Free text.
    pub description: Option<String>,
    /// The rotor: blades and speed.
    pub rotor: Spanned<RotorSpec>,
    /// The nominal plant.
    pub plant: Spanned<PlantSpec>,
    /// Harmonic load cases.
    #[serde(default)]
    pub load_cases: Vec<Spanned<LoadCaseSpec>>,
    /// Performance sensors with their weights (the objective's W, diagonal).
    #[serde(default)]
    pub sensors: Vec<Spanned<SensorSpec>>,
    /// Vibration devices and occupants attached to the plant.
    #[serde(default)]
    pub devices: Vec<Spanned<DeviceSpec>>,
    /// Force actuators for harmonic (active) control.
    #[serde(default)]
    pub actuators: Vec<Spanned<crate::model::ActuatorSpec>>,
    /// Linear feedback controllers K(s) from sensors to actuators.
    #[serde(default)]
    pub controllers: Vec<Spanned<crate::model::ControllerSpec>>,
    /// Named sets of treatment devices evaluated together (default: one set with every treatment).
    #[serde(default)]
    pub device_sets: Vec<Spanned<DeviceSetSpec>>,
    /// What to compute.
    #[serde(default)]
    pub analyses: Vec<Spanned<AnalysisSpec>>,
    /// The objective's frequency weighting and parameter costs (the sensor weights W are in
    /// `[[sensors]]`).
    pub objective: Option<Spanned<ObjectiveSpec>>,
    /// How the terminal report is made.
    pub report: Option<Spanned<ReportSpec>>,
}

/// `[report]`: how the terminal report of a run is made (summary.json and the tables hold every
/// channel regardless).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReportSpec {
    /// A sensor counts for a record's "worst" when its nominal response is at least this fraction
    /// of the load case's largest nominal sensor response, in [0, 1] (default 0.1).
    pub significant_fraction: Option<Spanned<f64>>,
}

/// `[objective]`: J = Σ wᵢ|hᵢ(ω) zᵢ|² + Σ r_k (g_k/g_ref,k)².
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectiveSpec {
    /// `none` (default) or `seated`: ISO 2631-1 weighting of every acceleration sensor that names
    /// none itself, Wk on z and Wd on x and y (a seated person's translational axes).
    pub iso_weighting: Option<Spanned<String>>,
    /// R (diagonal): a cost on device parameters, the paper's gᴴRg.
    #[serde(default)]
    pub parameter_costs: Vec<Spanned<ParameterCostSpec>>,
}

/// One diagonal entry of R: `weight · (value / reference)²`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParameterCostSpec {
    /// Device name (a treatment).
    pub device: Spanned<String>,
    /// Parameter name (SI, unit in the name), e.g. `beater_mass_kg`.
    pub parameter: Spanned<String>,
    /// Dimensionless weight (≥ 0): the cost when the parameter equals `reference`.
    pub weight: Spanned<f64>,
    /// Reference value in the parameter's SI unit (> 0).
    pub reference: Spanned<f64>,
}

/// `[[devices]]`: a device attached to plant channels.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeviceSpec {
    /// Unique name.
    pub name: Spanned<String>,
    /// msa, davi, tma, live, mva, wan-schimmels, boileau-rakheja, network.
    pub preset: Spanned<String>,
    /// Axis of the terminals: x, y, z or a named direction (default: the preset's, `z` for
    /// vertical devices).
    pub axis: Option<Spanned<String>>,
    /// One entry per terminal, in the preset's documented order.
    pub terminals: Vec<Spanned<TerminalSpec>>,
    /// Parameters by name (SI, the unit in the name: `beater_mass_kg`, `spring_stiffness_n_per_m`),
    /// each key and value with its place.
    #[serde(default)]
    pub params: std::collections::BTreeMap<Spanned<String>, Spanned<toml::Value>>,
    /// Occupants: a seat cushion under the body.
    pub cushion: Option<Spanned<CushionSpec>>,
    /// Network preset: internal DOF labels.
    pub internal: Option<Vec<Spanned<String>>>,
    /// Network preset: its elements.
    pub elements: Option<Vec<Spanned<ElementSpec>>>,
}

/// Where a device terminal touches the plant.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TerminalSpec {
    /// A short label (default: the preset's).
    pub label: Option<Spanned<String>>,
    /// The plant output giving the terminal's absolute motion (displacement, velocity or
    /// acceleration; converted exactly).
    pub motion: Spanned<String>,
    /// The plant input on which the device's force acts (a force or moment).
    pub force: Spanned<String>,
}

/// A seat cushion between the seat and an occupant.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CushionSpec {
    /// Cushion stiffness, N/m.
    pub stiffness_n_per_m: Spanned<f64>,
    /// Cushion damping, N s/m.
    pub damping_n_s_per_m: Spanned<f64>,
    /// Mass of the cushion's top layer, kg (default 0.5).
    pub top_mass_kg: Option<Spanned<f64>>,
}

/// One element of a general lumped network. DOFs are named by terminal label or internal label.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ElementSpec {
    /// Unique name; its parameters are `<name>.<property>`.
    pub name: Spanned<String>,
    /// mass, spring, damper or lever.
    pub kind: Spanned<String>,
    /// Mass: its DOF.
    pub dof: Option<Spanned<String>>,
    /// Spring, damper: the two DOFs (`"ground"` for the second end to ground).
    pub between: Option<Spanned<Vec<String>>>,
    /// Mass and lever: kg.
    pub mass_kg: Option<Spanned<f64>>,
    /// Spring: N/m.
    pub stiffness_n_per_m: Option<Spanned<f64>>,
    /// Spring: structural loss factor η (k(1 + jη)).
    pub loss_factor: Option<Spanned<f64>>,
    /// Spring or damper: viscous damping, N s/m.
    pub damping_n_s_per_m: Option<Spanned<f64>>,
    /// Lever: the mass moves as Σ aᵢ x_i: `{ dof = coefficient, … }`.
    pub coefficients: Option<Spanned<toml::Table>>,
}

/// `[[device_sets]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeviceSetSpec {
    /// Unique name.
    pub name: Spanned<String>,
    /// Treatment devices in the set (fixtures are always present).
    pub devices: Vec<Spanned<String>>,
}

/// `[rotor]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotorSpec {
    /// Number of blades N_b (at least 2).
    pub blades: Spanned<i64>,
    /// Rotor speed, rpm (give this or `omega_rad_s`).
    pub rpm: Option<Spanned<f64>>,
    /// Rotor speed Ω, rad/s (give this or `rpm`).
    pub omega_rad_s: Option<Spanned<f64>>,
}

/// `[plant]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantSpec {
    /// `"state-space"` (matrices from files) or `"structure"` (a structure file).
    pub kind: Spanned<String>,
    /// Structure plant: the structure file (docs/structure-format.md), relative to the scenario
    /// file. Its `[[forces]]` are the plant's inputs, its `[[sensors]]` its outputs.
    pub structure: Option<Spanned<String>>,
    /// A (n×n): `file.mtx` or `file.op4:NAME`, relative to the scenario file.
    pub a: Option<Spanned<String>>,
    /// B (n×m).
    pub b: Option<Spanned<String>>,
    /// C (p×n).
    pub c: Option<Spanned<String>>,
    /// D (p×m); zero when omitted.
    pub d: Option<Spanned<String>>,
    /// A MATLAB v5 .mat file with variables A, B, C and (optionally) D, instead of a … d.
    pub mat: Option<Spanned<String>>,
    /// Input channels, in the column order of B.
    pub inputs: Option<Vec<Spanned<ChannelSpec>>>,
    /// Output channels, in the row order of C.
    pub outputs: Option<Vec<Spanned<ChannelSpec>>>,
    /// A CSV file `name,quantity[,axis]` with the input channels (instead of `inputs`).
    pub inputs_file: Option<Spanned<String>>,
    /// A CSV file `name,quantity[,axis]` with the output channels (instead of `outputs`).
    pub outputs_file: Option<Spanned<String>>,
    /// Poles below this natural frequency (Hz) are rigid-body poles (default 0.01 Hz, or the
    /// structure's `rigid_threshold_hz` for a structure plant).
    pub rigid_body_threshold_hz: Option<Spanned<f64>>,
    /// Structure plant: the rotor's blades in multiblade coordinates, coupled to the hub.
    pub rotor: Option<Spanned<RotorPlantSpec>>,
    /// Structure plant: flight mechanics in place of the free rigid-body modes.
    pub flight: Option<Spanned<StructureFlightSpec>>,
    /// Interconnect plant: the subsystems.
    pub subsystems: Option<Vec<Spanned<SubsystemSpec>>>,
    /// Interconnect plant: explicit connections `{ from = "sub.out", to = "sub.in", gain? }`.
    pub connections: Option<Vec<Spanned<ConnectionSpec>>>,
    /// Interconnect plant: inputs that add several drivers.
    pub sums: Option<Vec<String>>,
    /// Interconnect plant: `by-name` (default: an input is driven by the output of the same
    /// name) or `explicit` (connections only).
    pub implicit: Option<Spanned<String>>,
    /// Interconnect plant: `reject` (default: an algebraic loop is an error) or `solve`
    /// (well-posed loops are solved).
    pub algebraic_loops: Option<Spanned<String>>,
    /// Interconnect plant: the plant's inputs, in order (default: every undriven input).
    pub external_inputs: Option<Vec<String>>,
    /// Interconnect plant: the plant's outputs, in order (default: every output that drives
    /// nothing).
    pub external_outputs: Option<Vec<String>>,
    /// Family plant: the parameter's name, unit in the name (`forward_speed_m_s`).
    pub parameter: Option<Spanned<String>>,
    /// Family plant: the grid values, strictly increasing.
    pub grid: Option<Spanned<Vec<f64>>>,
    /// Family plant: the value every analysis but `parameter` runs at (default: the first grid
    /// value).
    pub value: Option<Spanned<f64>>,
    /// Family plant: `linear` or `cubic` (default) interpolation between grid points.
    pub interpolation: Option<Spanned<String>>,
    /// Family plant: one plant per grid value, in grid order (any other plant kind).
    pub points: Option<Vec<Spanned<Box<PlantSpec>>>>,
}

/// `[[plant.subsystems]]`: one block of an interconnect plant. Exactly one of `plant`, `servo`,
/// `flight`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SubsystemSpec {
    /// Unique name (no dots); its channels are `name.channel` or the bare channel name.
    pub name: Spanned<String>,
    /// A plant of its own (state-space from files or a structure), as `[plant]`.
    pub plant: Option<Spanned<Box<PlantSpec>>>,
    /// A second-order servo actuator.
    pub servo: Option<Spanned<ServoSpec>>,
    /// A rigid-body flight-mechanics block from stability and control derivatives.
    pub flight: Option<Spanned<FlightSpec>>,
}

/// `servo`: G(s) = g ω_a² / (s² + 2ζ_a ω_a s + ω_a²) from `command` (a signal) to `output`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoSpec {
    /// Command input channel name (quantity signal).
    pub command: Spanned<String>,
    /// Output channel name.
    pub output: Spanned<String>,
    /// Output quantity (force, displacement, …; default signal).
    pub output_quantity: Option<Spanned<String>>,
    /// Bandwidth (natural frequency) f_a, Hz.
    pub bandwidth_hz: Spanned<f64>,
    /// Damping ratio ζ_a.
    pub damping_ratio: Spanned<f64>,
    /// Static gain (output per command; default 1).
    pub gain: Option<Spanned<f64>>,
}

/// `flight`: a 6-DOF rigid body (Padfield's convention, mass-normalised derivatives).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlightSpec {
    /// Trim forward speed U₀, m/s.
    pub u0_m_s: Spanned<f64>,
    /// Trim vertical speed W₀, m/s (default 0).
    pub w0_m_s: Option<Spanned<f64>>,
    /// Trim pitch attitude Θ₀, rad (default 0).
    pub theta0_rad: Option<Spanned<f64>>,
    /// Gravity, m/s² (default 9.80665).
    pub gravity_m_s2: Option<Spanned<f64>>,
    /// `{ x_u, x_w, x_q, z_u, z_w, z_q, m_u, m_w, m_q }` (SI, per unit mass or inertia).
    pub longitudinal: Spanned<toml::Table>,
    /// `{ y_v, y_p, y_r, l_v, l_p, l_r, n_v, n_p, n_r }` (optional: longitudinal only without).
    pub lateral: Option<Spanned<toml::Table>>,
    /// Control derivatives `[{ channel, x?, y?, z?, l?, m?, n? }, …]` (per unit control).
    #[serde(default)]
    pub controls: Vec<Spanned<toml::Table>>,
}

/// `[plant.flight]` (structure plants): a 6-DOF flight-mechanics block that replaces the
/// structure's free rigid-body dynamics (the derivatives act on the rigid-body modal coordinates;
/// no second rigid inertia is added).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StructureFlightSpec {
    /// Six outputs of one point: displacements along x, y, z and rotations about x, y, z
    /// (structural axes), from which the rigid-body mode shapes, the rigid mass matrix and the
    /// CG are read.
    pub reference_outputs: Spanned<Vec<String>>,
    /// Structural to body axes, a proper rotation (default diag(−1, 1, −1): x aft, y starboard,
    /// z up to body x forward, y starboard, z down).
    pub structure_to_body: Option<Spanned<[[f64; 3]; 3]>>,
    /// `[plant.flight.derivatives]`: the trim and derivatives (lateral ones required here), as
    /// a subsystem's `flight`.
    pub derivatives: Spanned<FlightSpec>,
}

/// `[[plant.connections]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConnectionSpec {
    /// The driving output, `sub.out` or a bare name.
    pub from: Spanned<String>,
    /// The driven input(s), `sub.in` or a bare name (every input of that name).
    pub to: Spanned<String>,
    /// Gain (default 1).
    pub gain: Option<Spanned<f64>>,
}

/// `[plant.rotor]`: the first flap and lag mode of each blade, in multiblade coordinates, coupled
/// to the structure's hub (docs/rotor-multiblade.md). N_b and Ω come from `[rotor]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotorPlantSpec {
    /// `true` (default) attaches the rotor; `false` keeps the table but leaves the plant alone.
    pub enabled: Option<bool>,
    /// The hub node's displacement outputs along global x, y, z (and rotation outputs about x,
    /// y for the hub tilt), in that order.
    pub hub_outputs: Spanned<Vec<String>>,
    /// Blade mass outboard of the hinge M_b, kg.
    pub blade_mass_kg: Spanned<f64>,
    /// First mass moment about the hinge S_b, kg·m.
    pub blade_first_moment_kg_m: Spanned<f64>,
    /// Flap/lag inertia about the hinge I_b, kg·m².
    pub blade_inertia_kg_m2: Spanned<f64>,
    /// Hinge offset from the rotor axis e, m.
    pub hinge_offset_m: Spanned<f64>,
    /// First flap frequency in the rotating frame at Ω, Hz.
    pub flap_freq_hz: Spanned<f64>,
    /// First lag frequency in the rotating frame at Ω, Hz.
    pub lag_freq_hz: Spanned<f64>,
    /// Flap damping ratio (structural and aerodynamic).
    pub flap_damping_ratio: Spanned<f64>,
    /// Lag damping ratio (the lag damper).
    pub lag_damping_ratio: Spanned<f64>,
    /// `counter-clockwise` (default, from +x towards +y seen from above) or `clockwise`.
    pub rotation: Option<Spanned<String>>,
    /// `in-structure` (default: the structure already lumps the blades' mass at the hub) or
    /// `added`.
    pub blade_inertia: Option<Spanned<String>>,
}

/// One channel of a state-space plant.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChannelSpec {
    /// Unique name (`hub.fz`, `ckpt1.az`).
    pub name: Spanned<String>,
    /// force, moment, displacement, velocity, acceleration, rotation, angular_velocity,
    /// angular_acceleration or signal.
    pub quantity: Spanned<String>,
    /// Direction: x, y, z or a named direction (default: the last letter of the name's last
    /// segment when it is x, y or z).
    pub axis: Option<Spanned<String>>,
}

/// `[[load_cases]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadCaseSpec {
    /// Unique name.
    pub name: Spanned<String>,
    /// Load frequency as a multiple of the rotor speed (default: N_b, the blade-passage frequency).
    pub per_rev: Option<Spanned<f64>>,
    /// Load frequency, Hz (instead of `per_rev`).
    pub freq_hz: Option<Spanned<f64>>,
    /// The harmonic forces and moments.
    pub forces: Vec<Spanned<ForceSpec>>,
}

/// One harmonic force or moment of a load case: `Re(A e^{jφ} e^{jωt})`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceSpec {
    /// Input channel (a force or moment).
    pub channel: Spanned<String>,
    /// Peak amplitude, N or N·m.
    pub amplitude: Spanned<f64>,
    /// Phase, degrees (default 0).
    pub phase_deg: Option<Spanned<f64>>,
}

/// `[[sensors]]`: a performance sensor and its weight.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// Output channel.
    pub channel: Spanned<String>,
    /// Weight in J = Σ wᵢ|zᵢ|², in 1/(unit of the channel)² (default 1).
    pub weight: Option<Spanned<f64>>,
    /// ISO 2631-1 frequency weighting of this (acceleration) sensor: `Wk`, `Wd`, `Wc`, `We`,
    /// `Wj`, `Wf` or `none` (default: the `[objective]` table's `iso_weighting`).
    pub iso_weighting: Option<Spanned<String>>,
}

/// `[[analyses]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnalysisSpec {
    /// Unique name; names the CSV file.
    pub name: Spanned<String>,
    /// `harmonic`, `sweep`, `stability`, `tune`, `robust-tune`, `rpm` or `modes`.
    pub kind: Spanned<String>,
    /// Load cases to run (default: all).
    pub load_cases: Option<Vec<Spanned<String>>>,
    /// Device sets to compare with the nominal plant (default: all).
    pub device_sets: Option<Vec<Spanned<String>>>,
    /// Sweep: the frequency range `[lo, hi]`, Hz.
    pub freq_hz: Option<Spanned<Vec<f64>>>,
    /// Sweep: number of frequencies (default 400).
    pub points: Option<Spanned<i64>>,
    /// Sweep: log spacing (default true).
    pub log: Option<bool>,
    /// Sweep: output channels to record (default: the sensors, or every output).
    pub outputs: Option<Vec<Spanned<String>>>,
    /// Sweep: one of the recorded outputs (e.g. the seat's floor acceleration) by which every
    /// device internal output is also divided, as in the paper's Figs. 9–12.
    pub normalize_by: Option<Spanned<String>>,
    /// Tune: the device set whose treatments are tuned (default: the first set).
    pub device_set: Option<Spanned<String>>,
    /// Tune: the variables.
    pub tune: Option<Vec<Spanned<TuneVarSpec>>>,
    /// Robust tune and rpm: half-width of the rotor-speed band, percent of Ω₀ (default 5).
    pub speed_band_percent: Option<Spanned<f64>>,
    /// Robust tune and rpm: number of rotor speeds in the band (default 11).
    pub samples: Option<Spanned<i64>>,
    /// Robust tune: `worst` (default) or `mean` of J over the band.
    pub statistic: Option<Spanned<String>>,
    /// Tune: number of multi-start points (default 4; one variable uses a grid scan and Brent).
    pub starts: Option<Spanned<i64>>,
    /// Modes (structure plants): the Craig–Bampton mode counts tabulated after the full model
    /// (default none).
    pub cb_modes: Option<Spanned<Vec<i64>>>,
    /// Parameter (family plants): the parameter values (default: the grid); robust tune with
    /// `over = "parameter"`: the values J is taken over.
    pub values: Option<Spanned<Vec<f64>>>,
    /// Robust tune: `rotor-speed` (default) or `parameter` (over a family plant's parameter).
    pub over: Option<Spanned<String>>,
    /// Study: the harmonic or tune analysis run on every sample.
    pub analysis: Option<Spanned<String>>,
    /// Study: `monte-carlo`, `latin-hypercube` or `grid`.
    pub method: Option<Spanned<String>>,
    /// Study: the seed of the draws (default 0).
    pub seed: Option<Spanned<i64>>,
    /// Study: the quantities drawn.
    pub vary: Option<Vec<Spanned<crate::model::study::VarySpec>>>,
    /// Study: the probability that PI exceeds this limit, percent, is reported.
    pub pi_limit_percent: Option<Spanned<f64>>,
    /// Study: the probability that the worst sensor ratio exceeds this limit is reported.
    pub ratio_limit: Option<Spanned<f64>>,
    /// Harmonic, tune, robust-tune, rpm, parameter and harmonic control: the analysis's own
    /// performance sensors, written as `[[sensors]]` entries (default: the scenario's).
    pub sensors: Option<Vec<Spanned<SensorSpec>>>,
    /// Harmonic control: the actuators (default: all).
    pub actuators: Option<Vec<Spanned<String>>>,
    /// Harmonic control: the effort weight r of R_u = r·I, in J's unit per N² (default 0).
    pub effort_weight: Option<Spanned<f64>>,
    /// Harmonic control: the step gain β of the iterative update (default 1).
    pub step_gain: Option<Spanned<f64>>,
    /// Harmonic control: the steps of the iterative update (default 20).
    pub iterations: Option<Spanned<i64>>,
    /// Feedback control: the `[[controllers]]` closed together (default: all).
    pub controllers: Option<Vec<Spanned<String>>>,
}

/// One tuning variable: a device parameter with bounds.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TuneVarSpec {
    /// Device name (a treatment of the tuned set).
    pub device: Spanned<String>,
    /// Parameter name (SI, unit in the name), e.g. `spring_stiffness_n_per_m`.
    pub parameter: Spanned<String>,
    /// Lower bound.
    pub lower: Spanned<f64>,
    /// Upper bound.
    pub upper: Spanned<f64>,
    /// Start (default: the device's value, i.e. its tuning formula where the scenario used one).
    pub start: Option<Spanned<f64>>,
    /// `log` (default, for masses and stiffnesses) or `linear`.
    pub scale: Option<Spanned<String>>,
}
