//! The emulator, rule by rule and reply by reply.

use super::*;
use brail_protocol::control_table as ct;
use brail_protocol::packet::{decode_status, encode_instruction, encode_sync_write_u16};
use brail_protocol::{Instruction, StatusError, BROADCAST_ID};

const BYTE_NS: u64 = 10_000;

fn servo(id: u8) -> Servo {
    Servo::commissioned(id, 1, ActuatorParams::default())
}

/// Feeds a packet byte by byte (1 Mbit/s spacing) starting at `t0`; returns the reply.
fn feed(s: &mut Servo, bytes: &[u8], t0: u64) -> Option<Reply> {
    let mut reply = None;
    for (k, &b) in bytes.iter().enumerate() {
        if let Some(r) = s.receive(b, t0 + (k as u64 + 1) * BYTE_NS) {
            reply = Some(r);
        }
    }
    reply
}

fn send(s: &mut Servo, id: u8, i: &Instruction<'_>) -> Option<Reply> {
    let mut buf = [0u8; 64];
    let n = encode_instruction(id, i, &mut buf).unwrap();
    feed(s, &buf[..n], 0)
}

fn err_of(r: &Reply) -> StatusError {
    decode_status(&r.bytes).unwrap().error
}

fn params_of(r: &Reply) -> Vec<u8> {
    decode_status(&r.bytes).unwrap().params.to_vec()
}

fn write(s: &mut Servo, address: u8, data: &[u8]) -> Option<Reply> {
    send(s, s.id(), &Instruction::Write { address, data })
}

#[test]
fn ping_is_answered_as_in_the_manual_after_processing_and_return_delay() {
    let mut s = Servo::commissioned(1, 1, ActuatorParams::default());
    let r = feed(&mut s, &[0xFF, 0xFF, 0x01, 0x02, 0x01, 0xFB], 0).unwrap();
    assert_eq!(r.bytes, [0xFF, 0xFF, 0x01, 0x02, 0x00, 0xFC]);
    // Factory Return Delay Time 250 × 2 µs + 18 µs.
    assert_eq!(r.delay_ns, 18_000 + 500_000);
    assert_eq!(r.bit_ns, 1000);
    write(&mut s, ct::RETURN_DELAY_TIME, &[0]).unwrap();
    // Deaf while the EEPROM byte is written: wait it out.
    let t = 10_000_000;
    let r = feed(&mut s, &[0xFF, 0xFF, 0x01, 0x02, 0x01, 0xFB], t).unwrap();
    assert_eq!(r.delay_ns, 18_000);
}

#[test]
fn factory_servo_has_id_1_baud_34_and_model_64() {
    let s = Servo::factory(ActuatorParams::default());
    assert_eq!(s.id(), 1);
    assert_eq!(s.baud_register(), 34);
    assert_eq!(s.bit_ns(), 17_500);
    assert_eq!(s.u16_at(ct::MODEL_NUMBER), 64);
    assert_eq!(s.byte(ct::STATUS_RETURN_LEVEL), 2);
}

#[test]
fn read_returns_the_registers_and_range_error_past_49() {
    let mut s = servo(3);
    let r = send(
        &mut s,
        3,
        &Instruction::Read {
            address: 0,
            length: 4,
        },
    )
    .unwrap();
    assert_eq!(params_of(&r), [64, 0, FIRMWARE_VERSION, 3]);
    assert!(err_of(&r).is_empty());
    let r = send(
        &mut s,
        3,
        &Instruction::Read {
            address: 48,
            length: 3,
        },
    )
    .unwrap();
    assert_eq!(err_of(&r), StatusError::RANGE);
    assert!(params_of(&r).is_empty());
}

#[test]
fn write_rules_range_read_only_high_byte_and_atomicity() {
    let mut s = servo(1);
    // Status Return Level 3 is out of range: refused, nothing changes.
    let r = write(&mut s, ct::STATUS_RETURN_LEVEL, &[3]).unwrap();
    assert_eq!(err_of(&r), StatusError::RANGE);
    assert_eq!(s.byte(ct::STATUS_RETURN_LEVEL), 2);
    // Read-only Present Position.
    let r = write(&mut s, ct::PRESENT_POSITION, &[0, 0]).unwrap();
    assert_eq!(err_of(&r), StatusError::RANGE);
    // Starting at the high byte of Goal Position.
    let r = write(&mut s, ct::GOAL_POSITION + 1, &[1]).unwrap();
    assert_eq!(err_of(&r), StatusError::RANGE);
    // A run with one bad value changes nothing: LED 1 then Compliance Margin ok, slope 0 bad.
    let before = *s.table();
    let r = write(&mut s, ct::LED, &[1, 1, 1, 0]).unwrap();
    assert_eq!(err_of(&r), StatusError::RANGE);
    assert_eq!(&s.table()[24..30], &before[24..30]);
    // A good RAM write is applied.
    let r = write(&mut s, ct::TORQUE_LIMIT, &[0x00, 0x02]).unwrap();
    assert!(err_of(&r).is_empty());
    assert_eq!(s.u16_at(ct::TORQUE_LIMIT), 512);
}

