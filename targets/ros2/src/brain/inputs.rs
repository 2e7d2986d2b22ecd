//! The brain's inputs as the navigator's events, in stamp order (the inputs of paper steps
//! 1–5 on live messages): each odometry message is a `Pose` event, after which the goal's
//! arrival (`topic` mode) and the task's timeout are judged; a goal's result, the arm's reply
//! and an operator's press are their events; the watchdog's silence lets the held frames go
//! without depth and advances time by a `Tick`; camera info, static TF and the images go to
//! [`crate::frames`], and each paired frame whose pose is there is detected, placed and fed as
//! `Observations` (paper step 1). Every event goes through the parent's `feed`, which turns
//! the commands into outs.

use super::{Brain, MAX_POSES, Out, Press, TICK_STEP_US};
use crate::params::GoalMode;
use crate::status::Bad;
use vinepilot_core::depth::DepthImage;
use vinepilot_core::mission::Event;
use vinepilot_core::observation::CameraPose;
use vinepilot_core::{Instant, Pose2};
use vinepilot_rosbag::images::{Colour, Depth};
use vinepilot_rosbag::msgs::{CameraInfo, Image, Odometry, TransformStamped, yaw_of};
use vinepilot_rosbag::read::PoseSample;
use vinepilot_rosbag::tf;
use vinepilot_sim::camera::FRAME_CAPACITY;
use vinepilot_vision::Rgb;

impl Brain {
    /// A `nav_msgs/Odometry`.
    pub fn odometry(&mut self, o: &Odometry) {
        self.counts.odom_in += 1;
        let Some(ns) = o.header.stamp.nanos() else {
            return self
                .counts
                .bad(Bad::Odometry, "odometry with an invalid stamp");
        };
        let (p, tw) = (&o.pose.pose, &o.twist.twist);
        let pose = Pose2::new(
            p.position.x as f32,
            p.position.y as f32,
            yaw_of(&p.orientation),
        );
        let twist = [tw.linear.x, tw.linear.y, tw.angular.z];
        if !pose.is_finite() || twist.iter().any(|v| !v.is_finite()) {
            return self
                .counts
                .bad(Bad::Odometry, "odometry that is not finite");
        }
        if self.poses.back().is_some_and(|b| ns <= b.ns) {
            return self
                .counts
                .bad(Bad::Odometry, "odometry stamp not after the previous one");
        }
        self.t0_ns.get_or_insert(ns);
        self.poses.push_back(PoseSample {
            ns,
            seq: 0,
            pose,
            twist: Some(twist),
        });
        if self.poses.len() > MAX_POSES {
            self.poses.pop_front();
        }
        // Frames taken before this pose first, then the pose, then those at its stamp.
        self.feed_held(|f| f < ns);
        let t = self.us(ns);
        self.feed(t, &Event::Pose(pose));
        self.feed_held(|f| f <= ns);
        self.judge(t, pose, twist);
    }

    /// The goal's arrival (`topic` mode) and the task's timeout, after the pose at `t`.
    fn judge(&mut self, t: u64, pose: Pose2, twist: [f64; 3]) {
        // The goal held now, even one refined by this stamp's frame: the walking controller
        // that stopped there reached what it walked to, as the simulator's reports it.
        if self.p.goal_mode == GoalMode::Topic
            && let Some((g, _)) = self.goal
        {
            let s = self.p.standing_mps;
            let still = twist[0].hypot(twist[1]) <= s && twist[2].abs() <= s;
            let d = f64::from(pose.x - g.pose.x).hypot(f64::from(pose.y - g.pose.y));
            if still && d <= self.p.arrival_tolerance_m {
                self.goal = None;
                self.counts.arrivals += 1;
                self.feed(t, &Event::GoalReached);
            }
        }
        let limit = (self.p.task_timeout_s * 1e6) as u64;
        if let Some((since, _)) = self.task
            && t.saturating_sub(since) >= limit
        {
            self.task = None;
            self.counts.task_timeouts += 1;
            self.out.push(Out::AbortTask);
            self.feed(t, &Event::TaskFailed);
        }
    }

    /// A `NavigateToPose` result for goal number `seq`: reached or not (`nav2` mode).
    pub fn goal_outcome(&mut self, seq: u64, reached: bool) {
        if self.goal.is_some_and(|g| g.1 == seq) {
            self.goal = None;
            let e = if reached {
                Event::GoalReached
            } else {
                Event::GoalFailed
            };
            self.feed(self.last_us, &e);
        } else {
            self.counts.stale_outcomes += 1;
        }
    }

    /// The arm's reply to task call number `seq`.
    pub fn task_reply(&mut self, seq: u64, success: bool) {
        if self.task.is_some_and(|t| t.1 == seq) {
            self.task = None;
            let e = if success {
                Event::TaskDone
            } else {
                Event::TaskFailed
            };
            self.feed(self.last_us, &e);
        } else {
            self.counts.stale_outcomes += 1;
        }
    }

    /// An operator's press; `Err` (not fed) before any odometry.
    pub fn press(&mut self, p: Press) -> Result<(), String> {
        if self.t0_ns.is_none() {
            return Err(format!("no odometry on {} yet", self.p.odom_topic));
        }
        let e = match p {
            Press::Start => Event::Start,
            Press::Pause => Event::Pause,
            Press::Resume => Event::Resume,
            Press::EStop => Event::EStop,
            Press::Reset => Event::Reset,
        };
        self.feed(self.last_us, &e);
        Ok(())
    }

