//! Perception: trunks in real RGB-D frames (DESIGN.md, "Data flow for one camera frame",
//! steps 1–3).
//!
//! A [`Segmenter`] turns an RGB image into a per-pixel trunk score (0–255). The core then
//! splits the mask into instances with reference pixels ([`vinepilot_core::instance`]), takes
//! the robust depth of each instance inside its own mask ([`vinepilot_core::depth`]), and
//! deprojects the reference pixel with the camera's `K` ([`vinepilot_core::camera`]): a batch
//! of trunk points in the camera optical frame, each with a quality figure. [`Pipeline`] makes a
//! segmenter the frame-level [`TrunkDetector`] that the simulator's `render` detector runs.
//!
//! Detectors: [`onnx::OnnxSegmenter`] (the trained trunk segmenter, tract-onnx),
//! [`yolo::YoloSeg`] (Ultralytics YOLOv8-seg exports, e.g. trained on Roboflow) and
//! [`colour::ColourSegmenter`] (the lab's red balls, HSV thresholds).

pub mod classes;
pub mod colour;
pub mod eval;
pub mod io;
pub mod limits;
pub mod onnx;
pub mod resample;
pub mod softmax;
pub mod split;
pub mod yolo;

use vinepilot_core::camera::Intrinsics;
use vinepilot_core::config::DepthConfig;
use vinepilot_core::depth::{DepthImage, Mask, reliable_depth};
use vinepilot_core::instance::{self, Instance};

pub use vinepilot_vision::{
    Detections, MAX_RADIUS_M, MIN_INSTANCE_PX, Rgb, TrunkDetector, TrunkPoint, Unmeasured,
};

/// Something that finds trunk pixels in an RGB image.
pub trait Segmenter {
    /// A short name for reports.
    fn name(&self) -> &'static str;
    /// Writes each pixel's trunk score (0 = background … 255 = trunk) into `out`
    /// (`width·height` long).
    fn segment(&mut self, rgb: &Rgb<'_>, out: &mut [u8]) -> Result<(), String>;
    /// Writes each pixel's trunk score into `trunk` and its trellis-post score into `post`
    /// (both 0–255, `width·height` long). A segmenter without a post class (the default)
    /// scores no post.
    fn segment_classes(
        &mut self,
        rgb: &Rgb<'_>,
        trunk: &mut [u8],
        post: &mut [u8],
    ) -> Result<(), String> {
        post.fill(0);
        self.segment(rgb, trunk)
    }
    /// True if the segmenter has a post class (the default: no).
    fn has_post_class(&self) -> bool {
        false
    }
}

/// A [`Segmenter`] as a frame-level [`TrunkDetector`]: [`find_trunks`] on its scores.
pub struct Pipeline<S>(pub S);

impl<S: Segmenter> TrunkDetector for Pipeline<S> {
    fn name(&self) -> &'static str {
        self.0.name()
    }

    fn detect(
        &mut self,
        rgb: &Rgb<'_>,
        depth: &DepthImage<'_>,
        camera: &Intrinsics,
        cfg: &DepthConfig,
    ) -> Result<Detections, String> {
        find_trunks(&mut self.0, rgb, depth, camera, cfg)
    }
}

/// Finds the trunks of one frame: `detector` on `rgb`, instances (split by depth where two
/// trunks touch, [`split::by_depth`]), robust depth, deprojection. Returns the trunks, the
/// score map (for overlays) and the instances left out, counted by cause (no valid depth;
/// past the frame's capacity). Trellis posts (a
/// segmenter's post class) are never trunks: they give no trunk point here, and
/// [`find_objects`] lists them apart.
pub fn find_trunks(
    detector: &mut dyn Segmenter,
    rgb: &Rgb<'_>,
    depth: &DepthImage<'_>,
    camera: &Intrinsics,
    cfg: &DepthConfig,
) -> Result<Detections, String> {
    check_sizes(rgb, depth, camera)?;
    let mut scores = vec![0u8; (rgb.width * rgb.height) as usize];
    detector.segment(rgb, &mut scores)?;
    let (trunks, unmeasured) = points(&scores, depth, camera, cfg)?;
    Ok(Detections {
        trunks,
        scores,
        unmeasured,
    })
}

/// What [`find_objects`] found in one frame.
pub struct Objects {
    /// The trunks, as [`find_trunks`] gives them.
    pub trunks: Vec<TrunkPoint>,
    /// The trellis posts (instances of the post class), measured the same way; never
    /// observations for the navigator.
    pub posts: Vec<TrunkPoint>,
    /// Each pixel's trunk score, 0–255.
    pub trunk_scores: Vec<u8>,
    /// Each pixel's post score, 0–255 (all 0 for a segmenter without a post class).
    pub post_scores: Vec<u8>,
    /// The trunk instances left out, by cause (as [`find_trunks`] counts them).
    pub unmeasured: Unmeasured,
}

