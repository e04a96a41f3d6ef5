//! Start-up: find the six servos, put the settings of [`ServoSettings`] into them, verify
//! by read-back, and refuse to start otherwise.
//!
//! Sequence (every step for all six servos before the next step):
//!
//! 1. PING each ID (answered whatever the Status Return Level, \[UM\] §3-5-5). Missing →
//!    [`StartupFault::Missing`].
//! 2. READ 0..=18 (model, firmware, ID, baud, Return Delay Time, angle limits, limits,
//!    Max Torque, Status Return Level, alarm masks). Model ≠ 64 →
//!    [`StartupFault::WrongModel`]. No answer although PING worked means Status Return
//!    Level 0: write it to 1 (no reply at level 0), wait for the EEPROM, read again.
//! 3. WRITE only the EEPROM bytes that differ, as at most two runs (5..=9 and 14..=18,
//!    widened to whole registers), acknowledged if the servo's old level was 2. The servo
//!    does not listen while it writes its EEPROM (≈ 6 ms per byte), so the master then
//!    waits [`eeprom_wait_us_per_byte`](super::StartupConfig) per byte written.
//! 4. READ 0..=18 again and compare everything configured, and the Baud Rate register.
//!    A mismatch → [`StartupFault::Misconfigured`].
//! 5. RAM: WRITE Moving Speed = 0 and Torque Limit (32..=35), then Torque Enable (24);
//!    READ 24 and 32..=35 back; READ the voltage and temperature (42..=43).

use super::clock::Deadline;
use super::config::{BLOCK_A, BLOCK_B, SERVO_COUNT};
use super::error::BusError;
use super::master::BusMaster;
use super::transport::Ack;
use brail_protocol::control_table as ct;
use brail_protocol::StatusError;
use embedded_hal::digital::OutputPin;
use embedded_io::{Read, ReadReady, Write};

use super::clock::Clock;

/// Why start-up refused, for servo `id`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StartupError<E> {
    /// The servo concerned.
    pub id: u8,
    /// What is wrong with it.
    pub fault: StartupFault<E>,
}

/// What start-up found wrong with a servo.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StartupFault<E> {
    /// No answer to PING.
    Missing,
    /// Model Number (0–1) is not 64.
    WrongModel {
        /// The model number read.
        model: u16,
    },
    /// A register does not hold what the master wrote or requires.
    Misconfigured {
        /// Its address.
        address: u8,
        /// The value required.
        expected: u16,
        /// The value read back.
        found: u16,
    },
    /// The servo refused a write (range or instruction error).
    Rejected(StatusError),
    /// The bus failed while talking to it.
    Bus(BusError<E>),
}

impl<E> StartupFault<E> {
    /// A failure that corrupted or lost bytes can cause, worth running the sequence again:
    /// silence, a garbled exchange, a servo's own checksum error or a refusal an extra byte
    /// causes, a lost write seen at the read-back. A wrong model stays refused.
    pub fn may_be_noise(&self) -> bool {
        // Every refusal too: noise that lengthens a packet by a byte gets range and
        // instruction errors ([`BusError::is_retryable`]); a real refusal (a locked servo) is
        // refused again on every run.
        !matches!(self, StartupFault::WrongModel { .. })
    }
}

/// What start-up found and did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StartupReport {
    /// Firmware Version (2) of each servo.
    pub firmware: [u8; SERVO_COUNT],
    /// EEPROM bytes written to each servo (0 when it was already configured).
    pub eeprom_bytes_written: [u8; SERVO_COUNT],
    /// Present Voltage (42) of each servo at the end, 0.1 V.
    pub voltage: [u8; SERVO_COUNT],
    /// Present Temperature (43), °C.
    pub temperature: [u8; SERVO_COUNT],
    /// Microseconds the start-up took.
    pub duration_us: u32,
    /// Times the sequence ran (more than 1 after a failure a noisy line can cause).
    pub attempts: u8,
}

const EEPROM_READ_LEN: usize = 19;

type StartResult<T, E> = Result<T, StartupError<E>>;

