//! Design upload over the link: the host sends a design blob ([`crate::design`]) in [`DesignFrame`]s, the
//! controller collects it and switches to it at `Commit`.
//!
//! Rules (each refusal is a [`UploadStatus`] in the reply):
//! - `Begin` only while the coil is at the safe current: never while the law drives (`Running`, send `Hold`
//!   first). From `Begin` to `Commit` or `Abort` the coil stays at the safe current.
//! - Chunks come in order (`index` 0, 1, ...), each with the frame's own CRC-32; the blob may not exceed the
//!   announced length nor the buffer ([`DESIGN_MAX`]).
//! - `Commit` checks that every byte arrived, the CRC-32 of the whole blob, the fingerprint inside it against the
//!   announced one, and every part of the design (layout, capacity, values). Only then does the controller switch,
//!   in one step between two periods: model, observer (reset), TS model, laws, configuration and supervisor (a new
//!   one in `Startup`, so the new law drives after `recovery_frames` good frames).
//! - Any refusal ends the upload and releases the hold: the previous design stays active and keeps controlling.

use crate::design::{Fingerprint, DESIGN_MAX};
use crate::protocol::{DesignOp, UploadStatus, DESIGN_CHUNK};

/// The upload in progress.
#[derive(Debug, Clone)]
pub struct Upload {
    buf: [u8; DESIGN_MAX],
    open: bool,
    total: usize,
    received: usize,
    next_index: u16,
    crc: u32,
    fingerprint: Fingerprint,
}

impl Default for Upload {
    fn default() -> Self {
        Upload {
            buf: [0; DESIGN_MAX],
            open: false,
            total: 0,
            received: 0,
            next_index: 0,
            crc: 0,
            fingerprint: [0; crate::protocol::FINGERPRINT_LEN],
        }
    }
}

/// What the controller must do after a design frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step {
    /// Answer with this status; nothing else changes.
    Reply(UploadStatus),
    /// Hold the safe current (`Hold`, `Begin`), then answer `Ok`.
    Hold,
    /// Release the hold (`Abort` or a refusal), then answer with the status.
    Release(UploadStatus),
    /// The blob is complete and its CRC matches: check and switch to it (see [`Upload::blob`]).
    Commit,
}

impl Upload {
    /// True between `Begin` and the end of the upload.
    pub fn is_open(&self) -> bool {
        self.open
    }

    /// The chunk index expected next (0 when no upload is open).
    pub fn next_index(&self) -> u16 {
        if self.open {
            self.next_index
        } else {
            0
        }
    }

    /// The complete blob and its announced fingerprint (after [`Step::Commit`]).
    pub fn blob(&self) -> (&[u8], Fingerprint) {
        (self.buf.get(..self.total).unwrap_or_default(), self.fingerprint)
    }

    /// Ends the upload (after a commit, switched or refused).
    pub fn close(&mut self) {
        self.open = false;
    }

    /// A refusal ends any upload and any hold (a `Hold` then a refused `Begin` must not keep the coil held).
    fn refuse(&mut self, why: UploadStatus) -> Step {
        self.open = false;
        Step::Release(why)
    }

