//! The ROS 2 messages vinepilot reads and writes, as serde structs in the field order of their
//! ROS 2 definitions (CDR is that order, with no field names; [`crate::schemas`] has the
//! definitions as text). Those of ROS 2 Humble … Jazzy (these messages have not changed):
//! `builtin_interfaces`, `std_msgs`, `geometry_msgs`, `sensor_msgs`, `nav_msgs`, `tf2_msgs`.

use serde::de::{Error as _, SeqAccess, Visitor};
use serde::ser::SerializeTuple;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// `builtin_interfaces/Time`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, 0–999 999 999.
    pub nanosec: u32,
}

impl Time {
    /// The time `ns` nanoseconds after the epoch (saturating at `i32::MAX` seconds).
    pub fn from_nanos(ns: u64) -> Self {
        Self {
            sec: i32::try_from(ns / 1_000_000_000).unwrap_or(i32::MAX),
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }
    /// Nanoseconds after the epoch; `None` before it, or for a `nanosec` of a second or more
    /// (not a time).
    pub fn nanos(self) -> Option<u64> {
        let s = u64::try_from(self.sec).ok()?;
        (self.nanosec < 1_000_000_000).then(|| s * 1_000_000_000 + u64::from(self.nanosec))
    }
}

/// `std_msgs/Header`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// When the data was taken.
    pub stamp: Time,
    /// The frame the data is in.
    pub frame_id: String,
}

/// `std_msgs/String`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StringMsg {
    /// The text.
    pub data: String,
}

/// `geometry_msgs/Vector3` (and `Point`: the same three float64).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// `geometry_msgs/Quaternion`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Self {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

/// `geometry_msgs/Pose`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position (a `geometry_msgs/Point`), metres.
    pub position: Vector3,
    /// Orientation.
    pub orientation: Quaternion,
}

/// A `float64[36]` covariance (serde's arrays stop at 32).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cov36(pub [f64; 36]);

impl Default for Cov36 {
    fn default() -> Self {
        Self([0.0; 36])
    }
}

impl Serialize for Cov36 {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut t = s.serialize_tuple(36)?;
        for v in &self.0 {
            t.serialize_element(v)?;
        }
        t.end()
    }
}

impl<'de> Deserialize<'de> for Cov36 {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Cov36;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("36 float64")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Cov36, A::Error> {
                let mut out = [0.0; 36];
                for (i, v) in out.iter_mut().enumerate() {
                    *v = seq
                        .next_element()?
                        .ok_or_else(|| A::Error::invalid_length(i, &self))?;
                }
                Ok(Cov36(out))
            }
        }
        d.deserialize_tuple(36, V)
    }
}

/// `geometry_msgs/PoseWithCovariance`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    /// The pose.
    pub pose: Pose,
    /// Row-major 6×6 covariance (x, y, z, rotation about x, y, z).
    pub covariance: Cov36,
}

/// `geometry_msgs/Twist`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    /// Linear velocity, metres per second.
    pub linear: Vector3,
    /// Angular velocity, radians per second.
    pub angular: Vector3,
}

/// `geometry_msgs/TwistWithCovariance`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    /// The twist.
    pub twist: Twist,
    /// Row-major 6×6 covariance.
    pub covariance: Cov36,
}

/// `nav_msgs/Odometry`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Odometry {
    /// Stamp, and the frame of the pose (e.g. `odom`).
    pub header: Header,
    /// The frame of the twist (e.g. `base_link`).
    pub child_frame_id: String,
    /// The pose of `child_frame_id` in `header.frame_id`.
    pub pose: PoseWithCovariance,
    /// The velocity, in `child_frame_id`.
    pub twist: TwistWithCovariance,
}

/// `geometry_msgs/Transform`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    /// Translation, metres.
    pub translation: Vector3,
    /// Rotation.
    pub rotation: Quaternion,
}

/// `geometry_msgs/TransformStamped`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    /// Stamp, and the parent frame.
    pub header: Header,
    /// The child frame.
    pub child_frame_id: String,
    /// The child's pose in the parent.
    pub transform: Transform,
}

/// `tf2_msgs/TFMessage`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TfMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}

/// `geometry_msgs/PoseStamped`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseStamped {
    /// Stamp and frame.
    pub header: Header,
    /// The pose.
    pub pose: Pose,
}

/// `geometry_msgs/PoseArray`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseArray {
    /// Stamp and frame.
    pub header: Header,
    /// The poses.
    pub poses: Vec<Pose>,
}

