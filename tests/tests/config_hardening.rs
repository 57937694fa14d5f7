//! Config hardening: a table of bad rotor, actuator, sensor, loop and controller configurations. Each must be
//! refused with an error whose message names the offending field, and none may panic.
//!
//! Rotor configs go through `rotor::spec` (partial TOML merged over the default, or a complete file for the
//! missing-section cases); the plant-side actuator and sensor settings through their serde types and `validate`;
//! the controller-side parameters through the core's own checked constructors.

use std::panic::{catch_unwind, AssertUnwindSafe};

use controller_core::actuator::ViscosityMap;
use controller_core::damper::SfdGeometry;
use controller_core::fuzzy::{TsModel, TsModelData};
use controller_core::model::{ReducedModel, ReducedModelData};
use controller_core::supervisor::SupervisorConfig;
use controller_core::ControllerConfig;
use rotor::spec::{RotorSpec, SpecError, DEFAULT_TOML};

/// Where a bad config enters.
enum Source {
    /// Partial TOML merged over the default rotor.
    RotorOverride(&'static str),
    /// The default rotor file with one whole `[section]` removed.
    RotorWithout(&'static str),
    /// The rig's `[actuator]` section (`rotor::rig::ActuatorSettings`), merged over the built-in rig.
    Actuator(&'static str),
    /// The rig's `[sensors]` section, merged over the built-in rig.
    Sensors(&'static str),
    /// A controller-side parameter set built in code (the firmware receives these as data).
    Core(fn() -> Result<(), String>),
}

struct Case {
    name: &'static str,
    source: Source,
    /// The field the error message must name.
    field: &'static str,
}

const fn case(name: &'static str, source: Source, field: &'static str) -> Case {
    Case { name, source, field }
}

/// The default rotor TOML without the table `[section]` (up to the next top-level table).
fn without_section(section: &str) -> String {
    let mut out = String::new();
    let mut skipping = false;
    for line in DEFAULT_TOML.lines() {
        let t = line.trim_start();
        if t.starts_with('[') {
            let name = t.trim_start_matches('[').split([']', '.']).next().unwrap_or("");
            skipping = name.trim() == section;
        }
        if !skipping {
            out.push_str(line);
            out.push('\n');
        }
    }
    out
}

fn spec_message(r: Result<RotorSpec, SpecError>) -> Result<(), String> {
    r.map(|_| ()).map_err(|e| e.to_string())
}

fn run(source: &Source) -> Result<(), String> {
    match source {
        Source::RotorOverride(t) => spec_message(RotorSpec::from_toml_overrides(t)),
        Source::RotorWithout(s) => spec_message(RotorSpec::from_toml_full(&without_section(s))),
        // the plant-side settings are sections of the rig file
        Source::Actuator(t) => spec_message(RotorSpec::from_toml_overrides(&format!("[actuator]\n{t}"))),
        Source::Sensors(t) => spec_message(RotorSpec::from_toml_overrides(&format!("[sensors]\n{t}"))),
        Source::Core(f) => f(),
    }
}

fn map_with(f: impl FnOnce(&mut ViscosityMap)) -> Result<(), String> {
    let mut m = ViscosityMap::default();
    f(&mut m);
    m.validate().map_err(|e| e.to_string())
}

fn geometry_with(f: impl FnOnce(&mut SfdGeometry)) -> Result<(), String> {
    let mut g = SfdGeometry::PAPER;
    f(&mut g);
    g.validate().map_err(|e| e.to_string())
}

/// A small, otherwise valid reduced model (3 states) with one entry spoiled.
fn model_with(f: impl FnOnce(&mut ReducedModelData<3>)) -> Result<(), String> {
    let mut d = ReducedModelData::<3>::zeroed();
    d.period_s = 1e-4;
    d.design_speed_rad_s = 104.7;
    f(&mut d);
    ReducedModel::from_data(&d).map(|_| ()).map_err(|e| e.to_string())
}

/// The controller's whole configuration (what a config frame or the firmware's build carries), one value spoiled.
fn controller_with(f: impl FnOnce(&mut ControllerConfig)) -> Result<(), String> {
    let mut c = ControllerConfig::default();
    f(&mut c);
    c.validate().map_err(|e| e.to_string())
}

fn supervisor_with(f: impl FnOnce(&mut SupervisorConfig)) -> Result<(), String> {
    controller_with(|c| f(&mut c.supervisor))
}

fn ts_with(f: impl FnOnce(&mut TsModelData<2>)) -> Result<(), String> {
    let mut d = TsModelData::<2>::zeroed();
    d.br.sigma = [0.1; 2];
    d.bt.sigma = [0.1; 2];
    f(&mut d);
    TsModel::from_data(&d).map(|_| ()).map_err(|e| e.to_string())
}

fn cases() -> Vec<Case> {
    use Source::*;
    vec![
        // rotor: wrong types
        case("length as string", RotorOverride("[shaft]\nlength_m = \"0.8\""), "length_m"),
        case("negative element count", RotorOverride("[shaft]\nn_elements = -5"), "n_elements"),
        case("node as float", RotorOverride("[disc]\nnode = 48.5"), "node"),
        case("bearing nodes not a list", RotorOverride("[bearings]\nnodes = 6"), "nodes"),
        case("misspelt key", RotorOverride("[sfd]\nclearence_m = 1e-3"), "clearence_m"),
        // rotor: missing sections
        case("no [sfd] section", RotorWithout("sfd"), "sfd"),
        case("no [shaft] section", RotorWithout("shaft"), "shaft"),
        case("no [bearings] section", RotorWithout("bearings"), "bearings"),
        // rotor: units and ranges
        case("negative shaft length", RotorOverride("[shaft]\nlength_m = -0.8"), "shaft.length_m"),
        case("zero elements", RotorOverride("[shaft]\nn_elements = 0"), "shaft.n_elements"),
        case(
            "segment gap",
            RotorOverride(
                "[shaft]\nn_elements = 4\nsegments = [{first_element = 1, last_element = 1, diameter_mm = 10.0}, \
             {first_element = 3, last_element = 4, diameter_mm = 10.0}]\n[disc]\nnode = 3\n[bearings]\nnodes = [1, 5]\n\
             [foundation]\nnodes = [1, 5]\n[sfd]\nnode = 2\n[unbalance]\nnode = 3",
            ),
            "shaft.segments[1].first_element",
        ),
        case(
            "zero segment diameter",
            RotorOverride("[shaft]\nsegments = [{first_element = 1, last_element = 80, diameter_mm = 0.0}]"),
            "shaft.segments[0].diameter_mm",
        ),
        case("Poisson ratio above 0.5", RotorOverride("[material]\npoisson_ratio = 0.7"), "material.poisson_ratio"),
        case(
            "infinite Young's modulus",
            RotorOverride("[material]\nyoungs_modulus_pa = inf"),
            "material.youngs_modulus_pa",
        ),
        case("zero disc thickness", RotorOverride("[disc]\nthickness_m = 0.0"), "disc.thickness_m"),
        case("damper fluid viscosity negative", RotorOverride("[sfd]\nmu_f_pa_s = -0.1"), "sfd.mu_f_pa_s"),
        case("negative bearing damping", RotorOverride("[bearings]\ncx_ns_m = -10.0"), "bearings.cx_ns_m"),
        case("NaN bearing stiffness", RotorOverride("[bearings]\nky_n_m = nan"), "bearings.ky_n_m"),
        case(
            "negative foundation stiffness",
            RotorOverride("[foundation]\nknb_x_n_m3 = -1e9"),
            "foundation.knb_x_n_m3",
        ),
        case("NaN unbalance phase", RotorOverride("[unbalance]\nphase_rad = nan"), "unbalance.phase_rad"),
        case("negative speed", RotorOverride("[operation]\nspeed_rpm = -100.0"), "operation.speed_rpm"),
        case(
            "too few steps per revolution",
            RotorOverride("[integration]\nsteps_per_revolution = 2"),
            "integration.steps_per_revolution",
        ),
        // rotor: nodes out of range
        case("disc node 0", RotorOverride("[disc]\nnode = 0"), "disc.node"),
        case("disc node past the end", RotorOverride("[disc]\nnode = 82"), "disc.node"),
        case("bearing node past the end", RotorOverride("[bearings]\nnodes = [6, 200]"), "bearings.nodes[1]"),
        case("no bearings", RotorOverride("[bearings]\nnodes = []"), "bearings.nodes"),
        case("damper node past the end", RotorOverride("[sfd]\nnode = 90"), "sfd.node"),
        case("unbalance node 0", RotorOverride("[unbalance]\nnode = 0"), "unbalance.node"),
        // rotor: clearances and damper geometry
        case("zero clearance", RotorOverride("[sfd]\nclearance_m = 0.0"), "sfd.clearance_m"),
        case("negative clearance", RotorOverride("[sfd]\nclearance_m = -1e-3"), "sfd.clearance_m"),
        case("NaN clearance", RotorOverride("[sfd]\nclearance_m = nan"), "sfd.clearance_m"),
        case("NaN damper radius", RotorOverride("[sfd]\nradius_m = nan"), "sfd.radius_m"),
        case("clearance larger than the journal radius", RotorOverride("[sfd]\nclearance_m = 0.05"), "sfd.clearance_m"),
        case("damper longer than the shaft", RotorOverride("[sfd]\nlength_m = 5.0"), "sfd.length_m"),
        case("stale derived damping", RotorOverride("[sfd]\nclearance_m = 2e-3\nc0_ns_m = 1.0"), "sfd.c0_ns_m"),
        // plant-side actuator and sensors
        case("zero current limit", Actuator("i_max_a = 0.0"), "actuator.i_max_a"),
        case("negative viscosity gain", Actuator("k_mu_pa_s_per_a = -0.25"), "actuator.k_mu_pa_s_per_a"),
        case("NaN coil lag", Actuator("coil_lag_s = nan"), "actuator.coil_lag_s"),
        case("current limit as string", Actuator("i_max_a = \"2 A\""), "i_max_a"),
        case("unknown actuator key", Actuator("i_max = 2.0"), "i_max"),
        case("ADC with 40 bits", Sensors("adc_bits = 40"), "sensors.adc_bits"),
        case("zero probe range", Sensors("probe_range_m = 0.0"), "sensors.probe_range_m"),
        case("negative probe noise", Sensors("probe_noise_rms_m = -1e-6"), "sensors.probe_noise_rms_m"),
        // controller side
        case("core: NaN current limit", Core(|| map_with(|m| m.i_max_a = f32::NAN)), "i_max_a"),
        case("core: zero viscosity gain", Core(|| map_with(|m| m.k_mu_pa_s_per_a = 0.0)), "k_mu_pa_s_per_a"),
        case("core: negative field-off viscosity", Core(|| map_with(|m| m.mu_f_pa_s = -0.061)), "mu_f_pa_s"),
        case("core: zero clearance", Core(|| geometry_with(|g| g.clearance_m = 0.0)), "clearance_m"),
        case("core: infinite damper length", Core(|| geometry_with(|g| g.length_m = f32::INFINITY)), "length_m"),
        case("core: model period zero", Core(|| model_with(|d| d.period_s = 0.0)), "period_s"),
        case("core: NaN in observer gain", Core(|| model_with(|d| d.l_gain[1][2] = f32::NAN)), "l_gain"),
        case(
            "core: infinite design speed",
            Core(|| model_with(|d| d.design_speed_rad_s = f32::INFINITY)),
            "design_speed_rad_s",
        ),
        case("core: safe current above I_max", Core(|| supervisor_with(|s| s.safe_current_a = 2.5)), "safe_current_a"),
        case("core: negative safe current", Core(|| supervisor_with(|s| s.safe_current_a = -1.0)), "safe_current_a"),
        case("core: watchdog of 0 periods", Core(|| supervisor_with(|s| s.watchdog_periods = 0)), "watchdog_periods"),
        case("core: NaN probe range", Core(|| supervisor_with(|s| s.probe_range_m = f32::NAN)), "probe_range_m"),
        case("core: zero speed limit", Core(|| supervisor_with(|s| s.speed_max_rad_s = 0.0)), "speed_max_rad_s"),
        case("core: NaN FL gain", Core(|| controller_with(|c| c.gains.fl_k1 = f32::NAN)), "fl_k1"),
        case("core: negative SMC switching gain", Core(|| controller_with(|c| c.gains.smc_eta = -2.41)), "smc_eta"),
        case("core: zero authority floor", Core(|| controller_with(|c| c.gains.y_q_min = 0.0)), "y_q_min"),
        case(
            "core: on-off thresholds crossed",
            Core(|| controller_with(|c| (c.gains.onoff_low_m, c.gains.onoff_high_m) = (60e-6, 50e-6))),
            "onoff_low_m",
        ),
        case("core: zero TS width", Core(|| ts_with(|d| d.bt.sigma[1] = 0.0)), "bt.sigma"),
        case("core: NaN TS slope", Core(|| ts_with(|d| d.br.slope[0] = f32::NAN)), "br.slope"),
    ]
}

#[test]
fn every_bad_config_is_refused_naming_its_field_and_none_panics() {
    let cases = cases();
    assert!(cases.len() >= 20);
    let mut failures = Vec::new();
    for c in &cases {
        match catch_unwind(AssertUnwindSafe(|| run(&c.source))) {
            Err(_) => failures.push(format!("{}: panicked", c.name)),
            Ok(Ok(())) => failures.push(format!("{}: accepted", c.name)),
            Ok(Err(msg)) if !msg.contains(c.field) => {
                failures.push(format!("{}: error does not name `{}`: {msg}", c.name, c.field))
            }
            Ok(Err(msg)) => eprintln!("{:<40} {:<36} {}", c.name, c.field, msg.replace('\n', " | ")),
        }
    }
    assert!(failures.is_empty(), "{} of {} cases wrong:\n{}", failures.len(), cases.len(), failures.join("\n"));
}

#[test]
fn the_good_configs_of_the_table_are_accepted() {
    // The table's sources would be vacuous if the unspoiled configs were refused too.
    assert!(RotorSpec::from_toml_overrides("").is_ok());
    assert!(RotorSpec::from_toml_full(DEFAULT_TOML).is_ok());
    assert!(run(&Source::Actuator("i_max_a = 2.0")).is_ok());
    assert!(run(&Source::Sensors("adc_bits = 16")).is_ok());
    assert!(map_with(|_| ()).is_ok());
    assert!(geometry_with(|_| ()).is_ok());
    assert!(model_with(|_| ()).is_ok());
    assert!(ts_with(|_| ()).is_ok());
    assert!(controller_with(|_| ()).is_ok());
    // the section filter removes exactly one section
    let no_sfd = without_section("sfd");
    assert!(!no_sfd.contains("[sfd]") && no_sfd.contains("[unbalance]") && no_sfd.contains("[foundation]"));
}
