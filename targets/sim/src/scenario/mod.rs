//! Scenario files: what the simulator builds and runs (TOML, `schema = 1`).
//!
//! Every field is documented in `docs/scenarios.md` with its unit and default. Values are
//! checked while the file is read, so an impossible value is reported like a syntax error, with
//! the file, line and column of the value: `field-row.toml:7:13: spacing_m must be a finite
//! number > 0 (metres), got -0.8`. Unknown fields are errors too (a typo never silently falls
//! back to a default).

mod check;
mod faults;
pub mod limits;
mod parts;

pub use faults::{Fault, FaultKind, ObservationFaults, PoseFaults, SensorFaults};
pub use parts::{
    Camera, DetectorKind, Object, ObjectKind, Odometry, RenderStyle, RobotKind, Task, World,
};

use check::{one_u32, schema_1};
use parts::unread_camera_key;
use serde::{Deserialize, Serialize};
use std::fmt;

/// The built-in scenarios: (name, TOML text).
pub const BUILT_IN: &[(&str, &str)] = &[
    ("field-row", include_str!("../../scenarios/field-row.toml")),
    (
        "aliengo-lab",
        include_str!("../../scenarios/aliengo-lab.toml"),
    ),
    (
        "hyqreal-lab",
        include_str!("../../scenarios/hyqreal-lab.toml"),
    ),
    ("fog", include_str!("../../scenarios/fog.toml")),
    (
        "field-row-rendered",
        include_str!("../../scenarios/field-row-rendered.toml"),
    ),
    (
        "fog-rendered",
        include_str!("../../scenarios/fog-rendered.toml"),
    ),
    (
        "field-style-rendered",
        include_str!("../../scenarios/field-style-rendered.toml"),
    ),
    (
        "false-positives",
        include_str!("../../scenarios/false-positives.toml"),
    ),
    ("bent-row", include_str!("../../scenarios/bent-row.toml")),
    ("two-rows", include_str!("../../scenarios/two-rows.toml")),
    (
        "camera-loss",
        include_str!("../../scenarios/camera-loss.toml"),
    ),
    (
        "goal-failure",
        include_str!("../../scenarios/goal-failure.toml"),
    ),
    (
        "task-failure",
        include_str!("../../scenarios/task-failure.toml"),
    ),
    (
        "odometry-jump",
        include_str!("../../scenarios/odometry-jump.toml"),
    ),
    ("estop", include_str!("../../scenarios/estop.toml")),
    ("long-row", include_str!("../../scenarios/long-row.toml")),
    ("slip", include_str!("../../scenarios/slip.toml")),
    ("drift", include_str!("../../scenarios/drift.toml")),
];

/// The TOML text of the built-in scenario `name`, if there is one.
pub fn built_in(name: &str) -> Option<&'static str> {
    BUILT_IN.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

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

/// A whole scenario file.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// File format version; must be 1.
    #[serde(deserialize_with = "schema_1")]
    pub schema: u32,
    /// Short name, shown in reports (one line, at most 200 characters).
    #[serde(deserialize_with = "limits::short_text")]
    pub name: String,
    /// One line on what it shows (at most 200 characters).
    #[serde(default, deserialize_with = "limits::short_text")]
    pub description: String,
    /// The robot.
    pub robot: RobotKind,
    /// Trials when the command line does not say.
    #[serde(default = "one_u32", deserialize_with = "limits::trials")]
    pub trials: u32,
    /// Seed when the command line does not say.
    #[serde(default = "one_u64")]
    pub seed: u64,
    /// A trial stops after this much simulated time, seconds.
    #[serde(default = "max_time", deserialize_with = "limits::max_time")]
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
    #[serde(default, deserialize_with = "bounded_faults")]
    pub faults: Vec<Fault>,
    /// Random sensor faults (hal's injectors; none by default).
    #[serde(default, skip_serializing_if = "SensorFaults::is_none")]
    pub sensor_faults: SensorFaults,
}

