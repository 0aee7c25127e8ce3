//! Built-in subsystem forms: a 6-DOF rigid-body flight-mechanics block from stability and control
//! derivatives, its substitution for the free rigid-body modes of a modal plant, and a
//! second-order servo actuator.
//!
//! # Flight mechanics (Padfield, *Helicopter Flight Dynamics*, ch. 4 convention)
//!
//! Body axes at the centre of gravity (CG): x forward, y starboard, z down. Perturbation
//! velocities `u, v, w` (m/s), rates `p, q, r` (rad/s), Euler-angle perturbations `φ, θ, ψ` (rad)
//! about a wings-level trim (`Φₑ = 0`, no trim rates, no trim sideslip `Vₑ = 0`) with trim body
//! velocities `Uₑ, Wₑ` and trim pitch attitude `Θₑ`. The derivatives are mass-normalised: force
//! derivatives are divided by the mass (`X_u = (∂X/∂u)/m`, 1/s), moment derivatives by the inertia
//! (`M_q = (∂M/∂q)/I_yy`, 1/s); the rolling and yawing ones are Padfield's primed derivatives
//! (`L'`, `N'`, with the product of inertia `I_xz` already folded in). The linearised equations:
//!
//! ```text
//! u̇ = X_u u + X_w w + (X_q − Wₑ) q − g cosΘₑ θ                 + X_δ δ + a_x,ext
//! ẇ = Z_u u + Z_w w + (Z_q + Uₑ) q − g sinΘₑ θ                 + Z_δ δ + a_z,ext
//! q̇ = M_u u + M_w w + M_q q                                      + M_δ δ + q̇_ext
//! θ̇ = q
//! v̇ = Y_v v + (Y_p + Wₑ) p + (Y_r − Uₑ) r + g cosΘₑ φ           + Y_δ δ + a_y,ext
//! ṗ = L_v v + L_p p + L_r r                                      + L_δ δ + ṗ_ext
//! ṙ = N_v v + N_p p + N_r r                                      + N_δ δ + ṙ_ext
//! φ̇ = p + tanΘₑ r
//! ψ̇ = secΘₑ r
//! ```
//!
//! States in that order (`[u, w, q, θ]` for a longitudinal-only model; `ψ` is kept in the
//! six-DOF model because the substitution needs the full attitude). The `_ext` inputs are
//! external generalised accelerations at the CG (force/mass, inertia⁻¹·moment), so that the block
//! can be joined to loads by named signals. Outputs: the states, and the body-axis inertial
//! accelerations at the CG, linearised: `a_x = u̇ + Wₑ q`, `a_y = v̇ + Uₑ r − Wₑ p`,
//! `a_z = ẇ − Uₑ q` (gravity excluded, i.e. kinematic acceleration), and `ṗ, q̇, ṙ`.
//!
//! # Substitution for the free rigid-body modes
//!
//! A free-free modal plant (states `(η₁, η̇₁, η₂, η̇₂, …)`, the layout of rotorvib-cms's export)
//! whose first six modes are rigid-body has, for them, `η̈_r = Φ_rᵀ g u` and nothing else. With
//! the mass-normalised rigid modes spanning the six rigid motions, `Φ_r = T_rb Ψ` where `T_rb`
//! moves the structure rigidly with the CG and `Ψ` (6×6) gives the CG motion
//! `ξ = [d; ϑ] = Ψ η_r` in body axes (translations d, small rotation vector ϑ). Mass
//! normalisation `Φ_rᵀ M Φ_r = I` is `Ψᵀ M_rb Ψ = I` with `M_rb = T_rbᵀ M T_rb` the 6×6
//! rigid-body mass matrix at the CG in body axes, so `Ψ⁻¹ = Ψᵀ M_rb` and the free rigid body is
//! `ξ̈ = Ψ Φ_rᵀ g u = M_rb⁻¹ (T_rbᵀ g u)`: the generalised load at the CG divided by the inertia.
//! [`substitute_rigid_body`] removes the free rigid dynamics and puts the flight block in their
//! place: body velocities `ν = (u, v, w, p, q, r) = ξ̇`, forced by the structure's loads through
//! the external-acceleration inputs `Ψ Φ_rᵀ g u` (the mass is counted once, in `M_rb`, which
//! the derivatives are normalised by: no second rigid-body inertia). The rigid modal coordinates
//! of the new plant are `η_r = Ψ⁻¹ ξ` and `η̇_r = Ψ⁻¹ ν`, with
//! `ϑ = (φ − sinΘₑ ψ, θ, cosΘₑ ψ)` and positions `d` obtained from
//! `ḋ = (u, v, w) + ϑ × (Uₑ, 0, Wₑ)` (three extra kinematic states), so that every sensor of the
//! structure keeps its meaning.

use crate::poles::{PoleInfo, damp};
use crate::{Channel, Quantity, SsError, StateSpace};
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatRef, Par, c64};
use std::ops::Range;
use thiserror::Error;

/// Errors of the built-in blocks.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum BlockError {
    /// A parameter is out of range or not finite.
    #[error("{what}: {reason}")]
    BadValue {
        /// The parameter (`"servo 'act1' damping_ratio"`).
        what: String,
        /// Why it is refused.
        reason: String,
    },
    /// The plant handed to the substitution is not in the modal layout.
    #[error(
        "the plant is not in modal form (2x2 blocks [[0, 1], [-w^2, -2 zeta w]] on the diagonal): entry ({row}, {col}) (1-based) is {value}"
    )]
    NotModal {
        /// 1-based row.
        row: usize,
        /// 1-based column.
        col: usize,
        /// The offending entry.
        value: f64,
    },
    /// The plant does not start with exactly six rigid-body modes.
    #[error(
        "the substitution needs the first six modes to be rigid-body (|w| < {threshold_rad_s} rad/s) and no others: found {found} leading rigid-body modes and {total} in all"
    )]
    RigidModeCount {
        /// Leading rigid-body modes found.
        found: usize,
        /// All rigid-body modes found.
        total: usize,
        /// The threshold used, rad/s.
        threshold_rad_s: f64,
    },
    /// `Ψᵀ M_rb Ψ` is not the identity.
    #[error(
        "the rigid-body modes are not mass-normalised: |Psi^T M_rb Psi - I| reaches {max_error:.3e} at ({row}, {col}) (1-based)"
    )]
    NotMassNormalised {
        /// Largest deviation.
        max_error: f64,
        /// 1-based row of it.
        row: usize,
        /// 1-based column of it.
        col: usize,
    },
    /// A matrix argument has the wrong shape.
    #[error("{name} is {rows}x{cols}, expected {expected}")]
    Shape {
        /// Which argument.
        name: &'static str,
        /// Its rows.
        rows: usize,
        /// Its columns.
        cols: usize,
        /// The shape it must have.
        expected: String,
    },
    /// The flight model lacks what the substitution needs.
    #[error("flight model '{name}': {reason}")]
    Incomplete {
        /// The flight model's name.
        name: String,
        /// What is missing.
        reason: String,
    },
    /// The eigenvalue solver failed.
    #[error("the eigenvalue solver did not converge on A ({n}x{n})")]
    EigenFailed {
        /// The state dimension.
        n: usize,
    },
    /// An error of the state-space core (channel names, shapes).
    #[error(transparent)]
    Ss(#[from] SsError),
}

