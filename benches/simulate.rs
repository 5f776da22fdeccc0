//! `paper-rp3` and `paper-rp4` simulated to arrival with `Recording::Nothing`: adaptive
//! Dormand–Prince (the default `Settings`) versus the paper's RK4 at h = 0.5; and a few steps of
//! arms of many links, whose cost per step must grow linearly in `n`.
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

/// `paper-rp3` with its travel split over `n` links, three steps: the run's cost per step with
/// an obstacle, which the physical audit keeps linear in `n` (8000 links cost about 8× 1000).
fn many_links_bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("simulate/many_links");
    group.sampling_mode(SamplingMode::Flat);
    let settings = Settings {
        t_final: 1.0,
        max_steps: 3,
        recording: Recording::Nothing,
        ..Settings::default()
    };
    for n in [1000, 8000] {
        let mut scenario = builtin("paper-rp3").expect("a built-in scenario");
        let (travel, start) = (
            scenario.arm.r_max.iter().sum::<f64>(),
            scenario.initial.r.iter().sum::<f64>(),
        );
        scenario.arm.r_max = vec![travel / n as f64; n];
        scenario.initial.r = vec![start / n as f64; n];
        let gains = &mut scenario.gains;
        for gain in [&mut gains.gamma, &mut gains.upsilon, &mut gains.phi] {
            *gain = vec![gain[0]; n];
        }
        group.bench_function(n.to_string(), |b| {
            b.iter(|| black_box(simulate(black_box(&scenario), &settings)))
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    targets = simulate_bench, many_links_bench
}
criterion_main!(benches);
