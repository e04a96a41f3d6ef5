//! Byte-level hardware-in-the-loop on the host: the firmware's bus master (host build) ↔
//! the virtual wire ↔ six emulated RX-64s ↔ the plant, all on one simulated clock.
//!
//! One period (10 ms): the master READs the six servos and SYNC_WRITEs Moving Speed; in
//! between, a [`Controller`] turns the [`BusReport`] into six wheel commands. Until the
//! firmware's `period` lands, [`IdealOverBus`] stands in: law (20) on the plant's true
//! state (as the ideal controller), its torques converted to wheel commands with the
//! voltage and speeds read over the bus, at 100 Hz. Replacing it is replacing one
//! `&mut dyn Controller`.

use crate::capture::Capture;
use crate::ideal::IdealController;
use crate::jump::{JumpResult, Recorder};
use crate::link::master::{handles, DePin, MasterPort, SimClock};
use crate::link::{LinkFaults, LinkStats, Ns, Physics, SimBus};
use crate::plant::Plant;
use crate::scenario::Scenario;
use crate::servo::mounting::TICK_PHASE_S;
use crate::servo::{ActuatorParams, Rating, Servo, ServoTiming, MOUNTING};
use brail_firmware::bus::{
    BusConfig, BusMaster, BusReport, StartupError, StartupReport, VoltageRead,
};
use brail_firmware::gait::GaitPhase;
use brail_firmware::telemetry::RECORD_LEN;
use brail_protocol::units;
use serde::Serialize;
use std::cell::RefCell;
use std::rc::Rc;

/// The master as the harness builds it.
pub type SimMaster = BusMaster<MasterPort, DePin, SimClock>;

/// How the byte-level loop's periods follow the 10 ms ticks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pacing {
    /// Every period starts on its tick, whatever the last one took (the host's loop: its
    /// work must fit the period).
    Fixed,
    /// As the firmware's tick wait on a chip (`app::TickCount`): a period whose work ran past
    /// the next tick starts the next one at once, the ticks it missed merged into one; else
    /// the next waits for its tick. For a chip that does not keep 10 ms.
    Chip,
}

impl Pacing {
    /// When the next period starts: `last` the start of the previous (when it took its
    /// tick), `now` the end of its work, ticks every `period` from `t0`.
    pub fn next_start(self, t0: Ns, period: Ns, last: Ns, now: Ns) -> Ns {
        let next_tick = t0 + ((last - t0) / period + 1) * period;
        match self {
            Pacing::Fixed => next_tick,
            Pacing::Chip => now.max(next_tick),
        }
    }
}

/// How the harness is set up.
#[derive(Clone, Debug)]
pub struct HilConfig {
    /// Baud Rate register of the servos (1 = 1 Mbit/s).
    pub baud_register: u8,
    pub actuator: ActuatorParams,
    pub servo_timing: ServoTiming,
    pub faults: LinkFaults,
    pub bus: BusConfig,
    /// Simulated controller computation between the reads and the SYNC_WRITE, µs.
    pub compute_us: u64,
    /// Per-period computation times, µs (period k takes entry k; after them
    /// `compute_by_phase_us`, else `compute_us`).
    pub compute_trace_us: Vec<u64>,
    /// Computation time by the controller's phase at the period's start, µs: before the
    /// jump (stand-up, Ready), takeoff, flight, touchdown (standing included); a chip's cost
    /// model.
    pub compute_by_phase_us: Option<[u64; 4]>,
    /// Time after the SYNC_WRITE before the next period may start, µs (a chip's telemetry
    /// encoding and bookkeeping; with [`Pacing::Chip`]).
    pub post_write_us: u64,
    /// How the periods follow the 10 ms ticks.
    pub pacing: Pacing,
    /// Where each servo's 1 ms control tick falls, s (calibration order).
    pub tick_phase_s: [f64; 6],
    pub period_us: u64,
    /// Simulated jump time, s.
    pub duration_s: f64,
    /// Every how many plant steps a trace row is kept.
    pub trace_every: usize,
    /// Record every byte on the wire (`brail jump --capture`, docs/capture.md).
    pub capture: bool,
}

