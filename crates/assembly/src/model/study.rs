//! The keys of a `study` analysis: the raw `vary` entries as parsed, and their validation into a
//! [`StudySpec`] (targets resolved to devices, rotor or structural elements; distributions and
//! the sampling method checked, the sample count bounded).

use crate::diag::Diagnostics;
use crate::schema::{AnalysisSpec, ScenarioSpec};
use crate::structure::StructureModel;
use serde::Deserialize;
use toml::Spanned;

use super::ScenarioDevice;

/// The most samples a study may draw: each sample is a whole analysis, and the table holds one
/// row per sample.
pub const MAX_STUDY_SAMPLES: usize = 100_000;

/// One `vary = [...]` entry of a study: a scenario quantity and how it is drawn.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VarySpec {
    /// `device.NAME.PARAMETER`, `rotor.rpm`, or
    /// `structure.COMPONENT.(beam|rod|bushing).(ID|*).stiffness_factor` /
    /// `structure.COMPONENT.mass.(ID|*).mass_factor`.
    pub target: Spanned<String>,
    /// `normal` or `uniform`.
    pub distribution: Spanned<String>,
    /// Normal: the mean (default: the nominal value; 1 for a factor).
    pub mean: Option<Spanned<f64>>,
    /// Normal: the standard deviation, in the target's unit.
    pub sd: Option<Spanned<f64>>,
    /// Normal: the standard deviation as a fraction of the mean.
    pub relative_sd: Option<Spanned<f64>>,
    /// Uniform: the lower bound, in the target's unit.
    pub lower: Option<Spanned<f64>>,
    /// Uniform: the upper bound, in the target's unit.
    pub upper: Option<Spanned<f64>>,
    /// Uniform: the bounds as fractions of the nominal value, `[-0.05, 0.05]` for ±5 %.
    pub relative_bounds: Option<Spanned<Vec<f64>>>,
    /// Grid: the number of levels of this quantity.
    pub levels: Option<Spanned<i64>>,
}

/// How a study's samples are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SamplingMethod {
    /// Independent draws.
    MonteCarlo,
    /// One draw in each of `samples` equal-probability strata of every quantity, the strata
    /// paired by random permutations.
    LatinHypercube,
    /// Every combination of each quantity's `levels` (at the quantiles (k + ½)/levels).
    Grid,
}

impl SamplingMethod {
    /// The method's name in scenarios.
    pub fn name(self) -> &'static str {
        match self {
            SamplingMethod::MonteCarlo => "monte-carlo",
            SamplingMethod::LatinHypercube => "latin-hypercube",
            SamplingMethod::Grid => "grid",
        }
    }
}

/// What one study quantity changes.
#[derive(Debug, Clone, PartialEq)]
pub enum StudyTarget {
    /// A device parameter (SI value), set through the device's own setter.
    Device {
        /// Index into [`super::Model::devices`].
        device: usize,
        /// Parameter name.
        parameter: String,
    },
    /// The rotor speed, rpm; every load frequency moves with it (a fixed per-rev order).
    RotorRpm,
    /// An occupant's body mass, kg (`occupant.NAME.mass_kg`): the occupant device rebuilt with
    /// its body masses scaled together (its preset's `body_mass_kg`), the plant untouched.
    OccupantMass {
        /// Index into [`super::Model::devices`].
        device: usize,
    },
    /// A factor on the stiffness (beam: E and G; rod: its axial stiffness; bushing: all six
    /// terms) or the mass (mass and inertia) of elements of a structure component.
    Element {
        /// Index into the structure's components.
        component: usize,
        /// `beam`, `rod`, `bushing` or `mass`.
        element: ElementKind,
        /// Element id, or `None` for every element of that kind in the component.
        id: Option<u64>,
    },
}

/// The element kinds a study may scale.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ElementKind {
    /// A beam's E and G.
    Beam,
    /// A rod's axial stiffness.
    Rod,
    /// A bushing's stiffness matrix.
    Bushing,
    /// A lumped mass's mass and inertia.
    Mass,
}

/// A spread given absolutely or as a fraction of a reference value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Spread {
    /// In the target's unit.
    Absolute(f64),
    /// A fraction of the reference.
    Relative(f64),
}