impl<U, D, C> BusMaster<U, D, C>
where
    U: Read + Write + ReadReady,
    D: OutputPin,
    C: Clock,
{
    /// Runs the start-up sequence of the [module docs](self), again after a pause when it
    /// failed in a way a noisy line can cause (up to
    /// [`attempts`](super::StartupConfig::attempts) times). On `Err` the robot must not
    /// start: the error names the servo and what is wrong.
    #[inline(never)] // its temporaries leave the frame of the loop that follows it
    pub fn start(&mut self) -> StartResult<StartupReport, U::Error> {
        let t0 = self.bus.now_us();
        let attempts = self.config.startup.attempts.max(1);
        let mut n = 1u8;
        loop {
            match self.start_once() {
                Ok(mut report) => {
                    report.attempts = n;
                    report.duration_us = self.bus.now_us().wrapping_sub(t0);
                    return Ok(report);
                }
                Err(e) if n < attempts && e.fault.may_be_noise() => {
                    // A corrupted LEN leaves a servo swallowing whatever follows until it
                    // has that many bytes or the line is quiet for its inter-byte timeout.
                    let pause = self.config.startup.retry_pause_us;
                    let deadline = Deadline::after(self.bus.now_us(), pause);
                    self.bus.wait_until(deadline).map_err(|e| StartupError {
                        id: 0,
                        fault: StartupFault::Bus(e),
                    })?;
                    n += 1;
                }
                Err(e) => return Err(e),
            }
        }
    }

    fn start_once(&mut self) -> StartResult<StartupReport, U::Error> {
        let t0 = self.bus.now_us();
        let mut report = StartupReport::default();
        let ids = self.config.ids;
        for &id in &ids {
            self.find(id)?;
        }
        let mut images = [[0u8; EEPROM_READ_LEN]; SERVO_COUNT];
        for (i, &id) in ids.iter().enumerate() {
            let image = self.read_eeprom(i, id)?;
            check_model(id, &image)?;
            if let (Some(slot), Some(&fw)) = (images.get_mut(i), image.get(2)) {
                *slot = image;
                if let Some(r) = report.firmware.get_mut(i) {
                    *r = fw;
                }
            }
        }
        // One block at a time for all servos: a servo does not listen while it writes its
        // EEPROM, so its second block waits for the first.
        for block in 0..2 {
            let mut longest = 0u32;
            for (i, &id) in ids.iter().enumerate() {
                let image = images.get(i).copied().unwrap_or([0; EEPROM_READ_LEN]);
                let written = self.configure_eeprom(id, &image, block)?;
                if let Some(r) = report.eeprom_bytes_written.get_mut(i) {
                    *r = r.saturating_add(written);
                }
                longest = longest.max(written as u32);
            }
            if longest > 0 {
                let wait = longest.saturating_mul(self.config.startup.eeprom_wait_us_per_byte);
                let deadline = Deadline::after(self.bus.now_us(), wait);
                self.bus.wait_until(deadline).map_err(|e| StartupError {
                    id: 0,
                    fault: StartupFault::Bus(e),
                })?;
            }
        }
        for (i, &id) in ids.iter().enumerate() {
            let image = self.read_eeprom(i, id)?;
            self.verify_eeprom(id, &image)?;
        }
        for (i, &id) in ids.iter().enumerate() {
            let [v, t] = self.configure_ram(i, id)?;
            if let (Some(rv), Some(rt)) = (report.voltage.get_mut(i), report.temperature.get_mut(i))
            {
                *rv = v;
                *rt = t;
            }
            if let (Some(sv), Some(st)) = (
                self.report.voltage.get_mut(i),
                self.report.temperature.get_mut(i),
            ) {
                *sv = Some(v);
                *st = Some(t);
            }
        }
        self.clear_fault();
        report.duration_us = self.bus.now_us().wrapping_sub(t0);
        Ok(report)
    }

    fn find(&mut self, id: u8) -> StartResult<(), U::Error> {
        let timing = self.config.startup.timing;
        let i = self.index_of(id);
        match self.with_retries(i, timing.attempts, |bus| bus.ping(id, &timing)) {
            Ok(_) => Ok(()),
            Err(BusError::Timeout { .. }) => Err(StartupError {
                id,
                fault: StartupFault::Missing,
            }),
            Err(e) => Err(StartupError {
                id,
                fault: StartupFault::Bus(e),
            }),
        }
    }

    /// READ 0..=18; at Status Return Level 0 the READ is not answered: set it to 1 first.
    fn read_eeprom(&mut self, i: usize, id: u8) -> StartResult<[u8; EEPROM_READ_LEN], U::Error> {
        let timing = self.config.startup.timing;
        let mut image = [0u8; EEPROM_READ_LEN];
        let first = self.with_retries(i, timing.attempts, |bus| {
            bus.read(id, ct::MODEL_NUMBER, &mut image, &timing)
        });
        match first {
            Ok(_) => return Ok(image),
            Err(BusError::Timeout { .. }) => {}
            Err(e) => return Err(bus_fault(id, e)),
        }
        // PING answered but READ not: Status Return Level 0.
        let level = self.config.settings.status_return_level.max(1);
        self.bus
            .write(id, ct::STATUS_RETURN_LEVEL, &[level], Ack::None, &timing)
            .map_err(|e| bus_fault(id, e))?;
        let wait = self.config.startup.eeprom_wait_us_per_byte;
        let deadline = Deadline::after(self.bus.now_us(), wait);
        self.bus
            .wait_until(deadline)
            .map_err(|e| bus_fault(id, e))?;
        self.with_retries(i, timing.attempts, |bus| {
            bus.read(id, ct::MODEL_NUMBER, &mut image, &timing)
        })
        .map_err(|e| bus_fault(id, e))?;
        Ok(image)
    }

    /// Writes the differing bytes of EEPROM block `block` (0: 5..=9, 1: 14..=18); returns
    /// how many were written.
    fn configure_eeprom(
        &mut self,
        id: u8,
        image: &[u8; EEPROM_READ_LEN],
        block: usize,
    ) -> StartResult<u8, U::Error> {
        let timing = self.config.startup.timing;
        let old_level = image
            .get(ct::STATUS_RETURN_LEVEL as usize)
            .copied()
            .unwrap_or(2);
        let ack = if old_level >= 2 {
            Ack::Required
        } else {
            Ack::None
        };
        let mut written = 0u8;
        let blocks = [
            (BLOCK_A, self.config.settings.block_a()),
            (BLOCK_B, self.config.settings.block_b()),
        ];
        for &(start, wanted) in blocks.get(block..=block).unwrap_or(&[]) {
            let Some((from, to)) = differing_span(start, &wanted, image) else {
                continue;
            };
            let (Some(a), Some(b)) = (from.checked_sub(start), to.checked_sub(start)) else {
                continue;
            };
            let data = wanted.get(a as usize..=b as usize).unwrap_or(&[]);
            let i = self.index_of(id);
            match self.with_retries(i, timing.attempts, |bus| {
                bus.write(id, from, data, ack, &timing)
            }) {
                Ok(Some(e)) if !e.is_empty() && e.intersects(super::error::REFUSAL_BITS) => {
                    return Err(StartupError {
                        id,
                        fault: StartupFault::Rejected(e),
                    })
                }
                Ok(_) => {}
                Err(BusError::Rejected { error, .. }) => {
                    return Err(StartupError {
                        id,
                        fault: StartupFault::Rejected(error),
                    })
                }
                Err(e) => return Err(bus_fault(id, e)),
            }
            written = written.saturating_add(data.len() as u8);
        }
        Ok(written)
    }

    fn verify_eeprom(&self, id: u8, image: &[u8; EEPROM_READ_LEN]) -> StartResult<(), U::Error> {
        check_model(id, image)?;
        let byte = |a: u8| image.get(a as usize).copied().unwrap_or(0) as u16;
        require(id, ct::ID, id as u16, byte(ct::ID))?;
        require(
            id,
            ct::BAUD_RATE,
            self.config.baud_register as u16,
            byte(ct::BAUD_RATE),
        )?;
        let blocks = [
            (BLOCK_A, self.config.settings.block_a()),
            (BLOCK_B, self.config.settings.block_b()),
        ];
        for (start, wanted) in blocks {
            for (k, &w) in wanted.iter().enumerate() {
                let address = start + k as u8;
                require(id, address, w as u16, byte(address))?;
            }
        }
        Ok(())
    }

    /// Moving Speed 0 and Torque Limit, Torque Enable, read-back; returns voltage and
    /// temperature.
    fn configure_ram(&mut self, i: usize, id: u8) -> StartResult<[u8; 2], U::Error> {
        let timing = self.config.startup.timing;
        let s = self.config.settings;
        let [tl, th] = s.torque_limit.to_le_bytes();
        let ram = [0, 0, tl, th];
        let ack = if s.status_return_level >= 2 {
            Ack::Required
        } else {
            Ack::None
        };
        self.write_checked(id, ct::MOVING_SPEED, &ram, ack)?;
        self.write_checked(id, ct::TORQUE_ENABLE, &[s.torque_enable as u8], ack)?;
        let mut back = [0u8; 4];
        self.with_retries(i, timing.attempts, |bus| {
            bus.read(id, ct::MOVING_SPEED, &mut back, &timing)
        })
        .map_err(|e| bus_fault(id, e))?;
        for (k, (&w, &b)) in ram.iter().zip(&back).enumerate() {
            require(id, ct::MOVING_SPEED + k as u8, w as u16, b as u16)?;
        }
        let mut enable = [0u8; 1];
        self.with_retries(i, timing.attempts, |bus| {
            bus.read(id, ct::TORQUE_ENABLE, &mut enable, &timing)
        })
        .map_err(|e| bus_fault(id, e))?;
        let [en] = enable;
        require(id, ct::TORQUE_ENABLE, s.torque_enable as u16, en as u16)?;
        let mut vt = [0u8; 2];
        self.with_retries(i, timing.attempts, |bus| {
            bus.read(id, ct::PRESENT_VOLTAGE, &mut vt, &timing)
        })
        .map_err(|e| bus_fault(id, e))?;
        Ok(vt)
    }

    fn write_checked(
        &mut self,
        id: u8,
        address: u8,
        data: &[u8],
        ack: Ack,
    ) -> StartResult<(), U::Error> {
        let timing = self.config.startup.timing;
        let i = self.index_of(id);
        match self.with_retries(i, timing.attempts, |bus| {
            bus.write(id, address, data, ack, &timing)
        }) {
            Ok(Some(e)) if e.intersects(super::error::REFUSAL_BITS) => Err(StartupError {
                id,
                fault: StartupFault::Rejected(e),
            }),
            Ok(_) => Ok(()),
            Err(BusError::Rejected { error, .. }) => Err(StartupError {
                id,
                fault: StartupFault::Rejected(error),
            }),
            Err(e) => Err(bus_fault(id, e)),
        }
    }

    fn index_of(&self, id: u8) -> usize {
        self.config
            .ids
            .iter()
            .position(|&x| x == id)
            .unwrap_or(usize::MAX)
    }
}

