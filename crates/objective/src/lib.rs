//! Performance indices, human-vibration metrics and derivative-free optimizers for rotorvib.
//!
//! A vibration engineer judges a set of devices by one number per design. This crate computes that
//! number and provides the generic searches that tune it; it knows nothing of plants or devices (the
//! responses y arrive as complex phasors), so `rotorvib-assembly` composes it with the closed loop.
//!
//! **Performance index** (the paper's eq. 6–7, [`PerformanceIndex`]):
//!
//! J = Σ_c w_c y_cᴴ W y_c + gᴴ R g,  J₀ = Σ_c w_c y_0cᴴ W y_0c,  PI = (J/J₀ − 1)·100 %,
//!
//! with y_c the performance-sensor phasors of load case c (y_0c those of the nominal plant), W
//! Hermitian positive semidefinite over sensors and axes ([`SensorWeights`]), R symmetric positive
//! semidefinite over the tuning parameters g ([`ParameterWeights`]), both with units that make J
//! dimensionless, and w_c ≥ 0 the load-case weights. PI < 0 is an improvement.
//!
//! **Human vibration** ([`iso2631`]): the ISO 2631-1 weightings Wk, Wd, Wc, We, Wj, Wf as exact
//! analogue transfer functions H(jω) from the ISO 8041 filter definitions, weighted r.m.s. values of
//! harmonic signals a_w = √(Σ_k |H(jω_k)A_k|²/2), the total value
//! a_v = √(k_x²a_wx² + k_y²a_wy² + k_z²a_wz²) with the standard's k factors, and the comfort reaction
//! bands. For harmonic responses, J with W = diag(k_i²/2) applied to H-weighted phasors
//! ([`SensorWeights::iso_weighted`]) is exactly a_v².
//!
//! **Band objectives** ([`band_value`]): the worst case or the trapezoidal mean of J over a frequency
//! or rotor-speed band.
//!
//! **Vibration index** ([`VibrationIndex`]): VI = √(Σ_i w_i |a_i|²)/g at N_b/rev.
//!
//! **Optimizers** ([`optimize`]): bounded Nelder–Mead with restarts, seeded multi-start, and for one
//! parameter a grid scan followed by Brent's method.
//!
//! **When not to use it.** The ISO weightings here are continuous-time transfer functions for
//! frequency-domain (harmonic) data: filtering sampled time histories needs a discretisation
//! (bilinear or matched-z) that this crate does not provide. The comfort bands are the standard's
//! guidance for public transport, not a health criterion. The optimizers are for a handful of
//! parameters (Nelder–Mead degrades beyond about ten); they find local minima, which multi-start
//! and the scalar grid scan only make more likely to be global.

#![deny(missing_docs)]

pub mod band;
pub mod error;
pub mod index;
pub mod iso2631;
pub mod optimize;
pub mod vibration_index;

pub use band::{BandStatistic, band_value};
pub use error::ObjectiveError;
pub use index::{
    IndexValue, ParameterCost, ParameterWeights, PerformanceIndex, SensorWeights,
    performance_index, pi_percent,
};
pub use iso2631::{
    AxisWeighting, ComfortReaction, FrequencyWeighting, Harmonic, Iso2631Weighting, TotalValue,
    TriaxialWeighting, WeightingFactors, WeightingParameters, comfort_reactions, rms, total_value,
};
pub use vibration_index::{STANDARD_GRAVITY_M_S2, VibrationIndex};
