//! The `render` detector: the whole chain from pixels to observations.
//!
//! Each frame, [`super::render`] draws the RGB and depth images the robot's camera would take
//! from its *true* pose (scaled to `render_width_px`), and the real perception pipeline runs on
//! them: the trunk detector the caller gives ([`crate::trial::MakeDetector`]; the `vinepilot` binary
//! gives perception's shipped ONNX segmenter, then the core's instance extraction, robust depth
//! inside each instance's mask and deprojection). Trunks farther than
//! `trunk_range_m` are dropped: at 192 px the trunks further along the row merge into blobs
//! whose depth lands between the rows, and these would fill the trunk table. The camera-frame
//! points are then mapped to `odom` with the robot's *estimated* pose, as the robot would do. Nothing
//! of the truth reaches the navigator; the truth is only used afterwards, to say which object
//! each detection was (for the map and the false-positive count on posts).

use crate::detector::{Detector, Frame};
use crate::render::{DepthModel, Look, Renderer, Style, scaled};
use crate::rng::Rng;
use crate::robot::RobotModel;
use crate::scenario::{Camera, ObjectKind};
use crate::world::Truth;
use vinepilot_core::camera::Intrinsics;
use vinepilot_core::config::DepthConfig;
use vinepilot_core::depth::DepthImage;
use vinepilot_core::geometry::{Point3, Transform};
use vinepilot_core::instance;
use vinepilot_core::observation::CameraPose;
use vinepilot_core::{Instant, Observation, Pose2};
use vinepilot_vision::{MIN_INSTANCE_PX, Rgb, TrunkDetector, TrunkPoint, Unmeasured};

/// Makes the frame detector that the `render` detector runs on its images, one per trial (each
/// frame brings its camera's intrinsics to [`vinepilot_vision::TrunkDetector::detect`]).
pub type MakeDetector<'a> =
    &'a (dyn Fn() -> Result<Box<dyn vinepilot_vision::TrunkDetector>, String> + Sync);

/// A detection is attributed to the nearest object within this distance, metres.
const ATTRIBUTION_M: f64 = 0.3;

/// Counts of what the segmenter found, over a trial.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RenderStats {
    /// Frames rendered and segmented.
    pub frames: u64,
    /// Detections on a vine (or ball).
    pub on_vines: u64,
    /// Detections on a trellis post (false positives).
    pub on_posts: u64,
    /// Detections on nothing within [`ATTRIBUTION_M`] (false positives).
    pub on_nothing: u64,
    /// Detections dropped as farther than `trunk_range_m`.
    pub beyond_range: u64,
    /// Detections whose point would not carry into `odom` (non-finite): dropped.
    pub unmappable: u64,
    /// Trunk instances the detector found and could not measure (no reliable depth; past
    /// the frame's capacity): no detection.
    pub unmeasured: Unmeasured,
    /// Ground-truth trunk instances in view (connected parts of the true trunk mask of at
    /// least [`MIN_INSTANCE_PX`] pixels), summed over frames.
    pub truth_instances: u64,
    /// Of those, the ones with a detection's reference pixel inside their box (±2 px).
    pub truth_found: u64,
    /// Frames the detector failed on (or whose depth or pose was unusable): fed as frames
    /// with no observation, counted, and reported in the trial's reasons.
    pub failed: u64,
}

/// A frame's trunk points turned into observations (see [`to_observations`]).
#[derive(Debug, Default)]
pub struct Kept {
    /// The observations in `odom`, in the order of the points.
    pub observations: Vec<Observation>,
    /// For each observation, the index of its trunk point.
    pub points: Vec<usize>,
    /// Points dropped as farther than the trunk range.
    pub beyond_range: u64,
    /// Points whose transform into `odom` failed (a non-finite point).
    pub unmappable: u64,
}

/// The end of paper step 1, as the `render` detector and `vinepilot bag` both do it: the
/// trunk points that a detector found in a frame taken at `t` (camera optical frame) become
/// observations in `odom` through the camera's pose `cam_pose`. Points farther than
/// `trunk_range_m` metres are dropped and counted (at 192 px the trunks further along the row
/// merge into blobs whose depth lands between the rows).
pub fn to_observations(
    trunks: &[TrunkPoint],
    cam_pose: &CameraPose,
    t: Instant,
    trunk_range_m: f64,
) -> Kept {
    let mut kept = Kept::default();
    for (k, tp) in trunks.iter().enumerate() {
        if f64::from(tp.depth_m) > trunk_range_m {
            kept.beyond_range += 1;
            continue;
        }
        let p = Point3::new(tp.xyz_m[0], tp.xyz_m[1], tp.xyz_m[2]);
        let Ok(q) = cam_pose.to_odom(p) else {
            kept.unmappable += 1;
            continue;
        };
        kept.observations.push(Observation {
            position: q.xy(),
            time: t,
            quality: tp.quality,
            support_px: tp.depth_support_px,
        });
        kept.points.push(k);
    }
    kept
}

/// The intrinsics of the images the `render` detector draws with `camera` on `model`: the
/// robot camera's, scaled to `render_width_px`.
pub fn rendered_camera(model: &RobotModel, camera: &Camera) -> Intrinsics {
    scaled(&model.camera, camera.render_width_px)
}

