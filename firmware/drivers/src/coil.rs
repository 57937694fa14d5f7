//! Coil H-bridge driver: a PI current loop from the commanded current to a PWM duty cycle, plus the enable pin.
//!
//! The MR fluid's viscosity follows the field, i.e. the coil current, so the controller commands a current and this
//! loop makes the coil follow it despite the coil's L/R lag (25 mH / 5 ohm = 5 ms open loop). The loop runs once per
//! control period with the current measured by the ADC's fifth channel. Gains come from the coil model: with
//! crossover `omega_c`, `kp = L omega_c` cancels the inductive lag and `ki = R omega_c` the resistive one, so the
//! closed loop is first order with time constant `1 / omega_c` (1 ms by default: the default current-lag model of
//! the plant). The bridge drives the coil one way only (duty 0..1): the fluid responds to |B| and a semi-active
//! damper never needs the opposite polarity.

use embedded_hal::digital::OutputPin;
use embedded_hal::pwm::SetDutyCycle;

/// Coil and bridge parameters, SI.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct CoilConfig {
    pub resistance_ohm: f32,
    pub inductance_h: f32,
    /// H-bridge supply, V.
    pub bus_voltage_v: f32,
    /// Closed-loop time constant of the current loop, s (1 / crossover).
    pub loop_time_constant_s: f32,
    /// Control period, s (the loop's sample time).
    pub period_s: f32,
    /// Largest current the loop will command, A (the actuator map's i_max).
    pub i_max_a: f32,
}

impl Default for CoilConfig {
    fn default() -> Self {
        CoilConfig {
            resistance_ohm: 5.0,
            inductance_h: 25e-3,
            bus_voltage_v: 24.0,
            loop_time_constant_s: 1e-3,
            period_s: 100e-6,
            i_max_a: 2.0,
        }
    }
}

/// A coil configuration field outside its range.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum CoilConfigError {
    /// `resistance_ohm` must be finite in (0, 1000].
    Resistance,
    /// `inductance_h` must be finite in (0, 10].
    Inductance,
    /// `bus_voltage_v` must be finite in (0, 400] and reach `resistance_ohm * i_max_a`.
    BusVoltage,
    /// `loop_time_constant_s` must be finite and at least 4 control periods (the sampled loop stays well damped).
    LoopTimeConstant,
    /// `period_s` must be finite in [1e-6, 0.1].
    Period,
    /// `i_max_a` must be finite in (0, 100].
    IMax,
}

impl CoilConfig {
    pub fn validate(&self) -> Result<(), CoilConfigError> {
        let pos = |v: f32, hi: f32| v.is_finite() && v > 0.0 && v <= hi;
        if !pos(self.resistance_ohm, 1000.0) {
            return Err(CoilConfigError::Resistance);
        }
        if !pos(self.inductance_h, 10.0) {
            return Err(CoilConfigError::Inductance);
        }
        if !(self.period_s.is_finite() && (1e-6..=0.1).contains(&self.period_s)) {
            return Err(CoilConfigError::Period);
        }
        if !pos(self.i_max_a, 100.0) {
            return Err(CoilConfigError::IMax);
        }
        if !pos(self.bus_voltage_v, 400.0) || self.bus_voltage_v < self.resistance_ohm * self.i_max_a {
            return Err(CoilConfigError::BusVoltage);
        }
        if !(self.loop_time_constant_s.is_finite() && self.loop_time_constant_s >= 4.0 * self.period_s) {
            return Err(CoilConfigError::LoopTimeConstant);
        }
        Ok(())
    }
}

/// Bridge pin error (PWM or enable).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum CoilError {
    Pwm,
    Enable,
}

/// The bridge: PWM (duty = applied voltage / bus voltage) and enable.
pub struct CoilDriver<PWM, EN> {
    pwm: PWM,
    enable: EN,
    config: CoilConfig,
    kp_v_per_a: f32,
    ki_v_per_a_s: f32,
    integral_v: f32,
    enabled: bool,
}

