//! Trunk instances from a segmentation mask, on borrowed buffers (DESIGN.md step 2).
//!
//! The paper's detector (Mask R-CNN) gives one mask per trunk. Semantic segmenters, and the
//! lab's colour segmenter, give one mask for all trunks; this module splits it into instances:
//! a two-pass, 4-connected component labelling with a bounded union-find ([`MAX_PROVISIONAL`]
//! provisional labels, on the stack), writing the final instance labels into a caller-provided
//! buffer. Each instance gets its area, bounding box and *reference pixel*: the mean column of
//! the lowest fifth of the instance, a tenth of its height above its lowest row. That is the
//! trunk's lower part, where it meets the ground; the paper takes its x, y for the waypoint.
//!
//! At most [`MAX_INSTANCES`] instances are kept (the largest, when there are more; the rest are
//! counted as dropped). Instances smaller than `min_area_px` are ignored (speckle). No
//! allocation; bad sizes are error values; no input panics.

use crate::depth::PixelRect;
use heapless::Vec;

pub use crate::config::{MAX_INSTANCES, MAX_PROVISIONAL};

/// One trunk instance.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Instance {
    /// Its label in the label image (1 ..= `MAX_INSTANCES`).
    pub label: u8,
    /// Pixels in it.
    pub area_px: u32,
    /// Its bounding box.
    pub bbox: PixelRect,
    /// Reference pixel (column, row): the trunk's lower part.
    pub reference: (u32, u32),
}

/// Why a mask gave no instances.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum InstanceError {
    /// Width or height was zero.
    ZeroSize,
    /// A buffer's length was not `width·height`.
    LengthMismatch,
    /// More than [`MAX_PROVISIONAL`] fragments in the first pass.
    TooFragmented,
}

impl core::fmt::Display for InstanceError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::ZeroSize => "mask has zero width or height",
            Self::LengthMismatch => "mask, scratch and label buffers must be width*height long",
            Self::TooFragmented => "mask has too many fragments to label",
        })
    }
}

impl core::error::Error for InstanceError {}

/// The instances of a mask, and how many were dropped for the capacity.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Instances {
    /// The instances, in raster order of their first pixel.
    pub items: Vec<Instance, MAX_INSTANCES>,
    /// Instances beyond [`MAX_INSTANCES`] that were left out (the smallest).
    pub dropped: u32,
}

fn find(parent: &mut [u16; MAX_PROVISIONAL], mut x: u16) -> u16 {
    // Path halving; every index stays below MAX_PROVISIONAL by construction.
    for _ in 0..MAX_PROVISIONAL {
        let p = parent.get(x as usize).copied().unwrap_or(x);
        if p == x {
            return x;
        }
        let gp = parent.get(p as usize).copied().unwrap_or(p);
        if let Some(slot) = parent.get_mut(x as usize) {
            *slot = gp;
        }
        x = gp;
    }
    x
}

/// The reference pixel (column, row) of the pixels labelled `label` inside `bbox` of a label
/// image `w` pixels wide: the mean column of the lowest fifth of the box, a tenth of its height
/// above its lowest row (the box's middle column if that band holds none of them). Pixels off
/// the buffer count as unlabelled.
pub fn reference_pixel(labels: &[u8], w: usize, label: u8, bbox: PixelRect) -> (u32, u32) {
    let h = bbox.y1.saturating_sub(bbox.y0) + 1;
    let band0 = bbox.y1.saturating_sub(h / 5);
    let (mut sum, mut cnt) = (0u64, 0u64);
    for y in band0..=bbox.y1 {
        for x in bbox.x0..=bbox.x1 {
            if labels.get(y as usize * w + x as usize) == Some(&label) {
                sum += u64::from(x);
                cnt += 1;
            }
        }
    }
    let u = sum
        .checked_div(cnt)
        .map_or((bbox.x0 + bbox.x1) / 2, |m| m as u32);
    (u, bbox.y1.saturating_sub(h / 10))
}

