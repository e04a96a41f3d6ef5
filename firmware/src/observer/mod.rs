//! The foot-angle observer: θ1 and θ̇1, which no sensor measures, from the measured shape
//! θ_b, θ̇_b, integrated once per control period (Section VI-B: "θ1 and θ̇1 are computed from
//! the internal dynamics (36) (by fourth-order Runge–Kutta method with a fixed step size of
//! 0.01 s) using the measured actuator positions and velocities"). docs/firmware.md
//! §Observer gives the equations as implemented; in short, per contact mode:
//!
//! * **HeelUp** (toe pinned, θ1 > 0), the internal dynamics (35)/(36):
//!   θ̇1 = (σ − M_s,1b θ̇_b)/M_s,11, σ̇ = −m g x_CM(θ) (τ1 = 0 while the heel is up, (7)).
//! * **HeelDown** (toe pinned, foot flat): the ankle spring of (7)/(32) is K4 = 40000 N·m,
//!   √(K1 K4) ≈ 1000 rad/s, which one explicit RK4 step of 10 ms cannot integrate (h·ω ≈ 10
//!   against RK4's stability limit 2.8). The observer uses its rigid limit instead: each
//!   period integrates the free dynamics (τ1 = 0) and, if that pushes the heel into the
//!   ground, projects onto the contact: θ1 = the static deflection −m g x_CM/K4, σ =
//!   M_s,1b θ̇_b (θ̇1 = 0). This re-anchors θ1 every period the heel is down and lets the
//!   heel lift exactly when the free motion lifts it (the ground only pushes).
//! * **Flight**: the angular momentum about the CM is conserved, θ̇1 = (L_cm −
//!   M_f,1b θ̇_b)/M_f,11, and the CM is ballistic from its takeoff value J θ̇ (eq. (1), (3)).
//!   The predicted toe and heel heights detect the touchdown; the toe impact resets σ by
//!   (15)/(17) (`Model::post_impact_sigma`).
//! * **HeelContact** (toe up, heel on the ground, a heel-first landing; the plant's heel is a
//!   frictionless vertical spring): the heel impact conserves L_cm + m (x_CM − x_ankle) ẏ_CM;
//!   then θ1 follows the momentum conjugate to θ1 with the ankle on the ground, until the toe
//!   strikes (15)/(17).

mod path;

pub use path::ShapePath;

use crate::joints::JOINT_COUNT;
use crate::model::{Configuration, Mat4, Model, Vec4};

type Shape = [f32; JOINT_COUNT];

/// Which contact the observer believes in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ContactMode {
    /// Toe pinned, foot flat (θ1 held at the spring's static deflection).
    HeelDown = 0,
    /// Toe pinned, heel up: (θ1, σ) integrated.
    HeelUp = 1,
    /// In the air: θ1 from the conserved L_cm, CM ballistic.
    Flight = 2,
    /// Toe up, heel on the ground (heel-first landing).
    HeelContact = 3,
}

impl ContactMode {
    /// Toe on the ground.
    pub fn is_stance(self) -> bool {
        matches!(self, ContactMode::HeelDown | ContactMode::HeelUp)
    }
}

/// Observer limits.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ObserverConfig {
    /// |θ1| is clamped to this, rad (the knee would hit the ground long before).
    pub theta1_limit: f32,
    /// |σ|, |L_cm| are clamped to this, kg·m²/s.
    pub momentum_limit: f32,
    /// A contact reported by the measurements (velocity jump) is accepted in flight only when
    /// the predicted lowest foot point is below this height, m.
    pub hint_height: f32,
    /// While the controller predicts the ground pushes on the heel with more than this
    /// (τ1 of its command, N·m), the heel stays down whatever the noisy free integration says.
    pub heel_hold_load: f32,
    /// For this long after the flight began, a predicted contact is not a touchdown: the toe
    /// is only just leaving the ground (the servos lag the switch to the flight gait by a few
    /// ms, and the ballistic prediction cannot tell 0.1 mm above from 0.1 mm below), s.
    pub liftoff_window: f32,
}

impl Default for ObserverConfig {
    fn default() -> Self {
        ObserverConfig {
            theta1_limit: 1.2,
            momentum_limit: 5.0,
            hint_height: 0.01,
            heel_hold_load: 0.1,
            liftoff_window: 0.03,
        }
    }
}

/// How a stance interval's RK4 midpoint terms are made: at the path's midpoint, or as the
/// mean of the end stages' (a quarter period of the liftoff test: within 1e-4 rad of θ1,
/// tested; over half a period 7e-4, so halves take the exact ones).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Midpoint {
    Exact,
    MeanOfEnds,
}

/// Something the observer saw happen during the period.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ObserverEvent {
    None,
    /// The heel reached the ground with the toe still up, at fraction `at` of the period.
    HeelContact {
        at: f32,
    },
    /// The toe struck the ground: the touchdown phase's initial state (θ1(0), σ0) of
    /// Theorem 3, σ0 by (17).
    ToeTouchdown {
        at: f32,
        theta1: f32,
        sigma: f32,
        heel_first: bool,
    },
}

/// How a flight period ended ([`Observer::flight_period`]).
enum Flight {
    /// In the air throughout.
    Through,
    /// A contact at fraction `at` of the period, its impact applied: the rest of the period
    /// is still to run. `event` is the contact's (the toe's, or the heel's unless the toe
    /// follows in the period).
    Contact { at: f32, event: ObserverEvent },
}

/// The inputs of one observer step: the previous and the current sample. The shapes are
/// borrowed where the caller keeps them: copied in, they were 60 bytes of the frame that is
/// live during the step, on the ATmega128's deepest stack path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepInput<'a> {
    /// Period length, s.
    pub h: f32,
    pub theta0: &'a Shape,
    pub omega0: &'a Shape,
    pub theta1: &'a Shape,
    pub omega1: &'a Shape,
    /// Predicted shape acceleration over the period (for the pre-impact extrapolation).
    pub accel: &'a Shape,
    /// The measurements suggest a ground contact in this period (a joint-velocity jump).
    pub contact_hint: bool,
    /// The heel load τ1 the controller predicted for its command over the period, N·m (0 when
    /// it did not hold the heel down).
    pub heel_load: f32,
}

/// A flight start that did not come from a stance (scenarios that begin in the air).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlightSeed {
    pub theta1: f32,
    /// L_cm = M_f,1 θ̇, kg·m²/s.
    pub angular_momentum: f32,
    /// CM relative to the toe's takeoff point and its velocity (x backward, y up).
    pub cm: [f32; 2],
    pub cm_velocity: [f32; 2],
}

/// Observer state.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Observer {
    pub config: ObserverConfig,
    pub mode: ContactMode,
    /// θ1 estimate at the latest sample, rad.
    pub theta1: f32,
    /// θ̇1 estimate at the latest sample, rad/s.
    pub theta1_dot: f32,
    /// HeelDown/HeelUp: σ about the toe (16); Flight: L_cm; HeelContact: the momentum
    /// conjugate to θ1 with the ankle on the ground. kg·m²/s.
    pub momentum: f32,
    /// CM relative to the takeoff toe point (Flight, HeelContact), m.
    pub cm: [f32; 2],
    pub cm_velocity: [f32; 2],
    /// The state was clamped to its limits in the last step.
    pub clamped: bool,
    /// Time since the flight started, s.
    pub flight_time: f32,
    /// The flight phase began but the toe has not left the ground yet: the stance dynamics
    /// run on until the pinned-toe CM would fall faster than gravity (`liftoff_periods`).
    pub liftoff_pending: bool,
    /// What the step computed at the latest sample's θ_b, for use after it.
    sample: Sample,
    /// The latest step's end sample's shape configuration, made once for the step's stages
    /// there and for the law ([`Self::shape_configuration`]).
    end: Option<ShapeTrig>,
}

/// The latest sample's θ_b and what the step computed there.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
enum Sample {
    None,
    /// The shape terms: the next period's stance interval starts there (bit-identical, one
    /// evaluation fewer).
    Terms(Shape, ShapeTerms),
    /// A held heel's M_s at this step's end sample: the law takes it
    /// ([`Observer::held_mass`]) with the end's configuration.
    Held(HeldMass),
    /// On the heel: what the heel geometry gives at the end sample's state, which the step's
    /// end rate and the next interval's first RK4 stage take as well (the same inputs).
    Heel(HeelEnd),
}

/// The heel contact at one state (θ1, p1, θ_b, θ̇_b) ([`heel_end`]): θ̇1, the ankle's
/// lever·θ̇ ([`heel_terms`]'s) and ṗ1 ([`heel_derivative`]'s), from one heel geometry
/// (≈ 21 k cycles on the ATmega128), kept with the state they are of.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
struct HeelEnd {
    theta1: f32,
    p1: f32,
    theta_b: Shape,
    omega_b: Shape,
    theta1_dot: f32,
    lever_rate: f32,
    p1_dot: f32,
}

