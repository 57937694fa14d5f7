//! The link tool end to end against the real firmware image: the QEMU board runs processor-in-the-loop on UART0
//! (host-sim's plant in closed loop, as `cargo xtask pil`), and the `link` binary talks to the same firmware on
//! UART1 through the pseudo-terminal QEMU gives it, as it would to the NUCLEO's USART2: status, set a law (and a
//! refused set with the controller's reason), record telemetry, watch, upload a design, status again. The recorded
//! telemetry is checked against the PIL trace: every telemetry frame is one of the actuator frames the PIL loop
//! received on UART0 (same controller `seq`), with the same current, law and mode.
//!
//! Needs `qemu-system-arm` and the `thumbv7em-none-eabihf` rustup target (as tests/tests/pil_link.rs).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use controller_core::law::LawKind;
use controller_core::protocol::{decode_actuator, ActuatorFrame, TELEMETRY_EVERY};
use host_sim::sil::link::{design_blob, LinkCommander};
use host_sim::sil::run::run_loop;
use host_sim::sil::transport::{LinkFaults, Transport};
use host_sim::sil::SilError;
use pil::{qemu, transport};
use rotor::spec::RotorSpec;

/// The PIL transport, keeping every actuator frame the loop received, and stoppable from outside.
struct Logged {
    inner: transport::QemuTransport,
    log: Arc<Mutex<Vec<ActuatorFrame>>>,
    stop: Arc<AtomicBool>,
}

const STOPPED: &str = "stopped by the test";

impl Transport for Logged {
    fn exchange(&mut self, request: &[u8], reply: &mut Vec<u8>) -> Result<(), SilError> {
        if self.stop.load(Ordering::Relaxed) {
            return Err(SilError::Transport(STOPPED.into()));
        }
        let start = reply.len();
        self.inner.exchange(request, reply)?;
        let frames: Vec<ActuatorFrame> =
            reply[start..].split_inclusive(|&b| b == 0).filter_map(|f| decode_actuator(f).ok()).collect();
        self.log.lock().unwrap().extend(frames);
        Ok(())
    }

    fn name(&self) -> &str {
        "qemu (logged)"
    }
}

