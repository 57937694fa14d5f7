//! Reduced model of the MRSFD rotor for the controller core.
//!
//! Full FE model (the `rotor` crate's `LinearRotor`) at the design speed, with the damper linearised at the field-off viscosity
//! -> pseudo-modal reduction (real undamped planar modes, damping and gyroscopics projected)
//! -> state layout with unbalance disturbance states -> exact ZOH discretisation at the control period
//! -> steady-state Kalman gain -> export as generated Rust for `controller-core` and as a postcard blob,
//! plus a fidelity report against the full model.

pub mod builtin;
pub mod cache;
pub mod dense;
pub mod design;
pub mod export;
pub mod fidelity;
pub mod kalman;
pub mod modes;
pub mod plots;
pub mod reduce;
pub mod schedule;
#[cfg(test)]
mod testkit;
pub mod zoh;

use ::rotor::spec::{Num, RotorSpec};

/// Most shaft elements the generator accepts: its full reference solves dense eigenproblems of size 8 (n + 1) at
/// three speeds (~15 s at 100 elements), against host-sim's 200 for one solve.
pub const MAX_ELEMENTS: usize = 100;

/// The field most likely at fault when the full model has fewer oscillatory modes than the reduction needs:
/// the larger of the support damping and the damper's small-motion damping over-damps the rest.
fn overdamping_hint(spec: &RotorSpec) -> String {
    let (i, b) = spec.bearing_where(|b| b.cx_ns_m.max(b.cy_ns_m));
    let c0 = spec.sfd.small_motion_damping_ns_m(spec.sfd.mu_f_pa_s);
    if b.cx_ns_m.max(b.cy_ns_m) >= c0 {
        format!(
            "the bearing damping over-damps the others; most likely {} N s/m",
            spec.bearing_pair_text(i, ["cx_ns_m", "cy_ns_m"])
        )
    } else {
        format!(
            "the damper over-damps the others; most likely `sfd.clearance_m` = {} m (small-motion damping {} N s/m, \
             also set by sfd.length_m and sfd.mu_f_pa_s)",
            Num(spec.sfd.clearance_m),
            Num(c0)
        )
    }
}

/// Everything one run of the generator computes for a rotor spec.
#[derive(Debug, Clone)]
pub struct Pipeline {
    pub rotor: ::rotor::analysis::LinearRotor,
    pub full: fidelity::FullReference,
    pub design: reduce::ReducedDesign,
    pub report: fidelity::FidelityReport,
}

/// Design options for a rig: the design speed is its operating speed, the period its `controller.period_us`, the
/// measurement noise that of its `[sensors]` chain.
pub fn options_for(spec: &RotorSpec) -> reduce::DesignOptions {
    reduce::DesignOptions {
        design_speed_rad_s: spec.operation.speed_rad_s(),
        period_s: spec.controller.period_s(),
        noise: reduce::NoiseModel::for_sensors(&spec.sensors),
        ..Default::default()
    }
}

/// The linearised rotor of `spec` and the full model's reference that every reduction is measured against.
pub fn reference(
    spec: &RotorSpec,
) -> Result<(::rotor::analysis::LinearRotor, fidelity::FullReference), fidelity::FidelityError> {
    if spec.shaft.n_elements > MAX_ELEMENTS {
        return Err(fidelity::FidelityError::Input {
            field: "shaft.n_elements".into(),
            value: spec.shaft.n_elements.to_string(),
            expected: format!("an integer in 1..={MAX_ELEMENTS} for the reduced-model generator"),
        });
    }
    // the damper enters at its small-motion damping at the field-off viscosity (its tangent at the centre)
    let rotor = ::rotor::analysis::LinearRotor::new(spec, Some(spec.sfd.mu_f_pa_s))?;
    let full = fidelity::FullReference::compute(
        &rotor,
        options_for(spec).design_speed_rad_s,
        &fidelity::FidelityOptions::default(),
    )?;
    Ok((rotor, full))
}

/// Linearises `spec`, computes the full reference and either designs the given reduction (`choice`) or chooses the
/// cheapest one that meets the fidelity targets.
pub fn run(
    spec: &RotorSpec,
    choice: Option<(usize, reduce::ResidualCorrection)>,
) -> Result<Pipeline, fidelity::FidelityError> {
    let (rotor, full) = reference(spec)?;
    let base = options_for(spec);
    let (design, report) = match choice {
        None => fidelity::choose(&rotor, &base, &full)?,
        Some((modes, residual)) => {
            // the design checks `modes` against the DOFs first, so a count too large is not blamed on damping
            let d = reduce::design(&rotor, &reduce::DesignOptions { modes, residual, ..base })?;
            for (freqs, &speed_rpm) in full.freqs_hz.iter().zip(&full.options.speeds_rpm) {
                if freqs.len() < modes {
                    return Err(fidelity::FidelityError::TooFewModes {
                        speed_rpm,
                        found: freqs.len(),
                        needed: modes,
                        hint: overdamping_hint(spec),
                    });
                }
            }
            let r = fidelity::evaluate(&rotor, &d, &full);
            (d, r)
        }
    };
    let metrics = report
        .freq_error_max_pct
        .iter()
        .map(|&v| ("freq_error_max_pct", v))
        .chain([("frf_error_max_pct", report.frf_error_max_pct), ("orbit_error_pct", report.orbit_error_pct)]);
    for (metric, value) in metrics {
        if !value.is_finite() {
            return Err(fidelity::FidelityError::NonFinite { metric, value, hint: overdamping_hint(spec) });
        }
    }
    Ok(Pipeline { rotor, full, design, report })
}
