//! The SIL loop: one control period at a time, plant -> sensors -> controller -> actuator -> plant.
//!
//! The loop is written against two small traits so that the same code runs every case: [`SilPlant`] (what the loop
//! needs from the FE plant, implemented by [`rotor::integrate::Plant`]) and [`Commander`] (who decides the coil
//! current: a constant current, a full-state reference law, or the controller behind a [`super::Transport`]).
//!
//! Timing: the probes are sampled at the start of period k; the command computed from them is held over period k
//! (lockstep link, no transport latency; the driver and fluid lags model the actuator's delay). A period without a
//! valid reply keeps the last command, as the driver's input stage would, until the driver's command watchdog
//! (`actuator.command_timeout_periods`, see [`super::actuator`]) applies the safe current.

use rotor::spec::RotorSpec;
use serde::Serialize;

use super::actuator::{Actuator, ActuatorSettings};
use super::sensors::{Keyphasor, SensorChain, SensorSettings};
use super::stats::FrameCounters;
use super::SilError;

/// What the loop needs from the plant.
pub trait SilPlant {
    /// Integrate `dt_s` with the damper viscosity held at `viscosity_pa_s`.
    fn advance(&mut self, dt_s: f64, viscosity_pa_s: f64) -> Result<(), SilError>;
    fn time_s(&self) -> f64;
    fn spin_angle_rad(&self) -> f64;
    fn speed_rad_s(&self) -> f64;
    fn disc_xy_m(&self) -> [f64; 2];
    fn damper_xy_m(&self) -> [f64; 2];
    /// Damper force on the journal over the last step (N).
    fn sfd_force_n(&self) -> [f64; 2];
    /// Full state (all DOFs, FE order), for the host-only full-state laws.
    fn displacements_m(&self) -> &[f64];
    fn velocities_m_s(&self) -> &[f64];
    /// Spin acceleration (rad/s^2); zero at constant speed.
    fn spin_accel_rad_s2(&self) -> f64;
    /// Forces on the bearing and damper housings at the present state.
    fn transmitted_force(&self) -> rotor::transmitted::TransmittedForce;
    /// Scales the unbalance magnitude from now on.
    fn scale_unbalance(&mut self, factor: f64) -> Result<(), SilError>;
}

/// A sudden change of the unbalance magnitude during a run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct UnbalanceStep {
    /// Plant time of the change (s).
    pub at_s: f64,
    /// New magnitude over the old one.
    pub factor: f64,
}

/// What a commander sees each period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Period index (the sensor frame's sequence number).
    pub seq: u32,
    pub time_s: f64,
    /// Digitised probes `[disc x, disc y, damper x, damper y]` (m).
    pub probes_m: [f64; 4],
    /// Digitised coil current (A).
    pub coil_current_a: f64,
    /// Keyphasor speed (rad/s) and phase since the last pulse (rad).
    pub speed_rad_s: f64,
    pub phase_rad: f64,
}

/// Decides the coil current each period. `plant` is there for host-only laws that read the true state.
pub trait Commander<P: SilPlant + ?Sized> {
    /// The current command (A) for the coming period, or `None` when no valid reply arrived: the driver keeps the
    /// last command, and applies its safe current once `actuator.command_timeout_periods` periods in a row had none.
    fn command_a(&mut self, m: &Measurement, plant: &P) -> Result<Option<f64>, SilError>;
    /// Link counters (zero for host-side commanders).
    fn frames(&self) -> FrameCounters {
        FrameCounters::default()
    }
    /// What the controller reported with its last command (`None` for host-side commanders).
    fn status(&self) -> Option<ControllerStatus> {
        None
    }
    /// Share of the coil's turns that carry the current to the gap this period (1 unless a fault campaign shorts
    /// some).
    fn coil_field_share(&self) -> f64 {
        1.0
    }
}

/// The controller's report in one period, from its actuator frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerStatus {
    pub mode: controller_core::supervisor::Mode,
    pub faults: controller_core::supervisor::Faults,
    /// The observer's disc radius, `sqrt(rho)` of the frame's diagnostics, m.
    pub radius_est_m: f64,
}

/// A fixed coil current: the passive baselines.
#[derive(Debug, Clone, Copy)]
pub struct ConstantCurrent(pub f64);

