//! The tuning problem: devices attached to cached plant blocks, its evaluation with per-thread
//! scratch, and the search.

use super::*;
use faer::{Mat, c64};
use rotorvib_devices::Role;
use rotorvib_objective::optimize::{
    Bound, Bounds, GridSpacing, OptimizeError, minimize_scalar, multi_start,
};
use rotorvib_objective::{BandStatistic, PerformanceIndex, band_value, pi_percent};
use rotorvib_ss::{ClosureScratch, LoopCache, num};

/// Per-frequency data of a sample: the kernel's cached loop blocks (terminal rows converted to
/// displacement, `G_yw w` and `G_zw w` formed once per load case).
#[derive(Debug, Clone)]
pub(crate) struct Sample {
    point: SamplePoint,
    cache: LoopCache,
    index: Option<PerformanceIndex>,
}

#[derive(Debug, Clone)]
pub(crate) struct Scratch {
    kd: Vec<Mat<c64>>,
    closure: ClosureScratch,
    /// z of every case after the last closure, nz × cases.
    z: Vec<c64>,
    sample_j: Vec<f64>,
    /// g = [the variables' current values, the fixed parameters]: R's argument.
    g: Vec<f64>,
}

/// A tuning problem: cached plant blocks, load cases, devices, weights and variables.
///
/// ```
/// use faer::{mat, c64};
/// use rotorvib_assembly::tuning::*;
/// use rotorvib_devices::{SpringProps, TerminalAxis, Tma, TmaConfig};
/// use rotorvib_objective::{ParameterWeights, SensorWeights, optimize::*};
/// use rotorvib_ss::{Channel, FrequencyResponse, FrfOptions, Parallelism, Quantity, StateSpace};
/// // 1-DOF primary m = 1 kg, k = 1 N/m, c = 0.02 N s/m; load and absorber on the same mass.
/// let sys = StateSpace::new(
///     mat![[0.0, 1.0], [-1.0, -0.02]], mat![[0.0, 0.0], [1.0, 1.0]],
///     mat![[1.0, 0.0], [1.0, 0.0]], mat![[0.0, 0.0], [0.0, 0.0]],
///     vec![Channel::new("w", Quantity::Force), Channel::new("u", Quantity::Force)],
///     vec![Channel::new("z", Quantity::Displacement), Channel::new("y", Quantity::Displacement)],
/// ).unwrap();
/// let frf = FrequencyResponse::prepare(&sys, &FrfOptions::auto()).unwrap();
/// let part = LoopPartition::by_name(&sys, &["z"], &["y"], &["w"], &["u"]).unwrap();
/// let objective = TuningObjective::SingleFrequency { omega_rad_s: 2.0 };
/// let plant = PlantBlocks::evaluate(&sys, &frf, &part, &objective.omegas_rad_s().unwrap(), Parallelism::Sequential).unwrap();
/// let tma = Tma::new(TmaConfig { mass_kg: 0.1, spring: SpringProps::elastic(0.3), axis: TerminalAxis::Z }).unwrap();
/// let mut p = TuningProblem::new(TuningSetup {
///     plant, objective,
///     cases: vec![LoadCase { name: "hub".into(), weight: 1.0, load: vec![c64::new(1.0, 0.0)] }],
///     devices: vec![AttachedDevice { name: "tma".into(), device: Box::new(tma), terminal_rows: vec![0], force_columns: vec![0] }],
///     sensor_weights: SensorWeights::diagonal(&[1.0]).unwrap(),
///     sensor_filters: Vec::new(),
///     parameter_weights: ParameterWeights::zero(1),
///     variables: vec![TuningVariable { device: 0, parameter: "stiffness_n_per_m".into(), lower: 0.1, upper: 1.0,
///                                      start: None, scale: VariableScale::Logarithmic }],
///     fixed_parameters: Vec::new(),
/// }).unwrap();
/// let cfg = TuningConfig {
///     multi_start: MultiStartConfig { starts: 1, seed: 1, local: NelderMeadConfig::default() },
///     scalar: ScalarConfig { grid_points: 21, spacing: GridSpacing::Linear, x_tolerance: 1e-12, max_evaluations: 500 },
/// };
/// let r = p.tune(&cfg).unwrap();
/// // The undamped absorber blocks the mass at ω = √(k_a/m_a): k_a = 0.1·2² = 0.4 N/m.
/// assert!((r.optimum.values()[0] - 0.4).abs() < 1e-6 && r.pi_percent < -99.999);
/// assert_eq!(r.optimum.get("tma", "stiffness_n_per_m"), Some(r.optimum.values()[0]));
/// ```
#[derive(Debug)]
pub struct TuningProblem {
    samples: Vec<Sample>,
    statistic: BandStatistic,
    abscissae: Vec<f64>,
    devices: Vec<AttachedDevice>,
    /// Original rotor speed of each device that has the parameter.
    rotor_speed: Vec<Option<f64>>,
    /// The variables' start values, with the slots every vector of the problem shares.
    start: TunedParameters,
    j0: f64,
    scratch: Scratch,
}

