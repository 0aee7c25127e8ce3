//! Validation of a structure's elements, Craig–Bampton settings, assembly, damping, sensors and
//! forces.

use super::*;
use crate::diag::Diagnostics;
use rotorvib_cms::{
    Beam, Bushing, BushingLocation, CbConfig, Component, Damper, DamperKind, Damping, Dof,
    InputSpec, JoinConfig, Joint, Load, LumpedMass, Measure, ModeSelection, Model, Node,
    NodeMatching, OutputKind, OutputSpec, PointRef, Rbe2, Rod, RodMass, RodStiffness, Spc,
};
use std::collections::{BTreeSet, HashMap, HashSet};
use toml::Spanned;

/// The six components of a node in NASTRAN order, for messages.
const DOF_NAMES: [&str; 6] = ["tx", "ty", "tz", "rx", "ry", "rz"];

pub(crate) fn d_len(d: &Diagnostics) -> usize {
    d.clone().into_items().len()
}

pub(crate) fn element_model(
    d: &mut Diagnostics,
    c: &ComponentSpec,
    cname: &str,
    nodes: Vec<Node>,
    known: &HashSet<u64>,
) -> Option<Model> {
    let mut model = Model {
        nodes,
        ..Model::default()
    };
    for b in &c.beams {
        let bs = b.get_ref();
        let id = *bs.id.get_ref();
        let what = format!("beam {id}");
        let ends = two_nodes(d, &bs.nodes, &what, known);
        let e = pos_finite(d, &bs.e_pa, &format!("{what}: e_pa"));
        let g = pos_finite(d, &bs.g_pa, &format!("{what}: g_pa"));
        let rho = nonneg_finite(d, &bs.rho_kg_m3, &format!("{what}: rho_kg_m3"));
        let a = pos_finite(d, &bs.area_m2, &format!("{what}: area_m2"));
        let iy = pos_finite(d, &bs.iy_m4, &format!("{what}: iy_m4"));
        let iz = pos_finite(d, &bs.iz_m4, &format!("{what}: iz_m4"));
        let j = pos_finite(d, &bs.j_m4, &format!("{what}: j_m4"));
        let o = vec3(d, &bs.orientation, &format!("{what}: orientation"));
        if let (Some((na, nb)), Some(o)) = (ends, o) {
            model
                .beams
                .push(Beam::new(id, na, nb, e, g, rho, a, iy, iz, j, o));
        }
    }
    for r in &c.rods {
        let rs = r.get_ref();
        let id = *rs.id.get_ref();
        let what = format!("rod {id}");
        let ends = two_nodes(d, &rs.nodes, &what, known);
        let stiffness = match (&rs.k_n_m, &rs.e_pa, &rs.area_m2) {
            (Some(k), None, None) => Some(RodStiffness::Spring {
                k_n_m: pos_finite(d, k, &format!("{what}: k_n_m")),
            }),
            (None, Some(e), Some(a)) => Some(RodStiffness::Material {
                e_pa: pos_finite(d, e, &format!("{what}: e_pa")),
                area_m2: pos_finite(d, a, &format!("{what}: area_m2")),
            }),
            _ => {
                d.at(
                    &span(r),
                    format!("{what}: give either k_n_m or both e_pa and area_m2"),
                );
                None
            }
        };
        let mass = match (&rs.mass_kg, &rs.mass_model) {
            (None, None) => Some(RodMass::None),
            (Some(mk), Some(model)) => {
                let mass_kg = nonneg_finite(d, mk, &format!("{what}: mass_kg"));
                match model.get_ref().as_str() {
                    "consistent" => Some(RodMass::Consistent { mass_kg }),
                    "lumped" => Some(RodMass::Lumped { mass_kg }),
                    other => {
                        d.at(
                            &span(model),
                            format!(
                                "{what}: mass_model `{other}` is not \"consistent\" or \"lumped\""
                            ),
                        );
                        None
                    }
                }
            }
            (Some(mk), None) => {
                d.at(
                    &span(mk),
                    format!("{what}: mass_kg needs mass_model = \"consistent\" or \"lumped\""),
                );
                None
            }
            (None, Some(model)) => {
                d.at(&span(model), format!("{what}: mass_model without mass_kg"));
                None
            }
        };
        let damping = rs
            .c_n_s_m
            .as_ref()
            .map(|c| nonneg_finite(d, c, &format!("{what}: c_n_s_m")));
        if let (Some((a, b)), Some(c_n_s_m)) = (ends, damping) {
            let id = model.dampers.len() as u64 + 1;
            model.dampers.push(Damper {
                id,
                a,
                b: Some(b),
                kind: DamperKind::Axial { c_n_s_m },
            });
        }
        if let (Some((a, b)), Some(stiffness), Some(mass)) = (ends, stiffness, mass) {
            model.rods.push(Rod {
                id,
                a,
                b,
                stiffness,
                mass,
            });
        }
    }
    for bsp in &c.bushings {
        let bs = bsp.get_ref();
        let id = *bs.id.get_ref();
        let what = format!("bushing {id}");
        let n = bs.nodes.get_ref();
        let ends = match n.as_slice() {
            [a] => {
                let ok = known.contains(a);
                if !ok {
                    d.at(
                        &span(&bs.nodes),
                        format!("{what} refers to node {a}, which is not defined"),
                    );
                }
                ok.then_some((*a, None))
            }
            [_, _] => two_nodes(d, &bs.nodes, &what, known).map(|(a, b)| (a, Some(b))),
            _ => {
                d.at(
                    &span(&bs.nodes),
                    format!(
                        "{what} needs [a] (to ground) or [a, b], got {} nodes",
                        n.len()
                    ),
                );
                None
            }
        };
        let stiffness = match (&bs.k, &bs.stiffness) {
            (Some(k), None) => {
                let kv = k.get_ref();
                if kv.len() != 6 || kv.iter().any(|x| !x.is_finite()) {
                    d.at(
                        &span(k),
                        format!("{what}: k needs 6 finite values (tx, ty, tz, rx, ry, rz)"),
                    );
                    None
                } else if let Some(i) = kv.iter().position(|x| *x < 0.0) {
                    d.at(
                        &span(k),
                        format!(
                            "{what}: k entry {} ({}) is negative, got {}; a stiffness must be non-negative",
                            i + 1,
                            DOF_NAMES[i],
                            kv[i]
                        ),
                    );
                    None
                } else {
                    let mut s = [[0.0; 6]; 6];
                    for i in 0..6 {
                        s[i][i] = kv[i];
                    }
                    Some(s)
                }
            }
            (None, Some(sm)) => {
                let x = sm.get_ref();
                if x.len() != 6 || x.iter().any(|r| r.len() != 6) {
                    d.at(&span(sm), format!("{what}: stiffness must be a 6×6 matrix"));
                    None
                } else if let Some(i) = (0..6).find(|&i| x[i][i] < 0.0) {
                    d.at(
                        &span(sm),
                        format!(
                            "{what}: stiffness diagonal {} ({}) is negative, got {}; a stiffness must be non-negative",
                            i + 1,
                            DOF_NAMES[i],
                            x[i][i]
                        ),
                    );
                    None
                } else {
                    let mut s = [[0.0; 6]; 6];
                    for i in 0..6 {
                        for j in 0..6 {
                            s[i][j] = x[i][j];
                        }
                    }
                    Some(s)
                }
            }
            _ => {
                d.at(
                    &span(bsp),
                    format!("{what}: give either k (6 diagonal values) or stiffness (6×6)"),
                );
                None
            }
        };
        let grounded = matches!(ends, Some((_, None)));
        let location = match (
            bs.location.as_ref().map(|l| l.get_ref().as_str()),
            &bs.point_m,
        ) {
            (None, None) => Some(if grounded {
                BushingLocation::NodeA
            } else {
                BushingLocation::Midpoint
            }),
            (Some("node_a"), None) => Some(BushingLocation::NodeA),
            (Some("midpoint"), None) => Some(BushingLocation::Midpoint),
            (Some("point"), Some(p)) => {
                vec3(d, p, &format!("{what}: point_m")).map(BushingLocation::Point)
            }
            (Some("point"), None) => {
                d.at(
                    &span(bsp),
                    format!("{what}: location = \"point\" needs point_m"),
                );
                None
            }
            (_, Some(p)) if bs.location.as_ref().map(|l| l.get_ref().as_str()) != Some("point") => {
                d.at(
                    &span(p),
                    format!("{what}: point_m needs location = \"point\""),
                );
                None
            }
            (Some(other), _) => {
                d.at(
                    &span(bs.location.as_ref().expect("given")),
                    format!(
                        "{what}: location `{other}` is not \"node_a\", \"midpoint\" or \"point\""
                    ),
                );
                None
            }
            _ => None,
        };
        let damping = bs.c.as_ref().and_then(|c| {
            let cv = c.get_ref();
            if cv.len() != 6 || cv.iter().any(|x| !x.is_finite()) {
                d.at(
                    &span(c),
                    format!("{what}: c needs 6 finite values (tx, ty, tz, rx, ry, rz)"),
                );
                None
            } else if let Some(i) = cv.iter().position(|x| *x < 0.0) {
                d.at(
                    &span(c),
                    format!(
                        "{what}: c entry {} ({}) is negative, got {}; a damping must be non-negative",
                        i + 1,
                        DOF_NAMES[i],
                        cv[i]
                    ),
                );
                None
            } else {
                let mut s = [[0.0; 6]; 6];
                for i in 0..6 {
                    s[i][i] = cv[i];
                }
                Some(s)
            }
        });
        if let (Some((a, b)), Some(damping), Some(location)) = (ends, damping, location) {
            let id = model.dampers.len() as u64 + 1;
            model.dampers.push(Damper {
                id,
                a,
                b,
                kind: DamperKind::Bushing {
                    damping: Box::new(damping),
                    location,
                },
            });
        }
        if let (Some((a, b)), Some(stiffness), Some(location)) = (ends, stiffness, location) {
            model.bushings.push(Bushing {
                id,
                a,
                b,
                stiffness,
                location,
            });
        }
    }
    for msp in &c.masses {
        let ms = msp.get_ref();
        let id = *ms.id.get_ref();
        let what = format!("mass {id}");
        let ok = node_ref(d, &ms.node, &what, known);
        let mass_kg = nonneg_finite(d, &ms.mass_kg, &format!("{what}: mass_kg"));
        let inertia = match &ms.inertia_kg_m2 {
            Some(i) => matrix3(d, i, &format!("{what}: inertia_kg_m2")),
            None => Some([[0.0; 3]; 3]),
        };
        let offset = match &ms.offset_m {
            Some(o) => vec3(d, o, &format!("{what}: offset_m")),
            None => Some([0.0; 3]),
        };
        if let (true, Some(inertia_kg_m2), Some(offset_m)) = (ok, inertia, offset) {
            model.masses.push(LumpedMass {
                id,
                node: *ms.node.get_ref(),
                mass_kg,
                inertia_kg_m2,
                offset_m,
            });
        }
    }
    for rsp in &c.rbe2 {
        let rs = rsp.get_ref();
        let id = *rs.id.get_ref();
        let what = format!("rbe2 {id}");
        let mut ok = node_ref(d, &rs.independent, &what, known);
        for g in rs.dependent.get_ref() {
            if !known.contains(g) {
                d.at(
                    &span(&rs.dependent),
                    format!("{what} refers to node {g}, which is not defined"),
                );
                ok = false;
            }
        }
        if rs.dependent.get_ref().is_empty() {
            d.at(
                &span(&rs.dependent),
                format!("{what} has no dependent nodes"),
            );
            ok = false;
        }
        let comps = component_set(d, &rs.components, &format!("{what}: components"));
        if let (true, Some(components)) = (ok, comps) {
            model.rbe2.push(Rbe2 {
                id,
                independent: *rs.independent.get_ref(),
                dependent: rs.dependent.get_ref().clone(),
                components,
            });
        }
    }
    for ssp in &c.spcs {
        let ss = ssp.get_ref();
        let what = format!("spc on node {}", ss.node.get_ref());
        let ok = node_ref(d, &ss.node, &what, known);
        let comps = component_set(d, &ss.components, &format!("{what}: components"));
        if let (true, Some(components)) = (ok, comps) {
            model.spcs.push(Spc {
                node: *ss.node.get_ref(),
                components,
            });
        }
    }
    let _ = cname;
    Some(model)
}

