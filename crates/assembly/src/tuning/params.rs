//! Typed tuned-parameter vectors: every entry knows the device parameter it is, its SI unit, its
//! search bounds and the coordinate it is searched in, so a value cannot reach the wrong device
//! or leave its bounds on its way through the tuner, the report and the analyses after it.

use super::{TuningError, VariableScale};
use std::sync::Arc;

/// Which device parameter one entry of a [`TunedParameters`] vector is.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterSlot {
    /// Index of the device in the tuning problem.
    pub device: usize,
    /// The device's name (`msa1`).
    pub device_name: String,
    /// The device's parameter (`spring_stiffness_n_per_m`).
    pub parameter: String,
    /// Its SI unit, as the device reports it.
    pub unit: &'static str,
    /// Lower search bound, SI (inside the parameter's physical bounds).
    pub lower: f64,
    /// Upper search bound, SI.
    pub upper: f64,
    /// The coordinate the search moves in.
    pub scale: VariableScale,
}

impl ParameterSlot {
    /// `device.parameter`, as messages and reports name it.
    pub fn label(&self) -> String {
        format!("{}.{}", self.device_name, self.parameter)
    }

    /// Whether `value` is finite and inside the search bounds.
    pub fn admits(&self, value: f64) -> bool {
        value.is_finite() && value >= self.lower && value <= self.upper
    }

    /// The search coordinate of a physical value: `ln x` for a logarithmic slot, `x` otherwise.
    pub(crate) fn to_search(&self, x: f64) -> f64 {
        match self.scale {
            VariableScale::Linear => x,
            VariableScale::Logarithmic => x.ln(),
        }
    }

    /// The physical value of a search coordinate, held inside the bounds.
    pub(crate) fn to_physical(&self, s: f64) -> f64 {
        let x = match self.scale {
            VariableScale::Linear => s,
            VariableScale::Logarithmic => s.exp(),
        };
        x.clamp(self.lower, self.upper)
    }

    fn check(&self, value: f64) -> Result<(), TuningError> {
        if self.admits(value) {
            Ok(())
        } else {
            Err(TuningError::BadVariable {
                variable: self.label(),
                reason: format!(
                    "value {} lies outside [{}, {}]",
                    rotorvib_ss::num(value),
                    rotorvib_ss::num(self.lower),
                    rotorvib_ss::num(self.upper)
                ),
            })
        }
    }
}

/// Values of a tuning problem's variables, each with its [`ParameterSlot`]. Every value lies
/// inside its slot's bounds: the constructors and setters check it.
///
/// ```
/// # use rotorvib_assembly::tuning::*;
/// # fn demo(p: &TuningProblem) -> Result<(), TuningError> {
/// let mut x = p.start();
/// x.set("msa1", "spring_stiffness_n_per_m", 6.0e4)?;
/// assert_eq!(x.get("msa1", "spring_stiffness_n_per_m"), Some(6.0e4));
/// # Ok(()) }
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct TunedParameters {
    slots: Arc<[ParameterSlot]>,
    values: Vec<f64>,
}

impl TunedParameters {
    /// Values for `slots`, checked against their bounds.
    ///
    /// # Errors
    /// [`TuningError::Shape`] for a count mismatch; [`TuningError::BadVariable`] naming the
    /// first value outside its slot's bounds.
    pub fn new(slots: Arc<[ParameterSlot]>, values: Vec<f64>) -> Result<Self, TuningError> {
        if values.len() != slots.len() {
            return Err(TuningError::Shape(format!(
                "{} values for {} tuning variables",
                values.len(),
                slots.len()
            )));
        }
        for (s, &v) in slots.iter().zip(&values) {
            s.check(v)?;
        }
        Ok(TunedParameters { slots, values })
    }

    /// The same slots with other values (in slot order).
    ///
    /// # Errors
    /// As [`TunedParameters::new`].
    pub fn with_values(&self, values: &[f64]) -> Result<Self, TuningError> {
        TunedParameters::new(self.slots.clone(), values.to_vec())
    }

    /// The slots, in order.
    pub fn slots(&self) -> &[ParameterSlot] {
        &self.slots
    }

    /// The values, SI, in slot order.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Whether there are none (an evaluation-only problem).
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Each slot with its value.
    pub fn iter(&self) -> impl Iterator<Item = (&ParameterSlot, f64)> {
        self.slots.iter().zip(self.values.iter().copied())
    }

    /// The value of `device.parameter`, if it is an entry.
    pub fn get(&self, device: &str, parameter: &str) -> Option<f64> {
        self.position(device, parameter).map(|i| self.values[i])
    }

    /// Sets `device.parameter`.
    ///
    /// # Errors
    /// [`TuningError::BadVariable`] when it is not an entry or the value leaves its bounds.
    pub fn set(&mut self, device: &str, parameter: &str, value: f64) -> Result<(), TuningError> {
        let i = self
            .position(device, parameter)
            .ok_or_else(|| TuningError::BadVariable {
                variable: format!("{device}.{parameter}"),
                reason: format!(
                    "not a tuning variable of the problem (variables: {})",
                    self.slots
                        .iter()
                        .map(ParameterSlot::label)
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            })?;
        self.slots[i].check(value)?;
        self.values[i] = value;
        Ok(())
    }

    /// Whether `other` has the same slots (same devices, parameters, bounds and scales).
    pub fn same_slots(&self, other: &TunedParameters) -> bool {
        Arc::ptr_eq(&self.slots, &other.slots) || self.slots == other.slots
    }

    fn position(&self, device: &str, parameter: &str) -> Option<usize> {
        self.slots
            .iter()
            .position(|s| s.device_name == device && s.parameter == parameter)
    }

    /// The slots shared by every vector of one problem.
    pub(crate) fn shared_slots(&self) -> Arc<[ParameterSlot]> {
        self.slots.clone()
    }

    /// Values already checked against the slots (the search's own clamped coordinates).
    pub(crate) fn from_checked(slots: Arc<[ParameterSlot]>, values: Vec<f64>) -> Self {
        debug_assert!(
            values.len() == slots.len() && slots.iter().zip(&values).all(|(s, &v)| s.admits(v))
        );
        TunedParameters { slots, values }
    }
}
