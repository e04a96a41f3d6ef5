//! Six simulated RX-64 servos in memory, between the plant and the firmware: what the
//! registers of a real one would read for the plant's joint state, and the torque it would
//! give for a wheel-mode command. Not the bus emulator (host-sim's `servo` module speaks the
//! protocol); this is the direct in-memory servo interface the SIL loop closes through.
//!
//! * Present Position: the joint angle through the servo's true mounting (the firmware's
//!   calibration plus a sub-tick mounting error), rounded to the 300°/1023 tick, 0–1023.
//! * Present Speed: the joint rate in 0.111 rpm units, saturated at 1023 (11.9 rad/s).
//! * Present Load: the servo's output torque as 1/1023 of the stall torque.
//! * Present Voltage: the supply, 0.1 V.
//! * Output torque: the command's fraction × the stall torque at the supply voltage, through
//!   a first-order lag (Section VI-C: 2–6 ms). Optionally a DC-motor back-EMF limit
//!   (torque falls linearly to 0 at the no-load speed); off by default.

use crate::plant::PlantState;
use brail_firmware::io::{
    ActuatorCommand, ServoFeedback, ServoInterface, ServoReadings, TorqueRequest,
};
use brail_firmware::joints::{ServoCalibration, CALIBRATION, JOINT_COUNT, SERVO_COUNT};
use brail_protocol::units;

/// How the simulated servos are built and powered.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ServoModel {
    /// How each servo is really mounted (by default what the firmware believes).
    pub calibration: [ServoCalibration; SERVO_COUNT],
    /// The true position of each servo's centre relative to its calibration, in ticks (a
    /// sub-tick assembly error; ±0.5 makes the two legs quantise differently).
    pub mount_error_ticks: [f64; SERVO_COUNT],
    /// Supply voltage, V.
    pub supply_voltage: f64,
    /// Stall torque per volt, N·m/V (6.4 N·m at 18 V).
    pub stall_per_volt: f64,
    /// First-order torque time constant, s (default 4 ms).
    pub time_constant: f64,
    /// No-load speed per volt of the output shaft, rad/s per V, for the back-EMF limit
    /// (the RX-64 manual: 63.7 rpm at 18 V = 0.371 rad/s/V); `None` = no back-EMF.
    pub no_load_speed_per_volt: Option<f64>,
    /// Time from the start of a period to the command taking effect, s: on the robot the six
    /// READs and the SYNC_WRITE go over the wire first (docs/bus.md).
    pub command_latency_s: f64,
    /// When each servo's registers are sampled, s after the start of the period (calibration
    /// order): its last 1 ms register refresh (`servo::CONTROL_TICK_S`, at the servo's
    /// `mounting::TICK_PHASE_S`) before its READ is answered, as the emulated servos answer
    /// on the byte-level bus. Negative: in the previous period's last millisecond.
    pub sample_offsets_s: [f64; SERVO_COUNT],
    /// When the last READ reply is in, s after the start of the period: the firmware's
    /// period runs then.
    pub reads_done_s: f64,
}

impl Default for ServoModel {
    fn default() -> Self {
        // The bus timing of the byte-level loop's defaults (1 Mbit/s, Return Delay Time 0).
        let bus = crate::hil::HilConfig::default();
        let reads = crate::hil::read_reply_times_us(&bus);
        ServoModel {
            calibration: CALIBRATION,
            mount_error_ticks: crate::servo::mounting::MOUNT_ERROR_TICKS,
            supply_voltage: 18.0,
            stall_per_volt: 6.4 / 18.0,
            time_constant: 0.004,
            no_load_speed_per_volt: None,
            command_latency_s: crate::hil::command_latency_us(&bus) * 1e-6,
            sample_offsets_s: sample_offsets(&bus),
            reads_done_s: reads.iter().cloned().fold(0.0, f64::max) * 1e-6,
        }
    }
}

impl ServoModel {
    /// The same servos with their 1 ms ticks at `phase_s` (calibration order).
    pub fn with_tick_phases(self, phase_s: [f64; SERVO_COUNT]) -> Self {
        let bus = crate::hil::HilConfig {
            tick_phase_s: phase_s,
            ..Default::default()
        };
        ServoModel {
            sample_offsets_s: sample_offsets(&bus),
            ..self
        }
    }
}

/// Each servo's sample time in a period of the byte-level loop with `bus`'s timing: its last
/// register refresh before its READ is answered.
fn sample_offsets(bus: &crate::hil::HilConfig) -> [f64; SERVO_COUNT] {
    let reads = crate::hil::read_reply_times_us(bus);
    core::array::from_fn(|k| last_refresh(reads[k] * 1e-6, bus.tick_phase_s[k]))
}

