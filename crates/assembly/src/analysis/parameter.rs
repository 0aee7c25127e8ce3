//! The `parameter` analysis of a family plant: J, J₀ and PI over the family's parameter values.

use super::*;
use crate::model::{Analysis, AnalysisKind, Model};
use crate::run::*;
use rotorvib_io::{CsvCell, CsvTable};
use serde::Serialize;

/// The `parameter` kind in the registry.
pub(crate) const KIND: AnalysisKindInfo = AnalysisKindInfo {
    name: "parameter",
    help: "family plants: J, J0 and PI at each load case's frequency over parameter values, nominal and every device set; keys: values (default the grid), load_cases, device_sets",
    validate,
};

/// One point of a parameter analysis.
#[derive(Debug, Clone, Serialize)]
pub struct ParameterRecord {
    /// Load case.
    pub load_case: String,
    /// Devices of the set (empty: nominal).
    pub devices: Vec<String>,
    /// The parameter's name.
    pub parameter: String,
    /// Its value.
    pub value: f64,
    /// Load frequency, Hz.
    pub freq_hz: f64,
    /// J with the devices (the nominal's J₀ for the nominal).
    pub j: f64,
    /// J₀ at this value.
    pub j0: f64,
    /// PI, percent.
    pub pi_percent: f64,
    /// Warnings of the interpolation at this value (outside the grid, modes moving too far).
    pub warnings: Vec<String>,
}

/// J and PI over the values of a family plant's parameter: at each value the frequency response
/// is interpolated between the grid's plants (`PlantFamily::frequency_response`) and every
/// configuration's loop is closed on it.
pub(crate) fn parameter_study(
    model: &Model,
    a: &Analysis,
    built: &Built,
    values: &[f64],
    report: &mut Vec<crate::run::ReportItem>,
) -> Result<(Vec<ParameterRecord>, CsvTable), RunError> {
    use rotorvib_ss::LoopBlocks;
    let family = model.family.as_ref().expect("validated: a family plant");
    let ferr = |source: crate::family::FamilyError| RunError::Family {
        analysis: a.name.clone(),
        source: Box::new(source),
    };
    let map = SensorMap::new(model);
    let sensor_rows: Vec<usize> = map.rows().to_vec();
    let nz = sensor_rows.len();
    let m = model.plant.n_inputs();
    let (base, sets) = configs(model, a);
    let mut all = vec![base];
    all.extend(sets);
    let layouts: Vec<crate::loops::Layout> = all
        .iter()
        .map(|c| crate::loops::Layout::new(model, &c.members))
        .collect();
    let mut table = CsvTable::new([
        "load_case",
        "devices",
        family.parameter(),
        "freq_hz",
        "j",
        "j0",
        "pi_percent",
    ]);
    let mut records = Vec::new();
    for &lci in &a.load_cases {
        let lc = &model.load_cases[lci];
        let w = load_vector(lc, m);
        let om = lc.omega_rad_s;
        for &v in values {
            let g = family
                .frequency_response(v, &[om], &model.family_eval)
                .map_err(ferr)?;
            let warnings: Vec<String> = g.warnings.iter().map(|w| w.to_string()).collect();
            let g = &g.value[0];
            let w_sensors = sensor_weights_at(model, om, a)?;
            let mut z0 = Vec::new();
            for (ci, (c, layout)) in all.iter().zip(&layouts).enumerate() {
                let rows: Vec<usize> = sensor_rows
                    .iter()
                    .chain(&layout.y_outputs)
                    .copied()
                    .collect();
                let cols: Vec<usize> = (0..m).chain(layout.u_inputs.iter().copied()).collect();
                let sub = faer::Mat::from_fn(rows.len(), cols.len(), |i, j| g[(rows[i], cols[j])]);
                let blocks = LoopBlocks::split(sub.as_ref(), nz, m);
                let (z, _) = crate::loops::close_loop(
                    model,
                    layout,
                    &blocks,
                    &built.refs(&c.members),
                    faer::MatRef::from_column_major_slice(&w, w.len(), 1),
                    om,
                )
                .map_err(|e| loop_err(a, e))?;
                let z = map.phasors(model, a, |i| built.lti(i), om, &z[0])?;
                if ci == 0 {
                    z0 = z.clone();
                }
                let value = index_of(model, a, built, &c.treatments, &w_sensors, &z0, &z)?;
                let (j, j0, pi) = (value.j, value.j0, value.pi_percent);
                let label = if c.label.is_empty() {
                    "nominal".to_string()
                } else {
                    c.label.join("+")
                };
                table.rows.push(vec![
                    CsvCell::Text(lc.name.clone()),
                    CsvCell::Text(label),
                    CsvCell::Real(v),
                    CsvCell::Real(rotorvib_ss::hz_of_rad_s(om)),
                    CsvCell::Real(j),
                    CsvCell::Real(j0),
                    CsvCell::Real(pi),
                ]);
                records.push(ParameterRecord {
                    load_case: lc.name.clone(),
                    devices: c.label.clone(),
                    parameter: family.parameter().to_string(),
                    value: v,
                    freq_hz: rotorvib_ss::hz_of_rad_s(om),
                    j,
                    j0,
                    pi_percent: pi,
                    warnings: warnings.clone(),
                });
            }
            for w in &warnings {
                report.push(crate::run::ReportItem::Warning {
                    analysis: Some(a.name.clone()),
                    message: format!("at {} = {}: {w}", family.parameter(), rotorvib_ss::num(v)),
                });
            }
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
    let plant = spec.plant.get_ref();
    if plant.kind.get_ref() != "family" {
        d.at(
            &a.kind.span(),
            format!("analysis '{name}': a parameter analysis needs a family plant (plant.kind = \"family\")"),
        );
        None
    } else if spec.load_cases.is_empty() {
        d.at(
            &a.kind.span(),
            format!("analysis '{name}': a parameter analysis needs [[load_cases]]"),
        );
        None
    } else {
        let values = match (&a.values, &plant.grid) {
            (Some(v), _) => v.get_ref().clone(),
            (None, Some(g)) => g.get_ref().clone(),
            (None, None) => Vec::new(),
        };
        if let Some(v) = &a.values
            && (v.get_ref().is_empty() || v.get_ref().iter().any(|x| !x.is_finite()))
        {
            d.at(
                &v.span(),
                format!("analysis '{name}': values must be a non-empty list of finite numbers"),
            );
        }
        Some(AnalysisKind::Parameter { values })
    }
}