pub(crate) fn validate_cb(
    d: &mut Diagnostics,
    cbs: &Spanned<CbSpec>,
    cname: &str,
    component: Option<&Component>,
    rigid_threshold_hz: f64,
) -> Option<CbConfig> {
    let cb = cbs.get_ref();
    let boundary = dof_list(
        d,
        &cb.boundary,
        &format!("component `{cname}`: cb.boundary"),
    );
    let residual = match &cb.residual {
        Some(r) => dof_list(d, r, &format!("component `{cname}`: cb.residual")),
        None => Some(Vec::new()),
    };
    let modes = match (&cb.modes, &cb.cutoff_hz) {
        (Some(n), None) => {
            if *n.get_ref() < 0 {
                d.at(
                    &span(n),
                    format!(
                        "component `{cname}`: cb.modes must be 0 or more, got {}",
                        n.get_ref()
                    ),
                );
                None
            } else {
                Some(ModeSelection::Count(*n.get_ref() as usize))
            }
        }
        (None, Some(f)) => Some(ModeSelection::CutoffHz(pos_finite(
            d,
            f,
            &format!("component `{cname}`: cb.cutoff_hz"),
        ))),
        (Some(n), Some(_)) => {
            d.at(
                &span(n),
                format!("component `{cname}`: give cb.modes or cb.cutoff_hz, not both"),
            );
            None
        }
        (None, None) => {
            d.at(
                &span(cbs),
                format!("component `{cname}`: cb needs modes (a count) or cutoff_hz"),
            );
            None
        }
    };
    if let (Some(c), Some(b)) = (component, &boundary) {
        let dofs: HashMap<Dof, rotorvib_cms::DofStatus> = c.physical_dofs().into_iter().collect();
        for dof in b {
            match c.coord_index(*dof) {
                Some(_) => {}
                // A rigid-link dependent DOF is mapped through its link by the reduction.
                None if dofs.get(dof) == Some(&rotorvib_cms::DofStatus::Dependent) => {}
                None if dofs.contains_key(dof) => d.at(
                    &span(&cb.boundary),
                    format!("component `{cname}`: boundary dof {dof} is not free (fixed, or removed for lack of stiffness and mass)"),
                ),
                None => d.at(
                    &span(&cb.boundary),
                    format!("component `{cname}`: boundary dof {dof} is not in the component"),
                ),
            }
        }
        if b.is_empty() {
            d.at(
                &span(&cb.boundary),
                format!("component `{cname}`: cb.boundary is empty"),
            );
        }
    }
    if let (Some(c), Some(r)) = (component, &residual) {
        for dof in r {
            if c.coord_index(*dof).is_none() {
                d.at(
                    &span(cb.residual.as_ref().expect("given")),
                    format!(
                        "component `{cname}`: residual dof {dof} is not a free dof of the component"
                    ),
                );
            }
        }
    }
    Some(CbConfig {
        boundary: boundary?,
        modes: modes?,
        residual_dofs: residual?,
        rigid_threshold_hz,
    })
}

