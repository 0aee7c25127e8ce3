//! The preset registry: each preset a scenario may name is described once, by a
//! [`PresetDescriptor`] next to the code that implements it, and everything that needs to know
//! presets (the scenario validator, `rotorvib list`, the tables of docs/devices.md) reads those
//! descriptors.
//!
//! A descriptor holds the preset's name, its role (a treatment under evaluation or a fixture that
//! belongs to the baseline), its terminals in documented order, its parameters (name, unit,
//! physical bounds, meaning, and whether it is required, has a default, or is one of two
//! alternatives) and its builder. A default is given only where it hides no physical choice
//! (an undamped spring when no damping is given is stated as such in the meaning).
//!
//! This crate describes the presets it implements ([`device_presets`]); `rotorvib-human`, which
//! sits above it, describes the occupants and collects the full list
//! (`rotorvib_human::all_presets`).
//!
//! ```
//! use rotorvib_devices::{PresetInput, TerminalAxis, device_presets, find_preset};
//! let msa = find_preset(device_presets(), "msa").unwrap();
//! assert_eq!(msa.terminals, &["end1", "end2"]);
//! let params = [("beater_mass_kg".to_string(), 2.0), ("spring_stiffness_n_per_m".to_string(), 1e5)];
//! let axis = TerminalAxis::Along("strut1".into());
//! let built = msa.build(&PresetInput::new(&params, &axis, 31.4)).unwrap();
//! assert!(built.as_device().is_some());
//! ```

use crate::device::{Bounds, Device, Role, Terminal, TerminalAxis};
use crate::error::DeviceError;
use crate::network::{Element, Network, SpringProps};
use crate::pendulum::{
    HubPendulumConfig, HubPendulumSet, PendulumPlane, SpinDirection, pendulum_length_m,
};
use crate::periodic::{AnisotropicMva, AnisotropicMvaConfig, PeriodicDevice};
use crate::presets::{
    Davi, DaviConfig, Elastomer, IsotropicMva, IsotropicMvaConfig, Live, LiveConfig, Msa,
    MsaConfig, PortLiquid, Tma, TmaConfig,
};
use thiserror::Error;

/// Whether a preset belongs to the baseline.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PresetRole {
    /// Always [`Role::Treatment`].
    Treatment,
    /// Always [`Role::Fixture`].
    Fixture,
    /// Chosen by the scenario (the general network: `fixture = 1`).
    Chosen,
}

impl PresetRole {
    /// The word used in `rotorvib list` and the docs.
    pub fn name(self) -> &'static str {
        match self {
            PresetRole::Treatment => "treatment",
            PresetRole::Fixture => "fixture",
            PresetRole::Chosen => "treatment or fixture",
        }
    }
}

/// Whether a parameter must be given.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Presence {
    /// It must be given.
    Required,
    /// It may be omitted; then it takes this value (stated in the meaning).
    Default(f64),
    /// Exactly one of this parameter and the named other one must be given.
    EitherOr(&'static str),
}

/// One parameter of a preset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PresetParameter {
    /// The key in the scenario's `params` table (the unit in the name).
    pub name: &'static str,
    /// SI unit (`1` for a ratio, `-` for a count or a switch).
    pub unit: &'static str,
    /// Physical range.
    pub bounds: Bounds,
    /// What it is, in a few words.
    pub meaning: &'static str,
    /// Required, defaulted or one of two.
    pub presence: Presence,
    /// Whether the built device offers it for tuning (`set_parameter`).
    pub tunable: bool,
}

/// A general network's shape, given by the scenario (terminal labels, internal labels,
/// elements).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NetworkSpec {
    /// Terminal labels, in order.
    pub terminals: Vec<String>,
    /// Internal DOF labels, in order.
    pub internal: Vec<String>,
    /// Elements on DOFs numbered terminals first, then internal.
    pub elements: Vec<Element>,
}

/// A seat cushion between the seat pan (the terminal) and an occupant: a spring–damper with the
/// foam's moving mass lumped at its top, part of the occupant fixture. No default: cushion
/// properties vary by a factor of ten between designs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CushionConfig {
    /// Cushion stiffness under the occupant, N/m (> 0).
    pub stiffness_n_per_m: f64,
    /// Cushion damping, N s/m (≥ 0).
    pub damping_n_s_per_m: f64,
    /// Mass moving with the cushion top, kg (≥ 0).
    pub top_mass_kg: f64,
}

