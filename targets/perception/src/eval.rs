//! `vinepilot seg-eval`: pixel IoU, precision and recall of a segmenter over a folder of
//! `*.jpg` + `*_mask.png` pairs (mask: 0 = background, non-zero = trunk), and instance recall:
//! the share of ground-truth trunks (connected components of at least 20 pixels) with at least
//! half their pixels predicted.

use super::{Rgb, Segmenter, io};
use std::path::{Path, PathBuf};
use vinepilot_core::instance;

/// The figures of one evaluation.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SegScores {
    /// Image pairs evaluated.
    pub images: usize,
    /// Pixel intersection over union.
    pub iou: f64,
    /// Pixel precision.
    pub precision: f64,
    /// Pixel recall.
    pub recall: f64,
    /// Ground-truth trunk instances found.
    pub instance_recall: f64,
    /// Ground-truth trunk instances.
    pub instances: usize,
    /// `*.jpg` files without a `*_mask.png` beside them (not evaluated).
    pub unpaired: usize,
}

/// Checks the pairs in `dir` before any is evaluated: each image and mask a regular, complete
/// file within the limits, of one size (from the headers). Returns the pairs.
pub fn check_dataset(dir: &Path) -> Result<Vec<(PathBuf, PathBuf)>, String> {
    let mut pairs = Vec::new();
    for (f, m) in list(dir)? {
        let Some(m) = m else { continue };
        let a = crate::limits::check_image(&f, "image")?;
        let b = crate::limits::check_image(&m, "mask")?;
        if a != b {
            return Err(format!(
                "{}: mask is {}x{}, image is {}x{}",
                m.display(),
                b.0,
                b.1,
                a.0,
                a.1
            ));
        }
        pairs.push((f, m));
    }
    if pairs.is_empty() {
        return Err(format!(
            "{}: no *.jpg + *_mask.png pairs to evaluate",
            dir.display()
        ));
    }
    Ok(pairs)
}

/// The `*.jpg` files of `dir`, in order, each with its `*_mask.png` if there is one.
fn list(dir: &Path) -> Result<Vec<(PathBuf, Option<PathBuf>)>, String> {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: cannot read the dataset folder ({e})", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "jpg"))
        .collect();
    files.sort();
    Ok(files
        .into_iter()
        .filter_map(|f| {
            let mut name = f.file_stem()?.to_os_string();
            name.push("_mask.png");
            let m = f.with_file_name(name);
            let m = m.exists().then_some(m);
            Some((f, m))
        })
        .collect())
}

/// Evaluates `det` on the pairs in `dir`.
pub fn evaluate(det: &mut dyn Segmenter, dir: &Path) -> Result<SegScores, String> {
    let (mut tp, mut fp, mut fneg) = (0u64, 0u64, 0u64);
    let (mut inst_total, mut inst_found, mut images) = (0usize, 0usize, 0usize);
    let mut unpaired = 0usize;
    for (f, m) in list(dir)? {
        let Some(m) = m else {
            unpaired += 1;
            continue;
        };
        let rgb = io::read_rgb(&f)?;
        let gt = crate::limits::open_image(&m, "mask")?.to_luma8();
        if (gt.width(), gt.height()) != (rgb.width, rgb.height) {
            return Err(format!(
                "{}: mask is {}x{}, image is {}x{}",
                m.display(),
                gt.width(),
                gt.height(),
                rgb.width,
                rgb.height
            ));
        }
        let n = (rgb.width * rgb.height) as usize;
        let mut pred = vec![0u8; n];
        det.segment(
            &Rgb {
                width: rgb.width,
                height: rgb.height,
                data: &rgb.data,
            },
            &mut pred,
        )?;
        let gt = gt.into_raw();
        for (p, g) in pred.iter().zip(&gt) {
            match (*p >= 128, *g > 0) {
                (true, true) => tp += 1,
                (true, false) => fp += 1,
                (false, true) => fneg += 1,
                _ => {}
            }
        }
        let gt_bin: Vec<u8> = gt.iter().map(|&g| u8::from(g > 0) * 255).collect();
        let (mut s, mut l) = (vec![0u16; n], vec![0u8; n]);
        if let Ok(inst) = instance::extract(&gt_bin, rgb.width, rgb.height, 128, 20, &mut s, &mut l)
        {
            for i in &inst.items {
                let hit = l
                    .iter()
                    .zip(&pred)
                    .filter(|(lab, p)| **lab == i.label && **p >= 128)
                    .count();
                inst_total += 1;
                if hit * 2 >= i.area_px as usize {
                    inst_found += 1;
                }
            }
        }
        images += 1;
    }
    if images == 0 {
        return Err(format!(
            "{}: no *.jpg + *_mask.png pairs found",
            dir.display()
        ));
    }
    let r = |a: u64, b: u64| if b == 0 { 0.0 } else { a as f64 / b as f64 };
    Ok(SegScores {
        images,
        iou: r(tp, tp + fp + fneg),
        precision: r(tp, tp + fp),
        recall: r(tp, tp + fneg),
        instance_recall: if inst_total == 0 {
            0.0
        } else {
            inst_found as f64 / inst_total as f64
        },
        instances: inst_total,
        unpaired,
    })
}
