//! The loop-closure kernel: every analysis that attaches devices to a plant in the frequency
//! domain (a harmonic response, a sweep, tuning, a robust tuning over rotor speed, the periodic
//! closure's per-harmonic loops) closes its loop here, so that the terminal conversion and the
//! ill-posedness rule have one home.
//!
//! **The loop.** The plant's inputs are split into exogenous loads `w` and device forces `u`, its
//! outputs into performance sensors `z` and device terminals `y`. A device returns its dynamic
//! stiffness, the force `f_A = K(ω) y` it needs to follow the motion of its terminals, and the
//! plant receives `−f_A` on `u`. With `K = blkdiag(K₁ … K_d)` scattered into the loop channels:
//!
//! ```text
//! y = (I + G_yu K)⁻¹ G_yw w,      z = G_zw w − G_zu K y.
//! ```
//!
//! **Terminal quantities.** Devices see terminal *displacement* (or *rotation* for a rotational
//! terminal). A plant output measuring velocity or acceleration (angular velocity, angular
//! acceleration) is converted exactly in the frequency domain,
//! `displacement = velocity/(jω) = acceleration/(jω)²` ([`to_displacement_like`]): the kernel
//! multiplies the terminal rows of `G_yw` and `G_yu` by that factor once, when the blocks are
//! cached ([`LoopCache::new`]), so the reported `y` is in displacement (rotation).
//!
//! **Ill-posed loops.** `I + G_yu K` is refused when its reciprocal condition, measured against
//! its terms, `1/(max(1, ‖G_yu K‖₁) ‖(I + G_yu K)⁻¹‖₁)`, falls below [`ILL_POSED_RCOND`]. The
//! measure catches a single channel that cancels (`G_yu K ≈ −1`), whose own condition number is
//! always 1. `‖(I + G_yu K)⁻¹‖₁` is estimated from the LU factors by Hager's method in Higham's
//! complex form (LAPACK's `zlacn2`): a few solves of size `ny`, no inverse.
//!
//! **Speed.** Blocks are cached per frequency ([`LoopCache`], flat column-major, `G_yw w` and
//! `G_zw w` precomputed per load case); a closure ([`LoopCache::begin`]) scatters each device's
//! K into `I + G_yu K` in `O(ny · Σ n_d²)`, factors it in place and writes `y` and `z` into the
//! caller's [`ClosureScratch`]: no allocation once the scratch has its size.
//!
//! ```
//! use faer::{Mat, c64};
//! use rotorvib_ss::{LoopBlocks, LoopCache, ClosureScratch, Quantity};
//! // A unit mass on a spring k₀ = 4 N/m at ω = 1 rad/s: G = 1/(k₀ − ω²) = 1/3 on every block.
//! let g = |_, _| c64::new(1.0 / 3.0, 0.0);
//! let blocks = LoopBlocks { gzw: Mat::from_fn(1, 1, g), gzu: Mat::from_fn(1, 1, g),
//!                           gyw: Mat::from_fn(1, 1, g), gyu: Mat::from_fn(1, 1, g) };
//! let loads = Mat::from_fn(1, 1, |_, _| c64::new(1.0, 0.0));
//! let cache = LoopCache::new(&blocks, &[Quantity::Displacement], loads.as_ref(), 1.0).unwrap();
//! let mut scratch = ClosureScratch::for_cache(&cache);
//! // A device spring k = 2 N/m: the closed loop is 1/(k₀ + k − ω²) = 1/5.
//! let k = Mat::from_fn(1, 1, |_, _| c64::new(2.0, 0.0));
//! let mut closing = cache.begin(&mut scratch);
//! closing.add_device(k.as_ref(), &[0], &[0]).unwrap();
//! let out = closing.finish().unwrap();
//! assert!((out.z(0)[0] - c64::new(0.2, 0.0)).norm() < 1e-15);
//! ```

