//! # vinepilot-vision
//!
//! What a trunk detector gives the rest of vinepilot (DESIGN.md, "Data flow for one camera
//! frame", steps 1–3): an RGB-D frame in, trunk points in the camera optical frame out. The
//! trait sits below both the simulator (`vinepilot-sim`, whose `render` detector runs any
//! [`TrunkDetector`] on the images it renders) and perception (`vinepilot-perception`, whose
//! segmenters implement it), so the simulator never links a neural-network runtime.
#![deny(unsafe_code)]

use serde::Serialize;
use vinepilot_core::camera::Intrinsics;
use vinepilot_core::config::DepthConfig;
use vinepilot_core::depth::DepthImage;

/// An RGB image, 8 bits a channel, row-major.
pub struct Rgb<'a> {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// `width·height·3` bytes, R G B.
    pub data: &'a [u8],
}

/// One trunk found in a frame.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrunkPoint {
    /// Reference pixel, column.
    pub u: u32,
    /// Reference pixel, row.
    pub v: u32,
    /// Depth at the trunk, metres.
    pub depth_m: f32,
    /// The trunk's axis at the reference pixel, in the camera optical frame (x right, y down,
    /// z forward), metres: the surface point at `depth_m`, pushed back along the ray by half
    /// the trunk's width measured on the reference row (`radius_m`).
    pub xyz_m: [f32; 3],
    /// Half the trunk's width on the reference row, metres (at most [`MAX_RADIUS_M`]).
    pub radius_m: f32,
    /// Quality 0–1: the mean trunk score inside the instance.
    pub quality: f32,
    /// Valid depth pixels the depth rests on.
    pub depth_support_px: u32,
    /// The instance's pixels.
    pub area_px: u32,
    /// Bounding box `[x0, y0, x1, y1]`, pixels.
    pub bbox: [u32; 4],
}

/// The largest trunk radius the surface-to-axis correction assumes, metres.
pub const MAX_RADIUS_M: f32 = 0.15;

/// Instances smaller than this are speckle, pixels.
pub const MIN_INSTANCE_PX: u32 = 20;

/// What a detector found in one frame.
pub struct Detections {
    /// The trunks, in the camera optical frame.
    pub trunks: Vec<TrunkPoint>,
    /// Each pixel's trunk score (0 = background … 255 = trunk), `width·height` long, for
    /// overlays.
    pub scores: Vec<u8>,
    /// Trunk instances (parts after the depth split) found in the scores that gave no trunk
    /// point, by cause: counted so that a frame of trunks without depth is never read as a
    /// frame without trunks.
    pub unmeasured: Unmeasured,
}

/// Trunk instances a detector found and could not measure, by cause (a frame's, or summed).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Unmeasured {
    /// Too few valid depths (`depth.min_support_px`, within the depth range) in the
    /// instance's mask and in the window round its reference pixel that the robust depth
    /// falls back to (`vinepilot_core::depth::reliable_depth`; the paper's method searches the
    /// whole image, so it seldom counts one): holes, sky, beyond or inside the depth camera's
    /// range. An instance split by depth counts per part.
    pub no_depth: u64,
    /// Instances past the instance extractor's capacity of one frame
    /// (`vinepilot_core::config::MAX_INSTANCES`), never measured.
    pub over_capacity: u64,
}

impl Unmeasured {
    /// Adds `other`'s counts.
    pub fn add(&mut self, other: Unmeasured) {
        self.no_depth += other.no_depth;
        self.over_capacity += other.over_capacity;
    }

    /// All of them.
    pub fn total(&self) -> u64 {
        self.no_depth + self.over_capacity
    }
}

/// Finds the trunks of one RGB-D frame.
pub trait TrunkDetector {
    /// A short name for reports.
    fn name(&self) -> &'static str;
    /// The trunks of the frame: `rgb` and `depth` of the same size, seen by `camera`, depth
    /// estimated with `cfg`. An error is one line naming what was wrong.
    fn detect(
        &mut self,
        rgb: &Rgb<'_>,
        depth: &DepthImage<'_>,
        camera: &Intrinsics,
        cfg: &DepthConfig,
    ) -> Result<Detections, String>;
}