impl TuningProblem {
    /// Validates the setup, precomputes `G_yw w`, `G_zw w` per case and sample, and J₀ with the
    /// fixtures in the loop.
    ///
    /// # Errors
    /// [`TuningError::MissingFrequency`] if a sample frequency has no cached blocks;
    /// [`TuningError::Shape`] for load vectors or weights of the wrong size;
    /// [`TuningError::BadTie`] for terminal ties out of range or of the wrong count;
    /// [`TuningError::BadVariable`] for an unknown device or parameter, a parameter that is not
    /// tunable, bounds outside its physical range or a start outside the bounds;
    /// [`TuningError::Baseline`] if the fixtures' loop fails at a sample;
    /// [`TuningError::Objective`] if J₀ is zero or a weight is invalid.
    pub fn new(setup: TuningSetup) -> Result<Self, TuningError> {
        let TuningSetup {
            plant,
            objective,
            cases,
            mut devices,
            sensor_weights,
            sensor_filters,
            parameter_weights,
            variables,
            fixed_parameters,
        } = setup;
        let points = objective.samples()?;
        let b0 = &plant.blocks[0];
        let (nz, nw, ny, nu) = (
            b0.gzw.nrows(),
            b0.gzw.ncols(),
            b0.gyu.nrows(),
            b0.gyu.ncols(),
        );
        if cases.is_empty() {
            return Err(TuningError::Shape("no load case given".into()));
        }
        for c in &cases {
            if c.load.len() != nw {
                return Err(TuningError::Shape(format!(
                    "load case '{}' has {} load phasors, the plant {nw} load inputs",
                    c.name,
                    c.load.len()
                )));
            }
        }
        if sensor_weights.len() != nz {
            return Err(TuningError::Shape(format!(
                "sensor weights cover {} outputs, the plant has {nz} performance outputs",
                sensor_weights.len()
            )));
        }
        if !sensor_filters.is_empty() && sensor_filters.len() != nz {
            return Err(TuningError::Shape(format!(
                "sensor frequency weightings cover {} outputs, the plant has {nz} performance outputs",
                sensor_filters.len()
            )));
        }
        if parameter_weights.len() != variables.len() + fixed_parameters.len() {
            return Err(TuningError::Shape(format!(
                "parameter weights cover {} parameters, {} tuning variables and {} fixed parameters are given",
                parameter_weights.len(),
                variables.len(),
                fixed_parameters.len()
            )));
        }
        for (d, dev) in devices.iter().enumerate() {
            let nt = dev.device.terminals().len();
            let bad = |reason: String| TuningError::BadTie {
                device: d,
                name: dev.name.clone(),
                reason,
            };
            if dev.terminal_rows.len() != nt || dev.force_columns.len() != nt {
                return Err(bad(format!(
                    "{nt} terminals, but {} terminal rows and {} force columns are tied",
                    dev.terminal_rows.len(),
                    dev.force_columns.len()
                )));
            }
            if let Some(&r) = dev.terminal_rows.iter().find(|&&r| r >= ny) {
                return Err(bad(format!(
                    "terminal row {r} does not exist (the plant has {ny} terminal outputs)"
                )));
            }
            if let Some(&c) = dev.force_columns.iter().find(|&&c| c >= nu) {
                return Err(bad(format!(
                    "force column {c} does not exist (the plant has {nu} device force inputs)"
                )));
            }
        }
        let mut slots = Vec::with_capacity(variables.len());
        let mut starts = Vec::with_capacity(variables.len());
        for v in &variables {
            let (slot, start) = resolve_variable(v, &devices)?;
            slots.push(slot);
            starts.push(start);
        }
        let start = TunedParameters::new(slots.into(), starts)?;
        for (v, x) in start.iter() {
            set_param(&mut devices, v.device, &v.parameter, x)?;
        }
        let rotor_speed = devices
            .iter()
            .map(|d| {
                d.device
                    .parameters()
                    .iter()
                    .find(|p| p.name == ROTOR_SPEED_PARAMETER)
                    .map(|p| p.value)
            })
            .collect();
        let n_cases = cases.len();
        let loads = Mat::from_fn(nw, n_cases, |j, c| cases[c].load[j]);
        let mut samples = Vec::with_capacity(points.len());
        let per_sample = matches!(objective, TuningObjective::Parameter { .. });
        if per_sample && plant.blocks.len() != points.len() {
            return Err(TuningError::Shape(format!(
                "{} parameter values for {} plant blocks",
                points.len(),
                plant.blocks.len()
            )));
        }
        for (ks, p) in points.iter().enumerate() {
            let k = if per_sample {
                ks
            } else {
                plant
                    .find(p.omega_rad_s)
                    .ok_or(TuningError::MissingFrequency {
                        omega_rad_s: p.omega_rad_s,
                    })?
            };
            let cache = LoopCache::new(
                &plant.blocks[k],
                &plant.terminals,
                loads.as_ref(),
                plant.omegas_rad_s[k],
            )?;
            samples.push(Sample {
                point: *p,
                cache,
                index: None,
            });
        }
        let scratch = Scratch {
            kd: devices
                .iter()
                .map(|d| {
                    let n = d.device.terminals().len();
                    Mat::zeros(n, n)
                })
                .collect(),
            closure: samples
                .first()
                .map(|s| ClosureScratch::for_cache(&s.cache))
                .unwrap_or_default(),
            z: vec![c64::new(0.0, 0.0); nz * n_cases],
            sample_j: vec![0.0; points.len()],
            g: start
                .values()
                .iter()
                .copied()
                .chain(fixed_parameters.iter().copied())
                .collect(),
        };
        let mut problem = TuningProblem {
            abscissae: points.iter().map(|p| p.abscissa).collect(),
            statistic: objective.statistic(),
            samples,
            devices,
            rotor_speed,
            start,
            j0: 0.0,
            scratch,
        };
        // J₀: fixtures in the loop, treatments removed, no parameter cost.
        let weights: Vec<f64> = cases.iter().map(|c| c.weight).collect();
        let mut j0_samples = Vec::with_capacity(problem.samples.len());
        for k in 0..problem.samples.len() {
            let omega = problem.samples[k].point.omega_rad_s;
            problem
                .close_sample(k, false)
                .map_err(|e| TuningError::Baseline {
                    omega_rad_s: omega,
                    source: Box::new(e),
                })?;
            let w_k = if sensor_filters.is_empty() {
                sensor_weights.clone()
            } else {
                sensor_weights.iso_weighted(&sensor_filters, omega)?
            };
            let index = PerformanceIndex::new_flat(
                w_k,
                parameter_weights.clone(),
                &weights,
                &problem.scratch.z,
            )?;
            j0_samples.push(index.j0());
            problem.samples[k].index = Some(index);
        }
        problem.restore_rotor_speed();
        problem.j0 = band_value(problem.statistic, &problem.abscissae, &j0_samples)?;
        Ok(problem)
    }

