//! Stance dynamics about the toe, eqs. (5)–(9), flight dynamics about the CM, eqs. (10)–(14),
//! angular momentum (16) and the ankle contact torque (7)/(32).

use super::{suffix_sums, Configuration, DampingForm, Mat4, Model, Scalar, Vec4};

/// M_s θ̈ + V_s + G_s = τ_s, eq. (5), in the relative coordinates θ.
#[derive(Clone, Copy, Debug)]
pub struct StanceDynamics<S> {
    /// M_s(θ_b), 4×4 inertia matrix about the toe.
    pub mass: Mat4<S>,
    /// V_s(θ, θ̇), Coriolis and centrifugal terms.
    pub coriolis: Vec4<S>,
    /// G_s(θ), gravity.
    pub gravity: Vec4<S>,
}

impl<S: Scalar> StanceDynamics<S> {
    /// V_s + G_s.
    pub fn bias(&self) -> Vec4<S> {
        core::array::from_fn(|i| self.coriolis[i] + self.gravity[i])
    }
}

/// The rotational part of eq. (10): M_f θ̈ + V_f = (0, τ2, τ3, τ4); the CM obeys (1).
#[derive(Clone, Copy, Debug)]
pub struct FlightDynamics<S> {
    /// M_f(θ_b) of eq. (12), inertia about the CM.
    pub mass: Mat4<S>,
    /// V_f(θ, θ̇) (rotational rows); gravity does not enter them.
    pub coriolis: Vec4<S>,
}

impl<S: Scalar> Model<S> {
    /// D_jk = A_jk cos(q_j − q_k): the inertia matrix in absolute angles.
    pub(super) fn inertia_absolute(a: &Mat4<S>, cfg: &Configuration<S>) -> Mat4<S> {
        let mut d = *a;
        for j in 0..4 {
            for k in (j + 1)..4 {
                let v = a[j][k] * cfg.cos_diff(j, k);
                d[j][k] = v;
                d[k][j] = v;
            }
        }
        d
    }

    /// cos(q_j − q_k) for the pairs j < k in row order: (0, 1), (0, 2), (0, 3), (1, 2), (1, 3),
    /// (2, 3).
    fn pair_cos(cfg: &Configuration<S>) -> [S; 6] {
        let mut cos = [S::ZERO; 6];
        cos[0] = cfg.cos_diff(0, 1);
        cos[1] = cfg.cos_diff(0, 2);
        cos[2] = cfg.cos_diff(0, 3);
        cos[3] = cfg.cos_diff(1, 2);
        cos[4] = cfg.cos_diff(1, 3);
        cos[5] = cfg.cos_diff(2, 3);
        cos
    }

    /// Writes `congruence_t(&inertia_absolute(a, cfg))` into `out`, bit for bit: D goes into
    /// `out` (each of its six off-diagonal products made once, for both triangles), then each
    /// row is summed from the right in place and the row below it added, from row 2 up: the
    /// definition's additions in its order. In place: a returned matrix or a D of its own
    /// was 64 bytes more of frame on start-up's deepest stack path on the ATmega128, and the
    /// pairs' index arithmetic of the loops it replaced cost as much as the floats.
    pub(super) fn congruence_of_inertia(a: &Mat4<S>, cfg: &Configuration<S>, out: &mut Mat4<S>) {
        let c = Self::pair_cos(cfg);
        for j in 0..4 {
            out[j][j] = a[j][j];
        }
        let mut put = |j: usize, k: usize, d: S| {
            out[j][k] = d;
            out[k][j] = d;
        };
        put(0, 1, a[0][1] * c[0]);
        put(0, 2, a[0][2] * c[1]);
        put(0, 3, a[0][3] * c[2]);
        put(1, 2, a[1][2] * c[3]);
        put(1, 3, a[1][3] * c[4]);
        put(2, 3, a[2][3] * c[5]);
        for row in out.iter_mut() {
            row[2] += row[3];
            row[1] += row[2];
            row[0] += row[1];
        }
        let [r0, r1, r2, r3] = out;
        add_row(r2, r3);
        add_row(r1, r2);
        add_row(r0, r1);
    }

