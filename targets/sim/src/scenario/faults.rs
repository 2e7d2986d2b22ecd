//! The faults a scenario injects: scheduled events (`[[faults]]`: a camera loss, failing goals
//! and tasks, odometry jumps and slips, an e-stop) and random sensor faults (`[sensor_faults]`:
//! dropped, delayed, stale and NaN observations and poses, applied by hal's seeded injectors).

use super::check::{one_f64, one_u32};
use super::limits::{self, probability, short_duration};
use serde::{Deserialize, Serialize};
use vinepilot_core::Duration;
use vinepilot_hal::fault::FaultPlan;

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
    #[serde(deserialize_with = "limits::at_s")]
    pub at_s: f64,
    /// How long, seconds: the camera loss (default 5 s), or the slip (default 0.5 s).
    #[serde(
        default,
        deserialize_with = "limits::fault_s",
        skip_serializing_if = "Option::is_none"
    )]
    pub duration_s: Option<f64>,
    /// How many goals or tasks fail (goal-failure, task-failure).
    #[serde(default = "one_u32", deserialize_with = "limits::fault_count")]
    pub count: u32,
    /// How far the odometry jumps (odometry-jump), metres.
    #[serde(default = "one_f64", deserialize_with = "limits::jump")]
    pub jump_m: f64,
    /// `slip`: how far the odometry estimate slips along the world x axis, metres.
    #[serde(default, deserialize_with = "limits::slip")]
    pub dx_m: f64,
    /// `slip`: how far it slips along the world y axis, metres.
    #[serde(default, deserialize_with = "limits::slip")]
    pub dy_m: f64,
    /// `slip`: how far its heading turns, radians.
    #[serde(default, deserialize_with = "limits::turn")]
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

/// Random sensor faults, drawn per item for the whole trial by hal's seeded injectors
/// (`vinepilot_hal::fault`), seeded from the trial's seed (so a trial stays a pure function of
/// scenario, configuration and seed). All probabilities default to 0: no injection.
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorFaults {
    /// Faults of each trunk observation the camera's detector yields.
    pub camera: ObservationFaults,
    /// Faults of each odometry pose the robot reports.
    pub odometry: PoseFaults,
}

impl SensorFaults {
    /// True when nothing is injected (the section is left out when written back).
    pub fn is_none(&self) -> bool {
        *self == Self::default()
    }
}

/// What can happen to one trunk observation (`[sensor_faults.camera]`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObservationFaults {
    /// Probability it is lost.
    #[serde(deserialize_with = "probability")]
    pub drop: f64,
    /// Probability it is held back by `delay_s` (it arrives in a later frame, with its own
    /// time stamp).
    #[serde(deserialize_with = "probability")]
    pub delay: f64,
    /// How long a delayed observation is held, seconds (0–60).
    #[serde(deserialize_with = "short_duration")]
    pub delay_s: f64,
    /// Probability its time stamp is moved back by `stale_s`.
    #[serde(deserialize_with = "probability")]
    pub stale: f64,
    /// How far a stale time stamp is moved back, seconds (0–60).
    #[serde(deserialize_with = "short_duration")]
    pub stale_s: f64,
    /// Probability its coordinates become NaN (the navigator must refuse it).
    #[serde(deserialize_with = "probability")]
    pub nan: f64,
}

/// What can happen to one odometry pose (`[sensor_faults.odometry]`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct PoseFaults {
    /// Probability the pose does not come (the odometry times out; the navigator is fed a
    /// `Tick` instead, and its sensor-loss failsafe watches the gap).
    #[serde(deserialize_with = "probability")]
    pub drop: f64,
    /// Probability the previous pose is given again instead of the new one.
    #[serde(deserialize_with = "probability")]
    pub stale: f64,
    /// Probability its coordinates become NaN (the navigator must refuse it).
    #[serde(deserialize_with = "probability")]
    pub nan: f64,
}

fn seconds(s: f64) -> Duration {
    Duration::from_micros((s * 1e6).round() as u64)
}

impl ObservationFaults {
    /// The hal injector's plan.
    pub fn plan(&self) -> FaultPlan {
        FaultPlan {
            drop: self.drop as f32,
            delay: self.delay as f32,
            delay_by: seconds(self.delay_s),
            stale: self.stale as f32,
            stale_by: seconds(self.stale_s),
            nan: self.nan as f32,
        }
    }
}

impl PoseFaults {
    /// The hal injector's plan.
    pub fn plan(&self) -> FaultPlan {
        FaultPlan {
            drop: self.drop as f32,
            stale: self.stale as f32,
            nan: self.nan as f32,
            ..FaultPlan::default()
        }
    }
}
