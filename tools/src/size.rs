//! `cargo xtask size [--json]`: flash and static RAM of the release firmware of each board, against the budgets.
//!
//! Sizes come from the ELF section headers (parsed here, no binutils needed): flash holds every allocated section
//! with contents (vector table, code, read-only data, and the initial image of `.data`); static RAM is every
//! allocated writable section (`.data`, `.bss`, `.uninit`). The stack is not static RAM: cortex-m-rt places it at
//! the top of RAM, below it grows down toward the statics.
//!
//! `--panic-sites` also lists every call into the core panic machinery left in each image after LTO (disassembly
//! with `llvm-objdump`, inlined call chains with `llvm-addr2line`), and walks the static call graph from each board's
//! control entry point (`TIM3`, the 10 kHz interrupt, on the NUCLEO; `main` on QEMU, whose whole program is the
//! control loop). The command fails if a panic function is reachable from that entry. The QEMU image has no panic
//! site at all (its `panic-never` build links); the NUCLEO keeps the HAL's configuration checks in start-up code
//! and defmt-rtt's re-entrancy guard in the main loop's logger, none of them reachable from the interrupt.

use crate::shell::{ensure_cargo_install, ensure_thumb_target, repo_root};
use anyhow::{bail, Context, Result};
use pil::qemu::{build_firmware, THUMB_TARGET};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The firmware boards (package = binary name inside `firmware/`).
pub const BOARDS: [&str; 2] = ["qemu-an386", "nucleo-f446"];
/// Budgets: flash <= 64 KiB, static RAM <= 16 KiB; goals 48 / 12 KiB, with every feature of the firmware.
pub const FLASH_LIMIT_BYTES: u64 = 64 * 1024;
pub const RAM_LIMIT_BYTES: u64 = 16 * 1024;
pub const FLASH_GOAL_BYTES: u64 = 48 * 1024;
pub const RAM_GOAL_BYTES: u64 = 12 * 1024;

