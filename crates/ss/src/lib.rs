//! The state-space core of rotorvib: plants with named channels, their frequency response,
//! interconnection and poles.
//!
//! A plant is `ẋ = Ax + Bu`, `y = Cx + Du` ([`StateSpace`]) with every input and output a named
//! [`Channel`] carrying a [`Quantity`] in SI units. Its frequency response
//! `G(jω) = C(jωI − A)⁻¹B + D` is prepared once by [`FrequencyResponse::prepare`], which picks
//! the fastest kernel that stays accurate (modal blocks, real eigendecomposition, Hessenberg) and
//! says which; sweeps run in parallel over frequencies with identical numbers for any thread
//! count. A frequency on a pole is an error, never `inf`.
//!
//! Devices are attached in the frequency domain by the loop-closure kernel of [`closure`]
//! ([`LoopCache`]: `y = (I + G_yu K)⁻¹ G_yw w`, `z = G_zw w − G_zu K y`, with the exact
//! conversion of velocity and acceleration terminals and the ill-posed-loop rule) or in state space by [`feedback`]
//! (python-control's semantics). [`poles()`], [`damp`] and [`stability`] give the modal figures and
//! the verdict, with rigid-body poles reported apart.
//!
//! This crate knows no files, no TOML and no device physics: those live above it. Conventions
//! (units, phasors `x(t) = Re(X e^{jωt})` with peak amplitudes, the device sign) are in
//! docs/theory.md.
#![deny(missing_docs)]

pub mod blocks;
pub mod channel;
pub mod closure;
pub mod error;
pub mod freqresp;
pub mod grid;
pub mod interconnect;
pub mod numbers;
pub mod poles;
pub mod signals;
pub mod statespace;
pub mod synth;

pub use blocks::{
    ActuatorBandwidth, BlockError, FlightModel, FlightPoleReport, RigidModeMap, RigidSubstitution,
    ServoActuator, Substituted, classify_flight_poles, flight_block, rigid_accel_rows,
    servo_actuator, substitute_rigid_body,
};
pub use channel::{Channel, Quantity};
pub use closure::{
    ClosedView, Closing, ClosureScratch, ILL_POSED_RCOND, LoopCache, displacement_like,
    to_displacement_like,
};
pub use error::SsError;
pub use freqresp::{
    AccuracyCheck, FrequencyResponse, FrfGrid, FrfOptions, FrfPath, FrfScratch, POLE_TOLERANCE,
    Parallelism, PathChoice, Pole, PrepReport,
};
pub use grid::{
    GridTooLarge, MAX_FREQUENCY_POINTS, MAX_RESPONSE_VALUES, check_frequency_points,
    frequency_grid_hz, hz_of_rad_s,
};
pub use interconnect::{
    ClosedResponse, FeedbackSign, LoopBlocks, append, feedback, parallel, series, static_gain,
};
pub use numbers::{as_meant, num};
pub use poles::{PoleClass, PoleInfo, Stability, damp, poles, stability};
pub use signals::{
    AlgebraicLoopPolicy, Connection, ImplicitConnections, InterconnectSpec, Interconnected,
    SignalError, Subsystem, interconnect,
};
pub use statespace::StateSpace;
