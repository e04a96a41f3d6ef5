//! Cortex-M3 board layer: the only module with `unsafe` and chip registers.
//!
//! Two variants, one table each (docs/firmware.md):
//! - `qemu` (default): QEMU's `lm3s6965evb` machine, used for MCU-in-the-loop and instruction
//!   counts. QEMU connects the three PL011 UARTs (ARM PL011 TRM, DDI 0183; LM3S6965 data
//!   sheet, memory map) to its `-serial` options in order:
//!
//!   | UART | base | use |
//!   |---|---|---|
//!   | UART0 | 0x4000_C000 | the servo bus (`brail serve`'s pty) |
//!   | UART1 | 0x4000_D000 | telemetry records |
//!   | UART2 | 0x4000_E000 | the bus-direction line: events to the MCU-in-the-loop bridge |
//!
//!   QEMU's UARTs have no wire time and the machine no RS-485 transceiver, so the direction
//!   pin is a line to the bridge: dropping it sends [`EVENT_BURST`] (bytes sent, emulated
//!   time) on UART2 and waits for the bridge's go-ahead byte, by which time the servos'
//!   answer is on its way into UART0. [`EVENT_COMPUTE`] reports the instructions of each
//!   period's compute part.
//! - STM32F103 (CM-530 / OpenCM9.04): USART1 (PA9 TX, PA10 RX) at 1 Mbps with a direction
//!   pin; see docs/firmware.md for the board pin tables and flashing.
//!
//! The clock is SysTick on the core clock. Under `-icount shift=0` one instruction is 1 ns of
//! QEMU's virtual time and SysTick counts `calibrate()` ticks per 1e6 instructions (12 500
//! measured, i.e. 12.5 MHz), so the 10 ms period is that many ticks × 10.

use brail_firmware::app::{TickCount, TickSource};
use core::cell::Cell;

/// PL011 registers (DDI 0183): data, flags. UARTn base = UART0 + n × 0x1000.
const UART0: usize = 0x4000_C000;
const UART1: usize = 0x4000_D000;
const UART2: usize = 0x4000_E000;
const DR: usize = 0x000;
const FR: usize = 0x018;
const LCR_H: usize = 0x02C;
const CR: usize = 0x030;
/// LCR_H: 8 data bits (WLEN = 0b11), FIFOs enabled (FEN; off at reset, a 1-byte holding
/// register then). CR: UART, transmitter and receiver enabled.
const LCR_H_8N1_FIFO: u32 = 0b0111_0000;
const CR_ENABLE: u32 = (1 << 9) | (1 << 8) | 1;
/// FR bits: transmit FIFO full, receive FIFO empty, busy.
const FR_TXFF: u32 = 1 << 5;
const FR_RXFE: u32 = 1 << 4;
const FR_BUSY: u32 = 1 << 3;

/// SysTick (ARMv7-M ARM B3.3): control and status, reload, current value.
const SYST_CSR: usize = 0xE000_E010;
const SYST_RVR: usize = 0xE000_E014;
const SYST_CVR: usize = 0xE000_E018;
/// CSR bits: COUNTFLAG (set at each wrap, cleared by reading CSR), clock source = core,
/// enable.
const CSR_COUNTFLAG: u32 = 1 << 16;
const CSR_CORE: u32 = 0b100;
const CSR_CORE_ENABLE: u32 = 0b101;
/// TICKINT: the wrap also raises the SysTick exception, which ends a WFI.
const CSR_TICKINT: u32 = 0b010;
/// SysTick's counter is 24 bits wide.
const SYST_MAX: u32 = 0x00FF_FFFF;

/// UART2 event: the master dropped the direction pin after `n: u8` bytes, at `t: u32` µs
/// (little-endian) of the firmware's clock.
pub const EVENT_BURST: u8 = 0xDE;
/// UART2 event: the compute part of a period took `n: u32` instructions (little-endian).
pub const EVENT_COMPUTE: u8 = 0xC0;
/// UART2 event: the stack's high-water mark so far, `n: u32` bytes below the initial SP
/// (little-endian); [`STACK_WINDOW`] means at least that (the paint is all gone).
pub const EVENT_STACK: u8 = 0x5C;

/// The bytes below the initial SP that [`paint_stack`] fills: the measured range of the
/// stack (the STM32F103CB has 20 KB of RAM; the ATmega128 build's peak is ≈ 3.4 KB).
pub const STACK_WINDOW: usize = 8 * 1024;
/// The paint: a word the firmware is unlikely to leave in a frame.
const PAINT: u32 = 0xC5AC_CE55;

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
    // SAFETY: a memory-mapped PL011 or SysTick register of the table above; single-threaded,
    // no interrupts.
    unsafe { (addr as *const u32).read_volatile() }
}

#[inline(always)]
fn write(addr: usize, v: u32) {
    // SAFETY: as in `read`.
    unsafe { (addr as *mut u32).write_volatile(v) }
}

