//! Connected components on hand-drawn masks.
use super::*;

/// A 12x8 mask with two trunks (columns 2..=3 rows 1..=7; columns 8..=10 rows 3..=7) and a
/// one-pixel speck at (6, 0).
fn two_trunks() -> [u8; 96] {
    let mut m = [0u8; 96];
    for y in 1..8 {
        for x in 2..=3 {
            m[y * 12 + x] = 255;
        }
    }
    for y in 3..8 {
        for x in 8..=10 {
            m[y * 12 + x] = 200;
        }
    }
    m[6] = 255;
    m
}

#[test]
fn two_trunks_and_a_speck() {
    let m = two_trunks();
    let (mut s, mut l) = ([0u16; 96], [0u8; 96]);
    let inst = extract(&m, 12, 8, 128, 2, &mut s, &mut l).unwrap();
    assert_eq!(inst.items.len(), 2, "the speck is below min_area_px");
    let (a, b) = (inst.items[0], inst.items[1]);
    assert_eq!(
        (a.label, a.area_px, a.bbox),
        (
            1,
            14,
            PixelRect {
                x0: 2,
                y0: 1,
                x1: 3,
                y1: 7
            }
        )
    );
    assert_eq!(
        (b.label, b.area_px, b.bbox),
        (
            2,
            15,
            PixelRect {
                x0: 8,
                y0: 3,
                x1: 10,
                y1: 7
            }
        )
    );
    // Height 7: lowest fifth is rows 6..=7, reference row 7 - 0 = 7; mean column 2.5 -> 2.
    assert_eq!(a.reference, (2, 7));
    assert_eq!(b.reference, (9, 7));
    assert_eq!(l[7 * 12 + 9], 2);
    assert_eq!(l[6], 0, "the speck has no label");
    // A higher threshold drops the second (value 200) trunk.
    let inst = extract(&m, 12, 8, 201, 2, &mut s, &mut l).unwrap();
    assert_eq!(inst.items.len(), 1);
}

#[test]
fn a_u_shape_is_one_instance() {
    // Two arms joined at the bottom: the first pass sees two labels, the union makes one.
    let mut m = [0u8; 25];
    for y in 0..5 {
        m[y * 5] = 1;
        m[y * 5 + 4] = 1;
    }
    for x in 0..5 {
        m[20 + x] = 1;
    }
    let (mut s, mut l) = ([0u16; 25], [0u8; 25]);
    let inst = extract(&m, 5, 5, 1, 1, &mut s, &mut l).unwrap();
    assert_eq!(inst.items.len(), 1);
    assert_eq!(inst.items[0].area_px, 13);
}

#[test]
fn more_than_max_instances_keeps_the_largest() {
    // 20 separate vertical bars of growing height in a 40x20 mask.
    let (w, h) = (40usize, 20usize);
    let mut m = [0u8; 800];
    for k in 0..20 {
        for y in 0..=k {
            m[y * w + 2 * k] = 255;
        }
    }
    let (mut s, mut l) = ([0u16; 800], [0u8; 800]);
    let inst = extract(&m, w as u32, h as u32, 1, 1, &mut s, &mut l).unwrap();
    assert_eq!(inst.items.len(), MAX_INSTANCES);
    assert_eq!(inst.dropped, 4);
    assert!(
        inst.items.iter().all(|i| i.area_px >= 5),
        "the four smallest were dropped"
    );
}

#[test]
fn bad_buffers_are_errors() {
    let (mut s, mut l) = ([0u16; 4], [0u8; 4]);
    assert_eq!(
        extract(&[0; 4], 0, 4, 1, 1, &mut s, &mut l),
        Err(InstanceError::ZeroSize)
    );
    assert_eq!(
        extract(&[0; 3], 2, 2, 1, 1, &mut s, &mut l),
        Err(InstanceError::LengthMismatch)
    );
    // A checkerboard has one fragment per pixel: 2048 fragments > MAX_PROVISIONAL.
    let m: [u8; 4096] = core::array::from_fn(|i| ((i % 64 + i / 64) % 2) as u8);
    let (mut s, mut l) = ([0u16; 4096], [0u8; 4096]);
    assert_eq!(
        extract(&m, 64, 64, 1, 1, &mut s, &mut l),
        Err(InstanceError::TooFragmented)
    );
}
