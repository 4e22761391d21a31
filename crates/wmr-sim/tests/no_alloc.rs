//! No heap allocation inside the step loop.
//!
//! A counting global allocator (this test binary only) counts the allocations of one run. Every
//! run allocates a fixed amount when it starts (the disturbance tables, the delay buffer); if
//! anything allocated per tick, a run of 5000 ticks would allocate more than one of 1000 ticks.
//! Checked for the seed's controller kinds (the NN at two widths), open-loop playback and the
//! MPC (wmr-core's active set; with tight bounds too, so that constraints are active), ideal
//! actuators and DC motors, with every kind of disturbance (torque noise, sine, pulses, step,
//! friction, payload, velocity and pose jumps, sensor noise, delay), logged (each row through
//! the streaming metrics, as a sweep does) and unlogged.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use wmr_sim::metrics::MetricsAccumulator;
use wmr_sim::run::{simulate, simulate_unlogged, RunStatus};
use wmr_sim::runner::Prepared;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn count() {
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: forwards every call to the system allocator unchanged; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_during(f: impl FnOnce()) -> u64 {
    let before = ALLOCATIONS.with(Cell::get);
    f();
    ALLOCATIONS.with(Cell::get) - before
}

const DISTURBANCES: &str = "
[[disturbance]]
kind = 'torque_noise'
std = [0.1, 0.1]
bandwidth = 5.0
[[disturbance]]
kind = 'torque_sine'
amplitude = [0.1, -0.1]
frequency = 0.5
[[disturbance]]
kind = 'torque_pulse'
amplitude = [0.3, 0.0]
period = 0.4
width = 0.05
[[disturbance]]
kind = 'torque_step'
amplitude = [0.05, 0.05]
start = 0.2
[[disturbance]]
kind = 'friction'
viscous = 0.01
coulomb = 0.05
[[disturbance]]
kind = 'payload'
time = 0.3
mass = 3.0
offset = 0.1
[[disturbance]]
kind = 'velocity_jump'
time = 0.5
delta = [0.05, 0.1]
[[disturbance]]
kind = 'pose_jump'
time = 0.7
delta = [0.01, -0.01, 0.02]
[[disturbance]]
kind = 'sensor_noise'
pose_std = [0.001, 0.001, 0.002]
velocity_std = [0.002, 0.004]
[[disturbance]]
kind = 'delay'
ticks = 3
";

const CONTROLLERS: &str = "
[[controller]]
kind = 'kinematic_pd'
[[controller]]
kind = 'computed_torque'
[[controller]]
kind = 'nn'
[[controller]]
kind = 'nn'
name = 'nn40'
[controller.network]
hidden = 40
[[controller]]
kind = 'open_loop'
path = 'u.csv'
[[controller]]
kind = 'mpc'
[[controller]]
kind = 'mpc'
name = 'mpc_tight'
[controller.params]
v_max = 0.6
omega_max = 0.8
a_max = 2.0
";

fn prepared(duration: f64, motors: bool, disturbances: bool, dir: &std::path::Path) -> Prepared {
    let text = format!(
        "name = 'a'\n{}{CONTROLLERS}{}\n[simulation]\nduration = {duration}\n[initial]\npose = [0.0, -0.3, 0.3]\n",
        if disturbances { DISTURBANCES } else { "" },
        if motors { "[motors]\n" } else { "" },
    );
    let s = wmr_sim::scenario::parse(&text, "alloc.toml", dir.to_path_buf()).unwrap();
    Prepared::new(s).unwrap()
}

#[test]
fn simulate_allocates_nothing_per_tick() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("wmr-alloc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("u.csv"), "t,left,right\n0.0,0.1,0.2\n0.5,-0.1,0.3\n2.0,0.0,0.0\n").unwrap();
    let mut checked = 0;
    for motors in [false, true] {
        for disturbances in [false, true] {
            let short = prepared(1.0, motors, disturbances, &dir);
            let long = prepared(5.0, motors, disturbances, &dir);
            assert_eq!((short.setup.ticks, long.setup.ticks), (1000, 5000));
            for i in 0..short.controllers.len() {
                let case = format!("{} motors={motors} disturbances={disturbances}", short.controllers[i].0.name());
                let mut counts = Vec::new();
                for p in [&short, &long] {
                    let (spec, ctrl) = &p.controllers[i];
                    let observer = wmr_sim::build::observer(&p.loaded, spec);
                    let settings = p.metrics_settings().with_signals(wmr_core::control::Controller::signals(ctrl));
                    let mut c = ctrl.clone();
                    let mut status = RunStatus::Completed;
                    let mut rows = 0u64;
                    let logged = allocations_during(|| {
                        let mut acc = MetricsAccumulator::new(settings);
                        let s = simulate(&p.setup, &mut c, observer, |row| {
                            acc.push(row);
                            rows += 1;
                            Ok::<(), ()>(())
                        })
                        .unwrap();
                        std::hint::black_box(acc.finish());
                        status = s.status;
                    });
                    assert_eq!(status, RunStatus::Completed, "{case}: the run must complete for the count to mean something");
                    assert_eq!(rows, p.setup.ticks + 1, "{case}");
                    let mut c = ctrl.clone();
                    let unlogged = allocations_during(|| {
                        std::hint::black_box(simulate_unlogged(&p.setup, &mut c));
                    });
                    counts.push((logged, unlogged));
                }
                assert_eq!(
                    counts[0], counts[1],
                    "{case}: allocations (logged, unlogged) grow with the number of ticks: 1000 ticks {:?}, 5000 ticks {:?}",
                    counts[0], counts[1]
                );
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 7 * 4);
    // The counter works: an allocation is seen.
    assert!(allocations_during(|| drop(std::hint::black_box(vec![1u8; 64]))) >= 1);
}
