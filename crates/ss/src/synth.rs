//! Seeded synthetic plants with the structure of aeroelastic models, for tests and benchmarks.
//!
//! A structural plant has lightly damped modes; written in modal form its A is block-diagonal,
//! written in physical or mixed coordinates it is dense. [`structural`] builds the modal blocks
//! and then hides them behind a random well-conditioned similarity transform, so that every
//! frequency-response kernel can be exercised and compared on the same transfer function.
//! [`free_chain`] builds a free-free spring–mass chain in physical coordinates, whose rigid-body
//! mode is a 2×2 Jordan block at 0: the case a plain eigendecomposition sweep gets wrong.

use crate::{Channel, Quantity, SsError, StateSpace};
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, Par};
use std::f64::consts::PI;

/// A small, seeded, portable pseudo-random generator (SplitMix64): the same seed gives the same
/// plant on every machine.
#[derive(Debug, Clone)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
    }
}

/// Description of a synthetic structural plant.
#[derive(Debug, Clone, PartialEq)]
pub struct StructuralSpec {
    /// Number of states (even: two per mode).
    pub n_states: usize,
    /// Number of inputs m.
    pub n_inputs: usize,
    /// Number of outputs p.
    pub n_outputs: usize,
    /// Lowest and highest natural frequency, Hz (log-spaced between them).
    pub freq_range_hz: (f64, f64),
    /// Range of modal damping ratios (uniform).
    pub damping_range: (f64, f64),
    /// Whether to hide the modal blocks behind a dense similarity transform.
    pub dense: bool,
    /// Seed of the generator.
    pub seed: u64,
}

/// Natural frequencies (rad/s) and damping ratios of the modes of a [`StructuralSpec`].
pub fn structural_modes(spec: &StructuralSpec) -> Vec<(f64, f64)> {
    let mut rng = SplitMix64::new(spec.seed ^ 0xA5A5_5A5A);
    let k = spec.n_states / 2;
    let (f0, f1) = spec.freq_range_hz;
    (0..k)
        .map(|i| {
            let t = if k > 1 {
                i as f64 / (k - 1) as f64
            } else {
                0.0
            };
            let f = f0 * (f1 / f0).powf(t);
            let z = rng.range(spec.damping_range.0, spec.damping_range.1);
            (2.0 * PI * f, z)
        })
        .collect()
}

/// A random orthogonal n×n matrix (QR of a Gaussian matrix).
fn random_orthogonal(n: usize, rng: &mut SplitMix64) -> Mat<f64> {
    let g = Mat::<f64>::from_fn(n, n, |_, _| rng.normal());
    g.qr().compute_Q()
}

/// Builds the plant of `spec`: modes in real Jordan form `[[−ζω, ω_d], [−ω_d, −ζω]]`, random
/// Gaussian B and C scaled so that every mode is excited and observed, then (if `dense`) the
/// similarity `A → T A T⁻¹`, `B → T B`, `C → C T⁻¹` with `T = U diag(1…10) Vᵀ` (κ(T) = 10).
///
/// # Errors
/// [`SsError::Dimension`] if `n_states` is odd.
pub fn structural(spec: &StructuralSpec) -> Result<StateSpace, SsError> {
    let n = spec.n_states;
    if !n.is_multiple_of(2) {
        return Err(SsError::Dimension {
            name: "A",
            rows: n,
            cols: n,
            expected: "an even number of states (two per mode)".into(),
        });
    }
    let modes = structural_modes(spec);
    let mut rng = SplitMix64::new(spec.seed);
    let mut a = Mat::<f64>::zeros(n, n);
    for (k, &(w, z)) in modes.iter().enumerate() {
        let (s, wd) = (-z * w, w * (1.0 - z * z).sqrt());
        let i = 2 * k;
        a[(i, i)] = s;
        a[(i, i + 1)] = wd;
        a[(i + 1, i)] = -wd;
        a[(i + 1, i + 1)] = s;
    }
    // Scale B by ω so that modal displacement-like responses stay comparable across the band.
    let b = Mat::<f64>::from_fn(n, spec.n_inputs, |i, _| rng.normal() * modes[i / 2].0);
    let c = Mat::<f64>::from_fn(spec.n_outputs, n, |_, _| rng.normal());
    let d = Mat::<f64>::zeros(spec.n_outputs, spec.n_inputs);
    let (a, b, c) = if spec.dense && n > 0 {
        let u = random_orthogonal(n, &mut rng);
        let v = random_orthogonal(n, &mut rng);
        let sing: Vec<f64> = (0..n)
            .map(|i| 1.0 + 9.0 * i as f64 / (n.max(2) - 1) as f64)
            .collect();
        // T = U S Vᵀ, T⁻¹ = V S⁻¹ Uᵀ.
        let us = Mat::<f64>::from_fn(n, n, |i, j| u[(i, j)] * sing[j]);
        let t = mul(&us, &v.transpose().to_owned());
        let vsi = Mat::<f64>::from_fn(n, n, |i, j| v[(i, j)] / sing[j]);
        let tinv = mul(&vsi, &u.transpose().to_owned());
        let at = mul(&mul(&t, &a), &tinv);
        (at, mul(&t, &b), mul(&c, &tinv))
    } else {
        (a, b, c)
    };
    StateSpace::new(
        a,
        b,
        c,
        d,
        Channel::numbered("f", spec.n_inputs, Quantity::Force),
        Channel::numbered("y", spec.n_outputs, Quantity::Displacement),
    )
}

