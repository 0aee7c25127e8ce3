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
