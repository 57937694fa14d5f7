//! What each fault class does to the loop, and when (its schedule of episodes).
//!
//! Sensor classes rewrite the digitised measurement before the sensor frame is assembled (what a broken probe, ADC
//! or keyphasor input would hand the firmware); link classes act on the encoded sensor frames on their way to the
//! controller; reply classes do the same damage to the encoded actuator frames on their way from the controller to
//! the coil driver (one [`LinkInjector`] for both directions, see [`FaultClass::frame_damage`]); `controller-reset`
//! replaces the controller by a freshly booted one; `actuator-not-following` opens the coil circuit, so the coil
//! current stays at zero whatever the controller commands.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::sil::run::Measurement;
use crate::sil::sensors::{SensorChain, SensorSettings};
use crate::sil::transport::LinkFaults;
use controller_core::protocol::SensorFrame;

/// The fault classes of the campaign, one at a time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum FaultClass {
    /// Reference run, nothing injected.
    None,
    /// The disc-x probe signal is lost: the ADC input floats to 0 V (reads 0 m).
    ProbeDropout,
    /// The disc-x reading freezes at its last value (stuck ADC code or frozen driver).
    StuckProbe,
    /// The disc-x probe is driven past its linear range: the reading sits on the measurement chain's rail.
    ProbeSaturation,
    /// The disc-y reading is NaN in odd periods and +inf in even ones (a broken conversion).
    NonFinite,
    /// 100 um RMS noise on all four probes (an interference burst).
    NoiseBurst,
    /// No keyphasor pulses: the firmware reports speed 0 and phase 0 (its capture timeout).
    KeyphasorLoss,
    /// Bursts of consecutive sensor frames lost, of lengths 1..=20.
    LostFrames,
    /// Every sensor frame delivered twice.
    DuplicatedFrames,
    /// Each frame delayed by one period and delivered after its successor.
    ReorderedFrames,
    /// One bit flipped in each sensor frame.
    CorruptedFrames,
    /// Each sensor frame cut short (the link lost its tail), terminator kept.
    TruncatedFrames,
    /// No sensor frame at all arrives (cable pulled) for 100 ms.
    LinkSilence,
    /// The controller reboots: a fresh controller, configured again by the host.
    ControllerReset,
    /// The coil circuit is open: the current stays 0 A whatever the command.
    ActuatorNotFollowing,
    /// Bursts of consecutive actuator frames (controller -> coil driver) lost, of lengths 1..=20.
    LostReplies,
    /// One bit flipped in each actuator frame.
    CorruptedReplies,
    /// Each actuator frame cut short, terminator kept.
    TruncatedReplies,
    /// No actuator frame at all reaches the coil driver for 30 ms.
    ReplySilence,
    /// The sender (plant side) restarts after 10 s of uptime: its `seq` and `time_us` start again at 0, with no
    /// gap in the frames.
    SenderRestart,
    /// One CRC-valid frame with hostile counters arrives before the period's own: `time_us = u64::MAX`,
    /// `seq + 2^31 - 1`, the same with NaN probes, the next period's `seq` 2^40 us in the future.
    RogueFrame,
    /// The sender's counters start just below their wrap points: `seq` wraps through 0 in the first episode,
    /// `time_us` in the second. A wrap is no fault: nothing is to be detected, the law must keep running.
    TimeWrap,
    /// The disc-x probe's offset drifts at 1 mm/s (200 um after 0.2 s): a loosening probe mount or a thermal drift.
    ProbeOffsetDrift,
    /// Both disc probes read 10 % high (a gain step: a changed target material or a replaced driver).
    ProbeGainStep,
    /// The disc-x probe's gain drifts down at 50 %/s (-10 % after 0.2 s).
    ProbeGainDrift,
    /// The disc x and y channels are swapped (a miswired connector after service).
    ChannelSwap,
    /// The disc x and y channels are swapped from power-on until the episode's end (a rig wired wrongly from the
    /// start): there is no onset to jump at.
    ChannelSwapFromBoot,
    /// Two keyphasor pulses per revolution (a second mark or a noisy edge): the speed reads twice the true one.
    KeyphasorDoublePulse,
    /// The coil supply browns out: the coil current cannot exceed [`BROWN_OUT_A`] whatever the command.
    BrownOut,
    /// Shorted turns in the coil: the driver still regulates the current it measures (the current sense reads
    /// the command), but only [`COIL_SHORT_SHARE`] of the turns carry it to the gap, so the field and the
    /// viscosity follow half the current.
    CoilShort,
}

