//! Sensor-frame decoder on arbitrary bytes, on CRC-valid frames with an arbitrary payload, and on CRC-valid frames
//! of another version or kind. See `frame_target` and `check_frame` for the invariants.
#![no_main]

use controller_core::protocol::{decode_sensor, encode_sensor, SENSOR_FRAME_MAX};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    controller_core_fuzz::frame_target(data, 1, 2, decode_sensor, encode_sensor, SENSOR_FRAME_MAX);
});
