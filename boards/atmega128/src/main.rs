//! BRAIL firmware on the ATmega128 (CM-2/CM-5 class), 16 MHz: the product loop.
//!
//! Power-up: the bus master's start-up sequence over USART0 (find, configure and verify the
//! six RX-64, docs/bus.md); a refusal halts with the bus released. Then every Timer1 tick
//! (10 ms): the six READs, `Firmware::period` with the timing pin (PB5) high for exactly that
//! compute part (feedback decoded → commands encoded), the SYNC_WRITE of Moving Speed, and
//! the period's 80-byte telemetry record on USART1. Operator commands follow a fixed
//! schedule (`io::JumpOperator`, in `brail_firmware::app`): StandUp at the first period, Jump once Ready.
//!
//! With the `synthetic` feature the image instead runs the loop on a synthetic servo image
//! without a bus (the cycle measurements of `tools/simavr/cycles.c`).
#![no_std]
#![no_main]
// The bus's RX Complete interrupt (board.rs).
#![feature(abi_avr_interrupt)]
// The float and memory routines in assembly (routines.rs).
#![feature(asm_experimental_arch)]

mod board;
mod routines;

use brail_firmware::app;
#[cfg(not(feature = "synthetic"))]
use brail_firmware::bus::{BusConfig, BusMaster};

#[cfg(not(feature = "synthetic"))]
#[no_mangle]
pub extern "C" fn main() -> ! {
    board::init();
    let clock = board::TickClock::new();
    let mut bus = BusMaster::new(
        board::BusUart,
        board::DirectionPin,
        &clock,
        BusConfig::default(),
    );
    // Returns only if start-up refused (the marker and the servo's ID went out first).
    let _refusal = app::run_with(&mut bus, &mut board::Hooks { clock: &clock }, configure);
    board::halt()
}

/// The product configuration as it is; with `measure-paths`, OVERRUN only past 10 periods,
/// so that a chip that cannot keep 10 ms still runs the whole jump's code paths (takeoff with
/// the heel up, the liftoff test, flight, the impacts) for their stack and cycles, at its own
/// pace. Not an image to fly.
#[cfg(not(feature = "synthetic"))]
fn configure(_config: &mut brail_firmware::FirmwareConfig) {
    #[cfg(feature = "measure-paths")]
    {
        _config.supervisor.overrun_factor = 10.0;
        // At the chip's pace (≈ 14 ms periods) the takeoff leaves the joint envelope; wide
        // open, the jump goes on into the flight, the impacts and the landing's paths.
        _config.supervisor.envelope = brail_firmware::supervisor::Envelope {
            lower: [-4.0; 3],
            upper: [4.0; 3],
        };
    }
}

#[cfg(feature = "synthetic")]
#[no_mangle]
pub extern "C" fn main() -> ! {
    use brail_firmware::app::TickSource;
    use brail_firmware::io::{Command, PeriodInput, ServoFeedback, ServoReadings};
    use brail_protocol::units;
    board::init();
    let clock = board::TickClock::new();
    let mut fw = app::product_firmware();
    let mut time_us = 0u32;
    let mut k = 0u16;
    loop {
        // An overrun shows in the cycles themselves (tools/simavr/cycles.c).
        let _ = clock.wait_tick();
        time_us = time_us.wrapping_add(10_000);
        k = k.wrapping_add(1);
        // The joints on the gait (`synthetic_joints`) as each servo reports them (the
        // left-leg servos are mirrored: position, speed and load directions flip), with a
        // one-tick dither and small load readings, so that StandUp reaches Ready and the jump
        // runs through takeoff (the heel lifts in the observer), the liftoff, flight and
        // touchdown instead of faulting on leg disagreement.
        let (theta, rate) = synthetic_joints(fw.gait(), k);
        let feedback = core::array::from_fn(|i| {
            let cal = &fw.config.calibration[i];
            let j = cal.joint.index();
            let direction = |cw: bool| if cw { 1024 } else { 0 };
            Some(ServoFeedback {
                present_position: cal.position_register(theta[j]) + (k & 1),
                present_speed: units::rad_s_to_present_speed(cal.to_joint(rate[j])),
                present_load: (k % 100) | direction(cal.sign > 0),
            })
        });
        let input = PeriodInput {
            time_us,
            servos: ServoReadings {
                feedback,
                voltage: [Some(180); 6],
            },
            command: match k {
                2 => Command::StandUp,
                JUMP_PERIOD => Command::Jump,
                _ => Command::None,
            },
        };
        board::timing_pin(true);
        let out = fw.period(&input);
        board::timing_pin(false);
        // The whole record, as the product sends it: two builds that must compute the same
        // (a float routine replaced, a refactoring) are compared on these bytes
        // (tools/simavr/cycles.c, TELEMETRY=FILE).
        board::telemetry_write(&out.telemetry.to_bytes());
    }
}

/// The synthetic image's jump command period.
#[cfg(feature = "synthetic")]
const JUMP_PERIOD: u16 = 300;

/// The joints of the synthetic feedback at period `k`: the initial posture at rest up to
/// [`JUMP_PERIOD`] (the Jump is accepted only at rest on it), after it the takeoff gait, then
/// the flight gait, then the touchdown posture, each at the gait time (θ_b, θ̇_b), which the
/// firmware counts from the Jump's period. The shape follows the gait exactly, so the
/// observer's heel lifts and its liftoff test finds the liftoff as in a jump.
#[cfg(feature = "synthetic")]
fn synthetic_joints(g: &brail_firmware::gait::Gait<f32>, k: u16) -> ([f32; 3], [f32; 3]) {
    if k <= JUMP_PERIOD {
        return (g.initial_posture, [0.0; 3]);
    }
    let t = (k - JUMP_PERIOD) as f32 * 0.01;
    if t < g.takeoff_end {
        g.takeoff.position_and_rate(t)
    } else if t < g.touchdown_start {
        g.flight.position_and_rate(t - g.takeoff_end)
    } else {
        (g.touchdown.start().theta, [0.0; 3])
    }
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    board::halt()
}
