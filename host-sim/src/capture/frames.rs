//! From byte runs to packets: decode (resynchronising on noise), tell instructions from
//! status replies where the capture has one channel, pair each instruction with its reply,
//! and report checksum errors, timeouts and unexpected replies with their timestamps.

use super::{Capture, Direction};
use brail_protocol::control_table;
use brail_protocol::decoder::{Decoder, Event, Mode};
use brail_protocol::packet::{DecodeError, Frame, Instruction};
use brail_protocol::BROADCAST_ID;
use serde::Serialize;

/// One packet seen on the bus.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Packet {
    /// Time of the run the packet ended in, s.
    pub t: f64,
    /// Tx for instructions, Rx for status replies (inferred on single-channel captures).
    pub direction: &'static str,
    pub id: u8,
    /// Instruction code, or the status error byte.
    pub code: u8,
    pub params: Vec<u8>,
    /// When its last byte was on the wire, s, where the capture tells: it opened its run (its
    /// own start plus its length), or closed a run with per-byte times. In a single-channel
    /// import a reply and the next request may share a run, so a packet may do neither.
    #[serde(skip)]
    pub wire_end: Option<f64>,
}

impl Packet {
    pub fn is_instruction(&self) -> bool {
        self.direction == "TX"
    }

    /// When its last byte was on the wire, s: [`Self::wire_end`] where known, else its run's
    /// time plus its length (too early for a packet in the middle of a joined run).
    pub fn end(&self) -> f64 {
        self.wire_end.unwrap_or(self.t + wire_time(&self.params))
    }

    /// The parsed instruction (None for a status reply or an unparsable instruction).
    pub fn instruction(&self) -> Option<Instruction<'_>> {
        if !self.is_instruction() {
            return None;
        }
        Instruction::parse(self.code, &self.params).ok()
    }
}

/// Something wrong on the bus, with its time.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BusIssue {
    pub t: f64,
    /// "checksum", "bad_length", "bad_id", "overflow", "truncated", "gap", "timeout",
    /// "unexpected_reply".
    pub kind: &'static str,
    pub detail: String,
}

/// An instruction and the status reply it got, if any.
#[derive(Clone, Debug, PartialEq)]
pub struct Exchange {
    /// Index into [`Decoded::packets`] of the instruction.
    pub instruction: usize,
    /// Index of its reply.
    pub reply: Option<usize>,
}

/// The decoded capture.
#[derive(Clone, Debug, Default)]
pub struct Decoded {
    pub packets: Vec<Packet>,
    pub exchanges: Vec<Exchange>,
    pub issues: Vec<BusIssue>,
}

impl Decoded {
    pub fn count(&self, kind: &str) -> usize {
        self.issues.iter().filter(|i| i.kind == kind).count()
    }
}

/// Decodes every run, infers directions, pairs instructions with replies.
pub fn decode(capture: &Capture) -> Decoded {
    let mut out = Decoded::default();
    // One decoder per direction so that a TX run never splices into an RX frame.
    let mut decoders = [
        Decoder::<256>::new(Mode::Raw),
        Decoder::<256>::new(Mode::Raw),
        Decoder::<256>::new(Mode::Raw),
    ];
    // When each decoder was last fed: where a frame it leaves unfinished started, near enough.
    let mut fed_at = [0.0; 3];
    let mut pairing = Pairing::default();
    for run in &capture.runs {
        let which = match run.direction {
            Direction::Tx => 0,
            Direction::Rx => 1,
            Direction::Unknown => 2,
            // Not bus traffic: the replay compares these with its own (replay.rs).
            Direction::Telemetry => continue,
        };
        // A frame left unfinished is over once the other side talks (half duplex), or when
        // a run opens with a header after the line was idle (one stream, single channel).
        // Kept open, it would take the next frame's header as its missing bytes (a LEN one too
        // high even checks out with the header's 0xFF as its checksum).
        let other = [1, 0].get(which).copied();
        let own = run.bytes.starts_with(&[0xFF, 0xFF]).then_some(which);
        for k in [other, own].into_iter().flatten() {
            if let Some(d) = decoders.get_mut(k).filter(|d| !d.is_idle()) {
                d.reset();
                out.issues.push(issue(fed_at[k], DecodeError::Truncated));
            }
        }
        fed_at[which] = run.t;
        // Time in µs for the decoder's 100 ms gap rule (wraps after 71 min; gaps stay right).
        let now_us = (run.t * 1e6) as u64 as u32;
        let mut frames = Vec::new();
        decoders[which].feed(&run.bytes, now_us, |ev| match ev {
            Ok(Event::Frame(f)) => frames.push(Ok(owned(&f))),
            Ok(_) => {}
            Err(e) => frames.push(Err(e)),
        });
        let n = frames.len();
        for (k, f) in frames.into_iter().enumerate() {
            match f {
                Ok((id, code, params)) => {
                    let at = (run.t, frame_end(run, (k, n), &params));
                    pairing.packet(&mut out, at, run.direction, id, code, params)
                }
                Err(e) => out.issues.push(issue(run.t, e)),
            }
        }
    }
    pairing.finish(&mut out);
    out
}

