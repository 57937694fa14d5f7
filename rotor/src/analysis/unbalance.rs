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
use plots::{self as plot, Chart, Mark, Series};
use std::path::Path;

/// Complex amplitudes `[F_x, F_y]` of the unbalance force `m_u r_u Omega^2 [cos(Omega t + phi), sin(Omega t + phi)]`,
/// `f(t) = Re(F e^{i Omega t})`.
pub fn unbalance_force_xy(mass_radius_kg_m: f64, phase_rad: f64, speed_rad_s: f64) -> [C64; 2] {
    let a = C64::from_polar(mass_radius_kg_m * speed_rad_s * speed_rad_s, phase_rad);
    [a, C64::new(0.0, -1.0) * a]
}

/// Complex unbalance force vector `F` (all DOFs) at spin `speed_rad_s`.
pub fn unbalance_force(
    ndof: usize,
    node: usize,
    mass_radius_kg_m: f64,
    phase_rad: f64,
    speed_rad_s: f64,
) -> DVector<C64> {
    let mut f = DVector::from_element(ndof, C64::new(0.0, 0.0));
    let [fx, fy] = unbalance_force_xy(mass_radius_kg_m, phase_rad, speed_rad_s);
    f[dof(node, Dof::Ux)] = fx;
    f[dof(node, Dof::Uy)] = fy;
    f
}

/// Banded LU of the dynamic stiffness `K - w^2 M + i w (C + spin G)` at excitation `w_rad_s` and spin `spin_rad_s`.
pub fn dynamic_stiffness(
    m: &BandMatrix,
    c: &BandMatrix,
    k: &BandMatrix,
    g: &BandMatrix,
    w_rad_s: f64,
    spin_rad_s: f64,
) -> Result<ComplexBandLu, LinearError> {
    let singular = || LinearError::Singular { speed_rpm: rad_s_to_rpm(spin_rad_s) };
    // `i w (C + spin G)` as one real matrix times `i w`: the product order the committed design was generated with
    let mut cg = c.clone();
    cg.axpy(spin_rad_s, g).map_err(|e| arg_err("damping and gyroscopic matrices", e, "the same band shape"))?;
    let iw = C64::new(0.0, w_rad_s);
    ComplexBandLu::factor_combination(&[(iw * iw, m), (iw, &cg), (C64::new(1.0, 0.0), k)]).map_err(|_| singular())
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
    let lu = dynamic_stiffness(m, c, k, g, speed_rad_s, speed_rad_s)?;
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
            unbalance_phase_rad: self.unbalance.2,
            disc: Vec::new(),
            damper: Vec::new(),
            layout: self.layout.clone(),
            critical_rpm: Vec::new(),
            force: Vec::new(),
        };
        for &rpm in speeds_rpm {
            check_rpm("speed (rpm)", rpm)?;
            let q = self.unbalance_response(rpm_to_rad_s(rpm))?;
            out.force.push(self.transmitted_amplitude(&q, rpm_to_rad_s(rpm)));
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
    /// Angle of the unbalance (rad): the phase lags are measured from it.
    pub unbalance_phase_rad: f64,
    pub disc: Vec<NodeOrbit>,
    pub damper: Vec<NodeOrbit>,
    /// The rotor's stations and the damper clearance (drawn as a line) when known.
    pub layout: Option<crate::drawing::RotorLayout>,
    /// Critical speeds to mark on the plots, `(rpm, label)` (set by the caller; empty: none marked).
    pub critical_rpm: Vec<(f64, String)>,
    /// Force transmitted to ground at each speed (linear bearings and the linearised damper).
    pub force: Vec<TransmittedAmplitude>,
}

/// Amplitudes (the largest magnitude over a revolution, N) of the forces the housings carry in the linear steady
/// response: each bearing's `(k + i Omega c) u`, the damper's `i Omega c_d u`, and their vector sum.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TransmittedAmplitude {
    pub bearing_max_n: f64,
    pub damper_n: f64,
    pub total_n: f64,
}

/// Largest magnitude over a revolution of the rotating force `Re([fx, fy] e^{i w t})`: the semi-major axis.
fn force_amplitude(fx: C64, fy: C64) -> f64 {
    let (a, b) = orbit_radii(fx, fy);
    a + b
}

