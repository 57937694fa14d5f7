#![no_std]
#![no_main]
//! MRSFD firmware on QEMU mps2-an386: processor-in-the-loop on the control path of the NUCLEO.
//!
//! Sensor frames arrive on UART0; each one is a control period, run by the same `ControlTask` and
//! `FirmwareController` as the NUCLEO's timer interrupt runs (`mrsfd_drivers`): the frame is the board's measurement
//! and the controller's actuator frame its coil command, sent back on UART0, followed by the step's cost record
//! (instructions, from SysTick). The board is `board::PilBoard`. A period whose bytes are not a good frame has no
//! measurement: the controller ticks (watchdog, prediction only), as host-sim's in-process transport does, so a
//! PIL run and a SIL run see the same controller behaviour. Config, design and status frames on UART0 are
//! answered between periods, as the in-process transport answers them.
//!
//! UART1 carries the host link, as the NUCLEO's USART2 does (`mrsfd_drivers::link`: config, design and status
//! frames in, their answers and every tenth period's actuator frame out; the host tool is `cargo run -p link`).
//! Its bytes are moved below the control step (only while no UART0 byte waits) between the UART and the queues
//! the step reads and writes; the answers go out in the periods' telemetry slots, so the link answers while PIL
//! frames arrive.
//!
//! Everything lives in one `StaticCell` (static RAM, counted by `cargo xtask size`), owned by the main loop: no
//! `static mut`, no interrupt handler (the UART interrupts only wake the core from WFI).

mod board;
mod cmsdk_uart;
mod log;
mod step_cost;
mod vectors;

use board::{PilBoard, SYSCLK_HZ};
use cmsdk_uart::{CmsdkUart, Irq, UART0_BASE, UART1_BASE};
use controller_core::protocol::{decode_to_controller, Frame, FRAME_MAX};
use controller_core::{ControllerConfig, MAX_RULES, MAX_STATES};
use cortex_m_rt::entry;
use mrsfd_drivers::app::FirmwareController;
use mrsfd_drivers::control::{ControlTask, TaskConfig};
use mrsfd_drivers::link::BoardCounters;
use static_cell::StaticCell;
use step_cost::{CostStats, StepTimer};

/// Link baud rate (QEMU ignores it; the NUCLEO's USART2 runs at this rate).
const LINK_BAUD: u32 = 921_600;
/// The control period the built-in design was discretised for, in the board's cycles.
pub(crate) const PERIOD_CYCLES: u32 = SYSCLK_HZ / 10_000;
/// Test builds (feature `overrun-test`): a UART0 frame of these three bytes and a count `n` makes the next `n`
/// periods overrun (their conversions take 1.5 periods); it is answered with the cost record alone.
#[cfg(feature = "overrun-test")]
const SLOW_COMMAND: &[u8] = b"OVR";

/// The bytes of one frame on UART0, up to its terminator.
struct FrameBytes {
    /// One byte more than the longest frame: a frame that fills it is refused as too long by the decoder, as the
    /// controller's own receiver refuses it.
    buf: [u8; FRAME_MAX + 1],
    len: usize,
}

impl FrameBytes {
    /// Feeds one byte; returns the frame's bytes when the byte ends a non-empty frame.
    fn push(&mut self, byte: u8) -> Option<&[u8]> {
        if byte != 0 {
            if let Some(slot) = self.buf.get_mut(self.len) {
                *slot = byte;
                self.len += 1;
            }
            return None;
        }
        // back-to-back terminators are idle line, not frames
        let n = core::mem::take(&mut self.len);
        if n == 0 {
            None
        } else {
            self.buf.get(..n)
        }
    }
}

struct App {
    board: PilBoard,
    task: ControlTask<256>,
    ctl: FirmwareController,
    rx: FrameBytes,
    out: [u8; FRAME_MAX],
}

static APP: StaticCell<App> = StaticCell::new();

