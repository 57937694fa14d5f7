//! The frame link to `controller-core`: the in-process transport around the unmodified [`Controller`], and the
//! commander that speaks frames to any [`Transport`].
//!
//! Per period the [`LinkCommander`] encodes a `SensorFrame` from the digitised measurements, optionally damages it
//! ([`LinkFaults`]), hands the bytes to the transport and decodes the `ActuatorFrame` that comes back. The in-process
//! transport feeds the bytes to `Controller::handle_bytes`; when no good sensor frame arrived in the period it runs
//! `Controller::tick`, as the firmware's control interrupt does, so the controller's watchdog and prediction-only
//! path are exercised exactly as on the MCU.
//!
//! Counters: `sent` sensor frames; `received` actuator frames the host decoded (and applied: the command of a tick
//! reply drives the coil too, as it would on the board); `rejected` frames refused by either end: a sensor frame the
//! controller did not accept (its reply does not echo our `seq`) or a reply the host could not decode.

use super::run::{Commander, Measurement, SilPlant};
use super::scenario::Scenario;
use super::stats::FrameCounters;
use super::transport::{LinkFaults, Transport};
use super::SilError;
use controller_core::design::Fingerprint;
use controller_core::fuzzy::TsModel;
use controller_core::law::LawKind;
use controller_core::protocol::{
    decode_actuator, decode_config, decode_design, decode_design_reply, encode_config, encode_design, encode_sensor,
    ActuatorFrame, ConfigFrame, ConfigOp, DesignOp, SensorFrame, UploadStatus, FRAME_MAX,
};
use controller_core::supervisor::{Faults, SupervisorConfig};
use controller_core::{Controller, ControllerConfig, Reply};
use controller_core::{MAX_RULES, MAX_STATES};
use rotor::integrate::Plant;

/// The controller type of the SIL: the core at its capacity, as on the boards (any design up to
/// `MAX_STATES` / `MAX_RULES` runs without recompiling).
pub type DefaultController = controller_core::MaxController;

/// The Takagi-Sugeno damper model of the scenario's design.
pub fn design_ts(scn: &Scenario) -> Result<TsModel<MAX_RULES>, SilError> {
    TsModel::from_blob(&scn.design.ts_blob)
        .map_err(|e| SilError::Plant(format!("design {}: TS model: {e}", scn.design.fingerprint)))
}

/// The design blob the scenario's controller runs (in SIL, and uploaded in PIL): the design's model and TS model,
/// its damper geometry, actuator map and speed schedule, the scenario's gains and supervisor limits, the passive law (the law is
/// selected through a config frame over the link), and the rig's probe chain. Refused when the design is not the
/// nominal rig's or its period is not the loop's.
pub fn design_blob(scn: &Scenario) -> Result<(Vec<u8>, Fingerprint), SilError> {
    let d = &scn.design;
    if !d.is_for(&scn.nominal_spec) {
        let fp =
            reduced_model::design::fingerprint(&scn.nominal_spec, &reduced_model::design::DesignSettings::default());
        return Err(SilError::invalid(
            "design",
            d.fingerprint,
            &format!("the design of the rig being run, fingerprint {fp}"),
        ));
    }
    let cfg = ControllerConfig {
        geom: d.config.geom,
        map: d.config.map,
        law: LawKind::Passive,
        gains: scn.gains,
        supervisor: supervisor_config(scn),
        schedule: d.config.schedule,
    };
    let blob = d.blob_with(cfg, &scn.settings.sensors).map_err(|e| SilError::Plant(e.to_string()))?;
    let model = controller_core::design::DecodedDesign::<MAX_STATES, MAX_RULES>::from_blob(&blob)
        .map_err(|e| SilError::invalid("design", format!("{} ({e})", d.fingerprint), "a design this build runs"))?;
    check_design_period(scn.settings.control_period_s, f64::from(model.model.period_s))?;
    Ok((blob, d.fingerprint.0))
}

/// A controller on the scenario's design blob ([`design_blob`]).
pub fn default_controller(scn: &Scenario) -> Result<DefaultController, SilError> {
    let (blob, _) = design_blob(scn)?;
    DefaultController::from_design_blob(&blob).map_err(|e| SilError::invalid("controller", e, "a valid configuration"))
}

