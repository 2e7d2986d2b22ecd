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

/// Parses a length in metres within `lo..=hi` (finite).
pub fn metres_in(s: &str, lo: f32, hi: f32) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if (lo..=hi).contains(&v) => Ok(v),
        Ok(_) => Err(format!("`{s}` must be a length from {lo} to {hi} metres")),
        Err(e) => Err(format!("`{s}` is not a number: {e}")),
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
