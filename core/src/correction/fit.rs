//! The robust fit behind the landmark correction: association of a frame's observations with
//! the anchors, a weighted least-squares fit (shift, a small turn, and a common radial offset
//! under a prior; or a plain 2-D Procrustes fit) trimmed of outliers, the share of it to apply,
//! and the search for an offset beyond the gate after a slip.
//!
//! Everything works on small stack buffers of at most [`CORRECTION_SAMPLES`] observations and
//! [`TRUNK_CAPACITY`] trunks; nothing allocates, nothing panics.

use super::Rigid2;
use crate::config::{CORRECTION_SAMPLES, CorrectionConfig, TRUNK_CAPACITY};
use crate::geometry::Point2;
use heapless::Vec;

/// A frame's observation in the row frame (with the current correction), and its weight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Sample {
    pub q: Point2,
    pub w: f32,
    /// Unit vector from the robot to the observation (row frame): a depth bias moves an
    /// observation along it.
    pub u: (f32, f32),
}

/// An observation associated with a confirmed trunk.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Pair {
    q: Point2,
    p: Point2,
    w: f32,
    u: (f32, f32),
}

pub(super) type Samples = Vec<Sample, CORRECTION_SAMPLES>;
pub(super) type Pairs = Vec<Pair, CORRECTION_SAMPLES>;
/// The table's trunks: position, and whether an anchor (confirmed, with enough evidence: only
/// anchors carry a fit; the others explain observations of trunks just come into view).
pub(super) type Trunks = Vec<(Point2, bool), TRUNK_CAPACITY>;

/// A weighted rigid fit that maps the observations onto their trunks: a turn by `theta` about
/// the observations' centroid `from`, then the shift that takes `from` to `to`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Fit {
    pub theta: f32,
    pub from: Point2,
    pub to: Point2,
    pub inliers: u32,
    /// The inliers' residual per axis after the fit, metres: `√(Σ r² / (2n − 3))`, the
    /// unbiased estimate for a fit of three parameters to n points in the plane.
    pub rms_m: f32,
    /// RMS distance of the observations from their centroid, metres (the turn's lever).
    pub spread_m: f32,
    /// The frame's common radial offset (toward the robot when negative), metres: the part of
    /// the residual a depth bias explains, not applied.
    pub radial_m: f32,
    /// Standard errors of the shift (per axis, metres) and of the turn (radians), from the
    /// fit's covariance; 0 when not known.
    pub shift_sigma_m: f32,
    pub turn_sigma_rad: f32,
}

impl Fit {
    /// The fit as a transform, its shift scaled by `shift` and its turn by `turn` (0–1 each):
    /// `R(turn·θ)·(x − from) + from + shift·(to − from)`.
    pub fn partial(&self, shift: f32, turn: f32) -> Rigid2 {
        // One sine and cosine: the turn, then the shift that keeps `from` where it belongs.
        let rot = Rigid2::new(0.0, 0.0, turn * self.theta);
        let r = rot.apply(self.from);
        rot.shifted(
            self.from.x + shift * (self.to.x - self.from.x) - r.x,
            self.from.y + shift * (self.to.y - self.from.y) - r.y,
        )
    }

    /// True if every number of the fit is finite.
    fn is_finite(&self) -> bool {
        self.theta.is_finite() && self.from.is_finite() && self.to.is_finite()
    }

    /// The whole fit.
    pub fn whole(&self) -> Rigid2 {
        self.partial(1.0, 1.0)
    }

    /// The length of the fit's shift, metres.
    pub fn shift_m(&self) -> f32 {
        self.from.distance(self.to)
    }

