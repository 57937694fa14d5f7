//! One rig file: the `[sensors]`, `[actuator]` and `[controller]` sections beside the rotor. The merged rig
//! prints as a complete file that loads back to the identical rig; unknown keys and sections are refused naming
//! the key; the built-in rig's controller sections are the controller core's own defaults (what the firmware
//! runs before any design is uploaded).

use controller_core::actuator::ViscosityMap;
use controller_core::law::{LawGains, LawKind};
use controller_core::supervisor::SupervisorConfig;
use controller_core::ControllerConfig;
use rotor::spec::{RotorSpec, SpecError};

fn round_trip(spec: &RotorSpec) {
    let text = spec.to_toml();
    let back = RotorSpec::from_toml_overrides(&text).expect("the printed rig loads as an override file");
    assert_eq!(&back, spec, "override load of the printed rig");
    let full = RotorSpec::from_toml_full(&text).expect("the printed rig is a complete rig file");
    assert_eq!(&full, spec, "full load of the printed rig");
    assert_eq!(back.to_toml(), text, "printing is a fixed point");
}

#[test]
fn the_merged_rig_round_trips_for_the_default_and_modified_rigs() {
    round_trip(&RotorSpec::default());
    let overrides = [
        "[disc]\nnode = 44\n[sensors]\ndisc_probe_node = 44\n",
        "[bearings]\nkx_n_m = 2.0e6\nky_n_m = 3.0e6\n[controller]\nlaw = \"smc\"\nperiod_us = 200.0\n",
        "[sensors]\nprobe_noise_rms_m = 2.0e-6\nadc_bits = 12\n[actuator]\ni_max_a = 3.0\nk_mu_pa_s_per_a = 0.2\n",
        "[controller.gains]\nlimit_r_set_m = 6.5e-5\nfl_k1 = 123.456\n[controller.supervisor]\nrecovery_frames = 50\n",
    ];
    for o in overrides {
        let spec = RotorSpec::from_toml_overrides(o).unwrap_or_else(|e| panic!("{o}: {e}"));
        round_trip(&spec);
    }
}

#[test]
fn unknown_keys_and_sections_are_refused_naming_the_key() {
    for (text, key) in [
        ("[sensors]\nprobe_gain = 1.0\n", "probe_gain"),
        ("[actuator]\ncoil_ohms = 5.0\n", "coil_ohms"),
        ("[controller]\nlaw_name = \"fl\"\n", "law_name"),
        ("[controller.gains]\nfl_k3 = 1.0\n", "fl_k3"),
        ("[controller.supervisor]\nwatchdog = 3\n", "watchdog"),
        ("[observer]\ngain = 1.0\n", "observer"),
    ] {
        match RotorSpec::from_toml_overrides(text) {
            Err(SpecError::Parse(m)) => assert!(m.contains(key), "{text}: {m}"),
            other => panic!("{text}: expected a parse error naming `{key}`, got {other:?}"),
        }
    }
}

#[test]
fn bad_rig_values_name_their_field() {
    for (text, field) in [
        ("[controller]\nlaw = \"pid\"\n", "controller.law"),
        ("[controller]\nperiod_us = 0.5\n", "controller.period_us"),
        ("[controller]\nperiod_us = 100.5\n", "controller.period_us"),
        ("[controller.gains]\nonoff_low_m = 1.0\n", "controller.gains.onoff_low_m"),
        ("[actuator]\nsafe_current_a = 5.0\n", "actuator.safe_current_a"),
        ("[actuator]\nsafe_current_a = 0.1\n", "actuator.safe_current_a"),
        ("[sensors]\nadc_bits = 40\n", "sensors.adc_bits"),
        ("[sensors]\ndisc_probe_node = 82\n", "sensors.disc_probe_node"),
        ("[sensors]\nprobe_sensitivity_v_per_m = -1.0\n", "sensors.probe_sensitivity_v_per_m"),
    ] {
        match RotorSpec::from_toml_overrides(text) {
            Err(SpecError::Invalid { field: f, .. }) => assert_eq!(f, field, "{text}"),
            other => panic!("{text}: expected an invalid `{field}`, got {other:?}"),
        }
    }
}

#[test]
fn the_built_in_rig_is_the_cores_default_controller() {
    let spec = RotorSpec::default();
    let cfg = spec.controller.controller_config(&spec).unwrap();
    let core = ControllerConfig::default();
    assert_eq!(cfg.gains, LawGains::default());
    assert_eq!(cfg.map, ViscosityMap::default());
    assert_eq!(cfg.geom, core.geom);
    assert_eq!(cfg.law, LawKind::Passive);
    assert_eq!(cfg.supervisor, SupervisorConfig::default());
    assert_eq!(spec.controller.period_s(), 1e-4);
    // names and kinds: one map, both ways
    for k in LawKind::ALL {
        assert_eq!(LawKind::from_name(k.name()), Some(k));
    }
    assert_eq!(LawKind::from_name("FL"), None);
}
