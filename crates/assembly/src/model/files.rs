//! The files a scenario reads: the scenario itself, its plant's matrix, channel and structure
//! files (through subsystems and family points), and the matrix and DOF-map files of its
//! structures. The binary refuses a result folder that holds any of them, so that no run can
//! replace or remove its own input.

use crate::schema::{PlantSpec, ScenarioSpec};
use crate::structure::StructureSpec;
use rotorvib_io::matrix_file;
use std::path::{Path, PathBuf};

/// Every data file `spec` names, relative paths resolved against `base` (the scenario's folder),
/// each once, in the order named. A structure file that cannot be read or parsed contributes
/// only itself (its own error is reported by the plant's validation).
pub(crate) fn data_files(spec: &ScenarioSpec, base: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    plant_files(spec.plant.get_ref(), base, &mut out);
    for c in &spec.controllers {
        for (_, m) in super::controllers::controller_sources(c.get_ref()) {
            out.push(base.join(matrix_file(m.get_ref())));
        }
    }
    let mut unique = Vec::new();
    for p in out {
        if !unique.contains(&p) {
            unique.push(p);
        }
    }
    unique
}

fn plant_files(p: &PlantSpec, base: &Path, out: &mut Vec<PathBuf>) {
    for m in [&p.a, &p.b, &p.c, &p.d].into_iter().flatten() {
        out.push(base.join(matrix_file(m.get_ref())));
    }
    for f in [&p.mat, &p.inputs_file, &p.outputs_file]
        .into_iter()
        .flatten()
    {
        out.push(base.join(f.get_ref()));
    }
    if let Some(s) = &p.structure {
        let file = base.join(s.get_ref());
        structure_files(&file, out);
        out.push(file);
    }
    for s in p.subsystems.iter().flatten() {
        if let Some(sub) = &s.get_ref().plant {
            plant_files(sub.get_ref(), base, out);
        }
    }
    for point in p.points.iter().flatten() {
        plant_files(point.get_ref(), base, out);
    }
}

fn structure_files(file: &Path, out: &mut Vec<PathBuf>) {
    let Ok(text) = rotorvib_io::read_text(file) else {
        return;
    };
    let Ok(spec) = crate::diag::parse_toml::<StructureSpec>(&text) else {
        return;
    };
    let base = file.parent().unwrap_or(Path::new(""));
    for c in &spec.components {
        let c = c.get_ref();
        for m in [&c.k, &c.m].into_iter().flatten() {
            out.push(base.join(matrix_file(m.get_ref())));
        }
        if let Some(map) = &c.dof_map {
            out.push(base.join(map.get_ref()));
        }
    }
}
