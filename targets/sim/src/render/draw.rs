//! The renderer's passes: visibility (ground, sky, objects by screen box, gaps in the leaves,
//! strands by sampled segments), shading with cast shadows (objects and leaves on the ground,
//! leaves on the objects), glare, fog, exposure, blur and the depth sensor's model.

use super::{
    Class, DepthModel, Image, Look, Prim, Shape, Strand, dot, intersect, noise, normalise,
};
use crate::rng::Rng;
use crate::world::Thing;
use vinepilot_core::camera::Intrinsics;

/// The camera of one frame in the world: optical centre and the optical axes (unit vectors).
pub(super) struct Frame {
    pub o: [f64; 3],
    pub ax: [f64; 3],
    pub ay: [f64; 3],
    pub az: [f64; 3],
    pub cam: Intrinsics,
    /// Unit vector toward the sun.
    pub sun: [f64; 3],
}

impl Frame {
    /// The ray direction through pixel (`u`, `v`), scaled so its optical z is 1.
    fn ray(&self, u: f64, v: f64) -> [f64; 3] {
        let c = &self.cam;
        let (x, y) = (
            (u - c.cx() as f64) / c.fx() as f64,
            (v - c.cy() as f64) / c.fy() as f64,
        );
        [
            self.ax[0] * x + self.ay[0] * y + self.az[0],
            self.ax[1] * x + self.ay[1] * y + self.az[1],
            self.ax[2] * x + self.ay[2] * y + self.az[2],
        ]
    }

    /// World point → (u, v, optical z), if in front of the camera.
    fn project(&self, p: [f64; 3]) -> Option<(f64, f64, f64)> {
        let q = [p[0] - self.o[0], p[1] - self.o[1], p[2] - self.o[2]];
        let z = dot(q, self.az);
        (z > 0.05).then(|| {
            let c = &self.cam;
            (
                c.fx() as f64 * dot(q, self.ax) / z + c.cx() as f64,
                c.fy() as f64 * dot(q, self.ay) / z + c.cy() as f64,
                z,
            )
        })
    }
}

/// Drip pipe and two wires along every row, through its objects in order.
pub(super) fn wires(things: &[Thing]) -> Vec<Strand> {
    let mut rows: Vec<usize> = things.iter().filter_map(|t| t.row).collect();
    rows.sort_unstable();
    rows.dedup();
    let mut out = Vec::new();
    for r in rows {
        let mut ts: Vec<&Thing> = things.iter().filter(|t| t.row == Some(r)).collect();
        ts.sort_by(|a, b| {
            let s = |t: &Thing| t.x * t.tangent.cos() + t.y * t.tangent.sin();
            s(a).total_cmp(&s(b))
        });
        for pair in ts.windows(2) {
            for (z, rad) in [(0.5, 0.008), (0.95, 0.002), (1.3, 0.002)] {
                out.push(Strand {
                    a: [pair[0].x, pair[0].y, z],
                    b: [pair[1].x, pair[1].y, z],
                    radius_m: rad,
                    colour: [0.12; 3],
                    solid: false,
                });
            }
        }
    }
    out
}

const SKY: u32 = 0;
const GROUND: u32 = 1;
const FIRST_PRIM: u32 = 2;

/// Renders one frame.
pub(super) fn draw(
    f: &Frame,
    prims: &[Prim],
    strands: &[Strand],
    look: &Look,
    depth: &DepthModel,
    rng: &mut Rng,
) -> Image {
    let (w, h) = (f.cam.width() as usize, f.cam.height() as usize);
    let n = w * h;
    let mut t = vec![f64::INFINITY; n];
    let mut what = vec![SKY; n];
    let mut normal = vec![[0f64; 3]; n];
    // Ground.
    for v in 0..h {
        for u in 0..w {
            let d = f.ray(u as f64, v as f64);
            if d[2] < -1e-6 {
                let tg = -f.o[2] / d[2];
                if tg < 200.0 {
                    t[v * w + u] = tg;
                    what[v * w + u] = GROUND;
                }
            }
        }
    }
    // Objects, each over its box on the screen.
    for (k, p) in prims.iter().enumerate() {
        let Some((u0, v0, u1, v1)) = screen_box(f, p, w, h) else {
            continue;
        };
        for v in v0..=v1 {
            for u in u0..=u1 {
                let d = f.ray(u as f64, v as f64);
                if let Some((th, nrm)) = intersect(p, f.o, d)
                    && th < t[v * w + u]
                    && !is_gap(
                        p,
                        [f.o[0] + th * d[0], f.o[1] + th * d[1], f.o[2] + th * d[2]],
                    )
                {
                    t[v * w + u] = th;
                    what[v * w + u] = FIRST_PRIM + k as u32;
                    normal[v * w + u] = nrm;
                }
            }
        }
    }
    // Strands: coverage (alpha) and colour per pixel, the nearest drawn over what is behind.
    let mut cover = vec![Cover::default(); n];
    let fx = f.cam.fx() as f64;
    for strand in strands {
        let (a, b, r) = (strand.a, strand.b, strand.radius_m);
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt();
        let mut s = 0.0;
        while s <= len {
            let k = if len > 0.0 { s / len } else { 0.0 };
            let p = [
                a[0] + k * (b[0] - a[0]),
                a[1] + k * (b[1] - a[1]),
                a[2] + k * (b[2] - a[2]),
            ];
            let step = match f.project(p) {
                Some((u, v, z)) => {
                    // Thicker than a pixel: a solid disc; thinner: one pixel, partly covered.
                    let rp = fx * r / z;
                    let (alpha, reach) = if !strand.solid {
                        ((2.0 * rp).min(1.0), 0)
                    } else if rp < 0.5 {
                        (2.0 * rp, 0)
                    } else {
                        (1.0, rp.round() as i64)
                    };
                    for dv in -reach..=reach {
                        for du in -reach..=reach {
                            let (ui, vi) = (u.round() as i64 + du, v.round() as i64 + dv);
                            if ui < 0 || vi < 0 || ui as usize >= w || vi as usize >= h {
                                continue;
                            }
                            let i = vi as usize * w + ui as usize;
                            let c = &mut cover[i];
                            if z < t[i] && (alpha > c.alpha || (alpha == c.alpha && z < c.z)) {
                                *c = Cover {
                                    alpha,
                                    z,
                                    colour: strand.colour,
                                    solid: strand.solid,
                                };
                            }
                        }
                    }
                    (0.7 * z / fx).max(0.003)
                }
                None => 0.05,
            };
            s += step;
        }
    }
    shade(f, prims, &t, &what, &normal, &cover, look, depth, rng)
}

