//! ISO 2631-1 frequency weightings (filter definitions of ISO 2631-1 Annex A and ISO 8041),
//! weighted r.m.s. values of harmonic signals, the total value a_v and the comfort reaction bands.
//!
//! Every weighting is a product of four analogue factors and a gain, evaluated exactly at s = jω:
//!
//! - band-limiting high-pass (2nd-order Butterworth, Q₁ = 1/√2): H_h = s² / (s² + ω₁s/Q₁ + ω₁²)
//! - band-limiting low-pass (2nd-order Butterworth, Q₂ = 1/√2): H_l = ω₂² / (s² + ω₂s/Q₂ + ω₂²)
//! - acceleration–velocity transition: H_t = (1 + s/ω₃) / (1 + s/(Q₄ω₄) + s²/ω₄²)
//! - upward step: H_s = (s² + ω₅s/Q₅ + ω₅²) / (s² + ω₆s/Q₆ + ω₆²), i.e. (ω₅/ω₆)² at low and 1 at
//!   high frequency
//!
//! with ωᵢ = 2πfᵢ and H = K·H_h·H_l·H_t·H_s. An infinite f₃ (f₄) removes the numerator (denominator) of
//! H_t; infinite f₅ = f₆ remove H_s. The parameters (ISO 8041:2005 Table 3 / ISO 8041-1:2017, which
//! ISO 2631-1:1997 Table A.2 repeats) are:
//!
//! | weighting | f₁ Hz | f₂ Hz | f₃ Hz | f₄ Hz | Q₄ | f₅ Hz | Q₅ | f₆ Hz | Q₆ | K |
//! |---|---|---|---|---|---|---|---|---|---|---|
//! | Wk | 0.4 | 100 | 12.5 | 12.5 | 0.63 | 2.37 | 0.91 | 3.35 | 0.91 | 1 |
//! | Wd | 0.4 | 100 | 2.0 | 2.0 | 0.63 | ∞ | – | ∞ | – | 1 |
//! | Wc | 0.4 | 100 | 8.0 | 8.0 | 0.63 | ∞ | – | ∞ | – | 1 |
//! | We | 0.4 | 100 | 1.0 | 1.0 | 0.63 | ∞ | – | ∞ | – | 1 |
//! | Wj | 0.4 | 100 | ∞ | ∞ | – | 3.75 | 0.91 | 5.32 | 0.91 | 1 |
//! | Wf | 0.08 | 0.63 | ∞ | 0.25 | 0.86 | 0.0625 | 0.80 | 0.10 | 0.80 | 1 |

use std::f64::consts::{FRAC_1_SQRT_2, PI};

use faer::c64;

use crate::error::ObjectiveError;

/// The parameters of an ISO 8041 weighting filter (frequencies in Hz; `f64::INFINITY` where the
/// standard writes ∞). Q₁ = Q₂ = 1/√2 are fixed by the standard (Butterworth band limiting).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WeightingParameters {
    /// High-pass corner f₁ (Hz); 0 removes the high-pass.
    pub f1_hz: f64,
    /// Low-pass corner f₂ (Hz); ∞ removes the low-pass.
    pub f2_hz: f64,
    /// Transition numerator corner f₃ (Hz), ∞ allowed.
    pub f3_hz: f64,
    /// Transition denominator corner f₄ (Hz), ∞ allowed.
    pub f4_hz: f64,
    /// Transition quality factor Q₄.
    pub q4: f64,
    /// Upward-step numerator corner f₅ (Hz), ∞ together with f₆.
    pub f5_hz: f64,
    /// Upward-step numerator quality factor Q₅.
    pub q5: f64,
    /// Upward-step denominator corner f₆ (Hz).
    pub f6_hz: f64,
    /// Upward-step denominator quality factor Q₆.
    pub q6: f64,
    /// Gain K.
    pub gain: f64,
}

/// The six whole-body weightings of ISO 2631-1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Iso2631Weighting {
    /// Wk: z-axis seat surface, standing and recumbent (not head); z and x, y at the feet.
    Wk,
    /// Wd: x- and y-axis seat surface, standing and recumbent.
    Wd,
    /// Wc: x-axis of the seat back.
    Wc,
    /// We: rotational vibration (roll, pitch, yaw on the seat).
    We,
    /// Wj: x-axis (vertical for a recumbent person) vibration under the head of a recumbent person.
    Wj,
    /// Wf: motion sickness (z axis).
    Wf,
}

