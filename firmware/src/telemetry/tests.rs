use super::*;
use proptest::prelude::*;

fn sample() -> TelemetryRecord {
    TelemetryRecord {
        sequence: 4242,
        time_us: 0xDEAD_BEEF,
        phase: Phase::Touchdown,
        mode: ContactMode::HeelUp,
        torque_enabled: true,
        measured: 0b111,
        rate_from_position: 0b010,
        faults: FaultFlags(FaultFlags::OVERRUN),
        warnings: WarningFlags(WarningFlags::TORQUE_SATURATED | 0x10),
        theta_b: [2.0276, -0.9337, 0.5272],
        rate_register: [5.0864, 11.891, -6.4239],
        rate: [5.0864, 9.1061, -6.4239],
        theta1: 0.1063,
        theta1_dot: -9.7475,
        momentum: -0.162,
        torque_requested: [112.04, -83.4, 42.24],
        torque_commanded: [12.8, -12.8, 6.25],
        torque_measured: [f32::NAN, 1.0, -2.5],
        wheel: [1023, 2047, 1, 1024 | 500, 0, 77],
        landing: Some(LandingPrediction {
            theta1: 0.1063,
            sigma: -0.162,
            sigma_bound: 0.1067,
            szd1: true,
            szd2: false,
            flat_foot: false,
            stable: false,
        }),
        supply_voltage: 17.9,
    }
}

#[test]
fn crc_is_ccitt_false() {
    assert_eq!(crc16(b"123456789"), 0x29B1);
}

/// CRC-16/CCITT-FALSE by its definition, a bit at a time.
fn crc16_bitwise(bytes: &[u8]) -> u16 {
    let mut crc: u16 = 0xFFFF;
    for &b in bytes {
        crc ^= (b as u16) << 8;
        for _ in 0..8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ 0x1021
            } else {
                crc << 1
            };
        }
    }
    crc
}

#[test]
fn the_bytewise_crc_is_the_bitwise_one() {
    let mut state = 0x9E37_79B9u32;
    let mut buf = [0u8; RECORD_LEN];
    for len in 0..=RECORD_LEN {
        for _ in 0..20 {
            for b in buf.iter_mut() {
                state ^= state << 13;
                state ^= state >> 17;
                state ^= state << 5;
                *b = state as u8;
            }
            assert_eq!(crc16(&buf[..len]), crc16_bitwise(&buf[..len]), "len {len}");
        }
    }
    // Every single byte value, from every crc state byte that matters.
    for b in 0..=255u8 {
        assert_eq!(crc16(&[b]), crc16_bitwise(&[b]));
        assert_eq!(crc16(&[0x5A, b, 0xFF]), crc16_bitwise(&[0x5A, b, 0xFF]));
    }
}

#[test]
fn a_record_round_trips_within_its_quantisation() {
    let r = sample();
    let bytes = r.to_bytes();
    assert_eq!(bytes.len(), RECORD_LEN);
    assert_eq!(bytes[0], SYNC);
    assert_eq!(bytes[1], VERSION);
    let d = decode(&bytes).unwrap();
    assert_eq!(d.sequence, r.sequence);
    assert_eq!(d.time_us, r.time_us);
    assert_eq!(d.phase, r.phase);
    assert_eq!(d.mode, r.mode);
    assert_eq!(d.torque_enabled, r.torque_enabled);
    assert_eq!((d.measured, d.rate_from_position), (0b111, 0b010));
    assert_eq!((d.faults, d.warnings), (r.faults, r.warnings));
    assert_eq!(d.wheel, r.wheel);
    for j in 0..3 {
        assert!((d.theta_b[j] - r.theta_b[j]).abs() <= 0.5e-4 + 1e-6);
        assert!((d.rate[j] - r.rate[j]).abs() <= 0.5e-3 + 1e-6);
        assert!((d.torque_commanded[j] - r.torque_commanded[j]).abs() <= 0.5e-3 + 1e-6);
        assert!((d.torque_requested[j] - r.torque_requested[j]).abs() <= 0.5e-2 + 1e-5);
    }
    assert!((d.theta1 - r.theta1).abs() <= 0.5e-4);
    assert!((d.momentum - r.momentum).abs() <= 0.5e-4);
    assert!(d.torque_measured[0].is_nan(), "NaN survives as NaN");
    let l = d.landing.unwrap();
    assert!(l.szd1 && !l.szd2 && !l.stable && !l.flat_foot);
    assert!((l.sigma_bound - 0.1067).abs() < 1e-4);
    assert!((d.supply_voltage - 17.9).abs() < 0.051);
    // Encoding the decoded record gives the same bytes (exact on the grid).
    assert_eq!(d.to_bytes(), bytes);
}

