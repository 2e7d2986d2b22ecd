//! Trunk observations: from a trunk pixel and a depth image to a point in the odometry frame.
//!
//! This is DESIGN.md steps 3–4: reliable depth at the trunk's reference pixel
//! ([`crate::depth`], paper Algorithm 2 or the robust median), deprojection with `K`
//! ([`crate::camera`], `X = (u − cx)·Z / fx`, `Y = (v − cy)·Z / fy`), then
//! `camera_optical → base_link` (the camera's mount) and `base_link → odom` (the robot's pose at
//! the frame's timestamp). The result, an [`Observation`], is what the trunk table
//! ([`crate::cluster`], Algorithm 1) consumes: the paper's "grapevine pose" `gp`.

use crate::camera::{CameraError, Intrinsics};
use crate::config::DepthConfig;
use crate::depth::{DepthError, DepthImage, Mask, PixelRect, reliable_depth};
use crate::geometry::{Frame, GeometryError, Point2, Point3, Pose2, Transform};
use crate::time::Instant;

/// One trunk detection in the odometry frame.
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Observation {
    /// Trunk position on the ground plane of `odom`, metres.
    pub position: Point2,
    /// When the frame was taken.
    pub time: Instant,
    /// Detector confidence, 0–1 (mask score; 1 for an oracle).
    pub quality: f32,
    /// Valid depth pixels the depth estimate rested on, pixels (0 if not from depth).
    pub support_px: u32,
}

impl Observation {
    /// An observation at (`x`, `y`) metres in `odom` at `time` with `quality` 0–1.
    pub const fn new(x: f32, y: f32, time: Instant, quality: f32) -> Self {
        Self {
            position: Point2::new(x, y),
            time,
            quality,
            support_px: 0,
        }
    }

    /// True if position and quality are finite.
    pub fn is_finite(&self) -> bool {
        self.position.is_finite() && self.quality.is_finite()
    }
}

/// A trunk found by perception in one image: its reference pixel (column `u`, row `v`; the
/// lower part of the trunk, where it meets the ground), its score, and optionally its instance
/// mask with bounding box.
#[derive(Clone, Copy, Debug)]
pub struct TrunkPixel<'a> {
    /// Column, pixels.
    pub u: u32,
    /// Row, pixels.
    pub v: u32,
    /// Detector score, 0–1.
    pub score: f32,
    /// The instance mask and its bounding box (used by the robust depth).
    pub instance: Option<(Mask<'a>, PixelRect)>,
}

/// Why a trunk pixel gave no observation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ObserveError {
    /// No reliable depth (or bad depth input).
    Depth(DepthError),
    /// Deprojection failed.
    Camera(CameraError),
    /// A transform or the pose was bad (non-finite, or frames that do not chain).
    Geometry(GeometryError),
    /// The depth image is not the size the intrinsics describe.
    SizeMismatch,
}

impl core::fmt::Display for ObserveError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Depth(e) => write!(f, "depth: {e}"),
            Self::Camera(e) => write!(f, "camera: {e}"),
            Self::Geometry(e) => write!(f, "geometry: {e}"),
            Self::SizeMismatch => {
                f.write_str("depth image size differs from the camera intrinsics")
            }
        }
    }
}

impl core::error::Error for ObserveError {}

impl From<DepthError> for ObserveError {
    fn from(e: DepthError) -> Self {
        Self::Depth(e)
    }
}
impl From<CameraError> for ObserveError {
    fn from(e: CameraError) -> Self {
        Self::Camera(e)
    }
}
impl From<GeometryError> for ObserveError {
    fn from(e: GeometryError) -> Self {
        Self::Geometry(e)
    }
}

/// The camera's pose in `odom` for one frame: `camera_optical → base_link → odom`, composed
/// once and used for every trunk of the frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraPose {
    chain: Transform,
}

impl CameraPose {
    /// The camera pose of a camera mounted by `cam_to_base` (`CameraOptical → BaseLink`) on a
    /// robot at `pose` (in `odom`).
    pub fn new(cam_to_base: &Transform, pose: Pose2) -> Result<Self, GeometryError> {
        if cam_to_base.from_frame() != Frame::CameraOptical
            || cam_to_base.to_frame() != Frame::BaseLink
        {
            return Err(GeometryError::FrameMismatch);
        }
        Ok(Self {
            chain: pose.base_to_odom()?.then_after(*cam_to_base)?,
        })
    }

    /// Maps a point of the camera optical frame into `odom`.
    pub fn to_odom(&self, p: Point3) -> Result<Point3, GeometryError> {
        if !p.is_finite() {
            return Err(GeometryError::NonFinite);
        }
        Ok(self.chain.apply(p))
    }
}

/// Maps a point in the camera optical frame to `odom`, for a camera mounted by `cam_to_base`
/// (`CameraOptical → BaseLink`) on a robot at `pose` (in `odom`).
pub fn camera_to_odom(
    p: Point3,
    cam_to_base: &Transform,
    pose: Pose2,
) -> Result<Point3, GeometryError> {
    CameraPose::new(cam_to_base, pose)?.to_odom(p)
}

/// Turns one trunk pixel of a frame taken at `time` into an [`Observation`] in `odom`.
pub fn observe(
    depth: &DepthImage<'_>,
    camera: &Intrinsics,
    cam_to_base: &Transform,
    pose: Pose2,
    time: Instant,
    trunk: &TrunkPixel<'_>,
    cfg: &DepthConfig,
) -> Result<Observation, ObserveError> {
    observe_at(
        depth,
        camera,
        &CameraPose::new(cam_to_base, pose)?,
        time,
        trunk,
        cfg,
    )
}

