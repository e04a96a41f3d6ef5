//! One transaction at a time on the half-duplex bus: raise the RS-485 driver, send, wait
//! for the last stop bit, release the line, and (if a reply is due) decode it before a
//! deadline. Every instruction of the RX-64 that the firmware uses is here.

use super::clock::{Clock, Deadline};
use super::config::Timing;
use super::error::{BusError, REFUSAL_BITS};
use brail_protocol::decoder::{Decoder, Event, Mode};
use brail_protocol::packet::{decode_status, encode_sync_write_u16, opcode};
use brail_protocol::{encode_instruction, Instruction, StatusError, BROADCAST_ID};
use embedded_hal::digital::OutputPin;
use embedded_io::{Read, ReadReady, Write};

/// Largest status packet the master accepts: LEN ≤ 62, i.e. a READ of up to 60 bytes (the
/// whole 50-byte control table fits).
pub const RX_CAPACITY: usize = 64;
/// Largest instruction packet the master sends (a SYNC_WRITE to six servos is 26 bytes).
pub const TX_CAPACITY: usize = 64;

/// Bytes of a READ instruction packet: FF FF, ID, LEN = 4, 0x02, address, length, checksum
/// (\[UM\] §3-5-1).
pub const READ_PACKET_LEN: u32 = 8;

/// Whether a reply follows an instruction (the master knows the Status Return Level it
/// configured; during start-up it may not).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ack {
    /// No reply (Status Return Level below what the instruction needs, or broadcast).
    None,
    /// A reply must come.
    Required,
    /// A reply may come: wait for it until the deadline, no error if none does.
    Optional,
}

/// The bus: UART, direction pin and clock, plus the reply decoder.
pub struct Transport<U, D, C> {
    uart: U,
    de: D,
    clock: C,
    rx: Decoder<RX_CAPACITY>,
    tx: [u8; TX_CAPACITY],
    stale_bytes: u32,
}

type Result<T, U> = core::result::Result<T, BusError<<U as embedded_io::ErrorType>::Error>>;

