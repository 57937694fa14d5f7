//! Bad rigs through the whole chain: generated rotor overrides (every bounded field at, just past and far past
//! its limits, non-finite, huge, tiny, of the wrong type; node indices, meshes, unknown keys) go through spec
//! validation, then, when accepted, through the `modal` analysis, a `simulate`-style time integration and the
//! reduced-model `fidelity` pipeline, in process.
//!
//! Measured: 0 panics, 0 stages over 60 s, every success finite and physically ranged, every refusal naming a
//! field (or flag). Accepted rigs run on a 20-element version of the default rotor so that the dense fidelity
//! reference (~6 s on the 80-element default) keeps the test within its CI budget.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::{Duration, Instant};

use rotor::analysis::LinearRotor;
use rotor::integrate::{Plant, SpeedProfile};
use rotor::spec::{run_limits, Bound, RotorSpec, FIELD_BOUNDS, MAX_ELEMENTS};
use toml::{Table, Value};

/// The default rotor's geometry on 20 elements (nodes at the nearest coarse positions).
const COARSE: &str = r#"
[shaft]
n_elements = 20
segments = [{first_element = 1, last_element = 1, diameter_mm = 14.0},
            {first_element = 2, last_element = 2, diameter_mm = 12.0},
            {first_element = 3, last_element = 17, diameter_mm = 10.0},
            {first_element = 18, last_element = 18, diameter_mm = 12.0},
            {first_element = 19, last_element = 20, diameter_mm = 14.0}]
[bearings]
nodes = [2, 19]
[foundation]
nodes = [2, 19]
[disc]
node = 13
[sfd]
node = 11
[unbalance]
node = 13
"#;
const COARSE_NODES: i64 = 21;

const STAGE_LIMIT: Duration = Duration::from_secs(60);

struct Rig {
    name: String,
    toml: String,
    /// The value is outside the field's documented range, so the spec must refuse it and name `field`.
    must_refuse: bool,
    field: String,
}

fn coarse() -> Table {
    toml::from_str(COARSE).unwrap()
}

/// `base` with `path` (dotted, `section.key`) set to `v`.
fn with(mut base: Table, path: &str, v: Value) -> Table {
    let (tables, key) = path.rsplit_once('.').unwrap();
    let mut t = &mut base;
    for section in tables.split('.') {
        t = t.entry(section).or_insert_with(|| Value::Table(Table::new())).as_table_mut().unwrap();
    }
    t.insert(key.into(), v);
    base
}

fn rig(name: String, table: &Table, must_refuse: bool, field: &str) -> Rig {
    Rig { name, toml: toml::to_string(table).unwrap(), must_refuse, field: field.into() }
}

/// Values of a continuous bound: `(value, inside the range)`.
fn float_samples(b: &Bound) -> Vec<(f64, bool)> {
    let span = (b.max - b.min).abs();
    let mut v = vec![
        b.min,
        b.max,
        b.min - 1e-6 * span,
        b.max + 1e-6 * span,
        b.max * 10.0 + 1.0,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        1e300,
        -1e300,
        1e-300,
        -1e-300,
        -1.0,
        0.0,
    ];
    if b.min > 0.0 {
        v.push(b.min / 10.0);
    }
    v.dedup_by(|a, b| a.to_bits() == b.to_bits());
    // the supervisor's limits are f32 in the core: judged as stored (-1e-300 is stored as -0, inside [0, max])
    let stored = |x: f64| if b.name.starts_with("controller.supervisor.") { f64::from(x as f32) } else { x };
    v.into_iter().map(|x| (x, b.contains(stored(x)))).collect()
}

fn wrong_types() -> Vec<(&'static str, Value)> {
    vec![
        ("string", Value::String("7".into())),
        ("bool", Value::Boolean(true)),
        ("array", Value::Array(vec![Value::Float(1.0)])),
        ("table", Value::Table(Table::new())),
    ]
}