impl HeelEnd {
    /// Whether this is the heel contact at (θ1, p1, θ_b, θ̇_b), bit for bit. Out of line: its
    /// compares are a few hundred bytes of AVR code.
    #[inline(never)]
    fn is_at(&self, theta1: f32, p1: f32, theta_b: &Shape, omega_b: &Shape) -> bool {
        // The bits (not `==`, which takes −0 for +0 and is a float call each on the AVR).
        let same =
            |a: &Shape, b: &Shape| (0..JOINT_COUNT).all(|j| a[j].to_bits() == b[j].to_bits());
        self.theta1.to_bits() == theta1.to_bits()
            && self.p1.to_bits() == p1.to_bits()
            && same(&self.theta_b, theta_b)
            && same(&self.omega_b, omega_b)
    }
}

/// [`Configuration::of_shape`] at θ_b, packed (the observer is in the ATmega128's static
/// RAM): the shape angles' sines and cosines.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
struct ShapeTrig {
    theta_b: Shape,
    sin_q: Shape,
    cos_q: Shape,
}

impl ShapeTrig {
    fn new(cfg: &Configuration<f32>) -> Self {
        let tail = |v: &Vec4<f32>| [v[1], v[2], v[3]];
        ShapeTrig {
            theta_b: tail(&cfg.theta),
            sin_q: tail(&cfg.sin_q),
            cos_q: tail(&cfg.cos_q),
        }
    }

    /// Made at these very angles (bit for bit: `of_shape` of them gives these values).
    fn is_at(&self, theta_b: &Shape) -> bool {
        (0..JOINT_COUNT).all(|j| self.theta_b[j].to_bits() == theta_b[j].to_bits())
    }

    /// The configuration it was made from, bit for bit (q1 = 0: sin 0, cos 1).
    fn configuration(&self) -> Configuration<f32> {
        let (t, s, c) = (&self.theta_b, &self.sin_q, &self.cos_q);
        Configuration {
            theta: [0.0, t[0], t[1], t[2]],
            sin_q: [0.0, s[0], s[1], s[2]],
            cos_q: [1.0, c[0], c[1], c[2]],
        }
    }
}

/// M_s at a held heel's θ_b, packed: its upper triangle.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
struct HeldMass {
    ms: [f32; 10],
}

impl HeldMass {
    fn new(ms: &Mat4<f32>) -> Self {
        // M_s's upper triangle row by row, written out (as a loop, its index arithmetic and
        // bounds checks cost the ATmega128 more than the copies).
        let upper = [
            ms[0][0], ms[0][1], ms[0][2], ms[0][3], ms[1][1], ms[1][2], ms[1][3], ms[2][2],
            ms[2][3], ms[3][3],
        ];
        HeldMass { ms: upper }
    }

    fn write_mass(&self, m: &mut Mat4<f32>) {
        let u = &self.ms;
        *m = [
            [u[0], u[1], u[2], u[3]],
            [u[1], u[4], u[5], u[6]],
            [u[2], u[5], u[7], u[8]],
            [u[3], u[6], u[8], u[9]],
        ];
    }
}

/// Which of the first mass rows a [`ShapeTerms`] holds: M_s's for the toe-pinned dynamics,
/// M_f's in the air, both at a mode's change (a contact point). A stance or flight stage
/// makes only its own (≈ 3 k cycles a row on the ATmega128).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
enum Rows {
    Stance,
    Flight,
    Both,
}

impl Rows {
    fn has(self, need: Rows) -> bool {
        self == Rows::Both || self == need
    }

    /// The rows two terms both hold, for terms of one mode (each holds that mode's row).
    fn common(self, other: Rows) -> Rows {
        debug_assert!(self.has(other) || other.has(self));
        if self == Rows::Both {
            other
        } else {
            self
        }
    }
}

/// Per-shape quantities with θ1 = 0: row 1 of M_s and/or M_f (`rows` says which; the other
/// is zero), and the two-link CM (29).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
struct ShapeTerms {
    rows: Rows,
    ms: Vec4<f32>,
    mf: Vec4<f32>,
    x0: f32,
    y0: f32,
}

/// A point of a shape path: its shape terms, θ̇_b and θ_b.
type Stage = (ShapeTerms, Shape, Shape);

impl ShapeTerms {
    /// The mean of two samples' terms (of the rows both hold).
    fn midpoint(a: &ShapeTerms, b: &ShapeTerms) -> ShapeTerms {
        let mean = |x: f32, y: f32| 0.5 * (x + y);
        ShapeTerms {
            rows: a.rows.common(b.rows),
            ms: core::array::from_fn(|k| mean(a.ms[k], b.ms[k])),
            mf: core::array::from_fn(|k| mean(a.mf[k], b.mf[k])),
            x0: mean(a.x0, b.x0),
            y0: mean(a.y0, b.y0),
        }
    }
}

fn shape_terms(model: &Model<f32>, theta_b: &Shape, rows: Rows) -> ShapeTerms {
    terms_of(model, &Configuration::of_shape(theta_b), rows)
}

/// [`shape_terms`] of a shape configuration ([`Configuration::of_shape`]).
fn terms_of(model: &Model<f32>, cfg: &Configuration<f32>, rows: Rows) -> ShapeTerms {
    let (ms, mf) = match rows {
        Rows::Stance => (model.stance_first_row(cfg), [0.0; 4]),
        Rows::Flight => ([0.0; 4], model.flight_first_row(cfg)),
        Rows::Both => model.first_mass_rows(cfg),
    };
    let [x0, y0] = model.center_of_mass(cfg);
    ShapeTerms {
        rows,
        ms,
        mf,
        x0,
        y0,
    }
}

/// The shape CM's velocity (θ1 = 0) at a stage.
#[inline(never)]
fn shape_cm_velocity(model: &Model<f32>, (_, wb, tb): &Stage) -> [f32; 2] {
    model.shape_cm_velocity(&Configuration::of_shape(tb), wb)
}

fn row_rate(row: &Vec4<f32>, momentum: f32, omega: &Shape) -> f32 {
    let mut p = momentum;
    for j in 0..JOINT_COUNT {
        p -= row[j + 1] * omega[j];
    }
    if row[0] > 0.0 {
        p / row[0]
    } else {
        0.0
    }
}

fn clamp(v: f32, limit: f32) -> (f32, bool) {
    if v.is_nan() {
        (0.0, true)
    } else if v > limit {
        (limit, true)
    } else if v < -limit {
        (-limit, true)
    } else {
        (v, false)
    }
}

impl Observer {
    /// Standing still on the heel: θ1 = the static equilibrium, σ = 0.
    pub fn at_rest(config: ObserverConfig, model: &Model<f32>, theta_b: &Shape) -> Self {
        Observer {
            config,
            mode: ContactMode::HeelDown,
            theta1: static_deflection(model, theta_b),
            theta1_dot: 0.0,
            momentum: 0.0,
            cm: [0.0; 2],
            cm_velocity: [0.0; 2],
            clamped: false,
            flight_time: 0.0,
            liftoff_pending: false,
            sample: Sample::None,
            end: None,
        }
    }

    /// Starts a flight from a given state.
    pub fn seed_flight(&mut self, seed: &FlightSeed) {
        self.mode = ContactMode::Flight;
        self.theta1 = seed.theta1;
        self.momentum = seed.angular_momentum;
        self.cm = seed.cm;
        self.cm_velocity = seed.cm_velocity;
        self.flight_time = 0.0;
    }

    /// The flight phase begins: the servos take a few ms to turn the flight gait's torques
    /// into the pull that lifts the toe, and until then the ground still acts on the robot
    /// (it changes L_cm by a third in the default jump). The observer stays in stance and
    /// takes off inside the period where the pinned-toe CM would decelerate faster than g.
    pub fn expect_liftoff(&mut self) {
        if self.mode.is_stance() {
            self.liftoff_pending = true;
        }
    }

    /// The takeoff at a stage of the liftoff test, with the shape CM's velocity `v0` there:
    /// from the stance estimate, L_cm = M_f,1 θ̇ and the CM's position and velocity (3)
    /// relative to the toe become the flight's. M_f's row is the stage's (M_f does not depend
    /// on θ1) and the CM is the stage's shape CM turned by θ1 ([`Model::turned_cm`]): one
    /// sin/cos, where the configuration at θ1, its CM, Jacobian and M_f row took ≈ 17 k
    /// cycles on the ATmega128. Out of line: its temporaries stay out of the take-off's
    /// frame, which is on the ATmega128's deepest stack path (the liftoff test).
    #[inline(never)]
    fn enter_flight(&mut self, model: &Model<f32>, at: &Stage, v0: [f32; 2]) {
        if !self.mode.is_stance() {
            return;
        }
        let (t, omega_b, theta_b) = at;
        let theta1_dot = self.stance_rate(t, omega_b);
        let (r, v) = Model::turned_cm([t.x0, t.y0], v0, self.theta1, theta1_dot);
        let made;
        let mf = if t.rows.has(Rows::Flight) {
            &t.mf
        } else {
            made = self.made_terms(model, theta_b, Rows::Flight).mf;
            &made
        };
        let mut l = mf[0] * theta1_dot;
        for j in 0..JOINT_COUNT {
            l += mf[j + 1] * omega_b[j];
        }
        self.mode = ContactMode::Flight;
        self.momentum = l;
        self.cm = r;
        self.cm_velocity = v;
        self.theta1_dot = theta1_dot;
        self.flight_time = 0.0;
        self.liftoff_pending = false;
    }

