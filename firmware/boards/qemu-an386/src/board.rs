//! mps2-an386 in processor-in-the-loop as a [`Board`]: the simulated plant is its sensors and its actuator.
//!
//! Each sensor frame that arrives on UART0 is one control period. The frame is the period's measurement: its
//! probes and coil current are the ADC's sample, its speed and keyphasor phase the shaft's state, its `seq` and
//! `time_us` the period's stamp (the plant is the time base, so the controller sees exactly what the
//! software-in-the-loop gives it). The coil's command is the controller's whole actuator frame, the plant's
//! input, sent back on UART0 after the step. A period whose bytes did not decode has no measurement
//! ([`SampleError::Missing`]): the controller ticks, as in SIL. So PIL runs the NUCLEO's path: `ControlTask`,
//! `FirmwareController`, the host link.
//!
//! The host link is UART1, served as the NUCLEO's USART2 interrupt serves its port: below the control step (the
//! main loop, only while no UART0 byte waits) bytes move between the UART and two queues, and the step reads and
//! writes only the queues.

use crate::cmsdk_uart::CmsdkUart;
use crate::step_cost::RELOAD;
use controller_core::protocol::{encode_actuator, FrameError, SensorFrame, FRAME_MAX};
use core::cell::Cell;
use core::convert::Infallible;
use cortex_m::peripheral::SYST;
use heapless::Deque;
use mrsfd_drivers::ad7606::Sample;
use mrsfd_drivers::board::{Adc, Board, BoardIo, Coil, CycleCounter, SampleError, Shaft, Watchdog};
use mrsfd_drivers::control::{Command, TxQueue};
use mrsfd_drivers::keyphasor::ShaftState;

/// System clock of mps2-an386 (UART baud divider and SysTick source), the unit of the board's cycle counter.
pub const SYSCLK_HZ: u32 = 25_000_000;
/// Consecutive periods without a feed that reset the MCU: the NUCLEO's 1 ms independent watchdog at 10 kHz.
pub const WATCHDOG_PERIODS: u32 = 10;

/// The period's sensor frame as the ADC's sample and stamp.
#[derive(Default)]
pub struct PlantSensors {
    frame: Option<SensorFrame>,
    /// Test builds (feature `overrun-test`): the next this many conversions each take 1.5 control periods.
    #[cfg(feature = "overrun-test")]
    pub slow_conversions: u32,
}

impl Adc for PlantSensors {
    fn start_conversion(&mut self) -> Result<(), SampleError> {
        Ok(())
    }

    fn read(&mut self, _max_polls: u32) -> Result<Sample, SampleError> {
        #[cfg(feature = "overrun-test")]
        if self.slow_conversions > 0 {
            self.slow_conversions -= 1;
            burn_cycles(crate::PERIOD_CYCLES * 3 / 2);
        }
        let f = self.frame.as_ref().ok_or(SampleError::Missing)?;
        Ok(Sample { probes_m: f.probes_m, coil_current_a: f.coil_current_a })
    }

    fn stamp(&self) -> Option<(u32, u64)> {
        self.frame.as_ref().map(|f| (f.seq, f.time_us))
    }
}

/// The period's sensor frame as the keyphasor's speed and angle.
#[derive(Default)]
pub struct PlantShaft {
    state: Option<ShaftState>,
}

impl Shaft for PlantShaft {
    fn shaft(&mut self) -> ShaftState {
        self.state.unwrap_or(ShaftState { speed_rad_s: 0.0, angle_rad: 0.0, valid: false })
    }
}

/// The plant's actuator input: the period's actuator frame, encoded for UART0.
pub struct PlantCoil {
    out: [u8; FRAME_MAX],
    len: usize,
}

impl Coil for PlantCoil {
    type Error = FrameError;

    fn apply(&mut self, cmd: &Command, _measured_a: f32) -> Result<(), FrameError> {
        self.len = 0;
        self.len = encode_actuator(&cmd.report, &mut self.out)?;
        Ok(())
    }

    fn apply_encoded(&mut self, cmd: &Command, measured_a: f32, encoded: Option<&[u8]>) -> Result<(), FrameError> {
        match encoded.and_then(|b| Some((b, self.out.get_mut(..b.len())?))) {
            Some((b, dst)) => {
                dst.copy_from_slice(b);
                self.len = b.len();
                Ok(())
            }
            None => self.apply(cmd, measured_a),
        }
    }
}

/// The host link's queues between the control step and UART1.
pub struct LinkPort {
    rx: Deque<u8, 128>,
    tx: TxQueue<256>,
}

impl LinkPort {
    /// Moves bytes between UART1 and the queues; never waits. While the receive queue is full the bytes stay in
    /// the UART: QEMU's CMSDK UART takes no byte while its own buffer is full, so the host's bytes wait in the
    /// pseudo-terminal instead of being lost. The emulated board's periods run only as fast as the host's PIL
    /// frames arrive, so on a loaded host a request resent by the link tool would otherwise overflow the queue.
    pub fn service(&mut self, uart: &mut CmsdkUart) {
        while !self.rx.is_full() {
            let Some(b) = uart.try_read_byte() else { break };
            let _ = self.rx.push_back(b);
        }
        self.tx.pump(uart);
    }

