//! The lab's detector: red balls by colour (the paper's Aliengo and HyQReal lab tests used red
//! balls for vines). A pixel scores by how well its HSV colour fits the configured band.

use super::{Rgb, Segmenter};

/// HSV thresholds of a colour segmenter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ColourSegmenter {
    /// Hue centre, degrees (0 = red).
    pub hue_deg: f32,
    /// Largest hue distance from the centre, degrees.
    pub hue_tol_deg: f32,
    /// Smallest saturation, 0–1.
    pub min_saturation: f32,
    /// Smallest value (brightness), 0–1.
    pub min_value: f32,
}

impl Default for ColourSegmenter {
    /// Red: hue 0 ± 20°, saturation ≥ 0.5, value ≥ 0.25.
    fn default() -> Self {
        Self {
            hue_deg: 0.0,
            hue_tol_deg: 20.0,
            min_saturation: 0.5,
            min_value: 0.25,
        }
    }
}

/// Hue (degrees), saturation and value (0–1) of an RGB pixel.
pub fn hsv(r: u8, g: u8, b: u8) -> (f32, f32, f32) {
    let (r, g, b) = (r as f32 / 255.0, g as f32 / 255.0, b as f32 / 255.0);
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let d = max - min;
    let h = if d <= 0.0 {
        0.0
    } else if max == r {
        60.0 * (((g - b) / d).rem_euclid(6.0))
    } else if max == g {
        60.0 * ((b - r) / d + 2.0)
    } else {
        60.0 * ((r - g) / d + 4.0)
    };
    let s = if max <= 0.0 { 0.0 } else { d / max };
    (h, s, max)
}

impl Segmenter for ColourSegmenter {
    fn name(&self) -> &'static str {
        "colour"
    }
    fn segment(&mut self, rgb: &Rgb<'_>, out: &mut [u8]) -> Result<(), String> {
        let n = (rgb.width * rgb.height) as usize;
        if rgb.data.len() != n * 3 || out.len() != n {
            return Err(format!(
                "RGB buffer is {} bytes, expected width*height*3 = {}",
                rgb.data.len(),
                n * 3
            ));
        }
        for (px, o) in rgb.data.chunks_exact(3).zip(out.iter_mut()) {
            let (h, s, v) = hsv(px[0], px[1], px[2]);
            let dh = (h - self.hue_deg).rem_euclid(360.0);
            let dh = dh.min(360.0 - dh);
            *o = if dh <= self.hue_tol_deg && s >= self.min_saturation && v >= self.min_value {
                // Full score at the band's centre, half at its edge.
                (255.0 * (1.0 - 0.5 * dh / self.hue_tol_deg.max(1e-3))) as u8
            } else {
                0
            };
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hsv_of_primaries() {
        assert_eq!(hsv(255, 0, 0), (0.0, 1.0, 1.0));
        let (h, s, v) = hsv(0, 255, 0);
        assert!((h - 120.0).abs() < 1e-4 && s == 1.0 && v == 1.0);
        assert_eq!(hsv(128, 128, 128).1, 0.0);
        let (h, _, _) = hsv(255, 0, 40);
        assert!(h > 340.0, "{h}");
    }

    #[test]
    fn red_scores_and_green_does_not() {
        let data = [230, 20, 20, 20, 200, 20, 255, 0, 60, 90, 15, 15];
        let rgb = Rgb {
            width: 4,
            height: 1,
            data: &data,
        };
        let mut out = [0u8; 4];
        ColourSegmenter::default().segment(&rgb, &mut out).unwrap();
        assert!(out[0] > 200, "{out:?}");
        assert_eq!(out[1], 0);
        assert!(out[2] > 128, "magenta-red is within 20 degrees: {out:?}");
        assert!(out[3] > 128, "dark red: {out:?}");
        let mut short = [0u8; 3];
        assert!(
            ColourSegmenter::default()
                .segment(&rgb, &mut short)
                .is_err()
        );
    }
}
