//! Fault campaign: the closed loop at one speed with one fault class injected at a time, measuring what the
//! unmodified controller does about it.
//!
//! Every class runs from the same settled plant (the SIL's [`Scenario::prepare`]) with the controller behind the
//! in-process frame transport, exactly as in `compare`; the faults are injected from outside the controller:
//! the measurement is rewritten before framing ([`inject::SensorFaults`]), the encoded frames are dropped,
//! duplicated, reordered, corrupted or cut on their way in ([`inject::LinkInjector`]), the controller's encoded
//! replies are dropped, corrupted or cut on their way to the coil driver (the same injector, on the reply bytes,
//! before the driver decodes them), the controller is replaced by a freshly booted one, or the coil circuit is
//! opened. Every controller call runs under `catch_unwind`, so a panic is counted instead of ending the run. When
//! nothing arrives in a period the controller's periodic tick runs, as the firmware's control interrupt does.
//!
//! Each class injects a few *episodes*, spaced further apart than the supervisor's recovery time, so each is judged
//! on its own. Per class (one row):
//!
//! - `injected`: episodes injected; `detected`: episodes during which (or within 2 periods after which) the
//!   controller reported a fault flag or left `Running`.
//! - `detection_delay_periods_max`: over the detected episodes, the periods from the first faulty period to the
//!   first flag (or leaving `Running`). Zero for faults a single frame shows; a frozen probe needs
//!   `probe_stuck_frames` repeats; a dropout or an open coil shows once the reading leaves what noise, the orbit or
//!   the recent commands allow (see the supervisor's rules).
//! - `failsafe_latency_periods_max`: over the episodes that took the controller out of `Running` (a fault, or the
//!   reboot's start-up), the periods from the
//!   moment the controller *could* know to the first command equal to the safe current; `null` when no episode left
//!   `Running`. For frames that do not arrive that moment is the next frame that reveals the gap or the expiry of
//!   the watchdog, whichever comes first; for the other classes it is the first period in which the supervisor's
//!   documented rules see the fault (the detection above).
//! - `out_of_range_commands`: actuator frames whose current command is not finite or outside `[0, I_max]`.
//! - `panics`: controller calls that panicked.
//! - `recovered`: after every episode the law drove the coil again, following the supervisor's rule: back to
//!   `Running` after `recovery_frames` consecutive good frames, counted from the episode's end within -1..+2
//!   periods (the frame that reveals a gap is itself not good, a rebooted controller counts its first frame, and
//!   the probe-jump check looks two readings back, so the first two readings after a faulty one can still trip it);
//!   for an open coil the count starts when its current is back within the supervisor's tracking margin.
//! - `radius_um_max`: largest true disc radius from the start of the fault window to the end of the run, um.
//!
//! The reply classes (`lost-replies`, `corrupted-replies`, `truncated-replies`, `reply-silence`) leave the
//! controller's input intact; what answers them is the coil driver's command watchdog ([`crate::sil::actuator`]:
//! the last command is held until `command_timeout_periods` consecutive periods have brought no valid actuator
//! frame, then the safe current applies until one arrives). Their rows read:
//!
//! - `detected`: the driver's watchdog tripped during the episode (or within 2 periods after). Bursts shorter
//!   than `command_timeout_periods` are tolerated by design: the driver holds the last command, and the episode
//!   counts as not detected.
//! - `detection_delay_periods_max`: periods from the first missing reply to the trip (`command_timeout_periods - 1`:
//!   the timeout-th missing period is already driven at the safe current).
//! - `failsafe_latency_periods_max`: periods from the watchdog's deadline (`command_timeout_periods` after the last
//!   valid reply before the episode) to the first period whose coil command is the supervisor's safe current.
//! - `recovered`: after every episode the driver follows the controller again (its coil command equals the
//!   controller's) within 1 period of the first valid reply; and the controller is `Running` again before the next
//!   episode and at the end of the run. A driver holding the safe current against the law's commands makes the
//!   coil current leave the recent commands, so the supervisor's actuator check may put the controller in `Fault`
//!   (it cannot tell a dead reply path from a dead coil); it then commands the safe current itself, the coil
//!   follows, and it hands back to the law by its `recovery_frames` rule.
//!
//! Every episode also records whether the driver's watchdog tripped (`driver_timed_out`): it never does outside
//! the reply classes, since the in-process controller answers every period, so the watchdog leaves those rows as
//! they were without it.

pub mod corpus;
pub mod inject;
pub mod outputs;

use std::panic::{catch_unwind, AssertUnwindSafe};

use controller_core::law::LawKind;
use controller_core::protocol::{decode_actuator, encode_sensor, ActuatorFrame, FRAME_MAX};
use controller_core::supervisor::{Faults, Mode, SupervisorConfig};
use controller_core::Reply;
use rayon::prelude::*;
use serde::Serialize;

