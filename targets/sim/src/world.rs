//! The simulated vineyard: where every vine, ball and post truly is, and which rows the robot
//! is meant to visit.
//!
//! Rows run along +x from x = 0, parallel to a centre line that turns by `bend_rad` over the
//! row's length. Aisle `a` is centred at lateral offset `−a · row_spacing`; the robot walks
//! aisle 0 along +x, aisle 1 back along −x, and so on, and visits the row on its left: row 0
//! (offset +row_spacing/2) in aisle 0, row 2 in aisle 1. With `both_sides`, the rows on the
//! other side of each aisle are generated too.

use crate::scenario::{ObjectKind, World};
use vinepilot_hal::fault::SplitMix64;

/// One object of the world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Thing {
    /// Position in the world frame, metres.
    pub x: f64,
    /// Position in the world frame, metres.
    pub y: f64,
    /// What it is.
    pub kind: ObjectKind,
    /// The row it stands in (`None` for explicitly placed objects).
    pub row: Option<usize>,
    /// Row tangent at the object (walking direction of aisle 0), radians.
    pub tangent: f64,
}

/// An aisle to walk: where to start, and the row to visit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aisle {
    /// Start pose (x, y metres, yaw radians) in the world frame.
    pub start: crate::pose::SimPose,
    /// The row visited from this aisle.
    pub row: usize,
    /// +1 if the robot walks along +s (aisle 0), −1 if back.
    pub direction: f64,
}

/// The whole truth.
#[derive(Clone, Debug, PartialEq)]
pub struct Truth {
    /// Every object.
    pub things: Vec<Thing>,
    /// The aisles, in walking order.
    pub aisles: Vec<Aisle>,
    /// The rows the robot is meant to visit.
    pub target_rows: Vec<usize>,
}

/// A point on the centre line at arc length `s`, and its tangent.
fn centre(s: f64, length: f64, bend: f64) -> (f64, f64, f64) {
    if bend.abs() < 1e-9 {
        return (s, 0.0, 0.0);
    }
    // A circular arc turning by `bend` over `length`: radius R = length / bend.
    let r = length / bend;
    let th = s / r;
    (r * th.sin(), r * (1.0 - th.cos()), th)
}

impl Truth {
    /// Builds the world of `w`, drawing jitter and missing vines from `rng`.
    pub fn build(w: &World, rng: &mut SplitMix64) -> Truth {
        let mut u = || rng.unit_f32() as f64;
        if !w.objects.is_empty() {
            let things = w
                .objects
                .iter()
                .map(|o| Thing {
                    x: o.x_m,
                    y: o.y_m,
                    kind: o.kind,
                    row: (o.kind != ObjectKind::Post).then_some(0),
                    tangent: 0.0,
                })
                .collect();
            let first_y = w.objects.iter().map(|o| o.y_m).fold(0.0, f64::max);
            let start = crate::pose::SimPose::new(-2.0, first_y - 0.9, 0.0);
            return Truth {
                things,
                aisles: vec![Aisle {
                    start,
                    row: 0,
                    direction: 1.0,
                }],
                target_rows: vec![0],
            };
        }
        let n = w.vines_per_row as usize;
        let length = (n.max(2) - 1) as f64 * w.spacing_m;
        let rs = w.row_spacing_m;
        let aisles: Vec<Aisle> = (0..w.aisles as usize)
            .map(|a| {
                let (dir, row) = (
                    if a % 2 == 0 { 1.0 } else { -1.0 },
                    if a % 2 == 0 { a } else { a + 1 },
                );
                // Start 2 m before the row's first vine, a little toward the visited row.
                let s0 = if dir > 0.0 { -2.0 } else { length + 2.0 };
                let (cx, cy, th) = centre(s0.clamp(0.0, length), length, w.bend_rad);
                let (tx, ty) = (th.cos(), th.sin());
                let ds = s0 - s0.clamp(0.0, length);
                let lateral = -(a as f64) * rs + dir * 0.2 * rs;
                let (x, y) = (cx + tx * ds - ty * lateral, cy + ty * ds + tx * lateral);
                let yaw = if dir > 0.0 {
                    th
                } else {
                    th + std::f64::consts::PI
                };
                Aisle {
                    start: crate::pose::SimPose::new(x, y, yaw),
                    row,
                    direction: dir,
                }
            })
            .collect();
        let target_rows: Vec<usize> = aisles.iter().map(|a| a.row).collect();
        let rows: Vec<usize> = if w.both_sides {
            (0..=w.aisles as usize).collect()
        } else {
            target_rows.clone()
        };
        let kind = if w.kind == ObjectKind::Post {
            ObjectKind::Vine
        } else {
            w.kind
        };
        let mut things = Vec::new();
        for &r in &rows {
            let lateral = rs / 2.0 - r as f64 * rs;
            for i in 0..n {
                let s = i as f64 * w.spacing_m;
                let (cx, cy, th) = centre(s, length, w.bend_rad);
                let (jx, jy) = (
                    (u() * 2.0 - 1.0) * w.jitter_m,
                    (u() * 2.0 - 1.0) * w.jitter_m,
                );
                let missing = u() < w.missing;
                if !missing {
                    things.push(Thing {
                        x: cx - th.sin() * lateral + jx,
                        y: cy + th.cos() * lateral + jy,
                        kind,
                        row: Some(r),
                        tangent: th,
                    });
                }
                if w.posts_every > 0 && (i + 1) % w.posts_every as usize == 0 && i + 1 < n {
                    let (px, py, pth) = centre(s + w.spacing_m / 2.0, length, w.bend_rad);
                    things.push(Thing {
                        x: px - pth.sin() * lateral,
                        y: py + pth.cos() * lateral,
                        kind: ObjectKind::Post,
                        row: None,
                        tangent: pth,
                    });
                }
            }
        }
        Truth {
            things,
            aisles,
            target_rows,
        }
    }

