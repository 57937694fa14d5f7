//! The fault campaign's requirements, on the full default campaign (every class at 1000 rpm) for each of the three
//! laws (FL, SMC, fuzzy):
//! no command out of `[0, I_max]` and no panic anywhere; every fault that puts the controller in `Fault` reaches the
//! safe current within 2 control periods of the moment the controller could know; recovery follows the
//! supervisor's rule; the frame-level faults are detected exactly when they exceed the supervisor's documented
//! tolerances (a gap of more than `max_missing_frames` frames, or silence past the watchdog); every probe, keyphasor
//! and actuator fault is detected, a frozen probe after its documented repeat count. On the reply path (controller ->
//! coil driver) the driver's command watchdog trips exactly when `command_timeout_periods` periods in a row bring no
//! valid actuator frame, applies the safe current in that very period and follows the controller again on the first
//! valid frame; it never trips in the other classes. The sender's counters: a restart re-synchronises after
//! `resync_frames` frames and recovers by the rule, a rogue frame is refused as stale and changes nothing, a wrap
//! of `seq` or `time_us` is no event; no class ever leaves the law's command frozen on the coil.

use std::sync::OnceLock;

use controller_core::law::LawKind;
use controller_core::protocol::decode_actuator;
use controller_core::supervisor::Faults;
use host_sim::faults::{recovery_follows_rule, run_campaign, Action, Campaign, CampaignSettings, FaultClass};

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
        // the controller's latency where it left Running; on the reply path the driver's, where it tripped
        for e in c.episodes.iter().filter(|e| if e.reply_path { e.driver_timed_out } else { e.left_running }) {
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
fn the_sender_counters_cannot_lock_the_controller_out() {
    for c in campaigns() {
        let law = c.settings.law;
        for r in &c.rows {
            assert_eq!(r.frozen_command_periods, 0, "{law:?} {}: frozen command", r.fault);
        }
        let eps = |class: FaultClass| c.episodes.iter().filter(move |e| e.fault == class.name());
        // restart: refused as stale, re-synchronised by the `resync_frames`-th frame (RESYNC), then the rule
        for e in eps(FaultClass::SenderRestart) {
            assert!(e.left_running && e.flags & Faults::RESYNC.0 != 0, "{law:?} restart at {}: {e:?}", e.start);
            assert_eq!(e.recovery_periods, Some(u64::from(c.recovery_frames)), "{law:?} restart at {}", e.start);
        }
        assert_eq!(eps(FaultClass::SenderRestart).count(), 3);
        // a rogue frame is refused (STALE) and the law never stops
        for e in eps(FaultClass::RogueFrame) {
            assert!(e.detected && !e.left_running && e.flags == Faults::STALE.0, "{law:?} rogue at {}: {e:?}", e.start);
        }
        // a wrap of seq or time is no event at all
        for e in eps(FaultClass::TimeWrap) {
            assert!(!e.detected && !e.left_running, "{law:?} wrap at {}: {e:?}", e.start);
        }
        for class in [FaultClass::SenderRestart, FaultClass::RogueFrame, FaultClass::TimeWrap] {
            assert!(row(c, class).recovered, "{law:?} {class:?}");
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

const REPLY_CLASSES: [FaultClass; 4] =
    [FaultClass::LostReplies, FaultClass::CorruptedReplies, FaultClass::TruncatedReplies, FaultClass::ReplySilence];

#[test]
fn reply_faults_trip_the_driver_exactly_beyond_its_timeout() {
    for c in campaigns() {
        let law = c.settings.law;
        let timeout = u64::from(c.command_timeout_periods);
        for class in REPLY_CLASSES {
            assert!(class.is_reply() && !class.is_link(), "{class:?}");
            let eps: Vec<_> = c.episodes.iter().filter(|e| e.fault == class.name()).collect();
            assert!(!eps.is_empty() && eps.iter().all(|e| e.reply_path), "{law:?} {class:?}");
            for e in &eps {
                let at = format!("{law:?} {class:?} episode at {} (len {})", e.start, e.len);
                // every period of the episode loses its reply, the one before delivered: the deadline is the
                // timeout-th period of the episode, and the safe current applies in it
                assert_eq!(e.detected, e.len >= timeout, "{at}: detected = {}", e.detected);
                if e.detected {
                    assert_eq!(e.detection_delay_periods, Some(timeout - 1), "{at}");
                    assert_eq!(e.failsafe_latency_periods, Some(0), "{at}");
                } else {
                    // a burst shorter than the timeout is ridden through on the last command
                    assert_eq!((e.detection_delay_periods, e.failsafe_latency_periods), (None, None), "{at}");
                }
                assert!(e.recovery_periods.is_some_and(|p| p <= 1), "{at}: follows after {:?}", e.recovery_periods);
                // the controller's input is intact: it reports nothing about its link
                let link = Faults::DECODE | Faults::WATCHDOG | Faults::FRAMES_MISSING | Faults::STALE;
                assert_eq!(e.flags & link.0, 0, "{at}: controller link flags {:#x}", e.flags);
            }
            // the row counts the episodes at or beyond the timeout, from the schedule
            let beyond = class.episodes(1).iter().filter(|(_, l)| *l >= timeout).count() as u64;
            let r = row(c, class);
            assert_eq!((r.injected, r.detected), (eps.len() as u64, beyond), "{law:?} {class:?}");
            assert!(r.detected > 0, "{law:?} {class:?}: no episode reaches the timeout");
            assert_eq!(r.failsafe_latency_periods_max, Some(0), "{law:?} {class:?}");
        }
        // the lost-reply bursts straddle the timeout on both sides
        let lens: Vec<u64> = FaultClass::LostReplies.episodes(1).iter().map(|e| e.1).collect();
        assert!(lens.contains(&(timeout - 1)) && lens.contains(&timeout), "{lens:?}");
        assert_eq!(row(c, FaultClass::ReplySilence).detected, row(c, FaultClass::ReplySilence).injected);
    }
}

#[test]
fn the_driver_watchdog_never_trips_outside_the_reply_classes() {
    for c in campaigns() {
        for e in c.episodes.iter().filter(|e| !e.reply_path) {
            assert!(!e.driver_timed_out, "{:?} {} episode at {}: driver timed out", c.settings.law, e.fault, e.start);
        }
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
    // and the actuator target gets good replies and the damaged ones of the reply classes
    let actuator: Vec<_> = inputs.iter().filter(|(t, _)| *t == "actuator_frame").collect();
    let good = actuator.iter().filter(|(_, b)| decode_actuator(b).is_ok()).count();
    assert!(good > 0 && good < actuator.len(), "{good} of {} actuator seeds decode", actuator.len());
    let total: usize = inputs.iter().map(|(_, b)| b.len()).sum();
    assert!(total < 1 << 20, "seed corpus of {total} bytes");
}

/// Judged by action: every class shows the action its rule names (the safe current with the law off for as long
/// as a harmful fault lasts, a refusal, the driver's watchdog, or nothing), and the orbit is back within 5 % of the
/// no-fault run at the end. A disc channel swap, mid-run or from power-on, keeps the law off for as long as it
/// lasts (the cross-check), and a slow probe offset drift is seen by it before the offset is half the orbit.
#[test]
fn every_class_shows_the_action_its_rule_names() {
    for c in campaigns() {
        for r in &c.rows {
            assert_eq!(
                r.orbit_back,
                Some(true),
                "{:?} {}: orbit {} um at the end",
                c.settings.law,
                r.fault,
                r.radius_end_um
            );
            assert!(
                r.as_expected,
                "{:?} {}: expected {:?}, seen {:?} ({r:?})",
                c.settings.law, r.fault, r.expected, r.seen
            );
        }
        // what stays invisible is said, with the reason
        for class in
            [FaultClass::ProbeGainStep, FaultClass::ProbeGainDrift, FaultClass::ProbeOffsetDrift, FaultClass::CoilShort]
        {
            assert!(row(c, class).limitation.is_some() && c.table().contains(&class.name()));
        }
        assert!(!c.table().contains("NOT as expected"), "{}", c.table());
        for class in [FaultClass::ChannelSwap, FaultClass::ChannelSwapFromBoot, FaultClass::ProbeOffsetDrift] {
            let r = row(c, class);
            assert!(r.seen == Action::SafeCurrent && r.law_with_fault_periods == 0, "{:?} {r:?}", c.settings.law);
        }
        // the drift (1 mm/s, 0.1 um per period) is seen before the offset reaches half the ~83 um orbit
        let drift = c.episodes.iter().filter(|e| e.fault == FaultClass::ProbeOffsetDrift.name());
        let long = drift.max_by_key(|e| e.len).expect("two episodes");
        assert!(long.detection_delay_periods.is_some_and(|d| d <= 420), "{long:?}");
    }
}
