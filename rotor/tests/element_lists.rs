//! Element lists as ROSS takes them: `[[discs]]` and `[[bearings]]` beside the single-table forms.
//!
//! Truth: a one-entry list is the single table exactly; two equal discs at mirrored stations of a symmetric shaft
//! give mode shapes that are symmetric or antisymmetric; a stiff shaft on two soft bearings of different stiffness
//! has the bounce and rocking frequencies of a rigid body on two springs.

use rotor::analysis::LinearRotor;
use rotor::fe::{dof, Dof, FeModel};
use rotor::spec::{RotorSpec, SpecError};

const DISC: &str = "node = 48\nouter_diameter_m = 0.100\nthickness_m = 0.015\ndensity_kg_m3 = 7800.0\n";

fn spec(text: &str) -> RotorSpec {
    RotorSpec::from_toml_overrides(text).unwrap_or_else(|e| panic!("{text}\n{e}"))
}

fn field_of(text: &str) -> String {
    match RotorSpec::from_toml_overrides(text) {
        Err(SpecError::Invalid { field, .. }) => field,
        other => panic!("expected a range error for {text:?}, got {other:?}"),
    }
}

#[test]
fn one_entry_lists_equal_the_single_tables_exactly() {
    let single = spec(&format!("[disc]\n{DISC}"));
    let listed = spec(&format!(
        "[[discs]]\n{DISC}\n[[bearings]]\nnode = 6\nkx_n_m = 5.0e7\nky_n_m = 7.0e7\ncx_ns_m = 500.0\ncy_ns_m = 500.0\n\
         [[bearings]]\nnode = 72\nkx_n_m = 5.0e7\nky_n_m = 7.0e7\ncx_ns_m = 500.0\ncy_ns_m = 500.0\n"
    ));
    assert!(listed.disc.is_none() && listed.discs.len() == 1);
    let (a, b) = (FeModel::assemble(&single).unwrap(), FeModel::assemble(&listed).unwrap());
    assert_eq!(a.dense(), b.dense(), "M, K, C, G");
    assert_eq!((a.discs.clone(), a.bearings.clone()), (b.discs.clone(), b.bearings.clone()));
    let mu = Some(single.sfd.mu_f_pa_s);
    let (la, lb) = (LinearRotor::new(&single, mu).unwrap(), LinearRotor::new(&listed, mu).unwrap());
    assert_eq!(la.damped_frequencies_hz(100.0).unwrap(), lb.damped_frequencies_hz(100.0).unwrap());
    assert_eq!(la.disc_probe_dofs(), lb.disc_probe_dofs());
    // and the single table of the file is the default rig's, unchanged
    assert_eq!(FeModel::assemble(&single).unwrap(), FeModel::assemble(&RotorSpec::default()).unwrap());
    // the list form prints and loads back to itself
    assert_eq!(RotorSpec::from_toml_full(&listed.to_toml()).unwrap(), listed);
}

/// A uniform 10 mm shaft of 20 elements on two equal orthotropic bearings at its ends, the damper at mid-span.
fn symmetric_shaft(disc_nodes: [usize; 2]) -> RotorSpec {
    let disc = |n: usize| {
        format!("[[discs]]\nnode = {n}\nouter_diameter_m = 0.08\nthickness_m = 0.02\ndensity_kg_m3 = 7800.0\n")
    };
    let bearing =
        |n: usize| format!("[[bearings]]\nnode = {n}\nkx_n_m = 1.0e6\nky_n_m = 1.5e6\ncx_ns_m = 0.0\ncy_ns_m = 0.0\n");
    spec(&format!(
        "[shaft]\nlength_m = 0.6\nn_elements = 20\nsegments = [{{first_element = 1, last_element = 20, diameter_mm = 10.0}}]\n\
         [foundation]\nnodes = [1, 21]\n[sfd]\nnode = 11\n[unbalance]\nnode = {}\n{}{}{}{}",
        disc_nodes[0],
        disc(disc_nodes[0]),
        disc(disc_nodes[1]),
        bearing(1),
        bearing(21)
    ))
}

