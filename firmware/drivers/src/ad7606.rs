//! AD7606-class simultaneous-sampling 16-bit ADC on SPI: the four proximity probes and the coil current.
//!
//! Channel order (the board wiring, see `firmware/README.md`): V1 disc x, V2 disc y, V3 damper x, V4 damper y,
//! V5 coil current sense. Only these five channels are clocked out (the part allows stopping after any channel).
//!
//! Conversion: a rising edge on CONVST starts all channels at once (the probes are sampled at the same instant, which
//! the observer assumes); BUSY stays high until the results are ready. Serial read-out is MSB first, two's complement,
//! 16 bits per channel on DOUTA, SPI mode 2 (clock idles high; DB15 is valid at the CS falling edge and each following
//! bit appears on an SCLK falling edge).
//!
//! Conversion to SI happens here, at the edge: volts -> metres through the probe sensitivity (7.87 V/mm for the
//! API 670 style probes of the default rotor, i.e. 7870 V/m), volts -> amperes through the current-sense gain. A code
//! at either end of the scale means the input is clipped and is reported as an error rather than as a position: a
//! clipped probe would feed the observer a wrong, plausible-looking number. Note that +-10 V at 7.87 V/mm covers
//! only +-1.27 mm of the probes' +-1.5 mm range.

pub use crate::board::Sample;
use crate::board::SampleError;
use embedded_hal::digital::{InputPin, OutputPin};
use embedded_hal::spi::SpiDevice;

/// Number of channels read per conversion (4 probes + coil current).
pub const CHANNELS: usize = 5;
/// Index of the coil current channel in a raw conversion.
pub const COIL_CHANNEL: usize = 4;

/// Analog input range, set by the RANGE pin (a board strap, not a register).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum InputRange {
    /// +-10 V (RANGE high); 1 LSB = 305.2 uV.
    PlusMinus10V,
    /// +-5 V (RANGE low); 1 LSB = 152.6 uV.
    PlusMinus5V,
}

impl InputRange {
    /// Full-scale input in volts (the positive end of the range).
    pub const fn full_scale_v(self) -> f32 {
        match self {
            InputRange::PlusMinus10V => 10.0,
            InputRange::PlusMinus5V => 5.0,
        }
    }

    /// Volts per code.
    pub const fn lsb_v(self) -> f32 {
        self.full_scale_v() / 32768.0
    }
}

/// Calibration of one proximity probe channel.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ProbeCalibration {
    /// Sensitivity in V/m (7.87 V/mm = 7870 V/m; the sign absorbs the probe's mounting direction).
    pub sensitivity_v_per_m: f32,
    /// Output voltage at the centred (zero) position, after the gap-voltage removal of the signal conditioner.
    pub offset_v: f32,
}

/// Driver configuration: input range, probe calibrations, current sense, plausibility limits.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Ad7606Config {
    pub range: InputRange,
    /// Probes in the order [disc x, disc y, damper x, damper y].
    pub probes: [ProbeCalibration; 4],
    /// Coil current sense gain in V/A (shunt amplifier of the H-bridge).
    pub coil_sense_v_per_a: f32,
    /// Current-sense output at zero current, V.
    pub coil_sense_offset_v: f32,
    /// A probe reading beyond +-this is rejected (the probes' linear range, 1.5 mm by default).
    pub probe_range_m: f32,
    /// A coil current beyond +-this is rejected (a broken sense line or a runaway driver).
    pub coil_range_a: f32,
}

/// Probe sensitivity of the default rotor: 7.87 V/mm.
pub const DEFAULT_PROBE_SENSITIVITY_V_PER_M: f32 = 7870.0;

impl Default for Ad7606Config {
    fn default() -> Self {
        let p = ProbeCalibration { sensitivity_v_per_m: DEFAULT_PROBE_SENSITIVITY_V_PER_M, offset_v: 0.0 };
        Ad7606Config {
            range: InputRange::PlusMinus10V,
            probes: [p; 4],
            coil_sense_v_per_a: 2.0,
            coil_sense_offset_v: 0.0,
            probe_range_m: 1.5e-3,
            coil_range_a: 3.0,
        }
    }
}

