//! The `harmonic_control` analysis: optimal harmonic (ACSR / higher-harmonic) control by force
//! actuators, alone and beside each passive device set.
//!
//! Per load case and configuration (the fixtures, or the fixtures with a device set, every
//! frequency-response device closed on the plant), the actuators' unit force patterns are
//! applied as loads to the closed loop: their responses at the sensors, times each actuator's
//! lag H(jω), are the columns of T = ∂z/∂u, and the load case's own response is z₀. The
//! optimum u* = −(TᴴWT + R_u)⁻¹TᴴWz₀ and the iterative update come from rotorvib-control.
//! The same patterns at the actuators' motion outputs give their strokes (relative
//! displacement), from which the power follows.

use super::*;
use crate::loops::{ClosedLoop, closed_loop_poles};
use crate::model::{Actuator, Analysis, AnalysisKind, Model, positive_finite};
use crate::run::*;
use faer::{Mat, c64};
use rotorvib_control::{ControlProblem, actuator_power};
use rotorvib_io::{CsvCell, CsvTable};
use rotorvib_objective::{ParameterWeights, PerformanceIndex};
use rotorvib_ss::{FrequencyResponse, stability};
use serde::Serialize;
use std::collections::BTreeMap;
use std::f64::consts::PI;

/// The `harmonic_control` kind in the registry.
pub(crate) const KIND: AnalysisKindInfo = AnalysisKindInfo {
    name: "harmonic_control",
    help: "optimal harmonic control by [[actuators]] (T-matrix method) at each load case's frequency, alone and with each device set; keys: actuators (all), effort_weight (0), speed_band_percent (5), step_gain (1), iterations (20), load_cases, device_sets",
    validate,
};

/// The typed keys of a harmonic-control analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlSpec {
    /// The actuators (indices into [`Model::actuators`]).
    pub actuators: Vec<usize>,
    /// r of R_u = r·I, J's unit per N².
    pub effort_weight: f64,
    /// The robustness check's rotor-speed offset, fraction of Ω₀.
    pub halfwidth: f64,
    /// β of the iterative update.
    pub step_gain: f64,
    /// Steps of the iterative update.
    pub iterations: usize,
}

/// One actuator's phasor and its limits.
#[derive(Debug, Clone, Serialize)]
pub struct ActuatorRecord {
    /// Actuator name.
    pub name: String,
    /// The command phasor `[re, im]`, N.
    pub command_n: [f64; 2],
    /// The delivered force phasor `[re, im]`, N (the command times the lag).
    pub force_phasor_n: [f64; 2],
    /// The delivered force amplitude, N (peak).
    pub force_n: f64,
    /// Its phase, degrees.
    pub phase_deg: f64,
    /// Stroke amplitude (relative displacement across the terminals), m (peak).
    pub stroke_m: f64,
    /// Mean mechanical power ½Re(F V̄), W.
    pub mean_power_w: f64,
    /// Peak mechanical power ½(|Re(F V̄)| + |F||V|), W.
    pub peak_power_w: f64,
    /// Declared limits (null: none).
    pub max_force_n: Option<f64>,
    /// Stroke limit, m.
    pub max_stroke_m: Option<f64>,
    /// Peak power limit, W.
    pub max_power_w: Option<f64>,
    /// The limits exceeded (`force`, `stroke`, `power`).
    pub exceeded: Vec<&'static str>,
}

/// The best forces within the force limits.
#[derive(Debug, Clone, Serialize)]
pub struct LimitedRecord {
    /// J with the limited forces.
    pub j: f64,
    /// Its PI, percent.
    pub pi_percent: f64,
    /// The actuators at their force limit.
    pub at_limit: Vec<String>,
    /// The actuators (stroke and power checked again).
    pub actuators: Vec<ActuatorRecord>,
}

