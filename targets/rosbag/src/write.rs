//! Writing ROS 2 bags: a rosbag2 MCAP writer ([`BagWriter`]: profile `ros2`, `ros2msg`
//! schemas, CDR messages, zstd chunks as rosbag2 writes them), and [`SimBag`], a simulated
//! trial recorded as the bag a RealSense-carrying ROS 2 robot would leave
//! (`vinepilot sim --bag`): colour, aligned depth and camera info on the RealSense wrapper's
//! topics, odometry, TF, the operator's presses, and the ground truth on topics of its own.

use crate::cdr;
use crate::msgs::{
    CameraInfo, Header, Image, Odometry, Pose, PoseArray, PoseStamped, PoseWithCovariance,
    Quaternion, StringMsg, TfMessage, Time, Transform, TransformStamped, Twist,
    TwistWithCovariance, Vector3,
};
pub use crate::msgs::{yaw_of, yaw_quaternion};
use crate::topics;
use serde::Serialize;
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;
use vinepilot_core::camera::Intrinsics;
use vinepilot_core::geometry::Transform as CoreTransform;
use vinepilot_core::{Instant, Navigator, Pose2};
use vinepilot_sim::render::Image as Rendered;
use vinepilot_sim::scenario::ObjectKind;
use vinepilot_sim::world::Truth;
use vinepilot_sim::{Press, SimPose, Tap};
use vinepilot_vision::TrunkPoint;

/// A rendered frame as the RealSense ROS 2 wrapper's messages at stamp `ns`: colour `rgb8`,
/// aligned depth `32FC1` (the renderer's own floats, metres) and the camera info of `cam`, in
/// the colour camera's optical frame.
pub fn frame_messages(ns: u64, img: &Rendered, cam: &Intrinsics) -> (Image, Image, CameraInfo) {
    let image = |encoding: &str, bytes: u32, data: Vec<u8>| Image {
        header: header(ns, topics::CAMERA_FRAME),
        height: img.height,
        width: img.width,
        encoding: encoding.into(),
        is_bigendian: 0,
        step: img.width * bytes,
        data,
    };
    (
        image("rgb8", 3, img.rgb.clone()),
        image(
            "32FC1",
            4,
            img.depth.iter().flat_map(|d| d.to_le_bytes()).collect(),
        ),
        camera_info(Time::from_nanos(ns), topics::CAMERA_FRAME, cam),
    )
}

/// The simulated recording's clock starts here: 2026-01-01T00:00:00Z, nanoseconds since the
/// epoch (trial time 0).
pub const SIM_EPOCH_NS: u64 = 1_767_225_600 * 1_000_000_000;

/// A rosbag2 MCAP being written.
pub struct BagWriter<W: Write + Seek> {
    mcap: mcap::Writer<W>,
    /// Each topic's channel and type.
    channels: HashMap<String, (u16, String)>,
    sequence: u32,
}

impl BagWriter<BufWriter<File>> {
    /// A new bag at `path` (an existing file is replaced).
    pub fn create(path: &Path) -> Result<Self, String> {
        let f = File::create(path).map_err(|e| format!("cannot create {}: {e}", path.display()))?;
        Self::new(BufWriter::new(f))
    }
}

