//! The `render` detector never drops a failure silently: a frame its trunk detector fails on
//! gives no observation, and the trial counts it and says why in its reasons.

use vinepilot_core::Config;
use vinepilot_core::camera::Intrinsics;
use vinepilot_core::config::DepthConfig;
use vinepilot_core::depth::DepthImage;
use vinepilot_sim::run::{config_for, trial_seed};
use vinepilot_sim::run_trial;
use vinepilot_sim::scenario::Scenario;
use vinepilot_vision::{Detections, Rgb, TrunkDetector};

/// A trunk detector that fails on every frame.
struct Broken;

impl TrunkDetector for Broken {
    fn name(&self) -> &'static str {
        "broken"
    }
    fn detect(
        &mut self,
        _: &Rgb<'_>,
        _: &DepthImage<'_>,
        _: &Intrinsics,
        _: &DepthConfig,
    ) -> Result<Detections, String> {
        Err("no model loaded".into())
    }
}

fn broken() -> Result<Box<dyn TrunkDetector>, String> {
    Ok(Box::new(Broken))
}

#[test]
fn every_failed_frame_is_counted_and_the_reason_reported() {
    let text = vinepilot_sim::scenario::BUILT_IN
        .iter()
        .find(|(n, _)| *n == "field-row-rendered")
        .map(|(_, t)| *t)
        .expect("field-row-rendered is built in");
    // Three seconds: a few frames are enough.
    let text = text.replace("schema = 1", "schema = 1\nmax_time_s = 3");
    let s = Scenario::parse(&text, "short.toml").unwrap_or_else(|e| panic!("{e}"));
    let cfg = config_for(&s, Config::robust());
    let t = run_trial(&s, &cfg, trial_seed(s.seed, 0), Some(&broken)).unwrap();
    let stats = t.render.expect("a render trial has render stats");
    assert!(stats.frames > 5, "{stats:?}");
    assert_eq!(stats.failed, stats.frames, "{stats:?}");
    assert!(t.observations.is_empty());
    let said: Vec<&String> = t
        .reasons
        .iter()
        .filter(|r| r.contains("the detector failed: no model loaded"))
        .collect();
    assert_eq!(said.len(), 1, "{:?}", t.reasons);
    assert!(
        said[0].starts_with(&format!("{} rendered frames", stats.frames)),
        "{}",
        said[0]
    );
}
