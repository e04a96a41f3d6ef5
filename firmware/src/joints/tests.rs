use super::*;
use crate::io::{ServoFeedback, ServoReadings};
use brail_protocol::units;

fn readings_for(theta: [f32; 3], rate: [f32; 3]) -> ServoReadings {
    let mut r = ServoReadings::default();
    for (i, cal) in CALIBRATION.iter().enumerate() {
        let j = cal.joint.index();
        r.feedback[i] = Some(ServoFeedback {
            present_position: cal.position_register(theta[j]),
            present_speed: units::rad_s_to_present_speed(cal.to_joint(rate[j])),
            present_load: 0,
        });
        r.voltage[i] = Some(180);
    }
    r
}

#[test]
fn calibration_table_is_documented_ids_joints_and_mirrored_signs() {
    let ids: [u8; 6] = servo_ids(&CALIBRATION);
    assert_eq!(ids, [1, 2, 3, 4, 5, 6]);
    for pair in CALIBRATION.chunks(2) {
        assert_eq!(pair[0].joint, pair[1].joint);
        assert_eq!((pair[0].leg, pair[1].leg), (Leg::Right, Leg::Left));
        assert_eq!(pair[0].sign, -pair[1].sign, "mirrored mounting");
    }
    // A joint moving CCW turns the right servo's position up and the left one's down.
    let a = CALIBRATION[0].position_register(2.5);
    let b = CALIBRATION[0].position_register(2.6);
    let c = CALIBRATION[1].position_register(2.5);
    let d = CALIBRATION[1].position_register(2.6);
    assert!(b > a && d < c);
}

#[test]
fn every_joint_range_fits_the_servo_range_with_the_paper_postures() {
    // Section IV's box, the paper's standing posture (θ4 = 1.5286) and Table III's rows
    // all read without hitting 0 or 1023.
    let postures = [
        [1.8408, -2.7585, 0.2066],
        [3.1227, -0.5219, 1.2519],
        [2.3638, -1.5217, 1.5286],
        [1.8314, -0.5049, 0.2492],
    ];
    for p in postures {
        for cal in &CALIBRATION {
            let t = cal.position_register(p[cal.joint.index()]);
            assert!(t > 0 && t < 1023, "{cal:?} {p:?} → {t}");
            let back = cal.joint_angle(t);
            assert!(
                (back - p[cal.joint.index()]).abs() <= 0.5 * units::RAD_PER_POSITION_TICK + 1e-5
            );
        }
    }
}

/// A servo trimmed off the nominal centre: its reading maps to the joint angle through the
/// tick difference (to the f64 formula within f32 rounding), and the register its angle gives
/// back is the reading, over the whole range and both mountings; out-of-range readings clamp.
#[test]
fn a_trimmed_centre_maps_ticks_to_angles_and_back() {
    for (i, center) in [(0, 497u16), (1, 530), (2, 512), (3, 2000)] {
        let mut cal = CALIBRATION[i];
        cal.center_ticks = center;
        let c = center.min(1023) as f64;
        for t in (0..=1023u16).step_by(7) {
            let want = cal.angle_at_center as f64
                + cal.sign as f64 * (t as f64 - c) * units::RAD_PER_POSITION_TICK as f64;
            let got = cal.joint_angle(t);
            assert!(
                (got as f64 - want).abs() < 1e-6,
                "{center} {t}: {got} vs {want}"
            );
            assert_eq!(cal.position_register(got), t, "{center} {t}");
        }
        assert_eq!(cal.joint_angle(4000), cal.joint_angle(1023));
    }
}

