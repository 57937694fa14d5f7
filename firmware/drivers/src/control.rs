//! The control task: one control period of a board, from its timer interrupt (the NUCLEO) or its period frame
//! (the QEMU board in PIL).
//!
//! Per period: start the ADC conversion (all probes at one instant), read the keyphasor, wait (bounded) for the
//! conversion, hand the measurement to the controller, drive the coil's current loop with the commanded current,
//! move serial bytes both ways without blocking, and account for time. The watchdog is fed only when the whole step
//! fit in its cycle budget and no timer tick was missed; otherwise the overrun counter grows, and a run of overruns
//! longer than the watchdog window resets the MCU into its safe power-on state (bridge disabled).
//!
//! The controller itself is behind [`StepController`], so the task is tested here on the host with a fake board
//! and a fake controller, and the firmware plugs in `controller_core::Controller`.

pub use crate::board::Command;
use crate::board::{Adc, Board, Coil, CycleCounter, Sample, SampleError, Shaft, ShaftState, Watchdog};
use embedded_io::{Read, ReadReady, Write, WriteReady};

/// What the controller is given each period.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Measurement {
    /// Period counter since start (wrapping).
    pub seq: u32,
    /// Microseconds since start, from the board's cycle counter at the start of the step: 64 bits, so it never
    /// wraps in the product's life (584 000 years), and independent of `seq` (a missed period shows as a gap).
    pub time_us: u64,
    /// [disc x, disc y, damper x, damper y], m; meaningful only when `sample` is `Ok`.
    pub probes_m: [f32; 4],
    /// Measured coil current, A; meaningful only when `sample` is `Ok`.
    pub coil_current_a: f32,
    /// Why this period has no usable sample, if it has none.
    pub sample: Result<(), SampleError>,
    pub shaft: ShaftState,
}

/// The per-period controller as the control task sees it.
pub trait StepController {
    /// One period. May write an outgoing frame (telemetry) into `tx` (at least
    /// [`controller_core::protocol::FRAME_MAX`] bytes) and return its length (0 for none); `stats` are the task's
    /// counters before this period (a status reply carries them).
    fn step(&mut self, m: &Measurement, stats: &TaskStats, tx: &mut [u8]) -> (Command, usize);
    /// True when the frame the last [`Self::step`] wrote is exactly the actuator frame of its command's report
    /// (telemetry), so a board that sends the report as a frame can take those bytes instead of encoding them
    /// again.
    fn tx_is_report(&self) -> bool {
        false
    }
    /// Bytes received on the serial link (configuration frames), in arrival order, possibly partial frames.
    fn receive(&mut self, bytes: &[u8]);
}

/// Timing and fault counters, reported in telemetry and over defmt.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct TaskStats {
    pub steps: u32,
    /// Steps that exceeded the cycle budget or saw a missed tick (the watchdog was not fed).
    pub overruns: u32,
    /// Periods without a usable sample (ADC failures, and in PIL frames that did not decode).
    pub adc_errors: u32,
    pub coil_errors: u32,
    /// Telemetry frames dropped because the serial queue was full.
    pub tx_dropped: u32,
    pub last_cycles: u32,
    pub max_cycles: u32,
}

/// Task parameters.
#[derive(Clone, Copy, Debug)]
pub struct TaskConfig {
    /// Cycle budget of a step: beyond it the step counts as an overrun.
    pub budget_cycles: u32,
    /// Longest wait for the ADC's BUSY to fall, in polls.
    pub adc_max_polls: u32,
}

/// Outgoing byte queue: frames are pushed whole and drained as the UART accepts bytes.
pub struct TxQueue<const N: usize> {
    buf: [u8; N],
    head: usize,
    len: usize,
}