impl<PWM: SetDutyCycle, EN: OutputPin> CoilDriver<PWM, EN> {
    /// Take the PWM channel and enable pin; the bridge starts disabled with zero duty.
    pub fn new(pwm: PWM, enable: EN, config: CoilConfig) -> Result<Self, CoilConfigError> {
        config.validate()?;
        let omega_c = 1.0 / config.loop_time_constant_s;
        let mut d = CoilDriver {
            pwm,
            enable,
            config,
            kp_v_per_a: config.inductance_h * omega_c,
            ki_v_per_a_s: config.resistance_ohm * omega_c,
            integral_v: 0.0,
            enabled: false,
        };
        // Best effort at construction; `disable` is called again (and reports) by the first safe-state request.
        let _ = d.disable();
        Ok(d)
    }

    pub fn config(&self) -> &CoilConfig {
        &self.config
    }

    pub fn is_enabled(&self) -> bool {
        self.enabled
    }

    /// Safe state: zero duty, bridge disabled, integrator cleared (the coil then decays through the bridge diodes).
    pub fn disable(&mut self) -> Result<(), CoilError> {
        self.integral_v = 0.0;
        self.enabled = false;
        let a = self.pwm.set_duty_cycle_fully_off().map_err(|_| CoilError::Pwm);
        let b = self.enable.set_low().map_err(|_| CoilError::Enable);
        a.and(b)
    }

    /// One loop update: drive the coil toward `command_a` given the measured current. Returns the duty applied
    /// (0..1). A non-finite command or measurement is treated as zero command (safe direction: less field).
    // `f32::clamp` asserts its bounds: a panic path the control interrupt must not have.
    #[allow(clippy::manual_clamp)]
    pub fn update(&mut self, command_a: f32, measured_a: f32) -> Result<f32, CoilError> {
        if !self.enabled {
            self.enable.set_high().map_err(|_| CoilError::Enable)?;
            self.enabled = true;
        }
        // `max`/`min` rather than `clamp`: `f32::clamp` asserts its bounds, a panic path the control interrupt must not have.
        let cmd = if command_a.is_finite() { command_a.max(0.0).min(self.config.i_max_a) } else { 0.0 };
        let meas = if measured_a.is_finite() { measured_a } else { cmd };
        let err = cmd - meas;
        let v_bus = self.config.bus_voltage_v;
        let integral = self.integral_v + self.ki_v_per_a_s * self.config.period_s * err;
        let v = self.kp_v_per_a * err + integral;
        let duty = v / v_bus;
        // Conditional integration (anti-windup): keep the new integral only while the output is not saturated
        // in the direction the error pushes it.
        let saturated = (duty >= 1.0 && err > 0.0) || (duty <= 0.0 && err < 0.0);
        if !saturated {
            self.integral_v = integral.max(0.0).min(v_bus);
        }
        let duty = duty.max(0.0).min(1.0);
        let max = self.pwm.max_duty_cycle();
        let ticks = (duty * max as f32 + 0.5) as u16;
        self.pwm.set_duty_cycle(ticks.min(max)).map_err(|_| CoilError::Pwm)?;
        Ok(duty)
    }
}

/// The H-bridge as the control task's actuator: the current loop toward the commanded current, or the safe state.
impl<PWM: SetDutyCycle, EN: OutputPin> crate::board::Coil for CoilDriver<PWM, EN> {
    type Error = CoilError;

