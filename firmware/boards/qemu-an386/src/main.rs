#![no_std]
#![no_main]
//! MRSFD firmware on QEMU mps2-an386: processor-in-the-loop.

mod cmsdk_uart;
mod log;
mod step_cost;
mod vectors;

use cmsdk_uart::{CmsdkUart, UART0_BASE};
use controller_core::protocol::{self, ActuatorFrame, Frame, FrameReceiver};
use cortex_m_rt::entry;
use embedded_io::Write;
use step_cost::{CostStats, StepTimer};

/// System clock of mps2-an386 (UART baud divider and SysTick source).
const SYSCLK_HZ: u32 = 25_000_000;

#[entry]
fn main() -> ! {
    let Some(cp) = cortex_m::Peripherals::take() else { fail() };
    let timer = StepTimer::new(cp.SYST);
    // SAFETY: UART0 is used by nothing else in this program.
    let mut uart = unsafe { CmsdkUart::new(UART0_BASE, SYSCLK_HZ, 115_200) };
    let mut rx = FrameReceiver::new();
    let mut seq = 0u32;
    let mut cost = CostStats::default();
    defmt::info!("qemu-an386: waiting for frames on UART0");
    loop {
        let byte = uart.read_byte_blocking();
        let t0 = timer.now();
        let Some(frame) = rx.push(byte) else { continue };
        let mut out = [0u8; protocol::ACTUATOR_FRAME_MAX];
        let n = match frame {
            Ok(Frame::Sensor(f)) => {
                seq = seq.wrapping_add(1);
                let a = ActuatorFrame { seq, sensor_seq: f.seq, current_cmd_a: f.coil_current_a, ..Default::default() };
                protocol::encode_actuator(&a, &mut out).unwrap_or(0)
            }
            _ => 0,
        };
        let t1 = timer.now();
        cost.record(StepTimer::instructions_between(t0, t1));
        let _ = uart.write_all(out.get(..n).unwrap_or_default());
        let _ = uart.write_all(&step_cost::cost_record(cost.last));
        if cost.steps % 500 == 0 {
            defmt::info!("steps {} mean {} max {} instructions", cost.steps, cost.mean(), cost.max);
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

/// Link-time proof that no panic is reachable: with `--features panic-never` any remaining panic call site makes
/// the link fail on this undefined symbol.
#[cfg(feature = "panic-never")]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    extern "C" {
        fn firmware_contains_a_reachable_panic() -> !;
    }
    // SAFETY: never linked: the build fails instead.
    unsafe { firmware_contains_a_reachable_panic() }
}
