//! The plant state and the quantities derived from it (toe, GRF, energy).

use brail_firmware::model::{Configuration, Model, Vec4};
use serde::Serialize;

/// Which contact holds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum Contact {
    /// Toe pinned at (toe_x, 0) (takeoff and touchdown phases).
    Stance {
        toe_x: f64,
    },
    Flight,
}

/// Ground reaction forces in the world frame, N.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Grf {
    pub toe: [f64; 2],
    pub ankle: [f64; 2],
}

/// Mechanical energy, J.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Energy {
    pub kinetic: f64,
    pub potential: f64,
    /// Ankle spring, ½ K4 θ1² while θ1 < 0.
    pub spring: f64,
}

impl Energy {
    pub fn total(&self) -> f64 {
        self.kinetic + self.potential + self.spring
    }
}

/// Full plant state. In stance `cm`/`cm_velocity` are kept consistent with the pinned toe.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantState {
    pub t: f64,
    pub theta: Vec4<f64>,
    pub theta_dot: Vec4<f64>,
    pub contact: Contact,
    /// World CM position and velocity (x backward, y up), m and m/s.
    pub cm: [f64; 2],
    pub cm_velocity: [f64; 2],
}

impl PlantState {
    pub(super) fn stance_vector(&self) -> [f64; 8] {
        let (t, w) = (self.theta, self.theta_dot);
        [t[0], t[1], t[2], t[3], w[0], w[1], w[2], w[3]]
    }

    pub(super) fn flight_vector(&self) -> [f64; 12] {
        let (t, w, c, v) = (self.theta, self.theta_dot, self.cm, self.cm_velocity);
        [
            t[0], t[1], t[2], t[3], w[0], w[1], w[2], w[3], c[0], c[1], v[0], v[1],
        ]
    }

    /// Sets a stance state; `cfg` is its configuration (already at hand where this is called).
    pub(super) fn set_stance(
        &mut self,
        model: &Model<f64>,
        cfg: &Configuration<f64>,
        toe_x: f64,
        x: &[f64; 8],
        t: f64,
    ) {
        self.t = t;
        self.theta = [x[0], x[1], x[2], x[3]];
        self.theta_dot = [x[4], x[5], x[6], x[7]];
        let r = model.center_of_mass(cfg);
        self.cm = [toe_x + r[0], r[1]];
        self.cm_velocity = model.cm_velocity(cfg, &self.theta_dot);
    }

    pub(super) fn set_flight(&mut self, x: &[f64; 12], t: f64) {
        self.t = t;
        self.theta = [x[0], x[1], x[2], x[3]];
        self.theta_dot = [x[4], x[5], x[6], x[7]];
        self.cm = [x[8], x[9]];
        self.cm_velocity = [x[10], x[11]];
    }

    /// The toe in the world, m.
    pub fn toe(&self, model: &Model<f64>) -> [f64; 2] {
        match self.contact {
            Contact::Stance { toe_x } => [toe_x, 0.0],
            Contact::Flight => {
                let r = model.center_of_mass(&Configuration::new(&self.theta));
                [self.cm[0] - r[0], self.cm[1] - r[1]]
            }
        }
    }

    /// Angular momentum about the world point at the toe's ground position in stance, or
    /// about the CM in flight (the first row of M_s θ̇ or M_f θ̇), kg·m²/s.
    pub fn angular_momentum_about_cm(&self, model: &Model<f64>) -> f64 {
        let cfg = Configuration::new(&self.theta);
        let mf = model.flight_mass_matrix(&cfg);
        (0..4).map(|c| mf[0][c] * self.theta_dot[c]).sum()
    }

    pub fn energy(&self, model: &Model<f64>) -> Energy {
        let cfg = Configuration::new(&self.theta);
        let m = model.mass;
        let v = self.cm_velocity;
        let mf = model.flight_mass_matrix(&cfg);
        let w = self.theta_dot;
        let spin: f64 = (0..4)
            .map(|r| (0..4).map(|c| w[r] * mf[r][c] * w[c]).sum::<f64>())
            .sum();
        let theta1 = self.theta[0];
        let spring = match self.contact {
            Contact::Stance { .. } if theta1 < 0.0 => {
                0.5 * model.params.contact.k4 * theta1 * theta1
            }
            _ => 0.0,
        };
        Energy {
            kinetic: 0.5 * m * (v[0] * v[0] + v[1] * v[1]) + 0.5 * spin,
            potential: m * model.params.gravity * self.cm[1],
            spring,
        }
    }
}