    /// J₀ of the problem (fixtures only).
    pub fn j0(&self) -> f64 {
        self.j0
    }

    /// The devices, with the parameters of the last evaluation (the optimum after
    /// [`TuningProblem::tune`]): for the closed-loop stability analysis.
    pub fn devices(&self) -> &[AttachedDevice] {
        &self.devices
    }

    /// Gives the devices back.
    pub fn into_devices(self) -> Vec<AttachedDevice> {
        self.devices
    }

    /// Per-sample J of the last evaluation, in sample order.
    pub fn sample_values(&self) -> &[f64] {
        &self.scratch.sample_j
    }

    /// The samples of the objective.
    pub fn sample_points(&self) -> Vec<SamplePoint> {
        self.samples.iter().map(|s| s.point).collect()
    }

    /// The start values of the variables, SI, each with its slot.
    pub fn start(&self) -> TunedParameters {
        self.start.clone()
    }

    /// The problem's variables with `values` (SI, in slot order).
    ///
    /// # Errors
    /// [`TuningError::Shape`] for a count mismatch; [`TuningError::BadVariable`] for a value
    /// outside its bounds.
    pub fn at(&self, values: &[f64]) -> Result<TunedParameters, TuningError> {
        self.start.with_values(values)
    }

    /// Mass of the treatments, kg, with the current parameters.
    pub fn added_mass_kg(&self) -> f64 {
        self.devices
            .iter()
            .filter(|d| d.device.role() == Role::Treatment)
            .map(|d| d.device.added_mass_kg())
            .sum()
    }