use crate::{LoopBlocks, Quantity, SsError};
use faer::{MatRef, c64};

/// Reciprocal condition below which `I + G_yu K` counts as singular (see the module docs for the
/// measure).
pub const ILL_POSED_RCOND: f64 = 1e-13;

const ZERO: c64 = c64 { re: 0.0, im: 0.0 };
const ONE: c64 = c64 { re: 1.0, im: 0.0 };

/// `|v|` without `hypot`'s cost (the hot loop takes hundreds per closure); `hypot` only where the
/// square would overflow or underflow.
#[inline]
fn abs(v: c64) -> f64 {
    let s = v.re * v.re + v.im * v.im;
    if s.is_finite() && s > 1e-290 {
        s.sqrt()
    } else {
        v.norm()
    }
}

/// The displacement-like quantity of a motion quantity's family: [`Quantity::Displacement`] for
/// displacement, velocity and acceleration, [`Quantity::Rotation`] for rotation, angular velocity
/// and angular acceleration.
///
/// # Errors
/// [`SsError::QuantityMismatch`] for a quantity that is not a motion (a force, a signal).
///
/// ```
/// use rotorvib_ss::{Quantity, displacement_like};
/// assert_eq!(displacement_like(Quantity::AngularVelocity).unwrap(), Quantity::Rotation);
/// assert!(displacement_like(Quantity::Force).is_err());
/// ```
pub fn displacement_like(q: Quantity) -> Result<Quantity, SsError> {
    match q {
        Quantity::Displacement | Quantity::Velocity | Quantity::Acceleration => {
            Ok(Quantity::Displacement)
        }
        Quantity::Rotation | Quantity::AngularVelocity | Quantity::AngularAcceleration => {
            Ok(Quantity::Rotation)
        }
        _ => Err(SsError::QuantityMismatch {
            from: q.name(),
            to: "a displacement or rotation",
        }),
    }
}

/// The factor that turns a harmonic phasor of the motion quantity `q` into its displacement
/// (rotation) at `omega_rad_s`: `1` for a displacement, `1/(jω)` for a velocity, `1/(jω)² =
/// −1/ω²` for an acceleration (the same for the rotational family).
///
/// # Errors
/// [`SsError::QuantityMismatch`] for a quantity that is not a motion; [`SsError::PoleOnAxis`]
/// for a velocity or acceleration at ω = 0 (the integration has a pole there);
/// [`SsError::BadFrequency`] for a non-finite ω.
///
/// ```
/// use rotorvib_ss::{Quantity, to_displacement_like};
/// let f = to_displacement_like(Quantity::AngularAcceleration, 2.0).unwrap();
/// assert!((f.re + 0.25).abs() < 1e-15 && f.im.abs() < 1e-15); // 1/(j2)² = −1/4
/// ```
pub fn to_displacement_like(q: Quantity, omega_rad_s: f64) -> Result<c64, SsError> {
    q.conversion_factor(displacement_like(q)?, omega_rad_s)
}

/// The loop blocks of one frequency laid out for the closure (column-major, flat): `G_yu`
/// (ny × nu) and `G_zu` (nz × nu), and per load case `G_yw w` (ny) and `G_zw w` (nz). Terminal
/// rows are in displacement (rotation).
#[derive(Debug, Clone, PartialEq)]
pub struct LoopCache {
    omega_rad_s: f64,
    ny: usize,
    nu: usize,
    nz: usize,
    nc: usize,
    gyu: Vec<c64>,
    gzu: Vec<c64>,
    gyw_w: Vec<c64>,
    gzw_w: Vec<c64>,
}

