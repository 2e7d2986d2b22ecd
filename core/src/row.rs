//! Row estimation: the line of the vineyard row from the confirmed trunks (paper, eq. (2),
//! Section III-A, Fig. 4), its other side, and the robot's side of it.
//!
//! **Paper** ([`crate::config::Method::Paper`]): with `gp` the confirmed trunk closest to the
//! robot, every other confirmed trunk `j` defines a candidate line through `gp` and `j`; a
//! trunk `k` lies on it when eq. (2) holds with coordinates taken relative to `gp`:
//! `|det[[Xj − Xgp, Xk − Xgp], [Yj − Ygp, Yk − Ygp]]| ≤ ε` (this determinant is |gp j| times
//! k's distance from the line, so ε is in m²). Of the lines through `gp` (set A), those on
//! which `gp` is the *first* pose (every member lies ahead of it; set B) are kept, and the
//! *shortest* is chosen, its length being the distance from `gp` to the next pose on it: a line
//! within a row is shorter than one across rows (the paper's assumption, Fig. 4). If B is empty
//! (the robot stands mid-row) A is used. The direction is `gp` → the farthest member.
//!
//! **Robust**: every pair of confirmed trunks seeds a line; lines holding at least
//! `min_trunks` trunks within `inlier_m` compete. The best-supported one and the other rows
//! parallel to it (lines sharing at most one trunk with it) are the candidates, and the one
//! nearest the robot wins, so a lone post near the robot cannot anchor the row as it can `gp`
//! in the paper (see `robust_line`). While a confirmed trunk nearer the robot stands an aisle
//! (`min_row_spacing_m`) or more off the winner, a nearer row is still being confirmed and no
//! row is returned yet. The winner seeds a total-least-squares fit over its inliers (principal
//! axis of their 2×2 covariance, in closed form), refitted once after recounting
//! the inliers. While walking, [`refine`] refits the trunks near the robot (`local_window_m`
//! along the row, in a gate that widens by `tan(parallel_tol_rad)` per metre ahead of the
//! anchor, then refitted on the strict inliers)
//! so a bent row is followed.
//!
//! **Both sides** (both methods): the trunks beyond the robot, seen from the primary line, are
//! grouped into bands parallel to it; the nearest band with two or more trunks whose fitted
//! direction is within `parallel_tol_rad` of the primary is the row's other side.
//!
//! Lines are oriented along the robot's heading (positive along-row = walking direction). No
//! allocation: points are gathered into a `heapless::Vec` of the table's capacity on the stack.

mod line;

use crate::cluster::{TrunkId, TrunkTable};
use crate::config::{Method, RowConfig};
use crate::geometry::{Point2, Pose2};
use heapless::Vec;
pub use line::{Line, Side};
use line::{Points, closest, confirmed_points, finish, orient, tls, unit};

/// The estimated row.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct RowEstimate {
    /// The side of the row the closest trunk belongs to: the trunks the robot visits.
    pub primary: Line,
    /// The other side of the row (across the robot), if seen.
    pub opposite: Option<Line>,
    /// The robot's side of the primary line.
    pub robot_side: Side,
}

/// Why no row could be estimated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum RowError {
    /// Fewer confirmed trunks than `min_trunks`.
    TooFewTrunks,
    /// No candidate line held `min_trunks` trunks.
    NoLine,
    /// The robot pose was not finite.
    NonFinitePose,
}

impl core::fmt::Display for RowError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::TooFewTrunks => "too few confirmed trunks for a row",
            Self::NoLine => "no line holds enough trunks",
            Self::NonFinitePose => "robot pose is not finite",
        })
    }
}

impl core::error::Error for RowError {}

