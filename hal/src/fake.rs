//! Deterministic fakes of every hal trait, for the simulator, the tests and the firmware's
//! self-test. Each is a plain value the test owns and steps; none reads a real clock.

use crate::{
    Clock, ErrorKind, Link, Locomotion, MotionStatus, ObservationSource, PoseSource, StampedPose,
    TaskStatus, TaskTool,
};
use heapless::Deque;
use vinepilot_core::cluster::TrunkId;
use vinepilot_core::waypoint::Goal;
use vinepilot_core::{Duration, Instant, Observation, Pose2};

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

/// A pose source that returns whatever pose the test set last, stamped with the query time.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SetPose {
    /// The pose returned.
    pub pose: Pose2,
    /// When set, every query fails with this kind.
    pub fail: Option<ErrorKind>,
}

impl PoseSource for SetPose {
    type Error = ErrorKind;
    fn pose_at(&mut self, t: Instant) -> Result<StampedPose, ErrorKind> {
        match self.fail {
            Some(k) => Err(k),
            None => Ok(StampedPose {
                pose: self.pose,
                stamp: t,
            }),
        }
    }
}

/// A walking controller that reaches (or fails) a goal after a set number of status polls.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FakeLocomotion {
    /// The goal being walked to.
    pub goal: Option<Goal>,
    /// Status polls a goal takes to be reached.
    pub polls_to_reach: u32,
    /// When true, goals end `Failed` instead of `Reached`.
    pub fail_goals: bool,
    /// Goals received so far.
    pub goals_received: u32,
    /// Stop commands received so far.
    pub stops_received: u32,
    polls: u32,
}

impl FakeLocomotion {
    /// A controller that reaches every goal after `polls_to_reach` status polls.
    pub const fn new(polls_to_reach: u32) -> Self {
        Self {
            goal: None,
            polls_to_reach,
            fail_goals: false,
            goals_received: 0,
            stops_received: 0,
            polls: 0,
        }
    }
}

impl Locomotion for FakeLocomotion {
    type Error = ErrorKind;
    fn go_to(&mut self, goal: &Goal) -> Result<(), ErrorKind> {
        if !goal.pose.is_finite() {
            return Err(ErrorKind::Rejected);
        }
        self.goal = Some(*goal);
        self.goals_received = self.goals_received.saturating_add(1);
        self.polls = 0;
        Ok(())
    }
    fn stop(&mut self) -> Result<(), ErrorKind> {
        self.goal = None;
        self.stops_received = self.stops_received.saturating_add(1);
        Ok(())
    }
    fn status(&mut self) -> Result<MotionStatus, ErrorKind> {
        if self.goal.is_none() {
            return Ok(MotionStatus::Idle);
        }
        self.polls = self.polls.saturating_add(1);
        Ok(match (self.polls >= self.polls_to_reach, self.fail_goals) {
            (false, _) => MotionStatus::Moving,
            (true, false) => MotionStatus::Reached,
            (true, true) => MotionStatus::Failed,
        })
    }
}

/// A tool whose tasks finish (or fail) after a set number of status polls.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FakeTaskTool {
    /// The trunk being worked on.
    pub trunk: Option<TrunkId>,
    /// Status polls a task takes.
    pub polls_to_finish: u32,
    /// When true, tasks end `Failed`.
    pub fail_tasks: bool,
    /// Tasks started so far.
    pub tasks_started: u32,
    polls: u32,
}

impl FakeTaskTool {
    /// A tool that finishes every task after `polls_to_finish` status polls.
    pub const fn new(polls_to_finish: u32) -> Self {
        Self {
            trunk: None,
            polls_to_finish,
            fail_tasks: false,
            tasks_started: 0,
            polls: 0,
        }
    }
}

