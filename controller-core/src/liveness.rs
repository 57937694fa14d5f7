//! The controller's liveness oracle, shared by the property test (`cargo test -p controller-core`) and the fuzz
//! target `liveness` (`cargo xtask fuzz`): whatever came before, a live sender brings the law back, and a sender
//! that stops delivering new frames never leaves the law's last command on the coil.
//!
//! Bytes are read as a script of periods: ticks (nothing arrived), frames of a live sender (a rotor on a 100 um
//! orbit, its coil following the commands), restarts and wraps of that sender's counters, replays of its earlier
//! frames, CRC-valid frames with adversarial counters and values, and garbage bytes between periods. After every
//! period the oracle checks:
//!
//! - the command is finite and in `[0, I_max]`;
//! - once more than `watchdog_periods` periods in a row brought no accepted frame, the command is the safe current
//!   and the mode is not `Running` (no frozen command);
//!
//! and after the script, `recovery_frames + resync_frames + MARGIN` consecutive live frames give `Running`.
//!
//! Only sensor frames and ticks are scripted: configuration frames change the safe current and the law on
//! purpose, which the oracle would have to follow.

use crate::protocol::{encode_sensor, SensorFrame, FRAME_MAX};
use crate::supervisor::{Faults, Mode};
use crate::Controller;

/// Live frames allowed beyond `recovery_frames + resync_frames` before a missing `Running` is a violation.
pub const MARGIN: u32 = 3;
/// Longest script read from the bytes, events.
pub const MAX_EVENTS: usize = 4000;

/// Orbit of the live sender: radius at the disc (the damper sees half), m, and its whirl speed, rad/s.
const ORBIT_M: f32 = 100e-6;
const SPEED_RAD_S: f32 = 104.719_76;
/// Live frames kept for replays.
const HISTORY: usize = 16;

/// The configuration the oracle runs: the default with `law`, and the cross-check off. The cross-check judges the
/// probes against the model, and this sender's orbit is no trajectory of it; the counters and timing are what the
/// oracle is about. The cross-check's own recovery is the fault campaign's (host-sim `faults`, the full plant:
/// every class back to `Running` once it ends) and the supervisor's unit tests'.
pub fn oracle_config(law: crate::law::LawKind) -> crate::ControllerConfig {
    let mut cfg = crate::ControllerConfig { law, ..Default::default() };
    cfg.supervisor.cross_check_ratio_max = 0.0;
    cfg
}

/// What went wrong, with the period it happened in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Violation {
    /// A command outside `[0, I_max]` or not finite.
    CommandOutOfRange { period: u32, command_a: f32 },
    /// No frame accepted for `idle` periods, yet the coil gets `command_a` in `mode`.
    FrozenCommand { period: u32, idle: u32, command_a: f32, mode: Mode },
    /// `frames` consecutive live frames did not bring `Running` back.
    NoRecovery { frames: u32, mode: Mode },
}

/// The live sender: consecutive counters and a continuous orbit.
#[derive(Debug, Clone, Copy)]
struct Sender {
    seq: u32,
    time_us: u64,
    period_us: u64,
    /// Frames sent so far (the orbit's phase; continuous across counter restarts, as the rotor is).
    k: u32,
}

impl Sender {
    fn next(&mut self, coil_current_a: f32) -> SensorFrame {
        let t = self.k as f32 * self.period_us as f32 * 1e-6;
        let (s, c) = libm::sincosf(SPEED_RAD_S * t);
        let f = SensorFrame {
            seq: self.seq,
            time_us: self.time_us,
            probes_m: [ORBIT_M * c, ORBIT_M * s, 0.5 * ORBIT_M * c, 0.5 * ORBIT_M * s],
            coil_current_a,
            speed_rad_s: SPEED_RAD_S,
            keyphasor_phase_rad: libm::fmodf(SPEED_RAD_S * t, core::f32::consts::TAU),
        };
        self.seq = self.seq.wrapping_add(1);
        self.time_us = self.time_us.wrapping_add(self.period_us);
        self.k = self.k.wrapping_add(1);
        f
    }
}

