//! Reading a rosbag2 MCAP: the topics it holds (`vinepilot bag --list`) and, in one streaming
//! pass, the [`Index`] of what the navigator will be fed: every pose (odometry or TF), the
//! operator's presses, the camera info, the camera's mount from the static TF, and where each
//! colour and depth image is (its stamp and size; the pixels are read in a second pass,
//! [`crate::replay`]). Memory grows with the number of messages, not with the images.

use crate::cdr;
use crate::msgs::yaw_of;
use crate::msgs::{CameraInfo, Header, Odometry, StringMsg, TfMessage, TransformStamped};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufReader;
use std::path::Path;
use vinepilot_core::Pose2;
use vinepilot_sim::Press;

/// Why a bag could not be used. `Input` is the bag's or the options' fault (exit code 2),
/// `Work` a failure on valid input (exit code 1).
#[derive(Debug, Clone, PartialEq)]
pub enum BagError {
    /// The bag or an option is wrong.
    Input(String),
    /// The work failed.
    Work(String),
}

impl std::fmt::Display for BagError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BagError::Input(m) | BagError::Work(m) => f.write_str(m),
        }
    }
}

/// `Input` error.
pub(crate) fn input(m: impl Into<String>) -> BagError {
    BagError::Input(m.into())
}

/// One topic of a bag.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TopicInfo {
    /// The topic.
    pub topic: String,
    /// Its ROS type (`pkg/msg/Type`), or `?` without a schema.
    pub type_name: String,
    /// Its message encoding (`cdr` for ROS 2).
    pub encoding: String,
    /// Messages on it.
    pub messages: u64,
}

/// Where the robot's pose comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum PoseInput {
    /// `nav_msgs/Odometry` on this topic (its twist tells when the robot stands).
    Odom(String),
    /// `tf2_msgs/TFMessage` on `topic`: the transform `parent` → `child`.
    Tf {
        /// The TF topic.
        topic: String,
        /// The odometry frame.
        parent: String,
        /// The body frame.
        child: String,
    },
}

/// The topics to read.
#[derive(Clone, Debug, PartialEq)]
pub struct Topics {
    /// Colour images.
    pub colour: String,
    /// Depth images registered to the colour ones.
    pub depth: String,
    /// The colour camera's info.
    pub info: String,
    /// The pose.
    pub pose: PoseInput,
    /// Static transforms (the camera's mount).
    pub tf_static: String,
    /// The body frame the mount is found from.
    pub base_frame: String,
    /// The operator's presses (optional in a bag: without it `Start` is pressed at the first
    /// pose).
    pub operator: String,
}

/// A pose of the robot at a stamp.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseSample {
    /// Nanoseconds since the epoch.
    pub ns: u64,
    /// Order in the file.
    pub seq: u64,
    /// The pose in the odometry frame.
    pub pose: Pose2,
    /// Body-frame velocity (forward, left m/s; yaw rad/s), if the bag gives one.
    pub twist: Option<[f64; 3]>,
}

/// Where one image is.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageRef {
    /// Header stamp, nanoseconds since the epoch.
    pub ns: u64,
    /// Order in the file.
    pub seq: u64,
    /// Compressed (`sensor_msgs/CompressedImage`) or raw.
    pub compressed: bool,
    /// The camera frame named in its header.
    pub frame: String,
}

/// What one pass over a bag found.
#[derive(Debug, Default)]
pub struct Index {
    /// Every topic.
    pub topics: Vec<TopicInfo>,
    /// The poses, in stamp order.
    pub poses: Vec<PoseSample>,
    /// The operator's presses: log time (a `std_msgs/String` has no header), file order,
    /// press.
    pub presses: Vec<(u64, u64, Press)>,
    /// Colour images, in stamp order.
    pub colour: Vec<ImageRef>,
    /// Depth images, in stamp order.
    pub depth: Vec<ImageRef>,
    /// The first camera info.
    pub info: Option<CameraInfo>,
    /// Every static transform.
    pub statics: Vec<TransformStamped>,
    /// Operator messages that were not `start` or `estop`, skipped.
    pub unknown_presses: u64,
    /// Poses (odometry or transforms) with a coordinate, heading or twist that is not finite,
    /// skipped: the navigator would refuse them, and they would poison the interpolation
    /// between their neighbours.
    pub poses_not_finite: u64,
    /// A simulated recording's ground truth (`sim --bag`), if the bag has it.
    pub truth: Truth,
}

impl Index {
    /// Keeps `p` if its pose (and twist, if any) is finite; counts it otherwise.
    fn push_pose(&mut self, p: PoseSample) {
        let twist_ok = p.twist.is_none_or(|t| t.iter().all(|v| v.is_finite()));
        if p.pose.is_finite() && twist_ok {
            self.poses.push(p);
        } else {
            self.poses_not_finite += 1;
        }
    }
}

