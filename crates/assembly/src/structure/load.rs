//! Reading a structure file: the matrix and DOF-map sources, the value checks with their place,
//! and each component's build.

use super::*;
use crate::diag::Diagnostics;
use faer::Mat;
use rotorvib_cms::{CmsError, Component, ComponentSet, Dof, Node, parse_boundary};
use rotorvib_io::Matrix;
use std::collections::{BTreeSet, HashMap, HashSet};
use std::ops::Range;
use std::path::Path;
use toml::Spanned;

pub(crate) fn span<T>(s: &Spanned<T>) -> Range<usize> {
    s.span()
}

pub(crate) fn pos_finite(d: &mut Diagnostics, v: &Spanned<f64>, what: &str) -> f64 {
    let x = *v.get_ref();
    if !(x.is_finite() && x > 0.0) {
        d.at(
            &span(v),
            format!("{what} must be positive and finite, got {x}"),
        );
    }
    x
}

pub(crate) fn nonneg_finite(d: &mut Diagnostics, v: &Spanned<f64>, what: &str) -> f64 {
    let x = *v.get_ref();
    if !(x.is_finite() && x >= 0.0) {
        d.at(
            &span(v),
            format!("{what} must be non-negative and finite, got {x}"),
        );
    }
    x
}

pub(crate) fn vec3(d: &mut Diagnostics, v: &Spanned<Vec<f64>>, what: &str) -> Option<[f64; 3]> {
    let x = v.get_ref();
    if x.len() != 3 {
        d.at(
            &span(v),
            format!("{what} needs 3 values (x, y, z), got {}", x.len()),
        );
        return None;
    }
    if x.iter().any(|e| !e.is_finite()) {
        d.at(&span(v), format!("{what} must be finite"));
        return None;
    }
    Some([x[0], x[1], x[2]])
}

pub(crate) fn component_set(
    d: &mut Diagnostics,
    v: &Spanned<toml::Value>,
    what: &str,
) -> Option<ComponentSet> {
    let text = match v.get_ref() {
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::String(s) => s.clone(),
        other => {
            d.at(
                &span(v),
                format!(
                    "{what} must be NASTRAN components like 123456 (an integer or a string), got a {}",
                    other.type_str()
                ),
            );
            return None;
        }
    };
    match ComponentSet::parse(&text) {
        Ok(s) if !s.is_empty() => Some(s),
        Ok(_) => {
            d.at(&span(v), format!("{what} is empty"));
            None
        }
        Err(e) => {
            d.at(&span(v), format!("{what}: {}", strip_line(&e)));
            None
        }
    }
}

/// The reason of a `CmsError::Parse` without its `line 1:` prefix (the place is given by the
/// span instead).
pub(crate) fn strip_line(e: &CmsError) -> String {
    match e {
        CmsError::Parse { reason, .. } => reason.clone(),
        other => other.to_string(),
    }
}

/// Reads DOF lists given as one string of `grid components` lines or a list of such strings.
pub(crate) fn dof_list(
    d: &mut Diagnostics,
    v: &Spanned<toml::Value>,
    what: &str,
) -> Option<Vec<Dof>> {
    let lines: Vec<String> = match v.get_ref() {
        toml::Value::String(s) => s.lines().map(String::from).collect(),
        toml::Value::Array(a) => {
            let mut out = Vec::new();
            for (i, e) in a.iter().enumerate() {
                match e {
                    toml::Value::String(s) => out.push(s.clone()),
                    other => {
                        d.at(
                            &span(v),
                            format!(
                                "{what}: entry {} must be a string like \"101 123456\", got a {}",
                                i + 1,
                                other.type_str()
                            ),
                        );
                        return None;
                    }
                }
            }
            out
        }
        other => {
            d.at(
                &span(v),
                format!(
                    "{what} must be `grid components` lines (a string or a list of strings), got a {}",
                    other.type_str()
                ),
            );
            return None;
        }
    };
    match parse_boundary(&lines.join("\n")) {
        Ok(dofs) => Some(dofs),
        Err(CmsError::Parse { line, reason }) => {
            d.at(&span(v), format!("{what}, line {line}: {reason}"));
            None
        }
        Err(e) => {
            d.at(&span(v), format!("{what}: {e}"));
            None
        }
    }
}

