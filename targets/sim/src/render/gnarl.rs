//! Gnarled trunks for the field scenes (`Style::gnarl`): a vine's trunk as a stack of
//! cylinder pieces whose joints bend off the straight axis and whose radii vary, while the
//! trellis posts stay straight. The paper's detector failed on what it had not seen (section
//! V); a trunk model trained on straight trunks alone has nothing but colour and grain to tell
//! a trunk from a wood post, which real rows do not ask of it.

use super::{Prim, Shape, hash};

/// How far a gnarled trunk's piece reaches down into the piece below it, m. The pieces are
/// open tubes: the overlap hides the joint from most views, but a ray steep enough to pass a
/// step in radius within it still slips through the rim (a crescent about 1 px high, on
/// trunks within about 1.2 m of a low camera; left so, as the shipped model's scenes are).
const JOINT_OVERLAP_M: f64 = 0.015;

/// Pieces of a trunk whose joints bend off `straight`'s axis and whose radii vary (each piece
/// reaching [`JOINT_OVERLAP_M`] into the one below); its foot and top stay where the straight
/// trunk's are, so the cordon and the canopy do not move.
pub(super) fn gnarled(
    out: &mut Vec<Prim>,
    straight: &Prim,
    (ct, st): (f64, f64),
    gnarl: f64,
    i: usize,
    seed: u64,
) {
    const PIECES: usize = 4;
    let Shape::Cylinder { r, h, lx, ly, .. } = straight.shape else {
        out.push(*straight);
        return;
    };
    let g = |j: i64| hash(i as i64, 400 + j, seed);
    // The joints: heights, and the axis' offsets from the straight one (m).
    let mut nodes = [(0.0, 0.0, 0.0); PIECES + 1];
    for (k, n) in nodes.iter_mut().enumerate() {
        let kk = k as i64;
        let inner = k > 0 && k < PIECES;
        let z = if inner {
            h * (k as f64 + 0.3 * (g(3 * kk) - 0.5)) / PIECES as f64
        } else {
            h * k as f64 / PIECES as f64
        };
        let (a, c) = if inner {
            (
                0.1 * gnarl * (g(3 * kk + 1) - 0.5),
                0.1 * gnarl * (g(3 * kk + 2) - 0.5),
            )
        } else {
            (0.0, 0.0)
        };
        *n = (z, a * ct - c * st, a * st + c * ct);
    }
    for k in 0..PIECES {
        let ((za, ax, ay), (zb, bx, by)) = (nodes[k], nodes[k + 1]);
        let mut scale = 1.0 + 0.5 * gnarl * (g(20 + k as i64) - 0.5);
        if k == 0 {
            scale *= 1.0 + 0.2 * gnarl;
        } else if k == PIECES - 1 {
            scale *= 1.0 + 0.15 * gnarl * g(30);
        }
        // This piece's lean, and its axis' crossing of z = 0 (how a cylinder is placed).
        let (plx, ply) = (lx + (bx - ax) / (zb - za), ly + (by - ay) / (zb - za));
        let (x0, y0) = (
            straight.x + lx * za + ax - plx * za,
            straight.y + ly * za + ay - ply * za,
        );
        out.push(Prim {
            x: x0,
            y: y0,
            shape: Shape::Cylinder {
                r: r * scale,
                z0: if k == 0 { 0.0 } else { za - JOINT_OVERLAP_M },
                h: zb,
                lx: plx,
                ly: ply,
            },
            ..*straight
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::{Class, Texture};

    /// The axis of cylinder piece `p` at height `z` (m).
    fn axis(p: &Prim, z: f64) -> (f64, f64) {
        match p.shape {
            Shape::Cylinder { lx, ly, .. } => (p.x + lx * z, p.y + ly * z),
            Shape::Ellipsoid { .. } => panic!("not a cylinder"),
        }
    }

    /// (z0, h) of cylinder piece `p`, m.
    fn span(p: &Prim) -> (f64, f64) {
        match p.shape {
            Shape::Cylinder { z0, h, .. } => (z0, h),
            Shape::Ellipsoid { .. } => panic!("not a cylinder"),
        }
    }

    #[test]
    fn gnarled_pieces_join_end_to_end_from_the_straight_foot_to_its_top() {
        let near = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).hypot(a.1 - b.1) < 1e-9;
        let mut most_bent = 0.0f64;
        for seed in 1..=16u64 {
            let straight = Prim {
                x: 2.0,
                y: -1.0,
                shape: Shape::Cylinder {
                    r: 0.05,
                    z0: 0.0,
                    h: 1.1,
                    lx: 0.04,
                    ly: -0.03,
                },
                albedo: [0.3, 0.2, 0.1],
                texture: Texture::Bark,
                class: Class::Trunk,
                gaps: 0.0,
                seed,
            };
            let mut out = Vec::new();
            gnarled(
                &mut out,
                &straight,
                (0.6f64.cos(), 0.6f64.sin()),
                1.0,
                3,
                seed,
            );
            assert_eq!(out.len(), 4, "seed {seed}");
            assert!(
                near(axis(&out[0], 0.0), axis(&straight, 0.0)),
                "seed {seed}: foot"
            );
            assert_eq!(span(&out[0]).0, 0.0);
            assert_eq!(span(&out[3]).1, 1.1);
            assert!(
                near(axis(&out[3], 1.1), axis(&straight, 1.1)),
                "seed {seed}: top"
            );
            for k in 0..3 {
                let (top, (z0, h)) = (span(&out[k]).1, span(&out[k + 1]));
                assert!(z0 < h && span(&out[k]).0 < top, "seed {seed}: piece {k}");
                assert!(
                    (top - JOINT_OVERLAP_M - z0).abs() < 1e-12,
                    "seed {seed}: overlap {k}"
                );
                // Both pieces' axes pass through the joint.
                assert!(
                    near(axis(&out[k], top), axis(&out[k + 1], top)),
                    "seed {seed}: joint {k}"
                );
                let (sx, sy) = axis(&straight, top);
                let (jx, jy) = axis(&out[k], top);
                most_bent = most_bent.max((jx - sx).hypot(jy - sy));
                assert!((jx - sx).hypot(jy - sy) <= 0.05 * 2f64.sqrt() + 1e-9);
            }
        }
        assert!(
            most_bent > 0.03,
            "the joints barely move: {most_bent} m at most"
        );
    }
}
