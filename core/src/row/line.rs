//! The directed line that the row estimation works with (paper, eq. (2) and Fig. 4, and the
//! robust fit; [`super`]): a line on the `odom` ground plane with its anchor trunk and inlier
//! count, the side of it a point lies on, and the pieces every row fit is made of: the
//! confirmed trunks gathered on the stack, a total-least-squares fit (the principal axis of
//! the points' 2×2 covariance, in closed form), orienting a direction along a reference,
//! finishing a line (oriented, its origin at the anchor's projection, its inliers counted), and
//! the trunk nearest the robot. No allocation.

use crate::cluster::{TrunkId, TrunkTable};
use crate::geometry::Point2;
use heapless::Vec;

/// Which side of a line a point is on, looking along the line's direction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Side {
    /// Left (positive offset).
    Left,
    /// Right (negative offset).
    Right,
}

impl Side {
    /// +1 for left, −1 for right.
    pub const fn sign(self) -> f32 {
        match self {
            Side::Left => 1.0,
            Side::Right => -1.0,
        }
    }
    pub(super) fn of(offset: f32) -> Self {
        if offset >= 0.0 {
            Side::Left
        } else {
            Side::Right
        }
    }
}

/// A directed line on the ground plane of `odom`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Line {
    /// A point on the line (the anchor trunk projected onto it), metres.
    pub origin: Point2,
    /// Unit direction (dx, dy).
    pub dir: (f32, f32),
    /// Trunks on the line.
    pub inliers: u32,
    /// The trunk the line was anchored at (the paper's `gp` for the primary line).
    pub anchor: TrunkId,
}

impl Line {
    /// The angle of the line to the `odom` x axis, radians (the paper's "angle of the row's
    /// vector to the world frame").
    pub fn yaw(&self) -> f32 {
        libm::atan2f(self.dir.1, self.dir.0)
    }
    /// Signed distance of `p` from the line, metres, positive on the left.
    pub fn offset(&self, p: Point2) -> f32 {
        self.dir.0 * (p.y - self.origin.y) - self.dir.1 * (p.x - self.origin.x)
    }
    /// Position of `p` along the line from `origin`, metres.
    pub fn along(&self, p: Point2) -> f32 {
        self.dir.0 * (p.x - self.origin.x) + self.dir.1 * (p.y - self.origin.y)
    }
    /// Unit normal pointing left, (−dy, dx).
    pub fn normal(&self) -> (f32, f32) {
        (-self.dir.1, self.dir.0)
    }
    pub(super) fn through(origin: Point2, dir: (f32, f32), anchor: TrunkId) -> Self {
        Line {
            origin,
            dir,
            inliers: 0,
            anchor,
        }
    }
}

pub(super) type Points<const N: usize> = Vec<(TrunkId, Point2), N>;

pub(super) fn confirmed_points<const N: usize>(table: &TrunkTable<N>) -> Points<N> {
    let mut v = Vec::new();
    for t in table.confirmed() {
        // Cannot fail: the table holds at most N trunks.
        let _ = v.push((t.id(), t.position()));
    }
    v
}

pub(super) fn unit(dx: f32, dy: f32) -> Option<(f32, f32)> {
    let n = libm::hypotf(dx, dy);
    (n > 1e-6 && n.is_finite()).then(|| (dx / n, dy / n))
}

/// Total-least-squares direction of `pts` (principal axis of their covariance) and centroid.
pub(super) fn tls(pts: impl Iterator<Item = Point2> + Clone) -> Option<(Point2, (f32, f32))> {
    let (mut n, mut sx, mut sy) = (0u32, 0.0f32, 0.0f32);
    for p in pts.clone() {
        n += 1;
        sx += p.x;
        sy += p.y;
    }
    if n < 2 {
        return None;
    }
    let c = Point2::new(sx / n as f32, sy / n as f32);
    let (mut xx, mut xy, mut yy) = (0.0f32, 0.0f32, 0.0f32);
    for p in pts {
        let (dx, dy) = (p.x - c.x, p.y - c.y);
        xx += dx * dx;
        xy += dx * dy;
        yy += dy * dy;
    }
    // The principal axis in closed form: the larger eigenvalue
    // λ = (xx + yy)/2 + √(((xx − yy)/2)² + xy²), and of its two eigenvector forms
    // (xy, λ − xx) and (λ − yy, xy) the longer, which is the better conditioned.
    let half = 0.5 * (xx - yy);
    let lambda = 0.5 * (xx + yy) + libm::sqrtf(half * half + xy * xy);
    let (v1, v2) = ((xy, lambda - xx), (lambda - yy, xy));
    let v = if v1.0 * v1.0 + v1.1 * v1.1 >= v2.0 * v2.0 + v2.1 * v2.1 {
        v1
    } else {
        v2
    };
    unit(v.0, v.1).map(|d| (c, d))
}

/// Orients `dir` so it does not point against `reference`.
pub(super) fn orient(dir: (f32, f32), reference: (f32, f32)) -> (f32, f32) {
    if dir.0 * reference.0 + dir.1 * reference.1 < 0.0 {
        (-dir.0, -dir.1)
    } else {
        dir
    }
}

/// Finishes a line: orientation, origin at the anchor's projection, inlier count.
pub(super) fn finish<const N: usize>(
    mut line: Line,
    anchor: Point2,
    pts: &Points<N>,
    reference: (f32, f32),
    inlier_m: f32,
) -> Line {
    line.dir = orient(line.dir, reference);
    let a = line.along(anchor);
    line.origin = Point2::new(
        line.origin.x + a * line.dir.0,
        line.origin.y + a * line.dir.1,
    );
    line.inliers = pts
        .iter()
        .filter(|(_, p)| line.offset(*p).abs() <= inlier_m)
        .count() as u32;
    line
}

/// The point of `pts` nearest to `robot` (the first of equals).
pub(super) fn closest<'a>(
    pts: impl Iterator<Item = &'a (TrunkId, Point2)>,
    robot: Point2,
) -> Option<(TrunkId, Point2)> {
    pts.copied()
        .min_by(|a, b| a.1.distance_sq(robot).total_cmp(&b.1.distance_sq(robot)))
}
