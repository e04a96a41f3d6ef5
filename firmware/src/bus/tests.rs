//! The bus master against a scripted UART: the bytes it sends, what it makes of what it
//! receives (including anything at all, by property), timeouts and retries.

extern crate std;
use std::cell::{Cell, RefCell};
use std::collections::VecDeque;
use std::rc::Rc;
use std::vec::Vec;

use super::*;
use brail_protocol::control_table as ct;
use brail_protocol::decoder::{Decoder, Event, Mode};
use brail_protocol::StatusError;
use proptest::prelude::*;

/// What the scripted hardware did.
#[derive(Default)]
struct Wire {
    /// Bytes the master will receive, each at a time (µs) from the first send.
    rx: VecDeque<(u32, u8)>,
    /// Bytes the master sent, with the DE level at the time.
    tx: Vec<(u8, bool)>,
    de: bool,
    de_log: Vec<bool>,
    now: Cell<u32>,
    /// The reply script restarts at every send (a servo answering each instruction).
    script: Vec<(u32, u8)>,
    sent_at: u32,
    /// µs the master spends per byte read (a chip slower than the wire).
    read_cost: u32,
}

#[derive(Clone)]
struct Hw(Rc<RefCell<Wire>>);

#[derive(Debug, PartialEq, Eq)]
struct Never;
impl core::fmt::Display for Never {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("never")
    }
}
impl core::error::Error for Never {}
impl embedded_io::Error for Never {
    fn kind(&self) -> embedded_io::ErrorKind {
        embedded_io::ErrorKind::Other
    }
}
impl embedded_io::ErrorType for Hw {
    type Error = Never;
}
impl embedded_io::Write for Hw {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Never> {
        let mut w = self.0.borrow_mut();
        let de = w.de;
        w.tx.extend(buf.iter().map(|&b| (b, de)));
        Ok(buf.len())
    }
    fn flush(&mut self) -> Result<(), Never> {
        let mut w = self.0.borrow_mut();
        let t = w.now.get() + 10 * w.tx.len() as u32;
        w.now.set(t);
        w.sent_at = t;
        let base = t;
        let script = w.script.clone();
        w.rx = script.into_iter().map(|(dt, b)| (base + dt, b)).collect();
        Ok(())
    }
}
impl embedded_io::Read for Hw {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Never> {
        let w = self.0.borrow_mut();
        let now = w.now.get();
        drop(w);
        let mut w = self.0.borrow_mut();
        let mut n = 0;
        while n < buf.len() {
            match w.rx.front() {
                Some(&(t, b)) if t <= now => {
                    buf[n] = b;
                    n += 1;
                    w.rx.pop_front();
                    let later = w.now.get() + w.read_cost;
                    w.now.set(later);
                }
                _ => break,
            }
        }
        Ok(n)
    }
}
impl embedded_io::ReadReady for Hw {
    fn read_ready(&mut self) -> Result<bool, Never> {
        let w = self.0.borrow();
        let now = w.now.get() + 1;
        w.now.set(now);
        Ok(w.rx.front().is_some_and(|&(t, _)| t <= now))
    }
}
impl embedded_hal::digital::ErrorType for Hw {
    type Error = core::convert::Infallible;
}
impl embedded_hal::digital::OutputPin for Hw {
    fn set_low(&mut self) -> Result<(), Self::Error> {
        let mut w = self.0.borrow_mut();
        w.de = false;
        w.de_log.push(false);
        Ok(())
    }
    fn set_high(&mut self) -> Result<(), Self::Error> {
        let mut w = self.0.borrow_mut();
        w.de = true;
        w.de_log.push(true);
        Ok(())
    }
}
impl Clock for Hw {
    fn now_us(&self) -> u32 {
        self.0.borrow().now.get()
    }
}

fn hw(script: &[(u32, u8)]) -> (Hw, Transport<Hw, Hw, Hw>) {
    let h = Hw(Rc::new(RefCell::new(Wire {
        script: script.to_vec(),
        ..Default::default()
    })));
    (h.clone(), Transport::new(h.clone(), h.clone(), h))
}

/// Bytes spaced one byte time (10 µs) apart, starting `delay` µs after the instruction.
fn timed(delay: u32, bytes: &[u8]) -> Vec<(u32, u8)> {
    bytes
        .iter()
        .enumerate()
        .map(|(k, &b)| (delay + 10 * (k as u32 + 1), b))
        .collect()
}

fn timing() -> Timing {
    BusConfig::default().period.timing
}

#[test]
fn ping_sends_the_manuals_bytes_with_de_high_and_reads_the_answer() {
    let (h, mut t) = hw(&timed(20, &[0xFF, 0xFF, 0x01, 0x02, 0x00, 0xFC]));
    assert_eq!(t.ping(1, &timing()), Ok(StatusError::NONE));
    let w = h.0.borrow();
    let sent: Vec<u8> = w.tx.iter().map(|x| x.0).collect();
    assert_eq!(sent, [0xFF, 0xFF, 0x01, 0x02, 0x01, 0xFB]);
    assert!(w.tx.iter().all(|x| x.1), "every byte written with DE high");
    assert_eq!(
        w.de_log,
        [true, false],
        "DE raised, then lowered after flush"
    );
}