/// Reads the script's bytes in order; past the end every read is 0.
struct Script<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Script<'_> {
    fn done(&self) -> bool {
        self.at >= self.bytes.len()
    }
    fn u8(&mut self) -> u8 {
        let b = self.bytes.get(self.at).copied().unwrap_or(0);
        self.at += 1;
        b
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
    }
    fn u64(&mut self) -> u64 {
        u64::from(self.u32()) | u64::from(self.u32()) << 32
    }
    /// A value of `live` or one of the values a broken or hostile sender produces.
    fn f32_near(&mut self, live: f32) -> f32 {
        match self.u8() % 8 {
            0 => f32::NAN,
            1 => f32::INFINITY,
            2 => -live,
            3 => 0.0,
            4 => f32::from_bits(self.u32()),
            5 => live * (1.0 + (self.u8() as f32 - 128.0) / 1024.0),
            _ => live,
        }
    }
}

/// The controller under a script, with the oracle's bookkeeping.
pub struct Harness<'c, const N: usize, const R: usize> {
    ctl: &'c mut Controller<N, R>,
    sender: Sender,
    history: [Option<SensorFrame>; HISTORY],
    period: u32,
    idle: u32,
    last_cmd_a: f32,
    safe_a: f32,
    i_max_a: f32,
    watchdog: u32,
    recovery: u32,
    out: [u8; FRAME_MAX],
}

impl<'c, const N: usize, const R: usize> Harness<'c, N, R> {
    /// A harness around `ctl` (any state); the live sender starts at `seq`, `time_us`.
    pub fn new(ctl: &'c mut Controller<N, R>, seq: u32, time_us: u64) -> Self {
        let s = ctl.config().supervisor;
        let period_us = u64::from(s.frame_period_us);
        let last_cmd_a = ctl.last_command_a();
        Harness {
            sender: Sender { seq, time_us, period_us, k: 0 },
            history: [None; HISTORY],
            period: 0,
            idle: 0,
            last_cmd_a,
            safe_a: s.safe_current_a,
            i_max_a: ctl.config().map.i_max_a,
            watchdog: s.watchdog_periods,
            recovery: s.recovery_frames + s.resync_frames + MARGIN,
            out: [0; FRAME_MAX],
            ctl,
        }
    }

    /// One period with `frame` (or none), then the per-period oracle.
    fn period(&mut self, frame: Option<&SensorFrame>) -> Result<(), Violation> {
        let a = match frame {
            Some(f) => self.ctl.step_period(f),
            None => self.ctl.tick(),
        };
        self.period = self.period.wrapping_add(1);
        let accepted = frame.is_some_and(|f| a.sensor_seq == f.seq && !a.faults.contains(Faults::STALE));
        self.idle = if accepted { 0 } else { self.idle.saturating_add(1) };
        let c = a.current_cmd_a;
        if !(c.is_finite() && (0.0..=self.i_max_a).contains(&c)) {
            return Err(Violation::CommandOutOfRange { period: self.period, command_a: c });
        }
        if self.idle > self.watchdog && (c != self.safe_a || a.mode == Mode::Running) {
            return Err(Violation::FrozenCommand { period: self.period, idle: self.idle, command_a: c, mode: a.mode });
        }
        self.last_cmd_a = c;
        Ok(())
    }

    fn live(&mut self) -> Result<(), Violation> {
        let f = self.sender.next(self.last_cmd_a);
        self.history.rotate_right(1);
        if let Some(slot) = self.history.first_mut() {
            *slot = Some(f);
        }
        self.period(Some(&f))
    }

