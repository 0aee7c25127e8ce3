//! The general lumped network: masses, springs, dampers and constrained (lever) masses on
//! terminal and internal DOFs, condensed onto its terminals.

use crate::device::{Bounds, Device, Parameter, Realization, Role, Terminal};
use crate::error::{DeviceError, check_nonneg};
use crate::linalg::{condense_in_place, solve_in_place};
use faer::{Mat, MatMut, c64};

/// Networks up to this many DOFs are evaluated in stack storage (no allocation); larger ones
/// allocate one scratch vector per evaluation.
pub const MAX_INLINE_DOFS: usize = 12;

/// Stiffness and damping of a spring element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpringProps {
    /// Stiffness k, N/m.
    pub stiffness_n_per_m: f64,
    /// Structural loss factor η: the complex stiffness is k(1 + jη·sign ω). No causal
    /// time-domain realization exists for η > 0.
    pub loss_factor: f64,
    /// Viscous damping in parallel, c, N s/m.
    pub damping_n_s_per_m: f64,
}

impl SpringProps {
    /// An undamped spring of stiffness `k` (N/m).
    pub fn elastic(stiffness_n_per_m: f64) -> Self {
        SpringProps {
            stiffness_n_per_m,
            loss_factor: 0.0,
            damping_n_s_per_m: 0.0,
        }
    }
    /// The same spring with a structural loss factor η.
    pub fn with_loss_factor(mut self, loss_factor: f64) -> Self {
        self.loss_factor = loss_factor;
        self
    }
    /// The same spring with a viscous damper c (N s/m) in parallel.
    pub fn with_viscous(mut self, damping_n_s_per_m: f64) -> Self {
        self.damping_n_s_per_m = damping_n_s_per_m;
        self
    }
}

/// What an element is and where it sits. DOF indices are 0-based: terminals first
/// (`0..n_t`), then internal DOFs (`n_t..n`). `None` as the second node means ground
/// (inertial, motionless).
#[derive(Debug, Clone, PartialEq)]
pub enum ElementKind {
    /// A point mass on one DOF: adds m to M[dof, dof].
    Mass {
        /// The DOF it moves with.
        dof: usize,
        /// Mass, kg.
        mass_kg: f64,
    },
    /// A spring (with optional loss factor and parallel viscous damper) between two DOFs or
    /// a DOF and ground.
    Spring {
        /// First node.
        a: usize,
        /// Second node, or ground.
        b: Option<usize>,
        /// Its stiffness and damping.
        props: SpringProps,
    },
    /// A viscous damper between two DOFs or a DOF and ground.
    Damper {
        /// First node.
        a: usize,
        /// Second node, or ground.
        b: Option<usize>,
        /// Damping coefficient, N s/m.
        damping_n_s_per_m: f64,
    },
    /// A mass whose displacement is a fixed linear combination `x_m = Σ aᵢ x_{dofᵢ}` of DOFs:
    /// the exact kinematics of a rigid massless lever carrying a mass. Its kinetic energy
    /// ½ m (aᵀẋ)² adds `m a aᵀ` to M.
    ConstrainedMass {
        /// Mass, kg.
        mass_kg: f64,
        /// `(dof, coefficient)` pairs.
        coefficients: Vec<(usize, f64)>,
    },
    /// An isotropic viscous damper c acting in a frame rotating at Ω (rad/s, counter-clockwise
    /// from x to y) between two in-plane node pairs `a = [x, y]` and `b = [x, y]`. With
    /// `r = x_b − x_a` in inertial coordinates, the rotating-frame damping force is
    /// `c·d/dt(Rᵀr)` rotated back: `c ṙ − cΩ J r`, `J = [[0, −1], [1, 0]]`, so it adds c to C
    /// and the skew (circulatory) stiffness `−cΩJ` to K (docs/devices.md, MVA). With Ω = 0 it
    /// is two ordinary dampers.
    RotatingDamper {
        /// First node pair [x, y].
        a: [usize; 2],
        /// Second node pair [x, y].
        b: [usize; 2],
        /// Damping coefficient, N s/m.
        damping_n_s_per_m: f64,
        /// Speed of the rotating frame, rad/s.
        rotor_speed_rad_s: f64,
    },
}