/// Share of the coil's turns left carrying the current in [`FaultClass::CoilShort`].
pub const COIL_SHORT_SHARE: f64 = 0.5;

/// The coil current a brown-out allows, A (below the default 1 A safe current).
pub const BROWN_OUT_A: f64 = 0.6;

impl FaultClass {
    /// Every class, the reference first.
    pub const ALL: [FaultClass; 30] = [
        FaultClass::None,
        FaultClass::ProbeDropout,
        FaultClass::StuckProbe,
        FaultClass::ProbeSaturation,
        FaultClass::NonFinite,
        FaultClass::NoiseBurst,
        FaultClass::KeyphasorLoss,
        FaultClass::LostFrames,
        FaultClass::DuplicatedFrames,
        FaultClass::ReorderedFrames,
        FaultClass::CorruptedFrames,
        FaultClass::TruncatedFrames,
        FaultClass::LinkSilence,
        FaultClass::ControllerReset,
        FaultClass::ActuatorNotFollowing,
        FaultClass::LostReplies,
        FaultClass::CorruptedReplies,
        FaultClass::TruncatedReplies,
        FaultClass::ReplySilence,
        FaultClass::SenderRestart,
        FaultClass::RogueFrame,
        FaultClass::TimeWrap,
        FaultClass::ProbeOffsetDrift,
        FaultClass::ProbeGainStep,
        FaultClass::ProbeGainDrift,
        FaultClass::ChannelSwap,
        FaultClass::ChannelSwapFromBoot,
        FaultClass::KeyphasorDoublePulse,
        FaultClass::BrownOut,
        FaultClass::CoilShort,
    ];

    /// The name used in reports (`probe-dropout`, ...).
    pub fn name(self) -> String {
        serde_json::to_value(self).ok().and_then(|v| v.as_str().map(str::to_string)).unwrap_or_default()
    }

    /// The episodes (first period, length in periods) of this class, relative to the start of the fault window:
    /// placed one after the other with `gap` fault-free periods in between. `gap` must exceed the supervisor's
    /// recovery time, so each episode is judged on its own.
    pub fn episodes(self, gap: u64) -> Vec<(u64, u64)> {
        let lens: &[u64] = match self {
            FaultClass::None => &[],
            // frame-level faults: burst lengths straddling the supervisor's tolerances (gap, watchdog)
            FaultClass::LostFrames => &[1, 2, 3, 4, 6, 10, 20],
            FaultClass::CorruptedFrames | FaultClass::TruncatedFrames => &[1, 3, 5, 15],
            FaultClass::DuplicatedFrames | FaultClass::ReorderedFrames => &[50, 500],
            FaultClass::LinkSilence => &[1000],
            // reply faults: the same bursts, and 9 and 10 around the driver's default 10-period command timeout
            FaultClass::LostReplies => &[1, 2, 3, 4, 6, 9, 10, 20],
            FaultClass::CorruptedReplies | FaultClass::TruncatedReplies => &[1, 3, 5, 9, 10, 15],
            // 30 ms at the campaign's 100 us period
            FaultClass::ReplySilence => &[300],
            FaultClass::ControllerReset => &[1],
            // counter events: each is one instant (a restart, a rogue frame, a wrap)
            FaultClass::SenderRestart => &[1, 1, 1],
            FaultClass::RogueFrame => &[1; ROGUE_KINDS],
            FaultClass::TimeWrap => &[1, 1],
            // from power-on through the fault window's start and 2000 periods more
            FaultClass::ChannelSwapFromBoot => &[2000],
            // value faults: a short episode and one of several revolutions (a revolution is 600 periods at
            // 1000 rpm and 100 us)
            _ => &[100, 2000],
        };
        let mut at = 0;
        lens.iter()
            .map(|&l| {
                let e = (at, l);
                at += l + gap;
                e
            })
            .collect()
    }

    /// The action the class calls for: what the supervisor's rules (or the coil driver's watchdog) must do.
    pub fn expected(self) -> Action {
        match self {
            FaultClass::None | FaultClass::TimeWrap => Action::None,
            FaultClass::DuplicatedFrames | FaultClass::ReorderedFrames | FaultClass::RogueFrame => Action::Refuse,
            FaultClass::LostReplies
            | FaultClass::CorruptedReplies
            | FaultClass::TruncatedReplies
            | FaultClass::ReplySilence => Action::DriverSafeCurrent,
            FaultClass::ProbeGainStep | FaultClass::ProbeGainDrift | FaultClass::CoilShort => Action::Undetectable,
            _ => Action::SafeCurrent,
        }
    }