fn finite(what: impl FnOnce() -> String, v: f64) -> Result<f64, BlockError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(BlockError::BadValue {
            what: what(),
            reason: format!("must be finite, got {v}"),
        })
    }
}

fn mul(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    let mut out = Mat::<f64>::zeros(a.nrows(), b.ncols());
    matmul(out.as_mut(), Accum::Replace, a, b, 1.0, Par::Seq);
    out
}

/// The trim condition of a [`FlightModel`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trim {
    /// Trim body-axis forward velocity `Uₑ`, m/s.
    pub u0_m_s: f64,
    /// Trim body-axis vertical velocity `Wₑ`, m/s (z down).
    pub w0_m_s: f64,
    /// Trim pitch attitude `Θₑ`, rad (|Θₑ| < π/2).
    pub theta0_rad: f64,
    /// Gravitational acceleration g, m/s² (9.80665 on Earth; 0 removes the gravity terms).
    pub gravity_m_s2: f64,
}

/// Longitudinal stability derivatives, mass-normalised (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Longitudinal {
    /// `X_u`, 1/s.
    pub x_u: f64,
    /// `X_w`, 1/s.
    pub x_w: f64,
    /// `X_q`, m/(s·rad).
    pub x_q: f64,
    /// `Z_u`, 1/s.
    pub z_u: f64,
    /// `Z_w`, 1/s.
    pub z_w: f64,
    /// `Z_q`, m/(s·rad).
    pub z_q: f64,
    /// `M_u`, rad/(m·s).
    pub m_u: f64,
    /// `M_w`, rad/(m·s).
    pub m_w: f64,
    /// `M_q`, 1/s.
    pub m_q: f64,
}

/// Lateral-directional stability derivatives, mass-normalised (rolling and yawing ones primed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lateral {
    /// `Y_v`, 1/s.
    pub y_v: f64,
    /// `Y_p`, m/(s·rad).
    pub y_p: f64,
    /// `Y_r`, m/(s·rad).
    pub y_r: f64,
    /// `L'_v`, rad/(m·s).
    pub l_v: f64,
    /// `L'_p`, 1/s.
    pub l_p: f64,
    /// `L'_r`, 1/s.
    pub l_r: f64,
    /// `N'_v`, rad/(m·s).
    pub n_v: f64,
    /// `N'_p`, 1/s.
    pub n_p: f64,
    /// `N'_r`, 1/s.
    pub n_r: f64,
}

/// Control derivatives of one named control input (per unit of the control's quantity).
#[derive(Debug, Clone, PartialEq)]
pub struct ControlDerivatives {
    /// The control input channel (for example `theta0` as a [`Quantity::Rotation`]).
    pub channel: Channel,
    /// `X_δ`, m/s² per unit.
    pub x: f64,
    /// `Y_δ`, m/s² per unit.
    pub y: f64,
    /// `Z_δ`, m/s² per unit.
    pub z: f64,
    /// `L'_δ`, rad/s² per unit.
    pub l: f64,
    /// `M_δ`, rad/s² per unit.
    pub m: f64,
    /// `N'_δ`, rad/s² per unit.
    pub n: f64,
}

/// A rigid-body flight-mechanics model from stability and control derivatives.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightModel {
    /// Channel prefix: outputs are `{name}.u`, `{name}.ax`, …
    pub name: String,
    /// Trim condition.
    pub trim: Trim,
    /// Longitudinal derivatives.
    pub longitudinal: Longitudinal,
    /// Lateral-directional derivatives (`None`: longitudinal block only, states `[u, w, q, θ]`).
    pub lateral: Option<Lateral>,
    /// Control inputs with their derivatives.
    pub controls: Vec<ControlDerivatives>,
}

/// Index of each ν = (u, v, w, p, q, r) component in the six-DOF state vector
/// `[u, w, q, θ, v, p, r, φ, ψ]`.
const NU_ROWS: [usize; 6] = [0, 4, 1, 5, 2, 6];

/// The block's matrices with inputs `[controls, external accelerations]`.
struct FlightMatrices {
    a: Mat<f64>,
    b: Mat<f64>,
    c: Mat<f64>,
    d: Mat<f64>,
    inputs: Vec<Channel>,
    outputs: Vec<Channel>,
    n_controls: usize,
}

