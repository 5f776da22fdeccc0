//! One full controller call (L, ∂L, ω, v, L̇) for the paper's scenarios: `paper-rp3` (n = 3, one
//! obstacle) and `paper-rp4` (n = 4, two obstacles), at their initial states, through the
//! fixed-`n` `Controller<N>` and the runtime-`n` `DynController` (into a reused `DynControl`).

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use lbcs::{Controller, DynController, builtin};

fn bench_scenario<const N: usize>(c: &mut Criterion, name: &str) {
    let scenario = builtin(name).expect("a built-in scenario");
    let theta = scenario.initial.theta;
    let r: [f64; N] = scenario.initial.r.clone().try_into().expect("N links");
    let fixed = Controller::<N>::new(&scenario).expect("a valid scenario");
    let dynamic = DynController::new(&scenario).expect("a valid scenario");
    let mut out = dynamic.output();

    let mut group = c.benchmark_group(format!("controller/{name}"));
    group.bench_function("fixed", |b| {
        b.iter(|| black_box(fixed.control(black_box(theta), black_box(&r))))
    });
    group.bench_function("dyn", |b| {
        b.iter(|| {
            black_box(dynamic.control_into(black_box(theta), black_box(&r), &mut out)).ok();
            black_box(&out);
        })
    });
    group.finish();
}

fn controller(c: &mut Criterion) {
    bench_scenario::<3>(c, "paper-rp3");
    bench_scenario::<4>(c, "paper-rp4");
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    targets = controller
}
criterion_main!(benches);
