//! The whole per-period pipeline, shared by the firmware and the host-side software-in-the-loop:
//!
//! ```text
//! bytes -> decode -> supervisor -> observer -> law -> semi-active clip -> safe-current override -> actuator frame
//! ```
//!
//! Call [`Controller::step`] with each sensor frame (or [`Controller::handle_bytes`] / [`Controller::push_byte`]
//! with what the link received), and [`Controller::tick`] in every period in which no frame arrived (watchdog;
//! the observer then predicts without correction).
//!
//! Observer input: the damper force over the last period is the viscosity of the *measured* coil current (when the
//! frame is accepted; else the last command) times `B_MRSFD` at the previous estimate, minus the linear film
//! damping `c0(mu_f) v_damper` that the model's `a_d` already contains (the reduced-model exporter's convention,
//! see [`crate::model`]; `c0(mu_f) = mu_f pi R l^3 / (2 c^3)` from this controller's geometry and actuator map). The law's clipped command,
//! not its raw demand, is what reaches the plant and the observer, so nothing winds up.

use crate::config::ControllerConfig;
use crate::design::{DecodedDesign, DesignError, Fingerprint, ProbeChain};
use crate::fuzzy::TsModel;
use crate::law::{semi_active_current_a, LawInput, LawSet};
use crate::model::{Estimate, ObserverState, ReducedModel};
use crate::protocol::{
    decode_to_controller, encode_actuator, encode_config, encode_design_reply, encode_status_reply, ActuatorFrame,
    ConfigFrame, ConfigOp, ConfigResult, DesignFrame, DesignReply, Diagnostics, Frame, FrameError, FrameReceiver,
    SensorFrame, StatusQuery, StatusReply, UploadStatus, FIELD_NAME_LEN,
};
use crate::supervisor::{Faults, Mode, Supervisor, SupervisorConfig, Verdict};
use crate::upload::{Step, Upload};
use crate::ParamError;

/// The model's period in whole microseconds (the supervisor's `frame_period_us`).
fn model_period_us(period_s: f32) -> Result<u32, ParamError> {
    let us = period_s * 1e6;
    if us.is_finite() && (1.0..=1e6).contains(&us) {
        Ok((us + 0.5) as u32)
    } else {
        Err(ParamError { field: "period_s", expected: "1 us ..= 1 s" })
    }
}

/// A frame refused for its counters alone (see the supervisor's freshness rule).
fn is_stale(v: &Verdict) -> bool {
    !v.accept && v.faults == Faults::STALE
}

/// What the controller sends back for a received frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reply {
    /// Answer to a sensor frame.
    Actuator(ActuatorFrame),
    /// Answer to a config / hello frame: the configuration now in force.
    Config(ConfigFrame),
    /// Answer to a design frame.
    Design(DesignReply),
    /// Answer to a status query (the board fills in its counters).
    Status(StatusReply),
}

/// The controller: model, observer, laws and supervisor (`N` states, `R` TS rules).
///
/// In declaration order (`repr(C)`): what every period reads and writes first, the model's matrices and the upload
/// buffer (kilobytes, reached through slices) last. The firmware's controller lies in a static at a link-time
/// address, and a field more than 1020 bytes from the nearest base the compiler keeps costs an extra instruction
/// per float access (`vldr`/`vstr` reach no further).
#[derive(Debug, Clone)]
#[repr(C)]
pub struct Controller<const N: usize, const R: usize> {
    seq: u32,
    sensor_seq: u32,
    speed_rad_s: f32,
    last_cmd_a: f32,
    /// `B_MRSFD` at the latest estimate: the damper force per unit viscosity over the coming period.
    b_last: [f32; 2],
    last_input: LawInput,
    obs: ObserverState<N>,
    /// The last actuator frame sent: the answer to a stale frame, which must not advance the model.
    last_reply: Option<ActuatorFrame>,
    sup: Supervisor,
    cfg: ControllerConfig,
    rx: FrameReceiver,
    laws: LawSet<R>,
    probes: Option<ProbeChain>,
    /// `seq` of the last applied config frame (replays and older frames are refused).
    config_seq: Option<u32>,
    /// What became of the last `Apply` frame: result, its `seq`, the refused field.
    last_config: (ConfigResult, u32, &'static str),
    /// With `signed-config`: the pre-shared key once required, and the last accepted frame's timestamp.
    #[cfg(feature = "signed-config")]
    config_key: Option<([u8; mrsfd_protocol::signing::KEY_LEN], Option<u64>)>,
    /// The design in force (all zero: built by [`Self::new`] without one).
    fingerprint: Fingerprint,
    model: ReducedModel<N>,
    upload: Upload,
}

/// The upload status of a design that was complete but could not be switched to.
fn refusal_of(e: &DesignError) -> UploadStatus {
    match e {
        DesignError::Crc => UploadStatus::Crc,
        e if e.is_capacity() => UploadStatus::Capacity,
        _ => UploadStatus::Invalid,
    }
}

/// `cfg` with the supervisor's current limit and frame period set from the actuator map and the model.
fn prepared<const N: usize>(model: &ReducedModel<N>, cfg: ControllerConfig) -> Result<ControllerConfig, ParamError> {
    // The frames come at the period the model was discretised for: it bounds their time stamps' advance.
    let frame_period_us = model_period_us(model.period_s)?;
    let cfg = ControllerConfig {
        supervisor: SupervisorConfig { i_max_a: cfg.map.i_max_a, frame_period_us, ..cfg.supervisor },
        ..cfg
    };
    cfg.validate()?;
    Ok(cfg)
}

impl<const N: usize, const R: usize> Controller<N, R> {
    /// A controller in `Startup` (safe current until `recovery_frames` good frames have arrived).
    pub fn new(model: ReducedModel<N>, ts: TsModel<R>, cfg: ControllerConfig) -> Result<Self, ParamError> {
        let cfg = prepared(&model, cfg)?;
        let sup = Supervisor::new(cfg.supervisor);
        Ok(Controller {
            model,
            obs: ObserverState::default(),
            laws: LawSet::new(&cfg.gains, cfg.map, ts, cfg.schedule),
            cfg,
            last_cmd_a: sup.command_a(0.0),
            sup,
            seq: 0,
            sensor_seq: 0,
            speed_rad_s: 0.0,
            b_last: [0.0; 2],
            last_input: LawInput::default(),
            last_reply: None,
            config_seq: None,
            last_config: (ConfigResult::None, 0, ""),
            #[cfg(feature = "signed-config")]
            config_key: None,
            rx: FrameReceiver::new(),
            fingerprint: [0; crate::protocol::FINGERPRINT_LEN],
            probes: None,
            upload: Upload::default(),
        })
    }

