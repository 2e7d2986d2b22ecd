//! Reliable depth at a trunk pixel: the paper's Algorithm 2 and a robust mask median.
//!
//! **Paper, Algorithm 2** ([`window_mean`]): a square window around pixel (x, y) grows by
//! `nPixels` per iteration (half-width `i·nPixels`, clipped to the image) until the mean of the
//! valid depths inside it is defined, or the window covers the whole image. Two deliberate
//! readings, both documented in `docs/`: the first window is always evaluated (the paper's
//! `while` test, read literally, skips a 1×1 image), and the window is grown incrementally (only
//! the newly covered ring is read), which gives the same mean up to summation order (the sum
//! is kept in `f64`).
//!
//! **Robust** ([`mask_median`], [`window_median`]): the median of the valid depths *inside the
//! trunk's instance mask* — at a trunk's edge a window mixes trunk and background and its mean
//! is a depth where nothing is. Without a mask, or with no valid depth in it, the window grows as
//! in Algorithm 2 but only to `max_half_window_px`, and its median is taken. At most
//! [`MAX_MEDIAN_SAMPLES`] samples are kept, taken with a fixed stride, so the estimate needs no
//! heap and is deterministic.
//!
//! Invalid depth is NaN, ±∞, 0 or outside the sensor's [`DepthRange`]. Depth buffers are
//! borrowed, row-major, `width·height` long: metres as `f32` (REP 118 32FC1) or raw `u16` with a
//! scale in metres per unit (16UC1 = millimetres, scale 0.001; TUM RGB-D: 1/5000). After a
//! constructor returned `Ok`, no function here panics on any pixel, mask or range.

mod image;

use crate::config::{DepthConfig, DepthRange, MAX_MEDIAN_SAMPLES, Method};
pub use image::{DepthError, DepthImage, Mask, PixelRect};

/// A depth estimate and what it rests on.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct DepthSample {
    /// The depth, metres along the optical axis.
    pub z_m: f32,
    /// Valid pixels the estimate used, pixels.
    pub support_px: u32,
    /// Half-width of the final window, pixels (0 for a mask estimate).
    pub half_window_px: u32,
}

/// Grows the window of Algorithm 2 around (`x`, `y`) by `cfg.n_pixels` per step and returns
/// the final window, its half-width and its valid-pixel count: stops when
/// `cfg.min_support_px` valid pixels are in it, when it covers the image, or after the window
/// of half-width ≥ `cfg.max_half_window_px` was read. `cfg.method` is not looked at.
fn grow(
    img: &DepthImage<'_>,
    x: u32,
    y: u32,
    cfg: &DepthConfig,
    mut on_valid: impl FnMut(f32),
) -> Result<(PixelRect, u32, u32), DepthError> {
    if x >= img.width || y >= img.height {
        return Err(DepthError::PixelOutside);
    }
    let (max_half, min_support, range) = (cfg.max_half_window_px, cfg.min_support_px, &cfg.range);
    let step = cfg.n_pixels.max(1);
    let mut count = 0u32;
    let mut old: Option<PixelRect> = None;
    let mut i = 1u32;
    loop {
        let half = i.saturating_mul(step).min(max_half.max(1));
        let rect = img.window(x, y, half);
        img.visit_ring(old, rect, &mut |z| {
            if range.accepts(z) {
                count = count.saturating_add(1);
                on_valid(z);
            }
        });
        if count >= min_support.max(1) {
            return Ok((rect, half, count));
        }
        if img.covers_image(rect) || half >= max_half {
            return Err(DepthError::NoValidDepth);
        }
        old = Some(rect);
        i = i.saturating_add(1);
    }
}

/// The paper's Algorithm 2: mean of the valid depths in a window grown by `cfg.n_pixels` per
/// step around pixel (`x`, `y`) (column, row). `cfg.max_half_window_px` caps the half-width
/// (`u32::MAX` = the paper: grow until the whole image is covered); `cfg.min_support_px` is
/// the number of valid pixels needed (paper: 1); validity is `cfg.range`. `cfg.method` is not
/// looked at.
pub fn window_mean(
    img: &DepthImage<'_>,
    x: u32,
    y: u32,
    cfg: &DepthConfig,
) -> Result<DepthSample, DepthError> {
    let mut sum = 0.0f64;
    let (_, half, count) = grow(img, x, y, cfg, |z| sum += z as f64)?;
    Ok(DepthSample {
        z_m: (sum / count as f64) as f32,
        support_px: count,
        half_window_px: half,
    })
}

/// Median of the valid depths in a window grown as in Algorithm 2 (robust variant without a
/// mask). Arguments as for [`window_mean`].
pub fn window_median(
    img: &DepthImage<'_>,
    x: u32,
    y: u32,
    cfg: &DepthConfig,
) -> Result<DepthSample, DepthError> {
    let (rect, half, count) = grow(img, x, y, cfg, |_| {})?;
    let (z, _) = median_of(img, rect, None, &cfg.range).ok_or(DepthError::NoValidDepth)?;
    Ok(DepthSample {
        z_m: z,
        support_px: count,
        half_window_px: half,
    })
}

