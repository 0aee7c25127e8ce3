//! Optimal harmonic control for rotorvib: the T-matrix method of higher-harmonic control and of
//! active control of structural response (ACSR), after W. Johnson, NASA TP-1996 (1982).
//!
//! At one load frequency (N_b/rev) the sensor phasors z (p of them) respond linearly to the
//! actuator force phasors u (m of them):
//!
//! z = z₀ + T u,  T = ∂z/∂u ∈ ℂ^{p×m},
//!
//! with z₀ the response without control (every passive device and occupant already closed on the
//! plant). The cost is J(u) = zᴴ W z + uᴴ R_u u with W = diag(wᵢ) ≥ 0 over the sensors (the
//! performance weights, ISO 2631-1 weighting included) and R_u = diag(rⱼ) ≥ 0 over the actuators
//! (an effort weight of its own, in 1/N² times the unit of J). Writing H = TᴴWT + R_u and
//! b = TᴴW z₀, J(u) = uᴴHu + 2 Re(bᴴu) + z₀ᴴWz₀, and
//!
//! - the optimum ([`ControlProblem::optimum`]) is u* = −H⁻¹b, J* = z₀ᴴWz₀ − bᴴH⁻¹b;
//! - the classical iterative update ([`ControlProblem::iterate`]) with an estimate T̂ of T,
//!   u_{k+1} = u_k − β Ĥ⁻¹(T̂ᴴW z_k + R_u u_k), Ĥ = T̂ᴴWT̂ + R_u, z_k = z₀ + T u_k, is the affine
//!   map u_{k+1} = M u_k − βĤ⁻¹T̂ᴴW z₀ with M = I − βĤ⁻¹(T̂ᴴWT + R_u): it converges for every
//!   start exactly when the spectral radius ρ(M) < 1, to the fixed point
//!   (T̂ᴴWT + R_u) u = −T̂ᴴW z₀, which is u* only when T̂ = T;
//! - the best forces within amplitude limits |uⱼ| ≤ Fⱼ ([`ControlProblem::limited_optimum`]) solve
//!   a convex quadratic program with one disk constraint per actuator, by projected Newton ascent
//!   on its Lagrange dual (see that method).
//!
//! Actuators ([`ActuatorLag`]) deliver the force H(jω)·u for a command u: ideal (H = 1), a
//! first-order lag H = 1/(1 + jω/ω_c) or a second-order one H = ω_n²/(ω_n² − ω² + 2jζω_nω).
//! The mechanical power of a force phasor F on a relative velocity V ([`actuator_power`]) is
//! p(t) = Re(F e^{jωt}) Re(V e^{jωt}) = ½Re(F V̄) + ½Re(F V e^{2jωt}): its mean ½Re(F V̄) and its
//! peak magnitude ½(|Re(F V̄)| + |F||V|), W.
//!
//! **Not here.** This crate knows nothing of plants, devices or files: T and z₀ arrive as complex
//! matrices (rotorvib-assembly computes them from the closed loop). A periodic device makes the
//! response real-linear in u (z depends on u and ū): such a T is not complex-linear and is not
//! accepted here; the caller refuses such sets.

#![deny(missing_docs)]

use faer::linalg::solvers::Solve;
use faer::{Mat, Side, c64};
use thiserror::Error;

/// A control problem that cannot be posed or solved.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ControlError {
    /// Matrix and vector sizes disagree.
    #[error("{what}: expected {expected} entries, got {got}")]
    Shape {
        /// Which operand.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// A weight is negative or not finite, or a phasor is not finite.
    #[error("{what} entry {index} is {value}: it must be finite{}", if *.nonnegative { " and ≥ 0" } else { "" })]
    Value {
        /// Which operand.
        what: &'static str,
        /// The entry.
        index: usize,
        /// Its value (the modulus for a complex entry).
        value: f64,
        /// Whether the entry must be non-negative.
        nonnegative: bool,
    },
    /// TᴴWT + R_u is not positive definite: some combination of actuators moves no weighted
    /// sensor and costs no effort, so the optimum is not unique.
    #[error(
        "the control problem is singular: TᴴWT + R_u is not positive definite (an actuator, or a combination of them, moves no weighted sensor and has no effort weight); give the actuators an effort weight"
    )]
    Singular,
    /// The limited optimum did not converge.
    #[error(
        "the limited optimum did not converge in {iterations} Newton steps (KKT residual {residual:.3e})"
    )]
    NotConverged {
        /// Steps taken.
        iterations: usize,
        /// The last relative KKT residual.
        residual: f64,
    },
}

