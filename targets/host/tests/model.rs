//! The shipped trunk model under tract: its output equals the training framework's on the saved
//! input within 1e-4; bad models, images and masks are clear errors with exit code 2.
use std::process::Command;
use vinepilot::perception::onnx::OnnxSegmenter;

#[test]
fn tract_matches_the_training_framework_on_the_saved_input() {
    let bytes = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/models/trunk-seg.reference.bin"
    ))
    .unwrap();
    let (h, w) = (
        u32::from_le_bytes(bytes[0..4].try_into().unwrap()),
        u32::from_le_bytes(bytes[4..8].try_into().unwrap()),
    );
    let floats: Vec<f32> = bytes[8..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
        .collect();
    let n_in = (3 * w * h) as usize;
    let (input, want) = floats.split_at(n_in);
    let mut m = OnnxSegmenter::shipped().unwrap();
    let (got, oh, ow) = m.infer(input, w, h).unwrap();
    assert_eq!(
        oh * ow,
        want.len(),
        "the saved output is {} floats",
        want.len()
    );
    let worst = got
        .iter()
        .zip(want)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(worst <= 1e-4, "largest difference {worst}");
    // A second run at another size builds a second plan, and the first is reused.
    assert!(m.infer(&vec![0.5; 3 * 64 * 48], 64, 48).is_ok());
    assert!(m.infer(&[0.5; 3 * 10], 64, 48).is_err());
}

#[test]
fn bad_models_are_clear_errors() {
    let d = std::env::temp_dir().join(format!("vinepilot-model-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let corrupt = d.join("corrupt.onnx");
    std::fs::write(&corrupt, b"this is not a protobuf").unwrap();
    let e = OnnxSegmenter::from_path(&corrupt).err().unwrap();
    assert!(e.contains("not a loadable ONNX model"), "{e}");
    let e = OnnxSegmenter::from_path(&d.join("missing.onnx"))
        .err()
        .unwrap();
    assert!(e.contains("cannot read the model"), "{e}");
    let img = d.join("a.jpg");
    image::RgbImage::from_pixel(40, 30, image::Rgb([90, 60, 40]))
        .save(&img)
        .unwrap();
    for args in [
        vec![
            "segment",
            img.to_str().unwrap(),
            "--model",
            corrupt.to_str().unwrap(),
            "--out",
            d.to_str().unwrap(),
        ],
        vec!["seg-eval", "--dataset", "/nonexistent"],
        vec!["segment", "/nonexistent.jpg", "--out", d.to_str().unwrap()],
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_vinepilot"))
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.starts_with("error: ") && !err.contains("panicked"),
            "{err}"
        );
    }
    // A good run writes a mask of the image's size.
    let o = Command::new(env!("CARGO_BIN_EXE_vinepilot"))
        .args([
            "segment",
            img.to_str().unwrap(),
            "--out",
            d.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let m = image::open(d.join("a_mask.png")).unwrap().to_luma8();
    assert_eq!((m.width(), m.height()), (40, 30));
    assert!(m.pixels().all(|p| p.0[0] == 0 || p.0[0] == 255));
}