impl Default for HilConfig {
    fn default() -> Self {
        HilConfig {
            baud_register: 1,
            actuator: ActuatorParams::default(),
            servo_timing: ServoTiming::default(),
            faults: LinkFaults::default(),
            bus: BusConfig::default(),
            compute_us: 0,
            compute_trace_us: Vec::new(),
            compute_by_phase_us: None,
            post_write_us: 0,
            pacing: Pacing::Fixed,
            tick_phase_s: TICK_PHASE_S,
            period_us: 10_000,
            duration_s: crate::jump::RunOptions::default().duration,
            trace_every: 10,
            capture: false,
        }
    }
}

/// What a controller sees each period.
pub struct ControllerInput<'a> {
    /// Plant time, s.
    pub t: f64,
    pub report: &'a BusReport,
    /// The plant itself: for stand-ins that need the true state (the firmware must not
    /// use it).
    pub plant: &'a Plant,
}

/// Turns one period's feedback into six Moving Speed values (IDs 1–6 order).
pub trait Controller {
    fn period(&mut self, input: &ControllerInput<'_>) -> [u16; 6];
    /// The gait phase, for the trace.
    fn phase(&self) -> GaitPhase;
    /// Before the jump (the firmware standing up or Ready): a chip's cost model tells these
    /// periods from the takeoff's ([`HilConfig::compute_by_phase_us`]).
    fn before_jump(&self) -> bool {
        false
    }
    fn name(&self) -> &str;
    /// "At rest" for the landing test (see `jump::Controller::rest_rate`).
    fn rest_rate(&self) -> f64 {
        crate::jump::REST_RATE
    }
    /// The controller's current θ1 estimate, for the trace (`None`: it uses the truth).
    fn theta1_estimate(&self) -> Option<f64> {
        None
    }
    /// What the controller adds to the summary, given the jump's first touchdown.
    fn stats(&self, _first_touchdown: Option<f64>) -> crate::jump::ControllerStats {
        crate::jump::ControllerStats::default()
    }
    /// The telemetry record of the last period, for a controller that makes one (the
    /// firmware): captured next to the bus traffic.
    fn telemetry(&self) -> Option<[u8; RECORD_LEN]> {
        None
    }
}

/// The stand-in: law (20) with the plant's true state at 100 Hz, torques split between the
/// two servos of each joint and converted to wheel commands with the voltage and the
/// speeds read over the bus (what `firmware/src/joints` will do).
pub struct IdealOverBus {
    pub ideal: IdealController,
    pub rating: Rating,
    phase: GaitPhase,
    /// Last speed read from each servo (servo frame, rad/s).
    speed: [f64; 6],
}

impl IdealOverBus {
    pub fn new(ideal: IdealController, rating: Rating) -> Self {
        IdealOverBus {
            ideal,
            rating,
            phase: GaitPhase::Takeoff,
            speed: [0.0; 6],
        }
    }
}

/// The wheel command for `servo_torque` (N·m, servo frame) at `volts` and `speed` (rad/s,
/// servo frame): the fraction of the torque available there, saturated.
pub fn wheel_command(rating: &Rating, servo_torque: f64, volts: f64, speed: f64) -> u16 {
    let stall = rating.stall_torque(volts).max(1e-6);
    let w0 = rating.no_load_speed(volts).max(1e-6);
    let along = if servo_torque >= 0.0 { speed } else { -speed };
    let available = stall * (1.0 - along.max(0.0) / w0).clamp(0.05, 1.0);
    units::fraction_to_wheel_command((servo_torque / available) as f32)
}

impl Controller for IdealOverBus {
    fn period(&mut self, input: &ControllerInput<'_>) -> [u16; 6] {
        let (tau, phase) = self.ideal.torques(input.plant);
        self.phase = phase;
        let volts = input.report.supply_voltage().map_or(14.8, |v| v as f64);
        let mut out = [0u16; 6];
        for (i, m) in MOUNTING.iter().enumerate() {
            if let Some(regs) = input.report.feedback[i] {
                self.speed[i] = units::present_speed_to_rad_s(regs.present_speed()) as f64;
            }
            let v = input.report.voltage[i].map_or(volts, |r| r as f64 * 0.1);
            let t = m.servo_torque(tau[m.joint as usize] / 2.0);
            out[i] = wheel_command(&self.rating, t, v, self.speed[i]);
        }
        out
    }

    fn phase(&self) -> GaitPhase {
        self.phase
    }

