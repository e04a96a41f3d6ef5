//! The firmware's bus master against the emulated servos over the virtual wire: start-up
//! (and its refusals), retries, timeouts, torque-off on a silent servo, the period's bus
//! time, and the loop closed over bytes.

use brail_firmware::bus::{BusConfig, BusFault, StartupFault, VoltageRead};
use brail_firmware::model::{Model, Params};
use brail_host_sim::hil::{self, HilConfig, HoldOverBus};
use brail_host_sim::link::{LinkFaults, ServoLinkFault};
use brail_host_sim::plant::{Plant, PlantConfig};
use brail_host_sim::scenario::{Scenario, ScenarioName};
use brail_protocol::control_table as ct;

fn setup() -> (Model<f64>, Scenario, Plant) {
    let model = Model::new(&Params::<f64>::table_i());
    let sc = Scenario::build(ScenarioName::Default, &model).unwrap();
    let plant = Plant::from_state(model, PlantConfig::default(), sc.initial);
    (model, sc, plant)
}

#[test]
fn start_up_configures_and_verifies_every_servo() {
    let (_, _, plant) = setup();
    let c = HilConfig::default();
    let (bus, _p, mut m) = hil::build(&c, plant);
    let r = m.start().expect("start-up");
    for s in &bus.borrow().servos {
        assert_eq!(s.byte(ct::RETURN_DELAY_TIME), 0);
        assert_eq!(s.byte(ct::STATUS_RETURN_LEVEL), 1);
        assert!(s.wheel_mode());
        assert_eq!(s.u16_at(ct::MAX_TORQUE), 1023);
        assert_eq!(s.u16_at(ct::TORQUE_LIMIT), 1023);
        assert_eq!(s.byte(ct::ALARM_SHUTDOWN), 0x24);
        assert_eq!(s.byte(ct::TORQUE_ENABLE), 1);
        assert_eq!(s.u16_at(ct::MOVING_SPEED), 0);
    }
    // RDT (1) + CW/CCW (4) + SRL (1) + Alarm LED (1) = 7 bytes; Max Torque and the
    // shutdown mask already had the values.
    assert!(r.eeprom_bytes_written.iter().all(|&b| b == 7), "{r:?}");
    assert!(r.voltage.iter().all(|&v| v == 148));
    // Started again (a reboot): nothing left to write.
    let r2 = m.start().expect("second start-up");
    assert_eq!(r2.eeprom_bytes_written, [0; 6]);
    assert!(
        r2.duration_us < r.duration_us / 5,
        "{} vs {}",
        r2.duration_us,
        r.duration_us
    );
}

#[test]
fn start_up_refuses_a_missing_servo_naming_it() {
    let (_, _, plant) = setup();
    let mut c = HilConfig::default();
    c.faults.servo = vec![ServoLinkFault::default(); 6];
    c.faults.servo[3].deaf = true;
    let (bus, _p, mut m) = hil::build(&c, plant);
    let t0 = bus_now(&bus);
    let e = m.start().unwrap_err();
    assert_eq!(e.id, 4);
    assert_eq!(e.fault, StartupFault::Missing);
    // Silence may be noise: it was looked for three times, a pause apart.
    let pause = BusConfig::default().startup.retry_pause_us as u64 * 1000;
    assert!(bus_now(&bus) - t0 >= 2 * pause);
}

fn bus_now(bus: &std::rc::Rc<std::cell::RefCell<brail_host_sim::link::SimBus>>) -> u64 {
    bus.borrow().now()
}

/// Starts the bus at `rate` byte errors for each seed, which must get through; returns how
/// many needed the sequence run more than once.
fn start_ups_through_noise(rate: f64, seeds: std::ops::RangeInclusive<u64>) -> u32 {
    let mut again = 0;
    for seed in seeds {
        let (_, _, plant) = setup();
        let c = HilConfig {
            faults: LinkFaults::byte_errors(rate, seed),
            ..Default::default()
        };
        let (_bus, _p, mut m) = hil::build(&c, plant);
        let r = m.start().unwrap_or_else(|e| panic!("seed {seed}: {e:?}"));
        again += (r.attempts > 1) as u32;
    }
    again
}

/// At a byte error rate of 1e-3 (about one corrupted byte in each start-up's thousand) every
/// start-up gets through: each transaction is retried, and a run that still fails in a way
/// noise can cause is run again after the servos' inter-byte timeout.
#[test]
fn start_up_gets_through_a_noisy_line() {
    let again = start_ups_through_noise(1e-3, 1..=20);
    assert!(
        again > 0,
        "no seed needed a second run: the retry is not exercised"
    );
}

/// At 2e-3 a corrupted LEN sometimes makes a WRITE arrive with an extra byte, which the
/// servo refuses with RANGE (docs/bus.md §4, *The LEN + 1 alias*; seed 16 does): that refusal
/// is noise too, and is retried.
#[test]
fn start_up_gets_through_a_write_noise_lengthened() {
    start_ups_through_noise(2e-3, 1..=30);
}