/// Splits `mask` (`width`·`height`, row-major; a pixel is trunk if its value is ≥ `threshold`)
/// into instances of at least `min_area_px` pixels. `scratch` (u16) and `labels` (u8) are
/// `width`·`height` buffers the caller owns; afterwards `labels` holds each pixel's instance
/// label (0 = none), for [`crate::depth::Mask::labelled`].
pub fn extract(
    mask: &[u8],
    width: u32,
    height: u32,
    threshold: u8,
    min_area_px: u32,
    scratch: &mut [u16],
    labels: &mut [u8],
) -> Result<Instances, InstanceError> {
    if width == 0 || height == 0 {
        return Err(InstanceError::ZeroSize);
    }
    let n = (width as usize).saturating_mul(height as usize);
    if mask.len() != n || scratch.len() != n || labels.len() != n {
        return Err(InstanceError::LengthMismatch);
    }
    let w = width as usize;
    let mut parent = [0u16; MAX_PROVISIONAL];
    let mut next: u16 = 1;
    // Pass 1: provisional labels, with equivalences in `parent`.
    for i in 0..n {
        let fg = mask.get(i).is_some_and(|&m| m >= threshold.max(1));
        let mut l = 0u16;
        if fg {
            let left = if i % w > 0 {
                scratch.get(i - 1).copied().unwrap_or(0)
            } else {
                0
            };
            let up = if i >= w {
                scratch.get(i - w).copied().unwrap_or(0)
            } else {
                0
            };
            l = match (left, up) {
                (0, 0) => {
                    if next as usize >= MAX_PROVISIONAL {
                        return Err(InstanceError::TooFragmented);
                    }
                    if let Some(p) = parent.get_mut(next as usize) {
                        *p = next;
                    }
                    next += 1;
                    next - 1
                }
                (a, 0) | (0, a) => a,
                (a, b) => {
                    let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
                    let (lo, hi) = (ra.min(rb), ra.max(rb));
                    if let Some(p) = parent.get_mut(hi as usize) {
                        *p = lo;
                    }
                    lo
                }
            };
        }
        if let Some(s) = scratch.get_mut(i) {
            *s = l;
        }
    }
    // Pass 2: per root, area and bounding box.
    #[derive(Clone, Copy)]
    struct Acc {
        area: u32,
        x0: u32,
        y0: u32,
        x1: u32,
        y1: u32,
    }
    let mut acc = [Acc {
        area: 0,
        x0: u32::MAX,
        y0: u32::MAX,
        x1: 0,
        y1: 0,
    }; MAX_PROVISIONAL];
    for i in 0..n {
        let l = scratch.get(i).copied().unwrap_or(0);
        if l == 0 {
            continue;
        }
        let r = find(&mut parent, l);
        if let Some(s) = scratch.get_mut(i) {
            *s = r;
        }
        let (x, y) = ((i % w) as u32, (i / w) as u32);
        if let Some(a) = acc.get_mut(r as usize) {
            a.area += 1;
            a.x0 = a.x0.min(x);
            a.y0 = a.y0.min(y);
            a.x1 = a.x1.max(x);
            a.y1 = a.y1.max(y);
        }
    }
    // Keep the largest MAX_INSTANCES roots of at least min_area_px, in raster order.
    let mut keep: Vec<(u16, u32), MAX_INSTANCES> = Vec::new();
    let mut dropped = 0u32;
    for r in 1..next {
        let Some(a) = acc.get(r as usize) else {
            continue;
        };
        if find(&mut parent, r) != r || a.area < min_area_px.max(1) {
            continue;
        }
        if keep.push((r, a.area)).is_err() {
            // Full: replace the smallest if this one is larger.
            dropped += 1;
            if let Some((k, _)) = keep.iter().enumerate().min_by_key(|(_, (_, area))| *area)
                && keep.get(k).is_some_and(|(_, area)| *area < a.area)
                && let Some(slot) = keep.get_mut(k)
            {
                *slot = (r, a.area);
            }
        }
    }
    keep.sort_unstable_by_key(|(r, _)| *r);
    // Pass 3: final labels, and each instance's reference pixel from its lowest fifth.
    let mut out = Instances {
        items: Vec::new(),
        dropped,
    };
    for (l, &r) in labels.iter_mut().zip(scratch.iter()) {
        // Most pixels are background: no search for them.
        *l = if r == 0 {
            0
        } else {
            keep.iter()
                .position(|(k, _)| *k == r)
                .map_or(0, |p| p as u8 + 1)
        };
    }
    for (idx, (r, area)) in keep.iter().enumerate() {
        let Some(a) = acc.get(*r as usize).copied() else {
            continue;
        };
        let label = idx as u8 + 1;
        let bbox = PixelRect {
            x0: a.x0,
            y0: a.y0,
            x1: a.x1,
            y1: a.y1,
        };
        let instance = Instance {
            label,
            area_px: *area,
            bbox,
            reference: reference_pixel(labels, w, label, bbox),
        };
        // `keep` holds at most MAX_INSTANCES, so this never fails; were it to, it is counted.
        if out.items.push(instance).is_err() {
            out.dropped += 1;
        }
    }
    Ok(out)
}

#[cfg(test)]
#[path = "instance_tests.rs"]
mod tests;
