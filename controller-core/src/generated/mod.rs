//! The built-in design, generated from the built-in rig (do not edit the generated files by hand).
//!
//! `rotor_default.rs` (`STATES`, `DEFAULT_MODEL: ReducedModelData<STATES>`), `ts_default.rs` (`RULES`,
//! `DEFAULT_TS: TsModelData<RULES>`) and `design_default.rs` (the fingerprint and summary of the design) are all
//! written by `cargo xtask regen`; the staleness tests of reduced-model and ident compare them with a fresh design.
pub mod design_default;
pub mod rotor_default;
pub mod ts_default;

/// This directory on the machine that built the crate (for the generator and the staleness tests).
pub const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/src/generated");
