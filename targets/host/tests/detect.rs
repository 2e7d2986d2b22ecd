//! `vinepilot detect` on a synthetic RGB-D frame with two red balls, and its bad-input errors.
use std::path::{Path, PathBuf};
use std::process::Command;

fn vinepilot(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_vinepilot"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vinepilot-detect-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// 64x48: grey background at 3 m; a red ball in columns 10..=17, rows 20..=35 at 1.5 m; another
/// in columns 40..=47, rows 15..=40 at 2 m. Camera fx = fy = 50 px, principal point (32, 24).
fn scene(d: &Path) -> (PathBuf, PathBuf, PathBuf) {
    let mut rgb = image::RgbImage::from_pixel(64, 48, image::Rgb([120, 120, 120]));
    let mut depth =
        image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_pixel(64, 48, image::Luma([3000]));
    for (x0, x1, y0, y1, mm) in [(10, 17, 20, 35, 1500u16), (40, 47, 15, 40, 2000)] {
        for y in y0..=y1 {
            for x in x0..=x1 {
                rgb.put_pixel(x, y, image::Rgb([220, 30, 25]));
                depth.put_pixel(x, y, image::Luma([mm]));
            }
        }
    }
    let (r, dp, c) = (
        d.join("rgb.png"),
        d.join("depth.png"),
        d.join("camera.json"),
    );
    rgb.save(&r).unwrap();
    depth.save(&dp).unwrap();
    std::fs::write(
        &c,
        r#"{"width": 64, "height": 48, "K": [50, 0, 32, 0, 50, 24, 0, 0, 1]}"#,
    )
    .unwrap();
    (r, dp, c)
}

#[test]
fn finds_both_balls_with_their_depth_and_position() {
    let d = scratch("ok");
    let (r, dp, c) = scene(&d);
    let out = d.join("out");
    let o = vinepilot(&[
        "detect",
        "--rgb",
        r.to_str().unwrap(),
        "--depth",
        dp.to_str().unwrap(),
        "--camera",
        c.to_str().unwrap(),
        "--colour",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("trunks.json")).unwrap()).unwrap();
    let mut t = doc["trunks"].as_array().unwrap().clone();
    assert_eq!(t.len(), 2, "{doc}");
    // Instances come in raster order of their first pixel (ball 2 starts higher); sort by column.
    t.sort_by_key(|v| v["u"].as_u64());
    // Ball 1: 16 rows high, its lowest fifth (rows 32..=35) has mean column 13.5 -> 13; the
    // reference row is 35 - 16/10 = 34. At 1.5 m: x = (13 - 32)·1.5/50 = -0.57, y = (34 - 24)·1.5/50 = 0.3.
    assert_eq!(
        (t[0]["u"].as_u64(), t[0]["v"].as_u64()),
        (Some(13), Some(34))
    );
    let xyz: Vec<f64> = t[0]["xyz_m"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert!(
        (xyz[0] + 0.57).abs() < 1e-4 && (xyz[1] - 0.3).abs() < 1e-4 && (xyz[2] - 1.5).abs() < 1e-4,
        "{xyz:?}"
    );
    assert!((t[1]["depth_m"].as_f64().unwrap() - 2.0).abs() < 1e-4);
    // Ball 2: 26 rows; lowest fifth rows 35..=40, mean column 43.5 -> 43; row 40 - 2 = 38.
    assert_eq!(
        (t[1]["u"].as_u64(), t[1]["v"].as_u64()),
        (Some(43), Some(38))
    );
    assert!(t[0]["quality"].as_f64().unwrap() > 0.9);
    assert!(out.join("overlay.png").exists());
    // The YAML form of the same camera (ROS camera_info).
    let yaml = d.join("camera.yaml");
    std::fs::write(&yaml, "image_width: 64\nimage_height: 48\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [50, 0, 32, 0, 50, 24, 0, 0, 1]\n").unwrap();
    let o = vinepilot(&[
        "detect",
        "--rgb",
        r.to_str().unwrap(),
        "--depth",
        dp.to_str().unwrap(),
        "--camera",
        yaml.to_str().unwrap(),
        "--colour",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn bad_inputs_are_clear_errors_with_exit_code_2() {
    let d = scratch("bad");
    let (r, dp, c) = scene(&d);
    let (r, dp, c) = (
        r.to_str().unwrap().to_string(),
        dp.to_str().unwrap().to_string(),
        c.to_str().unwrap().to_string(),
    );
    let nok = d.join("nok.json");
    std::fs::write(&nok, r#"{"width": 64, "height": 48}"#).unwrap();
    let small = d.join("small.png");
    image::RgbImage::from_pixel(32, 24, image::Rgb([0, 0, 0]))
        .save(&small)
        .unwrap();
    let corrupt = d.join("corrupt.png");
    std::fs::write(&corrupt, b"\x89PNG\r\n\x1a\nnot really").unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec![
                "--rgb",
                &r,
                "--depth",
                &dp,
                "--camera",
                nok.to_str().unwrap(),
                "--colour",
            ],
            "no camera matrix; expected `K:",
        ),
        (
            vec![
                "--rgb",
                small.to_str().unwrap(),
                "--depth",
                &dp,
                "--camera",
                &c,
                "--colour",
            ],
            "sizes differ: RGB is 32x24, depth is 64x48",
        ),
        (
            vec![
                "--rgb",
                corrupt.to_str().unwrap(),
                "--depth",
                &dp,
                "--camera",
                &c,
                "--colour",
            ],
            "cannot read the RGB image",
        ),
        (
            vec!["--rgb", &r, "--depth", &r, "--camera", &c, "--colour"],
            "depth must be a single-channel 16-bit PNG",
        ),
        (
            vec![
                "--rgb",
                &r,
                "--depth",
                &dp,
                "--camera",
                "/nope.yaml",
                "--colour",
            ],
            "cannot read the camera file",
        ),
        (
            vec!["--rgb", &r, "--depth", &dp, "--camera", "d435", "--colour"],
            "camera is 640x480",
        ),
    ];
    for (args, want) in cases {
        let mut all = vec!["detect"];
        all.extend(args.iter().copied());
        let o = vinepilot(&all);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: expected `{want}` in: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}
