//! Design blob and design upload: `DecodedDesign::from_blob` on arbitrary bytes and on CRC-repaired variants of the
//! built-in design blob, and arbitrary sequences of design frames (`Hold`, `Begin`, chunks of the built-in or of
//! fuzzed blobs, `Commit`, `Abort`, raw design frames) interleaved with sensor frames, into a running controller.
//!
//! Invariants: never panics; an accepted blob re-encodes to the same content, stably; every reply names the design in
//! force; the active design changes only on a `Commit` answered `Ok`, and then to the announced fingerprint; the
//! coil command stays finite in `[0, I_max]` and is the safe current outside `Running`.
#![no_main]

use controller_core::design::{self, DecodedDesign, DesignConfig, DesignParts, ProbeChain, DESIGN_MAX};
use controller_core::generated::rotor_default::DEFAULT_MODEL;
use controller_core::generated::ts_default::DEFAULT_TS;
use controller_core::protocol::{DesignFrame, DesignOp, SensorFrame, UploadStatus, DESIGN_CHUNK};
use controller_core::supervisor::Mode;
use controller_core::{ControllerConfig, MaxController, MAX_RULES, MAX_STATES};
use controller_core_fuzz::{encoded, framed, CRC32};
use libfuzzer_sys::fuzz_target;

fn builtin_blob(fp: [u8; 16]) -> Vec<u8> {
    let m = encoded(4096, |b| DEFAULT_MODEL.to_blob(b));
    let t = encoded(512, |b| DEFAULT_TS.to_blob(b));
    let probes = ProbeChain { probe_sensitivity_v_per_m: 7870.0, current_sense_v_per_a: 4.0 };
    let parts = DesignParts {
        fingerprint: fp,
        config: DesignConfig { controller: ControllerConfig::default(), probes },
        model_blob: &m,
        ts_blob: &t,
    };
    encoded(DESIGN_MAX, |b| design::encode(&parts, b))
}

/// `blob` with the bytes from `at` on overwritten by `body` and the outer CRC made valid again.
fn repaired(blob: &[u8], at: usize, body: &[u8]) -> Vec<u8> {
    let mut out = blob.to_vec();
    let end = out.len() - 4;
    for (d, s) in out[at.min(end)..end].iter_mut().zip(body) {
        *d = *s;
    }
    let crc = CRC32.checksum(&out[..end]).to_le_bytes();
    out[end..].copy_from_slice(&crc);
    out
}

fn check_blob(bytes: &[u8]) {
    let Ok(d) = DecodedDesign::<MAX_STATES, MAX_RULES>::from_blob(bytes) else { return };
    let parts = design::decode(bytes).expect("accepted, so it decodes");
    // postcard accepts non-canonical varints, so the bytes need not come back; the canonical re-encoding must decode
    // and re-encode to itself (compared as bytes: a NaN in the configuration is unequal to itself)
    let again = encoded(DESIGN_MAX, |b| design::encode(&parts, b));
    let back = design::decode(&again).expect("a re-encoded design decodes");
    assert_eq!(encoded(DESIGN_MAX, |b| design::encode(&back, b)), again, "re-encoding is not stable");
    assert!(d.model.states() <= MAX_STATES && d.ts.rules() <= MAX_RULES);
}

fn frame(seq: u32) -> SensorFrame {
    SensorFrame {
        seq,
        time_us: 100 * u64::from(seq) + 1,
        probes_m: [5e-5, -2e-5, 1e-5, 3e-5],
        coil_current_a: 1.0,
        speed_rad_s: 104.7,
        keyphasor_phase_rad: 0.0,
    }
}

fuzz_target!(|data: &[u8]| {
    let good = builtin_blob([0xab; 16]);
    check_blob(data);
    let at = usize::from(data.first().copied().unwrap_or(0)) * 11 % good.len();
    let variant = repaired(&good, at, data.get(1..).unwrap_or_default());
    check_blob(&variant);

    let mut cfg = ControllerConfig::default();
    cfg.supervisor.probe_stuck_frames = 0;
    cfg.supervisor.current_window_periods = 0;
    let mut c = MaxController::builtin(cfg).expect("built-in design");
    let mut seq = 0u32;
    let mut announced = None;
    // a raw design frame may announce any fingerprint: after one, only the reply's consistency is checked
    let mut raw_seen = false;
    let blobs = [good.as_slice(), variant.as_slice(), data];
    let mut chunk_of = (0usize, 0usize);
    for (i, &b) in data.iter().take(512).enumerate() {
        let before = c.fingerprint();
        let blob = blobs[usize::from(b >> 6) % 3];
        let op = match b & 7 {
            0 => DesignOp::Hold,
            1 => {
                let fp = if b & 8 == 0 { [0xab; 16] } else { [b; 16] };
                announced = Some(fp);
                chunk_of = (usize::from(b >> 6) % 3, 0);
                DesignOp::Begin { total_len: blob.len() as u32, crc: CRC32.checksum(blob), fingerprint: fp }
            }
            2 | 3 => {
                let src = blobs[chunk_of.0];
                let k = if b & 8 == 0 { chunk_of.1 } else { usize::from(b >> 4) };
                chunk_of.1 += 1;
                let start = (k * DESIGN_CHUNK).min(src.len());
                let part = &src[start..(start + DESIGN_CHUNK).min(src.len())];
                let mut d = [0u8; DESIGN_CHUNK];
                d[..part.len()].copy_from_slice(part);
                DesignOp::Chunk { index: k as u16, len: part.len() as u8, data: d }
            }
            4 => DesignOp::Commit,
            5 => DesignOp::Abort,
            6 => DesignOp::Query,
            _ => {
                // a CRC-valid design frame with a fuzzed payload
                raw_seen = true;
                let bytes = framed(controller_core::protocol::PROTOCOL_VERSION, 4, data.get(i..).unwrap_or_default());
                if let Ok(controller_core::Reply::Design(r)) = c.handle_bytes(&bytes) {
                    assert_eq!(r.active, c.fingerprint());
                }
                continue;
            }
        };
        let r = c.on_design(&DesignFrame { seq: i as u32, op });
        assert_eq!(r.active, c.fingerprint(), "reply names another design");
        if c.fingerprint() != before {
            assert!(op == DesignOp::Commit && r.status == UploadStatus::Ok, "design changed on {op:?}");
            if !raw_seen {
                assert_eq!(Some(c.fingerprint()), announced, "switched to an unannounced design");
            }
        }
        for _ in 0..(b & 3) {
            let a = c.step(&frame(seq));
            seq += 1;
            let i_max = c.config().map.i_max_a;
            assert!(a.current_cmd_a.is_finite() && (0.0..=i_max).contains(&a.current_cmd_a));
            if a.mode != Mode::Running {
                assert_eq!(a.current_cmd_a, c.config().supervisor.safe_current_a.clamp(0.0, i_max));
            }
        }
    }
});
