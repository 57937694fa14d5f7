//! The host side of a board's link (the NUCLEO's USART2 through the ST-LINK virtual COM port, or the QEMU board's
//! UART1 on a pseudo-terminal): the frames of `controller_core::protocol` over a serial port.
//!
//! - [`Port`]: the device opened with `std::fs`, locked with `flock` (a second user gets "port busy"), raw mode
//!   and baud rate set with termios (a pseudo-terminal takes and ignores the rate), reads with a 100 ms timeout.
//! - [`Board`]: requests and their answers ([`Board::status`], [`Board::config`], [`Board::apply`],
//!   [`Board::upload`]) and the telemetry stream ([`Board::next_frame`]). Every byte string that arrives is
//!   counted: good frames, CRC failures (a wrong baud rate shows as these), other garbage, and frames of another
//!   protocol version, which end the session with both versions named.
//! - [`record`]: decimated telemetry to CSV, with the telemetry the board sent, dropped or lost accounted for.

use std::fmt;
use std::fs::{File, OpenOptions};
use std::io::{self, Read, Write};
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Context, Result};
use controller_core::law::{LawGains, LawKind};
use controller_core::protocol::{
    self, ActuatorFrame, ConfigFrame, ConfigOp, ConfigResult, DesignFrame, DesignOp, DesignReply, Frame, FrameError,
    FrameReceiver, StatusQuery, StatusReply, UploadStatus, FRAME_MAX, PROTOCOL_VERSION,
};
use controller_core::supervisor::{Faults, Mode};

/// The boards' link rate (NUCLEO USART2, ST-LINK virtual COM port).
pub const DEFAULT_BAUD: u32 = 921_600;

/// An open, locked serial port in raw mode.
pub struct Port {
    file: File,
    path: PathBuf,
}

impl Port {
    /// Opens `path`, takes an exclusive lock on it, and sets raw mode 8N1 at `baud`.
    pub fn open(path: &Path, baud: u32) -> Result<Port> {
        let file = match OpenOptions::new()
            .read(true)
            .write(true)
            // non-blocking open: a serial port without carrier would otherwise block until CLOCAL is set below
            .custom_flags((rustix::fs::OFlags::NOCTTY | rustix::fs::OFlags::NONBLOCK).bits() as i32)
            .open(path)
        {
            Ok(f) => f,
            Err(e) if e.kind() == io::ErrorKind::NotFound => {
                bail!("no such port: {} (is the board plugged in? ST-LINK ports are /dev/ttyACM*)", path.display())
            }
            Err(e) if e.kind() == io::ErrorKind::PermissionDenied => {
                bail!("no permission to open {}: {e} (add yourself to the `dialout` group)", path.display())
            }
            Err(e) => return Err(anyhow!("opening {}: {e}", path.display())),
        };
        match rustix::fs::flock(&file, rustix::fs::FlockOperation::NonBlockingLockExclusive) {
            Ok(()) => {}
            Err(rustix::io::Errno::WOULDBLOCK) => {
                bail!("port busy: {} is in use by another process (it holds the port's lock)", path.display())
            }
            Err(e) => bail!("locking {}: {e}", path.display()),
        }
        let mut t = match rustix::termios::tcgetattr(&file) {
            Ok(t) => t,
            Err(rustix::io::Errno::NOTTY) => bail!("{} is not a serial port (not a terminal device)", path.display()),
            Err(e) => bail!("reading the terminal settings of {}: {e}", path.display()),
        };
        t.make_raw();
        t.set_speed(baud).map_err(|e| anyhow!("{} does not support {baud} baud: {e}", path.display()))?;
        t.control_modes |= rustix::termios::ControlModes::CLOCAL | rustix::termios::ControlModes::CREAD;
        t.control_modes &= !rustix::termios::ControlModes::CSTOPB;
        // reads return what arrived, or nothing after 100 ms
        t.special_codes[rustix::termios::SpecialCodeIndex::VMIN] = 0;
        t.special_codes[rustix::termios::SpecialCodeIndex::VTIME] = 1;
        rustix::termios::tcsetattr(&file, rustix::termios::OptionalActions::Now, &t)
            .map_err(|e| anyhow!("setting raw mode on {}: {e}", path.display()))?;
        // blocking reads from here on, bounded by VTIME
        let flags = rustix::fs::fcntl_getfl(&file).map_err(|e| anyhow!("{}: {e}", path.display()))?;
        rustix::fs::fcntl_setfl(&file, flags - rustix::fs::OFlags::NONBLOCK)
            .map_err(|e| anyhow!("{}: {e}", path.display()))?;
        let _ = rustix::termios::tcflush(&file, rustix::termios::QueueSelector::IOFlush);
        Ok(Port { file, path: path.to_path_buf() })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Reads what arrived within 100 ms (0 bytes: nothing did).
    pub fn read_some(&mut self, buf: &mut [u8]) -> Result<usize> {
        loop {
            match self.file.read(buf) {
                Ok(n) => return Ok(n),
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => return Ok(0),
                Err(e) => return Err(anyhow!("reading {}: {e}", self.path.display())),
            }
        }
    }

    pub fn write_all(&mut self, bytes: &[u8]) -> Result<()> {
        self.file.write_all(bytes).with_context(|| format!("writing {}", self.path.display()))
    }
}

/// What arrived on the link, counted by kind.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct RxCounters {
    /// Frames that decoded.
    pub frames: u64,
    /// Byte strings that failed the CRC-32.
    pub crc_errors: u64,
    /// Other garbage (COBS, kind, payload, too long).
    pub other_errors: u64,
    /// Frames of another protocol version.
    pub version_errors: u64,
    /// Bytes received.
    pub bytes: u64,
}

