//! `kind = "interconnect"`: subsystems joined by named signals.

use super::*;
use crate::diag::Diagnostics;
use crate::schema::PlantSpec;
use rotorvib_ss::{Channel, Quantity};
use std::f64::consts::PI;
use std::path::Path;

/// `kind = "interconnect"`: subsystems (plants of their own, servo actuators, flight-mechanics
/// blocks) joined by named signals (`rotorvib_ss::interconnect`).
pub(crate) fn build_interconnect_plant(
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
                    format!(
                        "subsystem '{name}': damping_ratio must be positive, got {}",
                        rotorvib_ss::num(zeta)
                    ),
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
