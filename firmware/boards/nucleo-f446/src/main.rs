#![no_std]
#![no_main]
//! MRSFD firmware on the STM32F446RE NUCLEO-64.
//!
//! 180 MHz from the ST-LINK's 8 MHz MCO (HSE bypass). TIM3 interrupts at the control rate (10 kHz) and runs one
//! [`ControlTask`] step: AD7606 conversion and read-out on SPI1, keyphasor from the TIM2 capture, controller, coil
//! current loop on TIM1 PWM, telemetry frames out of USART2 (the ST-LINK virtual COM port) and configuration frames
//! in. The independent watchdog (1 ms window) is fed only by steps that finished within their cycle budget.
//! Wiring: `firmware/README.md`.

mod board;

use board::Nucleo;
use controller_core::ControllerConfig;
use core::mem::MaybeUninit;
use core::ptr::addr_of_mut;
use core::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use defmt_rtt as _;
use mrsfd_drivers::ad7606::Ad7606Config;
use mrsfd_drivers::app::{controller_config, FirmwareController};
use mrsfd_drivers::control::{ControlTask, TaskConfig};
#[cfg(not(feature = "panic-never"))]
use panic_probe as _;
use stm32f4xx_hal::pac::{self, interrupt};

/// Control rate, Hz.
pub const CONTROL_HZ: u32 = 10_000;
/// Keyphasor speeds below this read as stopped (60 rpm).
const MIN_SPEED_RAD_S: f32 = core::f32::consts::TAU;

struct App {
    board: Nucleo,
    task: ControlTask<256>,
    ctl: FirmwareController,
}

/// Written once by `main` before TIM3's interrupt is unmasked, then used only by the TIM3 handler.
static mut APP: MaybeUninit<App> = MaybeUninit::uninit();
static APP_READY: AtomicBool = AtomicBool::new(false);
/// Counters published by the control interrupt for the main loop's log (the handler itself never logs: a log call
/// there could nest inside the main loop's and costs time in the control period).
static STEPS: AtomicU32 = AtomicU32::new(0);
static OVERRUNS: AtomicU32 = AtomicU32::new(0);
static ADC_ERRORS: AtomicU32 = AtomicU32::new(0);
static MAX_CYCLES: AtomicU32 = AtomicU32::new(0);

#[cortex_m_rt::entry]
fn main() -> ! {
    let (Some(dp), Some(cp)) = (pac::Peripherals::take(), cortex_m::Peripherals::take()) else {
        // Unreachable on a fresh boot (nothing took them before); halt rather than panic.
        halt()
    };
    let board = match Nucleo::init(dp, cp, CONTROL_HZ, MIN_SPEED_RAD_S) {
        Ok(b) => b,
        Err(e) => {
            defmt::error!("board init failed: {}", e);
            halt()
        }
    };
    let period_cycles = board.core_clock_hz_value() / CONTROL_HZ;
    // 90 % of the period: the rest covers interrupt entry/exit and the main loop's defmt output.
    let config = TaskConfig { budget_cycles: period_cycles / 10 * 9, adc_max_polls: 400 };
    // the supervisor's probe range is what this board's ADC and probes can represent
    let ctl =
        match FirmwareController::builtin(controller_config(&Ad7606Config::default(), ControllerConfig::default())) {
            Ok(c) => c,
            Err(_) => {
                defmt::error!("controller parameters rejected");
                halt()
            }
        };
    // SAFETY: the TIM3 interrupt is still masked, so nothing else can reach APP while it is written.
    unsafe { (*addr_of_mut!(APP)).write(App { board, task: ControlTask::new(config), ctl }) };
    APP_READY.store(true, Ordering::Release);
    defmt::info!("control loop at {} Hz, budget {} cycles", CONTROL_HZ, config.budget_cycles);
    // SAFETY: APP is initialised; the handler is the only user from here on. The link's USART2 interrupt runs
    // below the control interrupt (lower priority: higher number; 4 priority bits on the F446), so the control
    // step preempts it and never waits for it.
    unsafe {
        let mut cp = cortex_m::Peripherals::steal();
        cp.NVIC.set_priority(pac::Interrupt::TIM3, 0x00);
        cp.NVIC.set_priority(pac::Interrupt::USART2, 0x80);
        cortex_m::peripheral::NVIC::unmask(pac::Interrupt::USART2);
        cortex_m::peripheral::NVIC::unmask(pac::Interrupt::TIM3);
    }
    let mut logged_second = 0;
    loop {
        cortex_m::asm::wfi();
        let steps = STEPS.load(Ordering::Relaxed);
        if steps / CONTROL_HZ != logged_second {
            logged_second = steps / CONTROL_HZ;
            defmt::info!(
                "t={}s steps={} overruns={} adc_errors={} max_cycles={}",
                logged_second,
                steps,
                OVERRUNS.load(Ordering::Relaxed),
                ADC_ERRORS.load(Ordering::Relaxed),
                MAX_CYCLES.load(Ordering::Relaxed)
            );
        }
    }
}

#[interrupt]
fn TIM3() {
    if !APP_READY.load(Ordering::Acquire) {
        return;
    }
    // SAFETY: APP was initialised before this interrupt was unmasked and only this handler uses it; the handler
    // does not re-enter itself (same priority).
    let app = unsafe { (*addr_of_mut!(APP)).assume_init_mut() };
    app.board.ack_tick();
    app.task.step(&mut app.board, &mut app.ctl);
    let s = app.task.stats();
    STEPS.store(s.steps, Ordering::Relaxed);
    OVERRUNS.store(s.overruns, Ordering::Relaxed);
    ADC_ERRORS.store(s.adc_errors, Ordering::Relaxed);
    MAX_CYCLES.store(s.max_cycles, Ordering::Relaxed);
}

fn halt() -> ! {
    loop {
        cortex_m::asm::wfi();
    }
}

// The panic-never handler lives in the drivers crate; naming the crate links it.
#[cfg(feature = "panic-never")]
use mrsfd_drivers as _;