    fn name(&self) -> &str {
        "ideal-bus"
    }
}

/// A controller that only uses what comes over the bus: it holds the posture `posture`
/// (θ2, θ3, θ4) with a joint-space PD plus the stance gravity torques G_s of the model,
/// evaluated at the joint angles read from the servos (θ1 = 0: the foot is flat; the
/// firmware's observer would supply it). Each joint's angle and rate are the mean of its
/// two servos' Present Position / Speed through the mounting table.
pub struct HoldOverBus {
    pub model: brail_firmware::model::Model<f64>,
    pub posture: [f64; 3],
    pub kp: f64,
    pub kd: f64,
    pub rating: Rating,
    angle: [f64; 6],
    speed: [f64; 6],
}

impl HoldOverBus {
    pub fn new(
        model: brail_firmware::model::Model<f64>,
        posture: [f64; 3],
        rating: Rating,
    ) -> Self {
        HoldOverBus {
            model,
            posture,
            kp: 5.0,
            kd: 0.3,
            rating,
            angle: [0.0; 6],
            speed: [0.0; 6],
        }
    }

    /// The joint angles and rates from the last readings.
    pub fn joints(&self) -> ([f64; 3], [f64; 3]) {
        let mut th = [0.0; 3];
        let mut w = [0.0; 3];
        for (i, m) in MOUNTING.iter().enumerate() {
            th[m.joint as usize] += self.angle[i] / 2.0;
            w[m.joint as usize] += m.joint_rate(self.speed[i]) / 2.0;
        }
        (th, w)
    }
}

impl Controller for HoldOverBus {
    fn period(&mut self, input: &ControllerInput<'_>) -> [u16; 6] {
        for (i, m) in MOUNTING.iter().enumerate() {
            if let Some(regs) = input.report.feedback[i] {
                self.angle[i] = m.joint_angle(regs.present_position());
                self.speed[i] = units::present_speed_to_rad_s(regs.present_speed()) as f64;
            }
        }
        let (th, w) = self.joints();
        let cfg = brail_firmware::model::Configuration::new(&[0.0, th[0], th[1], th[2]]);
        let g = self.model.stance_dynamics(&cfg, &[0.0; 4]).gravity;
        let volts = input.report.supply_voltage().map_or(14.8, |v| v as f64);
        let mut out = [0u16; 6];
        for (i, m) in MOUNTING.iter().enumerate() {
            let j = m.joint as usize;
            let tau = g[j + 1] + self.kp * (self.posture[j] - th[j]) - self.kd * w[j];
            let v = input.report.voltage[i].map_or(volts, |r| r as f64 * 0.1);
            out[i] = wheel_command(&self.rating, m.servo_torque(tau / 2.0), v, self.speed[i]);
        }
        out
    }

    fn phase(&self) -> GaitPhase {
        GaitPhase::Touchdown
    }

    fn name(&self) -> &str {
        "hold-bus"
    }
}

/// The plant and the servos' actuators, stepped by the link.
pub struct PlantPhysics {
    pub plant: Plant,
    /// False: the robot is held (start-up); the actuators still run, the plant does not.
    pub running: bool,
    pub phase: GaitPhase,
    /// The controller's θ1 estimate, for the trace.
    pub theta1_estimate: Option<f64>,
    pub recorder: Option<Recorder>,
    /// Torques applied in the last step.
    pub last_u: [f64; 3],
}

impl PlantPhysics {
    pub fn new(plant: Plant) -> Self {
        PlantPhysics {
            plant,
            running: false,
            phase: GaitPhase::Takeoff,
            theta1_estimate: None,
            recorder: None,
            last_u: [0.0; 3],
        }
    }

