//! Random rendered vineyard scenes with ground-truth trunk masks: the synthetic half of the
//! trunk model's training data (`vinepilot render-scenes`, used by `tools/train/train.py`).
//!
//! Each scene draws a random vineyard (spacing, aisle width, posts, jitter, missing vines), a
//! random robot (camera and mount of either robot model), a random pose in the first aisle (looking
//! along the row, or turned toward it for close-ups like the real thumbnails), and a random
//! [`Look`]: sun, exposure, fog, motion blur, grass. That is a lab scene ([`SceneKind::Lab`],
//! exactly the scenes of earlier versions). A field scene ([`SceneKind::Field`]) draws more
//! after it (so its objects differ from the lab scene of the same number): the soil's and
//! grass's colours, soft or hard light (a sun low behind the row, deep shadows, glare), and on a
//! share of the scenes a summer row ([`Style`]): a dense canopy with gaps, cordons and canes,
//! posts of wood, concrete and steel of several widths; and on every field scene gnarled
//! trunks (`Style::gnarl`, drawn from the scene's stream, so the renderer's seed and every
//! object after it differ from the scene of the same number drawn before gnarling existed).
//! Two shares draw nothing when they are 0 (their default), so the sets of earlier versions
//! are unchanged: rows that lost most of their vines (`sparse_share`), and rows whose posts
//! look like the trunks (`lookalike_share`: bark colours, every second or third vine).
//! Everything comes from the scene's seed, so a scene set is reproducible. Each scene has a
//! trunk mask and a post mask.

use super::render::{DepthModel, Image, Look, Renderer, Style, scaled};
use super::robot::RobotModel;
use super::world::Truth;
use crate::rng::Rng;
use crate::scenario::{RobotKind, World};
use std::path::Path;
use vinepilot_hal::fault::SplitMix64;

/// The options of a scene set.
#[derive(Clone, Copy, Debug)]
pub struct SceneOptions {
    /// Image width, pixels (the height keeps the camera's aspect).
    pub width_px: u32,
    /// Share of scenes with fog, 0–1.
    pub fog_share: f64,
    /// Share of scenes that are a summer row (dense canopy, canes, varied posts), 0–1
    /// (field scenes only).
    pub summer_share: f64,
    /// Share of scenes whose row has lost most of its vines (60–100 % missing), 0–1: rows of
    /// posts with few or no trunks, which teach a model that a post standing alone is not a
    /// trunk. At 0 (the default) no draw is made for it, so the sets of earlier versions are
    /// unchanged.
    pub sparse_share: f64,
    /// Share of scenes whose posts look like the trunks ([`Style::bark_posts`]: bark colours
    /// and texture, trunk widths) and stand every second or third vine, 0–1: drawn after the
    /// posts that the shipped model takes for trunks most (near posts in line with trunks of
    /// their shade; `tools/train/posts_where.py`), which training on them did not mend (the
    /// model card). At 0 (the default) no draw is made for it.
    pub lookalike_share: f64,
    /// Field scenes (summer rows, soils and grasses, hard light) or the lab scenes of earlier
    /// versions (exactly the images the one-class models before issue 15 trained on).
    pub kind: SceneKind,
}

/// Which scenes a set holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SceneKind {
    /// The lab scenes: sparse canopy, two post kinds, soft light.
    Lab,
    /// The field scenes: the lab scenes' draws and, on top, soils and grasses, hard light on a
    /// third, and summer rows ([`Style`]) on a share.
    Field,
}

impl Default for SceneOptions {
    fn default() -> Self {
        Self {
            width_px: 256,
            fog_share: 0.25,
            summer_share: 0.5,
            sparse_share: 0.0,
            lookalike_share: 0.0,
            kind: SceneKind::Field,
        }
    }
}

