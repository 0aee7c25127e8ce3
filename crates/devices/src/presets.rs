//! Presets: thin constructors over [`Network`] for the paper's devices and the usual
//! alternatives, with their tuning formulas. Derivations: docs/devices.md.

use crate::device::{Bounds, Device, Parameter, Role, Terminal, TerminalAxis};
use crate::error::{DeviceError, check_positive};
use crate::forward_device_to_network;
use crate::network::{Element, Network, Property, SpringProps};
use crate::params::ParameterTable;

fn unknown(name: &str, table: &ParameterTable, extra: &str) -> DeviceError {
    let mut known = table.names();
    if !extra.is_empty() {
        known.push_str(", ");
        known.push_str(extra);
    }
    DeviceError::UnknownParameter {
        name: name.to_string(),
        known,
    }
}

fn spring_params(
    table: &mut ParameterTable,
    net: &Network,
    prefix: [&'static str; 3],
    elements: &[&str],
) -> Result<(), DeviceError> {
    table.tie(
        net,
        prefix[0],
        "N/m",
        true,
        Bounds::POSITIVE,
        Property::StiffnessNPerM,
        elements,
    )?;
    table.tie(
        net,
        prefix[1],
        "N s/m",
        true,
        Bounds::NON_NEGATIVE,
        Property::DampingNSPerM,
        elements,
    )?;
    table.tie(
        net,
        prefix[2],
        "1",
        false,
        Bounds::NON_NEGATIVE,
        Property::LossFactor,
        elements,
    )
}

// ---------------------------------------------------------------------------------------------
// MSA

/// Configuration of a strut mass-spring absorber (paper §3.1).
#[derive(Debug, Clone, PartialEq)]
pub struct MsaConfig {
    /// Beater mass m_b, kg (> 0).
    pub beater_mass_kg: f64,
    /// Each of the two springs k_b (with optional loss factor / viscous damper).
    pub spring: SpringProps,
    /// The strut axis the terminals act along.
    pub axis: TerminalAxis,
}

/// Mass-spring absorber across a strut: terminals `[end1, end2]` (absolute axial motion of each
/// strut end), one internal DOF `beater`; end1 –k_b– beater –k_b– end2.
///
/// ```text
/// K(ω) = k_b [[1, 0], [0, 1]] − k_b²/(2k_b − ω²m_b) [[1, 1], [1, 1]]     (paper eq. 12)
/// ```
///
/// The strut's own stiffness k_s belongs to the plant. With k_s in parallel the force
/// transmitted to a blocked end 2 vanishes at `ω = √((2 + k_b/k_s) k_b/m_b)` (eq. 13, see
/// [`msa_tuning_kb`]). Added mass: m_b. Parameters: `beater_mass_kg`, `spring_stiffness_n_per_m`,
/// `spring_damping_n_s_per_m` (tunable), `spring_loss_factor`.
///
/// ```
/// use rotorvib_devices::{Device, Msa, MsaConfig, SpringProps, TerminalAxis};
/// let msa = Msa::new(MsaConfig { beater_mass_kg: 5.0, spring: SpringProps::elastic(2.0e5), axis: TerminalAxis::Z }).unwrap();
/// let k = msa.dynamic_stiffness(100.0).unwrap();
/// let r = 2.0e5_f64.powi(2) / (2.0 * 2.0e5 - 1.0e4 * 5.0);
/// assert!((k[(0, 1)].re + r).abs() < 1e-6);
/// ```
#[derive(Debug, Clone)]
pub struct Msa {
    net: Network,
    table: ParameterTable,
}

impl Msa {
    /// Builds the MSA.
    ///
    /// # Errors
    /// [`DeviceError::OutOfBounds`] for m_b ≤ 0 or k_b ≤ 0; element errors for negative damping.
    pub fn new(config: MsaConfig) -> Result<Self, DeviceError> {
        check_positive("msa", "beater_mass_kg", config.beater_mass_kg)?;
        check_positive(
            "msa",
            "spring_stiffness_n_per_m",
            config.spring.stiffness_n_per_m,
        )?;
        let net = Network::new(
            vec![
                Terminal::new("end1", config.axis.clone()),
                Terminal::new("end2", config.axis),
            ],
            vec!["beater".into()],
            Role::Treatment,
            vec![
                Element::mass("beater", 2, config.beater_mass_kg),
                Element::spring("spring1", 0, Some(2), config.spring),
                Element::spring("spring2", 2, Some(1), config.spring),
            ],
        )?;
        let mut table = ParameterTable::default();
        table.tie(
            &net,
            "beater_mass_kg",
            "kg",
            true,
            Bounds::POSITIVE,
            Property::MassKg,
            &["beater"],
        )?;
        spring_params(
            &mut table,
            &net,
            [
                "spring_stiffness_n_per_m",
                "spring_damping_n_s_per_m",
                "spring_loss_factor",
            ],
            &["spring1", "spring2"],
        )?;
        Ok(Msa { net, table })
    }

    /// The MSA tuned by eq. 13 for a known strut stiffness: `k_b = msa_tuning_kb(ω, m_b, k_s)`.
    ///
    /// # Errors
    /// As [`msa_tuning_kb`] and [`Msa::new`].
    pub fn tuned(
        omega_rad_s: f64,
        beater_mass_kg: f64,
        strut_stiffness_n_per_m: f64,
        axis: TerminalAxis,
    ) -> Result<Self, DeviceError> {
        let k_b = msa_tuning_kb(omega_rad_s, beater_mass_kg, strut_stiffness_n_per_m)?;
        Msa::new(MsaConfig {
            beater_mass_kg,
            spring: SpringProps::elastic(k_b),
            axis,
        })
    }

    /// The underlying network.
    pub fn network(&self) -> &Network {
        &self.net
    }
}

impl Device for Msa {
    forward_device_to_network!(net);
    fn parameters(&self) -> Vec<Parameter> {
        self.table.parameters(&self.net)
    }
    fn set_parameter(&mut self, name: &str, value: f64) -> Result<(), DeviceError> {
        if self.table.set(&mut self.net, name, value)? {
            Ok(())
        } else {
            Err(unknown(name, &self.table, ""))
        }
    }
}

/// Solves eq. 13, `ω = √((2 + k_b/k_s) k_b/m_b)`, for the absorber spring k_b (N/m):
/// `k_b²/k_s + 2k_b − ω²m_b = 0`, positive root `k_b = ω²m_b / (1 + √(1 + ω²m_b/k_s))`
/// (written without cancellation). `k_s = ∞` (rigid strut) gives eq. 14, `k_b = ω²m_b/2`.
///
/// # Errors
/// [`DeviceError::Tuning`] unless ω > 0, m_b > 0 and k_s > 0 (finite or +∞).
///
/// ```
/// let kb = rotorvib_devices::msa_tuning_kb(157.08, 5.0, 1.0e7).unwrap();
/// let w = rotorvib_devices::msa_tuning_omega(kb, 5.0, 1.0e7).unwrap();
/// assert!((w - 157.08).abs() < 1e-9);
/// ```
pub fn msa_tuning_kb(
    omega_rad_s: f64,
    beater_mass_kg: f64,
    strut_stiffness_n_per_m: f64,
) -> Result<f64, DeviceError> {
    positive_data(&[
        ("omega_rad_s", omega_rad_s),
        ("beater_mass_kg", beater_mass_kg),
    ])?;
    if strut_stiffness_n_per_m.is_nan() || strut_stiffness_n_per_m <= 0.0 {
        return Err(DeviceError::Tuning {
            reason: format!(
                "strut stiffness {} N/m must be positive",
                rotorvib_ss::num(strut_stiffness_n_per_m)
            ),
        });
    }
    let a = omega_rad_s * omega_rad_s * beater_mass_kg;
    Ok(a / (1.0 + (1.0 + a / strut_stiffness_n_per_m).sqrt()))
}

/// The inverse of [`msa_tuning_kb`]: eq. 13, `ω = √((2 + k_b/k_s) k_b/m_b)`, rad/s.
///
/// # Errors
/// [`DeviceError::Tuning`] unless k_b, m_b, k_s > 0 (k_s may be +∞).
pub fn msa_tuning_omega(
    spring_stiffness_n_per_m: f64,
    beater_mass_kg: f64,
    strut_stiffness_n_per_m: f64,
) -> Result<f64, DeviceError> {
    positive_data(&[
        ("spring_stiffness_n_per_m", spring_stiffness_n_per_m),
        ("beater_mass_kg", beater_mass_kg),
    ])?;
    if strut_stiffness_n_per_m.is_nan() || strut_stiffness_n_per_m <= 0.0 {
        return Err(DeviceError::Tuning {
            reason: format!(
                "strut stiffness {} N/m must be positive",
                rotorvib_ss::num(strut_stiffness_n_per_m)
            ),
        });
    }
    Ok(
        ((2.0 + spring_stiffness_n_per_m / strut_stiffness_n_per_m) * spring_stiffness_n_per_m
            / beater_mass_kg)
            .sqrt(),
    )
}

fn positive_data(values: &[(&str, f64)]) -> Result<(), DeviceError> {
    for (name, v) in values {
        if !(v.is_finite() && *v > 0.0) {
            return Err(DeviceError::Tuning {
                reason: format!("{name} = {v} must be a positive finite number"),
            });
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// DAVI and LIVE

/// Configuration of a DAVI (paper §3.2).
#[derive(Debug, Clone, PartialEq)]
pub struct DaviConfig {
    /// Beater mass m, kg (> 0).
    pub beater_mass_kg: f64,
    /// Lever ratio λ = l/e (beater arm over terminal offset), dimensionless.
    pub lever_ratio: f64,
    /// The direction of the seat and floor terminals (usually z).
    pub axis: TerminalAxis,
}

/// Dynamic antiresonant vibration isolator: terminals `[seat, floor]` (z_s, z_f), no internal
/// DOFs. A massless rigid lever hinged on both carries the beater at
/// `z_b = (1 − λ) z_f + λ z_s`; its kinetic energy gives the symmetric mass matrix
///
/// ```text
/// M = m [[λ², λ(1−λ)], [λ(1−λ), (1−λ)²]],     K(ω) = −ω² M
/// ```
///
/// (the paper's eq. 16–18 drop the floor-acceleration term and are unsymmetric; docs/devices.md).
/// The seat spring k_s belongs to the plant; with it in parallel the force on a blocked seat
/// vanishes at `ω = √(k_s/(m λ(λ−1)))` (eq. 19, [`davi_antiresonance_omega`]). Added mass: m.
/// Parameters: `beater_mass_kg`, `lever_ratio` (both tunable).
///
/// ```
/// use rotorvib_devices::{Davi, DaviConfig, Device, TerminalAxis};
/// let d = Davi::new(DaviConfig { beater_mass_kg: 2.0, lever_ratio: 3.0, axis: TerminalAxis::Z }).unwrap();
/// let k = d.dynamic_stiffness(10.0).unwrap();
/// assert!((k[(0, 1)].re - (-100.0 * 2.0 * 3.0 * (1.0 - 3.0))).abs() < 1e-9);
/// ```
#[derive(Debug, Clone)]
pub struct Davi {
    net: Network,
    table: ParameterTable,
    lever_ratio: f64,
}

fn lever_network(
    terminals: [&str; 2],
    axis: TerminalAxis,
    mass_kg: f64,
    lambda: f64,
    extra: Vec<Element>,
) -> Result<Network, DeviceError> {
    let mut elements = vec![Element::constrained_mass(
        "beater",
        mass_kg,
        vec![(0, lambda), (1, 1.0 - lambda)],
    )];
    elements.extend(extra);
    Network::new(
        vec![
            Terminal::new(terminals[0], axis.clone()),
            Terminal::new(terminals[1], axis),
        ],
        Vec::new(),
        Role::Treatment,
        elements,
    )
}

impl Davi {
    /// Builds the DAVI.
    ///
    /// # Errors
    /// [`DeviceError::OutOfBounds`] for m ≤ 0; [`DeviceError::NonFinite`] for a non-finite λ.
    pub fn new(config: DaviConfig) -> Result<Self, DeviceError> {
        check_positive("davi", "beater_mass_kg", config.beater_mass_kg)?;
        Bounds::REAL.check("lever_ratio", config.lever_ratio)?;
        let net = lever_network(
            ["seat", "floor"],
            config.axis,
            config.beater_mass_kg,
            config.lever_ratio,
            Vec::new(),
        )?;
        let mut table = ParameterTable::default();
        table.tie(
            &net,
            "beater_mass_kg",
            "kg",
            true,
            Bounds::POSITIVE,
            Property::MassKg,
            &["beater"],
        )?;
        Ok(Davi {
            net,
            table,
            lever_ratio: config.lever_ratio,
        })
    }

    /// The network (its mass matrix is the lever's `m a aᵀ`).
    pub fn network(&self) -> &Network {
        &self.net
    }
}

impl Device for Davi {
    forward_device_to_network!(net);
    fn parameters(&self) -> Vec<Parameter> {
        let mut p = self.table.parameters(&self.net);
        p.push(Parameter {
            name: "lever_ratio".into(),
            value: self.lever_ratio,
            unit: "1",
            tunable: true,
            bounds: Bounds::REAL,
        });
        p
    }
    fn set_parameter(&mut self, name: &str, value: f64) -> Result<(), DeviceError> {
        if name == "lever_ratio" {
            Bounds::REAL.check(name, value)?;
            self.net.set_lever_coefficients(0, &[value, 1.0 - value])?;
            self.lever_ratio = value;
            return Ok(());
        }
        if self.table.set(&mut self.net, name, value)? {
            Ok(())
        } else {
            Err(unknown(name, &self.table, "lever_ratio"))
        }
    }
}

/// Eq. 19: the antiresonance of a lever isolator with a parallel spring k_s,
/// `ω = √(k_s/(m λ(λ−1)))` (rad/s).
///
/// # Errors
/// [`DeviceError::Tuning`] if m ≤ 0, k_s ≤ 0, or λ(λ−1) ≤ 0 (0 ≤ λ ≤ 1: the beater sits
/// between the hinges and adds inertia in phase with the spring; no antiresonance exists).
///
/// ```
/// let w = rotorvib_devices::davi_antiresonance_omega(2.0, 3.0, 1.2e5).unwrap();
/// assert!((w - (1.2e5_f64 / 12.0).sqrt()).abs() < 1e-12);
/// ```
pub fn davi_antiresonance_omega(
    mass_kg: f64,
    lever_ratio: f64,
    parallel_stiffness_n_per_m: f64,
) -> Result<f64, DeviceError> {
    positive_data(&[
        ("mass_kg", mass_kg),
        ("parallel_stiffness_n_per_m", parallel_stiffness_n_per_m),
    ])?;
    let g = lever_ratio * (lever_ratio - 1.0);
    if g.is_nan() || g <= 0.0 {
        return Err(DeviceError::Tuning {
            reason: format!(
                "lever ratio {lever_ratio} gives λ(λ−1) = {g} ≤ 0: no antiresonance exists"
            ),
        });
    }
    Ok((parallel_stiffness_n_per_m / (mass_kg * g)).sqrt())
}

/// Eq. 19 solved for the beater mass: `m = k_s/(ω² λ(λ−1))`, kg.
///
/// # Errors
/// [`DeviceError::Tuning`] if ω ≤ 0, k_s ≤ 0 or λ(λ−1) ≤ 0.
pub fn davi_tuning_mass(
    omega_rad_s: f64,
    lever_ratio: f64,
    parallel_stiffness_n_per_m: f64,
) -> Result<f64, DeviceError> {
    positive_data(&[
        ("omega_rad_s", omega_rad_s),
        ("parallel_stiffness_n_per_m", parallel_stiffness_n_per_m),
    ])?;
    let g = lever_ratio * (lever_ratio - 1.0);
    if g.is_nan() || g <= 0.0 {
        return Err(DeviceError::Tuning {
            reason: format!(
                "lever ratio {lever_ratio} gives λ(λ−1) = {g} ≤ 0: no antiresonance exists"
            ),
        });
    }
    Ok(parallel_stiffness_n_per_m / (omega_rad_s * omega_rad_s * g))
}

/// Eq. 19 solved for the lever ratio: `λ(λ−1) = k_s/(mω²)`, root λ > 1:
/// `λ = (1 + √(1 + 4k_s/(mω²)))/2`. (The other root, 1 − λ < 0, is the same lever mounted the
/// other way round.)
///
/// # Errors
/// [`DeviceError::Tuning`] unless ω, m, k_s > 0.
pub fn davi_tuning_lever_ratio(
    omega_rad_s: f64,
    mass_kg: f64,
    parallel_stiffness_n_per_m: f64,
) -> Result<f64, DeviceError> {
    positive_data(&[
        ("omega_rad_s", omega_rad_s),
        ("mass_kg", mass_kg),
        ("parallel_stiffness_n_per_m", parallel_stiffness_n_per_m),
    ])?;
    let r = parallel_stiffness_n_per_m / (mass_kg * omega_rad_s * omega_rad_s);
    Ok(0.5 * (1.0 + (1.0 + 4.0 * r).sqrt()))
}

/// How the port liquid of a LIVE is specified.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PortLiquid {
    /// The liquid mass in the tuning port, kg.
    Mass {
        /// kg.
        mass_kg: f64,
    },
    /// From the port geometry: `m = ρ L A_port`.
    Geometry {
        /// Liquid density ρ, kg/m³.
        density_kg_per_m3: f64,
        /// Port length L, m.
        length_m: f64,
        /// Port cross-section A_port, m².
        area_m2: f64,
    },
}

impl PortLiquid {
    /// The port liquid mass, kg.
    pub fn mass_kg(&self) -> f64 {
        match *self {
            PortLiquid::Mass { mass_kg } => mass_kg,
            PortLiquid::Geometry {
                density_kg_per_m3,
                length_m,
                area_m2,
            } => density_kg_per_m3 * length_m * area_m2,
        }
    }
}

/// Where the LIVE's parallel elastomer lives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Elastomer {
    /// The elastomer (the mount's static stiffness k_s) is part of the plant, like the DAVI's
    /// seat spring: the device adds only the liquid's inertia.
    InPlant,
    /// The device includes the elastomer between its terminals (with its loss factor, which
    /// then has no causal realization).
    Included(SpringProps),
}

/// Configuration of a LIVE fluid-inertia isolator.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveConfig {
    /// The liquid in the tuning port.
    pub port: PortLiquid,
    /// Piston-to-port area ratio R = A_piston/A_port (> 1 for an antiresonance).
    pub area_ratio: f64,
    /// The parallel elastomer.
    pub elastomer: Elastomer,
    /// The direction of the terminals.
    pub axis: TerminalAxis,
}

/// Liquid inertia vibration eliminator: terminals `[isolated, source]` (the body to isolate and
/// the vibrating one, e.g. fuselage and pylon). Continuity through a port of area A_port from a
/// piston of area A_p moves the port liquid as `z_t = R z_isolated + (1 − R) z_source`,
/// R = A_p/A_port: the DAVI's lever with the port liquid as the mass and R as λ, so
/// `K(ω) = −ω² m_t [[R², R(1−R)], [R(1−R), (1−R)²]]` (+ the elastomer if included), with the
/// antiresonance `ω = √(k_s/(m_t R(R−1)))` ([`davi_antiresonance_omega`]). Added mass: m_t (the
/// rest of the liquid moves with the housing and belongs to the plant). Parameters:
/// `port_liquid_mass_kg`, `area_ratio` (tunable), and with an included elastomer
/// `elastomer_stiffness_n_per_m`, `elastomer_damping_n_s_per_m`, `elastomer_loss_factor`.
#[derive(Debug, Clone)]
pub struct Live {
    net: Network,
    table: ParameterTable,
    area_ratio: f64,
}

impl Live {
    /// Builds the LIVE.
    ///
    /// # Errors
    /// [`DeviceError::OutOfBounds`] for a non-positive port mass; element errors for a bad
    /// elastomer; [`DeviceError::NonFinite`] for a non-finite area ratio.
    pub fn new(config: LiveConfig) -> Result<Self, DeviceError> {
        let m = config.port.mass_kg();
        check_positive("live", "port_liquid_mass_kg", m)?;
        Bounds::REAL.check("area_ratio", config.area_ratio)?;
        let extra = match config.elastomer {
            Elastomer::InPlant => Vec::new(),
            Elastomer::Included(p) => vec![Element::spring("elastomer", 0, Some(1), p)],
        };
        let has_elastomer = !extra.is_empty();
        let net = lever_network(
            ["isolated", "source"],
            config.axis,
            m,
            config.area_ratio,
            extra,
        )?;
        let mut table = ParameterTable::default();
        table.tie(
            &net,
            "port_liquid_mass_kg",
            "kg",
            true,
            Bounds::POSITIVE,
            Property::MassKg,
            &["beater"],
        )?;
        if has_elastomer {
            spring_params(
                &mut table,
                &net,
                [
                    "elastomer_stiffness_n_per_m",
                    "elastomer_damping_n_s_per_m",
                    "elastomer_loss_factor",
                ],
                &["elastomer"],
            )?;
        }
        Ok(Live {
            net,
            table,
            area_ratio: config.area_ratio,
        })
    }
}

impl Device for Live {
    forward_device_to_network!(net);
    fn parameters(&self) -> Vec<Parameter> {
        let mut p = self.table.parameters(&self.net);
        p.push(Parameter {
            name: "area_ratio".into(),
            value: self.area_ratio,
            unit: "1",
            tunable: true,
            bounds: Bounds::REAL,
        });
        p
    }
    fn set_parameter(&mut self, name: &str, value: f64) -> Result<(), DeviceError> {
        if name == "area_ratio" {
            Bounds::REAL.check(name, value)?;
            self.net.set_lever_coefficients(0, &[value, 1.0 - value])?;
            self.area_ratio = value;
            return Ok(());
        }
        if self.table.set(&mut self.net, name, value)? {
            Ok(())
        } else {
            Err(unknown(name, &self.table, "area_ratio"))
        }
    }
}

// ---------------------------------------------------------------------------------------------
// TMA

/// Configuration of a tuned-mass absorber.
#[derive(Debug, Clone, PartialEq)]
pub struct TmaConfig {
    /// Absorber mass m_a, kg (> 0).
    pub mass_kg: f64,
    /// Its spring (k_a > 0) with viscous damping c_a and/or loss factor.
    pub spring: SpringProps,
    /// The direction of the terminal.
    pub axis: TerminalAxis,
}

/// Den Hartog's optimum for an undamped primary under harmonic force (mass ratio μ = m_a/M).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DenHartog {
    /// f = ω_a/ω_p = 1/(1 + μ).
    pub frequency_ratio: f64,
    /// ζ = c_a/(2 m_a ω_p) = √(3μ/(8(1 + μ)³)), referred to the primary's natural frequency
    /// ω_p as in Den Hartog's derivation (referred to the absorber's own ω_a the same optimum
    /// reads √(3μ/(8(1 + μ)))).
    pub damping_ratio: f64,
}

