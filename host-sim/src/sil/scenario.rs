//! What a set of SIL cases shares: the plant and nominal rigs, the speed profile, the loop settings, the gains and
//! the controller's design. Its own module so that the transports (`link`) and the cases (`cases`, which runs them)
//! both use it without importing each other both ways; the methods that run cases live in `cases`.

use std::sync::Arc;

use controller_core::law::LawGains;
use reduced_model::design::Design;
use rotor::integrate::SpeedProfile;
use rotor::spec::RotorSpec;

use super::run::LoopSettings;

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
