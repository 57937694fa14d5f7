//! The rotor as the rig file describes it, and everything computed from it without a controller.
//!
//! Rig spec (TOML) -> FE assembly (banded M, K, C, G) -> nonlinear forces (cubic foundation, unbalance, pi-film
//! MRSFD) -> implicit time integration and linear analyses (modal, Campbell, unbalance response). The full plant of
//! the software-in-the-loop (`host-sim`) and the design step (`reduced-model`) both start here.

pub mod analysis;
pub mod band;
pub mod band_lu;
pub mod bounds;
pub mod drawing;
pub mod fe;
pub mod forces;
pub mod integrate;
pub mod rig;
pub mod sfd;
pub mod spec;
pub mod transmitted;
