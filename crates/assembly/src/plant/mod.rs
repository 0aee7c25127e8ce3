//! Plant building: a scenario's `[plant]` table read into a state-space plant with named
//! channels, whatever its kind (matrices, structure, interconnect, family, rotor).

use crate::diag::Diagnostics;
use crate::model::*;
use crate::schema::{ChannelSpec, PlantSpec};
use crate::structure::{StructureError, StructureModel};
use faer::Mat;
use rotorvib_io::Matrix;
use rotorvib_ss::{Channel, Quantity, StateSpace};
use std::collections::HashSet;
use std::f64::consts::PI;
use std::path::Path;
use toml::Spanned;
mod family;
mod flight;
mod interconnect;
mod rotor;
mod structure;
pub(crate) use family::*;
pub(crate) use flight::*;
pub(crate) use interconnect::*;
pub(crate) use rotor::*;
pub(crate) use structure::*;

/// Reads a matrix named `file.mtx`, `file.op4:NAME` or `file.mat:NAME` (rotorvib-io's
/// `MatrixSource`), relative to `base`.
pub(crate) fn read_matrix(
    base: &Path,
    spec: &Spanned<String>,
    key: &str,
    d: &mut Diagnostics,
) -> Option<Mat<f64>> {
    let source = match rotorvib_io::MatrixSource::parse(spec.get_ref()) {
        Ok(source) => source.resolve(base),
        Err(e) => {
            d.at(&spec.span(), format!("plant.{key}: {e}"));
            return None;
        }
    };
    let path = source.path.clone();
    let result = source.read();
    match result {
        Ok(Matrix::Real(m)) => Some(m),
        Ok(Matrix::Complex(_)) => {
            d.at(
                &spec.span(),
                format!(
                    "plant.{key}: {} holds complex values; a plant is real",
                    path.display()
                ),
            );
            None
        }
        Err(e) => {
            d.at(&spec.span(), format!("plant.{key}: {e}"));
            None
        }
    }
}

pub(crate) fn default_axis(name: &str) -> String {
    let last = name.rsplit('.').next().unwrap_or(name);
    match last.chars().last() {
        Some(c @ ('x' | 'y' | 'z')) if last.len() >= 2 => c.to_string(),
        _ => "none".into(),
    }
}

pub(crate) fn parse_channel_list(
    list: &[Spanned<ChannelSpec>],
    kind: &str,
    d: &mut Diagnostics,
) -> Vec<(Channel, String)> {
    let mut out = Vec::new();
    let mut seen = HashSet::new();
    for c in list {
        let c = c.get_ref();
        let name = c.name.get_ref();
        if !seen.insert(name.clone()) {
            d.at(
                &c.name.span(),
                format!("{kind} channel '{name}' is listed twice"),
            );
        }
        if name.is_empty() || name.chars().any(|ch| ch.is_whitespace() || ch == ',') {
            d.at(
                &c.name.span(),
                format!("{kind} channel name '{name}' must be non-empty, without spaces or commas"),
            );
        }
        let q = match Quantity::parse(c.quantity.get_ref()) {
            Some(q) => q,
            None => {
                d.at(
                    &c.quantity.span(),
                    format!(
                        "{kind} channel '{name}': unknown quantity '{}' (one of {})",
                        c.quantity.get_ref(),
                        Quantity::ALL.map(|q| q.name()).join(", ")
                    ),
                );
                Quantity::Signal
            }
        };
        let axis = c
            .axis
            .as_ref()
            .map(|a| a.get_ref().clone())
            .unwrap_or_else(|| default_axis(name));
        out.push((Channel::new(name.clone(), q), axis));
    }
    out
}

pub(crate) fn read_channel_file(
    base: &Path,
    spec: &Spanned<String>,
    kind: &str,
    d: &mut Diagnostics,
) -> Vec<(Channel, String)> {
    let path = base.join(spec.get_ref());
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) => {
            d.at(
                &spec.span(),
                format!("{kind}s_file: cannot read {}: {e}", path.display()),
            );
            return Vec::new();
        }
    };
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') || (i == 0 && t.starts_with("name,")) {
            continue;
        }
        let f: Vec<&str> = t.split(',').map(str::trim).collect();
        if f.len() < 2 || f.len() > 3 {
            d.at(
                &spec.span(),
                format!(
                    "{}:{}: expected name,quantity[,axis]",
                    path.display(),
                    i + 1
                ),
            );
            continue;
        }
        match Quantity::parse(f[1]) {
            Some(q) => {
                let axis = f
                    .get(2)
                    .map(|s| s.to_string())
                    .unwrap_or_else(|| default_axis(f[0]));
                out.push((Channel::new(f[0], q), axis));
            }
            None => d.at(
                &spec.span(),
                format!("{}:{}: unknown quantity '{}'", path.display(), i + 1, f[1]),
            ),
        }
    }
    out
}

