//! What configures a controller besides its model data: damper geometry, actuator map, law and gains, supervisor
//! limits and the design's speed schedule. Its own module because the design blob carries it and the controller
//! runs it: both import it, neither the other.

use crate::actuator::ViscosityMap;
use crate::damper::SfdGeometry;
use crate::law::{LawGains, LawKind, SpeedSchedule};
use crate::supervisor::SupervisorConfig;
use crate::ParamError;

/// Everything configurable about the controller besides the model data.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ControllerConfig {
    pub geom: SfdGeometry,
    pub map: ViscosityMap,
    pub law: LawKind,
    pub gains: LawGains,
    /// `supervisor.i_max_a` is overwritten with `map.i_max_a`.
    pub supervisor: SupervisorConfig,
    /// The design's current schedule over speed (the `schedule` laws; empty: those laws are refused).
    pub schedule: SpeedSchedule,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        ControllerConfig {
            geom: SfdGeometry::PAPER,
            map: ViscosityMap::default(),
            law: LawKind::default(),
            gains: LawGains::default(),
            supervisor: SupervisorConfig::default(),
            schedule: crate::generated::schedule_default::SCHEDULE,
        }
    }
}

impl ControllerConfig {
    /// Checks every part; names the first bad field.
    #[inline(never)]
    #[cold]
    pub fn validate(&self) -> Result<(), ParamError> {
        self.geom.validate()?;
        self.map.validate()?;
        self.gains.validate()?;
        if self.gains.passive_current_a > self.map.i_max_a {
            return Err(ParamError { field: "passive_current_a", expected: "<= i_max_a" });
        }
        self.schedule.validate(self.map.i_max_a)?;
        if self.law.needs_schedule() && self.schedule.is_empty() {
            return Err(ParamError { field: "law", expected: "a design with a speed schedule for the schedule laws" });
        }
        SupervisorConfig { i_max_a: self.map.i_max_a, ..self.supervisor }.validate()
    }
}
