//! The topic and frame names vinepilot reads and writes by default: those of the RealSense
//! ROS 2 wrapper (`realsense2_camera`, camera `camera` in namespace `camera`), nav_msgs
//! odometry and TF as a walking controller publishes them, and vinepilot's own.

/// Colour image (`sensor_msgs/Image` or `CompressedImage`).
pub const COLOUR: &str = "/camera/camera/color/image_raw";
/// Depth registered to the colour image (`sensor_msgs/Image`, 16UC1 mm or 32FC1 m).
pub const DEPTH: &str = "/camera/camera/aligned_depth_to_color/image_raw";
/// The colour camera's `sensor_msgs/CameraInfo`.
pub const CAMERA_INFO: &str = "/camera/camera/color/camera_info";
/// Odometry (`nav_msgs/Odometry`).
pub const ODOM: &str = "/odom";
/// Transforms (`tf2_msgs/TFMessage`).
pub const TF: &str = "/tf";
/// Static transforms (`tf2_msgs/TFMessage`): where the camera sits on the body.
pub const TF_STATIC: &str = "/tf_static";
/// The operator's presses (`std_msgs/String`: `start`, `estop`), when the recording has them.
pub const OPERATOR: &str = "/vinepilot/operator";
/// A simulated recording's true robot pose (`geometry_msgs/PoseStamped` in `world`).
pub const TRUTH_POSE: &str = "/vinepilot/ground_truth/pose";
/// A simulated recording's true vines (`geometry_msgs/PoseArray` in `world`, once).
pub const TRUTH_VINES: &str = "/vinepilot/ground_truth/vines";
/// A simulated recording's true trellis posts (`geometry_msgs/PoseArray` in `world`, once).
pub const TRUTH_POSTS: &str = "/vinepilot/ground_truth/posts";

/// The odometry frame.
pub const ODOM_FRAME: &str = "odom";
/// The robot's body frame.
pub const BASE_FRAME: &str = "base_link";
/// The colour camera's optical frame (REP 103: x right, y down, z forward).
pub const CAMERA_FRAME: &str = "camera_color_optical_frame";
/// A simulated recording's world frame (the odometry's origin at the start).
pub const WORLD_FRAME: &str = "world";