fn check_flight(model: &FlightModel) -> Result<(), BlockError> {
    let nm = &model.name;
    let t = &model.trim;
    for (k, v) in [
        ("u0_m_s", t.u0_m_s),
        ("w0_m_s", t.w0_m_s),
        ("theta0_rad", t.theta0_rad),
        ("gravity_m_s2", t.gravity_m_s2),
    ] {
        finite(|| format!("flight model '{nm}' trim {k}"), v)?;
    }
    if t.theta0_rad.abs() >= 0.5 * std::f64::consts::PI {
        return Err(BlockError::BadValue {
            what: format!("flight model '{nm}' trim theta0_rad"),
            reason: format!(
                "the Euler-angle kinematics are singular at |theta| = pi/2, got {}",
                t.theta0_rad
            ),
        });
    }
    if t.gravity_m_s2 < 0.0 {
        return Err(BlockError::BadValue {
            what: format!("flight model '{nm}' trim gravity_m_s2"),
            reason: format!("must be non-negative, got {}", t.gravity_m_s2),
        });
    }
    let l = &model.longitudinal;
    for (k, v) in [
        ("x_u", l.x_u),
        ("x_w", l.x_w),
        ("x_q", l.x_q),
        ("z_u", l.z_u),
        ("z_w", l.z_w),
        ("z_q", l.z_q),
        ("m_u", l.m_u),
        ("m_w", l.m_w),
        ("m_q", l.m_q),
    ] {
        finite(|| format!("flight model '{nm}' derivative {k}"), v)?;
    }
    if let Some(la) = &model.lateral {
        for (k, v) in [
            ("y_v", la.y_v),
            ("y_p", la.y_p),
            ("y_r", la.y_r),
            ("l_v", la.l_v),
            ("l_p", la.l_p),
            ("l_r", la.l_r),
            ("n_v", la.n_v),
            ("n_p", la.n_p),
            ("n_r", la.n_r),
        ] {
            finite(|| format!("flight model '{nm}' derivative {k}"), v)?;
        }
    }
    for c in &model.controls {
        for (k, v) in [
            ("x", c.x),
            ("y", c.y),
            ("z", c.z),
            ("l", c.l),
            ("m", c.m),
            ("n", c.n),
        ] {
            finite(
                || {
                    format!(
                        "flight model '{nm}' control '{}' derivative {k}",
                        c.channel.name
                    )
                },
                v,
            )?;
        }
        if model.lateral.is_none() && (c.y != 0.0 || c.l != 0.0 || c.n != 0.0) {
            return Err(BlockError::BadValue {
                what: format!("flight model '{nm}' control '{}'", c.channel.name),
                reason: "has lateral derivatives (y, l, n) but the model is longitudinal only"
                    .into(),
            });
        }
    }
    Ok(())
}

