//! One simulated jump: a controller closing the loop on the plant, traced and summarised.
//! [`run`] takes any [`Controller`]: the ideal law (20) at every plant step
//! (`ideal::IdealController`) or the firmware at 100 Hz behind simulated servos
//! (`sil::FirmwareController`).

use crate::ideal::{IdealController, SampledIdeal};
use crate::plant::{Contact, Grf, Plant, PlantEvent, PlantState, StateRecord};
use brail_firmware::gait::GaitPhase;
use brail_firmware::model::Configuration;
use serde::Serialize;

/// What a controller gives the plant for one plant step.
#[derive(Clone, Copy, Debug)]
pub struct ControlStep {
    /// Joint torques to hold over the step, N·m.
    pub torques: [f64; 3],
    /// The gait phase the controller is in (for the trace and figures).
    pub phase: GaitPhase,
    /// The controller's estimate of θ1 at this instant, if it has one.
    pub theta1_estimate: Option<f64>,
}

/// Figures a controller adds to the summary.
#[derive(Clone, Debug, Default, Serialize)]
pub struct ControllerStats {
    /// How often the controller computes a new command, Hz.
    pub rate_hz: f64,
    /// RMS and largest |θ1 estimate − plant θ1| over the samples the controller took, rad.
    pub observer_theta1_rms_rad: Option<f64>,
    pub observer_theta1_max_err_rad: Option<f64>,
    /// Anything else the controller reports (the firmware's landing prediction, faults, …).
    pub details: Option<serde_json::Value>,
}

/// A controller closing the loop on the plant, one plant step at a time.
pub trait Controller {
    /// "ideal", "firmware", ….
    fn label(&self) -> &str;
    /// The posture a stable landing converges to (θ_bl^d of (26)).
    fn landing_posture(&self) -> [f64; 3];
    /// The torques to hold over the next plant step, given the plant now.
    fn control(&mut self, plant: &Plant) -> ControlStep;
    /// How still "at rest" is for this controller: |θ̇| below this, rad/s. The exact-state
    /// controllers settle to 0.01; a controller that senses rates in RX-64 speed units
    /// (0.0116 rad/s) holds the posture with a limit cycle of a unit or two.
    fn rest_rate(&self) -> f64 {
        REST_RATE
    }
    fn stats(&self) -> ControllerStats;
}

impl Controller for IdealController {
    fn label(&self) -> &str {
        "ideal"
    }

    fn landing_posture(&self) -> [f64; 3] {
        self.gait.touchdown.reference(0.0).theta
    }

    fn control(&mut self, plant: &Plant) -> ControlStep {
        let (torques, phase) = self.torques(plant);
        ControlStep {
            torques,
            phase,
            theta1_estimate: None,
        }
    }

    fn stats(&self) -> ControllerStats {
        ControllerStats {
            rate_hz: 0.0,
            ..Default::default()
        }
    }
}

/// One row of trace.csv.
#[derive(Clone, Copy, Debug)]
pub struct TraceRow {
    pub state: PlantState,
    pub phase: GaitPhase,
    pub torques: [f64; 3],
    /// The controller's θ1 estimate (firmware), rad.
    pub theta1_estimate: Option<f64>,
    pub tau1: f64,
    pub sigma: f64,
    pub toe: [f64; 2],
    pub grf: Grf,
}

/// A contact-assumption violation (C2) over an interval.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GrfViolation {
    /// "slip" (|Fx/Fy| above the friction coefficient).
    pub kind: &'static str,
    pub t_start: f64,
    pub t_end: f64,
    pub max_ratio: f64,
    /// Plant steps inside the interval that violated the condition.
    pub steps: usize,
}

impl Controller for SampledIdeal {
    fn label(&self) -> &str {
        "ideal-sampled"
    }

    fn landing_posture(&self) -> [f64; 3] {
        self.ideal.gait.touchdown.reference(0.0).theta
    }

    fn control(&mut self, plant: &Plant) -> ControlStep {
        let (torques, phase) = self.torques(plant, plant.config.dt);
        ControlStep {
            torques,
            phase,
            theta1_estimate: None,
        }
    }

    fn stats(&self) -> ControllerStats {
        ControllerStats {
            rate_hz: 1.0 / (self.period_steps as f64 * 1e-4),
            ..Default::default()
        }
    }
}