pub(crate) fn validate_assembly(
    d: &mut Diagnostics,
    spec: &StructureSpec,
    names: &HashMap<String, usize>,
    grids: &[Option<BTreeSet<u64>>],
) -> Option<JoinConfig> {
    let Some(asp) = &spec.assembly else {
        if spec.components.len() > 1 {
            d.general("several components but no [assembly] table: say how they are joined (matching = \"id\", \"coordinates\" or \"explicit\")");
            return None;
        }
        return Some(JoinConfig {
            matching: NodeMatching::ExplicitOnly,
            joints: vec![],
        });
    };
    let a = asp.get_ref();
    let matching = match (a.matching.get_ref().as_str(), &a.tol_m) {
        ("id", None) => Some(NodeMatching::ById),
        ("explicit", None) => Some(NodeMatching::ExplicitOnly),
        ("coordinates", Some(t)) => Some(NodeMatching::ByCoordinates {
            tol_m: pos_finite(d, t, "assembly.tol_m"),
        }),
        ("coordinates", None) => {
            d.at(
                &span(&a.matching),
                "assembly: matching = \"coordinates\" needs tol_m",
            );
            None
        }
        ("id" | "explicit", Some(t)) => {
            d.at(
                &span(t),
                "assembly: tol_m belongs to matching = \"coordinates\"",
            );
            None
        }
        (other, _) => {
            d.at(
                &span(&a.matching),
                format!(
                    "assembly: matching `{other}` is not \"id\", \"coordinates\" or \"explicit\""
                ),
            );
            None
        }
    };
    let mut joints = Vec::new();
    let mut ok = true;
    for js in &a.joints {
        let j = js.get_ref();
        let mut end = |c: &Spanned<String>, n: &Spanned<u64>| -> bool {
            match names.get(c.get_ref()) {
                None => {
                    d.at(
                        &span(c),
                        format!("joint: unknown component `{}`", c.get_ref()),
                    );
                    false
                }
                Some(&ci) => match &grids[ci] {
                    Some(g) if !g.contains(n.get_ref()) => {
                        d.at(
                            &span(n),
                            format!(
                                "joint: component `{}` has no node {}",
                                c.get_ref(),
                                n.get_ref()
                            ),
                        );
                        false
                    }
                    _ => true,
                },
            }
        };
        let ea = end(&j.a, &j.node_a);
        let eb = end(&j.b, &j.node_b);
        let comps = component_set(d, &j.components, "joint: components");
        match (ea && eb, comps) {
            (true, Some(components)) => joints.push(Joint {
                component_a: j.a.get_ref().clone(),
                node_a: *j.node_a.get_ref(),
                component_b: j.b.get_ref().clone(),
                node_b: *j.node_b.get_ref(),
                components,
            }),
            _ => ok = false,
        }
    }
    if ok {
        matching.map(|matching| JoinConfig { matching, joints })
    } else {
        None
    }
}