    /// A touchdown the observer did not see (the supervisor's fallback): the toe impact at the
    /// current sample.
    pub fn force_touchdown(
        &mut self,
        model: &Model<f32>,
        theta_b: &Shape,
        omega_b: &Shape,
    ) -> ObserverEvent {
        let theta1_dot = self.rate(model, theta_b, omega_b);
        let v = self.contact_velocity(model, theta_b, omega_b, theta1_dot);
        let sigma = toe_impact(model, self.theta1, theta_b, theta1_dot, omega_b, v);
        let heel_first = self.mode == ContactMode::HeelContact;
        self.liftoff_pending = false;
        self.enter_stance(model, theta_b, omega_b, sigma);
        ObserverEvent::ToeTouchdown {
            at: 1.0,
            theta1: self.theta1,
            sigma,
            heel_first,
        }
    }

    /// One period: integrates from the previous sample to the current one.
    #[inline(never)]
    pub fn step(&mut self, model: &Model<f32>, input: &StepInput) -> ObserverEvent {
        self.make_end(input.theta1);
        let path = ShapePath::hermite(
            input.h,
            *input.theta0,
            *input.omega0,
            *input.theta1,
            *input.omega1,
        );
        // The shape terms at the end sample, when the integration already has them.
        let mut end = None;
        let event = match self.mode {
            ContactMode::HeelDown if input.heel_load > self.config.heel_hold_load => {
                // The ground is pushing: the foot stays flat (re-anchored).
                self.hold_heel(model, input.theta1, input.omega1);
                ObserverEvent::None
            }
            ContactMode::HeelDown | ContactMode::HeelUp if self.liftoff_pending => {
                end = self.liftoff_period(model, &path);
                ObserverEvent::None
            }
            ContactMode::HeelUp if input.contact_hint => {
                // A joint-velocity jump with the heel up: the heel struck the ground.
                self.hold_heel(model, input.theta1, input.omega1);
                ObserverEvent::None
            }
            ContactMode::HeelDown | ContactMode::HeelUp => {
                end = Some(self.stance_interval(model, &path, 0.0, 1.0));
                ObserverEvent::None
            }
            ContactMode::Flight => {
                let (event, known) = self.flight_step(model, input, &path);
                end = known;
                self.flight_time += input.h;
                event
            }
            ContactMode::HeelContact => {
                let event = self.heel_interval(model, &path, 0.0, 1.0);
                // A joint-velocity jump with the heel down and the toe still up by the model,
                // but near the ground (as for a hint in flight): the toe struck, the foot
                // turned to flat faster than predicted. Farther up it is not the toe (a lost
                // reading on a noisy bus makes such jumps too).
                let toe_near = self.foot_heights(model, input.theta1).0 < self.config.hint_height;
                if input.contact_hint && self.mode == ContactMode::HeelContact && toe_near {
                    self.force_touchdown(model, input.theta1, input.omega1)
                } else {
                    event
                }
            }
        };
        self.finish(model, input.theta1, input.omega1, end);
        event
    }

    /// θ̇1 of the current mode at a sample.
    pub fn rate(&self, model: &Model<f32>, theta_b: &Shape, omega_b: &Shape) -> f32 {
        match self.mode {
            ContactMode::HeelDown => 0.0,
            ContactMode::HeelUp => {
                let t = self.terms_at(model, theta_b, Rows::Stance);
                row_rate(&t.ms, self.momentum, omega_b)
            }
            ContactMode::Flight => {
                let t = self.terms_at(model, theta_b, Rows::Flight);
                row_rate(&t.mf, self.momentum, omega_b)
            }
            ContactMode::HeelContact => match self.kept_heel(theta_b, omega_b) {
                Some(e) => e.theta1_dot,
                None => heel_terms(model, self.theta1, theta_b, omega_b, self.momentum).0,
            },
        }
    }

    /// σ about the toe point (16) at a sample: the stance momentum, or in the air the angular
    /// momentum about the toe's current ground projection (for telemetry).
    pub fn sigma(&self, model: &Model<f32>, theta_b: &Shape, omega_b: &Shape) -> f32 {
        if self.mode.is_stance() {
            return self.momentum;
        }
        let theta1_dot = self.rate(model, theta_b, omega_b);
        let cfg = Configuration::new(&[self.theta1, theta_b[0], theta_b[1], theta_b[2]]);
        let v = self.contact_velocity(model, theta_b, omega_b, theta1_dot);
        model.post_impact_sigma(&cfg, &[theta1_dot, omega_b[0], omega_b[1], omega_b[2]], v)
    }

    /// Predicted (toe, heel) heights above the ground, m (0 in stance).
    pub fn foot_heights(&self, model: &Model<f32>, theta_b: &Shape) -> (f32, f32) {
        match self.mode {
            ContactMode::Flight => {
                foot_heights(model, self.theta1, model.two_link_cm(*theta_b), self.cm[1])
            }
            ContactMode::HeelContact => {
                let d1 = model.params.links[0].length;
                let (s1, _) = libm_sin_cos(self.theta1);
                (-d1 * s1, 0.0)
            }
            _ => (0.0, 0.0),
        }
    }

    /// In flight (past the liftoff window): whether the lowest foot point, falling at the
    /// CM's vertical speed, reaches the ground within `horizon` seconds.
    pub fn contact_within(&self, model: &Model<f32>, theta_b: &Shape, horizon: f32) -> bool {
        if self.mode != ContactMode::Flight || self.flight_time < self.config.liftoff_window {
            return false;
        }
        let (toe, heel) = foot_heights(model, self.theta1, model.two_link_cm(*theta_b), self.cm[1]);
        let lowest = if toe < heel { toe } else { heel };
        let fall = -self.cm_velocity[1];
        fall > 0.0 && lowest <= fall * horizon + 0.5 * model.params.gravity * horizon * horizon
    }

    /// CM velocity at a sample in the air / on the heel (world axes).
    fn contact_velocity(
        &self,
        model: &Model<f32>,
        theta_b: &Shape,
        omega_b: &Shape,
        theta1_dot: f32,
    ) -> [f32; 2] {
        // In the air and on the heel the CM velocity is tracked; on the toe it is J θ̇ (3).
        match self.mode {
            ContactMode::Flight => self.cm_velocity,
            ContactMode::HeelContact => {
                let lv = match self.kept_heel(theta_b, omega_b) {
                    Some(e) => e.lever_rate,
                    None => heel_terms(model, self.theta1, theta_b, omega_b, self.momentum).1,
                };
                [self.cm_velocity[0], -lv]
            }
            _ => {
                let cfg = Configuration::new(&[self.theta1, theta_b[0], theta_b[1], theta_b[2]]);
                model.cm_velocity(&cfg, &[theta1_dot, omega_b[0], omega_b[1], omega_b[2]])
            }
        }
    }

    fn enter_stance(&mut self, model: &Model<f32>, theta_b: &Shape, omega_b: &Shape, sigma: f32) {
        let t = self.terms_at(model, theta_b, Rows::Stance);
        // The stance interval after the strike starts here (`stage`).
        self.sample = Sample::Terms(*theta_b, t);
        let eq = deflection(model, t.x0);
        self.momentum = sigma;
        self.mode = ContactMode::HeelUp;
        if self.theta1 <= eq {
            self.theta1 = eq;
            // Heel down: project onto the contact if the impact drives the heel down.
            if row_rate(&t.ms, sigma, omega_b) <= 0.0 {
                self.mode = ContactMode::HeelDown;
                self.momentum = constraint_sigma(&t.ms, omega_b);
            }
        }
    }

    /// Foot flat at a sample: θ1 = the static deflection, σ = M_s,1b θ̇_b. Makes M_s whole
    /// (the law takes it, [`Self::held_mass`]) and x_CM0, not the shape terms with M_f's row:
    /// a held heel is usually followed by another, and the period after the last recomputes
    /// its start stage.
    #[inline(never)]
    fn hold_heel(&mut self, model: &Model<f32>, theta_b: &Shape, omega_b: &Shape) {
        // θ_b is the end sample's (`step`'s only caller).
        let cfg = match &self.end {
            Some(e) => e.configuration(),
            None => Configuration::of_shape(theta_b),
        };
        let x0 = model.center_of_mass(&cfg)[0];
        let mut ms = [[0.0; 4]; 4];
        model.stance_mass_matrix_into(&cfg, &mut ms);
        self.theta1 = deflection(model, x0);
        self.momentum = constraint_sigma(&ms[0], omega_b);
        self.mode = ContactMode::HeelDown;
        self.sample = Sample::Held(HeldMass::new(&ms));
    }

    /// The end sample's shape configuration, once a step. Out of line: the configuration
    /// stays out of `step`'s frame, on the ATmega128's deepest stack path.
    #[inline(never)]
    fn make_end(&mut self, theta_b: &Shape) {
        self.end = Some(ShapeTrig::new(&Configuration::of_shape(theta_b)));
        // A held heel's M_s is of the previous end: this step holds the heel again or not.
        if matches!(self.sample, Sample::Held(_)) {
            self.sample = Sample::None;
        }
    }