impl<P: SilPlant + ?Sized> Commander<P> for ConstantCurrent {
    fn command_a(&mut self, _: &Measurement, _: &P) -> Result<Option<f64>, SilError> {
        Ok(Some(self.0))
    }
}

/// Settings of one loop run (everything except the plant and who commands).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LoopSettings {
    pub control_period_s: f64,
    /// Plant integration steps per control period.
    pub plant_substeps: usize,
    pub duration_s: f64,
    pub sensors: SensorSettings,
    pub actuator: ActuatorSettings,
    /// The plant's true field-off viscosity (Pa s).
    pub plant_mu_f_pa_s: f64,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// Keep one trace sample every `record_every` periods (1 = every period).
    pub record_every: usize,
    /// An unbalance change during the run, if any.
    pub unbalance_step: Option<UnbalanceStep>,
}

impl LoopSettings {
    /// The loop of a rig: its control period, sensor chain and actuator, one plant step per period, every period
    /// recorded, the plant's field-off viscosity that of the rig's fluid.
    pub fn new(spec: &RotorSpec, duration_s: f64, seed: u64) -> Self {
        LoopSettings {
            control_period_s: spec.controller.period_s(),
            plant_substeps: 1,
            duration_s,
            sensors: spec.sensors,
            actuator: spec.actuator,
            plant_mu_f_pa_s: spec.sfd.mu_f_pa_s,
            seed,
            record_every: 1,
            unbalance_step: None,
        }
    }

    pub fn validate(&self) -> Result<(), SilError> {
        if !(self.control_period_s.is_finite() && self.control_period_s > 0.0 && self.control_period_s <= 0.01) {
            return Err(SilError::invalid("control.period_s", self.control_period_s, "0 < period <= 0.01 s"));
        }
        if !(1..=1000).contains(&self.plant_substeps) {
            return Err(SilError::invalid("control.plant_substeps", self.plant_substeps, "1 ..= 1000"));
        }
        if !(self.duration_s.is_finite() && self.duration_s > 0.0 && self.duration_s <= 3600.0) {
            return Err(SilError::invalid("duration_s", self.duration_s, "0 < duration <= 3600 s"));
        }
        if let Some(s) = self.unbalance_step {
            if !(s.factor.is_finite() && s.factor >= 0.0 && s.factor <= 100.0) {
                return Err(SilError::invalid("unbalance_factor", s.factor, "0 ..= 100"));
            }
            if !s.at_s.is_finite() {
                return Err(SilError::invalid("at_s", s.at_s, "a finite time"));
            }
        }
        if self.record_every == 0 {
            return Err(SilError::invalid("record_every", 0, ">= 1"));
        }
        self.sensors.validate()?;
        Ok(self.actuator.validate()?)
    }
}

/// Time series of one run (true plant quantities, not the measured ones), one sample per recorded period.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Trace {
    pub time_s: Vec<f64>,
    pub speed_rad_s: Vec<f64>,
    pub disc_x_m: Vec<f64>,
    pub disc_y_m: Vec<f64>,
    pub command_a: Vec<f64>,
    pub coil_current_a: Vec<f64>,
    /// Mean `I^2` over the period (A^2), for the coil power.
    pub current_sq_a2: Vec<f64>,
    pub viscosity_pa_s: Vec<f64>,
    pub damper_force_n: Vec<f64>,
    /// Largest bearing housing force over the period's plant steps (N).
    pub bearing_force_n: Vec<f64>,
    /// Largest magnitude of the total force to ground over the period's plant steps (N).
    pub total_force_n: Vec<f64>,
    /// The driver's command watchdog had tripped: `command_a` is its safe current, not a controller's command.
    pub command_timed_out: Vec<bool>,
    pub damper_x_m: Vec<f64>,
    pub damper_y_m: Vec<f64>,
    /// The controller's mode (`Mode as u8`: 0 startup, 1 running, 2 fault, 3 recovering) and fault flags (the
    /// raw bit set) of the last reply, NaN without a controller or before its first reply.
    pub mode_code: Vec<f64>,
    pub fault_flags: Vec<f64>,
    /// The observer's disc radius the controller reported, m (NaN as above).
    pub radius_est_m: Vec<f64>,
}

impl Trace {
    pub fn len(&self) -> usize {
        self.time_s.len()
    }
    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }
    pub fn disc_radius_m(&self, i: usize) -> f64 {
        self.disc_x_m[i].hypot(self.disc_y_m[i])
    }
}