impl Iso2631Weighting {
    /// All six, in the order of the standard's tables.
    pub const ALL: [Iso2631Weighting; 6] =
        [Self::Wk, Self::Wd, Self::Wc, Self::We, Self::Wj, Self::Wf];

    /// The name as the standard writes it (`"Wk"`, …).
    pub fn name(self) -> &'static str {
        match self {
            Self::Wk => "Wk",
            Self::Wd => "Wd",
            Self::Wc => "Wc",
            Self::We => "We",
            Self::Wj => "Wj",
            Self::Wf => "Wf",
        }
    }

    /// The filter parameters of the standard (see the module table).
    pub fn parameters(self) -> WeightingParameters {
        const INF: f64 = f64::INFINITY;
        let p = |f1_hz, f2_hz, f3_hz, f4_hz, q4, f5_hz, q5, f6_hz, q6| WeightingParameters {
            f1_hz,
            f2_hz,
            f3_hz,
            f4_hz,
            q4,
            f5_hz,
            q5,
            f6_hz,
            q6,
            gain: 1.0,
        };
        match self {
            Self::Wk => p(0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91),
            Self::Wd => p(0.4, 100.0, 2.0, 2.0, 0.63, INF, 1.0, INF, 1.0),
            Self::Wc => p(0.4, 100.0, 8.0, 8.0, 0.63, INF, 1.0, INF, 1.0),
            Self::We => p(0.4, 100.0, 1.0, 1.0, 0.63, INF, 1.0, INF, 1.0),
            Self::Wj => p(0.4, 100.0, INF, INF, 1.0, 3.75, 0.91, 5.32, 0.91),
            Self::Wf => p(0.08, 0.63, INF, 0.25, 0.86, 0.0625, 0.80, 0.10, 0.80),
        }
    }

    /// The weighting filter.
    pub fn filter(self) -> FrequencyWeighting {
        FrequencyWeighting::new(self.parameters()).expect("the standard's parameters are valid")
    }
}

/// The four factors of a weighting and its gain at one frequency (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WeightingFactors {
    /// H_h(jω).
    pub high_pass: c64,
    /// H_l(jω).
    pub low_pass: c64,
    /// H_t(jω).
    pub transition: c64,
    /// H_s(jω).
    pub step: c64,
    /// K.
    pub gain: f64,
}

impl WeightingFactors {
    /// H = K·H_h·H_l·H_t·H_s.
    pub fn product(&self) -> c64 {
        self.high_pass * self.low_pass * self.transition * self.step * self.gain
    }
}

/// An ISO 8041 frequency weighting as an analogue transfer function H(jω), evaluated exactly (magnitude
/// and phase) at any frequency.
///
/// # Example
/// ```
/// use rotorvib_objective::Iso2631Weighting;
/// let wk = Iso2631Weighting::Wk.filter();
/// // ISO 8041-1 Annex B: Wk = 1.054 at the band centre 10^0.8 = 6.31 Hz.
/// let h = wk.response_hz(10f64.powf(0.8));
/// assert!((h.norm() - 1.054).abs() < 5e-4);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrequencyWeighting {
    p: WeightingParameters,
}

fn positive_or_inf(name: &str, v: f64) -> Result<(), ObjectiveError> {
    if v.is_nan() || v <= 0.0 {
        return Err(ObjectiveError::InvalidValue {
            name: name.into(),
            value: v,
            reason: "must be positive (or infinite)",
        });
    }
    Ok(())
}

fn quality(name: &str, v: f64) -> Result<(), ObjectiveError> {
    if !(v.is_finite() && v > 0.0) {
        return Err(ObjectiveError::InvalidValue {
            name: name.into(),
            value: v,
            reason: "quality factor must be finite and positive",
        });
    }
    Ok(())
}

