extern crate std;

use super::*;
use crate::io::{Command, ServoFeedback, ServoReadings};
use crate::joints::CALIBRATION;
use crate::supervisor::WarningFlags;
use crate::telemetry;
use brail_protocol::units;
use proptest::prelude::*;

fn firmware() -> Firmware {
    Firmware::new(
        FirmwareConfig::default(),
        &Params::table_i(),
        Gait::table_ii(),
    )
}

/// Registers of a robot standing still on `theta`, supply `volts`.
fn registers(theta: [f32; 3], volts: f32) -> ServoReadings {
    let mut r = ServoReadings::default();
    for (i, cal) in CALIBRATION.iter().enumerate() {
        r.feedback[i] = Some(ServoFeedback {
            present_position: cal.position_register(theta[cal.joint.index()]),
            present_speed: 0,
            present_load: 0,
        });
        r.voltage[i] = Some(units::voltage_to_register(volts));
    }
    r
}

fn at(time_us: u32, servos: ServoReadings, command: Command) -> PeriodInput {
    PeriodInput {
        time_us,
        servos,
        command,
    }
}

const POSTURE: [f32; 3] = [2.3638, -1.5217, 1.5286];

#[test]
fn stands_up_holds_gravity_and_starts_the_jump_on_command() {
    let mut fw = firmware();
    let regs = registers(POSTURE, 18.0);
    let out = fw.period(&at(0, regs, Command::None));
    assert_eq!(fw.phase(), Phase::Idle);
    assert_eq!(out.actuator.torque, TorqueRequest::Disable);
    assert_eq!(out.actuator.moving_speed, [0; 6]);
    assert_eq!(out.actuator.ids, [1, 2, 3, 4, 5, 6]);
    let out = fw.period(&at(10_000, regs, Command::StandUp));
    assert_eq!(fw.phase(), Phase::Ready);
    assert_eq!(out.actuator.torque, TorqueRequest::Enable);
    // Holding the posture against gravity: the torques are G_s rows 2–4 (to the quantisation
    // of the posture), split on two servos with opposite signs.
    let m = Model::<f32>::new(&Params::table_i());
    let g = m.stance_gravity(&Configuration::new(&[
        0.0, POSTURE[0], POSTURE[1], POSTURE[2],
    ]));
    let rec = out.telemetry;
    for j in 0..3 {
        assert!(
            (rec.torque_commanded[j] - g[j + 1]).abs() < 0.05 + 0.03 * g[j + 1].abs(),
            "{j}: {} vs {}",
            rec.torque_commanded[j],
            g[j + 1]
        );
    }
    assert_ne!(
        out.actuator.moving_speed[0] & 0x400,
        out.actuator.moving_speed[1] & 0x400
    );
    let out = fw.period(&at(20_000, regs, Command::Jump));
    assert_eq!(fw.phase(), Phase::Takeoff);
    assert_eq!(out.telemetry.phase, Phase::Takeoff);
    assert_eq!(out.telemetry.mode, ContactMode::HeelDown);
}

#[test]
fn the_commands_compensate_the_supply_voltage() {
    let mut a = firmware();
    let mut b = firmware();
    a.period(&at(0, registers(POSTURE, 18.0), Command::StandUp));
    b.period(&at(0, registers(POSTURE, 15.0), Command::StandUp));
    let oa = a.period(&at(10_000, registers(POSTURE, 18.0), Command::None));
    let ob = b.period(&at(10_000, registers(POSTURE, 15.0), Command::None));
    for i in 0..6 {
        let fa = units::wheel_command_to_fraction(oa.actuator.moving_speed[i]).abs();
        let fb = units::wheel_command_to_fraction(ob.actuator.moving_speed[i]).abs();
        if fa > 0.02 {
            assert!((fb / fa - 18.0 / 15.0).abs() < 0.05, "servo {i}: {fa} {fb}");
        }
    }
}

#[test]
fn an_overrun_turns_the_torque_off() {
    let mut fw = firmware();
    let regs = registers(POSTURE, 18.0);
    fw.period(&at(0, regs, Command::StandUp));
    fw.period(&at(10_000, regs, Command::None));
    let out = fw.period(&at(26_000, regs, Command::None));
    assert!(out.faults.contains(FaultFlags::OVERRUN));
    assert_eq!(out.actuator.torque, TorqueRequest::Disable);
    assert_eq!(out.actuator.moving_speed, [0; 6]);
    assert_eq!(fw.phase(), Phase::Fault);
}

