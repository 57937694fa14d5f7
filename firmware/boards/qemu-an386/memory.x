/* QEMU mps2-an386 (AN386 FPGA image, Cortex-M4F): code in ZBT SSRAM1, data in SSRAM2/3.
   The emulator maps 4 MiB at each; the firmware's budgets (64 KiB flash, 16 KiB static RAM) are checked by
   `cargo xtask size`, not by this map. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