impl FrequencyWeighting {
    /// A weighting from its parameters.
    ///
    /// # Errors
    /// [`ObjectiveError::InvalidValue`] naming the parameter: f₁ not finite and ≥ 0; f₂…f₆ not positive;
    /// a used Q not finite and positive; f₅ and f₆ not both finite or both infinite; K not finite and positive.
    pub fn new(p: WeightingParameters) -> Result<Self, ObjectiveError> {
        if !(p.f1_hz.is_finite() && p.f1_hz >= 0.0) {
            return Err(ObjectiveError::InvalidValue {
                name: "f1_hz".into(),
                value: p.f1_hz,
                reason: "must be finite and non-negative",
            });
        }
        positive_or_inf("f2_hz", p.f2_hz)?;
        positive_or_inf("f3_hz", p.f3_hz)?;
        positive_or_inf("f4_hz", p.f4_hz)?;
        positive_or_inf("f5_hz", p.f5_hz)?;
        positive_or_inf("f6_hz", p.f6_hz)?;
        if p.f4_hz.is_finite() {
            quality("q4", p.q4)?;
        }
        if p.f5_hz.is_finite() != p.f6_hz.is_finite() {
            return Err(ObjectiveError::InvalidValue {
                name: "f5_hz".into(),
                value: p.f5_hz,
                reason: "f5 and f6 must be both finite or both infinite",
            });
        }
        if p.f5_hz.is_finite() {
            quality("q5", p.q5)?;
            quality("q6", p.q6)?;
        }
        if !(p.gain.is_finite() && p.gain > 0.0) {
            return Err(ObjectiveError::InvalidValue {
                name: "gain".into(),
                value: p.gain,
                reason: "must be finite and positive",
            });
        }
        Ok(Self { p })
    }

    /// The parameters.
    pub fn parameters(&self) -> &WeightingParameters {
        &self.p
    }

    /// The four factors at ω (rad/s, ω ≥ 0), each evaluated at s = jω.
    pub fn factors(&self, omega_rad_s: f64) -> WeightingFactors {
        let w = omega_rad_s;
        let w2 = w * w;
        let one = c64::new(1.0, 0.0);
        let p = &self.p;
        let high_pass = if p.f1_hz > 0.0 {
            let w1 = 2.0 * PI * p.f1_hz;
            c64::new(-w2, 0.0) / c64::new(w1 * w1 - w2, w * w1 / FRAC_1_SQRT_2)
        } else {
            one
        };
        let low_pass = if p.f2_hz.is_finite() {
            let wl = 2.0 * PI * p.f2_hz;
            c64::new(wl * wl, 0.0) / c64::new(wl * wl - w2, w * wl / FRAC_1_SQRT_2)
        } else {
            one
        };
        let num = if p.f3_hz.is_finite() {
            c64::new(1.0, w / (2.0 * PI * p.f3_hz))
        } else {
            one
        };
        let den = if p.f4_hz.is_finite() {
            let w4 = 2.0 * PI * p.f4_hz;
            c64::new(1.0 - w2 / (w4 * w4), w / (p.q4 * w4))
        } else {
            one
        };
        let transition = num / den;
        let step = if p.f5_hz.is_finite() {
            let w5 = 2.0 * PI * p.f5_hz;
            let w6 = 2.0 * PI * p.f6_hz;
            c64::new(w5 * w5 - w2, w * w5 / p.q5) / c64::new(w6 * w6 - w2, w * w6 / p.q6)
        } else {
            one
        };
        WeightingFactors {
            high_pass,
            low_pass,
            transition,
            step,
            gain: p.gain,
        }
    }

    /// H(jω) at ω in rad/s (ω ≥ 0; H(−jω) = conj H(jω)).
    pub fn response(&self, omega_rad_s: f64) -> c64 {
        self.factors(omega_rad_s).product()
    }

    /// H(j2πf) at f in Hz.
    pub fn response_hz(&self, freq_hz: f64) -> c64 {
        self.response(2.0 * PI * freq_hz)
    }

    /// |H(jω)|.
    pub fn magnitude(&self, omega_rad_s: f64) -> f64 {
        self.response(omega_rad_s).norm()
    }

    /// arg H(jω) in (−π, π].
    pub fn phase_rad(&self, omega_rad_s: f64) -> f64 {
        self.response(omega_rad_s).arg()
    }