    /// The vines (or balls) the robot is meant to visit, with their index in `things`.
    pub fn targets(&self) -> impl Iterator<Item = (usize, &Thing)> + '_ {
        self.things.iter().enumerate().filter(|(_, t)| {
            t.kind != ObjectKind::Post && t.row.is_some_and(|r| self.target_rows.contains(&r))
        })
    }

    /// The ideal goal abreast of target `t` for a robot `offset_d` metres off the row on the
    /// aisle side, heading the walking direction.
    pub fn ideal_goal(&self, t: &Thing, offset_d: f64) -> crate::pose::SimPose {
        let aisle = self
            .aisles
            .iter()
            .find(|a| Some(a.row) == t.row)
            .copied()
            .unwrap_or(Aisle {
                start: crate::pose::SimPose::new(0.0, 0.0, 0.0),
                row: 0,
                direction: 1.0,
            });
        let yaw = if aisle.direction > 0.0 {
            t.tangent
        } else {
            t.tangent + std::f64::consts::PI
        };
        // The aisle side of the visited row is to the robot's right (it visits its left row).
        let (nx, ny) = (yaw.sin(), -yaw.cos());
        crate::pose::SimPose::new(
            t.x + offset_d * nx,
            t.y + offset_d * ny,
            vinepilot_core::geometry::wrap_angle(yaw as f32) as f64,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_straight_row_with_posts_and_both_sides() {
        let w = World {
            vines_per_row: 10,
            jitter_m: 0.0,
            posts_every: 5,
            ..World::default()
        };
        let t = Truth::build(&w, &mut SplitMix64::new(1));
        let vines = t
            .things
            .iter()
            .filter(|t| t.kind == ObjectKind::Vine)
            .count();
        let posts = t
            .things
            .iter()
            .filter(|t| t.kind == ObjectKind::Post)
            .count();
        assert_eq!((vines, posts), (20, 2));
        assert_eq!(t.targets().count(), 10);
        let (_, first) = t.targets().next().unwrap();
        assert_eq!((first.x, first.y), (0.0, 1.25));
        let g = t.ideal_goal(first, 0.9);
        assert!(
            (g.x_m - 0.0).abs() < 1e-9 && (g.y_m - 0.35).abs() < 1e-9 && g.yaw_rad.abs() < 1e-9,
            "{g:?}"
        );
        assert_eq!(t.aisles[0].start, crate::pose::SimPose::new(-2.0, 0.5, 0.0));
    }

    #[test]
    fn two_aisles_visit_the_left_row_of_each() {
        let w = World {
            vines_per_row: 4,
            aisles: 2,
            jitter_m: 0.0,
            ..World::default()
        };
        let t = Truth::build(&w, &mut SplitMix64::new(1));
        assert_eq!(t.target_rows, vec![0, 2]);
        let a1 = t.aisles[1];
        assert!((a1.start.yaw_rad - std::f64::consts::PI).abs() < 1e-9);
        let row2 = t.targets().find(|(_, v)| v.row == Some(2)).unwrap().1;
        let g = t.ideal_goal(row2, 0.9);
        assert!(
            (g.y_m - (row2.y + 0.9)).abs() < 1e-9,
            "the goal is on the aisle side: {g:?} for {row2:?}"
        );
    }

    #[test]
    fn a_bent_row_turns_by_its_bend() {
        let w = World {
            vines_per_row: 11,
            bend_rad: 0.4,
            jitter_m: 0.0,
            both_sides: false,
            ..World::default()
        };
        let t = Truth::build(&w, &mut SplitMix64::new(1));
        let last = t.targets().last().unwrap().1;
        assert!((last.tangent - 0.4).abs() < 1e-9);
    }
}
