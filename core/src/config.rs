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
/// rejects the observation (see [`crate::cluster`]). 64 covers one side of a 50 m row at
/// 0.8 m spacing plus distractors.
pub const TRUNK_CAPACITY: usize = 64;

/// Most depth samples the robust depth estimate takes the median of, samples.
///
/// A mask or window with more valid pixels is sub-sampled with a fixed stride (deterministic);
/// the sample buffer lives on the stack (4 bytes each).
pub const MAX_MEDIAN_SAMPLES: usize = 256;

use crate::time::Duration;

/// Capacity of the mission's command queue, commands per step. A step emits at most stop,
/// abort, go-to, scan and one status per reason (at most four reasons), so 8; overflow is
/// counted, never a panic.
pub const COMMAND_CAPACITY: usize = 10;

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
    /// A trunk is confirmed once it has *more than* this many observations (paper: "> 2").
    pub confirm_hits: u32,
    /// The most observations a trunk's mean remembers: eq. (1) runs with `a` capped at this,
    /// so past it the mean becomes an exponential moving average with weight 1/(cap + 1) for
    /// the newest observation. The paper's exact mean is `u32::MAX`; the robust preset uses 8,
    /// so that odometry drift between the first sighting of a trunk (far ahead) and the last
    /// (close by) does not bias its estimate. ≥ 1.
    pub memory_hits: u32,
    /// Observations whose detector score is below this are ignored (and counted), 0–1. The
    /// paper keeps every detection (0); the robust preset drops weak ones (0.5), assuming the
    /// segmenter scores a post or clutter lower than a trunk.
    pub min_quality: f32,
    /// Robust only: two trunks closer than this are merged into one, metres (≥ 0; 0 disables).
    /// The robust preset uses the gate radius: duplicates that drift within each other's gate
    /// (which an observation between them would then fall into) become one trunk.
    pub merge_radius_m: f32,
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

impl Default for Config {
    /// The robust preset.
    fn default() -> Self {
        Self::robust()
    }
}

impl Config {
    /// The paper's algorithms as written (Algorithms 1 and 2, eq. (2)), with the paper's
    /// numbers where it gives them (`nPixels = 2`, confirmation after more than 2 hits) and
    /// documented choices where it does not.
    pub const fn paper() -> Self {
        Self {
            depth: DepthConfig {
                method: Method::Paper,
                n_pixels: 2,
                max_half_window_px: u32::MAX,
                min_support_px: 1,
                range: DepthRange {
                    min_m: 0.0,
                    max_m: f32::MAX,
                },
            },
            cluster: ClusterConfig {
                method: Method::Paper,
                gate_radius_m: 0.25,
                confirm_hits: 2,
                memory_hits: u32::MAX,
                min_quality: 0.0,
                merge_radius_m: 0.0,
            },
            row: RowConfig {
                method: Method::Paper,
                epsilon_m2: 0.05,
                inlier_m: 0.15,
                min_trunks: 2,
                parallel_tol_rad: 0.2,
                min_row_spacing_m: 1.2,
                local_window_m: f32::MAX,
            },
            waypoint: WaypointConfig {
                offset_d_m: 0.9,
                along_offset_m: 0.0,
                behind_tolerance_m: 0.3,
            },
            mission: MissionConfig::DEFAULT,
        }
    }

    /// Our improved variants: mask-median depth within the sensor's range, nearest-trunk
    /// association with merging, and a total-least-squares row re-estimated locally.
    pub const fn robust() -> Self {
        Self {
            depth: DepthConfig {
                method: Method::Robust,
                n_pixels: 2,
                max_half_window_px: 40,
                min_support_px: 4,
                range: DepthRange {
                    min_m: 0.2,
                    max_m: 15.0,
                },
            },
            cluster: ClusterConfig {
                method: Method::Robust,
                gate_radius_m: 0.25,
                confirm_hits: 2,
                memory_hits: 8,
                min_quality: 0.5,
                merge_radius_m: 0.25,
            },
            row: RowConfig {
                method: Method::Robust,
                epsilon_m2: 0.05,
                inlier_m: 0.15,
                min_trunks: 3,
                parallel_tol_rad: 0.2,
                min_row_spacing_m: 1.2,
                local_window_m: 6.0,
            },
            waypoint: WaypointConfig {
                offset_d_m: 0.9,
                along_offset_m: 0.0,
                behind_tolerance_m: 0.3,
            },
            mission: MissionConfig::DEFAULT,
        }
    }