fn flight_matrices(model: &FlightModel) -> Result<FlightMatrices, BlockError> {
    check_flight(model)?;
    let t = &model.trim;
    let lo = &model.longitudinal;
    let (st, ct) = t.theta0_rad.sin_cos();
    let g = t.gravity_m_s2;
    let (u0, w0) = (t.u0_m_s, t.w0_m_s);
    let six = model.lateral.is_some();
    let n = if six { 9 } else { 4 };
    let mut a = Mat::<f64>::zeros(n, n);
    // Longitudinal rows: u, w, q, θ.
    a[(0, 0)] = lo.x_u;
    a[(0, 1)] = lo.x_w;
    a[(0, 2)] = lo.x_q - w0;
    a[(0, 3)] = -g * ct;
    a[(1, 0)] = lo.z_u;
    a[(1, 1)] = lo.z_w;
    a[(1, 2)] = lo.z_q + u0;
    a[(1, 3)] = -g * st;
    a[(2, 0)] = lo.m_u;
    a[(2, 1)] = lo.m_w;
    a[(2, 2)] = lo.m_q;
    a[(3, 2)] = 1.0;
    if let Some(la) = &model.lateral {
        // Lateral rows: v, p, r, φ, ψ at 4..9.
        a[(4, 4)] = la.y_v;
        a[(4, 5)] = la.y_p + w0;
        a[(4, 6)] = la.y_r - u0;
        a[(4, 7)] = g * ct;
        a[(5, 4)] = la.l_v;
        a[(5, 5)] = la.l_p;
        a[(5, 6)] = la.l_r;
        a[(6, 4)] = la.n_v;
        a[(6, 5)] = la.n_p;
        a[(6, 6)] = la.n_r;
        a[(7, 5)] = 1.0;
        a[(7, 6)] = st / ct;
        a[(8, 6)] = 1.0 / ct;
    }
    let nc = model.controls.len();
    // External generalised accelerations: (ax, az, qdot) or (ax, ay, az, pdot, qdot, rdot).
    let ext: Vec<(&str, Quantity, usize)> = if six {
        vec![
            ("ax_ext", Quantity::Acceleration, 0),
            ("ay_ext", Quantity::Acceleration, 4),
            ("az_ext", Quantity::Acceleration, 1),
            ("pdot_ext", Quantity::AngularAcceleration, 5),
            ("qdot_ext", Quantity::AngularAcceleration, 2),
            ("rdot_ext", Quantity::AngularAcceleration, 6),
        ]
    } else {
        vec![
            ("ax_ext", Quantity::Acceleration, 0),
            ("az_ext", Quantity::Acceleration, 1),
            ("qdot_ext", Quantity::AngularAcceleration, 2),
        ]
    };
    let m = nc + ext.len();
    let mut b = Mat::<f64>::zeros(n, m);
    for (j, c) in model.controls.iter().enumerate() {
        b[(0, j)] = c.x;
        b[(1, j)] = c.z;
        b[(2, j)] = c.m;
        if six {
            b[(4, j)] = c.y;
            b[(5, j)] = c.l;
            b[(6, j)] = c.n;
        }
    }
    for (k, &(_, _, row)) in ext.iter().enumerate() {
        b[(row, nc + k)] = 1.0;
    }
    let mut inputs: Vec<Channel> = model.controls.iter().map(|c| c.channel.clone()).collect();
    inputs.extend(
        ext.iter()
            .map(|&(s, q, _)| Channel::new(format!("{}.{s}", model.name), q)),
    );
    // Outputs: the states, then the CG accelerations.
    let state_names: &[(&str, Quantity)] = &[
        ("u", Quantity::Velocity),
        ("w", Quantity::Velocity),
        ("q", Quantity::AngularVelocity),
        ("theta", Quantity::Rotation),
        ("v", Quantity::Velocity),
        ("p", Quantity::AngularVelocity),
        ("r", Quantity::AngularVelocity),
        ("phi", Quantity::Rotation),
        ("psi", Quantity::Rotation),
    ];
    let mut outputs: Vec<Channel> = state_names[..n]
        .iter()
        .map(|&(s, q)| Channel::new(format!("{}.{s}", model.name), q))
        .collect();
    // Acceleration rows as combinations of a state-derivative row plus states:
    // (name, quantity, derivative row, [(state, coefficient)]).
    type AccRow = (&'static str, Quantity, usize, Vec<(usize, f64)>);
    let mut acc: Vec<AccRow> = vec![
        ("ax", Quantity::Acceleration, 0, vec![(2, w0)]),
        ("az", Quantity::Acceleration, 1, vec![(2, -u0)]),
        ("qdot", Quantity::AngularAcceleration, 2, vec![]),
    ];
    if six {
        acc.insert(
            1,
            ("ay", Quantity::Acceleration, 4, vec![(6, u0), (5, -w0)]),
        );
        acc.insert(3, ("pdot", Quantity::AngularAcceleration, 5, vec![]));
        acc.push(("rdot", Quantity::AngularAcceleration, 6, vec![]));
    }
    let p = n + acc.len();
    let mut c = Mat::<f64>::zeros(p, n);
    let mut d = Mat::<f64>::zeros(p, m);
    for i in 0..n {
        c[(i, i)] = 1.0;
    }
    for (k, (s, q, dot, extra)) in acc.iter().enumerate() {
        let row = n + k;
        for j in 0..n {
            c[(row, j)] = a[(*dot, j)];
        }
        for &(j, v) in extra {
            c[(row, j)] += v;
        }
        for j in 0..m {
            d[(row, j)] = b[(*dot, j)];
        }
        outputs.push(Channel::new(format!("{}.{s}", model.name), *q));
    }
    Ok(FlightMatrices {
        a,
        b,
        c,
        d,
        inputs,
        outputs,
        n_controls: nc,
    })
}

/// The flight-mechanics block of `model` as a plant (equations in the module documentation).
///
/// States `[u, w, q, θ]` (longitudinal) or `[u, w, q, θ, v, p, r, φ, ψ]` (six-DOF). Inputs: the
/// controls in the order given, then the external generalised accelerations
/// `{name}.ax_ext, {name}.ay_ext, {name}.az_ext, {name}.pdot_ext, {name}.qdot_ext,
/// {name}.rdot_ext` (longitudinal: `ax_ext, az_ext, qdot_ext`). Outputs: the states
/// `{name}.u, .w, .q, .theta, .v, .p, .r, .phi, .psi`, then the CG accelerations
/// `{name}.ax, .ay, .az, .pdot, .qdot, .rdot` (longitudinal: `ax, az, qdot`).
///
/// # Errors
/// [`BlockError::BadValue`] for a non-finite value, `|Θₑ| ≥ π/2`, negative g, or lateral control
/// derivatives on a longitudinal model; [`BlockError::Ss`] for clashing channel names.
///
/// ```
/// use rotorvib_ss::blocks::{flight_block, FlightModel, Longitudinal, Trim};
/// // Short period only (no speed or gravity coupling): λ² − (Z_w + M_q)λ + Z_w M_q − U M_w = 0.
/// let model = FlightModel {
///     name: "fm".into(),
///     trim: Trim { u0_m_s: 50.0, w0_m_s: 0.0, theta0_rad: 0.0, gravity_m_s2: 0.0 },
///     longitudinal: Longitudinal { x_u: 0.0, x_w: 0.0, x_q: 0.0, z_u: 0.0, z_w: -1.0, z_q: 0.0,
///                                  m_u: 0.0, m_w: -0.05, m_q: -2.0 },
///     lateral: None,
///     controls: vec![],
/// };
/// let sys = flight_block(&model).unwrap();
/// assert_eq!(sys.n_states(), 4);
/// assert_eq!(sys.a()[(1, 2)], 50.0); // Z_q + U
/// ```
pub fn flight_block(model: &FlightModel) -> Result<StateSpace, BlockError> {
    let f = flight_matrices(model)?;
    Ok(StateSpace::new(f.a, f.b, f.c, f.d, f.inputs, f.outputs)?)
}

/// The map between rigid-body modal coordinates and the CG body motion:
/// `ξ = [d; ϑ] = Ψ η_r`, `η_r = Ψ⁻¹ ξ = Ψᵀ M_rb ξ`.
#[derive(Debug, Clone)]
pub struct RigidModeMap {
    psi: Mat<f64>,
    psi_inv: Mat<f64>,
}

impl RigidModeMap {
    /// From the rigid mode shapes at the CG in body axes, `psi` (6×6: rows x, y, z translation
    /// (m) and x, y, z rotation (rad) per unit modal coordinate), and the rigid-body mass matrix
    /// at the CG in body axes `mass_matrix` (6×6: kg and kg·m²). Checks the mass normalisation
    /// `Ψᵀ M_rb Ψ = I` to a relative 10⁻⁶ and then uses `Ψ⁻¹ = Ψᵀ M_rb` (no inversion).
    ///
    /// # Errors
    /// [`BlockError::Shape`] for shapes other than 6×6; [`BlockError::BadValue`] for non-finite
    /// entries; [`BlockError::NotMassNormalised`] when the check fails.
    ///
    /// ```
    /// use faer::Mat;
    /// use rotorvib_ss::blocks::RigidModeMap;
    /// // A 4 kg body with inertias 1 kg m²: Ψ = diag(1/2, 1/2, 1/2, 1, 1, 1).
    /// let m = Mat::from_fn(6, 6, |i, j| if i == j { if i < 3 { 4.0 } else { 1.0 } } else { 0.0 });
    /// let psi = Mat::from_fn(6, 6, |i, j| if i == j { if i < 3 { 0.5 } else { 1.0 } } else { 0.0 });
    /// let map = RigidModeMap::from_shapes_at_cg(psi, &m).unwrap();
    /// assert_eq!(map.to_modal()[(0, 0)], 2.0);
    /// ```
    pub fn from_shapes_at_cg(psi: Mat<f64>, mass_matrix: &Mat<f64>) -> Result<Self, BlockError> {
        for (name, m) in [("psi", &psi), ("mass_matrix", mass_matrix)] {
            if m.nrows() != 6 || m.ncols() != 6 {
                return Err(BlockError::Shape {
                    name,
                    rows: m.nrows(),
                    cols: m.ncols(),
                    expected: "6x6".into(),
                });
            }
            for j in 0..6 {
                for i in 0..6 {
                    finite(|| format!("{name} entry ({}, {})", i + 1, j + 1), m[(i, j)])?;
                }
            }
        }
        let psi_inv = mul(psi.as_ref().transpose(), mass_matrix.as_ref());
        let check = mul(psi_inv.as_ref(), psi.as_ref());
        let (mut worst, mut at) = (0.0f64, (0, 0));
        for j in 0..6 {
            for i in 0..6 {
                let e = (check[(i, j)] - f64::from(i == j)).abs();
                if e > worst {
                    worst = e;
                    at = (i, j);
                }
            }
        }
        if worst > 1e-6 || !worst.is_finite() {
            return Err(BlockError::NotMassNormalised {
                max_error: worst,
                row: at.0 + 1,
                col: at.1 + 1,
            });
        }
        Ok(RigidModeMap { psi, psi_inv })
    }

    /// Rigid mode shapes at a reference node (6×6: rows translation x, y, z and rotation x, y, z
    /// in structural axes) taken to the CG in body axes: with the node at `r = node − cg`
    /// (structural axes, m), the CG translation is `t_cg = t_node − ϑ × r`, and both vectors are
    /// rotated by `structure_to_body` (a proper rotation matrix R, body = R·structural; the
    /// usual airframe axes x aft, y starboard, z up give R = diag(−1, 1, −1)). The result goes to
    /// [`RigidModeMap::from_shapes_at_cg`] with the mass matrix at the CG in body axes.
    ///
    /// # Errors
    /// [`BlockError::Shape`] for a shape other than 6×6; [`BlockError::BadValue`] if R is not a
    /// proper rotation (RᵀR = I, det R = +1, to 10⁻⁹) or an entry is not finite.
    pub fn shapes_at_cg(
        shapes_at_node: &Mat<f64>,
        node_minus_cg_m: [f64; 3],
        structure_to_body: [[f64; 3]; 3],
    ) -> Result<Mat<f64>, BlockError> {
        if shapes_at_node.nrows() != 6 || shapes_at_node.ncols() != 6 {
            return Err(BlockError::Shape {
                name: "shapes_at_node",
                rows: shapes_at_node.nrows(),
                cols: shapes_at_node.ncols(),
                expected: "6x6".into(),
            });
        }
        let r = structure_to_body;
        let mut orth = 0.0f64;
        for i in 0..3 {
            for j in 0..3 {
                let s: f64 = (0..3).map(|k| r[k][i] * r[k][j]).sum();
                orth = orth.max((s - f64::from(i == j)).abs());
            }
        }
        let det = r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1])
            - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
            + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]);
        if !(orth < 1e-9 && (det - 1.0).abs() < 1e-9) {
            return Err(BlockError::BadValue {
                what: "structure_to_body".into(),
                reason: format!(
                    "must be a proper rotation (orthogonality error {orth:.2e}, determinant {det})"
                ),
            });
        }
        let off = node_minus_cg_m;
        let mut out = Mat::<f64>::zeros(6, 6);
        for j in 0..6 {
            let t = [
                shapes_at_node[(0, j)],
                shapes_at_node[(1, j)],
                shapes_at_node[(2, j)],
            ];
            let th = [
                shapes_at_node[(3, j)],
                shapes_at_node[(4, j)],
                shapes_at_node[(5, j)],
            ];
            // ϑ × r
            let cr = [
                th[1] * off[2] - th[2] * off[1],
                th[2] * off[0] - th[0] * off[2],
                th[0] * off[1] - th[1] * off[0],
            ];
            let tcg = [t[0] - cr[0], t[1] - cr[1], t[2] - cr[2]];
            for i in 0..3 {
                out[(i, j)] = (0..3).map(|k| r[i][k] * tcg[k]).sum();
                out[(3 + i, j)] = (0..3).map(|k| r[i][k] * th[k]).sum();
            }
        }
        for j in 0..6 {
            for i in 0..6 {
                finite(
                    || format!("rigid shape entry ({}, {})", i + 1, j + 1),
                    out[(i, j)],
                )?;
            }
        }
        Ok(out)
    }

    /// `Ψ` (6×6): CG body motion per unit rigid modal coordinate.
    pub fn to_body(&self) -> &Mat<f64> {
        &self.psi
    }

    /// `Ψ⁻¹ = Ψᵀ M_rb` (6×6): rigid modal coordinates per unit CG body motion.
    pub fn to_modal(&self) -> &Mat<f64> {
        &self.psi_inv
    }
}

