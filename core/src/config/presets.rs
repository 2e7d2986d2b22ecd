//! The two presets: [`Config::paper`], the paper's algorithms as written, and
//! [`Config::robust`], our improved variants (the default).

use super::{
    ClusterConfig, Config, CorrectionConfig, DepthConfig, DepthRange, Method, MissionConfig,
    RowConfig, WaypointConfig,
};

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
                retire_behind_m: 6.0,
                range_weight_m: f32::MAX,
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
            correction: CorrectionConfig {
                method: Method::Paper,
                ..CorrectionConfig::ROBUST
            },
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
                retire_behind_m: 6.0,
                range_weight_m: 4.0,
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
            correction: CorrectionConfig::ROBUST,
        }
    }
}
