#![no_std]
#![no_main]
//! MRSFD firmware on the STM32F446RE NUCLEO-64, as an RTIC 2 application.
//!
//! 180 MHz from the ST-LINK's 8 MHz MCO (HSE bypass). Two hardware tasks, no `static mut`: `control`, bound to
//! TIM3 at the control rate (10 kHz) and the highest priority, runs one [`ControlTask`] step (AD7606 conversion
//! and read-out on SPI1, keyphasor from the TIM2 capture, controller, coil current loop on TIM1 PWM, the host
//! link's frames through its queues); `link`, bound to USART2 (the ST-LINK virtual COM port) one priority below,
//! moves the link's bytes between the UART and those queues, so the control step never waits for the UART and is
//! never delayed by it. The independent watchdog (1 ms window) is fed only by steps that finished within their
//! cycle budget. `idle` logs the task's counters once a second over defmt (never the control task itself: a log
//! call costs time in the period). Wiring: `firmware/README.md`.

mod board;

#[cfg(not(feature = "panic-never"))]
use panic_probe as _;
// The panic-never handler lives in the drivers crate; naming the crate links it.
#[cfg(feature = "panic-never")]
use mrsfd_drivers as _;

/// Control rate, Hz.
pub const CONTROL_HZ: u32 = 10_000;
/// Keyphasor speeds below this read as stopped (60 rpm).
const MIN_SPEED_RAD_S: f32 = core::f32::consts::TAU;

#[rtic::app(device = stm32f4xx_hal::pac, peripherals = true)]
mod app {
    use super::{CONTROL_HZ, MIN_SPEED_RAD_S};
    use crate::board::{LinkQueues, Nucleo, UsartIsr};
    use controller_core::ControllerConfig;
    use defmt_rtt as _;
    use mrsfd_drivers::ad7606::Ad7606Config;
    use mrsfd_drivers::app::{controller_config, FirmwareController};
    use mrsfd_drivers::control::{ControlTask, TaskConfig, TaskStats};

    #[shared]
    struct Shared {
        /// The control task's counters as of its last step, for the log.
        stats: TaskStats,
    }

    #[local]
    struct Local {
        board: Nucleo,
        task: ControlTask<256>,
        ctl: FirmwareController,
        usart: UsartIsr,
    }

    #[init(local = [queues: LinkQueues = LinkQueues::new()])]
    fn init(cx: init::Context) -> (Shared, Local) {
        let (board, usart) = match Nucleo::init(cx.device, cx.core, CONTROL_HZ, MIN_SPEED_RAD_S, cx.local.queues) {
            Ok(b) => b,
            Err(e) => {
                defmt::error!("board init failed: {}", e);
                halt()
            }
        };
        let period_cycles = board.core_clock_hz_value() / CONTROL_HZ;
        // 90 % of the period: the rest covers interrupt entry/exit and the link's interrupt.
        let config = TaskConfig { budget_cycles: period_cycles / 10 * 9, adc_max_polls: 400 };
        // the supervisor's probe range is what this board's ADC and probes can represent
        let cfg = controller_config(&Ad7606Config::default(), ControllerConfig::default());
        let Ok(ctl) = FirmwareController::builtin(cfg) else {
            defmt::error!("controller parameters rejected");
            halt()
        };
        defmt::info!("control loop at {} Hz, budget {} cycles", CONTROL_HZ, config.budget_cycles);
        let task = ControlTask::new(config);
        (Shared { stats: TaskStats::default() }, Local { board, task, ctl, usart })
    }

    #[idle(shared = [stats])]
    fn idle(mut cx: idle::Context) -> ! {
        let mut logged_second = 0;
        loop {
            cortex_m::asm::wfi();
            let s = cx.shared.stats.lock(|s| *s);
            if s.steps / CONTROL_HZ != logged_second {
                logged_second = s.steps / CONTROL_HZ;
                defmt::info!(
                    "t={}s steps={} overruns={} adc_errors={} max_cycles={}",
                    logged_second,
                    s.steps,
                    s.overruns,
                    s.adc_errors,
                    s.max_cycles
                );
            }
        }
    }

    /// One control period per TIM3 update, at the highest priority.
    #[task(binds = TIM3, priority = 2, local = [board, task, ctl], shared = [stats])]
    fn control(mut cx: control::Context) {
        // Opaque to the optimiser, as on the QEMU board: through pointers in registers, not the statics' link-time
        // addresses spelled out per field.
        let (board, task, ctl) = core::hint::black_box((cx.local.board, cx.local.task, cx.local.ctl));
        // clear the update flag first, so that a tick during the step shows as pending (an overrun)
        board.ack_tick();
        task.step(board, ctl);
        cx.shared.stats.lock(|s| *s = *task.stats());
    }

    /// The host link's bytes, below the control step.
    #[task(binds = USART2, priority = 1, local = [usart])]
    fn link(cx: link::Context) {
        cx.local.usart.serve();
    }

    fn halt() -> ! {
        loop {
            cortex_m::asm::wfi();
        }
    }
}
