//! Simulator throughput: one `field-row` trial (20 target vines, oracle detector) on one
//! thread. Vines per second = 20 / the median time; recorded in `docs/performance.md`.
#![allow(missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use vinepilot_core::Config;
use vinepilot_sim::run::config_for;
use vinepilot_sim::run_trial;
use vinepilot_sim::scenario::Scenario;

fn field_row(c: &mut Criterion) {
    let s = Scenario::load("field-row").unwrap();
    let cfg = config_for(&s, Config::robust());
    let mut seed = 0u64;
    c.bench_function("sim_field_row_trial_20_vines", |b| {
        b.iter(|| {
            seed += 1;
            black_box(run_trial(&s, &cfg, seed, None).unwrap().vines.len())
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = field_row
}
criterion_main!(benches);
