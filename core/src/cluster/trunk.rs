//! One trunk of the table (paper, Algorithm 1's averaged pose) and its visit mark: the running
//! mean of eq. (1) with its memory cap, Welford's spread, and the exact merge of two trunks.

use crate::config::ClusterConfig;
use crate::geometry::Point2;
use crate::time::Instant;

/// Identifier of a trunk, unique for the life of a table (never reused).
#[derive(
    serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash,
)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct TrunkId(pub u32);

impl core::fmt::Display for TrunkId {
    /// `T<n>`; honours width and alignment (`{:>5}`).
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        use core::fmt::Write;
        let mut s = heapless::String::<11>::new();
        write!(s, "T{}", self.0)?;
        f.pad(&s)
    }
}

/// Why a trunk was skipped instead of visited.
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum SkipReason {
    /// The goal was not reached in time, after all retries.
    GoalTimeout,
    /// Locomotion reported the goal unreachable, after all retries.
    GoalFailed,
    /// The task (pruning) failed.
    TaskFailed,
    /// The task did not finish in time.
    TaskTimeout,
    /// The trunk lies off the row line.
    OffRow,
    /// The operator asked to skip it.
    Operator,
    /// The robot had passed it: it was still pending when it fell more than
    /// `waypoint.behind_tolerance_m` behind the robot along the row (confirmed too late, or
    /// left behind by a walk ahead), and the row is walked one way.
    Passed,
}

/// Visit status of a trunk.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Visit {
    /// Not visited yet.
    Pending,
    /// Visited, task done.
    Visited,
    /// Given up on, with the reason.
    Skipped(SkipReason),
}

impl Visit {
    /// How far along a trunk is: pending < skipped < visited (used when merging).
    pub(super) const fn rank(self) -> u8 {
        match self {
            Visit::Pending => 0,
            Visit::Skipped(_) => 1,
            Visit::Visited => 2,
        }
    }
}

/// One trunk of the table.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Trunk {
    pub(super) id: TrunkId,
    pub(super) mean: Point2,
    pub(super) hits: u32,
    /// The observations' summed weights (each 0–1; the paper's count when every weight is 1):
    /// eq. (1)'s `a`.
    pub(super) evidence: f32,
    pub(super) m2x: f32,
    pub(super) m2y: f32,
    pub(super) first_seen: Instant,
    pub(super) last_seen: Instant,
    pub(super) confirmed: bool,
    pub(super) visit: Visit,
}

impl Trunk {
    /// Its identifier.
    pub const fn id(&self) -> TrunkId {
        self.id
    }
    /// Estimated position in `odom` (running mean, eq. (1)), metres.
    pub const fn position(&self) -> Point2 {
        self.mean
    }
    /// Observations absorbed.
    pub const fn hits(&self) -> u32 {
        self.hits
    }
    /// The summed weights of the observations absorbed (the paper's `a` when every weight is
    /// 1, as in the paper's method; the robust method weighs far observations less).
    pub const fn evidence(&self) -> f32 {
        self.evidence
    }
    /// True once its evidence is more than `confirm_hits` (sticky; with weights of 1, more than
    /// `confirm_hits` observations).
    pub const fn is_confirmed(&self) -> bool {
        self.confirmed
    }
    /// Its visit status.
    pub const fn visit(&self) -> Visit {
        self.visit
    }
    /// Time of its first observation.
    pub const fn first_seen(&self) -> Instant {
        self.first_seen
    }
    /// Time of its latest observation.
    pub const fn last_seen(&self) -> Instant {
        self.last_seen
    }
    /// Weighted RMS distance of its observations from its mean, metres (0 with fewer than 2).
    pub fn spread_m(&self) -> f32 {
        if self.hits < 2 || self.evidence.is_nan() || self.evidence <= 0.0 {
            return 0.0;
        }
        libm::sqrtf(((self.m2x + self.m2y) / self.evidence).max(0.0))
    }
    /// Weighted standard deviations along x and y, metres (population; 0 with fewer than 2).
    pub fn std_xy_m(&self) -> (f32, f32) {
        if self.hits < 2 || self.evidence.is_nan() || self.evidence <= 0.0 {
            return (0.0, 0.0);
        }
        let n = self.evidence;
        (
            libm::sqrtf((self.m2x / n).max(0.0)),
            libm::sqrtf((self.m2y / n).max(0.0)),
        )
    }

    /// Absorbs observation `q` of weight `w` (0 < w ≤ 1) seen at `t`.
    pub(super) fn absorb(&mut self, q: Point2, t: Instant, w: f32, cfg: &ClusterConfig) {
        // Eq. (1), each observation counted with its weight: p ← (p·a + w·q) / (a + w), `a` the
        // weight absorbed so far; past `memory_hits` observations it is capped at the average
        // weight times the memory, so the mean forgets after the same number of sightings
        // whatever their weights. With w = 1 this is the paper's p ← (p·a + q) / (a + 1), `a`
        // capped at `memory_hits`, bit for bit (integers times and over integers are exact).
        let a = if self.hits <= cfg.memory_hits {
            self.evidence
        } else {
            self.evidence * cfg.memory_hits as f32 / self.hits as f32
        };
        let (dx, dy) = (q.x - self.mean.x, q.y - self.mean.y);
        self.mean = Point2::new(
            (self.mean.x * a + w * q.x) / (a + w),
            (self.mean.y * a + w * q.y) / (a + w),
        );
        // Weighted Welford: M2 += w (q − p_old)(q − p_new).
        self.m2x += w * dx * (q.x - self.mean.x);
        self.m2y += w * dy * (q.y - self.mean.y);
        self.hits = self.hits.saturating_add(1);
        self.evidence += w;
        self.last_seen = self.last_seen.max(t);
        self.confirmed |= self.evidence > cfg.confirm_hits as f32;
    }

    /// Absorbs `other` (exact combination of weights, means and sums of squares).
    pub(super) fn merge(&mut self, other: &Trunk) {
        let (na, nb) = (self.evidence, other.evidence);
        let n = na + nb;
        if n > 0.0 {
            let (dx, dy) = (other.mean.x - self.mean.x, other.mean.y - self.mean.y);
            self.mean = Point2::new(
                (self.mean.x * na + other.mean.x * nb) / n,
                (self.mean.y * na + other.mean.y * nb) / n,
            );
            self.m2x += other.m2x + dx * dx * na * nb / n;
            self.m2y += other.m2y + dy * dy * na * nb / n;
        }
        self.hits = self.hits.saturating_add(other.hits);
        self.evidence = na + nb;
        self.first_seen = self.first_seen.min(other.first_seen);
        self.last_seen = self.last_seen.max(other.last_seen);
        self.confirmed |= other.confirmed;
        if other.visit.rank() > self.visit.rank() {
            self.visit = other.visit;
        }
    }
}
