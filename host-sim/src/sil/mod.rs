//! Software in the loop: the firmware's `Firmware::period` at 100 Hz with zero-order hold,
//! closing the loop on the plant (1e-4 s) through simulated RX-64 registers
//! ([`servos::SimServos`]): position/speed quantisation and saturation, the torque lag, the
//! wheel-command resolution at the supply voltage.
//!
//! From rest the run starts a few periods before t = 0 with the robot standing: the operator
//! commands StandUp at the first period (the robot already stands on the posture, so it is
//! Ready a period or two later) and Jump at the first period at or after t = 0, so the gait
//! clock matches the ideal controller's. A scenario that starts in the air (Table III's
//! takeoff row) seeds the firmware in its flight phase with the true state there, as if the
//! observer had tracked the takeoff (`Firmware::start_in_flight`).

pub mod log;
pub mod servos;

use crate::jump::{ControlStep, Controller, ControllerStats};
use crate::plant::{Contact, Plant, PlantState};
use brail_firmware::gait::GaitPhase;
use brail_firmware::io::{Command, JumpOperator};
use brail_firmware::model::Configuration;
use brail_firmware::observer::FlightSeed;
use brail_firmware::supervisor::Phase;
use brail_firmware::telemetry::RECORD_LEN;
use brail_firmware::{Firmware, FirmwareConfig};
pub use log::{FirmwareLog, ObserverSample};
use servos::{ServoModel, SimServos};

/// How long before t = 0 a run from rest starts (StandUp, Ready), s.
pub const PREAMBLE_S: f64 = 0.03;

/// The firmware behind simulated servos.
pub struct FirmwareController {
    pub firmware: Firmware,
    pub servos: SimServos,
    /// Plant steps per control period.
    period_steps: usize,
    steps: usize,
    /// Plant time of firmware time 0.
    time_origin: f64,
    /// Plant time at which Jump is commanded (runs from rest).
    jump_at: Option<f64>,
    operator: JumpOperator,
    /// The jump was commanded (or the run began in the air).
    jumped: bool,
    phase: GaitPhase,
    torques: [f64; 3],
    /// Telemetry, observer samples and counters (shared with the byte-level run).
    pub log: FirmwareLog,
    /// Plant time of the first toe touchdown after the jump began.
    first_touchdown: Option<f64>,
    was_flight: bool,
    landing_posture: [f64; 3],
    /// The plant state at the start of the current period.
    period_start: PlantState,
    /// The current period's firmware step has run.
    ran: bool,
    /// Start in the air: the servos already give the first command.
    settle_first: bool,
}

pub(crate) fn gait_phase(p: Phase) -> GaitPhase {
    match p {
        Phase::Flight => GaitPhase::Flight,
        Phase::Touchdown | Phase::Standing => GaitPhase::Touchdown,
        _ => GaitPhase::Takeoff,
    }
}

impl FirmwareController {
    /// A controller for a plant that starts in `initial`: at rest (the jump is commanded at
    /// t = 0 after a stand-up preamble) or in the air (seeded flight).
    pub fn new(
        firmware: Firmware,
        servo_model: ServoModel,
        plant_dt: f64,
        initial: &PlantState,
    ) -> Self {
        let period = firmware.config.period as f64;
        let period_steps = ((period / plant_dt).round() as usize).max(1);
        let landing_posture = firmware
            .gait()
            .touchdown
            .reference(0.0)
            .theta
            .map(|v| v as f64);
        let mut c = FirmwareController {
            firmware,
            servos: SimServos::new(servo_model),
            period_steps,
            steps: 0,
            time_origin: initial.t,
            jump_at: None,
            operator: JumpOperator::default(),
            jumped: false,
            phase: GaitPhase::Takeoff,
            torques: [0.0; 3],
            log: FirmwareLog::default(),
            first_touchdown: None,
            was_flight: false,
            landing_posture,
            period_start: *initial,
            ran: false,
            settle_first: false,
        };
        match initial.contact {
            Contact::Flight => {
                // The state in the firmware's own model: L_cm = M_f,1 θ̇ and the CM relative
                // to the toe, f_CM(θ) (the toe is where the flight starts).
                let model = c.firmware.model();
                let theta = initial.theta.map(|v| v as f32);
                let theta_dot = initial.theta_dot.map(|v| v as f32);
                let cfg = Configuration::new(&theta);
                let mf = model.flight_mass_matrix(&cfg)[0];
                let l: f32 = (0..4).map(|k| mf[k] * theta_dot[k]).sum();
                let seed = FlightSeed {
                    theta1: theta[0],
                    angular_momentum: l,
                    cm: model.center_of_mass(&cfg),
                    cm_velocity: [initial.cm_velocity[0] as f32, initial.cm_velocity[1] as f32],
                };
                let rates = [
                    initial.theta_dot[1] as f32,
                    initial.theta_dot[2] as f32,
                    initial.theta_dot[3] as f32,
                ];
                c.firmware.start_in_flight(0, &seed, rates);
                // The flight already began: the servos are driven from the first period.
                c.jumped = true;
                c.log.jump_start = initial.t;
                c.was_flight = true;
                c.settle_first = true;
            }
            Contact::Stance { .. } => {
                c.jump_at = Some(initial.t + PREAMBLE_S);
                c.log.jump_start = initial.t + PREAMBLE_S;
            }
        }
        c
    }

