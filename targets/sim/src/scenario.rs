//! Scenario files: what the simulator builds and runs (TOML, `schema = 1`).
//!
//! Every field is documented in `docs/scenarios.md` with its unit and default. Values are
//! checked while the file is read, so an impossible value is reported like a syntax error, with
//! the file, line and column of the value: `field-row.toml:7:13: spacing_m must be a finite
//! number > 0 (metres), got -0.8`. Unknown fields are errors too (a typo never silently falls
//! back to a default).

use serde::de::{Deserializer, Error as _};
use serde::{Deserialize, Serialize};
use std::fmt;

/// The built-in scenarios: (name, TOML text).
pub const BUILT_IN: &[(&str, &str)] = &[
    ("field-row", include_str!("../scenarios/field-row.toml")),
    ("aliengo-lab", include_str!("../scenarios/aliengo-lab.toml")),
    ("hyqreal-lab", include_str!("../scenarios/hyqreal-lab.toml")),
    ("fog", include_str!("../scenarios/fog.toml")),
    (
        "field-row-rendered",
        include_str!("../scenarios/field-row-rendered.toml"),
    ),
    (
        "fog-rendered",
        include_str!("../scenarios/fog-rendered.toml"),
    ),
    (
        "false-positives",
        include_str!("../scenarios/false-positives.toml"),
    ),
    ("bent-row", include_str!("../scenarios/bent-row.toml")),
    ("two-rows", include_str!("../scenarios/two-rows.toml")),
    ("camera-loss", include_str!("../scenarios/camera-loss.toml")),
    (
        "goal-failure",
        include_str!("../scenarios/goal-failure.toml"),
    ),
    (
        "task-failure",
        include_str!("../scenarios/task-failure.toml"),
    ),
    (
        "odometry-jump",
        include_str!("../scenarios/odometry-jump.toml"),
    ),
    ("estop", include_str!("../scenarios/estop.toml")),
    ("long-row", include_str!("../scenarios/long-row.toml")),
    ("slip", include_str!("../scenarios/slip.toml")),
    ("drift", include_str!("../scenarios/drift.toml")),
];

/// The scenario `vinepilot sim` runs without `--scenario`.
pub const DEFAULT: &str = "field-row";

/// A scenario that could not be read: where and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScenarioError {
    /// The file (or built-in name).
    pub file: String,
    /// 1-based line of the offending text (0 if unknown).
    pub line: usize,
    /// 1-based column (0 if unknown).
    pub column: usize,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}:{}:{}: {}",
            self.file, self.line, self.column, self.message
        )
    }
}

impl std::error::Error for ScenarioError {}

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
    /// x in the world frame, metres.
    pub x_m: f64,
    /// y in the world frame, metres.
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
    #[serde(deserialize_with = "at_least_one")]
    pub aisles: u32,
    /// Vines (or balls) in each row.
    #[serde(deserialize_with = "at_least_one")]
    pub vines_per_row: u32,
    /// Distance between vines along a row, metres.
    #[serde(deserialize_with = "positive")]
    pub spacing_m: f64,
    /// Distance between neighbouring rows (the aisle width), metres.
    #[serde(deserialize_with = "positive")]
    pub row_spacing_m: f64,
    /// Random displacement of each vine from its nominal place (uniform ±), metres.
    #[serde(deserialize_with = "non_negative")]
    pub jitter_m: f64,
    /// Probability that a vine is missing from its place, 0–1.
    #[serde(deserialize_with = "probability")]
    pub missing: f64,
    /// A trellis post after every this many vines (0 = no posts).
    pub posts_every: u32,
    /// How much a row turns over its length, radians (0 = straight; |bend| < 1).
    #[serde(deserialize_with = "bend")]
    pub bend_rad: f64,
    /// Explicit objects; when given, no rows are generated.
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
    /// `render` detector: trunks found farther than this are dropped, metres. At 256 px a trunk
    /// beyond about 4.5 m is 2–3 px wide, and the trunks further along the row merge into one
    /// blob whose depth lands between them.
    #[serde(deserialize_with = "positive")]
    pub trunk_range_m: f64,
    /// Farthest distance a trunk is detected at, metres.
    #[serde(deserialize_with = "positive")]
    pub range_m: f64,
    /// Detector frames per second (a Mask R-CNN-class segmenter on the robot runs at a few Hz).
    #[serde(deserialize_with = "positive")]
    pub frame_hz: f64,
    /// Per-pixel depth noise at 1 m, metres; grows with the square of the range (stereo).
    #[serde(deserialize_with = "non_negative")]
    pub depth_noise_m: f64,
    /// Per-detection depth bias at 1 m (the same for all pixels of a trunk), metres; grows
    /// with the square of the range.
    #[serde(deserialize_with = "non_negative")]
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
    #[serde(deserialize_with = "non_negative")]
    pub false_positives_per_frame: f64,
    /// Fog visibility, metres (0 = clear). The oracle sees a trunk at range z with probability
    /// exp(−z / visibility); the renderer fades colours by exp(−d / visibility) and loses depth
    /// returns with it.
    #[serde(deserialize_with = "non_negative")]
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
            fog_visibility_m: 0.0,
        }
    }
}

