//! Joint torque → the two servos' wheel-mode commands, compensated for the supply voltage.
//!
//! In wheel mode (both angle limits 0) Moving Speed (32) is "the ratio of output torque …
//! 1023 means that 100 % of torque should be generated in the current voltage state"
//! (\[UM\] §3-4-3); Max Torque / Torque Limit likewise are "the ratio of Torque that can be
//! output under the currently applied voltage" (\[UM\] §3-4-1, §3-4-2). So the torque a
//! command gives scales with the supply, and the command for a wanted torque must be divided
//! by the stall torque at the *measured* voltage (Present Voltage, 42).

use super::{ServoCalibration, JOINT_COUNT, SERVO_COUNT};
use brail_protocol::units;

/// Stall torque of one RX-64 as a function of its supply voltage.
///
/// Proportional to the voltage: a DC motor's stall torque is K_t·V/R. The figures behind
/// it: the paper's 6.4 N·m per actuator (Section II-A1, 12.8 N·m per joint from two), which
/// the RX-64 user's manual v1.10 gives at 18 V with 5.3 N·m at 15 V (53/64 kgf·cm, ratio
/// 0.83 = 15/18), and the manual's no-load speed, "in proportion to the size of supplied
/// voltage" (\[UM\] §3-4-2: 63.7 rpm at 18 V, 53.2 rpm at 15 V). The current e-manual
/// (\[EM\] *Specifications*) states 5.3 N·m at 18.5 V, 2.6 A instead; docs/firmware.md
/// §Actuation discusses the difference. The slope is a parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct StallTorque {
    /// N·m per volt (default 6.4 N·m / 18 V).
    pub per_volt: f32,
}

impl StallTorque {
    /// 6.4 N·m at 18 V (the paper's actuator figure).
    pub const PAPER: StallTorque = StallTorque {
        per_volt: 6.4 / 18.0,
    };

    /// Stall torque at `volts`, N·m (0 for a non-positive or NaN voltage).
    pub fn at(&self, volts: f32) -> f32 {
        let t = self.per_volt * volts;
        if t > 0.0 {
            t
        } else {
            0.0
        }
    }
}

/// One servo's supply as the period's torque terms use it, made when its voltage reading
/// changes rather than each period: the stall torque (sensing's load torque, the joint
/// limits) and its inverse for the wheel commands (a multiply there instead of a divide,
/// ~480 cycles on the ATmega128).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ServoSupply {
    /// Present Voltage (last reported, else the nominal), V.
    pub volts: f32,
    /// Stall torque at `volts`, N·m ([`StallTorque::at`]).
    pub stall: f32,
    /// Moving Speed fraction per N·m of joint torque, 0.5 / stall (each servo gives half its
    /// joint's torque); NaN without a stall torque, which encodes as stop.
    pub fraction_per_nm: f32,
}

impl ServoSupply {
    pub fn new(stall: &StallTorque, volts: f32) -> Self {
        let torque = stall.at(volts);
        ServoSupply {
            volts,
            stall: torque,
            fraction_per_nm: if torque > 0.0 { 0.5 / torque } else { f32::NAN },
        }
    }
}

/// Actuation settings.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Actuation {
    pub stall: StallTorque,
    /// Joint torque limit, N·m (Section II-A1: 12.8 = 2 × 6.4). The law's torques are
    /// clipped to ±this before the split; a low supply lowers it further (the command
    /// saturates at 1023).
    pub joint_torque_limit: f32,
    /// Supply voltage assumed until a servo reports one, V.
    pub nominal_voltage: f32,
}

impl Default for Actuation {
    fn default() -> Self {
        Actuation {
            stall: StallTorque::PAPER,
            joint_torque_limit: 12.8,
            nominal_voltage: 18.0,
        }
    }
}

impl Actuation {
    /// The largest joint torque the two servos can give at their voltages, N·m:
    /// min(limit, 2 × stall at the lower of the two).
    pub fn available_joint_torque(&self, volts: [f32; 2]) -> f32 {
        let low = if volts[0] < volts[1] {
            volts[0]
        } else {
            volts[1]
        };
        self.joint_limit(2, self.stall.at(low))
    }

    /// The largest torque of a joint driven by `servos` servos whose weakest has the stall
    /// torque `lowest_stall` (N·m): min(limit, servos × lowest_stall).
    pub fn joint_limit(&self, servos: u8, lowest_stall: f32) -> f32 {
        let avail = servos as f32 * lowest_stall;
        if avail < self.joint_torque_limit {
            avail
        } else {
            self.joint_torque_limit
        }
    }

    /// Clips a joint torque to ±limit (NaN gives 0).
    pub fn saturate(&self, torque: f32, limit: f32) -> f32 {
        if torque.is_nan() {
            0.0
        } else if torque > limit {
            limit
        } else if torque < -limit {
            -limit
        } else {
            torque
        }
    }
}

/// Moving Speed values for joint torques `tau` (N·m, already saturated): half of each joint's
/// torque per servo (Section VI-B: "the actuator inputs are half of the joint torques"),
/// turned into the servo's frame by its sign and scaled by the inverse stall torque at that
/// servo's voltage ([`ServoSupply::fraction_per_nm`]), then encoded by
/// `units::fraction_to_wheel_command` (1/1023 steps, saturated at ±1023, NaN → 0). No stall
/// torque (a voltage of 0: unknown and no nominal) gives stop.
pub fn wheel_commands(
    table: &[ServoCalibration; SERVO_COUNT],
    tau: &[f32; JOINT_COUNT],
    supply: &[ServoSupply; SERVO_COUNT],
) -> [u16; SERVO_COUNT] {
    // The command in the joint's frame, per joint and supply: a joint's two servos usually
    // report the same voltage and share the product and the rounding to 1/1023; the rounding
    // is symmetric, so the sign flip into a servo's frame on the integer is bit for bit the
    // per-servo rounding.
    let mut joint_command: [Option<(u32, i16)>; JOINT_COUNT] = [None; JOINT_COUNT];
    core::array::from_fn(|i| {
        let cal = &table[i];
        let j = cal.joint.index();
        let per_nm = supply[i].fraction_per_nm;
        let command = match joint_command[j] {
            Some((k, c)) if k == per_nm.to_bits() => c,
            _ => {
                let c = units::fraction_to_signed(tau[j] * per_nm);
                joint_command[j] = Some((per_nm.to_bits(), c));
                c
            }
        };
        units::from_signed_magnitude(cal.apply_sign(command))
    })
}
