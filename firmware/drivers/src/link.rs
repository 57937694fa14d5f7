//! The host link of a board (the NUCLEO's USART2, the QEMU board's UART1), board independent: config, design and
//! status frames in, their answers and decimated telemetry out. The host tool is `cargo run -p link`.
//!
//! Received bytes go through a receiver of their own (never the measurement path's), and every frame through
//! [`Controller::on_link_frame`]: a sensor frame on the link is refused and never runs a period, and a bad frame
//! changes no fault flag of the control loop. The link counts what it received (good frames, CRC failures, other
//! bad frames) and the telemetry it sent, and reports them with the board's period and overrun counters in every
//! status reply ([`LinkCounters`]), so the host can tell a wrong baud rate (CRC failures) from lost telemetry
//! (sent minus received) from a full transmit queue (dropped).

use controller_core::protocol::{encode_actuator, ActuatorFrame, FrameError, FrameReceiver, LinkCounters};
use controller_core::{Controller, Reply};

pub use controller_core::protocol::TELEMETRY_EVERY;

/// What the board counts itself (the link fills in the rest of [`LinkCounters`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BoardCounters {
    /// Control periods run.
    pub periods: u32,
    /// Periods over budget or with a missed tick (0 where the board has no control timer).
    pub overruns: u32,
    /// Frames dropped because the transmit queue was full.
    pub tx_dropped: u32,
}

/// The link's state: its own frame receiver, the answer waiting to be sent, its counters.
#[derive(Debug, Clone, Default)]
pub struct Link {
    rx: FrameReceiver,
    pending: Option<Reply>,
    counters: LinkCounters,
}

impl Link {
    pub const fn new() -> Self {
        Link {
            rx: FrameReceiver::new(),
            pending: None,
            counters: LinkCounters {
                periods: 0,
                overruns: 0,
                rx_frames: 0,
                rx_crc_errors: 0,
                rx_other_errors: 0,
                telemetry_sent: 0,
                telemetry_dropped: 0,
            },
        }
    }

    /// Bytes received on the link, in order (partial frames are kept for the next call). The answer to the last
    /// complete frame waits in [`Self::take_reply`] / [`Self::outgoing`].
    pub fn receive<const N: usize, const R: usize>(&mut self, ctl: &mut Controller<N, R>, bytes: &[u8]) {
        for &b in bytes {
            let Some(decoded) = self.rx.push_to_controller(b) else { continue };
            match ctl.on_link_frame(decoded) {
                Ok(reply) => {
                    self.counters.rx_frames = self.counters.rx_frames.wrapping_add(1);
                    self.pending = Some(reply);
                }
                Err(FrameError::Crc) => self.counters.rx_crc_errors = self.counters.rx_crc_errors.wrapping_add(1),
                Err(_) => self.counters.rx_other_errors = self.counters.rx_other_errors.wrapping_add(1),
            }
        }
    }

    /// True when an answer waits.
    pub fn has_reply(&self) -> bool {
        self.pending.is_some()
    }

    /// Encodes the waiting answer into `tx` (at least [`controller_core::protocol::FRAME_MAX`] bytes), a status reply with the counters as
    /// of now; returns its length (0: none waiting).
    pub fn take_reply(&mut self, board: BoardCounters, tx: &mut [u8]) -> usize {
        let Some(mut reply) = self.pending.take() else { return 0 };
        if let Reply::Status(s) = &mut reply {
            s.counters = self.counters(board);
        }
        controller_core::MaxController::encode_reply(&reply, tx).unwrap_or(0)
    }

    /// The frame of one period: the waiting answer (it takes the telemetry slot: an uploader waits for each
    /// answer), else every [`TELEMETRY_EVERY`]th period (`period_seq`) the period's actuator frame; returns its
    /// length (0: nothing this period).
    pub fn outgoing(&mut self, a: &ActuatorFrame, period_seq: u32, board: BoardCounters, tx: &mut [u8]) -> usize {
        if self.pending.is_some() {
            return self.take_reply(board, tx);
        }
        if !period_seq.is_multiple_of(TELEMETRY_EVERY) {
            return 0;
        }
        let n = encode_actuator(a, tx).unwrap_or(0);
        if n > 0 {
            self.counters.telemetry_sent = self.counters.telemetry_sent.wrapping_add(1);
        }
        n
    }