    /// Evaluates J, J₀ and PI with the variables set to `x`: each device parameter is
    /// updated in place, and the loop closed at every sample. Allocation-free after
    /// construction.
    ///
    /// # Errors
    /// [`TuningError::Shape`] for a vector of another problem's variables;
    /// [`TuningError::Device`] when a device rejects a value or is singular at a sample
    /// frequency; [`TuningError::Loop`].
    pub fn evaluate(&mut self, x: &TunedParameters) -> Result<Evaluation, TuningError> {
        if !x.same_slots(&self.start) {
            return Err(TuningError::Shape(format!(
                "the vector's variables ({}) are not the problem's ({})",
                labels(x),
                labels(&self.start)
            )));
        }
        self.scratch.g[..x.len()].copy_from_slice(x.values());
        self.evaluate_current()
    }

    /// As [`TuningProblem::evaluate`] with every treatment removed (fixtures kept) and no
    /// parameter cost: equals J₀, PI = 0.
    ///
    /// # Errors
    /// As [`TuningProblem::evaluate`].
    pub fn evaluate_without_treatments(&mut self) -> Result<Evaluation, TuningError> {
        let zeros = vec![0.0; self.scratch.g.len()];
        for k in 0..self.samples.len() {
            let r = self.close_sample(k, false);
            if let Err(e) = r {
                self.restore_rotor_speed();
                return Err(e);
            }
            let index = self.samples[k].index.as_ref().expect("built in new");
            self.scratch.sample_j[k] = index.evaluate_flat(&self.scratch.z, &zeros)?.sensor_part;
        }
        self.restore_rotor_speed();
        let j = band_value(self.statistic, &self.abscissae, &self.scratch.sample_j)?;
        Ok(Evaluation {
            j,
            j0: self.j0,
            pi_percent: pi_percent(j, self.j0),
        })
    }

    /// Closed-loop performance outputs z (nz per case, case after case) at sample `k` with the
    /// current parameters (treatments included).
    ///
    /// # Errors
    /// As [`TuningProblem::evaluate`]; [`TuningError::Shape`] for `k` out of range.
    pub fn closed_response(&mut self, k: usize) -> Result<Vec<c64>, TuningError> {
        if k >= self.samples.len() {
            return Err(TuningError::Shape(format!(
                "sample {k} does not exist ({} samples)",
                self.samples.len()
            )));
        }
        let r = self.close_sample(k, true);
        self.restore_rotor_speed();
        r?;
        Ok(self.scratch.z.clone())
    }

    fn evaluate_current(&mut self) -> Result<Evaluation, TuningError> {
        for (i, v) in self.start.slots().iter().enumerate() {
            set_param(&mut self.devices, v.device, &v.parameter, self.scratch.g[i])?;
        }
        let mut result = Ok(());
        for k in 0..self.samples.len() {
            if let Err(e) = self.close_sample(k, true) {
                result = Err(e);
                break;
            }
            let index = self.samples[k].index.as_ref().expect("built in new");
            self.scratch.sample_j[k] = index.evaluate_flat(&self.scratch.z, &self.scratch.g)?.j;
        }
        self.restore_rotor_speed();
        result?;
        let j = band_value(self.statistic, &self.abscissae, &self.scratch.sample_j)?;
        Ok(Evaluation {
            j,
            j0: self.j0,
            pi_percent: pi_percent(j, self.j0),
        })
    }

