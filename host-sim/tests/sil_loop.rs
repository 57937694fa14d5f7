//! Software-in-the-loop: the frame link is lossless, damaged frames are refused and counted, the uncontrolled SIL
//! run is the open-loop plant run, and every law reduces the 1000 rpm orbit of the default rotor.

use controller_core::law::{LawGains, LawKind};
use controller_core::protocol::{decode_actuator, encode_sensor, ActuatorFrame, FRAME_MAX};
use controller_core::protocol::{ConfigFrame, ConfigOp};
use controller_core::supervisor::{Faults, Mode, SupervisorConfig};
use host_sim::sil::cases::{Case, LawSpec, Scenario};
use host_sim::sil::experiments;
use host_sim::sil::link::{default_controller, sensor_frame, DirectCommander, InProcess, LinkCommander};
use host_sim::sil::run::{run_loop, Measurement};
use host_sim::sil::transport::{LinkFaults, Transport};
use rotor::integrate::Plant;
use rotor::spec::RotorSpec;

fn scenario(rpm: f64, duration_s: f64, settle_s: f64) -> Scenario {
    let spec = RotorSpec::default();
    let scn = Scenario::constant_speed(spec, rpm, duration_s, 7, settle_s).unwrap();
    Scenario { gains: LawGains::default(), ..scn }
}

#[test]
fn frames_are_lossless_sil_equals_calling_the_core_directly() {
    let scn = scenario(1000.0, 0.1, 0.05);
    let prep = scn.prepare().unwrap();
    for kind in [LawKind::FeedbackLinearization, LawKind::SlidingMode, LawKind::Fuzzy, LawKind::OnOff] {
        let mut linked =
            LinkCommander::connect(InProcess::new(default_controller(&scn).unwrap()), kind, &scn, LinkFaults::none())
                .unwrap();
        let mut direct = DirectCommander { controller: default_controller(&scn).unwrap() };
        direct.controller.configure(&ConfigFrame {
            seq: 0,
            op: ConfigOp::Apply,
            law: kind,
            gains: scn.gains,
            safe_current_a: SupervisorConfig::default().safe_current_a,
            auth: Default::default(),
        });
        let a = run_loop(&mut prep.plant.clone(), &mut linked, &scn.settings, 0.0).unwrap();
        let b = run_loop(&mut prep.plant.clone(), &mut direct, &scn.settings, 0.0).unwrap();
        assert_eq!(a.frames.sent, 1000);
        assert_eq!((a.frames.received, a.frames.rejected), (1000, 0), "{kind:?}");
        // Bit-identical commands and orbits: the bytes carry exactly what the direct call sees.
        assert_eq!(a.trace.command_a, b.trace.command_a, "{kind:?}");
        assert_eq!(a.trace.disc_x_m, b.trace.disc_x_m, "{kind:?}");
        let active = a.trace.command_a.iter().filter(|&&i| i > 0.0 && i < 2.0).count();
        let distinct = a.trace.command_a.windows(2).filter(|w| w[0] != w[1]).count();
        // Not a trivially constant command (the start-up safe current, then the law).
        assert!(distinct > 0 || active > 0, "{kind:?}: the law never moved the command");
    }
}

/// Exchanges `request` with `t` and decodes the one actuator frame that must come back.
fn one_reply<const N: usize, const R: usize>(t: &mut InProcess<N, R>, request: &[u8]) -> ActuatorFrame {
    let mut reply = Vec::new();
    t.exchange(request, &mut reply).unwrap();
    let frames: Vec<_> = reply.split_inclusive(|&b| b == 0).map(|f| decode_actuator(f).unwrap()).collect();
    assert_eq!(frames.len(), 1, "one reply per period");
    frames[0]
}

#[test]
fn a_silent_or_stale_only_link_runs_the_watchdog_in_sil() {
    let scn = scenario(1000.0, 0.1, 0.05);
    let m = |seq: u32| Measurement {
        seq,
        time_s: 1e-4 * f64::from(seq + 1),
        probes_m: [1e-5, -1e-5, 1e-5, -1e-5],
        coil_current_a: 1.0,
        speed_rad_s: 104.7,
        phase_rad: 0.0,
    };
    let frame = |seq: u32| {
        let mut buf = [0u8; FRAME_MAX];
        let n = encode_sensor(&sensor_frame(&m(seq)), &mut buf).unwrap();
        buf[..n].to_vec()
    };
    let watchdog = SupervisorConfig::default().watchdog_periods;
    for silent in [true, false] {
        let mut t = InProcess::new(default_controller(&scn).unwrap());
        let a = one_reply(&mut t, &frame(0));
        assert!(!a.faults.contains(Faults::WATCHDOG));
        // a silent link sends nothing; a link that only repeats sends the last frame again each period
        let request = if silent { Vec::new() } else { frame(0) };
        for k in 1..=watchdog + 1 {
            let mut reply = Vec::new();
            t.exchange(&request, &mut reply).unwrap();
            let last = reply.split_inclusive(|&b| b == 0).map(|f| decode_actuator(f).unwrap()).next_back();
            let a = last.expect("the tick answers every period");
            assert_eq!(a.faults.contains(Faults::WATCHDOG), k > watchdog, "silent {silent}, period {k}");
        }
        assert_eq!(t.controller.mode(), Mode::Fault, "silent {silent}");
    }
}

