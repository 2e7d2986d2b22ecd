//! `YoloSeg`: Ultralytics YOLOv8-seg ONNX exports (what a Roboflow-trained model gives), run
//! with tract-onnx.
//!
//! The export has one input `[1, 3, H, W]` (RGB float 0..1, letterboxed with grey 114) and two
//! outputs, told apart by rank: `output0 [1, 4 + nc + 32, N]` (per anchor: box centre x, y,
//! width, height in input pixels, `nc` class scores after the sigmoid, 32 mask coefficients) and
//! `output1 [1, 32, H/4, W/4]` (mask prototypes). There is no NMS inside: [`decode`] (`nms.rs`)
//! does what Ultralytics does after the network. This module loads the export, letterboxes the
//! frame and runs it: an instance segmenter in place of the paper's Mask R-CNN (grapevine
//! identification, Sec. III-B).
//!
//! Static exports are loaded as they are. A dynamic export (`dynamic=True`) is loaded with
//! `with_ignore_value_info(true)` and run at a concrete size (sides multiples of 32).

use super::{Rgb, Segmenter};
use tract_onnx::pb::tensor_shape_proto::dimension::Value as Dim;
use tract_onnx::pb::type_proto::Value as TypeValue;
use tract_onnx::prelude::*;

mod nms;

pub use nms::{Raw, YoloInstance, YoloParams, decode};

/// The declared input shape of an ONNX model: `Some` dims where fixed.
fn declared_input(bytes: &[u8]) -> Result<Vec<Option<i64>>, String> {
    let proto = tract_onnx::onnx()
        .proto_model_for_read(&mut &bytes[..])
        .map_err(|e| format!("not an ONNX model ({e})"))?;
    let g = proto.graph.as_ref().ok_or("the ONNX file has no graph")?;
    let inits: Vec<&str> = g.initializer.iter().map(|t| t.name.as_str()).collect();
    let input = g
        .input
        .iter()
        .find(|i| !inits.contains(&i.name.as_str()))
        .ok_or("the model has no input")?;
    let Some(TypeValue::TensorType(t)) = input.r#type.as_ref().and_then(|t| t.value.as_ref())
    else {
        return Err("the model's input is not a tensor".into());
    };
    Ok(t.shape
        .as_ref()
        .map(|s| {
            s.dim
                .iter()
                .map(|d| match d.value {
                    Some(Dim::DimValue(v)) if v > 0 => Some(v),
                    _ => None,
                })
                .collect()
        })
        .unwrap_or_default())
}

/// A YOLOv8-seg model ready to run at one input size.
pub struct YoloSeg {
    plan: std::sync::Arc<TypedRunnableModel>,
    /// Input height and width, pixels.
    pub input: (u32, u32),
    /// Decoding thresholds.
    pub params: YoloParams,
    /// Classes the model scores (`nc`).
    classes: usize,
}