    fn apply(&mut self, cmd: &crate::control::Command, measured_a: f32) -> Result<(), CoilError> {
        if cmd.enable {
            self.update(cmd.current_a, measured_a).map(|_| ())
        } else {
            self.disable()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::convert::Infallible;

    /// A PWM channel that records its duty; the coil model below turns the duty into volts.
    struct FakePwm {
        duty: u16,
    }
    impl embedded_hal::pwm::ErrorType for FakePwm {
        type Error = Infallible;
    }
    impl SetDutyCycle for FakePwm {
        fn max_duty_cycle(&self) -> u16 {
            4500
        }
        fn set_duty_cycle(&mut self, duty: u16) -> Result<(), Infallible> {
            assert!(duty <= 4500);
            self.duty = duty;
            Ok(())
        }
    }
    struct FakePin {
        high: bool,
    }
    impl embedded_hal::digital::ErrorType for FakePin {
        type Error = Infallible;
    }
    impl OutputPin for FakePin {
        fn set_low(&mut self) -> Result<(), Infallible> {
            self.high = false;
            Ok(())
        }
        fn set_high(&mut self) -> Result<(), Infallible> {
            self.high = true;
            Ok(())
        }
    }

    /// Exact discretisation of L di/dt = V - R i over one period at constant V (the bridge holds V over the period).
    fn coil_step(i: f64, v: f64, c: &CoilConfig) -> f64 {
        let (r, l, t) = (c.resistance_ohm as f64, c.inductance_h as f64, c.period_s as f64);
        let a = (-r * t / l).exp();
        i * a + (1.0 - a) * v / r
    }

    fn run(cmd_a: f32, steps: usize) -> (std::vec::Vec<f64>, CoilDriver<FakePwm, FakePin>) {
        extern crate std;
        let c = CoilConfig::default();
        let mut d = CoilDriver::new(FakePwm { duty: 7 }, FakePin { high: true }, c).unwrap();
        let mut i = 0.0f64;
        let mut trace = std::vec::Vec::new();
        for _ in 0..steps {
            let duty = d.update(cmd_a, i as f32).unwrap();
            i = coil_step(i, duty as f64 * c.bus_voltage_v as f64, &c);
            trace.push(i);
        }
        (trace, d)
    }

    extern crate std;

    #[test]
    fn step_response_is_first_order_with_the_designed_time_constant() {
        // 0.5 A needs 2.5 V of 24 V: the loop stays linear (no saturation), so the closed loop is the designed
        // first-order lag: i(t) = I (1 - exp(-t / tau)) up to the sampling delay.
        let (trace, d) = run(0.5, 200);
        assert!(d.is_enabled());
        let tau_steps = 10; // 1 ms / 100 us
        let at_tau = trace[tau_steps - 1];
        let expect = 0.5 * (1.0 - (-1.0f64).exp());
        assert!((at_tau - expect).abs() < 0.06 * 0.5, "i(tau) = {at_tau}, first-order {expect}");
        let end = *trace.last().unwrap();
        assert!((end - 0.5).abs() < 1e-3, "steady state {end}");
        // No overshoot worth the name for a first-order design.
        let peak = trace.iter().cloned().fold(0.0, f64::max);
        assert!(peak < 0.5 * 1.02, "peak {peak}");
    }

    #[test]
    fn large_step_saturates_without_windup() {
        // 2 A from zero: the loop saturates at full duty (24 V), then must settle without a windup overshoot.
        let (trace, _) = run(2.0, 400);
        let peak = trace.iter().cloned().fold(0.0, f64::max);
        assert!(peak < 2.0 * 1.03, "peak {peak}");
        assert!((trace.last().unwrap() - 2.0).abs() < 2e-3);
    }

    #[test]
    fn commands_are_clamped_and_disable_is_safe() {
        let c = CoilConfig::default();
        let mut d = CoilDriver::new(FakePwm { duty: 7 }, FakePin { high: true }, c).unwrap();
        assert_eq!(d.pwm.duty, 0, "starts with zero duty");
        assert!(!d.enable.high, "starts disabled");
        assert_eq!(d.update(-1.0, 0.0).unwrap(), 0.0, "negative command is zero current");
        assert_eq!(d.update(f32::NAN, 0.0).unwrap(), 0.0, "NaN command is zero current");
        assert!(d.enable.high);
        let duty = d.update(50.0, 0.0).unwrap();
        assert!(duty <= 1.0 && duty > 0.0);
        d.disable().unwrap();
        assert_eq!(d.pwm.duty, 0);
        assert!(!d.enable.high);
    }

    #[test]
    fn bad_config_names_the_field() {
        let ok = CoilConfig::default();
        assert_eq!(ok.validate(), Ok(()));
        assert_eq!(CoilConfig { resistance_ohm: 0.0, ..ok }.validate(), Err(CoilConfigError::Resistance));
        assert_eq!(CoilConfig { bus_voltage_v: 5.0, ..ok }.validate(), Err(CoilConfigError::BusVoltage));
        assert_eq!(CoilConfig { loop_time_constant_s: 1e-4, ..ok }.validate(), Err(CoilConfigError::LoopTimeConstant));
        assert_eq!(CoilConfig { period_s: f32::NAN, ..ok }.validate(), Err(CoilConfigError::Period));
    }
}
