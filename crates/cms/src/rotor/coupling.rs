//! The rotor at its hub: dynamic stiffness, internal motion, the hub impedance realization and
//! the coupling to a structure or a modal plant.

use super::*;
use crate::ModalModel;
use faer::linalg::solvers::Solve;
use faer::{Mat, MatMut, Side, c64};
use rotorvib_ss::{Channel, Quantity, StateSpace};

impl RotorModel {
    /// Writes the rotor's dynamic stiffness at the hub, `K(ω) = D_hh − D_hq D_qq⁻¹ D_qh` with
    /// `D = K + jωC − ω²M` (n_hub × n_hub, complex; N/m, N/rad, N·m/m, N·m/rad by entry), into
    /// `out`: the force `f_A = K(ω) y` the hub must apply to move the rotor with the hub
    /// displacement phasors y (the device convention of docs/theory.md).
    ///
    /// # Errors
    /// [`RotorError::Dimension`] for a wrong buffer, [`RotorError::BadFrequency`] for a
    /// non-finite ω, [`RotorError::SingularInternal`] at an undamped hub-fixed rotor resonance.
    pub fn dynamic_stiffness_into(
        &self,
        omega_rad_s: f64,
        mut out: MatMut<'_, c64>,
    ) -> Result<(), RotorError> {
        let nh = self.n_hub();
        if out.nrows() != nh || out.ncols() != nh {
            return Err(RotorError::Dimension {
                what: "dynamic stiffness buffer",
                given: out.nrows().max(out.ncols()),
                expected: nh,
            });
        }
        let (d, n) = self.coupled_dynamic(omega_rad_s)?;
        let ni = n - nh;
        let (dii, mut x) = split_solve_inputs(&d, n, nh);
        let coupled = self.hub_loading_indices();
        solve_dense(dii, ni, &mut x, nh).map_err(|p| RotorError::SingularInternal {
            omega_rad_s,
            coordinate: self.model.dofs[coupled[p]].clone(),
        })?;
        for i in 0..nh {
            for j in 0..nh {
                let mut v = d[i * n + j];
                for p in 0..ni {
                    v -= d[i * n + nh + p] * x[p * nh + j];
                }
                out[(i, j)] = v;
            }
        }
        Ok(())
    }

    /// [`RotorModel::dynamic_stiffness_into`] in a new matrix.
    ///
    /// # Errors
    /// As [`RotorModel::dynamic_stiffness_into`].
    pub fn dynamic_stiffness(&self, omega_rad_s: f64) -> Result<Mat<c64>, RotorError> {
        let nh = self.n_hub();
        let mut k = Mat::<c64>::zeros(nh, nh);
        self.dynamic_stiffness_into(omega_rad_s, k.as_mut())?;
        Ok(k)
    }

    /// The multiblade coordinate phasors (rad) of the hub-loading coordinates, in the order of
    /// [`RotorModel::hub_loading_indices`], for hub displacement phasors `y_hub` at ω:
    /// `q = −D_qq⁻¹ D_qh y`. The other coordinates are not excited by the hub (zero).
    ///
    /// # Errors
    /// [`RotorError::Dimension`] for a wrong-length `y_hub`; as
    /// [`RotorModel::dynamic_stiffness_into`] otherwise.
    pub fn internal_motion(&self, omega_rad_s: f64, y_hub: &[c64]) -> Result<Vec<c64>, RotorError> {
        let nh = self.n_hub();
        if y_hub.len() != nh {
            return Err(RotorError::Dimension {
                what: "hub motion",
                given: y_hub.len(),
                expected: nh,
            });
        }
        let (d, n) = self.coupled_dynamic(omega_rad_s)?;
        let ni = n - nh;
        let (dii, x) = split_solve_inputs(&d, n, nh);
        let mut rhs: Vec<c64> = (0..ni)
            .map(|p| -(0..nh).map(|j| x[p * nh + j] * y_hub[j]).sum::<c64>())
            .collect();
        let coupled = self.hub_loading_indices();
        solve_dense(dii, ni, &mut rhs, 1).map_err(|p| RotorError::SingularInternal {
            omega_rad_s,
            coordinate: self.model.dofs[coupled[p]].clone(),
        })?;
        Ok(rhs)
    }

