//! The control loop: [`Firmware::period`] is the whole of one 10 ms period, from the raw
//! registers to the wheel commands and the telemetry record. All state lives in
//! [`Firmware`], so the same call runs on a chip, in SIL, in byte-level HIL and in replay.
//!
//! One period (docs/firmware.md §Loop):
//! 1. time: the interval since the previous period (overrun / clock faults);
//! 2. `joints`: registers → θ_b, θ̇_b (two legs → one joint, fused rates), load torque;
//! 3. `observer`: (θ1, σ) integrated over the interval (one RK4 step, eq. (36));
//! 4. `supervisor`: faults, commands, phase transitions, landing prediction;
//! 5. `control`: law (20) with the phase's gait and gains, the joint-torque limit;
//! 6. `joints`: half per servo, voltage-compensated wheel commands;
//! 7. `telemetry`.

use crate::control::{self, ContactLimits, GainMapping, PhaseDynamics, Support};
use crate::gait::{Gains, Gait, GaitPhase, Reference};
use crate::io::{ActuatorCommand, PeriodInput, PeriodOutput, ServoInterface, TorqueRequest};
use crate::joints::{
    self, servo_ids, Actuation, Sensing, SensingConfig, ServoCalibration, ServoSupply, JOINT_COUNT,
    SERVO_COUNT,
};
use crate::model::{Configuration, LandingConstants, Model, Params};
use crate::observer::{
    ContactMode, FlightSeed, Observer, ObserverConfig, ObserverEvent, StepInput,
};
use crate::supervisor::{
    predict_landing, FaultFlags, LandingPrediction, Phase, Supervisor, SupervisorConfig,
    SupervisorInput, WarningFlags,
};
use crate::telemetry::TelemetryRecord;

/// Everything that can be configured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FirmwareConfig {
    /// Control period, s (Section VI-B: 0.01).
    pub period: f32,
    pub calibration: [ServoCalibration; SERVO_COUNT],
    pub actuation: Actuation,
    pub sensing: SensingConfig,
    pub observer: ObserverConfig,
    pub supervisor: SupervisorConfig,
    /// How the gait's gains are used at the control rate (docs/firmware.md §Control).
    pub gain_mapping: GainMapping,
    /// The servos' first-order torque time constant assumed when predicting the motion over
    /// the next period, s (Section VI-C: 0.002–0.006).
    pub actuator_time_constant: f32,
    /// A joint-velocity jump beyond this (measured minus predicted, rad/s) in flight is a
    /// contact hint for the observer.
    pub contact_jump: f32,
    /// Toe-reaction limits the stance commands are kept within (`None`: law (20) as is).
    pub contact_limits: Option<ContactLimits>,
    /// Gains (continuous design) of the stand-up and of holding the initial posture in Ready:
    /// the touchdown gains of Section VI-A, K_P = 9, K_D = 6, ε = 0.1 (K_p = 900, K_d = 60),
    /// whatever the gait's touchdown gains are.
    pub hold_gains: Gains<f32>,
    /// With event switching, begin the touchdown phase one period early when the observer
    /// predicts the ground within the coming period, so that the stance law (not the flight
    /// law's small torques) meets the impact.
    pub anticipate_touchdown: bool,
}

impl Default for FirmwareConfig {
    fn default() -> Self {
        FirmwareConfig {
            period: 0.01,
            calibration: joints::CALIBRATION,
            actuation: Actuation::default(),
            sensing: SensingConfig::default(),
            observer: ObserverConfig::default(),
            supervisor: SupervisorConfig::default(),
            gain_mapping: GainMapping::PoleMatched,
            actuator_time_constant: 0.004,
            contact_jump: 3.0,
            contact_limits: Some(ContactLimits::default()),
            hold_gains: Gains {
                kp: 900.0,
                kd: 60.0,
            },
            anticipate_touchdown: false,
        }
    }
}

/// The previous period, as far as the next one needs it.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Last {
    time_us: u32,
    theta_b: [f32; JOINT_COUNT],
    omega_b: [f32; JOINT_COUNT],
    /// Shape acceleration predicted over the period that follows it (mean torque).
    accel: [f32; JOINT_COUNT],
    /// Shape acceleration at its start (the torque the servos gave at that instant).
    accel_start: [f32; JOINT_COUNT],
    /// The law's support and heel assumption in it.
    support: Support,
    heel_held: bool,
    /// Heel load τ1 predicted over it (0 unless the heel was held), N·m.
    heel_load: f32,
    torque_on: bool,
}

/// What a period's sensing and checks found ([`Firmware::period`]'s steps 1 and 2), for the
/// rest of it: θ_b and θ̇_b at the period's start, and the record's measured fields.
struct Sensed {
    dt: f32,
    theta_b: [f32; JOINT_COUNT],
    omega_b: [f32; JOINT_COUNT],
    detected: FaultFlags,
    warnings: WarningFlags,
    measured: u8,
    rate_from_position: u8,
    rate_register: [f32; JOINT_COUNT],
    torque: [f32; JOINT_COUNT],
}

