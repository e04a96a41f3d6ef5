//! θ_b between two samples, for the RK4 stages of the observer (docs/firmware.md §Observer).
//!
//! Ordinary periods use the cubic Hermite through both samples' angles and rates: the stage
//! rates are the derivative of the stage angles, so ∫θ̇_b dt over the period is exactly the
//! measured Δθ_b whatever the rate estimates are, and the terms that integrate κ4 dθ_b (the
//! ψ of (38)) do not accumulate rate errors. A period with an impact in it is split: before
//! the impact the start sample is extrapolated with the predicted acceleration (the end
//! sample's rates are post-impact), after it θ_b runs linearly to the end sample.

use crate::joints::JOINT_COUNT;
use crate::model::trig::from_fixed;

type Shape = [f32; JOINT_COUNT];

#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    /// Cubic Hermite through (θ0, ω0) at s = 0 and (θ1, ω1) at s = 1.
    Hermite { omega0: Shape, omega1: Shape },
    /// θ0 + ω0 t + ½ a t² (t = s·h).
    Extrapolated { omega0: Shape, accel: Shape },
    /// From θ0 at s = s0 to θ1 at s = 1, cubic Hermite with the rate ω at both ends (the
    /// post-impact rate of the end sample).
    After { s0: f32, omega: Shape },
}

/// θ_b(s), θ̇_b(s) over one period of length `h`, s ∈ [0, 1].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShapePath {
    pub h: f32,
    theta0: Shape,
    theta1: Shape,
    kind: Kind,
}

impl ShapePath {
    /// The ordinary path between two samples.
    pub fn hermite(h: f32, theta0: Shape, omega0: Shape, theta1: Shape, omega1: Shape) -> Self {
        ShapePath {
            h,
            theta0,
            theta1,
            kind: Kind::Hermite { omega0, omega1 },
        }
    }

    /// The start sample extrapolated (before an impact).
    pub fn extrapolated(h: f32, theta0: Shape, omega0: Shape, accel: Shape) -> Self {
        ShapePath {
            h,
            theta0,
            theta1: theta0,
            kind: Kind::Extrapolated { omega0, accel },
        }
    }

    /// From `theta_a` at `s0` to the end sample (`theta1`, `omega1`) at s = 1 (after an
    /// impact): a cubic Hermite on [s0, 1] with the end sample's rate at both ends, so the
    /// stage rates stay near the measured post-impact rate however short the sub-interval.
    pub fn after_impact(h: f32, s0: f32, theta_a: Shape, theta1: Shape, omega1: Shape) -> Self {
        ShapePath {
            h,
            theta0: theta_a,
            theta1,
            kind: Kind::After { s0, omega: omega1 },
        }
    }

    /// (θ_b, θ̇_b) at fraction `s` of the period. A Hermite path's ends are its samples,
    /// returned as they are: the basis there is 0s and 1s (θ0 + (θ1 − θ0) is θ1 whenever the
    /// difference is exact, as between samples of one joint), and the stages at the ends are
    /// most of a period's (≈ 5 k cycles a point saved on the ATmega128).
    pub fn at(&self, s: f32) -> (Shape, Shape) {
        let h = self.h;
        match self.kind {
            Kind::Hermite { omega0, .. } if s == 0.0 => (self.theta0, omega0),
            Kind::Hermite { omega1, .. } if s == 1.0 => (self.theta1, omega1),
            Kind::Hermite { omega0, omega1 } => {
                hermite_at(h, &self.theta0, &omega0, &self.theta1, &omega1, s)
            }
            Kind::Extrapolated { omega0, accel } => {
                let t = s * h;
                let mut p = [0.0; JOINT_COUNT];
                let mut v = [0.0; JOINT_COUNT];
                for j in 0..JOINT_COUNT {
                    p[j] = self.theta0[j] + omega0[j] * t + 0.5 * accel[j] * t * t;
                    v[j] = omega0[j] + accel[j] * t;
                }
                (p, v)
            }
            Kind::After { s0, omega } => {
                let span = (1.0 - s0) * h;
                if !(span > 0.0) || s == 1.0 {
                    return (self.theta1, omega);
                }
                // Not a nested ShapePath: its frame would deepen the ATmega128's stack.
                hermite_at(
                    span,
                    &self.theta0,
                    &omega,
                    &self.theta1,
                    &omega,
                    (s - s0) / (1.0 - s0),
                )
            }
        }
    }
}