/// The paper's initial row (eq. (2), Fig. 4), unoriented.
fn paper_line<const N: usize>(
    pts: &Points<N>,
    gp: (TrunkId, Point2),
    cfg: &RowConfig,
) -> Option<Line> {
    // (gp not first in line, gap to the next pose, u32::MAX − members): smallest wins.
    type Key = (bool, f32, u32);
    let mut best: Option<(Key, (f32, f32))> = None;
    for (_, pj) in pts.iter().filter(|(id, _)| *id != gp.0) {
        let (dx, dy) = (pj.x - gp.1.x, pj.y - gp.1.y);
        if unit(dx, dy).is_none() {
            continue;
        }
        let (mut members, mut gap, mut far, mut far_d, mut first) =
            (1u32, f32::MAX, *pj, 0.0f32, true);
        for (_, pk) in pts.iter().filter(|(id, _)| *id != gp.0) {
            let (vx, vy) = (pk.x - gp.1.x, pk.y - gp.1.y);
            if (dx * vy - vx * dy).abs() <= cfg.epsilon_m2 {
                members += 1;
                first &= dx * vx + dy * vy >= 0.0;
                let d = libm::hypotf(vx, vy);
                gap = gap.min(d);
                if d > far_d {
                    (far, far_d) = (*pk, d);
                }
            }
        }
        if members < cfg.min_trunks {
            continue;
        }
        // Lines where gp is first (set B) before the rest of A; then the shortest; then the
        // best supported. Strictly smaller wins, so ties keep the earlier trunk.
        let key = (!first, gap, u32::MAX - members);
        if best.is_none_or(|(k, _)| key < k)
            && let Some(dir) = unit(far.x - gp.1.x, far.y - gp.1.y)
        {
            best = Some((key, dir));
        }
    }
    best.map(|(_, dir)| Line::through(gp.1, dir, gp.0))
}

/// Lines seeded by every pair of confirmed trunks that hold at least `min_trunks` inliers,
/// with their inlier count and the squared distance from `robot` to their nearest inlier.
fn seeded_lines<const N: usize>(
    pts: &Points<N>,
    robot: Point2,
    cfg: &RowConfig,
    mut each: impl FnMut(&Line, u32, f32),
) {
    for (i, (id_i, pi)) in pts.iter().enumerate() {
        for (_, pj) in pts.iter().skip(i + 1) {
            let Some(dir) = unit(pj.x - pi.x, pj.y - pi.y) else {
                continue;
            };
            let line = Line::through(*pi, dir, *id_i);
            let (mut n, mut near) = (0u32, f32::MAX);
            for (_, p) in pts
                .iter()
                .filter(|(_, p)| line.offset(*p).abs() <= cfg.inlier_m)
            {
                n += 1;
                near = near.min(p.distance_sq(robot));
            }
            if n >= cfg.min_trunks {
                each(&line, n, near);
            }
        }
    }
}

/// TLS-refines `line` over its inliers, twice.
fn refit<const N: usize>(mut line: Line, pts: &Points<N>, cfg: &RowConfig) -> Option<Line> {
    for _ in 0..2 {
        let inl = pts
            .iter()
            .map(|(_, p)| *p)
            .filter(|p| line.offset(*p).abs() <= cfg.inlier_m);
        let (c, d) = tls(inl)?;
        line = Line::through(c, orient(d, line.dir), line.anchor);
    }
    Some(line)
}

