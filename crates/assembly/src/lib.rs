//! Scenarios for rotorvib: the TOML description of a helicopter, its loads, its devices and what
//! to compute; validated with every error's place, built into a plant, loads and devices, and
//! run as analyses.
//!
//! - [`schema`]: the serde structures of a scenario file, raw as parsed (every table denies
//!   unknown keys);
//! - [`model`]: validation into a [`Model`] (rotor, plant, load cases, sensors, devices, device
//!   sets, analyses), collecting every problem with its file, line and column ([`diag`]); the
//!   plant itself is built by a private `plant` module, one file per plant kind (matrices,
//!   structure, interconnect, family, flight block, rotor);
//! - [`devices`]: device recipes from `[[devices]]`;
//! - [`analysis`]: one module per analysis kind (harmonic, sweep, stability, modes, tune and
//!   robust-tune, rpm, parameter), each with the validation of its own keys and its run, and the
//!   registry [`ANALYSIS_KINDS`] that the validator and `rotorvib list` read;
//! - [`mod@run`]: runs a model's analyses in file order, returning `summary.json` and one table
//!   per analysis;
//! - [`loops`]: device loops closed on the nominal plant, in the frequency domain and, for the
//!   poles, in state space from the devices' realizations;
//! - [`tuning`]: tuning device parameters on cached plant blocks;
//! - [`cancel`]: the request that stops a run in flight (Ctrl-C), read by the analyses' loops;
//! - [`structure`]: the TOML schema of finite-element structures, also a scenario's plant
//!   (`[plant] kind = "structure"`);
//! - [`family`]: plant families over a parameter grid;
//! - [`modes`]: the `modes` analysis of a structure plant (full and Craig–Bampton modes), kept
//!   at this path for its users.
//!
//! This crate is the only one that knows TOML. It reads model files through `rotorvib-io` and
//! writes nothing: the binary writes the results.
#![deny(missing_docs)]

pub mod analysis;
pub mod cancel;
pub mod devices;
pub mod diag;
pub mod family;
pub mod loops;
pub mod model;
mod plant;
pub mod run;
pub mod schema;
pub mod structure;
pub mod tuning;

pub use analysis::modes;
pub use analysis::study;

pub use model::{
    ANALYSIS_KINDS, Analysis, AnalysisKind, LoadCase, Model, Rotor, ScenarioError, Sensor,
    load_scenario,
};
pub use run::{RunError, RunOptions, RunOutput, Summary, run};
