//! A structural component: symmetric K and M on generalized coordinates, the map from them to
//! every physical DOF, the node geometry, and the checks.

use crate::linalg::{self, Chol, rigid_row};
use crate::{CmsError, Dof, Node};
use faer::{Mat, MatRef};
use std::collections::{BTreeMap, HashMap};
use std::fmt;

/// A generalized coordinate of a component.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Coord {
    /// A physical DOF (m or rad): every DOF of a full model, the boundary DOFs of a
    /// Craig–Bampton model.
    Physical(Dof),
    /// Amplitude of fixed-interface mode `i` (0-based), unit modal mass, kg^½·m.
    Modal(usize),
    /// Amplitude of residual (static correction) vector `i` (0-based), unit modal mass.
    Residual(usize),
}

impl fmt::Display for Coord {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Coord::Physical(d) => write!(f, "dof {d}"),
            Coord::Modal(i) => write!(f, "mode {}", i + 1),
            Coord::Residual(i) => write!(f, "residual vector {}", i + 1),
        }
    }
}

/// What became of a physical DOF when the component was prepared.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DofStatus {
    /// Kept: a coordinate (or recovered from the coordinates after a reduction).
    Kept,
    /// Fixed to zero by a single-point constraint.
    Fixed,
    /// Eliminated by a rigid link (recovered exactly from its independent DOFs).
    Dependent,
    /// Removed because it had neither stiffness nor mass (NASTRAN's AUTOSPC): its motion is
    /// undefined, and a channel on it is an error.
    Removed,
}

/// What preparing a component found and did (returned as data, shown to the user).
#[derive(Debug, Clone, PartialEq)]
pub struct PrepReport {
    /// DOFs removed for having neither stiffness nor mass.
    pub removed: Vec<Dof>,
    /// DOFs kept that carry stiffness but no mass (condensed statically in every eigenproblem).
    pub massless: Vec<Dof>,
    /// DOFs fixed by single-point constraints.
    pub fixed: Vec<Dof>,
    /// DOFs eliminated by rigid links.
    pub dependent: Vec<Dof>,
    /// max |K − Kᵀ| / max |K| of the matrices given (they are symmetrized).
    pub k_asymmetry: f64,
    /// max |M − Mᵀ| / max |M|.
    pub m_asymmetry: f64,
}

/// Rigid-body mass properties from `Rᵀ M R`, R the six rigid-body motions about the origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassProperties {
    /// `Rᵀ M R` about the global origin, rows/columns tx, ty, tz, rx, ry, rz (kg, kg·m, kg·m²).
    pub rigid_mass: [[f64; 6]; 6],
    /// Mass, kg (mean of the three translational diagonal entries).
    pub mass_kg: f64,
    /// Centre of gravity, m.
    pub cg_m: [f64; 3],
    /// Inertia tensor about the centre of gravity, global axes, kg·m².
    pub inertia_cg_kg_m2: [[f64; 3]; 3],
}

impl MassProperties {
    /// Mass properties from a 6×6 rigid-body mass matrix about the origin:
    /// `[[m I, −m[c]×], [m[c]×, I_o]]`, so `c_x = B₁₂/m`, `c_y = −B₀₂/m`, `c_z = B₀₁/m` for
    /// `B` the translation–rotation block, and `I_cg = I_o − m(|c|²I − c cᵀ)`.
    pub fn from_rigid_mass(rm: [[f64; 6]; 6]) -> MassProperties {
        let m = (rm[0][0] + rm[1][1] + rm[2][2]) / 3.0;
        let c = if m > 0.0 {
            // Average the two entries that carry each coordinate.
            [
                0.5 * (rm[1][5] - rm[2][4]) / m,
                0.5 * (rm[2][3] - rm[0][5]) / m,
                0.5 * (rm[0][4] - rm[1][3]) / m,
            ]
        } else {
            [0.0; 3]
        };
        let c2 = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
        let mut inertia = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                let par = m * (if i == j { c2 } else { 0.0 } - c[i] * c[j]);
                inertia[i][j] = rm[3 + i][3 + j] - par;
            }
        }
        MassProperties {
            rigid_mass: rm,
            mass_kg: m,
            cg_m: c,
            inertia_cg_kg_m2: inertia,
        }
    }
}

