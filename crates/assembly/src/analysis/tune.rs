//! The `tune` and `robust-tune` analyses: device parameters tuned on J at the load frequency, or
//! on its worst case or mean over a rotor-speed band or a family's parameter values.

use super::*;
use crate::model::{Analysis, AnalysisKind, LoadCase, Model};
use crate::run::*;
use rotorvib_io::{CsvCell, CsvTable};
use rotorvib_objective::ParameterWeights;
use rotorvib_objective::SensorWeights;
use rotorvib_ss::{FrequencyResponse, Quantity, num};
use serde::Serialize;

/// The `robust-tune` kind in the registry.
pub(crate) const ROBUST_KIND: AnalysisKindInfo = AnalysisKindInfo {
    name: "robust-tune",
    help: "tune on the worst case (or mean) of J over Ω₀(1 ± δ); keys: as tune, plus speed_band_percent (5), samples (11), statistic (worst|mean); or over = \"parameter\" with values (a family plant's parameter)",
    validate,
};

/// The `tune` kind in the registry.
pub(crate) const KIND: AnalysisKindInfo = AnalysisKindInfo {
    name: "tune",
    help: "tune device parameters on J at the load frequency; keys: device_set, tune = [{ device, parameter, lower, upper, start, scale }], load_cases, starts",
    validate,
};

/// The result of a tuning study.
#[derive(Debug, Clone, Serialize)]
pub struct TuningSummary {
    /// The tuned device set.
    pub device_set: String,
    /// `single-frequency` or `rotor-speed-band` with its half-width and statistic.
    pub objective: String,
    /// The optimum.
    pub parameters: Vec<TunedValue>,
    /// J at the optimum (for a band: its worst case or mean).
    pub j: f64,
    /// J₀ (same statistic, nominal plant with fixtures).
    pub j0: f64,
    /// J at the start.
    pub j_start: f64,
    /// PI at the optimum, percent.
    pub pi_percent: f64,
    /// Mass added by the set's treatments, kg.
    pub added_mass_kg: f64,
    /// Objective evaluations.
    pub evaluations: usize,
    /// Evaluations that failed (ill-posed loop, singular device) and were skipped.
    pub failed_evaluations: usize,
    /// Whether the search converged.
    pub converged: bool,
    /// The search method: `grid scan and Brent` (one variable) or `bounded Nelder-Mead, N
    /// starts`.
    pub method: String,
}

/// One tuned parameter.
#[derive(Debug, Clone, Serialize)]
pub struct TunedValue {
    /// Device.
    pub device: String,
    /// Parameter.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Optimum.
    pub value: f64,
    /// Start.
    pub start: f64,
    /// Bounds.
    pub lower: f64,
    /// Bounds.
    pub upper: f64,
}

