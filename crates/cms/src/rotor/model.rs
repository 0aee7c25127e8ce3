//! The rotor model's construction, accessors, closed-form multiblade matrices and the
//! rotating-frame check.

use super::*;
use faer::Mat;
use std::f64::consts::PI;

impl RotorModel {
    /// Builds the model at the config's rotor speed.
    ///
    /// The hinge springs follow from the rotating frequencies, `K_β = I_b ν_β² − Ω²(I_b + eS_b)`,
    /// `K_ζ = I_b ν_ζ² − Ω² e S_b`, the dampers from the ratios, `C = 2ξ ν I_b`.
    ///
    /// # Errors
    /// [`RotorError::TooFewBlades`] for N_b < 3; [`RotorError::BadParameter`] for a non-positive
    /// mass property or speed, negative offset or damping, S_b² > M_b I_b, or a rotating
    /// frequency below its centrifugal minimum (a negative hinge spring), naming the field.
    pub fn new(cfg: RotorConfig) -> Result<RotorModel, RotorError> {
        if cfg.blades < 3 {
            return Err(RotorError::TooFewBlades { blades: cfg.blades });
        }
        check_blade(&cfg.blade)?;
        let w = cfg.rotor_speed_rad_s;
        if !(w.is_finite() && w > 0.0) {
            return Err(bad("rotor_speed_rad_s", w, "must be finite and positive"));
        }
        let b = &cfg.blade;
        let es = b.hinge_offset_m * b.first_moment_kg_m;
        let nu_f = 2.0 * PI * b.flap_freq_hz;
        let nu_l = 2.0 * PI * b.lag_freq_hz;
        let min_f = w * (1.0 + es / b.inertia_kg_m2).sqrt();
        let min_l = w * (es / b.inertia_kg_m2).sqrt();
        // A frequency given to a few digits may undershoot the articulated value by rounding.
        let spring = |nu: f64, min: f64, name: &'static str, hz: f64| {
            let k = b.inertia_kg_m2 * (nu * nu - min * min);
            if k < -1e-6 * b.inertia_kg_m2 * min * min {
                Err(bad(
                    name,
                    hz,
                    format!(
                        "below the centrifugal minimum {:.6} Hz at Ω = {w} rad/s (it would need a negative hinge spring)",
                        min / (2.0 * PI)
                    ),
                ))
            } else {
                Ok(k.max(0.0))
            }
        };
        let hinges = Hinges {
            k_flap: spring(nu_f, min_f, "blade.flap_freq_hz", b.flap_freq_hz)?,
            k_lag: spring(nu_l, min_l, "blade.lag_freq_hz", b.lag_freq_hz)?,
            c_flap: 2.0 * b.flap_damping_ratio * nu_f * b.inertia_kg_m2,
            c_lag: 2.0 * b.lag_damping_ratio * nu_l * b.inertia_kg_m2,
        };
        Ok(Self::with_hinges(cfg, hinges))
    }

    /// The same rotor (same hinge springs and dampers) at another speed Ω, rad/s: the rotating
    /// frequencies follow Ω through the centrifugal stiffening, and the config's frequencies and
    /// damping ratios are updated to the values at the new speed.
    ///
    /// # Errors
    /// [`RotorError::BadParameter`] for a non-finite or non-positive speed.
    pub fn with_rotor_speed(&self, omega_rad_s: f64) -> Result<RotorModel, RotorError> {
        if !(omega_rad_s.is_finite() && omega_rad_s > 0.0) {
            return Err(bad(
                "rotor_speed_rad_s",
                omega_rad_s,
                "must be finite and positive",
            ));
        }
        let mut cfg = self.cfg.clone();
        cfg.rotor_speed_rad_s = omega_rad_s;
        let h = Hinges {
            k_flap: self.k_flap,
            k_lag: self.k_lag,
            c_flap: self.c_flap,
            c_lag: self.c_lag,
        };
        let b = &mut cfg.blade;
        let es = b.hinge_offset_m * b.first_moment_kg_m;
        let w2 = omega_rad_s * omega_rad_s;
        let nu_f = ((h.k_flap + w2 * (b.inertia_kg_m2 + es)) / b.inertia_kg_m2).sqrt();
        let nu_l = ((h.k_lag + w2 * es) / b.inertia_kg_m2).sqrt();
        b.flap_freq_hz = nu_f / (2.0 * PI);
        b.lag_freq_hz = nu_l / (2.0 * PI);
        b.flap_damping_ratio = h.c_flap / (2.0 * nu_f * b.inertia_kg_m2);
        b.lag_damping_ratio = if nu_l > 0.0 {
            h.c_lag / (2.0 * nu_l * b.inertia_kg_m2)
        } else {
            0.0
        };
        Ok(Self::with_hinges(cfg, h))
    }

    pub(super) fn with_hinges(cfg: RotorConfig, h: Hinges) -> RotorModel {
        let hub_names: Vec<String> = match cfg.hub_dofs {
            HubDofs::Translations => vec!["hub.x", "hub.y", "hub.z"],
            HubDofs::TranslationsAndTilt => vec!["hub.x", "hub.y", "hub.z", "hub.rx", "hub.ry"],
        }
        .into_iter()
        .map(String::from)
        .collect();
        let tilt = cfg.hub_dofs == HubDofs::TranslationsAndTilt;
        let mut coords = Vec::with_capacity(2 * cfg.blades);
        for (motion, sym) in [(BladeMotion::Flap, "beta"), (BladeMotion::Lag, "zeta")] {
            for hm in multiblade_harmonics(cfg.blades) {
                let loads_hub = match (motion, hm) {
                    (BladeMotion::Flap, MultibladeHarmonic::Collective) => true,
                    (
                        BladeMotion::Flap,
                        MultibladeHarmonic::Cosine(1) | MultibladeHarmonic::Sine(1),
                    ) => tilt,
                    (
                        BladeMotion::Lag,
                        MultibladeHarmonic::Cosine(1) | MultibladeHarmonic::Sine(1),
                    ) => true,
                    _ => false,
                };
                coords.push(MultibladeCoordinate {
                    name: format!("{sym}_{}", hm.suffix()),
                    motion,
                    harmonic: hm,
                    loads_hub,
                });
            }
        }
        let mut r = RotorModel {
            cfg,
            k_flap: h.k_flap,
            k_lag: h.k_lag,
            c_flap: h.c_flap,
            c_lag: h.c_lag,
            hub_names,
            coords,
            model: SecondOrderModel::empty(),
            coupled: SecondOrderModel::empty(),
        };
        r.model = r.closed_form();
        r.coupled = r.reduce_to_hub_coupled();
        r
    }

    /// The configuration (after [`RotorModel::with_rotor_speed`], with the frequencies and damping
    /// ratios at the new speed).
    pub fn config(&self) -> &RotorConfig {
        &self.cfg
    }

    /// Ω, rad/s.
    pub fn rotor_speed_rad_s(&self) -> f64 {
        self.cfg.rotor_speed_rad_s
    }

    /// The hinge springs `(K_β, K_ζ)`, N·m/rad (independent of Ω).
    pub fn hinge_stiffness_n_m_per_rad(&self) -> (f64, f64) {
        (self.k_flap, self.k_lag)
    }

    /// The hinge dampers `(C_β, C_ζ)`, N·m·s/rad (independent of Ω).
    pub fn hinge_damping_n_m_s_per_rad(&self) -> (f64, f64) {
        (self.c_flap, self.c_lag)
    }

    /// The rotating-frame undamped natural frequencies `(ν_β, ν_ζ)` at the model's Ω, rad/s.
    pub fn rotating_frequencies_rad_s(&self) -> (f64, f64) {
        let b = &self.cfg.blade;
        let w2 = self.cfg.rotor_speed_rad_s.powi(2);
        let es = b.hinge_offset_m * b.first_moment_kg_m;
        (
            ((self.k_flap + w2 * (b.inertia_kg_m2 + es)) / b.inertia_kg_m2).sqrt(),
            ((self.k_lag + w2 * es) / b.inertia_kg_m2).sqrt(),
        )
    }

    /// Names of the hub DOFs (`hub.x`, `hub.y`, `hub.z`[, `hub.rx`, `hub.ry`]).
    pub fn hub_dofs(&self) -> &[String] {
        &self.hub_names
    }

    /// The multiblade coordinates (flap then lag, in the order of [`multiblade_harmonics`]).
    pub fn coordinates(&self) -> &[MultibladeCoordinate] {
        &self.coords
    }

    /// The full model over `[hub; β_mb; ζ_mb]`.
    pub fn matrices(&self) -> &SecondOrderModel {
        &self.model
    }

    pub(super) fn n_hub(&self) -> usize {
        self.hub_names.len()
    }

    /// The signs that map the counter-clockwise model onto the configured sense: a clockwise
    /// rotor is the mirror image in the xz plane, y → −y, and the rotation vector (an axial
    /// vector) maps as (r_x, r_y) → (−r_x, r_y).
    pub(super) fn hub_signs(&self) -> [f64; 5] {
        match self.cfg.rotation {
            RotationSense::CounterClockwiseFromAbove => [1.0; 5],
            RotationSense::ClockwiseFromAbove => [1.0, -1.0, 1.0, -1.0, 1.0],
        }
    }

    pub(super) fn mirror(&self, m: &mut SecondOrderModel) {
        let s = self.hub_signs();
        let nh = self.n_hub();
        let n = m.m.nrows();
        for mat in [&mut m.m, &mut m.c, &mut m.k] {
            for i in 0..n {
                for j in 0..n {
                    let si = if i < nh { s[i] } else { 1.0 };
                    let sj = if j < nh { s[j] } else { 1.0 };
                    mat[(i, j)] *= si * sj;
                }
            }
        }
    }

    /// Blade constants: (M_b, S_b, I_b, e, I_0 = ∫m(e+r)², I_1 = I_b + eS_b, S_0 = eM_b + S_b).
    pub(super) fn blade_constants(&self) -> [f64; 7] {
        let b = &self.cfg.blade;
        let e = b.hinge_offset_m;
        let (mb, sb, ib) = (b.mass_kg, b.first_moment_kg_m, b.inertia_kg_m2);
        [
            mb,
            sb,
            ib,
            e,
            e * e * mb + 2.0 * e * sb + ib,
            ib + e * sb,
            e * mb + sb,
        ]
    }

    /// The closed-form multiblade equations (docs/rotor-multiblade.md, eqs. MB-1 to MB-6).
    pub(super) fn closed_form(&self) -> SecondOrderModel {
        let nh = self.n_hub();
        let nbl = self.cfg.blades;
        let n = nh + 2 * nbl;
        let nb = nbl as f64;
        let w = self.cfg.rotor_speed_rad_s;
        let [mb, sb, ib, e, i0, i1, _s0] = self.blade_constants();
        let tilt = nh == 5;
        let mut m = Mat::<f64>::zeros(n, n);
        let mut c = Mat::<f64>::zeros(n, n);
        let mut k = Mat::<f64>::zeros(n, n);
        if self.cfg.blade_inertia_at_hub == BladeInertiaAtHub::Included {
            for i in 0..3 {
                m[(i, i)] = nb * mb;
            }
            if tilt {
                m[(3, 3)] = 0.5 * nb * i0;
                m[(4, 4)] = 0.5 * nb * i0;
            }
        }
        if tilt {
            // Gyroscopic moments of the spinning blades: J_z Ω with J_z = N_b I_0.
            c[(3, 4)] = nb * i0 * w;
            c[(4, 3)] = -nb * i0 * w;
        }
        let harm = multiblade_harmonics(nbl);
        for (block, (kr, cr)) in [
            (self.k_flap + w * w * i1, self.c_flap),
            (self.k_lag + w * w * e * sb, self.c_lag),
        ]
        .into_iter()
        .enumerate()
        {
            let off = nh + block * nbl;
            for (j, h) in harm.iter().enumerate() {
                let q = off + j;
                let nf = h.order() as f64;
                let s = match h {
                    MultibladeHarmonic::Collective | MultibladeHarmonic::Differential => nb,
                    _ => 0.5 * nb,
                };
                m[(q, q)] = s * ib;
                c[(q, q)] = s * cr;
                k[(q, q)] = s * (kr - nf * nf * w * w * ib);
                if let MultibladeHarmonic::Cosine(_) = h {
                    let qs = q + 1; // the sine partner follows its cosine
                    c[(q, qs)] = s * 2.0 * nf * w * ib;
                    c[(qs, q)] = -s * 2.0 * nf * w * ib;
                    k[(q, qs)] = s * nf * w * cr;
                    k[(qs, q)] = -s * nf * w * cr;
                }
            }
        }
        // Hub couplings (Tᵀ scaling).
        let beta0 = nh;
        m[(2, beta0)] = nb * sb;
        m[(beta0, 2)] = nb * sb;
        let (z1c, z1s) = (nh + nbl + 1, nh + nbl + 2);
        m[(0, z1s)] = 0.5 * nb * sb;
        m[(z1s, 0)] = 0.5 * nb * sb;
        m[(1, z1c)] = -0.5 * nb * sb;
        m[(z1c, 1)] = -0.5 * nb * sb;
        if tilt {
            let (b1c, b1s) = (nh + 1, nh + 2);
            let h = 0.5 * nb * i1;
            m[(3, b1s)] = h;
            m[(b1s, 3)] = h;
            m[(4, b1c)] = -h;
            m[(b1c, 4)] = -h;
            let g = nb * w * i1;
            c[(b1c, 3)] = g;
            c[(3, b1c)] = -g;
            c[(b1s, 4)] = g;
            c[(4, b1s)] = -g;
        }
        let mut dofs = self.hub_names.clone();
        dofs.extend(self.coords.iter().map(|q| q.name.clone()));
        let mut out = SecondOrderModel { m, c, k, dofs };
        self.mirror(&mut out);
        out
    }

    /// The periodic rotating-frame equations at the azimuth ψ of blade 0 (rad), over
    /// `[hub; β_0…β_{N_b−1}; ζ_0…ζ_{N_b−1}]` (blade angles, rad), built from the Lagrangian
    /// `L = ½q̇ᵀM(ψ)q̇ + q̇ᵀG(ψ)q + ½qᵀ(K_T(ψ) − K_V)q` with Rayleigh damping on the hinges:
    /// `M q̈ + (Ṁ + G − Gᵀ + C_h) q̇ + (Ġ − K_T + K_V) q = [f_A; 0]`. This is the model before the
    /// Coleman transform; [`RotorModel::multiblade_from_rotating`] transforms it.
    pub fn rotating_frame_matrices(&self, psi_rad: f64) -> SecondOrderModel {
        let nh = self.n_hub();
        let nbl = self.cfg.blades;
        let n = nh + 2 * nbl;
        let w = self.cfg.rotor_speed_rad_s;
        let [mb, sb, ib, e, i0, i1, s0] = self.blade_constants();
        let tilt = nh == 5;
        // Value and ψ-derivative of every coefficient.
        let mut mv = Mat::<f64>::zeros(n, n);
        let mut md = Mat::<f64>::zeros(n, n);
        let mut gv = Mat::<f64>::zeros(n, n);
        let mut gd = Mat::<f64>::zeros(n, n);
        let mut kt = Mat::<f64>::zeros(n, n);
        let add = |a: &mut Mat<f64>, i: usize, j: usize, v: f64| a[(i, j)] += v;
        for kb in 0..nbl {
            let psi = psi_rad + 2.0 * PI * kb as f64 / nbl as f64;
            let (s, cs) = psi.sin_cos();
            // e_r = (c, s), e_t = (−s, c); d/dψ e_r = e_t, d/dψ e_t = −e_r.
            let er = [cs, s];
            let et = [-s, cs];
            let (bq, zq) = (nh + kb, nh + nbl + kb);
            for i in 0..3 {
                add(&mut mv, i, i, mb);
            }
            add(&mut mv, bq, bq, ib);
            add(&mut mv, zq, zq, ib);
            // Blade first moment: ḣ·d/dt(S_b(−ζ e_t + β e_z)).
            for i in 0..2 {
                add(&mut mv, i, zq, -sb * et[i]);
                add(&mut mv, zq, i, -sb * et[i]);
                add(&mut md, i, zq, sb * er[i]);
                add(&mut md, zq, i, sb * er[i]);
                add(&mut gv, i, zq, sb * w * er[i]);
                add(&mut gd, i, zq, sb * w * et[i]);
            }
            add(&mut mv, 2, bq, sb);
            add(&mut mv, bq, 2, sb);
            // Centrifugal softening terms of T.
            add(&mut kt, bq, bq, -w * w * i1);
            add(&mut kt, zq, zq, -w * w * e * sb);
            if tilt {
                for i in 0..2 {
                    let ai = 3 + i;
                    for j in 0..2 {
                        let aj = 3 + j;
                        // ½ I_0 ġ², ġ = e_tᵀȧ − Ω e_rᵀa.
                        add(&mut mv, ai, aj, i0 * et[i] * et[j]);
                        add(&mut md, ai, aj, -i0 * (er[i] * et[j] + et[i] * er[j]));
                        add(&mut gv, ai, aj, -i0 * w * et[i] * er[j]);
                        add(&mut gd, ai, aj, -i0 * w * (-er[i] * er[j] + et[i] * et[j]));
                        // ½ I_0 Ω²(e_rᵀa)² − ½ I_0 Ω² g².
                        add(
                            &mut kt,
                            ai,
                            aj,
                            i0 * w * w * (er[i] * er[j] - et[i] * et[j]),
                        );
                    }
                    // −I_1 ġ β̇.
                    add(&mut mv, ai, bq, -i1 * et[i]);
                    add(&mut mv, bq, ai, -i1 * et[i]);
                    add(&mut md, ai, bq, i1 * er[i]);
                    add(&mut md, bq, ai, i1 * er[i]);
                    add(&mut gv, bq, ai, i1 * w * er[i]);
                    add(&mut gd, bq, ai, i1 * w * et[i]);
                    // Ω² I_1 β g.
                    add(&mut kt, bq, ai, w * w * i1 * et[i]);
                    add(&mut kt, ai, bq, w * w * i1 * et[i]);
                    // −S_0 ġ ż_h.
                    add(&mut mv, 2, ai, -s0 * et[i]);
                    add(&mut mv, ai, 2, -s0 * et[i]);
                    add(&mut md, 2, ai, s0 * er[i]);
                    add(&mut md, ai, 2, s0 * er[i]);
                    add(&mut gv, 2, ai, s0 * w * er[i]);
                    add(&mut gd, 2, ai, s0 * w * et[i]);
                }
            }
        }
        if self.cfg.blade_inertia_at_hub == BladeInertiaAtHub::AlreadyInStructure {
            let nb = nbl as f64;
            for i in 0..3 {
                mv[(i, i)] -= nb * mb;
            }
            if tilt {
                mv[(3, 3)] -= 0.5 * nb * i0;
                mv[(4, 4)] -= 0.5 * nb * i0;
            }
        }
        let mut c = Mat::<f64>::zeros(n, n);
        let mut k = Mat::<f64>::zeros(n, n);
        for i in 0..n {
            for j in 0..n {
                c[(i, j)] = w * md[(i, j)] + gv[(i, j)] - gv[(j, i)];
                k[(i, j)] = w * gd[(i, j)] - kt[(i, j)];
            }
        }
        for kb in 0..nbl {
            let (bq, zq) = (nh + kb, nh + nbl + kb);
            c[(bq, bq)] += self.c_flap;
            c[(zq, zq)] += self.c_lag;
            k[(bq, bq)] += self.k_flap;
            k[(zq, zq)] += self.k_lag;
        }
        let mut dofs = self.hub_names.clone();
        for sym in ["flap", "lag"] {
            dofs.extend((0..nbl).map(|kb| format!("blade{kb}.{sym}")));
        }
        let mut out = SecondOrderModel { m: mv, c, k, dofs };
        self.mirror(&mut out);
        out
    }

    /// The Coleman transform of [`RotorModel::rotating_frame_matrices`] at ψ, computed
    /// numerically: with `q_rot = T q_mb`, `T = blkdiag(I_hub, T_N(ψ), T_N(ψ))`, `Ṫ = Ω dT/dψ`,
    ///
    /// ```text
    /// M_mb = TᵀMT,  C_mb = Tᵀ(2MṪ + CT),  K_mb = Tᵀ(MT̈ + CṪ + KT).
    /// ```
    ///
    /// For N_b ≥ 3 it does not depend on ψ and equals [`RotorModel::matrices`]; it exists to show
    /// that (the tests evaluate it at several ψ).
    pub fn multiblade_from_rotating(&self, psi_rad: f64) -> SecondOrderModel {
        let rot = self.rotating_frame_matrices(psi_rad);
        let nh = self.n_hub();
        let nbl = self.cfg.blades;
        let n = nh + 2 * nbl;
        let w = self.cfg.rotor_speed_rad_s;
        let ct = coleman_transform(nbl, psi_rad).expect("blades ≥ 3 and ψ finite");
        let embed = |b: &Mat<f64>, hub: f64| {
            let mut t = Mat::<f64>::zeros(n, n);
            for i in 0..nh {
                t[(i, i)] = hub;
            }
            for blk in 0..2 {
                let o = nh + blk * nbl;
                for i in 0..nbl {
                    for j in 0..nbl {
                        t[(o + i, o + j)] = b[(i, j)];
                    }
                }
            }
            t
        };
        let t = embed(&ct.t, 1.0);
        let td = embed(&ct.dt_dpsi, 0.0) * w;
        let tdd = embed(&ct.d2t_dpsi2, 0.0) * (w * w);
        let tt = t.transpose();
        let m = tt * &rot.m * &t;
        let c = tt * (&rot.m * &td * 2.0 + &rot.c * &t);
        let k = tt * (&rot.m * &tdd + &rot.c * &td + &rot.k * &t);
        SecondOrderModel {
            m,
            c,
            k,
            dofs: self.model.dofs.clone(),
        }
    }

    /// The indices (into [`RotorModel::matrices`]) of the multiblade coordinates that load the
    /// hub.
    pub fn hub_loading_indices(&self) -> Vec<usize> {
        let nh = self.n_hub();
        self.coords
            .iter()
            .enumerate()
            .filter(|(_, q)| q.loads_hub)
            .map(|(j, _)| nh + j)
            .collect()
    }

    /// The model reduced to the hub DOFs and the hub-loading coordinates (the others are exactly
    /// decoupled from the hub: they neither load it nor are excited by it), hub DOFs first.
    pub fn hub_coupled_model(&self) -> &SecondOrderModel {
        &self.coupled
    }

    pub(super) fn reduce_to_hub_coupled(&self) -> SecondOrderModel {
        let mut keep: Vec<usize> = (0..self.n_hub()).collect();
        keep.extend(self.hub_loading_indices());
        let pick =
            |a: &Mat<f64>| Mat::from_fn(keep.len(), keep.len(), |i, j| a[(keep[i], keep[j])]);
        SecondOrderModel {
            m: pick(&self.model.m),
            c: pick(&self.model.c),
            k: pick(&self.model.k),
            dofs: keep.iter().map(|&i| self.model.dofs[i].clone()).collect(),
        }
    }
}