/// A frame's time on the wire: FF FF, ID, LEN, instruction or error, parameters, checksum.
fn wire_time(params: &[u8]) -> f64 {
    (6 + params.len()) as f64 * super::BYTE_S
}

/// When frame `k` of the `n` decoded from `run` ended, where the run tells (see
/// [`Packet::wire_end`]); a run's `end` is its last byte's start.
fn frame_end(run: &super::ByteRun, (k, n): (usize, usize), params: &[u8]) -> Option<f64> {
    if k == 0 {
        Some(run.t + wire_time(params))
    } else if k + 1 == n && run.end > run.t {
        Some(run.end + super::BYTE_S)
    } else {
        None
    }
}

fn owned(f: &Frame<'_>) -> (u8, u8, Vec<u8>) {
    (f.id, f.code, f.params.to_vec())
}

fn issue(t: f64, e: DecodeError) -> BusIssue {
    let kind = match e {
        DecodeError::Checksum { .. } => "checksum",
        DecodeError::BadLength { .. } => "bad_length",
        DecodeError::Overflow { .. } => "overflow",
        DecodeError::BadId { .. } => "bad_id",
        DecodeError::Truncated => "truncated",
        _ => "gap",
    };
    BusIssue {
        t,
        kind,
        detail: format!("{e:?}"),
    }
}

/// Whether an instruction certainly gets a reply (READ, PING to one ID reply at every
/// Status Return Level but 0), may get one (other unicast instructions reply only at level
/// 2), or never does (broadcast).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Reply {
    Certain,
    Maybe,
    Never,
}

/// Whether an instruction gets a reply, and the reply's parameter count (a READ's length,
/// else none).
fn reply_rule(id: u8, code: u8, params: &[u8]) -> (Reply, usize) {
    if id == BROADCAST_ID {
        return (Reply::Never, 0);
    }
    match Instruction::parse(code, params) {
        Ok(Instruction::Read { length, .. }) => (Reply::Certain, length as usize),
        Ok(Instruction::Ping) => (Reply::Certain, 0),
        _ => (Reply::Maybe, 0),
    }
}

/// An instruction that may still get a reply.
#[derive(Clone, Copy)]
struct Waiting {
    /// Its index in [`Decoded::packets`].
    instruction: usize,
    id: u8,
    rule: Reply,
    /// The reply's parameter count.
    reply_params: usize,
}

#[derive(Default)]
struct Pairing {
    /// The last instruction that may still get a reply.
    pending: Option<Waiting>,
}

impl Pairing {
    fn packet(
        &mut self,
        out: &mut Decoded,
        (t, wire_end): (f64, Option<f64>),
        dir: Direction,
        id: u8,
        code: u8,
        params: Vec<u8>,
    ) {
        let is_status = match dir {
            Direction::Tx => false,
            Direction::Rx => true,
            Direction::Unknown | Direction::Telemetry => self.looks_like_status(id, code, &params),
        };
        let index = out.packets.len();
        let direction = if is_status { "RX" } else { "TX" };
        if is_status {
            match self.pending.take() {
                Some(w) if w.id == id => {
                    out.exchanges.push(Exchange {
                        instruction: w.instruction,
                        reply: Some(index),
                    });
                }
                other => {
                    self.close(out, other);
                    out.issues.push(BusIssue {
                        t,
                        kind: "unexpected_reply",
                        detail: format!("status from ID {id} with no instruction waiting for it"),
                    });
                }
            }
        } else {
            let previous = self.pending.take();
            self.close(out, previous);
            let (rule, reply_params) = reply_rule(id, code, &params);
            if rule == Reply::Never {
                out.exchanges.push(Exchange {
                    instruction: index,
                    reply: None,
                });
            } else {
                self.pending = Some(Waiting {
                    instruction: index,
                    id,
                    rule,
                    reply_params,
                });
            }
        }
        out.packets.push(Packet {
            t,
            direction,
            id,
            code,
            params,
            wire_end,
        });
    }

    /// A single-channel frame is a status reply if an instruction to that ID is waiting for
    /// one and the frame has the reply's parameter count, or if it is not a well-formed
    /// instruction (status error bytes are mostly 0, which no instruction uses). So a retry
    /// of a READ, which a reply's count cannot match, is the instruction it is.
    fn looks_like_status(&self, id: u8, code: u8, params: &[u8]) -> bool {
        if id == BROADCAST_ID {
            return false;
        }
        if matches!(self.pending, Some(w) if w.id == id && w.reply_params == params.len()) {
            return true;
        }
        Instruction::parse(code, params).is_err()
    }