#[test]
fn start_up_refuses_a_foreign_model() {
    let (_, _, plant) = setup();
    let c = HilConfig::default();
    let (bus, _p, mut m) = hil::build(&c, plant);
    bus.borrow_mut().servos[1].poke(ct::MODEL_NUMBER, 28); // an RX-28
    let e = m.start().unwrap_err();
    assert_eq!((e.id, e.fault), (2, StartupFault::WrongModel { model: 28 }));
}

#[test]
fn start_up_refuses_a_locked_servo() {
    let (_, _, plant) = setup();
    let c = HilConfig::default();
    let (bus, _p, mut m) = hil::build(&c, plant);
    bus.borrow_mut().servos[2].poke(ct::LOCK, 1);
    let e = m.start().unwrap_err();
    assert_eq!(e.id, 3);
    assert!(
        matches!(e.fault, StartupFault::Rejected(err) if err.contains(brail_protocol::StatusError::RANGE))
    );
}

#[test]
fn start_up_detects_a_misconfiguration_by_read_back() {
    // Locked and already at Status Return Level 1: the EEPROM writes are refused without a
    // reply, and only the read-back finds out.
    let (_, _, plant) = setup();
    let c = HilConfig::default();
    let (bus, _p, mut m) = hil::build(&c, plant);
    {
        let mut b = bus.borrow_mut();
        b.servos[4].poke(ct::STATUS_RETURN_LEVEL, 1);
        b.servos[4].poke(ct::LOCK, 1);
    }
    let e = m.start().unwrap_err();
    assert_eq!(e.id, 5);
    assert_eq!(
        e.fault,
        StartupFault::Misconfigured {
            address: ct::RETURN_DELAY_TIME,
            expected: 0,
            found: 250
        }
    );
}

#[test]
fn start_up_recovers_a_servo_at_status_return_level_0() {
    let (_, _, plant) = setup();
    let c = HilConfig::default();
    let (bus, _p, mut m) = hil::build(&c, plant);
    bus.borrow_mut().servos[0].poke(ct::STATUS_RETURN_LEVEL, 0);
    m.start().expect("start-up");
    assert_eq!(bus.borrow().servos[0].byte(ct::STATUS_RETURN_LEVEL), 1);
}

fn started(
    c: &HilConfig,
) -> (
    std::rc::Rc<std::cell::RefCell<brail_host_sim::link::SimBus>>,
    hil::SimMaster,
) {
    let (_, _, plant) = setup();
    let (bus, _p, mut m) = hil::build(c, plant);
    m.start().expect("start-up");
    (bus, m)
}

#[test]
fn every_period_reads_six_servos_and_sync_writes_the_commands_within_budget() {
    for voltage in [VoltageRead::Extended, VoltageRead::RoundRobin] {
        let mut c = HilConfig::default();
        c.bus.period.voltage = voltage;
        let (bus, mut m) = started(&c);
        let mut worst = 0u64;
        for k in 0..12u16 {
            let t0 = bus.borrow().now();
            let r = m.read_feedback();
            assert!(r.feedback.iter().all(|f| f.is_some()));
            let cmd = [k, 1024 + k, 0, 0, 5, 6];
            m.write_commands(&cmd).unwrap();
            worst = worst.max(bus.borrow().now() - t0);
            bus.borrow_mut().advance_to(t0 + 10_000_000);
            for (s, &v) in bus.borrow().servos.iter().zip(&cmd) {
                assert_eq!(s.u16_at(ct::MOVING_SPEED), v);
            }
            // The feedback is exactly what the servos hold (position and speed: the robot is
            // held; the load follows the commands).
            for (f, s) in r.feedback.iter().zip(&bus.borrow().servos) {
                assert_eq!(f.unwrap().0[..4], s.table()[36..40]);
            }
        }
        let wire = hil::wire_min_us(&c) * 1000.0;
        assert!(
            (worst as f64) <= 1.1 * wire,
            "{voltage:?}: {worst} ns vs wire {wire}"
        );
        let r = m.read_feedback();
        assert!(
            r.voltage.iter().all(|v| *v == Some(148)),
            "{voltage:?}: {:?}",
            r.voltage
        );
    }
}

/// A started master on a line that flips a bit in 0.3 % of the bytes (after start-up).
fn started_on_a_noisy_line() -> (
    std::rc::Rc<std::cell::RefCell<brail_host_sim::link::SimBus>>,
    hil::SimMaster,
) {
    let (bus, m) = started(&HilConfig::default());
    bus.borrow_mut()
        .set_faults(LinkFaults::byte_errors(0.003, 3));
    (bus, m)
}

