//! Frames, points, planar poses and rigid transforms (on nalgebra, `libm` maths).
//!
//! Conventions follow ROS REP 103 (axes, units) and REP 105 (frame names):
//!
//! - [`Frame::CameraOptical`]: z forward along the optical axis, x right, y down (REP 103
//!   "optical" suffix). Reliable depth and deprojection (paper, Algorithm 2) produce points in
//!   this frame.
//! - [`Frame::BaseLink`]: the robot body, x forward, y left, z up, origin at the geometric
//!   centre of the trunk of the robot (the point the paper's experiments align with the vine).
//! - [`Frame::Odom`]: the world-fixed odometry frame the trunk table, the row and the waypoints
//!   live in (paper: "world frame"); x, y on the ground plane, z up.
//!
//! All lengths are metres, all angles radians, yaw counter-clockwise about +z. A
//! [`Transform`] maps points *from* one frame *to* another and carries both frame tags, so
//! composing transforms whose frames do not chain is an error value, not a silent bug.
//! nalgebra is built with `libm-force`, so rotations give the same bits on every target.

use core::f32::consts::PI;
use nalgebra::{Isometry3, Point3 as NaPoint3, Quaternion, Translation3, UnitQuaternion, Vector3};

/// A coordinate frame of REP 105 that the core knows about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Frame {
    /// Camera optical frame: z forward, x right, y down.
    CameraOptical,
    /// Robot body: x forward, y left, z up.
    BaseLink,
    /// World-fixed odometry frame: x, y on the ground, z up.
    Odom,
}

/// Errors of geometric operations.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum GeometryError {
    /// A coordinate or angle was NaN or infinite.
    NonFinite,
    /// Two transforms were composed whose frames do not chain (`a.from != b.to`).
    FrameMismatch,
}

impl core::fmt::Display for GeometryError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::NonFinite => f.write_str("non-finite coordinate or angle"),
            Self::FrameMismatch => f.write_str("transform frames do not chain"),
        }
    }
}

impl core::error::Error for GeometryError {}

/// A point on the ground plane, metres.
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Point2 {
    /// x, metres.
    pub x: f32,
    /// y, metres.
    pub y: f32,
}

/// A point in space, metres.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Point3 {
    /// x, metres.
    pub x: f32,
    /// y, metres.
    pub y: f32,
    /// z, metres.
    pub z: f32,
}

/// A planar pose: position in metres and heading (yaw) in radians, counter-clockwise from +x.
///
/// Used for the robot in [`Frame::Odom`] and for goal poses.
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Pose2 {
    /// x, metres.
    pub x: f32,
    /// y, metres.
    pub y: f32,
    /// Heading, radians, counter-clockwise about +z.
    pub yaw: f32,
}

impl Point2 {
    /// A point at (`x`, `y`) metres.
    pub const fn new(x: f32, y: f32) -> Self {
        Self { x, y }
    }

    /// True if both coordinates are finite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }

    /// Euclidean distance to `other`, metres.
    pub fn distance(self, other: Point2) -> f32 {
        libm::hypotf(self.x - other.x, self.y - other.y)
    }

    /// Squared Euclidean distance to `other`, m².
    pub fn distance_sq(self, other: Point2) -> f32 {
        let (dx, dy) = (self.x - other.x, self.y - other.y);
        dx * dx + dy * dy
    }
}

impl Point3 {
    /// A point at (`x`, `y`, `z`) metres.
    pub const fn new(x: f32, y: f32, z: f32) -> Self {
        Self { x, y, z }
    }

    /// True if all coordinates are finite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite()
    }

    /// The ground-plane projection (drops z).
    pub const fn xy(self) -> Point2 {
        Point2 {
            x: self.x,
            y: self.y,
        }
    }
}

impl Pose2 {
    /// A pose at (`x`, `y`) metres with heading `yaw` radians.
    pub const fn new(x: f32, y: f32, yaw: f32) -> Self {
        Self { x, y, yaw }
    }

    /// True if position and heading are finite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.yaw.is_finite()
    }

    /// The position part.
    pub const fn position(self) -> Point2 {
        Point2 {
            x: self.x,
            y: self.y,
        }
    }

    /// Unit heading vector (cos yaw, sin yaw).
    pub fn heading(self) -> (f32, f32) {
        (libm::cosf(self.yaw), libm::sinf(self.yaw))
    }

    /// The `base_link → odom` transform of a robot at this pose (planar: z = 0, no roll or
    /// pitch).
    pub fn base_to_odom(self) -> Result<Transform, GeometryError> {
        if !self.is_finite() {
            return Err(GeometryError::NonFinite);
        }
        // A pure yaw: one sine and cosine (the same rotation as from_euler_angles(0, 0, yaw)).
        Ok(Transform {
            iso: Isometry3::from_parts(
                Translation3::new(self.x, self.y, 0.0),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.yaw),
            ),
            from: Frame::BaseLink,
            to: Frame::Odom,
        })
    }
}

/// Wraps an angle to (-π, π], radians. Non-finite input is returned unchanged.
pub fn wrap_angle(a: f32) -> f32 {
    if !a.is_finite() {
        return a;
    }
    let two_pi = 2.0 * PI;
    let mut w = libm::fmodf(a, two_pi);
    if w <= -PI {
        w += two_pi;
    } else if w > PI {
        w -= two_pi;
    }
    w
}

/// A rigid transform that maps points from frame `from` into frame `to`:
/// `p_to = T · p_from`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    iso: Isometry3<f32>,
    from: Frame,
    to: Frame,
}

