//! Registers of two servos per joint → one joint angle, rate and torque per period.
//!
//! Rates (docs/firmware.md §Sensing): Present Speed is fine-grained (0.0116 rad/s per unit)
//! and instantaneous but saturates at 1023 units (11.9 rad/s), below the 15–25 rad/s of a
//! jump; the position difference over the period is never saturated but coarse (one tick,
//! 0.0051 rad, per 10 ms is 0.51 rad/s) and is the *mean* rate over the period, i.e. half a
//! period old. The fused estimate uses the register when it is below saturation and agrees
//! with the position difference (trapezoid check), and otherwise the position difference
//! advanced by half a period with the acceleration the controller predicted for the torques
//! it applied, kept at or above the saturation speed in the register's direction (a saturated
//! register is still a bound).

use super::{ServoCalibration, ServoSupply, StallTorque, JOINT_COUNT, SERVO_COUNT};
use crate::io::{ServoFeedback, ServoReadings};
use brail_protocol::units;

/// Where joint rates come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum RateSource {
    /// Present Speed when unsaturated and consistent, the position difference otherwise.
    Fused,
    /// Position differences only (for servo firmware whose wheel-mode Present Speed reports
    /// the output ratio instead of the speed, as the e-manual says of wheel mode).
    PositionDifference,
    /// Present Speed only (saturates at 11.9 rad/s; for comparison).
    Register,
}

/// Sensing thresholds. The defaults are argued in docs/firmware.md §Sensing.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct SensingConfig {
    pub rate_source: RateSource,
    /// Present Speed magnitude (units) at or above which the register counts as saturated.
    pub speed_saturation_units: u16,
    /// How far, in position ticks, the measured angle change may differ from the trapezoid
    /// of the two speed readings before the register is not trusted.
    pub consistency_ticks: f32,
    /// Right/left angle gap that raises a warning, rad.
    pub leg_angle_warning: f32,
    /// Right/left angle gap that is a fault after `leg_fault_periods` periods in a row, rad.
    pub leg_angle_fault: f32,
    pub leg_fault_periods: u8,
    /// Right/left rate gap that raises a warning, rad/s.
    pub leg_rate_warning: f32,
    /// Periods in a row without a reply that make a servo missing (a fault).
    pub missing_periods: u8,
    /// Present Voltage outside [min, max] V is a fault.
    pub voltage_min: f32,
    pub voltage_max: f32,
}

/// When each servo's READ request reaches it, µs after the period's start, on the product
/// loop's bus schedule at 1 Mbit/s with Return Delay Time 0 and no retries (docs/bus.md): the
/// k-th READ (8 bytes, 80 µs) is in 80 + 242·k µs after the start (each earlier READ and its
/// 14-byte reply, 220 µs, plus a 22 µs turnaround). The bus master measures the times of its
/// own requests (`ServoReadings::request_us`); these are for readings without them.
pub const NOMINAL_REQUEST_US: [u16; SERVO_COUNT] = [80, 322, 564, 806, 1048, 1290];

/// How old a servo's registers are when its READ request reaches it, on average, µs: the
/// servo answers with those of its last control tick, which falls anywhere in the
/// millisecond before (`CONTROL_TICK`: 1 ms, the AX/RX control interrupt).
pub const REGISTER_AGE_US: i32 = 500;

/// The sample's θ_b and the rates `omega` moved from the joints' mean measurement times
/// ([`JointSample::sample_time`]) to the period's start: θ ← θ − θ̇·t̄, θ̇ ← θ̇ − a·t̄ with
/// `accel` the predicted shape acceleration; unmeasured joints as they are. The ankle, knee and
/// hip registers are then of one instant, as the model takes them: with the default schedule
/// the hips' are 1 ms newer than the ankles', worth 0.02 rad at the takeoff's 20 rad/s.
pub fn to_period_start(
    sample: &JointSample,
    omega: &[f32; JOINT_COUNT],
    accel: &[f32; JOINT_COUNT],
) -> ([f32; JOINT_COUNT], [f32; JOINT_COUNT]) {
    let mut out = (sample.theta, *omega);
    for j in 0..JOINT_COUNT {
        if sample.measured & (1 << j) == 0 {
            continue;
        }
        let t = sample.sample_time[j];
        out.0[j] -= omega[j] * t;
        out.1[j] -= accel[j] * t;
    }
    out
}