/// What a builder receives: the scenario's parameters in file order (a later key wins), the
/// terminal axis, the rotor speed (for presets that rotate with the mast) and the optional parts
/// some presets take.
#[derive(Debug, Clone, Copy)]
pub struct PresetInput<'a> {
    /// `(key, value)` in file order.
    pub params: &'a [(String, f64)],
    /// Terminal axis (a strut name, z, …).
    pub axis: &'a TerminalAxis,
    /// Rotor speed Ω, rad/s.
    pub rotor_speed_rad_s: f64,
    /// The general network's shape (`network` preset only).
    pub network: Option<&'a NetworkSpec>,
    /// A seat cushion (occupant presets only).
    pub cushion: Option<CushionConfig>,
}

impl<'a> PresetInput<'a> {
    /// Parameters, axis and rotor speed, without network or cushion.
    pub fn new(
        params: &'a [(String, f64)],
        axis: &'a TerminalAxis,
        rotor_speed_rad_s: f64,
    ) -> Self {
        PresetInput {
            params,
            axis,
            rotor_speed_rad_s,
            network: None,
            cushion: None,
        }
    }

    /// The last value given for `key`.
    pub fn get(&self, key: &str) -> Option<f64> {
        self.params
            .iter()
            .rev()
            .find(|(k, _)| k == key)
            .map(|(_, v)| *v)
    }
}

/// A built preset: a frequency-response device (a `K(ω)`) or a periodic one.
#[derive(Debug)]
pub enum BuiltPreset {
    /// A device with a dynamic stiffness K(ω).
    Frequency(Box<dyn Device>),
    /// A periodic device (harmonic closure).
    Periodic(Box<dyn PeriodicDevice>),
}

impl BuiltPreset {
    /// The frequency-response device, if it is one.
    pub fn as_device(&self) -> Option<&dyn Device> {
        match self {
            BuiltPreset::Frequency(d) => Some(d.as_ref()),
            BuiltPreset::Periodic(_) => None,
        }
    }
}

