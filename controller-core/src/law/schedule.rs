//! Speed-scheduled current: `I*(Omega)` from the design, interpolated at the measured speed.
//!
//! The design step computes, from the full FE model, the least constant current whose steady orbit stays under
//! the rig's orbit limit at each speed, plus a margin (`reduced-model`'s `schedule`), and carries the table in the
//! design. In steady whirl a constant current is the cheapest way to a given radius (see [`super::Limit`]), so the
//! schedule is the open-loop optimum where the model is right; `schedule-limit` ([`ScheduleLimit`]) adds the
//! limit regulator as a trim for what the model does not know (a changed unbalance, a drifted fluid).
//!
//! The table holds for the design's limit; a setpoint changed by a config frame moves only the trim of
//! `schedule-limit`, not the table.

use postcard::experimental::max_size::MaxSize;
use serde::{Deserialize, Serialize};

use super::{finite_demand, ControlLaw, Demand, LawGains, LawInput, Limit};
use crate::actuator::ViscosityMap;
use crate::ParamError;

/// Most points of a speed schedule.
pub const SCHEDULE_MAX_POINTS: usize = 16;

/// A piecewise-linear current schedule over speed: `points` knots, speeds strictly increasing; held constant
/// beyond the first and the last knot. Zero points: no schedule (the schedule laws are refused).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, MaxSize, postcard_schema::Schema)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct SpeedSchedule {
    pub points: u8,
    pub speed_rad_s: [f32; SCHEDULE_MAX_POINTS],
    pub current_a: [f32; SCHEDULE_MAX_POINTS],
}

impl SpeedSchedule {
    /// The schedule through `knots` (speed rad/s, current A), or an error naming what is wrong.
    pub fn from_points(knots: &[(f32, f32)], i_max_a: f32) -> Result<Self, ParamError> {
        if knots.len() > SCHEDULE_MAX_POINTS {
            return Err(ParamError { field: "schedule.points", expected: "<= 16" });
        }
        let mut s = SpeedSchedule { points: knots.len() as u8, ..Default::default() };
        for (k, &(w, i)) in knots.iter().enumerate() {
            s.speed_rad_s[k] = w;
            s.current_a[k] = i;
        }
        s.validate(i_max_a)?;
        Ok(s)
    }

    pub fn is_empty(&self) -> bool {
        self.points == 0
    }

    /// The knots in use.
    pub fn knots(&self) -> impl Iterator<Item = (f32, f32)> + '_ {
        self.speed_rad_s.iter().copied().zip(self.current_a.iter().copied()).take(self.points as usize)
    }

    /// Speeds finite, >= 0 and strictly increasing; currents in `[0, i_max_a]`; unused entries zero (so equal
    /// schedules have equal bytes).
    pub fn validate(&self, i_max_a: f32) -> Result<(), ParamError> {
        let n = self.points as usize;
        if n > SCHEDULE_MAX_POINTS {
            return Err(ParamError { field: "schedule.points", expected: "<= 16" });
        }
        let mut last = -1.0f32;
        for (w, i) in self.knots() {
            if !(w.is_finite() && w >= 0.0 && w > last) {
                return Err(ParamError {
                    field: "schedule.speed_rad_s",
                    expected: "finite, >= 0, strictly increasing",
                });
            }
            if !(i.is_finite() && (0.0..=i_max_a).contains(&i)) {
                return Err(ParamError { field: "schedule.current_a", expected: "finite, in [0, i_max_a]" });
            }
            last = w;
        }
        let unused = |v: &[f32; SCHEDULE_MAX_POINTS]| v.get(n..).unwrap_or_default().iter().all(|x| *x == 0.0);
        if !(unused(&self.speed_rad_s) && unused(&self.current_a)) {
            return Err(ParamError { field: "schedule", expected: "entries beyond `points` zero" });
        }
        Ok(())
    }

    /// `I*(speed)`, A: linear between knots, constant beyond the ends; the table's largest current for a
    /// non-finite speed (the supervisor flags it; until then the safe side of the schedule); 0 with no knots.
    pub fn current_at(&self, speed_rad_s: f32) -> f32 {
        let n = (self.points as usize).min(SCHEDULE_MAX_POINTS);
        let (Some(w), Some(i)) = (self.speed_rad_s.get(..n), self.current_a.get(..n)) else { return 0.0 };
        if !speed_rad_s.is_finite() {
            return i.iter().copied().fold(0.0, f32::max);
        }
        let (Some(&w0), Some(&i0)) = (w.first(), i.first()) else { return 0.0 };
        if speed_rad_s <= w0 {
            return i0;
        }
        for (w_pair, i_pair) in w.windows(2).zip(i.windows(2)) {
            let (&[wa, wb], &[ia, ib]) = (w_pair, i_pair) else { continue };
            if speed_rad_s <= wb {
                let t = (speed_rad_s - wa) / (wb - wa);
                return ia + t * (ib - ia);
            }
        }
        i.last().copied().unwrap_or(0.0)
    }
}

/// The schedule alone: the current of the table at the measured speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Schedule {
    table: SpeedSchedule,
    map: ViscosityMap,
    /// The last speed (its bits) and the demand there: the measured speed often stays the same from one period to
    /// the next, and the demand is a function of it alone (the table and the map are fixed for the law's life).
    last: Option<(u32, f32)>,
}

impl Schedule {
    pub fn new(table: SpeedSchedule, map: ViscosityMap) -> Self {
        Schedule { table, map, last: None }
    }

