//! A small FE rotor for the unit tests: few enough DOFs to keep every mode, and every ingredient of the real one
//! (two planes, stiffer in y, a disc with gyroscopics, the damper's damping at its own node).

use rotor::analysis::LinearRotor;
use rotor::fe::{BeamElement, BearingElement, DiscElement, FeModel};

/// Three 0.2 m elements of a 10 mm shaft (16 DOFs, highest mode ~1 kHz), bearings at both ends, the damper at
/// node 2 (20 N s/m), the disc and the unbalance at node 3.
pub fn small_rotor() -> LinearRotor {
    let elements = (1..=3)
        .map(|node| BeamElement {
            node,
            length_m: 0.2,
            diameter_m: 0.01,
            density_kg_m3: 7800.0,
            youngs_modulus_pa: 2.0e11,
            rotary_inertia: true,
            gyroscopic: true,
            shear: None,
        })
        .collect();
    let disc = DiscElement { node: 3, mass_kg: 0.5, diametral_inertia_kg_m2: 3e-4, polar_inertia_kg_m2: 6e-4 };
    let bearing = |node| BearingElement { node, kx_n_m: 1.0e5, ky_n_m: 1.2e5, cx_ns_m: 0.0, cy_ns_m: 0.0 };
    let model = FeModel::from_elements(elements, vec![disc], vec![bearing(1), bearing(4)]).expect("valid elements");
    LinearRotor::from_model(model, 2, 20.0, 3, (3, 1e-4, 0.3)).expect("valid nodes")
}