/// What [`substitute_rigid_body`] needs.
#[derive(Debug, Clone)]
pub struct RigidSubstitution {
    /// The six-DOF flight model (lateral derivatives required).
    pub flight: FlightModel,
    /// The rigid modal coordinates ↔ CG body motion map.
    pub map: RigidModeMap,
    /// Modes with `|ω| = √|A[2i+1, 2i]|` below this are rigid-body, rad/s.
    pub rigid_threshold_rad_s: f64,
    /// `∂y/∂η̈_r` of every output (p×6): the rigid modal acceleration coefficients of the
    /// acceleration outputs (recovery row times rigid mode shape), zero rows for displacement and
    /// velocity outputs. They carry the new rigid-body accelerations into the sensors.
    pub rigid_accel_rows: Mat<f64>,
}

/// The rigid acceleration rows `∂y/∂η̈_r` (p×6) of a modal plant, read from displacement
/// twins: for each pair `(acceleration output, displacement output of the same point and
/// direction)`, the twin's C entries on the six rigid `η` states are the rigid shape row
/// `cφ_r`. Angular accelerations pair with rotations. Outputs not listed get zero rows; an
/// acceleration output left out is an error, because its rigid contribution would be lost.
///
/// # Errors
/// [`BlockError::Ss`] for an unknown channel; [`BlockError::BadValue`] for a pair of the wrong
/// quantities or an acceleration output without a twin; [`BlockError::Shape`] for a plant with
/// fewer than 12 states.
pub fn rigid_accel_rows(
    modal: &StateSpace,
    pairs: &[(&str, &str)],
) -> Result<Mat<f64>, BlockError> {
    let p = modal.n_outputs();
    if modal.n_states() < 12 {
        return Err(BlockError::Shape {
            name: "modal plant A",
            rows: modal.n_states(),
            cols: modal.n_states(),
            expected: "at least 12 states (six rigid modes)".into(),
        });
    }
    let mut rows = Mat::<f64>::zeros(p, 6);
    let mut done = vec![false; p];
    for &(acc, disp) in pairs {
        let (ia, id) = (modal.output_index(acc)?, modal.output_index(disp)?);
        let (qa, qd) = (modal.outputs()[ia].quantity, modal.outputs()[id].quantity);
        let ok = matches!(
            (qa, qd),
            (Quantity::Acceleration, Quantity::Displacement)
                | (Quantity::AngularAcceleration, Quantity::Rotation)
        );
        if !ok {
            return Err(BlockError::BadValue {
                what: format!("rigid acceleration twin ('{acc}', '{disp}')"),
                reason: format!(
                    "pairs an {qa} output with a {qd} output; expected acceleration with displacement or angular_acceleration with rotation"
                ),
            });
        }
        for k in 0..6 {
            rows[(ia, k)] = modal.c()[(id, 2 * k)];
        }
        done[ia] = true;
    }
    for (o, ch) in modal.outputs().iter().enumerate() {
        if !done[o]
            && matches!(
                ch.quantity,
                Quantity::Acceleration | Quantity::AngularAcceleration
            )
        {
            return Err(BlockError::BadValue {
                what: format!("rigid acceleration rows, output '{}'", ch.name),
                reason: "an acceleration output needs a displacement (or rotation) twin".into(),
            });
        }
    }
    Ok(rows)
}

