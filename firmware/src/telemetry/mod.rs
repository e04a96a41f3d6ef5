//! The per-period telemetry record: fixed size, versioned, little-endian, fixed-point, with a
//! CRC, so a byte stream of them can be logged at 100 Hz over a 115 200 Bd link (80 bytes a
//! period = 8 kB/s) and replayed on the host. The layout table is in docs/firmware.md
//! §Telemetry; [`RECORD_LEN`] bytes per record, [`decode`] is the inverse of
//! [`TelemetryRecord::encode`] on the quantisation grid.
//!
//! Scaled values are `i16`: angles 1e-4 rad, rates 1e-3 rad/s, momenta 1e-4 kg·m²/s, torques
//! 1e-3 N·m (the law's unclipped request 1e-2 N·m). Out-of-range values saturate at ±32767;
//! NaN is stored as −32768 and decodes as NaN.

use crate::joints::{JOINT_COUNT, SERVO_COUNT};
use crate::observer::ContactMode;
use crate::supervisor::{FaultFlags, LandingPrediction, Phase, WarningFlags};

/// First byte of every record.
pub const SYNC: u8 = 0xB7;
/// Layout version of this module.
pub const VERSION: u8 = 1;
/// Bytes per record, CRC included.
pub const RECORD_LEN: usize = 80;

/// A fixed-point field's unit: the code is round(v · `per`), the value code · `size`. The
/// encoder multiplies by `per` (exact in f32) instead of dividing by `size`: a divide is
/// ~480 cycles on the ATmega128, and a record has 24 such fields.
#[derive(Clone, Copy)]
struct Unit {
    size: f32,
    per: f32,
}

impl Unit {
    /// `per` codes a unit; `size` = 1/`per`, rounded once (the nearest f32 to 10⁻ⁿ, as the
    /// literal would be).
    const fn per(per: f32) -> Unit {
        Unit {
            size: 1.0 / per,
            per,
        }
    }
}

const ANGLE: Unit = Unit::per(1e4);
const RATE: Unit = Unit::per(1e3);
const MOMENTUM: Unit = Unit::per(1e4);
const TORQUE: Unit = Unit::per(1e3);
const REQUEST: Unit = Unit::per(1e2);
const NAN_CODE: i16 = i16::MIN;

/// One period, decoded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TelemetryRecord {
    pub sequence: u16,
    pub time_us: u32,
    pub phase: Phase,
    pub mode: ContactMode,
    /// The torque request of this period.
    pub torque_enabled: bool,
    /// Bit j: joint j measured this period.
    pub measured: u8,
    /// Bit j: joint j's rate came from the position difference.
    pub rate_from_position: u8,
    pub faults: FaultFlags,
    pub warnings: WarningFlags,
    /// θ_b from Present Position, rad.
    pub theta_b: [f32; JOINT_COUNT],
    /// θ̇_b from Present Speed, rad/s.
    pub rate_register: [f32; JOINT_COUNT],
    /// θ̇_b as estimated (fused), rad/s.
    pub rate: [f32; JOINT_COUNT],
    /// Observer θ1, rad, and θ̇1, rad/s.
    pub theta1: f32,
    pub theta1_dot: f32,
    /// Observer momentum (σ in stance, L_cm in flight, heel momentum on the heel), kg·m²/s.
    pub momentum: f32,
    /// Law (20)'s torques before the limit, and as commanded, N·m.
    pub torque_requested: [f32; JOINT_COUNT],
    pub torque_commanded: [f32; JOINT_COUNT],
    /// Joint torque from Present Load, N·m.
    pub torque_measured: [f32; JOINT_COUNT],
    /// Moving Speed values written.
    pub wheel: [u16; SERVO_COUNT],
    /// The landing prediction of this jump, once made.
    pub landing: Option<LandingPrediction>,
    /// The lowest supply voltage used for the commands, V (0.1 V steps).
    pub supply_voltage: f32,
}

/// Why a byte slice is not a record.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum TelemetryError {
    /// Fewer than [`RECORD_LEN`] bytes.
    Truncated,
    /// The first byte is not [`SYNC`].
    Sync,
    /// A layout version this decoder does not know.
    Version(u8),
    /// The CRC does not match.
    Crc,
    /// A phase or mode code out of range.
    Field,
}

/// CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection): `crc16(b"123456789")` is
/// 0x29B1. A byte at a time with the polynomial's shifts folded in (x¹⁶ + x¹² + x⁵ + 1),
/// without a table, which the ATmega128 would hold in RAM: the same CRC as the bitwise
/// loop (tested), in a fifth of its cycles.
pub fn crc16(bytes: &[u8]) -> u16 {
    let mut crc: u16 = 0xFFFF;
    for &b in bytes {
        let mut x = (crc >> 8) as u8 ^ b;
        x ^= x >> 4;
        let x = x as u16;
        crc = (crc << 8) ^ (x << 12) ^ (x << 5) ^ x;
    }
    crc
}

