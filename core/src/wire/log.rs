//! Recorded event logs (`.vplog`) and their replay: the one loop that host and firmware both
//! run, so that a log gives the same command stream on each, byte for byte.
//!
//! A log is [`LOG_MAGIC`] followed by frames ([`super::frame`]): frame 0 is a [`LogHeader`]
//! (format version, the [`Config`] and its hash), frames 1, 2, … are [`LogRecord::Event`]s in
//! the order the navigator was fed them, and the last is [`LogRecord::End`] with the event
//! count, so a log cut anywhere, even between two frames, is known to be truncated. A command
//! stream is [`COMMANDS_MAGIC`] and then [`Downlink`] frames numbered from 0: one per step that
//! produced commands, then one [`Downlink::Done`].
//!
//! [`Replay`] takes a log in pieces of any size ([`Replay::push`]), builds the navigator from
//! the header, steps it on each event, and hands each encoded output frame to a sink. The first
//! problem ends the replay with a [`ReplayError`]: a log is a record, so a bad frame, a gap in
//! the sequence numbers, a wrong version or a truncated end means it is corrupt.
//!
//! [`Replay::live`] is the same loop for a serial link (the firmware's `Link`): no magic on
//! either side, the header frame is the companion's hello, and a bad frame or a gap is counted
//! ([`Replay::wire_stats`], [`Replay::rejected_headers`]) and skipped instead of ending the
//! session: on a live link the next frame is still good.

use super::error::WireError;
use super::frame::{Decoder, MAX_FRAME, crc32, encode};
use super::message::{Downlink, Summary, Uplink};
use crate::config::{Config, ConfigError};
use crate::mission::Navigator;
use serde::{Deserialize, Serialize};

/// The first bytes of a `.vplog` file.
pub const LOG_MAGIC: [u8; 5] = *b"VPLOG";
/// The first bytes of a command stream.
pub const COMMANDS_MAGIC: [u8; 5] = *b"VPCMD";
/// Version of the log layout (the header's fields and the meaning of the frames). Format 2:
/// the configuration gained retirement, range weighting and the landmark correction.
pub const LOG_FORMAT: u16 = 2;

/// Frame 0 of a log.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LogHeader {
    /// [`LOG_FORMAT`] of the writer.
    pub format: u16,
    /// The navigator's configuration.
    pub config: Config,
    /// [`config_hash`] of `config`, to catch a header edited by hand or by a bug.
    pub config_hash: u32,
}

impl LogHeader {
    /// The header for a log of a navigator with `config`.
    pub fn new(config: Config) -> Self {
        Self {
            format: LOG_FORMAT,
            config,
            config_hash: config_hash(&config),
        }
    }
}

/// CRC-32 of the configuration's postcard encoding (0 if it cannot be; a [`Config`] always can).
pub fn config_hash(cfg: &Config) -> u32 {
    let mut buf = [0u8; 512];
    postcard::to_slice(cfg, &mut buf).map_or(0, |b| crc32(b))
}

/// Why a replay stopped.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ReplayError {
    /// The input does not start with [`LOG_MAGIC`].
    NotALog,
    /// Frame `frame` (0 = the header) is bad.
    Frame {
        /// Index of the frame in the log.
        frame: u32,
        /// What was wrong.
        error: WireError,
    },
    /// The header's format version is not [`LOG_FORMAT`].
    Format(u16),
    /// The header's configuration does not match its hash.
    ConfigHash,
    /// The header's configuration is invalid.
    Config(ConfigError),
    /// The log ends before its header, inside a frame, or before its end record.
    Truncated,
    /// The end record's event count is not the number of events read.
    EventCount {
        /// The count the end record gives.
        said: u32,
        /// Events read.
        got: u32,
    },
    /// Bytes follow the end record.
    AfterEnd,
    /// The sink refused an output frame.
    Output,
}

impl core::fmt::Display for ReplayError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::NotALog => write!(f, "not a vinepilot log (it must start with \"VPLOG\")"),
            Self::Frame {
                frame: 0,
                error: WireError::Malformed,
            } => write!(
                f,
                "frame 0: not a log header of format {LOG_FORMAT} (a log written by another \
                 vinepilot version?)"
            ),
            Self::Frame { frame, error } => write!(f, "frame {frame}: {error}"),
            Self::Format(v) => write!(f, "log format {v}, this build reads format {LOG_FORMAT}"),
            Self::ConfigHash => write!(f, "the header's configuration does not match its hash"),
            Self::Config(e) => write!(f, "the header's configuration is invalid: {e}"),
            Self::Truncated => write!(
                f,
                "the log is truncated (it ends before its end record, or inside a frame)"
            ),
            Self::EventCount { said, got } => {
                write!(f, "the end record counts {said} events, the log has {got}")
            }
            Self::AfterEnd => write!(f, "bytes follow the log's end record"),
            Self::Output => write!(f, "the command stream could not be written"),
        }
    }
}

