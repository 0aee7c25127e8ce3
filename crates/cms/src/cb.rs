//! Craig–Bampton reduction with residual vectors, and its checks.

use crate::component::{mass_properties_of, rigid_residual};
use crate::linalg::{self, Chol, gen_eig, sub};
use crate::{CmsError, Component, Coord, Dof, MassProperties, Node, PrepReport};
use faer::{Mat, Side};
use std::f64::consts::PI;

/// Which fixed-interface modes to keep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ModeSelection {
    /// The lowest `n` modes (0 gives a Guyan reduction).
    Count(usize),
    /// Every mode up to this frequency, Hz (for instance 2 × N_b/rev).
    CutoffHz(f64),
}

/// Craig–Bampton configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct CbConfig {
    /// Boundary (interface) DOFs, physical coordinates of the component, in the order the
    /// reduced model lists them ([`crate::parse_boundary`] reads NASTRAN notation).
    pub boundary: Vec<Dof>,
    /// Fixed-interface modes kept.
    pub modes: ModeSelection,
    /// Physical DOFs (device terminals, load points) that get a residual vector (static
    /// correction). DOFs on the boundary are exact already and are skipped (reported).
    pub residual_dofs: Vec<Dof>,
    /// Threshold for the rigid-body modes of the reduced model's free-free check, Hz.
    pub rigid_threshold_hz: f64,
}

/// One row of the effective modal mass table.
#[derive(Debug, Clone, PartialEq)]
pub struct EffectiveMassRow {
    /// Coordinate of the reduced model (a kept mode or a residual vector).
    pub coord: Coord,
    /// Its (pseudo-)frequency, Hz.
    pub freq_hz: f64,
    /// Effective mass `L_qj²`, `L = M̂_qb R_b`, for the six rigid-body directions tx…rz about
    /// the reference point (kg, kg·m²).
    pub effective_mass: [f64; 6],
    /// Effective mass as a fraction of the rigid-body mass in each direction.
    pub fraction: [f64; 6],
    /// Cumulative fraction down the table.
    pub cumulative_fraction: [f64; 6],
}

/// Checks in the spirit of pyyeti's `cbcheck`, returned as data.
#[derive(Debug, Clone, PartialEq)]
pub struct CbCheck {
    /// Reference point of the rigid-body motions (the centroid of the boundary nodes), m.
    pub ref_point_m: Option<[f64; 3]>,
    /// Rigid-body mass properties of the full component.
    pub full_mass: Option<MassProperties>,
    /// Rigid-body mass properties of the reduced model (`R̂ = [R_b; 0]`).
    pub reduced_mass: Option<MassProperties>,
    /// `max |R̂ᵀM̂R̂ − RᵀMR| / max |RᵀMR|` (rounding level for a free component; a grounded
    /// component does not move rigidly through its boundary and differs).
    pub rigid_mass_rel_error: Option<f64>,
    /// `K̂ R̂ = 0` residual of the reduced model.
    pub reduced_rigid_body_residual: Option<f64>,
    /// The effective modal mass table (kept modes, then residual vectors).
    pub effective_mass: Vec<EffectiveMassRow>,
    /// Fixed-base (fixed-interface) frequencies of the kept modes, Hz.
    pub fixed_base_freq_hz: Vec<f64>,
    /// Free-free frequencies of the reduced model, Hz (rigid-body modes first).
    pub reduced_free_freq_hz: Vec<f64>,
    /// Number of reduced free-free modes below the rigid-body threshold.
    pub reduced_rigid_modes: usize,
    /// Non-fatal notes (residual DOFs skipped on the boundary or already spanned).
    pub notes: Vec<String>,
}

/// The result of a Craig–Bampton reduction.
#[derive(Debug, Clone)]
pub struct CbResult {
    /// The reduced component: coordinates `[u_b, q, r]` (boundary DOFs in the order given,
    /// kept modes, residual vectors), `K̂`, `M̂`, and recovery of every physical DOF.
    pub reduced: Component,
    /// The transformation `u = T [u_b; q; r]` from the reduced coordinates to the coordinates
    /// of the component that was reduced (n × n_red).
    pub transformation: Mat<f64>,
    /// Coordinates of the component that was reduced (the rows of `transformation`).
    pub full_coords: Vec<Coord>,
    /// Every fixed-interface frequency of the interior, Hz, ascending (kept or not).
    pub fixed_interface_freq_hz: Vec<f64>,
    /// Number of fixed-interface modes kept.
    pub n_modes: usize,
    /// Pseudo-frequencies of the residual vectors, Hz.
    pub residual_freq_hz: Vec<f64>,
    /// The checks.
    pub check: CbCheck,
}

