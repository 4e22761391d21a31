//! What runs on the robot: the NN controller in single precision (`f32`, the precision of a
//! Cortex-M4F's FPU), sized for its 10 hidden units, tracking a circle, with no allocation and no
//! OS services — the same code compiles for `thumbv7em-none-eabihf` (the `firmware/` crate runs
//! it in QEMU). On a micro-controller the measurement would come from encoders and the command
//! would go to the motor drivers; here the on-chip model of the robot
//! ([`wmr_core::closed_loop::ClosedLoop`], the rigid robot integrated by RK4) stands in, so the
//! example runs on a desktop. The f64 run of the same loop is printed beside it.
//!
//! `cargo run -p wmr-core --example on_robot`

use wmr_core::closed_loop::ClosedLoop;
use wmr_core::control::nn::{NnController, NnGains, NnWeights};
use wmr_core::control::{Controller, KinematicLaw, TrackingError};
use wmr_core::nalgebra::Vector2;
use wmr_core::params::RobotParams;
use wmr_core::real::Real;
use wmr_core::reference::Circle;
use wmr_core::Pose;

/// The circle of radius 1.5 m at 0.4 m/s, the robot starting 0.2 m outside it, at rest.
fn circle_loop<T: Real>() -> ClosedLoop<T, Circle<T>, NnController<T, 10>> {
    let robot = RobotParams::default();
    let reference =
        Circle { centre: [T::zero(); 2], radius: T::of(1.5), speed: T::of(0.4), start_angle: -T::frac_pi_2(), clockwise: false };
    // Fixed-size controller state: everything lives on the stack (or in a static on the robot).
    let nn = NnController::new(KinematicLaw::default(), NnGains::default(), robot, NnWeights::random(10, 1.0, 7));
    ClosedLoop::new(robot, reference, nn, Pose::new(T::zero(), T::of(-1.7), T::zero()), Vector2::zeros(), T::of(1e-3), 1)
}

fn main() {
    let (mut single, mut double) = (circle_loop::<f32>(), circle_loop::<f64>());
    for k in 0..=20_000u32 {
        if k.is_multiple_of(5000) {
            let input = single.input();
            let e = TrackingError::between(&input.pose, &single.reference_point().pose);
            println!(
                "t = {:5.1} s  f32: e = ({:+.4} m, {:+.4} m, {:+.4} rad), |e| = {:.6} m  f64: |e| = {:.6} m",
                input.t,
                e.x,
                e.y,
                e.theta,
                single.position_error(),
                double.position_error()
            );
        }
        single.tick().expect("the f32 loop stays finite");
        double.tick().expect("the f64 loop stays finite");
    }
    let nn = &single.controller;
    assert!(nn.fault().is_none());
    println!(
        "controller state: {} bytes in f32 ({} in f64; {} for the simulator's NnController<f64, 64>), no heap",
        core::mem::size_of::<NnController<f32, 10>>(),
        core::mem::size_of::<NnController<f64, 10>>(),
        core::mem::size_of::<NnController>()
    );
}
