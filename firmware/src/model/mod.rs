//! The BRAIL 2.0 model of Section II: four links in the sagittal plane, a toe pivot, an
//! ankle spring–damper, flight about the CM and the inelastic impact. One implementation,
//! generic over the scalar: `f32` in the firmware, `f64` in the plant.
//!
//! Conventions (derived in docs/model.md): toe at the origin, x positive backward (the
//! paper's x is negative in the forward jumping direction), y up, angles counter-clockwise.
//! θ1 is the absolute foot angle (heel up > 0), θ2..θ4 the relative ankle, knee and hip
//! angles. Link i points at the absolute angle q_i = θ1 + … + θi.
//!
//! The dynamics are computed in the absolute angles q, where the kinetic energy is
//! `½ Σ A_jk cos(q_j − q_k) q̇_j q̇_k` with constant `A`, and mapped to θ by q = Tθ
//! (T lower-triangular ones): `M_s = Tᵀ D T`, `V_s + G_s = Tᵀ h_q`. Each entry costs a
//! multiply or two and the sums are suffix sums, which is what an 8-bit chip can afford.

// Index loops mirror the subscripts of the equations they implement.
#![allow(clippy::needless_range_loop)]

mod configuration;
mod dynamics;
mod impact;
mod kinematics;
mod landing;
pub mod linalg;
pub mod params;
mod scalar;
pub mod trig;

pub use configuration::Configuration;
pub use dynamics::{FlightDynamics, StanceDynamics};
pub use impact::ImpactResult;
pub use kinematics::Kinematics;
pub use landing::LandingConstants;
pub use params::{AnkleContact, DampingForm, Link, Params};
pub use scalar::Scalar;

/// 4-vector over the generalized coordinates θ = (θ1, θ2, θ3, θ4).
pub type Vec4<S> = [S; 4];
/// 4×4 matrix, row-major.
pub type Mat4<S> = [[S; 4]; 4];

/// The model: parameters plus the constant coefficients of the energy, computed once.
#[derive(Clone, Copy, Debug)]
pub struct Model<S> {
    pub params: Params<S>,
    /// Total mass m, kg.
    pub mass: S,
    /// A_jk = Σ_i m_i l_ij l_ik + δ_jk I_j (kinetic energy about the toe, absolute angles).
    a_stance: Mat4<S>,
    /// A_jk − B_j B_k / m (kinetic energy about the CM, eq. (12)).
    a_flight: Mat4<S>,
    /// B_j = Σ_i m_i l_ij: first mass moment carried by link j, so r_CM = Σ B_j u_j / m.
    b: Vec4<S>,
    /// B_j / m, divided once (a divide is ~480 cycles on the ATmega128).
    b_over_m: Vec4<S>,
}

impl<S: Scalar> Model<S> {
    pub fn new(params: &Params<S>) -> Self {
        let links = &params.links;
        // l_ij: lever of link j in the position of the CM of link i.
        let lever = |i: usize, j: usize| -> S {
            match j.cmp(&i) {
                core::cmp::Ordering::Less => links[j].length,
                core::cmp::Ordering::Equal => links[i].com,
                core::cmp::Ordering::Greater => S::ZERO,
            }
        };
        let mass = params.total_mass();
        let mut b = [S::ZERO; 4];
        let mut a_stance = [[S::ZERO; 4]; 4];
        for (j, bj) in b.iter_mut().enumerate() {
            for (i, link) in links.iter().enumerate() {
                *bj += link.mass * lever(i, j);
            }
        }
        for j in 0..4 {
            for k in 0..4 {
                let mut a = if j == k { links[j].inertia } else { S::ZERO };
                for (i, link) in links.iter().enumerate() {
                    a += link.mass * lever(i, j) * lever(i, k);
                }
                a_stance[j][k] = a;
            }
        }
        let mut a_flight = a_stance;
        for j in 0..4 {
            for k in 0..4 {
                a_flight[j][k] -= b[j] * b[k] / mass;
            }
        }
        Model {
            params: *params,
            mass,
            a_stance,
            a_flight,
            b,
            b_over_m: b.map(|bj| bj / mass),
        }
    }

    /// Shorthand for the configuration-dependent trigonometry at θ.
    pub fn configuration(&self, theta: &Vec4<S>) -> Configuration<S> {
        Configuration::new(theta)
    }

    /// The weight m g, N.
    pub fn weight(&self) -> S {
        self.mass * self.params.gravity
    }
}

/// Suffix sums `out_r = Σ_{j ≥ r} v_j`, i.e. `Tᵀ v`.
fn suffix_sums<S: Scalar>(v: &Vec4<S>) -> Vec4<S> {
    let mut out = *v;
    for r in (0..3).rev() {
        out[r] += out[r + 1];
    }
    out
}

/// `Tᵀ D T` for a symmetric D in absolute angles: `M_rc = Σ_{j≥r} Σ_{k≥c} D_jk` (the
/// reference for `Model::congruence_of_inertia`, which the mass matrices use).
#[cfg(test)]
fn congruence_t<S: Scalar>(d: &Mat4<S>) -> Mat4<S> {
    let mut rows = [[S::ZERO; 4]; 4];
    for (j, row) in d.iter().enumerate() {
        rows[j] = suffix_sums(row);
    }
    let mut out = [[S::ZERO; 4]; 4];
    for c in 0..4 {
        let col = suffix_sums(&[rows[0][c], rows[1][c], rows[2][c], rows[3][c]]);
        for r in 0..4 {
            out[r][c] = col[r];
        }
    }
    out
}

#[cfg(test)]
mod tests;
