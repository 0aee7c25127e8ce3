//! `kind = "structure"`: a finite-element structure exported to a modal plant.

use super::*;
use crate::diag::Diagnostics;
use crate::schema::PlantSpec;
use crate::structure::load_structure;
use rotorvib_ss::{Channel, Quantity};
use std::f64::consts::PI;
use std::path::Path;

/// `[plant] kind = "structure"`: reads and validates the structure file, exports its modal
/// plant and takes its channels. Problems inside the structure file are reported with the
/// structure file's own `file:line:col`, anchored at the scenario's `structure` key.
pub(crate) fn build_structure_plant(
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
    let mut model = match load_structure(&path, &text) {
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
    // The truncation error of the exported plant is checked at N_b/rev.
    let error_freq_hz: Vec<f64> = rotor.map(|r| r.nb_per_rev_hz()).into_iter().collect();
    match crate::structure::export_structure(&model, &error_freq_hz) {
        Ok(mm) => {
            model.export_summary = Some(crate::structure::ExportSummary::of(&mm));
            if mm.damping_matrix.is_some() {
                let why = "the structure's discrete dampers give a full modal damping matrix";
                if let Some(f) = &p.flight {
                    d.at(
                        &f.span(),
                        format!("plant.flight needs a plant with modal damping only: {why}"),
                    );
                }
                if let Some((r, _)) = &rotor_cfg {
                    d.at(
                        &r.span(),
                        format!("plant.rotor needs a plant with modal damping only: {why}"),
                    );
                }
            }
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
