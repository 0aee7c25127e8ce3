//! Seated human body models as fixture devices on a seat terminal.
//!
//! An occupant is not a post-processor of the floor motion: with 55–60 kg of body on a seat it
//! loads the seat and changes the response it sits on (paper §3.2.1). So each body model here is a
//! lumped network ([`rotorvib_devices::Network`]) with one terminal, the seat surface (vertical
//! displacement z_s), and internal DOFs for the body segments. It is a [`Role::Fixture`]: part of
//! the baseline for J₀, its mass not counted as added mass.
//!
//! The seat force is `F = K(ω) z_s`, `K = D_tt − D_ti D_ii⁻¹ D_it`; the body-part motion is
//! `z_i = −D_ii⁻¹ D_it z_s`. From these, with `a = −ω² z` at one frequency:
//!
//! ```text
//! transmissibility  T_i(ω) = z_i/z_s = a_i/a_s            (dimensionless)
//! apparent mass     AM(ω)  = F/a_s = −K(ω)/ω²              (kg; AM(0) = total body mass)
//! ```
//!
//! Models: [`wan_schimmels`] (the paper's Table 1 and eq. 20: outputs pelvis, viscera, chest,
//! head), [`boileau_rakheja`] (a second, independently fitted 4-DOF chain, so that conclusions are
//! not one model's artefact), each optionally on a seat cushion ([`CushionConfig`]) for plants
//! whose seat has no cushion of its own.
//!
//! When not to use it: these are vertical (z) models of a seated, upright, hands-in-lap subject,
//! linear and fitted to small-amplitude laboratory data (about 0.5–20 Hz); they do not describe
//! fore-aft or lateral motion, backrest contact, posture changes or large shocks.
#![deny(missing_docs)]

mod presets;
pub use presets::{
    BODY_MASS_KEY, BOILEAU_RAKHEJA, WAN_SCHIMMELS, all_presets, occupant_presets, scaled_body,
};

use faer::c64;
use rotorvib_devices::{
    Bounds, Device, DeviceError, Element, Network, Parameter, ParameterTable, Property, Role,
    SpringProps, Terminal, TerminalAxis, forward_device_to_network,
};
use thiserror::Error;

/// Errors of the human-model crate.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum HumanError {
    /// A device-level error (invalid value, singular internal block, …).
    #[error(transparent)]
    Device(#[from] DeviceError),
    /// An output name the model does not have.
    #[error("no body output named '{name}' (known: {known})")]
    UnknownOutput {
        /// The name asked for.
        name: String,
        /// The model's outputs, comma separated.
        known: String,
    },
    /// Curves are defined for devices with a single (seat) terminal.
    #[error(
        "transmissibility and apparent mass need a device with one seat terminal, this one has {n_terminals}"
    )]
    NotSingleTerminal {
        /// Its terminal count.
        n_terminals: usize,
    },
    /// Apparent mass needs ω > 0 (at 0 it is the limit, the total mass).
    #[error(
        "frequency {omega_rad_s} rad/s is not valid for an apparent mass: it must be positive and finite"
    )]
    BadFrequency {
        /// The offending value.
        omega_rad_s: f64,
    },
}

/// An end of a body link: the seat surface or one of the body masses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Node {
    /// The seat surface (the device terminal, or the cushion top when a cushion is present).
    Seat,
    /// Body mass `i` (0-based, in the model's mass order).
    Body(usize),
}

/// A spring–damper link between two nodes of a body model.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    /// Suffix of the parameter names (`"1"` gives `k1_n_per_m`, `c1_n_s_per_m`).
    pub name: &'static str,
    /// One end.
    pub a: Node,
    /// The other end.
    pub b: Node,
    /// Stiffness, N/m.
    pub stiffness_n_per_m: f64,
    /// Viscous damping, N s/m.
    pub damping_n_s_per_m: f64,
}

/// A published lumped seated-body model: masses with output names and spring–damper links.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyModel {
    /// Model name.
    pub name: &'static str,
    /// The source the values are taken from.
    pub source: &'static str,
    /// `(output name, mass suffix, mass kg)` per body mass; outputs are the internal DOFs.
    pub masses: Vec<(&'static str, &'static str, f64)>,
    /// The links.
    pub links: Vec<Link>,
}

impl BodyModel {
    /// Σ mᵢ, kg.
    pub fn total_mass_kg(&self) -> f64 {
        self.masses.iter().map(|m| m.2).sum()
    }
}

fn link(name: &'static str, a: Node, b: Node, k: f64, c: f64) -> Link {
    Link {
        name,
        a,
        b,
        stiffness_n_per_m: k,
        damping_n_s_per_m: c,
    }
}

