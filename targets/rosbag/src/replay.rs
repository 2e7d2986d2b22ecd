//! `vinepilot bag`: the navigator run on a recording, fed as the simulator feeds it (DESIGN.md,
//! "Data flow for one camera frame"). Every pose is a `Pose` event; every colour image, paired
//! with the depth image nearest in stamp, goes through the trunk detector (paper step 1) and
//! becomes an `Observations` event in `odom`, through the camera's mount and the pose
//! interpolated at its stamp; the operator's presses are `Start` and `EStop` (without them,
//! `Start` follows the first pose). Time is the stamps, from the first pose on.
//!
//! Nothing walks to the goals in a recording, so their outcome is judged from it
//! ([`Arrival`]), and a task takes `task_s` (the arm's stand-in). As in the simulator, a goal or
//! task is judged from the first pose after the command that began it, once per stamp that
//! carries a pose, goal before task: a recording of a simulated trial (`sim --bag`) then gives
//! the trial's own events, and so its command stream, byte for byte.

use crate::decisions::Decisions;
use crate::feed::Feed;
pub use crate::feed::{Arrival, Options, REST_MPS, REST_RPS};
use crate::images::{self, Colour, Depth};
use crate::index::{BagError, Index, PoseInput, PoseSample, input};
use crate::msgs::{CompressedImage, Image};
use crate::read;
use crate::report::BagReport;
use crate::summary::Outcome;
use crate::tf::{self, NoPose};
use std::collections::HashMap;
use std::path::Path;
use vinepilot_core::camera::Intrinsics;
use vinepilot_core::depth::DepthImage;
use vinepilot_core::geometry::Transform;
use vinepilot_core::mission::Event;
use vinepilot_core::observation::CameraPose;
use vinepilot_core::{Instant, Navigator};
use vinepilot_sim::camera::FRAME_CAPACITY;
use vinepilot_sim::{EventSink, Press};
use vinepilot_vision::{Rgb, TrunkDetector};

/// Colour and depth images read ahead of the one being fed before the read gives up (a bag
/// whose images are far out of stamp order in the file).
pub const MAX_PENDING_IMAGES: usize = 256;
/// The same limit in bytes of the images held.
pub const MAX_PENDING_BYTES: usize = 1 << 30;

/// One thing to feed, at a stamp.
#[derive(Clone, Copy, Debug)]
enum Item {
    Pose(usize),
    Press(Press),
    Frame(usize, usize),
}

/// The recording's image payloads, read in file order as they are wanted.
struct Payloads {
    reader: mcap::io::MessageReader<std::io::BufReader<std::fs::File>>,
    next: u64,
    /// Payloads read ahead, with the uses left.
    held: HashMap<u64, (Vec<u8>, u32)>,
    /// Bytes held.
    bytes: usize,
    uses: HashMap<u64, u32>,
}

impl Payloads {
    fn take(&mut self, seq: u64) -> Result<Vec<u8>, BagError> {
        while !self.held.contains_key(&seq) {
            let m = self
                .reader
                .next()
                .ok_or_else(|| input("the bag ended before an indexed image (was it changed?)"))?
                .map_err(|e| input(format!("not a readable MCAP: {e}")))?;
            if let Some(&n) = self.uses.get(&self.next) {
                self.bytes += m.data.len();
                self.held.insert(self.next, (m.data.into_owned(), n));
                if self.held.len() > MAX_PENDING_IMAGES || self.bytes > MAX_PENDING_BYTES {
                    return Err(input(format!(
                        "the bag's images are too far out of stamp order in the file: more than {MAX_PENDING_IMAGES} images or {} MiB read ahead of the one due",
                        MAX_PENDING_BYTES >> 20
                    )));
                }
            }
            self.next += 1;
        }
        let (data, left) = self.held.get_mut(&seq).ok_or_else(|| input("image lost"))?;
        *left = left.saturating_sub(1);
        if *left == 0 {
            let data = self.held.remove(&seq).map(|h| h.0).unwrap_or_default();
            self.bytes = self.bytes.saturating_sub(data.len());
            return Ok(data);
        }
        Ok(data.clone())
    }
}

fn decode_colour(data: &[u8], compressed: bool) -> Result<Colour, String> {
    if compressed {
        images::compressed_colour(&crate::cdr::decode::<CompressedImage>(data)?)
    } else {
        images::colour(&crate::cdr::decode::<Image>(data)?)
    }
}

fn decode_depth(data: &[u8], compressed: bool) -> Result<Depth, String> {
    if compressed {
        images::compressed_depth(&crate::cdr::decode::<CompressedImage>(data)?)
    } else {
        images::depth(&crate::cdr::decode::<Image>(data)?)
    }
}