/// Worst over the first `modes` undamped modes of `min(|u(n) - u(22 - n)|, |u(n) + u(22 - n)|) / max |u|`.
fn asymmetry(spec: &RotorSpec, modes: usize) -> f64 {
    let r = LinearRotor::new(spec, None).unwrap();
    let mut worst: f64 = 0.0;
    for k in 0..modes {
        let phi = r.phi.column(k);
        let u = |n: usize, d: Dof| phi[dof(n, d)];
        let scale = (1..=21).flat_map(|n| [u(n, Dof::Ux).abs(), u(n, Dof::Uy).abs()]).fold(0.0, f64::max);
        let (mut sym, mut anti) = (0.0f64, 0.0f64);
        for n in 1..=21 {
            for d in [Dof::Ux, Dof::Uy] {
                sym = sym.max((u(n, d) - u(22 - n, d)).abs());
                anti = anti.max((u(n, d) + u(22 - n, d)).abs());
            }
        }
        worst = worst.max(sym.min(anti) / scale);
    }
    worst
}

#[test]
fn two_discs_at_mirrored_stations_give_symmetric_or_antisymmetric_modes() {
    let s = symmetric_shaft([6, 16]);
    assert_eq!(FeModel::assemble(&s).unwrap().discs.len(), 2);
    let a = asymmetry(&s, 8);
    assert!(a < 1e-8, "mirrored discs: asymmetry {a:e}");
    // the check sees a disc one station off
    let off = asymmetry(&symmetric_shaft([6, 15]), 8);
    assert!(off > 1e-3, "discs at 6 and 15: asymmetry only {off:e}");
}

#[test]
fn stiff_shaft_on_two_soft_bearings_has_the_rigid_body_frequencies() {
    // 50 mm x 0.5 m steel shaft (bending stiffness ~2e7 N/m) on 2 and 5 kN/m: rigid to ~1e-4
    let (k1, k2) = (2.0e3, 5.0e3);
    let text = |k1: f64, k2: f64| {
        format!(
            "[shaft]\nlength_m = 0.5\nn_elements = 10\nsegments = [{{first_element = 1, last_element = 10, diameter_mm = 50.0}}]\n\
             [foundation]\nnodes = [1, 11]\n[sfd]\nnode = 5\n[unbalance]\nnode = 8\n\
             [disc]\nnode = 8\nouter_diameter_m = 0.2\nthickness_m = 0.03\ndensity_kg_m3 = 7800.0\n\
             [[bearings]]\nnode = 1\nkx_n_m = {k1:e}\nky_n_m = {k1:e}\ncx_ns_m = 0.0\ncy_ns_m = 0.0\n\
             [[bearings]]\nnode = 11\nkx_n_m = {k2:e}\nky_n_m = {k2:e}\ncx_ns_m = 0.0\ncy_ns_m = 0.0\n"
        )
    };
    let s = spec(&text(k1, k2));
    let r = LinearRotor::new(&s, None).unwrap();
    // rigid body: shaft (rho A L, centre L/2, rho A L^3/12 + rho I L) plus the disc (m_d at z_d, I_d)
    let (l, d, rho) = (0.5, 0.05, s.material.density_kg_m3);
    let (area, i_area) = (std::f64::consts::PI * d * d / 4.0, std::f64::consts::PI * d.powi(4) / 64.0);
    let ms = rho * area * l;
    let (md, id, _) = s.disc_properties().unwrap();
    let zd = 0.7 * l;
    let m = ms + md;
    let zg = (ms * l / 2.0 + md * zd) / m;
    let ig = ms * l * l / 12.0 + rho * i_area * l + ms * (l / 2.0 - zg).powi(2) + id + md * (zd - zg).powi(2);
    let rigid = |k1: f64, k2: f64| {
        let (a, b) = (zg, l - zg);
        let (k11, k12, k22) = (k1 + k2, k2 * b - k1 * a, k1 * a * a + k2 * b * b);
        // det(K - w^2 diag(m, I_G)) = 0
        let (qa, qb, qc) = (m * ig, -(m * k22 + ig * k11), k11 * k22 - k12 * k12);
        let disc = (qb * qb - 4.0 * qa * qc).sqrt();
        [((-qb - disc) / (2.0 * qa)).sqrt(), ((-qb + disc) / (2.0 * qa)).sqrt()]
    };
    let exact = rigid(k1, k2);
    // each rigid mode appears once per plane (x and y alike)
    let fe = [r.omega_rad_s[0], r.omega_rad_s[1], r.omega_rad_s[2], r.omega_rad_s[3]];
    for (j, w) in fe.iter().enumerate() {
        let e = exact[j / 2];
        assert!(((w - e) / e).abs() < 1e-3, "mode {j}: FE {w} rad/s vs rigid body {e} rad/s");
    }
    // the bearings keep their own stiffness: swapped, the closed form moves by far more than the tolerance
    let swapped = rigid(k2, k1);
    assert!(((swapped[1] - exact[1]) / exact[1]).abs() > 1e-2, "{swapped:?} vs {exact:?}");
    let first = r.omega_rad_s[4];
    assert!(first > 20.0 * exact[1], "first bending mode {first} rad/s not far above the rigid modes");
}

