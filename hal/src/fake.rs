//! Deterministic stand-ins the simulator drives the core with: a clock stepped by hand
//! ([`ManualClock`], the simulator's time) and a queue of observations handed out when their
//! time comes ([`Scripted`], each camera frame's detections, which [`crate::fault`] then
//! corrupts). Each is a plain value its owner steps; none reads a real clock. The simulated
//! walking controller, odometry and arm are the simulator's own (`vinepilot-sim`, `walker`).

use crate::{Clock, ObservationSource};
use heapless::Deque;
use vinepilot_core::{Duration, Instant, Observation};

/// A clock the test sets and advances by hand (copper-rs `RobotClock::mock()` style, but a
/// value, not a process-wide mock).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ManualClock {
    now: Instant,
}

impl ManualClock {
    /// A clock at `start`.
    pub const fn new(start: Instant) -> Self {
        Self { now: start }
    }
    /// Moves time forward by `d`.
    pub fn advance(&mut self, d: Duration) {
        self.now = self.now + d;
    }
    /// Sets the time (may go backwards, to test jumps).
    pub fn set(&mut self, t: Instant) {
        self.now = t;
    }
}

impl Clock for ManualClock {
    fn now(&mut self) -> Instant {
        self.now
    }
}

/// Observations scripted ahead of time, handed out once their time has come (at most `N`
/// queued; [`Scripted::push`] reports overflow).
#[derive(Clone, Debug, Default)]
pub struct Scripted<const N: usize> {
    queue: Deque<Observation, N>,
}

impl<const N: usize> Scripted<N> {
    /// An empty script.
    pub const fn new() -> Self {
        Self {
            queue: Deque::new(),
        }
    }
    /// Queues `obs` (keep them in time order); gives it back if the script is full.
    pub fn push(&mut self, obs: Observation) -> Result<(), Observation> {
        self.queue.push_back(obs)
    }
    /// Observations still queued.
    pub fn len(&self) -> usize {
        self.queue.len()
    }
    /// True if nothing is queued.
    pub fn is_empty(&self) -> bool {
        self.queue.is_empty()
    }
}

impl<const N: usize> ObservationSource for Scripted<N> {
    type Error = core::convert::Infallible;
    fn poll(&mut self, now: Instant) -> Result<Option<Observation>, Self::Error> {
        match self.queue.front() {
            Some(o) if o.time <= now => Ok(self.queue.pop_front()),
            _ => Ok(None),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn manual_clock_moves_only_when_told() {
        let mut c = ManualClock::new(Instant::from_secs(1));
        assert_eq!(c.now(), Instant::from_secs(1));
        c.advance(Duration::from_millis(500));
        assert_eq!(c.now(), Instant::from_millis(1_500));
        c.set(Instant::ZERO);
        assert_eq!(c.now(), Instant::ZERO);
    }

    #[test]
    fn scripted_observations_arrive_on_time() {
        let mut s = Scripted::<2>::new();
        s.push(Observation::new(1.0, 1.0, Instant::from_millis(10), 1.0))
            .unwrap();
        s.push(Observation::new(2.0, 1.0, Instant::from_millis(20), 1.0))
            .unwrap();
        assert!(
            s.push(Observation::new(3.0, 1.0, Instant::from_millis(30), 1.0))
                .is_err()
        );
        assert_eq!(s.poll(Instant::from_millis(5)), Ok(None));
        assert_eq!(
            s.poll(Instant::from_millis(25))
                .unwrap()
                .unwrap()
                .position
                .x,
            1.0
        );
        assert_eq!(
            s.poll(Instant::from_millis(25))
                .unwrap()
                .unwrap()
                .position
                .x,
            2.0
        );
        assert!(s.is_empty());
    }
}