fn to_fixed(v: f32, unit: Unit) -> i16 {
    // NaN from the bits (exponent all ones, mantissa not zero): `is_nan` is a ~35-cycle call
    // on the ATmega128, 27 times a record. The product is NaN exactly when v is (`per` is
    // finite and not zero).
    let x = v * unit.per;
    if x.to_bits() & 0x7FFF_FFFF > 0x7F80_0000 {
        return NAN_CODE;
    }
    round_to_i16(x)
}

/// x rounded half away from zero and saturated to ±32767 (x not NaN), from its bits: the
/// float compares and Rust's saturating cast cost ~700 cycles a field on the ATmega128, these
/// shifts a tenth of it. Equal to `(x ± 0.5) as i16` clamped (tested over the f32 range) but
/// at |x| = 0.5 − 2⁻²⁵, where that sum rounds to ±1.0 in f32 and so gives ±1.
fn round_to_i16(x: f32) -> i16 {
    let bits = x.to_bits();
    let e = (bits >> 23) & 0xFF;
    let magnitude = if e < 126 {
        // |x| < 0.5
        0
    } else if e >= 142 {
        // |x| ≥ 2¹⁵, inf included
        32767
    } else {
        // |x| = m · 2^(e − 150), m the 24-bit mantissa: ⌊2|x|⌋ from its top 16 bits
        // (e ≤ 141 shifts out at least the low 8), then half up.
        let top = ((bits >> 8) as u16 & 0x7FFF) | 0x8000;
        let twice = (top >> (141 - e)) as u32;
        ((twice + 1) >> 1).min(32767)
    };
    if bits >> 31 != 0 {
        -(magnitude as i16)
    } else {
        magnitude as i16
    }
}

fn from_fixed(v: i16, unit: Unit) -> f32 {
    if v == NAN_CODE {
        f32::NAN
    } else {
        v as f32 * unit.size
    }
}

fn mode_from_u8(v: u8) -> Option<ContactMode> {
    Some(match v {
        0 => ContactMode::HeelDown,
        1 => ContactMode::HeelUp,
        2 => ContactMode::Flight,
        3 => ContactMode::HeelContact,
        _ => return None,
    })
}

struct Writer<'a> {
    buf: &'a mut [u8; RECORD_LEN],
    at: usize,
}

impl Writer<'_> {
    /// `b` at the write position (a layout that overran the record would lose its tail; the
    /// layout is fixed and fits, `a_record_is_its_length`). One bounds check per field, not
    /// per byte: 27 fields a record, ~20 cycles a check on the ATmega128.
    fn bytes(&mut self, b: &[u8]) {
        if let Some(slot) = self.buf.get_mut(self.at..self.at + b.len()) {
            slot.copy_from_slice(b);
            self.at += b.len();
        }
    }
    fn u8(&mut self, v: u8) {
        self.bytes(&[v]);
    }
    fn u16(&mut self, v: u16) {
        self.bytes(&v.to_le_bytes());
    }
    fn fixed(&mut self, v: f32, unit: Unit) {
        self.bytes(&to_fixed(v, unit).to_le_bytes());
    }
    fn fixed3(&mut self, v: &[f32; JOINT_COUNT], unit: Unit) {
        for x in v {
            self.fixed(*x, unit);
        }
    }
}

struct Reader<'a> {
    buf: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn u8(&mut self) -> u8 {
        let v = self.buf.get(self.at).copied().unwrap_or(0);
        self.at += 1;
        v
    }
    fn u16(&mut self) -> u16 {
        let lo = self.u8();
        let hi = self.u8();
        u16::from_le_bytes([lo, hi])
    }
    fn u32(&mut self) -> u32 {
        let lo = self.u16() as u32;
        let hi = self.u16() as u32;
        lo | (hi << 16)
    }
    fn fixed(&mut self, unit: Unit) -> f32 {
        from_fixed(self.u16() as i16, unit)
    }
    fn fixed3(&mut self, unit: Unit) -> [f32; JOINT_COUNT] {
        let a = self.fixed(unit);
        let b = self.fixed(unit);
        let c = self.fixed(unit);
        [a, b, c]
    }
}

// Landing flag bits (byte 10).
const L_VALID: u8 = 1 << 0;
const L_STABLE: u8 = 1 << 1;
const L_SZD1: u8 = 1 << 2;
const L_SZD2: u8 = 1 << 3;
const L_FLAT: u8 = 1 << 4;
// Byte 11.
const TORQUE_BIT: u8 = 1 << 7;

