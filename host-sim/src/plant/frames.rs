//! The equations of motion of each contact mode, split so that everything that depends only
//! on the state (trigonometry, mass-matrix factors, bias, contact forces) is computed once
//! per state and reused for any joint torques (the controller changes them every step).

use super::state::Grf;
use brail_firmware::model::linalg::Ldl4;
use brail_firmware::model::{Configuration, DampingForm, Model, Vec4};

/// Stance at one state: M_s θ̈ = τ_s − V_s − G_s, eq. (9).
#[derive(Clone, Copy, Debug)]
pub struct StanceFrame {
    pub cfg: Configuration<f64>,
    theta_dot: Vec4<f64>,
    ldl: Option<Ldl4<f64>>,
    bias: Vec4<f64>,
    /// τ1 of eq. (7)/(32).
    pub tau1: f64,
}

impl StanceFrame {
    /// `heel_damping`: the form of the ankle contact's damper (the model's own, or the point
    /// form while the heel's contact began with a strike from the air; `Plant::heel_damping`).
    pub fn new(model: &Model<f64>, x: &[f64; 8], heel_damping: DampingForm) -> Self {
        let theta = [x[0], x[1], x[2], x[3]];
        let theta_dot = [x[4], x[5], x[6], x[7]];
        let cfg = Configuration::new(&theta);
        let d = model.stance_dynamics(&cfg, &theta_dot);
        let sigma: f64 = (0..4).map(|c| d.mass[0][c] * theta_dot[c]).sum();
        let tau1 = model.ankle_contact_torque_in(heel_damping, theta[0], theta_dot[0], sigma);
        StanceFrame {
            cfg,
            theta_dot,
            ldl: Ldl4::factor(&d.mass),
            bias: d.bias(),
            tau1,
        }
    }

    /// θ̈ under joint torques u (NaN if M_s could not be factored).
    pub fn acceleration(&self, u: [f64; 3]) -> Vec4<f64> {
        let tau = [self.tau1, u[0], u[1], u[2]];
        let rhs: Vec4<f64> = core::array::from_fn(|i| tau[i] - self.bias[i]);
        self.ldl.map_or([f64::NAN; 4], |f| f.solve(&rhs))
    }

    pub fn derivative(&self, acc: &Vec4<f64>) -> [f64; 8] {
        let w = self.theta_dot;
        [w[0], w[1], w[2], w[3], acc[0], acc[1], acc[2], acc[3]]
    }

    /// Ground reaction on the toe (world frame): m a_CM + m g ŷ − F_ankle, and the ankle force.
    pub fn reaction(&self, model: &Model<f64>, acc: &Vec4<f64>) -> Grf {
        let a = model.cm_acceleration(&self.cfg, &self.theta_dot, acc);
        let m = model.mass;
        let d1 = model.params.links[0].length;
        // τ1 is the moment about the toe of a vertical force at the ankle (Fig. 3).
        let ankle_y = self.tau1 / (d1 * self.cfg.cos_q[0]);
        Grf {
            toe: [m * a[0], m * (a[1] + model.params.gravity) - ankle_y],
            ankle: [0.0, ankle_y],
        }
    }
}

/// Flight at one state: rotational rows of eq. (14), the CM under gravity (1), and the
/// ankle–ground force when the heel is on the ground while the toe is up.
#[derive(Clone, Copy, Debug)]
pub struct FlightFrame {
    theta_dot: Vec4<f64>,
    cm_velocity: [f64; 2],
    ldl: Option<Ldl4<f64>>,
    /// −V_f plus the generalized force of the ankle contact.
    passive: Vec4<f64>,
    /// ∂y_ankle/∂θ with the CM held: the generalized force of a unit vertical ankle force.
    lever: Vec4<f64>,
    /// Vertical ankle–ground force, N.
    pub ankle_force: f64,
    /// Toe and ankle heights above the ground, m.
    pub toe_height: f64,
    pub ankle_height: f64,
}

impl FlightFrame {
    /// `heel_damping`: the form of the heel contact's damper (the model's own after a toe
    /// lift with the heel down, the point form after a heel strike from the air; see
    /// `Plant::heel_from_air`).
    pub fn new(model: &Model<f64>, x: &[f64; 12], heel_damping: DampingForm) -> Self {
        let theta = [x[0], x[1], x[2], x[3]];
        let theta_dot = [x[4], x[5], x[6], x[7]];
        let cfg = Configuration::new(&theta);
        let d = model.flight_dynamics(&cfg, &theta_dot);
        let r = model.center_of_mass(&cfg);
        let [_, jy] = model.cm_jacobian(&cfg);
        let d1 = model.params.links[0].length;
        // ∂y_ankle/∂θ with the CM held: the lever of a vertical ankle force on θ.
        let mut lever = jy.map(|v| -v);
        lever[0] += d1 * cfg.cos_q[0];
        let toe_height = x[9] - r[1];
        let ankle_height = toe_height + d1 * cfg.sin_q[0];
        let ankle_rate = x[11] + (0..4).map(|k| lever[k] * theta_dot[k]).sum::<f64>();
        let ankle_force = if ankle_height < 0.0 {
            let sigma_toe = model.pre_impact_momentum(&cfg, &theta_dot, [x[10], x[11]])[0];
            model.ankle_ground_force_in(
                heel_damping,
                -ankle_height,
                -ankle_rate,
                sigma_toe,
                theta[0],
            )
        } else {
            0.0
        };
        let passive = core::array::from_fn(|r| -d.coriolis[r] + ankle_force * lever[r]);
        FlightFrame {
            theta_dot,
            cm_velocity: [x[10], x[11]],
            ldl: Ldl4::factor(&d.mass),
            passive,
            lever,
            ankle_force,
            toe_height,
            ankle_height,
        }
    }

    /// The state `x` (this frame's) after an inelastic heel strike: a vertical impulse P at
    /// the ankle point, frictionless like the toe's in (15), that stops its downward motion:
    /// M_f Δθ̇ = lever·P, m Δẏ_CM = P, ẏ_ankle = 0 after. `x` unchanged if the ankle is not
    /// moving down (or M_f is singular).
    pub fn heel_impact(&self, model: &Model<f64>, x: &[f64; 12]) -> [f64; 12] {
        let w = self.theta_dot;
        let rate = x[11] + (0..4).map(|k| self.lever[k] * w[k]).sum::<f64>();
        let Some(ldl) = self.ldl.filter(|_| rate < 0.0) else {
            return *x;
        };
        let per_p = ldl.solve(&self.lever);
        let gain = 1.0 / model.mass + (0..4).map(|k| self.lever[k] * per_p[k]).sum::<f64>();
        let p = -rate / gain;
        let mut out = *x;
        for k in 0..4 {
            out[4 + k] += per_p[k] * p;
        }
        out[11] += p / model.mass;
        out
    }

    pub fn derivative(&self, model: &Model<f64>, u: [f64; 3]) -> [f64; 12] {
        let p = self.passive;
        let rhs = [p[0], p[1] + u[0], p[2] + u[1], p[3] + u[2]];
        let acc = self.ldl.map_or([f64::NAN; 4], |f| f.solve(&rhs));
        let (w, v) = (self.theta_dot, self.cm_velocity);
        let ay = self.ankle_force / model.mass - model.params.gravity;
        [
            w[0], w[1], w[2], w[3], acc[0], acc[1], acc[2], acc[3], v[0], v[1], 0.0, ay,
        ]
    }
}