/// The robust initial row. Every pair of confirmed trunks seeds a line. The best-supported line
/// `L*` (most inliers; ties: nearest the robot) is refined by TLS. The candidate rows are `L*`
/// and the lines parallel to it (within `parallel_tol_rad`) that share fewer than two trunks
/// with it: a line that shares trunks with `L*` explains the same row worse, and is dropped
/// (a post near the robot plus two far vines make such a line). The candidate whose nearest
/// inlier is closest to the robot wins (ties: more inliers) and is refined by TLS. Returns the
/// line and its anchor (the inlier nearest the robot).
fn robust_line<const N: usize>(
    pts: &Points<N>,
    robot: Point2,
    cfg: &RowConfig,
) -> Option<(Line, (TrunkId, Point2))> {
    let mut star: Option<(u32, f32, Line)> = None;
    seeded_lines(pts, robot, cfg, |line, n, near| {
        if star.is_none_or(|(bn, bd, _)| n > bn || (n == bn && near < bd)) {
            star = Some((n, near, *line));
        }
    });
    let (n_star, near_star, star) = star?;
    let star = refit(star, pts, cfg)?;
    let cos_tol = libm::cosf(cfg.parallel_tol_rad);
    let mut best = (near_star, n_star, star);
    seeded_lines(pts, robot, cfg, |line, n, near| {
        let shared = pts
            .iter()
            .filter(|(_, p)| {
                line.offset(*p).abs() <= cfg.inlier_m && star.offset(*p).abs() <= cfg.inlier_m
            })
            .count();
        let cos = (line.dir.0 * star.dir.0 + line.dir.1 * star.dir.1).abs();
        if shared < 2 && cos >= cos_tol && (near < best.0 || (near == best.0 && n > best.1)) {
            best = (near, n, *line);
        }
    });
    let mut line = refit(best.2, pts, cfg)?;
    // A nearer row not established yet: a confirmed trunk nearer to the robot than the chosen
    // line's nearest inlier, standing an aisle or more off it. Wait for it.
    let nearest_inlier = best.0;
    if pts.iter().any(|(_, p)| {
        p.distance_sq(robot) < nearest_inlier && line.offset(*p).abs() >= cfg.min_row_spacing_m
    }) {
        return None;
    }
    let anchor = closest(
        pts.iter()
            .filter(|(_, p)| line.offset(*p).abs() <= cfg.inlier_m),
        robot,
    )?;
    line.anchor = anchor.0;
    Some((line, anchor))
}

/// The other side of the row: the nearest band of trunks beyond the robot, parallel to
/// `primary` within `parallel_tol_rad`.
fn opposite_line<const N: usize>(
    pts: &Points<N>,
    primary: &Line,
    robot: Point2,
    cfg: &RowConfig,
) -> Option<Line> {
    let r_off = primary.offset(robot);
    let s = Side::of(r_off).sign();
    // Trunks beyond the robot, sorted by how far beyond.
    let mut beyond: Vec<(f32, TrunkId, Point2), N> = Vec::new();
    for (id, p) in pts.iter() {
        let o = primary.offset(*p) * s;
        if o > r_off * s && o > cfg.inlier_m {
            let _ = beyond.push((o, *id, *p));
        }
    }
    let cos_tol = libm::cosf(cfg.parallel_tol_rad);
    // In order of how far beyond (then id), picked one at a time: the nearest band usually
    // qualifies at once, so a full sort would be wasted.
    let mut last: Option<(f32, TrunkId)> = None;
    loop {
        let &(o0, id0, p0) = beyond
            .iter()
            .filter(|b| {
                last.is_none_or(|l| {
                    b.0.total_cmp(&l.0).then(b.1.cmp(&l.1)) == core::cmp::Ordering::Greater
                })
            })
            .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))?;
        last = Some((o0, id0));
        let band = beyond
            .iter()
            .filter(|(o, _, _)| (o - o0).abs() <= cfg.inlier_m)
            .map(|(_, _, p)| *p);
        // Fewer than two trunks make no line: `tls` says so.
        let Some((c, d)) = tls(band) else { continue };
        let d = orient(d, primary.dir);
        if d.0 * primary.dir.0 + d.1 * primary.dir.1 >= cos_tol {
            let line = Line::through(c, d, id0);
            return Some(finish(line, p0, pts, primary.dir, cfg.inlier_m));
        }
    }
}

fn assemble<const N: usize>(
    primary: Line,
    pts: &Points<N>,
    robot: Pose2,
    cfg: &RowConfig,
) -> RowEstimate {
    RowEstimate {
        opposite: opposite_line(pts, &primary, robot.position(), cfg),
        robot_side: Side::of(primary.offset(robot.position())),
        primary,
    }
}