/// The ground truth a simulated recording carries ([`crate::topics::TRUTH_POSE`] and the
/// others): the robot's true poses, and where the vines and posts truly are, in `world`.
#[derive(Debug, Default)]
pub struct Truth {
    /// The true poses, in stamp order (stamp in ns, pose; `seq` unused).
    pub poses: Vec<PoseSample>,
    /// The vines (x, y metres).
    pub vines: Vec<(f64, f64)>,
    /// The posts (x, y metres).
    pub posts: Vec<(f64, f64)>,
}

/// The stamp-only prefix of any message that starts with a `std_msgs/Header`.
#[derive(serde::Deserialize)]
struct Headed {
    header: Header,
}

/// `pkg/msg/Type` for `pkg/Type` too.
fn normalise(name: &str) -> String {
    match name.split_once('/') {
        Some((pkg, ty)) if !ty.contains('/') => format!("{pkg}/msg/{ty}"),
        _ => name.to_string(),
    }
}

/// Largest MCAP record read (a chunk, compressed or not, or one message), bytes: a 4K raw
/// colour image is 25 MB. A corrupt length beyond it is an error, not an allocation.
pub const MAX_RECORD_BYTES: usize = 256 << 20;

/// Opens `path` for a streaming read: records up to [`MAX_RECORD_BYTES`], chunk CRCs checked.
pub(crate) fn open(path: &Path) -> Result<mcap::io::MessageReader<BufReader<File>>, BagError> {
    let f = File::open(path).map_err(|e| input(format!("cannot open {}: {e}", path.display())))?;
    let opts = mcap::sans_io::LinearReaderOptions::default()
        .with_record_length_limit(MAX_RECORD_BYTES)
        .with_validate_chunk_crcs(true);
    Ok(mcap::io::MessageReader::new_with_options(
        BufReader::new(f),
        opts,
    ))
}

/// What [`stream`] calls for each message: its order in the file, its log time
/// (nanoseconds), its topic, and its payload.
pub type Visit<'a> = dyn FnMut(u64, u64, &TopicInfo, &[u8]) -> Result<(), BagError> + 'a;

/// The messages of `path` in file order, each with its order, log time (nanoseconds), and its
/// channel's topic, type and encoding;
/// `visit` may stop the read with an error. A corrupt or truncated file is an `Input`
/// error naming the message it stopped at.
pub fn stream(path: &Path, visit: &mut Visit<'_>) -> Result<Vec<TopicInfo>, BagError> {
    let mut topics: BTreeMap<u16, TopicInfo> = BTreeMap::new();
    let mut n = 0u64;
    for m in open(path)? {
        let m = m.map_err(|e| {
            input(format!(
                "{}: not a readable MCAP after {n} messages: {e}",
                path.display()
            ))
        })?;
        let info = topics.entry(m.channel.id).or_insert_with(|| TopicInfo {
            topic: m.channel.topic.clone(),
            type_name: m
                .channel
                .schema
                .as_ref()
                .map_or("?".into(), |s| normalise(&s.name)),
            encoding: m.channel.message_encoding.clone(),
            messages: 0,
        });
        info.messages += 1;
        visit(n, m.log_time, info, &m.data)?;
        n += 1;
    }
    if n == 0 {
        return Err(input(format!(
            "{}: the bag holds no message",
            path.display()
        )));
    }
    let mut v: Vec<TopicInfo> = topics.into_values().collect();
    v.sort_by(|a, b| a.topic.cmp(&b.topic));
    Ok(v)
}

/// Checks that stamps on `topic` never go backwards.
struct Monotone(BTreeMap<String, (u64, u64)>);

impl Monotone {
    fn check(&mut self, topic: &str, k: u64, ns: u64) -> Result<(), BagError> {
        if let Some(&(prev, pk)) = self.0.get(topic)
            && ns < prev
        {
            return Err(input(format!(
                "{topic}: message {k} is stamped {:.6} s, before message {pk} ({:.6} s): timestamps go backwards",
                ns as f64 / 1e9,
                prev as f64 / 1e9
            )));
        }
        self.0.insert(topic.to_string(), (ns, k));
        Ok(())
    }
}

fn decode<T: serde::de::DeserializeOwned>(t: &TopicInfo, k: u64, d: &[u8]) -> Result<T, BagError> {
    cdr::decode(d).map_err(|e| input(format!("{} message {k} ({}): {e}", t.topic, t.type_name)))
}

fn stamp(h: &Header, t: &TopicInfo, k: u64) -> Result<u64, BagError> {
    h.stamp.nanos().ok_or_else(|| {
        input(format!(
            "{} message {k}: stamp {} s {} ns is before 1970 or not a time",
            t.topic, h.stamp.sec, h.stamp.nanosec
        ))
    })
}

/// One message of a simulated recording's ground truth.
fn read_truth(
    truth: &mut Truth,
    t: &TopicInfo,
    k: u64,
    seq: u64,
    data: &[u8],
) -> Result<(), BagError> {
    use crate::msgs::{PoseArray, PoseStamped};
    if t.topic == crate::topics::TRUTH_POSE {
        let p: PoseStamped = decode(t, k, data)?;
        let (q, o) = (&p.pose.position, &p.pose.orientation);
        truth.poses.push(PoseSample {
            ns: stamp(&p.header, t, k)?,
            seq,
            pose: Pose2::new(q.x as f32, q.y as f32, yaw_of(o)),
            twist: None,
        });
    } else {
        let a: PoseArray = decode(t, k, data)?;
        let to = if t.topic == crate::topics::TRUTH_VINES {
            &mut truth.vines
        } else {
            &mut truth.posts
        };
        to.extend(a.poses.iter().map(|p| (p.position.x, p.position.y)));
    }
    Ok(())
}