#[test]
fn two_legs_are_averaged_and_a_gap_is_flagged_then_a_fault() {
    let mut s = Sensing::new(SensingConfig::default(), 18.0);
    let stall = StallTorque::PAPER;
    let theta = [2.4, -1.6, 1.2];
    let mut r = readings_for(theta, [0.0; 3]);
    let out = s.update(&CALIBRATION, &stall, &r, 0.01, &[0.0; 3]);
    assert!(!out.warnings.contains(SensingWarnings::LEG_ANGLE_GAP));
    for j in 0..3 {
        assert!((out.sample.theta[j] - theta[j]).abs() < 0.003);
    }
    // Left knee 0.05 rad off: averaged, warned, not a fault.
    if let Some(fb) = &mut r.feedback[3] {
        fb.present_position = CALIBRATION[3].position_register(-1.6 + 0.05);
    }
    let out = s.update(&CALIBRATION, &stall, &r, 0.01, &[0.0; 3]);
    assert!(out.warnings.contains(SensingWarnings::LEG_ANGLE_GAP));
    assert!((out.sample.theta[1] - (-1.6 + 0.025)).abs() < 0.004);
    assert!(!out.leg_fault);
    // 0.2 rad off for three periods: a fault on the third.
    if let Some(fb) = &mut r.feedback[3] {
        fb.present_position = CALIBRATION[3].position_register(-1.6 + 0.2);
    }
    let faults: [bool; 3] = core::array::from_fn(|_| {
        s.update(&CALIBRATION, &stall, &r, 0.01, &[0.0; 3])
            .leg_fault
    });
    assert_eq!(faults, [false, false, true]);
}

#[test]
fn a_silent_servo_is_a_warning_then_missing_on_the_third_period() {
    let mut s = Sensing::new(SensingConfig::default(), 18.0);
    let mut r = readings_for([2.4, -1.6, 1.2], [0.0; 3]);
    s.update(&CALIBRATION, &StallTorque::PAPER, &r, 0.01, &[0.0; 3]);
    r.feedback[4] = None;
    let mut missing = [0u8; 3];
    for m in missing.iter_mut() {
        let out = s.update(&CALIBRATION, &StallTorque::PAPER, &r, 0.01, &[0.0; 3]);
        assert!(out.warnings.contains(SensingWarnings::SERVO_SILENT));
        // The other hip servo still measures the joint.
        assert!(out.sample.measured & 0b100 != 0);
        *m = out.missing;
    }
    assert_eq!(missing, [0, 0, 1 << 4]);
    // Both hip servos silent: the joint is predicted from the previous estimate.
    r.feedback[5] = None;
    let out = s.update(&CALIBRATION, &StallTorque::PAPER, &r, 0.01, &[0.0; 3]);
    assert!(out.warnings.contains(SensingWarnings::JOINT_UNMEASURED));
    assert!(out.sample.measured & 0b100 == 0);
    assert!((out.sample.theta[2] - 1.2).abs() < 0.01);
}

#[test]
fn unsaturated_speed_register_is_used_and_a_saturated_one_falls_back_to_positions() {
    let mut s = Sensing::new(SensingConfig::default(), 18.0);
    let stall = StallTorque::PAPER;
    let dt = 0.01;
    // Constant rates: 5 rad/s (unsaturated) on the ankle, 20 rad/s (saturated) on the knee.
    let rate = [5.0, 20.0, -3.0];
    let mut theta = [2.3, -1.9, 1.0];
    s.update(
        &CALIBRATION,
        &stall,
        &readings_for(theta, rate),
        dt,
        &[0.0; 3],
    );
    for _ in 0..3 {
        for j in 0..3 {
            theta[j] += rate[j] * dt;
        }
        let out = s.update(
            &CALIBRATION,
            &stall,
            &readings_for(theta, rate),
            dt,
            &[0.0; 3],
        );
        // Ankle and hip: the register, to its resolution.
        assert!((out.sample.rate[0] - 5.0).abs() < units::RAD_S_PER_SPEED_UNIT);
        assert!((out.sample.rate[2] + 3.0).abs() < units::RAD_S_PER_SPEED_UNIT);
        assert_eq!(out.sample.rate_from_position & 0b101, 0);
        // Knee: the register says 11.9 (saturated); the position difference knows better.
        assert!(out.warnings.contains(SensingWarnings::SPEED_SATURATED));
        assert!(out.sample.rate_register[1] < 12.0);
        assert!(out.sample.rate_from_position & 0b010 != 0);
        let q = 2.0 * units::RAD_PER_POSITION_TICK / dt;
        assert!(
            (out.sample.rate[1] - 20.0).abs() < q,
            "{}",
            out.sample.rate[1]
        );
        assert!((out.sample.mean_rate[1] - 20.0).abs() < q);
    }
}

