//! The fault campaign's requirements, on the full default campaign (every class at 1000 rpm) for each of the three
//! laws (FL, SMC, fuzzy):
//! no command out of `[0, I_max]` and no panic anywhere; every fault that puts the controller in `Fault` reaches the
//! safe current within 2 control periods of the moment the controller could know; recovery follows the
//! supervisor's rule; the frame-level faults are detected exactly when they exceed the supervisor's documented
//! tolerances (a gap of more than `max_missing_frames` frames, or silence past the watchdog); every probe, keyphasor
//! and actuator fault is detected, a frozen probe after its documented repeat count.

use std::sync::OnceLock;

use controller_core::law::LawKind;
use host_sim::faults::{recovery_follows_rule, run_campaign, Campaign, CampaignSettings, FaultClass};

/// The default campaign for each law (FL first).
fn campaigns() -> &'static [Campaign] {
    static C: OnceLock<Vec<Campaign>> = OnceLock::new();
    C.get_or_init(|| {
        [LawKind::FeedbackLinearization, LawKind::SlidingMode, LawKind::Fuzzy]
            .into_iter()
            .map(|law| run_campaign(&CampaignSettings { law, ..CampaignSettings::default() }).expect("campaign runs"))
            .collect()
    })
}

fn campaign() -> &'static Campaign {
    &campaigns()[0]
}

fn row(c: &Campaign, class: FaultClass) -> &host_sim::faults::FaultRow {
    c.rows.iter().find(|r| r.fault == class.name()).expect("every class has a row")
}

#[test]
fn no_out_of_range_command_and_no_panic_in_any_class() {
    for c in campaigns() {
        assert_eq!(c.rows.len(), FaultClass::ALL.len());
        for r in &c.rows {
            let law = c.settings.law;
            assert_eq!(r.out_of_range_commands, 0, "{law:?} {}: commands out of [0, I_max]", r.fault);
            assert_eq!(r.panics, 0, "{law:?} {}: controller panics", r.fault);
            assert!(r.radius_um_max.is_finite() && r.radius_um_max > 0.0, "{}: radius {}", r.fault, r.radius_um_max);
        }
    }
}

#[test]
fn a_fault_reaches_the_safe_current_within_two_periods() {
    for c in campaigns() {
        for e in c.episodes.iter().filter(|e| e.left_running) {
            let lat = e.failsafe_latency_periods.unwrap_or(u64::MAX);
            let law = c.settings.law;
            assert!(lat <= 2, "{law:?} {} episode at {} (len {}): latency {lat} periods", e.fault, e.start, e.len);
        }
    }
}

#[test]
fn recovery_follows_the_supervisor_rule() {
    for c in campaigns() {
        for e in &c.episodes {
            assert!(
                recovery_follows_rule(e, c.recovery_frames),
                "{:?} {} episode at {}: back to Running after {:?} periods, rule {} frames",
                c.settings.law,
                e.fault,
                e.start,
                e.recovery_periods,
                c.recovery_frames
            );
        }
        for r in &c.rows {
            assert!(r.recovered, "{:?} {}: not recovered", c.settings.law, r.fault);
        }
    }
}

#[test]
fn the_reference_run_is_clean() {
    for c in campaigns() {
        let r = row(c, FaultClass::None);
        assert_eq!((r.injected, r.detected), (0, 0), "{:?}", c.settings.law);
        assert!(r.recovered);
    }
}

#[test]
fn frame_faults_are_detected_exactly_beyond_the_documented_tolerances() {
    for c in campaigns() {
        frame_and_value_faults(c);
    }
}

fn frame_and_value_faults(c: &Campaign) {
    let tolerated_gap = u64::from(c.max_missing_frames);
    for class in [FaultClass::LostFrames, FaultClass::CorruptedFrames, FaultClass::TruncatedFrames] {
        let eps: Vec<_> = c.episodes.iter().filter(|e| e.fault == class.name()).collect();
        assert!(!eps.is_empty());
        for e in eps {
            // A damaged frame is refused and reported (DECODE); a lost one is silent. Either way the supervisor
            // goes to the safe current only for a gap longer than its tolerance.
            assert_eq!(
                e.entered_fault,
                e.len > tolerated_gap,
                "{class:?}: burst of {} frames, entered_fault = {}",
                e.len,
                e.entered_fault
            );
        }
    }
    for class in
        [FaultClass::LinkSilence, FaultClass::ControllerReset, FaultClass::NonFinite, FaultClass::ProbeSaturation]
    {
        let r = row(c, class);
        assert_eq!(r.detected, r.injected, "{class:?}: {} of {} episodes detected", r.detected, r.injected);
    }
    // value faults and the open coil: every episode detected and answered with the safe current (the latency
    // bound itself is checked above for every episode that left Running)
    for class in [
        FaultClass::ProbeDropout,
        FaultClass::StuckProbe,
        FaultClass::NoiseBurst,
        FaultClass::KeyphasorLoss,
        FaultClass::ActuatorNotFollowing,
    ] {
        let r = row(c, class);
        assert_eq!(r.detected, r.injected, "{class:?}: {} of {} episodes detected", r.detected, r.injected);
        assert!(c.episodes.iter().filter(|e| e.fault == class.name()).all(|e| e.entered_fault), "{class:?}");
    }
    // a frozen probe is known after exactly the configured repeats; the single-frame faults at once
    assert_eq!(row(c, FaultClass::StuckProbe).detection_delay_periods_max, Some(20));
    for class in [FaultClass::NoiseBurst, FaultClass::KeyphasorLoss, FaultClass::ProbeSaturation, FaultClass::NonFinite]
    {
        assert_eq!(row(c, class).detection_delay_periods_max, Some(0), "{class:?}");
    }
    // repeated or late frames are dropped and reported, but harmless: no safe current
    for class in [FaultClass::DuplicatedFrames, FaultClass::ReorderedFrames] {
        let r = row(c, class);
        assert_eq!(r.detected, r.injected, "{class:?} not reported");
        assert!(c.episodes.iter().filter(|e| e.fault == class.name()).all(|e| !e.entered_fault), "{class:?}");
    }
}

#[test]
fn the_seed_corpus_covers_every_fuzz_target_with_real_traffic() {
    let inputs = host_sim::faults::corpus::seed_inputs(campaign());
    for target in ["sensor_frame", "actuator_frame", "config_frame", "cobs_crc", "model_blob", "ts_blob", "controller"]
    {
        assert!(inputs.iter().any(|(t, _)| *t == target), "no seed for {target}");
    }
    // the good sensor frames of the traffic decode; the damaged ones of the link classes are there too
    let sensor: Vec<_> = inputs.iter().filter(|(t, _)| *t == "sensor_frame").collect();
    let good = sensor.iter().filter(|(_, b)| controller_core::protocol::decode_sensor(b).is_ok()).count();
    assert!(good > 0 && good < sensor.len(), "{good} of {} sensor seeds decode", sensor.len());
    let total: usize = inputs.iter().map(|(_, b)| b.len()).sum();
    assert!(total < 1 << 20, "seed corpus of {total} bytes");
}