impl LinearRotor {
    /// The transmitted force amplitudes of a steady response `q` at `speed_rad_s`.
    pub fn transmitted_amplitude(&self, q: &DVector<C64>, speed_rad_s: f64) -> TransmittedAmplitude {
        let iw = C64::new(0.0, speed_rad_s);
        let (mut tx, mut ty) = (C64::new(0.0, 0.0), C64::new(0.0, 0.0));
        let mut bearing_max_n = 0.0f64;
        for b in &self.model.bearings {
            let fx = (C64::new(b.kx_n_m, 0.0) + iw * b.cx_ns_m) * q[dof(b.node, Dof::Ux)];
            let fy = (C64::new(b.ky_n_m, 0.0) + iw * b.cy_ns_m) * q[dof(b.node, Dof::Uy)];
            bearing_max_n = bearing_max_n.max(force_amplitude(fx, fy));
            tx += fx;
            ty += fy;
        }
        let c = iw * self.damper_c_ns_m;
        let (dx, dy) = (c * q[dof(self.damper_node, Dof::Ux)], c * q[dof(self.damper_node, Dof::Uy)]);
        tx += dx;
        ty += dy;
        TransmittedAmplitude { bearing_max_n, damper_n: force_amplitude(dx, dy), total_n: force_amplitude(tx, ty) }
    }
}

/// Phase lag of a response `x` behind the unbalance at angle `phase_rad`, degrees in `[0, 360)`.
pub fn phase_lag_deg(x: C64, phase_rad: f64) -> f64 {
    (phase_rad - x.arg()).to_degrees().rem_euclid(360.0)
}

