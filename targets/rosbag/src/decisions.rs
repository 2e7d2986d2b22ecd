//! What the navigator saw and decided, as an MCAP that Foxglove opens (`DIR/vinepilot.mcap`,
//! `docs/foxglove.md`), written with the official `foxglove` crate into a file (no server),
//! on a context of its own (no global state). Every message carries the recording's stamp.
//! Images are written at most at 5 Hz and scenes at 2 Hz ([`IMAGE_PERIOD_NS`],
//! [`SCENE_PERIOD_NS`]), so an hour's recording stays a file one can open.
//!
//! | topic | schema | what |
//! |---|---|---|
//! | `/tf` | `foxglove.FrameTransform` | `odom → base_link` at each pose, `base_link → camera` at each frame |
//! | `/vinepilot/scene` | `foxglove.SceneUpdate` | trunks (confirmed green, tentative grey, with their spread), the row line (blue), the goals (red), the path (white), and in a simulated run the true vines (brown) and posts (orange) |
//! | `/vinepilot/camera` | `foxglove.RawImage` | the colour image with the detections drawn |
//! | `/vinepilot/log` | `foxglove.Log` | each status the navigator sends: the state, the visit counts and the reason |

use foxglove::messages::{
    Color, CubePrimitive, CylinderPrimitive, FrameTransform, LinePrimitive, Log, Point3, Pose,
    Quaternion, RawImage, SceneEntity, SceneUpdate, Timestamp, Vector3, line_primitive, log,
};
use foxglove::{Channel, ChannelBuilder, Context, McapWriterHandle, PartialMetadata};
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use std::sync::Arc;
use vinepilot_core::geometry::Transform;
use vinepilot_core::mission::{StateId, Status};
use vinepilot_core::{Navigator, Pose2};
use vinepilot_vision::{Rgb, TrunkPoint};

/// Walked this far since the last point, the path gets a new one, metres.
const PATH_STEP_M: f32 = 0.1;
/// At most one camera image this often, nanoseconds (5 Hz: a review, not a video; a 640×480
/// raw image is 0.9 MB).
pub const IMAGE_PERIOD_NS: u64 = 200_000_000;
/// At most one scene this often, nanoseconds (2 Hz: each scene holds the whole path, every goal
/// and the trunk table).
pub const SCENE_PERIOD_NS: u64 = 500_000_000;

/// The Foxglove recording being written.
pub struct Decisions {
    _ctx: Arc<Context>,
    writer: Option<McapWriterHandle<BufWriter<File>>>,
    tf: Channel<FrameTransform>,
    scene: Channel<SceneUpdate>,
    image: Channel<RawImage>,
    log: Channel<Log>,
    path: Vec<(f32, f32)>,
    goals: Vec<Pose2>,
    last_image_ns: Option<u64>,
    last_scene_ns: Option<u64>,
    truth: Vec<(f64, f64, bool)>,
    /// Messages written.
    pub messages: u64,
}