#[test]
fn a_register_that_disagrees_with_the_positions_is_not_used() {
    // A servo firmware that reports the output ratio in Present Speed (wheel mode, [EM]):
    // the register says 2 rad/s while the joint does not move.
    let mut s = Sensing::new(SensingConfig::default(), 18.0);
    let stall = StallTorque::PAPER;
    let theta = [2.3, -1.9, 1.0];
    s.update(
        &CALIBRATION,
        &stall,
        &readings_for(theta, [0.0; 3]),
        0.01,
        &[0.0; 3],
    );
    s.update(
        &CALIBRATION,
        &stall,
        &readings_for(theta, [2.0, 0.0, 0.0]),
        0.01,
        &[0.0; 3],
    );
    let out = s.update(
        &CALIBRATION,
        &stall,
        &readings_for(theta, [2.0, 0.0, 0.0]),
        0.01,
        &[0.0; 3],
    );
    assert!(out.warnings.contains(SensingWarnings::RATE_INCONSISTENT));
    assert!(out.sample.rate[0].abs() < 0.2, "{}", out.sample.rate[0]);
}

#[test]
fn refined_rate_follows_a_linear_acceleration_and_respects_the_saturation_bound() {
    // ω(t) = 10 + 1000 t over 10 ms: mean 15, end 20, a = 1000 throughout.
    let w = refine_rate(15.0, 1000.0, 1000.0, 0.01, None);
    assert!((w - 20.0).abs() < 1e-4);
    // A saturated register (11.9 CCW) is a lower bound.
    let sat = 1000.0 * units::RAD_S_PER_SPEED_UNIT;
    assert_eq!(refine_rate(5.0, 0.0, 0.0, 0.01, Some(sat)), sat);
    assert_eq!(refine_rate(-5.0, 0.0, 0.0, 0.01, Some(-sat)), -sat);
    assert_eq!(refine_rate(20.0, 0.0, 0.0, 0.01, Some(sat)), 20.0);
}

#[test]
fn load_registers_give_the_joint_torque_with_the_mirror_signs() {
    let mut s = Sensing::new(SensingConfig::default(), 18.0);
    let mut r = readings_for([2.4, -1.6, 1.2], [0.0; 3]);
    // Each knee servo gives 2 N·m of joint torque (servo frame signs differ).
    let stall = StallTorque::PAPER.at(18.0);
    for i in [2usize, 3] {
        if let Some(fb) = &mut r.feedback[i] {
            fb.present_load = units::fraction_to_load(CALIBRATION[i].to_joint(2.0) / stall);
        }
    }
    let out = s.update(&CALIBRATION, &StallTorque::PAPER, &r, 0.01, &[0.0; 3]);
    assert!((out.sample.torque[1] - 4.0).abs() < 2.0 * stall / 1023.0);
    // The two at different supplies (servo 3 at 15 V): each load at its own stall torque.
    let stall15 = StallTorque::PAPER.at(15.0);
    r.voltage[3] = Some(150);
    if let Some(fb) = &mut r.feedback[3] {
        fb.present_load = units::fraction_to_load(CALIBRATION[3].to_joint(2.0) / stall15);
    }
    let out = s.update(&CALIBRATION, &StallTorque::PAPER, &r, 0.01, &[0.0; 3]);
    assert!(
        (out.sample.torque[1] - 4.0).abs() < 2.0 * stall / 1023.0,
        "{:?}",
        out.sample.torque
    );
    // Its load taken at servo 2's stall torque would give 18/15 of its share (4.4 N·m).
    assert!((out.sample.torque[1] - (2.0 + 2.0 * 18.0 / 15.0)).abs() > 0.2);
}

/// The supplies of servos at `volts` with the actuation's stall torque.
fn supplies(a: &Actuation, volts: [f32; 6]) -> [ServoSupply; 6] {
    volts.map(|v| ServoSupply::new(&a.stall, v))
}