impl<U, D, C> Transport<U, D, C>
where
    U: Read + Write + ReadReady,
    D: OutputPin,
    C: Clock,
{
    /// Takes the UART (8N1 at the bus baud), the driver-enable pin (high = transmit; low at
    /// rest so the servos can answer) and the clock.
    pub fn new(uart: U, de: D, clock: C) -> Self {
        Transport {
            uart,
            de,
            clock,
            rx: Decoder::new(Mode::Status),
            tx: [0; TX_CAPACITY],
            stale_bytes: 0,
        }
    }

    /// Gives the parts back.
    pub fn release(self) -> (U, D, C) {
        (self.uart, self.de, self.clock)
    }

    /// The clock.
    pub fn clock(&self) -> &C {
        &self.clock
    }

    /// Microseconds now.
    pub fn now_us(&self) -> u32 {
        self.clock.now_us()
    }

    /// Bytes found waiting before a transaction and thrown away (late replies, noise).
    pub fn stale_bytes(&self) -> u32 {
        self.stale_bytes
    }

    /// Busy-waits until `deadline`, keeping the receive buffer drained.
    pub fn wait_until(&mut self, deadline: Deadline) -> Result<(), U> {
        while !deadline.expired(self.clock.now_us()) {
            self.drain()?;
        }
        Ok(())
    }

    /// PING `id`: the servo answers whatever its Status Return Level (\[UM\] §3-5-5).
    /// Returns its error byte.
    pub fn ping(&mut self, id: u8, timing: &Timing) -> Result<StatusError, U> {
        self.transact(id, &Instruction::Ping, Ack::Required, &mut [], timing)
            .map(|e| e.unwrap_or(StatusError::NONE))
    }

    /// READ `out.len()` bytes at `address` of `id` into `out` (\[UM\] §3-5-1). `out` is
    /// written only on success; returns the servo's error byte (condition bits only: a
    /// refusal is an error).
    pub fn read(
        &mut self,
        id: u8,
        address: u8,
        out: &mut [u8],
        timing: &Timing,
    ) -> Result<StatusError, U> {
        self.request_read(id, address, out.len())?;
        self.read_reply(id, out, timing)
    }

    /// [`Self::read`]'s request alone: READ `len` bytes at `address` of `id`. Its reply is
    /// then collected by [`Self::read_reply`], before any other transaction. A READ of the
    /// broadcast ID is refused: no servo answers one (\[UM\] §3-3). Returns when it started,
    /// on the master's clock: its last stop bit is out [`READ_PACKET_LEN`] byte times later
    /// (what the wire does; a clock read after the direction line drops may be later, as on
    /// the QEMU board, whose line returns only once the answer is in).
    pub fn request_read(&mut self, id: u8, address: u8, len: usize) -> Result<u32, U> {
        if id == BROADCAST_ID {
            return Err(BusError::InvalidRequest);
        }
        let length = u8::try_from(len).map_err(|_| BusError::InvalidRequest)?;
        let read = Instruction::Read { address, length };
        let n =
            encode_instruction(id, &read, &mut self.tx).map_err(|_| BusError::InvalidRequest)?;
        let start = self.clock.now_us();
        self.send(n)?;
        Ok(start)
    }

    /// The reply of `id` to the READ [`Self::request_read`] just sent: `out.len()` bytes
    /// into `out` (written only on success), the servo's error byte returned.
    pub fn read_reply(
        &mut self,
        id: u8,
        out: &mut [u8],
        timing: &Timing,
    ) -> Result<StatusError, U> {
        let deadline = Deadline::after(self.clock.now_us(), reply_timeout_us(out, timing));
        self.receive(id, out, deadline, timing)
    }

    /// WRITE `data` at `address` of `id` (\[UM\] §3-5-2); `ack` says whether a status packet
    /// follows. Returns the servo's error byte if it answered.
    pub fn write(
        &mut self,
        id: u8,
        address: u8,
        data: &[u8],
        ack: Ack,
        timing: &Timing,
    ) -> Result<Option<StatusError>, U> {
        let write = Instruction::Write { address, data };
        self.transact(id, &write, ack, &mut [], timing)
    }

    /// REG_WRITE: as WRITE, executed at the next ACTION (\[UM\] §3-5-3).
    pub fn reg_write(
        &mut self,
        id: u8,
        address: u8,
        data: &[u8],
        ack: Ack,
        timing: &Timing,
    ) -> Result<Option<StatusError>, U> {
        let write = Instruction::RegWrite { address, data };
        self.transact(id, &write, ack, &mut [], timing)
    }

    /// ACTION to every servo (broadcast, no reply; \[UM\] §3-5-4).
    pub fn action(&mut self, timing: &Timing) -> Result<(), U> {
        self.transact(
            BROADCAST_ID,
            &Instruction::Action,
            Ack::None,
            &mut [],
            timing,
        )
        .map(|_| ())
    }

    /// WRITE to every servo at once (broadcast, no reply).
    pub fn broadcast_write(&mut self, address: u8, data: &[u8], timing: &Timing) -> Result<(), U> {
        let write = Instruction::Write { address, data };
        self.transact(BROADCAST_ID, &write, Ack::None, &mut [], timing)
            .map(|_| ())
    }

    /// SYNC_WRITE of one 2-byte register to several servos (\[UM\] §3-5-7): broadcast, no
    /// reply.
    pub fn sync_write_u16(&mut self, address: u8, entries: &[(u8, u16)]) -> Result<(), U> {
        let n = encode_sync_write_u16(address, entries, &mut self.tx)
            .map_err(|_| BusError::InvalidRequest)?;
        self.send(n)
    }

    /// Sends one instruction and collects its reply (parameters into `out`, which must be
    /// exactly as long as the reply's parameters).
    fn transact(
        &mut self,
        id: u8,
        instruction: &Instruction<'_>,
        ack: Ack,
        out: &mut [u8],
        timing: &Timing,
    ) -> Result<Option<StatusError>, U> {
        let n = encode_instruction(id, instruction, &mut self.tx)
            .map_err(|_| BusError::InvalidRequest)?;
        self.send(n)?;
        if ack == Ack::None || id == BROADCAST_ID {
            return Ok(None);
        }
        let deadline = Deadline::after(self.clock.now_us(), reply_timeout_us(out, timing));
        match self.receive(id, out, deadline, timing) {
            Ok(e) => Ok(Some(e)),
            Err(BusError::Timeout { .. }) if ack == Ack::Optional => Ok(None),
            Err(e) => Err(e),
        }
    }

    /// Transmits `tx[..n]`: DE high, write, flush (returns after the last stop bit), DE low.
    /// DE is lowered even if the UART failed.
    fn send(&mut self, n: usize) -> Result<(), U> {
        self.drain()?;
        self.de.set_high().map_err(pin_error)?;
        let sent = self.write_bytes(n);
        let released = self.de.set_low().map_err(pin_error);
        sent?;
        released
    }

    fn write_bytes(&mut self, n: usize) -> Result<(), U> {
        let mut bytes = self.tx.get(..n).ok_or(BusError::InvalidRequest)?;
        while !bytes.is_empty() {
            match self.uart.write(bytes) {
                Ok(0) => return Err(BusError::WriteZero),
                Ok(k) => bytes = bytes.get(k..).unwrap_or(&[]),
                Err(e) => return Err(BusError::Io(e)),
            }
        }
        self.uart.flush().map_err(BusError::Io)
    }

    /// Throws away whatever is in the receive buffer (late replies, noise).
    fn drain(&mut self) -> Result<(), U> {
        let mut junk = [0u8; 16];
        while self.uart.read_ready().map_err(BusError::Io)? {
            let k = self.uart.read(&mut junk).map_err(BusError::Io)?;
            if k == 0 {
                break;
            }
            self.stale_bytes = self.stale_bytes.saturating_add(k as u32);
        }
        self.rx.reset();
        Ok(())
    }

    /// Decodes bytes until the status packet of `id` with `out.len()` parameters, or the
    /// deadline. After bytes that do not decode, gives up once the line is quiet for
    /// `timing.quiet_after_error_us`.
    fn receive(
        &mut self,
        id: u8,
        out: &mut [u8],
        limit: Deadline,
        timing: &Timing,
    ) -> Result<StatusError, U> {
        let mut chunk = [0u8; 16];
        // The reply's bytes collected first, when they fit: if they are exactly the reply
        // (the rule on a good line), one slice decode takes it. On the ATmega128 that is
        // ≈ 50 µs sooner after its last byte than the decoder's byte-by-byte path, which
        // falls behind the wire (docs/firmware.md §10, round 14). Anything else (noise, a
        // late or foreign packet, bytes missing at the deadline) goes through the decoder.
        let mut held = 0;
        if let Some(reply) = chunk.get_mut(..6 + out.len()) {
            held = self.collect(reply, limit)?;
            if held == reply.len() {
                if let Ok(status) = decode_status(reply) {
                    if let Verdict::Done(result) = classify(id, out)(Ok(Event::Status(status))) {
                        return result.map_err(|e| e.into_error(id));
                    }
                }
            }
        }
        let mut deadline = limit;
        let mut garbage = false;
        let mut mismatched = false;
        let mut now = self.clock.now_us();
        loop {
            // The deadline is on the bytes' arrival, not on their decoding: bytes already
            // received are decoded first (on the ATmega128 a byte's decoding takes longer than
            // its 10 µs on the wire, and the board queues them). So the clock is read only
            // while waiting (≈ 150 cycles a reading on the ATmega128); a queued byte's time,
            // for the decoder's 100 ms inter-byte rule, is the last reading, older by at most
            // the queue's decoding.
            let k = if held > 0 {
                core::mem::take(&mut held)
            } else if self.uart.read_ready().map_err(BusError::Io)? {
                self.uart.read(&mut chunk).map_err(BusError::Io)?
            } else {
                now = self.clock.now_us();
                if deadline.expired(now) {
                    return Err(if mismatched {
                        BusError::Unexpected { id }
                    } else if garbage {
                        BusError::Corrupt { id }
                    } else {
                        BusError::Timeout { id }
                    });
                }
                continue;
            };
            // The bytes read together, through the decoder's slice path (one gap check and
            // no queue for them all), one event at a time.
            let mut input = chunk.get(..k).unwrap_or(&[]);
            loop {
                let (used, event) = self.rx.decode(input, now);
                input = input.get(used..).unwrap_or(&[]);
                match event.map(classify(id, out)) {
                    None => break,
                    Some(Verdict::Done(result)) => return result.map_err(|e| e.into_error(id)),
                    Some(Verdict::Other) => mismatched = true,
                    Some(Verdict::Garbage) => garbage = true,
                }
            }
            if garbage || mismatched {
                let quiet = Deadline::after(self.clock.now_us(), timing.quiet_after_error_us);
                deadline = limit.min(quiet);
            }
        }
    }

    /// Reads bytes into `buf` until it is full or `limit` has passed; returns how many.
    fn collect(&mut self, buf: &mut [u8], limit: Deadline) -> Result<usize, U> {
        let mut n = 0;
        while let Some(rest) = buf.get_mut(n..).filter(|r| !r.is_empty()) {
            let got = if self.uart.read_ready().map_err(BusError::Io)? {
                self.uart.read(rest).map_err(BusError::Io)?
            } else {
                0
            };
            if got == 0 && limit.expired(self.clock.now_us()) {
                break;
            }
            n += got;
        }
        Ok(n)
    }
}

