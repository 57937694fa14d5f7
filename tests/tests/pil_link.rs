//! The firmware in QEMU answers every frame exactly as the host's `controller_core::Controller` does.
//!
//! The firmware image (`firmware/boards/qemu-an386`, release build) runs in `qemu-system-arm -machine mps2-an386
//! -icount shift=0`; this test plays the sensor side: it selects each law with a config frame, then sends a few
//! hundred sensor frames of the full FE rotor at 1180 rpm, settled and driven by the commands (plus corrupted
//! ones; the supervisor's cross-check wants readings the model can explain), and requires the firmware's
//! reply bytes to equal, byte for byte, the encoded reply of a host-side `Controller` with the same configuration
//! fed the same bytes (a bad frame is answered by `tick()` on both sides): the same sequence numbers, law, mode and
//! fault flags, the same floats, and in the end the same bytes. Field by field first, so that a failure says which
//! quantity drifted (a platform difference in float rounding would show there as a tiny relative error), then the
//! bytes: the Cortex-M4F build computes exactly what the host build computes, so a PIL run is the SIL run on the
//! real instruction set. Both builds must come from the same controller-core source.
//!
//! Needs `qemu-system-arm` (Debian package qemu-system-arm; `cargo xtask test` installs it) and the
//! `thumbv7em-none-eabihf` rustup target.

use pil::qemu;

use controller_core::law::{LawGains, LawKind};
use controller_core::protocol::{decode_actuator, encode_config, encode_sensor, ConfigFrame, ConfigOp, FRAME_MAX};
use controller_core::supervisor::SupervisorConfig;
use controller_core::{ControllerConfig, MaxController, Reply};
use std::path::Path;
use std::time::Duration;

/// The firmware's controller: the core at its capacity, on the built-in design.
type Ctl = MaxController;

fn host_controller() -> Ctl {
    Ctl::builtin(ControllerConfig::default()).expect("built-in design")
}

/// What the firmware does with one received frame (see firmware/boards/qemu-an386/src/main.rs).
fn host_reply(ctl: &mut Ctl, frame: &[u8]) -> Vec<u8> {
    let reply = match ctl.handle_bytes(frame) {
        Ok(r) => r,
        Err(_) => Reply::Actuator(ctl.tick()),
    };
    let mut out = [0u8; FRAME_MAX];
    let n = Ctl::encode_reply(&reply, &mut out).expect("reply fits");
    out[..n].to_vec()
}