/// `sensor_msgs/Image`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Image {
    /// Stamp, and the camera's optical frame.
    pub header: Header,
    /// Rows.
    pub height: u32,
    /// Columns.
    pub width: u32,
    /// Pixel encoding (`rgb8`, `16UC1`, …).
    pub encoding: String,
    /// 1 if the data is big-endian.
    pub is_bigendian: u8,
    /// Bytes a row.
    pub step: u32,
    /// `step · height` bytes.
    pub data: Vec<u8>,
}

/// `sensor_msgs/CompressedImage`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CompressedImage {
    /// Stamp, and the camera's optical frame.
    pub header: Header,
    /// `jpeg`, `png`, or image_transport's `16UC1; compressedDepth png` and the like.
    pub format: String,
    /// The compressed bytes.
    pub data: Vec<u8>,
}

/// `sensor_msgs/RegionOfInterest`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RegionOfInterest {
    /// Left column.
    pub x_offset: u32,
    /// Top row.
    pub y_offset: u32,
    /// Rows.
    pub height: u32,
    /// Columns.
    pub width: u32,
    /// Whether to rectify.
    pub do_rectify: bool,
}

/// `sensor_msgs/CameraInfo`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CameraInfo {
    /// Stamp, and the camera's optical frame.
    pub header: Header,
    /// Rows of the images, pixels.
    pub height: u32,
    /// Columns of the images, pixels.
    pub width: u32,
    /// `plumb_bob`, `rational_polynomial`, `equidistant`, … (empty: none given).
    pub distortion_model: String,
    /// The distortion coefficients.
    pub d: Vec<f64>,
    /// The intrinsic matrix, row-major: fx 0 cx; 0 fy cy; 0 0 1 (pixels).
    pub k: [f64; 9],
    /// The rectification rotation, row-major.
    pub r: [f64; 9],
    /// The projection matrix, row-major 3×4.
    pub p: [f64; 12],
    /// Binning, columns.
    pub binning_x: u32,
    /// Binning, rows.
    pub binning_y: u32,
    /// The region of interest.
    pub roi: RegionOfInterest,
}

/// The quaternion of a rotation by `yaw` radians about +z, as `[x, y, z, w]` (computed in
/// f64; [`yaw_of`] gives the same f32 back).
pub fn yaw_quaternion(yaw: f32) -> Quaternion {
    let h = f64::from(yaw) / 2.0;
    Quaternion {
        x: 0.0,
        y: 0.0,
        z: h.sin(),
        w: h.cos(),
    }
}

/// The yaw of a quaternion, radians (the rotation's heading about +z; roll and pitch
/// ignored). A pure yaw (x = y = 0, as odometry gives it) comes back in (−2π, 2π], bit for bit
/// the f32 that [`yaw_quaternion`] was given; any other in (−π, π]. The navigator takes any
/// finite heading (it wraps where it compares).
pub fn yaw_of(q: &Quaternion) -> f32 {
    let siny = 2.0 * (q.w * q.z + q.x * q.y);
    let cosy = 1.0 - 2.0 * (q.y * q.y + q.z * q.z);
    if q.x == 0.0 && q.y == 0.0 {
        // A pure yaw, as odometry gives it: the half-angle form keeps the f32 bits.
        return (2.0 * q.z.atan2(q.w)) as f32;
    }
    siny.atan2(cosy) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_converts_both_ways_and_refuses_before_the_epoch() {
        let t = Time::from_nanos(12_345_678_901);
        assert_eq!((t.sec, t.nanosec), (12, 345_678_901));
        assert_eq!(t.nanos(), Some(12_345_678_901));
        assert_eq!(
            Time {
                sec: -1,
                nanosec: 0
            }
            .nanos(),
            None
        );
    }

    #[test]
    fn a_yaw_survives_its_quaternion_bit_for_bit() {
        let mut y = -6.2f32;
        while y < 6.2 {
            assert_eq!(yaw_of(&yaw_quaternion(y)).to_bits(), y.to_bits(), "{y}");
            y += 0.000_731;
        }
        for y in [
            0.0f32,
            -0.0,
            1e-30,
            -1e-12,
            std::f32::consts::PI,
            -std::f32::consts::PI,
        ] {
            assert_eq!(yaw_of(&yaw_quaternion(y)).to_bits(), y.to_bits(), "{y}");
        }
    }
}
