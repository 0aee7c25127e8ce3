//! The finite-element description of a component: nodes, beams, rods, bushings, lumped masses,
//! rigid links and single-point constraints, and its assembly into a [`Component`].

use crate::component::{Component, DofStatus};
use crate::elements::{self, BeamProps, cross3, dot3, norm3, scale3, sub3};
use crate::{CmsError, ComponentSet, Dof, Node};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Mat, Side};
use std::collections::{BTreeMap, HashMap, HashSet};

/// A 3D Euler–Bernoulli beam with consistent mass between nodes `a` and `b`.
///
/// Local axes: x from a to b; y is the part of `orientation` normal to x (NASTRAN's CBAR `v`
/// vector, which lies in the local x–y plane); z = x × y. `iz_m4` resists bending in the x–y
/// plane (deflection along y), `iy_m4` bending in the x–z plane; `j_m4` is the torsion constant
/// (GJ/L), the torsional mass uses the polar moment `iy + iz`.
#[derive(Debug, Clone, PartialEq)]
pub struct Beam {
    /// Element id (for messages).
    pub id: u64,
    /// First node.
    pub a: u64,
    /// Second node.
    pub b: u64,
    /// Young's modulus, Pa.
    pub e_pa: f64,
    /// Shear modulus, Pa.
    pub g_pa: f64,
    /// Density, kg/m³.
    pub rho_kg_m3: f64,
    /// Cross-section area, m².
    pub area_m2: f64,
    /// Second moment of area about local y, m⁴.
    pub iy_m4: f64,
    /// Second moment of area about local z, m⁴.
    pub iz_m4: f64,
    /// Torsion constant, m⁴.
    pub j_m4: f64,
    /// Orientation vector (global axes), any length, not parallel to the axis.
    pub orientation: [f64; 3],
}

impl Beam {
    /// A beam (see the field docs for units and axes).
    pub fn new(
        id: u64,
        a: u64,
        b: u64,
        e_pa: f64,
        g_pa: f64,
        rho_kg_m3: f64,
        area_m2: f64,
        iy_m4: f64,
        iz_m4: f64,
        j_m4: f64,
        orientation: [f64; 3],
    ) -> Beam {
        Beam {
            id,
            a,
            b,
            e_pa,
            g_pa,
            rho_kg_m3,
            area_m2,
            iy_m4,
            iz_m4,
            j_m4,
            orientation,
        }
    }
}

/// How a rod's axial stiffness is given.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RodStiffness {
    /// `k = E A / L`.
    Material {
        /// Young's modulus, Pa.
        e_pa: f64,
        /// Area, m².
        area_m2: f64,
    },
    /// A given axial stiffness, N/m.
    Spring {
        /// Stiffness, N/m.
        k_n_m: f64,
    },
}

/// A rod's mass model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RodMass {
    /// Massless (a spring strut).
    None,
    /// Consistent mass `m/6 [2I, I; I, 2I]` on the translations.
    Consistent {
        /// Total mass, kg.
        mass_kg: f64,
    },
    /// Half the mass at each end.
    Lumped {
        /// Total mass, kg.
        mass_kg: f64,
    },
}

/// An axial rod or strut between two nodes: stiffness along the line joining them, exactly
/// invariant under rigid motion. It has no rotational stiffness, so the rotations of a node
/// held by rods only have neither stiffness nor mass and are removed (reported).
#[derive(Debug, Clone, PartialEq)]
pub struct Rod {
    /// Element id.
    pub id: u64,
    /// First node.
    pub a: u64,
    /// Second node.
    pub b: u64,
    /// Axial stiffness.
    pub stiffness: RodStiffness,
    /// Mass model.
    pub mass: RodMass,
}

/// Where a bushing's stiffness acts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BushingLocation {
    /// At node a.
    NodeA,
    /// Halfway between the nodes (NASTRAN CBUSH's default S = 0.5).
    Midpoint,
    /// At a given point, m.
    Point([f64; 3]),
}

