//! Configuration: every parameter the paper leaves open, with its unit and default, the
//! capacities of every bounded collection, and the two presets [`Config::paper`] and
//! [`Config::robust`].
//!
//! The paper (Section III) names the parameters but gives few values: the gate "radius" of
//! Algorithm 1, the confirmation count ("> 2 times"), the `ε` of eq. (2), the offset `d` of the
//! waypoint, and `nPixels = 2` of Algorithm 2. Everything else here is ours and says so.
//! [`Config::paper`] reproduces the paper's algorithms as written; [`Config::robust`] (the
//! default) turns on the improvements described in each module. [`Config::validate`] rejects
//! values that would make the algorithms meaningless (negative radii, NaN, empty ranges).

/// Capacity of the trunk table (paper, Algorithm 1's list of averaged poses), trunks.
///
/// Invariant: the table never holds more; a full table evicts its stalest tentative trunk or
/// rejects the observation (see [`crate::cluster`]). Trunks retire from the table once the
/// robot is done with them and has left them `cluster.retire_behind_m` behind, so the table
/// holds only the stretch of row around the robot: both sides from `retire_behind_m` behind
/// to the camera's range ahead (2 m + 6 m at 0.8 m spacing: about 20 trunks, plus posts and
/// clutter), whatever the row's length.
pub const TRUNK_CAPACITY: usize = 64;

/// Retired confirmed trunks whose positions the table keeps, positions (8 bytes each): a
/// re-sighting near one is absorbed even if noise puts it just ahead of the retirement
/// frontier (see [`crate::cluster`]). Older ones are overwritten; behind the frontier, the
/// frontier alone absorbs.
pub const RETIRED_CAPACITY: usize = 16;

/// Most observations of one frame the landmark correction uses, observations (the first ones
/// of the batch that pass the score gate; the rest are still clustered). Its buffers live on
/// the stack (16 bytes each).
pub const CORRECTION_SAMPLES: usize = 32;

/// Most depth samples the robust depth estimate takes the median of, samples.
///
/// A mask or window with more valid pixels is sub-sampled with a fixed stride (deterministic);
/// the sample buffer lives on the stack (4 bytes each).
pub const MAX_MEDIAN_SAMPLES: usize = 256;

use crate::time::Duration;

/// Capacity of the mission's command queue, commands per step. A step emits at most stop,
/// abort, go-to, scan and one status per reason (at most `REASON_CAPACITY` = 6 reasons), so
/// 10; overflow is counted, never a panic.
pub const COMMAND_CAPACITY: usize = 10;

/// Reasons one mission step can record, reasons: the frame's (a vine passed, a full table),
/// the event's, and one per failsafe round.
pub const REASON_CAPACITY: usize = 6;

/// State entries and exits one mission step can record, entries.
pub const TRACE_CAPACITY: usize = 16;

/// Most trunk instances one segmentation mask yields, instances.
pub const MAX_INSTANCES: usize = 16;

/// Most provisional labels of the instance extraction's first pass, labels (a mask with more
/// fragments is refused with `InstanceError::TooFragmented`; threshold or downsample it).
pub const MAX_PROVISIONAL: usize = 1024;

/// Most observations one wire event carries (one camera frame's trunks; a frame sees at most
/// a few dozen trunks in range), observations.
pub const BATCH_CAPACITY: usize = 32;

/// Largest decoded wire frame (version, sequence number, body and CRC), bytes.
pub const MAX_PAYLOAD: usize = 1024;

/// Largest encoded wire frame (COBS adds one byte per 254, plus one; then the delimiter),
/// bytes.
pub const MAX_FRAME: usize = MAX_PAYLOAD + MAX_PAYLOAD / 254 + 2;

/// Which variant of an algorithm to run.
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Method {
    /// As the paper writes it.
    Paper,
    /// Our improved variant (documented per module).
    Robust,
}

/// The valid range of a depth sensor, metres. Depths outside it, NaN, infinite or zero are
/// invalid (REP 118: 0 means "no return" in 16UC1 images).
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct DepthRange {
    /// Nearest valid depth, metres (≥ 0). D435: about 0.2 m.
    pub min_m: f32,
    /// Farthest valid depth, metres (> `min_m`; `f32::MAX` for "no limit"). D435 is usable to
    /// about 6 m outdoors, the ZED to about 15 m.
    pub max_m: f32,
}

impl DepthRange {
    /// True if `z` (metres) is a valid depth in this range.
    pub fn accepts(&self, z: f32) -> bool {
        z.is_finite() && z > 0.0 && z >= self.min_m && z <= self.max_m
    }
}