/// The last register refresh at or before `t` (s after a period's start) of a servo whose
/// 1 ms tick falls `phase` after each millisecond (the period is a whole number of them).
fn last_refresh(t: f64, phase: f64) -> f64 {
    let tick = crate::servo::CONTROL_TICK_S;
    ((t - phase) / tick + 1e-9).floor() * tick + phase
}

/// The servos' state.
#[derive(Clone, Debug)]
pub struct SimServos {
    pub model: ServoModel,
    torque_enabled: bool,
    /// Latest wheel command per servo, as a signed fraction (servo frame).
    command: [f64; SERVO_COUNT],
    /// Output torque per servo (servo frame), N·m.
    output: [f64; SERVO_COUNT],
    /// The plant state each servo's registers were last sampled from.
    states: [Option<PlantState>; SERVO_COUNT],
    /// Start of the current period (plant time): commands take effect `command_latency_s`
    /// after it.
    period_start: Option<f64>,
    /// A command written but not yet in effect: (plant time it takes effect, command).
    pending: Option<(f64, ActuatorCommand)>,
    /// Writes received.
    pub writes: u64,
}

impl SimServos {
    pub fn new(model: ServoModel) -> Self {
        SimServos {
            model,
            torque_enabled: false,
            command: [0.0; SERVO_COUNT],
            output: [0.0; SERVO_COUNT],
            states: [None; SERVO_COUNT],
            period_start: None,
            pending: None,
            writes: 0,
        }
    }

    /// Samples every servo's registers from `state`, which starts a period.
    pub fn sample(&mut self, state: &PlantState) {
        self.start_period(state.t);
        self.states = [Some(*state); SERVO_COUNT];
    }

    /// A period starts at plant time `t`.
    pub fn start_period(&mut self, t: f64) {
        self.period_start = Some(t);
    }

    /// Samples the servos that have never been sampled (at the first period, a servo whose
    /// refresh falls before its period's start has no earlier sample).
    pub fn sample_unsampled(&mut self, state: &PlantState) {
        for s in self.states.iter_mut().filter(|s| s.is_none()) {
            *s = Some(*state);
        }
    }

    /// Samples servo `i`'s registers (calibration order) from `state`.
    pub fn sample_servo(&mut self, i: usize, state: &PlantState) {
        if let Some(s) = self.states.get_mut(i) {
            *s = Some(*state);
        }
    }

    fn stall(&self) -> f64 {
        (self.model.stall_per_volt * self.model.supply_voltage).max(0.0)
    }

    /// Present Position / Speed / Load of servo `i` for joint angle `theta` and rate `rate`.
    pub fn registers(&self, i: usize, theta: f64, rate: f64) -> ServoFeedback {
        let cal = &self.model.calibration[i];
        let sign = if cal.sign < 0 { -1.0 } else { 1.0 };
        let servo_angle = sign * (theta - cal.angle_at_center as f64)
            + units::position_to_rad(cal.center_ticks) as f64
            + self.model.mount_error_ticks[i] * units::RAD_PER_POSITION_TICK as f64;
        let stall = self.stall();
        let load = if stall > 0.0 {
            self.output[i] / stall
        } else {
            0.0
        };
        ServoFeedback {
            present_position: units::rad_to_position(servo_angle as f32),
            present_speed: units::rad_s_to_present_speed((sign * rate) as f32),
            present_load: units::fraction_to_load(load as f32),
        }
    }

    /// Advances the output torques over `dt` and returns the joint torques (θ2, θ3, θ4).
    pub fn step(&mut self, dt: f64, state: &PlantState) -> [f64; JOINT_COUNT] {
        if let Some((due, cmd)) = self.pending {
            if state.t >= due - 1e-9 {
                self.pending = None;
                self.apply(&cmd);
            }
        }
        let stall = self.stall();
        let k = if self.model.time_constant > 0.0 {
            1.0 - (-dt / self.model.time_constant).exp()
        } else {
            1.0
        };
        let mut joint = [0.0; JOINT_COUNT];
        for i in 0..SERVO_COUNT {
            let cal = &self.model.calibration[i];
            let sign = if cal.sign < 0 { -1.0 } else { 1.0 };
            let j = cal.joint.index();
            if !self.torque_enabled {
                // Torque Enable = 0: free-running, no torque.
                self.output[i] = 0.0;
                continue;
            }
            let mut target = self.command[i] * stall;
            if let Some(per_volt) = self.model.no_load_speed_per_volt {
                let w0 = per_volt * self.model.supply_voltage;
                if w0 > 0.0 {
                    let w = sign * state.theta_dot[j + 1];
                    target = (stall * (self.command[i] - w / w0)).clamp(-stall, stall);
                }
            }
            self.output[i] += k * (target - self.output[i]);
            joint[j] += sign * self.output[i];
        }
        joint
    }