#[test]
fn a_corrupted_frame_is_rejected_and_counted_in_each_direction() {
    let scn = scenario(1000.0, 0.05, 0.05);
    let prep = scn.prepare().unwrap();
    let faults = LinkFaults { corrupt_requests: [100, 300].into(), corrupt_replies: [200].into() };
    let mut c = LinkCommander::connect(
        InProcess::new(default_controller(&scn).unwrap()),
        LawKind::FeedbackLinearization,
        &scn,
        faults,
    )
    .unwrap();
    let run = run_loop(&mut prep.plant.clone(), &mut c, &scn.settings, 0.0).unwrap();
    assert_eq!(run.frames.sent, 500);
    // Two sensor frames refused by the controller (answered by its tick, which is received), one reply refused by
    // the host (not received).
    assert_eq!(run.frames.received, 499, "{:?}", run.frames);
    assert_eq!(run.frames.rejected, 3, "{:?}", run.frames);
    let last = c.last_reply.unwrap();
    assert_eq!(last.sensor_seq, 499);
}

#[test]
fn uncontrolled_sil_run_is_the_open_loop_plant_run() {
    let scn = scenario(1000.0, 0.3, 0.0);
    let prep = scn.prepare().unwrap();
    let none = scn.run_case(&prep, &Case::new("none", LawSpec::Constant(0.0))).unwrap();
    let mu = scn.plant_spec.sfd.mu_f_pa_s;
    let mut plant = Plant::new(&scn.plant_spec, scn.profile.clone()).unwrap();
    plant.start_from_linear_steady_state(mu).unwrap();
    for i in 0..none.trace.len() {
        let d = plant.disc_xy_m();
        assert_eq!([none.trace.disc_x_m[i], none.trace.disc_y_m[i]], d, "sample {i}");
        assert_eq!(none.trace.viscosity_pa_s[i], mu);
        plant.advance(1e-4, mu).unwrap();
    }
    assert_eq!(none.frames.sent, 0);
}

#[test]
fn uncontrolled_sil_matches_the_simulate_command() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_host-sim"))
        .args(["simulate", "--rpm", "1000", "--duration-s", "0.6", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let sim: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let scn = scenario(1000.0, 0.6, 0.0);
    let prep = scn.prepare().unwrap();
    let run = scn.run_case(&prep, &Case::new("none", LawSpec::Constant(0.0))).unwrap();
    let window = host_sim::sil::table::SteadyWindow::last_revolutions(0.6, scn.profile.speed_rad_s(0.0), 5.0);
    let row = host_sim::sil::table::row_of("none", &run, &window, 5.0).unwrap();
    for key in ["min", "mean", "max"] {
        let want = sim["disc_radius_um"][key].as_f64().unwrap();
        let got = match key {
            "min" => row.radius_um.min,
            "mean" => row.radius_um.mean,
            _ => row.radius_um.max,
        };
        // Same plant path; the windows differ by one sample (simulate samples after each step).
        assert!((got - want).abs() < 1e-3 * want, "{key}: SIL {got} um vs simulate {want} um");
    }
}

#[test]
fn every_law_reduces_the_1000_rpm_max_radius() {
    let scn = scenario(1000.0, 1.0, 0.5);
    let res = experiments::compare(&scn, 10.0, None, false).unwrap();
    let none = res.rows.iter().find(|r| r.law == "none").unwrap().radius_um.max;
    let mut report = String::new();
    for law in ["on-off", "fl", "smc", "fuzzy", "fl-full", "smc-full", "fuzzy-full", "passive-max"] {
        let r = res.rows.iter().find(|r| r.law == law).unwrap();
        report.push_str(&format!(
            "{law}: {:.2} um ({:.1} % below none {none:.2} um); ",
            r.radius_um.max, r.reduction_max_pct
        ));
    }
    for law in ["on-off", "fl", "smc", "fuzzy", "fl-full", "smc-full", "fuzzy-full"] {
        let r = res.rows.iter().find(|r| r.law == law).unwrap();
        // At least a 10 % cut of the uncontrolled max radius; measured margins are in the message.
        assert!(r.reduction_max_pct > 10.0, "{law} does not reduce the max radius enough: {report}");
    }
    let fl = res.rows.iter().find(|r| r.law == "fl").unwrap();
    assert_eq!(fl.frames.sent, 10_000);
    assert_eq!(fl.frames.rejected, 0);
    eprintln!("{report}");
}

#[test]
fn runs_are_deterministic_for_a_seed_and_differ_across_seeds() {
    let scn = scenario(1000.0, 0.05, 0.02);
    let prep = scn.prepare().unwrap();
    let case = Case::new("smc", LawSpec::Core(LawKind::SlidingMode));
    let a = scn.run_case(&prep, &case).unwrap();
    let b = scn.run_case(&prep, &case).unwrap();
    assert_eq!(a.trace.command_a, b.trace.command_a);
    let mut other = scn.clone();
    other.settings.seed = 8;
    let c = other.run_case(&prep, &case).unwrap();
    assert_ne!(a.trace.command_a, c.trace.command_a, "the sensor noise seed must change the closed loop");
}

#[test]
fn every_robustness_perturbation_builds_a_valid_plant_and_keeps_the_nominal_controller() {
    use host_sim::sil::experiments::{perturbed_spec, RobustParam};
    let nominal = RotorSpec::default();
    for p in [RobustParam::Unbalance, RobustParam::Length, RobustParam::Viscosity] {
        for a in [0.95, 1.0, 1.05] {
            let s = perturbed_spec(&nominal, p, a).unwrap();
            s.validate().unwrap();
            let (got, want) = match p {
                RobustParam::Unbalance => (s.unbalance.mass_radius_kg_m, nominal.unbalance.mass_radius_kg_m),
                RobustParam::Length => (s.shaft.length_m, nominal.shaft.length_m),
                RobustParam::Viscosity => (s.sfd.mu_f_pa_s, nominal.sfd.mu_f_pa_s),
            };
            assert!((got - a * want).abs() < 1e-12 * want, "{p:?} {a}");
        }
    }
    assert!(perturbed_spec(&nominal, RobustParam::Length, -1.0).is_err());
}
