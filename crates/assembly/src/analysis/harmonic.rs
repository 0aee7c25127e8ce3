//! The `harmonic` analysis: the response at each load case's frequency at every sensor, J and PI
//! of every device set, and the periodic devices' harmonic-balance closure.

use super::*;
use crate::loops::{ClosedLoop, LoopError, closed_loop_poles};
use crate::model::{Analysis, AnalysisKind, Model};
use crate::run::*;
use faer::c64;
use rotorvib_io::{CsvCell, CsvTable};
use rotorvib_ss::{FrequencyResponse, Quantity, stability};
use serde::Serialize;
use std::collections::BTreeMap;

/// The `harmonic` kind in the registry.
pub(crate) const KIND: AnalysisKindInfo = AnalysisKindInfo {
    name: "harmonic",
    help: "response at each load case's frequency (N_b/rev by default) at every sensor; keys: load_cases",
    validate,
};

/// A harmonic record: one load case and one device set.
#[derive(Debug, Clone, Serialize)]
pub struct HarmonicRecord {
    /// Load case name.
    pub load_case: String,
    /// Devices in the set (empty: the nominal plant alone).
    pub devices: Vec<String>,
    /// Load frequency, Hz.
    pub freq_hz: f64,
    /// Per sensor: peak amplitudes (SI) nominal and with the devices, and their ratio.
    pub sensors: Vec<SensorRecord>,
    /// J with the devices.
    pub j: f64,
    /// J₀ of the nominal plant.
    pub j0: f64,
    /// PI = (J/J₀ − 1)·100 %.
    pub pi_percent: f64,
    /// Mass added by treatments, kg.
    pub added_mass_kg: f64,
    /// Device parameters, `device.parameter` → value (SI).
    pub parameters: BTreeMap<String, f64>,
    /// Closed-loop stability.
    pub stability: StabilitySummary,
    /// A set with a periodic device: the harmonic balance's convergence in N.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub harmonic_balance: Option<HarmonicBalance>,
}

/// The harmonic-balance closure of a periodic device (Wereley's harmonic transfer functions).
#[derive(Debug, Clone, Serialize)]
pub struct HarmonicBalance {
    /// The N of the harmonics n = −N…N finally used.
    pub harmonics: usize,
    /// Whether raising N changed the response at the load frequency by less than 1e-9.
    pub converged: bool,
    /// The relative change of the last step of N.
    pub last_relative_change: f64,
    /// The index n of a harmonic that landed on ν = 0 (even N_b), if any, and what was done.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub zero_harmonic: Option<String>,
}

/// One sensor of a harmonic record.
#[derive(Debug, Clone, Serialize)]
pub struct SensorRecord {
    /// Full channel name.
    pub channel: String,
    /// Its direction.
    pub axis: String,
    /// Peak amplitude of the nominal plant.
    pub nominal: f64,
    /// Peak amplitude with the devices.
    pub with_devices: f64,
    /// with_devices / nominal (null when the nominal is zero).
    pub ratio: Option<f64>,
}

