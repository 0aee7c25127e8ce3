//! Design studies: the `study` analysis draws samples of scenario quantities (device
//! parameters, the rotor speed, the stiffness of beams, rods and bushings and the mass of
//! lumped masses of a structure plant), runs a harmonic or tune analysis of the scenario on each
//! sample, and reduces the rows to statistics (docs/studies.md).
//!
//! # Determinism
//!
//! Sample `i` is a pure function of `(seed, i)`: its unit draws come from the ChaCha8 stream
//! `i` of the generator seeded by `seed` (one draw per quantity, in `vary` order); a Latin
//! hypercube's permutations (one per quantity) come from the streams 2⁶³ + j of the same seed,
//! so they depend on the seed and the sample count only. Each sample is computed on one thread
//! with sequential kernels. Rows are therefore identical for any thread count and any split of
//! the sample range, and the statistics, computed from all rows in index order, too.
//!
//! # Library API (what the run path, `rotorvib run --shard` and the Python package use)
//!
//! ```text
//! pub fn study_plan(model: &Model, analysis: &str) -> Result<StudyPlan, RunError>
//! impl StudyPlan {
//!     pub fn samples(&self) -> usize                      // the sample count
//!     pub fn parameter_names(&self) -> Vec<String>         // the drawn quantities (targets)
//!     pub fn analysis(&self) -> &str                       // the harmonic or tune analysis run
//!     pub fn header(&self) -> &StudyHeader                 // what finish_study needs
//!     pub fn draw(&self, i: usize) -> Vec<f64>             // sample i's drawn values
//!     pub fn run_samples(&self, range: Range<usize>, threads: usize)
//!         -> Result<Vec<StudyRow>, RunError>
//! }
//! pub fn run_study_samples(model: &Model, analysis: &str, range: Range<usize>, threads: usize)
//!     -> Result<Vec<StudyRow>, RunError>
//! pub fn finish_study(header: &StudyHeader, name: &str, rows: &[StudyRow])
//!     -> Result<(StudySummary, CsvTable), RunError>        // name: the study analysis'
//! // in rotorvib_assembly::run:
//! pub fn run_with_studies(model: &Model, opts: &RunOptions,
//!     progress: &(dyn Fn(Progress<'_>) + Sync), runner: &StudyRunner<'_>)
//!     -> Result<RunOutput, RunError>
//! ```
//!
//! [`study_plan`] replays the tune analyses before the study (their optimum carries over, as
//! in a run), so that a plan built in another process draws and evaluates the same samples.
//! [`StudyRow`], [`StudyHeader`] and [`StudySummary`] are serde `Serialize + Deserialize`: rows
//! computed elsewhere (a Dask worker, a shard) are turned into the table, the statistics and,
//! through `rotorvib-results`, the histogram by [`finish_study`], or by a whole
//! [`run_with_studies`] whose [`StudyRunner`] returns them. Rows must come in index order and
//! cover the range once; [`finish_study`] refuses them otherwise.

use super::*;
use crate::model::study::{
    ElementKind, SamplingMethod, Spread, StudyDistribution, StudySpec, StudyTarget,
};
use crate::model::{Analysis, AnalysisKind, Model};
use crate::run::*;
use crate::structure::{Reduction, StructureModel};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{RngCore, SeedableRng};
use rayon::prelude::*;
use rotorvib_io::{CsvCell, CsvTable};
use rotorvib_ss::{FrequencyResponse, FrfOptions, Parallelism};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::ops::Range;

/// The `study` kind in the registry.
pub(crate) const KIND: AnalysisKindInfo = AnalysisKindInfo {
    name: "study",
    help: "design study: samples of device parameters, rotor.rpm and structural factors (vary), a harmonic or tune analysis run per sample (analysis); keys: method (monte-carlo, latin-hypercube, grid), seed (0), samples, pi_limit_percent, ratio_limit",
    validate,
};

/// One drawn quantity of a study, resolved against the scenario at the study's place.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyParameter {
    /// The target (the table's column).
    pub target: String,
    /// `normal` or `uniform`.
    pub distribution: String,
    /// Its nominal value (SI; rpm for `rotor.rpm`; 1 for a factor).
    pub nominal: f64,
    /// Normal: the mean.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean: Option<f64>,
    /// Normal: the standard deviation.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sd: Option<f64>,
    /// Uniform: the lower bound.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lower: Option<f64>,
    /// Uniform: the upper bound.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub upper: Option<f64>,
    /// Grid: the number of levels.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub levels: Option<usize>,
}

/// What a study is, independent of its rows: what [`finish_study`] needs to build the table and
/// the statistics (it travels in `summary.json`, so a merge needs no scenario).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyHeader {
    /// The analysis run on every sample.
    pub analysis: String,
    /// Its kind: `harmonic`, or `tune` (re-tuned per sample).
    pub analysis_kind: String,
    /// The load case evaluated.
    pub load_case: String,
    /// The devices of the evaluated set.
    pub devices: Vec<String>,
    /// The sampling method.
    pub method: SamplingMethod,
    /// The seed.
    pub seed: u64,
    /// The study's sample count (all shards together).
    pub samples: usize,
    /// The drawn quantities.
    pub parameters: Vec<StudyParameter>,
    /// Re-tuned studies: the tuned parameters (`device.parameter`), one column each.
    pub tuned: Vec<String>,
    /// The PI limit, percent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pi_limit_percent: Option<f64>,
    /// The worst-ratio limit.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ratio_limit: Option<f64>,
}