/// Result of one loop run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LoopRun {
    pub trace: Trace,
    pub frames: FrameCounters,
    pub periods: u64,
    pub wall_s: f64,
    /// CPU time of the thread that ran the loop (s): the cost of the loop alone, whatever else loads the machine.
    pub cpu_s: f64,
}

impl LoopRun {
    fn simulated_s(&self, period_s: f64) -> f64 {
        self.periods as f64 * period_s
    }

    /// Simulated seconds per wall-clock second.
    pub fn realtime_factor(&self, period_s: f64) -> f64 {
        self.simulated_s(period_s) / self.wall_s.max(1e-12)
    }

    /// Simulated seconds per CPU second of the loop's thread (one core).
    pub fn realtime_factor_cpu(&self, period_s: f64) -> f64 {
        self.simulated_s(period_s) / self.cpu_s.max(1e-12)
    }
}

/// Run the loop for `settings.duration_s` from the plant's present state. `initial_current_a` is the coil and
/// fluid state at the start (the plant's state is assumed settled at the matching viscosity).
pub fn run_loop<P: SilPlant + ?Sized, C: Commander<P> + ?Sized>(
    plant: &mut P,
    commander: &mut C,
    settings: &LoopSettings,
    initial_current_a: f64,
) -> Result<LoopRun, SilError> {
    settings.validate()?;
    let start = std::time::Instant::now();
    let cpu0 = thread_cpu_s();
    let mut sensors = SensorChain::new(settings.sensors, settings.seed)?;
    let mut actuator = Actuator::new(settings.actuator, settings.plant_mu_f_pa_s, initial_current_a)?;
    let mut keyphasor = Keyphasor::new(plant.time_s(), plant.spin_angle_rad(), plant.speed_rad_s());
    let t = settings.control_period_s;
    let h = t / settings.plant_substeps as f64;
    let periods = (settings.duration_s / t).round() as u64;
    let mut trace = Trace::default();
    let cap = (periods as usize / settings.record_every) + 1;
    for v in [
        &mut trace.time_s,
        &mut trace.speed_rad_s,
        &mut trace.disc_x_m,
        &mut trace.disc_y_m,
        &mut trace.command_a,
        &mut trace.coil_current_a,
        &mut trace.current_sq_a2,
        &mut trace.viscosity_pa_s,
        &mut trace.damper_force_n,
        &mut trace.bearing_force_n,
        &mut trace.total_force_n,
        &mut trace.damper_x_m,
        &mut trace.damper_y_m,
        &mut trace.mode_code,
        &mut trace.fault_flags,
        &mut trace.radius_est_m,
    ] {
        v.reserve(cap);
    }
    trace.command_timed_out.reserve(cap);
    let mut step_pending = settings.unbalance_step;
    for k in 0..periods {
        let now = plant.time_s();
        if let Some(s) = step_pending.filter(|s| now >= s.at_s - 1e-12) {
            plant.scale_unbalance(s.factor)?;
            step_pending = None;
        }
        keyphasor.update(now, plant.spin_angle_rad());
        let m = Measurement {
            seq: k as u32,
            time_s: now,
            probes_m: sensors.probes_m(plant.disc_xy_m(), plant.damper_xy_m()),
            coil_current_a: sensors.coil_current_a(actuator.coil_current_a()),
            speed_rad_s: keyphasor.speed_rad_s(),
            phase_rad: keyphasor.phase_rad(now),
        };
        let command = actuator.receive(commander.command_a(&m, plant)?);
        let disc = plant.disc_xy_m();
        let damper = plant.damper_xy_m();
        actuator.set_field_share(commander.coil_field_share());
        let step = actuator.step(command, t);
        let mut forces = rotor::transmitted::ForceMaxima::default();
        for _ in 0..settings.plant_substeps {
            plant.advance(h, step.viscosity_pa_s)?;
            forces.include(&plant.transmitted_force());
        }
        if (k as usize).is_multiple_of(settings.record_every) {
            trace.time_s.push(now);
            trace.speed_rad_s.push(plant.speed_rad_s());
            trace.disc_x_m.push(disc[0]);
            trace.disc_y_m.push(disc[1]);
            trace.command_a.push(command);
            trace.coil_current_a.push(step.coil_current_a);
            trace.current_sq_a2.push(step.current_sq_mean_a2);
            trace.viscosity_pa_s.push(step.viscosity_pa_s);
            trace.damper_force_n.push(forces.damper_max);
            trace.bearing_force_n.push(forces.bearing_max);
            trace.total_force_n.push(forces.total_max);
            trace.command_timed_out.push(actuator.command_timed_out());
            trace.damper_x_m.push(damper[0]);
            trace.damper_y_m.push(damper[1]);
            let st = commander.status();
            trace.mode_code.push(st.map_or(f64::NAN, |s| f64::from(s.mode as u8)));
            trace.fault_flags.push(st.map_or(f64::NAN, |s| f64::from(s.faults.0)));
            trace.radius_est_m.push(st.map_or(f64::NAN, |s| s.radius_est_m));
        }
    }
    let cpu_s = thread_cpu_s() - cpu0;
    Ok(LoopRun { trace, frames: commander.frames(), periods, wall_s: start.elapsed().as_secs_f64(), cpu_s })
}