/// Uploads a design blob to the controller behind `transport` (`Hold`, `Begin`, chunks, `Commit`) and checks every
/// answer; returns the fingerprint the controller reports at the end. A refusal names its reason and the step.
pub fn upload_design<T: Transport>(transport: &mut T, blob: &[u8], fp: Fingerprint) -> Result<Fingerprint, SilError> {
    let mut buf = [0u8; FRAME_MAX];
    let mut reply = Vec::new();
    let mut active = None;
    for f in controller_core::upload::frames(blob, fp, 0) {
        let n = encode_design(&f, &mut buf).map_err(|e| SilError::Transport(format!("design frame: {e:?}")))?;
        reply.clear();
        transport.exchange(&buf[..n], &mut reply)?;
        let r = reply.split_inclusive(|&b| b == 0).find_map(|b| decode_design_reply(b).ok()).ok_or_else(|| {
            SilError::Transport(format!("{} did not answer design frame {} ({:?})", transport.name(), f.seq, f.op))
        })?;
        if r.status != UploadStatus::Ok {
            return Err(SilError::Transport(format!(
                "{} refused the design upload at frame {} ({}): {:?}",
                transport.name(),
                f.seq,
                op_name(&f.op),
                r.status
            )));
        }
        active = Some(r.active);
    }
    active.ok_or_else(|| SilError::Transport("empty design upload".into()))
}

fn op_name(op: &DesignOp) -> String {
    match op {
        DesignOp::Chunk { index, .. } => format!("chunk {index}"),
        other => format!("{other:?}").split_whitespace().next().unwrap_or_default().to_string(),
    }
}

/// Refuses a loop period other than the design's: its observer is discretised for that period and the
/// supervisor bounds the frames' time advance by it, so at another period every frame would be refused (or,
/// within the bound, run on the wrong model).
pub fn check_design_period(period_s: f64, design_s: f64) -> Result<(), SilError> {
    if (period_s - design_s).abs() > 1e-3 * design_s {
        return Err(SilError::invalid(
            "--period-us (control_period_s)",
            format!("{:.1} us", period_s * 1e6),
            &format!(
                "the design's period, {:.1} us (design the rig for this period: set controller.period_us)",
                design_s * 1e6
            ),
        ));
    }
    Ok(())
}

/// The supervisor limits that fit the scenario's measurement chain, actuator and speed profile (the defaults where
/// they already do).
pub fn supervisor_config(scn: &Scenario) -> SupervisorConfig {
    let d = scn.design.config.supervisor;
    let sens = &scn.settings.sensors;
    // 8 sigma of the second difference of white measurement error (sqrt(6) sigma), never below the default
    let jump_m = (8.0 * 6f64.sqrt() * sens.probe_error_rms_m()) as f32;
    // twice the profile's steepest ramp, never below the default
    let accel = scn.profile.points().windows(2).fold(0.0f64, |m, w| {
        let dt = w[1].0 - w[0].0;
        if dt > 0.0 {
            m.max(((w[1].1 - w[0].1) / dt).abs())
        } else {
            m
        }
    });
    // the window must cover three coil time constants; a slower coil gets the check off rather than false trips
    let period_s = scn.settings.control_period_s;
    let window_ok = 3.0 * scn.settings.actuator.coil_lag_s <= f64::from(d.current_window_periods) * period_s;
    SupervisorConfig {
        probe_range_m: sens.supervisor_probe_range_m() as f32,
        probe_jump_max_m: d.probe_jump_max_m.max(jump_m),
        speed_rate_max_rad_s2: d.speed_rate_max_rad_s2.max(2.0 * accel as f32),
        current_window_periods: if window_ok { d.current_window_periods } else { 0 },
        safe_current_a: scn.settings.actuator.safe_current_a as f32,
        // the rig's own safe current is the build's floor: config frames may not go below it
        safe_current_min_a: d.safe_current_min_a.min(scn.settings.actuator.safe_current_a as f32),
        ..d
    }
}

/// The controller in this process, reached through its byte interface only.
pub struct InProcess<const N: usize, const R: usize> {
    pub controller: Controller<N, R>,
    out: [u8; FRAME_MAX],
}

impl<const N: usize, const R: usize> InProcess<N, R> {
    pub fn new(controller: Controller<N, R>) -> Self {
        InProcess { controller, out: [0; FRAME_MAX] }
    }
}

