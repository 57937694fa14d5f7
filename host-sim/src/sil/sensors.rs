//! Measurement chain between the plant and the controller: eddy-current probes, a 16-bit ADC, the coil-current
//! shunt and the once-per-revolution keyphasor.
//!
//! The controller only ever sees what a real board would digitise, so the SIL results include the effect of probe
//! noise (white, seeded for reproducibility), probe-range clipping and ADC quantisation. Readings are converted back
//! to SI on the host side exactly as the firmware's driver would (code x LSB / sensitivity).

use super::SilError;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

pub use rotor::rig::SensorSettings;

/// A bipolar ADC: clip to the input range, round to the nearest code, return the code's voltage.
#[derive(Debug, Clone, Copy)]
struct Adc {
    lsb_v: f64,
    code_min: f64,
    code_max: f64,
}

impl Adc {
    fn new(s: &SensorSettings) -> Self {
        let half = (1u64 << (s.adc_bits - 1)) as f64;
        Adc { lsb_v: s.adc_lsb_v(), code_min: -half, code_max: half - 1.0 }
    }
    fn convert_v(&self, v: f64) -> f64 {
        let code = (v / self.lsb_v).round().clamp(self.code_min, self.code_max);
        code * self.lsb_v
    }
}

/// Four probes (disc x, disc y, damper x, damper y) and the coil-current sense, with a seeded noise source.
#[derive(Debug, Clone)]
pub struct SensorChain {
    settings: SensorSettings,
    adc: Adc,
    rng: ChaCha8Rng,
    probe_noise: Option<Normal<f64>>,
    current_noise: Option<Normal<f64>>,
}

impl SensorChain {
    pub fn new(settings: SensorSettings, seed: u64) -> Result<Self, SilError> {
        settings.validate()?;
        let normal = |sd: f64| if sd > 0.0 { Normal::new(0.0, sd).ok() } else { None };
        Ok(SensorChain {
            adc: Adc::new(&settings),
            rng: ChaCha8Rng::seed_from_u64(seed),
            probe_noise: normal(settings.probe_noise_rms_m),
            current_noise: normal(settings.current_noise_rms_a),
            settings,
        })
    }

    pub fn settings(&self) -> &SensorSettings {
        &self.settings
    }

    /// Digitised probe readings in metres, order `[disc x, disc y, damper x, damper y]`.
    pub fn probes_m(&mut self, disc_xy_m: [f64; 2], damper_xy_m: [f64; 2]) -> [f64; 4] {
        let truth = [disc_xy_m[0], disc_xy_m[1], damper_xy_m[0], damper_xy_m[1]];
        let s = self.settings;
        truth.map(|x| {
            let noisy = x + self.probe_noise.map_or(0.0, |n| n.sample(&mut self.rng));
            // The probe saturates outside its linear range; the ADC then clips at its own input range.
            let v = noisy.clamp(-s.probe_range_m, s.probe_range_m) * s.probe_sensitivity_v_per_m;
            self.adc.convert_v(v) / s.probe_sensitivity_v_per_m
        })
    }

    /// Digitised coil current (A).
    pub fn coil_current_a(&mut self, current_a: f64) -> f64 {
        let noisy = current_a + self.current_noise.map_or(0.0, |n| n.sample(&mut self.rng));
        self.adc.convert_v(noisy * self.settings.current_sense_v_per_a) / self.settings.current_sense_v_per_a
    }
}

/// Once-per-revolution pulse: the controller learns speed from the last pulse interval and phase from the time since
/// the last pulse, as a timer-capture input would give it. The capture time is interpolated inside the step (a real
/// capture timer has sub-microsecond resolution, far below the 100 us control period).
#[derive(Debug, Clone, Copy)]
pub struct Keyphasor {
    last_angle_rad: f64,
    last_time_s: f64,
    last_pulse_s: f64,
    period_s: f64,
}

impl Keyphasor {
    /// Start as if the rotor had been turning at `speed_rad_s` for a while (a steady run is entered at speed).
    pub fn new(time_s: f64, angle_rad: f64, speed_rad_s: f64) -> Self {
        let two_pi = std::f64::consts::TAU;
        let since = angle_rad.rem_euclid(two_pi) / speed_rad_s.max(1e-9);
        Keyphasor {
            last_angle_rad: angle_rad,
            last_time_s: time_s,
            last_pulse_s: time_s - since,
            period_s: two_pi / speed_rad_s.max(1e-9),
        }
    }

    /// Feed the spin angle at the new sample time; records every pulse crossed since the last call.
    pub fn update(&mut self, time_s: f64, angle_rad: f64) {
        let two_pi = std::f64::consts::TAU;
        let k0 = (self.last_angle_rad / two_pi).floor();
        let k1 = (angle_rad / two_pi).floor();
        let mut k = k0 + 1.0;
        while k <= k1 {
            let target = k * two_pi;
            let frac = (target - self.last_angle_rad) / (angle_rad - self.last_angle_rad);
            let t_pulse = self.last_time_s + frac * (time_s - self.last_time_s);
            self.period_s = t_pulse - self.last_pulse_s;
            self.last_pulse_s = t_pulse;
            k += 1.0;
        }
        self.last_angle_rad = angle_rad;
        self.last_time_s = time_s;
    }

