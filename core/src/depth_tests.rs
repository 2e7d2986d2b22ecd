//! Worked examples of Algorithm 2 and the robust median on hand-made depth images.
use super::*;
use crate::config::Config;

const ANY: DepthRange = DepthRange {
    min_m: 0.0,
    max_m: f32::MAX,
};

/// Window parameters: step `n` px, half-width cap `max_half` px, `support` px, `range`.
fn win(n: u32, max_half: u32, support: u32, range: DepthRange) -> DepthConfig {
    DepthConfig {
        method: Method::Paper,
        n_pixels: n,
        max_half_window_px: max_half,
        min_support_px: support,
        range,
    }
}

fn img(data: &[f32], w: u32, h: u32) -> DepthImage<'_> {
    DepthImage::metres(data, w, h).unwrap()
}

#[test]
fn first_window_is_five_by_five_around_the_pixel() {
    // 5x5 of 1.0 with a NaN centre: i = 1, half = nPixels = 2, window covers 24 valid pixels.
    let mut d = [1.0f32; 25];
    d[12] = f32::NAN;
    let s = window_mean(&img(&d, 5, 5), 2, 2, &win(2, u32::MAX, 1, ANY)).unwrap();
    assert_eq!(
        s,
        DepthSample {
            z_m: 1.0,
            support_px: 24,
            half_window_px: 2
        }
    );
}

#[test]
fn window_grows_across_a_hole_until_depth_appears() {
    // 21x21, depth 1 + 0.1 (x - 10) outside a NaN hole x, y in 6..=14. At (10, 10):
    // half 2 (8..12) and half 4 (6..14) see only the hole; half 6 (4..16) sees
    // 13*13 - 9*9 = 88 valid pixels, symmetric about x = 10, so the mean is exactly 1.0.
    let (w, h) = (21u32, 21u32);
    let mut d = [0.0f32; 21 * 21];
    for y in 0..h {
        for x in 0..w {
            let hole = (6..=14).contains(&x) && (6..=14).contains(&y);
            d[(y * w + x) as usize] = if hole {
                f32::NAN
            } else {
                1.0 + 0.1 * (x as f32 - 10.0)
            };
        }
    }
    let s = window_mean(&img(&d, w, h), 10, 10, &win(2, u32::MAX, 1, ANY)).unwrap();
    assert_eq!(s.half_window_px, 6);
    assert_eq!(s.support_px, 88);
    assert!((s.z_m - 1.0).abs() < 1e-6, "{}", s.z_m);
    // With nPixels = 3 the windows are half 3, 6: same answer, reached in two steps.
    let s3 = window_mean(&img(&d, w, h), 10, 10, &win(3, u32::MAX, 1, ANY)).unwrap();
    assert_eq!((s3.half_window_px, s3.support_px), (6, 88));
}

#[test]
fn all_nan_image_grows_to_the_borders_then_fails() {
    let d = [f32::NAN; 7 * 5];
    assert_eq!(
        window_mean(&img(&d, 7, 5), 3, 2, &win(2, u32::MAX, 1, ANY)),
        Err(DepthError::NoValidDepth)
    );
    assert_eq!(
        window_median(&img(&d, 7, 5), 0, 0, &win(2, u32::MAX, 1, ANY)),
        Err(DepthError::NoValidDepth)
    );
}

#[test]
fn corner_pixel_window_is_clipped_and_reaches_the_far_corner() {
    // 10x10, only (9, 9) valid = 5 m. From (0, 0): halves 2, 4, 6, 8 clip to 0..half and miss
    // it; half 10 clips to 0..9, covers the image and finds it.
    let mut d = [f32::NAN; 100];
    d[99] = 5.0;
    let s = window_mean(&img(&d, 10, 10), 0, 0, &win(2, u32::MAX, 1, ANY)).unwrap();
    assert_eq!(
        s,
        DepthSample {
            z_m: 5.0,
            support_px: 1,
            half_window_px: 10
        }
    );
}

#[test]
fn one_pixel_image_is_evaluated() {
    // Read literally, the paper's while-test would skip a 1x1 image; we evaluate it.
    let d = [2.5f32];
    assert_eq!(
        window_mean(&img(&d, 1, 1), 0, 0, &win(2, u32::MAX, 1, ANY))
            .unwrap()
            .z_m,
        2.5
    );
}