#[test]
fn lock_protects_the_eeprom_until_power_off() {
    let mut s = servo(1);
    assert!(err_of(&write(&mut s, ct::LOCK, &[1]).unwrap()).is_empty());
    assert_eq!(
        err_of(&write(&mut s, ct::ID, &[7]).unwrap()),
        StatusError::RANGE
    );
    assert_eq!(s.id(), 1);
    assert!(err_of(&write(&mut s, ct::LED, &[1]).unwrap()).is_empty());
    assert_eq!(
        err_of(&write(&mut s, ct::LOCK, &[0]).unwrap()),
        StatusError::RANGE
    );
    assert_eq!(s.byte(ct::LOCK), 1);
}

#[test]
fn reg_write_waits_for_action_and_action_alone_is_an_instruction_error() {
    let mut s = servo(2);
    let r = send(
        &mut s,
        2,
        &Instruction::RegWrite {
            address: ct::LED,
            data: &[1],
        },
    )
    .unwrap();
    assert!(err_of(&r).is_empty());
    assert_eq!(s.byte(ct::LED), 0);
    assert_eq!(s.byte(ct::REGISTERED), 1);
    assert!(send(&mut s, BROADCAST_ID, &Instruction::Action).is_none());
    assert_eq!(s.byte(ct::LED), 1);
    assert_eq!(s.byte(ct::REGISTERED), 0);
    let r = send(&mut s, 2, &Instruction::Action).unwrap();
    assert_eq!(err_of(&r), StatusError::INSTRUCTION);
    // A REG_WRITE out of range is refused and registers nothing.
    let r = send(
        &mut s,
        2,
        &Instruction::RegWrite {
            address: ct::LED,
            data: &[2],
        },
    )
    .unwrap();
    assert_eq!(err_of(&r), StatusError::RANGE);
    assert_eq!(s.byte(ct::REGISTERED), 0);
}

#[test]
fn status_return_levels_and_broadcast() {
    let mut s = servo(4);
    s.poke(ct::STATUS_RETURN_LEVEL, 0);
    assert!(send(&mut s, 4, &Instruction::Ping).is_some());
    assert!(send(
        &mut s,
        4,
        &Instruction::Read {
            address: 0,
            length: 2
        }
    )
    .is_none());
    s.poke(ct::STATUS_RETURN_LEVEL, 1);
    assert!(send(
        &mut s,
        4,
        &Instruction::Read {
            address: 0,
            length: 2
        }
    )
    .is_some());
    assert!(write(&mut s, ct::LED, &[1]).is_none());
    assert_eq!(s.byte(ct::LED), 1);
    s.poke(ct::STATUS_RETURN_LEVEL, 2);
    assert!(write(&mut s, ct::LED, &[0]).is_some());
    assert!(send(&mut s, BROADCAST_ID, &Instruction::Ping).is_none());
    assert!(send(
        &mut s,
        BROADCAST_ID,
        &Instruction::Write {
            address: ct::LED,
            data: &[1]
        }
    )
    .is_none());
    assert_eq!(s.byte(ct::LED), 1);
    // Another ID: ignored.
    assert!(send(&mut s, 5, &Instruction::Ping).is_none());
}

#[test]
fn checksum_error_is_answered_when_the_id_is_ours_except_for_ping() {
    let mut s = servo(1);
    let read_bad = [0xFF, 0xFF, 0x01, 0x04, 0x02, 0x24, 0x06, 0x00];
    let r = feed(&mut s, &read_bad, 0).unwrap();
    assert_eq!(err_of(&r), StatusError::CHECKSUM);
    assert_eq!(decode_status(&r.bytes).unwrap().id, 1);
    let ping_bad = [0xFF, 0xFF, 0x01, 0x02, 0x01, 0x00];
    assert!(feed(&mut s, &ping_bad, 1_000_000).is_none());
    let other = [0xFF, 0xFF, 0x02, 0x04, 0x02, 0x24, 0x06, 0x00];
    assert!(feed(&mut s, &other, 2_000_000).is_none());
    // At Status Return Level 1 a bad WRITE is not answered, a bad READ is.
    s.poke(ct::STATUS_RETURN_LEVEL, 1);
    let write_bad = [0xFF, 0xFF, 0x01, 0x04, 0x03, 0x19, 0x01, 0x00];
    assert!(feed(&mut s, &write_bad, 3_000_000).is_none());
    assert!(feed(&mut s, &read_bad, 4_000_000).is_some());
}