/// A preset that cannot be built from its input.
#[derive(Debug, Error)]
pub enum PresetError {
    /// A required parameter is missing.
    #[error("the {preset} preset needs params.{key}")]
    Missing {
        /// The preset.
        preset: &'static str,
        /// The missing key (or `a or b` for alternatives).
        key: String,
    },
    /// A key the preset does not have.
    #[error("the {preset} preset has no parameter '{key}' (known: {known})")]
    UnknownParameter {
        /// The preset.
        preset: &'static str,
        /// The key given.
        key: String,
        /// The preset's parameters, comma separated.
        known: String,
    },
    /// Both of two alternative parameters were given.
    #[error("the {preset} preset takes params.{a} or params.{b}, not both")]
    Both {
        /// The preset.
        preset: &'static str,
        /// One.
        a: &'static str,
        /// The other.
        b: &'static str,
    },
    /// A value outside its physical range.
    #[error("the {preset} preset: params.{key} is {value}, {reason}")]
    OutOfRange {
        /// The preset.
        preset: &'static str,
        /// The key.
        key: &'static str,
        /// The value.
        value: f64,
        /// What is wrong.
        reason: String,
    },
    /// A part the preset needs or refuses (a network without its shape, a cushion on a device
    /// that is no occupant).
    #[error("the {preset} preset: {reason}")]
    Part {
        /// The preset.
        preset: &'static str,
        /// What is wrong.
        reason: &'static str,
    },
    /// The device refused its configuration.
    #[error("the {preset} preset: {source}")]
    Build {
        /// The preset.
        preset: &'static str,
        /// What the implementation reported.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

/// Builds a preset from a checked input.
pub type PresetBuilder = fn(&PresetInput<'_>) -> Result<BuiltPreset, PresetError>;

/// The description of one preset (see the module docs).
#[derive(Debug, Clone, Copy)]
pub struct PresetDescriptor {
    /// The name a scenario uses (`preset = "msa"`).
    pub name: &'static str,
    /// One line: what it is.
    pub summary: &'static str,
    /// Treatment, fixture or chosen.
    pub role: PresetRole,
    /// Terminal labels in documented order (empty where the scenario gives them, as for
    /// `network`; for the hub pendulums the in-plane pair, or `hub_z` out of plane).
    pub terminals: &'static [&'static str],
    /// The terminal axis when a scenario gives none ([`TerminalAxis::parse`] reads it): `z`
    /// for most, the strut's own axis for the MSA, the rotor plane for the hub pendulums.
    pub default_axis: &'static str,
    /// Whether it is periodic (harmonic closure, no `K(ω)`).
    pub periodic: bool,
    /// Its parameters.
    pub parameters: &'static [PresetParameter],
    /// Whether it accepts parameters beyond [`PresetDescriptor::parameters`] (a general network
    /// names its elements' parameters itself).
    pub open_parameters: bool,
    /// Its builder.
    pub builder: PresetBuilder,
}

impl PresetDescriptor {
    /// The parameter `name`, if the preset has it.
    pub fn parameter(&self, name: &str) -> Option<&'static PresetParameter> {
        self.parameters.iter().find(|p| p.name == name)
    }

    /// Checks the input against the descriptor (unknown keys, missing required ones, both or
    /// neither of two alternatives, values outside their physical range) without building.
    ///
    /// # Errors
    /// The first [`PresetError`] found.
    pub fn check(&self, input: &PresetInput<'_>) -> Result<(), PresetError> {
        let preset = self.name;
        for (k, v) in input.params {
            match self.parameter(k) {
                Some(p) => {
                    if p.bounds.check(p.name, *v).is_err() {
                        return Err(PresetError::OutOfRange {
                            preset,
                            key: p.name,
                            value: *v,
                            reason: range_reason(&p.bounds, *v),
                        });
                    }
                }
                None if self.open_parameters => {}
                None => {
                    return Err(PresetError::UnknownParameter {
                        preset,
                        key: k.clone(),
                        known: self
                            .parameters
                            .iter()
                            .map(|p| p.name)
                            .collect::<Vec<_>>()
                            .join(", "),
                    });
                }
            }
        }
        for p in self.parameters {
            match p.presence {
                Presence::Required if input.get(p.name).is_none() => {
                    return Err(PresetError::Missing {
                        preset,
                        key: p.name.into(),
                    });
                }
                Presence::EitherOr(other) => match (input.get(p.name), input.get(other)) {
                    (Some(_), Some(_)) => {
                        return Err(PresetError::Both {
                            preset,
                            a: p.name,
                            b: other,
                        });
                    }
                    (None, None) => {
                        return Err(PresetError::Missing {
                            preset,
                            key: format!("{} or params.{other}", p.name),
                        });
                    }
                    _ => {}
                },
                _ => {}
            }
        }
        if input.network.is_some() != (self.name == "network") {
            return Err(PresetError::Part {
                preset,
                reason: if input.network.is_some() {
                    "only the network preset takes internal DOFs and elements"
                } else {
                    "a network needs its terminals, internal DOFs and elements"
                },
            });
        }
        if input.cushion.is_some() && self.role != PresetRole::Fixture {
            return Err(PresetError::Part {
                preset,
                reason: "a cushion belongs to an occupant preset",
            });
        }
        Ok(())
    }

    /// Checks and builds: each given value is written once, into the implementation's
    /// configuration (the last one given for a key counts, [`PresetInput::get`]).
    ///
    /// # Errors
    /// [`PresetDescriptor::check`]'s errors; [`PresetError::Build`] when the implementation
    /// refuses the configuration.
    pub fn build(&self, input: &PresetInput<'_>) -> Result<BuiltPreset, PresetError> {
        self.check(input)?;
        (self.builder)(input)
    }

    /// The value of parameter `name`: the given one, else its default.
    ///
    /// # Errors
    /// [`PresetError::Missing`] for a required parameter not given.
    pub fn value(&self, input: &PresetInput<'_>, name: &'static str) -> Result<f64, PresetError> {
        match (input.get(name), self.parameter(name).map(|p| p.presence)) {
            (Some(v), _) => Ok(v),
            (None, Some(Presence::Default(d))) => Ok(d),
            _ => Err(PresetError::Missing {
                preset: self.name,
                key: name.into(),
            }),
        }
    }
}

/// Why `value` lies outside `b`, in the words a reader of the scenario expects.
fn range_reason(b: &Bounds, value: f64) -> String {
    if b.min == 0.0 && value < 0.0 {
        "it must not be negative".into()
    } else if b.min == 0.0 && b.lower_open && value == 0.0 {
        "it must be positive".into()
    } else {
        format!(
            "it must lie in {}{}, {}]",
            if b.lower_open { "(" } else { "[" },
            b.min,
            b.max
        )
    }
}

/// The preset named `name` in `list`.
pub fn find_preset<'a>(list: &'a [PresetDescriptor], name: &str) -> Option<&'a PresetDescriptor> {
    list.iter().find(|p| p.name == name)
}

