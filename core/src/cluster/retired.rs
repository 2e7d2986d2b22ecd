//! What has left the trunk table: the compact memory that lets a row of any length run in the
//! same [`TRUNK_CAPACITY`](crate::config::TRUNK_CAPACITY) (DESIGN.md, step 5; not in the paper,
//! whose table grows without bound).
//!
//! A trunk the robot is done with, and that lies more than `cluster.retire_behind_m` behind the
//! robot along the row, *retires*: it leaves the table ([`super::TrunkTable::retire_behind`]).
//! What was done must not come back, so the table remembers two things:
//!
//! - the **frontier**: a point on the row and the walking direction; everything behind it (the
//!   half-plane `(q − point) · dir < 0`) is done;
//! - a **ring** of the last [`RETIRED_CAPACITY`] retired confirmed trunks' positions, for
//!   re-sightings that noise puts just ahead of the frontier.
//!
//! An observation that joins no trunk of the table but lies behind the frontier, or within the
//! gate radius of a ring entry, is *absorbed*: counted, never opened as a new pending trunk.
//! The memory is in the table's frame (the row frame, `crate::correction`), so odometry
//! corrections do not move it. The frontier only moves forward; it is forgotten when the
//! mission starts a new row ([`super::TrunkTable::forget_retired`]). Rows are walked one way:
//! a robot that turns round inside a row would find the row behind it absorbed.

use crate::config::RETIRED_CAPACITY;
use crate::geometry::Point2;
use heapless::HistoryBuf;

/// The line behind which the row is done: a point and the walking direction (unit vector).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Frontier {
    /// A point on the frontier, metres (row frame).
    pub point: Point2,
    /// The walking direction along the row, a unit vector (dx, dy).
    pub dir: (f32, f32),
}

impl Frontier {
    /// Signed distance of `p` ahead of the frontier along its direction, metres (negative:
    /// behind, done).
    pub fn ahead(&self, p: Point2) -> f32 {
        self.dir.0 * (p.x - self.point.x) + self.dir.1 * (p.y - self.point.y)
    }

    /// True if `p` lies behind the frontier.
    pub fn behind(&self, p: Point2) -> bool {
        self.ahead(p) < 0.0
    }

    /// True if both coordinates and the direction are finite and the direction is a unit
    /// vector (within 1e-3).
    pub fn is_valid(&self) -> bool {
        let n = libm::hypotf(self.dir.0, self.dir.1);
        self.point.is_finite() && n.is_finite() && (n - 1.0).abs() < 1e-3
    }
}

/// Counters of retirement, over the table's life (never reset, not even by
/// [`super::TrunkTable::forget_retired`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct RetiredStats {
    /// Trunks that left the table behind the frontier (confirmed or not).
    pub retired: u32,
    /// Of those, confirmed trunks that were visited.
    pub visited: u32,
    /// Of those, confirmed trunks that were skipped (each with its reason, reported when it was
    /// skipped).
    pub skipped: u32,
    /// Of those, confirmed trunks that were still pending (the far side of the aisle, off-row
    /// posts: trunks the robot was never meant to visit).
    pub pending: u32,
    /// Observations absorbed as re-sightings of retired trunks.
    pub absorbed: u32,
}

/// The compact memory of the retired part of the row.
#[derive(Clone, Debug)]
pub struct Retired {
    frontier: Option<Frontier>,
    ring: HistoryBuf<Point2, RETIRED_CAPACITY>,
    stats: RetiredStats,
}

impl Default for Retired {
    fn default() -> Self {
        Self::new()
    }
}

impl Retired {
    /// Nothing retired yet.
    pub const fn new() -> Self {
        Self {
            frontier: None,
            ring: HistoryBuf::new(),
            stats: RetiredStats {
                retired: 0,
                visited: 0,
                skipped: 0,
                pending: 0,
                absorbed: 0,
            },
        }
    }

    /// The frontier, once anything has retired in this row.
    pub const fn frontier(&self) -> Option<Frontier> {
        self.frontier
    }

    /// The retired confirmed trunks still remembered, oldest first (at most
    /// [`RETIRED_CAPACITY`]).
    pub fn recent(&self) -> impl Iterator<Item = &Point2> + '_ {
        self.ring.oldest_ordered()
    }

    /// Life counters.
    pub const fn stats(&self) -> &RetiredStats {
        &self.stats
    }

    /// Moves the frontier to `f` if that is ahead of the current one (or there is none); the
    /// direction follows `f` either way, so a bent row turns the frontier with it.
    pub(super) fn advance(&mut self, f: Frontier) {
        self.frontier = Some(match self.frontier {
            Some(old) if f.ahead(old.point) > 0.0 => Frontier {
                point: old.point,
                dir: f.dir,
            },
            _ => f,
        });
    }

    /// Records a trunk that left the table: its position (if confirmed) and how far along it
    /// was.
    pub(super) fn record(&mut self, p: Point2, confirmed: bool, visit: super::Visit) {
        let s = &mut self.stats;
        s.retired = s.retired.saturating_add(1);
        if !confirmed {
            return;
        }
        let c = match visit {
            super::Visit::Visited => &mut s.visited,
            super::Visit::Skipped(_) => &mut s.skipped,
            super::Visit::Pending => &mut s.pending,
        };
        *c = c.saturating_add(1);
        self.ring.write(p);
    }

    /// True if an observation at `q` that joined no live trunk re-sights the retired part of
    /// the row (behind the frontier, or within `gate_m` of a recently retired trunk); counts it.
    pub(super) fn absorbs(&mut self, q: Point2, gate_m: f32) -> bool {
        let hit = self.frontier.is_some_and(|f| f.behind(q))
            || self
                .ring
                .as_slice()
                .iter()
                .any(|p| p.distance_sq(q) <= gate_m * gate_m);
        if hit {
            self.stats.absorbed = self.stats.absorbed.saturating_add(1);
        }
        hit
    }

    /// Forgets the frontier and the ring (a new row starts); the counters stay.
    pub(super) fn forget(&mut self) {
        self.frontier = None;
        self.ring.clear();
    }
}
