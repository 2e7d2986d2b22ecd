//! The `oracle` camera and trunk detector.
//!
//! It knows where every object truly is and what the camera can see: each object's base point
//! (0.2 m above the ground, where the paper takes the trunk's reference pixel) is projected
//! through the camera's intrinsics from the robot's *true* pose; objects outside the image, behind
//! the camera or beyond `range_m` are not seen, fog hides a trunk at range z with probability
//! 1 − exp(−z / visibility), and a visible trunk is missed with `miss_prob`. Posts are seen as
//! trunks with `post_detect_prob`, scored low; background clutter adds false detections.
//!
//! A detection is not handed over as a point: the detector synthesises the depth patch the
//! camera would give around the trunk pixel (6 × 6 px: the trunk's columns at its depth with a
//! per-detection bias and per-pixel noise growing with z², background 2 m behind, holes at
//! `hole_fraction`) with the trunk's instance mask, and runs the core's own reliable depth,
//! deprojection and transforms on it ([`vinepilot_core::observation::observe`]) with the robot's
//! *estimated* (odometry) pose, so odometry drift shows in the trunk positions as it would on
//! the robot. The `render` detector ([`super::rendered`]) plugs in at the same [`Detector`] seam.

use crate::rng::Rng;
use crate::robot::RobotModel;
use crate::scenario::{Camera, ObjectKind};
use crate::world::Truth;
use vinepilot_core::camera::Intrinsics;
use vinepilot_core::config::DepthConfig;
use vinepilot_core::depth::{DepthImage, Mask, PixelRect};
use vinepilot_core::geometry::{Point3, Transform};
use vinepilot_core::observation::{CameraPose, TrunkPixel, observe_at};
use vinepilot_core::{Instant, Observation, Pose2};

/// Side of the synthesised depth patch, pixels.
const PATCH: u32 = 6;
/// Height of the trunk's reference point above the ground, metres.
const BASE_Z: f64 = 0.2;
/// Trunk diameter used for the mask width, metres.
const TRUNK_D: f64 = 0.08;

/// A frame's detections and whether it had depth.
pub struct Frame {
    /// Trunk observations in `odom`.
    pub observations: Vec<Observation>,
    /// The frame had valid depth.
    pub depth_ok: bool,
    /// Indices (into the truth) of the objects detected, for the map.
    pub seen: Vec<usize>,
    /// The `render` detector's image of the frame (`None` for the oracle), for a recording.
    pub image: Option<crate::render::Image>,
    /// The `render` detector's trunk points in the image (empty for the oracle), for a
    /// recording's overlay.
    pub trunks: Vec<vinepilot_vision::TrunkPoint>,
}

impl Frame {
    /// A frame with no detections; `depth_ok` says whether it had depth.
    pub fn empty(depth_ok: bool) -> Self {
        Self {
            observations: Vec::new(),
            depth_ok,
            seen: Vec::new(),
            image: None,
            trunks: Vec::new(),
        }
    }
}

/// A source of trunk observations for the simulator: the [`Oracle`] or the rendered-image
/// detector ([`super::rendered::Rendered`]).
pub trait Detector {
    /// The detections of one frame taken at `t` by a robot truly at `truth_pose` that believes
    /// it is at `odom_pose`.
    fn frame(
        &mut self,
        t: Instant,
        truth_pose: crate::pose::SimPose,
        odom_pose: Pose2,
        rng: &mut Rng,
    ) -> Frame;
}

/// The oracle detector.
pub struct Oracle<'a> {
    /// The world.
    pub truth: &'a Truth,
    /// The camera and detector parameters.
    pub camera: &'a Camera,
    /// The robot (camera intrinsics and mount).
    pub model: &'a RobotModel,
    /// The core's depth configuration.
    pub depth: &'a DepthConfig,
    mount: Transform,
}

impl<'a> Oracle<'a> {
    /// An oracle for `truth` seen with `camera` on `model`.
    pub fn new(
        truth: &'a Truth,
        camera: &'a Camera,
        model: &'a RobotModel,
        depth: &'a DepthConfig,
    ) -> Self {
        Self {
            truth,
            camera,
            model,
            depth,
            mount: model.mount(),
        }
    }

