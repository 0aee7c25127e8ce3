//! Dense kernels: sub-blocks, Cholesky with a relative pivot test, the symmetric-definite
//! eigenproblem with static condensation of massless DOFs, and naming a null space.

use crate::CmsError;
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::{Mat, MatRef, Par, Side};

/// Relative pivot below which a Cholesky pivot counts as zero: `L_jj² < PIVOT_TOL·A_jj`.
/// A restrained FE stiffness keeps its pivots far above this (a chain of n springs loses a
/// factor n); a rigid-body motion drives one pivot to rounding level, about 1e-16.
pub(crate) const PIVOT_TOL: f64 = 1e-11;

/// A DOF whose mass diagonal is below `MASSLESS_TOL·max diag M` is treated as massless.
pub(crate) const MASSLESS_TOL: f64 = 1e-12;

/// `a[rows, cols]` as a new matrix.
pub(crate) fn sub(a: MatRef<'_, f64>, rows: &[usize], cols: &[usize]) -> Mat<f64> {
    Mat::from_fn(rows.len(), cols.len(), |i, j| a[(rows[i], cols[j])])
}

/// `(a + aᵀ)/2` in place.
pub(crate) fn symmetrize(a: &mut Mat<f64>) {
    let n = a.nrows();
    for j in 0..n {
        for i in (j + 1)..n {
            let v = 0.5 * (a[(i, j)] + a[(j, i)]);
            a[(i, j)] = v;
            a[(j, i)] = v;
        }
    }
}

/// Largest absolute entry.
pub(crate) fn max_abs(a: MatRef<'_, f64>) -> f64 {
    let mut m = 0.0f64;
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            m = m.max(a[(i, j)].abs());
        }
    }
    m
}

/// A lower Cholesky factor `A = L Lᵀ` with every pivot checked against the diagonal.
#[derive(Debug, Clone)]
pub(crate) struct Chol {
    pub l: Mat<f64>,
}

impl Chol {
    /// Factors `a`; on failure returns the index of the first pivot that is (relatively) zero
    /// or negative.
    pub(crate) fn new(a: MatRef<'_, f64>) -> Result<Chol, usize> {
        let n = a.nrows();
        if n == 0 {
            return Ok(Chol {
                l: Mat::zeros(0, 0),
            });
        }
        let llt = match a.llt(Side::Lower) {
            Ok(f) => f,
            Err(faer::linalg::cholesky::llt::factor::LltError::NonPositivePivot { index }) => {
                return Err(index.min(n - 1));
            }
        };
        let l = llt.L().to_owned();
        for j in 0..n {
            let d = a[(j, j)];
            let pivot = l[(j, j)] * l[(j, j)];
            // A NaN pivot fails too: `pivot.is_nan()` makes the comparison explicit.
            if pivot.is_nan() || pivot < PIVOT_TOL * d.abs() || d <= 0.0 {
                return Err(j);
            }
        }
        Ok(Chol { l })
    }

    /// Solves `A x = b` in place (`b` is overwritten with x).
    pub(crate) fn solve_in_place(&self, b: &mut Mat<f64>) {
        solve_lower_triangular_in_place(self.l.as_ref(), b.as_mut(), Par::Seq);
        solve_upper_triangular_in_place(self.l.transpose(), b.as_mut(), Par::Seq);
    }

    /// `A⁻¹ b`.
    pub(crate) fn solve(&self, b: MatRef<'_, f64>) -> Mat<f64> {
        let mut x = b.to_owned();
        self.solve_in_place(&mut x);
        x
    }
}

/// Result of `K φ = λ M φ` for symmetric K and positive semidefinite M.
#[derive(Debug, Clone)]
pub(crate) struct GenEig {
    /// Eigenvalues λ = ω² (rad²/s²), ascending; one per DOF with mass.
    pub lambda: Vec<f64>,
    /// M-orthonormal eigenvectors, n × lambda.len() (massless DOFs recovered statically).
    pub phi: Mat<f64>,
}

/// Indices `j` with `M_jj ≤ MASSLESS_TOL·max_k M_kk`.
pub(crate) fn massless_indices(m: MatRef<'_, f64>) -> Vec<usize> {
    let n = m.nrows();
    let mmax = (0..n).map(|j| m[(j, j)].abs()).fold(0.0, f64::max);
    (0..n)
        .filter(|&j| m[(j, j)] <= MASSLESS_TOL * mmax || mmax == 0.0)
        .collect()
}

