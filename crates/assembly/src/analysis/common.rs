//! What every analysis shares: the devices built once per run, the configurations (baseline and
//! device sets), the load vector, the sensor weights and the parameter cost.

use crate::diag::Diagnostics;
use crate::loops::LoopError;
use crate::model::{Analysis, LoadCase, Model};
use crate::run::*;
use crate::schema::AnalysisSpec;
use faer::c64;
use rotorvib_devices::{Device, PeriodicDevice};
use rotorvib_objective::SensorWeights;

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
            let err = |e: crate::devices::RecipeError| RunError::Objective {
                analysis: format!("device '{}'", d.recipe.name),
                reason: e.to_string(),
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

/// W at ω: each sensor's weight times |hᵢ(ω)|², hᵢ its ISO 2631-1 weighting (1 where none).
pub(crate) fn sensor_weights_at(
    model: &Model,
    omega_rad_s: f64,
    a: &Analysis,
) -> Result<SensorWeights, RunError> {
    let weights: Vec<f64> = model
        .sensors
        .iter()
        .map(|s| {
            s.weight
                * s.iso_weighting
                    .map_or(1.0, |w| w.filter().magnitude(omega_rad_s).powi(2))
        })
        .collect();
    SensorWeights::diagonal(&weights).map_err(|e| RunError::Objective {
        analysis: a.name.clone(),
        reason: e.to_string(),
    })
}

/// The parameter cost gᵀRg of the treatments `members` (diagonal R of `[objective]`), skipping
/// the entries `skip` says are charged elsewhere (the tuned variables).
pub(crate) fn parameter_cost(
    model: &Model,
    members: &[usize],
    device: impl Fn(usize) -> Option<Vec<rotorvib_devices::Parameter>>,
    skip: impl Fn(usize, &str) -> bool,
) -> f64 {
    model
        .parameter_costs
        .iter()
        .filter(|c| members.contains(&c.device) && !skip(c.device, &c.parameter))
        .filter_map(|c| {
            let params = device(c.device)?;
            let v = params.iter().find(|p| p.name == c.parameter)?.value;
            Some(c.weight * (v / c.reference).powi(2))
        })
        .sum()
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
                    p.get_ref()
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
