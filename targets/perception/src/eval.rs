//! `vinepilot seg-eval`: a segmenter against a folder of `*.jpg` images and their masks, read
//! through [`Classes`] (vinepilot's trunk and post masks, or colour-coded masks and a class
//! map). Per class: trunk IoU, precision and recall; the share of post pixels called trunk;
//! the post class's IoU (segmenters with one); instance recall: the share of ground-truth
//! trunks (connected components of at least 20 pixels) with at least half their pixels
//! predicted. Pixels labelled `ignore` are not scored.

use super::classes::{Classes, Label};
use super::{Rgb, Segmenter, io};
use std::path::{Path, PathBuf};
use vinepilot_core::instance;

/// The figures of one evaluation.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SegScores {
    /// Image pairs evaluated.
    pub images: usize,
    /// Trunk pixel intersection over union.
    pub iou: f64,
    /// Trunk pixel precision: the share of pixels called trunk that are trunk.
    pub precision: f64,
    /// Trunk pixel recall.
    pub recall: f64,
    /// Ground-truth post pixels.
    pub post_px: u64,
    /// The share of ground-truth post pixels called trunk (`None` without post pixels).
    pub post_as_trunk: Option<f64>,
    /// The post class's pixel IoU (`None` without post pixels, or for a segmenter without a
    /// post class).
    pub post_iou: Option<f64>,
    /// Ground-truth trunk instances found.
    pub instance_recall: f64,
    /// Ground-truth trunk instances.
    pub instances: usize,
    /// `*.jpg` files without a mask beside them (not evaluated).
    pub unpaired: usize,
}

/// Checks the pairs in `dir` before any is evaluated: each image and mask a regular, complete
/// file within the limits, of one size (from the headers), every mask readable through
/// `classes` (with a class map: every colour known). Returns the pairs.
pub fn check_dataset(dir: &Path, classes: &Classes) -> Result<Vec<(PathBuf, PathBuf)>, String> {
    let mut pairs = Vec::new();
    for (f, m) in list(dir, classes)? {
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
        classes.labels(&m, a.0, a.1)?;
        pairs.push((f, m));
    }
    if pairs.is_empty() {
        return Err(format!(
            "{}: no *.jpg + {} pairs to evaluate",
            dir.display(),
            classes.mask_name("*")
        ));
    }
    Ok(pairs)
}

/// The JPEG files of `dir` (`.jpg` or `.jpeg`, any case), in order, each with its mask if
/// there is one. An entry of the folder that cannot be read is an error, not a skip.
fn list(dir: &Path, classes: &Classes) -> Result<Vec<(PathBuf, Option<PathBuf>)>, String> {
    let cannot =
        |e: std::io::Error| format!("{}: cannot read the dataset folder ({e})", dir.display());
    let mut files = Vec::new();
    for e in std::fs::read_dir(dir).map_err(cannot)? {
        let p = e.map_err(cannot)?.path();
        let jpeg = p
            .extension()
            .and_then(|x| x.to_str())
            .is_some_and(|x| x.eq_ignore_ascii_case("jpg") || x.eq_ignore_ascii_case("jpeg"));
        if jpeg {
            files.push(p);
        }
    }
    files.sort();
    Ok(files
        .into_iter()
        .filter_map(|f| {
            let mut name = f.file_stem()?.to_os_string();
            name.push(classes.mask_suffix());
            let m = f.with_file_name(name);
            let m = m.exists().then_some(m);
            Some((f, m))
        })
        .collect())
}

