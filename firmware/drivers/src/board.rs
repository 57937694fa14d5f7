//! The board abstraction: what the control task needs from a board. The board's parts are reached through small
//! traits of this crate ([`Adc`], [`Coil`], [`Shaft`], [`Watchdog`], [`CycleCounter`]) and `embedded-io` for the
//! link; the drivers here implement them over `embedded-hal` 1.0 (the AD7606 on an `SpiDevice`, the coil's
//! H-bridge on `SetDutyCycle` + `OutputPin`, the keyphasor on a timer capture), and a board without those parts
//! implements them over what it has (the QEMU board: the plant's sensor frame in, the actuator frame out).
//!
//! A board (the STM32F446 NUCLEO, the QEMU board, or a host fake in tests) implements [`Board`] by handing out
//! mutable access to its parts at once through [`BoardIo`], so the control task can use several of them in one
//! step.

use controller_core::protocol::ActuatorFrame;

// The values the traits speak are defined here, so the drivers that implement the traits depend on this module
// and not the other way round.

/// One simultaneous sample in SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Sample {
    /// [disc x, disc y, damper x, damper y], m.
    pub probes_m: [f32; 4],
    /// Coil current, A.
    pub coil_current_a: f32,
}

/// Speed and angle estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ShaftState {
    pub speed_rad_s: f32,
    /// Spin angle since the keyphasor mark, in [0, 2 pi).
    pub angle_rad: f32,
    /// False when no recent pulse supports the estimate (speed and angle are then zero).
    pub valid: bool,
}

/// What the controller decides each period.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Command {
    /// Coil current set-point, A (clamped by the coil driver to [0, i_max]).
    pub current_a: f32,
    /// False: safe state (bridge disabled, zero field = passive damper at the fluid's base viscosity).
    pub enable: bool,
    /// The controller's whole answer for the period (mode, faults, diagnostics): a board whose actuator is a
    /// simulated plant (PIL) sends it as the plant's input; a bridge uses only the two fields above.
    pub report: ActuatorFrame,
}

/// Why a period has no usable sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum SampleError {
    /// The converter failed (bus or pin error, timeout, a clipped or implausible code): the controller gets
    /// non-finite values, which put the coil in the safe current at once.
    Failed,
    /// No measurement came this period (in PIL: the period's frame did not decode): the period runs as the
    /// controller's tick (prediction only, watchdog), as a lost frame does in the software-in-the-loop.
    Missing,
}

/// The period's sampling front end: the probes and the coil current at one instant.
pub trait Adc {
    /// Starts this period's conversion (all channels sample together).
    fn start_conversion(&mut self) -> Result<(), SampleError>;
    /// The finished conversion in SI units, polling for its end at most `max_polls` times.
    fn read(&mut self, max_polls: u32) -> Result<Sample, SampleError>;
    /// `(seq, time_us)` of the period when the front end carries the time base itself: in PIL the simulated
    /// plant stamps its frames, and the controller must see its stamps to compute what the SIL computes.
    /// `None` (a real converter): the control task stamps the period with its own counter and cycle clock.
    fn stamp(&self) -> Option<(u32, u64)> {
        None
    }
}

/// The coil's actuator: the H-bridge and its current loop on a real board.
pub trait Coil {
    type Error;
    /// Drives the coil for this period: `cmd` (the commanded current, or the safe state when not enabled, and
    /// the controller's whole answer), `measured_a` the period's measured coil current (NaN when unknown).
    fn apply(&mut self, cmd: &Command, measured_a: f32) -> Result<(), Self::Error>;
    /// As [`Self::apply`], with `encoded` the actuator frame of `cmd.report` when the period has already encoded
    /// it (its telemetry): a board that sends the report as a frame copies these bytes rather than encoding the
    /// same frame twice in one period.
    fn apply_encoded(&mut self, cmd: &Command, measured_a: f32, encoded: Option<&[u8]>) -> Result<(), Self::Error> {
        let _ = encoded;
        self.apply(cmd, measured_a)
    }
}

/// The shaft's speed and spin angle this period.
pub trait Shaft {
    fn shaft(&mut self) -> ShaftState;
}

/// An independent watchdog: fed only when a control step completed in time.
pub trait Watchdog {
    fn feed(&mut self);
}

/// A free-running cycle counter for the step's own timing (DWT CYCCNT on the STM32), wrapping u32.
pub trait CycleCounter {
    fn now_cycles(&self) -> u32;
}

/// Mutable access to every part of a board at once.
pub struct BoardIo<'a, B: Board + ?Sized> {
    pub adc: &'a mut B::Adc,
    pub coil: &'a mut B::Coil,
    pub shaft: &'a mut B::Shaft,
    pub serial: &'a mut B::Serial,
    pub watchdog: &'a mut B::Watchdog,
    pub cycles: &'a B::Cycles,
}

/// A control board.
pub trait Board {
    type Adc: Adc;
    type Coil: Coil;
    type Shaft: Shaft;
    /// Frame and telemetry link (non-blocking use through the `*Ready` traits).
    type Serial: embedded_io::Read + embedded_io::ReadReady + embedded_io::Write + embedded_io::WriteReady;
    type Watchdog: Watchdog;
    type Cycles: CycleCounter;

    /// Core clock, Hz (the unit of [`CycleCounter`]).
    fn core_clock_hz(&self) -> u32;
    fn io(&mut self) -> BoardIo<'_, Self>;
    /// True when the next control tick already fired while this step ran (the step overran its period).
    fn next_tick_pending(&mut self) -> bool;
}