    /// Weighted r.m.s. of a sum of harmonics (peak phasors, distinct frequencies):
    /// a_w = √(Σ_k |H(jω_k) A_k|² / 2). A tone of peak A has r.m.s. |A|/√2; tones of distinct
    /// frequencies add in quadrature.
    ///
    /// # Errors
    /// [`ObjectiveError::InvalidValue`] for a negative or non-finite ω or a non-finite amplitude, or for
    /// two harmonics at the same frequency (add them as phasors first).
    ///
    /// # Example
    /// ```
    /// use rotorvib_objective::{Harmonic, Iso2631Weighting};
    /// use faer::c64;
    /// let wk = Iso2631Weighting::Wk.filter();
    /// let omega = 2.0 * std::f64::consts::PI * 25.0;
    /// let a = wk.weighted_rms(&[Harmonic { omega_rad_s: omega, amplitude: c64::new(1.0, 0.0) }]).unwrap();
    /// assert!((a - wk.magnitude(omega) / 2f64.sqrt()).abs() < 1e-15);
    /// ```
    pub fn weighted_rms(&self, harmonics: &[Harmonic]) -> Result<f64, ObjectiveError> {
        check_harmonics(harmonics)?;
        let ms: f64 = harmonics
            .iter()
            .map(|h| (self.response(h.omega_rad_s) * h.amplitude).norm_sqr())
            .sum::<f64>()
            / 2.0;
        Ok(ms.sqrt())
    }
}

/// One harmonic component x(t) = Re(A e^{jωt}) with a peak phasor A (SI unit, e.g. m/s²).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Harmonic {
    /// ω in rad/s (≥ 0).
    pub omega_rad_s: f64,
    /// Peak complex amplitude A.
    pub amplitude: c64,
}

fn check_harmonics(harmonics: &[Harmonic]) -> Result<(), ObjectiveError> {
    for (k, h) in harmonics.iter().enumerate() {
        if !(h.omega_rad_s.is_finite() && h.omega_rad_s >= 0.0) {
            return Err(ObjectiveError::InvalidValue {
                name: format!("omega_rad_s of harmonic {k}"),
                value: h.omega_rad_s,
                reason: "must be finite and non-negative",
            });
        }
        if !(h.amplitude.re.is_finite() && h.amplitude.im.is_finite()) {
            return Err(ObjectiveError::InvalidValue {
                name: format!("amplitude of harmonic {k}"),
                value: h.amplitude.norm(),
                reason: "must be finite",
            });
        }
        if harmonics[..k]
            .iter()
            .any(|o| o.omega_rad_s == h.omega_rad_s)
        {
            return Err(ObjectiveError::InvalidValue {
                name: format!("omega_rad_s of harmonic {k}"),
                value: h.omega_rad_s,
                reason: "repeats an earlier harmonic's frequency: add equal-frequency phasors before the r.m.s.",
            });
        }
    }
    Ok(())
}

/// Un-weighted r.m.s. of a sum of harmonics: √(Σ_k |A_k|²/2).
///
/// # Errors
/// As [`FrequencyWeighting::weighted_rms`].
pub fn rms(harmonics: &[Harmonic]) -> Result<f64, ObjectiveError> {
    check_harmonics(harmonics)?;
    Ok((harmonics
        .iter()
        .map(|h| h.amplitude.norm_sqr())
        .sum::<f64>()
        / 2.0)
        .sqrt())
}

/// The weighting and multiplying factor k of one axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisWeighting {
    /// Frequency weighting of the axis.
    pub weighting: Iso2631Weighting,
    /// Multiplying factor k.
    pub k: f64,
}

/// Weightings and k factors of three axes at one measuring location (ISO 2631-1 clauses 7–8).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriaxialWeighting {
    /// x (fore-aft, or roll for rotations).
    pub x: AxisWeighting,
    /// y (lateral, or pitch).
    pub y: AxisWeighting,
    /// z (vertical, or yaw).
    pub z: AxisWeighting,
}

/// The weighted r.m.s. per axis and the total value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TotalValue {
    /// a_wx (unit of the input, e.g. m/s²), without k.
    pub a_wx: f64,
    /// a_wy.
    pub a_wy: f64,
    /// a_wz.
    pub a_wz: f64,
    /// a_v = √(k_x²a_wx² + k_y²a_wy² + k_z²a_wz²).
    pub a_v: f64,
}

impl TriaxialWeighting {
    /// Seated, comfort, seat surface translations (ISO 2631-1 8.2.2): x, y Wd k = 1; z Wk k = 1.
    pub fn seat_surface_comfort() -> Self {
        Self::xyz(
            Iso2631Weighting::Wd,
            1.0,
            Iso2631Weighting::Wd,
            1.0,
            Iso2631Weighting::Wk,
            1.0,
        )
    }

