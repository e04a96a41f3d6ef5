//! The hybrid plant: the robot on a toe pivot with an ankle spring–damper (stance), in the
//! air (flight), and the inelastic toe impact between them. Contact is physical: the toe
//! leaves the ground when its normal force would turn negative and lands when its height
//! returns to zero; the controller's schedule plays no part here.

mod frames;
pub mod integrate;
mod state;

pub use state::{Contact, Energy, Grf, PlantState};

use brail_firmware::model::{Configuration, DampingForm, ImpactResult, Model, Vec4};
use frames::{FlightFrame, StanceFrame};
use integrate::{earliest, locate, rk4_from};
use serde::Serialize;

/// Integration and contact settings.
#[derive(Clone, Copy, Debug)]
pub struct PlantConfig {
    /// RK4 step, s (Section VI-A: 1e-4).
    pub dt: f64,
    /// Event location tolerance, s (touchdown within 1e-7 s is required; 1e-9 is used).
    pub event_tolerance: f64,
    /// Coefficient of static friction at the toe for the slip report (assumption C2).
    pub friction: f64,
}

impl Default for PlantConfig {
    fn default() -> Self {
        PlantConfig {
            dt: 1e-4,
            event_tolerance: 1e-9,
            friction: 0.8,
        }
    }
}

/// Something the plant did by itself.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum PlantEvent {
    /// The toe normal force reached zero: flight begins.
    Liftoff {
        t: f64,
        state: StateRecord,
        cm_velocity: [f64; 2],
    },
    /// The toe height returned to zero; the impact map (15) was applied.
    Touchdown {
        t: f64,
        pre: StateRecord,
        post: StateRecord,
        sigma_post: f64,
        cm_velocity_pre: [f64; 2],
        /// Where the toe came down, m (x positive backward).
        toe_x: f64,
    },
    /// A joint other than the toe and ankle touched the ground (outside Δ_s of (9)).
    Fall { t: f64 },
    /// The state or an input stopped being finite.
    NonFinite { t: f64 },
}

/// Time, angles and rates, for reports.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct StateRecord {
    pub t: f64,
    pub theta: Vec4<f64>,
    pub theta_dot: Vec4<f64>,
}

/// What one step observed (at its start).
#[derive(Clone, Copy, Debug)]
pub struct StepReport {
    pub grf: Grf,
    pub tau1: f64,
}

/// The simulated robot.
#[derive(Clone)]
pub struct Plant {
    pub model: Model<f64>,
    pub config: PlantConfig,
    state: PlantState,
    events: Vec<PlantEvent>,
    stopped: bool,
    /// The stance frame at the end of the last step, reused as the start of the next.
    cache: Option<([f64; 8], StanceFrame)>,
    /// The same for flight.
    flight_cache: Option<([f64; 12], FlightFrame)>,
    /// The heel is on the ground since it struck from the air (not since a toe lift with the
    /// heel down): its damper is then the point form D·δ̇ (docs/model.md, heel contact).
    heel_from_air: bool,
}

impl Plant {
    /// The robot at rest in stance with its toe at the origin.
    pub fn standing(model: Model<f64>, config: PlantConfig, theta: Vec4<f64>) -> Self {
        let state = PlantState {
            t: 0.0,
            theta,
            theta_dot: [0.0; 4],
            contact: Contact::Stance { toe_x: 0.0 },
            cm: [0.0; 2],
            cm_velocity: [0.0; 2],
        };
        Self::from_state(model, config, state)
    }

    /// Starts from any state; the world CM of a stance state is derived from its toe.
    pub fn from_state(model: Model<f64>, config: PlantConfig, mut state: PlantState) -> Self {
        if let Contact::Stance { toe_x } = state.contact {
            let cfg = Configuration::new(&state.theta);
            let r = model.center_of_mass(&cfg);
            state.cm = [toe_x + r[0], r[1]];
            state.cm_velocity = model.cm_velocity(&cfg, &state.theta_dot);
        }
        Plant {
            model,
            config,
            state,
            events: Vec::new(),
            stopped: false,
            cache: None,
            flight_cache: None,
            heel_from_air: false,
        }
    }

    pub fn state(&self) -> &PlantState {
        &self.state
    }

    pub fn events(&self) -> &[PlantEvent] {
        &self.events
    }

    /// True once the plant left the domain the model covers (fall, heel-first, non-finite).
    pub fn stopped(&self) -> bool {
        self.stopped
    }

