//! Desired shape trajectories θ_b^d(t) for the three jump phases (Section IV): quartic
//! polynomials (22) in the time since their phase began (takeoff from t = 0, flight from
//! takeoff_end; host-sim's `IdealController::phase_start`), and the per-phase gains.

mod default_gait;
pub use default_gait::{GaitTable, PRODUCT_DEFAULT_F32};

use crate::model::Scalar;

/// Which part of the jump a reference belongs to (Fig. 5).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GaitPhase {
    Takeoff,
    Flight,
    Touchdown,
}

/// Gains of v in eq. (20): v = −K_d ḣ − K_p h.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains<S> {
    pub kp: S,
    pub kd: S,
}

impl<S: Scalar> Gains<S> {
    /// The touchdown gains of Section V-C: K_p = K_P/ε², K_d = K_D/ε.
    pub fn singular_perturbation(k_p: S, k_d: S, epsilon: S) -> Self {
        Gains {
            kp: k_p / (epsilon * epsilon),
            kd: k_d / epsilon,
        }
    }
}

/// θ_j^d(t) = Σ a_{j,n} tⁿ, eq. (22), for j = 2, 3, 4; t is the time since the phase began.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhaseGait<S> {
    /// `coeffs[j][n]` = a_{j+2,n}.
    pub coeffs: [[S; 5]; 3],
    pub gains: Gains<S>,
}

/// θ_b^d and its first two derivatives at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reference<S> {
    pub theta: [S; 3],
    pub theta_dot: [S; 3],
    pub theta_ddot: [S; 3],
}

impl<S: Scalar> PhaseGait<S> {
    /// A constant posture, eq. (26).
    pub fn hold(posture: [S; 3], gains: Gains<S>) -> Self {
        let coeffs = posture.map(|a0| [a0, S::ZERO, S::ZERO, S::ZERO, S::ZERO]);
        PhaseGait { coeffs, gains }
    }

    /// θ_b^d(t), θ̇_b^d(t), θ̈_b^d(t) by Horner's rule.
    pub fn reference(&self, t: S) -> Reference<S> {
        let (theta, theta_dot) = self.position_and_rate(t);
        let two = S::from_f64(2.0);
        Reference {
            theta,
            theta_dot,
            theta_ddot: core::array::from_fn(|j| {
                let a = &self.coeffs[j];
                (S::from_f64(12.0) * a[4] * t + S::from_f64(6.0) * a[3]) * t + two * a[2]
            }),
        }
    }

    /// θ_b^d(t) and θ̇_b^d(t) without θ̈_b^d, the same sums as [`Self::reference`]'s (the
    /// firmware's law takes θ̈_b^d from two rates a period apart).
    pub fn position_and_rate(&self, t: S) -> ([S; 3], [S; 3]) {
        (self.position(t), self.rate(t))
    }

    /// θ_b^d(t), θ̇_b^d(t) and, as θ̈, the mean acceleration over [t, t + T]:
    /// (θ̇(t + T) − θ̇(t))/T = 2a2 + 3a3 (2t + T) + 4a4 (3t(t + T) + T²), the difference of
    /// the rate polynomial in closed form. It shares the rate's 2a2, 3a3, 4a4 and its two
    /// time factors with the three joints: 7 fewer operations a joint than a second rate and
    /// the difference (~2 k cycles a period on the ATmega128), and no cancellation of two
    /// rates a period apart. θ and θ̇ are [`Self::position_and_rate`]'s, bit for bit.
    pub fn over_period(&self, t: S, period: S) -> Reference<S> {
        let (two, three) = (S::from_f64(2.0), S::from_f64(3.0));
        let s1 = two * t + period;
        let s2 = three * t * (t + period) + period * period;
        let mut r = Reference {
            theta: self.position(t),
            theta_dot: [S::ZERO; 3],
            theta_ddot: [S::ZERO; 3],
        };
        for j in 0..3 {
            let a = &self.coeffs[j];
            let k = rate_coeffs(a);
            r.theta_dot[j] = rate_at(a, &k, t);
            r.theta_ddot[j] = k[0] + k[1] * s1 + k[2] * s2;
        }
        r
    }