    /// Runs the script in `bytes` (at most [`MAX_EVENTS`] events).
    pub fn run(&mut self, bytes: &[u8]) -> Result<(), Violation> {
        let mut s = Script { bytes, at: 0 };
        let mut events = 0;
        while !s.done() && events < MAX_EVENTS {
            events += 1;
            match s.u8() % 10 {
                0 => self.period(None)?,
                // the live sender, several periods at once (a run of good frames)
                1..=3 => {
                    for _ in 0..=s.u8() % 64 {
                        self.live()?;
                    }
                }
                // the sender restarts (counters from 0), jumps, or runs up to its wrap points
                4 => {
                    let (seq, time_us) = match s.u8() % 4 {
                        0 => (0, 0),
                        1 => (s.u32(), s.u64()),
                        2 => (u32::MAX - u32::from(s.u8()), u64::MAX - u64::from(s.u8()) * self.sender.period_us),
                        _ => (self.sender.seq.wrapping_add(s.u32() % 64), self.sender.time_us),
                    };
                    self.sender.seq = seq;
                    self.sender.time_us = time_us;
                }
                // an earlier live frame again (duplicate, reorder, replay)
                5 => {
                    let back = usize::from(s.u8()) % HISTORY;
                    let f = self.history.get(back).copied().flatten();
                    self.period(f.as_ref())?;
                }
                // a CRC-valid frame with hostile counters and values
                6 | 7 => {
                    let live = self.sender;
                    let seq = match s.u8() % 5 {
                        0 => live.seq.wrapping_add(u32::from(s.u8() % 8)),
                        1 => live.seq.wrapping_add(u32::MAX / 2),
                        2 => live.seq.wrapping_sub(1 + u32::from(s.u8())),
                        3 => s.u32(),
                        _ => live.seq,
                    };
                    let time_us = match s.u8() % 6 {
                        0 => u64::MAX,
                        1 => live.time_us.wrapping_add(1 << 40),
                        2 => s.u64(),
                        3 => 0,
                        4 => live.time_us.wrapping_add(u64::from(s.u8())),
                        _ => live.time_us,
                    };
                    let mut probe = [ORBIT_M, 0.0, 0.5 * ORBIT_M, 0.0];
                    for p in &mut probe {
                        *p = s.f32_near(*p);
                    }
                    let f = SensorFrame {
                        seq,
                        time_us,
                        probes_m: probe,
                        coil_current_a: s.f32_near(self.last_cmd_a),
                        speed_rad_s: s.f32_near(SPEED_RAD_S),
                        keyphasor_phase_rad: s.f32_near(1.0),
                    };
                    self.period(Some(&f))?;
                }
                // bytes that are no frame arrive between periods (or the encoded frame, cut short)
                8 => {
                    let f = self.sender;
                    let frame = SensorFrame {
                        seq: f.seq,
                        time_us: f.time_us,
                        probes_m: [0.0; 4],
                        coil_current_a: 0.0,
                        speed_rad_s: 0.0,
                        keyphasor_phase_rad: 0.0,
                    };
                    let n = encode_sensor(&frame, &mut self.out).unwrap_or(0);
                    let cut = usize::from(s.u8()) % n.max(1);
                    let mut bytes = self.out;
                    if let Some(b) = bytes.get_mut(cut) {
                        *b ^= s.u8() | 1;
                    }
                    let _ = self.ctl.handle_bytes(bytes.get(..n).unwrap_or_default());
                }
                // silence: several periods without anything
                _ => {
                    for _ in 0..=s.u8() % 32 {
                        self.period(None)?;
                    }
                }
            }
        }
        Ok(())
    }

    /// Live frames until `Running`; a violation when `recovery_frames + resync_frames + MARGIN` are not enough.
    /// Returns the frames it took.
    pub fn recover(&mut self) -> Result<u32, Violation> {
        for n in 1..=self.recovery {
            self.live()?;
            if self.ctl.mode() == Mode::Running {
                return Ok(n);
            }
        }
        Err(Violation::NoRecovery { frames: self.recovery, mode: self.ctl.mode() })
    }
}

