//! Decoding a YOLOv8-seg export's raw outputs, as Ultralytics' `non_max_suppression` and
//! `process_mask` do: keep the anchors whose best class scores above `conf`, sort by score,
//! suppress per class at IoU > `iou`, keep at most `max_det`, and make each mask as
//! `coefficients · prototypes > 0` cropped to the box. One difference: with a class filter
//! (`YoloParams::classes`), the best class is taken among the allowed ones, where Ultralytics
//! takes it over all classes and then drops anchors of the others. Pure arithmetic on the
//! output tensors (no tract); `targets/host/tests/yolo.rs` checks it against Ultralytics' own
//! decoding of onnxruntime's output. The paper's grapevine identification (Sec. III-B) ran a
//! Mask R-CNN (Detectron2); a YOLOv8-seg export stands in for that instance segmenter, and
//! this turns its output into trunk instances.

/// Decoding thresholds.
#[derive(Clone, Debug, PartialEq)]
pub struct YoloParams {
    /// Class scores above this are kept, 0–1.
    pub conf: f32,
    /// IoU above which the lower-scored box of the same class is suppressed, 0–1.
    pub iou: f32,
    /// Most detections kept.
    pub max_det: usize,
    /// Classes kept (empty = all).
    pub classes: Vec<usize>,
}

impl Default for YoloParams {
    fn default() -> Self {
        Self {
            conf: 0.25,
            iou: 0.45,
            max_det: 300,
            classes: Vec::new(),
        }
    }
}

/// One decoded instance.
#[derive(Clone, Debug, PartialEq)]
pub struct YoloInstance {
    /// Box (x1, y1, x2, y2) in input pixels.
    pub bbox: [f32; 4],
    /// Class score, 0–1.
    pub score: f32,
    /// Class index.
    pub class: usize,
    /// The mask at prototype resolution (`proto_w × proto_h`, row-major): true on the object.
    pub mask: Vec<bool>,
    /// The mask's logits at prototype resolution (before the threshold and the crop).
    pub logits: Vec<f32>,
}

/// The raw outputs of one run.
pub struct Raw<'a> {
    /// `output0`, `[4 + nc + nm, n]` row-major.
    pub preds: &'a [f32],
    /// Anchors.
    pub n: usize,
    /// Rows of `preds`.
    pub rows: usize,
    /// `output1`, `[nm, ph, pw]`.
    pub protos: &'a [f32],
    /// Prototype count.
    pub nm: usize,
    /// Prototype height.
    pub ph: usize,
    /// Prototype width.
    pub pw: usize,
    /// The input's size (height, width), pixels.
    pub input: (usize, usize),
}

fn iou(a: &[f32; 4], b: &[f32; 4]) -> f32 {
    let w = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let h = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let inter = w * h;
    let area = |r: &[f32; 4]| (r[2] - r[0]) * (r[3] - r[1]);
    inter / (area(a) + area(b) - inter).max(1e-9)
}

/// Decodes raw outputs into instances (boxes, scores, classes, masks).
pub fn decode(raw: &Raw<'_>, p: &YoloParams) -> Result<Vec<YoloInstance>, String> {
    let nc = raw
        .rows
        .checked_sub(4 + raw.nm)
        .filter(|&c| c > 0)
        .ok_or_else(|| {
            format!(
                "output0 has {} rows; expected 4 + classes + {} mask coefficients",
                raw.rows, raw.nm
            )
        })?;
    if raw.preds.len() != raw.rows * raw.n || raw.protos.len() != raw.nm * raw.ph * raw.pw {
        return Err("output sizes do not match their shapes".into());
    }
    let at = |r: usize, i: usize| raw.preds[r * raw.n + i];
    let mut cand: Vec<(usize, f32, usize, [f32; 4])> = Vec::new();
    for i in 0..raw.n {
        let best = (0..nc)
            .filter(|c| p.classes.is_empty() || p.classes.contains(c))
            .map(|c| (c, at(4 + c, i)))
            .fold(None, |b: Option<(usize, f32)>, x| match b {
                Some(b) if b.1 >= x.1 => Some(b),
                _ => Some(x),
            });
        if let Some((c, s)) = best
            && s > p.conf
        {
            let (cx, cy, w, h) = (at(0, i), at(1, i), at(2, i), at(3, i));
            let b = [cx - w / 2.0, cy - h / 2.0, cx + w / 2.0, cy + h / 2.0];
            cand.push((i, s, c, b));
        }
    }
    cand.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    let mut keep: Vec<(usize, f32, usize, [f32; 4])> = Vec::new();
    for c in cand {
        if keep.len() >= p.max_det {
            break;
        }
        if keep.iter().all(|k| k.2 != c.2 || iou(&k.3, &c.3) <= p.iou) {
            keep.push(c);
        }
    }
    let (ph, pw) = (raw.ph, raw.pw);
    let (rx, ry) = (
        pw as f32 / raw.input.1 as f32,
        ph as f32 / raw.input.0 as f32,
    );
    Ok(keep
        .into_iter()
        .map(|(i, score, class, bbox)| {
            let mut logits = vec![0f32; ph * pw];
            for k in 0..raw.nm {
                let coef = at(4 + nc + k, i);
                let proto = &raw.protos[k * ph * pw..(k + 1) * ph * pw];
                for (l, v) in logits.iter_mut().zip(proto) {
                    *l += coef * v;
                }
            }
            let (x1, y1, x2, y2) = (bbox[0] * rx, bbox[1] * ry, bbox[2] * rx, bbox[3] * ry);
            let mask = (0..ph * pw)
                .map(|j| {
                    let (c, r) = ((j % pw) as f32, (j / pw) as f32);
                    logits[j] > 0.0 && c >= x1 && c < x2 && r >= y1 && r < y2
                })
                .collect();
            YoloInstance {
                bbox,
                score,
                class,
                mask,
                logits,
            }
        })
        .collect())
}