/// A general 6×6 spring (bushing) between two nodes or from a node to ground.
///
/// `stiffness` acts on the relative motion (b − a, or a − ground) of the point `location`,
/// in global axes, order tx, ty, tz, rx, ry, rz (N/m, N/rad, N·m/m, N·m/rad); it must be
/// symmetric. Between non-coincident nodes the offsets to `location` are included, so the
/// bushing carries no load under rigid motion.
#[derive(Debug, Clone, PartialEq)]
pub struct Bushing {
    /// Element id.
    pub id: u64,
    /// First node.
    pub a: u64,
    /// Second node; `None` grounds the bushing.
    pub b: Option<u64>,
    /// 6×6 stiffness, global axes.
    pub stiffness: [[f64; 6]; 6],
    /// Where it acts.
    pub location: BushingLocation,
}

impl Bushing {
    /// A diagonal bushing (`k[i]` on component i+1).
    pub fn diagonal(
        id: u64,
        a: u64,
        b: Option<u64>,
        k: [f64; 6],
        location: BushingLocation,
    ) -> Bushing {
        let mut s = [[0.0; 6]; 6];
        for i in 0..6 {
            s[i][i] = k[i];
        }
        Bushing {
            id,
            a,
            b,
            stiffness: s,
            location,
        }
    }
}

/// What a discrete damper resists.
#[derive(Debug, Clone, PartialEq)]
pub enum DamperKind {
    /// An axial dashpot (NASTRAN CDAMP/CVISC along the line of two nodes, a rod's damping):
    /// `c` on the relative velocity along the unit vector from a to b, N·s/m.
    Axial {
        /// Damping coefficient, N·s/m.
        c_n_s_m: f64,
    },
    /// A 6×6 viscous damping (a CBUSH's `B`) on the relative velocity of the point `location`,
    /// global axes, order tx, ty, tz, rx, ry, rz (N·s/m, N·m·s/rad); symmetric, with the same
    /// geometry as a [`Bushing`]'s stiffness.
    Bushing {
        /// 6×6 damping, global axes (boxed: it is large beside the axial variant).
        damping: Box<[[f64; 6]; 6]>,
        /// Where it acts.
        location: BushingLocation,
    },
}

/// A discrete viscous damper between two nodes or from a node to ground: its force is
/// `C v` on the relative velocity, so the structure gets a physical damping matrix C beside K
/// and M (a seat support's damper, an engine mount's), and the exported plant carries the
/// full modal damping matrix `Φᵀ C Φ` instead of a diagonal one.
#[derive(Debug, Clone, PartialEq)]
pub struct Damper {
    /// Element id (dampers are numbered apart from the other elements).
    pub id: u64,
    /// First node.
    pub a: u64,
    /// Second node; `None` grounds the damper (an axial damper needs two nodes).
    pub b: Option<u64>,
    /// What it resists.
    pub kind: DamperKind,
}

/// A lumped mass with rotary inertia whose centre is offset from its node.
#[derive(Debug, Clone, PartialEq)]
pub struct LumpedMass {
    /// Element id.
    pub id: u64,
    /// Node it is attached to (rigidly).
    pub node: u64,
    /// Mass, kg.
    pub mass_kg: f64,
    /// Inertia tensor about its own centre, global axes, kg·m² (symmetric, positive
    /// semidefinite; all zero for a point mass).
    pub inertia_kg_m2: [[f64; 3]; 3],
    /// Offset of its centre from the node, m.
    pub offset_m: [f64; 3],
}

impl LumpedMass {
    /// A point mass at the node (no rotary inertia: the node's rotations get no mass).
    pub fn point(id: u64, node: u64, mass_kg: f64) -> LumpedMass {
        LumpedMass {
            id,
            node,
            mass_kg,
            inertia_kg_m2: [[0.0; 3]; 3],
            offset_m: [0.0; 3],
        }
    }
}

/// A rigid link (NASTRAN RBE2): the `components` of every dependent node follow the
/// independent node rigidly, `u_d = E(x_d − x_i) u_i` restricted to those components. The
/// dependent DOFs are eliminated by the constraint transformation and recovered exactly; use
/// it to attach offset points (cabin floor points off a beam axis).
#[derive(Debug, Clone, PartialEq)]
pub struct Rbe2 {
    /// Element id.
    pub id: u64,
    /// Independent node.
    pub independent: u64,
    /// Dependent nodes.
    pub dependent: Vec<u64>,
    /// Dependent components (usually all six).
    pub components: ComponentSet,
}

