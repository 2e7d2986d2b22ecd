//! What `vinepilot bag` found and decided, as it goes ([`Outcome`]) and as `report.json`
//! ([`BagReport`], schema `vinepilot.bag.v1`, `docs/report.md`): the frames and why any was
//! skipped, the detections, the goals with their stamps, the states with their reasons, the
//! confirmed trunks and the row.
//!
//! This module gathers the outcome and scores it against a simulated recording's ground
//! truth; the report's types are defined in [`crate::report`] and re-exported here.

use crate::index::{Index, TopicInfo, Topics};
use crate::msgs::CameraInfo;
pub use crate::report::{BagReport, Frames, GoalOut, GroundTruth, StateOut, TrunkOut};
use std::collections::BTreeMap;
use vinepilot_core::Navigator;
use vinepilot_core::cluster::Visit;
use vinepilot_core::geometry::Transform;
use vinepilot_core::mission::Status;
use vinepilot_core::waypoint::Goal;
use vinepilot_sim::rendered::Kept;
use vinepilot_vision::Unmeasured;

/// Scores `visits` (stamp in ns, trunk in `odom`) against `ix`'s truth within `gate_m`.
fn score(visits: &[(u64, [f32; 2])], ix: &Index, gate_m: f64) -> Option<GroundTruth> {
    let t = &ix.truth;
    if t.vines.is_empty() && t.posts.is_empty() {
        return None;
    }
    let mut g = GroundTruth {
        vines: t.vines.len(),
        posts: t.posts.len(),
        vines_visited: 0,
        tasks_at_posts: 0,
        tasks_at_nothing: 0,
        tasks_unscored: 0,
    };
    let mut seen = std::collections::BTreeSet::new();
    let near = |list: &[(f64, f64)], p: (f64, f64)| {
        list.iter()
            .enumerate()
            .map(|(i, v)| (i, (v.0 - p.0).hypot(v.1 - p.1)))
            .filter(|&(_, d)| d <= gate_m)
            .min_by(|a, b| a.1.total_cmp(&b.1))
    };
    for &(ns, p) in visits {
        let (Ok(odom), Ok(truth)) = (
            crate::tf::pose_at(&ix.poses, ns),
            crate::tf::pose_at(&t.poses, ns),
        ) else {
            g.tasks_unscored += 1;
            continue;
        };
        let sim = |q: vinepilot_core::Pose2| {
            vinepilot_sim::SimPose::new(q.x.into(), q.y.into(), q.yaw.into())
        };
        let w =
            vinepilot_sim::pose::odom_to_world((p[0].into(), p[1].into()), sim(truth), sim(odom));
        match (near(&t.vines, w), near(&t.posts, w)) {
            (Some((i, dv)), post) if post.is_none_or(|(_, dp)| dv <= dp) => {
                seen.insert(i);
            }
            (_, Some(_)) => g.tasks_at_posts += 1,
            _ => g.tasks_at_nothing += 1,
        }
    }
    g.vines_visited = seen.len();
    Some(g)
}

/// The report being gathered.
#[derive(Debug)]
pub struct Outcome {
    t0: u64,
    last_ns: u64,
    topics: Vec<TopicInfo>,
    camera: BTreeMap<&'static str, serde_json::Value>,
    frames: Frames,
    detections: u64,
    beyond_range: u64,
    unmappable: u64,
    unmeasured: Unmeasured,
    observations: u64,
    /// Observations lost beyond a frame's capacity.
    pub overflowed: u64,
    /// Tasks started.
    pub tasks_started: u64,
    /// Tasks done.
    pub tasks_done: u64,
    goals: Vec<GoalOut>,
    states: Vec<StateOut>,
    path: Vec<[f32; 2]>,
    visits: Vec<(u64, [f32; 2])>,
    notes: Vec<String>,
}

impl Outcome {
    /// A report of the bag indexed as `ix`, whose camera is `info`, timed from `t0` (ns).
    pub fn new(ix: &Index, info: &CameraInfo, t0: u64) -> Self {
        let mut camera = BTreeMap::new();
        camera.insert("width_px", info.width.into());
        camera.insert("height_px", info.height.into());
        for (k, v) in [
            ("fx_px", info.k[0]),
            ("fy_px", info.k[4]),
            ("cx_px", info.k[2]),
            ("cy_px", info.k[5]),
        ] {
            camera.insert(k, v.into());
        }
        camera.insert("distortion_model", info.distortion_model.clone().into());
        let mut notes = Vec::new();
        if info.d.iter().any(|&d| d != 0.0) {
            notes.push(format!(
                "the camera info gives {} distortion coefficients that are not all zero; the images are used as they are (not undistorted)",
                info.distortion_model
            ));
        }
        if ix.poses_not_finite > 0 {
            notes.push(format!(
                "{} poses had a coordinate, heading or twist that is not finite, skipped",
                ix.poses_not_finite
            ));
        }
        if ix.unknown_presses > 0 {
            notes.push(format!(
                "{} operator messages were neither start nor estop, skipped",
                ix.unknown_presses
            ));
        }
        Self {
            t0,
            last_ns: ix.poses.last().map_or(t0, |p| p.ns),
            topics: ix.topics.clone(),
            camera,
            frames: Frames {
                colour: ix.colour.len() as u64,
                depth: ix.depth.len() as u64,
                ..Frames::default()
            },
            detections: 0,
            beyond_range: 0,
            unmappable: 0,
            unmeasured: Unmeasured::default(),
            observations: 0,
            overflowed: 0,
            tasks_started: 0,
            tasks_done: 0,
            goals: Vec::new(),
            states: Vec::new(),
            path: Vec::new(),
            visits: Vec::new(),
            notes,
        }
    }

