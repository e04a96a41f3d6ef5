//! STM32F103 at 72 MHz (ROBOTIS OpenCM9.04 / CM-530 class): the only module with `unsafe` and
//! chip registers. Register and bit references are to RM0008 (STM32F101xx–F107xx reference
//! manual, rev. 21) unless marked DS5319 (STM32F103x8/xB datasheet).
//!
//! | signal | OpenCM9.04 (default) | CM-530 (`cm530`) | source |
//! |---|---|---|---|
//! | Dynamixel bus TX / RX | PB6 / PB7 = USART1 remapped | same | ROBOTIS OpenCM9.04 `drv_uart.c` (`__HAL_AFIO_REMAP_USART1_ENABLE`, PB6/PB7 in DXL mode), `variant.cpp` pins 29/30; CM-530 embedded-C `GPIO_Remap_USART1` |
//! | direction | PB5, high = transmit | PB4 high = transmit, PB5 high = receive | OpenCM9.04 `drv_dxl.c` (`drv_dxl_tx_enable`, channel 0), `variant.cpp` pin 28 "DXL DIR"; CM-530 `PIN_ENABLE_TXD` / `PIN_ENABLE_RXD` |
//! | telemetry TX / RX | PA2 / PA3 = USART2, the 4-pin communication port | PB10 / PB11 = USART3, the PC link | ROBOTIS eManual OpenCM9.04 ("4-pin communication port uses Serial2(USART2)"); CM-530 embedded-C `USART_PC` = USART3 on PB10/PB11 |
//! | compute-time pin | PB12 (header pin 18) | PB12 | our choice: a free pin to scope; not checked against the CM-530 schematic |
//! | prediction pin (after the SYNC_WRITE) | PB13 (header pin 19) | PB13 | the same |
//! | debug | SWD (PA13 / PA14) kept, JTAG off | same | AFIO_MAPR SWJ_CFG = 010 frees PB4 (NJTRST) for the CM-530's TX enable |
//!
//! The ROBOTIS schematics themselves were not available here; the table comes from ROBOTIS's
//! own board-support code as cited and is kept in this one place.
//!
//! No interrupts: the tick and the UART flags are polled, as on the ATmega128.

// With `qemu`, src/qemu.rs stands in for the clock set-up, TIM2 and the pins (QEMU models
// none of them), and their code here is compiled but not called.
#![cfg_attr(feature = "qemu", allow(dead_code))]

use brail_firmware::app::{TickCount, TickSource};
use stm32f1::stm32f103 as pac;

/// SYSCLK after [`init`]: HSE 8 MHz × 9 (RM0008 §7.2 clock tree).
const SYSCLK_HZ: u32 = 72_000_000;
/// APB2 (USART1) = SYSCLK; APB1 (USART2/3, TIM2) = SYSCLK / 2, its maximum (RM0008 §7.2).
const PCLK2_HZ: u32 = SYSCLK_HZ;
const PCLK1_HZ: u32 = SYSCLK_HZ / 2;
/// Bus and telemetry rate: the RX-64's 1 Mbit/s.
const BAUD: u32 = 1_000_000;

/// A GPIO pin: port and number.
#[derive(Clone, Copy)]
struct Pin {
    port: *const pac::gpioa::RegisterBlock,
    n: u8,
}

const fn pin(port: *const pac::gpioa::RegisterBlock, n: u8) -> Pin {
    Pin { port, n }
}

#[cfg(not(feature = "cm530"))]
const PA: *const pac::gpioa::RegisterBlock = pac::GPIOA::PTR;
const PB: *const pac::gpioa::RegisterBlock = pac::GPIOB::PTR;

const BUS_TX: Pin = pin(PB, 6);
const TIMING: Pin = pin(PB, 12);
const PREDICTION: Pin = pin(PB, 13);
#[cfg(not(feature = "cm530"))]
const DIR: Pin = pin(PB, 5);
#[cfg(feature = "cm530")]
const TX_ENABLE: Pin = pin(PB, 4);
#[cfg(feature = "cm530")]
const RX_ENABLE: Pin = pin(PB, 5);
#[cfg(not(feature = "cm530"))]
const TELEMETRY_TX: Pin = pin(PA, 2);
#[cfg(feature = "cm530")]
const TELEMETRY_TX: Pin = pin(PB, 10);
#[cfg(not(feature = "cm530"))]
const TELEMETRY: *const pac::usart1::RegisterBlock = pac::USART2::PTR;
#[cfg(feature = "cm530")]
const TELEMETRY: *const pac::usart1::RegisterBlock = pac::USART3::PTR;
const BUS: *const pac::usart1::RegisterBlock = pac::USART1::PTR;

