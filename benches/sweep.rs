//! The overhead of `lbcs::sweep` against a plain loop over `simulate`: the same 4 × 4 target grid
//! of `paper-rp3` (16 runs, a mix of arrivals and trapped runs), both on one thread, so that the
//! difference is the sweep's own work (the pool, the channel, building each point's scenario and
//! its figures) and not parallelism.

use std::hint::black_box;
use std::num::NonZeroUsize;
use std::time::Duration;

use criterion::{Criterion, SamplingMode, criterion_group, criterion_main};
use lbcs::builtin;
use lbcs::simulation::{Settings, simulate};
use lbcs::sweep::{Axis, MAX_POINTS, RunOptions, Sampling, Sweep, Values};

fn grid() -> Sweep {
    let range = |start, stop| Values::Range {
        start,
        stop,
        steps: 4,
        log: false,
    };
    let axes = vec![
        Axis::new("target.a", range(3.0, 6.0)).expect("a valid axis"),
        Axis::new("target.b", range(3.0, 6.0)).expect("a valid axis"),
    ];
    let base = builtin("paper-rp3").expect("a built-in scenario");
    Sweep::new(base, Settings::default(), axes, Sampling::Grid, MAX_POINTS).expect("a valid sweep")
}

fn sweep_bench(c: &mut Criterion) {
    let sweep = grid();
    let scenarios: Vec<_> = (0..sweep.len())
        .filter_map(|i| sweep.scenario(&sweep.point(i)?).ok())
        .collect();
    let mut group = c.benchmark_group("sweep/paper-rp3-4x4");
    group.sampling_mode(SamplingMode::Flat);
    group.bench_function("plain_loop", |b| {
        b.iter(|| {
            for scenario in &scenarios {
                let _ = black_box(simulate(black_box(scenario), sweep.settings()));
            }
        })
    });
    group.bench_function("sweep_one_job", |b| {
        b.iter(|| {
            let options = RunOptions {
                jobs: NonZeroUsize::new(1),
                ..RunOptions::default()
            };
            black_box(sweep.run(options).expect("a pool").count())
        })
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(5));
    targets = sweep_bench
}
criterion_main!(benches);