/// A board behind a port.
pub struct Board {
    port: Port,
    rx: FrameReceiver,
    pub counters: RxCounters,
    seq: u32,
    /// Frames decoded but not yet handed out, in order.
    frames: std::collections::VecDeque<(Instant, Frame)>,
    /// Telemetry that arrived while waiting for an answer, in order.
    backlog: std::collections::VecDeque<(Instant, ActuatorFrame)>,
}

/// How long [`Board::status`] waits for the first answer (a QEMU pty connects within about a second).
pub const FIRST_CONTACT: Duration = Duration::from_secs(3);
/// How long a request waits for its answer.
pub const ANSWER_TIMEOUT: Duration = Duration::from_secs(2);

impl Board {
    pub fn new(port: Port) -> Board {
        Board {
            port,
            rx: FrameReceiver::new(),
            counters: RxCounters::default(),
            seq: 1,
            frames: Default::default(),
            backlog: Default::default(),
        }
    }

    pub fn open(path: &Path, baud: u32) -> Result<Board> {
        Ok(Board::new(Port::open(path, baud)?))
    }

    pub fn port(&self) -> &Path {
        self.port.path()
    }

    fn next_seq(&mut self) -> u32 {
        let s = self.seq;
        self.seq = self.seq.wrapping_add(1);
        s
    }

    /// The next frame that arrives within `timeout` (`None`: none did). Garbage is counted; a frame of another
    /// protocol version is an error naming both versions.
    pub fn next_frame(&mut self, timeout: Duration) -> Result<Option<(Instant, Frame)>> {
        let deadline = Instant::now() + timeout;
        let mut buf = [0u8; 256];
        loop {
            if let Some(f) = self.frames.pop_front() {
                return Ok(Some(f));
            }
            let n = self.port.read_some(&mut buf)?;
            self.counters.bytes += n as u64;
            let now = Instant::now();
            for &b in &buf[..n] {
                match self.rx.push(b) {
                    None => {}
                    Some(Ok(f)) => {
                        self.counters.frames += 1;
                        self.frames.push_back((now, f));
                    }
                    Some(Err(FrameError::Crc)) => self.counters.crc_errors += 1,
                    Some(Err(FrameError::Version { found })) => {
                        self.counters.version_errors += 1;
                        bail!(
                            "protocol version mismatch on {}: the board speaks version {found}, this tool version \
                             {PROTOCOL_VERSION} (flash the firmware built from this checkout, or use the tool of \
                             the firmware's)",
                            self.port().display()
                        );
                    }
                    Some(Err(_)) => self.counters.other_errors += 1,
                }
            }
            if self.frames.is_empty() && Instant::now() >= deadline {
                return Ok(None);
            }
        }
    }

