//! On-off baseline: full current when the estimated disc radius exceeds `high_m`, none once it falls below `low_m`
//! (hysteresis, so probe noise near a single threshold does not toggle the coil every period).

use super::{finite_demand, ControlLaw, Demand, LawGains, LawInput};
use crate::actuator::ViscosityMap;

/// Two-level law with hysteresis on the disc radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OnOff {
    pub high_m: f32,
    pub low_m: f32,
    pub map: ViscosityMap,
    on: bool,
}

impl OnOff {
    pub fn new(g: &LawGains, map: ViscosityMap) -> Self {
        OnOff { high_m: g.onoff_high_m, low_m: g.onoff_low_m, map, on: false }
    }

    /// Whether the coil is currently switched on.
    pub fn is_on(&self) -> bool {
        self.on
    }
}

impl ControlLaw for OnOff {
    fn viscosity_demand(&mut self, input: &LawInput) -> Demand {
        let [x, y] = input.est.disc_pos_m;
        let r = crate::fmath::hypot(x, y);
        if r > self.high_m {
            self.on = true;
        } else if r < self.low_m || r.is_nan() {
            self.on = false;
        }
        let mu = if self.on { self.map.mu_max_pa_s() } else { self.map.mu_f_pa_s };
        finite_demand(mu, r - self.high_m, 0.0)
    }

    fn reset(&mut self) {
        self.on = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hysteresis() {
        let map = ViscosityMap::default();
        let mut law = OnOff::new(&LawGains::default(), map);
        let mut at = |r: f32| {
            let mut inp = LawInput::default();
            inp.est.disc_pos_m = [0.0, r];
            super::super::semi_active_current_a(&map, &law.viscosity_demand(&inp))
        };
        assert_eq!(at(40e-6), 0.0);
        assert_eq!(at(60e-6), 2.0);
        assert_eq!(at(40e-6), 2.0, "stays on inside the band");
        assert_eq!(at(20e-6), 0.0);
        assert_eq!(at(40e-6), 0.0, "stays off inside the band");
        assert_eq!(at(f32::NAN), 0.0);
        assert_eq!(at(f32::INFINITY), 2.0);
    }
}
