//! Plant side of the actuator: current driver (command watchdog, first-order current lag), MR-fluid response lag
//! and the current-to-viscosity map of the damper's fluid.
//!
//! The controller commands a coil current once per control period; the coil current follows with the driver's lag,
//! the fluid's plastic viscosity follows the field with its own lag. Both are first-order, so the cascade has an exact
//! zero-order-hold solution; the plant sees the mean viscosity of each period (the integrator holds viscosity constant
//! over a step). `paper` mode sets both lags to zero: the viscosity jumps to the commanded value, as in the paper.
//!
//! Command watchdog (the driver board's own rule; the paper has no driver): a period in which no valid actuator
//! frame arrives keeps the last command, up to `command_timeout_periods - 1` such periods in a row; the
//! `command_timeout_periods`-th consecutive period without one, and every further one, is driven at
//! `safe_current_a`, the current the controller's supervisor applies on a fault. The first valid command ends it:
//! the driver follows that command in the period it arrives. So a broken reply path (controller -> driver) has a
//! defined safe state, as a broken sensor path has one in the controller. See [`CommandWatchdog`].

use super::SilError;

pub use rotor::rig::ActuatorSettings;

/// The coil driver's command watchdog: which command the driver holds each period, given whether a valid one
/// arrived (see the module doc for the rule).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandWatchdog {
    timeout_periods: u32,
    safe_current_a: f64,
    /// Consecutive periods without a valid command so far (saturating).
    missing_periods: u32,
    /// The last valid command (A).
    last_a: f64,
}

impl CommandWatchdog {
    /// A watchdog holding `initial_a` as if it had just arrived.
    pub fn new(timeout_periods: u32, safe_current_a: f64, initial_a: f64) -> Self {
        CommandWatchdog { timeout_periods, safe_current_a, missing_periods: 0, last_a: initial_a }
    }

    /// The command to apply over this period; `received`: the valid command that arrived in it, if any.
    pub fn command_a(&mut self, received: Option<f64>) -> f64 {
        match received {
            Some(c) => {
                self.missing_periods = 0;
                self.last_a = c;
                c
            }
            None => {
                self.missing_periods = self.missing_periods.saturating_add(1);
                if self.tripped() {
                    self.safe_current_a
                } else {
                    self.last_a
                }
            }
        }
    }

    /// Whether this period is driven at the safe current because no valid command came for too long.
    pub fn tripped(&self) -> bool {
        self.missing_periods >= self.timeout_periods
    }
}

/// State of the driver + fluid cascade. The fluid state is kept in amperes (the current the present viscosity
/// corresponds to), so the map is applied once, linearly, at the output.
#[derive(Debug, Clone, Copy)]
pub struct Actuator {
    settings: ActuatorSettings,
    mu_f_pa_s: f64,
    coil_a: f64,
    fluid_a: f64,
    watchdog: CommandWatchdog,
    /// Share of the coil's turns that carry its current to the gap (1; less with shorted turns).
    field_share: f64,
    /// The response coefficients of the last step length (they depend on it and the time constants only; every
    /// period of a run has the same length, and their exponentials were most of a step's cost).
    coef: Option<StepCoef>,
}

/// What the actuator did over one period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorStep {
    /// Coil current at the end of the period (A).
    pub coil_current_a: f64,
    /// Mean of `I^2` over the period (A^2), for the coil power.
    pub current_sq_mean_a2: f64,
    /// Mean plastic viscosity over the period, what the plant sees (Pa s).
    pub viscosity_pa_s: f64,
}

impl Actuator {
    /// `mu_f_pa_s` is the plant's (true) field-off viscosity; the controller may believe another one.
    pub fn new(settings: ActuatorSettings, mu_f_pa_s: f64, initial_current_a: f64) -> Result<Self, SilError> {
        settings.validate()?;
        if !(mu_f_pa_s.is_finite() && mu_f_pa_s > 0.0) {
            return Err(SilError::invalid("sfd.mu_f_pa_s", mu_f_pa_s, "a finite value > 0"));
        }
        let i0 = initial_current_a.clamp(0.0, settings.i_max_a);
        // the initial current is the command in force when the loop starts (saturated only when applied, by `step`)
        let watchdog =
            CommandWatchdog::new(settings.command_timeout_periods, settings.safe_current_a, initial_current_a);
        Ok(Actuator { settings, mu_f_pa_s, coil_a: i0, fluid_a: i0, watchdog, field_share: 1.0, coef: None })
    }

    /// What the driver's input stage does with this period's command (`None`: no valid actuator frame arrived):
    /// returns the command to [`Actuator::step`] with, after the command watchdog.
    pub fn receive(&mut self, command_a: Option<f64>) -> f64 {
        self.watchdog.command_a(command_a)
    }

