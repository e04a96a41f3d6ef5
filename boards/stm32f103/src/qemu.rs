//! The `qemu` variant: this board's USART code on QEMU's `stm32vldiscovery` machine
//! (STM32F100RB: a Cortex-M3, the STM32 USARTs at the F103's addresses, 128 KB flash, 8 KB RAM),
//! for the MCU-in-the-loop and the instruction counts (docs/firmware.md §11).
//!
//! QEMU 7.2 models the USARTs there but not the RCC, the timers or the GPIO (reads give 0,
//! writes are dropped: `-d unimp`), so this variant replaces what depends on them:
//!
//! | product | here | why |
//! |---|---|---|
//! | HSE × 9 PLL set-up (`board::clocks`) | skipped | it waits on RCC_CR HSERDY, which never reads 1 |
//! | TIM2 update flag, 100 Hz | SysTick on the core clock, calibrated in instructions | TIM2 is not modelled |
//! | direction pin PB5 | a line to the MCU-in-the-loop bridge on USART3 | no GPIO, and QEMU's USART has no wire time |
//! | timing pin PB12 | the compute part's instructions, reported on USART3 | no GPIO |
//! | prediction pin PB13 | the prediction's instructions, reported on USART3 | no GPIO |
//!
//! The USARTs are the product's own code (`board::usart_init`, `write_byte`, `receive`,
//! TXE/TC/RXNE): QEMU connects USART1 (the servo bus, `brail serve`'s pty), USART2 (telemetry)
//! and USART3 (events) to its `-serial` options in that order.
//!
//! Lockstep: dropping the direction line sends [`EVENT_BURST`] (bytes sent, emulated time) on
//! USART3 and waits, the clock held, for the bridge's go-ahead, by which time the servos'
//! answer is on its way into USART1. Under `-icount shift=0` one instruction is 1 ns of
//! QEMU's virtual time, and SysTick counts `calibrate()` ticks per 10⁶ instructions.

use crate::board;
use brail_firmware::app::{TickCount, TickSource};
use core::cell::Cell;
use stm32f1::stm32f103 as pac;

/// USART3 (RM0008 §3.3 memory map, 0x4000_4800): the events to the bridge.
const EVENTS: *const pac::usart1::RegisterBlock = pac::USART3::PTR;

/// Event: the master dropped the direction line after `n: u8` bytes, at `t: u32` µs
/// (little-endian) of the firmware's clock.
pub const EVENT_BURST: u8 = 0xDE;
/// Event: the compute part of a period took `n: u32` instructions (little-endian).
pub const EVENT_COMPUTE: u8 = 0xC0;
/// Event: the prediction after the period's SYNC_WRITE took `n: u32` instructions.
pub const EVENT_PREDICTION: u8 = 0xC1;
/// Event: the stack's high-water mark so far, `n: u32` bytes below the initial SP
/// (little-endian); [`STACK_WINDOW`] means at least that (the paint is all gone).
pub const EVENT_STACK: u8 = 0x5C;
/// The bytes below the initial SP that [`paint_stack`] fills: the measured range of the
/// stack, 7 of the machine's 8 KB (the image has no statics; the OpenCM9.04 has 20 KB).
pub const STACK_WINDOW: usize = 7 * 1024;
/// The paint: a word the firmware is unlikely to leave in a frame.
const PAINT: u32 = 0xC5AC_CE55;

/// SysTick (ARMv7-M ARM B3.3): control and status, reload, current value.
const SYST_CSR: usize = 0xE000_E010;
const SYST_RVR: usize = 0xE000_E014;
const SYST_CVR: usize = 0xE000_E018;
/// CSR bits: COUNTFLAG (set at each wrap, cleared by reading CSR), clock source = core,
/// enable; TICKINT: the wrap also raises the SysTick exception, which ends a WFI.
const CSR_COUNTFLAG: u32 = 1 << 16;
const CSR_CORE: u32 = 0b100;
const CSR_CORE_ENABLE: u32 = 0b101;
const CSR_TICKINT: u32 = 0b010;
/// SysTick's counter is 24 bits wide.
const SYST_MAX: u32 = 0x00FF_FFFF;

