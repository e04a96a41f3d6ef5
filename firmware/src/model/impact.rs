//! The inelastic toe impact, eqs. (15) and (17), and its flat-foot form with the heel down.

use super::{linalg, Configuration, Model, Scalar, Vec4};

/// Velocities just after the toe strikes the ground.
#[derive(Clone, Copy, Debug)]
pub struct ImpactResult<S> {
    /// θ̇⁺ of eq. (15).
    pub theta_dot: Vec4<S>,
    /// σ⁺ of eq. (17).
    pub sigma: S,
}

impl<S: Scalar> Model<S> {
    /// Generalized momentum about the toe just before impact, `M_f θ̇⁻ + m Jᵀ v_CM⁻`: the
    /// right side of eq. (15). The toe impulse does no work on θ, so this is conserved.
    pub fn pre_impact_momentum(
        &self,
        cfg: &Configuration<S>,
        theta_dot: &Vec4<S>,
        cm_velocity: [S; 2],
    ) -> Vec4<S> {
        let mf = self.flight_mass_matrix(cfg);
        let [jx, jy] = self.cm_jacobian(cfg);
        core::array::from_fn(|r| {
            let mut p = self.mass * (jx[r] * cm_velocity[0] + jy[r] * cm_velocity[1]);
            for (c, w) in theta_dot.iter().enumerate() {
                p += mf[r][c] * *w;
            }
            p
        })
    }

    /// σ⁺ of eq. (17) without solving (15): row 1 of M_s θ̇⁺ is the conserved momentum.
    pub fn post_impact_sigma(
        &self,
        cfg: &Configuration<S>,
        theta_dot: &Vec4<S>,
        cm_velocity: [S; 2],
    ) -> S {
        self.pre_impact_momentum(cfg, theta_dot, cm_velocity)[0]
    }

    /// Eq. (15): θ̇⁺ = M_s⁻¹ (M_f θ̇⁻ + m Jᵀ v⁻), solved by LDLᵀ (M_s is SPD). `None` if
    /// the factorisation fails (a non-finite posture).
    pub fn impact(
        &self,
        cfg: &Configuration<S>,
        theta_dot: &Vec4<S>,
        cm_velocity: [S; 2],
    ) -> Option<ImpactResult<S>> {
        let p = self.pre_impact_momentum(cfg, theta_dot, cm_velocity);
        let theta_dot = linalg::solve_spd4(&self.stance_mass_matrix(cfg), &p)?;
        Some(ImpactResult {
            theta_dot,
            sigma: p[0],
        })
    }

    /// Eq. (15) for a toe strike with the heel already on the ground, when the toe impulse
    /// alone would leave θ̇1⁺ < 0 (the heel driven into the ground): the heel takes a vertical
    /// impulse too, whose generalized impulse (Λ, 0, 0, 0) acts on θ1 only (the ankle's
    /// position relative to the toe depends on θ1 alone), and θ̇1⁺ = 0. So rows 2–4 of
    /// M_s θ̇⁺ = p keep p_b, θ̇_b⁺ = M_bb⁻¹ p_b, and σ⁺ = M_1b θ̇_b⁺ = p_1 + Λ.
    /// `None` if the factorisation fails.
    pub fn flat_foot_impact(
        &self,
        cfg: &Configuration<S>,
        theta_dot: &Vec4<S>,
        cm_velocity: [S; 2],
    ) -> Option<ImpactResult<S>> {
        let p = self.pre_impact_momentum(cfg, theta_dot, cm_velocity);
        let ms = self.stance_mass_matrix(cfg);
        let theta_dot = linalg::Ldl4::factor_held(&ms)?.solve(&[S::ZERO, p[1], p[2], p[3]]);
        let mut sigma = S::ZERO;
        for c in 1..4 {
            sigma += ms[0][c] * theta_dot[c];
        }
        Some(ImpactResult { theta_dot, sigma })
    }
}
