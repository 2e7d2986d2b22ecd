//! The simulated robot without its navigator, stepped by a caller that takes its goals and
//! tasks from a navigator elsewhere (`vinepilot sim-robot`: the navigator is a ROS 2 node).
//!
//! It is the trial's robot, step for step ([`crate::trial`]): the same world, the same walking
//! model and odometry ([`Walker`]), the same arm ([`Tool`]), the same camera rendering the
//! same images from the same draws (the `render` detector's renderer, without its detector),
//! and the same control period. A caller that does what the trial does each step ([`act`],
//! then [`advance`](SimRobot::advance), [`sense`](SimRobot::sense),
//! [`progress`](SimRobot::progress)) with a navigator that answers as the trial's does sees the
//! trial's robot. Scheduled faults and sensor faults are not played: a scenario with any is
//! refused. The visits are scored from the truth: a task counts for the object nearest the
//! trunk it was started for (the navigator's estimate in `odom`, carried into the world with
//! the true and odometry poses, as the simulator scores), within [`VISIT_REACH_M`]; without
//! an estimate, for the object whose ideal goal is nearest the robot's true pose, within the
//! same distance.
//!
//! [`act`]: SimRobot::go_to

use crate::pose::SimPose;
use crate::render::{DepthModel, Image, Look, Renderer};
use crate::rendered::{rendered_camera, rendered_world};
use crate::rng::Rng;
use crate::robot::RobotModel;
use crate::scenario::{DetectorKind, ObjectKind, Scenario};
use crate::trial::STEP_MS;
use crate::walker::{Tool, Walker};
use crate::world::Truth;
use vinepilot_core::camera::Intrinsics;
use vinepilot_core::cluster::TrunkId;
use vinepilot_core::geometry::Transform;
use vinepilot_core::waypoint::Goal;
use vinepilot_core::{Duration, Instant, Pose2};
use vinepilot_hal::{Locomotion, MotionStatus, TaskStatus, TaskTool};

/// A task counts for an object within this distance of its trunk (or of whose ideal goal the
/// robot stands), metres (the simulator's attribution distance).
pub const VISIT_REACH_M: f64 = 0.3;

/// What the robot's sensors give at one control step.
pub struct Sensed {
    /// The step's time.
    pub t: Instant,
    /// The odometry pose, in `odom`.
    pub odom: Pose2,
    /// The odometry's velocity in the body frame: forward, left m/s; yaw rad/s.
    pub twist: [f64; 3],
    /// The true pose in the world.
    pub truth: SimPose,
    /// The camera's frame, when one is due: RGB and depth (metres) from the true pose.
    pub image: Option<Image>,
}

/// The simulated robot.
pub struct SimRobot {
    truth: Truth,
    walker: Walker,
    tool: Tool,
    renderer: Renderer,
    look: Look,
    sensor: DepthModel,
    cam: Intrinsics,
    mount: Transform,
    rng: Rng,
    now: Instant,
    step: u64,
    frame_every: u64,
    max_steps: u64,
    aisle: usize,
    offset_d_m: f64,
    /// For each task started: the object it was at (`None`: nothing in reach).
    tasks: Vec<Option<usize>>,
}

impl SimRobot {
    /// The robot of `scenario`'s trial with `seed`, for a navigator whose arm offset is
    /// `offset_d_m` metres (for scoring). Refuses an oracle scenario (it renders no image) and
    /// one with faults (not played here).
    pub fn new(scenario: &Scenario, seed: u64, offset_d_m: f64) -> Result<Self, String> {
        if scenario.camera.detector != DetectorKind::Render {
            return Err(format!(
                "scenario {} uses the oracle detector, which renders no image: a ROS 2 robot needs a `render` scenario (e.g. field-row-rendered)",
                scenario.name
            ));
        }
        if !scenario.faults.is_empty() || !scenario.sensor_faults.is_none() {
            return Err(format!(
                "scenario {} schedules faults, which sim-robot does not play: use one without [[faults]] and [sensor_faults]",
                scenario.name
            ));
        }
        // The trial's draws, in the trial's order (crate::trial::run_trial_tapped).
        let mut rng = Rng::new(seed);
        let truth = Truth::build(&scenario.world, &mut rng.fork());
        let model: RobotModel = crate::trial::robot_model(scenario);
        let start = truth
            .aisles
            .first()
            .ok_or_else(|| format!("scenario {} has no aisle", scenario.name))?
            .start;
        let walker = Walker::new(start, model, &mut rng);
        let cam = rendered_camera(&model, &scenario.camera);
        let (renderer, look) = rendered_world(&truth, &scenario.camera, seed);
        Ok(Self {
            renderer,
            look,
            sensor: DepthModel {
                range_m: scenario.camera.range_m,
                noise_m: scenario.camera.depth_noise_m,
                hole_fraction: scenario.camera.hole_fraction,
            },
            cam,
            mount: model.mount(),
            truth,
            walker,
            tool: Tool {
                running: None,
                duration: Duration::from_micros((scenario.task.duration_s * 1e6) as u64),
                failing: 0,
                now: Instant::ZERO,
            },
            rng,
            now: Instant::ZERO,
            step: 0,
            frame_every: ((1000.0 / scenario.camera.frame_hz) as u64 / STEP_MS).max(1),
            max_steps: (scenario.max_time_s * 1000.0) as u64 / STEP_MS,
            aisle: 0,
            offset_d_m,
            tasks: Vec::new(),
        })
    }