    /// The next telemetry frame (actuator frame), within `timeout`.
    pub fn next_telemetry(&mut self, timeout: Duration) -> Result<Option<(Instant, ActuatorFrame)>> {
        if let Some(t) = self.backlog.pop_front() {
            return Ok(Some(t));
        }
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.next_frame(left)? {
                Some((t, Frame::Actuator(a))) => return Ok(Some((t, a))),
                Some(_) => {}
                None => return Ok(None),
            }
            if let Some(t) = self.backlog.pop_front() {
                return Ok(Some(t));
            }
        }
    }

    /// Sends `bytes` and waits up to `timeout` for a frame that `answer` accepts; resends every `resend` when
    /// given (only for requests that may be repeated). Telemetry meanwhile goes to the backlog.
    fn request<T>(
        &mut self,
        bytes: &[u8],
        what: &str,
        timeout: Duration,
        resend: Option<Duration>,
        mut answer: impl FnMut(&Frame) -> Option<T>,
    ) -> Result<T> {
        let start = Instant::now();
        let before = self.counters;
        self.port.write_all(bytes)?;
        let mut last_send = start;
        loop {
            let now = Instant::now();
            if now - start >= timeout {
                return Err(self.silence_error(what, timeout, before));
            }
            if let Some(r) = resend {
                if now - last_send >= r {
                    self.port.write_all(bytes)?;
                    last_send = now;
                }
            }
            if let Some((t, f)) = self.next_frame(Duration::from_millis(100))? {
                if let Some(v) = answer(&f) {
                    return Ok(v);
                }
                if let Frame::Actuator(a) = f {
                    self.backlog.push_back((t, a));
                }
            }
        }
    }

    /// The error of a request without an answer: garbage that failed the CRC is reported as such.
    fn silence_error(&self, what: &str, timeout: Duration, before: RxCounters) -> anyhow::Error {
        let c = self.counters;
        let (crc, other, frames, bytes) = (
            c.crc_errors - before.crc_errors,
            c.other_errors - before.other_errors,
            c.frames - before.frames,
            c.bytes - before.bytes,
        );
        if frames == 0 && crc + other > 0 {
            anyhow!(
                "garbage on {}: {crc} byte strings failed the CRC check and {other} did not frame ({bytes} bytes, \
                 no good frame) while waiting {timeout:?} for the answer to {what}: wrong baud rate? (the boards \
                 run at {DEFAULT_BAUD})",
                self.port().display()
            )
        } else {
            anyhow!(
                "board not answering on {}: no answer to {what} within {timeout:?} ({bytes} bytes, {frames} good \
                 frames, {crc} CRC failures received meanwhile)",
                self.port().display()
            )
        }
    }

    /// The board's status (mode, latched faults, law, design, config results, counters).
    pub fn status(&mut self, timeout: Duration) -> Result<StatusReply> {
        let q = StatusQuery { seq: self.next_seq() };
        let bytes = encoded(|b| protocol::encode_status_query(&q, b))?;
        self.request(&bytes, "a status query", timeout, Some(Duration::from_millis(500)), |f| match f {
            Frame::StatusReply(s) if s.ack_seq == q.seq => Some(*s),
            _ => None,
        })
    }

    /// The configuration in force (a hello; changes nothing).
    pub fn config(&mut self) -> Result<ConfigFrame> {
        let hello = ConfigFrame {
            seq: 0,
            op: ConfigOp::Hello,
            law: LawKind::Passive,
            gains: LawGains::default(),
            safe_current_a: 1.0,
            auth: Default::default(),
        };
        let bytes = encoded(|b| protocol::encode_config(&hello, b))?;
        self.request(&bytes, "a config hello", ANSWER_TIMEOUT, Some(Duration::from_millis(500)), |f| match f {
            Frame::Config(c) => Some(*c),
            _ => None,
        })
    }

    /// Applies `law`, `gains` and `safe_current_a` (checked on the host with the core's own validation first) and
    /// confirms it with a status query; a refusal is an error with the controller's reason.
    pub fn apply(&mut self, law: LawKind, gains: LawGains, safe_current_a: f32) -> Result<StatusReply> {
        gains.validate().map_err(|e| anyhow!("not sent: {e} (checked on the host)"))?;
        if !(safe_current_a.is_finite() && safe_current_a >= 0.0) {
            bail!(
                "not sent: invalid `safe_current_a` = {safe_current_a}: expected finite and >= 0 (checked on the host)"
            );
        }
        let before = self.status(FIRST_CONTACT)?;
        // the controller takes a config frame only if its seq follows the last applied one
        let seq = if before.config_applied { before.config_seq.wrapping_add(1) } else { 1 };
        let frame = ConfigFrame { seq, op: ConfigOp::Apply, law, gains, safe_current_a, auth: Default::default() };
        let bytes = encoded(|b| protocol::encode_config(&frame, b))?;
        // not resent: a repeated apply would be refused as a replay
        self.request(&bytes, "the config frame", ANSWER_TIMEOUT, None, |f| match f {
            Frame::Config(c) => Some(*c),
            _ => None,
        })?;
        let after = self.status(ANSWER_TIMEOUT)?;
        if after.last_config_seq != seq {
            bail!("the board did not record config frame {seq} (its last is {})", after.last_config_seq);
        }
        match after.last_config {
            ConfigResult::Applied => Ok(after),
            ConfigResult::Replayed => bail!(
                "refused by the controller: config frame seq {seq} does not follow the last applied one ({}) \
                 (replay protection)",
                after.config_seq
            ),
            ConfigResult::Invalid => bail!(
                "refused by the controller: invalid `{}` (the controller's own limits, e.g. the safe current \
                 within its floor and I_max, the passive current <= I_max)",
                field_name(&after.refused_field)
            ),
            ConfigResult::Unauthenticated => bail!(
                "refused by the controller: it requires signed config frames (`{}`: missing or wrong signature, or \
                 a timestamp that does not grow); this tool does not sign",
                field_name(&after.refused_field)
            ),
            ConfigResult::None => bail!("the board reports no config frame"),
        }
    }

    /// Uploads a design blob (`Hold`, `Begin`, chunks, `Commit`), each frame answered before the next;
    /// `progress(done, total)` after each. Returns the fingerprint the board runs at the end.
    pub fn upload(&mut self, blob: &[u8], progress: &mut dyn FnMut(usize, usize)) -> Result<[u8; 16]> {
        let parts = controller_core::design::decode(blob).map_err(|e| anyhow!("not a design blob: {e}"))?;
        let fp = parts.fingerprint;
        controller_core::design::DecodedDesign::<{ controller_core::MAX_STATES }, { controller_core::MAX_RULES }>::build(&parts)
            .map_err(|e| anyhow!("not sent: the design does not check on the host: {e}"))?;
        let seq0 = self.seq;
        let frames: Vec<DesignFrame> = controller_core::upload::frames(blob, fp, seq0).collect();
        self.seq = seq0.wrapping_add(frames.len() as u32);
        let total = frames.len();
        let mut active = None;
        for (i, f) in frames.iter().enumerate() {
            let bytes = encoded(|b| protocol::encode_design(f, b))?;
            let what = format!("design frame {} of {total} ({})", i + 1, op_name(&f.op));
            let r: DesignReply = self.request(&bytes, &what, ANSWER_TIMEOUT, None, |fr| match fr {
                Frame::DesignReply(r) if r.ack_seq == f.seq => Some(*r),
                _ => None,
            })?;
            if r.status != UploadStatus::Ok {
                bail!(
                    "the board refused the upload at {what}: {} (the previous design stays active)",
                    upload_reason(r.status)
                );
            }
            active = Some(r.active);
            progress(i + 1, total);
        }
        let active = active.ok_or_else(|| anyhow!("empty design"))?;
        if active != fp {
            bail!("after the upload the board runs design {}, not {}", hex(&active), hex(&fp));
        }
        Ok(active)
    }
}