#[test]
fn wheel_commands_split_the_torque_and_compensate_the_voltage() {
    let a = Actuation::default();
    let tau = [2.0, -4.0, 0.5];
    let at18 = wheel_commands(&CALIBRATION, &tau, &supplies(&a, [18.0; 6]));
    let at15 = wheel_commands(&CALIBRATION, &tau, &supplies(&a, [15.0; 6]));
    for i in 0..6 {
        let cal = &CALIBRATION[i];
        let want = 0.5 * tau[cal.joint.index()];
        for (cmd, volts) in [(at18[i], 18.0f32), (at15[i], 15.0)] {
            let got = cal.to_joint(units::wheel_command_to_fraction(cmd)) * a.stall.at(volts);
            // Within half a command step (the RX-64's ≈0.1 % resolution).
            assert!(
                (got - want).abs() <= 0.5 * a.stall.at(volts) / 1023.0 + 1e-6,
                "servo {i} at {volts} V: {got} vs {want}"
            );
        }
        // Same torque at a lower voltage needs a larger fraction: 18/15 of it.
        let f18 = units::wheel_command_to_fraction(at18[i]).abs();
        let f15 = units::wheel_command_to_fraction(at15[i]).abs();
        assert!((f15 / f18 - 18.0 / 15.0).abs() < 0.01, "{f15} {f18}");
    }
    // Mirrored servos get opposite directions (bit 10).
    assert_ne!(at18[0] & 0x400, at18[1] & 0x400);
    // Each servo is compensated for its own voltage, also when a joint's two differ.
    let mixed = [18.0, 15.0, 15.0, 18.0, 18.0, 0.0];
    let w = wheel_commands(&CALIBRATION, &tau, &supplies(&a, mixed));
    for i in 0..6 {
        let want = if mixed[i] == 18.0 {
            at18[i]
        } else if mixed[i] == 15.0 {
            at15[i]
        } else {
            0
        };
        assert_eq!(w[i], want, "servo {i} at {} V", mixed[i]);
    }
}

#[test]
fn torques_beyond_the_stall_saturate_and_the_joint_limit_follows_the_voltage() {
    let a = Actuation::default();
    // 12.8 N·m per joint at 18 V (2 × 6.4), 10.67 at 15 V.
    assert!((a.available_joint_torque([18.0, 18.0]) - 12.8).abs() < 1e-4);
    assert!((a.available_joint_torque([15.0, 18.0]) - 2.0 * 6.4 * 15.0 / 18.0).abs() < 1e-4);
    assert_eq!(a.saturate(20.0, 12.8), 12.8);
    assert_eq!(a.saturate(-20.0, 12.8), -12.8);
    assert_eq!(a.saturate(f32::NAN, 12.8), 0.0);
    let w = wheel_commands(&CALIBRATION, &[40.0, 0.0, 0.0], &supplies(&a, [18.0; 6]));
    assert_eq!(w[0] & 0x3FF, 1023);
    assert_eq!(w[1] & 0x3FF, 1023);
    // No voltage known and none nominal: stop.
    let w = wheel_commands(&CALIBRATION, &[1.0, 1.0, 1.0], &supplies(&a, [0.0; 6]));
    assert_eq!(w, [0; 6]);
}

/// When servo `i`'s registers were measured on the no-retry schedule, s after the period's
/// start: its request's time less the registers' age.
fn nominal_sample_time_s(i: usize) -> f32 {
    (NOMINAL_REQUEST_US[i] as i32 - REGISTER_AGE_US) as f32 * 1e-6
}

/// Each joint's measurement time is the mean sample time of its servos that answered: both
/// legs, one leg, or none (0: the prediction is at the period's start).
#[test]
fn a_joint_is_measured_at_the_mean_time_of_its_servos_that_answered() {
    let t = nominal_sample_time_s;
    let mut readings = readings_for([2.0, -0.9, 0.5], [0.0; 3]);
    let stall = StallTorque::PAPER;
    let mut sensing = Sensing::new(SensingConfig::default(), 18.0);
    let s = sensing.update(&CALIBRATION, &stall, &readings, 0.01, &[0.0; 3]);
    for j in 0..3 {
        let ids = (0..6).filter(|&i| CALIBRATION[i].joint.index() == j);
        let tbar = ids.clone().map(t).sum::<f32>() / ids.count() as f32;
        assert!((s.sample.sample_time[j] - tbar).abs() < 1e-9, "{j}");
    }
    // The hip's second servo (ID 6, the latest) silent, then no hip servo at all.
    readings.feedback[5] = None;
    let s = sensing.update(&CALIBRATION, &stall, &readings, 0.01, &[0.0; 3]);
    assert_eq!(s.sample.sample_time[2], t(4));
    readings.feedback[4] = None;
    let s = sensing.update(&CALIBRATION, &stall, &readings, 0.01, &[0.0; 3]);
    assert_eq!(s.sample.measured & 0b100, 0);
    assert_eq!(s.sample.sample_time[2], 0.0);
}