    /// `D(ω) = K + jωC − ω²M` of the hub-coupled model, row-major, and its size.
    pub(super) fn coupled_dynamic(
        &self,
        omega_rad_s: f64,
    ) -> Result<(Vec<c64>, usize), RotorError> {
        if !omega_rad_s.is_finite() {
            return Err(RotorError::BadFrequency {
                omega_rad_s,
                reason: "it must be finite",
            });
        }
        let red = self.hub_coupled_model();
        let n = red.m.nrows();
        let w = omega_rad_s;
        let mut d = vec![c64::new(0.0, 0.0); n * n];
        for i in 0..n {
            for j in 0..n {
                d[i * n + j] = c64::new(red.k[(i, j)] - w * w * red.m[(i, j)], w * red.c[(i, j)]);
            }
        }
        Ok((d, n))
    }

    /// A state-space form of the rotor as seen by the hub, in the device convention: inputs the
    /// hub displacements, velocities and accelerations `[y; ẏ; ÿ]` (3·n_hub), outputs the hub
    /// forces `f_A` the hub applies to the rotor (n_hub) and the hub-loading multiblade
    /// coordinates (rad). States `[q; q̇]` of those coordinates:
    ///
    /// ```text
    /// q̈ = −M_qq⁻¹ (K_qq q + C_qq q̇ + K_qh y + C_qh ẏ + M_qh ÿ)
    /// f_A = K_hh y + C_hh ẏ + M_hh ÿ + K_hq q + C_hq q̇ + M_hq q̈
    /// ```
    ///
    /// so `f_A(jω) = K(ω) y` ([`RotorModel::dynamic_stiffness`]). Channels, with `h` the hub
    /// prefix and `r` the rotor prefix: inputs `h.dx h.dy h.dz [h.rx h.ry]`, `h.vx … [h.vrx
    /// h.vry]`, `h.ax … [h.arx h.ary]`; outputs `h.fx h.fy h.fz [h.mx h.my]`, then `r.beta_0`,
    /// `r.zeta_1c`, …. To close it with an airframe plant whose inputs are the hub forces: the
    /// plant receives `f = f_H − f_A`.
    ///
    /// # Errors
    /// [`RotorError::StateSpace`] if the channel names collide or the constructor rejects the
    /// matrices.
    pub fn hub_impedance_state_space(
        &self,
        names: &RotorChannelNames,
    ) -> Result<StateSpace, RotorError> {
        let red = self.hub_coupled_model();
        let nt = self.n_hub();
        let n = red.m.nrows();
        let ni = n - nt;
        let blk = |a: &Mat<f64>, r0: usize, nr: usize, c0: usize, nc: usize| {
            Mat::from_fn(nr, nc, |i, j| a[(r0 + i, c0 + j)])
        };
        let mii = blk(&red.m, nt, ni, nt, ni);
        let llt = mii
            .llt(Side::Lower)
            .expect("the multiblade mass block is diagonal and positive");
        // M_qq⁻¹ [K_qq C_qq K_qh C_qh M_qh]
        let rhs = Mat::from_fn(ni, 2 * ni + 3 * nt, |i, j| {
            let (src, col) = if j < ni {
                (&red.k, nt + j)
            } else if j < 2 * ni {
                (&red.c, nt + j - ni)
            } else if j < 2 * ni + nt {
                (&red.k, j - 2 * ni)
            } else if j < 2 * ni + 2 * nt {
                (&red.c, j - 2 * ni - nt)
            } else {
                (&red.m, j - 2 * ni - 2 * nt)
            };
            src[(nt + i, col)]
        });
        let x = llt.solve(&rhs);
        let mut a = Mat::<f64>::zeros(2 * ni, 2 * ni);
        let mut b = Mat::<f64>::zeros(2 * ni, 3 * nt);
        let mut c = Mat::<f64>::zeros(nt + ni, 2 * ni);
        let mut d = Mat::<f64>::zeros(nt + ni, 3 * nt);
        for i in 0..ni {
            a[(i, ni + i)] = 1.0;
            for j in 0..2 * ni {
                a[(ni + i, j)] = -x[(i, j)];
            }
            for j in 0..3 * nt {
                b[(ni + i, j)] = -x[(i, 2 * ni + j)];
            }
            c[(nt + i, i)] = 1.0;
        }
        let mhq = blk(&red.m, 0, nt, nt, ni);
        let mx = &mhq * &x;
        for i in 0..nt {
            for j in 0..ni {
                c[(i, j)] = red.k[(i, nt + j)] - mx[(i, j)];
                c[(i, ni + j)] = red.c[(i, nt + j)] - mx[(i, ni + j)];
            }
            for j in 0..nt {
                d[(i, j)] = red.k[(i, j)] - mx[(i, 2 * ni + j)];
                d[(i, nt + j)] = red.c[(i, j)] - mx[(i, 2 * ni + nt + j)];
                d[(i, 2 * nt + j)] = red.m[(i, j)] - mx[(i, 2 * ni + 2 * nt + j)];
            }
        }
        let h = &names.hub_prefix;
        let axes = ["x", "y", "z", "x", "y"];
        let mut inputs = Vec::with_capacity(3 * nt);
        for (tp, rp, qt, qr) in [
            ("d", "r", Quantity::Displacement, Quantity::Rotation),
            ("v", "vr", Quantity::Velocity, Quantity::AngularVelocity),
            (
                "a",
                "ar",
                Quantity::Acceleration,
                Quantity::AngularAcceleration,
            ),
        ] {
            for (i, ax) in axes.iter().enumerate().take(nt) {
                inputs.push(if i < 3 {
                    Channel::new(format!("{h}.{tp}{ax}"), qt)
                } else {
                    Channel::new(format!("{h}.{rp}{ax}"), qr)
                });
            }
        }
        let mut outputs: Vec<Channel> = axes
            .iter()
            .enumerate()
            .take(nt)
            .map(|(i, ax)| {
                if i < 3 {
                    Channel::new(format!("{h}.f{ax}"), Quantity::Force)
                } else {
                    Channel::new(format!("{h}.m{ax}"), Quantity::Moment)
                }
            })
            .collect();
        outputs.extend(
            red.dofs[nt..]
                .iter()
                .map(|q| Channel::new(format!("{}.{q}", names.rotor_prefix), Quantity::Rotation)),
        );
        StateSpace::new(a, b, c, d, inputs, outputs)
            .map_err(|e| RotorError::StateSpace(e.to_string()))
    }