/// summary.json (keys are a contract: README and docs/reproduction.md).
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub controller: String,
    pub scenario: String,
    pub plant_dt_s: f64,
    pub duration_s: f64,
    pub takeoff_time_s: Option<f64>,
    pub impact_time_s: Option<f64>,
    pub flight_time_s: Option<f64>,
    pub state_takeoff: Option<StateRecord>,
    pub state_pre_impact: Option<StateRecord>,
    pub state_post_impact: Option<StateRecord>,
    pub state_final: StateRecord,
    pub cm_velocity_takeoff: Option<[f64; 2]>,
    pub sigma_post_impact: Option<f64>,
    pub tau1_peak_nm: f64,
    pub max_height_m: f64,
    /// ζ of eq. (40) at the first touchdown: toe x there minus at the start (positive =
    /// backward).
    pub displacement_m: Option<f64>,
    /// Toe x at the end of the run (after any rebounds), m.
    pub final_toe_x_m: Option<f64>,
    pub max_joint_torque_nm: [f64; 3],
    pub landed_stable: bool,
    pub outcome: String,
    /// Toe liftoffs after the first touchdown (the unilateral toe bouncing), and how high.
    pub toe_rebounds: usize,
    pub max_rebound_height_m: f64,
    pub grf_violations: Vec<GrfViolation>,
    /// The first plant events other than touchdowns (liftoffs, falls), at most 20.
    pub plant_events: Vec<PlantEvent>,
    /// How often the controller computed a command, Hz (the plant rate for `ideal`).
    pub controller_rate_hz: f64,
    /// RMS and largest error of the controller's θ1 estimate over its samples, rad (`null`
    /// for controllers that use the exact state).
    pub observer_theta1_rms_rad: Option<f64>,
    pub observer_theta1_max_err_rad: Option<f64>,
    /// Controller-specific figures (the firmware's landing prediction, faults, saturation).
    pub controller_details: Option<serde_json::Value>,
    /// Byte-level runs only: the servo bus (docs/bus.md).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bus: Option<crate::hil::BusSummary>,
}

/// How long to run and what counts as a stable landing.
#[derive(Clone, Copy, Debug)]
pub struct RunOptions {
    pub duration: f64,
    /// Every how many plant steps a trace row is kept.
    pub trace_every: usize,
}

impl Default for RunOptions {
    fn default() -> Self {
        // Section VI-A: the touchdown phase is run for 5 s after the 0.2867 s jump.
        RunOptions {
            duration: 5.2867,
            trace_every: 10,
        }
    }
}

pub struct JumpResult {
    pub trace: Vec<TraceRow>,
    pub summary: Summary,
}

/// Runs the ideal controller on the plant from its current state.
pub fn run_ideal(
    plant: Plant,
    ctl: &IdealController,
    scenario: &str,
    opts: RunOptions,
) -> JumpResult {
    let mut ctl = *ctl;
    run(plant, &mut ctl, scenario, opts)
}

/// Runs a controller on the plant from its current state.
pub fn run<C: Controller>(
    mut plant: Plant,
    ctl: &mut C,
    scenario: &str,
    opts: RunOptions,
) -> JumpResult {
    let n = (opts.duration / plant.config.dt).round() as usize;
    let mut rec = Recorder::new(&plant, opts.trace_every, n);
    for i in 0..=n {
        let step = ctl.control(&plant);
        let before = plant.events().len();
        let s = *plant.state();
        let report = if i < n && !plant.stopped() {
            plant.step(step.torques)
        } else {
            plant.observe(step.torques)
        };
        rec.record(&plant, &s, &report, &step, before);
        if plant.stopped() && i < n {
            break;
        }
    }
    let stats = ctl.stats();
    let mut result = rec.finish(
        &plant,
        &ctl.landing_posture(),
        ctl.rest_rate(),
        ctl.label(),
        scenario,
    );
    result.summary.add_stats(stats, 1.0 / plant.config.dt);
    result
}

impl Summary {
    /// Adds a controller's figures; `default_rate_hz` if it does not say its rate.
    pub fn add_stats(&mut self, stats: ControllerStats, default_rate_hz: f64) {
        self.controller_rate_hz = if stats.rate_hz > 0.0 {
            stats.rate_hz
        } else {
            default_rate_hz
        };
        self.observer_theta1_rms_rad = stats.observer_theta1_rms_rad;
        self.observer_theta1_max_err_rad = stats.observer_theta1_max_err_rad;
        self.controller_details = stats.details;
    }
}

