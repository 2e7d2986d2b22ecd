//! The shipped trunk model under tract: its output (every channel: three for the shipped
//! three-class model, one for a one-class one) equals the training framework's on the saved
//! input within 1e-4. The shipped model ends at its scores (`logits`), so this checks
//! vinepilot's softmax (`onnx::softmax_planes`) against PyTorch's probabilities too.
use vinepilot_perception::onnx::OnnxSegmenter;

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
    assert!(m.gives_logits(), "the shipped model's output is `logits`");
    let (got, oh, ow) = m.infer(input, w, h).unwrap();
    let c = m.classes();
    assert_eq!(
        c * oh * ow,
        want.len(),
        "the saved output is {} floats",
        want.len()
    );
    assert_eq!(
        (oh * m.stride() as usize, ow * m.stride() as usize),
        (h as usize, w as usize)
    );
    // A three-class model (background, trunk, post) gives probabilities: each pixel's three
    // sum to one.
    let plane = oh * ow;
    if c == 3 {
        for k in 0..plane {
            let sum = got[k] + got[plane + k] + got[2 * plane + k];
            assert!((sum - 1.0).abs() < 1e-4, "pixel {k}: {sum}");
        }
    }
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