    /// Couples the rotor to a structure given by its second-order matrices (n × n; `c` may be
    /// zero) at the hub DOFs `hub_indices` (one structure DOF index per rotor hub DOF, in the
    /// order of [`RotorModel::hub_dofs`], the structure's DOF along the same global axis):
    /// returns `(n + n_q) × (n + n_q)` matrices with the hub-loading multiblade coordinates
    /// appended after the structure's DOFs:
    ///
    /// ```text
    /// M' = [[M + Lᵀ M_hh L, Lᵀ M_hq], [M_qh L, M_qq]]   (and the same for C', K')
    /// ```
    ///
    /// with L the Boolean map from structure DOFs to the hub DOFs. The structure's own mass at the
    /// hub must not contain the blades when the config says [`BladeInertiaAtHub::Included`].
    ///
    /// # Errors
    /// [`RotorError::Dimension`] for non-square or mismatched matrices or a wrong number of
    /// indices; [`RotorError::HubIndex`] for an index out of range or repeated.
    pub fn couple_to_structure(
        &self,
        m: &Mat<f64>,
        c: &Mat<f64>,
        k: &Mat<f64>,
        hub_indices: &[usize],
    ) -> Result<SecondOrderModel, RotorError> {
        let n = m.nrows();
        for (what, a) in [
            ("structure mass", m),
            ("structure damping", c),
            ("structure stiffness", k),
        ] {
            if a.nrows() != n || a.ncols() != n {
                return Err(RotorError::Dimension {
                    what,
                    given: a.nrows().max(a.ncols()),
                    expected: n,
                });
            }
        }
        let nt = self.n_hub();
        if hub_indices.len() != nt {
            return Err(RotorError::Dimension {
                what: "hub dof indices",
                given: hub_indices.len(),
                expected: nt,
            });
        }
        for (i, &ix) in hub_indices.iter().enumerate() {
            if ix >= n {
                return Err(RotorError::HubIndex {
                    dof: self.hub_names[i].clone(),
                    index: ix,
                    reason: format!("is outside the {n}-dof structure"),
                });
            }
            if hub_indices[..i].contains(&ix) {
                return Err(RotorError::HubIndex {
                    dof: self.hub_names[i].clone(),
                    index: ix,
                    reason: "is used for two hub dofs".into(),
                });
            }
        }
        let l = Mat::from_fn(nt, n, |i, j| if hub_indices[i] == j { 1.0 } else { 0.0 });
        self.couple_to_structure_map(m, c, k, &l)
    }

