//! Emulated Robotis RX-64 servos: the control table with the protocol crate's rules, the
//! instruction set as the RX-64 answers it, and the actuator model.
//!
//! A [`Servo`] takes bytes with their arrival time ([`Servo::receive`]) and returns the
//! status packet it sends, with the delay before its first byte and the bit time it is
//! sent at. It knows nothing of wires: `crate::link` times the bytes, `brail serve` feeds
//! a pseudo-terminal or serial port. Behaviour and deviations: docs/bus.md *Emulator*.

pub mod actuator;
mod exec;
pub mod mounting;
#[cfg(test)]
mod tests;

pub use actuator::{Actuator, ActuatorParams, Rating};
pub use mounting::{mounting_of, Joint, Mounting, Side, MOUNTING};

use brail_protocol::control_table::{self as ct, LockRule, TABLE_LEN};
use brail_protocol::decoder::{Mode, Rx64Decoder};
use brail_protocol::{units, StatusError};

/// Timing of the servo's firmware.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ServoTiming {
    /// From the end of an instruction's last stop bit to the start of the reply, before the
    /// Return Delay Time: 18 µs for PING, 22 µs for READ, 24 + 6·N µs for a WRITE of N
    /// bytes — measured on the AX-12 (same Protocol 1.0 firmware family, ATmega8) with
    /// Return Delay Time 0 by the USB2AX author (xevelabs.com, *Dynamixel protocol notes*).
    pub ping_ns: u64,
    pub read_ns: u64,
    pub write_base_ns: u64,
    pub write_per_byte_ns: u64,
    /// While writing its EEPROM the servo does not listen: ≈ 6 ms per byte (same source).
    pub eeprom_ns_per_byte: u64,
    /// The motor-control interrupt: every `period` for `duration` the servo processes
    /// nothing (AX-12: 130 µs every 1 ms, same source); `None` leaves it out.
    pub motor_interrupt: Option<(u64, u64)>,
}

impl Default for ServoTiming {
    fn default() -> Self {
        ServoTiming {
            ping_ns: 18_000,
            read_ns: 22_000,
            write_base_ns: 24_000,
            write_per_byte_ns: 6_000,
            eeprom_ns_per_byte: 6_000_000,
            motor_interrupt: None,
        }
    }
}

/// A status packet to send.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Reply {
    /// The whole packet.
    pub bytes: Vec<u8>,
    /// From the arrival of the instruction's last byte to the start of the first reply
    /// byte: processing time + Return Delay Time (2 µs per unit).
    pub delay_ns: u64,
    /// Bit time it is sent at (the servo's baud when the instruction arrived).
    pub bit_ns: u64,
}

/// Conditions the servo reports in every status packet while they hold ([UM] §3-3).
const CONDITION_BITS: u8 = StatusError::INPUT_VOLTAGE.bits()
    | StatusError::OVERHEATING.bits()
    | StatusError::OVERLOAD.bits();

/// One emulated RX-64.
#[derive(Clone)]
pub struct Servo {
    table: [u8; TABLE_LEN],
    registered: Option<(u8, Vec<u8>)>,
    decoder: Rx64Decoder,
    pub actuator: Actuator,
    pub timing: ServoTiming,
    /// Which Lock rule ([EM] by default).
    pub lock_rule: LockRule,
    /// Seconds since power-on (for the alarm LED blink).
    now_s: f64,
    busy_until_ns: u64,
    led_alarm_until_s: f64,
    /// Condition bits (voltage, overheating, overload) as last evaluated.
    conditions: u8,
    /// Seconds since the measured registers were last refreshed.
    since_tick_s: f64,
    /// The wheel-mode duty, valid until the next write to the table.
    duty_cache: Option<(f64, f64, f64)>,
}

/// The servo's motor-control tick: the measured registers and the alarm conditions are
/// updated every 1 ms (the AX-12's control interrupt runs every 1 ms, xevelabs.com notes),
/// so a READ returns values up to 1 ms old.
pub const CONTROL_TICK_S: f64 = 1e-3;

/// Firmware Version reported at address 2 (any value; none is documented for the RX-64).
pub const FIRMWARE_VERSION: u8 = 0x1B;