#[test]
fn a_clock_that_stops_or_runs_backward_is_a_fault() {
    for bad in [10_000u32, 5_000] {
        let mut fw = firmware();
        let regs = registers(POSTURE, 18.0);
        fw.period(&at(0, regs, Command::StandUp));
        fw.period(&at(10_000, regs, Command::None));
        let out = fw.period(&at(bad, regs, Command::None));
        assert!(out.faults.contains(FaultFlags::CLOCK), "{bad}");
        assert_eq!(out.actuator.torque, TorqueRequest::Disable);
    }
}

#[test]
fn a_servo_silent_for_three_periods_turns_the_torque_off() {
    let mut fw = firmware();
    let mut regs = registers(POSTURE, 18.0);
    fw.period(&at(0, regs, Command::StandUp));
    regs.feedback[2] = None;
    let mut phases = [Phase::Idle; 3];
    for (k, p) in phases.iter_mut().enumerate() {
        let out = fw.period(&at(10_000 * (k as u32 + 1), regs, Command::None));
        assert!(out.telemetry.warnings.contains(WarningFlags(0x20).0));
        *p = fw.phase();
    }
    assert_eq!(phases, [Phase::Ready, Phase::Ready, Phase::Fault]);
    assert!(fw.faults().contains(FaultFlags::SERVO_MISSING));
}

#[test]
fn leaving_the_envelope_turns_the_torque_off_and_clear_faults_returns_to_idle() {
    let mut fw = firmware();
    fw.period(&at(0, registers(POSTURE, 18.0), Command::StandUp));
    let out = fw.period(&at(
        10_000,
        registers([2.3638, -0.1, 1.5286], 18.0),
        Command::None,
    ));
    assert!(out.faults.contains(FaultFlags::ENVELOPE));
    assert_eq!(out.actuator.torque, TorqueRequest::Disable);
    fw.period(&at(20_000, registers(POSTURE, 18.0), Command::ClearFaults));
    assert_eq!(fw.phase(), Phase::Idle);
    assert!(fw.faults().is_empty());
}

#[test]
fn a_gait_with_nan_cannot_be_stood_up() {
    let mut gait = Gait::<f32>::table_ii();
    gait.flight.coeffs[1][3] = f32::NAN;
    let mut fw = Firmware::new(FirmwareConfig::default(), &Params::table_i(), gait);
    let out = fw.period(&at(0, registers(POSTURE, 18.0), Command::StandUp));
    assert!(out.faults.contains(FaultFlags::GAIT_INVALID));
    assert_eq!(out.actuator.torque, TorqueRequest::Disable);
}

#[test]
fn a_voltage_out_of_range_is_a_fault() {
    let mut fw = firmware();
    fw.period(&at(0, registers(POSTURE, 18.0), Command::StandUp));
    let out = fw.period(&at(10_000, registers(POSTURE, 25.0), Command::None));
    assert!(out.faults.contains(FaultFlags::VOLTAGE));
}

/// A servo interface in memory that records what it was sent.
struct Memory {
    readings: ServoReadings,
    sent: Option<ActuatorCommand>,
}

impl ServoInterface for Memory {
    type Error = ();
    fn read(&mut self, ids: &[u8; 6]) -> ServoReadings {
        assert_eq!(ids, &[1, 2, 3, 4, 5, 6]);
        self.readings
    }
    fn write(&mut self, command: &ActuatorCommand) -> Result<(), ()> {
        self.sent = Some(*command);
        Ok(())
    }
}

#[test]
fn run_period_reads_computes_and_writes_through_the_trait() {
    let mut fw = firmware();
    let mut io = Memory {
        readings: registers(POSTURE, 18.0),
        sent: None,
    };
    let (out, written) = fw.run_period(&mut io, 0, Command::StandUp);
    assert!(written.is_ok());
    assert_eq!(io.sent, Some(out.actuator));
    assert_eq!(out.actuator.torque, TorqueRequest::Enable);
    let rec = telemetry::decode(&out.telemetry.to_bytes()).unwrap();
    assert_eq!(rec.phase, Phase::Ready);
}

#[test]
fn the_sampled_gains_are_the_pole_matched_ones_by_default() {
    let fw = firmware();
    let g = fw.gains();
    assert!((g[1].kp - 126.3).abs() < 0.2 && (g[1].kd - 95.65).abs() < 0.1);
    let cont = Firmware::new(
        FirmwareConfig {
            gain_mapping: GainMapping::Continuous,
            ..Default::default()
        },
        &Params::table_i(),
        Gait::table_ii(),
    );
    assert_eq!(
        cont.gains()[1],
        Gains {
            kp: 400.0,
            kd: 300.0
        }
    );
}

