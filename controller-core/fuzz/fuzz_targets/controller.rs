//! The whole per-period pipeline on the generated default model: arbitrary streams of sensor frames (arbitrary
//! and plausible), ticks, raw received bytes and config frames (arbitrary gains), for each law.
//!
//! Invariants: never panics; every actuator frame the controller produces carries a finite current command in
//! `[0, I_max]`, is encodable within `ACTUATOR_FRAME_MAX`, and outside `Running` commands the safe current; a config
//! answer always carries a valid configuration.
#![no_main]

use controller_core::fuzzy::TsModel;
use controller_core::generated::rotor_default::{DEFAULT_MODEL, STATES};
use controller_core::generated::ts_default::{DEFAULT_TS, RULES};
use controller_core::law::{LawGains, LawKind};
use controller_core::model::ReducedModel;
use controller_core::protocol::{
    encode_actuator, encode_config, ActuatorFrame, ConfigFrame, ConfigOp, SensorFrame, ACTUATOR_FRAME_MAX, FRAME_MAX,
};
use controller_core::supervisor::Mode;
use controller_core::{Controller, ControllerConfig, Reply};
use controller_core_fuzz::{encoded, framed, tame};
use libfuzzer_sys::fuzz_target;

type Ctl = Controller<STATES, RULES>;

/// Reads the fuzzer's bytes in order, zeros once exhausted.
struct Input<'a>(&'a [u8]);

impl Input<'_> {
    fn byte(&mut self) -> u8 {
        let (b, rest) = self.0.split_first().map_or((0, &[][..]), |(b, r)| (*b, r));
        self.0 = rest;
        b
    }
    fn bytes(&mut self, n: usize) -> &[u8] {
        let (a, b) = self.0.split_at(n.min(self.0.len()));
        self.0 = b;
        a
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.byte(), self.byte(), self.byte(), self.byte()])
    }
    fn f32(&mut self) -> f32 {
        f32::from_bits(self.u32())
    }
    fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

fn check(c: &Ctl, a: &ActuatorFrame) {
    let i_max = c.config().map.i_max_a;
    let cmd = a.current_cmd_a;
    assert!(cmd.is_finite() && (0.0..=i_max).contains(&cmd), "command {cmd} A outside [0, {i_max}]");
    if a.mode != Mode::Running {
        let safe = c.config().supervisor.safe_current_a;
        assert_eq!(cmd, safe.clamp(0.0, i_max), "mode {:?} must command the safe current", a.mode);
    }
    let bytes = encoded(ACTUATOR_FRAME_MAX, |b| encode_actuator(a, b));
    assert!(bytes.len() <= ACTUATOR_FRAME_MAX);
}

fn check_reply(c: &Ctl, r: &Reply) {
    match r {
        Reply::Actuator(a) => check(c, a),
        Reply::Config(cfg) => {
            let full = ControllerConfig { law: cfg.law, gains: cfg.gains, ..*c.config() };
            assert!(full.validate().is_ok(), "controller reports an invalid configuration: {cfg:?}");
        }
        Reply::Design(d) => assert_eq!(d.active, c.fingerprint(), "design reply names another design"),
        Reply::Status(s) => assert_eq!(s.design, c.fingerprint(), "status reply names another design"),
    }
}

fn gains(inp: &mut Input) -> LawGains {
    let mut g = LawGains::default();
    for v in [
        &mut g.fl_k1,
        &mut g.fl_k2,
        &mut g.fl_r_c_m,
        &mut g.fl_q_min,
        &mut g.smc_k,
        &mut g.smc_eta,
        &mut g.smc_r_c_m,
        &mut g.smc_boundary_m,
        &mut g.fuzzy_k,
        &mut g.fuzzy_r_c_m,
        &mut g.y_q_min,
        &mut g.passive_current_a,
        &mut g.onoff_high_m,
        &mut g.onoff_low_m,
        &mut g.limit_r_set_m,
        &mut g.limit_attack_gain,
        &mut g.limit_release_gain,
        &mut g.limit_base_viscosity_pa_s,
    ] {
        // keep most defaults, so that accepted configurations are common
        if inp.byte() & 3 == 0 {
            *v = inp.f32();
        }
    }
    g
}