/// A study quantity's distribution, as the scenario gives it (resolved against the nominal
/// value when the study runs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StudyDistribution {
    /// Normal: mean (`None`: the nominal value) and standard deviation (relative to the mean).
    Normal {
        /// The mean, or the nominal value.
        mean: Option<f64>,
        /// The standard deviation.
        sd: Spread,
    },
    /// Uniform between two bounds (relative: fractions of the nominal value added to 1).
    Uniform {
        /// Lower bound.
        lower: Spread,
        /// Upper bound.
        upper: Spread,
    },
}

/// One validated study quantity.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyVariable {
    /// The target as written (the column name).
    pub name: String,
    /// What it changes.
    pub target: StudyTarget,
    /// How it is drawn.
    pub distribution: StudyDistribution,
    /// Grid levels (grid studies only).
    pub levels: usize,
}

/// A validated `study` analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct StudySpec {
    /// The analysis run on every sample (a harmonic or tune analysis of the scenario).
    pub analysis: String,
    /// How the samples are drawn.
    pub method: SamplingMethod,
    /// The seed of the draws.
    pub seed: u64,
    /// The number of samples (a grid: the product of the levels).
    pub samples: usize,
    /// The quantities drawn.
    pub vary: Vec<StudyVariable>,
    /// A PI limit, percent: the summary gives the probability that PI exceeds it.
    pub pi_limit_percent: Option<f64>,
    /// A limit on the worst sensor ratio: the summary gives the probability it is exceeded.
    pub ratio_limit: Option<f64>,
    /// The plant is exactly the exported structure (`kind = "structure"` without a rotor or
    /// flight block): a study rebuilds it on one thread, and structural targets are allowed.
    pub bare_structure: bool,
}

/// Refuses the study's own keys on an analysis of another kind.
pub(crate) fn refuse_study_keys(a: &AnalysisSpec, name: &str, d: &mut Diagnostics) {
    if a.kind.get_ref() == "study" {
        return;
    }
    let spans = [
        ("analysis", a.analysis.as_ref().map(|v| v.span())),
        ("method", a.method.as_ref().map(|v| v.span())),
        ("seed", a.seed.as_ref().map(|v| v.span())),
        (
            "vary",
            a.vary.as_ref().and_then(|v| v.first()).map(|v| v.span()),
        ),
        (
            "pi_limit_percent",
            a.pi_limit_percent.as_ref().map(|v| v.span()),
        ),
        ("ratio_limit", a.ratio_limit.as_ref().map(|v| v.span())),
    ];
    for (key, span) in spans {
        if let Some(span) = span {
            d.at(
                &span,
                format!("analysis '{name}': {key} belongs to a study analysis"),
            );
        }
    }
}

