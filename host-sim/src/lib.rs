//! Software-in-the-loop for the MRSFD project: the full FE rotor of the `rotor` crate driven by `controller-core`
//! through the same frames the firmware sees, with sensor and actuator models, fault campaigns and the CLI.

pub mod faults;
pub mod sil;