/// What the law produced this period.
struct LawResult {
    requested: [f32; JOINT_COUNT],
    commanded: [f32; JOINT_COUNT],
    support: Support,
    heel_held: bool,
    saturated: bool,
    /// α of the contact limit (1 = the law's command unchanged).
    contact_alpha: f32,
    finite: bool,
}

/// What the prediction of the period's motion ([`Firmware::predict`]) takes from the law,
/// kept while the commands go out.
struct Motion {
    dynamics: PhaseDynamics<f32>,
    /// The law's shape acceleration (after the contact limit) and the heel torque with it.
    a_b: [f32; JOINT_COUNT],
    tau1: f32,
    heel_held: bool,
}

/// The shape accelerations predicted over a period and at its start, and the heel load over
/// it ([`Last`]'s fields).
struct Predicted {
    accel: [f32; JOINT_COUNT],
    accel_start: [f32; JOINT_COUNT],
    heel_load: f32,
}

/// The first-order lag's factors over a nominal period, kept while the time constant and the
/// period stay (a period whose interval is not the nominal one remakes its step: ≈ 3.7 k
/// cycles on the ATmega128, the divide and libm's `expf`; docs/firmware.md §10, round 10).
#[derive(Clone, Copy, Debug)]
struct ActuatorLag {
    tau: f32,
    period: f32,
    /// 1 − e^(−T/τ): the step toward the command over one period.
    step: f32,
    /// τ/T (1 − e^(−T/τ)): the weight of the present torque in the mean over the next period.
    mean: f32,
    /// step / (1 − mean): how much further the torque has moved at the period's end than on
    /// the period's mean ([`Self::end_acceleration`]).
    end_over_mean: f32,
    /// e^(−T/τ) and 1/τ, for [`Self::step_over`] (0 without a lag).
    decay: f32,
    inv_tau: f32,
}

/// |dt − T|/τ up to which [`ActuatorLag::step_over`] takes e^(−δ) from its polynomial.
const NEAR_PERIOD: f32 = 0.25;
/// |dt − T|/τ up to which it takes e^(−δ) as (e^(−δ/8))⁸, the polynomial at δ/8: periods of
/// T ± 8 ms at τ = 4 ms, the ATmega128's long ones at its own pace.
const FAR_PERIOD: f32 = 2.0;

/// e^(−δ) for |δ| ≤ 1/4: 1 − δ(1 − δ(1/2 − δ(1/6 − δ(1/24 − δ(1/120 − δ/720))))), whose
/// remainder is below δ⁷/7! ≈ 1.2e-8 (f32's own rounding is 6e-8).
fn exp_neg_small(delta: f32) -> f32 {
    let c = [1.0 / 720.0, 1.0 / 120.0, 1.0 / 24.0, 1.0 / 6.0, 0.5, 1.0];
    let mut p = 0.0f32;
    for k in c {
        p = k - delta * p;
    }
    1.0 - delta * p
}

impl ActuatorLag {
    fn new(tau: f32, period: f32) -> Self {
        let lagged = tau > 0.0 && period > 0.0;
        // e^(−T/τ) once: the step, the mean and the decay are all made from it.
        let decay = if lagged {
            libm::expf(-period / tau)
        } else {
            0.0
        };
        let step = if lagged {
            1.0 - decay
        } else {
            lag_step(tau, period)
        };
        let mean = if lagged { tau / period * step } else { 0.0 };
        ActuatorLag {
            tau,
            period,
            step,
            mean,
            end_over_mean: if mean < 1.0 { step / (1.0 - mean) } else { 0.0 },
            decay,
            inv_tau: if lagged { 1.0 / tau } else { 0.0 },
        }
    }

    /// 1 − e^(−dt/τ), the step over a period of `dt` ([`lag_step`]). On the chip dt is the
    /// clock's and never the nominal T to the bit, and libm's `expf` with the divide was
    /// ≈ 3.7 k cycles a period on the ATmega128. Near T: e^(−dt/τ) = e^(−T/τ) e^(−δ) with
    /// δ = (dt − T)/τ, the second factor by [`exp_neg_small`]; up to |δ| = 2 as its eighth
    /// power at δ/8 (three squarings, ≈ 1.6 k cycles). Farther: `lag_step`.
    fn step_over(&self, dt: f32) -> f32 {
        if dt == self.period {
            return self.step;
        }
        let delta = (dt - self.period) * self.inv_tau;
        if self.inv_tau > 0.0 {
            let size = delta.abs();
            if size <= NEAR_PERIOD {
                return 1.0 - self.decay * exp_neg_small(delta);
            }
            if size <= FAR_PERIOD {
                let mut e = exp_neg_small(0.125 * delta);
                for _ in 0..3 {
                    e *= e;
                }
                return 1.0 - self.decay * e;
            }
        }
        lag_step(self.tau, dt)
    }