    /// The controller of the built-in design (the generated default model and TS model, fingerprint
    /// [`crate::generated::design_default::FINGERPRINT`]) with the configuration `cfg`.
    #[inline(never)]
    pub fn builtin(cfg: ControllerConfig) -> Result<Self, DesignError> {
        use crate::generated::{design_default, BUILTIN_MODEL_BLOB, BUILTIN_TS_BLOB};
        // from the committed blobs (the same loader as an upload), not the typed data: one loader in the image
        let model = ReducedModel::from_blob(BUILTIN_MODEL_BLOB).map_err(DesignError::Model)?;
        let ts = TsModel::from_blob(BUILTIN_TS_BLOB).map_err(DesignError::Ts)?;
        let mut c = Self::new(model, ts, cfg).map_err(DesignError::Param)?;
        c.fingerprint = design_default::FINGERPRINT;
        Ok(c)
    }

    /// The controller of a checked design.
    pub fn from_design(d: DecodedDesign<N, R>) -> Result<Self, ParamError> {
        let mut c = Self::new(d.model, d.ts, d.config.controller)?;
        c.fingerprint = d.fingerprint;
        c.probes = Some(d.config.probes);
        Ok(c)
    }

    /// The controller of a design blob ([`crate::design`]).
    pub fn from_design_blob(bytes: &[u8]) -> Result<Self, DesignError> {
        Self::from_design(DecodedDesign::from_blob(bytes)?).map_err(DesignError::Param)
    }

    /// Fingerprint of the design in force (all zero when built by [`Self::new`]).
    pub fn fingerprint(&self) -> Fingerprint {
        self.fingerprint
    }

    /// The probe chain of the design in force, when it came with one.
    pub fn probe_chain(&self) -> Option<ProbeChain> {
        self.probes
    }

    /// Handles one design-upload frame (see [`crate::upload`] for the rules) and answers it.
    #[inline(never)]
    pub fn on_design(&mut self, f: &DesignFrame) -> DesignReply {
        let status = match self.upload.on_op(&f.op, self.sup.law_may_drive()) {
            Step::Reply(s) => s,
            Step::Hold => {
                self.sup.hold(true);
                UploadStatus::Ok
            }
            Step::Release(s) => {
                self.sup.hold(false);
                s
            }
            Step::Commit => {
                let (blob, announced) = self.upload.blob();
                let built = match crate::design::decode(blob) {
                    Ok(parts) if parts.fingerprint != announced => Err(UploadStatus::Fingerprint),
                    Ok(parts) => DecodedDesign::<N, R>::build(&parts).map_err(|e| refusal_of(&e)),
                    Err(e) => Err(refusal_of(&e)),
                };
                self.upload.close();
                let status = match built {
                    Ok(d) => match self.switch_to(d) {
                        Ok(()) => UploadStatus::Ok,
                        Err(_) => UploadStatus::Invalid,
                    },
                    Err(s) => s,
                };
                self.sup.hold(false);
                status
            }
        };
        DesignReply {
            seq: self.next_seq(),
            ack_seq: f.seq,
            status,
            next_index: self.upload.next_index(),
            active: self.fingerprint,
            mode: self.sup.mode(),
        }
    }

    /// Switches to a checked design in one step: model, observer, TS model, laws, configuration, and a new
    /// supervisor in `Startup` (the new law drives after `recovery_frames` good frames). Counters carry on.
    #[inline(never)]
    fn switch_to(&mut self, d: DecodedDesign<N, R>) -> Result<(), ParamError> {
        let mut fresh = Self::from_design(d)?;
        // the frame counters carry on (the host matches replies by them); a replayed config stays refused
        fresh.seq = self.seq;
        fresh.config_seq = self.config_seq;
        fresh.last_config = self.last_config;
        #[cfg(feature = "signed-config")]
        {
            fresh.config_key = self.config_key;
        }
        *self = fresh;
        Ok(())
    }

    /// One control period with a received sensor frame.
    ///
    /// A frame refused only as stale (a duplicate or a late one) is not a period: the period's own frame came or
    /// will come, or the tick stands in for it. It gets the last reply again, flagged [`Faults::STALE`], and the
    /// model does not predict, so the observer advances exactly once per period. A caller with one frame per
    /// period uses [`Self::step_period`] instead.
    pub fn step(&mut self, frame: &SensorFrame) -> ActuatorFrame {
        let verdict = self.sup.on_frame(frame);
        if is_stale(&verdict) {
            if let Some(last) = self.last_reply {
                // Mode and command come from the supervisor now: a config or a tick since the last reply may have
                // changed the safe current or left `Running`.
                return ActuatorFrame {
                    seq: self.next_seq(),
                    mode: self.sup.mode(),
                    current_cmd_a: self.sup.command_a(last.current_cmd_a),
                    faults: self.sup.take_status(),
                    ..last
                };
            }
        }
        self.checked_step(frame, verdict)
    }

    /// The one control period of a caller that hands over exactly one frame per period (the boards' control
    /// timer): a stale frame leaves the period without input, so the tick runs (watchdog, prediction only) and a
    /// sender that only repeats or runs on old counters ends in the safe current within the watchdog time.
    pub fn step_period(&mut self, frame: &SensorFrame) -> ActuatorFrame {
        let verdict = self.sup.on_frame(frame);
        if is_stale(&verdict) {
            return self.tick();
        }
        self.checked_step(frame, verdict)
    }

    fn checked_step(&mut self, frame: &SensorFrame, verdict: Verdict) -> ActuatorFrame {
        self.apply_reset_request();
        let result = if verdict.accept {
            self.sensor_seq = frame.seq;
            self.speed_rad_s = frame.speed_rad_s;
            let force = self.force_n(self.cfg.map.viscosity_pa_s(frame.coil_current_a));
            let r = self.model.observer_step(&mut self.obs, frame.probes_m, force, self.speed_rad_s);
            if r.is_ok() {
                self.sup.on_innovation(&self.obs.innovation_m, &frame.probes_m);
                self.apply_reset_request();
            }
            r
        } else {
            let force = self.force_n(self.cfg.map.viscosity_pa_s(self.last_cmd_a));
            self.model.predict(&mut self.obs, force, self.speed_rad_s)
        };
        if result.is_err() {
            self.sup.on_estimator_fault();
            self.apply_reset_request();
        }
        self.finish()
    }

    /// One control period without a sensor frame: watchdog, prediction only.
    pub fn tick(&mut self) -> ActuatorFrame {
        self.sup.on_tick();
        self.apply_reset_request();
        let force = self.force_n(self.cfg.map.viscosity_pa_s(self.last_cmd_a));
        if self.model.predict(&mut self.obs, force, self.speed_rad_s).is_err() {
            self.sup.on_estimator_fault();
            self.apply_reset_request();
        }
        self.finish()
    }

