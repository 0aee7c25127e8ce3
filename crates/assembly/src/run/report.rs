//! The run's report for people, typed: one item per harmonic record, per tuning, and per
//! analysis of the other kinds, with the warnings a vibration engineer must not miss. The
//! binary turns the items into the terminal table; nothing here formats text for display.
//!
//! "Worst" is taken among the channels that matter: those whose nominal response is at least
//! [`ReportOptions::significant_fraction`] of the load case's largest nominal sensor response
//! (default 0.1). A channel that hardly vibrates can show a large ratio that says nothing about
//! the treatment; it still appears in summary.json and the tables.

use crate::analysis::harmonic::HarmonicRecord;
use crate::analysis::stability::StabilitySummary;
use crate::analysis::tune::TunedValue;
use crate::diag::as_meant;
use crate::model::{AnalysisKind, Model};
use crate::run::AnalysisSummary;
use rotorvib_ss::Quantity;

/// The default of `[report] significant_fraction`.
pub const DEFAULT_SIGNIFICANT_FRACTION: f64 = 0.1;

/// How the report is made (`[report]` in a scenario).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReportOptions {
    /// A sensor counts for "worst" when its nominal response is at least this fraction of the
    /// load case's largest nominal sensor response, in [0, 1].
    pub significant_fraction: f64,
}

impl Default for ReportOptions {
    fn default() -> Self {
        Self {
            significant_fraction: DEFAULT_SIGNIFICANT_FRACTION,
        }
    }
}

/// One item of the report.
#[derive(Debug, Clone)]
pub enum ReportItem {
    /// A finding of another part (a family's interpolation check), in its own words.
    Warning {
        /// The analysis it concerns, if one.
        analysis: Option<String>,
        /// What was found, lower-case.
        message: String,
    },
    /// A tuned value ended on a bound of its search: the optimum may lie beyond it.
    OnBound {
        /// Analysis.
        analysis: String,
        /// Device.
        device: String,
        /// Parameter.
        parameter: String,
        /// `lower` or `upper`.
        side: &'static str,
        /// The bound, SI.
        bound: f64,
    },
    /// A robust tuning whose set, at the nominal rotor speed, is worse than no device (PI > 0).
    WorseAtNominal {
        /// Analysis.
        analysis: String,
        /// The tuned device set.
        device_set: String,
        /// Load case.
        load_case: String,
        /// PI at the nominal speed, percent (> 0).
        pi_percent: f64,
    },
    /// One load case and device set of a harmonic analysis.
    Harmonic(HarmonicLine),
    /// A frequency sweep.
    Sweep(SweepLine),
    /// A stability analysis of the plant.
    Stability(StabilityLine),
    /// A tuning (or robust tuning) study.
    Tuning(TuningLine),
    /// One load case and device set of an rpm analysis.
    Rpm(BandLine),
    /// One load case and device set of a parameter analysis.
    Parameter(BandLine),
    /// A modes analysis.
    Modes(ModesLine),
    /// A structure plant's export: modes kept, residual pseudo-modes, damping matrix and the
    /// truncation error at N_b/rev against the full model.
    StructurePlant(crate::structure::ExportSummary),
    /// One load case and configuration of a harmonic-control analysis.
    Control(ControlLine),
    /// A study: its rows and the statistics of PI over them.
    Study(StudyLine),
    /// One load case and configuration of a feedback-control analysis.
    Feedback(FeedbackLine),
}

/// One configuration of a feedback-control analysis as the report shows it.
#[derive(Debug, Clone)]
pub struct FeedbackLine {
    /// Analysis.
    pub analysis: String,
    /// Load case.
    pub load_case: String,
    /// Passive devices of the configuration (empty: fixtures only).
    pub devices: Vec<String>,
    /// Controllers closed (empty: the passive configuration alone).
    pub controllers: Vec<String>,
    /// PI of the configuration, percent.
    pub pi_percent: f64,
    /// The closed loop's poles in the right half-plane, `[re, im]` in rad/s (empty: stable).
    pub unstable_poles: Vec<[f64; 2]>,
}