/// A named network element.
#[derive(Debug, Clone, PartialEq)]
pub struct Element {
    /// Unique name within the network; parameters are called `<name>.<property>`.
    pub name: String,
    /// What it is.
    pub kind: ElementKind,
}

impl Element {
    /// A point mass on `dof`.
    pub fn mass(name: impl Into<String>, dof: usize, mass_kg: f64) -> Self {
        Element {
            name: name.into(),
            kind: ElementKind::Mass { dof, mass_kg },
        }
    }
    /// A spring between `a` and `b` (`None`: ground).
    pub fn spring(name: impl Into<String>, a: usize, b: Option<usize>, props: SpringProps) -> Self {
        Element {
            name: name.into(),
            kind: ElementKind::Spring { a, b, props },
        }
    }
    /// A viscous damper between `a` and `b` (`None`: ground).
    pub fn damper(
        name: impl Into<String>,
        a: usize,
        b: Option<usize>,
        damping_n_s_per_m: f64,
    ) -> Self {
        Element {
            name: name.into(),
            kind: ElementKind::Damper {
                a,
                b,
                damping_n_s_per_m,
            },
        }
    }
    /// A mass moving as `Σ aᵢ x_{dofᵢ}` (a rigid lever).
    pub fn constrained_mass(
        name: impl Into<String>,
        mass_kg: f64,
        coefficients: Vec<(usize, f64)>,
    ) -> Self {
        Element {
            name: name.into(),
            kind: ElementKind::ConstrainedMass {
                mass_kg,
                coefficients,
            },
        }
    }
}

/// The physical properties of elements that are parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Property {
    /// `mass_kg` of a mass or constrained mass.
    MassKg,
    /// `stiffness_n_per_m` of a spring.
    StiffnessNPerM,
    /// `loss_factor` of a spring.
    LossFactor,
    /// `damping_n_s_per_m` of a spring or damper.
    DampingNSPerM,
    /// `rotor_speed_rad_s` of a rotating damper.
    RotorSpeedRadS,
}

impl Property {
    /// The suffix used in parameter names.
    pub fn suffix(self) -> &'static str {
        match self {
            Property::MassKg => "mass_kg",
            Property::StiffnessNPerM => "stiffness_n_per_m",
            Property::LossFactor => "loss_factor",
            Property::DampingNSPerM => "damping_n_s_per_m",
            Property::RotorSpeedRadS => "rotor_speed_rad_s",
        }
    }
    fn unit(self) -> &'static str {
        match self {
            Property::MassKg => "kg",
            Property::StiffnessNPerM => "N/m",
            Property::LossFactor => "1",
            Property::DampingNSPerM => "N s/m",
            Property::RotorSpeedRadS => "rad/s",
        }
    }
    fn parse(s: &str) -> Option<Property> {
        [
            Property::MassKg,
            Property::StiffnessNPerM,
            Property::LossFactor,
            Property::DampingNSPerM,
            Property::RotorSpeedRadS,
        ]
        .into_iter()
        .find(|p| p.suffix() == s)
    }
}

fn property_bounds(p: Property) -> Bounds {
    if p == Property::RotorSpeedRadS {
        Bounds::REAL
    } else {
        Bounds::NON_NEGATIVE
    }
}

fn properties_of(kind: &ElementKind) -> &'static [Property] {
    match kind {
        ElementKind::Mass { .. } | ElementKind::ConstrainedMass { .. } => &[Property::MassKg],
        ElementKind::Spring { .. } => &[
            Property::StiffnessNPerM,
            Property::LossFactor,
            Property::DampingNSPerM,
        ],
        ElementKind::Damper { .. } => &[Property::DampingNSPerM],
        ElementKind::RotatingDamper { .. } => &[Property::DampingNSPerM, Property::RotorSpeedRadS],
    }
}

