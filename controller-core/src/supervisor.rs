//! Supervisor: decides, each period, whether the law may drive the coil or the safe current applies, and why.
//!
//! Rules (the paper is silent on all of this; these are ours):
//! - Every sensor frame is checked: all values finite, probes within `probe_range_m`, speed in
//!   `[0, speed_max_rad_s]`, coil current in `[-current_margin_a, i_max + current_margin_a]`. A frame failing any
//!   check is not used and puts the controller in [`Mode::Fault`].
//! - Freshness (which frames are new; see also [`SupervisorConfig::resync_frames`]): the *reference* is the
//!   `(seq, time_us)` of the last frame that passed every check; a refused frame never moves it. With `p` the
//!   periods since the reference (ticks and refused frames), a frame is *in sequence* when its `seq` lies
//!   1..=`p + 1 + max_missing_frames` after the reference's, after every in-sequence frame seen since, and its
//!   `time_us` advances on the reference's by more than 0 and at most `4 seq-steps x frame_period_us`. Both
//!   counters are compared wrapping (`seq` at 2^32, `time_us` at 2^64), so a wrap is no event. In-sequence frames
//!   get every check below; more than `max_missing_frames` frames missing between two in-sequence frames is a
//!   fault (the observer predicted through a gap it was not told about). Any other frame is *stale*: dropped and
//!   flagged [`Faults::STALE`], unchecked and unused; it is no fault by itself, and the period's owner runs the
//!   tick for it ([`crate::Controller::step_period`]), so a link that only repeats ends in the watchdog.
//! - Re-synchronisation (a restarted sender, a jump in its counters): `resync_frames` consecutive stale frames that
//!   are consistent with each other (`seq` + 1 each, `time_us` advancing by at most 4 periods) and whose last one
//!   passes the value checks become the new reference: [`Faults::RESYNC`], a fault (the observer restarts), after
//!   which recovery runs as below. A single frame, whatever its `seq` or `time_us`, is stale and moves nothing; so
//!   from any state, `recovery_frames + resync_frames` consecutive good frames of a live sender give `Running`.
//! - Watchdog: each period without an accepted frame is a tick (stale frames do not feed it); more than
//!   `watchdog_periods` consecutive ticks is a fault.
//! - Plausibility (faults a range check cannot see), on frames that passed the checks above:
//!   - *speed*: the reading must be reachable from the last plausible one at `speed_rate_max_rad_s2`, allowing
//!     `speed_tolerance_rad_s` plus one revolution's worth of acceleration (a keyphasor speed changes once per
//!     pulse). A keyphasor that stops reports speed 0 from full speed: [`Faults::SPEED_IMPLAUSIBLE`]. The
//!     speed reference is *confirmed* once the law has taken over (`Running`) and stays so through faults; while
//!     the reading stays implausible against a confirmed speed, that speed is kept, so the fault lasts until the
//!     keyphasor returns (or until enough time has passed for the rotor to have coasted there). An unconfirmed
//!     reference (after boot or a re-synchronisation) is replaced by each reading, flagged when implausible, so a
//!     single wrong speed costs one fault and cannot lock recovery out.
//!   - *probe jump*: the second difference of each probe reading over three consecutive frames may not exceed
//!     `probe_jump_max_m` plus what an orbit of `probe_range_m` at the plausible speed gives (`Omega^2 r dt^2`,
//!     0.14 um at 1000 rpm). A live probe's second difference is its noise (sqrt(6) sigma); a probe that drops
//!     out, or a noise burst, jumps: [`Faults::PROBE_JUMP`]. The readings of a refused frame are not used as a
//!     base, so a reading can trip this check at most 2 frames after the fault ends.
//!   - *stuck probe*: a reading repeated bit for bit in `probe_stuck_frames` consecutive frames while the rotor
//!     turns faster than `probe_stuck_min_speed_rad_s` is frozen ([`Faults::PROBE_STUCK`]): noise alone makes a
//!     16-bit probe channel change code almost every frame, and a turning orbit moves it.
//!   - *actuator*: the measured coil current must lie within the range of the commands of the last
//!     `current_window_periods` periods, widened by `current_tracking_a`. A current driver with a monotone lag
//!     settles inside that range; an open coil, a dead driver or a runaway one leaves it
//!     ([`Faults::ACTUATOR`]). The check starts once the window has filled after boot.
//!   - *cross-check*: the four probes must agree with each other through the model. Over blocks of
//!     `cross_check_block_periods` accepted frames the observer's innovation power (the four channels' squared
//!     innovations summed) must stay within `cross_check_ratio_max^2` of the probes' own power plus
//!     `4 cross_check_floor_m^2` per frame (noise). The model has no offset states, so the probes must read zero
//!     at the model's equilibrium (the bearing centre): a static offset larger than the floor and the ratio allow
//!     is refused like any other disagreement (the law would otherwise hold a wrong radius). A consistent rotor leaves an innovation of 1-2 % of the orbit
//!     (the reduced model's error and the noise); a swapped or mis-wired channel, or an offset drifting away,
//!     leaves one of 30-90 %, which no state of the model explains. The first [`CROSS_CHECK_SETTLE_BLOCKS`] blocks
//!     after the observer restarts are its convergence and are not judged; [`CROSS_CHECK_BAD_BLOCKS`] bad blocks
//!     in a row are [`Faults::CROSS_CHECK`], and the law takes over only after a judged block was good, so a
//!     channel swapped from boot never lets the law drive. A gain error of 10 % on one channel leaves about 5 % and
//!     stays below the bound: it is not observable against the model's own error.
//! - An observer divergence (non-finite estimate) is a fault.
//! - In `Fault` the command is `safe_current_a` (default 1.0 A, passive damping) and the observer is reset.
//! - Recovery: the first good frame after a fault enters [`Mode::Recovering`] (observer re-converging, safe
//!   current still applied); after `recovery_frames` consecutive good frames the law takes over ([`Mode::Running`]).
//!   Any fault during recovery starts it again. Start-up is handled the same way (`Startup` -> `Recovering`).
//! - Status: the actuator frame reports the faults of the current period together with the cause of the last
//!   fault, latched until `Running` is reached again.

use serde::{Deserialize, Serialize};

use crate::protocol::SensorFrame;
use crate::{check_non_negative, check_positive, ParamError};

pub use mrsfd_protocol::{Faults, Mode};