#[test]
fn bulk_read_and_unknown_instructions_are_instruction_errors() {
    let mut s = servo(1);
    // BULK_READ addressed to ID 1 (the RX-64 has none).
    let mut buf = [0u8; 32];
    let bulk = [0xFF, 0xFF, 0x01, 0x06, 0x92, 0x00, 0x02, 0x01, 0x24];
    let chk = !bulk[2..].iter().fold(0u8, |a, &b| a.wrapping_add(b));
    buf[..9].copy_from_slice(&bulk);
    buf[9] = chk;
    let r = feed(&mut s, &buf[..10], 0).unwrap();
    assert_eq!(err_of(&r), StatusError::INSTRUCTION);
    // Instruction 0x07 does not exist.
    let mut unk = vec![0xFF, 0xFF, 0x01, 0x02, 0x07];
    unk.push(!(1u8 + 2 + 7));
    let r = feed(&mut s, &unk, 1_000_000).unwrap();
    assert_eq!(err_of(&r), StatusError::INSTRUCTION);
}

#[test]
fn reset_answers_with_the_old_id_then_restores_the_factory_image() {
    let mut s = servo(5);
    s.poke(ct::RETURN_DELAY_TIME, 0);
    let r = send(&mut s, 5, &Instruction::Reset).unwrap();
    assert_eq!(decode_status(&r.bytes).unwrap().id, 5);
    assert_eq!(r.bit_ns, 1000, "the answer goes out at the old baud");
    assert_eq!(s.id(), 1);
    assert_eq!(s.baud_register(), 34);
    assert_eq!(s.byte(ct::RETURN_DELAY_TIME), 250);
    assert!(s.is_busy(1_000_000), "writing the EEPROM after RESET");
}

#[test]
fn eeprom_writes_make_the_servo_deaf_for_6_ms_per_byte() {
    let mut s = servo(1);
    assert!(write(&mut s, ct::CW_ANGLE_LIMIT, &[0, 0, 0, 0]).is_some());
    assert!(s.is_busy(20_000_000));
    assert!(!s.is_busy(30_000_000));
    let ping = [0xFF, 0xFF, 0x01, 0x02, 0x01, 0xFB];
    assert!(feed(&mut s, &ping, 5_000_000).is_none());
    assert!(feed(&mut s, &ping, 30_000_000).is_some());
}

#[test]
fn sync_write_applies_only_this_servos_entry() {
    let mut s = servo(2);
    let mut buf = [0u8; 64];
    let n =
        encode_sync_write_u16(ct::MOVING_SPEED, &[(1, 100), (2, 1500), (3, 7)], &mut buf).unwrap();
    assert!(feed(&mut s, &buf[..n], 0).is_none());
    assert_eq!(s.u16_at(ct::MOVING_SPEED), 1500);
}

#[test]
fn goal_outside_the_angle_limits_is_an_angle_limit_error() {
    let mut s = servo(1);
    s.poke(ct::CW_ANGLE_LIMIT, 100);
    let r = write(&mut s, ct::GOAL_POSITION, &900u16.to_le_bytes()).unwrap();
    assert!(err_of(&r).is_empty());
    s.poke(ct::CCW_ANGLE_LIMIT, 0);
    s.poke(ct::CCW_ANGLE_LIMIT + 1, 2);
    let r = write(&mut s, ct::GOAL_POSITION, &900u16.to_le_bytes()).unwrap();
    assert_eq!(err_of(&r), StatusError::ANGLE_LIMIT);
}

fn wheel(s: &mut Servo) {
    for a in [
        ct::CW_ANGLE_LIMIT,
        ct::CW_ANGLE_LIMIT + 1,
        ct::CCW_ANGLE_LIMIT,
        ct::CCW_ANGLE_LIMIT + 1,
    ] {
        s.poke(a, 0);
    }
    s.poke(ct::TORQUE_ENABLE, 1);
}

fn settle(s: &mut Servo, rate: f64) -> f64 {
    let mut t = 0.0;
    for _ in 0..1000 {
        t = s.update(0.0, rate, 1e-4);
    }
    t
}