impl SensingConfig {
    /// The Present Speed magnitude at which the register counts as saturated, rad/s.
    pub fn saturation_rate(&self) -> f32 {
        self.speed_saturation_units as f32 * units::RAD_S_PER_SPEED_UNIT
    }
}

impl Default for SensingConfig {
    fn default() -> Self {
        SensingConfig {
            rate_source: RateSource::Fused,
            speed_saturation_units: 1000,
            consistency_ticks: 2.5,
            leg_angle_warning: 0.035,
            leg_angle_fault: 0.15,
            leg_fault_periods: 3,
            leg_rate_warning: 3.0,
            missing_periods: 3,
            voltage_min: 10.0,
            voltage_max: 21.0,
        }
    }
}

/// Sensing conditions of one period (not faults by themselves).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct SensingWarnings(pub u16);

impl SensingWarnings {
    /// The two legs' angles differ by more than the warning threshold.
    pub const LEG_ANGLE_GAP: u16 = 1 << 0;
    /// The two legs' speed readings differ by more than the warning threshold.
    pub const LEG_RATE_GAP: u16 = 1 << 1;
    /// A joint had no reply from either servo: its angle and rate are predicted.
    pub const JOINT_UNMEASURED: u16 = 1 << 2;
    /// A speed register disagreed with the position difference and was not used.
    pub const RATE_INCONSISTENT: u16 = 1 << 3;
    /// A speed register was saturated; the rate comes from the position difference.
    pub const SPEED_SATURATED: u16 = 1 << 4;
    /// A servo did not reply this period (fewer than `missing_periods` in a row).
    pub const SERVO_SILENT: u16 = 1 << 5;

    pub fn contains(self, bit: u16) -> bool {
        self.0 & bit != 0
    }
}

/// One joint-level sample.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct JointSample {
    /// θ_b, rad: the mean of the servos that answered (predicted if none did).
    pub theta: [f32; JOINT_COUNT],
    /// Present Speed as a joint rate, rad/s (mean of the servos that answered; NaN if none).
    pub rate_register: [f32; JOINT_COUNT],
    /// The fused rate estimate θ̇_b, rad/s.
    pub rate: [f32; JOINT_COUNT],
    /// Joint torque from Present Load (both servos), N·m (NaN if neither answered).
    pub torque: [f32; JOINT_COUNT],
    /// Δθ_b/Δt over the period, rad/s (NaN without a previous measured sample).
    pub mean_rate: [f32; JOINT_COUNT],
    /// Bit j set: joint j's rate came from the position difference this period.
    pub rate_from_position: u8,
    /// Bit j set: a speed register of joint j was saturated.
    pub saturated: u8,
    /// Bit j set: joint j was measured (at least one servo answered).
    pub measured: u8,
    /// When joint j's registers were measured, s after the period's start: the mean over the
    /// servos that answered of their request's time less [`REGISTER_AGE_US`] (0 if none did).
    pub sample_time: [f32; JOINT_COUNT],
}

/// What [`Sensing::update`] found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensingResult {
    pub sample: JointSample,
    pub warnings: SensingWarnings,
    /// Bit i: servo i has been silent for `missing_periods` periods or more.
    pub missing: u8,
    /// Some joint's legs disagreed beyond the fault threshold for long enough.
    pub leg_fault: bool,
    /// A reported voltage was outside the allowed range.
    pub voltage_fault: bool,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Previous {
    theta: [f32; JOINT_COUNT],
    rate: [f32; JOINT_COUNT],
    rate_register: [f32; JOINT_COUNT],
    /// The register was unsaturated (usable in the trapezoid check).
    register_ok: [bool; JOINT_COUNT],
    measured: [bool; JOINT_COUNT],
}

/// Sensing state carried between periods.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sensing {
    pub config: SensingConfig,
    prev: Option<Previous>,
    silent: [u8; SERVO_COUNT],
    leg_gap_periods: [u8; JOINT_COUNT],
    supply: [ServoSupply; SERVO_COUNT],
    /// The stall torque `supply` was made with (None: not yet, at the first update).
    supply_stall: Option<StallTorque>,
    /// The Present Voltage readings `supply` was made from (None: the nominal).
    volts_register: [Option<u8>; SERVO_COUNT],
    /// Rates to use for saturated registers at the first sample (a seeded start).
    first_rate_hint: Option<[f32; JOINT_COUNT]>,
}