extern "C" {
    /// The initial SP (cortex-m-rt's link.x: the top of RAM).
    static _stack_start: u32;
}

fn stack_top() -> usize {
    // Only the symbol's address is taken (no read): safe.
    core::ptr::addr_of!(_stack_start) as usize
}

#[inline(always)]
fn read(addr: usize) -> u32 {
    // SAFETY: a SysTick register of the table above; single-threaded, the only interrupt is
    // SysTick's, whose handler is empty.
    unsafe { (addr as *const u32).read_volatile() }
}

#[inline(always)]
fn write(addr: usize, v: u32) {
    // SAFETY: as in `read`.
    unsafe { (addr as *mut u32).write_volatile(v) }
}

/// The product's pins and USARTs (QEMU drops the GPIO and AFIO writes) and USART3 for the
/// events; no clock set-up and no TIM2 (see the module table).
pub fn init() {
    board::init_without_clocks();
    board::usart_init(EVENTS, 0);
}

fn event(kind: u8, value: u32) {
    board::write_byte(EVENTS, kind);
    for b in value.to_le_bytes() {
        board::write_byte(EVENTS, b);
    }
}

fn event_byte() -> u8 {
    loop {
        // The bridge's bytes carry no line errors (QEMU has no wire).
        if let Some((b, _)) = board::receive(EVENTS) {
            return b;
        }
    }
}

/// SysTick ticks elapsed over 1,000,000 instructions of a known loop (2 per iteration).
pub fn calibrate() -> u32 {
    write(SYST_CSR, CSR_CORE); // the clock source first (see `TickClock::start`)
    write(SYST_RVR, SYST_MAX);
    write(SYST_CVR, 0);
    write(SYST_CSR, CSR_CORE_ENABLE);
    let start = read(SYST_CVR);
    // SAFETY: a register-only countdown loop; clobbers only the named register.
    unsafe {
        core::arch::asm!(
            "2:",
            "subs {n}, #1",
            "bne 2b",
            n = inout(reg) 500_000u32 => _,
            options(nomem, nostack),
        );
    }
    let end = read(SYST_CVR);
    start.wrapping_sub(end) & SYST_MAX
}

/// Stops SysTick, keeping its count: QEMU's USART has no wire time, so the waits for the
/// bridge (host time, which would otherwise pass as virtual time) are taken with the clock
/// held, and the firmware sees only the wire times the bridge reports.
fn hold_clock() {
    write(SYST_CSR, CSR_CORE | CSR_TICKINT);
}

fn release_clock() {
    write(SYST_CSR, CSR_CORE_ENABLE | CSR_TICKINT);
}

/// The 100 Hz tick and a microsecond clock on SysTick: COUNTFLAG is polled and counted
/// wherever the time is read (start-up spans many periods), as the product's TIM2 flag is.
pub struct TickClock {
    count: TickCount,
    /// SysTick ticks per millisecond.
    per_ms: u32,
    reload: u32,
}

impl TickClock {
    /// Starts SysTick with a 10 ms period of `per_ms` ticks per millisecond.
    pub fn start(per_ms: u32) -> Self {
        let reload = (per_ms.max(1) * 10).min(SYST_MAX + 1) - 1;
        // Stopped, but on the core clock: QEMU starts a SysTick enabled together with a clock
        // source change on the old source and stops it.
        write(SYST_CSR, CSR_CORE);
        write(SYST_RVR, reload);
        write(SYST_CVR, 0);
        write(SYST_CSR, CSR_CORE_ENABLE | CSR_TICKINT);
        TickClock {
            count: TickCount::new(),
            per_ms: per_ms.max(1),
            reload,
        }
    }

    /// SysTick ticks since start (wrapping): periods × (reload + 1) + the count within.
    pub fn now_ticks(&self) -> u32 {
        self.poll();
        loop {
            let within = self.reload - read(SYST_CVR).min(self.reload);
            // A wrap between the two reads pairs the old period count with the new counter:
            // read again then.
            if !self.poll() {
                return self
                    .count
                    .ticks()
                    .wrapping_mul(self.reload + 1)
                    .wrapping_add(within);
            }
        }
    }

