//! Pinhole camera intrinsics from a CameraInfo-style `K`, with projection and deprojection.
//!
//! `K` is the row-major 3×3 matrix of ROS `sensor_msgs/CameraInfo`:
//! `[fx 0 cx; 0 fy cy; 0 0 1]` (pixels). Deprojection is the last step of the paper's
//! Algorithm 2: `X = (u − cx)·Z / fx`, `Y = (v − cy)·Z / fy`, in the camera optical frame
//! (REP 103: z forward, x right, y down), metres. Pixel coordinates are (u = column,
//! v = row) with (0, 0) at the centre of the top-left pixel, as in OpenCV and ROS.
//!
//! A validated [`Intrinsics`] has finite, positive focal lengths and a non-empty image; after
//! [`Intrinsics::new`] or [`Intrinsics::from_k`] returned `Ok`, no method panics.

use crate::geometry::Point3;

/// Errors of camera models.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum CameraError {
    /// An intrinsic or a coordinate was NaN or infinite.
    NonFinite,
    /// `fx` or `fy` was zero or negative.
    NonPositiveFocal,
    /// Width or height was zero.
    ZeroSize,
    /// `K` was not of the form `[fx 0 cx; 0 fy cy; 0 0 1]` (skew or a bad last row).
    NotPinholeK,
    /// The point is at or behind the image plane (z ≤ 0) and has no projection.
    BehindCamera,
    /// The depth to deproject at was not finite and positive.
    BadDepth,
}

impl core::fmt::Display for CameraError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::NonFinite => "non-finite camera intrinsic or coordinate",
            Self::NonPositiveFocal => "focal length must be positive",
            Self::ZeroSize => "image width and height must be non-zero",
            Self::NotPinholeK => "K must be [fx 0 cx; 0 fy cy; 0 0 1] (no skew)",
            Self::BehindCamera => "point is behind the camera",
            Self::BadDepth => "depth must be finite and positive",
        })
    }
}

impl core::error::Error for CameraError {}

/// Pinhole intrinsics of an image of `width` × `height` pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Intrinsics {
    fx: f32,
    fy: f32,
    cx: f32,
    cy: f32,
    width: u32,
    height: u32,
}

impl Intrinsics {
    /// Intrinsics from focal lengths `fx`, `fy` and principal point `cx`, `cy` (pixels) for an
    /// image of `width` × `height` pixels.
    pub fn new(
        fx: f32,
        fy: f32,
        cx: f32,
        cy: f32,
        width: u32,
        height: u32,
    ) -> Result<Self, CameraError> {
        if !(fx.is_finite() && fy.is_finite() && cx.is_finite() && cy.is_finite()) {
            return Err(CameraError::NonFinite);
        }
        if fx <= 0.0 || fy <= 0.0 {
            return Err(CameraError::NonPositiveFocal);
        }
        if width == 0 || height == 0 {
            return Err(CameraError::ZeroSize);
        }
        Ok(Self {
            fx,
            fy,
            cx,
            cy,
            width,
            height,
        })
    }

    /// Intrinsics from a row-major CameraInfo `K` (`[fx 0 cx; 0 fy cy; 0 0 1]`, pixels).
    ///
    /// The zero entries and the last row must hold to within 1e-6; a camera with skew is
    /// rejected rather than silently mis-modelled.
    pub fn from_k(k: &[f64; 9], width: u32, height: u32) -> Result<Self, CameraError> {
        if !k.iter().all(|v| v.is_finite()) {
            return Err(CameraError::NonFinite);
        }
        let [fx, skew, cx, r10, fy, cy, r20, r21, r22] = *k;
        let tol = 1e-6;
        if skew.abs() > tol
            || r10.abs() > tol
            || r20.abs() > tol
            || r21.abs() > tol
            || (r22 - 1.0).abs() > tol
        {
            return Err(CameraError::NotPinholeK);
        }
        Self::new(fx as f32, fy as f32, cx as f32, cy as f32, width, height)
    }

    /// Nominal intrinsics of an Intel RealSense D435 colour-aligned stream at 640×480
    /// (Aliengo's camera in the paper). Calibrate the real unit; this is a sane default.
    pub fn realsense_d435_640x480() -> Self {
        Self {
            fx: 615.0,
            fy: 615.0,
            cx: 320.0,
            cy: 240.0,
            width: 640,
            height: 480,
        }
    }

    /// Nominal intrinsics of a Stereolabs ZED left camera at HD720 (1280×720), HyQReal's camera
    /// in the paper. Calibrate the real unit; this is a sane default.
    pub fn zed_hd720() -> Self {
        Self {
            fx: 700.0,
            fy: 700.0,
            cx: 640.0,
            cy: 360.0,
            width: 1280,
            height: 720,
        }
    }

    /// Focal length along x, pixels.
    pub const fn fx(&self) -> f32 {
        self.fx
    }
    /// Focal length along y, pixels.
    pub const fn fy(&self) -> f32 {
        self.fy
    }
    /// Principal point x, pixels.
    pub const fn cx(&self) -> f32 {
        self.cx
    }
    /// Principal point y, pixels.
    pub const fn cy(&self) -> f32 {
        self.cy
    }
    /// Image width, pixels.
    pub const fn width(&self) -> u32 {
        self.width
    }
    /// Image height, pixels.
    pub const fn height(&self) -> u32 {
        self.height
    }

