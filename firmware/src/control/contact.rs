//! Keeping the commanded motion inside the contact assumption C2 (docs/firmware.md
//! §Control): in stance the toe must stay loaded (vertical GRF > 0) and not slip
//! (|F_x| ≤ μ F_y). Law (20) is written for a pinned toe and does not know that the ground
//! only pushes; sampled at 100 Hz it cannot react within a period to a toe that starts to
//! lift, and the light foot then spins about the heel. So before the torques are computed,
//! the commanded shape acceleration is scaled back toward zero, a_b ← α a_b, α ∈ [0, 1], just
//! enough for the predicted toe reaction to meet the limits (the reaction is affine in a_b).

use super::PhaseDynamics;
use crate::model::{Configuration, Model, Vec4};

/// Limits on the toe reaction in stance.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ContactLimits {
    /// The toe keeps at least this fraction of the weight, F_y ≥ f·m g.
    pub min_normal_fraction: f32,
    /// |F_x| ≤ μ F_y.
    pub friction: f32,
}

impl Default for ContactLimits {
    fn default() -> Self {
        ContactLimits {
            min_normal_fraction: 0.05,
            friction: 0.6,
        }
    }
}

/// The ground reaction on the toe (world frame, N) when the shape accelerates at `a_b` in
/// stance: F_toe = m a_CM + m g ŷ − F_heel ŷ, with θ̈1 = 0 and the heel force
/// τ1/(d1 cos θ1) of the held heel (τ1 = b_1 + M_1b a_b, at least 0), or with the heel up
/// θ̈1 from the passive row and no heel force.
pub fn toe_reaction(
    model: &Model<f32>,
    dynamics: &PhaseDynamics<f32>,
    cfg: &Configuration<f32>,
    theta_dot: &Vec4<f32>,
    a_b: &[f32; 3],
    heel_held: bool,
) -> [f32; 2] {
    ToeReaction::new(model, dynamics, cfg, theta_dot, heel_held, a_b).at(a_b)
}

/// F = f + G a_b.
#[derive(Clone, Copy, Debug)]
struct Affine {
    f: [f32; 2],
    g: [[f32; 3]; 2],
}

impl Affine {
    fn at(&self, a_b: &[f32; 3]) -> [f32; 2] {
        core::array::from_fn(|r| {
            let mut v = self.f[r];
            for j in 0..3 {
                v += self.g[r][j] * a_b[j];
            }
            v
        })
    }
}

/// The terms of one state that the toe reaction at any a_b is made from: the CM's
/// acceleration a_CM = J̇ θ̇ + J θ̈ (`cm_acceleration_affine`), the held heel's
/// τ1 = b_1 + M_1b a_b, M_11 and d1 cos θ1 (the heel force's lever).
#[derive(Clone, Copy, Debug)]
pub(super) struct ReactionTerms {
    v: [f32; 2],
    jac: [Vec4<f32>; 2],
    tau1: (f32, [f32; 3]),
    m11: f32,
    lever: f32,
    mass: f32,
    gravity: f32,
}

impl ReactionTerms {
    pub(super) fn new(
        model: &Model<f32>,
        dynamics: &PhaseDynamics<f32>,
        cfg: &Configuration<f32>,
        theta_dot: &Vec4<f32>,
    ) -> Self {
        let (v, jac) = model.cm_acceleration_affine(cfg, theta_dot);
        let row = &dynamics.mass[0];
        ReactionTerms {
            v,
            jac,
            tau1: (dynamics.bias[0], [row[1], row[2], row[3]]),
            m11: row[0],
            lever: model.params.links[0].length * cfg.cos_q[0],
            mass: model.mass,
            gravity: model.params.gravity,
        }
    }

    /// The heel force per unit τ1, 1/(d1 cos θ1) (0 past vertical).
    fn per_tau1(&self) -> f32 {
        if self.lever > 0.0 {
            1.0 / self.lever
        } else {
            0.0
        }
    }

    /// The toe reaction at one a_b, from its definition: θ̈1 = 0 and the heel force
    /// τ1/(d1 cos θ1) while the held heel pushes, else θ̈1 = −τ1/M_11 and no heel force;
    /// F = m (a_CM + g ŷ) − F_heel ŷ. [`ToeReaction::at`]'s value up to rounding, without
    /// the affine forms (the contact limit's usual case needs this one point only).
    pub(super) fn at(&self, heel_held: bool, a_b: &[f32; 3]) -> [f32; 2] {
        let tau1 = held_torque(&self.tau1, a_b);
        let (theta1_ddot, heel) = if heel_held && tau1 > 0.0 {
            let heel = if self.lever > 0.0 {
                tau1 / self.lever
            } else {
                0.0
            };
            (0.0, heel)
        } else {
            (-tau1 / self.m11, 0.0)
        };
        let a: [f32; 2] = core::array::from_fn(|r| {
            let jac = &self.jac[r];
            let mut a = self.v[r] + jac[0] * theta1_ddot;
            for j in 0..3 {
                a += jac[j + 1] * a_b[j];
            }
            a
        });
        let m = self.mass;
        [m * a[0], m * (a[1] + self.gravity) - heel]
    }
}

/// [`toe_reaction`] of one state as a function of a_b on the segment from 0 to a given
/// a_b^max: θ̈1, a_CM and the heel force are affine in a_b on each side of the held heel's
/// switch (τ1 = 0), so the state's terms are computed once and each a_b costs a few
/// multiply-adds (the contact limit evaluates three, all on that segment).
#[derive(Clone, Copy, Debug)]
pub struct ToeReaction {
    heel_held: bool,
    /// τ1 = b_1 + M_1b a_b that keeps the held heel down (it pushes while > 0).
    tau1: (f32, [f32; 3]),
    /// The heel pushing: θ̈1 = 0, the heel force τ1/(d1 cos θ1).
    pushing: Affine,
    /// The heel free (up, or it would pull): θ̈1 = −(b_1 + M_1b a_b)/M_11, no heel force.
    /// Not made when the held heel pushes at both ends of the segment: τ1 is affine, so it
    /// pushes all along it (standing, the usual case).
    free: Option<Affine>,
}

