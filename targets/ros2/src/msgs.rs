//! The ROS 2 interfaces the node speaks beyond those a recording holds
//! ([`vinepilot_rosbag::msgs`]: headers, poses, images, camera info, odometry, TF), as serde
//! structs in the field order of their definitions (CDR is that order): `std_srvs/Trigger`,
//! `diagnostic_msgs/DiagnosticArray` (the status), `visualization_msgs/MarkerArray` (RViz), and
//! `nav2_msgs/action/NavigateToPose` as Nav2 of ROS 2 Jazzy defines it. All written from the
//! ROS 2 and Nav2 definitions (`docs/ros2.md` quotes them).

use ros2_client::Message;
use serde::{Deserialize, Serialize};
pub use vinepilot_rosbag::msgs::{
    CameraInfo, Header, Image, Odometry, Pose, PoseStamped, Quaternion, TfMessage, Time, Vector3,
};

/// `std_srvs/Trigger` request (empty: CDR sends one padding byte, as rosidl does for an empty
/// structure).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TriggerRequest {
    /// rosidl's placeholder field of an empty message.
    pub structure_needs_at_least_one_member: u8,
}
impl Message for TriggerRequest {}

/// `std_srvs/Trigger` response.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TriggerResponse {
    /// Whether it was done.
    pub success: bool,
    /// Why not, or what was done.
    pub message: String,
}
impl Message for TriggerResponse {}

/// `diagnostic_msgs/KeyValue`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct KeyValue {
    /// The name.
    pub key: String,
    /// The value, as text.
    pub value: String,
}

/// `diagnostic_msgs/DiagnosticStatus`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// 0 OK, 1 WARN, 2 ERROR, 3 STALE.
    pub level: u8,
    /// The component.
    pub name: String,
    /// One line for people.
    pub message: String,
    /// The hardware it runs on.
    pub hardware_id: String,
    /// The figures.
    pub values: Vec<KeyValue>,
}

/// `diagnostic_msgs/DiagnosticArray`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    /// Stamp (of the last input taken in) and frame.
    pub header: Header,
    /// One status a component.
    pub status: Vec<DiagnosticStatus>,
}
impl Message for DiagnosticArray {}

/// `std_msgs/ColorRGBA`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ColorRgba {
    /// Red, 0–1.
    pub r: f32,
    /// Green, 0–1.
    pub g: f32,
    /// Blue, 0–1.
    pub b: f32,
    /// Opacity, 0–1.
    pub a: f32,
}

/// `builtin_interfaces/Duration`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct DurationMsg {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds.
    pub nanosec: u32,
}

/// `visualization_msgs/UVCoordinate`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct UvCoordinate {
    /// u.
    pub u: f32,
    /// v.
    pub v: f32,
}

/// `visualization_msgs/MeshFile`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MeshFile {
    /// The file's name.
    pub filename: String,
    /// Its bytes.
    pub data: Vec<u8>,
}

/// `sensor_msgs/CompressedImage` (a marker's texture).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Texture {
    /// Stamp and frame.
    pub header: Header,
    /// `jpeg` or `png`.
    pub format: String,
    /// The bytes.
    pub data: Vec<u8>,
}

/// `visualization_msgs/Marker` (Humble … Jazzy layout).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Marker {
    /// Stamp and frame.
    pub header: Header,
    /// Namespace: `trunks`, `row`, `goals`.
    pub ns: String,
    /// Id within the namespace.
    pub id: i32,
    /// [`Marker::SPHERE`], [`Marker::LINE_STRIP`], [`Marker::ARROW`], …
    #[serde(rename = "type")]
    pub kind: i32,
    /// [`Marker::ADD`] or [`Marker::DELETEALL`].
    pub action: i32,
    /// Where, in `header.frame_id`.
    pub pose: Pose,
    /// Size, metres.
    pub scale: Vector3,
    /// Colour.
    pub color: ColorRgba,
    /// How long it shows (0: until replaced).
    pub lifetime: DurationMsg,
    /// Moves with its frame.
    pub frame_locked: bool,
    /// Points of a line strip, metres.
    pub points: Vec<Vector3>,
    /// Per-point colours.
    pub colors: Vec<ColorRgba>,
    /// Texture resource.
    pub texture_resource: String,
    /// Texture.
    pub texture: Texture,
    /// Texture coordinates.
    pub uv_coordinates: Vec<UvCoordinate>,
    /// Text.
    pub text: String,
    /// Mesh resource.
    pub mesh_resource: String,
    /// Mesh.
    pub mesh_file: MeshFile,
    /// Mesh materials.
    pub mesh_use_embedded_materials: bool,
}

impl Marker {
    /// An arrow.
    pub const ARROW: i32 = 0;
    /// A sphere.
    pub const SPHERE: i32 = 2;
    /// A cylinder.
    pub const CYLINDER: i32 = 3;
    /// A line through `points`.
    pub const LINE_STRIP: i32 = 4;
    /// Add or replace.
    pub const ADD: i32 = 0;
    /// Delete every marker.
    pub const DELETEALL: i32 = 3;
}

/// `visualization_msgs/MarkerArray`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MarkerArray {
    /// The markers.
    pub markers: Vec<Marker>,
}
impl Message for MarkerArray {}

/// `nav2_msgs/action/NavigateToPose` goal.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct NavigateToPoseGoal {
    /// Where to go.
    pub pose: PoseStamped,
    /// The behaviour tree (empty: Nav2's default).
    pub behavior_tree: String,
}
impl Message for NavigateToPoseGoal {}

/// `nav2_msgs/action/NavigateToPose` result (Jazzy: an error code and message; 0 is none).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct NavigateToPoseResult {
    /// 0: none; 9000…: Nav2's codes.
    pub error_code: u16,
    /// Why it failed.
    pub error_msg: String,
}
impl Message for NavigateToPoseResult {}

/// `nav2_msgs/action/NavigateToPose` feedback.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct NavigateToPoseFeedback {
    /// Where the robot is.
    pub current_pose: PoseStamped,
    /// Since the goal began.
    pub navigation_time: DurationMsg,
    /// Nav2's guess of what is left.
    pub estimated_time_remaining: DurationMsg,
    /// Recoveries so far.
    pub number_of_recoveries: i16,
    /// Metres left.
    pub distance_remaining: f32,
}
impl Message for NavigateToPoseFeedback {}

/// A newtype that makes any serde message a `ros2_client::Message` (for the recording's
/// message structs, which live in another crate).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Msg<T>(pub T);
impl<T: Serialize + serde::de::DeserializeOwned> Message for Msg<T> {}
