//! Everything the BRAIL 2.0 robot runs, as a `no_std` library that builds for the host
//! (tests, simulator, replay) and for the controller boards (`thumbv7m-none-eabi`,
//! `avr-none` for the paper's ATmega128).
//!
//! | module | what |
//! |---|---|
//! | [`model`] | Table I robot: kinematics, stance/flight dynamics (5)–(14), impact (15)–(17), K1..K3 (30) |
//! | [`gait`] | the jump gaits θ_b^d(t), eq. (22), and their gains |
//! | [`control`] | law (20) by the passive row, sampled-loop gains |
//! | [`joints`] | the six RX-64: calibration, sensing (rates from speed and position), torque → wheel commands |
//! | [`observer`] | θ1, θ̇1 from the internal dynamics (36), one RK4 step a period |
//! | [`supervisor`] | phases, faults, the safety envelope, the landing prediction of Theorem 3 |
//! | [`telemetry`] | the fixed 80-byte per-period record and its decoder |
//! | [`io`] | one period's input/output as raw registers; the [`io::ServoInterface`] trait |
//! | [`Firmware`] | the loop: [`Firmware::period`] |
//! | [`app`] | the product loop of the board images: bus start-up, then read → period → write → telemetry |
//! | [`synthetic`] | the bus-free readings of a whole jump, for the ATmega128's cycle measurement and its chip-against-host check |
//!
//! Features: `defmt` derives `defmt::Format` for the public types (for logging on the chip).
//! No allocation, no `unsafe`, no panics on any register value (property-tested).
#![no_std]
#![forbid(unsafe_code)]
// Index loops mirror the subscripts of the equations they implement.
#![allow(clippy::needless_range_loop)]
// `!(x > 0.0)` is meant: it is true for NaN, which must take the safe branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod app;
pub mod bus;
pub mod control;
mod firmware;
pub mod gait;
pub mod io;
pub mod joints;
pub mod model;
pub mod observer;
pub mod supervisor;
pub mod synthetic;
pub mod telemetry;

pub use firmware::{Firmware, FirmwareConfig};
