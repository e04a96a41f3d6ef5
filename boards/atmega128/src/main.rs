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

mod board;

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
    }
}

#[cfg(feature = "synthetic")]
#[no_mangle]
pub extern "C" fn main() -> ! {
    use brail_firmware::app::TickSource;
    use brail_firmware::io::{Command, PeriodInput, ServoFeedback, ServoReadings};
    board::init();
    let clock = board::TickClock::new();
    let mut fw = app::product_firmware();
    let posture = fw.gait().initial_posture;
    let mut time_us = 0u32;
    let mut k = 0u16;
    loop {
        let overran = clock.wait_tick();
        time_us = time_us.wrapping_add(10_000);
        k = k.wrapping_add(1);
        // The gait's initial posture as each servo reports it (the left-leg servos are
        // mirrored: position, speed and load directions flip), with a one-tick dither and
        // small speed/load readings, so that StandUp reaches Ready and the jump runs through
        // takeoff, flight and touchdown instead of faulting on leg disagreement.
        let feedback = core::array::from_fn(|i| {
            let cal = &fw.config.calibration[i];
            let direction = |cw: bool| if cw { 1024 } else { 0 };
            Some(ServoFeedback {
                present_position: cal.position_register(posture[cal.joint.index()]) + (k & 1),
                present_speed: (k % 4) | direction(cal.sign < 0),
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
                300 => Command::Jump,
                _ => Command::None,
            },
        };
        board::timing_pin(true);
        let out = fw.period(&input);
        board::timing_pin(false);
        for b in out
            .actuator
            .moving_speed
            .iter()
            .flat_map(|v| v.to_le_bytes())
        {
            while !board::telemetry_try_write(b) {}
        }
        if overran {
            board::telemetry_try_write(0xEE);
        }
    }
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    board::halt()
}
