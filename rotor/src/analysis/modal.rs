//! Damped complex modes at one spin speed, with whirl classification from the eigenvector orbit.
//!
//! A mode is an eigenvalue `s = sigma + i w` (w > 0) of the state-space system. Reported: damped frequency
//! `w / 2 pi`, damping ratio `-sigma / |s|`, logarithmic decrement `-2 pi sigma / w`, and the whirl. The whirl is
//! read at the node with the largest translational amplitude (the disc for the first bending pair): the orbit
//! `Re([a, b] e^{i w t})` splits into a forward circle of radius `|a + i b| / 2` and a backward one of radius
//! `|a - i b| / 2`; `kappa = (r_f - r_b) / (r_f + r_b)` is the signed minor/major axis ratio, +1 circular forward,
//! -1 circular backward, 0 a straight line.

use super::cband::{combination_mul, ComplexBandLu, C64};
use super::{arg_err, orbit_radii, LinearError, LinearRotor};
use crate::fe::{dof, Dof};
use crate::spec::{rad_s_to_rpm, rpm_to_rad_s};
use nalgebra::DVector;
use plots::{self as plot, Chart, Series};
use serde::Serialize;
use std::path::Path;

/// Below this |kappa| (minor/major axis ratio) an orbit is called planar: a straight-line whirl within 0.1 %.
pub const PLANAR_KAPPA: f64 = 1e-3;

/// Direction of the whirl orbit relative to the spin (+z, x -> y).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Whirl {
    Forward,
    Backward,
    Planar,
}

impl Whirl {
    pub fn from_kappa(kappa: f64) -> Whirl {
        if kappa.abs() < PLANAR_KAPPA {
            Whirl::Planar
        } else if kappa > 0.0 {
            Whirl::Forward
        } else {
            Whirl::Backward
        }
    }
    pub fn as_str(self) -> &'static str {
        match self {
            Whirl::Forward => "forward",
            Whirl::Backward => "backward",
            Whirl::Planar => "planar",
        }
    }
}

/// One damped mode.
#[derive(Debug, Clone)]
pub struct Mode {
    /// 1-based position in frequency order.
    pub index: usize,
    /// Eigenvalue `sigma + i w` in rad/s.
    pub eigenvalue: C64,
    /// Damped natural frequency `w / 2 pi`.
    pub freq_hz: f64,
    /// Undamped-equivalent frequency `|s| / 2 pi`.
    pub natural_freq_hz: f64,
    pub damping_ratio: f64,
    pub log_dec: f64,
    pub whirl: Whirl,
    /// Signed minor/major axis ratio of the orbit at `ref_node`.
    pub kappa: f64,
    /// 1-based node where the whirl was read (largest translational amplitude).
    pub ref_node: usize,
    /// Displacement part of the eigenvector (all `ndof` DOFs), scaled so that the largest translation at
    /// `ref_node` is 1 (real).
    pub shape: DVector<C64>,
    /// Relative residual `|T(s) x| / (|s^2 M x| + |s D x| + |K x|)` of the polished eigenpair.
    pub residual: f64,
}

impl Mode {
    pub(crate) fn new(index: usize, s: C64, mut shape: DVector<C64>, residual: f64) -> Mode {
        let n_nodes = shape.len() / 4;
        let amp = |n: usize| shape[dof(n, Dof::Ux)].norm_sqr() + shape[dof(n, Dof::Uy)].norm_sqr();
        let ref_node = (1..=n_nodes).max_by(|&a, &b| amp(a).total_cmp(&amp(b))).unwrap_or(1);
        let (a, b) = (shape[dof(ref_node, Dof::Ux)], shape[dof(ref_node, Dof::Uy)]);
        let pivot = if a.norm() >= b.norm() { a } else { b };
        if pivot.norm() > 0.0 {
            let scale = C64::new(1.0, 0.0) / pivot;
            shape.iter_mut().for_each(|v| *v *= scale);
        }
        let (a, b) = (shape[dof(ref_node, Dof::Ux)], shape[dof(ref_node, Dof::Uy)]);
        let (rf, rb) = orbit_radii(a, b);
        let kappa = if rf + rb > 0.0 { (rf - rb) / (rf + rb) } else { 0.0 };
        let wn = s.norm();
        Mode {
            index,
            eigenvalue: s,
            freq_hz: s.im / (2.0 * std::f64::consts::PI),
            natural_freq_hz: wn / (2.0 * std::f64::consts::PI),
            damping_ratio: if wn > 0.0 { -s.re / wn } else { 0.0 },
            log_dec: -2.0 * std::f64::consts::PI * s.re / s.im,
            whirl: Whirl::from_kappa(kappa),
            kappa,
            ref_node,
            shape,
            residual,
        }
    }

