//! `cargo xtask size [--json]`: flash and static RAM of the release firmware of each board, against the budgets.
//!
//! Sizes come from the ELF section headers (parsed here, no binutils needed): flash holds every allocated section
//! with contents (vector table, code, read-only data, and the initial image of `.data`); static RAM is every
//! allocated writable section (`.data`, `.bss`, `.uninit`). The stack is not static RAM: cortex-m-rt places it at
//! the top of RAM, below it grows down toward the statics.

use crate::xtask::{ensure_thumb_target, repo_root, run};
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The firmware boards (package = binary name inside `firmware/`).
pub const BOARDS: [&str; 2] = ["qemu-an386", "nucleo-f446"];
/// Budgets of the issue: flash <= 64 KiB, static RAM <= 16 KiB (goals 48 / 8 KiB).
pub const FLASH_LIMIT_BYTES: u64 = 64 * 1024;
pub const RAM_LIMIT_BYTES: u64 = 16 * 1024;
pub const FLASH_GOAL_BYTES: u64 = 48 * 1024;
pub const RAM_GOAL_BYTES: u64 = 8 * 1024;

#[derive(clap::Args)]
pub struct SizeArgs {
    /// Print one JSON object: {"<board>": {"flash_bytes": .., "ram_bytes": ..}, ..}.
    #[arg(long)]
    pub json: bool,
    /// Use the ELF files already built instead of building them first.
    #[arg(long)]
    pub no_build: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Sizes {
    pub flash_bytes: u64,
    pub ram_bytes: u64,
}

pub fn firmware_dir() -> PathBuf {
    repo_root().join("firmware")
}

/// A `cargo` for the firmware workspace: its own directory, its own target dir, no host-workspace overrides.
pub fn firmware_cargo() -> Command {
    let mut c = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    c.current_dir(firmware_dir());
    for v in ["CARGO_TARGET_DIR", "CARGO_BUILD_TARGET", "RUSTFLAGS", "CARGO_ENCODED_RUSTFLAGS"] {
        c.env_remove(v);
    }
    c
}

/// Path of a board's release ELF.
pub fn elf_path(board: &str) -> PathBuf {
    firmware_dir().join("target/thumbv7em-none-eabihf/release").join(board)
}

/// Build a board's release firmware, with extra cargo arguments (e.g. `--features`).
pub fn build_board(board: &str, extra: &[&str]) -> Result<PathBuf> {
    ensure_thumb_target()?;
    run(firmware_cargo().args(["build", "--release", "-p", board]).args(extra))?;
    Ok(elf_path(board))
}

pub fn size(args: &SizeArgs) -> Result<()> {
    let mut all = serde_json::Map::new();
    let mut over = Vec::new();
    for board in BOARDS {
        let elf = if args.no_build { elf_path(board) } else { build_board(board, &[])? };
        let s = elf_sizes(&elf)?;
        if s.flash_bytes > FLASH_LIMIT_BYTES {
            over.push(format!("{board}: flash {} B > {} B", s.flash_bytes, FLASH_LIMIT_BYTES));
        }
        if s.ram_bytes > RAM_LIMIT_BYTES {
            over.push(format!("{board}: static RAM {} B > {} B", s.ram_bytes, RAM_LIMIT_BYTES));
        }
        if !args.json {
            let goal = |v: u64, g: u64| if v <= g { "within goal" } else { "over goal, within limit" };
            println!(
                "{board:12} flash {:6} B ({}), static RAM {:6} B ({})",
                s.flash_bytes,
                goal(s.flash_bytes, FLASH_GOAL_BYTES),
                s.ram_bytes,
                goal(s.ram_bytes, RAM_GOAL_BYTES)
            );
        }
        all.insert(board.to_string(), serde_json::to_value(s)?);
    }
    if args.json {
        println!("{}", serde_json::Value::Object(all));
    }
    if !over.is_empty() {
        bail!("firmware over budget: {}", over.join("; "));
    }
    Ok(())
}

pub fn elf_sizes(path: &Path) -> Result<Sizes> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    parse_elf32_sizes(&bytes).with_context(|| format!("parsing ELF {}", path.display()))
}