/// The trunks and the trellis posts of one frame (`vinepilot detect`): both classes of the
/// segmenter, each split into instances and measured as in [`find_trunks`].
pub fn find_objects(
    detector: &mut dyn Segmenter,
    rgb: &Rgb<'_>,
    depth: &DepthImage<'_>,
    camera: &Intrinsics,
    cfg: &DepthConfig,
) -> Result<Objects, String> {
    check_sizes(rgb, depth, camera)?;
    let n = (rgb.width * rgb.height) as usize;
    let (mut trunk_scores, mut post_scores) = (vec![0u8; n], vec![0u8; n]);
    detector.segment_classes(rgb, &mut trunk_scores, &mut post_scores)?;
    // A pixel is a post only where it is not a trunk (as seg-eval and the overlay count it).
    for (p, t) in post_scores.iter_mut().zip(&trunk_scores) {
        if *t >= 128 {
            *p = 0;
        }
    }
    let (trunks, unmeasured) = points(&trunk_scores, depth, camera, cfg)?;
    Ok(Objects {
        trunks,
        posts: points(&post_scores, depth, camera, cfg)?.0,
        trunk_scores,
        post_scores,
        unmeasured,
    })
}

fn check_sizes(rgb: &Rgb<'_>, depth: &DepthImage<'_>, camera: &Intrinsics) -> Result<(), String> {
    let (w, h) = (rgb.width, rgb.height);
    if depth.width() != w || depth.height() != h || camera.width() != w || camera.height() != h {
        return Err(format!(
            "sizes differ: RGB is {w}x{h}, depth is {}x{}, camera is {}x{}; expected all the same",
            depth.width(),
            depth.height(),
            camera.width(),
            camera.height()
        ));
    }
    Ok(())
}

/// The instances of a score map (score ≥ 128), split by depth, as measured points, and the
/// instances that gave none, by cause.
fn points(
    scores: &[u8],
    depth: &DepthImage<'_>,
    camera: &Intrinsics,
    cfg: &DepthConfig,
) -> Result<(Vec<TrunkPoint>, Unmeasured), String> {
    let (w, h) = (depth.width(), depth.height());
    let n = scores.len();
    let (mut scratch, mut labels) = (vec![0u16; n], vec![0u8; n]);
    let inst = instance::extract(
        scores,
        w,
        h,
        128,
        MIN_INSTANCE_PX,
        &mut scratch,
        &mut labels,
    )
    .map_err(|e| e.to_string())?;
    let mut out = Vec::new();
    let mut unmeasured = Unmeasured {
        no_depth: 0,
        over_capacity: u64::from(inst.dropped),
    };
    let mut measure = |p: Option<TrunkPoint>| match p {
        Some(t) => out.push(t),
        None => unmeasured.no_depth += 1,
    };
    for i in &inst.items {
        // Two trunks touching in the image, at different depths, are two trunks.
        if let Some(parts) = split::by_depth(i, &labels, depth) {
            for p in &parts {
                measure(trunk_point(
                    &p.instance,
                    scores,
                    &p.labels,
                    depth,
                    camera,
                    cfg,
                    w,
                    h,
                ));
            }
        } else {
            measure(trunk_point(i, scores, &labels, depth, camera, cfg, w, h));
        }
    }
    Ok((out, unmeasured))
}

#[allow(clippy::too_many_arguments)]
fn trunk_point(
    i: &Instance,
    scores: &[u8],
    labels: &[u8],
    depth: &DepthImage<'_>,
    camera: &Intrinsics,
    cfg: &DepthConfig,
    w: u32,
    h: u32,
) -> Option<TrunkPoint> {
    let mask = Mask::labelled(labels, w, h, i.label).ok()?;
    let (u, v) = i.reference;
    let s = reliable_depth(depth, u, v, Some((&mask, i.bbox)), cfg).ok()?;
    // The depth camera sees the trunk's near surface; its axis is half its width further
    // along the ray (the width measured on the reference row, at most MAX_RADIUS_M).
    let row_px = (i.bbox.x0..=i.bbox.x1)
        .filter(|&x| labels.get((v * w + x) as usize) == Some(&i.label))
        .count() as f32;
    let radius = (0.5 * row_px * s.z_m / camera.fx()).min(MAX_RADIUS_M);
    let p = camera.deproject(u as f32, v as f32, s.z_m + radius).ok()?;
    // Only the instance's box holds its pixels.
    let b = i.bbox;
    let score_sum: u64 = (b.y0..=b.y1)
        .flat_map(|y| (b.x0..=b.x1).map(move |x| (y * w + x) as usize))
        .filter(|&k| labels.get(k) == Some(&i.label))
        .map(|k| u64::from(scores.get(k).copied().unwrap_or(0)))
        .sum();
    Some(TrunkPoint {
        u,
        v,
        depth_m: s.z_m,
        xyz_m: [p.x, p.y, p.z],
        radius_m: radius,
        quality: (score_sum as f64 / (u64::from(i.area_px.max(1)) * 255) as f64) as f32,
        depth_support_px: s.support_px,
        area_px: i.area_px,
        bbox: [i.bbox.x0, i.bbox.y0, i.bbox.x1, i.bbox.y1],
    })
}