    /// Couples the rotor to a structure whose hub motion is a linear map of its coordinates,
    /// `y_hub = L q` (L: n_hub × n, e.g. the hub rows Φ_h of a modal structure, or recovery rows
    /// of a reduced one): returns the `(n + n_q)`-DOF model
    ///
    /// ```text
    /// M' = [[M + Lᵀ M_hh L, Lᵀ M_hq], [M_qh L, M_qq]]   (and the same for C', K')
    /// ```
    ///
    /// with the hub-loading multiblade coordinates q appended (DOF names `structure.{i}`, then
    /// `beta_0`, …). This is the virtual-work coupling: the hub force f_A acts on the structure as
    /// the generalized force `−Lᵀ f_A`. With the structure's own damping zero pass a zero `c`.
    ///
    /// # Errors
    /// [`RotorError::Dimension`] for non-square or mismatched matrices or an L of the wrong
    /// shape; [`RotorError::BadParameter`] for a non-finite entry of L.
    ///
    /// ```
    /// use faer::Mat;
    /// use rotorvib_cms::*;
    /// let rotor = RotorModel::new(RotorConfig {
    ///     blades: 3,
    ///     blade: BladeProperties {
    ///         mass_kg: 50.0, first_moment_kg_m: 100.0, inertia_kg_m2: 260.0, hinge_offset_m: 0.2,
    ///         flap_freq_hz: 5.0, lag_freq_hz: 2.5, flap_damping_ratio: 0.02, lag_damping_ratio: 0.1,
    ///     },
    ///     rotor_speed_rad_s: 30.0,
    ///     rotation: RotationSense::CounterClockwiseFromAbove,
    ///     hub_dofs: HubDofs::Translations,
    ///     blade_inertia_at_hub: BladeInertiaAtHub::Included,
    /// }).unwrap();
    /// // One structural mode whose shape moves the hub by (0.1, 0.2, 0.3) m per unit η.
    /// let m = Mat::from_fn(1, 1, |_, _| 1.0);
    /// let k = Mat::from_fn(1, 1, |_, _| 400.0);
    /// let l = Mat::from_fn(3, 1, |i, _| 0.1 * (i + 1) as f64);
    /// let s = rotor.couple_to_structure_map(&m, &Mat::zeros(1, 1), &k, &l).unwrap();
    /// assert_eq!(s.dofs, vec!["structure.0", "beta_0", "zeta_1c", "zeta_1s"]);
    /// // The blades' rigid mass 150 kg is seen through the mode: 1 + 150·(0.01 + 0.04 + 0.09).
    /// assert!((s.m[(0, 0)] - 22.0).abs() < 1e-12);
    /// ```
    pub fn couple_to_structure_map(
        &self,
        m: &Mat<f64>,
        c: &Mat<f64>,
        k: &Mat<f64>,
        hub_map: &Mat<f64>,
    ) -> Result<SecondOrderModel, RotorError> {
        let n = m.nrows();
        for (what, a) in [
            ("structure mass", m),
            ("structure damping", c),
            ("structure stiffness", k),
        ] {
            if a.nrows() != n || a.ncols() != n {
                return Err(RotorError::Dimension {
                    what,
                    given: a.nrows().max(a.ncols()),
                    expected: n,
                });
            }
        }
        let nt = self.n_hub();
        if hub_map.nrows() != nt || hub_map.ncols() != n {
            return Err(RotorError::Dimension {
                what: "hub map L (rows: hub dofs, columns: structure dofs)",
                given: if hub_map.nrows() != nt {
                    hub_map.nrows()
                } else {
                    hub_map.ncols()
                },
                expected: if hub_map.nrows() != nt { nt } else { n },
            });
        }
        for i in 0..nt {
            for j in 0..n {
                if !hub_map[(i, j)].is_finite() {
                    return Err(bad(
                        "hub_map",
                        hub_map[(i, j)],
                        format!("entry ({i}, {j}) for `{}` is not finite", self.hub_names[i]),
                    ));
                }
            }
        }
        let red = self.hub_coupled_model();
        let nr = red.m.nrows();
        let ni = nr - nt;
        // E = blkdiag(L, I): rotor DOFs = E [q_structure; q_mb].
        let e = Mat::from_fn(nr, n + ni, |i, j| {
            if i < nt {
                if j < n { hub_map[(i, j)] } else { 0.0 }
            } else if j == n + i - nt {
                1.0
            } else {
                0.0
            }
        });
        let grow = |s: &Mat<f64>, rr: &Mat<f64>| {
            let mut o = e.transpose() * rr * &e;
            for i in 0..n {
                for j in 0..n {
                    o[(i, j)] += s[(i, j)];
                }
            }
            o
        };
        let mut dofs: Vec<String> = (0..n).map(|i| format!("structure.{i}")).collect();
        dofs.extend(red.dofs[nt..].iter().cloned());
        Ok(SecondOrderModel {
            m: grow(m, &red.m),
            c: grow(c, &red.c),
            k: grow(k, &red.k),
            dofs,
        })
    }
}