/// The Wan–Schimmels 4-DOF seated model (Y. Wan and J. M. Schimmels, "A simple model that
/// captures the essential dynamics of a seated human exposed to whole body vibration",
/// Advances in Bioengineering, ASME BED-31, 1995), values as in the paper's Table 1:
///
/// ```text
/// seat –(k1,c1)– m1 –(k2,c2)– m2 –(k3,c3)– m3 –(k4,c4)– m4,   m1 –(k31,c31)– m3
/// m = [36.00, 5.50, 15.00, 4.17] kg
/// c = [2475.00, 330.00, 909.09, 200.00], c31 = 250.00 N s/m
/// k = [49341.60, 20000.00, 192000.00, 10000.00], k31 = 134400.00 N/m
/// ```
///
/// Outputs: pelvis (m1, the paper's "abdomen"), viscera (m2, "bowels"), chest (m3),
/// head (m4; the paper's list calls it abdomen, a slip). Total mass 60.67 kg.
///
/// ```
/// let m = rotorvib_human::wan_schimmels();
/// assert!((m.total_mass_kg() - 60.67).abs() < 1e-12);
/// ```
pub fn wan_schimmels() -> BodyModel {
    use Node::{Body, Seat};
    BodyModel {
        name: "wan-schimmels",
        source: "Wan & Schimmels (1995), as tabulated in Tamer et al., Table 1",
        masses: vec![
            ("pelvis", "1", 36.00),
            ("viscera", "2", 5.50),
            ("chest", "3", 15.00),
            ("head", "4", 4.17),
        ],
        links: vec![
            link("1", Seat, Body(0), 49341.60, 2475.00),
            link("2", Body(0), Body(1), 20000.00, 330.00),
            link("3", Body(1), Body(2), 192000.00, 909.09),
            link("4", Body(2), Body(3), 10000.00, 200.00),
            link("31", Body(0), Body(2), 134400.00, 250.00),
        ],
    }
}

/// The Boileau–Rakheja 4-DOF seated-driver model (P.-É. Boileau and S. Rakheja, "Whole-body
/// vertical biodynamic response characteristics of the seated vehicle driver: measurement and
/// model development", Int. J. Industrial Ergonomics 22 (1998) 449–472; parameters as
/// reproduced in the review by C.-C. Liang and C.-F. Chiang, Int. J. Industrial Ergonomics 36
/// (2006) 869–890), a chain fitted to synthesised biodynamic response data of seated drivers
/// (values not re-checked against the original here; see docs/devices.md):
///
/// ```text
/// seat –(k4,c4)– m4 –(k3,c3)– m3 –(k2,c2)– m2 –(k1,c1)– m1
/// m1 head–neck 5.31 kg, m2 chest–upper torso 28.49 kg, m3 lower torso 8.62 kg,
/// m4 thighs–pelvis 12.78 kg
/// k1 = 310000, k2 = 183000, k3 = 162800, k4 = 90000 N/m
/// c1 = 400, c2 = 4750, c3 = 4585, c4 = 2064 N s/m
/// ```
///
/// Outputs: pelvis (m4), lower_torso (m3), chest (m2), head (m1). Total mass 55.2 kg (the part of
/// the body the seat carries).
///
/// ```
/// let m = rotorvib_human::boileau_rakheja();
/// assert!((m.total_mass_kg() - 55.2).abs() < 1e-12);
/// ```
pub fn boileau_rakheja() -> BodyModel {
    use Node::{Body, Seat};
    BodyModel {
        name: "boileau-rakheja",
        source: "Boileau & Rakheja (1998), via Liang & Chiang (2006)",
        masses: vec![
            ("pelvis", "4", 12.78),
            ("lower_torso", "3", 8.62),
            ("chest", "2", 28.49),
            ("head", "1", 5.31),
        ],
        links: vec![
            link("4", Seat, Body(0), 90000.0, 2064.0),
            link("3", Body(0), Body(1), 162800.0, 4585.0),
            link("2", Body(1), Body(2), 183000.0, 4750.0),
            link("1", Body(2), Body(3), 310000.0, 400.0),
        ],
    }
}

pub use rotorvib_devices::CushionConfig;

/// A seated occupant (optionally on a cushion) as a fixture device: one terminal `seat`
/// (vertical seat-surface displacement, or the seat pan under the cushion), internal DOFs the
/// body masses (named by the model) and, with a cushion, `cushion_top` first.
///
/// Parameters (not tunable: they are data): `m<i>_kg`, `k<i>_n_per_m`, `c<i>_n_s_per_m` with the
/// model's indices, and `cushion_stiffness_n_per_m`, `cushion_damping_n_s_per_m`,
/// `cushion_top_mass_kg` (tunable) with a cushion. Added mass: the body (and foam) mass — the
/// objective does not count it, the role being [`Role::Fixture`].
///
/// ```
/// use rotorvib_devices::Device;
/// use rotorvib_human::{SeatedOccupant, wan_schimmels};
/// let pilot = SeatedOccupant::new(&wan_schimmels(), None).unwrap();
/// assert_eq!(pilot.internal_outputs(), ["pelvis", "viscera", "chest", "head"]);
/// ```
#[derive(Debug, Clone)]
pub struct SeatedOccupant {
    net: Network,
    table: ParameterTable,
    model: &'static str,
}

