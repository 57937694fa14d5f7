//! What a set of SIL cases shares: the plant and nominal rigs, the speed profile, the loop settings, the gains and
//! the controller's design. Its own module so that the transports (`link`) and the cases (`cases`, which runs them)
//! both use it without importing each other both ways; the methods that run cases live in `cases`.

use std::sync::Arc;

use controller_core::law::LawGains;
use reduced_model::design::Design;
use rotor::integrate::SpeedProfile;
use rotor::spec::RotorSpec;

use super::run::LoopSettings;
use super::SilError;

/// Everything a set of cases shares.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The plant (possibly perturbed).
    pub plant_spec: RotorSpec,
    /// What the controller believes (the nominal rotor).
    pub nominal_spec: RotorSpec,
    pub profile: SpeedProfile,
    /// Open-loop settling before the cases start (s).
    pub settle_s: f64,
    pub settings: LoopSettings,
    pub gains: LawGains,
    /// Modes kept in the full-state laws' disc-acceleration rows (`None`: the exact `M^-1`); see
    /// [`super::reference::DiscRows::from_dense`].
    pub full_modes: Option<usize>,
    /// The controller's design: that of `nominal_spec` (checked where the controller is built).
    pub design: Arc<Design>,
}

impl Scenario {
    /// `spec` as plant and as the controller's belief at a constant `rpm`, with the rig's sensors, actuator, period
    /// and gains, its design, every period recorded, and 4 modes in the full-state laws' rows (what `compare` uses).
    pub fn constant_speed(
        spec: RotorSpec,
        rpm: f64,
        duration_s: f64,
        seed: u64,
        settle_s: f64,
    ) -> Result<Self, SilError> {
        let design = super::design_for(&spec)?;
        Self::constant_speed_with(spec, rpm, duration_s, seed, settle_s, design)
    }

    /// As [`Self::constant_speed`], running `design` (already checked to be the rig's, see [`super::design_in`]).
    pub fn constant_speed_with(
        spec: RotorSpec,
        rpm: f64,
        duration_s: f64,
        seed: u64,
        settle_s: f64,
        design: Arc<Design>,
    ) -> Result<Self, SilError> {
        let settings = LoopSettings::new(&spec, duration_s, seed);
        settings.validate()?;
        let profile = SpeedProfile::constant_rpm(rpm).map_err(|e| SilError::Plant(e.to_string()))?;
        Ok(Scenario {
            plant_spec: spec.clone(),
            gains: spec.controller.gains,
            design,
            nominal_spec: spec,
            profile,
            settle_s,
            settings,
            full_modes: Some(4),
        })
    }
}