/// The plant after [`substitute_rigid_body`].
#[derive(Debug, Clone)]
pub struct Substituted {
    /// States `[u, w, q, θ, v, p, r, φ, ψ, d_x, d_y, d_z, elastic states…]`; inputs: the modal
    /// plant's, then the flight controls; outputs: the modal plant's, then the flight block's
    /// (states and CG accelerations).
    pub plant: StateSpace,
    /// The flight states (the twelve that replace the rigid modal states).
    pub flight_states: Range<usize>,
    /// The elastic modal states, in the modal plant's order.
    pub elastic_states: Range<usize>,
}

/// Checks the modal layout and returns the number of leading rigid modes.
fn modal_layout(a: &Mat<f64>, threshold: f64) -> Result<(usize, usize), BlockError> {
    let n = a.nrows();
    if !n.is_multiple_of(2) {
        return Err(BlockError::NotModal {
            row: n,
            col: n,
            value: a[(n - 1, n - 1)],
        });
    }
    for j in 0..n {
        for i in 0..n {
            let (bi, bj) = (i / 2, j / 2);
            let v = a[(i, j)];
            let ok = if bi != bj {
                v == 0.0
            } else if i % 2 == 0 {
                v == f64::from(j % 2 == 1)
            } else {
                true
            };
            if !ok {
                return Err(BlockError::NotModal {
                    row: i + 1,
                    col: j + 1,
                    value: v,
                });
            }
        }
    }
    let rigid: Vec<bool> = (0..n / 2)
        .map(|k| a[(2 * k + 1, 2 * k)].abs().sqrt() < threshold)
        .collect();
    let leading = rigid.iter().take_while(|&&r| r).count();
    let total = rigid.iter().filter(|&&r| r).count();
    Ok((leading, total))
}