fn generate() -> Vec<Rig> {
    let mut rigs = Vec::new();
    let counts = [
        "shaft.n_elements",
        "integration.steps_per_revolution",
        "integration.steady_window_revolutions",
        "sensors.adc_bits",
        "actuator.command_timeout_periods",
        "controller.supervisor.watchdog_periods",
        "controller.supervisor.max_missing_frames",
        "controller.supervisor.recovery_frames",
        "controller.supervisor.probe_stuck_frames",
        "controller.supervisor.current_window_periods",
        "controller.supervisor.resync_frames",
    ];
    for b in FIELD_BOUNDS {
        let path = b.name;
        if path.starts_with("shaft.segments") {
            for (v, inside) in float_samples(b) {
                let segs = Value::Array(vec![Value::Table(
                    [
                        ("first_element".to_string(), Value::Integer(1)),
                        ("last_element".to_string(), Value::Integer(20)),
                        ("diameter_mm".to_string(), Value::Float(v)),
                    ]
                    .into_iter()
                    .collect(),
                )]);
                rigs.push(rig(
                    format!("{path} = {v:e}"),
                    &with(coarse(), "shaft.segments", segs),
                    !inside,
                    "diameter_mm",
                ));
            }
            continue;
        }
        if counts.contains(&path) {
            let (lo, hi) = (b.min as i64, b.max as i64);
            for (v, inside) in
                [(lo, true), (hi, true), (lo - 1, false), (hi + 1, false), (-1, false), (i64::MAX, false)]
            {
                rigs.push(rig(format!("{path} = {v}"), &with(coarse(), path, Value::Integer(v)), !inside, path));
            }
            rigs.push(rig(format!("{path} = 1.5"), &with(coarse(), path, Value::Float(1.5)), true, path));
        } else {
            for (v, inside) in float_samples(b) {
                rigs.push(rig(format!("{path} = {v:e}"), &with(coarse(), path, Value::Float(v)), !inside, path));
            }
        }
        for (what, v) in wrong_types() {
            rigs.push(rig(format!("{path} = <{what}>"), &with(coarse(), path, v), true, path));
        }
    }
    // node indices
    for path in ["disc.node", "sfd.node", "unbalance.node"] {
        for v in [0, -1, COARSE_NODES + 1, 1_000_000_000] {
            rigs.push(rig(format!("{path} = {v}"), &with(coarse(), path, Value::Integer(v)), true, path));
        }
        rigs.push(rig(format!("{path} = 2.5"), &with(coarse(), path, Value::Float(2.5)), true, path));
        for v in [1, COARSE_NODES] {
            rigs.push(rig(format!("{path} = {v}"), &with(coarse(), path, Value::Integer(v)), false, path));
        }
    }
    for path in ["bearings.nodes", "foundation.nodes"] {
        let arr = |v: &[i64]| Value::Array(v.iter().map(|&n| Value::Integer(n)).collect());
        for v in [vec![0, 19], vec![2, COARSE_NODES + 1], vec![2, 2], vec![-3, 19]] {
            rigs.push(rig(format!("{path} = {v:?}"), &with(coarse(), path, arr(&v)), true, path));
        }
        rigs.push(rig(
            format!("{path} = [1, {COARSE_NODES}]"),
            &with(coarse(), path, arr(&[1, COARSE_NODES])),
            false,
            path,
        ));
        rigs.push(rig(
            format!("{path} = [\"a\"]"),
            &with(coarse(), path, Value::Array(vec![Value::String("a".into())])),
            true,
            path,
        ));
    }
    rigs.push(rig(
        "bearings.nodes = []".into(),
        &with(coarse(), "bearings.nodes", Value::Array(vec![])),
        true,
        "bearings.nodes",
    ));
    // meshes: element counts with matching segments and nodes, at and past the host-sim and reduced-model caps
    for n in [1i64, 2, reduced_model::MAX_ELEMENTS as i64 + 1, MAX_ELEMENTS as i64] {
        let last = n + 1;
        let mesh = format!(
            "[shaft]\nn_elements = {n}\nsegments = [{{first_element = 1, last_element = {n}, diameter_mm = 10.0}}]\n\
             [bearings]\nnodes = [1, {last}]\n[foundation]\nnodes = [1, {last}]\n[disc]\nnode = {d}\n[sfd]\nnode = {s}\n\
             [unbalance]\nnode = {d}\n",
            d = (n + 2) / 2 + 1,
            s = (n + 2) / 2
        );
        let t: Table = toml::from_str(&mesh).unwrap();
        rigs.push(rig(format!("mesh of {n} elements"), &t, false, "shaft.n_elements"));
    }
    // segment tables that do not cover the shaft
    let seg = |a: i64, b: i64| format!("{{first_element = {a}, last_element = {b}, diameter_mm = 10.0}}");
    for (what, segs) in [
        ("gap", format!("[{}, {}]", seg(1, 9), seg(11, 20))),
        ("overlap", format!("[{}, {}]", seg(1, 10), seg(10, 20))),
        ("short", format!("[{}]", seg(1, 19))),
        ("long", format!("[{}]", seg(1, 21))),
        ("reversed", format!("[{}]", seg(20, 1))),
        ("empty", "[]".to_string()),
    ] {
        let mut t = coarse();
        t.remove("shaft");
        let text = format!("{}\n[shaft]\nn_elements = 20\nsegments = {segs}\n", toml::to_string(&t).unwrap());
        rigs.push(Rig {
            name: format!("segments {what}"),
            toml: text,
            must_refuse: true,
            field: "shaft.segments".into(),
        });
    }
    // switches, strings and derived values restated wrongly
    for (path, v) in [
        ("shaft.shear_effects", Value::Boolean(true)),
        ("shaft.internal_damping", Value::Boolean(true)),
        ("shaft.beam_theory", Value::String("rayleigh".into())),
        ("meta.gravity", Value::Boolean(true)),
        ("shaft.n_nodes", Value::Integer(99)),
        ("shaft.element_length_m", Value::Float(0.5)),
        ("disc.mass_kg", Value::Float(1e300)),
        ("disc.polar_inertia_kg_m2", Value::Float(f64::NAN)),
        ("sfd.c0_ns_m", Value::Float(-1.0)),
        ("sfd.mean_diameter_m", Value::Float(1e-300)),
    ] {
        rigs.push(rig(format!("{path} = {v}"), &with(coarse(), path, v), true, path));
    }
    let no_bore = with(coarse(), "disc.bore_equals_local_shaft_diameter", Value::Boolean(false));
    rigs.push(rig("explicit bore missing".into(), &no_bore, true, "disc.bore_diameter_m"));
    // unknown keys and sections
    for section in
        ["shaft", "material", "disc", "bearings", "foundation", "sfd", "unbalance", "operation", "integration"]
    {
        let key = "densty_kg_m3";
        rigs.push(rig(
            format!("{section}.{key}"),
            &with(coarse(), &format!("{section}.{key}"), Value::Float(1.0)),
            true,
            key,
        ));
    }
    rigs.push(rig("unknown section".into(), &with(coarse(), "gearbox.ratio", Value::Float(2.0)), true, "gearbox"));
    // cross-field rules, each field inside its own range
    for (name, text, field) in [
        ("clearance vs radius", "[sfd]\nclearance_m = 0.004\nradius_m = 0.02\n", "sfd.clearance_m"),
        ("film damping", "[sfd]\nclearance_m = 1e-5\nlength_m = 0.05\n", "sfd.clearance_m"),
        ("land vs diameter", "[sfd]\nlength_m = 0.2\nradius_m = 0.05\n", "sfd.length_m"),
        ("unbalance eccentricity", "[unbalance]\nmass_radius_kg_m = 0.5\n", "unbalance.mass_radius_kg_m"),
        ("disc vs shaft", "[disc]\nouter_diameter_m = 4.0\n", "disc.outer_diameter_m"),
        ("disc vs bore", "[disc]\nouter_diameter_m = 0.006\n", "disc.outer_diameter_m"),
    ] {
        let mut t = coarse();
        let over: Table = toml::from_str(text).unwrap();
        for (s, v) in over {
            for (k, x) in v.as_table().unwrap() {
                t = with(t, &format!("{s}.{k}"), x.clone());
            }
        }
        rigs.push(rig(name.into(), &t, true, field));
    }
    // combinations: three fields at once, each drawn log-uniformly inside its own range (deterministic)
    let mut rng = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 11) as f64 / (1u64 << 53) as f64
    };
    let free: Vec<&Bound> =
        FIELD_BOUNDS.iter().filter(|b| !b.name.contains('[') && !counts.contains(&b.name)).collect();
    for k in 0..60 {
        let mut t = coarse();
        let mut name = format!("combination {k}:");
        for _ in 0..3 {
            let b = free[(next() * free.len() as f64) as usize % free.len()];
            let lo = if b.min > 0.0 { b.min } else { b.max * 1e-6 };
            let v = if b.min < 0.0 { b.min + next() * (b.max - b.min) } else { lo * (b.max / lo).powf(next()) };
            name += &format!(" {} = {v:e}", b.name);
            t = with(t, b.name, Value::Float(v));
        }
        rigs.push(rig(name, &t, false, ""));
    }
    // the issue's examples on the 80-element default rotor (all refused by validation now)
    for (text, field) in [
        ("[sfd]\nclearance_m = 1e-9", "sfd.clearance_m"),
        ("[material]\ndensity_kg_m3 = 1e300", "material.density_kg_m3"),
        ("[material]\ndensity_kg_m3 = 1e-30", "material.density_kg_m3"),
        ("[bearings]\ncy_ns_m = 1e300", "bearings.cy_ns_m"),
        ("[bearings]\ncx_ns_m = 1e300", "bearings.cx_ns_m"),
        ("[material]\nyoungs_modulus_pa = 1e-300", "material.youngs_modulus_pa"),
        ("[unbalance]\nphase_rad = 1e20", "unbalance.phase_rad"),
    ] {
        rigs.push(Rig {
            name: format!("default + {text:?}"),
            toml: text.into(),
            must_refuse: true,
            field: field.into(),
        });
    }
    rigs
}