impl LoopCache {
    /// Caches `blocks` at `omega_rad_s` for the load cases in the columns of `loads` (nw × nc),
    /// converting each terminal row `i` from `terminals[i]` (the quantity the plant output
    /// measures) to displacement (rotation) by [`to_displacement_like`].
    ///
    /// # Errors
    /// [`SsError::Incompatible`] for blocks of inconsistent shapes, a `terminals` list of the
    /// wrong length or loads with the wrong row count; the errors of [`to_displacement_like`].
    pub fn new(
        blocks: &LoopBlocks,
        terminals: &[Quantity],
        loads: MatRef<'_, c64>,
        omega_rad_s: f64,
    ) -> Result<Self, SsError> {
        let factors = terminals
            .iter()
            .map(|&q| to_displacement_like(q, omega_rad_s))
            .collect::<Result<Vec<_>, _>>()?;
        Self::with_row_factors(blocks, &factors, loads, omega_rad_s)
    }

    /// As [`LoopCache::new`] for blocks whose terminal rows are already in displacement
    /// (rotation).
    ///
    /// # Errors
    /// [`SsError::Incompatible`] for inconsistent shapes.
    pub fn from_displacement_blocks(
        blocks: &LoopBlocks,
        loads: MatRef<'_, c64>,
        omega_rad_s: f64,
    ) -> Result<Self, SsError> {
        let ones = vec![ONE; blocks.gyu.nrows()];
        Self::with_row_factors(blocks, &ones, loads, omega_rad_s)
    }

    fn with_row_factors(
        blocks: &LoopBlocks,
        factors: &[c64],
        loads: MatRef<'_, c64>,
        omega_rad_s: f64,
    ) -> Result<Self, SsError> {
        let (nz, nw) = (blocks.gzw.nrows(), blocks.gzw.ncols());
        let (ny, nu) = (blocks.gyu.nrows(), blocks.gyu.ncols());
        let nc = loads.ncols();
        let consistent = blocks.gzu.nrows() == nz
            && blocks.gzu.ncols() == nu
            && blocks.gyw.nrows() == ny
            && blocks.gyw.ncols() == nw
            && factors.len() == ny
            && loads.nrows() == nw;
        if !consistent {
            return Err(SsError::Incompatible {
                reason: format!(
                    "loop closure: G_zw {nz}x{nw}, G_zu {}x{}, G_yw {}x{}, G_yu {ny}x{nu}, \
                     {} terminal quantities, loads {}x{nc}",
                    blocks.gzu.nrows(),
                    blocks.gzu.ncols(),
                    blocks.gyw.nrows(),
                    blocks.gyw.ncols(),
                    factors.len(),
                    loads.nrows()
                ),
            });
        }
        if !omega_rad_s.is_finite() {
            return Err(SsError::BadFrequency { omega_rad_s });
        }
        let mut gyu = vec![ZERO; ny * nu];
        for j in 0..nu {
            for i in 0..ny {
                gyu[j * ny + i] = blocks.gyu[(i, j)] * factors[i];
            }
        }
        let mut gzu = vec![ZERO; nz * nu];
        for j in 0..nu {
            for i in 0..nz {
                gzu[j * nz + i] = blocks.gzu[(i, j)];
            }
        }
        let mut gyw_w = vec![ZERO; ny * nc];
        let mut gzw_w = vec![ZERO; nz * nc];
        for c in 0..nc {
            for l in 0..nw {
                let wl = loads[(l, c)];
                if wl == ZERO {
                    continue;
                }
                for i in 0..ny {
                    gyw_w[c * ny + i] += blocks.gyw[(i, l)] * factors[i] * wl;
                }
                for i in 0..nz {
                    gzw_w[c * nz + i] += blocks.gzw[(i, l)] * wl;
                }
            }
        }
        Ok(LoopCache {
            omega_rad_s,
            ny,
            nu,
            nz,
            nc,
            gyu,
            gzu,
            gyw_w,
            gzw_w,
        })
    }

    /// The frequency, rad/s.
    pub fn omega_rad_s(&self) -> f64 {
        self.omega_rad_s
    }

    /// Device terminal channels `ny`.
    pub fn n_terminals(&self) -> usize {
        self.ny
    }

