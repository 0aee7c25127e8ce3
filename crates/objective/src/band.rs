//! Band objectives: the worst case or the mean of a per-frequency objective over a frequency (or
//! rotor-speed) band, for robust tuning where the load frequency moves with the rotor speed.

use crate::error::ObjectiveError;

/// How per-frequency values J(ω_k) are reduced to one band objective.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BandStatistic {
    /// max_k J(ω_k): the minimax (worst-case) objective.
    WorstCase,
    /// The trapezoidal mean (1/(ω_N − ω_1)) ∫ J dω over the samples, exact for J linear between
    /// samples and valid for non-uniform grids.
    Mean,
}

/// Reduces samples J(ω_k) at increasing ω_k (any unit: rad/s, Hz or rotor speed) to one value.
/// Allocation-free.
///
/// # Errors
/// [`ObjectiveError::LengthMismatch`] if the lengths differ; [`ObjectiveError::InvalidValue`] for no
/// samples, a non-finite abscissa, abscissae not strictly increasing, or a single sample with
/// [`BandStatistic::Mean`] (a band needs two ends).
///
/// # Example
/// ```
/// use rotorvib_objective::{band_value, BandStatistic};
/// let w = [1.0, 2.0, 4.0];
/// let j = [1.0, 3.0, 2.0];
/// assert_eq!(band_value(BandStatistic::WorstCase, &w, &j).unwrap(), 3.0);
/// // (½(1+3)·1 + ½(3+2)·2) / 3
/// assert!((band_value(BandStatistic::Mean, &w, &j).unwrap() - 7.0 / 3.0).abs() < 1e-15);
/// ```
pub fn band_value(
    statistic: BandStatistic,
    abscissae: &[f64],
    values: &[f64],
) -> Result<f64, ObjectiveError> {
    if abscissae.len() != values.len() {
        return Err(ObjectiveError::LengthMismatch {
            what: "band values".into(),
            expected: abscissae.len(),
            found: values.len(),
        });
    }
    if abscissae.is_empty() {
        return Err(ObjectiveError::InvalidValue {
            name: "band samples".into(),
            value: 0.0,
            reason: "at least one sample is needed",
        });
    }
    for (k, &w) in abscissae.iter().enumerate() {
        if !w.is_finite() {
            return Err(ObjectiveError::InvalidValue {
                name: format!("band abscissa {k}"),
                value: w,
                reason: "must be finite",
            });
        }
        if k > 0 && w <= abscissae[k - 1] {
            return Err(ObjectiveError::InvalidValue {
                name: format!("band abscissa {k}"),
                value: w,
                reason: "must be strictly increasing",
            });
        }
    }
    match statistic {
        // NaN propagates: a failed sample must not vanish from a worst case.
        BandStatistic::WorstCase => Ok(values.iter().copied().fold(f64::NEG_INFINITY, |m, v| {
            if v.is_nan() || m.is_nan() {
                f64::NAN
            } else {
                m.max(v)
            }
        })),
        BandStatistic::Mean => {
            if values.len() < 2 {
                return Err(ObjectiveError::InvalidValue {
                    name: "band samples".into(),
                    value: 1.0,
                    reason: "the mean over a band needs at least two samples",
                });
            }
            let mut integral = 0.0;
            for k in 1..values.len() {
                integral += 0.5 * (values[k] + values[k - 1]) * (abscissae[k] - abscissae[k - 1]);
            }
            Ok(integral / (abscissae[values.len() - 1] - abscissae[0]))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_is_exact_for_piecewise_linear_and_converges_for_smooth() {
        // ∫₀^π sin = 2, mean 2/π; the trapezoid error is O(h²).
        let n = 2001;
        let w: Vec<f64> = (0..n)
            .map(|k| std::f64::consts::PI * (k as f64 / (n - 1) as f64).powi(2))
            .collect();
        let j: Vec<f64> = w.iter().map(|x| x.sin()).collect();
        let m = band_value(BandStatistic::Mean, &w, &j).unwrap();
        assert!((m - 2.0 / std::f64::consts::PI).abs() < 1e-5, "{m}");
        let lin: Vec<f64> = w.iter().map(|x| 3.0 * x - 1.0).collect();
        let m = band_value(BandStatistic::Mean, &w, &lin).unwrap();
        assert!((m - (1.5 * std::f64::consts::PI - 1.0)).abs() < 1e-12);
    }

    #[test]
    fn errors_and_nan() {
        assert!(band_value(BandStatistic::Mean, &[1.0], &[1.0]).is_err());
        assert!(band_value(BandStatistic::WorstCase, &[1.0, 1.0], &[1.0, 2.0]).is_err());
        assert!(
            band_value(BandStatistic::WorstCase, &[1.0, 2.0], &[1.0, f64::NAN])
                .unwrap()
                .is_nan()
        );
        assert_eq!(
            band_value(BandStatistic::WorstCase, &[1.0], &[4.0]).unwrap(),
            4.0
        );
    }
}
