//! The scene sets' tests: reproducible, labelled, and the sets of earlier versions pinned.

use super::*;

#[test]
fn scenes_are_reproducible_and_show_trunks() {
    let opt = SceneOptions::default();
    let (a, b) = (scene(3, 5, &opt), scene(3, 5, &opt));
    assert_eq!(a.rgb, b.rgb);
    assert_eq!(a.mask, b.mask);
    assert_ne!(scene(3, 6, &opt).rgb, a.rgb);
    // Over a few scenes, trunks are in view and the mask marks them.
    let trunk_px: usize = (0..8)
        .map(|i| scene(1, i, &opt).mask.iter().filter(|&&m| m == 255).count())
        .sum();
    assert!(trunk_px > 500, "{trunk_px} trunk pixels in 8 scenes");
}

#[test]
fn field_scenes_label_posts_and_lab_scenes_are_the_earlier_ones() {
    let field = SceneOptions::default();
    let lab = SceneOptions {
        kind: SceneKind::Lab,
        ..field
    };
    let post_px: usize = (0..16)
        .map(|i| {
            scene(2, i, &field)
                .post_mask
                .iter()
                .filter(|&&m| m == 255)
                .count()
        })
        .sum();
    assert!(post_px > 200, "{post_px} post pixels in 16 field scenes");
    // Field scenes add their draws after the lab scene's, so the two differ.
    assert_ne!(scene(2, 0, &field).rgb, scene(2, 0, &lab).rgb);
}

#[test]
fn sparse_rows_keep_their_posts_and_lose_most_trunks() {
    let field = SceneOptions::default();
    let sparse = SceneOptions {
        sparse_share: 1.0,
        ..field
    };
    // Trunk and post pixels of scenes 0–15 drawn with `opt`, each scene drawn once.
    let count = |opt: &SceneOptions| -> (usize, usize) {
        let on = |m: &[u8]| m.iter().filter(|&&m| m == 255).count();
        (0..16)
            .map(|i| scene(2, i, opt))
            .fold((0, 0), |(t, p), s| (t + on(&s.mask), p + on(&s.post_mask)))
    };
    let ((trunks, _), (sparse_trunks, sparse_posts)) = (count(&field), count(&sparse));
    assert!(
        sparse_trunks * 2 < trunks,
        "trunk pixels: {sparse_trunks} sparse, {trunks} full"
    );
    assert!(sparse_posts > 200, "sparse rows keep their posts");
}

/// The checksums of scenes 0–2 of seed 11 (the first of a training set) drawn with `opt`.
fn first_of_seed_11(opt: &SceneOptions) -> Vec<u64> {
    (0..3).map(|i| fnv(&scene(11, i, opt))).collect()
}

/// FNV-1a over a scene's RGB and trunk mask (a checksum stable across Rust versions).
fn fnv(img: &Image) -> u64 {
    img.rgb
        .iter()
        .chain(&img.mask)
        .fold(0xcbf2_9ce4_8422_2325, |h, &b| {
            (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
        })
}

#[test]
fn lab_scenes_are_the_one_class_models_training_scenes_bit_for_bit() {
    // Scenes 0–2 of seed 11, the set of the one-class model shipped before issue 15. The
    // checksums were taken after issue 15's renderer changes, whose lab scenes were checked
    // equal to d19de03's (30 scenes, RGB, mask and depth).
    let got = first_of_seed_11(&SceneOptions {
        kind: SceneKind::Lab,
        ..SceneOptions::default()
    });
    assert_eq!(got, GOLDEN, "{got:x?}");
}
const GOLDEN: [u64; 3] = [
    0x9aa7_e8db_e7bb_f4f0,
    0xda95_04b4_b624_539a,
    0x88d7_4191_babf_3c3c,
];

#[test]
fn field_scenes_are_pinned_and_a_zero_sparse_share_draws_nothing() {
    // Scenes 0–2 of seed 11 at 192 px, the first of the shipped model's training set as
    // the current renderer draws it (with gnarled trunks). With the gnarl draw left out,
    // the renderer of this change gave the checksums of the one before it, which came from
    // the renderer before `sparse_share` existed (4874159): at 0 that option makes no draw.
    // Nor does `lookalike_share` at 0: these checksums held when it was added.
    let got = first_of_seed_11(&SceneOptions {
        width_px: 192,
        ..SceneOptions::default()
    });
    assert_eq!(got, FIELD_GOLDEN, "{got:x?}");
}
const FIELD_GOLDEN: [u64; 3] = [
    0xb257_86b9_44a8_a049,
    0x57f8_e6cb_b7a7_a5f8,
    0x2fef_53ab_e6b5_e671,
];

#[test]
fn lookalike_posts_wear_the_trunks_colours_and_stay_posts() {
    // The mean colour of the post pixels and of the trunk pixels over scenes 0–15 drawn with
    // `opt`, and the number of post pixels.
    let colours = |opt: &SceneOptions| -> ([f64; 3], [f64; 3], usize) {
        let (mut post, mut trunk, mut n) = ([0.0; 3], [0.0; 3], [0usize; 2]);
        for i in 0..16 {
            let s = scene(4, i, opt);
            for (px, (&m, &p)) in s.rgb.chunks(3).zip(s.mask.iter().zip(&s.post_mask)) {
                let (sum, k) = match (m, p) {
                    (255, _) => (&mut trunk, 0),
                    (_, 255) => (&mut post, 1),
                    _ => continue,
                };
                n[k] += 1;
                for (c, &v) in sum.iter_mut().zip(px) {
                    *c += f64::from(v);
                }
            }
        }
        let mean = |s: [f64; 3], n: usize| s.map(|c| c / n.max(1) as f64);
        (mean(post, n[1]), mean(trunk, n[0]), n[1])
    };
    // Distance between the posts' and the trunks' mean colours, 0–255 a channel.
    let gap = |(p, t, _): ([f64; 3], [f64; 3], usize)| -> f64 {
        p.iter()
            .zip(&t)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt()
    };
    let field = SceneOptions {
        width_px: 128,
        ..SceneOptions::default()
    };
    let lookalike = SceneOptions {
        lookalike_share: 1.0,
        ..field
    };
    let (usual, alike) = (colours(&field), colours(&lookalike));
    // A post every second or third vine: more post pixels than the usual rows' (posts after
    // every 2–6 vines or none).
    assert!(
        alike.2 > usual.2 && alike.2 > 500,
        "post pixels in 16 scenes: {} lookalike, {} usual",
        alike.2,
        usual.2
    );
    assert!(
        gap(alike) * 2.0 < gap(usual),
        "posts to trunks, mean colour: {:.1} lookalike, {:.1} usual ({alike:?}, {usual:?})",
        gap(alike),
        gap(usual)
    );
}