/// Validates the keys of a `kind = "study"` entry.
pub(crate) fn validate_study(
    spec: &ScenarioSpec,
    structure: Option<&StructureModel>,
    devices: &[ScenarioDevice],
    rotor_omega_rad_s: Option<f64>,
    a: &AnalysisSpec,
    name: &str,
    d: &mut Diagnostics,
) -> Option<StudySpec> {
    let before = d_count(d);
    let p = spec.plant.get_ref();
    let bare_structure = p.kind.get_ref() == "structure" && p.rotor.is_none() && p.flight.is_none();
    for (key, given) in [
        (
            "load_cases",
            a.load_cases
                .as_ref()
                .and_then(|v| v.first())
                .map(|v| v.span()),
        ),
        (
            "device_sets",
            a.device_sets
                .as_ref()
                .and_then(|v| v.first())
                .map(|v| v.span()),
        ),
    ] {
        if let Some(span) = given {
            d.at(
                &span,
                format!("analysis '{name}': a study takes its {key} from the analysis it runs (key `analysis`)"),
            );
        }
    }
    // The analysis run per sample.
    let wrapped = match &a.analysis {
        None => {
            d.at(
                &a.kind.span(),
                format!("analysis '{name}': a study needs analysis = \"NAME\", the harmonic or tune analysis run on each sample"),
            );
            None
        }
        Some(w) => {
            let found = spec
                .analyses
                .iter()
                .map(|x| x.get_ref())
                .find(|x| x.name.get_ref() == w.get_ref());
            match found {
                None => {
                    d.at(
                        &w.span(),
                        format!("analysis '{name}': no analysis named '{}'", w.get_ref()),
                    );
                    None
                }
                Some(x) => {
                    let kind = x.kind.get_ref().as_str();
                    let one = |v: &Option<Vec<Spanned<String>>>, all: usize| {
                        v.as_ref().map_or(all, Vec::len)
                    };
                    if kind != "harmonic" && kind != "tune" {
                        d.at(
                            &w.span(),
                            format!("analysis '{name}': '{}' is a {kind} analysis; a study runs a harmonic analysis, or a tune analysis to re-tune every sample", w.get_ref()),
                        );
                    } else if one(&x.load_cases, spec.load_cases.len()) != 1 {
                        d.at(
                            &w.span(),
                            format!("analysis '{name}': '{}' must run exactly one load case (give it load_cases = [\"…\"]): a study row holds one J", w.get_ref()),
                        );
                    } else if kind == "harmonic" && one(&x.device_sets, spec.device_sets.len()) != 1
                    {
                        d.at(
                            &w.span(),
                            format!("analysis '{name}': '{}' must compare exactly one device set (give it device_sets = [\"…\"]): a study row holds one J", w.get_ref()),
                        );
                    }
                    Some(w.get_ref().clone())
                }
            }
        }
    };
    let method = super::choice(
        a.method.as_ref(),
        "method",
        &[
            ("monte-carlo", SamplingMethod::MonteCarlo),
            ("latin-hypercube", SamplingMethod::LatinHypercube),
            ("grid", SamplingMethod::Grid),
        ],
        d,
    );
    let seed = match &a.seed {
        None => Some(0),
        Some(s) if *s.get_ref() >= 0 => Some(*s.get_ref() as u64),
        Some(s) => {
            d.at(
                &s.span(),
                format!(
                    "analysis '{name}': seed must be a non-negative integer, got {}",
                    s.get_ref()
                ),
            );
            None
        }
    };
    let limit = |v: &Option<Spanned<f64>>, key: &str, d: &mut Diagnostics| match v {
        Some(x) if !x.get_ref().is_finite() => {
            d.at(
                &x.span(),
                format!("analysis '{name}': {key} must be finite"),
            );
            None
        }
        Some(x) => Some(*x.get_ref()),
        None => None,
    };
    let pi_limit_percent = limit(&a.pi_limit_percent, "pi_limit_percent", d);
    let ratio_limit = limit(&a.ratio_limit, "ratio_limit", d);
    let entries = match &a.vary {
        Some(v) if !v.is_empty() => v.as_slice(),
        _ => {
            d.at(
                &a.kind.span(),
                format!("analysis '{name}': a study needs vary = [{{ target = \"…\", distribution = \"…\", … }}]"),
            );
            &[]
        }
    };
    let mut vary = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for e in entries {
        let e = e.get_ref();
        if !seen.insert(e.target.get_ref().clone()) {
            d.at(
                &e.target.span(),
                format!(
                    "analysis '{name}': target '{}' is varied twice",
                    e.target.get_ref()
                ),
            );
        }
        if let (Some(_), false) = (
            e.target.get_ref().strip_prefix("structure."),
            bare_structure,
        ) {
            d.at(
                &e.target.span(),
                format!("analysis '{name}': target '{}': structural targets need a plant that is the structure alone ([plant] kind = \"structure\" without [plant.rotor] or [plant.flight])", e.target.get_ref()),
            );
            continue;
        }
        if let Some(v) =
            validate_variable(e, structure, devices, rotor_omega_rad_s, method, name, d)
        {
            vary.push(v);
        }
    }
    let samples = match method {
        Some(SamplingMethod::Grid) => {
            if let Some(s) = &a.samples {
                d.at(
                    &s.span(),
                    format!("analysis '{name}': a grid study draws the product of its levels; samples belongs to monte-carlo and latin-hypercube"),
                );
            }
            let mut n: usize = 1;
            for v in &vary {
                n = n.saturating_mul(v.levels);
            }
            if n > MAX_STUDY_SAMPLES {
                d.at(
                    &a.kind.span(),
                    format!("analysis '{name}': the grid has {n} points (the product of the levels); at most {MAX_STUDY_SAMPLES}"),
                );
            }
            Some(n)
        }
        _ => {
            match &a.samples {
                None => {
                    d.at(
                    &a.kind.span(),
                    format!("analysis '{name}': a study needs samples = N (1 to {MAX_STUDY_SAMPLES})"),
                );
                    None
                }
                Some(s) if (1..=MAX_STUDY_SAMPLES as i64).contains(s.get_ref()) => {
                    Some(*s.get_ref() as usize)
                }
                Some(s) => {
                    d.at(
                    &s.span(),
                    format!("analysis '{name}': samples must be between 1 and {MAX_STUDY_SAMPLES}, got {}", s.get_ref()),
                );
                    None
                }
            }
        }
    };
    if d_count(d) != before {
        return None;
    }
    Some(StudySpec {
        analysis: wrapped?,
        method: method?,
        seed: seed?,
        samples: samples?,
        vary,
        pi_limit_percent,
        ratio_limit,
        bare_structure,
    })
}