/// One configuration of a harmonic-control analysis as the report shows it.
#[derive(Debug, Clone)]
pub struct ControlLine {
    /// Analysis.
    pub analysis: String,
    /// Load case.
    pub load_case: String,
    /// Passive devices of the configuration (empty: fixtures only).
    pub devices: Vec<String>,
    /// Actuators in use (empty: the passive configuration alone).
    pub actuators: Vec<String>,
    /// PI of the configuration, percent.
    pub pi_percent: f64,
    /// Amplitude of each actuator's optimal force, N (absent for a passive configuration).
    pub forces_n: Option<Vec<f64>>,
    /// Whether an optimal force exceeds its actuator's limit.
    pub limits_exceeded: bool,
}

/// A study as the report shows it.
#[derive(Debug, Clone)]
pub struct StudyLine {
    /// Analysis.
    pub analysis: String,
    /// Rows of this run, and the index of its first sample.
    pub rows: usize,
    /// Index of the first sample of this run (0 unless sharded).
    pub first_sample: usize,
    /// The study's sample count (all shards together).
    pub samples: usize,
    /// The sampling method's name.
    pub method: &'static str,
    /// The analysis evaluated on every sample.
    pub evaluated: String,
    /// PI over the rows, percent: mean, 5th and 95th percentiles.
    pub pi_percent: (f64, f64, f64),
    /// Fraction of the rows with PI > 0.
    pub probability_pi_positive: f64,
    /// Rows whose closed loop is unstable.
    pub unstable: usize,
}

/// The worst significant channel of a harmonic record.
#[derive(Debug, Clone)]
pub struct WorstChannel {
    /// Full channel name.
    pub channel: String,
    /// with_devices / nominal.
    pub ratio: f64,
    /// Peak amplitude with the devices, SI.
    pub with_devices: f64,
    /// Peak amplitude of the nominal plant, SI.
    pub nominal: f64,
    /// The channel's quantity (its unit).
    pub quantity: Quantity,
}

/// One harmonic record as the report shows it.
#[derive(Debug, Clone)]
pub struct HarmonicLine {
    /// Analysis.
    pub analysis: String,
    /// Load case.
    pub load_case: String,
    /// Device set name (`nominal` when the analysis has no set).
    pub device_set: String,
    /// Load frequency, Hz.
    pub freq_hz: f64,
    /// The largest ratio among the significant channels.
    pub worst: Option<WorstChannel>,
    /// Mean ratio over the significant channels.
    pub mean_ratio: Option<f64>,
    /// How many channels are significant, of how many.
    pub significant: (usize, usize),
    /// PI, percent.
    pub pi_percent: f64,
    /// Added mass, kg.
    pub added_mass_kg: f64,
    /// Closed-loop stability.
    pub stability: StabilitySummary,
}

/// A sweep as the report shows it.
#[derive(Debug, Clone)]
pub struct SweepLine {
    /// Analysis.
    pub analysis: String,
    /// Range, Hz.
    pub freq_hz: (f64, f64),
    /// Frequencies.
    pub points: usize,
    /// The largest peak over every load case, configuration and plant output.
    pub largest: Option<Peak>,
}

/// A peak of a sweep.
#[derive(Debug, Clone)]
pub struct Peak {
    /// Load case.
    pub load_case: String,
    /// `nominal` or the treatments joined by `+`.
    pub devices: String,
    /// Channel.
    pub channel: String,
    /// Peak amplitude, SI.
    pub value: f64,
    /// The channel's quantity.
    pub quantity: Quantity,
    /// Where, Hz.
    pub at_hz: f64,
}

