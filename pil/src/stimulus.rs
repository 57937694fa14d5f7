//! The sensor side of a byte-level PIL test: the built-in rig's full FE rotor, settled open loop, driven by the
//! coil commands the test feeds back, one sensor frame per period. The supervisor's cross-check wants readings the
//! model can explain, so a synthetic orbit no longer lets a law take over.

use controller_core::protocol::SensorFrame;
use host_sim::sil::actuator::Actuator;
use host_sim::sil::SilError;
use rotor::spec::RotorSpec;

/// The settled rotor and its coil.
pub struct SettledRotor {
    plant: rotor::integrate::Plant,
    actuator: Actuator,
    period_s: f64,
    substeps: usize,
    /// Probe noise, m RMS-ish (uniform in +-noise/2), from a fixed generator: the same frames on every run.
    noise_m: f32,
    lcg: u64,
}

impl SettledRotor {
    /// The built-in rig at `rpm`, settled open loop at 0 A.
    pub fn builtin(rpm: f64, seed: u64) -> Result<Self, SilError> {
        let scn = crate::transport::compare_scenario(RotorSpec::default(), rpm, 0.1, seed, 0.2)?;
        let prep = scn.prepare()?;
        let s = &scn.settings;
        Ok(SettledRotor {
            plant: prep.plant,
            actuator: Actuator::new(s.actuator, s.plant_mu_f_pa_s, 0.0)?,
            period_s: s.control_period_s,
            substeps: s.plant_substeps,
            noise_m: 0.5e-6,
            lcg: seed,
        })
    }

    fn noise(&mut self) -> f32 {
        self.lcg = self.lcg.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.lcg >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * self.noise_m
    }

    /// One period with `command_a` on the coil (the lags of the rig's driver and fluid); returns the frame `seq`
    /// the sensors then send.
    pub fn next_frame(&mut self, seq: u32, command_a: f32) -> Result<SensorFrame, SilError> {
        let step = self.actuator.step(f64::from(command_a), self.period_s);
        for _ in 0..self.substeps {
            self.plant
                .advance(self.period_s / self.substeps as f64, step.viscosity_pa_s)
                .map_err(|e| SilError::Plant(e.to_string()))?;
        }
        let (d, j) = (self.plant.disc_xy_m(), self.plant.damper_xy_m());
        let raw = [d[0], d[1], j[0], j[1]];
        let mut probes_m = [0.0f32; 4];
        for (p, r) in probes_m.iter_mut().zip(raw) {
            *p = r as f32 + self.noise();
        }
        Ok(SensorFrame {
            seq,
            time_us: (self.plant.time_s() * 1e6).round() as u64,
            probes_m,
            coil_current_a: step.coil_current_a as f32,
            speed_rad_s: self.plant.speed_rad_s() as f32,
            keyphasor_phase_rad: self.plant.spin_angle_rad().rem_euclid(std::f64::consts::TAU) as f32,
        })
    }
}