#[test]
fn raw_millimetres_treat_zero_as_no_return() {
    // REP 118 16UC1: millimetres, 0 = invalid. 3x3 of zeros with 1500 and 2500 mm.
    let mut d = [0u16; 9];
    d[0] = 1500;
    d[8] = 2500;
    let raw = DepthImage::raw(&d, 3, 3, 0.001).unwrap();
    let s = window_mean(&raw, 1, 1, &win(2, u32::MAX, 1, ANY)).unwrap();
    assert_eq!(s.support_px, 2);
    assert!((s.z_m - 2.0).abs() < 1e-6);
    assert!((raw.metres_at(0, 0) - 1.5).abs() < 1e-6);
    assert!(raw.metres_at(3, 0).is_nan());
    // TUM RGB-D: 5000 units per metre.
    let tum = DepthImage::raw(&[10_000u16], 1, 1, 1.0 / 5000.0).unwrap();
    assert!((tum.metres_at(0, 0) - 2.0).abs() < 1e-6);
}

#[test]
fn out_of_range_depths_are_invalid() {
    let d = [30.0f32, 30.0, 2.0, 30.0];
    let r = DepthRange {
        min_m: 0.2,
        max_m: 15.0,
    };
    assert_eq!(
        window_mean(&img(&d, 2, 2), 0, 0, &win(2, u32::MAX, 1, r))
            .unwrap()
            .z_m,
        2.0
    );
    let d = [0.1f32; 4];
    assert_eq!(
        window_mean(&img(&d, 2, 2), 0, 0, &win(2, u32::MAX, 1, r)),
        Err(DepthError::NoValidDepth)
    );
}

/// 20x20 scene: background at 5 m, a trunk (columns 8..=11) at 2 m, its mask on the trunk.
fn trunk_scene() -> ([f32; 400], [u8; 400]) {
    let mut d = [5.0f32; 400];
    let mut m = [0u8; 400];
    for y in 0..20 {
        for x in 8..=11 {
            d[y * 20 + x] = 2.0;
            m[y * 20 + x] = 1;
        }
    }
    (d, m)
}

#[test]
fn mean_at_a_trunk_edge_is_a_phantom_depth_the_median_is_not() {
    let (d, m) = trunk_scene();
    let image = img(&d, 20, 20);
    // At the left edge (8, 10) the 5x5 window holds 2 background and 3 trunk columns:
    // mean = (2*5 + 3*2) / 5 = 3.2 m, where nothing is.
    let paper = window_mean(&image, 8, 10, &win(2, u32::MAX, 1, ANY)).unwrap();
    assert!((paper.z_m - 3.2).abs() < 1e-6, "{}", paper.z_m);
    let med = window_median(&image, 8, 10, &win(2, 40, 1, ANY)).unwrap();
    assert_eq!(med.z_m, 2.0);
    let mask = Mask::new(&m, 20, 20).unwrap();
    let roi = PixelRect {
        x0: 8,
        y0: 0,
        x1: 11,
        y1: 19,
    };
    let mm = mask_median(&image, &mask, roi, &win(2, u32::MAX, 4, ANY)).unwrap();
    assert_eq!(
        mm,
        DepthSample {
            z_m: 2.0,
            support_px: 80,
            half_window_px: 0
        }
    );
}

#[test]
fn robust_falls_back_to_the_window_when_the_mask_has_no_depth() {
    let (mut d, m) = trunk_scene();
    for y in 0..20 {
        for x in 8..=11 {
            d[y * 20 + x] = f32::NAN;
        }
    }
    let image = img(&d, 20, 20);
    let mask = Mask::new(&m, 20, 20).unwrap();
    let roi = PixelRect {
        x0: 8,
        y0: 0,
        x1: 11,
        y1: 19,
    };
    let cfg = Config::robust().depth;
    let s = reliable_depth(&image, 9, 10, Some((&mask, roi)), &cfg).unwrap();
    assert_eq!(s.z_m, 5.0);
    assert!(s.half_window_px > 0);
    let p = reliable_depth(&image, 9, 10, None, &Config::paper().depth).unwrap();
    assert_eq!(p.z_m, 5.0);
}

