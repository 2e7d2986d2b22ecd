//! The trained trunk segmenter, run with tract-onnx.
//!
//! The network (`tools/train/train.py`, model card `targets/perception/models/README.md`) takes
//! `image` [1, 3, H, W] float32 RGB in 0..1 (H, W multiples of 16) and gives [1, C, H/s, W/s]:
//! with C = 3 the probabilities of background, trunk and post (the shipped model, stride 2),
//! with C = 1 the trunk probability alone (the models before issue 15); s = 2 or 4. C and s are
//! read from the model at load. [`OnnxSegmenter`] keeps one optimised plan per input
//! resolution (`with_input_fact` + `into_optimized` + `into_runnable`, never per frame), runs a
//! frame at a working resolution of at most [`OnnxSegmenter::max_side`] pixels (the frame is
//! resized bilinearly), and scales the probabilities back to the frame's size as scores 0–255.
//! The shipped model is embedded in the binary ([`SHIPPED_MODEL`]).

use super::{Rgb, Segmenter};
use tract_onnx::prelude::*;

/// The shipped model (ONNX, opset 17), embedded.
pub const SHIPPED_MODEL: &[u8] = include_bytes!("../models/trunk-seg.onnx");

/// The default working resolution's long side, pixels: a 640×480 frame runs at 192×144, the
/// scale the shipped model is trained at (`tools/train/train.py` renders its scenes 192 px
/// wide) and the one that fits the 15 ms frame (`docs/performance.md`). `--working-px` (and
/// the bench's `VINEPILOT_BENCH_SIDE`) sets `OnnxSegmenter::max_side` for another model.
pub const WORKING_MAX_SIDE_PX: u32 = 192;

type Plan = std::sync::Arc<TypedRunnableModel>;

/// A trunk segmentation network.
pub struct OnnxSegmenter {
    model: InferenceModel,
    plans: Vec<((u32, u32), Plan)>,
    /// Largest side of the working resolution, pixels (frames are scaled down to it).
    pub max_side: u32,
    /// The output's resolution divisor (2 or 4), read from the model.
    stride: u32,
    /// Output channels: 3 (background, trunk, post) or 1 (trunk), read from the model.
    classes: usize,
}

/// The output channel of the trunk probability, for a model with `classes` channels.
fn trunk_channel(classes: usize) -> usize {
    if classes == 3 { 1 } else { 0 }
}

fn err(what: &str, e: impl std::fmt::Display) -> String {
    format!("{what}: {e}")
}

impl OnnxSegmenter {
    /// The shipped model.
    pub fn shipped() -> Result<Self, String> {
        Self::from_bytes(SHIPPED_MODEL, "the shipped model")
    }

    /// A model from an ONNX file.
    pub fn from_path(path: &std::path::Path) -> Result<Self, String> {
        let bytes = crate::limits::read_bounded(path, crate::limits::MAX_MODEL_BYTES, "model")?;
        Self::from_bytes(&bytes, &path.display().to_string())
    }

    /// A model from ONNX bytes; `name` is used in errors. Checks the model has one input and one
    /// output and works on a 1×3×32×32 image.
    pub fn from_bytes(bytes: &[u8], name: &str) -> Result<Self, String> {
        let model = tract_onnx::onnx()
            .model_for_read(&mut &bytes[..])
            .map_err(|e| err(&format!("{name}: not a loadable ONNX model"), e))?;
        let (ni, no) = (model.inputs.len(), model.outputs.len());
        if ni != 1 || no != 1 {
            return Err(format!(
                "{name}: expected one input `image` [1, 3, H, W] and one output [1, 3 or 1, H/2, W/2 or H/4, W/4]; it has {ni} inputs and {no} outputs"
            ));
        }
        let mut s = Self {
            model,
            plans: Vec::new(),
            max_side: WORKING_MAX_SIDE_PX,
            stride: 1,
            classes: 1,
        };
        let probe = s
            .infer(&vec![0.0; 3 * 32 * 32], 32, 32)
            .map_err(|e| format!("{name}: {e}"))?;
        s.classes = probe.0.len() / (probe.1 * probe.2).max(1);
        s.stride = match (probe.1, probe.2) {
            (16, 16) => 2,
            (8, 8) => 4,
            (h, w) => {
                return Err(format!(
                    "{name}: for a 32x32 image the output is {w}x{h}, expected 16x16 or 8x8 (1/2 or 1/4 resolution)"
                ));
            }
        };
        Ok(s)
    }

    /// The output's resolution divisor (2 or 4).
    pub fn stride(&self) -> u32 {
        self.stride
    }

    /// Output channels: 3 (background, trunk, post) or 1 (trunk alone).
    pub fn classes(&self) -> usize {
        self.classes
    }

