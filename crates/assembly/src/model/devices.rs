//! Validation of `[[devices]]` and `[[device_sets]]`: presets, terminals, networks, roles.

use super::*;
use crate::devices::{DeviceRecipe, preset as find_preset};
use crate::diag::Diagnostics;
use crate::schema::{DeviceSpec, ScenarioSpec};
use rotorvib_devices::{BuiltPreset, Element, NetworkSpec, Role, SpringProps, TerminalAxis};
use rotorvib_human::CushionConfig;
use std::collections::HashSet;
use toml::Spanned;

pub(crate) fn table_numbers(
    t: &toml::Table,
    what: &str,
    span: &std::ops::Range<usize>,
    d: &mut Diagnostics,
) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    for (k, v) in t {
        let x = match v {
            toml::Value::Float(f) => Some(*f),
            toml::Value::Integer(i) => Some(*i as f64),
            _ => None,
        };
        match x {
            Some(x) if x.is_finite() => out.push((k.clone(), x)),
            _ => d.at(
                span,
                format!(
                    "{what}.{k} must be a finite number, got {}",
                    crate::diag::value_text(v)
                ),
            ),
        }
    }
    out
}

pub(crate) fn network_of(
    dv: &DeviceSpec,
    labels: &[String],
    d: &mut Diagnostics,
) -> Option<NetworkSpec> {
    let name = dv.name.get_ref();
    let internal: Vec<String> = dv
        .internal
        .as_ref()
        .map(|v| v.iter().map(|s| s.get_ref().clone()).collect())
        .unwrap_or_default();
    let all: Vec<String> = labels
        .iter()
        .cloned()
        .chain(internal.iter().cloned())
        .collect();
    let Some(elements) = &dv.elements else {
        d.at(
            &dv.preset.span(),
            format!("device '{name}': a network needs elements = [...]"),
        );
        return None;
    };
    let dof = |s: &str, span: &std::ops::Range<usize>, d: &mut Diagnostics| -> Option<usize> {
        let i = all.iter().position(|l| l == s);
        if i.is_none() {
            d.at(
                span,
                format!(
                    "device '{name}': no DOF named '{s}' (DOFs: {})",
                    all.join(", ")
                ),
            );
        }
        i
    };
    let mut out = Vec::new();
    for e in elements {
        let e = e.get_ref();
        let en = e.name.get_ref().clone();
        let mut bad = false;
        for v in [
            &e.mass_kg,
            &e.stiffness_n_per_m,
            &e.loss_factor,
            &e.damping_n_s_per_m,
        ]
        .into_iter()
        .flatten()
        {
            let x = *v.get_ref();
            let problem = value_problem(x);
            if let Some(problem) = problem {
                d.at(
                    &v.span(),
                    format!("device '{name}', element '{en}': the value {problem}"),
                );
                bad = true;
            }
        }
        if bad {
            continue;
        }
        let num = |v: &Option<Spanned<f64>>| v.as_ref().map(|x| *x.get_ref());
        match e.kind.get_ref().as_str() {
            "mass" => {
                let (Some(dd), Some(m)) = (&e.dof, num(&e.mass_kg)) else {
                    d.at(&e.kind.span(), format!("device '{name}', element '{en}': a mass needs dof and mass_kg"));
                    continue;
                };
                if let Some(i) = dof(dd.get_ref(), &dd.span(), d) {
                    out.push(Element::mass(en, i, m));
                }
            }
            "spring" | "damper" => {
                let Some(b) = &e.between else {
                    d.at(&e.kind.span(), format!("device '{name}', element '{en}': needs between = [dof, dof|\"ground\"]"));
                    continue;
                };
                let v = b.get_ref();
                if v.len() != 2 {
                    d.at(&b.span(), format!("device '{name}', element '{en}': between takes two DOFs"));
                    continue;
                }
                let a = dof(&v[0], &b.span(), d);
                let bb = if v[1] == "ground" { Some(None) } else { dof(&v[1], &b.span(), d).map(Some) };
                let (Some(a), Some(bb)) = (a, bb) else { continue };
                if e.kind.get_ref() == "spring" {
                    let Some(k) = num(&e.stiffness_n_per_m) else {
                        d.at(&e.kind.span(), format!("device '{name}', element '{en}': a spring needs stiffness_n_per_m"));
                        continue;
                    };
                    let mut sp = SpringProps::elastic(k);
                    if let Some(eta) = num(&e.loss_factor) {
                        sp = sp.with_loss_factor(eta);
                    }
                    if let Some(c) = num(&e.damping_n_s_per_m) {
                        sp = sp.with_viscous(c);
                    }
                    out.push(Element::spring(en, a, bb, sp));
                } else {
                    let Some(c) = num(&e.damping_n_s_per_m) else {
                        d.at(&e.kind.span(), format!("device '{name}', element '{en}': a damper needs damping_n_s_per_m"));
                        continue;
                    };
                    out.push(Element::damper(en, a, bb, c));
                }
            }
            "lever" => {
                let (Some(c), Some(m)) = (&e.coefficients, num(&e.mass_kg)) else {
                    d.at(&e.kind.span(), format!("device '{name}', element '{en}': a lever needs mass_kg and coefficients = {{ dof = a, … }}"));
                    continue;
                };
                let mut coeffs = Vec::new();
                for (k, v) in table_numbers(c.get_ref(), "coefficients", &c.span(), d) {
                    if let Some(i) = dof(&k, &c.span(), d) {
                        coeffs.push((i, v));
                    }
                }
                out.push(Element::constrained_mass(en, m, coeffs));
            }
            other => d.at(&e.kind.span(), format!("device '{name}', element '{en}': unknown kind '{other}' (mass, spring, damper, lever)")),
        }
    }
    Some(NetworkSpec {
        terminals: labels.to_vec(),
        internal,
        elements: out,
    })
}

