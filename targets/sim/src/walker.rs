//! The simulated robot the trial drives through the hal traits: the walking model and its
//! odometry ([`Walker`], a [`Locomotion`] and a [`PoseSource`]: arrival error, scale and
//! heading drift, slips and jumps of the estimate) and the arm ([`Tool`], a [`TaskTool`]: a task takes its time, and
//! fails while failures are scheduled).

use crate::pose::SimPose;
use crate::rng::Rng;
use crate::robot::RobotModel;
use vinepilot_core::cluster::TrunkId;
use vinepilot_core::waypoint::Goal;
use vinepilot_core::{Duration, Instant, Pose2};
use vinepilot_hal::{
    ErrorKind, Locomotion, MotionStatus, PoseSource, StampedPose, TaskStatus, TaskTool,
};

/// The walking robot: its true pose, its odometry, and the goal it walks to.
pub struct Walker {
    /// True pose in the world.
    pub truth: SimPose,
    /// Odometry pose (what the robot believes), in `odom`.
    pub odom: SimPose,
    /// The goal it walks to, in `odom`.
    pub(crate) target: Option<SimPose>,
    pub(crate) failing: u32,
    pub(crate) fail_timer_ms: u64,
    pub(crate) status: MotionStatus,
    pub(crate) model: RobotModel,
    pub(crate) scale: f64,
    pub(crate) yaw_bias_per_m: f64,
    pub(crate) rng: Rng,
    /// A slip in progress: control steps left, and the odometry's change per step (x, y
    /// metres, yaw radians).
    pub(crate) slip: Option<(u32, (f64, f64, f64))>,
    /// The odometry's velocity over the last control step, in the body frame: forward and
    /// left metres per second, yaw radians per second; zero once it stands (a goal reached,
    /// failed or stopped). What a ROS odometry's twist reports.
    pub twist: [f64; 3],
}

impl Walker {
    pub(crate) fn new(start: SimPose, model: RobotModel, rng: &mut Rng) -> Self {
        let mut own = Rng(rng.fork());
        let scale = 1.0 + own.gauss() * model.drift_scale;
        let yaw_bias_per_m = own.gauss() * model.drift_yaw_per_m;
        Self {
            truth: start,
            odom: start,
            target: None,
            failing: 0,
            fail_timer_ms: 0,
            status: MotionStatus::Idle,
            model,
            scale,
            yaw_bias_per_m,
            rng: own,
            slip: None,
            twist: [0.0; 3],
        }
    }

    pub(crate) fn odom_pose(&self) -> Pose2 {
        self.odom.to_core()
    }

    /// Moves for `dt_s` seconds toward the target: the odometry reaches it, the true pose
    /// follows with the odometry's scale and heading errors.
    pub(crate) fn update(&mut self, dt_s: f64) {
        self.twist = [0.0; 3];
        if self.status != MotionStatus::Moving {
            return;
        }
        if self.failing > 0 {
            self.fail_timer_ms += (dt_s * 1000.0) as u64;
            if self.fail_timer_ms >= 1000 {
                self.failing -= 1;
                self.status = MotionStatus::Failed;
                self.target = None;
            }
            return;
        }
        let Some(SimPose {
            x_m: gx,
            y_m: gy,
            yaw_rad: gyaw,
        }) = self.target
        else {
            return;
        };
        let SimPose {
            x_m: ox,
            y_m: oy,
            yaw_rad: oyaw,
        } = self.odom;
        let (dx, dy) = (gx - ox, gy - oy);
        let dist = dx.hypot(dy);
        let step = (self.model.speed_mps * dt_s).min(dist);
        let (mx, my) = if dist > 1e-9 {
            (dx / dist * step, dy / dist * step)
        } else {
            (0.0, 0.0)
        };
        let dyaw = vinepilot_core::geometry::wrap_angle((gyaw - oyaw) as f32) as f64;
        let turn = dyaw.clamp(
            -self.model.yaw_rate_rps * dt_s,
            self.model.yaw_rate_rps * dt_s,
        );
        self.odom = SimPose::new(ox + mx, oy + my, oyaw + turn);
        // The same motion, in the body frame, happens to the true robot with the odometry's errors.
        let (c, s) = (oyaw.cos(), oyaw.sin());
        let (bx, by) = (c * mx + s * my, -s * mx + c * my);
        let SimPose {
            x_m: tx,
            y_m: ty,
            yaw_rad: tyaw,
        } = self.truth;
        let (tc, ts) = (tyaw.cos(), tyaw.sin());
        let k = self.scale;
        self.truth = SimPose::new(
            tx + k * (tc * bx - ts * by),
            ty + k * (ts * bx + tc * by),
            tyaw + turn + self.yaw_bias_per_m * step,
        );
        if dist - step < 1e-6 && (dyaw - turn).abs() < 1e-6 {
            self.status = MotionStatus::Reached;
            self.target = None;
        } else if dt_s > 0.0 {
            self.twist = [bx / dt_s, by / dt_s, turn / dt_s];
        }
    }