#[test]
fn wheel_mode_torque_is_the_commanded_fraction_of_the_available_torque() {
    let mut s = servo(1);
    wheel(&mut s);
    let stall = s.actuator.stall_torque();
    assert!(
        (stall - (5.3 - 0.2 * 1.1 / 3.0)).abs() < 1e-9,
        "linear between 15 and 18 V"
    );
    s.poke(ct::MOVING_SPEED, 0x00);
    s.poke(ct::MOVING_SPEED + 1, 0x02); // 512 CCW
    let t = settle(&mut s, 0.0);
    assert!((t - stall * 512.0 / 1023.0).abs() < 1e-3, "{t}");
    s.poke(ct::MOVING_SPEED + 1, 0x06); // 512 | CW bit
    let t = settle(&mut s, 0.0);
    assert!((t + stall * 512.0 / 1023.0).abs() < 1e-3, "{t}");
    // Derating: at half the no-load speed in the driven direction, half the torque.
    let w0 = s.actuator.no_load_speed();
    let t = settle(&mut s, -w0 / 2.0);
    assert!((t + stall * 512.0 / 1023.0 / 2.0).abs() < 1e-3, "{t}");
    let t = settle(&mut s, -w0 * 1.5);
    assert!(t.abs() < 1e-6);
    // Driven backwards: full (commanded) torque.
    let t = settle(&mut s, w0);
    assert!((t + stall * 512.0 / 1023.0).abs() < 1e-3);
    // Torque Limit clips; Torque Enable 0 frees.
    s.poke(ct::TORQUE_LIMIT, 0x00);
    s.poke(ct::TORQUE_LIMIT + 1, 0x01); // 256
    let t = settle(&mut s, 0.0);
    assert!((t + stall * 256.0 / 1023.0).abs() < 1e-3);
    s.poke(ct::TORQUE_ENABLE, 0);
    assert!(settle(&mut s, 0.0).abs() < 1e-6);
}

#[test]
fn first_order_lag_reaches_63_percent_after_one_time_constant() {
    let params = ActuatorParams {
        lag_s: 0.004,
        ..Default::default()
    };
    let mut s = Servo::commissioned(1, 1, params);
    wheel(&mut s);
    s.poke(ct::MOVING_SPEED, 0xFF);
    s.poke(ct::MOVING_SPEED + 1, 0x03);
    let mut t = 0.0;
    for _ in 0..40 {
        t = s.update(0.0, 0.0, 1e-4);
    }
    let full = s.actuator.stall_torque();
    assert!(
        (t / full - (1.0 - (-1.0f64).exp())).abs() < 0.01,
        "{}",
        t / full
    );
}

#[test]
fn stall_torque_and_speed_follow_the_supply_voltage() {
    let r = Rating::RX64_MANUAL;
    assert!((r.stall_torque(15.0) - 5.3).abs() < 1e-12);
    assert!((r.stall_torque(18.0) - 6.4).abs() < 1e-12);
    assert!((r.no_load_speed(18.0) - 63.7 * std::f64::consts::PI / 30.0).abs() < 1e-9);
    let e = Rating::RX64_EMANUAL;
    assert!((e.stall_torque(18.5) - 5.3).abs() < 1e-12);
}

#[test]
fn present_registers_are_quantised_as_the_servo_reports_them() {
    let mut s = servo(1);
    s.sense(0.0, 0.0);
    assert_eq!(s.u16_at(ct::PRESENT_POSITION), 512);
    s.sense(mounting::RAD_PER_TICK * 100.4, 0.5);
    assert_eq!(s.u16_at(ct::PRESENT_POSITION), 612);
    assert_eq!(s.u16_at(ct::PRESENT_SPEED), 43); // 0.5 / 0.011624
    s.sense(-3.0, -20.0);
    assert_eq!(
        s.u16_at(ct::PRESENT_POSITION),
        0,
        "clamped below the pot range"
    );
    assert_eq!(
        s.u16_at(ct::PRESENT_SPEED),
        1024 | 1023,
        "speed saturates at 1023, CW"
    );
    s.sense(3.0, 0.0);
    assert_eq!(s.u16_at(ct::PRESENT_POSITION), 1023);
    assert_eq!(s.byte(ct::PRESENT_VOLTAGE), 148);
    assert_eq!(s.byte(ct::PRESENT_TEMPERATURE), 25);
}

#[test]
fn overheating_shuts_the_torque_down_and_blinks_the_led() {
    let mut s = servo(1);
    wheel(&mut s);
    s.actuator.temperature = 85.0;
    s.poke(ct::MOVING_SPEED + 1, 0x02);
    s.update(0.0, 0.0, 1e-4);
    assert!(s.conditions().contains(StatusError::OVERHEATING));
    assert_eq!(
        s.u16_at(ct::TORQUE_LIMIT),
        0,
        "Alarm Shutdown sets Torque Limit to 0"
    );
    assert!(s.alarm_led());
    let r = send(&mut s, 1, &Instruction::Ping).unwrap();
    assert!(err_of(&r).contains(StatusError::OVERHEATING));
    assert!(settle(&mut s, 0.0).abs() < 1e-6);
}