/// `values` (degrees) made continuous: each step of more than 180 degrees is taken the other way round.
pub fn unwrap_deg(values: &[f64]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::with_capacity(values.len());
    let mut shift = 0.0;
    for (i, &v) in values.iter().enumerate() {
        if let Some(prev) = (0..i).rev().map(|j| values[j]).find(|p| p.is_finite()) {
            if v.is_finite() {
                let d = v - prev;
                if d > 180.0 {
                    shift -= 360.0;
                } else if d < -180.0 {
                    shift += 360.0;
                }
            }
        }
        out.push(v + shift);
    }
    out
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

    /// Phase lag (deg, unwrapped along speed; NaN where the amplitude is 0) of `x` or `y` of `orbits`.
    fn lag_deg(&self, orbits: &[NodeOrbit], y: bool) -> Vec<f64> {
        let raw: Vec<f64> = orbits
            .iter()
            .map(|o| {
                let v = if y { o.y } else { o.x };
                if v.norm() > 0.0 {
                    phase_lag_deg(v, self.unbalance_phase_rad)
                } else {
                    f64::NAN
                }
            })
            .collect();
        unwrap_deg(&raw)
    }

    /// Long-format CSV, one row per speed and location: `speed_rpm, location (disc|damper), node, x_amp_um,
    /// x_phase_lag_deg, y_amp_um, y_phase_lag_deg, major_um, minor_um, whirl, damper_c_ns_m`. Phase lags are
    /// behind the unbalance, unwrapped along speed; `damper_c_ns_m` is the linearised damper damping of the run
    /// (0: damper excluded).
    pub fn write_csv(&self, path: &Path) -> Result<(), LinearError> {
        let mut s = String::from(
            "speed_rpm,location,node,x_amp_um,x_phase_lag_deg,y_amp_um,y_phase_lag_deg,major_um,minor_um,whirl,damper_c_ns_m\n",
        );
        for (name, node, orbits) in [("disc", self.disc_node, &self.disc), ("damper", self.damper_node, &self.damper)] {
            let (lx, ly) = (self.lag_deg(orbits, false), self.lag_deg(orbits, true));
            for (k, (rpm, o)) in self.speeds_rpm.iter().zip(orbits).enumerate() {
                s.push_str(&format!(
                    "{rpm},{name},{node},{},{},{},{},{},{},{},{}\n",
                    o.x.norm() * 1e6,
                    lx[k],
                    o.y.norm() * 1e6,
                    ly[k],
                    o.major_m * 1e6,
                    o.minor_m * 1e6,
                    if o.forward { "forward" } else { "backward" },
                    self.damper_c_ns_m
                ));
            }
        }
        Ok(plot::write_text(path, &s)?)
    }

    fn damper_note(&self) -> String {
        if self.damper_c_ns_m > 0.0 {
            format!("damper linearised at {:.2} N s/m", self.damper_c_ns_m)
        } else {
            "damper excluded".into()
        }
    }

    /// Dashed lines at the critical speeds; those within 5 % of each other (a split pair) share one label.
    fn critical_marks(&self) -> Vec<Mark> {
        let mut marks = Vec::new();
        let mut last_labelled = f64::NEG_INFINITY;
        for (k, (rpm, _)) in self.critical_rpm.iter().enumerate() {
            let label = if *rpm > 1.05 * last_labelled {
                last_labelled = *rpm;
                let group: Vec<&str> = self.critical_rpm[k..]
                    .iter()
                    .take_while(|(r, _)| *r <= 1.05 * rpm)
                    .map(|(_, l)| l.as_str())
                    .collect();
                group.join(", ")
            } else {
                String::new()
            };
            marks.push(Mark::VLine { x: *rpm, label, color: Some(7) });
        }
        marks
    }

    /// The clearance line and critical-speed markers of the amplitude plots.
    fn amplitude_marks(&self, chart: &mut Chart) {
        if let Some(l) = &self.layout {
            chart.marks.push(Mark::HLine {
                y: l.damper_clearance_m * 1e6,
                label: format!("damper clearance c = {:.0} um", l.damper_clearance_m * 1e6),
                color: Some(3),
            });
        }
        chart.marks.extend(self.critical_marks());
    }

    pub fn write_png(&self, path: &Path) -> Result<(), LinearError> {
        let major = |v: &[NodeOrbit]| v.iter().map(|o| o.major_m * 1e6).collect::<Vec<f64>>();
        let mut chart = Chart::new(
            format!("Linear unbalance response ({})", self.damper_note()),
            "speed [rpm]",
            "orbit semi-major axis [um]",
        )
        .with(Series::line(format!("disc (node {})", self.disc_node), self.speeds_rpm.clone(), major(&self.disc)))
        .with(Series::line(
            format!("damper (node {})", self.damper_node),
            self.speeds_rpm.clone(),
            major(&self.damper),
        ));
        self.amplitude_marks(&mut chart);
        Ok(plot::line_chart(path, &chart)?)
    }

    /// Transmitted force against speed (`transmitted_force.png`) and its CSV (`speed_rpm, bearing_max_n,
    /// damper_n, total_n, unbalance_n, damper_c_ns_m`; `unbalance_n` the applied `m_u r_u Omega^2`).
    pub fn write_force(&self, png: &Path, csv: &Path, unbalance_kg_m: f64) -> Result<(), LinearError> {
        let x = self.speeds_rpm.clone();
        let f = |g: fn(&TransmittedAmplitude) -> f64| self.force.iter().map(g).collect::<Vec<f64>>();
        let unb: Vec<f64> = x.iter().map(|&rpm| unbalance_kg_m * rpm_to_rad_s(rpm).powi(2)).collect();
        let mut chart = Chart::new(
            format!("Force transmitted to ground, linear ({})", self.damper_note()),
            "speed [rpm]",
            "force amplitude [N]",
        )
        .with(Series::line("total (vector sum)", x.clone(), f(|t| t.total_n)).with_color(0))
        .with(Series::line("largest bearing", x.clone(), f(|t| t.bearing_max_n)).with_color(1))
        .with(Series::line("damper housing", x.clone(), f(|t| t.damper_n)).with_color(3))
        .with(Series::dashed("unbalance m_u r_u Omega^2", x.clone(), unb.clone()).with_color(7));
        chart.marks.extend(self.critical_marks());
        // four decades below the largest force: the start from rest (force ~ Omega^2) would take the rest
        let top = self.force.iter().map(|t| t.total_n).chain(unb.iter().copied()).fold(0.0, f64::max).max(1e-12);
        plot::line_chart(png, &chart.log_y().y_range(top * 1e-4, top * 1.5))?;
        let mut s = String::from("speed_rpm,bearing_max_n,damper_n,total_n,unbalance_n,damper_c_ns_m\n");
        for ((rpm, t), u) in x.iter().zip(&self.force).zip(&unb) {
            s.push_str(&format!("{rpm},{},{},{},{u},{}\n", t.bearing_max_n, t.damper_n, t.total_n, self.damper_c_ns_m));
        }
        Ok(plot::write_text(csv, &s)?)
    }

    /// Bode plot: orbit semi-major axis on a log scale with the damper clearance, over the phase lag of the x
    /// response behind the unbalance, for the disc and the damper.
    pub fn write_bode_png(&self, path: &Path) -> Result<(), LinearError> {
        let major = |v: &[NodeOrbit]| v.iter().map(|o| o.major_m * 1e6).collect::<Vec<f64>>();
        let x = self.speeds_rpm.clone();
        let (disc, damper) = (format!("disc (node {})", self.disc_node), format!("damper (node {})", self.damper_node));
        let mut mag = Chart::new(
            format!("Unbalance response, Bode ({})", self.damper_note()),
            "speed [rpm]",
            "orbit semi-major axis [um]",
        )
        .size(1100, 850)
        .log_y()
        .with(Series::line(disc.clone(), x.clone(), major(&self.disc)).with_color(0))
        .with(Series::line(damper.clone(), x.clone(), major(&self.damper)).with_color(1));
        self.amplitude_marks(&mut mag);
        let phase = Chart::new("", "speed [rpm]", "phase lag of x [deg]")
            .with(Series::line(disc, x.clone(), self.lag_deg(&self.disc, false)).with_color(0))
            .with(Series::dashed(damper, x, self.lag_deg(&self.damper, false)).with_color(1));
        let range = (self.speeds_rpm[0], self.speeds_rpm[self.speeds_rpm.len() - 1]);
        plot::stacked_charts(path, &[mag.x_range(range.0, range.1), phase.x_range(range.0, range.1)], &[3, 2])?;
        Ok(())
    }

    /// Polar plot of the disc's x response relative to the unbalance (`x e^{-i phase}`, um): the real part is
    /// in phase with the unbalance, the lag turns clockwise; critical speeds and a few speeds labelled.
    pub fn write_polar_png(&self, path: &Path) -> Result<(), LinearError> {
        let rel = |o: &NodeOrbit| o.x * C64::from_polar(1e6, -self.unbalance_phase_rad);
        let pts: Vec<C64> = self.disc.iter().map(rel).collect();
        let mut chart = Chart::new(
            format!("Disc x response, polar ({})", self.damper_note()),
            "in phase with the unbalance [um]",
            "quadrature [um]",
        )
        .with(Series::line(
            format!("disc x (node {})", self.disc_node),
            pts.iter().map(|p| p.re).collect(),
            pts.iter().map(|p| p.im).collect(),
        ));
        // speeds labelled at even steps of the length along the curve (even steps in speed crowd near the origin)
        let n = self.speeds_rpm.len();
        let mut arc = vec![0.0];
        for w in pts.windows(2) {
            arc.push(arc[arc.len() - 1] + (w[1] - w[0]).norm());
        }
        let total = arc[n - 1];
        let peak = (0..n).max_by(|&a, &b| pts[a].norm().total_cmp(&pts[b].norm())).unwrap_or(0);
        let mut labelled: Vec<usize> = (1..8)
            .filter_map(|k| arc.iter().position(|&s| s >= total * k as f64 / 8.0))
            .filter(|&i| (arc[i] - arc[peak]).abs() > total / 16.0)
            .collect();
        labelled.extend([peak, n - 1]);
        for k in labelled {
            chart.marks.push(Mark::Text {
                x: pts[k].re,
                y: pts[k].im,
                text: format!("{:.0} rpm", self.speeds_rpm[k]),
                offset_px: (6, 4),
                dot: true,
                color: Some(3),
            });
        }
        let r = pts.iter().map(|p| p.norm()).fold(0.0, f64::max).max(1e-9) * 1.15;
        plot::equal_axes_plot(path, &chart, (-r, r), (-r, r))?;
        Ok(())
    }

    /// `unbalance.json`, `unbalance.csv`, `unbalance.png`, `unbalance_bode.png`, `unbalance_polar.png`,
    /// `transmitted_force.png` and `transmitted_force.csv` in `dir`.
    pub fn write_all(&self, dir: &Path) -> Result<(), LinearError> {
        let json = serde_json::to_string_pretty(&self.to_json()).unwrap_or_default();
        plot::write_text(&dir.join("unbalance.json"), &json)?;
        self.write_csv(&dir.join("unbalance.csv"))?;
        self.write_bode_png(&dir.join("unbalance_bode.png"))?;
        self.write_polar_png(&dir.join("unbalance_polar.png"))?;
        let unb = self.layout.as_ref().map_or(f64::NAN, |l| l.unbalance_kg_m);
        self.write_force(&dir.join("transmitted_force.png"), &dir.join("transmitted_force.csv"), unb)?;
        self.write_png(&dir.join("unbalance.png"))
    }
}

