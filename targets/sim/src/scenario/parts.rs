//! The parts of a scenario file: the robot, the vineyard and its objects, the camera and
//! detector, the task, and the odometry drift (`docs/scenarios.md` has every field's unit and
//! default); and the camera keys that only one of the two detectors reads
//! ([`unread_camera_key`]).
//!
//! A scenario that sets a camera key for the detector that would ignore it is refused, so that
//! a file never says more than what runs. The oracle turns the truth into detections with its
//! own error knobs (`miss_prob`, `post_detect_prob`, `false_positives_per_frame`,
//! `depth_bias_m`); the `render` detector draws the world (`render_width_px`, `render_style`),
//! runs the real segmenter, which makes its own errors, and drops trunks past
//! `trunk_range_m`. Every `[camera]` field has a default, so the parsed [`Camera`] cannot tell
//! a key that was set from one that was not: the check reads the keys from the TOML itself.
//! No paper step: this is the simulator's set-up.

use super::check::bend;
use super::limits::{self, probability, render_width};
use serde::{Deserialize, Serialize};

/// Which robot the scenario simulates (`docs/scenarios.md`, "Robots").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum RobotKind {
    /// Unitree Aliengo: 0.61 m long, RealSense D435-like camera.
    Aliengo,
    /// IIT HyQReal: 1.3 m long, ZED-like camera.
    Hyqreal,
}

/// What the row is made of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ObjectKind {
    /// A grapevine trunk (or a potted vine).
    Vine,
    /// A red ball standing in for a vine (the paper's lab set-up).
    Ball,
    /// A trellis post: looks like a trunk, is not one.
    Post,
}

/// One explicitly placed object.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Object {
    /// x in the world frame, metres (within ±10 km).
    #[serde(deserialize_with = "limits::coordinate")]
    pub x_m: f64,
    /// y in the world frame, metres (within ±10 km).
    #[serde(deserialize_with = "limits::coordinate")]
    pub y_m: f64,
    /// What it is.
    pub kind: ObjectKind,
}

/// The vineyard.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct World {
    /// What the rows are made of: `vine` or `ball`.
    pub kind: ObjectKind,
    /// Generate the rows on both sides of each aisle (false: only the rows the robot visits,
    /// as in the paper's lab test).
    pub both_sides: bool,
    /// Aisles the robot walks, one after the other (2 = reach the end, turn into the next).
    #[serde(deserialize_with = "limits::aisles")]
    pub aisles: u32,
    /// Vines (or balls) in each row.
    #[serde(deserialize_with = "limits::vines")]
    pub vines_per_row: u32,
    /// Distance between vines along a row, metres.
    #[serde(deserialize_with = "limits::spacing")]
    pub spacing_m: f64,
    /// Distance between neighbouring rows (the aisle width), metres.
    #[serde(deserialize_with = "limits::row_spacing")]
    pub row_spacing_m: f64,
    /// Random displacement of each vine from its nominal place (uniform ±), metres.
    #[serde(deserialize_with = "limits::jitter")]
    pub jitter_m: f64,
    /// Probability that a vine is missing from its place, 0–1.
    #[serde(deserialize_with = "probability")]
    pub missing: f64,
    /// A trellis post after every this many vines (0 = no posts).
    #[serde(deserialize_with = "limits::posts_every")]
    pub posts_every: u32,
    /// How much a row turns over its length, radians (0 = straight; |bend| < 1).
    #[serde(deserialize_with = "bend")]
    pub bend_rad: f64,
    /// Explicit objects; when given, no rows are generated.
    #[serde(deserialize_with = "objects")]
    pub objects: Vec<Object>,
}

impl Default for World {
    fn default() -> Self {
        Self {
            kind: ObjectKind::Vine,
            both_sides: true,
            aisles: 1,
            vines_per_row: 20,
            spacing_m: 0.8,
            row_spacing_m: 2.5,
            jitter_m: 0.03,
            missing: 0.0,
            posts_every: 0,
            bend_rad: 0.0,
            objects: Vec::new(),
        }
    }
}

/// Which detector turns the camera's view into trunk observations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum DetectorKind {
    /// Projects the true objects and synthesises a depth patch per detection (fast; detection
    /// errors drawn from `miss_prob`, `post_detect_prob`, `false_positives_per_frame`).
    #[default]
    Oracle,
    /// Renders RGB and depth images and runs the shipped trunk segmenter on them (the whole
    /// chain from pixels; the oracle's detection-error knobs are not used).
    Render,
}