    /// Speed from the last pulse interval (rad/s).
    pub fn speed_rad_s(&self) -> f64 {
        std::f64::consts::TAU / self.period_s
    }

    /// Phase since the last pulse, extrapolated with the last interval, in [0, 2 pi).
    pub fn phase_rad(&self, time_s: f64) -> f64 {
        (std::f64::consts::TAU * (time_s - self.last_pulse_s) / self.period_s).rem_euclid(std::f64::consts::TAU)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_saturated_probe_reads_beyond_the_supervisor_range() {
        let s = SensorSettings { probe_noise_rms_m: 0.0, ..SensorSettings::default() };
        let range = s.supervisor_probe_range_m();
        let rail = SensorChain::new(s, 0).unwrap().probes_m([1.0, -1.0], [1.0, -1.0]);
        for p in rail {
            assert!(p.abs() > range, "rail reading {p} m within the range {range} m");
        }
        // and the largest in-range displacement the ADC can still represent reads within it
        let mut c = SensorChain::new(s, 0).unwrap();
        assert!(c.probes_m([range * 0.99, 0.0], [0.0, 0.0])[0].abs() <= range);
    }

    #[test]
    fn quantisation_error_is_within_half_an_lsb_and_noise_free_chain_is_deterministic() {
        let s = SensorSettings { probe_noise_rms_m: 0.0, ..Default::default() };
        let lsb_m = s.adc_lsb_v() / s.probe_sensitivity_v_per_m;
        // 20 V / 65536 / 7.87 V/mm = 38.8 nm per code.
        assert!((lsb_m - 3.878e-8).abs() < 1e-10, "lsb {lsb_m}");
        let mut c = SensorChain::new(s, 1).unwrap();
        for i in 0..1000 {
            let x = -1.2e-3 + 2.4e-3 * i as f64 / 999.0;
            let r = c.probes_m([x, -x], [0.3 * x, 0.0]);
            assert!((r[0] - x).abs() <= 0.5 * lsb_m + 1e-15);
            assert!((r[1] + x).abs() <= 0.5 * lsb_m + 1e-15);
            assert_eq!(r[3], 0.0);
        }
    }

    #[test]
    fn out_of_range_readings_clip_at_the_adc_range() {
        let s = SensorSettings { probe_noise_rms_m: 0.0, ..Default::default() };
        let mut c = SensorChain::new(s, 1).unwrap();
        let r = c.probes_m([5e-3, -5e-3], [1.4e-3, 0.0]);
        // 10 V / 7.87 V/mm = 1.2706 mm: the ADC clips before the 1.5 mm probe limit.
        assert!((r[0] - 10.0 / 7.87e3).abs() < 1e-7, "{}", r[0]);
        assert!((r[1] + 10.0 / 7.87e3).abs() < 1e-7, "{}", r[1]);
        assert!((r[2] - 10.0 / 7.87e3).abs() < 1e-7);
    }

    #[test]
    fn probe_noise_has_the_configured_rms_and_is_reproducible() {
        let s = SensorSettings::default();
        let mut a = SensorChain::new(s, 42).unwrap();
        let mut b = SensorChain::new(s, 42).unwrap();
        let n = 20_000;
        let mut sum2 = 0.0;
        for _ in 0..n {
            let ra = a.probes_m([1e-4, 0.0], [0.0, 0.0]);
            let rb = b.probes_m([1e-4, 0.0], [0.0, 0.0]);
            assert_eq!(ra, rb);
            sum2 += (ra[0] - 1e-4).powi(2);
        }
        let rms = (sum2 / n as f64).sqrt();
        // 0.5 um noise plus the quantisation variance lsb^2/12 (negligible); 20k samples: ~0.5 % standard error.
        assert!((rms - 0.5e-6).abs() < 0.02e-6, "rms {rms}");
    }

    #[test]
    fn keyphasor_recovers_speed_and_phase_of_a_steady_rotation() {
        let w = 1000.0 * std::f64::consts::TAU / 60.0;
        let dt = 1e-4;
        let mut k = Keyphasor::new(0.0, 0.3, w);
        for i in 1..=3000 {
            let t = i as f64 * dt;
            k.update(t, 0.3 + w * t);
            let expect = (0.3 + w * t).rem_euclid(std::f64::consts::TAU);
            let got = k.phase_rad(t);
            let diff = (got - expect + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
            assert!(diff.abs() < 1e-9, "t {t}: {got} vs {expect}");
        }
        assert!((k.speed_rad_s() - w).abs() < 1e-9 * w);
    }

    #[test]
    fn bad_settings_name_the_field() {
        let s = SensorSettings { adc_bits: 40, ..Default::default() };
        let e = SensorChain::new(s, 0).unwrap_err().to_string();
        assert!(e.contains("sensors.adc_bits"), "{e}");
    }
}