#[test]
fn bad_lists_name_the_entry() {
    let b = |n: usize| {
        format!("[[bearings]]\nnode = {n}\nkx_n_m = 5.0e7\nky_n_m = 7.0e7\ncx_ns_m = 500.0\ncy_ns_m = 500.0\n")
    };
    assert_eq!(field_of(&format!("{}{}", b(6), b(6))), "bearings[1].node");
    assert_eq!(field_of(&format!("{}{}", b(6), b(90))), "bearings[1].node");
    assert_eq!(field_of(&format!("{}{}", b(6), b(40))), "bearings[1].node", "on the damper node sfd.node = 40");
    assert_eq!(
        field_of("[[bearings]]\nnode = 6\nkx_n_m = -1.0\nky_n_m = 7.0e7\ncx_ns_m = 500.0\ncy_ns_m = 500.0\n"),
        "bearings[0].kx_n_m"
    );
    assert_eq!(field_of(&format!("[[discs]]\n{DISC}\n[[discs]]\n{}", DISC.replace("48", "90"))), "discs[1].node");
    assert_eq!(field_of(&format!("[[discs]]\n{DISC}\n[[discs]]\n{DISC}")), "discs[1].node");
    assert_eq!(
        field_of(&format!("[[discs]]\n{DISC}\n[[discs]]\n{}", DISC.replace("0.100", "1e3"))),
        "discs[1].outer_diameter_m"
    );
    assert_eq!(field_of(&format!("[disc]\nnode = 48\n[[discs]]\n{DISC}")), "discs");
    // an unknown key inside an entry is a parse error naming it
    let e = RotorSpec::from_toml_overrides("[[bearings]]\nnode = 6\nkxx = 1.0\n").unwrap_err();
    assert!(matches!(e, SpecError::Parse(ref m) if m.contains("kxx")), "{e}");
}

#[test]
fn the_layout_draws_every_disc_and_every_bearing_with_its_own_coefficients() {
    use rotor::drawing::RotorLayout;
    let mut s = symmetric_shaft([6, 16]);
    s.bearings = rotor::spec::BearingSet::List(vec![
        rotor::spec::Bearing { node: 1, kx_n_m: 1.0e6, ky_n_m: 1.5e6, cx_ns_m: 10.0, cy_ns_m: 20.0 },
        rotor::spec::Bearing { node: 21, kx_n_m: 3.0e6, ky_n_m: 4.0e6, cx_ns_m: 30.0, cy_ns_m: 40.0 },
    ]);
    let l = RotorLayout::of(&s);
    assert_eq!(l.discs.iter().map(|d| d.node).collect::<Vec<_>>(), [6, 16]);
    // each disc's mass from its own annulus: 0.08 m OD, 10 mm bore (the shaft), 20 mm thick, steel
    let m = 7800.0 * std::f64::consts::PI * (0.04f64.powi(2) - 0.005f64.powi(2)) * 0.02;
    assert!(l.discs.iter().all(|d| (d.mass_kg - m).abs() < 1e-12 * m), "{:?}", l.discs);
    let labels: Vec<String> = l.stations().into_iter().map(|s| s.1).collect();
    assert_eq!(labels, ["B1", "B2", "D1", "D2", "MRSFD"]);
    let rows = l.data_rows();
    let row = |k: &str| rows.iter().find(|r| r.0 == k).map(|r| r.1.clone()).unwrap_or_default();
    assert!(row("D2").starts_with("node 16 "), "{rows:?}");
    assert!(row("bearing B2").contains("3.000e6 / 4.000e6 N/m") && row("bearing B2").contains("30 / 40 N s/m"));
    let chart = l.geometry_chart("two discs");
    let texts: Vec<String> = chart
        .marks
        .iter()
        .filter_map(|m| if let plots::Mark::Text { text, .. } = m { Some(text.clone()) } else { None })
        .collect();
    assert!(texts.iter().any(|t| t.starts_with("D1, node 6")) && texts.iter().any(|t| t.starts_with("D2, node 16")));
}
