//! Full finite-element rotor plant for the MRSFD project.
//!
//! Rotor spec -> FE assembly (banded M, K, C, G) -> nonlinear forces (cubic foundation, unbalance, pi-film MRSFD)
//! -> implicit time integration and linear analyses. Software-in-the-loop runs drive `controller-core` through frames.

pub mod analysis;
pub mod band;
pub mod band_lu;
pub mod faults;
pub mod fe;
pub mod forces;
pub mod integrate;
pub mod plot;
pub mod sfd;
pub mod sil;
pub mod spec;
pub mod transmitted;