fn encoded(f: impl FnOnce(&mut [u8]) -> Result<usize, FrameError>) -> Result<Vec<u8>> {
    let mut b = [0u8; FRAME_MAX];
    let n = f(&mut b).map_err(|e| anyhow!("encoding a frame: {e}"))?;
    Ok(b[..n].to_vec())
}

fn op_name(op: &DesignOp) -> String {
    match op {
        DesignOp::Chunk { index, .. } => format!("chunk {index}"),
        DesignOp::Begin { total_len, .. } => format!("begin, {total_len} bytes"),
        other => format!("{other:?}").to_lowercase(),
    }
}

/// The controller's reason for a refused design frame, in words.
pub fn upload_reason(s: UploadStatus) -> &'static str {
    match s {
        UploadStatus::Ok => "accepted",
        UploadStatus::Running => "the law is driving (hold first)",
        UploadStatus::NotStarted => "no upload started",
        UploadStatus::OutOfOrder => "chunk out of order",
        UploadStatus::Oversize => "larger than the board's design buffer",
        UploadStatus::Missing => "bytes missing at the commit",
        UploadStatus::Crc => "the blob's CRC-32 is wrong",
        UploadStatus::Fingerprint => "the fingerprint inside the blob is not the announced one",
        UploadStatus::Invalid => "the design does not parse or a value is out of range",
        UploadStatus::Capacity => "more states or rules than the firmware holds",
    }
}

