//! The `feedback_control` analysis: linear feedback controllers K(s) (`[[controllers]]`) closed
//! on the plant beside the passive devices of each device set.
//!
//! **Frequency domain.** A controller measures plant outputs `y_s` in their own quantity and
//! commands actuators; the plant input receives `+P H(jω) K(jω) y_s` (P the actuators' force
//! patterns, H their dynamics). The loop-closure kernel of rotorvib-ss sees terminal
//! displacements `y`, so with `c_s(ω)` the factor from displacement to the sensor's quantity
//! (1, jω or (jω)²) the controller enters the kernel as the rectangular dynamic stiffness
//! `K_dev = −P H K(jω) diag(c_s)` (forces × sensors), added to the passive devices' K(ω): the
//! plant receives `−K_dev y`. Nothing requires sensors and actuators to be collocated.
//!
//! **Stability.** From the realizations: the plant with the controller block (K's states and
//! the actuators' lag states, [`Controller::plant_block`]) closed by positive feedback, then the
//! passive devices' realizations closed on it as in every other analysis; the eigenvalues of the
//! closed-loop A give the verdict. An unstable loop is a result: its unstable poles are in the
//! record and the report (its frequency response is then not a steady state, and says so).

use super::*;
use crate::loops::{Layout, closed_loop_poles};
use crate::model::{Analysis, AnalysisKind, Controller, Model};
use crate::run::*;
use faer::{Mat, MatRef, c64};
use rotorvib_io::{CsvCell, CsvTable};
use rotorvib_objective::{ParameterWeights, PerformanceIndex};
use rotorvib_ss::{
    ClosureScratch, FeedbackSign, LoopBlocks, LoopCache, Quantity, StateSpace, feedback, stability,
};
use serde::Serialize;
use std::f64::consts::PI;

/// The `feedback_control` kind in the registry.
pub(crate) const KIND: AnalysisKindInfo = AnalysisKindInfo {
    name: "feedback_control",
    help: "linear feedback controllers K(s) of [[controllers]] closed on the plant with each device set: sensor responses, J and PI at each load case's frequency, actuator forces, closed-loop stability with its unstable poles; keys: controllers (all), load_cases, device_sets",
    validate,
};

/// The typed keys of a feedback-control analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct FeedbackSpec {
    /// The controllers closed together (indices into [`Model::controllers`]).
    pub controllers: Vec<usize>,
}

/// One controller output: the force it commands at the load frequency.
#[derive(Debug, Clone, Serialize)]
pub struct ControllerForce {
    /// Controller name.
    pub controller: String,
    /// The actuator or plant input it drives.
    pub actuator: String,
    /// The command phasor `[re, im]`, N.
    pub command_n: [f64; 2],
    /// The delivered force phasor `[re, im]`, N (the command times the actuator's H(jω)).
    pub force_phasor_n: [f64; 2],
    /// The delivered force amplitude, N (peak).
    pub force_n: f64,
}

/// A feedback-control record: one load case and one configuration.
#[derive(Debug, Clone, Serialize)]
pub struct FeedbackRecord {
    /// Load case name.
    pub load_case: String,
    /// Passive devices of the set (empty: fixtures only).
    pub devices: Vec<String>,
    /// Controllers closed (empty: the passive configuration alone).
    pub controllers: Vec<String>,
    /// Load frequency, Hz.
    pub freq_hz: f64,
    /// Per sensor: nominal, with the configuration, ratio.
    pub sensors: Vec<SensorRecord>,
    /// J of the configuration (`y^H W y`).
    pub j: f64,
    /// J₀ of the nominal plant.
    pub j0: f64,
    /// PI = (J/J₀ − 1)·100 %.
    pub pi_percent: f64,
    /// J of the same passive devices without the controllers.
    pub j_passive: f64,
    /// Mass added by the passive treatments, kg.
    pub added_mass_kg: f64,
    /// Closed-loop stability from the realizations, with the unstable poles.
    pub stability: StabilitySummary,
    /// Whether the passive devices' structural damping entered the poles as equivalent viscous
    /// damping at N_b/rev.
    pub equivalent_damping: bool,
    /// The controllers' forces.
    pub forces: Vec<ControllerForce>,
}

/// The loop channels of a configuration with controllers: the passive layout, then the
/// controllers' sensors and force inputs (each channel once).
struct Channels {
    layout: Layout,
    /// Per controller: sensor positions in `y`, the force-input positions in `u` and the
    /// (force position, plant-input pattern coefficient) per output.
    ctrl: Vec<(Vec<usize>, Vec<usize>)>,
}

