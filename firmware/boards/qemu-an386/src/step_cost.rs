//! Instruction count of a control step from SysTick.
//!
//! DWT CYCCNT does not count in QEMU. SysTick does, off the 25 MHz system clock of mps2-an386; with
//! `-icount shift=0` QEMU advances virtual time by 1 ns per instruction, so one SysTick tick is 40 instructions.
//! The resolution is therefore 40 instructions; the mean over many steps is finer than that.

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;

/// Instructions per SysTick tick under `-icount shift=0` (25 MHz clock, 1 ns per instruction).
pub const INSTRUCTIONS_PER_TICK: u32 = 40;
/// SysTick reload value: the full 24-bit range.
pub const RELOAD: u32 = 0x00FF_FFFF;

/// Free-running 24-bit down-counter.
pub struct StepTimer {
    syst: SYST,
}

impl StepTimer {
    pub fn new(mut syst: SYST) -> Self {
        syst.disable_counter();
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(RELOAD);
        syst.clear_current();
        syst.enable_counter();
        StepTimer { syst }
    }

    /// Current counter value (counts down).
    #[inline(always)]
    pub fn now(&self) -> u32 {
        let _ = &self.syst;
        SYST::get_current()
    }

    /// Instructions elapsed from `start` (a `now()` value) to `end`, for intervals below 2^24 ticks (0.67 s).
    #[inline(always)]
    pub fn instructions_between(start: u32, end: u32) -> u32 {
        (start.wrapping_sub(end) & RELOAD) * INSTRUCTIONS_PER_TICK
    }
}

/// The per-step cost record sent after each reply: instructions (saturated at 2^21 - 1) as three 7-bit digits,
/// least significant first, each with the top bit set, then the 0x00 delimiter. No byte of the digits can be
/// zero, so the record is one "frame" on the COBS-delimited link, and at 3 bytes it cannot be mistaken for a
/// protocol frame (the shortest is far longer). The PIL host strips it before the SIL loop sees the reply.
pub fn cost_record(instructions: u32) -> [u8; 4] {
    let v = instructions.min((1 << 21) - 1);
    [0x80 | (v & 0x7F) as u8, 0x80 | ((v >> 7) & 0x7F) as u8, 0x80 | ((v >> 14) & 0x7F) as u8, 0]
}

/// Running mean and maximum of the step cost.
#[derive(Clone, Copy, Default)]
pub struct CostStats {
    pub steps: u32,
    pub sum: u64,
    pub max: u32,
    pub last: u32,
}

impl CostStats {
    pub fn record(&mut self, instructions: u32) {
        self.steps = self.steps.wrapping_add(1);
        self.sum = self.sum.wrapping_add(instructions as u64);
        self.max = self.max.max(instructions);
        self.last = instructions;
    }

    /// In f32: a u64 division is a 0.9 KB library routine on the M4 (`cargo xtask size`), for one log line.
    pub fn mean(&self) -> f32 {
        if self.steps == 0 {
            0.0
        } else {
            self.sum as f32 / self.steps as f32
        }
    }
}
