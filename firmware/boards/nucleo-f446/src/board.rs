//! The NUCLEO-F446RE as a [`Board`]: pin and peripheral assignment, clocks, and the two small traits that
//! `embedded-hal` 1.0 lacks (keyphasor capture on TIM2, independent watchdog).
//!
//! | function            | pin (Arduino header)      | peripheral                          |
//! |---------------------|---------------------------|-------------------------------------|
//! | ADC SCLK/DOUTA/DIN  | PA5 (D13) / PA6 (D12) / PA7 (D11) | SPI1, mode 2, 11.25 MHz     |
//! | ADC CS              | PB6 (D10)                 | GPIO (embedded-hal-bus ExclusiveDevice) |
//! | ADC CONVST A+B      | PA10 (D2)                 | GPIO out                            |
//! | ADC BUSY            | PB5 (D4)                  | GPIO in                             |
//! | ADC RESET           | PB4 (D5)                  | GPIO out, pulsed at start-up        |
//! | coil bridge PWM     | PA8 (D7)                  | TIM1 CH1, 20 kHz                    |
//! | coil bridge enable  | PC7 (D9)                  | GPIO out                            |
//! | keyphasor           | PA0 (A0)                  | TIM2 CH1 capture, 90 MHz, 32 bit    |
//! | frames / telemetry  | PA2 / PA3                 | USART2 = ST-LINK VCP, 921600 8N1    |

use core::convert::Infallible;
use cortex_m::peripheral::DWT;
use embedded_hal_bus::spi::ExclusiveDevice;
use mrsfd_drivers::ad7606::{Ad7606, Ad7606Config};
use mrsfd_drivers::board::{Board, BoardIo, CycleCounter, Watchdog};
use mrsfd_drivers::coil::{CoilConfig, CoilDriver};
use mrsfd_drivers::keyphasor::{KeyCapture, Keyphasor};
use stm32f4xx_hal::gpio::{Input, Output, PushPull, PA10, PB5, PB6, PC7};
use stm32f4xx_hal::pac::{self, TIM2, TIM3, USART2};
use stm32f4xx_hal::prelude::*;
use stm32f4xx_hal::rcc::Config;
use stm32f4xx_hal::serial::{self, Rx, Tx};
use stm32f4xx_hal::spi::Spi;
use stm32f4xx_hal::timer::{
    CaptureChannel, CaptureExt, CaptureHzManager, CapturePolarity, CounterHz, Event, Flag, PwmChannel,
};
use stm32f4xx_hal::watchdog::IndependentWatchdog;

/// Keyphasor capture timer rate (TIM2 at the APB1 timer clock, no prescaling).
pub const KEYPHASOR_TICK_HZ: u32 = 90_000_000;

type AdcSpi = ExclusiveDevice<Spi<pac::SPI1>, PB6<Output<PushPull>>, embedded_hal_bus::spi::NoDelay>;

/// Why board bring-up failed.
#[derive(Clone, Copy, Debug, defmt::Format)]
pub enum InitError {
    Clocks,
    Serial,
    Timer,
    Adc(mrsfd_drivers::ad7606::ConfigError),
    Coil(mrsfd_drivers::coil::CoilConfigError),
}

/// TIM2 channel 1 capture: the last edge and the period between the last two.
pub struct KeyphasorCapture {
    timer: CaptureHzManager<TIM2>,
    ch: CaptureChannel<TIM2, 0>,
    last: KeyCapture,
    seen: u8,
}

impl Keyphasor for KeyphasorCapture {
    fn capture(&mut self) -> KeyCapture {
        if self.timer.flags().contains(Flag::C1) {
            let edge = self.ch.get_capture();
            self.timer.clear_flags(Flag::C1);
            if self.seen > 0 {
                self.last.period_ticks = edge.wrapping_sub(self.last.last_edge_ticks);
            }
            self.seen = self.seen.saturating_add(1);
            self.last.last_edge_ticks = edge;
        }
        // SAFETY: read-only access to TIM2's counter register, owned by `self.timer`.
        self.last.now_ticks = unsafe { (*TIM2::ptr()).cnt().read().bits() };
        self.last
    }
}

pub struct Iwdg(IndependentWatchdog);

impl Watchdog for Iwdg {
    fn feed(&mut self) {
        self.0.feed();
    }
}

pub struct Cycles;

impl CycleCounter for Cycles {
    fn now_cycles(&self) -> u32 {
        DWT::cycle_count()
    }
}

/// USART2 as a non-blocking `embedded-io` port (the HAL gives Write on Tx only; Rx is read through `nb`).
pub struct Vcp {
    tx: Tx<USART2>,
    rx: Rx<USART2>,
}

impl embedded_io::ErrorType for Vcp {
    type Error = serial::Error;
}

impl embedded_io::Read for Vcp {
    /// Returns the bytes already received (at least one if `read_ready` said so); never waits for more.
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, serial::Error> {
        let mut n = 0;
        while n < buf.len() {
            match embedded_hal_nb::serial::Read::read(&mut self.rx) {
                Ok(b) => {
                    buf[n] = b;
                    n += 1;
                }
                Err(nb::Error::WouldBlock) => break,
                Err(nb::Error::Other(e)) => return Err(e),
            }
        }
        Ok(n)
    }
}

impl embedded_io::ReadReady for Vcp {
    fn read_ready(&mut self) -> Result<bool, serial::Error> {
        Ok(self.rx.is_rx_not_empty())
    }
}