impl<W: Write + Seek> BagWriter<W> {
    /// A bag written to `w`.
    pub fn new(w: W) -> Result<Self, String> {
        let mcap = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("vinepilot ", env!("CARGO_PKG_VERSION")))
            .compression(Some(mcap::Compression::Zstd))
            .compression_threads(0)
            .create(w)
            .map_err(|e| format!("cannot start the MCAP: {e}"))?;
        Ok(Self {
            mcap,
            channels: HashMap::new(),
            sequence: 0,
        })
    }

    /// Writes `msg` of ROS type `type_name` (`pkg/msg/Type`) on `topic`, stamped `ns`
    /// (nanoseconds since the epoch, as log and publish time).
    pub fn write<T: Serialize>(
        &mut self,
        topic: &str,
        type_name: &str,
        ns: u64,
        msg: &T,
    ) -> Result<(), String> {
        let id = match self.channels.get(topic) {
            Some((id, ty)) if ty == type_name => *id,
            Some((_, ty)) => {
                return Err(format!("{topic} carries {ty}, not {type_name}"));
            }
            None => {
                let text = crate::schemas::schema(type_name)
                    .ok_or_else(|| format!("no definition of {type_name}"))?;
                let schema = self
                    .mcap
                    .add_schema(type_name, "ros2msg", text.as_bytes())
                    .map_err(|e| e.to_string())?;
                let mut meta = BTreeMap::new();
                meta.insert("offered_qos_profiles".to_string(), String::new());
                let id = self
                    .mcap
                    .add_channel(schema, topic, "cdr", &meta)
                    .map_err(|e| e.to_string())?;
                self.channels
                    .insert(topic.to_string(), (id, type_name.to_string()));
                id
            }
        };
        let data = cdr::encode(msg)?;
        self.sequence = self.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: id,
            sequence: self.sequence,
            log_time: ns,
            publish_time: ns,
        };
        self.mcap
            .write_to_known_channel(&header, &data)
            .map_err(|e| format!("cannot write a message on {topic}: {e}"))
    }

    /// Ends the file (summary, index, footer).
    pub fn finish(mut self) -> Result<(), String> {
        self.mcap
            .finish()
            .map(|_| ())
            .map_err(|e| format!("cannot finish the MCAP: {e}"))
    }
}

/// The camera's intrinsics as a `CameraInfo` (no distortion: the simulator's camera is
/// ideal).
pub fn camera_info(stamp: Time, frame: &str, cam: &Intrinsics) -> CameraInfo {
    let (fx, fy, cx, cy) = (
        f64::from(cam.fx()),
        f64::from(cam.fy()),
        f64::from(cam.cx()),
        f64::from(cam.cy()),
    );
    CameraInfo {
        header: Header {
            stamp,
            frame_id: frame.into(),
        },
        height: cam.height(),
        width: cam.width(),
        distortion_model: "plumb_bob".into(),
        d: vec![0.0; 5],
        k: [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
        ..CameraInfo::default()
    }
}

/// A simulated trial recorded as a rosbag2 MCAP (a [`Tap`] on the trial). The first error
/// stops the recording and is kept for [`SimBag::finish`].
pub struct SimBag<W: Write + Seek> {
    bag: Option<BagWriter<W>>,
    error: Option<String>,
    camera: Option<Intrinsics>,
    /// Messages written.
    pub messages: u64,
    /// Frames written (colour, depth and camera info each).
    pub frames: u64,
}

/// Trial time `t` as the recording's stamp, nanoseconds since the epoch.
pub fn stamp_ns(t: Instant) -> u64 {
    SIM_EPOCH_NS + t.as_micros() * 1000
}

impl<W: Write + Seek> SimBag<W> {
    /// A recording into `bag`.
    pub fn new(bag: BagWriter<W>) -> Self {
        Self {
            bag: Some(bag),
            error: None,
            camera: None,
            messages: 0,
            frames: 0,
        }
    }

    fn put<T: Serialize>(&mut self, topic: &str, ty: &str, ns: u64, msg: &T) {
        if self.error.is_some() {
            return;
        }
        if let Some(b) = self.bag.as_mut() {
            match b.write(topic, ty, ns, msg) {
                Ok(()) => self.messages += 1,
                Err(e) => self.error = Some(e),
            }
        }
    }

    /// Ends the file; the first error of the recording, if any.
    pub fn finish(mut self) -> Result<(), String> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        match self.bag.take() {
            Some(b) => b.finish(),
            None => Ok(()),
        }
    }
}

/// The static transform `base_link → camera_color_optical_frame` of `mount`
/// (`camera_optical → base_link`), stamped `ns`: its translation and quaternion, f32 as f64.
pub fn mount_message(ns: u64, mount: &CoreTransform) -> TfMessage {
    let [x, y, z] = mount.translation();
    let [qx, qy, qz, qw] = mount.quaternion();
    TfMessage {
        transforms: vec![TransformStamped {
            header: header(ns, topics::BASE_FRAME),
            child_frame_id: topics::CAMERA_FRAME.into(),
            transform: Transform {
                translation: Vector3 {
                    x: x.into(),
                    y: y.into(),
                    z: z.into(),
                },
                rotation: Quaternion {
                    x: qx.into(),
                    y: qy.into(),
                    z: qz.into(),
                    w: qw.into(),
                },
            },
        }],
    }
}

