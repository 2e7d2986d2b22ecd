//! The renderer's visibility pass: ground, sky, objects by screen box, gaps in the leaves, and
//! strands (wires, cordons, canes) by sampled segments; [`super::shade`] colours the result.

use super::{Prim, Shape, Strand, dot, intersect, noise};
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
    pub(super) fn ray(&self, u: f64, v: f64) -> [f64; 3] {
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

/// What a pixel's ray hit first: the sky, the ground, or primitive `k − FIRST_PRIM`.
pub(super) const SKY: u32 = 0;
pub(super) const GROUND: u32 = 1;
pub(super) const FIRST_PRIM: u32 = 2;

/// What each pixel sees: the ray parameter of the first hit, what was hit (`SKY`, `GROUND` or
/// `FIRST_PRIM + k`), the hit's unit normal, and the strand over it.
pub(super) struct Visible {
    pub t: Vec<f64>,
    pub what: Vec<u32>,
    pub normal: Vec<[f64; 3]>,
    pub cover: Vec<Cover>,
}

/// The visibility pass of one frame.
pub(super) fn draw(f: &Frame, prims: &[Prim], strands: &[Strand]) -> Visible {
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
    // Strands: coverage (alpha) and colour per pixel; the strand covering most of a pixel (the
    // nearest of equals) is drawn over what is behind it. Strands leave the depth as it is.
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
    Visible {
        t,
        what,
        normal,
        cover,
    }
}

/// The strand over one pixel: its coverage 0–1, distance and colour.
#[derive(Clone, Copy, Default)]
pub(super) struct Cover {
    pub alpha: f64,
    pub z: f64,
    pub colour: [f64; 3],
    pub solid: bool,
}

/// True if world point `q` on `p` falls in one of its gaps (leaves).
pub(super) fn is_gap(p: &Prim, q: [f64; 3]) -> bool {
    p.gaps > 0.0 && noise((q[0] + q[1]) * 14.0, q[2] * 14.0, p.seed) < p.gaps
}

/// The pixel box of `p` on the screen (clipped), from its 3-D bounding box's corners.
fn screen_box(f: &Frame, p: &Prim, w: usize, h: usize) -> Option<(usize, usize, usize, usize)> {
    let (x0, x1, y0, y1, z0, z1) = match p.shape {
        Shape::Cylinder {
            r,
            z0,
            h: ht,
            lx,
            ly,
        } => {
            // The axis at the bottom and at the top of the piece.
            let (bx, by, tx, ty) = (lx * z0, ly * z0, lx * ht, ly * ht);
            (
                p.x - r + bx.min(tx),
                p.x + r + bx.max(tx),
                p.y - r + by.min(ty),
                p.y + r + by.max(ty),
                z0,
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
