//! Linear steady-state unbalance response in the frequency domain.
//!
//! The unbalance force at its node is `m_u r_u Omega^2 [cos(Omega t + phi), sin(Omega t + phi)]` (spin +z, x -> y,
//! errata section 7), i.e. `f(t) = Re(F e^{i Omega t})` with `F_x = m_u r_u Omega^2 e^{i phi}` and
//! `F_y = -i m_u r_u Omega^2 e^{i phi}`. The steady response is `q(t) = Re(Q e^{i Omega t})` with
//! `(K - Omega^2 M + i Omega (C + Omega G)) Q = F`, solved by the banded complex LU.

use super::cband::{ComplexBandLu, C64};
use super::{arg_err, check_rpm, orbit_radii, LinearError, LinearRotor};
use crate::band::BandMatrix;
use crate::fe::{dof, Dof, FeModel};
use crate::spec::{rad_s_to_rpm, rpm_to_rad_s, RotorSpec};
use nalgebra::DVector;
use plots::{self as plot, Chart, Series};
use std::path::Path;

/// Complex unbalance force vector `F` (all DOFs) at spin `speed_rad_s`.
pub fn unbalance_force(
    ndof: usize,
    node: usize,
    mass_radius_kg_m: f64,
    phase_rad: f64,
    speed_rad_s: f64,
) -> DVector<C64> {
    let mut f = DVector::from_element(ndof, C64::new(0.0, 0.0));
    let a = C64::from_polar(mass_radius_kg_m * speed_rad_s * speed_rad_s, phase_rad);
    f[dof(node, Dof::Ux)] = a;
    f[dof(node, Dof::Uy)] = C64::new(0.0, -1.0) * a;
    f
}

/// `(K - Omega^2 M + i Omega (C + Omega G)) Q = F` by the banded complex LU: the one steady-state solve of the
/// linear analyses and of the plant's linear start state.
pub fn solve_steady(
    m: &BandMatrix,
    c: &BandMatrix,
    k: &BandMatrix,
    g: &BandMatrix,
    f: &DVector<C64>,
    speed_rad_s: f64,
) -> Result<DVector<C64>, LinearError> {
    let iw = C64::new(0.0, speed_rad_s);
    let terms = [(iw * iw, m), (iw, c), (iw * speed_rad_s, g), (C64::new(1.0, 0.0), k)];
    let lu = ComplexBandLu::factor_combination(&terms)
        .map_err(|_| LinearError::Singular { speed_rpm: rad_s_to_rpm(speed_rad_s) })?;
    let q = lu.solve(f);
    if q.iter().all(|v| v.re.is_finite() && v.im.is_finite()) {
        Ok(q)
    } else {
        Err(LinearError::Singular { speed_rpm: rad_s_to_rpm(speed_rad_s) })
    }
}

/// Complex amplitudes `Q` at all DOFs of the steady unbalance response of `model` as assembled (bearing damping
/// only, no damper) to the unbalance of `spec`, at spin `speed_rad_s`: `q(t) = Re(Q e^{i Omega t})`.
pub fn unbalance_response(model: &FeModel, spec: &RotorSpec, speed_rad_s: f64) -> Result<DVector<C64>, LinearError> {
    if !(speed_rad_s.is_finite() && speed_rad_s >= 0.0) {
        return Err(arg_err("speed (rad/s)", speed_rad_s, "a finite speed >= 0"));
    }
    let u = &spec.unbalance;
    if !(1..=model.n_nodes).contains(&u.node) {
        return Err(arg_err("unbalance.node", u.node, format!("a node in 1..={}", model.n_nodes)));
    }
    let f = unbalance_force(model.ndof, u.node, u.mass_radius_kg_m, u.phase_rad, speed_rad_s);
    solve_steady(&model.m, &model.c, &model.k, &model.g, &f, speed_rad_s)
}

impl LinearRotor {
    /// Complex amplitudes at all DOFs of the unbalance response of this linear rotor (including the linearised
    /// damper when it was requested).
    pub fn unbalance_response(&self, speed_rad_s: f64) -> Result<DVector<C64>, LinearError> {
        if !(speed_rad_s.is_finite() && speed_rad_s >= 0.0) {
            return Err(arg_err("speed (rad/s)", speed_rad_s, "a finite speed >= 0"));
        }
        let (node, mr, phase) = self.unbalance;
        let f = unbalance_force(self.ndof(), node, mr, phase, speed_rad_s);
        solve_steady(&self.model.m, &self.c, &self.model.k, &self.model.g, &f, speed_rad_s)
    }

    /// Unbalance response at the disc and the damper over `speeds_rpm`.
    pub fn unbalance_sweep(&self, speeds_rpm: &[f64]) -> Result<UnbalanceSweep, LinearError> {
        if speeds_rpm.is_empty() {
            return Err(arg_err("speeds", "[]", "at least one speed"));
        }
        let mut out = UnbalanceSweep {
            speeds_rpm: speeds_rpm.to_vec(),
            disc_node: self.disc_node,
            damper_node: self.damper_node,
            damper_c_ns_m: self.damper_c_ns_m,
            disc: Vec::new(),
            damper: Vec::new(),
        };
        for &rpm in speeds_rpm {
            check_rpm("speed (rpm)", rpm)?;
            let q = self.unbalance_response(rpm_to_rad_s(rpm))?;
            out.disc.push(NodeOrbit::from_response(&q, self.disc_node));
            out.damper.push(NodeOrbit::from_response(&q, self.damper_node));
        }
        Ok(out)
    }
}