    /// θ_b^d(t) alone.
    fn position(&self, t: S) -> [S; 3] {
        core::array::from_fn(|j| position(&self.coeffs[j], t))
    }

    /// The reference at t = 0: the quartic's own low coefficients (a0, a1, 2 a2), what
    /// [`Self::reference`]`(0)` sums to without its products with 0 (the touchdown gait's
    /// posture, read every period).
    pub fn start(&self) -> Reference<S> {
        let two = S::from_f64(2.0);
        Reference {
            theta: core::array::from_fn(|j| self.coeffs[j][0]),
            theta_dot: core::array::from_fn(|j| self.coeffs[j][1]),
            theta_ddot: core::array::from_fn(|j| two * self.coeffs[j][2]),
        }
    }

    /// θ_b^d(0), the phase's first posture: [`Self::start`]'s θ without its products (the
    /// supervisor reads the touchdown's every period).
    pub fn start_posture(&self) -> [S; 3] {
        // Indexed, not `map`: that copies the whole 60-byte table first on the ATmega128.
        let c = &self.coeffs;
        [c[0][0], c[1][0], c[2][0]]
    }

    /// θ̇_b^d(t) alone.
    pub fn rate(&self, t: S) -> [S; 3] {
        core::array::from_fn(|j| {
            let a = &self.coeffs[j];
            rate_at(a, &rate_coeffs(a), t)
        })
    }
}

/// One joint's quartic (22) at t.
fn position<S: Scalar>(a: &[S; 5], t: S) -> S {
    (((a[4] * t + a[3]) * t + a[2]) * t + a[1]) * t + a[0]
}

/// The quartic's rate coefficients (2a2, 3a3, 4a4), which [`PhaseGait::over_period`] also
/// takes its mean acceleration from.
fn rate_coeffs<S: Scalar>(a: &[S; 5]) -> [S; 3] {
    let (two, three, four) = (S::from_f64(2.0), S::from_f64(3.0), S::from_f64(4.0));
    [two * a[2], three * a[3], four * a[4]]
}

/// One joint's rate at t from its coefficients and their [`rate_coeffs`] `k`.
fn rate_at<S: Scalar>(a: &[S; 5], k: &[S; 3], t: S) -> S {
    ((k[2] * t + k[1]) * t + k[0]) * t + a[1]
}

/// A whole jump: the takeoff, flight and touchdown gaits and the schedule between them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gait<S> {
    pub takeoff: PhaseGait<S>,
    pub flight: PhaseGait<S>,
    pub touchdown: PhaseGait<S>,
    /// Scheduled end of takeoff, s (Section VI-A: 0.15).
    pub takeoff_end: S,
    /// Scheduled start of touchdown, s (Section VI-B experiment: 0.33).
    pub touchdown_start: S,
    /// The standing posture held before the jump and after it, rad.
    pub initial_posture: [S; 3],
}

impl<S: Scalar> Gait<S> {
    /// The same gait in another scalar (the host's `f64` gait files → the firmware's `f32`).
    pub fn convert<T: Scalar>(&self) -> Gait<T> {
        let phase = |p: &PhaseGait<S>| PhaseGait {
            coeffs: p.coeffs.map(|r| r.map(|c| T::from_f64(c.to_f64()))),
            gains: Gains {
                kp: T::from_f64(p.gains.kp.to_f64()),
                kd: T::from_f64(p.gains.kd.to_f64()),
            },
        };
        Gait {
            takeoff: phase(&self.takeoff),
            flight: phase(&self.flight),
            touchdown: phase(&self.touchdown),
            takeoff_end: T::from_f64(self.takeoff_end.to_f64()),
            touchdown_start: T::from_f64(self.touchdown_start.to_f64()),
            initial_posture: self.initial_posture.map(|v| T::from_f64(v.to_f64())),
        }
    }

