//! Rigid transforms of the ground plane: the `odom → row` correction and the pieces it is made
//! of (a heading turn and a shift), with their composition and inverse.

use crate::geometry::{Point2, Pose2, wrap_angle};

/// A rigid transform of the ground plane, `p ↦ R(yaw)·p + (x, y)`: metres and radians. The
/// rotation's cosine and sine are computed once, when it is made.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Rigid2 {
    x: f32,
    y: f32,
    yaw: f32,
    c: f32,
    s: f32,
}

impl Default for Rigid2 {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Rigid2 {
    /// The transform that moves nothing.
    pub const IDENTITY: Rigid2 = Rigid2 {
        x: 0.0,
        y: 0.0,
        yaw: 0.0,
        c: 1.0,
        s: 0.0,
    };

    /// Rotation by `yaw` radians (wrapped to (−π, π]) about the origin, then a shift by
    /// (`x`, `y`) metres.
    pub fn new(x: f32, y: f32, yaw: f32) -> Self {
        let yaw = wrap_angle(yaw);
        Self {
            x,
            y,
            yaw,
            c: libm::cosf(yaw),
            s: libm::sinf(yaw),
        }
    }

    /// The same rotation with the translation (`x`, `y`) metres instead (no new sine or
    /// cosine).
    pub fn shifted(&self, x: f32, y: f32) -> Self {
        Self { x, y, ..*self }
    }

    /// The transform that takes a robot's body frame to the frame its pose is given in
    /// (`base_link → odom` for an odometry pose).
    pub fn of_pose(p: Pose2) -> Self {
        Self::new(p.x, p.y, p.yaw)
    }

    /// The shift, metres.
    pub const fn translation(&self) -> (f32, f32) {
        (self.x, self.y)
    }

    /// The heading turn, radians in (−π, π].
    pub const fn yaw(&self) -> f32 {
        self.yaw
    }

    /// True if every number is finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.yaw.is_finite()
    }

    /// `R·p + t`.
    pub fn apply(&self, p: Point2) -> Point2 {
        Point2::new(
            self.c * p.x - self.s * p.y + self.x,
            self.s * p.x + self.c * p.y + self.y,
        )
    }

    /// `Rᵀ·(p − t)`: the point that [`Rigid2::apply`] maps to `p`.
    pub fn apply_inverse(&self, p: Point2) -> Point2 {
        let (dx, dy) = (p.x - self.x, p.y - self.y);
        Point2::new(self.c * dx + self.s * dy, -self.s * dx + self.c * dy)
    }

    /// A pose carried by the transform: its position mapped, its heading turned.
    pub fn apply_pose(&self, p: Pose2) -> Pose2 {
        let q = self.apply(p.position());
        Pose2::new(q.x, q.y, wrap_angle(p.yaw + self.yaw))
    }

    /// The pose that [`Rigid2::apply_pose`] maps to `p`.
    pub fn apply_inverse_pose(&self, p: Pose2) -> Pose2 {
        let q = self.apply_inverse(p.position());
        Pose2::new(q.x, q.y, wrap_angle(p.yaw - self.yaw))
    }

    /// `after ∘ self`: first this transform, then `after`.
    pub fn then(&self, after: &Rigid2) -> Rigid2 {
        let t = after.apply(Point2::new(self.x, self.y));
        Rigid2::new(t.x, t.y, self.yaw + after.yaw)
    }

    /// The inverse transform.
    pub fn inverse(&self) -> Rigid2 {
        let t = self.apply_inverse(Point2::new(0.0, 0.0));
        Rigid2::new(t.x, t.y, -self.yaw)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Point2, b: Point2) -> bool {
        a.distance(b) < 1e-5
    }

    #[test]
    fn apply_inverse_and_composition_agree() {
        let a = Rigid2::new(1.0, -2.0, 0.3);
        let b = Rigid2::new(-0.5, 0.25, -1.1);
        let p = Point2::new(3.0, 4.0);
        assert!(close(a.apply_inverse(a.apply(p)), p));
        assert!(close(a.inverse().apply(a.apply(p)), p));
        assert!(close(a.then(&b).apply(p), b.apply(a.apply(p))));
        // A quarter turn then a shift, worked by hand: (3, 4) → (−4, 3) → (−3, 1).
        let q = Rigid2::new(1.0, -2.0, core::f32::consts::FRAC_PI_2).apply(p);
        assert!(close(q, Point2::new(-3.0, 1.0)), "{q:?}");
    }

    #[test]
    fn poses_turn_with_the_transform() {
        let t = Rigid2::new(0.0, 1.0, 0.5);
        let p = Pose2::new(2.0, 0.0, 3.0);
        let q = t.apply_pose(p);
        assert!((q.yaw - wrap_angle(3.5)).abs() < 1e-6);
        let back = t.apply_inverse_pose(q);
        assert!(close(back.position(), p.position()) && (back.yaw - p.yaw).abs() < 1e-5);
        // The body frame of a pose maps the body origin onto the pose.
        assert!(close(
            Rigid2::of_pose(p).apply(Point2::new(0.0, 0.0)),
            p.position()
        ));
        assert_eq!(
            Rigid2::IDENTITY.apply(Point2::new(1.5, -2.0)),
            Point2::new(1.5, -2.0)
        );
    }
}