    /// Seated, health, seat surface (ISO 2631-1 7.2.3): x, y Wd k = 1.4; z Wk k = 1.
    pub fn seat_surface_health() -> Self {
        Self::xyz(
            Iso2631Weighting::Wd,
            1.4,
            Iso2631Weighting::Wd,
            1.4,
            Iso2631Weighting::Wk,
            1.0,
        )
    }

    /// Seated, comfort, seat back (ISO 2631-1 8.2.2): x Wc k = 0.8; y Wd k = 0.5; z Wd k = 0.4.
    pub fn seat_back_comfort() -> Self {
        Self::xyz(
            Iso2631Weighting::Wc,
            0.8,
            Iso2631Weighting::Wd,
            0.5,
            Iso2631Weighting::Wd,
            0.4,
        )
    }

    /// Seated, comfort, floor under the feet (ISO 2631-1 8.2.2): x, y Wk k = 0.25; z Wk k = 0.4.
    pub fn feet_comfort() -> Self {
        Self::xyz(
            Iso2631Weighting::Wk,
            0.25,
            Iso2631Weighting::Wk,
            0.25,
            Iso2631Weighting::Wk,
            0.4,
        )
    }

    /// Seated, comfort, seat rotations (ISO 2631-1 8.2.2): roll We k = 0.63, pitch We k = 0.4, yaw We k = 0.2.
    pub fn seat_rotation_comfort() -> Self {
        Self::xyz(
            Iso2631Weighting::We,
            0.63,
            Iso2631Weighting::We,
            0.4,
            Iso2631Weighting::We,
            0.2,
        )
    }

    /// Standing, comfort, floor (ISO 2631-1 8.2.3): x, y Wd k = 1; z Wk k = 1.
    pub fn standing_comfort() -> Self {
        Self::xyz(
            Iso2631Weighting::Wd,
            1.0,
            Iso2631Weighting::Wd,
            1.0,
            Iso2631Weighting::Wk,
            1.0,
        )
    }

    /// The three filters (x, y, z).
    pub fn filters(&self) -> [FrequencyWeighting; 3] {
        [
            self.x.weighting.filter(),
            self.y.weighting.filter(),
            self.z.weighting.filter(),
        ]
    }

    /// Diagonal entries of W, [k_x²/2, k_y²/2, k_z²/2], with which J = yᴴWy of the H-weighted peak
    /// phasors of one tone is a_v² (the ½ turns peak into r.m.s.); see
    /// [`crate::SensorWeights::iso_weighted`].
    pub fn a_v_squared_weights(&self) -> [f64; 3] {
        [
            0.5 * self.x.k * self.x.k,
            0.5 * self.y.k * self.y.k,
            0.5 * self.z.k * self.z.k,
        ]
    }

    fn xyz(
        wx: Iso2631Weighting,
        kx: f64,
        wy: Iso2631Weighting,
        ky: f64,
        wz: Iso2631Weighting,
        kz: f64,
    ) -> Self {
        Self {
            x: AxisWeighting {
                weighting: wx,
                k: kx,
            },
            y: AxisWeighting {
                weighting: wy,
                k: ky,
            },
            z: AxisWeighting {
                weighting: wz,
                k: kz,
            },
        }
    }

    /// Weighted r.m.s. per axis from the harmonic content of each axis, and the total value a_v.
    ///
    /// # Errors
    /// As [`FrequencyWeighting::weighted_rms`]; [`ObjectiveError::InvalidValue`] for a negative or
    /// non-finite k.
    ///
    /// # Example
    /// ```
    /// use rotorvib_objective::{Harmonic, TriaxialWeighting};
    /// use faer::c64;
    /// let tone = |a: f64| [Harmonic { omega_rad_s: 2.0 * std::f64::consts::PI * 25.0, amplitude: c64::new(a, 0.0) }];
    /// let t = TriaxialWeighting::seat_surface_comfort().total_value(&tone(0.3), &tone(0.2), &tone(1.0)).unwrap();
    /// assert!((t.a_v - (t.a_wx.powi(2) + t.a_wy.powi(2) + t.a_wz.powi(2)).sqrt()).abs() < 1e-15);
    /// ```
    pub fn total_value(
        &self,
        x: &[Harmonic],
        y: &[Harmonic],
        z: &[Harmonic],
    ) -> Result<TotalValue, ObjectiveError> {
        let a_wx = self.x.weighting.filter().weighted_rms(x)?;
        let a_wy = self.y.weighting.filter().weighted_rms(y)?;
        let a_wz = self.z.weighting.filter().weighted_rms(z)?;
        let a_v = total_value([self.x.k, self.y.k, self.z.k], [a_wx, a_wy, a_wz])?;
        Ok(TotalValue {
            a_wx,
            a_wy,
            a_wz,
            a_v,
        })
    }
}

