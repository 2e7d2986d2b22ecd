//! Parsers of option values with units, for clap: each rejects what is not a finite number in
//! range, naming the unit.

/// Parses a finite, positive length in metres.
pub fn positive_metres(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        Ok(_) => Err(format!(
            "`{s}` must be a finite length greater than 0 (metres)"
        )),
        Err(e) => Err(format!("`{s}` is not a number: {e}")),
    }
}

/// Parses a finite, positive scale (metres per depth unit).
pub fn positive_scale(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        Ok(_) => Err(format!(
            "`{s}` must be a finite scale greater than 0 (metres per unit)"
        )),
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

/// Parses a finite, non-negative length in metres.
pub fn non_negative_metres(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        Ok(_) => Err(format!(
            "`{s}` must be a finite length of at least 0 (metres)"
        )),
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
        assert_eq!(positive_metres("0.8"), Ok(0.8));
        assert!(positive_metres("0").unwrap_err().contains("metres"));
        assert!(positive_metres("nan").is_err());
        assert!(positive_metres("abc").unwrap_err().contains("not a number"));
        assert_eq!(non_negative_metres("0"), Ok(0.0));
        assert!(non_negative_metres("-0.1").is_err());
        assert!(share("1.5").is_err());
        assert!(
            positive_scale("-1")
                .unwrap_err()
                .contains("metres per unit")
        );
    }
}
