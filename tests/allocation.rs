//! A controller call does not touch the heap: a counting global allocator proves it.
//!
//! This file is its own test binary, so the allocator counts nothing but these tests; they run
//! serially under one lock because the count is global.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use lbcs::{Controller, DynController, builtin};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);
static SERIAL: Mutex<()> = Mutex::new(());

// SAFETY: forwards to the system allocator unchanged; it only counts calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made while running `f`.
fn allocations_in(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    f();
    ALLOCATIONS.load(Ordering::SeqCst) - before
}

#[test]
fn a_fixed_n_controller_call_does_not_allocate() {
    let _serial = SERIAL.lock().unwrap_or_else(|poison| poison.into_inner());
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
fn a_runtime_n_controller_call_does_not_allocate() {
    let _serial = SERIAL.lock().unwrap_or_else(|poison| poison.into_inner());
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
    let _serial = SERIAL.lock().unwrap_or_else(|poison| poison.into_inner());
    assert!(allocations_in(|| drop(std::hint::black_box(vec![1u8; 64]))) > 0);
}
