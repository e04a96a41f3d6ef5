//! ATmega128 at 16 MHz (Robotis CM-2/CM-5 class): the only module with `unsafe` and chip
//! registers. Addresses are data-space addresses (I/O address + 0x20 for the low I/O space)
//! from the ATmega128 datasheet (2467, "Register Summary") and avr-libc's iom128.h.
//!
//! | signal | pin | source |
//! |---|---|---|
//! | Dynamixel bus RX / TX | PE0 (RXD0) / PE1 (TXD0) | USART0, datasheet; CM-5 / CM-510 layout |
//! | RS-485 transmit enable | PE2 (high = drive the bus) | ROBOTIS CM-510 `dxl_hal.c` `DIR_TXD` |
//! | RS-485 receive enable | PE3 (high = listen) | same, `DIR_RXD` |
//! | telemetry | PD2 (RXD1) / PD3 (TXD1) | USART1, the CM-5's PC serial port |
//! | compute-time pin | PB5 | our choice: a free pin to scope; check your board |
//! | prediction pin (after the SYNC_WRITE) | PB6 | the same |
//!
//! The CM-2 schematic is not available to us; the CM-5 and CM-510 share this USART0/PORTE
//! layout, and it is kept in this one table.
// The synthetic-feedback image (`--features synthetic`) has no bus: its UART0 half is unused.
#![cfg_attr(feature = "synthetic", allow(dead_code))]

use brail_firmware::app::{StartupTables, TickCount, TickSource, STARTUP_TABLES};

const PORTB: *mut u8 = 0x38 as *mut u8;
const DDRB: *mut u8 = 0x37 as *mut u8;
const PORTE: *mut u8 = 0x23 as *mut u8;
const DDRE: *mut u8 = 0x22 as *mut u8;

const UDR0: *mut u8 = 0x2C as *mut u8;
const UCSR0A: *mut u8 = 0x2B as *mut u8;
const UCSR0B: *mut u8 = 0x2A as *mut u8;
const UBRR0L: *mut u8 = 0x29 as *mut u8;
const UCSR0C: *mut u8 = 0x95 as *mut u8;
const UBRR0H: *mut u8 = 0x90 as *mut u8;
const UDR1: *mut u8 = 0x9C as *mut u8;
const UCSR1A: *mut u8 = 0x9B as *mut u8;
const UCSR1B: *mut u8 = 0x9A as *mut u8;
const UCSR1C: *mut u8 = 0x9D as *mut u8;
const UBRR1L: *mut u8 = 0x99 as *mut u8;
const UBRR1H: *mut u8 = 0x98 as *mut u8;

const TCCR1A: *mut u8 = 0x4F as *mut u8;
const TCCR1B: *mut u8 = 0x4E as *mut u8;
const TCNT1L: *mut u8 = 0x4C as *mut u8;
const TCNT1H: *mut u8 = 0x4D as *mut u8;
const OCR1AL: *mut u8 = 0x4A as *mut u8;
const OCR1AH: *mut u8 = 0x4B as *mut u8;
const TIFR: *mut u8 = 0x56 as *mut u8;
const TIMSK: *mut u8 = 0x57 as *mut u8;
/// Status register (I/O 0x3F): bit 7 enables interrupts.
const SREG: *mut u8 = 0x5F as *mut u8;
const SREG_I: u8 = 1 << 7;

/// UCSRnA bits: transmit complete, data register empty, double speed.
const TXC: u8 = 1 << 6;
const UDRE: u8 = 1 << 5;
const U2X: u8 = 1 << 1;
/// UCSRnB: RX Complete and Data Register Empty Interrupt Enable.
const RXCIE: u8 = 1 << 7;
const UDRIE: u8 = 1 << 5;
/// UCSRnB: receiver and transmitter enable. UCSRnC: 8 data bits (UCSZ1:0 = 3).
const RXEN: u8 = 1 << 4;
const TXEN: u8 = 1 << 3;
const UCSZ_8BIT: u8 = 0b0000_0110;

const TIMING_BIT: u8 = 1 << 5;
const PREDICTION_BIT: u8 = 1 << 6;
const TX_ENABLE: u8 = 1 << 2;
const RX_ENABLE: u8 = 1 << 3;

/// Timer1: CTC mode 4 (WGM12), prescaler 64 → 4 µs per count; OCR1A = 2499 → 10 ms.
const WGM12: u8 = 1 << 3;
const CS_DIV64: u8 = 0b011;
const OCF1A: u8 = 1 << 4;
/// TIMSK: Timer1 Output Compare A Match Interrupt Enable.
const OCIE1A: u8 = 1 << 4;
pub const US_PER_COUNT: u32 = 4;
pub const PERIOD_COUNTS: u16 = 2500;

