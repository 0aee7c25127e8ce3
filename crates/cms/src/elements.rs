//! Element matrices in global axes, on the six DOFs of each node they connect.

use faer::Mat;

/// The rigid transfer of a node's motion to a point offset by `r` from it:
/// `t_p = t − [r]× θ`, `θ_p = θ`, as a 6×6 matrix `E` with `u_p = E u_node`.
pub(crate) fn transfer(r: [f64; 3]) -> Mat<f64> {
    let mut e = Mat::<f64>::identity(6, 6);
    // −[r]×
    e[(0, 4)] = r[2];
    e[(0, 5)] = -r[1];
    e[(1, 3)] = -r[2];
    e[(1, 5)] = r[0];
    e[(2, 3)] = r[1];
    e[(2, 4)] = -r[0];
    e
}

pub(crate) fn sub3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(crate) fn dot3(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(crate) fn cross3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

pub(crate) fn norm3(a: [f64; 3]) -> f64 {
    dot3(a, a).sqrt()
}

pub(crate) fn scale3(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// Euler–Bernoulli beam section and material.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BeamProps {
    pub e: f64,
    pub g: f64,
    pub rho: f64,
    pub area: f64,
    pub iy: f64,
    pub iz: f64,
    pub j: f64,
}

/// 12×12 local stiffness and consistent mass of a 3D Euler–Bernoulli beam of length `l`
/// (local DOFs per node: u, v, w, θx, θy, θz; x along the axis).
///
/// Bending in the local x–y plane (v, θz) uses `iz`; in the x–z plane (w, θy) uses `iy`.
/// The torsional mass uses the polar moment `iy + iz`; rotary inertia of the section
/// in bending is not included (Euler–Bernoulli).
pub(crate) fn beam_local(p: &BeamProps, l: f64) -> (Mat<f64>, Mat<f64>) {
    let mut k = Mat::<f64>::zeros(12, 12);
    let mut m = Mat::<f64>::zeros(12, 12);
    let add = |a: &mut Mat<f64>, idx: &[usize], blk: &[&[f64]], s: f64| {
        for (r, &i) in idx.iter().enumerate() {
            for (c, &j) in idx.iter().enumerate() {
                a[(i, j)] += s * blk[r][c];
            }
        }
    };
    let ea = p.e * p.area / l;
    add(&mut k, &[0, 6], &[&[1.0, -1.0], &[-1.0, 1.0]], ea);
    let gj = p.g * p.j / l;
    add(&mut k, &[3, 9], &[&[1.0, -1.0], &[-1.0, 1.0]], gj);
    let l2 = l * l;
    // x–y plane: v1, θz1, v2, θz2.
    let bz: [&[f64]; 4] = [
        &[12.0, 6.0 * l, -12.0, 6.0 * l],
        &[6.0 * l, 4.0 * l2, -6.0 * l, 2.0 * l2],
        &[-12.0, -6.0 * l, 12.0, -6.0 * l],
        &[6.0 * l, 2.0 * l2, -6.0 * l, 4.0 * l2],
    ];
    add(&mut k, &[1, 5, 7, 11], &bz, p.e * p.iz / (l2 * l));
    // x–z plane: w1, θy1, w2, θy2 (θy = −dw/dx flips the coupling signs).
    let by: [&[f64]; 4] = [
        &[12.0, -6.0 * l, -12.0, -6.0 * l],
        &[-6.0 * l, 4.0 * l2, 6.0 * l, 2.0 * l2],
        &[-12.0, 6.0 * l, 12.0, 6.0 * l],
        &[-6.0 * l, 2.0 * l2, 6.0 * l, 4.0 * l2],
    ];
    add(&mut k, &[2, 4, 8, 10], &by, p.e * p.iy / (l2 * l));

    let mt = p.rho * p.area * l;
    add(&mut m, &[0, 6], &[&[2.0, 1.0], &[1.0, 2.0]], mt / 6.0);
    let ip = p.rho * (p.iy + p.iz) * l;
    add(&mut m, &[3, 9], &[&[2.0, 1.0], &[1.0, 2.0]], ip / 6.0);
    let mz: [&[f64]; 4] = [
        &[156.0, 22.0 * l, 54.0, -13.0 * l],
        &[22.0 * l, 4.0 * l2, 13.0 * l, -3.0 * l2],
        &[54.0, 13.0 * l, 156.0, -22.0 * l],
        &[-13.0 * l, -3.0 * l2, -22.0 * l, 4.0 * l2],
    ];
    add(&mut m, &[1, 5, 7, 11], &mz, mt / 420.0);
    let my: [&[f64]; 4] = [
        &[156.0, -22.0 * l, 54.0, 13.0 * l],
        &[-22.0 * l, 4.0 * l2, -13.0 * l, -3.0 * l2],
        &[54.0, -13.0 * l, 156.0, 22.0 * l],
        &[13.0 * l, -3.0 * l2, 22.0 * l, 4.0 * l2],
    ];
    add(&mut m, &[2, 4, 8, 10], &my, mt / 420.0);
    (k, m)
}

/// `Tᵀ A T` with `T = blockdiag(Λ, Λ, Λ, Λ)`, Λ's rows the local axes in global components.
pub(crate) fn to_global(a: &Mat<f64>, lam: [[f64; 3]; 3]) -> Mat<f64> {
    let mut t = Mat::<f64>::zeros(12, 12);
    for b in 0..4 {
        for r in 0..3 {
            for c in 0..3 {
                t[(3 * b + r, 3 * b + c)] = lam[r][c];
            }
        }
    }
    let mut g = t.transpose() * a * &t;
    crate::linalg::symmetrize(&mut g);
    g
}

/// Axial rod along the unit vector `e`: stiffness `k [eeᵀ, −eeᵀ; −eeᵀ, eeᵀ]` on the
/// translations (12×12 on both nodes' six DOFs). A rigid motion gives `eᵀ(u₂ − u₁) =
/// eᵀ(θ × L e) = 0` exactly, so the element carries no load under rigid motion.
pub(crate) fn rod_stiffness(e: [f64; 3], k: f64) -> Mat<f64> {
    let mut a = Mat::<f64>::zeros(12, 12);
    for i in 0..3 {
        for j in 0..3 {
            let v = k * e[i] * e[j];
            a[(i, j)] = v;
            a[(6 + i, 6 + j)] = v;
            a[(i, 6 + j)] = -v;
            a[(6 + i, j)] = -v;
        }
    }
    a
}

/// Rod mass on the translations: consistent `m/6 [2I, I; I, 2I]` or lumped `m/2` per end.
pub(crate) fn rod_mass(mass_kg: f64, consistent: bool) -> Mat<f64> {
    let mut a = Mat::<f64>::zeros(12, 12);
    for i in 0..3 {
        if consistent {
            a[(i, i)] = mass_kg / 3.0;
            a[(6 + i, 6 + i)] = mass_kg / 3.0;
            a[(i, 6 + i)] = mass_kg / 6.0;
            a[(6 + i, i)] = mass_kg / 6.0;
        } else {
            a[(i, i)] = mass_kg / 2.0;
            a[(6 + i, 6 + i)] = mass_kg / 2.0;
        }
    }
    a
}

/// Bushing between node a (at `xa`) and node b (at `xb`), its 6×6 stiffness `ks` acting at the
/// point `p`: the deformation is `δ = E_b u_b − E_a u_a` with `E` the rigid transfer to `p`,
/// and `K = Gᵀ K_s G`, `G = [−E_a, E_b]`. A rigid motion moves `p` identically from both
/// nodes, so δ = 0 and the bushing stays unloaded whatever its offset.
pub(crate) fn bushing_two(ks: &Mat<f64>, xa: [f64; 3], xb: [f64; 3], p: [f64; 3]) -> Mat<f64> {
    let ea = transfer(sub3(p, xa));
    let eb = transfer(sub3(p, xb));
    let mut g = Mat::<f64>::zeros(6, 12);
    for i in 0..6 {
        for j in 0..6 {
            g[(i, j)] = -ea[(i, j)];
            g[(i, 6 + j)] = eb[(i, j)];
        }
    }
    let mut k = g.transpose() * ks * &g;
    crate::linalg::symmetrize(&mut k);
    k
}

/// Bushing from node a (at `xa`) to ground at point `p`: `K = E_aᵀ K_s E_a` (6×6).
pub(crate) fn bushing_ground(ks: &Mat<f64>, xa: [f64; 3], p: [f64; 3]) -> Mat<f64> {
    let ea = transfer(sub3(p, xa));
    let mut k = ea.transpose() * ks * &ea;
    crate::linalg::symmetrize(&mut k);
    k
}

/// Lumped mass `m` with inertia `j` (about its own centre, global axes) whose centre is offset
/// by `r` from its node: `M = Eᵀ diag(mI, J) E` with `E` the transfer to the centre.
pub(crate) fn lumped_mass(mass_kg: f64, j: [[f64; 3]; 3], r: [f64; 3]) -> Mat<f64> {
    let mut mc = Mat::<f64>::zeros(6, 6);
    for i in 0..3 {
        mc[(i, i)] = mass_kg;
        for c in 0..3 {
            mc[(3 + i, 3 + c)] = j[i][c];
        }
    }
    let e = transfer(r);
    let mut m = e.transpose() * &mc * &e;
    crate::linalg::symmetrize(&mut m);
    m
}