#[test]
fn read_returns_exactly_the_parameters_of_the_matching_reply() {
    // Noise, a reply from ID 2, then ID 1's.
    let mut bytes = std::vec![0x00, 0x13];
    bytes.extend([0xFF, 0xFF, 0x02, 0x08, 0x00, 1, 2, 3, 4, 5, 6, 0]);
    let chk2 = !(2u8 + 8 + 1 + 2 + 3 + 4 + 5 + 6);
    let n = bytes.len();
    bytes[n - 1] = chk2;
    bytes.extend([
        0xFF, 0xFF, 0x01, 0x08, 0x00, 0x00, 0x02, 0x2C, 0x05, 0x64, 0x00, 0x5F,
    ]);
    let (_h, mut t) = hw(&timed(20, &bytes));
    let mut out = [0u8; 6];
    assert_eq!(
        t.read(1, ct::PRESENT_POSITION, &mut out, &timing()),
        Ok(StatusError::NONE)
    );
    assert_eq!(out, [0x00, 0x02, 0x2C, 0x05, 0x64, 0x00]);
}

/// A reply whose bytes all arrive before the deadline is read even when decoding them takes
/// longer than their time on the wire (the ATmega128 queues them from its receive interrupt
/// and decodes at about 20 µs a byte): the deadline is on the arrival, not the decoding.
#[test]
fn a_reply_in_time_is_read_however_slowly_it_is_decoded() {
    let reply = [
        0xFF, 0xFF, 0x01, 0x08, 0x00, 0x00, 0x02, 0x2C, 0x05, 0x64, 0x00, 0x5F,
    ];
    let (h, mut t) = hw(&timed(20, &reply));
    h.0.borrow_mut().read_cost = 60;
    let mut out = [0u8; 6];
    assert_eq!(
        t.read(1, ct::PRESENT_POSITION, &mut out, &timing()),
        Ok(StatusError::NONE)
    );
    assert_eq!(out, [0x00, 0x02, 0x2C, 0x05, 0x64, 0x00]);
    let w = h.0.borrow();
    assert!(
        w.now.get() - w.sent_at > timing().reply_timeout_us(12),
        "decoded past the deadline"
    );
}

#[test]
fn no_reply_is_a_timeout_after_the_deadline() {
    let (h, mut t) = hw(&[]);
    let mut out = [0u8; 6];
    assert_eq!(
        t.read(3, 36, &mut out, &timing()),
        Err(BusError::Timeout { id: 3 })
    );
    let w = h.0.borrow();
    let waited = w.now.get() - w.sent_at;
    assert!(waited >= timing().reply_timeout_us(12), "{waited}");
    assert!(waited <= timing().reply_timeout_us(12) + 2);
}

#[test]
fn a_corrupted_reply_fails_fast_as_corrupt() {
    let mut reply =
        std::vec![0xFF, 0xFF, 0x01, 0x08, 0x00, 0x00, 0x02, 0x2C, 0x05, 0x64, 0x00, 0x5F];
    reply[7] ^= 0x10;
    let (h, mut t) = hw(&timed(20, &reply));
    let mut out = [9u8; 6];
    assert_eq!(
        t.read(1, 36, &mut out, &timing()),
        Err(BusError::Corrupt { id: 1 })
    );
    assert_eq!(out, [9; 6], "nothing copied");
    let w = h.0.borrow();
    assert!(
        w.now.get() - w.sent_at < timing().reply_timeout_us(12),
        "gave up once quiet"
    );
}

#[test]
fn refusals_are_errors_and_conditions_are_reported_with_the_data() {
    let (_h, mut t) = hw(&timed(20, &[0xFF, 0xFF, 0x01, 0x02, 0x08, 0xF4]));
    assert_eq!(
        t.write(1, 16, &[9], Ack::Required, &timing()),
        Err(BusError::Rejected {
            id: 1,
            error: StatusError::RANGE
        })
    );
    let mut r = std::vec![0xFF, 0xFF, 0x01, 0x03, 0x04, 0x30];
    r.push(!(1u8 + 3 + 4 + 0x30));
    let (_h, mut t) = hw(&timed(20, &r));
    let mut out = [0u8; 1];
    assert_eq!(
        t.read(1, 43, &mut out, &timing()),
        Ok(StatusError::OVERHEATING)
    );
    assert_eq!(out, [0x30]);
}

