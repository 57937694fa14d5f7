//! The frame link to `controller-core`: the in-process transport and the commander that speaks frames.
//!
//! (Filled in with the controller pipeline; until it exists, the core laws report that they are unavailable.)

use super::cases::Scenario;
use super::run::Commander;
use super::SilError;
use crate::integrate::Plant;
use controller_core::fuzzy::TsModel;
use controller_core::law::LawKind;

/// Number of TS rules of the generated default model.
pub const TS_RULES: usize = 4;

/// The generated default Takagi-Sugeno damper model.
pub fn default_ts() -> Result<TsModel<TS_RULES>, SilError> {
    Err(SilError::Transport("the default TS model is not generated yet".into()))
}

/// A commander running `kind` in the controller behind the in-process transport.
pub fn core_commander(_scn: &Scenario, kind: LawKind) -> Result<Box<dyn Commander<Plant>>, SilError> {
    Err(SilError::Transport(format!("the controller pipeline for {kind:?} is not available yet")))
}