/// `(z_mm, deflection_x_um, major_um)`, one entry per node.
pub type DeflectedShape = (Vec<f64>, Vec<f64>, Vec<f64>);

impl LinearRotor {
    /// The deflected shape of the steady unbalance response at `speed_rpm`, as `(z_mm, deflection_x_um,
    /// major_um)` per node: the x deflection at the instant the disc's x is at its positive extreme (signed), and
    /// the orbit semi-major axis (the envelope of the whirling shaft).
    pub fn deflected_shape(&self, speed_rpm: f64) -> Result<DeflectedShape, LinearError> {
        check_rpm("speed (rpm)", speed_rpm)?;
        let q = self.unbalance_response(rpm_to_rad_s(speed_rpm))?;
        let xd = q[dof(self.disc_node, Dof::Ux)];
        let turn = if xd.norm() > 0.0 { xd.conj() / xd.norm() } else { C64::new(1.0, 0.0) };
        let n = self.model.n_nodes;
        let z: Vec<f64> = self.model.node_z_m.iter().map(|z| z * 1e3).collect();
        let defl = (1..=n).map(|k| (q[dof(k, Dof::Ux)] * turn).re * 1e6).collect();
        let major = (1..=n).map(|k| NodeOrbit::from_response(&q, k).major_m * 1e6).collect();
        Ok((z, defl, major))
    }