/// Replaces the free rigid-body dynamics of a modal plant by a flight-mechanics block (see the
/// module documentation for the mapping).
///
/// The modal plant has states `(η₁, η̇₁, η₂, η̇₂, …)` with 2×2 blocks `[[0, 1], [−ω², −2ζω]]`;
/// its first six modes must be rigid-body (and no other). The twelve rigid states are replaced by
/// the nine flight states and the three CG position perturbations; the elastic states are kept
/// as they are, so without elastic–rigid coupling the elastic poles are unchanged and the rigid
/// part has exactly the flight block's poles (plus three position integrators at 0).
///
/// # Errors
/// [`BlockError::NotModal`], [`BlockError::RigidModeCount`] for the modal plant;
/// [`BlockError::Incomplete`] for a longitudinal-only flight model; [`BlockError::Shape`] for
/// `rigid_accel_rows`; [`BlockError::BadValue`] for a bad threshold; [`BlockError::Ss`] when a
/// flight channel name clashes with a plant channel.
pub fn substitute_rigid_body(
    modal: &StateSpace,
    sub: &RigidSubstitution,
) -> Result<Substituted, BlockError> {
    let thr = sub.rigid_threshold_rad_s;
    if !(thr.is_finite() && thr > 0.0) {
        return Err(BlockError::BadValue {
            what: "rigid_threshold_rad_s".into(),
            reason: format!("must be positive and finite, got {thr}"),
        });
    }
    if sub.flight.lateral.is_none() {
        return Err(BlockError::Incomplete {
            name: sub.flight.name.clone(),
            reason: "the substitution of six rigid-body modes needs the lateral derivatives too"
                .into(),
        });
    }
    let a_old = modal.a();
    let n = modal.n_states();
    if n < 12 {
        return Err(BlockError::RigidModeCount {
            found: n / 2,
            total: n / 2,
            threshold_rad_s: thr,
        });
    }
    let (leading, total) = modal_layout(a_old, thr)?;
    if leading != 6 || total != 6 {
        return Err(BlockError::RigidModeCount {
            found: leading,
            total,
            threshold_rad_s: thr,
        });
    }
    let (m, p) = (modal.n_inputs(), modal.n_outputs());
    let ra = &sub.rigid_accel_rows;
    if ra.nrows() != p || ra.ncols() != 6 {
        return Err(BlockError::Shape {
            name: "rigid_accel_rows",
            rows: ra.nrows(),
            cols: ra.ncols(),
            expected: format!("{p}x6 (outputs x rigid modes)"),
        });
    }
    let fm = flight_matrices(&sub.flight)?;
    let nc = fm.n_controls;
    let t = &sub.flight.trim;
    let (st, ct) = t.theta0_rad.sin_cos();
    let psi = sub.map.to_body();
    let psi_inv = sub.map.to_modal();

    // Flight part: z_f = [u, w, q, θ, v, p, r, φ, ψ, d_x, d_y, d_z] (12).
    let nf = 12;
    let mut af = Mat::<f64>::zeros(nf, nf);
    af.as_mut()
        .submatrix_mut(0, 0, 9, 9)
        .copy_from(fm.a.as_ref());
    // ϑ = E (φ, θ, ψ) as rows over z_f.
    let mut th = Mat::<f64>::zeros(3, nf);
    th[(0, 7)] = 1.0;
    th[(0, 8)] = -st;
    th[(1, 3)] = 1.0;
    th[(2, 8)] = ct;
    // ḋ = (u, v, w) + ϑ × (U, 0, W).
    let (u0, w0) = (t.u0_m_s, t.w0_m_s);
    for j in 0..nf {
        let (tx, ty, tz) = (th[(0, j)], th[(1, j)], th[(2, j)]);
        af[(9, j)] += ty * w0;
        af[(10, j)] += tz * u0 - tx * w0;
        af[(11, j)] += -ty * u0;
    }
    af[(9, 0)] += 1.0;
    af[(10, 4)] += 1.0;
    af[(11, 1)] += 1.0;
    // ξ and ν as rows over z_f.
    let mut xi = Mat::<f64>::zeros(6, nf);
    for i in 0..3 {
        xi[(i, 9 + i)] = 1.0;
        for j in 0..nf {
            xi[(3 + i, j)] = th[(i, j)];
        }
    }
    let mut nu = Mat::<f64>::zeros(6, nf);
    for (i, &row) in NU_ROWS.iter().enumerate() {
        nu[(i, row)] = 1.0;
    }
    // ν̇ rows of the new flight dynamics (6 × nf).
    let nudot = Mat::<f64>::from_fn(6, nf, |i, j| af[(NU_ROWS[i], j)]);

    // Rigid rows of the old plant.
    let br = Mat::<f64>::from_fn(6, m, |i, j| modal.b()[(2 * i + 1, j)]);
    let psi_br = mul(psi.as_ref(), br.as_ref());
    // Structural loads drive ν̇ through Ψ B_r; controls through the flight block's B.
    let mut bf = Mat::<f64>::zeros(nf, m + nc);
    for (i, &row) in NU_ROWS.iter().enumerate() {
        for j in 0..m {
            bf[(row, j)] = psi_br[(i, j)];
        }
    }
    for j in 0..nc {
        for i in 0..9 {
            bf[(i, m + j)] = fm.b[(i, j)];
        }
    }

    // Assemble A and B.
    let ne = n - 12;
    let nn = nf + ne;
    let mut a = Mat::<f64>::zeros(nn, nn);
    a.as_mut()
        .submatrix_mut(0, 0, nf, nf)
        .copy_from(af.as_ref());
    a.as_mut()
        .submatrix_mut(nf, nf, ne, ne)
        .copy_from(a_old.as_ref().submatrix(12, 12, ne, ne));
    let mut b = Mat::<f64>::zeros(nn, m + nc);
    b.as_mut()
        .submatrix_mut(0, 0, nf, m + nc)
        .copy_from(bf.as_ref());
    b.as_mut()
        .submatrix_mut(nf, 0, ne, m)
        .copy_from(modal.b().as_ref().submatrix(12, 0, ne, m));

    // Structural outputs: old rigid contributions re-expressed, accelerations re-derived.
    let cd = Mat::<f64>::from_fn(p, 6, |i, k| {
        modal.c()[(i, 2 * k)] - ra[(i, k)] * a_old[(2 * k + 1, 2 * k)]
    });
    let cv = Mat::<f64>::from_fn(p, 6, |i, k| {
        modal.c()[(i, 2 * k + 1)] - ra[(i, k)] * a_old[(2 * k + 1, 2 * k + 1)]
    });
    let eta = mul(psi_inv.as_ref(), xi.as_ref());
    let etad = mul(psi_inv.as_ref(), nu.as_ref());
    let etadd = mul(psi_inv.as_ref(), nudot.as_ref());
    let c_struct_f = mul(cd.as_ref(), eta.as_ref())
        + mul(cv.as_ref(), etad.as_ref())
        + mul(ra.as_ref(), etadd.as_ref());
    // ν̇ forcing per input (6 × (m + nc)).
    let nudot_b = Mat::<f64>::from_fn(6, m + nc, |i, j| bf[(NU_ROWS[i], j)]);
    let d_rigid_new = mul(
        ra.as_ref(),
        mul(psi_inv.as_ref(), nudot_b.as_ref()).as_ref(),
    );
    let d_rigid_old = mul(ra.as_ref(), br.as_ref());

    let pf = fm.outputs.len();
    let pp = p + pf;
    let mut c = Mat::<f64>::zeros(pp, nn);
    let mut d = Mat::<f64>::zeros(pp, m + nc);
    c.as_mut()
        .submatrix_mut(0, 0, p, nf)
        .copy_from(c_struct_f.as_ref());
    c.as_mut()
        .submatrix_mut(0, nf, p, ne)
        .copy_from(modal.c().as_ref().submatrix(0, 12, p, ne));
    for i in 0..p {
        for j in 0..m + nc {
            let old = if j < m {
                modal.d()[(i, j)] - d_rigid_old[(i, j)]
            } else {
                0.0
            };
            d[(i, j)] = old + d_rigid_new[(i, j)];
        }
    }
    // Flight outputs: the block's C on its nine states, D from the new ν̇ forcing.
    let n_ext = fm.b.ncols() - nc;
    for i in 0..pf {
        for j in 0..9 {
            c[(p + i, j)] = fm.c[(i, j)];
        }
        // D of the block: controls directly; structural loads through the external
        // accelerations (the block's D columns for them are the unit ν̇ forcing).
        for j in 0..nc {
            d[(p + i, m + j)] = fm.d[(i, j)];
        }
        for k in 0..n_ext {
            let coef = fm.d[(i, nc + k)];
            if coef != 0.0 {
                for j in 0..m {
                    d[(p + i, j)] += coef * psi_br[(k, j)];
                }
            }
        }
    }
    let mut inputs = modal.inputs().to_vec();
    inputs.extend(fm.inputs[..nc].iter().cloned());
    let mut outputs = modal.outputs().to_vec();
    outputs.extend(fm.outputs.iter().cloned());
    let plant = StateSpace::new(a, b, c, d, inputs, outputs)?;
    Ok(Substituted {
        plant,
        flight_states: 0..nf,
        elastic_states: nf..nn,
    })
}

/// The poles of a plant split by origin.
#[derive(Debug, Clone)]
pub struct FlightPoleReport {
    /// Poles whose eigenvectors lie mostly (participation > ½) in the flight states.
    pub flight: Vec<PoleInfo>,
    /// All other poles (elastic, device, actuator).
    pub other: Vec<PoleInfo>,
    /// The flight participation `‖v_f‖²/‖v‖²` of each pole, in the order of `flight` then `other`.
    pub participation: Vec<f64>,
}