#[test]
fn low_supply_voltage_is_an_input_voltage_error_without_shutdown_by_default_mask() {
    let params = ActuatorParams {
        supply_v: 5.0,
        ..Default::default()
    };
    let mut s = Servo::commissioned(1, 1, params);
    s.update(0.0, 0.0, 1e-4);
    assert!(s.conditions().contains(StatusError::INPUT_VOLTAGE));
    assert_eq!(
        s.u16_at(ct::TORQUE_LIMIT),
        1023,
        "factory mask 36 does not include bit 0"
    );
}

#[test]
fn joint_mode_drives_towards_the_goal() {
    let mut s = servo(1);
    s.poke(ct::TORQUE_ENABLE, 1);
    s.poke(ct::GOAL_POSITION, 0x58);
    s.poke(ct::GOAL_POSITION + 1, 0x02); // 600 > 512
    let t = s.update(0.0, 0.0, 1e-2);
    assert!(t > 0.0);
    s.poke(ct::GOAL_POSITION, 0x00);
    s.poke(ct::GOAL_POSITION + 1, 0x01); // 256 < 512
    for _ in 0..100 {
        s.update(0.0, 0.0, 1e-3);
    }
    assert!(s.actuator.torque < 0.0);
}

#[test]
fn mounting_keeps_every_joint_range_of_the_jump_inside_the_pot_range() {
    let ranges = [(1.4, 2.6), (-2.3, 0.4), (-0.3, 1.9)];
    for (m, cal) in MOUNTING.iter().zip(brail_firmware::joints::CALIBRATION) {
        let (lo, hi) = ranges[m.joint as usize];
        for th in [lo, hi] {
            let t = m.ticks(th);
            assert!((100.0..=923.0).contains(&t), "ID {} at {th}: {t}", m.id);
            let back = m.joint_angle(t.round() as u16);
            assert!((back - th).abs() <= mounting::RAD_PER_TICK / 2.0 + 1e-12);
        }
        // The emulator reads what the firmware's calibration expects, but for the sub-tick
        // assembly error of each servo.
        assert_eq!(m.id, cal.id);
        let k = (m.id - 1) as usize;
        let err = mounting::MOUNT_ERROR_TICKS[k].abs() * mounting::RAD_PER_TICK;
        for tick in [300u16, 512, 700] {
            let fw = cal.joint_angle(tick) as f64;
            let d = (m.joint_angle(tick) - fw).abs();
            assert!(
                (d - err).abs() < 1e-6,
                "ID {} tick {tick}: {d} vs {err}",
                m.id
            );
        }
        assert_eq!(
            m.sign,
            if m.id % 2 == 1 { 1 } else { -1 },
            "left leg mirrored"
        );
        assert!((m.joint_torque(m.servo_torque(1.5)) - 1.5).abs() < 1e-12);
    }
    // IDs 1/2 ankle, 3/4 knee, 5/6 hip.
    assert_eq!(mounting_of(4).unwrap().joint, Joint::Knee);
    assert_eq!(mounting_of(6).unwrap().side, Side::Left);
}

/// The measured registers follow the shaft at the servo's own 1 ms tick: with its tick
/// 0.4 ms into each millisecond, a move at t = 0 shows in Present Position at the first step
/// at or after 0.4 ms, and one at 0.45 ms only at 1.4 ms.
#[test]
fn the_registers_refresh_at_the_servos_tick_phase() {
    let dt = 1e-4;
    let mut s = servo(1);
    s.set_tick_phase(0.4e-3);
    s.update(0.0, 0.0, dt);
    let at_rest = s.u16_at(ct::PRESENT_POSITION);
    let mut changed_at = Vec::new();
    let mut last = at_rest;
    for k in 2..=20 {
        let angle = if k as f64 * dt >= 0.45e-3 { 0.2 } else { 0.1 };
        s.update(angle, 0.0, dt);
        let now = s.u16_at(ct::PRESENT_POSITION);
        if now != last {
            changed_at.push(k);
            last = now;
        }
    }
    // Steps 4 (0.4 ms) and 14 (1.4 ms): the first tick sees 0.1 rad, the next 0.2 rad.
    assert_eq!(changed_at, vec![4, 14], "refreshed at steps {changed_at:?}");
}
