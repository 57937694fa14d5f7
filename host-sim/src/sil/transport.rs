//! The link between host-sim and the controller, as bytes.
//!
//! The loop only ever hands encoded frames (postcard + CRC-32 + COBS, delimiter included) to a [`Transport`] and
//! takes encoded replies back, so the same loop drives the controller in process ([`super::link::InProcess`]), the
//! firmware in QEMU or a board over a serial port (processor-in-the-loop): a PIL transport writes the request bytes
//! to the UART and collects reply bytes up to the frame delimiter or its timeout. Nothing in the loop changes.
//!
//! [`LinkFaults`] corrupts chosen frames on their way through the link, so the tests (and users) can check that a
//! damaged frame is refused by the receiving end and counted rather than acted upon.

use std::collections::BTreeSet;

use super::SilError;

/// A lockstep byte link to a controller: one request, at most one reply per control period.
pub trait Transport {
    /// Deliver `request` (one or more complete encoded frames) and append whatever the controller answered within
    /// the period to `reply` (possibly nothing: a silent controller is the caller's business, not an error).
    /// An `Err` means the link itself failed (port closed, emulator gone), which ends the run.
    fn exchange(&mut self, request: &[u8], reply: &mut Vec<u8>) -> Result<(), SilError>;

    /// A short name for reports ("in-process", "qemu", "/dev/ttyACM0", ...).
    fn name(&self) -> &str;
}

/// Frames to damage in flight, by 0-based index among the sensor frames sent (requests) and among the replies.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct LinkFaults {
    pub corrupt_requests: BTreeSet<u64>,
    pub corrupt_replies: BTreeSet<u64>,
}

impl LinkFaults {
    pub fn none() -> Self {
        Self::default()
    }

    /// Flip one bit in the payload of an encoded frame (never the trailing 0x00 delimiter, so framing survives and
    /// the damage must be caught by COBS or the CRC).
    pub fn corrupt(frame: &mut [u8], salt: u64) {
        let payload = match frame.iter().rposition(|&b| b != 0) {
            Some(last) => last + 1,
            None => return,
        };
        let i = (salt as usize).wrapping_mul(7919) % payload;
        let bit = (salt % 8) as u8;
        frame[i] ^= 1 << bit;
        if frame[i] == 0 {
            // A zero inside a COBS frame would split it; pick the next bit instead so the frame stays one frame.
            frame[i] ^= (1 << bit) | (1 << ((bit + 1) % 8));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corruption_changes_exactly_the_payload_and_keeps_the_delimiter() {
        for salt in 0..200u64 {
            let orig: Vec<u8> = (1..=40u8).chain([0u8]).collect();
            let mut f = orig.clone();
            LinkFaults::corrupt(&mut f, salt);
            assert_eq!(*f.last().unwrap(), 0);
            let changed = f.iter().zip(&orig).filter(|(a, b)| a != b).count();
            assert_eq!(changed, 1, "salt {salt}");
            assert!(f[..f.len() - 1].iter().all(|&b| b != 0));
        }
    }
}