    fn restore_rotor_speed(&mut self) {
        if self
            .samples
            .iter()
            .all(|s| s.point.rotor_speed_rad_s.is_none())
        {
            return;
        }
        for (d, om) in self.rotor_speed.iter().enumerate() {
            if let Some(om) = om {
                // The value was accepted by the device when it was built.
                let _ = self.devices[d]
                    .device
                    .set_parameter(ROTOR_SPEED_PARAMETER, *om);
            }
        }
    }

    /// Closes the loop at sample `k` for every case with rotorvib-ss's kernel, writing z into
    /// the scratch.
    fn close_sample(&mut self, k: usize, treatments: bool) -> Result<(), TuningError> {
        let s = &self.samples[k];
        let omega = s.point.omega_rad_s;
        let sc = &mut self.scratch;
        let mut closing = s.cache.begin(&mut sc.closure);
        for (d, dev) in self.devices.iter_mut().enumerate() {
            if !treatments && dev.device.role() == Role::Treatment {
                continue;
            }
            if let (Some(om), Some(_)) = (s.point.rotor_speed_rad_s, self.rotor_speed[d]) {
                dev.device
                    .set_parameter(ROTOR_SPEED_PARAMETER, om)
                    .map_err(|source| TuningError::Device {
                        device: d,
                        name: dev.name.clone(),
                        source,
                    })?;
            }
            dev.device
                .dynamic_stiffness_into(omega, sc.kd[d].as_mut())
                .map_err(|source| TuningError::Device {
                    device: d,
                    name: dev.name.clone(),
                    source,
                })?;
            closing
                .add_device(sc.kd[d].as_ref(), &dev.terminal_rows, &dev.force_columns)
                .map_err(TuningError::Loop)?;
        }
        let view = closing.finish().map_err(TuningError::Loop)?;
        sc.z.copy_from_slice(view.z_all());
        Ok(())
    }

    /// Minimises the objective over the variables: one variable by grid scan + Brent, several by
    /// multi-start Nelder–Mead. The devices are left at the optimum.
    ///
    /// # Errors
    /// [`TuningError::Optimize`] for no variables or an invalid configuration;
    /// [`TuningError::NoFeasiblePoint`] if every evaluation failed; the optimum's own
    /// evaluation errors.
    pub fn tune(&mut self, config: &TuningConfig) -> Result<TuningReport, TuningError> {
        let n = self.start.len();
        if n == 0 {
            return Err(OptimizeError::NoParameters.into());
        }
        let start = self.start();
        let j_start = self.evaluate(&start).map(|e| e.j).unwrap_or(f64::INFINITY);
        let slots = start.shared_slots();
        let vars: &[ParameterSlot] = &slots;
        let mut failed = 0usize;
        let mut last_failure: Option<String> = None;
        let mut objective = |s: &[f64], this: &mut TuningProblem| -> f64 {
            // A cancelled run (crate::cancel) ends the search at once: the remaining evaluations
            // cost nothing and the run reports the cancellation, not this optimum.
            if crate::cancel::is_requested() {
                return f64::INFINITY;
            }
            for i in 0..n {
                this.scratch.g[i] = vars[i].to_physical(s[i]);
            }
            match this.evaluate_current() {
                Ok(e) => e.j,
                Err(e) => {
                    failed += 1;
                    last_failure = Some(e.to_string());
                    f64::INFINITY
                }
            }
        };
        let (s_best, evaluations, converged, method) = if n == 1 {
            let v = &vars[0];
            let mut cfg = config.scalar.clone();
            if v.scale == VariableScale::Logarithmic {
                cfg.spacing = GridSpacing::Linear;
            }
            let r = minimize_scalar(
                |s| objective(&[s], self),
                v.to_search(v.lower),
                v.to_search(v.upper),
                &cfg,
            )?;
            (
                vec![r.x],
                r.evaluations,
                r.converged,
                SearchMethod::ScalarBrent,
            )
        } else {
            let bounds = Bounds::new(
                vars.iter()
                    .map(|v| Bound::new(v.label(), v.to_search(v.lower), v.to_search(v.upper)))
                    .collect(),
            )?;
            let s0: Vec<f64> = start
                .iter()
                .map(|(v, x0)| {
                    let b = (v.to_search(v.lower), v.to_search(v.upper));
                    v.to_search(x0).clamp(b.0, b.1)
                })
                .collect();
            let r = multi_start(|s| objective(s, self), &s0, &bounds, &config.multi_start)?;
            (
                r.best.x,
                r.evaluations,
                r.best.converged,
                SearchMethod::NelderMead {
                    starts: config.multi_start.starts,
                },
            )
        };
        let x: Vec<f64> = vars
            .iter()
            .zip(&s_best)
            .map(|(v, &s)| v.to_physical(s))
            .collect();
        if failed >= evaluations {
            return Err(TuningError::NoFeasiblePoint {
                evaluations,
                last: last_failure.unwrap_or_default(),
            });
        }
        let optimum = TunedParameters::from_checked(slots.clone(), x);
        let e = self.evaluate(&optimum)?;
        Ok(TuningReport {
            optimum,
            start,
            j: e.j,
            j0: e.j0,
            pi_percent: e.pi_percent,
            j_start,
            added_mass_kg: self.added_mass_kg(),
            evaluations,
            failed_evaluations: failed,
            last_failure,
            converged,
            method,
        })
    }
}