    /// The action of the class's longest episode (a frame burst longer than the watchdog calls for the safe
    /// current, its short ones only for refusals). Why the controller cannot see a class it is not expected to act
    /// on, or what of a class stays invisible.
    pub fn limitation(self) -> Option<&'static str> {
        Some(match self {
            FaultClass::ProbeOffsetDrift => {
                "too slow for the probe-jump bound; the cross-check sees it once the offset is about 15 % of the orbit \
                 (~40 um at 1 mm/s), so the short episode (10 um) passes as a moved orbit centre"
            }
            FaultClass::ProbeGainStep | FaultClass::ProbeGainDrift => {
                "a 10 % gain error leaves an observer innovation of ~5 % of the orbit, inside the cross-check's 15 % \
                 bound (the reduced model's own error and noise give 1-3 %): not observable against the model"
            }
            FaultClass::ChannelSwap => {
                "seen at its onset (a jump); after the recovery count the cross-check keeps the law off while the swap \
                 lasts (its innovation is 30-90 % of the orbit)"
            }
            FaultClass::ChannelSwapFromBoot => {
                "no onset to see: the cross-check never passes, so the law never takes over; the first judged block \
                 after each observer restart refuses it"
            }
            FaultClass::BrownOut => {
                "the safe current is above what the supply gives: the coil sits at the brown-out current, reported as a \
                 current fault, not as the highest current available"
            }
            FaultClass::CoilShort => {
                "the driver regulates the current it measures and nothing senses the coil's voltage or flux: half the \
                 field changes only the damping, whose force error leaves an innovation inside the cross-check's \
                 bound; the orbit grows while it lasts (a law with orbit feedback, limit, answers with more current)"
            }
            FaultClass::LostFrames => "bursts up to max_missing_frames are tolerated by design",
            FaultClass::CorruptedFrames | FaultClass::TruncatedFrames => {
                "each bad frame is refused (DECODE); a burst as long as the watchdog (the 15-frame episode) ends in \
                 the safe current, which is the action expected of the class"
            }
            _ => return None,
        })
    }

    /// Every faulty period of the class carries harmful data (a bad reading or a coil that does not follow), so the
    /// law must not drive while it lasts; frame and counter classes leave good frames between the bad ones.
    pub fn harmful_while_present(self) -> bool {
        !(self.is_link()
            || self.is_reply()
            || matches!(
                self,
                FaultClass::None
                    | FaultClass::ControllerReset
                    | FaultClass::SenderRestart
                    | FaultClass::RogueFrame
                    | FaultClass::TimeWrap
            ))
    }

    /// The class is present from power-on: its one episode starts at the first period, not in the fault window.
    pub fn from_boot(self) -> bool {
        self == FaultClass::ChannelSwapFromBoot
    }

    /// The class damages the sensor frames (host -> controller).
    pub fn is_link(self) -> bool {
        matches!(
            self,
            FaultClass::LostFrames
                | FaultClass::DuplicatedFrames
                | FaultClass::ReorderedFrames
                | FaultClass::CorruptedFrames
                | FaultClass::TruncatedFrames
                | FaultClass::LinkSilence
        )
    }

    /// The class damages the actuator frames (controller -> coil driver).
    pub fn is_reply(self) -> bool {
        matches!(
            self,
            FaultClass::LostReplies
                | FaultClass::CorruptedReplies
                | FaultClass::TruncatedReplies
                | FaultClass::ReplySilence
        )
    }

    /// What a link or reply class does to each frame, named by the sensor-link class that does it: a reply class
    /// damages the actuator frames the way its twin damages the sensor frames. Every other class is its own.
    pub fn frame_damage(self) -> FaultClass {
        match self {
            FaultClass::LostReplies => FaultClass::LostFrames,
            FaultClass::CorruptedReplies => FaultClass::CorruptedFrames,
            FaultClass::TruncatedReplies => FaultClass::TruncatedFrames,
            FaultClass::ReplySilence => FaultClass::LinkSilence,
            c => c,
        }
    }
}

/// What the loop does about a fault (expected per class, seen per run).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Action {
    /// The controller leaves `Running` and commands the safe current.
    SafeCurrent,
    /// The frame is refused with its reason (`STALE`, `DECODE`); the law keeps running on the good frames.
    Refuse,
    /// The coil driver's command watchdog applies the safe current.
    DriverSafeCurrent,
    /// A fault flag is reported, nothing else.
    Flagged,
    /// Nothing happens (the right answer to a counter wrap).
    None,
    /// Expected only: nothing the controller can see (see [`FaultClass::limitation`]).
    Undetectable,
}