    /// Checks every field; the first bad one is returned.
    pub fn validate(&self) -> Result<(), ConfigError> {
        fn check(ok: bool, field: &'static str, expected: &'static str) -> Result<(), ConfigError> {
            if ok {
                Ok(())
            } else {
                Err(ConfigError { field, expected })
            }
        }
        let pos = |v: f32| v.is_finite() && v > 0.0;
        let nonneg = |v: f32| v.is_finite() && v >= 0.0;
        let d = &self.depth;
        check(d.n_pixels >= 1, "depth.n_pixels", "at least 1 pixel")?;
        check(
            d.max_half_window_px >= 1,
            "depth.max_half_window_px",
            "at least 1 pixel",
        )?;
        check(
            d.min_support_px >= 1,
            "depth.min_support_px",
            "at least 1 pixel",
        )?;
        check(
            nonneg(d.range.min_m),
            "depth.range.min_m",
            "finite and >= 0 m",
        )?;
        check(
            !d.range.max_m.is_nan() && d.range.max_m > d.range.min_m,
            "depth.range.max_m",
            "greater than depth.range.min_m",
        )?;
        let c = &self.cluster;
        check(
            pos(c.gate_radius_m),
            "cluster.gate_radius_m",
            "finite and > 0 m",
        )?;
        check(
            nonneg(c.merge_radius_m),
            "cluster.merge_radius_m",
            "finite and >= 0 m",
        )?;
        check(
            c.confirm_hits < u32::MAX,
            "cluster.confirm_hits",
            "less than u32::MAX",
        )?;
        let r = &self.row;
        check(pos(r.epsilon_m2), "row.epsilon_m2", "finite and > 0 m^2")?;
        check(pos(r.inlier_m), "row.inlier_m", "finite and > 0 m")?;
        check(r.min_trunks >= 2, "row.min_trunks", "at least 2 trunks")?;
        check(
            r.parallel_tol_rad.is_finite()
                && r.parallel_tol_rad > 0.0
                && r.parallel_tol_rad < core::f32::consts::FRAC_PI_2,
            "row.parallel_tol_rad",
            "in (0, pi/2) rad",
        )?;
        check(
            !r.local_window_m.is_nan() && r.local_window_m > 0.0,
            "row.local_window_m",
            "> 0 m",
        )?;
        let w = &self.waypoint;
        check(pos(w.offset_d_m), "waypoint.offset_d_m", "finite and > 0 m")?;
        check(
            w.along_offset_m.is_finite(),
            "waypoint.along_offset_m",
            "finite (m)",
        )?;
        check(
            nonneg(w.behind_tolerance_m),
            "waypoint.behind_tolerance_m",
            "finite and >= 0 m",
        )?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid_and_differ_in_method() {
        assert_eq!(Config::paper().validate(), Ok(()));
        assert_eq!(Config::robust().validate(), Ok(()));
        assert_eq!(Config::default(), Config::robust());
        let p = Config::paper();
        assert_eq!(p.depth.method, Method::Paper);
        assert_eq!(p.cluster.method, Method::Paper);
        assert_eq!(p.row.method, Method::Paper);
        assert_eq!(p.depth.n_pixels, 2, "paper: nPixels = 2");
        assert_eq!(p.cluster.confirm_hits, 2, "paper: confirmed after > 2 hits");
    }

    #[test]
    fn bad_values_name_their_field() {
        let mut c = Config::robust();
        c.cluster.gate_radius_m = -1.0;
        assert_eq!(c.validate().unwrap_err().field, "cluster.gate_radius_m");
        c = Config::robust();
        c.row.epsilon_m2 = f32::NAN;
        assert_eq!(c.validate().unwrap_err().field, "row.epsilon_m2");
        c = Config::robust();
        c.depth.range.max_m = 0.1;
        assert_eq!(c.validate().unwrap_err().field, "depth.range.max_m");
        c = Config::robust();
        c.depth.n_pixels = 0;
        assert_eq!(c.validate().unwrap_err().field, "depth.n_pixels");
        c = Config::robust();
        c.row.min_trunks = 1;
        assert_eq!(c.validate().unwrap_err().field, "row.min_trunks");
        c = Config::robust();
        c.waypoint.offset_d_m = 0.0;
        assert_eq!(c.validate().unwrap_err().field, "waypoint.offset_d_m");
    }

    #[test]
    fn depth_range_rejects_invalid_returns() {
        let r = Config::robust().depth.range;
        assert!(r.accepts(1.0));
        assert!(!r.accepts(0.0) && !r.accepts(f32::NAN) && !r.accepts(0.1) && !r.accepts(20.0));
        let p = Config::paper().depth.range;
        assert!(p.accepts(1e-3) && p.accepts(1e6) && !p.accepts(0.0) && !p.accepts(f32::INFINITY));
    }
}