    /// Device force channels `nu`.
    pub fn n_forces(&self) -> usize {
        self.nu
    }

    /// Performance outputs `nz`.
    pub fn n_outputs(&self) -> usize {
        self.nz
    }

    /// Load cases `nc`.
    pub fn n_cases(&self) -> usize {
        self.nc
    }

    /// The open-loop performance outputs `G_zw w` of case `c` (nz).
    ///
    /// # Panics
    /// If `c` is not a case index (a programming error).
    pub fn open_z(&self, c: usize) -> &[c64] {
        &self.gzw_w[c * self.nz..(c + 1) * self.nz]
    }

    /// The open-loop terminal displacements `G_yw w` of case `c` (ny).
    ///
    /// # Panics
    /// If `c` is not a case index (a programming error).
    pub fn open_y(&self, c: usize) -> &[c64] {
        &self.gyw_w[c * self.ny..(c + 1) * self.ny]
    }

    /// Starts a closure on these blocks with the caller's scratch (resized if it was made for
    /// other sizes; no allocation when it already fits): `K = 0` until devices are added.
    pub fn begin<'a>(&'a self, scratch: &'a mut ClosureScratch) -> Closing<'a> {
        scratch.fit(self);
        let ny = self.ny;
        scratch.lhs.iter_mut().for_each(|v| *v = ZERO);
        for i in 0..ny {
            scratch.lhs[i * ny + i] = ONE;
        }
        scratch.k.iter_mut().for_each(|v| *v = ZERO);
        Closing {
            cache: self,
            s: scratch,
            any: false,
        }
    }
}

/// Working memory of a closure, reused across evaluations (one per thread).
#[derive(Debug, Clone, Default)]
pub struct ClosureScratch {
    lhs: Vec<c64>,
    piv: Vec<usize>,
    k: Vec<c64>,
    y: Vec<c64>,
    ky: Vec<c64>,
    z: Vec<c64>,
    est: [Vec<c64>; 2],
}

impl ClosureScratch {
    /// Scratch sized for `cache`.
    pub fn for_cache(cache: &LoopCache) -> Self {
        let mut s = ClosureScratch::default();
        s.fit(cache);
        s
    }

    fn fit(&mut self, c: &LoopCache) {
        let (ny, nu, nz, nc) = (c.ny, c.nu, c.nz, c.nc);
        self.lhs.resize(ny * ny, ZERO);
        self.piv.resize(ny, 0);
        self.k.resize(nu * ny, ZERO);
        self.y.resize(ny * nc, ZERO);
        self.ky.resize(nu, ZERO);
        self.z.resize(nz * nc, ZERO);
        for e in &mut self.est {
            e.resize(ny, ZERO);
        }
    }
}

/// A closure in progress: devices are added one by one, then [`Closing::finish`] solves.
#[derive(Debug)]
pub struct Closing<'a> {
    cache: &'a LoopCache,
    s: &'a mut ClosureScratch,
    any: bool,
}