/// Runs `bytes` as a script on `ctl`, then the recovery; the frames the recovery took.
pub fn check<const N: usize, const R: usize>(ctl: &mut Controller<N, R>, bytes: &[u8]) -> Result<u32, Violation> {
    let mut h = Harness::new(ctl, 0, 1);
    h.run(bytes)?;
    h.recover()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fuzzy::TsModel;
    use crate::generated::rotor_default::{DEFAULT_MODEL, STATES};
    use crate::generated::ts_default::{DEFAULT_TS, RULES};
    use crate::law::LawKind;
    use crate::model::ReducedModel;
    use crate::ControllerConfig;
    use proptest::prelude::*;

    fn controller(law: LawKind) -> Controller<STATES, RULES> {
        let model = ReducedModel::from_data(&DEFAULT_MODEL).unwrap();
        let ts = TsModel::from_data(&DEFAULT_TS).unwrap();
        Controller::new(model, ts, oracle_config(law)).unwrap()
    }

    /// Live frames until the controller has left `Running` and come back: `(frames to leave, frames to return)`,
    /// counted from the first; `None` if it never left within 1000 frames or never came back.
    fn back_after<const N: usize, const R: usize>(h: &mut Harness<'_, N, R>) -> Option<(u32, u32)> {
        let mut left = None;
        for n in 1..=1000 {
            h.live().unwrap();
            match (left, h.ctl.mode()) {
                (None, m) if m != Mode::Running => left = Some(n),
                (Some(l), Mode::Running) => return Some((l, n)),
                _ => {}
            }
        }
        None
    }

    /// The cases of the lockout report, each as a script: every one must recover within the rule.
    #[test]
    fn the_reported_lockouts_recover_within_the_rule() {
        let cfg = ControllerConfig::default().supervisor;
        let rule = cfg.recovery_frames + cfg.resync_frames;
        // (live frames of uptime before the event, the event) -> frames to Running afterwards
        let mut ctl = controller(LawKind::FeedbackLinearization);
        let mut h = Harness::new(&mut ctl, 0, 1);
        for _ in 0..10_000 {
            h.live().unwrap();
        }
        assert_eq!(h.ctl.mode(), Mode::Running);
        // sender restart after 10 000 periods of uptime: counters back to 0
        h.sender.seq = 0;
        h.sender.time_us = 0;
        assert_eq!(back_after(&mut h), Some((cfg.resync_frames, rule)), "restart: resync, then recovery");
        // one rogue frame of each kind, in Running: each is stale and changes nothing
        let live = h.sender;
        let rogue = [
            (live.seq, u64::MAX, [ORBIT_M; 4]),
            (live.seq.wrapping_add(u32::MAX / 2), live.time_us, [ORBIT_M; 4]),
            (live.seq.wrapping_add(u32::MAX / 2), live.time_us, [f32::NAN; 4]),
            (live.seq, live.time_us.wrapping_add(1 << 40), [f32::NAN; 4]),
        ];
        for (seq, time_us, probes_m) in rogue {
            let f = SensorFrame {
                seq,
                time_us,
                probes_m,
                coil_current_a: 1.0,
                speed_rad_s: SPEED_RAD_S,
                keyphasor_phase_rad: 0.0,
            };
            h.period(Some(&f)).unwrap();
            assert_eq!(h.ctl.mode(), Mode::Running, "a rogue frame {seq} / {time_us} left Running");
            h.live().unwrap();
            assert_eq!(h.ctl.mode(), Mode::Running);
        }
        // counters just below both wrap points, run across them: no event at all
        h.sender.seq = u32::MAX - 100;
        h.sender.time_us = u64::MAX - 100 * 100;
        assert_eq!(back_after(&mut h), Some((cfg.resync_frames, rule)), "the jump to the wrap points is a restart");
        for _ in 0..500 {
            h.live().unwrap();
            assert_eq!(h.ctl.mode(), Mode::Running, "across the wrap");
        }
    }

    /// A sender stuck on one frame (a frozen time base) or on old counters ends in the safe current within the
    /// watchdog time, and stays there.
    #[test]
    fn a_sender_on_stale_counters_ends_in_the_safe_current() {
        let mut ctl = controller(LawKind::OnOff);
        let safe = ctl.config().supervisor.safe_current_a;
        let w = ctl.config().supervisor.watchdog_periods;
        let mut h = Harness::new(&mut ctl, 0, 1);
        for _ in 0..300 {
            h.live().unwrap();
        }
        let frozen = h.history[0].unwrap();
        let mut dead = frozen;
        dead.probes_m = [f32::NAN; 4];
        for k in 1..=2000u32 {
            // the same counters with a dead ADC behind them
            let a = h.ctl.step_period(&dead);
            if k > w {
                assert_eq!((a.current_cmd_a, a.mode), (safe, Mode::Fault), "period {k}");
            }
        }
        h.recover().unwrap();
        let _ = frozen;
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// Any script, any law: the per-period oracle holds, and the live sender brings `Running` back within the
        /// rule.
        #[test]
        fn liveness_after_any_script(law in 0usize..LawKind::ALL.len(),
                                     script in proptest::collection::vec(any::<u8>(), 0..600)) {
            let mut ctl = controller(LawKind::ALL[law]);
            let r = check(&mut ctl, &script);
            prop_assert!(r.is_ok(), "{:?}", r);
        }
    }
}