    /// Horizontal field of view, radians.
    pub fn hfov(&self) -> f32 {
        2.0 * libm::atanf(self.width as f32 / (2.0 * self.fx))
    }

    /// True if pixel (`u`, `v`) lies on the image (pixel centres at integer coordinates, so the
    /// image spans −0.5 … width − 0.5).
    pub fn contains(&self, u: f32, v: f32) -> bool {
        u >= -0.5 && v >= -0.5 && u < self.width as f32 - 0.5 && v < self.height as f32 - 0.5
    }

    /// The optical-frame point at depth `z` metres behind pixel (`u`, `v`) (paper, Algorithm 2,
    /// last lines).
    pub fn deproject(&self, u: f32, v: f32, z: f32) -> Result<Point3, CameraError> {
        if !(u.is_finite() && v.is_finite()) {
            return Err(CameraError::NonFinite);
        }
        if !(z.is_finite() && z > 0.0) {
            return Err(CameraError::BadDepth);
        }
        Ok(Point3::new(
            (u - self.cx) * z / self.fx,
            (v - self.cy) * z / self.fy,
            z,
        ))
    }

    /// The pixel (`u`, `v`) a point in the optical frame projects to (it may lie off the image;
    /// check with [`Intrinsics::contains`]).
    pub fn project(&self, p: Point3) -> Result<(f32, f32), CameraError> {
        if !p.is_finite() {
            return Err(CameraError::NonFinite);
        }
        if p.z <= 0.0 {
            return Err(CameraError::BehindCamera);
        }
        Ok((self.fx * p.x / p.z + self.cx, self.fy * p.y / p.z + self.cy))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const K: [f64; 9] = [600.0, 0.0, 320.0, 0.0, 610.0, 240.0, 0.0, 0.0, 1.0];

    #[test]
    fn from_k_reads_row_major_camera_info() {
        let c = Intrinsics::from_k(&K, 640, 480).unwrap();
        assert_eq!(
            (c.fx(), c.fy(), c.cx(), c.cy()),
            (600.0, 610.0, 320.0, 240.0)
        );
        assert_eq!((c.width(), c.height()), (640, 480));
    }

    #[test]
    fn deprojection_is_algorithm_2_last_lines() {
        let c = Intrinsics::from_k(&K, 640, 480).unwrap();
        // realX = (x - cx) * Z / fx = (440 - 320) * 2 / 600 = 0.4
        // realY = (y - cy) * Z / fy = (301 - 240) * 2 / 610 = 0.2
        let p = c.deproject(440.0, 301.0, 2.0).unwrap();
        assert!(
            (p.x - 0.4).abs() < 1e-6 && (p.y - 0.2).abs() < 1e-6 && p.z == 2.0,
            "{p:?}"
        );
        let (u, v) = c.project(p).unwrap();
        assert!((u - 440.0).abs() < 1e-3 && (v - 301.0).abs() < 1e-3);
    }

    #[test]
    fn bad_intrinsics_are_error_values() {
        let mut k = K;
        k[1] = 0.5;
        assert_eq!(
            Intrinsics::from_k(&k, 640, 480),
            Err(CameraError::NotPinholeK)
        );
        k = K;
        k[8] = 2.0;
        assert_eq!(
            Intrinsics::from_k(&k, 640, 480),
            Err(CameraError::NotPinholeK)
        );
        k = K;
        k[0] = f64::NAN;
        assert_eq!(
            Intrinsics::from_k(&k, 640, 480),
            Err(CameraError::NonFinite)
        );
        k = K;
        k[4] = -1.0;
        assert_eq!(
            Intrinsics::from_k(&k, 640, 480),
            Err(CameraError::NonPositiveFocal)
        );
        assert_eq!(Intrinsics::from_k(&K, 0, 480), Err(CameraError::ZeroSize));
        assert_eq!(
            Intrinsics::new(1.0, 1.0, f32::INFINITY, 0.0, 1, 1),
            Err(CameraError::NonFinite)
        );
    }

    #[test]
    fn bad_points_are_error_values() {
        let c = Intrinsics::realsense_d435_640x480();
        assert_eq!(c.deproject(1.0, 1.0, 0.0), Err(CameraError::BadDepth));
        assert_eq!(c.deproject(1.0, 1.0, f32::NAN), Err(CameraError::BadDepth));
        assert_eq!(c.deproject(f32::NAN, 1.0, 1.0), Err(CameraError::NonFinite));
        assert_eq!(
            c.project(Point3::new(0.0, 0.0, -1.0)),
            Err(CameraError::BehindCamera)
        );
        assert_eq!(
            c.project(Point3::new(f32::NAN, 0.0, 1.0)),
            Err(CameraError::NonFinite)
        );
    }

    #[test]
    fn image_bounds_and_field_of_view() {
        let c = Intrinsics::realsense_d435_640x480();
        assert!(c.contains(0.0, 0.0) && c.contains(639.0, 479.0));
        assert!(!c.contains(640.0, 0.0) && !c.contains(0.0, -1.0));
        // D435 colour HFOV is about 55-69 degrees depending on mode; 615 px at 640 px ≈ 55°.
        let deg = c.hfov().to_degrees();
        assert!((50.0..60.0).contains(&deg), "{deg}");
        assert!(Intrinsics::zed_hd720().hfov() > c.hfov());
    }
}