/// The dynamics from an actuator's force command to the force it delivers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ActuatorLag {
    /// The delivered force equals the command.
    Ideal,
    /// H(jω) = 1/(1 + jω/ω_c).
    FirstOrder {
        /// Corner frequency ω_c, rad/s (> 0).
        corner_rad_s: f64,
    },
    /// H(jω) = ω_n²/(ω_n² − ω² + 2jζω_nω).
    SecondOrder {
        /// Natural frequency ω_n, rad/s (> 0).
        natural_rad_s: f64,
        /// Damping ratio ζ (> 0).
        damping_ratio: f64,
    },
}

impl ActuatorLag {
    /// H(jω): delivered force per unit command at ω (rad/s).
    ///
    /// ```
    /// use rotorvib_control::ActuatorLag;
    /// let h = ActuatorLag::FirstOrder { corner_rad_s: 10.0 }.gain(10.0);
    /// assert!((h.norm() - 0.5f64.sqrt()).abs() < 1e-15); // −3 dB at the corner
    /// ```
    pub fn gain(&self, omega_rad_s: f64) -> c64 {
        match *self {
            ActuatorLag::Ideal => c64::new(1.0, 0.0),
            ActuatorLag::FirstOrder { corner_rad_s } => {
                c64::new(1.0, 0.0) / c64::new(1.0, omega_rad_s / corner_rad_s)
            }
            ActuatorLag::SecondOrder {
                natural_rad_s: wn,
                damping_ratio: z,
            } => {
                c64::new(wn * wn, 0.0)
                    / c64::new(
                        wn * wn - omega_rad_s * omega_rad_s,
                        2.0 * z * wn * omega_rad_s,
                    )
            }
        }
    }

    /// A state-space realization `(A, B, C, D)` of H(s), single input (the command, N) and single
    /// output (the delivered force, N), for closed-loop poles: ideal `D = 1` with no state; the
    /// first-order lag `ẋ = −ω_c x + ω_c u`, `f = x`; the second-order lag
    /// `ẍ + 2ζω_n ẋ + ω_n² x = ω_n² u`, `f = x`, with states `[x, ẋ]`. Its frequency response
    /// `C (jωI − A)⁻¹ B + D` is [`ActuatorLag::gain`].
    ///
    /// ```
    /// use rotorvib_control::ActuatorLag;
    /// let [a, b, c, d] = ActuatorLag::FirstOrder { corner_rad_s: 10.0 }.realization();
    /// assert_eq!((a[(0, 0)], b[(0, 0)], c[(0, 0)], d[(0, 0)]), (-10.0, 10.0, 1.0, 0.0));
    /// ```
    pub fn realization(&self) -> [Mat<f64>; 4] {
        match *self {
            ActuatorLag::Ideal => [
                Mat::zeros(0, 0),
                Mat::zeros(0, 1),
                Mat::zeros(1, 0),
                Mat::from_fn(1, 1, |_, _| 1.0),
            ],
            ActuatorLag::FirstOrder { corner_rad_s: wc } => [
                Mat::from_fn(1, 1, |_, _| -wc),
                Mat::from_fn(1, 1, |_, _| wc),
                Mat::from_fn(1, 1, |_, _| 1.0),
                Mat::zeros(1, 1),
            ],
            ActuatorLag::SecondOrder {
                natural_rad_s: wn,
                damping_ratio: z,
            } => {
                let mut a = Mat::zeros(2, 2);
                a[(0, 1)] = 1.0;
                a[(1, 0)] = -wn * wn;
                a[(1, 1)] = -2.0 * z * wn;
                let mut b = Mat::zeros(2, 1);
                b[(1, 0)] = wn * wn;
                let mut c = Mat::zeros(1, 2);
                c[(0, 0)] = 1.0;
                [a, b, c, Mat::zeros(1, 1)]
            }
        }
    }
}