    /// The plant state a run from rest should start in: `rest` moved back by the preamble.
    pub fn preamble_start(rest: &PlantState) -> PlantState {
        let mut s = *rest;
        s.t -= PREAMBLE_S;
        s
    }

    fn command(&mut self, t: f64) -> Command {
        // Seeded in the air: no operator.
        let Some(at) = self.jump_at else {
            return Command::None;
        };
        let c = operator_command(&mut self.operator, &self.firmware, t, Some(at));
        self.jumped |= c == Command::Jump;
        c
    }

    /// One plant step of the period's bus timing: each servo's registers sampled when its
    /// READ would be answered, the firmware run once all are in (a start in the air runs at
    /// once: the servos are already producing its first command).
    fn bus_timing(&mut self, plant: &Plant) {
        let s = *plant.state();
        let i = self.steps % self.period_steps;
        let dt = plant.config.dt;
        // The first plant step at or after `t` within the period (a negative `t`, a sample
        // in the previous period's last millisecond, wraps round): the emulated servos
        // refresh at the first step past their tick.
        let period = self.period_steps as f64 * dt;
        let step_of = |t: f64| {
            (((t.rem_euclid(period)) / dt - 1e-6).ceil().max(0.0) as usize)
                .min(self.period_steps - 1)
        };
        if i == 0 {
            self.period_start = s;
            self.ran = false;
            self.servos.start_period(s.t);
            self.servos.sample_unsampled(&s);
            if self.settle_first {
                self.servos.sample(&s);
                self.run_period(&s);
                return;
            }
        }
        let offsets = self.servos.model.sample_offsets_s;
        for (k, off) in offsets.iter().enumerate() {
            if step_of(*off) == i {
                self.servos.sample_servo(k, &s);
            }
        }
        if step_of(self.servos.model.reads_done_s) == i && !self.ran {
            self.run_period(&s);
        }
    }

    fn run_period(&mut self, s: &PlantState) {
        let time_us = ((s.t - self.time_origin) * 1e6).round().max(0.0) as u32;
        let command = self.command(s.t);
        let (out, _) = self.firmware.run_period(&mut self.servos, time_us, command);
        self.ran = true;
        if self.settle_first {
            self.settle_first = false;
            self.servos.settle();
        }
        self.phase = gait_phase(out.telemetry.phase);
        // The estimate against the truth at the period's start: the feedback's time.
        let truth = self.period_start;
        self.log.record(&self.firmware, &truth, &out, self.jumped);
    }

    /// Plant time of the first toe touchdown of the jump.
    pub fn first_touchdown(&self) -> Option<f64> {
        self.first_touchdown
    }

    pub fn jump_start(&self) -> f64 {
        self.log.jump_start
    }
}

impl Controller for FirmwareController {
    fn label(&self) -> &str {
        "firmware"
    }

    fn landing_posture(&self) -> [f64; 3] {
        self.landing_posture
    }