/// The rate at the end of a period from its mean rate and the accelerations at its start and
/// end, a linear acceleration profile: ω(t+dt) = Δθ/dt + dt (a0/6 + a1/3). With `bound`
/// (a saturated register's speed and direction) the magnitude is kept at or above it.
pub fn refine_rate(mean_rate: f32, a0: f32, a1: f32, dt: f32, bound: Option<f32>) -> f32 {
    let w = mean_rate + dt * (a0 * (1.0 / 6.0) + a1 * (1.0 / 3.0));
    match bound {
        Some(b) if b > 0.0 && w < b => b,
        Some(b) if b < 0.0 && w > b => b,
        _ => w,
    }
}

/// One joint's registers summed over the servos that answered, in the joint's direction:
/// positions, speeds and loads in integer register units, so that a joint costs one
/// conversion and one scale per quantity instead of one per servo (float arithmetic is
/// ~100 cycles an operation on the ATmega128).
#[derive(Clone, Copy, Default)]
struct JointSums {
    /// Servos that answered.
    n: u8,
    /// Σ angle_at_center, rad.
    center_angle: f32,
    /// Σ sign · (position − centre), ticks.
    ticks: i16,
    /// Σ sign · Present Speed, units.
    speed: i16,
    /// Σ sign · Present Load of the servos at the first one's stall torque `load_stall`, units:
    /// a joint's two servos usually share their supply, and then the sum costs one conversion
    /// and one product.
    load_units: i16,
    load_stall: f32,
    /// Σ sign · Present Load · stall torque of the others, N·m per 1023 units.
    load_other: f32,
    /// Σ sample time, µs.
    time_us: i32,
    /// Some servo's speed register was at or above the saturation threshold.
    saturated: bool,
    /// The first two servos' (angle_at_center, signed ticks, signed speed), for the leg gaps.
    legs: [(f32, i16, i16); 2],
}

impl JointSums {
    fn add(
        &mut self,
        cal: &ServoCalibration,
        fb: &ServoFeedback,
        stall: f32,
        cfg: &SensingConfig,
        request_us: u16,
    ) {
        let ticks = cal.signed_ticks(fb.present_position);
        let speed = cal.signed_units(fb.present_speed);
        if (self.n as usize) < self.legs.len() {
            self.legs[self.n as usize] = (cal.angle_at_center, ticks, speed);
        }
        self.n = self.n.saturating_add(1);
        self.center_angle += cal.angle_at_center;
        // |Σ| ≤ 2 · 1023 for the two servos of a joint; saturate for a misconfigured table.
        self.ticks = self.ticks.saturating_add(ticks);
        self.speed = self.speed.saturating_add(speed);
        let load = cal.signed_units(fb.present_load);
        if self.n == 1 {
            self.load_stall = stall;
        }
        if stall.to_bits() == self.load_stall.to_bits() {
            self.load_units = self.load_units.saturating_add(load);
        } else {
            self.load_other += load as f32 * stall;
        }
        self.time_us += request_us as i32 - REGISTER_AGE_US;
        self.saturated |= fb.present_speed & units::MAGNITUDE_MAX >= cfg.speed_saturation_units;
    }

    /// Σ sign · Present Load · stall torque, N·m per 1023 units.
    fn load_torque(&self) -> f32 {
        self.load_units as f32 * self.load_stall + self.load_other
    }

    /// The two legs' angle and speed gaps (rad, rad/s), when both answered.
    fn leg_gaps(&self) -> Option<(f32, f32)> {
        if self.n < 2 {
            return None;
        }
        let [(c0, t0, w0), (c1, t1, w1)] = self.legs;
        let gap = (c0 - c1) + (t0 - t1) as f32 * units::RAD_PER_POSITION_TICK;
        let rate_gap = (w0 - w1) as f32 * units::RAD_S_PER_SPEED_UNIT;
        Some((abs(gap), abs(rate_gap)))
    }
}

/// The period's constants of the rate estimate, computed once for the three joints (a float
/// operation is ~100 cycles on the ATmega128, a divide ~480).
struct PeriodTimes {
    /// 1/dt (0 for dt ≤ 0, when no mean rate is formed).
    inv_dt: f32,
    half_dt: f32,
    quarter_dt: f32,
    /// The speed register's saturation threshold, rad/s.
    saturation_rate: f32,
    /// The trapezoid check's quantisation allowance, rad.
    consistency_rad: f32,
}

