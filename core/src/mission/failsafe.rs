//! Failsafes, apart from the mission: a small ordered arbiter (pattern from PX4's
//! `commander/failsafe`: explicit inputs, explicit time, "the later action wins").
//!
//! The arbiter watches three things the mission states cannot see by themselves: the camera's
//! health (time since the last frame with valid depth), the odometry (a pose step larger than
//! the robot could walk is a jump), and the timers the mission starts (search, goal, task).
//! [`Failsafe::decide`] returns the single most severe pending [`Action`]; the mission machine
//! reacts to it. Clear conditions are explicit: the sensor alarm clears on the next frame with
//! valid depth; an odometry jump is reported once; the timers are owned by the mission and
//! clear when it leaves the state that started them. E-stop is not here: it is an operator
//! event that the machine handles first, always.
//!
//! Priority, lowest to highest (the later wins): `SearchTimeout`, `GoalTimeout`,
//! `TaskTimeout`, `SensorLost`, `OdometryJump`.

use crate::config::MissionConfig;
use crate::geometry::{Pose2, wrap_angle};
use crate::time::Instant;

/// What the arbiter asks the mission to do, in increasing priority.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Action {
    /// The initial search ran out of time.
    SearchTimeout,
    /// The current goal was not reached in time.
    GoalTimeout,
    /// The current task did not finish in time.
    TaskTimeout,
    /// No frame with valid depth for `sensor_timeout`: stop and wait.
    SensorLost,
    /// The pose jumped: stop and search the row again.
    OdometryJump,
}

/// The timers the mission has running (from its shared storage).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Timers {
    /// The mission is running (not idle, complete or e-stopped): sensor loss matters.
    pub active: bool,
    /// When the current search started.
    pub search_since: Option<Instant>,
    /// When the current goal was issued.
    pub goal_since: Option<Instant>,
    /// When the current task was started.
    pub task_since: Option<Instant>,
}

/// The arbiter's memory.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Failsafe {
    last_good_frame: Option<Instant>,
    last_pose: Option<(Instant, Pose2)>,
    jump_pending: bool,
}

/// A detected odometry jump: the pose before and after.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jump {
    /// The last pose before the jump.
    pub from: Pose2,
    /// The first pose after it.
    pub to: Pose2,
}

impl Failsafe {
    /// A fresh arbiter.
    pub const fn new() -> Self {
        Self {
            last_good_frame: None,
            last_pose: None,
            jump_pending: false,
        }
    }

    /// A camera frame arrived at `now`; `depth_ok` if it had valid depth.
    pub fn frame(&mut self, now: Instant, depth_ok: bool) {
        if depth_ok {
            self.last_good_frame = Some(now);
        }
    }

    /// The mission (re)started at `now`: the sensor watchdog starts counting from here.
    pub fn arm(&mut self, now: Instant) {
        self.last_good_frame = Some(now);
        self.jump_pending = false;
    }

    /// True while no frame with valid depth came for more than `sensor_timeout`.
    pub fn sensor_lost(&self, now: Instant, cfg: &MissionConfig) -> bool {
        self.last_good_frame
            .is_none_or(|t| now.saturating_since(t) > cfg.sensor_timeout)
    }

    /// A (finite) pose arrived at `now`. Returns the jump if the step from the previous pose is
    /// more than the robot could have walked.
    pub fn pose(&mut self, now: Instant, pose: Pose2, cfg: &MissionConfig) -> Option<Jump> {
        let prev = self.last_pose.replace((now, pose));
        let (t0, p0) = prev?;
        let dt = now.saturating_since(t0).as_secs_f32();
        let moved = p0.position().distance(pose.position());
        let turned = wrap_angle(pose.yaw - p0.yaw).abs();
        let jumped = moved > cfg.max_speed_mps * dt + cfg.odom_jump_m
            || turned > cfg.max_yaw_rate_rps * dt + cfg.odom_jump_rad;
        if jumped {
            self.jump_pending = true;
            Some(Jump { from: p0, to: pose })
        } else {
            None
        }
    }

