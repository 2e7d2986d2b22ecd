//! The node's parameters (`vinepilot node --params FILE.toml`, then the options): the topics,
//! services and action it speaks, how goals go out, the timeouts. The defaults are the
//! RealSense ROS 2 wrapper's topics and Nav2's names; every field is in `docs/ros2.md` with its
//! unit. A file holds any subset of the fields; an unknown field is refused with its line.

use serde::Deserialize;
use vinepilot_rosbag::topics;

/// How the goals go to the walking controller.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GoalMode {
    /// `geometry_msgs/PoseStamped` on `goal_topic`; arrival is judged from the odometry (the
    /// robot stands within `arrival_tolerance_m`). A stop is a goal where the robot stands.
    Topic,
    /// A `nav2_msgs/action/NavigateToPose` client of `nav2_action`: its result is the goal's
    /// outcome; a stop cancels the goal.
    Nav2,
}

/// How services and actions map onto DDS topics: the middleware the robot's ROS 2 uses
/// decides (`rmw_fastrtps_cpp`, the Jazzy default: `enhanced`; `rmw_cyclonedds_cpp`:
/// `cyclone`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mapping {
    /// RPC over DDS "enhanced": the request's identity in the sample's inline QoS (Fast DDS).
    Enhanced,
    /// rmw_cyclonedds_cpp's: a 16-byte header (client GUID, sequence number) before the
    /// request and the reply.
    Cyclone,
    /// RPC over DDS "basic" (RTI Connext with basic mapping).
    Basic,
}

impl Mapping {
    /// ros2-client's mapping.
    pub fn dds(self) -> ros2_client::ServiceMapping {
        match self {
            Mapping::Enhanced => ros2_client::ServiceMapping::Enhanced,
            Mapping::Cyclone => ros2_client::ServiceMapping::Cyclone,
            Mapping::Basic => ros2_client::ServiceMapping::Basic,
        }
    }
}

/// The node's parameters.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Params {
    /// Colour images, `sensor_msgs/Image` (rgb8, bgr8, rgba8, bgra8), sensor-data QoS.
    pub colour_topic: String,
    /// Depth registered to the colour, `sensor_msgs/Image` (16UC1 mm or 32FC1 m).
    pub depth_topic: String,
    /// The colour camera's `sensor_msgs/CameraInfo` (K, width, height).
    pub camera_info_topic: String,
    /// `nav_msgs/Odometry`: the robot's pose in `odom`.
    pub odom_topic: String,
    /// Subscribe to the odometry reliably (ROS 2's default profile, keep last 50). `false`:
    /// best effort, which an odometry published with sensor-data QoS needs (a reliable reader
    /// does not match a best-effort writer).
    pub odom_reliable: bool,
    /// Static TF (transient local): the camera's mount, `base_frame` → the camera info's frame.
    pub tf_static_topic: String,
    /// The body frame.
    pub base_frame: String,
    /// The frame goals and markers are given in.
    pub odom_frame: String,
    /// How goals go out.
    pub goal_mode: GoalMode,
    /// The goal topic, in `topic` mode.
    pub goal_topic: String,
    /// The `NavigateToPose` action, in `nav2` mode.
    pub nav2_action: String,
    /// The arm's `std_srvs/Trigger` service, called at each vine.
    pub task_service: String,
    /// How services and the action map onto DDS (the robot's middleware).
    pub service_mapping: Mapping,
    /// A task call unanswered this long fails, seconds of message time.
    pub task_timeout_s: f64,
    /// `topic` mode: the robot has arrived when it stands within this distance of the goal,
    /// metres.
    pub arrival_tolerance_m: f64,
    /// `topic` mode: it stands when its odometry's twist is below this, metres per second (and
    /// the same number in radians per second).
    pub standing_mps: f64,
    /// The status (`diagnostic_msgs/DiagnosticArray`), published after every input taken in.
    pub status_topic: String,
    /// RViz markers (`visualization_msgs/MarkerArray`): trunks, row line, goals.
    pub markers_topic: String,
    /// Markers at most this often, hertz of message time.
    pub markers_hz: f64,
    /// The operator's `std_srvs/Trigger` services live under this namespace: `start`,
    /// `pause`, `resume`, `estop`, `reset`.
    pub operator_namespace: String,
    /// Colour and depth further apart than this are not a pair, milliseconds.
    pub pair_tolerance_ms: f64,
    /// Trunks found farther than this are dropped, metres.
    pub trunk_range_m: f64,
    /// No colour image for this long (wall time) is a camera loss, seconds.
    pub camera_timeout_s: f64,
    /// No odometry for this long (wall time) is an odometry loss, seconds.
    pub odom_timeout_s: f64,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            colour_topic: topics::COLOUR.into(),
            depth_topic: topics::DEPTH.into(),
            camera_info_topic: topics::CAMERA_INFO.into(),
            odom_topic: topics::ODOM.into(),
            odom_reliable: true,
            tf_static_topic: topics::TF_STATIC.into(),
            base_frame: topics::BASE_FRAME.into(),
            odom_frame: topics::ODOM_FRAME.into(),
            goal_mode: GoalMode::Topic,
            goal_topic: "/goal_pose".into(),
            nav2_action: "/navigate_to_pose".into(),
            task_service: "/vinepilot/task".into(),
            service_mapping: Mapping::Enhanced,
            task_timeout_s: 30.0,
            arrival_tolerance_m: 0.5,
            standing_mps: 0.02,
            status_topic: "/vinepilot/status".into(),
            markers_topic: "/vinepilot/markers".into(),
            markers_hz: 2.0,
            operator_namespace: "/vinepilot".into(),
            pair_tolerance_ms: 20.0,
            trunk_range_m: 4.5,
            camera_timeout_s: 1.0,
            odom_timeout_s: 0.5,
        }
    }
}

