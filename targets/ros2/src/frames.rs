//! The camera side of the node (paper step 1's input): the camera info, the mount from static
//! TF, and colour and depth images, each decoded and checked against the camera info, paired
//! by stamp (the depth nearest a colour image, within `pair_tolerance_ms`), and held until
//! the brain has the odometry of their stamp ([`Frames::next_due`]). What cannot be used is
//! counted in [`Counts`] by kind; nothing here panics or blocks.

use crate::params::Params;
use crate::status::{Bad, Counts};
use std::collections::VecDeque;
use vinepilot_core::camera::Intrinsics;
use vinepilot_core::geometry::Transform;
use vinepilot_rosbag::images::{self, Colour, Depth};
use vinepilot_rosbag::msgs::{CameraInfo, Image, TransformStamped};
use vinepilot_rosbag::tf;

/// Frames (colour, or paired and waiting for odometry) held at most; beyond, the oldest is
/// dropped and counted.
pub const MAX_HELD_FRAMES: usize = 8;
/// Depth images kept for pairing.
pub const MAX_HELD_DEPTH: usize = 8;
/// Static transforms kept.
pub const MAX_STATICS: usize = 256;

/// The camera info, the mount and the images waiting.
pub struct Frames {
    colour_topic: String,
    depth_topic: String,
    base_frame: String,
    pair_tolerance_ns: u64,
    cam: Option<(Intrinsics, String)>,
    statics: Vec<TransformStamped>,
    mount: Option<Transform>,
    colour: VecDeque<(u64, Colour)>,
    depth: VecDeque<(u64, Depth)>,
    held: VecDeque<(u64, Colour, Depth)>,
    last_colour_ns: Option<u64>,
    last_depth_ns: Option<u64>,
    mount_error: Option<String>,
}

impl Frames {
    /// Nothing yet, with the topics, the body frame and the pairing tolerance of `p`.
    pub fn new(p: &Params) -> Self {
        Self {
            colour_topic: p.colour_topic.clone(),
            depth_topic: p.depth_topic.clone(),
            base_frame: p.base_frame.clone(),
            pair_tolerance_ns: (p.pair_tolerance_ms * 1e6) as u64,
            cam: None,
            statics: Vec::new(),
            mount: None,
            colour: VecDeque::new(),
            depth: VecDeque::new(),
            held: VecDeque::new(),
            last_colour_ns: None,
            last_depth_ns: None,
            mount_error: None,
        }
    }

    /// The camera's intrinsics, once a camera info came.
    pub fn camera(&self) -> Option<&Intrinsics> {
        self.cam.as_ref().map(|c| &c.0)
    }

    /// The camera's mount (`camera_optical → base_link`), once static TF gave it.
    pub fn mount(&self) -> Option<&Transform> {
        self.mount.as_ref()
    }

    /// The oldest held pair, if its stamp passes `due`.
    pub fn next_due(&mut self, due: impl Fn(u64) -> bool) -> Option<(u64, Colour, Depth)> {
        if self.held.front().is_some_and(|f| due(f.0)) {
            self.held.pop_front()
        } else {
            None
        }
    }

    /// A `sensor_msgs/CameraInfo`.
    pub fn camera_info(&mut self, info: &CameraInfo, c: &mut Counts) {
        c.info_in += 1;
        let [fx, _, cx, _, fy, cy, ..] = info.k;
        match Intrinsics::new(
            fx as f32,
            fy as f32,
            cx as f32,
            cy as f32,
            info.width,
            info.height,
        ) {
            Ok(k) => {
                let frame = info.header.frame_id.clone();
                if self.cam.as_ref().is_none_or(|(_, f)| *f != frame) {
                    self.mount = None;
                }
                self.cam = Some((k, frame));
                self.try_mount();
            }
            Err(e) => c.bad(
                Bad::CameraInfo,
                &format!("camera info without a usable K ({e}): fx {fx}, fy {fy}"),
            ),
        }
    }

    /// A `tf2_msgs/TFMessage` of static transforms: each replaces the one of its child frame
    /// (a frame has one parent, as in tf2); beyond [`MAX_STATICS`] frames, new ones are
    /// counted and dropped.
    pub fn tf_static(&mut self, t: Vec<TransformStamped>, c: &mut Counts) {
        for tr in t {
            if let Some(old) = self
                .statics
                .iter_mut()
                .find(|s| s.child_frame_id == tr.child_frame_id)
            {
                *old = tr;
            } else if self.statics.len() < MAX_STATICS {
                self.statics.push(tr);
            } else {
                c.statics_over += 1;
            }
        }
        self.mount = None;
        self.try_mount();
    }