/// Steady orbit of one node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NodeOrbit {
    pub x: C64,
    pub y: C64,
    /// Semi-major axis of the orbit ellipse (m).
    pub major_m: f64,
    /// Semi-minor axis (m).
    pub minor_m: f64,
    /// Forward (x -> y) orbit.
    pub forward: bool,
}

impl NodeOrbit {
    pub fn from_response(q: &DVector<C64>, node: usize) -> NodeOrbit {
        let (x, y) = (q[dof(node, Dof::Ux)], q[dof(node, Dof::Uy)]);
        let (rf, rb) = orbit_radii(x, y);
        NodeOrbit { x, y, major_m: rf + rb, minor_m: (rf - rb).abs(), forward: rf >= rb }
    }
}

/// Unbalance response curve.
#[derive(Debug, Clone)]
pub struct UnbalanceSweep {
    pub speeds_rpm: Vec<f64>,
    pub disc_node: usize,
    pub damper_node: usize,
    pub damper_c_ns_m: f64,
    pub disc: Vec<NodeOrbit>,
    pub damper: Vec<NodeOrbit>,
}

impl UnbalanceSweep {
    pub fn to_json(&self) -> serde_json::Value {
        let pts: Vec<serde_json::Value> = self
            .speeds_rpm
            .iter()
            .zip(self.disc.iter().zip(&self.damper))
            .map(|(rpm, (d, s))| {
                serde_json::json!({
                    "rpm": rpm,
                    "disc_major_um": d.major_m * 1e6,
                    "disc_minor_um": d.minor_m * 1e6,
                    "disc_x_um": d.x.norm() * 1e6,
                    "disc_y_um": d.y.norm() * 1e6,
                    "disc_phase_x_rad": d.x.arg(),
                    "damper_major_um": s.major_m * 1e6,
                })
            })
            .collect();
        serde_json::json!({
            "disc_node": self.disc_node,
            "damper_node": self.damper_node,
            "damper_c_ns_m": self.damper_c_ns_m,
            "response": pts,
        })
    }

    pub fn table(&self) -> String {
        let mut out = format!(
            "Unbalance response (disc node {}, damper node {})\n   speed [rpm]   disc major [um]  disc minor [um]  damper major [um]\n",
            self.disc_node, self.damper_node
        );
        for (rpm, (d, s)) in self.speeds_rpm.iter().zip(self.disc.iter().zip(&self.damper)) {
            out.push_str(&format!(
                "{:14.1} {:17.4} {:16.4} {:18.4}\n",
                rpm,
                d.major_m * 1e6,
                d.minor_m * 1e6,
                s.major_m * 1e6
            ));
        }
        out
    }

    pub fn write_csv(&self, path: &Path) -> Result<(), LinearError> {
        let col = |f: &dyn Fn(&NodeOrbit) -> f64, v: &[NodeOrbit]| v.iter().map(f).collect::<Vec<f64>>();
        let um = 1e6;
        let cols = [
            self.speeds_rpm.clone(),
            col(&|o| o.major_m * um, &self.disc),
            col(&|o| o.minor_m * um, &self.disc),
            col(&|o| o.x.norm() * um, &self.disc),
            col(&|o| o.x.arg(), &self.disc),
            col(&|o| o.y.norm() * um, &self.disc),
            col(&|o| o.y.arg(), &self.disc),
            col(&|o| o.major_m * um, &self.damper),
            col(&|o| o.minor_m * um, &self.damper),
        ];
        let refs: Vec<&[f64]> = cols.iter().map(|c| c.as_slice()).collect();
        Ok(plot::write_csv(
            path,
            &[
                "speed_rpm",
                "disc_major_um",
                "disc_minor_um",
                "disc_x_amp_um",
                "disc_x_phase_rad",
                "disc_y_amp_um",
                "disc_y_phase_rad",
                "damper_major_um",
                "damper_minor_um",
            ],
            &refs,
        )?)
    }

    pub fn write_png(&self, path: &Path) -> Result<(), LinearError> {
        let major = |v: &[NodeOrbit]| v.iter().map(|o| o.major_m * 1e6).collect::<Vec<f64>>();
        let chart = Chart::new("Linear unbalance response", "speed [rpm]", "orbit semi-major axis [um]")
            .with(Series::line(format!("disc (node {})", self.disc_node), self.speeds_rpm.clone(), major(&self.disc)))
            .with(Series::line(
                format!("damper (node {})", self.damper_node),
                self.speeds_rpm.clone(),
                major(&self.damper),
            ));
        Ok(plot::line_chart(path, &chart)?)
    }

    /// `unbalance.json`, `unbalance.csv` and `unbalance.png` in `dir`.
    pub fn write_all(&self, dir: &Path) -> Result<(), LinearError> {
        let json = serde_json::to_string_pretty(&self.to_json()).unwrap_or_default();
        plot::write_text(&dir.join("unbalance.json"), &json)?;
        self.write_csv(&dir.join("unbalance.csv"))?;
        self.write_png(&dir.join("unbalance.png"))
    }
}
