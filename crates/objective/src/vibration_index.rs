//! The rotorcraft vibration index VI = √(Σ_i w_i |a_i|²) / g at N_b/rev.

use faer::c64;

use crate::error::ObjectiveError;

/// Standard gravity g = 9.80665 m/s² (ISO 80000-3), the unit of the vibration index.
pub const STANDARD_GRAVITY_M_S2: f64 = 9.80665;

/// The vibration index of the rotorcraft literature: VI = √(Σ_i w_i |a_i|²) / g, the weighted
/// root-sum-square of the N_b/rev acceleration amplitudes a_i (peak phasors, m/s²) over sensors and
/// axes, in units of g. Typical weights are 1 for vertical and 0.5 for in-plane axes; they are the
/// caller's choice and are not normalised.
///
/// # Example
/// ```
/// use rotorvib_objective::{STANDARD_GRAVITY_M_S2, VibrationIndex};
/// use faer::c64;
/// let vi = VibrationIndex::new(&[1.0, 0.5]).unwrap();
/// let g = STANDARD_GRAVITY_M_S2;
/// let v = vi.value(&[c64::new(0.0, 0.1 * g), c64::new(0.2 * g, 0.0)]).unwrap();
/// assert!((v - (0.01f64 + 0.5 * 0.04).sqrt()).abs() < 1e-15);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct VibrationIndex {
    weights: Vec<f64>,
}

impl VibrationIndex {
    /// An index with one non-negative weight per sensor axis.
    ///
    /// # Errors
    /// [`ObjectiveError::InvalidValue`] without weights, or for a negative or non-finite weight,
    /// naming its index.
    pub fn new(weights: &[f64]) -> Result<Self, ObjectiveError> {
        if weights.is_empty() {
            return Err(ObjectiveError::InvalidValue {
                name: "vibration index weights".into(),
                value: 0.0,
                reason: "at least one weight is needed",
            });
        }
        for (i, &w) in weights.iter().enumerate() {
            if !(w.is_finite() && w >= 0.0) {
                return Err(ObjectiveError::InvalidValue {
                    name: format!("vibration index weight {i}"),
                    value: w,
                    reason: "must be finite and non-negative",
                });
            }
        }
        Ok(Self {
            weights: weights.to_vec(),
        })
    }

    /// The weights w_i.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// VI for acceleration phasors a_i in m/s² (dimensionless, in g). Allocation-free.
    ///
    /// # Errors
    /// [`ObjectiveError::LengthMismatch`] if the count differs from the weights.
    pub fn value(&self, accelerations_m_s2: &[c64]) -> Result<f64, ObjectiveError> {
        if accelerations_m_s2.len() != self.weights.len() {
            return Err(ObjectiveError::LengthMismatch {
                what: "accelerations for the vibration index".into(),
                expected: self.weights.len(),
                found: accelerations_m_s2.len(),
            });
        }
        let s: f64 = self
            .weights
            .iter()
            .zip(accelerations_m_s2)
            .map(|(w, a)| w * a.norm_sqr())
            .sum();
        Ok(s.sqrt() / STANDARD_GRAVITY_M_S2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_g_on_one_axis_is_one() {
        let vi = VibrationIndex::new(&[1.0, 0.0]).unwrap();
        let v = vi
            .value(&[c64::new(0.0, -STANDARD_GRAVITY_M_S2), c64::new(5.0, 5.0)])
            .unwrap();
        assert_eq!(v, 1.0);
        assert!(VibrationIndex::new(&[-1.0]).is_err());
        assert!(vi.value(&[c64::new(1.0, 0.0)]).is_err());
    }
}