impl TelemetryRecord {
    /// Writes the record into `buf` (layout in docs/firmware.md §Telemetry).
    pub fn encode(&self, buf: &mut [u8; RECORD_LEN]) {
        let mut w = Writer { buf, at: 0 };
        w.u8(SYNC);
        w.u8(VERSION);
        w.u16(self.sequence);
        w.bytes(&self.time_us.to_le_bytes());
        w.u8(self.phase as u8);
        w.u8(self.mode as u8);
        let landing_flags = match &self.landing {
            None => 0,
            Some(l) => {
                L_VALID
                    | if l.stable { L_STABLE } else { 0 }
                    | if l.szd1 { L_SZD1 } else { 0 }
                    | if l.szd2 { L_SZD2 } else { 0 }
                    | if l.flat_foot { L_FLAT } else { 0 }
            }
        };
        w.u8(landing_flags);
        w.u8((self.measured & 0x07)
            | ((self.rate_from_position & 0x07) << 3)
            | if self.torque_enabled { TORQUE_BIT } else { 0 });
        w.u16(self.faults.0);
        w.u16(self.warnings.0);
        w.fixed3(&self.theta_b, ANGLE);
        w.fixed3(&self.rate_register, RATE);
        w.fixed3(&self.rate, RATE);
        w.fixed(self.theta1, ANGLE);
        w.fixed(self.theta1_dot, RATE);
        w.fixed(self.momentum, MOMENTUM);
        w.fixed3(&self.torque_requested, REQUEST);
        w.fixed3(&self.torque_commanded, TORQUE);
        w.fixed3(&self.torque_measured, TORQUE);
        for v in &self.wheel {
            w.u16(*v);
        }
        let (lt, ls, lb) = match &self.landing {
            None => (0.0, 0.0, 0.0),
            Some(l) => (l.theta1, l.sigma, l.sigma_bound),
        };
        w.fixed(lt, ANGLE);
        w.fixed(ls, MOMENTUM);
        w.fixed(lb, MOMENTUM);
        let volts = self.supply_voltage * 10.0 + 0.5;
        let volts = if volts >= 255.0 {
            255
        } else if volts > 0.0 {
            volts as u8
        } else {
            0
        };
        w.u8(volts);
        w.u8(0);
        let crc = crc16(&w.buf[..RECORD_LEN - 2]);
        w.u16(crc);
    }

    /// The record as bytes.
    pub fn to_bytes(&self) -> [u8; RECORD_LEN] {
        let mut b = [0u8; RECORD_LEN];
        self.encode(&mut b);
        b
    }
}

/// Decodes one record from the start of `bytes`.
pub fn decode(bytes: &[u8]) -> Result<TelemetryRecord, TelemetryError> {
    if bytes.len() < RECORD_LEN {
        return Err(TelemetryError::Truncated);
    }
    let rec = &bytes[..RECORD_LEN];
    if rec[0] != SYNC {
        return Err(TelemetryError::Sync);
    }
    if rec[1] != VERSION {
        return Err(TelemetryError::Version(rec[1]));
    }
    let stored = u16::from_le_bytes([rec[RECORD_LEN - 2], rec[RECORD_LEN - 1]]);
    if crc16(&rec[..RECORD_LEN - 2]) != stored {
        return Err(TelemetryError::Crc);
    }
    let mut r = Reader { buf: rec, at: 2 };
    let sequence = r.u16();
    let time_us = r.u32();
    let phase = Phase::from_u8(r.u8()).ok_or(TelemetryError::Field)?;
    let mode = mode_from_u8(r.u8()).ok_or(TelemetryError::Field)?;
    let lf = r.u8();
    let bits = r.u8();
    let faults = FaultFlags(r.u16());
    let warnings = WarningFlags(r.u16());
    let theta_b = r.fixed3(ANGLE);
    let rate_register = r.fixed3(RATE);
    let rate = r.fixed3(RATE);
    let theta1 = r.fixed(ANGLE);
    let theta1_dot = r.fixed(RATE);
    let momentum = r.fixed(MOMENTUM);
    let torque_requested = r.fixed3(REQUEST);
    let torque_commanded = r.fixed3(TORQUE);
    let torque_measured = r.fixed3(TORQUE);
    let mut wheel = [0u16; SERVO_COUNT];
    for w in wheel.iter_mut() {
        *w = r.u16();
    }
    let lt = r.fixed(ANGLE);
    let ls = r.fixed(MOMENTUM);
    let lb = r.fixed(MOMENTUM);
    let landing = (lf & L_VALID != 0).then_some(LandingPrediction {
        theta1: lt,
        sigma: ls,
        sigma_bound: lb,
        szd1: lf & L_SZD1 != 0,
        szd2: lf & L_SZD2 != 0,
        flat_foot: lf & L_FLAT != 0,
        stable: lf & L_STABLE != 0,
    });
    let supply_voltage = r.u8() as f32 * 0.1;
    Ok(TelemetryRecord {
        sequence,
        time_us,
        phase,
        mode,
        torque_enabled: bits & TORQUE_BIT != 0,
        measured: bits & 0x07,
        rate_from_position: (bits >> 3) & 0x07,
        faults,
        warnings,
        theta_b,
        rate_register,
        rate,
        theta1,
        theta1_dot,
        momentum,
        torque_requested,
        torque_commanded,
        torque_measured,
        wheel,
        landing,
        supply_voltage,
    })
}

#[cfg(test)]
mod tests;