/// The cubic Hermite from (θ0, ω0) at s = 0 to (θ1, ω1) at s = 1 over a span of `h` seconds,
/// written on Δ = θ1 − θ0 (h00 = 1 − h01, d00 = −d01) with the rate terms' h and the
/// derivative's 1/h folded into the shared weights: 6 products a joint and one divide a call
/// (a divide is ~480 cycles on the ATmega128, a product ~120).
fn hermite_at(
    h: f32,
    theta0: &Shape,
    omega0: &Shape,
    theta1: &Shape,
    omega1: &Shape,
    s: f32,
) -> (Shape, Shape) {
    let [h01, h10, h11, d01, d10, d11] = hermite_weights(h, s);
    let mut p = [0.0; JOINT_COUNT];
    let mut v = [0.0; JOINT_COUNT];
    for j in 0..JOINT_COUNT {
        let delta = theta1[j] - theta0[j];
        p[j] = theta0[j] + h01 * delta + h10 * omega0[j] + h11 * omega1[j];
        v[j] = d01 * delta + d10 * omega0[j] + d11 * omega1[j];
    }
    (p, v)
}

/// The weights of [`hermite_at`]: (h01, h10·h, h11·h) for the angle, (d01/h, d10, d11) for
/// the rate. Every RK4 and Simpson midpoint is at ½: there they are 0.5, ±h/8, 1.5/h and −¼.
/// The liftoff test's sub-intervals end and have their midpoints at eighths: at s = k/8 the
/// polynomials in s are integers in k over 512 or 64, exact in f32, so they are made from k
/// ([`at_eighth`]). Both equal the general form's values bit for bit without its ~20 float
/// operations (~1.7 k cycles on the ATmega128; a table would sit in its RAM). ½, an eighth
/// too, keeps its constants: it is the most frequent point, and k's conversions cost more.
fn hermite_weights(h: f32, s: f32) -> [f32; 6] {
    if s == 0.5 && h > 0.0 {
        let e = 0.125 * h;
        return [0.5, e, -e, 1.5 / h, -0.25, -0.25];
    }
    match eighths(s) {
        Some(k) if h > 0.0 => at_eighth(h, k),
        _ => general_weights(h, s),
    }
}

/// [`hermite_weights`] at s = k/8 over a span h > 0.
fn at_eighth(h: f32, k: i16) -> [f32; 6] {
    let w = eighth_weights(k);
    [w[0], w[1] * h, w[2] * h, w[3] / h, w[4], w[5]]
}

/// k when s = k/8 exactly, 1 ≤ k ≤ 7, from the bits of s (s = m·2^(e−150), m with its
/// implicit bit; no float compare calls on the ATmega128).
fn eighths(s: f32) -> Option<i16> {
    let bits = s.to_bits();
    let e = bits >> 23; // with the sign bit: a negative s is out of range
    if !(124..=126).contains(&e) {
        return None;
    }
    // s·8 = m·2^(e−147): k is m shifted right by 147 − e (21 … 23) when no bit is lost.
    let (m, shift) = ((bits & 0x007F_FFFF) | 0x0080_0000, 147 - e);
    (m & ((1 << shift) - 1) == 0).then_some((m >> shift) as i16)
}

/// h01, h10/h, h11/h, d01·h, d10, d11 at s = k/8: 3s² − 2s³, s³ − 2s² + s, s³ − s²,
/// 6s − 6s², 3s² − 4s + 1, 3s² − 2s with the powers of k over 512 (s³) or 64 (s²),
/// each numerator converted and scaled by its power of two in the exponent (exact).
fn eighth_weights(k: i16) -> [f32; 6] {
    let (k2, k3) = (k * k, k * k * k);
    let over = |n: i16, log2: u32| from_fixed(n as i32, log2);
    [
        over(24 * k2 - 2 * k3, 9),
        over(k3 - 16 * k2 + 64 * k, 9),
        over(k3 - 8 * k2, 9),
        over(48 * k - 6 * k2, 6),
        over(3 * k2 - 32 * k + 64, 6),
        over(3 * k2 - 16 * k, 6),
    ]
}