    /// The shape acceleration at a period's end from the law's predictions at its start (`a0`,
    /// the servos' torque τ0 then) and over it (`a_mean`, the mean torque), at that state: θ̈_b
    /// is affine in the torque, and the lag moves the torque from τ0 toward the command u along
    /// one direction, τ_end − τ0 = step (u − τ0) and τ_mean − τ0 = (1 − mean)(u − τ0).
    fn end_acceleration(&self, a0: f32, a_mean: f32) -> f32 {
        a0 + (a_mean - a0) * self.end_over_mean
    }
}

/// 1 − e^(−dt/τ) (1 without a lag).
fn lag_step(tau: f32, dt: f32) -> f32 {
    if tau > 0.0 {
        1.0 - libm::expf(-dt / tau)
    } else {
        1.0
    }
}

/// The robot's controller.
#[derive(Clone, Debug)]
pub struct Firmware {
    pub config: FirmwareConfig,
    model: Model<f32>,
    gait: Gait<f32>,
    /// Takeoff, flight, touchdown and hold gains as used at the control rate.
    gains: [Gains<f32>; 4],
    landing_constants: LandingConstants<f32>,
    sensing: Sensing,
    observer: Observer,
    supervisor: Supervisor,
    last: Option<Last>,
    /// Estimated torque the servos are producing now (first-order lag of the commands).
    actuator_torque: [f32; JOINT_COUNT],
    lag: ActuatorLag,
    sequence: u16,
    gait_fault: bool,
}

fn gait_is_valid(gait: &Gait<f32>, config: &SupervisorConfig) -> bool {
    let phases = [&gait.takeoff, &gait.flight, &gait.touchdown];
    let finite = phases.iter().all(|p| {
        p.coeffs.iter().flatten().all(|c| c.is_finite())
            && p.gains.kp.is_finite()
            && p.gains.kd.is_finite()
            && p.gains.kp > 0.0
            && p.gains.kd > 0.0
    });
    let timing = gait.takeoff_end > 0.0 && gait.touchdown_start > gait.takeoff_end;
    let touchdown = gait.touchdown.start_posture();
    finite
        && timing
        && config.envelope.contains(&gait.initial_posture)
        && config.envelope.contains(&touchdown)
}

impl Firmware {
    /// A controller for a robot with `params` running `gait`. An unusable gait (non-finite,
    /// out of the envelope) makes every StandUp a `GAIT_INVALID` fault.
    #[inline(never)]
    pub fn new(config: FirmwareConfig, params: &Params<f32>, gait: Gait<f32>) -> Self {
        let model = Model::new(params);
        let map = |g: Gains<f32>| match config.gain_mapping {
            GainMapping::Continuous => g,
            GainMapping::PoleMatched => control::pole_matched_gains(g, config.period),
        };
        let gains = [
            map(gait.takeoff.gains),
            map(gait.flight.gains),
            map(gait.touchdown.gains),
            map(config.hold_gains),
        ];
        let touchdown_posture = gait.touchdown.start_posture();
        let landing_constants = model.landing_constants(touchdown_posture);
        let gait_fault = !gait_is_valid(&gait, &config.supervisor);
        Firmware {
            config,
            model,
            gait,
            gains,
            landing_constants,
            sensing: Sensing::new(config.sensing, config.actuation.nominal_voltage),
            observer: Observer::at_rest(config.observer, &model, &gait.initial_posture),
            supervisor: Supervisor::new(config.supervisor),
            last: None,
            actuator_torque: [0.0; JOINT_COUNT],
            lag: ActuatorLag::new(config.actuator_time_constant, config.period),
            sequence: 0,
            gait_fault,
        }
    }

    pub fn phase(&self) -> Phase {
        self.supervisor.phase
    }

    pub fn faults(&self) -> FaultFlags {
        self.supervisor.faults
    }

    pub fn observer(&self) -> &Observer {
        &self.observer
    }

    pub fn model(&self) -> &Model<f32> {
        &self.model
    }

    pub fn gait(&self) -> &Gait<f32> {
        &self.gait
    }

    /// The gains used at the control rate (takeoff, flight, touchdown, hold).
    pub fn gains(&self) -> [Gains<f32>; 4] {
        self.gains
    }

    pub fn landing(&self) -> Option<LandingPrediction> {
        self.supervisor.landing
    }

    pub fn landing_constants(&self) -> LandingConstants<f32> {
        self.landing_constants
    }

    /// Starts the jump in the air at the gait's takeoff end, with the observer seeded (SIL
    /// scenarios that begin at Table III's takeoff row). `rates` are θ̇_b at that instant, used
    /// where the first speed readings are saturated. The next `period` call is the first of
    /// the flight; on the robot a jump always starts from Ready.
    pub fn start_in_flight(&mut self, time_us: u32, seed: &FlightSeed, rates: [f32; 3]) {
        self.supervisor
            .start_in_flight(time_us, self.gait.takeoff_end);
        self.observer.seed_flight(seed);
        self.sensing.reset_history();
        self.sensing.hint_first_rates(rates);
        self.last = None;
    }

    /// One period through a [`ServoInterface`]: read, compute, write.
    pub fn run_period<I: ServoInterface>(
        &mut self,
        servos: &mut I,
        time_us: u32,
        command: crate::io::Command,
    ) -> (PeriodOutput, Result<(), I::Error>) {
        let ids = servo_ids(&self.config.calibration);
        let readings = servos.read(&ids);
        let out = self.period(&PeriodInput {
            time_us,
            servos: readings,
            command,
        });
        let written = servos.write(&out.actuator);
        (out, written)
    }