fn channels(model: &Model, members: &[usize], ctrls: &[&Controller]) -> Channels {
    let mut layout = Layout::new(model, members);
    let m = model.plant.n_inputs();
    let mut ctrl = Vec::new();
    for c in ctrls {
        let mut ty = Vec::new();
        for &o in &c.sensors {
            let p = layout
                .y_outputs
                .iter()
                .position(|&x| x == o)
                .unwrap_or_else(|| {
                    layout.y_outputs.push(o);
                    layout.y_outputs.len() - 1
                });
            ty.push(p);
        }
        let mut tu = Vec::new();
        for (pattern, _) in c.target_patterns(&model.actuators, m) {
            for (i, e) in pattern.iter().enumerate() {
                if e.re == 0.0 {
                    continue;
                }
                let p = layout
                    .u_inputs
                    .iter()
                    .position(|&x| x == i)
                    .unwrap_or_else(|| {
                        layout.u_inputs.push(i);
                        layout.u_inputs.len() - 1
                    });
                if !tu.contains(&p) {
                    tu.push(p);
                }
            }
        }
        ctrl.push((ty, tu));
    }
    Channels { layout, ctrl }
}

/// Per output of one controller: (command, delivered force), N.
type OutputForces = Vec<(c64, c64)>;

/// The closed loop at ω: `z`, and per controller the commands and forces of its outputs.
#[allow(clippy::too_many_arguments)]
fn close(
    model: &Model,
    ch: &Channels,
    g: MatRef<'_, c64>,
    nz: usize,
    devices: &[(usize, &dyn rotorvib_devices::Device)],
    ctrls: &[&Controller],
    w: &[c64],
    omega: f64,
) -> Result<(Vec<c64>, Vec<OutputForces>), String> {
    let m = model.plant.n_inputs();
    let blocks = LoopBlocks::split(g, nz, m);
    let q: Vec<Quantity> = ch
        .layout
        .y_outputs
        .iter()
        .map(|&o| model.plant.outputs()[o].quantity)
        .collect();
    let loads = MatRef::from_column_major_slice(w, w.len(), 1);
    let cache = LoopCache::new(&blocks, &q, loads, omega).map_err(|e| e.to_string())?;
    let mut scratch = ClosureScratch::for_cache(&cache);
    let mut closing = cache.begin(&mut scratch);
    for (di, ty, tu) in &ch.layout.terminals {
        let Some(dev) = devices.iter().find(|(i, _)| i == di).map(|(_, d)| *d) else {
            continue;
        };
        let kd = dev
            .dynamic_stiffness(omega)
            .map_err(|e| format!("device '{}': {e}", model.devices[*di].recipe.name))?;
        closing
            .add_device(kd.as_ref(), ty, tu)
            .map_err(|e| e.to_string())?;
    }
    // Per controller: K(jω), the sensor factors displacement → measured quantity, the outputs'
    // patterns and dynamics.
    let mut per = Vec::new();
    for (c, (ty, tu)) in ctrls.iter().zip(&ch.ctrl) {
        let k = c.gain(omega)?;
        let conv: Vec<c64> = c
            .sensors
            .iter()
            .map(|&o| {
                rotorvib_ss::to_displacement_like(model.plant.outputs()[o].quantity, omega)
                    .map(|f| c64::new(1.0, 0.0) / f)
            })
            .collect::<Result<_, _>>()
            .map_err(|e| e.to_string())?;
        let targets = c.target_patterns(&model.actuators, m);
        let kdev = Mat::from_fn(tu.len(), ty.len(), |a, s| {
            let input = ch.layout.u_inputs[tu[a]];
            -(0..targets.len())
                .map(|j| targets[j].0[input] * targets[j].1.gain(omega) * k[(j, s)])
                .sum::<c64>()
                * conv[s]
        });
        closing
            .add_device(kdev.as_ref(), ty, tu)
            .map_err(|e| e.to_string())?;
        per.push((k, conv, targets));
    }
    let view = closing.finish().map_err(|e| e.to_string())?;
    let z = view.z(0).to_vec();
    let y = view.y(0);
    let forces = ctrls
        .iter()
        .zip(&ch.ctrl)
        .zip(&per)
        .map(|((_, (ty, _)), (k, conv, targets))| {
            let ys: Vec<c64> = ty.iter().zip(conv).map(|(&p, f)| y[p] * f).collect();
            (0..targets.len())
                .map(|j| {
                    let r: c64 = (0..ys.len()).map(|s| k[(j, s)] * ys[s]).sum();
                    (r, targets[j].1.gain(omega) * r)
                })
                .collect()
        })
        .collect();
    Ok((z, forces))
}