#[inline(always)]
fn write(reg: *mut u8, v: u8) {
    // SAFETY: `reg` is one of the memory-mapped registers above. The interrupts touch their
    // own state: `__vector_12` the compare-match count, which the loop only reads;
    // `__vector_18` UDR0 and the receive ring, which the loop reads but never writes (UDR0
    // is read in the interrupt alone once it is enabled); `__vector_31` UDR1, the telemetry
    // buffer and UCSR1B, which the loop writes only while that interrupt is disabled.
    unsafe { reg.write_volatile(v) }
}

#[inline(always)]
fn read(reg: *mut u8) -> u8 {
    // SAFETY: as in `write`.
    unsafe { reg.read_volatile() }
}

/// Baud register for U2X = 1: f/(8·baud) − 1 (datasheet Table 74); 1 Mbps → 1, exact.
const fn ubrr_double_speed(baud: u32) -> u16 {
    (16_000_000 / (8 * baud) - 1) as u16
}

pub fn init() {
    write(DDRB, read(DDRB) | TIMING_BIT | PREDICTION_BIT);
    write(DDRE, read(DDRE) | TX_ENABLE | RX_ENABLE);
    listen();
    // The baud registers as constants: computed at run time they linked a 1.1 KB u32 divide.
    const BUS: u16 = ubrr_double_speed(1_000_000);
    const TELEMETRY: u16 = ubrr_double_speed(1_000_000);
    for (ubrrh, ubrrl, a, b, c, v) in [
        (UBRR0H, UBRR0L, UCSR0A, UCSR0B, UCSR0C, BUS),
        (UBRR1H, UBRR1L, UCSR1A, UCSR1B, UCSR1C, TELEMETRY),
    ] {
        // U2X before the baud registers: the rate is the pair, and simavr takes the
        // speed-doubling bit only at a UBRRnL write.
        write(a, U2X);
        write(ubrrh, (v >> 8) as u8);
        write(ubrrl, v as u8);
        write(c, UCSZ_8BIT);
        write(b, RXEN | TXEN);
    }
    // The bus's bytes are taken by the RX Complete interrupt (`__vector_18`).
    write(UCSR0B, RXCIE | RXEN | TXEN);
    write(SREG, read(SREG) | SREG_I);
    write(TCCR1A, 0);
    let top = PERIOD_COUNTS - 1;
    write(OCR1AH, (top >> 8) as u8);
    write(OCR1AL, top as u8);
    write(TIMSK, read(TIMSK) | OCIE1A);
    write(TCCR1B, WGM12 | CS_DIV64);
}

/// Drives the compute-time pin.
#[inline(always)]
pub fn timing_pin(high: bool) {
    port_b_bit(TIMING_BIT, high);
}

/// Drives the prediction pin.
#[inline(always)]
pub fn prediction_pin(high: bool) {
    port_b_bit(PREDICTION_BIT, high);
}

#[inline(always)]
fn port_b_bit(bit: u8, high: bool) {
    let v = read(PORTB);
    write(PORTB, if high { v | bit } else { v & !bit });
}

/// RS-485 transceiver to transmit (PE2 high, PE3 low).
fn drive() {
    write(PORTE, (read(PORTE) & !RX_ENABLE) | TX_ENABLE);
}

/// RS-485 transceiver to receive (PE2 low, PE3 high).
fn listen() {
    write(PORTE, (read(PORTE) & !TX_ENABLE) | RX_ENABLE);
}

/// Timer1's compare matches, counted by its interrupt (`__vector_12`). Polled, the one
/// compare flag lost a tick whenever 20 ms passed without a clock reading (a period that
/// overran past two ticks): the clock went 10 ms back, and an overrun was measured as a short
/// period (docs/firmware.md §10, round 11). A byte, read in one access; it wraps after
/// 2.56 s, and the loop takes the count every period.
static mut TIMER_MATCHES: u8 = 0;

/// Timer1 Compare A match (vector 12, avr-libc's `TIMER1_COMPA_vect`): one 10 ms tick.
#[no_mangle]
pub unsafe extern "avr-interrupt" fn __vector_12() {
    // SAFETY: interrupts do not nest, and this is the only writer of the count.
    unsafe {
        let n = core::ptr::addr_of!(TIMER_MATCHES).read_volatile();
        core::ptr::addr_of_mut!(TIMER_MATCHES).write_volatile(n.wrapping_add(1));
    }
}

