//! Reduced model of the MRSFD rotor for the controller core.
//!
//! Full FE model (host-sim) at the design speed, with the damper linearised at the field-off viscosity
//! -> pseudo-modal reduction (real undamped planar modes, damping and gyroscopics projected)
//! -> state layout with unbalance disturbance states -> exact ZOH discretisation at the control period
//! -> steady-state Kalman gain -> export as generated Rust for `controller-core` and as a postcard blob,
//! plus a fidelity report against the full model.

pub mod dense;
pub mod export;
pub mod fidelity;
pub mod kalman;
pub mod modes;
pub mod plots;
pub mod reduce;
pub mod rotor;
pub mod zoh;

use host_sim::spec::RotorSpec;

/// Everything one run of the generator computes for a rotor spec.
#[derive(Debug, Clone)]
pub struct Pipeline {
    pub rotor: rotor::LinearRotor,
    pub full: fidelity::FullReference,
    pub design: reduce::ReducedDesign,
    pub report: fidelity::FidelityReport,
}

/// Design options for a spec: the design speed is the spec's operating speed; the period and the noise model are
/// the defaults of `rotor-default.md` (100 us, 0.5 um probes, 16-bit +-10 V ADC at 7.87 V/mm).
pub fn options_for(spec: &RotorSpec) -> reduce::DesignOptions {
    reduce::DesignOptions { design_speed_rad_s: spec.operation.speed_rad_s(), ..Default::default() }
}

/// Linearises `spec`, computes the full reference and either designs the given reduction (`choice`) or chooses the
/// cheapest one that meets the fidelity targets.
pub fn run(
    spec: &RotorSpec,
    choice: Option<(usize, reduce::ResidualCorrection)>,
) -> Result<Pipeline, fidelity::FidelityError> {
    let rotor = rotor::LinearRotor::from_spec(spec)?;
    let base = options_for(spec);
    let full =
        fidelity::FullReference::compute(&rotor, base.design_speed_rad_s, &fidelity::FidelityOptions::default())?;
    let (design, report) = match choice {
        None => fidelity::choose(&rotor, &base, &full)?,
        Some((modes, residual)) => {
            let d = reduce::design(&rotor, &reduce::DesignOptions { modes, residual, ..base })?;
            let r = fidelity::evaluate(&rotor, &d, &full);
            (d, r)
        }
    };
    Ok(Pipeline { rotor, full, design, report })
}