fn property_value(kind: &ElementKind, p: Property) -> Option<f64> {
    match (kind, p) {
        (ElementKind::Mass { mass_kg, .. }, Property::MassKg)
        | (ElementKind::ConstrainedMass { mass_kg, .. }, Property::MassKg) => Some(*mass_kg),
        (ElementKind::Spring { props, .. }, Property::StiffnessNPerM) => {
            Some(props.stiffness_n_per_m)
        }
        (ElementKind::Spring { props, .. }, Property::LossFactor) => Some(props.loss_factor),
        (ElementKind::Spring { props, .. }, Property::DampingNSPerM) => {
            Some(props.damping_n_s_per_m)
        }
        (
            ElementKind::Damper {
                damping_n_s_per_m, ..
            },
            Property::DampingNSPerM,
        )
        | (
            ElementKind::RotatingDamper {
                damping_n_s_per_m, ..
            },
            Property::DampingNSPerM,
        ) => Some(*damping_n_s_per_m),
        (
            ElementKind::RotatingDamper {
                rotor_speed_rad_s, ..
            },
            Property::RotorSpeedRadS,
        ) => Some(*rotor_speed_rad_s),
        _ => None,
    }
}

/// A general lumped network device.
///
/// DOFs `x = [terminals (n_t); internal (n_i)]`. With the network's M, C, K and the
/// structural part `K_η` (each spring contributes ηk in place of k),
///
/// ```text
/// D(ω) = K + j·sign(ω)·K_η + jωC − ω²M
/// K_dev(ω) = D_tt − D_ti D_ii⁻¹ D_it          (n_t × n_t)
/// x_i = −D_ii⁻¹ D_it y                         (internal motion)
/// ```
///
/// (docs/theory.md, "Lumped networks"). The sign(ω) keeps `K(−ω) = conj K(ω)`, as for every real system.
/// An internal block that is singular at ω (an undamped internal resonance exactly there, or
/// an internal DOF with nothing attached) is an error naming ω.
///
/// Evaluation assembles D in stack storage for up to [`MAX_INLINE_DOFS`] DOFs and allocates
/// nothing; changing a parameter restamps the stored matrices in place.
///
/// ```
/// use rotorvib_devices::{Device, Element, Network, Role, SpringProps, Terminal, TerminalAxis};
/// // A mass m = 2 kg on a spring k = 800 N/m hanging from one terminal (an undamped absorber).
/// let net = Network::new(
///     vec![Terminal::new("base", TerminalAxis::Z)],
///     vec!["mass".into()],
///     Role::Treatment,
///     vec![
///         Element::spring("k", 0, Some(1), SpringProps::elastic(800.0)),
///         Element::mass("m", 1, 2.0),
///     ],
/// ).unwrap();
/// let w = 10.0; // rad/s, below the absorber's 20 rad/s
/// let k = net.dynamic_stiffness(w).unwrap()[(0, 0)];
/// let exact = -w * w * 2.0 * 800.0 / (800.0 - w * w * 2.0);
/// assert!((k.re - exact).abs() < 1e-9 && k.im.abs() < 1e-12);
/// ```
#[derive(Debug, Clone)]
pub struct Network {
    terminals: Vec<Terminal>,
    internal: Vec<String>,
    elements: Vec<Element>,
    role: Role,
    tunable: Vec<String>,
    // Row-major n×n stamps, refreshed in place when a parameter changes.
    k: Vec<f64>,
    k_eta: Vec<f64>,
    c: Vec<f64>,
    m: Vec<f64>,
}