#[test]
fn capped_window_gives_up_instead_of_borrowing_far_depth() {
    // 101x101 NaN with valid depth only in the corner: the robust cap (40 px) gives up.
    let mut d = [f32::NAN; 101 * 101];
    d[0] = 3.0;
    let image = img(&d, 101, 101);
    assert_eq!(
        window_median(&image, 50, 50, &win(2, 40, 1, ANY)),
        Err(DepthError::NoValidDepth)
    );
    assert_eq!(
        window_mean(&image, 50, 50, &win(2, u32::MAX, 1, ANY))
            .unwrap()
            .z_m,
        3.0
    );
}

#[test]
fn large_masks_are_subsampled_deterministically() {
    // 64x64 = 4096 valid pixels on a ramp 1 + 1e-4·i m: the true median is 1.20475 m. With a
    // stride of 4096 / 256 = 16 the samples are i = 0, 16, .., 4080 and their median is
    // (1.2032 + 1.2048) / 2 = 1.2040 m.
    let d: [f32; 4096] = core::array::from_fn(|i| 1.0 + i as f32 * 1e-4);
    let m = [1u8; 4096];
    let image = img(&d, 64, 64);
    let mask = Mask::new(&m, 64, 64).unwrap();
    let roi = PixelRect {
        x0: 0,
        y0: 0,
        x1: 63,
        y1: 63,
    };
    let a = mask_median(&image, &mask, roi, &win(2, u32::MAX, 1, ANY)).unwrap();
    let b = mask_median(&image, &mask, roi, &win(2, u32::MAX, 1, ANY)).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.support_px, 4096);
    assert!((a.z_m - 1.2040).abs() < 1e-5, "{}", a.z_m);
}

#[test]
fn bad_inputs_are_error_values() {
    assert_eq!(
        DepthImage::metres(&[], 0, 0).unwrap_err(),
        DepthError::ZeroSize
    );
    assert_eq!(
        DepthImage::metres(&[1.0; 5], 2, 2).unwrap_err(),
        DepthError::LengthMismatch {
            expected: 4,
            actual: 5
        }
    );
    assert_eq!(
        DepthImage::raw(&[1; 4], 2, 2, 0.0).unwrap_err(),
        DepthError::BadScale
    );
    assert_eq!(
        DepthImage::raw(&[1; 4], 2, 2, f32::NAN).unwrap_err(),
        DepthError::BadScale
    );
    let d = [1.0f32; 4];
    let image = img(&d, 2, 2);
    assert_eq!(
        window_mean(&image, 2, 0, &win(2, u32::MAX, 1, ANY)),
        Err(DepthError::PixelOutside)
    );
    assert_eq!(
        window_median(&image, 0, u32::MAX, &win(2, 4, 1, ANY)),
        Err(DepthError::PixelOutside)
    );
    let m = [1u8; 9];
    let mask = Mask::new(&m, 3, 3).unwrap();
    let roi = PixelRect {
        x0: 0,
        y0: 0,
        x1: 1,
        y1: 1,
    };
    assert_eq!(
        mask_median(&image, &mask, roi, &win(2, u32::MAX, 1, ANY)),
        Err(DepthError::MaskSizeMismatch)
    );
    let m4 = [1u8; 4];
    let mask4 = Mask::new(&m4, 2, 2).unwrap();
    let bad = PixelRect {
        x0: 1,
        y0: 0,
        x1: 0,
        y1: 1,
    };
    assert_eq!(
        mask_median(&image, &mask4, bad, &win(2, u32::MAX, 1, ANY)),
        Err(DepthError::PixelOutside)
    );
    let off = PixelRect {
        x0: 5,
        y0: 5,
        x1: 9,
        y1: 9,
    };
    assert_eq!(
        mask_median(&image, &mask4, off, &win(2, u32::MAX, 1, ANY)),
        Err(DepthError::PixelOutside)
    );
    // A huge ROI is clipped, not an error.
    let big = PixelRect {
        x0: 0,
        y0: 0,
        x1: u32::MAX,
        y1: u32::MAX,
    };
    assert_eq!(
        mask_median(&image, &mask4, big, &win(2, u32::MAX, 1, ANY))
            .unwrap()
            .support_px,
        4
    );
    // A zero step is treated as 1, never a hang.
    assert_eq!(
        window_mean(&image, 0, 0, &win(0, u32::MAX, 1, ANY))
            .unwrap()
            .z_m,
        1.0
    );
}
