//! Reduced model of the MRSFD rotor for the controller core.
//!
//! Full FE model (host-sim) at the design speed, with the damper linearised at the field-off viscosity
//! -> pseudo-modal reduction (real undamped planar modes, damping and gyroscopics projected)
//! -> state layout with unbalance disturbance states -> exact ZOH discretisation at the control period
//! -> steady-state Kalman gain -> export as generated Rust for `controller-core` and as a postcard blob,
//! plus a fidelity report against the full model.

pub mod dense;
pub mod fidelity;
pub mod kalman;
pub mod modes;
pub mod reduce;
pub mod rotor;
pub mod zoh;
