//! The renderer's geometry and sensor model on scenes with known answers.
use super::*;
use crate::scenario::ObjectKind;
use crate::world::Thing;

fn one_trunk(x: f64) -> Vec<Thing> {
    vec![Thing {
        x,
        y: 0.0,
        kind: ObjectKind::Vine,
        row: None,
        tangent: 0.0,
    }]
}

/// A level camera 0.5 m up at the origin looking along +x, 64×48, f = 40 px.
fn camera() -> (Intrinsics, Transform) {
    (
        Intrinsics::new(40.0, 40.0, 32.0, 24.0, 64, 48).unwrap(),
        Transform::camera_mount([0.0, 0.0, 0.5], 0.0).unwrap(),
    )
}

const CLEAN: DepthModel = DepthModel {
    range_m: 10.0,
    noise_m: 0.0,
    hole_fraction: 0.0,
};

/// `r` seen from the camera at the origin looking along +x, in the default light, with the
/// clean sensor.
fn ahead(r: &Renderer, cam: &Intrinsics, mount: &Transform) -> Image {
    r.render(
        cam,
        mount,
        crate::pose::SimPose::new(0.0, 0.0, 0.0),
        &Look::default(),
        &CLEAN,
        &mut Rng::new(1),
    )
}

#[test]
fn a_trunk_ahead_is_where_the_pinhole_model_puts_it() {
    let (cam, mount) = camera();
    let r = Renderer::new(&one_trunk(3.0), 1);
    let img = ahead(&r, &cam, &mount);
    let at = |u: usize, v: usize| v * 64 + u;
    // The centre column at the camera's height hits the trunk's front face: z = 3 − r, with
    // r in 0.035–0.06 m and the trunk's lean moving it by at most ±0.05 m at 0.5 m height.
    let z = img.depth[at(32, 24)] as f64;
    assert!((2.89..=3.02).contains(&z), "depth {z}");
    assert_eq!(img.mask[at(32, 24)], 255);
    // The trunk is 2r ≈ 0.07–0.12 m wide: 1–2 px at 3 m with f = 40; well off to the side is ground.
    assert_eq!(img.mask[at(5, 40)], 0);
    // A ground pixel below the horizon: z = h·f / (v − cy) for a level camera.
    let zg = img.depth[at(5, 44)] as f64;
    assert!((zg - 0.5 * 40.0 / 20.0).abs() < 0.05, "ground depth {zg}");
    // The sky has no return.
    assert_eq!(img.depth[at(5, 2)], 0.0);
}

#[test]
fn the_sensor_model_drops_returns_beyond_range_and_at_the_hole_rate() {
    let (cam, mount) = camera();
    let r = Renderer::new(&one_trunk(3.0), 1);
    let short = DepthModel {
        range_m: 2.0,
        ..CLEAN
    };
    let img = r.render(
        &cam,
        &mount,
        crate::pose::SimPose::new(0.0, 0.0, 0.0),
        &Look::default(),
        &short,
        &mut Rng::new(1),
    );
    assert!(img.depth.iter().all(|&z| z <= 2.0));
    assert_eq!(
        img.depth[24 * 64 + 32],
        0.0,
        "the trunk at 3 m is beyond range"
    );
    let holes = DepthModel {
        hole_fraction: 0.5,
        ..CLEAN
    };
    let img = r.render(
        &cam,
        &mount,
        crate::pose::SimPose::new(0.0, 0.0, 0.0),
        &Look::default(),
        &holes,
        &mut Rng::new(1),
    );
    let ground: Vec<f32> = img.depth[(30 * 64)..].to_vec();
    let missing = ground.iter().filter(|&&z| z == 0.0).count() as f64 / ground.len() as f64;
    assert!((0.4..0.6).contains(&missing), "hole share {missing}");
}

#[test]
fn fog_washes_out_distant_contrast_and_depth() {
    let (cam, mount) = camera();
    let r = Renderer::new(&one_trunk(6.0), 1);
    let clear = ahead(&r, &cam, &mount);
    let foggy_look = Look {
        fog_visibility_m: 2.0,
        ..Look::default()
    };
    let fog = r.render(
        &cam,
        &mount,
        crate::pose::SimPose::new(0.0, 0.0, 0.0),
        &foggy_look,
        &CLEAN,
        &mut Rng::new(1),
    );
    let i = 3 * (24 * 64 + 32);
    let luma = |img: &Image| img.rgb[i..i + 3].iter().map(|&c| c as u32).sum::<u32>();
    // The dark trunk at 6 m turns toward the light fog colour.
    assert!(
        luma(&fog) > luma(&clear) + 200,
        "{} vs {}",
        luma(&fog),
        luma(&clear)
    );
    let valid = |img: &Image| img.depth.iter().filter(|&&z| z > 0.0).count();
    assert!(valid(&fog) < valid(&clear));
}