    /// The shape as a signed deflection line (index = node - 1): the real part of the translation in the direction
    /// (x or y) of the largest component at `ref_node`, whose value there is 1 (see [`Mode::new`]). This is the
    /// deflected shape at the instant the reference node is at its extreme, so nodes show as sign changes (not as
    /// the cusps of an orbit size).
    pub fn signed_shape(&self) -> Vec<f64> {
        let (a, b) = (self.shape[dof(self.ref_node, Dof::Ux)], self.shape[dof(self.ref_node, Dof::Uy)]);
        let d = if a.norm() >= b.norm() { Dof::Ux } else { Dof::Uy };
        (1..=self.shape.len() / 4).map(|n| self.shape[dof(n, d)].re).collect()
    }

    /// Number of sign changes of [`Mode::signed_shape`] between `from` and `to` (1-based nodes, inclusive),
    /// ignoring values within `tol` of zero (the fixed points of a support).
    pub fn sign_changes(&self, from: usize, to: usize, tol: f64) -> usize {
        let s = self.signed_shape();
        let vals: Vec<f64> = (from.max(1)..=to.min(s.len())).map(|n| s[n - 1]).filter(|v| v.abs() > tol).collect();
        vals.windows(2).filter(|w| (w[0] > 0.0) != (w[1] > 0.0)).count()
    }

    /// Orbit semi-major axis at every node (index = node - 1), in the shape's scaling.
    pub fn major_axis_by_node(&self) -> Vec<f64> {
        (1..=self.shape.len() / 4)
            .map(|n| {
                let (rf, rb) = orbit_radii(self.shape[dof(n, Dof::Ux)], self.shape[dof(n, Dof::Uy)]);
                rf + rb
            })
            .collect()
    }
}

/// Modal assurance criterion `|a^H b|^2 / (|a|^2 |b|^2)` of two complex shapes: 1 for the same shape up to a
/// complex factor, 0 for orthogonal shapes. A forward and a backward circular orbit at a node (`(1, i)` and
/// `(1, -i)` in `(u_x, u_y)`) are orthogonal, so the MAC tells the members of a split pair apart. 0 when either
/// shape is zero or the lengths differ.
pub fn mac(a: &DVector<C64>, b: &DVector<C64>) -> f64 {
    if a.len() != b.len() {
        return 0.0;
    }
    let (na, nb) = (a.norm_squared(), b.norm_squared());
    if !(na > 0.0 && nb > 0.0) {
        return 0.0;
    }
    let m = a.dotc(b).norm_sqr() / (na * nb);
    // rounding can push a perfect match a few ulps above 1
    if m.is_finite() {
        m.min(1.0)
    } else {
        0.0
    }
}

/// Damped modes at one speed.
#[derive(Debug, Clone)]
pub struct ModalResult {
    pub speed_rpm: f64,
    /// Linearised damper damping included in the model (0 when the damper is left out).
    pub damper_c_ns_m: f64,
    pub modes: Vec<Mode>,
    pub node_z_m: Vec<f64>,
    /// The rotor's stations, for the shape plots.
    pub layout: Option<crate::drawing::RotorLayout>,
}

/// Result of polishing one eigenpair.
pub(crate) struct Polished {
    pub s: C64,
    pub x: DVector<C64>,
    pub residual: f64,
}

impl LinearRotor {
    /// The `n_modes` lowest-frequency damped modes at `speed_rad_s` (oscillatory eigenvalues only; overdamped real
    /// eigenvalues are not modes of vibration).
    pub fn damped_modes(&self, speed_rad_s: f64, n_modes: usize) -> Result<ModalResult, LinearError> {
        if !(speed_rad_s.is_finite() && speed_rad_s >= 0.0) {
            return Err(arg_err("speed (rad/s)", speed_rad_s, "a finite speed >= 0"));
        }
        let n = self.ndof();
        if n_modes == 0 || n_modes > n {
            return Err(arg_err("number of modes", n_modes, format!("an integer in 1..={n}")));
        }
        let mut cand = self.oscillatory_eigenvalues(speed_rad_s)?;
        cand.truncate(n_modes);
        let mut vectors: Vec<(C64, DVector<C64>)> = Vec::with_capacity(cand.len());
        let mut modes = Vec::with_capacity(cand.len());
        for (k, &s0) in cand.iter().enumerate() {
            // vectors of (nearly) coincident eigenvalues found so far, to keep a cluster's vectors independent
            let cluster: Vec<&DVector<C64>> =
                vectors.iter().filter(|(s, _)| (s - s0).norm() <= 1e-6 * s0.norm()).map(|(_, x)| x).collect();
            let x0 = self.inverse_iteration(speed_rad_s, s0, k, &cluster);
            let p = self.polish(speed_rad_s, s0, x0);
            vectors.push((p.s, p.x.clone()));
            modes.push(Mode::new(0, p.s, p.x, p.residual));
        }
        modes.sort_by(|a, b| a.freq_hz.total_cmp(&b.freq_hz));
        for (i, m) in modes.iter_mut().enumerate() {
            m.index = i + 1;
        }
        Ok(ModalResult {
            speed_rpm: rad_s_to_rpm(speed_rad_s),
            damper_c_ns_m: self.damper_c_ns_m,
            modes,
            node_z_m: self.model.node_z_m.clone(),
            layout: self.layout.clone(),
        })
    }