fn timer_matches() -> u8 {
    // SAFETY: a one-byte read of a count only the interrupt writes.
    unsafe { core::ptr::addr_of!(TIMER_MATCHES).read_volatile() }
}

/// Timer1's 100 Hz tick and a microsecond clock on it: the interrupt counts the compare
/// matches, and every clock reading takes them into the tick count.
pub struct TickClock {
    count: TickCount,
    /// The interrupt's count when it was last taken.
    taken: core::cell::Cell<u8>,
    /// µs at the last tick taken: kept by `poll`, so that a clock reading adds the counter's
    /// µs without multiplying the tick count (a 32-bit product, ≈ 9 µs a reading with it).
    tick_us: core::cell::Cell<u32>,
}

impl TickClock {
    pub const fn new() -> Self {
        TickClock {
            count: TickCount::new(),
            taken: core::cell::Cell::new(0),
            tick_us: core::cell::Cell::new(0),
        }
    }
}

impl TickSource for TickClock {
    fn count(&self) -> &TickCount {
        &self.count
    }

    /// Counts the compare matches since the last poll.
    fn poll(&self) -> bool {
        let now = timer_matches();
        let new = now.wrapping_sub(self.taken.replace(now));
        for _ in 0..new {
            self.count.tick();
            let period_us = PERIOD_COUNTS as u32 * US_PER_COUNT;
            self.tick_us.set(self.tick_us.get().wrapping_add(period_us));
        }
        new > 0
    }
}

impl brail_firmware::bus::Clock for TickClock {
    /// Ticks × 10 ms (kept as `tick_us`) + Timer1 × 4 µs. A compare match while the counter
    /// is read would pair the old tick count with the new (small) counter: read again then
    /// (its interrupt ran, or its flag is still pending).
    fn now_us(&self) -> u32 {
        loop {
            self.poll();
            // TCNT1L must be read first: it latches TCNT1H (datasheet "Accessing 16-bit
            // Registers").
            let lo = read(TCNT1L) as u32;
            let counts = ((read(TCNT1H) as u32) << 8) | lo;
            if read(TIFR) & OCF1A == 0 && timer_matches() == self.taken.get() {
                return self.tick_us.get().wrapping_add(counts * US_PER_COUNT);
            }
        }
    }
}

/// USART0's received bytes, put there by the RX Complete interrupt. The chip holds two bytes
/// (and a third in the shift register); at 1 Mbit/s a byte comes every 160 cycles and the
/// master's decoding took about twice that, so polled, the replies overran from their fourth
/// byte (tools/simavr/mil.c's count: 138 of 156, docs/firmware.md §11). 32 bytes hold
/// the longest reply the master asks for (25 bytes, a start-up READ) with room.
const RX_RING: usize = 32;
static mut RX_BYTES: [u8; RX_RING] = [0; RX_RING];
/// Next slot the interrupt writes; only the interrupt writes it.
static mut RX_HEAD: u8 = 0;
/// Next slot the loop reads; only the loop writes it.
static mut RX_TAIL: u8 = 0;

/// USART0 RX Complete (vector 18 of the ATmega128's table, avr-libc's `USART0_RX_vect`): the
/// byte into the ring. A byte with a framing or overrun error goes in as received (the packet
/// checksum rejects it); with the ring full it is dropped, and the reply fails its length or
/// checksum the same way.
#[no_mangle]
pub unsafe extern "avr-interrupt" fn __vector_18() {
    // SAFETY: interrupts do not nest (the I bit is clear inside), so this is the only writer
    // of RX_HEAD and of the ring's free slots; the loop reads RX_HEAD with one byte access.
    unsafe {
        let b = UDR0.read_volatile();
        let head = core::ptr::addr_of!(RX_HEAD).read_volatile();
        let next = (head + 1) % RX_RING as u8;
        if next != core::ptr::addr_of!(RX_TAIL).read_volatile() {
            core::ptr::addr_of_mut!(RX_BYTES)
                .cast::<u8>()
                .add(head as usize)
                .write_volatile(b);
            core::ptr::addr_of_mut!(RX_HEAD).write_volatile(next);
        }
    }
}

