//! Primal assembly of components joined at interface DOFs.

use crate::component::{ComponentCheck, asymmetry, mass_properties_of, psd_info, rigid_residual};
use crate::linalg::{self, rigid_row};
use crate::{CmsError, Component, ComponentSet, Coord, Dof};
use faer::Mat;
use std::collections::HashMap;

/// How the nodes of different components are paired automatically.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NodeMatching {
    /// Nodes with the same grid id are joined.
    ById,
    /// Nodes closer than `tol_m` are joined (both need coordinates).
    ByCoordinates {
        /// Tolerance, m.
        tol_m: f64,
    },
    /// Only the explicit [`Joint`]s.
    ExplicitOnly,
}

/// An explicit joint: DOFs `components` of node `node_a` of `component_a` and of node `node_b`
/// of `component_b` are made equal. A strut end that carries forces only is a joint with
/// [`ComponentSet::TRANSLATIONS`]. An explicit joint replaces any automatic match of the same
/// node pair.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// First component's name.
    pub component_a: String,
    /// Its node.
    pub node_a: u64,
    /// Second component's name.
    pub component_b: String,
    /// Its node.
    pub node_b: u64,
    /// The joined components.
    pub components: ComponentSet,
}

/// Assembly configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct JoinConfig {
    /// Automatic node matching.
    pub matching: NodeMatching,
    /// Explicit (possibly partial) joints.
    pub joints: Vec<Joint>,
}

/// What the assembly joined and what it left open (data for the user).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JoinReport {
    /// Joined node pairs: `(component a, node a, component b, node b, components)`.
    pub joined: Vec<(String, u64, String, u64, ComponentSet)>,
    /// Boundary DOFs of reduced components that were joined to nothing (they stay free).
    pub unmatched: Vec<(String, Dof)>,
    /// DOFs of explicitly joined nodes left out of the joint on purpose (a pinned strut end's
    /// rotations).
    pub released: Vec<(String, Dof)>,
}

/// An assembled structure: `M q̈ + K q = f` on global coordinates, each owned by the first
/// component that has it.
#[derive(Debug, Clone)]
pub struct System {
    pub(crate) components: Vec<Component>,
    pub(crate) k: Mat<f64>,
    pub(crate) m: Mat<f64>,
    /// Global viscous damping of the discrete dampers; `None` without any.
    pub(crate) c: Option<Mat<f64>>,
    /// `(component index, coordinate)` of each global coordinate (its first owner).
    pub(crate) coords: Vec<(usize, Coord)>,
    /// `local[c][j]` = global index of coordinate j of component c.
    pub(crate) local: Vec<Vec<usize>>,
    pub(crate) report: JoinReport,
}

struct Dsu(Vec<usize>);
impl Dsu {
    fn find(&mut self, a: usize) -> usize {
        let mut r = a;
        while self.0[r] != r {
            r = self.0[r];
        }
        let mut x = a;
        while self.0[x] != r {
            let n = self.0[x];
            self.0[x] = r;
            x = n;
        }
        r
    }
    fn union(&mut self, a: usize, b: usize) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
            self.0[hi] = lo;
        }
    }
}