    /// The eigenvalues with `Im > 0` (oscillatory modes) at `speed_rad_s`, ascending in `Im`, from the modal state
    /// matrix. Eigenvalues only (about half the cost of the full decomposition); the few eigenvectors a modal
    /// analysis needs come from inverse iteration on the banded pencil at the (already accurate) eigenvalue.
    pub fn oscillatory_eigenvalues(&self, speed_rad_s: f64) -> Result<Vec<C64>, LinearError> {
        let n = self.ndof();
        let a = self.modal_state_matrix(speed_rad_s);
        let fa = faer::Mat::<f64>::from_fn(2 * n, 2 * n, |i, j| a[(i, j)]);
        let ev = fa.eigenvalues().map_err(|e| LinearError::Eigen(format!("{e:?}")))?;
        let mut cand: Vec<C64> = ev.iter().filter(|s| s.im > 1e-9 * s.norm()).map(|s| C64::new(s.re, s.im)).collect();
        cand.sort_by(|p, q| p.im.total_cmp(&q.im));
        Ok(cand)
    }

    /// Damped natural frequencies `Im(s) / 2 pi` (Hz) of every oscillatory mode at `speed_rad_s`, ascending.
    pub fn damped_frequencies_hz(&self, speed_rad_s: f64) -> Result<Vec<f64>, LinearError> {
        Ok(self.oscillatory_eigenvalues(speed_rad_s)?.iter().map(|s| s.im / (2.0 * std::f64::consts::PI)).collect())
    }

    /// [`LinearRotor::damped_modes`] with the speed in rpm.
    pub fn damped_modes_rpm(&self, speed_rpm: f64, n_modes: usize) -> Result<ModalResult, LinearError> {
        super::check_rpm("speed (rpm)", speed_rpm)?;
        self.damped_modes(rpm_to_rad_s(speed_rpm), n_modes)
    }

    /// Relative residual of an eigenpair of the quadratic pencil.
    pub(crate) fn residual(&self, speed_rad_s: f64, s: C64, x: &DVector<C64>) -> f64 {
        let t = combination_mul(&self.pencil(s, speed_rad_s), x).norm();
        let one = C64::new(1.0, 0.0);
        let scale = combination_mul(&[(s * s, &self.model.m)], x).norm()
            + combination_mul(&[(s, &self.c), (s * speed_rad_s, &self.model.g)], x).norm()
            + combination_mul(&[(one, &self.model.k)], x).norm();
        if scale > 0.0 {
            t / scale
        } else {
            t
        }
    }

    /// Eigenvector of `T(s0)` for an accurate eigenvalue `s0` by three steps of inverse iteration from a fixed
    /// pseudo-random start, orthogonalised against `cluster` (vectors already taken for the same eigenvalue).
    pub(crate) fn inverse_iteration(
        &self,
        speed_rad_s: f64,
        s0: C64,
        seed: usize,
        cluster: &[&DVector<C64>],
    ) -> DVector<C64> {
        let n = self.ndof();
        let mut x = DVector::from_fn(n, |i, _| {
            let t = (i * 7919 + seed * 104_729 + 1) as f64;
            C64::new((t * 0.618_033_988_7).fract() - 0.5, (t * 0.414_213_562_3).fract() - 0.5)
        });
        let deflate = |x: &mut DVector<C64>| {
            for c in cluster {
                let proj = c.dotc(x) / c.dotc(c);
                *x -= *c * proj;
            }
        };
        // an exactly singular T(s0) means s0 is exact to working precision: nudge it off the pole
        let lu = ComplexBandLu::factor_combination(&self.pencil(s0, speed_rad_s))
            .or_else(|_| ComplexBandLu::factor_combination(&self.pencil(s0 * (1.0 + 1e-13), speed_rad_s)));
        let Ok(lu) = lu else { return x };
        for _ in 0..3 {
            deflate(&mut x);
            lu.solve_in_place(&mut x);
            let nx = x.norm();
            if !(nx > 0.0 && nx.is_finite()) {
                break;
            }
            x /= C64::new(nx, 0.0);
        }
        deflate(&mut x);
        x
    }