/// A servo's sample time is its own request's, as the master measured it: a READ that went
/// out late (a slower master, a retry) makes that servo's registers later by as much, and
/// with them its joint's mean.
#[test]
fn a_late_request_makes_its_servos_registers_later() {
    let stall = StallTorque::PAPER;
    let mut sensing = Sensing::new(SensingConfig::default(), 18.0);
    let mut readings = readings_for([2.0, -0.9, 0.5], [0.0; 3]);
    let s = sensing.update(&CALIBRATION, &stall, &readings, 0.01, &[0.0; 3]);
    let nominal = s.sample.sample_time;
    // The hip's second servo (index 5) read 700 µs later than the schedule says.
    readings.request_us[5] += 700;
    let s = sensing.update(&CALIBRATION, &stall, &readings, 0.01, &[0.0; 3]);
    assert_eq!(s.sample.sample_time[..2], nominal[..2]);
    let hip = s.sample.sample_time[2] - nominal[2];
    assert!(
        (hip - 350e-6).abs() < 1e-9,
        "the mean of two servos moves by half: {hip}"
    );
}

/// Joints moving at constant rates, each servo measured at its own time: the mean of a
/// joint's servos, moved by the mean sample time, is the angle at the period's start; the
/// rate moves with the acceleration; an unmeasured joint is left as it is.
#[test]
fn joint_values_move_to_the_period_start() {
    let (theta0, omega, accel) = (
        [2.0f32, -0.9, 0.5],
        [-9.0f32, 24.0, -20.0],
        [100.0, -300.0, 500.0],
    );
    let t = nominal_sample_time_s;
    // The joint's values as the mean of its two servos' readings at their times.
    let mut sample = JointSample {
        theta: [0.0; 3],
        rate_register: [0.0; 3],
        rate: [0.0; 3],
        torque: [0.0; 3],
        mean_rate: [0.0; 3],
        rate_from_position: 0,
        saturated: 0,
        measured: 0b111,
        sample_time: [0.0; 3],
    };
    let mut w = [0.0f32; 3];
    for j in 0..3 {
        let servos = (0..6).filter(|&i| CALIBRATION[i].joint.index() == j);
        sample.theta[j] = servos
            .clone()
            .map(|i| theta0[j] + omega[j] * t(i))
            .sum::<f32>()
            / 2.0;
        w[j] = servos
            .clone()
            .map(|i| omega[j] + accel[j] * t(i))
            .sum::<f32>()
            / 2.0;
        sample.sample_time[j] = servos.map(t).sum::<f32>() / 2.0;
    }
    let (at0, w0) = to_period_start(&sample, &w, &accel);
    for j in 0..3 {
        // The correction is exact to first order in the joint's mean sample time; what is
        // left is a·t̄² (the measured rate is itself a·t̄ off).
        let tbar = sample.sample_time[j];
        let left = (at0[j] - theta0[j]).abs();
        assert!(left <= accel[j].abs() * tbar * tbar + 2e-6, "{j}: {left}");
        assert!(
            left < 0.05 * (sample.theta[j] - theta0[j]).abs(),
            "{j}: {left}, uncorrected {}",
            sample.theta[j] - theta0[j]
        );
        assert!(
            (w0[j] - omega[j]).abs() < 1e-4,
            "{j}: {} vs {}",
            w0[j],
            omega[j]
        );
    }
    // The hip unmeasured: left as it came.
    sample.measured = 0b011;
    let (at0, w0) = to_period_start(&sample, &w, &accel);
    assert_eq!((at0[2], w0[2]), (sample.theta[2], w[2]));
}