impl<'a> Closing<'a> {
    /// Adds a device's dynamic stiffness `k` (n_f × n_t, N/m or the rotational unit), its
    /// columns tied to the terminal channels `terminals` (positions in y) and its rows to the
    /// force channels `forces` (positions in u): `K[forces[a], terminals[b]] += k[a, b]`.
    /// Several devices may share a channel; their contributions add.
    ///
    /// # Errors
    /// [`SsError::Incompatible`] if `k`'s shape does not match the tie lists or a position is
    /// out of range.
    pub fn add_device(
        &mut self,
        k: MatRef<'_, c64>,
        terminals: &[usize],
        forces: &[usize],
    ) -> Result<(), SsError> {
        let (ny, nu) = (self.cache.ny, self.cache.nu);
        if k.nrows() != forces.len()
            || k.ncols() != terminals.len()
            || terminals.iter().any(|&t| t >= ny)
            || forces.iter().any(|&f| f >= nu)
        {
            return Err(SsError::Incompatible {
                reason: format!(
                    "loop closure: a {}x{} device tied to {} force and {} terminal channels \
                     (the loop has {nu} and {ny})",
                    k.nrows(),
                    k.ncols(),
                    forces.len(),
                    terminals.len()
                ),
            });
        }
        let s = &mut *self.s;
        let gyu = &self.cache.gyu;
        for (b, &yb) in terminals.iter().enumerate() {
            let col = &mut s.lhs[yb * ny..(yb + 1) * ny];
            for (a, &ua) in forces.iter().enumerate() {
                let kab = k[(a, b)];
                if kab == ZERO {
                    continue;
                }
                s.k[yb * nu + ua] += kab;
                let g = &gyu[ua * ny..(ua + 1) * ny];
                for (c, gi) in col.iter_mut().zip(g) {
                    *c += gi * kab;
                }
            }
        }
        self.any = true;
        Ok(())
    }

    /// Solves the loop: `y = (I + G_yu K)⁻¹ G_yw w` and `z = G_zw w − G_zu K y` for every case.
    ///
    /// # Errors
    /// [`SsError::IllPosedLoop`] (with ω and the measured reciprocal condition) when `I + G_yu K`
    /// nearly cancels (see the module docs), or holds a non-finite entry.
    pub fn finish(self) -> Result<ClosedView<'a>, SsError> {
        let Closing { cache, s, any } = self;
        let (ny, nu, nz, nc) = (cache.ny, cache.nu, cache.nz, cache.nc);
        if !any || ny == 0 {
            s.y.copy_from_slice(&cache.gyw_w);
            s.z.copy_from_slice(&cache.gzw_w);
            return Ok(ClosedView {
                z: &s.z,
                y: &s.y,
                nz,
                ny,
                rcond: 1.0,
            });
        }
        // ‖G_yu K‖₁ before the factorisation overwrites the matrix: exact for one channel,
        // otherwise bounded above by the sums of |Re| + |Im| (within √2), which only makes the
        // test stricter by that factor.
        let gk_norm = if ny == 1 {
            abs(s.lhs[0] - ONE)
        } else {
            (0..ny)
                .map(|j| {
                    s.lhs[j * ny..(j + 1) * ny]
                        .iter()
                        .enumerate()
                        .map(|(i, v)| {
                            let v = if i == j { v - ONE } else { *v };
                            v.re.abs() + v.im.abs()
                        })
                        .sum::<f64>()
                })
                .fold(0.0, f64::max)
        };
        let omega_rad_s = cache.omega_rad_s;
        let ill = |rcond: f64| SsError::IllPosedLoop { omega_rad_s, rcond };
        if !(gk_norm.is_finite() && lu_in_place(&mut s.lhs, ny, &mut s.piv)) {
            return Err(ill(0.0));
        }
        let scale = gk_norm.max(1.0);
        // A cheap upper bound of ‖(I + G_yu K)⁻¹‖₁ from the factors certifies almost every loop;
        // only a loop it cannot certify pays for the estimate.
        let bound = inverse_norm_bound(&s.lhs, ny);
        let rcond = if ny > 1 && scale * bound <= 1.0 / ILL_POSED_RCOND {
            1.0 / (scale * bound)
        } else {
            1.0 / (scale * inverse_norm_estimate(&s.lhs, ny, &s.piv, &mut s.est))
        };
        let rcond = if rcond.is_finite() { rcond } else { 0.0 };
        if rcond < ILL_POSED_RCOND {
            return Err(ill(rcond));
        }
        s.y.copy_from_slice(&cache.gyw_w);
        s.z.copy_from_slice(&cache.gzw_w);
        for c in 0..nc {
            let y = &mut s.y[c * ny..(c + 1) * ny];
            lu_solve(&s.lhs, ny, &s.piv, y);
            // ky = K y, then z −= G_zu ky.
            s.ky.iter_mut().for_each(|v| *v = ZERO);
            for (b, &yb) in y.iter().enumerate() {
                if yb == ZERO {
                    continue;
                }
                for (kv, kab) in s.ky.iter_mut().zip(&s.k[b * nu..(b + 1) * nu]) {
                    *kv += kab * yb;
                }
            }
            let z = &mut s.z[c * nz..(c + 1) * nz];
            for (j, &f) in s.ky.iter().enumerate() {
                if f == ZERO {
                    continue;
                }
                for (zi, gi) in z.iter_mut().zip(&cache.gzu[j * nz..(j + 1) * nz]) {
                    *zi -= gi * f;
                }
            }
        }
        Ok(ClosedView {
            z: &s.z,
            y: &s.y,
            nz,
            ny,
            rcond,
        })
    }
}