    /// Newton (nonlinear inverse iteration) on `T(s) x = 0, v^H x = 1` from a dense solver's pair: each step solves
    /// `T(s_k) w = T'(s_k) x_k` with the banded LU, `s_{k+1} = s_k - v^H x_k / v^H w`, `x_{k+1} = w / v^H w`.
    /// Quadratic convergence; the start is kept when the iteration fails to improve the residual or wanders off.
    pub(crate) fn polish(&self, speed_rad_s: f64, s0: C64, x0: DVector<C64>) -> Polished {
        let norm = x0.norm();
        let x0 = if norm > 0.0 { x0 / C64::new(norm, 0.0) } else { x0 };
        let r0 = self.residual(speed_rad_s, s0, &x0);
        let v = x0.clone();
        let (mut s, mut x) = (s0, x0.clone());
        for _ in 0..12 {
            let lu = match ComplexBandLu::factor_combination(&self.pencil(s, speed_rad_s)) {
                Ok(lu) => lu,
                Err(_) => break, // exactly singular: s is an eigenvalue to working precision
            };
            let w = lu.solve(&combination_mul(&self.pencil_derivative(s, speed_rad_s), &x));
            let vw = v.dotc(&w);
            if !(vw.norm() > 0.0 && vw.norm().is_finite()) {
                break;
            }
            let ds = v.dotc(&x) / vw;
            s -= ds;
            x = w / vw;
            if ds.norm() <= 1e-15 * s.norm() {
                break;
            }
        }
        let nx = x.norm();
        if nx > 0.0 && nx.is_finite() {
            x /= C64::new(nx, 0.0);
        }
        let r = self.residual(speed_rad_s, s, &x);
        // accept only a pair that is better and still the same eigenvalue (not a jump to a neighbour)
        if r.is_finite() && r <= r0 && (s - s0).norm() <= 1e-3 * s0.norm() {
            Polished { s, x, residual: r }
        } else {
            Polished { s: s0, x: x0, residual: r0 }
        }
    }
}

impl ModalResult {
    /// JSON of the CLI contract: `{"speed_rpm", "modes": [{"index", "freq_hz", "damping_ratio", "whirl", ...}]}`.
    pub fn to_json(&self) -> serde_json::Value {
        let modes: Vec<serde_json::Value> = self
            .modes
            .iter()
            .map(|m| {
                serde_json::json!({
                    "index": m.index,
                    "freq_hz": m.freq_hz,
                    "damping_ratio": m.damping_ratio,
                    "whirl": m.whirl,
                    "natural_freq_hz": m.natural_freq_hz,
                    "log_dec": m.log_dec,
                    "kappa": m.kappa,
                    "ref_node": m.ref_node,
                })
            })
            .collect();
        serde_json::json!({ "speed_rpm": self.speed_rpm, "damper_c_ns_m": self.damper_c_ns_m, "modes": modes })
    }

    /// Human-readable table.
    pub fn table(&self) -> String {
        let mut out = format!("Damped modes at {:.1} rpm", self.speed_rpm);
        if self.damper_c_ns_m > 0.0 {
            out.push_str(&format!(" (linearised damper {:.3} N s/m)", self.damper_c_ns_m));
        }
        out.push_str("\n mode   freq [Hz]   f_n [Hz]   damping ratio   log dec    whirl     kappa   node\n");
        for m in &self.modes {
            out.push_str(&format!(
                "{:5} {:11.4} {:10.4} {:15.4e} {:9.3e}   {:<8} {:8.4} {:6}\n",
                m.index,
                m.freq_hz,
                m.natural_freq_hz,
                m.damping_ratio,
                m.log_dec,
                m.whirl.as_str(),
                m.kappa,
                m.ref_node
            ));
        }
        out
    }