    /// The operator carries the robot to `start` (round the headland into the next aisle):
    /// the odometry moves by the same motion, seen from its own frame.
    pub(crate) fn carry_to(&mut self, start: SimPose) {
        let (dx, dy, dyaw) = (
            start.x_m - self.truth.x_m,
            start.y_m - self.truth.y_m,
            start.yaw_rad - self.truth.yaw_rad,
        );
        let d = self.odom.yaw_rad - self.truth.yaw_rad;
        let (c, s) = (d.cos(), d.sin());
        self.truth = start;
        self.odom = SimPose::new(
            self.odom.x_m + c * dx - s * dy,
            self.odom.y_m + s * dx + c * dy,
            self.odom.yaw_rad + dyaw,
        );
    }

    /// Moves the odometry frame by (`dx`, `dy`) metres: an odometry jump; the robot stays put.
    pub(crate) fn jump(&mut self, dx: f64, dy: f64) {
        self.odom.x_m += dx;
        self.odom.y_m += dy;
        if let Some(t) = &mut self.target {
            t.x_m += dx;
            t.y_m += dy;
        }
    }

    /// Starts a slip of the odometry estimate by `by` (x, y metres, yaw radians), spread evenly
    /// over `steps` control steps. The robot stays put and the walking controller keeps its
    /// goal in `odom`, so the robot walks off until the navigator corrects the goal.
    pub(crate) fn start_slip(&mut self, by: (f64, f64, f64), steps: u32) {
        let n = steps.max(1);
        let k = f64::from(n);
        self.slip = Some((n, (by.0 / k, by.1 / k, by.2 / k)));
    }

    /// One control step of a slip in progress.
    pub(crate) fn slip_step(&mut self) {
        let Some((left, d)) = self.slip else { return };
        self.odom = SimPose::new(
            self.odom.x_m + d.0,
            self.odom.y_m + d.1,
            self.odom.yaw_rad + d.2,
        );
        self.slip = (left > 1).then_some((left - 1, d));
    }
}

impl Locomotion for Walker {
    type Error = ErrorKind;
    fn go_to(&mut self, goal: &Goal) -> Result<(), ErrorKind> {
        if !goal.pose.is_finite() {
            return Err(ErrorKind::Rejected);
        }
        // The walking controller stops near, not at, the goal: arrival error per axis.
        let sigma = if goal.trunk.is_some() {
            self.model.arrival_sigma_m
        } else {
            0.0
        };
        let (ex, ey) = (self.rng.gauss() * sigma, self.rng.gauss() * sigma);
        self.target = Some(SimPose::new(
            goal.pose.x as f64 + ex,
            goal.pose.y as f64 + ey,
            goal.pose.yaw as f64,
        ));
        self.status = MotionStatus::Moving;
        self.fail_timer_ms = 0;
        Ok(())
    }
    fn stop(&mut self) -> Result<(), ErrorKind> {
        self.target = None;
        self.twist = [0.0; 3];
        self.status = MotionStatus::Idle;
        Ok(())
    }
    fn status(&mut self) -> Result<MotionStatus, ErrorKind> {
        let s = self.status;
        if matches!(s, MotionStatus::Reached | MotionStatus::Failed) {
            self.status = MotionStatus::Idle;
        }
        Ok(s)
    }
}

/// The walking robot is its own odometry: the estimate, stamped with the query time (the
/// trial wraps it in hal's `FaultyPoses` for a scenario's `[sensor_faults.odometry]`).
impl PoseSource for Walker {
    type Error = ErrorKind;
    fn pose_at(&mut self, t: Instant) -> Result<StampedPose, ErrorKind> {
        Ok(StampedPose {
            pose: self.odom_pose(),
            stamp: t,
        })
    }
}

/// The tool: a task takes `duration`, and fails while failures are scheduled.
pub struct Tool {
    pub(crate) running: Option<(TrunkId, Instant)>,
    pub(crate) duration: Duration,
    pub(crate) failing: u32,
    pub(crate) now: Instant,
}

impl TaskTool for Tool {
    type Error = ErrorKind;
    fn start(&mut self, trunk: TrunkId) -> Result<(), ErrorKind> {
        self.running = Some((trunk, self.now));
        Ok(())
    }
    fn abort(&mut self) -> Result<(), ErrorKind> {
        self.running = None;
        Ok(())
    }
    fn status(&mut self) -> Result<TaskStatus, ErrorKind> {
        let Some((_, since)) = self.running else {
            return Ok(TaskStatus::Idle);
        };
        if self.now.saturating_since(since) < self.duration {
            return Ok(TaskStatus::Running);
        }
        self.running = None;
        if self.failing > 0 {
            self.failing -= 1;
            Ok(TaskStatus::Failed)
        } else {
            Ok(TaskStatus::Done)
        }
    }
}