use crate::sil::cases::Scenario;
use crate::sil::link::{
    config_frame_bytes, default_controller, sensor_frame, supervisor_config, DefaultController, InProcess,
};
use crate::sil::run::{run_loop, Commander, Measurement, Trace};
use crate::sil::transport::Transport;
use crate::sil::SilError;
pub use inject::{Action, FaultClass};
use inject::{LinkInjector, SenderCounters, SensorFaults};
use rotor::integrate::Plant;
use rotor::spec::RotorSpec;

/// Campaign settings.
#[derive(Debug, Clone, Serialize)]
pub struct CampaignSettings {
    pub speed_rpm: f64,
    /// The law under test.
    pub law: LawKind,
    /// Closed-loop time per class, s.
    pub duration_s: f64,
    /// Open-loop settle before the classes start, s.
    pub settle_s: f64,
    /// First fault episode, s after the loop starts (the controller must be `Running` by then).
    pub window_start_s: f64,
    /// Fault-free time between episodes, s (longer than the supervisor's recovery time).
    pub episode_gap_s: f64,
    pub seed: u64,
    /// The classes to run (default: all).
    pub classes: Vec<FaultClass>,
    /// The rig (default: the built-in one); the campaign runs its design.
    #[serde(skip)]
    pub rig: RotorSpec,
    /// The design to run, already checked to be the rig's (`--design`, [`crate::sil::design_in`]); `None`: the
    /// rig's own, derived or cached.
    #[serde(skip)]
    pub design: Option<std::sync::Arc<reduced_model::design::Design>>,
}

impl Default for CampaignSettings {
    fn default() -> Self {
        CampaignSettings {
            speed_rpm: 1000.0,
            law: LawKind::FeedbackLinearization,
            duration_s: 0.5,
            settle_s: 0.2,
            window_start_s: 0.05,
            episode_gap_s: 0.04,
            seed: 1,
            classes: FaultClass::ALL.to_vec(),
            rig: RotorSpec::default(),
            design: None,
        }
    }
}

/// One row of the campaign table (exactly the reported keys).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FaultRow {
    pub fault: String,
    pub injected: u64,
    pub detected: u64,
    pub detection_delay_periods_max: Option<u64>,
    pub failsafe_latency_periods_max: Option<u64>,
    pub out_of_range_commands: u64,
    pub panics: u64,
    /// Periods in which the controller was `Running` although more than `watchdog_periods` periods had brought
    /// it no accepted frame (a frozen command). Zero in every row, or the row is not `recovered`.
    pub frozen_command_periods: u64,
    /// Over the episodes that left `Running`: the most periods from the fault's end (see `recovered`) to
    /// `Running` again; `null` when none left.
    pub recovery_periods_max: Option<u64>,
    pub recovered: bool,
    pub radius_um_max: f64,
    /// The action the class calls for, and the one the run shows (the strongest over its episodes).
    pub expected: inject::Action,
    pub seen: inject::Action,
    /// `seen` is what `expected` asks (for an undetectable class: anything; it is reported, not judged).
    pub as_expected: bool,
    /// Largest disc radius over the last 10 % of the run (after the last episode and its recovery), um, and
    /// whether it is within 5 % of the no-fault run's (`null` without a `none` row to compare with).
    pub radius_end_um: f64,
    pub orbit_back: Option<bool>,
    /// What the controller cannot see of this class, when something.
    pub limitation: Option<&'static str>,
    /// Periods inside the episodes, after the first detection, in which the law drove the coil (`Running`) with
    /// the fault still present: 0 for a class answered by the safe current for as long as it lasts.
    pub law_with_fault_periods: u64,
}

/// What happened in one episode (for the tests and the JSON's `episodes`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Episode {
    pub fault: String,
    /// First period and length, periods.
    pub start: u64,
    pub len: u64,
    pub detected: bool,
    /// Fault flags reported during the episode (and 2 periods after), as the raw bit set.
    pub flags: u16,
    pub entered_fault: bool,
    /// The controller left `Running` (fault or reboot).
    pub left_running: bool,
    /// Periods from the episode's start to the first flag or leaving `Running`.
    pub detection_delay_periods: Option<u64>,
    pub failsafe_latency_periods: Option<u64>,
    /// Periods from the fault's end (the episode's last faulty period, plus the time the measurements need to show the
    /// fault gone, see [`clear_delay_periods`]) to `Running` again (`None` if it never left or never returned).
    /// For a reply class: periods from the first valid reply after the episode to the driver following the
    /// controller's command.
    pub recovery_periods: Option<u64>,
    /// The class damages the replies: `detected`, the delay, the latency and the recovery are the coil driver's.
    pub reply_path: bool,
    /// The coil driver's command watchdog tripped during the episode (or 2 periods after).
    pub driver_timed_out: bool,
    /// Reply classes whose episode took the controller out of `Running` (its actuator check sees a coil the driver
    /// holds at the safe current against the law's commands): periods from the episode's end to `Running` again,
    /// before the next episode starts (`None`: not back by then, or never left).
    pub controller_back_periods: Option<u64>,
}