    /// The camera's intrinsics (the rendered image's own size).
    pub fn camera(&self) -> &Intrinsics {
        &self.cam
    }

    /// The camera's mount, `camera_optical → base_link`.
    pub fn mount(&self) -> &Transform {
        &self.mount
    }

    /// The world.
    pub fn truth(&self) -> &Truth {
        &self.truth
    }

    /// The time now.
    pub fn now(&self) -> Instant {
        self.now
    }

    /// Control steps taken, and the scenario's limit (`max_time_s`).
    pub fn steps(&self) -> (u64, u64) {
        (self.step, self.max_steps)
    }

    /// The odometry now, without a camera frame (the pose before `Start`).
    pub fn pose(&self) -> Sensed {
        Sensed {
            t: self.now,
            odom: self.walker.odom_pose(),
            twist: self.walker.twist,
            truth: self.walker.truth,
            image: None,
        }
    }

    /// Walk to `goal` (in `odom`); `trunk` says whether it is abreast of a trunk (the walking
    /// controller then stops near, not at, it). A non-finite goal is refused.
    pub fn go_to(&mut self, goal: Pose2, trunk: bool) -> Result<(), String> {
        // The walking model reads the pose and whether a trunk is served, not the quaternion.
        let g = Goal {
            pose: goal,
            trunk: trunk.then_some(TrunkId(0)),
            orientation: [0.0, 0.0, 0.0, 1.0],
        };
        self.walker
            .go_to(&g)
            .map_err(|e| format!("goal refused: {e:?}"))
    }

    /// Stop and stand.
    pub fn stop(&mut self) {
        // The walker's stop cannot fail (it always answers `Ok`).
        self.walker.stop().unwrap_or(());
    }

