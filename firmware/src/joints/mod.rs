//! The six RX-64 servos and the three joints they drive: the calibration table, register ↔
//! joint conversions, joint sensing (two legs → one joint, rate estimation) and actuation
//! (joint torque → two voltage-compensated wheel commands). docs/firmware.md §Joints and
//! §Sensing give the reasoning.
//!
//! The paper's two legs move as one (Section II-A: "the two legs are aligned to have
//! identical pose in the sagittal plane to act as a single leg"); each shape variable
//! θ2, θ3, θ4 is driven by one servo per leg.

mod actuation;
mod sensing;

pub use actuation::{wheel_commands, Actuation, ServoSupply, StallTorque};
pub use sensing::{
    refine_rate, to_period_start, JointSample, RateSource, Sensing, SensingConfig, SensingResult,
    SensingWarnings, NOMINAL_REQUEST_US, REGISTER_AGE_US,
};

use brail_protocol::units;

/// Number of servos: two per joint.
pub const SERVO_COUNT: usize = 6;
/// Number of actuated joints (θ2, θ3, θ4).
pub const JOINT_COUNT: usize = 3;

/// An actuated joint: the shape variables θ_b = (θ2, θ3, θ4) of Section II-A.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Joint {
    /// θ2, foot–shank.
    Ankle = 0,
    /// θ3, shank–thigh.
    Knee = 1,
    /// θ4, thigh–torso.
    Hip = 2,
}

impl Joint {
    /// Index into θ_b (0 = θ2).
    pub const fn index(self) -> usize {
        self as usize
    }
}

/// Which leg a servo sits in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Leg {
    Right,
    Left,
}

/// One servo's place on the robot and how its registers map to the joint.
///
/// θ_joint = angle_at_center + sign · (position − center_ticks) · 300°/1023; the servo's
/// speed, load and wheel command are CCW-positive in the servo's own frame
/// (`brail_protocol::units`) and map to the joint by the same sign.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ServoCalibration {
    /// Dynamixel ID (register 3).
    pub id: u8,
    pub joint: Joint,
    pub leg: Leg,
    /// +1 if servo CCW is joint CCW (positive θ), −1 for the mirrored servo.
    pub sign: i8,
    /// The Present Position reading at which the joint is at `angle_at_center`
    /// (nominally 512, the servo's 150° centre; trimmed per servo at assembly).
    pub center_ticks: u16,
    /// The joint angle at `center_ticks`, rad.
    pub angle_at_center: f32,
}

impl ServoCalibration {
    fn sign_f32(&self) -> f32 {
        if self.sign < 0 {
            -1.0
        } else {
            1.0
        }
    }

    /// Present Position (36) → joint angle, rad.
    pub fn joint_angle(&self, present_position: u16) -> f32 {
        self.angle_at_center
            + self.signed_ticks(present_position) as f32 * units::RAD_PER_POSITION_TICK
    }

    /// sign · (Present Position − centre), ticks (both clamped to 0–1023): the joint angle's
    /// offset from `angle_at_center` in whole ticks, exact, so that sensing sums a joint's
    /// servos in integers and converts once (a sign flip and the tick scale commute exactly
    /// with the conversion).
    pub fn signed_ticks(&self, present_position: u16) -> i16 {
        let clamp = |t: u16| t.min(units::POSITION_MAX) as i16;
        self.apply_sign(clamp(present_position) - clamp(self.center_ticks))
    }

    /// A signed-magnitude register (Present Speed, Present Load) in the joint's direction,
    /// register units.
    pub fn signed_units(&self, raw: u16) -> i16 {
        self.apply_sign(units::signed_magnitude(raw))
    }

    /// A signed register value from the servo's frame to the joint's, or back (the sign flip
    /// is its own inverse).
    pub fn apply_sign(&self, servo: i16) -> i16 {
        if self.sign < 0 {
            -servo
        } else {
            servo
        }
    }

    /// Joint angle → the Present Position a servo mounted exactly like this reads (nearest
    /// tick, saturated to 0–1023). For emulators and tests.
    pub fn position_register(&self, joint_angle: f32) -> u16 {
        let servo = self.sign_f32() * (joint_angle - self.angle_at_center)
            + units::position_to_rad(self.center_ticks);
        units::rad_to_position(servo)
    }

    /// Present Speed (38) → joint rate, rad/s (0.111 rpm per unit).
    pub fn joint_rate(&self, present_speed: u16) -> f32 {
        self.signed_units(present_speed) as f32 * units::RAD_S_PER_SPEED_UNIT
    }

    /// A servo-frame quantity (speed, torque, load, command) → joint frame, or back.
    pub fn to_joint(&self, servo_value: f32) -> f32 {
        self.sign_f32() * servo_value
    }
}

/// The middle of Section IV's physically reasonable range of each joint, rad: the joint angle
/// at the servo's centre, so the 300° (±2.618 rad) servo range covers the joint's whole range
/// and more (the widest, the knee's, spans 2.24 rad).
pub const JOINT_CENTER_RAD: [f32; JOINT_COUNT] = [
    (1.8408 + 3.1227) / 2.0,
    (-2.7585 + -0.5219) / 2.0,
    (0.2066 + 1.2519) / 2.0,
];

/// The calibration table (docs/firmware.md §Joints). IDs 1/2 ankle right/left, 3/4 knee,
/// 5/6 hip; the right-leg servos face outward to the robot's right with CCW = positive θ,
/// the left-leg servos are their mirror images (sign −1). Centre trims are 512 (nominal)
/// until measured on the robot.
pub const CALIBRATION: [ServoCalibration; SERVO_COUNT] = [
    cal(1, Joint::Ankle, Leg::Right, 1),
    cal(2, Joint::Ankle, Leg::Left, -1),
    cal(3, Joint::Knee, Leg::Right, 1),
    cal(4, Joint::Knee, Leg::Left, -1),
    cal(5, Joint::Hip, Leg::Right, 1),
    cal(6, Joint::Hip, Leg::Left, -1),
];

const fn cal(id: u8, joint: Joint, leg: Leg, sign: i8) -> ServoCalibration {
    ServoCalibration {
        id,
        joint,
        leg,
        sign,
        center_ticks: units::POSITION_CENTER,
        angle_at_center: JOINT_CENTER_RAD[joint as usize],
    }
}

/// The IDs of a calibration table, in table order (the SYNC_WRITE order).
pub fn servo_ids(table: &[ServoCalibration; SERVO_COUNT]) -> [u8; SERVO_COUNT] {
    core::array::from_fn(|i| table[i].id)
}

#[cfg(test)]
mod tests;