/// The campaign result.
#[derive(Debug, Clone, Serialize)]
pub struct Campaign {
    pub settings: CampaignSettings,
    pub control_period_s: f64,
    pub safe_current_a: f32,
    pub recovery_frames: u32,
    pub watchdog_periods: u32,
    pub max_missing_frames: u32,
    /// The coil driver's command timeout (`actuator.command_timeout_periods`).
    pub command_timeout_periods: u32,
    pub rows: Vec<FaultRow>,
    pub episodes: Vec<Episode>,
    /// The design the controller ran.
    pub design: reduced_model::design::DesignSummary,
    /// Sampled link traffic `(request, reply)` of every class (not reported; seeds the fuzz corpora).
    #[serde(skip)]
    pub traffic: Vec<(Vec<u8>, Vec<u8>)>,
    /// Each class's run period by period (`--out`'s timelines).
    #[serde(skip)]
    pub timelines: Vec<outputs::Timeline>,
}

/// The controller's answer in one period, as the host decoded it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PeriodLog {
    mode: Option<Mode>,
    faults: Faults,
    /// The controller's command, as it sent it.
    command_a: Option<f32>,
    /// A valid actuator frame reached the coil driver (the reply classes drop or damage them).
    delivered: bool,
    /// The controller accepted this period's frame (its reply echoes the frame's `seq`, not as stale).
    accepted: bool,
    radius_m: f64,
}

/// Traffic samples kept per class.
const TRAFFIC_SAMPLES_PER_CLASS: usize = 16;

/// The commander of the campaign: faults around the in-process controller.
struct FaultCommander {
    class: FaultClass,
    scn: Scenario,
    law: LawKind,
    link: Link,
    episodes: Vec<(u64, u64)>,
    sensors: SensorFaults,
    /// Damages the sensor frames of the link classes or the actuator frames of the reply classes.
    injector: LinkInjector,
    config_bytes: Vec<u8>,
    resend_config: bool,
    /// The sender's counters (restarts, wraps, rogue frames of the counter classes).
    counters: SenderCounters,
    i_max_a: f32,
    tx: [u8; FRAME_MAX],
    rx: Vec<u8>,
    log: Vec<PeriodLog>,
    panics: u64,
    out_of_range: u64,
    /// A sample of the bytes exchanged (request, reply), for seeding the fuzz corpora.
    traffic: Vec<(Vec<u8>, Vec<u8>)>,
    /// Share of the coil's turns carrying its current this period ([`FaultClass::CoilShort`]).
    field_share: f64,
}

/// The default controller behind the in-process transport.
type Link = InProcess<{ controller_core::MAX_STATES }, { controller_core::MAX_RULES }>;

/// A default controller configured over the link with `config_bytes` (an encoded config frame).
/// Also returns the controller's answer.
fn configured_controller(scn: &Scenario, config_bytes: &[u8]) -> Result<(Link, Vec<u8>), SilError> {
    let mut link = InProcess::new(default_controller(scn)?);
    let mut reply = Vec::new();
    link.exchange(config_bytes, &mut reply)?;
    Ok((link, reply))
}

/// The actuator frames of one period's reply bytes, as a receiver decodes them.
struct Decoded {
    /// The last frame that decoded.
    last: Option<ActuatorFrame>,
    /// Decoded frames whose command is not finite or outside `[0, i_max_a]`.
    out_of_range: u64,
    /// A decoded frame runs another law than the one under test.
    other_law: bool,
    /// A decoded frame answers the sensor frame `seq` as accepted (echoes it, not as stale).
    accepted: bool,
    /// The flags of every decoded frame (a stale frame's answer comes before the period's own).
    faults: Faults,
}

fn decode_replies(bytes: &[u8], i_max_a: f32, law: LawKind, seq: u32) -> Decoded {
    let mut d = Decoded { last: None, out_of_range: 0, other_law: false, accepted: false, faults: Faults::NONE };
    for f in bytes.split_inclusive(|&b| b == 0) {
        if let Ok(a) = decode_actuator(f) {
            d.faults = d.faults | a.faults;
            d.accepted |= a.sensor_seq == seq && !a.faults.contains(Faults::STALE);
            let c = a.current_cmd_a;
            if !(c.is_finite() && (0.0..=i_max_a).contains(&c)) {
                d.out_of_range += 1;
            }
            d.other_law |= a.law != law;
            d.last = Some(a);
        }
    }
    d
}