    pub fn phase(&self, phase: GaitPhase) -> &PhaseGait<S> {
        match phase {
            GaitPhase::Takeoff => &self.takeoff,
            GaitPhase::Flight => &self.flight,
            GaitPhase::Touchdown => &self.touchdown,
        }
    }

    /// Table II with the gains of Section VI-A and the switch times of Section VI-B.
    pub fn table_ii() -> Self {
        let c = |rows: [[f64; 5]; 3]| rows.map(|r| r.map(S::from_f64));
        Self::from_table(
            [c(TABLE_II_TAKEOFF), c(TABLE_II_FLIGHT)],
            TABLE_II_SCALARS.map(S::from_f64),
            crate::model::params::STANDING_POSTURE.map(S::from_f64),
        )
    }

    /// The gait from the takeoff and flight coefficients, `TABLE_II_SCALARS` and the posture.
    fn from_table(
        [takeoff, flight]: [[[S; 5]; 3]; 2],
        [kp_t, kd_t, kp_f, kd_f, k_p, k_d, epsilon, takeoff_end, touchdown_start]: [S; 9],
        posture: [S; 3],
    ) -> Self {
        Gait {
            takeoff: PhaseGait {
                coeffs: takeoff,
                gains: Gains { kp: kp_t, kd: kd_t },
            },
            flight: PhaseGait {
                coeffs: flight,
                gains: Gains { kp: kp_f, kd: kd_f },
            },
            touchdown: PhaseGait::hold(posture, Gains::singular_perturbation(k_p, k_d, epsilon)),
            takeoff_end,
            touchdown_start,
            initial_posture: posture,
        }
    }
}

impl Gait<f32> {
    /// [`Gait::table_ii`] in `f32` from the compile-time tables (equal to it bit for bit,
    /// `gait::tests`).
    pub fn table_ii_f32() -> Self {
        Self::from_table(
            [TABLE_II_TAKEOFF_F32, TABLE_II_FLIGHT_F32],
            TABLE_II_SCALARS_F32,
            crate::model::params::STANDING_POSTURE_F32,
        )
    }
}

/// Table II, takeoff: a_{j,n} for j = 2, 3, 4 (rows), n = 0..4.
const TABLE_II_TAKEOFF: [[f64; 5]; 3] = [
    [2.362, 0.5441, -41.51, 351.0, -1707.0],
    [-1.519, -1.052, 79.32, -677.7, 3313.0],
    [1.527, -4.826, -37.8, 326.7, -1606.0],
];
/// Table II, flight.
const TABLE_II_FLIGHT: [[f64; 5]; 3] = [
    [1.589, 2.251, 49.69, -537.9, 1178.0],
    [-0.03766, -4.733, -105.8, 1144.0, -2506.0],
    [0.5023, 3.247, 32.36, -423.3, 922.9],
];
/// Takeoff gains K_p, K_d (60, 80) and flight gains (400, 300) of Section VI-A; the touchdown's
/// K_P = 9, K_D = 6, ε = 0.1 (Section VI-A); the switch times 0.15 s and 0.33 s (Section VI-B).
const TABLE_II_SCALARS: [f64; 9] = [60.0, 80.0, 400.0, 300.0, 9.0, 6.0, 0.1, 0.15, 0.33];

/// The f32 tables, converted at compile time (`as` rounds to nearest, as `from_f64`).
const fn rows_f32(rows: &[[f64; 5]; 3]) -> [[f32; 5]; 3] {
    let mut out = [[0.0f32; 5]; 3];
    let mut j = 0;
    while j < 3 {
        let mut n = 0;
        while n < 5 {
            out[j][n] = rows[j][n] as f32;
            n += 1;
        }
        j += 1;
    }
    out
}
const TABLE_II_TAKEOFF_F32: [[f32; 5]; 3] = rows_f32(&TABLE_II_TAKEOFF);
const TABLE_II_FLIGHT_F32: [[f32; 5]; 3] = rows_f32(&TABLE_II_FLIGHT);
const TABLE_II_SCALARS_F32: [f32; 9] = scalars_f32(&TABLE_II_SCALARS);