    /// A stage of the liftoff test made at `s` into `out`, with both rows (M_f's for a
    /// take-off there or from there, [`Self::take_off_at`]: ≈ 1.5 k cycles on the ATmega128
    /// against a shape evaluation's ≈ 19 k), and the shape CM's velocity there (θ1 = 0),
    /// both from one configuration (out of line: that stays out of `liftoff_period`'s frame,
    /// on the ATmega128's deepest stack path).
    #[inline(never)]
    fn liftoff_stage(
        &self,
        model: &Model<f32>,
        path: &ShapePath,
        s: f32,
        out: &mut Stage,
    ) -> [f32; 2] {
        let (tb, wb) = path.at(s);
        let cfg = self.shape_configuration(&tb);
        *out = (terms_of(model, &cfg, Rows::Both), wb, tb);
        model.shape_cm_velocity(&cfg, &wb)
    }

    /// [`Configuration::of_shape`] at θ_b: the end sample's, made at the step's start, when θ_b
    /// is it (≈ 4.4 k cycles on the ATmega128, which the step and the law both need).
    pub fn shape_configuration(&self, theta_b: &Shape) -> Configuration<f32> {
        match &self.end {
            Some(e) if e.is_at(theta_b) => e.configuration(),
            _ => Configuration::of_shape(theta_b),
        }
    }

    /// M_s at θ_b (`stance_mass_matrix` of the shape's configuration) written into `mass`,
    /// when the step made it there (a held heel); false (and `mass` untouched) otherwise.
    /// Written in place: a returned matrix is a 64-byte copy or two on the ATmega128.
    pub fn held_mass(&self, theta_b: &Shape, mass: &mut Mat4<f32>) -> bool {
        match &self.sample {
            Sample::Held(h) if self.end.as_ref().is_some_and(|e| e.is_at(theta_b)) => {
                h.write_mass(mass);
                true
            }
            _ => false,
        }
    }

    /// The stage of the path at `s`; the sample's terms when they are at that θ_b (the
    /// previous step's end at the period's start, a contact's point after it; unless a fault
    /// or restart came between): the same values, computed once.
    #[inline(always)] // a frame of its own would deepen the stance path's stack
    fn stage(&self, model: &Model<f32>, path: &ShapePath, s: f32, rows: Rows) -> Stage {
        self.stage_of(model, path.at(s), rows)
    }

    /// [`Self::stage`] at a path point already made.
    #[inline(always)] // as `stage`
    fn stage_of(&self, model: &Model<f32>, (tb, wb): (Shape, Shape), rows: Rows) -> Stage {
        match self.sample {
            Sample::Terms(tb0, t) if tb0 == tb && t.rows.has(rows) => (t, wb, tb),
            _ => (self.made_terms(model, &tb, rows), wb, tb),
        }
    }

    /// Clamps, updates θ̇1 and the clamp flag at the end of a step. Out of line, as is
    /// [`Self::hold_heel`]: their temporaries would be in `step`'s frame on the deepest stack
    /// path (the liftoff test) though neither runs in it.
    #[inline(never)]
    fn finish(
        &mut self,
        model: &Model<f32>,
        theta_b: &Shape,
        omega_b: &Shape,
        known: Option<(Shape, ShapeTerms)>,
    ) {
        let (t1, c1) = clamp(self.theta1, self.config.theta1_limit);
        let (m, c2) = clamp(self.momentum, self.config.momentum_limit);
        self.theta1 = t1;
        self.momentum = m;
        let mut clamped = c1 || c2;
        for v in self.cm.iter_mut().chain(self.cm_velocity.iter_mut()) {
            if !v.is_finite() {
                *v = 0.0;
                clamped = true;
            }
        }
        // A held heel's configuration depends on θ_b alone: one from an earlier step is still
        // right at its θ_b, and the key decides. So do the shape terms a flight step left
        // (`flight_span`).
        if let Some((tb, t)) = &known {
            self.sample = Sample::Terms(*tb, *t);
        } else if !matches!(self.sample, Sample::Held(_) | Sample::Heel(_))
            && self.mode != ContactMode::Flight
        {
            // (A held heel's or the heel contact's is kept: its key decides.)
            self.sample = Sample::None;
        }
        let rate = match (self.mode, &known, &self.sample) {
            (ContactMode::HeelUp, Some((tb, t)), _) if tb == theta_b => {
                row_rate(&t.ms, self.momentum, omega_b)
            }
            (ContactMode::Flight, _, Sample::Terms(tb, t))
                if tb == theta_b && t.rows.has(Rows::Flight) =>
            {
                row_rate(&t.mf, self.momentum, omega_b)
            }
            _ => self.rate(model, theta_b, omega_b),
        };
        self.theta1_dot = if rate.is_finite() { rate } else { 0.0 };
        self.clamped = clamped;
    }

    /// Toe-pinned dynamics over [s_a, s_b] from the current mode (the heel down or up) with
    /// the heel projection at the end.
    fn stance_interval(
        &mut self,
        model: &Model<f32>,
        path: &ShapePath,
        s_a: f32,
        s_b: f32,
    ) -> (Shape, ShapeTerms) {
        let last = self.stance_stage(model, path, s_b);
        self.stance_interval_from(model, path, (s_a, s_b), None, &last, Midpoint::Exact, None);
        (last.2, last.0)
    }

    /// [`Self::stage`] of the stance row, out of line: its temporaries stay out of the frame
    /// that holds the stage while the interval runs (the ATmega128's stack).
    #[inline(never)]
    fn stance_stage(&self, model: &Model<f32>, path: &ShapePath, s: f32) -> Stage {
        self.stage(model, path, s, Rows::Stance)
    }

    /// [`Self::stance_interval`] to the end stage `last` (the shape terms and the path at
    /// s_b), from the stage at s_a when it is given (the liftoff test's sub-intervals, each
    /// starting where the previous one ended). With `keep_mid`, the midpoint's stage is
    /// written there when it was made exactly (true then): a failing half's is the end of
    /// the quarter that refines it.
    #[allow(clippy::too_many_arguments)] // each is one of the interval's inputs
    fn stance_interval_from(
        &mut self,
        model: &Model<f32>,
        path: &ShapePath,
        (s_a, s_b): (f32, f32),
        start: Option<&Stage>,
        last: &Stage,
        midpoint: Midpoint,
        keep_mid: Option<&mut Stage>,
    ) -> bool {
        let heel_down = self.mode == ContactMode::HeelDown;
        let (mut theta1, mut sigma) = (self.theta1, self.momentum);
        // The shape terms at the RK4 stage points (start, midpoint for two stages, end), each
        // evaluated once and shared with the projections at both ends. A given start is used
        // where it is: each stage held once is ≈ 76 bytes of a frame on the ATmega128's
        // deepest stack path.
        let s_mid = 0.5 * (s_a + s_b);
        let mid_from_ends = midpoint == Midpoint::MeanOfEnds;
        // A midpoint to keep is the liftoff test's: with M_f's row too, for a take-off.
        let mid_rows = if keep_mid.is_some() {
            Rows::Both
        } else {
            Rows::Stance
        };
        let made;
        let first = match start {
            Some(stage) => stage,
            None => {
                made = self.stage(model, path, s_a, Rows::Stance);
                &made
            }
        };
        // From the heel down, the end is projected back onto the contact unless the heel
        // lifts: the mean of the end terms is enough to tell, and the interval is integrated
        // again with the exact midpoint when the heel lifts (its θ1, σ are then kept), but
        // for a quarter period (`Midpoint::MeanOfEnds`), where the mean is kept.
        let mut mid = if heel_down {
            let (tb, wb) = path.at(s_mid);
            let (t, wb0, _) = first;
            theta1 = deflection(model, t.x0);
            sigma = constraint_sigma(&t.ms, wb0);
            (ShapeTerms::midpoint(&first.0, &last.0), wb, tb)
        } else if mid_from_ends {
            // A quarter period (the liftoff test's): the midpoint's terms as the mean of the
            // ends', its θ_b and θ̇_b from the path.
            let (tb, wb) = path.at(s_mid);
            (ShapeTerms::midpoint(&first.0, &last.0), wb, tb)
        } else {
            self.stage(model, path, s_mid, mid_rows)
        };
        let h = (s_b - s_a) * path.h;
        let eq = deflection(model, last.0.x0);
        let mut exact_mid = !heel_down && !mid_from_ends;
        let mut end;
        if heel_down && !mid_from_ends {
            // The first stage's derivative is the same in both passes (the start's terms, θ1
            // and σ); the midpoint's θ_b and θ̇_b are the path's already.
            let k1 = stance_derivative(model.weight(), first, theta1, sigma);
            end = stance_rk4_from(model, [first, &mid, last], h, (theta1, sigma), k1);
            if end.0 > eq {
                mid = self.stage_of(model, (mid.2, mid.1), mid_rows);
                end = stance_rk4_from(model, [first, &mid, last], h, (theta1, sigma), k1);
                exact_mid = true;
            }
        } else {
            end = stance_rk4(model, [first, &mid, last], h, theta1, sigma);
        }
        let kept = match keep_mid {
            Some(out) if exact_mid => {
                *out = mid;
                true
            }
            _ => false,
        };
        let (theta1, sigma) = end;
        let (t, wb, _) = last;
        if theta1 <= eq {
            self.theta1 = eq;
            self.momentum = constraint_sigma(&t.ms, wb);
            self.mode = ContactMode::HeelDown;
        } else {
            self.theta1 = theta1;
            self.momentum = sigma;
            self.mode = ContactMode::HeelUp;
        }
        kept
    }