/// Solves `K φ = λ M φ` for symmetric K ≥ 0 and M ≥ 0 with a Cholesky factorisation and a
/// symmetric eigensolver (shift-invert form, see the comments in the body).
///
/// DOFs without mass are condensed statically first (`K̂ = K_mm − K_m0 K_00⁻¹ K_0m`) and
/// recovered as `φ_0 = −K_00⁻¹ K_0m φ_m`, which is exact because M_00 and M_0m vanish.
/// `labels[j]` names coordinate j in error messages.
pub(crate) fn gen_eig(
    k: MatRef<'_, f64>,
    m: MatRef<'_, f64>,
    component: &str,
    labels: &[String],
) -> Result<GenEig, CmsError> {
    match gen_eig_diag(k, m, component, labels) {
        Err(CmsError::MassNotDefinite { .. }) => gen_eig_mass_basis(k, m, component, labels),
        other => other,
    }
}

/// Fallback when the massless part of M is not a set of DOFs but a set of directions (a point
/// mass on an offset link gives a node rotational mass of rank 2): in the eigenbasis
/// `M = V diag(s) Vᵀ` the null directions are coordinates with zero mass, condensed as above.
fn gen_eig_mass_basis(
    k: MatRef<'_, f64>,
    m: MatRef<'_, f64>,
    component: &str,
    labels: &[String],
) -> Result<GenEig, CmsError> {
    let n = m.nrows();
    let evd = m
        .self_adjoint_eigen(Side::Lower)
        .map_err(|_| CmsError::Eigen {
            component: component.to_string(),
        })?;
    let smax = (0..n).map(|i| evd.S()[i].abs()).fold(0.0, f64::max);
    if let Some(i) = (0..n).find(|&i| evd.S()[i] < -1e-10 * smax) {
        let v = evd.U().col(i);
        let j = (0..n)
            .max_by(|&a, &b| v[a].abs().total_cmp(&v[b].abs()))
            .unwrap_or(0);
        return Err(CmsError::MassNotDefinite {
            component: component.to_string(),
            dof: format!(
                "{} (M has a negative eigenvalue {:.3e})",
                labels[j],
                evd.S()[i]
            ),
        });
    }
    let w = evd.U().to_owned();
    let mut mt = Mat::zeros(n, n);
    for i in 0..n {
        mt[(i, i)] = if evd.S()[i] <= MASSLESS_TOL * smax {
            0.0
        } else {
            evd.S()[i]
        };
    }
    let mut kt = w.transpose() * k * &w;
    symmetrize(&mut kt);
    let tl: Vec<String> = (0..n)
        .map(|i| {
            let v = w.col(i);
            let j = (0..n)
                .max_by(|&a, &b| v[a].abs().total_cmp(&v[b].abs()))
                .unwrap_or(0);
            format!("mass direction {} (mostly {})", i + 1, labels[j])
        })
        .collect();
    let e = gen_eig_diag(kt.as_ref(), mt.as_ref(), component, &tl)?;
    Ok(GenEig {
        lambda: e.lambda,
        phi: &w * &e.phi,
    })
}

