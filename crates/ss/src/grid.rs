//! The size rule of a frequency grid: how many points a sweep may ask for, checked before the
//! grid (or the responses over it) is allocated.
//!
//! A response over a grid holds one complex value per frequency, output and input (16 bytes),
//! so both the point count and that product are bounded: [`MAX_FREQUENCY_POINTS`] points, and
//! [`MAX_RESPONSE_VALUES`] complex values (1 GiB).
//!
//! The points themselves are numbers as the user means them: [`frequency_grid_hz`] computes a
//! linear grid as `(lo·(n−1−k) + hi·k)/(n−1)` (one rounding, so a step of 0.25 Hz gives 125, not
//! 124.99999999999999) and rounds every interior point to 12 significant digits
//! ([`as_meant`]); [`hz_of_rad_s`] turns an angular frequency back into such a number, so a
//! table printed from ω = 2π·f shows f as it was asked for.

use crate::numbers::as_meant;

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

/// The frequency in Hz of an angular frequency `omega_rad_s`, as meant: ω/(2π) by
/// [`as_meant`], so that a point of [`frequency_grid_hz`] reads back exactly after
/// `2π·f`.
pub fn hz_of_rad_s(omega_rad_s: f64) -> f64 {
    as_meant(omega_rad_s / std::f64::consts::TAU)
}

/// `n` frequencies from `lo_hz` to `hi_hz` (both included; `[lo_hz]` when `n` is 1), evenly
/// spaced or, with `log`, evenly spaced in log f (then `lo_hz` must be positive).
///
/// A linear point is `(lo·(n−1−k) + hi·k)/(n−1)`, exact whenever the ends and the step are
/// short decimals held exactly (integers, halves, quarters…); every interior point is then
/// rounded by [`as_meant`] unless that would make it equal its neighbour (a range narrower than
/// 12 digits resolve keeps its unrounded points). The ends are `lo_hz` and `hi_hz` themselves.
/// The caller bounds `n` first ([`check_frequency_points`]).
///
/// ```
/// let f = rotorvib_ss::frequency_grid_hz(1.0, 126.0, 501, false);
/// assert_eq!(f[496], 125.0);
/// assert_eq!(f[1], 1.25);
/// let g = rotorvib_ss::frequency_grid_hz(1.0, 100.0, 5, true);
/// assert_eq!(g[2], 10.0);
/// ```
pub fn frequency_grid_hz(lo_hz: f64, hi_hz: f64, n: usize, log: bool) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::with_capacity(n);
    for k in 0..n {
        let f = if k == 0 {
            lo_hz
        } else if k + 1 == n {
            hi_hz
        } else {
            let m = (n - 1) as f64;
            let raw = if log {
                lo_hz * (hi_hz / lo_hz).powf(k as f64 / m)
            } else {
                (lo_hz * (m - k as f64) + hi_hz * k as f64) / m
            };
            let meant = as_meant(raw);
            match out.last() {
                Some(&prev) if meant <= prev => raw,
                _ => meant,
            }
        };
        out.push(f);
    }
    out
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

    /// The shortest text of a number (Rust's `{}` of an `f64`).
    fn text(x: f64) -> String {
        format!("{x}")
    }

    #[test]
    fn linear_grids_with_decimal_steps_print_their_decimals() {
        // Steps of 0.25 Hz, 0.1 Hz and 0.05 Hz: every point must print as k·step exactly, as
        // the decimal arithmetic gives it (before, 124.99999999999999 and 10.999999999999998).
        for (lo, hi, n, step_digits) in [
            (1.0, 126.0, 501, 2),
            (0.0, 50.0, 501, 1),
            (0.1, 0.3, 5, 2),
            (2.5, 7.5, 101, 2),
        ] {
            let f = frequency_grid_hz(lo, hi, n, false);
            assert_eq!(f.len(), n);
            for (k, &x) in f.iter().enumerate() {
                // The decimal point as integer arithmetic gives it, in units of 10^-step_digits.
                let scale = 10f64.powi(step_digits);
                let lo_units = (lo * scale).round() as i64;
                let hi_units = (hi * scale).round() as i64;
                let units = lo_units * (n as i64 - 1 - k as i64) + hi_units * k as i64;
                assert_eq!(units % (n as i64 - 1), 0, "not a decimal step");
                let exact = format!("{}", (units / (n as i64 - 1)) as f64 / scale);
                assert_eq!(text(x), exact, "point {k} of {lo}..{hi}, {n} points");
            }
        }
    }

    #[test]
    fn grid_points_survive_the_trip_through_rad_s() {
        for (lo, hi, n, log) in [
            (1.0, 126.0, 501, false),
            (1.0, 100.0, 400, true),
            (0.01, 2000.0, 1000, true),
            (3.0, 7.0, 9, false),
        ] {
            let f = frequency_grid_hz(lo, hi, n, log);
            assert_eq!(f[0], lo);
            assert_eq!(f[n - 1], hi);
            assert!(f.windows(2).all(|w| w[0] < w[1]));
            for &x in &f {
                assert_eq!(hz_of_rad_s(std::f64::consts::TAU * x), x);
                // At most 12 significant digits: scientific text has at most 11 after the point.
                let sci = format!("{x:e}");
                let mantissa = sci.split('e').next().unwrap();
                assert!(mantissa.trim_start_matches('-').len() <= 13, "{x}");
            }
            // Log points are geometric to 1e-11 relative.
            if log {
                let r = (hi / lo).powf(1.0 / (n - 1) as f64);
                for w in f.windows(2) {
                    assert!((w[1] / w[0] / r - 1.0).abs() < 1e-10);
                }
            }
        }
        // A range narrower than 12 digits resolve keeps distinct, increasing points.
        let f = frequency_grid_hz(1.0, 1.0 + 1e-12, 50, false);
        assert!(f.windows(2).all(|w| w[0] < w[1]), "{f:?}");
        assert_eq!(frequency_grid_hz(5.0, 9.0, 1, false), vec![5.0]);
    }
}