fn mul(a: &Mat<f64>, b: &Mat<f64>) -> Mat<f64> {
    let mut out = Mat::<f64>::zeros(a.nrows(), b.ncols());
    matmul(
        out.as_mut(),
        Accum::Replace,
        a.as_ref(),
        b.as_ref(),
        1.0,
        Par::Seq,
    );
    out
}

/// A free-free chain of `masses` equal masses `mass_kg` joined by springs `k_n_per_m` with
/// Rayleigh damping `C = βK`, in physical coordinates: states `[x; ẋ]`, A =
/// `[[0, I], [−M⁻¹K, −M⁻¹C]]`. Input: a force on the first mass; outputs: the displacement of
/// every mass. Its rigid-body mode is a double eigenvalue at 0 with one eigenvector.
///
/// # Errors
/// [`SsError::Dimension`] for fewer than two masses.
pub fn free_chain(
    masses: usize,
    mass_kg: f64,
    k_n_per_m: f64,
    beta_s: f64,
) -> Result<StateSpace, SsError> {
    if masses < 2 {
        return Err(SsError::Dimension {
            name: "A",
            rows: 2 * masses,
            cols: 2 * masses,
            expected: "at least two masses".into(),
        });
    }
    let q = masses;
    let mut kk = Mat::<f64>::zeros(q, q);
    for e in 0..q - 1 {
        kk[(e, e)] += k_n_per_m;
        kk[(e + 1, e + 1)] += k_n_per_m;
        kk[(e, e + 1)] -= k_n_per_m;
        kk[(e + 1, e)] -= k_n_per_m;
    }
    let n = 2 * q;
    let mut a = Mat::<f64>::zeros(n, n);
    for i in 0..q {
        a[(i, q + i)] = 1.0;
        for j in 0..q {
            a[(q + i, j)] = -kk[(i, j)] / mass_kg;
            a[(q + i, q + j)] = -beta_s * kk[(i, j)] / mass_kg;
        }
    }
    let mut b = Mat::<f64>::zeros(n, 1);
    b[(q, 0)] = 1.0 / mass_kg;
    let c = Mat::<f64>::from_fn(q, n, |i, j| if i == j { 1.0 } else { 0.0 });
    let d = Mat::<f64>::zeros(q, 1);
    StateSpace::new(
        a,
        b,
        c,
        d,
        vec![Channel::new("f1", Quantity::Force)],
        Channel::numbered("x", q, Quantity::Displacement),
    )
}

/// What the outputs of a synthetic structural plant measure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputKind {
    /// Displacements (`D = 0`).
    Displacement,
    /// Accelerations (`D ≠ 0`: the force feeds through `M⁻¹`).
    Acceleration,
    /// The first half of the outputs displacements, the rest accelerations.
    Mixed,
}

impl OutputKind {
    fn is_acceleration(self, output: usize, p: usize) -> bool {
        match self {
            OutputKind::Displacement => false,
            OutputKind::Acceleration => true,
            OutputKind::Mixed => output >= p / 2,
        }
    }
}

