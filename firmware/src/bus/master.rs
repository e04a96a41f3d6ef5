//! The bus master of the 100 Hz loop: six READs of the feedback block, one SYNC_WRITE of
//! the wheel commands, error counting, and torque-off when a servo falls silent.

use super::clock::{elapsed_us, Clock};
use super::config::{BusConfig, VoltageRead, SERVO_COUNT};
use super::error::{BusError, ErrorKind};
use super::report::{BusFault, BusReport, ServoRegisters};
use super::transport::{Transport, READ_PACKET_LEN};
use brail_protocol::control_table as ct;
use brail_protocol::StatusError;
use embedded_hal::digital::OutputPin;
use embedded_io::{Read, ReadReady, Write};

/// The servo bus as the control loop sees it. Build it with [`BusMaster::new`], run
/// [`start`](Self::start) once, then every period [`read_feedback`](Self::read_feedback)
/// → controller → [`write_commands`](Self::write_commands).
pub struct BusMaster<U, D, C> {
    pub(super) bus: Transport<U, D, C>,
    pub(super) config: BusConfig,
    pub(super) report: BusReport,
    round_robin: usize,
    period_start: u32,
    last_period_us: u32,
}

impl<U, D, C> BusMaster<U, D, C>
where
    U: Read + Write + ReadReady,
    D: OutputPin,
    C: Clock,
{
    /// A master over `uart` (8N1 at the servos' baud), the RS-485 driver-enable pin `de`
    /// and `clock`.
    pub fn new(uart: U, de: D, clock: C, config: BusConfig) -> Self {
        BusMaster {
            bus: Transport::new(uart, de, clock),
            config,
            report: BusReport::empty(),
            round_robin: 0,
            period_start: 0,
            last_period_us: 0,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &BusConfig {
        &self.config
    }

    /// The transport, for one-off transactions (tools, tests).
    pub fn transport(&mut self) -> &mut Transport<U, D, C> {
        &mut self.bus
    }

    /// The last report.
    pub fn report(&self) -> &BusReport {
        &self.report
    }

    /// Microseconds from the first byte of the last period to the end of its SYNC_WRITE.
    pub fn last_period_us(&self) -> u32 {
        self.last_period_us
    }

    /// Gives the parts back.
    pub fn release(self) -> (U, D, C) {
        self.bus.release()
    }

    /// Reads Present Position, Speed and Load (36..=41; 36..=43 with
    /// [`VoltageRead::Extended`]) of the six servos, one READ each with bounded retries,
    /// and the voltage round-robin if so configured. Never fails: what could not be read is
    /// `None` and counted. A servo without valid feedback for
    /// [`silent_periods`](super::PeriodConfig::silent_periods) periods latches
    /// [`BusFault::ServoSilent`] and all torque is switched off.
    pub fn read_feedback(&mut self) -> BusReport {
        self.read_period();
        let report = self.report;
        self.report.period = self.report.period.wrapping_add(1);
        report
    }

    /// [`Self::read_feedback`]'s registers alone, as the control loop takes them: the
    /// product loop's, which then does not copy the whole report out (153 bytes, twice:
    /// ≈ 1.2 k cycles a period on the ATmega128, between the last READ and the compute part).
    pub fn read_readings(&mut self) -> crate::io::ServoReadings {
        self.read_period();
        let readings = self.report.servo_readings();
        self.report.period = self.report.period.wrapping_add(1);
        readings
    }

    /// The period's READs into `self.report`. Each READ's request goes out as soon as the
    /// previous reply is in, before that reply's bookkeeping, which then overlaps the next
    /// reply on the wire (docs/firmware.md §10, round 14). Not after a failed READ: its
    /// bookkeeping may use the bus (a hardware fault's torque-off), and its retries come
    /// first, so the order on the bus is the same.
    #[inline(never)] // its packet temporaries stay out of the caller's frame
    fn read_period(&mut self) {
        let timing = self.config.period.timing;
        let start = self.bus.now_us();
        self.period_start = start;
        let extended = self.config.period.voltage == VoltageRead::Extended;
        let len = if extended { 8 } else { 6 };
        // A request's last stop bit is out this long after it started.
        let request_wire_us = timing.byte_us.wrapping_mul(READ_PACKET_LEN);
        let mut sent = Some(self.request_feedback(0, len));
        for i in 0..SERVO_COUNT {
            let id = self.id(i);
            let mut buf = [0u8; 8];
            let attempts = self.attempts_left(start);
            let result = self.with_retries(i, attempts, |bus| {
                let data = buf.get_mut(..len).unwrap_or(&mut []);
                let started = match sent.take() {
                    Some(request) => request?,
                    None => bus.request_read(id, ct::PRESENT_POSITION, len)?,
                };
                bus.read_reply(id, data, &timing)
                    .map(|alarm| (alarm, started))
            });
            if i + 1 < SERVO_COUNT && result.is_ok() {
                sent = Some(self.request_feedback(i + 1, len));
            }
            if let (Ok((_, at)), Some(slot)) = (&result, self.report.request_us.get_mut(i)) {
                let out = at.wrapping_add(request_wire_us);
                *slot = u16::try_from(elapsed_us(start, out)).unwrap_or(u16::MAX);
            }
            self.record(i, result.map(|(alarm, _)| (alarm, buf, extended)));
        }
        if !extended {
            self.read_voltage_round_robin(start);
        }
        self.report.read_time_us = elapsed_us(start, self.bus.now_us());
        self.check_silence();
    }

    /// The ID of servo `i` (0 for none: the configuration has six).
    fn id(&self, i: usize) -> u8 {
        self.config.ids.get(i).copied().unwrap_or(0)
    }

    /// Sends the feedback READ of servo `i` (`len` bytes from Present Position); returns when
    /// it started ([`Transport::request_read`]).
    fn request_feedback(&mut self, i: usize, len: usize) -> Result<u32, BusError<U::Error>> {
        let id = self.id(i);
        self.bus.request_read(id, ct::PRESENT_POSITION, len)
    }

    /// When the last period's READs began, on the master's clock: the time stamp its
    /// [`BusReport::request_us`] are counted from.
    pub fn period_start_us(&self) -> u32 {
        self.period_start
    }

    /// Sends the six Moving Speed values (wheel mode: bit 10 = CW, 0–1023 = fraction of the
    /// available torque, \[UM\] §3-4-3) in one SYNC_WRITE, in the order of
    /// [`BusConfig::ids`]; values are masked to 11 bits. While a fault is latched, sends the
    /// torque-off broadcast again instead (a broadcast is never acknowledged).
    #[inline(never)]
    pub fn write_commands(
        &mut self,
        moving_speed: &[u16; SERVO_COUNT],
    ) -> Result<(), BusError<U::Error>> {
        let result = if self.report.fault.is_some() {
            self.torque_off()
        } else {
            let mut entries = [(0u8, 0u16); SERVO_COUNT];
            for ((e, &id), &v) in entries.iter_mut().zip(&self.config.ids).zip(moving_speed) {
                *e = (id, v & 0x07FF);
            }
            self.bus.sync_write_u16(ct::MOVING_SPEED, &entries)
        };
        self.last_period_us = elapsed_us(self.period_start, self.bus.now_us());
        if let Err(e) = &result {
            self.latch_hardware(e.kind());
        }
        result
    }

    /// Broadcast WRITE of Torque Enable = 0 (\[EM\] *Torque Enable*): every servo goes limp.
    pub fn torque_off(&mut self) -> Result<(), BusError<U::Error>> {
        let timing = self.config.period.timing;
        self.bus.broadcast_write(ct::TORQUE_ENABLE, &[0], &timing)
    }

    /// Clears a latched fault and the silence counters; torque stays off until the caller
    /// enables it again (e.g. by running [`start`](Self::start) once more).
    pub fn clear_fault(&mut self) {
        self.report.fault = None;
        for c in &mut self.report.errors {
            c.consecutive_silent = 0;
        }
    }

    /// Attempts allowed for the next transaction: none beyond the first once the period
    /// has run past its retry cut-off.
    fn attempts_left(&self, start: u32) -> u8 {
        let spent = elapsed_us(start, self.bus.now_us());
        if spent > self.config.period.retry_cutoff_us {
            1
        } else {
            self.config.period.timing.attempts.max(1)
        }
    }

    /// Runs `op` up to `attempts` times while it fails with a retryable error, counting
    /// every failure and retry against servo `i`.
    pub(super) fn with_retries<T>(
        &mut self,
        i: usize,
        attempts: u8,
        mut op: impl FnMut(&mut Transport<U, D, C>) -> Result<T, BusError<U::Error>>,
    ) -> Result<T, BusError<U::Error>> {
        let mut tries = 0u8;
        loop {
            tries += 1;
            match op(&mut self.bus) {
                Ok(v) => return Ok(v),
                Err(e) => {
                    if let Some(c) = self.report.errors.get_mut(i) {
                        c.count(e.kind());
                    }
                    if !e.is_retryable() || tries >= attempts {
                        return Err(e);
                    }
                    if let Some(c) = self.report.errors.get_mut(i) {
                        c.retries = c.retries.saturating_add(1);
                    }
                }
            }
        }
    }

    fn record(
        &mut self,
        i: usize,
        result: Result<(StatusError, [u8; 8], bool), BusError<U::Error>>,
    ) {
        let r = &mut self.report;
        match result {
            Ok((alarm, [a, b, c, d, e, f, volts, temp], extended)) => {
                set(&mut r.feedback, i, Some(ServoRegisters([a, b, c, d, e, f])));
                set(&mut r.alarms, i, alarm);
                if extended {
                    set(&mut r.voltage, i, Some(volts));
                    set(&mut r.temperature, i, Some(temp));
                }
                if let Some(c) = r.errors.get_mut(i) {
                    c.consecutive_silent = 0;
                }
            }
            Err(e) => {
                set(&mut r.feedback, i, None);
                if let Some(c) = r.errors.get_mut(i) {
                    c.consecutive_silent = c.consecutive_silent.saturating_add(1);
                }
                if matches!(e.kind(), ErrorKind::Io | ErrorKind::Pin) {
                    self.latch_hardware(e.kind());
                }
            }
        }
    }

    fn read_voltage_round_robin(&mut self, start: u32) {
        let i = self.round_robin % SERVO_COUNT;
        self.round_robin = (i + 1) % SERVO_COUNT;
        let id = self.id(i);
        let timing = self.config.period.timing;
        let attempts = self.attempts_left(start);
        let mut buf = [0u8; 2];
        let result = self.with_retries(i, attempts, |bus| {
            bus.read(id, ct::PRESENT_VOLTAGE, &mut buf, &timing)
        });
        if result.is_ok() {
            let [v, t] = buf;
            set(&mut self.report.voltage, i, Some(v));
            set(&mut self.report.temperature, i, Some(t));
        }
    }

    /// Latches [`BusFault::ServoSilent`] for the first servo silent for too long and
    /// switches the torque off.
    fn check_silence(&mut self) {
        if self.report.fault.is_some() {
            return;
        }
        let limit = self.config.period.silent_periods.max(1);
        let silent = self
            .report
            .errors
            .iter()
            .zip(&self.config.ids)
            .find(|(c, _)| c.consecutive_silent >= limit);
        if let Some((c, &id)) = silent {
            self.report.fault = Some(BusFault::ServoSilent {
                id,
                periods: c.consecutive_silent,
                at_period: self.report.period,
            });
            let _ = self.torque_off();
        }
    }

    fn latch_hardware(&mut self, kind: ErrorKind) {
        if self.report.fault.is_none() {
            self.report.fault = Some(BusFault::Hardware {
                kind,
                at_period: self.report.period,
            });
            let _ = self.torque_off();
        }
    }
}

fn set<T>(slots: &mut [T], i: usize, value: T) {
    if let Some(s) = slots.get_mut(i) {
        *s = value;
    }
}