/// The iterative update u_{k+1} = u_k − β(T̂ᴴWT̂ + R_u)⁻¹(T̂ᴴWz_k + R_u u_k) with T̂ the T of Ω₀.
#[derive(Debug, Clone, Serialize)]
pub struct IterationRecord {
    /// β.
    pub step_gain: f64,
    /// Steps run from u₀ = 0.
    pub steps: usize,
    /// ρ(I − β(T̂ᴴWT̂ + R_u)⁻¹(T̂ᴴWT + R_u)): it converges for every start exactly when < 1.
    pub spectral_radius: f64,
    /// ρ < 1.
    pub converges: bool,
    /// J after the steps.
    pub j: f64,
    /// Its PI, percent.
    pub pi_percent: f64,
}

/// Robustness at one off-design rotor speed.
#[derive(Debug, Clone, Serialize)]
pub struct RobustRecord {
    /// Rotor speed, rpm.
    pub rpm: f64,
    /// Load frequency, Hz.
    pub freq_hz: f64,
    /// J₀ of the nominal plant at this speed.
    pub j0: f64,
    /// J of the passive configuration (no control).
    pub j_passive: f64,
    /// J with the forces u* of Ω₀ held.
    pub j_fixed_u: f64,
    /// Its PI, percent.
    pub pi_fixed_u_percent: f64,
    /// J with u* re-optimised at this speed.
    pub j_reoptimized: f64,
    /// Its PI, percent.
    pub pi_reoptimized_percent: f64,
    /// The iterative update with T̂ = T(Ω₀) on the plant at this speed.
    pub iteration: IterationRecord,
}

/// The control part of a record.
#[derive(Debug, Clone, Serialize)]
pub struct ControlDetail {
    /// r of R_u = r·I.
    pub effort_weight: f64,
    /// The optimal phasors.
    pub actuators: Vec<ActuatorRecord>,
    /// Whether any declared limit is exceeded by the optimum.
    pub limits_exceeded: bool,
    /// The best forces within the force limits (when a force limit is exceeded).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub limited: Option<LimitedRecord>,
    /// The iterative update at Ω₀ with the exact T (β as given).
    pub iteration: IterationRecord,
    /// T of Ω₀ applied at Ω₀(1 ± band).
    pub robustness: Vec<RobustRecord>,
}

/// A harmonic-control record: one load case and one configuration.
#[derive(Debug, Clone, Serialize)]
pub struct ControlRecord {
    /// Load case name.
    pub load_case: String,
    /// Passive devices of the set (empty: fixtures only).
    pub devices: Vec<String>,
    /// Actuators in use (empty: the passive configuration alone).
    pub actuators: Vec<String>,
    /// Load frequency, Hz.
    pub freq_hz: f64,
    /// Per sensor: nominal, with the configuration (and control), ratio.
    pub sensors: Vec<SensorRecord>,
    /// J of the configuration (with control where actuators are in use).
    pub j: f64,
    /// J₀ of the nominal plant.
    pub j0: f64,
    /// PI = (J/J₀ − 1)·100 %.
    pub pi_percent: f64,
    /// The terms in J.
    pub j_terms: Vec<&'static str>,
    /// The terms in J₀.
    pub j0_terms: Vec<&'static str>,
    /// J of the same passive devices without control.
    pub j_passive: f64,
    /// Mass added by the passive treatments, kg (actuator mass is not modelled).
    pub added_mass_kg: f64,
    /// Device parameters, `device.parameter` → value (SI).
    pub parameters: BTreeMap<String, f64>,
    /// Stability of the passive loop (the actuators are open-loop harmonic forces).
    pub stability: StabilitySummary,
    /// The optimum and its checks (absent for a passive configuration).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub control: Option<ControlDetail>,
}

/// Per configuration: the loop, its verdict, whether control is applied.
struct Case<'c> {
    config: &'c Config,
    control: bool,
    l: ClosedLoop,
    verdict: Verdict,
}

/// The loop's blocks at ω for one load vector: z₀ at the sensors, T (with the lags), and the
/// actuators' strokes s₀ and ∂s/∂u.
struct Blocks {
    z0: Vec<c64>,
    t: Mat<c64>,
    s0: Vec<c64>,
    s: Mat<c64>,
}