#[test]
fn retries_cure_byte_errors() {
    let (bus, mut m) = started_on_a_noisy_line();
    let mut got = 0;
    for _ in 0..300 {
        let t0 = bus.borrow().now();
        let r = m.read_feedback();
        got += r.feedback.iter().filter(|f| f.is_some()).count();
        // Never garbage: position and speed are what the servo holds (robot held).
        for (f, s) in r.feedback.iter().zip(&bus.borrow().servos) {
            if let Some(f) = f {
                assert_eq!(f.0[..4], s.table()[36..40]);
            }
        }
        m.write_commands(&[0; 6]).unwrap();
        bus.borrow_mut().advance_to(t0 + 10_000_000);
    }
    let r = *m.report();
    let retries: u32 = r.errors.iter().map(|e| e.retries as u32).sum();
    let failed: u32 = r
        .errors
        .iter()
        .map(|e| (e.corrupt + e.rejected + e.timeouts) as u32)
        .sum();
    assert!(retries > 30, "{r:?}");
    assert!(failed >= retries);
    assert!(got >= 1764, "{got} of 1800 readings: {r:?}");
    assert!(r.fault.is_none());
}

/// Each READ goes out as soon as the previous reply is in (docs/firmware.md §10, round 14),
/// but a failed READ is retried before the next servo's: on a noisy line the READs of a
/// period still go to the servos in the configuration's order, each servo's retries
/// together (as the servos decoded them: a request the line corrupted is not counted).
#[test]
fn retries_come_before_the_next_servos_read() {
    use brail_protocol::decoder::{Decoder, Event, Mode};
    use brail_protocol::Instruction;
    let (bus, mut m) = started_on_a_noisy_line();
    let ids = HilConfig::default().bus.ids;
    let mut retried = 0;
    for _ in 0..300 {
        let t0 = bus.borrow().now();
        bus.borrow_mut().tap = Some(Vec::new());
        m.read_feedback();
        m.write_commands(&[0; 6]).unwrap();
        bus.borrow_mut().advance_to(t0 + 10_000_000);
        let tap = bus.borrow_mut().tap.take().unwrap_or_default();
        // The master's bytes as the servos decoded them (a corrupted request is not a READ).
        let mut reads = Vec::new();
        let mut d = Decoder::<64>::new(Mode::Instruction);
        for &(at, from_master, b) in &tap {
            if from_master {
                if let Some(Ok(Event::Instruction(p))) = d.push(b, (at / 1000) as u32) {
                    if matches!(p.instruction, Instruction::Read { .. }) {
                        reads.push(ids.iter().position(|&id| id == p.id).expect("a known ID"));
                    }
                }
            }
        }
        assert!(reads.windows(2).all(|w| w[0] <= w[1]), "{reads:?}");
        retried += reads.windows(2).filter(|w| w[0] == w[1]).count();
    }
    assert!(retried > 10, "READs retried in place: {retried}");
}

#[test]
fn a_servo_falling_silent_is_timed_out_and_after_three_periods_torque_goes_off() {
    let c = HilConfig::default();
    let (bus, mut m) = started(&c);
    let mut faults = LinkFaults {
        servo: vec![ServoLinkFault::default(); 6],
        ..Default::default()
    };
    faults.servo[2].mute = true;
    bus.borrow_mut().set_faults(faults);
    for k in 0..3 {
        let t0 = bus.borrow().now();
        let r = m.read_feedback();
        assert!(r.feedback[2].is_none());
        assert!(r
            .feedback
            .iter()
            .enumerate()
            .all(|(i, f)| i == 2 || f.is_some()));
        assert_eq!(r.errors[2].consecutive_silent, k + 1);
        if k < 2 {
            assert!(r.fault.is_none());
            m.write_commands(&[100; 6]).unwrap();
        } else {
            assert_eq!(
                r.fault,
                Some(BusFault::ServoSilent {
                    id: 3,
                    periods: 3,
                    at_period: 2
                })
            );
        }
        // Two attempts per period, each a timeout.
        assert_eq!(r.errors[2].timeouts, 2 * (k as u16 + 1));
        // Still inside the period.
        assert!(bus.borrow().now() - t0 < 3_000_000);
        bus.borrow_mut().advance_to(t0 + 10_000_000);
    }
    for s in &bus.borrow().servos {
        assert_eq!(
            s.byte(ct::TORQUE_ENABLE),
            0,
            "broadcast torque-off reached ID {}",
            s.id()
        );
    }
    // While faulted no Moving Speed goes out.
    m.write_commands(&[700; 6]).unwrap();
    let now = bus.borrow().now();
    bus.borrow_mut().advance_to(now + 1_000_000);
    assert!(bus
        .borrow()
        .servos
        .iter()
        .all(|s| s.u16_at(ct::MOVING_SPEED) == 100));
}

