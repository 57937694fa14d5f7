//! Rotor specification: the serde mirror of `rotor-default.toml`, partial TOML overrides and validation.
//!
//! The default rotor (the paper's Table 2 plus the shaft layout the paper does not give) is compiled in, so every
//! analysis runs without a config file. A user file overrides any subset: it is merged key by key over the default
//! (tables merge recursively, arrays such as `shaft.segments` or `bearings.nodes` replace the default array whole).
//! Unknown keys are rejected so a typo cannot silently fall back to the default.
//!
//! Some keys of the default are derived values kept for cross-checking (`shaft.n_nodes`, `shaft.element_length_m`,
//! `disc.mass_kg`, the disc inertias, `sfd.mean_diameter_m`, `sfd.c0_ns_m`). They are checked against the primary
//! values when present; an override that does not restate them drops them, so changing `disc.thickness_m` alone does
//! not trip a stale `disc.mass_kg`.
//!
//! Node and element numbers are 1-based, as in the paper and the CLI.
//!
//! Element lists, as ROSS takes them: the discs are one `[disc]` table or several `[[discs]]` entries (each with
//! the keys of `[disc]`), the supports one `[bearings]` table (one set of coefficients at `nodes`) or several
//! `[[bearings]]` entries (`node`, `kx_n_m`, `ky_n_m`, `cx_ns_m`, `cy_ns_m` each). A one-entry list is the single
//! table exactly. The controller reads one disc probe pair: at `sensors.disc_probe_node` when given, else at the
//! first disc (the `[disc]` table or the first `[[discs]]` entry); charts draw and label that first disc.

use serde::{Deserialize, Serialize};

pub use crate::bounds::*;
use crate::rig::PERIOD_US_RANGE;
pub use crate::rig::{ActuatorSettings, ControllerSpec, SensorSettings, SupervisorLimits};
use controller_core::damper::SfdGeometry;
use controller_core::law::{LawKind, SpeedSchedule};
use controller_core::supervisor::SupervisorConfig;
use controller_core::ControllerConfig;

/// The compiled-in default rotor, a verbatim copy of the project's `rotor-default.toml`.
pub const DEFAULT_TOML: &str = include_str!("../rotor-default.toml");

/// Relative tolerance for derived values restated in the spec (the default file gives them to ~16 digits).
const DERIVED_RTOL: f64 = 1e-9;

/// Descriptive metadata of the default file; only `gravity` has a meaning for the model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Meta {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dof_order_per_node: Option<Vec<String>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotation_convention: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub equation: Option<String>,
    /// Gravity is not modelled (the rotor is horizontal-free in the paper); must be false.
    #[serde(default)]
    pub gravity: bool,
}

/// One run of shaft elements with a common outer diameter (solid circular section).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Segment {
    /// First element of the run, 1-based.
    pub first_element: usize,
    /// Last element of the run, 1-based, inclusive.
    pub last_element: usize,
    pub diameter_mm: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Shaft {
    pub length_m: f64,
    /// Number of equal-length beam elements; the model has `n_elements + 1` nodes.
    pub n_elements: usize,
    /// Derived: `n_elements + 1` (checked when given).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub n_nodes: Option<usize>,
    /// Derived: `length_m / n_elements` (checked when given).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub element_length_m: Option<f64>,
    /// `"euler-bernoulli"` (the default) or `"timoshenko"` (shear deformation with the solid circular section's
    /// shear coefficient `6 (1 + nu) / (7 + 6 nu)` and `material.shear_modulus_pa`, rotary inertia as below).
    #[serde(default = "default_beam_theory")]
    pub beam_theory: String,
    /// Shear deformation: true only with `beam_theory = "timoshenko"` (which implies it).
    #[serde(default)]
    pub shear_effects: bool,
    /// Rotary inertia of the shaft sections (consistent rotary-inertia matrix).
    #[serde(default = "default_true")]
    pub rotary_inertia: bool,
    /// Gyroscopic matrix of the shaft sections and the disc.
    #[serde(default = "default_true")]
    pub gyroscopic: bool,
    /// Internal (rotating) damping is not implemented; must be false.
    #[serde(default)]
    pub internal_damping: bool,
    pub segments: Vec<Segment>,
}

fn default_beam_theory() -> String {
    "euler-bernoulli".into()
}
fn default_true() -> bool {
    true
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    pub density_kg_m3: f64,
    pub youngs_modulus_pa: f64,
    /// The shear stiffness of Timoshenko elements (not used by Euler-Bernoulli ones).
    pub shear_modulus_pa: f64,
    pub poisson_ratio: f64,
}

/// Rigid annular disc (hollow cylinder) at one node.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Disc {
    pub node: usize,
    pub outer_diameter_m: f64,
    pub thickness_m: f64,
    pub density_kg_m3: f64,
    /// When true the bore is the local shaft diameter at `node`; otherwise `bore_diameter_m` is used.
    #[serde(default = "default_true")]
    pub bore_equals_local_shaft_diameter: bool,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bore_diameter_m: Option<f64>,
    /// Derived (checked when given).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass_kg: Option<f64>,
    /// Derived (checked when given): `m (3 (ro^2 + ri^2) + t^2) / 12`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub diametral_inertia_kg_m2: Option<f64>,
    /// Derived (checked when given): `m (ro^2 + ri^2) / 2`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polar_inertia_kg_m2: Option<f64>,
}

/// Linear isotropic-in-type, orthotropic-in-value bearings, the same at every listed node (the `[bearings]` form).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bearings {
    pub nodes: Vec<usize>,
    pub kx_n_m: f64,
    pub ky_n_m: f64,
    pub cx_ns_m: f64,
    pub cy_ns_m: f64,
}

/// One linear bearing with its own coefficients (an entry of the `[[bearings]]` form).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bearing {
    pub node: usize,
    pub kx_n_m: f64,
    pub ky_n_m: f64,
    pub cx_ns_m: f64,
    pub cy_ns_m: f64,
}