#[cfg(feature = "defmt")]
impl defmt::Format for Transform {
    fn format(&self, f: defmt::Formatter) {
        let t = self.iso.translation.vector;
        let (r, p, y) = self.iso.rotation.euler_angles();
        defmt::write!(
            f,
            "Transform({} -> {}: t=[{}, {}, {}] m, rpy=[{}, {}, {}] rad)",
            self.from,
            self.to,
            t.x,
            t.y,
            t.z,
            r,
            p,
            y
        );
    }
}

impl Transform {
    /// The identity from `frame` to itself.
    pub fn identity(frame: Frame) -> Self {
        Self {
            iso: Isometry3::identity(),
            from: frame,
            to: frame,
        }
    }

    /// A transform from translation `xyz` (metres) and roll-pitch-yaw `rpy` (radians,
    /// applied as R = Rz(yaw)·Ry(pitch)·Rx(roll), nalgebra's `from_euler_angles`).
    pub fn from_xyz_rpy(
        from: Frame,
        to: Frame,
        xyz: [f32; 3],
        rpy: [f32; 3],
    ) -> Result<Self, GeometryError> {
        if !xyz.iter().chain(rpy.iter()).all(|v| v.is_finite()) {
            return Err(GeometryError::NonFinite);
        }
        let [x, y, z] = xyz;
        let [roll, pitch, yaw] = rpy;
        Ok(Self {
            iso: Isometry3::from_parts(
                Translation3::new(x, y, z),
                UnitQuaternion::from_euler_angles(roll, pitch, yaw),
            ),
            from,
            to,
        })
    }

    /// The `camera_optical → base_link` transform of a camera mounted at `xyz` (metres, in
    /// `base_link`) looking forward along the body's +x and pitched down by `pitch_down`
    /// radians (0 = horizontal).
    ///
    /// The optical frame is the REP 103 one: relative to a forward-looking body frame it is
    /// roll −π/2, yaw −π/2 (the usual ROS `camera_link → camera_optical_frame` rotation).
    pub fn camera_mount(xyz: [f32; 3], pitch_down: f32) -> Result<Self, GeometryError> {
        let body = Self::from_xyz_rpy(
            Frame::BaseLink,
            Frame::BaseLink,
            xyz,
            [0.0, pitch_down, 0.0],
        )?;
        let optical = Self::from_xyz_rpy(
            Frame::CameraOptical,
            Frame::BaseLink,
            [0.0, 0.0, 0.0],
            [-PI / 2.0, 0.0, -PI / 2.0],
        )?;
        body.then_after(optical)
    }

    /// A transform from translation `xyz` (metres) and the unit quaternion `xyzw` (the
    /// rotation's vector part x, y, z and scalar part w), as a ROS `geometry_msgs/Transform`
    /// carries it. A quaternion whose norm is within 1e-5 of 1 is taken as it is, so
    /// [`Transform::quaternion`] gives back the same bits; one further from unit (but not
    /// zero) is normalised.
    pub fn from_xyz_quaternion(
        from: Frame,
        to: Frame,
        xyz: [f32; 3],
        xyzw: [f32; 4],
    ) -> Result<Self, GeometryError> {
        if !xyz.iter().chain(xyzw.iter()).all(|v| v.is_finite()) {
            return Err(GeometryError::NonFinite);
        }
        let [qx, qy, qz, qw] = xyzw;
        let q = Quaternion::new(qw, qx, qy, qz);
        let n = libm::sqrtf(qx * qx + qy * qy + qz * qz + qw * qw);
        if n <= 1e-6 || !n.is_finite() {
            return Err(GeometryError::NonFinite);
        }
        let rotation = if libm::fabsf(n - 1.0) <= 1e-5 {
            UnitQuaternion::new_unchecked(q)
        } else {
            UnitQuaternion::from_quaternion(q)
        };
        let [x, y, z] = xyz;
        Ok(Self {
            iso: Isometry3::from_parts(Translation3::new(x, y, z), rotation),
            from,
            to,
        })
    }

    /// The rotation as a unit quaternion `[x, y, z, w]` (see
    /// [`Transform::from_xyz_quaternion`]).
    pub fn quaternion(&self) -> [f32; 4] {
        let q = self.iso.rotation.quaternion();
        [q.i, q.j, q.k, q.w]
    }

    /// The source frame.
    pub const fn from_frame(&self) -> Frame {
        self.from
    }

    /// The destination frame.
    pub const fn to_frame(&self) -> Frame {
        self.to
    }

    /// Composition `self ∘ inner`: first `inner` (from `inner.from` to `inner.to`), then
    /// `self`. Requires `inner.to == self.from`.
    pub fn then_after(self, inner: Transform) -> Result<Transform, GeometryError> {
        if inner.to != self.from {
            return Err(GeometryError::FrameMismatch);
        }
        Ok(Transform {
            iso: self.iso * inner.iso,
            from: inner.from,
            to: self.to,
        })
    }

    /// The inverse transform (from `to` back to `from`).
    pub fn inverse(self) -> Transform {
        Transform {
            iso: self.iso.inverse(),
            from: self.to,
            to: self.from,
        }
    }

    /// Maps a point from `from` into `to`.
    pub fn apply(&self, p: Point3) -> Point3 {
        let q = self.iso.transform_point(&NaPoint3::new(p.x, p.y, p.z));
        Point3::new(q.x, q.y, q.z)
    }

    /// Translation part, metres.
    pub fn translation(&self) -> [f32; 3] {
        let t = self.iso.translation.vector;
        [t.x, t.y, t.z]
    }

    /// Rotation part as roll, pitch, yaw, radians.
    pub fn rpy(&self) -> [f32; 3] {
        let (r, p, y) = self.iso.rotation.euler_angles();
        [r, p, y]
    }
}

#[cfg(test)]
#[path = "geometry_tests.rs"]
mod tests;