    /// The counters as a status reply carries them.
    pub fn counters(&self, board: BoardCounters) -> LinkCounters {
        LinkCounters {
            periods: board.periods,
            overruns: board.overruns,
            telemetry_dropped: board.tx_dropped,
            ..self.counters
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use controller_core::law::LawKind;
    use controller_core::protocol::{
        decode_actuator, decode_config, decode_status_reply, encode_config, encode_sensor, encode_status_query,
        ConfigFrame, ConfigOp, ConfigResult, SensorFrame, StatusQuery, FRAME_MAX,
    };
    use controller_core::{ControllerConfig, MaxController};

    fn encoded(f: impl Fn(&mut [u8]) -> Result<usize, FrameError>) -> ([u8; FRAME_MAX], usize) {
        let mut b = [0u8; FRAME_MAX];
        let n = f(&mut b).unwrap();
        (b, n)
    }

    /// Status, config and telemetry over the link; garbage and a sensor frame on the link are counted, refused
    /// and run no period.
    #[test]
    fn the_link_answers_status_and_config_and_counts_what_it_received() {
        let mut ctl = MaxController::builtin(ControllerConfig::default()).unwrap();
        let mut link = Link::new();
        let mut tx = [0u8; FRAME_MAX];
        let board = BoardCounters { periods: 1234, overruns: 5, tx_dropped: 2 };
        let (q, n) = encoded(|b| encode_status_query(&StatusQuery { seq: 9 }, b));
        link.receive(&mut ctl, &q[..n]);
        let m = link.take_reply(board, &mut tx);
        let s = decode_status_reply(&tx[..m]).unwrap();
        assert_eq!(s.ack_seq, 9);
        assert_eq!(s.design, controller_core::generated::design_default::FINGERPRINT);
        assert_eq!((s.counters.periods, s.counters.overruns, s.counters.telemetry_dropped), (1234, 5, 2));
        assert_eq!(s.counters.rx_frames, 1);
        // a flipped bit: a CRC failure; a short garbage string: another error; a sensor frame: refused
        let mut bad = q;
        bad[2] ^= 0x10;
        link.receive(&mut ctl, &bad[..n]);
        link.receive(&mut ctl, &[0x42, 0x43, 0]);
        let (f, k) = encoded(|b| encode_sensor(&SensorFrame { seq: 1, time_us: 100, ..Default::default() }, b));
        let cmd = ctl.last_command_a();
        link.receive(&mut ctl, &f[..k]);
        assert!(!link.has_reply());
        assert_eq!(ctl.last_command_a(), cmd);
        let apply = ConfigFrame {
            seq: 1,
            op: ConfigOp::Apply,
            law: LawKind::SlidingMode,
            gains: Default::default(),
            safe_current_a: 1.0,
            auth: Default::default(),
        };
        let (c, k) = encoded(|b| encode_config(&apply, b));
        link.receive(&mut ctl, &c[..k]);
        let m = link.take_reply(board, &mut tx);
        assert_eq!(decode_config(&tx[..m]).unwrap().law, LawKind::SlidingMode);
        link.receive(&mut ctl, &q[..n]);
        // the answer takes the period's slot, then telemetry every TELEMETRY_EVERY periods
        let a = ctl.tick();
        let m = link.outgoing(&a, 20, board, &mut tx);
        let s = decode_status_reply(&tx[..m]).unwrap();
        assert_eq!((s.counters.rx_crc_errors, s.counters.rx_other_errors, s.counters.rx_frames), (1, 2, 3));
        assert_eq!((s.last_config, s.law), (ConfigResult::Applied, LawKind::SlidingMode));
        assert_eq!(link.outgoing(&a, 21, board, &mut tx), 0);
        let m = link.outgoing(&a, 30, board, &mut tx);
        assert_eq!(decode_actuator(&tx[..m]).unwrap(), a);
        assert_eq!(link.counters(board).telemetry_sent, 1);
    }
}
