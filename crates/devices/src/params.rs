//! Named preset parameters tied to network element properties.

use crate::device::{Bounds, Parameter};
use crate::error::DeviceError;
use crate::network::{ElementKind, Network, Property};

/// One preset parameter: a name with unit, bounds and tunable flag, tied to one or more element
/// properties of a [`Network`] (an MSA's two springs share one stiffness).
#[derive(Debug, Clone, PartialEq)]
pub struct TiedParameter {
    /// The name used by `set_parameter`.
    pub name: String,
    /// SI unit.
    pub unit: &'static str,
    /// Whether it is a design variable.
    pub tunable: bool,
    /// Physical bounds.
    pub bounds: Bounds,
    /// `(element index, property)` pairs that all take this value.
    pub targets: Vec<(usize, Property)>,
}

/// The parameter table of a preset over its network.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ParameterTable {
    /// The parameters, in reporting order.
    pub entries: Vec<TiedParameter>,
}

impl ParameterTable {
    /// Adds a parameter tied to the named elements' `property`.
    ///
    /// # Errors
    /// [`DeviceError::UnknownParameter`] if an element name does not exist in `net`.
    pub fn tie(
        &mut self,
        net: &Network,
        name: impl Into<String>,
        unit: &'static str,
        tunable: bool,
        bounds: Bounds,
        property: Property,
        elements: &[&str],
    ) -> Result<(), DeviceError> {
        let mut targets = Vec::with_capacity(elements.len());
        for e in elements {
            let idx = net
                .element_index(e)
                .ok_or_else(|| DeviceError::UnknownParameter {
                    name: format!("{e}.{}", property.suffix()),
                    known: net
                        .elements()
                        .iter()
                        .map(|e| e.name.clone())
                        .collect::<Vec<_>>()
                        .join(", "),
                })?;
            targets.push((idx, property));
        }
        self.entries.push(TiedParameter {
            name: name.into(),
            unit,
            tunable,
            bounds,
            targets,
        });
        Ok(())
    }

    /// The current values as [`Parameter`]s (each read from its first target).
    pub fn parameters(&self, net: &Network) -> Vec<Parameter> {
        self.entries
            .iter()
            .map(|p| Parameter {
                name: p.name.clone(),
                value: p
                    .targets
                    .first()
                    .map_or(f64::NAN, |&(i, prop)| read(net, i, prop)),
                unit: p.unit,
                tunable: p.tunable,
                bounds: p.bounds,
            })
            .collect()
    }

    /// Sets parameter `name` on all its targets after checking its bounds.
    ///
    /// Returns `Ok(false)` if the table has no such name (so a preset can try its own).
    ///
    /// # Errors
    /// [`DeviceError::OutOfBounds`] for a value outside the bounds.
    pub fn set(&self, net: &mut Network, name: &str, value: f64) -> Result<bool, DeviceError> {
        let Some(p) = self.entries.iter().find(|p| p.name == name) else {
            return Ok(false);
        };
        p.bounds.check(name, value)?;
        for &(i, prop) in &p.targets {
            net.set_property(i, prop, value)?;
        }
        Ok(true)
    }

    /// The names, comma separated (for error messages).
    pub fn names(&self) -> String {
        self.entries
            .iter()
            .map(|p| p.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    }
}

fn read(net: &Network, i: usize, prop: Property) -> f64 {
    match (&net.elements()[i].kind, prop) {
        (ElementKind::Mass { mass_kg, .. }, Property::MassKg)
        | (ElementKind::ConstrainedMass { mass_kg, .. }, Property::MassKg) => *mass_kg,
        (ElementKind::Spring { props, .. }, Property::StiffnessNPerM) => props.stiffness_n_per_m,
        (ElementKind::Spring { props, .. }, Property::LossFactor) => props.loss_factor,
        (ElementKind::Spring { props, .. }, Property::DampingNSPerM) => props.damping_n_s_per_m,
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
        ) => *damping_n_s_per_m,
        (
            ElementKind::RotatingDamper {
                rotor_speed_rad_s, ..
            },
            Property::RotorSpeedRadS,
        ) => *rotor_speed_rad_s,
        _ => f64::NAN,
    }
}

/// Implements the [`crate::Device`] methods that a preset forwards unchanged to its
/// [`Network`] field: `dynamic_stiffness_into`, `terminals`, `added_mass_kg`, `role`,
/// `internal_outputs`, `internal_motion`, `realization`, `realization_at`. Use it inside an
/// `impl Device for T` block, passing the field name; write `parameters` and `set_parameter`
/// yourself (usually through a [`ParameterTable`]).
#[macro_export]
macro_rules! forward_device_to_network {
    (@mass $field:ident) => {
        fn added_mass_kg(&self) -> f64 {
            $crate::Device::added_mass_kg(&self.$field)
        }
    };
    (@mass $field:ident $mass:ident) => {};
    // `forward_device_to_network!(net, own_mass)`: the device defines `added_mass_kg` itself.
    ($field:ident $(, $mass:ident)?) => {
        fn dynamic_stiffness_into(
            &self,
            omega_rad_s: f64,
            out: $crate::faer::MatMut<'_, $crate::faer::c64>,
        ) -> Result<(), $crate::DeviceError> {
            $crate::Device::dynamic_stiffness_into(&self.$field, omega_rad_s, out)
        }
        fn terminals(&self) -> &[$crate::Terminal] {
            $crate::Device::terminals(&self.$field)
        }
        $crate::forward_device_to_network!(@mass $field $($mass)?);
        fn role(&self) -> $crate::Role {
            $crate::Device::role(&self.$field)
        }
        fn internal_outputs(&self) -> Vec<String> {
            $crate::Device::internal_outputs(&self.$field)
        }
        fn internal_motion(
            &self,
            omega_rad_s: f64,
            y_terminal: &[$crate::faer::c64],
        ) -> Result<Vec<$crate::faer::c64>, $crate::DeviceError> {
            $crate::Device::internal_motion(&self.$field, omega_rad_s, y_terminal)
        }
        fn realization(&self) -> Result<$crate::Realization, $crate::DeviceError> {
            $crate::Device::realization(&self.$field)
        }
        fn realization_at(
            &self,
            omega_rad_s: f64,
        ) -> Result<$crate::Realization, $crate::DeviceError> {
            $crate::Device::realization_at(&self.$field, omega_rad_s)
        }
    };
}