impl<const N: usize, const R: usize> Transport for InProcess<N, R> {
    fn exchange(&mut self, request: &[u8], reply: &mut Vec<u8>) -> Result<(), SilError> {
        let mut answered_sensor = false;
        for frame in request.split_inclusive(|&b| b == 0) {
            let r = match self.controller.handle_bytes(frame) {
                Ok(r) => r,
                // Refused bytes are the controller's business (it flags DECODE); the period still ends below.
                Err(_) => continue,
            };
            // A frame refused only as stale is answered but is not this period's frame: the tick still runs.
            answered_sensor |= matches!(r, Reply::Actuator(a) if !a.faults.contains(Faults::STALE));
            let n = Controller::<N, R>::encode_reply(&r, &mut self.out)
                .map_err(|e| SilError::Transport(format!("encoding the reply: {e:?}")))?;
            reply.extend_from_slice(&self.out[..n]);
        }
        if !answered_sensor && !is_link_only(request) {
            // No good sensor frame this period (lost, damaged, stale, or a silent link: an empty request): the
            // firmware's periodic tick answers instead, so the watchdog runs in SIL as on the MCU.
            let a = self.controller.tick();
            let n = Controller::<N, R>::encode_reply(&Reply::Actuator(a), &mut self.out)
                .map_err(|e| SilError::Transport(format!("encoding the reply: {e:?}")))?;
            reply.extend_from_slice(&self.out[..n]);
        }
        Ok(())
    }

    fn name(&self) -> &str {
        "in-process"
    }
}

/// A request that decodes as config or design frames only is a link exchange, not a control period. An empty
/// request is a control period in which nothing arrived.
fn is_link_only(request: &[u8]) -> bool {
    !request.is_empty()
        && request.split_inclusive(|&b| b == 0).all(|f| decode_config(f).is_ok() || decode_design(f).is_ok())
}

/// Speaks frames to a controller behind any transport.
pub struct LinkCommander<T: Transport> {
    pub transport: T,
    pub faults: LinkFaults,
    counters: FrameCounters,
    replies_seen: u64,
    tx: Vec<u8>,
    rx: Vec<u8>,
    /// One reply frame, copied out of `rx` for the fault injection to damage: reused, not allocated per period.
    reply_frame: Vec<u8>,
    /// The last actuator frame applied.
    pub last_reply: Option<ActuatorFrame>,
    /// Added (wrapping) to every sensor frame's `seq` and `time_us`: a sender whose counters started elsewhere
    /// (e.g. just below their wrap points). Zero by default.
    pub seq_offset: u32,
    pub time_offset_us: u64,
}

impl<T: Transport> LinkCommander<T> {
    /// Select `law` in the controller with a config frame over the link and check the answer.
    pub fn connect(mut transport: T, law: LawKind, scn: &Scenario, faults: LinkFaults) -> Result<Self, SilError> {
        let bytes = config_frame_bytes(scn, law)?;
        let mut reply = Vec::new();
        transport.exchange(&bytes, &mut reply)?;
        let answer = reply
            .split_inclusive(|&b| b == 0)
            .find_map(|f| decode_config(f).ok())
            .ok_or_else(|| SilError::Transport(format!("{} did not answer the config frame", transport.name())))?;
        if answer.law != law {
            return Err(SilError::Transport(format!("controller refused law {law:?} (runs {:?})", answer.law)));
        }
        Ok(LinkCommander {
            transport,
            faults,
            counters: FrameCounters::default(),
            replies_seen: 0,
            tx: vec![0; FRAME_MAX],
            rx: Vec::with_capacity(4 * FRAME_MAX),
            reply_frame: Vec::with_capacity(FRAME_MAX),
            last_reply: None,
            seq_offset: 0,
            time_offset_us: 0,
        })
    }
}

/// The encoded config frame that selects `law` with the scenario's gains and safe current (the actuator's
/// `safe_current_a`, the one value the coil driver's watchdog and the controller's supervisor both apply).
pub fn config_frame_bytes(scn: &Scenario, law: LawKind) -> Result<Vec<u8>, SilError> {
    let cfg = ConfigFrame {
        seq: 0,
        op: ConfigOp::Apply,
        law,
        gains: scn.gains,
        safe_current_a: scn.settings.actuator.safe_current_a as f32,
        auth: Default::default(),
    };
    let mut buf = [0u8; FRAME_MAX];
    let n = encode_config(&cfg, &mut buf).map_err(|e| SilError::Transport(format!("config frame: {e:?}")))?;
    Ok(buf[..n].to_vec())
}