    fn step(&mut self, servos: &mut [Servo], dt: f64) {
        let s = *self.plant.state();
        let mut u = [0.0; 3];
        for (servo, m) in servos.iter_mut().zip(MOUNTING.iter()) {
            let j = m.joint as usize;
            let angle = m.servo_angle(s.theta[j + 1]);
            let rate = m.servo_rate(s.theta_dot[j + 1]);
            let tau = servo.update(angle, rate, dt);
            u[j] += m.joint_torque(tau);
        }
        self.last_u = u;
        if !self.running || self.plant.stopped() {
            return;
        }
        let before = self.plant.events().len();
        let report = self.plant.step(u);
        if let Some(r) = self.recorder.as_mut() {
            let step = crate::jump::ControlStep {
                torques: u,
                phase: self.phase,
                theta1_estimate: self.theta1_estimate,
            };
            r.record(&self.plant, &s, &report, &step, before);
        }
    }
}

/// A [`PlantPhysics`] shared between the link and the harness.
#[derive(Clone)]
pub struct SharedPhysics(pub Rc<RefCell<PlantPhysics>>);

impl Physics for SharedPhysics {
    fn step(&mut self, servos: &mut [Servo], dt: f64) {
        self.0.borrow_mut().step(servos, dt);
    }
}

/// The `bus` section of summary.json.
#[derive(Clone, Debug, Default, Serialize)]
pub struct BusSummary {
    pub periods: u64,
    /// From the period's first byte to the end of its SYNC_WRITE, µs.
    pub mean_bus_time_us: f64,
    pub max_bus_time_us: f64,
    /// Pure byte time of one period's traffic at the baud.
    pub wire_min_us: f64,
    pub timeouts: u64,
    /// Replies that failed their checksum plus instructions the servos answered with the
    /// checksum error bit.
    pub checksum_errors: u64,
    pub retries: u64,
    pub unexpected: u64,
    pub periods_with_missing_feedback: u64,
    pub fault: Option<String>,
    pub baud_bps: f64,
    pub byte_error_rate: f64,
    pub startup_ms: f64,
    pub startup_eeprom_bytes: u32,
    /// Host wall time of the run, s (set by the caller).
    pub wall_time_s: f64,
    pub link: LinkStats,
}

/// The result of a byte-level run.
pub struct HilResult {
    pub jump: JumpResult,
    pub bus: BusSummary,
    pub startup: StartupReport,
    /// Bus time of every period, µs.
    pub bus_times_us: Vec<f64>,
    /// Every byte on the wire and the controller's telemetry, when `HilConfig::capture`
    /// was set.
    pub capture: Option<Capture>,
}

/// Why a run did not get going.
#[derive(Debug)]
pub enum HilError {
    Startup(StartupError<crate::link::master::LinkError>),
}

impl std::fmt::Display for HilError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            HilError::Startup(e) => {
                write!(f, "bus start-up refused: servo {}: {:?}", e.id, e.fault)
            }
        }
    }
}

impl std::error::Error for HilError {}

/// The six servos as commissioned (IDs 1–6, the baud), factory settings otherwise.
pub fn commissioned_servos(config: &HilConfig) -> Vec<Servo> {
    MOUNTING
        .iter()
        .zip(config.tick_phase_s)
        .map(|(m, phase)| {
            let mut s = Servo::commissioned(m.id, config.baud_register, config.actuator);
            s.timing = config.servo_timing;
            s.set_tick_phase(phase);
            s
        })
        .collect()
}

/// A bus with the servos, the physics attached (robot held), and its master.
pub fn build(
    config: &HilConfig,
    plant: Plant,
) -> (Rc<RefCell<SimBus>>, Rc<RefCell<PlantPhysics>>, SimMaster) {
    let mut bus = SimBus::new(
        commissioned_servos(config),
        units::baud_rate_exact(config.baud_register) as f64,
    );
    bus.set_faults(config.faults.clone());
    if config.capture {
        bus.tap = Some(Vec::new());
    }
    let physics = Rc::new(RefCell::new(PlantPhysics::new(plant)));
    // Sensors see the initial posture from the start.
    physics.borrow_mut().step(&mut bus.servos, 0.0);
    bus.set_physics(Some(Box::new(SharedPhysics(physics.clone()))), 100_000);
    let bus = Rc::new(RefCell::new(bus));
    let (port, de, clock) = handles(&bus);
    let master = BusMaster::new(port, de, clock, config.bus);
    (bus, physics, master)
}

/// One period's traffic without retries: six READs of 36.. (an 8-byte instruction and a
/// reply of 6 header bytes + the registers: 8 with the voltage read in every READ, 6 with the
/// round-robin extra READ of 2 bytes), and the SYNC_WRITE of Moving Speed (8 + 6 × 3 bytes).
struct PeriodTraffic {
    reply_bytes: usize,
    /// READs per period (the six, plus the round-robin voltage READ).
    reads: usize,
    /// µs per byte at the configured baud (10 bit-times).
    byte_us: f64,
}

impl PeriodTraffic {
    fn of(config: &HilConfig) -> Self {
        let round_robin = config.bus.period.voltage == VoltageRead::RoundRobin;
        PeriodTraffic {
            reply_bytes: if round_robin { 6 + 6 } else { 6 + 8 },
            reads: if round_robin { 7 } else { 6 },
            byte_us: 10.0 * 1e6 / units::baud_rate_exact(config.baud_register) as f64,
        }
    }

