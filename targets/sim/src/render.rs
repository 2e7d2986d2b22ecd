//! The simulator's renderer: RGB and depth images of the vineyard from the robot's camera.
//!
//! It draws what made the paper's detector fail (section V: other points of view, fog) and the
//! distractors of a real row: ground (soil, stones, grass), sky, textured and leaning trunks,
//! trellis posts (wood or galvanised steel), wires and the drip pipe, a canopy over each vine,
//! sun shading with cast shadows on the ground, fog, exposure changes and motion blur. Each
//! pixel's ray (pinhole model of the robot's [`Intrinsics`], scaled to the render size) is
//! intersected with the objects inside the camera's range: ground plane, vertical (leaning)
//! cylinders, ellipsoids; wires are rasterised as sampled segments. The depth image is the
//! optical-frame z of the hit, with per-pixel noise growing with z², holes, and no return from
//! the sky or beyond the range; fog adds holes with the optical depth. The ground-truth trunk
//! mask (vines and balls) and post mask come out with it, for training data
//! (`vinepilot render-scenes`). A [`Style`] grows a summer row (dense gapped canopy, cordons,
//! canes, posts of wood, concrete and steel) and gnarled trunks (stacks of bent, swelling
//! cylinder pieces); [`Look`] sets hard light, glare and the ground's
//! colours.
//!
//! Used by the `render` detector ([`super::rendered`]), which runs the real segmenter on these
//! images, so a scenario exercises the whole chain from pixels to waypoints.

use super::world::Thing;
use crate::rng::Rng;
use vinepilot_core::camera::Intrinsics;
use vinepilot_core::geometry::{Point3, Transform};

/// How a scene looks: light, weather and camera effects.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Look {
    /// Sun azimuth in the world frame, radians.
    pub sun_azimuth: f64,
    /// Sun elevation above the horizon, radians.
    pub sun_elevation: f64,
    /// Exposure gain (1 = nominal).
    pub exposure: f64,
    /// Fog visibility, metres (0 = clear): colour fades to the fog's by exp(−d / visibility).
    pub fog_visibility_m: f64,
    /// Horizontal motion blur, pixels (0 = none).
    pub blur_px: u32,
    /// Ground from bare stony soil (0) to grass (1).
    pub grass: f64,
    /// Seed of the textures.
    pub texture_seed: u64,
    /// Share of the light that reaches a surface facing away from the sun, 0–1 (0.45 =
    /// soft; 0.15 = hard light with deep shadows).
    pub ambient: f64,
    /// Share of the light that comes from the sun, on a surface facing it, 0–1 (normally
    /// 1 − `ambient`).
    pub direct: f64,
    /// Glare of the sky toward the sun, 0–1 (a sun low behind the row washes the sky out).
    pub glare: f64,
    /// Multipliers of the bare soil's colour (red, green, blue): clay, sand, grey stone.
    pub soil_tint: [f64; 3],
    /// Multipliers of the grass's colour (red, green, blue): lush to dry.
    pub grass_tint: [f64; 3],
}

impl Default for Look {
    fn default() -> Self {
        Self {
            sun_azimuth: 0.8,
            sun_elevation: 0.7,
            exposure: 1.0,
            fog_visibility_m: 0.0,
            blur_px: 0,
            grass: 0.3,
            texture_seed: 1,
            ambient: 0.45,
            direct: 0.55,
            glare: 0.0,
            soil_tint: [1.0; 3],
            grass_tint: [1.0; 3],
        }
    }
}

/// The depth sensor's model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepthModel {
    /// Farthest return, metres.
    pub range_m: f64,
    /// Per-pixel noise at 1 m, metres (grows with z²).
    pub noise_m: f64,
    /// Fraction of pixels without a return, 0–1.
    pub hole_fraction: f64,
}

/// One rendered frame.
pub struct Image {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// RGB, 3 bytes a pixel, row-major.
    pub rgb: Vec<u8>,
    /// Depth in the optical frame, metres (0 = no return).
    pub depth: Vec<f32>,
    /// Ground truth: 255 where a trunk (or ball) is seen, else 0.
    pub mask: Vec<u8>,
    /// Ground truth: 255 where a trellis post is seen, else 0.
    pub post_mask: Vec<u8>,
}