    /// A stance period with a liftoff expected: stance over its halves; in the first one over
    /// which the pinned-toe CM's vertical velocity falls faster than g (the toe would have to
    /// pull), the flight starts at the beginning of its first quarter if that quarter fails
    /// too, else at the quarter's end (then the second quarter's fall is the faster one).
    /// The liftoff is located to a quarter period (2.5 ms at 100 Hz: the servo lag of 2–6 ms,
    /// Section VI-C, puts it a few ms after the switch to the flight gait) as by four
    /// quarters, for two or three sub-intervals' integrations instead of four
    /// (docs/firmware.md §10, round 10).
    /// Without a liftoff, the end's stage terms, as [`Self::stance_interval`] gives them
    /// (`finish` takes θ̇1 from them and keeps them for the next period's start).
    #[inline(never)] // its stages stay out of the other modes' frames
    fn liftoff_period(
        &mut self,
        model: &Model<f32>,
        path: &ShapePath,
    ) -> Option<(Shape, ShapeTerms)> {
        // Each half starts where the previous one ended: its start stage and CM velocity are
        // the previous end's (the same values, not recomputed). The end stage is written in
        // place (a returned stage is a 76-byte copy on the ATmega128's deepest stack path).
        let mut a: Stage = self.stage(model, path, 0.0, Rows::Stance);
        let mut b: Stage = a;
        // A half's exact midpoint: the end of the quarter that refines it, if it fails.
        let mut m: Stage = a;
        let mut v0_a = shape_cm_velocity(model, &a);
        let mut vy_a = self.stance_cm_velocity_y(&a, &v0_a);
        for s_a in [0.0, 0.5] {
            let half = (s_a, s_a + 0.5);
            let v0_b = self.liftoff_stage(model, path, half.1, &mut b);
            let exact = Midpoint::Exact;
            let (fell, kept) = self.liftoff_interval(
                model,
                path,
                half,
                (&a, vy_a),
                (&b, v0_b),
                exact,
                Some(&mut m),
            );
            match fell {
                Some(vy_b) => (a, vy_a, v0_a) = (b, vy_b, v0_b),
                None => {
                    let quarter = (s_a, s_a + 0.25);
                    let v0_m = if kept {
                        shape_cm_velocity(model, &m)
                    } else {
                        self.liftoff_stage(model, path, quarter.1, &mut m)
                    };
                    let mean = Midpoint::MeanOfEnds;
                    let end = (&m, v0_m);
                    let (s_m, s_b) = (quarter.1, half.1);
                    match self.liftoff_interval(model, path, quarter, (&a, vy_a), end, mean, None) {
                        (Some(_), _) => {
                            self.take_off_at(model, path, (s_m, &m, v0_m), [(s_b, &b); 2])
                        }
                        (None, _) => {
                            self.take_off_at(model, path, (s_a, &a, v0_a), [(s_m, &m), (s_b, &b)])
                        }
                    }
                    return None;
                }
            }
        }
        Some((a.2, a.0))
    }

    /// Stance over [s_a, s_b] from the stage `a` with its CM vertical velocity to the stage
    /// `b` with its shape CM's velocity: the end's CM velocity, or `None` (and the state as
    /// it was) when the pinned toe would have to pull over the interval; and whether the
    /// midpoint's stage was written into `keep_mid` ([`Self::stance_interval_from`]).
    #[inline(never)]
    #[allow(clippy::too_many_arguments)] // each is one of the interval's inputs
    fn liftoff_interval(
        &mut self,
        model: &Model<f32>,
        path: &ShapePath,
        (s_a, s_b): (f32, f32),
        (a, vy_a): (&Stage, f32),
        (b, v0_b): (&Stage, [f32; 2]),
        midpoint: Midpoint,
        keep_mid: Option<&mut Stage>,
    ) -> (Option<f32>, bool) {
        let before = (self.theta1, self.momentum, self.mode);
        let kept =
            self.stance_interval_from(model, path, (s_a, s_b), Some(a), b, midpoint, keep_mid);
        let vy_b = self.stance_cm_velocity_y(b, &v0_b);
        if (vy_b - vy_a) / ((s_b - s_a) * path.h) < -model.params.gravity {
            (self.theta1, self.momentum, self.mode) = before;
            return (None, kept);
        }
        (Some(vy_b), kept)
    }

    /// The flight from `s_a` (the stage `at`, its shape CM's velocity `v0`) to the period's
    /// end: `flight_quadrature` over (s_a, 1), bit for bit, with its midpoint's and end's
    /// terms taken from the liftoff test's other stages `known` (at their s, made with both
    /// rows) where they are at those points (none, one or both: up to two shape evaluations
    /// fewer, ≈ 19 k cycles each on the ATmega128).
    #[inline(never)] // its temporaries stay out of liftoff_period's frame
    fn take_off_at(
        &mut self,
        model: &Model<f32>,
        path: &ShapePath,
        (s_a, at, v0): (f32, &Stage, [f32; 2]),
        known: [(f32, &Stage); 2],
    ) {
        self.enter_flight(model, at, v0);
        let l = self.momentum;
        // The start from the take-off stage; the end's terms are left as the sample, for θ̇1
        // at the end sample and the next period's start.
        let f0 = self.known_flight_rate(model, path, s_a, l, [(s_a, at); 2], None);
        let fm = self.known_flight_rate(model, path, 0.5 * (s_a + 1.0), l, known, None);
        let f1 = self.known_flight_rate(model, path, 1.0, l, known, Some(Rows::Flight));
        self.theta1 += simpson((1.0 - s_a) * path.h, f0, fm, f1);
        let (cm, v) = ballistic(model, self.cm, self.cm_velocity, (1.0 - s_a) * path.h);
        self.cm = cm;
        self.cm_velocity = v;
        self.flight_time = (1.0 - s_a) * path.h;
    }

    /// The CM's vertical velocity with the toe pinned, from the stance estimate at a stage
    /// (θ̇1 from its shape terms, as [`Self::rate`] would compute them) and the shape CM's
    /// velocity `v0` there ([`Model::turned_cm_velocity_y`]).
    fn stance_cm_velocity_y(&self, at: &Stage, v0: &[f32; 2]) -> f32 {
        let (t, omega_b, _) = at;
        let theta1_dot = self.stance_rate(t, omega_b);
        Model::turned_cm_velocity_y([t.x0, t.y0], *v0, self.theta1, theta1_dot)
    }

    /// θ̇1 in stance at a stage, from its terms ([`Self::rate`]'s): the liftoff test runs in
    /// the stance modes only, and the heel down holds θ1.
    fn stance_rate(&self, t: &ShapeTerms, omega_b: &Shape) -> f32 {
        match self.mode {
            ContactMode::HeelUp => row_rate(&t.ms, self.momentum, omega_b),
            _ => 0.0,
        }
    }