fn link(port: &Path, args: &[&str]) -> Output {
    let t0 = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_link"))
        .arg("--port")
        .arg(port)
        .args(args)
        .output()
        .expect("run the link tool");
    eprintln!(
        "$ link --port {} {} ({:.2} s, {})\n{}{}",
        port.display(),
        args.join(" "),
        t0.elapsed().as_secs_f64(),
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn ok_json(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).expect("JSON on stdout")
}

#[test]
fn the_link_tool_drives_the_qemu_board_while_pil_runs() {
    let t0 = Instant::now();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("repo root").to_path_buf();
    assert!(
        Command::new("qemu-system-arm").arg("--version").output().is_ok(),
        "qemu-system-arm is missing: `apt-get install qemu-system-arm` (cargo xtask test does this)"
    );
    let elf = qemu::build_firmware(&root, "qemu-an386", &[], None).expect("firmware build");

    // The design to upload: the 6-state rig's, the blob `cargo xtask pil --config` uploads, in a design DIR.
    let other = RotorSpec::from_override_file(&root.join("tests/rigs/span12-disc44.toml")).expect("rig");
    let rpm = other.operation.speed_rpm;
    let oscn = transport::compare_scenario(other, rpm, 0.01, 1, 0.0).expect("scenario of the other rig");
    let (blob, fp) = design_blob(&oscn).expect("design blob");
    let fp_hex: String = fp.iter().map(|b| format!("{b:02x}")).collect();
    let dir: PathBuf = std::env::temp_dir().join(format!("link-qemu-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("design.postcard"), &blob).unwrap();

    // PIL on UART0: the default rotor, fl, for longer than the test needs (the test stops it).
    let spec = RotorSpec::default();
    let rpm = spec.operation.speed_rpm;
    let scn = transport::compare_scenario(spec, rpm, 5.0, 3, 0.05).expect("scenario");
    let prep = scn.prepare().expect("settled plant");
    let log_path = std::env::temp_dir().join(format!("link-qemu-{}.defmt", std::process::id()));
    let qemu = qemu::QemuLink::spawn(&elf, &log_path).expect("QEMU starts");
    let pty = qemu.link_pty(Duration::from_secs(10)).expect("UART1 on a pty");
    eprintln!("QEMU up, UART1 on {} ({:.1} s into the test)", pty.display(), t0.elapsed().as_secs_f64());
    let log = Arc::new(Mutex::new(Vec::new()));
    let stop = Arc::new(AtomicBool::new(false));
    let pil = {
        let (log, stop) = (log.clone(), stop.clone());
        std::thread::spawn(move || {
            let mut plant = prep.plant.clone();
            let t = Logged { inner: transport::QemuTransport::new(qemu, Duration::from_secs(5)), log, stop };
            let mut commander = LinkCommander::connect(t, LawKind::FeedbackLinearization, &scn, LinkFaults::none())?;
            run_loop(&mut plant, &mut commander, &scn.settings, 0.0).map(|r| r.periods)
        })
    };
    // until the law drives (200 good frames after start-up)
    let deadline = Instant::now() + Duration::from_secs(30);
    while log.lock().unwrap().last().is_none_or(|a| a.mode != controller_core::supervisor::Mode::Running) {
        assert!(Instant::now() < deadline && !pil.is_finished(), "PIL never reached Running");
        std::thread::sleep(Duration::from_millis(20));
    }
    let periods_before = log.lock().unwrap().len() as u64;

    // 1. status
    let s = ok_json(&link(&pty, &["status", "--json"]));
    assert_eq!(s["mode"], "running");
    assert_eq!(s["law"], "fl");
    assert_eq!(s["built_in_design"], true);
    let periods = s["periods"].as_u64().unwrap();
    assert!(periods >= periods_before && periods <= log.lock().unwrap().len() as u64 + 1, "{periods}");
    assert_eq!(s["board_rx_crc_errors"], 0);
    assert_eq!(s["board_rx_other_errors"], 0);

    // 2. set a law; a value the controller refuses comes back with its reason; one the host refuses is not sent
    let o = link(&pty, &["set", "--law", "smc"]);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("applied: law smc"));
    let o = link(&pty, &["set", "--safe-current-a", "0.01"]);
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("refused by the controller: invalid `safe_current_a`"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let o = link(&pty, &["set", "--gain", "smc_k=-1"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("not sent: invalid `smc_k`"));

    // 3. record telemetry and check it against the PIL trace
    let csv = dir.join("telemetry.csv");
    let sum = ok_json(&link(&pty, &["record", "--seconds", "2", "--out", csv.to_str().unwrap(), "--json"]));
    let received = sum["received"].as_u64().unwrap();
    assert!(received >= 5, "{sum}");
    assert_eq!(sum["board_sent"].as_u64().unwrap(), received, "every frame the board sent arrived: {sum}");
    assert_eq!(sum["board_dropped"], 0);
    assert_eq!(sum["lost_in_transit"], 0);
    assert_eq!(sum["crc_errors"], 0);
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some(link::CSV_HEADER));
    let trace: HashMap<u32, ActuatorFrame> = log.lock().unwrap().iter().map(|a| (a.seq, *a)).collect();
    let mut last_sensor_seq = None;
    let mut rows = 0;
    for line in lines {
        let c: Vec<&str> = line.split(',').collect();
        let seq: u32 = c[1].parse().unwrap();
        let sensor_seq: u32 = c[2].parse().unwrap();
        let a = trace.get(&seq).unwrap_or_else(|| panic!("telemetry seq {seq} is not a frame the PIL loop received"));
        assert_eq!(a.sensor_seq, sensor_seq, "{line}");
        assert_eq!(c[6].parse::<f32>().unwrap(), a.current_cmd_a, "current of seq {seq}: {line}");
        assert_eq!(c[3], a.law.name(), "{line}");
        assert_eq!(c[3], "smc", "the law set before the recording: {line}");
        assert_eq!(c[4], link::mode_name(a.mode), "{line}");
        let r_um = f64::from(a.diag.rho_m2).sqrt() * 1e6;
        assert!((c[7].parse::<f64>().unwrap() - r_um).abs() <= 1e-9 * r_um.max(1.0), "{line}");
        if let Some(prev) = last_sensor_seq {
            assert_eq!(sensor_seq.wrapping_sub(prev), TELEMETRY_EVERY, "decimation: {line}");
        }
        last_sensor_seq = Some(sensor_seq);
        rows += 1;
    }
    assert_eq!(rows, received);

    // the live line shows the telemetry
    let o = link(&pty, &["watch", "--seconds", "1"]);
    assert!(o.status.success());
    let w = String::from_utf8_lossy(&o.stderr);
    assert!(w.contains("smc") && w.contains(" um  current "), "{w}");

    // 4. upload a design (the existing upload), then 5. status names it
    let o = link(&pty, &["upload", "--design", dir.to_str().unwrap()]);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains(&format!("the board runs design {fp_hex}")));
    let s = ok_json(&link(&pty, &["status", "--json"]));
    assert_eq!(s["design"], fp_hex.as_str());
    assert_eq!(s["built_in_design"], false);
    assert_eq!(s["last_config"], "Invalid");
    assert_eq!(s["refused_field"], "safe_current_a");
    assert_eq!(s["board_rx_crc_errors"], 0);
    assert_eq!(s["telemetry_dropped"], 0);

    stop.store(true, Ordering::Relaxed);
    match pil.join().expect("PIL thread") {
        Err(SilError::Transport(m)) if m == STOPPED => {}
        other => panic!("the PIL loop ended otherwise: {:?}", other.map_err(|e| e.to_string())),
    }
    let n = log.lock().unwrap().len();
    eprintln!("PIL: {n} periods; the whole test took {:.1} s", t0.elapsed().as_secs_f64());
    let _ = std::fs::remove_dir_all(&dir);
}
