//! Register values ↔ SI units.
//!
//! Sign convention, used throughout: **counter-clockwise (CCW) is positive**, seen from the
//! front of the servo as in the manuals' pictures. That is the direction in which the
//! position value grows (0 at the CW end, 1023 at the CCW end, \[EM\] *Goal Position*
//! picture; \[UM\] §3-4-2) and the direction of the register values with bit 10 clear
//! (\[EM\] *Moving Speed*, *Present Speed*, *Present Load*: "0~1,023 … CCW", "1,024~2,047 …
//! CW").
//!
//! Conversions from floating point saturate to the register's range and never panic; NaN
//! gives the neutral value stated at each function (0 / stop for the wheel command). All
//! rounding is to nearest. The code is `f32` only and needs no `libm`.

use core::f32::consts::PI;

/// Position register value of the centre (150°). \[EM\] *Goal Position* picture: "150°
/// (Goal Position = 0x200)".
pub const POSITION_CENTER: u16 = 512;

/// Largest position value (300°). \[EM\] *Goal Position*: "0 ~ 1,023 (0x3FF) is available".
pub const POSITION_MAX: u16 = 1023;

/// The angle between position 0 and 1023: 300°. \[UM\] §3-4-1 "Data 0 denotes 0° and Data
/// 1023 (0X3FF) 300°"; \[EM\] *Specifications* "Running Degree 0° ~ 300°".
pub const POSITION_RANGE_RAD: f32 = 300.0 * PI / 180.0;

/// Radians per position tick: 300° / 1023 ≈ 0.2933° (the "0.29°" of \[EM\] *Goal
/// Position* and *Specifications / Resolution*).
pub const RAD_PER_POSITION_TICK: f32 = POSITION_RANGE_RAD / POSITION_MAX as f32;

/// rpm per speed unit: "the unit is about 0.111rpm" (\[EM\] *Moving Speed*), "Moving Speed
/// and Present Speed can be converted into RPM when data value is multiplied by 0.111"
/// (\[UM\] §3-4-2).
pub const RPM_PER_SPEED_UNIT: f32 = 0.111;

/// rad/s per speed unit: 0.111 rpm × 2π / 60 ≈ 0.011 624 rad/s.
pub const RAD_S_PER_SPEED_UNIT: f32 = RPM_PER_SPEED_UNIT * 2.0 * PI / 60.0;

/// Largest magnitude of a signed speed/load/wheel register (10 bits). \[EM\] *Present
/// Speed*, *Present Load*.
pub const MAGNITUDE_MAX: u16 = 1023;

/// Bit 10 of Moving Speed (wheel mode), Present Speed and Present Load: set = CW.
/// \[EM\] *Moving Speed*: "the 10th bit becomes the direction bit"; \[UM\] §3-4-3
/// "Turn Direction = 1: CW Direction Turn".
pub const DIRECTION_CW_BIT: u16 = 1 << 10;

/// Round-to-nearest of a non-negative, finite `x` as `u32` (saturating; NaN → 0).
#[inline]
fn round_u32(x: f32) -> u32 {
    // `as` saturates and maps NaN to 0; adding 0.5 then truncating rounds half up.
    (x + 0.5) as u32
}

#[inline]
fn abs(x: f32) -> f32 {
    if x < 0.0 {
        -x
    } else {
        x
    }
}

// --- position ----------------------------------------------------------------------------

/// Position register → angle from the centre in rad (CCW positive): (ticks − 512) × 300°/1023.
/// Values above 1023 are read as 1023.
pub fn position_to_rad(ticks: u16) -> f32 {
    let t = if ticks > POSITION_MAX {
        POSITION_MAX
    } else {
        ticks
    };
    (t as f32 - POSITION_CENTER as f32) * RAD_PER_POSITION_TICK
}

/// Angle from the centre in rad (CCW positive) → position register, rounded to the nearest
/// tick and saturated to 0 ..= 1023. NaN gives the centre, 512.
pub fn rad_to_position(rad: f32) -> u16 {
    let ticks = POSITION_CENTER as f32 + rad / RAD_PER_POSITION_TICK;
    if ticks.is_nan() {
        return POSITION_CENTER;
    }
    if ticks <= 0.0 {
        return 0;
    }
    let t = round_u32(ticks);
    if t > POSITION_MAX as u32 {
        POSITION_MAX
    } else {
        t as u16
    }
}

// --- signed 10-bit registers -------------------------------------------------------------

/// Splits a Present Speed / Present Load / wheel Moving Speed value into a signed magnitude
/// (CCW positive): bit 10 is the direction, bits 0–9 the magnitude, bits 11–15 ignored.
pub const fn signed_magnitude(raw: u16) -> i16 {
    let mag = (raw & MAGNITUDE_MAX) as i16;
    if raw & DIRECTION_CW_BIT != 0 {
        -mag
    } else {
        mag
    }
}