/// Supervisor limits and timing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct SupervisorConfig {
    /// Probe range (+-), m. Default: [`usable_probe_range_m`] of the default chain (1.2453 mm).
    pub probe_range_m: f32,
    /// Highest plausible spin speed, rad/s. Default 1500 rad/s (~14 300 rpm).
    pub speed_max_rad_s: f32,
    /// Largest coil current the driver can produce, A (the actuator's `I_max`).
    pub i_max_a: f32,
    /// Tolerance on the measured coil current outside `[0, I_max]`, A. Default 0.2 A.
    pub current_margin_a: f32,
    /// Current applied on any fault, A. Default 1.0 A.
    pub safe_current_a: f32,
    /// Lowest safe current a configuration may set, A: fixed when the controller is built (config frames change
    /// `safe_current_a` only), so that no frame can make the safe state an undamped one. Default 0.5 A.
    pub safe_current_min_a: f32,
    /// Periods without an accepted frame before the watchdog trips. Default 10 (1 ms at 10 kHz).
    pub watchdog_periods: u32,
    /// Largest tolerated jump in sensor `seq` minus one. Default 3.
    pub max_missing_frames: u32,
    /// Consecutive good frames before the law takes over after a fault or at start-up. Default 200 (20 ms).
    pub recovery_frames: u32,
    /// Largest plausible spin acceleration or deceleration, rad/s^2. Default 300 (~2900 rpm/s).
    pub speed_rate_max_rad_s2: f32,
    /// Tolerance of the speed reading, rad/s (keyphasor jitter). Default 2.
    pub speed_tolerance_rad_s: f32,
    /// Largest second difference of a probe reading beyond the orbit's own, m. Default 10 um (8 sigma of the
    /// second difference of 0.5 um RMS probe noise).
    pub probe_jump_max_m: f32,
    /// Consecutive frames with a bit-identical reading that make a probe stuck; 0 disables. Default 20 (2 ms).
    pub probe_stuck_frames: u32,
    /// The stuck-probe check needs the rotor turning at least this fast, rad/s. Default 10.
    pub probe_stuck_min_speed_rad_s: f32,
    /// Commands the measured coil current is judged against (at most [`CURRENT_WINDOW_MAX`]); 0 disables.
    /// Default 32 periods (3.2 ms, three coil time constants of 1 ms).
    pub current_window_periods: u32,
    /// Margin around the window's command range, A. Default 0.25.
    pub current_tracking_a: f32,
    /// The sender's frame period, us: bounds how far `time_us` may advance per `seq` step. [`crate::Controller`]
    /// sets it from its model's discretisation period. Default 100 (10 kHz).
    pub frame_period_us: u32,
    /// Consecutive mutually consistent stale frames that re-synchronise the reference (a restarted sender),
    /// 2..=64. Default 4.
    pub resync_frames: u32,
    /// Largest RMS innovation of the cross-check as a fraction of the probes' RMS, 0..=1; 0 disables the check.
    /// Default 0.15 (clean runs stay below 0.03, a swapped channel gives 0.3-0.9).
    pub cross_check_ratio_max: f32,
    /// Innovation per probe the cross-check always allows (noise and quantisation), m. Default 5 um (10 sigma of
    /// 0.5 um RMS probe noise): a stopped rotor, whose probes read only noise, passes.
    pub cross_check_floor_m: f32,
    /// Accepted frames per cross-check block, 8..=4096. Default 64: with the two settling blocks the first judged
    /// block ends at frame 192, inside the default 200-frame recovery.
    pub cross_check_block_periods: u32,
}

/// Cross-check blocks after an observer restart that are its convergence, not judged.
pub const CROSS_CHECK_SETTLE_BLOCKS: u32 = 2;
/// Judged cross-check blocks in a row over the bound that make the fault (a single one can be a transient the
/// observer is still following, e.g. a sudden change of unbalance).
pub const CROSS_CHECK_BAD_BLOCKS: u32 = 2;

/// Capacity of the command window of the actuator check.
pub const CURRENT_WINDOW_MAX: usize = 32;

/// The probe range a supervisor can enforce behind a measurement chain, m: the probe's linear range or what the
/// ADC can represent (`adc_full_scale_v / sensitivity_v_per_m`), whichever is smaller, less 2 %. With 7.87 V/mm
/// into +-10 V the ADC saturates at 1.27 mm, inside the probe's 1.5 mm: a check at 1.5 mm could never see a
/// saturated channel, one at 98 % of the rail does.
pub fn usable_probe_range_m(probe_linear_range_m: f32, adc_full_scale_v: f32, sensitivity_v_per_m: f32) -> f32 {
    let adc_m = adc_full_scale_v / libm::fabsf(sensitivity_v_per_m);
    let r = if adc_m < probe_linear_range_m { adc_m } else { probe_linear_range_m };
    0.98 * r
}

/// The default measurement chain: 1.5 mm probes at 7.87 V/mm into a +-10 V converter.
pub const DEFAULT_PROBE_LINEAR_RANGE_M: f32 = 1.5e-3;
/// See [`DEFAULT_PROBE_LINEAR_RANGE_M`].
pub const DEFAULT_PROBE_SENSITIVITY_V_PER_M: f32 = 7870.0;
/// See [`DEFAULT_PROBE_LINEAR_RANGE_M`].
pub const DEFAULT_ADC_FULL_SCALE_V: f32 = 10.0;

impl Default for SupervisorConfig {
    fn default() -> Self {
        SupervisorConfig {
            probe_range_m: usable_probe_range_m(
                DEFAULT_PROBE_LINEAR_RANGE_M,
                DEFAULT_ADC_FULL_SCALE_V,
                DEFAULT_PROBE_SENSITIVITY_V_PER_M,
            ),
            speed_max_rad_s: 1500.0,
            i_max_a: 2.0,
            current_margin_a: 0.2,
            safe_current_a: 1.0,
            safe_current_min_a: 0.5,
            watchdog_periods: 10,
            max_missing_frames: 3,
            recovery_frames: 200,
            speed_rate_max_rad_s2: 300.0,
            speed_tolerance_rad_s: 2.0,
            probe_jump_max_m: 10e-6,
            probe_stuck_frames: 20,
            probe_stuck_min_speed_rad_s: 10.0,
            current_window_periods: CURRENT_WINDOW_MAX as u32,
            current_tracking_a: 0.25,
            frame_period_us: 100,
            resync_frames: 4,
            cross_check_ratio_max: 0.15,
            cross_check_floor_m: 5e-6,
            cross_check_block_periods: 64,
        }
    }
}