fuzz_target!(|data: &[u8]| {
    let mut inp = Input(data);
    let model = ReducedModel::from_data(&DEFAULT_MODEL).expect("default model is valid");
    let ts = TsModel::from_data(&DEFAULT_TS).expect("default TS model is valid");
    let law = LawKind::ALL[usize::from(inp.byte()) % LawKind::ALL.len()];
    let cfg = ControllerConfig { law, ..ControllerConfig::default() };
    let mut c = Ctl::new(model, ts, cfg).expect("default configuration is valid");
    let mut seq = 0u32;
    let mut time_us = 0u64;
    let mut steps = 0usize;
    while !inp.is_empty() && steps < 4096 {
        steps += 1;
        match inp.byte() % 6 {
            // an arbitrary sensor frame
            0 => {
                let f = SensorFrame {
                    seq: inp.u32(),
                    time_us: u64::from(inp.u32()),
                    probes_m: [inp.f32(), inp.f32(), inp.f32(), inp.f32()],
                    coil_current_a: inp.f32(),
                    speed_rad_s: inp.f32(),
                    keyphasor_phase_rad: inp.f32(),
                };
                let a = c.step(&f);
                check(&c, &a);
            }
            1 => {
                let a = c.tick();
                check(&c, &a);
            }
            // raw received bytes, one at a time
            2 => {
                let n = usize::from(inp.byte());
                for &b in inp.bytes(n) {
                    if let Some(Ok(r)) = c.push_byte(b) {
                        check_reply(&c, &r);
                    }
                }
            }
            // a config frame with arbitrary gains, law and safe current
            3 => {
                let cf = ConfigFrame {
                    seq: inp.u32(),
                    op: if inp.byte() & 1 == 0 { ConfigOp::Hello } else { ConfigOp::Apply },
                    law: LawKind::ALL[usize::from(inp.byte()) % LawKind::ALL.len()],
                    gains: gains(&mut inp),
                    safe_current_a: if inp.byte() & 1 == 0 { inp.f32() } else { 1.0 },
                    auth: Default::default(),
                };
                let bytes = encoded(FRAME_MAX, |b| encode_config(&cf, b));
                if let Ok(r) = c.handle_bytes(&bytes) {
                    check_reply(&c, &r);
                }
            }
            // a run of plausible frames (in range, in sequence), so the laws themselves are reached
            4 => {
                let n = usize::from(inp.byte()) + 1;
                let base = [inp.f32(), inp.f32(), inp.f32(), inp.f32()].map(|v| tame(v, 1.2e-3));
                let (amp, current, speed) =
                    (tame(inp.f32(), 3e-4), tame(inp.f32(), 2.0).abs(), tame(inp.f32(), 1400.0).abs());
                for k in 0..n {
                    seq = seq.wrapping_add(1);
                    time_us += 100;
                    let ph = k as f32 * speed * 1e-4;
                    let orbit = [libm::cosf(ph), libm::sinf(ph), libm::cosf(ph), libm::sinf(ph)];
                    let mut probes = [0.0f32; 4];
                    for i in 0..4 {
                        probes[i] = (base[i] + amp * orbit[i]).clamp(-1.4e-3, 1.4e-3);
                    }
                    let f = SensorFrame {
                        seq,
                        time_us,
                        probes_m: probes,
                        coil_current_a: current,
                        speed_rad_s: speed,
                        keyphasor_phase_rad: ph % core::f32::consts::TAU,
                    };
                    let a = c.step(&f);
                    check(&c, &a);
                }
            }
            // a CRC-valid frame of any kind byte with an arbitrary payload
            _ => {
                let kind = inp.byte() % 6;
                let n = usize::from(inp.byte() % 64);
                let bytes = framed(controller_core::protocol::PROTOCOL_VERSION, kind, inp.bytes(n));
                if let Ok(r) = c.handle_bytes(&bytes) {
                    check_reply(&c, &r);
                }
            }
        }
    }
});