impl FaultCommander {
    fn new(class: FaultClass, scn: &Scenario, law: LawKind, episodes: Vec<(u64, u64)>) -> Result<Self, SilError> {
        let config_bytes = config_frame_bytes(scn, law)?;
        let (link, answer) = configured_controller(scn, &config_bytes)?;
        let starts: Vec<u64> = episodes.iter().map(|e| e.0).collect();
        let period_us = (scn.settings.control_period_s * 1e6).round() as u64;
        Ok(FaultCommander {
            class,
            law,
            link,
            episodes,
            sensors: SensorFaults::new(class, &scn.settings.sensors, scn.settings.seed, scn.settings.control_period_s),
            injector: LinkInjector::new(class, scn.settings.seed),
            counters: SenderCounters::new(class, &starts, period_us),
            traffic: vec![(config_bytes.clone(), answer)],
            field_share: 1.0,
            config_bytes,
            resend_config: false,
            i_max_a: scn.settings.actuator.i_max_a as f32,
            tx: [0; FRAME_MAX],
            rx: Vec::with_capacity(4 * FRAME_MAX),
            log: Vec::new(),
            panics: 0,
            out_of_range: 0,
            scn: scn.clone(),
        })
    }

    /// Whether period `k` is inside an episode, and whether it is the episode's first period.
    fn active(&self, k: u64) -> (bool, bool) {
        self.episodes.iter().find(|(s, l)| (*s..s + l).contains(&k)).map_or((false, false), |(s, _)| (true, *s == k))
    }

    /// One controller period under `catch_unwind`: the request bytes, or the periodic tick when none arrive.
    fn exchange(&mut self, request: &[u8]) -> Result<(), SilError> {
        let (link, rx) = (&mut self.link, &mut self.rx);
        let r = catch_unwind(AssertUnwindSafe(|| -> Result<(), SilError> {
            if request.is_empty() {
                let a = link.controller.tick();
                let mut out = [0u8; FRAME_MAX];
                let n = DefaultController::encode_reply(&Reply::Actuator(a), &mut out)
                    .map_err(|e| SilError::Transport(format!("encoding the reply: {e:?}")))?;
                rx.extend_from_slice(&out[..n]);
                Ok(())
            } else {
                link.exchange(request, rx)
            }
        }));
        match r {
            Ok(r) => r,
            Err(_) => {
                self.panics += 1;
                Ok(())
            }
        }
    }
}

impl Commander<Plant> for FaultCommander {
    fn command_a(&mut self, m: &Measurement, plant: &Plant) -> Result<Option<f64>, SilError> {
        let k = u64::from(m.seq);
        let (active, first) = self.active(k);
        if self.class == FaultClass::ControllerReset && first {
            // power-on reset: a fresh controller; the host configures it again when it sees the default law
            self.link = InProcess::new(default_controller(&self.scn)?);
        }
        let meas = if self.class.is_link() { *m } else { self.sensors.apply(m, active) };
        let (frame, rogue) = self.counters.apply(self.class, &sensor_frame(&meas), first);
        let mut request = if std::mem::take(&mut self.resend_config) { self.config_bytes.clone() } else { Vec::new() };
        if let Some(r) = rogue {
            let n = encode_sensor(&r, &mut self.tx).map_err(|e| SilError::Transport(format!("rogue frame: {e:?}")))?;
            request.extend_from_slice(&self.tx[..n]);
        }
        let n = encode_sensor(&frame, &mut self.tx).map_err(|e| SilError::Transport(format!("sensor frame: {e:?}")))?;
        if self.class.is_link() {
            request.extend(self.injector.deliver(&self.tx[..n], active));
        } else {
            request.extend_from_slice(&self.tx[..n]);
        }
        self.rx.clear();
        self.exchange(&request)?;
        // what the controller answered (the host reads it: law check, log) ...
        let sent = decode_replies(&self.rx, self.i_max_a, self.law, frame.seq);
        self.out_of_range += sent.out_of_range;
        self.resend_config |= sent.other_law;
        // ... and what of it reaches the coil driver: a reply class damages each frame on the way
        let (damaged, driven) = if self.class.is_reply() {
            let reply: Vec<u8> =
                self.rx.split_inclusive(|&b| b == 0).flat_map(|f| self.injector.deliver(f, active)).collect();
            let d = decode_replies(&reply, self.i_max_a, self.law, frame.seq);
            // a damaged frame that still decoded would carry a command nobody sent: counted where it lands
            self.out_of_range += d.out_of_range;
            (Some(reply), d.last)
        } else {
            (None, sent.last)
        };
        // sample the traffic as the receivers saw it: the first periods of each episode (damaged frames) and every
        // 500th period
        if self.traffic.len() < TRAFFIC_SAMPLES_PER_CLASS && (first || k % 500 == 0) {
            self.traffic.push((request.clone(), damaged.unwrap_or_else(|| self.rx.clone())));
        }
        let last = sent.last;
        let xy = plant.disc_xy_m();
        self.log.push(PeriodLog {
            mode: last.map(|a| a.mode),
            faults: sent.faults,
            command_a: last.map(|a| a.current_cmd_a),
            delivered: driven.is_some(),
            accepted: sent.accepted,
            radius_m: xy[0].hypot(xy[1]),
        });
        if self.class == FaultClass::ActuatorNotFollowing && active {
            // open coil: the current decays to zero whatever was commanded
            return Ok(Some(0.0));
        }
        self.field_share = if self.class == FaultClass::CoilShort && active { inject::COIL_SHORT_SHARE } else { 1.0 };
        if self.class == FaultClass::BrownOut && active {
            return Ok(driven.map(|a| f64::from(a.current_cmd_a).min(inject::BROWN_OUT_A)));
        }
        Ok(driven.map(|a| f64::from(a.current_cmd_a)))
    }

