//! BRAIL firmware on the STM32F103 at 72 MHz (ROBOTIS OpenCM9.04 / CM-530 class): the
//! product loop of `brail_firmware::app`, as on the ATmega128.
//!
//! Power-up: the bus master's start-up sequence over USART1 (find, configure and verify the
//! six RX-64, docs/bus.md); a refusal sends the refusal marker and the servo's ID on the
//! telemetry USART and halts with the bus released. Then every TIM2 tick (10 ms): the six
//! READs, `Firmware::period` with the timing pin (PB12) high for exactly that compute part,
//! the SYNC_WRITE of Moving Speed, and the period's 80-byte telemetry record. Pins, clocks and
//! registers: src/board.rs; building and flashing: docs/firmware.md §10.
//!
//! With the `qemu` feature: the same loop and USART code on QEMU's `stm32vldiscovery`
//! machine, the clock, the direction line and the timing pin replaced by what QEMU can run
//! in lockstep with the simulated robot (src/qemu.rs).
#![no_std]
#![no_main]

mod board;
#[cfg(feature = "qemu")]
mod qemu;

#[cfg(all(feature = "qemu", feature = "cm530"))]
compile_error!("the `qemu` variant uses the OpenCM9.04's USARTs (USART3 carries its events)");

use brail_firmware::app;
use brail_firmware::bus::{BusConfig, BusMaster};
use cortex_m_rt::entry;
#[cfg(feature = "defmt")]
use defmt_rtt as _;

#[cfg(not(feature = "qemu"))]
#[entry]
fn main() -> ! {
    board::init();
    #[cfg(feature = "defmt")]
    defmt::info!("BRAIL on the STM32F103: 72 MHz, bus on USART1 at 1 Mbit/s");
    let clock = board::TickClock::new();
    let mut bus = BusMaster::new(
        board::BusUart,
        board::DirectionPin,
        &clock,
        BusConfig::default(),
    );
    let mut hooks = board::Hooks { clock: &clock };
    let refusal = app::run(&mut bus, &mut hooks);
    #[cfg(feature = "defmt")]
    defmt::error!("start-up refused by servo {}", refusal.id);
    let _ = refusal;
    board::halt()
}

#[cfg(feature = "qemu")]
#[entry]
fn main() -> ! {
    use core::cell::Cell;
    qemu::init();
    qemu::paint_stack();
    let clock = qemu::TickClock::start(qemu::calibrate());
    let (sent, incoming) = (Cell::new(0u8), Cell::new(0u8));
    let uart = qemu::BusUart {
        sent: &sent,
        incoming: &incoming,
    };
    let de = qemu::DirectionPin {
        sent: &sent,
        incoming: &incoming,
        clock: &clock,
        raised_at: 0,
    };
    let mut bus = BusMaster::new(uart, de, &clock, BusConfig::default());
    // Returns only if start-up refused (the marker and the servo's ID went out first).
    let _refusal = app::run(
        &mut bus,
        &mut qemu::Hooks {
            clock: &clock,
            start: 0,
        },
    );
    board::halt()
}

/// The tick only ends the WFI of `qemu::TickClock::wait_tick`; the work is done there.
#[cfg(feature = "qemu")]
#[cortex_m_rt::exception]
fn SysTick() {}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    board::halt()
}