/// USART0 (bus): the oldest received byte, if any.
fn bus_read() -> Option<u8> {
    // SAFETY: the loop is the only writer of RX_TAIL; a slot between RX_TAIL and RX_HEAD is
    // complete (the interrupt writes the byte before it moves RX_HEAD past it).
    unsafe {
        let tail = core::ptr::addr_of!(RX_TAIL).read_volatile();
        if tail == core::ptr::addr_of!(RX_HEAD).read_volatile() {
            return None;
        }
        let b = core::ptr::addr_of!(RX_BYTES)
            .cast::<u8>()
            .add(tail as usize)
            .read_volatile();
        core::ptr::addr_of_mut!(RX_TAIL).write_volatile((tail + 1) % RX_RING as u8);
        Some(b)
    }
}

/// USART0 (bus): a received byte is waiting.
fn bus_ready() -> bool {
    // SAFETY: one-byte reads of the two indices (see `bus_read`).
    unsafe {
        core::ptr::addr_of!(RX_TAIL).read_volatile() != core::ptr::addr_of!(RX_HEAD).read_volatile()
    }
}

/// USART0: queue one byte (waits for room in the transmit buffer).
fn bus_write(b: u8) {
    while read(UCSR0A) & UDRE == 0 {}
    // Clear TXC (write one) so `bus_flush` sees this byte's stop bit.
    write(UCSR0A, (read(UCSR0A) & U2X) | TXC);
    write(UDR0, b);
}

/// USART0: waits until the last stop bit is on the wire.
fn bus_flush() {
    while read(UCSR0A) & TXC == 0 {}
}

/// USART0 as the bus master's UART, receiving through the interrupt's ring. A byte with a
/// framing or overrun error is passed on as received: the packet checksum rejects it as it
/// would a bit error, and the master counts a corrupt reply instead of latching a hardware
/// fault.
pub struct BusUart;

impl embedded_io::ErrorType for BusUart {
    type Error = core::convert::Infallible;
}

impl embedded_io::Read for BusUart {
    /// The bytes queued, up to `buf.len()` (blocking until one arrives): the master asks
    /// `read_ready` first, and decodes what it gets together.
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Self::Error> {
        let Some((first, rest)) = buf.split_first_mut() else {
            return Ok(0);
        };
        *first = loop {
            if let Some(b) = bus_read() {
                break b;
            }
        };
        let mut n = 1;
        for slot in rest {
            let Some(b) = bus_read() else { break };
            *slot = b;
            n += 1;
        }
        Ok(n)
    }
}

impl embedded_io::ReadReady for BusUart {
    fn read_ready(&mut self) -> Result<bool, Self::Error> {
        Ok(bus_ready())
    }
}

impl embedded_io::Write for BusUart {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Self::Error> {
        for &b in buf {
            bus_write(b);
        }
        Ok(buf.len())
    }

    /// Returns once the last stop bit is out (TXC), so DE may drop right after.
    fn flush(&mut self) -> Result<(), Self::Error> {
        bus_flush();
        Ok(())
    }
}

/// The RS-485 direction pins (PE2 / PE3) as the master's DE pin: high = drive the bus.
pub struct DirectionPin;

impl embedded_hal::digital::ErrorType for DirectionPin {
    type Error = core::convert::Infallible;
}

impl embedded_hal::digital::OutputPin for DirectionPin {
    fn set_high(&mut self) -> Result<(), Self::Error> {
        drive();
        Ok(())
    }

    fn set_low(&mut self) -> Result<(), Self::Error> {
        listen();
        Ok(())
    }
}

/// USART1 (telemetry): non-blocking; false if the transmitter is busy. The synthetic
/// image's records go out this way, between its timed periods (an interrupt's cycles would
/// fall inside them).
#[cfg(feature = "synthetic")]
pub fn telemetry_try_write(b: u8) -> bool {
    if read(UCSR1A) & UDRE == 0 {
        return false;
    }
    write(UDR1, b);
    true
}

/// USART1: sends `bytes`, waiting for room (10 µs a byte at 1 Mbps).
#[cfg(feature = "synthetic")]
pub fn telemetry_write(bytes: &[u8]) {
    for &b in bytes {
        while !telemetry_try_write(b) {}
    }
}

/// The product loop's telemetry, sent by USART1's Data Register Empty interrupt: a record's
/// 80 bytes take 0.8 ms at 1 Mbit/s, which the loop spent waiting for the transmitter
/// (docs/firmware.md §10, round 11); queued, they go out while it waits for the tick and
/// reads the servos.
const TX_BUFFER: usize = brail_firmware::telemetry::RECORD_LEN;
static mut TX_BYTES: [u8; TX_BUFFER] = [0; TX_BUFFER];
/// Next byte the interrupt sends; the loop writes it only while the interrupt is disabled.
static mut TX_NEXT: u8 = 0;
/// Bytes queued; the loop writes it only while the interrupt is disabled.
static mut TX_END: u8 = 0;

