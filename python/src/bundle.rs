//! A scenario and the data files it names, as bytes that travel to a machine without the
//! client's file system (a Dask worker), laid out there as they are here.
//!
//! The files are found from the scenario itself: every string of a TOML file that names an
//! existing file relative to that file's folder (`A.mtx`, `inputs.csv`, `frame.op4:KAA` for the
//! OP4 file, `generic-5-blade/airframe.toml`) is taken, and a TOML file taken is read the same
//! way in turn. The paths are kept relative to the deepest folder that holds them all, so that
//! `../data/A.mtx` still resolves. A file the scenario reads but this search missed cannot go
//! unnoticed: the client loads the scenario from the bundle before sending it, and a missing
//! file is then the scenario error it would be anywhere.

use crate::errors;
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use std::collections::BTreeSet;
use std::path::{Component, Path, PathBuf};

/// At most this many bytes travel in one bundle (the sum of its files).
const MAX_BUNDLE_BYTES: u64 = 2 << 30;

fn strings(v: &toml::Value, out: &mut Vec<String>) {
    match v {
        toml::Value::String(s) => out.push(s.clone()),
        toml::Value::Array(a) => a.iter().for_each(|x| strings(x, out)),
        toml::Value::Table(t) => t.values().for_each(|x| strings(x, out)),
        _ => {}
    }
}

/// `path` without `.` and with `..` folded, as the file system would resolve it (symlinks
/// aside: they are followed by `canonicalize` below).
fn canonical(path: &Path) -> Option<PathBuf> {
    path.canonicalize().ok()
}

/// The files of a scenario: itself first, then what it names, transitively; canonical paths.
pub(crate) fn collect(scenario: &Path) -> Result<Vec<PathBuf>, String> {
    let first = canonical(scenario)
        .ok_or_else(|| format!("{}: cannot read the file", scenario.display()))?;
    let mut seen: BTreeSet<PathBuf> = BTreeSet::new();
    let mut order = Vec::new();
    let mut queue = vec![first];
    while let Some(file) = queue.pop() {
        if !seen.insert(file.clone()) {
            continue;
        }
        order.push(file.clone());
        let is_toml = file
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("toml"));
        if !is_toml {
            continue;
        }
        // A TOML file that does not parse is left to the loader, whose message has its place.
        let Ok(text) = std::fs::read_to_string(&file) else {
            continue;
        };
        let Ok(value) = text.parse::<toml::Table>() else {
            continue;
        };
        let mut found = Vec::new();
        strings(&toml::Value::Table(value), &mut found);
        let base = file.parent().map(Path::to_path_buf).unwrap_or_default();
        for s in found {
            let p = rotorvib_io::matrix_file(&s);
            if p.as_os_str().is_empty() || s.contains('\n') {
                continue;
            }
            let candidate = base.join(p);
            if candidate.is_file()
                && let Some(c) = canonical(&candidate)
                && !seen.contains(&c)
            {
                queue.push(c);
            }
        }
    }
    Ok(order)
}

/// The deepest folder holding every file.
fn common_root(files: &[PathBuf]) -> PathBuf {
    let mut root: Vec<Component<'_>> = files[0]
        .parent()
        .map(|p| p.components().collect())
        .unwrap_or_default();
    for f in &files[1..] {
        let comps: Vec<Component<'_>> = f
            .parent()
            .map(|p| p.components().collect())
            .unwrap_or_default();
        let n = root.iter().zip(&comps).take_while(|(a, b)| a == b).count();
        root.truncate(n);
    }
    root.iter().collect()
}

/// A bundle for Python: the scenario's relative path and every file's relative path and bytes.
type Bundle<'py> = (String, Vec<(String, Bound<'py, PyBytes>)>);

/// scenario_bundle(path) -> (scenario's relative path, [(relative path, bytes)])
///
/// The scenario and every data file it names (see the module docs), relative to the deepest
/// folder that holds them all. Raises ScenarioError when the scenario cannot be read, and
/// RunError when the files exceed 2 GiB.
#[pyfunction]
pub fn scenario_bundle<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bundle<'py>> {
    let files = py
        .detach(|| collect(&path))
        .map_err(|e| errors::unreadable(&path, &e))?;
    let root = common_root(&files);
    let mut total = 0u64;
    let mut out = Vec::with_capacity(files.len());
    for f in &files {
        let rel = f.strip_prefix(&root).map_err(|_| {
            errors::plain(
                "RunError",
                format!("{}: outside {}", f.display(), root.display()),
            )
        })?;
        let rel = rel
            .components()
            .map(|c| c.as_os_str().to_string_lossy().into_owned())
            .collect::<Vec<_>>()
            .join("/");
        let len = std::fs::metadata(f).map(|m| m.len()).unwrap_or(0);
        total += len;
        if total > MAX_BUNDLE_BYTES {
            return Err(errors::plain(
                "RunError",
                format!(
                    "{}: the scenario's files exceed {} bytes; too large to send to workers",
                    path.display(),
                    MAX_BUNDLE_BYTES
                ),
            ));
        }
        let bytes = std::fs::read(f).map_err(|e| errors::unreadable(f, &e.to_string()))?;
        out.push((rel, PyBytes::new(py, &bytes)));
    }
    let scenario_rel = out[0].0.clone();
    Ok((scenario_rel, out))
}
