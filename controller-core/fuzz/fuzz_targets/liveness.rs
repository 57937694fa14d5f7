//! Liveness of the whole controller on the generated default model: the fuzzer's bytes are a script of periods
//! (live frames, restarts and wraps of the sender's counters, replays, CRC-valid frames with hostile counters and
//! values, ticks, garbage), read by the same oracle as the property test (`controller_core::liveness`).
//!
//! Invariants: never panics; every command finite and in `[0, I_max]`; more than `watchdog_periods` periods
//! without an accepted frame always end in the safe current (no frozen command); afterwards
//! `recovery_frames + resync_frames + MARGIN` live frames bring `Running` back.
#![no_main]

use controller_core::fuzzy::TsModel;
use controller_core::generated::rotor_default::{DEFAULT_MODEL, STATES};
use controller_core::generated::ts_default::{DEFAULT_TS, RULES};
use controller_core::law::LawKind;
use controller_core::model::ReducedModel;
use controller_core::{liveness, Controller};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&law, script)) = data.split_first() else { return };
    let model = ReducedModel::<STATES>::from_data(&DEFAULT_MODEL).expect("default model");
    let ts = TsModel::<RULES>::from_data(&DEFAULT_TS).expect("default TS model");
    let cfg = liveness::oracle_config(LawKind::ALL[usize::from(law) % LawKind::ALL.len()]);
    let mut ctl = Controller::new(model, ts, cfg).expect("default configuration");
    if let Err(v) = liveness::check(&mut ctl, script) {
        panic!("liveness violated: {v:?}");
    }
});
