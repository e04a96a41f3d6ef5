//! The two-link quantities of Section IV (Fig. 6) and the landing constants K1..K3 of (30).

use super::{Configuration, Model, Scalar};

/// K1, K2, K3 of eq. (30) and the two-link CM (x_CM0, y_CM0) they come from.
#[derive(Clone, Copy, Debug)]
pub struct LandingConstants<S> {
    /// x_CM0(θ_b), y_CM0(θ_b): the whole-body CM in the foot frame (X_f, Y_f) of Fig. 6, m.
    pub x_cm0: S,
    pub y_cm0: S,
    /// K1 = 1 / M_s,1,1, kg⁻¹·m⁻².
    pub k1: S,
    /// K2 = m g √(x_CM0² + y_CM0²), N·m.
    pub k2: S,
    /// K3 = tan⁻¹(x_CM0 / y_CM0), rad.
    pub k3: S,
}

impl<S: Scalar> Model<S> {
    /// (x_CM0, y_CM0)(θ_b): f_CM at θ1 = 0, so that eq. (29) holds for any θ1.
    pub fn two_link_cm(&self, theta_b: [S; 3]) -> [S; 2] {
        let cfg = Configuration::of_shape(&theta_b);
        self.center_of_mass(&cfg)
    }

    /// K1, K2, K3 of eq. (30) for a shape θ_b (the touchdown posture θ_bl^d).
    pub fn landing_constants(&self, theta_b: [S; 3]) -> LandingConstants<S> {
        let cfg = Configuration::new(&[S::ZERO, theta_b[0], theta_b[1], theta_b[2]]);
        let [x, y] = self.center_of_mass(&cfg);
        let m11 = self.stance_mass_matrix(&cfg)[0][0];
        LandingConstants {
            x_cm0: x,
            y_cm0: y,
            k1: S::ONE / m11,
            k2: self.weight() * (x * x + y * y).sqrt(),
            k3: x.atan2(y),
        }
    }
}