impl Servo {
    /// A servo straight from the factory: ID 1, 57 142.9 bit/s (Baud Rate 34), Return Delay
    /// Time 250, Status Return Level 2, joint mode ([`ct::factory_image`]).
    pub fn factory(params: ActuatorParams) -> Self {
        let mut s = Servo {
            table: [0; TABLE_LEN],
            registered: None,
            decoder: Rx64Decoder::new(Mode::Instruction),
            actuator: Actuator::new(params),
            timing: ServoTiming::default(),
            lock_rule: LockRule::Eeprom,
            now_s: 0.0,
            busy_until_ns: 0,
            led_alarm_until_s: 0.0,
            conditions: 0,
            since_tick_s: CONTROL_TICK_S,
            duty_cache: None,
        };
        s.load_factory_image();
        s
    }

    /// A servo after the one-time commissioning (docs/bus.md): `id` and `baud_register`
    /// set, everything else as from the factory.
    pub fn commissioned(id: u8, baud_register: u8, params: ActuatorParams) -> Self {
        let mut s = Self::factory(params);
        s.table[ct::ID as usize] = id;
        s.table[ct::BAUD_RATE as usize] = baud_register;
        s
    }

    fn load_factory_image(&mut self) {
        self.table = ct::factory_image();
        self.table[ct::FIRMWARE_VERSION as usize] = FIRMWARE_VERSION;
        // Potentiometer calibration: plausible constants (read-only, not documented).
        self.table[ct::DOWN_CALIBRATION as usize..ct::DOWN_CALIBRATION as usize + 2]
            .copy_from_slice(&40u16.to_le_bytes());
        self.table[ct::UP_CALIBRATION as usize..ct::UP_CALIBRATION as usize + 2]
            .copy_from_slice(&980u16.to_le_bytes());
        self.registered = None;
        let goal = self.present_position();
        self.set_u16(ct::GOAL_POSITION, goal);
        self.set_u16(ct::MOVING_SPEED, 0);
        self.refresh_live();
    }

    /// Its ID (address 3).
    pub fn id(&self) -> u8 {
        self.table[ct::ID as usize]
    }

    /// Its Baud Rate register.
    pub fn baud_register(&self) -> u8 {
        self.table[ct::BAUD_RATE as usize]
    }

    /// One bit at its baud, ns: (register + 1) × 500 ns exactly (2 000 000 / (v + 1) bit/s).
    pub fn bit_ns(&self) -> u64 {
        (self.baud_register() as u64 + 1) * 500
    }

    /// The whole control table 0–49 (live values refreshed).
    pub fn table(&self) -> &[u8; TABLE_LEN] {
        &self.table
    }

    /// One byte of the table.
    pub fn byte(&self, address: u8) -> u8 {
        self.table.get(address as usize).copied().unwrap_or(0)
    }

    /// A 2-byte register.
    pub fn u16_at(&self, address: u8) -> u16 {
        u16::from_le_bytes([self.byte(address), self.byte(address.wrapping_add(1))])
    }

    fn set_u16(&mut self, address: u8, v: u16) {
        if address < ct::PRESENT_POSITION {
            self.duty_cache = None;
        }
        let a = address as usize;
        if let Some(slot) = self.table.get_mut(a..a + 2) {
            slot.copy_from_slice(&v.to_le_bytes());
        }
    }

    /// True in wheel mode (both angle limits 0, [UM] §3-4-3).
    pub fn wheel_mode(&self) -> bool {
        ct::is_wheel_mode(
            self.u16_at(ct::CW_ANGLE_LIMIT),
            self.u16_at(ct::CCW_ANGLE_LIMIT),
        )
    }

    /// True while the alarm LED blinks (an error in the Alarm LED mask within the last 2 s,
    /// [UM] §3-4-1 *Alarm LED*).
    pub fn alarm_led(&self) -> bool {
        self.now_s < self.led_alarm_until_s
    }

    /// The condition bits now (input voltage, overheating, overload).
    pub fn conditions(&self) -> StatusError {
        StatusError::from_bits(self.conditions)
    }

    /// Present Position as the servo would report it now.
    pub fn present_position(&self) -> u16 {
        let t = units::POSITION_CENTER as f64 + self.actuator.angle / mounting::RAD_PER_TICK;
        if t.is_nan() {
            return units::POSITION_CENTER;
        }
        t.round().clamp(0.0, units::POSITION_MAX as f64) as u16
    }

