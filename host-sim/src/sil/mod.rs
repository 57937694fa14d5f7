//! Software-in-the-loop: the full nonlinear FE plant drives the unmodified `controller_core::Controller` through
//! encoded frames, exactly as the firmware would over a UART.
//!
//! Per control period: integrate the plant; sample the four probes and the coil current through the measurement
//! chain ([`sensors`]); encode a sensor frame; hand the bytes to a [`transport::Transport`] (in process here, a serial
//! link to the MCU or QEMU for processor-in-the-loop); decode the actuator frame; apply the commanded current through
//! the driver and fluid lags ([`actuator`]). Host-only full-state reference laws ([`reference`]) run the paper's
//! formulation on the plant's true state, so the cost of the reduced model and the observer is visible.

pub mod actuator;
/// A law by its name (the core's one map, `LawKind::from_name`) for a command line; the error lists every name.
pub fn parse_law(name: &str) -> Result<controller_core::law::LawKind, String> {
    use controller_core::law::LawKind;
    LawKind::from_name(name)
        .ok_or_else(|| format!("unknown law `{name}`; expected one of {}", LawKind::NAMES.join(", ")))
}

pub mod cases;
pub mod experiments;
pub mod link;
pub mod plots;
pub mod reference;
pub mod run;
pub mod scenario;
pub mod sensors;
pub mod stats;
pub mod step;
pub mod table;
pub mod tracking;
pub mod transport;

/// A bad SIL setting or a failure of the loop.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SilError {
    #[error("invalid `{field}` = {value}: expected {expected}")]
    Invalid { field: String, value: String, expected: String },
    #[error("{0}")]
    Plant(String),
    #[error("transport: {0}")]
    Transport(String),
}

/// The design of `spec`: the built-in one for the built-in rig, else cached or made now (progress on stderr).
pub fn design_for(spec: &rotor::spec::RotorSpec) -> Result<std::sync::Arc<reduced_model::design::Design>, SilError> {
    reduced_model::cache::for_rig(spec, &mut |m| eprintln!("{m}"))
        .map(std::sync::Arc::new)
        .map_err(|e| SilError::Plant(format!("designing the rig: {e}")))
}

/// The design in `dir` (written by `reduced-model design`), refused unless it is `spec`'s (its fingerprint, with
/// the default settings or its recorded ones) and made for the rig's control period: `--design` of the SIL and
/// PIL commands, checked before any run.
pub fn design_in(
    dir: &std::path::Path,
    spec: &rotor::spec::RotorSpec,
) -> Result<std::sync::Arc<reduced_model::design::Design>, SilError> {
    let design = reduced_model::design::Design::load_for(dir, spec, &reduced_model::design::DesignSettings::default())
        .map_err(|e| SilError::Plant(format!("`--design`: {e}")))?;
    link::check_design_period(spec.controller.period_s(), design.summary.period_s)?;
    Ok(std::sync::Arc::new(design))
}

impl From<rotor::spec::SpecError> for SilError {
    fn from(e: rotor::spec::SpecError) -> Self {
        match e {
            rotor::spec::SpecError::Invalid { field, value, expected } => SilError::Invalid { field, value, expected },
            other => SilError::Plant(other.to_string()),
        }
    }
}

impl SilError {
    pub(crate) fn invalid(field: &str, value: impl std::fmt::Display, expected: &str) -> Self {
        SilError::Invalid { field: field.to_string(), value: value.to_string(), expected: expected.to_string() }
    }
}
