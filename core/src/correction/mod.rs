//! Landmark correction of the odometry (DESIGN.md step 5b; not in the paper, which trusts the
//! odometry).
//!
//! Legged odometry slips (a foot on wet soil, a visual-odometry reset) and drifts (heading
//! and scale errors that grow with distance). The trunks are landmarks the robot sees again
//! and again, so the navigator keeps an **`odom → row` correction**, a [`Rigid2`], and works in
//! the *row frame* it defines: observations are carried into it before they reach the trunk
//! table, the robot's pose is carried into it for the row and the targets, and goals are
//! carried back to `odom` for the walking controller. The trunk table, its retired memory and
//! the row line all live in the row frame, so a correction never has to move them.
//!
//! Each frame ([`Correction::update`], robust method only):
//!
//! 1. **Track.** Every observation (with the current correction) is associated with its
//!    nearest anchor (a confirmed trunk with `min_evidence`) within `gate_m`. When the frame is
//!    explained where it stands (at least half of the observations that have a trunk within
//!    `search_m` have one within `gate_m`), a weighted least-squares fit (shift, a turn of at
//!    most `max_yaw_rad`, and a common radial offset that a depth bias explains and that is
//!    not applied; trimmed of outliers, see `fit.rs`) gives the frame's correction. It is applied
//!    whole when it stands out of the noise (four standard errors and `track_min_m`), else by
//!    the share `gain`: the noise of single frames averages out, drift and slips are followed.
//! 2. **Recover.** Otherwise, when enough observations have a trunk within `search_m`, the
//!    odometry slipped as far as the gate or further: the offset (up to `search_m`) that
//!    aligns the most observations with the table is searched, ties going to the shortest (the
//!    odometry is the prior), and the fit on its associations is applied whole. "Otherwise" is
//!    most of the frame missing the table (a *miss*: a trunk within `search_m`, none within
//!    `gate_m`), or a frame explained where it stands whose track fit is refused (too few
//!    anchor pairs, or too few of them inliers) with at least `min_inliers` misses: a slip of
//!    about `gate_m`, half the frame just inside the gate and half just outside.
//!
//! **What is observable.** Across the row, the shift is observable from any trunk. The turn is
//! observable from trunks spread along the row (`yaw_spread_m`). Along the row, a row is
//! periodic: offsets a vine spacing apart align the frame equally well, so the along-row shift
//! is known only modulo the spacing, and the prior decides: an along-row slip shorter than half
//! the spacing is recovered, a longer one aliases to the neighbouring vine. Posts, missing
//! vines and the row's ends break the period, but the method does not count on them.
//!
//! A detected odometry jump ([`Correction::absorb_jump`], both methods) is folded into the
//! correction too, so the robot's pose in the row frame does not move with it.

mod fit;
mod rigid;
mod search;

pub use rigid::Rigid2;

use crate::cluster::TrunkTable;
use crate::config::{ClusterConfig, CorrectionConfig, Method};
use crate::geometry::{Point2, Pose2};
use crate::observation::Observation;
use fit::{Sample, Samples, Trunks};

/// What one frame did to the correction.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Outcome {
    /// The correction is off (the paper's method).
    Off,
    /// Too few observations near confirmed trunks to say anything, or a frame explained where
    /// it stands (by trunks still tentative) whose fit was refused, with fewer than
    /// `min_inliers` misses.
    TooFew,
    /// The frame tracked: a share `gain` of its fit was applied.
    Tracked {
        /// Observations the fit rests on.
        inliers: u32,
        /// Length of the applied shift, metres.
        shift_m: f32,
    },
    /// A slip beyond the gate was found by the search and corrected whole.
    Recovered {
        /// Observations the fit rests on.
        inliers: u32,
        /// Length of the applied shift, metres.
        shift_m: f32,
    },
    /// The search found no offset that enough observations agree on; nothing was applied.
    Refused,
}

/// Counters of the correction's life.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct CorrectionStats {
    /// Frames whose fit was applied in part (tracking).
    pub tracked: u32,
    /// Frames where the search ran.
    pub searched: u32,
    /// Searches that found and corrected a slip.
    pub recovered: u32,
    /// Searches that found nothing consistent.
    pub refused: u32,
    /// Detected odometry jumps folded into the correction.
    pub jumps: u32,
}

/// The `odom → row` correction and its counters.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Correction {
    odom_to_row: Rigid2,
    stats: CorrectionStats,
}

impl Correction {
    /// No correction yet: the row frame is `odom`.
    pub const fn new() -> Self {
        Self {
            odom_to_row: Rigid2::IDENTITY,
            stats: CorrectionStats {
                tracked: 0,
                searched: 0,
                recovered: 0,
                refused: 0,
                jumps: 0,
            },
        }
    }

    /// The `odom → row` transform.
    pub const fn odom_to_row(&self) -> &Rigid2 {
        &self.odom_to_row
    }

    /// Life counters.
    pub const fn stats(&self) -> &CorrectionStats {
        &self.stats
    }

    /// A point of `odom` in the row frame.
    pub fn to_row(&self, p: Point2) -> Point2 {
        self.odom_to_row.apply(p)
    }

    /// A point of the row frame in `odom`.
    pub fn to_odom(&self, p: Point2) -> Point2 {
        self.odom_to_row.apply_inverse(p)
    }

    /// A pose of `odom` in the row frame.
    pub fn pose_to_row(&self, p: Pose2) -> Pose2 {
        self.odom_to_row.apply_pose(p)
    }

    /// A pose of the row frame in `odom`.
    pub fn pose_to_odom(&self, p: Pose2) -> Pose2 {
        self.odom_to_row.apply_inverse_pose(p)
    }