/// CPU time consumed by the calling thread (s); 0 where the clock is unavailable.
pub fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes one timespec through a valid pointer and has no other effect.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc == 0 {
        ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
    } else {
        0.0
    }
}

impl SilPlant for rotor::integrate::Plant {
    fn advance(&mut self, dt_s: f64, viscosity_pa_s: f64) -> Result<(), SilError> {
        rotor::integrate::Plant::advance(self, dt_s, viscosity_pa_s).map_err(|e| SilError::Plant(e.to_string()))
    }
    fn time_s(&self) -> f64 {
        rotor::integrate::Plant::time_s(self)
    }
    fn spin_angle_rad(&self) -> f64 {
        rotor::integrate::Plant::spin_angle_rad(self)
    }
    fn speed_rad_s(&self) -> f64 {
        rotor::integrate::Plant::speed_rad_s(self)
    }
    fn disc_xy_m(&self) -> [f64; 2] {
        rotor::integrate::Plant::disc_xy_m(self)
    }
    fn damper_xy_m(&self) -> [f64; 2] {
        rotor::integrate::Plant::damper_xy_m(self)
    }
    fn sfd_force_n(&self) -> [f64; 2] {
        rotor::integrate::Plant::sfd_force_n(self)
    }
    fn displacements_m(&self) -> &[f64] {
        rotor::integrate::Plant::displacements_m(self)
    }
    fn velocities_m_s(&self) -> &[f64] {
        rotor::integrate::Plant::velocities_m_s(self)
    }
    fn spin_accel_rad_s2(&self) -> f64 {
        self.profile().accel_rad_s2(rotor::integrate::Plant::time_s(self))
    }
    fn transmitted_force(&self) -> rotor::transmitted::TransmittedForce {
        rotor::transmitted::transmitted_force(self)
    }
    fn scale_unbalance(&mut self, factor: f64) -> Result<(), SilError> {
        rotor::integrate::Plant::scale_unbalance(self, factor).map_err(|e| SilError::Plant(e.to_string()))
    }
}

/// One revolution of a trace: its sample range and the largest disc radius in it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Revolution {
    pub from: usize,
    /// One past the last sample.
    pub to: usize,
    pub radius_max_m: f64,
}

impl Revolution {
    /// The speed at the revolution's middle sample (rpm): where an envelope against speed puts it.
    pub fn speed_rpm(&self, tr: &Trace) -> f64 {
        tr.speed_rad_s[(self.from + self.to - 1) / 2] * 60.0 / std::f64::consts::TAU
    }

    /// The time of the revolution's last sample: its maximum is known from then on, so an envelope against time
    /// puts it there.
    pub fn end_s(&self, tr: &Trace) -> f64 {
        tr.time_s[self.to - 1]
    }
}

/// The trace cut into consecutive revolutions (at the speed of each one's first sample).
pub fn revolutions(tr: &Trace) -> Vec<Revolution> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < tr.len() {
        let w = tr.speed_rad_s[i].max(1e-6);
        let t_end = tr.time_s[i] + std::f64::consts::TAU / w;
        let mut j = i;
        let mut rmax: f64 = 0.0;
        while j < tr.len() && tr.time_s[j] < t_end {
            rmax = rmax.max(tr.disc_radius_m(j));
            j += 1;
        }
        let to = j.max(i + 1);
        out.push(Revolution { from: i, to, radius_max_m: rmax });
        i = to;
    }
    out
}