/// How the `render` detector's world looks (`docs/scenarios.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum RenderStyle {
    /// The lab's vineyard: straight leaning trunks, the two lab post kinds, a sparse leaf
    /// ellipsoid over each vine.
    #[default]
    Lab,
    /// The field scenes' trunks and posts (`render-scenes --kind field`): gnarled trunks
    /// (gnarl 0.6), cordons and canes, and posts of wood, concrete and steel, 36–130 mm wide;
    /// no summer canopy, so that trunks stay in view as in the lab style.
    Field,
}

impl RenderStyle {
    /// True for the default (kept out of serialised scenarios, so they read as before).
    pub fn is_lab(&self) -> bool {
        *self == RenderStyle::Lab
    }
}

/// The camera and trunk detector.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct Camera {
    /// The detector: `oracle` (default) or `render`.
    pub detector: DetectorKind,
    /// Width of the rendered images (`render` detector), pixels; the height keeps the robot
    /// camera's aspect. 64–1280.
    #[serde(deserialize_with = "render_width")]
    pub render_width_px: u32,
    /// `render` detector: trunks found farther than this are dropped, metres. At the model's 192 px a
    /// trunk beyond about 4.5 m is 2 px wide, and the trunks further along the row merge into one
    /// blob whose depth lands between them.
    #[serde(deserialize_with = "limits::trunk_range")]
    pub trunk_range_m: f64,
    /// Farthest distance a trunk is detected at, metres.
    #[serde(deserialize_with = "limits::trunk_range")]
    pub range_m: f64,
    /// Detector frames per second (a Mask R-CNN-class segmenter on the robot runs at a few Hz).
    #[serde(deserialize_with = "limits::frame_hz")]
    pub frame_hz: f64,
    /// Per-pixel depth noise at 1 m, metres; grows with the square of the range (stereo).
    #[serde(deserialize_with = "limits::depth_error")]
    pub depth_noise_m: f64,
    /// Per-detection depth bias at 1 m (the same for all pixels of a trunk), metres; grows
    /// with the square of the range.
    #[serde(deserialize_with = "limits::depth_error")]
    pub depth_bias_m: f64,
    /// Fraction of a trunk's depth pixels that are holes (no return), 0–1.
    #[serde(deserialize_with = "probability")]
    pub hole_fraction: f64,
    /// Probability that a visible trunk is not detected in a frame, 0–1.
    #[serde(deserialize_with = "probability")]
    pub miss_prob: f64,
    /// Probability that a visible post is detected as a trunk in a frame, 0–1.
    #[serde(deserialize_with = "probability")]
    pub post_detect_prob: f64,
    /// Background false detections per frame (mean), at random places in view.
    #[serde(deserialize_with = "limits::per_frame")]
    pub false_positives_per_frame: f64,
    /// `render` detector: how the rendered world looks, `lab` (default) or `field`.
    #[serde(skip_serializing_if = "RenderStyle::is_lab")]
    pub render_style: RenderStyle,
    /// Fog visibility, metres (0 = clear). The oracle sees a trunk at range z with probability
    /// exp(−z / visibility); the renderer fades colours by exp(−d / visibility) and loses depth
    /// returns with it.
    #[serde(deserialize_with = "limits::fog")]
    pub fog_visibility_m: f64,
}

impl Default for Camera {
    fn default() -> Self {
        Self {
            detector: DetectorKind::Oracle,
            render_width_px: 256,
            trunk_range_m: 4.5,
            range_m: 6.0,
            frame_hz: 5.0,
            depth_noise_m: 0.005,
            depth_bias_m: 0.003,
            hole_fraction: 0.1,
            miss_prob: 0.1,
            post_detect_prob: 0.5,
            false_positives_per_frame: 0.1,
            render_style: RenderStyle::Lab,
            fog_visibility_m: 0.0,
        }
    }
}

/// The task done at every vine.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct Task {
    /// How long the task takes, seconds.
    #[serde(deserialize_with = "limits::task_s")]
    pub duration_s: f64,
}

impl Default for Task {
    fn default() -> Self {
        Self { duration_s: 2.0 }
    }
}

