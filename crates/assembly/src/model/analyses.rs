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
            });
        }
    }
    out
}