/// The closed-loop response written into the scratch.
#[derive(Debug, Clone, Copy)]
pub struct ClosedView<'a> {
    z: &'a [c64],
    y: &'a [c64],
    nz: usize,
    ny: usize,
    rcond: f64,
}

impl<'a> ClosedView<'a> {
    /// Performance outputs `z` of case `c` (nz).
    ///
    /// # Panics
    /// If `c` is not a case index (a programming error).
    pub fn z(&self, c: usize) -> &'a [c64] {
        &self.z[c * self.nz..(c + 1) * self.nz]
    }

    /// Terminal displacements (rotations) `y` of case `c` (ny).
    ///
    /// # Panics
    /// If `c` is not a case index (a programming error).
    pub fn y(&self, c: usize) -> &'a [c64] {
        &self.y[c * self.ny..(c + 1) * self.ny]
    }

    /// All performance outputs, case after case (nz · nc).
    pub fn z_all(&self) -> &'a [c64] {
        self.z
    }

    /// The loop's reciprocal condition measured against its terms (1 without devices).
    pub fn rcond(&self) -> f64 {
        self.rcond
    }
}

/// In-place LU with partial pivoting of the column-major n × n matrix `a` (L unit lower, U upper,
/// both in `a`, the diagonal holding `1/U_kk` so that solves multiply instead of divide); `false`
/// if a pivot is exactly zero or not finite.
fn lu_in_place(a: &mut [c64], n: usize, piv: &mut [usize]) -> bool {
    for k in 0..n {
        let mut p = k;
        let mut best = a[k * n + k].norm_sqr();
        for i in k + 1..n {
            let v = a[k * n + i].norm_sqr();
            if v > best {
                best = v;
                p = i;
            }
        }
        piv[k] = p;
        if !(best > 0.0 && best.is_finite()) {
            return false;
        }
        if p != k {
            for j in 0..n {
                a.swap(j * n + k, j * n + p);
            }
        }
        let inv = ONE / a[k * n + k];
        a[k * n + k] = inv;
        for i in k + 1..n {
            a[k * n + i] *= inv;
        }
        for j in k + 1..n {
            let akj = a[j * n + k];
            if akj == ZERO {
                continue;
            }
            let (left, right) = a.split_at_mut(j * n);
            let lk = &left[k * n..k * n + n];
            let cj = &mut right[..n];
            for i in k + 1..n {
                cj[i] -= lk[i] * akj;
            }
        }
    }
    true
}

/// Solves `A x = b` with the factors of [`lu_in_place`], overwriting `b`.
fn lu_solve(lu: &[c64], n: usize, piv: &[usize], b: &mut [c64]) {
    for k in 0..n {
        b.swap(k, piv[k]);
    }
    for k in 0..n {
        let bk = b[k];
        if bk == ZERO {
            continue;
        }
        for i in k + 1..n {
            b[i] -= lu[k * n + i] * bk;
        }
    }
    for k in (0..n).rev() {
        b[k] *= lu[k * n + k];
        let bk = b[k];
        for i in 0..k {
            b[i] -= lu[k * n + i] * bk;
        }
    }
}