/// One sample's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyRow {
    /// The sample index (0-based).
    pub index: usize,
    /// The drawn values, in the order of [`StudyHeader::parameters`].
    pub values: Vec<f64>,
    /// Re-tuned studies: the tuned values, in the order of [`StudyHeader::tuned`].
    pub tuned: Vec<f64>,
    /// J with the devices.
    pub j: f64,
    /// J₀ of the sample's nominal plant (fixtures only).
    pub j0: f64,
    /// PI = (J/J₀ − 1)·100 %.
    pub pi_percent: f64,
    /// The largest with/without-devices amplitude ratio over the sensors (`None` when every
    /// nominal amplitude is zero).
    pub worst_ratio: Option<f64>,
    /// The sensor of the worst ratio.
    pub worst_channel: String,
    /// Closed-loop stability (elastic and device poles).
    pub stable: bool,
    /// The least damping ratio of the elastic and device poles.
    pub min_damping_ratio: Option<f64>,
}

/// Mean, standard deviation and percentiles of one column.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Statistics {
    /// Arithmetic mean.
    pub mean: f64,
    /// Sample standard deviation (n − 1); `None` for a single row.
    pub sd: Option<f64>,
    /// Smallest value.
    pub min: f64,
    /// 5th percentile (linear interpolation between order statistics).
    pub p5: f64,
    /// Median.
    pub p50: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Largest value.
    pub max: f64,
}

/// Counts of PI in equal bins (what the histogram plot draws).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Histogram {
    /// The quantity (`pi_percent`).
    pub quantity: String,
    /// Bin edges (bins + 1, ascending).
    pub edges: Vec<f64>,
    /// Rows per bin (the last bin includes its upper edge).
    pub counts: Vec<usize>,
}

/// A study in `summary.json`: its header, the statistics of its rows and the histogram.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudySummary {
    /// What the study is.
    #[serde(flatten)]
    pub plan: StudyHeader,
    /// The rows of the table (the sample count, unless the folder is a shard).
    pub rows: usize,
    /// The first row's sample index.
    pub first_sample: usize,
    /// J over the rows.
    pub j: Statistics,
    /// PI over the rows, percent.
    pub pi_percent: Statistics,
    /// The worst sensor ratio over the rows that have one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub worst_ratio: Option<Statistics>,
    /// The fraction of rows with PI > 0 (the devices make J worse).
    pub probability_pi_positive: f64,
    /// The fraction of rows with PI above `pi_limit_percent`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub probability_pi_above_limit: Option<f64>,
    /// The fraction of rows whose worst ratio is above `ratio_limit`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub probability_ratio_above_limit: Option<f64>,
    /// Rows with an unstable closed loop.
    pub unstable_samples: usize,
    /// Their fraction.
    pub probability_unstable: f64,
    /// PI in bins.
    pub histogram: Histogram,
    /// The histogram plot's file name.
    pub plot: String,
}

/// How a run gets its studies' rows.
pub struct StudyRunner<'a> {
    /// The rows of a study, in index order: all samples for a whole run, one slice for a shard,
    /// or rows computed elsewhere (a cluster).
    pub rows: &'a (dyn Fn(&StudyPlan) -> Result<Vec<StudyRow>, RunError> + Sync),
    /// Only the studies are reported (a shard after the first): the other analyses are not
    /// run, except the tune analyses before a study, whose optimum it starts from.
    pub studies_only: bool,
}

impl std::fmt::Debug for StudyRunner<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StudyRunner")
            .field("studies_only", &self.studies_only)
            .finish_non_exhaustive()
    }
}

/// A study ready to draw and evaluate samples: the scenario as it stands at the study's place
/// (earlier tunings carried over), the prepared plant, the Latin-hypercube permutations and the
/// reduced structure components that no sample changes.
#[derive(Debug, Clone)]
pub struct StudyPlan {
    name: String,
    header: StudyHeader,
    spec: StudySpec,
    model: Model,
    wrapped: Analysis,
    frf: FrequencyResponse,
    structure: Option<StructureModel>,
    /// Reduced components (as the plant exports them), `None` where a sample rebuilds them.
    reduced: Vec<Option<rotorvib_cms::Component>>,
    lhs: Vec<Vec<u32>>,
    omega0_rad_s: f64,
}

impl StudyPlan {
    /// The study's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The number of samples.
    pub fn samples(&self) -> usize {
        self.spec.samples
    }

    /// The drawn quantities (their targets), in row order.
    pub fn parameter_names(&self) -> Vec<String> {
        self.spec.vary.iter().map(|v| v.name.clone()).collect()
    }

    /// The harmonic or tune analysis run on every sample.
    pub fn analysis(&self) -> &str {
        &self.spec.analysis
    }

    /// What [`finish_study`] needs.
    pub fn header(&self) -> &StudyHeader {
        &self.header
    }