impl RotorModel {
    /// Attaches the rotor to an exported modal plant (the airframe from
    /// [`crate::export_state_space`]) and returns the plant with the rotor in it: the same input
    /// and output channels, in the same order, followed by the hub-loading multiblade coordinate
    /// outputs `{rotor_prefix}.beta_0`, … (rad).
    ///
    /// The plant's modal coordinates η (M = I, C = diag(2ζω), K = diag(ω²)) are coupled to the
    /// rotor by [`RotorModel::couple_to_structure_map`] with the hub map read from the plant's
    /// hub output rows, `hub_outputs` naming its displacement (x, y, z) and rotation (rx, ry)
    /// channels of the hub node in the order of [`RotorModel::hub_dofs`] (global axes). Each
    /// input's modal weights are the plant's B rows, each output's its C rows (an acceleration
    /// output's weights are recovered from `−ω²` and `−2ζω` and checked against its D), and the
    /// result is formed by [`SecondOrderModel::state_space`]. With the blades already lumped at
    /// the hub of the airframe model, build the rotor with [`BladeInertiaAtHub::AlreadyInStructure`].
    ///
    /// # Errors
    /// [`RotorError::Channel`] for an unknown or non-motion hub output, a wrong number of hub
    /// outputs, an acceleration output whose modal weight cannot be recovered (an undamped
    /// rigid-body mode) or a plant that is not in the exported modal form;
    /// [`RotorError::StateSpace`] for a rotor channel name that collides with a plant channel.
    pub fn attach_to_modal_plant(
        &self,
        plant: &ModalModel,
        hub_outputs: &[&str],
        rotor_prefix: &str,
    ) -> Result<StateSpace, RotorError> {
        let ss = &plant.state_space;
        let nm = plant.omega_rad_s.len();
        let err = |channel: &str, reason: String| RotorError::Channel {
            channel: channel.to_string(),
            reason,
        };
        if ss.n_states() != 2 * nm || plant.two_zeta_omega.len() != nm {
            return Err(err(
                "plant",
                format!(
                    "{} states for {nm} modes: not the exported modal form",
                    ss.n_states()
                ),
            ));
        }
        let a = ss.a();
        for i in 0..nm {
            let w2 = plant.omega_rad_s[i] * plant.omega_rad_s[i];
            let ok = a[(2 * i, 2 * i + 1)] == 1.0
                && (a[(2 * i + 1, 2 * i)] + w2).abs() <= 1e-12 * w2.max(1.0)
                && (a[(2 * i + 1, 2 * i + 1)] + plant.two_zeta_omega[i]).abs()
                    <= 1e-12 * plant.two_zeta_omega[i].abs().max(1.0);
            if !ok {
                return Err(err(
                    "plant",
                    format!("mode {i}: A is not the block [[0, 1], [−ω², −2ζω]] of its modal data"),
                ));
            }
        }
        let nt = self.n_hub();
        if hub_outputs.len() != nt {
            return Err(err(
                "hub outputs",
                format!(
                    "{} given, the rotor has {nt} hub dofs ({})",
                    hub_outputs.len(),
                    self.hub_names.join(", ")
                ),
            ));
        }
        let mut l = Mat::<f64>::zeros(nt, nm);
        for (h, name) in hub_outputs.iter().enumerate() {
            let o = ss
                .output_index(name)
                .map_err(|e| err(name, e.to_string()))?;
            let q = ss.outputs()[o].quantity;
            let want = if h < 3 {
                Quantity::Displacement
            } else {
                Quantity::Rotation
            };
            if q != want {
                return Err(err(
                    name,
                    format!(
                        "hub output for `{}` must be a {want}, it is a {q}",
                        self.hub_names[h]
                    ),
                ));
            }
            for i in 0..nm {
                l[(h, i)] = ss.c()[(o, 2 * i)];
            }
        }
        let eye = Mat::<f64>::identity(nm, nm);
        let cs = Mat::from_fn(
            nm,
            nm,
            |i, j| {
                if i == j { plant.two_zeta_omega[i] } else { 0.0 }
            },
        );
        let ks = Mat::from_fn(nm, nm, |i, j| {
            if i == j {
                plant.omega_rad_s[i] * plant.omega_rad_s[i]
            } else {
                0.0
            }
        });
        let coupled = self.couple_to_structure_map(&eye, &cs, &ks, &l)?;
        let n = coupled.m.nrows();
        let inputs: Vec<DofLoad> = ss
            .inputs()
            .iter()
            .enumerate()
            .map(|(j, ch)| DofLoad {
                name: ch.name.clone(),
                quantity: ch.quantity,
                weights: (0..n)
                    .map(|i| if i < nm { ss.b()[(2 * i + 1, j)] } else { 0.0 })
                    .collect(),
            })
            .collect();
        let mut outputs = Vec::with_capacity(ss.n_outputs() + n - nm);
        for (o, ch) in ss.outputs().iter().enumerate() {
            let c = ss.c();
            let mut w = vec![0.0; n];
            match ch.quantity {
                Quantity::Displacement | Quantity::Rotation => {
                    for i in 0..nm {
                        w[i] = c[(o, 2 * i)];
                    }
                }
                Quantity::Velocity
                | Quantity::AngularVelocity
                | Quantity::Acceleration
                | Quantity::AngularAcceleration => {
                    // The export's own modal weights (an acceleration row of an undamped
                    // rigid-body mode is zero and would not give them back).
                    if plant.output_weights.nrows() != ss.n_outputs()
                        || plant.output_weights.ncols() != nm
                    {
                        return Err(err(
                            &ch.name,
                            "the modal model's output weights do not match its plant: not the exported modal form".into(),
                        ));
                    }
                    for i in 0..nm {
                        w[i] = plant.output_weights[(o, i)];
                    }
                }
                other => {
                    return Err(err(&ch.name, format!("a plant output cannot be a {other}")));
                }
            }
            outputs.push(DofOutput {
                name: ch.name.clone(),
                quantity: ch.quantity,
                weights: w,
            });
        }
        for (q, name) in coupled.dofs.iter().enumerate().skip(nm) {
            outputs.push(DofOutput {
                name: format!("{rotor_prefix}.{name}"),
                quantity: Quantity::Rotation,
                weights: (0..n).map(|i| if i == q { 1.0 } else { 0.0 }).collect(),
            });
        }
        coupled.state_space(&inputs, &outputs)
    }
}