/// GPIOx_CRL/CRH nibble (RM0008 §9.2.1/§9.2.2): MODE = 11 (output, 50 MHz), CNF = 00
/// (general-purpose push-pull) or 10 (alternate-function push-pull). Inputs stay in their
/// reset state, CNF = 01 floating (the transceiver drives RX).
const OUTPUT_PUSH_PULL: u32 = 0b0011;
const ALTERNATE_PUSH_PULL: u32 = 0b1011;

/// USART_SR bits (RM0008 §27.6.1).
const SR_FE: u32 = 1 << 1;
const SR_NE: u32 = 1 << 2;
const SR_ORE: u32 = 1 << 3;
const SR_RXNE: u32 = 1 << 5;
const SR_TC: u32 = 1 << 6;
const SR_TXE: u32 = 1 << 7;

/// TIM2 (RM0008 §15.4): TIMxCLK = 2 × PCLK1 = 72 MHz since the APB1 prescaler is not 1
/// (§7.2); PSC = 71 → 1 MHz count; ARR = 9999 → an update (UIF) every 10 ms.
const TIMER_HZ: u32 = 2 * PCLK1_HZ;
const US_PER_PERIOD: u32 = 10_000;
const TIM2_PSC: u16 = (TIMER_HZ / 1_000_000 - 1) as u16;
const TIM2_ARR: u16 = (US_PER_PERIOD - 1) as u16;

/// USART_BRR (RM0008 §27.3.4, §27.6.3): USARTDIV = f_PCLK / (16 × baud), held as
/// mantissa.fraction in sixteenths, i.e. BRR = f_PCLK / baud. 72 MHz / 1 Mbit/s = 4.5 →
/// 0x48; 36 MHz → 2.25 → 0x24. Both exact (no rate error).
const fn brr(pclk_hz: u32, baud: u32) -> u32 {
    assert!(
        pclk_hz.is_multiple_of(baud),
        "the baud rate must divide the bus clock exactly"
    );
    pclk_hz / baud
}
const BUS_BRR: u32 = brr(PCLK2_HZ, BAUD);
const TELEMETRY_BRR: u32 = brr(PCLK1_HZ, BAUD);

// SAFETY (every accessor below): the PAC pointers are the chip's fixed peripheral addresses
// (RM0008 §3.3 memory map); the firmware is single-threaded and uses no interrupts, so no
// register is ever accessed concurrently, and each peripheral is driven from this module only.
fn rcc() -> &'static pac::rcc::RegisterBlock {
    unsafe { &*pac::RCC::PTR }
}
fn flash() -> &'static pac::flash::RegisterBlock {
    unsafe { &*pac::FLASH::PTR }
}
fn afio() -> &'static pac::afio::RegisterBlock {
    unsafe { &*pac::AFIO::PTR }
}
fn tim2() -> &'static pac::tim2::RegisterBlock {
    unsafe { &*pac::TIM2::PTR }
}
fn usart(u: *const pac::usart1::RegisterBlock) -> &'static pac::usart1::RegisterBlock {
    unsafe { &*u }
}
fn port(p: Pin) -> &'static pac::gpioa::RegisterBlock {
    unsafe { &*p.port }
}

/// Clocks, pins, the two USARTs and TIM2; the transceiver left listening.
pub fn init() {
    clocks();
    init_without_clocks();
    timer();
}

/// The peripheral clock enables, the pins and the two USARTs (the `qemu` variant's start:
/// QEMU models no RCC, so `clocks` would wait for ever, src/qemu.rs).
pub(crate) fn init_without_clocks() {
    enable_peripheral_clocks();
    pins();
    usart_init(BUS, BUS_BRR);
    usart_init(TELEMETRY, TELEMETRY_BRR);
}