    /// The drawn values of sample `i` (SI; rpm for `rotor.rpm`; factors for structural
    /// targets), a pure function of the seed and `i`.
    ///
    /// # Panics
    /// When `i` is not below [`StudyPlan::samples`] (an internal invariant of the callers).
    pub fn draw(&self, i: usize) -> Vec<f64> {
        assert!(i < self.spec.samples, "sample {i} of {}", self.spec.samples);
        let n = self.spec.samples;
        let units: Vec<f64> = match self.spec.method {
            SamplingMethod::MonteCarlo => {
                let mut rng = sample_rng(self.spec.seed, i);
                self.spec.vary.iter().map(|_| open_unit(&mut rng)).collect()
            }
            SamplingMethod::LatinHypercube => {
                let mut rng = sample_rng(self.spec.seed, i);
                self.lhs
                    .iter()
                    .map(|perm| (perm[i] as f64 + open_unit(&mut rng)) / n as f64)
                    .collect()
            }
            SamplingMethod::Grid => {
                // Mixed radix, the last quantity fastest.
                let mut rest = i;
                let mut u = vec![0.0; self.spec.vary.len()];
                for (j, v) in self.spec.vary.iter().enumerate().rev() {
                    let k = rest % v.levels;
                    rest /= v.levels;
                    u[j] = (k as f64 + 0.5) / v.levels as f64;
                }
                u
            }
        };
        self.header
            .parameters
            .iter()
            .zip(units)
            .map(|(p, u)| match (p.mean, p.sd, p.lower, p.upper) {
                (Some(m), Some(s), _, _) => m + s * inverse_normal_cdf(u),
                (_, _, Some(lo), Some(hi)) => lo + u * (hi - lo),
                _ => unreachable!("a resolved distribution"),
            })
            .collect()
    }

    /// Evaluates samples `range` on `threads` worker threads (each sample on one thread with
    /// sequential kernels); the rows come in index order and do not depend on `threads`.
    ///
    /// # Errors
    /// [`RunError::Objective`] for a range beyond the sample count or `threads` = 0; the first
    /// failing sample's error, naming the sample and its drawn values.
    pub fn run_samples(
        &self,
        range: Range<usize>,
        threads: usize,
    ) -> Result<Vec<StudyRow>, RunError> {
        if range.start > range.end || range.end > self.spec.samples || threads == 0 {
            return Err(RunError::Study {
                analysis: self.name.clone(),
                reason: format!(
                    "samples {}..{} on {threads} threads: the study has samples 0..{} and needs at least one thread",
                    range.start, range.end, self.spec.samples
                ),
            });
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| RunError::Study {
                analysis: self.name.clone(),
                reason: format!("cannot start {threads} worker threads: {e}"),
            })?;
        pool.install(|| {
            range
                .into_par_iter()
                .map_init(one_thread, |one, i| match one {
                    Ok(_) if crate::cancel::is_requested() => Err(RunError::Cancelled {
                        analysis: self.name.clone(),
                    }),
                    Ok(p) => p.install(|| self.evaluate(i)),
                    Err(e) => Err(self.sample_error(i, &self.draw(i), e)),
                })
                .collect::<Result<Vec<_>, _>>()
        })
    }

    fn sample_error(&self, i: usize, values: &[f64], e: impl std::fmt::Display) -> RunError {
        let drawn: Vec<String> = self
            .spec
            .vary
            .iter()
            .zip(values)
            .map(|(v, x)| format!("{} = {x}", v.name))
            .collect();
        RunError::Study {
            analysis: self.name.clone(),
            reason: format!("sample {i} ({}): {e}", drawn.join(", ")),
        }
    }

