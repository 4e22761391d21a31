//! Plug your own controller into the simulator: anything that implements
//! `wmr_core::control::Controller` runs in the same loop as the built-in ones (MODEL §8).
//!
//! Here: the Kanayama kinematic law followed by a plain proportional velocity loop through B̄⁻¹
//! (no model of M̄, no feed-forward) — a baseline one might try before computed torque.
//!
//! `cargo run --release -p wmr-sim --example custom_controller`

use std::path::PathBuf;
use wmr_core::control::{Command, ControlInput, ControlOutput, Controller, KinematicLaw};
use wmr_core::nalgebra::Vector2;
use wmr_core::params::RobotParams;
use wmr_sim::run::{simulate, Setup};
use wmr_sim::scenario;

struct ProportionalVelocity {
    law: KinematicLaw,
    /// Velocity-error gains (N·s/m, N·m·s/rad).
    k: Vector2<f64>,
    geometry: RobotParams,
}

impl Controller for ProportionalVelocity {
    fn step(&mut self, input: &ControlInput) -> ControlOutput {
        let kin = self.law.evaluate(&input.pose, input.nu, &input.reference);
        let tau_bar = self.k.component_mul(&(kin.v_c - input.nu));
        ControlOutput { command: Command::torque(self.geometry.b_bar_inv(tau_bar)), kinematic: kin, nn: None }
    }
    fn reset(&mut self) {}
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let text = scenario::BUILTIN.iter().find(|(n, _)| *n == "circle").map(|(_, t)| *t).ok_or("no built-in circle")?;
    let loaded = scenario::parse(text, "builtin:circle", PathBuf::from("."))?;
    let setup = Setup::new(&loaded)?;
    let mut c = ProportionalVelocity { law: KinematicLaw::default(), k: Vector2::new(200.0, 8.0), geometry: loaded.model };
    let mut worst: f64 = 0.0;
    let mut last = 0.0;
    let ky = c.law.ky;
    let summary = simulate(&setup, &mut c, Some(ky), |row| {
        let e = row.error[0].hypot(row.error[1]);
        if row.t > 10.0 {
            worst = worst.max(e);
        }
        last = e;
        Ok::<(), std::convert::Infallible>(())
    })?;
    println!("status {}, worst position error after 10 s {worst:.4} m, final {last:.4} m", summary.status);
    Ok(())
}
