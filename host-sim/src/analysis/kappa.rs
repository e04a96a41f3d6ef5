//! The landing constants K1..K5 of (30)/(32) and the shape-dependent κ1..κ4(ξ1) of (37).

use brail_firmware::model::{Configuration, Model};
use serde::Serialize;

/// κ1..κ4 of eq. (37) at one shape θ_b = θ_bl^d + ξ1. At ξ1 = 0 they are K1, K2, K3 of (30)
/// (and κ4 is the coupling row that vanishes from (31) because ξ2 = 0 there).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Kappa {
    /// κ1 = 1 / M_s,1,1(θ_b), kg⁻¹·m⁻².
    pub k1: f64,
    /// κ2 = m g √(x_CM0² + y_CM0²), N·m.
    pub k2: f64,
    /// κ3 = tan⁻¹(x_CM0 / y_CM0), rad: the foot angle at which x_CM = 0 (Lemma 1).
    pub k3: f64,
    /// κ4 = (M_s,1,2, M_s,1,3, M_s,1,4) / M_s,1,1 (dimensionless).
    pub k4: [f64; 3],
}

impl Kappa {
    /// κ(θ_b) from the model: one mass-matrix row and the two-link CM (29).
    pub fn at_shape(model: &Model<f64>, theta_b: [f64; 3]) -> Self {
        let cfg = Configuration::new(&[0.0, theta_b[0], theta_b[1], theta_b[2]]);
        let m = model.stance_mass_matrix(&cfg);
        let [x, y] = model.center_of_mass(&cfg);
        let m11 = m[0][0];
        Kappa {
            k1: 1.0 / m11,
            k2: model.weight() * x.hypot(y),
            k3: x.atan2(y),
            k4: [m[0][1] / m11, m[0][2] / m11, m[0][3] / m11],
        }
    }

    /// σ̇ without the contact: κ2 sin(θ1 − κ3) = −m g x_CM(θ_a), eqs. (29), (36).
    pub fn gravity_moment(&self, theta1: f64) -> f64 {
        self.k2 * (theta1 - self.k3).sin()
    }

    /// θ̇1 = κ1 σ − κ4·ξ2, the third line of (36) (σ = M_s,1 θ̇, eq. (16)).
    pub fn theta1_rate(&self, sigma: f64, xi2: &[f64; 3]) -> f64 {
        self.k1 * sigma - (self.k4[0] * xi2[0] + self.k4[1] * xi2[1] + self.k4[2] * xi2[2])
    }

    /// x_CM(θ1, θ_b) by (29): (κ2 / m g) sin(κ3 − θ1), m.
    pub fn x_cm(&self, model: &Model<f64>, theta1: f64) -> f64 {
        self.k2 / model.weight() * (self.k3 - theta1).sin()
    }
}

/// The ankle–ground torque τ1 of (32), as the stability analysis writes it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Ground {
    /// K4 = k d1², N·m.
    pub k4: f64,
    /// K5 = D d1² K1, s⁻¹.
    pub k5: f64,
    /// If true the ground only pushes, τ1 = max(0, ·), as the plant (docs/model.md); the
    /// paper's (32) and Theorems 2–4 do not clamp (the default).
    pub push_only: bool,
}

impl Ground {
    /// τ1 of (32): −K4 θ1 − K5 σ for θ1 ≤ 0 (subsystem B), 0 for θ1 > 0 (subsystem A).
    pub fn tau1(&self, theta1: f64, sigma: f64) -> f64 {
        if theta1 > 0.0 {
            return 0.0;
        }
        let t = -self.k4 * theta1 - self.k5 * sigma;
        if self.push_only {
            t.max(0.0)
        } else {
            t
        }
    }
}

/// K1..K5 of (30) and (32) at the touchdown posture θ_bl^d, and what follows from them.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Constants {
    #[serde(rename = "K1")]
    pub k1: f64,
    #[serde(rename = "K2")]
    pub k2: f64,
    #[serde(rename = "K3")]
    pub k3: f64,
    #[serde(rename = "K4")]
    pub k4: f64,
    #[serde(rename = "K5")]
    pub k5: f64,
    /// (x_CM0, y_CM0)(θ_bl^d), m.
    pub x_cm0: f64,
    pub y_cm0: f64,
    /// The stable equilibrium of (31), θ1 ≈ −K2 sin K3 / K4 (footnote 7), rad.
    pub theta1_equilibrium: f64,
    /// The unstable equilibrium of (33), θ1 = K3, rad.
    pub theta1_saddle: f64,
}

impl Constants {
    pub fn new(model: &Model<f64>, posture: [f64; 3], ground: &Ground) -> Self {
        let lc = model.landing_constants(posture);
        Constants {
            k1: lc.k1,
            k2: lc.k2,
            k3: lc.k3,
            k4: ground.k4,
            k5: ground.k5,
            x_cm0: lc.x_cm0,
            y_cm0: lc.y_cm0,
            theta1_equilibrium: -lc.k2 * lc.k3.sin() / ground.k4,
            theta1_saddle: lc.k3,
        }
    }

    /// U(θ_e) − U(0) with U(θ1) = (K2/K1) cos(θ1 − K3) + K4 θ1²/(2 K1) the potential of
    /// (34), whose energy E = σ²/2 + U obeys dE/dt = −K5 σ² in B (docs/stability.md §ZD2).
    /// Negative: the stable equilibrium lies below the switching plane's energy.
    pub fn equilibrium_energy(&self) -> f64 {
        let te = self.theta1_equilibrium;
        self.k2 / self.k1 * ((te - self.k3).cos() - self.k3.cos())
            + self.k4 * te * te / (2.0 * self.k1)
    }

    /// V_ZD^max of (43): (K2/K1)(1 − cos(θ10 − K3)).
    pub fn v_zd_max(&self, theta10: f64) -> f64 {
        self.k2 / self.k1 * (1.0 - (theta10 - self.k3).cos())
    }
}