/// The per-step bookkeeping of a jump (trace rows, slip intervals, peaks, the jump's flight),
/// shared by every way of closing the loop (in-process controllers, byte-level HIL).
pub struct Recorder {
    trace: Vec<TraceRow>,
    slip: SlipTracker,
    peaks: Peaks,
    /// The jump's flight is the one in which the toe rises above JUMP_MIN_HEIGHT: toe
    /// chatter at the liftoff (a sampled controller's servos lag the switch to the flight
    /// gait) is not the landing. A run that starts in the air took off at its start
    /// (scenario paper-takeoff-state).
    airborne_at: Option<f64>,
    landed: bool,
    start: PlantState,
    trace_every: usize,
    steps: usize,
}

impl Recorder {
    /// Starts recording at the plant's current state; `expected_steps` sizes the trace.
    pub fn new(plant: &Plant, trace_every: usize, expected_steps: usize) -> Self {
        let start = *plant.state();
        Recorder {
            trace: Vec::with_capacity(expected_steps / trace_every.max(1) + 2),
            slip: SlipTracker::new(plant.config.friction),
            peaks: Peaks {
                tau1: 0.0,
                torque: [0.0; 3],
                height: 0.0,
                rebound_height: 0.0,
            },
            airborne_at: (start.contact == Contact::Flight).then_some(start.t),
            landed: false,
            start,
            trace_every: trace_every.max(1),
            steps: 0,
        }
    }

    /// Records one step: `s` is the state before it, `report` what the step observed, `step`
    /// what the controller held over it, `events_before` the plant's event count before it.
    pub fn record(
        &mut self,
        plant: &Plant,
        s: &PlantState,
        report: &crate::plant::StepReport,
        step: &ControlStep,
        events_before: usize,
    ) {
        let model = plant.model;
        let toe = s.toe(&model);
        let u = step.torques;
        self.slip.record(
            s.t,
            &report.grf,
            matches!(s.contact, Contact::Stance { .. }),
        );
        let peaks = &mut self.peaks;
        peaks.tau1 = peaks.tau1.max(report.tau1);
        if self.landed {
            peaks.rebound_height = peaks.rebound_height.max(toe[1]);
        } else {
            peaks.height = peaks.height.max(toe[1]);
        }
        for (m, v) in peaks.torque.iter_mut().zip(u) {
            *m = m.max(v.abs());
        }
        if self.airborne_at.is_none() && toe[1] > JUMP_MIN_HEIGHT {
            self.airborne_at = Some(s.t);
        }
        let new_events = plant.events().get(events_before..).unwrap_or(&[]);
        self.landed |= self.airborne_at.is_some()
            && new_events
                .iter()
                .any(|e| matches!(e, PlantEvent::Touchdown { .. }));
        if self.steps.is_multiple_of(self.trace_every) || !new_events.is_empty() {
            let sigma = model.angular_momentum(&Configuration::new(&s.theta), &s.theta_dot);
            self.trace.push(TraceRow {
                state: *s,
                phase: step.phase,
                torques: u,
                theta1_estimate: step.theta1_estimate,
                tau1: report.tau1,
                sigma,
                toe,
                grf: report.grf,
            });
        }
        self.steps += 1;
    }

    /// The trace and summary; `landing_posture` is θ_bl^d of (26), `rest_rate` the
    /// controller's "at rest" (see [`Controller::rest_rate`]).
    pub fn finish(
        self,
        plant: &Plant,
        landing_posture: &[f64; 3],
        rest_rate: f64,
        controller: &str,
        scenario: &str,
    ) -> JumpResult {
        let summary = summarise(
            plant,
            &self.start,
            Landing {
                posture: *landing_posture,
                rest_rate,
            },
            controller,
            scenario,
            self.slip.finish(),
            self.peaks,
            self.airborne_at,
        );
        JumpResult {
            trace: self.trace,
            summary,
        }
    }
}

/// What a stable landing converges to.
struct Landing {
    posture: [f64; 3],
    rest_rate: f64,
}

/// Running maxima over the jump.
struct Peaks {
    tau1: f64,
    torque: [f64; 3],
    height: f64,
    rebound_height: f64,
}