/// [`hermite_weights`] at any s, from the polynomials in s.
fn general_weights(h: f32, s: f32) -> [f32; 6] {
    let span = h > 0.0;
    let s2 = s * s;
    let s3 = s2 * s;
    let h01 = 3.0 * s2 - 2.0 * s3;
    let (h10, h11) = ((s3 - 2.0 * s2 + s) * h, (s3 - s2) * h);
    // Rates: d/dt = (1/h) d/ds; the rate terms' h and 1/h cancel.
    let d01 = if span { (6.0 * s - 6.0 * s2) / h } else { 0.0 };
    let (d10, d11) = if span {
        (3.0 * s2 - 4.0 * s + 1.0, 3.0 * s2 - 2.0 * s)
    } else {
        (1.0, 0.0) // no span: the start rate
    };
    [h01, h10, h11, d01, d10, d11]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The weights at eighths (the liftoff test's sub-intervals) and the midpoint's constants
    /// (the RK4 and Simpson midpoints) are the general form's bit for bit, and only at
    /// eighths.
    #[test]
    fn the_weights_at_eighths_are_the_general_forms() {
        for h in [0.01f32, 0.0093, 0.0137, 0.0025, 0.0007, 0.0123, 1.0] {
            for k in 1..8 {
                let s = k as f32 / 8.0;
                let general = general_weights(h, s).map(f32::to_bits);
                assert_eq!(
                    hermite_weights(h, s).map(f32::to_bits),
                    general,
                    "h {h}, s {s}"
                );
                assert_eq!(at_eighth(h, k).map(f32::to_bits), general, "h {h}, s {s}");
            }
        }
        // Only there: k from the bits of exactly k/8.
        for s in [
            0.0f32,
            1.0,
            -0.25,
            0.1,
            0.126,
            0.375 + 1e-7,
            0.9,
            1.125,
            f32::NAN,
        ] {
            assert_eq!(eighths(s), None, "{s}");
        }
        for k in 1..8 {
            assert_eq!(eighths(k as f32 / 8.0), Some(k), "{k}");
        }
    }

    /// The textbook cubic Hermite basis in f64.
    fn reference(h: f64, a: f64, wa: f64, b: f64, wb: f64, s: f64) -> (f64, f64) {
        let (s2, s3) = (s * s, s * s * s);
        let p = (2.0 * s3 - 3.0 * s2 + 1.0) * a
            + (s3 - 2.0 * s2 + s) * h * wa
            + (3.0 * s2 - 2.0 * s3) * b
            + (s3 - s2) * h * wb;
        let v = ((6.0 * s2 - 6.0 * s) * a + (6.0 * s - 6.0 * s2) * b) / h
            + (3.0 * s2 - 4.0 * s + 1.0) * wa
            + (3.0 * s2 - 2.0 * s) * wb;
        (p, v)
    }

    /// The folded form is the cubic Hermite through both samples (f32 rounding), over a
    /// period's span and a short after-impact one; a zero span keeps the start sample.
    #[test]
    fn the_hermite_path_is_the_cubic_through_both_samples() {
        let (theta0, omega0) = ([2.36f32, -1.52, 1.53], [12.0f32, -18.0, 7.5]);
        let (theta1, omega1) = ([2.47f32, -1.71, 1.58], [9.0f32, -20.0, 2.0]);
        for h in [0.01f32, 0.0007] {
            for k in 0..=20 {
                let s = k as f32 / 20.0;
                let (p, v) = hermite_at(h, &theta0, &omega0, &theta1, &omega1, s);
                for j in 0..JOINT_COUNT {
                    let (wp, wv) = reference(
                        h as f64,
                        theta0[j] as f64,
                        omega0[j] as f64,
                        theta1[j] as f64,
                        omega1[j] as f64,
                        s as f64,
                    );
                    assert!((p[j] as f64 - wp).abs() < 1e-6, "{h} {s} {j}");
                    assert!(
                        (v[j] as f64 - wv).abs() < 1e-4 * (1.0 + wv.abs()),
                        "{h} {s} {j}"
                    );
                }
            }
        }
        // A path's ends are its samples exactly, the general form's values there.
        let path = ShapePath::hermite(0.01, theta0, omega0, theta1, omega1);
        assert_eq!(path.at(0.0), (theta0, omega0));
        assert_eq!(path.at(1.0), (theta1, omega1));
        for (s, (tb, wb)) in [(0.0, (theta0, omega0)), (1.0, (theta1, omega1))] {
            let (p, v) = hermite_at(0.01, &theta0, &omega0, &theta1, &omega1, s);
            for j in 0..JOINT_COUNT {
                assert!(
                    (p[j] - tb[j]).abs() <= f32::EPSILON * tb[j].abs(),
                    "{s} {j}"
                );
                assert!((v[j] - wb[j]).abs() <= 1e-4 * wb[j].abs(), "{s} {j}");
            }
        }
        let after = ShapePath::after_impact(0.01, 0.4, theta0, theta1, omega1);
        assert_eq!(after.at(1.0), (theta1, omega1));
        let (p, v) = hermite_at(0.0, &theta0, &omega0, &theta1, &omega1, 0.5);
        assert_eq!(
            (p[0], v),
            (theta0[0] + 0.5 * (theta1[0] - theta0[0]), omega0)
        );
    }
}