/// Checks of a component, returned as data.
#[derive(Debug, Clone, PartialEq)]
pub struct ComponentCheck {
    /// max |K − Kᵀ| / max |K| of the matrices as stored.
    pub k_asymmetry: f64,
    /// max |M − Mᵀ| / max |M|.
    pub m_asymmetry: f64,
    /// M is positive definite on the coordinates with mass (zero diagonal elsewhere).
    pub mass_definite_on_kept: bool,
    /// M is positive semidefinite (by Cholesky on the massive coordinates or, failing that,
    /// its eigenvalues ≥ −1e-10·max).
    pub mass_psd: bool,
    /// Massless directions of M that are not single coordinates (a point mass on an offset
    /// link leaves its node one massless rotation); condensed statically like massless DOFs.
    pub massless_directions: usize,
    /// Coordinates without mass (condensed statically before eigenproblems).
    pub massless: Vec<Coord>,
    /// `max_j ‖K r_j‖_∞ / (max|K| · ‖r_j‖_∞)` over the six rigid-body motions: rounding level
    /// (≈1e-15·n) for a free component, order one for a grounded one. `None` without geometry.
    pub rigid_body_residual: Option<f64>,
    /// Mass, centre of gravity and inertia; `None` without geometry.
    pub mass: Option<MassProperties>,
}

/// A structural component: `M q̈ + K q = f` on generalized coordinates q (undamped; damping is
/// modal, added at the export), and the recovery `u = T q` of every physical DOF.
///
/// Build it from finite elements ([`crate::Model::build`]), from matrices
/// ([`Component::from_matrices`]), or reduce one ([`crate::craig_bampton`]).
#[derive(Debug, Clone)]
pub struct Component {
    pub(crate) name: String,
    pub(crate) k: Mat<f64>,
    pub(crate) m: Mat<f64>,
    /// Viscous damping of the discrete dampers on the coordinates (N·s/m); `None` without any.
    pub(crate) c: Option<Mat<f64>>,
    pub(crate) coords: Vec<Coord>,
    pub(crate) nodes: BTreeMap<u64, [f64; 3]>,
    /// Physical DOFs that can be recovered.
    pub(crate) phys: Vec<Dof>,
    pub(crate) phys_index: HashMap<Dof, usize>,
    /// Sparse rows over the base coordinates.
    pub(crate) rows: Vec<Vec<(usize, f64)>>,
    pub(crate) status: Vec<DofStatus>,
    /// Base coordinates → coordinates (`None` = identity).
    pub(crate) basis: Option<Mat<f64>>,
    pub(crate) report: PrepReport,
}

/// Rigid-link dependent DOFs made coordinates (see [`Component::with_dependent_coords`]):
/// coordinate `pivots[k]` becomes `new_dofs[k]`, and `q = E q'` where E is the identity except
/// its pivot rows, `E[pivots[k], :] = w[k, :]`.
pub(crate) struct DependentSwap {
    /// The coordinates replaced.
    pub pivots: Vec<usize>,
    /// The dependent DOFs that replace them.
    pub new_dofs: Vec<Dof>,
    /// The pivot rows of E (p × n).
    pub w: Mat<f64>,
}

pub(crate) fn asymmetry(a: MatRef<'_, f64>) -> (f64, usize, usize) {
    let amax = linalg::max_abs(a);
    let mut worst = (0.0, 0, 0);
    if amax == 0.0 {
        return worst;
    }
    for j in 0..a.ncols() {
        for i in (j + 1)..a.nrows() {
            let d = (a[(i, j)] - a[(j, i)]).abs() / amax;
            if d > worst.0 {
                worst = (d, i, j);
            }
        }
    }
    worst
}