/// A single-point constraint: the `components` of `node` are fixed to zero.
#[derive(Debug, Clone, PartialEq)]
pub struct Spc {
    /// The node.
    pub node: u64,
    /// The fixed components.
    pub components: ComponentSet,
}

/// A finite-element component description. Every node has 6 DOFs (NASTRAN's 1–6 = tx, ty,
/// tz, rx, ry, rz, global axes); SI units.
///
/// ```
/// use rotorvib_cms::{Beam, ComponentSet, Model, Node, Spc};
/// // A steel cantilever, 1 m, in two elements.
/// let mut model = Model::default();
/// model.nodes = (0..3).map(|i| Node::new(i + 1, [0.5 * i as f64, 0.0, 0.0])).collect();
/// for e in 0..2 {
///     model.beams.push(Beam::new(e + 1, e + 1, e + 2, 210e9, 81e9, 7850.0, 1e-4, 8e-10, 8e-10, 1.6e-9, [0.0, 0.0, 1.0]));
/// }
/// model.spcs.push(Spc { node: 1, components: ComponentSet::ALL });
/// let c = model.build("cantilever").unwrap();
/// assert_eq!(c.n_coords(), 12);
/// ```
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Model {
    /// Nodes.
    pub nodes: Vec<Node>,
    /// Beams.
    pub beams: Vec<Beam>,
    /// Rods and struts.
    pub rods: Vec<Rod>,
    /// Bushings.
    pub bushings: Vec<Bushing>,
    /// Lumped masses.
    pub masses: Vec<LumpedMass>,
    /// Rigid links.
    pub rbe2: Vec<Rbe2>,
    /// Single-point constraints.
    pub spcs: Vec<Spc>,
    /// Discrete viscous dampers.
    pub dampers: Vec<Damper>,
}

fn bad(what: String, reason: impl Into<String>) -> CmsError {
    CmsError::BadValue {
        what,
        reason: reason.into(),
    }
}

fn check_positive(what: &str, name: &str, v: f64) -> Result<(), CmsError> {
    if !(v.is_finite() && v > 0.0) {
        return Err(bad(
            what.to_string(),
            format!("{name} must be positive and finite, got {v}"),
        ));
    }
    Ok(())
}

fn check_nonneg(what: &str, name: &str, v: f64) -> Result<(), CmsError> {
    if !(v.is_finite() && v >= 0.0) {
        return Err(bad(
            what.to_string(),
            format!("{name} must be non-negative and finite, got {v}"),
        ));
    }
    Ok(())
}

/// Checks a bushing's or damper's 6×6 matrix: finite, symmetric (to 1e-9 of its largest
/// entry), non-negative diagonal.
fn check_six(what: &str, quantity: &str, s: &[[f64; 6]; 6]) -> Result<Mat<f64>, CmsError> {
    let ks = Mat::from_fn(6, 6, |i, j| s[i][j]);
    let kmax = crate::linalg::max_abs(ks.as_ref());
    for i in 0..6 {
        for j in 0..6 {
            if !ks[(i, j)].is_finite() {
                return Err(bad(
                    what.to_string(),
                    format!("{quantity} entries must be finite"),
                ));
            }
            if (ks[(i, j)] - ks[(j, i)]).abs() > 1e-9 * kmax {
                return Err(bad(
                    what.to_string(),
                    format!("{quantity} is not symmetric at ({}, {})", i + 1, j + 1),
                ));
            }
        }
        if ks[(i, i)] < 0.0 {
            return Err(bad(
                what.to_string(),
                format!("{quantity} diagonal {} is negative", i + 1),
            ));
        }
    }
    Ok(ks)
}

/// Where element matrices are added: a dense matrix, or triplets (duplicates mean a sum).
enum Sink {
    Dense(Mat<f64>),
    Triplets(Vec<(usize, usize, f64)>),
}

impl Sink {
    fn new(n: usize, dense: bool) -> Sink {
        if dense {
            Sink::Dense(Mat::zeros(n, n))
        } else {
            Sink::Triplets(Vec::new())
        }
    }

    fn add(&mut self, i: usize, j: usize, v: f64) {
        match self {
            Sink::Dense(a) => a[(i, j)] += v,
            Sink::Triplets(t) => t.push((i, j, v)),
        }
    }

