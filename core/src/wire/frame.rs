//! Framing: one message ↔ one zero-delimited COBS frame carrying a protocol version, a
//! sequence number, the postcard body and a CRC-32.
//!
//! On the wire a frame is `COBS(version ‖ seq ‖ body ‖ crc32) 0x00`, where `version` is one
//! byte ([`PROTOCOL_VERSION`]), `seq` and `body` are postcard (`seq` a varint `u32`), and
//! `crc32` is CRC-32/ISO-HDLC (the Ethernet and zlib CRC) of everything before it, little
//! endian. COBS removes every zero byte from the frame, so `0x00` marks the end of a frame and
//! a receiver that joins mid-stream (or loses bytes) resynchronises at the next one.
//!
//! [`Decoder`] takes bytes one at a time, never panics, and never allocates: a frame longer
//! than [`MAX_FRAME`] is discarded up to its delimiter and reported as
//! [`WireError::Length`]. Every error is counted in [`WireStats`].

use super::error::WireError;
use crc::{CRC_32_ISO_HDLC, Crc};
use serde::Serialize;
use serde::de::DeserializeOwned;

pub use super::error::{Gap, PROTOCOL_VERSION};
pub use crate::config::{MAX_FRAME, MAX_PAYLOAD};

/// Bytes of the CRC at the end of a decoded frame.
const CRC_LEN: usize = 4;

/// The frame check.
const CRC32: Crc<u32> = Crc::<u32>::new(&CRC_32_ISO_HDLC);

/// CRC-32/ISO-HDLC of `bytes` (also used for the configuration hash of a log).
pub fn crc32(bytes: &[u8]) -> u32 {
    CRC32.checksum(bytes)
}

/// Encodes `msg` with sequence number `seq` into `out` as one complete frame, delimiter
/// included; returns the frame's length in bytes.
///
/// Errors: [`WireError::Length`] if the message does not fit [`MAX_PAYLOAD`],
/// [`WireError::BufferTooSmall`] if `out` is shorter than the frame (`MAX_FRAME` always
/// suffices).
pub fn encode<T: Serialize>(seq: u32, msg: &T, out: &mut [u8]) -> Result<usize, WireError> {
    let mut raw = [0u8; MAX_PAYLOAD];
    let body_len = postcard::to_slice(&(PROTOCOL_VERSION, seq, msg), &mut raw)
        .map_err(|_| WireError::Length)?
        .len();
    let crc = crc32(raw.get(..body_len).ok_or(WireError::Length)?);
    raw.get_mut(body_len..body_len + CRC_LEN)
        .ok_or(WireError::Length)?
        .copy_from_slice(&crc.to_le_bytes());
    let payload = raw.get(..body_len + CRC_LEN).ok_or(WireError::Length)?;
    let n = cobs::try_encode(payload, out).map_err(|_| WireError::BufferTooSmall)?;
    *out.get_mut(n).ok_or(WireError::BufferTooSmall)? = 0;
    Ok(n + 1)
}

/// A decoded frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Received<T> {
    /// The frame's sequence number.
    pub seq: u32,
    /// The message.
    pub msg: T,
    /// Set when `seq` was not the one expected: frames were lost (or repeated) before this one.
    pub gap: Option<Gap>,
}

impl<T> Received<T> {
    /// The message, or [`WireError::Gap`] if frames were lost before it: for streams where a
    /// gap means the data is corrupt (recorded logs).
    pub fn strict(self) -> Result<(u32, T), WireError> {
        match self.gap {
            Some(g) => Err(WireError::Gap(g)),
            None => Ok((self.seq, self.msg)),
        }
    }
}

/// What a [`Decoder`] has seen. Counters saturate.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct WireStats {
    /// Frames decoded and delivered.
    pub frames: u32,
    /// Frames whose COBS encoding was broken.
    pub cobs_errors: u32,
    /// Frames too long for [`MAX_FRAME`] or too short to hold a header and CRC.
    pub length_errors: u32,
    /// Frames whose CRC did not match.
    pub crc_errors: u32,
    /// Frames with another protocol version.
    pub version_errors: u32,
    /// Frames that passed the CRC but did not decode as the expected message.
    pub malformed: u32,
    /// Breaks in the sequence numbers.
    pub gaps: u32,
}

