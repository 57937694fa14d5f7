//! Reduced-model blob loader: `ReducedModel::<N>::from_blob` (any state count up to the capacity `N`) on arbitrary bytes and on blobs with a valid CRC but
//! arbitrary floats. Invariants: never panics; an accepted blob re-encodes to the identical bytes, holds only finite
//! entries, and one observer step on it either yields a finite estimate or reports divergence with the estimate
//! reset to zero.
#![no_main]

use controller_core::generated::rotor_default::STATES;
use controller_core::model::{ObserverState, ReducedModel, ReducedModelData};
use controller_core_fuzz::{encoded, floats, repaired_blob, tame};
use libfuzzer_sys::fuzz_target;

/// A finite, well-formed model of `N` states to repair fuzzed bodies against.
fn template<const N: usize>() -> Vec<u8> {
    let mut d = ReducedModelData::<N>::zeroed();
    d.period_s = 1e-4;
    d.design_speed_rad_s = 104.7;
    for i in 0..N {
        d.a_d[i][i] = 0.99;
    }
    encoded(ReducedModelData::<N>::blob_len(), |b| d.to_blob(b))
}

fn check<const N: usize>(bytes: &[u8], inputs: &[f32]) {
    let Ok(model) = ReducedModel::<N>::from_blob(bytes) else { return };
    assert!((3..=N).contains(&model.states()), "capacity {N} accepted {} states", model.states());
    if model.states() == N {
        let data = ReducedModelData::<N>::from_blob(bytes).expect("accepted by the model, so by the data loader");
        let again = encoded(ReducedModelData::<N>::blob_len(), |b| data.to_blob(b));
        assert_eq!(again, bytes, "accepted blob does not re-encode to itself");
    }
    assert!(model.a_d.iter().chain(model.l_gain.iter()).all(|v| v.is_finite()));
    let mut st = ObserverState::<N>::default();
    let y = [0, 1, 2, 3].map(|i| tame(inputs[i], 1e-3));
    let f = [tame(inputs[4], 100.0), tame(inputs[5], 100.0)];
    let speed = tame(inputs[6], 2000.0);
    for _ in 0..3 {
        match model.observer_step(&mut st, y, f, speed) {
            Ok(()) => assert!(st.x.iter().all(|v| v.is_finite()), "observer accepted a non-finite estimate"),
            Err(_) => assert!(st.x.iter().all(|&v| v == 0.0), "divergence must reset the estimate"),
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let inputs = floats(data, 7);
    // the smallest model, and the generated default one (whose blob seeds the corpus)
    check::<3>(data, &inputs);
    check::<STATES>(data, &inputs);
    check::<3>(&repaired_blob(&template::<3>(), data), &inputs);
    check::<STATES>(&repaired_blob(&template::<STATES>(), data), &inputs);
    // the capacity the boards run: any smaller model loads into it
    check::<{ controller_core::MAX_STATES }>(data, &inputs);
    check::<{ controller_core::MAX_STATES }>(&repaired_blob(&template::<3>(), data), &inputs);
});