/// Reliable depth (paper, Algorithm 2, and the robust mask median).
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct DepthConfig {
    /// `Paper`: mean of valid depths in a growing square window (Algorithm 2). `Robust`: median
    /// of valid depths inside the instance mask, falling back to a growing-window median.
    pub method: Method,
    /// Window growth step, pixels per iteration (the paper's `nPixels`, 2). ≥ 1.
    pub n_pixels: u32,
    /// Largest half-width the window may grow to, pixels; `u32::MAX` lets it cover the whole
    /// image as the paper does. The robust preset stops at 40 px: a depth taken farther from
    /// the trunk than that is someone else's depth.
    pub max_half_window_px: u32,
    /// Fewest valid pixels an estimate must rest on, pixels (paper: 1). ≥ 1.
    pub min_support_px: u32,
    /// Valid depth range of the sensor.
    pub range: DepthRange,
}

/// Clustering of observations into the trunk table (paper, Algorithm 1, eq. (1)).
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ClusterConfig {
    /// `Paper`: every trunk whose square gate (±`gate_radius_m` in x and y) holds the
    /// observation is updated. `Robust`: only the nearest trunk within a circular gate, with
    /// spread tracking and merging of duplicates.
    pub method: Method,
    /// Gate radius, metres: an observation this close to a trunk belongs to it. Must stay well
    /// under half the vine spacing (0.8 m in the paper's set-up). > 0.
    pub gate_radius_m: f32,
    /// A trunk is confirmed once it has *more than* this much evidence, observations each
    /// counted with its range weight (`range_weight_m`; paper: "> 2" observations).
    pub confirm_hits: u32,
    /// The most observations a trunk's mean remembers: past this many, eq. (1) runs with `a`
    /// capped at the average weight times this, so the mean becomes an exponential moving
    /// average in which the newest observation of weight 1 counts 1/(cap + 1). The paper's
    /// exact mean is `u32::MAX`; the robust preset uses 8, so that odometry drift between the
    /// first sighting of a trunk (far ahead) and the last (close by) does not bias its
    /// estimate. ≥ 1.
    pub memory_hits: u32,
    /// Observations whose detector score is below this are ignored (and counted), 0–1. The
    /// paper keeps every detection (0); the robust preset drops weak ones (0.5), assuming the
    /// segmenter scores a post or clutter lower than a trunk.
    pub min_quality: f32,
    /// Robust only: two trunks closer than this are merged into one, metres (≥ 0; 0 disables).
    /// The robust preset uses the gate radius: duplicates that drift within each other's gate
    /// (which an observation between them would then fall into) become one trunk.
    pub merge_radius_m: f32,
    /// Both methods (bounded memory, not in the paper): a trunk the robot is done with (visited
    /// or skipped; every trunk off the visited row line) retires from the table once it lies
    /// more than this behind the robot along the row, metres (> 0; 2 m: out of a forward
    /// camera's view, and well past `waypoint.behind_tolerance_m`).
    pub retire_behind_m: f32,
    /// Observations farther than this from the robot count less, metres (> 0): each is weighed
    /// `1 / (1 + (r / range_weight_m)⁴)` in its trunk's mean, spread and evidence (a trunk is
    /// confirmed once its evidence exceeds `confirm_hits`) and in the landmark correction's fit,
    /// because depth error grows with range². The paper counts every observation 1
    /// (`f32::MAX`); the robust preset uses 4 m, so a trunk seen only at 6 m needs about six
    /// times the sightings of one seen at 2 m, and a few far, noisy detections no longer make a
    /// trunk of their own between two vines.
    pub range_weight_m: f32,
}

impl ClusterConfig {
    /// The weight of an observation `range_m` metres from the robot, `1 / (1 + (range_m /
    /// range_weight_m)⁴)`: 0–1, exactly 1 for the paper's `f32::MAX` and any finite range,
    /// never 0 (a non-finite range weighs the least).
    pub fn weight(&self, range_m: f32) -> f32 {
        let r = range_m / self.range_weight_m;
        let r2 = r * r;
        let w = 1.0 / (1.0 + r2 * r2);
        if w.is_finite() {
            w.max(f32::MIN_POSITIVE)
        } else {
            f32::MIN_POSITIVE
        }
    }
}

