//! The occupant presets, described for the registry of `rotorvib-devices`, and the full preset
//! list (devices and occupants), collected here where both are visible.

use crate::{SeatedOccupant, boileau_rakheja, wan_schimmels};
use rotorvib_devices::registry::build_error;
use rotorvib_devices::{
    Bounds, BuiltPreset, Presence, PresetDescriptor, PresetError, PresetInput, PresetParameter,
    PresetRole, device_presets,
};

/// The key of an occupant's body mass.
pub const BODY_MASS_KEY: &str = "body_mass_kg";

/// An occupant's `body_mass_kg`: the model's body masses scaled together, its links kept.
const fn body_mass(default_kg: f64, meaning: &'static str) -> PresetParameter {
    PresetParameter {
        name: BODY_MASS_KEY,
        unit: "kg",
        bounds: Bounds::POSITIVE,
        meaning,
        presence: Presence::Default(default_kg),
        tunable: false,
    }
}

/// `model` with its body masses scaled to the total `body_mass_kg` (a heavier or lighter
/// occupant of the same mass distribution and the same links); `model` itself without it.
pub fn scaled_body(model: &crate::BodyModel, body_mass_kg: Option<f64>) -> crate::BodyModel {
    let mut m = model.clone();
    if let Some(total) = body_mass_kg {
        let ratio = total / model.total_mass_kg();
        for seg in &mut m.masses {
            seg.2 *= ratio;
        }
    }
    m
}

fn occupant(
    d: &PresetDescriptor,
    input: &PresetInput<'_>,
    model: &crate::BodyModel,
) -> Result<BuiltPreset, PresetError> {
    let model = scaled_body(model, input.get(BODY_MASS_KEY));
    let dev = SeatedOccupant::new(&model, input.cushion).map_err(|e| match e {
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
    parameters: &[body_mass(
        60.67,
        "the occupant's body mass: the four masses scaled together, the links kept (default the model's 60.67 kg)",
    )],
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
    parameters: &[body_mass(
        55.2,
        "the body mass the seat carries: the four masses scaled together, the links kept (default the model's 55.2 kg)",
    )],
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_body_mass_is_the_model_s_and_a_given_one_scales_every_mass() {
        for (d, model) in [
            (WAN_SCHIMMELS, wan_schimmels()),
            (BOILEAU_RAKHEJA, boileau_rakheja()),
        ] {
            let p = d.parameter(BODY_MASS_KEY).unwrap();
            assert_eq!(p.presence, Presence::Default(model.total_mass_kg()));
            let heavy = vec![(BODY_MASS_KEY.to_string(), 90.0)];
            let input = PresetInput {
                params: &heavy,
                axis: &rotorvib_devices::TerminalAxis::Z,
                rotor_speed_rad_s: 0.0,
                network: None,
                cushion: None,
            };
            let BuiltPreset::Frequency(dev) = d.build(&input).unwrap() else {
                panic!("an occupant responds in frequency");
            };
            assert!((dev.added_mass_kg() - 90.0).abs() < 1e-12);
            let ratio = 90.0 / model.total_mass_kg();
            for (_, suffix, m) in &model.masses {
                let name = format!("m{suffix}_kg");
                let v = dev
                    .parameters()
                    .into_iter()
                    .find(|q| q.name == name)
                    .unwrap();
                assert!((v.value - m * ratio).abs() < 1e-12 * m * ratio, "{name}");
            }
        }
    }
}