    /// Handles one received frame (COBS bytes, terminator optional). Bytes that are not a sensor or config frame
    /// give the error and are reported as [`Faults::DECODE`] in the next actuator frame; they do not count as a
    /// period (call [`Self::tick`] if no good frame arrives in time).
    pub fn handle_bytes(&mut self, bytes: &[u8]) -> Result<Reply, FrameError> {
        self.dispatch(decode_to_controller(bytes), false)
    }

    /// Feeds one received byte of a stream; returns the reply when the byte completes a frame.
    pub fn push_byte(&mut self, byte: u8) -> Option<Result<Reply, FrameError>> {
        let decoded = self.rx.push_to_controller(byte)?;
        Some(self.dispatch(decoded, false))
    }

    /// As [`Self::push_byte`] for a stream that carries one sensor frame per period: a sensor frame goes through
    /// [`Self::step_period`].
    pub fn push_byte_period(&mut self, byte: u8) -> Option<Result<Reply, FrameError>> {
        let decoded = self.rx.push_to_controller(byte)?;
        Some(self.dispatch(decoded, true))
    }

    /// Encodes a reply into `out` (at least [`crate::protocol::FRAME_MAX`] bytes).
    pub fn encode_reply(reply: &Reply, out: &mut [u8]) -> Result<usize, FrameError> {
        match reply {
            Reply::Actuator(a) => encode_actuator(a, out),
            Reply::Config(c) => encode_config(c, out),
            Reply::Design(d) => encode_design_reply(d, out),
            Reply::Status(s) => encode_status_reply(s, out),
        }
    }

    /// Applies (`ConfigOp::Apply`) or just reports (`Hello`) the configuration; answers with the one in force. A
    /// rejected configuration leaves everything unchanged and is reported as [`Faults::CONFIG`].
    ///
    /// What a config frame may not do, whatever it says: weaken the safe state (the safe current stays within
    /// `[safe_current_min_a, I_max]`, a floor fixed when the controller was built), be replayed (its `seq` must
    /// follow the last applied one's, wrapping), or switch the law under a running loop (applied in `Running`, it
    /// restarts the recovery: safe current, observer and law state reset, `recovery_frames` good frames before the
    /// new law drives). Every gain is validated against its range, the passive current against `I_max`.
    pub fn configure(&mut self, c: &ConfigFrame) -> ConfigFrame {
        if c.op == ConfigOp::Apply {
            let new_cfg = ControllerConfig {
                law: c.law,
                gains: c.gains,
                supervisor: SupervisorConfig { safe_current_a: c.safe_current_a, ..self.cfg.supervisor },
                ..self.cfg
            };
            let fresh = self.config_seq.is_none_or(|last| (1..=u32::MAX / 2).contains(&c.seq.wrapping_sub(last)));
            let result = match (self.authentic(c), new_cfg.validate()) {
                (Err(field), _) => (ConfigResult::Unauthenticated, field),
                (Ok(()), Ok(())) if fresh => {
                    self.cfg = new_cfg;
                    self.sup.cfg.safe_current_a = c.safe_current_a;
                    self.laws = LawSet::new(&c.gains, self.cfg.map, self.laws.fuzzy.ts, self.cfg.schedule);
                    self.config_seq = Some(c.seq);
                    self.sup.restart_recovery();
                    self.accept_auth(c);
                    (ConfigResult::Applied, "")
                }
                (Ok(()), Ok(())) => (ConfigResult::Replayed, ""),
                (Ok(()), Err(e)) => (ConfigResult::Invalid, e.field),
            };
            if result.0 != ConfigResult::Applied {
                self.sup.note(Faults::CONFIG);
            }
            self.last_config = (result.0, c.seq, result.1);
        }
        self.config_frame()
    }

    /// From now on, `Apply` frames must be signed under `key` ([`crate::signing`]) with growing
    /// timestamps; unsigned, forged and replayed ones are refused as [`ConfigResult::Unauthenticated`]. A board
    /// calls this at start-up with its build's key, before the link is served.
    #[cfg(feature = "signed-config")]
    pub fn require_signed_config(&mut self, key: [u8; mrsfd_protocol::signing::KEY_LEN]) {
        self.config_key = Some((key, None));
    }

    /// `Ok` when no signature is required or `c` carries a valid one; else the refused field's name.
    #[cfg(feature = "signed-config")]
    fn authentic(&self, c: &ConfigFrame) -> Result<(), &'static str> {
        use mrsfd_protocol::signing::{verify, AuthError};
        let Some((key, last)) = &self.config_key else { return Ok(()) };
        match verify(key, c, *last) {
            Ok(_) => Ok(()),
            Err(AuthError::Signature) => Err("auth.signature"),
            Err(AuthError::Timestamp) => Err("auth.timestamp"),
        }
    }

