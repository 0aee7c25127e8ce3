//! First-order (state-space) form of a second-order device realization.

use crate::device::Realization;
use crate::error::DeviceError;
use faer::linalg::solvers::Solve;
use faer::{Mat, Side};
use rotorvib_ss::{Channel, Quantity, StateSpace};

impl Realization {
    /// A state-space form of the device with the terminal displacement, velocity and
    /// acceleration as inputs, so that inertial devices (K = −ω²M) stay proper:
    ///
    /// ```text
    /// states s = [q; q̇] (internal DOFs), inputs u = [y; ẏ; ÿ] (3·n_t), outputs f_A (n_t)
    /// q̈ = −M_ii⁻¹ (K_ii q + C_ii q̇ + K_it y + C_it ẏ + M_it ÿ)
    /// f_A = K_tt y + C_tt ẏ + M_tt ÿ + K_ti q + C_ti q̇ + M_ti q̈
    /// ```
    ///
    /// In the frequency domain `f_A = G(jω)[I; jωI; −ω²I] y = K(ω) y`. Channel names are
    /// `t{i}.disp`, `t{i}.vel`, `t{i}.acc` (inputs) and `t{i}.force` (outputs), i = 1…n_t.
    ///
    /// # Errors
    /// [`DeviceError::SingularInternalMass`] when M_ii is not positive definite (an internal
    /// DOF without inertia: then q is algebraic and no such form exists);
    /// [`DeviceError::StateSpace`] should the assembled matrices be rejected.
    ///
    /// ```
    /// use rotorvib_devices::{Device, Msa, MsaConfig, SpringProps, TerminalAxis};
    /// let msa = Msa::new(MsaConfig {
    ///     beater_mass_kg: 5.0,
    ///     spring: SpringProps::elastic(1.0e5),
    ///     axis: TerminalAxis::Z,
    /// }).unwrap();
    /// let ss = msa.realization().unwrap().state_space().unwrap();
    /// assert_eq!((ss.n_states(), ss.n_inputs(), ss.n_outputs()), (2, 6, 2));
    /// ```
    pub fn state_space(&self) -> Result<StateSpace, DeviceError> {
        let n = self.m.nrows();
        let nt = self.n_terminals;
        let ni = n - nt;
        let blk = |a: &Mat<f64>, r0: usize, nr: usize, c0: usize, nc: usize| {
            Mat::from_fn(nr, nc, |i, j| a[(r0 + i, c0 + j)])
        };
        let (mtt, mti, mit, mii) = (
            blk(&self.m, 0, nt, 0, nt),
            blk(&self.m, 0, nt, nt, ni),
            blk(&self.m, nt, ni, 0, nt),
            blk(&self.m, nt, ni, nt, ni),
        );
        let (ctt, cti, cit, cii) = (
            blk(&self.c, 0, nt, 0, nt),
            blk(&self.c, 0, nt, nt, ni),
            blk(&self.c, nt, ni, 0, nt),
            blk(&self.c, nt, ni, nt, ni),
        );
        let (ktt, kti, kit, kii) = (
            blk(&self.k, 0, nt, 0, nt),
            blk(&self.k, 0, nt, nt, ni),
            blk(&self.k, nt, ni, 0, nt),
            blk(&self.k, nt, ni, nt, ni),
        );
        // Mi⁻¹ applied to [K_ii, C_ii, K_it, C_it, M_it] in one solve.
        let (mut a, mut b) = (
            Mat::<f64>::zeros(2 * ni, 2 * ni),
            Mat::<f64>::zeros(2 * ni, 3 * nt),
        );
        let mut c = Mat::<f64>::zeros(nt, 2 * ni);
        let mut d = Mat::<f64>::zeros(nt, 3 * nt);
        if ni > 0 {
            let llt = mii.llt(Side::Lower).map_err(|_| {
                let p = (0..ni).find(|&i| mii[(i, i)] <= 0.0).unwrap_or(0);
                DeviceError::SingularInternalMass {
                    dof: self.internal_labels.get(p).cloned().unwrap_or_default(),
                }
            })?;
            let rhs = Mat::from_fn(ni, 2 * ni + 3 * nt, |i, j| {
                if j < ni {
                    kii[(i, j)]
                } else if j < 2 * ni {
                    cii[(i, j - ni)]
                } else if j < 2 * ni + nt {
                    kit[(i, j - 2 * ni)]
                } else if j < 2 * ni + 2 * nt {
                    cit[(i, j - 2 * ni - nt)]
                } else {
                    mit[(i, j - 2 * ni - 2 * nt)]
                }
            });
            let x = llt.solve(&rhs); // M_ii⁻¹ [K_ii C_ii K_it C_it M_it]
            for i in 0..ni {
                a[(i, ni + i)] = 1.0;
                for j in 0..2 * ni {
                    a[(ni + i, j)] = -x[(i, j)];
                }
                for j in 0..3 * nt {
                    b[(ni + i, j)] = -x[(i, 2 * ni + j)];
                }
            }
            // f_A = ... + M_ti q̈, with q̈ = (last ni rows of A) s + (last ni rows of B) u.
            let mx = &mti * &x;
            for i in 0..nt {
                for j in 0..ni {
                    c[(i, j)] = kti[(i, j)] - mx[(i, j)];
                    c[(i, ni + j)] = cti[(i, j)] - mx[(i, ni + j)];
                }
                for j in 0..nt {
                    d[(i, j)] = ktt[(i, j)] - mx[(i, 2 * ni + j)];
                    d[(i, nt + j)] = ctt[(i, j)] - mx[(i, 2 * ni + nt + j)];
                    d[(i, 2 * nt + j)] = mtt[(i, j)] - mx[(i, 2 * ni + 2 * nt + j)];
                }
            }
        } else {
            for i in 0..nt {
                for j in 0..nt {
                    d[(i, j)] = ktt[(i, j)];
                    d[(i, nt + j)] = ctt[(i, j)];
                    d[(i, 2 * nt + j)] = mtt[(i, j)];
                }
            }
        }
        let mut inputs = Vec::with_capacity(3 * nt);
        for (suffix, q) in [
            ("disp", Quantity::Displacement),
            ("vel", Quantity::Velocity),
            ("acc", Quantity::Acceleration),
        ] {
            for i in 0..nt {
                inputs.push(Channel::new(format!("t{}.{suffix}", i + 1), q));
            }
        }
        let outputs = (0..nt)
            .map(|i| Channel::new(format!("t{}.force", i + 1), Quantity::Force))
            .collect();
        Ok(StateSpace::new(a, b, c, d, inputs, outputs)?)
    }
}
