//! A controller call does not touch the heap: a counting global allocator proves it.
//!
//! The count is per thread, so the test harness's own threads do not disturb it.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use lbcs::{Controller, DynController, builtin};

struct Counting;

thread_local! {
    // `const` initialisation: reading it never allocates, even the first time.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count_one() {
    ALLOCATIONS.with(|count| count.set(count.get() + 1));
}

// SAFETY: forwards to the system allocator unchanged; it only counts calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_one();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_one();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made while running `f`.
fn allocations_in(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.with(Cell::get);
    f();
    ALLOCATIONS.with(Cell::get) - before
}

#[test]
fn a_fixed_n_controller_call_does_not_allocate() {
    let controller = Controller::<4>::new(&builtin("paper-rp4").unwrap()).unwrap();
    let count = allocations_in(|| {
        for k in 0..100 {
            let theta = 0.002 * k as f64;
            let c = controller.control(theta, &[0.7, 0.6, 0.5, 0.4]).unwrap();
            std::hint::black_box(c);
            std::hint::black_box(controller.value(theta, &[0.7, 0.6, 0.5, 0.4]).unwrap());
        }
        // An error is data too, and costs no allocation.
        std::hint::black_box(controller.control(0.0, &[0.0, 0.6, 0.5, 0.4]).unwrap_err());
    });
    assert_eq!(count, 0);
}

#[test]
fn a_batch_of_controller_calls_does_not_allocate() {
    let controller = Controller::<4>::new(&builtin("paper-rp4").unwrap()).unwrap();
    let mut states = [(0.0, [0.7, 0.6, 0.5, 0.4]); 11];
    for (k, state) in states.iter_mut().enumerate() {
        state.0 = 0.01 * k as f64;
    }
    states[5].1[0] = 0.0; // outside the domain: the error is data, and costs no allocation
    let count = allocations_in(|| {
        let mut errors = 0;
        for control in controller.control_batch(&states) {
            errors += usize::from(std::hint::black_box(control).is_err());
        }
        assert_eq!(errors, 1);
    });
    assert_eq!(count, 0);
}

#[test]
fn a_runtime_n_controller_call_does_not_allocate() {
    let controller = DynController::new(&builtin("paper-rp3").unwrap()).unwrap();
    let mut out = controller.output();
    let count = allocations_in(|| {
        for k in 0..100 {
            let theta = 0.002 * k as f64;
            controller
                .control_into(theta, &[0.7, 0.6, 0.5], &mut out)
                .unwrap();
            std::hint::black_box(&out);
        }
    });
    assert_eq!(count, 0);
}

#[test]
fn the_counter_sees_an_allocation() {
    assert!(allocations_in(|| drop(std::hint::black_box(vec![1u8; 64]))) > 0);
}

/// The allocations of a whole run do not grow with its number of steps: every buffer is made
/// before the first step, so an integrator step allocates nothing.
#[test]
fn an_integrator_step_does_not_allocate() {
    use lbcs::simulation::{Integrator, Recording, Settings, simulate};
    let scenario = builtin("paper-rp4").unwrap();
    for integrator in [
        Settings::default().integrator,
        Integrator::Rk4 { step: 0.5 },
    ] {
        let run_with = |max_steps| {
            let settings = Settings {
                integrator,
                max_steps,
                recording: Recording::Nothing,
                ..Settings::default()
            };
            allocations_in(|| {
                let run = simulate(&scenario, &settings).unwrap();
                assert_eq!(run.stats.accepted_steps, max_steps, "{integrator:?}");
                std::hint::black_box(run);
            })
        };
        assert_eq!(run_with(10), run_with(300), "{integrator:?}");
    }
}

#[test]
fn a_fixed_n_hessian_does_not_allocate_generated_or_fallback() {
    let controller = Controller::<4>::new(&builtin("paper-rp4").unwrap()).unwrap();
    let fallback_links = [lbcs::Link {
        r_max: 1.0,
        gamma: 1e-3,
        upsilon: 1e-3,
    }; 20];
    let globals = lbcs::Globals {
        base: 1.0,
        alpha: 0.5,
        a: 8.0,
        b: 3.0,
    };
    let model = lbcs::Model {
        links: &fallback_links,
        globals: &globals,
        obstacles: &[],
        coverage: lbcs::Coverage::Prismatic,
    };
    let fallback = Controller::<20>::from_model(&model, 1e-3, &[2e-4; 20]).unwrap();
    const { assert!(lbcs::kernels::HESSIAN_N_MAX < 20) };
    let count = allocations_in(|| {
        for k in 0..10 {
            let theta = 0.002 * k as f64;
            std::hint::black_box(controller.hessian(theta, &[0.7, 0.6, 0.5, 0.4]).unwrap());
            std::hint::black_box(fallback.hessian(theta, &[0.5; 20]).unwrap());
        }
    });
    assert_eq!(count, 0);
}

/// Above `N_MAX` (the kernels for any `n`): `Controller<N>`, its batch and `DynController`, for an
/// arm of 40 links with obstacles, allocate nothing per call, errors included.
#[test]
fn a_controller_call_above_n_max_does_not_allocate() {
    const N: usize = 40;
    const { assert!(lbcs::N_MAX < N) };
    let links = [lbcs::Link {
        r_max: 1.0,
        gamma: 1e-3,
        upsilon: 1e-3,
    }; N];
    let globals = lbcs::Globals {
        base: 1.0,
        alpha: 0.5,
        a: 8.0,
        b: 3.0,
    };
    let obstacles = [lbcs::Obstacle {
        ox: 3.0,
        oy: -4.0,
        ro: 0.5,
        beta: 1e-2,
    }; 4];
    let model = lbcs::Model {
        links: &links,
        globals: &globals,
        obstacles: &obstacles,
        coverage: lbcs::Coverage::WholeArm,
    };
    let fixed = Controller::<N>::from_model(&model, 1e-3, &[2e-4; N]).unwrap();
    let dynamic = DynController::from_model(&model, 1e-3, &[2e-4; N]).unwrap();
    let mut out = dynamic.output();
    let mut states = [(0.0, [0.5; N]); 5];
    states[3].1[7] = 1.0; // at full extension: outside the domain
    let count = allocations_in(|| {
        for k in 0..50 {
            let theta = 0.002 * k as f64;
            std::hint::black_box(&fixed.control(theta, &[0.5; N]).unwrap());
            std::hint::black_box(fixed.value(theta, &[0.5; N]).unwrap());
            dynamic.control_into(theta, &[0.5; N], &mut out).unwrap();
            std::hint::black_box(&out);
            std::hint::black_box(dynamic.value(theta, &[0.5; N]).unwrap());
        }
        let errors = fixed.control_batch(&states).filter(Result::is_err).count();
        assert_eq!(errors, 1);
    });
    assert_eq!(count, 0);
}