/// Whether an error message names `field` (its full path or, for TOML type errors, its key) in backticks or as
/// `section.key = `.
fn names(msg: &str, field: &str) -> bool {
    let key = field.rsplit('.').next().unwrap_or(field);
    msg.contains(field) || msg.contains(&format!("`{key}`")) || msg.contains(&format!(".{key}"))
}

/// Any field or flag named in backticks (what a refusal of a valid-looking rig must give).
fn names_any(msg: &str) -> bool {
    let known = FIELD_BOUNDS.iter().map(|b| b.name.split('[').next().unwrap_or(b.name));
    msg.contains("`--")
        || known
            .chain(["shaft.n_elements", "bearings.", "sfd.", "disc.", "unbalance.", "foundation."])
            .any(|k| msg.contains(k))
}

#[derive(Default)]
struct Tally {
    rigs: usize,
    refused: usize,
    accepted: usize,
    stage_runs: usize,
    failures: Vec<String>,
    slowest: (f64, String),
}

impl Tally {
    fn stage<T>(&mut self, what: &str, rig: &str, f: impl FnOnce() -> T) -> Option<T> {
        self.stage_runs += 1;
        let t0 = Instant::now();
        let r = catch_unwind(AssertUnwindSafe(f));
        let dt = t0.elapsed();
        if dt.as_secs_f64() > self.slowest.0 {
            self.slowest = (dt.as_secs_f64(), format!("{what} on {rig}"));
        }
        if dt > STAGE_LIMIT {
            self.failures.push(format!("{rig}: {what} took {dt:?}"));
        }
        match r {
            Ok(v) => Some(v),
            Err(_) => {
                self.failures.push(format!("{rig}: {what} PANICKED"));
                None
            }
        }
    }
    fn fail(&mut self, m: String) {
        self.failures.push(m);
    }
}

