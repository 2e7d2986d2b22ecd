//! The YOLOv8-seg loader and decoder against a real Ultralytics export
//! (`tests/fixtures/yolo`, made by `tools/yolo/make_tiny_yoloseg.py`): tract's raw outputs equal
//! onnxruntime's, and the decoded boxes, scores, classes and masks equal Ultralytics' own
//! `non_max_suppression` + `process_mask` on that output.
use serde_json::Value;
use vinepilot::perception::yolo::{Raw, YoloParams, YoloSeg, decode};

const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/yolo");

fn floats(name: &str) -> Vec<f32> {
    std::fs::read(format!("{DIR}/{name}"))
        .unwrap()
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

fn shape(v: &Value) -> Vec<usize> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap() as usize)
        .collect()
}

fn reference() -> Value {
    serde_json::from_str(&std::fs::read_to_string(format!("{DIR}/reference.json")).unwrap())
        .unwrap()
}

fn check_against_reference(o0: &[f32], o1: &[f32], r: &Value) {
    let (s0, s1, si) = (
        shape(&r["output0"]),
        shape(&r["output1"]),
        shape(&r["input"]),
    );
    let raw = Raw {
        preds: o0,
        rows: s0[1],
        n: s0[2],
        protos: o1,
        nm: s1[1],
        ph: s1[2],
        pw: s1[3],
        input: (si[2], si[3]),
    };
    let params = YoloParams {
        conf: r["conf"].as_f64().unwrap() as f32,
        iou: r["iou"].as_f64().unwrap() as f32,
        ..YoloParams::default()
    };
    let got = decode(&raw, &params).unwrap();
    let want = r["detections"].as_array().unwrap();
    // The fixture exercises the filter and the suppression: more anchors pass the score
    // threshold than survive NMS.
    let passing = (0..raw.n)
        .filter(|&i| o0[4 * raw.n + i] > params.conf)
        .count();
    assert!(
        want.len() >= 2 && passing > want.len(),
        "{passing} pass, {} kept",
        want.len()
    );
    assert_eq!(got.len(), want.len(), "detections after NMS");
    // Scores tie in this fixture, so match by box rather than by order.
    for w in want {
        let wb: Vec<f32> = w["box"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap() as f32)
            .collect();
        let g = got
            .iter()
            .find(|g| g.bbox.iter().zip(&wb).all(|(a, b)| (a - b).abs() < 1e-2))
            .unwrap_or_else(|| panic!("no decoded box matches {wb:?}"));
        assert!((g.score - w["score"].as_f64().unwrap() as f32).abs() < 1e-4);
        assert_eq!(g.class as u64, w["class"].as_u64().unwrap());
        let rows = w["mask"].as_array().unwrap();
        let want_mask: Vec<bool> = rows
            .iter()
            .flat_map(|row| row.as_str().unwrap().chars().map(|c| c == '1'))
            .collect();
        assert_eq!(want_mask.len(), g.mask.len());
        let differ = want_mask
            .iter()
            .zip(&g.mask)
            .filter(|(a, b)| a != b)
            .count();
        let on = want_mask.iter().filter(|&&m| m).count();
        assert!(on > 0, "reference masks are not empty");
        assert!(
            differ * 200 <= want_mask.len(),
            "{differ} of {} mask cells differ",
            want_mask.len()
        );
    }
}

#[test]
fn decoding_onnxruntime_output_matches_ultralytics() {
    let r = reference();
    check_against_reference(&floats("ort_output0.bin"), &floats("ort_output1.bin"), &r);
}

#[test]
fn tract_runs_the_export_like_onnxruntime_and_decodes_the_same() {
    let r = reference();
    let m = YoloSeg::from_path(
        std::path::Path::new(&format!("{DIR}/tiny-yoloseg.onnx")),
        None,
    )
    .unwrap();
    let si = shape(&r["input"]);
    assert_eq!((m.input.0 as usize, m.input.1 as usize), (si[2], si[3]));
    let out = m.run(&floats("input.bin")).unwrap();
    let (o0, s0, o1, s1) = (out.boxes, out.boxes_shape, out.protos, out.protos_shape);
    assert_eq!(s0, shape(&r["output0"]));
    assert_eq!(s1, shape(&r["output1"]));
    for (got, want) in [
        (&o0, floats("ort_output0.bin")),
        (&o1, floats("ort_output1.bin")),
    ] {
        let worst = got
            .iter()
            .zip(&want)
            .map(|(a, b)| (a - b).abs() / b.abs().max(1.0))
            .fold(0f32, f32::max);
        assert!(worst < 1e-4, "largest difference {worst}");
    }
    check_against_reference(&o0, &o1, &r);
}

#[test]
fn models_that_are_not_yolo_seg_exports_are_clear_errors() {
    let shipped = vinepilot::perception::onnx::SHIPPED_MODEL;
    let e = YoloSeg::from_bytes(shipped, None).err().unwrap();
    assert!(
        e.contains("outputs") && e.contains("expected a YOLOv8-seg export"),
        "{e}"
    );
    let e = YoloSeg::from_bytes(b"garbage", None).err().unwrap();
    assert!(e.contains("not an ONNX model"), "{e}");
    let gray = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/bad-models/gray-input.onnx"
    ))
    .unwrap();
    let e = YoloSeg::from_bytes(&gray, None).err().unwrap();
    assert!(e.contains("input has shape"), "{e}");
    // A dynamic export (these fixtures have symbolic H and W) loads through
    // `with_ignore_value_info` at the given size, and its outputs are then checked.
    let two = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/bad-models/two-outputs.onnx"
    ))
    .unwrap();
    let e = YoloSeg::from_bytes(&two, Some((64, 32))).err().unwrap();
    // It loaded and ran at 64x32; its two rank-4 outputs are not boxes and prototypes.
    assert!(e.contains("one rank-3 output (boxes)"), "{e}");
    let e = YoloSeg::from_bytes(&two, Some((100, 64))).err().unwrap();
    assert!(e.contains("multiples of 32"), "{e}");
    // A dynamic model at a size that is not a multiple of 32.
    let e = YoloSeg::from_bytes(&gray, Some((100, 64))).err().unwrap();
    assert!(
        e.contains("input has shape") || e.contains("multiples of 32"),
        "{e}"
    );
}