pub(crate) fn axis_of(name: &str) -> Option<[f64; 3]> {
    let (sign, rest) = match name.strip_prefix('-') {
        Some(r) => (-1.0, r),
        None => (1.0, name.strip_prefix('+').unwrap_or(name)),
    };
    match rest {
        "x" => Some([sign, 0.0, 0.0]),
        "y" => Some([0.0, sign, 0.0]),
        "z" => Some([0.0, 0.0, sign]),
        _ => None,
    }
}

/// A direction: `"x"`, `"-z"`, … or a 3-vector; returns the vector and the axis name (`x`, `y`,
/// `z` for those, `dir` for a general vector).
pub(crate) fn direction(
    d: &mut Diagnostics,
    v: &Spanned<toml::Value>,
    what: &str,
) -> Option<([f64; 3], String)> {
    match v.get_ref() {
        toml::Value::String(s) => match axis_of(s) {
            Some(a) => Some((a, s.trim_start_matches(['-', '+']).to_string())),
            None => {
                d.at(
                    &span(v),
                    format!("{what} `{s}` is not x, y or z (or a vector [x, y, z])"),
                );
                None
            }
        },
        toml::Value::Array(a) => {
            let xs: Option<Vec<f64>> = a
                .iter()
                .map(|e| match e {
                    toml::Value::Float(f) => Some(*f),
                    toml::Value::Integer(i) => Some(*i as f64),
                    _ => None,
                })
                .collect();
            match xs {
                Some(x) if x.len() == 3 && x.iter().all(|e| e.is_finite()) => {
                    let n = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
                    if n == 0.0 {
                        d.at(&span(v), format!("{what} is the zero vector"));
                        return None;
                    }
                    let e = [x[0], x[1], x[2]];
                    let name = axis_name(e).unwrap_or("dir").to_string();
                    Some((e, name))
                }
                _ => {
                    d.at(
                        &span(v),
                        format!("{what} must be x, y, z or 3 finite numbers"),
                    );
                    None
                }
            }
        }
        other => {
            d.at(
                &span(v),
                format!(
                    "{what} must be x, y, z or a vector [x, y, z], got a {}",
                    other.type_str()
                ),
            );
            None
        }
    }
}

/// `x`, `y` or `z` when the vector lies along that axis.
pub(crate) fn axis_name(e: [f64; 3]) -> Option<&'static str> {
    let nz: Vec<usize> = (0..3).filter(|&i| e[i] != 0.0).collect();
    match nz.as_slice() {
        [0] => Some("x"),
        [1] => Some("y"),
        [2] => Some("z"),
        _ => None,
    }
}

/// Reads a real matrix from a reference rotorvib-io's `MatrixSource` parses (`file.mtx`,
/// `file.op4:NAME`, `file.mat:NAME`), the path relative to `base`.
///
/// # Errors
/// [`StructureError::Matrix`] naming the file (and the line or record) when it cannot be read,
/// holds complex values, is an `.op4` file without `:NAME`, or has another extension.
///
/// ```no_run
/// use rotorvib_assembly::structure::read_matrix_source;
/// let k = read_matrix_source("frame.op4:KAA", std::path::Path::new("data")).unwrap();
/// assert_eq!(k.nrows(), k.ncols());
/// ```
pub fn read_matrix_source(spec: &str, base: &Path) -> Result<Mat<f64>, StructureError> {
    let err = |cause: MatrixReadError| StructureError::Matrix {
        source_spec: spec.to_string(),
        source: Box::new(cause),
    };
    let source = rotorvib_io::MatrixSource::parse(spec)
        .map_err(|e| err(e.into()))?
        .resolve(base);
    let path = source.path.clone();
    let m = source.read().map_err(|e| err(e.into()))?;
    match m {
        Matrix::Real(m) => Ok(m),
        Matrix::Complex(_) => Err(err(MatrixReadError::Complex { path })),
    }
}