impl PeriodTimes {
    fn new(cfg: &SensingConfig, dt: f32) -> Self {
        PeriodTimes {
            inv_dt: if dt > 0.0 { 1.0 / dt } else { 0.0 },
            half_dt: 0.5 * dt,
            quarter_dt: 0.25 * dt,
            saturation_rate: cfg.saturation_rate(),
            consistency_rad: cfg.consistency_ticks * units::RAD_PER_POSITION_TICK,
        }
    }
}

/// The scales from a joint's sums to its means: 1/n, and the register units folded in.
struct MeanScales {
    mean: f32,
    /// Speed units → rad/s, over n.
    speed: f32,
    /// µs → s, over n.
    time: f32,
    /// Load units × stall torque → joint torque: each servo carries half the joint's
    /// torque, and Present Load is in 1/1023 of the stall torque (\[EM\] *Present Load*).
    torque: f32,
}

impl MeanScales {
    /// One or two servos per joint: constants, without a divide (~480 cycles on the
    /// ATmega128) or a multiply.
    fn for_servos(n: u8) -> Self {
        match n {
            1 => Self::of(1.0),
            2 => Self::of(0.5),
            _ => Self::of(1.0 / n as f32),
        }
    }

    #[inline(always)]
    fn of(inv_n: f32) -> Self {
        MeanScales {
            mean: inv_n,
            speed: units::RAD_S_PER_SPEED_UNIT * inv_n,
            time: 1e-6 * inv_n,
            torque: 2.0 / units::MAGNITUDE_MAX as f32 * inv_n,
        }
    }
}

fn abs(x: f32) -> f32 {
    if x < 0.0 {
        -x
    } else {
        x
    }
}

impl Sensing {
    pub fn new(config: SensingConfig, nominal_voltage: f32) -> Self {
        Sensing {
            config,
            prev: None,
            silent: [0; SERVO_COUNT],
            leg_gap_periods: [0; JOINT_COUNT],
            supply: [ServoSupply::new(&StallTorque::PAPER, nominal_voltage); SERVO_COUNT],
            supply_stall: None,
            volts_register: [None; SERVO_COUNT],
            first_rate_hint: None,
        }
    }

    /// For a start in mid-motion (SIL scenarios that begin in the air): the rates to take for
    /// saturated speed registers at the first sample, which has no position difference.
    pub fn hint_first_rates(&mut self, rates: [f32; JOINT_COUNT]) {
        self.first_rate_hint = Some(rates);
    }

    /// Replaces the stored rate estimates of the latest sample (after the firmware refined
    /// them), so that a joint that goes unmeasured is predicted from the refined values.
    pub fn set_latest_rates(&mut self, rates: &[f32; JOINT_COUNT]) {
        if let Some(p) = &mut self.prev {
            p.rate = *rates;
        }
    }

    /// Each servo's supply after the latest update: its voltage (last reported, else the
    /// nominal) and the stall torque there. Read from here rather than returned with each
    /// update: the period's result stays alive across the observer's step, on the
    /// ATmega128's deepest stack path.
    pub fn supply(&self) -> &[ServoSupply; SERVO_COUNT] {
        &self.supply
    }

    /// Forgets the previous sample (after the torque was off, say).
    pub fn reset_history(&mut self) {
        self.prev = None;
    }