/// Solves `Aᴴ x = b` with the factors of [`lu_in_place`] (`PA = LU`, so `Aᴴ = Uᴴ Lᴴ P`),
/// overwriting `b`.
fn lu_solve_adjoint(lu: &[c64], n: usize, piv: &[usize], b: &mut [c64]) {
    // Uᴴ t = b (forward).
    for k in 0..n {
        let mut acc = b[k];
        for i in 0..k {
            acc -= lu[k * n + i].conj() * b[i];
        }
        b[k] = acc * lu[k * n + k].conj();
    }
    // Lᴴ s = t (backward, unit diagonal).
    for k in (0..n).rev() {
        let mut acc = b[k];
        for i in k + 1..n {
            acc -= lu[k * n + i].conj() * b[i];
        }
        b[k] = acc;
    }
    // x = Pᵀ s: undo the row swaps in reverse order.
    for k in (0..n).rev() {
        b.swap(k, piv[k]);
    }
}

/// An upper bound of `‖A⁻¹‖₁` from the LU factors of A: `‖U⁻¹‖₁ ‖L⁻¹‖₁`, each bounded by its
/// comparison matrix (`|T⁻¹| ≤ M(T)⁻¹` elementwise for a triangular T, M(T) with `|t_ii|` on the
/// diagonal and `−|t_ij|` off it), moduli bounded by `|Re| + |Im|`: two real triangular solves,
/// no square root. Pessimistic for badly scaled factors, never below the norm; a loop of more
/// than 64 channels gets `∞` and takes the estimate.
fn inverse_norm_bound(lu: &[c64], n: usize) -> f64 {
    let l1 = |v: c64| v.re.abs() + v.im.abs();
    // M(U)ᵀ x = e: x_j = (1 + Σ_{i<j} |u_ij| x_i) / |u_jj|; the diagonal holds 1/u_jj, and
    // 1/|u_jj| = |1/u_jj| ≤ l1(1/u_jj).
    let (mut u_norm, mut l_norm) = (0.0_f64, 0.0_f64);
    let mut x = [0.0_f64; 64];
    if n > x.len() {
        return f64::INFINITY;
    }
    for j in 0..n {
        let col = &lu[j * n..j * n + n];
        let acc: f64 = 1.0 + (0..j).map(|i| l1(col[i]) * x[i]).sum::<f64>();
        x[j] = acc * l1(col[j]);
        u_norm = u_norm.max(x[j]);
    }
    // M(L)ᵀ y = e (unit diagonal): y_j = 1 + Σ_{i>j} |l_ij| y_i, backwards.
    for j in (0..n).rev() {
        let col = &lu[j * n..j * n + n];
        let acc: f64 = 1.0 + (j + 1..n).map(|i| l1(col[i]) * x[i]).sum::<f64>();
        x[j] = acc;
        l_norm = l_norm.max(acc);
    }
    u_norm * l_norm
}