/// The events to feed, in stamp order (file order within a stamp), and the frames skipped.
/// Time starts at the first pose (`t0`): a frame before it is skipped and counted; a press
/// before it (presses are timed by their log time, a `std_msgs/String` has no header) is
/// made at `t0`.
fn schedule(ix: &Index, o: &Options, t0: u64, out: &mut Outcome) -> Vec<(u64, u64, Item)> {
    let mut items: Vec<(u64, u64, Item)> = Vec::new();
    items.extend(
        ix.poses
            .iter()
            .enumerate()
            .map(|(i, p)| (p.ns, p.seq, Item::Pose(i))),
    );
    if ix.presses.is_empty()
        && let Some(p) = ix.poses.first()
    {
        items.push((p.ns, p.seq, Item::Press(Press::Start)));
    }
    items.extend(
        ix.presses
            .iter()
            .map(|&(ns, seq, p)| (ns.max(t0), seq, Item::Press(p))),
    );
    for (ci, c) in ix.colour.iter().enumerate() {
        let j = ix.depth.partition_point(|d| d.ns < c.ns);
        let near = [j.checked_sub(1), Some(j)]
            .into_iter()
            .flatten()
            .filter_map(|k| ix.depth.get(k).map(|d| (k, d.ns.abs_diff(c.ns))))
            .min_by_key(|&(_, dt)| dt);
        match near {
            _ if c.ns < t0 => out.skip(c.ns, "before the first pose"),
            Some((k, dt)) if dt <= o.pair_tolerance_ns => {
                items.push((c.ns, c.seq, Item::Frame(ci, k)))
            }
            _ => out.skip(c.ns, "no depth image within the pairing tolerance"),
        }
    }
    items.sort_by_key(|&(ns, seq, _)| (ns, seq));
    items
}

/// Runs the navigator on the bag at `path`, recording its events into `rec` and its view into
/// `view`; `progress(done, total)` after each frame.
pub fn run<'r>(
    path: &Path,
    o: &Options,
    detector: &mut dyn TrunkDetector,
    rec: Option<&'r mut dyn EventSink>,
    view: Option<&'r mut Decisions>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<BagReport, BagError> {
    let ix = read::index(path, &o.topics)?;
    let have = |t: &str| ix.topics.iter().any(|i| i.topic == t);
    let pose_topic = match &o.topics.pose {
        PoseInput::Odom(t) | PoseInput::Tf { topic: t, .. } => t.clone(),
    };
    for (what, t) in [
        ("colour", &o.topics.colour),
        ("depth", &o.topics.depth),
        ("pose", &pose_topic),
    ] {
        if !have(t) {
            let list: Vec<String> = ix
                .topics
                .iter()
                .map(|i| format!("{} ({})", i.topic, i.type_name))
                .collect();
            return Err(input(format!(
                "no {what} topic {t} in the bag; it holds: {}",
                list.join(", ")
            )));
        }
    }
    let info = ix.info.as_ref().ok_or_else(|| {
        input(format!(
            "the bag has images but no sensor_msgs/CameraInfo on {}",
            o.topics.info
        ))
    })?;
    let [fx, _, cx, _, fy, cy, ..] = info.k;
    let cam = Intrinsics::new(
        fx as f32,
        fy as f32,
        cx as f32,
        cy as f32,
        info.width,
        info.height,
    )
    .map_err(|e| {
        input(format!(
            "{}: the camera info's K is unusable ({e}): fx {fx}, fy {fy}",
            o.topics.info
        ))
    })?;
    let frame = if info.header.frame_id.is_empty() {
        ix.colour
            .first()
            .map(|c| c.frame.clone())
            .unwrap_or_default()
    } else {
        info.header.frame_id.clone()
    };
    let mount: Transform = tf::mount(&ix.statics, &o.topics.base_frame, &frame)?;
    let t0 = ix
        .poses
        .first()
        .map(|p| p.ns)
        .ok_or_else(|| input(format!("no pose on {pose_topic}")))?;
    let mut out = Outcome::new(&ix, info, t0);
    let items = schedule(&ix, o, t0, &mut out);
    let frames_total = items
        .iter()
        .filter(|i| matches!(i.2, Item::Frame(..)))
        .count() as u64;
    let mut uses = HashMap::new();
    for &(_, _, it) in &items {
        if let Item::Frame(c, d) = it {
            *uses.entry(ix.colour[c].seq).or_insert(0) += 1;
            *uses.entry(ix.depth[d].seq).or_insert(0) += 1;
        }
    }
    let mut payloads = Payloads {
        reader: read::open(path)?,
        next: 0,
        held: HashMap::new(),
        bytes: 0,
        uses,
    };
    let nav = Navigator::new(o.config).map_err(|e| input(format!("invalid configuration: {e}")))?;
    let mut f = Feed {
        nav,
        rec,
        view,
        t0,
        goal: None,
        task: None,
        task_at: None,
        out,
    };
    let mut k = 0;
    let mut last_pose: Option<usize> = None;
    let mut done = 0u64;
    while k < items.len() {
        let ns = items[k].0;
        let t_us = (ns.saturating_sub(t0)) / 1000;
        let mut posed = None;
        while k < items.len() && items[k].0 == ns {
            let it = items[k].2;
            k += 1;
            match it {
                Item::Pose(i) => {
                    let p = ix.poses[i];
                    f.feed(t_us, &Event::Pose(p.pose));
                    f.out.pose(p.pose);
                    if let Some(v) = f.view.as_deref_mut() {
                        v.pose(ns, p.pose);
                    }
                    posed = Some(i);
                }
                Item::Press(Press::Start) => f.feed(t_us, &Event::Start),
                Item::Press(Press::EStop) => f.feed(t_us, &Event::EStop),
                Item::Frame(c, d) => {
                    let (cr, dr) = (&ix.colour[c], &ix.depth[d]);
                    let colour =
                        decode_colour(&payloads.take(cr.seq)?, cr.compressed).map_err(|e| {
                            input(format!(
                                "{} at {:.6} s: {e}",
                                o.topics.colour,
                                ns as f64 / 1e9
                            ))
                        })?;
                    let depth =
                        decode_depth(&payloads.take(dr.seq)?, dr.compressed).map_err(|e| {
                            input(format!(
                                "{} at {:.6} s: {e}",
                                o.topics.depth,
                                dr.ns as f64 / 1e9
                            ))
                        })?;
                    if (colour.width, colour.height) != (depth.width, depth.height) {
                        return Err(input(format!(
                            "colour {}×{} and depth {}×{} differ in size: the depth is not registered to the colour (record {} from the camera's aligned depth)",
                            colour.width, colour.height, depth.width, depth.height, o.topics.depth
                        )));
                    }
                    if (colour.width, colour.height) != (cam.width(), cam.height()) {
                        return Err(input(format!(
                            "colour {}×{} but the camera info says {}×{}",
                            colour.width,
                            colour.height,
                            cam.width(),
                            cam.height()
                        )));
                    }
                    frame_event(
                        &mut f,
                        (ns, t_us),
                        &colour,
                        &depth,
                        (&cam, &mount),
                        (&ix.poses, detector, o),
                    )?;
                    done += 1;
                    progress(done, frames_total);
                }
            }
        }
        if let Some(i) = posed {
            let prev = last_pose.map(|j| &ix.poses[j]);
            f.progress(t_us, &ix.poses[i], prev, o);
            last_pose = Some(i);
        }
    }
    let Feed { nav, out, .. } = f;
    Ok(out.finish(&nav, &o.topics, &mount, &ix))
}