/// The controllers' block from all plant outputs to all plant inputs (positive feedback), their
/// states concatenated and their forces added.
fn controller_system(model: &Model, ctrls: &[&Controller]) -> Result<StateSpace, String> {
    let (p, m) = (model.plant.n_outputs(), model.plant.n_inputs());
    let parts: Vec<[Mat<f64>; 4]> = ctrls
        .iter()
        .map(|c| c.plant_block(&model.actuators, p, m))
        .collect();
    let n: usize = parts.iter().map(|x| x[0].nrows()).sum();
    let mut a = Mat::<f64>::zeros(n, n);
    let mut b = Mat::<f64>::zeros(n, p);
    let mut c = Mat::<f64>::zeros(m, n);
    let mut d = Mat::<f64>::zeros(m, p);
    let mut off = 0;
    for [pa, pb, pc, pd] in &parts {
        let k = pa.nrows();
        for i in 0..k {
            for j in 0..k {
                a[(off + i, off + j)] = pa[(i, j)];
            }
            for j in 0..p {
                b[(off + i, j)] = pb[(i, j)];
            }
        }
        for i in 0..m {
            for j in 0..k {
                c[(i, off + j)] = pc[(i, j)];
            }
            for j in 0..p {
                d[(i, j)] += pd[(i, j)];
            }
        }
        off += k;
    }
    StateSpace::unnamed(a, b, c, d).map_err(|e| e.to_string())
}

pub(crate) fn feedback_control(
    model: &Model,
    a: &Analysis,
    spec: &FeedbackSpec,
    frf: &rotorvib_ss::FrequencyResponse,
    built: &mut Built,
) -> Result<(Vec<FeedbackRecord>, CsvTable), RunError> {
    let err = |reason: String| RunError::Control {
        analysis: a.name.clone(),
        reason,
    };
    let ctrls: Vec<&Controller> = spec
        .controllers
        .iter()
        .map(|&i| &model.controllers[i])
        .collect();
    let ctrl_names: Vec<String> = ctrls.iter().map(|c| c.name.clone()).collect();
    let (base, sets) = configs(model, a);
    let stab_omega = model.rotor.blades as f64 * model.rotor.omega_rad_s;
    let nz = model.sensors.len();
    let m = model.plant.n_inputs();
    // The plant with the controllers closed, for the poles of the controlled configurations.
    let k_sys = controller_system(model, &ctrls).map_err(&err)?;
    let mut controlled = model.clone();
    controlled.plant = feedback(&model.plant, &k_sys, FeedbackSign::Positive)
        .map_err(|e| err(format!("the plant with the controllers: {e}")))?;
    struct Case<'c> {
        config: &'c Config,
        control: bool,
        ch: Channels,
        sub: rotorvib_ss::FrequencyResponse,
        verdict: Verdict,
        equivalent: bool,
    }
    let mut cases = Vec::new();
    for (config, control) in std::iter::once(&base)
        .chain(sets.iter())
        .flat_map(|c| [(c, false), (c, true)])
    {
        let used: &[&Controller] = if control { &ctrls } else { &[] };
        let ch = channels(model, &config.members, used);
        let outputs: Vec<usize> = model
            .sensors
            .iter()
            .filter_map(crate::model::Sensor::plant_output)
            .chain(ch.layout.y_outputs.iter().copied())
            .collect();
        let inputs: Vec<usize> = (0..m).chain(ch.layout.u_inputs.iter().copied()).collect();
        let sub = frf
            .restrict(&outputs, &inputs)
            .map_err(|e| err(e.to_string()))?;
        let passive = Layout::new(model, &config.members);
        let on = if control { &controlled } else { model };
        let (poles, equivalent) =
            closed_loop_poles(on, &passive, &built.refs(&config.members), stab_omega)
                .map_err(|e| loop_err(a, e))?;
        let verdict = Verdict::from(&stability(&poles, model.rigid_body_threshold_rad_s));
        cases.push(Case {
            config,
            control,
            ch,
            sub,
            verdict,
            equivalent,
        });
    }
    let mut table = CsvTable::new([
        "load_case",
        "devices",
        "controllers",
        "freq_hz",
        "channel",
        "axis",
        "nominal",
        "with_devices",
        "ratio",
    ]);
    let mut records = Vec::new();
    for &lci in &a.load_cases {
        let lc = &model.load_cases[lci];
        let w = load_vector(lc, m);
        let om = lc.omega_rad_s;
        let freq_hz = om / (2.0 * PI);
        let run = |case: &Case<'_>| -> Result<(Vec<c64>, Vec<OutputForces>), RunError> {
            let g = case.sub.eval(om).map_err(|e| err(e.to_string()))?;
            let used: &[&Controller] = if case.control { &ctrls } else { &[] };
            close(
                model,
                &case.ch,
                g.as_ref(),
                nz,
                &built.refs(&case.config.members),
                used,
                &w,
                om,
            )
            .map_err(&err)
        };
        let (z_nominal, _) = run(&cases[0])?;
        let index = PerformanceIndex::new_flat(
            sensor_weights_at(model, om, a)?,
            ParameterWeights::zero(0),
            &[1.0],
            &z_nominal[..nz],
        )
        .map_err(|e| err(e.to_string()))?;
        let sensor_j = |z: &[c64]| -> Result<(f64, f64), RunError> {
            let v = index
                .evaluate_flat(&z[..nz], &[])
                .map_err(|e| objective_err(a, e))?;
            Ok((v.sensor_part, v.j0))
        };
        let mut j_passive = 0.0;
        for case in &cases {
            let c = case.config;
            let (z, forces) = run(case)?;
            let (j, j0) = sensor_j(&z)?;
            if !case.control {
                j_passive = j;
            }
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
            let used = if case.control {
                ctrl_names.clone()
            } else {
                Vec::new()
            };
            for s in &sensors {
                table.rows.push(vec![
                    CsvCell::Text(lc.name.clone()),
                    CsvCell::Text(if c.label.is_empty() {
                        "nominal".into()
                    } else {
                        c.label.join("+")
                    }),
                    CsvCell::Text(used.join("+")),
                    CsvCell::Real(freq_hz),
                    CsvCell::Text(s.channel.clone()),
                    CsvCell::Text(s.axis.clone()),
                    CsvCell::Real(s.nominal),
                    CsvCell::Real(s.with_devices),
                    s.ratio.map_or(CsvCell::Text(String::new()), CsvCell::Real),
                ]);
            }
            let forces: Vec<ControllerForce> = if case.control {
                ctrls
                    .iter()
                    .zip(&forces)
                    .flat_map(|(ctl, fs)| {
                        fs.iter()
                            .zip(&ctl.targets)
                            .map(|((r, f), t)| ControllerForce {
                                controller: ctl.name.clone(),
                                actuator: match *t {
                                    crate::model::ControllerTarget::Actuator(i) => {
                                        model.actuators[i].name.clone()
                                    }
                                    crate::model::ControllerTarget::Input(i) => {
                                        model.plant.inputs()[i].name.clone()
                                    }
                                },
                                command_n: [r.re, r.im],
                                force_phasor_n: [f.re, f.im],
                                force_n: f.norm(),
                            })
                    })
                    .collect()
            } else {
                Vec::new()
            };
            let pi = rotorvib_objective::pi_percent(j, j0);
            let verdict = &case.verdict;
            records.push(FeedbackRecord {
                load_case: lc.name.clone(),
                devices: c.label.clone(),
                controllers: used,
                freq_hz,
                sensors,
                j,
                j0,
                pi_percent: pi,
                j_passive,
                added_mass_kg: c.treatments.iter().map(|&i| built.added_mass_kg(i)).sum(),
                stability: StabilitySummary {
                    stable: verdict.stable,
                    min_damping_ratio: verdict.min_damping_ratio,
                    unstable_poles: verdict.unstable.clone(),
                    max_floquet_multiplier: None,
                },
                equivalent_damping: case.equivalent,
                forces,
            });
        }
    }
    Ok((records, table))
}

