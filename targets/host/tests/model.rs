//! Bad models, images and masks given to the command line are clear errors with exit code 2
//! (the shipped model against the training framework: `targets/perception/tests/model.rs`).
use std::process::Command;
use vinepilot::perception::onnx::OnnxSegmenter;

#[test]
fn bad_models_are_clear_errors() {
    let tmp = tempfile::Builder::new()
        .prefix("vinepilot-model-")
        .tempdir()
        .expect("a scratch folder");
    let d = tmp.path();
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
    // At another working resolution, the same: the mask is at the image's size.
    let big = d.join("b.jpg");
    image::RgbImage::from_fn(320, 240, |x, _| image::Rgb([(x % 200) as u8, 60, 40]))
        .save(&big)
        .unwrap();
    for px in ["64", "256"] {
        let o = Command::new(env!("CARGO_BIN_EXE_vinepilot"))
            .args([
                "segment",
                big.to_str().unwrap(),
                "--working-px",
                px,
                "--force",
                "--out",
                d.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{px}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let m = image::open(d.join("b_mask.png")).unwrap().to_luma8();
        assert_eq!((m.width(), m.height()), (320, 240), "{px}");
    }
}