/// Den Hartog's equal-peak tuning: `f = 1/(1+μ)`, `ζ = √(3μ/(8(1+μ)³))`.
///
/// # Errors
/// [`DeviceError::Tuning`] unless μ > 0.
///
/// ```
/// let o = rotorvib_devices::den_hartog_optimum(0.05).unwrap();
/// assert!((o.frequency_ratio - 1.0 / 1.05).abs() < 1e-15);
/// ```
pub fn den_hartog_optimum(mass_ratio: f64) -> Result<DenHartog, DeviceError> {
    positive_data(&[("mass_ratio", mass_ratio)])?;
    let mu = mass_ratio;
    Ok(DenHartog {
        frequency_ratio: 1.0 / (1.0 + mu),
        damping_ratio: (3.0 * mu / (8.0 * (1.0 + mu).powi(3))).sqrt(),
    })
}

/// Damped tuned-mass absorber on one terminal `[attachment]`, internal DOF `absorber`:
///
/// ```text
/// K(ω) = −ω² m_a (k_a + jωc_a) / (k_a + jωc_a − ω² m_a)
/// ```
///
/// Added mass m_a. Parameters: `mass_kg`, `stiffness_n_per_m`, `damping_n_s_per_m` (tunable),
/// `loss_factor`.
#[derive(Debug, Clone)]
pub struct Tma {
    net: Network,
    table: ParameterTable,
}

