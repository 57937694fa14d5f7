//! `controller_core::Controller` as the control task's [`StepController`], for any board: each period's ADC and
//! keyphasor measurement becomes a `SensorFrame` (an ADC fault becomes non-finite values, which the supervisor
//! turns into the safe current at once), the actuator frame's command drives the coil, and the serial link
//! ([`crate::link`]: config, design and status frames in, answers and every tenth actuator frame out) is served
//! between periods.
//!
//! Time base: the frame's `time_us` is the control task's 64-bit microsecond clock ([`Measurement::time_us`]),
//! not `seq x period`, so it never wraps; `seq` is the wrapping period counter, which the supervisor compares
//! wrapping. Each period is handed over through [`Controller::step_period`]: a frame the supervisor finds stale
//! makes the period a tick, so however the counters go wrong the watchdog ends in the safe current.

use crate::ad7606::Ad7606Config;
use crate::board::SampleError;
use crate::control::{Command, Measurement, StepController, TaskStats};
pub use crate::link::TELEMETRY_EVERY;
use crate::link::{BoardCounters, Link};
use controller_core::design::DesignError;
use controller_core::protocol::{Frame, FrameError, SensorFrame};
use controller_core::supervisor::{usable_probe_range_m, SupervisorConfig};
use controller_core::{ControllerConfig, MaxController, Reply};

/// The controller behind every board's control task, sized for the largest design the core accepts: the
/// built-in one runs at start-up, any other arrives by upload.
pub struct FirmwareController {
    pub ctl: MaxController,
    /// The host link: its answers go out in the next period's telemetry slot.
    pub link: Link,
    /// The last step's outgoing frame was its telemetry (the actuator frame of its answer).
    tx_is_report: bool,
}

impl FirmwareController {
    pub fn new(ctl: MaxController) -> Self {
        FirmwareController { ctl, link: Link::new(), tx_is_report: false }
    }

    /// The built-in design's controller with `cfg` (a real board: [`controller_config`] of its ADC).
    #[inline(never)]
    pub fn builtin(cfg: ControllerConfig) -> Result<Self, DesignError> {
        Ok(FirmwareController::new(MaxController::builtin(cfg)?))
    }

    /// Answers a frame of the measurement stream other than its sensor frame ([`Controller::answer`]: config,
    /// design, status) into `out`, a status reply with the board's counters; returns the answer's length, or
    /// `None` for a refused frame. The processor-in-the-loop board's UART0 path.
    ///
    /// [`Controller::answer`]: controller_core::Controller::answer
    #[inline(never)]
    pub fn answer(
        &mut self,
        decoded: Result<Frame, FrameError>,
        board: BoardCounters,
        out: &mut [u8],
    ) -> Option<usize> {
        let mut reply = self.ctl.answer(decoded).ok()?;
        if let Reply::Status(st) = &mut reply {
            st.counters = self.link.counters(board);
        }
        Some(MaxController::encode_reply(&reply, out).unwrap_or(0))
    }
}

/// The controller's configuration behind the board's ADC: the supervisor's probe range is what this converter
/// and these probes can represent (the most sensitive channel saturates first).
#[inline(always)]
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
        probes_m: if m.sample.is_ok() { m.probes_m } else { [nan; 4] },
        coil_current_a: if m.sample.is_ok() { m.coil_current_a } else { nan },
        speed_rad_s: m.shaft.speed_rad_s,
        keyphasor_phase_rad: m.shaft.angle_rad,
    }
}

// The period's path (`step`) is `#[inline]`: compiled in the board's crate, with the controller's generic step
// instantiated there, at the firmware's speed setting. Everything else here (start-up, the link's frames: upload,
// config, status) is compiled in this crate, which the firmware builds for size (firmware/Cargo.toml).
impl StepController for FirmwareController {
    #[inline]
    fn step(&mut self, m: &Measurement, stats: &TaskStats, tx: &mut [u8]) -> (Command, usize) {
        let a = match m.sample {
            Err(SampleError::Missing) => self.ctl.tick(),
            _ => self.ctl.step_period(&sensor_frame(m)),
        };
        let board = BoardCounters { periods: stats.steps, overruns: stats.overruns, tx_dropped: stats.tx_dropped };
        // a waiting answer takes the slot; otherwise any frame is the period's actuator frame
        let telemetry = !self.link.has_reply();
        let n = self.link.outgoing(&a, m.seq, board, tx);
        self.tx_is_report = telemetry && n > 0;
        (Command { current_a: a.current_cmd_a, enable: true, report: a }, n)
    }