/// The kind's own keys, validated.
pub(crate) fn validate(
    cx: &KindCx<'_>,
    a: &AnalysisSpec,
    name: &str,
    d: &mut Diagnostics,
) -> Option<AnalysisKind> {
    let spec = cx.spec;
    if let Some(s) = cx.sensors.iter().find(|s| s.plant_output().is_none()) {
        d.at(
            &a.kind.span(),
            format!(
                "analysis '{name}': a feedback_control analysis judges plant outputs only; \
                 sensor '{}' is a body part",
                s.name
            ),
        );
    }
    if spec.load_cases.is_empty() || cx.sensors.is_empty() {
        d.at(
            &a.kind.span(),
            format!("analysis '{name}': a feedback_control analysis needs [[load_cases]] and [[sensors]]"),
        );
    }
    // Controllers are validated before the analyses; a scenario with an invalid one does not
    // load, so positions in the file are positions in the model.
    let known: Vec<&String> = spec
        .controllers
        .iter()
        .map(|c| c.get_ref().name.get_ref())
        .collect();
    let controllers: Vec<usize> = match &a.controllers {
        None => (0..known.len()).collect(),
        Some(list) => list
            .iter()
            .filter_map(|s| {
                let i = known.iter().position(|k| *k == s.get_ref());
                if i.is_none() {
                    d.at(
                        &s.span(),
                        format!("analysis '{name}': no controller named '{}'", s.get_ref()),
                    );
                }
                i
            })
            .collect(),
    };
    if controllers.is_empty() && a.controllers.as_ref().is_none_or(|l| l.is_empty()) {
        d.at(
            &a.kind.span(),
            format!("analysis '{name}': a feedback_control analysis needs [[controllers]]"),
        );
    }
    Some(AnalysisKind::FeedbackControl(FeedbackSpec { controllers }))
}
