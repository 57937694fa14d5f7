//! ARM CMSDK APB UART (UART0 of mps2-an386 at 0x4000_4000, QEMU's `-serial`), as `embedded-io` Read/Write.
//!
//! Registers (CMSDK APB UART, ARM DDI 0479): DATA +0x00, STATE +0x04 (bit 0 TX full, bit 1 RX full),
//! CTRL +0x08 (bit 0 TX enable, bit 1 RX enable), INTSTATUS +0x0C, BAUDDIV +0x10 (>= 16, QEMU drops TX below).
//! One-byte buffers each way: reads spin on RX full, writes spin on TX full. In QEMU the host side is throttled by
//! the guest's reads (the character backend only hands over a byte when RX is empty), so no byte is lost.

use core::convert::Infallible;
use core::ptr::{read_volatile, write_volatile};

const DATA: usize = 0x00;
const STATE: usize = 0x04;
const CTRL: usize = 0x08;
const INTSTATUS: usize = 0x0C;
const BAUDDIV: usize = 0x10;
const CTRL_RX_INT_EN: u32 = 1 << 3;
const INT_RX: u32 = 1 << 1;
const STATE_TX_FULL: u32 = 1 << 0;
const STATE_RX_FULL: u32 = 1 << 1;
const CTRL_TX_EN: u32 = 1 << 0;
const CTRL_RX_EN: u32 = 1 << 1;

/// Base address of UART0 on mps2-an385/an386.
pub const UART0_BASE: usize = 0x4000_4000;

/// mps2-an386 interrupt lines used here (AN386 application note: IRQ 0 is UART0 RX).
#[derive(Clone, Copy)]
enum Irq {
    Uart0Rx = 0,
}

// SAFETY: the number is a valid external interrupt line of the AN386 image.
unsafe impl cortex_m::interrupt::InterruptNumber for Irq {
    fn number(self) -> u16 {
        self as u16
    }
}

pub struct CmsdkUart {
    base: usize,
}

impl CmsdkUart {
    /// # Safety
    /// `base` must be the address of a CMSDK APB UART that nothing else accesses.
    pub unsafe fn new(base: usize, sysclk_hz: u32, baud: u32) -> Self {
        let u = CmsdkUart { base };
        let div = (sysclk_hz / baud.max(1)).max(16);
        u.write_reg(BAUDDIV, div);
        u.write_reg(CTRL, CTRL_TX_EN | CTRL_RX_EN | CTRL_RX_INT_EN);
        // The RX interrupt only wakes the core from WFI (PRIMASK stays set, no handler runs): sleeping instead of
        // polling hands the emulator's main loop the CPU, which delivers the next byte at once. A polling guest
        // gets one byte per emulator time slice, about 100 times slower.
        cortex_m::interrupt::disable();
        // SAFETY: unmasking with PRIMASK set cannot preempt anything; no handler is ever entered.
        unsafe { cortex_m::peripheral::NVIC::unmask(Irq::Uart0Rx) };
        u
    }

    fn read_reg(&self, off: usize) -> u32 {
        // SAFETY: `new`'s contract: base is a UART register block owned by this driver.
        unsafe { read_volatile((self.base + off) as *const u32) }
    }

    fn write_reg(&self, off: usize, v: u32) {
        // SAFETY: as in read_reg.
        unsafe { write_volatile((self.base + off) as *mut u32, v) }
    }

    /// Non-blocking receive of one byte.
    pub fn try_read_byte(&mut self) -> Option<u8> {
        if self.read_reg(STATE) & STATE_RX_FULL != 0 {
            Some(self.read_reg(DATA) as u8)
        } else {
            None
        }
    }

    /// Wait (asleep) for one byte.
    pub fn read_byte_blocking(&mut self) -> u8 {
        loop {
            // Clear the source, then the latched NVIC pending bit, then look: a byte that lands after the look
            // sets the pending bit again, so the WFI below returns at once instead of missing it.
            self.write_reg(INTSTATUS, INT_RX);
            cortex_m::peripheral::NVIC::unpend(Irq::Uart0Rx);
            if let Some(b) = self.try_read_byte() {
                return b;
            }
            cortex_m::asm::wfi();
        }
    }

    pub fn write_byte(&mut self, b: u8) {
        while self.read_reg(STATE) & STATE_TX_FULL != 0 {}
        self.write_reg(DATA, b as u32);
    }
}

impl embedded_io::ErrorType for CmsdkUart {
    type Error = Infallible;
}

impl embedded_io::Read for CmsdkUart {
    /// Blocks until at least one byte is there, then returns what is available without waiting further.
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Infallible> {
        if buf.is_empty() {
            return Ok(0);
        }
        let mut n = 0;
        loop {
            if let Some(b) = self.try_read_byte() {
                buf[n] = b;
                n += 1;
                if n == buf.len() {
                    return Ok(n);
                }
            } else if n > 0 {
                return Ok(n);
            }
        }
    }
}

impl embedded_io::ReadReady for CmsdkUart {
    fn read_ready(&mut self) -> Result<bool, Infallible> {
        Ok(self.read_reg(STATE) & STATE_RX_FULL != 0)
    }
}

impl embedded_io::Write for CmsdkUart {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Infallible> {
        for &b in buf {
            self.write_byte(b);
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> Result<(), Infallible> {
        while self.read_reg(STATE) & STATE_TX_FULL != 0 {}
        Ok(())
    }
}

impl embedded_io::WriteReady for CmsdkUart {
    fn write_ready(&mut self) -> Result<bool, Infallible> {
        Ok(self.read_reg(STATE) & STATE_TX_FULL == 0)
    }
}