/// Joins components at their interface DOFs by primal assembly: each joined set of DOFs
/// becomes one global coordinate, `K = Σ L_cᵀ K_c L_c`, `M = Σ L_cᵀ M_c L_c` with Boolean
/// localisations L_c (stored as index maps).
///
/// Joined DOFs must be the same physical motion in global axes (all components here use
/// global axes). Nodes are paired by id or by coordinates ([`NodeMatching`]); explicit
/// [`Joint`]s join a subset of components. Boundary DOFs of reduced components that stay
/// unjoined are reported ([`JoinReport::unmatched`]).
///
/// # Errors
/// [`CmsError::Component`] for an empty list, a repeated or unknown component name;
/// [`CmsError::AmbiguousMatch`] when a node matches two nodes within the tolerance;
/// [`CmsError::UnknownDof`] for a joint DOF that is not a coordinate (an interior DOF of a
/// reduced component, a removed DOF); [`CmsError::BadValue`] for a bad tolerance.
///
/// ```
/// use rotorvib_cms::{assemble, Component, Dof, JoinConfig, NodeMatching};
/// use faer::mat;
/// // Two 1-DOF springs to ground sharing grid 1 in x: stiffnesses add.
/// let a = Component::from_matrices("a", mat![[2.0]], mat![[1.0]], vec![Dof::new(1, 1)], &[]).unwrap();
/// let b = Component::from_matrices("b", mat![[3.0]], mat![[0.5]], vec![Dof::new(1, 1)], &[]).unwrap();
/// let sys = assemble(vec![a, b], &JoinConfig { matching: NodeMatching::ById, joints: vec![] }).unwrap();
/// assert_eq!(sys.k()[(0, 0)], 5.0);
/// assert_eq!(sys.m()[(0, 0)], 1.5);
/// ```
pub fn assemble(components: Vec<Component>, cfg: &JoinConfig) -> Result<System, CmsError> {
    if components.is_empty() {
        return Err(CmsError::Component {
            name: String::new(),
            reason: "list is empty: nothing to assemble".into(),
        });
    }
    let mut by_name = HashMap::new();
    for (i, c) in components.iter().enumerate() {
        if by_name.insert(c.name().to_string(), i).is_some() {
            return Err(CmsError::Component {
                name: c.name().to_string(),
                reason: "appears twice in the assembly".into(),
            });
        }
    }
    if let NodeMatching::ByCoordinates { tol_m } = cfg.matching
        && !(tol_m.is_finite() && tol_m >= 0.0)
    {
        return Err(CmsError::BadValue {
            what: "node matching".into(),
            reason: format!("tol_m must be non-negative, got {tol_m}"),
        });
    }
    let offset: Vec<usize> = components
        .iter()
        .scan(0, |acc, c| {
            let o = *acc;
            *acc += c.n_coords();
            Some(o)
        })
        .collect();
    let total: usize = components.iter().map(|c| c.n_coords()).sum();
    let mut dsu = Dsu((0..total).collect());
    // Physical coordinates of each component, per node.
    let per_node: Vec<HashMap<u64, Vec<(u8, usize)>>> = components
        .iter()
        .map(|c| {
            let mut h: HashMap<u64, Vec<(u8, usize)>> = HashMap::new();
            for (j, co) in c.coords().iter().enumerate() {
                if let Coord::Physical(d) = co {
                    h.entry(d.grid).or_default().push((d.component, j));
                }
            }
            h
        })
        .collect();
    let mut explicit_pairs = std::collections::HashSet::new();
    let mut report = JoinReport::default();
    let mut released = Vec::new();
    for jt in &cfg.joints {
        let ca = *by_name
            .get(&jt.component_a)
            .ok_or_else(|| CmsError::Component {
                name: jt.component_a.clone(),
                reason: "is named in a joint but not in the assembly".into(),
            })?;
        let cb = *by_name
            .get(&jt.component_b)
            .ok_or_else(|| CmsError::Component {
                name: jt.component_b.clone(),
                reason: "is named in a joint but not in the assembly".into(),
            })?;
        explicit_pairs.insert((ca, jt.node_a, cb, jt.node_b));
        explicit_pairs.insert((cb, jt.node_b, ca, jt.node_a));
        for comp in jt.components.components() {
            let find = |c: usize, node: u64| -> Result<usize, CmsError> {
                components[c]
                    .coord_index(Dof::new(node, comp))
                    .ok_or_else(|| CmsError::UnknownDof {
                        component: components[c].name().to_string(),
                        dof: Dof::new(node, comp),
                        reason: "not a coordinate (interior of a reduced component, removed, or absent), so it cannot be joined".into(),
                    })
            };
            let ja = find(ca, jt.node_a)?;
            let jb = find(cb, jt.node_b)?;
            dsu.union(offset[ca] + ja, offset[cb] + jb);
        }
        for comp in 1..=6u8 {
            if jt.components.contains(comp) {
                continue;
            }
            for (c, node) in [(ca, jt.node_a), (cb, jt.node_b)] {
                if let Some(j) = components[c].coord_index(Dof::new(node, comp)) {
                    released.push((c, j));
                }
            }
        }
        report.joined.push((
            jt.component_a.clone(),
            jt.node_a,
            jt.component_b.clone(),
            jt.node_b,
            jt.components,
        ));
    }
    // Automatic matching.
    for ca in 0..components.len() {
        for cb in (ca + 1)..components.len() {
            let mut nodes_a: Vec<&u64> = per_node[ca].keys().collect();
            nodes_a.sort();
            for &na in nodes_a {
                let nb = match cfg.matching {
                    NodeMatching::ExplicitOnly => None,
                    NodeMatching::ById => per_node[cb].contains_key(&na).then_some(na),
                    NodeMatching::ByCoordinates { tol_m } => {
                        let Some(xa) = components[ca].node_xyz(na) else {
                            continue;
                        };
                        let mut found: Option<u64> = None;
                        let mut cands: Vec<&u64> = per_node[cb].keys().collect();
                        cands.sort();
                        for &nb in cands {
                            let Some(xb) = components[cb].node_xyz(nb) else {
                                continue;
                            };
                            let d = crate::elements::norm3(crate::elements::sub3(xa, xb));
                            if d <= tol_m {
                                if let Some(first) = found {
                                    return Err(CmsError::AmbiguousMatch {
                                        component: components[ca].name().to_string(),
                                        node: na,
                                        other: components[cb].name().to_string(),
                                        tol_m,
                                        first,
                                        second: nb,
                                    });
                                }
                                found = Some(nb);
                            }
                        }
                        found
                    }
                };
                let Some(nb) = nb else { continue };
                if explicit_pairs.contains(&(ca, na, cb, nb)) {
                    continue;
                }
                let mut set = String::new();
                for &(comp, ja) in &per_node[ca][&na] {
                    if let Some(&(_, jb)) = per_node[cb][&nb].iter().find(|(c2, _)| *c2 == comp) {
                        dsu.union(offset[ca] + ja, offset[cb] + jb);
                        set.push(char::from(b'0' + comp));
                    }
                }
                if !set.is_empty() {
                    let mut digits: Vec<char> = set.chars().collect();
                    digits.sort();
                    let s: String = digits.into_iter().collect();
                    report.joined.push((
                        components[ca].name().to_string(),
                        na,
                        components[cb].name().to_string(),
                        nb,
                        ComponentSet::parse(&s).unwrap_or(ComponentSet::ALL),
                    ));
                }
            }
        }
    }
    // Global numbering in order of first appearance.
    let mut root_to_global: HashMap<usize, usize> = HashMap::new();
    let mut coords = Vec::new();
    let mut local = Vec::with_capacity(components.len());
    let mut set_size: HashMap<usize, usize> = HashMap::new();
    for x in 0..total {
        *set_size.entry(dsu.find(x)).or_insert(0) += 1;
    }
    for (c, comp) in components.iter().enumerate() {
        let mut l = Vec::with_capacity(comp.n_coords());
        for (j, co) in comp.coords().iter().enumerate() {
            let root = dsu.find(offset[c] + j);
            let g = *root_to_global.entry(root).or_insert_with(|| {
                coords.push((c, *co));
                coords.len() - 1
            });
            l.push(g);
        }
        local.push(l);
    }
    for (c, comp) in components.iter().enumerate() {
        let reduced = comp
            .coords()
            .iter()
            .any(|co| !matches!(co, Coord::Physical(_)));
        for (j, co) in comp.coords().iter().enumerate() {
            if let Coord::Physical(d) = co {
                let alone = set_size[&dsu.find(offset[c] + j)] == 1;
                if alone {
                    if released.contains(&(c, j)) {
                        report.released.push((comp.name().to_string(), *d));
                    } else if reduced && components.len() > 1 {
                        report.unmatched.push((comp.name().to_string(), *d));
                    }
                }
            }
        }
    }
    let n = coords.len();
    let mut k = Mat::zeros(n, n);
    let mut m = Mat::zeros(n, n);
    for (c, comp) in components.iter().enumerate() {
        let l = &local[c];
        for j in 0..comp.n_coords() {
            for i in 0..comp.n_coords() {
                k[(l[i], l[j])] += comp.k()[(i, j)];
                m[(l[i], l[j])] += comp.m()[(i, j)];
            }
        }
    }
    // Discrete dampers add like stiffness; without any the system has no C.
    let c = components.iter().any(|c| c.c().is_some()).then(|| {
        let mut c = Mat::zeros(n, n);
        for (ci, comp) in components.iter().enumerate() {
            if let Some(cc) = comp.c() {
                let l = &local[ci];
                for j in 0..comp.n_coords() {
                    for i in 0..comp.n_coords() {
                        c[(l[i], l[j])] += cc[(i, j)];
                    }
                }
            }
        }
        c
    });
    Ok(System {
        components,
        k,
        m,
        c,
        coords,
        local,
        report,
    })
}

