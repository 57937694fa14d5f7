//! The board's controller: the generated default design behind the board-independent wiring of
//! `mrsfd_drivers::app` (time base, per-period hand-over, telemetry), with the supervisor's probe range taken from
//! this board's ADC configuration.

use controller_core::{ControllerConfig, MaxController, MAX_RULES, MAX_STATES};
use mrsfd_drivers::ad7606::Ad7606Config;
use mrsfd_drivers::app::{controller_config, CoreController};

/// Sized for the largest design the core accepts: the built-in one runs at start-up, any other arrives by upload.
pub type FirmwareController = CoreController<MAX_STATES, MAX_RULES>;

/// The built-in design's controller behind the default ADC configuration.
pub fn firmware_controller() -> Result<FirmwareController, ()> {
    let cfg = controller_config(&Ad7606Config::default(), ControllerConfig::default());
    Ok(CoreController::new(MaxController::builtin(cfg).map_err(|_| ())?))
}