/// Scene number `index` of the set with `seed`.
pub fn scene(seed: u64, index: u64, opt: &SceneOptions) -> Image {
    let mut rng = Rng::new(seed ^ index.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let u = |r: &mut Rng, a: f64, b: f64| a + (b - a) * r.unit();
    let lookalike = opt.lookalike_share > 0.0 && rng.unit() < opt.lookalike_share;
    let world = World {
        vines_per_row: 12,
        spacing_m: u(&mut rng, 0.7, 1.3),
        row_spacing_m: u(&mut rng, 2.0, 3.0),
        jitter_m: u(&mut rng, 0.0, 0.08),
        missing: if opt.sparse_share > 0.0 && rng.unit() < opt.sparse_share {
            u(&mut rng, 0.6, 1.0)
        } else {
            u(&mut rng, 0.0, 0.15)
        },
        posts_every: match opt.kind {
            _ if lookalike => [2, 3][(rng.unit() * 2.0) as usize % 2],
            SceneKind::Lab => [0, 3, 4, 5, 6][(rng.unit() * 5.0) as usize % 5],
            SceneKind::Field => [0, 2, 3, 4, 5, 6][(rng.unit() * 6.0) as usize % 6],
        },
        bend_rad: u(&mut rng, -0.2, 0.2),
        ..World::default()
    };
    let truth = Truth::build(&world, &mut SplitMix64::new(rng.bits()));
    let model = RobotModel::of(if rng.unit() < 0.5 {
        RobotKind::Aliengo
    } else {
        RobotKind::Hyqreal
    });
    let cam = scaled(&model.camera, opt.width_px);
    let s = truth.aisles[0].start;
    let (sx, sy, syaw) = (s.x_m, s.y_m, s.yaw_rad);
    let along = u(&mut rng, 1.0, 7.0);
    // Looking along the row most of the time, turned toward the row for close-ups otherwise.
    let turn = if rng.unit() < 0.6 {
        u(&mut rng, -0.25, 0.35)
    } else {
        u(&mut rng, 0.6, 1.5)
    };
    let side = u(&mut rng, -0.4, 0.5);
    let pose = crate::pose::SimPose::new(
        sx + along * syaw.cos() - side * syaw.sin(),
        sy + along * syaw.sin() + side * syaw.cos(),
        syaw + turn,
    );
    // ±3.14 rad rather than ±π: the scene set the shipped model trained on was drawn so.
    #[allow(clippy::approx_constant)]
    let look = Look {
        sun_azimuth: u(&mut rng, -3.14, 3.14),
        sun_elevation: u(&mut rng, 0.2, 1.3),
        exposure: u(&mut rng, 0.6, 1.4),
        fog_visibility_m: if rng.unit() < opt.fog_share {
            u(&mut rng, 2.5, 12.0)
        } else {
            0.0
        },
        blur_px: if rng.unit() < 0.3 {
            1 + (rng.unit() * 2.0) as u32
        } else {
            0
        },
        grass: u(&mut rng, 0.0, 0.8),
        texture_seed: rng.bits(),
        ..Look::default()
    };
    let (look, style) = match opt.kind {
        SceneKind::Lab => (look, Style::default()),
        SceneKind::Field => field_look(look, &mut rng, syaw + turn, opt),
    };
    let style = Style {
        bark_posts: lookalike,
        ..style
    };
    let sensor = DepthModel {
        range_m: 8.0,
        noise_m: 0.005,
        hole_fraction: 0.1,
    };
    Renderer::styled(&truth.things, rng.bits(), &style).render(
        &cam,
        &model.mount(),
        pose,
        &look,
        &sensor,
        &mut rng,
    )
}

/// The field scenes' draws on top of a lab scene's `look`: soil and grass colours, hard light
/// (the sun often low ahead of the camera's heading `heading`: backlight through the row), and
/// the row's [`Style`].
fn field_look(look: Look, rng: &mut Rng, heading: f64, opt: &SceneOptions) -> (Look, Style) {
    let u = |r: &mut Rng, a: f64, b: f64| a + (b - a) * r.unit();
    // Soil from grey stone to red clay and pale sand; grass from lush to dry.
    let soil = u(rng, 0.0, 1.0);
    let look = Look {
        soil_tint: [
            0.85 + 0.35 * soil,
            0.85 + 0.15 * soil * (1.0 - soil) * 4.0 - 0.1 * soil,
            1.05 - 0.35 * soil,
        ],
        grass_tint: {
            let dry = u(rng, 0.0, 1.0);
            [1.0 + 0.9 * dry, 1.0 + 0.15 * dry, 1.0 + 0.3 * dry]
        },
        ..look
    };
    // Hard light on a third of the scenes: deep shadows, the sun often low behind the row.
    let look = if rng.unit() < 0.33 {
        let behind = rng.unit() < 0.6;
        let ambient = u(rng, 0.12, 0.3);
        Look {
            ambient,
            direct: 1.0 - ambient,
            glare: u(rng, 0.2, 0.6),
            sun_azimuth: if behind {
                heading + u(rng, -0.5, 0.5)
            } else {
                look.sun_azimuth
            },
            sun_elevation: if behind {
                u(rng, 0.12, 0.45)
            } else {
                look.sun_elevation
            },
            exposure: look.exposure * u(rng, 0.9, 1.3),
            ..look
        }
    } else {
        look
    };
    let style = if rng.unit() < opt.summer_share {
        Style {
            canopy: u(rng, 0.4, 1.0),
            leaf_gaps: u(rng, 0.15, 0.45),
            canes: true,
            varied_posts: true,
            ..Style::default()
        }
    } else {
        Style {
            canes: rng.unit() < 0.5,
            varied_posts: rng.unit() < 0.5,
            ..Style::default()
        }
    };
    // Field trunks are gnarled, from a young vine's nearly straight stem to an old one's.
    let style = Style {
        gnarl: u(rng, 0.2, 1.0),
        ..style
    };
    (look, style)
}

/// The files of scene `i` in a set's folder: the RGB, the trunk mask, the depth and the post
/// mask.
pub fn file_names(i: u64) -> [String; 4] {
    let stem = format!("scene-{i:05}");
    [
        format!("{stem}.jpg"),
        format!("{stem}_mask.png"),
        format!("{stem}_depth.png"),
        format!("{stem}_post.png"),
    ]
}

/// Writes scenes `0..count` of the set with `seed` into `dir`: `scene-NNNNN.jpg` (RGB, quality
/// 92), `scene-NNNNN_mask.png` (trunks: 0 / 255), `scene-NNNNN_post.png` (posts: 0 / 255) and
/// `scene-NNNNN_depth.png` (16-bit, millimetres, 0 = no return): the layout
/// `vinepilot seg-eval` and `tools/train/train.py` read. `progress` is called after each scene
/// with the number done.
pub fn write_set(
    dir: &Path,
    seed: u64,
    count: u64,
    opt: &SceneOptions,
    progress: &mut dyn FnMut(u64),
) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: cannot create ({e})", dir.display()))?;
    for i in 0..count {
        let img = scene(seed, i, opt);
        let (w, h) = (img.width, img.height);
        let [jpg_path, mask_path, depth_path, post_path] = file_names(i).map(|n| dir.join(n));
        let save = |r: image::ImageResult<()>, p: &Path| {
            r.map_err(|e| format!("{}: cannot write ({e})", p.display()))
        };
        let rgb = image::RgbImage::from_raw(w, h, img.rgb).ok_or("RGB buffer size")?;
        let mut jpg = std::fs::File::create(&jpg_path)
            .map_err(|e| format!("{}: cannot create ({e})", jpg_path.display()))?;
        save(
            image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpg, 92).encode_image(&rgb),
            &jpg_path,
        )?;
        let mask = image::GrayImage::from_raw(w, h, img.mask).ok_or("mask buffer size")?;
        save(mask.save(&mask_path), &mask_path)?;
        let post = image::GrayImage::from_raw(w, h, img.post_mask).ok_or("post mask size")?;
        save(post.save(&post_path), &post_path)?;
        let mm: Vec<u16> = img
            .depth
            .iter()
            .map(|&z| (z * 1000.0).round().clamp(0.0, 65535.0) as u16)
            .collect();
        let depth = image::ImageBuffer::<image::Luma<u16>, _>::from_raw(w, h, mm)
            .ok_or("depth buffer size")?;
        save(depth.save(&depth_path), &depth_path)?;
        progress(i + 1);
    }
    Ok(())
}

#[cfg(test)]
mod tests;