impl SupervisorConfig {
    /// Checks every limit; names the first bad field.
    #[inline(never)]
    #[cold]
    pub fn validate(&self) -> Result<(), ParamError> {
        check_positive("probe_range_m", self.probe_range_m)?;
        check_positive("speed_max_rad_s", self.speed_max_rad_s)?;
        check_positive("i_max_a", self.i_max_a)?;
        check_non_negative("current_margin_a", self.current_margin_a)?;
        check_non_negative("safe_current_a", self.safe_current_a)?;
        check_non_negative("safe_current_min_a", self.safe_current_min_a)?;
        if self.safe_current_a > self.i_max_a {
            return Err(ParamError { field: "safe_current_a", expected: "<= i_max_a" });
        }
        if self.safe_current_a < self.safe_current_min_a {
            return Err(ParamError { field: "safe_current_a", expected: ">= safe_current_min_a (the build's floor)" });
        }
        if self.watchdog_periods == 0 {
            return Err(ParamError { field: "watchdog_periods", expected: ">= 1" });
        }
        check_positive("speed_rate_max_rad_s2", self.speed_rate_max_rad_s2)?;
        check_non_negative("speed_tolerance_rad_s", self.speed_tolerance_rad_s)?;
        check_positive("probe_jump_max_m", self.probe_jump_max_m)?;
        check_non_negative("probe_stuck_min_speed_rad_s", self.probe_stuck_min_speed_rad_s)?;
        if self.current_window_periods as usize > CURRENT_WINDOW_MAX {
            return Err(ParamError { field: "current_window_periods", expected: "<= 32 (CURRENT_WINDOW_MAX)" });
        }
        check_non_negative("current_tracking_a", self.current_tracking_a)?;
        if !(1..=1_000_000).contains(&self.frame_period_us) {
            return Err(ParamError { field: "frame_period_us", expected: "1..=1000000" });
        }
        if !(2..=64).contains(&self.resync_frames) {
            return Err(ParamError { field: "resync_frames", expected: "2..=64" });
        }
        if !(0.0..=1.0).contains(&self.cross_check_ratio_max) {
            return Err(ParamError { field: "cross_check_ratio_max", expected: "0..=1 (0 disables)" });
        }
        check_positive("cross_check_floor_m", self.cross_check_floor_m)?;
        if !(8..=4096).contains(&self.cross_check_block_periods) {
            return Err(ParamError { field: "cross_check_block_periods", expected: "8..=4096" });
        }
        Ok(())
    }
}

/// What the supervisor says about one sensor frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Verdict {
    /// Use the frame (observer correction).
    pub accept: bool,
    /// Flags raised by this frame.
    pub faults: Faults,
}

/// The supervisor state machine (see the module doc for the rules).
#[derive(Debug, Clone, PartialEq)]
pub struct Supervisor {
    pub cfg: SupervisorConfig,
    mode: Mode,
    latched: Faults,
    pending: Faults,
    good_run: u32,
    idle_ticks: u32,
    /// `(seq, time_us)` of the last accepted frame: the freshness reference.
    reference: Option<(u32, u64)>,
    /// Periods since the reference (ticks and refused frames).
    since_ref: u32,
    /// `seq` of the newest in-sequence frame (accepted or refused for its values): the base of the gap count.
    newest_seq: u32,
    /// The newest stale frame `(seq, time_us)` and how many consistent stale frames end with it.
    chain: Option<(u32, u64)>,
    chain_len: u32,
    /// Set when a fault was entered and the owner has not yet reset the observer and laws.
    reset_request: bool,
    /// Held in the safe current by the owner (a design upload): good frames count, but the law does not drive.
    held: bool,
    plaus: Plausibility,
    cross: CrossCheck,
}

/// State of the cross-check (see the module doc): the running block and the verdicts since the observer restarted.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct CrossCheck {
    /// Sums over the running block of the four squared innovations and of the four squared readings.
    innovation_m2: f32,
    probes_m2: f32,
    frames: u32,
    blocks: u32,
    bad_in_row: u32,
    /// A judged block since the restart was good: the law may take over.
    passed: bool,
    /// Innovations were fed since the restart (a supervisor used without an observer is not held by the check).
    fed: bool,
}

/// Microseconds to seconds through `u32` (saturating at ~71 min): the M4 converts `u32` to `f32` in one
/// instruction, `u64` only through a library call.
fn micros_to_s(us: u64) -> f32 {
    u32::try_from(us).unwrap_or(u32::MAX) as f32 * 1e-6
}

/// How far `to` lies after `from` on the wrapping 64-bit microsecond clock; `None` when it does not advance (equal,
/// or in the back half of the window: behind).
fn advance_us(from: u64, to: u64) -> Option<u64> {
    let d = to.wrapping_sub(from);
    (d != 0 && d <= u64::MAX / 2).then_some(d)
}

/// The largest time advance accepted for `steps` sequence steps: four periods per step (jitter and a slower
/// sender), not more, so that a far-future `time_us` cannot become the reference.
fn max_advance_us(steps: u32, period_us: u32) -> u64 {
    4 * u64::from(steps) * u64::from(period_us)
}

/// State of the plausibility checks (see the module doc).
#[derive(Debug, Clone, PartialEq, Default)]
struct Plausibility {
    /// Last plausible speed and its frame time, us.
    speed: Option<(f32, u64)>,
    /// The speed reference has been confirmed by reaching `Running` (see the module doc).
    speed_confirmed: bool,
    /// The last two probe readings usable as a base for the jump check (`hist[1]` the newer) and how many.
    hist: [[f32; 4]; 2],
    hist_len: u8,
    /// Frame time of `hist[1]`, us.
    hist_time_us: u64,
    /// The previous frame's readings and how many frames in a row each channel repeated it.
    last_probes: Option<[f32; 4]>,
    repeats: [u32; 4],
    /// Ring of the last commands sent to the coil.
    cmds: [f32; CURRENT_WINDOW_MAX],
    cmd_head: usize,
    cmd_count: usize,
    /// `(lo, hi)` of each [`CMD_BLOCK`] slots of `cmds` as they stand: the default window is the whole ring, and
    /// its bounds from these take a fifth of a scan of all its slots per period (`cargo xtask pil`).
    cmd_blocks: [(f32, f32); CURRENT_WINDOW_MAX / CMD_BLOCK],
}

/// Slots of the command ring per summary block (`Plausibility::cmd_blocks`).
const CMD_BLOCK: usize = 8;
const _: () = assert!(CURRENT_WINDOW_MAX.is_multiple_of(CMD_BLOCK));