/// A signed magnitude (CCW positive, saturated to ±1023) → register value with bit 10 set
/// for CW. Zero is 0 (never 1024).
pub const fn from_signed_magnitude(value: i16) -> u16 {
    let mag = value.unsigned_abs();
    let mag = if mag > MAGNITUDE_MAX {
        MAGNITUDE_MAX
    } else {
        mag
    };
    if value < 0 && mag != 0 {
        DIRECTION_CW_BIT | mag
    } else {
        mag
    }
}

/// Rounds a fraction of full scale (−1 ..= 1) to a signed magnitude in 1/1023 steps,
/// saturated at ±1023 (NaN → 0). Symmetric: `fraction_to_signed(−x) == −fraction_to_signed(x)`.
pub fn fraction_to_signed(fraction: f32) -> i16 {
    if fraction.is_nan() {
        return 0;
    }
    let mag = round_u32(abs(fraction) * MAGNITUDE_MAX as f32);
    let mag = if mag > MAGNITUDE_MAX as u32 {
        MAGNITUDE_MAX as i16
    } else {
        mag as i16
    };
    if fraction < 0.0 {
        -mag
    } else {
        mag
    }
}

// --- speed ------------------------------------------------------------------------------

/// Present Speed → angular velocity in rad/s (CCW positive): ±(raw & 1023) × 0.111 rpm.
/// In wheel mode the servo reports torque in this register instead (\[EM\] *Present Speed*:
/// "Wheel Mode … The unit is about 0.1%"); use [`load_to_fraction`] then.
pub fn present_speed_to_rad_s(raw: u16) -> f32 {
    signed_magnitude(raw) as f32 * RAD_S_PER_SPEED_UNIT
}

/// Angular velocity in rad/s (CCW positive) → Present Speed format (bit 10 = CW), rounded,
/// magnitude saturated at 1023; NaN gives 0. For an emulator filling in Present Speed.
pub fn rad_s_to_present_speed(rad_s: f32) -> u16 {
    if rad_s.is_nan() {
        return 0;
    }
    let units = abs(rad_s) / RAD_S_PER_SPEED_UNIT;
    let mag = round_u32(units).min(MAGNITUDE_MAX as u32) as i16;
    from_signed_magnitude(if rad_s < 0.0 { -mag } else { mag })
}

/// Joint-mode Moving Speed → speed limit in rad/s (magnitude). 0 means "no speed control,
/// as fast as the voltage allows" (\[EM\] *Moving Speed*) and is returned as `None`.
pub fn moving_speed_to_rad_s(raw: u16) -> Option<f32> {
    let mag = raw & MAGNITUDE_MAX;
    if mag == 0 {
        None
    } else {
        Some(mag as f32 * RAD_S_PER_SPEED_UNIT)
    }
}

/// Speed limit in rad/s (magnitude; the sign is ignored, joint mode has no direction) →
/// joint-mode Moving Speed 1 ..= 1023. Never 0, which would switch speed control off: a
/// requested 0 or NaN gives 1, the slowest controlled speed.
pub fn rad_s_to_moving_speed(rad_s: f32) -> u16 {
    let units = round_u32(abs(rad_s) / RAD_S_PER_SPEED_UNIT);
    units.clamp(1, MAGNITUDE_MAX as u32) as u16
}

// --- load / torque ----------------------------------------------------------------------

/// Present Load → signed fraction of the maximum torque (CCW positive), ±(raw & 1023)/1023.
/// \[EM\] *Present Load*: "the unit is about 0.1% … 512 … about 50% of the maximum torque".
pub fn load_to_fraction(raw: u16) -> f32 {
    // A multiply by the reciprocal: a divide is ~480 cycles on the ATmega128, six a period.
    const PER_UNIT: f32 = 1.0 / MAGNITUDE_MAX as f32;
    signed_magnitude(raw) as f32 * PER_UNIT
}

/// Signed fraction of the maximum torque (CCW positive) → Present Load format, quantised to
/// 1/1023 and saturated at ±1; NaN gives 0. Exact inverse of [`load_to_fraction`] on the
/// grid.
pub fn fraction_to_load(fraction: f32) -> u16 {
    from_signed_magnitude(fraction_to_signed(fraction))
}

/// Max Torque / Torque Limit / Punch → fraction of the maximum torque, raw/1023 (values
/// above 1023 read as 1). \[EM\] *Max Torque*: "1,023 (0x3FF) means … 100% … 512 (0x200)
/// … 50%".
pub fn torque_to_fraction(raw: u16) -> f32 {
    let r = if raw > MAGNITUDE_MAX {
        MAGNITUDE_MAX
    } else {
        raw
    };
    r as f32 / MAGNITUDE_MAX as f32
}

/// Fraction of the maximum torque (0 ..= 1) → Max Torque / Torque Limit value, rounded and
/// saturated; negative and NaN give 0.
pub fn fraction_to_torque(fraction: f32) -> u16 {
    if fraction.is_nan() || fraction <= 0.0 {
        return 0;
    }
    round_u32(fraction * MAGNITUDE_MAX as f32).min(MAGNITUDE_MAX as u32) as u16
}

// --- wheel mode ---------------------------------------------------------------------------