/// A configuration field outside its valid range.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ConfigError {
    /// `probes[index].sensitivity_v_per_m` must be finite with 100 <= |s| <= 1e6 V/m.
    ProbeSensitivity { index: u8 },
    /// `probes[index].offset_v` must be finite and inside the input range.
    ProbeOffset { index: u8 },
    /// `coil_sense_v_per_a` must be finite with 0.01 <= |g| <= 100 V/A.
    CoilSenseGain,
    /// `coil_sense_offset_v` must be finite and inside the input range.
    CoilSenseOffset,
    /// `probe_range_m` must be finite, in (0, 0.01] m.
    ProbeRange,
    /// `coil_range_a` must be finite, in (0, 100] A.
    CoilRange,
}

impl Ad7606Config {
    /// Check every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let fs = self.range.full_scale_v();
        for (i, p) in self.probes.iter().enumerate() {
            let s = p.sensitivity_v_per_m;
            if !(s.is_finite() && (100.0..=1.0e6).contains(&s.abs())) {
                return Err(ConfigError::ProbeSensitivity { index: i as u8 });
            }
            if !(p.offset_v.is_finite() && p.offset_v.abs() < fs) {
                return Err(ConfigError::ProbeOffset { index: i as u8 });
            }
        }
        let g = self.coil_sense_v_per_a;
        if !(g.is_finite() && (0.01..=100.0).contains(&g.abs())) {
            return Err(ConfigError::CoilSenseGain);
        }
        if !(self.coil_sense_offset_v.is_finite() && self.coil_sense_offset_v.abs() < fs) {
            return Err(ConfigError::CoilSenseOffset);
        }
        if !(self.probe_range_m.is_finite() && self.probe_range_m > 0.0 && self.probe_range_m <= 0.01) {
            return Err(ConfigError::ProbeRange);
        }
        if !(self.coil_range_a.is_finite() && self.coil_range_a > 0.0 && self.coil_range_a <= 100.0) {
            return Err(ConfigError::CoilRange);
        }
        Ok(())
    }
}

/// Driver errors. `E` is the SPI device's error type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Error<E> {
    Spi(E),
    /// CONVST or BUSY pin error.
    Pin,
    /// BUSY still high: the conversion has not finished (read started too early).
    Busy,
    /// The channel's code is at an end of the scale: the input is clipped.
    Saturated {
        channel: u8,
    },
    /// The channel converts to a value outside the configured plausible range.
    OutOfRange {
        channel: u8,
    },
}

/// The ADC: an SPI device (chip select handled by the `SpiDevice`), CONVST output and BUSY input.
pub struct Ad7606<SPI, CONVST, BUSY> {
    spi: SPI,
    convst: CONVST,
    busy: BUSY,
    config: Ad7606Config,
}

impl<SPI, CONVST, BUSY> Ad7606<SPI, CONVST, BUSY>
where
    SPI: SpiDevice,
    CONVST: OutputPin,
    BUSY: InputPin,
{
    /// Take the bus and pins; checks the configuration. CONVST is driven high (its idle level).
    pub fn new(spi: SPI, mut convst: CONVST, busy: BUSY, config: Ad7606Config) -> Result<Self, ConfigError> {
        config.validate()?;
        // A pin error here surfaces as Error::Pin at the first conversion, where it can be reported.
        let _ = convst.set_high();
        Ok(Ad7606 { spi, convst, busy, config })
    }

    pub fn config(&self) -> &Ad7606Config {
        &self.config
    }

    /// Start a conversion of all channels (CONVST low then high; the rising edge samples).
    pub fn start_conversion(&mut self) -> Result<(), Error<SPI::Error>> {
        self.convst.set_low().map_err(|_| Error::Pin)?;
        self.convst.set_high().map_err(|_| Error::Pin)
    }

    /// True while the conversion is running.
    pub fn is_busy(&mut self) -> Result<bool, Error<SPI::Error>> {
        self.busy.is_high().map_err(|_| Error::Pin)
    }

    /// Read the five codes of the finished conversion.
    pub fn read_raw(&mut self) -> Result<[i16; CHANNELS], Error<SPI::Error>> {
        if self.is_busy()? {
            return Err(Error::Busy);
        }
        let mut buf = [0u8; 2 * CHANNELS];
        self.spi.read(&mut buf).map_err(Error::Spi)?;
        let mut codes = [0i16; CHANNELS];
        for (c, b) in codes.iter_mut().zip(buf.chunks_exact(2)) {
            *c = i16::from_be_bytes([b[0], b[1]]);
        }
        Ok(codes)
    }

    /// Read the finished conversion and convert it to SI units with range checks.
    pub fn read(&mut self) -> Result<Sample, Error<SPI::Error>> {
        let codes = self.read_raw()?;
        convert(&self.config, &codes).map_err(|e| match e {
            ConvertError::Saturated { channel } => Error::Saturated { channel },
            ConvertError::OutOfRange { channel } => Error::OutOfRange { channel },
        })
    }

    /// Give back the bus and pins.
    pub fn release(self) -> (SPI, CONVST, BUSY) {
        (self.spi, self.convst, self.busy)
    }
}