impl Tma {
    /// Builds the TMA.
    ///
    /// # Errors
    /// [`DeviceError::OutOfBounds`] for m_a ≤ 0 or k_a ≤ 0; element errors for negative damping.
    pub fn new(config: TmaConfig) -> Result<Self, DeviceError> {
        check_positive("tma", "mass_kg", config.mass_kg)?;
        check_positive("tma", "stiffness_n_per_m", config.spring.stiffness_n_per_m)?;
        let net = Network::new(
            vec![Terminal::new("attachment", config.axis)],
            vec!["absorber".into()],
            Role::Treatment,
            vec![
                Element::mass("absorber", 1, config.mass_kg),
                Element::spring("spring", 0, Some(1), config.spring),
            ],
        )?;
        let mut table = ParameterTable::default();
        table.tie(
            &net,
            "mass_kg",
            "kg",
            true,
            Bounds::POSITIVE,
            Property::MassKg,
            &["absorber"],
        )?;
        spring_params(
            &mut table,
            &net,
            ["stiffness_n_per_m", "damping_n_s_per_m", "loss_factor"],
            &["spring"],
        )?;
        Ok(Tma { net, table })
    }

    /// Den Hartog's starting value for a primary of modal mass M (kg) and natural frequency
    /// ω_p (rad/s): m_a = μM, ω_a = fω_p, k_a = m_a ω_a², c_a = 2ζ m_a ω_p ([`den_hartog_optimum`],
    /// whose ζ is referred to ω_p).
    ///
    /// # Errors
    /// [`DeviceError::Tuning`] unless M, ω_p, μ > 0.
    pub fn den_hartog(
        primary_modal_mass_kg: f64,
        primary_omega_rad_s: f64,
        mass_ratio: f64,
        axis: TerminalAxis,
    ) -> Result<Self, DeviceError> {
        positive_data(&[
            ("primary_modal_mass_kg", primary_modal_mass_kg),
            ("primary_omega_rad_s", primary_omega_rad_s),
        ])?;
        let o = den_hartog_optimum(mass_ratio)?;
        let m = mass_ratio * primary_modal_mass_kg;
        let wa = o.frequency_ratio * primary_omega_rad_s;
        Tma::new(TmaConfig {
            mass_kg: m,
            spring: SpringProps::elastic(m * wa * wa)
                .with_viscous(2.0 * o.damping_ratio * m * primary_omega_rad_s),
            axis,
        })
    }
}