/// Checks that K is square and M has its size; returns that size. Shared by the dense and the
/// sparse component builders.
pub(crate) fn check_square_pair(
    (k_rows, k_cols): (usize, usize),
    (m_rows, m_cols): (usize, usize),
) -> Result<usize, CmsError> {
    let n = k_rows;
    if k_cols != n {
        return Err(CmsError::Dimension {
            name: "K",
            rows: k_rows,
            cols: k_cols,
            expected: "square".into(),
        });
    }
    if m_rows != n || m_cols != n {
        return Err(CmsError::Dimension {
            name: "M",
            rows: m_rows,
            cols: m_cols,
            expected: format!("{n}x{n} (the size of K)"),
        });
    }
    Ok(n)
}

/// Checks a DOF map of `n` rows (length, component 1–6, no repeats) and the node list (no
/// repeated id); returns the node coordinates by id.
pub(crate) fn check_dofs_and_nodes(
    n: usize,
    dofs: &[Dof],
    nodes: &[Node],
) -> Result<BTreeMap<u64, [f64; 3]>, CmsError> {
    if dofs.len() != n {
        return Err(CmsError::DofMap {
            reason: format!("{} entries for a {n}x{n} matrix", dofs.len()),
        });
    }
    let mut seen = HashMap::new();
    for (i, d) in dofs.iter().enumerate() {
        if !(1..=6).contains(&d.component) {
            return Err(CmsError::DofMap {
                reason: format!(
                    "row {}: component {} of grid {} is outside 1-6",
                    i + 1,
                    d.component,
                    d.grid
                ),
            });
        }
        if let Some(prev) = seen.insert(*d, i) {
            return Err(CmsError::DofMap {
                reason: format!("dof {d} appears on rows {} and {}", prev + 1, i + 1),
            });
        }
    }
    let mut geo = BTreeMap::new();
    for nd in nodes {
        if geo.insert(nd.id, nd.xyz_m).is_some() {
            return Err(CmsError::DuplicateNode { id: nd.id });
        }
    }
    Ok(geo)
}

/// Relative asymmetry above which given matrices are rejected rather than symmetrized.
pub(crate) const ASYMMETRY_TOL: f64 = 1e-6;

/// A DOF with `K_jj ≤ AUTOSPC_TOL·max K_kk` and `M_jj ≤ MASSLESS_TOL·max M_kk` has neither
/// stiffness nor mass.
pub(crate) const AUTOSPC_TOL: f64 = 1e-12;

impl Component {
    /// A component from assembled matrices, as NASTRAN users have them: K and M (n×n, N/m and kg
    /// in SI, mixed units for rotational DOFs), the DOF of each row (`grid`, component 1–6), and
    /// the node coordinates (empty if unknown: the rigid-body and mass checks are then `None`).
    ///
    /// The matrices are checked (shape, finiteness, symmetry to 1e-6 relative; the small
    /// asymmetry of printed files is removed by `(A + Aᵀ)/2` and reported); DOFs with neither
    /// stiffness nor mass are removed and reported ([`PrepReport`]).
    ///
    /// # Errors
    /// [`CmsError::Dimension`], [`CmsError::NonFinite`], [`CmsError::Asymmetric`],
    /// [`CmsError::DofMap`] (wrong length, component outside 1–6, a repeated DOF),
    /// [`CmsError::DuplicateNode`].
    ///
    /// ```
    /// use faer::mat;
    /// use rotorvib_cms::{Component, Dof};
    /// // pyyeti's three-mass chain on the x translations of grids 1..3, masses 1, 2, 3 kg.
    /// let k = mat![[1000.0, -1000.0, 0.0], [-1000.0, 2000.0, -1000.0], [0.0, -1000.0, 1000.0]];
    /// let m = mat![[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0]];
    /// let dofs = vec![Dof::new(1, 1), Dof::new(2, 1), Dof::new(3, 1)];
    /// let c = Component::from_matrices("chain", k, m, dofs, &[]).unwrap();
    /// assert_eq!(c.n_coords(), 3);
    /// ```
    pub fn from_matrices(
        name: &str,
        k: Mat<f64>,
        m: Mat<f64>,
        dofs: Vec<Dof>,
        nodes: &[Node],
    ) -> Result<Component, CmsError> {
        let n = check_square_pair((k.nrows(), k.ncols()), (m.nrows(), m.ncols()))?;
        let geo = check_dofs_and_nodes(n, &dofs, nodes)?;
        let rows: Vec<Vec<(usize, f64)>> = (0..n).map(|i| vec![(i, 1.0)]).collect();
        let status = vec![DofStatus::Kept; n];
        Component::prepare(
            name,
            k,
            m,
            None,
            dofs.clone(),
            dofs,
            rows,
            status,
            geo,
            Vec::new(),
            Vec::new(),
        )
    }

