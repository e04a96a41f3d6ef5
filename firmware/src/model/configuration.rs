//! Sines and cosines of the absolute link angles, shared by every model term.

use super::{Scalar, Vec4};

/// The trigonometry of a posture: four `sin_cos` calls (one per absolute angle q_i); the
/// differences cos(q_j − q_k), sin(q_j − q_k) then follow by angle subtraction.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Configuration<S> {
    /// θ as given.
    pub theta: Vec4<S>,
    /// sin q_i, cos q_i of the absolute angles q_i = θ1 + … + θi.
    pub sin_q: Vec4<S>,
    pub cos_q: Vec4<S>,
}

impl<S: Scalar> Configuration<S> {
    pub fn new(theta: &Vec4<S>) -> Self {
        let mut sin_q = [S::ZERO; 4];
        let mut cos_q = [S::ZERO; 4];
        let mut q = S::ZERO;
        for i in 0..4 {
            // sin/cos of the absolute angle directly: cheaper than angle addition from the
            // relative angles, and no error accumulates along the chain.
            q += theta[i];
            (sin_q[i], cos_q[i]) = q.sin_cos();
        }
        Configuration {
            theta: *theta,
            sin_q,
            cos_q,
        }
    }

    /// The configuration at θ1 = 0 (the shape alone): q1 = 0 exactly, so its sine and cosine
    /// are 0 and 1 without a call; the other entries equal `new(&[0, θ_b])`'s bit for bit.
    pub fn of_shape(theta_b: &[S; 3]) -> Self {
        let mut sin_q = [S::ZERO; 4];
        let mut cos_q = [S::ONE; 4];
        let mut q = S::ZERO;
        for i in 1..4 {
            q += theta_b[i - 1];
            (sin_q[i], cos_q[i]) = q.sin_cos();
        }
        Configuration {
            theta: [S::ZERO, theta_b[0], theta_b[1], theta_b[2]],
            sin_q,
            cos_q,
        }
    }

    /// This shape configuration (θ1 = 0, from [`Self::of_shape`]) turned by a foot angle θ1:
    /// every absolute angle gains θ1, so one `sin_cos` and three rotations replace
    /// `new(&[θ1, θ_b])`'s four calls (equal to it within the sin/cos error).
    pub fn with_foot(&self, theta1: S) -> Self {
        let mut out = *self;
        self.with_foot_into(theta1, &mut out);
        out
    }

    /// [`Self::with_foot`] written into `out` (the law's: a returned configuration is a
    /// 48-byte copy on the ATmega128).
    pub fn with_foot_into(&self, theta1: S, out: &mut Self) {
        let (s1, c1) = theta1.sin_cos();
        out.theta = self.theta;
        out.theta[0] = theta1;
        out.sin_q[0] = s1;
        out.cos_q[0] = c1;
        // cos θ1 = 1 exactly for a small θ1 (the heel down): the products by it are exact, so
        // skipping them changes no bit (six float multiplies, ~600 cycles on the ATmega128).
        let unit = c1 == S::ONE;
        for i in 1..4 {
            let (s, c) = (self.sin_q[i], self.cos_q[i]);
            if unit {
                out.sin_q[i] = s + c * s1;
                out.cos_q[i] = c - s * s1;
            } else {
                out.sin_q[i] = s * c1 + c * s1;
                out.cos_q[i] = c * c1 - s * s1;
            }
        }
    }

    /// cos(q_j − q_k).
    #[inline]
    pub fn cos_diff(&self, j: usize, k: usize) -> S {
        self.cos_q[j] * self.cos_q[k] + self.sin_q[j] * self.sin_q[k]
    }

    /// sin(q_j − q_k).
    #[inline]
    pub fn sin_diff(&self, j: usize, k: usize) -> S {
        self.sin_q[j] * self.cos_q[k] - self.cos_q[j] * self.sin_q[k]
    }

    /// Absolute angular rates q̇ = T θ̇.
    pub fn absolute_rates(theta_dot: &Vec4<S>) -> Vec4<S> {
        let mut q = *theta_dot;
        for i in 1..4 {
            q[i] += q[i - 1];
        }
        q
    }
}