/// Median of the valid depths (`cfg.range`) inside `mask` within `roi` (the instance's bounding
/// box; clipped to the image). Needs at least `cfg.min_support_px` valid pixels.
pub fn mask_median(
    img: &DepthImage<'_>,
    mask: &Mask<'_>,
    roi: PixelRect,
    cfg: &DepthConfig,
) -> Result<DepthSample, DepthError> {
    let (min_support, range) = (cfg.min_support_px, &cfg.range);
    if mask.width != img.width || mask.height != img.height {
        return Err(DepthError::MaskSizeMismatch);
    }
    if roi.x0 > roi.x1 || roi.y0 > roi.y1 || roi.x0 >= img.width || roi.y0 >= img.height {
        return Err(DepthError::PixelOutside);
    }
    let roi = PixelRect {
        x1: roi.x1.min(img.width - 1),
        y1: roi.y1.min(img.height - 1),
        ..roi
    };
    let (z, count) = median_of(img, roi, Some(mask), range).ok_or(DepthError::NoValidDepth)?;
    if count < min_support.max(1) {
        return Err(DepthError::NoValidDepth);
    }
    Ok(DepthSample {
        z_m: z,
        support_px: count,
        half_window_px: 0,
    })
}

/// Median of the valid depths of `rect` (masked) and how many there are. All of them are used
/// when there are at most [`MAX_MEDIAN_SAMPLES`] (one pass); otherwise a second pass takes every
/// `ceil(count / MAX_MEDIAN_SAMPLES)`-th. The median is found by selection (O(n)), not sorting.
fn median_of(
    img: &DepthImage<'_>,
    rect: PixelRect,
    mask: Option<&Mask<'_>>,
    range: &DepthRange,
) -> Option<(f32, u32)> {
    // A small region (a trunk's mask box in a small patch) needs only a small buffer: the same
    // result, without clearing a full-size one for every trunk.
    let area = (rect.x1 - rect.x0 + 1) as usize * (rect.y1 - rect.y0 + 1) as usize;
    if area <= SMALL_REGION {
        median_in::<SMALL_REGION>(img, rect, mask, range)
    } else {
        median_in::<MAX_MEDIAN_SAMPLES>(img, rect, mask, range)
    }
}

/// Regions of at most this many pixels use a buffer of this size.
const SMALL_REGION: usize = 64;

/// [`median_of`] with a buffer of `N` samples (`N` ≤ [`MAX_MEDIAN_SAMPLES`]; a region with more
/// valid pixels than `N` is sub-sampled to at most `N`).
fn median_in<const N: usize>(
    img: &DepthImage<'_>,
    rect: PixelRect,
    mask: Option<&Mask<'_>>,
    range: &DepthRange,
) -> Option<(f32, u32)> {
    let mut buf = [0.0f32; N];
    let (mut n, mut count) = (0usize, 0u32);
    img.visit_rect(rect, mask, &mut |z| {
        if range.accepts(z) {
            if let Some(slot) = buf.get_mut(n) {
                *slot = z;
                n += 1;
            }
            count = count.saturating_add(1);
        }
    });
    if count as usize > N {
        let stride = (count as usize).div_ceil(N);
        let mut seen = 0usize;
        n = 0;
        img.visit_rect(rect, mask, &mut |z| {
            if range.accepts(z) {
                if seen.is_multiple_of(stride)
                    && let Some(slot) = buf.get_mut(n)
                {
                    *slot = z;
                    n += 1;
                }
                seen += 1;
            }
        });
    }
    let samples = buf.get_mut(..n)?;
    if samples.is_empty() {
        return None;
    }
    let mid = samples.len() / 2;
    let odd = samples.len() % 2 == 1;
    let (left, hi, _) = samples.select_nth_unstable_by(mid, f32::total_cmp);
    let hi = *hi;
    if odd {
        Some((hi, count))
    } else {
        let lo = left.iter().copied().max_by(f32::total_cmp)?;
        Some((lo + (hi - lo) * 0.5, count))
    }
}

/// Reliable depth at pixel (`x`, `y`) as configured: `Paper` runs Algorithm 2
/// ([`window_mean`]); `Robust` takes the mask median when an instance mask and its bounding box
/// are given and hold enough valid depth, and the capped window median otherwise.
pub fn reliable_depth(
    img: &DepthImage<'_>,
    x: u32,
    y: u32,
    instance: Option<(&Mask<'_>, PixelRect)>,
    cfg: &DepthConfig,
) -> Result<DepthSample, DepthError> {
    match cfg.method {
        Method::Paper => window_mean(img, x, y, cfg),
        Method::Robust => {
            if let Some((mask, roi)) = instance {
                match mask_median(img, mask, roi, cfg) {
                    Err(DepthError::NoValidDepth) => {}
                    other => return other,
                }
            }
            window_median(img, x, y, cfg)
        }
    }
}

#[cfg(test)]
#[path = "depth_tests.rs"]
mod tests;
