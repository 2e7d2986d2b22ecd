//! The navigator as a trial feeds it: every event it is fed, and every answer, also go to the
//! recorder when there is one (the host's `.vplog` [`EventSink`]), so a recorded trial replays
//! exactly.

use vinepilot_core::mission::{Command, Event};
use vinepilot_core::{Instant, Navigator};

/// Where a trial's events and the navigator's answers can be recorded (the host's `.vplog`
/// recorder).
pub trait EventSink {
    /// The navigator is fed `event` at `now`.
    fn event(&mut self, now: Instant, event: &Event<'_>);
    /// It answered the last event with `cmds`.
    fn commands(&mut self, cmds: &[Command]);
}

/// The navigator as the trial drives it: every event is also handed to the recorder, if any.
pub(super) struct Fed<'r> {
    pub(super) nav: Navigator,
    pub(super) rec: Option<&'r mut dyn EventSink>,
}

impl Fed<'_> {
    pub(super) fn step(&mut self, now: Instant, event: &Event<'_>) -> &[Command] {
        let Self { nav, rec } = self;
        let rec = rec.as_deref_mut();
        match rec {
            None => nav.step(now, event),
            Some(r) => {
                r.event(now, event);
                let cmds = nav.step(now, event);
                r.commands(cmds);
                cmds
            }
        }
    }
}

impl std::ops::Deref for Fed<'_> {
    type Target = Navigator;
    fn deref(&self) -> &Navigator {
        &self.nav
    }
}