/// Wheel-mode (endless turn, both angle limits 0) output command: a signed fraction of the
/// available torque, −1 ..= 1, CCW positive → Moving Speed value 0 ..= 2047.
///
/// 0 ..= 1023 turn CCW with that many 1/1023 of full output, 1024 ..= 2047 turn CW (bit 10
/// set). \[EM\] *Moving Speed*, wheel mode: "0 ~ 2,047(0x7FF) can be used, the unit is about
/// 0.1% … 0 ~ 1,023 … CCW … 1,024 ~ 2,047 … CW … the 10th bit becomes the direction bit";
/// \[UM\] §3-4-3 "Endless Turn has no speed control function. Enter a desired torque value
/// into Moving Speed".
///
/// The input is saturated to ±1 and quantised to 1/1023 (≈0.1 %), rounding to nearest.
/// Stop is always 0 (never 1024, which the servo treats the same). **NaN gives 0: stop.**
/// [`wheel_command_to_fraction`] is the exact inverse on the grid: for every integer
/// `k` in −1023 ..= 1023, `wheel_command_to_fraction(fraction_to_wheel_command(k / 1023)) ==
/// k / 1023`, and for every register value `v` except 1024,
/// `fraction_to_wheel_command(wheel_command_to_fraction(v)) == v`.
pub fn fraction_to_wheel_command(fraction: f32) -> u16 {
    from_signed_magnitude(fraction_to_signed(fraction))
}

/// Moving Speed in wheel mode → signed fraction of the available torque (CCW positive),
/// ±(raw & 1023)/1023; bits 11–15 are ignored.
pub fn wheel_command_to_fraction(raw: u16) -> f32 {
    signed_magnitude(raw) as f32 / MAGNITUDE_MAX as f32
}

// --- voltage, temperature, delay ----------------------------------------------------------

/// Present Voltage (and the voltage limits) → volts: value × 0.1 V. \[UM\] §3-4-2 "This value
/// is 10 times larger than the actual voltage"; \[EM\] *Min/Max Voltage Limit* "unit is
/// 0.1 [V]".
pub fn voltage_from_register(raw: u8) -> f32 {
    raw as f32 * 0.1
}

/// Volts → voltage register (0.1 V), rounded, saturated to 0 ..= 255; NaN and negative give 0.
pub fn voltage_to_register(volts: f32) -> u8 {
    if volts.is_nan() || volts <= 0.0 {
        return 0;
    }
    round_u32(volts * 10.0).min(255) as u8
}

/// Return Delay Time register → microseconds: 2 µs per unit. \[EM\] *Return Delay Time*
/// "its unit is 2 [μsec]"; \[UM\] §3-4-1.
pub const fn return_delay_us(raw: u8) -> u32 {
    raw as u32 * 2
}

// --- baud rate ---------------------------------------------------------------------------

/// The baud rate of a Baud Rate register value: 2 000 000 / (value + 1) bit/s, as an exact
/// rational rounded down to whole bit/s. \[UM\] §3-4-1 "Speed (BPS) = 2000000 / (Data + 1)".
pub const fn baud_rate(register: u8) -> u32 {
    2_000_000 / (register as u32 + 1)
}

/// The exact baud rate of a register value, in bit/s.
pub fn baud_rate_exact(register: u8) -> f32 {
    2_000_000.0 / (register as f32 + 1.0)
}

/// The rate error of running `register` when `target_bps` is wanted, as the manual's
/// tolerance column defines it: (target − actual) / target. \[UM\] §3-4-1 and \[EM\]
/// *Baud Rate*: 16 for 115 200 → −2.124 %; 34 for 57 600 → +0.794 %; "If the tolerance of
/// Baud Rate is less than 3 %, there is no problem with communication".
pub fn baud_error(register: u8, target_bps: u32) -> f32 {
    let target = target_bps as f32;
    (target - baud_rate_exact(register)) / target
}

/// The register value whose rate is nearest to `target_bps`, and its error (see
/// [`baud_error`]). `None` for a target of 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BaudChoice {
    /// The register value (0 ..= 254).
    pub register: u8,
    /// Its exact rate in bit/s.
    pub actual_bps: f32,
    /// (target − actual) / target.
    pub error: f32,
}

/// Picks the Baud Rate register value nearest to `target_bps` (0 ..= 254, i.e. 2 Mbit/s down
/// to 7 843 bit/s; the \[UM\] §4 range). `None` if `target_bps` is 0.
pub fn baud_register_for(target_bps: u32) -> Option<BaudChoice> {
    if target_bps == 0 {
        return None;
    }
    // rate(v) = 2e6/(v+1) decreases with v; the best v is next to 2e6/target − 1.
    let guess = (2_000_000 / target_bps).saturating_sub(1).min(254);
    let mut best: Option<BaudChoice> = None;
    let lo = guess.saturating_sub(1);
    let hi = (guess + 1).min(254);
    let mut v = lo;
    while v <= hi {
        let register = v as u8;
        let error = baud_error(register, target_bps);
        let better = match best {
            None => true,
            Some(b) => abs(error) < abs(b.error),
        };
        if better {
            best = Some(BaudChoice {
                register,
                actual_bps: baud_rate_exact(register),
                error,
            });
        }
        v += 1;
    }
    best
}