impl Network {
    /// Builds and validates a network.
    ///
    /// # Errors
    /// [`DeviceError::NoTerminals`]; [`DeviceError::DuplicateElement`];
    /// [`DeviceError::DofOutOfRange`], [`DeviceError::SameDof`], [`DeviceError::EmptyLever`],
    /// [`DeviceError::Negative`] or [`DeviceError::NonFinite`] naming the first bad element.
    pub fn new(
        terminals: Vec<Terminal>,
        internal_labels: Vec<String>,
        role: Role,
        elements: Vec<Element>,
    ) -> Result<Self, DeviceError> {
        if terminals.is_empty() {
            return Err(DeviceError::NoTerminals);
        }
        let n = terminals.len() + internal_labels.len();
        for (i, e) in elements.iter().enumerate() {
            if elements[..i].iter().any(|o| o.name == e.name) {
                return Err(DeviceError::DuplicateElement {
                    element: e.name.clone(),
                });
            }
            validate_element(e, n)?;
        }
        let mut net = Network {
            terminals,
            internal: internal_labels,
            elements,
            role,
            tunable: Vec::new(),
            k: vec![0.0; n * n],
            k_eta: vec![0.0; n * n],
            c: vec![0.0; n * n],
            m: vec![0.0; n * n],
        };
        net.restamp();
        Ok(net)
    }

    /// Marks parameters (`<element>.<property>`) as tunable design variables.
    ///
    /// # Errors
    /// [`DeviceError::UnknownParameter`] for a name the network does not have.
    pub fn with_tunable(mut self, names: &[&str]) -> Result<Self, DeviceError> {
        for name in names {
            self.locate(name)?;
            self.tunable.push((*name).to_string());
        }
        Ok(self)
    }

    /// Number of DOFs n = n_t + n_i.
    pub fn n_dofs(&self) -> usize {
        self.terminals.len() + self.internal.len()
    }

    /// The elements, in the order given.
    pub fn elements(&self) -> &[Element] {
        &self.elements
    }

    /// Labels of the internal DOFs.
    pub fn internal_labels(&self) -> &[String] {
        &self.internal
    }

    /// Index of the element called `name`.
    pub fn element_index(&self, name: &str) -> Option<usize> {
        self.elements.iter().position(|e| e.name == name)
    }

    /// Sets one property of element `index` and restamps (no allocation).
    ///
    /// # Errors
    /// [`DeviceError::Negative`]/[`DeviceError::NonFinite`] for a bad value, or
    /// [`DeviceError::UnknownParameter`] if the element has no such property. The network is
    /// unchanged on error.
    pub fn set_property(
        &mut self,
        index: usize,
        property: Property,
        value: f64,
    ) -> Result<(), DeviceError> {
        let e = &mut self.elements[index];
        if property == Property::RotorSpeedRadS {
            if !value.is_finite() {
                return Err(DeviceError::NonFinite {
                    element: e.name.clone(),
                    property: "rotor_speed_rad_s",
                    value,
                });
            }
        } else {
            check_nonneg(&e.name, property.suffix(), value)?;
        }
        match (&mut e.kind, property) {
            (ElementKind::Mass { mass_kg, .. }, Property::MassKg)
            | (ElementKind::ConstrainedMass { mass_kg, .. }, Property::MassKg) => *mass_kg = value,
            (ElementKind::Spring { props, .. }, Property::StiffnessNPerM) => {
                props.stiffness_n_per_m = value
            }
            (ElementKind::Spring { props, .. }, Property::LossFactor) => props.loss_factor = value,
            (ElementKind::Spring { props, .. }, Property::DampingNSPerM) => {
                props.damping_n_s_per_m = value
            }
            (
                ElementKind::Damper {
                    damping_n_s_per_m, ..
                },
                Property::DampingNSPerM,
            )
            | (
                ElementKind::RotatingDamper {
                    damping_n_s_per_m, ..
                },
                Property::DampingNSPerM,
            ) => *damping_n_s_per_m = value,
            (
                ElementKind::RotatingDamper {
                    rotor_speed_rad_s, ..
                },
                Property::RotorSpeedRadS,
            ) => *rotor_speed_rad_s = value,
            _ => {
                return Err(DeviceError::UnknownParameter {
                    name: format!("{}.{}", e.name, property.suffix()),
                    known: properties_of(&e.kind)
                        .iter()
                        .map(|p| p.suffix())
                        .collect::<Vec<_>>()
                        .join(", "),
                });
            }
        }
        self.restamp();
        Ok(())
    }