fn gen_eig_diag(
    k: MatRef<'_, f64>,
    m: MatRef<'_, f64>,
    component: &str,
    labels: &[String],
) -> Result<GenEig, CmsError> {
    let n = k.nrows();
    let massless = massless_indices(m);
    let mut is_zero = vec![false; n];
    for &j in &massless {
        is_zero[j] = true;
    }
    let massive: Vec<usize> = (0..n).filter(|&j| !is_zero[j]).collect();
    let mut kc = sub(k, &massive, &massive);
    let mm = sub(m, &massive, &massive);
    // Static condensation of the massless DOFs.
    let mut recover: Option<Mat<f64>> = None;
    if !massless.is_empty() && !massive.is_empty() {
        let k00 = sub(k, &massless, &massless);
        let k0m = sub(k, &massless, &massive);
        let chol = Chol::new(k00.as_ref()).map_err(|idx| CmsError::Singular {
            component: component.to_string(),
            context: "stiffness of the massless DOFs".into(),
            motion: format!(
                "massless {} has no stiffness to hold it (pivot {})",
                labels[massless[idx]],
                idx + 1
            ),
        })?;
        let x = chol.solve(k0m.as_ref()); // K_00⁻¹ K_0m
        kc -= k0m.transpose() * &x;
        symmetrize(&mut kc);
        recover = Some(-x);
    }
    let nm = massive.len();
    if nm == 0 {
        return Ok(GenEig {
            lambda: Vec::new(),
            phi: Mat::zeros(n, 0),
        });
    }
    // The mass matrix must be definite on the massive DOFs (otherwise the caller retries in
    // M's eigenbasis).
    Chol::new(mm.as_ref()).map_err(|idx| CmsError::MassNotDefinite {
        component: component.to_string(),
        dof: labels[massive[idx]].clone(),
    })?;
    // Equilibrate: with D = diag(M_jj^-½), D M D has a unit diagonal. Beam models mix
    // translational masses (kg) with rotational ones (kg·m², orders of magnitude smaller).
    let d: Vec<f64> = (0..nm).map(|j| 1.0 / mm[(j, j)].sqrt()).collect();
    let mm = Mat::from_fn(nm, nm, |i, j| d[i] * mm[(i, j)] * d[j]);
    let kc = Mat::from_fn(nm, nm, |i, j| d[i] * kc[(i, j)] * d[j]);
    // Shift-invert form: (K + σM) = L Lᵀ, A = L⁻¹ M L⁻ᵀ = Y diag(μ) Yᵀ, λ = 1/μ − σ,
    // φ = L⁻ᵀ y / √μ. The eigensolver's absolute error ε‖A‖ = ε/σ then gives the low modes
    // (the ones that matter, rigid-body ones included) a relative accuracy of order
    // ε·max(σ/λ, λ/σ), where the plain M-Cholesky form C = L_M⁻¹ K L_M⁻ᵀ gives them an
    // absolute error of order ε·λ_max and loses the rigid-body modes of fine meshes.
    // σ = mean(λ)/n² lies within a few decades of the first elastic λ for beams, spring
    // chains and reduced airframe matrices alike, which is all the accuracy needs.
    let trk: f64 = (0..nm).map(|j| kc[(j, j)]).sum();
    let sigma = if trk > 0.0 {
        trk / (nm as f64) / ((nm * nm) as f64)
    } else {
        1.0
    };
    let shifted = &kc + &mm * faer::Scale(sigma);
    let chol = Chol::new(shifted.as_ref()).map_err(|idx| CmsError::Singular {
        component: component.to_string(),
        context: "stiffness matrix".into(),
        motion: format!(
            "K is not positive semidefinite (negative stiffness at {})",
            labels[massive[idx]]
        ),
    })?;
    // A = L⁻¹ M L⁻ᵀ = L⁻¹ (L⁻¹ M)ᵀ for symmetric M.
    let mut x = mm.clone();
    solve_lower_triangular_in_place(chol.l.as_ref(), x.as_mut(), Par::Seq);
    let mut a = x.transpose().to_owned();
    solve_lower_triangular_in_place(chol.l.as_ref(), a.as_mut(), Par::Seq);
    symmetrize(&mut a);
    let evd = a
        .self_adjoint_eigen(Side::Lower)
        .map_err(|_| CmsError::Eigen {
            component: component.to_string(),
        })?;
    // μ ascending ⇒ λ descending: reverse.
    let order: Vec<usize> = (0..nm).rev().collect();
    let mu: Vec<f64> = order
        .iter()
        .map(|&i| evd.S()[i].max(f64::MIN_POSITIVE))
        .collect();
    let lambda: Vec<f64> = mu.iter().map(|&u| 1.0 / u - sigma).collect();
    let mut q = Mat::from_fn(nm, nm, |r, c| evd.U()[(r, order[c])]);
    solve_upper_triangular_in_place(chol.l.transpose(), q.as_mut(), Par::Seq);
    for c in 0..nm {
        let s = 1.0 / mu[c].sqrt();
        for r in 0..nm {
            q[(r, c)] *= d[r] * s;
        }
    }
    let mut phi = Mat::zeros(n, nm);
    for (r, &j) in massive.iter().enumerate() {
        for i in 0..nm {
            phi[(j, i)] = q[(r, i)];
        }
    }
    if let Some(rec) = recover {
        let p0 = &rec * &q;
        for (r, &j) in massless.iter().enumerate() {
            for i in 0..nm {
                phi[(j, i)] = p0[(r, i)];
            }
        }
    }
    Ok(GenEig { lambda, phi })
}

