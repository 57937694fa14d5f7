//! The PIL side of host-sim's SIL loop: a [`Transport`] over the firmware in QEMU, and one closed-loop run of a
//! core law through it from a prepared (settled) scenario.
//!
//! Shared by `cargo xtask pil` and `tests/tests/pil_vs_sil.rs`. The firmware's per-step cost record is consumed by [`QemuLink::exchange`], so the loop
//! only ever sees the reply frames; the instruction counts are collected here.

use std::time::Duration;

use crate::qemu::{QemuLink, StepCost};
use controller_core::design::Fingerprint;
use controller_core::law::LawKind;
use host_sim::sil::cases::{Prepared, Scenario};
use host_sim::sil::link::{design_blob, upload_design, LinkCommander};
use host_sim::sil::run::{run_loop, LoopRun};
use host_sim::sil::transport::{LinkFaults, Transport};
use host_sim::sil::SilError;
use rotor::spec::RotorSpec;

/// The firmware in QEMU behind host-sim's byte transport.
pub struct QemuTransport {
    link: QemuLink,
    timeout: Duration,
    /// Instructions of each step the firmware reported, in order.
    pub instructions: Vec<u32>,
}

impl QemuTransport {
    pub fn new(link: QemuLink, timeout: Duration) -> Self {
        QemuTransport { link, timeout, instructions: Vec::new() }
    }
}

impl Transport for QemuTransport {
    fn exchange(&mut self, request: &[u8], reply: &mut Vec<u8>) -> Result<(), SilError> {
        let n = self
            .link
            .exchange(request, reply, self.timeout)
            .map_err(|e| SilError::Transport(format!("qemu: {e} (defmt log: {})", self.link.defmt_log().display())))?;
        self.instructions.push(n);
        Ok(())
    }

    fn name(&self) -> &str {
        "qemu"
    }
}

/// Run `law` closed loop for the scenario's duration from the settled plant of `prep`, with the controller in the
/// firmware behind `link` (a freshly started emulator, so the controller starts from reset as in SIL), after
/// uploading the scenario's design when it is not the firmware's built-in one. Returns the run, the instructions
/// per control step (the design and config exchanges excluded) and the design the firmware reported.
pub fn run_pil(
    scn: &Scenario,
    prep: &Prepared,
    law: LawKind,
    link: QemuLink,
    timeout: Duration,
) -> Result<PilRun, SilError> {
    run_pil_from(scn, prep, law, link, timeout, (0, 0), None)
}

/// As [`run_pil`], with the sender's counters started at `(seq, time_us)` (e.g. just below their wrap points), and
/// with `design` (a design blob and its fingerprint), when given, uploaded instead of the scenario's own design: a
/// larger design of the same rig, whose step cost is measured (`cargo xtask pil --modes`).
pub fn run_pil_from(
    scn: &Scenario,
    prep: &Prepared,
    law: LawKind,
    link: QemuLink,
    timeout: Duration,
    counters: (u32, u64),
    design: Option<(&[u8], Fingerprint)>,
) -> Result<PilRun, SilError> {
    let mut plant = prep.plant.clone();
    let mut transport = QemuTransport::new(link, timeout);
    let active = match design {
        None => ensure_design(&mut transport, scn)?,
        Some((blob, fp)) => upload_checked(&mut transport, blob, fp)?,
    };
    let mut commander = LinkCommander::connect(transport, law, scn, LinkFaults::none())?;
    (commander.seq_offset, commander.time_offset_us) = counters;
    commander.transport.instructions.clear();
    let run = run_loop(&mut plant, &mut commander, &scn.settings, 0.0)?;
    Ok(PilRun { run, cost: StepCost::of(&commander.transport.instructions), design: active })
}

/// One PIL run: the loop, the firmware's step cost, and the design it ran.
pub struct PilRun {
    pub run: LoopRun,
    pub cost: StepCost,
    pub design: ActiveDesign,
}

/// The design the firmware ran: its fingerprint as the firmware reported it, and whether it was uploaded.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct ActiveDesign {
    pub fingerprint: String,
    pub uploaded: bool,
}

/// Makes the firmware run the scenario's design: the built-in design is already there; any other is uploaded
/// (the same blob the SIL controller runs). Returns the fingerprint the firmware reports and whether it uploaded.
pub fn ensure_design(transport: &mut QemuTransport, scn: &Scenario) -> Result<ActiveDesign, SilError> {
    let (blob, fp) = design_blob(scn)?;
    if scn.design.summary.built_in {
        return Ok(ActiveDesign { fingerprint: hex(&fp), uploaded: false });
    }
    upload_checked(transport, &blob, fp)
}

/// Uploads `blob` and checks that the firmware then runs design `fp`.
fn upload_checked(transport: &mut QemuTransport, blob: &[u8], fp: Fingerprint) -> Result<ActiveDesign, SilError> {
    let active = upload_design(transport, blob, fp)?;
    if active != fp {
        return Err(SilError::Transport(format!(
            "after the upload the firmware runs design {}, not {}",
            hex(&active),
            hex(&fp)
        )));
    }
    transport.instructions.clear();
    Ok(ActiveDesign { fingerprint: hex(&active), uploaded: true })
}

fn hex(fp: &[u8]) -> String {
    fp.iter().map(|b| format!("{b:02x}")).collect()
}

/// The scenario of `host-sim compare` with its defaults (the rig's own sensors, actuator, period and gains, 4 modes
/// in the full-state rows) on `spec` at `rpm`.
pub fn compare_scenario(
    spec: RotorSpec,
    rpm: f64,
    duration_s: f64,
    seed: u64,
    settle_s: f64,
) -> Result<Scenario, SilError> {
    Scenario::constant_speed(spec, rpm, duration_s, seed, settle_s)
}