pub(crate) fn validate_damping(d: &mut Diagnostics, ds: &Spanned<DampingSpec>) -> Option<Damping> {
    let s = ds.get_ref();
    let extra = |d: &mut Diagnostics, key: &str, given: bool, kind: &str| {
        if given {
            d.at(
                &span(ds),
                format!("damping: `{key}` does not belong to kind = \"{kind}\""),
            );
        }
    };
    let zeta_ok = |d: &mut Diagnostics, v: &Spanned<f64>, what: &str| -> f64 {
        let z = *v.get_ref();
        if !(z.is_finite() && z >= 0.0) {
            d.at(
                &span(v),
                format!("{what} must be non-negative and finite, got {z}"),
            );
        }
        z
    };
    match s.kind.get_ref().as_str() {
        "uniform" => {
            extra(d, "zetas", s.zetas.is_some(), "uniform");
            extra(d, "alpha_per_s", s.alpha_per_s.is_some(), "uniform");
            extra(d, "beta_s", s.beta_s.is_some(), "uniform");
            match &s.zeta {
                Some(z) => Some(Damping::Uniform(zeta_ok(d, z, "damping.zeta"))),
                None => {
                    d.at(&span(ds), "damping: kind = \"uniform\" needs zeta");
                    None
                }
            }
        }
        "per_mode" => {
            extra(d, "zeta", s.zeta.is_some(), "per_mode");
            extra(d, "alpha_per_s", s.alpha_per_s.is_some(), "per_mode");
            extra(d, "beta_s", s.beta_s.is_some(), "per_mode");
            match &s.zetas {
                Some(z) => {
                    if z.get_ref().iter().any(|x| !(x.is_finite() && *x >= 0.0)) {
                        d.at(
                            &span(z),
                            "damping.zetas must all be non-negative and finite",
                        );
                    }
                    Some(Damping::PerMode(z.get_ref().clone()))
                }
                None => {
                    d.at(
                        &span(ds),
                        "damping: kind = \"per_mode\" needs zetas (one per kept mode)",
                    );
                    None
                }
            }
        }
        "rayleigh" => {
            extra(d, "zeta", s.zeta.is_some(), "rayleigh");
            extra(d, "zetas", s.zetas.is_some(), "rayleigh");
            match (&s.alpha_per_s, &s.beta_s) {
                (Some(a), Some(b)) => Some(Damping::Rayleigh {
                    alpha_per_s: nonneg_finite(d, a, "damping.alpha_per_s"),
                    beta_s: nonneg_finite(d, b, "damping.beta_s"),
                }),
                _ => {
                    d.at(
                        &span(ds),
                        "damping: kind = \"rayleigh\" needs alpha_per_s and beta_s",
                    );
                    None
                }
            }
        }
        other => {
            d.at(
                &span(&s.kind),
                format!("damping: unknown kind `{other}` (expected \"uniform\", \"per_mode\" or \"rayleigh\")"),
            );
            None
        }
    }
}

