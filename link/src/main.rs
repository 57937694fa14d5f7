//! `cargo run --release -p link -- --port PATH [--baud 921600] <status|set|upload|record|watch>`: talk to a board
//! over its link (see the crate documentation and `firmware/README.md`).

use std::io::Write;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Context, Result};
use clap::{Parser, Subcommand};
use controller_core::law::LawKind;
use link::{Board, DEFAULT_BAUD, FIRST_CONTACT};

#[derive(Parser)]
#[command(name = "link", about = "Status, configuration, design upload and telemetry of a board over its serial link")]
struct Cli {
    /// The board's serial port (NUCLEO: the ST-LINK's /dev/ttyACM*; QEMU: the pty of UART1).
    #[arg(long, value_name = "PATH")]
    port: PathBuf,
    /// Baud rate (a pseudo-terminal ignores it).
    #[arg(long, default_value_t = DEFAULT_BAUD, allow_hyphen_values = true)]
    baud: u32,
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Mode, latched faults, law, active design, config results, frame counters, overruns.
    Status {
        /// JSON on stdout instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Change law, gains, setpoint or safe current (checked on the host, then by the controller).
    Set {
        /// The law (passive, on-off, fl, smc, fuzzy, limit).
        #[arg(long)]
        law: Option<String>,
        /// A gain by its name in `LawGains`, e.g. `--gain fl_k1=500` (repeatable).
        #[arg(long, value_name = "NAME=VALUE")]
        gain: Vec<String>,
        /// Setpoint of the `limit` law: the disc orbit radius to hold, um.
        #[arg(long, value_name = "UM", allow_hyphen_values = true)]
        limit_um: Option<f64>,
        /// Current applied on any fault, A.
        #[arg(long, value_name = "A", allow_hyphen_values = true)]
        safe_current_a: Option<f32>,
    },
    /// Upload the design in DIR (its `design.postcard`, as `reduced-model design --out DIR` writes it).
    Upload {
        #[arg(long, value_name = "DIR")]
        design: PathBuf,
    },
    /// Record the decimated telemetry to CSV for N seconds.
    Record {
        #[arg(long, value_name = "N", allow_hyphen_values = true)]
        seconds: f64,
        #[arg(long, value_name = "F.csv")]
        out: PathBuf,
        /// The summary as JSON on stdout.
        #[arg(long)]
        json: bool,
    },
    /// A live line: mode, law, disc radius, current, faults (Ctrl-C ends it).
    Watch {
        /// Refresh rate, Hz.
        #[arg(long, default_value_t = 4.0, allow_hyphen_values = true)]
        hz: f64,
        /// Stop after this many seconds (default: run until interrupted).
        #[arg(long, allow_hyphen_values = true)]
        seconds: Option<f64>,
    },
}

fn main() {
    if let Err(e) = run(Cli::parse()) {
        eprintln!("link: error: {e:#}");
        std::process::exit(1);
    }
}

/// The flags checked before the port is opened (a duration out of range would also panic in `Duration`).
fn check_flags(cmd: &Cmd) -> Result<()> {
    let seconds = |s: f64| link::run_seconds(s).map(|_| ());
    match *cmd {
        Cmd::Record { seconds: s, .. } => seconds(s),
        Cmd::Watch { hz, seconds: s } => {
            if !(hz.is_finite() && (0.1..=50.0).contains(&hz)) {
                bail!("invalid `--hz` = {hz}: expected 0.1 ..= 50");
            }
            s.map_or(Ok(()), seconds)
        }
        _ => Ok(()),
    }
}

fn run(cli: Cli) -> Result<()> {
    check_flags(&cli.cmd)?;
    let mut board = Board::open(&cli.port, cli.baud)?;
    match cli.cmd {
        Cmd::Status { json } => {
            let s = board.status(FIRST_CONTACT)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&link::status_json(&s, &board.counters))?);
            } else {
                println!("{}", link::StatusText(&s, &board.counters));
            }
        }
        Cmd::Set { law, gain, limit_um, safe_current_a } => {
            let current = board.config()?;
            let law = match law {
                None => current.law,
                Some(n) => LawKind::from_name(&n)
                    .ok_or_else(|| anyhow!("unknown law `{n}`; expected one of {}", LawKind::NAMES.join(", ")))?,
            };
            let mut gains = current.gains;
            for g in &gain {
                let (name, value) = g.split_once('=').ok_or_else(|| anyhow!("`--gain {g}`: expected NAME=VALUE"))?;
                let value: f64 = value.trim().parse().with_context(|| format!("`--gain {g}`: not a number"))?;
                link::set_gain(&mut gains, name.trim(), value)?;
            }
            if let Some(um) = limit_um {
                gains.limit_r_set_m = (um * 1e-6) as f32;
            }
            let safe = safe_current_a.unwrap_or(current.safe_current_a);
            let s = board.apply(law, gains, safe)?;
            println!(
                "applied: law {} (config seq {}), safe current {safe} A; mode {}",
                s.law.name(),
                s.config_seq,
                link::mode_name(s.mode)
            );
        }
        Cmd::Upload { design } => {
            let path = design.join("design.postcard");
            let blob = std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
            let t0 = Instant::now();
            let mut last_pct = usize::MAX;
            let active = board.upload(&blob, &mut |done, total| {
                let pct = done * 100 / total.max(1);
                if pct / 10 != last_pct / 10 || done == total {
                    eprint!("\rupload: {done}/{total} frames ({pct} %)");
                    last_pct = pct;
                }
            })?;
            eprintln!();
            println!(
                "uploaded {} ({} bytes, {:.2} s); the board runs design {}",
                path.display(),
                blob.len(),
                t0.elapsed().as_secs_f64(),
                link::hex(&active)
            );
        }
        Cmd::Record { seconds, out, json } => {
            let (samples, sum) = link::record(&mut board, seconds)?;
            let mut f = std::io::BufWriter::new(
                std::fs::File::create(&out).with_context(|| format!("creating {}", out.display()))?,
            );
            link::write_csv(&mut f, &samples)?;
            f.flush()?;
            if json {
                println!("{}", serde_json::to_string_pretty(&sum)?);
            } else {
                println!(
                    "recorded {} telemetry frames in {seconds} s to {}; the board sent {}, dropped {} (queue full), \
                     {} lost in transit; {} CRC failures, {} other bad frames",
                    sum.received,
                    out.display(),
                    sum.board_sent,
                    sum.board_dropped,
                    sum.lost_in_transit,
                    sum.crc_errors,
                    sum.other_errors
                );
            }
            if sum.dropped_total() > 0 {
                eprintln!("link: warning: {} telemetry frames missing from the recording", sum.dropped_total());
            }
        }
        Cmd::Watch { hz, seconds } => {
            let s = board.status(FIRST_CONTACT)?;
            println!("design {} ; Ctrl-C ends", link::hex(&s.design));
            let period = Duration::from_secs_f64(1.0 / hz);
            let end = seconds.map(link::run_seconds).transpose()?.map(|span| Instant::now() + span);
            let mut last = None;
            let mut next = Instant::now() + period;
            let mut n = 0u64;
            loop {
                if let Some((_, a)) = board.next_telemetry(Duration::from_millis(50))? {
                    last = Some(a);
                    n += 1;
                }
                if Instant::now() >= next {
                    next += period;
                    match last {
                        Some(a) => eprint!(
                            "\r{:<10} {:<7} radius {:8.2} um  current {:6.3} A  faults {:<24} frames {n} crc {}   ",
                            link::mode_name(a.mode),
                            a.law.name(),
                            f64::from(a.diag.rho_m2).max(0.0).sqrt() * 1e6,
                            a.current_cmd_a,
                            link::fault_names(a.faults),
                            board.counters.crc_errors
                        ),
                        None => eprint!("\rno telemetry yet (crc failures {})   ", board.counters.crc_errors),
                    }
                }
                if end.is_some_and(|e| Instant::now() >= e) {
                    eprintln!();
                    break;
                }
            }
        }
    }
    Ok(())
}
