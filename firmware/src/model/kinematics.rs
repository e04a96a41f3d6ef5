//! Positions in the sagittal plane relative to the toe: joints, link CMs, the whole-body
//! CM f_CM of eq. (2) and its Jacobian, eq. (3).

use super::{Configuration, Model, Scalar, Vec4};

/// A point (x, y), m; x positive backward, y up, relative to the toe.
pub type Point<S> = [S; 2];

/// Positions of a posture relative to the toe.
#[derive(Clone, Copy, Debug)]
pub struct Kinematics<S> {
    /// Toe, ankle, knee, hip, torso end: (x_0, y_0) … (x_4, y_4) of Section II-A.
    pub joints: [Point<S>; 5],
    /// CM of each link (x_CMi, y_CMi) of eq. (2).
    pub link_cm: [Point<S>; 4],
    /// Whole-body CM f_CM(θ_a), eq. (2).
    pub cm: Point<S>,
}

impl<S: Scalar> Model<S> {
    /// Joint and CM positions of a posture, relative to the toe.
    pub fn kinematics(&self, cfg: &Configuration<S>) -> Kinematics<S> {
        let mut joints = [[S::ZERO; 2]; 5];
        let mut link_cm = [[S::ZERO; 2]; 4];
        for (i, link) in self.params.links.iter().enumerate() {
            let [x, y] = joints[i];
            let (c, s) = (cfg.cos_q[i], cfg.sin_q[i]);
            link_cm[i] = [x + link.com * c, y + link.com * s];
            joints[i + 1] = [x + link.length * c, y + link.length * s];
        }
        Kinematics {
            joints,
            link_cm,
            cm: self.center_of_mass(cfg),
        }
    }

    /// f_CM(θ_a) = Σ B_j u_j / m, eq. (2).
    pub fn center_of_mass(&self, cfg: &Configuration<S>) -> Point<S> {
        let (mut x, mut y) = (S::ZERO, S::ZERO);
        for j in 0..4 {
            x += self.b_over_m[j] * cfg.cos_q[j];
            y += self.b_over_m[j] * cfg.sin_q[j];
        }
        [x, y]
    }

    /// ∂f_CM/∂θ_a, eq. (3), as two rows (x, y) over θ1..θ4.
    pub fn cm_jacobian(&self, cfg: &Configuration<S>) -> [Vec4<S>; 2] {
        let mut jx = [S::ZERO; 4];
        let mut sx = S::ZERO;
        for j in (0..4).rev() {
            sx -= self.b_over_m[j] * cfg.sin_q[j];
            jx[j] = sx;
        }
        let mut jy = [S::ZERO; 4];
        let mut sy = S::ZERO;
        for j in (0..4).rev() {
            sy += self.b_over_m[j] * cfg.cos_q[j];
            jy[j] = sy;
        }
        [jx, jy]
    }

    /// The CM velocity of a shape at θ1 = 0 ([`Configuration::of_shape`]) moving at θ̇_b:
    /// [`Self::cm_velocity`] with θ̇1 = 0, as Σ_j b_j q̇_j (−sin q_j, cos q_j) over the links
    /// the shape moves (17 operations where the Jacobian's form takes 32).
    pub fn shape_cm_velocity(&self, cfg: &Configuration<S>, omega_b: &[S; 3]) -> Point<S> {
        let (mut v, mut q_dot) = ([S::ZERO; 2], S::ZERO);
        for j in 1..4 {
            q_dot += omega_b[j - 1];
            let w = self.b_over_m[j] * q_dot;
            v[0] -= w * cfg.sin_q[j];
            v[1] += w * cfg.cos_q[j];
        }
        v
    }

