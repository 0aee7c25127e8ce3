//! Structural components for rotorcraft vibration: finite elements, Craig–Bampton reduction,
//! assembly of components and the modal state-space export.
//!
//! The paper's plant is assembled from components (airframe modes from NASTRAN, a gearbox on
//! struts, the rotor) by Craig–Bampton component mode synthesis. This crate takes each
//! component either as finite elements ([`Model`]: 3D Euler–Bernoulli beams with consistent
//! mass, axial rods, 6×6 bushings, lumped masses with rotary inertia and offsets, RBE2 rigid
//! links, single-point constraints) or as NASTRAN-style matrices with a DOF map
//! ([`Component::from_matrices`]), reduces it, joins the pieces at their interface DOFs and
//! exports a modal [`rotorvib_ss::StateSpace`] with named force inputs and motion outputs.
//!
//! # Equations
//!
//! Every component is `M q̈ + K q = f` on generalized coordinates q with a recovery
//! `u = T q` of every physical DOF (6 per node, NASTRAN's components 1–6 = tx, ty, tz, rx, ry,
//! rz in global axes, SI units).
//!
//! * Eigenproblem `K φ = λ M φ` by a Cholesky factorisation and a symmetric eigensolver
//!   (never the general QZ path), Φ M-orthonormal. The factorised matrix is the shifted
//!   stiffness `K + σM = L Lᵀ` (shift-invert: `L⁻¹ M L⁻ᵀ = Y diag(μ) Yᵀ`, `λ = 1/μ − σ`,
//!   `Φ = L⁻ᵀ Y diag(μ)^-½`) after equilibrating M to a unit diagonal: the plain
//!   `M = L Lᵀ`, `C = L⁻¹ K L⁻ᵀ` form gives the low modes an absolute error of order ε·λ_max
//!   times the growth of ill-conditioned beam mass matrices, which on a 300-element beam
//!   put a rigid-body mode at 1.5 Hz; the shifted form keeps them at 1e-4 Hz. DOFs with
//!   stiffness but no mass are condensed statically first (`K̂ = K_mm − K_m0 K_00⁻¹ K_0m`);
//!   DOFs with neither are removed when the component is built (NASTRAN's AUTOSPC) and
//!   reported.
//! * Craig–Bampton ([`craig_bampton`]): with boundary b and interior i,
//!   `u_i = Ψ u_b + Φ_k q`, `Ψ = −K_ii⁻¹ K_ib`, `K_ii Φ = M_ii Φ Λ`, so
//!   `K̂ = [[K_bb + K_bi Ψ, 0], [0, Λ]]`, `M̂ = [[M̂_bb, M̂_bq], [M̂_qb, I]]` with
//!   `M̂_qb = Φ_kᵀ (M_ib + M_ii Ψ)`. Residual vectors `x = K_ii⁻¹ e_j`, M-orthogonalised against
//!   the kept modes, restore the static flexibility at chosen interior DOFs.
//! * Assembly ([`assemble`]): `K = Σ L_cᵀ K_c L_c` with Boolean localisations L_c that
//!   identify the joined interface DOFs.
//! * Export ([`export_state_space`]): modal coordinates η with `η̈ + 2ζω η̇ + ω² η = Φᵀ f`,
//!   states ordered (η_i, η̇_i) so A is block-diagonal with blocks `[[0, 1], [−ω², −2ζω]]`;
//!   an acceleration output has a feedthrough `D = c Φ Φᵀ b`.
//!
//! # When not to use it
//!
//! Components built from elements and [`Component`] are dense (faer `Mat<f64>`): fine up to a
//! few thousand DOFs. A full airframe (10⁵–2·10⁵ DOFs) stays sparse as a [`SparseComponent`]
//! and is reduced by [`craig_bampton_sparse`] (AMD-ordered Cholesky of `K_ii`, constraint modes
//! by one multi-right-hand-side solve, shift-invert block Lanczos with full
//! M-reorthogonalisation, a Sturm-sequence check from a Bunch–Kaufman `L B Lᵀ` of
//! `K_ii − σM_ii`); [`craig_bampton_auto`] picks the dense path up to [`DENSE_CB_MAX_DOFS`]. Beams are Euler–Bernoulli
//! (no shear deformation, no section rotary inertia): use enough elements and slender beams.
//! Damping is modal only. File reading (Matrix Market, OP4) lives in `rotorvib-io`; the TOML
//! schema in `rotorvib-assembly`.
#![deny(missing_docs)]

mod cb;
mod component;
mod dof;
mod elements;
mod error;
mod export;
mod lanczos;
mod linalg;
mod model;
mod modes;
pub mod rotor;
mod sparse_cb;
mod spfactor;
mod system;

pub use cb::{
    CbCheck, CbConfig, CbResult, EffectiveMassRow, ModeSelection, craig_bampton,
    craig_bampton_matrices,
};
pub use component::{Component, ComponentCheck, Coord, DofStatus, MassProperties, PrepReport};
pub use dof::{ComponentSet, Dof, Node, component_name, parse_boundary};
pub use error::CmsError;
pub use export::{
    Damping, ExportConfig, InputSpec, Load, Measure, ModalModel, OutputKind, OutputSpec, PointRef,
    TruncationError, export_state_space,
};
pub use model::{
    Beam, Bushing, BushingLocation, Damper, DamperKind, LumpedMass, Model, Rbe2, Rod, RodMass,
    RodStiffness, SparseMatrices, Spc,
};
pub use modes::{Modes, ModesConfig, normal_modes};
pub use rotor::{
    BladeInertiaAtHub, BladeMotion, BladeProperties, ColemanTransform, DofLoad, DofOutput, HubDofs,
    MultibladeCoordinate, MultibladeHarmonic, RotationSense, RotorChannelNames, RotorConfig,
    RotorError, RotorModel, SecondOrderModel, coleman_transform, multiblade_harmonics,
};
pub use sparse_cb::{
    CbStage, DENSE_CB_MAX_DOFS, SparseCbStats, SparseComponent, craig_bampton_auto,
    craig_bampton_sparse,
};
pub use system::{
    JoinConfig, JoinReport, Joint, NodeMatching, System, TripletStorage, assemble,
    dense_from_triplets,
};