#[allow(clippy::too_many_arguments)]
fn summarise(
    plant: &Plant,
    start: &PlantState,
    landing: Landing,
    controller: &str,
    scenario: &str,
    grf_violations: Vec<GrfViolation>,
    peaks: Peaks,
    airborne_at: Option<f64>,
) -> Summary {
    let start_toe_x = start.toe(&plant.model)[0];
    let initial_flight = (start.contact == Contact::Flight).then_some({
        (
            StateRecord {
                t: start.t,
                theta: start.theta,
                theta_dot: start.theta_dot,
            },
            start.cm_velocity,
        )
    });
    let s = plant.state();
    let events = plant.events();
    // The jump's liftoff is the last one before the toe was clearly up, its touchdown the
    // first one after.
    let up = airborne_at.unwrap_or(f64::INFINITY);
    let liftoff = initial_flight.or_else(|| {
        events.iter().rev().find_map(|e| match e {
            PlantEvent::Liftoff {
                t,
                state,
                cm_velocity,
            } if *t <= up => Some((*state, *cm_velocity)),
            _ => None,
        })
    });
    let touchdown = events.iter().find_map(|e| match e {
        PlantEvent::Touchdown {
            t,
            pre,
            post,
            sigma_post,
            toe_x,
            ..
        } if *t > up => Some((*pre, *post, *sigma_post, *toe_x)),
        _ => None,
    });
    let rebounds = match touchdown {
        Some((pre, ..)) => events
            .iter()
            .filter(|e| matches!(e, PlantEvent::Liftoff { t, .. } if *t >= pre.t))
            .count(),
        None => 0,
    };
    let final_rec = StateRecord {
        t: s.t,
        theta: s.theta,
        theta_dot: s.theta_dot,
    };
    // Landing is stable when the robot converges to the touchdown posture θ_bl^d of (26)
    // (Section V: the SZD equilibrium); for Table II that is the initial posture.
    let stable = converged_within(s, &landing.posture, landing.rest_rate)
        && touchdown.is_some()
        && !plant.stopped();
    let outcome = outcome(plant, liftoff.is_some(), touchdown.is_some(), stable);
    Summary {
        controller: controller.into(),
        scenario: scenario.into(),
        plant_dt_s: plant.config.dt,
        duration_s: s.t,
        takeoff_time_s: liftoff.map(|l| l.0.t),
        impact_time_s: touchdown.map(|t| t.0.t),
        flight_time_s: liftoff.zip(touchdown).map(|(l, t)| t.0.t - l.0.t),
        state_takeoff: liftoff.map(|l| l.0),
        state_pre_impact: touchdown.map(|t| t.0),
        state_post_impact: touchdown.map(|t| t.1),
        state_final: final_rec,
        cm_velocity_takeoff: liftoff.map(|l| l.1),
        sigma_post_impact: touchdown.map(|t| t.2),
        tau1_peak_nm: peaks.tau1,
        max_height_m: peaks.height,
        displacement_m: touchdown.map(|t| t.3 - start_toe_x),
        final_toe_x_m: landing_toe_x(plant),
        max_joint_torque_nm: peaks.torque,
        landed_stable: stable,
        outcome,
        toe_rebounds: rebounds,
        max_rebound_height_m: peaks.rebound_height,
        grf_violations,
        plant_events: events
            .iter()
            .filter(|e| !matches!(e, PlantEvent::Touchdown { .. }))
            .take(20)
            .cloned()
            .collect(),
        controller_rate_hz: 0.0,
        observer_theta1_rms_rad: None,
        observer_theta1_max_err_rad: None,
        controller_details: None,
        bus: None,
    }
}

/// Where the toe stands at the end of the run.
fn landing_toe_x(plant: &Plant) -> Option<f64> {
    match plant.state().contact {
        Contact::Stance { toe_x } => Some(toe_x),
        Contact::Flight => None,
    }
}

/// Landed and standing: shape within 0.01 rad of the posture, heel down, at rest.
pub fn converged_to_standing(s: &PlantState, posture: &[f64; 3]) -> bool {
    converged_within(s, posture, REST_RATE)
}

/// Rates below which an exact-state controller counts as at rest, rad/s.
pub const REST_RATE: f64 = 0.01;

/// As [`converged_to_standing`] with the rest threshold `rest_rate`, rad/s.
pub fn converged_within(s: &PlantState, posture: &[f64; 3], rest_rate: f64) -> bool {
    let shape_ok = (0..3).all(|j| (s.theta[j + 1] - posture[j]).abs() < 0.01);
    let heel_ok = s.theta[0].abs() < 0.005;
    let rest = s.theta_dot.iter().all(|w| w.abs() < rest_rate);
    matches!(s.contact, Contact::Stance { .. }) && shape_ok && heel_ok && rest
}