fn d_count(d: &Diagnostics) -> usize {
    d.clone().into_items().len()
}

fn validate_variable(
    e: &VarySpec,
    structure: Option<&StructureModel>,
    devices: &[ScenarioDevice],
    rotor_omega_rad_s: Option<f64>,
    method: Option<SamplingMethod>,
    name: &str,
    d: &mut Diagnostics,
) -> Option<StudyVariable> {
    let t = e.target.get_ref();
    let tspan = e.target.span();
    let parts: Vec<&str> = t.split('.').collect();
    let mut factor = false;
    let target = match parts.as_slice() {
        ["rotor", "rpm"] => Some(StudyTarget::RotorRpm),
        ["device", dev, param @ ..] if !param.is_empty() => {
            let param = param.join(".");
            match devices.iter().position(|x| x.recipe.name == *dev) {
                None => {
                    d.at(
                        &tspan,
                        format!("analysis '{name}': target '{t}': no device named '{dev}'"),
                    );
                    None
                }
                Some(di) => {
                    let known = rotor_omega_rad_s
                        .and_then(|w| devices[di].recipe.parameters(w).ok())
                        .map(|ps| ps.iter().map(|p| p.name.clone()).collect::<Vec<_>>());
                    match known {
                        Some(ps) if !ps.contains(&param) => {
                            d.at(
                                &tspan,
                                format!(
                                    "analysis '{name}': target '{t}': device '{dev}' has no parameter '{param}' (it has {})",
                                    if ps.is_empty() { "none".to_string() } else { ps.join(", ") }
                                ),
                            );
                            None
                        }
                        _ => Some(StudyTarget::Device {
                            device: di,
                            parameter: param,
                        }),
                    }
                }
            }
        }
        ["occupant", dev, "mass_kg"] => match devices.iter().position(|x| x.recipe.name == *dev) {
            None => {
                d.at(
                    &tspan,
                    format!("analysis '{name}': target '{t}': no device named '{dev}'"),
                );
                None
            }
            Some(di)
                if devices[di]
                    .recipe
                    .descriptor()
                    .ok()
                    .and_then(|p| p.parameter(rotorvib_human::BODY_MASS_KEY))
                    .is_none() =>
            {
                d.at(
                    &tspan,
                    format!(
                        "analysis '{name}': target '{t}': device '{dev}' (preset '{}') is not an occupant",
                        devices[di].recipe.preset
                    ),
                );
                None
            }
            Some(di) => Some(StudyTarget::OccupantMass { device: di }),
        },
        ["structure", comp, kind, id, prop] => {
            factor = true;
            element_target(structure, comp, kind, id, prop, t, name, &tspan, d)
        }
        _ => {
            d.at(
                &tspan,
                format!("analysis '{name}': target '{t}' is not device.NAME.PARAMETER, occupant.NAME.mass_kg, rotor.rpm, structure.COMPONENT.(beam|rod|bushing).(ID|*).stiffness_factor or structure.COMPONENT.mass.(ID|*).mass_factor"),
            );
            None
        }
    };
    let num = |v: &Option<Spanned<f64>>, key: &str, d: &mut Diagnostics| -> Option<Option<f64>> {
        match v {
            None => Some(None),
            Some(x) if x.get_ref().is_finite() => Some(Some(*x.get_ref())),
            Some(x) => {
                d.at(
                    &x.span(),
                    format!("analysis '{name}': target '{t}': {key} must be finite"),
                );
                None
            }
        }
    };
    let (mean, sd, rsd) = (
        num(&e.mean, "mean", d)?,
        num(&e.sd, "sd", d)?,
        num(&e.relative_sd, "relative_sd", d)?,
    );
    let (lower, upper) = (num(&e.lower, "lower", d)?, num(&e.upper, "upper", d)?);
    let wrong = |key: &str,
                 span: Option<std::ops::Range<usize>>,
                 dist: &str,
                 d: &mut Diagnostics| {
        if let Some(span) = span {
            d.at(
                &span,
                format!("analysis '{name}': target '{t}': {key} belongs to a {dist} distribution"),
            );
        }
    };
    let distribution = match e.distribution.get_ref().as_str() {
        "normal" => {
            wrong("lower", e.lower.as_ref().map(|v| v.span()), "uniform", d);
            wrong("upper", e.upper.as_ref().map(|v| v.span()), "uniform", d);
            wrong(
                "relative_bounds",
                e.relative_bounds.as_ref().map(|v| v.span()),
                "uniform",
                d,
            );
            let sd = match (sd, rsd) {
                (Some(s), None) if s > 0.0 => Some(Spread::Absolute(s)),
                (None, Some(s)) if s > 0.0 && s <= 0.1 => Some(Spread::Relative(s)),
                (None, Some(s)) if s > 0.0 => {
                    // 8.3 standard deviations (the farthest draw) must stay above zero.
                    d.at(
                        &e.relative_sd.as_ref().expect("given").span(),
                        format!("analysis '{name}': target '{t}': relative_sd {s} is above 0.1: a draw 8 standard deviations out would be negative (use a uniform distribution for wide scatter)"),
                    );
                    None
                }
                (None, None) => {
                    d.at(&e.distribution.span(), format!("analysis '{name}': target '{t}': a normal distribution needs sd or relative_sd"));
                    None
                }
                (Some(_), Some(_)) => {
                    d.at(
                        &e.distribution.span(),
                        format!(
                            "analysis '{name}': target '{t}': give sd or relative_sd, not both"
                        ),
                    );
                    None
                }
                _ => {
                    d.at(&e.distribution.span(), format!("analysis '{name}': target '{t}': the standard deviation must be positive"));
                    None
                }
            };
            sd.map(|sd| StudyDistribution::Normal { mean, sd })
        }
        "uniform" => {
            wrong("mean", e.mean.as_ref().map(|v| v.span()), "normal", d);
            wrong("sd", e.sd.as_ref().map(|v| v.span()), "normal", d);
            wrong(
                "relative_sd",
                e.relative_sd.as_ref().map(|v| v.span()),
                "normal",
                d,
            );
            let bounds = match (lower, upper, &e.relative_bounds) {
                (Some(lo), Some(hi), None) => {
                    Some((Spread::Absolute(lo), Spread::Absolute(hi), lo < hi))
                }
                (None, None, Some(r)) => {
                    let v = r.get_ref();
                    if v.len() != 2 || !v.iter().all(|x| x.is_finite() && *x > -1.0) {
                        d.at(&r.span(), format!("analysis '{name}': target '{t}': relative_bounds must be [lo, hi], two finite fractions above -1 (e.g. [-0.05, 0.05])"));
                        None
                    } else {
                        Some((Spread::Relative(v[0]), Spread::Relative(v[1]), v[0] < v[1]))
                    }
                }
                (None, None, None) => {
                    d.at(&e.distribution.span(), format!("analysis '{name}': target '{t}': a uniform distribution needs lower and upper, or relative_bounds"));
                    None
                }
                _ => {
                    d.at(&e.distribution.span(), format!("analysis '{name}': target '{t}': give lower and upper, or relative_bounds, not a mix"));
                    None
                }
            };
            match bounds {
                Some((_, _, false)) => {
                    d.at(&e.distribution.span(), format!("analysis '{name}': target '{t}': the lower bound must lie below the upper"));
                    None
                }
                Some((lo, hi, true)) => {
                    let positive = |s: Spread| match s {
                        Spread::Absolute(x) => x > 0.0,
                        Spread::Relative(_) => true,
                    };
                    if factor && !positive(lo) {
                        d.at(&e.distribution.span(), format!("analysis '{name}': target '{t}': a factor's lower bound must be positive"));
                        None
                    } else {
                        Some(StudyDistribution::Uniform {
                            lower: lo,
                            upper: hi,
                        })
                    }
                }
                None => None,
            }
        }
        other => {
            d.at(
                &e.distribution.span(),
                format!("analysis '{name}': target '{t}': distribution '{other}' is not normal or uniform"),
            );
            None
        }
    };
    let levels = match (method, &e.levels) {
        (Some(SamplingMethod::Grid), None) => {
            d.at(&tspan, format!("analysis '{name}': target '{t}': a grid study needs levels = N (2 or more) for every quantity"));
            None
        }
        (Some(SamplingMethod::Grid), Some(l))
            if (2..=MAX_STUDY_SAMPLES as i64).contains(l.get_ref()) =>
        {
            Some(*l.get_ref() as usize)
        }
        (Some(SamplingMethod::Grid), Some(l)) => {
            d.at(&l.span(), format!("analysis '{name}': target '{t}': levels must be between 2 and {MAX_STUDY_SAMPLES}, got {}", l.get_ref()));
            None
        }
        (_, Some(l)) => {
            d.at(
                &l.span(),
                format!("analysis '{name}': target '{t}': levels belongs to a grid study"),
            );
            None
        }
        (_, None) => Some(1),
    };
    Some(StudyVariable {
        name: t.clone(),
        target: target?,
        distribution: distribution?,
        levels: levels?,
    })
}