/// `sensors` is L(ω) of the sensors over the measured rows ([`SensorMap::matrix`]), `None` when
/// every sensor is a plant output (L = I).
fn blocks(
    model: &Model,
    acts: &[&Actuator],
    l: &ClosedLoop,
    refs: &[(usize, &dyn rotorvib_devices::Device)],
    (w, sensors): (&[c64], Option<&Mat<c64>>),
    omega: f64,
) -> Result<Blocks, crate::loops::LoopError> {
    let n_in = model.plant.n_inputs();
    let nz = sensors.map_or(model.sensors.len(), |s| s.ncols());
    let mut ws = vec![w.to_vec()];
    ws.extend(acts.iter().map(|a| a.input_pattern(n_in)));
    let r = l.responses(model, refs, &ws, omega)?;
    // Motion rows follow the sensors, one per actuator terminal in order.
    let mut conv = Vec::new();
    for a in acts {
        for &(o, _) in &a.terminals {
            conv.push(rotorvib_ss::to_displacement_like(
                model.plant.outputs()[o].quantity,
                omega,
            )?);
        }
    }
    let stroke = |resp: &[c64]| -> Vec<c64> {
        let mut k = 0;
        acts.iter()
            .map(|a| {
                let mut s = c64::new(0.0, 0.0);
                for t in 0..a.terminals.len() {
                    let d = resp[nz + k] * conv[k];
                    s += if t == 0 { d } else { -d };
                    k += 1;
                }
                s
            })
            .collect()
    };
    let m = acts.len();
    let h: Vec<c64> = acts.iter().map(|a| a.lag.gain(omega)).collect();
    let strokes: Vec<Vec<c64>> = (0..m).map(|j| stroke(&r[1 + j])).collect();
    let t = Mat::from_fn(nz, m, |i, j| r[1 + j][i] * h[j]);
    let (z0, t) = match sensors {
        None => (r[0][..nz].to_vec(), t),
        Some(l) => {
            let z0 = l * Mat::from_fn(nz, 1, |i, _| r[0][i]);
            ((0..l.nrows()).map(|i| z0[(i, 0)]).collect(), l * &t)
        }
    };
    Ok(Blocks {
        z0,
        t,
        s0: stroke(&r[0]),
        s: Mat::from_fn(m, m, |i, j| strokes[j][i] * h[j]),
    })
}

fn actuator_records(
    acts: &[&Actuator],
    b: &Blocks,
    u: &[c64],
    omega: f64,
) -> (Vec<ActuatorRecord>, bool) {
    let mut any = false;
    let recs = acts
        .iter()
        .enumerate()
        .map(|(j, a)| {
            let f = a.lag.gain(omega) * u[j];
            let s = b.s0[j] + (0..u.len()).map(|k| b.s[(j, k)] * u[k]).sum::<c64>();
            let v = s * c64::new(0.0, omega);
            let (mean, peak) = actuator_power(f, v);
            let mut exceeded = Vec::new();
            let over = |x: f64, lim: Option<f64>| lim.is_some_and(|l| x > l * (1.0 + 1e-9));
            if over(f.norm(), a.max_force_n) {
                exceeded.push("force");
            }
            if over(s.norm(), a.max_stroke_m) {
                exceeded.push("stroke");
            }
            if over(peak, a.max_power_w) {
                exceeded.push("power");
            }
            any |= !exceeded.is_empty();
            ActuatorRecord {
                name: a.name.clone(),
                command_n: [u[j].re, u[j].im],
                force_phasor_n: [f.re, f.im],
                force_n: f.norm(),
                phase_deg: f.arg().to_degrees(),
                stroke_m: s.norm(),
                mean_power_w: mean,
                peak_power_w: peak,
                max_force_n: a.max_force_n,
                max_stroke_m: a.max_stroke_m,
                max_power_w: a.max_power_w,
                exceeded,
            }
        })
        .collect();
    (recs, any)
}