    /// An instruction whose reply window closed: paired with nothing, a timeout if the
    /// reply was certain.
    fn close(&mut self, out: &mut Decoded, pending: Option<Waiting>) {
        if let Some(w) = pending {
            out.exchanges.push(Exchange {
                instruction: w.instruction,
                reply: None,
            });
            if w.rule == Reply::Certain {
                let t = out.packets.get(w.instruction).map_or(0.0, |p| p.t);
                out.issues.push(BusIssue {
                    t,
                    kind: "timeout",
                    detail: format!("no reply from ID {}", w.id),
                });
            }
        }
    }

    fn finish(&mut self, out: &mut Decoded) {
        let pending = self.pending.take();
        self.close(out, pending);
        out.exchanges.sort_by_key(|e| e.instruction);
    }
}

/// Registers 36..41 of one servo as read in one period.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Feedback {
    /// Time of the reply, s: when the servo's registers held these values.
    pub t: f64,
    /// When the READ that asked for them was out (its last byte on the wire), s: what the
    /// bus master reports as the request's time (`ServoReadings::request_us`); `None` where
    /// the capture does not tell ([`Packet::wire_end`]).
    pub request_end: Option<f64>,
    pub present_position: u16,
    pub present_speed: u16,
    pub present_load: u16,
}

/// What one 100 Hz period carried: the feedback each ID returned, the supply voltage
/// where it was read, and the Moving Speed commands of the SYNC_WRITE that closed it.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Period {
    /// Time of the period's first READ (or of its SYNC_WRITE if it read nothing), s.
    pub t: f64,
    /// Indexed by ID (0..=253); BRAIL uses 1..=6.
    pub feedback: Vec<(u8, Feedback)>,
    pub voltage: Vec<(u8, u8)>,
    pub commands: Vec<(u8, u16)>,
    /// When the SYNC_WRITE's last byte was on the wire, s: the servos act from then on.
    pub commands_t: Option<f64>,
}

/// Splits the exchanges into periods. A period starts with the READ of the first servo
/// (ID 1) and normally ends with a SYNC_WRITE of Moving Speed; when that SYNC_WRITE was lost
/// on the line, the next READ of ID 1 starts the next period anyway (the period then has no
/// logged commands). `Period::t` is the time of the period's first READ: a READ of ID 1
/// straight after an unanswered one is its retry, not a new period.
pub fn periods(decoded: &Decoded) -> Vec<Period> {
    let mut out = Vec::new();
    let mut cur: Option<Period> = None;
    let mut last_read = None;
    for ex in &decoded.exchanges {
        let Some(p) = decoded.packets.get(ex.instruction) else {
            continue;
        };
        match p.instruction() {
            Some(Instruction::Read { address, length }) => {
                let retry = last_read == Some(FIRST_ID)
                    && cur.as_ref().is_some_and(|c| c.feedback.is_empty());
                last_read = Some(p.id);
                if p.id == FIRST_ID && !retry {
                    // A new period; what came before without feedback (start-up) is dropped.
                    out.extend(cur.take().filter(|c| !c.feedback.is_empty()));
                }
                let c = cur.get_or_insert_with(|| Period {
                    t: p.t,
                    ..Default::default()
                });
                if let Some(reply) = ex.reply.and_then(|r| decoded.packets.get(r)) {
                    read_reply(c, p.id, (address, length), reply, p.wire_end);
                }
            }
            Some(Instruction::SyncWrite(sw))
                if sw.address == control_table::MOVING_SPEED && sw.data_len == 2 =>
            {
                let mut c = cur.take().unwrap_or(Period {
                    t: p.t,
                    ..Default::default()
                });
                for (id, data) in sw.entries() {
                    if let [lo, hi] = data {
                        c.commands.push((id, u16::from_le_bytes([*lo, *hi])));
                    }
                }
                c.commands_t = Some(p.end());
                out.push(c);
                last_read = None;
            }
            _ => {}
        }
    }
    out.extend(cur.filter(|c| !c.feedback.is_empty()));
    out
}

/// The servo read first in every period (BRAIL's IDs run 1..=6).
const FIRST_ID: u8 = 1;

fn read_reply(
    cur: &mut Period,
    id: u8,
    (address, length): (u8, u8),
    reply: &Packet,
    request_end: Option<f64>,
) {
    let data = reply.params.as_slice();
    if data.len() != length as usize {
        return;
    }
    let at = |reg: u8| -> Option<&[u8]> {
        let off = reg.checked_sub(address)? as usize;
        data.get(off..off + 2)
    };
    let word = |reg: u8| at(reg).map(|b| u16::from_le_bytes([b[0], b[1]]));
    if let (Some(p), Some(s), Some(l)) = (word(36), word(38), word(40)) {
        cur.feedback.push((
            id,
            Feedback {
                t: reply.t,
                request_end,
                present_position: p,
                present_speed: s,
                present_load: l,
            },
        ));
    }
    if let Some(v) = control_table::PRESENT_VOLTAGE
        .checked_sub(address)
        .and_then(|o| data.get(o as usize))
    {
        cur.voltage.push((id, *v));
    }
}