    /// A flight period up to the touchdown (toe or heel) located inside it, if any: the impact
    /// is applied here, and the rest of the period is left to [`Self::after_contact`], so that
    /// this frame is gone while that interval runs (on the ATmega128 the two nested were the
    /// deepest stack path: 100 B of margin left, docs/firmware.md §10).
    #[inline(never)] // its paths and impact temporaries stay out of the other modes' frames
    fn flight_period(&mut self, model: &Model<f32>, input: &StepInput, path: &ShapePath) -> Flight {
        let h = input.h;
        let l = self.momentum;
        // The two-link CM at either end, from the shape terms the quadrature has there when
        // they are of that shape (≈ 6 k cycles each on the ATmega128).
        let cm2_0 = self.two_link_cm(model, input.theta0);
        let (toe0, heel0) = foot_heights(model, self.theta1, cm2_0, self.cm[1]);
        // The span's end terms become the sample if no contact is in the period; with one, the
        // quadrature to it starts from the sample, the start's terms (one evaluation fewer).
        let (span, end_terms) = self.flight_span(model, path, l);
        let theta1_end = self.theta1 + span;
        let (cm_end, v_end) = ballistic(model, self.cm, self.cm_velocity, h);
        let cm2_1 = [end_terms.x0, end_terms.y0];
        let (toe1, heel1) = foot_heights(model, theta1_end, cm2_1, cm_end[1]);
        let crossing = |a: f32, b: f32| -> Option<f32> {
            if a > 0.0 && b <= 0.0 {
                Some(a / (a - b))
            } else if a <= 0.0 {
                Some(0.0)
            } else {
                None
            }
        };
        let leaving = self.flight_time < self.config.liftoff_window;
        let toe_at = crossing(toe0, toe1).filter(|_| !leaving);
        let heel_at = crossing(heel0, heel1).filter(|_| !leaving);
        let contact = match (toe_at, heel_at) {
            (Some(t), Some(hh)) => Some(if t <= hh { (t, true) } else { (hh, false) }),
            (Some(t), None) => Some((t, true)),
            (None, Some(hh)) => Some((hh, false)),
            (None, None) => {
                let lowest = if toe1 < heel1 { toe1 } else { heel1 };
                if input.contact_hint && lowest < self.config.hint_height && !leaving {
                    Some((0.5, toe1 <= heel1))
                } else {
                    None
                }
            }
        };
        let Some((at, toe_first)) = contact else {
            self.sample = Sample::Terms(*input.theta1, end_terms);
            self.theta1 = theta1_end;
            self.cm = cm_end;
            self.cm_velocity = v_end;
            return Flight::Through;
        };
        // Before the contact: the start sample extrapolated.
        let pre = before_contact(input);
        // It leaves the contact's terms as the sample, for the impact and the interval after.
        // Both rows at the contact: the impact and the stance after it take M_s's.
        self.theta1 += self.flight_quadrature(model, &pre, (0.0, at), l, Rows::Both);
        let (cm_c, v_c) = ballistic(model, self.cm, self.cm_velocity, at * h);
        self.cm = cm_c;
        self.cm_velocity = v_c;
        let (tb_c, wb_c) = pre.at(at);
        let t = self.terms_at(model, &tb_c, Rows::Flight);
        let theta1_dot = row_rate(&t.mf, l, &wb_c);
        let event = if toe_first {
            let sigma = toe_impact(model, self.theta1, &tb_c, theta1_dot, &wb_c, v_c);
            let theta1_c = self.theta1;
            self.enter_stance(model, &tb_c, &wb_c, sigma);
            ObserverEvent::ToeTouchdown {
                at,
                theta1: theta1_c,
                sigma,
                heel_first: false,
            }
        } else {
            // Heel impact: L_cm + m (x_CM − x_ankle) ẏ_CM is conserved (vertical impulse at
            // the ankle, frictionless).
            let (_, _, lever1) = heel_terms(model, self.theta1, &tb_c, &wb_c, 0.0);
            self.momentum = l - model.mass * lever1 * v_c[1];
            self.mode = ContactMode::HeelContact;
            ObserverEvent::HeelContact { at }
        };
        Flight::Contact { at, event }
    }

    /// ∫ θ̇1 ds·h over [s_a, s_b] in flight (θ̇1 does not depend on θ1: Simpson's rule, which
    /// is what RK4 reduces to), the start's terms from the sample when it is of that shape,
    /// and the end's left as the sample (a contact's, when `s_b` is one). The three points
    /// are evaluated out of line, so that no stage is in this frame (a flight period's
    /// contact and the interval after it are deep stack paths on the ATmega128).
    fn flight_quadrature(
        &mut self,
        model: &Model<f32>,
        path: &ShapePath,
        (s_a, s_b): (f32, f32),
        l: f32,
        end_rows: Rows,
    ) -> f32 {
        let f0 = self.flight_rate_at(model, path, s_a, l, None);
        let fm = self.flight_rate_at(model, path, 0.5 * (s_a + s_b), l, None);
        let f1 = self.flight_rate_at(model, path, s_b, l, Some(end_rows));
        simpson((s_b - s_a) * path.h, f0, fm, f1)
    }

    /// [`Self::flight_rate_at`], from a stage of `known` when one is at `s` with M_f's row (the
    /// same values).
    fn known_flight_rate(
        &mut self,
        model: &Model<f32>,
        path: &ShapePath,
        s: f32,
        l: f32,
        known: [(f32, &Stage); 2],
        keep: Option<Rows>,
    ) -> f32 {
        match known
            .iter()
            .find(|(at, k)| *at == s && k.0.rows.has(Rows::Flight))
        {
            Some((_, (t, wb, tb))) => {
                if keep.is_some() {
                    self.sample = Sample::Terms(*tb, *t);
                }
                row_rate(&t.mf, l, wb)
            }
            None => self.flight_rate_at(model, path, s, l, keep),
        }
    }

    /// θ̇1 in flight at the path's point `s` (the sample's terms when they are of its shape);
    /// with `keep`, that point's terms, with those rows (M_f's among them), become the sample.
    #[inline(never)]
    fn flight_rate_at(
        &mut self,
        model: &Model<f32>,
        path: &ShapePath,
        s: f32,
        l: f32,
        keep: Option<Rows>,
    ) -> f32 {
        let (t, wb, tb) = self.stage(model, path, s, keep.unwrap_or(Rows::Flight));
        if keep.is_some() {
            self.sample = Sample::Terms(tb, t);
        }
        row_rate(&t.mf, l, &wb)
    }

    /// `flight_quadrature` over the whole period, bit for bit, with the start's shape terms
    /// from the previous step when it ended there, and the end's returned (the caller keeps
    /// them for the next step and for θ̇1 at the end sample, `finish`, unless a contact in the
    /// period needs the start's): two evaluations a flight period instead of four
    /// (a ballistic period −24 k cycles on the ATmega128). Out of line: its stages stay out
    /// of `flight_period`'s frame, which is live during the impact's. Kept beside
    /// `flight_quadrature(.., (0.0, 1.0), ..)`, which gives the same values: its three points
    /// in one frame cost 2.5 k cycles a ballistic period less than that one's out-of-line
    /// points (which its contact caller keeps out of its frame).
    #[inline(never)]
    fn flight_span(&self, model: &Model<f32>, path: &ShapePath, l: f32) -> (f32, ShapeTerms) {
        let (t0, wb0, _) = self.stage(model, path, 0.0, Rows::Flight);
        let (tb_m, wb_m) = path.at(0.5);
        let (tb_e, wb_e) = path.at(1.0);
        let t_e = self.made_terms(model, &tb_e, Rows::Flight);
        let f0 = row_rate(&t0.mf, l, &wb0);
        let fm = row_rate(&shape_terms(model, &tb_m, Rows::Flight).mf, l, &wb_m);
        let f1 = row_rate(&t_e.mf, l, &wb_e);
        (simpson(path.h, f0, fm, f1), t_e)
    }

    /// The two-link CM (29) at θ_b: the sample's shape terms when they are of θ_b (made by the
    /// same `Configuration::of_shape` and `center_of_mass`, so the same values), else made.
    fn two_link_cm(&self, model: &Model<f32>, theta_b: &Shape) -> [f32; 2] {
        match &self.sample {
            Sample::Terms(tb, t) if tb == theta_b => [t.x0, t.y0],
            _ => model.two_link_cm(*theta_b),
        }
    }

    /// The shape terms at θ_b: the sample's when they are of θ_b, else made.
    fn terms_at(&self, model: &Model<f32>, theta_b: &Shape, rows: Rows) -> ShapeTerms {
        match &self.sample {
            Sample::Terms(tb, t) if tb == theta_b && t.rows.has(rows) => *t,
            _ => self.made_terms(model, theta_b, rows),
        }
    }

    /// [`shape_terms`] at θ_b, from the end sample's configuration when θ_b is it. In line at
    /// each caller, as the expressions it replaced (a frame of its own would deepen the stance
    /// path's stack).
    #[inline(always)]
    fn made_terms(&self, model: &Model<f32>, theta_b: &Shape, rows: Rows) -> ShapeTerms {
        terms_of(model, &self.shape_configuration(theta_b), rows)
    }

    /// A flight period: up to the contact, then the rest after it. What passes between the two
    /// is the contact's instant and event: the paths are made again from `input`, so no frame
    /// holds them while the other part runs (the two nested were the ATmega128's deepest
    /// stack path). Out of line: neither part is in `step`'s frame, which is on the liftoff
    /// test's deep path. With the end's shape terms when a stance interval after a toe strike
    /// made them ([`Self::after_contact`]).
    #[inline(never)]
    fn flight_step(
        &mut self,
        model: &Model<f32>,
        input: &StepInput,
        path: &ShapePath,
    ) -> (ObserverEvent, Option<(Shape, ShapeTerms)>) {
        match self.flight_period(model, input, path) {
            Flight::Through => (ObserverEvent::None, None),
            Flight::Contact { at, event } => self.after_contact(model, input, at, event),
        }
    }

    /// The rest of a flight period after its contact at `at` ([`Self::flight_period`]):
    /// stance after a toe strike, heel contact after a heel strike (with a toe strike inside
    /// it located). After a toe strike, also the stance interval's end terms: `finish` takes
    /// θ̇1 from them and keeps them for the next period's start (two shape evaluations
    /// fewer, the same values).
    #[inline(never)]
    fn after_contact(
        &mut self,
        model: &Model<f32>,
        input: &StepInput,
        at: f32,
        event: ObserverEvent,
    ) -> (ObserverEvent, Option<(Shape, ShapeTerms)>) {
        let post = ShapePath::after_impact(
            input.h,
            at,
            contact_shape(input, at),
            *input.theta1,
            *input.omega1,
        );
        match self.mode {
            ContactMode::HeelContact => match self.heel_interval(model, &post, at, 1.0) {
                ObserverEvent::None => (event, None),
                toe => (toe, None),
            },
            _ => (event, Some(self.stance_interval(model, &post, at, 1.0))),
        }
    }