/// One pass over `path`: the [`Index`] of `topics`.
pub fn index(path: &Path, topics: &Topics) -> Result<Index, BagError> {
    let mut ix = Index::default();
    let mut mono = Monotone(BTreeMap::new());
    let mut counts: BTreeMap<String, u64> = BTreeMap::new();
    let all = stream(path, &mut |seq, log_ns, t, data| {
        let k = {
            let c = counts.entry(t.topic.clone()).or_insert(0);
            *c += 1;
            *c - 1
        };
        let wanted = [
            &topics.colour,
            &topics.depth,
            &topics.info,
            &topics.tf_static,
            &topics.operator,
        ];
        let pose_topic = match &topics.pose {
            PoseInput::Odom(p) => p,
            PoseInput::Tf { topic, .. } => topic,
        };
        let truth = [
            crate::topics::TRUTH_POSE,
            crate::topics::TRUTH_VINES,
            crate::topics::TRUTH_POSTS,
        ];
        if truth.contains(&t.topic.as_str()) && t.encoding == "cdr" {
            return read_truth(&mut ix.truth, t, k, seq, data);
        }
        if !wanted.contains(&&t.topic) && &t.topic != pose_topic {
            return Ok(());
        }
        if t.encoding != "cdr" {
            return Err(input(format!(
                "{}: message encoding {:?} is not ROS 2's cdr",
                t.topic, t.encoding
            )));
        }
        if t.topic == topics.colour || t.topic == topics.depth {
            let compressed = match t.type_name.as_str() {
                "sensor_msgs/msg/Image" => false,
                "sensor_msgs/msg/CompressedImage" => true,
                other => {
                    return Err(input(format!(
                        "{}: type {other} is not sensor_msgs/msg/Image or CompressedImage",
                        t.topic
                    )));
                }
            };
            let h: Headed = decode(t, k, data)?;
            let ns = stamp(&h.header, t, k)?;
            mono.check(&t.topic, k, ns)?;
            let r = ImageRef {
                ns,
                seq,
                compressed,
                frame: h.header.frame_id,
            };
            if t.topic == topics.colour {
                ix.colour.push(r);
            } else {
                ix.depth.push(r);
            }
        } else if t.topic == topics.info {
            let ci: CameraInfo = decode(t, k, data)?;
            mono.check(&t.topic, k, stamp(&ci.header, t, k)?)?;
            ix.info.get_or_insert(ci);
        } else if t.topic == topics.tf_static {
            if t.type_name != "tf2_msgs/msg/TFMessage" {
                return Err(input(format!(
                    "{}: type {} is not tf2_msgs/msg/TFMessage",
                    t.topic, t.type_name
                )));
            }
            let tf: TfMessage = decode(t, k, data)?;
            ix.statics.extend(tf.transforms);
        } else if t.topic == topics.operator {
            let s: StringMsg = decode(t, k, data)?;
            match s.data.as_str() {
                "start" => ix.presses.push((log_ns, seq, Press::Start)),
                "estop" => ix.presses.push((log_ns, seq, Press::EStop)),
                _ => ix.unknown_presses += 1,
            }
        }
        match &topics.pose {
            PoseInput::Odom(p) if &t.topic == p => {
                let o: Odometry = decode(t, k, data)?;
                let ns = stamp(&o.header, t, k)?;
                mono.check(&t.topic, k, ns)?;
                let (p, tw) = (&o.pose.pose, &o.twist.twist);
                ix.push_pose(PoseSample {
                    ns,
                    seq,
                    pose: Pose2::new(
                        p.position.x as f32,
                        p.position.y as f32,
                        yaw_of(&p.orientation),
                    ),
                    twist: Some([tw.linear.x, tw.linear.y, tw.angular.z]),
                });
            }
            PoseInput::Tf {
                topic,
                parent,
                child,
            } if &t.topic == topic => {
                let tf: TfMessage = decode(t, k, data)?;
                for tr in tf
                    .transforms
                    .iter()
                    .filter(|tr| &tr.header.frame_id == parent && &tr.child_frame_id == child)
                {
                    let ns = stamp(&tr.header, t, k)?;
                    mono.check(&format!("{topic} {parent}→{child}"), k, ns)?;
                    let (p, q) = (&tr.transform.translation, &tr.transform.rotation);
                    ix.push_pose(PoseSample {
                        ns,
                        seq,
                        pose: Pose2::new(p.x as f32, p.y as f32, yaw_of(q)),
                        twist: None,
                    });
                }
            }
            _ => {}
        }
        Ok(())
    })?;
    ix.topics = all;
    Ok(ix)
}
