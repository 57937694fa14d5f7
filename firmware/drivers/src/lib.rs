#![no_std]
//! Board-independent parts of the MRSFD firmware.
//!
//! Everything here reaches hardware only through `embedded-hal` 1.0 and `embedded-io` traits, so it runs unchanged
//! on the STM32F446 board, in QEMU and on the host, where the tests drive it with `embedded-hal-mock`:
//! `cargo test -p mrsfd-drivers --target x86_64-unknown-linux-gnu` (from `firmware/`).

pub mod ad7606;
pub mod app;
pub mod board;
pub mod coil;
pub mod control;
pub mod keyphasor;
pub mod link;
#[cfg(feature = "panic-never")]
mod panic_never;