#[derive(clap::Args)]
pub struct SizeArgs {
    /// Print one JSON object: {"<board>": {"flash_bytes": .., "ram_bytes": ..}, ..}.
    #[arg(long)]
    pub json: bool,
    /// Use the ELF files already built instead of building them first.
    #[arg(long)]
    pub no_build: bool,
    /// List the remaining panic call sites of each image (needs llvm-objdump and llvm-addr2line).
    #[arg(long)]
    pub panic_sites: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Sizes {
    pub flash_bytes: u64,
    pub ram_bytes: u64,
}

/// Path of a board's release ELF (default profile).
pub fn elf_path(board: &str) -> PathBuf {
    pil::qemu::board_target_dir(&repo_root(), board).join(THUMB_TARGET).join("release").join(board)
}

/// Build a board's release firmware (installing the rustup target first if missing).
pub fn build_board(board: &str) -> Result<PathBuf> {
    ensure_thumb_target()?;
    if board == "nucleo-f446" {
        // its linker (firmware/boards/nucleo-f446/.cargo/config.toml)
        ensure_cargo_install("flip-link", "flip-link")?;
    }
    Ok(build_firmware(&repo_root(), board, &[], None)?)
}

pub fn size(args: &SizeArgs) -> Result<()> {
    let mut all = serde_json::Map::new();
    let mut over = Vec::new();
    for board in BOARDS {
        let elf = if args.no_build { elf_path(board) } else { build_board(board)? };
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
        let mut entry = serde_json::to_value(s)?;
        if args.panic_sites {
            let (sites, graph) = panic_sites(&elf)?;
            let entry_fn = control_entry(board);
            let reach = graph.reachable_from(entry_fn);
            if reach.functions == 0 {
                bail!("{board}: control entry `{entry_fn}` not found in the disassembly");
            }
            if !args.json {
                println!("  {} panic call sites", sites.len());
                let mut groups: std::collections::BTreeMap<String, usize> = Default::default();
                for p in &sites {
                    *groups.entry(p.summary()).or_default() += 1;
                }
                for (g, n) in groups {
                    println!("    {n:3} x {g}");
                }
            }
            if !args.json {
                println!(
                    "  from `{entry_fn}`: {} functions reachable, {} panic functions, {} indirect calls (not followed)",
                    reach.functions,
                    reach.panics.len(),
                    reach.indirect_calls
                );
            }
            for p in &reach.panics {
                over.push(format!("{board}: panic function reachable from `{entry_fn}`: {p}"));
            }
            // the host link's interrupt (NUCLEO): a panic there would stop the control interrupt too
            if let Some(link_fn) = link_entry(board) {
                let link = graph.reachable_from(link_fn);
                if link.functions == 0 {
                    bail!("{board}: link interrupt `{link_fn}` not found in the disassembly");
                }
                if !args.json {
                    println!(
                        "  from `{link_fn}`: {} functions reachable, {} panic functions",
                        link.functions,
                        link.panics.len()
                    );
                }
                for p in &link.panics {
                    over.push(format!("{board}: panic function reachable from `{link_fn}`: {p}"));
                }
                entry["panics_reachable_from_link"] = serde_json::json!(link.panics.len());
            }
            entry["panic_sites"] = serde_json::json!(sites.len());
            entry["panics_reachable_from_control"] = serde_json::json!(reach.panics.len());
            entry["indirect_calls_in_control"] = serde_json::json!(reach.indirect_calls);
        }
        all.insert(board.to_string(), entry);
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

/// One call into the panic machinery: its address and the inlined call chain, innermost first.
#[derive(Debug, Clone)]
pub struct PanicSite {
    pub address: u64,
    /// (function, file:line), innermost first.
    pub frames: Vec<(String, String)>,
}

impl PanicSite {
    /// The innermost frame outside `core`, and the outermost frame (where the chain enters from a real call).
    pub fn summary(&self) -> String {
        let short = |f: &str| {
            let f = f.rsplit_once("/registry/src/").map(|(_, r)| r).unwrap_or(f);
            let f = f.split_once('/').filter(|(h, _)| h.starts_with("index.crates.io")).map(|(_, r)| r).unwrap_or(f);
            f.rsplit_once("/library/").map(|(_, r)| r.to_string()).unwrap_or_else(|| f.to_string())
        };
        let origin = self.frames.iter().find(|(_, file)| !file.contains("/library/core/")).map(|(_, f)| short(f));
        let outer = self.frames.last().map(|(func, _)| func.clone()).unwrap_or_default();
        format!("{} (in {outer})", origin.unwrap_or_else(|| format!("{:#x}", self.address)))
    }
}

/// The interrupt that serves a board's host link, walked like the control entry (the QEMU board serves its link
/// in `main`, already walked).
pub fn link_entry(board: &str) -> Option<&'static str> {
    (board == "nucleo-f446").then_some("USART2")
}

/// The control entry point of a board: the root of the "no panic reachable" walk.
pub fn control_entry(board: &str) -> &'static str {
    if board == "nucleo-f446" {
        "TIM3"
    } else {
        "main"
    }
}

const PANIC_TARGETS: [&str; 6] = [
    "core::panicking::",
    "core::slice::index::slice_index_fail",
    "core::option::unwrap_failed",
    "core::option::expect_failed",
    "core::result::unwrap_failed",
    "core::cell::panic_already",
];

/// Direct call/branch edges between functions of a disassembled image.
#[derive(Debug, Default)]
pub struct CallGraph {
    edges: std::collections::HashMap<String, std::collections::BTreeSet<String>>,
    indirect: std::collections::HashMap<String, usize>,
}

/// What a walk of the call graph found.
#[derive(Debug, Default)]
pub struct Reach {
    pub functions: usize,
    pub panics: Vec<String>,
    /// Register-indirect calls (`blx rN`) in reachable functions: their targets are not followed.
    pub indirect_calls: usize,
}

impl CallGraph {
    pub fn reachable_from(&self, root: &str) -> Reach {
        let mut seen = std::collections::BTreeSet::new();
        let mut stack = vec![root.to_string()];
        let mut reach = Reach::default();
        while let Some(f) = stack.pop() {
            if !seen.insert(f.clone()) {
                continue;
            }
            if is_panic_fn(&f) {
                reach.panics.push(f);
                continue;
            }
            reach.indirect_calls += self.indirect.get(&f).copied().unwrap_or(0);
            if let Some(next) = self.edges.get(&f) {
                stack.extend(next.iter().cloned());
            }
        }
        reach.functions = seen.iter().filter(|f| self.edges.contains_key(*f) || self.indirect.contains_key(*f)).count();
        reach
    }
}

fn is_panic_fn(name: &str) -> bool {
    PANIC_TARGETS.iter().any(|t| name.starts_with(t))
}

/// Calls into the panic machinery from outside it, with their inlined call chains, and the call graph.
pub fn panic_sites(elf: &Path) -> Result<(Vec<PanicSite>, CallGraph)> {
    let out = Command::new("llvm-objdump")
        .args(["-d", "-C", "--no-show-raw-insn"])
        .arg(elf)
        .output()
        .context("running llvm-objdump (Debian package llvm)")?;
    if !out.status.success() {
        bail!("llvm-objdump failed on {}", elf.display());
    }
    let (addrs, graph) = parse_disassembly(&String::from_utf8_lossy(&out.stdout));
    if addrs.is_empty() {
        return Ok((Vec::new(), graph));
    }
    let out = Command::new("llvm-addr2line")
        .args(["-f", "-C", "-i", "--output-style=JSON", "-e"])
        .arg(elf)
        .args(addrs.iter().map(|a| format!("{a:#x}")))
        .output()
        .context("running llvm-addr2line (Debian package llvm)")?;
    // One JSON array for all addresses, in order: [{"Address": .., "Symbol": [frames, innermost first]}, ..].
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).context("llvm-addr2line JSON output")?;
    let entries = v.as_array().context("llvm-addr2line JSON: expected an array")?;
    let mut sites = Vec::new();
    for (entry, &address) in entries.iter().zip(&addrs) {
        let frames = entry
            .get("Symbol")
            .and_then(|s| s.as_array())
            .map(|syms| {
                syms.iter()
                    .map(|f| {
                        let func = f.get("FunctionName").and_then(|x| x.as_str()).unwrap_or("").to_string();
                        let file = f.get("FileName").and_then(|x| x.as_str()).unwrap_or("");
                        let line = f.get("Line").and_then(|x| x.as_u64()).unwrap_or(0);
                        (func, format!("{file}:{line}"))
                    })
                    .collect()
            })
            .unwrap_or_default();
        sites.push(PanicSite { address, frames });
    }
    Ok((sites, graph))
}