/// The mechanical power of the force phasor `force` (N) acting on the relative velocity phasor
/// `velocity` (m/s): `(mean, peak)` = (½Re(F V̄), ½(|Re(F V̄)| + |F||V|)), W.
///
/// ```
/// use faer::c64;
/// let (mean, peak) = rotorvib_control::actuator_power(c64::new(2.0, 0.0), c64::new(0.0, 3.0));
/// assert!(mean.abs() < 1e-15 && (peak - 3.0).abs() < 1e-15); // in quadrature: no mean power
/// ```
pub fn actuator_power(force: c64, velocity: c64) -> (f64, f64) {
    let mean = 0.5 * (force * velocity.conj()).re;
    (mean, mean.abs() + 0.5 * force.norm() * velocity.norm())
}

/// The value of the cost J(u) = zᴴWz + uᴴR_u u, split into its two terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cost {
    /// zᴴWz.
    pub output: f64,
    /// uᴴR_u u.
    pub effort: f64,
}

impl Cost {
    /// J = zᴴWz + uᴴR_u u.
    pub fn total(&self) -> f64 {
        self.output + self.effort
    }
}

/// An optimum: the forces, the response they give and the cost.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// Actuator force phasors u, N (peak).
    pub u: Vec<c64>,
    /// Sensor phasors z = z₀ + Tu.
    pub z: Vec<c64>,
    /// J(u).
    pub cost: Cost,
}

/// The best forces within amplitude limits, with their Lagrange multipliers.
#[derive(Debug, Clone, PartialEq)]
pub struct LimitedSolution {
    /// The constrained optimum.
    pub solution: Solution,
    /// Per actuator whether its limit is active (|uⱼ| = Fⱼ).
    pub active: Vec<bool>,
    /// The multipliers μⱼ ≥ 0 of |uⱼ|² ≤ Fⱼ² (zero where inactive).
    pub multipliers: Vec<f64>,
    /// Dual Newton steps taken (0 when the unconstrained optimum is within the limits).
    pub iterations: usize,
}

/// The classical iterative update run from u₀ = 0.
#[derive(Debug, Clone, PartialEq)]
pub struct Iteration {
    /// The step gain β.
    pub beta: f64,
    /// ρ(I − βĤ⁻¹(T̂ᴴWT + R_u)): the update converges for every start exactly when ρ < 1.
    pub spectral_radius: f64,
    /// J(u_k) for k = 0…steps.
    pub history: Vec<f64>,
    /// The last iterate.
    pub u: Vec<c64>,
    /// The fixed point (T̂ᴴWT + R_u) u = −T̂ᴴWz₀, when that matrix is invertible.
    pub fixed_point: Option<Vec<c64>>,
}

/// One harmonic control problem: T (p × m), z₀ (p), W = diag(w) (p) and R_u = diag(r) (m).
#[derive(Debug, Clone)]
pub struct ControlProblem {
    t: Mat<c64>,
    z0: Vec<c64>,
    w: Vec<f64>,
    r_u: Vec<f64>,
}

fn check_finite(what: &'static str, v: &[c64]) -> Result<(), ControlError> {
    match v
        .iter()
        .position(|x| !(x.re.is_finite() && x.im.is_finite()))
    {
        Some(index) => Err(ControlError::Value {
            what,
            index,
            value: v[index].norm(),
            nonnegative: false,
        }),
        None => Ok(()),
    }
}

fn check_weights(what: &'static str, v: &[f64]) -> Result<(), ControlError> {
    match v.iter().position(|x| !(x.is_finite() && *x >= 0.0)) {
        Some(index) => Err(ControlError::Value {
            what,
            index,
            value: v[index],
            nonnegative: true,
        }),
        None => Ok(()),
    }
}

fn shape(what: &'static str, expected: usize, got: usize) -> Result<(), ControlError> {
    if expected == got {
        Ok(())
    } else {
        Err(ControlError::Shape {
            what,
            expected,
            got,
        })
    }
}

