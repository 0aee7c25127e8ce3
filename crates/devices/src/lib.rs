//! Vibration-reduction devices as frequency-domain feedback on a nominal plant.
//!
//! A device touches the plant at terminals. Following the paper's Fig. 2 (docs/theory.md), it
//! returns its dynamic stiffness K(ω): the force `f_A = K y` it needs to follow the terminal
//! displacement phasors y; the plant receives `f = f_H − f_A`. The assembly closes the loop on
//! cached plant blocks, `y = (I + G_yu K)⁻¹ G_yw w`, so a device only has to evaluate K(ω)
//! quickly and without allocating ([`Device::dynamic_stiffness_into`]).
//!
//! Every time-invariant device here is a lumped [`Network`] of masses, springs (with viscous
//! damping or a structural loss factor), dampers and rigid levers on terminal and internal
//! DOFs:
//!
//! ```text
//! D(ω) = K + jωC − ω²M,    K_dev(ω) = D_tt − D_ti D_ii⁻¹ D_it,    x_i = −D_ii⁻¹ D_it y
//! ```
//!
//! The presets are thin constructors over it: [`Msa`] (paper §3.1), [`Davi`] (§3.2, with the
//! exact lever kinematics), [`IsotropicMva`] (§3.3 with k_x = k_y), [`Tma`] (Den Hartog) and
//! [`Live`] (fluid inertia), each with its tuning formula. The anisotropic mast absorber is not
//! a K(ω): its springs rotate, it is periodic at 2Ω and couples ω to ω + 2nΩ. It implements
//! [`PeriodicDevice`] and is evaluated by [`harmonic_response`] (harmonic balance over the
//! plant's frequency response) and checked for stability by [`floquet_multipliers`].
//!
//! Derivations, including where the paper's formulas are corrected, are in docs/devices.md
//! (to be merged into docs/theory.md).
//!
//! When not to use it: nonlinear devices (friction, end stops, amplitude-dependent elastomers)
//! and active control laws are not networks; a structural loss factor is a frequency-domain
//! idealisation with no causal realization, so time-domain stability uses its equivalent viscous
//! damping at one frequency ([`Device::realization_at`]).
#![deny(missing_docs)]

mod device;
mod error;
mod linalg;
mod network;
mod params;
pub mod pendulum;
mod periodic;
mod presets;
mod realization;
pub mod registry;

pub use device::{
    Bounds, Device, Parameter, Realization, Role, Terminal, TerminalAxis, TerminalAxisError,
};
pub use error::DeviceError;
/// Re-exported so that [`forward_device_to_network!`] works in downstream crates.
pub use faer;
pub use network::{Element, ElementKind, MAX_INLINE_DOFS, Network, Property, SpringProps};
pub use params::{ParameterTable, TiedParameter};
pub use pendulum::{
    HubPendulumConfig, HubPendulumSet, PendulumPlane, SpinDirection, in_plane_pendulum_omega,
    out_of_plane_pendulum_omega, pendulum_length_m,
};
pub use periodic::{
    AnisotropicMva, AnisotropicMvaConfig, FloquetConfig, FloquetResult, HarmonicComponent,
    HarmonicConfig, HarmonicError, HarmonicResponse, PeriodicDevice, PlantBlocks,
    ZeroHarmonicPolicy, ZeroHarmonicReport, floquet_multipliers, harmonic_response,
};
pub use presets::{
    Davi, DaviConfig, DenHartog, Elastomer, IsotropicMva, IsotropicMvaConfig, Live, LiveConfig,
    Msa, MsaConfig, PortLiquid, Tma, TmaConfig, davi_antiresonance_omega, davi_tuning_lever_ratio,
    davi_tuning_mass, den_hartog_optimum, msa_tuning_kb, msa_tuning_omega,
};
pub use registry::{
    BuiltPreset, CushionConfig, NetworkSpec, Presence, PresetBuilder, PresetDescriptor,
    PresetError, PresetInput, PresetParameter, PresetRole, device_presets, find_preset,
};