impl core::error::Error for ReplayError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            Self::Frame { error, .. } => Some(error),
            Self::Config(e) => Some(e),
            _ => None,
        }
    }
}

/// A log replay in progress (see the module doc).
pub struct Replay {
    live: bool,
    ended: bool,
    rejected_headers: u32,
    magic_seen: usize,
    decoder: Decoder,
    nav: Option<Navigator>,
    frames: u32,
    out_seq: u32,
    events: u32,
}

impl Default for Replay {
    fn default() -> Self {
        Self::new()
    }
}

impl Replay {
    /// A replay waiting for the log's first byte.
    pub const fn new() -> Self {
        Self {
            live: false,
            ended: false,
            rejected_headers: 0,
            magic_seen: 0,
            decoder: Decoder::new(),
            nav: None,
            frames: 0,
            out_seq: 0,
            events: 0,
        }
    }

    /// A session on a live link (see the module doc).
    pub const fn live() -> Self {
        let mut r = Self::new();
        r.live = true;
        r.magic_seen = LOG_MAGIC.len();
        r
    }

    /// The frame decoder's counters (bad frames, gaps).
    pub fn wire_stats(&self) -> super::WireStats {
        self.decoder.stats()
    }

    /// Live sessions: header frames refused (wrong format, hash or configuration).
    pub fn rejected_headers(&self) -> u32 {
        self.rejected_headers
    }

    /// The navigator, once the header has been read.
    pub fn navigator(&self) -> Option<&Navigator> {
        self.nav.as_ref()
    }

    /// Feeds the next piece of the log; `sink` gets each output piece (the magic, then one
    /// frame at a time) and returns `Err(())` if it cannot take it.
    pub fn push(
        &mut self,
        bytes: &[u8],
        sink: &mut impl FnMut(&[u8]) -> Result<(), ()>,
    ) -> Result<(), ReplayError> {
        for &b in bytes {
            if self.magic_seen < LOG_MAGIC.len() {
                if LOG_MAGIC.get(self.magic_seen) != Some(&b) {
                    return Err(ReplayError::NotALog);
                }
                self.magic_seen += 1;
                continue;
            }
            if self.nav.is_none() {
                match self.decoder.feed::<LogHeader>(b) {
                    None => {}
                    Some(Ok(r)) => {
                        self.frames = self.frames.saturating_add(1);
                        match self.start(r.msg, sink) {
                            Err(ReplayError::Output) => return Err(ReplayError::Output),
                            Err(_) if self.live => {
                                self.rejected_headers = self.rejected_headers.saturating_add(1);
                            }
                            other => other?,
                        }
                    }
                    Some(Err(_)) if self.live => {}
                    Some(Err(e)) => return Err(self.frame_error(e)),
                }
            } else {
                if self.live {
                    if let Some(Ok(r)) = self.decoder.feed::<Uplink>(b) {
                        self.frames = self.frames.saturating_add(1);
                        self.step(r.seq, &r.msg, sink)?;
                    }
                    continue;
                }
                if let Some(r) = self.decoder.feed::<LogRecord>(b) {
                    if self.ended {
                        return Err(ReplayError::AfterEnd);
                    }
                    let (seq, rec) = r
                        .and_then(|r| r.strict())
                        .map_err(|e| self.frame_error(e))?;
                    self.frames = self.frames.saturating_add(1);
                    match rec {
                        LogRecord::Event(up) => self.step(seq, &up, sink)?,
                        LogRecord::End { events } if events == self.events => self.ended = true,
                        LogRecord::End { events } => {
                            return Err(ReplayError::EventCount {
                                said: events,
                                got: self.events,
                            });
                        }
                    }
                } else if self.ended && b != 0 {
                    return Err(ReplayError::AfterEnd);
                }
            }
        }
        Ok(())
    }

    fn frame_error(&self, error: WireError) -> ReplayError {
        ReplayError::Frame {
            frame: self.frames,
            error,
        }
    }