    fn into_dense(self, n: usize) -> Mat<f64> {
        match self {
            Sink::Dense(a) => a,
            Sink::Triplets(t) => {
                let mut a = Mat::zeros(n, n);
                for (i, j, v) in t {
                    a[(i, j)] += v;
                }
                a
            }
        }
    }

    fn into_sparse(self, n: usize) -> SparseColMat<usize, f64> {
        let trip: Vec<Triplet<usize, usize, f64>> = match self {
            Sink::Dense(a) => {
                let mut t = Vec::new();
                for j in 0..n {
                    for i in 0..n {
                        if a[(i, j)] != 0.0 {
                            t.push(Triplet::new(i, j, a[(i, j)]));
                        }
                    }
                }
                t
            }
            Sink::Triplets(t) => t
                .into_iter()
                .map(|(i, j, v)| Triplet::new(i, j, v))
                .collect(),
        };
        // Indices come from the model's own DOF numbering, inside 0..n.
        let a = SparseColMat::try_new_from_triplets(n, n, &trip)
            .expect("element scatter indices lie inside the matrix");
        // Element matrices in global axes are symmetric to rounding: make the sum exactly so.
        crate::sparse_cb::symmetrized(a.as_ref()).0
    }
}

struct Scatter {
    k: Sink,
    m: Sink,
    c: Sink,
}

/// Sparse K and M (both triangles stored) with the DOF of each row.
pub type SparseMatrices = (SparseColMat<usize, f64>, SparseColMat<usize, f64>, Vec<Dof>);

/// A model assembled on its free DOFs, before the component checks.
struct Assembled {
    k: Sink,
    m: Sink,
    /// `None` without dampers.
    c: Option<Sink>,
    nf: usize,
    coord_dofs: Vec<Dof>,
    all_dofs: Vec<Dof>,
    rows: Vec<Vec<(usize, f64)>>,
    status: Vec<DofStatus>,
    geo: BTreeMap<u64, [f64; 3]>,
    fixed: Vec<Dof>,
    dependent: Vec<Dof>,
}

impl Model {
    /// Assembles the component: element matrices in global axes, rigid links and single-point
    /// constraints eliminated by the constraint transformation `u = T u_free` (applied element
    /// by element, so `K = Tᵀ K_e T` costs no dense products), then DOFs with neither stiffness
    /// nor mass removed and reported.
    ///
    /// # Errors
    /// [`CmsError::DuplicateNode`], [`CmsError::UnknownNode`] naming the element,
    /// [`CmsError::DuplicateElement`], [`CmsError::BadValue`] (non-positive length or property,
    /// orientation parallel to a beam axis, asymmetric bushing or inertia, negative mass),
    /// [`CmsError::DoubleConstraint`], [`CmsError::ConstraintCycle`].
    pub fn build(&self, name: &str) -> Result<Component, CmsError> {
        let a = self.assemble(true)?;
        Component::prepare(
            name,
            a.k.into_dense(a.nf),
            a.m.into_dense(a.nf),
            a.c.map(|c| c.into_dense(a.nf)),
            a.coord_dofs,
            a.all_dofs,
            a.rows,
            a.status,
            a.geo,
            a.fixed,
            a.dependent,
        )
    }

    /// The assembled K and M on the free DOFs (single-point constraints and rigid-link
    /// dependent DOFs eliminated, as [`Model::build`] does) as sparse matrices, both triangles
    /// stored, with the DOF of each row: the form a finite-element program exports for a
    /// large model (see [`crate::SparseComponent::from_matrices`]).
    ///
    /// # Errors
    /// As [`Model::build`].
    pub fn sparse_matrices(&self) -> Result<SparseMatrices, CmsError> {
        if let Some(dp) = self.dampers.first() {
            return Err(bad(
                format!("damper {}", dp.id),
                "the sparse matrices carry K and M only; a model with dampers is built with Model::build_sparse (or Model::build)",
            ));
        }
        let a = self.assemble(false)?;
        Ok((a.k.into_sparse(a.nf), a.m.into_sparse(a.nf), a.coord_dofs))
    }

