//! Trellis posts are not trunks (issue 15): a rendered frame of a row of posts of every kind
//! (wood, concrete, steel; the varied style), with no vine in it, seen from the aisle at the
//! distances the navigator works at, must give no trunk observation to the shipped model, and
//! its post class must find them. Ignored: the shipped three-class model still takes some wood
//! posts for trunks here (issue 15 is open; the model card gives the count). Run it with
//! `cargo test --release -p vinepilot --test posts -- --ignored`.
use vinepilot::perception::{self as perception, Rgb, onnx::OnnxSegmenter};
use vinepilot::sim::render::{DepthModel, Look, Renderer, Style, scaled};
use vinepilot::sim::robot::RobotModel;
use vinepilot::sim::scenario::{ObjectKind, RobotKind};
use vinepilot::sim::world::Thing;
use vinepilot::sim::{Rng, SimPose};
use vinepilot_core::Config;
use vinepilot_core::depth::DepthImage;

/// Posts 1.2 m apart along y = 0 (the row), x from 0 to 12 m.
fn posts() -> Vec<Thing> {
    (0..11)
        .map(|i| Thing {
            x: 1.2 * i as f64,
            y: 0.0,
            kind: ObjectKind::Post,
            row: Some(0),
            tangent: 0.0,
        })
        .collect()
}

#[test]
#[ignore = "issue 15: the shipped model still takes posts for trunks in this all-post row"]
fn a_post_in_a_rendered_frame_yields_no_trunk_observation() {
    let model = RobotModel::of(RobotKind::Aliengo);
    let cam = scaled(&model.camera, 256);
    let cfg = Config::robust().depth;
    let mut seg = OnnxSegmenter::shipped().unwrap();
    let sensor = DepthModel {
        range_m: 8.0,
        noise_m: 0.005,
        hole_fraction: 0.05,
    };
    let (mut frames, mut posts_seen, mut points) = (0, 0, 0);
    let mut bad = Vec::new();
    for seed in 1..=6u64 {
        let style = Style {
            varied_posts: true,
            ..Style::default()
        };
        let r = Renderer::styled(&posts(), seed, &style);
        // Walking the aisle 1.1 m beside the row, looking along it and turned toward it.
        for (x, yaw) in [(0.5, 0.0), (2.0, -0.5), (4.0, -1.0), (6.5, -0.3)] {
            let look = Look {
                texture_seed: seed,
                sun_azimuth: seed as f64,
                ..Look::default()
            };
            let img = r.render(
                &cam,
                &model.mount(),
                SimPose::new(x, 1.1, yaw),
                &look,
                &sensor,
                &mut Rng::new(seed),
            );
            let depth = DepthImage::metres(&img.depth, img.width, img.height).unwrap();
            let rgb = Rgb {
                width: img.width,
                height: img.height,
                data: &img.rgb,
            };
            let found = perception::find_objects(&mut seg, &rgb, &depth, &cam, &cfg).unwrap();
            frames += 1;
            let trunks = perception::find_trunks(&mut seg, &rgb, &depth, &cam, &cfg)
                .unwrap()
                .trunks;
            assert_eq!(
                trunks.len(),
                found.trunks.len(),
                "seed {seed}, pose ({x}, 1.1, {yaw}): find_trunks and find_objects disagree"
            );
            if !found.trunks.is_empty() {
                points += found.trunks.len();
                bad.push(format!(
                    "seed {seed}, pose ({x}, 1.1, {yaw}): {:?}",
                    found
                        .trunks
                        .iter()
                        .map(|t| (t.u, t.v, t.depth_m))
                        .collect::<Vec<_>>()
                ));
            }
            posts_seen += usize::from(!found.posts.is_empty());
        }
    }
    assert!(
        bad.is_empty(),
        "{} of {frames} frames give trunk points on posts ({points} points; (u, v, depth_m)):\n{}",
        bad.len(),
        bad.join("\n")
    );
    // The frames do show posts, and the post class sees them in most.
    assert!(
        posts_seen * 2 > frames,
        "posts found in {posts_seen} of {frames} frames"
    );
}
