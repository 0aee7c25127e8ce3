//! The occupant presets, described for the registry of `rotorvib-devices`, and the full preset
//! list (devices and occupants), collected here where both are visible.

use crate::{SeatedOccupant, boileau_rakheja, wan_schimmels};
use rotorvib_devices::registry::build_error;
use rotorvib_devices::{
    BuiltPreset, PresetDescriptor, PresetError, PresetInput, PresetRole, device_presets,
};

fn occupant(
    d: &PresetDescriptor,
    input: &PresetInput<'_>,
    model: &crate::BodyModel,
) -> Result<BuiltPreset, PresetError> {
    let dev = SeatedOccupant::new(model, input.cushion).map_err(|e| match e {
        crate::HumanError::Device(e) => build_error(d.name)(e),
        other => PresetError::Build {
            preset: d.name,
            source: Box::new(other),
        },
    })?;
    Ok(BuiltPreset::Frequency(Box::new(dev)))
}

/// The Wan–Schimmels seated occupant ([`wan_schimmels`]).
pub const WAN_SCHIMMELS: PresetDescriptor = PresetDescriptor {
    name: "wan-schimmels",
    summary: "seated occupant, 4 DOF (Wan–Schimmels); internal outputs pelvis, viscera, chest, head; optional cushion",
    role: PresetRole::Fixture,
    terminals: &["seat"],
    default_axis: "z",
    periodic: false,
    parameters: &[],
    open_parameters: false,
    builder: |input| occupant(&WAN_SCHIMMELS, input, &wan_schimmels()),
};

/// The Boileau–Rakheja seated occupant ([`boileau_rakheja`]).
pub const BOILEAU_RAKHEJA: PresetDescriptor = PresetDescriptor {
    name: "boileau-rakheja",
    summary: "seated occupant, 4 DOF (Boileau–Rakheja); optional cushion",
    role: PresetRole::Fixture,
    terminals: &["seat"],
    default_axis: "z",
    periodic: false,
    parameters: &[],
    open_parameters: false,
    builder: |input| occupant(&BOILEAU_RAKHEJA, input, &boileau_rakheja()),
};

/// The occupant presets of this crate.
pub fn occupant_presets() -> &'static [PresetDescriptor] {
    const LIST: [PresetDescriptor; 2] = [WAN_SCHIMMELS, BOILEAU_RAKHEJA];
    &LIST
}

/// Every preset a scenario may name: the devices of `rotorvib-devices`, then the occupants, in
/// the order `rotorvib list` and docs/devices.md show them.
///
/// ```
/// let names: Vec<&str> = rotorvib_human::all_presets().iter().map(|p| p.name).collect();
/// assert!(names.contains(&"msa") && names.contains(&"wan-schimmels"));
/// ```
pub fn all_presets() -> Vec<PresetDescriptor> {
    device_presets()
        .iter()
        .chain(occupant_presets())
        .copied()
        .collect()
}
