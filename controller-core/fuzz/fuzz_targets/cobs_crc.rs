//! The COBS + CRC-32 framing layer and the byte-stream receiver.
//!
//! Invariants: the receiver never panics on any byte stream and every frame it accepts re-encodes stably; after any
//! garbage, a terminator followed by a valid frame always yields exactly that frame (resynchronisation); a valid
//! frame with one bit flipped, or cut short, is never accepted.
#![no_main]

use controller_core::protocol::{self, Frame, FrameReceiver, SensorFrame, FRAME_MAX, SENSOR_FRAME_MAX};
use controller_core_fuzz::{encoded, floats};
use libfuzzer_sys::fuzz_target;

fn reencode(frame: &Frame) -> Vec<u8> {
    match frame {
        Frame::Sensor(f) => encoded(FRAME_MAX, |b| protocol::encode_sensor(f, b)),
        Frame::Actuator(f) => encoded(FRAME_MAX, |b| protocol::encode_actuator(f, b)),
        Frame::Config(f) => encoded(FRAME_MAX, |b| protocol::encode_config(f, b)),
        Frame::Design(f) => encoded(FRAME_MAX, |b| protocol::encode_design(f, b)),
        Frame::DesignReply(f) => encoded(FRAME_MAX, |b| protocol::encode_design_reply(f, b)),
        Frame::Status(f) => encoded(FRAME_MAX, |b| protocol::encode_status_query(f, b)),
        Frame::StatusReply(f) => encoded(FRAME_MAX, |b| protocol::encode_status_reply(f, b)),
    }
}

fuzz_target!(|data: &[u8]| {
    // 1. arbitrary stream
    let mut rx = FrameReceiver::new();
    for &b in data {
        if let Some(Ok(frame)) = rx.push(b) {
            let once = reencode(&frame);
            let back = protocol::decode_any(&once).expect("a re-encoded frame decodes");
            assert_eq!(once, reencode(&back), "re-encoding is not stable");
        }
    }

    // 2. resynchronisation: whatever came before, terminator + valid frame gives that frame
    let v = floats(data, 7);
    let word = |i: usize| u32::from_le_bytes([0, 1, 2, 3].map(|k| data.get(i + k).copied().unwrap_or(0)));
    let sensor = SensorFrame {
        seq: word(0),
        time_us: u64::from(word(4)) << 8 | u64::from(word(8)),
        probes_m: [v[0], v[1], v[2], v[3]],
        coil_current_a: v[4],
        speed_rad_s: v[5],
        keyphasor_phase_rad: v[6],
    };
    let good = encoded(SENSOR_FRAME_MAX, |b| protocol::encode_sensor(&sensor, b));
    let mut last = None;
    for &b in std::iter::once(&0u8).chain(good.iter()) {
        last = rx.push(b);
    }
    match last {
        Some(Ok(Frame::Sensor(f))) => {
            assert_eq!(encoded(SENSOR_FRAME_MAX, |b| protocol::encode_sensor(&f, b)), good, "resync gave another frame")
        }
        other => panic!("no resynchronisation after garbage: {other:?}"),
    }

    // 3. one flipped bit anywhere before the terminator is refused
    let body = good.len() - 1;
    let pos = (word(12) as usize) % (8 * body);
    let mut flipped = good.clone();
    flipped[pos / 8] ^= 1 << (pos % 8);
    let r = protocol::decode_any(&flipped);
    assert!(r.is_err(), "bit {pos} flipped, frame still accepted: {r:?}");

    // 4. a frame cut short is refused, with or without a terminator
    let cut = (word(16) as usize) % body;
    assert!(protocol::decode_any(&good[..cut]).is_err(), "frame cut to {cut} bytes accepted");
    let mut cut_term = good[..cut].to_vec();
    cut_term.push(0);
    assert!(protocol::decode_any(&cut_term).is_err(), "frame cut to {cut} bytes + terminator accepted");
});