#[entry]
fn main() -> ! {
    let Some(cp) = cortex_m::Peripherals::take() else { fail() };
    let timer = StepTimer::new(cp.SYST);
    // SAFETY: UART0 is used by nothing else in this program.
    let mut uart = unsafe { CmsdkUart::new(UART0_BASE, SYSCLK_HZ, 115_200, Irq::Uart0Rx, None) };
    // SAFETY: UART1 is used by nothing else in this program.
    let mut link_uart = unsafe { CmsdkUart::new(UART1_BASE, SYSCLK_HZ, LINK_BAUD, Irq::Uart1Rx, Some(Irq::Uart1Tx)) };
    // The SIL's controller configuration: the plant's frames are not limited by an ADC's range.
    let Ok(ctl) = FirmwareController::builtin(ControllerConfig::default()) else {
        defmt::error!("built-in design rejected");
        fail()
    };
    let config = TaskConfig { budget_cycles: PERIOD_CYCLES / 10 * 9, adc_max_polls: 1 };
    let Some(app) = APP.try_init(App {
        board: PilBoard::new(),
        task: ControlTask::new(config),
        ctl,
        rx: FrameBytes { buf: [0; FRAME_MAX + 1], len: 0 },
        out: [0; FRAME_MAX],
    }) else {
        fail()
    };
    // Opaque to the optimiser: with the static's link-time address known, LTO spelled field addresses out in
    // absolute terms, and every float more than 1020 bytes past the base it picked cost an extra instruction
    // (`cargo xtask pil`); through a pointer in a register, each field is an offset from its own struct.
    let App { board, task, ctl, rx, out } = core::hint::black_box(app);
    let mut cost = CostStats::default();
    defmt::info!(
        "qemu-an386: built-in design of {} states (capacity {} states, {} rules); PIL frames on UART0, link on UART1",
        ctl.ctl.model().states(),
        MAX_STATES,
        MAX_RULES
    );
    loop {
        let Some(byte) = uart.try_read_byte() else {
            // Below the control step: the link's bytes, only while no measurement byte waits.
            board.link.service(&mut link_uart);
            sleep_until_io(&mut uart, &mut link_uart, board.link.tx_waiting(), board.link.rx_room());
            continue;
        };
        let t0 = timer.now();
        let Some(bytes) = rx.push(byte) else { continue };
        #[cfg(feature = "overrun-test")]
        if let Some((&n, SLOW_COMMAND)) = bytes.split_last() {
            board.sensors.slow_conversions = u32::from(n);
            uart.write_bytes(&step_cost::cost_record(0));
            continue;
        }
        let period = match decode_to_controller(bytes) {
            Ok(Frame::Sensor(f)) => Some(f),
            // Not a sensor frame: the controller answers it (config, design, status) or refuses it and notes the
            // decode fault, as its own receiver would; a refused frame leaves the period without its measurement.
            other => {
                let s = task.stats();
                let counters = BoardCounters { periods: s.steps, overruns: s.overruns, tx_dropped: s.tx_dropped };
                match ctl.answer(other, counters, out) {
                    Some(n) => {
                        let t1 = timer.now();
                        cost.record(StepTimer::instructions_between(t0, t1));
                        uart.write_bytes(out.get(..n).unwrap_or_default());
                        uart.write_bytes(&step_cost::cost_record(cost.last));
                        continue;
                    }
                    None => None,
                }
            }
        };
        board.set_period(period);
        task.step(board, ctl);
        let t1 = timer.now();
        cost.record(StepTimer::instructions_between(t0, t1));
        uart.write_bytes(board.actuator_reply());
        uart.write_bytes(&step_cost::cost_record(cost.last));
        // after the period's answer is out: a reset by the watchdog rule loses no reply the host waits for
        board.watchdog.end_period();
        if cost.steps % 10_000 == 0 {
            let s = task.stats();
            defmt::info!(
                "{} steps: mean {} max {} instructions per step; overruns {}",
                cost.steps,
                cost.mean(),
                cost.max,
                s.overruns
            );
        }
    }
}

/// Sleeps until a byte arrives on the PIL UART, or on the link UART while `link_rx_room` (a full link queue waits
/// for the next period to drain it), or, with `tx_waiting`, the link's transmit buffer frees.
fn sleep_until_io(pil: &mut CmsdkUart, link: &mut CmsdkUart, tx_waiting: bool, link_rx_room: bool) {
    // Clear the sources and latched pending bits, then look: an event after the look pends again, so the WFI
    // returns at once instead of missing it.
    pil.arm_wake();
    link.arm_wake();
    if pil.rx_ready() || (link_rx_room && link.rx_ready()) || (tx_waiting && link.tx_ready()) {
        return;
    }
    cortex_m::asm::wfi();
}

/// Unrecoverable start-up failure: leave the emulator with a failure status.
fn fail() -> ! {
    cortex_m_semihosting::debug::exit(cortex_m_semihosting::debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}

#[cfg(not(feature = "panic-never"))]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    fail()
}

// The panic-never handler lives in the drivers crate; naming the crate links it.
#[cfg(feature = "panic-never")]
use mrsfd_drivers as _;
