//! `[plant.rotor]`: the rotating blades of a structure plant.

use super::*;
use crate::diag::Diagnostics;
use rotorvib_ss::Quantity;
use toml::Spanned;

/// The rotor of `[plant.rotor]` with N_b and Ω from `[rotor]`, and its hub outputs.
pub(crate) fn rotor_config(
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