    /// The loop body: sensing and the checks, the observer over the interval that just
    /// ended, then the supervisor, the law, the commands and the record. Three steps out of
    /// line, so that each one's temporaries have a frame of their own: the observer's, the
    /// ATmega128's deepest stack path, then runs below a frame that holds only [`Sensed`]
    /// (`period` as one frame was 373 bytes; docs/firmware.md §10, round 11).
    #[inline(never)]
    pub fn period(&mut self, input: &PeriodInput) -> PeriodOutput {
        self.period_sending(input, |_| {})
    }

    /// [`Self::period`], handing the commands to `send` as soon as they are made: the
    /// prediction of the motion they give, which only the next period uses, is made after
    /// `send` returns. A loop that writes the commands in `send` puts them on the bus that
    /// much earlier (what follows `send`, the prediction and the record's fields, is 15–35 k
    /// cycles of an ATmega128 period; docs/firmware.md §10, round 17). The output is the same
    /// as [`Self::period`]'s.
    #[inline(never)]
    pub fn period_sending(
        &mut self,
        input: &PeriodInput,
        send: impl FnOnce(&ActuatorCommand),
    ) -> PeriodOutput {
        self.refresh_lag();
        let mut sensed = self.sense(input);
        self.observe(&mut sensed);
        self.act(input, &sensed, send)
    }

    /// Steps 1 and 2: the interval since the previous period, the registers as θ_b and
    /// θ̇_b at the period's start, and the faults they show.
    #[inline(never)]
    fn sense(&mut self, input: &PeriodInput) -> Sensed {
        // Fields of self.config are read in place: a copy of the whole config would be 232
        // bytes of the ATmega128's 4 KB stack.
        let period = self.config.period;
        let mut detected = FaultFlags::NONE;
        let mut warnings = WarningFlags::default();

        // 1. Time.
        let was_on = self.last.as_ref().is_some_and(|l| l.torque_on);
        let dt = match &self.last {
            None => period,
            Some(l) => {
                let us = input.time_us.wrapping_sub(l.time_us);
                let dt = us as f32 * 1e-6;
                if us == 0 || us > 1_000_000 {
                    if was_on {
                        detected.insert(FaultFlags::CLOCK);
                    }
                    period
                } else {
                    if was_on && dt > self.config.supervisor.overrun_factor * period {
                        detected.insert(FaultFlags::OVERRUN);
                    }
                    // Not f32::clamp, which panics when its bounds are out of order (a NaN
                    // or negative configured period).
                    let (lo, hi) = (0.5 * period, 2.0 * period);
                    if dt < lo {
                        lo
                    } else if dt > hi {
                        hi
                    } else {
                        dt
                    }
                }
            }
        };

        // 2. Sensing.
        let accel_prev = self.last.as_ref().map_or([0.0; JOINT_COUNT], |l| l.accel);
        let s = self.sensing.update(
            &self.config.calibration,
            &self.config.actuation.stall,
            &input.servos,
            dt,
            &accel_prev,
        );
        warnings.0 |= s.warnings.0;
        let omega_b = self.refine_rates(&s, dt);
        // Each servo's registers are of its own instant: all at the period's start.
        let (theta_b, omega_b) = joints::to_period_start(&s.sample, &omega_b, &accel_prev);
        if s.missing != 0 {
            detected.insert(FaultFlags::SERVO_MISSING);
        }
        if s.leg_fault {
            detected.insert(FaultFlags::LEG_DISAGREEMENT);
        }
        if s.voltage_fault {
            detected.insert(FaultFlags::VOLTAGE);
        }
        if !self.config.supervisor.envelope.contains(&theta_b) {
            detected.insert(FaultFlags::ENVELOPE);
        }
        if !omega_b.iter().all(|w| w.is_finite()) {
            detected.insert(FaultFlags::NON_FINITE);
        }
        if self.gait_fault {
            detected.insert(FaultFlags::GAIT_INVALID);
        }
        Sensed {
            dt,
            theta_b,
            omega_b,
            detected,
            warnings,
            measured: s.sample.measured,
            rate_from_position: s.sample.rate_from_position,
            rate_register: s.sample.rate_register,
            torque: s.sample.torque,
        }
    }

