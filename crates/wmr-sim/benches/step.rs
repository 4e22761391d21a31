//! Micro-benchmarks: one plant RK4 step (ideal actuators, DC motors) and one `step` of each
//! controller. `cargo bench -p wmr-sim --bench step`; throughput is reported in steps/s.
//! (`docs/performance.md` lists the figures and the machine they came from.)

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use nalgebra::Vector2;
use std::hint::black_box;
use std::time::Duration;
use wmr_core::actuator::{Actuator, DcMotor};
use wmr_core::control::{ControlInput, Controller};
use wmr_core::plant::{self, Plant, PlantState};
use wmr_core::reference::Reference;
use wmr_core::Pose;
use wmr_sim::integrate::rk4_step;

fn plant_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("plant_rk4_step");
    g.throughput(Throughput::Elements(1)).measurement_time(Duration::from_secs(3));
    for (name, actuator, input) in
        [("ideal", Actuator::Ideal, Vector2::new(0.8, 0.6)), ("dc_motor", Actuator::Motor(DcMotor::default()), Vector2::new(6.0, 4.0))]
    {
        let p = Plant { robot: Default::default(), actuator };
        let x0: PlantState = plant::state(Pose::new(0.1, -0.2, 0.4), Vector2::new(0.5, 0.1));
        // One step from a typical state (θ = 0.4 rad, v = 0.5 m/s): integrating open loop for
        // millions of iterations would drift to speeds and angles no closed-loop run sees.
        g.bench_function(name, |b| {
            let mut f = |_: f64, s: &PlantState| p.derivative(s, input, Vector2::zeros());
            b.iter(|| black_box(rk4_step(&mut f, black_box(1.0), black_box(&x0), 1e-3)))
        });
    }
    g.finish();
}

fn controller_step(c: &mut Criterion) {
    let text = "name = 'b'\n[[controller]]\nkind = 'kinematic_pd'\n[[controller]]\nkind = 'computed_torque'\n\
                [[controller]]\nkind = 'nn'\nname = 'nn10'\n[[controller]]\nkind = 'nn'\nname = 'nn40'\n[controller.network]\nhidden = 40\n";
    let s = wmr_sim::scenario::parse(text, "bench", ".".into()).unwrap();
    let reference = wmr_sim::build::reference(&s).unwrap();
    let mut g = c.benchmark_group("controller_step");
    g.throughput(Throughput::Elements(1)).measurement_time(Duration::from_secs(3));
    for spec in s.controllers() {
        let ctrl = wmr_sim::build::controller(&s, &spec).unwrap();
        g.bench_function(spec.name(), |b| {
            let mut ctrl = ctrl.clone();
            let mut k = 0u64;
            b.iter(|| {
                let t = (k % 20_000) as f64 * 1e-3;
                if k.is_multiple_of(20_000) {
                    ctrl.reset();
                }
                k += 1;
                let r = reference.eval(t);
                // A robot close to its reference, as in a run after the transient.
                let input = ControlInput {
                    t,
                    dt: 1e-3,
                    pose: Pose::new(r.pose.x - 0.01, r.pose.y + 0.02, r.pose.theta + 0.01),
                    nu: Vector2::new(0.98 * r.v, r.omega + 0.01),
                    reference: r,
                };
                black_box(ctrl.step(black_box(&input)))
            })
        });
    }
    g.finish();
}

criterion_group!(benches, plant_step, controller_step);
criterion_main!(benches);
