//! Fuzzy identification of the MRSFD (paper section 6): the corrected radial and tangential damper coefficients
//! B_r(eps), B_t(eps) per unit viscosity and per unit whirl rate are each modelled by a 4-rule Takagi-Sugeno system,
//! initialised by fuzzy C-means clustering and refined by ANFIS hybrid learning, then exported to `controller-core`.
//!
//! The generic pieces ([`fcm`], [`ts`], [`lse`], [`anfis`], [`metrics`]) know nothing about the damper; [`data`],
//! [`identify`], [`codegen`], [`report`], [`plots`] and [`cli`] apply them to it.

pub mod anfis;
pub mod cli;
pub mod codegen;
pub mod data;
pub mod error;
pub mod fcm;
pub mod identify;
pub mod lse;
pub mod metrics;
pub mod plots;
pub mod report;
pub mod ts;

pub use error::IdentError;