    /// The depth patch around (`u`, `v`) for a trunk at depth `z` (or clutter with no trunk
    /// columns when `trunk_px` is 0), and the observation the core makes of it.
    #[allow(clippy::too_many_arguments)]
    fn detect(
        &self,
        t: Instant,
        u: f64,
        v: f64,
        z: f64,
        trunk_px: u32,
        score: f32,
        cam_pose: &CameraPose,
        rng: &mut Rng,
    ) -> Option<Observation> {
        let cam = &self.model.camera;
        let (u0, v0) = (
            (u.round() as i64) - PATCH as i64 / 2,
            (v.round() as i64) - PATCH as i64 / 2,
        );
        let intr = Intrinsics::new(
            cam.fx(),
            cam.fy(),
            cam.cx() - u0 as f32,
            cam.cy() - v0 as f32,
            PATCH,
            PATCH,
        )
        .ok()?;
        let c = self.camera;
        let bias = rng.gauss() * c.depth_bias_m * z * z;
        let mut depth = [0f32; (PATCH * PATCH) as usize];
        let mut mask = [0u8; (PATCH * PATCH) as usize];
        let half = trunk_px as i64 / 2;
        for py in 0..PATCH as i64 {
            for px in 0..PATCH as i64 {
                let i = (py * PATCH as i64 + px) as usize;
                let on_trunk = trunk_px == 0 || (px - PATCH as i64 / 2).abs() <= half;
                mask[i] = if on_trunk { 255 } else { 0 };
                let zt = if on_trunk { z + bias } else { z + 2.0 };
                // One draw a pixel: 16 bits decide a hole, 48 bits make the noise (three
                // uniforms, centred and scaled to unit variance).
                let b = rng.bits();
                let hole = ((b & 0xFFFF) as f64) < c.hole_fraction * 65536.0;
                let n = (((b >> 16) & 0xFFFF) + ((b >> 32) & 0xFFFF) + (b >> 48)) as f64 / 65536.0
                    - 1.5;
                depth[i] = if hole {
                    f32::NAN
                } else {
                    (zt + 2.0 * n * c.depth_noise_m * zt * zt) as f32
                };
            }
        }
        let img = DepthImage::metres(&depth, PATCH, PATCH).ok()?;
        let m = Mask::new(&mask, PATCH, PATCH).ok()?;
        let roi = PixelRect {
            x0: 0,
            y0: 0,
            x1: PATCH - 1,
            y1: PATCH - 1,
        };
        let px = TrunkPixel {
            u: PATCH / 2,
            v: PATCH / 2,
            score,
            instance: Some((m, roi)),
        };
        observe_at(&img, &intr, cam_pose, t, &px, self.depth).ok()
    }
}

impl Detector for Oracle<'_> {
    fn frame(
        &mut self,
        t: Instant,
        truth_pose: crate::pose::SimPose,
        odom: Pose2,
        rng: &mut Rng,
    ) -> Frame {
        let mut f = Frame::empty(true);
        // The camera's pose in `odom` (as the robot believes it), once for the whole frame.
        let Ok(cam_pose) = CameraPose::new(&self.mount, odom) else {
            return f;
        };
        let c = self.camera;
        let cam = &self.model.camera;
        let (x, y, yaw) = (truth_pose.x_m, truth_pose.y_m, truth_pose.yaw_rad);
        let (cy, sy) = (yaw.cos(), yaw.sin());
        let to_cam = self.mount.inverse();
        for (i, th) in self.truth.things.iter().enumerate() {
            // World → base_link (true pose) → camera optical frame.
            let (dx, dy) = (th.x - x, th.y - y);
            let b = Point3::new(
                (cy * dx + sy * dy) as f32,
                (-sy * dx + cy * dy) as f32,
                BASE_Z as f32,
            );
            let p = to_cam.apply(b);
            let z = p.z as f64;
            if !(0.3..=c.range_m).contains(&z) {
                continue;
            }
            let Ok((u, v)) = cam.project(p) else { continue };
            if !cam.contains(u, v) {
                continue;
            }
            if c.fog_visibility_m > 0.0 && rng.unit() >= (-z / c.fog_visibility_m).exp() {
                continue;
            }
            let (p_detect, score) = match th.kind {
                ObjectKind::Post => (c.post_detect_prob, 0.35),
                _ => (1.0 - c.miss_prob, 0.9),
            };
            if rng.unit() >= p_detect {
                continue;
            }
            let trunk_px = ((cam.fx() as f64 * TRUNK_D / z).round() as u32).clamp(2, PATCH - 2);
            if let Some(o) = self.detect(t, u as f64, v as f64, z, trunk_px, score, &cam_pose, rng)
            {
                f.observations.push(o);
                f.seen.push(i);
            }
        }
        // Background clutter: Poisson-many false detections at random pixels and depths.
        let mut k = 0;
        let limit = (-c.false_positives_per_frame).exp();
        let mut prod = rng.unit();
        while prod > limit && k < 20 {
            let (u, v) = (
                rng.unit() * cam.width() as f64,
                rng.unit() * cam.height() as f64,
            );
            let z = 1.0 + rng.unit() * (c.range_m - 1.0).max(0.1);
            if let Some(o) = self.detect(t, u, v, z, 0, 0.3, &cam_pose, rng) {
                f.observations.push(o);
            }
            prod *= rng.unit();
            k += 1;
        }
        f
    }
}
