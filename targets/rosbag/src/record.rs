//! A simulated trial recorded (`vinepilot sim --bag FILE`): the trial's [`Tap`] writes the
//! rosbag2 recording of what the robot's sensors gave ([`SimBag`]) and the Foxglove MCAP of
//! what the navigator saw and decided ([`Decisions`]), either or both.

use crate::decisions::Decisions;
use crate::write::{SimBag, stamp_ns};
use std::fs::File;
use std::io::BufWriter;
use vinepilot_core::camera::Intrinsics;
use vinepilot_core::geometry::Transform;
use vinepilot_core::mission::Command;
use vinepilot_core::{Instant, Navigator, Pose2};
use vinepilot_sim::render::Image;
use vinepilot_sim::scenario::ObjectKind;
use vinepilot_sim::world::Truth;
use vinepilot_sim::{Press, SimPose, Tap};
use vinepilot_vision::{Rgb, TrunkPoint};

/// The recordings of one trial.
pub struct Recording {
    /// The rosbag2 recording, if asked for.
    pub bag: Option<SimBag<BufWriter<File>>>,
    /// The Foxglove recording, if asked for.
    pub view: Option<Decisions>,
    mount: Option<Transform>,
}

impl Recording {
    /// Recordings into `bag` and `view`.
    pub fn new(bag: Option<SimBag<BufWriter<File>>>, view: Option<Decisions>) -> Self {
        Self {
            bag,
            view,
            mount: None,
        }
    }

    /// Ends both files; the first error, if any.
    pub fn finish(self) -> Result<(), String> {
        let a = self.bag.map_or(Ok(()), SimBag::finish);
        let b = self.view.map_or(Ok(()), Decisions::finish);
        a.and(b)
    }
}

impl Tap for Recording {
    fn begin(&mut self, mount: &Transform, camera: Option<&Intrinsics>, truth: &Truth) {
        self.mount = Some(*mount);
        if let Some(b) = self.bag.as_mut() {
            b.begin(mount, camera, truth);
        }
        if let Some(v) = self.view.as_mut() {
            v.set_truth(
                truth
                    .things
                    .iter()
                    .map(|t| (t.x, t.y, t.kind == ObjectKind::Post))
                    .collect(),
            );
        }
    }

    fn odometry(
        &mut self,
        t: Instant,
        odom: Pose2,
        twist: [f64; 3],
        truth: SimPose,
        nav: &Navigator,
    ) {
        if let Some(b) = self.bag.as_mut() {
            b.odometry(t, odom, twist, truth, nav);
        }
        if let Some(v) = self.view.as_mut() {
            v.pose(stamp_ns(t), odom);
        }
    }

    fn press(&mut self, t: Instant, press: Press) {
        if let Some(b) = self.bag.as_mut() {
            b.press(t, press);
        }
    }

    fn commands(&mut self, t: Instant, cmds: &[Command]) {
        if let Some(v) = self.view.as_mut() {
            for c in cmds {
                match c {
                    Command::GoTo(g) => v.goal(g.pose),
                    Command::Status(s) => v.status(stamp_ns(t), s),
                    _ => {}
                }
            }
        }
    }

    fn frame(&mut self, t: Instant, image: Option<&Image>, trunks: &[TrunkPoint], nav: &Navigator) {
        if let Some(b) = self.bag.as_mut() {
            b.frame(t, image, trunks, nav);
        }
        if let (Some(v), Some(img), Some(m)) = (self.view.as_mut(), image, self.mount) {
            let rgb = Rgb {
                width: img.width,
                height: img.height,
                data: &img.rgb,
            };
            v.frame(stamp_ns(t), &m, &rgb, trunks, nav);
        }
    }
}
