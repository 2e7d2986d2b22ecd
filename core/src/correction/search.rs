//! The search for an odometry slip beyond the gate: the offset that aligns a frame's
//! observations with the trunk table, the odometry's own (zero) offset being the prior.

use super::fit::{Sample, nearest};
use crate::config::CorrectionConfig;
use crate::geometry::Point2;
use heapless::Vec;

/// Samples that seed the search's candidate offsets: the best-weighted (nearest) ones.
const SEEDS: usize = 8;
/// Most candidate offsets the search scores (a seed has a handful of trunks within reach).
const CANDIDATES: usize = 64;

/// The offset, up to `cfg.search_m` long, that the odometry prior prefers among those that
/// align the frame with the table: candidates are the offsets from each of the [`SEEDS`]
/// best-weighted samples to each confirmed trunk within reach, each scored by how many
/// samples it brings within `cfg.gate_m` of a trunk (confirmed or tentative); the shortest candidate that aligns at
/// least three quarters as many as the best one wins. Along a row, offsets a vine spacing
/// apart align a frame almost equally well, and the one that shifts the frame back toward the
/// robot gains the trunks just come into view at the far end (not confirmed yet): counting
/// alone would prefer it. Returns the offset and how many samples it aligns.
pub(super) fn search(
    samples: &[Sample],
    trunks: &[(Point2, bool)],
    cfg: &CorrectionConfig,
) -> Option<(Point2, u32)> {
    // The SEEDS best-weighted samples (ties: the earlier), by insertion into a short list.
    let mut seeds: Vec<(f32, usize), SEEDS> = Vec::new();
    for (i, s) in samples.iter().enumerate() {
        let at = seeds
            .iter()
            .position(|&(w, _)| s.w > w)
            .unwrap_or(seeds.len());
        if at < SEEDS {
            if seeds.is_full() {
                seeds.pop();
            }
            // Cannot fail: there is room, and `at` is at most the length.
            let _ = seeds.insert(at.min(seeds.len()), (s.w, i));
        }
    }
    let (g2, r2) = (cfg.gate_m * cfg.gate_m, cfg.search_m * cfg.search_m);
    let mut found: Vec<(u32, f32, Point2), CANDIDATES> = Vec::new();
    for &(_, i) in seeds.iter() {
        let Some(seed) = samples.get(i) else { continue };
        let reach = trunks
            .iter()
            .filter(|(p, c)| *c && p.distance_sq(seed.q) <= r2);
        for (p, _) in reach {
            let t = Point2::new(p.x - seed.q.x, p.y - seed.q.y);
            let count = samples
                .iter()
                .filter(|s| nearest(trunks, Point2::new(s.q.x + t.x, s.q.y + t.y)).0 <= g2)
                .count() as u32;
            if found.push((count, t.x * t.x + t.y * t.y, t)).is_err() {
                break;
            }
        }
    }
    let most = found.iter().map(|c| c.0).max()?;
    found
        .iter()
        .filter(|c| 4 * c.0 >= 3 * most)
        .min_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))
        .map(|c| (c.2, c.0))
}
