//! Keyphasor: once-per-revolution pulse -> shaft speed and spin angle.
//!
//! `embedded-hal` 1.0 has no input-capture trait, so boards implement the small [`Keyphasor`] trait over their timer
//! capture (on the STM32F446: TIM2, 32 bit, channel 1 in capture mode). The estimate uses the last full revolution:
//! speed = 2 pi / period, angle = 2 pi (now - last pulse) / period. A pulse overdue by more than half a period, or
//! a period slower than `min_speed_rad_s`, makes the estimate stale, so the controller falls back rather than
//! extrapolating an angle from a stopped or decelerating shaft.

pub use crate::board::ShaftState;
use core::f32::consts::TAU;

/// Timer capture state of the keyphasor input, in ticks of a free-running counter (wrapping u32 arithmetic).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct KeyCapture {
    /// Counter value at the last pulse edge.
    pub last_edge_ticks: u32,
    /// Ticks between the last two edges (0 until two pulses were seen).
    pub period_ticks: u32,
    /// Counter value now.
    pub now_ticks: u32,
}

/// A board's keyphasor input.
pub trait Keyphasor {
    fn capture(&mut self) -> KeyCapture;
}

/// Converts captures to [`ShaftState`].
#[derive(Clone, Copy, Debug)]
pub struct SpeedEstimator {
    tick_hz: f32,
    max_period_ticks: u32,
}

impl SpeedEstimator {
    /// `tick_hz`: counter rate; speeds below `min_speed_rad_s` read as stale. Both must be positive and finite;
    /// returns `None` otherwise.
    pub fn new(tick_hz: f32, min_speed_rad_s: f32) -> Option<Self> {
        if !(tick_hz.is_finite() && tick_hz > 0.0 && min_speed_rad_s.is_finite() && min_speed_rad_s > 0.0) {
            return None;
        }
        let max_period = TAU / min_speed_rad_s * tick_hz;
        let max_period_ticks = if max_period >= u32::MAX as f32 / 2.0 { u32::MAX / 2 } else { max_period as u32 };
        Some(SpeedEstimator { tick_hz, max_period_ticks })
    }

    pub fn estimate(&self, c: KeyCapture) -> ShaftState {
        let stale = ShaftState { speed_rad_s: 0.0, angle_rad: 0.0, valid: false };
        if c.period_ticks == 0 || c.period_ticks > self.max_period_ticks {
            return stale;
        }
        let since = c.now_ticks.wrapping_sub(c.last_edge_ticks);
        // Overdue by half a period: the shaft slowed down (or the probe failed); do not extrapolate.
        if since > c.period_ticks + c.period_ticks / 2 {
            return stale;
        }
        let period_s = c.period_ticks as f32 / self.tick_hz;
        let speed_rad_s = TAU / period_s;
        let frac = since as f32 / c.period_ticks as f32;
        let frac = frac - (frac as u32) as f32; // since may exceed one period by up to half
        ShaftState { speed_rad_s, angle_rad: TAU * frac, valid: true }
    }
}

/// A timer capture and its estimator: the shaft as the control task reads it on a board with a keyphasor input.
pub struct CapturedShaft<K> {
    pub capture: K,
    pub speed: SpeedEstimator,
}

impl<K: Keyphasor> crate::board::Shaft for CapturedShaft<K> {
    fn shaft(&mut self) -> ShaftState {
        self.speed.estimate(self.capture.capture())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speed_and_angle_from_capture() {
        // 1000 rpm = 104.72 rad/s: one revolution is 60 ms = 5.4e6 ticks of a 90 MHz timer.
        let est = SpeedEstimator::new(90e6, 10.0).unwrap();
        let period = 5_400_000;
        let c = KeyCapture { last_edge_ticks: u32::MAX - 1000, period_ticks: period, now_ticks: period / 4 - 1001 };
        let s = est.estimate(c);
        assert!(s.valid);
        assert!((s.speed_rad_s - 1000.0 * TAU / 60.0).abs() < 1e-3, "{}", s.speed_rad_s);
        assert!((s.angle_rad - TAU / 4.0).abs() < 1e-5, "wraps across the counter overflow: {}", s.angle_rad);
        let late = KeyCapture { now_ticks: c.last_edge_ticks.wrapping_add(period + period / 10), ..c };
        assert!((est.estimate(late).angle_rad - 0.1 * TAU).abs() < 1e-4, "a slightly late pulse still wraps");
    }

    #[test]
    fn missing_late_and_slow_pulses_are_stale() {
        let est = SpeedEstimator::new(1e6, 10.0).unwrap(); // 10 rad/s = 628 ms per revolution
        assert!(!est.estimate(KeyCapture::default()).valid, "fewer than two pulses");
        let c = KeyCapture { last_edge_ticks: 0, period_ticks: 60_000, now_ticks: 95_000 };
        assert!(!est.estimate(c).valid, "overdue by more than half a period");
        let slow = KeyCapture { last_edge_ticks: 0, period_ticks: 700_000, now_ticks: 10 };
        assert!(!est.estimate(slow).valid, "slower than the minimum speed");
        assert!(SpeedEstimator::new(0.0, 1.0).is_none());
        assert!(SpeedEstimator::new(1e6, f32::NAN).is_none());
    }
}