impl ControlProblem {
    /// The problem of the sensitivity `t` (p × m), the uncontrolled response `z0` (p), the
    /// sensor weights `w` (p, ≥ 0) and the actuator effort weights `r_u` (m, ≥ 0, 1/N² times the
    /// unit of J).
    ///
    /// # Errors
    /// [`ControlError::Shape`] for sizes that disagree, [`ControlError::Value`] for a weight < 0
    /// or a non-finite entry.
    ///
    /// # Example
    /// One sensor, one actuator: z = z₀ + T u with T = 2, z₀ = 1 and no effort weight, so u* = −½.
    /// ```
    /// use faer::{Mat, c64};
    /// use rotorvib_control::ControlProblem;
    /// let t = Mat::from_fn(1, 1, |_, _| c64::new(2.0, 0.0));
    /// let p = ControlProblem::new(t, vec![c64::new(1.0, 0.0)], vec![1.0], vec![0.0]).unwrap();
    /// let s = p.optimum().unwrap();
    /// assert!((s.u[0] - c64::new(-0.5, 0.0)).norm() < 1e-15);
    /// assert!(s.cost.total().abs() < 1e-15);
    /// ```
    pub fn new(
        t: Mat<c64>,
        z0: Vec<c64>,
        w: Vec<f64>,
        r_u: Vec<f64>,
    ) -> Result<Self, ControlError> {
        shape("z0", t.nrows(), z0.len())?;
        shape("sensor weights", t.nrows(), w.len())?;
        shape("effort weights", t.ncols(), r_u.len())?;
        let tv: Vec<c64> = (0..t.ncols())
            .flat_map(|j| (0..t.nrows()).map(move |i| (i, j)))
            .map(|(i, j)| t[(i, j)])
            .collect();
        check_finite("T", &tv)?;
        check_finite("z0", &z0)?;
        check_weights("sensor weights", &w)?;
        check_weights("effort weights", &r_u)?;
        Ok(ControlProblem { t, z0, w, r_u })
    }

    /// Number of sensors p.
    pub fn n_sensors(&self) -> usize {
        self.t.nrows()
    }

    /// Number of actuators m.
    pub fn n_actuators(&self) -> usize {
        self.t.ncols()
    }

    /// T.
    pub fn t(&self) -> &Mat<c64> {
        &self.t
    }

    /// z₀.
    pub fn z0(&self) -> &[c64] {
        &self.z0
    }

    /// z = z₀ + T u.
    ///
    /// # Panics
    /// If `u` does not have m entries (a programming error).
    pub fn response(&self, u: &[c64]) -> Vec<c64> {
        assert_eq!(u.len(), self.n_actuators(), "u has one entry per actuator");
        (0..self.n_sensors())
            .map(|i| {
                self.z0[i]
                    + (0..self.n_actuators())
                        .map(|j| self.t[(i, j)] * u[j])
                        .sum::<c64>()
            })
            .collect()
    }

    /// J(u), split into zᴴWz and uᴴR_u u.
    ///
    /// # Panics
    /// If `u` does not have m entries.
    pub fn cost(&self, u: &[c64]) -> Cost {
        let z = self.response(u);
        self.cost_of(u, &z)
    }

    fn cost_of(&self, u: &[c64], z: &[c64]) -> Cost {
        Cost {
            output: z.iter().zip(&self.w).map(|(z, w)| w * z.norm_sqr()).sum(),
            effort: u.iter().zip(&self.r_u).map(|(u, r)| r * u.norm_sqr()).sum(),
        }
    }

    fn solution(&self, u: Vec<c64>) -> Solution {
        let z = self.response(&u);
        let cost = self.cost_of(&u, &z);
        Solution { u, z, cost }
    }

    /// AᴴWB for A, B with p rows.
    fn gram(&self, a: &Mat<c64>, b: &Mat<c64>) -> Mat<c64> {
        Mat::from_fn(a.ncols(), b.ncols(), |i, j| {
            (0..self.n_sensors())
                .map(|k| a[(k, i)].conj() * self.w[k] * b[(k, j)])
                .sum()
        })
    }