    /// True while the receive queue takes a byte (a byte waiting in the UART is then worth waking for).
    pub fn rx_room(&self) -> bool {
        !self.rx.is_full()
    }

    pub fn tx_waiting(&self) -> bool {
        !self.tx.is_empty()
    }
}

impl embedded_io::ErrorType for LinkPort {
    type Error = Infallible;
}

impl embedded_io::Read for LinkPort {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Infallible> {
        let mut n = 0;
        for slot in buf.iter_mut() {
            let Some(b) = self.rx.pop_front() else { break };
            *slot = b;
            n += 1;
        }
        Ok(n)
    }
}

impl embedded_io::ReadReady for LinkPort {
    fn read_ready(&mut self) -> Result<bool, Infallible> {
        Ok(!self.rx.is_empty())
    }
}

impl embedded_io::Write for LinkPort {
    /// All of `buf` or nothing (0): the control task's queue hands over whole slices.
    fn write(&mut self, buf: &[u8]) -> Result<usize, Infallible> {
        Ok(if self.tx.push(buf) { buf.len() } else { 0 })
    }

    fn flush(&mut self) -> Result<(), Infallible> {
        Ok(())
    }
}

impl embedded_io::WriteReady for LinkPort {
    fn write_ready(&mut self) -> Result<bool, Infallible> {
        Ok(self.tx.len() < 256)
    }
}

/// The firmware uses no hardware watchdog on this board; it keeps the NUCLEO's rule itself:
/// [`WATCHDOG_PERIODS`] periods in a row without a feed reset the MCU (QEMU reboots the image: the controller
/// comes up in start-up at the safe current, as the NUCLEO does with its bridge disabled).
#[derive(Default)]
pub struct PeriodWatchdog {
    fed: bool,
    missed: u32,
}

impl Watchdog for PeriodWatchdog {
    fn feed(&mut self) {
        self.fed = true;
    }
}

impl PeriodWatchdog {
    /// After each period.
    pub fn end_period(&mut self) {
        if core::mem::take(&mut self.fed) {
            self.missed = 0;
            return;
        }
        self.missed += 1;
        if self.missed >= WATCHDOG_PERIODS {
            cortex_m::peripheral::SCB::sys_reset();
        }
    }
}

/// Spins for `cycles` SysTick ticks (below 2^24): a step that overruns its period, for the overrun test.
#[cfg(feature = "overrun-test")]
fn burn_cycles(cycles: u32) {
    let start = SYST::get_current();
    while start.wrapping_sub(SYST::get_current()) & RELOAD < cycles {}
}

/// SysTick (24 bits, counting down at [`SYSCLK_HZ`]) extended to a wrapping 32-bit up-counter: exact while it is
/// read at least every 2^24 ticks (0.67 s of virtual time); a step reads it twice within microseconds.
#[derive(Default)]
pub struct SysTickCycles {
    last: Cell<u32>,
    total: Cell<u32>,
}

impl CycleCounter for SysTickCycles {
    fn now_cycles(&self) -> u32 {
        let now = SYST::get_current();
        let t = self.total.get().wrapping_add(self.last.get().wrapping_sub(now) & RELOAD);
        self.last.set(now);
        self.total.set(t);
        t
    }
}

/// The board; SysTick must run (see `step_cost::StepTimer`).
pub struct PilBoard {
    pub sensors: PlantSensors,
    pub shaft: PlantShaft,
    pub coil: PlantCoil,
    pub link: LinkPort,
    pub watchdog: PeriodWatchdog,
    pub cycles: SysTickCycles,
}

impl PilBoard {
    pub fn new() -> Self {
        PilBoard {
            sensors: PlantSensors::default(),
            shaft: PlantShaft::default(),
            coil: PlantCoil { out: [0; FRAME_MAX], len: 0 },
            link: LinkPort { rx: Deque::new(), tx: TxQueue::new() },
            watchdog: PeriodWatchdog::default(),
            cycles: SysTickCycles::default(),
        }
    }

    /// The next period's measurement: the sensor frame, or `None` when the period's bytes did not decode.
    pub fn set_period(&mut self, frame: Option<SensorFrame>) {
        self.shaft.state =
            frame.map(|f| ShaftState { speed_rad_s: f.speed_rad_s, angle_rad: f.keyphasor_phase_rad, valid: true });
        self.sensors.frame = frame;
    }

    /// The encoded actuator frame of the last period (empty if it could not be encoded).
    pub fn actuator_reply(&self) -> &[u8] {
        self.coil.out.get(..self.coil.len).unwrap_or_default()
    }
}

impl Board for PilBoard {
    type Adc = PlantSensors;
    type Coil = PlantCoil;
    type Shaft = PlantShaft;
    type Serial = LinkPort;
    type Watchdog = PeriodWatchdog;
    type Cycles = SysTickCycles;

    fn core_clock_hz(&self) -> u32 {
        SYSCLK_HZ
    }

    fn io(&mut self) -> BoardIo<'_, Self> {
        BoardIo {
            adc: &mut self.sensors,
            coil: &mut self.coil,
            shaft: &mut self.shaft,
            serial: &mut self.link,
            watchdog: &mut self.watchdog,
            cycles: &self.cycles,
        }
    }

    /// No control timer: the next period starts when its frame has arrived, after this step's reply.
    fn next_tick_pending(&mut self) -> bool {
        false
    }
}
