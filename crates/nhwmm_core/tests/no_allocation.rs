//! The stepping loop allocates nothing after setup: a counting global allocator shows the number
//! of allocations of a run does not grow with its number of steps, recorded or not.

use nhwmm_core::lanes::KernelChoice;
use nhwmm_core::scenario::Scenario;
use nhwmm_core::sim::{Simulation, SingleScenario};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    // per thread: the test harness runs tests on parallel threads
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_of<F: FnOnce()>(f: F) -> usize {
    let before = ALLOCATIONS.with(|c| c.get());
    f();
    ALLOCATIONS.with(|c| c.get()) - before
}

/// 2000 steps of `s` (after a first one, which sizes the per-agent output buffer) allocate
/// nothing; the default kernel is the SIMD lanes where the CPU has them.
fn assert_steps_allocate_nothing(s: Scenario) {
    let mut sim = Simulation::new(s.build().unwrap()).unwrap();
    sim.step().unwrap();
    let n = allocations_of(|| {
        for _ in 0..2000 {
            sim.step().unwrap();
        }
    });
    assert_eq!(n, 0, "{n} allocations in 2000 steps");
}

#[test]
fn stepping_allocates_nothing() {
    for kernel in [KernelChoice::Scalar, KernelChoice::Auto] {
        let mut s = Scenario::formation(6).unwrap();
        s.run.kernel = kernel;
        assert_steps_allocate_nothing(s);
    }
}

#[test]
fn stepping_with_adaptation_noisy_held_sensors_and_torque_limits_allocates_nothing() {
    let mut s = Scenario::paper_case2_adaptive();
    s.sensors.wrist_force_noise = 0.1;
    s.sensors.encoder_noise = 1e-5;
    s.sensors.sample_period = 3.0 * s.run.dt;
    s.motors.torque_limit = Some([3.0; 4]);
    assert_steps_allocate_nothing(s);
}

#[test]
fn stepping_with_derived_base_paths_on_waypoints_allocates_nothing() {
    use nhwmm_core::config::Value;
    let v = Value::table()
        .with("preset", "formation")
        .with("agents", 4.0)
        .with(
            "reference",
            Value::table().with("kind", "waypoints").with(
                "points",
                Value::from(vec![
                    Value::from([0.5, 0.0]),
                    Value::from([1.5, 0.0]),
                    Value::from([1.5, 1.0]),
                ]),
            ),
        );
    let s = Scenario::from_value(&v).unwrap();
    assert_steps_allocate_nothing(s);
}

#[test]
fn single_agent_stepping_allocates_nothing() {
    let mut sim = SingleScenario::default().build().unwrap();
    sim.step().unwrap();
    let n = allocations_of(|| {
        for _ in 0..2000 {
            sim.step().unwrap();
        }
    });
    assert_eq!(n, 0, "{n} allocations in 2000 steps");
}

#[test]
fn recorded_runs_allocate_the_same_for_any_length() {
    let run = |duration: f64, every: usize| {
        let mut s = Scenario::paper_case1();
        s.run.duration = duration;
        s.run.record_every = every;
        let setup = s.build().unwrap();
        let sim = Simulation::new(setup).unwrap();
        allocations_of(move || {
            let o = sim.run().unwrap();
            assert!(o.error.is_none());
        })
    };
    // a record of PREFAULT_MIN_BYTES (1 MB) or more is faulted in by a second thread, spawned
    // once at setup (a few allocations more): compare runs on the same side of that size,
    // below it (case I records 920 B per sample: 0.5 s is 0.46 MB) and above it (20 s is 2.6 MB
    // at record_every = 7)
    for every in [1, 7] {
        for (short_s, long_s) in [(0.02, 0.5), (20.0, 40.0)] {
            let short = run(short_s, every);
            let long = run(long_s, every);
            assert_eq!(
                short, long,
                "record_every {every}: {short} allocations for {short_s} s, {long} for {long_s} s"
            );
        }
    }
}

#[test]
fn stepping_with_obstacles_and_avoidance_allocates_nothing() {
    use nhwmm_core::math::Vec2;
    use nhwmm_core::obstacles::Obstacle;
    // formation(6) with a fixed wall it meets and a disc moving through it: the proximity
    // readings and the barrier's program are filled in fixed-size buffers
    let mut s = Scenario::formation(6).unwrap();
    let mut wall = Obstacle::polygon(vec![
        Vec2::new(1.0, 1.0),
        Vec2::new(2.0, 1.0),
        Vec2::new(2.0, 1.5),
        Vec2::new(1.0, 1.5),
    ]);
    wall.validate("wall").unwrap();
    s.obstacles = vec![
        wall,
        Obstacle::circle(Vec2::new(2.5, -1.4), 0.1).moving(Vec2::new(-0.2, 0.0)),
    ];
    s.avoidance.enabled = true;
    let mut sim = Simulation::new(s.build().unwrap()).unwrap();
    sim.step().unwrap();
    let n = allocations_of(|| {
        for _ in 0..2000 {
            sim.step().unwrap();
        }
    });
    assert_eq!(n, 0, "{n} allocations in 2000 steps");
    assert!(sim
        .outputs()
        .iter()
        .any(|o| o.avoidance.min_barrier.is_finite()));
}

#[test]
fn batches_allocate_the_same_for_any_length() {
    use nhwmm_core::sim::simulate_batch;
    use std::sync::atomic::{AtomicBool, AtomicUsize};
    // the paper's two cases side by side in the lanes: what a batch allocates is its setup
    // (runs, records, the batch plant), whatever its length
    let run = |duration: f64| {
        let mut a = Scenario::paper_case1();
        a.run.duration = duration;
        let mut b = Scenario::paper_case2();
        b.run.duration = duration;
        let kernel = KernelChoice::Auto.resolve(4).unwrap();
        allocations_of(|| {
            let out = simulate_batch(
                &[&a, &b],
                kernel,
                &AtomicBool::new(false),
                &AtomicUsize::new(0),
            )
            .unwrap();
            assert!(out.iter().all(|(_, o)| o.as_ref().unwrap().error.is_none()));
        })
    };
    let (short, long) = (run(0.02), run(0.5));
    assert_eq!(
        short, long,
        "{short} allocations for 0.02 s, {long} for 0.5 s"
    );
}
