//! The design's speed schedule: the least constant coil current whose steady orbit stays under the rig's orbit
//! limit at each speed, from the full nonlinear FE plant (the pi-film damper, the cubic foundation), plus a margin.
//!
//! Per speed of a fine grid the steady maximum disc radius `r(I)` of a constant current is found by time
//! integration from the linear steady state (so only the nonlinear part of the transient has to die out). `1/r`
//! is close to linear in the current near a resonance (the radius goes as 1 / damping), so a bracketed secant on
//! `1/r` (Illinois) finds the current of the target radius in a few runs. The table's knots are then chosen
//! from the fine grid and raised where the straight lines between them would fall below a grid point's need, so
//! the interpolated schedule is never below the fine grid's requirement.

use controller_core::actuator::ViscosityMap;
use controller_core::law::{SpeedSchedule, SCHEDULE_MAX_POINTS};
use rayon::prelude::*;
use rotor::fe::FeModel;
use rotor::forces::RotorForces;
use rotor::integrate::{Plant, PlantOptions, SpeedProfile};
use rotor::spec::RotorSpec;
use serde::{Deserialize, Serialize};

/// A schedule that cannot be made, naming the setting or rig quantity at fault (the design step reports it as
/// its `Setting` error).
#[derive(Debug, Clone, PartialEq)]
pub enum ScheduleError {
    Setting { field: &'static str, value: String, expected: String },
    Spec(rotor::spec::SpecError),
}

impl From<rotor::spec::SpecError> for ScheduleError {
    fn from(e: rotor::spec::SpecError) -> Self {
        ScheduleError::Spec(e)
    }
}

/// Settings of the schedule computation (part of the design settings, so of the fingerprint).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ScheduleSettings {
    /// The orbit the schedule is designed for is `(1 - margin) r_set`.
    pub margin: f64,
    /// Speeds of the fine grid: 0 to `max_speed_factor` x the operating speed, this many intervals.
    pub max_speed_factor: f64,
    pub grid_intervals: usize,
    /// Current resolution of the search, A.
    pub current_tol_a: f64,
    /// Grid intervals whose currents differ by more than this are halved (the need is concave above the speed
    /// where the limit is first crossed, so straight lines between coarse points would fall short), A.
    pub refine_step_a: f64,
    /// At most this many halvings of an interval.
    pub refine_rounds: usize,
}

impl Default for ScheduleSettings {
    fn default() -> Self {
        ScheduleSettings {
            margin: 0.02,
            max_speed_factor: 3.0,
            grid_intervals: 30,
            current_tol_a: 0.01,
            refine_step_a: 0.1,
            refine_rounds: 3,
        }
    }
}

/// One point of the fine grid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SchedulePoint {
    pub speed_rpm: f64,
    /// The least current for the target radius (I_max when even I_max does not reach it), A.
    pub current_a: f64,
    /// Steady maximum disc radius at that current, um.
    pub radius_um: f64,
    /// Whether the target radius is reachable at this speed.
    pub reachable: bool,
}

/// The computed schedule: the fine grid and the table carried in the design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScheduleDesign {
    pub r_set_um: f64,
    pub target_um: f64,
    pub grid: Vec<SchedulePoint>,
    /// The table's knots (speed rpm, current A).
    pub knots: Vec<(f64, f64)>,
}

impl ScheduleDesign {
    /// The core's table of these knots.
    pub fn table(&self, i_max_a: f32) -> Result<SpeedSchedule, ScheduleError> {
        let knots: Vec<(f32, f32)> =
            self.knots.iter().map(|&(rpm, i)| ((rpm * std::f64::consts::PI / 30.0) as f32, i as f32)).collect();
        SpeedSchedule::from_points(&knots, i_max_a).map_err(|e| ScheduleError::Setting {
            field: "schedule",
            value: format!("{} knots", knots.len()),
            expected: e.to_string(),
        })
    }
}