/// Sensing sums a joint's registers in integers and converts once: the joint values are the
/// means of the servos' own conversions (within rounding), with trimmed centres, both
/// mountings, and the two servos of a joint at different supply voltages.
#[test]
fn integer_sums_give_the_means_of_the_servo_conversions() {
    let mut table = CALIBRATION;
    for (cal, trim) in table.iter_mut().zip([-9i16, 14, 3, -21, 30, -2]) {
        cal.center_ticks = (cal.center_ticks as i16 + trim) as u16;
    }
    let mut s = Sensing::new(SensingConfig::default(), 18.0);
    let mut r = readings_for([2.4, -1.6, 1.2], [3.0, -5.0, 7.0]);
    let volts = [180u8, 150, 170, 160, 175, 140];
    for i in 0..SERVO_COUNT {
        r.voltage[i] = Some(volts[i]);
        if let Some(fb) = &mut r.feedback[i] {
            fb.present_position = fb.present_position.wrapping_add(i as u16 * 3) & 1023;
            fb.present_load = units::from_signed_magnitude(100 * i as i16 - 250);
        }
    }
    let stall = StallTorque::PAPER;
    let out = s.update(&table, &stall, &r, 0.01, &[0.0; 3]);
    for j in 0..JOINT_COUNT {
        let (mut angle, mut rate, mut torque) = (0.0f64, 0.0f64, 0.0f64);
        for (i, cal) in table
            .iter()
            .enumerate()
            .filter(|(_, c)| c.joint.index() == j)
        {
            let Some(fb) = &r.feedback[i] else { continue };
            angle += cal.joint_angle(fb.present_position) as f64 / 2.0;
            rate += cal.joint_rate(fb.present_speed) as f64 / 2.0;
            let load = cal.to_joint(units::load_to_fraction(fb.present_load)) as f64;
            torque += load * stall.at(volts[i] as f32 / 10.0) as f64;
        }
        assert!(
            (out.sample.theta[j] as f64 - angle).abs() < 1e-6,
            "joint {j}"
        );
        assert!(
            (out.sample.rate_register[j] as f64 - rate).abs() < 1e-5,
            "joint {j}"
        );
        assert!(
            (out.sample.torque[j] as f64 - torque).abs() < 1e-5,
            "joint {j}"
        );
    }
}

/// Present Voltage: an out-of-range reading is a fault every period it comes and is not kept;
/// an in-range one is kept (and a repeat of it, not converted again, is still no fault).
#[test]
fn voltage_readings_are_kept_in_range_and_a_fault_outside_it() {
    let mut s = Sensing::new(SensingConfig::default(), 18.0);
    let stall = StallTorque::PAPER;
    let mut r = readings_for([2.4, -1.6, 1.2], [0.0; 3]);
    let mut volts_at = |raw: u8| {
        r.voltage[2] = Some(raw);
        let out = s.update(&CALIBRATION, &stall, &r, 0.01, &[0.0; 3]);
        (out.voltage_fault, s.supply()[2].volts)
    };
    assert_eq!(volts_at(250), (true, 18.0)); // 25.0 V > 21 V
    assert_eq!(volts_at(250), (true, 18.0));
    assert_eq!(volts_at(160), (false, 16.0));
    assert_eq!(volts_at(160), (false, 16.0));
    assert_eq!(volts_at(90), (true, 16.0)); // 9.0 V < 10 V: the last good value stays
    assert_eq!(volts_at(160), (false, 16.0));
    assert_eq!(volts_at(175), (false, 17.5));
}

/// The supplies are made once per voltage reading, and again when the stall torque's setting
/// changes: a changed `StallTorque` must not leave the old stall torques in use.
#[test]
fn the_supplies_follow_the_voltage_and_the_stall_setting() {
    let mut s = Sensing::new(SensingConfig::default(), 18.0);
    let mut r = readings_for([2.4, -1.6, 1.2], [0.0; 3]);
    r.voltage[4] = Some(150);
    let paper = StallTorque::PAPER;
    s.update(&CALIBRATION, &paper, &r, 0.01, &[0.0; 3]);
    assert_eq!(s.supply()[4], ServoSupply::new(&paper, 15.0));
    assert_eq!(s.supply()[0], ServoSupply::new(&paper, 18.0));
    let weaker = StallTorque { per_volt: 0.25 };
    s.update(&CALIBRATION, &weaker, &r, 0.01, &[0.0; 3]);
    assert_eq!(s.supply()[4], ServoSupply::new(&weaker, 15.0));
    assert_eq!(s.supply()[0], ServoSupply::new(&weaker, 18.0));
    assert!((s.supply()[4].stall - 3.75).abs() < 1e-6);
    assert!((s.supply()[4].fraction_per_nm - 0.5 / 3.75).abs() < 1e-6);
}
