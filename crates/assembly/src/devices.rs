//! Devices of a scenario: recipes built from `[[devices]]`, tied to plant channels.
//!
//! A recipe is data (preset, parameters, terminal ties), so a model stays `Clone` and every
//! run or tuning study builds its own mutable device instances.

use rotorvib_devices::{
    AnisotropicMva, AnisotropicMvaConfig, Davi, DaviConfig, Device, DeviceError, Elastomer,
    Element, HubPendulumConfig, HubPendulumSet, IsotropicMva, IsotropicMvaConfig, Live, LiveConfig,
    Msa, MsaConfig, Network, Parameter, PendulumPlane, PeriodicDevice, PortLiquid, Role,
    SpinDirection, SpringProps, Terminal, TerminalAxis, Tma, TmaConfig, pendulum_length_m,
};
use rotorvib_human::{CushionConfig, HumanError, SeatedOccupant, boileau_rakheja, wan_schimmels};
use thiserror::Error;

/// A device recipe that cannot be built.
#[derive(Debug, Error)]
pub enum RecipeError {
    /// A parameter the preset needs is missing.
    #[error("the {preset} preset needs params.{key}")]
    Missing {
        /// The preset.
        preset: String,
        /// The missing key.
        key: String,
    },
    /// The preset is not known.
    #[error("unknown preset '{preset}' (one of {known})")]
    UnknownPreset {
        /// What was asked for.
        preset: String,
        /// The presets there are.
        known: String,
    },
    /// A periodic device was asked for as a frequency-response device (or the reverse).
    #[error(
        "the {preset} preset is periodic (it couples ω to ω ± 2nΩ): it has no dynamic stiffness K(ω)"
    )]
    Periodic {
        /// The preset.
        preset: String,
    },
    /// The device library refused a value.
    #[error(transparent)]
    Device(#[from] DeviceError),
    /// The occupant model refused a value.
    #[error(transparent)]
    Human(#[from] HumanError),
}

/// The presets a scenario may name, with their terminals and parameters (for `rotorvib list`).
pub const PRESETS: [(&str, &str); 10] = [
    (
        "msa",
        "mass-spring absorber across a strut; terminals [end1, end2]; beater_mass_kg, spring_stiffness_n_per_m, spring_damping_n_s_per_m, spring_loss_factor",
    ),
    (
        "davi",
        "dynamic antiresonant vibration isolator; terminals [seat, floor]; beater_mass_kg, lever_ratio (the seat spring is in the plant)",
    ),
    (
        "tma",
        "damped tuned-mass absorber; terminal [attachment]; mass_kg, stiffness_n_per_m, damping_n_s_per_m, loss_factor",
    ),
    (
        "live",
        "liquid inertia vibration eliminator; terminals [seat, floor] as the DAVI; port_liquid_mass_kg, area_ratio",
    ),
    (
        "mva",
        "isotropic mast vibration absorber; terminals [hub_x, hub_y]; mass_kg, stiffness_n_per_m, damping_n_s_per_m (rotating); rotor speed from [rotor]",
    ),
    (
        "anisotropic-mva",
        "mast vibration absorber with k_x != k_y, periodic at 2 Omega (harmonic closure, Floquet stability; harmonic analyses only); terminals [hub_x, hub_y] (displacement-convertible motions, forces); mass_kg, stiffness_x_n_per_m, stiffness_y_n_per_m, damping_x_n_s_per_m, damping_y_n_s_per_m (rotating frame); rotor speed from [rotor]",
    ),
    (
        "hub-pendulums",
        "N >= 3 centrifugal pendulums on the hub, frequency following the rotor (in-plane Omega sqrt(R/L), out of plane Omega sqrt(1 + R/L)); axis z for out-of-plane (terminal [hub_z]), otherwise in-plane (terminals [hub_x, hub_y]); pendulums, bob_mass_kg, pivot_radius_m, and length_m or tuned_order_per_rev (rotating frame, e.g. N_b - 1 or N_b + 1 in-plane), pivot_damping_n_m_s_per_rad, clockwise = 1 for a clockwise rotor",
    ),
    (
        "wan-schimmels",
        "seated occupant (fixture), 4 DOF; terminal [seat]; internal outputs pelvis, viscera, chest, head; optional cushion",
    ),
    (
        "boileau-rakheja",
        "seated occupant (fixture), 4 DOF; terminal [seat]; optional cushion",
    ),
    (
        "network",
        "a general lumped network: internal = [labels], elements = [{ name, kind = mass|spring|damper|lever, … }]; role in params.fixture = 1 for a fixture",
    ),
];

/// How to build one device, and where it is attached.
#[derive(Debug, Clone, PartialEq)]
pub struct DeviceRecipe {
    /// Unique name.
    pub name: String,
    /// Preset name.
    pub preset: String,
    /// Terminal axis.
    pub axis: TerminalAxis,
    /// Parameters, in file order.
    pub params: Vec<(String, f64)>,
    /// Occupants: the cushion.
    pub cushion: Option<CushionConfig>,
    /// Network: terminal labels, internal labels and elements.
    pub network: Option<(Vec<String>, Vec<String>, Vec<Element>)>,
    /// Per terminal: (plant output index of its motion, plant input index of its force).
    pub ties: Vec<(usize, usize)>,
}

fn param(params: &[(String, f64)], key: &str) -> Option<f64> {
    params.iter().rev().find(|(k, _)| k == key).map(|(_, v)| *v)
}

fn need(params: &[(String, f64)], preset: &str, key: &str) -> Result<f64, RecipeError> {
    param(params, key).ok_or_else(|| RecipeError::Missing {
        preset: preset.into(),
        key: key.into(),
    })
}

fn spring(
    params: &[(String, f64)],
    preset: &str,
    prefix: &str,
) -> Result<SpringProps, RecipeError> {
    let k = need(params, preset, &format!("{prefix}stiffness_n_per_m"))?;
    let mut s = SpringProps::elastic(k);
    if let Some(eta) = param(params, &format!("{prefix}loss_factor")) {
        s = s.with_loss_factor(eta);
    }
    if let Some(c) = param(params, &format!("{prefix}damping_n_s_per_m")) {
        s = s.with_viscous(c);
    }
    Ok(s)
}

/// Presets that are periodic devices (harmonic closure) rather than a K(ω).
pub const PERIODIC_PRESETS: [&str; 1] = ["anisotropic-mva"];

impl DeviceRecipe {
    /// Whether the preset is a periodic device ([`DeviceRecipe::build_periodic`]).
    pub fn is_periodic(&self) -> bool {
        PERIODIC_PRESETS.contains(&self.preset.as_str())
    }

    /// Builds a fresh periodic device (the anisotropic mast absorber).
    ///
    /// # Errors
    /// [`RecipeError::Periodic`] for a frequency-response preset; the device library's error for a
    /// missing or out-of-range parameter.
    pub fn build_periodic(
        &self,
        rotor_speed_rad_s: f64,
    ) -> Result<Box<dyn PeriodicDevice>, RecipeError> {
        let p = &self.params;
        if self.preset != "anisotropic-mva" {
            return Err(RecipeError::Periodic {
                preset: self.preset.clone(),
            });
        }
        let pre = "anisotropic-mva";
        let mut dev: Box<dyn PeriodicDevice> =
            Box::new(AnisotropicMva::new(AnisotropicMvaConfig {
                mass_kg: need(p, pre, "mass_kg")?,
                stiffness_x_n_per_m: need(p, pre, "stiffness_x_n_per_m")?,
                stiffness_y_n_per_m: need(p, pre, "stiffness_y_n_per_m")?,
                damping_x_n_s_per_m: param(p, "damping_x_n_s_per_m").unwrap_or(0.0),
                damping_y_n_s_per_m: param(p, "damping_y_n_s_per_m").unwrap_or(0.0),
                rotor_speed_rad_s,
            })?);
        for (k, v) in p {
            dev.set_parameter(k, *v)?;
        }
        Ok(dev)
    }

    /// The device's parameters as built at `rotor_speed_rad_s`, periodic or not.
    ///
    /// # Errors
    /// As [`DeviceRecipe::build`].
    pub fn parameters(&self, rotor_speed_rad_s: f64) -> Result<Vec<Parameter>, RecipeError> {
        if self.is_periodic() {
            Ok(self.build_periodic(rotor_speed_rad_s)?.parameters())
        } else {
            Ok(self.build(rotor_speed_rad_s)?.parameters())
        }
    }

    /// Builds a fresh device. `rotor_speed_rad_s` feeds presets that rotate with the mast.
    ///
    /// # Errors
    /// The device library's error for a missing or out-of-range parameter.
    pub fn build(&self, rotor_speed_rad_s: f64) -> Result<Box<dyn Device>, RecipeError> {
        let p = &self.params;
        let axis = self.axis.clone();
        let mut dev: Box<dyn Device> = match self.preset.as_str() {
            "msa" => Box::new(Msa::new(MsaConfig {
                beater_mass_kg: need(p, "msa", "beater_mass_kg")?,
                spring: spring(p, "msa", "spring_")?,
                axis,
            })?),
            "tma" => Box::new(Tma::new(TmaConfig {
                mass_kg: need(p, "tma", "mass_kg")?,
                spring: spring(p, "tma", "")?,
                axis,
            })?),
            "davi" => Box::new(Davi::new(DaviConfig {
                beater_mass_kg: need(p, "davi", "beater_mass_kg")?,
                lever_ratio: need(p, "davi", "lever_ratio")?,
                axis,
            })?),
            "live" => Box::new(Live::new(LiveConfig {
                port: PortLiquid::Mass {
                    mass_kg: need(p, "live", "port_liquid_mass_kg")?,
                },
                area_ratio: need(p, "live", "area_ratio")?,
                elastomer: Elastomer::InPlant,
                axis,
            })?),
            "mva" => Box::new(IsotropicMva::new(IsotropicMvaConfig {
                mass_kg: need(p, "mva", "mass_kg")?,
                stiffness_n_per_m: need(p, "mva", "stiffness_n_per_m")?,
                rotating_damping_n_s_per_m: param(p, "damping_n_s_per_m").unwrap_or(0.0),
                rotor_speed_rad_s,
            })?),
            periodic if PERIODIC_PRESETS.contains(&periodic) => {
                return Err(RecipeError::Periodic {
                    preset: periodic.into(),
                });
            }
            "hub-pendulums" => {
                let plane = if matches!(axis, TerminalAxis::Z) {
                    PendulumPlane::OutOfPlane
                } else {
                    PendulumPlane::InPlane
                };
                let pre = "hub-pendulums";
                let radius = need(p, pre, "pivot_radius_m")?;
                let length = match (param(p, "length_m"), param(p, "tuned_order_per_rev")) {
                    (Some(l), _) => l,
                    (None, Some(order)) => pendulum_length_m(plane, order, radius)?,
                    (None, None) => need(p, pre, "length_m")?,
                };
                let count = need(p, pre, "pendulums")?;
                if !(count.fract() == 0.0 && (3.0..=64.0).contains(&count)) {
                    return Err(DeviceError::Unsupported {
                        reason: format!(
                            "hub-pendulums: pendulums must be a whole number from 3 to 64, got {count}"
                        ),
                    }
                    .into());
                }
                Box::new(HubPendulumSet::new(HubPendulumConfig {
                    pendulums: count as usize,
                    plane,
                    bob_mass_kg: need(p, pre, "bob_mass_kg")?,
                    pivot_radius_m: radius,
                    length_m: length,
                    pivot_damping_n_m_s_per_rad: param(p, "pivot_damping_n_m_s_per_rad")
                        .unwrap_or(0.0),
                    rotor_speed_rad_s,
                    spin: if param(p, "clockwise").unwrap_or(0.0) != 0.0 {
                        SpinDirection::ClockwiseFromAbove
                    } else {
                        SpinDirection::CounterClockwiseFromAbove
                    },
                })?)
            }
            "wan-schimmels" => Box::new(SeatedOccupant::new(&wan_schimmels(), self.cushion)?),
            "boileau-rakheja" => Box::new(SeatedOccupant::new(&boileau_rakheja(), self.cushion)?),
            "network" => {
                let (terms, internal, elements) = self.network.clone().unwrap_or_default();
                let role = if param(p, "fixture").unwrap_or(0.0) != 0.0 {
                    Role::Fixture
                } else {
                    Role::Treatment
                };
                let terminals = terms
                    .into_iter()
                    .map(|l| Terminal::new(l, self.axis.clone()))
                    .collect();
                let net = Network::new(terminals, internal, role, elements)?;
                let names: Vec<String> = net.parameters().iter().map(|q| q.name.clone()).collect();
                let refs: Vec<&str> = names.iter().map(String::as_str).collect();
                Box::new(net.with_tunable(&refs)?)
            }
            other => {
                return Err(RecipeError::UnknownPreset {
                    preset: other.into(),
                    known: PRESETS.map(|p| p.0).join(", "),
                });
            }
        };
        // Every parameter goes through the device's own setter: unknown names are reported with
        // the list the device knows, values outside its physical bounds are refused.
        let constructor_only = ["fixture", "pendulums", "tuned_order_per_rev", "clockwise"];
        for (k, v) in p {
            if self.preset == "network" || constructor_only.contains(&k.as_str()) {
                continue;
            }
            if self.preset == "mva" && k == "damping_n_s_per_m" {
                continue;
            }
            dev.set_parameter(k, *v)?;
        }
        Ok(dev)
    }
}