impl Plausibility {
    /// Flags of one frame whose values are all finite; `consecutive`: its seq follows the last frame's.
    fn check(&mut self, c: &SupervisorConfig, f: &SensorFrame, consecutive: bool) -> Faults {
        let mut faults = Faults::NONE;
        // Speed reachable from the last plausible one.
        let speed_ok = match self.speed {
            None => true,
            Some((w0, t0_us)) => {
                let elapsed_s = micros_to_s(f.time_us.wrapping_sub(t0_us));
                let floor = if c.probe_stuck_min_speed_rad_s > 1.0 { c.probe_stuck_min_speed_rad_s } else { 1.0 };
                let rev_s = core::f32::consts::TAU / if w0 > floor { w0 } else { floor };
                let allowed = c.speed_tolerance_rad_s + c.speed_rate_max_rad_s2 * (elapsed_s + rev_s);
                libm::fabsf(f.speed_rad_s - w0) <= allowed
            }
        };
        if !speed_ok {
            faults.insert(Faults::SPEED_IMPLAUSIBLE);
        }
        if speed_ok || !self.speed_confirmed {
            self.speed = Some((f.speed_rad_s, f.time_us));
        }
        let w = self.speed.map_or(0.0, |(w, _)| w);
        // Jumps: second difference against noise plus the orbit's own at the plausible speed.
        if !consecutive {
            self.hist_len = 0;
        }
        if self.hist_len == 2 {
            let dt_s = micros_to_s(f.time_us.wrapping_sub(self.hist_time_us));
            let allowed = c.probe_jump_max_m + w * w * c.probe_range_m * dt_s * dt_s;
            let [h0, h1] = self.hist;
            let jumps = f.probes_m.iter().zip(h1.iter().zip(&h0));
            if jumps.into_iter().any(|(x, (x1, x0))| libm::fabsf(x - 2.0 * x1 + x0) > allowed) {
                faults.insert(Faults::PROBE_JUMP);
            }
        }
        // Frozen channels.
        if let Some(last) = self.last_probes {
            for (r, (x, x_last)) in self.repeats.iter_mut().zip(f.probes_m.iter().zip(&last)) {
                *r = if x.to_bits() == x_last.to_bits() { r.saturating_add(1) } else { 0 };
            }
        }
        self.last_probes = Some(f.probes_m);
        let stuck = c.probe_stuck_frames > 0 && self.repeats.iter().any(|&r| r >= c.probe_stuck_frames);
        if stuck && w >= c.probe_stuck_min_speed_rad_s {
            faults.insert(Faults::PROBE_STUCK);
        }
        // Coil current inside the range of the recent commands.
        let n = c.current_window_periods as usize;
        if n > 0 && self.cmd_count >= n {
            // The newest `n` slots of the ring as at most two contiguous slices, in any order: the bounds of a set
            // do not depend on it (and a +0/-0 tie compares equal below), and plain slices need no index
            // arithmetic per element (`get` keeps it panic-free).
            let start = (self.cmd_head + CURRENT_WINDOW_MAX - n.min(CURRENT_WINDOW_MAX)) % CURRENT_WINDOW_MAX;
            let wrapped = (start + n).saturating_sub(CURRENT_WINDOW_MAX);
            let (lo, hi) = if n == CURRENT_WINDOW_MAX {
                bounds_of_bounds(&self.cmd_blocks)
            } else {
                let first = self.cmds.get(start..start + n - wrapped).unwrap_or_default();
                let second = self.cmds.get(..wrapped).unwrap_or_default();
                bounds(second, bounds(first, (f32::INFINITY, f32::NEG_INFINITY)))
            };
            let i = f.coil_current_a;
            if i < lo - c.current_tracking_a || i > hi + c.current_tracking_a {
                faults.insert(Faults::ACTUATOR);
            }
        }
        faults
    }

    /// After the verdict: a refused frame is no base for the jump check; a good one becomes the newest.
    fn remember(&mut self, f: &SensorFrame, good: bool) {
        if good {
            self.hist = [self.hist[1], f.probes_m];
            self.hist_len = (self.hist_len + 1).min(2);
            self.hist_time_us = f.time_us;
        } else {
            self.hist_len = 0;
        }
    }

    /// A new sender: nothing of the old one's readings is a base (the command ring stays: it is ours).
    fn restart(&mut self) {
        *self = Plausibility {
            cmds: self.cmds,
            cmd_head: self.cmd_head,
            cmd_count: self.cmd_count,
            cmd_blocks: self.cmd_blocks,
            ..Default::default()
        };
    }

    fn push_command(&mut self, cmd_a: f32) {
        let mut replaced = None;
        if let Some(slot) = self.cmds.get_mut(self.cmd_head) {
            replaced = Some(*slot);
            *slot = cmd_a;
        }
        let b = self.cmd_head / CMD_BLOCK;
        if let Some(block) = self.cmd_blocks.get_mut(b) {
            let (lo, hi) = *block;
            *block = match replaced {
                // The replaced command was the same one, or neither bound of its block: the block's bounds only
                // widen to the new one (the same values as a scan of its slots).
                Some(old) if old == cmd_a || (lo < old && old < hi) => {
                    (if cmd_a < lo { cmd_a } else { lo }, if cmd_a > hi { cmd_a } else { hi })
                }
                _ => bounds(
                    self.cmds.get(b * CMD_BLOCK..(b + 1) * CMD_BLOCK).unwrap_or_default(),
                    (f32::INFINITY, f32::NEG_INFINITY),
                ),
            };
        }
        self.cmd_head = (self.cmd_head + 1) % CURRENT_WINDOW_MAX;
        self.cmd_count = (self.cmd_count + 1).min(CURRENT_WINDOW_MAX);
    }
}

/// `(lo, hi)` widened to the values of `v`. Not inlined: one copy of the (unrolled) loop for both halves of the ring.
/// Plain comparisons: `f32::min`/`max` become `fminf`/`fmaxf` calls on an FPU without VMINNM (the M4's), and the
/// commands are finite by construction.
#[inline(never)]
fn bounds(v: &[f32], (mut lo, mut hi): (f32, f32)) -> (f32, f32) {
    for &v in v {
        if v < lo {
            lo = v;
        }
        if v > hi {
            hi = v;
        }
    }
    (lo, hi)
}

/// The `(lo, hi)` of the union of the blocks: the same bounds as a scan of their slots (the same set; only which of
/// +0 and -0 stands for a zero may differ, and they compare equal where the bounds are used).
fn bounds_of_bounds(blocks: &[(f32, f32)]) -> (f32, f32) {
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for &(b_lo, b_hi) in blocks {
        if b_lo < lo {
            lo = b_lo;
        }
        if b_hi > hi {
            hi = b_hi;
        }
    }
    (lo, hi)
}

/// How a frame's counters stand against the freshness reference.
#[allow(clippy::enum_variant_names)] // "in sequence" is the rule's own term (module doc), not a stutter
enum Sequence {
    /// A new frame: `lost` frames are missing since the newest in-sequence one; `consecutive`: it directly follows
    /// the reference.
    InSequence { lost: u32, consecutive: bool },
    /// Not new (repeated, late, or from other counters).
    Stale,
    /// The stale frame that completes `resync_frames` consistent ones: the sender restarted.
    Resync,
}

/// The checks each value gets on its own: finite, probes and speed and coil current in range.
fn value_faults(c: &SupervisorConfig, f: &SensorFrame) -> Faults {
    let mut faults = Faults::NONE;
    let values = [f.coil_current_a, f.speed_rad_s, f.keyphasor_phase_rad];
    if !(f.probes_m.iter().chain(values.iter()).all(|v| v.is_finite())) {
        faults.insert(Faults::NON_FINITE);
    }
    if f.probes_m.iter().any(|p| p.abs() > c.probe_range_m) {
        faults.insert(Faults::PROBE_RANGE);
    }
    if !(0.0..=c.speed_max_rad_s).contains(&f.speed_rad_s) && f.speed_rad_s.is_finite() {
        faults.insert(Faults::SPEED_RANGE);
    }
    let i_lo = -c.current_margin_a;
    let i_hi = c.i_max_a + c.current_margin_a;
    if !(i_lo..=i_hi).contains(&f.coil_current_a) && f.coil_current_a.is_finite() {
        faults.insert(Faults::CURRENT_RANGE);
    }
    faults
}