    /// Step 3: the observer over the interval that just ended, its warnings and faults, and
    /// the landing prediction at a toe strike.
    #[inline(never)]
    fn observe(&mut self, sensed: &mut Sensed) {
        let Sensed {
            dt,
            ref theta_b,
            ref omega_b,
            ref mut detected,
            ref mut warnings,
            ..
        } = *sensed;
        let phase_before = self.supervisor.phase;
        let mut event = ObserverEvent::None;
        let mut contact_hint = false;
        match (&self.last, phase_before.torque_on()) {
            (Some(l), true) if detected.is_empty() => {
                // A contact the observer has not placed yet: a heel strike with the heel up,
                // the toe's with the heel on the ground and the toe up, either from the air.
                let watching = matches!(
                    self.observer.mode,
                    ContactMode::HeelUp | ContactMode::HeelContact
                );
                if phase_before == Phase::Flight || watching {
                    let mut jump = 0.0f32;
                    for j in 0..JOINT_COUNT {
                        let d = omega_b[j] - (l.omega_b[j] + l.accel[j] * dt);
                        let d = if d < 0.0 { -d } else { d };
                        if d > jump {
                            jump = d;
                        }
                    }
                    contact_hint = jump > self.config.contact_jump;
                    if contact_hint {
                        warnings.insert(WarningFlags::CONTACT_HINT);
                    }
                }
                event = self.observer.step(
                    &self.model,
                    &StepInput {
                        h: dt,
                        theta0: &l.theta_b,
                        omega0: &l.omega_b,
                        theta1: theta_b,
                        omega1: omega_b,
                        accel: &l.accel,
                        contact_hint,
                        heel_load: l.heel_load,
                    },
                );
            }
            (None, true) => {}
            _ => {
                // Torque off (or a fault this period): the robot's motion is not ours to
                // predict; restart at rest whenever the torque comes back.
                if theta_b.iter().all(|v| v.is_finite()) {
                    self.observer = Observer::at_rest(self.config.observer, &self.model, theta_b);
                }
            }
        }
        if self.observer.clamped {
            warnings.insert(WarningFlags::OBSERVER_CLAMPED);
        }
        if !(self.observer.theta1.is_finite() && self.observer.theta1_dot.is_finite()) {
            detected.insert(FaultFlags::NON_FINITE);
        }
        if let ObserverEvent::ToeTouchdown { theta1, sigma, .. } = event {
            if matches!(phase_before, Phase::Flight | Phase::Touchdown)
                && self.supervisor.landing.is_none()
            {
                self.supervisor.landing =
                    Some(predict_landing(&self.landing_constants, theta1, sigma));
            }
        }
    }