impl Action {
    pub fn name(self) -> &'static str {
        match self {
            Action::SafeCurrent => "safe-current",
            Action::Refuse => "refuse",
            Action::DriverSafeCurrent => "driver-safe",
            Action::Flagged => "flagged",
            Action::None => "none",
            Action::Undetectable => "undetectable",
        }
    }
}

/// The kinds of rogue frame, one per episode of [`FaultClass::RogueFrame`].
pub const ROGUE_KINDS: usize = 4;

/// The sender's counters as the counter classes make them: offsets added (wrapping) to the period's `seq` and
/// `time_us`, and the rogue frame of an episode.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SenderCounters {
    seq_offset: u32,
    time_offset_us: u64,
    episode: usize,
}

impl SenderCounters {
    /// The counters of `class` for a run whose episodes start at `starts` (periods) with `period_us` per period:
    /// a restart class starts with 10 s of uptime; the wrap class starts below the wrap points so that `seq`
    /// wraps at the first episode and `time_us` at the second.
    pub fn new(class: FaultClass, starts: &[u64], period_us: u64) -> Self {
        let mut c = SenderCounters::default();
        match class {
            FaultClass::SenderRestart => {
                c.seq_offset = 100_000;
                c.time_offset_us = 100_000 * period_us;
            }
            FaultClass::TimeWrap => {
                let at = |i: usize| starts.get(i).copied().unwrap_or(0);
                c.seq_offset = 0u32.wrapping_sub(at(0) as u32);
                c.time_offset_us = 0u64.wrapping_sub(at(1) * period_us);
            }
            _ => {}
        }
        c
    }

    /// The frame the sender puts on the link for `f` (the period's frame with the plain counters); `first`: the
    /// first period of an episode, where a restart takes effect. Returns it and the rogue frame to send before it.
    pub fn apply(&mut self, class: FaultClass, f: &SensorFrame, first: bool) -> (SensorFrame, Option<SensorFrame>) {
        if class == FaultClass::SenderRestart && first {
            self.seq_offset = 0u32.wrapping_sub(f.seq);
            self.time_offset_us = 0u64.wrapping_sub(f.time_us);
        }
        let out = SensorFrame {
            seq: f.seq.wrapping_add(self.seq_offset),
            time_us: f.time_us.wrapping_add(self.time_offset_us),
            ..*f
        };
        let rogue = (class == FaultClass::RogueFrame && first).then(|| {
            let kind = self.episode % ROGUE_KINDS;
            self.episode += 1;
            let half = u32::MAX / 2;
            match kind {
                0 => SensorFrame { time_us: u64::MAX, ..out },
                1 => SensorFrame { seq: out.seq.wrapping_add(half), ..out },
                2 => SensorFrame { seq: out.seq.wrapping_add(half), probes_m: [f32::NAN; 4], ..out },
                _ => SensorFrame { seq: out.seq.wrapping_add(1), time_us: out.time_us.wrapping_add(1 << 40), ..out },
            }
        });
        (out, rogue)
    }
}

/// Rewrites measurements for the sensor classes.
#[derive(Debug, Clone)]
pub struct SensorFaults {
    class: FaultClass,
    rng: ChaCha8Rng,
    held: Option<f64>,
    /// What the measurement chain reads with the probe far past its range.
    rail_m: f64,
    noise_rms_m: f64,
    period_s: f64,
    /// Periods into the current episode (the drifts grow with it).
    k: u64,
}

/// Offset drift rate of [`FaultClass::ProbeOffsetDrift`], m/s.
pub const OFFSET_DRIFT_M_S: f64 = 1e-3;
/// Gain of [`FaultClass::ProbeGainStep`].
pub const GAIN_STEP: f64 = 1.10;
/// Gain drift rate of [`FaultClass::ProbeGainDrift`], 1/s.
pub const GAIN_DRIFT_PER_S: f64 = -0.5;