/// The sensor frame of a measurement (what the board's firmware would assemble).
pub fn sensor_frame(m: &Measurement) -> SensorFrame {
    SensorFrame {
        seq: m.seq,
        time_us: (m.time_s * 1e6).round().max(0.0) as u64,
        probes_m: m.probes_m.map(|p| p as f32),
        coil_current_a: m.coil_current_a as f32,
        speed_rad_s: m.speed_rad_s as f32,
        keyphasor_phase_rad: m.phase_rad as f32,
    }
}

impl<P: SilPlant + ?Sized, T: Transport> Commander<P> for LinkCommander<T> {
    fn status(&self) -> Option<super::run::ControllerStatus> {
        self.last_reply.map(|a| super::run::ControllerStatus {
            mode: a.mode,
            faults: a.faults,
            radius_est_m: f64::from(a.diag.rho_m2.max(0.0)).sqrt(),
        })
    }

    fn command_a(&mut self, m: &Measurement, _: &P) -> Result<Option<f64>, SilError> {
        let plain = sensor_frame(m);
        let frame = SensorFrame {
            seq: plain.seq.wrapping_add(self.seq_offset),
            time_us: plain.time_us.wrapping_add(self.time_offset_us),
            ..plain
        };
        let n = encode_sensor(&frame, &mut self.tx).map_err(|e| SilError::Transport(format!("sensor frame: {e:?}")))?;
        if self.faults.corrupt_requests.contains(&self.counters.sent) {
            LinkFaults::corrupt(&mut self.tx[..n], self.counters.sent);
        }
        self.rx.clear();
        self.transport.exchange(&self.tx[..n], &mut self.rx)?;
        self.counters.sent += 1;
        let mut command = None;
        let mut echoed = false;
        for f in self.rx.split_inclusive(|&b| b == 0) {
            let bytes = &mut self.reply_frame;
            bytes.clear();
            bytes.extend_from_slice(f);
            if self.faults.corrupt_replies.contains(&self.replies_seen) {
                LinkFaults::corrupt(bytes, self.replies_seen);
            }
            self.replies_seen += 1;
            match decode_actuator(bytes) {
                Ok(a) => {
                    self.counters.received += 1;
                    echoed |= a.sensor_seq == frame.seq;
                    command = Some(a.current_cmd_a as f64);
                    self.last_reply = Some(a);
                }
                Err(_) => self.counters.rejected += 1,
            }
        }
        if !echoed && command.is_some() {
            // A reply came, but not to our frame: the controller refused it.
            self.counters.rejected += 1;
        } else if command.is_none() && self.rx.is_empty() {
            // Nothing came back at all: lost in the link.
            self.counters.rejected += 1;
        }
        Ok(command)
    }

    fn frames(&self) -> FrameCounters {
        self.counters
    }
}

/// A commander running `kind` in the default controller behind the in-process transport.
pub fn core_commander(scn: &Scenario, kind: LawKind) -> Result<Box<dyn Commander<Plant>>, SilError> {
    core_commander_with_faults(scn, kind, LinkFaults::none())
}

/// As [`core_commander`], with frames damaged in flight.
pub fn core_commander_with_faults(
    scn: &Scenario,
    kind: LawKind,
    faults: LinkFaults,
) -> Result<Box<dyn Commander<Plant>>, SilError> {
    let transport = InProcess::new(default_controller(scn)?);
    Ok(Box::new(LinkCommander::connect(transport, kind, scn, faults)?))
}

/// The same controller called directly with the decoded frame, no bytes: the reference the link must reproduce.
pub struct DirectCommander<const N: usize, const R: usize> {
    pub controller: Controller<N, R>,
}

impl<P: SilPlant + ?Sized, const N: usize, const R: usize> Commander<P> for DirectCommander<N, R> {
    fn command_a(&mut self, m: &Measurement, _: &P) -> Result<Option<f64>, SilError> {
        Ok(Some(self.controller.step(&sensor_frame(m)).current_cmd_a as f64))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::faults::{scenario, CampaignSettings};

    /// The coil driver's safe current is the one the host configures into the controller: both ends of a dead
    /// link end at the same current.
    #[test]
    fn the_controller_is_configured_with_the_drivers_safe_current() {
        let mut scn = scenario(&CampaignSettings::default()).unwrap();
        scn.settings.actuator.safe_current_a = 0.625;
        let cfg = decode_config(&config_frame_bytes(&scn, LawKind::SlidingMode).unwrap()).unwrap();
        assert_eq!(cfg.safe_current_a, 0.625);
        assert_eq!(cfg.law, LawKind::SlidingMode);
        assert_eq!(supervisor_config(&scn).safe_current_a, 0.625);
    }
}