    /// Σ_k A_jk sin(q_j − q_k) q̇_k²: velocity terms in absolute angles, mapped by Tᵀ.
    fn velocity_terms(a: &Mat4<S>, cfg: &Configuration<S>, theta_dot: &Vec4<S>) -> Vec4<S> {
        let q_dot = Configuration::absolute_rates(theta_dot);
        let sq: Vec4<S> = core::array::from_fn(|k| q_dot[k] * q_dot[k]);
        let s = |j: usize, k: usize| a[j][k] * cfg.sin_diff(j, k);
        let (s01, s02, s03) = (s(0, 1), s(0, 2), s(0, 3));
        let (s12, s13, s23) = (s(1, 2), s(1, 3), s(2, 3));
        // The pairs (j, k) in the order j < k, row by row, each adding to h_j and taking from
        // h_k; written out with constant indices (the loops' index arithmetic is dear on the
        // ATmega128: docs/firmware.md §10, round 12).
        let mut h = [S::ZERO; 4];
        h[0] += s01 * sq[1];
        h[1] -= s01 * sq[0];
        h[0] += s02 * sq[2];
        h[2] -= s02 * sq[0];
        h[0] += s03 * sq[3];
        h[3] -= s03 * sq[0];
        h[1] += s12 * sq[2];
        h[2] -= s12 * sq[1];
        h[1] += s13 * sq[3];
        h[3] -= s13 * sq[1];
        h[2] += s23 * sq[3];
        h[3] -= s23 * sq[2];
        suffix_sums(&h)
    }

    /// M_s(θ_b), eq. (5). Depends on θ2..θ4 only.
    pub fn stance_mass_matrix(&self, cfg: &Configuration<S>) -> Mat4<S> {
        let mut m = [[S::ZERO; 4]; 4];
        self.stance_mass_matrix_into(cfg, &mut m);
        m
    }

    /// [`Self::stance_mass_matrix`] written into `out` (a returned matrix is a 64-byte copy on
    /// the ATmega128).
    pub fn stance_mass_matrix_into(&self, cfg: &Configuration<S>, out: &mut Mat4<S>) {
        self.mass_matrix_into(&self.a_stance, cfg, out);
    }

    /// Tᵀ D T of `a` at `cfg` with the rotors on its shape rows, M_s or M_f, into `out` (every
    /// entry written).
    fn mass_matrix_into(&self, a: &Mat4<S>, cfg: &Configuration<S>, out: &mut Mat4<S>) {
        Self::congruence_of_inertia(a, cfg, out);
        self.add_rotors(out);
    }

    /// Adds the reflected rotor inertia (`Params::rotor_inertia`, zero in the paper's model) to
    /// the shape rows of a mass matrix.
    fn add_rotors(&self, m: &mut Mat4<S>) {
        for j in 0..3 {
            m[j + 1][j + 1] += self.params.rotor_inertia[j];
        }
    }

    /// G_s(θ) = Tᵀ (g B_j cos q_j), eq. (5).
    pub fn stance_gravity(&self, cfg: &Configuration<S>) -> Vec4<S> {
        let g = self.params.gravity;
        suffix_sums(&core::array::from_fn(|j| g * self.b[j] * cfg.cos_q[j]))
    }

    /// M_s, V_s, G_s of eq. (5) at (θ, θ̇).
    pub fn stance_dynamics(
        &self,
        cfg: &Configuration<S>,
        theta_dot: &Vec4<S>,
    ) -> StanceDynamics<S> {
        StanceDynamics {
            mass: self.stance_mass_matrix(cfg),
            coriolis: Self::velocity_terms(&self.a_stance, cfg, theta_dot),
            gravity: self.stance_gravity(cfg),
        }
    }