fn stamp(ns: u64) -> Timestamp {
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

fn colour(r: f64, g: f64, b: f64, a: f64) -> Option<Color> {
    Some(Color { r, g, b, a })
}

/// A rotation by `yaw` radians about +z.
fn about_z(yaw: f64) -> Quaternion {
    Quaternion {
        x: 0.0,
        y: 0.0,
        z: (yaw / 2.0).sin(),
        w: (yaw / 2.0).cos(),
    }
}

fn at(x: f64, y: f64, z: f64, yaw: f64) -> Option<Pose> {
    Some(Pose {
        position: Some(Vector3 { x, y, z }),
        orientation: Some(about_z(yaw)),
    })
}

impl Decisions {
    /// A new recording at `path` (an existing file is replaced).
    pub fn create(path: &Path) -> Result<Self, String> {
        if path.exists() {
            std::fs::remove_file(path)
                .map_err(|e| format!("cannot replace {}: {e}", path.display()))?;
        }
        let ctx = Context::new();
        let writer = ctx
            .mcap_writer()
            .create_new_buffered_file(path)
            .map_err(|e| format!("cannot create {}: {e}", path.display()))?;
        Ok(Self {
            tf: ChannelBuilder::new("/tf").context(&ctx).build(),
            scene: ChannelBuilder::new("/vinepilot/scene")
                .context(&ctx)
                .build(),
            image: ChannelBuilder::new("/vinepilot/camera")
                .context(&ctx)
                .build(),
            log: ChannelBuilder::new("/vinepilot/log").context(&ctx).build(),
            _ctx: ctx,
            writer: Some(writer),
            path: Vec::new(),
            goals: Vec::new(),
            last_image_ns: None,
            last_scene_ns: None,
            truth: Vec::new(),
            messages: 0,
        })
    }

    /// The true vines and posts of a simulated run (`(x, y, is_post)`, metres in `odom` at the
    /// start), drawn apart from what the navigator found.
    pub fn set_truth(&mut self, truth: Vec<(f64, f64, bool)>) {
        self.truth = truth;
    }

    fn transform(&mut self, ns: u64, parent: &str, child: &str, xyz: [f64; 3], q: Quaternion) {
        let m = FrameTransform {
            timestamp: Some(stamp(ns)),
            parent_frame_id: parent.into(),
            child_frame_id: child.into(),
            translation: Some(Vector3 {
                x: xyz[0],
                y: xyz[1],
                z: xyz[2],
            }),
            rotation: Some(q),
        };
        self.tf
            .log_with_meta(&m, PartialMetadata::with_log_time(ns));
        self.messages += 1;
    }

    /// The navigator was fed the pose `odom` at `ns`.
    pub fn pose(&mut self, ns: u64, odom: Pose2) {
        let q = about_z(odom.yaw.into());
        self.transform(
            ns,
            "odom",
            "base_link",
            [odom.x.into(), odom.y.into(), 0.0],
            q,
        );
        if self
            .path
            .last()
            .is_none_or(|&(x, y)| (x - odom.x).hypot(y - odom.y) >= PATH_STEP_M)
        {
            self.path.push((odom.x, odom.y));
        }
    }

    /// The navigator's status `s`, sent at `ns`: a `Log` (a warning for `EStopped` and
    /// `Degraded`).
    pub fn status(&mut self, ns: u64, s: &Status) {
        let level = match s.state {
            StateId::EStopped | StateId::Degraded => log::Level::Warning,
            _ => log::Level::Info,
        };
        let mut message = format!(
            "state {}: {} visited, {} skipped, {} pending",
            s.state.name(),
            s.visited,
            s.skipped,
            s.pending
        );
        if let Some(r) = s.reason {
            message.push_str(&format!(" ({})", vinepilot_sim::describe(r)));
        }
        let m = Log {
            timestamp: Some(stamp(ns)),
            level: level as i32,
            message,
            name: "vinepilot".into(),
            file: String::new(),
            line: 0,
        };
        self.log
            .log_with_meta(&m, PartialMetadata::with_log_time(ns));
        self.messages += 1;
    }

    /// A goal the navigator sent (drawn until the end).
    pub fn goal(&mut self, pose: Pose2) {
        self.goals.push(pose);
    }

    /// A camera frame at `ns` seen through `mount`: the image with `trunks`
    /// drawn, and the scene as the navigator holds it after the frame.
    pub fn frame(
        &mut self,
        ns: u64,
        mount: &Transform,
        rgb: &Rgb<'_>,
        trunks: &[TrunkPoint],
        nav: &Navigator,
    ) {
        let [x, y, z] = mount.translation();
        let [qx, qy, qz, qw] = mount.quaternion();
        self.transform(
            ns,
            "base_link",
            "camera",
            [x.into(), y.into(), z.into()],
            Quaternion {
                x: qx.into(),
                y: qy.into(),
                z: qz.into(),
                w: qw.into(),
            },
        );
        if self.last_image_ns.is_none_or(|t| ns >= t + IMAGE_PERIOD_NS) {
            self.last_image_ns = Some(ns);
            let mut data = rgb.data.to_vec();
            for t in trunks {
                draw_box(&mut data, rgb.width, rgb.height, t.bbox, [40, 255, 40]);
            }
            let img = RawImage {
                timestamp: Some(stamp(ns)),
                frame_id: "camera".into(),
                width: rgb.width,
                height: rgb.height,
                encoding: "rgb8".into(),
                step: rgb.width * 3,
                data: foxglove::bytes::Bytes::from(data),
            };
            self.image
                .log_with_meta(&img, PartialMetadata::with_log_time(ns));
            self.messages += 1;
        }
        if self.last_scene_ns.is_none_or(|t| ns >= t + SCENE_PERIOD_NS) {
            self.last_scene_ns = Some(ns);
            let scene = SceneUpdate {
                deletions: Vec::new(),
                entities: self.entities(ns, nav),
            };
            self.scene
                .log_with_meta(&scene, PartialMetadata::with_log_time(ns));
            self.messages += 1;
        }
    }

    fn entities(&self, ns: u64, nav: &Navigator) -> Vec<SceneEntity> {
        let entity = |id: &str| SceneEntity {
            timestamp: Some(stamp(ns)),
            frame_id: "odom".into(),
            id: id.into(),
            ..SceneEntity::default()
        };
        let c = nav.correction();
        let mut trunks = entity("trunks");
        for t in nav.table().iter() {
            let p = c.to_odom(t.position());
            let (px, py) = (f64::from(p.x), f64::from(p.y));
            let (col, d) = if t.is_confirmed() {
                (colour(0.1, 0.8, 0.2, 1.0), 0.1)
            } else {
                (colour(0.6, 0.6, 0.6, 0.7), 0.06)
            };
            trunks.cylinders.push(CylinderPrimitive {
                pose: at(px, py, 0.5, 0.0),
                size: Some(Vector3 { x: d, y: d, z: 1.0 }),
                bottom_scale: 1.0,
                top_scale: 1.0,
                color: col,
            });
            let s = (2.0 * f64::from(t.spread_m())).max(0.02);
            trunks.cylinders.push(CylinderPrimitive {
                pose: at(px, py, 0.01, 0.0),
                size: Some(Vector3 {
                    x: s,
                    y: s,
                    z: 0.02,
                }),
                bottom_scale: 1.0,
                top_scale: 1.0,
                color: colour(0.1, 0.8, 0.2, 0.25),
            });
        }
        let mut row = entity("row");
        if let Some(r) = nav.row() {
            let o = c.to_odom(r.primary.origin);
            let (dx, dy) = (f64::from(r.primary.dir.0), f64::from(r.primary.dir.1));
            let (ox, oy) = (f64::from(o.x), f64::from(o.y));
            row.lines.push(line(
                vec![
                    (ox - 20.0 * dx, oy - 20.0 * dy),
                    (ox + 20.0 * dx, oy + 20.0 * dy),
                ],
                colour(0.2, 0.4, 1.0, 1.0),
            ));
        }
        let mut goals = entity("goals");
        for g in &self.goals {
            goals.cubes.push(CubePrimitive {
                pose: at(g.x.into(), g.y.into(), 0.05, g.yaw.into()),
                size: Some(Vector3 {
                    x: 0.3,
                    y: 0.1,
                    z: 0.1,
                }),
                color: colour(0.95, 0.15, 0.15, 0.9),
            });
        }
        let mut path = entity("path");
        let pts: Vec<(f64, f64)> = self
            .path
            .iter()
            .map(|&(x, y)| (x.into(), y.into()))
            .collect();
        if pts.len() >= 2 {
            path.lines.push(line(pts, colour(0.9, 0.9, 0.9, 1.0)));
        }
        let mut out = vec![trunks, row, goals, path];
        if !self.truth.is_empty() {
            let mut truth = entity("ground_truth");
            for &(x, y, post) in &self.truth {
                truth.cubes.push(CubePrimitive {
                    pose: at(x, y, 0.0, 0.0),
                    size: Some(Vector3 {
                        x: 0.12,
                        y: 0.12,
                        z: 0.04,
                    }),
                    color: if post {
                        colour(1.0, 0.5, 0.1, 0.8)
                    } else {
                        colour(0.6, 0.3, 0.1, 0.8)
                    },
                });
            }
            out.push(truth);
        }
        out
    }

    /// Ends the file.
    pub fn finish(mut self) -> Result<(), String> {
        match self.writer.take() {
            Some(w) => w
                .close()
                .map(|_| ())
                .map_err(|e| format!("cannot finish the Foxglove MCAP: {e}")),
            None => Ok(()),
        }
    }
}

fn line(points: Vec<(f64, f64)>, color: Option<Color>) -> LinePrimitive {
    LinePrimitive {
        r#type: line_primitive::Type::LineStrip as i32,
        pose: at(0.0, 0.0, 0.02, 0.0),
        thickness: 0.03,
        scale_invariant: false,
        points: points
            .into_iter()
            .map(|(x, y)| Point3 { x, y, z: 0.0 })
            .collect(),
        color,
        colors: Vec::new(),
        indices: Vec::new(),
    }
}

/// Draws the outline of `bbox` (`[x0, y0, x1, y1]`, pixels, clamped to the image) into an
/// RGB image `w` × `h`.
fn draw_box(data: &mut [u8], w: u32, h: u32, bbox: [u32; 4], c: [u8; 3]) {
    let (w, h) = (w as usize, h as usize);
    if w == 0 || h == 0 {
        return;
    }
    let [x0, y0, x1, y1] = bbox.map(|v| v as usize);
    let (x1, y1) = (x1.min(w - 1), y1.min(h - 1));
    let (x0, y0) = (x0.min(x1), y0.min(y1));
    let mut put = |x: usize, y: usize| {
        let i = (y * w + x) * 3;
        if let Some(px) = data.get_mut(i..i + 3) {
            px.copy_from_slice(&c);
        }
    };
    for x in x0..=x1 {
        put(x, y0);
        put(x, y1);
    }
    for y in y0..=y1 {
        put(x0, y);
        put(x1, y);
    }
}