    /// The shares of the shift and of the turn to apply when tracking. Each is `floor` while
    /// the estimate is within three of its standard errors of zero (σ = `rms_m / √inliers` per
    /// axis for the shift, that over `spread_m` for the turn: noise alone passes three σ in
    /// about one frame in a hundred), rises linearly to 1 at four, and is 1 beyond: a
    /// correction buried in the frame's noise moves by the floor, one well above it (drift that
    /// has built up, the start of a slip) is applied whole.
    pub fn gains(&self, floor: f32, least_m: f32) -> (f32, f32) {
        let sigma = if self.shift_sigma_m > 0.0 {
            self.shift_sigma_m
        } else {
            self.rms_m / libm::sqrtf(self.inliers.max(1) as f32)
        };
        let share = |value: f32, sigma: f32, lever: f32| {
            if value.abs() * lever < least_m {
                return floor;
            }
            if sigma.is_nan() || sigma <= 0.0 {
                return 1.0;
            }
            let z = value.abs() / sigma;
            // max/min rather than clamp: clamp's bounds check would pull float formatting
            // into the firmware (its panic message prints the bounds).
            (floor + (1.0 - floor) * (z - 3.0)).max(floor).min(1.0)
        };
        let turn_sigma = if self.turn_sigma_rad > 0.0 {
            self.turn_sigma_rad
        } else if self.spread_m > 0.0 {
            sigma / self.spread_m
        } else {
            f32::INFINITY
        };
        (
            share(self.shift_m(), sigma, 1.0),
            share(self.theta, turn_sigma, self.spread_m),
        )
    }
}

/// The squared distance from `q` to the nearest trunk, and the nearest confirmed trunk with
/// its squared distance.
pub(super) fn nearest(trunks: &[(Point2, bool)], q: Point2) -> (f32, Option<(Point2, f32)>) {
    let (mut any, mut confirmed) = (f32::INFINITY, None::<(Point2, f32)>);
    for &(p, c) in trunks {
        let d2 = p.distance_sq(q);
        any = any.min(d2);
        if c && confirmed.is_none_or(|(_, b)| d2 < b) {
            confirmed = Some((p, d2));
        }
    }
    (any, confirmed)
}

/// How a frame's samples, shifted by some offset, meet the table.
pub(super) struct Association {
    /// Samples paired with their nearest confirmed trunk within `gate_m` (the pair keeps the
    /// unshifted sample).
    pub pairs: Pairs,
    /// Samples with some trunk (confirmed or tentative) within `gate_m`: explained.
    pub explained: u32,
    /// Samples with some trunk within `search_m`: the frame's part that the table covers.
    pub near: u32,
}

/// The samples, shifted by `shift`, against the trunks.
pub(super) fn associate(
    samples: &[Sample],
    trunks: &[(Point2, bool)],
    shift: Point2,
    cfg: &CorrectionConfig,
) -> Association {
    let (g2, r2) = (cfg.gate_m * cfg.gate_m, cfg.search_m * cfg.search_m);
    let mut a = Association {
        pairs: Pairs::new(),
        explained: 0,
        near: 0,
    };
    for s in samples {
        let (any, confirmed) = nearest(trunks, Point2::new(s.q.x + shift.x, s.q.y + shift.y));
        a.near += u32::from(any <= r2);
        a.explained += u32::from(any <= g2);
        if let Some((p, d2)) = confirmed
            && d2 <= g2
        {
            // Cannot fail: at most one pair per sample.
            let _ = a.pairs.push(Pair {
                q: s.q,
                p,
                w: s.w,
                u: s.u,
            });
        }
    }
    a
}

/// Weighted Procrustes over the pairs that `keep` admits: the turn is fitted only when the
/// observations spread at least `cfg.yaw_spread_m` (RMS about their centroid), and is clamped
/// to `cfg.max_yaw_rad`.
fn procrustes(pairs: &[Pair], keep: &[bool], cfg: &CorrectionConfig) -> Option<Fit> {
    let used = || pairs.iter().zip(keep).filter(|(_, k)| **k).map(|(p, _)| p);
    let (mut w, mut qx, mut qy, mut px, mut py) = (0.0f32, 0.0f32, 0.0f32, 0.0f32, 0.0f32);
    for p in used() {
        w += p.w;
        qx += p.w * p.q.x;
        qy += p.w * p.q.y;
        px += p.w * p.p.x;
        py += p.w * p.p.y;
    }
    if !(w > 0.0 && w.is_finite()) {
        return None;
    }
    let (from, to) = (Point2::new(qx / w, qy / w), Point2::new(px / w, py / w));
    let (mut cross, mut dot, mut spread) = (0.0f32, 0.0f32, 0.0f32);
    for p in used() {
        let (ax, ay) = (p.q.x - from.x, p.q.y - from.y);
        let (bx, by) = (p.p.x - to.x, p.p.y - to.y);
        cross += p.w * (ax * by - ay * bx);
        dot += p.w * (ax * bx + ay * by);
        spread += p.w * (ax * ax + ay * ay);
    }
    let theta = if spread / w >= cfg.yaw_spread_m * cfg.yaw_spread_m {
        libm::atan2f(cross, dot)
            .max(-cfg.max_yaw_rad)
            .min(cfg.max_yaw_rad)
    } else {
        0.0
    };
    let fit = Fit {
        theta,
        from,
        to,
        inliers: 0,
        rms_m: 0.0,
        spread_m: libm::sqrtf(spread / w),
        radial_m: 0.0,
        shift_sigma_m: 0.0,
        turn_sigma_rad: 0.0,
    };
    fit.is_finite().then_some(fit)
}