    /// Shared tail of every builder: checks, symmetrizes, removes DOFs with neither stiffness
    /// nor mass. `coords_dofs[j]` labels column j of k; `rows[p]` expresses physical DOF
    /// `phys[p]` in terms of the columns of k.
    pub(crate) fn prepare(
        name: &str,
        mut k: Mat<f64>,
        mut m: Mat<f64>,
        c: Option<Mat<f64>>,
        coords_dofs: Vec<Dof>,
        phys: Vec<Dof>,
        rows: Vec<Vec<(usize, f64)>>,
        mut status: Vec<DofStatus>,
        nodes: BTreeMap<u64, [f64; 3]>,
        fixed: Vec<Dof>,
        dependent: Vec<Dof>,
    ) -> Result<Component, CmsError> {
        for (nm, a) in [("K", &k), ("M", &m)] {
            for j in 0..a.ncols() {
                for i in 0..a.nrows() {
                    if !a[(i, j)].is_finite() {
                        return Err(CmsError::NonFinite {
                            name: nm,
                            row: i + 1,
                            col: j + 1,
                        });
                    }
                }
            }
        }
        let (ka, ki, kj) = asymmetry(k.as_ref());
        if ka > ASYMMETRY_TOL {
            return Err(CmsError::Asymmetric {
                name: "K",
                row: ki + 1,
                col: kj + 1,
                rel_diff: ka,
            });
        }
        let (ma, mi, mj) = asymmetry(m.as_ref());
        if ma > ASYMMETRY_TOL {
            return Err(CmsError::Asymmetric {
                name: "M",
                row: mi + 1,
                col: mj + 1,
                rel_diff: ma,
            });
        }
        linalg::symmetrize(&mut k);
        linalg::symmetrize(&mut m);
        let n = k.nrows();
        let kmax = (0..n).map(|j| k[(j, j)].abs()).fold(0.0, f64::max);
        let mmax = (0..n).map(|j| m[(j, j)].abs()).fold(0.0, f64::max);
        let no_k = |j: usize| k[(j, j)].abs() <= AUTOSPC_TOL * kmax;
        let no_m = |j: usize| m[(j, j)].abs() <= linalg::MASSLESS_TOL * mmax;
        let keep: Vec<usize> = (0..n).filter(|&j| !(no_k(j) && no_m(j))).collect();
        let removed_idx: Vec<usize> = (0..n).filter(|&j| no_k(j) && no_m(j)).collect();
        let mut new_index = vec![usize::MAX; n];
        for (r, &j) in keep.iter().enumerate() {
            new_index[j] = r;
        }
        let removed: Vec<Dof> = removed_idx.iter().map(|&j| coords_dofs[j]).collect();
        // A damper on a DOF with neither stiffness nor mass would make it a first-order
        // coordinate, which the modal model cannot carry: say so rather than drop the damper.
        let c = match c {
            Some(mut c) => {
                linalg::symmetrize(&mut c);
                if let Some(&j) = removed_idx.iter().find(|&&j| c[(j, j)] != 0.0) {
                    return Err(CmsError::Component {
                        name: name.to_string(),
                        reason: format!(
                            "dof {} carries damping but neither stiffness nor mass; give it a stiffness or a mass",
                            coords_dofs[j]
                        ),
                    });
                }
                Some(linalg::sub(c.as_ref(), &keep, &keep))
            }
            None => None,
        };
        let kk = linalg::sub(k.as_ref(), &keep, &keep);
        let mk = linalg::sub(m.as_ref(), &keep, &keep);
        let coords_kept: Vec<Dof> = keep.iter().map(|&j| coords_dofs[j]).collect();
        // A physical DOF whose expansion touches a removed coordinate has an undefined motion.
        let mut new_rows = Vec::with_capacity(rows.len());
        for (p, row) in rows.into_iter().enumerate() {
            let mut nr = Vec::with_capacity(row.len());
            for (j, c) in row {
                if new_index[j] == usize::MAX {
                    if c != 0.0 {
                        status[p] = DofStatus::Removed;
                    }
                } else {
                    nr.push((new_index[j], c));
                }
            }
            if status[p] == DofStatus::Removed {
                nr.clear();
            }
            new_rows.push(nr);
        }
        let phys_index = phys.iter().enumerate().map(|(i, d)| (*d, i)).collect();
        let massless: Vec<Dof> = linalg::massless_indices(mk.as_ref())
            .into_iter()
            .map(|j| coords_kept[j])
            .collect();
        Ok(Component {
            name: name.to_string(),
            k: kk,
            m: mk,
            c,
            coords: coords_kept.into_iter().map(Coord::Physical).collect(),
            nodes,
            phys,
            phys_index,
            rows: new_rows,
            status,
            basis: None,
            report: PrepReport {
                removed,
                massless,
                fixed,
                dependent,
                k_asymmetry: ka,
                m_asymmetry: ma,
            },
        })
    }
}