/// Reads a DOF-map CSV (`grid,component` per matrix row) relative to `base`.
///
/// # Errors
/// [`StructureError::Matrix`] with the file and line of the problem.
pub fn read_dof_map_source(spec: &str, base: &Path) -> Result<Vec<Dof>, StructureError> {
    let path = base.join(spec);
    rotorvib_io::read_dof_map(&path)
        .map(|v| v.into_iter().map(|(g, c)| Dof::new(g, c)).collect())
        .map_err(|e| StructureError::Matrix {
            source_spec: spec.to_string(),
            source: Box::new(e.into()),
        })
}

/// Parses and validates a structure file.
///
/// `file` names the file in messages and is the base of the relative paths of matrix files;
/// `text` is its content. Every component is built (finite elements assembled, matrices read
/// and checked), so what [`build_system`] and the export still check is only what needs an
/// eigenproblem.
///
/// # Errors
/// [`StructureError::Syntax`] for a TOML error or an unknown key (the first one, with
/// file:line:col); [`StructureError::Invalid`] with every validation problem otherwise.
///
/// ```
/// use rotorvib_assembly::structure::load_structure;
/// let text = r#"
/// [[components]]
/// name = "sdof"
/// kind = "elements"
/// nodes = [{ id = 1, xyz_m = [0.0, 0.0, 0.0] }]
/// bushings = [{ id = 1, nodes = [1], k = [100.0, 1e4, 1e4, 0.0, 0.0, 0.0] }]
/// masses = [{ id = 1, node = 1, mass_kg = 1.0 }]
/// "#;
/// let s = load_structure(std::path::Path::new("sdof.toml"), text).unwrap();
/// assert_eq!(s.components.len(), 1);
/// ```
pub fn load_structure(file: &Path, text: &str) -> Result<StructureModel, StructureError> {
    let spec: StructureSpec =
        crate::diag::parse_toml(text).map_err(|(place, message)| StructureError::Syntax {
            file: file.to_path_buf(),
            line: place.line,
            col: place.col,
            message,
        })?;
    let mut d = Diagnostics::new(file, text);
    let base = file.parent().map(Path::to_path_buf).unwrap_or_default();
    let name = spec
        .name
        .as_ref()
        .map(|n| n.get_ref().clone())
        .unwrap_or_else(|| {
            file.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "structure".into())
        });
    let rigid_threshold_hz = match &spec.rigid_threshold_hz {
        Some(v) => pos_finite(&mut d, v, "rigid_threshold_hz"),
        None => 0.01,
    };
    if spec.components.is_empty() {
        d.general("no [[components]]: a structure needs at least one component");
    }
    let mut components: Vec<Option<StructureComponent>> = Vec::new();
    let mut names: HashMap<String, usize> = HashMap::new();
    // Physical DOFs (kept) of each component, for references.
    let mut grids: Vec<Option<BTreeSet<u64>>> = Vec::new();
    for (ci, cs) in spec.components.iter().enumerate() {
        let c = cs.get_ref();
        let cname = c.name.get_ref().clone();
        if cname.is_empty() {
            d.at(&span(&c.name), "component name must not be empty");
        }
        if names.insert(cname.clone(), ci).is_some() {
            d.at(
                &span(&c.name),
                format!("component `{cname}` is defined twice"),
            );
        }
        let built = build_component(&mut d, cs, &base, rigid_threshold_hz);
        grids.push(built.as_ref().map(|b| {
            b.component
                .physical_dofs()
                .iter()
                .map(|(dof, _)| dof.grid)
                .collect()
        }));
        components.push(built);
    }
    let join = validate_assembly(&mut d, &spec, &names, &grids);
    let damping = spec
        .damping
        .as_ref()
        .and_then(|ds| validate_damping(&mut d, ds));
    let cutoff_hz = spec
        .export
        .as_ref()
        .map(|e| nonneg_finite(&mut d, &e.get_ref().cutoff_hz, "export.cutoff_hz"));
    let residual_vectors = spec
        .export
        .as_ref()
        .and_then(|e| e.get_ref().residual_vectors.as_ref())
        .is_some_and(|r| *r.get_ref());
    let mut channel_names: HashSet<String> = HashSet::new();
    let mut outputs = Vec::new();
    let mut output_axes = Vec::new();
    for s in &spec.sensors {
        if let Some((o, axis)) = validate_sensor(&mut d, s, &names, &grids, &mut channel_names) {
            outputs.push(o);
            output_axes.push(axis);
        }
    }
    let mut inputs = Vec::new();
    let mut input_names: HashSet<String> = HashSet::new();
    for f in &spec.forces {
        if let Some(i) = validate_force(&mut d, f, &names, &grids, &mut input_names) {
            inputs.push(i);
        }
    }
    if !d.is_empty() {
        return Err(StructureError::Invalid {
            file: file.to_path_buf(),
            items: d.into_items(),
        });
    }
    Ok(StructureModel {
        name,
        file: file.to_path_buf(),
        rigid_threshold_hz,
        components: components
            .into_iter()
            .map(|c| c.expect("validated"))
            .collect(),
        join: join.expect("validated"),
        damping,
        cutoff_hz,
        residual_vectors,
        export_summary: None,
        outputs,
        output_axes,
        inputs,
    })
}