pub(crate) fn set_param(
    devices: &mut [AttachedDevice],
    d: usize,
    name: &str,
    value: f64,
) -> Result<(), TuningError> {
    let dev = &mut devices[d];
    dev.device
        .set_parameter(name, value)
        .map_err(|source| TuningError::Device {
            device: d,
            name: dev.name.clone(),
            source,
        })
}

pub(crate) fn resolve_variable(
    v: &TuningVariable,
    devices: &[AttachedDevice],
) -> Result<(ParameterSlot, f64), TuningError> {
    let Some(dev) = devices.get(v.device) else {
        return Err(TuningError::BadVariable {
            variable: format!("#{}.{}", v.device, v.parameter),
            reason: format!(
                "device {} does not exist ({} devices)",
                v.device,
                devices.len()
            ),
        });
    };
    let label = format!("{}.{}", dev.name, v.parameter);
    let bad = |reason: String| TuningError::BadVariable {
        variable: label.clone(),
        reason,
    };
    let params = dev.device.parameters();
    let Some(p) = params.iter().find(|p| p.name == v.parameter) else {
        let known: Vec<&str> = params.iter().map(|p| p.name.as_str()).collect();
        return Err(bad(format!(
            "the device has no such parameter (known: {})",
            known.join(", ")
        )));
    };
    if !p.tunable {
        return Err(bad("the parameter is not tunable".into()));
    }
    if !(v.lower.is_finite() && v.upper.is_finite() && v.lower < v.upper) {
        return Err(bad(format!(
            "bounds [{}, {}] must be finite with lower < upper",
            num(v.lower),
            num(v.upper)
        )));
    }
    if !(p.bounds.contains(v.lower) && p.bounds.contains(v.upper)) {
        return Err(bad(format!(
            "bounds [{}, {}] leave the physical range [{}, {}]",
            num(v.lower),
            num(v.upper),
            num(p.bounds.min),
            num(p.bounds.max)
        )));
    }
    if v.scale == VariableScale::Logarithmic && v.lower <= 0.0 {
        return Err(bad(format!(
            "a logarithmic variable needs a positive lower bound, got {}",
            num(v.lower)
        )));
    }
    let start = v.start.unwrap_or(p.value);
    if !(start.is_finite() && start >= v.lower && start <= v.upper) {
        return Err(bad(format!(
            "start {} lies outside the bounds [{}, {}]",
            num(start),
            num(v.lower),
            num(v.upper)
        )));
    }
    Ok((
        ParameterSlot {
            device: v.device,
            device_name: dev.name.clone(),
            parameter: v.parameter.clone(),
            unit: p.unit,
            lower: v.lower,
            upper: v.upper,
            scale: v.scale,
        },
        start,
    ))
}

fn labels(x: &TunedParameters) -> String {
    if x.is_empty() {
        return "none".into();
    }
    x.slots()
        .iter()
        .map(ParameterSlot::label)
        .collect::<Vec<_>>()
        .join(", ")
}