impl System {
    /// A system of one component (for modes and the state-space export).
    pub fn single(component: Component) -> System {
        let n = component.n_coords();
        System {
            k: component.k().clone(),
            m: component.m().clone(),
            c: component.c().cloned(),
            coords: component.coords().iter().map(|c| (0, *c)).collect(),
            local: vec![(0..n).collect()],
            components: vec![component],
            report: JoinReport::default(),
        }
    }
    /// The components, in the order given.
    pub fn components(&self) -> &[Component] {
        &self.components
    }
    /// Global stiffness (n×n).
    pub fn k(&self) -> &Mat<f64> {
        &self.k
    }
    /// Global mass (n×n).
    pub fn m(&self) -> &Mat<f64> {
        &self.m
    }
    /// Global viscous damping of the discrete dampers (n×n, N·s/m); `None` without any.
    pub fn c(&self) -> Option<&Mat<f64>> {
        self.c.as_ref()
    }
    /// Number of global coordinates.
    pub fn n_coords(&self) -> usize {
        self.coords.len()
    }
    /// `(component name, coordinate)` of each global coordinate.
    pub fn coords(&self) -> Vec<(&str, Coord)> {
        self.coords
            .iter()
            .map(|(c, co)| (self.components[*c].name(), *co))
            .collect()
    }
    /// Global index of each coordinate of component `c` (the Boolean localisation L_c).
    pub fn localisation(&self, c: usize) -> &[usize] {
        &self.local[c]
    }
    /// What was joined and what was left open.
    pub fn report(&self) -> &JoinReport {
        &self.report
    }

