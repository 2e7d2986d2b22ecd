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
//!
//! **Retirement** (both methods; a bounded-memory necessity, not in the paper): trunks behind a
//! [`Frontier`] that the caller no longer needs leave the table ([`TrunkTable::retire_behind`]),
//! and what they were is kept compactly ([`Retired`]): an observation that joins no trunk but
//! re-sights the retired part of the row is absorbed ([`Association::Retired`]), never opened
//! again. A row of any length then runs in the same `N` trunks.

mod associate;
mod retired;
mod trunk;

pub use retired::{Frontier, Retired, RetiredStats};
pub use trunk::{SkipReason, Trunk, TrunkId, Visit};

use crate::config::{ClusterConfig, Method, TRUNK_CAPACITY};
use crate::observation::Observation;
use heapless::Vec;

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
    /// It joined no trunk, but re-sighted the retired part of the row: absorbed and counted
    /// ([`RetiredStats::absorbed`]), never opened again.
    Retired,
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

impl core::error::Error for ClusterError {}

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
    retired: Retired,
    held: Option<TrunkId>,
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
            retired: Retired::new(),
            held: None,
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
    /// What has retired from the table: the frontier, the recent positions, the counters.
    pub const fn retired(&self) -> &Retired {
        &self.retired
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

    /// Forgets every trunk and the retired memory (ids keep counting up; counters are kept).
    pub fn clear(&mut self) {
        self.trunks.clear();
        self.retired.forget();
        self.held = None;
    }

    /// Holds trunk `id` (`None`: none): a merge of duplicates keeps it and removes the other.
    /// The mission holds its target before each frame's observations (paused or degraded, the
    /// target it resumes to), so the target's id stays in the table until its visit or skip
    /// is marked; eviction spares it too, as a confirmed trunk, and retirement is told to keep
    /// it. Without a hold, the better-supported trunk of a merge survives.
    pub fn hold(&mut self, id: Option<TrunkId>) {
        self.held = id;
    }

    /// The held trunk ([`Self::hold`]).
    pub const fn held(&self) -> Option<TrunkId> {
        self.held
    }

    /// Retires every trunk behind `frontier` for which `keep` is false, and moves the retired
    /// memory's frontier up to it (never back). Returns how many trunks left. An invalid
    /// frontier (non-finite, or not a unit direction) retires nothing.
    pub fn retire_behind(&mut self, frontier: Frontier, keep: impl Fn(&Trunk) -> bool) -> u32 {
        if !frontier.is_valid() {
            return 0;
        }
        self.retired.advance(frontier);
        let before = self.trunks.len();
        let retired = &mut self.retired;
        self.trunks.retain(|t| {
            let leave = frontier.behind(t.mean) && !keep(t);
            if leave {
                retired.record(t.mean, t.confirmed, t.visit);
            }
            !leave
        });
        let n = (before - self.trunks.len()) as u32;
        if n > 0 {
            debug!("{} trunks retired", n);
        }
        n
    }

    /// Forgets the retired memory's frontier and ring (the mission starts a new row, which may
    /// run the other way); the trunks and the counters stay.
    pub fn forget_retired(&mut self) {
        self.retired.forget();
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

    /// Associates one observation (Algorithm 1), updating, opening, evicting or merging trunks;
    /// it counts 1, as in the paper.
    pub fn observe(&mut self, obs: &Observation) -> Result<Association, ClusterError> {
        self.observe_weighted(obs, 1.0)
    }

    /// [`TrunkTable::observe`] for an observation made `range_m` metres from the robot: it
    /// counts [`ClusterConfig::weight`] (far observations count less, in the robust method).
    pub fn observe_from(
        &mut self,
        obs: &Observation,
        range_m: f32,
    ) -> Result<Association, ClusterError> {
        self.observe_weighted(obs, self.cfg.weight(range_m))
    }

    /// [`TrunkTable::observe`] with the observation counted with weight `w` in the trunk's
    /// mean, spread and evidence. A weight outside (0, 1] is rejected as non-finite.
    pub fn observe_weighted(
        &mut self,
        obs: &Observation,
        w: f32,
    ) -> Result<Association, ClusterError> {
        self.stats.observations = self.stats.observations.saturating_add(1);
        if !(obs.is_finite() && w > 0.0 && w <= 1.0) {
            self.stats.rejected_non_finite = self.stats.rejected_non_finite.saturating_add(1);
            return Err(ClusterError::NonFinite);
        }
        if obs.quality < self.cfg.min_quality {
            self.stats.rejected_low_quality = self.stats.rejected_low_quality.saturating_add(1);
            return Err(ClusterError::LowQuality);
        }
        let joined = match self.cfg.method {
            Method::Paper => self.join_paper(obs, w),
            Method::Robust => self.join_robust(obs, w),
        };
        match joined {
            Some(a) => {
                self.stats.joined = self.stats.joined.saturating_add(1);
                Ok(a)
            }
            None if self.retired.absorbs(obs.position, self.cfg.gate_radius_m) => {
                Ok(Association::Retired)
            }
            None => self.open(obs, w),
        }
    }
}

#[cfg(test)]
#[path = "tests.rs"]
mod tests;