/// Linear least squares for a small correction plus a common radial offset: each residual
/// `p − q` is modelled as `t + θ·J(q − c) + β·u` (`J` the quarter turn, `c` the weighted
/// centroid, `u` the direction from the robot). The turn is left out when the observations
/// spread less than `cfg.yaw_spread_m`. Returns the fit with β and the standard errors from
/// the covariance `σ² (AᵀWA)⁻¹`, σ estimated later from the residuals (here: per unit σ).
fn radial(pairs: &[Pair], keep: &[bool], cfg: &CorrectionConfig) -> Option<Fit> {
    use nalgebra::{Matrix4, Vector4};
    let used = || pairs.iter().zip(keep).filter(|(_, k)| **k).map(|(p, _)| p);
    let (mut w, mut cx, mut cy, mut n) = (0.0f32, 0.0f32, 0.0f32, 0u32);
    for p in used() {
        w += p.w;
        cx += p.w * p.q.x;
        cy += p.w * p.q.y;
        n += 1;
    }
    if !(w > 0.0 && w.is_finite()) || n < 2 {
        return None;
    }
    let c = Point2::new(cx / w, cy / w);
    let mut spread = 0.0f32;
    for p in used() {
        spread += p.w * c.distance_sq(p.q);
    }
    let turn = spread / w >= cfg.yaw_spread_m * cfg.yaw_spread_m;
    // Normalised weights (mean 1), so that the covariance is in the residual's units.
    let k = n as f32 / w;
    // The normal equations Σ w (gₓgₓᵀ + g_y g_yᵀ) x = Σ w (gₓ rₓ + g_y r_y), with
    // gₓ = (1, 0, jₓ, uₓ) and g_y = (0, 1, j_y, u_y): their ten distinct sums.
    let (mut sw, mut sjx, mut sjy, mut sux, mut suy) = (0.0f32, 0.0f32, 0.0f32, 0.0f32, 0.0f32);
    let (mut sjj, mut sju, mut suu) = (0.0f32, 0.0f32, 0.0f32);
    let (mut brx, mut bry, mut bj, mut bu) = (0.0f32, 0.0f32, 0.0f32, 0.0f32);
    for p in used() {
        let wi = p.w * k;
        let (ax, ay) = (p.q.x - c.x, p.q.y - c.y);
        let (rx, ry) = (p.p.x - p.q.x, p.p.y - p.q.y);
        // Without a turn its column is 0 (and its unknown pinned below).
        let (jx, jy) = if turn { (-ay, ax) } else { (0.0, 0.0) };
        let (ux, uy) = p.u;
        sw += wi;
        sjx += wi * jx;
        sjy += wi * jy;
        sux += wi * ux;
        suy += wi * uy;
        sjj += wi * (jx * jx + jy * jy);
        sju += wi * (jx * ux + jy * uy);
        suu += wi * (ux * ux + uy * uy);
        brx += wi * rx;
        bry += wi * ry;
        bj += wi * (jx * rx + jy * ry);
        bu += wi * (ux * rx + uy * ry);
    }
    #[rustfmt::skip]
    let mut a = Matrix4::new(
        sw,  0.0, sjx, sux,
        0.0, sw,  sjy, suy,
        sjx, sjy, sjj, sju,
        sux, suy, sju, suu,
    );
    let b = Vector4::new(brx, bry, bj, bu);
    // A prior on the radial offset (ridge): it is a bias of centimetres, and where the frame's
    // directions cannot tell it from a shift along the row it stays near 0.
    a.m44 += RADIAL_RIDGE * n as f32;
    if !turn {
        // No turn: its row and column are 0; a 1 on the diagonal pins its unknown to 0.
        a.m33 = 1.0;
    }
    let inv = a.try_inverse()?;
    let x = inv * b;
    if !x.iter().all(|v| v.is_finite()) {
        return None;
    }
    let theta = x.z.max(-cfg.max_yaw_rad).min(cfg.max_yaw_rad);
    let fit = Fit {
        theta,
        from: c,
        to: Point2::new(c.x + x.x, c.y + x.y),
        inliers: 0,
        rms_m: 0.0,
        spread_m: libm::sqrtf(spread / w),
        radial_m: x.w,
        shift_sigma_m: libm::sqrtf(((inv.m11 + inv.m22) * 0.5).max(0.0)),
        turn_sigma_rad: if turn {
            libm::sqrtf(inv.m33.max(0.0))
        } else {
            0.0
        },
    };
    fit.is_finite().then_some(fit)
}

