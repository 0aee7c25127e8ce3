//! `[[actuators]]`: force actuators for harmonic (active) control, their schema and validation.
//!
//! An actuator is a force at one named plant input, or an equal-and-opposite pair across two
//! terminals (inside a gearbox strut: +u on the first terminal's force input, −u on the
//! second's, both along the terminals' common direction). Each terminal also names the plant
//! output measuring its motion, from which the stroke (relative displacement) and the power are
//! reported. Optional dynamics turn the command into the delivered force (a first- or
//! second-order lag); declared limits on force, stroke and power are checked in every result.

use super::*;
use crate::diag::Diagnostics;
use crate::schema::{ScenarioSpec, TerminalSpec};
use rotorvib_control::ActuatorLag;
use serde::Deserialize;
use std::collections::HashSet;

/// `[[actuators]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorSpec {
    /// Unique name (not shared with a device).
    pub name: Spanned<String>,
    /// One terminal (a force at a plant input) or two (an equal-and-opposite pair): each its
    /// `motion` output and its `force` input.
    pub terminals: Vec<Spanned<TerminalSpec>>,
    /// Force amplitude limit, N (peak).
    pub max_force_n: Option<Spanned<f64>>,
    /// Stroke amplitude limit (relative displacement across the terminals), m (peak).
    pub max_stroke_m: Option<Spanned<f64>>,
    /// Peak mechanical power limit, W.
    pub max_power_w: Option<Spanned<f64>>,
    /// First-order lag: its corner frequency, Hz.
    pub lag_corner_hz: Option<Spanned<f64>>,
    /// Second-order lag: its natural frequency, Hz (with `lag_damping_ratio`).
    pub lag_natural_hz: Option<Spanned<f64>>,
    /// Second-order lag: its damping ratio.
    pub lag_damping_ratio: Option<Spanned<f64>>,
}

/// A validated actuator.
#[derive(Debug, Clone, PartialEq)]
pub struct Actuator {
    /// Name.
    pub name: String,
    /// `(motion output, force input)` per terminal (one or two); the second terminal of a pair
    /// receives −u.
    pub terminals: Vec<(usize, usize)>,
    /// From command to delivered force.
    pub lag: ActuatorLag,
    /// Force amplitude limit, N.
    pub max_force_n: Option<f64>,
    /// Stroke amplitude limit, m.
    pub max_stroke_m: Option<f64>,
    /// Peak power limit, W.
    pub max_power_w: Option<f64>,
}

impl Actuator {
    /// The plant-input pattern of a unit force: +1 at the first terminal's force input, −1 at
    /// the second's.
    pub fn input_pattern(&self, n_inputs: usize) -> Vec<c64> {
        let mut e = vec![c64::new(0.0, 0.0); n_inputs];
        for (k, &(_, i)) in self.terminals.iter().enumerate() {
            e[i] += c64::new(if k == 0 { 1.0 } else { -1.0 }, 0.0);
        }
        e
    }
}

pub(crate) fn validate_actuators(
    spec: &ScenarioSpec,
    plant: &PlantChannels,
    d: &mut Diagnostics,
) -> Vec<Actuator> {
    let mut out = Vec::new();
    let mut names = HashSet::new();
    for a in &spec.actuators {
        let a = a.get_ref();
        let name = a.name.get_ref();
        if !names.insert(name.clone()) {
            d.at(
                &a.name.span(),
                format!("actuator '{name}' is defined twice"),
            );
        }
        if spec
            .devices
            .iter()
            .any(|dv| dv.get_ref().name.get_ref() == name)
        {
            d.at(
                &a.name.span(),
                format!("actuator '{name}': a device has the same name"),
            );
        }
        if !(1..=2).contains(&a.terminals.len()) {
            d.at(
                &a.name.span(),
                format!(
                    "actuator '{name}': give one terminal (a force) or two (an equal-and-opposite pair), got {}",
                    a.terminals.len()
                ),
            );
        }
        let mut terminals = Vec::new();
        let mut ok = true;
        for t in &a.terminals {
            let t = t.get_ref();
            let o = plant.output(t.motion.get_ref());
            let i = plant.input(t.force.get_ref());
            match o {
                None => d.at(
                    &t.motion.span(),
                    format!(
                        "actuator '{name}': no plant output named '{}'",
                        t.motion.get_ref()
                    ),
                ),
                Some(o) if !is_motion(plant.outputs[o].quantity) => d.at(
                    &t.motion.span(),
                    format!(
                        "actuator '{name}': '{}' measures {:?}, not a motion (displacement, velocity or acceleration)",
                        t.motion.get_ref(),
                        plant.outputs[o].quantity
                    ),
                ),
                Some(_) => {}
            }
            if i.is_none() {
                d.at(
                    &t.force.span(),
                    format!(
                        "actuator '{name}': no plant input named '{}'",
                        t.force.get_ref()
                    ),
                );
            }
            match (o, i) {
                (Some(o), Some(i)) if is_motion(plant.outputs[o].quantity) => {
                    terminals.push((o, i))
                }
                _ => ok = false,
            }
        }
        if terminals.len() == 2 && terminals[0].1 == terminals[1].1 {
            d.at(
                &a.name.span(),
                format!("actuator '{name}': both terminals name the same force input"),
            );
            ok = false;
        }
        let mut limit = |v: &Option<Spanned<f64>>, what: &str| -> Option<f64> {
            v.as_ref()
                .and_then(|v| positive_finite(d, v, &format!("actuator '{name}': {what}")))
        };
        let max_force_n = limit(&a.max_force_n, "max_force_n");
        let max_stroke_m = limit(&a.max_stroke_m, "max_stroke_m");
        let max_power_w = limit(&a.max_power_w, "max_power_w");
        let lag = match (&a.lag_corner_hz, &a.lag_natural_hz, &a.lag_damping_ratio) {
            (None, None, None) => Some(ActuatorLag::Ideal),
            (Some(fc), None, None) => {
                positive_finite(d, fc, &format!("actuator '{name}': lag_corner_hz")).map(|f| {
                    ActuatorLag::FirstOrder {
                        corner_rad_s: 2.0 * PI * f,
                    }
                })
            }
            (None, Some(fnat), Some(z)) => {
                let f = positive_finite(d, fnat, &format!("actuator '{name}': lag_natural_hz"));
                let z = positive_finite(d, z, &format!("actuator '{name}': lag_damping_ratio"));
                match (f, z) {
                    (Some(f), Some(z)) => Some(ActuatorLag::SecondOrder {
                        natural_rad_s: 2.0 * PI * f,
                        damping_ratio: z,
                    }),
                    _ => None,
                }
            }
            _ => {
                d.at(
                    &a.name.span(),
                    format!(
                        "actuator '{name}': give lag_corner_hz alone (first-order lag), or lag_natural_hz with lag_damping_ratio (second-order lag)"
                    ),
                );
                None
            }
        };
        if let (true, Some(lag)) = (ok, lag) {
            out.push(Actuator {
                name: name.clone(),
                terminals,
                lag,
                max_force_n,
                max_stroke_m,
                max_power_w,
            });
        }
    }
    out
}

fn is_motion(q: rotorvib_ss::Quantity) -> bool {
    rotorvib_ss::to_displacement_like(q, 1.0).is_ok()
}
