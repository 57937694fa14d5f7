//! no_std, no-alloc controller core for a flexible rotor with a magnetorheological squeeze-film damper (MRSFD).
//!
//! Everything the MCU runs each control period lives here, in `f32` and fixed-size storage, so that the firmware
//! and the host-side software-in-the-loop run the very same code:
//!
//! - [`damper`]: the corrected short-bearing pi-film force of the paper's Eqs. 5-6 (per unit viscosity), rotated
//!   into the fixed frame, with the whirl rate taken as the instantaneous precession rate.
//! - [`actuator`]: the coil-current <-> plastic-viscosity map, saturating at both ends.
//! - [`model`]: the const-generic reduced rotor model and its steady-state observer (data generated elsewhere).
//! - [`fuzzy`]: the Takagi-Sugeno model of the film coefficients used by the fuzzy law.
//! - [`generated`]: the default model data written by the generators.
//! - [`law`]: the control laws (feedback linearisation, sliding mode, fuzzy, passive, on-off).
//! - [`supervisor`]: measurement checks, link watchdog, safe current and recovery.
//! - [`protocol`]: sensor / actuator / config / design / status frames (postcard + CRC-32 + COBS): the
//!   `mrsfd-protocol` crate's wire layer, re-exported.
//! - [`Controller`]: the per-period pipeline (decode, supervise, observe, law, clip, encode).
//! - [`design`] and [`upload`]: a whole design as one blob, and its upload over the link.
//!
//! Parameters that come from outside are checked and rejected with a [`ParamError`] that names the field and the
//! accepted range; nothing in the per-period path panics.
#![no_std]
#![deny(unsafe_code)]

#[cfg(test)]
extern crate std;

pub mod actuator;
mod blob;
mod config;
mod controller;
pub mod damper;
pub mod design;
mod fmath;
pub mod fuzzy;
pub mod generated;
pub mod law;
#[cfg(any(test, feature = "liveness"))]
pub mod liveness;
pub mod model;
#[cfg(test)]
mod numerics;
/// Signatures of config frames (feature `signed-config`).
#[cfg(feature = "signed-config")]
pub use mrsfd_protocol::signing;
/// The frames (the `mrsfd-protocol` crate's wire layer, shared with the firmware and the host tools).
pub use mrsfd_protocol::wire as protocol;
pub mod supervisor;
#[cfg(test)]
mod testkit;
pub mod upload;

pub use blob::BlobError;
pub use config::ControllerConfig;
pub use controller::{Controller, Reply};
pub use law::LawSet;

/// Most reduced-model states a controller of this build runs ([`Controller`] at [`MAX_STATES`], [`MAX_RULES`]
/// runs any design up to these sizes without recompiling).
pub const MAX_STATES: usize = 16;
/// Most Takagi-Sugeno rules a controller of this build runs.
pub const MAX_RULES: usize = 8;

/// The controller at this build's capacity: what the boards and the host run.
pub type MaxController = Controller<MAX_STATES, MAX_RULES>;

pub use mrsfd_protocol::ParamError;
pub(crate) use mrsfd_protocol::{check_non_negative, check_positive};