/// USART1 Data Register Empty (vector 31, avr-libc's `USART1_UDRE_vect`): the next queued
/// byte; after the last, the interrupt disables itself, which hands the buffer back to the
/// loop.
#[cfg(not(feature = "synthetic"))]
#[no_mangle]
pub unsafe extern "avr-interrupt" fn __vector_31() {
    // SAFETY: interrupts do not nest; while UDRIE is set only this handler touches TX_NEXT
    // and reads the buffer, and TX_NEXT < TX_END (the loop enables it with bytes queued).
    unsafe {
        let next = core::ptr::addr_of!(TX_NEXT).read_volatile();
        let b = core::ptr::addr_of!(TX_BYTES)
            .cast::<u8>()
            .add(next as usize)
            .read_volatile();
        UDR1.write_volatile(b);
        let next = next + 1;
        core::ptr::addr_of_mut!(TX_NEXT).write_volatile(next);
        if next >= core::ptr::addr_of!(TX_END).read_volatile() {
            UCSR1B.write_volatile(UCSR1B.read_volatile() & !UDRIE);
        }
    }
}

/// USART1: queues `bytes` for the interrupt, a buffer's worth at a time, each after the
/// previous one is out of the buffer (a record is queued long before the next is made).
#[cfg(not(feature = "synthetic"))]
fn telemetry_queue(bytes: &[u8]) {
    for chunk in bytes.chunks(TX_BUFFER) {
        // The interrupt clears UDRIE after its last byte: until then the buffer is its.
        while read(UCSR1B) & UDRIE != 0 {}
        // SAFETY: the interrupt is disabled (UDRIE clear), so nothing else touches the
        // buffer or the indices; it is enabled only after they are written.
        unsafe {
            let buf = core::ptr::addr_of_mut!(TX_BYTES).cast::<u8>();
            for (i, &b) in chunk.iter().enumerate() {
                buf.add(i).write_volatile(b);
            }
            core::ptr::addr_of_mut!(TX_NEXT).write_volatile(0);
            core::ptr::addr_of_mut!(TX_END).write_volatile(chunk.len() as u8);
        }
        write(UCSR1B, read(UCSR1B) | UDRIE);
    }
}

/// The start-up tables in flash: as a constant the ATmega128 would hold them in RAM for
/// good (208 bytes of .data: the gait's coefficients, Table I's links, two postures;
/// docs/firmware.md §10, round 11).
#[link_section = ".progmem.data"]
static FLASH_TABLES: StartupTables = STARTUP_TABLES;

extern "C" {
    /// progmem.s: `n` bytes from flash at `src` to RAM at `dst`.
    fn brail_progmem_copy(dst: *mut u8, src: *const u8, n: u16);
}

/// The start-up tables, read from flash into the caller's frame (`app::run_with`'s
/// `tables`: the frame that builds the firmware, gone once it is built).
pub fn startup_tables() -> StartupTables {
    let mut t = core::mem::MaybeUninit::<StartupTables>::uninit();
    // SAFETY: FLASH_TABLES is in .progmem.data, whose symbol is its flash byte address
    // (below 64 KB, progmem.s), and it is only ever read with LPM; the copy fills all of
    // `t`'s bytes with a valid `StartupTables` (f32s only, copied from one).
    unsafe {
        brail_progmem_copy(
            t.as_mut_ptr().cast(),
            core::ptr::addr_of!(FLASH_TABLES).cast(),
            core::mem::size_of::<StartupTables>() as u16,
        );
        t.assume_init()
    }
}

pub fn halt() -> ! {
    write(PORTE, read(PORTE) & !TX_ENABLE);
    loop {
        core::hint::spin_loop();
    }
}

/// The product loop's board hooks (`brail_firmware::app::Board`): the Timer1 tick, the PB5
/// timing pin, the PB6 prediction pin and USART1 telemetry, queued for its interrupt.
#[cfg(not(feature = "synthetic"))]
pub struct Hooks<'a> {
    pub clock: &'a TickClock,
}

#[cfg(not(feature = "synthetic"))]
impl brail_firmware::app::Board for Hooks<'_> {
    type Ticks = TickClock;
    fn ticks(&self) -> &TickClock {
        self.clock
    }
    fn timing_pin(&mut self, high: bool) {
        timing_pin(high);
    }
    fn prediction_pin(&mut self, high: bool) {
        prediction_pin(high);
    }
    fn telemetry(&mut self, bytes: &[u8]) {
        telemetry_queue(bytes);
    }
}