impl Supervisor {
    pub fn new(cfg: SupervisorConfig) -> Self {
        Supervisor {
            cfg,
            mode: Mode::Startup,
            latched: Faults::NONE,
            pending: Faults::NONE,
            good_run: 0,
            idle_ticks: 0,
            reference: None,
            since_ref: 0,
            newest_seq: 0,
            chain: None,
            chain_len: 0,
            reset_request: false,
            held: false,
            plaus: Plausibility::default(),
            cross: CrossCheck::default(),
        }
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// True when the law's command goes to the coil.
    pub fn law_may_drive(&self) -> bool {
        self.mode == Mode::Running
    }

    /// The current to apply given the law's current: the law's in `Running`, else the safe current; always
    /// finite and in `[0, I_max]`.
    pub fn command_a(&self, law_current_a: f32) -> f32 {
        let i = if self.law_may_drive() { law_current_a } else { self.cfg.safe_current_a };
        crate::actuator::clamp_current_a(i, self.cfg.i_max_a)
    }

    /// Flags to report this period: this period's plus the latched cause while not running. Clears this
    /// period's flags.
    pub fn take_status(&mut self) -> Faults {
        let out = self.pending | if self.mode == Mode::Running { Faults::NONE } else { self.latched };
        self.pending = Faults::NONE;
        out
    }

    /// The cause of the last fault while not running (empty in `Running`); this period's flags are not included.
    pub fn latched(&self) -> Faults {
        if self.mode == Mode::Running {
            Faults::NONE
        } else {
            self.latched
        }
    }

    /// True once after a fault was entered: the owner resets the observer and the laws' state.
    pub fn take_reset_request(&mut self) -> bool {
        core::mem::take(&mut self.reset_request)
    }

    fn fault(&mut self, why: Faults) {
        self.pending.insert(why);
        self.latched = if self.mode == Mode::Fault { self.latched | why } else { why };
        if self.mode != Mode::Fault {
            self.reset_request = true;
            self.cross = CrossCheck::default();
        }
        self.mode = Mode::Fault;
        self.good_run = 0;
    }

    /// Flags a condition that is reported but does not change the mode (decode error, rejected config).
    pub fn note(&mut self, what: Faults) {
        self.pending.insert(what);
    }

    /// Checks one sensor frame and advances the state machine.
    pub fn on_frame(&mut self, f: &SensorFrame) -> Verdict {
        let mut faults = value_faults(&self.cfg, f);
        let consecutive = match self.sequence(f) {
            Sequence::InSequence { lost, consecutive } => {
                if lost > self.cfg.max_missing_frames {
                    faults.insert(Faults::FRAMES_MISSING);
                }
                self.newest_seq = f.seq;
                consecutive
            }
            Sequence::Stale => {
                self.since_ref = self.since_ref.saturating_add(1);
                self.pending.insert(Faults::STALE);
                return Verdict { accept: false, faults: Faults::STALE };
            }
            Sequence::Resync => {
                if !faults.is_empty() {
                    // the new counters stay on probation: the chain goes on, the reference does not move
                    self.since_ref = self.since_ref.saturating_add(1);
                    self.fault(faults);
                    return Verdict { accept: false, faults };
                }
                self.newest_seq = f.seq;
                self.set_reference(f);
                self.plaus.restart();
                self.plaus.remember(f, true);
                self.fault(Faults::RESYNC);
                return Verdict { accept: false, faults: Faults::RESYNC };
            }
        };
        let c = &self.cfg;
        if faults.is_empty() {
            faults.insert(self.plaus.check(c, f, consecutive));
        }
        self.plaus.remember(f, faults.is_empty());
        if !faults.is_empty() {
            self.since_ref = self.since_ref.saturating_add(1);
            self.fault(faults);
            return Verdict { accept: false, faults };
        }
        self.set_reference(f);
        self.idle_ticks = 0;
        self.good_run = self.good_run.saturating_add(1);
        self.mode = match self.mode {
            Mode::Running => Mode::Running,
            _ if self.good_run >= self.cfg.recovery_frames && !self.held && self.cross_check_passed() => Mode::Running,
            _ => Mode::Recovering,
        };
        if self.mode == Mode::Running {
            self.latched = Faults::NONE;
            self.plaus.speed_confirmed = true;
        }
        Verdict { accept: true, faults }
    }

    /// `f` becomes the freshness reference; the chain of stale frames is over.
    fn set_reference(&mut self, f: &SensorFrame) {
        self.reference = Some((f.seq, f.time_us));
        self.since_ref = 0;
        self.chain = None;
        self.chain_len = 0;
    }

    /// Where `f`'s counters stand against the reference (the freshness rule of the module doc); a stale frame
    /// extends or restarts the chain of consistent stale frames.
    fn sequence(&mut self, f: &SensorFrame) -> Sequence {
        let Some((ref_seq, ref_time_us)) = self.reference else {
            return Sequence::InSequence { lost: 0, consecutive: false };
        };
        let period_us = self.cfg.frame_period_us;
        let window = self.since_ref.saturating_add(1).saturating_add(self.cfg.max_missing_frames).min(u32::MAX / 2);
        let step = f.seq.wrapping_sub(ref_seq);
        let time_ok = advance_us(ref_time_us, f.time_us).is_some_and(|d| d <= max_advance_us(step, period_us));
        if (1..=window).contains(&step) && time_ok {
            // gaps count from the newest in-sequence frame; one behind it (late) shows none
            let after_newest = f.seq.wrapping_sub(self.newest_seq);
            let lost = if (1..=step).contains(&after_newest) { after_newest - 1 } else { 0 };
            return Sequence::InSequence { lost, consecutive: step == 1 };
        }
        let continues = self.chain.is_some_and(|(seq, time_us)| {
            f.seq == seq.wrapping_add(1)
                && advance_us(time_us, f.time_us).is_some_and(|d| d <= max_advance_us(1, period_us))
        });
        self.chain_len = if continues { self.chain_len.saturating_add(1) } else { 1 };
        self.chain = Some((f.seq, f.time_us));
        if self.chain_len >= self.cfg.resync_frames {
            Sequence::Resync
        } else {
            Sequence::Stale
        }
    }

    /// A new configuration took effect: a law that was driving hands back to the safe current, and the observer and
    /// laws restart, until `recovery_frames` good frames have come (as after a fault, without one).
    pub fn restart_recovery(&mut self) {
        if self.mode == Mode::Running {
            self.mode = Mode::Recovering;
            self.good_run = 0;
            self.reset_request = true;
            self.cross = CrossCheck::default();
        }
    }

    /// Holds the coil at the safe current (`on`) until released: a law that was driving hands back as after a new
    /// configuration; on release the law takes over once `recovery_frames` good frames have come since the hold.
    pub fn hold(&mut self, on: bool) {
        if on {
            self.restart_recovery();
            self.good_run = 0;
        }
        self.held = on;
    }

    /// True while [`Self::hold`] keeps the safe current.
    pub fn is_held(&self) -> bool {
        self.held
    }

    /// A period passed without an accepted frame.
    pub fn on_tick(&mut self) {
        self.idle_ticks = self.idle_ticks.saturating_add(1);
        self.since_ref = self.since_ref.saturating_add(1);
        if self.idle_ticks > self.cfg.watchdog_periods {
            self.fault(Faults::WATCHDOG);
        }
    }

    /// The command sent to the coil this period (the actuator check judges the measured current against these).
    pub fn on_command(&mut self, cmd_a: f32) {
        self.plaus.push_command(cmd_a);
    }

    /// The observer diverged and was reset.
    pub fn on_estimator_fault(&mut self) {
        self.fault(Faults::ESTIMATOR);
    }

    /// The observer corrected with an accepted frame's `probes_m` and left `innovation_m`: one frame of the
    /// cross-check (module doc). A fault it raises asks for the observer reset like any other.
    pub fn on_innovation(&mut self, innovation_m: &[f32; 4], probes_m: &[f32; 4]) {
        let c = &self.cfg;
        if c.cross_check_ratio_max <= 0.0 {
            return;
        }
        let x = &mut self.cross;
        x.fed = true;
        x.innovation_m2 += innovation_m.iter().map(|v| v * v).sum::<f32>();
        x.probes_m2 += probes_m.iter().map(|v| v * v).sum::<f32>();
        x.frames += 1;
        if x.frames < c.cross_check_block_periods {
            return;
        }
        let r2 = c.cross_check_ratio_max * c.cross_check_ratio_max;
        let floor_m2 = 4.0 * c.cross_check_floor_m * c.cross_check_floor_m * x.frames as f32;
        // a non-finite sum (cannot come from an accepted frame and a finite estimate) counts as bad
        let bad = !x.innovation_m2.is_finite() || x.innovation_m2 > r2 * x.probes_m2 + floor_m2;
        x.blocks = x.blocks.saturating_add(1);
        (x.innovation_m2, x.probes_m2, x.frames) = (0.0, 0.0, 0);
        if x.blocks <= CROSS_CHECK_SETTLE_BLOCKS {
            return;
        }
        x.bad_in_row = if bad { x.bad_in_row + 1 } else { 0 };
        x.passed |= !bad;
        if x.bad_in_row >= CROSS_CHECK_BAD_BLOCKS {
            self.fault(Faults::CROSS_CHECK);
        }
    }

    /// The cross-check lets the law take over: disabled, not fed, or a judged block since the last restart was
    /// good.
    fn cross_check_passed(&self) -> bool {
        self.cfg.cross_check_ratio_max <= 0.0 || !self.cross.fed || self.cross.passed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A frame of a 100 um synchronous orbit at 1000 rpm, 10 kHz.
    fn frame(seq: u32) -> SensorFrame {
        let t = 1e-4 * seq as f32;
        let (s, c) = libm::sincosf(104.7 * t);
        SensorFrame {
            seq,
            time_us: 100 * seq as u64 + 1,
            probes_m: [1e-4 * c, 1e-4 * s, 5e-5 * c, 5e-5 * s],
            coil_current_a: 0.5,
            speed_rad_s: 104.7,
            keyphasor_phase_rad: 1.0,
        }
    }

    fn sup() -> Supervisor {
        Supervisor::new(SupervisorConfig { recovery_frames: 5, ..SupervisorConfig::default() })
    }

    fn run_to_running(s: &mut Supervisor, from: u32) -> u32 {
        let mut seq = from;
        while s.mode() != Mode::Running {
            assert!(s.on_frame(&frame(seq)).accept);
            seq += 1;
            assert!(seq < from + 100);
        }
        seq
    }

    #[test]
    fn startup_then_running_after_recovery_frames() {
        let mut s = sup();
        assert_eq!(s.mode(), Mode::Startup);
        assert_eq!(s.command_a(1.7), 1.0);
        for k in 0..4 {
            s.on_frame(&frame(k));
            assert_eq!(s.mode(), Mode::Recovering);
            assert_eq!(s.command_a(1.7), 1.0);
        }
        s.on_frame(&frame(4));
        assert_eq!(s.mode(), Mode::Running);
        assert_eq!(s.command_a(1.7), 1.7);
        assert_eq!(s.command_a(f32::NAN), 0.0);
        assert_eq!(s.command_a(9.0), 2.0);
    }

    #[test]
    fn each_bad_measurement_faults_with_its_reason_and_recovers() {
        type Spoil = fn(&mut SensorFrame);
        let cases: [(Spoil, Faults); 6] = [
            (|f| f.probes_m[2] = f32::NAN, Faults::NON_FINITE),
            (|f| f.speed_rad_s = f32::INFINITY, Faults::NON_FINITE),
            (|f| f.probes_m[0] = 2e-3, Faults::PROBE_RANGE),
            (|f| f.speed_rad_s = -5.0, Faults::SPEED_RANGE),
            (|f| f.coil_current_a = 3.0, Faults::CURRENT_RANGE),
            (|f| f.coil_current_a = f32::NAN, Faults::NON_FINITE),
        ];
        for (spoil, why) in cases {
            let mut s = sup();
            let mut seq = run_to_running(&mut s, 0);
            assert!(s.take_status().is_empty());
            let mut f = frame(seq);
            spoil(&mut f);
            let v = s.on_frame(&f);
            seq += 1;
            assert!(!v.accept && v.faults == why, "{why:?}: {v:?}");
            assert_eq!(s.mode(), Mode::Fault);
            assert!(s.take_reset_request() && !s.take_reset_request());
            assert_eq!(s.command_a(2.0), 1.0, "safe current on fault");
            assert_eq!(s.take_status(), why);
            // recovery: good frames, still safe current and the cause still reported until running again
            assert!(s.on_frame(&frame(seq)).accept);
            seq += 1;
            assert_eq!(s.mode(), Mode::Recovering);
            assert_eq!(s.command_a(2.0), 1.0);
            assert_eq!(s.take_status(), why, "latched cause");
            run_to_running(&mut s, seq);
            assert!(s.take_status().is_empty());
            assert_eq!(s.command_a(2.0), 2.0);
        }
    }

    #[test]
    fn fault_during_recovery_restarts_it() {
        let mut s = sup();
        let seq = run_to_running(&mut s, 0);
        let mut f = frame(seq);
        f.probes_m[1] = 1.0;
        s.on_frame(&f);
        s.on_frame(&frame(seq + 1));
        s.on_frame(&frame(seq + 2));
        let mut f = frame(seq + 3);
        f.speed_rad_s = 1e5;
        s.on_frame(&f);
        assert_eq!(s.mode(), Mode::Fault);
        assert!(s.take_status().contains(Faults::PROBE_RANGE | Faults::SPEED_RANGE));
        for k in 0..4 {
            s.on_frame(&frame(seq + 4 + k));
            assert_eq!(s.mode(), Mode::Recovering);
        }
        s.on_frame(&frame(seq + 8));
        assert_eq!(s.mode(), Mode::Running);
    }

    #[test]
    fn watchdog_and_stale_frames() {
        let mut s = sup();
        let seq = run_to_running(&mut s, 0);
        for _ in 0..10 {
            s.on_tick();
        }
        assert_eq!(s.mode(), Mode::Running, "ten idle periods are tolerated");
        // a repeated frame does not feed the watchdog
        assert!(!s.on_frame(&frame(seq - 1)).accept);
        assert!(s.take_status().contains(Faults::STALE));
        assert_eq!(s.mode(), Mode::Running);
        s.on_tick();
        assert_eq!(s.mode(), Mode::Fault);
        assert!(s.take_status().contains(Faults::WATCHDOG));
        // time going backwards with a new seq is stale too
        let mut f = frame(seq + 1);
        f.time_us = 0;
        assert!(!s.on_frame(&f).accept);
        // link back
        run_to_running(&mut s, seq + 1);
    }

    #[test]
    fn missing_frames_tolerance_and_seq_wrap() {
        let mut s = sup();
        let start = u32::MAX - 2;
        let at = |k: u32| SensorFrame { seq: start.wrapping_add(k), time_us: 1000 + 100 * k as u64, ..frame(0) };
        for k in 0..5 {
            assert!(s.on_frame(&at(k)).accept, "{k}");
        }
        assert_eq!(s.mode(), Mode::Running, "seq wrapped through 0");
        // skip 3 frames (the owner ticks in their periods): tolerated
        for _ in 0..3 {
            s.on_tick();
        }
        assert!(s.on_frame(&at(8)).accept);
        assert_eq!(s.mode(), Mode::Running);
        // skip 4: fault
        for _ in 0..4 {
            s.on_tick();
        }
        let v = s.on_frame(&at(13));
        assert_eq!(v.faults, Faults::FRAMES_MISSING);
        assert_eq!(s.mode(), Mode::Fault);
    }

    /// Runs `frames` good frames from `seq` and returns the next seq.
    fn feed(s: &mut Supervisor, seq: u32, frames: u32) -> u32 {
        for k in seq..seq + frames {
            assert!(s.on_frame(&frame(k)).accept, "good frame {k} refused: {:?}", s.take_status());
        }
        seq + frames
    }

    #[test]
    fn a_live_orbit_passes_every_plausibility_check() {
        let mut s = sup();
        // two revolutions at 1000 rpm with the coil following its commands
        for k in 0..1200 {
            s.on_command(0.5);
            assert!(s.on_frame(&frame(k)).accept, "frame {k}");
        }
        assert_eq!(s.mode(), Mode::Running);
    }

    #[test]
    fn a_probe_jump_faults_at_once_and_the_next_readings_rebuild_the_base() {
        let mut s = sup();
        let seq = run_to_running(&mut s, 0);
        let seq = feed(&mut s, seq, 3);
        // dropout: the reading falls from ~100 um to 0
        let mut f = frame(seq);
        f.probes_m[0] = 0.0;
        assert_eq!(s.on_frame(&f).faults, Faults::PROBE_JUMP);
        assert_eq!(s.mode(), Mode::Fault);
        // the refused reading is no base: the next good ones are fine at once
        feed(&mut s, seq + 1, 3);
        assert_eq!(s.mode(), Mode::Recovering);
        // just below the limit is accepted
        let mut s = sup();
        let seq = feed(&mut s, 0, 10);
        let mut f = frame(seq);
        f.probes_m[2] += 9e-6;
        assert!(s.on_frame(&f).accept);
    }

    #[test]
    fn a_frozen_probe_faults_after_the_configured_repeats_only_while_turning() {
        let mut s = sup();
        let seq = run_to_running(&mut s, 0);
        let held = frame(seq).probes_m[1];
        let frozen = |k: u32| {
            let mut f = frame(k);
            f.probes_m[1] = held;
            f
        };
        let first = (seq..seq + 100).find(|&k| !s.on_frame(&frozen(k)).accept).map(|k| k - seq);
        assert_eq!(first, Some(20), "the first frame sets the value, the next 20 repeat it");
        assert!(s.take_status().contains(Faults::PROBE_STUCK));
        // at standstill a constant reading is fine
        let mut s = sup();
        for k in 0..100 {
            let f = SensorFrame { speed_rad_s: 0.0, probes_m: [1e-4, 0.0, 0.0, 0.0], ..frame(k) };
            assert!(s.on_frame(&f).accept, "{k}");
        }
    }

    #[test]
    fn keyphasor_loss_faults_until_the_speed_is_plausible_again() {
        let mut s = sup();
        let seq = run_to_running(&mut s, 0);
        let lost = |k: u32| SensorFrame { speed_rad_s: 0.0, keyphasor_phase_rad: 0.0, ..frame(k) };
        for k in seq..seq + 2000 {
            assert_eq!(s.on_frame(&lost(k)).faults, Faults::SPEED_IMPLAUSIBLE, "{k}");
        }
        // back: plausible against the speed before the loss
        let seq = feed(&mut s, seq + 2000, 5);
        assert_eq!(s.mode(), Mode::Running);
        // a slow change within the acceleration limit is fine: 100 rad/s^2 for 0.5 s
        let mut s = sup();
        for k in 0..5000u32 {
            let f = SensorFrame { speed_rad_s: 104.7 + 100.0 * 1e-4 * k as f32, ..frame(k) };
            assert!(s.on_frame(&f).accept, "{k}");
        }
        assert!(seq > 0);
        // after a long enough silence the rotor may have coasted down: 0 rad/s is plausible again
        let mut s = sup();
        feed(&mut s, 0, 10);
        let v = s.on_frame(&SensorFrame { speed_rad_s: 0.0, time_us: frame(11).time_us + 1_000_000, ..frame(11) });
        assert!(!v.faults.contains(Faults::SPEED_IMPLAUSIBLE), "{v:?}");
    }

    #[test]
    fn a_coil_current_outside_the_recent_commands_is_an_actuator_fault() {
        let mut s = sup();
        let mut seq = 0;
        // the window fills with commands of 1.0..1.5 A; the measured 0.5 A is below them
        for k in 0..CURRENT_WINDOW_MAX as u32 {
            s.on_command(1.0 + 0.5 * (k % 2) as f32);
            seq = k;
            let v = s.on_frame(&SensorFrame { coil_current_a: 1.2, ..frame(k) });
            assert!(v.accept, "{k}");
        }
        let v = s.on_frame(&SensorFrame { coil_current_a: 1.2 - 0.44, ..frame(seq + 1) });
        assert!(v.accept, "within the margin");
        s.on_command(1.0);
        let v = s.on_frame(&SensorFrame { coil_current_a: 0.0, ..frame(seq + 2) });
        assert_eq!(v.faults, Faults::ACTUATOR);
        // a window of mixed commands hides an open coil (it cannot be told from a lag), by design
        let mut s = sup();
        for k in 0..40u32 {
            s.on_command(if k == 20 { 0.0 } else { 2.0 });
            let v = s.on_frame(&SensorFrame { coil_current_a: 0.1, ..frame(k) });
            if k > CURRENT_WINDOW_MAX as u32 {
                assert!(v.accept, "{k}");
            }
        }
    }

    /// The block summaries stay the bounds of their slots through the ring's wraps, and bound the whole ring as
    /// a scan of it does.
    #[test]
    fn the_command_blocks_bound_the_ring_as_a_scan_does() {
        let mut p = Plausibility::default();
        for k in 0..300u32 {
            // runs of one command (the same value replaced, as at a saturated current) between varying ones
            p.push_command(if k % 100 < 60 { 1.5 } else { ((k * 37) % 23) as f32 * 0.1 });
            for (b, &bb) in p.cmd_blocks.iter().enumerate() {
                let slots = &p.cmds[b * CMD_BLOCK..(b + 1) * CMD_BLOCK];
                assert_eq!(bb, bounds(slots, (f32::INFINITY, f32::NEG_INFINITY)), "block {b} after {k}");
            }
            let scan = bounds(&p.cmds, (f32::INFINITY, f32::NEG_INFINITY));
            assert_eq!(bounds_of_bounds(&p.cmd_blocks), scan, "after {k}");
        }
    }

    #[test]
    fn the_default_probe_range_sits_below_the_adc_rail() {
        let r = SupervisorConfig::default().probe_range_m;
        let rail = DEFAULT_ADC_FULL_SCALE_V / DEFAULT_PROBE_SENSITIVITY_V_PER_M;
        assert!(r < rail && r > 0.97 * rail, "{r} vs rail {rail}");
        assert_eq!(usable_probe_range_m(0.5e-3, 10.0, 7870.0), 0.98 * 0.5e-3);
        assert_eq!(usable_probe_range_m(1.5e-3, 10.0, -7870.0), r);
    }

    #[test]
    fn config_validation_names_fields() {
        assert!(SupervisorConfig::default().validate().is_ok());
        let c = SupervisorConfig { safe_current_a: 2.5, ..SupervisorConfig::default() };
        assert_eq!(c.validate().unwrap_err().field, "safe_current_a");
        let c = SupervisorConfig { probe_range_m: f32::NAN, ..SupervisorConfig::default() };
        assert_eq!(c.validate().unwrap_err().field, "probe_range_m");
        let c = SupervisorConfig { current_window_periods: 33, ..SupervisorConfig::default() };
        assert_eq!(c.validate().unwrap_err().field, "current_window_periods");
        let c = SupervisorConfig { speed_rate_max_rad_s2: 0.0, ..SupervisorConfig::default() };
        assert_eq!(c.validate().unwrap_err().field, "speed_rate_max_rad_s2");
        let c = SupervisorConfig { probe_jump_max_m: -1.0, ..SupervisorConfig::default() };
        assert_eq!(c.validate().unwrap_err().field, "probe_jump_max_m");
    }

    /// One period as the controller runs it: the frame, then (if accepted) the observer's innovation, here
    /// `innovation_share` of each reading plus nothing else.
    fn period(s: &mut Supervisor, seq: u32, innovation_share: f32) -> Mode {
        let f = frame(seq);
        if s.on_frame(&f).accept {
            s.on_innovation(&f.probes_m.map(|p| p * innovation_share), &f.probes_m);
        }
        s.mode()
    }

    /// The cross-check: a consistent rotor runs at the recovery count; probes that disagree through the model
    /// (from boot) never let the law drive and fault once two judged blocks are bad; one bad block in `Running` is
    /// a transient, two a fault; consistent probes bring the law back within the recovery rule.
    #[test]
    fn the_cross_check_keeps_the_law_off_while_the_probes_disagree_and_lets_it_back() {
        let cfg = SupervisorConfig::default();
        let (block, rec) = (cfg.cross_check_block_periods, cfg.recovery_frames);
        let judged_at = (CROSS_CHECK_SETTLE_BLOCKS + 1) * block;
        assert!(judged_at <= rec, "the first judged block ends inside the recovery");
        // consistent: 2 % innovation, Running exactly at the recovery count
        let mut s = Supervisor::new(cfg);
        let first_running = (0..1000).find(|&k| period(&mut s, k, 0.02) == Mode::Running).unwrap();
        assert_eq!(first_running + 1, rec);
        // in Running: one bad block passes, the second in a row faults (blocks count from the first frame)
        for k in first_running + 1..16 * block {
            assert_eq!(period(&mut s, k, 0.02), Mode::Running);
        }
        let mut seq = 16 * block;
        for _ in 0..block {
            assert_eq!(period(&mut s, seq, 0.5), Mode::Running);
            seq += 1;
        }
        let faulted = (0..block).map(|_| {
            seq += 1;
            period(&mut s, seq - 1, 0.5)
        });
        assert_eq!(faulted.last(), Some(Mode::Fault));
        assert!(s.latched().contains(Faults::CROSS_CHECK));
        // disagreeing from boot: never Running, faulted by the second judged block
        let mut s = Supervisor::new(cfg);
        let modes: std::vec::Vec<Mode> = (0..5000).map(|k| period(&mut s, k, 0.4)).collect();
        assert!(!modes.contains(&Mode::Running));
        assert_eq!(modes[(judged_at + block - 1) as usize], Mode::Fault);
        // good input returns: Running within the recovery rule plus the blocks the check needs
        let back = (5000..10_000).find(|&k| period(&mut s, k, 0.02) == Mode::Running).unwrap() - 5000;
        assert!(back < rec + (CROSS_CHECK_SETTLE_BLOCKS + 2) * block, "back after {back} frames");
        // the floor: a stopped rotor's noise-only readings pass
        let mut s = Supervisor::new(cfg);
        let f0 = |seq| SensorFrame { probes_m: [1e-6, -1e-6, 0.5e-6, 0.0], speed_rad_s: 0.0, ..frame(seq) };
        let mut running = false;
        for k in 0..1000 {
            if s.on_frame(&f0(k)).accept {
                s.on_innovation(&[2e-6, -2e-6, 2e-6, 2e-6], &f0(k).probes_m);
            }
            running |= s.mode() == Mode::Running;
        }
        assert!(running);
        // disabled: the supervisor alone runs at the recovery count whatever the innovation
        let mut s = Supervisor::new(SupervisorConfig { cross_check_ratio_max: 0.0, ..cfg });
        assert_eq!((0..1000).find(|&k| period(&mut s, k, 0.9) == Mode::Running), Some(rec - 1));
        assert_eq!(
            SupervisorConfig { cross_check_ratio_max: 1.5, ..cfg }.validate().unwrap_err().field,
            "cross_check_ratio_max"
        );
        assert_eq!(
            SupervisorConfig { cross_check_block_periods: 4, ..cfg }.validate().unwrap_err().field,
            "cross_check_block_periods"
        );
    }
}