/// Classifies the poles of `plant` by where their eigenvectors live: a pole is a flight pole when
/// the squared norm of its right eigenvector's components in `flight_states` exceeds half of the
/// total (the participation). Without coupling between the flight and the other states the
/// participation is exactly 0 or 1.
///
/// `rigid_body_threshold_rad_s` is passed to [`damp`] for the [`crate::PoleClass`] of each pole.
///
/// # Errors
/// [`BlockError::Shape`] if the range exceeds the state count; [`BlockError::EigenFailed`] if the
/// eigenvalue solver fails.
pub fn classify_flight_poles(
    plant: &StateSpace,
    flight_states: Range<usize>,
    rigid_body_threshold_rad_s: f64,
) -> Result<FlightPoleReport, BlockError> {
    let n = plant.n_states();
    if flight_states.end > n || flight_states.start > flight_states.end {
        return Err(BlockError::Shape {
            name: "flight_states",
            rows: flight_states.start,
            cols: flight_states.end,
            expected: format!("a range inside 0..{n}"),
        });
    }
    let evd = plant
        .a()
        .eigen()
        .map_err(|_| BlockError::EigenFailed { n })?;
    let u = evd.U();
    let s = evd.S();
    let mut flight = Vec::new();
    let mut other = Vec::new();
    let mut pf = Vec::new();
    let mut po = Vec::new();
    for k in 0..n {
        let lam: c64 = s[k];
        let tot: f64 = (0..n).map(|i| u[(i, k)].norm_sqr()).sum();
        let fl: f64 = flight_states.clone().map(|i| u[(i, k)].norm_sqr()).sum();
        let part = if tot > 0.0 { fl / tot } else { 0.0 };
        let info = damp(&[lam], rigid_body_threshold_rad_s)[0];
        if part > 0.5 {
            flight.push(info);
            pf.push(part);
        } else {
            other.push(info);
            po.push(part);
        }
    }
    pf.extend(po);
    Ok(FlightPoleReport {
        flight,
        other,
        participation: pf,
    })
}

/// How the bandwidth of a [`ServoActuator`] is given.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ActuatorBandwidth {
    /// Natural frequency ω_a, rad/s.
    RadPerS(f64),
    /// Natural frequency f_a, Hz (ω_a = 2π f_a).
    Hz(f64),
}

impl ActuatorBandwidth {
    /// ω_a in rad/s.
    pub fn omega_rad_s(self) -> f64 {
        match self {
            ActuatorBandwidth::RadPerS(w) => w,
            ActuatorBandwidth::Hz(f) => 2.0 * std::f64::consts::PI * f,
        }
    }
}

/// A second-order servo actuator `y/δ = K ω_a² / (s² + 2ζ_a ω_a s + ω_a²)`.
#[derive(Debug, Clone, PartialEq)]
pub struct ServoActuator {
    /// The command input channel (for example `act1.cmd`, [`Quantity::Signal`] or the output's
    /// quantity).
    pub command: Channel,
    /// The output channel (a position, rotation or force).
    pub output: Channel,
    /// The natural frequency ω_a (called the bandwidth in actuator data sheets).
    pub bandwidth: ActuatorBandwidth,
    /// Damping ratio ζ_a (> 0).
    pub damping_ratio: f64,
    /// Static gain K, output units per command unit.
    pub gain: f64,
}

/// The actuator as a plant: states `[y/K, ẏ/K]` (so that K may be any sign),
/// `A = [[0, 1], [−ω_a², −2ζ_aω_a]]`, `B = [0; ω_a²]`, `C = [K, 0]`, `D = 0`.
///
/// DC gain K; for ζ_a < 1/√2 a resonance `K/(2ζ_a√(1−ζ_a²))` at `ω_a√(1−2ζ_a²)`; the −3 dB
/// bandwidth `ω_a √(1 − 2ζ_a² + √((1 − 2ζ_a²)² + 1))`.
///
/// # Errors
/// [`BlockError::BadValue`] for a non-positive or non-finite ω_a or ζ_a, or a non-finite gain;
/// [`BlockError::Ss`] for a bad channel name.
///
/// ```
/// use rotorvib_ss::blocks::{servo_actuator, ActuatorBandwidth, ServoActuator};
/// use rotorvib_ss::{Channel, Quantity};
/// let act = servo_actuator(&ServoActuator {
///     command: Channel::new("cmd", Quantity::Signal),
///     output: Channel::new("pos", Quantity::Displacement),
///     bandwidth: ActuatorBandwidth::Hz(10.0),
///     damping_ratio: 0.7,
///     gain: 0.01,
/// }).unwrap();
/// let w = 2.0 * std::f64::consts::PI * 10.0;
/// assert!((act.a()[(1, 0)] + w * w).abs() < 1e-9);
/// ```
pub fn servo_actuator(spec: &ServoActuator) -> Result<StateSpace, BlockError> {
    let w = spec.bandwidth.omega_rad_s();
    let what = |k: &str| format!("servo actuator '{}' {k}", spec.output.name);
    if !(w.is_finite() && w > 0.0) {
        return Err(BlockError::BadValue {
            what: what("bandwidth"),
            reason: format!("must be positive and finite, got {w} rad/s"),
        });
    }
    let z = spec.damping_ratio;
    if !(z.is_finite() && z > 0.0) {
        return Err(BlockError::BadValue {
            what: what("damping_ratio"),
            reason: format!("must be positive and finite, got {z}"),
        });
    }
    finite(|| what("gain"), spec.gain)?;
    let mut a = Mat::<f64>::zeros(2, 2);
    a[(0, 1)] = 1.0;
    a[(1, 0)] = -w * w;
    a[(1, 1)] = -2.0 * z * w;
    let mut b = Mat::<f64>::zeros(2, 1);
    b[(1, 0)] = w * w;
    let mut c = Mat::<f64>::zeros(1, 2);
    c[(0, 0)] = spec.gain;
    Ok(StateSpace::new(
        a,
        b,
        c,
        Mat::zeros(1, 1),
        vec![spec.command.clone()],
        vec![spec.output.clone()],
    )?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_rejects_coupled_blocks() {
        let mut a = Mat::<f64>::zeros(4, 4);
        a[(0, 1)] = 1.0;
        a[(2, 3)] = 1.0;
        a[(3, 2)] = -4.0;
        assert_eq!(modal_layout(&a, 0.1).unwrap(), (1, 1));
        a[(1, 2)] = 0.5;
        assert!(matches!(
            modal_layout(&a, 0.1),
            Err(BlockError::NotModal { row: 2, col: 3, .. })
        ));
    }
}