fn modal_ok(spec: &RotorSpec) -> Result<(), String> {
    let rotor = LinearRotor::new(spec, Some(spec.sfd.mu_f_pa_s)).map_err(|e| e.to_string())?;
    let n = 8.min(rotor.ndof());
    let res = rotor.damped_modes_rpm(spec.operation.speed_rpm, n).map_err(|e| e.to_string())?;
    for m in &res.modes {
        // a real rotor's modes lie between a slow pendulum on soft mounts and the FE mesh's axial-bending limit
        // (the damped frequency of a mode near critical damping may be tiny: the natural frequency may not)
        // A real (overdamped) pole decays at c/m: the validator's film-damping cap (1e7 N s/m) on a journal node of
        // ~0.1 kg allows 1e8 1/s, i.e. ~2e7 Hz; only an oscillating mode is held to the mesh's 1e7 Hz.
        let f = m.natural_freq_hz;
        let f_max = if m.damping_ratio > 0.999 { 1e9 } else { 1e7 };
        if !(f.is_finite() && f > 1e-3 && f < f_max && m.freq_hz.is_finite() && m.freq_hz >= 0.0) {
            return Err(format!("SILENT NONSENSE: mode {} at {} Hz (natural {f} Hz)", m.index, m.freq_hz));
        }
        if !(m.damping_ratio.is_finite() && m.damping_ratio > -1e-6 && m.damping_ratio <= 1.0) {
            return Err(format!("SILENT NONSENSE: mode {} damping ratio {}", m.index, m.damping_ratio));
        }
    }
    Ok(())
}