    /// Overwrites the coefficients of constrained mass `index` (same number of pairs, same DOFs
    /// order; only the values change) and restamps, without allocating.
    ///
    /// # Errors
    /// [`DeviceError::NonFinite`] for a non-finite coefficient; [`DeviceError::EmptyLever`] if the
    /// element is not a constrained mass or the count differs.
    pub fn set_lever_coefficients(
        &mut self,
        index: usize,
        values: &[f64],
    ) -> Result<(), DeviceError> {
        let e = &mut self.elements[index];
        let ElementKind::ConstrainedMass { coefficients, .. } = &mut e.kind else {
            return Err(DeviceError::EmptyLever {
                element: e.name.clone(),
            });
        };
        if coefficients.len() != values.len() {
            return Err(DeviceError::EmptyLever {
                element: e.name.clone(),
            });
        }
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            return Err(DeviceError::NonFinite {
                element: e.name.clone(),
                property: "lever coefficient",
                value: *v,
            });
        }
        for (c, v) in coefficients.iter_mut().zip(values) {
            c.1 = *v;
        }
        self.restamp();
        Ok(())
    }

    fn locate(&self, name: &str) -> Result<(usize, Property), DeviceError> {
        let unknown = || DeviceError::UnknownParameter {
            name: name.to_string(),
            known: self.parameter_names().join(", "),
        };
        let (el, prop) = name.rsplit_once('.').ok_or_else(unknown)?;
        let idx = self.element_index(el).ok_or_else(unknown)?;
        let prop = Property::parse(prop).ok_or_else(unknown)?;
        if !properties_of(&self.elements[idx].kind).contains(&prop) {
            return Err(unknown());
        }
        Ok((idx, prop))
    }

    fn parameter_names(&self) -> Vec<String> {
        self.elements
            .iter()
            .flat_map(|e| {
                properties_of(&e.kind)
                    .iter()
                    .map(move |p| format!("{}.{}", e.name, p.suffix()))
            })
            .collect()
    }

    fn restamp(&mut self) {
        let n = self.n_dofs();
        for v in [&mut self.k, &mut self.k_eta, &mut self.c, &mut self.m] {
            v.iter_mut().for_each(|x| *x = 0.0);
        }
        fn stamp2(mat: &mut [f64], n: usize, a: usize, b: Option<usize>, v: f64) {
            mat[a * n + a] += v;
            if let Some(b) = b {
                mat[b * n + b] += v;
                mat[a * n + b] -= v;
                mat[b * n + a] -= v;
            }
        }
        for e in &self.elements {
            match &e.kind {
                ElementKind::Mass { dof, mass_kg } => self.m[dof * n + dof] += mass_kg,
                ElementKind::Spring { a, b, props } => {
                    stamp2(&mut self.k, n, *a, *b, props.stiffness_n_per_m);
                    stamp2(
                        &mut self.k_eta,
                        n,
                        *a,
                        *b,
                        props.loss_factor * props.stiffness_n_per_m,
                    );
                    stamp2(&mut self.c, n, *a, *b, props.damping_n_s_per_m);
                }
                ElementKind::Damper {
                    a,
                    b,
                    damping_n_s_per_m,
                } => stamp2(&mut self.c, n, *a, *b, *damping_n_s_per_m),
                ElementKind::ConstrainedMass {
                    mass_kg,
                    coefficients,
                } => {
                    for &(i, ai) in coefficients {
                        for &(j, aj) in coefficients {
                            self.m[i * n + j] += mass_kg * ai * aj;
                        }
                    }
                }
                ElementKind::RotatingDamper {
                    a,
                    b,
                    damping_n_s_per_m: c,
                    rotor_speed_rad_s: w,
                } => {
                    stamp2(&mut self.c, n, a[0], Some(b[0]), *c);
                    stamp2(&mut self.c, n, a[1], Some(b[1]), *c);
                    // −cΩJ on r = x_b − x_a: S = [[0, cΩ], [−cΩ, 0]], stamped like a 2×2 spring.
                    let s = c * w;
                    let sm = [[0.0, s], [-s, 0.0]];
                    for i in 0..2 {
                        for j in 0..2 {
                            let v = sm[i][j];
                            self.k[b[i] * n + b[j]] += v;
                            self.k[a[i] * n + a[j]] += v;
                            self.k[b[i] * n + a[j]] -= v;
                            self.k[a[i] * n + b[j]] -= v;
                        }
                    }
                }
            }
        }
    }

    /// Fills `d` (n×n row-major) with D(ω) and returns the pivot scale of the internal block.
    fn assemble(&self, omega: f64, d: &mut [c64]) -> f64 {
        let n = self.n_dofs();
        let s = if omega < 0.0 { -1.0 } else { 1.0 };
        let w2 = omega * omega;
        for i in 0..n * n {
            d[i] = c64::new(
                self.k[i] - w2 * self.m[i],
                s * self.k_eta[i] + omega * self.c[i],
            );
        }
        let nt = self.terminals.len();
        let mut scale = 0.0f64;
        for i in nt..n {
            let ii = i * n + i;
            scale = scale.max(
                self.k[ii].abs()
                    + self.k_eta[ii].abs()
                    + (omega * self.c[ii]).abs()
                    + w2 * self.m[ii].abs(),
            );
        }
        scale
    }

    fn singular(&self, omega: f64, p: usize) -> DeviceError {
        DeviceError::SingularInternal {
            omega_rad_s: omega,
            dof: self.internal.get(p).cloned().unwrap_or_default(),
        }
    }

    fn condense_with<const S: usize>(
        &self,
        omega: f64,
        out: MatMut<'_, c64>,
    ) -> Result<(), DeviceError> {
        let mut buf = [c64::new(0.0, 0.0); S];
        let n = self.n_dofs();
        self.condense_in(omega, &mut buf[..n * n], out)
    }

    fn condense_in(
        &self,
        omega: f64,
        d: &mut [c64],
        mut out: MatMut<'_, c64>,
    ) -> Result<(), DeviceError> {
        let n = self.n_dofs();
        let nt = self.terminals.len();
        let scale = self.assemble(omega, d);
        condense_in_place(d, n, nt, scale).map_err(|p| self.singular(omega, p))?;
        for i in 0..nt {
            for j in 0..nt {
                out[(i, j)] = d[i * n + j];
            }
        }
        Ok(())
    }

    /// The stored matrices as a realization (`K_η` is reported separately by the caller).
    fn matrices(&self) -> (Mat<f64>, Mat<f64>, Mat<f64>) {
        let n = self.n_dofs();
        (
            Mat::from_fn(n, n, |i, j| self.m[i * n + j]),
            Mat::from_fn(n, n, |i, j| self.c[i * n + j]),
            Mat::from_fn(n, n, |i, j| self.k[i * n + j]),
        )
    }
}

