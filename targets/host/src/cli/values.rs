//! Parsers of option values with units, for clap: each rejects what is not a finite number in
//! range, naming the unit.

/// Parses a depth scale, 1e-6 to 10 metres per depth unit (0.001 for millimetres).
pub fn positive_scale(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if (1e-6..=10.0).contains(&v) => Ok(v),
        Ok(_) => Err(format!(
            "`{s}` must be a scale from 1e-6 to 10 (metres per unit)"
        )),
        Err(e) => Err(format!("`{s}` is not a number: {e}")),
    }
}

/// Parses a finite number within `lo..=hi`; the error names the `unit`.
pub fn number_in(s: &str, lo: f64, hi: f64, unit: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if (lo..=hi).contains(&v) => Ok(v),
        Ok(_) => Err(format!("`{s}` must be from {lo} to {hi} {unit}")),
        Err(e) => Err(format!("`{s}` is not a number: {e}")),
    }
}

/// Parses a length in metres within `lo..=hi` (finite).
pub fn metres_in(s: &str, lo: f32, hi: f32) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if (lo..=hi).contains(&v) => Ok(v),
        Ok(_) => Err(format!("`{s}` must be a length from {lo} to {hi} metres")),
        Err(e) => Err(format!("`{s}` is not a number: {e}")),
    }
}

/// Narrowest and widest working resolution of the ONNX trunk model (`--working-px`), pixels on
/// the frame's longer side.
pub const WORKING_PX: (u32, u32) = (64, 1024);

/// Parses a working resolution: pixels on the longer side, a multiple of 16 (a backbone cut
/// at stride 16 needs it) within [`WORKING_PX`].
pub fn working_px(s: &str) -> Result<u32, String> {
    let (lo, hi) = WORKING_PX;
    match s.parse::<u32>() {
        Ok(v) if (lo..=hi).contains(&v) && v % 16 == 0 => Ok(v),
        Ok(_) => Err(format!(
            "`{s}` must be a multiple of 16 from {lo} to {hi} pixels"
        )),
        Err(e) => Err(format!("`{s}` is not a whole number of pixels: {e}")),
    }
}

/// Parses a share in 0–1 as f32.
pub fn share_f32(s: &str) -> Result<f32, String> {
    share(s).map(|v| v as f32)
}

/// Parses a share in 0–1.
pub fn share(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if (0.0..=1.0).contains(&v) => Ok(v),
        Ok(_) => Err(format!("`{s}` must be a share from 0 to 1")),
        Err(e) => Err(format!("`{s}` is not a number: {e}")),
    }
}

/// Which algorithm variants to run: the method (`vinepilot_core::config::Method`).
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum Method {
    /// The paper's algorithms as written (Algorithm 1, Algorithm 2, eq. (2)).
    Paper,
    /// vinepilot's improved variants (nearest-trunk clustering, mask-median depth, TLS row).
    Robust,
}

impl Method {
    /// The core configuration of the variants.
    pub fn config(self) -> vinepilot_core::Config {
        match self {
            Method::Paper => vinepilot_core::Config::paper(),
            Method::Robust => vinepilot_core::Config::robust(),
        }
    }

    /// `paper` or `robust`.
    pub fn name(self) -> &'static str {
        match self {
            Method::Paper => "paper",
            Method::Robust => "robust",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn working_resolutions_are_multiples_of_16_in_range() {
        assert_eq!(working_px("192"), Ok(192));
        assert_eq!(working_px("64"), Ok(64));
        for bad in ["100", "48", "2048", "-16", "x"] {
            assert!(working_px(bad).is_err(), "{bad}");
        }
        assert!(working_px("100").unwrap_err().contains("multiple of 16"));
    }

    #[test]
    fn lengths_are_validated_with_units_in_the_message() {
        assert_eq!(metres_in("0.8", 0.1, 10.0), Ok(0.8));
        assert!(metres_in("0", 0.1, 10.0).unwrap_err().contains("metres"));
        assert!(metres_in("nan", 0.0, 1.0).is_err());
        assert!(metres_in("inf", 0.0, 1.0).is_err());
        assert!(
            metres_in("abc", 0.0, 1.0)
                .unwrap_err()
                .contains("not a number")
        );
        assert_eq!(metres_in("0", 0.0, 1.0), Ok(0.0));
        assert!(metres_in("-0.1", 0.0, 1.0).is_err());
        assert!(positive_scale("1e30").is_err() && positive_scale("0.001").is_ok());
        assert!(share("1.5").is_err());
        assert!(
            positive_scale("-1")
                .unwrap_err()
                .contains("metres per unit")
        );
    }
}