impl<const N: usize> Default for TxQueue<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> TxQueue<N> {
    pub const fn new() -> Self {
        TxQueue { buf: [0; N], head: 0, len: 0 }
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Queue all of `frame` or nothing (a partial frame would corrupt the stream). False when it does not fit.
    pub fn push(&mut self, frame: &[u8]) -> bool {
        if frame.len() > N - self.len {
            return false;
        }
        // two block copies (up to the ring's end, then from its start) rather than a byte loop: a telemetry
        // frame is queued every tenth period
        let tail = (self.head + self.len) % N;
        let (first, rest) = frame.split_at(frame.len().min(N - tail));
        if let Some(dst) = self.buf.get_mut(tail..tail + first.len()) {
            dst.copy_from_slice(first);
        }
        if let Some(dst) = self.buf.get_mut(..rest.len()) {
            dst.copy_from_slice(rest);
        }
        self.len += frame.len();
        true
    }

    /// Write queued bytes while the port is ready; never blocks.
    pub fn pump<W: Write + WriteReady>(&mut self, port: &mut W) {
        while self.len > 0 {
            if !matches!(port.write_ready(), Ok(true)) {
                return;
            }
            let end = (self.head + self.len).min(N);
            match port.write(self.buf.get(self.head..end).unwrap_or_default()) {
                Ok(0) | Err(_) => return,
                Ok(n) => {
                    self.head = (self.head + n) % N;
                    self.len -= n;
                }
            }
        }
    }
}

/// A 64-bit microsecond clock extended from a wrapping 32-bit cycle counter.
///
/// Exact as long as it is read more often than the counter wraps (23.9 s at 180 MHz; the control task reads it
/// every period). Whole cycles per microsecond (the boards' clocks are whole MHz; a fraction would be dropped);
/// the sub-microsecond rest is carried, so the clock does not drift.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MicrosClock {
    last_cycles: Option<u32>,
    micros: u64,
    rest_cycles: u32,
}

impl MicrosClock {
    /// Advances to the cycle count `now` of a `core_clock_hz` counter; returns microseconds since the first call.
    pub fn advance(&mut self, now: u32, core_clock_hz: u32) -> u64 {
        let per_us = (core_clock_hz / 1_000_000).max(1);
        if let Some(last) = self.last_cycles {
            let delta = now.wrapping_sub(last);
            // u32 arithmetic only: u64 division is a library call on the M4
            let mut us = delta / per_us;
            self.rest_cycles += delta % per_us;
            if self.rest_cycles >= per_us {
                self.rest_cycles -= per_us;
                us += 1;
            }
            self.micros = self.micros.wrapping_add(u64::from(us));
        }
        self.last_cycles = Some(now);
        self.micros
    }
}

/// The control task's own state.
pub struct ControlTask<const TXN: usize> {
    config: TaskConfig,
    stats: TaskStats,
    tx: TxQueue<TXN>,
    seq: u32,
    clock: MicrosClock,
    /// The period's outgoing frame: kept, not a local, so that no period spends clearing it (only the bytes the
    /// controller writes are sent).
    frame: [u8; controller_core::protocol::FRAME_MAX],
}

impl<const TXN: usize> ControlTask<TXN> {
    pub fn new(config: TaskConfig) -> Self {
        ControlTask {
            config,
            stats: TaskStats::default(),
            tx: TxQueue::new(),
            seq: 0,
            clock: MicrosClock::default(),
            frame: [0; controller_core::protocol::FRAME_MAX],
        }
    }

    /// The same task with its period counter starting at `seq` (to run a test across the counter's wrap).
    pub fn starting_at(mut self, seq: u32) -> Self {
        self.seq = seq;
        self
    }

    pub fn stats(&self) -> &TaskStats {
        &self.stats
    }

