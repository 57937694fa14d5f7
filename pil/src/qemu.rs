//! The QEMU side of processor-in-the-loop: boot the firmware in `qemu-system-arm -machine mps2-an386` with its
//! UART0 on a Unix socket, and exchange COBS-framed bytes with it in lockstep.
//!
//! Std only (no project crates), so the task runner (`cargo xtask pil`) and the end-to-end tests share this one
//! file. Timing inside the guest is deterministic: `-icount shift=0` runs one instruction per virtual nanosecond,
//! which is what makes the firmware's SysTick-based instruction counts meaningful. The emulator's stdout carries
//! the firmware's defmt log (defmt-semihosting); it is written to a file for `defmt-print`.

use std::fs::File;
use std::io::{self, Read, Write};
use std::os::unix::net::UnixStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The Cortex-M4F target of the firmware workspace.
pub const THUMB_TARGET: &str = "thumbv7em-none-eabihf";

/// A `cargo` for the firmware workspace (`<repo>/firmware`): its own directory and target dir, none of the host
/// workspace's overrides.
pub fn firmware_cargo(repo_root: &Path) -> Command {
    let mut c = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    c.current_dir(repo_root.join("firmware"));
    for v in ["CARGO_TARGET_DIR", "CARGO_BUILD_TARGET", "RUSTFLAGS", "CARGO_ENCODED_RUSTFLAGS"] {
        c.env_remove(v);
    }
    c
}

/// A board's target directory, as its `.cargo/config.toml` sets it: one per board, because the boards' configs
/// differ (the NUCLEO's linker), and cargo would otherwise rebuild every shared crate each time the other board
/// is built.
pub fn board_target_dir(repo_root: &Path, board: &str) -> PathBuf {
    repo_root.join("firmware/target").join(board)
}

/// A `cargo` in a board's own directory (`<repo>/firmware/boards/<board>`), where cargo reads that board's
/// `.cargo/config.toml` (its linker, e.g. flip-link for the NUCLEO, and its runner) on top of the workspace's.
pub fn board_cargo(repo_root: &Path, board: &str) -> Command {
    let mut c = firmware_cargo(repo_root);
    c.current_dir(repo_root.join("firmware/boards").join(board));
    c
}

/// Build a board's release firmware (in its own directory: [`board_cargo`]) and return its ELF. `opt_level` overrides the release profile's (for the
/// step-cost study); such builds go to their own target dir so the default build stays untouched.
pub fn build_firmware(
    repo_root: &Path,
    board: &str,
    features: &[&str],
    opt_level: Option<&str>,
) -> io::Result<PathBuf> {
    let mut c = board_cargo(repo_root, board);
    c.args(["build", "--release", "-p", board]);
    if !features.is_empty() {
        c.arg("--features").arg(features.join(","));
    }
    let mut target_dir = board_target_dir(repo_root, board);
    if let Some(o) = opt_level {
        c.env("CARGO_PROFILE_RELEASE_OPT_LEVEL", o);
        target_dir = target_dir.join(format!("opt-{o}"));
        c.arg("--target-dir").arg(&target_dir);
    }
    let args: Vec<String> = c.get_args().map(|a| a.to_string_lossy().into_owned()).collect();
    let env = opt_level.map(|o| format!("CARGO_PROFILE_RELEASE_OPT_LEVEL={o} ")).unwrap_or_default();
    let dir = repo_root.join("firmware/boards").join(board);
    eprintln!("xtask: $ (cd {} && {env}cargo {})", dir.display(), args.join(" "));
    let status = c.status()?;
    if !status.success() {
        return Err(io::Error::other(format!("firmware build of {board} failed ({status})")));
    }
    Ok(target_dir.join(THUMB_TARGET).join("release").join(board))
}

/// The emulator command line for a firmware ELF with UART0 on the Unix socket `socket` (QEMU is the server and
/// waits for one client before it starts the guest) and UART1, the board's host link, on a pseudo-terminal (QEMU
/// prints its path on stdout before the guest starts: `char device redirected to /dev/pts/N (label uart1)`, see
/// [`QemuLink::link_pty`]). While nothing has the pseudo-terminal open, QEMU drops what the guest sends there.
pub fn qemu_command(elf: &Path, socket: &Path) -> Command {
    let mut c = Command::new("qemu-system-arm");
    c.args(["-machine", "mps2-an386", "-cpu", "cortex-m4", "-display", "none", "-monitor", "none"]);
    c.args(["-icount", "shift=0", "-semihosting-config", "enable=on,target=native"]);
    c.arg("-chardev").arg(format!("socket,id=uart0,path={},server=on,wait=on", socket.display()));
    c.args(["-serial", "chardev:uart0"]);
    c.args(["-chardev", "pty,id=uart1", "-serial", "chardev:uart1"]);
    c.arg("-kernel").arg(elf);
    c
}

