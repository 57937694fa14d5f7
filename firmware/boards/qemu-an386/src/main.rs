#![no_std]
#![no_main]
//! MRSFD firmware on QEMU mps2-an386: processor-in-the-loop.
//!
//! Sensor frames arrive on UART0; each complete frame goes through the same `controller_core::Controller` the
//! host's software-in-the-loop uses (decode, supervisor, observer, law, actuator map, encode) and the reply goes
//! back on UART0, followed by the step's cost record (instructions, from SysTick). Each sensor frame is one period
//! (`Controller::step_period`); a period whose bytes are not a good frame, or whose frame the supervisor finds
//! stale, is answered by the controller's tick (watchdog, prediction only), as on the real board where the timer
//! interrupt hands each period's measurement over the same way. With one frame per period this is what host-sim's
//! in-process transport does, so a PIL run and a SIL run see the same controller behaviour.
//!
//! UART1 carries the host link, as the NUCLEO's USART2 does (`mrsfd_drivers::link`: config, design and status
//! frames in, their answers and every tenth period's actuator frame out; the host tool is `cargo run -p link`).
//! It is served below the control step: only when no UART0 byte waits, one byte at a time, never inside a step,
//! and its output goes through a transmit queue that never blocks (a full queue drops the telemetry frame and
//! counts it). A link frame is applied between two periods.

mod cmsdk_uart;
mod log;
mod step_cost;
mod vectors;

use cmsdk_uart::{CmsdkUart, Irq, UART0_BASE, UART1_BASE};
use controller_core::protocol::FRAME_MAX;
use controller_core::{ControllerConfig, MaxController, Reply, MAX_RULES, MAX_STATES};
use core::mem::MaybeUninit;
use core::ptr::addr_of_mut;
use cortex_m_rt::entry;
use embedded_io::Write;
use mrsfd_drivers::control::TxQueue;
use mrsfd_drivers::link::{BoardCounters, Link};
use step_cost::{CostStats, StepTimer};

/// System clock of mps2-an386 (UART baud divider and SysTick source).
const SYSCLK_HZ: u32 = 25_000_000;

/// Sized for the largest design the core accepts: the built-in one runs at start-up, any other arrives by upload.
type DefaultController = MaxController;

/// The controller lives in static RAM (counted by `cargo xtask size`), not on the stack.
static mut CONTROLLER: MaybeUninit<DefaultController> = MaybeUninit::uninit();

/// Link baud rate (QEMU ignores it; the NUCLEO's USART2 runs at this rate).
const LINK_BAUD: u32 = 921_600;

#[entry]
fn main() -> ! {
    let Some(cp) = cortex_m::Peripherals::take() else { fail() };
    let timer = StepTimer::new(cp.SYST);
    // SAFETY: UART0 is used by nothing else in this program.
    let mut uart = unsafe { CmsdkUart::new(UART0_BASE, SYSCLK_HZ, 115_200, Irq::Uart0Rx, None) };
    // SAFETY: UART1 is used by nothing else in this program.
    let mut link_uart = unsafe { CmsdkUart::new(UART1_BASE, SYSCLK_HZ, LINK_BAUD, Irq::Uart1Rx, Some(Irq::Uart1Tx)) };
    let Ok(controller) = DefaultController::builtin(ControllerConfig::default()) else {
        defmt::error!("built-in design rejected");
        fail()
    };
    // SAFETY: written once here, before the only other use below; single-threaded, no interrupt handlers.
    let ctl = unsafe { (*addr_of_mut!(CONTROLLER)).write(controller) };
    let mut cost = CostStats::default();
    let mut out = [0u8; FRAME_MAX];
    let mut link = Link::new();
    let mut link_tx: TxQueue<512> = TxQueue::new();
    let mut board = BoardCounters::default();
    defmt::info!(
        "qemu-an386: built-in design of {} states (capacity {} states, {} rules); PIL frames on UART0, link on UART1",
        ctl.model().states(),
        MAX_STATES,
        MAX_RULES
    );
    loop {
        let Some(byte) = uart.try_read_byte() else {
            // Below the control step: the link, one byte per pass, only while no measurement byte waits.
            if let Some(b) = link_uart.try_read_byte() {
                link.receive(ctl, &[b]);
                let n = link.take_reply(board, &mut out);
                queue(&mut link_tx, out.get(..n).unwrap_or_default(), &mut board);
            }
            link_tx.pump(&mut link_uart);
            sleep_until_io(&mut uart, &mut link_uart, !link_tx.is_empty());
            continue;
        };
        let t0 = timer.now();
        let Some(result) = ctl.push_byte_period(byte) else { continue };
        let reply = match result {
            Ok(r) => r,
            // Not a good frame: this period's answer is the tick, as host-sim's in-process transport does.
            Err(_) => Reply::Actuator(ctl.tick()),
        };
        let n = DefaultController::encode_reply(&reply, &mut out).unwrap_or(0);
        let t1 = timer.now();
        cost.record(StepTimer::instructions_between(t0, t1));
        let _ = uart.write_all(out.get(..n).unwrap_or_default());
        let _ = uart.write_all(&step_cost::cost_record(cost.last));
        if let Reply::Actuator(a) = reply {
            // one period: its telemetry slot on the link
            let n = link.outgoing(&a, board.periods, board, &mut out);
            board.periods = board.periods.wrapping_add(1);
            queue(&mut link_tx, out.get(..n).unwrap_or_default(), &mut board);
        }
        if cost.steps % 10_000 == 0 {
            defmt::info!("{} steps: mean {} max {} instructions per step", cost.steps, cost.mean(), cost.max);
        }
    }
}

/// Queues one link frame whole, or counts it dropped.
fn queue<const Q: usize>(tx: &mut TxQueue<Q>, frame: &[u8], board: &mut BoardCounters) {
    if !frame.is_empty() && !tx.push(frame) {
        board.tx_dropped = board.tx_dropped.wrapping_add(1);
    }
}

/// Sleeps until a byte arrives on either UART or, with `tx_waiting`, the link's transmit buffer frees.
fn sleep_until_io(pil: &mut CmsdkUart, link: &mut CmsdkUart, tx_waiting: bool) {
    // Clear the sources and latched pending bits, then look: an event after the look pends again, so the WFI
    // returns at once instead of missing it.
    pil.arm_wake();
    link.arm_wake();
    if pil.rx_ready() || link.rx_ready() || (tx_waiting && link.tx_ready()) {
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