/// Estimates `‖A⁻¹‖₁` from the LU factors of A (Hager's method, Higham's complex version with
/// his alternative lower bound, as LAPACK's `zlacn2`). Exact for n = 1; a lower bound that is
/// almost always within a small factor of the true norm.
fn inverse_norm_estimate(lu: &[c64], n: usize, piv: &[usize], work: &mut [Vec<c64>; 2]) -> f64 {
    let norm1 = |v: &[c64]| v.iter().map(|x| abs(*x)).sum::<f64>();
    if n == 1 {
        return abs(lu[0]);
    }
    let [x, z] = work;
    let inv_n = 1.0 / n as f64;
    x.iter_mut().for_each(|v| *v = c64::new(inv_n, 0.0));
    lu_solve(lu, n, piv, x);
    let mut est = norm1(x);
    let mut last_j = usize::MAX;
    for _ in 0..5 {
        // z = A⁻ᴴ sign(x); the next trial vector is e_j at the largest |z_j|.
        for (zi, xi) in z.iter_mut().zip(x.iter()) {
            let a = abs(*xi);
            *zi = if a > 0.0 { xi / a } else { ONE };
        }
        lu_solve_adjoint(lu, n, piv, z);
        let (j, zmax) = z
            .iter()
            .enumerate()
            .map(|(i, v)| (i, v.norm_sqr()))
            .fold((0, -1.0), |best, c| if c.1 > best.1 { c } else { best });
        if j == last_j {
            break;
        }
        last_j = j;
        x.iter_mut().for_each(|v| *v = ZERO);
        x[j] = ONE;
        lu_solve(lu, n, piv, x);
        let e = norm1(x);
        if e <= est || !zmax.is_finite() {
            est = est.max(e);
            break;
        }
        est = e;
    }
    // Higham's alternative: b_i = (−1)^i (1 + i/(n − 1)) catches matrices the iteration misses.
    for (i, v) in x.iter_mut().enumerate() {
        let s = if i % 2 == 0 { 1.0 } else { -1.0 };
        *v = c64::new(s * (1.0 + i as f64 / (n - 1) as f64), 0.0);
    }
    lu_solve(lu, n, piv, x);
    est.max(2.0 * norm1(x) / (3.0 * n as f64))
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;
    use faer::linalg::solvers::DenseSolveCore;

    fn lu_of(a: &Mat<c64>) -> (Vec<c64>, Vec<usize>) {
        let n = a.nrows();
        let mut lu: Vec<c64> = (0..n * n).map(|t| a[(t % n, t / n)]).collect();
        let mut piv = vec![0; n];
        assert!(lu_in_place(&mut lu, n, &mut piv));
        (lu, piv)
    }

    fn test_matrix(n: usize) -> Mat<c64> {
        Mat::from_fn(n, n, |i, j| {
            let t = (i * 7 + j * 3) as f64;
            c64::new(
                (t * 0.37).sin() + if i == j { 0.5 } else { 0.0 },
                (t * 0.11).cos(),
            )
        })
    }

    #[test]
    fn solves_and_adjoint_solves_reconstruct() {
        let n = 6;
        let a = test_matrix(n);
        let (lu, piv) = lu_of(&a);
        let x: Vec<c64> = (0..n).map(|i| c64::new(i as f64, 1.0 - i as f64)).collect();
        let mut b: Vec<c64> = (0..n)
            .map(|i| (0..n).map(|j| a[(i, j)] * x[j]).sum())
            .collect();
        lu_solve(&lu, n, &piv, &mut b);
        let mut bh: Vec<c64> = (0..n)
            .map(|i| (0..n).map(|j| a[(j, i)].conj() * x[j]).sum())
            .collect();
        lu_solve_adjoint(&lu, n, &piv, &mut bh);
        for i in 0..n {
            assert!((b[i] - x[i]).norm() < 1e-12, "solve {i}");
            assert!((bh[i] - x[i]).norm() < 1e-12, "adjoint solve {i}");
        }
    }

    #[test]
    fn inverse_norm_estimate_matches_explicit_inverse() {
        for n in [2, 3, 5, 10] {
            let a = test_matrix(n);
            let inv = a.as_ref().partial_piv_lu().inverse();
            let exact = (0..n)
                .map(|j| (0..n).map(|i| inv[(i, j)].norm()).sum::<f64>())
                .fold(0.0, f64::max);
            let (lu, piv) = lu_of(&a);
            let mut work = [vec![ZERO; n], vec![ZERO; n]];
            let est = inverse_norm_estimate(&lu, n, &piv, &mut work);
            // A lower bound, and on these matrices within 10 % of the norm.
            assert!(
                est <= exact * (1.0 + 1e-12) && est >= 0.9 * exact,
                "n = {n}: {est} vs {exact}"
            );
        }
    }
}
