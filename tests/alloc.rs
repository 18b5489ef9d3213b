//! The core does not leak: a batch stepped for hundreds of strides, with episodes ending and resetting,
//! holds the same live heap after its warm-up whatever the number of strides (counted by a global
//! allocator of this test binary).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicI64, Ordering::Relaxed};

use _rhex::batch::Batch;
use _rhex::params::{preset, Config, Gait};
use _rhex::task::{Range, TaskSpec};

struct Counting;
static LIVE: AtomicI64 = AtomicI64::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        LIVE.fetch_add(layout.size() as i64, Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.fetch_sub(layout.size() as i64, Relaxed);
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn live_heap_stays_flat_over_strides_and_resets() {
    let mut task = TaskSpec { max_strides: 40, ..Default::default() };
    task.perturbation.probability = 0.3;
    task.domain.c = Some(Range(10.0, 25.0));
    task.domain.clock_jitter = Some(Range(0.0, 0.02));
    let n = 16;
    let seeds: Vec<u64> = (0..n as u64).collect();
    let mut batch = Batch::new(n, Config::default(), task, &seeds, 2).unwrap();
    let gaits: Vec<Gait> = (0..n).map(|i| preset(["jogging", "running"][i % 2]).unwrap().gait).collect();
    let mut live = Vec::new();
    for stride in 0..600 {
        let out = batch.step(&gaits, None);
        let ended: Vec<bool> = out.iter().map(|r| r.terminated || r.truncated).collect();
        drop(out);
        if ended.iter().any(|e| *e) {
            batch.reset(None, Some(&ended)).unwrap();
        }
        if stride % 100 == 99 {
            live.push(LIVE.load(Relaxed));
        }
    }
    // After the first 100 strides (thread pool and buffers warmed up) the live heap is constant.
    let warm = live[1];
    assert!(live[1..].iter().all(|&b| (b - warm).abs() <= 4096), "live heap grows: {live:?}");
}