/// A stability analysis as the report shows it.
#[derive(Debug, Clone)]
pub struct StabilityLine {
    /// Analysis.
    pub analysis: String,
    /// Verdict on the elastic poles.
    pub stable: bool,
    /// Least damping ratio of the elastic poles, and its natural frequency, Hz.
    pub least_damped: Option<(f64, Option<f64>)>,
    /// Unstable elastic poles.
    pub unstable: usize,
    /// Rigid-body poles (reported apart) and the threshold, Hz.
    pub rigid_body: (usize, f64),
    /// Flight-mechanics poles (reported apart).
    pub flight: usize,
}

/// A tuning as the report shows it.
#[derive(Debug, Clone)]
pub struct TuningLine {
    /// Analysis.
    pub analysis: String,
    /// `tune` or `robust-tune`.
    pub kind: &'static str,
    /// The tuned device set.
    pub device_set: String,
    /// Objective evaluations, and how many of them failed.
    pub evaluations: (usize, usize),
    /// PI at the optimum and at the start, percent (for a band: of its statistic).
    pub pi_percent: (f64, f64),
    /// Added mass, kg.
    pub added_mass_kg: f64,
    /// The optimum.
    pub parameters: Vec<TunedValue>,
}

/// J and PI over a band (rotor speed or a family parameter) for one load case and device set.
#[derive(Debug, Clone)]
pub struct BandLine {
    /// Analysis.
    pub analysis: String,
    /// Load case.
    pub load_case: String,
    /// Device-set name.
    pub device_set: String,
    /// What the band runs over (`rpm` or the parameter's name) and its ends.
    pub over: (String, f64, f64),
    /// Points of the band.
    pub points: usize,
    /// The worst (largest) PI over the band, percent, and where.
    pub worst_pi_percent: (f64, f64),
}

/// A modes analysis as the report shows it.
#[derive(Debug, Clone)]
pub struct ModesLine {
    /// Analysis.
    pub analysis: String,
    /// Per model (`full`, `cb-N`): its modes, its rigid-body modes, its first elastic
    /// frequency (Hz).
    pub models: Vec<(String, usize, usize, Option<f64>)>,
}

/// Where a tuned value sits relative to its bounds, or `None` inside: within 10⁻⁶ of the range
/// (on the scale searched) of a bound, the search was stopped by it and the optimum may lie
/// beyond.
pub fn on_bound(p: &TunedValue, log: bool) -> Option<&'static str> {
    let (v, lo, hi) = if log && p.lower > 0.0 && p.value > 0.0 {
        (p.value.ln(), p.lower.ln(), p.upper.ln())
    } else {
        (p.value, p.lower, p.upper)
    };
    let tol = 1e-6 * (hi - lo).abs();
    if (v - lo).abs() <= tol {
        Some("lower")
    } else if (hi - v).abs() <= tol {
        Some("upper")
    } else {
        None
    }
}

/// One point of a band: load case, device label, abscissa, PI.
type BandPoint<'a> = (&'a str, String, f64, f64);
/// The points of one load case and device label: (abscissa, PI).
type BandGroup<'a> = (&'a str, String, Vec<(f64, f64)>);

