//! ARM CMSDK APB UART (UART0 of mps2-an386 at 0x4000_4000, QEMU's first `-serial`; UART1 at 0x4000_5000, the
//! second), as `embedded-io` Read/Write.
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
const CTRL_TX_INT_EN: u32 = 1 << 2;
const CTRL_RX_INT_EN: u32 = 1 << 3;
const INT_TX: u32 = 1 << 0;
const INT_RX: u32 = 1 << 1;
const STATE_TX_FULL: u32 = 1 << 0;
const STATE_RX_FULL: u32 = 1 << 1;
const CTRL_TX_EN: u32 = 1 << 0;
const CTRL_RX_EN: u32 = 1 << 1;

/// Base address of UART0 on mps2-an385/an386.
pub const UART0_BASE: usize = 0x4000_4000;
/// Base address of UART1 on mps2-an385/an386.
pub const UART1_BASE: usize = 0x4000_5000;

/// mps2-an386 interrupt lines used here (AN386 application note: IRQ 0/1 are UART0 RX/TX, 2/3 UART1 RX/TX).
#[derive(Clone, Copy)]
pub enum Irq {
    Uart0Rx = 0,
    Uart1Rx = 2,
    Uart1Tx = 3,
}

// SAFETY: the number is a valid external interrupt line of the AN386 image.
unsafe impl cortex_m::interrupt::InterruptNumber for Irq {
    fn number(self) -> u16 {
        self as u16
    }
}

pub struct CmsdkUart {
    base: usize,
    rx_irq: Irq,
    tx_irq: Option<Irq>,
}

impl CmsdkUart {
    /// A UART whose RX interrupt line is `rx_irq` and, when `tx_irq` is given, whose TX interrupt (a byte left
    /// the transmit buffer) wakes the core too.
    ///
    /// # Safety
    /// `base` must be the address of a CMSDK APB UART that nothing else accesses, with these interrupt lines.
    pub unsafe fn new(base: usize, sysclk_hz: u32, baud: u32, rx_irq: Irq, tx_irq: Option<Irq>) -> Self {
        let u = CmsdkUart { base, rx_irq, tx_irq };
        let div = (sysclk_hz / baud.max(1)).max(16);
        u.write_reg(BAUDDIV, div);
        let tx_int = if tx_irq.is_some() { CTRL_TX_INT_EN } else { 0 };
        u.write_reg(CTRL, CTRL_TX_EN | CTRL_RX_EN | CTRL_RX_INT_EN | tx_int);
        // The interrupts only wake the core from WFI (PRIMASK stays set, no handler runs): sleeping instead of
        // polling hands the emulator's main loop the CPU, which delivers the next byte at once. A polling guest
        // gets one byte per emulator time slice, about 100 times slower.
        cortex_m::interrupt::disable();
        // SAFETY: unmasking with PRIMASK set cannot preempt anything; no handler is ever entered.
        unsafe {
            cortex_m::peripheral::NVIC::unmask(rx_irq);
            if let Some(t) = tx_irq {
                cortex_m::peripheral::NVIC::unmask(t);
            }
        }
        u
    }

    /// Clears this UART's wake-up sources (the interrupt flags and their latched NVIC pending bits). Call before
    /// looking at the UART and then sleeping: an event after the look sets them again, so the WFI returns.
    pub fn arm_wake(&mut self) {
        self.write_reg(INTSTATUS, INT_RX | INT_TX);
        cortex_m::peripheral::NVIC::unpend(self.rx_irq);
        if let Some(t) = self.tx_irq {
            cortex_m::peripheral::NVIC::unpend(t);
        }
    }

    /// True when a received byte waits.
    pub fn rx_ready(&self) -> bool {
        self.read_reg(STATE) & STATE_RX_FULL != 0
    }

    /// True when the transmit buffer takes a byte.
    pub fn tx_ready(&self) -> bool {
        self.read_reg(STATE) & STATE_TX_FULL == 0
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

    pub fn write_byte(&mut self, b: u8) {
        while self.read_reg(STATE) & STATE_TX_FULL != 0 {}
        self.write_reg(DATA, b as u32);
    }

    /// Writes every byte, waiting as the transmit buffer frees (`embedded_io::Write::write_all` would check the
    /// lengths its `write` returns, a panic path).
    pub fn write_bytes(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_byte(b);
        }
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
    /// Waits for the first byte only, then writes while the transmit buffer takes bytes: the link's queue is
    /// pumped without waiting for the host ([`Self::write_bytes`] writes everything).
    fn write(&mut self, buf: &[u8]) -> Result<usize, Infallible> {
        let Some((&first, rest)) = buf.split_first() else { return Ok(0) };
        self.write_byte(first);
        let mut n = 1;
        for &b in rest {
            if !self.tx_ready() {
                break;
            }
            self.write_reg(DATA, b as u32);
            n += 1;
        }
        Ok(n)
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