#[test]
fn corrupt_truncated_or_foreign_records_are_rejected() {
    let bytes = sample().to_bytes();
    assert_eq!(
        decode(&bytes[..RECORD_LEN - 1]),
        Err(TelemetryError::Truncated)
    );
    let mut b = bytes;
    b[20] ^= 0x01;
    assert_eq!(decode(&b), Err(TelemetryError::Crc));
    let mut b = bytes;
    b[0] = 0x00;
    assert_eq!(decode(&b), Err(TelemetryError::Sync));
    let mut b = bytes;
    b[1] = 2;
    assert_eq!(decode(&b), Err(TelemetryError::Version(2)));
    // A phase code out of range with a valid CRC.
    let mut b = bytes;
    b[8] = 99;
    let crc = crc16(&b[..RECORD_LEN - 2]).to_le_bytes();
    b[RECORD_LEN - 2] = crc[0];
    b[RECORD_LEN - 1] = crc[1];
    assert_eq!(decode(&b), Err(TelemetryError::Field));
}

#[test]
fn values_beyond_the_range_saturate() {
    let mut r = sample();
    r.theta1 = 1.0e6;
    r.rate = [f32::INFINITY, f32::NEG_INFINITY, -1.0e9];
    let d = decode(&r.to_bytes()).unwrap();
    assert!((d.theta1 - 3.2767).abs() < 1e-3);
    assert!((d.rate[0] - 32.767).abs() < 1e-3);
    assert!((d.rate[1] + 32.767).abs() < 1e-3);
}

proptest! {
    #[test]
    fn any_bytes_decode_or_fail_cleanly(bytes in proptest::collection::vec(any::<u8>(), 0..200)) {
        let _ = decode(&bytes);
    }

    #[test]
    fn encode_decode_encode_is_stable(
        seq in any::<u16>(), t in any::<u32>(), phase in 0u8..8, mode in 0u8..4,
        a in proptest::array::uniform3(-4.0f32..4.0), w in proptest::array::uniform3(-40.0f32..40.0),
        wheel in proptest::array::uniform6(0u16..2048), faults in any::<u16>(),
    ) {
        let mut r = sample();
        r.sequence = seq;
        r.time_us = t;
        r.phase = Phase::from_u8(phase).unwrap();
        r.mode = mode_from_u8(mode).unwrap();
        r.theta_b = a;
        r.rate = w;
        r.torque_commanded = w;
        r.wheel = wheel;
        r.faults = FaultFlags(faults);
        let b = r.to_bytes();
        let d = decode(&b).unwrap();
        prop_assert_eq!(d.to_bytes(), b);
    }
}

/// The encoder's rounding as it was written first: the f32 compares and the saturating cast;
/// but at |x| = 0.5 − 2⁻²⁵, where x ± 0.5 rounds to ±1.0 in f32 (a double rounding) and the
/// cast then gives ±1 for a value under one half.
fn round_to_i16_by_floats(x: f32) -> i16 {
    if x.abs() == 0.5 - 2f32.powi(-25) {
        return 0;
    }
    let x = if x >= 0.0 { x + 0.5 } else { x - 0.5 };
    if x >= 32767.0 {
        32767
    } else if x <= -32767.0 {
        -32767
    } else {
        x as i16
    }
}

#[test]
fn the_bitwise_rounding_is_the_float_one() {
    // Every exponent with random mantissas and signs, and the values around each half and
    // around the saturation.
    let mut state = 0x1234_5678u32;
    for e in 0..=255u32 {
        for _ in 0..4000 {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            let x = f32::from_bits((state & 0x807F_FFFF) | (e << 23));
            if !x.is_nan() {
                assert_eq!(round_to_i16(x), round_to_i16_by_floats(x), "{x:e}");
            }
        }
    }
    for k in -33_000i32..=33_000 {
        for x in [k as f32 + 0.5, k as f32, k as f32 * 0.1] {
            for y in [
                x,
                f32::from_bits(x.to_bits() + 1),
                f32::from_bits(x.to_bits().wrapping_sub(1)),
            ] {
                if !y.is_nan() {
                    assert_eq!(round_to_i16(y), round_to_i16_by_floats(y), "{y:e}");
                }
            }
        }
    }
    for x in [
        0.0,
        -0.0,
        0.5,
        -0.5,
        0.49999997,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::MAX,
    ] {
        assert_eq!(round_to_i16(x), round_to_i16_by_floats(x), "{x:e}");
    }
}