/// Checks a point reference: the component exists and has the node.
pub(crate) fn point_ref(
    d: &mut Diagnostics,
    comp: &Spanned<String>,
    node: &Spanned<u64>,
    offset: &Option<Spanned<Vec<f64>>>,
    what: &str,
    names: &HashMap<String, usize>,
    grids: &[Option<BTreeSet<u64>>],
) -> Option<PointRef> {
    let mut ok = true;
    match names.get(comp.get_ref()) {
        None => {
            d.at(
                &span(comp),
                format!("{what}: unknown component `{}`", comp.get_ref()),
            );
            ok = false;
        }
        Some(&ci) => {
            if let Some(g) = &grids[ci]
                && !g.contains(node.get_ref())
            {
                d.at(
                    &span(node),
                    format!(
                        "{what}: component `{}` has no node {}",
                        comp.get_ref(),
                        node.get_ref()
                    ),
                );
                ok = false;
            }
        }
    }
    let offset_m = match offset {
        Some(o) => vec3(d, o, &format!("{what}: offset")),
        None => Some([0.0; 3]),
    };
    match (ok, offset_m) {
        (true, Some(offset_m)) => Some(PointRef {
            component: comp.get_ref().clone(),
            grid: *node.get_ref(),
            offset_m,
        }),
        _ => None,
    }
}

