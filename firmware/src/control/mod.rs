//! The output-zeroing control law, eq. (20), computed the cheap exact way.
//!
//! With h = θ_b − θ_b^d, eq. (20) imposes ḧ = v, i.e. θ̈_b = a_b := θ̈_b^d + v. The passive
//! row of the dynamics then gives θ̈1 and the active rows give the torques:
//!   stance:  θ̈1 = (τ1 − h1 − M_1b a_b) / M_11,   u = M_b1 θ̈1 + M_bb a_b + h_b
//!   flight:  the same with M_f, V_f and no τ1.
//! This equals [L_G L_F h]⁻¹(v − L_F² h + θ̈_b^d) (the Schur complement of M₁₁) without
//! inverting the 4×4 or 3×3 matrix.

mod contact;
mod discrete;

pub use contact::{limit_for_contact, toe_reaction, ContactLimits};
pub use discrete::{pole_matched_gains, sampled_poles, GainMapping};

use crate::gait::{Gains, Reference};
use crate::model::{linalg, Configuration, Mat4, Model, Scalar, Vec4};

/// Whether the toe is pinned (takeoff, touchdown) or the robot is in the air.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Support {
    /// Eqs. (5)–(9): about the toe; τ1 from the ankle contact.
    Stance,
    /// Eqs. (10)–(14): about the CM.
    Flight,
}

/// The output of eq. (20).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LawOutput<S> {
    /// u = (τ2, τ3, τ4), N·m.
    pub torques: [S; 3],
    /// θ̈1 the law expects from the passive row, rad/s².
    pub theta1_ddot: S,
}

/// The commanded shape acceleration a_b = θ̈_b^d − K_d ḣ − K_p h.
pub fn shape_acceleration<S: Scalar>(
    theta: &Vec4<S>,
    theta_dot: &Vec4<S>,
    r: &Reference<S>,
    g: &Gains<S>,
) -> [S; 3] {
    core::array::from_fn(|j| {
        let h = theta[j + 1] - r.theta[j];
        let h_dot = theta_dot[j + 1] - r.theta_dot[j];
        r.theta_ddot[j] - g.kd * h_dot - g.kp * h
    })
}

/// Eq. (20) at (θ, θ̇) with contact torque τ1 (ignored in flight).
pub fn output_zeroing<S: Scalar>(
    model: &Model<S>,
    support: Support,
    cfg: &Configuration<S>,
    theta_dot: &Vec4<S>,
    tau1: S,
    reference: &Reference<S>,
    gains: &Gains<S>,
) -> LawOutput<S> {
    let a_b = shape_acceleration(&cfg.theta, theta_dot, reference, gains);
    let (mass, bias, tau1) = match support {
        Support::Stance => {
            let d = model.stance_dynamics(cfg, theta_dot);
            (d.mass, d.bias(), tau1)
        }
        Support::Flight => {
            let d = model.flight_dynamics(cfg, theta_dot);
            (d.mass, d.coriolis, S::ZERO)
        }
    };
    solve_passive_row(&mass, &bias, tau1, &a_b)
}

/// A forward-dynamics prediction: the shape acceleration θ̈_b and the contact torque τ1 the
/// ground supplies for it (`None`: M not positive definite, a non-finite state).
pub type Prediction<S> = Option<([S; 3], S)>;

/// The dynamics of the law's phase at one state: M and the bias (V + G in stance, V_f in
/// flight), computed once per period and used by the law and by the acceleration prediction.
#[derive(Clone, Copy, Debug)]
pub struct PhaseDynamics<S> {
    pub support: Support,
    pub mass: Mat4<S>,
    pub bias: Vec4<S>,
}

impl<S: Scalar> PhaseDynamics<S> {
    pub fn new(
        model: &Model<S>,
        support: Support,
        cfg: &Configuration<S>,
        theta_dot: &Vec4<S>,
    ) -> Self {
        PhaseDynamics {
            support,
            mass: Self::mass_of(model, support, cfg),
            bias: Self::bias_of(model, support, cfg, theta_dot),
        }
    }

    /// M of the phase (it depends on the shape alone: `cfg` may be the shape's, θ1 = 0).
    pub fn mass_of(model: &Model<S>, support: Support, cfg: &Configuration<S>) -> Mat4<S> {
        let mut m = [[S::ZERO; 4]; 4];
        Self::write_mass_of(model, support, cfg, &mut m);
        m
    }

    /// [`Self::mass_of`] written into `out` (a returned matrix is a 64-byte copy on the
    /// ATmega128).
    pub fn write_mass_of(
        model: &Model<S>,
        support: Support,
        cfg: &Configuration<S>,
        out: &mut Mat4<S>,
    ) {
        match support {
            Support::Stance => model.stance_mass_matrix_into(cfg, out),
            Support::Flight => model.flight_mass_matrix_into(cfg, out),
        }
    }