/// Calls into the panic machinery (addresses) and the call graph from `llvm-objdump -d -C` output.
///
/// ARM mapping symbols (`$t`, `$d`, `$t.12`: where code and literal data start inside a function) are labels in
/// the listing but not functions: a label starting with `$` does not start a new function, and a branch target is
/// resolved by its address to the function that contains it, never by the label the listing prints beside it.
fn parse_disassembly(text: &str) -> (Vec<u64>, CallGraph) {
    let is_panic = is_panic_fn;
    // "08000f3c <name>:": function start addresses, mapping symbols skipped
    fn label(line: &str) -> Option<(u64, &str)> {
        let (addr, rest) = line.strip_suffix(">:")?.split_once(" <")?;
        Some((u64::from_str_radix(addr.trim(), 16).ok()?, rest))
    }
    let mut starts: Vec<(u64, &str)> = text.lines().filter_map(label).filter(|(_, n)| !n.starts_with('$')).collect();
    starts.sort();
    let function_at = |a: u64| match starts.binary_search_by(|(s, _)| s.cmp(&a)) {
        Ok(i) => starts.get(i).map(|x| x.1),
        Err(0) => None,
        Err(i) => starts.get(i - 1).map(|x| x.1),
    };
    let mut current = String::new();
    let mut addrs = Vec::new();
    let mut graph = CallGraph::default();
    for line in text.lines() {
        if let Some((_, name)) = label(line) {
            if !name.starts_with('$') {
                current = name.to_string();
                graph.edges.entry(current.clone()).or_default();
            }
            continue;
        }
        // "  8000a9e:      \tbl\t0x8001efe <core::slice::index::slice_index_fail> @ imm = #5212"
        let mut parts = line.split_whitespace();
        let (Some(addr), Some(op)) = (parts.next(), parts.next()) else { continue };
        let Some(addr) = addr.strip_suffix(':').and_then(|a| u64::from_str_radix(a, 16).ok()) else { continue };
        let operand = parts.next();
        if op == "blx" && operand.is_some_and(|r| r.starts_with('r') || r == "lr") {
            *graph.indirect.entry(current.clone()).or_default() += 1;
            continue;
        }
        // Every branch to another function is an edge: calls (bl), tail calls (b, b.w) and conditional tail
        // calls (bne.w ...). Branches inside the function resolve to the function itself.
        if !op.starts_with('b') || matches!(op, "bic" | "bics" | "bfi" | "bfc" | "bkpt") {
            continue;
        }
        let Some(target_addr) =
            operand.and_then(|o| o.strip_prefix("0x")).and_then(|h| u64::from_str_radix(h, 16).ok())
        else {
            continue;
        };
        let Some(target) = function_at(target_addr) else { continue };
        if target != current {
            graph.edges.entry(current.clone()).or_default().insert(target.to_string());
        }
        if matches!(op, "bl" | "b" | "b.w") && is_panic(target) && !is_panic(&current) {
            addrs.push(addr);
        }
    }
    (addrs, graph)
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
    fn call_graph_finds_panics_reachable_from_the_entry_only() {
        let text = "\
08000220 <TIM3>:
 8000222:      \tbl\t0x8000300 <helper> @ imm = #1
 8000226:      \tbeq\t0x8000230 <TIM3+0x10> @ imm = #2
 800022a:      \tblx\tr3

08000300 <helper>:
 8000302:      \tbne.w\t0x8000400 <leaf> @ imm = #1

08000400 <leaf>:
 8000402:      \tbx\tlr

08000500 <init>:
 8000502:      \tbl\t0x8000600 <core::panicking::panic> @ imm = #1
 8000506:      \tb.w\t0x8000300 <helper> @ imm = #1

08000600 <core::panicking::panic>:
 8000602:      \tbl\t0x8000700 <core::panicking::panic_fmt> @ imm = #1
";
        let (sites, graph) = parse_disassembly(text);
        assert_eq!(sites, [0x8000502], "only calls from outside the panic machinery are sites");
        let r = graph.reachable_from("TIM3");
        assert_eq!((r.functions, r.panics.len(), r.indirect_calls), (3, 0, 1));
        let r = graph.reachable_from("init");
        assert_eq!(r.panics, ["core::panicking::panic"]);
    }

    /// Mapping symbols are not functions: code after a `$t` label belongs to the function before it, and a branch
    /// the listing prints as `<$t+0x4>` goes to the function holding that address.
    #[test]
    fn mapping_symbols_do_not_split_functions() {
        let text = "\
08000220 <TIM3>:
 8000222:      \tbl\t0x8000304 <$t+0x4> @ imm = #1

08000300 <helper>:
 8000302:      \tnop

08000303 <$d>:
 8000303:      \t.word 0x0

08000304 <$t>:
 8000304:      \tbl\t0x8000400 <leaf> @ imm = #1

08000400 <leaf>:
 8000402:      \tbx\tlr

08000500 <init>:
 8000502:      \tbl\t0x8000600 <core::panicking::panic> @ imm = #1

08000600 <core::panicking::panic>:
 8000602:      \tbx\tlr
";
        let (_, graph) = parse_disassembly(text);
        assert!(!graph.edges.contains_key("$t") && !graph.edges.contains_key("$d"));
        let r = graph.reachable_from("TIM3");
        assert_eq!((r.functions, r.panics.len()), (3, 0), "TIM3 -> helper -> leaf");
        assert_eq!(graph.reachable_from("init").panics, ["core::panicking::panic"]);
    }

    #[test]
    fn non_elf32_input_is_refused() {
        assert!(parse_elf32_sizes(b"hello").is_err());
        let mut b = elf(&[]);
        b[4] = 2; // ELF64
        assert!(parse_elf32_sizes(&b).is_err());
    }
}