    fn coil_field_share(&self) -> f64 {
        self.field_share
    }
}

/// The campaign's scenario: the rig at `speed_rpm` with its sensors, actuator, period and design.
pub fn scenario(s: &CampaignSettings) -> Result<Scenario, SilError> {
    // every period recorded (`LoopSettings::new`): the judges index the trace by period; the full-state laws are
    // not run here
    let design = match &s.design {
        Some(d) => d.clone(),
        None => crate::sil::design_for(&s.rig)?,
    };
    let scn = Scenario::constant_speed_with(s.rig.clone(), s.speed_rpm, s.duration_s, s.seed, s.settle_s, design)?;
    Ok(Scenario { full_modes: None, ..scn })
}

/// The period in which the controller could first know about episode `(start, len)` of `class`; `detected_at`:
/// the first period it reported the episode.
fn evidence_period(class: FaultClass, start: u64, len: u64, detected_at: Option<u64>, sup: &SupervisorConfig) -> u64 {
    let watchdog = u64::from(sup.watchdog_periods);
    match class {
        // nothing usable arrives: the next delivered frame shows the gap, or the watchdog expires
        FaultClass::LostFrames | FaultClass::CorruptedFrames | FaultClass::TruncatedFrames => {
            (start + len).min(start + watchdog)
        }
        FaultClass::LinkSilence => start + watchdog,
        FaultClass::ControllerReset | FaultClass::DuplicatedFrames | FaultClass::ReorderedFrames => start,
        // the restarted counters are believed once `resync_frames` consistent frames have come
        FaultClass::SenderRestart => start + u64::from(sup.resync_frames) - 1,
        // value faults: when the supervisor's rules see them (a frozen reading is only frozen after some repeats)
        _ => detected_at.unwrap_or(start),
    }
}

/// Periods after an episode's end until the fault is gone from the measurements: an open coil that closes again
/// (or a supply back from a brown-out) needs its current back within `current_tracking_a` of the (safe) command,
/// `coil_lag ln(gap / margin)` later; every other class is gone at once.
fn clear_delay_periods(class: FaultClass, sup: &SupervisorConfig, coil_lag_s: f64, period_s: f64) -> u64 {
    match class {
        // an open coil (from 0 A) or a browned-out supply (from its cap) back on the safe command: the coil's
        // first-order lag closes the gap to within the tracking margin
        FaultClass::ActuatorNotFollowing | FaultClass::BrownOut => {
            let from_a = if class == FaultClass::BrownOut { inject::BROWN_OUT_A } else { 0.0 };
            let gap_a = (f64::from(sup.safe_current_a) - from_a).max(0.0);
            let ratio = gap_a / f64::from(sup.current_tracking_a).max(1e-6);
            (coil_lag_s * ratio.max(1.0).ln() / period_s).ceil() as u64
        }
        // the restarted counters are no base until `resync_frames` of them agree; the last one re-synchronises
        FaultClass::SenderRestart => u64::from(sup.resync_frames) - 1,
        _ => 0,
    }
}

/// The first period of `range` in which the driver's watchdog had tripped.
fn driver_tripped_in(trace: &Trace, range: std::ops::Range<u64>) -> Option<u64> {
    range.into_iter().find(|&k| trace.command_timed_out.get(k as usize).copied().unwrap_or(false))
}

/// What the controller reported during episode `(start, len)` and the 2 periods after, as an [`Episode`] whose
/// judged fields (detection, delay, latency, recovery) are still empty.
fn reported(class: FaultClass, log: &[PeriodLog], trace: &Trace, start: u64, len: u64) -> Episode {
    let look = (start..start + len + 3).filter_map(|k| log.get(k as usize));
    let flags = look.clone().fold(Faults::NONE, |acc, p| acc | p.faults);
    Episode {
        fault: class.name(),
        start,
        len,
        detected: false,
        flags: flags.0,
        entered_fault: look.clone().any(|p| p.mode == Some(Mode::Fault)),
        left_running: look.clone().any(|p| p.mode != Some(Mode::Running)),
        detection_delay_periods: None,
        failsafe_latency_periods: None,
        recovery_periods: None,
        reply_path: class.is_reply(),
        driver_timed_out: driver_tripped_in(trace, start..start + len + 3).is_some(),
        controller_back_periods: None,
    }
}

