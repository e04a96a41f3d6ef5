//! BRAIL firmware on a Cortex-M3: the product loop, as on the ATmega128 (boards/atmega128).
//!
//! Power-up: SysTick calibration (ticks per 1e6 instructions, the virtual clock under
//! `-icount shift=0`), the bus master's start-up over UART0; a refusal halts. Then every
//! 10 ms tick: the six READs, `Firmware::period` (its SysTick ticks reported as
//! instructions on UART2, the stand-in for the timing pin, and after it the stack's
//! high-water mark), the SYNC_WRITE of Moving Speed,
//! the telemetry record on UART1 (`brail_firmware::app`, shared by every image). StandUp at the
//! first period, Jump once Ready (`io::JumpOperator`).
#![no_std]
#![no_main]

mod board;

use brail_firmware::app;
use brail_firmware::bus::{BusConfig, BusMaster};
use core::cell::Cell;
use cortex_m_rt::{entry, exception};
use panic_halt as _;

#[entry]
fn main() -> ! {
    board::init();
    board::paint_stack();
    let per_ms = board::calibrate();
    let clock = board::TickClock::start(per_ms);
    let sent = Cell::new(0u8);
    let incoming = Cell::new(0u8);
    let uart = board::BusUart {
        sent: &sent,
        incoming: &incoming,
    };
    let de = board::DirectionPin {
        sent: &sent,
        incoming: &incoming,
        clock: &clock,
        raised_at: 0,
    };
    let mut bus = BusMaster::new(uart, de, &clock, BusConfig::default());
    // Returns only if start-up refused (the marker and the servo's ID went out first).
    let _refusal = app::run(
        &mut bus,
        &mut Hooks {
            clock: &clock,
            start: 0,
        },
    );
    loop {
        cortex_m::asm::nop();
    }
}

/// The product loop's board hooks: the SysTick tick, telemetry on UART1, and in place of a
/// timing pin the compute part's SysTick ticks, reported as instructions on UART2.
struct Hooks<'a> {
    clock: &'a board::TickClock,
    /// SysTick count when the compute part began.
    start: u32,
}

impl app::Board for Hooks<'_> {
    type Ticks = board::TickClock;
    fn ticks(&self) -> &board::TickClock {
        self.clock
    }
    fn timing_pin(&mut self, high: bool) {
        let now = self.clock.now_ticks();
        if high {
            self.start = now;
        } else {
            board::report_compute(self.clock.instructions(now.wrapping_sub(self.start)));
            board::report_stack(board::stack_peak());
        }
    }
    fn telemetry(&mut self, bytes: &[u8]) {
        board::telemetry_write(bytes);
    }
}

/// The tick only ends the WFI of `TickClock::wait_tick`; the work is done there.
#[exception]
fn SysTick() {}