/// One paired frame: detect, map into `odom`, feed, show.
#[allow(clippy::too_many_arguments)]
fn frame_event(
    f: &mut Feed<'_>,
    (ns, t_us): (u64, u64),
    colour: &Colour,
    depth: &Depth,
    (cam, mount): (&Intrinsics, &Transform),
    (poses, detector, o): (&[PoseSample], &mut dyn TrunkDetector, &Options),
) -> Result<(), BagError> {
    let odom = match tf::pose_at(poses, ns) {
        Ok(p) => p,
        Err(NoPose::Outside) => {
            f.out.skip(ns, "outside the recorded poses");
            return Ok(());
        }
        Err(NoPose::Gap) => {
            f.out.skip(ns, "in a gap of the recorded poses");
            return Ok(());
        }
    };
    let (Ok(d), Ok(cam_pose)) = (
        DepthImage::metres(&depth.metres, depth.width, depth.height),
        CameraPose::new(mount, odom),
    ) else {
        f.out.skip(ns, "depth or pose unusable");
        return Ok(());
    };
    let rgb = Rgb {
        width: colour.width,
        height: colour.height,
        data: &colour.rgb,
    };
    let t = Instant::from_micros(t_us);
    let (found, unmeasured, depth_ok) = match detector.detect(&rgb, &d, cam, &o.config.depth) {
        Ok(found) => (found.trunks, found.unmeasured, true),
        Err(e) => {
            // Fed as a frame without depth (the navigator's sensor failsafe sees it), counted
            // and its first error kept.
            f.out.detector_failed(&e);
            (Vec::new(), Default::default(), false)
        }
    };
    let mut kept = vinepilot_sim::rendered::to_observations(&found, &cam_pose, t, o.trunk_range_m);
    f.out.frame(found.len(), &kept, unmeasured);
    if kept.observations.len() > FRAME_CAPACITY {
        f.out.overflowed += (kept.observations.len() - FRAME_CAPACITY) as u64;
        kept.observations.truncate(FRAME_CAPACITY);
    }
    f.feed(
        t_us,
        &Event::Observations {
            batch: &kept.observations,
            depth_ok,
        },
    );
    if let Some(v) = f.view.as_deref_mut() {
        v.frame(ns, mount, &rgb, &found, &f.nav);
    }
    Ok(())
}
