//! `controller_core::Controller` as the control task's [`StepController`]: each period's ADC/keyphasor
//! measurement becomes a `SensorFrame` (an ADC fault or a stale keyphasor becomes non-finite / zero values, which
//! the supervisor turns into the safe current), the actuator frame's command drives the coil, and every tenth
//! actuator frame goes out as telemetry (about 45 bytes per millisecond, half of the 921600 baud link).
//! Configuration frames received on the serial link are applied between periods.

use controller_core::fuzzy::TsModel;
use controller_core::generated::rotor_default::{DEFAULT_MODEL, STATES};
use controller_core::generated::ts_default::{DEFAULT_TS, RULES};
use controller_core::model::ReducedModel;
use controller_core::protocol::{encode_actuator, SensorFrame};
use controller_core::supervisor::{usable_probe_range_m, SupervisorConfig};
use controller_core::{Controller, ControllerConfig};
use mrsfd_drivers::ad7606::Ad7606Config;
use mrsfd_drivers::control::{Command, Measurement, StepController};

/// Telemetry decimation: one actuator frame out of this many is sent.
const TELEMETRY_EVERY: u32 = 10;

pub struct FirmwareController {
    ctl: Controller<STATES, RULES>,
    period_us: u64,
}

impl FirmwareController {
    pub fn new(control_hz: u32) -> Result<Self, ()> {
        let model = ReducedModel::from_data(&DEFAULT_MODEL).map_err(|_| ())?;
        let ts = TsModel::from_data(&DEFAULT_TS).map_err(|_| ())?;
        let ctl = Controller::new(model, ts, controller_config(&Ad7606Config::default())).map_err(|_| ())?;
        Ok(FirmwareController { ctl, period_us: 1_000_000 / control_hz.max(1) as u64 })
    }
}

/// The controller's configuration behind the board's ADC: the supervisor's probe range is what this converter
/// and these probes can represent (the most sensitive channel saturates first).
fn controller_config(adc: &Ad7606Config) -> ControllerConfig {
    let abs = |v: f32| if v < 0.0 { -v } else { v };
    let sens = adc.probes.iter().map(|p| abs(p.sensitivity_v_per_m)).fold(0.0, f32::max);
    let d = ControllerConfig::default();
    let probe_range_m = usable_probe_range_m(adc.probe_range_m, adc.range.full_scale_v(), sens);
    ControllerConfig { supervisor: SupervisorConfig { probe_range_m, ..d.supervisor }, ..d }
}

impl StepController for FirmwareController {
    fn step(&mut self, m: &Measurement, tx: &mut [u8]) -> (Command, usize) {
        let nan = f32::NAN;
        let frame = SensorFrame {
            seq: m.seq,
            time_us: m.seq as u64 * self.period_us,
            probes_m: if m.sample_ok { m.probes_m } else { [nan; 4] },
            coil_current_a: if m.sample_ok { m.coil_current_a } else { nan },
            speed_rad_s: m.shaft.speed_rad_s,
            keyphasor_phase_rad: m.shaft.angle_rad,
        };
        let a = self.ctl.step(&frame);
        let n = if m.seq % TELEMETRY_EVERY == 0 { encode_actuator(&a, tx).unwrap_or(0) } else { 0 };
        (Command { current_a: a.current_cmd_a, enable: true }, n)
    }

    fn receive(&mut self, bytes: &[u8]) {
        for &b in bytes {
            // The answer to a config frame (the configuration in force) is not sent back here: the next
            // telemetry frame shows the law in force and any CONFIG fault.
            let _ = self.ctl.push_byte(b);
        }
    }
}