    pub(crate) fn labels(&self) -> Vec<String> {
        self.coords
            .iter()
            .map(|(c, co)| format!("{} {}", self.components[*c].name(), co))
            .collect()
    }

    /// Index of the component called `name`.
    ///
    /// # Errors
    /// [`CmsError::Component`] if there is none.
    pub fn component_index(&self, name: &str) -> Result<usize, CmsError> {
        self.components
            .iter()
            .position(|c| c.name() == name)
            .ok_or_else(|| CmsError::Component {
                name: name.to_string(),
                reason: "is not in the assembly".into(),
            })
    }

    /// Recovery row of DOF `dof` of component `component` over the global coordinates.
    ///
    /// # Errors
    /// [`CmsError::Component`], [`CmsError::UnknownDof`].
    pub fn recovery_row(&self, component: &str, dof: Dof) -> Result<Vec<f64>, CmsError> {
        let c = self.component_index(component)?;
        let lr = self.components[c].recovery_row(dof)?;
        let mut r = vec![0.0; self.n_coords()];
        for (j, v) in lr.into_iter().enumerate() {
            r[self.local[c][j]] += v;
        }
        Ok(r)
    }

    /// Rigid-body motions on the global coordinates (n×6 about `ref_m`); `None` when a
    /// physical coordinate has no node coordinates.
    pub fn rigid_body_vectors(&self, ref_m: [f64; 3]) -> Option<Mat<f64>> {
        let n = self.n_coords();
        let mut r = Mat::zeros(n, 6);
        for (g, (c, co)) in self.coords.iter().enumerate() {
            if let Coord::Physical(d) = co {
                let x = self.components[*c].node_xyz(d.grid)?;
                let row = rigid_row(d.component, x, ref_m);
                for j in 0..6 {
                    r[(g, j)] = row[j];
                }
            }
        }
        Some(r)
    }