/// The supports: `[bearings]` (one set of coefficients at several nodes, the original form) or `[[bearings]]`
/// (one entry per bearing, each with its own node and coefficients, as ROSS lists bearing elements).
#[derive(Debug, Clone, PartialEq)]
pub enum BearingSet {
    Shared(Bearings),
    List(Vec<Bearing>),
}

impl BearingSet {
    /// Every bearing with its own coefficients, in the order of the file.
    pub fn each(&self) -> Vec<Bearing> {
        match self {
            BearingSet::Shared(b) => b
                .nodes
                .iter()
                .map(|&node| Bearing {
                    node,
                    kx_n_m: b.kx_n_m,
                    ky_n_m: b.ky_n_m,
                    cx_ns_m: b.cx_ns_m,
                    cy_ns_m: b.cy_ns_m,
                })
                .collect(),
            BearingSet::List(v) => v.clone(),
        }
    }

    /// The nodes of the bearings, in the order of the file.
    pub fn nodes(&self) -> Vec<usize> {
        self.each().iter().map(|b| b.node).collect()
    }

    /// The spec path of coefficient `key` of bearing `i`, as an error message or a hint names it.
    pub fn field(&self, i: usize, key: &str) -> String {
        match self {
            BearingSet::Shared(_) => format!("bearings.{key}"),
            BearingSet::List(_) => format!("bearings[{i}].{key}"),
        }
    }

    /// The spec path of the node of bearing `i`.
    fn node_field(&self, i: usize) -> String {
        match self {
            BearingSet::Shared(_) => format!("bearings.nodes[{i}]"),
            BearingSet::List(_) => format!("bearings[{i}].node"),
        }
    }
}

impl Serialize for BearingSet {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            BearingSet::Shared(b) => b.serialize(s),
            BearingSet::List(v) => v.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for BearingSet {
    // by hand rather than `untagged`, so that an unknown key or a bad type inside either form keeps the parser's
    // message naming it
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Form;
        impl<'de> serde::de::Visitor<'de> for Form {
            type Value = BearingSet;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a [bearings] table or a list of [[bearings]] entries")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, a: A) -> Result<BearingSet, A::Error> {
                Bearings::deserialize(serde::de::value::MapAccessDeserializer::new(a)).map(BearingSet::Shared)
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, a: A) -> Result<BearingSet, A::Error> {
                Vec::<Bearing>::deserialize(serde::de::value::SeqAccessDeserializer::new(a)).map(BearingSet::List)
            }
        }
        d.deserialize_any(Form)
    }
}

/// Cubic (restoring) foundation stiffness in parallel with the linear bearings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Foundation {
    pub nodes: Vec<usize>,
    pub knb_x_n_m3: f64,
    pub knb_y_n_m3: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force_law: Option<String>,
}

/// Magnetorheological squeeze-film damper (short-bearing pi-film).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sfd {
    pub node: usize,
    pub length_m: f64,
    pub clearance_m: f64,
    /// Derived: `2 radius_m` (checked when given).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean_diameter_m: Option<f64>,
    pub radius_m: f64,
    /// Zero-field (base) viscosity of the MR fluid.
    pub mu_f_pa_s: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    /// Derived: small-motion damping `pi mu_f R L^3 / (2 c^3)` (checked when given).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c0_ns_m: Option<f64>,
}

impl Sfd {
    /// Small-motion (centred, eps -> 0) damping coefficient of the pi-film at viscosity `mu_pa_s`.
    pub fn small_motion_damping_ns_m(&self, mu_pa_s: f64) -> f64 {
        self.geometry().centred_damping_ns_m(mu_pa_s)
    }