/// What `simulate` does with the spec's speed and steps: start on the linear steady state, integrate up to two
/// revolutions (at most 2000 steps), check the orbit.
fn simulate_ok(spec: &RotorSpec) -> Result<(), String> {
    let rpm = if run_limits::RUN_RPM.contains(spec.operation.speed_rpm) { spec.operation.speed_rpm } else { 1000.0 };
    let dt = 60.0 / rpm / spec.integration.steps_per_revolution as f64;
    if dt < run_limits::MIN_STEP_S {
        // what the CLI refuses, naming integration.steps_per_revolution
        return Err("`integration.steps_per_revolution`: step below the minimum".into());
    }
    let explain = |e: rotor::integrate::PlantError| format!("{e}; {}", rotor::integrate::plant_failure_hint(spec, &e));
    let mu = spec.sfd.mu_f_pa_s;
    let mut plant = Plant::new(spec, SpeedProfile::constant_rpm(rpm).map_err(explain)?).map_err(explain)?;
    plant.start_from_linear_steady_state(mu).map_err(explain)?;
    let steps = (2 * spec.integration.steps_per_revolution).min(2000);
    for _ in 0..steps {
        plant.advance(dt, mu).map_err(explain)?;
    }
    let d = plant.disc_xy_m();
    let r = d[0].hypot(d[1]);
    let e = plant.damper_eccentricity();
    if !(r.is_finite() && r < 1.0 && e.is_finite() && (0.0..1.0).contains(&e)) {
        return Err(format!("SILENT NONSENSE: disc radius {r} m, damper eccentricity {e}"));
    }
    Ok(())
}

fn fidelity_ok(spec: &RotorSpec) -> Result<(), String> {
    let p = reduced_model::run(spec, None).map_err(|e| e.to_string())?;
    let r = &p.report;
    let finite = r.freq_error_max_pct.iter().chain(&r.reduced_freqs_hz).all(|v| v.is_finite())
        && r.frf_error_max_pct.is_finite()
        && r.orbit_error_pct.is_finite()
        && r.orbit_full_m.is_finite()
        && r.reduced_freqs_hz.iter().all(|&f| f > 0.0)
        && (0.0..1.0).contains(&r.observer_spectral_radius);
    if !finite {
        return Err(format!("SILENT NONSENSE: fidelity report {}", r.to_json()));
    }
    Ok(())
}

#[test]
fn generated_bad_rigs_never_panic_hang_or_pass_silently() {
    let t0 = Instant::now();
    let rigs = generate();
    assert!(rigs.len() >= 400, "only {} rigs generated", rigs.len());
    let mut t = Tally::default();
    for rig in &rigs {
        t.rigs += 1;
        let parsed = t.stage("validate", &rig.name, || RotorSpec::from_toml_overrides(&rig.toml));
        let Some(parsed) = parsed else { continue };
        let spec = match parsed {
            Err(e) => {
                t.refused += 1;
                let msg = e.to_string();
                let ok = if rig.must_refuse { names(&msg, &rig.field) } else { names_any(&msg) };
                if !ok {
                    t.fail(format!("{}: refusal does not name `{}`: {msg}", rig.name, rig.field));
                }
                continue;
            }
            Ok(s) => s,
        };
        if rig.must_refuse {
            t.fail(format!("{}: out-of-range value ACCEPTED", rig.name));
            continue;
        }
        t.accepted += 1;
        for (what, run) in [
            ("modal", modal_ok as fn(&RotorSpec) -> Result<(), String>),
            ("simulate", simulate_ok),
            ("fidelity", fidelity_ok),
        ] {
            if let Some(Err(msg)) = t.stage(what, &rig.name, || run(&spec)) {
                if msg.starts_with("SILENT NONSENSE") || !names_any(&msg) {
                    t.fail(format!("{}: {what}: {msg}", rig.name));
                } else {
                    println!("{}: {what} refused: {msg}", rig.name);
                }
            }
        }
    }
    println!(
        "{} rigs ({} refused by validation, {} accepted and run), {} stage runs, slowest {:.2} s ({}), total {:.1} s",
        t.rigs,
        t.refused,
        t.accepted,
        t.stage_runs,
        t.slowest.0,
        t.slowest.1,
        t0.elapsed().as_secs_f64()
    );
    assert!(t.failures.is_empty(), "{} failures:\n{}", t.failures.len(), t.failures.join("\n"));
    // the generator must exercise the full chain, not only the validator
    assert!(t.accepted >= 40, "only {} rigs reached the analyses", t.accepted);
}
