//! The board's controller: the generated default design behind the board-independent wiring of
//! `mrsfd_drivers::app` (time base, per-period hand-over, telemetry), with the supervisor's probe range taken from
//! this board's ADC configuration.

use controller_core::fuzzy::TsModel;
use controller_core::generated::rotor_default::{DEFAULT_MODEL, STATES};
use controller_core::generated::ts_default::{DEFAULT_TS, RULES};
use controller_core::model::ReducedModel;
use controller_core::{Controller, ControllerConfig};
use mrsfd_drivers::ad7606::Ad7606Config;
use mrsfd_drivers::app::{controller_config, CoreController};

pub type FirmwareController = CoreController<STATES, RULES>;

/// The default design's controller behind the default ADC configuration.
pub fn firmware_controller() -> Result<FirmwareController, ()> {
    let model = ReducedModel::from_data(&DEFAULT_MODEL).map_err(|_| ())?;
    let ts = TsModel::from_data(&DEFAULT_TS).map_err(|_| ())?;
    let cfg = controller_config(&Ad7606Config::default(), ControllerConfig::default());
    Ok(CoreController::new(Controller::new(model, ts, cfg).map_err(|_| ())?))
}
