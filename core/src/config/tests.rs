//! The presets and the field checks.
use super::*;

#[test]
fn presets_are_valid_and_differ_in_method() {
    assert_eq!(Config::paper().validate(), Ok(()));
    assert_eq!(Config::robust().validate(), Ok(()));
    assert_eq!(Config::default(), Config::robust());
    let p = Config::paper();
    assert_eq!(p.depth.method, Method::Paper);
    assert_eq!(p.cluster.method, Method::Paper);
    assert_eq!(p.row.method, Method::Paper);
    assert_eq!(p.depth.n_pixels, 2, "paper: nPixels = 2");
    assert_eq!(p.cluster.confirm_hits, 2, "paper: confirmed after > 2 hits");
}

#[test]
fn bad_values_name_their_field() {
    let mut c = Config::robust();
    c.cluster.gate_radius_m = -1.0;
    assert_eq!(c.validate().unwrap_err().field, "cluster.gate_radius_m");
    c = Config::robust();
    c.row.epsilon_m2 = f32::NAN;
    assert_eq!(c.validate().unwrap_err().field, "row.epsilon_m2");
    c = Config::robust();
    c.depth.range.max_m = 0.1;
    assert_eq!(c.validate().unwrap_err().field, "depth.range.max_m");
    c = Config::robust();
    c.depth.n_pixels = 0;
    assert_eq!(c.validate().unwrap_err().field, "depth.n_pixels");
    c = Config::robust();
    c.row.min_trunks = 1;
    assert_eq!(c.validate().unwrap_err().field, "row.min_trunks");
    c = Config::robust();
    c.waypoint.offset_d_m = 0.0;
    assert_eq!(c.validate().unwrap_err().field, "waypoint.offset_d_m");
}

#[test]
fn depth_range_rejects_invalid_returns() {
    let r = Config::robust().depth.range;
    assert!(r.accepts(1.0));
    assert!(!r.accepts(0.0) && !r.accepts(f32::NAN) && !r.accepts(0.1) && !r.accepts(20.0));
    let p = Config::paper().depth.range;
    assert!(p.accepts(1e-3) && p.accepts(1e6) && !p.accepts(0.0) && !p.accepts(f32::INFINITY));
}