    /// Ankle contact torque τ1 at the current state (zero in flight).
    pub fn contact_torque(&self) -> f64 {
        match self.state.contact {
            Contact::Flight => 0.0,
            Contact::Stance { .. } => match self.current_frame() {
                Some(frame) => frame.tau1,
                None => self.stance_frame_at(&self.state.stance_vector()).tau1,
            },
        }
    }

    /// The cached stance frame, if it belongs to the current state.
    fn current_frame(&self) -> Option<&StanceFrame> {
        match &self.cache {
            Some((x, frame)) if *x == self.state.stance_vector() => Some(frame),
            _ => None,
        }
    }

    /// Advances one step `config.dt` with the joint torques `u` held (zero-order hold).
    pub fn step(&mut self, u: [f64; 3]) -> StepReport {
        if self.stopped {
            return self.observe(u);
        }
        if !(u.iter().all(|v| v.is_finite())) {
            let report = self.observe(u);
            self.stop(PlantEvent::NonFinite { t: self.state.t });
            return report;
        }
        match self.state.contact {
            Contact::Stance { toe_x } => {
                // The start of the step is evaluated once, for the report and the step.
                let x = self.state.stance_vector();
                let frame = self.stance_frame(&x);
                let acc = frame.acceleration(u);
                let grf = frame.reaction(&self.model, &acc);
                let report = StepReport {
                    grf,
                    tau1: frame.tau1,
                };
                self.advance_stance_from(toe_x, &frame, &acc, grf.toe[1], self.config.dt, u, 3);
                self.check_domain();
                report
            }
            Contact::Flight => {
                let report = self.observe(u);
                self.advance(self.config.dt, u, 3);
                report
            }
        }
    }

    fn stop(&mut self, event: PlantEvent) {
        self.events.push(event);
        self.stopped = true;
    }

    /// The ground forces and τ1 at the current state under joint torques `u`, without
    /// stepping.
    pub fn observe(&self, u: [f64; 3]) -> StepReport {
        match (self.state.contact, self.current_frame()) {
            (Contact::Stance { .. }, Some(frame)) => StepReport {
                grf: frame.reaction(&self.model, &frame.acceleration(u)),
                tau1: frame.tau1,
            },
            (Contact::Flight, _) => StepReport {
                // The heel's ground force while the toe is up (zero off the ground).
                grf: Grf {
                    toe: [0.0; 2],
                    ankle: [0.0, self.flight_frame().ankle_force],
                },
                tau1: 0.0,
            },
            (Contact::Stance { .. }, None) => {
                let frame = self.stance_frame_at(&self.state.stance_vector());
                StepReport {
                    grf: frame.reaction(&self.model, &frame.acceleration(u)),
                    tau1: frame.tau1,
                }
            }
        }
    }

    /// The flight frame of the current state, from the cache when the last step ended there.
    fn flight_frame(&self) -> FlightFrame {
        let x = self.state.flight_vector();
        match &self.flight_cache {
            Some((cx, frame)) if *cx == x => *frame,
            _ => FlightFrame::new(&self.model, &x, self.heel_damping()),
        }
    }

    /// Integrates `h` seconds, handling at most `depth` contact events inside the step.
    /// Every switching surface is stepped to exactly, so RK4 never integrates across a kink.
    fn advance(&mut self, h: f64, u: [f64; 3], depth: u8) {
        match self.state.contact {
            Contact::Stance { toe_x } => self.advance_stance(toe_x, h, u, depth),
            Contact::Flight => self.advance_flight(h, u, depth),
        }
        self.check_domain();
    }

    /// A stance frame with the heel contact's current damper.
    fn stance_frame_at(&self, x: &[f64; 8]) -> StanceFrame {
        StanceFrame::new(&self.model, x, self.heel_damping())
    }

    fn advance_stance(&mut self, toe_x: f64, h: f64, u: [f64; 3], depth: u8) {
        let x = self.state.stance_vector();
        let start = self.stance_frame(&x);
        let acc = start.acceleration(u);
        let fy = start.reaction(&self.model, &acc).toe[1];
        self.advance_stance_from(toe_x, &start, &acc, fy, h, u, depth);
    }