    fn bytes(&self) -> usize {
        let extra = if self.reads > 6 { 8 + 8 } else { 0 };
        6 * (8 + self.reply_bytes) + (8 + 6 * 3) + extra
    }
}

/// Pure byte time of one period at the configured baud, µs.
pub fn wire_min_us(config: &HilConfig) -> f64 {
    let t = PeriodTraffic::of(config);
    t.bytes() as f64 * t.byte_us
}

/// When each READ's reply is built, µs after the start of a period with no retries
/// (calibration order): the instructions and replies before it on the wire, each servo's
/// turnaround, and its own instruction.
pub fn read_reply_times_us(config: &HilConfig) -> [f64; 6] {
    let t = PeriodTraffic::of(config);
    let turnaround = config.servo_timing.read_ns as f64 / 1000.0;
    let each = (8 + t.reply_bytes) as f64 * t.byte_us + turnaround;
    core::array::from_fn(|k| k as f64 * each + 8.0 * t.byte_us)
}

/// From the start of a period to the servos receiving its SYNC_WRITE with no retries, µs: the
/// wire minimum plus each READ's turnaround (the servo's processing time; Return Delay Time 0
/// after start-up). The in-memory loop delays its commands by this much (`sil::servos`).
pub fn command_latency_us(config: &HilConfig) -> f64 {
    let reads = PeriodTraffic::of(config).reads;
    wire_min_us(config) + reads as f64 * config.servo_timing.read_ns as f64 / 1000.0
}

/// Runs a whole jump over bytes: start-up with the robot held, then `duration_s` of
/// periods with `controller`.
pub fn run(
    config: &HilConfig,
    scenario: &Scenario,
    plant: Plant,
    controller: &mut dyn Controller,
) -> Result<HilResult, HilError> {
    let steps = (config.duration_s / plant.config.dt).round() as usize;
    let (bus, physics, mut master) = build(config, plant);
    let startup = master.start().map_err(HilError::Startup)?;
    let period_ns: Ns = config.period_us * 1000;
    let t0 = bus.borrow().now().div_ceil(period_ns) * period_ns;
    bus.borrow_mut().advance_to(t0);
    {
        let mut p = physics.borrow_mut();
        p.recorder = Some(Recorder::new(&p.plant, config.trace_every, steps));
        p.running = true;
    }
    let mut times = Vec::new();
    let mut telemetry = Vec::new();
    let mut missing = 0u64;
    let mut k: u64 = 0;
    let start_t = physics.borrow().plant.state().t;
    let mut period_start = t0;
    loop {
        bus.borrow_mut().advance_to(period_start);
        let (t, done) = {
            let p = physics.borrow();
            let t = p.plant.state().t;
            (
                t,
                p.plant.stopped() || t - start_t >= config.duration_s - 1e-9,
            )
        };
        if done {
            break;
        }
        let report = master.read_feedback();
        if report.feedback.iter().any(|f| f.is_none()) {
            missing += 1;
        }
        let compute_us = config
            .compute_trace_us
            .get(k as usize)
            .copied()
            .or_else(|| {
                let [ready, takeoff, flight, touchdown] = config.compute_by_phase_us?;
                Some(match controller.phase() {
                    _ if controller.before_jump() => ready,
                    GaitPhase::Takeoff => takeoff,
                    GaitPhase::Flight => flight,
                    GaitPhase::Touchdown => touchdown,
                })
            })
            .unwrap_or(config.compute_us);
        if compute_us > 0 {
            let now = bus.borrow().now();
            bus.borrow_mut().advance_to(now + compute_us * 1000);
        }
        let cmd = {
            let p = physics.borrow();
            controller.period(&ControllerInput {
                t,
                report: &report,
                plant: &p.plant,
            })
        };
        {
            let mut p = physics.borrow_mut();
            p.phase = controller.phase();
            p.theta1_estimate = controller.theta1_estimate();
        }
        if config.capture {
            // Logged when computed: after the period's reads, before its SYNC_WRITE.
            telemetry.extend(controller.telemetry().map(|r| (bus.borrow().now(), r)));
        }
        let _ = master.write_commands(&cmd);
        times.push((bus.borrow().now() - period_start) as f64 / 1000.0);
        k += 1;
        let done = bus.borrow().now() + config.post_write_us * 1000;
        period_start = config.pacing.next_start(t0, period_ns, period_start, done);
    }
    let report = *master.report();
    let link = bus.borrow().stats;
    let jump = {
        let mut p = physics.borrow_mut();
        let rec = p
            .recorder
            .take()
            .expect("the recorder is installed before the first period");
        let posture = scenario.gait.touchdown.reference(0.0).theta;
        rec.finish(
            &p.plant,
            &posture,
            controller.rest_rate(),
            controller.name(),
            "default",
        )
    };
    let sum = |f: fn(&brail_firmware::bus::ServoCounters) -> u16| -> u64 {
        report.errors.iter().map(|c| f(c) as u64).sum()
    };
    let n = times.len().max(1) as f64;
    let summary = BusSummary {
        periods: times.len() as u64,
        mean_bus_time_us: times.iter().sum::<f64>() / n,
        max_bus_time_us: times.iter().cloned().fold(0.0, f64::max),
        wire_min_us: wire_min_us(config),
        timeouts: sum(|c| c.timeouts),
        checksum_errors: sum(|c| c.corrupt) + sum(|c| c.rejected),
        retries: sum(|c| c.retries),
        unexpected: sum(|c| c.unexpected),
        periods_with_missing_feedback: missing,
        fault: report.fault.map(|f| format!("{f:?}")),
        baud_bps: units::baud_rate_exact(config.baud_register) as f64,
        byte_error_rate: config.faults.corrupt_rate,
        startup_ms: startup.duration_us as f64 / 1000.0,
        startup_eeprom_bytes: startup.eeprom_bytes_written.iter().map(|&b| b as u32).sum(),
        wall_time_s: 0.0,
        link,
    };
    let mut jump = jump;
    let stats = controller.stats(jump.summary.impact_time_s);
    jump.summary.add_stats(stats, 1e6 / config.period_us as f64);
    jump.summary.bus = Some(summary.clone());
    let capture = bus
        .borrow_mut()
        .tap
        .take()
        .map(|bytes| to_capture(&bytes, &telemetry));
    Ok(HilResult {
        jump,
        bus: summary,
        startup,
        bus_times_us: times,
        capture,
    })
}