    /// The odometry jumped from `from` to `to` (a detected jump): the correction takes the jump
    /// back, so `to` lands in the row frame where `from` was. Non-finite results are ignored.
    pub fn absorb_jump(&mut self, from: Pose2, to: Pose2) {
        // row ← odom_old ← base ← odom_new: C · T_from · T_to⁻¹.
        let undo = Rigid2::of_pose(to)
            .inverse()
            .then(&Rigid2::of_pose(from))
            .then(&self.odom_to_row);
        if undo.is_finite() {
            self.odom_to_row = undo;
            self.stats.jumps = self.stats.jumps.saturating_add(1);
        }
    }

    /// Corrects the odometry with one frame's observations (in `odom`) against the confirmed
    /// trunks of `table` (row frame), for a robot at `robot` (in `odom`). Observations scored
    /// below `cluster.min_quality` are not used; each weighs its score times its range weight
    /// ([`ClusterConfig::weight`]).
    pub fn update<const N: usize>(
        &mut self,
        batch: &[Observation],
        table: &TrunkTable<N>,
        robot: Pose2,
        cluster: &ClusterConfig,
        cfg: &CorrectionConfig,
    ) -> Outcome {
        if cfg.method == Method::Paper {
            return Outcome::Off;
        }
        let mut samples = Samples::new();
        let from = self.to_row(robot.position());
        for o in batch {
            if !o.is_finite() || o.quality < cluster.min_quality {
                continue;
            }
            let range = o.position.distance(robot.position());
            let w = o.quality.clamp(0.0, 1.0) * cluster.weight(range);
            let q = self.to_row(o.position);
            // The rotation keeps lengths: the direction in the row frame has length `range`.
            let d = range;
            let u = if d > 1e-3 {
                ((q.x - from.x) / d, (q.y - from.y) / d)
            } else {
                (0.0, 0.0)
            };
            let s = Sample { q, w, u };
            if !(w > 0.0 && s.q.is_finite()) {
                continue;
            }
            if samples.push(s).is_err() {
                break;
            }
        }
        // Only the trunks within `search_m` of the frame's extent can meet an observation.
        let (mut lo, mut hi) = (
            Point2::new(f32::MAX, f32::MAX),
            Point2::new(f32::MIN, f32::MIN),
        );
        for s in &samples {
            lo = Point2::new(lo.x.min(s.q.x), lo.y.min(s.q.y));
            hi = Point2::new(hi.x.max(s.q.x), hi.y.max(s.q.y));
        }
        let r = cfg.search_m;
        let mut trunks = Trunks::new();
        for t in table.iter() {
            let p = t.position();
            if p.x < lo.x - r || p.x > hi.x + r || p.y < lo.y - r || p.y > hi.y + r {
                continue;
            }
            let anchor = t.is_confirmed() && t.evidence() >= cfg.min_evidence;
            if trunks.push((p, anchor)).is_err() {
                break;
            }
        }
        let confirmed = trunks.iter().filter(|(_, c)| *c).count();
        let least = cfg.min_inliers as usize;
        if samples.len() < least || confirmed < least {
            return Outcome::TooFew;
        }
        let here = fit::associate(&samples, &trunks, Point2::new(0.0, 0.0), cfg);
        let near = here.near;
        // The frame is explained where it stands (by confirmed trunks, or by tentative ones just
        // come into view): track. Otherwise most of it misses the table: the odometry slipped.
        if 2 * here.explained >= near {
            if let Some(f) = fit::robust_fit(&here.pairs, cfg) {
                let (shift, turn) = f.gains(cfg.gain, cfg.track_min_m);
                self.apply(&f.partial(shift, turn));
                self.stats.tracked = self.stats.tracked.saturating_add(1);
                return Outcome::Tracked {
                    inliers: f.inliers,
                    shift_m: shift * f.shift_m(),
                };
            }
            // The fit is refused. Few misses: trunks still tentative (fog, the row's start),
            // nothing to say. `min_inliers` misses or more: a slip of about `gate_m` (module
            // doc, step 2), searched, or its misses would become a copy of the row. Saturating:
            // `explained <= near` only while `gate_m <= search_m` (a validated config).
            if near.saturating_sub(here.explained) < cfg.min_inliers {
                return Outcome::TooFew;
            }
        }
        if near < cfg.min_inliers {
            return Outcome::TooFew;
        }
        self.stats.searched = self.stats.searched.saturating_add(1);
        let found = search::search(&samples, &trunks, cfg).and_then(|(shift, count)| {
            if count < cfg.min_inliers || 2 * count < near {
                return None;
            }
            fit::robust_fit(&fit::associate(&samples, &trunks, shift, cfg).pairs, cfg)
        });
        match found {
            Some(f) => {
                self.apply(&f.whole());
                self.stats.recovered = self.stats.recovered.saturating_add(1);
                debug!(
                    "odometry slip recovered: {} m on {} trunks",
                    f.shift_m(),
                    f.inliers
                );
                Outcome::Recovered {
                    inliers: f.inliers,
                    shift_m: f.shift_m(),
                }
            }
            None => {
                self.stats.refused = self.stats.refused.saturating_add(1);
                Outcome::Refused
            }
        }
    }

    /// Composes the frame's fit (row frame → row frame) after the correction.
    fn apply(&mut self, delta: &Rigid2) {
        let next = self.odom_to_row.then(delta);
        if next.is_finite() {
            self.odom_to_row = next;
        }
    }
}

#[cfg(test)]
#[path = "tests.rs"]
mod tests;