pub(crate) fn channel_name(
    d: &mut Diagnostics,
    n: &Spanned<String>,
    seen: &mut HashSet<String>,
    what: &str,
) -> bool {
    let s = n.get_ref();
    if s.is_empty() {
        d.at(&span(n), format!("{what} name must not be empty"));
        return false;
    }
    if !seen.insert(s.clone()) {
        d.at(&span(n), format!("{what} `{s}` is defined twice"));
        return false;
    }
    true
}

pub(crate) fn validate_sensor(
    d: &mut Diagnostics,
    ss: &Spanned<SensorSpec>,
    names: &HashMap<String, usize>,
    grids: &[Option<BTreeSet<u64>>],
    seen: &mut HashSet<String>,
) -> Option<(OutputSpec, String)> {
    let s = ss.get_ref();
    let what = format!("sensor `{}`", s.name.get_ref());
    let name_ok = channel_name(d, &s.name, seen, "sensor");
    let measure = match s.measure.get_ref().as_str() {
        "displacement" => Some(Measure::Displacement),
        "velocity" => Some(Measure::Velocity),
        "acceleration" => Some(Measure::Acceleration),
        other => {
            d.at(
                &span(&s.measure),
                format!("{what}: measure `{other}` is not \"displacement\", \"velocity\" or \"acceleration\""),
            );
            None
        }
    };
    let a = point_ref(d, &s.component, &s.node, &s.offset_m, &what, names, grids);
    let kind = s.kind.get_ref().as_str();
    let b_given = s.component_b.is_some() || s.node_b.is_some() || s.offset_b_m.is_some();
    let (kind, axis) = match kind {
        "translation" | "rotation" => {
            if b_given {
                d.at(&span(ss), format!("{what}: component_b, node_b and offset_b_m belong to kind = \"relative_axial\""));
            }
            let dir = match &s.direction {
                Some(v) => direction(d, v, &format!("{what}: direction")),
                None => {
                    d.at(
                        &span(ss),
                        format!("{what}: kind = \"{kind}\" needs direction"),
                    );
                    None
                }
            };
            match (a, dir) {
                (Some(point), Some((e, axis))) => {
                    let k = if kind == "translation" {
                        OutputKind::Translation {
                            point,
                            direction: e,
                        }
                    } else {
                        OutputKind::Rotation { point, axis: e }
                    };
                    (Some(k), axis)
                }
                _ => (None, String::new()),
            }
        }
        "relative_axial" => {
            if let Some(v) = &s.direction {
                d.at(&span(v), format!("{what}: relative_axial acts along the line from node to node_b: no direction"));
            }
            let b = match &s.node_b {
                Some(nb) => {
                    let cb = s.component_b.as_ref().unwrap_or(&s.component);
                    point_ref(d, cb, nb, &s.offset_b_m, &what, names, grids)
                }
                None => {
                    d.at(
                        &span(ss),
                        format!("{what}: kind = \"relative_axial\" needs node_b"),
                    );
                    None
                }
            };
            match (a, b) {
                (Some(a), Some(b)) => (
                    Some(OutputKind::RelativeAxial { a, b }),
                    "axial".to_string(),
                ),
                _ => (None, String::new()),
            }
        }
        other => {
            d.at(
                &span(&s.kind),
                format!("{what}: unknown kind `{other}` (expected \"translation\", \"rotation\" or \"relative_axial\")"),
            );
            (None, String::new())
        }
    };
    let axis = s.axis.as_ref().map(|a| a.get_ref().clone()).unwrap_or(axis);
    match (name_ok, kind, measure) {
        (true, Some(kind), Some(measure)) => Some((
            OutputSpec {
                name: s.name.get_ref().clone(),
                kind,
                measure,
            },
            axis,
        )),
        _ => None,
    }
}