impl YoloSeg {
    /// Loads an export from a file; `size` (width, height) is used for dynamic exports
    /// (default 640×640).
    pub fn from_path(path: &std::path::Path, size: Option<(u32, u32)>) -> Result<Self, String> {
        let bytes = crate::limits::read_bounded(path, crate::limits::MAX_MODEL_BYTES, "model")?;
        Self::from_bytes(&bytes, size).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// Loads an export from bytes.
    pub fn from_bytes(bytes: &[u8], size: Option<(u32, u32)>) -> Result<Self, String> {
        let dims = declared_input(bytes)?;
        let expect = "expected a YOLOv8-seg export: input [1, 3, H, W], outputs [1, 4+nc+32, N] and [1, 32, H/4, W/4]";
        if dims.len() != 4 || dims[1].is_some_and(|c| c != 3) {
            return Err(format!("the input has shape {dims:?}; {expect}"));
        }
        let fixed = match (dims[2], dims[3]) {
            (Some(h), Some(w)) => {
                let side = |v: i64| {
                    u32::try_from(v)
                        .ok()
                        .filter(|v| (1..=2048).contains(v))
                        .ok_or_else(|| {
                            format!("the input declares a side of {v} pixels; at most 2048 are run")
                        })
                };
                Some((side(w)?, side(h)?))
            }
            _ => None,
        };
        let (w, h) = fixed.or(size).unwrap_or((640, 640));
        if w > 2048 || h > 2048 {
            return Err(format!(
                "input size {w}x{h}: at most 2048 pixels a side are run (YOLO exports are 640)"
            ));
        }
        if w % 32 != 0 || h % 32 != 0 || w == 0 || h == 0 {
            return Err(format!(
                "input size {w}x{h}: the sides must be multiples of 32"
            ));
        }
        let onnx = tract_onnx::onnx().with_ignore_value_info(fixed.is_none());
        let model = onnx
            .model_for_read(&mut &bytes[..])
            .map_err(|e| format!("not a loadable ONNX model ({e})"))?;
        if model.outputs.len() != 2 {
            return Err(format!("it has {} outputs; {expect}", model.outputs.len()));
        }
        let plan = model
            .with_input_fact(0, f32::fact([1usize, 3, h as usize, w as usize]).into())
            .and_then(|m| m.into_optimized())
            .and_then(|m| m.into_runnable())
            .map_err(|e| format!("cannot run at [1, 3, {h}, {w}] ({e}); {expect}"))?;
        let mut m = Self {
            plan,
            input: (h, w),
            params: YoloParams::default(),
            classes: 0,
        };
        // One run on a grey image checks the outputs' shapes now rather than on the first frame.
        let o = m
            .run(&vec![0.5; 3 * (w * h) as usize])
            .map_err(|e| format!("{e}; {expect}"))?;
        let (b, p) = (&o.boxes_shape, &o.protos_shape);
        if b[0] != 1
            || p[0] != 1
            || b[1] < 4 + 1 + p[1]
            || p[2] * 4 != h as usize
            || p[3] * 4 != w as usize
        {
            return Err(format!(
                "for a {w}x{h} input the outputs are {b:?} and {p:?}; {expect}"
            ));
        }
        m.classes = b[1] - 4 - p[1];
        Ok(m)
    }

    /// How many classes the model scores.
    pub fn class_count(&self) -> usize {
        self.classes
    }

    /// Keeps only `classes` as trunks (empty: all); an index the model does not have is refused.
    pub fn set_classes(&mut self, classes: &[usize]) -> Result<(), String> {
        if let Some(c) = classes.iter().find(|&&c| c >= self.classes) {
            return Err(format!(
                "class {c} is not in the model, which has {} classes (0 to {})",
                self.classes,
                self.classes.saturating_sub(1)
            ));
        }
        self.params.classes = classes.to_vec();
        Ok(())
    }

    /// Runs the network on a CHW input of the model's size.
    pub fn run(&self, chw: &[f32]) -> Result<Outputs, String> {
        let (h, w) = (self.input.0 as usize, self.input.1 as usize);
        let input: Tensor = tract_ndarray::Array4::from_shape_vec((1, 3, h, w), chw.to_vec())
            .map_err(|e| format!("input: {e}"))?
            .into();
        let out = self
            .plan
            .run(tvec!(input.into()))
            .map_err(|e| format!("inference failed: {e}"))?;
        let mut p0 = None;
        let mut p1 = None;
        for t in out.iter() {
            let v = t
                .to_plain_array_view::<f32>()
                .map_err(|e| format!("an output is not float32: {e}"))?;
            let shape = v.shape().to_vec();
            let data: Vec<f32> = v.iter().copied().collect();
            match shape.len() {
                3 => p0 = Some((data, shape)),
                4 => p1 = Some((data, shape)),
                _ => return Err(format!("output of shape {shape:?}; expected ranks 3 and 4")),
            }
        }
        match (p0, p1) {
            (Some((boxes, boxes_shape)), Some((protos, protos_shape))) => Ok(Outputs {
                boxes,
                boxes_shape,
                protos,
                protos_shape,
            }),
            _ => {
                Err("expected one rank-3 output (boxes) and one rank-4 output (prototypes)".into())
            }
        }
    }

    /// The instances in `rgb` (masks at prototype resolution, in letterboxed input
    /// coordinates) and how the image was letterboxed.
    pub fn instances(&self, rgb: &Rgb<'_>) -> Result<Decoded, String> {
        let (lb, chw) = letterbox(rgb, self.input.1, self.input.0);
        let Outputs {
            boxes: o0,
            boxes_shape: s0,
            protos: o1,
            protos_shape: s1,
        } = self.run(&chw)?;
        if s0[0] != 1 || s1[0] != 1 {
            return Err("batch size must be 1".into());
        }
        let raw = Raw {
            preds: &o0,
            rows: s0[1],
            n: s0[2],
            protos: &o1,
            nm: s1[1],
            ph: s1[2],
            pw: s1[3],
            input: (self.input.0 as usize, self.input.1 as usize),
        };
        Ok(Decoded {
            instances: decode(&raw, &self.params)?,
            letterbox: lb,
            proto_size: (s1[2], s1[3]),
        })
    }
}

/// The raw outputs of one run.
pub struct Outputs {
    /// `output0`, row-major.
    pub boxes: Vec<f32>,
    /// Its shape, `[1, 4 + nc + nm, N]`.
    pub boxes_shape: Vec<usize>,
    /// `output1`, row-major.
    pub protos: Vec<f32>,
    /// Its shape, `[1, nm, H/4, W/4]`.
    pub protos_shape: Vec<usize>,
}

/// The decoded instances of one image.
pub struct Decoded {
    /// The instances, best first.
    pub instances: Vec<YoloInstance>,
    /// How the image was letterboxed into the input.
    pub letterbox: Letterbox,
    /// Prototype (mask) resolution (height, width).
    pub proto_size: (usize, usize),
}

/// How an image was letterboxed into the model's input.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Letterbox {
    /// Input pixels per image pixel.
    pub scale: f32,
    /// Left padding, input pixels.
    pub left: u32,
    /// Top padding, input pixels.
    pub top: u32,
}