    /// The demand at a speed other than the last one; kept for the next period.
    #[inline(never)]
    fn look_up(&mut self, speed_rad_s: f32) -> f32 {
        let v = finite_demand(self.map.viscosity_pa_s(self.table.current_at(speed_rad_s)), 0.0, 0.0).viscosity_pa_s;
        self.last = Some((speed_rad_s.to_bits(), v));
        v
    }
}

impl ControlLaw for Schedule {
    fn viscosity_demand(&mut self, input: &LawInput) -> Demand {
        let viscosity_pa_s = match self.last {
            Some((bits, v)) if bits == input.speed_rad_s.to_bits() => v,
            _ => self.look_up(input.speed_rad_s),
        };
        Demand { viscosity_pa_s, s: 0.0, q: 0.0 }
    }
}

/// The schedule as feedforward and the limit regulator ([`Limit`]) as a trim on top of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScheduleLimit {
    pub schedule: Schedule,
    pub trim: Limit,
}

impl ScheduleLimit {
    pub fn new(g: &LawGains, table: SpeedSchedule, map: ViscosityMap) -> Self {
        ScheduleLimit { schedule: Schedule::new(table, map), trim: Limit::trim(g, map) }
    }
}

impl ControlLaw for ScheduleLimit {
    fn viscosity_demand(&mut self, input: &LawInput) -> Demand {
        let feedforward_pa_s = self.schedule.viscosity_demand(input).viscosity_pa_s;
        self.trim.demand_over(input, feedforward_pa_s)
    }

    fn reset(&mut self) {
        self.trim.reset();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table() -> SpeedSchedule {
        SpeedSchedule::from_points(&[(50.0, 0.2), (100.0, 1.0), (150.0, 0.5)], 2.0).unwrap()
    }

    #[test]
    fn interpolates_between_knots_and_holds_beyond_them() {
        let s = table();
        assert_eq!(s.current_at(0.0), 0.2);
        assert_eq!(s.current_at(50.0), 0.2);
        assert!((s.current_at(75.0) - 0.6).abs() < 1e-6);
        assert_eq!(s.current_at(100.0), 1.0);
        assert!((s.current_at(125.0) - 0.75).abs() < 1e-6);
        assert_eq!(s.current_at(1e9), 0.5);
        assert_eq!(s.current_at(f32::NAN), 1.0);
        assert_eq!(SpeedSchedule::default().current_at(100.0), 0.0);
        // continuous: no jump at a knot
        for w in [50.0f32, 100.0, 150.0] {
            assert!((s.current_at(w - 1e-3) - s.current_at(w + 1e-3)).abs() < 1e-4);
        }
    }

    #[test]
    fn refuses_bad_tables_naming_the_field() {
        let bad = |k: &[(f32, f32)]| SpeedSchedule::from_points(k, 2.0).unwrap_err().field;
        assert_eq!(bad(&[(10.0, 0.0), (10.0, 1.0)]), "schedule.speed_rad_s");
        assert_eq!(bad(&[(-1.0, 0.0)]), "schedule.speed_rad_s");
        assert_eq!(bad(&[(f32::NAN, 0.0)]), "schedule.speed_rad_s");
        assert_eq!(bad(&[(1.0, 2.5)]), "schedule.current_a");
        assert_eq!(bad(&[(1.0, -0.1)]), "schedule.current_a");
        assert_eq!(bad(&[(1.0, 0.0); 17]), "schedule.points");
        let mut s = table();
        s.current_a[5] = 1.0;
        assert_eq!(s.validate(2.0).unwrap_err().field, "schedule");
    }

    #[test]
    fn schedule_limit_starts_on_the_schedule_and_trims_from_it() {
        use super::super::test_support::orbit_input;
        let map = ViscosityMap::default();
        let g = LawGains { limit_r_set_m: 80e-6, ..LawGains::default() };
        let mut law = ScheduleLimit::new(&g, table(), map);
        let mut input = orbit_input(40e-6, 0.0, 100.0, 0.0);
        input.speed_rad_s = 100.0;
        // an orbit under the setpoint: the first periods demand the schedule's 1 A
        let d = law.viscosity_demand(&input);
        assert!((map.current_a(d.viscosity_pa_s) - 1.0).abs() < 1e-5);
        // far above the setpoint for many revolutions: the trim raises the current above the schedule
        for k in 0..20_000 {
            let phi = k as f32 * 0.01;
            let mut inp = orbit_input(200e-6, phi, 100.0, 0.0);
            inp.speed_rad_s = 100.0;
            law.viscosity_demand(&inp);
        }
        let mut inp = orbit_input(200e-6, 0.0, 100.0, 0.0);
        inp.speed_rad_s = 100.0;
        let up = map.current_a(law.viscosity_demand(&inp).viscosity_pa_s);
        assert!(up > 1.5, "{up}");
        // the feedforward follows the speed at once: a fresh law under the setpoint moves with the table
        let mut fresh = ScheduleLimit::new(&g, table(), map);
        let mut at = |w: f32| {
            let mut inp = orbit_input(40e-6, 0.0, 100.0, 0.0);
            inp.speed_rad_s = w;
            map.current_a(fresh.viscosity_demand(&inp).viscosity_pa_s)
        };
        assert!((at(100.0) - 1.0).abs() < 1e-5 && (at(150.0) - 0.5).abs() < 1e-5 && (at(75.0) - 0.6).abs() < 1e-5);
        law.reset();
        let d = law.viscosity_demand(&input);
        assert!((map.current_a(d.viscosity_pa_s) - 1.0).abs() < 1e-5);
    }
}