    #[cfg(not(feature = "signed-config"))]
    fn authentic(&self, _: &ConfigFrame) -> Result<(), &'static str> {
        Ok(())
    }

    /// An applied frame's timestamp becomes the one the next must exceed.
    #[cfg(feature = "signed-config")]
    fn accept_auth(&mut self, c: &ConfigFrame) {
        if let Some((_, last)) = &mut self.config_key {
            *last = Some(c.auth.timestamp);
        }
    }

    #[cfg(not(feature = "signed-config"))]
    fn accept_auth(&mut self, _: &ConfigFrame) {}

    /// The status: mode, latched fault cause, law, design, configuration results. The link counters stay zero:
    /// they belong to the board (see `mrsfd-drivers`' link), which fills them in before sending.
    pub fn status(&mut self, q: &StatusQuery) -> StatusReply {
        let (last_config, last_config_seq, field) = self.last_config;
        let mut refused_field = [0u8; FIELD_NAME_LEN];
        for (d, s) in refused_field.iter_mut().zip(field.bytes()) {
            *d = s;
        }
        StatusReply {
            seq: self.next_seq(),
            ack_seq: q.seq,
            mode: self.sup.mode(),
            latched: self.sup.latched(),
            law: self.cfg.law,
            design: self.fingerprint,
            config_seq: self.config_seq.unwrap_or(0),
            config_applied: self.config_seq.is_some(),
            last_config,
            last_config_seq,
            refused_field,
            counters: Default::default(),
        }
    }

    /// Handles one decoded frame of the host link (a serial port next to the measurement path): config, design
    /// and status frames are answered; anything else, a sensor frame included (the link never runs a period), is
    /// refused and changes nothing, not even the fault flags (the link's own counters count it).
    pub fn on_link_frame(&mut self, decoded: Result<Frame, FrameError>) -> Result<Reply, FrameError> {
        match self.reply_to(decoded?) {
            Ok(reply) => Ok(reply),
            Err(Frame::Sensor(_)) => Err(FrameError::Kind { found: crate::protocol::FrameKind::Sensor as u8 }),
            Err(_) => Err(FrameError::Payload),
        }
    }

    /// The answer to a config, design or status frame; any other frame back, unanswered.
    fn reply_to(&mut self, frame: Frame) -> Result<Reply, Frame> {
        match frame {
            Frame::Config(c) => Ok(Reply::Config(self.configure(&c))),
            Frame::Design(d) => Ok(Reply::Design(self.on_design(&d))),
            Frame::Status(q) => Ok(Reply::Status(self.status(&q))),
            other => Err(other),
        }
    }

    /// The configuration in force, as a config frame (the answer to a hello).
    pub fn config_frame(&mut self) -> ConfigFrame {
        ConfigFrame {
            seq: self.next_seq(),
            op: ConfigOp::Apply,
            law: self.cfg.law,
            gains: self.cfg.gains,
            safe_current_a: self.sup.cfg.safe_current_a,
            auth: Default::default(),
        }
    }

    pub fn mode(&self) -> Mode {
        self.sup.mode()
    }

    pub fn config(&self) -> &ControllerConfig {
        &self.cfg
    }

    pub fn model(&self) -> &ReducedModel<N> {
        &self.model
    }

    pub fn observer(&self) -> &ObserverState<N> {
        &self.obs
    }

    /// The estimate the law used in the last period.
    pub fn estimate(&self) -> &Estimate {
        &self.last_input.est
    }

    /// The last coil current command, A.
    pub fn last_command_a(&self) -> f32 {
        self.last_cmd_a
    }

    fn dispatch(&mut self, decoded: Result<Frame, FrameError>, per_period: bool) -> Result<Reply, FrameError> {
        match decoded {
            Ok(Frame::Sensor(f)) if per_period => Ok(Reply::Actuator(self.step_period(&f))),
            Ok(Frame::Sensor(f)) => Ok(Reply::Actuator(self.step(&f))),
            other => self.answer(other),
        }
    }

    /// Answers one decoded frame of the measurement stream that is not its sensor frame, as [`Self::handle_bytes`]
    /// answers it: config, design and status frames are answered; a frame that did not decode, or that is no
    /// controller's input, is refused and noted as [`Faults::DECODE`] in the next actuator frame. A sensor frame
    /// is a period ([`Self::step`], [`Self::step_period`]), never an answer: here it is refused like the rest.
    /// A board that decodes its periods' frames itself answers everything else through this, and so never
    /// compiles a second copy of the period's path.
    pub fn answer(&mut self, decoded: Result<Frame, FrameError>) -> Result<Reply, FrameError> {
        let err = match decoded.map(|f| self.reply_to(f)) {
            Ok(Ok(reply)) => return Ok(reply),
            Ok(Err(unanswered)) => FrameError::Kind { found: unanswered.kind() as u8 },
            Err(e) => e,
        };
        self.sup.note(Faults::DECODE);
        Err(err)
    }

    fn next_seq(&mut self) -> u32 {
        let s = self.seq;
        self.seq = self.seq.wrapping_add(1);
        s
    }

    /// The linear film damping at `mu_f` that the model's `a_d` contains, N s/m.
    fn film_damping_ns_m(&self) -> f32 {
        self.cfg.map.mu_f_pa_s * self.cfg.geom.c0_per_viscosity_m()
    }

    /// The model input over the last period: the film force at `viscosity_pa_s` in excess of the linear film
    /// damping already in `a_d`.
    fn force_n(&self, viscosity_pa_s: f32) -> [f32; 2] {
        let c = self.film_damping_ns_m();
        let [vx, vy] = self.last_input.est.damper_vel_m_s;
        [viscosity_pa_s * self.b_last[0] + c * vx, viscosity_pa_s * self.b_last[1] + c * vy]
    }

    fn apply_reset_request(&mut self) {
        if self.sup.take_reset_request() {
            self.obs.reset();
            self.laws.reset();
            self.b_last = [0.0; 2];
            self.last_input = LawInput::default();
        }
    }

    fn finish(&mut self) -> ActuatorFrame {
        // built where it is kept, and the law reads it there: no copy of the whole input per period
        self.last_input = LawInput::from_model(&self.model, &self.obs.x, &self.cfg.geom, self.film_damping_ns_m())
            .at_speed(self.speed_rad_s);
        let demand = self.laws.demand(self.cfg.law, &self.last_input);
        let law_current_a = semi_active_current_a(&self.cfg.map, &demand);
        let cmd = self.sup.command_a(law_current_a);
        self.sup.on_command(cmd);
        self.last_cmd_a = cmd;
        self.b_last = self.last_input.b_mrsfd_n_per_pa_s;
        let [x, y] = self.last_input.est.disc_pos_m;
        let rho = x * x + y * y;
        let reply = ActuatorFrame {
            seq: self.next_seq(),
            sensor_seq: self.sensor_seq,
            current_cmd_a: cmd,
            law: self.cfg.law,
            mode: self.sup.mode(),
            faults: self.sup.take_status(),
            diag: Diagnostics {
                rho_m2: if rho.is_finite() { rho } else { 0.0 },
                s: demand.s,
                q: demand.q,
                demand_pa_s: demand.viscosity_pa_s,
            },
        };
        self.last_reply = Some(reply);
        reply
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::damper::SfdGeometry;
    use crate::law::{LawGains, LawKind};
    use crate::protocol::{decode_actuator, encode_config, encode_sensor, FRAME_MAX};
    use crate::testkit::{self, Jeffcott};
    use proptest::prelude::*;

    type Ctl = Controller<{ testkit::N }, 5>;

    /// A controller with every supervisor check on.
    fn live_controller(law: LawKind) -> Ctl {
        let j = Jeffcott::default();
        let model = ReducedModel::from_data(&j.model_data()).unwrap();
        let ts = TsModel::from_data(&testkit::tangent_fit()).unwrap();
        let cfg = ControllerConfig { law, ..ControllerConfig::default() };
        Controller::new(model, ts, cfg).unwrap()
    }

    /// A controller for synthetic frames: their probes hold still and their coil current does not follow the
    /// commands, so the stuck-probe and actuator checks are off (they are tested in the supervisor and in the
    /// closed loop, which has them on).
    fn controller(law: LawKind) -> Ctl {
        let mut ctl = live_controller(law);
        let sup = SupervisorConfig { probe_stuck_frames: 0, current_window_periods: 0, ..ctl.cfg.supervisor };
        ctl.cfg.supervisor = sup;
        ctl.sup = Supervisor::new(sup);
        ctl
    }

    /// Closed loop on the Jeffcott rotor with instant viscosity; returns the peak disc radius over the last
    /// `window_s` and every command issued.
    fn closed_loop(law: LawKind, seconds: f32, window_s: f32) -> (f64, std::vec::Vec<ActuatorFrame>) {
        let j = Jeffcott::default();
        let mut ctl = live_controller(law);
        let mut plant = j.plant();
        let steps = (seconds / j.period_s) as u32;
        let window = (window_s / j.period_s) as u32;
        let mut current_a = 0.0f32;
        let mut peak = 0.0f64;
        let mut out = std::vec::Vec::new();
        for k in 0..steps {
            let f = SensorFrame {
                seq: k,
                time_us: 100 * k as u64,
                probes_m: plant.probes_m(),
                coil_current_a: current_a,
                speed_rad_s: j.speed_rad_s,
                keyphasor_phase_rad: 0.0,
            };
            let a = ctl.step(&f);
            current_a = a.current_cmd_a;
            let mu = ctl.config().map.viscosity_pa_s(current_a);
            plant.step(plant.damper_force_n(mu));
            if k + window >= steps {
                peak = peak.max(plant.radius_m());
            }
            out.push(a);
        }
        (peak, out)
    }

    #[test]
    fn closed_loop_every_law_is_bounded_and_reaches_running() {
        let (passive0, _) = closed_loop(LawKind::Passive, 1.5, 0.3);
        // analytic steady orbit of the undamped-damper Jeffcott rotor at I = 0 (mu_f): F / |k - m w^2 + i c w|
        let j = Jeffcott::default();
        let w = j.speed_rad_s as f64;
        let c = j.damping_ns_m + 0.061 * SfdGeometry::PAPER.c0_per_viscosity_m() as f64;
        let f = j.unbalance_kg_m * w * w;
        let analytic = f / ((j.stiffness_n_m - j.mass_kg * w * w).powi(2) + (c * w).powi(2)).sqrt();
        assert!((passive0 / analytic - 1.0).abs() < 0.03, "passive orbit {passive0} vs linear {analytic}");
        for law in [LawKind::OnOff, LawKind::FeedbackLinearization, LawKind::SlidingMode, LawKind::Fuzzy] {
            let (peak, frames) = closed_loop(law, 1.5, 0.3);
            std::println!("{law:?}: peak {:.2} um vs passive 0 A {:.2} um", peak * 1e6, passive0 * 1e6);
            assert!(frames.iter().all(|a| a.current_cmd_a.is_finite() && (0.0..=2.0).contains(&a.current_cmd_a)));
            assert_eq!(frames.last().unwrap().mode, Mode::Running);
            assert!(frames[..199].iter().all(|a| a.current_cmd_a == 1.0), "safe current while starting");
            // on this colocated rotor the damper's authority for the y-laws is only the radial film force, so
            // the reductions differ a lot; each law must still reduce the orbit below the 0 A reference
            let bound = match law {
                LawKind::OnOff | LawKind::FeedbackLinearization => 0.6,
                LawKind::SlidingMode => 0.8,
                _ => 1.0,
            };
            assert!(peak < bound * passive0, "{law:?}: {peak} vs passive {passive0}");
        }
    }

    #[test]
    fn closed_loop_limit_law_holds_its_setpoint_with_a_steady_current() {
        let (passive0, _) = closed_loop(LawKind::Passive, 1.5, 0.3);
        let r_set = LawGains::default().limit_r_set_m as f64;
        assert!(passive0 > 1.2 * r_set, "the setpoint must need current: 0 A orbit {passive0}");
        let (peak, frames) = closed_loop(LawKind::Limit, 4.0, 0.3);
        std::println!("limit: peak {:.2} um, setpoint {:.2} um, 0 A {:.2} um", peak * 1e6, r_set * 1e6, passive0 * 1e6);
        assert!((peak - r_set).abs() < 0.03 * r_set, "peak {peak} vs setpoint {r_set}");
        // the last 0.3 s: a steady current strictly inside (0, I_max), not a switching one
        let tail = &frames[frames.len() - 3000..];
        let (lo, hi) =
            tail.iter().fold((f32::MAX, 0.0f32), |(l, h), a| (l.min(a.current_cmd_a), h.max(a.current_cmd_a)));
        assert!(lo > 0.0 && hi < 2.0 && hi - lo < 0.02, "command {lo}..{hi} A");
    }

    fn frame(seq: u32, probes_m: [f32; 4]) -> SensorFrame {
        SensorFrame {
            seq,
            time_us: 100 * seq as u64 + 1,
            probes_m,
            coil_current_a: 0.0,
            speed_rad_s: 104.7,
            keyphasor_phase_rad: 0.0,
        }
    }

    /// An on-off controller brought to `Running` by frames with `probes_m`; the next seq.
    fn running_on_off(probes_m: [f32; 4]) -> (Ctl, u32) {
        let mut ctl = controller(LawKind::OnOff);
        let mut seq = 0;
        while ctl.mode() != Mode::Running {
            ctl.step(&frame(seq, probes_m));
            seq += 1;
        }
        (ctl, seq)
    }

    #[test]
    fn fault_gives_safe_current_with_reason_then_recovers() {
        let big = [1e-4f32, 0.0, 1e-4, 0.0];
        let (mut ctl, mut seq) = running_on_off(big);
        assert_eq!(seq, 200);
        assert_eq!(ctl.step(&frame(seq, big)).current_cmd_a, 2.0, "on-off is on at 100 um");
        seq += 1;
        let a = ctl.step(&frame(seq, [f32::NAN, 0.0, 0.0, 0.0]));
        seq += 1;
        assert_eq!((a.mode, a.current_cmd_a), (Mode::Fault, 1.0));
        assert!(a.faults.contains(Faults::NON_FINITE));
        assert!(ctl.observer().x.iter().all(|v| *v == 0.0), "observer reset on fault");
        let mut last = a;
        for _ in 0..200 {
            last = ctl.step(&frame(seq, big));
            seq += 1;
            if last.mode == Mode::Recovering {
                assert_eq!(last.current_cmd_a, 1.0);
                assert!(last.faults.contains(Faults::NON_FINITE), "cause reported while recovering");
            }
        }
        assert_eq!(last.mode, Mode::Running);
        assert!(last.faults.is_empty());
        assert_eq!(last.current_cmd_a, 2.0);
    }

    #[test]
    fn a_stale_frame_does_not_advance_the_model() {
        let probes = |k: u32| [1e-4 * (0.3 * k as f32).sin(), 1e-4 * (0.3 * k as f32).cos(), 0.0, 0.0];
        let mut clean = controller(LawKind::FeedbackLinearization);
        for seq in 0..250 {
            clean.step(&frame(seq, probes(seq)));
        }
        let mut dup = clean.clone();
        let last = clean.step(&frame(250, probes(250)));
        dup.step(&frame(250, probes(250)));
        // the same frame again (duplicated in the link), then an older one (reordered)
        for old in [250, 249] {
            let a = dup.step(&frame(old, probes(old)));
            assert!(a.faults.contains(Faults::STALE));
            assert_eq!((a.current_cmd_a, a.sensor_seq, a.mode), (last.current_cmd_a, 250, last.mode));
        }
        assert_eq!(dup.observer().x, clean.observer().x, "stale frames moved the observer");
        let (a, b) = (clean.step(&frame(251, probes(251))), dup.step(&frame(251, probes(251))));
        assert_eq!((a.current_cmd_a, a.diag, a.mode, a.faults), (b.current_cmd_a, b.diag, b.mode, b.faults));
    }

    #[test]
    fn watchdog_tick_goes_to_safe_current() {
        let mut ctl = controller(LawKind::Passive);
        for seq in 0..250 {
            ctl.step(&frame(seq, [0.0; 4]));
        }
        assert_eq!(ctl.last_command_a(), 0.0);
        for _ in 0..10 {
            assert_eq!(ctl.tick().current_cmd_a, 0.0, "short gaps ride through on prediction");
        }
        let a = ctl.tick();
        assert_eq!((a.mode, a.current_cmd_a), (Mode::Fault, 1.0));
        assert!(a.faults.contains(Faults::WATCHDOG));
    }

    #[test]
    fn bytes_in_bytes_out_and_config() {
        let mut ctl = controller(LawKind::Passive);
        let mut buf = [0u8; FRAME_MAX];
        let n = encode_sensor(&frame(0, [1e-5, 0.0, 1e-5, 0.0]), &mut buf).unwrap();
        let reply = ctl.handle_bytes(&buf[..n]).unwrap();
        let mut out = [0u8; FRAME_MAX];
        let m = Ctl::encode_reply(&reply, &mut out).unwrap();
        let a = decode_actuator(&out[..m]).unwrap();
        assert_eq!(Reply::Actuator(a), reply);
        assert_eq!((a.sensor_seq, a.mode, a.current_cmd_a), (0, Mode::Recovering, 1.0));
        // streamed byte by byte, with a corrupted frame in between
        let n1 = encode_sensor(&frame(1, [0.0; 4]), &mut buf).unwrap();
        let mut bad = buf;
        bad[3] ^= 0x40;
        let mut replies = std::vec::Vec::new();
        for &b in bad[..n1].iter().chain(buf[..n1].iter()) {
            if let Some(r) = ctl.push_byte(b) {
                replies.push(r);
            }
        }
        assert_eq!(replies.len(), 2);
        assert!(replies[0].is_err());
        match replies[1] {
            Ok(Reply::Actuator(a)) => {
                assert_eq!(a.sensor_seq, 1);
                assert!(a.faults.contains(Faults::DECODE), "decode error reported in the next frame");
            }
            ref r => panic!("{r:?}"),
        }
        // config: apply a valid one, refuse an invalid one
        let good = ConfigFrame {
            seq: 0,
            op: ConfigOp::Apply,
            law: LawKind::SlidingMode,
            gains: LawGains { smc_boundary_m: 1e-5, ..LawGains::default() },
            safe_current_a: 0.8,
            auth: Default::default(),
        };
        let n = encode_config(&good, &mut buf).unwrap();
        match ctl.handle_bytes(&buf[..n]).unwrap() {
            Reply::Config(c) => assert_eq!((c.law, c.gains, c.safe_current_a), (good.law, good.gains, 0.8)),
            r => panic!("{r:?}"),
        }
        assert_eq!(ctl.step(&frame(2, [0.0; 4])).current_cmd_a, 0.8, "new safe current while recovering");
        let invalid = ConfigFrame { safe_current_a: 5.0, law: LawKind::Fuzzy, ..good };
        let c = ctl.configure(&invalid);
        assert_eq!((c.law, c.safe_current_a), (LawKind::SlidingMode, 0.8));
        assert!(ctl.step(&frame(3, [0.0; 4])).faults.contains(Faults::CONFIG));
        let hello = ctl.configure(&ConfigFrame { op: ConfigOp::Hello, law: LawKind::Passive, ..good });
        assert_eq!(hello.law, LawKind::SlidingMode);
    }

    /// `answer` of a decoded frame is `handle_bytes` of its bytes for everything but a sensor frame: the same
    /// replies, the same refusals, the same decode fault in the next period's frame. A sensor frame is refused
    /// there without running a period.
    #[test]
    fn answer_is_handle_bytes_without_the_period() {
        use crate::protocol::{decode_to_controller, encode_actuator, encode_status_reply, StatusQuery};
        let mut buf = [0u8; FRAME_MAX];
        let config = ConfigFrame {
            seq: 0,
            op: ConfigOp::Apply,
            law: LawKind::SlidingMode,
            gains: LawGains::default(),
            safe_current_a: 0.8,
            auth: Default::default(),
        };
        let mut inputs: std::vec::Vec<std::vec::Vec<u8>> = std::vec::Vec::new();
        let n = encode_config(&config, &mut buf).unwrap();
        inputs.push(buf[..n].to_vec());
        let n = crate::protocol::encode_status_query(&StatusQuery { seq: 9 }, &mut buf).unwrap();
        inputs.push(buf[..n].to_vec());
        let mut bad_crc = inputs[0].clone();
        bad_crc[4] ^= 0x10;
        inputs.push(bad_crc);
        let (mut ctl0, _) = running_on_off([1e-4, 0.0, 1e-4, 0.0]);
        let a = ctl0.tick();
        let n = encode_actuator(&a, &mut buf).unwrap();
        inputs.push(buf[..n].to_vec());
        let n = encode_status_reply(&ctl0.status(&StatusQuery { seq: 1 }), &mut buf).unwrap();
        inputs.push(buf[..n].to_vec());
        inputs.push(std::vec![1, 2, 3]);
        for bytes in &inputs {
            let (mut by_bytes, seq) = running_on_off([1e-4, 0.0, 1e-4, 0.0]);
            let (mut by_answer, _) = running_on_off([1e-4, 0.0, 1e-4, 0.0]);
            let want = by_bytes.handle_bytes(bytes);
            let got = by_answer.answer(decode_to_controller(bytes));
            assert_eq!(got, want, "{bytes:?}");
            let next = frame(seq, [1e-4, 0.0, 1e-4, 0.0]);
            assert_eq!(by_answer.step(&next), by_bytes.step(&next), "the period after {bytes:?}");
        }
        // a sensor frame: refused and noted, no period (the command stays)
        let (mut ctl, seq) = running_on_off([1e-4, 0.0, 1e-4, 0.0]);
        let before = (ctl.last_command_a(), ctl.seq);
        let r = ctl.answer(Ok(Frame::Sensor(frame(seq, [0.0; 4]))));
        assert_eq!(r, Err(FrameError::Kind { found: crate::protocol::FrameKind::Sensor as u8 }));
        assert_eq!((ctl.last_command_a(), ctl.seq), before);
        assert!(ctl.step(&frame(seq, [1e-4, 0.0, 1e-4, 0.0])).faults.contains(Faults::DECODE));
    }

    /// The status names the mode, the latched cause, the law and design, and what became of the last config
    /// frame (applied, replayed, or the refused field); the link path answers config, design and status frames
    /// and refuses a sensor frame without running a period.
    #[test]
    fn status_reports_latched_cause_and_config_results() {
        use crate::protocol::StatusQuery;
        let big = [1e-4f32, 0.0, 1e-4, 0.0];
        let (mut ctl, mut seq) = running_on_off(big);
        let q = StatusQuery { seq: 77 };
        let s = ctl.status(&q);
        assert_eq!((s.ack_seq, s.mode, s.latched, s.law), (77, Mode::Running, Faults::NONE, LawKind::OnOff));
        assert_eq!((s.last_config, s.config_applied), (ConfigResult::None, false));
        ctl.step(&frame(seq, [f32::NAN, 0.0, 0.0, 0.0]));
        seq += 1;
        ctl.step(&frame(seq, big));
        let s = ctl.status(&q);
        assert_eq!((s.mode, s.latched), (Mode::Recovering, Faults::NON_FINITE), "cause latched while recovering");
        let apply = |seq: u32, safe: f32| ConfigFrame {
            seq,
            op: ConfigOp::Apply,
            law: LawKind::SlidingMode,
            gains: LawGains::default(),
            safe_current_a: safe,
            auth: Default::default(),
        };
        ctl.configure(&apply(5, 1.0));
        let s = ctl.status(&q);
        assert_eq!(
            (s.last_config, s.last_config_seq, s.config_seq, s.config_applied),
            (ConfigResult::Applied, 5, 5, true)
        );
        assert_eq!(s.law, LawKind::SlidingMode);
        ctl.configure(&apply(5, 1.0));
        assert_eq!(ctl.status(&q).last_config, ConfigResult::Replayed);
        ctl.configure(&apply(6, 0.0));
        let s = ctl.status(&q);
        assert_eq!((s.last_config, s.last_config_seq, s.config_seq), (ConfigResult::Invalid, 6, 5));
        let name = &s.refused_field[..s.refused_field.iter().position(|&b| b == 0).unwrap()];
        assert_eq!(core::str::from_utf8(name).unwrap(), "safe_current_a");
        // the link path
        let before = ctl.last_command_a();
        let r = ctl.on_link_frame(Ok(Frame::Sensor(frame(seq + 1, big))));
        assert_eq!(r, Err(FrameError::Kind { found: 1 }));
        assert_eq!(ctl.last_command_a(), before);
        assert!(matches!(ctl.on_link_frame(Ok(Frame::Status(q))), Ok(Reply::Status(_))));
        assert_eq!(ctl.on_link_frame(Err(FrameError::Crc)), Err(FrameError::Crc));
    }

    #[test]
    fn config_frames_cannot_weaken_safety() {
        let big = [1e-4f32, 0.0, 1e-4, 0.0];
        let (mut ctl, mut seq) = running_on_off(big);
        let apply = |seq: u32, law: LawKind, safe: f32| ConfigFrame {
            seq,
            op: ConfigOp::Apply,
            law,
            gains: LawGains::default(),
            safe_current_a: safe,
            auth: Default::default(),
        };
        // a safe current below the build's floor (0 A: an undamped "safe" state) is refused; so is a passive
        // current above I_max
        for bad in [
            apply(1, LawKind::OnOff, 0.0),
            apply(1, LawKind::OnOff, f32::NAN),
            ConfigFrame {
                gains: LawGains { passive_current_a: 1e30, ..LawGains::default() },
                ..apply(1, LawKind::Passive, 1.0)
            },
        ] {
            let c = ctl.configure(&bad);
            assert_eq!((c.law, c.safe_current_a), (LawKind::OnOff, 1.0), "{bad:?} applied");
            let a = ctl.step(&frame(seq, big));
            seq += 1;
            assert!(a.faults.contains(Faults::CONFIG));
            assert_eq!((a.mode, a.current_cmd_a), (Mode::Running, 2.0), "a refused config changes nothing");
        }
        let a = ctl.step(&frame(seq, [f32::NAN; 4]));
        seq += 1;
        assert_eq!(a.current_cmd_a, 1.0, "a NaN frame still gets the real safe current");
        while ctl.mode() != Mode::Running {
            ctl.step(&frame(seq, big));
            seq += 1;
        }
        // applied in Running: the new law does not take over at once, the recovery restarts
        let c = ctl.configure(&apply(5, LawKind::Passive, 0.8));
        assert_eq!((c.law, c.safe_current_a), (LawKind::Passive, 0.8));
        let a = ctl.step(&frame(seq, big));
        seq += 1;
        assert_eq!((a.mode, a.current_cmd_a), (Mode::Recovering, 0.8));
        let mut n = 1;
        while ctl.mode() != Mode::Running {
            ctl.step(&frame(seq, big));
            seq += 1;
            n += 1;
        }
        assert_eq!(n, ctl.config().supervisor.recovery_frames);
        // the same config again (replayed), or an older one: refused
        for old in [5, 4, 5u32.wrapping_sub(u32::MAX / 2)] {
            let c = ctl.configure(&apply(old, LawKind::OnOff, 1.0));
            assert_eq!(c.law, LawKind::Passive, "config seq {old} replayed");
            assert!(ctl.step(&frame(seq, big)).faults.contains(Faults::CONFIG));
            seq += 1;
        }
        assert_eq!(ctl.mode(), Mode::Running, "refused configs leave the loop running");
        let c = ctl.configure(&apply(6, LawKind::OnOff, 1.0));
        assert_eq!(c.law, LawKind::OnOff, "the next seq is applied");
    }

    /// The generated default model as its own plant (f32, linear rotor + the nonlinear film force from this crate):
    /// every law closes the loop on it with finite, in-range commands; returns the peak disc radius at the end.
    fn default_model_loop(law: LawKind) -> f64 {
        use crate::generated::rotor_default::{DEFAULT_MODEL, STATES};
        use crate::generated::ts_default::{DEFAULT_TS, RULES};
        let model = ReducedModel::<STATES>::from_data(&DEFAULT_MODEL).unwrap();
        let ts = TsModel::<RULES>::from_data(&DEFAULT_TS).unwrap();
        let mut ctl =
            Controller::new(model.clone(), ts, ControllerConfig { law, ..ControllerConfig::default() }).unwrap();
        let cfg = *ctl.config();
        let c0 = cfg.map.mu_f_pa_s * cfg.geom.c0_per_viscosity_m();
        let mut plant = ObserverState::<STATES>::default();
        plant.x[STATES - 2] = 1e-4 * model.design_speed_rad_s * model.design_speed_rad_s;
        let mut open = model.clone();
        open.l_gain = nalgebra::SMatrix::zeros();
        let mut current_a = 0.0f32;
        let mut peak = 0.0f64;
        let steps = 20_000u32;
        for k in 0..steps {
            let f = SensorFrame {
                seq: k,
                time_us: 100 * k as u64,
                probes_m: model.probes_m(&plant.x),
                coil_current_a: current_a,
                speed_rad_s: model.design_speed_rad_s,
                keyphasor_phase_rad: 0.0,
            };
            let a = ctl.step(&f);
            assert!(a.current_cmd_a.is_finite() && (0.0..=2.0).contains(&a.current_cmd_a));
            current_a = a.current_cmd_a;
            let e = model.estimate(&plant.x);
            let mu = cfg.map.viscosity_pa_s(current_a);
            let b = crate::damper::force_per_viscosity_xy(&cfg.geom, e.damper_pos_m, e.damper_vel_m_s);
            let u = [mu * b[0] + c0 * e.damper_vel_m_s[0], mu * b[1] + c0 * e.damper_vel_m_s[1]];
            open.predict(&mut plant, u, model.design_speed_rad_s).unwrap();
            if k > steps - 3000 {
                peak = peak.max(libm::hypotf(e.disc_pos_m[0], e.disc_pos_m[1]) as f64);
            }
        }
        assert_eq!(ctl.mode(), Mode::Running);
        peak
    }

    /// The built-in 10-state design in a controller of capacity `MAX_STATES` / `MAX_RULES` (zero-padded, products
    /// over the active block) answers every frame exactly as one sized for it.
    #[test]
    fn a_design_smaller_than_the_capacity_runs_exactly_as_at_its_own_size() {
        use crate::generated::rotor_default::{DEFAULT_MODEL, STATES};
        use crate::generated::ts_default::{DEFAULT_TS, RULES};
        for law in LawKind::ALL {
            let cfg = ControllerConfig { law, ..ControllerConfig::default() };
            let exact = ReducedModel::<STATES>::from_data(&DEFAULT_MODEL).unwrap();
            let ts = TsModel::<RULES>::from_data(&DEFAULT_TS).unwrap();
            let mut small = Controller::new(exact.clone(), ts, cfg).unwrap();
            let mut big = crate::MaxController::builtin(cfg).unwrap();
            assert_eq!(big.model().states(), STATES);
            let mut plant = ObserverState::<STATES>::default();
            plant.x[STATES - 2] = 1e-4 * exact.design_speed_rad_s * exact.design_speed_rad_s;
            let mut open = exact.clone();
            open.l_gain = nalgebra::SMatrix::zeros();
            let mut current_a = 0.0f32;
            for k in 0..3000u32 {
                let f = SensorFrame {
                    seq: k,
                    time_us: 100 * k as u64,
                    probes_m: exact.probes_m(&plant.x),
                    coil_current_a: current_a,
                    speed_rad_s: exact.design_speed_rad_s,
                    keyphasor_phase_rad: 0.0,
                };
                let (a, b) = (small.step(&f), big.step(&f));
                assert_eq!(a, b, "{law:?} frame {k}");
                current_a = a.current_cmd_a;
                let e = exact.estimate(&plant.x);
                let mu = cfg.map.viscosity_pa_s(current_a);
                let b = crate::damper::force_per_viscosity_xy(&cfg.geom, e.damper_pos_m, e.damper_vel_m_s);
                let c0 = cfg.map.mu_f_pa_s * cfg.geom.c0_per_viscosity_m();
                let u = [mu * b[0] + c0 * e.damper_vel_m_s[0], mu * b[1] + c0 * e.damper_vel_m_s[1]];
                open.predict(&mut plant, u, exact.design_speed_rad_s).unwrap();
            }
            assert_eq!(big.mode(), Mode::Running, "{law:?}");
        }
    }

    #[test]
    fn generated_default_model_closes_the_loop_with_every_law() {
        let passive = default_model_loop(LawKind::Passive);
        assert!(passive > 50e-6 && passive < 300e-6, "uncontrolled orbit {passive}");
        for law in [LawKind::OnOff, LawKind::FeedbackLinearization, LawKind::SlidingMode, LawKind::Fuzzy] {
            let peak = default_model_loop(law);
            std::println!("default model, {law:?}: peak {:.2} um vs 0 A {:.2} um", peak * 1e6, passive * 1e6);
            assert!(peak.is_finite() && peak < 2.0 * passive);
        }
    }

    fn any_f32() -> impl Strategy<Value = f32> {
        prop_oneof![
            Just(f32::NAN),
            Just(f32::INFINITY),
            Just(f32::NEG_INFINITY),
            -2e-3f32..2e-3f32,
            0.0f32..2000.0,
            any::<f32>(),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]

        /// Any sequence of frames with any values, ticks and garbage: every command finite and in [0, I_max].
        #[test]
        fn controller_output_always_in_range(
            law in 0u8..6,
            events in proptest::collection::vec(
                (0u8..10, any::<u32>(), [any_f32(), any_f32(), any_f32(), any_f32()], any_f32(), any_f32(),
                 proptest::collection::vec(any::<u8>(), 0..40)),
                1..300),
        ) {
            let kinds = [LawKind::Passive, LawKind::OnOff, LawKind::FeedbackLinearization, LawKind::SlidingMode,
                         LawKind::Fuzzy, LawKind::Limit];
            let mut ctl = controller(kinds[law as usize]);
            let mut seq = 0u32;
            for (what, jump, probes, current, speed, garbage) in events {
                let a = match what {
                    0 => ctl.tick(),
                    1 => {
                        let _ = ctl.handle_bytes(&garbage);
                        continue;
                    }
                    2 => {
                        seq = seq.wrapping_add(jump % 8);
                        ctl.step(&SensorFrame { seq, time_us: seq as u64, probes_m: probes, coil_current_a: current,
                                                speed_rad_s: speed, keyphasor_phase_rad: 0.0 })
                    }
                    _ => {
                        // mostly plausible frames so that the laws actually run
                        seq = seq.wrapping_add(1);
                        let p = probes.map(|v| if v.is_finite() { v.clamp(-1e-3, 1e-3) } else { 1e-4 });
                        ctl.step(&SensorFrame { seq, time_us: seq as u64, probes_m: p, coil_current_a: 0.5,
                                                speed_rad_s: 104.7, keyphasor_phase_rad: 0.0 })
                    }
                };
                prop_assert!(a.current_cmd_a.is_finite() && (0.0..=2.0).contains(&a.current_cmd_a));
                prop_assert!(a.diag.rho_m2.is_finite() && a.diag.s.is_finite() && a.diag.q.is_finite());
            }
        }
    }
}
