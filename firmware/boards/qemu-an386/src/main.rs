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

mod cmsdk_uart;
mod log;
mod step_cost;
mod vectors;

use cmsdk_uart::{CmsdkUart, UART0_BASE};
use controller_core::protocol::FRAME_MAX;
use controller_core::{ControllerConfig, MaxController, Reply, MAX_RULES, MAX_STATES};
use core::mem::MaybeUninit;
use core::ptr::addr_of_mut;
use cortex_m_rt::entry;
use embedded_io::Write;
use step_cost::{CostStats, StepTimer};

/// System clock of mps2-an386 (UART baud divider and SysTick source).
const SYSCLK_HZ: u32 = 25_000_000;

/// Sized for the largest design the core accepts: the built-in one runs at start-up, any other arrives by upload.
type DefaultController = MaxController;

/// The controller lives in static RAM (counted by `cargo xtask size`), not on the stack.
static mut CONTROLLER: MaybeUninit<DefaultController> = MaybeUninit::uninit();

#[entry]
fn main() -> ! {
    let Some(cp) = cortex_m::Peripherals::take() else { fail() };
    let timer = StepTimer::new(cp.SYST);
    // SAFETY: UART0 is used by nothing else in this program.
    let mut uart = unsafe { CmsdkUart::new(UART0_BASE, SYSCLK_HZ, 115_200) };
    let Ok(controller) = DefaultController::builtin(ControllerConfig::default()) else {
        defmt::error!("built-in design rejected");
        fail()
    };
    // SAFETY: written once here, before the only other use below; single-threaded, no interrupt handlers.
    let ctl = unsafe { (*addr_of_mut!(CONTROLLER)).write(controller) };
    let mut cost = CostStats::default();
    let mut out = [0u8; FRAME_MAX];
    defmt::info!(
        "qemu-an386: built-in design of {} states (capacity {} states, {} rules); waiting for frames on UART0",
        ctl.model().states(),
        MAX_STATES,
        MAX_RULES
    );
    loop {
        let byte = uart.read_byte_blocking();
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
        if cost.steps % 10_000 == 0 {
            defmt::info!("{} steps: mean {} max {} instructions per step", cost.steps, cost.mean(), cost.max);
        }
    }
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