    /// Advances the upload by one design operation; `law_driving` is true while the law drives the coil.
    #[inline(never)]
    pub fn on_op(&mut self, op: &DesignOp, law_driving: bool) -> Step {
        match *op {
            DesignOp::Query => Step::Reply(UploadStatus::Ok),
            DesignOp::Hold => Step::Hold,
            DesignOp::Abort => {
                self.open = false;
                Step::Release(UploadStatus::Ok)
            }
            DesignOp::Begin { total_len, crc, fingerprint } => {
                if law_driving {
                    return self.refuse(UploadStatus::Running);
                }
                let total = usize::try_from(total_len).unwrap_or(usize::MAX);
                if total > DESIGN_MAX || total == 0 {
                    return self.refuse(UploadStatus::Oversize);
                }
                self.open = true;
                self.total = total;
                self.received = 0;
                self.next_index = 0;
                self.crc = crc;
                self.fingerprint = fingerprint;
                Step::Hold
            }
            DesignOp::Chunk { index, len, data } => {
                if !self.open {
                    return self.refuse(UploadStatus::NotStarted);
                }
                if index != self.next_index {
                    return self.refuse(UploadStatus::OutOfOrder);
                }
                let len = usize::from(len);
                let end = self.received + len;
                let (Some(src), true) = (data.get(..len), end <= self.total && len <= DESIGN_CHUNK) else {
                    return self.refuse(UploadStatus::Oversize);
                };
                let Some(dst) = self.buf.get_mut(self.received..end) else {
                    return self.refuse(UploadStatus::Oversize);
                };
                for (d, s) in dst.iter_mut().zip(src) {
                    *d = *s;
                }
                self.received = end;
                self.next_index = self.next_index.wrapping_add(1);
                Step::Reply(UploadStatus::Ok)
            }
            DesignOp::Commit => {
                if !self.open {
                    return self.refuse(UploadStatus::NotStarted);
                }
                if self.received != self.total {
                    return self.refuse(UploadStatus::Missing);
                }
                if crate::blob::CRC32.checksum(self.blob().0) != self.crc {
                    return self.refuse(UploadStatus::Crc);
                }
                Step::Commit
            }
        }
    }
}

