//! `cargo xtask pil`: processor-in-the-loop. The firmware runs in QEMU (mps2-an386) and host-sim's SIL loop
//! drives it through the same byte transport it uses for the in-process controller.

pub mod qemu;
