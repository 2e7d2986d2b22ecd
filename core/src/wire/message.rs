//! The messages of the link between the companion computer (perception, drivers) and the
//! co-processor that runs the [`Navigator`](crate::Navigator).
//!
//! - Companion → co-processor: [`Uplink`], one [`Event`] with the time it happened at: an
//!   observation batch (DESIGN.md step 5, the paper's grapevine poses `gp` of one frame), a
//!   pose, or a robot or operator event.
//! - Co-processor → companion: [`Downlink`], the [`Command`]s one step produced (a status report
//!   is a command, [`Command::Status`]), and at the end of a replay a [`Summary`].
//!
//! The messages own their data (bounded `heapless` vectors) so that they can be decoded from
//! bytes; [`WireEvent::as_event`] lends one back as the borrowed [`Event`] the navigator takes.

use super::error::WireError;
use crate::config::COMMAND_CAPACITY;
use crate::geometry::Pose2;
use crate::mission::{Command, Event, NavigatorStats, StateId};
use crate::observation::Observation;
use crate::time::Instant;
use serde::{Deserialize, Serialize};

pub use crate::config::BATCH_CAPACITY;

/// An owned [`Event`], as it travels on the wire.
// No alloc in the core, so the large variants cannot be boxed; a message is built once and
// encoded, never stored in bulk.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum WireEvent {
    /// [`Event::Tick`].
    Tick,
    /// [`Event::Observations`].
    Observations {
        /// The frame had valid depth.
        depth_ok: bool,
        /// The frame's observations in `odom`.
        batch: heapless::Vec<Observation, BATCH_CAPACITY>,
    },
    /// [`Event::Pose`].
    Pose(Pose2),
    /// [`Event::GoalReached`].
    GoalReached,
    /// [`Event::GoalFailed`].
    GoalFailed,
    /// [`Event::TaskDone`].
    TaskDone,
    /// [`Event::TaskFailed`].
    TaskFailed,
    /// [`Event::Start`].
    Start,
    /// [`Event::Pause`].
    Pause,
    /// [`Event::Resume`].
    Resume,
    /// [`Event::Reset`].
    Reset,
    /// [`Event::EStop`].
    EStop,
}

impl WireEvent {
    /// The wire form of `e`; [`WireError::BatchTooLarge`] if its batch holds more than
    /// [`BATCH_CAPACITY`] observations.
    pub fn from_event(e: &Event<'_>) -> Result<Self, WireError> {
        Ok(match *e {
            Event::Tick => Self::Tick,
            Event::Observations { batch, depth_ok } => Self::Observations {
                depth_ok,
                batch: heapless::Vec::from_slice(batch).map_err(|_| WireError::BatchTooLarge)?,
            },
            Event::Pose(p) => Self::Pose(p),
            Event::GoalReached => Self::GoalReached,
            Event::GoalFailed => Self::GoalFailed,
            Event::TaskDone => Self::TaskDone,
            Event::TaskFailed => Self::TaskFailed,
            Event::Start => Self::Start,
            Event::Pause => Self::Pause,
            Event::Resume => Self::Resume,
            Event::Reset => Self::Reset,
            Event::EStop => Self::EStop,
        })
    }

    /// The event, borrowing the batch.
    pub fn as_event(&self) -> Event<'_> {
        match self {
            Self::Tick => Event::Tick,
            Self::Observations { depth_ok, batch } => Event::Observations {
                batch,
                depth_ok: *depth_ok,
            },
            Self::Pose(p) => Event::Pose(*p),
            Self::GoalReached => Event::GoalReached,
            Self::GoalFailed => Event::GoalFailed,
            Self::TaskDone => Event::TaskDone,
            Self::TaskFailed => Event::TaskFailed,
            Self::Start => Event::Start,
            Self::Pause => Event::Pause,
            Self::Resume => Event::Resume,
            Self::Reset => Event::Reset,
            Self::EStop => Event::EStop,
        }
    }
}

/// Companion → co-processor: an event and when it happened (µs since the driver's epoch).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Uplink {
    /// When the event happened: the `now` of [`Navigator::step`](crate::Navigator::step).
    pub time: Instant,
    /// The event.
    pub event: WireEvent,
}

/// How a replay ended: the navigator's final state and counters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Summary {
    /// Events replayed.
    pub events: u32,
    /// Command frames written.
    pub command_frames: u32,
    /// The navigator's state after the last event.
    pub final_state: StateId,
    /// The navigator's life counters.
    pub stats: NavigatorStats,
}

/// Co-processor → companion.
// No alloc in the core, so the large variants cannot be boxed; a message is built once and
// encoded, never stored in bulk.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Downlink {
    /// The commands of the step that handled uplink frame `reply_to` (sent only when the
    /// step produced any).
    Commands {
        /// Sequence number of the uplink frame these answer.
        reply_to: u32,
        /// The step's commands, in order.
        commands: heapless::Vec<Command, COMMAND_CAPACITY>,
    },
    /// The end of a replay.
    Done(Summary),
}

impl Downlink {
    /// The commands of one step (at most [`COMMAND_CAPACITY`]; the navigator never returns
    /// more, so the rest, if any, is dropped).
    pub fn commands(reply_to: u32, cmds: &[Command]) -> Self {
        let mut commands = heapless::Vec::new();
        for c in cmds {
            if commands.push(*c).is_err() {
                break;
            }
        }
        Self::Commands { reply_to, commands }
    }
}