    /// Start the task where the robot stands, for the trunk the navigator estimates at
    /// `trunk_odom` (x, y metres in `odom`; `None` if it did not say).
    pub fn start_task(&mut self, trunk_odom: Option<(f64, f64)>) {
        let at = self.walker.truth;
        let o = self.walker.odom;
        // odom → world: the rigid motion taking the odometry pose onto the true pose.
        let world = trunk_odom.map(|(x, y)| {
            let d = at.yaw_rad - o.yaw_rad;
            let (c, s) = (d.cos(), d.sin());
            let (dx, dy) = (x - o.x_m, y - o.y_m);
            (at.x_m + c * dx - s * dy, at.y_m + s * dx + c * dy)
        });
        let near = self
            .truth
            .things
            .iter()
            .enumerate()
            .map(|(i, t)| match world {
                Some((x, y)) => (i, (t.x - x).hypot(t.y - y)),
                None => {
                    let g = self.truth.ideal_goal(t, self.offset_d_m);
                    (i, (g.x_m - at.x_m).hypot(g.y_m - at.y_m))
                }
            })
            .filter(|&(_, d)| d <= VISIT_REACH_M)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i);
        self.tasks.push(near);
        // The tool always answers `Ok`.
        self.tool.start(TrunkId(0)).unwrap_or(());
    }

    /// Abort the running task.
    pub fn abort_task(&mut self) {
        self.tool.abort().unwrap_or(());
    }

    /// One control step of time, as the trial's `advance`.
    pub fn advance(&mut self) {
        self.now = self.now + Duration::from_millis(STEP_MS);
        self.tool.now = self.now;
        self.walker.update(STEP_MS as f64 / 1000.0);
    }

    /// The odometry, and the camera's frame when one is due, as the trial's `sense`.
    pub fn sense(&mut self) -> Sensed {
        let k = self.step;
        self.step += 1;
        let image = k.is_multiple_of(self.frame_every).then(|| {
            self.renderer.render(
                &self.cam,
                &self.mount,
                self.walker.truth,
                &self.look,
                &self.sensor,
                &mut self.rng,
            )
        });
        Sensed {
            image,
            ..self.pose()
        }
    }

    /// The walking controller's and the arm's status, as the trial's `progress` reads them
    /// (a `Reached`, `Failed`, `Done` or `Failed` is reported once).
    pub fn progress(&mut self) -> (MotionStatus, TaskStatus) {
        let m = self.walker.status().unwrap_or(MotionStatus::Idle);
        let t = self.tool.status().unwrap_or(TaskStatus::Idle);
        (m, t)
    }

    /// Is the robot standing (no goal)?
    pub fn standing(&self) -> bool {
        self.walker.status != MotionStatus::Moving
    }

    /// At the end of a row: the operator walks the robot round the headland into the next
    /// aisle (20 s), as the trial does; `false` when it was the last.
    pub fn next_aisle(&mut self) -> bool {
        self.aisle += 1;
        let Some(a) = self.truth.aisles.get(self.aisle).copied() else {
            return false;
        };
        self.walker.carry_to(a.start);
        self.now = self.now + Duration::from_secs(20);
        // The trial's loop spends a control step on the turn (no frame), so the camera keeps
        // its phase.
        self.step += 1;
        true
    }

    /// The visits so far: each target vine's index in `truth.things` with the tasks started
    /// at it, and the tasks at posts and at nothing.
    pub fn visits(&self) -> Visits {
        let mut v = Visits::default();
        for (i, _) in self.truth.targets() {
            v.vines
                .push((i, self.tasks.iter().filter(|&&t| t == Some(i)).count()));
        }
        for t in &self.tasks {
            match t.map(|i| self.truth.things[i].kind) {
                Some(ObjectKind::Post) => v.at_posts += 1,
                Some(_) => {}
                None => v.at_nothing += 1,
            }
        }
        v
    }
}

/// The tasks a [`SimRobot`] was given, against the truth.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Visits {
    /// Each target vine (index in `truth.things`) and the tasks started at it.
    pub vines: Vec<(usize, usize)>,
    /// Tasks started at a post.
    pub at_posts: usize,
    /// Tasks started with no object in reach.
    pub at_nothing: usize,
}

impl Visits {
    /// Target vines with at least one task.
    pub fn visited(&self) -> usize {
        self.vines.iter().filter(|v| v.1 > 0).count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_robot_is_the_trials_and_refuses_what_it_cannot_play() {
        let sc = Scenario::load("field-row-rendered").unwrap();
        let mut r = SimRobot::new(&sc, 7, 0.9).unwrap();
        assert_eq!((r.camera().width(), r.camera().height()), (256, 144));
        // The first step renders a frame; the camera then skips a step (5 Hz at 10 Hz).
        r.advance();
        assert!(r.sense().image.is_some());
        r.advance();
        assert!(r.sense().image.is_none());
        assert_eq!(r.now(), Instant::from_micros(200_000));
        // A goal 1 m ahead is walked to and reported reached once.
        let p = r.pose().odom;
        r.go_to(Pose2::new(p.x + 1.0, p.y, p.yaw), false).unwrap();
        let mut reached = 0;
        for _ in 0..40 {
            r.advance();
            if r.progress().0 == MotionStatus::Reached {
                reached += 1;
            }
        }
        assert_eq!(reached, 1);
        assert!(r.standing());
        assert!(r.go_to(Pose2::new(f32::NAN, 0.0, 0.0), true).is_err());
        let oracle = Scenario::load("field-row").unwrap();
        assert!(
            SimRobot::new(&oracle, 7, 0.9)
                .err()
                .unwrap()
                .contains("oracle")
        );
        let mut faulty = sc.clone();
        faulty.faults = Scenario::load("camera-loss").unwrap().faults;
        let e = SimRobot::new(&faulty, 7, 0.9).err().unwrap();
        assert!(e.contains("schedules faults"), "{e}");
    }
}