/// A structural plant as a finite-element or aeroservoelastic export writes it: every mode a
/// second-order block in displacement/velocity coordinates, the whole behind a change of basis.
#[derive(Debug, Clone, PartialEq)]
pub struct SecondOrderSpec {
    /// Number of states (even: two per mode).
    pub n_states: usize,
    /// Number of force inputs m.
    pub n_inputs: usize,
    /// Number of outputs p.
    pub n_outputs: usize,
    /// Lowest and highest natural frequency of the flexible modes, Hz (log-spaced).
    pub freq_range_hz: (f64, f64),
    /// Range of modal damping ratios (uniform).
    pub damping_range: (f64, f64),
    /// Number of rigid-body modes (ω = 0, a 2×2 Jordan block each), counted in the modes.
    pub rigid_modes: usize,
    /// What the outputs measure.
    pub outputs: OutputKind,
    /// Condition number of the change of basis (1: none, the block-diagonal form as is).
    pub basis_condition: f64,
    /// Seed of the generator.
    pub seed: u64,
}

/// Builds the plant of `spec`: mode `i` is `q̈ᵢ + 2ζᵢωᵢ q̇ᵢ + ωᵢ² qᵢ = φᵢᵀ f` with states
/// `[qᵢ, q̇ᵢ]`, block `[[0, 1], [−ωᵢ², −2ζᵢωᵢ]]` (`[[0, 1], [0, 0]]` for a rigid-body mode);
/// `φᵢ` and the output shapes `ψᵢ` are Gaussian. A displacement output is `Σ ψᵢ qᵢ`, an
/// acceleration output `Σ ψᵢ q̈ᵢ` (so `D = Σ ψᵢ φᵢᵀ`). With `basis_condition` κ > 1 the states
/// are then mixed by `T = U diag(1…κ) Vᵀ` (random orthogonal U, V): `A → T A T⁻¹`, `B → T B`,
/// `C → C T⁻¹`. The transfer function does not change; the eigenvector basis of `A` inherits
/// the spread of the natural frequencies, as in physical coordinates.
///
/// # Errors
/// [`SsError::Dimension`] if `n_states` is odd or smaller than twice `rigid_modes`.
pub fn second_order(spec: &SecondOrderSpec) -> Result<StateSpace, SsError> {
    let n = spec.n_states;
    let k = n / 2;
    if !n.is_multiple_of(2) || spec.rigid_modes > k {
        return Err(SsError::Dimension {
            name: "A",
            rows: n,
            cols: n,
            expected: "an even number of states, two per mode, rigid modes included".into(),
        });
    }
    let (m, p) = (spec.n_inputs, spec.n_outputs);
    let mut rng = SplitMix64::new(spec.seed);
    let flexible = k - spec.rigid_modes;
    let (f0, f1) = spec.freq_range_hz;
    let mut a = Mat::<f64>::zeros(n, n);
    let mut b = Mat::<f64>::zeros(n, m);
    let mut c = Mat::<f64>::zeros(p, n);
    let mut d = Mat::<f64>::zeros(p, m);
    for i in 0..k {
        let (w, z) = if i < spec.rigid_modes {
            (0.0, 0.0)
        } else {
            let t = if flexible > 1 {
                (i - spec.rigid_modes) as f64 / (flexible - 1) as f64
            } else {
                0.0
            };
            (
                2.0 * PI * f0 * (f1 / f0).powf(t),
                rng.range(spec.damping_range.0, spec.damping_range.1),
            )
        };
        let at = 2 * i;
        a[(at, at + 1)] = 1.0;
        a[(at + 1, at)] = -w * w;
        a[(at + 1, at + 1)] = -2.0 * z * w;
        let phi: Vec<f64> = (0..m).map(|_| rng.normal()).collect();
        for (j, &v) in phi.iter().enumerate() {
            b[(at + 1, j)] = v;
        }
        for o in 0..p {
            let psi = rng.normal();
            if spec.outputs.is_acceleration(o, p) {
                c[(o, at)] = -w * w * psi;
                c[(o, at + 1)] = -2.0 * z * w * psi;
                for (j, &v) in phi.iter().enumerate() {
                    d[(o, j)] += psi * v;
                }
            } else {
                c[(o, at)] = psi;
            }
        }
    }
    let (a, b, c) = if spec.basis_condition > 1.0 && n > 0 {
        let (t, tinv) = conditioned_basis(n, spec.basis_condition, &mut rng);
        (mul(&mul(&t, &a), &tinv), mul(&t, &b), mul(&c, &tinv))
    } else {
        (a, b, c)
    };
    let outputs = (0..p)
        .map(|o| {
            if spec.outputs.is_acceleration(o, p) {
                Channel::new(format!("a{}", o + 1), Quantity::Acceleration)
            } else {
                Channel::new(format!("x{}", o + 1), Quantity::Displacement)
            }
        })
        .collect();
    StateSpace::new(
        a,
        b,
        c,
        d,
        Channel::numbered("f", m, Quantity::Force),
        outputs,
    )
}

