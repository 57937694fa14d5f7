//! Seed corpora for the controller-core fuzz targets, from real SIL traffic.
//!
//! The campaign's sampled link traffic (good frames, and the duplicated, reordered, corrupted and truncated ones of
//! the fault classes, sensor frames and replies as their receivers got them) is split into frames and written one
//! file per input into `DIR/<target>/`, named by a hash of the content, as libFuzzer does. The blob targets get the
//! exported default model and TS blobs; the whole-controller target gets the traffic wrapped in its input format
//! (law byte, then "raw bytes" operations of at most 255 bytes).

use std::path::Path;

use controller_core::fuzzy::TsModelData;
use controller_core::generated::rotor_default::DEFAULT_MODEL;
use controller_core::generated::ts_default::DEFAULT_TS;
use controller_core::model::ReducedModelData;
use controller_core::protocol::{decode_any, Frame};

use super::Campaign;

/// 64-bit FNV-1a, as a stable file name for a corpus entry.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3))
}

/// The corpus entries of every target, `(target, input)`.
pub fn seed_inputs(c: &Campaign) -> Vec<(&'static str, Vec<u8>)> {
    let mut out = Vec::new();
    for (i, (req, rep)) in c.traffic.iter().enumerate() {
        // a frame goes to the target of its kind; a damaged one to the decoder of whoever received it: a request to
        // the controller's sensor-frame decoder, a reply to the driver's actuator-frame decoder
        let requests = req.split_inclusive(|&b| b == 0).map(|f| (f, "sensor_frame"));
        let replies = rep.split_inclusive(|&b| b == 0).map(|f| (f, "actuator_frame"));
        for (f, damaged_to) in requests.chain(replies) {
            let target = match decode_any(f) {
                Ok(Frame::Actuator(_)) => "actuator_frame",
                Ok(Frame::Config(_)) => "config_frame",
                Ok(Frame::Sensor(_)) => "sensor_frame",
                Ok(Frame::Design(_)) | Ok(Frame::DesignReply(_)) => "design",
                // no target of their own: the framing target sees them
                Ok(Frame::Status(_)) | Ok(Frame::StatusReply(_)) => "cobs_crc",
                Err(_) => damaged_to,
            };
            out.push((target, f.to_vec()));
        }
        let mut stream = req.clone();
        stream.extend_from_slice(rep);
        out.push(("cobs_crc", stream));
        // whole controller: law byte (the laws in turn), then raw-byte operations (opcode 2, length, bytes)
        let mut input = vec![(i % 5) as u8];
        for chunk in req.chunks(255) {
            input.extend_from_slice(&[2, chunk.len() as u8]);
            input.extend_from_slice(chunk);
        }
        out.push(("controller", input));
    }
    let mut model = vec![0u8; ReducedModelData::<{ controller_core::generated::rotor_default::STATES }>::blob_len()];
    if let Ok(n) = DEFAULT_MODEL.to_blob(&mut model) {
        model.truncate(n);
        out.push(("model_blob", model));
    }
    let mut ts = vec![0u8; TsModelData::<{ controller_core::generated::ts_default::RULES }>::blob_len()];
    if let Ok(n) = DEFAULT_TS.to_blob(&mut ts) {
        ts.truncate(n);
        out.push(("ts_blob", ts));
    }
    out.sort();
    out.dedup();
    out
}

/// Writes [`seed_inputs`] under `dir` (one directory per target); returns the number of files and bytes written.
pub fn write_seed_corpus(c: &Campaign, dir: &Path) -> std::io::Result<(usize, usize)> {
    let inputs = seed_inputs(c);
    let mut bytes = 0;
    for (target, input) in &inputs {
        let d = dir.join(target);
        std::fs::create_dir_all(&d)?;
        std::fs::write(d.join(format!("{:016x}", fnv1a(input))), input)?;
        bytes += input.len();
    }
    Ok((inputs.len(), bytes))
}
