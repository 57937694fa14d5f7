//! The controller as the control task sees it (temporary: zero current until controller-core's Controller lands).
use mrsfd_drivers::control::{Command, Measurement, StepController};

pub struct FirmwareController;

impl FirmwareController {
    pub fn new() -> Result<Self, ()> {
        Ok(FirmwareController)
    }
}

impl StepController for FirmwareController {
    fn step(&mut self, _m: &Measurement, _tx: &mut [u8]) -> (Command, usize) {
        (Command { current_a: 0.0, enable: false }, 0)
    }
    fn receive(&mut self, _bytes: &[u8]) {}
}