fn validate_element(e: &Element, n: usize) -> Result<(), DeviceError> {
    let dof = |d: usize| {
        if d >= n {
            Err(DeviceError::DofOutOfRange {
                element: e.name.clone(),
                dof: d,
                n_dofs: n,
            })
        } else {
            Ok(())
        }
    };
    let pair = |a: usize, b: Option<usize>| {
        dof(a)?;
        if let Some(b) = b {
            dof(b)?;
            if a == b {
                return Err(DeviceError::SameDof {
                    element: e.name.clone(),
                    dof: a,
                });
            }
        }
        Ok(())
    };
    match &e.kind {
        ElementKind::Mass { dof: d, mass_kg } => {
            dof(*d)?;
            check_nonneg(&e.name, "mass_kg", *mass_kg)
        }
        ElementKind::Spring { a, b, props } => {
            pair(*a, *b)?;
            check_nonneg(&e.name, "stiffness_n_per_m", props.stiffness_n_per_m)?;
            check_nonneg(&e.name, "loss_factor", props.loss_factor)?;
            check_nonneg(&e.name, "damping_n_s_per_m", props.damping_n_s_per_m)
        }
        ElementKind::Damper {
            a,
            b,
            damping_n_s_per_m,
        } => {
            pair(*a, *b)?;
            check_nonneg(&e.name, "damping_n_s_per_m", *damping_n_s_per_m)
        }
        ElementKind::RotatingDamper {
            a,
            b,
            damping_n_s_per_m,
            rotor_speed_rad_s,
        } => {
            pair(a[0], Some(b[0]))?;
            pair(a[1], Some(b[1]))?;
            pair(a[0], Some(a[1]))?;
            pair(b[0], Some(b[1]))?;
            check_nonneg(&e.name, "damping_n_s_per_m", *damping_n_s_per_m)?;
            if !rotor_speed_rad_s.is_finite() {
                return Err(DeviceError::NonFinite {
                    element: e.name.clone(),
                    property: "rotor_speed_rad_s",
                    value: *rotor_speed_rad_s,
                });
            }
            Ok(())
        }
        ElementKind::ConstrainedMass {
            mass_kg,
            coefficients,
        } => {
            if coefficients.is_empty() {
                return Err(DeviceError::EmptyLever {
                    element: e.name.clone(),
                });
            }
            check_nonneg(&e.name, "mass_kg", *mass_kg)?;
            for &(d, a) in coefficients {
                dof(d)?;
                if !a.is_finite() {
                    return Err(DeviceError::NonFinite {
                        element: e.name.clone(),
                        property: "lever coefficient",
                        value: a,
                    });
                }
            }
            Ok(())
        }
    }
}