    /// `deflected_shape_<name>.png` and `.csv` in `dir`: [`LinearRotor::deflected_shape`] at `speed_rpm`
    /// (`what` names the speed in the title, e.g. "first critical 1288 rpm"), with the rotor drawn below.
    pub fn write_deflected_shape(&self, dir: &Path, name: &str, speed_rpm: f64, what: &str) -> Result<(), LinearError> {
        let (z, defl, major) = self.deflected_shape(speed_rpm)?;
        let neg: Vec<f64> = major.iter().map(|v| -v).collect();
        let note = if self.damper_c_ns_m > 0.0 {
            format!("damper {:.2} N s/m", self.damper_c_ns_m)
        } else {
            "damper excluded".into()
        };
        let mut chart =
            Chart::new(format!("Deflected shape at the {what}"), "axial position z [mm]", "deflection [um]")
                .size(1100, 850)
                .with(Series::line(format!("x, disc at its extreme ({note})"), z.clone(), defl.clone()).with_color(0))
                .with(Series::dashed("orbit envelope (+/- semi-major axis)", z.clone(), major.clone()).with_color(7))
                .with(Series::dashed("", z.clone(), neg).with_color(7));
        let xr = (z[0], z[z.len() - 1]);
        match &self.layout {
            Some(l) => {
                chart.marks.extend(l.station_marks());
                let geo = l.geometry_chart("").x_range(xr.0, xr.1);
                plot::stacked_charts(
                    &dir.join(format!("deflected_shape_{name}.png")),
                    &[chart.x_range(xr.0, xr.1), geo],
                    &[3, 1],
                )?;
            }
            None => plot::line_chart(&dir.join(format!("deflected_shape_{name}.png")), &chart)?,
        }
        let mut s = String::from("speed_rpm,node,z_mm,deflection_x_um,major_um\n");
        for (k, ((z, d), m)) in z.iter().zip(&defl).zip(&major).enumerate() {
            s.push_str(&format!("{speed_rpm},{},{z},{d},{m}\n", k + 1));
        }
        Ok(plot::write_text(&dir.join(format!("deflected_shape_{name}.csv")), &s)?)
    }
}