impl Fit {
    /// Where the model puts the pair's observation: the rigid part, plus the radial offset.
    fn model(&self, rigid: &Rigid2, p: &Pair) -> Point2 {
        let q = rigid.apply(p.q);
        Point2::new(q.x + self.radial_m * p.u.0, q.y + self.radial_m * p.u.1)
    }
}

/// Weight of the radial offset's prior, per observation (its prior standard deviation is about
/// the residual's over √this).
const RADIAL_RIDGE: f32 = 0.25;

/// The fit the configuration asks for.
fn fit_once(pairs: &[Pair], keep: &[bool], cfg: &CorrectionConfig) -> Option<Fit> {
    if cfg.radial_bias {
        radial(pairs, keep, cfg).filter(|f| f.radial_m.abs() <= cfg.gate_m * 0.5)
    } else {
        procrustes(pairs, keep, cfg)
    }
}

/// The fit of `pairs`, trimmed: a first fit over all of them, then a second over those whose
/// residual is within `max(inlier_m, 3 × the median residual)`. `None` when fewer than
/// `min_inliers` pairs end within `inlier_m` of their trunk.
pub(super) fn robust_fit(pairs: &[Pair], cfg: &CorrectionConfig) -> Option<Fit> {
    if (pairs.len() as u32) < cfg.min_inliers {
        return None;
    }
    let mut keep: Vec<bool, CORRECTION_SAMPLES> = Vec::new();
    for _ in pairs {
        let _ = keep.push(true);
    }
    // The first pass only sorts out the outliers: the plain rigid fit does that as well, for
    // less work than the fit with the radial offset.
    let first = procrustes(pairs, &keep, cfg)?;
    let rigid = first.whole();
    let mut res: Vec<f32, CORRECTION_SAMPLES> = Vec::new();
    for p in pairs {
        let _ = res.push(first.model(&rigid, p).distance(p.p));
    }
    let mut sorted = res.clone();
    let mid = sorted.len() / 2;
    sorted.select_nth_unstable_by(mid, f32::total_cmp);
    let median = sorted.get(mid).copied().unwrap_or(0.0);
    let limit = cfg.inlier_m.max(3.0 * median);
    for (k, r) in keep.iter_mut().zip(&res) {
        *k = *r <= limit;
    }
    let mut fit = fit_once(pairs, &keep, cfg)?;
    let t = fit.whole();
    let (mut n, mut sum2) = (0u32, 0.0f32);
    for p in pairs {
        let d2 = fit.model(&t, p).distance_sq(p.p);
        if d2 <= cfg.inlier_m * cfg.inlier_m {
            n += 1;
            sum2 += d2;
        }
    }
    let params = if cfg.radial_bias { 4 } else { 3 };
    fit.inliers = n;
    fit.rms_m = libm::sqrtf(sum2 / (2 * n).saturating_sub(params).max(1) as f32);
    if cfg.radial_bias {
        // The covariance was per unit σ; the residual gives σ.
        fit.shift_sigma_m *= fit.rms_m;
        fit.turn_sigma_rad *= fit.rms_m;
    }
    (n >= cfg.min_inliers).then_some(fit)
}
