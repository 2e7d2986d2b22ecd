//! The renderer's shading pass: light with cast shadows (objects and leaves on the ground, a
//! summer canopy's leaves on the wood), sky glare, the ground's colours, strands over what is
//! behind them, fog, exposure, sensor grain, motion blur, and the depth sensor's model (noise
//! growing with z², holes, no return from the sky or beyond range). It writes the trunk and
//! post masks.

use super::draw::{FIRST_PRIM, Frame, GROUND, SKY, Visible, is_gap};
use super::{
    Class, DepthModel, Image, Look, Prim, Shape, Texture, dot, intersect, noise, normalise,
};
use crate::rng::Rng;

/// True if the ground point (`x`, `y`) is in the shadow of one of `prims`.
fn in_shadow(prims: &[Prim], x: f64, y: f64, sun: [f64; 3]) -> bool {
    prims.iter().any(|p| {
        let o = [x, y, 0.0];
        match p.shape {
            // A gnarled trunk's upper pieces: the sun's ray against the leaning piece itself
            // (its near side only: a ray entering through the open foot casts nothing).
            Shape::Cylinder { z0, .. } if z0 > 0.0 => intersect(p, o, sun).is_some(),
            Shape::Cylinder { r, h, .. } => {
                // The shadow ray's horizontal path against the trunk's circle (the lean
                // ignored, as the lab scenes have always been drawn). A gnarled trunk's foot
                // piece goes this way too, though it leans more (up to about 0.5 m/m), so its
                // shadow can break at the first joint: known, and left as the shipped model's
                // training scenes were drawn; an exact test for every piece of a gnarled trunk
                // (a flag on the piece, so that lab scenes keep theirs) belongs with a retrain.
                let (dx, dy) = (sun[0], sun[1]);
                let a = dx * dx + dy * dy;
                let s = ((p.x - x) * dx + (p.y - y) * dy) / a.max(1e-12);
                let (cx, cy) = (x + s * dx - p.x, y + s * dy - p.y);
                s > 0.0 && cx * cx + cy * cy < r * r && s * sun[2] < h
            }
            Shape::Ellipsoid { .. } => leaf_shadow(p, o, sun),
        }
    })
}

/// True if the sun's ray from `o` passes through the solid part of ellipsoid `p`.
fn leaf_shadow(p: &Prim, o: [f64; 3], sun: [f64; 3]) -> bool {
    intersect(p, o, sun).is_some_and(|(th, _)| {
        !is_gap(
            p,
            [o[0] + th * sun[0], o[1] + th * sun[1], o[2] + th * sun[2]],
        )
    })
}

/// True if point `q` of object `own` lies in the shadow of a summer canopy's (gapped) leaves.
fn under_leaves(prims: &[Prim], own: usize, q: [f64; 3], sun: [f64; 3]) -> bool {
    prims.iter().enumerate().any(|(k, p)| {
        k != own && matches!(p.shape, Shape::Ellipsoid { .. }) && p.gaps > 0.0 && {
            let o = [
                q[0] + 1e-3 * sun[0],
                q[1] + 1e-3 * sun[1],
                q[2] + 1e-3 * sun[2],
            ];
            leaf_shadow(p, o, sun)
        }
    })
}