    /// Sets every output to its current command at once (a start in mid-motion: the servos
    /// have been producing the command for a while).
    pub fn settle(&mut self) {
        if let Some((_, cmd)) = self.pending.take() {
            self.apply(&cmd);
        }
        let stall = self.stall();
        for i in 0..SERVO_COUNT {
            self.output[i] = if self.torque_enabled {
                self.command[i] * stall
            } else {
                0.0
            };
        }
    }

    pub fn torque_enabled(&self) -> bool {
        self.torque_enabled
    }
}

impl ServoInterface for SimServos {
    type Error = core::convert::Infallible;

    fn read(&mut self, ids: &[u8; SERVO_COUNT]) -> ServoReadings {
        let mut r = ServoReadings::default();
        let volts = units::voltage_to_register(self.model.supply_voltage as f32);
        for (i, id) in ids.iter().enumerate() {
            // Servos answer by ID; the table says which joint each one is.
            let Some(k) = self.model.calibration.iter().position(|c| c.id == *id) else {
                continue;
            };
            let Some(s) = self.states[k] else {
                continue;
            };
            let j = self.model.calibration[k].joint.index();
            r.feedback[i] = Some(self.registers(k, s.theta[j + 1], s.theta_dot[j + 1]));
            r.voltage[i] = Some(volts);
        }
        r
    }

    fn write(&mut self, command: &ActuatorCommand) -> Result<(), Self::Error> {
        self.writes += 1;
        match self.period_start {
            Some(t0) if self.model.command_latency_s > 0.0 => {
                self.pending = Some((t0 + self.model.command_latency_s, *command));
            }
            _ => self.apply(command),
        }
        Ok(())
    }
}

impl SimServos {
    fn apply(&mut self, command: &ActuatorCommand) {
        self.torque_enabled = command.torque == TorqueRequest::Enable;
        for (i, id) in command.ids.iter().enumerate() {
            if let Some(k) = self.model.calibration.iter().position(|c| c.id == *id) {
                self.command[k] = units::wheel_command_to_fraction(command.moving_speed[i]) as f64;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::{Contact, PlantState};
    use brail_firmware::io::ServoInterface;

    fn at(t: f64) -> PlantState {
        PlantState {
            t,
            theta: [0.0, 2.49, -1.61, 1.25],
            theta_dot: [0.0; 4],
            contact: Contact::Flight,
            cm: [0.0; 2],
            cm_velocity: [0.0; 2],
        }
    }

    /// A SYNC_WRITE takes effect `command_latency_s` after the sample it answers, as on the
    /// bus where the six READs and the SYNC_WRITE go over the wire first.
    /// Each servo's registers are those of its last 1 ms tick before its READ is answered:
    /// within the millisecond before the reply, on its tick phase (the first servos' ticks
    /// can fall in the previous period).
    #[test]
    fn each_servo_is_sampled_at_its_last_tick_before_its_read() {
        let bus = crate::hil::HilConfig::default();
        let replies = crate::hil::read_reply_times_us(&bus).map(|r| r * 1e-6);
        for phases in [
            crate::servo::mounting::TICK_PHASE_S,
            [0.0; 6],
            [0.999e-3; 6],
        ] {
            let offsets = ServoModel::default()
                .with_tick_phases(phases)
                .sample_offsets_s;
            for k in 0..SERVO_COUNT {
                let (o, r) = (offsets[k], replies[k]);
                assert!(
                    o <= r + 1e-12 && o > r - 1e-3,
                    "{k}: {o} for a reply at {r}"
                );
                let on_tick = ((o - phases[k]) / 1e-3).round() * 1e-3 + phases[k];
                assert!((o - on_tick).abs() < 1e-12, "{k}: {o} is not on its tick");
            }
        }
        let early = ServoModel::default().with_tick_phases([0.999e-3; 6]);
        assert!(
            early.sample_offsets_s[0] < 0.0,
            "servo 1's tick before the period"
        );
    }

    #[test]
    fn commands_take_effect_after_the_bus_latency() {
        let model = ServoModel {
            time_constant: 0.0,
            ..Default::default()
        };
        let latency = model.command_latency_s;
        assert!((latency - 1.712e-3).abs() < 1e-9, "{latency}");
        let mut s = SimServos::new(model);
        s.sample(&at(0.0));
        let cmd = ActuatorCommand {
            ids: [1, 2, 3, 4, 5, 6],
            // Right servos CW, left (mirrored) CCW: the same joint torque from both.
            moving_speed: [1536, 512, 1536, 512, 1536, 512],
            torque: TorqueRequest::Enable,
        };
        s.write(&cmd).unwrap();
        let before = s.step(1e-4, &at(latency - 2e-4));
        assert_eq!(before, [0.0; 3], "not yet in effect");
        let after = s.step(1e-4, &at(latency));
        assert!(after.iter().all(|&t| t.abs() > 1.0), "{after:?}");
    }
}