impl Component {
    /// The component's name (used in messages and channel names).
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Stiffness on the coordinates (n×n).
    pub fn k(&self) -> &Mat<f64> {
        &self.k
    }
    /// Mass on the coordinates (n×n).
    pub fn m(&self) -> &Mat<f64> {
        &self.m
    }
    /// Viscous damping of the discrete dampers on the coordinates (n×n, N·s/m, N·m·s/rad);
    /// `None` when the component has none (its damping is then modal, added at the export).
    pub fn c(&self) -> Option<&Mat<f64>> {
        self.c.as_ref()
    }
    /// The generalized coordinates, in matrix order.
    pub fn coords(&self) -> &[Coord] {
        &self.coords
    }
    /// Number of coordinates.
    pub fn n_coords(&self) -> usize {
        self.coords.len()
    }
    /// What preparation found (removed, massless, fixed, dependent DOFs; asymmetry).
    pub fn report(&self) -> &PrepReport {
        &self.report
    }
    /// Position of node `grid`, m, if the geometry is known.
    pub fn node_xyz(&self, grid: u64) -> Option<[f64; 3]> {
        self.nodes.get(&grid).copied()
    }
    /// Every node with known coordinates.
    pub fn nodes(&self) -> Vec<Node> {
        self.nodes
            .iter()
            .map(|(&id, &xyz_m)| Node { id, xyz_m })
            .collect()
    }
    /// The physical DOFs that can be recovered, with their status.
    pub fn physical_dofs(&self) -> Vec<(Dof, DofStatus)> {
        self.phys
            .iter()
            .zip(&self.status)
            .map(|(d, s)| (*d, *s))
            .collect()
    }

    /// Index of a physical coordinate.
    pub fn coord_index(&self, dof: Dof) -> Option<usize> {
        self.coords.iter().position(|c| *c == Coord::Physical(dof))
    }

    pub(crate) fn labels(&self) -> Vec<String> {
        self.coords.iter().map(|c| c.to_string()).collect()
    }