/// The task done at every vine.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct Task {
    /// How long the task takes, seconds.
    #[serde(deserialize_with = "positive")]
    pub duration_s: f64,
}

impl Default for Task {
    fn default() -> Self {
        Self { duration_s: 2.0 }
    }
}

/// What a scheduled fault does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FaultKind {
    /// No frames with depth for `duration_s`.
    CameraLoss,
    /// The next `count` goals fail.
    GoalFailure,
    /// The next `count` tasks fail.
    TaskFailure,
    /// The odometry estimate jumps sideways by `jump_m`, in one control step (the
    /// navigator's jump detector sees a jump of more than about 0.45 m).
    OdometryJump,
    /// The odometry estimate slips by (`dx_m`, `dy_m`, `dyaw_rad`), spread evenly over
    /// `duration_s` so that no step is a discontinuity (a foot slip, a visual-odometry reset
    /// that the jump detector does not see). The robot does not move; the walking controller
    /// keeps its goal in `odom`.
    Slip,
    /// The operator presses the emergency stop.
    Estop,
}

/// A fault on the schedule.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Fault {
    /// What happens.
    pub kind: FaultKind,
    /// When, seconds after the start.
    #[serde(deserialize_with = "non_negative")]
    pub at_s: f64,
    /// How long, seconds: the camera loss (default 5 s), or the slip (default 0.5 s).
    #[serde(
        default,
        deserialize_with = "non_negative_opt",
        skip_serializing_if = "Option::is_none"
    )]
    pub duration_s: Option<f64>,
    /// How many goals or tasks fail (goal-failure, task-failure).
    #[serde(default = "one_u32", deserialize_with = "at_least_one")]
    pub count: u32,
    /// How far the odometry jumps (odometry-jump), metres.
    #[serde(default = "one_f64", deserialize_with = "non_negative")]
    pub jump_m: f64,
    /// `slip`: how far the odometry estimate slips along the world x axis, metres.
    #[serde(default, deserialize_with = "finite")]
    pub dx_m: f64,
    /// `slip`: how far it slips along the world y axis, metres.
    #[serde(default, deserialize_with = "finite")]
    pub dy_m: f64,
    /// `slip`: how far its heading turns, radians.
    #[serde(default, deserialize_with = "finite")]
    pub dyaw_rad: f64,
}

impl Fault {
    /// How long the fault lasts, seconds: `duration_s`, or the kind's default (camera-loss
    /// 5 s, slip 0.5 s, others 0).
    pub fn duration(&self) -> f64 {
        self.duration_s.unwrap_or(match self.kind {
            FaultKind::CameraLoss => 5.0,
            FaultKind::Slip => 0.5,
            _ => 0.0,
        })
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
        deserialize_with = "non_negative_opt",
        skip_serializing_if = "Option::is_none"
    )]
    pub heading_drift_rad_per_m: Option<f64>,
    /// Standard deviation of the per-trial scale error, a fraction (0.01 = 1 %; the model's
    /// when absent).
    #[serde(
        deserialize_with = "non_negative_opt",
        skip_serializing_if = "Option::is_none"
    )]
    pub scale_drift: Option<f64>,
}
fn one_u32() -> u32 {
    1
}
fn one_f64() -> f64 {
    1.0
}

/// A whole scenario file.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// File format version; must be 1.
    #[serde(deserialize_with = "schema_1")]
    pub schema: u32,
    /// Short name, shown in reports.
    pub name: String,
    /// One line on what it shows.
    #[serde(default)]
    pub description: String,
    /// The robot.
    pub robot: RobotKind,
    /// Trials when the command line does not say.
    #[serde(default = "one_u32", deserialize_with = "at_least_one")]
    pub trials: u32,
    /// Seed when the command line does not say.
    #[serde(default = "one_u64")]
    pub seed: u64,
    /// A trial stops after this much simulated time, seconds.
    #[serde(default = "max_time", deserialize_with = "positive")]
    pub max_time_s: f64,
    /// The vineyard.
    #[serde(default)]
    pub world: World,
    /// The camera and detector.
    #[serde(default)]
    pub camera: Camera,
    /// The task.
    #[serde(default)]
    pub task: Task,
    /// Odometry drift, overriding the robot model's.
    #[serde(default)]
    pub odometry: Odometry,
    /// Faults on a schedule.
    #[serde(default)]
    pub faults: Vec<Fault>,
}

fn one_u64() -> u64 {
    1
}
fn max_time() -> f64 {
    900.0
}

