//! Validation of `[[load_cases]]`, `[[sensors]]` and the parameter cost `[objective]`.

use super::*;
use crate::diag::{Diagnostics, num};
use crate::schema::ScenarioSpec;
use faer::c64;
use rotorvib_devices::Role;
use rotorvib_objective::Iso2631Weighting;
use rotorvib_ss::Quantity;
use std::collections::HashSet;
use std::f64::consts::PI;

pub(crate) fn validate_loads(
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
        names::check_name(d, &l.name.span(), "load case name", l.name.get_ref());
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
                    format!(
                        "amplitude must be finite and non-negative, got {}",
                        num(amp)
                    ),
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

pub(crate) fn validate_sensors(
    spec: &ScenarioSpec,
    plant: &PlantChannels,
    axes: &[String],
    devices: &[ScenarioDevice],
    rotor: Option<Rotor>,
    d: &mut Diagnostics,
) -> Vec<Sensor> {
    let mut out = validate_sensor_list(spec, &spec.sensors, plant, axes, devices, rotor, d);
    if spec.sensors.is_empty() {
        // Every output is a sensor with weight 1.
        out = (0..plant.outputs.len())
            .map(|i| Sensor {
                channel: SensorChannel::Plant(i),
                name: plant.outputs[i].name.clone(),
                axis: axes.get(i).cloned().unwrap_or_default(),
                weight: 1.0,
                iso_weighting: None,
            })
            .collect();
    }
    out
}

/// The sensors of one list (`[[sensors]]`, or an analysis's own `sensors`), each validated.
pub(crate) fn validate_sensor_list(
    spec: &ScenarioSpec,
    list: &[Spanned<crate::schema::SensorSpec>],
    plant: &PlantChannels,
    axes: &[String],
    devices: &[ScenarioDevice],
    rotor: Option<Rotor>,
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
    for s in list {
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
                        num(*w.get_ref())
                    ),
                );
                1.0
            }
            Some(w) => *w.get_ref(),
            None => 1.0,
        };
        let (channel, quantity, axis) = match plant.output(ch) {
            Some(i) => (
                SensorChannel::Plant(i),
                plant.outputs[i].quantity,
                axes.get(i).cloned().unwrap_or_default(),
            ),
            None => {
                match internal_sensor(spec, ch, devices, rotor, axes) {
                    Ok(Some((c, axis))) => (c, Quantity::Acceleration, axis),
                    // Its device failed its own validation, reported there.
                    Ok(None) => continue,
                    Err(message) => {
                        d.at(&s.channel.span(), message);
                        continue;
                    }
                }
            }
        };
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
            None if seated && quantity == Quantity::Acceleration => match axis.as_str() {
                "z" => Some(Iso2631Weighting::Wk),
                "x" | "y" => Some(Iso2631Weighting::Wd),
                _ => None,
            },
            None => None,
        };
        out.push(Sensor {
            channel,
            name: ch.clone(),
            axis,
            weight,
            iso_weighting,
        });
    }
    out
}

/// A sensor that is no plant output: a fixture's internal acceleration `device.part.az` (an
/// occupant's body part), with the axis of the device's first terminal. `Ok(None)` when the
/// device exists but failed its own validation (reported there); `Err` says what is wrong.
fn internal_sensor(
    spec: &ScenarioSpec,
    ch: &str,
    devices: &[ScenarioDevice],
    rotor: Option<Rotor>,
    axes: &[String],
) -> Result<Option<(SensorChannel, String)>, String> {
    let unknown = || {
        format!(
            "no plant output named '{ch}' (a sensor is a plant output or a fixture's body part, `device.part.az`)"
        )
    };
    let Some((dev, rest)) = ch.split_once('.') else {
        return Err(unknown());
    };
    let Some(di) = devices.iter().position(|x| x.recipe.name == dev) else {
        if spec
            .devices
            .iter()
            .any(|x| x.get_ref().name.get_ref() == dev)
        {
            return Ok(None);
        }
        return Err(unknown());
    };
    let sd = &devices[di];
    if sd.role != Role::Fixture {
        return Err(format!(
            "sensor '{ch}': device '{dev}' is a treatment, absent from the baseline that J₀ measures; only a fixture's (an occupant's) internal outputs can be sensors"
        ));
    }
    if sd.periodic {
        return Err(format!(
            "sensor '{ch}': device '{dev}' is periodic; its internal motion is not a single phasor"
        ));
    }
    let Some(rotor) = rotor else {
        return Ok(None);
    };
    let built = sd
        .recipe
        .build(rotor.omega_rad_s)
        .map_err(|e| format!("sensor '{ch}': device '{dev}': {e}"))?;
    let parts = built.internal_outputs();
    let Some(part_name) = rest.strip_suffix(".az") else {
        return Err(format!(
            "sensor '{ch}': a body part is measured as an acceleration, `{dev}.<part>.az` with <part> one of {}",
            parts.join(", ")
        ));
    };
    let Some(part) = parts.iter().position(|p| p == part_name) else {
        return Err(format!(
            "sensor '{ch}': device '{dev}' has no internal output '{part_name}' (it has {})",
            if parts.is_empty() {
                "none".to_string()
            } else {
                parts.join(", ")
            }
        ));
    };
    let axis = sd
        .recipe
        .ties
        .first()
        .and_then(|t| axes.get(t.0))
        .cloned()
        .unwrap_or_default();
    Ok(Some((SensorChannel::Internal { device: di, part }, axis)))
}

pub(crate) fn validate_parameter_costs(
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
                    "parameter cost '{dev}.{par}': weight must be finite and non-negative, got {}",
                    num(w)
                ),
            );
        }
        if !(r.is_finite() && r > 0.0) {
            d.at(
                &c.reference.span(),
                format!(
                    "parameter cost '{dev}.{par}': reference must be finite and positive, got {}",
                    num(r)
                ),
            );
        }
        let Some(di) = devices.iter().position(|x| x.recipe.name == *dev) else {
            // A device that exists but failed its own validation was reported there.
            if !spec
                .devices
                .iter()
                .any(|x| x.get_ref().name.get_ref() == dev)
            {
                d.at(
                    &c.device.span(),
                    format!("parameter cost: no device named '{dev}'"),
                );
            }
            continue;
        };
        if devices[di].role == Role::Fixture {
            d.at(
                &c.device.span(),
                format!("parameter cost: device '{dev}' is a fixture (part of the baseline), not a treatment"),
            );
        }
        let params = &devices[di].parameters;
        if !params.iter().any(|p| p.name == *par) {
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