/// `T = U diag(1…κ) Vᵀ` and its inverse `V diag(1/1…1/κ) Uᵀ`.
fn conditioned_basis(n: usize, kappa: f64, rng: &mut SplitMix64) -> (Mat<f64>, Mat<f64>) {
    let u = random_orthogonal(n, rng);
    let v = random_orthogonal(n, rng);
    let sing: Vec<f64> = (0..n)
        .map(|i| 1.0 + (kappa - 1.0) * i as f64 / (n.max(2) - 1) as f64)
        .collect();
    let us = Mat::<f64>::from_fn(n, n, |i, j| u[(i, j)] * sing[j]);
    let t = mul(&us, &v.transpose().to_owned());
    let vsi = Mat::<f64>::from_fn(n, n, |i, j| v[(i, j)] / sing[j]);
    let tinv = mul(&vsi, &u.transpose().to_owned());
    (t, tinv)
}

/// A mass–damper–spring model in physical coordinates, assembled from a random sparse stiffness.
#[derive(Debug, Clone, PartialEq)]
pub struct MckSpec {
    /// Degrees of freedom (the plant has twice as many states).
    pub dofs: usize,
    /// Number of force inputs m (at distinct random DOFs).
    pub n_inputs: usize,
    /// Number of outputs p (at distinct random DOFs).
    pub n_outputs: usize,
    /// Free-free plants: the number of unconnected, ungrounded parts, each with one rigid-body
    /// mode. 0: grounded springs hold the structure (no rigid-body mode).
    pub rigid_modes: usize,
    /// What the outputs measure.
    pub outputs: OutputKind,
    /// Seed of the generator.
    pub seed: u64,
}