/// The AD7606 as the control task's front end: any driver error is a failed sample (the task counts it; the
/// controller gets non-finite values).
impl<SPI, CONVST, BUSY> crate::board::Adc for Ad7606<SPI, CONVST, BUSY>
where
    SPI: SpiDevice,
    CONVST: OutputPin,
    BUSY: InputPin,
{
    fn start_conversion(&mut self) -> Result<(), SampleError> {
        Ad7606::start_conversion(self).map_err(|_| SampleError::Failed)
    }

    fn read(&mut self, max_polls: u32) -> Result<Sample, SampleError> {
        for _ in 0..max_polls {
            if !self.is_busy().map_err(|_| SampleError::Failed)? {
                return Ad7606::read(self).map_err(|_| SampleError::Failed);
            }
        }
        Err(SampleError::Failed)
    }
}

/// Why a set of codes is not a valid sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ConvertError {
    Saturated { channel: u8 },
    OutOfRange { channel: u8 },
}

/// Codes -> SI (pure; the SPI-free half of [`Ad7606::read`]).
pub fn convert(config: &Ad7606Config, codes: &[i16; CHANNELS]) -> Result<Sample, ConvertError> {
    let lsb = config.range.lsb_v();
    for (i, &c) in codes.iter().enumerate() {
        if c == i16::MAX || c == i16::MIN {
            return Err(ConvertError::Saturated { channel: i as u8 });
        }
    }
    let mut probes_m = [0.0f32; 4];
    for (i, (x, p)) in probes_m.iter_mut().zip(config.probes.iter()).enumerate() {
        let v = codes[i] as f32 * lsb;
        *x = (v - p.offset_v) / p.sensitivity_v_per_m;
        if x.abs() > config.probe_range_m {
            return Err(ConvertError::OutOfRange { channel: i as u8 });
        }
    }
    let v = codes[COIL_CHANNEL] as f32 * lsb;
    let coil_current_a = (v - config.coil_sense_offset_v) / config.coil_sense_v_per_a;
    if coil_current_a.abs() > config.coil_range_a {
        return Err(ConvertError::OutOfRange { channel: COIL_CHANNEL as u8 });
    }
    Ok(Sample { probes_m, coil_current_a })
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use embedded_hal_mock::eh1::digital::{Mock as PinMock, State, Transaction as PinTx};
    use embedded_hal_mock::eh1::spi::{Mock as SpiMock, Transaction as SpiTx};
    use std::vec::Vec;

    fn code_bytes(codes: &[i16; CHANNELS]) -> Vec<u8> {
        codes.iter().flat_map(|c| c.to_be_bytes()).collect()
    }

    /// Code that a +-10 V ADC produces for `v` volts (round to nearest, as the converter does).
    fn code_for_v(v: f64) -> i16 {
        (v * 32768.0 / 10.0).round() as i16
    }

    #[test]
    fn conversion_then_read_gives_si_values() {
        // 100 um at 7.87 V/mm is 0.787 V; -250 um is -1.9675 V; 1.25 A at 2 V/A is 2.5 V.
        let volts = [0.787, -1.9675, 0.0, 7.87 * 1.2, 2.5];
        let codes: [i16; CHANNELS] = core::array::from_fn(|i| code_for_v(volts[i]));
        let spi =
            SpiMock::new(&[SpiTx::transaction_start(), SpiTx::read_vec(code_bytes(&codes)), SpiTx::transaction_end()]);
        let convst = PinMock::new(&[PinTx::set(State::High), PinTx::set(State::Low), PinTx::set(State::High)]);
        let busy = PinMock::new(&[PinTx::get(State::High), PinTx::get(State::Low)]);
        let mut adc = Ad7606::new(spi, convst, busy, Ad7606Config::default()).unwrap();
        adc.start_conversion().unwrap();
        assert!(adc.is_busy().unwrap());
        let s = adc.read().unwrap();
        let lsb_m = 10.0 / 32768.0 / 7870.0; // 38.8 nm per code: the quantisation of the probe reading
        let want = [100e-6, -250e-6, 0.0, 1.2e-3];
        for (got, want) in s.probes_m.iter().zip(want) {
            assert!((*got as f64 - want).abs() <= 0.5 * lsb_m + 1e-12, "{got} vs {want}");
        }
        assert!((s.coil_current_a - 1.25).abs() < 0.5 * 10.0 / 32768.0 / 2.0 + 1e-6);
        let (mut spi, mut convst, mut busy) = adc.release();
        spi.done();
        convst.done();
        busy.done();
    }

    #[test]
    fn read_while_busy_is_refused_without_touching_the_bus() {
        let mut spi = SpiMock::new(&[]);
        let mut convst = PinMock::new(&[PinTx::set(State::High)]);
        let mut busy = PinMock::new(&[PinTx::get(State::High)]);
        let mut adc = Ad7606::new(spi.clone(), convst.clone(), busy.clone(), Ad7606Config::default()).unwrap();
        assert_eq!(adc.read(), Err(Error::Busy));
        spi.done();
        convst.done();
        busy.done();
    }

    #[test]
    fn clipped_and_implausible_inputs_are_errors() {
        let cfg = Ad7606Config::default();
        let mut codes = [0i16; CHANNELS];
        codes[2] = i16::MAX;
        assert_eq!(convert(&cfg, &codes), Err(ConvertError::Saturated { channel: 2 }));
        codes[2] = i16::MIN;
        assert_eq!(convert(&cfg, &codes), Err(ConvertError::Saturated { channel: 2 }));
        // A tighter probe range than the ADC span: 0.5 mm at 7.87 V/mm = 3.935 V; 4 V is beyond it.
        let tight = Ad7606Config { probe_range_m: 0.5e-3, ..cfg };
        let mut codes = [0i16; CHANNELS];
        codes[1] = code_for_v(4.0);
        assert_eq!(convert(&tight, &codes), Err(ConvertError::OutOfRange { channel: 1 }));
        codes[1] = code_for_v(3.9);
        assert!(convert(&tight, &codes).is_ok());
        // 7 V on the current sense at 2 V/A is 3.5 A > 3 A.
        let mut codes = [0i16; CHANNELS];
        codes[COIL_CHANNEL] = code_for_v(-7.0);
        assert_eq!(convert(&cfg, &codes), Err(ConvertError::OutOfRange { channel: COIL_CHANNEL as u8 }));
    }

    #[test]
    fn calibration_offset_and_sign_are_applied() {
        let mut cfg = Ad7606Config::default();
        cfg.probes[0] = ProbeCalibration { sensitivity_v_per_m: -7870.0, offset_v: 1.0 };
        cfg.range = InputRange::PlusMinus5V;
        let mut codes = [0i16; CHANNELS];
        codes[0] = (2.0f64 * 32768.0 / 5.0).round() as i16; // 2 V: 1 V above the offset, negative sensitivity
        let s = convert(&cfg, &codes).unwrap();
        assert!((s.probes_m[0] as f64 + 1.0 / 7870.0).abs() < 1e-8, "{}", s.probes_m[0]);
    }

    #[test]
    fn bad_configuration_names_the_field() {
        let ok = Ad7606Config::default();
        assert_eq!(ok.validate(), Ok(()));
        let mut c = ok;
        c.probes[3].sensitivity_v_per_m = f32::NAN;
        assert_eq!(c.validate(), Err(ConfigError::ProbeSensitivity { index: 3 }));
        let mut c = ok;
        c.probes[1].offset_v = 12.0;
        assert_eq!(c.validate(), Err(ConfigError::ProbeOffset { index: 1 }));
        assert_eq!(Ad7606Config { coil_sense_v_per_a: 0.0, ..ok }.validate(), Err(ConfigError::CoilSenseGain));
        assert_eq!(Ad7606Config { probe_range_m: -1.0, ..ok }.validate(), Err(ConfigError::ProbeRange));
        assert_eq!(Ad7606Config { coil_range_a: f32::INFINITY, ..ok }.validate(), Err(ConfigError::CoilRange));
        let spi = SpiMock::new(&[]);
        let pin = PinMock::new(&[]);
        let busy = PinMock::new(&[]);
        let bad = Ad7606Config { coil_sense_offset_v: 10.0, ..ok };
        assert!(matches!(Ad7606::new(spi.clone(), pin.clone(), busy.clone(), bad), Err(ConfigError::CoilSenseOffset)));
        let (mut s, mut p, mut b) = (spi, pin, busy);
        s.done();
        p.done();
        b.done();
    }
}
