//! Takagi-Sugeno blob loader: `TsModel::<R>::from_blob` on arbitrary bytes and on blobs with a valid CRC but
//! arbitrary floats. Invariants: never panics; an accepted blob re-encodes to the identical bytes; the accepted
//! model evaluates to a finite value at every eccentricity, including non-finite and far out-of-range ones.
#![no_main]

use controller_core::fuzzy::{TsModel, TsModelData};
use controller_core::generated::ts_default::RULES;
use controller_core_fuzz::{encoded, floats, repaired_blob};
use libfuzzer_sys::fuzz_target;

fn template<const R: usize>() -> Vec<u8> {
    let mut d = TsModelData::<R>::zeroed();
    for i in 0..R {
        d.br.sigma[i] = 0.1;
        d.bt.sigma[i] = 0.1;
        d.br.center[i] = i as f32 / R as f32;
        d.bt.center[i] = i as f32 / R as f32;
    }
    encoded(TsModelData::<R>::blob_len(), |b| d.to_blob(b))
}

fn check<const R: usize>(bytes: &[u8], eps: &[f32]) {
    let Ok(model) = TsModel::<R>::from_blob(bytes) else { return };
    let data = TsModelData::<R>::from_blob(bytes).expect("accepted by the model, so by the data loader");
    let again = encoded(TsModelData::<R>::blob_len(), |b| data.to_blob(b));
    assert_eq!(again, bytes, "accepted blob does not re-encode to itself");
    let fixed =
        [0.0, 0.5, 0.999, 1.0, -1.0, 1e30, -1e30, f32::NAN, f32::INFINITY, f32::NEG_INFINITY, f32::MIN_POSITIVE];
    for &e in eps.iter().chain(fixed.iter()) {
        let (br, bt) = model.per_whirl(e);
        assert!(br.is_finite() && bt.is_finite(), "TS output not finite at eps = {e}: ({br}, {bt})");
    }
}

fuzz_target!(|data: &[u8]| {
    let eps = floats(data, 4);
    // one rule, and the generated default's rule count (whose blob seeds the corpus)
    check::<1>(data, &eps);
    check::<RULES>(data, &eps);
    check::<1>(&repaired_blob(&template::<1>(), data), &eps);
    check::<RULES>(&repaired_blob(&template::<RULES>(), data), &eps);
});
