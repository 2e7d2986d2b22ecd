//! Bilinear resampling between a frame and the network's working and output resolutions: the
//! frame scaled to the network's input (RGB bytes to CHW floats in 0..1, [`to_chw`]), the
//! output's probabilities scaled back to the frame as scores 0–255 ([`upsample_scores`]), and
//! one bilinear sample of a float map ([`bilinear`]). Pixel centres sit at integer + 0.5
//! everywhere, so a map and its rescaled copy cover the same area. The glue around the
//! paper's grapevine identification (Sec. III-B: the trunk segmentation that feeds its
//! Algorithm 2), not part of the method itself.

use super::Rgb;

/// Bilinear sample of a `w`×`h` single-channel float image at (x, y) (pixel centres at
/// integer + 0.5).
pub(crate) fn bilinear(img: &[f32], w: usize, h: usize, x: f32, y: f32) -> f32 {
    let (fx, fy) = (
        (x - 0.5).clamp(0.0, (w - 1) as f32),
        (y - 0.5).clamp(0.0, (h - 1) as f32),
    );
    let (x0, y0) = (fx.floor() as usize, fy.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (ax, ay) = (fx - x0 as f32, fy - y0 as f32);
    let p = |x: usize, y: usize| img[y * w + x];
    (p(x0, y0) * (1.0 - ax) + p(x1, y0) * ax) * (1.0 - ay)
        + (p(x0, y1) * (1.0 - ax) + p(x1, y1) * ax) * ay
}

/// Bilinear taps along one axis: for each of `n` output samples over `src` input samples, the
/// two source indices and the weight of the second (pixel centres at integer + 0.5).
fn taps(n: usize, src: usize) -> Vec<(usize, usize, f32)> {
    let k = src as f32 / n as f32;
    (0..n)
        .map(|i| {
            let f = ((i as f32 + 0.5) * k - 0.5).clamp(0.0, (src - 1) as f32);
            let i0 = f.floor() as usize;
            (i0, (i0 + 1).min(src - 1), f - i0 as f32)
        })
        .collect()
}

/// `rgb` resized to `w`×`h` (bilinear) as CHW floats in 0..1.
pub fn to_chw(rgb: &Rgb<'_>, w: u32, h: u32) -> Vec<f32> {
    let (sw, sh) = (rgb.width as usize, rgb.height as usize);
    let (w, h) = (w as usize, h as usize);
    let plane = w * h;
    let mut out = vec![0.0f32; 3 * plane];
    let d = rgb.data;
    if (w, h) == (sw, sh) {
        for (i, px) in d.chunks_exact(3).enumerate().take(plane) {
            for c in 0..3 {
                out[c * plane + i] = f32::from(px[c]) / 255.0;
            }
        }
        return out;
    }
    let (tx, ty) = (taps(w, sw), taps(h, sh));
    // Each output row: its two source rows blended along x (channel planes of `w`), then the
    // two blended rows along y; the same operations, in the same order, as one pixel at a time.
    let along_x = |row: &[u8], dst: &mut [f32]| {
        for (x, &(x0, x1, ax)) in tx.iter().enumerate() {
            let (p0, p1) = (&row[3 * x0..3 * x0 + 3], &row[3 * x1..3 * x1 + 3]);
            for c in 0..3 {
                let (a, b) = (f32::from(p0[c]), f32::from(p1[c]));
                dst[c * w + x] = a + (b - a) * ax;
            }
        }
    };
    let (mut top, mut bot) = (vec![0f32; 3 * w], vec![0f32; 3 * w]);
    for (y, &(y0, y1, ay)) in ty.iter().enumerate() {
        along_x(&d[3 * y0 * sw..3 * (y0 + 1) * sw], &mut top);
        along_x(&d[3 * y1 * sw..3 * (y1 + 1) * sw], &mut bot);
        for c in 0..3 {
            let dst = &mut out[c * plane + y * w..c * plane + (y + 1) * w];
            for ((o, t), b) in dst.iter_mut().zip(&top[c * w..]).zip(&bot[c * w..]) {
                *o = (t + (b - t) * ay) / 255.0;
            }
        }
    }
    out
}

/// The `ow`×`oh` probability map `prob` resized to `w`×`h` (bilinear) as scores 0–255.
/// Separable: each source row is first interpolated to the full width, then each output row is
/// one blend of two of those rows.
pub fn upsample_scores(prob: &[f32], ow: usize, oh: usize, w: usize, h: usize, out: &mut [u8]) {
    let (tx, ty) = (taps(w, ow), taps(h, oh));
    let mut wide = vec![0f32; oh * w];
    for (y, dst) in wide.chunks_exact_mut(w).enumerate() {
        let src = &prob[y * ow..(y + 1) * ow];
        for (d, &(x0, x1, ax)) in dst.iter_mut().zip(&tx) {
            *d = src[x0] + (src[x1] - src[x0]) * ax;
        }
    }
    for (y, &(y0, y1, ay)) in ty.iter().enumerate() {
        let (r0, r1) = (&wide[y0 * w..(y0 + 1) * w], &wide[y1 * w..(y1 + 1) * w]);
        blend_row(r0, r1, ay, &mut out[y * w..(y + 1) * w]);
    }
}

/// One output row of scores, `a + (b - a)·t` scaled to 0–255: clamped to 0..1, times 255,
/// rounded half up (`(s·255 + 0.5)` truncated, as `as u8` would; a NaN gives 0). The
/// truncation is written in float additions and bit operations, which the compiler runs on
/// whole vectors; the saturating `as u8` it ran one value at a time (the whole upsampling to
/// 640×480: 1.40 ms that way, 1.23 ms this way; `docs/performance.md`).
fn blend_row(a: &[f32], b: &[f32], t: f32, out: &mut [u8]) {
    const TWO_23: f32 = 8_388_608.0;
    for ((o, a), b) in out.iter_mut().zip(a).zip(b) {
        // Clamped to 0..1 by comparisons, which turn a NaN into 0 (as `as u8` does) and are
        // one instruction each (`max`/`min`, with their NaN rules, take several).
        let x = a + (b - a) * t;
        let x = if x > 0.0 { x } else { 0.0 };
        let v = if x < 1.0 { x } else { 1.0 } * 255.0 + 0.5;
        // v + 2^23 holds the integer nearest to v in its last bits; one less if that is above v.
        let s = v + TWO_23;
        let nearest = s.to_bits() - TWO_23.to_bits();
        *o = (nearest - u32::from(s - TWO_23 > v)) as u8;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn taps_at_the_same_size_are_the_identity_and_halving_blends_pairs() {
        for (i, &(i0, _, a)) in taps(5, 5).iter().enumerate() {
            assert_eq!((i0, a), (i, 0.0));
        }
        // 4 samples over 8: centres at 1.5, 3.5, ... fall half-way between source pixels.
        for (i, &(i0, i1, a)) in taps(4, 8).iter().enumerate() {
            assert_eq!((i0, i1), (2 * i, 2 * i + 1));
            assert!((a - 0.5).abs() < 1e-6);
        }
        // Upsampling clamps at the borders instead of reading past them.
        let t = taps(8, 2);
        assert_eq!((t[0].0, t[0].2), (0, 0.0));
        assert_eq!(t[7].1, 1);
    }

    #[test]
    fn to_chw_gives_channel_planes_in_0_to_1_at_any_size() {
        let px = [10u8, 128, 255];
        let data: Vec<u8> = px.iter().copied().cycle().take(3 * 6 * 4).collect();
        let rgb = Rgb {
            width: 6,
            height: 4,
            data: &data,
        };
        for (w, h) in [(6, 4), (3, 2), (12, 8)] {
            let chw = to_chw(&rgb, w, h);
            let plane = (w * h) as usize;
            assert_eq!(chw.len(), 3 * plane);
            for (c, v) in px.iter().enumerate() {
                let want = f32::from(*v) / 255.0;
                assert!(
                    chw[c * plane..(c + 1) * plane]
                        .iter()
                        .all(|x| (x - want).abs() < 1e-6)
                );
            }
        }
    }

    #[test]
    fn to_chw_gives_the_bits_of_the_blend_taken_one_pixel_at_a_time() {
        // The resize as first written, one output value at a time.
        fn per_pixel(rgb: &Rgb<'_>, w: usize, h: usize) -> Vec<f32> {
            let (sw, sh) = (rgb.width as usize, rgb.height as usize);
            let (tx, ty) = (taps(w, sw), taps(h, sh));
            let mut out = vec![0.0f32; 3 * w * h];
            for (y, &(y0, y1, ay)) in ty.iter().enumerate() {
                for (x, &(x0, x1, ax)) in tx.iter().enumerate() {
                    for c in 0..3 {
                        let p = |y: usize, x: usize| f32::from(rgb.data[3 * (y * sw + x) + c]);
                        let top = p(y0, x0) + (p(y0, x1) - p(y0, x0)) * ax;
                        let bot = p(y1, x0) + (p(y1, x1) - p(y1, x0)) * ax;
                        out[c * w * h + y * w + x] = (top + (bot - top) * ay) / 255.0;
                    }
                }
            }
            out
        }
        let (sw, sh) = (640usize, 480usize);
        let data: Vec<u8> = (0..3 * sw * sh)
            .map(|i| ((i as u64).wrapping_mul(2_654_435_761) >> 7) as u8)
            .collect();
        let rgb = Rgb {
            width: sw as u32,
            height: sh as u32,
            data: &data,
        };
        for (w, h) in [(192, 144), (192, 112), (77, 31), (800, 600)] {
            let (got, want) = (to_chw(&rgb, w, h), per_pixel(&rgb, w as usize, h as usize));
            let same = got
                .iter()
                .zip(&want)
                .all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(
                same,
                "{w}x{h}: the bits differ from the pixel-at-a-time blend"
            );
        }
    }

    #[test]
    fn upsample_scores_keeps_levels_and_order() {
        let mut out = vec![0u8; 8 * 4];
        upsample_scores(&[0.5; 4], 2, 2, 8, 4, &mut out);
        assert!(out.iter().all(|&s| s == 128));
        // Left column 0, right column 1: each output row rises from 0 to 255.
        upsample_scores(&[0.0, 1.0, 0.0, 1.0], 2, 2, 8, 4, &mut out);
        for row in out.chunks_exact(8) {
            assert_eq!((row[0], row[7]), (0, 255));
            assert!(row.windows(2).all(|p| p[0] <= p[1]));
        }
        // Out-of-range probabilities are clamped, not wrapped.
        upsample_scores(&[1.5, -0.5, 1.5, -0.5], 2, 2, 2, 2, &mut out[..4]);
        assert_eq!(&out[..4], &[255, 0, 255, 0]);
        // A NaN scores 0, as `as u8` makes it.
        upsample_scores(&[f32::NAN; 4], 2, 2, 2, 2, &mut out[..4]);
        assert_eq!(&out[..4], &[0; 4]);
    }

    #[test]
    fn blend_row_gives_the_bytes_of_a_plain_rounding_conversion() {
        // Every score the blend can give near each of the 256 levels' edges, and a sweep.
        let mut v: Vec<f32> = (0..=2_000_000).map(|i| i as f32 / 2_000_000.0).collect();
        for k in 0..=255u32 {
            let edge = (k as f32 + 0.5) / 255.0;
            let mut x = edge;
            for _ in 0..8 {
                v.extend([x, -x]);
                x = f32::from_bits(x.to_bits() - 1);
            }
            x = edge;
            for _ in 0..8 {
                v.push(x);
                x = f32::from_bits(x.to_bits() + 1);
            }
        }
        v.extend([
            -1.0,
            1.5,
            2.0,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            -0.0,
        ]);
        // Blended with their neighbours (and with themselves), as the old code converted them.
        let b: Vec<f32> = v.iter().skip(1).chain(&v[..1]).copied().collect();
        let mut out = vec![0u8; v.len()];
        for (a, b, t) in [(&v, &v, 0.25f32), (&v, &b, 0.25), (&v, &b, 0.7)] {
            blend_row(a, b, t, &mut out);
            for ((a, b), o) in a.iter().zip(b).zip(&out) {
                let want = ((a + (b - a) * t).clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
                assert_eq!(*o, want, "{a:e} {b:e} {t}");
            }
        }
    }

    #[test]
    fn bilinear_is_exact_at_pixel_centres_and_blends_between() {
        let img = [0.0f32, 1.0, 2.0, 3.0];
        assert_eq!(bilinear(&img, 2, 2, 0.5, 0.5), 0.0);
        assert_eq!(bilinear(&img, 2, 2, 1.5, 1.5), 3.0);
        assert!((bilinear(&img, 2, 2, 1.0, 1.0) - 1.5).abs() < 1e-6);
        // Outside the image it clamps to the border.
        assert_eq!(bilinear(&img, 2, 2, -4.0, 0.5), 0.0);
    }
}