/// The refused field's name from a status reply.
pub fn field_name(raw: &[u8]) -> String {
    let end = raw.iter().position(|&b| b == 0).unwrap_or(raw.len());
    String::from_utf8_lossy(&raw[..end]).into_owned()
}

pub fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

/// Fault flags as `a+b` (`-` for none).
pub fn fault_names(f: Faults) -> String {
    let names: Vec<&str> = f.names().collect();
    if names.is_empty() {
        "-".into()
    } else {
        names.join("+")
    }
}

pub fn mode_name(m: Mode) -> &'static str {
    match m {
        Mode::Startup => "startup",
        Mode::Running => "running",
        Mode::Fault => "fault",
        Mode::Recovering => "recovering",
    }
}

/// A status reply as text, one item a line.
pub struct StatusText<'a>(pub &'a StatusReply, pub &'a RxCounters);

impl fmt::Display for StatusText<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (s, rx) = (self.0, self.1);
        let builtin = s.design == controller_core::generated::design_default::FINGERPRINT;
        let c = &s.counters;
        writeln!(f, "mode            {}", mode_name(s.mode))?;
        writeln!(f, "latched faults  {}", fault_names(s.latched))?;
        writeln!(f, "law             {}", s.law.name())?;
        writeln!(f, "design          {}{}", hex(&s.design), if builtin { " (built in)" } else { " (uploaded)" })?;
        let last = match s.last_config {
            ConfigResult::None => "none".to_string(),
            ConfigResult::Applied => format!("seq {} applied", s.last_config_seq),
            ConfigResult::Replayed => format!("seq {} refused (replay)", s.last_config_seq),
            ConfigResult::Invalid => {
                format!("seq {} refused (invalid `{}`)", s.last_config_seq, field_name(&s.refused_field))
            }
            ConfigResult::Unauthenticated => {
                format!("seq {} refused (not authentic: `{}`)", s.last_config_seq, field_name(&s.refused_field))
            }
        };
        writeln!(f, "last config     {last}")?;
        writeln!(f, "periods         {} ({} overruns)", c.periods, c.overruns)?;
        writeln!(
            f,
            "board received  {} frames, {} CRC failures, {} other bad frames",
            c.rx_frames, c.rx_crc_errors, c.rx_other_errors
        )?;
        writeln!(
            f,
            "telemetry       {} sent, {} dropped (transmit queue full)",
            c.telemetry_sent, c.telemetry_dropped
        )?;
        write!(
            f,
            "host received   {} frames, {} CRC failures, {} other bad frames ({} bytes)",
            rx.frames, rx.crc_errors, rx.other_errors, rx.bytes
        )
    }
}