/// The plant's channels, known even when its matrices could not be read, so that every
/// reference to a channel is still checked.
pub(crate) struct PlantChannels {
    pub(crate) inputs: Vec<Channel>,
    pub(crate) outputs: Vec<Channel>,
}

impl PlantChannels {
    pub(crate) fn input(&self, name: &str) -> Option<usize> {
        self.inputs.iter().position(|c| c.name == name)
    }
    pub(crate) fn output(&self, name: &str) -> Option<usize> {
        self.outputs.iter().position(|c| c.name == name)
    }
}

pub(crate) struct BuiltPlant {
    pub(crate) plant: Option<StateSpace>,
    pub(crate) channels: PlantChannels,
    pub(crate) axes: Vec<String>,
    pub(crate) rigid_rad_s: f64,
    pub(crate) structure: Option<StructureModel>,
    pub(crate) flight_states: Vec<std::ops::Range<usize>>,
    pub(crate) family: Option<crate::family::PlantFamily>,
    pub(crate) family_eval: crate::family::EvalOptions,
    pub(crate) warnings: Vec<String>,
}

pub(crate) fn build_plant(
    p: &PlantSpec,
    whole: &std::ops::Range<usize>,
    base: &Path,
    rotor: Option<Rotor>,
    d: &mut Diagnostics,
) -> BuiltPlant {
    let mut built = BuiltPlant {
        plant: None,
        channels: PlantChannels {
            inputs: Vec::new(),
            outputs: Vec::new(),
        },
        axes: Vec::new(),
        rigid_rad_s: 2.0 * PI * 0.01,
        structure: None,
        flight_states: Vec::new(),
        family: None,
        family_eval: crate::family::EvalOptions {
            method: crate::family::Interpolation::Cubic,
            outside: crate::family::OutsideGrid::Clamp,
        },
        warnings: Vec::new(),
    };
    match p.kind.get_ref().as_str() {
        "state-space" => {
            if let Some(s) = &p.structure {
                d.at(
                    &s.span(),
                    "plant.structure belongs to kind = \"structure\"; a state-space plant takes a, b, c (or mat) and its channels",
                );
            }
        }
        "structure" => {
            build_structure_plant(p, whole, base, rotor, d, &mut built);
            return built;
        }
        "interconnect" => {
            build_interconnect_plant(p, whole, base, rotor, d, &mut built);
            return built;
        }
        "family" => {
            build_family_plant(p, whole, base, rotor, d, &mut built);
            return built;
        }
        other => {
            d.at(
                &p.kind.span(),
                format!(
                    "plant.kind '{other}' is not known (supported: \"state-space\", \"structure\", \"interconnect\", \"family\")"
                ),
            );
            return built;
        }
    }
    let need = |m: &Option<Spanned<String>>, key: &str, d: &mut Diagnostics| -> Option<Mat<f64>> {
        match m {
            Some(s) => read_matrix(base, s, key, d),
            None => {
                d.at(
                    whole,
                    format!("plant.{key} is missing: a state-space plant needs a, b and c"),
                );
                None
            }
        }
    };
    let (a, b, c, dm) = if let Some(mat) = &p.mat {
        for (k, v) in [("a", &p.a), ("b", &p.b), ("c", &p.c), ("d", &p.d)] {
            if let Some(v) = v {
                d.at(
                    &v.span(),
                    format!(
                        "plant.{k}: give the matrices either in plant.mat or as files, not both"
                    ),
                );
            }
        }
        let path = base.join(mat.get_ref());
        // A file that cannot be read is one problem, not one per variable.
        let file_failed = std::cell::Cell::new(false);
        let get = |name: &str, required: bool, d: &mut Diagnostics| -> Option<Mat<f64>> {
            if file_failed.get() {
                return None;
            }
            match rotorvib_io::read_mat_matrix(&path, name) {
                Ok(Matrix::Real(m)) => Some(m),
                Ok(Matrix::Complex(_)) => {
                    d.at(
                        &mat.span(),
                        format!(
                            "plant.mat: variable {name} in {} is complex; a plant is real",
                            path.display()
                        ),
                    );
                    None
                }
                Err(rotorvib_io::IoError::MatrixNotFound { .. }) if !required => None,
                Err(e @ rotorvib_io::IoError::MatrixNotFound { .. }) => {
                    d.at(&mat.span(), format!("plant.mat: {e}"));
                    None
                }
                Err(e) => {
                    file_failed.set(true);
                    d.at(&mat.span(), format!("plant.mat: {e}"));
                    None
                }
            }
        };
        (
            get("A", true, d),
            get("B", true, d),
            get("C", true, d),
            get("D", false, d),
        )
    } else {
        (
            need(&p.a, "a", d),
            need(&p.b, "b", d),
            need(&p.c, "c", d),
            p.d.as_ref().and_then(|s| read_matrix(base, s, "d", d)),
        )
    };
    let inputs = match (&p.inputs, &p.inputs_file) {
        (Some(l), None) => parse_channel_list(l, "input", d),
        (None, Some(f)) => read_channel_file(base, f, "input", d),
        (Some(_), Some(f)) => {
            d.at(
                &f.span(),
                "give the input channels once: inputs or inputs_file",
            );
            Vec::new()
        }
        (None, None) => {
            d.at(
                whole,
                "plant inputs are missing: give inputs = [{ name, quantity }, …] or inputs_file",
            );
            Vec::new()
        }
    };
    let outputs = match (&p.outputs, &p.outputs_file) {
        (Some(l), None) => parse_channel_list(l, "output", d),
        (None, Some(f)) => read_channel_file(base, f, "output", d),
        (Some(_), Some(f)) => {
            d.at(
                &f.span(),
                "give the output channels once: outputs or outputs_file",
            );
            Vec::new()
        }
        (None, None) => {
            d.at(
                whole,
                "plant outputs are missing: give outputs = [{ name, quantity }, …] or outputs_file",
            );
            Vec::new()
        }
    };
    let rigid_hz = match &p.rigid_body_threshold_hz {
        Some(v) => positive_finite(d, v, "plant.rigid_body_threshold_hz").unwrap_or(0.01),
        None => 0.01,
    };
    built.rigid_rad_s = 2.0 * PI * rigid_hz;
    built.axes = outputs.iter().map(|(_, a)| a.clone()).collect();
    built.channels = PlantChannels {
        inputs: inputs.iter().map(|x| x.0.clone()).collect(),
        outputs: outputs.iter().map(|x| x.0.clone()).collect(),
    };
    let (Some(a), Some(b), Some(c)) = (a, b, c) else {
        return built;
    };
    let dm = dm.unwrap_or_else(|| Mat::zeros(c.nrows(), b.ncols()));
    if inputs.len() != b.ncols() {
        d.at(
            whole,
            format!(
                "the plant has {} inputs (columns of B) but {} input channels are named",
                b.ncols(),
                inputs.len()
            ),
        );
        return built;
    }
    if outputs.len() != c.nrows() {
        d.at(
            whole,
            format!(
                "the plant has {} outputs (rows of C) but {} output channels are named",
                c.nrows(),
                outputs.len()
            ),
        );
        return built;
    }
    let key_of = |name: &str| -> Option<&Spanned<String>> {
        match name {
            "A" => p.a.as_ref(),
            "B" => p.b.as_ref(),
            "C" => p.c.as_ref(),
            "D" => p.d.as_ref(),
            _ => None,
        }
    };
    match StateSpace::new(
        a,
        b,
        c,
        dm,
        inputs.into_iter().map(|x| x.0).collect(),
        outputs.into_iter().map(|x| x.0).collect(),
    ) {
        Ok(ss) => {
            built.plant = Some(ss);
            built
        }
        // A duplicated channel name was already reported at its place in the list.
        Err(rotorvib_ss::SsError::DuplicateChannel { .. }) => built,
        Err(e) => {
            let span = match &e {
                rotorvib_ss::SsError::Dimension { name, .. }
                | rotorvib_ss::SsError::NonFinite { name, .. } => {
                    key_of(name).map(|s| s.span()).unwrap_or(whole.clone())
                }
                _ => whole.clone(),
            };
            d.at(&span, format!("the plant matrices do not fit: {e}"));
            built
        }
    }
}

/// One scenario diagnostic per problem of a structure file, at the scenario's `structure` key,
/// each message carrying the structure file's own place.
pub(crate) fn report_structure_error(
    e: &StructureError,
    at: &std::ops::Range<usize>,
    d: &mut Diagnostics,
) {
    match e {
        StructureError::Invalid { file, items } => {
            for it in items {
                let place = it
                    .place
                    .map(|p| format!(":{}:{}", p.line, p.col))
                    .unwrap_or_default();
                d.at(
                    at,
                    format!("plant.structure: {}{place}: {}", file.display(), it.message),
                );
            }
        }
        other => d.at(at, format!("plant.structure: {other}")),
    }
}