    /// Updates the measured registers (36–43, 46) from the actuator.
    fn refresh_live(&mut self) {
        let a = self.actuator;
        self.set_u16(ct::PRESENT_POSITION, self.present_position());
        self.set_u16(
            ct::PRESENT_SPEED,
            units::rad_s_to_present_speed(a.rate as f32),
        );
        self.set_u16(
            ct::PRESENT_LOAD,
            units::fraction_to_load(a.load_fraction() as f32),
        );
        self.table[ct::PRESENT_VOLTAGE as usize] =
            units::voltage_to_register(a.params.supply_v as f32);
        self.table[ct::PRESENT_TEMPERATURE as usize] =
            a.temperature.round().clamp(0.0, 255.0) as u8;
        self.table[ct::REGISTERED as usize] = self.registered.is_some() as u8;
        let moving = if self.wheel_mode() {
            a.rate.abs() > 0.05
        } else {
            let err = self.u16_at(ct::GOAL_POSITION) as i32 - self.present_position() as i32;
            err.unsigned_abs() > self.byte(ct::CW_COMPLIANCE_MARGIN).max(1) as u32
                || a.rate.abs() > 0.05
        };
        self.table[ct::MOVING as usize] = moving as u8;
    }

    /// The duty the servo's firmware commands now: a signed fraction of full output, and
    /// the requested fraction before the Torque Limit clipped it.
    pub fn duty(&self) -> (f64, f64, f64) {
        if let Some(d) = self.duty_cache {
            return d;
        }
        let limit = units::torque_to_fraction(self.u16_at(ct::TORQUE_LIMIT)) as f64;
        if self.byte(ct::TORQUE_ENABLE) == 0 {
            return (0.0, limit, 0.0);
        }
        let requested = if self.wheel_mode() {
            units::wheel_command_to_fraction(self.u16_at(ct::MOVING_SPEED)) as f64
        } else {
            self.compliance_duty()
        };
        (requested.clamp(-limit, limit), limit, requested)
    }

    /// Joint mode: no output within the compliance margin, then from Punch rising over the
    /// compliance slope (in ticks) to full output ([EM] *Compliance Margin / Slope*,
    /// *Punch*); the goal is clamped to the angle limits; a non-zero Moving Speed caps the
    /// speed (output cut when faster in the goal's direction).
    fn compliance_duty(&self) -> f64 {
        let cw = self.u16_at(ct::CW_ANGLE_LIMIT);
        let ccw = self.u16_at(ct::CCW_ANGLE_LIMIT).max(cw);
        let goal = self.u16_at(ct::GOAL_POSITION).clamp(cw, ccw) as f64;
        let pos = units::POSITION_CENTER as f64 + self.actuator.angle / mounting::RAD_PER_TICK;
        let err = goal - pos;
        let (margin, slope) = if err >= 0.0 {
            (
                self.byte(ct::CCW_COMPLIANCE_MARGIN),
                self.byte(ct::CCW_COMPLIANCE_SLOPE),
            )
        } else {
            (
                self.byte(ct::CW_COMPLIANCE_MARGIN),
                self.byte(ct::CW_COMPLIANCE_SLOPE),
            )
        };
        let beyond = err.abs() - margin as f64;
        if beyond <= 0.0 {
            return 0.0;
        }
        let punch = units::torque_to_fraction(self.u16_at(ct::PUNCH)) as f64;
        let mag = (punch + beyond / slope.max(1) as f64).min(1.0);
        let dir = err.signum();
        if let Some(w) = units::moving_speed_to_rad_s(self.u16_at(ct::MOVING_SPEED)) {
            if self.actuator.rate * dir > w as f64 {
                return 0.0;
            }
        }
        dir * mag
    }