    /// Instructions in `ticks` SysTick ticks (1 ns each under `-icount shift=0`).
    pub fn instructions(&self, ticks: u32) -> u32 {
        (ticks as u64 * 1_000_000 / self.per_ms as u64) as u32
    }
}

impl TickSource for TickClock {
    fn count(&self) -> &TickCount {
        &self.count
    }

    /// Counts a wrap if one is flagged; true if it did.
    fn poll(&self) -> bool {
        let wrapped = read(SYST_CSR) & CSR_COUNTFLAG != 0;
        if wrapped {
            self.count.tick();
        }
        wrapped
    }

    /// Sleeps (WFI) until the next tick; true if more than one passed since the last call.
    /// Under QEMU's `-icount sleep=off` the sleep costs no host time: the virtual clock
    /// jumps to the tick.
    fn wait_tick(&self) -> bool {
        self.count.wait(|| {
            // Masked, so a wrap between the check and the WFI still wakes it (a pending
            // exception ends WFI even while masked); the empty handler runs on unmasking.
            cortex_m::interrupt::disable();
            if !self.poll() {
                cortex_m::asm::wfi();
            }
            // SAFETY: the only interrupt is the SysTick exception, whose handler is empty.
            unsafe { cortex_m::interrupt::enable() };
        })
    }
}

impl brail_firmware::bus::Clock for TickClock {
    fn now_us(&self) -> u32 {
        let t = self.now_ticks() as u64;
        (t * 1000 / self.per_ms as u64) as u32
    }
}

/// USART1 as the bus master's UART: the product's byte code, and the count of the bytes sent
/// and announced that the lockstep needs.
pub struct BusUart<'a> {
    /// Bytes written since the direction line was last dropped (shared with
    /// [`DirectionPin`]).
    pub sent: &'a Cell<u8>,
    /// Reply bytes the bridge announced and not yet read (shared with [`DirectionPin`]).
    pub incoming: &'a Cell<u8>,
}

impl embedded_io::ErrorType for BusUart<'_> {
    type Error = core::convert::Infallible;
}

impl embedded_io::Read for BusUart<'_> {
    /// One byte per call, blocking until it arrives (the master asks `read_ready` first).
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Self::Error> {
        let n = embedded_io::Read::read(&mut board::BusUart, buf)?;
        self.incoming
            .set(self.incoming.get().saturating_sub(n as u8));
        Ok(n)
    }
}

impl embedded_io::ReadReady for BusUart<'_> {
    /// While announced reply bytes are still on their way through QEMU (its USART holds one
    /// byte, a reply is up to 14), waits for the next with the clock held. The hold is taken
    /// whether or not the byte is there yet: each stop and start of SysTick drops part of a
    /// tick in QEMU, so holding only for a late byte would let the host's timing into the
    /// firmware's clock (two runs then drifted apart by microseconds, and once a tick).
    fn read_ready(&mut self) -> Result<bool, Self::Error> {
        let ready = || embedded_io::ReadReady::read_ready(&mut board::BusUart).unwrap_or(false);
        if self.incoming.get() > 0 {
            hold_clock();
            while !ready() {}
            release_clock();
        }
        Ok(ready())
    }
}

impl embedded_io::Write for BusUart<'_> {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Self::Error> {
        let n = embedded_io::Write::write(&mut board::BusUart, buf)?;
        self.sent.set(self.sent.get().saturating_add(n as u8));
        Ok(n)
    }

    /// The product's: returns once TC says the last byte is out.
    fn flush(&mut self) -> Result<(), Self::Error> {
        embedded_io::Write::flush(&mut board::BusUart)
    }
}

/// One byte on the wire: 10 bit times at the bus's 1 Mbit/s (8N1), µs.
const BYTE_US: u32 = 10;

/// The direction line to the bridge (see the module docs). It also stands in for the wire
/// time QEMU's USART does not have: the line drops once the bytes would be out (10 µs each),
/// and returns once the bridge says the servos' answer would be complete.
pub struct DirectionPin<'a> {
    pub sent: &'a Cell<u8>,
    pub incoming: &'a Cell<u8>,
    pub clock: &'a TickClock,
    /// When the line went high, µs.
    pub raised_at: u32,
}