fn feedback() -> impl Strategy<Value = Option<ServoFeedback>> {
    proptest::option::weighted(
        0.9,
        (any::<u16>(), any::<u16>(), any::<u16>()).prop_map(|(p, s, l)| ServoFeedback {
            present_position: p,
            present_speed: s,
            present_load: l,
        }),
    )
}

fn command() -> impl Strategy<Value = Command> {
    prop_oneof![
        6 => Just(Command::None),
        1 => Just(Command::StandUp),
        1 => Just(Command::Jump),
        1 => Just(Command::Stop),
        1 => Just(Command::ClearFaults),
    ]
}

fn period_input() -> impl Strategy<Value = (u32, ServoReadings, Command)> {
    (
        prop_oneof![8 => 9_000u32..11_000, 1 => any::<u32>()],
        proptest::array::uniform6(feedback()),
        proptest::array::uniform6(proptest::option::of(any::<u8>())),
        proptest::array::uniform6(prop_oneof![4 => 0u16..3_000, 1 => any::<u16>()]),
        command(),
    )
        .prop_map(|(dt, feedback, voltage, request_us, c)| {
            let servos = ServoReadings {
                feedback,
                voltage,
                request_us,
            };
            (dt, servos, c)
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, .. ProptestConfig::default() })]

    /// Whatever the registers, the clock and the commands: no panic, valid register values,
    /// torque off whenever a fault is latched, a telemetry record that decodes.
    #[test]
    fn period_never_panics_on_any_register_values(
        steps in proptest::collection::vec(period_input(), 1..40),
        start in any::<u32>(),
    ) {
        let mut fw = firmware();
        let mut t = start;
        for (dt, servos, command) in steps {
            t = t.wrapping_add(dt);
            let out = fw.period(&PeriodInput { time_us: t, servos, command });
            for v in out.actuator.moving_speed {
                prop_assert!(v <= 2047);
            }
            if !out.faults.is_empty() || out.actuator.torque == TorqueRequest::Disable {
                prop_assert_eq!(out.actuator.moving_speed, [0; 6]);
            }
            if !out.faults.is_empty() {
                prop_assert_eq!(out.actuator.torque, TorqueRequest::Disable);
            }
            let bytes = out.telemetry.to_bytes();
            prop_assert!(telemetry::decode(&bytes).is_ok());
        }
    }

    /// Standing registers near the posture with small noise keep a standing robot out of
    /// faults (the property test above must not pass only by faulting at once).
    #[test]
    fn noisy_standing_registers_do_not_fault(noise in proptest::collection::vec(proptest::array::uniform3(-0.004f32..0.004), 20)) {
        let mut fw = firmware();
        let mut t = 0u32;
        fw.period(&at(t, registers(POSTURE, 18.0), Command::StandUp));
        for n in noise {
            t += 10_000;
            let p = [POSTURE[0] + n[0], POSTURE[1] + n[1], POSTURE[2] + n[2]];
            let out = fw.period(&at(t, registers(p, 18.0), Command::None));
            prop_assert!(out.faults.is_empty(), "{:?}", out.faults);
            prop_assert_eq!(out.actuator.torque, TorqueRequest::Enable);
        }
    }
}

/// A liftoff the observer has not seen yet is not a landing: with the registers frozen on the
/// crouch after the switch to the flight gait, the phase leaves Flight only once the observer
/// has left the stance or at the schedule's fallback (`touchdown_start` +
/// `touchdown_fallback`), never while the observer is still waiting for the liftoff.
#[test]
fn an_unseen_liftoff_is_not_a_touchdown() {
    // Rates from the speed registers only (0 here) and no sample-time correction (each
    // request reached its servo a register age after the period's start), so nothing moves
    // in the firmware's view and the observer cannot see a liftoff.
    let mut config = FirmwareConfig::default();
    config.sensing.rate_source = joints::RateSource::Register;
    let mut fw = Firmware::new(config, &Params::table_i(), Gait::table_ii());
    let mut regs = registers(POSTURE, 18.0);
    regs.request_us = [joints::REGISTER_AGE_US as u16; SERVO_COUNT];
    fw.period(&at(0, regs, Command::StandUp));
    fw.period(&at(10_000, regs, Command::Jump));
    assert_eq!(fw.phase(), Phase::Takeoff);
    let mut t = 20_000;
    while fw.phase() == Phase::Takeoff && t < 1_000_000 {
        fw.period(&at(t, regs, Command::None));
        t += 10_000;
    }
    assert_eq!(fw.phase(), Phase::Flight, "faults {:?}", fw.faults());
    let flight_from = t;
    let fallback_us = ((fw.gait().touchdown_start - fw.gait().takeoff_end
        + fw.config.supervisor.touchdown_fallback)
        * 1e6) as u32;
    let mut waited = 0;
    while fw.phase() == Phase::Flight && t < flight_from + 2 * fallback_us {
        let pending = fw.observer().liftoff_pending;
        waited += pending as u32;
        fw.period(&at(t, regs, Command::None));
        if fw.phase() != Phase::Flight && pending {
            assert!(
                t - flight_from + 20_000 >= fallback_us,
                "left Flight for {:?} {} µs into it with the liftoff pending",
                fw.phase(),
                t - flight_from
            );
        }
        t += 10_000;
    }
    assert_eq!(fw.phase(), Phase::Touchdown);
    assert!(
        waited > 0,
        "the observer waited for the liftoff at least one period"
    );
}