    /// Stance step from a start state whose frame, acceleration and toe normal force `fy`
    /// under `u` are already known.
    #[allow(clippy::too_many_arguments)]
    fn advance_stance_from(
        &mut self,
        toe_x: f64,
        start: &StanceFrame,
        acc: &Vec4<f64>,
        fy: f64,
        h: f64,
        u: [f64; 3],
        depth: u8,
    ) {
        let (model, tol) = (self.model, self.config.event_tolerance);
        let x = self.state.stance_vector();
        let damping = self.heel_damping();
        let f = |x: &[f64; 8]| stance_derivative(&model, x, u, damping);
        let lift = |x: &[f64; 8]| toe_normal_force(&model, x, u, damping);
        if depth > 0 && fy <= 0.0 {
            self.lift_off();
            return self.advance(h, u, depth - 1);
        }
        let end = rk4_from(&x, &start.derivative(acc), h, f);
        let end_frame = StanceFrame::new(&model, &end, damping);
        let end_lift = end_frame.reaction(&model, &end_frame.acceleration(u)).toe[1];
        // The ankle contact switches at θ1 = 0 (the SZD switching plane).
        let side = if x[0] > 0.0 { 1.0 } else { -1.0 };
        let heel = |x: &[f64; 8]| side * x[0];
        let found = [
            (end_lift <= 0.0)
                .then(|| locate(&x, &end, h, tol, f, lift))
                .flatten(),
            (heel(&end) <= 0.0)
                .then(|| locate(&x, &end, h, tol, f, heel))
                .flatten(),
        ];
        match earliest(found).filter(|(_, dt, _)| depth > 0 && *dt < h) {
            Some((event, dt, mut xe)) => {
                if event == 1 {
                    xe[0] = if side > 0.0 { 0.0 } else { f64::MIN_POSITIVE };
                    // The heel leaves the ground: its next contact starts afresh.
                    self.heel_from_air &= side > 0.0;
                }
                let cfg = Configuration::new(&[xe[0], xe[1], xe[2], xe[3]]);
                self.state
                    .set_stance(&model, &cfg, toe_x, &xe, self.state.t + dt);
                if event == 0 {
                    self.lift_off();
                }
                self.advance(h - dt, u, depth - 1);
            }
            None => {
                self.state
                    .set_stance(&model, &end_frame.cfg, toe_x, &end, self.state.t + h);
                self.cache = Some((end, end_frame));
            }
        }
    }

    /// The frame of a stance state, from the cache when the last step ended there.
    fn stance_frame(&mut self, x: &[f64; 8]) -> StanceFrame {
        match self.cache.take() {
            Some((cx, frame)) if cx == *x => frame,
            _ => self.stance_frame_at(x),
        }
    }

    fn advance_flight(&mut self, h: f64, u: [f64; 3], depth: u8) {
        let (model, tol) = (self.model, self.config.event_tolerance);
        let x = self.state.flight_vector();
        let damping = self.heel_damping();
        let frame = |x: &[f64; 12]| FlightFrame::new(&model, x, damping);
        let f = |x: &[f64; 12]| frame(x).derivative(&model, u);
        let start = self.flight_frame();
        // Consumed: the step caches its end frame again when it ends without an event.
        self.flight_cache = None;
        let end = rk4_from(&x, &start.derivative(&model, u), h, f);
        let end_frame = frame(&end);
        let toe_height = |x: &[f64; 12]| frame(x).toe_height;
        // The heel may touch (or leave) the ground while the toe is up.
        let side = if start.ankle_height > 0.0 { 1.0 } else { -1.0 };
        let heel = |x: &[f64; 12]| side * frame(x).ankle_height;
        let found = [
            (end_frame.toe_height <= 0.0)
                .then(|| locate(&x, &end, h, tol, f, toe_height))
                .flatten(),
            (side * end_frame.ankle_height <= 0.0)
                .then(|| locate(&x, &end, h, tol, f, heel))
                .flatten(),
        ];
        match earliest(found).filter(|_| depth > 0) {
            Some((0, dt, xe)) => {
                self.state.set_flight(&xe, self.state.t + dt);
                self.touch_down();
                if !self.stopped {
                    self.advance(h - dt, u, depth - 1);
                }
            }
            Some((_, dt, xe)) if dt < h => {
                // Above the ground before: the heel strikes from the air, inelastically.
                self.heel_from_air = side > 0.0;
                let xe = if self.heel_from_air {
                    frame(&xe).heel_impact(&model, &xe)
                } else {
                    xe
                };
                self.state.set_flight(&xe, self.state.t + dt);
                self.advance(h - dt, u, depth - 1);
            }
            _ => {
                self.state.set_flight(&end, self.state.t + h);
                self.flight_cache = Some((end, end_frame));
            }
        }
    }

