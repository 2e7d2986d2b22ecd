//! The softmax that vinepilot takes of a segmentation model's scores (`logits`), outside the
//! network's graph, and the exponential it is built on. Glue around the paper's grapevine
//! identification (Sec. III-B: the trunk segmentation whose probabilities feed its
//! Algorithm 2), not part of the method itself.
//!
//! Why outside the graph: tract runs a softmax written into the graph several times slower
//! (`docs/performance.md`). Why its own exponential: a softmax only ever needs `exp(x)` for
//! `x ≤ 0` (each pixel's scores are shifted by their largest), and [`exp_nonpositive`] computes
//! that without a branch, so that the compiler runs a whole row of pixels in vector registers.
//! `libm`'s `expf`, called once a score, took 2.2 ms for the 82,944 scores of a 192×144 output
//! on the project's AMD EPYC machine, about a ninth of the frame (probably its branches on the
//! range of its argument, which the scores take at random; not measured, this VM has no
//! branch counters). [`exp_nonpositive`] is made of IEEE additions, multiplications,
//! comparisons and bit operations only (Rust never fuses them into FMAs), so it gives the same
//! bits on every machine, as `libm` did.

/// Below this, [`exp_nonpositive`] is 0: `exp(-86)` = 4.4e-38 is the smallest value it gives,
/// still a normal float (a subnormal result can be slow on some processors), and any smaller
/// one is below a probability's resolution by 30 orders of magnitude.
pub const EXP_ZERO_BELOW: f32 = -86.0;

/// `exp(x)` for `x ≤ 0`, within 3e-7 of the exact value relative (measured against f64's `exp`
/// over [-86, 0] in the tests); 0 for `x` < [`EXP_ZERO_BELOW`]; exactly 1 at 0. Positive
/// arguments are clamped to 0 (so the result is never above 1) and NaN gives 0: the caller
/// passes score differences, which are never positive or NaN (scores are checked finite).
///
/// Cephes' `expf` without its branches: `x = k·ln 2 + r` with `k` the nearest integer to
/// `x / ln 2` and `|r| ≤ ln 2 / 2` (ln 2 in two parts, so `k·ln 2` loses no bits), `exp(r)` by
/// its degree-7 polynomial, and `2^k` built in the float's exponent bits.
#[inline]
pub fn exp_nonpositive(x: f32) -> f32 {
    const LOG2_E: f32 = core::f32::consts::LOG2_E;
    // ln 2 = LN2_HI + LN2_LO, LN2_HI with 9 significant bits: k·LN2_HI is exact for |k| < 2^15.
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    const P: [f32; 6] = [
        1.987_569_1e-4,
        1.398_199_9e-3,
        8.333_452e-3,
        4.166_579_6e-2,
        0.166_666_65,
        0.5,
    ];
    // Positive arguments and NaN give xc = 0 (`min` returns the other operand for a NaN); the
    // last line then gives NaN its 0.
    #[expect(
        clippy::manual_clamp,
        reason = "clamp keeps a NaN; this must give a number"
    )]
    let xc = x.min(0.0).max(EXP_ZERO_BELOW);
    // The nearest integer to x / ln 2 by adding 1.5·2^23: the sum's last bits are that integer
    // (round half to even), with an addition alone (a rounding instruction needs SSE4.1).
    const ROUND: f32 = 12_582_912.0;
    let t = xc * LOG2_E + ROUND;
    let k = t - ROUND;
    let r = (xc - k * LN2_HI) - k * LN2_LO;
    let mut p = P[0];
    for c in &P[1..] {
        p = p * r + c;
    }
    let y = p * (r * r) + r + 1.0;
    // k is in [-124, 0] (t's bits less ROUND's), so k + 127 is a normal exponent: 2^k exactly.
    let k_int = t.to_bits() as i32 - ROUND.to_bits() as i32;
    let scale = f32::from_bits(((k_int + 127) as u32) << 23);
    // Not `x < EXP_ZERO_BELOW` alone: NaN compares false and would keep exp(-86).
    if x >= EXP_ZERO_BELOW { y * scale } else { 0.0 }
}

/// Scores before the softmax, as `classes` channel planes one after another, turned into
/// probabilities in place: for each pixel the softmax over the channels, or for one channel
/// its sigmoid. A pixel's scores are shifted by their largest first, so no `exp` overflows.
/// Three channels (the shipped model) run plane-wise, several pixels at a time.
pub fn softmax_planes(v: &mut [f32], classes: usize) {
    if classes <= 1 {
        // exp(-|x|) never overflows; the sigmoid of x < 0 is e/(1+e), of x ≥ 0 1/(1+e).
        for x in v.iter_mut() {
            let e = exp_nonpositive(-x.abs());
            *x = if *x < 0.0 {
                e / (1.0 + e)
            } else {
                1.0 / (1.0 + e)
            };
        }
        return;
    }
    let plane = v.len() / classes;
    if classes == 3 {
        let (a, rest) = v[..3 * plane].split_at_mut(plane);
        let (b, c) = rest.split_at_mut(plane);
        for ((a, b), c) in a.iter_mut().zip(b.iter_mut()).zip(c.iter_mut()) {
            let m = a.max(*b).max(*c);
            let (ea, eb, ec) = (
                exp_nonpositive(*a - m),
                exp_nonpositive(*b - m),
                exp_nonpositive(*c - m),
            );
            let k = 1.0 / (ea + eb + ec);
            (*a, *b, *c) = (ea * k, eb * k, ec * k);
        }
        return;
    }
    for i in 0..plane {
        let m = (0..classes)
            .map(|c| v[c * plane + i])
            .fold(f32::MIN, f32::max);
        let mut sum = 0.0;
        for c in 0..classes {
            let e = exp_nonpositive(v[c * plane + i] - m);
            v[c * plane + i] = e;
            sum += e;
        }
        let k = 1.0 / sum;
        for c in 0..classes {
            v[c * plane + i] *= k;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_nonpositive_is_within_3e_7_of_exp_over_its_range() {
        let mut worst = 0.0f64;
        // 2 million points over [-86, 0], and the ends.
        for i in 0..=2_000_000u32 {
            let x = -86.0 * (i as f32 / 2_000_000.0);
            let want = f64::from(x).exp();
            let got = f64::from(exp_nonpositive(x));
            worst = worst.max(((got - want) / want).abs());
        }
        assert!(worst < 3e-7, "worst relative error {worst:e}");
        assert_eq!(exp_nonpositive(0.0), 1.0);
        assert_eq!(exp_nonpositive(-0.0), 1.0);
    }

    #[test]
    fn exp_nonpositive_is_0_below_its_range_and_for_nan_and_at_most_1() {
        for x in [-86.001f32, -100.0, -1e30, f32::NEG_INFINITY, f32::NAN] {
            assert_eq!(exp_nonpositive(x), 0.0, "{x}");
        }
        assert!(exp_nonpositive(EXP_ZERO_BELOW) > 0.0);
        assert!(exp_nonpositive(EXP_ZERO_BELOW).is_normal());
        for x in [1e-30f32, 0.5, 3.0, f32::INFINITY] {
            assert_eq!(exp_nonpositive(x), 1.0, "{x}");
        }
    }

    #[test]
    fn exp_nonpositive_never_rises_as_its_argument_falls() {
        let mut prev = exp_nonpositive(0.0);
        for i in 1..=200_000u32 {
            let e = exp_nonpositive(-(i as f32) * 4.3e-4);
            assert!(e <= prev, "at {}", -(i as f32) * 4.3e-4);
            prev = e;
        }
    }
}