impl embedded_io::Write for Vcp {
    fn write(&mut self, buf: &[u8]) -> Result<usize, serial::Error> {
        embedded_io::Write::write(&mut self.tx, buf)
    }
    fn flush(&mut self) -> Result<(), serial::Error> {
        embedded_io::Write::flush(&mut self.tx)
    }
}

impl embedded_io::WriteReady for Vcp {
    fn write_ready(&mut self) -> Result<bool, serial::Error> {
        Ok(self.tx.is_tx_empty())
    }
}

pub struct Nucleo {
    adc: Ad7606<AdcSpi, PA10<Output<PushPull>>, PB5<Input>>,
    coil: CoilDriver<PwmChannel<pac::TIM1, 0>, PC7<Output<PushPull>>>,
    keyphasor: KeyphasorCapture,
    serial: Vcp,
    watchdog: Iwdg,
    cycles: Cycles,
    tick: CounterHz<TIM3>,
    core_clock_hz: u32,
}

impl Nucleo {
    pub fn init(dp: pac::Peripherals, mut cp: cortex_m::Peripherals, control_hz: u32) -> Result<Self, InitError> {
        let mut rcc = dp.RCC.freeze(Config::hse(8.MHz()).bypass_hse_oscillator().sysclk(180.MHz()));
        let core_clock_hz = rcc.clocks.sysclk().raw();
        if core_clock_hz != 180_000_000 {
            return Err(InitError::Clocks);
        }
        cp.DCB.enable_trace();
        cp.DWT.enable_cycle_counter();

        let gpioa = dp.GPIOA.split(&mut rcc);
        let gpiob = dp.GPIOB.split(&mut rcc);
        let gpioc = dp.GPIOC.split(&mut rcc);

        // AD7606: RESET pulse (>= 50 ns) after power-up, then SPI.
        let mut reset = gpiob.pb4.into_push_pull_output();
        reset.set_high();
        cortex_m::asm::delay(100);
        reset.set_low();
        let spi = dp.SPI1.spi(
            (Some(gpioa.pa5), Some(gpioa.pa6), Some(gpioa.pa7)),
            embedded_hal::spi::MODE_2,
            11_250.kHz(),
            &mut rcc,
        );
        let cs = gpiob.pb6.into_push_pull_output_in_state(stm32f4xx_hal::gpio::PinState::High);
        let Ok(spi) = ExclusiveDevice::new_no_delay(spi, cs).map_err(|e: Infallible| e);
        let adc = Ad7606::new(spi, gpioa.pa10.into_push_pull_output(), gpiob.pb5.into_input(), Ad7606Config::default())
            .map_err(InitError::Adc)?;

        let (_pwm, (ch1, ..)) = dp.TIM1.pwm_hz(20.kHz(), &mut rcc);
        let mut ch1 = ch1.with(gpioa.pa8);
        ch1.enable();
        let coil_cfg = CoilConfig { period_s: 1.0 / control_hz as f32, ..CoilConfig::default() };
        let coil = CoilDriver::new(ch1, gpioc.pc7.into_push_pull_output(), coil_cfg).map_err(InitError::Coil)?;

        let (timer, (ch, ..)) = dp.TIM2.capture_hz(KEYPHASOR_TICK_HZ.Hz(), &mut rcc);
        let mut ch = ch.with(gpioa.pa0);
        ch.set_polarity(CapturePolarity::ActiveHigh);
        ch.enable();
        let keyphasor = KeyphasorCapture { timer, ch, last: KeyCapture::default(), seen: 0 };

        let serial = dp
            .USART2
            .serial((gpioa.pa2, gpioa.pa3), serial::Config::default().baudrate(921_600.bps()), &mut rcc)
            .map_err(|_| InitError::Serial)?;
        let (tx, rx) = serial.split();

        let mut iwdg = IndependentWatchdog::new(dp.IWDG);
        iwdg.stop_on_debug(&dp.DBGMCU, true);
        iwdg.start(1.millis());

        let mut tick = dp.TIM3.counter_hz(&mut rcc);
        tick.start(control_hz.Hz()).map_err(|_| InitError::Timer)?;
        tick.listen(Event::Update);

        Ok(Nucleo {
            adc,
            coil,
            keyphasor,
            serial: Vcp { tx, rx },
            watchdog: Iwdg(iwdg),
            cycles: Cycles,
            tick,
            core_clock_hz,
        })
    }

    pub fn core_clock_hz_value(&self) -> u32 {
        self.core_clock_hz
    }

    /// Clear this period's update flag (at the start of the handler, so a new tick during the step shows).
    pub fn ack_tick(&mut self) {
        self.tick.clear_flags(Flag::Update);
    }
}

impl Board for Nucleo {
    type AdcSpi = AdcSpi;
    type Convst = PA10<Output<PushPull>>;
    type Busy = PB5<Input>;
    type Pwm = PwmChannel<pac::TIM1, 0>;
    type CoilEnable = PC7<Output<PushPull>>;
    type Keyphasor = KeyphasorCapture;
    type Serial = Vcp;
    type Watchdog = Iwdg;
    type Cycles = Cycles;

    fn core_clock_hz(&self) -> u32 {
        self.core_clock_hz
    }

    fn io(&mut self) -> BoardIo<'_, Self> {
        BoardIo {
            adc: &mut self.adc,
            coil: &mut self.coil,
            keyphasor: &mut self.keyphasor,
            serial: &mut self.serial,
            watchdog: &mut self.watchdog,
            cycles: &self.cycles,
        }
    }

    fn next_tick_pending(&mut self) -> bool {
        self.tick.flags().contains(Flag::Update)
    }
}