/// The renderer and look of the `render` detector's world (`camera`'s style and fog, textures
/// from `seed`): one place, so that `sim-robot` draws the images `sim` does.
pub fn rendered_world(truth: &Truth, camera: &Camera, seed: u64) -> (Renderer, Look) {
    let renderer = Renderer::styled(&truth.things, seed, &Style::of(camera.render_style));
    let look = Look {
        fog_visibility_m: camera.fog_visibility_m,
        texture_seed: seed,
        ..Look::default()
    };
    (renderer, look)
}

/// The rendered-image detector.
pub struct Rendered<'a> {
    truth: &'a Truth,
    camera: &'a Camera,
    depth_cfg: &'a DepthConfig,
    mount: Transform,
    cam: Intrinsics,
    renderer: Renderer,
    detector: Box<dyn TrunkDetector>,
    look: Look,
    /// What the segmenter found so far.
    pub stats: RenderStats,
    /// The first failure, for the trial's reasons.
    pub first_failure: Option<String>,
}

impl<'a> Rendered<'a> {
    /// A rendering detector for `truth` seen with `camera` on `model`, running the trunk
    /// detector that `make` builds for the rendered images' intrinsics.
    pub fn new(
        truth: &'a Truth,
        camera: &'a Camera,
        model: &'a RobotModel,
        depth_cfg: &'a DepthConfig,
        seed: u64,
        make: MakeDetector<'_>,
    ) -> Result<Self, String> {
        let cam = rendered_camera(model, camera);
        let detector = make()?;
        let (renderer, look) = rendered_world(truth, camera, seed);
        Ok(Self {
            truth,
            camera,
            depth_cfg,
            mount: model.mount(),
            cam,
            renderer,
            detector,
            look,
            stats: RenderStats::default(),
            first_failure: None,
        })
    }

    /// A frame that could not be used: counted, the first reason kept.
    fn fail(&mut self, why: String) {
        self.stats.failed += 1;
        self.first_failure.get_or_insert(why);
    }

    /// The index of the object nearest to world point (`x`, `y`), if within [`ATTRIBUTION_M`].
    fn attribute(&self, x: f64, y: f64) -> Option<usize> {
        let (mut best, mut best_d) = (None, ATTRIBUTION_M);
        for (i, t) in self.truth.things.iter().enumerate() {
            let d = (t.x - x).hypot(t.y - y);
            if d < best_d {
                (best, best_d) = (Some(i), d);
            }
        }
        best
    }
}

impl Detector for Rendered<'_> {
    fn frame(
        &mut self,
        t: Instant,
        truth_pose: crate::pose::SimPose,
        odom: Pose2,
        rng: &mut Rng,
    ) -> Frame {
        let mut f = Frame::empty(true);
        let sensor = DepthModel {
            range_m: self.camera.range_m,
            noise_m: self.camera.depth_noise_m,
            hole_fraction: self.camera.hole_fraction,
        };
        let img =
            self.renderer
                .render(&self.cam, &self.mount, truth_pose, &self.look, &sensor, rng);
        self.stats.frames += 1;
        let (depth, cam_pose, true_pose) = match (
            DepthImage::metres(&img.depth, img.width, img.height),
            CameraPose::new(&self.mount, odom),
            CameraPose::new(&self.mount, truth_pose.to_core()),
        ) {
            (Ok(d), Ok(c), Ok(t)) => (d, c, t),
            (d, c, _) => {
                let why = match (d, c) {
                    (Err(e), _) => format!("the rendered depth is unusable: {e:?}"),
                    (_, Err(e)) => format!("the camera pose is unusable: {e}"),
                    _ => "the true camera pose is unusable".to_string(),
                };
                self.fail(why);
                return f;
            }
        };
        let rgb = Rgb {
            width: img.width,
            height: img.height,
            data: &img.rgb,
        };
        let found = match self
            .detector
            .detect(&rgb, &depth, &self.cam, self.depth_cfg)
        {
            Ok(found) => found,
            Err(e) => {
                self.fail(format!("the detector failed: {e}"));
                return f;
            }
        };
        // Instance recall against the true mask.
        let n = img.mask.len();
        let (mut scratch, mut labels) = (vec![0u16; n], vec![0u8; n]);
        if let Ok(truth) = instance::extract(
            &img.mask,
            img.width,
            img.height,
            128,
            MIN_INSTANCE_PX,
            &mut scratch,
            &mut labels,
        ) {
            for g in &truth.items {
                self.stats.truth_instances += 1;
                let b = g.bbox;
                if found.trunks.iter().any(|t| {
                    t.u + 2 >= b.x0 && t.u <= b.x1 + 2 && t.v + 2 >= b.y0 && t.v <= b.y1 + 2
                }) {
                    self.stats.truth_found += 1;
                }
            }
        }
        let kept = to_observations(&found.trunks, &cam_pose, t, self.camera.trunk_range_m);
        self.stats.beyond_range += kept.beyond_range;
        self.stats.unmappable += kept.unmappable;
        self.stats.unmeasured.add(found.unmeasured);
        for &k in &kept.points {
            let tp = &found.trunks[k];
            let p = Point3::new(tp.xyz_m[0], tp.xyz_m[1], tp.xyz_m[2]);
            if let Ok(w) = true_pose.to_odom(p) {
                match self.attribute(w.x as f64, w.y as f64) {
                    Some(i) => {
                        f.seen.push(i);
                        if self.truth.things[i].kind == ObjectKind::Post {
                            self.stats.on_posts += 1;
                        } else {
                            self.stats.on_vines += 1;
                        }
                    }
                    None => self.stats.on_nothing += 1,
                }
            }
        }
        f.observations = kept.observations;
        f.trunks = found.trunks;
        f.image = Some(img);
        f
    }
}
