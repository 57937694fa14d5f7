//! Model data generated from the rotor specification (do not edit the generated files by hand).
//!
//! `rotor_default.rs` (`STATES`, `DEFAULT_MODEL: ReducedModelData<STATES>`) is written by
//! `cargo run --release -p reduced-model -- export`, and `ts_default.rs` (`RULES`, `DEFAULT_TS: TsModelData<RULES>`)
//! by `cargo run --release -p tools -- ident`. Each generator adds its own `pub mod` line below.
pub mod rotor_default;
pub mod ts_default;
