//! Runs a scenario's trials in parallel, each with its own seed derived from the run's, so the
//! result is the same for any number of threads.

use crate::rendered::MakeDetector;
use crate::robot::RobotModel;
use crate::scenario::Scenario;
use crate::score::Trial;
use crate::trial::run_trial;
use rayon::prelude::*;
use vinepilot_core::Config;
use vinepilot_hal::fault::SplitMix64;

/// The seed of trial `i` of a run seeded `seed`.
pub fn trial_seed(seed: u64, i: u32) -> u64 {
    let mut g = SplitMix64::new(seed ^ (u64::from(i) << 32) ^ 0x5EED_0F71_21A1);
    g.next_u64()
}

/// The configuration a scenario's trials run with: the method's preset (`Config::paper()` or `Config::robust()`) with the robot's `d`.
pub fn config_for(scenario: &Scenario, base: Config) -> Config {
    let mut c = base;
    c.waypoint.offset_d_m = RobotModel::of(scenario.robot).offset_d_m;
    c
}

/// Runs `trials` trials of `scenario` with `cfg` (see [`config_for`]) on `threads` worker
/// threads (0 = one per core), calling `done` after each. Returns each trial with its seed, in
/// trial order, or the first trial's error.
pub fn run_trials(
    scenario: &Scenario,
    cfg: &Config,
    trials: u32,
    seed: u64,
    threads: usize,
    make: Option<MakeDetector<'_>>,
    done: &(dyn Fn() + Sync),
) -> Result<Vec<(u64, Trial)>, String> {
    cfg.validate().map_err(|e| e.to_string())?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| e.to_string())?;
    pool.install(|| {
        (0..trials)
            .into_par_iter()
            .map(|i| {
                let s = trial_seed(seed, i);
                let t = run_trial(scenario, cfg, s, make);
                done();
                t.map(|t| (s, t))
            })
            .collect()
    })
}