#[test]
fn firmware_in_qemu_answers_like_the_host_controller() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("repo root").to_path_buf();
    assert!(
        std::process::Command::new("qemu-system-arm").arg("--version").output().is_ok(),
        "qemu-system-arm is missing: `apt-get install qemu-system-arm` (cargo xtask test does this)"
    );
    // MRSFD_PIL_OPT_LEVEL=s|z|2|3 rebuilds the firmware at another opt-level (the step-cost study of the README).
    let opt = std::env::var("MRSFD_PIL_OPT_LEVEL").ok();
    let elf = qemu::build_firmware(&root, "qemu-an386", &[], opt.as_deref()).expect("firmware build");
    let log = std::env::temp_dir().join(format!("pil-link-{}.defmt", std::process::id()));
    let mut link = qemu::QemuLink::spawn(&elf, &log).expect("QEMU starts");
    let mut host = host_controller();
    let timeout = Duration::from_secs(20);

    // the built-in rig at 1180 rpm, settled open loop; the frames below drive it closed loop
    let mut rotor = pil::stimulus::SettledRotor::builtin(1180.0, 7).expect("settled rotor");
    let mut seq = 0u32;
    let mut compared = 0usize;
    let mut steps = Vec::new();
    let mut saw_running = false;
    let mut worst = 0.0f32;
    let mut identical = 0usize;
    for law in [LawKind::FeedbackLinearization, LawKind::SlidingMode, LawKind::Fuzzy] {
        let cfg = ConfigFrame {
            seq,
            op: ConfigOp::Apply,
            law,
            gains: LawGains::default(),
            safe_current_a: SupervisorConfig::default().safe_current_a,
            auth: Default::default(),
        };
        let mut buf = [0u8; FRAME_MAX];
        let n = encode_config(&cfg, &mut buf).unwrap();
        let mut reply = Vec::new();
        link.exchange(&buf[..n], &mut reply, timeout).expect("config exchange");
        assert_eq!(reply, host_reply(&mut host, &buf[..n]), "config answer for {law:?}");

        let mut current_a = 0.0f32;
        for k in 0..300u32 {
            seq = seq.wrapping_add(1);
            let frame = rotor.next_frame(seq, current_a).expect("plant step");
            let mut buf = [0u8; FRAME_MAX];
            let n = encode_sensor(&frame, &mut buf).unwrap();
            let mut bytes = buf[..n].to_vec();
            if k % 97 == 50 {
                bytes[n / 2] ^= 0x10; // a damaged frame: both sides must refuse it and tick
                if bytes[n / 2] == 0 {
                    bytes[n / 2] = 0x55;
                }
            }
            let mut reply = Vec::new();
            let instructions = link.exchange(&bytes, &mut reply, timeout).expect("sensor exchange");
            let want = host_reply(&mut host, &bytes);
            let a = decode_actuator(&reply).expect("the firmware answers with an actuator frame");
            let b = decode_actuator(&want).expect("the host answers with an actuator frame");
            assert_eq!(
                (a.seq, a.sensor_seq, a.law, a.mode, a.faults),
                (b.seq, b.sensor_seq, b.law, b.mode, b.faults),
                "{law:?}, frame {k}: discrete fields differ"
            );
            let pairs = [
                (a.current_cmd_a, b.current_cmd_a, 2.0f32),
                (a.diag.rho_m2, b.diag.rho_m2, 1e-8),
                (a.diag.s, b.diag.s, 1e-4),
                (a.diag.q, b.diag.q, f32::MIN_POSITIVE),
                (a.diag.demand_pa_s, b.diag.demand_pa_s, 0.5),
            ];
            for (i, (x, y, scale)) in pairs.into_iter().enumerate() {
                let rel = (x - y).abs() / y.abs().max(scale);
                assert!(rel <= 1e-4, "{law:?}, frame {k}, field {i}: firmware {x} vs host {y}");
                worst = worst.max(rel);
            }
            identical += (reply == want) as usize;
            saw_running |= a.mode == controller_core::supervisor::Mode::Running && a.current_cmd_a > 0.0;
            current_a = a.current_cmd_a;
            steps.push(instructions);
            compared += 1;
        }
    }
    assert_eq!(identical, compared, "replies equal field by field but not byte for byte (largest rel. {worst:.2e})");
    for (law, chunk) in ["fl", "smc", "fuzzy"].iter().zip(steps.chunks(300)) {
        let c = qemu::StepCost::of(chunk);
        eprintln!("pil_link: {law}: instructions per step mean {:.0} max {}", c.mean, c.max);
        // The step-cost goal (QEMU's instruction count is deterministic, not a timing): a change that moves the
        // period's path out of its speed-built crate, or adds to it, shows here (`cargo xtask pil --law L` for
        // the whole run's figures).
        assert!(
            c.mean <= 4000.0 && c.max <= 5500,
            "{law}: {:.0} / {} instructions per step, over the goal of mean 4000 / max 5500",
            c.mean,
            c.max
        );
    }
    let cost = qemu::StepCost::of(&steps);
    eprintln!(
        "pil_link: {compared} replies compared, {identical} byte-identical, largest relative difference {worst:.2e}; \
         instructions per step mean {:.0} max {}",
        cost.mean, cost.max
    );
    assert!(saw_running, "the laws actually drove the coil (not only the safe current)");
    assert!(cost.mean > 100.0, "the cost records carry real counts");
}