/// Steady maximum disc radius (m) of the nonlinear plant at `speed_rad_s` with the constant viscosity `mu`.
fn steady_radius_m(
    model: &FeModel,
    forces: &RotorForces,
    node: usize,
    speed_rad_s: f64,
    mu_pa_s: f64,
    dt_s: f64,
) -> Result<f64, ScheduleError> {
    let plant_err = |e: rotor::integrate::PlantError| ScheduleError::Setting {
        field: "schedule",
        value: format!("{:.1} rpm", speed_rad_s * 30.0 / std::f64::consts::PI),
        expected: format!("a steady orbit of the full plant: {e}"),
    };
    let profile = SpeedProfile::constant_rad_s(speed_rad_s).map_err(plant_err)?;
    let mut p =
        Plant::from_model(model.clone(), forces.clone(), node, profile, PlantOptions::default()).map_err(plant_err)?;
    p.start_from_linear_steady_state(mu_pa_s).map_err(plant_err)?;
    let rev_s = if speed_rad_s > 0.0 { std::f64::consts::TAU / speed_rad_s } else { 0.05 };
    // the nonlinear transient from the linear start: a few revolutions or a quarter second, whichever is longer
    let settle_s = (6.0 * rev_s).max(0.25);
    let measure_s = 2.0 * rev_s.min(0.5);
    let steps = |t: f64| (t / dt_s).ceil() as usize;
    for _ in 0..steps(settle_s) {
        p.advance(dt_s, mu_pa_s).map_err(plant_err)?;
    }
    let mut r_max = 0.0f64;
    for _ in 0..steps(measure_s) {
        p.advance(dt_s, mu_pa_s).map_err(plant_err)?;
        let [x, y] = p.disc_xy_m();
        r_max = r_max.max(x.hypot(y));
    }
    Ok(r_max)
}

/// The least current (A) whose steady radius is at most `target_m` at `speed_rad_s`, and that radius.
fn least_current(
    radius: &dyn Fn(f64) -> Result<f64, ScheduleError>,
    i_max_a: f64,
    target_m: f64,
    tol_a: f64,
) -> Result<SchedulePoint, ScheduleError> {
    let r0 = radius(0.0)?;
    if r0 <= target_m {
        return Ok(SchedulePoint { speed_rpm: 0.0, current_a: 0.0, radius_um: r0 * 1e6, reachable: true });
    }
    let r1 = radius(i_max_a)?;
    if r1 > target_m {
        return Ok(SchedulePoint { speed_rpm: 0.0, current_a: i_max_a, radius_um: r1 * 1e6, reachable: false });
    }
    // g(I) = 1/r(I) - 1/target: negative at lo, >= 0 at hi; Illinois regula falsi keeps the bracket
    let g = |r: f64| 1.0 / r.max(1e-12) - 1.0 / target_m;
    let (mut lo, mut glo) = (0.0, g(r0));
    let (mut hi, mut ghi, mut rhi) = (i_max_a, g(r1), r1);
    let mut side = 0i8;
    for _ in 0..40 {
        if hi - lo <= tol_a {
            break;
        }
        let mut i = hi - ghi * (hi - lo) / (ghi - glo);
        if !(i.is_finite() && i > lo && i < hi) {
            i = 0.5 * (lo + hi);
        }
        let r = radius(i)?;
        let gi = g(r);
        if gi >= 0.0 {
            (hi, ghi, rhi) = (i, gi, r);
            if side == 1 {
                glo *= 0.5;
            }
            side = 1;
        } else {
            (lo, glo) = (i, gi);
            if side == -1 {
                ghi *= 0.5;
            }
            side = -1;
        }
    }
    Ok(SchedulePoint { speed_rpm: 0.0, current_a: hi, radius_um: rhi * 1e6, reachable: true })
}

/// Knots from the fine grid: the ends, then repeatedly the grid point the interpolant misses most (a greedy
/// fit), at most [`SCHEDULE_MAX_POINTS`]; then each knot raised so that the interpolant covers every grid point.
fn knots_of(grid: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let n = grid.len();
    if n <= SCHEDULE_MAX_POINTS {
        return grid.to_vec();
    }
    let mut chosen = vec![0, n - 1];
    let interp = |chosen: &[usize], k: usize| -> f64 {
        let b = chosen.iter().position(|&c| c >= k).unwrap_or(chosen.len() - 1);
        let (ib, ia) = (chosen[b], chosen[b.saturating_sub(1)]);
        if ib == ia {
            return grid[ib].1;
        }
        let t = (grid[k].0 - grid[ia].0) / (grid[ib].0 - grid[ia].0);
        grid[ia].1 + t * (grid[ib].1 - grid[ia].1)
    };
    while chosen.len() < SCHEDULE_MAX_POINTS {
        let worst = (0..n)
            .filter(|k| !chosen.contains(k))
            .map(|k| (k, (grid[k].1 - interp(&chosen, k)).abs()))
            .max_by(|a, b| a.1.total_cmp(&b.1));
        match worst {
            Some((k, e)) if e > 1e-6 => {
                chosen.push(k);
                chosen.sort_unstable();
            }
            _ => break,
        }
    }
    let mut knots: Vec<(f64, f64)> = chosen.iter().map(|&k| grid[k]).collect();
    // raise both ends of a segment by the largest shortfall inside it (never lowers a knot)
    for w in 0..knots.len() - 1 {
        let (a, b) = (knots[w], knots[w + 1]);
        let short = grid
            .iter()
            .filter(|p| p.0 > a.0 && p.0 < b.0)
            .map(|p| p.1 - (a.1 + (p.0 - a.0) / (b.0 - a.0) * (b.1 - a.1)))
            .fold(0.0f64, f64::max);
        if short > 0.0 {
            knots[w].1 += short;
            knots[w + 1].1 += short;
        }
    }
    knots
}