impl SeatedOccupant {
    /// Builds the occupant network from a body model and an optional cushion.
    ///
    /// # Errors
    /// [`HumanError::Device`] for negative values or a model referring to a missing mass.
    pub fn new(model: &BodyModel, cushion: Option<CushionConfig>) -> Result<Self, HumanError> {
        let off = usize::from(cushion.is_some()); // internal DOFs start at 1 (+1 with a cushion)
        let seat_dof = if cushion.is_some() { 1 } else { 0 };
        let body_dof = |i: usize| 1 + off + i;
        let node = |n: Node| match n {
            Node::Seat => seat_dof,
            Node::Body(i) => body_dof(i),
        };
        let mut internal = Vec::new();
        let mut elements = Vec::new();
        let mut mass_names = Vec::new();
        let mut link_names = Vec::new();
        if let Some(c) = cushion {
            if c.stiffness_n_per_m.is_nan() || c.stiffness_n_per_m <= 0.0 {
                return Err(DeviceError::OutOfBounds {
                    name: "cushion_stiffness_n_per_m".into(),
                    value: c.stiffness_n_per_m,
                    min: 0.0,
                    max: f64::INFINITY,
                    lower_open: true,
                }
                .into());
            }
            internal.push("cushion_top".to_string());
            elements.push(Element::spring(
                "cushion",
                0,
                Some(1),
                SpringProps::elastic(c.stiffness_n_per_m).with_viscous(c.damping_n_s_per_m),
            ));
            elements.push(Element::mass("cushion_top", 1, c.top_mass_kg));
        }
        for (i, (label, suffix, m)) in model.masses.iter().enumerate() {
            internal.push((*label).to_string());
            let name = format!("m{suffix}");
            elements.push(Element::mass(name.clone(), body_dof(i), *m));
            mass_names.push(name);
        }
        let n = 1 + internal.len();
        for l in &model.links {
            let (a, b) = (node(l.a), node(l.b));
            if a >= n || b >= n {
                return Err(DeviceError::DofOutOfRange {
                    element: format!("link {}", l.name),
                    dof: a.max(b),
                    n_dofs: n,
                }
                .into());
            }
            let name = format!("link{}", l.name);
            elements.push(Element::spring(
                name.clone(),
                a,
                Some(b),
                SpringProps::elastic(l.stiffness_n_per_m).with_viscous(l.damping_n_s_per_m),
            ));
            link_names.push((name, l.name));
        }
        let net = Network::new(
            vec![Terminal::new("seat", TerminalAxis::Z)],
            internal,
            Role::Fixture,
            elements,
        )?;
        let mut table = ParameterTable::default();
        for ((_, suffix, _), name) in model.masses.iter().zip(&mass_names) {
            table.tie(
                &net,
                format!("m{suffix}_kg"),
                "kg",
                false,
                Bounds::POSITIVE,
                Property::MassKg,
                &[name.as_str()],
            )?;
        }
        for (name, suffix) in &link_names {
            table.tie(
                &net,
                format!("k{suffix}_n_per_m"),
                "N/m",
                false,
                Bounds::NON_NEGATIVE,
                Property::StiffnessNPerM,
                &[name.as_str()],
            )?;
            table.tie(
                &net,
                format!("c{suffix}_n_s_per_m"),
                "N s/m",
                false,
                Bounds::NON_NEGATIVE,
                Property::DampingNSPerM,
                &[name.as_str()],
            )?;
        }
        if cushion.is_some() {
            table.tie(
                &net,
                "cushion_stiffness_n_per_m",
                "N/m",
                true,
                Bounds::POSITIVE,
                Property::StiffnessNPerM,
                &["cushion"],
            )?;
            table.tie(
                &net,
                "cushion_damping_n_s_per_m",
                "N s/m",
                true,
                Bounds::NON_NEGATIVE,
                Property::DampingNSPerM,
                &["cushion"],
            )?;
            table.tie(
                &net,
                "cushion_top_mass_kg",
                "kg",
                true,
                Bounds::NON_NEGATIVE,
                Property::MassKg,
                &["cushion_top"],
            )?;
        }
        Ok(SeatedOccupant {
            net,
            table,
            model: model.name,
        })
    }

