//! The `modes` analysis of a scenario with a structure plant: the normal modes of the full
//! structure, `K φ = ω² M φ`, then those of its Craig–Bampton reductions with the mode counts
//! the analysis names, so that convergence can be read down the table (a reduced model's
//! frequencies are upper bounds of the full model's, by Rayleigh–Ritz).

use super::*;
use crate::model::{Analysis, AnalysisKind, Model};
use crate::structure::{ModeRow, StructureError, mode_table};
use rotorvib_io::{CsvCell, CsvTable};
use serde::Serialize;
use thiserror::Error;

/// The `modes` kind in the registry.
pub(crate) const KIND: AnalysisKindInfo = AnalysisKindInfo {
    name: "modes",
    help: "normal modes of a structure plant, full and Craig–Bampton reduced; keys: cb_modes = [N, …] (default [])",
    validate,
};

/// How many elastic frequencies per model the summary lists.
pub const SUMMARY_ELASTIC_MODES: usize = 6;

/// A `modes` analysis that cannot be computed.
#[derive(Debug, Error)]
pub enum ModesError {
    /// The analysis is not a `modes` analysis.
    #[error("analysis '{analysis}': not a modes analysis")]
    NotModes {
        /// The analysis.
        analysis: String,
    },
    /// The scenario's plant is not a structure.
    #[error("analysis '{analysis}': a modes analysis needs a structure plant")]
    NoStructure {
        /// The analysis.
        analysis: String,
    },
    /// The structure could not be reduced, assembled or solved.
    #[error("analysis '{analysis}': {source}")]
    Structure {
        /// The analysis.
        analysis: String,
        /// The cause (names the structure file and the component).
        source: StructureError,
    },
}

/// One model (`full` or `cb-N`) in the summary of a `modes` analysis.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelModes {
    /// `full` or `cb-N`.
    pub model: String,
    /// Number of modes of the model (its generalized coordinates).
    pub n_modes: usize,
    /// Number of rigid-body modes (below the structure's rigid-body threshold).
    pub n_rigid: usize,
    /// The first [`SUMMARY_ELASTIC_MODES`] elastic frequencies, Hz, ascending.
    pub first_elastic_hz: Vec<f64>,
}

/// The summary of a `modes` analysis, for `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModesSummary {
    /// The structure's name.
    pub structure: String,
    /// Modes below this frequency are rigid-body modes, Hz.
    pub rigid_threshold_hz: f64,
    /// `full` first, then each reduction in the order of `cb_modes`.
    pub models: Vec<ModelModes>,
}