    /// Advances the actuator `dt` seconds with the servo at `angle` / `rate` (its own frame,
    /// from the mounting); returns the torque it applies (N·m, CCW +). Conditions, alarm
    /// shutdown (Torque Limit ← 0, [EM] *Torque Limit* note) and the measured registers
    /// follow at every [`CONTROL_TICK_S`].
    pub fn update(&mut self, angle: f64, rate: f64, dt: f64) -> f64 {
        self.actuator.angle = angle;
        self.actuator.rate = rate;
        self.now_s += dt;
        let (duty, limit, requested) = self.duty();
        if self.wheel_mode() || self.byte(ct::TORQUE_ENABLE) == 0 {
            self.duty_cache = Some((duty, limit, requested));
        }
        let torque = self.actuator.step(duty, limit, requested, dt);
        self.since_tick_s += dt;
        if self.since_tick_s >= CONTROL_TICK_S - 1e-12 {
            self.actuator.heat(self.since_tick_s);
            self.since_tick_s = 0.0;
            self.evaluate_conditions();
            self.refresh_live();
        }
        torque
    }

    /// Places the servo's 1 ms control tick `phase_s` (0 ≤ phase < 1 ms) after the next
    /// multiple of 1 ms of its own time (`mounting::TICK_PHASE_S`); by default the first
    /// update refreshes the registers.
    pub fn set_tick_phase(&mut self, phase_s: f64) {
        let phase = phase_s.rem_euclid(CONTROL_TICK_S);
        self.since_tick_s = if phase > 0.0 {
            CONTROL_TICK_S - phase
        } else {
            CONTROL_TICK_S
        };
    }

    /// Sets the sensed angle and rate without advancing time (a frozen plant).
    pub fn sense(&mut self, angle: f64, rate: f64) {
        self.actuator.angle = angle;
        self.actuator.rate = rate;
        self.refresh_live();
    }

    fn evaluate_conditions(&mut self) {
        let v = units::voltage_to_register(self.actuator.params.supply_v as f32);
        let mut c = 0u8;
        if v < self.byte(ct::LOWEST_LIMIT_VOLTAGE) || v > self.byte(ct::HIGHEST_LIMIT_VOLTAGE) {
            c |= StatusError::INPUT_VOLTAGE.bits();
        }
        if self.actuator.temperature > self.byte(ct::HIGHEST_LIMIT_TEMPERATURE) as f64 {
            c |= StatusError::OVERHEATING.bits();
        }
        if self.actuator.stalled_at_limit_s > 1.0 {
            c |= StatusError::OVERLOAD.bits();
        }
        self.conditions = c;
        self.raise_alarm(c);
    }

    /// Applies the alarm masks to error bits that occurred.
    fn raise_alarm(&mut self, bits: u8) {
        if bits & self.byte(ct::ALARM_LED) != 0 {
            self.led_alarm_until_s = self.now_s + 2.0;
        }
        if bits & self.byte(ct::ALARM_SHUTDOWN) != 0 {
            self.set_u16(ct::TORQUE_LIMIT, 0);
        }
    }

    /// Takes one byte that arrived at `now_ns` (the end of its stop bit). Returns the status
    /// packet the servo sends, if any. Bytes arriving while the servo writes its EEPROM are
    /// lost.
    pub fn receive(&mut self, byte: u8, now_ns: u64) -> Option<Reply> {
        if now_ns < self.busy_until_ns {
            return None;
        }
        let now_us = (now_ns / 1000) as u32;
        let first = self
            .decoder
            .push(byte, now_us)
            .map(exec::Received::from_output);
        let mut reply = first.and_then(|r| self.handle(r, now_ns));
        while let Some(out) = self.decoder.poll().map(exec::Received::from_output) {
            if let Some(r) = self.handle(out, now_ns) {
                reply = Some(r);
            }
        }
        reply
    }

    /// Sets a byte of the table directly, bypassing the write rules: a hook for tests and
    /// fault scenarios (a foreign model number, a servo locked or misconfigured before
    /// start-up). Out-of-range addresses are ignored.
    pub fn poke(&mut self, address: u8, value: u8) {
        self.duty_cache = None;
        if let Some(b) = self.table.get_mut(address as usize) {
            *b = value;
        }
    }

    /// True while the servo writes its EEPROM and does not listen.
    pub fn is_busy(&self, now_ns: u64) -> bool {
        now_ns < self.busy_until_ns
    }

    /// Resets the byte decoder (as a power cycle does; the table is kept).
    pub fn reset_decoder(&mut self) {
        self.decoder.reset();
    }
}