pub(crate) fn two_nodes(
    d: &mut Diagnostics,
    v: &Spanned<Vec<u64>>,
    what: &str,
    known: &HashSet<u64>,
) -> Option<(u64, u64)> {
    let n = v.get_ref();
    if n.len() != 2 {
        d.at(
            &span(v),
            format!("{what} needs 2 nodes [a, b], got {}", n.len()),
        );
        return None;
    }
    let mut ok = true;
    for g in n {
        if !known.contains(g) {
            d.at(
                &span(v),
                format!("{what} refers to node {g}, which is not defined"),
            );
            ok = false;
        }
    }
    if n[0] == n[1] {
        d.at(&span(v), format!("{what} joins node {} to itself", n[0]));
        ok = false;
    }
    ok.then_some((n[0], n[1]))
}

pub(crate) fn node_ref(
    d: &mut Diagnostics,
    v: &Spanned<u64>,
    what: &str,
    known: &HashSet<u64>,
) -> bool {
    if known.contains(v.get_ref()) {
        true
    } else {
        d.at(
            &span(v),
            format!(
                "{what} refers to node {}, which is not defined",
                v.get_ref()
            ),
        );
        false
    }
}

pub(crate) fn matrix3(
    d: &mut Diagnostics,
    v: &Spanned<Vec<Vec<f64>>>,
    what: &str,
) -> Option<[[f64; 3]; 3]> {
    let x = v.get_ref();
    if x.len() != 3 || x.iter().any(|r| r.len() != 3) {
        d.at(
            &span(v),
            format!("{what} must be a 3×3 matrix [[..], [..], [..]]"),
        );
        return None;
    }
    let mut m = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = x[i][j];
        }
    }
    Some(m)
}

