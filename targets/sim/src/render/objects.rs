//! The renderer's objects: each vine, post and ball of the world as drawable primitives
//! (cylinders, ellipsoids) and strands (wires, the drip pipe, cordons and canes), with the
//! class each one has in the ground-truth masks (paper section V: what made the detector
//! fail; the posts, leaves and canes of a summer row are what a trunk model must learn to
//! refuse).
//!
//! A [`Style`] sets how a vineyard is grown: the sparse canopy of the lab scenes (the default,
//! which draws exactly the objects of earlier versions), or a summer row with dense, gapped
//! leaf clumps in front of, around and above the trunks, cordons and canes, posts of wood,
//! concrete or steel in several widths, and gnarled trunks (bent, swelling pieces) beside
//! posts that stay straight.

use super::{Class, Prim, Shape, Strand, Texture, hash};
use crate::scenario::{ObjectKind, RenderStyle};
use crate::world::Thing;

/// How the vineyard is grown and trained (per world; the light is in [`super::Look`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Style {
    /// Summer canopy density, 0–1: 0 = one sparse leaf ellipsoid over each vine (the lab
    /// scenes); 1 = eight more gapped leaf clumps per vine, down to 0.5 m above the ground.
    pub canopy: f64,
    /// Share of each leaf clump's surface that is a gap (sky or what is behind shows), 0–1.
    pub leaf_gaps: f64,
    /// Cordons (the arms along the wire at the trunk's top) and canes (shoots up from them).
    pub canes: bool,
    /// Posts of wood, concrete or steel, 36–130 mm wide, instead of the two lab kinds.
    pub varied_posts: bool,
    /// How gnarled the trunks are, 0–1: 0 = one straight leaning cylinder (the lab scenes);
    /// 1 = four pieces whose joints bend off the straight axis by up to ±50 mm along and
    /// across the row and whose radii vary by up to ±25 % a piece, the foot flared by 20 %
    /// more and the head up to 15 % thicker (all scaled by the gnarl). Trellis posts stay
    /// straight: in the field, that is much of what tells them from trunks.
    pub gnarl: f64,
    /// Posts that look like the trunks: weathered brown wood in the trunks' own bark colours
    /// and texture, 70–130 mm wide (trunks: 70–120 mm), so that what is left to tell them
    /// apart is what tells them apart in the field: a post is straight, stands 1.9 m tall
    /// through the canopy and carries no cordon. Overrides `varied_posts`.
    pub bark_posts: bool,
}

impl Default for Style {
    fn default() -> Self {
        Self {
            canopy: 0.0,
            leaf_gaps: 0.0,
            canes: false,
            varied_posts: false,
            gnarl: 0.0,
            bark_posts: false,
        }
    }
}

impl Style {
    /// The style a scenario's `render_style` names (`docs/scenarios.md`).
    pub fn of(kind: RenderStyle) -> Self {
        match kind {
            RenderStyle::Lab => Self::default(),
            RenderStyle::Field => Self {
                canes: true,
                varied_posts: true,
                gnarl: 0.6,
                ..Self::default()
            },
        }
    }
}

