//! The wire link between the companion computer and the co-processor, and recorded logs.
//!
//! DESIGN.md, "Deployment": the navigator runs on a co-processor, fed by the companion
//! computer that runs perception. The paper ran everything in one ROS graph and had no such
//! link; this module is ours.
//!
//! - [`message`]: what travels: [`Uplink`] events in, [`Downlink`] commands out.
//! - [`frame`]: how: postcard body, protocol version, sequence number, CRC-32, COBS framing
//!   with a zero delimiter; [`Decoder`] for byte streams.
//! - [`log`]: recorded event logs (`.vplog`) and [`Replay`], the loop host and firmware share.
//!
//! ## No-panic contract
//!
//! Nothing in this module panics or allocates, whatever bytes it is given: every buffer is a
//! fixed array or a `heapless` vector of a named capacity ([`MAX_FRAME`], [`BATCH_CAPACITY`]),
//! every slice access is checked, and every problem is a [`WireError`] value. A bad CRC, a
//! frame too long or too short, a broken COBS encoding, another protocol version, a body that
//! does not decode and a gap in the sequence numbers are each an error value, and each is
//! counted in [`WireStats`]. The decoder resynchronises at the next zero byte after any error.
//! The contract is tested with proptest (random bytes, random event streams) and fuzzed
//! (`cargo xtask fuzz`).

pub mod frame;
pub mod log;
pub mod message;

pub use frame::{
    Decoder, Gap, MAX_FRAME, MAX_PAYLOAD, PROTOCOL_VERSION, Received, WireStats, encode,
};
pub use log::{LOG_MAGIC, LogHeader, LogRecord, LogWriter, Replay, ReplayError};
pub use message::{BATCH_CAPACITY, Downlink, Summary, Uplink, WireEvent};

/// What is wrong with a frame, or why one could not be made.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum WireError {
    /// The COBS encoding is broken.
    Cobs,
    /// The frame is longer than [`MAX_FRAME`] or too short for a header and CRC, or the
    /// message does not fit [`MAX_PAYLOAD`].
    Length,
    /// The CRC does not match: bytes were corrupted.
    Crc,
    /// The frame has this protocol version, not [`PROTOCOL_VERSION`].
    Version(u8),
    /// The CRC matched but the body is not the expected message.
    Malformed,
    /// Frames were lost or repeated before this one.
    Gap(Gap),
    /// The output buffer is too small for the frame.
    BufferTooSmall,
    /// An observation batch holds more than [`BATCH_CAPACITY`] observations.
    BatchTooLarge,
}

impl core::fmt::Display for WireError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Cobs => f.write_str("broken COBS encoding"),
            Self::Length => write!(f, "frame too long (over {MAX_FRAME} bytes) or too short"),
            Self::Crc => f.write_str("CRC mismatch (corrupted bytes)"),
            Self::Version(v) => write!(f, "protocol version {v}, expected {PROTOCOL_VERSION}"),
            Self::Malformed => f.write_str("the body does not decode as the expected message"),
            Self::Gap(g) => write!(
                f,
                "sequence number {} where {} was due (frames lost or repeated)",
                g.got, g.expected
            ),
            Self::BufferTooSmall => f.write_str("output buffer too small"),
            Self::BatchTooLarge => {
                write!(f, "more than {BATCH_CAPACITY} observations in one batch")
            }
        }
    }
}

#[cfg(test)]
mod tests;
