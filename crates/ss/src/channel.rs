//! Named input and output channels and the physical quantity each one carries.

use crate::SsError;
use num_complex::Complex64;
use std::fmt;

/// The physical quantity of a channel, in SI units.
///
/// Kinematic quantities form two families (translation and rotation) ordered by time
/// derivative, so that conversions are exact powers of `jω` in the frequency domain:
/// displacement = velocity/(jω) = acceleration/(jω)².
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Quantity {
    /// Force, N.
    Force,
    /// Moment, N·m.
    Moment,
    /// Translational displacement, m.
    Displacement,
    /// Translational velocity, m/s.
    Velocity,
    /// Translational acceleration, m/s².
    Acceleration,
    /// Rotation, rad.
    Rotation,
    /// Angular velocity, rad/s.
    AngularVelocity,
    /// Angular acceleration, rad/s².
    AngularAcceleration,
    /// Any other signal (a control input, a flight-mechanics state): no conversion applies.
    Signal,
}

impl Quantity {
    /// Every quantity, in a fixed order (for listings and parsers).
    pub const ALL: [Quantity; 9] = [
        Quantity::Force,
        Quantity::Moment,
        Quantity::Displacement,
        Quantity::Velocity,
        Quantity::Acceleration,
        Quantity::Rotation,
        Quantity::AngularVelocity,
        Quantity::AngularAcceleration,
        Quantity::Signal,
    ];

    /// The lower-case name used in files and messages (`"acceleration"`).
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Force => "force",
            Quantity::Moment => "moment",
            Quantity::Displacement => "displacement",
            Quantity::Velocity => "velocity",
            Quantity::Acceleration => "acceleration",
            Quantity::Rotation => "rotation",
            Quantity::AngularVelocity => "angular_velocity",
            Quantity::AngularAcceleration => "angular_acceleration",
            Quantity::Signal => "signal",
        }
    }

    /// The SI unit (`"m/s^2"`).
    pub fn unit(self) -> &'static str {
        match self {
            Quantity::Force => "N",
            Quantity::Moment => "N m",
            Quantity::Displacement => "m",
            Quantity::Velocity => "m/s",
            Quantity::Acceleration => "m/s^2",
            Quantity::Rotation => "rad",
            Quantity::AngularVelocity => "rad/s",
            Quantity::AngularAcceleration => "rad/s^2",
            Quantity::Signal => "1",
        }
    }

    /// Parses [`Quantity::name`] back (also accepts the short forms `disp`, `vel`, `acc`).
    pub fn parse(s: &str) -> Option<Quantity> {
        let s = s.trim().to_ascii_lowercase();
        Some(match s.as_str() {
            "force" => Quantity::Force,
            "moment" => Quantity::Moment,
            "displacement" | "disp" => Quantity::Displacement,
            "velocity" | "vel" => Quantity::Velocity,
            "acceleration" | "acc" | "accel" => Quantity::Acceleration,
            "rotation" | "rot" => Quantity::Rotation,
            "angular_velocity" => Quantity::AngularVelocity,
            "angular_acceleration" => Quantity::AngularAcceleration,
            "signal" => Quantity::Signal,
            _ => return None,
        })
    }

    /// `(family, derivative order)` for kinematic quantities: family 0 is translation,
    /// 1 is rotation; order 0 is the displacement-like member.
    fn kinematics(self) -> Option<(u8, i32)> {
        match self {
            Quantity::Displacement => Some((0, 0)),
            Quantity::Velocity => Some((0, 1)),
            Quantity::Acceleration => Some((0, 2)),
            Quantity::Rotation => Some((1, 0)),
            Quantity::AngularVelocity => Some((1, 1)),
            Quantity::AngularAcceleration => Some((1, 2)),
            _ => None,
        }
    }

    /// True for force and moment: the quantities a plant input carries in this project.
    pub fn is_load(self) -> bool {
        matches!(self, Quantity::Force | Quantity::Moment)
    }

    /// True for the six kinematic quantities.
    pub fn is_motion(self) -> bool {
        self.kinematics().is_some()
    }

    /// The factor that turns a harmonic phasor of `self` into one of `to` at `omega_rad_s`:
    /// `(jω)^(order(to) − order(self))`.
    ///
    /// # Errors
    /// [`SsError::QuantityMismatch`] when the two are not of the same kinematic family (or not
    /// equal), and [`SsError::PoleOnAxis`] when a division by `jω` is needed at ω = 0.
    ///
    /// ```
    /// use rotorvib_ss::Quantity;
    /// let f = Quantity::Acceleration.conversion_factor(Quantity::Displacement, 2.0).unwrap();
    /// assert!((f.re + 0.25).abs() < 1e-15 && f.im.abs() < 1e-15); // 1/(j2)² = −1/4
    /// ```
    pub fn conversion_factor(self, to: Quantity, omega_rad_s: f64) -> Result<Complex64, SsError> {
        if self == to {
            return Ok(Complex64::new(1.0, 0.0));
        }
        let (Some((fa, oa)), Some((fb, ob))) = (self.kinematics(), to.kinematics()) else {
            return Err(SsError::QuantityMismatch {
                from: self.name(),
                to: to.name(),
            });
        };
        if fa != fb {
            return Err(SsError::QuantityMismatch {
                from: self.name(),
                to: to.name(),
            });
        }
        if !omega_rad_s.is_finite() {
            return Err(SsError::BadFrequency { omega_rad_s });
        }
        let p = ob - oa;
        if p < 0 && omega_rad_s == 0.0 {
            return Err(SsError::PoleOnAxis {
                omega_rad_s,
                pole: Complex64::new(0.0, 0.0),
            });
        }
        Ok(Complex64::new(0.0, omega_rad_s).powi(p))
    }
}

impl fmt::Display for Quantity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A named plant channel: `hub.fz` (force), `ckpt1.az` (acceleration).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Channel {
    /// Unique name within its side (inputs or outputs).
    pub name: String,
    /// What it carries.
    pub quantity: Quantity,
}

impl Channel {
    /// A channel with a name and a quantity.
    pub fn new(name: impl Into<String>, quantity: Quantity) -> Self {
        Channel {
            name: name.into(),
            quantity,
        }
    }

    /// `count` channels named `prefix1`, `prefix2`, … with one quantity.
    pub fn numbered(prefix: &str, count: usize, quantity: Quantity) -> Vec<Channel> {
        (1..=count)
            .map(|i| Channel::new(format!("{prefix}{i}"), quantity))
            .collect()
    }
}

/// Checks a channel list: valid names, no duplicates.
pub(crate) fn validate_channels(kind: &'static str, chans: &[Channel]) -> Result<(), SsError> {
    let mut seen = std::collections::HashSet::with_capacity(chans.len());
    for c in chans {
        if c.name.is_empty() || c.name.chars().any(|ch| ch.is_whitespace() || ch == ',') {
            return Err(SsError::BadChannelName {
                kind,
                name: c.name.clone(),
            });
        }
        if !seen.insert(c.name.as_str()) {
            return Err(SsError::DuplicateChannel {
                kind,
                name: c.name.clone(),
            });
        }
    }
    Ok(())
}

/// Finds the indices of `names` in `chans`.
pub(crate) fn indices_of(
    kind: &'static str,
    chans: &[Channel],
    names: &[&str],
) -> Result<Vec<usize>, SsError> {
    names
        .iter()
        .map(|n| {
            chans
                .iter()
                .position(|c| c.name == *n)
                .ok_or_else(|| SsError::UnknownChannel {
                    kind,
                    name: (*n).to_string(),
                })
        })
        .collect()
}
