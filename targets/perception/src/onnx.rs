//! The trained trunk segmenter, run with tract-onnx: the paper's grapevine identification
//! (Sec. III-B), whose detector we replace with a trained segmentation network.
//!
//! The network (`tools/train/train.py`, model card `targets/perception/models/README.md`) takes
//! `image` [1, 3, H, W] float32 RGB in 0..1 (H, W multiples of 16) and gives [1, C, H/s, W/s]:
//! with C = 3 the probabilities of background, trunk and post, with C = 1 the trunk probability
//! alone (the models before issue 15); s = 1, 2 or 4. A model whose output is named `logits`
//! (the shipped one: full resolution, s = 1) gives the scores before the softmax, and the
//! softmax over C (a sigmoid for C = 1) is taken here ([`softmax_planes`], from
//! [`super::softmax`]): tract runs it inside the graph several times slower
//! (`docs/performance.md`). Any other output name means
//! probabilities (checked at load: they must lie in 0..1 and, for C = 3, sum to 1); a `logits`
//! output with C = 3 that is already probabilities is refused (a graph ending in a softmax,
//! whose softmax would be taken twice). C, s and the output's kind are read from the model at
//! load. [`OnnxSegmenter`] keeps one optimised plan per input resolution (`with_input_fact` +
//! `into_optimized` + `into_runnable`, never per frame), runs a frame at a working resolution
//! of at most [`OnnxSegmenter::max_side`] pixels (the frame is resized bilinearly,
//! [`super::resample`]), and scales the probabilities back to the frame's size as scores
//! 0–255. A non-finite score is an error, never a silent 0. The shipped model is embedded in
//! the binary ([`SHIPPED_MODEL`]).

use super::resample::{to_chw, upsample_scores};
pub use super::softmax::softmax_planes;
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
    /// The output's resolution divisor (1, 2 or 4), read from the model.
    stride: u32,
    /// Output channels: 3 (background, trunk, post) or 1 (trunk), read from the model.
    classes: usize,
    /// The output is the scores before the softmax (ONNX output name `logits`), not
    /// probabilities: [`softmax_planes`] turns them into probabilities.
    logits: bool,
}

/// The ONNX output name that marks scores before the softmax.
pub const LOGITS_OUTPUT: &str = "logits";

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
                "{name}: expected one input `image` [1, 3, H, W] and one output [1, 3 or 1, H/s, W/s] (s = 1, 2 or 4); it has {ni} inputs and {no} outputs"
            ));
        }
        let logits = model.outlet_label(model.outputs[0]) == Some(LOGITS_OUTPUT);
        // The probe reads the raw output (no softmax yet), so that both kinds can be checked.
        let mut s = Self {
            model,
            plans: Vec::new(),
            max_side: WORKING_MAX_SIDE_PX,
            stride: 1,
            classes: 1,
            logits: false,
        };
        let probe = s
            .infer(&vec![0.0; 3 * 32 * 32], 32, 32)
            .map_err(|e| format!("{name}: {e}"))?;
        s.classes = probe.0.len() / (probe.1 * probe.2).max(1);
        s.stride = match (probe.1, probe.2) {
            (32, 32) => 1,
            (16, 16) => 2,
            (8, 8) => 4,
            (h, w) => {
                return Err(format!(
                    "{name}: for a 32x32 image the output is {w}x{h}, expected 32x32, 16x16 or 8x8 (full, 1/2 or 1/4 resolution)"
                ));
            }
        };
        if !logits {
            probabilities_or_error(&probe.0, s.classes).map_err(|e| format!("{name}: {e}"))?;
        } else if s.classes == 3 && probabilities_or_error(&probe.0, 3).is_ok() {
            // Scores whose three channels sum to 1 at every pixel are a softmax's output: a
            // second softmax would flatten them (a sure trunk, [0, 1, 0], would become 0.58).
            // (With one channel, a sigmoid's output cannot be told from scores in 0..1.)
            return Err(format!(
                "{name}: expected scores in output `{LOGITS_OUTPUT}`, got probabilities (each pixel's three sum to 1: the graph ends in a softmax); drop it or rename the output"
            ));
        }
        s.logits = logits;
        Ok(s)
    }

    /// Whether the model's output is scores before the softmax (`logits`), which
    /// [`Self::infer`] turns into probabilities.
    pub fn gives_logits(&self) -> bool {
        self.logits
    }

    /// The output's resolution divisor (1, 2 or 4).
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
        // One copy: a block copy when tract's output is contiguous (it is, for these graphs).
        let mut out: Vec<f32> = match view.as_slice() {
            Some(s) => s.to_vec(),
            None => view.iter().copied().collect(),
        };
        if out.iter().any(|x| !x.is_finite()) {
            return Err("the model gave a non-finite score (NaN or infinite)".into());
        }
        if self.logits {
            softmax_planes(&mut out, shape[1]);
        }
        Ok((out, shape[2], shape[3]))
    }
}

/// A model's output that is not named `logits` must be probabilities: each value in 0..1 and,
/// with three channels, each pixel's three summing to 1 (within 1e-3). A model that ends at its
/// scores under another name would otherwise be read as probabilities and clamped silently.
fn probabilities_or_error(out: &[f32], classes: usize) -> Result<(), String> {
    if let Some(x) = out.iter().find(|x| !(0.0..=1.0).contains(*x)) {
        return Err(format!(
            "its output `{x}` is not a probability; a model that gives scores before the softmax must name its output `{LOGITS_OUTPUT}`"
        ));
    }
    if classes == 3 {
        let plane = out.len() / 3;
        if let Some(k) =
            (0..plane).find(|&k| (out[k] + out[plane + k] + out[2 * plane + k] - 1.0).abs() > 1e-3)
        {
            return Err(format!(
                "its three outputs at pixel {k} do not sum to 1, so they are not probabilities; a model that gives scores before the softmax must name its output `{LOGITS_OUTPUT}`"
            ));
        }
    }
    Ok(())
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

#[cfg(test)]
mod tests {
    use super::probabilities_or_error;

    #[test]
    fn an_output_that_is_not_named_logits_must_be_probabilities() {
        // Two pixels of three channels that sum to 1, and one channel in 0..1: accepted.
        assert!(probabilities_or_error(&[0.2, 0.5, 0.3, 0.4, 0.5, 0.1], 3).is_ok());
        assert!(probabilities_or_error(&[0.0, 1.0, 0.25], 1).is_ok());
        // Scores outside 0..1, or three that do not sum to 1: refused, naming `logits`.
        for (out, classes) in [
            (&[0.5f32, 2.0, -1.0][..], 1),
            (&[0.2, 0.2, 0.2, 0.2, 0.2, 0.2], 3),
        ] {
            let e = probabilities_or_error(out, classes).unwrap_err();
            assert!(e.contains("`logits`") && e.contains("not"), "{e}");
        }
    }
}
