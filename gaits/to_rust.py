#!/usr/bin/env python3
"""Writes firmware/src/gait/default_gait.rs from gaits/default.toml: the board images have no
file system, so the default gait is compiled in. The host test
`the_compiled_in_default_gait_is_the_file` checks the two agree exactly (the values); `--check`
checks that the committed file is this script's output (the text), as `./scripts/test` does.
`--gait FILE --out PATH` writes FILE's tables alone to PATH: built with BRAIL_GAIT_RS=PATH
(absolute), the firmware carries that gait instead (firmware/build.rs; `BRAIL_GAIT=FILE
./scripts/cycles` does both).

usage: python3 gaits/to_rust.py [--check | --gait FILE --out PATH]   (from the repository
root; Python 3.11+ for tomllib; rustfmt formats the output as `cargo fmt` would)"""
import subprocess
import sys
import tomllib

GAIT = 'gaits/default.toml'
OUT = 'firmware/src/gait/default_gait.rs'


def tables(g, cfg):
    """The gait's four tables as Rust constants, each behind `cfg` when it is given."""
    f = lambda v: repr(float(v))
    vec = lambda xs: '[' + ', '.join(f(x) for x in xs) + ']'
    rows = lambda ph: '\n'.join(f'    {vec(g[ph][k])},' for k in ('theta2', 'theta3', 'theta4'))
    t = g['touchdown']
    assert g['initial_posture'] == t['posture'], "from_table holds the initial posture at touchdown"
    scalars = [g['takeoff']['kp'], g['takeoff']['kd'], g['flight']['kp'], g['flight']['kd'],
               t['k_p'], t['k_d'], t['epsilon'], g['takeoff_end'], g['touchdown_start']]
    gate = f'{cfg}\n' if cfg else ''
    return f'''/// Takeoff: a_{{j,n}} for j = 2, 3, 4 (rows), n = 0..4.
{gate}const TAKEOFF: [[f64; 5]; 3] = [
{rows('takeoff')}
];
/// Flight.
{gate}const FLIGHT: [[f64; 5]; 3] = [
{rows('flight')}
];
/// K_p, K_d of takeoff and flight; K_P, K_D, ε of the touchdown; takeoff_end, touchdown_start.
{gate}const SCALARS: [f64; 9] = {vec(scalars)};
/// The initial posture, also the touchdown posture θ_bl^d.
{gate}const POSTURE: [f64; 3] = {vec(g['initial_posture'])};
'''


def source(g):
    d = g['design']
    # The design inputs as the doc comment writes them (a minus sign, no trailing zeros).
    num = lambda v: f'{v:g}'.replace('-', '−')
    return f'''//! The product's default jump, `gaits/default.toml` (designed by `brail gait`, docs/gait.md
//! §4), compiled in for the board images, which have no file system. Written by
//! `gaits/to_rust.py`; the host test `the_compiled_in_default_gait_is_the_file`
//! (host-sim/src/gait_file/tests.rs) checks it equals the file exactly. Built with
//! `BRAIL_GAIT_RS` (firmware/build.rs), the tables of another gait file take its place.

use super::{{rows_f32, scalars_f32, Gait}};
use crate::model::Scalar;

{tables(g, '#[cfg(not(brail_gait))]')}
// Another gait file's tables (`gaits/to_rust.py --gait FILE --out PATH`, BRAIL_GAIT_RS=PATH).
#[cfg(brail_gait)]
include!(env!("BRAIL_GAIT_RS"));

impl<S: Scalar> Gait<S> {{
    /// `gaits/default.toml`: C_x = {num(d['cx'])} m/s, C_y = {num(d['cy'])} m/s over {num(d['takeoff_time'])} s, η = {num(d['height'])} m, ζ = {num(d['length'])},
    /// t_f = {num(d['flight_time'])} s, Section VI-A gains.
    pub fn product_default() -> Self {{
        let c = |rows: [[f64; 5]; 3]| rows.map(|r| r.map(S::from_f64));
        Self::from_table(
            [c(TAKEOFF), c(FLIGHT)],
            SCALARS.map(S::from_f64),
            POSTURE.map(S::from_f64),
        )
    }}
}}

/// A gait's inputs in `f32`: the takeoff and flight coefficients, the scalars (gains,
/// ε, the schedule) and the posture, as [`Gait::from_table`] takes them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaitTable {{
    pub rows: [[[f32; 5]; 3]; 2],
    pub scalars: [f32; 9],
    pub posture: [f32; 3],
}}

/// [`Gait::product_default`] as a table converted at compile time (no run-time f64 on the
/// chips).
pub const PRODUCT_DEFAULT_F32: GaitTable = GaitTable {{
    rows: [rows_f32(&TAKEOFF), rows_f32(&FLIGHT)],
    scalars: scalars_f32(&SCALARS),
    posture: [POSTURE[0] as f32, POSTURE[1] as f32, POSTURE[2] as f32],
}};

impl Gait<f32> {{
    /// The gait of a table.
    pub fn from_f32_table(t: &GaitTable) -> Self {{
        Self::from_table(t.rows, t.scalars, t.posture)
    }}

    /// [`Gait::product_default`] in `f32` (equal bit for bit, host-sim's gait-file tests).
    pub fn product_default_f32() -> Self {{
        Self::from_f32_table(&PRODUCT_DEFAULT_F32)
    }}
}}
'''


def formatted(src):
    done = subprocess.run(['rustfmt', '--edition', '2021', '--emit', 'stdout'], input=src,
                          capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f'to_rust.py: rustfmt failed:\n{done.stderr}')
    return done.stdout


def main():
    args = sys.argv[1:]
    if len(args) == 4 and args[0] == '--gait' and args[2] == '--out':
        gait = tomllib.load(open(args[1], 'rb'))
        open(args[3], 'w').write(formatted(f'// {args[1]}, by gaits/to_rust.py.\n' + tables(gait, '')))
        return
    src = formatted(source(tomllib.load(open(GAIT, 'rb'))))
    if sys.argv[1:] == ['--check']:
        if open(OUT).read() != src:
            sys.exit(f'to_rust.py: {OUT} is not what {GAIT} gives; run python3 gaits/to_rust.py')
        print(f'{OUT} is {GAIT}\'s')
    elif sys.argv[1:]:
        sys.exit(__doc__)
    else:
        open(OUT, 'w').write(src)


main()
