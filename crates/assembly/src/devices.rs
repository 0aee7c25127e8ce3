//! Devices of a scenario: recipes built from `[[devices]]`, tied to plant channels.
//!
//! A recipe is data (preset, parameters, terminal ties), so a model stays `Clone` and every
//! run or tuning study builds its own mutable device instances. Building goes through the preset
//! registry ([`presets`]: each preset described once, in `rotorvib-devices` or `rotorvib-human`,
//! with its parameters, bounds and builder); this module knows no preset by name.

use rotorvib_devices::{
    BuiltPreset, Device, NetworkSpec, Parameter, PeriodicDevice, PresetDescriptor, PresetError,
    PresetInput, TerminalAxis,
};
pub use rotorvib_devices::{Presence, PresetDescriptor as Preset};
use rotorvib_human::CushionConfig;
use thiserror::Error;

/// A device recipe that cannot be built.
#[derive(Debug, Error)]
pub enum RecipeError {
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
        "the {preset} preset is {}: {}",
        if *periodic { "periodic (it couples ω to ω ± 2nΩ)" } else { "a frequency-response device" },
        if *periodic { "it has no dynamic stiffness K(ω)" } else { "it has no harmonic closure" }
    )]
    Periodic {
        /// The preset.
        preset: String,
        /// Whether the preset is the periodic one.
        periodic: bool,
    },
    /// The preset registry refused the input (a missing, unknown or out-of-range parameter) or
    /// the implementation refused the configuration.
    #[error(transparent)]
    Preset(#[from] PresetError),
}

/// The preset registry a scenario's `preset` names: every device of `rotorvib-devices`, then the
/// occupants of `rotorvib-human` (`rotorvib_human::all_presets`).
pub fn presets() -> &'static [PresetDescriptor] {
    static LIST: std::sync::OnceLock<Vec<PresetDescriptor>> = std::sync::OnceLock::new();
    LIST.get_or_init(rotorvib_human::all_presets)
}

/// The descriptor of the preset `name`.
///
/// # Errors
/// [`RecipeError::UnknownPreset`] naming the presets there are.
pub fn preset(name: &str) -> Result<&'static PresetDescriptor, RecipeError> {
    rotorvib_devices::find_preset(presets(), name).ok_or_else(|| RecipeError::UnknownPreset {
        preset: name.into(),
        known: presets()
            .iter()
            .map(|p| p.name)
            .collect::<Vec<_>>()
            .join(", "),
    })
}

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
    pub network: Option<NetworkSpec>,
    /// Per terminal: (plant output index of its motion, plant input index of its force).
    pub ties: Vec<(usize, usize)>,
}

impl DeviceRecipe {
    /// The preset's descriptor in the registry.
    ///
    /// # Errors
    /// [`RecipeError::UnknownPreset`].
    pub fn descriptor(&self) -> Result<&'static PresetDescriptor, RecipeError> {
        preset(&self.preset)
    }

    /// Whether the preset is a periodic device ([`DeviceRecipe::build_periodic`]); false for an
    /// unknown preset.
    pub fn is_periodic(&self) -> bool {
        self.descriptor().is_ok_and(|d| d.periodic)
    }

    /// Builds the preset through its registry builder at `rotor_speed_rad_s` (presets that
    /// rotate with the mast follow it), periodic or not.
    ///
    /// # Errors
    /// [`RecipeError::UnknownPreset`]; [`RecipeError::Preset`] for a missing, unknown or
    /// out-of-range parameter or a configuration the device refuses.
    pub fn build_any(&self, rotor_speed_rad_s: f64) -> Result<BuiltPreset, RecipeError> {
        let input = PresetInput {
            params: &self.params,
            axis: &self.axis,
            rotor_speed_rad_s,
            network: self.network.as_ref(),
            cushion: self.cushion,
        };
        Ok(self.descriptor()?.build(&input)?)
    }

    /// Builds a fresh periodic device (the anisotropic mast absorber).
    ///
    /// # Errors
    /// [`RecipeError::Periodic`] for a frequency-response preset; as [`DeviceRecipe::build_any`].
    pub fn build_periodic(
        &self,
        rotor_speed_rad_s: f64,
    ) -> Result<Box<dyn PeriodicDevice>, RecipeError> {
        match self.build_any(rotor_speed_rad_s)? {
            BuiltPreset::Periodic(d) => Ok(d),
            BuiltPreset::Frequency(_) => Err(RecipeError::Periodic {
                preset: self.preset.clone(),
                periodic: false,
            }),
        }
    }

    /// The device's parameters as built at `rotor_speed_rad_s`, periodic or not.
    ///
    /// # Errors
    /// As [`DeviceRecipe::build_any`].
    pub fn parameters(&self, rotor_speed_rad_s: f64) -> Result<Vec<Parameter>, RecipeError> {
        Ok(match self.build_any(rotor_speed_rad_s)? {
            BuiltPreset::Frequency(d) => d.parameters(),
            BuiltPreset::Periodic(d) => d.parameters(),
        })
    }

    /// Builds a fresh frequency-response device. `rotor_speed_rad_s` feeds presets that rotate
    /// with the mast.
    ///
    /// # Errors
    /// [`RecipeError::Periodic`] for the periodic preset; as [`DeviceRecipe::build_any`].
    pub fn build(&self, rotor_speed_rad_s: f64) -> Result<Box<dyn Device>, RecipeError> {
        match self.build_any(rotor_speed_rad_s)? {
            BuiltPreset::Frequency(d) => Ok(d),
            BuiltPreset::Periodic(_) => Err(RecipeError::Periodic {
                preset: self.preset.clone(),
                periodic: true,
            }),
        }
    }
}
