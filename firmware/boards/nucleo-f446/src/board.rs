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
//!
//! USART2 is served by its own interrupt, below the control interrupt's priority: each received byte goes into a
//! lock-free queue that the control step empties (16 bytes a period, more than the 9.2 the UART can bring), and
//! the step's outgoing bytes go into another that the interrupt sends, one byte per TXE, so the link runs at the
//! full baud rate without the control step ever waiting for the UART.

use core::convert::Infallible;
use cortex_m::peripheral::DWT;
use embedded_hal_bus::spi::ExclusiveDevice;
use heapless::spsc::{Consumer, Producer, Queue};
use mrsfd_drivers::ad7606::{Ad7606, Ad7606Config};
use mrsfd_drivers::board::{Board, BoardIo, CycleCounter, Watchdog};
use mrsfd_drivers::coil::{CoilConfig, CoilDriver};
use mrsfd_drivers::keyphasor::{CapturedShaft, KeyCapture, Keyphasor, SpeedEstimator};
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
    Keyphasor,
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

/// The link's two byte queues: the control step fills `tx` and empties `rx`, USART2's interrupt the other ends.
/// The application owns them (RTIC's `init` locals, `'static`); [`Nucleo::init`] splits them.
pub struct LinkQueues {
    pub tx: Queue<u8, 256>,
    pub rx: Queue<u8, 128>,
}

impl LinkQueues {
    pub const fn new() -> Self {
        LinkQueues { tx: Queue::new(), rx: Queue::new() }
    }
}

fn usart2() -> &'static pac::usart1::RegisterBlock {
    // SAFETY: the register block of USART2; its users (the port below and USART2's interrupt) touch disjoint
    // bits, and the one read-modify-write of CR1 the interrupt does runs with interrupts masked.
    unsafe { &*USART2::ptr() }
}

/// USART2's interrupt's ends of the link queues.
pub struct UsartIsr {
    tx: Consumer<'static, u8>,
    rx: Producer<'static, u8>,
}

impl UsartIsr {
    /// USART2 received a byte or can take one: move bytes between the data register and the queues.
    pub fn serve(&mut self) {
        let (tx, rx) = (&mut self.tx, &mut self.rx);
        let u = usart2();
        let sr = u.sr().read();
        if sr.rxne().bit_is_set() || sr.ore().bit_is_set() {
            // reading DR after SR clears RXNE and ORE; a full queue drops the byte (the frame's CRC shows it)
            let _ = rx.enqueue(u.dr().read().dr().bits() as u8);
        }
        if sr.txe().bit_is_set() && u.cr1().read().txeie().bit_is_set() {
            match tx.dequeue() {
                Some(b) => {
                    u.dr().write(|w| w.dr().set(u16::from(b)));
                }
                // nothing left: stop the TXE interrupt, unless the control step queued a byte meanwhile
                None => cortex_m::interrupt::free(|_| {
                    if tx.peek().is_none() {
                        u.cr1().modify(|_, w| w.txeie().clear_bit());
                    }
                }),
            }
        }
    }
}

/// USART2 as a non-blocking `embedded-io` port over the interrupt's queues.
pub struct Vcp {
    _pins: (Tx<USART2>, Rx<USART2>),
    tx: Producer<'static, u8>,
    rx: Consumer<'static, u8>,
}

impl embedded_io::ErrorType for Vcp {
    type Error = Infallible;
}

impl embedded_io::Read for Vcp {
    /// Returns the bytes already received; never waits for more.
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Infallible> {
        let mut n = 0;
        for slot in buf.iter_mut() {
            let Some(b) = self.rx.dequeue() else { break };
            *slot = b;
            n += 1;
        }
        Ok(n)
    }
}

impl embedded_io::ReadReady for Vcp {
    fn read_ready(&mut self) -> Result<bool, Infallible> {
        Ok(self.rx.ready())
    }
}

impl embedded_io::Write for Vcp {
    /// Queues what fits (0 bytes when the queue is full) and starts the interrupt-driven transmission.
    fn write(&mut self, buf: &[u8]) -> Result<usize, Infallible> {
        let mut n = 0;
        for &b in buf {
            if self.tx.enqueue(b).is_err() {
                break;
            }
            n += 1;
        }
        if n > 0 {
            // the control interrupt is not preempted by USART2's, so this read-modify-write is not torn
            usart2().cr1().modify(|_, w| w.txeie().set_bit());
        }
        Ok(n)
    }
    fn flush(&mut self) -> Result<(), Infallible> {
        Ok(())
    }
}

impl embedded_io::WriteReady for Vcp {
    fn write_ready(&mut self) -> Result<bool, Infallible> {
        Ok(self.tx.ready())
    }
}

type Adc = Ad7606<AdcSpi, PA10<Output<PushPull>>, PB5<Input>>;
type Coil = CoilDriver<PwmChannel<pac::TIM1, 0>, PC7<Output<PushPull>>>;

pub struct Nucleo {
    adc: Adc,
    coil: Coil,
    shaft: CapturedShaft<KeyphasorCapture>,
    serial: Vcp,
    watchdog: Iwdg,
    cycles: Cycles,
    tick: CounterHz<TIM3>,
    core_clock_hz: u32,
}

impl Nucleo {
    /// `min_speed_rad_s`: keyphasor speeds below it read as stopped.
    /// Returns the board and USART2's interrupt's side of the link, `queues` split between them.
    pub fn init(
        dp: pac::Peripherals,
        mut cp: cortex_m::Peripherals,
        control_hz: u32,
        min_speed_rad_s: f32,
        queues: &'static mut LinkQueues,
    ) -> Result<(Self, UsartIsr), InitError> {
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
        let capture = KeyphasorCapture { timer, ch, last: KeyCapture::default(), seen: 0 };
        let speed = SpeedEstimator::new(KEYPHASOR_TICK_HZ as f32, min_speed_rad_s).ok_or(InitError::Keyphasor)?;

        let serial = dp
            .USART2
            .serial((gpioa.pa2, gpioa.pa3), serial::Config::default().baudrate(921_600.bps()), &mut rcc)
            .map_err(|_| InitError::Serial)?;
        let pins = serial.split();
        let (tx, tx_out) = queues.tx.split();
        let (rx_in, rx) = queues.rx.split();
        usart2().cr1().modify(|_, w| w.rxneie().set_bit());

        let mut iwdg = IndependentWatchdog::new(dp.IWDG);
        iwdg.stop_on_debug(&dp.DBGMCU, true);
        iwdg.start(1.millis());

        let mut tick = dp.TIM3.counter_hz(&mut rcc);
        tick.start(control_hz.Hz()).map_err(|_| InitError::Timer)?;
        tick.listen(Event::Update);

        let board = Nucleo {
            adc,
            coil,
            shaft: CapturedShaft { capture, speed },
            serial: Vcp { _pins: pins, tx, rx },
            watchdog: Iwdg(iwdg),
            cycles: Cycles,
            tick,
            core_clock_hz,
        };
        Ok((board, UsartIsr { tx: tx_out, rx: rx_in }))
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
    type Adc = Adc;
    type Coil = Coil;
    type Shaft = CapturedShaft<KeyphasorCapture>;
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
            shaft: &mut self.shaft,
            serial: &mut self.serial,
            watchdog: &mut self.watchdog,
            cycles: &self.cycles,
        }
    }

    fn next_tick_pending(&mut self) -> bool {
        self.tick.flags().contains(Flag::Update)
    }
}