/// The items of one finished analysis (its summary entry), appended to `out`.
pub(crate) fn items_for(
    model: &Model,
    index: usize,
    s: &AnalysisSummary,
    opts: &ReportOptions,
    out: &mut Vec<ReportItem>,
) {
    let a = &model.analyses[index];
    let output = |channel: &str| model.plant.outputs().iter().find(|c| c.name == channel);
    // A body-part sensor (`pilot.head.az`) is no plant output: an acceleration.
    let body_part = |channel: &str| {
        model.sensors.iter().any(|s| {
            s.name == channel && matches!(s.channel, crate::model::SensorChannel::Internal { .. })
        })
    };
    let quantity = |channel: &str| {
        output(channel).map_or(
            if body_part(channel) {
                Quantity::Acceleration
            } else {
                Quantity::Signal
            },
            |c| c.quantity,
        )
    };
    if let Some(records) = &s.records {
        let set_names: Vec<String> = a
            .device_sets
            .iter()
            .map(|&i| model.device_sets[i].name.clone())
            .collect();
        let per_case = set_names.len().max(1);
        for (k, r) in records.iter().enumerate() {
            let device_set = set_names
                .get(k % per_case)
                .cloned()
                .unwrap_or_else(|| "nominal".into());
            out.push(ReportItem::Harmonic(harmonic_line(
                &a.name, device_set, r, opts, &quantity,
            )));
        }
    }
    if let Some(sw) = &s.sweep {
        let largest = sw
            .peaks
            .iter()
            // Plant outputs only: a device's internal outputs and the ratios to the
            // normalising channel are curves of another kind.
            .filter(|p| p.peak.is_finite() && output(&p.channel).is_some())
            .max_by(|x, y| x.peak.total_cmp(&y.peak))
            .map(|p| Peak {
                load_case: p.load_case.clone(),
                devices: p.devices.clone(),
                channel: p.channel.clone(),
                value: p.peak,
                quantity: quantity(&p.channel),
                at_hz: p.at_hz,
            });
        out.push(ReportItem::Sweep(SweepLine {
            analysis: a.name.clone(),
            freq_hz: (as_meant(sw.freq_lo_hz), as_meant(sw.freq_hi_hz)),
            points: sw.points,
            largest,
        }));
    }
    if let Some(st) = &s.stability {
        out.push(ReportItem::Stability(StabilityLine {
            analysis: a.name.clone(),
            stable: st.stable,
            least_damped: st.min_damping_ratio.map(|z| (z, st.least_damped_freq_hz)),
            unstable: st.unstable_poles.len(),
            rigid_body: (st.rigid_body_poles, st.rigid_body_threshold_hz),
            flight: st.flight_poles.len(),
        }));
    }
    if let (Some(t), AnalysisKind::Tune(spec)) = (&s.tuning, &a.kind) {
        for p in &t.parameters {
            let log = spec
                .variables
                .iter()
                .find(|v| model.devices[v.device].recipe.name == p.device && v.parameter == p.name)
                .is_none_or(|v| v.scale == crate::tuning::VariableScale::Logarithmic);
            if let Some(side) = on_bound(p, log) {
                out.push(ReportItem::OnBound {
                    analysis: a.name.clone(),
                    device: p.device.clone(),
                    parameter: p.name.clone(),
                    side,
                    bound: if side == "lower" { p.lower } else { p.upper },
                });
            }
        }
        out.push(ReportItem::Tuning(TuningLine {
            analysis: a.name.clone(),
            kind: a.kind.name(),
            device_set: t.device_set.clone(),
            evaluations: (t.evaluations, t.failed_evaluations),
            pi_percent: (
                t.pi_percent,
                rotorvib_objective::pi_percent(t.j_start, t.j0),
            ),
            added_mass_kg: t.added_mass_kg,
            parameters: t.parameters.clone(),
        }));
    }
    let band: Option<(Vec<BandPoint<'_>>, String)> = if let Some(r) = &s.rpm {
        Some((
            r.iter()
                .map(|x| (x.load_case.as_str(), x.devices.clone(), x.rpm, x.pi_percent))
                .collect(),
            "rpm".into(),
        ))
    } else {
        s.parameter.as_ref().map(|r| {
            (
                r.iter()
                    .map(|x| {
                        let dev = if x.devices.is_empty() {
                            "nominal".to_string()
                        } else {
                            x.devices.join("+")
                        };
                        (x.load_case.as_str(), dev, x.value, x.pi_percent)
                    })
                    .collect(),
                model
                    .family
                    .as_ref()
                    .map_or("parameter".into(), |f| f.parameter().to_string()),
            )
        })
    };
    if let Some((records, over)) = band {
        let mut groups: Vec<BandGroup<'_>> = Vec::new();
        for (lc, dev, x, pi) in records {
            match groups.iter_mut().find(|g| g.0 == lc && g.1 == dev) {
                Some(g) => g.2.push((x, pi)),
                None => groups.push((lc, dev, vec![(x, pi)])),
            }
        }
        // Per load case the records come nominal first, then the analysis' device sets in
        // order: the k-th other group of a load case is its k-th set.
        let set_names: Vec<&str> = a
            .device_sets
            .iter()
            .map(|&i| model.device_sets[i].name.as_str())
            .collect();
        let mut seen: Vec<(&str, usize)> = Vec::new();
        for (lc, dev, points) in groups {
            if dev == "nominal" {
                continue;
            }
            let k = match seen.iter_mut().find(|x| x.0 == lc) {
                Some(x) => {
                    x.1 += 1;
                    x.1
                }
                None => {
                    seen.push((lc, 0));
                    0
                }
            };
            let dev = set_names.get(k).map_or(dev, |n| n.to_string());
            let lo = points.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
            let hi = points.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
            let worst = points
                .iter()
                .copied()
                .max_by(|x, y| x.1.total_cmp(&y.1))
                .map_or((f64::NAN, f64::NAN), |(x, pi)| (pi, x));
            let line = BandLine {
                analysis: a.name.clone(),
                load_case: lc.to_string(),
                device_set: dev,
                over: (over.clone(), lo, hi),
                points: points.len(),
                worst_pi_percent: worst,
            };
            out.push(if s.rpm.is_some() {
                ReportItem::Rpm(line)
            } else {
                ReportItem::Parameter(line)
            });
        }
    }
    if let Some(records) = &s.control {
        for r in records {
            out.push(ReportItem::Control(ControlLine {
                analysis: a.name.clone(),
                load_case: r.load_case.clone(),
                devices: r.devices.clone(),
                actuators: r.actuators.clone(),
                pi_percent: r.pi_percent,
                forces_n: r
                    .control
                    .as_ref()
                    .map(|c| c.actuators.iter().map(|x| x.force_n).collect()),
                limits_exceeded: r.control.as_ref().is_some_and(|c| c.limits_exceeded),
            }));
        }
    }
    if let Some(records) = &s.feedback {
        for r in records {
            out.push(ReportItem::Feedback(FeedbackLine {
                analysis: a.name.clone(),
                load_case: r.load_case.clone(),
                devices: r.devices.clone(),
                controllers: r.controllers.clone(),
                pi_percent: r.pi_percent,
                unstable_poles: r.stability.unstable_poles.clone(),
            }));
        }
    }
    if let Some(st) = &s.study {
        out.push(ReportItem::Study(StudyLine {
            analysis: a.name.clone(),
            rows: st.rows,
            first_sample: st.first_sample,
            samples: st.plan.samples,
            method: st.plan.method.name(),
            evaluated: st.plan.analysis.clone(),
            pi_percent: (st.pi_percent.mean, st.pi_percent.p5, st.pi_percent.p95),
            probability_pi_positive: st.probability_pi_positive,
            unstable: st.unstable_samples,
        }));
    }
    if let Some(m) = &s.modes {
        out.push(ReportItem::Modes(ModesLine {
            analysis: a.name.clone(),
            models: m
                .models
                .iter()
                .map(|x| {
                    (
                        x.model.clone(),
                        x.n_modes,
                        x.n_rigid,
                        x.first_elastic_hz.first().copied(),
                    )
                })
                .collect(),
        }));
    }
}

