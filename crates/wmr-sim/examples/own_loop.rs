//! Your own loop: a run set up in code, without a scenario file, with a `wmr_core` controller
//! and a closure that sees every logged row — the front door's group (b) (the crate docs of
//! `wmr_sim`).
//!
//! `cargo run --release -p wmr-sim --example own_loop`
//!
//! A figure-eight, a 5 kg payload dropped on the robot at t = 5 s and a wheel-torque step over
//! [10 s, 15 s), all unknown to computed torque, which believes the nominal robot. The closure
//! computes the RMS position error and the largest one; the run is then repeated with a speed
//! bound (0.5 m/s) below the reference's speed at the start (0.71 m/s, its top speed), to show
//! how a stopped run reports why.

use std::convert::Infallible;
use wmr_core::control::computed_torque::ComputedTorque;
use wmr_core::control::KinematicLaw;
use wmr_core::reference::FigureEight;
use wmr_sim::prelude::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // At t = 5 s a 5 kg payload, 0.1 m ahead of A, 0.05 kg·m²; over [10 s, 15 s) wheel torques
    // [0.5, −0.5] N·m ([right, left]).
    let mut disturbances = Disturbances::none();
    disturbances.payload(5.0, 5.0, 0.1, 0.05).torque_step([0.5, -0.5], 10.0, 15.0);
    // A = 2 m, Ω = 0.25 rad/s: one lap in about 25 s, top speed about 0.7 m/s.
    let eight = FigureEight { centre: [0.0, 0.0], amplitude: 2.0, frequency: 0.25 };
    let builder = Setup::builder()
        .reference(AnyReference::FigureEight(eight))
        .timing(0.001, 0.002, 25.0) // h = 1 ms, T_c = 2 ms, 25 s
        .initial([0.0, -0.2, 0.6], [0.0, 0.0]) // 0.2 m off, heading 0.6 rad (the reference's is π/4)
        .disturbances(disturbances);

    let law = KinematicLaw::default();
    let unbounded = builder.clone().build()?;
    let bounded = builder.bounds(0.5, 500.0).build()?;
    for (what, setup) in [("computed torque", unbounded), ("with max_speed = 0.5 m/s", bounded)] {
        // The controller knows only the nominal model (`setup.model`: no payload).
        let mut controller = ComputedTorque::new(law, Default::default(), setup.model);
        let (mut sum_sq, mut rows, mut worst) = (0.0, 0u64, (0.0_f64, 0.0));
        let sink = |row: &LogRow| {
            let e = row.error[0].hypot(row.error[1]); // body-frame position error, m
            sum_sq += e * e;
            rows += 1;
            if e > worst.0 {
                worst = (e, row.t);
            }
            Ok::<(), Infallible>(())
        };
        let Ok(summary) = simulate(&setup, &mut controller, LyapunovObserver::new(Some(law.ky)), sink);
        let rms = (sum_sq / rows as f64).sqrt();
        println!("{what}: {rows} rows, RMS position error {rms:.4} m, largest {:.4} m at t = {:.3} s", worst.0, worst.1);
        match &summary.status {
            RunStatus::Completed => println!("  completed, final pose {:.3?}", &summary.final_state.as_slice()[..3]),
            RunStatus::Diverged { t, cause: DivergeCause::Speed { speed, limit }, .. } => {
                println!("  stopped at t = {t} s: |v| = {speed:.4} m/s over the bound {limit} m/s")
            }
            RunStatus::Diverged { t, cause, .. } => println!("  stopped at t = {t} s: {cause}"),
            // `RunStatus` is `#[non_exhaustive]`: a status added later is printed as it says.
            other => println!("  {other}"),
        }
    }
    Ok(())
}
