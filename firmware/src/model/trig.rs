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
    in_quadrant((k as i64 & 3) as u8, s, c)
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
    in_quadrant(quadrant as u8, s, c)
}

/// (sin x, cos x) from the kernels' (sin r, cos r) of the remainder r = x − q·π/2, by the
/// quadrant q mod 4.
#[inline(always)]
fn in_quadrant<T: core::ops::Neg<Output = T>>(q: u8, s: T, c: T) -> (T, T) {
    match q {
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

/// Q18 units (2¹⁸ per quarter turn) per radian: the reduction's scale.
const Q18_PER_RAD: f32 = 262_144.0 / core::f32::consts::FRAC_PI_2;
/// Beyond this |x|·[`Q18_PER_RAD`] leaves i32 (at 8192 rad it is 1.37e9). No joint angle comes
/// near it, so the routine returns NaN there (which the firmware's guards treat as a fault).
const FIXED_LIMIT: f32 = 8192.0;
/// sin(π/2·t) = t·(1 + S1F + t²·(−S3 + t²·(S5 − t²·S7))), cos(π/2·t) = 1 − (1 + C2F)·t² +
/// t⁴·(C4 − C6·t²) for t ∈ [−½, ½]: least-squares fits on Chebyshev nodes (within 3.4e-8
/// before quantisation, 2.1e-6 after) in the fixed-point units whose products fit 16 × 16 →
/// 32 bits (the ATmega128's MUL gives those in a few instructions): S1F Q15, the rest Q16.
const S1F: u16 = 18_704;
const S3: u16 = 42_334;
const S5: u16 = 5_222;
const S7: u16 = 301;
const C2F: u16 = 15_316;
const C4: u16 = 16_620;
const C6: u16 = 1_339;

/// a·b, 16 × 16 → 32 bits (on the ATmega128 LLVM makes this a `__mulsi3` call, ~70 cycles:
/// composing it from 8 × 8-bit MULs in Rust measured no faster).
#[inline(always)]
fn mul16(a: u16, b: u16) -> u32 {
    a as u32 * b as u32
}

/// `v >> n` rounded to nearest (v < 2³² − 2ⁿ⁻¹).
#[inline(always)]
fn round_shift(v: u32, n: u32) -> u32 {
    (v + (1 << (n - 1))) >> n
}

/// (sin x, cos x) in single precision, computed in fixed point: within 2e-5 absolute (tested),
/// against [`sin_cos_f32`]'s 3e-7, in half its time on the ATmega128 (~1.7 k cycles against
/// ~3.4 k: its ~25 soft-float operations become 11 integer products). For the model's link
/// angles, where the error is absolute and eq. (20)'s torques stay within 1e-4 of the f64
/// model's (`f32_law_torques_are_within_1e_3_of_the_f64_model`); not for formulas that
/// cancel, such as 1 − cos x at small x. One float multiply takes x to quarter turns in Q18, the
/// quadrant is its top bits, and the kernels run on the remainder with 16 × 16-bit products and
/// rounded shifts; NaN for |x| > 8192 or NaN x.
pub fn sin_cos_fixed(x: f32) -> (f32, f32) {
    // |x| ≤ limit, false for NaN: compare the magnitude bits (no float compare call on AVR).
    let magnitude = x.to_bits() & 0x7fff_ffff;
    if magnitude > FIXED_LIMIT.to_bits() {
        return (f32::NAN, f32::NAN);
    }
    if magnitude <= SMALL_ANGLE.to_bits() {
        return (x, 1.0);
    }
    let u = trunc_in_i32(x * Q18_PER_RAD);
    let k = (u + (1 << 17)) >> 18;
    // The remainder, Q18 of a quarter turn: [−2¹⁷, 2¹⁷); taken at most 2¹⁷ − 2 (π/4 within
    // 1.2e-5 rad), so that its halves fit 16 bits.
    let r = u - (k << 18);
    let (s, c) = kernels_q18(r.unsigned_abs().min((1 << 17) - 2));
    let s = if r < 0 { -s } else { s };
    let (s, c) = (from_fixed(s, 18), from_fixed(c as i32, 17));
    in_quadrant((k & 3) as u8, s, c)
}

/// At or below this |x| (2⁻¹²), (x, 1) is (sin x, cos x) correctly rounded: sin x = x(1 − x²/6)
/// and cos x = 1 − x²/2 + … lie within half an ulp of x and of 1 (x²/6 ≤ 2⁻²⁴/6, x²/2 ≤
/// 2⁻²⁵ with the x⁴ term above it). The foot angle with the heel down (θ1_eq ≈ −2.2e-5 rad)
/// is here every stance period, where the fixed-point kernels' 2e-5 absolute error would be
/// the size of the angle itself, at ~1.5 k cycles a call on the ATmega128.
const SMALL_ANGLE: f32 = 1.0 / 4096.0;

/// `v as i32` for |v| < 2³¹ (not NaN), from the bits: Rust's cast also saturates, which on the
/// ATmega128 costs three float compares (~150 cycles) on top of the conversion; here the
/// range is known (|x| ≤ [`FIXED_LIMIT`]).
fn trunc_in_i32(v: f32) -> i32 {
    let bits = v.to_bits();
    let e = (bits >> 23) & 0xFF;
    let m = (bits & 0x007F_FFFF) | 0x0080_0000;
    // |v| = m · 2^(e − 150)
    let magnitude = if e < 127 {
        0
    } else if e < 150 {
        m >> (150 - e)
    } else {
        m << (e - 150)
    };
    if bits >> 31 != 0 {
        -(magnitude as i32)
    } else {
        magnitude as i32
    }
}

/// sin and cos of a quarter turn times a/2¹⁸, a ≤ 2¹⁷ − 2: (sin Q18, cos Q17).
#[inline(always)]
fn kernels_q18(a: u32) -> (i32, u32) {
    // t² in Q17 from ⌊a/2⌋·⌈a/2⌉ (= a²/4 within ¼); every factor below is < 2¹⁶.
    let (lo, hi) = ((a >> 1) as u16, (a - (a >> 1)) as u16);
    let t = round_shift(a, 1) as u16; // t, Q17
    let u = round_shift(mul16(lo, hi), 17) as u16; // ≤ 2¹⁵
    let p = S5 - round_shift(mul16(S7, u), 17) as u16;
    let p = S3 - round_shift(mul16(p, u), 17) as u16;
    let r = round_shift(mul16(p, u), 17) as u16; // t²·(S3 − …), Q16
                                                 // a·S1F in Q33 from a's halves.
    let linear = a + round_shift(mul16(lo, S1F) + mul16(hi, S1F), 15);
    let s = linear - round_shift(mul16(r, t), 15);
    let q = C4 - round_shift(mul16(C6, u), 17) as u16;
    let u2 = round_shift(mul16(u, u), 17) as u16;
    let c2 = u as u32 + round_shift(mul16(C2F, u), 16); // (1 + C2F)·t², Q17
    let c = (1 << 17) - c2 + round_shift(mul16(q, u2), 16);
    (s as i32, c)
}

/// v·2⁻ⁿ as f32: the conversion is exact (|v| < 2²⁴) and the scale moves the exponent.
#[inline(always)]
pub(crate) fn from_fixed(v: i32, n: u32) -> f32 {
    let f = v as f32;
    if v == 0 {
        f
    } else {
        f32::from_bits(f.to_bits() - (n << 23))
    }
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
    fn the_bitwise_truncation_is_the_cast_inside_i32() {
        // Every exponent below 2³¹ with random mantissas and signs, and the integers' edges.
        let mut state = 0x0BAD_5EEDu32;
        for e in 0..158u32 {
            for _ in 0..4000 {
                state ^= state << 13;
                state ^= state >> 17;
                state ^= state << 5;
                let v = f32::from_bits((state & 0x807F_FFFF) | (e << 23));
                assert_eq!(trunc_in_i32(v), v as i32, "{v:e}");
            }
        }
        for k in -70_000i32..70_000 {
            for v in [k as f32, k as f32 + 0.5, k as f32 * 1e4, k as f32 * 1e-4] {
                for w in [
                    v,
                    f32::from_bits(v.to_bits() + 1),
                    f32::from_bits(v.to_bits().wrapping_sub(1)),
                ] {
                    if w.abs() < 2147483648.0 {
                        assert_eq!(trunc_in_i32(w), w as i32, "{w:e}");
                    }
                }
            }
        }
        assert_eq!(
            trunc_in_i32(FIXED_LIMIT * Q18_PER_RAD),
            (FIXED_LIMIT * Q18_PER_RAD) as i32
        );
        assert_eq!(trunc_in_i32(-0.0), 0);
    }

    /// The largest error of an f32 pair against libm's f64 over [−50, 50] in steps of 3.7e-4,
    /// and where.
    fn worst_error(f: fn(f32) -> (f32, f32)) -> (f64, f32) {
        let (mut worst, mut at) = (0.0f64, 0.0f32);
        let mut x = -50.0f32;
        while x < 50.0 {
            let (s, c) = f(x);
            let xd = x as f64;
            let e = (s as f64 - libm::sin(xd))
                .abs()
                .max((c as f64 - libm::cos(xd)).abs());
            if e > worst {
                (worst, at) = (e, x);
            }
            x += 0.000_37;
        }
        (worst, at)
    }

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
        let (worst, at) = worst_error(sin_cos_f32);
        assert!(worst < 3e-7, "worst error {worst:e} at {at}");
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
    fn fixed_is_within_2e_5_of_libm() {
        let (worst, at) = worst_error(sin_cos_fixed);
        assert!(worst < 2e-5, "worst error {worst:e} at {at}");
        // The quadrant edges, where the remainder's magnitude is at its largest.
        for k in -40..40 {
            let edge = (k as f64 + 0.5) * core::f64::consts::FRAC_PI_2;
            for x in [edge - 1e-6, edge, edge + 1e-6].map(|v| v as f32) {
                let (s, c) = sin_cos_fixed(x);
                assert!((s as f64 - libm::sin(x as f64)).abs() < 2e-5, "{x}");
                assert!((c as f64 - libm::cos(x as f64)).abs() < 2e-5, "{x}");
            }
        }
        assert_eq!(sin_cos_fixed(0.0), (0.0, 1.0));
        // At and below 2⁻¹², (x, 1): libm's f64 values rounded to f32.
        for x in [-2.2e-5f32, 1e-30, 1.0 / 4096.0, -1.0 / 4096.0, 2e-4] {
            let rounded = (libm::sin(x as f64) as f32, libm::cos(x as f64) as f32);
            assert_eq!(sin_cos_fixed(x), rounded, "{x}");
            assert_eq!(rounded, (x, 1.0), "{x}");
        }
        assert!(sin_cos_fixed(f32::NAN).0.is_nan());
        assert!(sin_cos_fixed(f32::INFINITY).1.is_nan());
        assert!(sin_cos_fixed(-9000.0).0.is_nan());
        let (s, c) = sin_cos_fixed(-8000.0);
        assert!(
            (s as f64 - libm::sin(-8000.0)).abs() < 2e-3
                && (c as f64 - libm::cos(-8000.0)).abs() < 2e-3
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