    /// One sample: the drawn values applied to a copy of the scenario, the plant rebuilt if a
    /// structural quantity changed, then the wrapped analysis.
    fn evaluate(&self, i: usize) -> Result<StudyRow, RunError> {
        let values = self.draw(i);
        let fail = |e: &dyn std::fmt::Display| self.sample_error(i, &values, e);
        let mut model = self.model.clone();
        let mut factors: Vec<Vec<(ElementKind, Option<u64>, f64)>> =
            vec![Vec::new(); self.reduced.len()];
        for (v, &x) in self.spec.vary.iter().zip(&values) {
            match &v.target {
                StudyTarget::Device { device, parameter } => {
                    model.devices[*device]
                        .recipe
                        .params
                        .push((parameter.clone(), x));
                }
                StudyTarget::OccupantMass { device } => {
                    model.devices[*device]
                        .recipe
                        .params
                        .push((rotorvib_human::BODY_MASS_KEY.to_string(), x));
                }
                StudyTarget::RotorRpm => {
                    let omega = x * 2.0 * PI / 60.0;
                    if !(omega.is_finite() && omega > 0.0) {
                        return Err(fail(&format!("rotor speed {x} rpm is not positive")));
                    }
                    let scale = omega / self.omega0_rad_s;
                    model.rotor.omega_rad_s = omega;
                    for lc in &mut model.load_cases {
                        lc.omega_rad_s *= scale;
                    }
                }
                StudyTarget::Element {
                    component,
                    element,
                    id,
                } => factors[*component].push((*element, *id, x)),
            }
        }
        let rebuilt;
        let frf = if factors.iter().any(|f| !f.is_empty()) {
            let s = self
                .structure
                .as_ref()
                .expect("structural targets have a structure");
            let mut comps = Vec::with_capacity(factors.len());
            for (ci, f) in factors.iter().enumerate() {
                if f.is_empty() {
                    comps.push(
                        self.reduced[ci]
                            .clone()
                            .expect("untouched components are cached"),
                    );
                    continue;
                }
                let mut el = s.components[ci]
                    .elements
                    .clone()
                    .expect("scaled components have elements");
                for &(kind, id, x) in f {
                    scale_elements(&mut el, kind, id, x);
                }
                let name = s.components[ci].component.name().to_string();
                let c = el
                    .build(&name)
                    .map_err(|e| fail(&format!("component `{name}`: {e}")))?;
                comps.push(
                    crate::structure::reduce_component(s, ci, &c, Reduction::AsSpecified)
                        .map_err(|e| fail(&e))?,
                );
            }
            let sys = crate::structure::assemble_components(s, comps).map_err(|e| fail(&e))?;
            let mm = crate::structure::export_system(s, &sys, &[]).map_err(|e| fail(&e))?;
            model.plant = mm.state_space;
            rebuilt = prepare(&model).map_err(|e| fail(&e))?;
            &rebuilt
        } else {
            &self.frf
        };
        let opts = RunOptions {
            parallelism: Parallelism::Sequential,
        };
        let mut lines = Vec::new();
        let mut tuned = Vec::new();
        // The sample's devices, built once and (for a re-tuned study) tuned in place.
        let mut built = Built::new(&model).map_err(|e| fail(&e))?;
        let eval = match &self.wrapped.kind {
            AnalysisKind::Tune(t) => {
                let (s, _) = tune(&model, &self.wrapped, t, frf, &mut built, &opts, &mut lines)
                    .map_err(|e| fail(&e))?;
                tuned = s.parameters.iter().map(|p| p.value).collect();
                carry_over(&mut model, &s);
                Analysis {
                    name: self.wrapped.name.clone(),
                    kind: AnalysisKind::Harmonic,
                    load_cases: self.wrapped.load_cases.clone(),
                    device_sets: vec![t.set],
                    sensors: None,
                }
            }
            _ => self.wrapped.clone(),
        };
        let (records, _) = harmonic(&model, &eval, frf, &built).map_err(|e| fail(&e))?;
        let r = records
            .into_iter()
            .next()
            .expect("one load case and one device set");
        let worst = r
            .sensors
            .iter()
            .filter_map(|s| s.ratio.map(|x| (x, &s.channel)))
            .fold(None::<(f64, &String)>, |acc, (x, ch)| match acc {
                Some((y, _)) if y >= x => acc,
                _ => Some((x, ch)),
            });
        Ok(StudyRow {
            index: i,
            values,
            tuned,
            j: r.j,
            j0: r.j0,
            pi_percent: r.pi_percent,
            worst_ratio: worst.map(|w| w.0),
            worst_channel: worst.map(|w| w.1.clone()).unwrap_or_default(),
            stable: r.stability.stable,
            min_damping_ratio: r.stability.min_damping_ratio,
        })
    }
}

/// A pool of one thread: a sample (and what a plan computes once) runs inside one, so that the
/// linear algebra's own parallelism (faer's `Par::rayon(0)` takes the current pool's size)
/// is one thread whatever the caller's pool, and the numbers do not depend on it.
fn one_thread() -> Result<rayon::ThreadPool, String> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .map_err(|e| format!("cannot start a worker thread: {e}"))
}

/// The plant's prepared frequency response, as a run prepares it.
fn prepare(model: &Model) -> Result<FrequencyResponse, RunError> {
    let mut frf_opts = FrfOptions::auto();
    frf_opts.rigid_body_threshold_rad_s = model.rigid_body_threshold_rad_s;
    FrequencyResponse::prepare(&model.plant, &frf_opts).map_err(|e| RunError::Plant {
        analysis: "(plant preparation)".into(),
        source: e,
    })
}

/// Writes a tuning's optimum into the device recipes, for what runs after it.
pub(crate) fn carry_over(model: &mut Model, s: &TuningSummary) {
    for p in &s.parameters {
        let di = model
            .devices
            .iter()
            .position(|d| d.recipe.name == p.device)
            .expect("tuned devices exist");
        model.devices[di]
            .recipe
            .params
            .push((p.name.clone(), p.value));
    }
}

fn scale_elements(el: &mut rotorvib_cms::Model, kind: ElementKind, id: Option<u64>, x: f64) {
    let hit = |e: u64| id.is_none_or(|i| i == e);
    match kind {
        ElementKind::Beam => {
            for b in el.beams.iter_mut().filter(|b| hit(b.id)) {
                b.e_pa *= x;
                b.g_pa *= x;
            }
        }
        ElementKind::Rod => {
            for r in el.rods.iter_mut().filter(|r| hit(r.id)) {
                match &mut r.stiffness {
                    rotorvib_cms::RodStiffness::Material { e_pa, .. } => *e_pa *= x,
                    rotorvib_cms::RodStiffness::Spring { k_n_m } => *k_n_m *= x,
                }
            }
        }
        ElementKind::Bushing => {
            for b in el.bushings.iter_mut().filter(|b| hit(b.id)) {
                for row in &mut b.stiffness {
                    for k in row {
                        *k *= x;
                    }
                }
            }
        }
        ElementKind::Mass => {
            for m in el.masses.iter_mut().filter(|m| hit(m.id)) {
                m.mass_kg *= x;
                for row in &mut m.inertia_kg_m2 {
                    for v in row {
                        *v *= x;
                    }
                }
            }
        }
    }
}

