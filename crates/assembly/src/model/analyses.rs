//! Validation of `[[analyses]]`: the keys every kind shares, then the kind's own keys.

use super::*;
use crate::analysis::{ANALYSIS_KINDS, KindCx};
use crate::diag::Diagnostics;
use crate::schema::{AnalysisSpec, ScenarioSpec};
use crate::structure::StructureModel;
use std::collections::HashSet;

#[allow(clippy::too_many_arguments)]
pub(crate) fn validate_analyses(
    spec: &ScenarioSpec,
    plant: &PlantChannels,
    structure: Option<&StructureModel>,
    loads: &[LoadCase],
    sensors: &[Sensor],
    sets: &[DeviceSet],
    devices: &[ScenarioDevice],
    actuators: &[Actuator],
    d: &mut Diagnostics,
) -> Vec<Analysis> {
    let mut out = Vec::new();
    let mut names = HashSet::new();
    if spec.analyses.is_empty() {
        d.general("the scenario has no [[analyses]]: nothing to compute");
    }
    for a in &spec.analyses {
        let a: &AnalysisSpec = a.get_ref();
        let name = a.name.get_ref();
        if !names.insert(name.clone()) {
            d.at(
                &a.name.span(),
                format!("analysis '{name}' is defined twice"),
            );
        }
        names::check_name(d, &a.name.span(), "analysis name", name);
        let load_cases: Vec<usize> = match &a.load_cases {
            None => (0..loads.len()).collect(),
            Some(list) => list
                .iter()
                .filter_map(|l| {
                    let i = loads.iter().position(|c| c.name == *l.get_ref());
                    if i.is_none() {
                        d.at(
                            &l.span(),
                            format!("analysis '{name}': no load case named '{}'", l.get_ref()),
                        );
                    }
                    i
                })
                .collect(),
        };
        let device_sets: Vec<usize> = match &a.device_sets {
            None => (0..sets.len()).collect(),
            Some(list) => list
                .iter()
                .filter_map(|l| {
                    let i = sets.iter().position(|c| c.name == *l.get_ref());
                    if i.is_none()
                        && !spec
                            .device_sets
                            .iter()
                            .any(|s| s.get_ref().name.get_ref() == l.get_ref())
                    {
                        d.at(
                            &l.span(),
                            format!("analysis '{name}': no device set named '{}'", l.get_ref()),
                        );
                    }
                    i
                })
                .collect(),
        };
        let kind = match ANALYSIS_KINDS.iter().find(|k| k.name == a.kind.get_ref()) {
            Some(k) => {
                let cx = KindCx {
                    spec,
                    plant,
                    structure,
                    loads,
                    load_cases: &load_cases,
                    sensors,
                    sets,
                    devices,
                    actuators,
                };
                (k.validate)(&cx, a, name, d)
            }
            None => {
                let other = a.kind.get_ref();
                d.at(
                    &a.kind.span(),
                    format!(
                        "analysis '{name}': unknown kind '{other}' (one of {})",
                        ANALYSIS_KINDS
                            .iter()
                            .map(|k| k.name)
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                );
                None
            }
        };
        study::refuse_study_keys(a, name, d);
        if let (Some(c), false) = (&a.cb_modes, a.kind.get_ref() == "modes") {
            d.at(
                &c.span(),
                format!("analysis '{name}': cb_modes belongs to a modes analysis"),
            );
        }
        if let Some(kind) = &kind {
            // Periodic devices have a harmonic closure, not a K(ω): harmonic analyses only.
            let used: Vec<usize> = match kind {
                AnalysisKind::Harmonic
                | AnalysisKind::Stability
                | AnalysisKind::Modes { .. }
                | AnalysisKind::Study(_) => Vec::new(),
                AnalysisKind::Tune(t) => vec![t.set],
                _ => device_sets.clone(),
            };
            for si in used {
                if let Some(&pi) = sets[si].members.iter().find(|&&i| devices[i].periodic)
                    && matches!(kind, AnalysisKind::HarmonicControl(_))
                {
                    d.at(
                        &a.kind.span(),
                        format!(
                            "analysis '{name}': device set '{}' holds the periodic device '{}': the response is then real-linear in the actuator forces (it couples u and its conjugate), so T is not a complex matrix and the T-matrix optimum does not apply (give this analysis device_sets without it)",
                            sets[si].name, devices[pi].recipe.name
                        ),
                    );
                } else if let Some(&pi) = sets[si].members.iter().find(|&&i| devices[i].periodic) {
                    d.at(
                        &a.kind.span(),
                        format!(
                            "analysis '{name}': device set '{}' holds the periodic device '{}', which only harmonic analyses evaluate (give this analysis device_sets without it)",
                            sets[si].name, devices[pi].recipe.name
                        ),
                    );
                }
            }
        }
        if let Some(kind) = kind {
            out.push(Analysis {
                name: name.clone(),
                kind,
                load_cases,
                device_sets,
                sensors: None,
            });
        }
    }
    out
}

/// The kinds that weigh sensors in J and may have sensors of their own.
const OWN_SENSOR_KINDS: &[&str] = &[
    "harmonic",
    "tune",
    "robust-tune",
    "rpm",
    "parameter",
    "harmonic_control",
];

/// An analysis's own `sensors` (a body-part objective beside the floor's, say), validated as
/// `[[sensors]]` entries; refused on the kinds that do not weigh sensors and on an analysis a
/// study wraps (its samples use the scenario's sensors).
pub(crate) fn validate_analysis_sensors(
    spec: &ScenarioSpec,
    mut analyses: Vec<Analysis>,
    plant: &PlantChannels,
    axes: &[String],
    devices: &[ScenarioDevice],
    rotor: Option<Rotor>,
    d: &mut Diagnostics,
) -> Vec<Analysis> {
    for a in &spec.analyses {
        let a = a.get_ref();
        let Some(list) = &a.sensors else { continue };
        let name = a.name.get_ref();
        let kind = a.kind.get_ref();
        if !OWN_SENSOR_KINDS.contains(&kind.as_str()) {
            d.at(
                &a.kind.span(),
                format!(
                    "analysis '{name}': sensors belong to the kinds that weigh sensors in J ({}), not to {kind}",
                    OWN_SENSOR_KINDS.join(", ")
                ),
            );
            continue;
        }
        if let Some(study) = spec.analyses.iter().map(|s| s.get_ref()).find(|s| {
            s.kind.get_ref() == "study" && s.analysis.as_ref().is_some_and(|w| w.get_ref() == name)
        }) {
            d.at(
                &a.kind.span(),
                format!(
                    "analysis '{name}': study '{}' runs it on the scenario's sensors; give it no sensors of its own",
                    study.name.get_ref()
                ),
            );
        }
        if list.is_empty() {
            d.at(
                &a.kind.span(),
                format!("analysis '{name}': sensors is empty; omit it to use the scenario's"),
            );
            continue;
        }
        let own = validate_sensor_list(spec, list, plant, axes, devices, rotor, d);
        if let Some(x) = analyses.iter_mut().find(|x| &x.name == name) {
            x.sensors = Some(own);
        }
    }
    analyses
}