    /// AᴴW z₀.
    fn gram_z0(&self, a: &Mat<c64>) -> Vec<c64> {
        (0..a.ncols())
            .map(|i| {
                (0..self.n_sensors())
                    .map(|k| a[(k, i)].conj() * self.w[k] * self.z0[k])
                    .sum()
            })
            .collect()
    }

    /// H = TᴴWT + R_u.
    fn hessian(&self) -> Mat<c64> {
        let mut h = self.gram(&self.t, &self.t);
        for j in 0..self.n_actuators() {
            h[(j, j)] += c64::new(self.r_u[j], 0.0);
        }
        h
    }

    /// The unconstrained optimum u* = −(TᴴWT + R_u)⁻¹TᴴWz₀ and J* = J(u*).
    ///
    /// # Errors
    /// [`ControlError::Singular`] when TᴴWT + R_u is not positive definite.
    pub fn optimum(&self) -> Result<Solution, ControlError> {
        let h = self.hessian();
        let b = self.gram_z0(&self.t);
        let u = solve_hpd(&h, &b)?.into_iter().map(|x| -x).collect();
        Ok(self.solution(u))
    }

    /// The classical iterative update with the estimate `t_hat` of T and step gain `beta`, run
    /// `steps` times from u₀ = 0 on the true plant (z_k = z₀ + T u_k), with the spectral radius
    /// of its iteration matrix I − βĤ⁻¹(T̂ᴴWT + R_u).
    ///
    /// # Errors
    /// [`ControlError::Shape`] when `t_hat` is not p × m, [`ControlError::Value`] for a
    /// non-finite entry or β, [`ControlError::Singular`] when Ĥ = T̂ᴴWT̂ + R_u is not positive
    /// definite.
    pub fn iterate(
        &self,
        t_hat: &Mat<c64>,
        beta: f64,
        steps: usize,
    ) -> Result<Iteration, ControlError> {
        shape("T-hat rows", self.n_sensors(), t_hat.nrows())?;
        shape("T-hat columns", self.n_actuators(), t_hat.ncols())?;
        if !beta.is_finite() {
            return Err(ControlError::Value {
                what: "step gain",
                index: 0,
                value: beta,
                nonnegative: false,
            });
        }
        let m = self.n_actuators();
        let mut h_hat = self.gram(t_hat, t_hat);
        let mut cross = self.gram(t_hat, &self.t);
        for j in 0..m {
            h_hat[(j, j)] += c64::new(self.r_u[j], 0.0);
            cross[(j, j)] += c64::new(self.r_u[j], 0.0);
        }
        let llt = h_hat.llt(Side::Lower).map_err(|_| ControlError::Singular)?;
        // M = I − β Ĥ⁻¹(T̂ᴴWT + R_u).
        let mut iter_m = llt.solve(&cross);
        for i in 0..m {
            for j in 0..m {
                let d = if i == j { 1.0 } else { 0.0 };
                iter_m[(i, j)] = c64::new(d, 0.0) - iter_m[(i, j)] * beta;
            }
        }
        let spectral_radius = if m == 0 {
            0.0
        } else {
            iter_m
                .eigenvalues()
                .map_err(|_| ControlError::Singular)?
                .iter()
                .fold(0.0f64, |s, l| s.max(l.norm()))
        };
        let b_hat = self.gram_z0(t_hat);
        let fixed_point = {
            let lu = cross.partial_piv_lu();
            let x = lu.solve(Mat::from_fn(m, 1, |i, _| -b_hat[i]));
            let v: Vec<c64> = (0..m).map(|i| x[(i, 0)]).collect();
            // A singular T̂ᴴWT + R_u gives non-finite or unverified entries: check the residual.
            let res: f64 = (0..m)
                .map(|i| ((0..m).map(|j| cross[(i, j)] * v[j]).sum::<c64>() + b_hat[i]).norm())
                .fold(0.0, f64::max);
            let scale = b_hat
                .iter()
                .fold(0.0f64, |s, x| s.max(x.norm()))
                .max(1e-300);
            (v.iter().all(|x| x.re.is_finite() && x.im.is_finite()) && res <= 1e-8 * scale)
                .then_some(v)
        };
        let mut u = vec![c64::new(0.0, 0.0); m];
        let mut history = vec![self.cost(&u).total()];
        for _ in 0..steps {
            let z = self.response(&u);
            let g: Vec<c64> = (0..m)
                .map(|i| {
                    (0..self.n_sensors())
                        .map(|k| t_hat[(k, i)].conj() * self.w[k] * z[k])
                        .sum::<c64>()
                        + u[i] * self.r_u[i]
                })
                .collect();
            let step = llt.solve(Mat::from_fn(m, 1, |i, _| g[i]));
            for i in 0..m {
                u[i] -= step[(i, 0)] * beta;
            }
            history.push(self.cost(&u).total());
        }
        Ok(Iteration {
            beta,
            spectral_radius,
            history,
            u,
            fixed_point,
        })
    }