impl Device for Tma {
    forward_device_to_network!(net);
    fn parameters(&self) -> Vec<Parameter> {
        self.table.parameters(&self.net)
    }
    fn set_parameter(&mut self, name: &str, value: f64) -> Result<(), DeviceError> {
        if self.table.set(&mut self.net, name, value)? {
            Ok(())
        } else {
            Err(unknown(name, &self.table, ""))
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Isotropic MVA

/// Configuration of an isotropic mast vibration absorber.
#[derive(Debug, Clone, PartialEq)]
pub struct IsotropicMvaConfig {
    /// Absorber mass m_a, kg (> 0).
    pub mass_kg: f64,
    /// In-plane beam stiffness k = k_x = k_y, N/m (> 0).
    pub stiffness_n_per_m: f64,
    /// Viscous damping of the beam, acting in the rotating frame, N s/m (≥ 0).
    pub rotating_damping_n_s_per_m: f64,
    /// Rotor speed Ω, rad/s (the frame the beam and its damping rotate with).
    pub rotor_speed_rad_s: f64,
}

/// Isotropic mast vibration absorber (paper §3.3 with k_x = k_y): terminals `[hub_x, hub_y]`
/// (inertial), internal DOFs `[absorber_x, absorber_y]`. Isotropic springs are invariant under
/// rotation, so the device is time invariant: a 2-D absorber
/// `K(ω) = −ω² m k/(k − ω²m) I` when undamped. Beam damping c rotates with the mast and adds the
/// circulatory stiffness −cΩJ (see [`crate::ElementKind::RotatingDamper`]), which couples x and y.
/// Tuning: k = m ω² for the frequency to absorb. Added mass: m_a. Parameters: `mass_kg`,
/// `stiffness_n_per_m`, `damping_n_s_per_m` (tunable), `rotor_speed_rad_s`.
#[derive(Debug, Clone)]
pub struct IsotropicMva {
    net: Network,
    table: ParameterTable,
}

impl IsotropicMva {
    /// Builds the MVA.
    ///
    /// # Errors
    /// [`DeviceError::OutOfBounds`] for m ≤ 0 or k ≤ 0; element errors otherwise.
    pub fn new(config: IsotropicMvaConfig) -> Result<Self, DeviceError> {
        check_positive("mva", "mass_kg", config.mass_kg)?;
        check_positive("mva", "stiffness_n_per_m", config.stiffness_n_per_m)?;
        let k = SpringProps::elastic(config.stiffness_n_per_m);
        let net = Network::new(
            vec![
                Terminal::new("hub_x", TerminalAxis::X),
                Terminal::new("hub_y", TerminalAxis::Y),
            ],
            vec!["absorber_x".into(), "absorber_y".into()],
            Role::Treatment,
            vec![
                Element::mass("absorber_x", 2, config.mass_kg),
                Element::mass("absorber_y", 3, config.mass_kg),
                Element::spring("beam_x", 0, Some(2), k),
                Element::spring("beam_y", 1, Some(3), k),
                Element {
                    name: "beam_damping".into(),
                    kind: crate::network::ElementKind::RotatingDamper {
                        a: [0, 1],
                        b: [2, 3],
                        damping_n_s_per_m: config.rotating_damping_n_s_per_m,
                        rotor_speed_rad_s: config.rotor_speed_rad_s,
                    },
                },
            ],
        )?;
        let mut table = ParameterTable::default();
        table.tie(
            &net,
            "mass_kg",
            "kg",
            true,
            Bounds::POSITIVE,
            Property::MassKg,
            &["absorber_x", "absorber_y"],
        )?;
        table.tie(
            &net,
            "stiffness_n_per_m",
            "N/m",
            true,
            Bounds::POSITIVE,
            Property::StiffnessNPerM,
            &["beam_x", "beam_y"],
        )?;
        table.tie(
            &net,
            "damping_n_s_per_m",
            "N s/m",
            true,
            Bounds::NON_NEGATIVE,
            Property::DampingNSPerM,
            &["beam_damping"],
        )?;
        table.tie(
            &net,
            "rotor_speed_rad_s",
            "rad/s",
            false,
            Bounds::REAL,
            Property::RotorSpeedRadS,
            &["beam_damping"],
        )?;
        Ok(IsotropicMva { net, table })
    }
}

impl Device for IsotropicMva {
    forward_device_to_network!(net, own_mass);
    /// One absorber mass m moving in x and y: the network carries it on two DOFs, but the
    /// helicopter gains m, not 2m.
    fn added_mass_kg(&self) -> f64 {
        self.net.added_mass_kg() / 2.0
    }
    fn parameters(&self) -> Vec<Parameter> {
        self.table.parameters(&self.net)
    }
    fn set_parameter(&mut self, name: &str, value: f64) -> Result<(), DeviceError> {
        if self.table.set(&mut self.net, name, value)? {
            Ok(())
        } else {
            Err(unknown(name, &self.table, ""))
        }
    }
}