    /// Whether the command watchdog holds the safe current this period.
    pub fn command_timed_out(&self) -> bool {
        self.watchdog.tripped()
    }

    pub fn settings(&self) -> &ActuatorSettings {
        &self.settings
    }

    pub fn coil_current_a(&self) -> f64 {
        self.coil_a
    }

    /// Shorted turns: the driver still regulates the current it measures, but only `share` (0..=1) of the turns
    /// carry it to the gap, so the field - and the fluid's current-equivalent - follows `share` times the current.
    pub fn set_field_share(&mut self, share: f64) {
        self.field_share = if share.is_finite() { share.clamp(0.0, 1.0) } else { 1.0 };
    }

    /// Viscosity the fluid has now (Pa s).
    pub fn viscosity_pa_s(&self) -> f64 {
        self.mu_f_pa_s + self.settings.k_mu_pa_s_per_a * self.fluid_a
    }

    /// Hold `command_a` (saturated to `[0, i_max]`; a non-finite command means 0) for `dt_s`.
    pub fn step(&mut self, command_a: f64, dt_s: f64) -> ActuatorStep {
        let u = if command_a.is_finite() { command_a.clamp(0.0, self.settings.i_max_a) } else { 0.0 };
        let (t1, t2) = (self.settings.coil_lag_s, self.settings.fluid_lag_s);
        let (a0, z0) = (self.coil_a, self.fluid_a);
        let c = match self.coef {
            Some(c) if c.dt_s == dt_s => c,
            _ => {
                let c = StepCoef {
                    dt_s,
                    coil: Lag::new(t1, dt_s),
                    coil_sq: Lag::new(0.5 * t1, dt_s),
                    cascade: Cascade::new(t1, t2, dt_s),
                };
                self.coef = Some(c);
                c
            }
        };
        let a1 = u + (a0 - u) * c.coil.decay;
        // Mean of I^2 over the period for I(t) = u + d e^{-t/t1}: u^2 + 2 u d m1 + d^2 m2.
        let d = a0 - u;
        let sq_mean = u * u + 2.0 * u * d * c.coil.mean_decay + d * d * c.coil_sq.mean_decay;
        // the coil lag is linear, so `share x current` obeys it with `share x u`: the fluid follows that exactly
        let f = self.field_share;
        let (z1, z_mean) = c.cascade.apply(f * u, f * a0, z0);
        self.coil_a = a1;
        self.fluid_a = z1;
        ActuatorStep {
            coil_current_a: a1,
            current_sq_mean_a2: sq_mean,
            viscosity_pa_s: self.mu_f_pa_s + self.settings.k_mu_pa_s_per_a * z_mean,
        }
    }
}

/// The response coefficients of one step length `dt_s`: the coil's lag, the lag of the square of its decaying part
/// (time constant `t1 / 2`), and the coil-fluid cascade.
#[derive(Debug, Clone, Copy)]
struct StepCoef {
    dt_s: f64,
    coil: Lag,
    coil_sq: Lag,
    cascade: Cascade,
}

/// `e^{-dt/tau}` and its mean over `[0, dt]`; a zero time constant is an instant response.
#[derive(Debug, Clone, Copy)]
struct Lag {
    decay: f64,
    mean_decay: f64,
}

impl Lag {
    fn new(tau_s: f64, dt_s: f64) -> Self {
        if tau_s <= 0.0 || dt_s <= 0.0 {
            return Lag { decay: if dt_s <= 0.0 { 1.0 } else { 0.0 }, mean_decay: if dt_s <= 0.0 { 1.0 } else { 0.0 } };
        }
        let r = dt_s / tau_s;
        let decay = (-r).exp();
        // (1 - e^{-r}) / r, with the series near r = 0 to avoid cancellation.
        let mean_decay = if r < 1e-6 { 1.0 - 0.5 * r } else { -(-r).exp_m1() / r };
        Lag { decay, mean_decay }
    }
}

/// Exact response of `a' = (u - a)/t1`, `z' = (a - z)/t2` under a constant `u` over a step `dt`: the coefficients,
/// which depend on `(t1, t2, dt)` only.
#[derive(Debug, Clone, Copy)]
enum Cascade {
    /// The fluid follows the coil instantly: z = a.
    FluidInstant(Lag),
    /// The coil jumps to u at once; only the fluid lag remains.
    CoilInstant(Lag),
    /// Repeated pole: `z - u = dz e^{-t/tau} + da (t/tau) e^{-t/tau}`; `r = dt/tau` and `m`, the mean of
    /// `(t/tau) e^{-t/tau}` over `[0, dt]`.
    Repeated { l2: Lag, r: f64, m: f64 },
    /// Distinct poles, `g = t1 / (t1 - t2)`.
    Distinct { l1: Lag, l2: Lag, g: f64 },
}