fn bus_fault<E>(id: u8, e: BusError<E>) -> StartupError<E> {
    StartupError {
        id,
        fault: StartupFault::Bus(e),
    }
}

fn check_model<E>(id: u8, image: &[u8; EEPROM_READ_LEN]) -> StartResult<(), E> {
    let [lo, hi, ..] = *image;
    let model = u16::from_le_bytes([lo, hi]);
    if model == ct::RX64_MODEL_NUMBER {
        Ok(())
    } else {
        Err(StartupError {
            id,
            fault: StartupFault::WrongModel { model },
        })
    }
}

fn require<E>(id: u8, address: u8, expected: u16, found: u16) -> StartResult<(), E> {
    if expected == found {
        Ok(())
    } else {
        Err(StartupError {
            id,
            fault: StartupFault::Misconfigured {
                address,
                expected,
                found,
            },
        })
    }
}

/// The smallest run of addresses covering every byte of `wanted` (at `start`) that differs
/// from `image`, widened so that it neither starts on the high byte nor ends on the low
/// byte of a 2-byte register ("Both bytes need to be written at the same time", \[UM\] §4).
pub fn differing_span(start: u8, wanted: &[u8], image: &[u8]) -> Option<(u8, u8)> {
    let differs = |k: usize| wanted.get(k) != image.get(start as usize + k);
    let first = (0..wanted.len()).find(|&k| differs(k))?;
    let last = (0..wanted.len()).rev().find(|&k| differs(k))?;
    let mut from = start + first as u8;
    let mut to = start + last as u8;
    if let ct::Lookup::HighByte(r) = ct::lookup(from) {
        from = r.address;
    }
    if let ct::Lookup::Start(r) = ct::lookup(to) {
        to = r.address + r.width - 1;
    }
    Some((from, to))
}
