#!/bin/sh
# Cargo runner for the firmware workspace (`cargo run --release -p <board>`), chosen by the ELF name:
#   qemu-an386   -> boots the image in QEMU mps2-an386 (UART0 on stdio, UART1 - the host link - on a pty whose path
#                   QEMU prints first, semihosting for exit, icount for step cost)
#   nucleo-f446  -> flashes the NUCLEO-F446RE with probe-rs and prints the defmt log received over RTT
set -e
elf="$1"; shift
case "$(basename "$elf")" in
  qemu-an386*)
    exec qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic -monitor none \
      -semihosting-config enable=on,target=native -icount shift=0 -serial stdio \
      -chardev pty,id=uart1 -serial chardev:uart1 -kernel "$elf" "$@" ;;
  *)
    exec probe-rs run --chip STM32F446RETx "$elf" "$@" ;;
esac