/// The generator of sample `i`: stream `i` of ChaCha8 seeded by `seed`.
fn sample_rng(seed: u64, i: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(i as u64);
    rng
}

/// A uniform draw in the open interval (0, 1): (k + ½)/2⁵³ with k the top 53 bits.
fn open_unit(rng: &mut ChaCha8Rng) -> f64 {
    ((rng.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
}

/// The Latin-hypercube permutations of `n` strata, one per quantity: Fisher–Yates on the
/// streams 2⁶³ + j of the seed.
fn lhs_permutations(seed: u64, n: usize, vars: usize) -> Vec<Vec<u32>> {
    (0..vars)
        .map(|j| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream((1u64 << 63) + j as u64);
            let mut p: Vec<u32> = (0..n as u32).collect();
            for k in (1..n).rev() {
                // An index in 0..=k without modulo bias worth speaking of (k < 2³²).
                let r = ((rng.next_u64() as u128 * (k as u128 + 1)) >> 64) as usize;
                p.swap(k, r);
            }
            p
        })
        .collect()
}

/// Φ⁻¹(p), the standard normal quantile, for p in (0, 1): Acklam's rational approximation
/// (relative error below 1.2e-9 over the whole range).
pub fn inverse_normal_cdf(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    const LOW: f64 = 0.02425;
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < LOW {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - LOW {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

/// Builds the plan of the study `a` from the scenario as it stands at the study's place.
pub(crate) fn plan_at(
    model: &Model,
    a: &Analysis,
    spec: &StudySpec,
) -> Result<StudyPlan, RunError> {
    let err = |reason: String| RunError::Study {
        analysis: a.name.clone(),
        reason,
    };
    one_thread()
        .map_err(err)?
        .install(|| plan_one_thread(model, a, spec))
}

/// [`plan_at`] on one thread: the untouched components' reductions, the nominal plant (rebuilt
/// from the structure where the plant is the structure alone) and its preparation.
fn plan_one_thread(model: &Model, a: &Analysis, spec: &StudySpec) -> Result<StudyPlan, RunError> {
    let err = |reason: String| RunError::Study {
        analysis: a.name.clone(),
        reason,
    };
    let wrapped = model
        .analyses
        .iter()
        .find(|x| x.name == spec.analysis)
        .cloned()
        .ok_or_else(|| err(format!("no analysis named '{}'", spec.analysis)))?;
    let omega0 = model.rotor.omega_rad_s;
    let mut parameters = Vec::new();
    for v in &spec.vary {
        let nominal = match &v.target {
            StudyTarget::Device { device, parameter } => model.devices[*device]
                .recipe
                .parameters(omega0)
                .map_err(|e| err(e.to_string()))?
                .into_iter()
                .find(|p| p.name == *parameter)
                .map(|p| p.value)
                .ok_or_else(|| {
                    err(format!(
                        "device '{}' has no parameter '{parameter}'",
                        model.devices[*device].recipe.name
                    ))
                })?,
            StudyTarget::OccupantMass { device } => {
                let r = &model.devices[*device].recipe;
                let given = r
                    .params
                    .iter()
                    .rev()
                    .find(|(k, _)| k == rotorvib_human::BODY_MASS_KEY)
                    .map(|(_, v)| *v);
                let default = r
                    .descriptor()
                    .ok()
                    .and_then(|p| p.parameter(rotorvib_human::BODY_MASS_KEY))
                    .and_then(|p| match p.presence {
                        rotorvib_devices::Presence::Default(v) => Some(v),
                        _ => None,
                    });
                given
                    .or(default)
                    .ok_or_else(|| err(format!("device '{}' is not an occupant", r.name)))?
            }
            StudyTarget::RotorRpm => omega0 * 60.0 / (2.0 * PI),
            StudyTarget::Element { .. } => 1.0,
        };
        let abs = |s: Spread, reference: f64| match s {
            Spread::Absolute(x) => x,
            Spread::Relative(f) => f * reference,
        };
        let mut p = StudyParameter {
            target: v.name.clone(),
            distribution: String::new(),
            nominal,
            mean: None,
            sd: None,
            lower: None,
            upper: None,
            levels: (spec.method == SamplingMethod::Grid).then_some(v.levels),
        };
        match v.distribution {
            StudyDistribution::Normal { mean, sd } => {
                let m = mean.unwrap_or(nominal);
                p.distribution = "normal".into();
                p.mean = Some(m);
                p.sd = Some(abs(sd, m.abs()));
            }
            StudyDistribution::Uniform { lower, upper } => {
                let bound = |s: Spread| match s {
                    Spread::Absolute(x) => x,
                    Spread::Relative(f) => nominal * (1.0 + f),
                };
                p.distribution = "uniform".into();
                let (lo, hi) = (bound(lower), bound(upper));
                p.lower = Some(lo.min(hi));
                p.upper = Some(lo.max(hi));
            }
        }
        parameters.push(p);
    }
    let (analysis_kind, set, tuned) = match &wrapped.kind {
        AnalysisKind::Tune(t) => (
            "tune",
            t.set,
            t.variables
                .iter()
                .map(|v| format!("{}.{}", model.devices[v.device].recipe.name, v.parameter))
                .collect(),
        ),
        AnalysisKind::Harmonic => ("harmonic", wrapped.device_sets[0], Vec::new()),
        _ => {
            return Err(err(format!(
                "'{}' is not a harmonic or tune analysis",
                wrapped.name
            )));
        }
    };
    let header = StudyHeader {
        analysis: wrapped.name.clone(),
        analysis_kind: analysis_kind.into(),
        load_case: model.load_cases[wrapped.load_cases[0]].name.clone(),
        devices: model.device_sets[set]
            .members
            .iter()
            .map(|&i| model.devices[i].recipe.name.clone())
            .collect(),
        method: spec.method,
        seed: spec.seed,
        samples: spec.samples,
        parameters,
        tuned,
        pi_limit_percent: spec.pi_limit_percent,
        ratio_limit: spec.ratio_limit,
    };
    let structural: Vec<usize> = spec
        .vary
        .iter()
        .filter_map(|v| match v.target {
            StudyTarget::Element { component, .. } => Some(component),
            _ => None,
        })
        .collect();
    let mut working = model.clone();
    working.structure = None;
    let (structure, reduced) = match (&model.structure, spec.bare_structure) {
        (Some(s), true) => {
            // The components no sample touches are reduced once, here.
            let reduced = s
                .components
                .iter()
                .enumerate()
                .map(|(ci, c)| {
                    crate::structure::reduce_component(s, ci, &c.component, Reduction::AsSpecified)
                })
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| err(e.to_string()))?;
            // The nominal plant, rebuilt here on one thread like every sample's.
            let sys = crate::structure::assemble_components(s, reduced.clone())
                .map_err(|e| err(e.to_string()))?;
            working.plant = crate::structure::export_system(s, &sys, &[])
                .map_err(|e| err(e.to_string()))?
                .state_space;
            let reduced: Vec<Option<rotorvib_cms::Component>> = reduced
                .into_iter()
                .enumerate()
                .map(|(ci, c)| (!structural.contains(&ci)).then_some(c))
                .collect();
            if structural.is_empty() {
                (None, Vec::new())
            } else {
                (Some(s.clone()), reduced)
            }
        }
        _ => (None, Vec::new()),
    };
    let frf = prepare(&working)?;
    let lhs = if spec.method == SamplingMethod::LatinHypercube {
        lhs_permutations(spec.seed, spec.samples, spec.vary.len())
    } else {
        Vec::new()
    };
    Ok(StudyPlan {
        name: a.name.clone(),
        header,
        spec: spec.clone(),
        model: working,
        wrapped,
        frf,
        structure,
        reduced,
        lhs,
        omega0_rad_s: omega0,
    })
}

/// The plan of the study `analysis` of `model`: the tune analyses before it are run first and
/// their optimum carried over, as a run does.
///
/// # Errors
/// [`RunError::Objective`] when `model` has no study of that name; the plant's preparation and
/// the earlier tunings' errors.
pub fn study_plan(model: &Model, analysis: &str) -> Result<StudyPlan, RunError> {
    let pos = model
        .analyses
        .iter()
        .position(|a| a.name == analysis && matches!(a.kind, AnalysisKind::Study(_)))
        .ok_or_else(|| RunError::Study {
            analysis: analysis.to_string(),
            reason: format!(
                "the scenario has no study analysis named '{analysis}' (its studies: {})",
                model
                    .analyses
                    .iter()
                    .filter(|a| matches!(a.kind, AnalysisKind::Study(_)))
                    .map(|a| a.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        })?;
    let mut m = model.clone();
    let frf = prepare(&m)?;
    let opts = RunOptions {
        parallelism: Parallelism::Sequential,
    };
    let mut built = Built::new(&m)?;
    for a in &model.analyses[..pos] {
        if let AnalysisKind::Tune(t) = &a.kind {
            let (s, _) = tune(&m, a, t, &frf, &mut built, &opts, &mut Vec::new())?;
            carry_over(&mut m, &s);
        }
    }
    let a = &model.analyses[pos];
    let AnalysisKind::Study(spec) = &a.kind else {
        unreachable!("found as a study")
    };
    plan_at(&m, a, spec)
}

/// Rows `range` of the study `analysis` of `model` on `threads` threads:
/// `study_plan(model, analysis)?.run_samples(range, threads)`.
///
/// # Errors
/// As [`study_plan`] and [`StudyPlan::run_samples`].
pub fn run_study_samples(
    model: &Model,
    analysis: &str,
    range: Range<usize>,
    threads: usize,
) -> Result<Vec<StudyRow>, RunError> {
    study_plan(model, analysis)?.run_samples(range, threads)
}

/// Linear interpolation between order statistics (numpy's default): `sorted` ascending, q in
/// [0, 1].
pub fn percentile(sorted: &[f64], q: f64) -> f64 {
    let h = q * (sorted.len() - 1) as f64;
    let lo = h.floor() as usize;
    let hi = h.ceil() as usize;
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

fn statistics(values: &[f64]) -> Statistics {
    let n = values.len();
    let mean = values.iter().sum::<f64>() / n as f64;
    let sd = (n > 1)
        .then(|| (values.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt());
    let mut s = values.to_vec();
    s.sort_by(f64::total_cmp);
    Statistics {
        mean,
        sd,
        min: s[0],
        p5: percentile(&s, 0.05),
        p50: percentile(&s, 0.5),
        p95: percentile(&s, 0.95),
        max: s[n - 1],
    }
}

fn histogram(values: &[f64]) -> Histogram {
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = if hi > lo {
        (lo, hi)
    } else {
        (lo - 0.5, hi + 0.5)
    };
    let bins = ((values.len() as f64).sqrt().ceil() as usize).clamp(1, 40);
    let width = (hi - lo) / bins as f64;
    let edges: Vec<f64> = (0..=bins)
        .map(|k| if k == bins { hi } else { lo + k as f64 * width })
        .collect();
    let mut counts = vec![0; bins];
    for &x in values {
        let k = (((x - lo) / width).floor() as usize).min(bins - 1);
        counts[k] += 1;
    }
    Histogram {
        quantity: "pi_percent".into(),
        edges,
        counts,
    }
}

/// The table's columns: `sample`, the drawn quantities, `tuned.…` for re-tuned studies, then
/// `j`, `j0`, `pi_percent`, `worst_ratio`, `worst_channel`, `stable`, `min_damping_ratio`.
pub fn study_columns(header: &StudyHeader) -> Vec<String> {
    let mut c = vec!["sample".to_string()];
    c.extend(header.parameters.iter().map(|p| p.target.clone()));
    c.extend(header.tuned.iter().map(|t| format!("tuned.{t}")));
    c.extend(
        [
            "j",
            "j0",
            "pi_percent",
            "worst_ratio",
            "worst_channel",
            "stable",
            "min_damping_ratio",
        ]
        .map(String::from),
    );
    c
}

/// The table and the statistics of a study's rows (all of them, or a shard's contiguous
/// slice), in index order.
///
/// # Errors
/// [`RunError::Objective`] for no rows, rows out of order or with gaps, beyond the sample count,
/// or with the wrong number of values.
pub fn finish_study(
    header: &StudyHeader,
    name: &str,
    rows: &[StudyRow],
) -> Result<(StudySummary, CsvTable), RunError> {
    let err = |reason: String| RunError::Study {
        analysis: name.to_string(),
        reason,
    };
    let Some(first) = rows.first() else {
        return Err(err("a study needs at least one row".into()));
    };
    for (k, r) in rows.iter().enumerate() {
        if r.index != first.index + k || r.index >= header.samples {
            return Err(err(format!(
                "row {k} is sample {}, expected {} (rows must be consecutive samples in 0..{})",
                r.index,
                first.index + k,
                header.samples
            )));
        }
        if r.values.len() != header.parameters.len() || r.tuned.len() != header.tuned.len() {
            return Err(err(format!(
                "sample {} has {} drawn and {} tuned values, the study {} and {}",
                r.index,
                r.values.len(),
                r.tuned.len(),
                header.parameters.len(),
                header.tuned.len()
            )));
        }
    }
    let mut table = CsvTable::new(study_columns(header));
    for r in rows {
        let mut row = vec![CsvCell::Int(r.index as i64)];
        row.extend(r.values.iter().map(|&v| CsvCell::Real(v)));
        row.extend(r.tuned.iter().map(|&v| CsvCell::Real(v)));
        row.extend([
            CsvCell::Real(r.j),
            CsvCell::Real(r.j0),
            CsvCell::Real(r.pi_percent),
            r.worst_ratio
                .map_or(CsvCell::Text(String::new()), CsvCell::Real),
            CsvCell::Text(r.worst_channel.clone()),
            CsvCell::Text(r.stable.to_string()),
            r.min_damping_ratio
                .map_or(CsvCell::Text(String::new()), CsvCell::Real),
        ]);
        table.rows.push(row);
    }
    let n = rows.len() as f64;
    let pi: Vec<f64> = rows.iter().map(|r| r.pi_percent).collect();
    let j: Vec<f64> = rows.iter().map(|r| r.j).collect();
    let ratios: Vec<f64> = rows.iter().filter_map(|r| r.worst_ratio).collect();
    let frac = |c: usize| c as f64 / n;
    let unstable = rows.iter().filter(|r| !r.stable).count();
    let summary = StudySummary {
        plan: header.clone(),
        rows: rows.len(),
        first_sample: first.index,
        j: statistics(&j),
        pi_percent: statistics(&pi),
        worst_ratio: (!ratios.is_empty()).then(|| statistics(&ratios)),
        probability_pi_positive: frac(pi.iter().filter(|&&p| p > 0.0).count()),
        probability_pi_above_limit: header
            .pi_limit_percent
            .map(|l| frac(pi.iter().filter(|&&p| p > l).count())),
        probability_ratio_above_limit: header
            .ratio_limit
            .map(|l| frac(ratios.iter().filter(|&&r| r > l).count())),
        unstable_samples: unstable,
        probability_unstable: frac(unstable),
        histogram: histogram(&pi),
        plot: format!("{name}-pi.svg"),
    };
    Ok((summary, table))
}

/// Runs a study inside a run: its plan at this place of the scenario, its rows from the
/// runner, the table and the statistics.
pub(crate) fn run_study(
    model: &Model,
    a: &Analysis,
    spec: &StudySpec,
    runner: &StudyRunner<'_>,
) -> Result<(StudySummary, CsvTable), RunError> {
    let plan = plan_at(model, a, spec)?;
    let rows = (runner.rows)(&plan)?;
    let (s, table) = finish_study(&plan.header, &a.name, &rows)?;
    Ok((s, table))
}

/// The kind's own keys, validated.
pub(crate) fn validate(
    cx: &KindCx<'_>,
    a: &AnalysisSpec,
    name: &str,
    d: &mut Diagnostics,
) -> Option<AnalysisKind> {
    let r = cx.spec.rotor.get_ref();
    let omega = match (&r.rpm, &r.omega_rad_s) {
        (Some(rpm), None) => Some(rpm.get_ref() * 2.0 * PI / 60.0),
        (None, Some(w)) => Some(*w.get_ref()),
        _ => None,
    }
    .filter(|w| w.is_finite() && *w > 0.0);
    crate::model::study::validate_study(cx.spec, cx.structure, cx.devices, omega, a, name, d)
        .map(AnalysisKind::Study)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_normal_matches_known_quantiles() {
        // Φ⁻¹ at 0.5, 0.975, 0.8413447460685429 (Φ(1)), 1e-6 (tail).
        assert_eq!(inverse_normal_cdf(0.5), 0.0);
        assert!((inverse_normal_cdf(0.975) - 1.959_963_984_540_054).abs() < 3e-9);
        assert!((inverse_normal_cdf(0.841_344_746_068_542_9) - 1.0).abs() < 2e-9);
        assert!((inverse_normal_cdf(1e-6) + 4.753_424_308_822_899).abs() < 1e-8);
        // Symmetry Φ⁻¹(1 − p) = −Φ⁻¹(p).
        for p in [1e-9, 0.01, 0.2, 0.4] {
            assert!((inverse_normal_cdf(1.0 - p) + inverse_normal_cdf(p)).abs() < 1e-8);
        }
    }

    #[test]
    fn percentiles_interpolate_order_statistics() {
        let s: Vec<f64> = (0..=100).map(f64::from).collect();
        assert_eq!(percentile(&s, 0.05), 5.0);
        assert_eq!(percentile(&s, 0.5), 50.0);
        let s = [1.0, 2.0, 4.0, 8.0];
        // h = 0.95·3 = 2.85: 4 + 0.85·4.
        assert!((percentile(&s, 0.95) - 7.4).abs() < 1e-12);
        let st = statistics(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]);
        assert_eq!(st.mean, 5.0);
        // Sample variance 32/7.
        assert!((st.sd.unwrap() - (32.0f64 / 7.0).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn latin_hypercube_permutations_are_permutations_and_seeded() {
        let p = lhs_permutations(7, 1000, 3);
        for perm in &p {
            let mut s = perm.clone();
            s.sort_unstable();
            assert!(s.iter().enumerate().all(|(k, &v)| v as usize == k));
        }
        assert_ne!(p[0], p[1]);
        assert_eq!(p, lhs_permutations(7, 1000, 3));
        assert_ne!(p, lhs_permutations(8, 1000, 3));
    }

    #[test]
    fn open_unit_draws_have_uniform_moments() {
        // Mean 1/2 and variance 1/12 within 5 standard errors over 20 000 draws of 20 streams.
        let mut sum = 0.0;
        let mut sq = 0.0;
        let n = 20_000;
        for i in 0..20 {
            let mut rng = sample_rng(3, i);
            for _ in 0..n / 20 {
                let u = open_unit(&mut rng);
                assert!(u > 0.0 && u < 1.0);
                sum += u;
                sq += u * u;
            }
        }
        let mean = sum / n as f64;
        let var = sq / n as f64 - mean * mean;
        assert!((mean - 0.5).abs() < 5.0 * (1.0f64 / 12.0 / n as f64).sqrt());
        assert!((var - 1.0 / 12.0).abs() < 0.005);
    }

    #[test]
    fn histogram_counts_every_value_once() {
        let v: Vec<f64> = (0..100).map(|k| (k as f64).sin()).collect();
        let h = histogram(&v);
        assert_eq!(h.counts.iter().sum::<usize>(), 100);
        assert_eq!(h.edges.len(), h.counts.len() + 1);
        assert_eq!(
            *h.edges.last().unwrap(),
            v.iter().copied().fold(f64::MIN, f64::max)
        );
    }
}