pub(crate) fn tune(
    model: &Model,
    a: &Analysis,
    t: &crate::model::TuneSpec,
    frf: &FrequencyResponse,
    built: &mut Built,
    opts: &RunOptions,
    report: &mut Vec<crate::run::ReportItem>,
) -> Result<(TuningSummary, CsvTable), RunError> {
    use crate::tuning::{
        AttachedDevice, LoadCase as TLoad, LoopPartition, PlantBlocks, RotorSpeedBand,
        TuningConfig, TuningObjective, TuningProblem, TuningSetup, TuningVariable,
    };
    use rotorvib_objective::optimize::{
        GridSpacing, MultiStartConfig, NelderMeadConfig, ScalarConfig,
    };
    let terr = |source: crate::tuning::TuningError| RunError::Tuning {
        analysis: a.name.clone(),
        source: Box::new(source),
    };
    let set = &model.device_sets[t.set];
    let mut members = model.fixtures();
    members.extend(&set.members);
    let layout = crate::loops::Layout::new(model, &members);
    let m = model.plant.n_inputs();
    let map = SensorMap::new(model);
    let sensor_rows: Vec<usize> = map.rows().to_vec();
    let partition = LoopPartition {
        z_outputs: sensor_rows.clone(),
        y_outputs: layout.y_outputs.clone(),
        w_inputs: (0..m).collect(),
        u_inputs: layout.u_inputs.clone(),
    };
    let omega0 = model.load_cases[a.load_cases[0]].omega_rad_s;
    let objective = match (&t.over_parameter, t.robust) {
        (Some((values, worst)), _) => TuningObjective::Parameter {
            values: values.clone(),
            omega_rad_s: omega0,
            statistic: if *worst {
                rotorvib_objective::BandStatistic::WorstCase
            } else {
                rotorvib_objective::BandStatistic::Mean
            },
        },
        (None, robust) => match robust {
            None => TuningObjective::SingleFrequency {
                omega_rad_s: omega0,
            },
            Some((h, n, worst)) => TuningObjective::RotorSpeed(RotorSpeedBand {
                nominal_rad_s: model.rotor.omega_rad_s,
                relative_halfwidth: h,
                harmonic: omega0 / model.rotor.omega_rad_s,
                samples: n,
                statistic: if worst {
                    rotorvib_objective::BandStatistic::WorstCase
                } else {
                    rotorvib_objective::BandStatistic::Mean
                },
            }),
        },
    };
    let plant = match &t.over_parameter {
        None => {
            let omegas = objective.omegas_rad_s().map_err(terr)?;
            PlantBlocks::evaluate(&model.plant, frf, &partition, &omegas, opts.parallelism)
                .map_err(terr)?
        }
        Some((values, _)) => {
            // One plant per parameter value, interpolated from the family at ω₀.
            let family = model.family.as_ref().expect("validated: a family plant");
            let rows: Vec<usize> = partition
                .z_outputs
                .iter()
                .chain(&partition.y_outputs)
                .copied()
                .collect();
            let cols: Vec<usize> = partition
                .w_inputs
                .iter()
                .chain(&partition.u_inputs)
                .copied()
                .collect();
            let terminals: Vec<Quantity> = partition
                .y_outputs
                .iter()
                .map(|&o| model.plant.outputs()[o].quantity)
                .collect();
            let mut blocks = Vec::with_capacity(values.len());
            for &v in values {
                let g = family
                    .frequency_response(v, &[omega0], &model.family_eval)
                    .map_err(|source| RunError::Family {
                        analysis: a.name.clone(),
                        source: Box::new(source),
                    })?;
                for w in &g.warnings {
                    report.push(crate::run::ReportItem::Warning {
                        analysis: Some(a.name.clone()),
                        message: format!("at {} = {}: {w}", family.parameter(), num(v)),
                    });
                }
                let sub = faer::Mat::from_fn(rows.len(), cols.len(), |i, j| {
                    g.value[0][(rows[i], cols[j])]
                });
                blocks.push(rotorvib_ss::LoopBlocks::split(
                    sub.as_ref(),
                    partition.z_outputs.len(),
                    partition.w_inputs.len(),
                ));
            }
            PlantBlocks::from_blocks(vec![omega0; values.len()], blocks, terminals).map_err(terr)?
        }
    };
    // The run's own devices (built once from the recipes) go into the problem, are updated in
    // place by the search, and come back at the optimum.
    let mut devices = Vec::new();
    for (di, ty, tu) in &layout.terminals {
        devices.push(AttachedDevice {
            name: model.devices[*di].recipe.name.clone(),
            device: built.devices[*di]
                .take()
                .expect("loop members are frequency-response devices, built once per run"),
            terminal_rows: ty.clone(),
            force_columns: tu.clone(),
        });
    }
    // Body-part sensors: the cached blocks' performance rows become the sensors, L(ω) G_zw and
    // L(ω) G_zu (the fixtures, whose internal motion L holds, are never tuned).
    let plant = if map.is_identity() {
        plant
    } else {
        let dev = |di: usize| -> &dyn rotorvib_devices::Device {
            let k = layout
                .terminals
                .iter()
                .position(|(i, _, _)| *i == di)
                .expect("fixtures are in the loop");
            devices[k].device.as_ref()
        };
        let mut mapped = Vec::with_capacity(plant.blocks().len());
        for (b, &om) in plant.blocks().iter().zip(plant.omegas_rad_s()) {
            let l = map.matrix(model, a, dev, om)?;
            mapped.push(rotorvib_ss::LoopBlocks {
                gzw: &l * &b.gzw,
                gzu: &l * &b.gzu,
                gyw: b.gyw.clone(),
                gyu: b.gyu.clone(),
            });
        }
        PlantBlocks::from_blocks(
            plant.omegas_rad_s().to_vec(),
            mapped,
            plant.terminals().to_vec(),
        )
        .map_err(terr)?
    };
    let variables = t
        .variables
        .iter()
        .map(|v| TuningVariable {
            device: layout
                .terminals
                .iter()
                .position(|(i, _, _)| *i == v.device)
                .expect("tuned devices are in the loop"),
            parameter: v.parameter.clone(),
            lower: v.lower,
            upper: v.upper,
            start: v.start,
            scale: v.scale,
        })
        .collect();
    let nc = a.load_cases.len() as f64;
    let cases = a
        .load_cases
        .iter()
        .map(|&i| TLoad {
            name: model.load_cases[i].name.clone(),
            weight: 1.0 / nc,
            load: load_vector(&model.load_cases[i], m),
        })
        .collect();
    let weights: Vec<f64> = model.sensors.iter().map(|s| s.weight).collect();
    let oerr = |source| objective_err(a, source);
    // R over g = [tuned variables, costed parameters of the set that are not tuned]; the latter
    // are constant over the search.
    let tuned_cost = |di: usize, p: &str| {
        model
            .parameter_costs
            .iter()
            .find(|c| c.device == di && c.parameter == p)
    };
    let mut costs: Vec<rotorvib_objective::ParameterCost> = t
        .variables
        .iter()
        .map(|v| {
            let c = tuned_cost(v.device, &v.parameter);
            rotorvib_objective::ParameterCost {
                name: format!("{}.{}", model.devices[v.device].recipe.name, v.parameter),
                weight: c.map_or(0.0, |c| c.weight),
                reference: c.map_or(1.0, |c| c.reference),
            }
        })
        .collect();
    let is_tuned = |di: usize, p: &str| {
        t.variables
            .iter()
            .any(|v| v.device == di && v.parameter == p)
    };
    let (fixed_costs, fixed_parameters) = parameter_term(
        model,
        &set.members,
        |i| {
            let k = layout.terminals.iter().position(|(d, _, _)| *d == i)?;
            Some(devices[k].device.parameters())
        },
        is_tuned,
    );
    costs.extend(fixed_costs);
    let sensor_filters = if model.sensors.iter().any(|s| s.iso_weighting.is_some()) {
        model
            .sensors
            .iter()
            .map(|s| s.iso_weighting.map(|w| w.filter()))
            .collect()
    } else {
        Vec::new()
    };
    let setup = TuningSetup {
        plant,
        objective,
        cases,
        devices,
        sensor_weights: SensorWeights::diagonal(&weights).map_err(oerr)?,
        sensor_filters,
        parameter_weights: ParameterWeights::diagonal(&costs).map_err(oerr)?,
        variables,
        fixed_parameters,
    };
    let mut problem = TuningProblem::new(setup).map_err(terr)?;
    let config = TuningConfig {
        multi_start: MultiStartConfig {
            starts: t.starts,
            seed: 20_261_213,
            local: NelderMeadConfig {
                max_evaluations: NELDER_MEAD_EVALUATIONS as usize,
                ..NelderMeadConfig::default()
            },
        },
        scalar: ScalarConfig {
            grid_points: 61,
            spacing: GridSpacing::Linear,
            x_tolerance: 1e-10,
            max_evaluations: SCALAR_EVALUATIONS as usize,
        },
    };
    let report = problem.tune(&config).map_err(terr)?;
    for ((di, ..), d) in layout.terminals.iter().zip(problem.into_devices()) {
        built.devices[*di] = Some(d.device);
    }
    let parameters: Vec<TunedValue> = report
        .parameters()
        .iter()
        .map(|p| TunedValue {
            device: p.device_name.clone(),
            name: p.name.clone(),
            unit: p.unit.to_string(),
            value: p.value,
            start: p.start,
            lower: p.lower,
            upper: p.upper,
        })
        .collect();
    let mut table = CsvTable::new([
        "device",
        "parameter",
        "unit",
        "start",
        "optimum",
        "lower",
        "upper",
    ]);
    for p in &parameters {
        table.rows.push(vec![
            CsvCell::Text(p.device.clone()),
            CsvCell::Text(p.name.clone()),
            CsvCell::Text(p.unit.clone()),
            CsvCell::Real(p.start),
            CsvCell::Real(p.value),
            CsvCell::Real(p.lower),
            CsvCell::Real(p.upper),
        ]);
    }
    let objective = match (&t.over_parameter, t.robust) {
        (Some((values, worst)), _) => format!(
            "parameter {} over {} values in [{}, {}] ({})",
            model.family.as_ref().map_or("", |f| f.parameter()),
            values.len(),
            num(values.first().copied().unwrap_or(f64::NAN)),
            num(values.last().copied().unwrap_or(f64::NAN)),
            if *worst { "worst case" } else { "mean" }
        ),
        (None, robust) => match robust {
            None => "single-frequency".to_string(),
            Some((h, n, worst)) => format!(
                "rotor-speed-band ±{:.1} % ({n} speeds, {})",
                h * 100.0,
                if worst { "worst case" } else { "mean" }
            ),
        },
    };
    Ok((
        TuningSummary {
            device_set: set.name.clone(),
            objective,
            parameters,
            j: report.j,
            j0: report.j0,
            j_start: report.j_start,
            pi_percent: report.pi_percent,
            added_mass_kg: report.added_mass_kg,
            evaluations: report.evaluations,
            failed_evaluations: report.failed_evaluations,
            converged: report.converged,
            method: match report.method {
                crate::tuning::SearchMethod::ScalarBrent => "grid scan and Brent".into(),
                crate::tuning::SearchMethod::NelderMead { starts } => {
                    format!("bounded Nelder-Mead, {starts} starts")
                }
            },
        },
        table,
    ))
}