/// HSE 8 MHz → PLL × 9 = 72 MHz SYSCLK; AHB and APB2 ÷1, APB1 ÷2 (36 MHz, its maximum).
fn clocks() {
    let rcc = rcc();
    rcc.cr.modify(|_, w| w.hseon().set_bit()); // RCC_CR HSEON (§7.3.1)
    while rcc.cr.read().hserdy().bit_is_clear() {}
    // Two wait states for 48 MHz < SYSCLK ≤ 72 MHz, prefetch on (FLASH_ACR, §3.3.3): before
    // the clock goes up.
    flash()
        .acr
        .modify(|_, w| w.prftbe().set_bit().latency().ws2());
    // RCC_CFGR (§7.3.2): PLLSRC = HSE, PLLXTPRE = HSE undivided, PLLMUL = ×9, HPRE = ÷1,
    // PPRE2 = ÷1, PPRE1 = ÷2.
    rcc.cfgr.modify(|_, w| {
        w.pllsrc()
            .hse_div_prediv()
            .pllxtpre()
            .div1()
            .pllmul()
            .mul9()
            .hpre()
            .div1()
            .ppre2()
            .div1()
            .ppre1()
            .div2()
    });
    rcc.cr.modify(|_, w| w.pllon().set_bit()); // RCC_CR PLLON
    while rcc.cr.read().pllrdy().bit_is_clear() {}
    rcc.cfgr.modify(|_, w| w.sw().pll()); // SW = PLL
    while !rcc.cfgr.read().sws().is_pll() {}
}

/// RCC_APB2ENR (§7.3.7): AFIO, GPIOA, GPIOB, USART1; RCC_APB1ENR (§7.3.8): TIM2 and the
/// telemetry USART.
fn enable_peripheral_clocks() {
    let rcc = rcc();
    rcc.apb2enr.modify(|_, w| {
        w.afioen()
            .set_bit()
            .iopaen()
            .set_bit()
            .iopben()
            .set_bit()
            .usart1en()
            .set_bit()
    });
    #[cfg(not(feature = "cm530"))]
    rcc.apb1enr
        .modify(|_, w| w.tim2en().set_bit().usart2en().set_bit());
    #[cfg(feature = "cm530")]
    rcc.apb1enr
        .modify(|_, w| w.tim2en().set_bit().usart3en().set_bit());
}

/// Pin modes and the USART1 remap. AFIO_MAPR (§9.4.2) in one write, since SWJ_CFG is
/// write-only: USART1_REMAP = 1 (TX/RX on PB6/PB7), SWJ_CFG = 010 (JTAG off, SW-DP on).
fn pins() {
    const SWJ_SWD_ONLY: u8 = 0b010;
    afio().mapr.write(|w| {
        // SAFETY: SWJ_CFG takes any of its documented 3-bit values; 010 is one.
        unsafe { w.swj_cfg().bits(SWJ_SWD_ONLY) };
        w.usart1_remap().set_bit()
    });
    listen();
    set(TIMING, false);
    set(PREDICTION, false);
    configure(BUS_TX, ALTERNATE_PUSH_PULL);
    configure(TELEMETRY_TX, ALTERNATE_PUSH_PULL);
    configure(TIMING, OUTPUT_PUSH_PULL);
    configure(PREDICTION, OUTPUT_PUSH_PULL);
    #[cfg(not(feature = "cm530"))]
    configure(DIR, OUTPUT_PUSH_PULL);
    #[cfg(feature = "cm530")]
    {
        configure(TX_ENABLE, OUTPUT_PUSH_PULL);
        configure(RX_ENABLE, OUTPUT_PUSH_PULL);
    }
}

/// Writes the pin's 4-bit MODE/CNF field: CRL for pins 0–7, CRH for 8–15 (§9.2.1, §9.2.2).
fn configure(p: Pin, mode: u32) {
    let shift = 4 * u32::from(p.n % 8);
    let field = |bits: u32| (bits & !(0xF << shift)) | (mode << shift);
    let gpio = port(p);
    // SAFETY: any nibble is a valid MODE/CNF combination; the others are kept.
    if p.n < 8 {
        gpio.crl.modify(|r, w| unsafe { w.bits(field(r.bits())) });
    } else {
        gpio.crh.modify(|r, w| unsafe { w.bits(field(r.bits())) });
    }
}