fn check_omega(omega: f64) -> Result<(), DeviceError> {
    if omega.is_finite() {
        Ok(())
    } else {
        Err(DeviceError::BadFrequency {
            omega_rad_s: omega,
            reason: "it must be finite",
        })
    }
}

impl Device for Network {
    fn dynamic_stiffness_into(
        &self,
        omega_rad_s: f64,
        out: MatMut<'_, c64>,
    ) -> Result<(), DeviceError> {
        check_omega(omega_rad_s)?;
        let nt = self.terminals.len();
        if out.nrows() != nt || out.ncols() != nt {
            return Err(DeviceError::BufferShape {
                rows: out.nrows(),
                cols: out.ncols(),
                expected: nt,
            });
        }
        let n = self.n_dofs();
        // Scratch sized to the network so small presets do not clear a large buffer per call.
        if n <= 4 {
            self.condense_with::<16>(omega_rad_s, out)
        } else if n <= 8 {
            self.condense_with::<64>(omega_rad_s, out)
        } else if n <= MAX_INLINE_DOFS {
            self.condense_with::<{ MAX_INLINE_DOFS * MAX_INLINE_DOFS }>(omega_rad_s, out)
        } else {
            let mut heap = vec![c64::new(0.0, 0.0); n * n];
            self.condense_in(omega_rad_s, &mut heap, out)
        }
    }

    fn terminals(&self) -> &[Terminal] {
        &self.terminals
    }