/// The numbers of a device's `params`, each checked at its own place: a key the preset does not
/// have (with the nearest known key), a value that is no finite number, a value outside the
/// parameter's physical range. `None` after reporting a problem.
fn device_params(dv: &DeviceSpec, preset: &str, d: &mut Diagnostics) -> Option<Vec<(String, f64)>> {
    let name = dv.name.get_ref();
    let presets = rotorvib_human::all_presets();
    let descriptor = rotorvib_devices::find_preset(&presets, preset);
    let mut ok = true;
    let mut out = Vec::new();
    for (k, v) in &dv.params {
        let key = k.get_ref();
        let known = descriptor.map(|p| (p, p.parameter(key)));
        if let Some((p, None)) = known
            && !p.open_parameters
        {
            let names: Vec<&str> = p.parameters.iter().map(|q| q.name).collect();
            let hint = crate::diag::did_you_mean(key, &names)
                .map(|m| format!(" (did you mean '{m}'?)"))
                .unwrap_or_default();
            d.at(
                &k.span(),
                format!(
                    "device '{name}': the {preset} preset has no parameter '{key}'{hint}; its parameters: {}",
                    names.join(", ")
                ),
            );
            ok = false;
            continue;
        }
        let x = match v.get_ref() {
            toml::Value::Float(f) => Some(*f),
            toml::Value::Integer(i) => Some(*i as f64),
            _ => None,
        };
        let Some(x) = x.filter(|x| x.is_finite()) else {
            d.at(
                &v.span(),
                format!(
                    "device '{name}': params.{key} must be a finite number, got {}",
                    crate::diag::value_text(v.get_ref())
                ),
            );
            ok = false;
            continue;
        };
        if let Some(problem) = beyond_physics(x) {
            d.at(
                &v.span(),
                format!("device '{name}': params.{key} {problem}"),
            );
            ok = false;
            continue;
        }
        if let Some((_, Some(p))) = known
            && !p.bounds.contains(x)
        {
            d.at(
                &v.span(),
                format!(
                    "device '{name}': params.{key} is {}: {}",
                    crate::diag::num(x),
                    out_of_bounds(&p.bounds)
                ),
            );
            ok = false;
            continue;
        }
        out.push((key.clone(), x));
    }
    ok.then_some(out)
}

/// The magnitudes a device value may take, SI: from 10⁻³⁰ to 10³⁰ (or exactly 0). Beyond them
/// the number is a unit slip or a hostile input, and the device's matrices would overflow
/// (k/m, ω²m) into infinities that fail far from the line that caused them.
pub(crate) const PHYSICAL_MAGNITUDE: (f64, f64) = (1e-30, 1e30);

/// Why `x` cannot be a device value: not a finite number, or beyond physics; `None` if it can.
fn value_problem(x: f64) -> Option<String> {
    if x.is_finite() {
        beyond_physics(x)
    } else {
        Some(format!(
            "is {}: it must be a finite number",
            crate::diag::num(x)
        ))
    }
}

