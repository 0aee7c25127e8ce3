//! What every analysis shares: the devices built once per run, the configurations (baseline and
//! device sets), the load vector, the sensor weights and the parameter cost.

use crate::diag::Diagnostics;
use crate::loops::LoopError;
use crate::model::{Analysis, LoadCase, Model};
use crate::run::*;
use crate::schema::AnalysisSpec;
use faer::c64;
use rotorvib_devices::{Device, PeriodicDevice};
use rotorvib_objective::{
    IndexValue, ObjectiveError, ParameterCost, ParameterWeights, SensorWeights, performance_index,
};

pub(crate) fn load_vector(lc: &LoadCase, m: usize) -> Vec<c64> {
    let mut w = vec![c64::new(0.0, 0.0); m];
    for &(i, a) in &lc.forces {
        w[i] += a;
    }
    w
}

/// The devices of a model, built once per run.
pub(crate) struct Built {
    /// Frequency-response devices (`None` at a periodic device's index).
    pub(crate) devices: Vec<Option<Box<dyn Device>>>,
    /// Periodic devices (`None` elsewhere).
    pub(crate) periodic: Vec<Option<Box<dyn PeriodicDevice>>>,
}

impl Built {
    pub(crate) fn new(model: &Model) -> Result<Self, RunError> {
        let mut out = Built {
            devices: Vec::new(),
            periodic: Vec::new(),
        };
        for d in &model.devices {
            let err = |source: crate::devices::RecipeError| RunError::Build {
                device: d.recipe.name.clone(),
                source: Box::new(source),
            };
            if d.periodic {
                out.devices.push(None);
                out.periodic.push(Some(
                    d.recipe
                        .build_periodic(model.rotor.omega_rad_s)
                        .map_err(err)?,
                ));
            } else {
                out.devices
                    .push(Some(d.recipe.build(model.rotor.omega_rad_s).map_err(err)?));
                out.periodic.push(None);
            }
        }
        Ok(out)
    }

    /// The frequency-response devices among `members` (configurations keep periodic ones apart).
    pub(crate) fn refs(&self, members: &[usize]) -> Vec<(usize, &dyn Device)> {
        members
            .iter()
            .filter_map(|&i| self.devices[i].as_deref().map(|d| (i, d)))
            .collect()
    }

    /// A frequency-response device of a configuration's `members` (never a periodic one).
    pub(crate) fn lti(&self, i: usize) -> &dyn Device {
        self.devices[i]
            .as_deref()
            .expect("configuration members are frequency-response devices")
    }

    pub(crate) fn added_mass_kg(&self, i: usize) -> f64 {
        match (&self.devices[i], &self.periodic[i]) {
            (Some(d), _) => d.added_mass_kg(),
            (_, Some(p)) => p.added_mass_kg(),
            _ => 0.0,
        }
    }

    pub(crate) fn parameters(&self, i: usize) -> Vec<rotorvib_devices::Parameter> {
        match (&self.devices[i], &self.periodic[i]) {
            (Some(d), _) => d.parameters(),
            (_, Some(p)) => p.parameters(),
            _ => Vec::new(),
        }
    }
}

/// One configuration of an analysis: the baseline (fixtures only) or fixtures + a device set.
pub(crate) struct Config {
    pub(crate) label: Vec<String>,
    /// Fixtures and frequency-response treatments: closed as K(ω).
    pub(crate) members: Vec<usize>,
    /// Every treatment of the set (added mass, parameters).
    pub(crate) treatments: Vec<usize>,
    /// The set's periodic device, closed by harmonic balance on the loop of `members`.
    pub(crate) periodic: Option<usize>,
}

pub(crate) fn configs(model: &Model, a: &Analysis) -> (Config, Vec<Config>) {
    let fixtures = model.fixtures();
    let base = Config {
        label: Vec::new(),
        members: fixtures.clone(),
        treatments: Vec::new(),
        periodic: None,
    };
    let sets = a
        .device_sets
        .iter()
        .map(|&si| {
            let set = &model.device_sets[si];
            let mut members = fixtures.clone();
            members.extend(set.members.iter().filter(|&&i| !model.devices[i].periodic));
            Config {
                periodic: set
                    .members
                    .iter()
                    .copied()
                    .find(|&i| model.devices[i].periodic),
                label: set
                    .members
                    .iter()
                    .map(|&i| model.devices[i].recipe.name.clone())
                    .collect(),
                members,
                treatments: set.members.clone(),
            }
        })
        .collect();
    (base, sets)
}

pub(crate) fn loop_err(a: &Analysis, e: LoopError) -> RunError {
    RunError::Loop {
        analysis: a.name.clone(),
        source: e,
    }
}

