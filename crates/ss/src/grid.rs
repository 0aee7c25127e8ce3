//! The size rule of a frequency grid: how many points a sweep may ask for, checked before the
//! grid (or the responses over it) is allocated.
//!
//! A response over a grid holds one complex value per frequency, output and input (16 bytes),
//! so both the point count and that product are bounded: [`MAX_FREQUENCY_POINTS`] points, and
//! [`MAX_RESPONSE_VALUES`] complex values (1 GiB).

/// The most points a frequency grid may have (a sweep resolving a 0.001 Hz peak over 100 Hz
/// needs 10⁵; more is a typing error, not a finer result).
pub const MAX_FREQUENCY_POINTS: usize = 100_000;

/// The most complex values (points × outputs × inputs) a response over a grid may hold:
/// 2²⁶, i.e. 1 GiB.
pub const MAX_RESPONSE_VALUES: usize = 1 << 26;

/// A frequency grid larger than the rule allows.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum GridTooLarge {
    /// More points than [`MAX_FREQUENCY_POINTS`].
    #[error("{points} frequency points asked for; at most {max} are allowed")]
    Points {
        /// The points asked for.
        points: usize,
        /// [`MAX_FREQUENCY_POINTS`].
        max: usize,
    },
    /// A response of more values than [`MAX_RESPONSE_VALUES`].
    #[error(
        "{points} frequency points × {outputs} outputs × {inputs} inputs = {values} complex values; at most {max} (1 GiB) are allowed"
    )]
    Values {
        /// Points.
        points: usize,
        /// Outputs.
        outputs: usize,
        /// Inputs.
        inputs: usize,
        /// Their product (saturated).
        values: usize,
        /// [`MAX_RESPONSE_VALUES`].
        max: usize,
    },
}

/// Checks a grid of `points` frequencies for a response of `outputs` × `inputs` channels
/// (give 1 and 1 when only the point count is known yet).
///
/// # Errors
/// [`GridTooLarge`] beyond [`MAX_FREQUENCY_POINTS`] points or [`MAX_RESPONSE_VALUES`] values.
pub fn check_frequency_points(
    points: usize,
    outputs: usize,
    inputs: usize,
) -> Result<(), GridTooLarge> {
    if points > MAX_FREQUENCY_POINTS {
        return Err(GridTooLarge::Points {
            points,
            max: MAX_FREQUENCY_POINTS,
        });
    }
    let values = points.saturating_mul(outputs).saturating_mul(inputs);
    if values > MAX_RESPONSE_VALUES {
        return Err(GridTooLarge::Values {
            points,
            outputs,
            inputs,
            values,
            max: MAX_RESPONSE_VALUES,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rule_bounds_points_and_values() {
        assert!(check_frequency_points(MAX_FREQUENCY_POINTS, 1, 1).is_ok());
        assert!(matches!(
            check_frequency_points(1_000_000_000, 1, 1),
            Err(GridTooLarge::Points { .. })
        ));
        // 10⁵ points of a 30 × 30 plant: 9·10⁷ values > 2²⁶.
        assert!(matches!(
            check_frequency_points(100_000, 30, 30),
            Err(GridTooLarge::Values { .. })
        ));
        assert!(check_frequency_points(400, 30, 30).is_ok());
        assert!(check_frequency_points(10, usize::MAX, usize::MAX).is_err());
    }
}