/// The kind's own keys, validated.
pub(crate) fn validate(
    cx: &KindCx<'_>,
    a: &AnalysisSpec,
    name: &str,
    d: &mut Diagnostics,
) -> Option<AnalysisKind> {
    let KindCx {
        spec,
        loads,
        load_cases,
        sets,
        devices,
        ..
    } = *cx;
    validate_tune(spec, a, name, loads, load_cases, sets, devices, d)
}

/// The most closed-loop solves a tuning may need in the worst case: points of its objective
/// (rotor speeds or parameter values; 1 for a single frequency) × load cases × J evaluations the
/// search may make ((starts + 1) × [`NELDER_MEAD_EVALUATIONS`] for several variables, with one
/// start 1 × …; [`SCALAR_EVALUATIONS`] for one variable). 10⁸ solves of a small plant take minutes; more is a typing
/// slip in `samples`, `starts` or `values`, refused at `check` with the line of the count.
pub const TUNING_SOLVE_BUDGET: u64 = 100_000_000;

/// The J evaluations one bounded Nelder–Mead search may make (each start, and the search that
/// confirms the best start).
pub const NELDER_MEAD_EVALUATIONS: u64 = 20_000;

/// The J evaluations the one-variable search (grid scan and Brent) may make.
pub const SCALAR_EVALUATIONS: u64 = 2_000;