impl Cascade {
    fn new(t1: f64, t2: f64, dt: f64) -> Self {
        if t2 <= 0.0 {
            return Cascade::FluidInstant(Lag::new(t1, dt));
        }
        if t1 <= 0.0 {
            return Cascade::CoilInstant(Lag::new(t2, dt));
        }
        let l2 = Lag::new(t2, dt);
        if (t1 - t2).abs() <= 1e-9 * t1.max(t2) {
            let r = dt / t1;
            // mean of (t/tau) e^{-t/tau} over [0, dt] = (1 - (1 + r) e^{-r}) / r
            let m = (1.0 - (1.0 + r) * (-r).exp()) / r;
            return Cascade::Repeated { l2, r, m };
        }
        Cascade::Distinct { l1: Lag::new(t1, dt), l2, g: t1 / (t1 - t2) }
    }

    /// `z(dt)` and the mean of `z` over the step from `(a0, z0)` under `u`.
    fn apply(&self, u: f64, a0: f64, z0: f64) -> (f64, f64) {
        let (da, dz) = (a0 - u, z0 - u);
        match *self {
            Cascade::FluidInstant(l1) => (u + da * l1.decay, u + da * l1.mean_decay),
            Cascade::CoilInstant(l2) => (u + dz * l2.decay, u + dz * l2.mean_decay),
            Cascade::Repeated { l2, r, m } => (u + dz * l2.decay + da * r * l2.decay, u + dz * l2.mean_decay + da * m),
            Cascade::Distinct { l1, l2, g } => (
                u + dz * l2.decay + da * g * (l1.decay - l2.decay),
                u + dz * l2.mean_decay + da * g * (l1.mean_decay - l2.mean_decay),
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use controller_core::supervisor::SupervisorConfig;

    /// Fine explicit substepping of the two ODEs: the independent reference for the closed forms.
    fn brute(u: f64, a0: f64, z0: f64, t1: f64, t2: f64, dt: f64) -> (f64, f64, f64, f64) {
        let n = 200_000;
        let h = dt / n as f64;
        let (mut a, mut z) = (a0, z0);
        let (mut za, mut a2) = (0.0, 0.0);
        for _ in 0..n {
            // midpoint rule
            let am = a + 0.5 * h * (u - a) / t1;
            let zm = z + 0.5 * h * (a - z) / t2;
            za += zm * h;
            a2 += am * am * h;
            a += h * (u - am) / t1;
            z += h * (am - zm) / t2;
        }
        (a, z, za / dt, a2 / dt)
    }

    #[test]
    fn cascade_matches_fine_integration() {
        for &(t1, t2) in &[(1e-3, 2e-3), (2e-3, 1e-3), (1e-3, 1e-3), (5e-4, 3e-3)] {
            let s = ActuatorSettings { coil_lag_s: t1, fluid_lag_s: t2, ..Default::default() };
            let mut act = Actuator::new(s, 0.061, 0.3).unwrap();
            act.fluid_a = 1.1;
            let r = act.step(1.7, 4e-4);
            let (a, z, zm, a2) = brute(1.7, 0.3, 1.1, t1, t2, 4e-4);
            assert!((r.coil_current_a - a).abs() < 1e-9, "{t1} {t2}: coil {} vs {a}", r.coil_current_a);
            assert!((act.fluid_a - z).abs() < 1e-9, "{t1} {t2}: fluid {} vs {z}", act.fluid_a);
            assert!((r.viscosity_pa_s - (0.061 + 0.25 * zm)).abs() < 1e-9);
            assert!((r.current_sq_mean_a2 - a2).abs() < 1e-8, "{} vs {a2}", r.current_sq_mean_a2);
        }
    }

    /// Shorted turns: the coil current (what the driver senses) still reaches the command, the fluid settles at
    /// the map of `share x current`, and the transient equals the cascade fed with the scaled command exactly.
    #[test]
    fn shorted_turns_scale_the_field_not_the_current() {
        let s = ActuatorSettings::default();
        let (mut short, mut scaled) = (Actuator::new(s, 0.061, 1.0).unwrap(), Actuator::new(s, 0.061, 0.5).unwrap());
        short.fluid_a = 0.5;
        short.set_field_share(0.5);
        for _ in 0..1000 {
            let (a, b) = (short.step(2.0, 1e-4), scaled.step(1.0, 1e-4));
            assert!((a.viscosity_pa_s - b.viscosity_pa_s).abs() < 1e-12);
        }
        assert!((short.coil_current_a() - 2.0).abs() < 1e-12);
        assert!((short.viscosity_pa_s() - (0.061 + 0.25 * 1.0)).abs() < 1e-12);
    }

    #[test]
    fn step_response_reaches_the_map_and_paper_mode_is_instant() {
        let s = ActuatorSettings::default();
        let mut act = Actuator::new(s, 0.061, 0.0).unwrap();
        for _ in 0..1000 {
            act.step(2.0, 1e-4);
        }
        // 0.1 s = 100 coil and 50 fluid time constants.
        assert!((act.viscosity_pa_s() - 0.561).abs() < 1e-12);
        let mut p = Actuator::new(s.paper(), 0.061, 0.0).unwrap();
        let r = p.step(1.0, 1e-4);
        assert_eq!(r.viscosity_pa_s, 0.061 + 0.25);
        assert_eq!(r.current_sq_mean_a2, 1.0);
        // Saturation and non-finite commands.
        assert_eq!(p.step(9.0, 1e-4).coil_current_a, 2.0);
        assert_eq!(p.step(f64::NAN, 1e-4).coil_current_a, 0.0);
        assert_eq!(p.step(-1.0, 1e-4).viscosity_pa_s, 0.061);
    }

    #[test]
    fn bad_settings_name_the_field() {
        let s = ActuatorSettings { fluid_lag_s: -1.0, ..Default::default() };
        let e = Actuator::new(s, 0.061, 0.0).unwrap_err().to_string();
        assert!(e.contains("actuator.fluid_lag_s"), "{e}");
        for n in [0, 1001] {
            let s = ActuatorSettings { command_timeout_periods: n, ..Default::default() };
            let e = s.validate().unwrap_err().to_string();
            assert!(e.contains("actuator.command_timeout_periods") && e.contains("1..=1000"), "{e}");
        }
        for i in [-0.1, 2.5, f64::NAN] {
            let s = ActuatorSettings { safe_current_a: i, ..Default::default() };
            let e = s.validate().unwrap_err().to_string();
            assert!(e.contains("actuator.safe_current_a"), "{e}");
        }
        // both ends of the range are accepted
        for n in [1, 1000] {
            assert!(ActuatorSettings { command_timeout_periods: n, ..Default::default() }.validate().is_ok());
        }
    }

    #[test]
    fn driver_defaults_are_the_supervisors() {
        let (a, s) = (ActuatorSettings::default(), SupervisorConfig::default());
        assert_eq!(a.command_timeout_periods, s.watchdog_periods);
        assert_eq!(a.safe_current_a, f64::from(s.safe_current_a));
    }

    /// The watchdog on a scripted input: `n` valid commands, then gaps of every length up to past the timeout,
    /// each followed by a valid command.
    #[test]
    fn command_watchdog_trips_exactly_after_the_timeout_and_recovers_on_the_first_valid_command() {
        for n in [1u32, 2, 10] {
            let safe = 0.7;
            let mut w = CommandWatchdog::new(n, safe, 0.0);
            assert_eq!(w.command_a(Some(1.5)), 1.5);
            for gap in 1..=(n + 3) {
                for missing in 1..=gap {
                    let c = w.command_a(None);
                    if missing < n {
                        assert!(!w.tripped(), "n {n}: tripped after {missing} missing periods");
                        assert_eq!(c, 1.5, "n {n}: holds the last command");
                    } else {
                        assert!(w.tripped(), "n {n}: not tripped after {missing} missing periods");
                        assert_eq!(c, safe, "n {n}, missing {missing}");
                    }
                }
                // the first valid command is followed at once, and the count starts again
                assert_eq!(w.command_a(Some(0.2)), 0.2);
                assert!(!w.tripped());
                assert_eq!(w.command_a(Some(1.5)), 1.5);
            }
        }
    }

    /// Through the actuator: the coil settles at the safe current while the link is dead and returns to the
    /// commanded one afterwards (the coil lag still applies: the watchdog sets the command, not the current).
    #[test]
    fn a_dead_reply_path_drives_the_coil_to_the_safe_current() {
        let s = ActuatorSettings::default();
        let mut act = Actuator::new(s, 0.061, 2.0).unwrap();
        let mut cmds = Vec::new();
        for k in 0..1000 {
            let c = act.receive(if k < 500 { None } else { Some(0.0) });
            cmds.push((c, act.command_timed_out()));
            act.step(c, 1e-4);
            if k == 499 {
                // 50 coil time constants at the safe current
                assert!((act.coil_current_a() - s.safe_current_a).abs() < 1e-12, "{}", act.coil_current_a());
            }
        }
        let n = s.command_timeout_periods as usize;
        assert!(cmds[..n - 1].iter().all(|&(c, t)| c == 2.0 && !t));
        assert!(cmds[n - 1..500].iter().all(|&(c, t)| c == s.safe_current_a && t));
        assert!(cmds[500..].iter().all(|&(c, t)| c == 0.0 && !t));
        assert!(act.coil_current_a().abs() < 1e-12);
    }
}
