//! defmt transport for QEMU: encoded log frames go to the host's stdout through semihosting (SYS_WRITE), read
//! back with `defmt-print -e <elf>`.
//!
//! Written here rather than taken from defmt-semihosting because that crate panics on a nested acquire and on
//! host I/O errors, and the release firmware must have no panic path: a nested acquire (impossible here, the
//! firmware runs with interrupts masked) drops the inner message, and a host write error drops the bytes.
//! Bytes are batched so that one message costs about one semihosting call, not one per field.

use core::cell::UnsafeCell;
use core::sync::atomic::{AtomicBool, Ordering};
use cortex_m_semihosting::hio::{self, HostStream};

const BUF: usize = 128;

struct Output {
    host: Option<HostStream>,
    buf: [u8; BUF],
    len: usize,
}

impl Output {
    fn push(&mut self, bytes: &[u8]) {
        for &b in bytes {
            if self.len >= BUF {
                self.flush();
            }
            if let Some(slot) = self.buf.get_mut(self.len) {
                *slot = b;
                self.len += 1;
            }
        }
    }

    fn flush(&mut self) {
        if self.host.is_none() {
            self.host = hio::hstdout().ok();
        }
        if let (Some(host), Some(bytes)) = (self.host.as_mut(), self.buf.get(..self.len)) {
            let _ = host.write_all(bytes);
        }
        self.len = 0;
    }
}

struct State {
    encoder: defmt::Encoder,
    out: Output,
}

static TAKEN: AtomicBool = AtomicBool::new(false);

/// The logger's state, only touched between a successful `acquire` (TAKEN false -> true) and the matching
/// `release`.
struct LoggerState(UnsafeCell<State>);

// SAFETY: every access goes through `state()`, whose callers hold TAKEN; the firmware is single-threaded and never
// logs from an interrupt.
unsafe impl Sync for LoggerState {}

static STATE: LoggerState = LoggerState(UnsafeCell::new(State {
    encoder: defmt::Encoder::new(),
    out: Output { host: None, buf: [0; BUF], len: 0 },
}));

#[allow(clippy::mut_from_ref)] // exclusive by the TAKEN protocol, see LoggerState
fn state() -> &'static mut State {
    // SAFETY: callers hold TAKEN (see `acquire`), so there is exactly one live reference at a time.
    unsafe { &mut *STATE.0.get() }
}

#[defmt::global_logger]
struct SemihostingLogger;

// SAFETY: acquire/release bracket every frame; the TAKEN flag makes a nested acquire a no-op rather than a
// second encoder user, and the firmware never logs from an interrupt.
unsafe impl defmt::Logger for SemihostingLogger {
    fn acquire() {
        if TAKEN.swap(true, Ordering::Acquire) {
            return;
        }
        let State { encoder, out } = state();
        encoder.start_frame(|b| out.push(b));
    }

    unsafe fn flush() {
        state().out.flush();
    }

    unsafe fn release() {
        let State { encoder, out } = state();
        encoder.end_frame(|b| out.push(b));
        out.flush();
        TAKEN.store(false, Ordering::Release);
    }

    unsafe fn write(bytes: &[u8]) {
        let State { encoder, out } = state();
        encoder.write(bytes, |b| out.push(b));
    }
}
