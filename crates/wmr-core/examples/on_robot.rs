//! What runs on the robot: one control tick of the NN controller, with no allocation and no OS
//! services — the same code compiles for `thumbv7em-none-eabihf`. On a micro-controller the
//! measurement would come from encoders and the command would go to the motor drivers; here a
//! crude Euler model of the robot stands in, so the example runs on a desktop.
//!
//! `cargo run -p wmr-core --example on_robot`

use wmr_core::control::nn::{NnController, NnGains, NnWeights};
use wmr_core::control::{Command, ControlInput, Controller, KinematicLaw, TrackingError};
use wmr_core::nalgebra::Vector2;
use wmr_core::params::RobotParams;
use wmr_core::reference::{Circle, Reference};
use wmr_core::{dynamics, kinematics, Pose};

fn main() {
    let robot = RobotParams::default();
    let reference = Circle { centre: [0.0, 0.0], radius: 1.5, speed: 0.4, start_angle: -core::f64::consts::FRAC_PI_2, clockwise: false };
    // Fixed-size controller state: everything lives on the stack (or in a static on the robot).
    let mut ctrl: NnController<f64, 10> =
        NnController::new(KinematicLaw::default(), NnGains::default(), robot, NnWeights::random(10, 1.0, 7));
    let dt = 1e-3;
    let (mut pose, mut nu) = (Pose::new(0.0, -1.7, 0.0), Vector2::zeros());
    for k in 0..20_000u32 {
        let t = k as f64 * dt;
        let r = reference.eval(t);
        let Command::Torque(tau) = ctrl.step(&ControlInput { t, dt, pose, nu, reference: r }) else {
            unreachable!("the NN controller commands wheel torques")
        };
        // Stand-in for the motors and the robot (explicit Euler, for the example only).
        let a = dynamics::acceleration(&robot, nu, tau, Vector2::zeros());
        let q = kinematics::pose_rate(pose.theta, nu);
        pose = Pose::new(pose.x + q[0] * dt, pose.y + q[1] * dt, pose.theta + q[2] * dt);
        nu += a * dt;
        if k.is_multiple_of(5000) {
            let e = TrackingError::between(&pose, &r.pose);
            println!("t = {t:5.1} s  e = ({:+.4} m, {:+.4} m, {:+.4} rad)  ‖W‖ = {:.3}", e.x, e.y, e.theta, ctrl.diagnostics().w_norm);
        }
    }
    println!("controller state: {} bytes, no heap", core::mem::size_of::<NnController<f64, 10>>());
}