fn outcome(plant: &Plant, lifted: bool, landed: bool, stable: bool) -> String {
    if let Some(e) = plant
        .events()
        .iter()
        .rev()
        .find(|e| matches!(e, PlantEvent::Fall { .. } | PlantEvent::NonFinite { .. }))
    {
        return if matches!(e, PlantEvent::Fall { .. }) {
            "fell"
        } else {
            "non_finite"
        }
        .into();
    }
    match (lifted, landed, stable) {
        (false, _, _) => "no_takeoff",
        (true, false, _) => "no_touchdown",
        (true, true, true) => "stable_landing",
        _ => "not_converged",
    }
    .into()
}

/// The toe must rise this high for a flight to count as the jump's, m.
pub const JUMP_MIN_HEIGHT: f64 = 0.001;

/// Slip intervals closer than this are reported as one, s.
const MERGE_GAP_S: f64 = 0.005;

/// Tracks intervals where the foot's horizontal ground force exceeds the friction coefficient
/// times its vertical force: |Fx| > μ (Fy,toe + Fy,heel). The foot is one rigid body, so it
/// slides only when the whole tangential force exceeds the friction its two contacts can
/// give together. The model's heel is frictionless, so all of Fx is reported at the toe; but a
/// real heel pressed down carries its share. (Until 2026-12-14 the check used the toe's Fy
/// alone, and every landing on the heel spring "slipped" while the toe was barely loaded.)
struct SlipTracker {
    mu: f64,
    open: Option<GrfViolation>,
    done: Vec<GrfViolation>,
}

impl SlipTracker {
    fn new(mu: f64) -> Self {
        SlipTracker {
            mu,
            open: None,
            done: Vec::new(),
        }
    }

    fn record(&mut self, t: f64, grf: &Grf, stance: bool) {
        let [fx, fy] = grf.toe;
        // Fy ≤ 0 is the toe leaving the ground (the plant lifts it off), not a slip.
        let foot_fy = fy + grf.ankle[1].max(0.0);
        let ratio = if fy > 0.0 { (fx / foot_fy).abs() } else { 0.0 };
        if stance && ratio > self.mu {
            // Slips separated by less than MERGE_GAP (toe chatter) are one interval.
            if self.open.is_none() {
                self.open = self.done.pop_if(|v| t - v.t_end < MERGE_GAP_S);
            }
            let v = self.open.get_or_insert(GrfViolation {
                kind: "slip",
                t_start: t,
                t_end: t,
                max_ratio: 0.0,
                steps: 0,
            });
            v.t_end = t;
            v.steps += 1;
            v.max_ratio = v.max_ratio.max(ratio);
        } else if let Some(v) = self.open.take() {
            self.done.push(v);
        }
    }

    fn finish(mut self) -> Vec<GrfViolation> {
        self.done.extend(self.open.take());
        self.done
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grf(toe: [f64; 2], heel: f64) -> Grf {
        Grf {
            toe,
            ankle: [0.0, heel],
        }
    }

    /// A foot slips when the horizontal force exceeds μ times the vertical force of its
    /// contacts together; a toe barely loaded beside a loaded heel does not make a slip, the
    /// toe alone does, and a toe leaving the ground (Fy ≤ 0) is not one.
    #[test]
    fn slip_is_judged_on_the_whole_foot() {
        let mut s = SlipTracker::new(0.6);
        s.record(0.000, &grf([3.0, 0.5], 10.0), true); // 3 / 10.5 = 0.29: holds
        s.record(0.001, &grf([3.0, 0.5], 0.0), true); // 3 / 0.5 = 6: slips
        s.record(0.002, &grf([3.0, 0.5], 0.0), true);
        s.record(0.003, &grf([3.0, -0.1], 0.0), true); // lifting off
        s.record(0.020, &grf([3.0, 0.5], 0.0), false); // not in stance
        let v = s.finish();
        assert_eq!(v.len(), 1, "{v:?}");
        assert_eq!((v[0].t_start, v[0].t_end, v[0].steps), (0.001, 0.002, 2));
        assert!((v[0].max_ratio - 6.0).abs() < 1e-12);
    }
}