/// Colours what [`super::draw::draw`] found visible, and models the depth sensor.
pub(super) fn shade(
    f: &Frame,
    prims: &[Prim],
    vis: &Visible,
    look: &Look,
    depth: &DepthModel,
    rng: &mut Rng,
) -> Image {
    let (t, what, normal, cover) = (&vis.t, &vis.what, &vis.normal, &vis.cover);
    let (w, h) = (f.cam.width() as usize, f.cam.height() as usize);
    let n = w * h;
    let mut rgb = vec![0u8; 3 * n];
    let mut dep = vec![0f32; n];
    let mut mask = vec![0u8; n];
    let mut post_mask = vec![0u8; n];
    let fog = [0.78, 0.8, 0.83];
    let seed = look.texture_seed;
    let (ambient, direct) = (look.ambient, look.direct);
    let lit = |nrm: [f64; 3], shadowed: bool| {
        ambient
            + if shadowed {
                0.0
            } else {
                direct * dot(nrm, f.sun).max(0.0)
            }
    };
    for v in 0..h {
        for u in 0..w {
            let i = v * w + u;
            let d = f.ray(u as f64, v as f64);
            let dist = t[i] * dot(d, d).sqrt();
            let p = [
                f.o[0] + t[i] * d[0],
                f.o[1] + t[i] * d[1],
                f.o[2] + t[i] * d[2],
            ];
            let mut c = match what[i] {
                SKY => {
                    let dir = normalise(d);
                    let up = dir[2].max(0.0);
                    let g = look.glare * dot(dir, f.sun).max(0.0).powi(6);
                    [
                        0.82 - 0.3 * up + g,
                        0.86 - 0.2 * up + g,
                        0.92 - 0.05 * up + g,
                    ]
                }
                GROUND => {
                    let stones = noise(p[0] * 14.0, p[1] * 14.0, seed);
                    let soil = noise(p[0] * 3.0, p[1] * 3.0, seed + 1);
                    let grass = noise(p[0] * 1.5, p[1] * 1.5, seed + 2) < look.grass;
                    let (gt, st) = (look.grass_tint, look.soil_tint);
                    let mut c = if grass {
                        [
                            (0.3 + 0.1 * soil) * gt[0],
                            (0.45 + 0.1 * stones) * gt[1],
                            0.2 * gt[2],
                        ]
                    } else if stones > 0.6 {
                        [0.78 * st[0], 0.76 * st[1], 0.72 * st[2]]
                    } else {
                        [
                            (0.5 + 0.1 * soil) * st[0],
                            (0.42 + 0.08 * soil) * st[1],
                            0.33 * st[2],
                        ]
                    };
                    let k = if in_shadow(prims, p[0], p[1], f.sun) {
                        ambient
                    } else {
                        ambient + direct * f.sun[2]
                    };
                    for x in &mut c {
                        *x *= k * (0.85 + 0.3 * stones);
                    }
                    c
                }
                k => {
                    let own = (k - FIRST_PRIM) as usize;
                    let pr = &prims[own];
                    let nrm = normal[i];
                    let tex = match pr.texture {
                        Texture::Bark => {
                            let ang = nrm[1].atan2(nrm[0]);
                            0.7 + 0.5 * noise(ang * 3.0, p[2] * 14.0, pr.seed)
                        }
                        Texture::Leaves => {
                            0.6 + 0.7 * noise(p[0] * 18.0, p[2] * 18.0 + p[1] * 18.0, pr.seed)
                        }
                        Texture::Grain => {
                            let ang = nrm[1].atan2(nrm[0]);
                            0.8 + 0.35 * noise(ang * 9.0, p[2] * 1.5, pr.seed)
                        }
                        Texture::Smooth => 0.95 + 0.1 * noise(p[2] * 4.0, 0.0, pr.seed),
                    };
                    match pr.class {
                        Class::Trunk => mask[i] = 255,
                        Class::Post => post_mask[i] = 255,
                        Class::Other => {}
                    }
                    let shadowed =
                        pr.texture != Texture::Leaves && under_leaves(prims, own, p, f.sun);
                    // (Only a summer canopy's gapped leaves shade the wood under them; the
                    // lab scenes' sparse canopy does not, as in earlier versions.)
                    let l = lit(nrm, shadowed) * tex;
                    [pr.albedo[0] * l, pr.albedo[1] * l, pr.albedo[2] * l]
                }
            };
            let s = cover[i];
            if s.alpha > 0.0 {
                for (x, sc) in c.iter_mut().zip(s.colour) {
                    *x = *x * (1.0 - s.alpha) + sc * s.alpha;
                }
                // Wood that hides most of a pixel hides the trunk or post behind it.
                if s.solid && s.alpha >= 0.5 {
                    mask[i] = 0;
                    post_mask[i] = 0;
                }
            }
            let fade = if look.fog_visibility_m > 0.0 {
                if what[i] == SKY {
                    0.0
                } else {
                    (-dist / look.fog_visibility_m).exp()
                }
            } else {
                1.0
            };
            let b = rng.bits();
            let grain = ((b & 0xFF) as f64 / 255.0 - 0.5) * 0.03;
            for (k, x) in c.iter().enumerate() {
                let y = (x * fade + fog[k] * (1.0 - fade)) * look.exposure + grain;
                rgb[3 * i + k] = (y.clamp(0.0, 1.0) * 255.0).round() as u8;
            }
            // The depth sensor: no return from the sky or beyond range; holes; noise ∝ z².
            let z = t[i];
            let hole_p = depth.hole_fraction + (1.0 - depth.hole_fraction) * 0.6 * (1.0 - fade);
            let hole = ((b >> 8) & 0xFFFF) as f64 / 65536.0 < hole_p;
            if what[i] != SKY && z <= depth.range_m && !hole {
                let g = rng.gauss();
                dep[i] = (z + g * depth.noise_m * z * z) as f32;
            }
        }
    }
    if look.blur_px > 0 {
        blur(&mut rgb, w, h, look.blur_px as usize);
    }
    Image {
        width: w as u32,
        height: h as u32,
        rgb,
        depth: dep,
        mask,
        post_mask,
    }
}

/// Horizontal box blur of `r` pixels each side (motion blur while walking).
fn blur(rgb: &mut [u8], w: usize, h: usize, r: usize) {
    let mut row = vec![0u8; 3 * w];
    for y in 0..h {
        row.copy_from_slice(&rgb[3 * y * w..3 * (y + 1) * w]);
        for x in 0..w {
            let (a, b) = (x.saturating_sub(r), (x + r).min(w - 1));
            for k in 0..3 {
                let s: u32 = (a..=b).map(|i| u32::from(row[3 * i + k])).sum();
                rgb[3 * (y * w + x) + k] = (s / (b - a + 1) as u32) as u8;
            }
        }
    }
}