fn harmonic_line(
    analysis: &str,
    device_set: String,
    r: &HarmonicRecord,
    opts: &ReportOptions,
    quantity: &dyn Fn(&str) -> Quantity,
) -> HarmonicLine {
    let largest = r
        .sensors
        .iter()
        .map(|s| s.nominal)
        .filter(|x| x.is_finite())
        .fold(0.0, f64::max);
    let floor = opts.significant_fraction * largest;
    let significant: Vec<_> = r
        .sensors
        .iter()
        .filter(|s| s.nominal > 0.0 && s.nominal >= floor)
        .collect();
    let worst = significant
        .iter()
        .filter_map(|s| s.ratio.map(|ratio| (ratio, s)))
        .max_by(|x, y| x.0.total_cmp(&y.0))
        .map(|(ratio, s)| WorstChannel {
            channel: s.channel.clone(),
            ratio,
            with_devices: s.with_devices,
            nominal: s.nominal,
            quantity: quantity(&s.channel),
        });
    let ratios: Vec<f64> = significant.iter().filter_map(|s| s.ratio).collect();
    HarmonicLine {
        analysis: analysis.to_string(),
        load_case: r.load_case.clone(),
        device_set: if r.devices.is_empty() {
            "nominal".into()
        } else {
            device_set
        },
        freq_hz: r.freq_hz,
        worst,
        mean_ratio: (!ratios.is_empty()).then(|| ratios.iter().sum::<f64>() / ratios.len() as f64),
        significant: (significant.len(), r.sensors.len()),
        pi_percent: r.pi_percent,
        added_mass_kg: r.added_mass_kg,
        stability: r.stability.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::harmonic::SensorRecord;
    use std::collections::BTreeMap;

    fn sensor(channel: &str, nominal: f64, with: f64) -> SensorRecord {
        SensorRecord {
            channel: channel.into(),
            axis: "z".into(),
            nominal,
            with_devices: with,
            ratio: Some(with / nominal),
        }
    }

    #[test]
    fn worst_is_taken_among_the_channels_that_matter() {
        // A channel at 1 % of the largest with a large ratio is left out of "worst".
        let r = HarmonicRecord {
            load_case: "lc".into(),
            devices: vec!["davi".into()],
            freq_hz: 25.0,
            sensors: vec![
                sensor("seat.az", 1.0, 0.2),
                sensor("cabin.az", 0.5, 0.4),
                sensor("cab4.ay", 0.01, 0.0132),
            ],
            j: 1.0,
            j0: 2.0,
            pi_percent: -50.0,
            added_mass_kg: 0.7,
            parameters: BTreeMap::new(),
            stability: StabilitySummary {
                stable: true,
                min_damping_ratio: Some(0.02),
                unstable_poles: Vec::new(),
                max_floquet_multiplier: None,
            },
            harmonic_balance: None,
        };
        let l = harmonic_line("h", "set".into(), &r, &ReportOptions::default(), &|_| {
            Quantity::Acceleration
        });
        let w = l.worst.unwrap();
        assert_eq!(w.channel, "cabin.az");
        assert!((w.ratio - 0.8).abs() < 1e-15 && w.with_devices == 0.4);
        assert_eq!(l.significant, (2, 3));
        assert!((l.mean_ratio.unwrap() - 0.5).abs() < 1e-15);
        // With the fraction 0 every channel counts.
        let all = harmonic_line(
            "h",
            "set".into(),
            &r,
            &ReportOptions {
                significant_fraction: 0.0,
            },
            &|_| Quantity::Acceleration,
        );
        assert_eq!(all.worst.unwrap().channel, "cab4.ay");
    }

    #[test]
    fn a_value_on_its_bound_is_found_on_the_scale_searched() {
        let p = |value| TunedValue {
            device: "msa".into(),
            name: "k".into(),
            unit: "N/m".into(),
            value,
            start: 5e4,
            lower: 2e4,
            upper: 2e5,
        };
        assert_eq!(on_bound(&p(2e4), true), Some("lower"));
        assert_eq!(on_bound(&p(2e5 * (1.0 - 1e-9)), true), Some("upper"));
        assert_eq!(on_bound(&p(6e4), true), None);
        assert_eq!(on_bound(&p(2e4 + 1.0), false), None);
    }
}
