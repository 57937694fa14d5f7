/* mps2-an386 has no device crate: the interrupt vectors come from src/vectors.rs (all DefaultHandler; the
   firmware takes no interrupt, it only wakes from WFI on UART0 RX). cortex-m-rt's `device` feature includes this
   file; it is on for both boards so that building them together unifies to the same cortex-m-rt. */