/// Wraps an implementation's error with the preset's name, keeping it as the source.
pub fn build_error(preset: &'static str) -> impl Fn(DeviceError) -> PresetError {
    move |e| PresetError::Build {
        preset,
        source: Box::new(e),
    }
}

const fn param(
    name: &'static str,
    unit: &'static str,
    bounds: Bounds,
    meaning: &'static str,
    presence: Presence,
    tunable: bool,
) -> PresetParameter {
    PresetParameter {
        name,
        unit,
        bounds,
        meaning,
        presence,
        tunable,
    }
}

const REQ: Presence = Presence::Required;
const ZERO_DEFAULT: Presence = Presence::Default(0.0);

fn spring_from(
    d: &PresetDescriptor,
    input: &PresetInput<'_>,
    names: [&'static str; 3],
) -> Result<SpringProps, PresetError> {
    let mut s = SpringProps::elastic(d.value(input, names[0])?);
    if let Some(eta) = input.get(names[2]) {
        s = s.with_loss_factor(eta);
    }
    if let Some(c) = input.get(names[1]) {
        s = s.with_viscous(c);
    }
    Ok(s)
}

/// The mass-spring absorber across a strut ([`Msa`]).
pub const MSA: PresetDescriptor = PresetDescriptor {
    name: "msa",
    summary: "mass-spring absorber across a strut: a beater between two springs to the strut ends",
    role: PresetRole::Treatment,
    terminals: &["end1", "end2"],
    default_axis: "strut",
    periodic: false,
    parameters: &[
        param(
            "beater_mass_kg",
            "kg",
            Bounds::POSITIVE,
            "beater mass m_b",
            REQ,
            true,
        ),
        param(
            "spring_stiffness_n_per_m",
            "N/m",
            Bounds::POSITIVE,
            "stiffness k_b of each of the two springs",
            REQ,
            true,
        ),
        param(
            "spring_damping_n_s_per_m",
            "N s/m",
            Bounds::NON_NEGATIVE,
            "viscous damping of each spring (omitted: none)",
            ZERO_DEFAULT,
            true,
        ),
        param(
            "spring_loss_factor",
            "1",
            Bounds::NON_NEGATIVE,
            "structural loss factor η of each spring, k(1 + jη) (omitted: none)",
            ZERO_DEFAULT,
            false,
        ),
    ],
    open_parameters: false,
    builder: |input| {
        let d = &MSA;
        let dev = Msa::new(MsaConfig {
            beater_mass_kg: d.value(input, "beater_mass_kg")?,
            spring: spring_from(
                d,
                input,
                [
                    "spring_stiffness_n_per_m",
                    "spring_damping_n_s_per_m",
                    "spring_loss_factor",
                ],
            )?,
            axis: input.axis.clone(),
        })
        .map_err(build_error(d.name))?;
        Ok(BuiltPreset::Frequency(Box::new(dev)))
    },
};

/// The damped tuned-mass absorber on one terminal ([`Tma`]).
pub const TMA: PresetDescriptor = PresetDescriptor {
    name: "tma",
    summary: "damped tuned-mass absorber: a mass on a spring to one attachment point",
    role: PresetRole::Treatment,
    terminals: &["attachment"],
    default_axis: "z",
    periodic: false,
    parameters: &[
        param(
            "mass_kg",
            "kg",
            Bounds::POSITIVE,
            "absorber mass",
            REQ,
            true,
        ),
        param(
            "stiffness_n_per_m",
            "N/m",
            Bounds::POSITIVE,
            "spring stiffness",
            REQ,
            true,
        ),
        param(
            "damping_n_s_per_m",
            "N s/m",
            Bounds::NON_NEGATIVE,
            "viscous damping (omitted: none)",
            ZERO_DEFAULT,
            true,
        ),
        param(
            "loss_factor",
            "1",
            Bounds::NON_NEGATIVE,
            "structural loss factor of the spring (omitted: none)",
            ZERO_DEFAULT,
            false,
        ),
    ],
    open_parameters: false,
    builder: |input| {
        let d = &TMA;
        let dev = Tma::new(TmaConfig {
            mass_kg: d.value(input, "mass_kg")?,
            spring: spring_from(
                d,
                input,
                ["stiffness_n_per_m", "damping_n_s_per_m", "loss_factor"],
            )?,
            axis: input.axis.clone(),
        })
        .map_err(build_error(d.name))?;
        Ok(BuiltPreset::Frequency(Box::new(dev)))
    },
};

/// The dynamic antiresonant vibration isolator ([`Davi`]).
pub const DAVI: PresetDescriptor = PresetDescriptor {
    name: "davi",
    summary: "dynamic antiresonant vibration isolator: a beater on a lever between seat and floor (the seat spring k_s is in the plant)",
    role: PresetRole::Treatment,
    terminals: &["seat", "floor"],
    default_axis: "z",
    periodic: false,
    parameters: &[
        param(
            "beater_mass_kg",
            "kg",
            Bounds::POSITIVE,
            "beater mass m",
            REQ,
            true,
        ),
        param(
            "lever_ratio",
            "1",
            Bounds::REAL,
            "lever ratio λ = l/e (beater arm over pivot spacing)",
            REQ,
            true,
        ),
    ],
    open_parameters: false,
    builder: |input| {
        let d = &DAVI;
        let dev = Davi::new(DaviConfig {
            beater_mass_kg: d.value(input, "beater_mass_kg")?,
            lever_ratio: d.value(input, "lever_ratio")?,
            axis: input.axis.clone(),
        })
        .map_err(build_error(d.name))?;
        Ok(BuiltPreset::Frequency(Box::new(dev)))
    },
};

/// The liquid inertia vibration eliminator ([`Live`]).
pub const LIVE: PresetDescriptor = PresetDescriptor {
    name: "live",
    summary: "liquid inertia vibration eliminator: port liquid amplifying the seat–floor motion (the elastomer is in the plant)",
    role: PresetRole::Treatment,
    terminals: &["seat", "floor"],
    default_axis: "z",
    periodic: false,
    parameters: &[
        param(
            "port_liquid_mass_kg",
            "kg",
            Bounds::POSITIVE,
            "mass of the liquid in the port",
            REQ,
            true,
        ),
        param(
            "area_ratio",
            "1",
            Bounds::REAL,
            "reservoir over port area ratio",
            REQ,
            true,
        ),
    ],
    open_parameters: false,
    builder: |input| {
        let d = &LIVE;
        let dev = Live::new(LiveConfig {
            port: PortLiquid::Mass {
                mass_kg: d.value(input, "port_liquid_mass_kg")?,
            },
            area_ratio: d.value(input, "area_ratio")?,
            elastomer: Elastomer::InPlant,
            axis: input.axis.clone(),
        })
        .map_err(build_error(d.name))?;
        Ok(BuiltPreset::Frequency(Box::new(dev)))
    },
};

/// The isotropic mast vibration absorber ([`IsotropicMva`]).
pub const MVA: PresetDescriptor = PresetDescriptor {
    name: "mva",
    summary: "isotropic mast vibration absorber: a mass on rotating beams at the hub (rotor speed from [rotor])",
    role: PresetRole::Treatment,
    terminals: &["hub_x", "hub_y"],
    default_axis: "z",
    periodic: false,
    parameters: &[
        param(
            "mass_kg",
            "kg",
            Bounds::POSITIVE,
            "absorber mass m_a",
            REQ,
            true,
        ),
        param(
            "stiffness_n_per_m",
            "N/m",
            Bounds::POSITIVE,
            "beam stiffness k in each direction",
            REQ,
            true,
        ),
        param(
            "damping_n_s_per_m",
            "N s/m",
            Bounds::NON_NEGATIVE,
            "beam damping, rotating with the mast (omitted: none)",
            ZERO_DEFAULT,
            true,
        ),
    ],
    open_parameters: false,
    builder: |input| {
        let d = &MVA;
        let dev = IsotropicMva::new(IsotropicMvaConfig {
            mass_kg: d.value(input, "mass_kg")?,
            stiffness_n_per_m: d.value(input, "stiffness_n_per_m")?,
            rotating_damping_n_s_per_m: d.value(input, "damping_n_s_per_m")?,
            rotor_speed_rad_s: input.rotor_speed_rad_s,
        })
        .map_err(build_error(d.name))?;
        Ok(BuiltPreset::Frequency(Box::new(dev)))
    },
};

/// The anisotropic mast vibration absorber ([`AnisotropicMva`], periodic).
pub const ANISOTROPIC_MVA: PresetDescriptor = PresetDescriptor {
    name: "anisotropic-mva",
    summary: "mast vibration absorber with k_x ≠ k_y, periodic at 2Ω (harmonic closure, Floquet stability; harmonic analyses only)",
    role: PresetRole::Treatment,
    terminals: &["hub_x", "hub_y"],
    default_axis: "z",
    periodic: true,
    parameters: &[
        param(
            "mass_kg",
            "kg",
            Bounds::POSITIVE,
            "absorber mass",
            REQ,
            true,
        ),
        param(
            "stiffness_x_n_per_m",
            "N/m",
            Bounds::POSITIVE,
            "beam stiffness along the rotating x axis",
            REQ,
            true,
        ),
        param(
            "stiffness_y_n_per_m",
            "N/m",
            Bounds::POSITIVE,
            "beam stiffness along the rotating y axis",
            REQ,
            true,
        ),
        param(
            "damping_x_n_s_per_m",
            "N s/m",
            Bounds::NON_NEGATIVE,
            "rotating-frame damping along x (omitted: none)",
            ZERO_DEFAULT,
            true,
        ),
        param(
            "damping_y_n_s_per_m",
            "N s/m",
            Bounds::NON_NEGATIVE,
            "rotating-frame damping along y (omitted: none)",
            ZERO_DEFAULT,
            true,
        ),
    ],
    open_parameters: false,
    builder: |input| {
        let d = &ANISOTROPIC_MVA;
        let dev = AnisotropicMva::new(AnisotropicMvaConfig {
            mass_kg: d.value(input, "mass_kg")?,
            stiffness_x_n_per_m: d.value(input, "stiffness_x_n_per_m")?,
            stiffness_y_n_per_m: d.value(input, "stiffness_y_n_per_m")?,
            damping_x_n_s_per_m: d.value(input, "damping_x_n_s_per_m")?,
            damping_y_n_s_per_m: d.value(input, "damping_y_n_s_per_m")?,
            rotor_speed_rad_s: input.rotor_speed_rad_s,
        })
        .map_err(build_error(d.name))?;
        Ok(BuiltPreset::Periodic(Box::new(dev)))
    },
};

/// Centrifugal pendulums on the hub ([`HubPendulumSet`]).
pub const HUB_PENDULUMS: PresetDescriptor = PresetDescriptor {
    name: "hub-pendulums",
    summary: "N ≥ 3 centrifugal pendulums on the hub, frequency following the rotor (in plane Ω√(R/L), out of plane Ω√(1 + R/L)); axis z for out of plane (terminal hub_z), otherwise in plane",
    role: PresetRole::Treatment,
    terminals: &["hub_x", "hub_y"],
    default_axis: "in-plane",
    periodic: false,
    parameters: &[
        param(
            "pendulums",
            "-",
            Bounds {
                min: 3.0,
                max: 64.0,
                lower_open: false,
            },
            "number of pendulums, a whole number from 3 to 64",
            REQ,
            false,
        ),
        param(
            "bob_mass_kg",
            "kg",
            Bounds::POSITIVE,
            "mass of each bob",
            REQ,
            true,
        ),
        param(
            "pivot_radius_m",
            "m",
            Bounds::POSITIVE,
            "radius R of the pivots from the mast",
            REQ,
            true,
        ),
        param(
            "length_m",
            "m",
            Bounds::POSITIVE,
            "pendulum length L",
            Presence::EitherOr("tuned_order_per_rev"),
            true,
        ),
        param(
            "tuned_order_per_rev",
            "1",
            Bounds::POSITIVE,
            "the order (per rev, rotating frame, e.g. N_b − 1 or N_b + 1 in plane) that sets L",
            Presence::EitherOr("length_m"),
            false,
        ),
        param(
            "pivot_damping_n_m_s_per_rad",
            "N m s/rad",
            Bounds::NON_NEGATIVE,
            "viscous damping at each pivot (omitted: none)",
            ZERO_DEFAULT,
            true,
        ),
        param(
            "clockwise",
            "-",
            Bounds::NON_NEGATIVE,
            "1 for a rotor turning clockwise seen from above (omitted: counter-clockwise)",
            ZERO_DEFAULT,
            false,
        ),
    ],
    open_parameters: false,
    builder: |input| {
        let d = &HUB_PENDULUMS;
        let plane = if matches!(input.axis, TerminalAxis::Z) {
            PendulumPlane::OutOfPlane
        } else {
            PendulumPlane::InPlane
        };
        let radius = d.value(input, "pivot_radius_m")?;
        let length = match input.get("length_m") {
            Some(l) => l,
            None => pendulum_length_m(plane, d.value(input, "tuned_order_per_rev")?, radius)
                .map_err(build_error(d.name))?,
        };
        let count = d.value(input, "pendulums")?;
        if count.fract() != 0.0 {
            return Err(PresetError::OutOfRange {
                preset: d.name,
                key: "pendulums",
                value: count,
                reason: "not a whole number".into(),
            });
        }
        let dev = HubPendulumSet::new(HubPendulumConfig {
            pendulums: count as usize,
            plane,
            bob_mass_kg: d.value(input, "bob_mass_kg")?,
            pivot_radius_m: radius,
            length_m: length,
            pivot_damping_n_m_s_per_rad: d.value(input, "pivot_damping_n_m_s_per_rad")?,
            rotor_speed_rad_s: input.rotor_speed_rad_s,
            spin: if d.value(input, "clockwise")? != 0.0 {
                SpinDirection::ClockwiseFromAbove
            } else {
                SpinDirection::CounterClockwiseFromAbove
            },
        })
        .map_err(build_error(d.name))?;
        Ok(BuiltPreset::Frequency(Box::new(dev)))
    },
};

/// A general lumped network given in the scenario ([`Network`]).
pub const NETWORK: PresetDescriptor = PresetDescriptor {
    name: "network",
    summary: "a general lumped network: terminals, internal DOFs and elements (mass, spring, damper, lever) given in the scenario; its elements' properties are its parameters",
    role: PresetRole::Chosen,
    terminals: &[],
    default_axis: "z",
    periodic: false,
    parameters: &[param(
        "fixture",
        "-",
        Bounds::NON_NEGATIVE,
        "1 for a fixture that belongs to the baseline (omitted: a treatment)",
        ZERO_DEFAULT,
        false,
    )],
    open_parameters: true,
    builder: |input| {
        let d = &NETWORK;
        let spec = input.network.ok_or(PresetError::Part {
            preset: d.name,
            reason: "a network needs its terminals, internal DOFs and elements",
        })?;
        let role = if d.value(input, "fixture")? != 0.0 {
            Role::Fixture
        } else {
            Role::Treatment
        };
        let terminals = spec
            .terminals
            .iter()
            .map(|l| Terminal::new(l.clone(), input.axis.clone()))
            .collect();
        let net = Network::new(
            terminals,
            spec.internal.clone(),
            role,
            spec.elements.clone(),
        )
        .map_err(build_error(d.name))?;
        let names: Vec<String> = net.parameters().iter().map(|q| q.name.clone()).collect();
        let refs: Vec<&str> = names.iter().map(String::as_str).collect();
        let dev = net.with_tunable(&refs).map_err(build_error(d.name))?;
        Ok(BuiltPreset::Frequency(Box::new(dev)))
    },
};

/// The presets this crate implements, in the order `rotorvib list` shows them.
pub fn device_presets() -> &'static [PresetDescriptor] {
    const LIST: [PresetDescriptor; 8] = [
        MSA,
        DAVI,
        TMA,
        LIVE,
        MVA,
        ANISOTROPIC_MVA,
        HUB_PENDULUMS,
        NETWORK,
    ];
    &LIST
}