    /// The working resolution for a `w`×`h` frame: at most [`Self::max_side`] on the long
    /// side (never scaled up), each side the nearest multiple of 16 (what a backbone cut at
    /// stride 16 needs), so the aspect is kept within 8 px: 640×480 runs at 192×144 and a
    /// 16:9 frame at 192×112.
    pub fn working_size(&self, w: u32, h: u32) -> (u32, u32) {
        let s = (self.max_side as f32 / w.max(h) as f32).min(1.0);
        let side =
            |n: u32| ((((n as f32 * s) + 8.0) as u32) / 16 * 16).clamp(16, self.max_side.max(16));
        (side(w), side(h))
    }

    /// The network on `rgb` at the working resolution: the probabilities (channel planes) and
    /// their height and width.
    fn run_frame(&mut self, rgb: &Rgb<'_>) -> Result<(Vec<f32>, usize, usize), String> {
        let (w, h) = (rgb.width, rgb.height);
        if rgb.data.len() != 3 * (w * h) as usize {
            return Err("RGB buffer size does not match the image".into());
        }
        let (ww, wh) = self.working_size(w, h);
        self.infer_owned(to_chw(rgb, ww, wh), ww, wh)
    }

    fn plan(&mut self, w: u32, h: u32) -> Result<&Plan, String> {
        if let Some(i) = self.plans.iter().position(|(k, _)| *k == (w, h)) {
            return Ok(&self.plans[i].1);
        }
        let shape = [1usize, 3, h as usize, w as usize];
        let plan = self
            .model
            .clone()
            .with_input_fact(0, f32::fact(shape).into())
            .and_then(|m| m.into_optimized())
            .and_then(|m| m.into_runnable())
            .map_err(|e| {
                err(
                    &format!("the model does not take a [1, 3, {h}, {w}] float image"),
                    e,
                )
            })?;
        self.plans.push(((w, h), plan));
        Ok(&self.plans.last().expect("just pushed").1)
    }

    /// Runs the network on a CHW float image `w`×`h`; returns (probabilities, out_h, out_w):
    /// the output's channel planes one after another (C·out_h·out_w floats).
    pub fn infer(
        &mut self,
        chw: &[f32],
        w: u32,
        h: u32,
    ) -> Result<(Vec<f32>, usize, usize), String> {
        self.infer_owned(chw.to_vec(), w, h)
    }

    /// [`Self::infer`] on an image it may keep: the frame's path hands over its buffer rather
    /// than copying it again.
    fn infer_owned(
        &mut self,
        chw: Vec<f32>,
        w: u32,
        h: u32,
    ) -> Result<(Vec<f32>, usize, usize), String> {
        if chw.len() != 3 * (w * h) as usize {
            return Err(format!(
                "input has {} floats, expected 3*{w}*{h}",
                chw.len()
            ));
        }
        let input: Tensor =
            tract_ndarray::Array4::from_shape_vec((1, 3, h as usize, w as usize), chw)
                .map_err(|e| err("input shape", e))?
                .into();
        let plan = self.plan(w, h)?;
        let out = plan
            .run(tvec!(input.into()))
            .map_err(|e| err("inference failed", e))?;
        let t = out.first().ok_or("the model gave no output")?;
        let view = t
            .to_plain_array_view::<f32>()
            .map_err(|e| err("the output is not float32", e))?;
        let shape = view.shape().to_vec();
        if shape.len() != 4 || shape[0] != 1 || !(shape[1] == 1 || shape[1] == 3) {
            return Err(format!(
                "output shape {shape:?}, expected [1, 3, H/s, W/s] (background, trunk, post) or [1, 1, H/s, W/s] (trunk)"
            ));
        }
        Ok((view.iter().copied().collect(), shape[2], shape[3]))
    }
}