    /// The watchdog, with the wall time since the last odometry and the last colour image,
    /// seconds: odometry silent past its timeout lets the held frames go as frames without
    /// depth (they cannot be placed), so the navigator's sensor failsafe sees the loss; both
    /// silent past theirs advance the navigator's time by a `Tick` at the last message's time
    /// plus the silence (the shorter of the two), at most one every [`TICK_STEP_US`].
    pub fn silence(&mut self, odom_s: f64, colour_s: f64) {
        if self.t0_ns.is_none() {
            return;
        }
        if odom_s > self.p.odom_timeout_s {
            while let Some((ns, _, _)) = self.frames.next_due(|_| true) {
                self.counts.frames_unplaced += 1;
                let t = self.us(ns);
                self.feed(
                    t,
                    &Event::Observations {
                        batch: &[],
                        depth_ok: false,
                    },
                );
            }
            if colour_s > self.p.camera_timeout_s {
                let t = self.message_us + (odom_s.min(colour_s) * 1e6) as u64;
                if t >= self.last_us + TICK_STEP_US {
                    self.counts.ticks += 1;
                    self.feed(t, &Event::Tick);
                }
            }
        }
    }

    /// A `sensor_msgs/CameraInfo`.
    pub fn camera_info(&mut self, info: &CameraInfo) {
        self.frames.camera_info(info, &mut self.counts);
    }

    /// A `tf2_msgs/TFMessage` of static transforms.
    pub fn tf_static(&mut self, t: Vec<TransformStamped>) {
        self.frames.tf_static(t, &mut self.counts);
    }

    /// A colour `sensor_msgs/Image`; its frame is fed if its pose is there.
    pub fn colour_image(&mut self, m: &Image) {
        self.frames.colour_image(m, &mut self.counts);
        self.feed_ready();
    }

    /// A depth `sensor_msgs/Image`; its frame is fed if its pose is there.
    pub fn depth_image(&mut self, m: &Image) {
        self.frames.depth_image(m, &mut self.counts);
        self.feed_ready();
    }

    /// Feeds the held frames whose pose is there.
    fn feed_ready(&mut self) {
        if let Some(l) = self.poses.back().map(|p| p.ns) {
            self.feed_held(|f| f <= l);
        }
    }

    /// Feeds the held frames whose stamps pass `due`, in order.
    fn feed_held(&mut self, due: impl Fn(u64) -> bool) {
        while let Some((ns, c, d)) = self.frames.next_due(&due) {
            self.frame(ns, &c, &d);
        }
    }

    /// One paired frame with its pose: detect, place, feed.
    fn frame(&mut self, ns: u64, colour: &Colour, depth: &Depth) {
        let t = self.us(ns);
        // The poses as one slice without a copy (the deque is made contiguous in place).
        let odom = tf::pose_at(self.poses.make_contiguous(), ns);
        let placed = match (self.frames.camera(), self.frames.mount(), odom) {
            (Some(cam), Some(mount), Ok(odom)) => Some((*cam, *mount, odom)),
            (_, None, _) => {
                // The missing link of the static chain, once the camera's frame is known.
                let why = self
                    .frames
                    .mount_error()
                    .unwrap_or("no static transform to the camera yet");
                self.counts.note_skip(why);
                None
            }
            _ => {
                self.counts
                    .note_skip("no odometry around the frame's stamp");
                None
            }
        };
        let Some((cam, mount, odom)) = placed else {
            self.counts.frames_skipped += 1;
            return;
        };
        let (Ok(d), Ok(cam_pose)) = (
            DepthImage::metres(&depth.metres, depth.width, depth.height),
            CameraPose::new(&mount, odom),
        ) else {
            self.counts.frames_skipped += 1;
            self.counts.note_skip("depth or pose unusable");
            return;
        };
        let rgb = Rgb {
            width: colour.width,
            height: colour.height,
            data: &colour.rgb,
        };
        let (found, depth_ok) = match self
            .detector
            .detect(&rgb, &d, &cam, &self.nav.config().depth)
        {
            Ok(f) => {
                self.counts.unmeasured.add(f.unmeasured);
                (f.trunks, true)
            }
            Err(e) => {
                // Fed without depth, not skipped: its reason is the detector's own.
                self.counts.detector_failed += 1;
                self.counts.last_detector_error = Some(e);
                (Vec::new(), false)
            }
        };
        let mut kept = vinepilot_sim::rendered::to_observations(
            &found,
            &cam_pose,
            Instant::from_micros(t),
            self.p.trunk_range_m,
        );
        self.counts.beyond_range += kept.beyond_range;
        self.counts.unmappable += kept.unmappable;
        if kept.observations.len() > FRAME_CAPACITY {
            self.counts.observations_over += (kept.observations.len() - FRAME_CAPACITY) as u64;
            kept.observations.truncate(FRAME_CAPACITY);
        }
        self.counts.frames_fed += 1;
        self.counts.last_frame_ns = ns;
        self.feed(
            t,
            &Event::Observations {
                batch: &kept.observations,
                depth_ok,
            },
        );
    }
}
