//! Property tests of the reliability invariants the fuzz targets check (`controller-core/fuzz`), in the normal test
//! suite: every decoder and loader returns `Ok` or an error for any bytes (never a panic) and what it accepts
//! re-encodes stably; one damaged bit in a valid frame is always refused; and the whole controller on the generated
//! default model, fed any stream of frames, ticks, bytes and configurations, always commands a finite current in
//! `[0, I_max]`, and the safe current whenever it is not `Running`.

use controller_core::fuzzy::{TsModel, TsModelData};
use controller_core::generated::rotor_default::{DEFAULT_MODEL, STATES};
use controller_core::generated::ts_default::{DEFAULT_TS, RULES};
use controller_core::law::{LawGains, LawKind};
use controller_core::model::{ReducedModel, ReducedModelData};
use controller_core::protocol::{
    decode_actuator, decode_any, decode_config, decode_sensor, encode_actuator, encode_config, encode_sensor,
    ActuatorFrame, ConfigFrame, ConfigOp, Frame, SensorFrame, FRAME_MAX,
};
use controller_core::supervisor::Mode;
use controller_core::{Controller, ControllerConfig, Reply};
use proptest::prelude::*;

type Ctl = Controller<STATES, RULES>;

fn encode(frame: &Frame) -> Vec<u8> {
    let mut buf = [0u8; FRAME_MAX];
    let n = match frame {
        Frame::Sensor(f) => encode_sensor(f, &mut buf),
        Frame::Actuator(f) => encode_actuator(f, &mut buf),
        Frame::Config(f) => encode_config(f, &mut buf),
        Frame::Design(f) => controller_core::protocol::encode_design(f, &mut buf),
        Frame::DesignReply(f) => controller_core::protocol::encode_design_reply(f, &mut buf),
        Frame::Status(f) => controller_core::protocol::encode_status_query(f, &mut buf),
        Frame::StatusReply(f) => controller_core::protocol::encode_status_reply(f, &mut buf),
    }
    .expect("a decoded frame encodes");
    buf[..n].to_vec()
}

/// Any `f32` bit pattern, NaN and infinities included.
fn any_f32() -> impl Strategy<Value = f32> {
    any::<u32>().prop_map(f32::from_bits)
}

/// A measurement that is either wild (any bits) or plausible (inside the probe and current ranges).
fn reading(scale: f32) -> impl Strategy<Value = f32> {
    prop_oneof![1 => any_f32(), 4 => (-1.0f32..1.0).prop_map(move |v| v * scale)]
}

fn sensor_frame() -> impl Strategy<Value = SensorFrame> {
    (
        any::<u32>(),
        any::<u64>(),
        [reading(1.4e-3), reading(1.4e-3), reading(1.4e-3), reading(1.4e-3)],
        reading(2.0),
        reading(1400.0),
        reading(6.0),
    )
        .prop_map(|(seq, time_us, probes_m, coil_current_a, speed_rad_s, keyphasor_phase_rad)| SensorFrame {
            seq,
            time_us,
            probes_m,
            coil_current_a,
            speed_rad_s,
            keyphasor_phase_rad,
        })
}

/// What reaches the controller in one step.
#[derive(Debug, Clone)]
enum Op {
    /// A frame with arbitrary content.
    Frame(SensorFrame),
    /// `n` frames in sequence with plausible values (so the supervisor lets the law drive).
    Plausible {
        n: u16,
        probes_m: [f32; 4],
        speed_rad_s: f32,
        current_a: f32,
    },
    Tick,
    /// Raw bytes through the stream receiver.
    Bytes(Vec<u8>),
    /// A configuration with arbitrary gains.
    Config {
        law: usize,
        gains: [f32; 18],
        safe_current_a: f32,
    },
}

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        3 => sensor_frame().prop_map(Op::Frame),
        3 => (1u16..300, [-1.2e-3f32..1.2e-3, -1.2e-3..1.2e-3, -1.2e-3..1.2e-3, -1.2e-3..1.2e-3], 0.0f32..1400.0, 0.0f32..2.0)
            .prop_map(|(n, probes_m, speed_rad_s, current_a)| Op::Plausible { n, probes_m, speed_rad_s, current_a }),
        2 => Just(Op::Tick),
        1 => proptest::collection::vec(any::<u8>(), 0..200).prop_map(Op::Bytes),
        1 => (0usize..LawKind::ALL.len(), proptest::array::uniform18(reading(1e3)), reading(3.0))
            .prop_map(|(law, gains, safe_current_a)| Op::Config { law, gains, safe_current_a }),
    ]
}

fn gains_of(v: &[f32; 18]) -> LawGains {
    LawGains {
        fl_k1: v[0],
        fl_k2: v[1],
        fl_r_c_m: v[2],
        fl_q_min: v[3],
        smc_k: v[4],
        smc_eta: v[5],
        smc_r_c_m: v[6],
        smc_boundary_m: v[7],
        fuzzy_k: v[8],
        fuzzy_r_c_m: v[9],
        y_q_min: v[10],
        passive_current_a: v[11],
        onoff_high_m: v[12],
        onoff_low_m: v[13],
        limit_r_set_m: v[14],
        limit_attack_gain: v[15],
        limit_release_gain: v[16],
        limit_base_viscosity_pa_s: v[17],
    }
}

