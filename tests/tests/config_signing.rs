//! Authenticated config frames (controller-core feature `signed-config`, issue 16): once a controller requires
//! signatures, an `Apply` frame takes effect only when signed under the pre-shared key with a timestamp above the
//! last accepted one's. Unsigned, forged (wrong key, a changed field, a changed signature byte) and replayed or
//! reordered frames are refused as `Unauthenticated`, naming the part that failed, and change nothing; the same
//! frames pass through the byte interface exactly as through `configure`.

use controller_core::law::{LawGains, LawKind};
use controller_core::protocol::{
    decode_config, encode_config, ConfigFrame, ConfigOp, ConfigResult, StatusQuery, FRAME_MAX,
};
use controller_core::signing::sign;
use controller_core::{ControllerConfig, MaxController, Reply};

const KEY: [u8; 32] = *b"mrsfd-rig-17-pre-shared-key-0001";

fn apply(seq: u32, law: LawKind, safe_current_a: f32) -> ConfigFrame {
    ConfigFrame { seq, op: ConfigOp::Apply, law, gains: LawGains::default(), safe_current_a, auth: Default::default() }
}

/// What the controller reports about the last config frame: result, refused field, law in force.
fn verdict(ctl: &mut MaxController) -> (ConfigResult, String, LawKind) {
    let s = ctl.status(&StatusQuery { seq: 0 });
    let n = s.refused_field.iter().position(|&b| b == 0).unwrap_or(s.refused_field.len());
    (s.last_config, String::from_utf8_lossy(&s.refused_field[..n]).into_owned(), s.law)
}

#[test]
fn only_signed_fresh_config_frames_apply() {
    let mut ctl = MaxController::builtin(ControllerConfig::default()).expect("built-in design");
    let start = ctl.config().law;
    // before a key is required, plain frames apply (the default build behaves as without the feature)
    ctl.configure(&apply(1, LawKind::SlidingMode, 1.0));
    assert_eq!(verdict(&mut ctl).2, LawKind::SlidingMode);
    ctl.require_signed_config(KEY);

    let refused = |ctl: &mut MaxController, f: &ConfigFrame, field: &str| {
        ctl.configure(f);
        let (r, got, law) = verdict(ctl);
        assert_eq!((r, got.as_str(), law), (ConfigResult::Unauthenticated, field, LawKind::SlidingMode), "{f:?}");
    };
    refused(&mut ctl, &apply(2, LawKind::OnOff, 1.0), "auth.signature");
    refused(&mut ctl, &sign(&[0u8; 32], &apply(2, LawKind::OnOff, 1.0), 1, 10), "auth.signature");
    let good = sign(&KEY, &apply(2, LawKind::Fuzzy, 1.2), 1, 10);
    refused(&mut ctl, &ConfigFrame { law: LawKind::OnOff, ..good }, "auth.signature");
    refused(&mut ctl, &ConfigFrame { safe_current_a: 2.0, ..good }, "auth.signature");
    let mut flipped = good;
    flipped.auth.signature[5] ^= 0x80;
    refused(&mut ctl, &flipped, "auth.signature");

    // the genuine frame applies ...
    ctl.configure(&good);
    assert_eq!(verdict(&mut ctl), (ConfigResult::Applied, String::new(), LawKind::Fuzzy));
    assert_eq!(ctl.config().supervisor.safe_current_a, 1.2);
    // ... once: replayed as is, or re-signed with an old timestamp under a new seq, it is refused
    refused_as(&mut ctl, &good, LawKind::Fuzzy, "auth.timestamp");
    refused_as(&mut ctl, &sign(&KEY, &apply(3, LawKind::OnOff, 1.0), 1, 10), LawKind::Fuzzy, "auth.timestamp");
    // a later signed frame applies; the byte interface gives the same answer
    let next = sign(&KEY, &apply(3, LawKind::Limit, 1.0), 1, 11);
    let mut buf = [0u8; FRAME_MAX];
    let n = encode_config(&next, &mut buf).unwrap();
    assert_eq!(decode_config(&buf[..n]).unwrap(), next, "the trailer survives the wire");
    match ctl.handle_bytes(&buf[..n]) {
        Ok(Reply::Config(c)) => assert_eq!(c.law, LawKind::Limit),
        other => panic!("{other:?}"),
    }
    assert_eq!(verdict(&mut ctl).0, ConfigResult::Applied);
    assert_ne!(start, LawKind::Limit);
}

fn refused_as(ctl: &mut MaxController, f: &ConfigFrame, law: LawKind, field: &str) {
    ctl.configure(f);
    let (r, got, now) = verdict(ctl);
    assert_eq!((r, got.as_str(), now), (ConfigResult::Unauthenticated, field, law), "{f:?}");
}