/// Stream decoder: feed it bytes, it yields a message (or an error) at each delimiter.
#[derive(Debug)]
pub struct Decoder {
    buf: heapless::Vec<u8, MAX_FRAME>,
    overlong: bool,
    next_seq: Option<u32>,
    stats: WireStats,
}

impl Default for Decoder {
    fn default() -> Self {
        Self::new()
    }
}

fn bump(c: &mut u32) {
    *c = c.saturating_add(1);
}

impl Decoder {
    /// A decoder expecting any first sequence number.
    pub const fn new() -> Self {
        Self {
            buf: heapless::Vec::new(),
            overlong: false,
            next_seq: None,
            stats: WireStats {
                frames: 0,
                cobs_errors: 0,
                length_errors: 0,
                crc_errors: 0,
                version_errors: 0,
                malformed: 0,
                gaps: 0,
            },
        }
    }

    /// The counters so far.
    pub fn stats(&self) -> WireStats {
        self.stats
    }

    /// True if bytes of an unfinished frame are waiting for their delimiter.
    pub fn in_frame(&self) -> bool {
        !self.buf.is_empty() || self.overlong
    }

    /// Feeds one byte. Returns `None` inside a frame (and for empty frames, which are
    /// padding), and at each delimiter the frame decoded as `T`, or why it could not be.
    pub fn feed<T: DeserializeOwned>(
        &mut self,
        byte: u8,
    ) -> Option<Result<Received<T>, WireError>> {
        if byte != 0 {
            if self.buf.push(byte).is_err() {
                self.overlong = true;
            }
            return None;
        }
        if core::mem::take(&mut self.overlong) {
            self.buf.clear();
            bump(&mut self.stats.length_errors);
            return Some(Err(WireError::Length));
        }
        if self.buf.is_empty() {
            return None;
        }
        let r = self.decode();
        self.buf.clear();
        match &r {
            Ok(_) => bump(&mut self.stats.frames),
            Err(e) => bump(match e {
                WireError::Cobs => &mut self.stats.cobs_errors,
                WireError::Crc => &mut self.stats.crc_errors,
                WireError::Version(_) => &mut self.stats.version_errors,
                WireError::Malformed => &mut self.stats.malformed,
                _ => &mut self.stats.length_errors,
            }),
        }
        Some(r)
    }

    fn decode<T: DeserializeOwned>(&mut self) -> Result<Received<T>, WireError> {
        let n = cobs::decode_in_place(&mut self.buf).map_err(|_| WireError::Cobs)?;
        let payload = self.buf.get(..n).ok_or(WireError::Cobs)?;
        // version (1) + seq (≥ 1) + body (≥ 1) + crc
        if n < 3 + CRC_LEN {
            return Err(WireError::Length);
        }
        let (data, tail) = payload
            .split_at_checked(n - CRC_LEN)
            .ok_or(WireError::Length)?;
        let mut crc = [0u8; CRC_LEN];
        crc.copy_from_slice(tail);
        if crc32(data) != u32::from_le_bytes(crc) {
            return Err(WireError::Crc);
        }
        match data.first() {
            Some(&PROTOCOL_VERSION) => {}
            Some(&v) => return Err(WireError::Version(v)),
            None => return Err(WireError::Length),
        }
        let ((_, seq, msg), rest): ((u8, u32, T), _) =
            postcard::take_from_bytes(data).map_err(|_| WireError::Malformed)?;
        if !rest.is_empty() {
            return Err(WireError::Malformed);
        }
        let gap = match self.next_seq {
            Some(expected) if expected != seq => {
                bump(&mut self.stats.gaps);
                Some(Gap { expected, got: seq })
            }
            _ => None,
        };
        self.next_seq = Some(seq.wrapping_add(1));
        Ok(Received { seq, msg, gap })
    }
}
