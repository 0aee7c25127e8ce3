//! The `rpm` analysis: J and PI of every device set over a rotor-speed band.

use super::*;
use crate::loops::ClosedLoop;
use crate::model::{Analysis, AnalysisKind, Model};
use crate::run::*;
use rotorvib_io::{CsvCell, CsvTable};
use rotorvib_objective::IndexValue;
use rotorvib_ss::FrequencyResponse;
use serde::Serialize;
use std::f64::consts::PI;

/// The `rpm` kind in the registry.
pub(crate) const KIND: AnalysisKindInfo = AnalysisKindInfo {
    name: "rpm",
    help: "J and PI of every device set over a rotor-speed band; keys: speed_band_percent (5), samples (11), load_cases",
    validate,
};

/// J and PI at one rotor speed for one load case and device set.
#[derive(Debug, Clone, Serialize)]
pub struct RpmRecord {
    /// Load case.
    pub load_case: String,
    /// Device set (`nominal` for fixtures only).
    pub devices: String,
    /// Rotor speed, rpm.
    pub rpm: f64,
    /// Load frequency, Hz.
    pub freq_hz: f64,
    /// J.
    pub j: f64,
    /// J₀ at the same speed.
    pub j0: f64,
    /// PI, percent.
    pub pi_percent: f64,
}

pub(crate) fn rpm(
    model: &Model,
    a: &Analysis,
    frf: &FrequencyResponse,
    built: &mut Built,
    halfwidth: f64,
    samples: usize,
) -> Result<(Vec<RpmRecord>, CsvTable), RunError> {
    let map = SensorMap::new(model);
    let sensor_rows: Vec<usize> = map.rows().to_vec();
    let (base, sets) = configs(model, a);
    let omega0 = model.rotor.omega_rad_s;
    let mut records = Vec::new();
    let mut table = CsvTable::new([
        "load_case",
        "devices",
        "rpm",
        "freq_hz",
        "j",
        "j0",
        "pi_percent",
    ]);
    let base_loop =
        ClosedLoop::new(model, frf, &base.members, &sensor_rows).map_err(|e| loop_err(a, e))?;
    let set_loops: Vec<ClosedLoop> = sets
        .iter()
        .map(|c| ClosedLoop::new(model, frf, &c.members, &sensor_rows).map_err(|e| loop_err(a, e)))
        .collect::<Result<_, _>>()?;
    for &lci in &a.load_cases {
        let lc = &model.load_cases[lci];
        let per_rev = lc.omega_rad_s / omega0;
        let w = load_vector(lc, model.plant.n_inputs());
        // The grid is laid out in rpm, the unit it is printed in, and each point rounded to 12
        // significant digits: 297 rpm prints as 297, not 296.99999999999994 (Ω₀ went through
        // rad/s and the band's fraction is not a binary number); the change is below 10⁻¹²
        // relative, far under any physical meaning.
        let rpm0 = crate::diag::as_meant(omega0 * 30.0 / PI);
        for k in 0..samples {
            crate::cancel::check(&a.name)?;
            let step = (2 * k) as f64 - (samples - 1) as f64;
            let rpm = crate::diag::as_meant(rpm0 * (1.0 + halfwidth * step / (samples - 1) as f64));
            let omega_rotor = rpm * PI / 30.0;
            let freq_hz = crate::diag::as_meant(per_rev * rpm / 60.0);
            let om = 2.0 * PI * freq_hz;
            // Devices that turn with the rotor follow its speed.
            for (i, d) in built.devices.iter_mut().enumerate() {
                let Some(d) = d else { continue };
                if d.parameters()
                    .iter()
                    .any(|p| p.name == crate::tuning::ROTOR_SPEED_PARAMETER)
                {
                    d.set_parameter(crate::tuning::ROTOR_SPEED_PARAMETER, omega_rotor)
                        .map_err(|source| RunError::Device {
                            analysis: a.name.clone(),
                            device: model.devices[i].recipe.name.clone(),
                            what: "rotor speed",
                            source: Box::new(source),
                        })?;
                }
            }
            let (z0, _) = base_loop
                .response(model, &built.refs(&base.members), &w, om)
                .map_err(|e| loop_err(a, e))?;
            let z0 = map.phasors(model, a, |i| built.lti(i), om, &z0)?;
            let w_sensors = sensor_weights_at(model, om, a)?;
            let mut push = |label: String, v: IndexValue| {
                table.rows.push(vec![
                    CsvCell::Text(lc.name.clone()),
                    CsvCell::Text(label.clone()),
                    CsvCell::Real(rpm),
                    CsvCell::Real(freq_hz),
                    CsvCell::Real(v.j),
                    CsvCell::Real(v.j0),
                    CsvCell::Real(v.pi_percent),
                ]);
                records.push(RpmRecord {
                    load_case: lc.name.clone(),
                    devices: label,
                    rpm,
                    freq_hz,
                    j: v.j,
                    j0: v.j0,
                    pi_percent: v.pi_percent,
                });
            };
            push(
                "nominal".into(),
                index_of(model, a, built, &[], &w_sensors, &z0, &z0)?,
            );
            for (c, l) in sets.iter().zip(&set_loops) {
                let (z, _) = l
                    .response(model, &built.refs(&c.members), &w, om)
                    .map_err(|e| loop_err(a, e))?;
                let z = map.phasors(model, a, |i| built.lti(i), om, &z)?;
                let v = index_of(model, a, built, &c.treatments, &w_sensors, &z0, &z)?;
                push(c.label.join("+"), v);
            }
        }
    }
    // Back to the nominal rotor speed.
    for d in built.devices.iter_mut().flatten() {
        if d.parameters()
            .iter()
            .any(|p| p.name == crate::tuning::ROTOR_SPEED_PARAMETER)
        {
            let _ = d.set_parameter(crate::tuning::ROTOR_SPEED_PARAMETER, omega0);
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
    let KindCx { spec, .. } = *cx;
    let halfwidth = band_fraction(a, name, d);
    let samples = sample_count(a, name, d);
    if spec.load_cases.is_empty() {
        d.at(
            &a.kind.span(),
            format!("analysis '{name}': an rpm analysis needs [[load_cases]]"),
        );
    }
    match (halfwidth, samples) {
        (Some(h), Some(n)) => Some(AnalysisKind::Rpm {
            halfwidth: h,
            samples: n,
        }),
        _ => None,
    }
}
