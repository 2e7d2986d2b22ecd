//! The trunk table: the paper's Algorithm 1 ("Cluster Detections") and eq. (1), bounded.
//!
//! Each [`Observation`] is associated with the trunks already in the table; a trunk's position
//! is the running mean of its observations, eq. (1): `p ← (p·a + q) / (a + 1)`, where `a` is
//! how many observations it has absorbed (capped at `memory_hits`: the robust preset forgets
//! beyond 8, so odometry drift between early and late sightings does not bias the estimate;
//! the paper's exact mean is `u32::MAX`). A trunk is *confirmed* once it has more than
//! `confirm_hits` observations (paper: "> 2 times"); only confirmed trunks become row points
//! and targets.
//!
//! Two association modes ([`crate::config::ClusterConfig::method`]):
//!
//! - **Paper** — Algorithm 1 as written: every trunk whose square gate
//!   (`|dx| ≤ r` and `|dy| ≤ r`) holds the observation absorbs it; if none does, a new
//!   tentative trunk is opened at the observation.
//! - **Robust** — only the *nearest* trunk within a circular gate of radius `r` absorbs it (an
//!   observation between two trunks no longer drags both); each trunk keeps its spread (Welford's
//!   sums of squared deviations); two trunks that drift within `merge_radius_m` of each other
//!   are merged (sizes, means and spreads combined exactly).
//!
//! **Capacity** ([`TRUNK_CAPACITY`], or the const generic `N`): when a new trunk must be opened
//! and the table is full, the *stalest tentative* trunk (oldest last observation; then fewest
//! hits; then lowest id) is evicted. A confirmed trunk is never evicted: if every trunk is
//! confirmed, the observation is rejected with [`ClusterError::TableFull`]. Both cases are
//! counted in [`ClusterStats`]. Non-finite observations, and those scored below `min_quality`
//! (robust preset: 0.5), are rejected and counted.
//!
//! Trunks carry a [`Visit`] mark (pending, visited, or skipped with a [`SkipReason`]); visited
//! trunks keep absorbing observations so a visited vine is never re-opened as a new one.

use crate::config::{ClusterConfig, Method, TRUNK_CAPACITY};
use crate::geometry::Point2;
use crate::observation::Observation;
use crate::time::Instant;
use heapless::Vec;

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
    const fn rank(self) -> u8 {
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
    id: TrunkId,
    mean: Point2,
    hits: u32,
    m2x: f32,
    m2y: f32,
    first_seen: Instant,
    last_seen: Instant,
    confirmed: bool,
    visit: Visit,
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
    /// Observations absorbed (the paper's `a`).
    pub const fn hits(&self) -> u32 {
        self.hits
    }
    /// True once it has more than `confirm_hits` observations (sticky).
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
    /// RMS distance of its observations from its mean, metres (0 with fewer than 2).
    pub fn spread_m(&self) -> f32 {
        if self.hits < 2 {
            return 0.0;
        }
        libm::sqrtf(((self.m2x + self.m2y) / self.hits as f32).max(0.0))
    }
    /// Standard deviations along x and y, metres (population; 0 with fewer than 2).
    pub fn std_xy_m(&self) -> (f32, f32) {
        if self.hits < 2 {
            return (0.0, 0.0);
        }
        let n = self.hits as f32;
        (
            libm::sqrtf((self.m2x / n).max(0.0)),
            libm::sqrtf((self.m2y / n).max(0.0)),
        )
    }

    fn absorb(&mut self, q: Point2, t: Instant, confirm_hits: u32, memory_hits: u32) {
        // Eq. (1) with `a` capped at the memory (exact mean while hits ≤ memory_hits).
        let a = self.hits.min(memory_hits) as f32;
        let (dx, dy) = (q.x - self.mean.x, q.y - self.mean.y);
        // Eq. (1): p ← (p·a + q) / (a + 1).
        self.mean = Point2::new(
            (self.mean.x * a + q.x) / (a + 1.0),
            (self.mean.y * a + q.y) / (a + 1.0),
        );
        // Welford: M2 += (q − p_old)(q − p_new).
        self.m2x += dx * (q.x - self.mean.x);
        self.m2y += dy * (q.y - self.mean.y);
        self.hits = self.hits.saturating_add(1);
        self.last_seen = self.last_seen.max(t);
        self.confirmed |= self.hits > confirm_hits;
    }

    /// Absorbs `other` (exact combination of counts, means and sums of squares).
    fn merge(&mut self, other: &Trunk) {
        let (na, nb) = (self.hits as f32, other.hits as f32);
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
        self.first_seen = self.first_seen.min(other.first_seen);
        self.last_seen = self.last_seen.max(other.last_seen);
        self.confirmed |= other.confirmed;
        if other.visit.rank() > self.visit.rank() {
            self.visit = other.visit;
        }
    }
}