    /// The bias at `cfg` and `theta_dot`, M kept (M made once for the shape, or taken from the
    /// observer's held heel, and the bias at the law's state: `Firmware::law_dynamics`).
    pub fn set_bias(&mut self, model: &Model<S>, cfg: &Configuration<S>, theta_dot: &Vec4<S>) {
        self.bias = Self::bias_of(model, self.support, cfg, theta_dot);
    }

    /// The bias of the phase: V + G in stance, V_f in flight.
    fn bias_of(
        model: &Model<S>,
        support: Support,
        cfg: &Configuration<S>,
        theta_dot: &Vec4<S>,
    ) -> Vec4<S> {
        match support {
            Support::Stance => model.stance_bias(cfg, theta_dot),
            Support::Flight => model.flight_bias(cfg, theta_dot),
        }
    }

    /// Eq. (20) with θ̈_b = a_b and the contact torque τ1 (ignored in flight).
    pub fn law(&self, tau1: S, a_b: &[S; 3]) -> LawOutput<S> {
        let tau1 = match self.support {
            Support::Stance => tau1,
            Support::Flight => S::ZERO,
        };
        solve_passive_row(&self.mass, &self.bias, tau1, a_b)
    }

    /// Eq. (20) in stance with the heel on the ground: the ground supplies the τ1 that keeps
    /// the foot flat (θ̈1 = 0), τ1 = b_1 + M_1b a_b, as long as it pushes (τ1 ≥ 0); if the
    /// commanded motion would need a pulling ground, the heel lifts and τ1 = 0. Returns the
    /// law's output and the τ1 used.
    pub fn law_heel_down(&self, a_b: &[S; 3]) -> (LawOutput<S>, S) {
        let mut tau1 = self.bias[0];
        for j in 0..3 {
            tau1 += self.mass[0][j + 1] * a_b[j];
        }
        if tau1 > S::ZERO {
            // The passive row with this τ1 gives θ̈1 = 0 (up to rounding): taken as exactly 0,
            // without its divide (~480 cycles on the ATmega128) and its products.
            let out = LawOutput {
                torques: active_torques(&self.mass, &self.bias, S::ZERO, a_b),
                theta1_ddot: S::ZERO,
            };
            return (out, tau1);
        }
        (self.law(S::ZERO, a_b), S::ZERO)
    }

    /// The shape acceleration θ̈_b that joint torques `u` give (forward dynamics), and the
    /// contact torque τ1 the ground supplies for it: with the heel held, M_bb θ̈_b = u − b_b
    /// and τ1 = b_1 + M_1b θ̈_b as long as that pushes (τ1 ≥ 0); otherwise (heel lifting, heel
    /// up, flight) the full M θ̈ = (τ1, u) − b with `tau1` (0 in flight). `None` if M is not
    /// positive definite (a non-finite state).
    pub fn shape_acceleration(&self, u: &[S; 3], heel_held: bool, tau1: S) -> Prediction<S> {
        let [acc] = self.shape_accelerations([u], heel_held, tau1);
        acc
    }

    /// [`Self::shape_acceleration`] for several torque vectors, each matrix factored once
    /// (the law predicts the motion for the command and for the servos' present torque).
    /// Out of line: its matrix copies and factors stay out of the law's frame, which is on
    /// the ATmega128's deepest stack path.
    #[inline(never)]
    pub fn shape_accelerations<const N: usize>(
        &self,
        torques: [&[S; 3]; N],
        heel_held: bool,
        tau1: S,
    ) -> [Prediction<S>; N] {
        let m = &self.mass;
        let b = &self.bias;
        let held = heel_held && self.support == Support::Stance;
        let reduced = if held {
            linalg::Ldl4::factor_held(m)
        } else {
            None
        };
        let mut full: Option<Option<linalg::Ldl4<S>>> = None;
        let tau1 = match self.support {
            Support::Stance => tau1,
            Support::Flight => S::ZERO,
        };
        core::array::from_fn(|i| {
            let u = torques[i];
            if held {
                let rhs = [S::ZERO, u[0] - b[1], u[1] - b[2], u[2] - b[3]];
                let acc = reduced.as_ref()?.solve(&rhs);
                let mut needed = b[0];
                for j in 0..3 {
                    needed += m[0][j + 1] * acc[j + 1];
                }
                if needed >= S::ZERO {
                    return Some(([acc[1], acc[2], acc[3]], needed));
                }
            }
            let rhs = [tau1 - b[0], u[0] - b[1], u[1] - b[2], u[2] - b[3]];
            // A held heel's factors extend to the whole M (one row's work).
            let acc = full
                .get_or_insert_with(|| match &reduced {
                    Some(r) => r.extend_held(m),
                    None => linalg::Ldl4::factor(m),
                })
                .as_ref()?
                .solve(&rhs);
            Some(([acc[1], acc[2], acc[3]], tau1))
        })
    }