/// A running emulator with the firmware, connected.
pub struct QemuLink {
    child: Child,
    stream: UnixStream,
    pending: Vec<u8>,
    socket: PathBuf,
    defmt_log: PathBuf,
    /// What the emulator printed on stderr, and its own lines on stdout, so far (read by threads of their own).
    messages: std::sync::Arc<std::sync::Mutex<String>>,
}

impl QemuLink {
    /// Start the emulator on `elf`; its defmt log goes to `defmt_log`. Fails if `qemu-system-arm` cannot be
    /// started or does not open its socket within 10 s.
    pub fn spawn(elf: &Path, defmt_log: &Path) -> io::Result<Self> {
        let socket = std::env::temp_dir().join(format!("mrsfd-pil-{}-{}.sock", std::process::id(), unique()));
        let _ = std::fs::remove_file(&socket);
        let log = File::create(defmt_log)?;
        let mut child = qemu_command(elf, &socket)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| io::Error::new(e.kind(), format!("starting qemu-system-arm: {e}")))?;
        let stderr = std::sync::Arc::new(std::sync::Mutex::new(String::new()));
        if let Some(pipe) = child.stdout.take() {
            // QEMU's own lines (the pty announcement) go to `stderr`'s text, the guest's defmt log to the file
            let sink = stderr.clone();
            std::thread::spawn(move || split_stdout(pipe, log, &sink));
        }
        if let Some(mut pipe) = child.stderr.take() {
            let sink = stderr.clone();
            std::thread::spawn(move || {
                let mut buf = [0u8; 512];
                while let Ok(n @ 1..) = pipe.read(&mut buf) {
                    if let Ok(mut s) = sink.lock() {
                        s.push_str(&String::from_utf8_lossy(&buf[..n]));
                    }
                }
            });
        }
        let deadline = Instant::now() + Duration::from_secs(10);
        let stream = loop {
            match UnixStream::connect(&socket) {
                Ok(s) => break s,
                Err(e) => {
                    if let Ok(Some(status)) = child.try_wait() {
                        std::thread::sleep(Duration::from_millis(50));
                        let err = stderr.lock().map(|s| s.clone()).unwrap_or_default();
                        return Err(io::Error::other(format!("qemu-system-arm exited ({status}): {err}")));
                    }
                    if Instant::now() > deadline {
                        let _ = child.kill();
                        return Err(io::Error::new(e.kind(), format!("QEMU socket {}: {e}", socket.display())));
                    }
                    std::thread::sleep(Duration::from_millis(20));
                }
            }
        };
        Ok(QemuLink {
            child,
            stream,
            pending: Vec::new(),
            socket,
            defmt_log: defmt_log.to_path_buf(),
            messages: stderr,
        })
    }

    /// The pseudo-terminal of UART1 (the board's host link), as QEMU announced it on stderr; waits up to
    /// `timeout` for the announcement.
    pub fn link_pty(&self, timeout: Duration) -> io::Result<PathBuf> {
        let deadline = Instant::now() + timeout;
        loop {
            let text = self.messages.lock().map(|s| s.clone()).unwrap_or_default();
            if let Some(p) = parse_pty(&text, "uart1") {
                return Ok(p);
            }
            if Instant::now() > deadline {
                return Err(io::Error::new(
                    io::ErrorKind::TimedOut,
                    format!("QEMU did not announce the pty of uart1 within {timeout:?} (QEMU said: {text:?})"),
                ));
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    pub fn defmt_log(&self) -> &Path {
        &self.defmt_log
    }

    /// Send `request` (one encoded sensor frame, or any bytes) and collect what the firmware answers: every frame
    /// up to its per-step cost record is appended to `reply` (delimiters included); the record's instruction count
    /// is returned. Times out (`TimedOut`) when the guest stays silent for `timeout`; a closed emulator is
    /// `UnexpectedEof`.
    pub fn exchange(&mut self, request: &[u8], reply: &mut Vec<u8>, timeout: Duration) -> io::Result<u32> {
        self.stream.write_all(request)?;
        self.stream.set_read_timeout(Some(timeout))?;
        let mut buf = [0u8; 1024];
        loop {
            if let Some(i) = self.pending.iter().position(|&b| b == 0) {
                let frame: Vec<u8> = self.pending.drain(..=i).collect();
                if let Some(instructions) = parse_cost_record(&frame) {
                    return Ok(instructions);
                }
                reply.extend_from_slice(&frame);
                continue;
            }
            match self.stream.read(&mut buf) {
                Ok(0) => {
                    let status = self.child.try_wait().ok().flatten();
                    return Err(io::Error::new(
                        io::ErrorKind::UnexpectedEof,
                        format!("QEMU closed the UART socket (exit status {status:?})"),
                    ));
                }
                Ok(n) => self.pending.extend_from_slice(&buf[..n]),
                Err(e) if matches!(e.kind(), io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut) => {
                    return Err(io::Error::new(
                        io::ErrorKind::TimedOut,
                        format!("no reply from QEMU within {timeout:?}"),
                    ))
                }
                Err(e) => return Err(e),
            }
        }
    }
}

const PTY_LINE: &[u8] = b"char device redirected to ";

/// Copies QEMU's stdout to `log`, except the `char device redirected to ...` lines at its start (QEMU prints them
/// before the guest runs), which go to `text`.
fn split_stdout(mut pipe: impl Read, mut log: File, text: &std::sync::Mutex<String>) {
    let mut head = Vec::new();
    let mut header = true;
    let mut buf = [0u8; 4096];
    while let Ok(n @ 1..) = pipe.read(&mut buf) {
        if !header {
            let _ = log.write_all(&buf[..n]);
            continue;
        }
        head.extend_from_slice(&buf[..n]);
        loop {
            let line_end = head.iter().position(|&b| b == b'\n');
            match line_end {
                Some(i) if head.starts_with(PTY_LINE) => {
                    let line: Vec<u8> = head.drain(..=i).collect();
                    if let Ok(mut t) = text.lock() {
                        t.push_str(&String::from_utf8_lossy(&line));
                    }
                }
                _ if head.len() < PTY_LINE.len() && PTY_LINE.starts_with(&head) => break,
                _ if head.starts_with(PTY_LINE) => break,
                _ => {
                    header = false;
                    let _ = log.write_all(&head);
                    head.clear();
                    break;
                }
            }
        }
    }
    let _ = log.write_all(&head);
}

/// The path in QEMU's `char device redirected to /dev/pts/N (label LABEL)` line.
pub fn parse_pty(stderr: &str, label: &str) -> Option<PathBuf> {
    let tail = format!("(label {label})");
    stderr.lines().find_map(|l| {
        let rest = l.trim().strip_prefix("char device redirected to ")?.strip_suffix(tail.as_str())?;
        Some(PathBuf::from(rest.trim()))
    })
}

/// The firmware's per-step cost record (see `firmware/boards/qemu-an386/src/step_cost.rs`): three bytes with the
/// top bit set, 7-bit digits least significant first, then 0x00.
pub fn parse_cost_record(frame: &[u8]) -> Option<u32> {
    match frame {
        [a, b, c, 0] if a & b & c & 0x80 != 0 => {
            Some((*a as u32 & 0x7F) | ((*b as u32 & 0x7F) << 7) | ((*c as u32 & 0x7F) << 14))
        }
        _ => None,
    }
}

/// Instructions-per-step statistics over a PIL run.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepCost {
    pub steps: u64,
    pub mean: f64,
    pub max: u32,
}

impl StepCost {
    pub fn of(samples: &[u32]) -> StepCost {
        if samples.is_empty() {
            return StepCost::default();
        }
        let sum: u64 = samples.iter().map(|&v| v as u64).sum();
        StepCost {
            steps: samples.len() as u64,
            mean: sum as f64 / samples.len() as f64,
            max: *samples.iter().max().unwrap_or(&0),
        }
    }
}

fn unique() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static N: AtomicU64 = AtomicU64::new(0);
    N.fetch_add(1, Ordering::Relaxed)
}

impl Drop for QemuLink {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_file(&self.socket);
    }
}
