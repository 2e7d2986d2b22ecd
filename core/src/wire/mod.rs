//! The wire link between the companion computer and the co-processor, and recorded logs.
//!
//! DESIGN.md, "Deployment": the navigator runs on a co-processor, fed by the companion
//! computer that runs perception. The paper ran everything in one ROS graph and had no such
//! link; this module is ours.
//!
//! - [`error`]: what can go wrong with a frame ([`WireError`]) and the protocol version.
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

pub mod error;
pub mod frame;
pub mod log;
pub mod message;

pub use error::{Gap, PROTOCOL_VERSION, WireError};
pub use frame::{Decoder, MAX_FRAME, MAX_PAYLOAD, Received, WireStats, encode};
pub use log::{LOG_MAGIC, LogHeader, LogRecord, LogWriter, Replay, ReplayError};
pub use message::{BATCH_CAPACITY, Downlink, Summary, Uplink, WireEvent};

#[cfg(test)]
mod tests;