    fn secs(&self, t_us: u64) -> f64 {
        t_us as f64 / 1e6
    }

    /// The robot was at `p`.
    pub fn pose(&mut self, p: vinepilot_core::Pose2) {
        if self
            .path
            .last()
            .is_none_or(|q| (q[0] - p.x).hypot(q[1] - p.y) >= 0.1)
            && p.is_finite()
        {
            self.path.push([p.x, p.y]);
        }
    }

    /// A task ended at `t_us` at the trunk at `p` (`odom`, metres).
    pub fn visit(&mut self, t_us: u64, p: [f32; 2]) {
        self.visits.push((self.t0 + t_us * 1000, p));
    }

    /// A frame skipped at `ns`, and why.
    pub fn skip(&mut self, ns: u64, why: &str) {
        *self.frames.skipped.entry(why.to_string()).or_insert(0) += 1;
        if self.frames.first_skipped_s.len() < 20 {
            self.frames
                .first_skipped_s
                .push(ns.saturating_sub(self.t0) as f64 / 1e9);
        }
    }

    /// The detector failed on a frame with `error` (the first error is kept in the notes).
    pub fn detector_failed(&mut self, error: &str) {
        if self.frames.detector_failed == 0 {
            self.notes
                .push(format!("the detector failed on a frame: {error}"));
        }
        self.frames.detector_failed += 1;
    }

    /// A frame processed: `found` trunk points, of which `kept` became observations, and the
    /// trunk instances that gave no point.
    pub fn frame(&mut self, found: usize, kept: &Kept, unmeasured: Unmeasured) {
        self.frames.processed += 1;
        self.detections += found as u64;
        self.beyond_range += kept.beyond_range;
        self.unmappable += kept.unmappable;
        self.unmeasured.add(unmeasured);
        self.observations += kept.observations.len() as u64;
    }

    /// A goal sent at `t_us`.
    pub fn goal(&mut self, t_us: u64, g: &Goal) {
        self.goals.push(GoalOut {
            t_s: self.secs(t_us),
            x_m: g.pose.x,
            y_m: g.pose.y,
            yaw_rad: g.pose.yaw,
            trunk: g.trunk.map(|t| t.0),
        });
    }

    /// A status sent at `t_us`.
    pub fn status(&mut self, t_us: u64, s: &Status) {
        self.states.push(StateOut {
            t_s: self.secs(t_us),
            state: s.state.name(),
            visited: s.visited,
            skipped: s.skipped,
            pending: s.pending,
            reason: s.reason.map(vinepilot_sim::describe),
        });
    }

    /// The report, with the navigator's end state.
    pub fn finish(
        self,
        nav: &Navigator,
        topics: &Topics,
        mount: &Transform,
        ix: &Index,
    ) -> BagReport {
        let ground_truth = score(
            &self.visits,
            ix,
            f64::from(nav.config().cluster.gate_radius_m),
        );
        let c = nav.correction();
        let trunks = nav
            .table()
            .confirmed()
            .map(|t| {
                let p = c.to_odom(t.position());
                TrunkOut {
                    id: t.id().0,
                    x_m: p.x,
                    y_m: p.y,
                    spread_m: t.spread_m(),
                    visit: match t.visit() {
                        Visit::Pending => "pending".into(),
                        Visit::Visited => "visited".into(),
                        Visit::Skipped(why) => format!("skipped: {why:?}"),
                    },
                }
            })
            .collect();
        let row = nav.row().map(|r| {
            let o = c.to_odom(r.primary.origin);
            [o.x, o.y, r.primary.dir.0, r.primary.dir.1]
        });
        let mut read = BTreeMap::new();
        read.insert("colour", topics.colour.clone());
        read.insert("depth", topics.depth.clone());
        read.insert("camera_info", topics.info.clone());
        read.insert(
            "pose",
            match &topics.pose {
                crate::index::PoseInput::Odom(t) => t.clone(),
                crate::index::PoseInput::Tf {
                    topic,
                    parent,
                    child,
                } => format!("{topic} {parent}→{child}"),
            },
        );
        let [x, y, z] = mount.translation();
        let [qx, qy, qz, qw] = mount.quaternion();
        BagReport {
            schema: "vinepilot.bag.v1",
            topics: self.topics,
            read,
            camera: self.camera,
            mount: [x, y, z, qx, qy, qz, qw],
            duration_s: self.last_ns.saturating_sub(self.t0) as f64 / 1e9,
            frames: self.frames,
            detections: self.detections,
            beyond_range: self.beyond_range,
            unmappable: self.unmappable,
            unmeasured: self.unmeasured,
            observations: self.observations,
            overflowed: self.overflowed,
            tasks_started: self.tasks_started,
            tasks_done: self.tasks_done,
            goals: self.goals,
            states: self.states,
            final_state: nav.state().name(),
            trunks,
            row,
            path_m: self.path,
            notes: self.notes,
            ground_truth,
        }
    }
}