/// The diagonal of W at ω: each sensor's weight times |hᵢ(ω)|², hᵢ its ISO 2631-1 weighting
/// (1 where none).
pub(crate) fn sensor_weight_diagonal(model: &Model, omega_rad_s: f64) -> Vec<f64> {
    model
        .sensors
        .iter()
        .map(|s| {
            s.weight
                * s.iso_weighting
                    .map_or(1.0, |w| w.filter().magnitude(omega_rad_s).powi(2))
        })
        .collect()
}

/// W at ω: each sensor's weight times |hᵢ(ω)|², hᵢ its ISO 2631-1 weighting (1 where none).
pub(crate) fn sensor_weights_at(
    model: &Model,
    omega_rad_s: f64,
    a: &Analysis,
) -> Result<SensorWeights, RunError> {
    SensorWeights::diagonal(&sensor_weight_diagonal(model, omega_rad_s))
        .map_err(|source| objective_err(a, source))
}

pub(crate) fn objective_err(a: &Analysis, source: ObjectiveError) -> RunError {
    RunError::Objective {
        analysis: a.name.clone(),
        source: Box::new(source),
    }
}

/// The parameter term of J for the treatments `members`: the `[objective]` parameter costs that
/// make a diagonal R (R_ii = weight/reference²) and g, the values of those parameters (SI) that
/// `device` reports, in the same order. Costs whose `skip` is true are left out (the tuned
/// variables, which the tuning problem puts first in its own g).
pub(crate) fn parameter_term(
    model: &Model,
    members: &[usize],
    device: impl Fn(usize) -> Option<Vec<rotorvib_devices::Parameter>>,
    skip: impl Fn(usize, &str) -> bool,
) -> (Vec<ParameterCost>, Vec<f64>) {
    let mut costs = Vec::new();
    let mut g = Vec::new();
    for c in &model.parameter_costs {
        if !members.contains(&c.device) || skip(c.device, &c.parameter) {
            continue;
        }
        let Some(params) = device(c.device) else {
            continue;
        };
        let Some(p) = params.iter().find(|p| p.name == c.parameter) else {
            continue;
        };
        costs.push(ParameterCost {
            name: format!("{}.{}", model.devices[c.device].recipe.name, c.parameter),
            weight: c.weight,
            reference: c.reference,
        });
        g.push(p.value);
    }
    (costs, g)
}

/// gᴴRg of the treatments `members` (the `[objective]` parameter costs, skipping those `skip`
/// marks), evaluated by rotorvib-objective's [`ParameterWeights`]; 0 where no cost applies.
pub(crate) fn parameter_cost(
    model: &Model,
    a: &Analysis,
    members: &[usize],
    device: impl Fn(usize) -> Option<Vec<rotorvib_devices::Parameter>>,
    skip: impl Fn(usize, &str) -> bool,
) -> Result<f64, RunError> {
    let (costs, g) = parameter_term(model, members, device, skip);
    if costs.is_empty() {
        return Ok(0.0);
    }
    rotorvib_objective::ParameterWeights::diagonal(&costs)
        .and_then(|r| r.quadratic_form(&g))
        .map_err(|source| objective_err(a, source))
}

/// J, J₀ and PI of one configuration at one load case (rotorvib-objective's
/// [`performance_index`]): `z0` the sensors' nominal phasors, `z` those with the configuration's
/// devices, W the sensor weights at the load frequency and the configuration's parameter term.
pub(crate) fn index_of(
    model: &Model,
    a: &Analysis,
    built: &Built,
    treatments: &[usize],
    w: &SensorWeights,
    z0: &[c64],
    z: &[c64],
) -> Result<IndexValue, RunError> {
    let (costs, g) = parameter_term(
        model,
        treatments,
        |i| Some(built.parameters(i)),
        |_, _| false,
    );
    let r = ParameterWeights::diagonal(&costs).map_err(|source| objective_err(a, source))?;
    performance_index(w, &r, &[1.0], z0, z, &g).map_err(|source| objective_err(a, source))
}

pub(crate) fn band_fraction(a: &AnalysisSpec, name: &str, d: &mut Diagnostics) -> Option<f64> {
    match &a.speed_band_percent {
        None => Some(0.05),
        Some(p) if p.get_ref().is_finite() && *p.get_ref() > 0.0 && *p.get_ref() < 100.0 => {
            Some(p.get_ref() / 100.0)
        }
        Some(p) => {
            d.at(
                &p.span(),
                format!(
                    "analysis '{name}': speed_band_percent must lie in (0, 100), got {}",
                    rotorvib_ss::num(*p.get_ref())
                ),
            );
            None
        }
    }
}

pub(crate) fn sample_count(a: &AnalysisSpec, name: &str, d: &mut Diagnostics) -> Option<usize> {
    match &a.samples {
        None => Some(11),
        Some(p) if (2..=10_000).contains(p.get_ref()) => Some(*p.get_ref() as usize),
        Some(p) => {
            d.at(
                &p.span(),
                format!(
                    "analysis '{name}': samples must be between 2 and 10000, got {}",
                    p.get_ref()
                ),
            );
            None
        }
    }
}