    /// Four RX-64 speed units (0.046 rad/s): the quantised loop's limit cycle at rest.
    fn rest_rate(&self) -> f64 {
        4.0 * brail_protocol::units::RAD_S_PER_SPEED_UNIT as f64
    }

    fn control(&mut self, plant: &Plant) -> ControlStep {
        let s = *plant.state();
        let airborne = s.contact == Contact::Flight;
        if self.was_flight
            && !airborne
            && self.first_touchdown.is_none()
            && s.t > self.log.jump_start
        {
            self.first_touchdown = Some(s.t);
        }
        // The jump's flight is the one whose toe rises above 1 mm (as in `jump::run`).
        self.was_flight |= airborne && s.toe(&plant.model)[1] > crate::jump::JUMP_MIN_HEIGHT;
        self.bus_timing(plant);
        self.steps += 1;
        self.torques = self.servos.step(plant.config.dt, &s);
        ControlStep {
            torques: self.torques,
            phase: self.phase,
            theta1_estimate: Some(self.firmware.observer().theta1 as f64),
        }
    }

    fn stats(&self) -> ControllerStats {
        let servo = serde_json::json!({
            "actuator_time_constant_s": self.servos.model.time_constant,
            "supply_voltage_v": self.servos.model.supply_voltage,
            "command_latency_s": self.servos.model.command_latency_s,
        });
        self.log.stats(&self.firmware, self.first_touchdown, servo)
    }
}

/// The operator's command for a period at plant time `t`: StandUp first, then Jump, asked
/// every period until the firmware takes it (`JumpOperator`, as on the robot), but not before
/// `jump_at` (the jump's t = 0, so that every loop shares the gait clock).
pub(crate) fn operator_command(
    op: &mut JumpOperator,
    fw: &Firmware,
    t: f64,
    jump_at: Option<f64>,
) -> Command {
    match op.command(fw.phase()) {
        Command::Jump if jump_at.is_some_and(|at| t < at - 1e-9) => Command::None,
        c => c,
    }
}

/// The default firmware for a plant model and gait (the firmware believes the plant's
/// parameters, in `f32`).
pub fn firmware_for(
    config: FirmwareConfig,
    params: &brail_firmware::model::Params<f64>,
    gait: &brail_firmware::gait::Gait<f64>,
) -> Firmware {
    Firmware::new(config, &params.convert(), gait.convert())
}

/// Writes telemetry.bin (the records back to back) and telemetry.csv (decoded).
pub fn write_telemetry(dir: &std::path::Path, records: &[[u8; RECORD_LEN]]) -> anyhow::Result<()> {
    use std::fmt::Write as _;
    let mut bin = Vec::with_capacity(records.len() * RECORD_LEN);
    for r in records {
        bin.extend_from_slice(r);
    }
    std::fs::write(dir.join("telemetry.bin"), &bin)?;
    let mut csv = String::from(
        "seq,time_us,phase,mode,torque,faults,warnings,theta2,theta3,theta4,rate_reg2,rate_reg3,rate_reg4,rate2,rate3,rate4,theta1,theta1_dot,momentum,req2,req3,req4,cmd2,cmd3,cmd4,load2,load3,load4,wheel1,wheel2,wheel3,wheel4,wheel5,wheel6,volts\n",
    );
    for r in records {
        let d = brail_firmware::telemetry::decode(r)
            .map_err(|e| anyhow::anyhow!("telemetry record does not decode: {e:?}"))?;
        let _ = write!(
            csv,
            "{},{},{:?},{:?},{},{},{}",
            d.sequence,
            d.time_us,
            d.phase,
            d.mode,
            d.torque_enabled as u8,
            d.faults.0,
            d.warnings.0
        );
        for v in d
            .theta_b
            .iter()
            .chain(&d.rate_register)
            .chain(&d.rate)
            .chain(&[d.theta1, d.theta1_dot, d.momentum])
            .chain(&d.torque_requested)
            .chain(&d.torque_commanded)
            .chain(&d.torque_measured)
        {
            let _ = write!(csv, ",{v}");
        }
        for w in &d.wheel {
            let _ = write!(csv, ",{w}");
        }
        let _ = writeln!(csv, ",{:.1}", d.supply_voltage);
    }
    std::fs::write(dir.join("telemetry.csv"), csv)?;
    Ok(())
}
