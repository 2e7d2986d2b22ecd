//! The association modes of Algorithm 1 (paper: every trunk whose square gate holds the
//! observation; robust: the nearest within a circle, then the merge of duplicates) and the
//! opening of a trunk in a bounded table (eviction of the stalest tentative trunk).

use super::{Association, ClusterError, Trunk, TrunkId, TrunkTable, Visit};
use crate::observation::Observation;

impl<const N: usize> TrunkTable<N> {
    /// Paper: every trunk whose square gate holds the observation absorbs it.
    pub(super) fn join_paper(&mut self, obs: &Observation, w: f32) -> Option<Association> {
        let r = self.cfg.gate_radius_m;
        let q = obs.position;
        let (mut first, mut updated, mut confirmed_now) = (None, 0u32, false);
        for t in self.trunks.iter_mut() {
            if (q.x - t.mean.x).abs() <= r && (q.y - t.mean.y).abs() <= r {
                let was = t.confirmed;
                t.absorb(q, obs.time, w, &self.cfg);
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
    pub(super) fn join_robust(&mut self, obs: &Observation, w: f32) -> Option<Association> {
        let q = obs.position;
        let r2 = self.cfg.gate_radius_m * self.cfg.gate_radius_m;
        // The absorbing trunk's mean moves toward `q`, so it stays within the gate of `q`; a
        // trunk it could then merge with lies within merge + gate of `q` (1 mm of slack for
        // rounding). Counting those in the same pass spares the merge check when none is near.
        let reach = self.cfg.merge_radius_m + self.cfg.gate_radius_m + 1e-3;
        let (mut best, mut near) = (None::<(usize, f32)>, 0u32);
        for (i, t) in self.trunks.iter().enumerate() {
            let d2 = t.mean.distance_sq(q);
            near += u32::from(d2 <= reach * reach);
            if d2 <= r2 && best.is_none_or(|(_, b)| d2 < b) {
                best = Some((i, d2));
            }
        }
        let (i, _) = best?;
        let t = self.trunks.get_mut(i)?;
        let was = t.confirmed;
        t.absorb(q, obs.time, w, &self.cfg);
        let (id, confirmed_now) = (t.id, !was && t.confirmed);
        let merged_away = if near > 1 { self.merge_near(i) } else { None };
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
    /// Returns (survivor, removed); the held trunk is never the one removed.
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
        // The held trunk survives ([`TrunkTable::hold`]: the mission's target, so that its
        // visit mark lands); otherwise the better-supported one (then the older id).
        let a_survives = if Some(a.id) == self.held || Some(b.id) == self.held {
            Some(a.id) == self.held
        } else {
            (a.hits, b.id) > (b.hits, a.id)
        };
        let (keep, drop, gone) = if a_survives { (i, j, b) } else { (j, i, a) };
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
    pub(super) fn open(&mut self, obs: &Observation, w: f32) -> Result<Association, ClusterError> {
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
            evidence: 0.0,
            m2x: 0.0,
            m2y: 0.0,
            first_seen: obs.time,
            last_seen: obs.time,
            confirmed: false,
            visit: Visit::Pending,
        };
        t.absorb(obs.position, obs.time, w, &self.cfg);
        self.trunks.push(t).map_err(|_| ClusterError::TableFull)?;
        self.next_id += 1;
        self.stats.opened = self.stats.opened.saturating_add(1);
        Ok(Association::Opened { id, evicted })
    }
}
