//! Keeping the commanded motion inside the contact assumption C2 (docs/firmware.md
//! §Control): in stance the toe must stay loaded (vertical GRF > 0) and not slip
//! (|F_x| ≤ μ F_y). Law (20) is written for a pinned toe and does not know that the ground
//! only pushes; sampled at 100 Hz it cannot react within a period to a toe that starts to
//! lift, and the light foot then spins about the heel. So before the torques are computed,
//! the commanded shape acceleration is scaled back toward zero, a_b ← α a_b, α ∈ [0, 1], just
//! enough for the predicted toe reaction to meet the limits (along α a_b the reaction is
//! affine in α on each side of where a held heel stops pushing).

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
    ReactionTerms::new(model, dynamics, cfg, theta_dot).at(heel_held, a_b)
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

    /// The toe reaction at one a_b (the end of its segment).
    pub(super) fn at(&self, heel_held: bool, a_b: &[f32; 3]) -> [f32; 2] {
        self.along(a_b).end(heel_held)
    }

    /// The segment α a_b, α ∈ [0, 1], from this state: its products with a_b made once.
    fn along(&self, a_b: &[f32; 3]) -> Segment<'_> {
        let (_, m_1b) = &self.tau1;
        let (jx, jy) = (&self.jac[0], &self.jac[1]);
        let mut t = m_1b[0] * a_b[0];
        let mut ja = [jx[1] * a_b[0], jy[1] * a_b[0]];
        for j in 1..3 {
            t += m_1b[j] * a_b[j];
            ja[0] += jx[j + 1] * a_b[j];
            ja[1] += jy[j + 1] * a_b[j];
        }
        Segment { terms: self, t, ja }
    }
}

/// The toe reaction along α a_b: τ1 = b_1 + α M_1b a_b and a_CM = J̇ θ̇ + J_1 θ̈1 + α J_b a_b
/// are affine in α, so F is affine on each side of the α where the held heel stops pushing.
struct Segment<'a> {
    terms: &'a ReactionTerms,
    /// M_1b a_b.
    t: f32,
    /// J_b a_b.
    ja: [f32; 2],
}

impl Segment<'_> {
    /// τ1 of the held heel at α.
    fn tau1(&self, alpha: f32) -> f32 {
        self.terms.tau1.0 + alpha * self.t
    }

    /// F at α a_b.
    fn at(&self, heel_held: bool, alpha: f32) -> [f32; 2] {
        let ja = [alpha * self.ja[0], alpha * self.ja[1]];
        self.reaction(heel_held, self.tau1(alpha), &ja)
    }

    /// F at a_b, α = 1 without its products (the contact limit's usual case).
    fn end(&self, heel_held: bool) -> [f32; 2] {
        self.reaction(heel_held, self.terms.tau1.0 + self.t, &self.ja)
    }

    /// F for the held heel's τ1 and J_b θ̈_b = `ja`: θ̈1 = 0 and the heel force τ1/(d1 cos θ1)
    /// while the held heel pushes, else θ̈1 = −τ1/M_11 and no heel force;
    /// F = m (a_CM + g ŷ) − F_heel ŷ.
    fn reaction(&self, heel_held: bool, tau1: f32, ja: &[f32; 2]) -> [f32; 2] {
        let r = self.terms;
        let (theta1_ddot, heel) = if heel_held && tau1 > 0.0 {
            (0.0, if r.lever > 0.0 { tau1 / r.lever } else { 0.0 })
        } else {
            (-tau1 / r.m11, 0.0)
        };
        let ax = r.v[0] + r.jac[0][0] * theta1_ddot + ja[0];
        let ay = r.v[1] + r.jac[1][0] * theta1_ddot + ja[1];
        [r.mass * ax, r.mass * (ay + r.gravity) - heel]
    }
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

/// The largest α ∈ [0, 1] at which all three constraints, affine in α from `c0` to `c1`,
/// still hold.
fn largest_common_alpha(c0: &[f32; 3], c1: &[f32; 3]) -> f32 {
    let mut alpha = 1.0f32;
    for k in 0..3 {
        let a = largest_alpha(c0[k], c1[k]);
        if a < alpha {
            alpha = a;
        }
    }
    alpha
}

/// Scales `a_b` so that the predicted toe reaction meets `limits`: the largest α ∈ [0, 1]
/// at which the reaction at α a_b does, exactly for the reaction's two affine pieces (the
/// held heel pushing, then lifting). Returns the scaled acceleration and α (1 = unchanged).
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
    let weight = model.weight();
    let f_min = limits.min_normal_fraction * weight;
    let mu = limits.friction;
    let constraints =
        |f: [f32; 2]| -> [f32; 3] { [f[1] - f_min, mu * f[1] - f[0], mu * f[1] + f[0]] };
    let segment = terms.along(a_b);
    let c1 = constraints(segment.end(heel_held));
    // α = 1 whenever the command itself meets the limits (standing and most of the takeoff:
    // the one point only).
    if c1.iter().all(|c| *c >= 0.0) {
        return (*a_b, 1.0);
    }
    let c0 = constraints(segment.at(heel_held, 0.0));
    // The held heel pushes at one end of the segment and not at the other: F bends where τ1
    // crosses 0, at α_s = b_1 / (b_1 − τ1(1)).
    let (tau0, tau_end) = (segment.tau1(0.0), segment.tau1(1.0));
    let alpha = if heel_held && (tau0 > 0.0) != (tau_end > 0.0) {
        let s = tau0 / (tau0 - tau_end);
        let cs = constraints(segment.at(heel_held, s));
        let before = largest_common_alpha(&c0, &cs);
        if before < 1.0 {
            before * s
        } else {
            s + largest_common_alpha(&cs, &c1) * (1.0 - s)
        }
    } else {
        largest_common_alpha(&c0, &c1)
    };
    if !alpha.is_finite() {
        return (*a_b, 1.0);
    }
    (a_b.map(|v| alpha * v), alpha)
}