pub(crate) fn build_component(
    d: &mut Diagnostics,
    cs: &Spanned<ComponentSpec>,
    base: &Path,
    rigid_threshold_hz: f64,
) -> Option<StructureComponent> {
    let c = cs.get_ref();
    let cname = c.name.get_ref().clone();
    let before = d_len(d);
    // Nodes (both kinds).
    let mut nodes = Vec::new();
    let mut known = HashSet::new();
    for n in &c.nodes {
        let ns = n.get_ref();
        let id = *ns.id.get_ref();
        if id == 0 {
            d.at(
                &span(&ns.id),
                format!("component `{cname}`: node id must be at least 1"),
            );
        }
        if !known.insert(id) {
            d.at(
                &span(&ns.id),
                format!("component `{cname}`: node {id} is defined twice"),
            );
        }
        if let Some(x) = vec3(d, &ns.xyz_m, &format!("node {id} xyz_m")) {
            nodes.push(Node::new(id, x));
        }
    }
    let kind = c.kind.get_ref().as_str();
    let mut elements = None;
    let component = match kind {
        "elements" => {
            for (key, given) in [
                ("k", c.k.is_some()),
                ("m", c.m.is_some()),
                ("dof_map", c.dof_map.is_some()),
            ] {
                if given {
                    d.at(
                        &span(cs),
                        format!("component `{cname}`: `{key}` belongs to kind = \"matrices\""),
                    );
                }
            }
            if c.nodes.is_empty() {
                d.at(&span(cs), format!("component `{cname}` has no nodes"));
            }
            let model = element_model(d, c, &cname, nodes, &known);
            match (model, d_len(d) == before) {
                (Some(model), true) => match model.build(&cname) {
                    Ok(comp) => {
                        elements = Some(model);
                        Some(comp)
                    }
                    Err(e) => {
                        d.at(&span(cs), format!("component `{cname}`: {e}"));
                        None
                    }
                },
                _ => None,
            }
        }
        "matrices" => {
            let elements = !c.beams.is_empty()
                || !c.rods.is_empty()
                || !c.bushings.is_empty()
                || !c.masses.is_empty()
                || !c.rbe2.is_empty()
                || !c.spcs.is_empty();
            if elements {
                d.at(
                    &span(cs),
                    format!("component `{cname}`: elements belong to kind = \"elements\" (a matrix component takes k, m, dof_map and optional nodes)"),
                );
            }
            let mut read = |key: &str, v: &Option<Spanned<String>>| -> Option<Mat<f64>> {
                match v {
                    None => {
                        d.at(
                            &span(cs),
                            format!("component `{cname}`: `{key}` (the matrix file) is missing"),
                        );
                        None
                    }
                    Some(s) => match read_matrix_source(s.get_ref(), base) {
                        Ok(m) => Some(m),
                        Err(e) => {
                            d.at(&span(s), format!("{key}: {e}"));
                            None
                        }
                    },
                }
            };
            let k = read("k", &c.k);
            let m = read("m", &c.m);
            let dofs = match &c.dof_map {
                None => {
                    d.at(
                        &span(cs),
                        format!(
                            "component `{cname}`: `dof_map` (the grid,component CSV) is missing"
                        ),
                    );
                    None
                }
                Some(s) => match read_dof_map_source(s.get_ref(), base) {
                    Ok(v) => Some(v),
                    Err(e) => {
                        d.at(&span(s), format!("dof_map: {e}"));
                        None
                    }
                },
            };
            // A negative diagonal stiffness is reported at the `k` key, with its row and DOF.
            if let (Some(k), Some(dofs), Some(ks)) = (&k, &dofs, &c.k)
                && let Some(i) = (0..k.nrows().min(k.ncols())).find(|&i| k[(i, i)] < 0.0)
            {
                let dof = dofs
                    .get(i)
                    .map_or_else(String::new, |dof| format!(" (dof {dof})"));
                d.at(
                    &span(ks),
                    format!(
                        "k: diagonal entry {} of K{dof} is negative, got {}; a stiffness matrix has a non-negative diagonal",
                        i + 1,
                        k[(i, i)]
                    ),
                );
            }
            match (k, m, dofs, d_len(d) == before) {
                (Some(k), Some(m), Some(dofs), true) => {
                    match Component::from_matrices(&cname, k, m, dofs, &nodes) {
                        Ok(comp) => Some(comp),
                        Err(e) => {
                            d.at(&span(cs), format!("component `{cname}`: {e}"));
                            None
                        }
                    }
                }
                _ => None,
            }
        }
        other => {
            d.at(
                &span(&c.kind),
                format!("component `{cname}`: unknown kind `{other}` (expected \"elements\" or \"matrices\")"),
            );
            None
        }
    };
    let cb =
        c.cb.as_ref()
            .and_then(|cb| validate_cb(d, cb, &cname, component.as_ref(), rigid_threshold_hz));
    if c.cb.is_some() && cb.is_none() {
        return None;
    }
    component.map(|component| StructureComponent {
        component,
        cb,
        elements,
    })
}