    /// The damper of the heel contact while the toe is up: the model's form after a toe
    /// lift with the heel down (continuous with τ1 of (7)/(32) at the lift), the point form
    /// D·δ̇ after a heel strike from the air. With (32) the momentum term −K5 σ_P/(d1 cos θ1)
    /// does not depend on how fast the heel comes down: at a strike from the air it reverses
    /// σ_P within a millisecond and throws the foot off again, an elastic bounce of a padded
    /// heel (docs/model.md).
    fn heel_damping(&self) -> DampingForm {
        if self.heel_from_air {
            DampingForm::AnkleVelocity
        } else {
            self.model.params.contact.form
        }
    }

    /// The toe leaves the ground; a heel still down keeps its damper (`heel_damping`), whose
    /// force is continuous with the stance τ1 in either form.
    fn lift_off(&mut self) {
        let s = self.state;
        self.state.contact = Contact::Flight;
        let state = StateRecord {
            t: s.t,
            theta: s.theta,
            theta_dot: s.theta_dot,
        };
        self.events.push(PlantEvent::Liftoff {
            t: s.t,
            state,
            cm_velocity: s.cm_velocity,
        });
    }

    fn touch_down(&mut self) {
        let s = self.state;
        let cfg = Configuration::new(&s.theta);
        let pre = StateRecord {
            t: s.t,
            theta: s.theta,
            theta_dot: s.theta_dot,
        };
        let Some(impact) = self.toe_impact(&cfg, &s) else {
            return self.stop(PlantEvent::NonFinite { t: s.t });
        };
        let r = self.model.center_of_mass(&cfg);
        self.state.theta_dot = impact.theta_dot;
        self.state.contact = Contact::Stance {
            toe_x: s.cm[0] - r[0],
        };
        self.state.cm[1] = r[1];
        self.state.cm_velocity = self.model.cm_velocity(&cfg, &impact.theta_dot);
        let post = StateRecord {
            t: s.t,
            theta: s.theta,
            theta_dot: impact.theta_dot,
        };
        self.events.push(PlantEvent::Touchdown {
            t: s.t,
            pre,
            post,
            sigma_post: impact.sigma,
            cm_velocity_pre: s.cm_velocity,
            toe_x: s.cm[0] - r[0],
        });
    }

    /// The toe's impact (15); with the heel on the ground (θ1 ≤ 0 as the toe arrives) and the
    /// toe impulse alone driving it further in (θ̇1⁺ < 0), the flat-foot impact in which the
    /// heel takes an impulse too (`Model::flat_foot_impact`, what the observer assumes,
    /// docs/model.md).
    fn toe_impact(&self, cfg: &Configuration<f64>, s: &PlantState) -> Option<ImpactResult<f64>> {
        let toe_only = self.model.impact(cfg, &s.theta_dot, s.cm_velocity)?;
        if s.theta[0] <= 0.0 && toe_only.theta_dot[0] < 0.0 {
            self.model
                .flat_foot_impact(cfg, &s.theta_dot, s.cm_velocity)
        } else {
            Some(toe_only)
        }
    }

    /// Stops on states the model does not cover: a non-finite state, a knee, hip or torso
    /// end on the ground.
    fn check_domain(&mut self) {
        let s = &self.state;
        let finite = s
            .theta
            .iter()
            .chain(&s.theta_dot)
            .chain(&s.cm)
            .chain(&s.cm_velocity)
            .all(|v| v.is_finite());
        if !finite {
            return self.stop(PlantEvent::NonFinite { t: s.t });
        }
        let cfg = match self.current_frame() {
            Some(frame) => frame.cfg,
            None => Configuration::new(&s.theta),
        };
        let toe_y = match s.contact {
            Contact::Stance { .. } => 0.0,
            Contact::Flight => s.cm[1] - self.model.center_of_mass(&cfg)[1],
        };
        // Heights of the knee, hip and torso end: y_i = Σ_{j ≤ i} d_j sin q_j.
        let mut y = toe_y;
        let mut fell = false;
        for (j, link) in self.model.params.links.iter().enumerate() {
            y += link.length * cfg.sin_q[j];
            fell |= j >= 1 && y <= 0.0;
        }
        if fell {
            self.stop(PlantEvent::Fall { t: s.t });
        }
    }
}

fn stance_derivative(model: &Model<f64>, x: &[f64; 8], u: [f64; 3], d: DampingForm) -> [f64; 8] {
    let frame = StanceFrame::new(model, x, d);
    frame.derivative(&frame.acceleration(u))
}

fn toe_normal_force(model: &Model<f64>, x: &[f64; 8], u: [f64; 3], d: DampingForm) -> f64 {
    let frame = StanceFrame::new(model, x, d);
    frame.reaction(model, &frame.acceleration(u)).toe[1]
}

#[cfg(test)]
mod tests;