/// Why `x` cannot be a physical device value, or `None`.
pub(crate) fn beyond_physics(x: f64) -> Option<String> {
    let (lo, hi) = PHYSICAL_MAGNITUDE;
    let a = x.abs();
    if a > hi {
        Some(format!(
            "is {}: beyond any physical value (at most {} in magnitude, SI units): check the unit",
            crate::diag::num(x),
            crate::diag::num(hi)
        ))
    } else if a != 0.0 && a < lo {
        Some(format!(
            "is {}: below any physical value (at least {} in magnitude, or 0), SI units: check the unit",
            crate::diag::num(x),
            crate::diag::num(lo)
        ))
    } else {
        None
    }
}

/// What a value outside `b` must be instead, in words.
fn out_of_bounds(b: &rotorvib_devices::Bounds) -> String {
    use crate::diag::num;
    match (b.min, b.max, b.lower_open) {
        (0.0, f64::INFINITY, true) => "it must be positive".into(),
        (0.0, f64::INFINITY, false) => "it must not be negative".into(),
        (lo, f64::INFINITY, true) => format!("it must be above {}", num(lo)),
        (lo, f64::INFINITY, false) => format!("it must be at least {}", num(lo)),
        (lo, hi, true) => format!("it must lie in ({}, {}]", num(lo), num(hi)),
        (lo, hi, false) => format!("it must lie in [{}, {}]", num(lo), num(hi)),
    }
}

pub(crate) fn validate_devices(
    spec: &ScenarioSpec,
    ch: &PlantChannels,
    rotor: Option<Rotor>,
    d: &mut Diagnostics,
) -> Vec<ScenarioDevice> {
    let mut out = Vec::new();
    let mut names = HashSet::new();
    for dv in &spec.devices {
        let dv = dv.get_ref();
        let name = dv.name.get_ref().clone();
        if !names.insert(name.clone()) {
            d.at(&dv.name.span(), format!("device '{name}' is defined twice"));
        }
        let preset = dv.preset.get_ref().clone();
        let descriptor = match find_preset(&preset) {
            Ok(p) => p,
            Err(e) => {
                d.at(&dv.preset.span(), format!("device '{name}': {e}"));
                continue;
            }
        };
        let axis = match &dv.axis {
            None => TerminalAxis::parse(descriptor.default_axis),
            Some(a) => TerminalAxis::parse(a.get_ref()).inspect_err(|e| {
                d.at(&a.span(), format!("device '{name}': {e}"));
            }),
        };
        let Ok(axis) = axis else { continue };
        // A faulty key or value is reported at its place; the device is then not built, which
        // would only add a second, false message (a missing key, a default).
        let params = device_params(dv, &preset, d);
        let mut cushion_ok = true;
        if let Some(c) = &dv.cushion {
            let c = c.get_ref();
            let values = [
                Some(&c.stiffness_n_per_m),
                Some(&c.damping_n_s_per_m),
                c.top_mass_kg.as_ref(),
            ];
            let mut bad = false;
            for v in values.into_iter().flatten() {
                let x = *v.get_ref();
                let problem = value_problem(x);
                if let Some(problem) = problem {
                    d.at(
                        &v.span(),
                        format!("device '{name}': the cushion's value {problem}"),
                    );
                    bad = true;
                }
            }
            if bad {
                cushion_ok = false;
            }
        }
        let cushion = dv.cushion.as_ref().map(|c| {
            let c = c.get_ref();
            CushionConfig {
                stiffness_n_per_m: *c.stiffness_n_per_m.get_ref(),
                damping_n_s_per_m: *c.damping_n_s_per_m.get_ref(),
                top_mass_kg: c.top_mass_kg.as_ref().map_or(0.5, |m| *m.get_ref()),
            }
        });
        let mut ties = Vec::new();
        let mut labels = Vec::new();
        for (k, t) in dv.terminals.iter().enumerate() {
            let t = t.get_ref();
            labels.push(
                t.label
                    .as_ref()
                    .map_or(format!("t{}", k + 1), |l| l.get_ref().clone()),
            );
            let mo = ch.output(t.motion.get_ref());
            match mo {
                None => d.at(&t.motion.span(), format!("device '{name}': no plant output named '{}'", t.motion.get_ref())),
                Some(i) if !ch.outputs[i].quantity.is_motion() => d.at(
                    &t.motion.span(),
                    format!("device '{name}': output '{}' carries {}, not a motion (displacement, velocity or acceleration)", t.motion.get_ref(), ch.outputs[i].quantity),
                ),
                _ => {}
            }
            let fi = ch.input(t.force.get_ref());
            match fi {
                None => d.at(
                    &t.force.span(),
                    format!(
                        "device '{name}': no plant input named '{}'",
                        t.force.get_ref()
                    ),
                ),
                Some(i) if !ch.inputs[i].quantity.is_load() => d.at(
                    &t.force.span(),
                    format!(
                        "device '{name}': input '{}' carries {}, not a force or moment",
                        t.force.get_ref(),
                        ch.inputs[i].quantity
                    ),
                ),
                _ => {}
            }
            if let (Some(a), Some(b)) = (mo, fi) {
                ties.push((a, b));
            }
        }
        let network = if preset == "network" {
            match network_of(dv, &labels, d) {
                Some(n) => Some(n),
                // Its shape is reported; building it would only repeat that.
                None => continue,
            }
        } else {
            None
        };
        let (Some(params), true) = (params, cushion_ok) else {
            continue;
        };
        let recipe = DeviceRecipe {
            name: name.clone(),
            preset: preset.clone(),
            axis,
            params,
            cushion,
            network,
            ties,
        };
        let omega = rotor.map_or(1.0, |r| r.omega_rad_s);
        // The one build of validation: what the device is (terminals, role, mass, parameters).
        let info = recipe.build_any(omega).map(|built| match built {
            BuiltPreset::Frequency(dev) => (
                dev.terminals().to_vec(),
                dev.role(),
                dev.added_mass_kg(),
                dev.parameters(),
            ),
            BuiltPreset::Periodic(dev) => (
                dev.terminals().to_vec(),
                dev.role(),
                dev.added_mass_kg(),
                dev.parameters(),
            ),
        });
        match info {
            Ok((terminals, role, added_mass_kg, parameters)) => {
                let n = terminals.len();
                if dv.terminals.len() != n {
                    d.at(
                        &dv.name.span(),
                        format!(
                            "device '{name}': the {preset} preset has {n} terminals ({}), {} given",
                            terminals
                                .iter()
                                .map(|t| t.label.clone())
                                .collect::<Vec<_>>()
                                .join(", "),
                            dv.terminals.len()
                        ),
                    );
                } else if recipe.ties.len() == n {
                    out.push(ScenarioDevice {
                        role,
                        added_mass_kg,
                        periodic: recipe.is_periodic(),
                        parameters,
                        recipe,
                    });
                }
            }
            Err(e) => d.at(&dv.name.span(), format!("device '{name}': {e}")),
        }
    }
    out
}