    /// Heel-contact dynamics over [s_a, s_b]; a toe strike inside it is located and the rest of
    /// the interval is integrated in stance.
    #[inline(never)]
    fn heel_interval(
        &mut self,
        model: &Model<f32>,
        path: &ShapePath,
        s_a: f32,
        s_b: f32,
    ) -> ObserverEvent {
        let start = self.heel_start_at(model, path, s_a);
        let (theta1_b, p_b) =
            heel_rk4_from(model, path, (s_a, s_b), self.theta1, self.momentum, start);
        if theta1_b >= 0.0 {
            let event = self.toe_strike_on_heel(model, path, (s_a, s_b), theta1_b, start);
            if let ObserverEvent::ToeTouchdown { at, .. } = event {
                // The rest in stance, after the strike's frame is gone (the two nested were
                // the ATmega128's deepest stack path).
                self.stance_rest(model, path, at, s_b);
            }
            return event;
        }
        self.theta1 = theta1_b;
        self.momentum = p_b;
        self.cm[0] += self.cm_velocity[0] * (s_b - s_a) * path.h;
        let (tb, wb) = path.at(s_b);
        let end = heel_end(model, theta1_b, p_b, &tb, &wb);
        self.cm_velocity[1] = -end.lever_rate;
        self.cm[1] = heel_cm_height(model, theta1_b, &tb);
        self.sample = Sample::Heel(end);
        ObserverEvent::None
    }

    /// [`heel_start`] at s_a, from the end sample's [`HeelEnd`] when the interval starts
    /// there: the previous heel interval's end, the same state.
    fn heel_start_at(&self, model: &Model<f32>, path: &ShapePath, s_a: f32) -> (f32, f32) {
        let kept = (s_a == 0.0)
            .then(|| {
                let (tb, wb) = path.at(s_a);
                self.kept_heel(&tb, &wb).map(|e| (e.theta1_dot, e.p1_dot))
            })
            .flatten();
        kept.unwrap_or_else(|| heel_start(model, path, s_a, self.theta1, self.momentum))
    }

    /// The kept [`HeelEnd`] when it is of the present state (θ1, p) at (θ_b, θ̇_b).
    fn kept_heel(&self, theta_b: &Shape, omega_b: &Shape) -> Option<&HeelEnd> {
        match &self.sample {
            Sample::Heel(e) if e.is_at(self.theta1, self.momentum, theta_b, omega_b) => Some(e),
            _ => None,
        }
    }

    /// Stance over [s_a, s_b] from the contact mode just entered. Out of line: the interval's
    /// end stage, which it returns, stays out of [`Self::heel_interval`]'s frame.
    #[inline(never)]
    fn stance_rest(&mut self, model: &Model<f32>, path: &ShapePath, s_a: f32, s_b: f32) {
        self.stance_interval(model, path, s_a, s_b);
    }

    /// The toe strikes inside a heel-contact interval [s_a, s_b] whose end has θ1 = `theta1_b`
    /// ≥ 0: located where θ1 crosses 0 (linearly between the ends) and the impact applied
    /// there; the caller integrates the rest in stance. `start` is the interval's derivative
    /// at s_a, which the RK4 to the strike starts from as well (the same point and state).
    /// Out of line: its temporaries stay out of [`Self::heel_interval`]'s frame, on the
    /// deepest stack path (its RK4).
    #[inline(never)]
    fn toe_strike_on_heel(
        &mut self,
        model: &Model<f32>,
        path: &ShapePath,
        (s_a, s_b): (f32, f32),
        theta1_b: f32,
        start: (f32, f32),
    ) -> ObserverEvent {
        let (theta1_a, p_a) = (self.theta1, self.momentum);
        let frac = if theta1_b - theta1_a > 0.0 {
            -theta1_a / (theta1_b - theta1_a)
        } else {
            1.0
        };
        let s_t = s_a + frac * (s_b - s_a);
        let (theta1_t, p_t) = heel_rk4_from(model, path, (s_a, s_t), theta1_a, p_a, start);
        let (tb, wb) = path.at(s_t);
        let (theta1_dot, lv, _) = heel_terms(model, theta1_t, &tb, &wb, p_t);
        let v = [self.cm_velocity[0], -lv];
        self.theta1 = if theta1_t > 0.0 { theta1_t } else { 0.0 };
        let sigma = toe_impact(model, self.theta1, &tb, theta1_dot, &wb, v);
        let theta1_c = self.theta1;
        self.enter_stance(model, &tb, &wb, sigma);
        ObserverEvent::ToeTouchdown {
            at: s_t,
            theta1: theta1_c,
            sigma,
            heel_first: true,
        }
    }
}

/// The heel-contact derivative ([`heel_derivative`]) at s_a of `path` from (θ1, p1): the first
/// stage of [`heel_rk4_from`], which a toe strike's RK4 to the strike shares with its
/// interval's (≈ 23 k cycles on the ATmega128: the Hermite point and a heel geometry).
#[inline(never)]
fn heel_start(model: &Model<f32>, path: &ShapePath, s_a: f32, theta1: f32, p1: f32) -> (f32, f32) {
    let (tb, wb) = path.at(s_a);
    heel_derivative(model, theta1, &tb, &wb, p1, model.mass, model.weight())
}

/// The heel-contact dynamics over [s_a, s_b] of `path`, one RK4 step from (θ1, p1) whose
/// start derivative is `start` ([`heel_start`]). Out of line: its stages stay out of the
/// callers' frames.
#[inline(never)]
fn heel_rk4_from(
    model: &Model<f32>,
    path: &ShapePath,
    (s_a, s_b): (f32, f32),
    theta1: f32,
    p1: f32,
    start: (f32, f32),
) -> (f32, f32) {
    let mg = model.weight();
    let m = model.mass;
    // The path at the two later stage points, the midpoint's once for stages 2 and 3 (a
    // Hermite point is ≈ 6 k cycles on the ATmega128).
    let (mid, end) = (path.at(0.5 * (s_a + s_b)), path.at(s_b));
    let f = |stage: usize, th1: f32, p: f32| -> (f32, f32) {
        let (tb, wb) = if stage < 2 { &mid } else { &end };
        heel_derivative(model, th1, tb, wb, p, m, mg)
    };
    rk4_staged_from(start, f, (s_b - s_a) * path.h, theta1, p1)
}

/// θ1 of the foot resting on the ankle spring: τ1 = m g x_CM = −K4 θ1, i.e. −m g x_CM0/K4
/// (never positive: a CM ahead of the toe does not rest on the heel).
pub fn static_deflection(model: &Model<f32>, theta_b: &Shape) -> f32 {
    deflection(model, model.two_link_cm(*theta_b)[0])
}

/// [`static_deflection`] for a two-link CM at x_CM0 = `x0`.
fn deflection(model: &Model<f32>, x0: f32) -> f32 {
    let k4 = model.params.contact.k4;
    let d = if k4 > 0.0 {
        -model.weight() * x0 / k4
    } else {
        0.0
    };
    if d < 0.0 {
        d
    } else {
        0.0
    }
}

/// σ with the foot held flat (θ̇1 = 0): M_s,1b θ̇_b.
fn constraint_sigma(ms: &Vec4<f32>, omega_b: &Shape) -> f32 {
    let mut s = 0.0;
    for j in 0..JOINT_COUNT {
        s += ms[j + 1] * omega_b[j];
    }
    s
}

/// σ⁺ of (17) for the toe impact at (θ1, θ_b) with velocities θ̇⁻ and CM velocity v⁻.
fn toe_impact(
    model: &Model<f32>,
    theta1: f32,
    theta_b: &Shape,
    theta1_dot: f32,
    omega_b: &Shape,
    v: [f32; 2],
) -> f32 {
    let cfg = Configuration::new(&[theta1, theta_b[0], theta_b[1], theta_b[2]]);
    model.post_impact_sigma(&cfg, &[theta1_dot, omega_b[0], omega_b[1], omega_b[2]], v)
}

/// Simpson's rule over `span` from the integrand at the start, the midpoint and the end.
fn simpson(span: f32, f0: f32, fm: f32, f1: f32) -> f32 {
    span * (1.0 / 6.0) * (f0 + 4.0 * fm + f1)
}

/// The CM after `t` seconds of free fall, eq. (1).
fn ballistic(model: &Model<f32>, r: [f32; 2], v: [f32; 2], t: f32) -> ([f32; 2], [f32; 2]) {
    let g = model.params.gravity;
    (
        [r[0] + v[0] * t, r[1] + v[1] * t - 0.5 * g * t * t],
        [v[0], v[1] - g * t],
    )
}

/// (toe, ankle) heights for a CM at height `cm_y`: y_toe = y_CM − f_CM,y(θ), with f_CM the
/// two-link CM (29) `[x0, y0]` of the shape rotated by θ1; y_ankle = y_toe + d1 sin θ1.
fn foot_heights(model: &Model<f32>, theta1: f32, [x0, y0]: [f32; 2], cm_y: f32) -> (f32, f32) {
    let (s1, c1) = libm_sin_cos(theta1);
    let toe = cm_y - (x0 * s1 + y0 * c1);
    let d1 = model.params.links[0].length;
    (toe, toe + d1 * s1)
}