/// Evaluates `det` on the pairs in `dir`, masks read through `classes`.
pub fn evaluate(
    det: &mut dyn Segmenter,
    dir: &Path,
    classes: &Classes,
) -> Result<SegScores, String> {
    let (mut tp, mut fp, mut fneg) = (0u64, 0u64, 0u64);
    let (mut post_px, mut post_trunk) = (0u64, 0u64);
    let (mut ptp, mut pfp, mut pfn) = (0u64, 0u64, 0u64);
    let (mut inst_total, mut inst_found, mut images) = (0usize, 0usize, 0usize);
    let mut unpaired = 0usize;
    for (f, m) in list(dir, classes)? {
        let Some(m) = m else {
            unpaired += 1;
            continue;
        };
        let rgb = io::read_rgb(&f)?;
        let gt = classes.labels(&m, rgb.width, rgb.height)?;
        let n = (rgb.width * rgb.height) as usize;
        let (mut pred, mut pred_post) = (vec![0u8; n], vec![0u8; n]);
        det.segment_classes(
            &Rgb {
                width: rgb.width,
                height: rgb.height,
                data: &rgb.data,
            },
            &mut pred,
            &mut pred_post,
        )?;
        for ((p, q), g) in pred.iter().zip(&pred_post).zip(&gt) {
            let (trunk, post) = (*p >= 128, *q >= 128 && *p < 128);
            match (trunk, *g) {
                (_, Label::Ignore) => continue,
                (true, Label::Trunk) => tp += 1,
                (true, _) => fp += 1,
                (false, Label::Trunk) => fneg += 1,
                _ => {}
            }
            match (post, *g) {
                (true, Label::Post) => ptp += 1,
                (true, _) => pfp += 1,
                (false, Label::Post) => pfn += 1,
                _ => {}
            }
            if *g == Label::Post {
                post_px += 1;
                post_trunk += u64::from(trunk);
            }
        }
        let gt_bin: Vec<u8> = gt
            .iter()
            .map(|&g| u8::from(g == Label::Trunk) * 255)
            .collect();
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
            "{}: no *.jpg + {} pairs found",
            dir.display(),
            classes.mask_name("*")
        ));
    }
    let r = |a: u64, b: u64| if b == 0 { 0.0 } else { a as f64 / b as f64 };
    Ok(SegScores {
        images,
        iou: r(tp, tp + fp + fneg),
        precision: r(tp, tp + fp),
        recall: r(tp, tp + fneg),
        post_px,
        post_as_trunk: (post_px > 0).then(|| r(post_trunk, post_px)),
        post_iou: (post_px > 0 && det.has_post_class()).then(|| r(ptp, ptp + pfp + pfn)),
        instance_recall: if inst_total == 0 {
            0.0
        } else {
            inst_found as f64 / inst_total as f64
        },
        instances: inst_total,
        unpaired,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Trunk scores on columns 0–3, post scores on columns 4–7 of rows 0–3.
    struct Fixed;
    impl Segmenter for Fixed {
        fn name(&self) -> &'static str {
            "fixed"
        }
        fn has_post_class(&self) -> bool {
            true
        }
        fn segment(&mut self, rgb: &Rgb<'_>, out: &mut [u8]) -> Result<(), String> {
            let mut post = vec![0; out.len()];
            self.segment_classes(rgb, out, &mut post)
        }
        fn segment_classes(
            &mut self,
            rgb: &Rgb<'_>,
            trunk: &mut [u8],
            post: &mut [u8],
        ) -> Result<(), String> {
            for (i, (t, p)) in trunk.iter_mut().zip(post.iter_mut()).enumerate() {
                let (x, y) = (i as u32 % rgb.width, i as u32 / rgb.width);
                *t = if x < 4 { 255 } else { 0 };
                *p = if x >= 4 && y < 4 { 255 } else { 0 };
            }
            Ok(())
        }
    }

    #[test]
    fn per_class_figures_from_a_colour_coded_mask() {
        let d = std::env::temp_dir().join(format!("vinepilot-eval-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        image::RgbImage::from_pixel(8, 8, image::Rgb([90, 80, 70]))
            .save(d.join("a.jpg"))
            .unwrap();
        // Trunk on columns 0–2, post on columns 3–7 of rows 0–3, background below, and
        // pixel (0, 0) not labelled.
        let mask = image::RgbImage::from_fn(8, 8, |x, y| {
            image::Rgb(match (x, y) {
                (0, 0) => [255, 255, 255],
                (0..3, _) => [0x78, 0x3c, 0x14],
                (_, 0..4) => [128, 128, 128],
                _ => [0, 255, 0],
            })
        });
        mask.save(d.join("a_label.png")).unwrap();
        let classes = Classes::from_toml(
            "mask_suffix = \"_label.png\"\n[colours]\n\"#783c14\" = \"trunk\"\n\"#808080\" = \"post\"\n\"#00ff00\" = \"background\"\n\"#ffffff\" = \"ignore\"\n",
        )
        .unwrap();
        assert_eq!(check_dataset(&d, &classes).unwrap().len(), 1);
        let s = evaluate(&mut Fixed, &d, &classes).unwrap();
        // Trunk: 23 right (24 less the ignored pixel), 8 wrong (column 3), none missed.
        assert!((s.iou - 23.0 / 31.0).abs() < 1e-12, "{s:?}");
        assert!((s.recall - 1.0).abs() < 1e-12);
        // Posts: 20 pixels, the 4 of column 3 called trunk; the post class finds the other 16.
        assert_eq!(s.post_px, 20);
        assert_eq!(s.post_as_trunk, Some(0.2));
        assert_eq!(s.post_iou, Some(0.8));
        // A colour the map does not list is refused, naming the pixel.
        let strict = Classes::from_toml(
            "mask_suffix = \"_label.png\"\n[colours]\n\"#783c14\" = \"trunk\"\n",
        )
        .unwrap();
        let e = check_dataset(&d, &strict).unwrap_err();
        assert!(e.contains("pixel (0, 0) has colour #ffffff"), "{e}");
        // A camera's upper-case `.JPG` (or `.jpeg`) is read too, never skipped.
        std::fs::copy(d.join("a.jpg"), d.join("b.JPG")).unwrap();
        std::fs::copy(d.join("a_label.png"), d.join("b_label.png")).unwrap();
        assert_eq!(check_dataset(&d, &classes).unwrap().len(), 2);
        std::fs::remove_dir_all(&d).unwrap();
    }
}