#[allow(clippy::too_many_arguments)]
fn element_target(
    structure: Option<&StructureModel>,
    comp: &str,
    kind: &str,
    id: &str,
    prop: &str,
    t: &str,
    name: &str,
    tspan: &std::ops::Range<usize>,
    d: &mut Diagnostics,
) -> Option<StudyTarget> {
    let Some(s) = structure else {
        d.at(tspan, format!("analysis '{name}': target '{t}': structural targets need a structure plant ([plant] kind = \"structure\")"));
        return None;
    };
    let Some(ci) = s.components.iter().position(|c| c.component.name() == comp) else {
        d.at(
            tspan,
            format!(
                "analysis '{name}': target '{t}': the structure has no component '{comp}' (it has {})",
                s.components.iter().map(|c| c.component.name()).collect::<Vec<_>>().join(", ")
            ),
        );
        return None;
    };
    let Some(el) = &s.components[ci].elements else {
        d.at(tspan, format!("analysis '{name}': target '{t}': component '{comp}' is given by matrices; only finite elements can be scaled"));
        return None;
    };
    let (element, want, ids): (ElementKind, &str, Vec<u64>) = match kind {
        "beam" => (
            ElementKind::Beam,
            "stiffness_factor",
            el.beams.iter().map(|b| b.id).collect(),
        ),
        "rod" => (
            ElementKind::Rod,
            "stiffness_factor",
            el.rods.iter().map(|b| b.id).collect(),
        ),
        "bushing" => (
            ElementKind::Bushing,
            "stiffness_factor",
            el.bushings.iter().map(|b| b.id).collect(),
        ),
        "mass" => (
            ElementKind::Mass,
            "mass_factor",
            el.masses.iter().map(|b| b.id).collect(),
        ),
        other => {
            d.at(tspan, format!("analysis '{name}': target '{t}': element kind '{other}' is not beam, rod, bushing or mass"));
            return None;
        }
    };
    if prop != want {
        d.at(
            tspan,
            format!("analysis '{name}': target '{t}': a {kind} is scaled by {want}, not '{prop}'"),
        );
        return None;
    }
    let id = if id == "*" {
        if ids.is_empty() {
            d.at(
                tspan,
                format!("analysis '{name}': target '{t}': component '{comp}' has no {kind}"),
            );
            return None;
        }
        None
    } else {
        match id.parse::<u64>() {
            Ok(n) if ids.contains(&n) => Some(n),
            _ => {
                d.at(tspan, format!("analysis '{name}': target '{t}': component '{comp}' has no {kind} with id '{id}'"));
                return None;
            }
        }
    };
    Some(StudyTarget::Element {
        component: ci,
        element,
        id,
    })
}
