//! The `stability` analysis: closed-loop poles, natural frequencies, damping ratios and the
//! verdict, rigid-body and flight poles apart.

use super::*;
use crate::model::{Analysis, AnalysisKind, Model};
use crate::run::*;
use faer::c64;
use rotorvib_io::{CsvCell, CsvTable};
use rotorvib_ss::{FrequencyResponse, stability};
use serde::Serialize;
use std::f64::consts::PI;

/// The `stability` kind in the registry.
pub(crate) const KIND: AnalysisKindInfo = AnalysisKindInfo {
    name: "stability",
    help: "poles, natural frequencies, damping ratios and the verdict (rigid-body poles apart)",
    validate,
};

/// The stability fields of a harmonic record.
#[derive(Debug, Clone, Serialize)]
pub struct StabilitySummary {
    /// No elastic or device pole in the right half-plane.
    pub stable: bool,
    /// Least damping ratio of the elastic and device poles.
    pub min_damping_ratio: Option<f64>,
    /// Unstable poles `[re, im]`, rad/s (empty when stable); for a periodic loop the unstable
    /// Floquet exponents ln(μ)/T.
    pub unstable_poles: Vec<[f64; 2]>,
    /// A periodic loop (an anisotropic mast absorber in the set): the largest modulus of the
    /// Floquet multipliers of its elastic and device modes (stable when < 1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_floquet_multiplier: Option<f64>,
}

/// The fields of a stability analysis.
#[derive(Debug, Clone, Serialize)]
pub struct StabilityDetail {
    /// Verdict on the elastic poles.
    pub stable: bool,
    /// Least damping ratio of the elastic poles.
    pub min_damping_ratio: Option<f64>,
    /// Natural frequency of the least-damped elastic pole, Hz.
    pub least_damped_freq_hz: Option<f64>,
    /// Unstable elastic poles `[re, im]`, rad/s.
    pub unstable_poles: Vec<[f64; 2]>,
    /// Number of rigid-body poles (reported apart).
    pub rigid_body_poles: usize,
    /// The rigid-body threshold, Hz.
    pub rigid_body_threshold_hz: f64,
    /// Flight-mechanics poles `[re, im]`, rad/s (interconnect plants with a flight block):
    /// reported apart, out of the verdict.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub flight_poles: Vec<[f64; 2]>,
}

/// A closed-loop verdict as reported in a harmonic record.
pub(crate) struct Verdict {
    pub(crate) stable: bool,
    pub(crate) min_damping_ratio: Option<f64>,
    pub(crate) unstable: Vec<[f64; 2]>,
    pub(crate) max_floquet_multiplier: Option<f64>,
}

impl From<&rotorvib_ss::Stability> for Verdict {
    fn from(s: &rotorvib_ss::Stability) -> Self {
        Verdict {
            stable: s.stable,
            min_damping_ratio: s.min_damping_ratio,
            unstable: s
                .unstable
                .iter()
                .map(|p| [p.value.re, p.value.im])
                .collect(),
            max_floquet_multiplier: None,
        }
    }
}

pub(crate) fn stability_table(
    model: &Model,
    a: &Analysis,
    frf: &FrequencyResponse,
) -> Result<(StabilityDetail, CsvTable), RunError> {
    let all: Vec<c64> = frf.poles().iter().map(|p| p.value).collect();
    let flight = crate::loops::flight_poles(model, &model.plant).map_err(|e| loop_err(a, e))?;
    let is_flight = |p: &c64| {
        flight
            .iter()
            .any(|f| (f - p).norm() <= 1e-8 * p.norm().max(1.0))
    };
    let poles: Vec<c64> = all.iter().copied().filter(|p| !is_flight(p)).collect();
    let v = stability(&poles, model.rigid_body_threshold_rad_s);
    let mut table = CsvTable::new([
        "re_rad_s",
        "im_rad_s",
        "natural_freq_hz",
        "damping_ratio",
        "class",
    ]);
    for p in rotorvib_ss::damp(&all, model.rigid_body_threshold_rad_s) {
        table.rows.push(vec![
            CsvCell::Real(p.value.re),
            CsvCell::Real(p.value.im),
            CsvCell::Real(p.natural_freq_hz),
            CsvCell::Real(p.damping_ratio),
            CsvCell::Text(
                if is_flight(&p.value) {
                    "flight"
                } else {
                    match p.class {
                        rotorvib_ss::PoleClass::RigidBody => "rigid-body",
                        rotorvib_ss::PoleClass::Elastic => "elastic",
                    }
                }
                .into(),
            ),
        ]);
    }
    Ok((
        StabilityDetail {
            stable: v.stable,
            min_damping_ratio: v.min_damping_ratio,
            least_damped_freq_hz: v.least_damped.map(|p| p.natural_freq_hz),
            unstable_poles: v
                .unstable
                .iter()
                .map(|p| [p.value.re, p.value.im])
                .collect(),
            rigid_body_poles: v.rigid_body.len(),
            rigid_body_threshold_hz: model.rigid_body_threshold_rad_s / (2.0 * PI),
            flight_poles: flight.iter().map(|p| [p.re, p.im]).collect(),
        },
        table,
    ))
}

/// The kind's own keys, validated.
pub(crate) fn validate(
    cx: &KindCx<'_>,
    _a: &AnalysisSpec,
    _name: &str,
    _d: &mut Diagnostics,
) -> Option<AnalysisKind> {
    let _ = cx;
    Some(AnalysisKind::Stability)
}