/// `cam` scaled to `width` pixels wide (the height keeps the aspect).
pub fn scaled(cam: &Intrinsics, width: u32) -> Intrinsics {
    let s = width as f32 / cam.width() as f32;
    let h = ((cam.height() as f32 * s).round() as u32).max(1);
    Intrinsics::new(
        cam.fx() * s,
        cam.fy() * s,
        cam.cx() * s,
        cam.cy() * s,
        width.max(1),
        h,
    )
    .unwrap_or(*cam)
}

#[derive(Clone, Copy)]
enum Shape {
    /// Vertical cylinder of radius `r` from z = `z0` to `h` (m; open ends), its axis through
    /// (x, y) at z = 0 and leaning by (`lx`, `ly`) m per metre of height. A gnarled trunk is a
    /// stack of them.
    Cylinder {
        r: f64,
        z0: f64,
        h: f64,
        lx: f64,
        ly: f64,
    },
    /// Ellipsoid with radii along x, y, z at height `z`.
    Ellipsoid { rx: f64, ry: f64, rz: f64, z: f64 },
}

/// What a primitive is in the ground-truth masks.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Class {
    Trunk,
    Post,
    Other,
}

/// How a primitive's surface varies its albedo (`shade`).
#[derive(Clone, Copy, PartialEq, Eq)]
enum Texture {
    /// A vine's bark (trunks; the posts that look like them).
    Bark,
    /// Smooth: steel, concrete, the lab's posts, balls.
    Smooth,
    /// Leaves; they cast no leaf shade on themselves.
    Leaves,
    /// Wood grain (the field's wooden posts).
    Grain,
}

#[derive(Clone, Copy)]
struct Prim {
    x: f64,
    y: f64,
    shape: Shape,
    albedo: [f64; 3],
    texture: Texture,
    class: Class,
    /// Share of the surface that is a gap (leaves), 0–1; 0 = solid.
    gaps: f64,
    seed: u64,
}

/// A thin object drawn as a sampled segment over what is behind it: a wire, the drip pipe, a
/// cordon or a cane.
#[derive(Clone, Copy)]
struct Strand {
    a: [f64; 3],
    b: [f64; 3],
    radius_m: f64,
    colour: [f64; 3],
    /// Wood (cordons, canes): drawn at its full width, hiding what is behind it in the masks.
    /// Otherwise (wires, the drip pipe) one pixel a sample, with partial coverage.
    solid: bool,
}

