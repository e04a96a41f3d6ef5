//! Fast sine/cosine pairs: one Cody–Waite reduction to [−π/4, π/4] and minimax kernels.
//! f64: the fdlibm kernels (k_sin.c, k_cos.c, © Sun Microsystems, freely redistributable),
//! for the host plant, where these calls bound the speed. f32: the single-precision kernels
//! of musl's __sindf/__cosdf (MIT), for the chips, where libm's `sinf` works in f64 and costs
//! ~34 k cycles on the ATmega128 (../shared/notes/mcu-toolchains.md). Accuracy is checked
//! against libm's f64 routines in the tests.

/// π/2 split for Cody–Waite reduction: the first 33 bits and the rest (fdlibm e_rem_pio2.c).
const PIO2_HI: f64 = 1.570_796_326_734_125_6;
const PIO2_LO: f64 = 6.077_100_506_506_192e-11;
/// Beyond this the two-term reduction loses accuracy: defer to libm.
const FAST_LIMIT: f64 = 1.0e5;
/// 1.5·2⁵²: adding and subtracting it rounds to the nearest integer.
const ROUNDER: f64 = 6_755_399_441_055_744.0;

const S: [f64; 6] = [
    -1.666_666_666_666_663_2e-1,
    8.333_333_333_322_49e-3,
    -1.984_126_982_985_795e-4,
    2.755_731_370_707_007e-6,
    -2.505_076_025_340_686_3e-8,
    1.589_690_995_211_55e-10,
];
const C: [f64; 6] = [
    4.166_666_666_666_66e-2,
    -1.388_888_888_887_411e-3,
    2.480_158_728_947_673e-5,
    -2.755_731_435_139_066_3e-7,
    2.087_572_321_298_175e-9,
    -1.135_964_755_778_819_5e-11,
];

/// (sin x, cos x).
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.is_nan() || x.abs() > FAST_LIMIT {
        return (libm::sin(x), libm::cos(x));
    }
    let k = (x * core::f64::consts::FRAC_2_PI + ROUNDER) - ROUNDER;
    let r = (x - k * PIO2_HI) - k * PIO2_LO;
    let z = r * r;
    let s = r + r * z * (S[0] + z * (S[1] + z * (S[2] + z * (S[3] + z * (S[4] + z * S[5])))));
    let c = 1.0 - 0.5 * z
        + z * z * (C[0] + z * (C[1] + z * (C[2] + z * (C[3] + z * (C[4] + z * C[5])))));
    match (k as i64) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// π/2 split for the f32 reduction: 1.5703125 has 8 significant bits, so k·PIO2F_HI is
/// exact for |k| < 2¹⁶.
const PIO2F_HI: f32 = 1.570_312_5;
const PIO2F_LO: f32 = 4.838_268e-4;
/// Beyond this the two-term f32 reduction loses accuracy. No joint angle comes near it, so the
/// f32 routine returns NaN there (which the firmware's guards treat as a fault) instead of
/// linking libm's large-argument reduction (~20 KB of flash on the ATmega128).
const FAST_LIMIT_F32: f32 = 1.0e4;
/// 1.5·2²³: adding and subtracting it rounds an f32 to the nearest integer.
const ROUNDER_F32: f32 = 12_582_912.0;
const SF: [f32; 4] = [-0.166_666_67, 8.333_329e-3, -1.983_933_5e-4, 2.718_311_4e-6];
const CF: [f32; 4] = [-0.5, 4.166_662_3e-2, -1.388_676_4e-3, 2.439_045e-5];