/// The strand over one pixel: its coverage 0–1, distance and colour.
#[derive(Clone, Copy, Default)]
struct Cover {
    alpha: f64,
    z: f64,
    colour: [f64; 3],
    solid: bool,
}

/// True if world point `q` on `p` falls in one of its gaps (leaves).
fn is_gap(p: &Prim, q: [f64; 3]) -> bool {
    p.gaps > 0.0 && noise((q[0] + q[1]) * 14.0, q[2] * 14.0, p.seed) < p.gaps
}

/// The pixel box of `p` on the screen (clipped), from its 3-D bounding box's corners.
fn screen_box(f: &Frame, p: &Prim, w: usize, h: usize) -> Option<(usize, usize, usize, usize)> {
    let (x0, x1, y0, y1, z0, z1) = match p.shape {
        Shape::Cylinder { r, h: ht, lx, ly } => {
            let (ex, ey) = (lx * ht, ly * ht);
            (
                p.x - r + ex.min(0.0),
                p.x + r + ex.max(0.0),
                p.y - r + ey.min(0.0),
                p.y + r + ey.max(0.0),
                0.0,
                ht,
            )
        }
        Shape::Ellipsoid { rx, ry, rz, z } => {
            (p.x - rx, p.x + rx, p.y - ry, p.y + ry, z - rz, z + rz)
        }
    };
    let (mut umin, mut vmin, mut umax, mut vmax) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for c in 0..8 {
        let q = [
            if c & 1 == 0 { x0 } else { x1 },
            if c & 2 == 0 { y0 } else { y1 },
            if c & 4 == 0 { z0 } else { z1 },
        ];
        // A corner behind the camera: the box may cover the whole width.
        let (u, v, _) = f.project(q)?;
        umin = umin.min(u);
        umax = umax.max(u);
        vmin = vmin.min(v);
        vmax = vmax.max(v);
    }
    if umax < -1.0 || vmax < -1.0 || umin > w as f64 || vmin > h as f64 {
        return None;
    }
    let clip = |x: f64, hi: usize| (x.max(0.0) as usize).min(hi - 1);
    Some((
        clip(umin.floor() - 1.0, w),
        clip(vmin.floor() - 1.0, h),
        clip(umax.ceil() + 1.0, w),
        clip(vmax.ceil() + 1.0, h),
    ))
}

/// True if the ground point (`x`, `y`) is in the shadow of one of `prims`.
fn in_shadow(prims: &[Prim], x: f64, y: f64, sun: [f64; 3]) -> bool {
    prims.iter().any(|p| {
        let o = [x, y, 0.0];
        match p.shape {
            Shape::Cylinder { r, h, .. } => {
                // The shadow ray's horizontal path against the trunk's circle.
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

#[allow(clippy::too_many_arguments)]
fn shade(
    f: &Frame,
    prims: &[Prim],
    t: &[f64],
    what: &[u32],
    normal: &[[f64; 3]],
    cover: &[Cover],
    look: &Look,
    depth: &DepthModel,
    rng: &mut Rng,
) -> Image {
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
                        0 => {
                            let ang = nrm[1].atan2(nrm[0]);
                            0.7 + 0.5 * noise(ang * 3.0, p[2] * 14.0, pr.seed)
                        }
                        2 => 0.6 + 0.7 * noise(p[0] * 18.0, p[2] * 18.0 + p[1] * 18.0, pr.seed),
                        3 => {
                            let ang = nrm[1].atan2(nrm[0]);
                            0.8 + 0.35 * noise(ang * 9.0, p[2] * 1.5, pr.seed)
                        }
                        _ => 0.95 + 0.1 * noise(p[2] * 4.0, 0.0, pr.seed),
                    };
                    match pr.class {
                        Class::Trunk => mask[i] = 255,
                        Class::Post => post_mask[i] = 255,
                        Class::Other => {}
                    }
                    let shadowed = pr.texture != 2 && under_leaves(prims, own, p, f.sun);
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