/// The primitives and strands of `things`; `seed` picks each object's size, lean and colour.
pub(super) fn build(things: &[Thing], seed: u64, style: &Style) -> (Vec<Prim>, Vec<Strand>) {
    let mut out = Vec::with_capacity(things.len() * 2);
    let mut strands = Vec::new();
    for (i, t) in things.iter().enumerate() {
        let s = seed ^ (i as u64).wrapping_mul(0x2545_F491_4F6C_DD1D);
        let h = |k: i64| hash(i as i64, k, seed);
        let (ct, st) = (t.tangent.cos(), t.tangent.sin());
        match t.kind {
            ObjectKind::Vine => {
                let r = 0.035 + 0.025 * h(1);
                let (la, lb) = ((h(2) - 0.5) * 0.2, (h(3) - 0.5) * 0.1);
                let tone = bark_tone(h(4));
                let (lx, ly) = (la * ct - lb * st, la * st + lb * ct);
                let height = 1.05 + 0.15 * h(5);
                let bark = bark(tone);
                let trunk = Prim {
                    x: t.x,
                    y: t.y,
                    shape: Shape::Cylinder {
                        r,
                        z0: 0.0,
                        h: height,
                        lx,
                        ly,
                    },
                    albedo: bark,
                    texture: Texture::Bark,
                    class: Class::Trunk,
                    gaps: 0.0,
                    seed: s,
                };
                if style.gnarl > 0.0 {
                    super::gnarl::gnarled(
                        &mut out,
                        &trunk,
                        (ct, st),
                        style.gnarl.min(1.0),
                        i,
                        seed,
                    );
                } else {
                    out.push(trunk);
                }
                let (rx, ry) = (0.45 + 0.15 * h(6), 0.28 + 0.1 * h(7));
                out.push(Prim {
                    x: t.x + 0.1 * (h(8) - 0.5),
                    y: t.y,
                    // Axis-aligned approximation of a canopy along the row's tangent.
                    shape: Shape::Ellipsoid {
                        rx: (rx * ct).hypot(ry * st),
                        ry: (rx * st).hypot(ry * ct),
                        rz: 0.3 + 0.1 * h(9),
                        z: 1.45 + 0.1 * h(10),
                    },
                    albedo: [0.18, 0.36 + 0.1 * h(11), 0.12],
                    texture: Texture::Leaves,
                    class: Class::Other,
                    gaps: style.leaf_gaps,
                    seed: s,
                });
                let top = [t.x + lx * height, t.y + ly * height, height - 0.03];
                summer_clumps(&mut out, t, i, seed, s, style);
                if style.canes {
                    cordon_and_canes(&mut strands, top, (ct, st), bark, i, seed);
                }
            }
            ObjectKind::Post => out.push(post(t, s, &h, style)),
            ObjectKind::Ball => out.push(Prim {
                x: t.x,
                y: t.y,
                shape: Shape::Ellipsoid {
                    rx: 0.1,
                    ry: 0.1,
                    rz: 0.1,
                    z: 0.2,
                },
                albedo: [0.8, 0.08, 0.06],
                texture: Texture::Smooth,
                class: Class::Trunk,
                gaps: 0.0,
                seed: s,
            }),
        }
    }
    (out, strands)
}

/// A vine's bark tone, 0.8–1.2, from a uniform draw `u` in 0–1 (trunks and bark posts).
fn bark_tone(u: f64) -> f64 {
    0.8 + 0.4 * u
}

/// The bark albedo at `tone` (a vine's trunk, cordon and canes; bark posts).
fn bark(tone: f64) -> [f64; 3] {
    [0.32 * tone, 0.24 * tone, 0.17 * tone]
}

/// A trellis post: the lab's wood or galvanised steel, (varied) wood, concrete or steel of
/// several widths and finishes, or (bark) wood in the trunks' colours.
fn post(t: &Thing, s: u64, h: &dyn Fn(i64) -> f64, style: &Style) -> Prim {
    let (r, albedo, texture) = if style.bark_posts {
        // The vine's bark and its texture; a straight trunk's radius range (35–60 mm) and a
        // little more (to 65 mm; gnarled trunks swell by up to 25 %).
        (0.035 + 0.03 * h(4), bark(bark_tone(h(2))), Texture::Bark)
    } else if !style.varied_posts {
        let steel = h(1) < 0.5;
        if steel {
            (0.025, [0.55, 0.57, 0.6], Texture::Smooth)
        } else {
            (0.04, [0.5, 0.44, 0.36], Texture::Smooth)
        }
    } else {
        let k = h(1);
        let tone = 0.75 + 0.5 * h(2);
        if k < 0.45 {
            // Wood: weathered grey to fresh brown, with grain; 60–130 mm.
            let brown = h(3);
            let c = [
                (0.42 + 0.1 * brown) * tone,
                (0.38 + 0.02 * brown) * tone,
                (0.33 - 0.06 * brown) * tone,
            ];
            (0.03 + 0.035 * h(4), c, Texture::Grain)
        } else if k < 0.7 {
            // Concrete: light grey, 80–120 mm (square in life; a cylinder here).
            (
                0.04 + 0.02 * h(4),
                [0.62 * tone, 0.61 * tone, 0.58 * tone],
                Texture::Smooth,
            )
        } else {
            // Steel: galvanised, or painted dark; 36–60 mm.
            let dark = h(3) < 0.4;
            let c = if dark {
                [0.16 * tone, 0.17 * tone, 0.19 * tone]
            } else {
                [0.55 * tone, 0.57 * tone, 0.6 * tone]
            };
            (0.018 + 0.012 * h(4), c, Texture::Smooth)
        }
    };
    Prim {
        x: t.x,
        y: t.y,
        shape: Shape::Cylinder {
            r,
            z0: 0.0,
            h: 1.9,
            lx: 0.0,
            ly: 0.0,
        },
        albedo,
        texture,
        class: Class::Post,
        gaps: 0.0,
        seed: s,
    }
}