/// Craig–Bampton reduction of a component to its boundary DOFs plus fixed-interface modes
/// (and residual vectors).
///
/// With boundary b and interior i, `u_i = Ψ u_b + Φ_k q + X_r r`:
/// * constraint modes `Ψ = −K_ii⁻¹ K_ib`;
/// * fixed-interface modes `K_ii Φ = M_ii Φ Λ` (Cholesky of M_ii, symmetric eigensolver;
///   massless interior DOFs condensed statically), the lowest by count or cutoff;
/// * residual vectors: `x = K_ii⁻¹ g_i` for a unit load g at each chosen DOF, made
///   M-orthogonal to the kept modes (which also makes them K-orthogonal), then orthonormalised
///   and diagonalised among themselves by a small eigenproblem, so the static response to
///   those loads is exact whatever the truncation.
///
/// Reduced blocks are written exactly: `K̂_bb = K_bb + K_bi Ψ`, `K̂_bq = 0`,
/// `K̂_qq = diag(ω²)`, `M̂_qq = I`, `M̂_qb = Φᵀ(M_ib + M_ii Ψ)`,
/// `M̂_bb = M_bb + M_bi Ψ + Ψᵀ M_ib + Ψᵀ M_ii Ψ`.
///
/// # Errors
/// [`CmsError::UnknownDof`] for a boundary or residual DOF that is not in the component (or
/// is interior to an earlier reduction); [`CmsError::Singular`] naming the unrestrained
/// motion when K_ii is singular (the boundary does not hold the interior);
/// [`CmsError::TooManyModes`]; [`CmsError::MassNotDefinite`]; [`CmsError::BadValue`] for a
/// bad cutoff; [`CmsError::Eigen`].
///
/// ```
/// use faer::mat;
/// use rotorvib_cms::{craig_bampton, CbConfig, Component, Dof, ModeSelection};
/// // The three-mass chain, boundary at mass 1, one mode kept.
/// let k = mat![[1000.0, -1000.0, 0.0], [-1000.0, 2000.0, -1000.0], [0.0, -1000.0, 1000.0]];
/// let m = mat![[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0]];
/// let dofs = vec![Dof::new(1, 1), Dof::new(2, 1), Dof::new(3, 1)];
/// let c = Component::from_matrices("chain", k, m, dofs, &[]).unwrap();
/// let cfg = CbConfig { boundary: vec![Dof::new(1, 1)], modes: ModeSelection::Count(1),
///                      residual_dofs: vec![], rigid_threshold_hz: 1e-3 };
/// let cb = craig_bampton(&c, &cfg).unwrap();
/// assert_eq!(cb.reduced.n_coords(), 2);
/// assert_eq!(cb.reduced.k()[(0, 1)], 0.0); // K_bq = 0 exactly
/// assert_eq!(cb.reduced.m()[(1, 1)], 1.0); // M_qq = I exactly
/// ```
pub fn craig_bampton(component: &Component, cfg: &CbConfig) -> Result<CbResult, CmsError> {
    // Rigid-link dependent boundary DOFs become coordinates in place of independent ones.
    let swapped;
    let component = if cfg.boundary.iter().any(|d| is_dependent(component, *d)) {
        swapped = component.with_dependent_coords(&cfg.boundary)?;
        &swapped
    } else {
        component
    };
    let name = component.name().to_string();
    let (b, i) = split_boundary(component, &cfg.boundary)?;
    let k = component.k().as_ref();
    let m = component.m().as_ref();
    let kii = sub(k, &i, &i);
    let kib = sub(k, &i, &b);
    let mii = sub(m, &i, &i);
    let mib = sub(m, &i, &b);
    let labels = component.labels();
    let ilabels: Vec<String> = i.iter().map(|&j| labels[j].clone()).collect();
    // Reference point: centroid of the boundary nodes (geometry permitting).
    let ref_point = boundary_centroid(component, &b);
    let chol = Chol::new(kii.as_ref()).map_err(|_| {
        let r_full = ref_point.and_then(|p| component.rigid_body_vectors(p));
        let ri = r_full
            .as_ref()
            .map(|r| sub(r.as_ref(), &i, &[0, 1, 2, 3, 4, 5]));
        let motion = linalg::describe_null_space(
            kii.as_ref(),
            &ilabels,
            ri.as_ref()
                .map(|r| (r.as_ref(), ref_point.unwrap_or([0.0; 3]))),
        );
        CmsError::Singular {
            component: name.clone(),
            context: "interior stiffness K_ii".into(),
            motion: format!("the boundary does not hold the interior: {motion}"),
        }
    })?;
    let psi = -chol.solve(kib.as_ref());
    let eig = gen_eig(kii.as_ref(), mii.as_ref(), &name, &ilabels)?;
    let available = eig.lambda.len();
    let all_freq: Vec<f64> = eig
        .lambda
        .iter()
        .map(|&l| l.max(0.0).sqrt() / (2.0 * PI))
        .collect();
    let nk = match cfg.modes {
        ModeSelection::Count(c) => {
            if c > available {
                return Err(CmsError::TooManyModes {
                    component: name,
                    requested: c,
                    available,
                });
            }
            c
        }
        ModeSelection::CutoffHz(f) => {
            if !(f.is_finite() && f >= 0.0) {
                return Err(CmsError::BadValue {
                    what: format!("craig-bampton of `{name}`"),
                    reason: format!("cutoff must be a non-negative frequency in Hz, got {f}"),
                });
            }
            all_freq.iter().filter(|&&x| x <= f).count()
        }
    };
    let phik = eig.phi.subcols(0, nk).to_owned();
    let lam_k: Vec<f64> = eig.lambda[..nk].to_vec();

    // Residual vectors.
    let (loads, mut notes) = residual_loads(component, cfg, &i)?;
    let (xr, lam_r) = residual_vectors(
        &name,
        loads,
        &|x| chol.solve(x),
        &|x| &kii * x,
        &|x| &mii * x,
        phik.as_ref(),
        &mut notes,
    )?;
    let phiq = join_cols(phik.as_ref(), xr.as_ref());
    let mut lam = lam_k;
    lam.extend_from_slice(&lam_r);
    // Reduced blocks.
    let kbb = sub(k, &b, &b);
    let kbi = sub(k, &b, &i);
    let mbb = sub(m, &b, &b);
    let mbi = sub(m, &b, &i);
    let mut kbb_hat = &kbb + &kbi * &psi;
    linalg::symmetrize(&mut kbb_hat);
    let mii_psi = &mii * &psi;
    let mut mbb_hat = &mbb + &mbi * &psi + psi.transpose() * &mib + psi.transpose() * &mii_psi;
    linalg::symmetrize(&mut mbb_hat);
    let mqb = phiq.transpose() * (&mib + &mii_psi);
    let p = boundary_centroid(component, &b).unwrap_or([0.0; 3]);
    let full_mass = component.rigid_body_vectors(p).map(|rf| {
        (
            mass_properties_of(m, rf.as_ref()),
            component.mass_properties(),
        )
    });
    let parts = ReducedParts {
        b,
        i,
        psi,
        phiq,
        lam,
        n_modes: nk,
        kbb_hat,
        mbb_hat,
        mqb,
        fixed_interface_freq_hz: all_freq,
        notes,
    };
    let scale = (
        max_abs(component.k().as_ref()),
        max_abs(component.m().as_ref()),
    );
    let c_mul = component
        .c
        .as_ref()
        .map(|c| move |x: faer::MatRef<'_, f64>| c * x);
    finish_reduction(
        component,
        cfg,
        parts,
        full_mass,
        scale,
        c_mul.as_ref().map(|f| f as &DampingProduct<'_>),
    )
}

/// Applies a component's damping matrix C to a block of columns (dense or sparse C).
pub(crate) type DampingProduct<'a> = dyn Fn(faer::MatRef<'_, f64>) -> Mat<f64> + 'a;

/// The pieces of a Craig–Bampton reduction, however they were computed (dense or sparse).
pub(crate) struct ReducedParts {
    /// Boundary coordinate indices, in the order of the reduced model.
    pub b: Vec<usize>,
    /// Interior coordinate indices.
    pub i: Vec<usize>,
    /// Constraint modes `Ψ = −K_ii⁻¹K_ib` (n_i × n_b).
    pub psi: Mat<f64>,
    /// `[Φ_k, X_r]`: kept modes then residual vectors, M_ii-orthonormal (n_i × n_q).
    pub phiq: Mat<f64>,
    /// Their (pseudo-)eigenvalues, rad²/s².
    pub lam: Vec<f64>,
    /// Number of kept fixed-interface modes (the first columns of `phiq`).
    pub n_modes: usize,
    /// `K_bb + K_bi Ψ`.
    pub kbb_hat: Mat<f64>,
    /// `M_bb + M_bi Ψ + Ψᵀ M_ib + Ψᵀ M_ii Ψ`.
    pub mbb_hat: Mat<f64>,
    /// `[Φ_k, X_r]ᵀ (M_ib + M_ii Ψ)`.
    pub mqb: Mat<f64>,
    /// Fixed-interface frequencies computed, Hz (every one for the dense path).
    pub fixed_interface_freq_hz: Vec<f64>,
    /// Notes so far.
    pub notes: Vec<String>,
}

/// Boundary and interior coordinate indices of `component` for a boundary DOF list.
pub(crate) fn split_boundary(
    component: &Component,
    boundary: &[Dof],
) -> Result<(Vec<usize>, Vec<usize>), CmsError> {
    let n = component.n_coords();
    let index: std::collections::HashMap<Coord, usize> = component
        .coords()
        .iter()
        .enumerate()
        .map(|(j, c)| (*c, j))
        .collect();
    let mut is_b = vec![false; n];
    let mut b = Vec::with_capacity(boundary.len());
    for &d in boundary {
        let j = index
            .get(&Coord::Physical(d))
            .copied()
            .ok_or_else(|| CmsError::UnknownDof {
                component: component.name().to_string(),
                dof: d,
                reason: reason_not_coord(component, d),
            })?;
        if !is_b[j] {
            is_b[j] = true;
            b.push(j);
        }
    }
    let i: Vec<usize> = (0..n).filter(|&j| !is_b[j]).collect();
    Ok((b, i))
}

/// The interior loads `g_i` of the residual DOFs (columns), and notes on the DOFs skipped.
pub(crate) fn residual_loads(
    component: &Component,
    cfg: &CbConfig,
    i: &[usize],
) -> Result<(Mat<f64>, Vec<String>), CmsError> {
    let mut notes = Vec::new();
    let mut loads: Vec<Vec<f64>> = Vec::new();
    for &d in &cfg.residual_dofs {
        let row = component.recovery_row(d)?;
        let gi: Vec<f64> = i.iter().map(|&j| row[j]).collect();
        if gi.iter().all(|v| *v == 0.0) {
            notes.push(format!(
                "residual dof {d}: on the boundary, already exact through the constraint modes"
            ));
            continue;
        }
        loads.push(gi);
    }
    let g = Mat::from_fn(i.len(), loads.len(), |a, c| loads[c][a]);
    Ok((g, notes))
}

/// Residual vectors for the interior loads `g` (columns): `x = K_ii⁻¹ g`, M-orthogonalised
/// against the kept modes `phik` (which also makes them K-orthogonal), directions already
/// spanned dropped (remaining static flexibility `xᵀKx` below 1e-12 of the largest `gᵀK⁻¹g`),
/// then M-orthonormalised and diagonalised among themselves by a small eigenproblem. Returns
/// the vectors and their pseudo-eigenvalues; `solve`, `kmul`, `mmul` apply `K_ii⁻¹`, `K_ii`,
/// `M_ii` to a block of columns.
pub(crate) fn residual_vectors(
    name: &str,
    g: Mat<f64>,
    solve: &dyn Fn(faer::MatRef<'_, f64>) -> Mat<f64>,
    kmul: &dyn Fn(faer::MatRef<'_, f64>) -> Mat<f64>,
    mmul: &dyn Fn(faer::MatRef<'_, f64>) -> Mat<f64>,
    phik: faer::MatRef<'_, f64>,
    notes: &mut Vec<String>,
) -> Result<(Mat<f64>, Vec<f64>), CmsError> {
    let ni = g.nrows();
    let nr0 = g.ncols();
    if nr0 == 0 {
        return Ok((Mat::zeros(ni, 0), Vec::new()));
    }
    let eig_err = || CmsError::Eigen {
        component: name.to_string(),
    };
    let x_pre = solve(g.as_ref());
    // Static flexibility g_cᵀ K_ii⁻¹ g_c of each load, the scale for "already spanned".
    let flex = (0..nr0)
        .map(|c| (0..ni).map(|a| g[(a, c)] * x_pre[(a, c)]).sum::<f64>())
        .fold(0.0, f64::max);
    // M-orthogonalise against the kept modes.
    let x = &x_pre - phik * (phik.transpose() * mmul(x_pre.as_ref()));
    // Directions whose remaining static flexibility xᵀ K x is below 1e-12 of the full one
    // are already spanned by the kept modes (or by the other vectors): drop them.
    let mut kx = x.transpose() * kmul(x.as_ref());
    linalg::symmetrize(&mut kx);
    let ek = kx.self_adjoint_eigen(Side::Lower).map_err(|_| eig_err())?;
    let kept_k: Vec<usize> = (0..nr0).filter(|&a| ek.S()[a] > 1e-12 * flex).collect();
    let z = &x * Mat::from_fn(nr0, kept_k.len(), |a, c| ek.U()[(a, kept_k[c])]);
    // M-orthonormalise what is left.
    let mut mz = z.transpose() * mmul(z.as_ref());
    linalg::symmetrize(&mut mz);
    let em = mz.self_adjoint_eigen(Side::Lower).map_err(|_| eig_err())?;
    let nz = kept_k.len();
    let smax = (0..nz).map(|a| em.S()[a]).fold(0.0, f64::max);
    let keep: Vec<usize> = (0..nz)
        .filter(|&a| em.S()[a] > 1e-14 * smax && em.S()[a] > 0.0)
        .collect();
    if keep.len() < nr0 {
        notes.push(format!(
            "{} residual vector(s) dropped: already spanned by the kept modes or by the others",
            nr0 - keep.len()
        ));
    }
    let w = &z
        * Mat::from_fn(nz, keep.len(), |a, c| {
            em.U()[(a, keep[c])] / em.S()[keep[c]].sqrt()
        });
    let mut kw = w.transpose() * kmul(w.as_ref());
    linalg::symmetrize(&mut kw);
    let e2 = kw.self_adjoint_eigen(Side::Lower).map_err(|_| eig_err())?;
    let xr = &w * e2.U();
    let lam: Vec<f64> = (0..keep.len()).map(|a| e2.S()[a]).collect();
    Ok((xr, lam))
}

fn join_cols(a: faer::MatRef<'_, f64>, b: faer::MatRef<'_, f64>) -> Mat<f64> {
    let (na, nb) = (a.ncols(), b.ncols());
    Mat::from_fn(a.nrows(), na + nb, |r, c| {
        if c < na { a[(r, c)] } else { b[(r, c - na)] }
    })
}

/// Builds the reduced component, the transformation and the checks from the pieces.
/// `full_mass` is the rigid-body mass of the unreduced component about the boundary centroid
/// and about the origin (`None` without geometry); `scale` is `(max|K|, max|M|)` of it;
/// `c_mul` applies its damping matrix C (`None` without discrete dampers).
pub(crate) fn finish_reduction(
    component: &Component,
    cfg: &CbConfig,
    parts: ReducedParts,
    full_mass: Option<(MassProperties, Option<MassProperties>)>,
    scale: (f64, f64),
    c_mul: Option<&DampingProduct<'_>>,
) -> Result<CbResult, CmsError> {
    let ReducedParts {
        b,
        i,
        psi,
        phiq,
        lam,
        n_modes: nk,
        kbb_hat,
        mbb_hat,
        mqb,
        fixed_interface_freq_hz: all_freq,
        notes,
    } = parts;
    let name = component.name().to_string();
    let coords = component.coords().to_vec();
    let n = coords.len();
    let (nb, nq) = (b.len(), phiq.ncols());
    let nr = nq - nk;
    let nred = nb + nq;
    let ref_point = boundary_centroid(component, &b);
    // Transformation T (n × nred), in the component's coordinate order.
    let mut t = Mat::zeros(n, nred);
    for (c, &jb) in b.iter().enumerate() {
        t[(jb, c)] = 1.0;
    }
    for c in 0..nb {
        for (a, &ji) in i.iter().enumerate() {
            t[(ji, c)] = psi[(a, c)];
        }
    }
    for c in 0..nq {
        for (a, &ji) in i.iter().enumerate() {
            t[(ji, nb + c)] = phiq[(a, c)];
        }
    }
    drop(psi);
    drop(phiq);
    let mut kr = Mat::zeros(nred, nred);
    let mut mr = Mat::zeros(nred, nred);
    for r in 0..nb {
        for c in 0..nb {
            kr[(r, c)] = kbb_hat[(r, c)];
            mr[(r, c)] = mbb_hat[(r, c)];
        }
    }
    for q in 0..nq {
        kr[(nb + q, nb + q)] = lam[q];
        mr[(nb + q, nb + q)] = 1.0;
        for c in 0..nb {
            mr[(nb + q, c)] = mqb[(q, c)];
            mr[(c, nb + q)] = mqb[(q, c)];
        }
    }
    let mut red_coords: Vec<Coord> = b.iter().map(|&j| coords[j]).collect();
    red_coords.extend((0..nk).map(Coord::Modal));
    red_coords.extend((0..nr).map(Coord::Residual));
    let basis = match &component.basis {
        None => t.clone(),
        Some(old) => old * &t,
    };
    let massless: Vec<Dof> = linalg::massless_indices(mr.as_ref())
        .into_iter()
        .filter_map(|j| match red_coords[j] {
            Coord::Physical(d) => Some(d),
            _ => None,
        })
        .collect();
    // Discrete dampers: Ĉ = Tᵀ (C T) (no structure to exploit: C is whatever the dampers
    // give; C T is a sparse–dense product on the sparse path).
    let cr = c_mul.map(|c| {
        let mut x = t.transpose() * c(t.as_ref());
        linalg::symmetrize(&mut x);
        x
    });
    let reduced = Component {
        name: name.clone(),
        k: kr,
        m: mr,
        c: cr,
        coords: red_coords,
        nodes: component.nodes.clone(),
        phys: component.phys.clone(),
        phys_index: component.phys_index.clone(),
        rows: component.rows.clone(),
        status: component.status.clone(),
        basis: Some(basis),
        report: PrepReport {
            massless,
            ..component.report.clone()
        },
    };

    // Checks.
    let mut check = CbCheck {
        ref_point_m: ref_point,
        full_mass: None,
        reduced_mass: None,
        rigid_mass_rel_error: None,
        reduced_rigid_body_residual: None,
        effective_mass: Vec::new(),
        fixed_base_freq_hz: all_freq[..nk].to_vec(),
        reduced_free_freq_hz: Vec::new(),
        reduced_rigid_modes: 0,
        notes,
    };
    let p = ref_point.unwrap_or([0.0; 3]);
    if let (Some((fm, fm_origin)), Some(rr)) = (full_mass, reduced.rigid_body_vectors(p)) {
        let rm = mass_properties_of(reduced.m.as_ref(), rr.as_ref());
        let mut num = 0.0f64;
        let mut den = 0.0f64;
        for a in 0..6 {
            for c in 0..6 {
                num = num.max((fm.rigid_mass[a][c] - rm.rigid_mass[a][c]).abs());
                den = den.max(fm.rigid_mass[a][c].abs());
            }
        }
        check.rigid_mass_rel_error = Some(if den > 0.0 { num / den } else { num });
        check.reduced_rigid_body_residual = Some(rigid_residual(reduced.k.as_ref(), rr.as_ref()));
        // Report mass properties about the origin, as Component::mass_properties does.
        check.full_mass = fm_origin;
        check.reduced_mass = reduced.mass_properties();
        // Effective modal mass: L = M̂_qb R_b.
        let rb = Mat::from_fn(nb, 6, |a, c| rr[(a, c)]);
        let l = &mqb * &rb;
        let total: Vec<f64> = (0..6).map(|c| rm.rigid_mass[c][c]).collect();
        let mut cum = [0.0; 6];
        for q in 0..nq {
            let mut eff = [0.0; 6];
            let mut frac = [0.0; 6];
            for c in 0..6 {
                eff[c] = l[(q, c)] * l[(q, c)];
                frac[c] = if total[c] > 0.0 {
                    eff[c] / total[c]
                } else {
                    0.0
                };
                cum[c] += frac[c];
            }
            check.effective_mass.push(EffectiveMassRow {
                coord: reduced.coords[nb + q],
                freq_hz: lam[q].max(0.0).sqrt() / (2.0 * PI),
                effective_mass: eff,
                fraction: frac,
                cumulative_fraction: cum,
            });
        }
    }
    let rl = reduced.labels();
    // K̂ is positive semidefinite in exact arithmetic, but a boundary that only carries
    // rigid-body stiffness (a Guyan reduction of a free component to one node) makes it zero to
    // rounding, with rounding-level negative eigenvalues. Shift by a rounding-level multiple of
    // the unreduced component's K/M scale and shift back.
    let red_eig = match gen_eig(reduced.k.as_ref(), reduced.m.as_ref(), &name, &rl) {
        Ok(e) => e,
        Err(CmsError::Singular { .. }) => {
            let (kmax, mmax) = (scale.0, scale.1.max(f64::MIN_POSITIVE));
            let delta = 1e3 * f64::EPSILON * (reduced.k.nrows() as f64) * kmax / mmax;
            let shifted = &reduced.k + &reduced.m * faer::Scale(delta);
            let mut e = gen_eig(shifted.as_ref(), reduced.m.as_ref(), &name, &rl)?;
            for l in e.lambda.iter_mut() {
                *l -= delta;
            }
            e
        }
        Err(e) => return Err(e),
    };
    check.reduced_free_freq_hz = red_eig
        .lambda
        .iter()
        .map(|&l| l.max(0.0).sqrt() / (2.0 * PI))
        .collect();
    check.reduced_rigid_modes = check
        .reduced_free_freq_hz
        .iter()
        .filter(|&&f| f < cfg.rigid_threshold_hz)
        .count();
    let residual_freq_hz = lam[nk..]
        .iter()
        .map(|&l| l.max(0.0).sqrt() / (2.0 * PI))
        .collect();
    Ok(CbResult {
        reduced,
        transformation: t,
        full_coords: coords,
        fixed_interface_freq_hz: all_freq,
        n_modes: nk,
        residual_freq_hz,
        check,
    })
}

pub(crate) fn max_abs(a: faer::MatRef<'_, f64>) -> f64 {
    let mut m = 0.0f64;
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            m = m.max(a[(i, j)].abs());
        }
    }
    m
}

/// True for a DOF eliminated by a rigid link that is not (yet) a coordinate.
pub(crate) fn is_dependent(component: &Component, d: Dof) -> bool {
    component
        .phys_index
        .get(&d)
        .is_some_and(|&p| component.status[p] == crate::DofStatus::Dependent)
        && component.coord_index(d).is_none()
}

fn reason_not_coord(component: &Component, d: Dof) -> String {
    match component.phys_index.get(&d) {
        None => "not in the model".into(),
        Some(&p) => match component.status[p] {
            crate::DofStatus::Removed => {
                "removed (it has neither stiffness nor mass), so it cannot be a boundary DOF".into()
            }
            crate::DofStatus::Fixed => "fixed by a single-point constraint".into(),
            crate::DofStatus::Dependent => {
                "dependent on a rigid link, and not a coordinate of this component".into()
            }
            crate::DofStatus::Kept => "interior to an earlier reduction".into(),
        },
    }
}

pub(crate) fn boundary_centroid(component: &Component, b: &[usize]) -> Option<[f64; 3]> {
    let mut s = [0.0; 3];
    let mut cnt = 0usize;
    let mut grids: Vec<u64> = b
        .iter()
        .filter_map(|&j| match component.coords()[j] {
            Coord::Physical(d) => Some(d.grid),
            _ => None,
        })
        .collect();
    grids.sort();
    grids.dedup();
    for g in grids {
        let x = component.node_xyz(g)?;
        for a in 0..3 {
            s[a] += x[a];
        }
        cnt += 1;
    }
    if cnt == 0 {
        // No boundary: use the origin if all nodes are known.
        return component.rigid_body_vectors([0.0; 3]).map(|_| [0.0; 3]);
    }
    Some([s[0] / cnt as f64, s[1] / cnt as f64, s[2] / cnt as f64])
}

/// Craig–Bampton straight from matrices: [`Component::from_matrices`] then [`craig_bampton`]
/// (the `rotorvib cb` command is this call plus file reading and writing).
///
/// # Errors
/// As the two functions.
pub fn craig_bampton_matrices(
    name: &str,
    k: Mat<f64>,
    m: Mat<f64>,
    dofs: Vec<Dof>,
    nodes: &[Node],
    cfg: &CbConfig,
) -> Result<CbResult, CmsError> {
    let c = Component::from_matrices(name, k, m, dofs, nodes)?;
    craig_bampton(&c, cfg)
}
