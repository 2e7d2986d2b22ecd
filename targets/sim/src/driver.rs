//! The driver between the simulated robot's hal devices and the navigator: every hal result,
//! errors included, becomes the navigator's event and, where something went wrong, a reason
//! for the report. Nothing a device answers is dropped.
//!
//! | hal answer | event | reason |
//! |---|---|---|
//! | `go_to` refused | `GoalFailed` | "locomotion refused a goal: …" |
//! | `stop` refused | — (the mission stops anyway) | "locomotion refused to stop: …" |
//! | `start` refused | `TaskFailed` | "the tool refused a task: …" |
//! | `abort` refused | — | "the tool refused to abort: …" |
//! | motion `Reached` / `Failed` | `GoalReached` / `GoalFailed` | — |
//! | motion status failed | `GoalFailed` | "locomotion status failed: …" |
//! | task `Done` / `Failed` | `TaskDone` / `TaskFailed` | — |
//! | task status failed | `TaskFailed` | "tool status failed: …" |
//! | a pose | `Pose` | — |
//! | a pose the injector dropped | `Tick` (time passes; the sensor-loss failsafe watches) | counted by the injector |
//! | a pose the odometry failed to give | `Tick` | "odometry failed: …" |

use vinepilot_core::mission::Event;
use vinepilot_hal::fault::FaultyPoseError;
use vinepilot_hal::{Error, MotionStatus, StampedPose, TaskStatus};

/// What one hal answer means to the navigator.
#[derive(Debug, Default, PartialEq)]
pub struct Heard {
    /// The event to feed, if any.
    pub event: Option<Event<'static>>,
    /// What went wrong, for the report, if anything.
    pub reason: Option<String>,
}

impl Heard {
    fn event(e: Event<'static>) -> Self {
        Self {
            event: Some(e),
            reason: None,
        }
    }
    fn failed(event: Option<Event<'static>>, what: &str, e: &impl Error) -> Self {
        Self {
            event,
            reason: Some(format!("{what}: {}", e.kind())),
        }
    }
}

/// The answer to `Locomotion::go_to`.
pub fn goal_sent<E: Error>(r: Result<(), E>) -> Heard {
    match r {
        Ok(()) => Heard::default(),
        Err(e) => Heard::failed(Some(Event::GoalFailed), "locomotion refused a goal", &e),
    }
}

/// The answer to `Locomotion::stop`.
pub fn stop_sent<E: Error>(r: Result<(), E>) -> Heard {
    match r {
        Ok(()) => Heard::default(),
        Err(e) => Heard::failed(None, "locomotion refused to stop", &e),
    }
}

/// The answer to `TaskTool::start`.
pub fn task_started<E: Error>(r: Result<(), E>) -> Heard {
    match r {
        Ok(()) => Heard::default(),
        Err(e) => Heard::failed(Some(Event::TaskFailed), "the tool refused a task", &e),
    }
}

/// The answer to `TaskTool::abort`.
pub fn abort_sent<E: Error>(r: Result<(), E>) -> Heard {
    match r {
        Ok(()) => Heard::default(),
        Err(e) => Heard::failed(None, "the tool refused to abort", &e),
    }
}

/// A `Locomotion::status` report.
pub fn motion<E: Error>(r: Result<MotionStatus, E>) -> Heard {
    match r {
        Ok(MotionStatus::Reached) => Heard::event(Event::GoalReached),
        Ok(MotionStatus::Failed) => Heard::event(Event::GoalFailed),
        Ok(MotionStatus::Idle | MotionStatus::Moving) => Heard::default(),
        Err(e) => Heard::failed(Some(Event::GoalFailed), "locomotion status failed", &e),
    }
}

/// A `TaskTool::status` report.
pub fn task<E: Error>(r: Result<TaskStatus, E>) -> Heard {
    match r {
        Ok(TaskStatus::Done) => Heard::event(Event::TaskDone),
        Ok(TaskStatus::Failed) => Heard::event(Event::TaskFailed),
        Ok(TaskStatus::Idle | TaskStatus::Running) => Heard::default(),
        Err(e) => Heard::failed(Some(Event::TaskFailed), "tool status failed", &e),
    }
}

/// A `PoseSource::pose_at` answer through hal's pose injector.
pub fn pose<E: Error>(r: Result<StampedPose, FaultyPoseError<E>>) -> Heard {
    match r {
        Ok(p) => Heard::event(Event::Pose(p.pose)),
        Err(FaultyPoseError::Injected) => Heard::event(Event::Tick),
        Err(FaultyPoseError::Inner(e)) => Heard::failed(Some(Event::Tick), "odometry failed", &e),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vinepilot_core::{Instant, Pose2};
    use vinepilot_hal::ErrorKind;

    #[test]
    fn every_failure_becomes_an_event_or_a_reason_and_none_is_dropped() {
        let e = Err(ErrorKind::Rejected);
        assert_eq!(goal_sent(e).event, Some(Event::GoalFailed));
        assert_eq!(
            goal_sent(e).reason.as_deref(),
            Some("locomotion refused a goal: rejected")
        );
        assert_eq!(task_started(e).event, Some(Event::TaskFailed));
        assert!(stop_sent(e).reason.is_some() && abort_sent(e).reason.is_some());
        assert_eq!(goal_sent::<ErrorKind>(Ok(())), Heard::default());
        let t = Err::<MotionStatus, _>(ErrorKind::Timeout);
        assert_eq!(motion(t).event, Some(Event::GoalFailed));
        assert_eq!(
            task(Err::<TaskStatus, _>(ErrorKind::Disconnected))
                .reason
                .as_deref(),
            Some("tool status failed: disconnected")
        );
        assert_eq!(
            motion::<ErrorKind>(Ok(MotionStatus::Moving)),
            Heard::default()
        );
        assert_eq!(
            task::<ErrorKind>(Ok(TaskStatus::Done)).event,
            Some(Event::TaskDone)
        );
    }

    #[test]
    fn a_missing_pose_is_a_tick_and_an_odometry_failure_also_a_reason() {
        let p = StampedPose {
            pose: Pose2::new(1.0, 2.0, 0.0),
            stamp: Instant::ZERO,
        };
        assert_eq!(
            pose::<ErrorKind>(Ok(p)).event,
            Some(Event::Pose(Pose2::new(1.0, 2.0, 0.0)))
        );
        let dropped = pose::<ErrorKind>(Err(FaultyPoseError::Injected));
        assert_eq!((dropped.event, dropped.reason), (Some(Event::Tick), None));
        let failed = pose(Err(FaultyPoseError::Inner(ErrorKind::Disconnected)));
        assert_eq!(
            failed.reason.as_deref(),
            Some("odometry failed: disconnected")
        );
    }
}