fn bounded_faults<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<Fault>, D::Error> {
    limits::bounded(d, limits::MAX_FAULTS, "faults")
}

fn one_u64() -> u64 {
    1
}
fn max_time() -> f64 {
    900.0
}

/// Reads a scenario file of at most [`limits::MAX_SCENARIO_BYTES`].
fn read_bounded(path: &std::path::Path) -> std::io::Result<String> {
    use std::io::Read;
    // Before opening: a pipe would block the open itself.
    let m = std::fs::metadata(path)?;
    if m.is_dir() {
        return Err(std::io::Error::other("it is a folder"));
    }
    if !m.is_file() {
        return Err(std::io::Error::other(
            "it is a pipe, socket or device, not a file",
        ));
    }
    let f = std::fs::File::open(path)?;
    let mut text = String::new();
    f.take(limits::MAX_SCENARIO_BYTES + 1)
        .read_to_string(&mut text)?;
    if text.len() as u64 > limits::MAX_SCENARIO_BYTES {
        return Err(std::io::Error::other(format!(
            "larger than {} bytes, the most a scenario file may be",
            limits::MAX_SCENARIO_BYTES
        )));
    }
    Ok(text)
}

/// The key a value at byte `at` is written for (`spacing_m = -0.8`, or `y_m` in an inline
/// table), if the text before it on its line is `KEY =`.
fn key_before(text: &str, at: usize) -> Option<&str> {
    let before = text.get(..at)?;
    let line = &before[before.rfind('\n').map_or(0, |i| i + 1)..];
    let (left, _) = line.rsplit_once('=')?;
    let key = left.trim_end().rsplit([' ', '{', ',', '\t']).next()?.trim();
    (!key.is_empty()
        && key.len() <= 60
        && key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.'))
    .then_some(key)
}

/// The byte offset of the `nth` (from 0) line of `text` that sets `key` (`key =` after
/// blanks), or of the first if there are fewer: a comment or a string that names the key is
/// not it. (Each fault sets its own `at_s`, so the nth fault's is the nth such line.)
fn key_line(text: &str, key: &str, nth: usize) -> Option<usize> {
    let mut at = 0;
    let mut lines = text.split_inclusive('\n').filter_map(|line| {
        let start = at;
        at += line.len();
        let rest = line.trim_start().strip_prefix(key)?;
        rest.trim_start()
            .starts_with('=')
            .then_some(start + line.len() - line.trim_start().len())
    });
    let first = lines.next()?;
    Some(match nth {
        0 => first,
        _ => lines.nth(nth - 1).unwrap_or(first),
    })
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
    /// Parses scenario `text` read from `file` (used in error messages), then checks what
    /// no single field can ([`Self::across_fields`]): the world must be physically sensible
    /// and every fault must fire; nor may `[camera]` set a key that its detector does not
    /// read ([`unread_camera_key`]: `render_style` under the oracle, which draws nothing).
    pub fn parse(text: &str, file: &str) -> Result<Scenario, ScenarioError> {
        let s = toml::from_str::<Scenario>(text).map_err(|e| {
            let (line, column) = e.span().map_or((0, 0), |s| line_col(text, s.start));
            // One line; the command line bounds its length (`one_line` in the host).
            let message = e.message().trim().replace('\n', " ");
            // A value's check does not know its key: name it from the text before the value.
            let key = e.span().and_then(|s| key_before(text, s.start));
            ScenarioError {
                file: file.to_string(),
                line,
                column,
                message: match key {
                    Some(k) if message.starts_with("must be") => format!("{k} {message}"),
                    _ => message,
                },
            }
        })?;
        let found = s
            .across_fields()
            .or_else(|| unread_camera_key(text, s.camera.detector).map(|(k, m)| (k, 0, m)));
        if let Some((key, nth, message)) = found {
            // A key set inside an inline table is not at a line's start: then its first mention.
            let at = key_line(text, key, nth)
                .or_else(|| text.find(key))
                .map_or((0, 0), |i| line_col(text, i));
            return Err(ScenarioError {
                file: file.to_string(),
                line: at.0,
                column: at.1,
                message,
            });
        }
        Ok(s)
    }

    /// What no single field can say is wrong: the key to point at, which of its lines (0:
    /// the first; [`key_line`]) and the message.
    fn across_fields(&self) -> Option<(&'static str, usize, String)> {
        let mut faults = self.faults.iter().enumerate();
        if let Some((i, f)) = faults.find(|(_, f)| f.at_s > self.max_time_s) {
            return Some((
                "at_s",
                i,
                format!(
                    "a {:?} fault at_s = {} s would never fire: the trial stops at max_time_s = {} s",
                    f.kind,
                    limits::show(f.at_s),
                    limits::show(self.max_time_s)
                ),
            ));
        }
        let w = &self.world;
        if w.jitter_m * 2.0 >= w.spacing_m {
            return Some((
                "jitter_m",
                0,
                format!(
                    "jitter_m ({} m) must be less than half of spacing_m ({} m), so that neighbouring vines cannot swap places",
                    limits::show(w.jitter_m),
                    limits::show(w.spacing_m)
                ),
            ));
        }
        None
    }

    /// Checks that `trials` trials of this scenario are work of a bounded size: a trial
    /// simulates at most `max_time_s`, so the planned frames, times the objects the oracle
    /// looks at or the pixels the renderer draws, must stay under
    /// [`limits::MAX_OBJECT_FRAMES`] or [`limits::MAX_PIXEL_FRAMES`]. The message says what
    /// to lower.
    pub fn check_work(&self, trials: u32) -> Result<(), String> {
        let w = &self.world;
        let frames = f64::from(trials) * (self.max_time_s * self.camera.frame_hz).ceil();
        let (work, max, what) = match self.camera.detector {
            DetectorKind::Oracle => {
                let rows = f64::from(w.aisles) + 1.0;
                let per_row = f64::from(w.vines_per_row)
                    * (1.0
                        + if w.posts_every > 0 {
                            1.0 / f64::from(w.posts_every)
                        } else {
                            0.0
                        });
                let objects = if w.objects.is_empty() {
                    rows * per_row
                } else {
                    w.objects.len() as f64
                };
                (frames * objects, limits::MAX_OBJECT_FRAMES, "object-frames")
            }
            DetectorKind::Render => {
                let px = f64::from(self.camera.render_width_px).powi(2) * 0.75;
                (frames * px, limits::MAX_PIXEL_FRAMES, "pixel-frames")
            }
        };
        if work <= max {
            return Ok(());
        }
        Err(format!(
            "{trials} trial(s) of up to {} s at {} frames per second plan {} {what}, more than the {} one run may; lower the trials, max_time_s, frame_hz or the world's size",
            limits::show(self.max_time_s),
            limits::show(self.camera.frame_hz),
            limits::show(work),
            limits::show(max)
        ))
    }

    /// A built-in scenario by name, or a file by path.
    pub fn load(name_or_path: &str) -> Result<Scenario, ScenarioError> {
        Self::load_os(std::ffi::OsStr::new(name_or_path))
    }

    /// A built-in scenario by name, or a file by path (any bytes: a path need not be UTF-8).
    pub fn load_os(name_or_path: &std::ffi::OsStr) -> Result<Scenario, ScenarioError> {
        if let Some((name, text)) = name_or_path.to_str().and_then(|n| Some((n, built_in(n)?))) {
            return Scenario::parse(text, &format!("{name}.toml"));
        }
        let path = std::path::Path::new(name_or_path);
        let file = path.display().to_string();
        let text = read_bounded(path).map_err(|e| ScenarioError {
            file: file.clone(),
            line: 0,
            column: 0,
            message: if e.kind() == std::io::ErrorKind::NotFound {
                "no such file, and no built-in scenario of that name (`vinepilot scenarios` lists them)".to_string()
            } else {
                format!("cannot read it ({e})")
            },
        })?;
        Scenario::parse(&text, &file)
    }
}

#[cfg(test)]
mod tests;