    /// Steps 4 to 8: the supervisor, law (20) and the torque limit, the wheel commands (to
    /// `send`), the prediction of the motion they give and the telemetry record.
    #[inline(never)]
    fn act(
        &mut self,
        input: &PeriodInput,
        sensed: &Sensed,
        send: impl FnOnce(&ActuatorCommand),
    ) -> PeriodOutput {
        let period = self.config.period;
        let Sensed {
            dt,
            ref theta_b,
            ref omega_b,
            detected,
            mut warnings,
            ..
        } = *sensed;
        // 4. Supervisor.
        let faults_before = self.supervisor.faults;
        let touchdown_posture = self.gait.touchdown.start_posture();
        let actions = self.supervisor.advance(&SupervisorInput {
            now_us: input.time_us,
            command: input.command,
            detected,
            theta_b: *theta_b,
            omega_b: *omega_b,
            initial_posture: self.gait.initial_posture,
            touchdown_posture,
            takeoff_end: self.gait.takeoff_end,
            touchdown_start: self.gait.touchdown_start,
            toe_down: self.observer.mode.is_stance(),
            // Still on the toe only because the liftoff has not been seen yet (the observer
            // tests for it each period after the switch to the flight gait): not a landing.
            ground_contact: self.observer.mode != ContactMode::Flight
                && !self.observer.liftoff_pending,
            contact_imminent: self.config.anticipate_touchdown
                && self.observer.contact_within(&self.model, theta_b, period),
            heel_down: self.observer.mode == ContactMode::HeelDown,
        });
        if actions.command_rejected {
            warnings.insert(WarningFlags::COMMAND_REJECTED);
        }
        #[cfg(feature = "defmt")]
        if self.supervisor.faults != faults_before {
            defmt::warn!(
                "fault {=u16:#x} at {=u32} us, phase {}",
                self.supervisor.faults.0,
                input.time_us,
                self.supervisor.phase
            );
        }
        #[cfg(not(feature = "defmt"))]
        let _ = faults_before;
        if actions.restart_observer && theta_b.iter().all(|v| v.is_finite()) {
            self.observer = Observer::at_rest(self.config.observer, &self.model, theta_b);
            self.actuator_torque = [0.0; JOINT_COUNT];
        }
        if actions.enter_flight {
            self.observer.expect_liftoff();
        }
        if actions.force_touchdown {
            warnings.insert(WarningFlags::TOUCHDOWN_FORCED);
            if let ObserverEvent::ToeTouchdown { theta1, sigma, .. } =
                self.observer.force_touchdown(&self.model, theta_b, omega_b)
            {
                if self.supervisor.landing.is_none() {
                    self.supervisor.landing =
                        Some(predict_landing(&self.landing_constants, theta1, sigma));
                }
            }
        }
        if !detected.is_empty() && !self.supervisor.phase.torque_on() {
            warnings.insert(WarningFlags::IDLE_FAULT);
        }

        // 5. Law (20) and the torque limit.
        let phase = self.supervisor.phase;
        let limits = self.joint_limits(self.sensing.supply());
        let mut motion = Motion {
            dynamics: PhaseDynamics {
                support: Support::Stance,
                mass: [[0.0; 4]; 4],
                bias: [0.0; 4],
            },
            a_b: [0.0; JOINT_COUNT],
            tau1: 0.0,
            heel_held: true,
        };
        let law = if phase.torque_on() {
            self.law(
                phase,
                input.time_us,
                (theta_b, omega_b),
                &limits,
                &mut motion,
            )
        } else {
            LawResult {
                requested: [0.0; JOINT_COUNT],
                commanded: [0.0; JOINT_COUNT],
                support: Support::Stance,
                heel_held: true,
                saturated: false,
                contact_alpha: 1.0,
                finite: true,
            }
        };
        if law.saturated {
            warnings.insert(WarningFlags::TORQUE_SATURATED);
        }
        if law.contact_alpha < 1.0 {
            warnings.insert(WarningFlags::CONTACT_LIMITED);
        }
        if !law.finite && phase.torque_on() {
            self.latch_non_finite(input.time_us, theta_b, omega_b, &touchdown_posture);
        }

        // 6. Wheel commands.
        let torque_on = self.supervisor.phase.torque_on() && self.supervisor.faults.is_empty();
        let (commanded, moving_speed) = if torque_on {
            (
                law.commanded,
                joints::wheel_commands(
                    &self.config.calibration,
                    &law.commanded,
                    self.sensing.supply(),
                ),
            )
        } else {
            ([0.0; JOINT_COUNT], [0u16; SERVO_COUNT])
        };
        let actuator = ActuatorCommand {
            ids: servo_ids(&self.config.calibration),
            moving_speed,
            torque: if torque_on {
                TorqueRequest::Enable
            } else {
                TorqueRequest::Disable
            },
        };
        send(&actuator);

        // 7. The motion the commands give, for the next period (from the servos' torque at
        // this period's start: before the lag's update).
        let predicted = if torque_on {
            self.predict(&motion, &law)
        } else {
            Predicted {
                accel: [0.0; JOINT_COUNT],
                accel_start: [0.0; JOINT_COUNT],
                heel_load: 0.0,
            }
        };
        self.update_actuator_estimate(&commanded, dt);

        // 8. Telemetry.
        let mut low_volts = f32::INFINITY;
        for s in self.sensing.supply() {
            if s.volts < low_volts {
                low_volts = s.volts;
            }
        }
        let telemetry = TelemetryRecord {
            sequence: self.sequence,
            time_us: input.time_us,
            phase: self.supervisor.phase,
            mode: self.observer.mode,
            torque_enabled: torque_on,
            measured: sensed.measured,
            rate_from_position: sensed.rate_from_position,
            faults: self.supervisor.faults,
            warnings,
            theta_b: *theta_b,
            rate_register: sensed.rate_register,
            rate: *omega_b,
            theta1: self.observer.theta1,
            theta1_dot: self.observer.theta1_dot,
            momentum: self.observer.momentum,
            torque_requested: law.requested,
            torque_commanded: commanded,
            torque_measured: sensed.torque,
            wheel: moving_speed,
            landing: self.supervisor.landing,
            supply_voltage: if low_volts.is_finite() {
                low_volts
            } else {
                0.0
            },
        };
        self.sequence = self.sequence.wrapping_add(1);
        self.last = Some(Last {
            time_us: input.time_us,
            theta_b: *theta_b,
            omega_b: *omega_b,
            accel: predicted.accel,
            accel_start: predicted.accel_start,
            support: law.support,
            heel_held: law.heel_held,
            heel_load: predicted.heel_load,
            torque_on,
        });
        PeriodOutput {
            actuator,
            telemetry,
            faults: self.supervisor.faults,
        }
    }

    /// Rates that came from position differences, refined with the accelerations at the start
    /// and the end of the period (`joints::refine_rate`, docs/firmware.md §Sensing): the law's
    /// start prediction, and the end one from it and the law's mean prediction through the
    /// servos' lag ([`ActuatorLag::end_acceleration`]), both at the previous period's state.
    /// (Evaluating the model again at the new state, two passes, cost ≈ 100 k cycles a takeoff
    /// period on the ATmega128 and landed fewer sweep runs: docs/firmware.md §10, round 6.)
    #[inline(never)]
    fn refine_rates(&mut self, s: &joints::SensingResult, dt: f32) -> [f32; JOINT_COUNT] {
        let mut omega = s.sample.rate;
        let Some(l) = &self.last else {
            return omega;
        };
        if s.sample.rate_from_position == 0 || !l.torque_on {
            return omega;
        }
        let sat_rate = self.config.sensing.saturation_rate();
        for j in 0..JOINT_COUNT {
            let mean = s.sample.mean_rate[j];
            if s.sample.rate_from_position & (1 << j) == 0 || !mean.is_finite() {
                continue;
            }
            let bound = (s.sample.saturated & (1 << j) != 0).then(|| {
                if s.sample.rate_register[j] < 0.0 {
                    -sat_rate
                } else {
                    sat_rate
                }
            });
            let a1 = self.lag.end_acceleration(l.accel_start[j], l.accel[j]);
            let w = joints::refine_rate(mean, l.accel_start[j], a1, dt, bound);
            if w.is_finite() {
                omega[j] = w;
            }
        }
        self.sensing.set_latest_rates(&omega);
        omega
    }