pub(crate) fn harmonic_control(
    model: &Model,
    a: &Analysis,
    spec: &ControlSpec,
    frf: &FrequencyResponse,
    built: &mut Built,
) -> Result<(Vec<ControlRecord>, CsvTable), RunError> {
    let obj = |reason: String| RunError::Control {
        analysis: a.name.clone(),
        reason,
    };
    let acts: Vec<&Actuator> = spec
        .actuators
        .iter()
        .map(|&i| &model.actuators[i])
        .collect();
    let act_names: Vec<String> = acts.iter().map(|x| x.name.clone()).collect();
    let map = SensorMap::new(model);
    let mut rows: Vec<usize> = map.rows().to_vec();
    let sensor_matrix = |built: &Built, om: f64| -> Result<Option<Mat<c64>>, RunError> {
        if map.is_identity() {
            return Ok(None);
        }
        map.matrix(model, a, |i| built.lti(i), om).map(Some)
    };
    rows.extend(acts.iter().flat_map(|x| x.terminals.iter().map(|t| t.0)));
    let (base, sets) = configs(model, a);
    let stab_omega = model.rotor.blades as f64 * model.rotor.omega_rad_s;
    let mut cases = Vec::new();
    for (config, control) in
        std::iter::once((&base, true)).chain(sets.iter().flat_map(|c| [(c, false), (c, true)]))
    {
        let l = ClosedLoop::new(model, frf, &config.members, &rows).map_err(|e| loop_err(a, e))?;
        let (poles, _) =
            closed_loop_poles(model, &l.layout, &built.refs(&config.members), stab_omega)
                .map_err(|e| loop_err(a, e))?;
        let verdict = Verdict::from(&stability(&poles, model.rigid_body_threshold_rad_s));
        cases.push(Case {
            config,
            control,
            l,
            verdict,
        });
    }
    let base_loop = &cases[0].l;
    let mut table = CsvTable::new([
        "load_case",
        "devices",
        "actuators",
        "quantity",
        "row",
        "column",
        "re",
        "im",
    ]);
    let mut records = Vec::new();
    let omega0 = model.rotor.omega_rad_s;
    let r_u = vec![spec.effort_weight; acts.len()];
    for &lci in &a.load_cases {
        let lc = &model.load_cases[lci];
        let w = load_vector(lc, model.plant.n_inputs());
        let om = lc.omega_rad_s;
        let per_rev = om / omega0;
        let freq_hz = om / (2.0 * PI);
        let wdiag = sensor_weight_diagonal(model, om);
        let index_at = |built: &Built, om: f64| -> Result<PerformanceIndex, RunError> {
            let (z0, _) = base_loop
                .response(model, &built.refs(&base.members), &w, om)
                .map_err(|e| loop_err(a, e))?;
            PerformanceIndex::new_flat(
                sensor_weights_at(model, om, a)?,
                ParameterWeights::zero(0),
                &[1.0],
                &map.phasors(model, a, |i| built.lti(i), om, &z0)?,
            )
            .map_err(|e| obj(e.to_string()))
        };
        let index = index_at(built, om)?;
        let (z_nominal, _) = base_loop
            .response(model, &built.refs(&base.members), &w, om)
            .map_err(|e| loop_err(a, e))?;
        let z_nominal = map.phasors(model, a, |i| built.lti(i), om, &z_nominal)?;
        let lm = sensor_matrix(built, om)?;
        // The sensor part of J through the objective's one definition of J.
        let sensor_j = |index: &PerformanceIndex, z: &[c64]| -> Result<(f64, f64), RunError> {
            let v = index
                .evaluate_flat(z, &[])
                .map_err(|e| objective_err(a, e))?;
            Ok((v.sensor_part, v.j0))
        };
        for case in &cases {
            let c = case.config;
            let refs = built.refs(&c.members);
            let b = blocks(model, &acts, &case.l, &refs, (&w, lm.as_ref()), om)
                .map_err(|e| loop_err(a, e))?;
            let gcost = parameter_cost(
                model,
                a,
                &c.treatments,
                |i| Some(built.parameters(i)),
                |_, _| false,
            )?;
            let (j_pass_sensor, j0) = sensor_j(&index, &b.z0)?;
            let j_passive = j_pass_sensor + gcost;
            let mut j_terms = vec!["y^H W y"];
            if gcost > 0.0 {
                j_terms.push("g^H R g");
            }
            let (z, j, control) = if case.control {
                let problem =
                    ControlProblem::new(b.t.clone(), b.z0.clone(), wdiag.clone(), r_u.clone())
                        .map_err(|e| obj(format!("control problem: {e}")))?;
                let star = problem
                    .optimum()
                    .map_err(|e| obj(format!("actuators {}: {e}", act_names.join(", "))))?;
                let (zs, _) = sensor_j(&index, &star.z)?;
                let j = zs + gcost + star.cost.effort;
                if spec.effort_weight > 0.0 {
                    j_terms.push("u^H R_u u");
                }
                let (act_recs, exceeded) = actuator_records(&acts, &b, &star.u, om);
                let limited = if act_recs.iter().any(|r| r.exceeded.contains(&"force")) {
                    let lim: Vec<f64> = acts
                        .iter()
                        .map(|x| {
                            x.max_force_n
                                .map_or(f64::INFINITY, |f| f / x.lag.gain(om).norm())
                        })
                        .collect();
                    let l = problem
                        .limited_optimum(&lim)
                        .map_err(|e| obj(format!("limited optimum: {e}")))?;
                    let (zl, _) = sensor_j(&index, &l.solution.z)?;
                    let jl = zl + gcost + l.solution.cost.effort;
                    let (recs, _) = actuator_records(&acts, &b, &l.solution.u, om);
                    for (j, x) in acts.iter().enumerate() {
                        table.rows.push(row(
                            lc,
                            c,
                            &act_names,
                            "u_limited",
                            "",
                            &x.name,
                            l.solution.u[j],
                        ));
                    }
                    Some(LimitedRecord {
                        j: jl,
                        pi_percent: rotorvib_objective::pi_percent(jl, j0),
                        at_limit: acts
                            .iter()
                            .zip(&l.active)
                            .filter(|(_, a)| **a)
                            .map(|(x, _)| x.name.clone())
                            .collect(),
                        actuators: recs,
                    })
                } else {
                    None
                };
                let it = problem
                    .iterate(&b.t, spec.step_gain, spec.iterations)
                    .map_err(|e| obj(format!("iterative update: {e}")))?;
                let iteration = iteration_record(&a.name, &problem, &index, &it, spec, gcost, j0)?;
                // The CSV: z0, T, W, R_u and u*, enough to recompute u* by hand.
                let sensor_names: Vec<&str> =
                    model.sensors.iter().map(|s| s.name.as_str()).collect();
                for (i, sn) in sensor_names.iter().enumerate() {
                    table
                        .rows
                        .push(row(lc, c, &act_names, "z0", sn, "", b.z0[i]));
                    table
                        .rows
                        .push(row(lc, c, &act_names, "W", sn, sn, c64::new(wdiag[i], 0.0)));
                    for (j, x) in acts.iter().enumerate() {
                        table
                            .rows
                            .push(row(lc, c, &act_names, "T", sn, &x.name, b.t[(i, j)]));
                    }
                }
                for (j, x) in acts.iter().enumerate() {
                    table.rows.push(row(
                        lc,
                        c,
                        &act_names,
                        "R_u",
                        &x.name,
                        &x.name,
                        c64::new(r_u[j], 0.0),
                    ));
                    table
                        .rows
                        .push(row(lc, c, &act_names, "u_opt", "", &x.name, star.u[j]));
                }
                // Robustness: the plant at Ω₀(1 ± band), T of Ω₀ held.
                let mut robustness = Vec::new();
                for f in [-spec.halfwidth, spec.halfwidth] {
                    let omega_rotor = omega0 * (1.0 + f);
                    let om2 = per_rev * omega_rotor;
                    set_rotor_speed(built, omega_rotor).map_err(obj)?;
                    let result = (|| -> Result<RobustRecord, RunError> {
                        let refs = built.refs(&c.members);
                        let lm2 = sensor_matrix(built, om2)?;
                        let b2 = blocks(model, &acts, &case.l, &refs, (&w, lm2.as_ref()), om2)
                            .map_err(|e| loop_err(a, e))?;
                        let index2 = index_at(built, om2)?;
                        let w2 = sensor_weight_diagonal(model, om2);
                        let gcost2 = parameter_cost(
                            model,
                            a,
                            &c.treatments,
                            |i| Some(built.parameters(i)),
                            |_, _| false,
                        )?;
                        let p2 = ControlProblem::new(b2.t.clone(), b2.z0.clone(), w2, r_u.clone())
                            .map_err(|e| obj(format!("control problem: {e}")))?;
                        let (jp, j02) = sensor_j(&index2, &b2.z0)?;
                        let held = p2.cost(&star.u);
                        let (jh, _) = sensor_j(&index2, &p2.response(&star.u))?;
                        let j_fixed = jh + gcost2 + held.effort;
                        let re = p2.optimum().map_err(|e| obj(e.to_string()))?;
                        let (jr, _) = sensor_j(&index2, &re.z)?;
                        let j_re = jr + gcost2 + re.cost.effort;
                        let it2 = p2
                            .iterate(&b.t, spec.step_gain, spec.iterations)
                            .map_err(|e| obj(format!("iterative update: {e}")))?;
                        Ok(RobustRecord {
                            rpm: omega_rotor * 60.0 / (2.0 * PI),
                            freq_hz: om2 / (2.0 * PI),
                            j0: j02,
                            j_passive: jp + gcost2,
                            j_fixed_u: j_fixed,
                            pi_fixed_u_percent: rotorvib_objective::pi_percent(j_fixed, j02),
                            j_reoptimized: j_re,
                            pi_reoptimized_percent: rotorvib_objective::pi_percent(j_re, j02),
                            iteration: iteration_record(
                                &a.name, &p2, &index2, &it2, spec, gcost2, j02,
                            )?,
                        })
                    })();
                    set_rotor_speed(built, omega0).map_err(obj)?;
                    robustness.push(result?);
                }
                (
                    star.z.clone(),
                    j,
                    Some(ControlDetail {
                        effort_weight: spec.effort_weight,
                        actuators: act_recs,
                        limits_exceeded: exceeded,
                        limited,
                        iteration,
                        robustness,
                    }),
                )
            } else {
                (b.z0.clone(), j_passive, None)
            };
            let sensors: Vec<SensorRecord> = model
                .sensors
                .iter()
                .zip(z_nominal.iter().zip(&z))
                .map(|(s, (n0, zi))| {
                    let (nominal, with) = (n0.norm(), zi.norm());
                    SensorRecord {
                        channel: s.name.clone(),
                        axis: s.axis.clone(),
                        nominal,
                        with_devices: with,
                        ratio: (nominal > 0.0).then(|| with / nominal),
                    }
                })
                .collect();
            let mut parameters = BTreeMap::new();
            for &i in &c.treatments {
                for p in built.parameters(i) {
                    parameters.insert(
                        format!("{}.{}", model.devices[i].recipe.name, p.name),
                        p.value,
                    );
                }
            }
            let added: f64 = c.treatments.iter().map(|&i| built.added_mass_kg(i)).sum();
            let pi = rotorvib_objective::pi_percent(j, j0);
            records.push(ControlRecord {
                load_case: lc.name.clone(),
                devices: c.label.clone(),
                actuators: if case.control {
                    act_names.clone()
                } else {
                    Vec::new()
                },
                freq_hz,
                sensors,
                j,
                j0,
                pi_percent: pi,
                j_terms,
                j0_terms: vec!["y^H W y"],
                j_passive,
                added_mass_kg: added,
                parameters,
                stability: StabilitySummary {
                    stable: case.verdict.stable,
                    min_damping_ratio: case.verdict.min_damping_ratio,
                    unstable_poles: case.verdict.unstable.clone(),
                    max_floquet_multiplier: None,
                },
                control,
            });
        }
    }
    Ok((records, table))
}