/// Builds the plant of `spec`: masses uniform in 0.5–2 kg; springs along a chain through the
/// DOFs of each part and two random extra springs per DOF inside its part (log-uniform
/// stiffness over a decade), grounded springs at every twentieth DOF when `rigid_modes` is 0;
/// the stiffness scaled so that the Gershgorin bound on the highest natural frequency is
/// 150 Hz. Damping `C = βK` with ζ = 2 % at 75 Hz, plus a discrete dashpot per twenty DOFs
/// between random DOF pairs of a part. States `[x; ẋ]`, `A = [[0, I], [−M⁻¹K, −M⁻¹C]]`,
/// `B = [0; M⁻¹ S_in]`; a displacement output reads `x_k`, an acceleration output
/// `ẍ_k = (M⁻¹(f − C ẋ − K x))_k`; acceleration outputs start at the driving points (so
/// `D ≠ 0`).
///
/// # Errors
/// [`SsError::Dimension`] when the DOFs cannot hold the inputs, outputs or parts (each part
/// needs two DOFs).
pub fn mck(spec: &MckSpec) -> Result<StateSpace, SsError> {
    let q = spec.dofs;
    let parts = spec.rigid_modes.max(1);
    if q < 2 * parts || spec.n_inputs > q || spec.n_outputs > q {
        return Err(SsError::Dimension {
            name: "A",
            rows: 2 * q,
            cols: 2 * q,
            expected: "at least two DOFs per part and one DOF per input and output".into(),
        });
    }
    let mut rng = SplitMix64::new(spec.seed);
    let mass: Vec<f64> = (0..q).map(|_| rng.range(0.5, 2.0)).collect();
    let part_of = |i: usize| i * parts / q;
    let part_range = |pt: usize| {
        let lo = (0..q).find(|&i| part_of(i) == pt).unwrap_or(0);
        let hi = (0..q).rev().find(|&i| part_of(i) == pt).unwrap_or(0);
        (lo, hi)
    };
    let mut springs: Vec<(usize, Option<usize>, f64)> = Vec::new();
    for i in 0..q {
        if i + 1 < q && part_of(i + 1) == part_of(i) {
            springs.push((i, Some(i + 1), 10f64.powf(rng.uniform())));
        }
        let (lo, hi) = part_range(part_of(i));
        for _ in 0..2 {
            let j = lo + (rng.next_u64() % (hi - lo + 1) as u64) as usize;
            if j != i {
                springs.push((i, Some(j), 10f64.powf(rng.uniform())));
            }
        }
        if spec.rigid_modes == 0 && i % 20 == 0 {
            springs.push((i, None, 10f64.powf(rng.uniform())));
        }
    }
    let assemble = |elements: &[(usize, Option<usize>, f64)]| {
        let mut kk = Mat::<f64>::zeros(q, q);
        for &(i, j, k) in elements {
            kk[(i, i)] += k;
            if let Some(j) = j {
                kk[(j, j)] += k;
                kk[(i, j)] -= k;
                kk[(j, i)] -= k;
            }
        }
        kk
    };
    let mut kk = assemble(&springs);
    let gersh = (0..q)
        .map(|i| (0..q).map(|j| kk[(i, j)].abs()).sum::<f64>() / mass[i])
        .fold(0.0, f64::max);
    let w_max = 2.0 * PI * 150.0;
    let scale = w_max * w_max / gersh;
    for v in kk.as_mut().col_iter_mut().flat_map(|c| c.iter_mut()) {
        *v *= scale;
    }
    let beta = 2.0 * 0.02 / (2.0 * PI * 75.0);
    let mut cc = Mat::<f64>::from_fn(q, q, |i, j| beta * kk[(i, j)]);
    let c0 = 0.05 * (scale * mass.iter().sum::<f64>() / q as f64).sqrt();
    let mut dashpots = Vec::new();
    for _ in 0..q.div_ceil(20) {
        let i = (rng.next_u64() % q as u64) as usize;
        let (lo, hi) = part_range(part_of(i));
        let j = lo + (rng.next_u64() % (hi - lo + 1) as u64) as usize;
        if j != i {
            dashpots.push((i, Some(j), c0 * rng.range(0.5, 2.0)));
        }
    }
    let cd = assemble(&dashpots);
    cc += &cd;
    let pick = |count: usize, rng: &mut SplitMix64| {
        let mut idx: Vec<usize> = (0..q).collect();
        for t in 0..count {
            let r = t + (rng.next_u64() % (q - t) as u64) as usize;
            idx.swap(t, r);
        }
        idx.truncate(count);
        idx
    };
    let ins = pick(spec.n_inputs, &mut rng);
    // Acceleration outputs start at the driving points (so that D ≠ 0), displacement outputs
    // take random DOFs; no DOF carries two outputs of one kind.
    let others = pick(q, &mut rng);
    let mut acc_dofs = ins.clone();
    acc_dofs.extend(others.iter().copied().filter(|d| !ins.contains(d)));
    let p_total = spec.n_outputs;
    let mut next_acc = 0;
    let mut next_disp = 0;
    let outs: Vec<usize> = (0..p_total)
        .map(|o| {
            if spec.outputs.is_acceleration(o, p_total) {
                next_acc += 1;
                acc_dofs[next_acc - 1]
            } else {
                next_disp += 1;
                others[others.len() - next_disp]
            }
        })
        .collect();
    let n = 2 * q;
    let mut a = Mat::<f64>::zeros(n, n);
    for i in 0..q {
        a[(i, q + i)] = 1.0;
        for j in 0..q {
            a[(q + i, j)] = -kk[(i, j)] / mass[i];
            a[(q + i, q + j)] = -cc[(i, j)] / mass[i];
        }
    }
    let mut b = Mat::<f64>::zeros(n, spec.n_inputs);
    for (j, &dof) in ins.iter().enumerate() {
        b[(q + dof, j)] = 1.0 / mass[dof];
    }
    let p = spec.n_outputs;
    let mut c = Mat::<f64>::zeros(p, n);
    let mut d = Mat::<f64>::zeros(p, spec.n_inputs);
    let mut outputs = Vec::with_capacity(p);
    for (o, &dof) in outs.iter().enumerate() {
        if spec.outputs.is_acceleration(o, p) {
            for j in 0..n {
                c[(o, j)] = a[(q + dof, j)];
            }
            for (jj, &idof) in ins.iter().enumerate() {
                if idof == dof {
                    d[(o, jj)] = 1.0 / mass[dof];
                }
            }
            outputs.push(Channel::new(
                format!("a{}", dof + 1),
                Quantity::Acceleration,
            ));
        } else {
            c[(o, dof)] = 1.0;
            outputs.push(Channel::new(
                format!("x{}", dof + 1),
                Quantity::Displacement,
            ));
        }
    }
    let inputs = ins
        .iter()
        .map(|&dof| Channel::new(format!("f{}", dof + 1), Quantity::Force))
        .collect();
    StateSpace::new(a, b, c, d, inputs, outputs)
}