/// Odometry drift that overrides the robot model's (`docs/scenarios.md`, "Robots"). Each
/// trial draws its own heading bias and scale error from these standard deviations.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct Odometry {
    /// Standard deviation of the per-trial heading bias, radians per metre walked (the
    /// model's when absent).
    #[serde(
        deserialize_with = "limits::heading_drift",
        skip_serializing_if = "Option::is_none"
    )]
    pub heading_drift_rad_per_m: Option<f64>,
    /// Standard deviation of the per-trial scale error, a fraction (0.01 = 1 %; the model's
    /// when absent).
    #[serde(
        deserialize_with = "limits::scale_drift",
        skip_serializing_if = "Option::is_none"
    )]
    pub scale_drift: Option<f64>,
}

fn objects<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<Object>, D::Error> {
    limits::bounded(d, limits::MAX_OBJECTS, "objects")
}

/// `[camera]` keys read only by the `oracle` detector.
pub(super) const ORACLE_ONLY: &[&str] = &[
    "miss_prob",
    "post_detect_prob",
    "false_positives_per_frame",
    "depth_bias_m",
];

/// `[camera]` keys read only by the `render` detector.
pub(super) const RENDER_ONLY: &[&str] = &["render_width_px", "trunk_range_m", "render_style"];

/// The first `[camera]` key of `text` that `detector` does not read, with the one-line
/// message that refuses it; `None` if there is none (or the text is not TOML, which the
/// caller has already reported).
pub(super) fn unread_camera_key(
    text: &str,
    detector: DetectorKind,
) -> Option<(&'static str, String)> {
    let table = text.parse::<toml::Table>().ok()?;
    let camera = table.get("camera")?.as_table()?;
    let (unread, reads, other) = match detector {
        DetectorKind::Oracle => (RENDER_ONLY, "render", "oracle"),
        DetectorKind::Render => (ORACLE_ONLY, "oracle", "render"),
    };
    let key = unread.iter().find(|k| camera.contains_key(**k))?;
    Some((
        key,
        format!(
            "{key} is read only by the `{reads}` detector (this one is `{other}`): drop it or set detector = \"{reads}\""
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario(camera: &str) -> String {
        format!("schema = 1\nname = \"x\"\nrobot = \"hyqreal\"\n[camera]\n{camera}")
    }

    #[test]
    fn each_detector_refuses_the_other_ones_keys_and_takes_its_own() {
        for key in ORACLE_ONLY {
            let oracle = scenario(&format!("{key} = 0.2\n"));
            assert_eq!(unread_camera_key(&oracle, DetectorKind::Oracle), None);
            let (k, m) = unread_camera_key(&oracle, DetectorKind::Render).expect(key);
            assert_eq!(k, *key);
            assert!(m.starts_with(&format!("{key} is read only by the `oracle` detector")));
            assert!(m.ends_with("set detector = \"oracle\""), "{m}");
        }
        for (key, value) in RENDER_ONLY.iter().zip(["192", "4", "\"lab\""]) {
            let render = scenario(&format!("{key} = {value}\n"));
            assert_eq!(unread_camera_key(&render, DetectorKind::Render), None);
            let (k, m) = unread_camera_key(&render, DetectorKind::Oracle).expect(key);
            assert_eq!(k, *key);
            assert!(m.contains("(this one is `oracle`)"), "{m}");
        }
        // Keys both read, and no camera table at all, are never refused.
        for both in [
            "range_m = 5",
            "frame_hz = 2",
            "depth_noise_m = 0.01",
            "hole_fraction = 0.2",
        ] {
            for d in [DetectorKind::Oracle, DetectorKind::Render] {
                assert_eq!(unread_camera_key(&scenario(both), d), None, "{both}");
            }
        }
        assert_eq!(
            unread_camera_key("schema = 1\n", DetectorKind::Render),
            None
        );
    }

    #[test]
    fn dotted_and_inline_camera_keys_are_read_too() {
        let dotted = "schema = 1\ncamera.miss_prob = 0.2\n";
        assert_eq!(
            unread_camera_key(dotted, DetectorKind::Render).map(|k| k.0),
            Some("miss_prob")
        );
        let inline = "schema = 1\ncamera = { render_width_px = 128 }\n";
        assert_eq!(
            unread_camera_key(inline, DetectorKind::Oracle).map(|k| k.0),
            Some("render_width_px")
        );
    }
}