    /// The same component with the rigid-link dependent DOFs among `dofs` made coordinates,
    /// each in place of one coordinate it depends on, so that they can be boundary DOFs.
    ///
    /// A dependent DOF is `u_d = r_d · q` (its recovery row). For dependent DOFs `d_k` with rows
    /// `R` (p × n), pivots `p_k` are chosen among the coordinates that are not themselves in
    /// `dofs` (Gaussian elimination with the largest entry), and the new coordinates are
    /// `q'_{p_k} = r_k · q`, the others unchanged: `q' = P q`. Then `q = E q'` with `E = P⁻¹`,
    /// which differs from the identity only in the pivot rows (`E_piv = R_pp⁻¹ [I on piv,
    /// −R_pn on the rest]`), and `K' = Eᵀ K E`, `M' = Eᵀ M E`, `C' = Eᵀ C E` cost `O(n² p)`.
    /// The recovery of every physical DOF is unchanged (`basis' = basis · E`), and the
    /// dependent DOF's own row becomes the unit row of its coordinate.
    ///
    /// # Errors
    /// [`CmsError::UnknownDof`] when a dependent DOF depends only on DOFs already in `dofs`
    /// (its motion is fixed by them, so it cannot be an independent boundary DOF).
    pub(crate) fn with_dependent_coords(&self, dofs: &[Dof]) -> Result<Component, CmsError> {
        let Some(DependentSwap {
            pivots,
            new_dofs,
            w,
        }) = self.dependent_swap(dofs)?
        else {
            return Ok(self.clone());
        };
        let n = self.coords.len();
        let np = pivots.len();
        // S = E − I: nonzero only in the pivot rows, S[piv_k, :] = W[k, :] − e_{piv_k}.
        let s_rows = Mat::from_fn(np, n, |k, j| {
            w[(k, j)] - if j == pivots[k] { 1.0 } else { 0.0 }
        });
        let congruence = |a: &Mat<f64>| -> Mat<f64> {
            // A E = A + A[:, piv] S_rows; Eᵀ (A E) = A E + S_rowsᵀ (A E)[piv, :].
            let a_piv = Mat::from_fn(n, np, |i, k| a[(i, pivots[k])]);
            let ae = a + &a_piv * &s_rows;
            let ae_piv = Mat::from_fn(np, n, |k, j| ae[(pivots[k], j)]);
            let mut out = &ae + s_rows.transpose() * &ae_piv;
            linalg::symmetrize(&mut out);
            out
        };
        let e_full = {
            let mut e = Mat::<f64>::identity(n, n);
            for (k, &pk) in pivots.iter().enumerate() {
                for j in 0..n {
                    e[(pk, j)] = w[(k, j)];
                }
            }
            e
        };
        let mut out = self.clone();
        out.k = congruence(&self.k);
        out.m = congruence(&self.m);
        out.c = self.c.as_ref().map(congruence);
        for (k, &pk) in pivots.iter().enumerate() {
            out.coords[pk] = Coord::Physical(new_dofs[k]);
        }
        out.basis = Some(match &self.basis {
            None => e_full,
            Some(b) => b * &e_full,
        });
        Ok(out)
    }

    /// The coordinate change of [`Component::with_dependent_coords`] (shared by the dense and
    /// the sparse reduction, so both choose the same pivots): the pivot coordinates, the
    /// dependent DOFs that replace them, and the pivot rows `W` of `E` (p × n); `None` when no
    /// DOF of `dofs` is a dependent DOF that is not yet a coordinate.
    ///
    /// # Errors
    /// As [`Component::with_dependent_coords`].
    pub(crate) fn dependent_swap(&self, dofs: &[Dof]) -> Result<Option<DependentSwap>, CmsError> {
        let n = self.coords.len();
        let mut taken: Vec<bool> = self
            .coords
            .iter()
            .map(|c| {
                matches!(c, Coord::Physical(d) if dofs.contains(d))
                    || !matches!(c, Coord::Physical(_))
            })
            .collect();
        let mut pivots: Vec<usize> = Vec::new();
        let mut elim: Vec<Vec<f64>> = Vec::new();
        let mut orig: Vec<Vec<f64>> = Vec::new();
        let mut new_dofs: Vec<Dof> = Vec::new();
        for &d in dofs {
            let Some(&p) = self.phys_index.get(&d) else {
                continue;
            };
            if self.status[p] != DofStatus::Dependent || self.coord_index(d).is_some() {
                continue;
            }
            if new_dofs.contains(&d) {
                continue;
            }
            let r0 = self.recovery_row(d)?;
            let scale = r0.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let mut r = r0.clone();
            for (k, &pk) in pivots.iter().enumerate() {
                let f = r[pk] / elim[k][pk];
                if f != 0.0 {
                    for j in 0..n {
                        r[j] -= f * elim[k][j];
                    }
                }
            }
            let best = (0..n)
                .filter(|&j| !taken[j])
                .max_by(|&a, &b| r[a].abs().total_cmp(&r[b].abs()));
            let Some(j) = best.filter(|&j| r[j].abs() > 1e-10 * scale) else {
                return Err(CmsError::UnknownDof {
                    component: self.name.clone(),
                    dof: d,
                    reason: "dependent on a rigid link whose independent DOFs are already boundary DOFs (or fix it through other dependent boundary DOFs), so it cannot be a boundary DOF of its own".into(),
                });
            };
            taken[j] = true;
            pivots.push(j);
            elim.push(r);
            orig.push(r0);
            new_dofs.push(d);
        }
        let np = pivots.len();
        if np == 0 {
            return Ok(None);
        }
        // W = rows of E at the pivots: W[:, piv] = R_pp⁻¹, W[:, rest] = −R_pp⁻¹ R_pn.
        let mut is_piv = vec![usize::MAX; n];
        for (k, &j) in pivots.iter().enumerate() {
            is_piv[j] = k;
        }
        let rpp = Mat::from_fn(np, np, |a, b| orig[a][pivots[b]]);
        let rhs = Mat::from_fn(np, n, |a, j| {
            if is_piv[j] != usize::MAX {
                if is_piv[j] == a { 1.0 } else { 0.0 }
            } else {
                -orig[a][j]
            }
        });
        let w = faer::linalg::solvers::Solve::solve(&rpp.partial_piv_lu(), &rhs);
        Ok(Some(DependentSwap {
            pivots,
            new_dofs,
            w,
        }))
    }