    fn start(
        &mut self,
        h: LogHeader,
        sink: &mut impl FnMut(&[u8]) -> Result<(), ()>,
    ) -> Result<(), ReplayError> {
        if h.format != LOG_FORMAT {
            return Err(ReplayError::Format(h.format));
        }
        if config_hash(&h.config) != h.config_hash {
            return Err(ReplayError::ConfigHash);
        }
        self.nav = Some(Navigator::new(h.config).map_err(ReplayError::Config)?);
        if self.live {
            return Ok(());
        }
        sink(&COMMANDS_MAGIC).map_err(|()| ReplayError::Output)
    }

    fn step(
        &mut self,
        seq: u32,
        up: &Uplink,
        sink: &mut impl FnMut(&[u8]) -> Result<(), ()>,
    ) -> Result<(), ReplayError> {
        let Some(nav) = self.nav.as_mut() else {
            return Err(ReplayError::Truncated);
        };
        self.events = self.events.saturating_add(1);
        let cmds = nav.step(up.time, &up.event.as_event());
        if cmds.is_empty() {
            return Ok(());
        }
        let msg = Downlink::commands(seq, cmds);
        self.emit(&msg, sink)
    }

    fn emit(
        &mut self,
        msg: &Downlink,
        sink: &mut impl FnMut(&[u8]) -> Result<(), ()>,
    ) -> Result<(), ReplayError> {
        let mut out = [0u8; MAX_FRAME];
        let n = encode(self.out_seq, msg, &mut out).map_err(|e| ReplayError::Frame {
            frame: self.frames,
            error: e,
        })?;
        self.out_seq = self.out_seq.wrapping_add(1);
        sink(out.get(..n).ok_or(ReplayError::Output)?).map_err(|()| ReplayError::Output)
    }

    /// Ends the replay: checks the log was complete, writes the [`Downlink::Done`] frame, and
    /// returns the summary.
    pub fn finish(
        &mut self,
        sink: &mut impl FnMut(&[u8]) -> Result<(), ()>,
    ) -> Result<Summary, ReplayError> {
        let Some(nav) = self.nav.as_ref() else {
            return Err(ReplayError::Truncated);
        };
        if self.decoder.in_frame() || !(self.ended || self.live) {
            return Err(ReplayError::Truncated);
        }
        let summary = Summary {
            events: self.events,
            command_frames: self.out_seq,
            final_state: nav.state(),
            stats: nav.stats(),
        };
        self.emit(&Downlink::Done(summary), sink)?;
        Ok(summary)
    }
}

/// A log frame after the header.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
// No alloc in the core: the event cannot be boxed; records are decoded one at a time.
#[allow(clippy::large_enum_variant)]
pub enum LogRecord {
    /// An event the navigator was fed.
    Event(Uplink),
    /// The end of the log.
    End {
        /// Events in the log.
        events: u32,
    },
}

/// [`LogRecord`] borrowing its event, for writing (serialised exactly as [`LogRecord`]).
#[derive(Serialize)]
enum LogRecordRef<'a> {
    Event(&'a Uplink),
    End { events: u32 },
}

/// Writes a log: the magic and header first, then one frame per event, then the end record.
#[derive(Debug, Default)]
pub struct LogWriter {
    seq: u32,
    events: u32,
}

impl LogWriter {
    /// Encodes the magic and the header of a log for `config` into `out` (at least
    /// [`MAX_FRAME`] + 5 bytes); returns the bytes written.
    pub fn start(config: Config, out: &mut [u8]) -> Result<(Self, usize), WireError> {
        let (magic, rest) = out
            .split_at_mut_checked(LOG_MAGIC.len())
            .ok_or(WireError::BufferTooSmall)?;
        magic.copy_from_slice(&LOG_MAGIC);
        let n = encode(0, &LogHeader::new(config), rest)?;
        Ok((Self { seq: 1, events: 0 }, LOG_MAGIC.len() + n))
    }

    /// Encodes the next event frame into `out`; returns its length.
    pub fn event(&mut self, up: &Uplink, out: &mut [u8]) -> Result<usize, WireError> {
        let n = encode(self.seq, &LogRecordRef::Event(up), out)?;
        self.seq = self.seq.wrapping_add(1);
        self.events = self.events.saturating_add(1);
        Ok(n)
    }

    /// Encodes the end record into `out`; returns its length. Nothing may follow it.
    pub fn end(&mut self, out: &mut [u8]) -> Result<usize, WireError> {
        let n = encode(
            self.seq,
            &LogRecordRef::End {
                events: self.events,
            },
            out,
        )?;
        self.seq = self.seq.wrapping_add(1);
        Ok(n)
    }
}