    /// The most severe pending action at `now`, if any. An odometry jump is reported once.
    pub fn decide(&mut self, now: Instant, timers: &Timers, cfg: &MissionConfig) -> Option<Action> {
        let late =
            |since: Option<Instant>, limit| since.is_some_and(|t| now.saturating_since(t) > limit);
        let mut action = None;
        // In increasing priority: each later check overrides the earlier ones.
        if late(timers.search_since, cfg.search_timeout) {
            action = Some(Action::SearchTimeout);
        }
        if late(timers.goal_since, cfg.goal_timeout) {
            action = Some(Action::GoalTimeout);
        }
        if late(timers.task_since, cfg.task_timeout) {
            action = Some(Action::TaskTimeout);
        }
        if timers.active && self.sensor_lost(now, cfg) {
            action = Some(Action::SensorLost);
        }
        if core::mem::take(&mut self.jump_pending) {
            action = Some(Action::OdometryJump);
        }
        action
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::time::Duration;

    const CFG: MissionConfig = MissionConfig::DEFAULT;

    fn at(ms: u64) -> Instant {
        Instant::from_millis(ms)
    }

    #[test]
    fn sensor_loss_fires_after_the_timeout_and_clears_on_a_good_frame() {
        let mut f = Failsafe::new();
        f.arm(at(0));
        let active = Timers {
            active: true,
            ..Timers::default()
        };
        assert_eq!(
            f.decide(at(1_500), &active, &CFG),
            None,
            "exactly the timeout is not late"
        );
        assert_eq!(f.decide(at(1_501), &active, &CFG), Some(Action::SensorLost));
        f.frame(at(1_600), false);
        assert_eq!(
            f.decide(at(1_600), &active, &CFG),
            Some(Action::SensorLost),
            "no depth: still lost"
        );
        f.frame(at(1_700), true);
        assert_eq!(f.decide(at(1_700), &active, &CFG), None);
        let idle = Timers::default();
        assert_eq!(
            f.decide(at(9_000), &idle, &CFG),
            None,
            "an idle mission has no sensor alarm"
        );
    }

    #[test]
    fn later_actions_win() {
        let mut f = Failsafe::new();
        f.arm(at(0));
        let t = Timers {
            active: true,
            search_since: Some(at(0)),
            goal_since: Some(at(0)),
            task_since: Some(at(0)),
        };
        let now = at(0) + CFG.task_timeout + Duration::from_millis(1);
        f.frame(now, true);
        assert_eq!(f.decide(now, &t, &CFG), Some(Action::TaskTimeout));
        let later = now + CFG.sensor_timeout + Duration::from_millis(1);
        assert_eq!(f.decide(later, &t, &CFG), Some(Action::SensorLost));
        f.pose(later, Pose2::new(0.0, 0.0, 0.0), &CFG);
        f.pose(later, Pose2::new(5.0, 0.0, 0.0), &CFG);
        assert_eq!(f.decide(later, &t, &CFG), Some(Action::OdometryJump));
        assert_eq!(
            f.decide(later, &t, &CFG),
            Some(Action::SensorLost),
            "a jump is reported once"
        );
    }

    #[test]
    fn walking_is_not_a_jump_teleporting_is() {
        let mut f = Failsafe::new();
        assert_eq!(f.pose(at(0), Pose2::new(0.0, 0.0, 0.0), &CFG), None);
        // 1 m/s for 100 ms: 0.1 m, well inside 1.5 m/s · 0.1 s + 0.3 m.
        assert_eq!(f.pose(at(100), Pose2::new(0.1, 0.0, 0.05), &CFG), None);
        let j = f.pose(at(200), Pose2::new(0.1, 0.8, 0.05), &CFG).unwrap();
        assert_eq!(j.from, Pose2::new(0.1, 0.0, 0.05));
        // A sudden half turn is a jump too; a turn through ±π is measured the short way.
        assert!(f.pose(at(300), Pose2::new(0.1, 0.8, 3.0), &CFG).is_some());
        assert_eq!(f.pose(at(400), Pose2::new(0.1, 0.8, -3.1), &CFG), None);
    }
}