    /// The vertical CM velocity of a shape turned by θ1 about the toe, from the shape's CM
    /// `r0` and its velocity `v0` at θ1 = 0 ([`Self::center_of_mass`] and
    /// [`Self::cm_velocity`] of [`Configuration::of_shape`], θ̇1 = 0): y = sin θ1 x0 +
    /// cos θ1 y0, so ẏ = θ̇1 (cos θ1 x0 − sin θ1 y0) + sin θ1 ẋ0 + cos θ1 ẏ0. One sin/cos
    /// where the whole configuration takes four (≈ 1.2 k cycles each on the ATmega128).
    pub fn turned_cm_velocity_y(r0: Point<S>, v0: Point<S>, theta1: S, theta1_dot: S) -> S {
        let (s1, c1) = theta1.sin_cos();
        theta1_dot * (c1 * r0[0] - s1 * r0[1]) + s1 * v0[0] + c1 * v0[1]
    }

    /// The CM position and velocity of a shape turned by θ1 about the toe, from the shape's
    /// CM `r0` and its velocity `v0` at θ1 = 0 (as for [`Self::turned_cm_velocity_y`]):
    /// r = R(θ1) r0, v = R(θ1) v0 + θ̇1 (−r_y, r_x). [`Self::center_of_mass`] and
    /// [`Self::cm_velocity`] of the whole configuration, for one sin/cos instead of four
    /// and the Jacobian.
    pub fn turned_cm(r0: Point<S>, v0: Point<S>, theta1: S, theta1_dot: S) -> (Point<S>, Point<S>) {
        let (s1, c1) = theta1.sin_cos();
        let r = [c1 * r0[0] - s1 * r0[1], s1 * r0[0] + c1 * r0[1]];
        let v = [
            c1 * v0[0] - s1 * v0[1] - theta1_dot * r[1],
            s1 * v0[0] + c1 * v0[1] + theta1_dot * r[0],
        ];
        (r, v)
    }

    /// CM velocity relative to the toe, eq. (3).
    pub fn cm_velocity(&self, cfg: &Configuration<S>, theta_dot: &Vec4<S>) -> Point<S> {
        let [jx, jy] = self.cm_jacobian(cfg);
        let mut v = [S::ZERO; 2];
        for k in 0..4 {
            v[0] += jx[k] * theta_dot[k];
            v[1] += jy[k] * theta_dot[k];
        }
        v
    }

    /// The CM acceleration as an affine function of θ̈: (J̇ θ̇, J), so that
    /// a_CM = J̇ θ̇ + J θ̈ (what `cm_acceleration` gives, up to rounding). The contact limit
    /// evaluates the toe reaction at several θ̈ of one state for the price of one.
    pub fn cm_acceleration_affine(
        &self,
        cfg: &Configuration<S>,
        theta_dot: &Vec4<S>,
    ) -> (Point<S>, [Vec4<S>; 2]) {
        let q_dot = Configuration::absolute_rates(theta_dot);
        let mut v = [S::ZERO; 2];
        let mut jac = [[S::ZERO; 4]; 2];
        let (mut sx, mut sy) = (S::ZERO, S::ZERO);
        // q̈_j = Σ_{i≤j} θ̈_i, so the coefficient of θ̈_i is a suffix sum over j ≥ i.
        for j in (0..4).rev() {
            let (s, c) = (cfg.sin_q[j], cfg.cos_q[j]);
            let k = self.b_over_m[j];
            let w2 = q_dot[j] * q_dot[j];
            v[0] -= k * c * w2;
            v[1] -= k * s * w2;
            sx -= k * s;
            sy += k * c;
            jac[0][j] = sx;
            jac[1][j] = sy;
        }
        (v, jac)
    }

    /// CM acceleration relative to the toe, J θ̈ + J̇ θ̇.
    pub fn cm_acceleration(
        &self,
        cfg: &Configuration<S>,
        theta_dot: &Vec4<S>,
        theta_ddot: &Vec4<S>,
    ) -> Point<S> {
        let q_dot = Configuration::absolute_rates(theta_dot);
        let q_ddot = Configuration::absolute_rates(theta_ddot);
        let mut a = [S::ZERO; 2];
        for j in 0..4 {
            let (s, c) = (cfg.sin_q[j], cfg.cos_q[j]);
            let w2 = q_dot[j] * q_dot[j];
            let k = self.b_over_m[j];
            a[0] += k * (-(s * q_ddot[j]) - c * w2);
            a[1] += k * (c * q_ddot[j] - s * w2);
        }
        a
    }
}
