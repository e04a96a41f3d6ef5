//! How each servo sits on its joint: which joint, which side, which way round, and where
//! its zero is. The table is derived from the firmware's calibration table
//! (`firmware/src/joints`, the one source; docs/bus.md *Mounting*).
//!
//! A servo's own angle φ is measured from its centre (Present Position 512, 150°),
//! counter-clockwise positive seen from its horn ([EM] *Goal Position*), 300°/1023 per
//! tick. On joint j (θ2 ankle, θ3 knee, θ4 hip of the plant) it reads
//!
//! ```text
//! ticks = zero_tick + sign · θj / (300°/1023)        θj = sign · (ticks − zero_tick) · 300°/1023
//! φ = (ticks − 512) · 300°/1023,   φ̇ = sign · θ̇j,   τj = Σ sign · τ_servo
//! ```
//!
//! The right leg's servos (odd IDs) turn with the joint (sign +1); the left leg is the
//! mirror image, so its servos turn the other way (sign −1). Tick 512 is the middle of each
//! joint's physically reasonable range (Section IV), as the firmware's calibration says.

use brail_firmware::joints::{Joint as FwJoint, Leg, CALIBRATION};
use std::f64::consts::PI;
use std::sync::LazyLock;

/// Radians per position tick: 300° / 1023 ([EM] *Goal Position*).
pub const RAD_PER_TICK: f64 = 300.0 * PI / 180.0 / 1023.0;

/// The joint a servo drives, as the index of its shape angle: θ2, θ3, θ4 of the plant and
/// u = (τ2, τ3, τ4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Joint {
    /// θ2, τ2.
    Ankle = 0,
    /// θ3, τ3.
    Knee = 1,
    /// θ4, τ4.
    Hip = 2,
}

/// Which leg.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Side {
    Right,
    Left,
}

/// One servo's mounting.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mounting {
    pub id: u8,
    pub joint: Joint,
    pub side: Side,
    /// +1: servo CCW = joint positive; −1: mirrored.
    pub sign: i8,
    /// Present Position at θj = 0 (may lie outside 0–1023; only the jump range must not).
    pub zero_tick: f64,
}

/// Where each servo's centre really sits relative to the calibration table, in ticks
/// (calibration order): a sub-tick assembly error, different on the two legs so that they
/// quantise the same joint angle differently, as two real servos do. Shared by the
/// in-memory servos of the SIL loop (`sil::servos`) and the emulated ones.
pub const MOUNT_ERROR_TICKS: [f64; 6] = [0.3, -0.2, -0.35, 0.25, 0.15, -0.4];

/// When each servo's 1 ms control tick (`servo::CONTROL_TICK_S`) falls, s after a multiple of
/// 1 ms of the master's clock (calibration order). Six servos with their own crystals have an
/// arbitrary phase against the controller's period, drifting only slowly (100 ppm is 1 ms in
/// 10 s); the values are arbitrary, spread over the tick, and fixed so that runs repeat.
/// With one phase for all, the ankle and knee registers were always sampled exactly at the
/// period's start and the hips' 1 ms later. Shared by the emulated servos and the in-memory
/// SIL servos (`sil::servos`).
pub const TICK_PHASE_S: [f64; 6] = [0.17e-3, 0.83e-3, 0.41e-3, 0.62e-3, 0.29e-3, 0.95e-3];

/// The six servos: IDs 1/2 ankle right/left, 3/4 knee, 5/6 hip — derived from the
/// firmware's calibration table (`brail_firmware::joints::CALIBRATION`), so the emulated
/// servos and the firmware agree by construction: a servo reads tick `center_ticks` when
/// its joint is at `angle_at_center`.
pub static MOUNTING: LazyLock<[Mounting; 6]> = LazyLock::new(|| {
    CALIBRATION.map(|c| {
        let sign = if c.sign < 0 { -1 } else { 1 };
        let (joint, side) = (
            match c.joint {
                FwJoint::Ankle => Joint::Ankle,
                FwJoint::Knee => Joint::Knee,
                FwJoint::Hip => Joint::Hip,
            },
            match c.leg {
                Leg::Right => Side::Right,
                Leg::Left => Side::Left,
            },
        );
        let k = CALIBRATION.iter().position(|x| x.id == c.id).unwrap_or(0);
        let zero_tick = c.center_ticks as f64
            - sign as f64 * c.angle_at_center as f64 / RAD_PER_TICK
            + MOUNT_ERROR_TICKS[k];
        Mounting {
            id: c.id,
            joint,
            side,
            sign,
            zero_tick,
        }
    })
});

impl Mounting {
    fn s(&self) -> f64 {
        self.sign as f64
    }

    /// The servo's angle φ from its centre (rad, CCW positive) at joint angle `theta`.
    pub fn servo_angle(&self, theta: f64) -> f64 {
        (self.zero_tick - 512.0) * RAD_PER_TICK + self.s() * theta
    }

    /// The servo's rate at joint rate `theta_dot`.
    pub fn servo_rate(&self, theta_dot: f64) -> f64 {
        self.s() * theta_dot
    }

    /// The torque this servo puts on its joint when it outputs `servo_torque` (CCW +).
    pub fn joint_torque(&self, servo_torque: f64) -> f64 {
        self.s() * servo_torque
    }

    /// The servo torque that puts `joint_torque` on the joint.
    pub fn servo_torque(&self, joint_torque: f64) -> f64 {
        self.s() * joint_torque
    }

    /// The (unquantised, unclamped) tick at joint angle `theta`.
    pub fn ticks(&self, theta: f64) -> f64 {
        self.zero_tick + self.s() * theta / RAD_PER_TICK
    }

    /// The joint angle a Present Position of `ticks` stands for.
    pub fn joint_angle(&self, ticks: u16) -> f64 {
        self.s() * (ticks as f64 - self.zero_tick) * RAD_PER_TICK
    }

    /// The joint rate a servo rate stands for.
    pub fn joint_rate(&self, servo_rate: f64) -> f64 {
        self.s() * servo_rate
    }
}

/// The mounting of the servo with this ID.
pub fn mounting_of(id: u8) -> Option<&'static Mounting> {
    MOUNTING.iter().find(|m| m.id == id)
}