impl TaskTool for FakeTaskTool {
    type Error = ErrorKind;
    fn start(&mut self, trunk: TrunkId) -> Result<(), ErrorKind> {
        if self.trunk.is_some() {
            return Err(ErrorKind::Busy);
        }
        self.trunk = Some(trunk);
        self.tasks_started = self.tasks_started.saturating_add(1);
        self.polls = 0;
        Ok(())
    }
    fn abort(&mut self) -> Result<(), ErrorKind> {
        self.trunk = None;
        Ok(())
    }
    fn status(&mut self) -> Result<TaskStatus, ErrorKind> {
        if self.trunk.is_none() {
            return Ok(TaskStatus::Idle);
        }
        self.polls = self.polls.saturating_add(1);
        if self.polls < self.polls_to_finish {
            return Ok(TaskStatus::Running);
        }
        self.trunk = None;
        Ok(if self.fail_tasks {
            TaskStatus::Failed
        } else {
            TaskStatus::Done
        })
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

/// A loopback byte link with an `N`-byte buffer: what is written is read back.
#[derive(Clone, Debug, Default)]
pub struct Loopback<const N: usize> {
    buf: Deque<u8, N>,
}

impl<const N: usize> Loopback<N> {
    /// An empty link.
    pub const fn new() -> Self {
        Self { buf: Deque::new() }
    }
}

impl<const N: usize> Link for Loopback<N> {
    type Error = ErrorKind;
    fn write(&mut self, bytes: &[u8]) -> Result<usize, ErrorKind> {
        let mut n = 0;
        for &b in bytes {
            if self.buf.push_back(b).is_err() {
                break;
            }
            n += 1;
        }
        if n == 0 && !bytes.is_empty() {
            Err(ErrorKind::Busy)
        } else {
            Ok(n)
        }
    }
    fn read(&mut self, out: &mut [u8]) -> Result<usize, ErrorKind> {
        let mut n = 0;
        for slot in out.iter_mut() {
            match self.buf.pop_front() {
                Some(b) => {
                    *slot = b;
                    n += 1;
                }
                None => break,
            }
        }
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn goal() -> Goal {
        Goal {
            trunk: Some(TrunkId(3)),
            pose: Pose2::new(1.0, 0.1, 0.0),
            orientation: [0.0, 0.0, 0.0, 1.0],
        }
    }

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
    fn locomotion_reaches_or_fails_after_its_polls() {
        let mut l = FakeLocomotion::new(3);
        assert_eq!(l.status(), Ok(MotionStatus::Idle));
        l.go_to(&goal()).unwrap();
        assert_eq!(l.status(), Ok(MotionStatus::Moving));
        assert_eq!(l.status(), Ok(MotionStatus::Moving));
        assert_eq!(l.status(), Ok(MotionStatus::Reached));
        l.fail_goals = true;
        l.go_to(&goal()).unwrap();
        let s: [_; 3] = core::array::from_fn(|_| l.status().unwrap());
        assert_eq!(s[2], MotionStatus::Failed);
        l.stop().unwrap();
        assert_eq!(
            (l.goals_received, l.stops_received, l.status()),
            (2, 1, Ok(MotionStatus::Idle))
        );
        let mut bad = goal();
        bad.pose.x = f32::NAN;
        assert_eq!(
            l.go_to(&bad).map_err(|e| crate::Error::kind(&e)),
            Err(ErrorKind::Rejected)
        );
    }

    #[test]
    fn task_tool_is_busy_while_working() {
        let mut t = FakeTaskTool::new(2);
        t.start(TrunkId(1)).unwrap();
        assert_eq!(t.start(TrunkId(2)), Err(ErrorKind::Busy));
        assert_eq!(t.status(), Ok(TaskStatus::Running));
        assert_eq!(t.status(), Ok(TaskStatus::Done));
        assert_eq!(t.status(), Ok(TaskStatus::Idle));
        t.fail_tasks = true;
        t.start(TrunkId(2)).unwrap();
        t.status().unwrap();
        assert_eq!(t.status(), Ok(TaskStatus::Failed));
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

    #[test]
    fn loopback_returns_what_was_written_and_reports_a_full_buffer() {
        let mut l = Loopback::<4>::new();
        assert_eq!(l.write(b"abcdef"), Ok(4));
        assert_eq!(l.write(b"x"), Err(ErrorKind::Busy));
        let mut buf = [0u8; 8];
        assert_eq!(l.read(&mut buf), Ok(4));
        assert_eq!(&buf[..4], b"abcd");
        assert_eq!(l.read(&mut buf), Ok(0));
    }

    #[test]
    fn set_pose_fails_on_demand() {
        let mut p = SetPose {
            pose: Pose2::new(1.0, 2.0, 0.5),
            fail: None,
        };
        assert_eq!(
            p.pose_at(Instant::from_millis(7)).unwrap().stamp,
            Instant::from_millis(7)
        );
        p.fail = Some(ErrorKind::Timeout);
        assert_eq!(p.pose_at(Instant::ZERO), Err(ErrorKind::Timeout));
    }
}