/// (sin x, cos x) in single precision: 4 multiplies for the reduction, 9 for the kernels;
/// NaN for |x| > 1e4 or NaN x.
pub fn sin_cos_f32(x: f32) -> (f32, f32) {
    // |x| ≤ limit, false for NaN: compare the magnitude bits (no float compare call on AVR).
    let magnitude = x.to_bits() & 0x7fff_ffff;
    if magnitude > FAST_LIMIT_F32.to_bits() {
        return (f32::NAN, f32::NAN);
    }
    if magnitude < NO_REDUCTION_F32.to_bits() {
        // k = 0: the reduction would give r = x exactly (the foot angle θ1 is always here).
        return kernels_f32(x);
    }
    let shifted = x * core::f32::consts::FRAC_2_PI + ROUNDER_F32;
    // The low mantissa bits of `shifted` hold k = round(2x/π) (two's complement mod 4).
    let quadrant = shifted.to_bits() & 3;
    let k = shifted - ROUNDER_F32;
    let (s, c) = kernels_f32((x - k * PIO2F_HI) - k * PIO2F_LO);
    match quadrant {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// Below this |x| rounds 2x/π to k = 0 (π/4 is 0.785398…).
const NO_REDUCTION_F32: f32 = 0.785;

/// The minimax kernels on the reduced argument r ∈ [−π/4, π/4].
#[inline(always)]
fn kernels_f32(r: f32) -> (f32, f32) {
    let z = r * r;
    let s = r + r * z * (SF[0] + z * (SF[1] + z * (SF[2] + z * SF[3])));
    let c = 1.0 + z * (CF[0] + z * (CF[1] + z * (CF[2] + z * CF[3])));
    (s, c)
}

/// √x in single precision without libm's `sqrtf`, whose 256-byte reciprocal-square-root table
/// lands in the ATmega128's RAM (.data). A bit-level first guess (the exponent halved: within
/// 4 %) and three Newton steps y ← (y + x/y)/2, each squaring the relative error
/// (4e-2 → 8e-4 → 3e-7 → rounding); checked against f64 in the tests. NaN for x < 0 or NaN,
/// +∞ for +∞, ±0 for ±0.
pub fn sqrt_f32(x: f32) -> f32 {
    if !(x > 0.0) || x == f32::INFINITY {
        return if x == 0.0 || x == f32::INFINITY {
            x
        } else {
            f32::NAN
        };
    }
    // Subnormals: scale by 2^24 so the exponent trick holds, and the root back by 2^-12.
    let (x, scale) = if x < f32::MIN_POSITIVE {
        (x * 16_777_216.0, 1.0 / 4096.0)
    } else {
        (x, 1.0)
    };
    let mut y = f32::from_bits((x.to_bits() >> 1) + 0x1fbd_1df5);
    for _ in 0..3 {
        y = 0.5 * (y + x / y);
    }
    y * scale
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sqrt_f32_is_within_two_ulp_of_f64() {
        // Every 997th positive finite f32, subnormals included.
        let mut worst = 0.0f64;
        for bits in (1..0x7f80_0000u32).step_by(997) {
            let x = f32::from_bits(bits);
            let exact = (x as f64).sqrt();
            worst = worst.max(((sqrt_f32(x) as f64) - exact).abs() / exact);
        }
        assert!(worst < 2.4e-7, "worst relative error {worst:e}");
        assert_eq!(sqrt_f32(0.0), 0.0);
        assert_eq!(sqrt_f32(f32::INFINITY), f32::INFINITY);
        assert!(sqrt_f32(-1.0).is_nan() && sqrt_f32(f32::NAN).is_nan());
    }

    #[test]
    fn f32_matches_libm_to_a_few_ulp() {
        let mut worst = 0.0f64;
        let mut x = -50.0f32;
        while x < 50.0 {
            let (s, c) = sin_cos_f32(x);
            let xd = x as f64;
            worst = worst
                .max((s as f64 - libm::sin(xd)).abs())
                .max((c as f64 - libm::cos(xd)).abs());
            x += 0.000_37;
        }
        assert!(worst < 3e-7, "worst error {worst:e}");
        assert!(sin_cos_f32(f32::NAN).0.is_nan());
        assert!(sin_cos_f32(f32::INFINITY).1.is_nan());
        assert!(sin_cos_f32(-2e4).0.is_nan());
        let (s, c) = sin_cos_f32(-9_999.0);
        assert!(
            (s as f64 - libm::sin(-9_999.0)).abs() < 2e-3
                && (c as f64 - libm::cos(-9_999.0)).abs() < 2e-3
        );
    }

    #[test]
    fn matches_libm_to_a_few_ulp() {
        let mut worst = 0.0f64;
        let mut x = -200.0;
        while x < 200.0 {
            let (s, c) = sin_cos(x);
            worst = worst
                .max((s - libm::sin(x)).abs())
                .max((c - libm::cos(x)).abs());
            x += 0.000_731;
        }
        assert!(worst < 5e-16, "worst error {worst:e}");
        for x in [
            0.0,
            -0.0,
            1e-300,
            core::f64::consts::FRAC_PI_4,
            3.0,
            99_999.9,
        ] {
            let (s, c) = sin_cos(x);
            assert!(
                (s - libm::sin(x)).abs() < 1e-15 && (c - libm::cos(x)).abs() < 1e-15,
                "{x}"
            );
        }
    }

    #[test]
    fn non_finite_and_huge_inputs_defer_to_libm() {
        assert!(sin_cos(f64::NAN).0.is_nan());
        assert!(sin_cos(f64::INFINITY).1.is_nan());
        assert_eq!(sin_cos(1e10), (libm::sin(1e10), libm::cos(1e10)));
    }
}