pub(crate) fn harmonic(
    model: &Model,
    a: &Analysis,
    frf: &FrequencyResponse,
    built: &Built,
) -> Result<(Vec<HarmonicRecord>, CsvTable), RunError> {
    let map = SensorMap::new(model);
    let sensor_rows: Vec<usize> = map.rows().to_vec();
    let (base, sets) = configs(model, a);
    let stab_omega = model.rotor.blades as f64 * model.rotor.omega_rad_s;
    let base_loop =
        ClosedLoop::new(model, frf, &base.members, &sensor_rows).map_err(|e| loop_err(a, e))?;
    let base_stab = closed_loop_poles(
        model,
        &base_loop.layout,
        &built.refs(&base.members),
        stab_omega,
    )
    .map_err(|e| loop_err(a, e))?;
    let base_verdict = Verdict::from(&stability(&base_stab.0, model.rigid_body_threshold_rad_s));
    let mut set_loops = Vec::new();
    for c in &sets {
        if let Some(pdi) = c.periodic {
            // The loop measures the sensors and the periodic device's terminals.
            let mut rows = sensor_rows.clone();
            rows.extend(model.devices[pdi].recipe.ties.iter().map(|t| t.0));
            let l = ClosedLoop::new(model, frf, &c.members, &rows).map_err(|e| loop_err(a, e))?;
            let verdict = periodic_stability(model, a, built, c, pdi, stab_omega)?;
            set_loops.push((l, verdict));
        } else {
            let l = ClosedLoop::new(model, frf, &c.members, &sensor_rows)
                .map_err(|e| loop_err(a, e))?;
            let (poles, _) =
                closed_loop_poles(model, &l.layout, &built.refs(&c.members), stab_omega)
                    .map_err(|e| loop_err(a, e))?;
            set_loops.push((
                l,
                Verdict::from(&stability(&poles, model.rigid_body_threshold_rad_s)),
            ));
        }
    }
    let mut table = CsvTable::new([
        "load_case",
        "devices",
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
        let w = load_vector(lc, model.plant.n_inputs());
        let dev = |i: usize| built.lti(i);
        let (z0, _) = base_loop
            .response(model, &built.refs(&base.members), &w, lc.omega_rad_s)
            .map_err(|e| loop_err(a, e))?;
        let z0 = map.phasors(model, a, dev, lc.omega_rad_s, &z0)?;
        let w_sensors = sensor_weights_at(model, lc.omega_rad_s, a)?;
        let freq_hz = rotorvib_ss::hz_of_rad_s(lc.omega_rad_s);
        let mut cases: Vec<(&Config, Vec<c64>, &Verdict, Option<HarmonicBalance>)> = Vec::new();
        if sets.is_empty() {
            cases.push((&base, z0.clone(), &base_verdict, None));
        }
        for (c, (l, verdict)) in sets.iter().zip(&set_loops) {
            if let Some(pdi) = c.periodic {
                let (z, hb) =
                    periodic_response(model, a, frf, built, l, c, pdi, &w, lc.omega_rad_s)?;
                let z = map.phasors(model, a, dev, lc.omega_rad_s, &z)?;
                cases.push((c, z, verdict, Some(hb)));
            } else {
                let (z, _) = l
                    .response(model, &built.refs(&c.members), &w, lc.omega_rad_s)
                    .map_err(|e| loop_err(a, e))?;
                let z = map.phasors(model, a, dev, lc.omega_rad_s, &z)?;
                cases.push((c, z, verdict, None));
            }
        }
        for (c, z, verdict, balance) in cases {
            let value = index_of(model, a, built, &c.treatments, &w_sensors, &z0, &z)?;
            let sensors: Vec<SensorRecord> = model
                .sensors
                .iter()
                .zip(z0.iter().zip(&z))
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
            let devices_label = if c.label.is_empty() {
                "nominal".to_string()
            } else {
                c.label.join("+")
            };
            for s in &sensors {
                table.rows.push(vec![
                    CsvCell::Text(lc.name.clone()),
                    CsvCell::Text(devices_label.clone()),
                    CsvCell::Real(freq_hz),
                    CsvCell::Text(s.channel.clone()),
                    CsvCell::Text(s.axis.clone()),
                    CsvCell::Real(s.nominal),
                    CsvCell::Real(s.with_devices),
                    s.ratio.map_or(CsvCell::Text(String::new()), CsvCell::Real),
                ]);
            }
            let added: f64 = c
                .treatments
                .iter()
                .map(|&i| built.added_mass_kg(i))
                .fold(0.0, |s, m| s + m);
            let mut parameters = BTreeMap::new();
            for &i in &c.treatments {
                for p in built.parameters(i) {
                    parameters.insert(
                        format!("{}.{}", model.devices[i].recipe.name, p.name),
                        p.value,
                    );
                }
            }
            records.push(HarmonicRecord {
                load_case: lc.name.clone(),
                devices: c.label.clone(),
                freq_hz,
                sensors,
                j: value.j,
                j0: value.j0,
                pi_percent: value.pi_percent,
                added_mass_kg: added,
                parameters,
                stability: StabilitySummary {
                    stable: verdict.stable,
                    min_damping_ratio: verdict.min_damping_ratio,
                    unstable_poles: verdict.unstable.clone(),
                    max_floquet_multiplier: verdict.max_floquet_multiplier,
                },
                harmonic_balance: balance,
            });
        }
    }
    Ok((records, table))
}

/// The response at the sensors of a configuration whose set holds the periodic device `pdi`:
/// the frequency-response members are closed as K(ν) at every harmonic ν = ω + 2nΩ, the
/// periodic device by harmonic balance on that loop (`rotorvib_devices::harmonic_response`).
/// `l` measures the sensors' rows ([`SensorMap::rows`]), then the periodic device's terminals;
/// the phasors returned are those of the rows.
#[allow(clippy::too_many_arguments)]
pub(crate) fn periodic_response(
    model: &Model,
    a: &Analysis,
    frf: &FrequencyResponse,
    built: &Built,
    l: &ClosedLoop,
    c: &Config,
    pdi: usize,
    w: &[c64],
    omega_rad_s: f64,
) -> Result<(Vec<c64>, HarmonicBalance), RunError> {
    use rotorvib_devices::{HarmonicConfig, PlantBlocks, ZeroHarmonicPolicy, harmonic_response};
    let dev = built.periodic[pdi].as_deref().expect("a periodic device");
    let refs = built.refs(&c.members);
    let nz = SensorMap::new(model).rows().len();
    let ties = &model.devices[pdi].recipe.ties;
    let nt = ties.len();
    let m = model.plant.n_inputs();
    let mut rhs = vec![w.to_vec()];
    for &(_, input) in ties {
        let mut e = vec![c64::new(0.0, 0.0); m];
        e[input] = c64::new(1.0, 0.0);
        rhs.push(e);
    }
    // The loop's blocks at ν ≥ 0 with the load as the single exogenous input: only n = 0 carries
    // it, so G_zw W suffices.
    let plant = |nu: f64| -> Result<PlantBlocks, LoopError> {
        let r = l.responses(model, &refs, &rhs, nu)?;
        let conv: Vec<c64> = ties
            .iter()
            .map(|&(o, _)| rotorvib_ss::to_displacement_like(model.plant.outputs()[o].quantity, nu))
            .collect::<Result<_, _>>()?;
        Ok(PlantBlocks {
            g_zw: faer::Mat::from_fn(nz, 1, |i, _| r[0][i]),
            g_zu: faer::Mat::from_fn(nz, nt, |i, j| r[1 + j][i]),
            g_yw: faer::Mat::from_fn(nt, 1, |i, _| r[0][nz + i] * conv[i]),
            g_yu: faer::Mat::from_fn(nt, nt, |i, j| r[1 + j][nz + i] * conv[i]),
        })
    };
    let free_free = frf
        .poles()
        .iter()
        .any(|p| p.value.norm() < model.rigid_body_threshold_rad_s);
    let config = HarmonicConfig {
        max_harmonics: 4 * model.rotor.blades as usize + 24,
        rel_tol: 1e-9,
        zero_harmonic: if free_free {
            ZeroHarmonicPolicy::FreeFree
        } else {
            ZeroHarmonicPolicy::Evaluate
        },
    };
    let r = harmonic_response(dev, &plant, omega_rad_s, &[c64::new(1.0, 0.0)], &config).map_err(
        |source| RunError::HarmonicClosure {
            analysis: a.name.clone(),
            device: model.devices[pdi].recipe.name.clone(),
            source: Box::new(source),
        },
    )?;
    let balance = HarmonicBalance {
        harmonics: r.harmonics,
        converged: r.converged,
        last_relative_change: r.last_relative_change,
        zero_harmonic: r.zero_harmonic.map(|z| {
            format!(
                "n = {}: {}",
                z.n,
                match z.policy {
                    ZeroHarmonicPolicy::FreeFree =>
                        "free-free plant, rigid-body offset fixed to zero",
                    ZeroHarmonicPolicy::Evaluate => "static compliance evaluated",
                }
            )
        }),
    };
    Ok((r.z_at_omega, balance))
}

/// Floquet stability of a configuration with the periodic device `pdi`: the frequency-response
/// members closed from their realizations, the periodic device integrated over its period.
/// Multipliers whose exponent ln(μ)/T lies below the rigid-body threshold (rigid-body modes,
/// the integrators of derivative channels) are left out of the verdict, as poles are.
pub(crate) fn periodic_stability(
    model: &Model,
    a: &Analysis,
    built: &Built,
    c: &Config,
    pdi: usize,
    omega_rad_s: f64,
) -> Result<Verdict, RunError> {
    use rotorvib_devices::{FloquetConfig, floquet_multipliers};
    let mut with_p = c.members.clone();
    with_p.push(pdi);
    let layout = crate::loops::Layout::new(model, &with_p);
    let (cl, _) =
        crate::loops::closed_loop_system(model, &layout, &built.refs(&c.members), omega_rad_s)
            .map_err(|e| loop_err(a, e))?;
    let (_, ty, _) = layout
        .terminals
        .iter()
        .find(|(i, _, _)| *i == pdi)
        .expect("the periodic device is in the layout");
    let rows: Vec<usize> = ty.iter().map(|&p| 3 * p).collect();
    let ties = &model.devices[pdi].recipe.ties;
    let plant = &model.plant;
    let outputs: Vec<rotorvib_ss::Channel> = ties
        .iter()
        .map(|&(o, _)| {
            rotorvib_ss::Channel::new(
                format!("{}.displacement", plant.outputs()[o].name),
                Quantity::Displacement,
            )
        })
        .collect();
    let ss = rotorvib_ss::StateSpace::new(
        cl.a().clone(),
        cl.b().clone(),
        faer::Mat::from_fn(rows.len(), cl.n_states(), |i, j| cl.c()[(rows[i], j)]),
        faer::Mat::from_fn(rows.len(), plant.n_inputs(), |i, j| cl.d()[(rows[i], j)]),
        plant.inputs().to_vec(),
        outputs,
    )
    .map_err(|e| RunError::Plant {
        analysis: a.name.clone(),
        source: e,
    })?;
    let inputs: Vec<usize> = ties.iter().map(|t| t.1).collect();
    let outs: Vec<usize> = (0..ties.len()).collect();
    let dev = built.periodic[pdi].as_deref().expect("a periodic device");
    let f = floquet_multipliers(
        &ss,
        &inputs,
        &outs,
        dev,
        &FloquetConfig {
            min_steps: 256,
            max_step_norm: 0.25,
        },
    )
    .map_err(|source| RunError::Device {
        analysis: a.name.clone(),
        device: model.devices[pdi].recipe.name.clone(),
        what: "Floquet check",
        source: Box::new(source),
    })?;
    let t = f.period_s;
    let mut max_mu = 0.0f64;
    let mut unstable = Vec::new();
    for mu in &f.multipliers {
        let exponent = c64::new(mu.norm().ln() / t, mu.arg() / t);
        if exponent.norm() < model.rigid_body_threshold_rad_s {
            continue;
        }
        max_mu = max_mu.max(mu.norm());
        if mu.norm() >= 1.0 {
            unstable.push([exponent.re, exponent.im]);
        }
    }
    Ok(Verdict {
        stable: unstable.is_empty(),
        min_damping_ratio: None,
        unstable,
        max_floquet_multiplier: Some(max_mu),
    })
}

/// The kind's own keys, validated.
pub(crate) fn validate(
    cx: &KindCx<'_>,
    a: &AnalysisSpec,
    name: &str,
    d: &mut Diagnostics,
) -> Option<AnalysisKind> {
    let KindCx { spec, .. } = *cx;
    if spec.load_cases.is_empty() {
        d.at(
            &a.kind.span(),
            format!("analysis '{name}': a harmonic analysis needs [[load_cases]]"),
        );
    }
    Some(AnalysisKind::Harmonic)
}