/// The firmware itself behind the bus: each period the feedback the bus master read becomes
/// the firmware's `PeriodInput` and its Moving Speed values go out in the SYNC_WRITE — the
/// same `Firmware::period` the chips run. Stand-up at the first period, the jump once the
/// firmware is Ready (and not before `jump_at`), as on the robot.
pub struct FirmwareOverBus {
    pub firmware: brail_firmware::Firmware,
    phase: GaitPhase,
    operator: brail_firmware::io::JumpOperator,
    /// The jump was commanded (observer samples count from then on).
    jumped: bool,
    /// Earliest time the jump is commanded (`None`: as soon as the firmware is Ready).
    pub jump_at: Option<f64>,
    /// Time of the first period: the firmware's clock starts there (only differences count).
    time_origin: Option<f64>,
    /// Telemetry, observer samples and counters, as in the in-memory loop.
    pub log: crate::sil::FirmwareLog,
    /// Periods run and the last fault flags seen (for the summary).
    pub periods: u64,
    pub faults: u32,
}

impl FirmwareOverBus {
    pub fn new(firmware: brail_firmware::Firmware) -> Self {
        FirmwareOverBus {
            firmware,
            phase: GaitPhase::Takeoff,
            operator: Default::default(),
            jumped: false,
            jump_at: None,
            time_origin: None,
            log: Default::default(),
            periods: 0,
            faults: 0,
        }
    }

    fn command(&mut self, t: f64) -> brail_firmware::io::Command {
        let c = crate::sil::operator_command(&mut self.operator, &self.firmware, t, self.jump_at);
        if c == brail_firmware::io::Command::Jump && !self.jumped {
            self.jumped = true;
            self.log.jump_start = t;
        }
        c
    }
}