    /// One period: `dt` is the time since the previous sample (s, already sanitised by the
    /// caller), `accel` the shape acceleration the controller predicted over it (rad/s²).
    #[inline(never)]
    pub fn update(
        &mut self,
        table: &[ServoCalibration; SERVO_COUNT],
        stall: &StallTorque,
        readings: &ServoReadings,
        dt: f32,
        accel: &[f32; JOINT_COUNT],
    ) -> SensingResult {
        // The supplies are remade only when the stall torque's setting is not theirs.
        if self.supply_stall != Some(*stall) {
            for s in &mut self.supply {
                *s = ServoSupply::new(stall, s.volts);
            }
            self.supply_stall = Some(*stall);
        }
        let cfg = &self.config;
        let mut warnings = 0u16;
        let mut missing = 0u8;
        // Voltage: keep the last reported value per servo.
        let mut voltage_fault = false;
        for i in 0..SERVO_COUNT {
            // A reading equal to the last one kept is in range: no conversion, no compare.
            match readings.voltage[i] {
                Some(raw) if Some(raw) != self.volts_register[i] => {
                    let v = units::voltage_from_register(raw);
                    if v < cfg.voltage_min || v > cfg.voltage_max {
                        voltage_fault = true;
                    } else {
                        self.supply[i] = ServoSupply::new(stall, v);
                        self.volts_register[i] = Some(raw);
                    }
                }
                _ => {}
            }
            match readings.feedback[i] {
                Some(_) => self.silent[i] = 0,
                None => {
                    self.silent[i] = self.silent[i].saturating_add(1);
                    warnings |= SensingWarnings::SERVO_SILENT;
                    if self.silent[i] >= cfg.missing_periods {
                        missing |= 1 << i;
                    }
                }
            }
        }

        let mut sample = JointSample {
            theta: [0.0; JOINT_COUNT],
            rate_register: [f32::NAN; JOINT_COUNT],
            rate: [0.0; JOINT_COUNT],
            torque: [f32::NAN; JOINT_COUNT],
            mean_rate: [f32::NAN; JOINT_COUNT],
            rate_from_position: 0,
            saturated: 0,
            measured: 0,
            sample_time: [0.0; JOINT_COUNT],
        };
        let mut next = Previous {
            theta: [0.0; JOINT_COUNT],
            rate: [0.0; JOINT_COUNT],
            rate_register: [f32::NAN; JOINT_COUNT],
            register_ok: [false; JOINT_COUNT],
            measured: [false; JOINT_COUNT],
        };
        let mut leg_fault = false;
        let times = PeriodTimes::new(cfg, dt);
        for j in 0..JOINT_COUNT {
            let (w, fault) = self.joint(
                j,
                table,
                readings,
                (dt, accel[j]),
                &times,
                &mut sample,
                &mut next,
            );
            warnings |= w;
            leg_fault |= fault;
        }
        self.prev = Some(next);
        self.first_rate_hint = None;
        SensingResult {
            sample,
            warnings: SensingWarnings(warnings),
            missing,
            leg_fault,
            voltage_fault,
        }
    }

    /// Joint `j` of [`Self::update`]: its servos' registers summed and fused into `sample`
    /// and `next`; returns its warnings and whether its legs' gap is a fault. Out of line:
    /// in `update`'s frame (≈ 250 bytes with the sample and the next state) every slot past
    /// the first 64 bytes costs the ATmega128 a frame-pointer adjustment (8 instructions) per
    /// access, a third of `update`'s own cycles (docs/firmware.md §10, round 12).
    #[inline(never)]
    #[allow(clippy::too_many_arguments)]
    fn joint(
        &mut self,
        j: usize,
        table: &[ServoCalibration; SERVO_COUNT],
        readings: &ServoReadings,
        (dt, accel): (f32, f32),
        times: &PeriodTimes,
        sample: &mut JointSample,
        next: &mut Previous,
    ) -> (u16, bool) {
        let cfg = &self.config;
        let mut warnings = 0u16;
        let mut leg_fault = false;
        // Each servo saturates in its own frame; the joint register is trusted only if none
        // of its servos is saturated.
        let mut sums = JointSums::default();
        for i in 0..SERVO_COUNT {
            let cal = &table[i];
            if cal.joint.index() != j {
                continue;
            }
            if let Some(fb) = &readings.feedback[i] {
                sums.add(cal, fb, self.supply[i].stall, cfg, readings.request_us[i]);
            }
        }
        let (n, saturated) = (sums.n, sums.saturated);
        // Leg agreement (both legs answered).
        if let Some((gap, rgap)) = sums.leg_gaps() {
            if gap > cfg.leg_angle_warning {
                warnings |= SensingWarnings::LEG_ANGLE_GAP;
            }
            if rgap > cfg.leg_rate_warning && !saturated {
                warnings |= SensingWarnings::LEG_RATE_GAP;
            }
            if gap > cfg.leg_angle_fault {
                self.leg_gap_periods[j] = self.leg_gap_periods[j].saturating_add(1);
            } else {
                self.leg_gap_periods[j] = 0;
            }
            if self.leg_gap_periods[j] >= cfg.leg_fault_periods {
                leg_fault = true;
            }
        }
        if n == 0 {
            // Predict from the previous estimate.
            warnings |= SensingWarnings::JOINT_UNMEASURED;
            let (theta, rate) = match &self.prev {
                Some(p) => (
                    p.theta[j] + p.rate[j] * dt + 0.5 * accel * dt * dt,
                    p.rate[j] + accel * dt,
                ),
                None => (f32::NAN, f32::NAN),
            };
            sample.theta[j] = theta;
            sample.rate[j] = rate;
            next.theta[j] = theta;
            next.rate[j] = rate;
            return (warnings, leg_fault);
        }
        let k = MeanScales::for_servos(n);
        let theta = (sums.center_angle + sums.ticks as f32 * units::RAD_PER_POSITION_TICK) * k.mean;
        let reg = sums.speed as f32 * k.speed;
        sample.sample_time[j] = sums.time_us as f32 * k.time;
        // The mean rate over the period (Δθ/dt), when the previous sample measured j.
        let mean = match &self.prev {
            Some(p) if p.measured[j] && dt > 0.0 => Some((theta - p.theta[j]) * times.inv_dt),
            _ => None,
        };
        let (rate, from_pos, inconsistent) =
            self.fuse(j, theta, reg, mean, saturated, times, accel);
        if let Some(m) = mean {
            sample.mean_rate[j] = m;
        }
        if saturated {
            warnings |= SensingWarnings::SPEED_SATURATED;
            sample.saturated |= 1 << j;
        }
        if inconsistent {
            warnings |= SensingWarnings::RATE_INCONSISTENT;
        }
        sample.theta[j] = theta;
        sample.rate_register[j] = reg;
        sample.rate[j] = rate;
        sample.torque[j] = sums.load_torque() * k.torque;
        sample.measured |= 1 << j;
        if from_pos {
            sample.rate_from_position |= 1 << j;
        }
        next.theta[j] = theta;
        next.rate[j] = rate;
        next.rate_register[j] = reg;
        next.register_ok[j] = !saturated;
        next.measured[j] = true;
        (warnings, leg_fault)
    }