/// The initial row from the confirmed trunks of `table`, seen from a robot at `robot` (paper,
/// Section III-A, Fig. 4; or the robust variant, per `cfg.method`).
pub fn estimate<const N: usize>(
    table: &TrunkTable<N>,
    robot: Pose2,
    cfg: &RowConfig,
) -> Result<RowEstimate, RowError> {
    if !robot.is_finite() {
        return Err(RowError::NonFinitePose);
    }
    let pts = confirmed_points(table);
    if (pts.len() as u32) < cfg.min_trunks {
        return Err(RowError::TooFewTrunks);
    }
    let (line, gp) = match cfg.method {
        Method::Paper => {
            let gp = closest(pts.iter(), robot.position()).ok_or(RowError::TooFewTrunks)?;
            (paper_line(&pts, gp, cfg).ok_or(RowError::NoLine)?, gp)
        }
        Method::Robust => robust_line(&pts, robot.position(), cfg).ok_or(RowError::NoLine)?,
    };
    let primary = finish(line, gp.1, &pts, robot.heading(), cfg.inlier_m);
    if primary.inliers < cfg.min_trunks && cfg.method == Method::Robust {
        return Err(RowError::NoLine);
    }
    Ok(assemble(primary, &pts, robot, cfg))
}

/// Re-estimates the row while walking ("the higher level control updates the vector for
/// possible deviances of grapevines as the robot moves along the row").
///
/// Robust: a TLS fit of the confirmed trunks within `inlier_m` of the previous line and within
/// `local_window_m` along it from the robot, anchored at the inlier nearest the robot. Paper:
/// [`estimate`] again, accepted only if parallel to the previous line within
/// `parallel_tol_rad`. Either way, when nothing better is found the previous row is kept.
pub fn refine<const N: usize>(
    prev: &RowEstimate,
    table: &TrunkTable<N>,
    robot: Pose2,
    cfg: &RowConfig,
) -> Result<RowEstimate, RowError> {
    if !robot.is_finite() {
        return Err(RowError::NonFinitePose);
    }
    let pts = confirmed_points(table);
    let old = &prev.primary;
    let cos_tol = libm::cosf(cfg.parallel_tol_rad);
    let parallel = |l: &Line| l.dir.0 * old.dir.0 + l.dir.1 * old.dir.1 >= cos_tol;
    let primary = match cfg.method {
        Method::Paper => match estimate(table, robot, cfg) {
            Ok(e) if parallel(&e.primary) => Some(e.primary),
            _ => None,
        },
        Method::Robust => {
            let at = old.along(robot.position());
            // The trunks within the window along the row, each with its place along and off
            // the previous line, computed once for the passes below.
            let mut local: Vec<(TrunkId, Point2, f32, f32), N> = Vec::new();
            for &(id, p) in pts.iter() {
                let a = old.along(p);
                if (a - at).abs() <= cfg.local_window_m {
                    // Cannot fail: `local` holds a subset of `pts`, at most N.
                    let _ = local.push((id, p, a, old.offset(p)));
                }
            }
            let anchor = local
                .iter()
                .filter(|l| l.3.abs() <= cfg.inlier_m)
                .min_by(|a, b| {
                    a.1.distance_sq(robot.position())
                        .total_cmp(&b.1.distance_sq(robot.position()))
                });
            // Ahead of the anchor the gate widens by tan(parallel_tol) per metre, so trunks after
            // a bend of up to that angle are admitted and the fit turns with the row; behind it
            // the gate stays `inlier_m`. The fit is then redone on the strict inliers of the
            // fitted line, which drops a lone distractor the wide gate let in.
            let a0 = anchor.map_or(at, |l| l.2);
            let spread = libm::tanf(cfg.parallel_tol_rad);
            let first = tls(local
                .iter()
                .filter(|l| l.3.abs() <= cfg.inlier_m + spread * (l.2 - a0).max(0.0))
                .map(|l| l.1));
            let second = first.and_then(|(c, d)| {
                let l = Line::through(c, d, TrunkId(0));
                tls(local
                    .iter()
                    .map(|x| x.1)
                    .filter(|p| l.offset(*p).abs() <= cfg.inlier_m))
            });
            let anchor = anchor.map(|l| (l.0, l.1));
            match (anchor, second) {
                (Some((id, pa)), Some((c, d))) => {
                    let line = finish(Line::through(c, d, id), pa, &pts, old.dir, cfg.inlier_m);
                    parallel(&line).then_some(line)
                }
                _ => None,
            }
        }
    };
    let primary = primary.unwrap_or(*old);
    Ok(assemble(primary, &pts, robot, cfg))
}

#[cfg(test)]
#[path = "row_tests.rs"]
mod tests;
