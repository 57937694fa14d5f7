#![no_std]
#![no_main]
//! MRSFD firmware on the STM32F446RE NUCLEO.

use defmt_rtt as _;
use panic_probe as _;
use stm32f4xx_hal as _;

#[cortex_m_rt::entry]
fn main() -> ! {
    defmt::info!("boot");
    loop {
        cortex_m::asm::wfi();
    }
}