fn hash(a: i64, b: i64, seed: u64) -> f64 {
    let mut z = seed
        ^ (a as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (b as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

/// Smooth value noise in 0..1 on a unit lattice.
fn noise(x: f64, y: f64, seed: u64) -> f64 {
    let (ix, iy) = (x.floor(), y.floor());
    let (fx, fy) = (x - ix, y - iy);
    let (sx, sy) = (fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy));
    let (i, j) = (ix as i64, iy as i64);
    let a = hash(i, j, seed) * (1.0 - sx) + hash(i + 1, j, seed) * sx;
    let b = hash(i, j + 1, seed) * (1.0 - sx) + hash(i + 1, j + 1, seed) * sx;
    a * (1.0 - sy) + b * sy
}

/// Ray (origin `o`, direction `d`) against `p`: the ray parameter and the unit normal of the hit.
fn intersect(p: &Prim, o: [f64; 3], d: [f64; 3]) -> Option<(f64, [f64; 3])> {
    match p.shape {
        Shape::Cylinder { r, z0, h, lx, ly } => {
            // In coordinates sheared by the lean, the cylinder is vertical.
            let (ox, oy) = (o[0] - p.x - lx * o[2], o[1] - p.y - ly * o[2]);
            let (dx, dy) = (d[0] - lx * d[2], d[1] - ly * d[2]);
            let a = dx * dx + dy * dy;
            let b = 2.0 * (ox * dx + oy * dy);
            let c = ox * ox + oy * oy - r * r;
            let disc = b * b - 4.0 * a * c;
            if a < 1e-12 || disc < 0.0 {
                return None;
            }
            let t = (-b - disc.sqrt()) / (2.0 * a);
            let z = o[2] + t * d[2];
            (t > 0.0 && (z0..=h).contains(&z))
                .then(|| (t, [(ox + t * dx) / r, (oy + t * dy) / r, 0.0]))
        }
        Shape::Ellipsoid { rx, ry, rz, z } => {
            let oo = [(o[0] - p.x) / rx, (o[1] - p.y) / ry, (o[2] - z) / rz];
            let dd = [d[0] / rx, d[1] / ry, d[2] / rz];
            let a = dot(dd, dd);
            let b = 2.0 * dot(oo, dd);
            let c = dot(oo, oo) - 1.0;
            let disc = b * b - 4.0 * a * c;
            if disc < 0.0 {
                return None;
            }
            let t = (-b - disc.sqrt()) / (2.0 * a);
            if t <= 0.0 {
                return None;
            }
            let q = [oo[0] + t * dd[0], oo[1] + t * dd[1], oo[2] + t * dd[2]];
            Some((t, [q[0] / rx, q[1] / ry, q[2] / rz]))
        }
    }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn normalise(a: [f64; 3]) -> [f64; 3] {
    let n = dot(a, a).sqrt().max(1e-12);
    [a[0] / n, a[1] / n, a[2] / n]
}

/// The renderer for one world.
pub struct Renderer {
    prims: Vec<Prim>,
    /// Wires, the drip pipe, cordons and canes.
    strands: Vec<Strand>,
}

mod draw;
mod gnarl;
mod objects;
mod shade;
#[cfg(test)]
mod tests;

pub use objects::Style;

impl Renderer {
    /// A renderer for `things` in the lab [`Style`]; `seed` picks each object's size, lean
    /// and colour.
    pub fn new(things: &[Thing], seed: u64) -> Self {
        Self::styled(things, seed, &Style::default())
    }

    /// A renderer for `things` grown in `style`.
    pub fn styled(things: &[Thing], seed: u64, style: &Style) -> Self {
        let (prims, mut strands) = objects::build(things, seed, style);
        strands.extend(draw::wires(things));
        Self { prims, strands }
    }

    /// Renders the view of a camera with intrinsics `cam`, mounted by `mount`
    /// (`camera_optical → base_link`), on a robot truly at `pose` (x, y metres, yaw radians).
    pub fn render(
        &self,
        cam: &Intrinsics,
        mount: &Transform,
        pose: crate::pose::SimPose,
        look: &Look,
        depth: &DepthModel,
        rng: &mut Rng,
    ) -> Image {
        let (x, y, yaw) = (pose.x_m, pose.y_m, pose.yaw_rad);
        let (c, s) = (yaw.cos(), yaw.sin());
        let to_world = |p: Point3| {
            let (bx, by, bz) = (p.x as f64, p.y as f64, p.z as f64);
            [x + c * bx - s * by, y + s * bx + c * by, bz]
        };
        let o = to_world(mount.apply(Point3::new(0.0, 0.0, 0.0)));
        let axis = |v: Point3| {
            let w = to_world(mount.apply(v));
            [w[0] - o[0], w[1] - o[1], w[2] - o[2]]
        };
        let (ax, ay, az) = (
            axis(Point3::new(1.0, 0.0, 0.0)),
            axis(Point3::new(0.0, 1.0, 0.0)),
            axis(Point3::new(0.0, 0.0, 1.0)),
        );
        let frame = draw::Frame {
            o,
            ax,
            ay,
            az,
            cam: *cam,
            sun: [
                look.sun_elevation.cos() * look.sun_azimuth.cos(),
                look.sun_elevation.cos() * look.sun_azimuth.sin(),
                look.sun_elevation.sin().max(0.05),
            ],
        };
        // Only what can be within range (and a margin for canopies and shadows).
        let reach = depth.range_m + 3.0;
        let near: Vec<Prim> = self
            .prims
            .iter()
            .filter(|p| (p.x - o[0]).hypot(p.y - o[1]) < reach)
            .copied()
            .collect();
        let strands: Vec<Strand> = self
            .strands
            .iter()
            .filter(|s| {
                (s.a[0] - o[0]).hypot(s.a[1] - o[1]) < reach
                    || (s.b[0] - o[0]).hypot(s.b[1] - o[1]) < reach
            })
            .copied()
            .collect();
        let visible = draw::draw(&frame, &near, &strands);
        shade::shade(&frame, &near, &visible, look, depth, rng)
    }
}