    /// V_s + G_s at (θ, θ̇) alone, equal to `stance_dynamics(..).bias()` (M_s does not
    /// depend on the rates: a second pass at new rates keeps it).
    pub fn stance_bias(&self, cfg: &Configuration<S>, theta_dot: &Vec4<S>) -> Vec4<S> {
        let v = Self::velocity_terms(&self.a_stance, cfg, theta_dot);
        let g = self.stance_gravity(cfg);
        core::array::from_fn(|i| v[i] + g[i])
    }

    /// V_f at (θ, θ̇) alone, equal to `flight_dynamics(..).coriolis`.
    pub fn flight_bias(&self, cfg: &Configuration<S>, theta_dot: &Vec4<S>) -> Vec4<S> {
        Self::velocity_terms(&self.a_flight, cfg, theta_dot)
    }

    /// Row 1 of M_s and of M_f (eqs. (5), (12)): what the observer's internal dynamics need,
    /// without the other rows. They equal `stance_mass_matrix(cfg)[0]` and
    /// `flight_mass_matrix(cfg)[0]` up to the order of the additions (the rotors only add to
    /// the shape rows).
    pub fn first_mass_rows(&self, cfg: &Configuration<S>) -> (Vec4<S>, Vec4<S>) {
        let cos = Self::pair_cos(cfg);
        (
            Self::first_row(&self.a_stance, &cos),
            Self::first_row(&self.a_flight, &cos),
        )
    }

    /// Row 1 of M_s alone, `first_mass_rows(cfg).0` bit for bit.
    pub fn stance_first_row(&self, cfg: &Configuration<S>) -> Vec4<S> {
        Self::first_row(&self.a_stance, &Self::pair_cos(cfg))
    }

    /// Row 1 of M_f alone, `first_mass_rows(cfg).1` bit for bit (the heel contact and the
    /// observer's flight need only it).
    pub fn flight_first_row(&self, cfg: &Configuration<S>) -> Vec4<S> {
        Self::first_row(&self.a_flight, &Self::pair_cos(cfg))
    }

    /// Row 1 of Tᵀ D T for D_jk = A_jk cos(q_j − q_k): T's first column is all ones, so it is
    /// the suffix sums of D's column sums, Σ_{l ≥ k} Σ_j D_jl. Each off-diagonal product is
    /// made once and added to both of its columns: 15 additions, where the full congruence's
    /// order (row suffix sums, then the rows summed) takes 28 (~90 cycles each on the
    /// ATmega128; the observer makes two rows per shape evaluation).
    fn first_row(a: &Mat4<S>, cos: &[S; 6]) -> Vec4<S> {
        let [c01, c02, c03, c12, c13, c23] = *cos;
        let (d01, d02, d03) = (a[0][1] * c01, a[0][2] * c02, a[0][3] * c03);
        let (d12, d13, d23) = (a[1][2] * c12, a[1][3] * c13, a[2][3] * c23);
        // Each product into both of its columns, pair by pair in the order j < k (the same
        // additions as the loop over the pairs, with constant indices).
        let col0 = ((a[0][0] + d01) + d02) + d03;
        let col1 = (a[1][1] + d01) + d12 + d13;
        let col2 = (a[2][2] + d02) + d12 + d23;
        let col3 = (a[3][3] + d03) + d13 + d23;
        suffix_sums(&[col0, col1, col2, col3])
    }

    /// M_f(θ_b), eq. (12).
    pub fn flight_mass_matrix(&self, cfg: &Configuration<S>) -> Mat4<S> {
        let mut m = [[S::ZERO; 4]; 4];
        self.flight_mass_matrix_into(cfg, &mut m);
        m
    }

    /// [`Self::flight_mass_matrix`] written into `out`.
    pub fn flight_mass_matrix_into(&self, cfg: &Configuration<S>, out: &mut Mat4<S>) {
        self.mass_matrix_into(&self.a_flight, cfg, out);
    }

    /// M_f and V_f of eq. (10) at (θ, θ̇).
    pub fn flight_dynamics(
        &self,
        cfg: &Configuration<S>,
        theta_dot: &Vec4<S>,
    ) -> FlightDynamics<S> {
        FlightDynamics {
            mass: self.flight_mass_matrix(cfg),
            coriolis: Self::velocity_terms(&self.a_flight, cfg, theta_dot),
        }
    }