/// GPIOx_BSRR (§9.2.5): one atomic write sets (BSx) or resets (BRx = bit + 16) the pins.
fn bsrr(p: Pin, bits: u32) {
    // SAFETY: BSRR is write-only and every bit pattern is valid.
    port(p).bsrr.write(|w| unsafe { w.bits(bits) });
}

fn set(p: Pin, high: bool) {
    bsrr(p, if high { 1 } else { 1 << 16 } << p.n);
}

/// 8N1 (CR1 M = 0, CR2 STOP = 00: reset values), transmitter and receiver on (§27.6.4).
pub(crate) fn usart_init(u: *const pac::usart1::RegisterBlock, brr: u32) {
    let u = usart(u);
    // SAFETY: BRR holds a 16-bit mantissa.fraction; `brr()` yields 0x48 or 0x24.
    u.brr.write(|w| unsafe { w.bits(brr) });
    u.cr1
        .write(|w| w.ue().set_bit().te().set_bit().re().set_bit());
}

/// TIM2 up-counting at 1 MHz, wrapping every 10 ms.
fn timer() {
    let t = tim2();
    t.psc.write(|w| w.psc().bits(TIM2_PSC)); // TIMx_PSC (§15.4.11)
    t.arr.write(|w| w.arr().bits(TIM2_ARR)); // TIMx_ARR (§15.4.12)
                                             // The prescaler is buffered: an update event (EGR UG, §15.4.6) loads it now; that sets
                                             // UIF, which is cleared before the count starts.
    t.egr.write(|w| w.ug().set_bit());
    t.sr.write(|w| w.uif().clear_bit());
    t.cr1.modify(|_, w| w.cen().set_bit()); // TIMx_CR1 CEN (§15.4.1)
}

/// Drives the compute-time pin.
#[inline(always)]
pub fn timing_pin(high: bool) {
    set(TIMING, high);
}

/// Drives the prediction pin.
#[inline(always)]
pub fn prediction_pin(high: bool) {
    set(PREDICTION, high);
}

/// Transceiver to transmit.
#[cfg(not(feature = "cm530"))]
fn drive() {
    set(DIR, true);
}

/// Transceiver to receive.
#[cfg(not(feature = "cm530"))]
fn listen() {
    set(DIR, false);
}

/// Transceiver to transmit: PB4 high and PB5 low in one BSRR write.
#[cfg(feature = "cm530")]
fn drive() {
    bsrr(TX_ENABLE, (1 << TX_ENABLE.n) | (1 << (RX_ENABLE.n + 16)));
}

/// Transceiver to receive: PB4 low and PB5 high in one BSRR write.
#[cfg(feature = "cm530")]
fn listen() {
    bsrr(TX_ENABLE, (1 << (TX_ENABLE.n + 16)) | (1 << RX_ENABLE.n));
}

/// TIM2's 100 Hz tick and a microsecond clock on it, without interrupts: the update flag is
/// polled and counted wherever the time is read, so the bus master's waits (start-up spans
/// many periods) keep the count right.
pub struct TickClock {
    count: TickCount,
}

impl TickClock {
    pub const fn new() -> Self {
        TickClock {
            count: TickCount::new(),
        }
    }
}

impl TickSource for TickClock {
    fn count(&self) -> &TickCount {
        &self.count
    }

    /// Counts an update event if one is flagged (TIMx_SR UIF, §15.4.5; cleared by writing 0).
    fn poll(&self) -> bool {
        let t = tim2();
        let updated = t.sr.read().uif().bit_is_set();
        if updated {
            t.sr.write(|w| w.uif().clear_bit());
            self.count.tick();
        }
        updated
    }
}

impl brail_firmware::bus::Clock for TickClock {
    /// Ticks × 10 ms + TIM2_CNT µs. An update between the two reads would pair the old tick
    /// count with the new (small) counter: read again then.
    fn now_us(&self) -> u32 {
        loop {
            self.poll();
            let counts = u32::from(tim2().cnt.read().cnt().bits()); // TIMx_CNT (§15.4.10)
            if tim2().sr.read().uif().bit_is_clear() {
                return self
                    .count
                    .ticks()
                    .wrapping_mul(US_PER_PERIOD)
                    .wrapping_add(counts);
            }
        }
    }
}