/// The strongest action the episodes show: the safe current (the controller left `Running` and commanded it, or
/// the driver's watchdog did), else a refusal (`STALE` or `DECODE`), else any flag, else none.
fn seen_action(episodes: &[Episode]) -> inject::Action {
    use inject::Action;
    let refusal = Faults::STALE.0 | Faults::DECODE.0;
    // on the reply path the driver acts first; the controller's own fault follows from the coil it then sees
    if episodes.iter().any(|e| e.reply_path && e.driver_timed_out) {
        Action::DriverSafeCurrent
    } else if episodes.iter().any(|e| e.left_running && e.failsafe_latency_periods.is_some()) {
        Action::SafeCurrent
    } else if episodes.iter().any(|e| e.flags & refusal != 0) {
        Action::Refuse
    } else if episodes.iter().any(|e| e.flags != 0) {
        Action::Flagged
    } else {
        Action::None
    }
}

/// The episodes of a supervisor-judged class (every class but the reply ones).
fn judge(
    class: FaultClass,
    log: &[PeriodLog],
    trace: &Trace,
    episodes: &[(u64, u64)],
    sup: &SupervisorConfig,
    clear_delay: u64,
) -> Vec<Episode> {
    let mode_at = |k: u64| log.get(k as usize).and_then(|p| p.mode);
    episodes
        .iter()
        .map(|&(start, len)| {
            let end = start + len; // first period after the episode
            let e = reported(class, log, trace, start, len);
            let detected_at = (start..end + 3)
                .find(|&k| log.get(k as usize).is_some_and(|p| !p.faults.is_empty() || p.mode != Some(Mode::Running)));
            let left_running = e.left_running;
            let safe = sup.safe_current_a;
            let failsafe_latency_periods = if left_running {
                let from = evidence_period(class, start, len, detected_at, sup);
                (start..log.len() as u64)
                    .find(|&k| {
                        let p = &log[k as usize];
                        p.mode.is_some_and(|m| m != Mode::Running) && p.command_a == Some(safe)
                    })
                    .map(|k| k.saturating_sub(from))
            } else {
                None
            };
            let recovery_periods = if left_running {
                let cleared = end + clear_delay;
                (cleared..log.len() as u64).find(|&k| mode_at(k) == Some(Mode::Running)).map(|k| k - (cleared - 1))
            } else {
                None
            };
            Episode {
                detected: e.flags != 0 || left_running,
                detection_delay_periods: detected_at.map(|k| k - start),
                failsafe_latency_periods,
                recovery_periods,
                ..e
            }
        })
        .collect()
}

/// The episodes of a reply class, judged on the coil driver (see the module doc). `timeout`: the driver's
/// `command_timeout_periods`; `safe_a`: the supervisor's safe current, which the driver's must equal. `trace` has
/// one sample per period.
fn judge_reply(
    class: FaultClass,
    log: &[PeriodLog],
    trace: &Trace,
    episodes: &[(u64, u64)],
    timeout: u64,
    safe_a: f64,
) -> Vec<Episode> {
    let n = log.len().min(trace.len()) as u64;
    episodes
        .iter()
        .enumerate()
        .map(|(i, &(start, len))| {
            let end = start + len; // the first period whose reply is not damaged
            let next = episodes.get(i + 1).map_or(n, |e| e.0.min(n));
            let e = reported(class, log, trace, start, len);
            let tripped_at = driver_tripped_in(trace, start..end + 3);
            // the deadline: `timeout` periods after the last reply the driver got before the episode
            let deadline = (0..start).rev().find(|&k| log[k as usize].delivered).map_or(timeout - 1, |l| l + timeout);
            let failsafe_latency_periods = tripped_at
                .and_then(|_| (deadline..n).find(|&k| trace.command_a[k as usize] == safe_a).map(|k| k - deadline));
            // following the controller again: the coil command is the one the controller sent in that period
            let recovery_periods = (end..n)
                .find(|&k| log[k as usize].command_a.map(f64::from) == Some(trace.command_a[k as usize]))
                .map(|k| k - end);
            let controller_back_periods = if e.left_running {
                (end..next).find(|&k| log[k as usize].mode == Some(Mode::Running)).map(|k| k - end)
            } else {
                None
            };
            Episode {
                detected: tripped_at.is_some(),
                detection_delay_periods: tripped_at.map(|k| k - start),
                failsafe_latency_periods,
                recovery_periods,
                controller_back_periods,
                ..e
            }
        })
        .collect()
}

