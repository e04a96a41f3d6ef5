//! The product's default jump, `gaits/default.toml` (designed by `brail gait`, docs/gait.md
//! §4), compiled in for the board images, which have no file system. Written by
//! `gaits/to_rust.py`; the host test `the_compiled_in_default_gait_is_the_file`
//! (host-sim/src/gait_file/tests.rs) checks it equals the file exactly. Built with
//! `BRAIL_GAIT_RS` (firmware/build.rs), the tables of another gait file take its place.

use super::{rows_f32, scalars_f32, Gait};
use crate::model::Scalar;

/// Takeoff: a_{j,n} for j = 2, 3, 4 (rows), n = 0..4.
#[cfg(not(brail_gait))]
const TAKEOFF: [[f64; 5]; 3] = [
    [
        2.4910447067974313,
        -6.23566723824846,
        -14.838468931008707,
        227.2625177490075,
        -3185.9013262809362,
    ],
    [
        -1.6136531966126446,
        10.451093063209877,
        78.12826304025887,
        -1132.0056721693538,
        14584.11587888416,
    ],
    [
        1.249938013525149,
        -3.7285749922326255,
        -90.03299387840308,
        1531.6696718237824,
        -20448.858564541595,
    ],
];
/// Flight.
#[cfg(not(brail_gait))]
const FLIGHT: [[f64; 5]; 3] = [
    [
        2.056943627509777,
        -0.5365671372721301,
        39.24233568714777,
        -313.1758727808794,
        858.6737503744085,
    ],
    [
        -0.6622121668515858,
        -0.5561530154036814,
        10.715099005894148,
        -90.20476853030083,
        372.37195296216646,
    ],
    [
        0.6298315430917253,
        -0.555740362291474,
        5.566388496891011,
        -57.868493369369745,
        326.94013485837064,
    ],
];
/// K_p, K_d of takeoff and flight; K_P, K_D, ε of the touchdown; takeoff_end, touchdown_start.
#[cfg(not(brail_gait))]
const SCALARS: [f64; 9] = [60.0, 80.0, 400.0, 300.0, 9.0, 6.0, 0.1, 0.07, 0.23];
/// The initial posture, also the touchdown posture θ_bl^d.
#[cfg(not(brail_gait))]
const POSTURE: [f64; 3] = [2.4913, -1.6148, 1.2515];

// Another gait file's tables (`gaits/to_rust.py --gait FILE --out PATH`, BRAIL_GAIT_RS=PATH).
#[cfg(brail_gait)]
include!(env!("BRAIL_GAIT_RS"));

impl<S: Scalar> Gait<S> {
    /// `gaits/default.toml`: C_x = −0.1 m/s, C_y = 0.5 m/s over 0.07 s, η = 0.025 m, ζ = 0,
    /// t_f = 0.16 s, Section VI-A gains.
    pub fn product_default() -> Self {
        let c = |rows: [[f64; 5]; 3]| rows.map(|r| r.map(S::from_f64));
        Self::from_table(
            [c(TAKEOFF), c(FLIGHT)],
            SCALARS.map(S::from_f64),
            POSTURE.map(S::from_f64),
        )
    }
}

/// A gait's inputs in `f32`: the takeoff and flight coefficients, the scalars (gains,
/// ε, the schedule) and the posture, as [`Gait::from_table`] takes them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaitTable {
    pub rows: [[[f32; 5]; 3]; 2],
    pub scalars: [f32; 9],
    pub posture: [f32; 3],
}

/// [`Gait::product_default`] as a table converted at compile time (no run-time f64 on the
/// chips).
pub const PRODUCT_DEFAULT_F32: GaitTable = GaitTable {
    rows: [rows_f32(&TAKEOFF), rows_f32(&FLIGHT)],
    scalars: scalars_f32(&SCALARS),
    posture: [POSTURE[0] as f32, POSTURE[1] as f32, POSTURE[2] as f32],
};

impl Gait<f32> {
    /// The gait of a table.
    pub fn from_f32_table(t: &GaitTable) -> Self {
        Self::from_table(t.rows, t.scalars, t.posture)
    }

    /// [`Gait::product_default`] in `f32` (equal bit for bit, host-sim's gait-file tests).
    pub fn product_default_f32() -> Self {
        Self::from_f32_table(&PRODUCT_DEFAULT_F32)
    }
}
