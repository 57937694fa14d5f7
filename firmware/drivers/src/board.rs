//! The board abstraction: what the control task needs from a board, reached only through `embedded-hal` 1.0 and
//! `embedded-io` traits plus two small traits that `embedded-hal` 1.0 does not have (keyphasor capture, watchdog).
//!
//! A board (the STM32F446 NUCLEO, or a host fake in tests) implements [`Board`] by handing out mutable access to
//! its parts at once through [`BoardIo`], so the control task can use several of them in one step.

use crate::ad7606::Ad7606;
use crate::coil::CoilDriver;
use crate::keyphasor::Keyphasor;
use embedded_hal::digital::{InputPin, OutputPin};
use embedded_hal::pwm::SetDutyCycle;
use embedded_hal::spi::SpiDevice;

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
    pub adc: &'a mut Ad7606<B::AdcSpi, B::Convst, B::Busy>,
    pub coil: &'a mut CoilDriver<B::Pwm, B::CoilEnable>,
    pub keyphasor: &'a mut B::Keyphasor,
    pub serial: &'a mut B::Serial,
    pub watchdog: &'a mut B::Watchdog,
    pub cycles: &'a B::Cycles,
}

/// A control board.
pub trait Board {
    /// The ADC's SPI device (chip select included).
    type AdcSpi: SpiDevice;
    type Convst: OutputPin;
    type Busy: InputPin;
    /// H-bridge PWM input.
    type Pwm: SetDutyCycle;
    /// H-bridge enable.
    type CoilEnable: OutputPin;
    type Keyphasor: Keyphasor;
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