/// The mode table of a `modes` analysis: rows `model,index,freq_hz,description` (`model` is
/// `full` or `cb-N`, `index` 1-based in ascending frequency, `description` the dominant motion,
/// prefixed `rigid:` for rigid-body modes), and its summary (the first elastic frequencies of
/// each model).
///
/// # Errors
/// [`ModesError::NotModes`] if `a` is not a modes analysis, [`ModesError::NoStructure`] if the
/// plant is not a structure, [`ModesError::Structure`] if a reduction or an eigenproblem fails.
///
/// ```
/// use rotorvib_assembly::{load_scenario, modes::modes_table};
/// let dir = tempfile::tempdir().unwrap();
/// // One 1 kg mass on 100 N/m in x (1e4 N/m in y and z): ω = 10, 100 and 100 rad/s.
/// std::fs::write(dir.path().join("sdof.toml"), r#"
/// [[components]]
/// name = "sdof"
/// kind = "elements"
/// nodes = [{ id = 1, xyz_m = [0.0, 0.0, 0.0] }]
/// bushings = [{ id = 1, nodes = [1], k = [100.0, 1e4, 1e4, 0.0, 0.0, 0.0] }]
/// masses = [{ id = 1, node = 1, mass_kg = 1.0 }]
/// [damping]
/// kind = "uniform"
/// zeta = 0.02
/// [export]
/// cutoff_hz = 100.0
/// [[sensors]]
/// name = "m.ax"
/// kind = "translation"
/// component = "sdof"
/// node = 1
/// direction = "x"
/// measure = "acceleration"
/// [[forces]]
/// name = "m.fx"
/// kind = "force"
/// component = "sdof"
/// node = 1
/// direction = "x"
/// "#).unwrap();
/// let scenario = r#"
/// [rotor]
/// blades = 4
/// rpm = 300.0
/// [plant]
/// kind = "structure"
/// structure = "sdof.toml"
/// [[analyses]]
/// name = "modes"
/// kind = "modes"
/// "#;
/// let model = load_scenario(&dir.path().join("s.toml"), scenario).unwrap();
/// let (summary, table) = modes_table(&model, &model.analyses[0]).unwrap();
/// assert_eq!(table.header, ["model", "index", "freq_hz", "description"]);
/// let f1 = summary.models[0].first_elastic_hz[0];
/// assert!((f1 - 10.0 / (2.0 * std::f64::consts::PI)).abs() < 1e-9);
/// ```
pub fn modes_table(model: &Model, a: &Analysis) -> Result<(ModesSummary, CsvTable), ModesError> {
    let AnalysisKind::Modes { cb_modes } = &a.kind else {
        return Err(ModesError::NotModes {
            analysis: a.name.clone(),
        });
    };
    let Some(s) = &model.structure else {
        return Err(ModesError::NoStructure {
            analysis: a.name.clone(),
        });
    };
    let rows = mode_table(s, cb_modes).map_err(|source| ModesError::Structure {
        analysis: a.name.clone(),
        source,
    })?;
    let mut table = CsvTable::new(["model", "index", "freq_hz", "description"]);
    for r in &rows {
        table.rows.push(vec![
            CsvCell::Text(r.model.clone()),
            CsvCell::Int(r.index as i64),
            CsvCell::Real(r.freq_hz),
            CsvCell::Text(r.description.clone()),
        ]);
    }
    let labels =
        std::iter::once("full".to_string()).chain(cb_modes.iter().map(|n| format!("cb-{n}")));
    let models = labels.map(|label| summarize(&label, &rows)).collect();
    Ok((
        ModesSummary {
            structure: s.name.clone(),
            rigid_threshold_hz: s.rigid_threshold_hz,
            models,
        },
        table,
    ))
}

fn summarize(label: &str, rows: &[ModeRow]) -> ModelModes {
    let of: Vec<&ModeRow> = rows.iter().filter(|r| r.model == label).collect();
    let rigid = |r: &ModeRow| r.description.starts_with("rigid:");
    ModelModes {
        model: label.to_string(),
        n_modes: of.len(),
        n_rigid: of.iter().filter(|r| rigid(r)).count(),
        first_elastic_hz: of
            .iter()
            .filter(|r| !rigid(r))
            .take(SUMMARY_ELASTIC_MODES)
            .map(|r| r.freq_hz)
            .collect(),
    }
}

/// The kind's own keys, validated.
pub(crate) fn validate(
    cx: &KindCx<'_>,
    a: &AnalysisSpec,
    name: &str,
    d: &mut Diagnostics,
) -> Option<AnalysisKind> {
    let KindCx {
        spec, structure, ..
    } = *cx;
    validate_modes(spec, a, name, structure, d)
}

pub(crate) fn validate_modes(
    spec: &ScenarioSpec,
    a: &AnalysisSpec,
    name: &str,
    structure: Option<&StructureModel>,
    d: &mut Diagnostics,
) -> Option<AnalysisKind> {
    if spec.plant.get_ref().kind.get_ref() != "structure" {
        d.at(
            &a.kind.span(),
            format!(
                "analysis '{name}': a modes analysis needs a structure plant ([plant] kind = \"structure\")"
            ),
        );
        return None;
    }
    let mut cb_modes = Vec::new();
    if let Some(c) = &a.cb_modes {
        for &n in c.get_ref() {
            if !(0..=100_000).contains(&n) {
                d.at(
                    &c.span(),
                    format!("analysis '{name}': cb_modes entries must be mode counts between 0 and 100000, got {n}"),
                );
                return None;
            }
            if cb_modes.contains(&(n as usize)) {
                d.at(
                    &c.span(),
                    format!("analysis '{name}': cb_modes lists {n} twice"),
                );
                return None;
            }
            cb_modes.push(n as usize);
        }
        if let Some(s) = structure
            && !cb_modes.is_empty()
            && !s.has_reductions()
        {
            d.at(
                &c.span(),
                format!(
                    "analysis '{name}': cb_modes needs a component with a [components.cb] table (its boundary) in {}",
                    s.file.display()
                ),
            );
            return None;
        }
    }
    Some(AnalysisKind::Modes { cb_modes })
}