    fn parameters(&self) -> Vec<Parameter> {
        let mut out = Vec::new();
        for e in &self.elements {
            for &p in properties_of(&e.kind) {
                let name = format!("{}.{}", e.name, p.suffix());
                out.push(Parameter {
                    tunable: self.tunable.contains(&name),
                    name,
                    value: property_value(&e.kind, p).unwrap_or(f64::NAN),
                    unit: p.unit(),
                    bounds: property_bounds(p),
                });
            }
        }
        out
    }

    fn set_parameter(&mut self, name: &str, value: f64) -> Result<(), DeviceError> {
        let (idx, prop) = self.locate(name)?;
        property_bounds(prop).check(name, value)?;
        self.set_property(idx, prop, value)
    }

    fn added_mass_kg(&self) -> f64 {
        self.elements
            .iter()
            .map(|e| match &e.kind {
                ElementKind::Mass { mass_kg, .. }
                | ElementKind::ConstrainedMass { mass_kg, .. } => *mass_kg,
                _ => 0.0,
            })
            .sum()
    }

    fn role(&self) -> Role {
        self.role
    }

    fn internal_outputs(&self) -> Vec<String> {
        self.internal.clone()
    }

    fn internal_motion(
        &self,
        omega_rad_s: f64,
        y_terminal: &[c64],
    ) -> Result<Vec<c64>, DeviceError> {
        check_omega(omega_rad_s)?;
        let nt = self.terminals.len();
        if y_terminal.len() != nt {
            return Err(DeviceError::TerminalCount {
                given: y_terminal.len(),
                expected: nt,
            });
        }
        let n = self.n_dofs();
        let ni = n - nt;
        let mut d = vec![c64::new(0.0, 0.0); n * n];
        let scale = self.assemble(omega_rad_s, &mut d);
        let mut dii = vec![c64::new(0.0, 0.0); ni * ni];
        let mut rhs = vec![c64::new(0.0, 0.0); ni];
        for i in 0..ni {
            for j in 0..ni {
                dii[i * ni + j] = d[(nt + i) * n + nt + j];
            }
            rhs[i] = -(0..nt)
                .map(|j| d[(nt + i) * n + j] * y_terminal[j])
                .sum::<c64>();
        }
        solve_in_place(&mut dii, ni, &mut rhs, 1, scale)
            .map_err(|p| self.singular(omega_rad_s, p))?;
        Ok(rhs)
    }

    fn realization(&self) -> Result<Realization, DeviceError> {
        for e in &self.elements {
            if let ElementKind::Spring { props, .. } = &e.kind
                && props.loss_factor > 0.0
            {
                return Err(DeviceError::NoCausalRealization {
                    element: e.name.clone(),
                    loss_factor: props.loss_factor,
                });
            }
        }
        let (m, c, k) = self.matrices();
        Ok(Realization {
            m,
            c,
            k,
            n_terminals: self.terminals.len(),
            internal_labels: self.internal.clone(),
            equivalent_at_omega_rad_s: None,
        })
    }

    fn realization_at(&self, omega_rad_s: f64) -> Result<Realization, DeviceError> {
        match self.realization() {
            Err(DeviceError::NoCausalRealization { .. }) => {
                if !(omega_rad_s.is_finite() && omega_rad_s > 0.0) {
                    return Err(DeviceError::BadFrequency {
                        omega_rad_s,
                        reason: "the equivalent viscous damping c = ηk/ω needs ω > 0",
                    });
                }
                let (m, mut c, k) = self.matrices();
                let n = self.n_dofs();
                for i in 0..n {
                    for j in 0..n {
                        c[(i, j)] += self.k_eta[i * n + j] / omega_rad_s;
                    }
                }
                Ok(Realization {
                    m,
                    c,
                    k,
                    n_terminals: self.terminals.len(),
                    internal_labels: self.internal.clone(),
                    equivalent_at_omega_rad_s: Some(omega_rad_s),
                })
            }
            other => other,
        }
    }
}
