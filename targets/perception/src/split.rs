//! Splitting an instance by depth where two trunks touch in the image.
//!
//! A semantic mask gives one connected component for two trunks that overlap in the image (a
//! near trunk in front of a farther one, common when looking along a row). Their depths differ
//! by about the vine spacing, so the instance's valid depths form two groups. [`by_depth`] sorts
//! them, finds the widest gap, and splits when the gap is at least [`SPLIT_GAP_M`] and each
//! side holds at least [`MIN_SHARE`] of the pixels (and [`super::MIN_INSTANCE_PX`]); pixels
//! without depth stay with neither part. Each part gets its own label image, bounding box and
//! reference pixel by the core's rule ([`vinepilot_core::instance::reference_pixel`]).

use vinepilot_core::depth::{DepthImage, PixelRect};
use vinepilot_core::instance::{Instance, reference_pixel};

/// Smallest depth gap between two trunks of one instance, metres (well below the 0.7–1.3 m
/// spacing of vines, well above the depth noise across a trunk).
pub const SPLIT_GAP_M: f32 = 0.3;
/// Smallest share of the instance's valid-depth pixels on each side of the gap.
pub const MIN_SHARE: f32 = 0.2;

/// One part of a split instance: a label image (`1` on the part), its box and reference pixel.
pub struct Part {
    /// `width·height` labels: 1 on the part, 0 elsewhere.
    pub labels: Vec<u8>,
    /// The part as an instance with label 1.
    pub instance: Instance,
}

/// The two parts of instance `i` (labelled `i.label` in `labels`) if its depths fall in two
/// groups; `None` otherwise.
pub fn by_depth(i: &Instance, labels: &[u8], depth: &DepthImage<'_>) -> Option<[Part; 2]> {
    let (w, h) = (depth.width() as usize, depth.height() as usize);
    let b = i.bbox;
    let mut zs: Vec<f32> = Vec::with_capacity(i.area_px as usize);
    for y in b.y0..=b.y1 {
        for x in b.x0..=b.x1 {
            if labels.get(y as usize * w + x as usize) == Some(&i.label) {
                let z = depth.metres_at(x, y);
                if z.is_finite() && z > 0.0 {
                    zs.push(z);
                }
            }
        }
    }
    if zs.len() < 2 * super::MIN_INSTANCE_PX as usize {
        return None;
    }
    zs.sort_by(f32::total_cmp);
    let n = zs.len();
    let lo = ((n as f32 * MIN_SHARE) as usize).max(super::MIN_INSTANCE_PX as usize);
    let (gap, at) = (lo..n.saturating_sub(lo))
        .map(|k| (zs[k] - zs[k - 1], k))
        .max_by(|a, b| a.0.total_cmp(&b.0))?;
    if gap < SPLIT_GAP_M {
        return None;
    }
    let cut = (zs[at] + zs[at - 1]) / 2.0;
    let part = |near: bool| {
        let mut l = vec![0u8; w * h];
        let mut r = PixelRect {
            x0: u32::MAX,
            y0: u32::MAX,
            x1: 0,
            y1: 0,
        };
        let mut area = 0;
        for y in b.y0..=b.y1 {
            for x in b.x0..=b.x1 {
                let k = y as usize * w + x as usize;
                let z = depth.metres_at(x, y);
                if labels.get(k) == Some(&i.label) && z.is_finite() && z > 0.0 && (z < cut) == near
                {
                    l[k] = 1;
                    area += 1;
                    (r.x0, r.y0, r.x1, r.y1) = (r.x0.min(x), r.y0.min(y), r.x1.max(x), r.y1.max(y));
                }
            }
        }
        let reference = reference_pixel(&l, w, 1, r);
        Part {
            labels: l,
            instance: Instance {
                label: 1,
                area_px: area,
                bbox: r,
                reference,
            },
        }
    };
    Some([part(true), part(false)])
}