    /// Latches NON_FINITE now (the law gave a non-finite torque): no torque this period. Out
    /// of line: its supervisor input stays out of `period`'s frame, which is on the
    /// ATmega128's deepest stack path.
    #[inline(never)]
    fn latch_non_finite(
        &mut self,
        now_us: u32,
        theta_b: &[f32; JOINT_COUNT],
        omega_b: &[f32; JOINT_COUNT],
        touchdown_posture: &[f32; JOINT_COUNT],
    ) {
        let _ = self.supervisor.advance(&SupervisorInput {
            now_us,
            command: crate::io::Command::None,
            detected: FaultFlags(FaultFlags::NON_FINITE),
            theta_b: *theta_b,
            omega_b: *omega_b,
            initial_posture: self.gait.initial_posture,
            touchdown_posture: *touchdown_posture,
            takeoff_end: self.gait.takeoff_end,
            touchdown_start: self.gait.touchdown_start,
            toe_down: false,
            ground_contact: false,
            contact_imminent: false,
            heel_down: false,
        });
    }

    /// Joint torque limits at the servos' supplies: the joint's servo count times the lowest
    /// stall torque among them (the stall torque grows with the voltage), at most the limit.
    fn joint_limits(&self, supply: &[ServoSupply; SERVO_COUNT]) -> [f32; JOINT_COUNT] {
        let table = &self.config.calibration;
        core::array::from_fn(|j| {
            let mut count = 0u8;
            let mut low = f32::INFINITY;
            for i in 0..SERVO_COUNT {
                if table[i].joint.index() == j {
                    count = count.saturating_add(1);
                    if supply[i].stall < low {
                        low = supply[i].stall;
                    }
                }
            }
            self.config.actuation.joint_limit(count, low)
        })
    }

    /// The lag's factors for the configured time constant and period (`config` is public).
    fn refresh_lag(&mut self) {
        let (tau, period) = (self.config.actuator_time_constant, self.config.period);
        if self.lag.tau != tau || self.lag.period != period {
            self.lag = ActuatorLag::new(tau, period);
        }
    }

    /// First-order lag of the servo torque toward the command, over one period.
    fn update_actuator_estimate(&mut self, commanded: &[f32; JOINT_COUNT], dt: f32) {
        let k = self.lag.step_over(dt);
        for j in 0..JOINT_COUNT {
            self.actuator_torque[j] += k * (commanded[j] - self.actuator_torque[j]);
        }
    }

    /// The mean torque the servos will give over the next period if `u` is commanded now.
    fn mean_applied_torque(&self, u: &[f32; JOINT_COUNT]) -> [f32; JOINT_COUNT] {
        let lag = self.lag.mean;
        core::array::from_fn(|j| u[j] + (self.actuator_torque[j] - u[j]) * lag)
    }

    /// Reference, gains and support of the current phase at the gait clock (out of line: its
    /// two gait evaluations stay out of the law's frame).
    #[inline(never)]
    fn reference(&self, phase: Phase, now_us: u32) -> (Reference<f32>, Gains<f32>, Support) {
        let t = self.supervisor.gait_time(now_us);
        let period = self.config.period;
        // θ̈_b^d as the mean over the coming period: with the acceleration held for a period,
        // this tracks θ̇_b^d exactly at the samples (docs/firmware.md §Control).
        let with_mean_accel = |g: GaitPhase, tau: f32| self.gait.phase(g).over_period(tau, period);
        match phase {
            Phase::StandUp => {
                let (theta, theta_dot, theta_ddot) = self
                    .supervisor
                    .standup_reference(now_us, &self.gait.initial_posture);
                (
                    Reference {
                        theta,
                        theta_dot,
                        theta_ddot,
                    },
                    self.gains[3],
                    Support::Stance,
                )
            }
            Phase::Ready => (
                Reference {
                    theta: self.gait.initial_posture,
                    theta_dot: [0.0; JOINT_COUNT],
                    theta_ddot: [0.0; JOINT_COUNT],
                },
                self.gains[3],
                Support::Stance,
            ),
            Phase::Takeoff => (
                with_mean_accel(GaitPhase::Takeoff, t),
                self.gains[0],
                Support::Stance,
            ),
            Phase::Flight => (
                with_mean_accel(GaitPhase::Flight, t - self.gait.takeoff_end),
                self.gains[1],
                Support::Flight,
            ),
            _ => (
                self.gait.touchdown.start(),
                self.gains[2],
                // On the heel with the toe still up the foot turns freely about the ankle:
                // the pinned-toe model would spin it (docs/firmware.md §4).
                if self.observer.mode == ContactMode::HeelContact {
                    Support::Flight
                } else {
                    Support::Stance
                },
            ),
        }
    }