pub(crate) fn validate_force(
    d: &mut Diagnostics,
    fs: &Spanned<ForceSpec>,
    names: &HashMap<String, usize>,
    grids: &[Option<BTreeSet<u64>>],
    seen: &mut HashSet<String>,
) -> Option<InputSpec> {
    let f = fs.get_ref();
    let what = format!("force `{}`", f.name.get_ref());
    let name_ok = channel_name(d, &f.name, seen, "force");
    let point = point_ref(d, &f.component, &f.node, &f.offset_m, &what, names, grids);
    let dir = direction(d, &f.direction, &format!("{what}: direction"));
    let load = match (f.kind.get_ref().as_str(), dir) {
        ("force", Some((e, _))) => Some(Load::Force(e)),
        ("moment", Some((e, _))) => Some(Load::Moment(e)),
        ("force" | "moment", None) => None,
        (other, _) => {
            d.at(
                &span(&f.kind),
                format!("{what}: unknown kind `{other}` (expected \"force\" or \"moment\")"),
            );
            None
        }
    };
    match (name_ok, point, load) {
        (true, Some(point), Some(load)) => Some(InputSpec {
            name: f.name.get_ref().clone(),
            point,
            load,
        }),
        _ => None,
    }
}

// ---------------------------------------------------------------------------------------------
// Building
// ---------------------------------------------------------------------------------------------
