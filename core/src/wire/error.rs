//! What can go wrong with a frame of the wire link (DESIGN.md, "Deployment"; not in the
//! paper), and the protocol version a frame carries. Below [`super::frame`],
//! [`super::message`] and [`super::log`], which all report these errors.

use crate::config::{BATCH_CAPACITY, MAX_FRAME};

/// Version of the frame layout and of the message types; a frame with another is refused.
pub const PROTOCOL_VERSION: u8 = 1;

/// A break in the sequence numbers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Gap {
    /// The sequence number that was due.
    pub expected: u32,
    /// The one that came.
    pub got: u32,
}

/// What is wrong with a frame, or why one could not be made.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum WireError {
    /// The COBS encoding is broken.
    Cobs,
    /// The frame is longer than [`MAX_FRAME`] or too short for a header and CRC, or the
    /// message does not fit [`crate::config::MAX_PAYLOAD`].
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

impl core::error::Error for WireError {}