/// A receiver error flagged with a byte (USART_SR, §27.6.1).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum RxError {
    /// ORE: a byte arrived before the previous one was read; one was lost.
    Overrun,
    /// FE: no stop bit where one was due (desynchronisation, a break, noise).
    Framing,
    /// NE: the three samples of a bit disagreed.
    Noise,
}

/// What the status register says of the byte in DR (ORE first: it means a byte is missing).
fn rx_error(sr: u32) -> Option<RxError> {
    if sr & SR_ORE != 0 {
        Some(RxError::Overrun)
    } else if sr & SR_FE != 0 {
        Some(RxError::Framing)
    } else if sr & SR_NE != 0 {
        Some(RxError::Noise)
    } else {
        None
    }
}

/// One byte from `u` if received, with the error flagged for it. Reading SR then DR clears
/// RXNE and the error flags (§27.6.1). The bus's receive, and the `qemu` variant's event
/// line.
pub(crate) fn receive(u: *const pac::usart1::RegisterBlock) -> Option<(u8, Option<RxError>)> {
    let u = usart(u);
    let sr = u.sr.read().bits();
    if sr & (SR_RXNE | SR_ORE) == 0 {
        return None;
    }
    let b = u.dr.read().dr().bits() as u8;
    Some((b, rx_error(sr)))
}

#[cfg(feature = "defmt")]
fn report(e: RxError) {
    defmt::warn!("bus receiver: {}", e);
}

#[cfg(not(feature = "defmt"))]
fn report(_: RxError) {}

/// Waits for room in the transmit data register (TXE), then queues `b`. The SR read and the
/// DR write also clear TC, so `flush` waits for this byte (§27.6.1 TC).
pub(crate) fn write_byte(u: *const pac::usart1::RegisterBlock, b: u8) {
    let u = usart(u);
    while u.sr.read().bits() & SR_TXE == 0 {}
    u.dr.write(|w| w.dr().bits(u16::from(b)));
}

/// USART1 as the bus master's UART. A byte flagged with a receiver error is decoded into an
/// [`RxError`] (logged with `defmt`) and passed on as received: the packet checksum rejects a
/// corrupt or incomplete reply, and the master retries it (`BusError::Corrupt`), as for a bit
/// error. Returning the error through `embedded_io` instead would make the master latch a
/// hardware fault and switch the torque off for one noisy byte, or for a late reply that
/// overran the receiver while the firmware was computing.
pub struct BusUart;

impl embedded_io::ErrorType for BusUart {
    type Error = core::convert::Infallible;
}

impl embedded_io::Read for BusUart {
    /// One byte per call (blocking until it arrives): the master asks `read_ready` first.
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Self::Error> {
        let Some(slot) = buf.first_mut() else {
            return Ok(0);
        };
        loop {
            if let Some((b, error)) = receive(BUS) {
                if let Some(e) = error {
                    report(e);
                }
                *slot = b;
                return Ok(1);
            }
        }
    }
}

impl embedded_io::ReadReady for BusUart {
    fn read_ready(&mut self) -> Result<bool, Self::Error> {
        Ok(usart(BUS).sr.read().bits() & (SR_RXNE | SR_ORE) != 0)
    }
}

impl embedded_io::Write for BusUart {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Self::Error> {
        for &b in buf {
            write_byte(BUS, b);
        }
        Ok(buf.len())
    }

    /// Returns once the last stop bit is out (TC, §27.6.1), so DE may drop right after.
    fn flush(&mut self) -> Result<(), Self::Error> {
        while usart(BUS).sr.read().bits() & SR_TC == 0 {}
        Ok(())
    }
}

/// The transceiver direction as the master's DE pin: high = drive the bus.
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

/// The telemetry USART: sends `bytes`, waiting for room (10 µs a byte at 1 Mbit/s).
pub fn telemetry_write(bytes: &[u8]) {
    for &b in bytes {
        write_byte(TELEMETRY, b);
    }
}

/// The board side of the shared loop (`brail_firmware::app::Board`).
pub struct Hooks<'a> {
    pub clock: &'a TickClock,
}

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
        telemetry_write(bytes);
    }
}

/// Releases the bus (transceiver listening) and stops.
pub fn halt() -> ! {
    listen();
    loop {
        core::hint::spin_loop();
    }
}
