//! The bus master's error type, in the style of `embedded-hal` (`kind()` for generic code).

use brail_protocol::StatusError;
use core::fmt;

/// What went wrong with a bus transaction. `E` is the UART's error type.
///
/// The master never returns data it could not validate: every `Ok` comes from a
/// checksum-valid status packet of the addressed ID with exactly the expected length.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BusError<E> {
    /// The UART (`embedded_io`) failed.
    Io(E),
    /// The RS-485 direction pin (`embedded_hal::digital::OutputPin`) failed.
    Pin(embedded_hal::digital::ErrorKind),
    /// The UART accepted no bytes (`write` returned 0).
    WriteZero,
    /// No complete reply from `id` before the deadline, and nothing that looked like one.
    Timeout {
        /// The servo addressed.
        id: u8,
    },
    /// Bytes arrived but no valid packet: checksum or framing errors.
    Corrupt {
        /// The servo addressed.
        id: u8,
    },
    /// A valid packet, but from another ID or with a parameter count that does not match
    /// the request.
    Unexpected {
        /// The servo addressed.
        id: u8,
    },
    /// The servo answered with an error bit that means the instruction was not carried out
    /// (range, instruction or checksum error, \[UM\] §3-3).
    Rejected {
        /// The servo addressed.
        id: u8,
        /// Its error byte.
        error: StatusError,
    },
    /// The request itself cannot be encoded (empty data, too long, bad ID).
    InvalidRequest,
}

/// The class of a [`BusError`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ErrorKind {
    /// UART failure.
    Io,
    /// Direction pin failure.
    Pin,
    /// No reply.
    Timeout,
    /// A reply that did not decode.
    Corrupt,
    /// A reply that did not fit the request.
    Unexpected,
    /// The servo refused the instruction.
    Rejected,
    /// A request that cannot be sent.
    InvalidRequest,
}

/// The status bits that mean the servo did not carry the instruction out; the others
/// (voltage, angle limit, overheating, overload) are conditions reported alongside valid
/// data.
pub const REFUSAL_BITS: StatusError = StatusError::from_bits(
    StatusError::RANGE.bits() | StatusError::CHECKSUM.bits() | StatusError::INSTRUCTION.bits(),
);

impl<E> BusError<E> {
    /// The class of this error.
    pub fn kind(&self) -> ErrorKind {
        match self {
            BusError::Io(_) | BusError::WriteZero => ErrorKind::Io,
            BusError::Pin(_) => ErrorKind::Pin,
            BusError::Timeout { .. } => ErrorKind::Timeout,
            BusError::Corrupt { .. } => ErrorKind::Corrupt,
            BusError::Unexpected { .. } => ErrorKind::Unexpected,
            BusError::Rejected { .. } => ErrorKind::Rejected,
            BusError::InvalidRequest => ErrorKind::InvalidRequest,
        }
    }

    /// True for the errors a retry can cure: no reply, a corrupted or mismatched reply, and
    /// a refusal. The servo's checksum error says it saw a corrupted instruction; its range
    /// and instruction errors can be one too: a LEN corrupted one too high makes it take the
    /// checksum as one more parameter and the next packet's 0xFF header byte as the checksum,
    /// which then checks out (docs/bus.md §4, *The LEN + 1 alias*). A refusal that is real
    /// comes again, and the attempts are bounded.
    pub fn is_retryable(&self) -> bool {
        matches!(
            self,
            BusError::Timeout { .. }
                | BusError::Corrupt { .. }
                | BusError::Unexpected { .. }
                | BusError::Rejected { .. }
        )
    }
}

impl<E: fmt::Debug> fmt::Display for BusError<E> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BusError::Io(e) => write!(f, "UART error: {e:?}"),
            BusError::Pin(k) => write!(f, "direction pin error: {k:?}"),
            BusError::WriteZero => f.write_str("UART accepted no bytes"),
            BusError::Timeout { id } => write!(f, "servo {id}: no reply"),
            BusError::Corrupt { id } => write!(f, "servo {id}: corrupted reply"),
            BusError::Unexpected { id } => write!(f, "servo {id}: reply does not fit the request"),
            BusError::Rejected { id, error } => write!(f, "servo {id} refused: {error}"),
            BusError::InvalidRequest => f.write_str("request cannot be encoded"),
        }
    }
}

impl<E: fmt::Debug> core::error::Error for BusError<E> {}
