//! Reading a rosbag2 MCAP: the topics it holds (`vinepilot bag --list`) and, in one streaming
//! pass, the [`Index`] of what the navigator will be fed: every pose (odometry or TF), the
//! operator's presses, the camera info, the camera's mount from the static TF, and where each
//! colour and depth image is (its stamp and size; the pixels are read in a second pass,
//! [`crate::replay`]). Memory grows with the number of messages, not with the images.
//!
//! This module reads; the types it fills ([`Index`], [`Topics`], [`BagError`] and the others)
//! are defined in [`crate::index`] and re-exported here.

use crate::cdr;
use crate::index::input;
pub use crate::index::{
    BagError, ImageRef, Index, PoseInput, PoseSample, TopicInfo, Topics, Truth,
};
use crate::msgs::yaw_of;
use crate::msgs::{CameraInfo, Header, Odometry, StringMsg, TfMessage};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufReader;
use std::path::Path;
use vinepilot_core::Pose2;
use vinepilot_sim::Press;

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