    /// σ = M_s,1 θ̇, eq. (16): angular momentum about the toe, without forming M_s
    /// (row 1 of Tᵀ D T is the column sums of D, applied to q̇ = T θ̇).
    pub fn angular_momentum(&self, cfg: &Configuration<S>, theta_dot: &Vec4<S>) -> S {
        let d = Self::inertia_absolute(&self.a_stance, cfg);
        let q_dot = Configuration::absolute_rates(theta_dot);
        let mut sigma = S::ZERO;
        for row in &d {
            for k in 0..4 {
                sigma += row[k] * q_dot[k];
            }
        }
        sigma
    }

    /// τ1, the torque about the toe from the ankle–ground spring–damper, eq. (7) or (32)
    /// according to [`DampingForm`]. Zero while the heel is up (θ1 > 0); the ground only
    /// pushes, so a damper pull larger than the spring push gives 0, not a negative torque.
    pub fn ankle_contact_torque(&self, theta1: S, theta1_dot: S, sigma: S) -> S {
        let form = self.params.contact.form;
        self.ankle_contact_torque_in(form, theta1, theta1_dot, sigma)
    }

    /// [`Self::ankle_contact_torque`] with the damper's form given.
    pub fn ankle_contact_torque_in(
        &self,
        form: DampingForm,
        theta1: S,
        theta1_dot: S,
        sigma: S,
    ) -> S {
        if theta1 > S::ZERO {
            return S::ZERO;
        }
        let c = &self.params.contact;
        let damping = match form {
            DampingForm::Momentum => c.k5 * sigma,
            DampingForm::AnkleVelocity => c.k5 / c.k1_ref * theta1_dot,
        };
        let tau = -(c.k4 * theta1) - damping;
        if tau > S::ZERO {
            tau
        } else {
            S::ZERO
        }
    }

    /// Vertical force of the ankle–ground spring–damper on the ankle point, N, when the heel
    /// is on the ground while the toe is up: a penetration `depth` (m, > 0 into the ground)
    /// changing at `depth_rate` (m/s), with k = K4/d1². The damper follows [`DampingForm`]
    /// so that the force is continuous when the toe leaves the ground: with
    /// `Momentum`, −K5·σ_P / (d1 cos θ1) with σ_P the angular momentum about the toe point
    /// (equal to σ of (16) the instant the toe lifts); with `AnkleVelocity`, D·depth_rate with
    /// D = K5/(K1·d1²), the point form of (7).
    pub fn ankle_ground_force(&self, depth: S, depth_rate: S, sigma_toe: S, theta1: S) -> S {
        let form = self.params.contact.form;
        self.ankle_ground_force_in(form, depth, depth_rate, sigma_toe, theta1)
    }

    /// [`Self::ankle_ground_force`] with the damper's form given.
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN depth must give no force
    pub fn ankle_ground_force_in(
        &self,
        form: DampingForm,
        depth: S,
        depth_rate: S,
        sigma_toe: S,
        theta1: S,
    ) -> S {
        if !(depth > S::ZERO) {
            return S::ZERO;
        }
        let c = &self.params.contact;
        let d1 = self.params.links[0].length;
        let d1_sq = d1 * d1;
        let damping = match form {
            DampingForm::Momentum => -(c.k5 * sigma_toe) / (d1 * theta1.sin_cos().1),
            DampingForm::AnkleVelocity => c.k5 / (c.k1_ref * d1_sq) * depth_rate,
        };
        let f = c.k4 / d1_sq * depth + damping;
        if f > S::ZERO {
            f
        } else {
            S::ZERO
        }
    }
}

/// `row += below`, elementwise (`row[k] + below[k]`, the congruence's order).
#[inline(always)]
fn add_row<S: Scalar>(row: &mut Vec4<S>, below: &Vec4<S>) {
    for (r, b) in row.iter_mut().zip(below) {
        *r += *b;
    }
}