/// The schedule of `spec` for its `limit_r_set_m` with the actuator map `map`.
pub fn compute(spec: &RotorSpec, map: &ViscosityMap, s: &ScheduleSettings) -> Result<ScheduleDesign, ScheduleError> {
    let model = FeModel::assemble(spec)?;
    let forces = RotorForces::from_spec(spec)?;
    let node = spec.disc_probe_node();
    let dt_s = spec.controller.period_s();
    let r_set_m = spec.controller.gains.limit_r_set_m as f64;
    let target_m = (1.0 - s.margin) * r_set_m;
    let i_max_a = map.i_max_a as f64;
    let w_op = spec.operation.speed_rpm * std::f64::consts::PI / 30.0;
    let n = s.grid_intervals.max(1);
    let speeds: Vec<f64> = (0..=n).map(|k| s.max_speed_factor * w_op * k as f64 / n as f64).collect();
    let mu = |i: f64| map.mu_f_pa_s as f64 + map.k_mu_pa_s_per_a as f64 * i.clamp(0.0, i_max_a);
    let point = |w: f64| -> Result<SchedulePoint, ScheduleError> {
        let radius = |i: f64| steady_radius_m(&model, &forces, node, w, mu(i), dt_s);
        let p = least_current(&radius, i_max_a, target_m, s.current_tol_a)?;
        // margin on the current too: the tolerance of the search, never above I_max
        let current_a = (p.current_a + if p.current_a > 0.0 { s.current_tol_a } else { 0.0 }).min(i_max_a);
        Ok(SchedulePoint { speed_rpm: w * 30.0 / std::f64::consts::PI, current_a, ..p })
    };
    let mut grid: Vec<SchedulePoint> = speeds.par_iter().map(|&w| point(w)).collect::<Result<_, ScheduleError>>()?;
    for _ in 0..s.refine_rounds {
        let mids: Vec<f64> = grid
            .windows(2)
            .filter(|p| (p[1].current_a - p[0].current_a).abs() > s.refine_step_a)
            .map(|p| 0.5 * (p[0].speed_rpm + p[1].speed_rpm) * std::f64::consts::PI / 30.0)
            .collect();
        if mids.is_empty() {
            break;
        }
        let new: Vec<SchedulePoint> = mids.par_iter().map(|&w| point(w)).collect::<Result<_, ScheduleError>>()?;
        grid.extend(new);
        grid.sort_by(|a, b| a.speed_rpm.total_cmp(&b.speed_rpm));
    }
    let pts: Vec<(f64, f64)> = grid.iter().map(|p| (p.speed_rpm, p.current_a)).collect();
    let knots = knots_of(&pts).into_iter().map(|(w, i)| (w, i.min(i_max_a))).collect();
    Ok(ScheduleDesign { r_set_um: r_set_m * 1e6, target_um: target_m * 1e6, grid, knots })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_search_finds_the_current_of_a_closed_form_radius() {
        // r(I) = k / (I + a): the current of a target radius is k / target - a
        let (k, a) = (100e-6, 0.7);
        let radius = |i: f64| -> Result<f64, ScheduleError> { Ok(k / (i + a)) };
        for target_um in [40.0, 60.0, 80.0, 120.0] {
            let target = target_um * 1e-6;
            let p = least_current(&radius, 2.0, target, 1e-4).unwrap();
            let exact = (k / target - a).clamp(0.0, 2.0);
            if k / (2.0 + a) > target {
                assert!(!p.reachable && p.current_a == 2.0);
            } else {
                assert!(p.reachable && p.current_a >= exact - 1e-9 && p.current_a - exact < 1e-4, "{target_um}: {p:?}");
                assert!(p.radius_um <= target_um + 1e-9);
            }
        }
    }

    #[test]
    fn knots_cover_the_grid() {
        // a resonance-shaped requirement on 31 points into 16 knots: the interpolant is never below it
        let grid: Vec<(f64, f64)> =
            (0..=30).map(|k| (k as f64 * 100.0, (2.0 - ((k as f64 - 13.0) / 3.0).powi(2)).clamp(0.0, 2.0))).collect();
        let knots = knots_of(&grid);
        assert!(knots.len() <= SCHEDULE_MAX_POINTS);
        let table = SpeedSchedule::from_points(
            &knots.iter().map(|&(w, i)| (w as f32, i.min(2.0) as f32)).collect::<Vec<_>>(),
            2.0,
        )
        .unwrap();
        for (w, need) in grid {
            assert!(table.current_at(w as f32) as f64 >= need - 1e-5, "{w}: {} < {need}", table.current_at(w as f32));
        }
    }
}
