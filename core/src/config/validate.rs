//! [`Config::validate`]: every field checked, the first bad one named with what it must be.

use super::{Config, ConfigError};

impl Config {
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
        check(
            pos(c.retire_behind_m),
            "cluster.retire_behind_m",
            "finite and > 0 m",
        )?;
        check(
            !c.range_weight_m.is_nan() && c.range_weight_m > 0.0,
            "cluster.range_weight_m",
            "> 0 m",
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
        let k = &self.correction;
        check(pos(k.gate_m), "correction.gate_m", "finite and > 0 m")?;
        check(
            k.search_m.is_finite() && k.search_m >= k.gate_m,
            "correction.search_m",
            "finite and >= correction.gate_m",
        )?;
        check(pos(k.inlier_m), "correction.inlier_m", "finite and > 0 m")?;
        check(
            k.min_inliers >= 2,
            "correction.min_inliers",
            "at least 2 observations",
        )?;
        check(
            nonneg(k.min_evidence),
            "correction.min_evidence",
            "finite and >= 0",
        )?;
        check(
            k.gain.is_finite() && k.gain >= 0.0 && k.gain <= 1.0,
            "correction.gain",
            "in [0, 1]",
        )?;
        check(
            nonneg(k.track_min_m),
            "correction.track_min_m",
            "finite and >= 0 m",
        )?;
        check(
            pos(k.max_yaw_rad),
            "correction.max_yaw_rad",
            "finite and > 0 rad",
        )?;
        check(
            pos(k.yaw_spread_m),
            "correction.yaw_spread_m",
            "finite and > 0 m",
        )?;

        Ok(())
    }
}