fn row(
    lc: &crate::model::LoadCase,
    c: &Config,
    acts: &[String],
    quantity: &str,
    r: &str,
    col: &str,
    v: c64,
) -> Vec<CsvCell> {
    vec![
        CsvCell::Text(lc.name.clone()),
        CsvCell::Text(if c.label.is_empty() {
            "nominal".into()
        } else {
            c.label.join("+")
        }),
        CsvCell::Text(acts.join("+")),
        CsvCell::Text(quantity.into()),
        CsvCell::Text(r.into()),
        CsvCell::Text(col.into()),
        CsvCell::Real(v.re),
        CsvCell::Real(v.im),
    ]
}

fn iteration_record(
    analysis: &str,
    p: &ControlProblem,
    index: &PerformanceIndex,
    it: &rotorvib_control::Iteration,
    spec: &ControlSpec,
    gcost: f64,
    j0: f64,
) -> Result<IterationRecord, RunError> {
    let z = p.response(&it.u);
    let v = index
        .evaluate_flat(&z, &[])
        .map_err(|e| RunError::Objective {
            analysis: analysis.into(),
            source: Box::new(e),
        })?;
    let j = v.sensor_part + gcost + p.cost(&it.u).effort;
    Ok(IterationRecord {
        step_gain: spec.step_gain,
        steps: spec.iterations,
        spectral_radius: it.spectral_radius,
        converges: it.spectral_radius < 1.0,
        j,
        pi_percent: rotorvib_objective::pi_percent(j, j0),
    })
}