/// What happened to an accepted observation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Association {
    /// It joined existing trunk(s).
    Joined {
        /// The trunk it joined (paper mode: the first of those updated).
        id: TrunkId,
        /// How many trunks absorbed it (paper mode may update several; robust: 1).
        updated: u32,
        /// True if this observation confirmed a trunk.
        confirmed_now: bool,
        /// Robust mode: a duplicate merged into `id` afterwards, now gone from the table.
        merged_away: Option<TrunkId>,
    },
    /// It opened a new tentative trunk.
    Opened {
        /// The new trunk.
        id: TrunkId,
        /// The tentative trunk evicted to make room, if the table was full.
        evicted: Option<TrunkId>,
    },
}

/// Errors of the trunk table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ClusterError {
    /// The observation had a NaN or infinite coordinate or quality.
    NonFinite,
    /// The observation's score was below `min_quality`.
    LowQuality,
    /// The table is full of confirmed trunks; the observation was dropped.
    TableFull,
    /// No trunk has that id.
    UnknownTrunk,
    /// All 2³² trunk ids were used.
    IdsExhausted,
}

impl core::fmt::Display for ClusterError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::NonFinite => "observation is not finite",
            Self::LowQuality => "observation score below min_quality",
            Self::TableFull => "trunk table is full of confirmed trunks",
            Self::UnknownTrunk => "no trunk with that id",
            Self::IdsExhausted => "trunk ids exhausted",
        })
    }
}

/// Counters of a table's life, for status reports.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ClusterStats {
    /// Observations offered.
    pub observations: u32,
    /// Observations that joined existing trunks.
    pub joined: u32,
    /// Trunks opened.
    pub opened: u32,
    /// Tentative trunks evicted because the table was full.
    pub evicted: u32,
    /// Duplicate trunks merged away (robust mode).
    pub merged: u32,
    /// Observations rejected for non-finite values.
    pub rejected_non_finite: u32,
    /// Observations ignored for a score below `min_quality`.
    pub rejected_low_quality: u32,
    /// Observations rejected because the table was full of confirmed trunks.
    pub rejected_full: u32,
}

/// A bounded table of at most `N` trunks (default [`TRUNK_CAPACITY`]).
#[derive(Clone, Debug)]
pub struct TrunkTable<const N: usize = TRUNK_CAPACITY> {
    trunks: Vec<Trunk, N>,
    next_id: u32,
    cfg: ClusterConfig,
    stats: ClusterStats,
}

impl<const N: usize> TrunkTable<N> {
    /// An empty table that clusters as `cfg` says.
    pub const fn new(cfg: ClusterConfig) -> Self {
        Self {
            trunks: Vec::new(),
            next_id: 0,
            cfg,
            stats: ClusterStats {
                observations: 0,
                joined: 0,
                opened: 0,
                evicted: 0,
                merged: 0,
                rejected_non_finite: 0,
                rejected_low_quality: 0,
                rejected_full: 0,
            },
        }
    }