    /// Why there is no mount yet (`no static transform to the camera: ` and the static chain
    /// that is missing), once the camera's frame is known and while there is none.
    pub fn mount_error(&self) -> Option<&str> {
        self.mount_error.as_deref()
    }

    fn try_mount(&mut self) {
        if self.mount.is_none()
            && let Some((_, frame)) = &self.cam
        {
            match tf::mount(&self.statics, &self.base_frame, frame) {
                Ok(m) => (self.mount, self.mount_error) = (Some(m), None),
                Err(e) => {
                    self.mount_error = Some(format!("no static transform to the camera: {e}"))
                }
            }
        }
    }

    /// A colour `sensor_msgs/Image`.
    pub fn colour_image(&mut self, m: &Image, c: &mut Counts) {
        let Some(ns) = m.header.stamp.nanos() else {
            c.colour_in += 1;
            return c.bad(Bad::Step, "a colour image with an invalid stamp");
        };
        // An image at or before the last one's stamp (sent again, or out of order) is not
        // taken in, only counted.
        if self.last_colour_ns.is_some_and(|l| ns <= l) {
            c.duplicates += 1;
            return;
        }
        c.colour_in += 1;
        self.last_colour_ns = Some(ns);
        match images::colour(m) {
            Ok(im) => {
                if !self.fits(im.width, im.height, "colour", c) {
                    return;
                }
                self.colour.push_back((ns, im));
                if self.colour.len() > MAX_HELD_FRAMES {
                    self.colour.pop_front();
                    c.frames_dropped += 1;
                }
                self.pair(c);
            }
            Err(e) => c.bad(Bad::of(&e), &format!("{}: {e}", self.colour_topic)),
        }
    }

    /// A depth `sensor_msgs/Image`.
    pub fn depth_image(&mut self, m: &Image, c: &mut Counts) {
        let Some(ns) = m.header.stamp.nanos() else {
            c.depth_in += 1;
            return c.bad(Bad::Step, "a depth image with an invalid stamp");
        };
        if self.last_depth_ns.is_some_and(|l| ns <= l) {
            c.duplicates += 1;
            return;
        }
        c.depth_in += 1;
        self.last_depth_ns = Some(ns);
        match images::depth(m) {
            Ok(d) => {
                if !self.fits(d.width, d.height, "depth", c) {
                    return;
                }
                self.depth.push_back((ns, d));
                if self.depth.len() > MAX_HELD_DEPTH {
                    self.depth.pop_front();
                    c.depth_dropped += 1;
                }
                self.pair(c);
            }
            Err(e) => c.bad(Bad::of(&e), &format!("{}: {e}", self.depth_topic)),
        }
    }

    /// Does a `w`×`h` image match the camera info? Counted as a bad size if not; a colour
    /// image before any camera info is a frame skipped.
    fn fits(&self, w: u32, h: u32, what: &str, c: &mut Counts) -> bool {
        match &self.cam {
            None => {
                if what == "colour" {
                    c.frames_skipped += 1;
                }
                c.note_skip("no camera info yet");
                false
            }
            Some((k, _)) if (k.width(), k.height()) != (w, h) => {
                let why = format!(
                    "{what} image {w}×{h} but the camera info says {}×{}",
                    k.width(),
                    k.height()
                );
                c.bad(Bad::Size, &why);
                false
            }
            Some(_) => true,
        }
    }

    /// Pairs each waiting colour image with the depth nearest in stamp, once one is within
    /// the tolerance; a pair is then held for its pose. A colour image that can no longer
    /// get a depth (one past its tolerance has come; depth stamps only grow) is skipped and
    /// counted, so it does not hold back the frames after it.
    fn pair(&mut self, counts: &mut Counts) {
        let tol = self.pair_tolerance_ns;
        while let Some((ns, _)) = self.colour.front() {
            let ns = *ns;
            let best = self
                .depth
                .iter()
                .enumerate()
                .map(|(i, d)| (i, d.0.abs_diff(ns)))
                .filter(|&(_, dt)| dt <= tol)
                .min_by_key(|&(_, dt)| dt);
            let Some((i, _)) = best else {
                if self
                    .last_depth_ns
                    .is_some_and(|l| l > ns.saturating_add(tol))
                {
                    self.colour.pop_front();
                    counts.frames_skipped += 1;
                    counts.note_skip("no depth image within the pairing tolerance");
                    continue;
                }
                break;
            };
            let Some((ns, c)) = self.colour.pop_front() else {
                break;
            };
            let Some((_, d)) = self.depth.remove(i) else {
                break;
            };
            self.held.push_back((ns, c, d));
            if self.held.len() > MAX_HELD_FRAMES {
                self.held.pop_front();
                counts.frames_dropped += 1;
            }
        }
    }
}
