//! The built-in design, generated from the built-in rig (do not edit the generated files by hand).
//!
//! `rotor_default.rs` (`STATES`, `DEFAULT_MODEL: ReducedModelData<STATES>`), `ts_default.rs` (`RULES`,
//! `DEFAULT_TS: TsModelData<RULES>`), `schedule_default.rs` (`SCHEDULE`, the speed schedule for the orbit
//! limit) and `design_default.rs` (the fingerprint and summary of the design) are all
//! written by `cargo xtask regen`; the staleness tests of reduced-model and ident compare them with a fresh design.
pub mod design_default;
pub mod rotor_default;
pub mod schedule_default;
pub mod ts_default;

/// This directory on the machine that built the crate (for the generator and the staleness tests).
pub const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/src/generated");

/// The built-in reduced model as the blob written beside `rotor_default.rs` (what the boards load at start-up,
/// through the same loader as an uploaded design).
pub const BUILTIN_MODEL_BLOB: &[u8] = include_bytes!("rotor_default.postcard");
/// The built-in TS model as the blob written beside `ts_default.rs`.
pub const BUILTIN_TS_BLOB: &[u8] = include_bytes!("ts_default.postcard");

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fuzzy::TsModel;
    use crate::model::ReducedModel;

    #[test]
    fn the_committed_blobs_hold_the_committed_data() {
        let from_blob = ReducedModel::<{ rotor_default::STATES }>::from_blob(BUILTIN_MODEL_BLOB).unwrap();
        assert_eq!(from_blob, ReducedModel::from_data(&rotor_default::DEFAULT_MODEL).unwrap());
        let ts = TsModel::<{ ts_default::RULES }>::from_blob(BUILTIN_TS_BLOB).unwrap();
        assert_eq!(ts, TsModel::from_data(&ts_default::DEFAULT_TS).unwrap());
    }
}