    /// The clustering parameters.
    pub const fn config(&self) -> &ClusterConfig {
        &self.cfg
    }
    /// Life counters.
    pub const fn stats(&self) -> &ClusterStats {
        &self.stats
    }
    /// Trunks held.
    pub fn len(&self) -> usize {
        self.trunks.len()
    }
    /// True if no trunk is held.
    pub fn is_empty(&self) -> bool {
        self.trunks.is_empty()
    }
    /// Most trunks it can hold (`N`).
    pub const fn capacity(&self) -> usize {
        N
    }
    /// All trunks, oldest first.
    pub fn iter(&self) -> impl Iterator<Item = &Trunk> + '_ {
        self.trunks.iter()
    }
    /// Confirmed trunks, oldest first (the paper's `cgt`).
    pub fn confirmed(&self) -> impl Iterator<Item = &Trunk> + '_ {
        self.trunks.iter().filter(|t| t.confirmed)
    }
    /// The trunk with id `id`.
    pub fn get(&self, id: TrunkId) -> Option<&Trunk> {
        self.trunks.iter().find(|t| t.id == id)
    }

    /// Forgets every trunk (ids keep counting up; counters are kept).
    pub fn clear(&mut self) {
        self.trunks.clear();
    }

    /// Moves every trunk by `f` (e.g. the correction of an odometry jump). Spreads are kept as
    /// they are, which is exact for translations and for rotations of round clusters.
    /// Non-finite results leave the trunk where it was.
    pub fn remap(&mut self, f: impl Fn(Point2) -> Point2) {
        for t in self.trunks.iter_mut() {
            let p = f(t.mean);
            if p.is_finite() {
                t.mean = p;
            }
        }
    }

    /// Marks trunk `id` visited.
    pub fn mark_visited(&mut self, id: TrunkId) -> Result<(), ClusterError> {
        self.set_visit(id, Visit::Visited)
    }

    /// Marks trunk `id` skipped for `reason`.
    pub fn mark_skipped(&mut self, id: TrunkId, reason: SkipReason) -> Result<(), ClusterError> {
        self.set_visit(id, Visit::Skipped(reason))
    }

    fn set_visit(&mut self, id: TrunkId, visit: Visit) -> Result<(), ClusterError> {
        let t = self
            .trunks
            .iter_mut()
            .find(|t| t.id == id)
            .ok_or(ClusterError::UnknownTrunk)?;
        t.visit = visit;
        Ok(())
    }

    /// Associates one observation (Algorithm 1), updating, opening, evicting or merging trunks.
    pub fn observe(&mut self, obs: &Observation) -> Result<Association, ClusterError> {
        self.stats.observations = self.stats.observations.saturating_add(1);
        if !obs.is_finite() {
            self.stats.rejected_non_finite = self.stats.rejected_non_finite.saturating_add(1);
            return Err(ClusterError::NonFinite);
        }
        if obs.quality < self.cfg.min_quality {
            self.stats.rejected_low_quality = self.stats.rejected_low_quality.saturating_add(1);
            return Err(ClusterError::LowQuality);
        }
        let joined = match self.cfg.method {
            Method::Paper => self.join_paper(obs),
            Method::Robust => self.join_robust(obs),
        };
        match joined {
            Some(a) => {
                self.stats.joined = self.stats.joined.saturating_add(1);
                Ok(a)
            }
            None => self.open(obs),
        }
    }

    /// Paper: every trunk whose square gate holds the observation absorbs it.
    fn join_paper(&mut self, obs: &Observation) -> Option<Association> {
        let r = self.cfg.gate_radius_m;
        let q = obs.position;
        let (mut first, mut updated, mut confirmed_now) = (None, 0u32, false);
        for t in self.trunks.iter_mut() {
            if (q.x - t.mean.x).abs() <= r && (q.y - t.mean.y).abs() <= r {
                let was = t.confirmed;
                t.absorb(q, obs.time, self.cfg.confirm_hits, self.cfg.memory_hits);
                confirmed_now |= !was && t.confirmed;
                first.get_or_insert(t.id);
                updated += 1;
            }
        }
        first.map(|id| Association::Joined {
            id,
            updated,
            confirmed_now,
            merged_away: None,
        })
    }

    /// Robust: the nearest trunk within the circular gate absorbs it; then duplicates merge.
    fn join_robust(&mut self, obs: &Observation) -> Option<Association> {
        let q = obs.position;
        let r2 = self.cfg.gate_radius_m * self.cfg.gate_radius_m;
        let (i, _) = self
            .trunks
            .iter()
            .enumerate()
            .map(|(i, t)| (i, t.mean.distance_sq(q)))
            .filter(|&(_, d2)| d2 <= r2)
            .min_by(|a, b| a.1.total_cmp(&b.1))?;
        let t = self.trunks.get_mut(i)?;
        let was = t.confirmed;
        t.absorb(q, obs.time, self.cfg.confirm_hits, self.cfg.memory_hits);
        let (id, confirmed_now) = (t.id, !was && t.confirmed);
        let merged_away = self.merge_near(i);
        let id = match merged_away {
            Some((survivor, _)) => survivor,
            None => id,
        };
        Some(Association::Joined {
            id,
            updated: 1,
            confirmed_now,
            merged_away: merged_away.map(|(_, gone)| gone),
        })
    }

    /// Merges trunk `i` with its nearest neighbour if that lies within `merge_radius_m`.
    /// Returns (survivor, removed).
    fn merge_near(&mut self, i: usize) -> Option<(TrunkId, TrunkId)> {
        let m = self.cfg.merge_radius_m;
        if m <= 0.0 {
            return None;
        }
        let p = self.trunks.get(i)?.mean;
        let (j, _) = self
            .trunks
            .iter()
            .enumerate()
            .filter(|&(j, _)| j != i)
            .map(|(j, t)| (j, t.mean.distance_sq(p)))
            .filter(|&(_, d2)| d2 <= m * m)
            .min_by(|a, b| a.1.total_cmp(&b.1))?;
        let (a, b) = (*self.trunks.get(i)?, *self.trunks.get(j)?);
        // The better-supported trunk survives (then the older id).
        let (keep, drop, gone) = if (a.hits, b.id) > (b.hits, a.id) {
            (i, j, b)
        } else {
            (j, i, a)
        };
        let survivor = self.trunks.get_mut(keep)?;
        survivor.merge(&gone);
        let ids = (survivor.id, gone.id);
        if drop < self.trunks.len() {
            self.trunks.remove(drop);
        }
        self.stats.merged = self.stats.merged.saturating_add(1);
        debug!("merged trunk {} into {}", ids.1.0, ids.0.0);
        Some(ids)
    }

    /// Opens a trunk at the observation, evicting the stalest tentative one if full.
    fn open(&mut self, obs: &Observation) -> Result<Association, ClusterError> {
        if self.next_id == u32::MAX {
            return Err(ClusterError::IdsExhausted);
        }
        let mut evicted = None;
        if self.trunks.is_full() {
            let stalest = self
                .trunks
                .iter()
                .enumerate()
                .filter(|(_, t)| !t.confirmed)
                .min_by_key(|(_, t)| (t.last_seen, t.hits, t.id))
                .map(|(i, t)| (i, t.id));
            let Some((i, id)) = stalest else {
                self.stats.rejected_full = self.stats.rejected_full.saturating_add(1);
                // Logged at the 1st, 2nd, 4th, 8th… drop: visible, never a flood.
                if self.stats.rejected_full.is_power_of_two() {
                    warn!(
                        "trunk table full of confirmed trunks; {} observations dropped",
                        self.stats.rejected_full
                    );
                }
                return Err(ClusterError::TableFull);
            };
            if i < self.trunks.len() {
                self.trunks.remove(i);
            }
            self.stats.evicted = self.stats.evicted.saturating_add(1);
            debug!("evicted tentative trunk {}", id.0);
            evicted = Some(id);
        }
        let id = TrunkId(self.next_id);
        let mut t = Trunk {
            id,
            mean: obs.position,
            hits: 0,
            m2x: 0.0,
            m2y: 0.0,
            first_seen: obs.time,
            last_seen: obs.time,
            confirmed: false,
            visit: Visit::Pending,
        };
        t.absorb(
            obs.position,
            obs.time,
            self.cfg.confirm_hits,
            self.cfg.memory_hits,
        );
        self.trunks.push(t).map_err(|_| ClusterError::TableFull)?;
        self.next_id += 1;
        self.stats.opened = self.stats.opened.saturating_add(1);
        Ok(Association::Opened { id, evicted })
    }
}

#[cfg(test)]
#[path = "cluster_tests.rs"]
mod tests;