#[test]
fn posts_have_their_own_mask_and_a_summer_canopy_has_gaps() {
    let (cam, mount) = camera();
    let post = vec![Thing {
        x: 3.0,
        y: 0.0,
        kind: ObjectKind::Post,
        row: None,
        tangent: 0.0,
    }];
    let pose = crate::pose::SimPose::new(0.0, 0.0, 0.0);
    for varied_posts in [false, true] {
        let style = Style {
            varied_posts,
            ..Style::default()
        };
        let img = Renderer::styled(&post, 1, &style).render(
            &cam,
            &mount,
            pose,
            &Look::default(),
            &CLEAN,
            &mut Rng::new(1),
        );
        assert_eq!(img.post_mask[24 * 64 + 32], 255, "varied {varied_posts}");
        assert!(img.mask.iter().all(|&m| m == 0), "a post is not a trunk");
    }
    // A dense summer canopy around a trunk: leaves hide part of it, and the gaps let some of
    // what is behind show (more of the trunk than with solid leaves).
    let trunk = vec![Thing {
        x: 2.0,
        y: 0.0,
        kind: ObjectKind::Vine,
        row: None,
        tangent: 0.0,
    }];
    let trunk_px = |style: Style| {
        let img = Renderer::styled(&trunk, 3, &style).render(
            &cam,
            &mount,
            pose,
            &Look::default(),
            &CLEAN,
            &mut Rng::new(1),
        );
        img.mask.iter().filter(|&&m| m == 255).count()
    };
    let bare = trunk_px(Style::default());
    let solid = trunk_px(Style {
        canopy: 1.0,
        ..Style::default()
    });
    let gapped = trunk_px(Style {
        canopy: 1.0,
        leaf_gaps: 0.6,
        ..Style::default()
    });
    assert!(
        solid < bare,
        "leaves in front of the trunk: {solid} of {bare}"
    );
    assert!(gapped > solid, "gaps show more of it: {gapped} vs {solid}");
}

/// The trunk mask's (row, left edge, width) in px on each image row it covers, from the
/// bottom up.
fn trunk_rows(img: &Image) -> Vec<(usize, usize, usize)> {
    let w = img.width as usize;
    img.mask
        .chunks(w)
        .enumerate()
        .rev()
        .filter_map(|(v, row)| {
            let left = row.iter().position(|&m| m == 255)?;
            let right = row.iter().rposition(|&m| m == 255)?;
            Some((v, left, right + 1 - left))
        })
        .collect()
}

/// Root-mean-square distance (px) of the trunk's centre line from its straight-line fit.
fn bend_px(rows: &[(usize, usize, usize)]) -> f64 {
    let n = rows.len() as f64;
    let c: Vec<f64> = rows
        .iter()
        .map(|&(_, l, w)| l as f64 + w as f64 / 2.0)
        .collect();
    let (mx, my) = ((n - 1.0) / 2.0, c.iter().sum::<f64>() / n);
    let sxy: f64 = c
        .iter()
        .enumerate()
        .map(|(i, y)| (i as f64 - mx) * (y - my))
        .sum();
    let sxx: f64 = (0..rows.len()).map(|i| (i as f64 - mx).powi(2)).sum();
    let slope = sxy / sxx;
    let ss: f64 = c
        .iter()
        .enumerate()
        .map(|(i, y)| (y - my - slope * (i as f64 - mx)).powi(2))
        .sum();
    (ss / n).sqrt()
}

#[test]
fn gnarled_trunks_bend_and_swell_without_gaps() {
    // 128×192, f = 160 px, 0.5 m up, looking at a trunk 1.5 m ahead: it spans rows ~32–149.
    let cam = Intrinsics::new(160.0, 160.0, 64.0, 96.0, 128, 192).unwrap();
    let mount = Transform::camera_mount([0.0, 0.0, 0.5], 0.0).unwrap();
    let draw = |seed: u64, gnarl: f64| {
        let style = Style {
            gnarl,
            ..Style::default()
        };
        ahead(
            &Renderer::styled(&one_trunk(1.5), seed, &style),
            &cam,
            &mount,
        )
    };
    let (mut straight_bend, mut gnarled_bend) = (0.0, 0.0);
    let (mut straight_swell, mut gnarled_swell) = (0, 0);
    for seed in 1..=8 {
        let plain = draw(seed, 0.0);
        let gnarled = draw(seed, 1.0);
        let (a, b) = (trunk_rows(&plain), trunk_rows(&gnarled));
        // The same foot and height: the pieces stack to the straight trunk's rows.
        assert!(
            (a.len() as i64 - b.len() as i64).abs() <= 3,
            "seed {seed}: {} rows straight, {} gnarled",
            a.len(),
            b.len()
        );
        // Every row from the foot to the top holds trunk, and each row's run touches the next
        // one's: no piece is cut off from the one below it.
        for pair in b.windows(2) {
            let ((v0, l0, w0), (v1, l1, w1)) = (pair[0], pair[1]);
            assert_eq!(v0, v1 + 1, "seed {seed}: no trunk on row {}", v1 + 1);
            assert!(
                l1 <= l0 + w0 && l0 <= l1 + w1,
                "seed {seed}: rows {v0} and {v1} do not touch"
            );
        }
        straight_bend += bend_px(&a);
        gnarled_bend += bend_px(&b);
        let swell = |rows: &[(usize, usize, usize)]| {
            rows.iter().map(|r| r.2).max().unwrap() - rows.iter().map(|r| r.2).min().unwrap()
        };
        straight_swell += swell(&a);
        gnarled_swell += swell(&b);
    }
    assert!(
        gnarled_bend > 2.0 * straight_bend + 8.0,
        "bend (px, 8 seeds): gnarled {gnarled_bend:.1}, straight {straight_bend:.1}"
    );
    assert!(
        gnarled_swell > straight_swell + 16,
        "width range (px, 8 seeds): gnarled {gnarled_swell}, straight {straight_swell}"
    );
}