#[test]
fn writes_without_ack_do_not_wait_and_sync_write_is_one_broadcast_packet() {
    let (h, mut t) = hw(&[]);
    let t0 = h.0.borrow().now.get();
    assert_eq!(t.write(1, ct::LED, &[1], Ack::None, &timing()), Ok(None));
    let dt = h.0.borrow().now.get() - t0;
    assert!(
        (80..=81).contains(&dt),
        "8 bytes on the wire (+ one poll), no wait: {dt}"
    );
    h.0.borrow_mut().tx.clear();
    t.sync_write_u16(ct::MOVING_SPEED, &[(1, 0x010), (2, 0x150)])
        .unwrap();
    let sent: Vec<u8> = h.0.borrow().tx.iter().map(|x| x.0).collect();
    assert_eq!(
        sent,
        [0xFF, 0xFF, 0xFE, 0x0A, 0x83, 0x20, 0x02, 0x01, 0x10, 0x00, 0x02, 0x50, 0x01, 0xEE]
    );
    assert_eq!(
        t.write(1, ct::LED, &[], Ack::None, &timing()),
        Err(BusError::InvalidRequest)
    );
}

#[test]
fn optional_ack_accepts_silence() {
    let (_h, mut t) = hw(&[]);
    assert_eq!(t.write(1, 16, &[1], Ack::Optional, &timing()), Ok(None));
}

#[test]
fn differing_span_covers_whole_registers() {
    use super::startup::differing_span;
    let image = [0u8; 19];
    // Only the high byte of the CCW Angle Limit (9) differs: widened to 8..=9.
    let mut wanted = [0u8; 5];
    wanted[4] = 3;
    assert_eq!(differing_span(5, &wanted, &image), Some((8, 9)));
    // Only the low byte of Max Torque (14): widened to 14..=15.
    let mut wanted = [0u8; 5];
    wanted[0] = 1;
    assert_eq!(differing_span(14, &wanted, &image), Some((14, 15)));
    assert_eq!(differing_span(14, &[0; 5], &image), None);
}

/// All status packets for `id` with `len` parameters that the bytes contain.
fn valid_replies(bytes: &[u8], id: u8, len: usize) -> Vec<Vec<u8>> {
    let mut d: Decoder = Decoder::new(Mode::Status);
    let mut found = Vec::new();
    for &b in bytes {
        let mut out = d.push(b, 0).map(|o| {
            o.map(|e| match e {
                Event::Status(s) => (s.id, s.error, s.params.to_vec()),
                _ => (0xFF, StatusError::NONE, Vec::new()),
            })
        });
        while let Some(o) = out {
            if let Ok((i, e, p)) = o {
                if i == id && p.len() == len && !e.intersects(error::REFUSAL_BITS) {
                    found.push(p);
                }
            }
            out = d.poll().map(|o| {
                o.map(|e| match e {
                    Event::Status(s) => (s.id, s.error, s.params.to_vec()),
                    _ => (0xFF, StatusError::NONE, Vec::new()),
                })
            });
        }
    }
    found
}

proptest! {
    /// Any bytes at any times: the master never panics, and returns data only if the bytes
    /// contain a valid reply of the addressed servo with that data.
    #[test]
    fn never_panics_and_never_returns_garbage(
        bytes in proptest::collection::vec(any::<u8>(), 0..120),
        gaps in proptest::collection::vec(0u32..400, 0..120),
        valid_at in proptest::option::of(0usize..100),
    ) {
        let mut bytes = bytes;
        if let Some(at) = valid_at {
            let at = at.min(bytes.len());
            let good = [0xFF, 0xFF, 0x01, 0x08, 0x00, 0x00, 0x02, 0x2C, 0x05, 0x64, 0x00, 0x5F];
            bytes.splice(at..at, good);
        }
        let mut t_us = 0;
        let script: Vec<(u32, u8)> = bytes.iter().enumerate().map(|(k, &b)| {
            t_us += 10 + gaps.get(k).copied().unwrap_or(0);
            (t_us, b)
        }).collect();
        let (_h, mut t) = hw(&script);
        let mut out = [0u8; 6];
        match t.read(1, 36, &mut out, &timing()) {
            Ok(_) => {
                let valid = valid_replies(&bytes, 1, 6);
                prop_assert!(valid.iter().any(|v| v[..] == out[..]), "{out:?} not among {valid:?}");
            }
            Err(e) => prop_assert!(matches!(e.kind(), ErrorKind::Timeout | ErrorKind::Corrupt | ErrorKind::Unexpected | ErrorKind::Rejected)),
        }
    }
}

#[test]
fn servo_readings_assemble_the_feedback_words_and_keep_the_voltages() {
    let mut r = BusReport::empty();
    r.feedback[1] = Some(ServoRegisters([0x00, 0x02, 0x05, 0x04, 0xFF, 0x03]));
    r.voltage[1] = Some(180);
    let s = r.servo_readings();
    assert_eq!(s.feedback[0], None);
    let f = s.feedback[1].expect("servo 2 answered");
    assert_eq!(
        (f.present_position, f.present_speed, f.present_load),
        (0x200, 0x405, 0x3FF)
    );
    assert_eq!(s.voltage, r.voltage);
}
