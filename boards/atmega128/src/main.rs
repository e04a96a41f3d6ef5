//! BRAIL firmware on the ATmega128 (CM-2/CM-5 class), 16 MHz: the product loop.
//!
//! Power-up: the bus master's start-up sequence over USART0 (find, configure and verify the
//! six RX-64, docs/bus.md); a refusal halts with the bus released. Then every Timer1 tick
//! (10 ms): the six READs, `Firmware::period` with the timing pin (PB5) high for exactly that
//! compute part (feedback decoded → commands encoded), the SYNC_WRITE of Moving Speed, and
//! the period's 80-byte telemetry record on USART1. Operator commands follow a fixed
//! schedule (`io::JumpOperator`, in `brail_firmware::app`): StandUp at the first period, Jump once Ready;
//! with the `stand` feature, StandUp only (the robot holds its posture: a bench image, and
//! the standing periods' timing in the loop, hil-tests mcu.rs).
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
    let hooks = &mut board::Hooks { clock: &clock };
    let _refusal = app::run_with(
        &mut bus,
        hooks,
        board::startup_tables,
        configure,
        operator(),
    );
    board::halt()
}

/// The jump's operator; with `stand`, one that only stands up.
#[cfg(not(feature = "synthetic"))]
fn operator() -> brail_firmware::io::JumpOperator {
    if cfg!(feature = "stand") {
        brail_firmware::io::JumpOperator::standing()
    } else {
        brail_firmware::io::JumpOperator::default()
    }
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
    use brail_firmware::synthetic;
    board::init();
    let clock = board::TickClock::new();
    let mut fw = app::product_firmware_with(board::startup_tables, |_| {});
    let mut k = 0u16;
    loop {
        // An overrun shows in the cycles themselves (tools/simavr/cycles.c).
        let _ = clock.wait_tick();
        k = k.wrapping_add(1);
        // A whole jump's readings without the bus (`brail_firmware::synthetic`).
        let input = synthetic::input(&fw, k);
        board::timing_pin(true);
        // No bus: the compute part ends where the product's SYNC_WRITE would begin.
        let out = fw.period_sending(&input, |_| {
            board::timing_pin(false);
            board::prediction_pin(true);
        });
        board::prediction_pin(false);
        // The whole record, as the product sends it, and its fields' f32 bits: compared byte
        // for byte with the host build's (hil-tests/tests/avr_synthetic.rs) and between two
        // builds that must compute the same (tools/simavr/cycles.c, TELEMETRY=FILE).
        board::telemetry_write(&out.telemetry.to_bytes());
        board::telemetry_write(&synthetic::exact(&out.telemetry));
    }
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    board::halt()
}
