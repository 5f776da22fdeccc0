//! `paper-rp3` and `paper-rp4` simulated to arrival with `Recording::Nothing`: adaptive
//! Dormand–Prince (the default `Settings`) versus the paper's RK4 at h = 0.5.
//!
//! Before timing, each configuration is run once and its outcome, arrival time and gradient
//! evaluations are printed to stderr (`benches/summarize.py` does not need them; `BENCHMARKS.md`
//! quotes them).

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, SamplingMode, criterion_group, criterion_main};
use lbcs::builtin;
use lbcs::simulation::{Integrator, Recording, Settings, simulate};

fn configs() -> [(&'static str, Settings); 2] {
    let adaptive = Settings {
        recording: Recording::Nothing,
        ..Settings::default()
    };
    let rk4 = Settings {
        integrator: Integrator::Rk4 { step: 0.5 },
        ..adaptive
    };
    [("adaptive", adaptive), ("rk4_h0.5", rk4)]
}

fn simulate_bench(c: &mut Criterion) {
    for name in ["paper-rp3", "paper-rp4"] {
        let scenario = builtin(name).expect("a built-in scenario");
        let mut group = c.benchmark_group(format!("simulate/{name}"));
        group.sampling_mode(SamplingMode::Flat);
        for (label, settings) in configs() {
            let run = simulate(&scenario, &settings).expect("valid settings");
            eprintln!(
                "simulate/{name}/{label}: outcome {} at t = {:.9}, gradient evaluations {}, \
                 accepted steps {}, rejected steps {}, value rises {}",
                run.outcome.name(),
                run.outcome.time(),
                run.stats.gradient_evaluations,
                run.stats.accepted_steps,
                run.stats.rejected_steps,
                run.stats.value_rises,
            );
            group.bench_function(label, |b| {
                b.iter(|| black_box(simulate(black_box(&scenario), &settings)))
            });
        }
        group.finish();
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    targets = simulate_bench
}
criterion_main!(benches);