/// The lag's end acceleration: for a = τ (any affine map gives the same), a torque moving from
/// τ0 toward u as τ(t) = u + (τ0 − u) e^(−t/T), the end value from the start value and the
/// period's mean, for the default lag, a slow one and none.
#[test]
fn the_end_acceleration_follows_the_lag_from_the_start_and_the_mean() {
    for tau in [0.004f32, 0.02, 0.0] {
        let lag = ActuatorLag::new(tau, 0.01);
        let (t0, u) = (-1.5f64, 4.0f64);
        let at = |t: f64| {
            if tau > 0.0 {
                u + (t0 - u) * (-t / tau as f64).exp()
            } else {
                u
            }
        };
        let n = 10_000;
        let mean = (0..n)
            .map(|k| at((k as f64 + 0.5) * 0.01 / n as f64))
            .sum::<f64>()
            / n as f64;
        let end = lag.end_acceleration(t0 as f32, mean as f32) as f64;
        assert!(
            (end - at(0.01)).abs() < 1e-5,
            "τ = {tau}: {end} vs {}",
            at(0.01)
        );
    }
}

/// The lag's step over a period of the clock's length: near the nominal period by its
/// polynomial, within 2 ulp of 1 − e^(−dt/τ) in f64; out to T ± 8 ms by its eighth power,
/// within 8 ulp (three squarings, and the cancellation in 1 − e at the short end); the
/// nominal period's own step; libm's farther out (where neither would hold: it fails there
/// if taken).
#[test]
fn the_lag_step_near_the_period_is_the_exponential() {
    let (tau, period) = (0.004f32, 0.01f32);
    let lag = ActuatorLag::new(tau, period);
    assert_eq!(lag.step_over(period), lag.step);
    let mut worst = [0.0f64; 2];
    for k in -800i32..=800 {
        let dt = period + k as f32 * 1e-5; // ±8 ms, |δ| ≤ 2
        let exact = 1.0 - (-(dt as f64) / tau as f64).exp();
        let got = lag.step_over(dt) as f64;
        let ulps = (got - exact).abs() / (f32::EPSILON as f64 * exact);
        let near = k.abs() <= 100; // ±1 ms, |δ| ≤ 1/4
        let w = &mut worst[usize::from(!near)];
        *w = w.max(ulps);
        assert!(
            ulps <= if near { 2.0 } else { 8.0 },
            "dt = {dt}: {got} vs {exact}"
        );
    }
    std::eprintln!(
        "lag step: worst {:.2} ulp near T, {:.2} ulp out to ±8 ms",
        worst[0],
        worst[1]
    );
    for dt in [0.0f32, 0.0015, 0.0185, 0.03] {
        assert_eq!(lag.step_over(dt), lag_step(tau, dt), "dt = {dt}");
    }
    assert_eq!(ActuatorLag::new(0.0, period).step_over(0.0123), 1.0);
}

#[test]
fn period_sending_hands_over_the_periods_commands_once_before_the_prediction() {
    // The synthetic jump (stand-up, Ready, takeoff, flight, touchdown, standing): every
    // period's commands reach `send` once, as the output has them, and the firmware that
    // sends them goes on exactly as the one that does not.
    let mut fw = crate::app::product_firmware();
    let mut plain = fw.clone();
    let mut phases = std::vec::Vec::new();
    for k in 1..=700u16 {
        let input = crate::synthetic::input(&fw, k);
        let mut sent = std::vec::Vec::new();
        let out = fw.period_sending(&input, |a| sent.push(*a));
        assert_eq!(sent, [out.actuator], "period {k}");
        assert_eq!(plain.period(&input), out, "period {k}");
        if phases.last() != Some(&fw.phase()) {
            phases.push(fw.phase());
        }
    }
    assert!(
        phases.contains(&Phase::Flight) && phases.contains(&Phase::Standing),
        "the jump ran: {phases:?}"
    );
}