/// Bilinear sample of a `w`×`h` single-channel float image at (x, y) (pixel centres at
/// integer + 0.5).
pub(crate) fn bilinear(img: &[f32], w: usize, h: usize, x: f32, y: f32) -> f32 {
    let (fx, fy) = (
        (x - 0.5).clamp(0.0, (w - 1) as f32),
        (y - 0.5).clamp(0.0, (h - 1) as f32),
    );
    let (x0, y0) = (fx.floor() as usize, fy.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (ax, ay) = (fx - x0 as f32, fy - y0 as f32);
    let p = |x: usize, y: usize| img[y * w + x];
    (p(x0, y0) * (1.0 - ax) + p(x1, y0) * ax) * (1.0 - ay)
        + (p(x0, y1) * (1.0 - ax) + p(x1, y1) * ax) * ay
}

/// Bilinear taps along one axis: for each of `n` output samples over `src` input samples, the
/// two source indices and the weight of the second (pixel centres at integer + 0.5).
fn taps(n: usize, src: usize) -> Vec<(usize, usize, f32)> {
    let k = src as f32 / n as f32;
    (0..n)
        .map(|i| {
            let f = ((i as f32 + 0.5) * k - 0.5).clamp(0.0, (src - 1) as f32);
            let i0 = f.floor() as usize;
            (i0, (i0 + 1).min(src - 1), f - i0 as f32)
        })
        .collect()
}

/// `rgb` resized to `w`×`h` (bilinear) as CHW floats in 0..1.
pub fn to_chw(rgb: &Rgb<'_>, w: u32, h: u32) -> Vec<f32> {
    let (sw, sh) = (rgb.width as usize, rgb.height as usize);
    let (w, h) = (w as usize, h as usize);
    let plane = w * h;
    let mut out = vec![0.0f32; 3 * plane];
    let d = rgb.data;
    if (w, h) == (sw, sh) {
        for (i, px) in d.chunks_exact(3).enumerate().take(plane) {
            for c in 0..3 {
                out[c * plane + i] = f32::from(px[c]) / 255.0;
            }
        }
        return out;
    }
    let (tx, ty) = (taps(w, sw), taps(h, sh));
    for (y, &(y0, y1, ay)) in ty.iter().enumerate() {
        let (r0, r1) = (
            &d[3 * y0 * sw..3 * (y0 + 1) * sw],
            &d[3 * y1 * sw..3 * (y1 + 1) * sw],
        );
        for (x, &(x0, x1, ax)) in tx.iter().enumerate() {
            for c in 0..3 {
                let p = |r: &[u8], x: usize| f32::from(r[3 * x + c]);
                let top = p(r0, x0) + (p(r0, x1) - p(r0, x0)) * ax;
                let bot = p(r1, x0) + (p(r1, x1) - p(r1, x0)) * ax;
                out[c * plane + y * w + x] = (top + (bot - top) * ay) / 255.0;
            }
        }
    }
    out
}

/// The `ow`×`oh` probability map `prob` resized to `w`×`h` (bilinear) as scores 0–255.
/// Separable: each source row is first interpolated to the full width, then each output row is
/// one blend of two of those rows.
pub fn upsample_scores(prob: &[f32], ow: usize, oh: usize, w: usize, h: usize, out: &mut [u8]) {
    let (tx, ty) = (taps(w, ow), taps(h, oh));
    let mut wide = vec![0f32; oh * w];
    for (y, dst) in wide.chunks_exact_mut(w).enumerate() {
        let src = &prob[y * ow..(y + 1) * ow];
        for (d, &(x0, x1, ax)) in dst.iter_mut().zip(&tx) {
            *d = src[x0] + (src[x1] - src[x0]) * ax;
        }
    }
    for (y, &(y0, y1, ay)) in ty.iter().enumerate() {
        let (r0, r1) = (&wide[y0 * w..(y0 + 1) * w], &wide[y1 * w..(y1 + 1) * w]);
        for ((o, a), b) in out[y * w..(y + 1) * w].iter_mut().zip(r0).zip(r1) {
            *o = ((a + (b - a) * ay).clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
        }
    }
}

impl Segmenter for OnnxSegmenter {
    fn name(&self) -> &'static str {
        "onnx"
    }
    fn segment(&mut self, rgb: &Rgb<'_>, out: &mut [u8]) -> Result<(), String> {
        self.scores(rgb, out, None)
    }

    fn has_post_class(&self) -> bool {
        self.classes == 3
    }

    fn segment_classes(
        &mut self,
        rgb: &Rgb<'_>,
        trunk: &mut [u8],
        post: &mut [u8],
    ) -> Result<(), String> {
        self.scores(rgb, trunk, Some(post))
    }
}

impl OnnxSegmenter {
    /// The network on `rgb`: trunk scores into `trunk`, and post scores into `post` if asked
    /// (all 0 for a model without a post class). Only the planes asked for are scaled back.
    fn scores(
        &mut self,
        rgb: &Rgb<'_>,
        trunk: &mut [u8],
        post: Option<&mut [u8]>,
    ) -> Result<(), String> {
        let (w, h) = (rgb.width as usize, rgb.height as usize);
        if trunk.len() != w * h || post.as_ref().is_some_and(|p| p.len() != w * h) {
            return Err("output buffer size does not match the image".into());
        }
        let (prob, oh, ow) = self.run_frame(rgb)?;
        let plane = oh * ow;
        let t = trunk_channel(self.classes) * plane;
        upsample_scores(&prob[t..t + plane], ow, oh, w, h, trunk);
        match post {
            Some(p) if self.classes == 3 => {
                upsample_scores(&prob[2 * plane..3 * plane], ow, oh, w, h, p)
            }
            Some(p) => p.fill(0),
            None => {}
        }
        Ok(())
    }
}