const SHF_WRITE: u32 = 0x1;
const SHF_ALLOC: u32 = 0x2;
const SHT_NOBITS: u32 = 8;

/// Flash and static RAM from the section headers of a little-endian ELF32 file.
pub fn parse_elf32_sizes(b: &[u8]) -> Result<Sizes> {
    if b.len() < 52 || &b[0..4] != b"\x7fELF" {
        bail!("not an ELF file");
    }
    if b[4] != 1 || b[5] != 1 {
        bail!("expected a 32-bit little-endian ELF (class {}, data {})", b[4], b[5]);
    }
    let u16_at =
        |o: usize| -> Result<u16> { Ok(u16::from_le_bytes(b.get(o..o + 2).context("truncated ELF")?.try_into()?)) };
    let u32_at =
        |o: usize| -> Result<u32> { Ok(u32::from_le_bytes(b.get(o..o + 4).context("truncated ELF")?.try_into()?)) };
    let shoff = u32_at(0x20)? as usize;
    let shentsize = u16_at(0x2E)? as usize;
    let shnum = u16_at(0x30)? as usize;
    if shentsize < 40 {
        bail!("section header entry size {shentsize} < 40");
    }
    let (mut flash, mut ram) = (0u64, 0u64);
    for i in 0..shnum {
        let h = shoff + i * shentsize;
        let (ty, flags, size) = (u32_at(h + 4)?, u32_at(h + 8)?, u32_at(h + 20)? as u64);
        if flags & SHF_ALLOC == 0 {
            continue;
        }
        if ty != SHT_NOBITS {
            flash += size;
        }
        if flags & SHF_WRITE != 0 {
            ram += size;
        }
    }
    Ok(Sizes { flash_bytes: flash, ram_bytes: ram })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A minimal ELF32 with the given (type, flags, size) sections.
    fn elf(sections: &[(u32, u32, u32)]) -> Vec<u8> {
        let shoff = 52usize;
        let mut b = vec![0u8; shoff + 40 * sections.len()];
        b[0..4].copy_from_slice(b"\x7fELF");
        b[4] = 1;
        b[5] = 1;
        b[0x20..0x24].copy_from_slice(&(shoff as u32).to_le_bytes());
        b[0x2E..0x30].copy_from_slice(&40u16.to_le_bytes());
        b[0x30..0x32].copy_from_slice(&(sections.len() as u16).to_le_bytes());
        for (i, &(ty, flags, size)) in sections.iter().enumerate() {
            let h = shoff + 40 * i;
            b[h + 4..h + 8].copy_from_slice(&ty.to_le_bytes());
            b[h + 8..h + 12].copy_from_slice(&flags.to_le_bytes());
            b[h + 20..h + 24].copy_from_slice(&size.to_le_bytes());
        }
        b
    }

    #[test]
    fn text_data_bss_and_debug_are_classified() {
        const PROGBITS: u32 = 1;
        let b = elf(&[
            (0, 0, 0),                                // null section
            (PROGBITS, SHF_ALLOC | 0x4, 1000),        // .text
            (PROGBITS, SHF_ALLOC, 200),               // .rodata
            (PROGBITS, SHF_ALLOC | SHF_WRITE, 30),    // .data: flash image and RAM
            (SHT_NOBITS, SHF_ALLOC | SHF_WRITE, 400), // .bss: RAM only
            (PROGBITS, 0, 99_999),                    // .debug_info: neither
        ]);
        assert_eq!(parse_elf32_sizes(&b).unwrap(), Sizes { flash_bytes: 1230, ram_bytes: 430 });
    }

    #[test]
    fn non_elf32_input_is_refused() {
        assert!(parse_elf32_sizes(b"hello").is_err());
        let mut b = elf(&[]);
        b[4] = 2; // ELF64
        assert!(parse_elf32_sizes(&b).is_err());
    }
}