/// Refuses a tuning whose worst-case work exceeds [`TUNING_SOLVE_BUDGET`], at the line of the
/// count that makes it (`samples`, `values` or `starts`, else the analysis's `kind`).
#[allow(clippy::too_many_arguments)]
fn tuning_budget(
    a: &AnalysisSpec,
    name: &str,
    (speeds, values): (Option<usize>, Option<usize>),
    cases: usize,
    variables: usize,
    starts: usize,
    d: &mut Diagnostics,
) {
    let points = speeds.or(values).unwrap_or(1) as u64;
    let (search, evaluations) = if variables > 1 {
        // Each start runs one bounded search, and with several starts one more confirms the best.
        let runs = if starts > 1 { starts + 1 } else { 1 };
        (
            format!(
                "{runs} search{} ({starts} start{}{}) × {NELDER_MEAD_EVALUATIONS} evaluations",
                if runs == 1 { "" } else { "es" },
                if starts == 1 { "" } else { "s" },
                if starts > 1 {
                    " and a confirming one"
                } else {
                    ""
                }
            ),
            runs as u64 * NELDER_MEAD_EVALUATIONS,
        )
    } else {
        (
            format!("{SCALAR_EVALUATIONS} evaluations"),
            SCALAR_EVALUATIONS,
        )
    };
    let cases = cases.max(1) as u64;
    let solves = points.saturating_mul(cases).saturating_mul(evaluations);
    if solves <= TUNING_SOLVE_BUDGET {
        return;
    }
    let (what, span) = if let (Some(_), Some(s)) = (speeds, &a.samples) {
        (format!("{points} rotor speeds"), s.span())
    } else if let (Some(_), Some(v)) = (values, &a.values) {
        (format!("{points} parameter values"), v.span())
    } else if let (true, Some(s)) = (variables > 1, &a.starts) {
        (
            format!("{points} point{}", if points == 1 { "" } else { "s" }),
            s.span(),
        )
    } else {
        (
            format!("{points} point{}", if points == 1 { "" } else { "s" }),
            a.kind.span(),
        )
    };
    d.at(
        &span,
        format!(
            "analysis '{name}': {what} × {cases} load case{} × {search} = {} closed-loop solves in the worst case, more than the budget of {} (lower samples, values or starts)",
            if cases == 1 { "" } else { "s" },
            rotorvib_ss::num(solves as f64),
            rotorvib_ss::num(TUNING_SOLVE_BUDGET as f64),
        ),
    );
}