pub(crate) fn validate_device_sets(
    spec: &ScenarioSpec,
    devices: &[ScenarioDevice],
    d: &mut Diagnostics,
) -> Vec<DeviceSet> {
    let mut out = Vec::new();
    let mut names = HashSet::new();
    for s in &spec.device_sets {
        let s = s.get_ref();
        let name = s.name.get_ref().clone();
        if !names.insert(name.clone()) {
            d.at(
                &s.name.span(),
                format!("device set '{name}' is defined twice"),
            );
        }
        names::check_name(d, &s.name.span(), "device set name", &name);
        let mut members = Vec::new();
        for m in &s.devices {
            match devices.iter().position(|x| x.recipe.name == *m.get_ref()) {
                Some(i) if devices[i].role == Role::Fixture => d.at(
                    &m.span(),
                    format!("device set '{name}': '{}' is a fixture, present in every configuration; list treatments only", m.get_ref()),
                ),
                Some(i) if members.contains(&i) => d.at(
                    &m.span(),
                    format!("device set '{name}': '{}' is listed twice; a device is attached once", m.get_ref()),
                ),
                Some(i) => members.push(i),
                None => {
                    if !spec.devices.iter().any(|x| x.get_ref().name.get_ref() == m.get_ref()) {
                        d.at(&m.span(), format!("device set '{name}': no device named '{}'", m.get_ref()));
                    }
                }
            }
        }
        if members.iter().filter(|&&i| devices[i].periodic).count() > 1 {
            d.at(
                &s.name.span(),
                format!(
                    "device set '{name}': at most one periodic device (anisotropic-mva) per set"
                ),
            );
        }
        out.push(DeviceSet { name, members });
    }
    if spec.device_sets.is_empty() {
        let treatments: Vec<usize> = (0..devices.len())
            .filter(|&i| devices[i].role == Role::Treatment)
            .collect();
        if !treatments.is_empty() {
            out.push(DeviceSet {
                name: "all-treatments".into(),
                members: treatments,
            });
        }
    }
    out
}