    /// The law's configuration and dynamics at (θ1, θ_b). M depends on the shape alone: it is
    /// made from the shape's configuration (or taken from the observer's held heel, the same
    /// values). So does the flight's bias V_f (angle differences q_j − q_k only), and the
    /// flight's configuration is the shape's (θ1 = 0: no sin/cos of θ1 and no rotation);
    /// stance's G_s and contact terms take the absolute angles, the shape turned by θ1.
    /// Out of line: the shape's temporaries stay out of the law's frame, which is on the
    /// ATmega128's deepest stack path.
    #[inline(never)]
    fn law_dynamics(
        &self,
        support: Support,
        theta_b: &[f32; JOINT_COUNT],
        theta_dot: &[f32; 4],
        cfg: &mut Configuration<f32>,
        dynamics: &mut PhaseDynamics<f32>,
    ) {
        let shape = self.observer.shape_configuration(theta_b);
        // Filled in place (each matrix passed by value is a 64-byte copy on the ATmega128).
        dynamics.support = support;
        let held =
            support == Support::Stance && self.observer.held_mass(theta_b, &mut dynamics.mass);
        if !held {
            PhaseDynamics::write_mass_of(&self.model, support, &shape, &mut dynamics.mass);
        }
        match support {
            Support::Stance => shape.with_foot_into(self.observer.theta1, cfg),
            Support::Flight => *cfg = shape,
        }
        dynamics.set_bias(&self.model, cfg, theta_dot);
    }

    /// Law (20) at the period's state and the torque limit: the commands, and in `motion`
    /// what [`Self::predict`] takes from the law.
    #[inline(never)]
    fn law(
        &self,
        phase: Phase,
        now_us: u32,
        (theta_b, omega_b): (&[f32; JOINT_COUNT], &[f32; JOINT_COUNT]),
        limits: &[f32; JOINT_COUNT],
        motion: &mut Motion,
    ) -> LawResult {
        let (reference, gains, support) = self.reference(phase, now_us);
        let theta_dot = [self.observer.theta1_dot, omega_b[0], omega_b[1], omega_b[2]];
        let mut cfg = Configuration {
            theta: [0.0; 4],
            sin_q: [0.0; 4],
            cos_q: [0.0; 4],
        };
        let dynamics = &mut motion.dynamics;
        self.law_dynamics(support, theta_b, &theta_dot, &mut cfg, dynamics);
        let a_b = control::shape_acceleration(&cfg.theta, &theta_dot, &reference, &gains);
        let heel_held = support == Support::Stance && self.observer.mode == ContactMode::HeelDown;
        let (a_b, contact_alpha) = match (&self.config.contact_limits, support) {
            (Some(limits), Support::Stance) => control::limit_for_contact(
                &self.model,
                dynamics,
                &cfg,
                &theta_dot,
                &a_b,
                heel_held,
                limits,
            ),
            _ => (a_b, 1.0),
        };
        let (out, tau1) = if heel_held {
            dynamics.law_heel_down(&a_b)
        } else {
            (dynamics.law(0.0, &a_b), 0.0)
        };
        let requested = out.torques;
        let mut saturated = false;
        let mut finite = true;
        let commanded: [f32; JOINT_COUNT] = core::array::from_fn(|j| {
            let u = requested[j];
            if !u.is_finite() {
                finite = false;
                return 0.0;
            }
            let c = self.config.actuation.saturate(u, limits[j]);
            if c != u {
                saturated = true;
            }
            c
        });
        motion.a_b = a_b;
        motion.tau1 = tau1;
        motion.heel_held = heel_held;
        LawResult {
            requested,
            commanded,
            support,
            heel_held,
            contact_alpha,
            saturated,
            finite,
        }
    }

    /// The motion the law's command gives over the period (through the servos' lag) and the
    /// one their present torque gives now: from the law's own a_b by one solve when the
    /// command is the law's. Nothing in this period's commands depends on it.
    #[inline(never)]
    fn predict(&self, motion: &Motion, law: &LawResult) -> Predicted {
        let Motion {
            ref dynamics,
            a_b,
            tau1,
            heel_held,
        } = *motion;
        let commanded = &law.commanded;
        let blended = (!law.saturated && law.finite)
            .then(|| {
                dynamics.blend_accelerations(
                    (&a_b, commanded, tau1),
                    &self.actuator_torque,
                    self.lag.mean,
                    heel_held,
                )
            })
            .flatten();
        let [for_command, at_start] = blended.unwrap_or_else(|| {
            let applied = self.mean_applied_torque(commanded);
            dynamics.shape_accelerations([&applied, &self.actuator_torque], heel_held, 0.0)
        });
        let (accel, heel_load) = for_command
            .filter(|(a, t)| a.iter().all(|v| v.is_finite()) && t.is_finite())
            .unwrap_or((a_b, 0.0));
        let accel_start = at_start
            .map(|(a, _)| a)
            .filter(|a| a.iter().all(|v| v.is_finite()))
            .unwrap_or(accel);
        Predicted {
            accel,
            accel_start,
            heel_load: if heel_held { heel_load } else { 0.0 },
        }
    }
}

#[cfg(test)]
mod tests;