    /// The rate of joint `j` from its angle `theta`, register rate `reg` and mean rate
    /// `mean` over the period: (estimate, from the position difference, register rejected).
    /// A position-difference estimate advances the mean rate by dt/2 with the predicted
    /// acceleration; the firmware refines it with the acceleration at the period's end
    /// ([`refine_rate`]).
    #[allow(clippy::too_many_arguments)]
    fn fuse(
        &self,
        j: usize,
        theta: f32,
        reg: f32,
        mean: Option<f32>,
        saturated: bool,
        times: &PeriodTimes,
        accel: f32,
    ) -> (f32, bool, bool) {
        let sat_rate = times.saturation_rate;
        let bound = |w: f32| -> f32 {
            // A saturated register still bounds |rate| from below, in its direction.
            if !saturated {
                w
            } else if reg > 0.0 {
                if w > sat_rate {
                    w
                } else {
                    sat_rate
                }
            } else if w < -sat_rate {
                w
            } else {
                -sat_rate
            }
        };
        let (prev, mean) = match (&self.prev, mean) {
            (Some(p), Some(mean)) => (p, mean),
            _ => {
                // First sample: only the register (or the seed's rate when saturated).
                let w = match (&self.first_rate_hint, saturated) {
                    (Some(h), true) => bound(h[j]),
                    _ => reg,
                };
                return (w, false, false);
            }
        };
        let delta = theta - prev.theta[j];
        // The mean rate over the period is the rate at its middle: advance it by dt/2.
        let from_position = mean + accel * times.half_dt;
        match self.config.rate_source {
            RateSource::Register => return (reg, false, false),
            RateSource::PositionDifference => return (from_position, true, false),
            RateSource::Fused => {}
        }
        if saturated {
            return (bound(from_position), true, false);
        }
        if !prev.register_ok[j] {
            // Coming out of saturation: nothing to check an unsaturated register against but
            // the position difference, which lags by half a period of large accelerations.
            return (reg, false, false);
        }
        // Trapezoid check: Δθ ≈ dt (ω_prev + ω)/2 when both registers are good, within the
        // quantisation and the trapezoid's error under a changing acceleration, which grows
        // with the change of rate (a quarter of |Δω|·dt covers a step in acceleration).
        let expected = times.half_dt * (prev.rate_register[j] + reg);
        let miss = abs(delta - expected);
        let change = abs(reg - prev.rate_register[j]);
        let tolerance = times.consistency_rad + change * times.quarter_dt;
        if miss <= tolerance {
            (reg, false, false)
        } else {
            (from_position, true, true)
        }
    }
}