fn check(c: &Ctl, a: &ActuatorFrame) -> Result<(), TestCaseError> {
    let i_max = c.config().map.i_max_a;
    let cmd = a.current_cmd_a;
    prop_assert!(cmd.is_finite() && (0.0..=i_max).contains(&cmd), "command {} A outside [0, {}]", cmd, i_max);
    if a.mode != Mode::Running {
        prop_assert_eq!(cmd, c.config().supervisor.safe_current_a, "mode {:?} must command the safe current", a.mode);
    }
    Ok(())
}

fn default_controller(law: LawKind) -> Ctl {
    let model = ReducedModel::from_data(&DEFAULT_MODEL).expect("default model");
    let ts = TsModel::from_data(&DEFAULT_TS).expect("default TS model");
    Ctl::new(model, ts, ControllerConfig { law, ..ControllerConfig::default() }).expect("default configuration")
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn decoders_never_panic_and_accepted_frames_reencode_stably(bytes in proptest::collection::vec(any::<u8>(), 0..160)) {
        let typed = [decode_sensor(&bytes).is_ok(), decode_actuator(&bytes).is_ok(), decode_config(&bytes).is_ok()];
        match decode_any(&bytes) {
            Ok(f) => {
                prop_assert_eq!(typed.iter().filter(|&&ok| ok).count(), 1);
                let once = encode(&f);
                prop_assert_eq!(encode(&decode_any(&once).expect("re-encoded frame decodes")), once);
            }
            Err(_) => prop_assert!(typed.iter().all(|&ok| !ok)),
        }
    }

    #[test]
    fn one_flipped_bit_in_a_valid_frame_is_refused(f in sensor_frame(), bit in any::<usize>()) {
        let good = encode(&Frame::Sensor(f));
        let body = good.len() - 1;
        let mut bad = good.clone();
        let pos = bit % (8 * body);
        bad[pos / 8] ^= 1 << (pos % 8);
        prop_assert!(decode_any(&bad).is_err(), "bit {} of {:?}", pos, good);
    }

    #[test]
    fn blob_loaders_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..2000)) {
        let _ = ReducedModel::<STATES>::from_blob(&bytes);
        let _ = ReducedModelData::<STATES>::from_blob(&bytes);
        if let Ok(ts) = TsModel::<RULES>::from_blob(&bytes) {
            for eps in [0.0, 0.5, 1.0, f32::NAN, f32::INFINITY, -1e30] {
                let (br, bt) = ts.per_whirl(eps);
                prop_assert!(br.is_finite() && bt.is_finite());
            }
        }
        let _ = TsModelData::<RULES>::from_blob(&bytes);
    }

    #[test]
    fn default_blobs_with_any_float_replaced_load_or_name_the_field(i in 0usize..4096, v in any_f32()) {
        // The exported model and TS data, one value spoiled: the loader either accepts (finite value) or refuses
        // naming a field, whatever the value.
        let mut buf = vec![0u8; ReducedModelData::<STATES>::blob_len()];
        let n = DEFAULT_MODEL.to_blob(&mut buf).expect("default model encodes");
        let mut d = ReducedModelData::<STATES>::from_blob(&buf[..n]).expect("round trip");
        let slots = STATES * STATES;
        d.a_d[(i % slots) / STATES][i % STATES] = v;
        match ReducedModel::from_data(&d) {
            Ok(_) => prop_assert!(v.is_finite()),
            Err(e) => prop_assert_eq!(e.field(), Some("a_d")),
        }
        let mut t = DEFAULT_TS;
        t.bt.sigma[i % RULES] = v;
        match TsModel::from_data(&t) {
            Ok(_) => prop_assert!(v.is_finite() && v > 0.0),
            Err(e) => prop_assert!(e.to_string().contains("bt.sigma"), "{}", e),
        }
    }

    #[test]
    fn the_controller_always_commands_a_finite_current_in_range(law in 0usize..LawKind::ALL.len(), ops in proptest::collection::vec(op(), 1..40)) {
        let mut c = default_controller(LawKind::ALL[law]);
        let (mut seq, mut time_us) = (0u32, 0u64);
        for o in ops {
            match o {
                Op::Frame(f) => { let a = c.step(&f); check(&c, &a)?; }
                Op::Tick => { let a = c.tick(); check(&c, &a)?; }
                Op::Plausible { n, probes_m, speed_rad_s, current_a } => {
                    for k in 0..n {
                        seq = seq.wrapping_add(1);
                        time_us += 100;
                        let ph = f32::from(k) * speed_rad_s * 1e-4;
                        let wobble = [ph.cos(), ph.sin(), ph.cos(), ph.sin()].map(|v| v * 1e-4);
                        let f = SensorFrame {
                            seq,
                            time_us,
                            probes_m: [0, 1, 2, 3].map(|i| probes_m[i] + wobble[i]),
                            coil_current_a: current_a,
                            speed_rad_s,
                            keyphasor_phase_rad: ph % std::f32::consts::TAU,
                        };
                        let a = c.step(&f);
                        check(&c, &a)?;
                    }
                }
                Op::Bytes(bytes) => {
                    for b in bytes {
                        if let Some(Ok(Reply::Actuator(a))) = c.push_byte(b) {
                            check(&c, &a)?;
                        }
                    }
                }
                Op::Config { law, gains, safe_current_a } => {
                    let cf = ConfigFrame { seq: 1, op: ConfigOp::Apply, law: LawKind::ALL[law], gains: gains_of(&gains), safe_current_a, auth: Default::default() };
                    let answer = c.configure(&cf);
                    let now = ControllerConfig { law: answer.law, gains: answer.gains, ..*c.config() };
                    prop_assert!(now.validate().is_ok(), "an invalid configuration was taken: {:?}", answer);
                }
            }
        }
    }
}