/// The scalars of [`Gait::from_table`] in f32, converted at compile time.
const fn scalars_f32(s: &[f64; 9]) -> [f32; 9] {
    let mut out = [0.0f32; 9];
    let mut i = 0;
    while i < 9 {
        out[i] = s[i] as f32;
        i += 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::Gait;

    /// The reference's derivatives against central differences of the quartic itself, and the
    /// partial evaluations equal to the full one bit for bit (the law relies on both).
    #[test]
    fn the_reference_is_the_quartic_and_its_derivatives() {
        let g = Gait::<f64>::table_ii();
        let h = 1e-5;
        for phase in [&g.takeoff, &g.flight, &g.touchdown] {
            for k in 0..=15 {
                let t = 0.01 * k as f64;
                let r = phase.reference(t);
                let (p, n) = (phase.reference(t + h), phase.reference(t - h));
                for j in 0..3 {
                    let rate = (p.theta[j] - n.theta[j]) / (2.0 * h);
                    let accel = (p.theta_dot[j] - n.theta_dot[j]) / (2.0 * h);
                    assert!((r.theta_dot[j] - rate).abs() < 1e-6 * (1.0 + rate.abs()));
                    assert!((r.theta_ddot[j] - accel).abs() < 1e-5 * (1.0 + accel.abs()));
                }
                assert_eq!(phase.position_and_rate(t), (r.theta, r.theta_dot));
                if k == 0 {
                    assert_eq!(phase.start(), r);
                    assert_eq!(phase.start_posture(), r.theta);
                }
                assert_eq!(phase.position(t), r.theta);
                assert_eq!(phase.rate(t), r.theta_dot);
            }
        }
    }

    /// The closed-form mean acceleration over a period is the rates' difference over it (f64,
    /// where the difference does not cancel), and its θ and θ̇ are the instant's, bit for bit
    /// (also in f32, where the law uses it).
    #[test]
    fn the_mean_acceleration_over_a_period_is_the_rates_difference() {
        let g = Gait::<f64>::table_ii();
        let g32 = Gait::<f32>::table_ii();
        let period = 0.01;
        for (phase, p32) in [
            (&g.takeoff, &g32.takeoff),
            (&g.flight, &g32.flight),
            (&g.touchdown, &g32.touchdown),
        ] {
            for k in 0..=20 {
                let t = 0.0073 * k as f64;
                let r = phase.over_period(t, period);
                let (now, next) = (phase.rate(t), phase.rate(t + period));
                for j in 0..3 {
                    let mean = (next[j] - now[j]) / period;
                    assert!(
                        (r.theta_ddot[j] - mean).abs() < 1e-9 * (1.0 + mean.abs()),
                        "{} against {mean} at t = {t}",
                        r.theta_ddot[j]
                    );
                }
                assert_eq!(phase.position_and_rate(t), (r.theta, r.theta_dot));
                let r32 = p32.over_period(t as f32, period as f32);
                assert_eq!(p32.position_and_rate(t as f32), (r32.theta, r32.theta_dot));
            }
        }
    }

    #[test]
    fn the_compile_time_f32_gait_is_the_converted_table_ii() {
        assert_eq!(Gait::table_ii_f32(), Gait::<f32>::table_ii());
        // The tables equal the f64 ones converted (the touchdown gains K_P/ε² are computed in
        // the scalar itself).
        let (f, c) = (
            Gait::table_ii_f32(),
            Gait::<f64>::table_ii().convert::<f32>(),
        );
        assert_eq!((f.takeoff, f.flight), (c.takeoff, c.flight));
        assert_eq!(f.initial_posture, c.initial_posture);
        assert_eq!(
            (f.takeoff_end, f.touchdown_start),
            (c.takeoff_end, c.touchdown_start)
        );
    }
}