#[test]
fn a_late_servo_is_a_timeout_not_garbage() {
    let c = HilConfig::default();
    let (bus, mut m) = started(&c);
    let mut faults = LinkFaults {
        servo: vec![ServoLinkFault::default(); 6],
        ..Default::default()
    };
    faults.servo[0].extra_delay_ns = 400_000;
    bus.borrow_mut().set_faults(faults);
    let t0 = bus.borrow().now();
    let r = m.read_feedback();
    assert!(r.feedback[0].is_none());
    assert!(r.errors[0].timeouts >= 1);
    for (f, s) in r.feedback.iter().zip(&bus.borrow().servos).skip(1) {
        assert_eq!(f.unwrap().0[..4], s.table()[36..40]);
    }
    m.write_commands(&[0; 6]).unwrap();
    bus.borrow_mut().advance_to(t0 + 10_000_000);
}

#[test]
fn the_loop_closes_over_bytes_holding_the_posture() {
    let (model, sc, plant) = setup();
    let c = HilConfig {
        duration_s: 1.0,
        ..Default::default()
    };
    let mut ctl = HoldOverBus::new(model, sc.gait.initial_posture, c.actuator.rating);
    let r = hil::run(&c, &sc, plant, &mut ctl).unwrap();
    let s = &r.jump.summary;
    assert!(!s.outcome.contains("fell"), "{}", s.outcome);
    let final_theta = s.state_final.theta;
    for j in 0..3 {
        assert!(
            (final_theta[j + 1] - sc.gait.initial_posture[j]).abs() < 0.02,
            "{final_theta:?}"
        );
    }
    assert_eq!(r.bus.periods, 100);
    assert_eq!(r.bus.timeouts + r.bus.checksum_errors, 0);
    assert!(
        r.bus.mean_bus_time_us <= 1.1 * r.bus.wire_min_us,
        "{:?}",
        r.bus
    );
    // The joint angles the controller read equal the plant's to within a tick.
    let (th, _) = ctl.joints();
    for j in 0..3 {
        assert!(
            (th[j] - final_theta[j + 1]).abs() < 0.01,
            "{th:?} vs {final_theta:?}"
        );
    }
}

#[test]
fn second_start_up_is_fast() {
    let (_, _, plant) = setup();
    let c = HilConfig::default();
    let (_bus, _p, mut m) = hil::build(&c, plant);
    let a = m.start().unwrap();
    let b = m.start().unwrap();
    assert!(b.eeprom_bytes_written == [0; 6]);
    assert!(
        b.duration_us < 20_000,
        "{} µs (first {} µs)",
        b.duration_us,
        a.duration_us
    );
}

/// The reason the ideal stand-in does not land over the bus: law (20) held for 10 ms (the
/// 100 Hz period) falls even with no bus, no saturation and no actuator, while the same law
/// every plant step lands (docs/bus.md, *Findings*).
#[test]
fn the_ideal_law_at_100_hz_falls_without_any_bus() {
    let (model, sc, _) = setup();
    let run = |hold: usize| {
        let mut plant = Plant::from_state(model, PlantConfig::default(), sc.initial);
        let ctl = brail_host_sim::ideal::IdealController {
            model,
            gait: sc.gait,
        };
        let mut u = [0.0; 3];
        for i in 0..10_000 {
            if i % hold == 0 {
                u = ctl.torques(&plant).0;
            }
            plant.step(u);
            if plant.stopped() {
                break;
            }
        }
        plant.stopped()
    };
    assert!(!run(1), "every step: lands (the ideal controller)");
    assert!(run(100), "held 10 ms: falls");
}

/// The product loop's `read_readings` is `read_feedback`'s registers (the same READs, the
/// same period count), over the same wire with byte errors on it: two masters side by side
/// see the same bytes, so the same readings each period.
#[test]
fn read_readings_is_read_feedbacks_registers() {
    let mut c = HilConfig::default();
    c.bus.period.voltage = VoltageRead::RoundRobin;
    let (bus_a, mut a) = started(&c);
    let (bus_b, mut b) = started(&c);
    c.faults = LinkFaults::byte_errors(0.003, 7);
    bus_a.borrow_mut().set_faults(c.faults.clone());
    bus_b.borrow_mut().set_faults(c.faults.clone());
    let mut some = 0;
    for _ in 0..60 {
        let (ta, tb) = (bus_a.borrow().now(), bus_b.borrow().now());
        let report = a.read_feedback();
        let readings = b.read_readings();
        assert_eq!(report.servo_readings(), readings);
        assert_eq!(a.report().period, b.report().period);
        some += readings.feedback.iter().filter(|f| f.is_some()).count();
        bus_a.borrow_mut().advance_to(ta + 10_000_000);
        bus_b.borrow_mut().advance_to(tb + 10_000_000);
    }
    assert!(some > 300, "{some}");
}
