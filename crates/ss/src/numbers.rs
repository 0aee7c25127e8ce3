//! Numbers as people read them: in messages, in the shortest text that reads back to the same
//! `f64` ([`num`]), and in tables and reports, without the rounding noise of a trip through
//! another unit ([`as_meant`]).
//!
//! Every crate that words a message about a number calls [`num`], so that no message carries a
//! 300-digit ω or `1e300` spelt out in full, and every table that prints a grid point or a
//! frequency derived from rad/s goes through [`as_meant`] (for frequencies,
//! [`hz_of_rad_s`](crate::hz_of_rad_s)).

/// A number as messages print it: the shortest text that reads back to the same `f64`, in
/// scientific notation when plain decimals would be long (below 10⁻⁴ or from 10¹⁶ on), so that no
/// message carries a 300-digit number. `NaN`, `inf` and `-inf` print as such.
///
/// ```
/// use rotorvib_ss::num;
/// assert_eq!(num(61590.0), "61590");
/// assert_eq!(num(1e300), "1e300");
/// assert_eq!(num(-2.5e-9), "-2.5e-9");
/// assert_eq!(num(f64::NAN), "NaN");
/// ```
pub fn num(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 || !x.is_finite() || (1e-4..1e16).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// A complex number as messages print it: `re+imj` (or `re-imj`), each part by [`num`].
///
/// ```
/// use num_complex::Complex64;
/// assert_eq!(rotorvib_ss::numbers::complex(Complex64::new(-0.5, 1e20)), "-0.5+1e20j");
/// assert_eq!(rotorvib_ss::numbers::complex(Complex64::new(0.0, -2.0)), "0-2j");
/// ```
pub fn complex(z: num_complex::Complex64) -> String {
    let sign = if z.im.is_sign_negative() { '-' } else { '+' };
    format!("{}{sign}{}j", num(z.re), num(z.im.abs()))
}

/// `x` rounded to 12 significant digits: a grid point, a range end or a frequency as the user
/// means it (297, not 296.99999999999994 after a trip through rad/s). The change is at most half
/// a unit of the twelfth digit (5·10⁻¹² relative), far below any physical tolerance; non-finite
/// values are returned as they are.
pub fn as_meant(x: f64) -> f64 {
    if x.is_finite() {
        format!("{x:.11e}").parse().unwrap_or(x)
    } else {
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_print_short_and_read_back_exactly() {
        for x in [
            0.1,
            296.99999999999994,
            1e300,
            -2.5e-9,
            1.7976931348623157e308,
            61590.0,
            f64::MIN_POSITIVE,
            5e-324,
        ] {
            let s = num(x);
            assert_eq!(s.parse::<f64>().unwrap(), x, "{s}");
            assert!(s.len() <= 24, "{s}");
        }
        assert_eq!(num(1e300), "1e300");
        assert_eq!(num(61590.0), "61590");
        assert_eq!(num(0.0), "0");
        assert_eq!(num(f64::NEG_INFINITY), "-inf");
    }

    #[test]
    fn as_meant_removes_rounding_noise_only() {
        assert_eq!(as_meant(296.99999999999994), 297.0);
        assert_eq!(as_meant(124.99999999999999), 125.0);
        assert_eq!(as_meant(0.1 + 0.2), 0.3);
        let x = 1.0 / 3.0;
        assert!((as_meant(x) / x - 1.0).abs() < 1e-11);
        assert!(as_meant(f64::NAN).is_nan());
        assert_eq!(as_meant(f64::INFINITY), f64::INFINITY);
    }
}