fn uart_write(base: usize, b: u8) {
    while read(base + FR) & FR_TXFF != 0 {}
    write(base + DR, b as u32);
}

fn uart_read(base: usize) -> Option<u8> {
    if read(base + FR) & FR_RXFE != 0 {
        return None;
    }
    // Error bits 8..=11 are dropped: a byte with a line error goes on as received and the
    // packet checksum rejects it.
    Some(read(base + DR) as u8)
}

/// The three UARTs as 8N1 with FIFOs (QEMU ignores the baud rate).
pub fn init() {
    for base in [UART0, UART1, UART2] {
        write(base + LCR_H, LCR_H_8N1_FIFO);
        write(base + CR, CR_ENABLE);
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

/// Stops SysTick, keeping its count: QEMU's UART has no wire time, so the waits for the
/// bridge (host time, which would otherwise pass as virtual time) are taken with the clock
/// held, and the firmware sees only the wire times the bridge reports.
fn hold_clock() {
    write(SYST_CSR, CSR_CORE | CSR_TICKINT);
}

fn release_clock() {
    write(SYST_CSR, CSR_CORE_ENABLE | CSR_TICKINT);
}

/// The 100 Hz tick and a microsecond clock on SysTick, without interrupts: COUNTFLAG is
/// polled and counted wherever the time is read (start-up spans many periods).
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
        // source change on the old source (the unconnected reference clock) and stops it.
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

/// UART0 as the bus master's UART.
pub struct BusUart<'a> {
    /// Bytes written since the direction pin was last dropped (shared with [`DirectionPin`]).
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
        let Some(slot) = buf.first_mut() else {
            return Ok(0);
        };
        loop {
            if let Some(b) = uart_read(UART0) {
                *slot = b;
                self.incoming.set(self.incoming.get().saturating_sub(1));
                return Ok(1);
            }
        }
    }
}

impl embedded_io::ReadReady for BusUart<'_> {
    /// While announced reply bytes are still on their way through QEMU (its UART FIFO holds
    /// 16, a reply may be longer), waits for them with the clock held.
    fn read_ready(&mut self) -> Result<bool, Self::Error> {
        let empty = || read(UART0 + FR) & FR_RXFE != 0;
        if empty() && self.incoming.get() > 0 {
            hold_clock();
            while empty() {}
            release_clock();
        }
        Ok(!empty())
    }
}

impl embedded_io::Write for BusUart<'_> {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Self::Error> {
        for &b in buf {
            uart_write(UART0, b);
            self.sent.set(self.sent.get().saturating_add(1));
        }
        Ok(buf.len())
    }

    /// Returns once the last byte has left the UART (FR.BUSY clear).
    fn flush(&mut self) -> Result<(), Self::Error> {
        while read(UART0 + FR) & FR_BUSY != 0 {}
        Ok(())
    }
}

/// One byte on the wire: 10 bit times at the bus's 1 Mbit/s (8N1), µs.
const BYTE_US: u32 = 10;

/// The direction line to the MCU-in-the-loop bridge (see the module docs). It also stands in
/// for the wire time QEMU's UART does not have: the pin drops once the bytes would be out
/// (10 µs each), and returns once the bridge says the servos' answer would be complete.
pub struct DirectionPin<'a> {
    pub sent: &'a Cell<u8>,
    pub incoming: &'a Cell<u8>,
    pub clock: &'a TickClock,
    /// When the pin went high, µs.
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
        let [a, b, c, d] = dropped.to_le_bytes();
        for byte in [EVENT_BURST, n, a, b, c, d] {
            uart_write(UART2, byte);
        }
        let mut go = [0u8; 6];
        hold_clock();
        for slot in go.iter_mut() {
            *slot = loop {
                if let Some(b) = uart_read(UART2) {
                    break b;
                }
            };
        }
        release_clock();
        let [_, a, b, c, d, m] = go;
        self.incoming.set(m);
        self.wait_until(u32::from_le_bytes([a, b, c, d]));
        Ok(())
    }
}

/// UART1: the period's telemetry record.
pub fn telemetry_write(bytes: &[u8]) {
    for &b in bytes {
        uart_write(UART1, b);
    }
}

/// UART2: the instructions of one period's compute part.
pub fn report_compute(instructions: u32) {
    uart_write(UART2, EVENT_COMPUTE);
    for b in instructions.to_le_bytes() {
        uart_write(UART2, b);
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
        // statics (the lm3s6965 has 64 KB of RAM, the image 0 B of statics); no interrupt is
        // enabled yet.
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

/// UART2: the stack's high-water mark ([`stack_peak`]).
pub fn report_stack(bytes: u32) {
    uart_write(UART2, EVENT_STACK);
    for b in bytes.to_le_bytes() {
        uart_write(UART2, b);
    }
}