impl SensorFaults {
    pub fn new(class: FaultClass, sensors: &SensorSettings, seed: u64, period_s: f64) -> Self {
        let rail_m = SensorChain::new(SensorSettings { probe_noise_rms_m: 0.0, ..*sensors }, 0)
            .map(|mut c| c.probes_m([1.0, 1.0], [1.0, 1.0])[0])
            .unwrap_or(sensors.probe_range_m);
        SensorFaults {
            class,
            rng: ChaCha8Rng::seed_from_u64(seed),
            held: None,
            rail_m,
            noise_rms_m: 100e-6,
            period_s,
            k: 0,
        }
    }

    /// The measurement the firmware would see in period `m.seq` (`active`: inside an episode).
    pub fn apply(&mut self, m: &Measurement, active: bool) -> Measurement {
        let mut out = *m;
        if !active {
            self.held = None;
            self.k = 0;
            return out;
        }
        let t_s = self.k as f64 * self.period_s;
        self.k += 1;
        match self.class {
            FaultClass::ProbeDropout => out.probes_m[0] = 0.0,
            FaultClass::StuckProbe => out.probes_m[0] = *self.held.get_or_insert(m.probes_m[0]),
            FaultClass::ProbeSaturation => out.probes_m[0] = self.rail_m,
            FaultClass::NonFinite => out.probes_m[1] = if m.seq % 2 == 1 { f64::NAN } else { f64::INFINITY },
            FaultClass::NoiseBurst => {
                for p in &mut out.probes_m {
                    // sum of 12 uniforms: a cheap, bounded near-Gaussian with unit variance
                    let g: f64 = (0..12).map(|_| self.rng.random::<f64>()).sum::<f64>() - 6.0;
                    *p += g * self.noise_rms_m;
                }
            }
            FaultClass::KeyphasorLoss => {
                out.speed_rad_s = 0.0;
                out.phase_rad = 0.0;
            }
            FaultClass::ProbeOffsetDrift => out.probes_m[0] += OFFSET_DRIFT_M_S * t_s,
            FaultClass::ProbeGainStep => {
                out.probes_m[0] *= GAIN_STEP;
                out.probes_m[1] *= GAIN_STEP;
            }
            FaultClass::ProbeGainDrift => out.probes_m[0] *= 1.0 + GAIN_DRIFT_PER_S * t_s,
            FaultClass::ChannelSwap | FaultClass::ChannelSwapFromBoot => out.probes_m.swap(0, 1),
            FaultClass::KeyphasorDoublePulse => {
                out.speed_rad_s *= 2.0;
                out.phase_rad = (2.0 * m.phase_rad).rem_euclid(std::f64::consts::TAU);
            }
            _ => {}
        }
        out
    }
}

/// Rewrites the encoded frame of one period for the link classes (sensor frames) and the reply classes (actuator
/// frames); returns the bytes to deliver.
#[derive(Debug, Clone)]
pub struct LinkInjector {
    class: FaultClass,
    rng: ChaCha8Rng,
    delayed: Option<Vec<u8>>,
}

impl LinkInjector {
    pub fn new(class: FaultClass, seed: u64) -> Self {
        LinkInjector { class: class.frame_damage(), rng: ChaCha8Rng::seed_from_u64(seed ^ 0x5eed), delayed: None }
    }

    /// `frame`: this period's encoded frame (terminator included).
    pub fn deliver(&mut self, frame: &[u8], active: bool) -> Vec<u8> {
        let mut out = Vec::with_capacity(2 * frame.len());
        // a frame held back by a reordering episode goes out after this period's frame
        let late = self.delayed.take();
        if !active {
            out.extend_from_slice(frame);
            out.extend(late.iter().flatten());
            return out;
        }
        match self.class {
            FaultClass::LostFrames | FaultClass::LinkSilence => {}
            FaultClass::DuplicatedFrames => {
                out.extend_from_slice(frame);
                out.extend_from_slice(frame);
            }
            FaultClass::ReorderedFrames => match &late {
                Some(prev) => {
                    out.extend_from_slice(frame);
                    out.extend_from_slice(prev);
                }
                None => self.delayed = Some(frame.to_vec()),
            },
            FaultClass::CorruptedFrames => {
                let mut f = frame.to_vec();
                LinkFaults::corrupt(&mut f, self.rng.random());
                out.extend_from_slice(&f);
            }
            FaultClass::TruncatedFrames => {
                let body = frame.len().saturating_sub(1).max(1);
                let keep = self.rng.random_range(0..body);
                out.extend_from_slice(&frame[..keep]);
                out.push(0);
            }
            _ => out.extend_from_slice(frame),
        }
        if self.class != FaultClass::ReorderedFrames {
            out.extend(late.iter().flatten());
        }
        out
    }
}
