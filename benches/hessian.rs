//! The Hessian's cost: `Controller::hessian` (value, gradient and Hessian from the generated
//! Hessian kernel, or from the pose form above `HESSIAN_N_MAX`) against `Controller::control`
//! (value and gradient from the gradient kernel, plus the control law), for
//! n ∈ {1, 3, 8, 16, 17, 40} links and one obstacle.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use lbcs::{Controller, Coverage, Globals, Link, Model, Obstacle};

fn bench_n<const N: usize>(c: &mut Criterion) {
    let links = [Link {
        r_max: 2.0,
        gamma: 1e-3,
        upsilon: 1e-3,
    }; N];
    let globals = Globals {
        base: 1.0,
        alpha: 0.5,
        a: 0.5 * N as f64,
        b: 0.8 * N as f64,
    };
    let obstacles = [Obstacle {
        ox: 0.2 * N as f64 + 1.0,
        oy: 0.1 * N as f64 + 0.8,
        ro: 0.2,
        beta: 1e-2,
    }];
    let model = Model {
        links: &links,
        globals: &globals,
        obstacles: &obstacles,
        coverage: Coverage::Prismatic,
    };
    let controller = Controller::<N>::from_model(&model, 1e-3, &[2e-4; N]).expect("valid");
    let (theta, r) = (0.3, [0.6; N]);
    controller
        .hessian(theta, &r)
        .expect("a state in the domain");

    let mut group = c.benchmark_group(format!("hessian/n{N}"));
    group.bench_function("value_gradient", |b| {
        b.iter(|| {
            let out = controller.control(black_box(theta), black_box(&r));
            black_box(&out);
        })
    });
    group.bench_function("value_gradient_hessian", |b| {
        b.iter(|| {
            let out = controller.hessian(black_box(theta), black_box(&r));
            black_box(&out);
        })
    });
    group.finish();
}

fn hessian(c: &mut Criterion) {
    bench_n::<1>(c);
    bench_n::<3>(c);
    bench_n::<8>(c);
    bench_n::<16>(c);
    bench_n::<17>(c);
    bench_n::<40>(c);
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    targets = hessian
}
criterion_main!(benches);
