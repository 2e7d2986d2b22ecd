//! `onnx::softmax_planes`, the softmax that vinepilot takes of a model's scores (`logits`)
//! outside the graph: it equals a naive softmax per pixel over the channel planes, a sigmoid for
//! one channel, and never overflows.
use vinepilot_perception::onnx::softmax_planes;

/// The naive softmax of one pixel's scores.
fn naive(scores: &[f32]) -> Vec<f32> {
    let e: Vec<f32> = scores.iter().map(|s| s.exp()).collect();
    let sum: f32 = e.iter().sum();
    e.iter().map(|x| x / sum).collect()
}

#[test]
fn softmax_planes_takes_each_pixels_softmax_over_the_channel_planes() {
    // Three planes of four pixels: pixel i's scores are v[i], v[4 + i], v[8 + i].
    let scores = [
        [0.0f32, 1.0, -2.0],
        [3.0, 3.0, 3.0],
        [-1.5, 0.25, 4.0],
        [10.0, -10.0, 0.0],
    ];
    let mut v = vec![0.0f32; 12];
    for (i, s) in scores.iter().enumerate() {
        for (c, x) in s.iter().enumerate() {
            v[c * 4 + i] = *x;
        }
    }
    softmax_planes(&mut v, 3);
    for (i, s) in scores.iter().enumerate() {
        let want = naive(s);
        for c in 0..3 {
            assert!((v[c * 4 + i] - want[c]).abs() < 1e-6, "pixel {i} class {c}");
        }
    }
    // Four and two channels the same way, one channel the sigmoid.
    let mut four = vec![1.0f32, 0.0, 2.0, 0.0, 3.0, 0.0, 4.0, 0.0];
    softmax_planes(&mut four, 4);
    let want = naive(&[1.0, 2.0, 3.0, 4.0]);
    for c in 0..4 {
        assert!((four[2 * c] - want[c]).abs() < 1e-6 && (four[2 * c + 1] - 0.25).abs() < 1e-6);
    }
    let mut two = vec![2.0f32, -1.0];
    softmax_planes(&mut two, 2);
    assert!((two[0] - naive(&[2.0, -1.0])[0]).abs() < 1e-6);
    let mut one = vec![0.0f32, 2.0];
    softmax_planes(&mut one, 1);
    assert!((one[0] - 0.5).abs() < 1e-6 && (one[1] - 1.0 / (1.0 + (-2.0f32).exp())).abs() < 1e-6);
}

#[test]
fn softmax_planes_does_not_overflow_on_large_scores() {
    let mut v = vec![1000.0f32, -1000.0, 999.0, 1000.0, -1.0e30, -1.0e30];
    softmax_planes(&mut v, 3);
    let (p0, p1) = ((v[0], v[2], v[4]), (v[1], v[3], v[5]));
    for p in [p0, p1] {
        assert!(
            [p.0, p.1, p.2]
                .iter()
                .all(|x| x.is_finite() && (0.0..=1.0).contains(x))
        );
        assert!((p.0 + p.1 + p.2 - 1.0).abs() < 1e-6);
    }
    assert!((p0.0 - 1.0 / (1.0 + (-1.0f32).exp())).abs() < 1e-6 && p0.2 == 0.0);
    assert!(p1.2 == 0.0 && p1.1 > 0.999_999);
}