    /// `modes.csv` table: one row per mode (`kappa`: signed minor/major axis ratio of the whirl orbit at
    /// `ref_node`, +1 forward circular, -1 backward, 0 planar; `ref_node`: the node of largest amplitude, where the
    /// whirl is read).
    pub fn write_csv(&self, path: &Path) -> Result<(), LinearError> {
        let mut s = String::from(
            "mode,speed_rpm,freq_hz,natural_freq_hz,damping_ratio,log_dec,whirl,kappa,ref_node,eigenvalue_re_rad_s,eigenvalue_im_rad_s\n",
        );
        for m in &self.modes {
            s.push_str(&format!(
                "{},{},{},{},{},{},{},{},{},{},{}\n",
                m.index,
                self.speed_rpm,
                m.freq_hz,
                m.natural_freq_hz,
                m.damping_ratio,
                m.log_dec,
                m.whirl.as_str(),
                m.kappa,
                m.ref_node,
                m.eigenvalue.re,
                m.eigenvalue.im
            ));
        }
        Ok(plot::write_text(path, &s)?)
    }

    /// Signed mode shapes ([`Mode::signed_shape`]) of the first `n` modes as a PNG: the two members of a pair in
    /// one colour (forward solid, backward dashed), the bearings, disc and damper marked, and the rotor drawn
    /// below on the same axial scale when the layout is known.
    pub fn write_shapes_png(&self, path: &Path, n: usize) -> Result<(), LinearError> {
        let z_mm: Vec<f64> = self.node_z_m.iter().map(|z| z * 1e3).collect();
        let mut chart = Chart::new(
            format!("Mode shapes at {:.0} rpm (deflection line, signed)", self.speed_rpm),
            "axial position z [mm]",
            "normalised deflection [-]",
        )
        .size(1100, 850);
        for (k, m) in self.modes.iter().take(n).enumerate() {
            let label =
                format!("mode {}: {:.2} Hz {}, log dec {:.2e}", m.index, m.freq_hz, m.whirl.as_str(), m.log_dec);
            let s = Series::line(label, z_mm.clone(), m.signed_shape());
            let s = if m.whirl == Whirl::Backward { Series { style: plots::SeriesStyle::Dashed, ..s } } else { s };
            chart.push(s.with_color(shape_color(k)));
        }
        chart.push(Series::line("", vec![z_mm[0], z_mm[z_mm.len() - 1]], vec![0.0, 0.0]).with_color(7));
        match &self.layout {
            Some(l) => {
                chart.marks.extend(l.station_marks());
                let x = (z_mm[0], z_mm[z_mm.len() - 1]);
                let chart = chart.x_range(x.0, x.1);
                let geo = l.geometry_chart("").x_range(x.0, x.1);
                plot::stacked_charts(path, &[chart, geo], &[3, 1])?;
            }
            None => plot::line_chart(path, &chart)?,
        }
        Ok(())
    }

    /// Long-format `mode_shapes.csv`: one row per mode and node (`mode, freq_hz, whirl, node, z_mm,
    /// deflection` (signed, normalised), `major_axis` (orbit semi-major axis, same scaling)).
    pub fn write_shapes_csv(&self, path: &Path) -> Result<(), LinearError> {
        let mut s = String::from("mode,freq_hz,whirl,log_dec,node,z_mm,deflection,major_axis\n");
        for m in &self.modes {
            for (i, (d, a)) in m.signed_shape().iter().zip(m.major_axis_by_node()).enumerate() {
                s.push_str(&format!(
                    "{},{},{},{},{},{},{},{}\n",
                    m.index,
                    m.freq_hz,
                    m.whirl.as_str(),
                    m.log_dec,
                    i + 1,
                    self.node_z_m[i] * 1e3,
                    d,
                    a
                ));
            }
        }
        Ok(plot::write_text(path, &s)?)
    }

    /// `modes.json`, `modes.csv`, `mode_shapes.csv`, `mode_shapes.png` and, with a layout, `rotor_geometry.png`
    /// in `dir`.
    pub fn write_all(&self, dir: &Path) -> Result<(), LinearError> {
        let json = serde_json::to_string_pretty(&self.to_json()).unwrap_or_default();
        plot::write_text(&dir.join("modes.json"), &json)?;
        self.write_csv(&dir.join("modes.csv"))?;
        self.write_shapes_csv(&dir.join("mode_shapes.csv"))?;
        if let Some(l) = &self.layout {
            plot::line_chart(
                &dir.join("rotor_geometry.png"),
                &l.geometry_chart("Rotor geometry (radial scale exaggerated)").size(1100, 420),
            )?;
        }
        self.write_shapes_png(&dir.join("mode_shapes.png"), 6)
    }
}

/// Pairs share a colour: modes 1-2 colour 0, 3-4 colour 1, ...
fn shape_color(k: usize) -> usize {
    [0, 1, 4, 5, 6, 8][(k / 2) % 6]
}