    /// One control period. A step also counts as an overrun when the board reports the next timer tick already
    /// pending at its end, whatever its own measured length.
    pub fn step<B: Board, C: StepController>(&mut self, board: &mut B, ctl: &mut C) {
        let core_clock_hz = board.core_clock_hz();
        let io = board.io();
        let t0 = io.cycles.now_cycles();
        let time_us = self.clock.advance(t0, core_clock_hz);

        let started = io.adc.start_conversion();
        let shaft: ShaftState = io.shaft.shaft();
        let sample = started.and_then(|()| io.adc.read(self.config.adc_max_polls));
        let (seq, time_us) = io.adc.stamp().unwrap_or((self.seq, time_us));
        let (sample, status) = match sample {
            Ok(s) => (s, Ok(())),
            Err(e) => {
                self.stats.adc_errors = self.stats.adc_errors.wrapping_add(1);
                (Sample { probes_m: [0.0; 4], coil_current_a: f32::NAN }, Err(e))
            }
        };
        let m = Measurement {
            seq,
            time_us,
            probes_m: sample.probes_m,
            coil_current_a: sample.coil_current_a,
            sample: status,
            shaft,
        };
        self.seq = self.seq.wrapping_add(1);

        let frame = &mut self.frame;
        let (cmd, n) = ctl.step(&m, &self.stats, frame);
        let encoded = if n > 0 && ctl.tx_is_report() { frame.get(..n) } else { None };
        if io.coil.apply_encoded(&cmd, sample.coil_current_a, encoded).is_err() {
            self.stats.coil_errors = self.stats.coil_errors.wrapping_add(1);
        }
        if n > 0 && !self.tx.push(&frame[..n.min(frame.len())]) {
            self.stats.tx_dropped = self.stats.tx_dropped.wrapping_add(1);
        }
        self.tx.pump(io.serial);
        let mut rx = [0u8; 16];
        if matches!(io.serial.read_ready(), Ok(true)) {
            if let Ok(k) = io.serial.read(&mut rx) {
                ctl.receive(&rx[..k.min(rx.len())]);
            }
        }

        let cycles = io.cycles.now_cycles().wrapping_sub(t0);
        let tick_missed = board.next_tick_pending();
        self.stats.steps = self.stats.steps.wrapping_add(1);
        self.stats.last_cycles = cycles;
        self.stats.max_cycles = self.stats.max_cycles.max(cycles);
        if cycles <= self.config.budget_cycles && !tick_missed {
            board.io().watchdog.feed();
        } else {
            self.stats.overruns = self.stats.overruns.wrapping_add(1);
        }
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::ad7606::{Ad7606, Ad7606Config};
    use crate::board::BoardIo;
    use crate::coil::{CoilConfig, CoilDriver};
    use crate::keyphasor::{CapturedShaft, KeyCapture, Keyphasor, SpeedEstimator};
    use controller_core::protocol::ActuatorFrame;
    use core::cell::Cell;
    use core::convert::Infallible;
    use embedded_hal::digital::{ErrorType as PinErrorType, InputPin, OutputPin};
    use embedded_hal::pwm::{ErrorType as PwmErrorType, SetDutyCycle};
    use embedded_hal::spi::{ErrorType as SpiErrorType, Operation, SpiDevice};
    use std::vec::Vec;

    /// An AD7606 on a fake bus: returns fixed codes; BUSY reads high for `busy_polls` polls after CONVST.
    struct FakeSpi {
        codes: [i16; 5],
        /// Codes of a 1000 rpm orbit on the probes (one revolution per 600 reads), else `codes` as they are.
        orbit: Option<u32>,
    }
    impl SpiErrorType for FakeSpi {
        type Error = Infallible;
    }
    impl SpiDevice for FakeSpi {
        fn transaction(&mut self, ops: &mut [Operation<'_, u8>]) -> Result<(), Infallible> {
            let mut codes = self.codes;
            if let Some(k) = self.orbit.as_mut() {
                let phase = *k as f64 * core::f64::consts::TAU / 600.0;
                // 2579 codes = 100 um at the default chain
                codes[0] = (2579.0 * phase.cos()) as i16;
                codes[1] = (2579.0 * phase.sin()) as i16;
                codes[2] = (1290.0 * phase.cos()) as i16;
                codes[3] = (1290.0 * phase.sin()) as i16;
                *k += 1;
            }
            for op in ops {
                if let Operation::Read(buf) = op {
                    for (i, b) in buf.iter_mut().enumerate() {
                        *b = codes[i / 2].to_be_bytes()[i % 2];
                    }
                }
            }
            Ok(())
        }
    }
    struct Pin;
    impl PinErrorType for Pin {
        type Error = Infallible;
    }
    impl OutputPin for Pin {
        fn set_low(&mut self) -> Result<(), Infallible> {
            Ok(())
        }
        fn set_high(&mut self) -> Result<(), Infallible> {
            Ok(())
        }
    }
    struct Busy {
        polls_high: u32,
    }
    impl PinErrorType for Busy {
        type Error = Infallible;
    }
    impl InputPin for Busy {
        fn is_high(&mut self) -> Result<bool, Infallible> {
            if self.polls_high > 0 {
                self.polls_high -= 1;
                Ok(true)
            } else {
                Ok(false)
            }
        }
        fn is_low(&mut self) -> Result<bool, Infallible> {
            self.is_high().map(|h| !h)
        }
    }
    struct Pwm {
        duty: u16,
    }
    impl PwmErrorType for Pwm {
        type Error = Infallible;
    }
    impl SetDutyCycle for Pwm {
        fn max_duty_cycle(&self) -> u16 {
            1000
        }
        fn set_duty_cycle(&mut self, d: u16) -> Result<(), Infallible> {
            self.duty = d;
            Ok(())
        }
    }
    struct Key;
    impl Keyphasor for Key {
        fn capture(&mut self) -> KeyCapture {
            // 6 ms per revolution at a 1 MHz timer = 10000 rpm... here: 60000 ticks = 1000 rpm.
            KeyCapture { last_edge_ticks: 1000, period_ticks: 60_000, now_ticks: 16_000 }
        }
    }
    #[derive(Default)]
    struct Serial {
        out: Vec<u8>,
        inbox: Vec<u8>,
        room: usize,
    }
    impl embedded_io::ErrorType for Serial {
        type Error = Infallible;
    }
    impl embedded_io::Write for Serial {
        fn write(&mut self, b: &[u8]) -> Result<usize, Infallible> {
            let n = b.len().min(self.room);
            self.out.extend_from_slice(&b[..n]);
            self.room -= n;
            Ok(n)
        }
        fn flush(&mut self) -> Result<(), Infallible> {
            Ok(())
        }
    }
    impl embedded_io::WriteReady for Serial {
        fn write_ready(&mut self) -> Result<bool, Infallible> {
            Ok(self.room > 0)
        }
    }
    impl embedded_io::Read for Serial {
        fn read(&mut self, b: &mut [u8]) -> Result<usize, Infallible> {
            let n = b.len().min(self.inbox.len());
            b[..n].copy_from_slice(&self.inbox[..n]);
            self.inbox.drain(..n);
            Ok(n)
        }
    }
    impl embedded_io::ReadReady for Serial {
        fn read_ready(&mut self) -> Result<bool, Infallible> {
            Ok(!self.inbox.is_empty())
        }
    }
    #[derive(Default)]
    struct Dog {
        fed: u32,
    }
    impl Watchdog for Dog {
        fn feed(&mut self) {
            self.fed += 1;
        }
    }
    /// Each read advances the clock by `per_read` cycles: the step's measured length is 2 reads apart.
    struct Clock {
        t: Cell<u32>,
        per_read: u32,
    }
    impl CycleCounter for Clock {
        fn now_cycles(&self) -> u32 {
            let t = self.t.get();
            self.t.set(t.wrapping_add(self.per_read));
            t
        }
    }

    struct Fake {
        adc: Ad7606<FakeSpi, Pin, Busy>,
        coil: CoilDriver<Pwm, Pin>,
        shaft: CapturedShaft<Key>,
        serial: Serial,
        dog: Dog,
        clock: Clock,
        pending: bool,
    }
    impl Board for Fake {
        type Adc = Ad7606<FakeSpi, Pin, Busy>;
        type Coil = CoilDriver<Pwm, Pin>;
        type Shaft = CapturedShaft<Key>;
        type Serial = Serial;
        type Watchdog = Dog;
        type Cycles = Clock;
        fn core_clock_hz(&self) -> u32 {
            1_000_000
        }
        fn next_tick_pending(&mut self) -> bool {
            self.pending
        }
        fn io(&mut self) -> BoardIo<'_, Self> {
            BoardIo {
                adc: &mut self.adc,
                coil: &mut self.coil,
                shaft: &mut self.shaft,
                serial: &mut self.serial,
                watchdog: &mut self.dog,
                cycles: &self.clock,
            }
        }
    }

    fn board(codes: [i16; 5], busy_polls: u32, cycles_per_step: u32) -> Fake {
        let adc =
            Ad7606::new(FakeSpi { codes, orbit: None }, Pin, Busy { polls_high: busy_polls }, Ad7606Config::default())
                .unwrap();
        Fake {
            adc,
            coil: CoilDriver::new(Pwm { duty: 0 }, Pin, CoilConfig::default()).unwrap(),
            shaft: CapturedShaft { capture: Key, speed: SpeedEstimator::new(1e6, 1.0).unwrap() },
            serial: Serial { room: usize::MAX, ..Default::default() },
            dog: Dog::default(),
            clock: Clock { t: Cell::new(u32::MAX - 3), per_read: cycles_per_step },
            pending: false,
        }
    }

    /// Records what it saw; commands a fixed current and emits a 3-byte frame.
    #[derive(Default)]
    struct Recorder {
        seen: Vec<Measurement>,
        received: Vec<u8>,
        enable: bool,
    }
    impl StepController for Recorder {
        fn step(&mut self, m: &Measurement, _: &TaskStats, tx: &mut [u8]) -> (Command, usize) {
            self.seen.push(*m);
            tx[..3].copy_from_slice(&[1, 2, 0]);
            (Command { current_a: 1.0, enable: self.enable, report: ActuatorFrame::default() }, 3)
        }
        fn receive(&mut self, bytes: &[u8]) {
            self.received.extend_from_slice(bytes);
        }
    }

    const CFG: TaskConfig = TaskConfig { budget_cycles: 100, adc_max_polls: 8 };

    fn task() -> ControlTask<16> {
        ControlTask::new(CFG)
    }

    #[test]
    fn a_step_measures_commands_and_feeds_the_watchdog() {
        // 0.787 V on disc x = 100 um; 2 V on the current sense = 1 A.
        let mut b = board([2579, 0, 0, 0, 6554], 3, 50);
        b.serial.inbox.extend_from_slice(&[9, 8, 7]);
        let mut c = Recorder { enable: true, ..Default::default() };
        let mut t = task();
        t.step(&mut b, &mut c);
        let m = c.seen[0];
        assert_eq!(m.sample, Ok(()));
        assert!((m.probes_m[0] - 100e-6).abs() < 1e-7, "{}", m.probes_m[0]);
        assert!((m.coil_current_a - 1.0).abs() < 1e-3);
        assert!(m.shaft.valid && (m.shaft.speed_rad_s - 104.719_76).abs() < 1e-3);
        assert!((m.shaft.angle_rad - core::f32::consts::TAU * 0.25).abs() < 1e-4);
        assert_eq!(b.serial.out, [1, 2, 0], "telemetry frame went out");
        assert_eq!(c.received, [9, 8, 7], "config bytes reached the controller");
        assert_eq!(b.dog.fed, 1);
        assert_eq!(t.stats().overruns, 0);
        assert_eq!(t.stats().last_cycles, 50, "timing is wrap-safe across the counter overflow");
        assert!(b.coil.is_enabled());
    }

    #[test]
    fn overrun_or_missed_tick_starves_the_watchdog() {
        let mut b = board([0; 5], 0, 150);
        let mut c = Recorder { enable: true, ..Default::default() };
        let mut t = task();
        t.step(&mut b, &mut c);
        assert_eq!((b.dog.fed, t.stats().overruns), (0, 1), "over budget");
        let mut b = board([0; 5], 0, 10);
        b.pending = true;
        t.step(&mut b, &mut c);
        b.pending = false;
        assert_eq!((b.dog.fed, t.stats().overruns), (0, 2), "missed tick");
        t.step(&mut b, &mut c);
        assert_eq!(b.dog.fed, 1);
        assert_eq!(t.stats().max_cycles, 150);
    }

    #[test]
    fn adc_timeout_and_clipping_reach_the_controller_as_bad_samples() {
        let mut b = board([0; 5], 100, 10); // BUSY never falls within 8 polls
        let mut c = Recorder::default();
        let mut t = task();
        t.step(&mut b, &mut c);
        assert_eq!(c.seen[0].sample, Err(SampleError::Failed));
        let mut b = board([i16::MAX, 0, 0, 0, 0], 0, 10);
        t.step(&mut b, &mut c);
        assert_eq!(c.seen[1].sample, Err(SampleError::Failed));
        assert_eq!(c.seen[1].seq, 1);
        assert_eq!(t.stats().adc_errors, 2);
        assert!(!b.coil.is_enabled(), "controller asked for the safe state");
    }

    #[test]
    fn tx_queue_keeps_frames_whole_and_drains_as_the_port_allows() {
        let mut q: TxQueue<8> = TxQueue::new();
        assert!(q.push(&[1, 2, 3, 4, 5]));
        assert!(!q.push(&[6, 7, 8, 9]), "does not fit: nothing queued");
        assert_eq!(q.len(), 5);
        let mut port = Serial { room: 2, ..Default::default() };
        q.pump(&mut port);
        assert_eq!(port.out, [1, 2]);
        assert!(q.push(&[6, 7, 8, 9, 10]), "wraps around the ring");
        port.room = 100;
        q.pump(&mut port);
        assert_eq!(port.out, [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]);
        assert!(q.is_empty());
    }

    #[test]
    fn the_time_base_is_64_bit_and_carries_the_sub_microsecond_rest() {
        let mut c = MicrosClock::default();
        assert_eq!(c.advance(u32::MAX - 100, 180_000_000), 0);
        // across the 32-bit wrap: 281 cycles later
        assert_eq!(c.advance(180, 180_000_000), 1, "281 cycles = 1 us + 101 cycles carried");
        let mut t = 0;
        for k in 1..=100_000u32 {
            t = c.advance(180u32.wrapping_add(k.wrapping_mul(18_000)), 180_000_000);
        }
        assert_eq!(t, 1 + 10_000_000, "100 us per step, exactly, across many counter wraps");
    }

    /// The board-independent controller wiring on a fake board whose probes see a live orbit: `Running` through
    /// the wraps of the period counter and the cycle counter; a dead ADC gives the safe current at once, and the
    /// law comes back by the recovery rule when it lives again.
    #[test]
    fn the_real_controller_runs_across_the_counter_wraps_and_fails_safe_on_a_dead_adc() {
        use crate::app::FirmwareController;
        use controller_core::law::{LawGains, LawKind};
        use controller_core::supervisor::Mode;
        use controller_core::{ControllerConfig, MaxController};

        // an ADC seeing the orbit and 1 A on the current sense, BUSY high for `busy` polls
        let orbiting_adc = |busy: u32| {
            let codes = [0, 0, 0, 0, 6554];
            Ad7606::new(FakeSpi { codes, orbit: Some(0) }, Pin, Busy { polls_high: busy }, Ad7606Config::default())
                .unwrap()
        };
        // passive at 1 A: the fake's current sense reads 1 A, so the actuator check sees a coil that follows; the
        // fake's orbit is no trajectory of the model, so the cross-check (which would rightly refuse it) is off:
        // this test is about the counters and the dead ADC
        let base = crate::app::controller_config(&Ad7606Config::default(), ControllerConfig::default());
        let cfg = ControllerConfig {
            law: LawKind::Passive,
            gains: LawGains { passive_current_a: 1.0, ..LawGains::default() },
            supervisor: controller_core::supervisor::SupervisorConfig { cross_check_ratio_max: 0.0, ..base.supervisor },
            ..base
        };
        let mut c = FirmwareController::new(MaxController::builtin(cfg).unwrap());
        let sup = c.ctl.config().supervisor;
        // 100 us per step: 2 clock reads of 50 cycles at 1 MHz
        let mut b = board([0, 0, 0, 0, 6554], 0, 50);
        b.adc = orbiting_adc(0);
        let start = u32::MAX - 300;
        let mut t = task().starting_at(start);
        let mut steps = 0u32;
        while c.ctl.mode() != Mode::Running {
            t.step(&mut b, &mut c);
            steps += 1;
            assert!(steps <= sup.recovery_frames, "not running after {steps} periods");
        }
        assert_eq!(steps, sup.recovery_frames);
        // across the seq wrap (the cycle counter wrapped in the first step): still running, no fault
        for _ in 0..600 {
            t.step(&mut b, &mut c);
            assert_eq!(c.ctl.mode(), Mode::Running, "running across the wraps");
        }
        // dead ADC: the conversion never finishes
        b.adc = orbiting_adc(u32::MAX);
        for _ in 0..2000 {
            t.step(&mut b, &mut c);
            assert_eq!(c.ctl.mode(), Mode::Fault);
            assert_eq!(c.ctl.last_command_a(), sup.safe_current_a, "safe current, never a frozen command");
        }
        b.adc = orbiting_adc(0);
        let mut back = 0;
        while c.ctl.mode() != Mode::Running {
            t.step(&mut b, &mut c);
            back += 1;
            assert!(back <= sup.recovery_frames + 2, "not back after {back} periods");
        }
        assert!(b.dog.fed > 2500, "the watchdog is fed while the controller is alive");
    }
}