    /// The recovery row `r` of a physical DOF: `u_dof = r · q` over the coordinates.
    ///
    /// # Errors
    /// [`CmsError::UnknownDof`] if the DOF is not in the component or was removed
    /// (neither stiffness nor mass).
    pub fn recovery_row(&self, dof: Dof) -> Result<Vec<f64>, CmsError> {
        let unknown = |reason: &str| CmsError::UnknownDof {
            component: self.name.clone(),
            dof,
            reason: reason.into(),
        };
        let &p = self
            .phys_index
            .get(&dof)
            .ok_or_else(|| unknown("not in the model"))?;
        if self.status[p] == DofStatus::Removed {
            return Err(unknown(
                "removed: it has neither stiffness nor mass, so its motion is undefined",
            ));
        }
        let n = self.coords.len();
        let mut r = vec![0.0; n];
        match &self.basis {
            None => {
                for &(j, c) in &self.rows[p] {
                    r[j] += c;
                }
            }
            Some(t) => {
                for &(j, c) in &self.rows[p] {
                    for q in 0..n {
                        r[q] += c * t[(j, q)];
                    }
                }
            }
        }
        Ok(r)
    }

    /// The six rigid-body motions on the coordinates (n×6; columns tx, ty, tz, rx, ry, rz
    /// about `ref_m`): physical DOFs from the node geometry, modal and residual coordinates 0
    /// (a Craig–Bampton model moves rigidly through its constraint modes alone).
    /// `None` if a physical coordinate's node has no coordinates.
    pub fn rigid_body_vectors(&self, ref_m: [f64; 3]) -> Option<Mat<f64>> {
        let n = self.coords.len();
        let mut r = Mat::zeros(n, 6);
        for (i, c) in self.coords.iter().enumerate() {
            if let Coord::Physical(d) = c {
                let x = self.nodes.get(&d.grid)?;
                let row = rigid_row(d.component, *x, ref_m);
                for j in 0..6 {
                    r[(i, j)] = row[j];
                }
            }
        }
        Some(r)
    }

    /// Mass, centre of gravity and inertia from `Rᵀ M R` (R about the origin); `None` without
    /// geometry.
    pub fn mass_properties(&self) -> Option<MassProperties> {
        let r = self.rigid_body_vectors([0.0; 3])?;
        Some(mass_properties_of(self.m.as_ref(), r.as_ref()))
    }

