//! Run orchestration: a scenario (plant, nominal model, speed profile, loop settings), the catalogue of laws, and the
//! parallel execution of cases (rayon) with a progress bar (indicatif, on a terminal only).
//!
//! Every case of a scenario starts from the same settled plant: the rotor is put on its linear unbalance steady state
//! and then run open loop at the field-off viscosity for `settle_s`, so the nonlinear orbit has converged before any
//! law acts; the settled plant is cloned for each case. The controller side always uses the nominal model; in a
//! robustness run only the plant is perturbed.

use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;

use super::reference::{DiscRows, FuzzyDamper, NominalActuator, ReferenceCommander, ReferenceLaw};
use super::run::{run_loop, Commander, ConstantCurrent, LoopRun};
use super::SilError;
use controller_core::damper::SfdGeometry as CoreGeometry;
use controller_core::law::LawKind;
use rotor::forces::RotorForces;
use rotor::integrate::Plant;
use rotor::sfd::SfdGeometry;

/// Who commands the coil in a case.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum LawSpec {
    /// A fixed current (A), host side (no frames).
    Constant(f64),
    /// A `controller-core` law through the frame link.
    Core(LawKind),
    /// The full-state f64 twin of a core law (host only).
    Full(LawKind),
}

/// One named case.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Case {
    pub label: String,
    pub law: LawSpec,
}

impl Case {
    pub fn new(label: impl Into<String>, law: LawSpec) -> Self {
        Case { label: label.into(), law }
    }
}

/// Label of a constant-current sweep row.
pub fn sweep_label(current_a: f64) -> String {
    format!("const-{current_a:.1}A")
}

/// The compare catalogue: `none`, `passive-max`, the core laws, their full-state twins, then the constant-current
/// sweep.
pub fn compare_cases(i_max_a: f64, sweep_a: &[f64]) -> Vec<Case> {
    let mut v = vec![Case::new("none", LawSpec::Constant(0.0)), Case::new("passive-max", LawSpec::Constant(i_max_a))];
    v.extend(controlled_cases());
    v.extend(sweep_a.iter().map(|&i| Case::new(sweep_label(i), LawSpec::Constant(i))));
    v
}

/// The controlled laws (core and full-state), in table order.
pub fn controlled_cases() -> Vec<Case> {
    // every core law but the constant-current one (the sweep covers it), then the laws with a full-state twin
    let core = LawKind::ALL.into_iter().filter(|&k| k != LawKind::Passive);
    let full = [LawKind::FeedbackLinearization, LawKind::SlidingMode, LawKind::Fuzzy];
    core.map(|k| Case::new(k.name(), LawSpec::Core(k)))
        .chain(full.into_iter().map(|k| Case::new(format!("{}-full", k.name()), LawSpec::Full(k))))
        .collect()
}

pub use super::scenario::Scenario;

/// A scenario made ready: the settled plant and the nominal model's pieces the host-side laws need.
#[derive(Debug, Clone)]
pub struct Prepared {
    pub plant: Plant,
    pub rows: DiscRows,
    pub nominal_forces: RotorForces,
    pub nominal_actuator: NominalActuator,
}

impl Scenario {
    pub fn prepare(&self) -> Result<Prepared, SilError> {
        let plant_err = |e: rotor::integrate::PlantError| SilError::Plant(e.to_string());
        let spec_err = |e: rotor::spec::SpecError| SilError::Plant(e.to_string());
        self.settings.validate()?;
        let mut plant = Plant::new(&self.plant_spec, self.profile.clone()).map_err(plant_err)?;
        let mu_f = self.settings.plant_mu_f_pa_s;
        plant.start_from_linear_steady_state(mu_f).map_err(plant_err)?;
        let h = self.settings.control_period_s / self.settings.plant_substeps as f64;
        let steps = (self.settle_s / h).round() as u64;
        for _ in 0..steps {
            plant.advance(h, mu_f).map_err(plant_err)?;
        }
        let fe = rotor::fe::FeModel::assemble(&self.nominal_spec).map_err(spec_err)?;
        let rows =
            DiscRows::from_fe(&fe, self.nominal_spec.disc_probe_node(), self.nominal_spec.sfd.node, self.full_modes)?;
        let nominal_forces = RotorForces::from_spec(&self.nominal_spec).map_err(spec_err)?;
        let a = &self.settings.actuator;
        let nominal_actuator = NominalActuator {
            mu_f_pa_s: self.nominal_spec.sfd.mu_f_pa_s,
            k_mu_pa_s_per_a: a.k_mu_pa_s_per_a,
            i_max_a: a.i_max_a,
        };
        Ok(Prepared { plant, rows, nominal_forces, nominal_actuator })
    }

    fn nominal_geometry(&self) -> (SfdGeometry, CoreGeometry) {
        let s = &self.nominal_spec.sfd;
        (
            SfdGeometry { radius_m: s.radius_m, length_m: s.length_m, clearance_m: s.clearance_m },
            CoreGeometry {
                radius_m: s.radius_m as f32,
                length_m: s.length_m as f32,
                clearance_m: s.clearance_m as f32,
            },
        )
    }

    /// Run one case from the prepared (settled) plant.
    pub fn run_case(&self, prep: &Prepared, case: &Case) -> Result<LoopRun, SilError> {
        let mut plant = prep.plant.clone();
        let (disc, damper) = (self.nominal_spec.disc_probe_node(), self.nominal_spec.sfd.node);
        let mut commander: Box<dyn Commander<Plant>> = match case.law {
            LawSpec::Constant(i) => Box::new(ConstantCurrent(i)),
            LawSpec::Full(kind) => {
                let (law, q_min) = ReferenceLaw::from_core(kind, &self.gains)
                    .ok_or_else(|| SilError::invalid("law", case.label.as_str(), "fl-full, smc-full or fuzzy-full"))?;
                let (geom, core_geom) = self.nominal_geometry();
                let (rows, forces, act) = (prep.rows.clone(), prep.nominal_forces.clone(), prep.nominal_actuator);
                if kind == LawKind::Fuzzy {
                    let ts = super::link::design_ts(self)?;
                    let model = FuzzyDamper { ts, geometry: core_geom };
                    let mut c = ReferenceCommander::new(law, rows, forces, model, disc, damper, act);
                    c.q_min = q_min;
                    Box::new(c)
                } else {
                    let mut c = ReferenceCommander::new(law, rows, forces, geom, disc, damper, act);
                    c.q_min = q_min;
                    Box::new(c)
                }
            }
            LawSpec::Core(kind) => super::link::core_commander(self, kind)?,
        };
        // The coil starts where the settle left it: no current.
        run_loop(&mut plant, commander.as_mut(), &self.settings, 0.0)
    }

    /// Run cases in parallel; results in the order of `cases`.
    pub fn run_cases(&self, prep: &Prepared, cases: &[Case], progress: bool) -> Result<Vec<LoopRun>, SilError> {
        let bar = if progress { ProgressBar::new(cases.len() as u64) } else { ProgressBar::hidden() };
        if let Ok(style) = ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} cases {elapsed}") {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_prefix("sil");
        let out: Vec<Result<LoopRun, SilError>> = cases
            .par_iter()
            .map(|c| {
                let r = self.run_case(prep, c);
                bar.inc(1);
                r
            })
            .collect();
        bar.finish_and_clear();
        out.into_iter().collect()
    }
}