    #[inline]
    fn tx_is_report(&self) -> bool {
        self.tx_is_report
    }

    #[inline(never)]
    fn receive(&mut self, bytes: &[u8]) {
        self.link.receive(&mut self.ctl, bytes);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::keyphasor::ShaftState;
    use controller_core::design::{self, DesignConfig, DesignParts, ProbeChain, DESIGN_MAX};
    use controller_core::generated::{design_default, BUILTIN_MODEL_BLOB, BUILTIN_TS_BLOB};
    use controller_core::protocol::{decode_design_reply, encode_design, UploadStatus, FRAME_MAX};
    use controller_core::MaxController;

    fn measurement(seq: u32) -> Measurement {
        Measurement {
            seq,
            time_us: 100 * u64::from(seq),
            probes_m: [5e-5, -2e-5, 1e-5, 3e-5],
            coil_current_a: 1.0,
            sample: Ok(()),
            shaft: ShaftState { speed_rad_s: 104.7, angle_rad: 0.0, valid: true },
        }
    }

    /// A period without a measurement (in PIL, a frame that did not decode) is the controller's tick, and a
    /// measured one its `step_period` on exactly the measured values: the same answers as a bare controller.
    #[test]
    fn a_missing_sample_is_the_tick_and_a_sample_is_the_period_frame() {
        let mut c = FirmwareController::new(MaxController::builtin(ControllerConfig::default()).unwrap());
        let mut bare = MaxController::builtin(ControllerConfig::default()).unwrap();
        let mut tx = [0u8; FRAME_MAX];
        let bytes = |a: &controller_core::protocol::ActuatorFrame| {
            let mut b = [0u8; FRAME_MAX];
            let n = controller_core::protocol::encode_actuator(a, &mut b).unwrap();
            b[..n].to_vec()
        };
        for seq in 0..50 {
            let mut m = measurement(seq);
            if seq % 7 == 3 {
                m.sample = Err(SampleError::Missing);
            }
            let (cmd, _) = c.step(&m, &TaskStats::default(), &mut tx);
            let want = if m.sample.is_ok() { bare.step_period(&sensor_frame(&m)) } else { bare.tick() };
            assert_eq!(bytes(&cmd.report), bytes(&want), "period {seq}");
            assert_eq!(cmd.current_a.to_bits(), want.current_cmd_a.to_bits());
        }
    }

    /// The board wiring answers every design frame in the next period's telemetry slot, so a host uploads a design
    /// over the serial link frame by frame; at the commit the board runs the new design.
    #[test]
    fn a_design_uploads_over_the_serial_link_and_each_frame_is_answered() {
        let mut c = FirmwareController::new(MaxController::builtin(ControllerConfig::default()).unwrap());
        let new_fp = [0x5a; 16];
        let parts = DesignParts {
            fingerprint: new_fp,
            config: DesignConfig {
                controller: ControllerConfig::default(),
                probes: ProbeChain { probe_sensitivity_v_per_m: 7870.0, current_sense_v_per_a: 4.0 },
            },
            model_blob: BUILTIN_MODEL_BLOB,
            ts_blob: BUILTIN_TS_BLOB,
        };
        let mut blob = [0u8; DESIGN_MAX];
        let n = design::encode(&parts, &mut blob).unwrap();
        let (mut tx, mut frame) = ([0u8; FRAME_MAX], [0u8; FRAME_MAX]);
        let mut seq = 0;
        let mut replies = 0;
        for f in controller_core::upload::frames(&blob[..n], new_fp, 0) {
            let len = encode_design(&f, &mut frame).unwrap();
            c.receive(&frame[..len]);
            let (cmd, out) = c.step(&measurement(seq), &TaskStats::default(), &mut tx);
            seq += 1;
            let r = decode_design_reply(&tx[..out]).expect("the period's slot carries the design reply");
            assert_eq!((r.ack_seq, r.status), (f.seq, UploadStatus::Ok), "{:?}", f.op);
            assert!(cmd.current_a.is_finite());
            replies += 1;
        }
        assert!(replies > 100, "a design is many frames ({replies})");
        assert_eq!(c.ctl.fingerprint(), new_fp);
        assert_ne!(new_fp, design_default::FINGERPRINT);
        // with nothing pending the slot is telemetry again (every TELEMETRY_EVERY periods)
        let at = (seq / TELEMETRY_EVERY + 1) * TELEMETRY_EVERY;
        let (_, out) = c.step(&measurement(at), &TaskStats::default(), &mut tx);
        assert!(controller_core::protocol::decode_actuator(&tx[..out]).is_ok());
    }
}