    /// The component as [`Model::build`] makes it, with K, M and the dampers' C kept sparse
    /// (both triangles stored) and the rigid links' recovery rows, so that a large element
    /// model is reduced by [`crate::craig_bampton_sparse`] (or [`crate::craig_bampton_auto`])
    /// without anything n × n; its rigid-link dependent DOFs can be boundary DOFs there as on
    /// the dense path.
    ///
    /// # Errors
    /// As [`Model::build`].
    pub fn build_sparse(&self, name: &str) -> Result<crate::SparseComponent, CmsError> {
        let a = self.assemble(false)?;
        crate::SparseComponent::prepare(
            name,
            (
                a.k.into_sparse(a.nf),
                a.m.into_sparse(a.nf),
                a.c.map(|c| c.into_sparse(a.nf)),
            ),
            a.coord_dofs,
            a.all_dofs,
            a.rows,
            a.status,
            a.geo,
            (a.fixed, a.dependent),
            (0.0, 0.0),
        )
    }

    fn assemble(&self, dense: bool) -> Result<Assembled, CmsError> {
        let mut node_index: HashMap<u64, usize> = HashMap::new();
        let mut geo = BTreeMap::new();
        for (i, nd) in self.nodes.iter().enumerate() {
            if node_index.insert(nd.id, i).is_some() {
                return Err(CmsError::DuplicateNode { id: nd.id });
            }
            if nd.xyz_m.iter().any(|v| !v.is_finite()) {
                return Err(bad(format!("node {}", nd.id), "coordinates must be finite"));
            }
            geo.insert(nd.id, nd.xyz_m);
        }
        let node = |what: &str, id: u64| -> Result<(usize, [f64; 3]), CmsError> {
            node_index
                .get(&id)
                .map(|&i| (i, self.nodes[i].xyz_m))
                .ok_or_else(|| CmsError::UnknownNode {
                    what: what.to_string(),
                    node: id,
                })
        };
        let nn = self.nodes.len();
        let ndof = 6 * nn;
        let all_dofs: Vec<Dof> = self
            .nodes
            .iter()
            .flat_map(|nd| Dof::all_of(nd.id))
            .collect();

        // Constraints: fixed DOFs and rigid-link expressions.
        let mut owner: HashMap<usize, String> = HashMap::new();
        let mut claim = |dof_idx: usize, by: String| -> Result<(), CmsError> {
            if let Some(prev) = owner.get(&dof_idx) {
                return Err(CmsError::DoubleConstraint {
                    dof: all_dofs[dof_idx],
                    first: prev.clone(),
                    second: by,
                });
            }
            owner.insert(dof_idx, by);
            Ok(())
        };
        let mut fixed = vec![false; ndof];
        for spc in &self.spcs {
            let what = format!("spc on node {}", spc.node);
            let (ni, _) = node(&what, spc.node)?;
            for c in spc.components.components() {
                let d = 6 * ni + (c as usize - 1);
                claim(d, what.clone())?;
                fixed[d] = true;
            }
        }
        let mut depends: HashMap<usize, Vec<(usize, f64)>> = HashMap::new();
        let mut rb_ids = HashSet::new();
        for rb in &self.rbe2 {
            let what = format!("rbe2 {}", rb.id);
            if !rb_ids.insert(rb.id) {
                return Err(CmsError::DuplicateElement {
                    kind: "rbe2",
                    id: rb.id,
                });
            }
            let (ii, xi) = node(&what, rb.independent)?;
            if rb.dependent.is_empty() || rb.components.is_empty() {
                return Err(bad(what, "needs at least one dependent node and component"));
            }
            for &dn in &rb.dependent {
                let (di, xd) = node(&what, dn)?;
                if di == ii {
                    return Err(bad(
                        what,
                        format!("node {dn} is both independent and dependent"),
                    ));
                }
                let e = elements::transfer(sub3(xd, xi));
                for c in rb.components.components() {
                    let r = c as usize - 1;
                    let d = 6 * di + r;
                    claim(d, what.clone())?;
                    let expr: Vec<(usize, f64)> = (0..6)
                        .filter(|&k| e[(r, k)] != 0.0)
                        .map(|k| (6 * ii + k, e[(r, k)]))
                        .collect();
                    depends.insert(d, expr);
                }
            }
        }
        // Resolve chains of rigid links: every DOF in terms of free DOFs.
        let mut expansion: Vec<Option<Vec<(usize, f64)>>> = vec![None; ndof];
        let mut state = vec![0u8; ndof];
        fn resolve(
            d: usize,
            fixed: &[bool],
            depends: &HashMap<usize, Vec<(usize, f64)>>,
            expansion: &mut Vec<Option<Vec<(usize, f64)>>>,
            state: &mut Vec<u8>,
            all: &[Dof],
        ) -> Result<(), CmsError> {
            if state[d] == 2 {
                return Ok(());
            }
            if state[d] == 1 {
                return Err(CmsError::ConstraintCycle { dof: all[d] });
            }
            state[d] = 1;
            let exp = if fixed[d] {
                Vec::new()
            } else if let Some(expr) = depends.get(&d) {
                let mut acc: BTreeMap<usize, f64> = BTreeMap::new();
                for &(j, c) in expr {
                    resolve(j, fixed, depends, expansion, state, all)?;
                    for &(f, cf) in expansion[j].as_ref().into_iter().flatten() {
                        *acc.entry(f).or_insert(0.0) += c * cf;
                    }
                }
                acc.into_iter().filter(|&(_, v)| v != 0.0).collect()
            } else {
                vec![(d, 1.0)]
            };
            expansion[d] = Some(exp);
            state[d] = 2;
            Ok(())
        }
        for d in 0..ndof {
            resolve(d, &fixed, &depends, &mut expansion, &mut state, &all_dofs)?;
        }
        let free: Vec<usize> = (0..ndof)
            .filter(|d| !fixed[*d] && !depends.contains_key(d))
            .collect();
        let mut col = vec![usize::MAX; ndof];
        for (c, &d) in free.iter().enumerate() {
            col[d] = c;
        }
        let rows: Vec<Vec<(usize, f64)>> = expansion
            .iter()
            .map(|e| {
                e.as_ref()
                    .into_iter()
                    .flatten()
                    .map(|&(d, c)| (col[d], c))
                    .collect()
            })
            .collect();
        let nf = free.len();
        let mut sc = Scatter {
            k: Sink::new(nf, dense),
            m: Sink::new(nf, dense),
            c: Sink::new(nf, dense),
        };
        let scatter = |a: &mut Sink, e: &Mat<f64>, nodes_idx: &[usize]| {
            let dofs: Vec<usize> = nodes_idx
                .iter()
                .flat_map(|&ni| (0..6).map(move |c| 6 * ni + c))
                .collect();
            for (li, &gi) in dofs.iter().enumerate() {
                for (lj, &gj) in dofs.iter().enumerate() {
                    let v = e[(li, lj)];
                    if v == 0.0 {
                        continue;
                    }
                    for &(fa, ca) in &rows[gi] {
                        for &(fb, cb) in &rows[gj] {
                            a.add(fa, fb, ca * v * cb);
                        }
                    }
                }
            }
        };

        let mut ids = HashSet::new();
        for bm in &self.beams {
            let what = format!("beam {}", bm.id);
            if !ids.insert(bm.id) {
                return Err(CmsError::DuplicateElement {
                    kind: "beam",
                    id: bm.id,
                });
            }
            let (ia, xa) = node(&what, bm.a)?;
            let (ib, xb) = node(&what, bm.b)?;
            for (nm, v) in [
                ("e_pa", bm.e_pa),
                ("g_pa", bm.g_pa),
                ("area_m2", bm.area_m2),
                ("iy_m4", bm.iy_m4),
                ("iz_m4", bm.iz_m4),
                ("j_m4", bm.j_m4),
            ] {
                check_positive(&what, nm, v)?;
            }
            check_nonneg(&what, "rho_kg_m3", bm.rho_kg_m3)?;
            let d = sub3(xb, xa);
            let l = norm3(d);
            if l <= 0.0 {
                return Err(bad(
                    what,
                    format!("nodes {} and {} coincide (zero length)", bm.a, bm.b),
                ));
            }
            let ex = scale3(d, 1.0 / l);
            let v = bm.orientation;
            let vn = norm3(v);
            if !vn.is_finite() || vn == 0.0 {
                return Err(bad(what, "orientation vector must be finite and non-zero"));
            }
            let vp = sub3(v, scale3(ex, dot3(v, ex)));
            let vpn = norm3(vp);
            if vpn <= 1e-6 * vn {
                return Err(bad(what, "orientation vector is parallel to the beam axis"));
            }
            let ey = scale3(vp, 1.0 / vpn);
            let ez = cross3(ex, ey);
            let props = BeamProps {
                e: bm.e_pa,
                g: bm.g_pa,
                rho: bm.rho_kg_m3,
                area: bm.area_m2,
                iy: bm.iy_m4,
                iz: bm.iz_m4,
                j: bm.j_m4,
            };
            let (kl, ml) = elements::beam_local(&props, l);
            let lam = [ex, ey, ez];
            scatter(&mut sc.k, &elements::to_global(&kl, lam), &[ia, ib]);
            scatter(&mut sc.m, &elements::to_global(&ml, lam), &[ia, ib]);
        }
        let mut ids = HashSet::new();
        for rd in &self.rods {
            let what = format!("rod {}", rd.id);
            if !ids.insert(rd.id) {
                return Err(CmsError::DuplicateElement {
                    kind: "rod",
                    id: rd.id,
                });
            }
            let (ia, xa) = node(&what, rd.a)?;
            let (ib, xb) = node(&what, rd.b)?;
            let d = sub3(xb, xa);
            let l = norm3(d);
            if l <= 0.0 {
                return Err(bad(
                    what,
                    format!("nodes {} and {} coincide (zero length)", rd.a, rd.b),
                ));
            }
            let k = match rd.stiffness {
                RodStiffness::Material { e_pa, area_m2 } => {
                    check_positive(&what, "e_pa", e_pa)?;
                    check_positive(&what, "area_m2", area_m2)?;
                    e_pa * area_m2 / l
                }
                RodStiffness::Spring { k_n_m } => {
                    check_positive(&what, "k_n_m", k_n_m)?;
                    k_n_m
                }
            };
            let e = scale3(d, 1.0 / l);
            scatter(&mut sc.k, &elements::rod_stiffness(e, k), &[ia, ib]);
            match rd.mass {
                RodMass::None => {}
                RodMass::Consistent { mass_kg } | RodMass::Lumped { mass_kg } => {
                    check_nonneg(&what, "mass_kg", mass_kg)?;
                    let consistent = matches!(rd.mass, RodMass::Consistent { .. });
                    scatter(
                        &mut sc.m,
                        &elements::rod_mass(mass_kg, consistent),
                        &[ia, ib],
                    );
                }
            }
        }
        let mut ids = HashSet::new();
        for bu in &self.bushings {
            let what = format!("bushing {}", bu.id);
            if !ids.insert(bu.id) {
                return Err(CmsError::DuplicateElement {
                    kind: "bushing",
                    id: bu.id,
                });
            }
            let ks = check_six(&what, "stiffness", &bu.stiffness)?;
            let (ia, xa) = node(&what, bu.a)?;
            match bu.b {
                Some(b) => {
                    let (ib, xb) = node(&what, b)?;
                    let p = match bu.location {
                        BushingLocation::NodeA => xa,
                        BushingLocation::Midpoint => {
                            scale3([xa[0] + xb[0], xa[1] + xb[1], xa[2] + xb[2]], 0.5)
                        }
                        BushingLocation::Point(p) => p,
                    };
                    scatter(&mut sc.k, &elements::bushing_two(&ks, xa, xb, p), &[ia, ib]);
                }
                None => {
                    let p = match bu.location {
                        BushingLocation::NodeA | BushingLocation::Midpoint => xa,
                        BushingLocation::Point(p) => p,
                    };
                    scatter(&mut sc.k, &elements::bushing_ground(&ks, xa, p), &[ia]);
                }
            }
        }
        let mut ids = HashSet::new();
        for lm in &self.masses {
            let what = format!("mass {}", lm.id);
            if !ids.insert(lm.id) {
                return Err(CmsError::DuplicateElement {
                    kind: "mass",
                    id: lm.id,
                });
            }
            let (ia, _) = node(&what, lm.node)?;
            check_nonneg(&what, "mass_kg", lm.mass_kg)?;
            let j = lm.inertia_kg_m2;
            let jm = Mat::from_fn(3, 3, |r, c| j[r][c]);
            let jmax = crate::linalg::max_abs(jm.as_ref());
            for r in 0..3 {
                for c in 0..3 {
                    if !j[r][c].is_finite() || (j[r][c] - j[c][r]).abs() > 1e-9 * jmax {
                        return Err(bad(what, "inertia tensor must be finite and symmetric"));
                    }
                }
            }
            if lm.offset_m.iter().any(|v| !v.is_finite()) {
                return Err(bad(what, "offset must be finite"));
            }
            if jmax > 0.0 {
                let ev = jm
                    .self_adjoint_eigenvalues(Side::Lower)
                    .map_err(|_| bad(what.clone(), "inertia eigenvalues did not converge"))?;
                if ev[0] < -1e-12 * jmax {
                    return Err(bad(
                        what,
                        format!(
                            "inertia tensor is not positive semidefinite (eigenvalue {:.3e})",
                            ev[0]
                        ),
                    ));
                }
            }
            scatter(
                &mut sc.m,
                &elements::lumped_mass(lm.mass_kg, j, lm.offset_m),
                &[ia],
            );
        }

        let mut ids = HashSet::new();
        let mut any_damper = false;
        for dp in &self.dampers {
            let what = format!("damper {}", dp.id);
            if !ids.insert(dp.id) {
                return Err(CmsError::DuplicateElement {
                    kind: "damper",
                    id: dp.id,
                });
            }
            let (ia, xa) = node(&what, dp.a)?;
            let b = match dp.b {
                Some(b) => Some(node(&what, b)?),
                None => None,
            };
            match (&dp.kind, b) {
                (&DamperKind::Axial { c_n_s_m }, Some((ib, xb))) => {
                    check_nonneg(&what, "c_n_s_m", c_n_s_m)?;
                    let d = sub3(xb, xa);
                    let l = norm3(d);
                    if l <= 0.0 {
                        return Err(bad(
                            what,
                            "its nodes coincide: an axial damper needs a line between them",
                        ));
                    }
                    // The same pattern as a rod's stiffness, on velocities.
                    let e = elements::rod_stiffness(scale3(d, 1.0 / l), c_n_s_m);
                    scatter(&mut sc.c, &e, &[ia, ib]);
                }
                (DamperKind::Axial { .. }, None) => {
                    return Err(bad(what, "an axial damper needs two nodes"));
                }
                (DamperKind::Bushing { damping, location }, b) => {
                    let cs = check_six(&what, "damping", damping)?;
                    let location = *location;
                    match b {
                        Some((ib, xb)) => {
                            let p = match location {
                                BushingLocation::NodeA => xa,
                                BushingLocation::Midpoint => {
                                    scale3([xa[0] + xb[0], xa[1] + xb[1], xa[2] + xb[2]], 0.5)
                                }
                                BushingLocation::Point(p) => p,
                            };
                            let e = elements::bushing_two(&cs, xa, xb, p);
                            scatter(&mut sc.c, &e, &[ia, ib]);
                        }
                        None => {
                            let p = match location {
                                BushingLocation::NodeA | BushingLocation::Midpoint => xa,
                                BushingLocation::Point(p) => p,
                            };
                            scatter(&mut sc.c, &elements::bushing_ground(&cs, xa, p), &[ia]);
                        }
                    }
                }
            }
            any_damper = true;
        }

        let mut status = vec![DofStatus::Kept; ndof];
        let mut fixed_list = Vec::new();
        let mut dep_list = Vec::new();
        for d in 0..ndof {
            if fixed[d] {
                status[d] = DofStatus::Fixed;
                fixed_list.push(all_dofs[d]);
            } else if depends.contains_key(&d) {
                status[d] = DofStatus::Dependent;
                dep_list.push(all_dofs[d]);
            }
        }
        let coord_dofs: Vec<Dof> = free.iter().map(|&d| all_dofs[d]).collect();
        Ok(Assembled {
            k: sc.k,
            m: sc.m,
            c: any_damper.then_some(sc.c),
            nf,
            coord_dofs,
            all_dofs,
            rows,
            status,
            geo,
            fixed: fixed_list,
            dependent: dep_list,
        })
    }
}