    /// Symmetry, definiteness of M on the massive coordinates, rigid-body invariance
    /// (`K R = 0` for a free component), mass, centre of gravity and inertia.
    ///
    /// ```
    /// use rotorvib_cms::{Beam, Model, Node};
    /// let mut model = Model::default();
    /// model.nodes = vec![Node::new(1, [0.0; 3]), Node::new(2, [1.0, 0.0, 0.0])];
    /// model.beams.push(Beam::new(1, 1, 2, 70e9, 26e9, 2700.0, 1e-4, 1e-9, 1e-9, 2e-9, [0.0, 1.0, 0.0]));
    /// let c = model.build("bar").unwrap();
    /// let chk = c.check();
    /// assert!(chk.rigid_body_residual.unwrap() < 1e-12);
    /// assert!((chk.mass.unwrap().mass_kg - 0.27).abs() < 1e-12);
    /// ```
    pub fn check(&self) -> ComponentCheck {
        let (ka, _, _) = asymmetry(self.k.as_ref());
        let (ma, _, _) = asymmetry(self.m.as_ref());
        let massless_idx = linalg::massless_indices(self.m.as_ref());
        let mut is_massless = vec![false; self.coords.len()];
        for &j in &massless_idx {
            is_massless[j] = true;
        }
        let massive: Vec<usize> = (0..self.coords.len())
            .filter(|&j| !is_massless[j])
            .collect();
        let mm = linalg::sub(self.m.as_ref(), &massive, &massive);
        let mass_definite_on_kept = Chol::new(mm.as_ref()).is_ok();
        let (mass_psd, massless_directions) = psd_info(mm.as_ref(), mass_definite_on_kept);
        let r = self.rigid_body_vectors([0.0; 3]);
        let rigid_body_residual = r
            .as_ref()
            .map(|r| rigid_residual(self.k.as_ref(), r.as_ref()));
        let mass = r
            .as_ref()
            .map(|r| mass_properties_of(self.m.as_ref(), r.as_ref()));
        ComponentCheck {
            k_asymmetry: ka,
            m_asymmetry: ma,
            mass_definite_on_kept,
            mass_psd,
            massless_directions,
            massless: massless_idx.iter().map(|&j| self.coords[j]).collect(),
            rigid_body_residual,
            mass,
        }
    }
}

/// `(positive semidefinite, number of zero eigenvalues)` of the massive block.
pub(crate) fn psd_info(mm: MatRef<'_, f64>, definite: bool) -> (bool, usize) {
    if definite {
        return (true, 0);
    }
    match mm.self_adjoint_eigenvalues(faer::Side::Lower) {
        Ok(ev) => {
            let smax = ev.iter().map(|v| v.abs()).fold(0.0, f64::max);
            let psd = ev.iter().all(|&v| v >= -1e-10 * smax);
            let zero = ev
                .iter()
                .filter(|&&v| v.abs() <= linalg::MASSLESS_TOL * smax)
                .count();
            (psd, zero)
        }
        Err(_) => (false, 0),
    }
}

/// `max_j ‖K r_j‖_∞ / (max|K| · ‖r_j‖_∞)`.
pub(crate) fn rigid_residual(k: MatRef<'_, f64>, r: MatRef<'_, f64>) -> f64 {
    let kr = k * r;
    let kmax = linalg::max_abs(k);
    let mut worst = 0.0f64;
    for j in 0..r.ncols() {
        let rn = (0..r.nrows()).map(|i| r[(i, j)].abs()).fold(0.0, f64::max);
        if rn == 0.0 || kmax == 0.0 {
            continue;
        }
        let v = (0..kr.nrows())
            .map(|i| kr[(i, j)].abs())
            .fold(0.0, f64::max);
        worst = worst.max(v / (kmax * rn));
    }
    worst
}

pub(crate) fn mass_properties_of(m: MatRef<'_, f64>, r: MatRef<'_, f64>) -> MassProperties {
    let rm = r.transpose() * m * r;
    let mut a = [[0.0; 6]; 6];
    for i in 0..6 {
        for j in 0..6 {
            a[i][j] = 0.5 * (rm[(i, j)] + rm[(j, i)]);
        }
    }
    MassProperties::from_rigid_mass(a)
}