/// The six rigid-body motions (tx, ty, tz, rx, ry, rz about `ref_m`) seen by DOF `component`
/// of a node at `xyz_m`: `u = t + θ × (x − x_ref)`.
pub(crate) fn rigid_row(component: u8, xyz_m: [f64; 3], ref_m: [f64; 3]) -> [f64; 6] {
    let d = [
        xyz_m[0] - ref_m[0],
        xyz_m[1] - ref_m[1],
        xyz_m[2] - ref_m[2],
    ];
    let mut r = [0.0; 6];
    match component {
        1 => {
            r[0] = 1.0;
            r[4] = d[2];
            r[5] = -d[1];
        }
        2 => {
            r[1] = 1.0;
            r[3] = -d[2];
            r[5] = d[0];
        }
        3 => {
            r[2] = 1.0;
            r[3] = d[1];
            r[4] = -d[0];
        }
        4..=6 => r[(component - 1) as usize] = 1.0,
        _ => {}
    }
    r
}

/// The name of rigid-body motion j (0..6).
pub(crate) fn rigid_name(j: usize) -> &'static str {
    [
        "translation x",
        "translation y",
        "translation z",
        "rotation about x",
        "rotation about y",
        "rotation about z",
    ][j]
}

/// Names the null space of a singular symmetric PSD `k`: each free motion is fitted by the
/// rigid-body motions `r` (n × 6, when geometry is known) and described as such, otherwise
/// by the coordinate that dominates it.
pub(crate) fn describe_null_space(
    k: MatRef<'_, f64>,
    labels: &[String],
    r: Option<(MatRef<'_, f64>, [f64; 3])>,
) -> String {
    let n = k.nrows();
    if let Some(j) = (0..n).find(|&j| k[(j, j)] <= 0.0) {
        return format!("{} has no stiffness at all", labels[j]);
    }
    let s: Vec<f64> = (0..n).map(|j| 1.0 / k[(j, j)].sqrt()).collect();
    let ks = Mat::from_fn(n, n, |i, j| s[i] * k[(i, j)] * s[j]);
    let Ok(evd) = ks.self_adjoint_eigen(Side::Lower) else {
        return "the eigensolver failed while naming the free motion".into();
    };
    let mu_max = (0..n).map(|i| evd.S()[i].abs()).fold(0.0, f64::max);
    let null: Vec<usize> = (0..n).filter(|&i| evd.S()[i] < 1e-9 * mu_max).collect();
    if null.is_empty() {
        return "it is numerically singular (no clear free motion)".into();
    }
    let mut parts = Vec::new();
    // Fit the whole null space by rigid-body motions: project each rigid motion on it.
    if let Some((rm, ref_m)) = r {
        let z = Mat::from_fn(n, null.len(), |i, c| s[i] * evd.U()[(i, null[c])]);
        // The null vectors z are K-null; a rigid motion R_j lies in the null space when the
        // residual of its projection on span(z) is small.
        let ztz = z.transpose() * &z;
        if let Ok(ch) = Chol::new(ztz.as_ref()) {
            let mut free = Vec::new();
            for j in 0..6 {
                let rj = rm.col(j).to_owned();
                let rn = rj.norm_l2();
                if rn == 0.0 {
                    continue;
                }
                let rjm = Mat::from_fn(n, 1, |i, _| rj[i]);
                let coef = ch.solve((z.transpose() * &rjm).as_ref());
                let res = &rjm - &z * &coef;
                if res.norm_l2() < 1e-6 * rn {
                    free.push(rigid_name(j));
                }
            }
            if !free.is_empty() {
                parts.push(format!(
                    "rigid-body {} (axes through ({:.4}, {:.4}, {:.4}) m) is unrestrained",
                    free.join(", "),
                    ref_m[0],
                    ref_m[1],
                    ref_m[2]
                ));
            }
        }
    }
    if parts.is_empty() {
        let v = evd.U().col(null[0]);
        let jmax = (0..n)
            .max_by(|&a, &b| (s[a] * v[a]).abs().total_cmp(&(s[b] * v[b]).abs()))
            .unwrap_or(0);
        parts.push(format!(
            "a mechanism dominated by {} is unrestrained",
            labels[jmax]
        ));
    }
    format!("{} ({} free motion(s))", parts.join("; "), null.len())
}