    /// The land geometry as the film model takes it (unchecked: [`RotorSpec::validate`] checks the ranges).
    pub fn geometry(&self) -> crate::sfd::SfdGeometry {
        crate::sfd::SfdGeometry { radius_m: self.radius_m, length_m: self.length_m, clearance_m: self.clearance_m }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Unbalance {
    pub node: usize,
    pub mass_radius_kg_m: f64,
    pub phase_rad: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force: Option<String>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Operation {
    pub speed_rpm: f64,
}

impl Operation {
    pub fn speed_rad_s(&self) -> f64 {
        rpm_to_rad_s(self.speed_rpm)
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Integration {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scheme: Option<String>,
    pub steps_per_revolution: usize,
    pub steady_window_revolutions: usize,
}

/// The whole rotor: section and field names are those of `rotor-default.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotorSpec {
    #[serde(default)]
    pub meta: Meta,
    pub shaft: Shaft,
    pub material: Material,
    /// The single-disc form `[disc]`; absent when the discs are given as `[[discs]]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub disc: Option<Disc>,
    pub bearings: BearingSet,
    pub foundation: Foundation,
    pub sfd: Sfd,
    pub unbalance: Unbalance,
    pub operation: Operation,
    pub integration: Integration,
    pub sensors: SensorSettings,
    pub actuator: ActuatorSettings,
    pub controller: ControllerSpec,
    /// The list form `[[discs]]`, one entry per rigid disc (each as `[disc]`); exclusive with `[disc]`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub discs: Vec<Disc>,
}

/// Revolutions per minute to rad/s.
pub fn rpm_to_rad_s(rpm: f64) -> f64 {
    rpm * std::f64::consts::PI / 30.0
}

/// rad/s to revolutions per minute.
pub fn rad_s_to_rpm(rad_s: f64) -> f64 {
    rad_s * 30.0 / std::f64::consts::PI
}

impl Default for RotorSpec {
    /// The compiled-in default rotor. The embedded file is validated by the test suite, so this cannot fail at run
    /// time unless the binary was built from a broken copy.
    fn default() -> Self {
        toml::from_str(DEFAULT_TOML).expect("embedded rotor-default.toml parses (checked by tests)")
    }
}

/// Keys whose value is derived from others: dropped from the merged spec unless the override restates them.
const DERIVED_KEYS: &[(&str, &str)] = &[
    ("shaft", "n_nodes"),
    ("shaft", "element_length_m"),
    ("disc", "mass_kg"),
    ("disc", "diametral_inertia_kg_m2"),
    ("disc", "polar_inertia_kg_m2"),
    ("sfd", "mean_diameter_m"),
    ("sfd", "c0_ns_m"),
];

/// Recursive merge: tables merge key by key, anything else (including arrays) is replaced.
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

impl RotorSpec {
    /// Parse a complete spec (every required key present), then validate it.
    pub fn from_toml_full(text: &str) -> Result<Self, SpecError> {
        let spec: RotorSpec = toml::from_str(text).map_err(|e| SpecError::Parse(e.to_string()))?;
        spec.validate()?;
        Ok(spec)
    }

    /// Merge a partial TOML over the compiled-in default, then validate the result.
    pub fn from_toml_overrides(text: &str) -> Result<Self, SpecError> {
        let mut base: toml::Table = toml::from_str(DEFAULT_TOML).map_err(|e| SpecError::Parse(e.to_string()))?;
        let over: toml::Table = toml::from_str(text).map_err(|e| SpecError::Parse(e.to_string()))?;
        if !over.is_empty() {
            for (section, key) in DERIVED_KEYS {
                let restated = over.get(*section).and_then(|s| s.as_table()).is_some_and(|t| t.contains_key(*key));
                if !restated {
                    if let Some(toml::Value::Table(t)) = base.get_mut(*section) {
                        t.remove(*key);
                    }
                }
            }
        }
        // the list form replaces the default's single disc (a file giving both is refused by `validate`)
        if over.contains_key("discs") && !over.contains_key("disc") {
            base.remove("disc");
        }
        merge(&mut base, over);
        let spec: RotorSpec =
            toml::Value::Table(base).try_into().map_err(|e: toml::de::Error| SpecError::Parse(e.to_string()))?;
        spec.validate()?;
        Ok(spec)
    }

    /// Read a partial override file (see [`RotorSpec::from_toml_overrides`]) with [`read_config_file`].
    pub fn from_override_file(path: &std::path::Path) -> Result<Self, SpecError> {
        let text = read_config_file(path)?;
        Self::from_toml_overrides(&text).map_err(|e| match e {
            SpecError::Parse(m) => SpecError::Parse(format!("{}: {m}", path.display())),
            other => other,
        })
    }

    /// Serialise the (merged) spec back to TOML, e.g. to record the exact rotor of a run.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# cannot serialise spec: {e}\n"))
    }

    pub fn n_nodes(&self) -> usize {
        self.shaft.n_elements + 1
    }

    pub fn element_length_m(&self) -> f64 {
        self.shaft.length_m / self.shaft.n_elements as f64
    }

    /// Outer diameter of element `e` (1-based) in metres, from the segment table. `None` when no segment covers it
    /// (impossible after [`RotorSpec::validate`]).
    pub fn element_diameter_m(&self, element: usize) -> Option<f64> {
        self.shaft
            .segments
            .iter()
            .find(|s| s.first_element <= element && element <= s.last_element)
            .map(|s| s.diameter_mm * 1e-3)
    }

    /// Shaft diameter at a node (1-based): the larger of the adjacent elements' diameters, since a disc or a
    /// bearing seat at a step sits on the larger section.
    pub fn node_shaft_diameter_m(&self, node: usize) -> Option<f64> {
        let left = if node >= 2 { self.element_diameter_m(node - 1) } else { None };
        let right = if node <= self.shaft.n_elements { self.element_diameter_m(node) } else { None };
        match (left, right) {
            (Some(a), Some(b)) => Some(a.max(b)),
            (a, b) => a.or(b),
        }
    }

    /// The bearing (index, coefficients) with the largest `score`, for hints that name one field (the first
    /// bearing of a valid spec when all score alike; a zero bearing when there is none).
    pub fn bearing_where(&self, score: impl Fn(&Bearing) -> f64) -> (usize, Bearing) {
        let all = self.bearings.each();
        let mut best = (
            0,
            all.first().copied().unwrap_or(Bearing { node: 0, kx_n_m: 0.0, ky_n_m: 0.0, cx_ns_m: 0.0, cy_ns_m: 0.0 }),
        );
        for (i, b) in all.iter().enumerate() {
            if score(b) > score(&best.1) {
                best = (i, *b);
            }
        }
        best
    }

    /// "`bearings.kx_n_m` = 5e7 / `bearings.ky_n_m` = 7e7" for bearing `i` and two coefficient keys, as a hint
    /// names them.
    pub fn bearing_pair_text(&self, i: usize, keys: [&str; 2]) -> String {
        let b = self.bearings.each().get(i).copied();
        let value = |key: &str| {
            b.map_or(f64::NAN, |b| match key {
                "kx_n_m" => b.kx_n_m,
                "ky_n_m" => b.ky_n_m,
                "cx_ns_m" => b.cx_ns_m,
                _ => b.cy_ns_m,
            })
        };
        let [a, c] = keys.map(|k| format!("`{}` = {}", self.bearings.field(i, k), Num(value(k))));
        format!("{a} / {c}")
    }

    /// Every disc: the `[disc]` table or the `[[discs]]` entries, in the order of the file.
    pub fn all_discs(&self) -> Vec<&Disc> {
        self.disc.iter().chain(&self.discs).collect()
    }

    /// The first disc: the one the disc probes sit at unless `sensors.disc_probe_node` says otherwise, and the one
    /// the charts draw and label (`None` only for a spec that fails [`RotorSpec::validate`]).
    pub fn first_disc(&self) -> Option<&Disc> {
        self.disc.as_ref().or(self.discs.first())
    }

    /// Bore diameter of disc `d` in metres.
    pub fn disc_bore_of_m(&self, d: &Disc) -> Option<f64> {
        if d.bore_equals_local_shaft_diameter {
            self.node_shaft_diameter_m(d.node)
        } else {
            d.bore_diameter_m
        }
    }

    /// Bore diameter of the first disc in metres.
    pub fn disc_bore_m(&self) -> Option<f64> {
        self.disc_bore_of_m(self.first_disc()?)
    }

    /// Rigid annular disc properties `(mass_kg, diametral_inertia_kg_m2, polar_inertia_kg_m2)` of disc `d`.
    pub fn disc_properties_of(&self, d: &Disc) -> Option<(f64, f64, f64)> {
        let ri = self.disc_bore_of_m(d)? / 2.0;
        let ro = d.outer_diameter_m / 2.0;
        let t = d.thickness_m;
        let m = d.density_kg_m3 * std::f64::consts::PI * (ro * ro - ri * ri) * t;
        let id = m * (3.0 * (ro * ro + ri * ri) + t * t) / 12.0;
        let ip = m * (ro * ro + ri * ri) / 2.0;
        Some((m, id, ip))
    }

    /// [`RotorSpec::disc_properties_of`] the first disc.
    pub fn disc_properties(&self) -> Option<(f64, f64, f64)> {
        self.disc_properties_of(self.first_disc()?)
    }

    /// Shaft plus disc mass, kg.
    pub fn rotor_mass_kg(&self) -> f64 {
        let le = self.element_length_m();
        let shaft: f64 = (1..=self.shaft.n_elements)
            .filter_map(|e| self.element_diameter_m(e))
            .map(|d| self.material.density_kg_m3 * std::f64::consts::PI * d * d / 4.0 * le)
            .sum();
        shaft + self.all_discs().iter().filter_map(|d| self.disc_properties_of(d)).map(|p| p.0).sum::<f64>()
    }

    /// Check every value against its physical range (the [`FIELD_BOUNDS`] table) and the cross-field rules. The
    /// first violation is returned, naming the field. Cheap: every command calls it before any long work.
    pub fn validate(&self) -> Result<(), SpecError> {
        let s = &self.shaft;
        SHAFT_LENGTH.check(s.length_m)?;
        SHAFT_ELEMENTS.check_count(s.n_elements)?;
        let n_nodes = self.n_nodes();
        if let Some(n) = s.n_nodes {
            if n != n_nodes {
                return Err(SpecError::invalid("shaft.n_nodes", n, format!("n_elements + 1 = {n_nodes}")));
            }
        }
        if let Some(le) = s.element_length_m {
            derived("shaft.element_length_m", le, self.element_length_m())?;
        }
        let timoshenko = match s.beam_theory.as_str() {
            "euler-bernoulli" => false,
            "timoshenko" => true,
            other => {
                return Err(SpecError::invalid("shaft.beam_theory", other, "\"euler-bernoulli\" or \"timoshenko\""))
            }
        };
        if s.shear_effects && !timoshenko {
            return Err(SpecError::invalid(
                "shaft.shear_effects",
                true,
                "false with beam_theory = \"euler-bernoulli\" (shear deformation is beam_theory = \"timoshenko\")",
            ));
        }
        if s.internal_damping {
            return Err(SpecError::invalid(
                "shaft.internal_damping",
                true,
                "false (internal damping is not implemented)",
            ));
        }
        self.validate_segments()?;
        let thickest_m = s.segments.iter().map(|g| g.diameter_mm * 1e-3).fold(0.0, f64::max);
        at_most("shaft.length_m", s.length_m, MAX_SLENDERNESS * thickest_m, || {
            format!("{} x the thickest segment ({} m): a longer shaft is a rope", Num(MAX_SLENDERNESS), Num(thickest_m))
        })?;
        if self.meta.gravity {
            return Err(SpecError::invalid("meta.gravity", true, "false (gravity is not modelled)"));
        }

        let m = &self.material;
        MATERIAL_DENSITY.check(m.density_kg_m3)?;
        YOUNGS_MODULUS.check(m.youngs_modulus_pa)?;
        SHEAR_MODULUS.check(m.shear_modulus_pa)?;
        POISSON_RATIO.check(m.poisson_ratio)?;

        let forms: Vec<(String, &Disc)> = match (&self.disc, self.discs.as_slice()) {
            (Some(d), []) => vec![("disc".into(), d)],
            (None, list) if !list.is_empty() => {
                list.iter().enumerate().map(|(i, d)| (format!("discs[{i}]"), d)).collect()
            }
            (Some(_), _) => {
                return Err(SpecError::invalid(
                    "discs",
                    "(given with [disc])",
                    "either one [disc] table or [[discs]] entries",
                ))
            }
            (None, _) => {
                return Err(SpecError::invalid("disc", "(missing)", "a [disc] table or at least one [[discs]] entry"))
            }
        };
        for (i, (prefix, d)) in forms.iter().enumerate() {
            self.validate_disc(prefix, d)?;
            if forms[..i].iter().any(|(_, e)| e.node == d.node) {
                return Err(SpecError::invalid(format!("{prefix}.node"), d.node, "a node without another disc"));
            }
        }

        let bearings = self.bearings.each();
        if bearings.is_empty() {
            let field = match self.bearings {
                BearingSet::Shared(_) => "bearings.nodes",
                BearingSet::List(_) => "bearings",
            };
            return Err(SpecError::invalid(field, "[]", "at least one bearing"));
        }
        for (i, b) in bearings.iter().enumerate() {
            let field = self.bearings.node_field(i);
            node_in_range(&field, b.node, n_nodes)?;
            if bearings[..i].iter().any(|e| e.node == b.node) {
                return Err(SpecError::invalid(field, b.node, "a node without another bearing"));
            }
            if b.node == self.sfd.node {
                return Err(SpecError::invalid(
                    field,
                    b.node,
                    format!("a node other than the damper node sfd.node = {}", self.sfd.node),
                ));
            }
        }
        // the shared form has one set of coefficients: checked once, named without an index
        let sets = if matches!(self.bearings, BearingSet::Shared(_)) { 1 } else { bearings.len() };
        for (i, b) in bearings.iter().take(sets).enumerate() {
            for (bound, v) in
                [(BEARING_KX, b.kx_n_m), (BEARING_KY, b.ky_n_m), (BEARING_CX, b.cx_ns_m), (BEARING_CY, b.cy_ns_m)]
            {
                let key = bound.name.trim_start_matches("bearings.");
                bound.check_as(&self.bearings.field(i, key), v)?;
            }
        }

        let f = &self.foundation;
        for (i, &n) in f.nodes.iter().enumerate() {
            node_in_range(&format!("foundation.nodes[{i}]"), n, n_nodes)?;
            if f.nodes[..i].contains(&n) {
                return Err(SpecError::invalid(format!("foundation.nodes[{i}]"), n, "a node not listed twice"));
            }
        }
        FOUNDATION_KNB_X.check(f.knb_x_n_m3)?;
        FOUNDATION_KNB_Y.check(f.knb_y_n_m3)?;

        let sfd = &self.sfd;
        node_in_range("sfd.node", sfd.node, n_nodes)?;
        SFD_LENGTH.check(sfd.length_m)?;
        SFD_CLEARANCE.check(sfd.clearance_m)?;
        SFD_RADIUS.check(sfd.radius_m)?;
        SFD_MU_F.check(sfd.mu_f_pa_s)?;
        // short-bearing (pi-film) theory needs a thin film (c << R) and a short land (L <= D)
        at_most("sfd.clearance_m", sfd.clearance_m, SFD_MAX_CLEARANCE_RATIO * sfd.radius_m, || {
            format!("{} x the journal radius sfd.radius_m (thin film)", Num(SFD_MAX_CLEARANCE_RATIO))
        })?;
        at_most("sfd.length_m", sfd.length_m, 2.0 * sfd.radius_m, || {
            "the journal diameter 2 sfd.radius_m (short-bearing theory)".into()
        })?;
        at_most("sfd.length_m", sfd.length_m, s.length_m, || "the shaft length, shaft.length_m".into())?;
        // c0 grows as (L/c)^3: the ranges above alone still allow a film stiffer than any bearing damping
        let c0 = sfd.small_motion_damping_ns_m(sfd.mu_f_pa_s);
        if c0 > DAMPING_MAX_NS_M {
            // c0 ~ c^-3: the clearance that brings it to the limit
            let c_min = sfd.clearance_m * (c0 / DAMPING_MAX_NS_M).cbrt();
            return Err(SpecError::invalid(
                "sfd.clearance_m",
                Num(sfd.clearance_m),
                format!(
                    "at least {} m here: the small-motion damping pi mu_f R L^3 / (2 c^3) is {} N s/m, above {} \
                     (or lower sfd.length_m / sfd.mu_f_pa_s)",
                    Num(c_min),
                    Num(c0),
                    Num(DAMPING_MAX_NS_M)
                ),
            ));
        }
        if let Some(v) = sfd.mean_diameter_m {
            derived("sfd.mean_diameter_m", v, 2.0 * sfd.radius_m)?;
        }
        if let Some(v) = sfd.c0_ns_m {
            derived("sfd.c0_ns_m", v, c0)?;
        }

        let u = &self.unbalance;
        node_in_range("unbalance.node", u.node, n_nodes)?;
        UNBALANCE.check(u.mass_radius_kg_m)?;
        UNBALANCE_PHASE.check(u.phase_rad)?;
        let mass_kg = self.rotor_mass_kg();
        at_most("unbalance.mass_radius_kg_m", u.mass_radius_kg_m, MAX_UNBALANCE_ECCENTRICITY_M * mass_kg, || {
            format!("a mass eccentricity of {} m on this {} kg rotor", Num(MAX_UNBALANCE_ECCENTRICITY_M), Num(mass_kg))
        })?;

        SPEED.check(self.operation.speed_rpm)?;
        let it = &self.integration;
        STEPS_PER_REVOLUTION.check_count(it.steps_per_revolution)?;
        STEADY_WINDOW_REVOLUTIONS.check_count(it.steady_window_revolutions)?;

        self.sensors.validate()?;
        if let Some(n) = self.sensors.disc_probe_node {
            node_in_range("sensors.disc_probe_node", n, n_nodes)?;
        }
        self.actuator.validate()?;
        self.controller.validate(self)
    }

    /// Node (1-based) of the disc probe pair: `sensors.disc_probe_node`, else the disc's node.
    pub fn disc_probe_node(&self) -> usize {
        self.sensors.disc_probe_node.or(self.first_disc().map(|d| d.node)).unwrap_or(1)
    }

    /// The checks of one disc, its fields named `{prefix}.key` (`disc.node`, `discs[1].node`).
    fn validate_disc(&self, prefix: &str, d: &Disc) -> Result<(), SpecError> {
        let f = |key: &str| format!("{prefix}.{key}");
        node_in_range(&f("node"), d.node, self.n_nodes())?;
        DISC_OUTER_DIAMETER.check_as(&f("outer_diameter_m"), d.outer_diameter_m)?;
        DISC_THICKNESS.check_as(&f("thickness_m"), d.thickness_m)?;
        DISC_DENSITY.check_as(&f("density_kg_m3"), d.density_kg_m3)?;
        // checked even when the local shaft sets the bore: a bad number in a file is a mistake either way
        if let Some(b) = d.bore_diameter_m {
            DISC_BORE.check_as(&f("bore_diameter_m"), b)?;
        }
        let bore = if d.bore_equals_local_shaft_diameter {
            self.node_shaft_diameter_m(d.node).unwrap_or(0.0)
        } else {
            d.bore_diameter_m.ok_or_else(|| {
                SpecError::invalid(
                    f("bore_diameter_m"),
                    "(missing)",
                    "a bore diameter in metres when bore_equals_local_shaft_diameter = false",
                )
            })?
        };
        if d.outer_diameter_m <= bore {
            return Err(SpecError::invalid(
                f("outer_diameter_m"),
                Num(d.outer_diameter_m),
                format!("a diameter larger than the bore ({} m)", Num(bore)),
            ));
        }
        // a thin or slender disc is fine, a "disc" wider than any real one is a typo in a unit
        let local_m = self.node_shaft_diameter_m(d.node).unwrap_or(0.0);
        at_most(&f("outer_diameter_m"), d.outer_diameter_m, DISC_MAX_DIAMETER_RATIO * local_m, || {
            format!(
                "{} x the local shaft diameter ({} m at node {})",
                Num(DISC_MAX_DIAMETER_RATIO),
                Num(local_m),
                d.node
            )
        })?;
        at_most(&f("thickness_m"), d.thickness_m, self.shaft.length_m, || "the shaft length, shaft.length_m".into())?;
        if let Some((mass, id, ip)) = self.disc_properties_of(d) {
            if let Some(v) = d.mass_kg {
                derived(&f("mass_kg"), v, mass)?;
            }
            if let Some(v) = d.diametral_inertia_kg_m2 {
                derived(&f("diametral_inertia_kg_m2"), v, id)?;
            }
            if let Some(v) = d.polar_inertia_kg_m2 {
                derived(&f("polar_inertia_kg_m2"), v, ip)?;
            }
        }

        Ok(())
    }

    /// Segments must cover elements `1..=n_elements` exactly once, in order, with positive diameters.
    fn validate_segments(&self) -> Result<(), SpecError> {
        let s = &self.shaft;
        if s.segments.is_empty() {
            return Err(SpecError::invalid(
                "shaft.segments",
                "[]",
                format!("segments covering elements 1..={}", s.n_elements),
            ));
        }
        let mut next = 1;
        for (i, seg) in s.segments.iter().enumerate() {
            if seg.first_element != next {
                return Err(SpecError::invalid(
                    format!("shaft.segments[{i}].first_element"),
                    seg.first_element,
                    format!("{next} (segments must cover the elements in order without gaps or overlaps)"),
                ));
            }
            if seg.last_element < seg.first_element || seg.last_element > s.n_elements {
                return Err(SpecError::invalid(
                    format!("shaft.segments[{i}].last_element"),
                    seg.last_element,
                    format!("an element in {}..={}", seg.first_element, s.n_elements),
                ));
            }
            SEGMENT_DIAMETER.check_as(&format!("shaft.segments[{i}].diameter_mm"), seg.diameter_mm)?;
            next = seg.last_element + 1;
        }
        if next != s.n_elements + 1 {
            return Err(SpecError::invalid(
                format!("shaft.segments[{}].last_element", s.segments.len() - 1),
                next - 1,
                format!("{} (the segments must reach the last element)", s.n_elements),
            ));
        }
        Ok(())
    }
}

// The rig sections' rules that need the whole spec (defaults from the default rig, the controller configuration
// from several sections) live with the spec, so `rig` depends only on `bounds`.

impl Default for SensorSettings {
    /// The default rig's chain.
    fn default() -> Self {
        RotorSpec::default().sensors
    }
}

impl Default for ActuatorSettings {
    /// The default rig's actuator.
    fn default() -> Self {
        RotorSpec::default().actuator
    }
}

impl Default for ControllerSpec {
    /// The default rig's controller.
    fn default() -> Self {
        RotorSpec::default().controller
    }
}

impl ControllerSpec {
    /// The controller configuration of this rig: damper geometry from `[sfd]`, the actuator map from `[actuator]`
    /// and `sfd.mu_f_pa_s`, the supervisor from `[controller.supervisor]` completed by the sensor chain, actuator
    /// and period. Checked as the controller checks it, with the failing field named in rig-file terms.
    pub fn controller_config(&self, spec: &RotorSpec) -> Result<ControllerConfig, SpecError> {
        let s = &spec.sfd;
        let l = &self.supervisor;
        let cfg = ControllerConfig {
            geom: SfdGeometry {
                radius_m: s.radius_m as f32,
                length_m: s.length_m as f32,
                clearance_m: s.clearance_m as f32,
            },
            map: spec.actuator.viscosity_map(s.mu_f_pa_s),
            law: self.law_kind()?,
            gains: self.gains,
            supervisor: SupervisorConfig {
                probe_range_m: spec.sensors.supervisor_probe_range_m() as f32,
                speed_max_rad_s: l.speed_max_rad_s,
                i_max_a: spec.actuator.i_max_a as f32,
                current_margin_a: l.current_margin_a,
                safe_current_a: spec.actuator.safe_current_a as f32,
                safe_current_min_a: l.safe_current_min_a,
                watchdog_periods: l.watchdog_periods,
                max_missing_frames: l.max_missing_frames,
                recovery_frames: l.recovery_frames,
                speed_rate_max_rad_s2: l.speed_rate_max_rad_s2,
                speed_tolerance_rad_s: l.speed_tolerance_rad_s,
                probe_jump_max_m: l.probe_jump_max_m,
                probe_stuck_frames: l.probe_stuck_frames,
                probe_stuck_min_speed_rad_s: l.probe_stuck_min_speed_rad_s,
                current_window_periods: l.current_window_periods,
                current_tracking_a: l.current_tracking_a,
                frame_period_us: self.period_us.round() as u32,
                resync_frames: l.resync_frames,
                cross_check_ratio_max: l.cross_check_ratio_max,
                cross_check_floor_m: l.cross_check_floor_m,
                cross_check_block_periods: l.cross_check_block_periods,
            },
            // the design step computes the schedule (reduced-model's `schedule`); the rig alone has none
            schedule: SpeedSchedule::default(),
        };
        // a schedule law is checked against its table once the design has made one
        let law = if cfg.law.needs_schedule() { LawKind::Passive } else { cfg.law };
        ControllerConfig { law, ..cfg }.validate().map_err(|e| {
            let section = match e.field {
                f if f.starts_with("passive") || f.starts_with("fl_") || f.starts_with("smc_") => "controller.gains",
                f if f.starts_with("fuzzy") || f.starts_with("onoff") || f.starts_with("limit") => "controller.gains",
                f if f.starts_with("y_q") => "controller.gains",
                "mu_f_pa_s" => "sfd",
                "k_mu_pa_s_per_a" | "i_max_a" | "safe_current_a" => "actuator",
                "radius_m" | "length_m" | "clearance_m" => "sfd",
                "probe_range_m" => "sensors",
                _ => "controller.supervisor",
            };
            let value = toml::Value::try_from(spec)
                .ok()
                .and_then(|v| section.split('.').try_fold(v, |v, k| v.get(k).cloned()))
                .and_then(|v| v.get(e.field).map(ToString::to_string))
                .unwrap_or_else(|| "(derived)".into());
            SpecError::invalid(format!("{section}.{}", e.field), value, e.expected)
        })?;
        Ok(cfg)
    }

    pub fn validate(&self, spec: &RotorSpec) -> Result<(), SpecError> {
        self.supervisor.validate()?;
        let floor_a = f64::from(self.supervisor.safe_current_min_a);
        if spec.actuator.safe_current_a < floor_a {
            return Err(SpecError::invalid(
                "actuator.safe_current_a",
                Num(spec.actuator.safe_current_a),
                format!(
                    "at least controller.supervisor.safe_current_min_a = {} A (the build's floor for the safe current)",
                    Num(floor_a)
                ),
            ));
        }
        let (lo, hi) = PERIOD_US_RANGE;
        if !(self.period_us.is_finite() && (lo..=hi).contains(&self.period_us)) {
            return Err(SpecError::invalid(
                "controller.period_us",
                Num(self.period_us),
                format!("a finite number in [{}, {}] us", Num(lo), Num(hi)),
            ));
        }
        if (self.period_us - self.period_us.round()).abs() > 1e-9 {
            return Err(SpecError::invalid("controller.period_us", Num(self.period_us), "a whole number of us"));
        }
        self.controller_config(spec).map(|_| ())
    }
}

/// The text of a config file, read only when `path` is a regular file of at most
/// [`run_limits::MAX_CONFIG_BYTES`]: a device (`/dev/zero`) would be read forever and a FIFO would block forever.
pub fn read_config_file(path: &std::path::Path) -> Result<String, SpecError> {
    use std::io::Read;
    let cap = run_limits::MAX_CONFIG_BYTES;
    let fail = |why: String| SpecError::Parse(format!("config file {}: {why}", path.display()));
    let meta = std::fs::metadata(path).map_err(|e| fail(format!("cannot read: {e}")))?;
    if !meta.is_file() {
        return Err(fail("not a regular file".into()));
    }
    if meta.len() > cap {
        return Err(fail(format!("{} bytes, more than the {cap}-byte limit for a rotor override", meta.len())));
    }
    // non-blocking open: a FIFO swapped in after the check above must not block the open itself
    let mut opts = std::fs::OpenOptions::new();
    opts.read(true);
    #[cfg(unix)]
    std::os::unix::fs::OpenOptionsExt::custom_flags(&mut opts, libc::O_NONBLOCK);
    let file = opts.open(path).map_err(|e| fail(format!("cannot open: {e}")))?;
    if !file.metadata().map_err(|e| fail(format!("cannot read: {e}")))?.is_file() {
        return Err(fail("not a regular file".into()));
    }
    let mut bytes = Vec::new();
    file.take(cap + 1).read_to_end(&mut bytes).map_err(|e| fail(format!("cannot read: {e}")))?;
    if bytes.len() as u64 > cap {
        return Err(fail(format!("more than the {cap}-byte limit for a rotor override")));
    }
    String::from_utf8(bytes).map_err(|_| fail("not UTF-8 text".into()))
}

/// A cross-field rule `value <= limit`, the limit set by other fields (`why` says which).
fn at_most(field: &str, value: f64, limit: f64, why: impl FnOnce() -> String) -> Result<(), SpecError> {
    if value <= limit {
        Ok(())
    } else {
        Err(SpecError::invalid(field, Num(value), format!("at most {} ({})", Num(limit), why())))
    }
}

fn node_in_range(field: &str, node: usize, n_nodes: usize) -> Result<(), SpecError> {
    if (1..=n_nodes).contains(&node) {
        Ok(())
    } else {
        Err(SpecError::invalid(field, node, format!("a node in 1..={n_nodes}")))
    }
}

fn derived(field: &str, given: f64, computed: f64) -> Result<(), SpecError> {
    if given.is_finite() && (given - computed).abs() <= DERIVED_RTOL * computed.abs().max(f64::MIN_POSITIVE) {
        Ok(())
    } else {
        Err(SpecError::invalid(field, Num(given), format!("the derived value {} (or omit the key)", Num(computed))))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_parses_and_validates_including_derived_values() {
        let s = RotorSpec::from_toml_full(DEFAULT_TOML).unwrap();
        assert_eq!(s, RotorSpec::default());
        assert_eq!(s.n_nodes(), 81);
        assert_eq!(s.first_disc().unwrap().node, 48);
        assert_eq!(s.bearings.nodes(), vec![6, 72]);
        // the derived values were present and passed the cross-check
        assert!(
            s.first_disc().unwrap().mass_kg.is_some() && s.sfd.c0_ns_m.is_some() && s.shaft.element_length_m.is_some()
        );
        assert_eq!(RotorSpec::from_toml_overrides("").unwrap(), s);
    }

    #[test]
    fn disc_properties_match_the_derived_values_of_the_default_file() {
        let s = RotorSpec::default();
        let (m, id, ip) = s.disc_properties().unwrap();
        assert!((m - 0.9097266926632646).abs() < 1e-12);
        assert!((id - 5.91322350231122e-4).abs() < 1e-15);
        assert!((ip - 1.1485299494873717e-3).abs() < 1e-15);
        assert!((s.sfd.small_motion_damping_ns_m(0.061) - 17.857516359758787).abs() < 1e-9);
    }

    #[test]
    fn partial_override_merges_and_drops_stale_derived_values() {
        let s =
            RotorSpec::from_toml_overrides("[disc]\nthickness_m = 0.02\n[operation]\nspeed_rpm = 1180.0\n").unwrap();
        let d = s.first_disc().unwrap();
        assert_eq!(d.thickness_m, 0.02);
        assert_eq!(d.outer_diameter_m, 0.100);
        assert_eq!(s.operation.speed_rpm, 1180.0);
        assert_eq!(d.mass_kg, None);
        assert_eq!(s.bearings.each()[0].kx_n_m, 5.0e7);
        // arrays replace whole
        let s = RotorSpec::from_toml_overrides(
            "[shaft]\nn_elements = 10\nsegments = [{first_element = 1, last_element = 10, diameter_mm = 10.0}]\n\
             [bearings]\nnodes = [1, 11]\n[foundation]\nnodes = [1, 11]\n[disc]\nnode = 6\n[sfd]\nnode = 4\n[unbalance]\nnode = 6\n",
        )
        .unwrap();
        assert_eq!(s.shaft.segments.len(), 1);
        assert_eq!(s.n_nodes(), 11);
    }

    #[test]
    fn restated_derived_value_is_checked() {
        let e =
            RotorSpec::from_toml_overrides("[disc]\nthickness_m = 0.02\nmass_kg = 0.9097266926632646\n").unwrap_err();
        assert!(matches!(e, SpecError::Invalid { ref field, .. } if field == "disc.mass_kg"), "{e}");
    }

    fn field_of(text: &str) -> String {
        match RotorSpec::from_toml_overrides(text) {
            Err(SpecError::Invalid { field, expected, .. }) => {
                assert!(!expected.is_empty());
                field
            }
            other => panic!("expected a range error for {text:?}, got {other:?}"),
        }
    }

    #[test]
    fn bad_values_name_their_field() {
        assert_eq!(field_of("[shaft]\nlength_m = -0.78"), "shaft.length_m");
        assert_eq!(field_of("[shaft]\nn_elements = 0"), "shaft.n_elements");
        assert_eq!(field_of("[shaft]\nn_elements = 90"), "shaft.segments[4].last_element");
        assert_eq!(field_of("[disc]\nnode = 82"), "disc.node");
        assert_eq!(field_of("[disc]\nnode = 0"), "disc.node");
        assert_eq!(field_of("[bearings]\nnodes = [6, 40]"), "bearings.nodes[1]");
        assert_eq!(field_of("[bearings]\nnodes = [6, 6]"), "bearings.nodes[1]");
        assert_eq!(field_of("[bearings]\nkx_n_m = -1.0"), "bearings.kx_n_m");
        assert_eq!(field_of("[sfd]\nclearance_m = 0.0"), "sfd.clearance_m");
        assert_eq!(field_of("[material]\npoisson_ratio = 0.6"), "material.poisson_ratio");
        assert_eq!(field_of("[disc]\nouter_diameter_m = 0.005"), "disc.outer_diameter_m");
        assert_eq!(field_of("[operation]\nspeed_rpm = nan"), "operation.speed_rpm");
        assert_eq!(
            field_of("[shaft]\nsegments = [{first_element = 1, last_element = 40, diameter_mm = 10.0}, {first_element = 42, last_element = 80, diameter_mm = 10.0}]"),
            "shaft.segments[1].first_element"
        );
        assert_eq!(field_of("[shaft]\nshear_effects = true"), "shaft.shear_effects");
        assert_eq!(field_of("[sensors]\nprobe_sensitivity_v_per_m = 1e300"), "sensors.probe_sensitivity_v_per_m");
        assert_eq!(field_of("[sensors]\nprobe_range_m = 1e300"), "sensors.probe_range_m");
        assert_eq!(field_of("[sensors]\ncurrent_sense_v_per_a = 1e-300"), "sensors.current_sense_v_per_a");
        assert_eq!(field_of("[actuator]\ncoil_lag_s = 1e300"), "actuator.coil_lag_s");
        assert_eq!(field_of("[actuator]\ni_max_a = 0.5"), "actuator.safe_current_a");
        assert_eq!(
            field_of("[controller.supervisor]\nspeed_max_rad_s = 1e30"),
            "controller.supervisor.speed_max_rad_s"
        );
        assert_eq!(field_of("[controller.supervisor]\nrecovery_frames = 0"), "controller.supervisor.recovery_frames");
    }

    #[test]
    fn range_errors_print_numbers_compactly() {
        let e = RotorSpec::from_toml_overrides("[actuator]\ni_max_a = 1e300").unwrap_err().to_string();
        assert!(e.contains("actuator.i_max_a") && e.contains("1e300") && e.contains("[0.01, 100] A"), "{e}");
        assert!(e.len() < 200, "{e}");
    }

    #[test]
    fn unknown_keys_and_bad_types_are_parse_errors() {
        let e = RotorSpec::from_toml_overrides("[disc]\nnodee = 3").unwrap_err();
        assert!(matches!(e, SpecError::Parse(ref m) if m.contains("nodee")), "{e}");
        let e = RotorSpec::from_toml_overrides("[disc]\nnode = \"x\"").unwrap_err();
        assert!(matches!(e, SpecError::Parse(_)), "{e}");
        assert!(matches!(RotorSpec::from_toml_overrides("[disc"), Err(SpecError::Parse(_))));
    }

    #[test]
    fn spec_round_trips_through_toml() {
        let s = RotorSpec::default();
        assert_eq!(RotorSpec::from_toml_full(&s.to_toml()).unwrap(), s);
    }
}