/// Landmark correction of the odometry (not in the paper; see `crate::correction`): the
/// observations that associate with confirmed trunks give a rigid 2-D `odom → row` correction.
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct CorrectionConfig {
    /// `Paper`: none; the odometry is trusted, as in the paper (only a detected odometry jump
    /// moves the correction). `Robust`: every frame corrects it.
    pub method: Method,
    /// An observation within this of a confirmed trunk is associated with it for the
    /// correction, metres (> 0; the cluster gate, 0.25 m, under half the vine spacing).
    pub gate_m: f32,
    /// When too few observations associate within the gate (a slip the jump detector did not
    /// see), offsets up to this long are searched, metres (≥ `gate_m`; 1 m covers a 0.6 m
    /// sideways slip with up to half a vine spacing along the row).
    pub search_m: f32,
    /// An association whose residual after the fit is under this is an inlier, metres (> 0).
    pub inlier_m: f32,
    /// Fewest inliers a correction rests on, observations (≥ 2).
    pub min_inliers: u32,
    /// A confirmed trunk anchors the correction once its evidence (observations, weighed by
    /// range as in `cluster.range_weight_m`) reaches this (≥ 0): a trunk just confirmed from a
    /// few sightings is not yet a landmark to correct the odometry by.
    pub min_evidence: f32,
    /// Share of a tracked frame's fit that is applied while the fit is within the noise (under
    /// three standard errors, or under `track_min_m`), 0–1: the rest waits for the next frames,
    /// which averages the observation noise. A fit well beyond the noise is applied whole, and
    /// so is an offset found by the search.
    pub gain: f32,
    /// A tracked fit beyond the noise is applied whole only if its shift, or its turn times
    /// the observations' spread, is at least this long, metres (≥ 0): smaller ones are the
    /// perception's own inconsistency (a depth bias that changes with range looks like an
    /// odometry error to any landmark method) and get only `gain`.
    pub track_min_m: f32,
    /// Largest heading change one frame applies, radians (> 0).
    pub max_yaw_rad: f32,
    /// Fit, beside the correction, a common radial offset per frame (every observation moved
    /// toward or away from the robot by the same length, under a prior of a few centimetres)
    /// and leave it out of the correction. A trunk's depth is measured on its near surface,
    /// and perception misplaces it by a range-dependent few centimetres; seen from the next
    /// viewpoint, that looks like an odometry error to any landmark method. The offset takes
    /// it up instead. `false`: a plain rigid (Procrustes) fit.
    pub radial_bias: bool,
    /// The fit turns the heading only when the associated observations spread at least this
    /// far about their centroid (RMS), metres (> 0): a few trunks close together fix the
    /// shift but not the turn.
    pub yaw_spread_m: f32,
}

/// Row estimation (paper, eq. (2) and Section III-A, Fig. 4).
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct RowConfig {
    /// `Paper`: lines from the 2×2 determinant test and the shortest line that starts at the
    /// closest trunk. `Robust`: the nearest of the best-supported parallel lines, refined by
    /// total least squares over its inliers (see `crate::row`).
    pub method: Method,
    /// The `ε` of eq. (2), m²: `|det[[Xj−Xi, Xk−Xi], [Yj−Yi, Yk−Yi]]| ≤ ε` puts trunk k on the
    /// line through trunks i and j. The determinant is |ij| times k's distance from the line,
    /// so 0.05 m² accepts 6 cm off a 0.8 m baseline. > 0.
    pub epsilon_m2: f32,
    /// A trunk within this distance of a line is its inlier, metres: the robust fit's gate,
    /// and (both methods) which trunks count as on the row when choosing targets and seeing the
    /// other side. > 0.
    pub inlier_m: f32,
    /// Fewest trunks a line must hold to count as a row, trunks (≥ 2).
    pub min_trunks: u32,
    /// Largest angle between the two sides of the row for them to count as parallel, radians.
    pub parallel_tol_rad: f32,
    /// Robust only: the narrowest plausible aisle, metres. While a confirmed trunk nearer to the
    /// robot than the chosen row stands at least this far off it (a nearer row whose trunks are
    /// not confirmed yet), the initial row is not decided (`NoLine`, the search goes on). A
    /// trunk closer to the row than this (a post, a stray vine) does not hold the decision.
    pub min_row_spacing_m: f32,
    /// Robust only: re-estimation while walking fits only the inliers within this distance
    /// along the row from the robot, metres (so a bent row is followed); `f32::MAX` for all.
    pub local_window_m: f32,
}

/// Waypoint generation and target ordering (paper, Section III-A).
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct WaypointConfig {
    /// The paper's `d`: lateral offset of the goal from the trunk along the row normal, on the
    /// robot's side, metres. It depends on the robot's width and the arm's workspace; the paper
    /// gives no number, and our default of 0.9 m is an assumption for a HyQReal-sized robot
    /// with a Kinova Gen3 arm: measure yours. > 0.
    pub offset_d_m: f32,
    /// Shift of the goal along the row, metres (+ = walking direction). 0 puts the robot's
    /// geometric centre abreast of the trunk, as in the paper's experiments; a front-mounted
    /// arm may want the centre behind the trunk (negative).
    pub along_offset_m: f32,
    /// A trunk at most this far behind the robot along the row still counts as "ahead" when
    /// choosing the next target, metres (absorbs odometry noise at the current vine). ≥ 0.
    pub behind_tolerance_m: f32,
}

