//! The `sweep` analysis: the response over a frequency band, nominal and with each device set.

use super::*;
use crate::loops::ClosedLoop;
use crate::model::{Analysis, AnalysisKind, Model};
use crate::run::*;
use faer::c64;
use rayon::prelude::*;
use rotorvib_io::{CsvCell, CsvTable};
use rotorvib_ss::{FrequencyResponse, Parallelism, Quantity, hz_of_rad_s, num};
use serde::Serialize;
use std::f64::consts::PI;

/// The `sweep` kind in the registry.
pub(crate) const KIND: AnalysisKindInfo = AnalysisKindInfo {
    name: "sweep",
    help: "response over a band; keys: freq_hz = [lo, hi] (Hz), points (400), log (true), outputs, load_cases",
    validate,
};

/// The most rows a sweep's table may have (points × configurations × load cases × outputs, the
/// devices' internal outputs not counted): its rows are held until the run's files are written,
/// about 0.3 kB each, so the budget keeps a sweep under about 0.6 GB.
pub const MAX_SWEEP_ROWS: usize = 2_000_000;

/// The fields of a sweep analysis.
#[derive(Debug, Clone, Serialize)]
pub struct SweepSummary {
    /// Lowest frequency, Hz.
    pub freq_lo_hz: f64,
    /// Highest frequency, Hz.
    pub freq_hi_hz: f64,
    /// Number of frequencies.
    pub points: usize,
    /// Per load case and output: the peak amplitude and its frequency.
    pub peaks: Vec<SweepPeak>,
}

/// The largest response of one output to one load case over a sweep.
#[derive(Debug, Clone, Serialize)]
pub struct SweepPeak {
    /// Load case.
    pub load_case: String,
    /// Configuration: `nominal` or the treatments, joined by `+`.
    pub devices: String,
    /// Output channel.
    pub channel: String,
    /// Peak amplitude (SI).
    pub peak: f64,
    /// Where, Hz.
    pub at_hz: f64,
}

/// The complex responses of one sweep analysis.
///
/// For each configuration (`nominal`, then each device set), load case and channel, the
/// steady-state peak phasor z(ω) of the channel under the load case's harmonic forces at every
/// frequency: the same numbers as the analysis's CSV table (`re`, `im`), unrounded.
#[derive(Debug, Clone)]
pub struct SweepData {
    /// The analysis name.
    pub analysis: String,
    /// The frequencies, Hz, ascending.
    pub freq_hz: Vec<f64>,
    /// One curve per configuration, load case and channel.
    pub curves: Vec<SweepCurve>,
}

/// One response curve of a sweep: one configuration, load case and channel.
#[derive(Debug, Clone)]
pub struct SweepCurve {
    /// Configuration: `nominal` or the treatments joined by `+`.
    pub devices: String,
    /// Load case.
    pub load_case: String,
    /// Channel: a plant output, or a device's internal output `device.part.az`.
    pub channel: String,
    /// The channel's quantity (device internal outputs are accelerations).
    pub quantity: Quantity,
    /// Its direction (`x`, `y`, `z`, or `-` when unknown).
    pub axis: String,
    /// Whether the channel is a device's internal output rather than a plant output.
    pub internal: bool,
    /// Peak phasor per frequency (SI units of `quantity`), same length as `freq_hz`.
    pub values: Vec<c64>,
}

/// Performance outputs and device internal accelerations at one frequency.
pub(crate) type Responses = (Vec<c64>, Vec<c64>);