/// a_v = √(k_x²a_wx² + k_y²a_wy² + k_z²a_wz²).
///
/// # Errors
/// [`ObjectiveError::InvalidValue`] for a negative or non-finite k or a_w.
///
/// # Example
/// ```
/// let a_v = rotorvib_objective::total_value([1.4, 1.4, 1.0], [0.3, 0.4, 0.0]).unwrap();
/// assert!((a_v - 0.7).abs() < 1e-15);
/// ```
pub fn total_value(k: [f64; 3], a_w: [f64; 3]) -> Result<f64, ObjectiveError> {
    let mut s = 0.0;
    for (axis, (ki, ai)) in ["x", "y", "z"].iter().zip(k.iter().zip(a_w)) {
        if !(ki.is_finite() && *ki >= 0.0) {
            return Err(ObjectiveError::InvalidValue {
                name: format!("k_{axis}"),
                value: *ki,
                reason: "must be finite and non-negative",
            });
        }
        if !(ai.is_finite() && ai >= 0.0) {
            return Err(ObjectiveError::InvalidValue {
                name: format!("a_w{axis}"),
                value: ai,
                reason: "must be finite and non-negative",
            });
        }
        s += ki * ki * ai * ai;
    }
    Ok(s.sqrt())
}

/// The likely reactions to a total value a_v in public transport (ISO 2631-1 Annex C.2.3). The
/// standard's bands overlap; [`comfort_reactions`] reports all that apply.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ComfortReaction {
    /// a_v < 0.315 m/s².
    NotUncomfortable,
    /// 0.315 ≤ a_v < 0.63 m/s².
    ALittleUncomfortable,
    /// 0.5 ≤ a_v < 1 m/s².
    FairlyUncomfortable,
    /// 0.8 ≤ a_v < 1.6 m/s².
    Uncomfortable,
    /// 1.25 ≤ a_v < 2.5 m/s².
    VeryUncomfortable,
    /// a_v > 2 m/s².
    ExtremelyUncomfortable,
}

impl std::fmt::Display for ComfortReaction {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.description())
    }
}

impl ComfortReaction {
    /// All bands, mildest first.
    pub const ALL: [ComfortReaction; 6] = [
        Self::NotUncomfortable,
        Self::ALittleUncomfortable,
        Self::FairlyUncomfortable,
        Self::Uncomfortable,
        Self::VeryUncomfortable,
        Self::ExtremelyUncomfortable,
    ];

    /// The band's limits in m/s² as (lower, upper); the band holds lower ≤ a_v < upper, except
    /// "extremely uncomfortable", which holds a_v > 2 (the standard's "greater than 2 m/s²").
    pub fn range_m_s2(self) -> (f64, f64) {
        match self {
            Self::NotUncomfortable => (0.0, 0.315),
            Self::ALittleUncomfortable => (0.315, 0.63),
            Self::FairlyUncomfortable => (0.5, 1.0),
            Self::Uncomfortable => (0.8, 1.6),
            Self::VeryUncomfortable => (1.25, 2.5),
            Self::ExtremelyUncomfortable => (2.0, f64::INFINITY),
        }
    }

    /// The standard's wording.
    pub fn description(self) -> &'static str {
        match self {
            Self::NotUncomfortable => "not uncomfortable",
            Self::ALittleUncomfortable => "a little uncomfortable",
            Self::FairlyUncomfortable => "fairly uncomfortable",
            Self::Uncomfortable => "uncomfortable",
            Self::VeryUncomfortable => "very uncomfortable",
            Self::ExtremelyUncomfortable => "extremely uncomfortable",
        }
    }

    fn contains(self, a_v: f64) -> bool {
        let (lo, hi) = self.range_m_s2();
        match self {
            Self::ExtremelyUncomfortable => a_v > lo,
            _ => a_v >= lo && a_v < hi,
        }
    }
}