/// The status as JSON.
pub fn status_json(s: &StatusReply, rx: &RxCounters) -> serde_json::Value {
    let c = &s.counters;
    serde_json::json!({
        "mode": mode_name(s.mode),
        "latched_faults": fault_names(s.latched),
        "law": s.law.name(),
        "design": hex(&s.design),
        "built_in_design": s.design == controller_core::generated::design_default::FINGERPRINT,
        "config_seq": if s.config_applied { Some(s.config_seq) } else { None },
        "last_config": format!("{:?}", s.last_config),
        "last_config_seq": s.last_config_seq,
        "refused_field": field_name(&s.refused_field),
        "periods": c.periods,
        "overruns": c.overruns,
        "board_rx_frames": c.rx_frames,
        "board_rx_crc_errors": c.rx_crc_errors,
        "board_rx_other_errors": c.rx_other_errors,
        "telemetry_sent": c.telemetry_sent,
        "telemetry_dropped": c.telemetry_dropped,
        "host": rx,
    })
}

/// One recorded telemetry frame.
#[derive(Debug, Clone, Copy)]
pub struct Sample {
    pub host_time_s: f64,
    pub frame: ActuatorFrame,
}

/// The CSV header of [`write_csv`]: one row per telemetry frame, units in the names (`s_m`: the sliding variable
/// of SMC or the error signal of the other laws, m; `q_law`: the law's control authority, in the law's own units,
/// see `controller_core::protocol::Diagnostics`).
pub const CSV_HEADER: &str =
    "host_time_s,seq,sensor_seq,law,mode,faults,current_cmd_a,disc_radius_um,rho_m2,s_m,q_law,demand_pa_s";

/// Writes the samples as tidy CSV ([`CSV_HEADER`]).
pub fn write_csv(out: &mut dyn Write, samples: &[Sample]) -> io::Result<()> {
    writeln!(out, "{CSV_HEADER}")?;
    for s in samples {
        let a = &s.frame;
        let d = &a.diag;
        writeln!(
            out,
            "{:.6},{},{},{},{},{},{},{},{},{},{},{}",
            s.host_time_s,
            a.seq,
            a.sensor_seq,
            a.law.name(),
            mode_name(a.mode),
            fault_names(a.faults),
            a.current_cmd_a,
            f64::from(d.rho_m2).max(0.0).sqrt() * 1e6,
            d.rho_m2,
            d.s,
            d.q,
            d.demand_pa_s
        )?;
    }
    Ok(())
}

/// What a recording saw, beside the samples.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct RecordSummary {
    pub received: u64,
    /// Telemetry frames the board queued between the two status replies that bracket the recording.
    pub board_sent: u64,
    /// Dropped on the board (transmit queue full).
    pub board_dropped: u64,
    /// Queued by the board but never received intact (`board_sent - board_dropped - received`).
    pub lost_in_transit: u64,
    /// Byte strings that failed the CRC during the recording.
    pub crc_errors: u64,
    pub other_errors: u64,
}

impl RecordSummary {
    /// Every telemetry frame missing from the recording.
    pub fn dropped_total(&self) -> u64 {
        self.board_dropped + self.lost_in_transit
    }
}

/// `--seconds` of `record` and `watch` as a duration, or an error naming the flag: 0 < s <= one day (the upper
/// bound also keeps it inside `Duration`, whose conversion panics past its range).
pub fn run_seconds(s: f64) -> Result<Duration> {
    if !(s.is_finite() && s > 0.0 && s <= 86_400.0) {
        bail!("invalid `--seconds` = {s}: expected 0 < N <= 86400");
    }
    Ok(Duration::from_secs_f64(s))
}

