//! `controller_core::Controller` as the control task's [`StepController`], for any board: each period's ADC and
//! keyphasor measurement becomes a `SensorFrame` (an ADC fault becomes non-finite values, which the supervisor
//! turns into the safe current at once), the actuator frame's command drives the coil, and every tenth actuator
//! frame goes out as telemetry. Configuration frames received on the serial link are applied between periods.
//!
//! Time base: the frame's `time_us` is the control task's 64-bit microsecond clock ([`Measurement::time_us`]),
//! not `seq x period`, so it never wraps; `seq` is the wrapping period counter, which the supervisor compares
//! wrapping. Each period is handed over through [`Controller::step_period`]: a frame the supervisor finds stale
//! makes the period a tick, so however the counters go wrong the watchdog ends in the safe current.

use crate::ad7606::Ad7606Config;
use crate::control::{Command, Measurement, StepController};
use controller_core::protocol::{encode_actuator, encode_design_reply, DesignReply, SensorFrame};
use controller_core::supervisor::{usable_probe_range_m, SupervisorConfig};
use controller_core::{Controller, ControllerConfig, Reply};

/// Telemetry decimation: one actuator frame out of this many is sent (about 45 bytes per millisecond at 10 kHz,
/// half of a 921 600 baud link).
pub const TELEMETRY_EVERY: u32 = 10;

/// The controller behind a board's control task.
pub struct CoreController<const N: usize, const R: usize> {
    pub ctl: Controller<N, R>,
    /// The answer to the last design frame, sent in the next period's telemetry slot.
    pending: Option<DesignReply>,
}

impl<const N: usize, const R: usize> CoreController<N, R> {
    pub fn new(ctl: Controller<N, R>) -> Self {
        CoreController { ctl, pending: None }
    }
}

/// The controller's configuration behind the board's ADC: the supervisor's probe range is what this converter
/// and these probes can represent (the most sensitive channel saturates first).
pub fn controller_config(adc: &Ad7606Config, base: ControllerConfig) -> ControllerConfig {
    let abs = |v: f32| if v < 0.0 { -v } else { v };
    let sens = adc.probes.iter().map(|p| abs(p.sensitivity_v_per_m)).fold(0.0, f32::max);
    let probe_range_m = usable_probe_range_m(adc.probe_range_m, adc.range.full_scale_v(), sens);
    ControllerConfig { supervisor: SupervisorConfig { probe_range_m, ..base.supervisor }, ..base }
}

/// The sensor frame of one period's measurement.
pub fn sensor_frame(m: &Measurement) -> SensorFrame {
    let nan = f32::NAN;
    SensorFrame {
        seq: m.seq,
        time_us: m.time_us,
        probes_m: if m.sample_ok { m.probes_m } else { [nan; 4] },
        coil_current_a: if m.sample_ok { m.coil_current_a } else { nan },
        speed_rad_s: m.shaft.speed_rad_s,
        keyphasor_phase_rad: m.shaft.angle_rad,
    }
}

impl<const N: usize, const R: usize> StepController for CoreController<N, R> {
    fn step(&mut self, m: &Measurement, tx: &mut [u8]) -> (Command, usize) {
        let a = self.ctl.step_period(&sensor_frame(m));
        let n = if let Some(reply) = self.pending.take() {
            // a design upload waits for each answer, so it goes out first, in place of this period's telemetry
            encode_design_reply(&reply, tx).unwrap_or(0)
        } else if m.seq % TELEMETRY_EVERY == 0 {
            encode_actuator(&a, tx).unwrap_or(0)
        } else {
            0
        };
        (Command { current_a: a.current_cmd_a, enable: true }, n)
    }

    fn receive(&mut self, bytes: &[u8]) {
        for &b in bytes {
            // The answer to a config frame (the configuration in force) is not sent back: the next telemetry
            // frame shows the law in force and any CONFIG fault. A design frame's answer is (the uploader paces on it).
            if let Some(Ok(Reply::Design(reply))) = self.ctl.push_byte(b) {
                self.pending = Some(reply);
            }
        }
    }
}