pub(crate) fn sweep(
    model: &Model,
    a: &Analysis,
    frf: &FrequencyResponse,
    built: &Built,
    (omegas, outputs, normalize_by): (&[f64], &[usize], Option<usize>),
    opts: &RunOptions,
    progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<(SweepSummary, CsvTable, SweepData), RunError> {
    let plant = &model.plant;
    let mut data = SweepData {
        analysis: a.name.clone(),
        freq_hz: omegas.iter().map(|&w| hz_of_rad_s(w)).collect(),
        curves: Vec::new(),
    };
    let (base, sets) = configs(model, a);
    let mut table = CsvTable::new([
        "load_case",
        "devices",
        "freq_hz",
        "channel",
        "re",
        "im",
        "abs",
    ]);
    let mut peaks = Vec::new();
    // With normalize_by, every other recorded output of the reference's quantity is also divided
    // by it (the seat's acceleration over the floor's: the transmissibility of Figs. 9–12).
    let ratio_outputs: Vec<usize> = match normalize_by {
        Some(pos) => (0..outputs.len())
            .filter(|&i| {
                i != pos
                    && plant.outputs()[outputs[i]].quantity
                        == plant.outputs()[outputs[pos]].quantity
            })
            .collect(),
        None => Vec::new(),
    };
    let mut all = vec![base];
    all.extend(sets);
    for c in &all {
        let l = ClosedLoop::new(model, frf, &c.members, outputs).map_err(|e| loop_err(a, e))?;
        let refs = built.refs(&c.members);
        let label = if c.label.is_empty() {
            "nominal".to_string()
        } else {
            c.label.join("+")
        };
        // Internal outputs of every device in the configuration (occupant body parts, beaters).
        let internals: Vec<(usize, String)> = c
            .members
            .iter()
            .flat_map(|&di| {
                built
                    .lti(di)
                    .internal_outputs()
                    .into_iter()
                    .map(move |n| (di, format!("{}.{n}.az", model.devices[di].recipe.name)))
            })
            .collect();
        for &lci in &a.load_cases {
            let lc = &model.load_cases[lci];
            let w = load_vector(lc, plant.n_inputs());
            let per_freq: Vec<Result<Responses, RunError>> = {
                let eval = |&om: &f64| -> Result<Responses, RunError> {
                    crate::cancel::check(&a.name)?;
                    let (z, y) = l
                        .response(model, &refs, &w, om)
                        .map_err(|e| loop_err(a, e))?;
                    let mut acc = Vec::new();
                    for &di in &c.members {
                        if built.lti(di).internal_outputs().is_empty() {
                            continue;
                        }
                        let yd = l.terminal_displacements(di, &y);
                        let x = built.lti(di).internal_motion(om, &yd).map_err(|source| {
                            RunError::Device {
                                analysis: a.name.clone(),
                                device: model.devices[di].recipe.name.clone(),
                                what: "internal motion",
                                source: Box::new(source),
                            }
                        })?;
                        acc.extend(x.into_iter().map(|v| v * (-om * om)));
                    }
                    // Internal outputs relative to the reference channel (Figs. 9–12).
                    if let Some(pos) = normalize_by {
                        let r = z[pos];
                        if r.norm() == 0.0 {
                            return Err(RunError::ZeroReference {
                                analysis: a.name.clone(),
                                channel: plant.outputs()[outputs[pos]].name.clone(),
                                omega_rad_s: om,
                            });
                        }
                        let ratios: Vec<c64> = acc.iter().map(|v| v / r).collect();
                        acc.extend(ratios);
                        // Recorded outputs of the reference's quantity (seat to floor).
                        acc.extend(ratio_outputs.iter().map(|&i| z[i] / r));
                    }
                    progress(Progress::Step { n: 1 });
                    Ok((z, acc))
                };
                match opts.parallelism {
                    Parallelism::Sequential => omegas.iter().map(eval).collect(),
                    Parallelism::Rayon => omegas.par_iter().map(eval).collect(),
                }
            };
            let reference = normalize_by.map(|pos| plant.outputs()[outputs[pos]].name.clone());
            let names: Vec<String> = outputs
                .iter()
                .map(|&o| plant.outputs()[o].name.clone())
                .chain(internals.iter().map(|(_, n)| n.clone()))
                .chain(
                    reference
                        .iter()
                        .flat_map(|r| internals.iter().map(move |(_, n)| format!("{n}/{r}"))),
                )
                .chain(reference.iter().flat_map(|r| {
                    ratio_outputs
                        .iter()
                        .map(move |&i| format!("{}/{r}", plant.outputs()[outputs[i]].name))
                }))
                .collect();
            let first = data.curves.len();
            for (i, n) in names.iter().enumerate() {
                let internal = i >= outputs.len();
                let ratio = i >= outputs.len() + internals.len();
                data.curves.push(SweepCurve {
                    devices: label.clone(),
                    load_case: lc.name.clone(),
                    channel: n.clone(),
                    quantity: if ratio {
                        Quantity::Signal
                    } else if internal {
                        Quantity::Acceleration
                    } else {
                        plant.outputs()[outputs[i]].quantity
                    },
                    axis: if internal {
                        "z".to_string()
                    } else {
                        model.output_axes[outputs[i]].clone()
                    },
                    internal,
                    values: Vec::with_capacity(omegas.len()),
                });
            }
            let mut best = vec![(0.0f64, 0.0f64); names.len()];
            for (k, r) in per_freq.into_iter().enumerate() {
                let (z, acc) = r?;
                let f_hz = data.freq_hz[k];
                for (i, v) in z.iter().chain(&acc).enumerate() {
                    data.curves[first + i].values.push(*v);
                    if v.norm() > best[i].0 {
                        best[i] = (v.norm(), f_hz);
                    }
                    table.rows.push(vec![
                        CsvCell::Text(lc.name.clone()),
                        CsvCell::Text(label.clone()),
                        CsvCell::Real(f_hz),
                        CsvCell::Text(names[i].clone()),
                        CsvCell::Real(v.re),
                        CsvCell::Real(v.im),
                        CsvCell::Real(v.norm()),
                    ]);
                }
            }
            for (i, n) in names.iter().enumerate() {
                peaks.push(SweepPeak {
                    load_case: lc.name.clone(),
                    devices: label.clone(),
                    channel: n.clone(),
                    peak: best[i].0,
                    at_hz: best[i].1,
                });
            }
        }
    }
    Ok((
        SweepSummary {
            freq_lo_hz: data.freq_hz.first().copied().unwrap_or(0.0),
            freq_hi_hz: data.freq_hz.last().copied().unwrap_or(0.0),
            points: omegas.len(),
            peaks,
        },
        table,
        data,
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
        plant,
        sensors,
        sets,
        ..
    } = *cx;
    let range = match &a.freq_hz {
        Some(r) => {
            let v = r.get_ref();
            if v.len() != 2 || !v.iter().all(|x| x.is_finite() && *x >= 0.0) || v[1] <= v[0] {
                d.at(&r.span(), format!("analysis '{name}': freq_hz must be [lo, hi] with 0 <= lo < hi (Hz), got [{}]", v.iter().map(|&x| num(x)).collect::<Vec<_>>().join(", ")));
                None
            } else {
                Some((v[0], v[1]))
            }
        }
        None => {
            d.at(
                &a.kind.span(),
                format!("analysis '{name}': a sweep needs freq_hz = [lo, hi]"),
            );
            None
        }
    };
    let points = match &a.points {
        Some(p)
            if *p.get_ref() < 2
                || rotorvib_ss::check_frequency_points(*p.get_ref() as usize, 1, 1).is_err() =>
        {
            d.at(
                &p.span(),
                format!(
                    "analysis '{name}': points must be between 2 and {}, got {}",
                    rotorvib_ss::MAX_FREQUENCY_POINTS,
                    p.get_ref()
                ),
            );
            None
        }
        Some(p) => Some(*p.get_ref() as usize),
        None => Some(400),
    };
    let log = a.log.unwrap_or(true);
    if let (Some((lo, _)), true) = (range, log)
        && lo <= 0.0
    {
        d.at(
            &a.freq_hz.as_ref().expect("range given").span(),
            format!("analysis '{name}': a log sweep needs lo > 0"),
        );
    }
    let outputs: Vec<usize> = match &a.outputs {
        // Body-part sensors are recorded with every device's internal outputs.
        None => sensors
            .iter()
            .filter_map(crate::model::Sensor::plant_output)
            .collect(),
        Some(list) => list
            .iter()
            .filter_map(|o| {
                let i = plant.output(o.get_ref());
                if i.is_none() {
                    d.at(
                        &o.span(),
                        format!("analysis '{name}': no plant output named '{}'", o.get_ref()),
                    );
                }
                i
            })
            .collect(),
    };
    if spec.load_cases.is_empty() {
        d.at(
            &a.kind.span(),
            format!("analysis '{name}': a sweep needs [[load_cases]] to drive the plant"),
        );
    }
    let normalize_by = a.normalize_by.as_ref().and_then(|n| {
        let pos = plant
            .output(n.get_ref())
            .and_then(|o| outputs.iter().position(|&x| x == o));
        if pos.is_none() {
            d.at(
                &n.span(),
                format!(
                    "analysis '{name}': normalize_by '{}' must be one of the sweep's outputs",
                    n.get_ref()
                ),
            );
        }
        pos
    });
    if let Some(n) = points {
        let configs = 1 + a.device_sets.as_ref().map_or(sets.len(), Vec::len);
        let rows = n
            .saturating_mul(configs)
            .saturating_mul(cx.load_cases.len().max(1))
            .saturating_mul(outputs.len().max(1));
        if rows > MAX_SWEEP_ROWS {
            let span = a.points.as_ref().map_or(a.kind.span(), |p| p.span());
            d.at(
                &span,
                format!(
                    "analysis '{name}': {n} points × {configs} configurations × {} load case{} × {} output{} = {rows} table rows, more than the budget of {MAX_SWEEP_ROWS} (lower points, or split the sweep)",
                    cx.load_cases.len().max(1),
                    if cx.load_cases.len() > 1 { "s" } else { "" },
                    outputs.len().max(1),
                    if outputs.len() > 1 { "s" } else { "" },
                ),
            );
            return None;
        }
    }
    match (range, points) {
        (Some((lo, hi)), Some(n)) => {
            // The points in Hz as meant (exact decimal steps), then ω = 2πf; the tables print
            // f again through `hz_of_rad_s`, which gives each point back exactly.
            let omegas = rotorvib_ss::frequency_grid_hz(lo, hi, n, log && lo > 0.0)
                .into_iter()
                .map(|f| 2.0 * PI * f)
                .collect();
            Some(AnalysisKind::Sweep {
                omegas_rad_s: omegas,
                outputs,
                normalize_by,
            })
        }
        _ => None,
    }
}