/// [`observe`] with the frame's camera pose composed once ([`CameraPose::new`]): the call to
/// use for the several trunks of one frame.
pub fn observe_at(
    depth: &DepthImage<'_>,
    camera: &Intrinsics,
    camera_pose: &CameraPose,
    time: Instant,
    trunk: &TrunkPixel<'_>,
    cfg: &DepthConfig,
) -> Result<Observation, ObserveError> {
    if depth.width() != camera.width() || depth.height() != camera.height() {
        return Err(ObserveError::SizeMismatch);
    }
    let instance = trunk.instance.as_ref().map(|(m, r)| (m, *r));
    let sample = reliable_depth(depth, trunk.u, trunk.v, instance, cfg)?;
    let p_cam = camera.deproject(trunk.u as f32, trunk.v as f32, sample.z_m)?;
    let p_odom = camera_pose.to_odom(p_cam)?;
    let quality = if trunk.score.is_finite() {
        trunk.score.clamp(0.0, 1.0)
    } else {
        0.0
    };
    Ok(Observation {
        position: p_odom.xy(),
        time,
        quality,
        support_px: sample.support_px,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;

    #[test]
    fn a_pixel_on_the_optical_axis_lands_ahead_of_the_robot() {
        // 4x3 image, principal point at pixel (2, 1), everything at 2 m. Camera 0.3 m ahead of
        // the body centre, 0.5 m up, horizontal; robot at (1, 1) facing +y.
        let cam = Intrinsics::new(100.0, 100.0, 2.0, 1.0, 4, 3).unwrap();
        let d = [2.0f32; 12];
        let depth = DepthImage::metres(&d, 4, 3).unwrap();
        let mount = Transform::camera_mount([0.3, 0.0, 0.5], 0.0).unwrap();
        let pose = Pose2::new(1.0, 1.0, core::f32::consts::FRAC_PI_2);
        let t = TrunkPixel {
            u: 2,
            v: 1,
            score: 0.8,
            instance: None,
        };
        let o = observe(
            &depth,
            &cam,
            &mount,
            pose,
            Instant::from_millis(5),
            &t,
            &Config::paper().depth,
        )
        .unwrap();
        assert!((o.position.x - 1.0).abs() < 1e-5, "{o:?}");
        assert!((o.position.y - 3.3).abs() < 1e-5, "{o:?}");
        assert_eq!(o.time, Instant::from_millis(5));
        assert_eq!(o.quality, 0.8);
        assert_eq!(o.support_px, 12);
    }

    #[test]
    fn a_pixel_right_of_centre_is_right_of_the_robot() {
        let cam = Intrinsics::new(100.0, 100.0, 2.0, 1.0, 5, 3).unwrap();
        let d = [1.0f32; 15];
        let depth = DepthImage::metres(&d, 5, 3).unwrap();
        let mount = Transform::camera_mount([0.0, 0.0, 0.0], 0.0).unwrap();
        let t = TrunkPixel {
            u: 4,
            v: 1,
            score: f32::NAN,
            instance: None,
        };
        let o = observe(
            &depth,
            &cam,
            &mount,
            Pose2::default(),
            Instant::ZERO,
            &t,
            &Config::paper().depth,
        )
        .unwrap();
        // u - cx = 2 px at 1 m and fx = 100 px: 2 cm to the right = y = -0.02 in base_link.
        assert!(
            (o.position.x - 1.0).abs() < 1e-6 && (o.position.y + 0.02).abs() < 1e-6,
            "{o:?}"
        );
        assert_eq!(o.quality, 0.0, "a NaN score becomes quality 0");
    }

    #[test]
    fn errors_propagate_as_values() {
        let cam = Intrinsics::new(100.0, 100.0, 2.0, 1.0, 4, 3).unwrap();
        let d = [f32::NAN; 12];
        let depth = DepthImage::metres(&d, 4, 3).unwrap();
        let mount = Transform::camera_mount([0.0; 3], 0.0).unwrap();
        let t = TrunkPixel {
            u: 1,
            v: 1,
            score: 1.0,
            instance: None,
        };
        let cfg = Config::robust().depth;
        assert_eq!(
            observe(
                &depth,
                &cam,
                &mount,
                Pose2::default(),
                Instant::ZERO,
                &t,
                &cfg
            ),
            Err(ObserveError::Depth(DepthError::NoValidDepth))
        );
        let small = DepthImage::metres(&d[..6], 3, 2).unwrap();
        assert_eq!(
            observe(
                &small,
                &cam,
                &mount,
                Pose2::default(),
                Instant::ZERO,
                &t,
                &cfg
            ),
            Err(ObserveError::SizeMismatch)
        );
        let ok = [1.0f32; 12];
        let depth = DepthImage::metres(&ok, 4, 3).unwrap();
        assert_eq!(
            observe(
                &depth,
                &cam,
                &mount,
                Pose2::new(f32::NAN, 0.0, 0.0),
                Instant::ZERO,
                &t,
                &cfg
            ),
            Err(ObserveError::Geometry(GeometryError::NonFinite))
        );
        let wrong = Pose2::default().base_to_odom().unwrap();
        assert_eq!(
            observe(
                &depth,
                &cam,
                &wrong,
                Pose2::default(),
                Instant::ZERO,
                &t,
                &cfg
            ),
            Err(ObserveError::Geometry(GeometryError::FrameMismatch))
        );
    }
}