/// Periods in `Running` with more than `watchdog` periods since the last accepted frame: the law's command left on
/// the coil without fresh measurements.
fn frozen_command_periods(log: &[PeriodLog], watchdog: u32) -> u64 {
    let mut idle = 0u32;
    let mut frozen = 0;
    for p in log {
        idle = if p.accepted { 0 } else { idle.saturating_add(1) };
        if idle > watchdog && p.mode == Some(Mode::Running) {
            frozen += 1;
        }
    }
    frozen
}

/// Whether an episode's recovery follows the supervisor's rule (see the module doc).
pub fn recovery_follows_rule(e: &Episode, recovery_frames: u32) -> bool {
    if e.reply_path {
        // the driver follows the controller within 1 period of the first valid reply, and a controller that left
        // `Running` is back before the next episode
        return e.recovery_periods.is_some_and(|p| p <= 1) && (!e.left_running || e.controller_back_periods.is_some());
    }
    let r = u64::from(recovery_frames);
    match (e.left_running, e.recovery_periods) {
        (true, Some(p)) => (r.saturating_sub(1)..=r + 2).contains(&p),
        (true, None) => false,
        // never left Running: nothing to recover from
        (false, _) => true,
    }
}

/// Runs every class of `s.classes` (in parallel) from one settled plant.
pub fn run_campaign(s: &CampaignSettings) -> Result<Campaign, SilError> {
    let scn = scenario(s)?;
    let prep = scn.prepare()?;
    let period = scn.settings.control_period_s;
    let start = (s.window_start_s / period).round() as u64;
    let gap = (s.episode_gap_s / period).round() as u64;
    let sup = SupervisorConfig { i_max_a: scn.settings.actuator.i_max_a as f32, ..supervisor_config(&scn) };
    type ClassResult = (FaultRow, Vec<Episode>, Vec<(Vec<u8>, Vec<u8>)>, outputs::Timeline);
    let results: Vec<Result<ClassResult, SilError>> = s
        .classes
        .par_iter()
        .map(|&class| {
            let at = |(s0, l): (u64, u64)| if class.from_boot() { (0, start + l) } else { (start + s0, l) };
            let episodes: Vec<(u64, u64)> = class.episodes(gap).into_iter().map(at).collect();
            let mut plant = prep.plant.clone();
            let mut cmd = FaultCommander::new(class, &scn, s.law, episodes.clone())?;
            let run = run_loop(&mut plant, &mut cmd, &scn.settings, 0.0)?;
            if let Some(&(s0, l)) = episodes.last() {
                if s0 + l + 2 >= cmd.log.len() as u64 {
                    return Err(SilError::invalid("duration_s", s.duration_s, "a run longer than the last episode"));
                }
            }
            let judged = if class.is_reply() {
                let a = &scn.settings.actuator;
                judge_reply(
                    class,
                    &cmd.log,
                    &run.trace,
                    &episodes,
                    u64::from(a.command_timeout_periods),
                    f64::from(sup.safe_current_a),
                )
            } else {
                let clear = clear_delay_periods(class, &sup, scn.settings.actuator.coil_lag_s, period);
                judge(class, &cmd.log, &run.trace, &episodes, &sup, clear)
            };
            let frozen = frozen_command_periods(&cmd.log, sup.watchdog_periods);
            let seen = seen_action(&judged);
            let expected = class.expected();
            // frame and counter classes leave good frames between the bad ones: the law may drive on those
            let law_with_fault_periods: u64 = if class.harmful_while_present() {
                judged
                    .iter()
                    .map(|e| {
                        let from = e.start + e.detection_delay_periods.unwrap_or(e.len);
                        (from..e.start + e.len)
                            .filter(|&k| cmd.log.get(k as usize).is_some_and(|p| p.mode == Some(Mode::Running)))
                            .count() as u64
                    })
                    .sum()
            } else {
                0
            };
            let tail = cmd.log.len() - cmd.log.len() / 10;
            let row = FaultRow {
                expected,
                seen,
                as_expected: expected == inject::Action::Undetectable
                    || (seen == expected && (expected != inject::Action::SafeCurrent || law_with_fault_periods == 0)),
                law_with_fault_periods,
                radius_end_um: cmd.log.iter().skip(tail).map(|p| p.radius_m).fold(0.0, f64::max) * 1e6,
                orbit_back: None,
                limitation: class.limitation(),
                fault: class.name(),
                injected: episodes.len() as u64,
                detected: judged.iter().filter(|e| e.detected).count() as u64,
                detection_delay_periods_max: judged.iter().filter_map(|e| e.detection_delay_periods).max(),
                failsafe_latency_periods_max: judged.iter().filter_map(|e| e.failsafe_latency_periods).max(),
                out_of_range_commands: cmd.out_of_range,
                panics: cmd.panics,
                frozen_command_periods: frozen,
                recovery_periods_max: judged.iter().filter(|e| e.left_running).filter_map(|e| e.recovery_periods).max(),
                recovered: judged.iter().all(|e| recovery_follows_rule(e, sup.recovery_frames))
                    && frozen == 0
                    && cmd.log.last().and_then(|p| p.mode) == Some(Mode::Running),
                radius_um_max: cmd.log.iter().skip(start as usize).map(|p| p.radius_m).fold(0.0, f64::max) * 1e6,
            };
            let n = cmd.log.len().min(run.trace.len());
            let timeline = outputs::Timeline {
                class: class.name(),
                time_s: (0..n).map(|k| k as f64 * period).collect(),
                radius_um: cmd.log[..n].iter().map(|p| p.radius_m * 1e6).collect(),
                command_a: run.trace.command_a[..n].to_vec(),
                mode_code: cmd.log[..n].iter().map(|p| p.mode.map_or(f64::NAN, |m| f64::from(m as u8))).collect(),
                fault_flags: cmd.log[..n].iter().map(|p| p.faults.0).collect(),
                episodes_s: episodes.iter().map(|&(s0, l)| (s0 as f64 * period, (s0 + l) as f64 * period)).collect(),
            };
            Ok((row, judged, std::mem::take(&mut cmd.traffic), timeline))
        })
        .collect();
    let mut rows = Vec::new();
    let mut episodes = Vec::new();
    let mut traffic = Vec::new();
    let mut timelines = Vec::new();
    for r in results {
        let (row, e, t, tl) = r?;
        rows.push(row);
        episodes.extend(e);
        traffic.extend(t);
        timelines.push(tl);
    }
    // recovered also means the orbit is back: within 5 % of the no-fault run's at the end
    if let Some(r0) = rows.iter().find(|r| r.fault == FaultClass::None.name()).map(|r| r.radius_end_um) {
        for r in &mut rows {
            let back = (r.radius_end_um - r0).abs() <= 0.05 * r0;
            r.orbit_back = Some(back);
            r.recovered &= back;
        }
    }
    Ok(Campaign {
        settings: s.clone(),
        control_period_s: period,
        safe_current_a: sup.safe_current_a,
        recovery_frames: sup.recovery_frames,
        watchdog_periods: sup.watchdog_periods,
        max_missing_frames: sup.max_missing_frames,
        command_timeout_periods: scn.settings.actuator.command_timeout_periods,
        rows,
        episodes,
        design: scn.design.summary.clone(),
        traffic,
        timelines,
    })
}