    /// [`Self::shape_accelerations`] of `[u + lag (act − u), act]`, for the law's own
    /// unsaturated command `u` (whose shape acceleration is the law's `a_b`, with the held
    /// heel's τ1 = `tau1`, or 0 with the heel free or in flight): the forward dynamics are
    /// affine in the torques, so one solve of M Δθ̈ = (0, act − u) gives both, where
    /// `shape_accelerations` makes two. A held heel that would pull for one of them gets its
    /// full solve (the heel lifts). `None` when the law's heel was held but not pushing (its
    /// command then is not `a_b`'s on the held heel): solve each. Out of line, as
    /// `shape_accelerations`: its factors stay out of the law's frame, which is on the
    /// ATmega128's deepest stack path.
    #[inline(never)]
    pub fn blend_accelerations(
        &self,
        (a_b, u, tau1): (&[S; 3], &[S; 3], S),
        act: &[S; 3],
        lag: S,
        heel_held: bool,
    ) -> Option<[Prediction<S>; 2]> {
        let held = heel_held && self.support == Support::Stance;
        if held && !(tau1 > S::ZERO) {
            return None;
        }
        let m = &self.mass;
        let d = [S::ZERO, act[0] - u[0], act[1] - u[1], act[2] - u[2]];
        let factors = if held {
            linalg::Ldl4::factor_held(m)
        } else {
            linalg::Ldl4::factor(m)
        }?;
        let y = factors.solve(&d);
        let mut d_tau1 = S::ZERO;
        for j in 0..3 {
            d_tau1 += m[0][j + 1] * y[j + 1];
        }
        // A held heel that would pull for torques x lifts: θ̈ from the full M with τ1 = 0,
        // factored once for both. That is `shape_accelerations` with the heel free, but
        // called from here its frame puts the period's stack 250 B deeper on the ATmega128
        // (measured, round 10), as a closure's did: so it is made in this frame.
        let applied: [S; 3] = core::array::from_fn(|j| u[j] + (act[j] - u[j]) * lag);
        let near = |w: S| -> Prediction<S> {
            let needed = tau1 + w * d_tau1;
            (!held || needed >= S::ZERO).then(|| {
                let acc = core::array::from_fn(|j| a_b[j] + w * y[j + 1]);
                (acc, if held { needed } else { tau1 })
            })
        };
        let mut out = [near(lag), near(S::ONE)];
        if out[0].is_none() || out[1].is_none() {
            // (Only a held heel lifts: its factors extend to the whole M.)
            let full = factors.extend_held(m);
            let lifted = |x: &[S; 3]| -> Prediction<S> {
                let rhs = [
                    -self.bias[0],
                    x[0] - self.bias[1],
                    x[1] - self.bias[2],
                    x[2] - self.bias[3],
                ];
                let acc = full.as_ref()?.solve(&rhs);
                Some(([acc[1], acc[2], acc[3]], S::ZERO))
            };
            if out[0].is_none() {
                out[0] = lifted(&applied);
            }
            if out[1].is_none() {
                out[1] = lifted(act);
            }
        }
        Some(out)
    }
}

/// Given M θ̈ + bias = (τ1, u) and θ̈_b = a_b, returns u and θ̈1.
fn solve_passive_row<S: Scalar>(
    mass: &Mat4<S>,
    bias: &Vec4<S>,
    tau1: S,
    a_b: &[S; 3],
) -> LawOutput<S> {
    let mut rhs = tau1 - bias[0];
    for j in 0..3 {
        rhs -= mass[0][j + 1] * a_b[j];
    }
    let theta1_ddot = rhs / mass[0][0];
    LawOutput {
        torques: active_torques(mass, bias, theta1_ddot, a_b),
        theta1_ddot,
    }
}

/// The active rows: u = M_b1 θ̈1 + M_bb a_b + b_b (the M_b1 θ̈1 products skipped for θ̈1 = 0,
/// the sums otherwise in the same order).
fn active_torques<S: Scalar>(
    mass: &Mat4<S>,
    bias: &Vec4<S>,
    theta1_ddot: S,
    a_b: &[S; 3],
) -> [S; 3] {
    core::array::from_fn(|r| {
        let row = &mass[r + 1];
        let mut u = bias[r + 1];
        if theta1_ddot != S::ZERO {
            u = row[0] * theta1_ddot + u;
        }
        for j in 0..3 {
            u += row[j + 1] * a_b[j];
        }
        u
    })
}

#[cfg(test)]
mod tests;