/// Splits the row-major `d` (n×n, first nt terminal) into the internal block and the column
/// block `D_qh` (ni × nt, row-major).
pub(super) fn split_solve_inputs(d: &[c64], n: usize, nt: usize) -> (Vec<c64>, Vec<c64>) {
    let ni = n - nt;
    let mut dii = vec![c64::new(0.0, 0.0); ni * ni];
    let mut dih = vec![c64::new(0.0, 0.0); ni * nt];
    for i in 0..ni {
        for j in 0..ni {
            dii[i * ni + j] = d[(nt + i) * n + nt + j];
        }
        for j in 0..nt {
            dih[i * nt + j] = d[(nt + i) * n + j];
        }
    }
    (dii, dih)
}

/// Solves `A X = B` in place (A n×n row-major, B n×nrhs row-major) by Gaussian elimination with
/// partial pivoting; `Err(p)` if pivot p vanishes relative to the largest entry of A.
pub(super) fn solve_dense(
    mut a: Vec<c64>,
    n: usize,
    b: &mut [c64],
    nrhs: usize,
) -> Result<(), usize> {
    let scale = a.iter().map(|v| v.norm()).fold(0.0, f64::max);
    let tol = 1e-13 * scale;
    let mut perm: Vec<usize> = (0..n).collect();
    for p in 0..n {
        let (mut best, mut best_abs) = (p, a[p * n + p].norm());
        for r in (p + 1)..n {
            let v = a[r * n + p].norm();
            if v > best_abs {
                best = r;
                best_abs = v;
            }
        }
        if best_abs.is_nan() || best_abs <= tol {
            return Err(perm[p]);
        }
        if best != p {
            for j in 0..n {
                a.swap(p * n + j, best * n + j);
            }
            for j in 0..nrhs {
                b.swap(p * nrhs + j, best * nrhs + j);
            }
            perm.swap(p, best);
        }
        let inv = c64::new(1.0, 0.0) / a[p * n + p];
        for r in (p + 1)..n {
            let f = a[r * n + p] * inv;
            if f == c64::new(0.0, 0.0) {
                continue;
            }
            for j in p..n {
                let v = a[p * n + j];
                a[r * n + j] -= f * v;
            }
            for j in 0..nrhs {
                let v = b[p * nrhs + j];
                b[r * nrhs + j] -= f * v;
            }
        }
    }
    for p in (0..n).rev() {
        let inv = c64::new(1.0, 0.0) / a[p * n + p];
        for j in 0..nrhs {
            let mut v = b[p * nrhs + j];
            for q in (p + 1)..n {
                v -= a[p * n + q] * b[q * nrhs + j];
            }
            b[p * nrhs + j] = v * inv;
        }
    }
    Ok(())
}