/// The mission and its failsafes (paper, Section III-A, Fig. 3; DESIGN.md "Mission state
/// machine"). Times are [`Duration`]s (integer microseconds).
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct MissionConfig {
    /// No frame with valid depth for this long: stop and wait in `Degraded` (fog, camera loss).
    pub sensor_timeout: Duration,
    /// The initial search gives up after this long without finding a row (ends in
    /// `RowComplete`, reason "no row").
    pub search_timeout: Duration,
    /// The search looks (and scans) at least this long before it decides on the row, so both
    /// sides of the aisle are seen: deciding on the first line that holds enough trunks can pick
    /// the far side while the near one is still being confirmed.
    pub search_dwell: Duration,
    /// A goal not reached in this long counts as failed.
    pub goal_timeout: Duration,
    /// Times a failed or timed-out goal is re-issued before the trunk is skipped.
    pub goal_retries: u8,
    /// A task not done in this long is aborted and the trunk skipped.
    pub task_timeout: Duration,
    /// While approaching, the goal is re-issued when the target trunk's estimate has moved more
    /// than this since the goal was made, metres. > 0.
    pub retarget_m: f32,
    /// With no target in view, walk this far ahead along the row to look for more vines,
    /// metres. > 0.
    pub walk_ahead_m: f32,
    /// Walks ahead without finding a vine before the row counts as complete.
    pub walk_ahead_attempts: u8,
    /// Ask the robot to scan (look around) when a search starts.
    pub scan_on_search: bool,
    /// Fastest plausible walking speed, metres per second: a pose step larger than
    /// `max_speed_mps · dt + odom_jump_m` is an odometry jump.
    pub max_speed_mps: f32,
    /// Position jump allowance on top of the speed bound, metres. > 0.
    pub odom_jump_m: f32,
    /// Heading jump allowance on top of `max_yaw_rate_rps · dt`, radians. > 0.
    pub odom_jump_rad: f32,
    /// Fastest plausible turning rate, radians per second.
    pub max_yaw_rate_rps: f32,
}

impl CorrectionConfig {
    /// The robust preset's correction.
    pub const ROBUST: CorrectionConfig = CorrectionConfig {
        method: Method::Robust,
        gate_m: 0.25,
        search_m: 1.0,
        inlier_m: 0.1,
        min_inliers: 3,
        min_evidence: 6.0,
        gain: 0.05,
        track_min_m: 0.05,
        max_yaw_rad: 0.05,
        radial_bias: true,
        yaw_spread_m: 0.5,
    };
}

impl MissionConfig {
    /// Defaults for a quadruped walking at under 1 m/s with a 15–30 Hz camera.
    pub const DEFAULT: MissionConfig = MissionConfig {
        sensor_timeout: Duration::from_millis(1_500),
        search_timeout: Duration::from_secs(30),
        search_dwell: Duration::from_secs(1),
        goal_timeout: Duration::from_secs(20),
        goal_retries: 2,
        task_timeout: Duration::from_secs(120),
        retarget_m: 0.05,
        walk_ahead_m: 1.5,
        walk_ahead_attempts: 2,
        scan_on_search: true,
        max_speed_mps: 1.5,
        odom_jump_m: 0.3,
        odom_jump_rad: 0.35,
        max_yaw_rate_rps: 1.5,
    };
}

/// All parameters of the navigation core.
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Config {
    /// Reliable depth.
    pub depth: DepthConfig,
    /// Clustering.
    pub cluster: ClusterConfig,
    /// Row estimation.
    pub row: RowConfig,
    /// Waypoints.
    pub waypoint: WaypointConfig,
    /// Mission and failsafes.
    pub mission: MissionConfig,
    /// Landmark correction of the odometry.
    pub correction: CorrectionConfig,
}

/// A configuration value that cannot work; names the offending field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ConfigError {
    /// Dotted path of the field, e.g. `"cluster.gate_radius_m"`.
    pub field: &'static str,
    /// What it must be.
    pub expected: &'static str,
}

impl core::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "config field `{}` must be {}", self.field, self.expected)
    }
}

impl core::error::Error for ConfigError {}

impl Default for Config {
    /// The robust preset.
    fn default() -> Self {
        Self::robust()
    }
}

mod presets;
mod validate;

#[cfg(test)]
mod tests;