/// Odometry at `ns`: the pose `odom` in `odom`, of `base_link`, with the body-frame `twist`
/// (forward, left m/s; yaw rad/s).
pub fn odometry_message(ns: u64, odom: Pose2, twist: [f64; 3]) -> Odometry {
    Odometry {
        header: header(ns, topics::ODOM_FRAME),
        child_frame_id: topics::BASE_FRAME.into(),
        pose: PoseWithCovariance {
            pose: pose_msg(odom.x.into(), odom.y.into(), odom.yaw),
            ..Default::default()
        },
        twist: TwistWithCovariance {
            twist: Twist {
                linear: Vector3 {
                    x: twist[0],
                    y: twist[1],
                    z: 0.0,
                },
                angular: Vector3 {
                    x: 0.0,
                    y: 0.0,
                    z: twist[2],
                },
            },
            ..Default::default()
        },
    }
}

/// A header stamped `ns` (nanoseconds since the epoch) in `frame`.
pub fn header(ns: u64, frame: &str) -> Header {
    Header {
        stamp: Time::from_nanos(ns),
        frame_id: frame.into(),
    }
}

fn pose_msg(x: f64, y: f64, yaw: f32) -> Pose {
    Pose {
        position: Vector3 { x, y, z: 0.0 },
        orientation: yaw_quaternion(yaw),
    }
}

impl<W: Write + Seek> Tap for SimBag<W> {
    fn begin(&mut self, mount: &CoreTransform, camera: Option<&Intrinsics>, truth: &Truth) {
        self.camera = camera.copied();
        let ns = SIM_EPOCH_NS;
        let tf = mount_message(ns, mount);
        self.put(topics::TF_STATIC, "tf2_msgs/msg/TFMessage", ns, &tf);
        for (topic, posts) in [(topics::TRUTH_VINES, false), (topics::TRUTH_POSTS, true)] {
            let poses = truth
                .things
                .iter()
                .filter(|t| (t.kind == ObjectKind::Post) == posts)
                .map(|t| pose_msg(t.x, t.y, 0.0))
                .collect();
            let msg = PoseArray {
                header: header(ns, topics::WORLD_FRAME),
                poses,
            };
            self.put(topic, "geometry_msgs/msg/PoseArray", ns, &msg);
        }
    }

    fn odometry(
        &mut self,
        t: Instant,
        odom: Pose2,
        twist: [f64; 3],
        truth: SimPose,
        _: &Navigator,
    ) {
        let ns = stamp_ns(t);
        let msg = odometry_message(ns, odom, twist);
        let pose = msg.pose.pose;
        self.put(topics::ODOM, "nav_msgs/msg/Odometry", ns, &msg);
        let tf = TfMessage {
            transforms: vec![TransformStamped {
                header: header(ns, topics::ODOM_FRAME),
                child_frame_id: topics::BASE_FRAME.into(),
                transform: Transform {
                    translation: pose.position,
                    rotation: pose.orientation,
                },
            }],
        };
        self.put(topics::TF, "tf2_msgs/msg/TFMessage", ns, &tf);
        let gt = PoseStamped {
            header: header(ns, topics::WORLD_FRAME),
            pose: pose_msg(truth.x_m, truth.y_m, truth.yaw_rad as f32),
        };
        self.put(topics::TRUTH_POSE, "geometry_msgs/msg/PoseStamped", ns, &gt);
    }

    fn press(&mut self, t: Instant, press: Press) {
        let data = match press {
            Press::Start => "start",
            Press::EStop => "estop",
        };
        let msg = StringMsg { data: data.into() };
        self.put(topics::OPERATOR, "std_msgs/msg/String", stamp_ns(t), &msg);
    }

    fn frame(&mut self, t: Instant, image: Option<&Rendered>, _: &[TrunkPoint], _: &Navigator) {
        let (Some(img), Some(cam)) = (image, self.camera) else {
            return;
        };
        let ns = stamp_ns(t);
        let (colour, depth, info) = frame_messages(ns, img, &cam);
        self.put(topics::COLOUR, "sensor_msgs/msg/Image", ns, &colour);
        self.put(topics::DEPTH, "sensor_msgs/msg/Image", ns, &depth);
        self.put(topics::CAMERA_INFO, "sensor_msgs/msg/CameraInfo", ns, &info);
        self.frames += 1;
    }
}