/// The design frames that upload `blob` (fingerprint `fingerprint`): `Hold`, `Begin`, the chunks, `Commit`.
/// `seq0` numbers the first frame.
pub fn frames(
    blob: &[u8],
    fingerprint: Fingerprint,
    seq0: u32,
) -> impl Iterator<Item = crate::protocol::DesignFrame> + '_ {
    use crate::protocol::DesignFrame;
    let total_len = u32::try_from(blob.len()).unwrap_or(u32::MAX);
    let crc = crate::blob::CRC32.checksum(blob);
    let head = [DesignOp::Hold, DesignOp::Begin { total_len, crc, fingerprint }];
    let chunks = blob.chunks(DESIGN_CHUNK).enumerate().map(|(i, c)| {
        let mut data = [0u8; DESIGN_CHUNK];
        data.get_mut(..c.len()).unwrap_or_default().copy_from_slice(c);
        DesignOp::Chunk { index: i as u16, len: c.len() as u8, data }
    });
    head.into_iter()
        .chain(chunks)
        .chain(core::iter::once(DesignOp::Commit))
        .enumerate()
        .map(move |(i, op)| DesignFrame { seq: seq0.wrapping_add(i as u32), op })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generated::rotor_default::DEFAULT_MODEL;
    use crate::law::LawKind;
    use crate::protocol::{DesignFrame, DesignReply, SensorFrame};
    use crate::supervisor::{Mode, SupervisorConfig};
    use crate::{Controller, ControllerConfig, MaxController};
    use std::vec;
    use std::vec::Vec;

    const NEW_FP: Fingerprint = [0xab; crate::protocol::FINGERPRINT_LEN];

    /// Synthetic frames hold the probes still and the current does not follow: stuck-probe and actuator checks off.
    fn config(law: LawKind) -> ControllerConfig {
        let d = ControllerConfig::default();
        // the frames below are a fixed reading, no trajectory of the model: the checks that judge motion are off
        let supervisor = SupervisorConfig {
            probe_stuck_frames: 0,
            current_window_periods: 0,
            cross_check_ratio_max: 0.0,
            ..d.supervisor
        };
        ControllerConfig { law, supervisor, ..d }
    }

    fn frame(seq: u32) -> SensorFrame {
        SensorFrame {
            seq,
            time_us: 100 * seq as u64 + 1,
            probes_m: [5e-5, -2e-5, 1e-5, 3e-5],
            coil_current_a: 1.0,
            speed_rad_s: 104.7,
            keyphasor_phase_rad: 0.0,
        }
    }

    /// The built-in design as a design blob with fingerprint `fp` and start law `law`; `model` replaces its model blob.
    fn blob_with(fp: Fingerprint, law: LawKind, model: Option<Vec<u8>>) -> Vec<u8> {
        let model = model.unwrap_or_else(|| crate::generated::BUILTIN_MODEL_BLOB.to_vec());
        crate::design::tests::blob_of(fp, config(law), &model)
    }

    struct Rig {
        ctl: MaxController,
        seq: u32,
    }

    impl Rig {
        fn running() -> Rig {
            let mut r = Rig { ctl: Controller::builtin(config(LawKind::OnOff)).unwrap(), seq: 0 };
            r.run_until_running();
            r
        }

        fn run_until_running(&mut self) -> u32 {
            let start = self.seq;
            while self.ctl.mode() != Mode::Running {
                self.ctl.step(&frame(self.seq));
                self.seq += 1;
                assert!(self.seq - start < 10_000, "never back to Running");
            }
            self.seq - start
        }

        fn send(&mut self, ops: impl IntoIterator<Item = DesignOp>) -> DesignReply {
            let mut last = None;
            for (i, op) in ops.into_iter().enumerate() {
                let r = self.ctl.on_design(&DesignFrame { seq: i as u32, op });
                // a sensor frame between design frames: the loop keeps running during an upload
                self.ctl.step(&frame(self.seq));
                self.seq += 1;
                last = Some(r);
            }
            last.unwrap()
        }
    }

    fn ops(blob: &[u8], fp: Fingerprint) -> Vec<DesignOp> {
        frames(blob, fp, 0).map(|f| f.op).collect()
    }

    #[test]
    fn a_good_upload_switches_atomically_and_the_new_law_drives() {
        let mut r = Rig::running();
        let old = r.ctl.fingerprint();
        assert_eq!(old, crate::generated::design_default::FINGERPRINT);
        let blob = blob_with(NEW_FP, LawKind::Passive, None);
        let all = ops(&blob, NEW_FP);
        let (last, body) = all.split_last().unwrap();
        let mid = r.send(body.iter().copied());
        assert_eq!(mid.status, UploadStatus::Ok);
        assert_eq!(mid.active, old, "the old design is in force until the commit");
        assert_ne!(r.ctl.mode(), Mode::Running, "held at the safe current during the upload");
        let reply = r.send([*last]);
        assert_eq!(reply.status, UploadStatus::Ok);
        assert_eq!(reply.active, NEW_FP);
        assert_eq!(r.ctl.fingerprint(), NEW_FP);
        assert_eq!(r.ctl.config().law, LawKind::Passive);
        assert!(r.ctl.probe_chain().is_some());
        let frames_to_run = r.run_until_running();
        assert!(frames_to_run + 1 >= r.ctl.config().supervisor.recovery_frames, "{frames_to_run}");
        // Query reports it
        assert_eq!(r.send([DesignOp::Query]).active, NEW_FP);
    }

    /// Every refusal names its reason, ends the upload, keeps the previous design and lets the law drive again.
    #[test]
    fn refused_uploads_keep_the_previous_design_and_control() {
        let good = blob_with(NEW_FP, LawKind::Passive, None);
        let crc = crate::blob::CRC32.checksum(&good);
        let total_len = good.len() as u32;
        let begin = DesignOp::Begin { total_len, crc, fingerprint: NEW_FP };
        let body = ops(&good, NEW_FP);
        let chunks: Vec<DesignOp> = body[2..body.len() - 1].to_vec();
        let mut nan_model = DEFAULT_MODEL.clone();
        nan_model.a_d[0][0] = f32::NAN;
        let mut m = vec![0u8; 4096];
        let n = nan_model.to_blob(&mut m).unwrap();
        m.truncate(n);
        let invalid = blob_with(NEW_FP, LawKind::Passive, Some(m));
        let other_fp = blob_with([0x11; 16], LawKind::Passive, None);

        let mut cases: Vec<(&str, Vec<DesignOp>, UploadStatus)> = vec![
            ("begin while running", vec![begin], UploadStatus::Running),
            ("chunk without begin", vec![chunks[0]], UploadStatus::NotStarted),
            ("commit without begin", vec![DesignOp::Commit], UploadStatus::NotStarted),
            (
                "oversize",
                vec![DesignOp::Hold, DesignOp::Begin { total_len: DESIGN_MAX as u32 + 1, crc, fingerprint: NEW_FP }],
                UploadStatus::Oversize,
            ),
            ("chunk out of order", vec![DesignOp::Hold, begin, chunks[1]], UploadStatus::OutOfOrder),
            ("chunk repeated", vec![DesignOp::Hold, begin, chunks[0], chunks[0]], UploadStatus::OutOfOrder),
        ];
        let mut missing = vec![DesignOp::Hold, begin];
        missing.extend_from_slice(&chunks[..chunks.len() - 1]);
        missing.push(DesignOp::Commit);
        cases.push(("chunk missing", missing, UploadStatus::Missing));
        let mut past = vec![
            DesignOp::Hold,
            DesignOp::Begin { total_len: (DESIGN_CHUNK + DESIGN_CHUNK / 2) as u32, crc, fingerprint: NEW_FP },
        ];
        past.extend_from_slice(&chunks[..2]);
        cases.push(("chunk past the announced length", past, UploadStatus::Oversize));
        let mut bad_crc = vec![DesignOp::Hold, DesignOp::Begin { total_len, crc: crc ^ 1, fingerprint: NEW_FP }];
        bad_crc.extend_from_slice(&chunks);
        bad_crc.push(DesignOp::Commit);
        cases.push(("whole-blob CRC", bad_crc, UploadStatus::Crc));
        let mut fp = ops(&other_fp, NEW_FP);
        fp.remove(0);
        fp.insert(0, DesignOp::Hold);
        cases.push(("wrong fingerprint", fp, UploadStatus::Fingerprint));
        cases.push(("invalid model", ops(&invalid, NEW_FP), UploadStatus::Invalid));

        for (name, seq, want) in cases {
            let mut r = Rig::running();
            let old = r.ctl.fingerprint();
            let reply = r.send(seq);
            assert_eq!(reply.status, want, "{name}");
            assert_eq!(reply.active, old, "{name}: previous design kept");
            assert_eq!(r.ctl.config().law, LawKind::OnOff, "{name}");
            r.run_until_running();
            assert_eq!(r.ctl.fingerprint(), old, "{name}");
            // an upload after a refusal starts clean
            let again = r.send(ops(&good, NEW_FP));
            assert_eq!(again.status, UploadStatus::Ok, "{name}: a fresh upload after the refusal");
        }
    }

    #[test]
    fn a_design_larger_than_the_build_is_refused_as_capacity() {
        // a controller sized for 6 states (the test rotor) offered the 10-state default design
        let j = crate::testkit::Jeffcott::default();
        let model = crate::model::ReducedModel::from_data(&j.model_data()).unwrap();
        let ts = crate::fuzzy::TsModel::from_data(&crate::testkit::tangent_fit()).unwrap();
        let mut ctl = Controller::<{ crate::testkit::N }, 5>::new(model, ts, config(LawKind::OnOff)).unwrap();
        let blob = blob_with(NEW_FP, LawKind::Passive, None);
        let mut last = None;
        for f in frames(&blob, NEW_FP, 0) {
            last = Some(ctl.on_design(&f));
        }
        let r = last.unwrap();
        assert_eq!(r.status, UploadStatus::Capacity);
        assert_eq!(r.active, [0; 16]);
    }
}