/// Ultralytics' letterbox: scale to fit keeping the aspect, centre, pad with grey 114.
fn letterbox(rgb: &Rgb<'_>, w: u32, h: u32) -> (Letterbox, Vec<f32>) {
    let r = (w as f32 / rgb.width as f32).min(h as f32 / rgb.height as f32);
    let (nw, nh) = (
        ((rgb.width as f32 * r).round() as u32).clamp(1, w),
        ((rgb.height as f32 * r).round() as u32).clamp(1, h),
    );
    let (left, top) = (
        ((w - nw) as f32 / 2.0 - 0.1).round().max(0.0) as u32,
        ((h - nh) as f32 / 2.0 - 0.1).round().max(0.0) as u32,
    );
    let inner = super::resample::to_chw(rgb, nw, nh);
    let plane = (w * h) as usize;
    let mut out = vec![114.0 / 255.0; 3 * plane];
    for c in 0..3 {
        for y in 0..nh as usize {
            for x in 0..nw as usize {
                out[c * plane + (y + top as usize) * w as usize + x + left as usize] =
                    inner[c * (nw * nh) as usize + y * nw as usize + x];
            }
        }
    }
    (
        Letterbox {
            scale: r,
            left,
            top,
        },
        out,
    )
}

impl Segmenter for YoloSeg {
    fn name(&self) -> &'static str {
        "yolo"
    }
    /// The union of the instance masks at the image's size (logits upsampled bilinearly, as
    /// Ultralytics' `process_mask(upsample=True)`), each pixel scored 129 + 126 × the best score
    /// of the instances covering it, so every instance pixel passes the 128 instance threshold.
    fn segment(&mut self, rgb: &Rgb<'_>, out: &mut [u8]) -> Result<(), String> {
        let (w, h) = (rgb.width as usize, rgb.height as usize);
        if out.len() != w * h {
            return Err("output buffer size does not match the image".into());
        }
        let Decoded {
            instances: inst,
            letterbox: lb,
            proto_size: (ph, pw),
        } = self.instances(rgb)?;
        out.fill(0);
        let (sx, sy) = (
            pw as f32 / self.input.1 as f32,
            ph as f32 / self.input.0 as f32,
        );
        for y in 0..h {
            for x in 0..w {
                // Image pixel centre → input pixel → prototype cell.
                let ix = (x as f32 + 0.5) * lb.scale + lb.left as f32;
                let iy = (y as f32 + 0.5) * lb.scale + lb.top as f32;
                let (px, py) = (ix * sx, iy * sy);
                if px >= pw as f32 || py >= ph as f32 {
                    continue;
                }
                for i in &inst {
                    let inside =
                        ix >= i.bbox[0] && ix < i.bbox[2] && iy >= i.bbox[1] && iy < i.bbox[3];
                    if inside && super::resample::bilinear(&i.logits, pw, ph, px, py) > 0.0 {
                        let s = 129 + (i.score.clamp(0.0, 1.0) * 126.0).round() as u8;
                        out[y * w + x] = out[y * w + x].max(s);
                    }
                }
            }
        }
        Ok(())
    }
}