fn schema_1<'de, D: Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
    let v = u32::deserialize(d)?;
    if v == 1 {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "schema must be 1 (this vinepilot reads schema 1), got {v}"
        )))
    }
}

fn render_width<'de, D: Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
    let v = u32::deserialize(d)?;
    if (64..=1280).contains(&v) {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "must be 64 to 1280 pixels, got {v}"
        )))
    }
}

fn positive<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let v = f64::deserialize(d)?;
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "must be a finite number > 0, got {v}"
        )))
    }
}

fn non_negative<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let v = f64::deserialize(d)?;
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "must be a finite number >= 0, got {v}"
        )))
    }
}

fn finite<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let v = f64::deserialize(d)?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "must be a finite number, got {v}"
        )))
    }
}

fn non_negative_opt<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    non_negative(d).map(Some)
}

fn probability<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let v = f64::deserialize(d)?;
    if (0.0..=1.0).contains(&v) {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "must be a probability in 0..1, got {v}"
        )))
    }
}

fn at_least_one<'de, D: Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
    let v = u32::deserialize(d)?;
    if v >= 1 {
        Ok(v)
    } else {
        Err(D::Error::custom("must be at least 1"))
    }
}

fn bend<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let v = f64::deserialize(d)?;
    if v.is_finite() && v.abs() < 1.0 {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "must be in (-1, 1) radians, got {v}"
        )))
    }
}

/// 1-based line and column of byte `offset` in `text`.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before
        .rfind('\n')
        .map_or(before.len(), |nl| before.len() - nl - 1)
        + 1;
    (line, column)
}

impl Scenario {
    /// Parses scenario `text` read from `file` (used in error messages).
    pub fn parse(text: &str, file: &str) -> Result<Scenario, ScenarioError> {
        toml::from_str::<Scenario>(text).map_err(|e| {
            let (line, column) = e.span().map_or((0, 0), |s| line_col(text, s.start));
            ScenarioError {
                file: file.to_string(),
                line,
                column,
                message: e.message().trim().replace('\n', " "),
            }
        })
    }

    /// A built-in scenario by name, or a file by path.
    pub fn load(name_or_path: &str) -> Result<Scenario, ScenarioError> {
        if let Some((name, text)) = BUILT_IN.iter().find(|(n, _)| *n == name_or_path) {
            return Scenario::parse(text, &format!("{name}.toml"));
        }
        let text = std::fs::read_to_string(name_or_path).map_err(|e| ScenarioError {
            file: name_or_path.to_string(),
            line: 0,
            column: 0,
            message: format!(
                "cannot read it ({e}); built-in scenarios are: {}",
                BUILT_IN
                    .iter()
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        })?;
        Scenario::parse(&text, name_or_path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_built_in_parses_and_is_named_after_its_file() {
        for (name, text) in BUILT_IN {
            let s = Scenario::parse(text, name).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(&s.name, name);
            assert!(!s.description.is_empty(), "{name} has no description");
        }
        assert!(BUILT_IN.iter().any(|(n, _)| *n == DEFAULT));
    }

    #[test]
    fn errors_name_file_line_and_column() {
        let bad = "schema = 1\nname = \"x\"\nrobot = \"hyqreal\"\n[world]\nspacing_m = -0.8\n";
        let e = Scenario::parse(bad, "x.toml").unwrap_err();
        assert_eq!((e.line, e.column), (5, 13), "{e}");
        assert!(
            e.to_string()
                .starts_with("x.toml:5:13: must be a finite number > 0"),
            "{e}"
        );
        let unknown = "schema = 1\nname = \"x\"\nrobot = \"hyqreal\"\n[world]\nspacin_m = 0.8\n";
        let e = Scenario::parse(unknown, "y.toml").unwrap_err();
        assert_eq!(e.line, 5, "{e}");
        assert!(e.message.contains("unknown field `spacin_m`"), "{e}");
        let syntax = "schema = 1\nname = \"x\nrobot = 3\n";
        let e = Scenario::parse(syntax, "z.toml").unwrap_err();
        assert_eq!(e.line, 2, "{e}");
        let e = Scenario::parse("schema = 2\nname = \"x\"\nrobot = \"aliengo\"\n", "s.toml")
            .unwrap_err();
        assert!(e.message.contains("schema must be 1"), "{e}");
        let e =
            Scenario::parse("schema = 1\nname = \"x\"\nrobot = \"spot\"\n", "r.toml").unwrap_err();
        assert_eq!((e.line, e.column), (3, 9), "{e}");
        assert!(!e.to_string().contains('\n'), "one line: {e}");
    }

    #[test]
    fn missing_files_say_what_exists() {
        let e = Scenario::load("/nonexistent/scenario.toml").unwrap_err();
        assert!(e.message.contains("field-row"), "{e}");
    }
}