    /// The same checks as [`Component::check`], on the assembled matrices.
    pub fn check(&self) -> ComponentCheck {
        let massless_idx = linalg::massless_indices(self.m.as_ref());
        let mut is_massless = vec![false; self.n_coords()];
        for &j in &massless_idx {
            is_massless[j] = true;
        }
        let massive: Vec<usize> = (0..self.n_coords()).filter(|&j| !is_massless[j]).collect();
        let mm = linalg::sub(self.m.as_ref(), &massive, &massive);
        let r = self.rigid_body_vectors([0.0; 3]);
        let definite = linalg::Chol::new(mm.as_ref()).is_ok();
        let (mass_psd, massless_directions) = psd_info(mm.as_ref(), definite);
        ComponentCheck {
            k_asymmetry: asymmetry(self.k.as_ref()).0,
            m_asymmetry: asymmetry(self.m.as_ref()).0,
            mass_definite_on_kept: definite,
            mass_psd,
            massless_directions,
            massless: massless_idx.iter().map(|&j| self.coords[j].1).collect(),
            rigid_body_residual: r
                .as_ref()
                .map(|r| rigid_residual(self.k.as_ref(), r.as_ref())),
            mass: r
                .as_ref()
                .map(|r| mass_properties_of(self.m.as_ref(), r.as_ref())),
        }
    }
}

/// How a triplet list stores a symmetric matrix.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TripletStorage {
    /// Every entry is given.
    Full,
    /// One triangle is given (Matrix Market `symmetric`, NASTRAN's symmetric forms): each
    /// off-diagonal entry is mirrored.
    Triangle,
}

/// A dense n×n matrix from 0-based `(row, col, value)` triplets; repeated entries add.
///
/// # Errors
/// [`CmsError::BadValue`] naming the entry for an index outside n×n or a non-finite value.
///
/// ```
/// use rotorvib_cms::{dense_from_triplets, TripletStorage};
/// let a = dense_from_triplets(2, &[(0, 0, 2.0), (1, 0, -1.0), (1, 1, 2.0)], TripletStorage::Triangle).unwrap();
/// assert_eq!(a[(0, 1)], -1.0);
/// ```
pub fn dense_from_triplets(
    n: usize,
    entries: &[(usize, usize, f64)],
    storage: TripletStorage,
) -> Result<Mat<f64>, CmsError> {
    let mut a = Mat::zeros(n, n);
    for (e, &(i, j, v)) in entries.iter().enumerate() {
        if i >= n || j >= n || !v.is_finite() {
            return Err(CmsError::BadValue {
                what: format!("triplet {}", e + 1),
                reason: format!("({i}, {j}, {v}) is outside the {n}x{n} matrix or not finite"),
            });
        }
        a[(i, j)] += v;
        if storage == TripletStorage::Triangle && i != j {
            a[(j, i)] += v;
        }
    }
    Ok(a)
}