#[allow(clippy::too_many_arguments)]
pub(crate) fn validate_tune(
    spec: &ScenarioSpec,
    a: &AnalysisSpec,
    name: &str,
    loads: &[LoadCase],
    load_cases: &[usize],
    sets: &[DeviceSet],
    devices: &[ScenarioDevice],
    d: &mut Diagnostics,
) -> Option<AnalysisKind> {
    let robust = a.kind.get_ref() == "robust-tune";
    if spec.load_cases.is_empty() {
        d.at(
            &a.kind.span(),
            format!("analysis '{name}': tuning needs [[load_cases]]"),
        );
    }
    let freqs: Vec<f64> = load_cases.iter().map(|&i| loads[i].omega_rad_s).collect();
    if freqs
        .windows(2)
        .any(|w| (w[0] - w[1]).abs() > 1e-9 * w[0].abs())
    {
        d.at(&a.kind.span(), format!("analysis '{name}': the tuned load cases must share one frequency (run one tuning per frequency)"));
    }
    let set = match &a.device_set {
        Some(s) => {
            let i = sets.iter().position(|x| x.name == *s.get_ref());
            if i.is_none() {
                d.at(
                    &s.span(),
                    format!("analysis '{name}': no device set named '{}'", s.get_ref()),
                );
            }
            i
        }
        None if sets.is_empty() => {
            d.at(
                &a.kind.span(),
                format!("analysis '{name}': there is no device set to tune"),
            );
            None
        }
        None => Some(0),
    };
    let Some(vars) = &a.tune else {
        d.at(&a.kind.span(), format!("analysis '{name}': give the variables: tune = [{{ device, parameter, lower, upper }}, …]"));
        return None;
    };
    let mut variables = Vec::new();
    for v in vars {
        let v = v.get_ref();
        let dev = devices
            .iter()
            .position(|x| x.recipe.name == *v.device.get_ref());
        let Some(di) = dev else {
            // A device that exists but failed its own validation was reported there.
            if !spec
                .devices
                .iter()
                .any(|x| x.get_ref().name.get_ref() == v.device.get_ref())
            {
                d.at(
                    &v.device.span(),
                    format!(
                        "analysis '{name}': no device named '{}'",
                        v.device.get_ref()
                    ),
                );
            }
            continue;
        };
        if let Some(si) = set
            && !sets[si].members.contains(&di)
        {
            d.at(
                &v.device.span(),
                format!(
                    "analysis '{name}': device '{}' is not a treatment of the tuned set",
                    v.device.get_ref()
                ),
            );
        }
        let (lo, hi) = (*v.lower.get_ref(), *v.upper.get_ref());
        let log = match v.scale.as_ref().map(|s| s.get_ref().as_str()) {
            None | Some("log") => true,
            Some("linear") => false,
            Some(other) => {
                d.at(
                    &v.scale.as_ref().expect("given").span(),
                    format!("analysis '{name}': scale '{other}' is not log or linear"),
                );
                true
            }
        };
        if !(lo.is_finite() && hi.is_finite() && lo < hi) || (log && lo <= 0.0) {
            d.at(&v.lower.span(), format!("analysis '{name}': bounds [{}, {}] must be finite with lower < upper (and lower > 0 on a log scale)", num(lo), num(hi)));
        }
        let start = v.start.as_ref().map(|s| *s.get_ref());
        if let Some(s0) = start
            && !(lo..=hi).contains(&s0)
        {
            d.at(
                &v.start.as_ref().expect("given").span(),
                format!(
                    "analysis '{name}': start {} lies outside [{}, {}]",
                    num(s0),
                    num(lo),
                    num(hi)
                ),
            );
        }
        let params = &devices[di].parameters;
        // Without a start the search starts from the device's own value: outside the bounds
        // the run could not begin.
        if start.is_none()
            && lo < hi
            && let Some(p) = params.iter().find(|p| p.name == *v.parameter.get_ref())
            && !(lo..=hi).contains(&p.value)
        {
            d.at(
                &v.parameter.span(),
                format!(
                    "analysis '{name}': the search would start from {}.{} = {} (the device's value), outside the bounds [{}, {}]: give start or widen the bounds",
                    v.device.get_ref(),
                    p.name,
                    num(p.value),
                    num(lo),
                    num(hi)
                ),
            );
        }
        if !params.iter().any(|p| p.name == *v.parameter.get_ref()) {
            d.at(
                &v.parameter.span(),
                format!(
                    "analysis '{name}': device '{}' has no parameter '{}' (it has {})",
                    v.device.get_ref(),
                    v.parameter.get_ref(),
                    params
                        .iter()
                        .map(|p| p.name.clone())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            );
        }
        variables.push(TuneVariable {
            device: di,
            parameter: v.parameter.get_ref().clone(),
            lower: lo,
            upper: hi,
            start,
            scale: if log {
                crate::tuning::VariableScale::Logarithmic
            } else {
                crate::tuning::VariableScale::Linear
            },
        });
    }
    let over_parameter = match a.over.as_ref().map(|o| (o.get_ref().as_str(), o.span())) {
        None | Some(("rotor-speed", _)) => false,
        Some(("parameter", span)) => {
            if !robust {
                d.at(
                    &span,
                    format!("analysis '{name}': over belongs to a robust-tune"),
                );
            }
            if spec.plant.get_ref().kind.get_ref() != "family" {
                d.at(&span, format!("analysis '{name}': over = \"parameter\" needs a family plant (plant.kind = \"family\")"));
            }
            true
        }
        Some((other, span)) => {
            d.at(
                &span,
                format!("analysis '{name}': over '{other}' is not rotor-speed or parameter"),
            );
            false
        }
    };
    let worst_stat = match a.statistic.as_ref().map(|s| s.get_ref().as_str()) {
        None | Some("worst") => true,
        Some("mean") => false,
        Some(_) => true,
    };
    let over_parameter = if over_parameter && robust {
        let values = match (&a.values, &spec.plant.get_ref().grid) {
            (Some(v), _) => v.get_ref().clone(),
            (None, Some(g)) => g.get_ref().clone(),
            (None, None) => Vec::new(),
        };
        if values.len() < 2
            || values.windows(2).any(|w| w[0] >= w[1])
            || values.iter().any(|v| !v.is_finite())
        {
            d.at(&a.kind.span(), format!("analysis '{name}': the parameter values of a robust tune must be at least two finite, strictly increasing numbers"));
        }
        Some((values, worst_stat))
    } else {
        None
    };
    let robust_spec = if robust && over_parameter.is_none() {
        let h = band_fraction(a, name, d)?;
        let n = sample_count(a, name, d)?;
        let worst = match a.statistic.as_ref().map(|s| s.get_ref().as_str()) {
            None | Some("worst") => true,
            Some("mean") => false,
            Some(other) => {
                d.at(
                    &a.statistic.as_ref().expect("given").span(),
                    format!("analysis '{name}': statistic '{other}' is not worst or mean"),
                );
                true
            }
        };
        Some((h, n, worst))
    } else {
        None
    };
    let starts = match &a.starts {
        None => 4,
        Some(s) if (1..=1000).contains(s.get_ref()) => *s.get_ref() as usize,
        Some(s) => {
            d.at(
                &s.span(),
                format!(
                    "analysis '{name}': starts must be between 1 and 1000, got {}",
                    s.get_ref()
                ),
            );
            4
        }
    };
    tuning_budget(
        a,
        name,
        (
            robust_spec.map(|(_, n, _)| n),
            over_parameter.as_ref().map(|(v, _)| v.len()),
        ),
        load_cases.len(),
        variables.len(),
        starts,
        d,
    );
    Some(AnalysisKind::Tune(TuneSpec {
        set: set?,
        variables,
        robust: robust_spec,
        over_parameter,
        starts,
    }))
}