    /// The best forces within amplitude limits: minimise J(u) subject to |uⱼ| ≤ `limits[j]`
    /// (N, peak; `f64::INFINITY` for no limit).
    ///
    /// **Method.** The problem is a convex quadratic program in (Re u, Im u) with one disk per
    /// actuator. If u* lies within every disk it is the answer. Otherwise the Lagrange dual
    /// d(μ) = z₀ᴴWz₀ − bᴴ(H + diag μ)⁻¹b − Σ μⱼFⱼ², μ ≥ 0, is maximised by projected Newton
    /// ascent: at μ, u(μ) = −(H + diag μ)⁻¹b, ∂d/∂μⱼ = |uⱼ|² − Fⱼ² and
    /// ∂²d/∂μᵢ∂μⱼ = −2 Re(ūᵢ Sᵢⱼ uⱼ) with S = (H + diag μ)⁻¹; multipliers at zero whose limit is
    /// not reached stay fixed, the others take the Newton step, and a backtracking line search
    /// on d keeps μ ≥ 0. Slater's condition holds (u = 0 is strictly feasible), so the dual
    /// maximum equals the primal minimum and u(μ) at the maximiser is the constrained optimum.
    /// Convergence is declared on the KKT conditions: |uⱼ| ≤ Fⱼ(1 + 1e-10) everywhere and
    /// |uⱼ| = Fⱼ (to 1e-10) where μⱼ > 0.
    ///
    /// # Errors
    /// [`ControlError::Shape`] for a limit list of the wrong length, [`ControlError::Value`] for
    /// a limit that is not positive, [`ControlError::Singular`] as [`ControlProblem::optimum`],
    /// [`ControlError::NotConverged`] if 200 Newton steps do not meet the KKT conditions.
    pub fn limited_optimum(&self, limits: &[f64]) -> Result<LimitedSolution, ControlError> {
        let m = self.n_actuators();
        shape("limits", m, limits.len())?;
        if let Some(j) = limits.iter().position(|f| f.is_nan() || *f <= 0.0) {
            return Err(ControlError::Value {
                what: "force limits",
                index: j,
                value: limits[j],
                nonnegative: true,
            });
        }
        let h = self.hessian();
        let b = self.gram_z0(&self.t);
        let c0: f64 = self
            .z0
            .iter()
            .zip(&self.w)
            .map(|(z, w)| w * z.norm_sqr())
            .sum();
        const TOL: f64 = 1e-10;
        let inside = |u: &[c64]| {
            u.iter()
                .zip(limits)
                .all(|(u, f)| u.norm() <= f * (1.0 + TOL))
        };
        let free = self.optimum()?;
        if inside(&free.u) {
            return Ok(LimitedSolution {
                active: vec![false; m],
                multipliers: vec![0.0; m],
                solution: free,
                iterations: 0,
            });
        }
        // Finite limits only take part in the dual; an unlimited actuator keeps μ = 0.
        let limited: Vec<bool> = limits.iter().map(|f| f.is_finite()).collect();
        let eval = |mu: &[f64]| -> Result<(Vec<c64>, f64, Mat<c64>), ControlError> {
            let mut hm = h.clone();
            for j in 0..m {
                hm[(j, j)] += c64::new(mu[j], 0.0);
            }
            let llt = hm.llt(Side::Lower).map_err(|_| ControlError::Singular)?;
            let x = llt.solve(Mat::from_fn(m, 1, |i, _| b[i]));
            let u: Vec<c64> = (0..m).map(|i| -x[(i, 0)]).collect();
            let d = c0 + (0..m).map(|i| (b[i].conj() * u[i]).re).sum::<f64>()
                - (0..m)
                    .filter(|&j| limited[j])
                    .map(|j| mu[j] * limits[j] * limits[j])
                    .sum::<f64>();
            let s = llt.solve(Mat::<c64>::identity(m, m));
            Ok((u, d, s))
        };
        let mut mu = vec![0.0; m];
        let (mut u, mut d, mut s) = eval(&mu)?;
        let mut residual = f64::INFINITY;
        for it in 1..=200 {
            let grad: Vec<f64> = (0..m)
                .map(|j| {
                    if limited[j] {
                        u[j].norm_sqr() - limits[j] * limits[j]
                    } else {
                        0.0
                    }
                })
                .collect();
            // The free multipliers: positive ones, and zero ones whose limit is exceeded.
            let fr: Vec<usize> = (0..m)
                .filter(|&j| limited[j] && (mu[j] > 0.0 || grad[j] > 0.0))
                .collect();
            if fr.is_empty() {
                break;
            }
            // −Hessian of d on the free set (positive semidefinite), Newton direction.
            let q = Mat::<f64>::from_fn(fr.len(), fr.len(), |a, c| {
                let (i, j) = (fr[a], fr[c]);
                2.0 * (u[i].conj() * s[(i, j)] * u[j]).re
            });
            let g = Mat::<f64>::from_fn(fr.len(), 1, |a, _| grad[fr[a]]);
            let step = match q.llt(Side::Lower) {
                Ok(l) => l.solve(&g),
                // A degenerate Hessian (a zero uⱼ): fall back to the gradient direction.
                Err(_) => g.clone(),
            };
            let mut t = 1.0;
            let mut accepted = false;
            for _ in 0..60 {
                let mut trial = mu.clone();
                for (a, &j) in fr.iter().enumerate() {
                    trial[j] = (mu[j] + t * step[(a, 0)]).max(0.0);
                }
                let (ut, dt, st) = eval(&trial)?;
                if dt >= d - 1e-14 * d.abs().max(1.0) {
                    mu = trial;
                    u = ut;
                    d = dt;
                    s = st;
                    accepted = true;
                    break;
                }
                t *= 0.5;
            }
            residual = (0..m)
                .filter(|&j| limited[j])
                .map(|j| {
                    let r = (u[j].norm() - limits[j]) / limits[j];
                    if mu[j] > 0.0 { r.abs() } else { r.max(0.0) }
                })
                .fold(0.0, f64::max);
            if residual <= TOL {
                let active: Vec<bool> = mu.iter().map(|&x| x > 0.0).collect();
                return Ok(LimitedSolution {
                    solution: self.solution(u),
                    active,
                    multipliers: mu,
                    iterations: it,
                });
            }
            if !accepted {
                return Err(ControlError::NotConverged {
                    iterations: it,
                    residual,
                });
            }
        }
        Err(ControlError::NotConverged {
            iterations: 200,
            residual,
        })
    }
}

/// x = H⁻¹ b for a Hermitian positive definite H.
fn solve_hpd(h: &Mat<c64>, b: &[c64]) -> Result<Vec<c64>, ControlError> {
    let m = h.nrows();
    if m == 0 {
        return Ok(Vec::new());
    }
    let llt = h.llt(Side::Lower).map_err(|_| ControlError::Singular)?;
    // A Cholesky factor that succeeds on a numerically singular H gives a meaningless solution:
    // compare the smallest pivot with the largest diagonal entry.
    let l = llt.L();
    let dmax = (0..m).fold(0.0f64, |s, i| s.max(h[(i, i)].re));
    let pmin = (0..m).fold(f64::INFINITY, |s, i| s.min(l[(i, i)].re * l[(i, i)].re));
    if pmin.is_nan() || pmin <= 1e-14 * dmax {
        return Err(ControlError::Singular);
    }
    let x = llt.solve(Mat::from_fn(m, 1, |i, _| b[i]));
    Ok((0..m).map(|i| x[(i, 0)]).collect())
}
