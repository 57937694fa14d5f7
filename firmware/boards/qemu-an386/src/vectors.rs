//! Interrupt vector table of mps2-an386 (32 external lines, AN386 application note), all to `DefaultHandler`.
//!
//! The firmware masks interrupts (PRIMASK) and uses the UART0 RX line only to wake from WFI, so no handler ever
//! runs; the table exists because cortex-m-rt's `device` feature expects the device to provide it.

extern "C" {
    fn DefaultHandler();
}

#[link_section = ".vector_table.interrupts"]
#[no_mangle]
#[used]
static __INTERRUPTS: [unsafe extern "C" fn(); 32] = [DefaultHandler; 32];