/// Records telemetry for `seconds`: a status reply before and after brackets the recording, so the board's
/// telemetry counters tell how many frames it sent and dropped in between.
pub fn record(board: &mut Board, seconds: f64) -> Result<(Vec<Sample>, RecordSummary)> {
    let span = run_seconds(seconds)?;
    let before = board.status(FIRST_CONTACT)?;
    let rx0 = board.counters;
    // frames that arrived before the first status reply belong to no bracket
    board.backlog.clear();
    let t0 = Instant::now();
    let end = t0 + span;
    let mut samples = Vec::new();
    while Instant::now() < end {
        if let Some((t, a)) = board.next_telemetry(end.saturating_duration_since(Instant::now()))? {
            samples.push(Sample { host_time_s: (t - t0).as_secs_f64(), frame: a });
        }
    }
    // the closing status reply: what arrives before it belongs to the recording (the backlog collects it)
    let after = board.status(ANSWER_TIMEOUT)?;
    while let Some((t, a)) = board.backlog.pop_front() {
        samples.push(Sample { host_time_s: (t - t0).as_secs_f64(), frame: a });
    }
    let sent = u64::from(after.counters.telemetry_sent.wrapping_sub(before.counters.telemetry_sent));
    let dropped = u64::from(after.counters.telemetry_dropped.wrapping_sub(before.counters.telemetry_dropped));
    let received = samples.len() as u64;
    let queued = sent.saturating_sub(dropped);
    let summary = RecordSummary {
        received,
        board_sent: sent,
        board_dropped: dropped,
        lost_in_transit: queued.saturating_sub(received),
        crc_errors: board.counters.crc_errors - rx0.crc_errors,
        other_errors: board.counters.other_errors - rx0.other_errors,
    };
    Ok((samples, summary))
}

/// Sets the gain `name` (a field of `LawGains`, e.g. `fl_k1`) to `value`; an unknown name lists the known ones.
pub fn set_gain(g: &mut LawGains, name: &str, value: f64) -> Result<()> {
    let mut v = serde_json::to_value(*g)?;
    let map = v.as_object_mut().ok_or_else(|| anyhow!("gains are not a map"))?;
    if !map.contains_key(name) {
        let known: Vec<&str> = map.keys().map(String::as_str).collect();
        bail!("unknown gain `{name}`; expected one of {}", known.join(", "));
    }
    map.insert(name.to_string(), serde_json::json!(value));
    *g = serde_json::from_value(v)?;
    Ok(())
}

/// The link budget of a board (`firmware/README.md`): bytes per second of each stream against the UART's.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Budget {
    /// UART bytes per second at the baud rate, 8N1 (10 bits a byte).
    pub uart_bytes_s: f64,
    /// Telemetry: the largest actuator frame every `TELEMETRY_EVERY` periods.
    pub telemetry_bytes_s: f64,
    /// Its share of the UART.
    pub telemetry_share: f64,
    /// The largest answer (a status reply) takes a telemetry slot, so answers add nothing on top.
    pub largest_answer_bytes: usize,
    /// Bytes the UART moves in one telemetry slot (`TELEMETRY_EVERY` periods).
    pub slot_bytes: f64,
}