impl ToeReaction {
    pub fn new(
        model: &Model<f32>,
        dynamics: &PhaseDynamics<f32>,
        cfg: &Configuration<f32>,
        theta_dot: &Vec4<f32>,
        heel_held: bool,
        segment_end: &[f32; 3],
    ) -> Self {
        let terms = ReactionTerms::new(model, dynamics, cfg, theta_dot);
        Self::of_terms(&terms, heel_held, segment_end)
    }

    fn of_terms(terms: &ReactionTerms, heel_held: bool, segment_end: &[f32; 3]) -> Self {
        let (v, jac, m) = (&terms.v, &terms.jac, terms.mass);
        let (b1, m_1b) = terms.tau1;
        let per_tau1 = terms.per_tau1();
        let lift = [m * v[0], m * (v[1] + terms.gravity)];
        let pushing = Affine {
            f: [lift[0], lift[1] - b1 * per_tau1],
            g: [
                core::array::from_fn(|j| m * jac[0][j + 1]),
                core::array::from_fn(|j| m * jac[1][j + 1] - m_1b[j] * per_tau1),
            ],
        };
        let tau1 = terms.tau1;
        let pushes = |a_b: &[f32; 3]| heel_held && held_torque(&tau1, a_b) > 0.0;
        let free = (!pushes(&[0.0; 3]) || !pushes(segment_end)).then(|| {
            let inv_m11 = 1.0 / terms.m11;
            Affine {
                f: core::array::from_fn(|r| lift[r] - m * jac[r][0] * b1 * inv_m11),
                g: core::array::from_fn(|r| {
                    core::array::from_fn(|j| m * (jac[r][j + 1] - jac[r][0] * m_1b[j] * inv_m11))
                }),
            }
        });
        ToeReaction {
            heel_held,
            tau1,
            pushing,
            free,
        }
    }

    /// The toe reaction at `a_b` (on the segment given to [`Self::new`]).
    pub fn at(&self, a_b: &[f32; 3]) -> [f32; 2] {
        match &self.free {
            Some(free) if !(self.heel_held && held_torque(&self.tau1, a_b) > 0.0) => free.at(a_b),
            _ => self.pushing.at(a_b),
        }
    }
}

/// τ1 = b_1 + M_1b a_b of the held heel.
fn held_torque((b1, m_1b): &(f32, [f32; 3]), a_b: &[f32; 3]) -> f32 {
    let mut tau1 = *b1;
    for j in 0..3 {
        tau1 += m_1b[j] * a_b[j];
    }
    tau1
}

/// The largest α ∈ [0, 1] with c0 + α (c1 − c0) ≥ 0 (0 if even c0 fails).
fn largest_alpha(c0: f32, c1: f32) -> f32 {
    if c1 >= 0.0 {
        1.0
    } else if c0 <= 0.0 {
        0.0
    } else {
        c0 / (c0 - c1)
    }
}

/// Scales `a_b` so that the predicted toe reaction meets `limits`. Returns the scaled
/// acceleration and α (1 = unchanged).
#[inline(never)] // out of the law's frame and code (once a period)
pub fn limit_for_contact(
    model: &Model<f32>,
    dynamics: &PhaseDynamics<f32>,
    cfg: &Configuration<f32>,
    theta_dot: &Vec4<f32>,
    a_b: &[f32; 3],
    heel_held: bool,
    limits: &ContactLimits,
) -> ([f32; 3], f32) {
    let terms = ReactionTerms::new(model, dynamics, cfg, theta_dot);
    let weight = model.mass * model.params.gravity;
    let f_min = limits.min_normal_fraction * weight;
    let mu = limits.friction;
    // The heel force is clipped at 0, which makes F a little non-affine; one refinement
    // pass at the found α covers it.
    let constraints =
        |f: [f32; 2]| -> [f32; 3] { [f[1] - f_min, mu * f[1] - f[0], mu * f[1] + f[0]] };
    // α = 1 whenever the command itself meets the limits (`largest_alpha`): told from the
    // reaction at a_b alone, the affine forms are made only for a command to scale back
    // (standing and most of the takeoff need none: ~6 k cycles a period on the ATmega128).
    if constraints(terms.at(heel_held, a_b))
        .iter()
        .all(|c| *c >= 0.0)
    {
        return (*a_b, 1.0);
    }
    let reaction = ToeReaction::of_terms(&terms, heel_held, a_b);
    let c0 = constraints(reaction.at(&[0.0; 3]));
    let c1 = constraints(reaction.at(a_b));
    let mut alpha = 1.0f32;
    for k in 0..3 {
        let a = largest_alpha(c0[k], c1[k]);
        if a < alpha {
            alpha = a;
        }
    }
    if !alpha.is_finite() {
        return (*a_b, 1.0);
    }
    if alpha < 1.0 {
        let scaled = a_b.map(|v| alpha * v);
        let fs = constraints(reaction.at(&scaled));
        if fs.iter().any(|c| *c < 0.0) {
            // Shrink once more by the same rule from the scaled point.
            let mut beta = 1.0f32;
            for k in 0..3 {
                let b = largest_alpha(c0[k], fs[k]);
                if b < beta {
                    beta = b;
                }
            }
            alpha *= beta;
        }
    }
    (a_b.map(|v| alpha * v), alpha)
}