impl DirectionPin<'_> {
    fn wait_until(&self, t_us: u32) {
        use brail_firmware::bus::Clock;
        while (self.clock.now_us().wrapping_sub(t_us) as i32) < 0 {}
    }
}

impl embedded_hal::digital::ErrorType for DirectionPin<'_> {
    type Error = core::convert::Infallible;
}

impl embedded_hal::digital::OutputPin for DirectionPin<'_> {
    fn set_high(&mut self) -> Result<(), Self::Error> {
        use brail_firmware::bus::Clock;
        self.sent.set(0);
        self.raised_at = self.clock.now_us();
        Ok(())
    }

    /// Reports the burst and waits, clock held, for the bridge's go-ahead: `G`, the time
    /// (u32 µs, little-endian) at which the answer is complete and its length in bytes.
    fn set_low(&mut self) -> Result<(), Self::Error> {
        let n = self.sent.replace(0);
        if n == 0 {
            return Ok(());
        }
        let dropped = self.raised_at.wrapping_add(n as u32 * BYTE_US);
        self.wait_until(dropped);
        board::write_byte(EVENTS, EVENT_BURST);
        board::write_byte(EVENTS, n);
        for b in dropped.to_le_bytes() {
            board::write_byte(EVENTS, b);
        }
        let mut go = [0u8; 6];
        hold_clock();
        for slot in go.iter_mut() {
            *slot = event_byte();
        }
        release_clock();
        let [_, a, b, c, d, m] = go;
        self.incoming.set(m);
        self.wait_until(u32::from_le_bytes([a, b, c, d]));
        Ok(())
    }
}

/// The product loop's board hooks here: the SysTick tick, the product's telemetry USART, and
/// in place of the timing and prediction pins the instructions between their edges and the
/// stack's high-water mark, reported on USART3.
pub struct Hooks<'a> {
    pub clock: &'a TickClock,
    /// SysTick count when the compute part or the prediction began.
    pub start: u32,
}

impl Hooks<'_> {
    /// A pin's edge: a rise starts the count, a fall reports it as `kind`.
    fn edge(&mut self, high: bool, kind: u8) {
        let now = self.clock.now_ticks();
        if high {
            self.start = now;
        } else {
            event(kind, self.clock.instructions(now.wrapping_sub(self.start)));
            event(EVENT_STACK, stack_peak());
        }
    }
}

impl brail_firmware::app::Board for Hooks<'_> {
    type Ticks = TickClock;
    fn ticks(&self) -> &TickClock {
        self.clock
    }

    fn timing_pin(&mut self, high: bool) {
        self.edge(high, EVENT_COMPUTE);
    }

    fn prediction_pin(&mut self, high: bool) {
        self.edge(high, EVENT_PREDICTION);
    }

    fn telemetry(&mut self, bytes: &[u8]) {
        board::telemetry_write(bytes);
    }
}

/// Fills the [`STACK_WINDOW`] below the initial SP with the paint, up to 128 bytes below the
/// caller's SP (the words above are in use). Called once, before the loop: the stack's peak
/// is then measured, not read from frame sizes (docs/firmware.md §10).
pub fn paint_stack() {
    let limit = cortex_m::register::msp::read() as usize - 128;
    let mut at = stack_top() - STACK_WINDOW;
    while at < limit {
        // SAFETY: below the live stack (128 bytes under this frame's SP) and above the
        // statics (the image has none; the window leaves the machine's lowest 1 KB); no
        // interrupt is enabled yet.
        unsafe { (at as *mut u32).write_volatile(PAINT) };
        at += 4;
    }
}

/// The deepest the stack has been since [`paint_stack`]: bytes from the initial SP down to
/// the lowest word no longer painted ([`STACK_WINDOW`] if even the window's bottom is).
pub fn stack_peak() -> u32 {
    let top = stack_top();
    let mut at = top - STACK_WINDOW;
    // SAFETY: the window is RAM (as in `paint_stack`); reading it has no effect.
    while at < top && unsafe { (at as *const u32).read_volatile() } == PAINT {
        at += 4;
    }
    (top - at.min(top)) as u32
}