/// The budget at `baud` and a control rate of `control_hz`.
pub fn budget(baud: u32, control_hz: f64) -> Budget {
    use controller_core::protocol::{ACTUATOR_FRAME_MAX, CONFIG_FRAME_MAX, DESIGN_REPLY_MAX, STATUS_REPLY_MAX};
    let uart = f64::from(baud) / 10.0;
    let every = f64::from(protocol::TELEMETRY_EVERY);
    let telemetry = ACTUATOR_FRAME_MAX as f64 * control_hz / every;
    Budget {
        uart_bytes_s: uart,
        telemetry_bytes_s: telemetry,
        telemetry_share: telemetry / uart,
        largest_answer_bytes: STATUS_REPLY_MAX.max(CONFIG_FRAME_MAX).max(DESIGN_REPLY_MAX),
        slot_bytes: uart * every / control_hz,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use controller_core::protocol::*;

    /// The figures of the README's link budget, and the rules that keep the link unsaturated: the telemetry takes
    /// at most half the UART; an answer takes a telemetry slot, and the answers that come one a slot for long (a
    /// design upload's replies) fit in the bytes the UART moves in a slot; a status reply or a config answer (one
    /// per `status` or `set`; the config frame carries its signature trailer), larger than a slot, is a one-off
    /// that the transmit queue (256 bytes on both boards) holds with the telemetry.
    #[test]
    fn the_telemetry_decimation_keeps_the_link_unsaturated() {
        let mut buf = [0u8; FRAME_MAX];
        let typical = ActuatorFrame {
            seq: 123_456,
            sensor_seq: 123_400,
            current_cmd_a: 1.23,
            law: LawKind::FeedbackLinearization,
            mode: Mode::Running,
            faults: Faults::NONE,
            diag: protocol::Diagnostics { rho_m2: 6.9e-9, s: 1e-5, q: 6e-5, demand_pa_s: 0.2 },
        };
        let n_typ = encode_actuator(&typical, &mut buf).unwrap();
        let b = budget(DEFAULT_BAUD, 10_000.0);
        println!(
            "frames on the wire (max / typical): actuator {ACTUATOR_FRAME_MAX} / {n_typ}, sensor {SENSOR_FRAME_MAX}, \
             config {CONFIG_FRAME_MAX}, design {DESIGN_FRAME_MAX}, design reply {DESIGN_REPLY_MAX}, status query \
             {STATUS_QUERY_MAX}, status reply {STATUS_REPLY_MAX}"
        );
        println!("{b:?}");
        assert!(b.telemetry_share <= 0.5, "{b:?}");
        assert!(DESIGN_REPLY_MAX as f64 <= b.slot_bytes, "{b:?}");
        const { assert!(STATUS_REPLY_MAX + 2 * ACTUATOR_FRAME_MAX <= 256) };
        const { assert!(CONFIG_FRAME_MAX + 2 * ACTUATOR_FRAME_MAX <= 256) };
        // at a tenth of the decimation the telemetry alone would not fit
        assert!(ACTUATOR_FRAME_MAX as f64 * 10_000.0 > b.uart_bytes_s);
    }

    #[test]
    fn gains_by_name_and_the_csv_rows() {
        let mut g = LawGains::default();
        set_gain(&mut g, "fl_k1", 612.5).unwrap();
        assert_eq!(g.fl_k1, 612.5);
        let e = set_gain(&mut g, "fl_k9", 1.0).unwrap_err().to_string();
        assert!(e.contains("unknown gain `fl_k9`") && e.contains("fl_k2"), "{e}");
        let a = ActuatorFrame {
            seq: 7,
            sensor_seq: 70,
            current_cmd_a: 1.25,
            law: LawKind::Limit,
            mode: Mode::Recovering,
            faults: Faults::STALE | Faults::CONFIG,
            diag: protocol::Diagnostics { rho_m2: 1e-8, s: -2e-5, q: 3.0, demand_pa_s: 0.5 },
        };
        let mut out = Vec::new();
        write_csv(&mut out, &[Sample { host_time_s: 0.5, frame: a }]).unwrap();
        let text = String::from_utf8(out).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some(CSV_HEADER));
        let row: Vec<&str> = lines.next().unwrap().split(',').collect();
        let want = ["0.500000", "7", "70", "limit", "recovering", "stale+config", "1.25", "", "0.00000001", "-0.00002"];
        for (i, w) in want.iter().enumerate().filter(|(i, _)| *i != 7) {
            assert_eq!(row[i], *w, "column {i}");
        }
        assert!((row[7].parse::<f64>().unwrap() - 100.0).abs() < 1e-5, "radius {}", row[7]);
        assert_eq!(&row[10..], ["3", "0.5"]);
        assert_eq!(lines.next(), None);
    }
}
