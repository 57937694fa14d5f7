#![no_std]
//! no_std MRSFD rotor controller.