/// Leaf clumps of a summer canopy around vine `i`: in front of, beside and above the trunk.
fn summer_clumps(out: &mut Vec<Prim>, t: &Thing, i: usize, seed: u64, s: u64, style: &Style) {
    let count = (style.canopy.clamp(0.0, 1.0) * 8.0).round() as i64;
    let (ct, st) = (t.tangent.cos(), t.tangent.sin());
    for k in 0..count {
        let h = |j: i64| hash(i as i64, 100 + 16 * k + j, seed);
        // Along the row ±0.6 m, across it ±0.3 m (some toward each aisle).
        let (a, c) = ((h(0) - 0.5) * 1.2, (h(1) - 0.5) * 0.6);
        let r = 0.12 + 0.2 * h(2);
        out.push(Prim {
            x: t.x + a * ct - c * st,
            y: t.y + a * st + c * ct,
            shape: Shape::Ellipsoid {
                rx: r,
                ry: r * (0.7 + 0.4 * h(3)),
                rz: 0.1 + 0.15 * h(4),
                z: 0.5 + 1.3 * h(5),
            },
            albedo: [0.12 + 0.1 * h(6), 0.3 + 0.18 * h(7), 0.08 + 0.08 * h(8)],
            texture: Texture::Leaves,
            class: Class::Other,
            gaps: style.leaf_gaps,
            seed: s ^ (k as u64 + 1),
        });
    }
}

/// A cordon from the trunk's top along the row both ways, and canes up from it.
fn cordon_and_canes(
    out: &mut Vec<Strand>,
    top: [f64; 3],
    (ct, st): (f64, f64),
    bark: [f64; 3],
    i: usize,
    seed: u64,
) {
    let h = |j: i64| hash(i as i64, 200 + j, seed);
    for (side, sign) in [(0, 1.0), (1, -1.0)] {
        let len = 0.3 + 0.25 * h(side);
        let end = [
            top[0] + sign * len * ct,
            top[1] + sign * len * st,
            top[2] - 0.05 * h(2 + side),
        ];
        out.push(Strand {
            a: top,
            b: end,
            radius_m: 0.015 + 0.01 * h(4),
            colour: bark,
            solid: true,
        });
        let canes = 2 + (h(5 + side) * 3.0) as i64;
        for c in 0..canes {
            let g = |j: i64| hash(i as i64, 300 + 20 * side + 4 * c + j, seed);
            let k = (c as f64 + 0.5) / canes as f64;
            let base = [
                top[0] + k * (end[0] - top[0]),
                top[1] + k * (end[1] - top[1]),
                top[2] + k * (end[2] - top[2]),
            ];
            let (lean_a, lean_c) = ((g(0) - 0.5) * 0.4, (g(1) - 0.5) * 0.4);
            let up = 0.4 + 0.6 * g(2);
            out.push(Strand {
                a: base,
                b: [
                    base[0] + lean_a * ct - lean_c * st,
                    base[1] + lean_a * st + lean_c * ct,
                    base[2] + up,
                ],
                radius_m: 0.004 + 0.004 * g(3),
                colour: [bark[0] * 1.1, bark[1] * 1.05, bark[2] * 0.9],
                solid: true,
            });
        }
    }
}
