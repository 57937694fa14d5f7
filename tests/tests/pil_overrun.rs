//! A control step longer than the period, in PIL (issue 16): counted, and answered by the rule the firmware
//! documents (firmware/README.md): the watchdog is fed only by steps within 90 % of the period, and ten periods in a
//! row without a feed reset the MCU, which comes up at the safe current and
//! recovers from scratch.
//!
//! The QEMU firmware built with its test feature `overrun-test` takes the UART0 command `OVR n` to make the next `n`
//! conversions last 1.5 periods (the step then runs 150 000 instructions past a 100 000-instruction period). Nine
//! overruns in a row are counted (the board's status reply on UART0) and the controller keeps running; ten reset
//! the board after the tenth period's answer: the next answer is a fresh controller's first.
//!
//! Needs `qemu-system-arm` and the `thumbv7em-none-eabihf` rustup target (`cargo xtask test` installs both).

use controller_core::protocol::{
    decode_actuator, decode_status_reply, encode_sensor, encode_status_query, ActuatorFrame, LinkCounters, StatusQuery,
    FRAME_MAX,
};
use controller_core::supervisor::{Mode, SupervisorConfig};
use pil::qemu::{self, QemuLink};
use pil::stimulus::SettledRotor;
use std::path::Path;
use std::time::Duration;

const TIMEOUT: Duration = Duration::from_secs(20);
/// One control period of the built-in design in QEMU's instructions (`-icount shift=0`: 1 ns each).
const PERIOD_INSTRUCTIONS: u32 = 100_000;

/// The sensor side: the built-in rig's full rotor at 1180 rpm driven by the firmware's commands, one frame per
/// 100 us period.
struct Plant {
    seq: u32,
    /// The coil command in force (the last answer's).
    current_a: f32,
    rotor: SettledRotor,
}

impl Plant {
    /// One period; returns the firmware's answer and the step's instructions.
    fn step(&mut self, link: &mut QemuLink) -> (ActuatorFrame, u32) {
        self.seq += 1;
        let frame = self.rotor.next_frame(self.seq, self.current_a).expect("plant step");
        let mut buf = [0u8; FRAME_MAX];
        let n = encode_sensor(&frame, &mut buf).unwrap();
        let mut reply = Vec::new();
        let instructions = link.exchange(&buf[..n], &mut reply, TIMEOUT).expect("sensor exchange");
        let a = decode_actuator(&reply).expect("an actuator frame");
        self.current_a = a.current_cmd_a;
        (a, instructions)
    }
}

fn counters(link: &mut QemuLink) -> LinkCounters {
    let mut buf = [0u8; FRAME_MAX];
    let n = encode_status_query(&StatusQuery { seq: 1 }, &mut buf).unwrap();
    let mut reply = Vec::new();
    link.exchange(&buf[..n], &mut reply, TIMEOUT).expect("status exchange");
    decode_status_reply(&reply).expect("a status reply").counters
}

fn slow_periods(link: &mut QemuLink, n: u8) {
    let mut reply = Vec::new();
    link.exchange(&[b'O', b'V', b'R', n, 0], &mut reply, TIMEOUT).expect("overrun command");
    assert!(reply.is_empty(), "the command is answered with the cost record alone");
}

#[test]
fn overruns_are_counted_and_ten_in_a_row_reset_the_board() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("repo root").to_path_buf();
    let elf = qemu::build_firmware(&root, "qemu-an386", &["overrun-test"], None).expect("firmware build");
    let log = std::env::temp_dir().join(format!("pil-overrun-{}.defmt", std::process::id()));
    let mut link = QemuLink::spawn(&elf, &log).expect("QEMU starts");
    let mut plant = Plant { seq: 0, current_a: 0.0, rotor: SettledRotor::builtin(1180.0, 7).expect("settled rotor") };

    let mut last = None;
    for _ in 0..250 {
        last = Some(plant.step(&mut link));
    }
    let (a, _) = last.unwrap();
    assert_eq!(a.mode, Mode::Running, "the law drives before the overruns");
    assert_eq!((counters(&mut link).periods, counters(&mut link).overruns), (250, 0));

    // nine in a row: counted, the watchdog starves, but below its window: no reset, the law keeps driving
    slow_periods(&mut link, 9);
    for k in 0..9 {
        let (a, instructions) = plant.step(&mut link);
        assert!(instructions > PERIOD_INSTRUCTIONS, "overrun {k}: the step took {instructions} instructions");
        assert_eq!(a.mode, Mode::Running, "overrun {k}");
    }
    let c = counters(&mut link);
    assert_eq!((c.periods, c.overruns), (259, 9));
    let seq_before = a.seq;
    for _ in 0..5 {
        let (a, instructions) = plant.step(&mut link);
        assert!(instructions < PERIOD_INSTRUCTIONS / 5, "a normal step: {instructions} instructions");
        assert_eq!(a.mode, Mode::Running);
        assert!(a.seq > seq_before, "the same controller answers (no reset)");
    }
    assert_eq!(counters(&mut link).overruns, 9, "normal steps are no overruns");

    // ten in a row: the tenth period is answered, then the watchdog rule resets the board
    slow_periods(&mut link, 10);
    for _ in 0..10 {
        plant.step(&mut link);
    }
    let (a, _) = plant.step(&mut link);
    let safe = SupervisorConfig::default().safe_current_a;
    // A fresh controller's first answer, at the safe current: Recovering when the frame arrived whole (its first
    // good frame starts the recovery count), Startup when its first byte reached the UART before the reset
    // cleared it (the rest does not decode: a period without measurement, a tick). Which one is QEMU's timing.
    assert_eq!((a.seq, a.current_cmd_a), (0, safe), "a fresh controller at the safe current");
    assert!(matches!(a.mode, Mode::Startup | Mode::Recovering), "{:?}", a.mode);
    let c = counters(&mut link);
    assert_eq!((c.periods, c.overruns), (1, 0), "the board restarted");
}