/// CM height with the ankle on the ground: y_CM = f_CM,y(θ) − d1 sin θ1.
fn heel_cm_height(model: &Model<f32>, theta1: f32, theta_b: &Shape) -> f32 {
    let [x0, y0] = model.two_link_cm(*theta_b);
    let (s1, c1) = libm_sin_cos(theta1);
    x0 * s1 + y0 * c1 - model.params.links[0].length * s1
}

/// Heel contact at (θ1, θ_b, θ̇_b) with momentum p1: (θ̇1, lever·θ̇, lever_1), where lever =
/// ∂y_ankle/∂θ with the CM held (= −J_y + d1 cos θ1 e1; lever_1 = x_ankle − x_CM), and
/// θ̇1 = (p1 − M_h,1b θ̇_b)/M_h,11 with M_h = M_f + m lever leverᵀ.
fn heel_terms(
    model: &Model<f32>,
    theta1: f32,
    theta_b: &Shape,
    omega_b: &Shape,
    p1: f32,
) -> (f32, f32, f32) {
    let g = heel_geometry(model, theta1, theta_b);
    let theta1_dot = g.rate(model.mass, p1, omega_b);
    (theta1_dot, g.lever_rate(theta1_dot, omega_b), g.lever[0])
}

/// [`HeelEnd`] at (θ1, p1, θ_b, θ̇_b): θ̇1 and lever·θ̇ as [`heel_terms`] gives them, ṗ1 as
/// [`heel_derivative`] does (each in its own order of sums: the same bits), from one geometry.
#[inline(never)]
fn heel_end(model: &Model<f32>, theta1: f32, p1: f32, theta_b: &Shape, omega_b: &Shape) -> HeelEnd {
    let g = heel_geometry(model, theta1, theta_b);
    let theta1_dot = g.rate(model.mass, p1, omega_b);
    HeelEnd {
        theta1,
        p1,
        theta_b: *theta_b,
        omega_b: *omega_b,
        theta1_dot,
        lever_rate: g.lever_rate(theta1_dot, omega_b),
        p1_dot: heel_p1_dot(&g, model.mass, model.weight(), theta1_dot, omega_b),
    }
}

/// What the heel contact's dynamics take from a configuration: row 1 of M_f, the lever
/// ∂y_ankle/∂θ (CM held) and its derivative in θ1.
struct HeelGeometry {
    mf: Vec4<f32>,
    lever: Vec4<f32>,
    dlever: Vec4<f32>,
}

impl HeelGeometry {
    /// lever·θ̇, the ankle's vertical velocity with the CM held, as [`heel_terms`] sums it.
    fn lever_rate(&self, theta1_dot: f32, omega_b: &Shape) -> f32 {
        let lever = &self.lever;
        let mut lv = lever[0] * theta1_dot;
        for j in 0..JOINT_COUNT {
            lv += lever[j + 1] * omega_b[j];
        }
        lv
    }

    /// θ̇1 = (p1 − M_h,1b θ̇_b)/M_h,11 with M_h's row 1 = M_f's + m lever_1 lever.
    fn rate(&self, m: f32, p1: f32, omega_b: &Shape) -> f32 {
        let (mf, lever) = (&self.mf, &self.lever);
        let mh: Vec4<f32> = core::array::from_fn(|c| mf[c] + m * lever[0] * lever[c]);
        row_rate(&mh, p1, omega_b)
    }
}

/// [`HeelGeometry`] at (θ1, θ_b). Out of line: its configuration stays in its own frame,
/// not in the heel RK4's, which is on the ATmega128's deepest stack path (a heel strike).
#[inline(never)]
fn heel_geometry(model: &Model<f32>, theta1: f32, theta_b: &Shape) -> HeelGeometry {
    let cfg = Configuration::new(&[theta1, theta_b[0], theta_b[1], theta_b[2]]);
    let [jx, jy] = model.cm_jacobian(&cfg);
    let d1 = model.params.links[0].length;
    let mut lever = jy.map(|v| -v);
    lever[0] += d1 * cfg.cos_q[0];
    let mut dlever = jx.map(|v| -v);
    dlever[0] -= d1 * cfg.sin_q[0];
    HeelGeometry {
        mf: model.flight_first_row(&cfg),
        lever,
        dlever,
    }
}

/// (θ̇1, ṗ1) with the ankle on the ground: ṗ1 = m (lever·θ̇)(∂lever/∂θ1·θ̇) + m g lever_1,
/// the Euler–Lagrange equation of θ1 for L = ½θ̇ᵀM_fθ̇ + ½m(lever·θ̇)² − m g y_CM(θ).
fn heel_derivative(
    model: &Model<f32>,
    theta1: f32,
    theta_b: &Shape,
    omega_b: &Shape,
    p1: f32,
    m: f32,
    mg: f32,
) -> (f32, f32) {
    let g = heel_geometry(model, theta1, theta_b);
    let theta1_dot = g.rate(m, p1, omega_b);
    (theta1_dot, heel_p1_dot(&g, m, mg, theta1_dot, omega_b))
}

/// ṗ1 of [`heel_derivative`] from the geometry and θ̇1.
fn heel_p1_dot(g: &HeelGeometry, m: f32, mg: f32, theta1_dot: f32, omega_b: &Shape) -> f32 {
    let w = [theta1_dot, omega_b[0], omega_b[1], omega_b[2]];
    let (mut lv, mut dlv) = (0.0, 0.0);
    for c in 0..4 {
        lv += g.lever[c] * w[c];
        dlv += g.dlever[c] * w[c];
    }
    m * lv * dlv + mg * g.lever[0]
}

/// A flight period's shape before its contact: the start sample extrapolated with the
/// predicted acceleration.
fn before_contact(input: &StepInput) -> ShapePath {
    ShapePath::extrapolated(input.h, *input.theta0, *input.omega0, *input.accel)
}

/// θ_b at the contact `at` of a flight period ([`before_contact`]). Out of line: the path it
/// is taken from stays out of [`Observer::after_contact`]'s frame, on the deepest stack path
/// (a heel strike).
#[inline(never)]
fn contact_shape(input: &StepInput, at: f32) -> Shape {
    before_contact(input).at(at).0
}

/// The toe-pinned (θ̇1, σ̇) at a stage: θ̇1 from M_s's row, σ̇ = −m g x_CM (`mg` = m g).
#[inline(always)] // in the RK4's stages as it was when it was their closure (≈ 0.1 k a call)
fn stance_derivative(mg: f32, (t, wb, _): &Stage, th1: f32, sg: f32) -> (f32, f32) {
    let (sin1, cos1) = libm_sin_cos(th1);
    let x_cm = t.x0 * cos1 - t.y0 * sin1;
    (row_rate(&t.ms, sg, wb), -mg * x_cm)
}

/// The toe-pinned (θ1, σ) RK4 step over the stages (start, midpoint, end).
fn stance_rk4(
    model: &Model<f32>,
    stages: [&Stage; 3],
    h: f32,
    theta1: f32,
    sigma: f32,
) -> (f32, f32) {
    let k1 = stance_derivative(model.weight(), stages[0], theta1, sigma);
    stance_rk4_from(model, stages, h, (theta1, sigma), k1)
}

/// [`stance_rk4`] with the start's derivative `k1` given ([`stance_derivative`]).
#[inline(never)] // its closure's state stays out of the stance interval's frame
fn stance_rk4_from(
    model: &Model<f32>,
    stages: [&Stage; 3],
    h: f32,
    (theta1, sigma): (f32, f32),
    k1: (f32, f32),
) -> (f32, f32) {
    let mg = model.weight();
    let f = |stage: usize, th1: f32, sg: f32| stance_derivative(mg, stages[stage], th1, sg);
    rk4_staged_from(k1, f, h, theta1, sigma)
}

/// One classical RK4 step of (θ1, p) over dt from the start's derivative `(k1x, k1p)`, the
/// later stages' given per stage point (1 midpoint, used by stages 2 and 3; 2 end), so that
/// what depends only on the point is evaluated once.
fn rk4_staged_from<F: Fn(usize, f32, f32) -> (f32, f32)>(
    (k1x, k1p): (f32, f32),
    f: F,
    dt: f32,
    x: f32,
    p: f32,
) -> (f32, f32) {
    let (k2x, k2p) = f(1, x + 0.5 * dt * k1x, p + 0.5 * dt * k1p);
    let (k3x, k3p) = f(1, x + 0.5 * dt * k2x, p + 0.5 * dt * k2p);
    let (k4x, k4p) = f(2, x + dt * k3x, p + dt * k3p);
    // dt/6 as a product: a divide is ~480 cycles on the ATmega128, a product ~105.
    let w = dt * (1.0 / 6.0);
    (
        x + w * (k1x + 2.0 * k2x + 2.0 * k3x + k4x),
        p + w * (k1p + 2.0 * k2p + 2.0 * k3p + k4p),
    )
}

fn libm_sin_cos(x: f32) -> (f32, f32) {
    <f32 as crate::model::Scalar>::sin_cos(x)
}

#[cfg(test)]
mod tests;
