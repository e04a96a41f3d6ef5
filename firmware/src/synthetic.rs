//! The synthetic servo readings that stand in for the bus in the ATmega128's cycle
//! measurement (`boards/atmega128 --features synthetic`, `./scripts/cycles`): a whole jump's
//! worth of periods without servos or a plant, the same on the chip and on the host, so that
//! what the chip computes can be compared with the host build byte for byte
//! (hil-tests/tests/avr_synthetic.rs): each period's telemetry record and, since the record's
//! fixed-point fields hide differences in the last bits, [`exact`].
//!
//! Period `k` (from 1, every 10 ms): StandUp at k = 2, Jump at [`JUMP_PERIOD`]. The joints
//! follow [`joints_at`] as each servo reports them (the left-leg servos mirrored: position,
//! speed and load directions flip), with a one-tick dither and small load readings, so that
//! StandUp reaches Ready and the jump runs through the takeoff, the liftoff, the flight and
//! the touchdown instead of faulting on leg disagreement.

use crate::gait::Gait;
use crate::io::{Command, PeriodInput, ServoFeedback, ServoReadings};
use crate::telemetry::TelemetryRecord;
use crate::Firmware;
use brail_protocol::units;

/// The period of the Jump command.
pub const JUMP_PERIOD: u16 = 300;

/// Bytes of [`exact`].
pub const EXACT_LEN: usize = 48;

/// The record's state and torque fields as their f32 bits (little-endian), before the
/// fixed-point encoding: θ_b, θ̇_b, θ1, θ̇1, σ, the requested torques.
pub fn exact(r: &TelemetryRecord) -> [u8; EXACT_LEN] {
    let values = [
        r.theta_b[0],
        r.theta_b[1],
        r.theta_b[2],
        r.rate[0],
        r.rate[1],
        r.rate[2],
        r.theta1,
        r.theta1_dot,
        r.momentum,
        r.torque_requested[0],
        r.torque_requested[1],
        r.torque_requested[2],
    ];
    let mut out = [0u8; EXACT_LEN];
    for (chunk, v) in out.chunks_exact_mut(4).zip(values) {
        chunk.copy_from_slice(&v.to_bits().to_le_bytes());
    }
    out
}

/// The period's readings, at `k × 10 ms`.
pub fn input(fw: &Firmware, k: u16) -> PeriodInput {
    let (theta, rate) = joints_at(fw.gait(), k);
    let feedback = core::array::from_fn(|i| {
        let cal = &fw.config.calibration[i];
        let j = cal.joint.index();
        let direction = |cw: bool| if cw { 1024 } else { 0 };
        Some(ServoFeedback {
            present_position: cal.position_register(theta[j]) + (k & 1),
            present_speed: units::rad_s_to_present_speed(cal.to_joint(rate[j])),
            present_load: (k % 100) | direction(cal.sign > 0),
        })
    });
    PeriodInput {
        time_us: k as u32 * 10_000,
        servos: ServoReadings {
            feedback,
            voltage: [Some(180); 6],
            ..Default::default()
        },
        command: match k {
            2 => Command::StandUp,
            JUMP_PERIOD => Command::Jump,
            _ => Command::None,
        },
    }
}

/// The joints (θ_b, θ̇_b) at period `k`: the initial posture at rest up to [`JUMP_PERIOD`]
/// (the Jump is accepted only at rest on it), after it the takeoff gait, then the flight gait,
/// then the touchdown posture, each at the gait time, which the firmware counts from the
/// Jump's period. The shape follows the gait exactly, so the observer's heel lifts and its
/// liftoff test finds the liftoff as in a jump.
pub fn joints_at(g: &Gait<f32>, k: u16) -> ([f32; 3], [f32; 3]) {
    if k <= JUMP_PERIOD {
        return (g.initial_posture, [0.0; 3]);
    }
    let t = (k - JUMP_PERIOD) as f32 * 0.01;
    if t < g.takeoff_end {
        g.takeoff.position_and_rate(t)
    } else if t < g.touchdown_start {
        g.flight.position_and_rate(t - g.takeoff_end)
    } else {
        (g.touchdown.start_posture(), [0.0; 3])
    }
}