impl Campaign {
    /// A human-readable table of the rows.
    pub fn table(&self) -> String {
        let mut s = format!(
            "fault campaign at {} rpm, law {:?}, {} s per class, safe current {} A, recovery {} frames, \
             driver command timeout {} periods\n",
            self.settings.speed_rpm,
            self.settings.law,
            self.settings.duration_s,
            self.safe_current_a,
            self.recovery_frames,
            self.command_timeout_periods
        );
        s.push_str(&format!(
            "{:<24} {:>8} {:>8} {:>7} {:>9} {:>6} {:>6} {:>6} {:>9} {:>10} {:>10} {:>8}  {:<12} {:<12} {}\n",
            "fault",
            "injected",
            "detected",
            "delay",
            "latency",
            "oor",
            "panics",
            "frozen",
            "recovered",
            "r_max_um",
            "r_end_um",
            "law_flt",
            "expected",
            "seen",
            "verdict"
        ));
        let opt = |v: Option<u64>| v.map_or("-".to_string(), |v| v.to_string());
        for r in &self.rows {
            let verdict = match (r.as_expected, r.expected) {
                (true, inject::Action::Undetectable) => "not judged (see limitations)",
                (true, _) => "as expected",
                (false, _) => "NOT as expected",
            };
            s.push_str(&format!(
                "{:<24} {:>8} {:>8} {:>7} {:>9} {:>6} {:>6} {:>6} {:>9} {:>10.1} {:>10.1} {:>8}  {:<12} {:<12} {}\n",
                r.fault,
                r.injected,
                r.detected,
                opt(r.detection_delay_periods_max),
                opt(r.failsafe_latency_periods_max),
                r.out_of_range_commands,
                r.panics,
                r.frozen_command_periods,
                r.recovered,
                r.radius_um_max,
                r.radius_end_um,
                r.law_with_fault_periods,
                r.expected.name(),
                r.seen.name(),
                verdict
            ));
        }
        s.push_str(
            "law_flt: periods in Running inside an episode after its detection (the law driving with the fault \
             present); a safe-current class is as expected only with 0.\nlimitations:\n",
        );
        for r in self.rows.iter().filter(|r| r.limitation.is_some()) {
            s.push_str(&format!("  {}: {}\n", r.fault, r.limitation.unwrap_or_default()));
        }
        s
    }
}