/// Devices that turn with the rotor follow its speed.
fn set_rotor_speed(built: &mut Built, omega_rotor: f64) -> Result<(), String> {
    for d in built.devices.iter_mut().flatten() {
        if d.parameters()
            .iter()
            .any(|p| p.name == crate::tuning::ROTOR_SPEED_PARAMETER)
        {
            d.set_parameter(crate::tuning::ROTOR_SPEED_PARAMETER, omega_rotor)
                .map_err(|e| e.to_string())?;
        }
    }
    Ok(())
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
        sensors,
        actuators,
        ..
    } = *cx;
    if spec.load_cases.is_empty() {
        d.at(
            &a.kind.span(),
            format!("analysis '{name}': a harmonic_control analysis needs [[load_cases]]"),
        );
    }
    if sensors.is_empty() {
        d.at(
            &a.kind.span(),
            format!("analysis '{name}': a harmonic_control analysis needs [[sensors]]"),
        );
    }
    let acts: Vec<usize> = match &a.actuators {
        None => (0..actuators.len()).collect(),
        Some(list) => list
            .iter()
            .filter_map(|s| {
                let i = actuators.iter().position(|x| x.name == *s.get_ref());
                if i.is_none() {
                    d.at(
                        &s.span(),
                        format!("analysis '{name}': no actuator named '{}'", s.get_ref()),
                    );
                }
                i
            })
            .collect(),
    };
    if acts.is_empty() && a.actuators.as_ref().is_none_or(|l| l.is_empty()) {
        d.at(
            &a.kind.span(),
            format!("analysis '{name}': a harmonic_control analysis needs [[actuators]]"),
        );
    }
    let effort_weight = match &a.effort_weight {
        None => Some(0.0),
        Some(v) if v.get_ref().is_finite() && *v.get_ref() >= 0.0 => Some(*v.get_ref()),
        Some(v) => {
            d.at(
                &v.span(),
                format!(
                    "analysis '{name}': effort_weight must be finite and ≥ 0, got {}",
                    v.get_ref()
                ),
            );
            None
        }
    };
    let step_gain = match &a.step_gain {
        None => Some(1.0),
        Some(v) => positive_finite(d, v, &format!("analysis '{name}': step_gain")),
    };
    let iterations = match &a.iterations {
        None => Some(20),
        Some(v) if (1..=10_000).contains(v.get_ref()) => Some(*v.get_ref() as usize),
        Some(v) => {
            d.at(
                &v.span(),
                format!(
                    "analysis '{name}': iterations must be between 1 and 10000, got {}",
                    v.get_ref()
                ),
            );
            None
        }
    };
    let halfwidth = band_fraction(a, name, d);
    Some(AnalysisKind::HarmonicControl(ControlSpec {
        actuators: acts,
        effort_weight: effort_weight?,
        halfwidth: halfwidth?,
        step_gain: step_gain?,
        iterations: iterations?,
    }))
}