    /// The body model's name.
    pub fn model_name(&self) -> &'static str {
        self.model
    }

    /// The underlying network.
    pub fn network(&self) -> &Network {
        &self.net
    }
}

impl Device for SeatedOccupant {
    forward_device_to_network!(net);
    fn parameters(&self) -> Vec<Parameter> {
        self.table.parameters(&self.net)
    }
    fn set_parameter(&mut self, name: &str, value: f64) -> Result<(), DeviceError> {
        if self.table.set(&mut self.net, name, value)? {
            Ok(())
        } else {
            Err(DeviceError::UnknownParameter {
                name: name.into(),
                known: self.table.names(),
            })
        }
    }
}

fn single_terminal(dev: &dyn Device) -> Result<(), HumanError> {
    let n = dev.terminals().len();
    if n == 1 {
        Ok(())
    } else {
        Err(HumanError::NotSingleTerminal { n_terminals: n })
    }
}

/// Transmissibility `T(ω) = z_out/z_seat` (= a_out/a_seat) from the seat terminal to the
/// internal output `output` of a one-terminal device, over `omega_grid` (rad/s).
///
/// # Errors
/// [`HumanError::NotSingleTerminal`], [`HumanError::UnknownOutput`], or a device error (e.g. a
/// frequency on an undamped internal resonance).
///
/// ```
/// use rotorvib_human::{SeatedOccupant, transmissibility, wan_schimmels};
/// let pilot = SeatedOccupant::new(&wan_schimmels(), None).unwrap();
/// let t = transmissibility(&pilot, "head", &[1e-3, 30.0]).unwrap();
/// assert!((t[0].re - 1.0).abs() < 1e-6); // quasi-static: the body moves with the seat
/// ```
pub fn transmissibility(
    dev: &dyn Device,
    output: &str,
    omega_grid: &[f64],
) -> Result<Vec<c64>, HumanError> {
    single_terminal(dev)?;
    let outs = dev.internal_outputs();
    let idx = outs
        .iter()
        .position(|o| o == output)
        .ok_or_else(|| HumanError::UnknownOutput {
            name: output.into(),
            known: outs.join(", "),
        })?;
    omega_grid
        .iter()
        .map(|&w| Ok(dev.internal_motion(w, &[c64::new(1.0, 0.0)])?[idx]))
        .collect()
}

/// Seat-to-head transmissibility: [`transmissibility`] to the output `head`.
///
/// # Errors
/// As [`transmissibility`].
pub fn seat_to_head(dev: &dyn Device, omega_grid: &[f64]) -> Result<Vec<c64>, HumanError> {
    transmissibility(dev, "head", omega_grid)
}

/// Transmissibility to every internal output: `(output name, curve)` pairs.
///
/// # Errors
/// As [`transmissibility`].
pub fn all_transmissibilities(
    dev: &dyn Device,
    omega_grid: &[f64],
) -> Result<Vec<(String, Vec<c64>)>, HumanError> {
    single_terminal(dev)?;
    let outs = dev.internal_outputs();
    let mut curves: Vec<(String, Vec<c64>)> = outs
        .iter()
        .map(|o| (o.clone(), Vec::with_capacity(omega_grid.len())))
        .collect();
    for &w in omega_grid {
        let x = dev.internal_motion(w, &[c64::new(1.0, 0.0)])?;
        for (c, v) in curves.iter_mut().zip(x) {
            c.1.push(v);
        }
    }
    Ok(curves)
}

/// Apparent mass `AM(ω) = F_seat/a_seat = −K(ω)/ω²` (kg, complex) of a one-terminal device over
/// `omega_grid` (rad/s, each > 0). Its limit at ω → 0 is the total mass the seat carries.
///
/// # Errors
/// [`HumanError::NotSingleTerminal`], [`HumanError::BadFrequency`] for ω ≤ 0, or a device error.
///
/// ```
/// use rotorvib_human::{SeatedOccupant, apparent_mass, wan_schimmels};
/// let pilot = SeatedOccupant::new(&wan_schimmels(), None).unwrap();
/// let am = apparent_mass(&pilot, &[0.05]).unwrap();
/// assert!((am[0].re - 60.67).abs() < 1e-2);
/// ```
pub fn apparent_mass(dev: &dyn Device, omega_grid: &[f64]) -> Result<Vec<c64>, HumanError> {
    single_terminal(dev)?;
    let mut k = faer::Mat::<c64>::zeros(1, 1);
    omega_grid
        .iter()
        .map(|&w| {
            if !(w.is_finite() && w > 0.0) {
                return Err(HumanError::BadFrequency { omega_rad_s: w });
            }
            dev.dynamic_stiffness_into(w, k.as_mut())?;
            Ok(-k[(0, 0)] / (w * w))
        })
        .collect()
}