/// Every ISO 2631-1 comfort band that contains a_v (m/s²), mildest first (one or two bands).
///
/// # Errors
/// [`ObjectiveError::InvalidValue`] for a negative or non-finite a_v.
///
/// # Example
/// ```
/// use rotorvib_objective::{comfort_reactions, ComfortReaction};
/// assert_eq!(
///     comfort_reactions(0.55).unwrap(),
///     vec![ComfortReaction::ALittleUncomfortable, ComfortReaction::FairlyUncomfortable]
/// );
/// ```
pub fn comfort_reactions(a_v_m_s2: f64) -> Result<Vec<ComfortReaction>, ObjectiveError> {
    if !(a_v_m_s2.is_finite() && a_v_m_s2 >= 0.0) {
        return Err(ObjectiveError::InvalidValue {
            name: "a_v_m_s2".into(),
            value: a_v_m_s2,
            reason: "must be finite and non-negative",
        });
    }
    Ok(ComfortReaction::ALL
        .into_iter()
        .filter(|b| b.contains(a_v_m_s2))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bands_cover_every_value_and_overlap_as_the_standard_says() {
        use ComfortReaction::*;
        assert_eq!(comfort_reactions(0.0).unwrap(), vec![NotUncomfortable]);
        assert_eq!(
            comfort_reactions(0.315).unwrap(),
            vec![ALittleUncomfortable]
        );
        assert_eq!(comfort_reactions(0.7).unwrap(), vec![FairlyUncomfortable]);
        assert_eq!(
            comfort_reactions(0.9).unwrap(),
            vec![FairlyUncomfortable, Uncomfortable]
        );
        assert_eq!(
            comfort_reactions(1.3).unwrap(),
            vec![Uncomfortable, VeryUncomfortable]
        );
        assert_eq!(comfort_reactions(2.0).unwrap(), vec![VeryUncomfortable]);
        assert_eq!(
            comfort_reactions(2.2).unwrap(),
            vec![VeryUncomfortable, ExtremelyUncomfortable]
        );
        assert_eq!(
            comfort_reactions(3.0).unwrap(),
            vec![ExtremelyUncomfortable]
        );
        // No gaps: a fine sweep always finds at least one band.
        for i in 0..4000 {
            let a = i as f64 * 1e-3;
            let b = comfort_reactions(a).unwrap();
            assert!(!b.is_empty() && b.len() <= 2, "{a}: {b:?}");
        }
        assert!(comfort_reactions(-0.1).is_err());
        assert!(comfort_reactions(f64::NAN).is_err());
    }

    #[test]
    fn rms_of_harmonics_adds_in_quadrature() {
        let h = [
            Harmonic {
                omega_rad_s: 10.0,
                amplitude: c64::new(3.0, 0.0),
            },
            Harmonic {
                omega_rad_s: 20.0,
                amplitude: c64::new(0.0, 4.0),
            },
        ];
        // 5/√2: the r.m.s. of 3cos(10t) − 4 sin(20t).
        assert!((rms(&h).unwrap() - 5.0 / 2f64.sqrt()).abs() < 1e-15);
        // Time-domain check: mean of x² over a common period 2π/10.
        let n = 20000;
        let t_end = 2.0 * PI / 10.0;
        let ms: f64 = (0..n)
            .map(|i| {
                let t = t_end * i as f64 / n as f64;
                let x: f64 = h
                    .iter()
                    .map(|k| (k.amplitude * c64::new(0.0, k.omega_rad_s * t).exp()).re)
                    .sum();
                x * x
            })
            .sum::<f64>()
            / n as f64;
        assert!((ms.sqrt() - rms(&h).unwrap()).abs() < 1e-12);
        let dup = [h[0], h[0]];
        assert!(rms(&dup).is_err());
    }

    #[test]
    fn invalid_parameters_are_rejected() {
        let mut p = Iso2631Weighting::Wk.parameters();
        p.q5 = 0.0;
        assert!(FrequencyWeighting::new(p).is_err());
        let mut p = Iso2631Weighting::Wd.parameters();
        p.f5_hz = 2.0;
        assert!(FrequencyWeighting::new(p).is_err());
        let mut p = Iso2631Weighting::Wd.parameters();
        p.f1_hz = -1.0;
        assert!(FrequencyWeighting::new(p).is_err());
    }
}