impl FirmwareOverBus {
    /// One period from raw registers (as the bus master or a capture delivers them): the
    /// firmware's output, with the stand-up and jump commands issued as on the robot.
    pub fn period_from(
        &mut self,
        t: f64,
        servos: brail_firmware::io::ServoReadings,
    ) -> brail_firmware::io::PeriodOutput {
        use brail_firmware::io::PeriodInput;
        let command = self.command(t);
        let origin = *self.time_origin.get_or_insert(t);
        let out = self.firmware.period(&PeriodInput {
            time_us: ((t - origin).max(0.0) * 1e6).round() as u32,
            servos,
            command,
        });
        self.periods += 1;
        self.faults |= out.faults.0 as u32;
        self.phase = crate::sil::gait_phase(self.firmware.phase());
        out
    }
}

impl Controller for FirmwareOverBus {
    fn period(&mut self, input: &ControllerInput<'_>) -> [u16; 6] {
        let out = self.period_from(input.t, input.report.servo_readings());
        let truth = *input.plant.state();
        self.log.record(&self.firmware, &truth, &out, self.jumped);
        out.actuator.wheel_commands()
    }

    fn phase(&self) -> GaitPhase {
        self.phase
    }

    fn before_jump(&self) -> bool {
        use brail_firmware::supervisor::Phase;
        matches!(
            self.firmware.phase(),
            Phase::Idle | Phase::StandUp | Phase::Ready
        )
    }

    fn name(&self) -> &str {
        "firmware-bus"
    }

    /// The firmware senses rates in RX-64 speed units and holds the posture with a limit
    /// cycle of a unit or two, as in the software-in-the-loop jump.
    fn rest_rate(&self) -> f64 {
        4.0 * brail_protocol::units::RAD_S_PER_SPEED_UNIT as f64
    }

    fn theta1_estimate(&self) -> Option<f64> {
        Some(self.firmware.observer().theta1 as f64)
    }

    fn stats(&self, first_touchdown: Option<f64>) -> crate::jump::ControllerStats {
        self.log.stats(
            &self.firmware,
            first_touchdown,
            serde_json::json!("RX-64 emulator"),
        )
    }

    fn telemetry(&self) -> Option<[u8; RECORD_LEN]> {
        self.log.telemetry.last().copied()
    }
}

/// The wire's bytes as a capture: one run per burst in one direction (bytes closer than
/// `capture::import::RUN_GAP_S`), with the telemetry records (one run each) in time order.
fn to_capture(bytes: &[(Ns, bool, u8)], telemetry: &[(Ns, [u8; RECORD_LEN])]) -> Capture {
    use crate::capture::{import::RUN_GAP_S, Direction};
    let mut c = Capture::default();
    let mut records = telemetry.iter().peekable();
    for &(t, from_master, b) in bytes {
        while let Some((tr, rec)) = records.next_if(|r| r.0 <= t) {
            c.runs.push(telemetry_run(*tr, rec));
        }
        let dir = if from_master {
            Direction::Tx
        } else {
            Direction::Rx
        };
        c.push(t as f64 * 1e-9, dir, &[b], RUN_GAP_S);
    }
    c.runs
        .extend(records.map(|(t, rec)| telemetry_run(*t, rec)));
    c
}

fn telemetry_run(t: Ns, record: &[u8; RECORD_LEN]) -> crate::capture::ByteRun {
    let t = t as f64 * 1e-9;
    crate::capture::ByteRun {
        t,
        direction: crate::capture::Direction::Telemetry,
        bytes: record.to_vec(),
        end: t,
    }
}

#[cfg(test)]
mod pacing_tests {
    use super::Pacing;

    /// Ticks every 10 (from 0): a period that ends before its next tick waits for it; one that
    /// ends past it starts the next at once, the ticks it missed merged (the firmware's
    /// `TickCount::take`), and the next after that waits for the grid again.
    #[test]
    fn a_chip_paced_period_past_its_tick_starts_the_next_at_once() {
        let next = |pacing: Pacing, last, now| pacing.next_start(0, 10, last, now);
        assert_eq!(next(Pacing::Chip, 0, 7), 10);
        assert_eq!(next(Pacing::Chip, 0, 16), 16);
        assert_eq!(
            next(Pacing::Chip, 0, 35),
            35,
            "two ticks missed: one period"
        );
        assert_eq!(
            next(Pacing::Chip, 16, 19),
            20,
            "off the grid: the next tick"
        );
        assert_eq!(next(Pacing::Chip, 35, 38), 40);
        // The host's own loop keeps the grid whatever the work took.
        assert_eq!(next(Pacing::Fixed, 0, 16), 10);
        assert_eq!(next(Pacing::Fixed, 10, 3), 20);
    }
}
