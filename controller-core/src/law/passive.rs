//! Passive baseline: a constant coil current (0 A is the paper's uncontrolled `I = 0` reference).

use super::{finite_demand, ControlLaw, Demand, LawGains, LawInput};
use crate::actuator::ViscosityMap;

/// Constant current.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Passive {
    pub current_a: f32,
    pub map: ViscosityMap,
}

impl Passive {
    pub fn new(g: &LawGains, map: ViscosityMap) -> Self {
        Passive { current_a: g.passive_current_a, map }
    }
}

impl ControlLaw for Passive {
    fn viscosity_demand(&mut self, _input: &LawInput) -> Demand {
        finite_demand(self.map.viscosity_pa_s(self.current_a), 0.0, 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_current_round_trips() {
        let map = ViscosityMap::default();
        for i in [0.0f32, 0.5, 1.0, 2.0, 3.0] {
            let mut law = Passive::new(&LawGains { passive_current_a: i, ..LawGains::default() }, map);
            let d = law.viscosity_demand(&LawInput::default());
            assert!((super::super::semi_active_current_a(&map, &d) - i.min(2.0)).abs() < 1e-6);
        }
    }
}