/// Largest parameter file read, bytes.
pub const MAX_PARAMS_BYTES: usize = 64 * 1024;

impl Params {
    /// The parameters of a TOML text (`what` names it in errors), checked.
    pub fn from_toml(text: &str, what: &str) -> Result<Self, String> {
        if text.len() > MAX_PARAMS_BYTES {
            return Err(format!(
                "{what} is {} bytes; a parameter file is at most {MAX_PARAMS_BYTES}",
                text.len()
            ));
        }
        let p: Params = toml::from_str(text).map_err(|e| {
            let at = e
                .span()
                .map(|s| {
                    let line = text[..s.start.min(text.len())].matches('\n').count() + 1;
                    format!(" (line {line})")
                })
                .unwrap_or_default();
            format!("{what}{at}: {}", e.message())
        })?;
        p.check().map_err(|e| format!("{what}: {e}"))?;
        Ok(p)
    }

    /// Every number in its range and every name a ROS 2 name.
    pub fn check(&self) -> Result<(), String> {
        let ranges = [
            ("task_timeout_s", self.task_timeout_s, 0.1, 3600.0),
            ("arrival_tolerance_m", self.arrival_tolerance_m, 0.01, 10.0),
            ("standing_mps", self.standing_mps, 0.0, 1.0),
            ("markers_hz", self.markers_hz, 0.0, 100.0),
            ("pair_tolerance_ms", self.pair_tolerance_ms, 0.0, 1000.0),
            ("trunk_range_m", self.trunk_range_m, 0.1, 100.0),
            ("camera_timeout_s", self.camera_timeout_s, 0.05, 60.0),
            ("odom_timeout_s", self.odom_timeout_s, 0.05, 60.0),
        ];
        for (name, v, lo, hi) in ranges {
            if !(lo..=hi).contains(&v) {
                return Err(format!("{name} = {v}: expected {lo}–{hi}"));
            }
        }
        let names = [
            ("colour_topic", &self.colour_topic),
            ("depth_topic", &self.depth_topic),
            ("camera_info_topic", &self.camera_info_topic),
            ("odom_topic", &self.odom_topic),
            ("tf_static_topic", &self.tf_static_topic),
            ("goal_topic", &self.goal_topic),
            ("nav2_action", &self.nav2_action),
            ("task_service", &self.task_service),
            ("status_topic", &self.status_topic),
            ("markers_topic", &self.markers_topic),
            ("operator_namespace", &self.operator_namespace),
        ];
        for (name, v) in names {
            split_name(v).map_err(|e| format!("{name} = {v:?}: {e}"))?;
        }
        for (name, v) in [
            ("base_frame", &self.base_frame),
            ("odom_frame", &self.odom_frame),
        ] {
            if v.is_empty() || v.contains(char::is_whitespace) {
                return Err(format!("{name} = {v:?}: expected a TF frame name"));
            }
        }
        Ok(())
    }
}

/// A ROS 2 absolute name split into its namespace and base name (`/a/b/c` → `/a/b`, `c`).
pub fn split_name(name: &str) -> Result<(String, String), String> {
    let ok = name.starts_with('/')
        && name.len() > 1
        && !name.ends_with('/')
        && !name.contains("//")
        && name[1..].split('/').all(|part| {
            part.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
                && !part.starts_with(|c: char| c.is_ascii_digit())
        });
    if !ok {
        return Err("expected an absolute ROS 2 name such as /camera/color/image_raw".into());
    }
    let (ns, base) = name.rsplit_once('/').unwrap_or(("", name));
    Ok((
        if ns.is_empty() { "/".into() } else { ns.into() },
        base.into(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_overrides_some_fields_and_unknown_or_bad_ones_are_refused() {
        let p = Params::from_toml("goal_mode = \"nav2\"\ntask_timeout_s = 5\n", "p.toml").unwrap();
        assert_eq!(p.goal_mode, GoalMode::Nav2);
        assert_eq!(p.task_timeout_s, 5.0);
        assert_eq!(p.odom_topic, "/odom");
        assert!(p.odom_reliable);
        let be = Params::from_toml("odom_reliable = false\n", "p.toml").unwrap();
        assert!(!be.odom_reliable);
        let e = Params::from_toml("\n\nodom = \"/x\"\n", "p.toml").unwrap_err();
        assert!(
            e.starts_with("p.toml (line 3): unknown field `odom`"),
            "{e}"
        );
        let e = Params::from_toml("task_timeout_s = -1\n", "p.toml").unwrap_err();
        assert_eq!(e, "p.toml: task_timeout_s = -1: expected 0.1–3600");
        assert!(Params::from_toml("odom_topic = \"odom\"\n", "p").is_err());
    }

    #[test]
    fn names_split_into_namespace_and_base() {
        assert_eq!(
            split_name("/camera/camera/color/image_raw").unwrap(),
            ("/camera/camera/color".into(), "image_raw".into())
        );
        assert_eq!(split_name("/odom").unwrap(), ("/".into(), "odom".into()));
        for bad in ["odom", "/", "/a/", "/a//b", "/a b", "/1a"] {
            assert!(split_name(bad).is_err(), "{bad}");
        }
    }
}