/// The deadline of a status packet with `out.len()` parameters, from the end of the request.
fn reply_timeout_us(out: &[u8], timing: &Timing) -> u32 {
    timing.reply_timeout_us(6 + out.len() as u32)
}

/// What one decoder output means for the transaction.
enum Verdict {
    /// The reply: its error byte, or the refusal.
    Done(core::result::Result<StatusError, Refusal>),
    /// A valid packet that is not the reply.
    Other,
    /// Bytes that did not decode.
    Garbage,
}

struct Refusal(StatusError);

impl Refusal {
    fn into_error<E>(self, id: u8) -> BusError<E> {
        BusError::Rejected { id, error: self.0 }
    }
}

/// Judges one decoder output against the request (`id`, `out.len()` parameters) and copies
/// the parameters of the reply into `out`.
fn classify<'o>(
    id: u8,
    out: &'o mut [u8],
) -> impl FnMut(brail_protocol::decoder::Output<'_>) -> Verdict + 'o {
    move |event| match event {
        Ok(Event::Status(s)) if s.id == id => {
            if s.error.intersects(REFUSAL_BITS) {
                Verdict::Done(Err(Refusal(s.error)))
            } else if s.params.len() == out.len() {
                out.copy_from_slice(s.params);
                Verdict::Done(Ok(s.error))
            } else {
                Verdict::Other
            }
        }
        Ok(_) => Verdict::Other,
        Err(_) => Verdict::Garbage,
    }
}

fn pin_error<P: embedded_hal::digital::Error, E>(e: P) -> BusError<E> {
    BusError::Pin(e.kind())
}

/// The instruction codes the master sends (for documentation and tests).
pub const USED_OPCODES: [u8; 6] = [
    opcode::PING,
    opcode::READ,
    opcode::WRITE,
    opcode::REG_WRITE,
    opcode::ACTION,
    opcode::SYNC_WRITE,
];
