//! Run a built-in scenario with all three controllers and print their metrics.
//!
//! `cargo run --release -p wmr-sim --example quickstart`

use std::path::PathBuf;
use wmr_sim::runner::{Prepared, RunOptions};
use wmr_sim::scenario;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // A scenario from TOML text: the built-in line, shortened, with a 5 kg payload the
    // controllers do not know about (robot ≠ model).
    let text = scenario::BUILTIN.iter().find(|(n, _)| *n == "line").map(|(_, t)| *t).ok_or("no built-in line")?;
    let mut loaded = scenario::parse(text, "builtin:line", PathBuf::from("."))?;
    loaded.scenario.simulation.duration = 10.0;
    loaded.scenario.robot.platform_mass += 5.0;
    let prepared = Prepared::new(loaded)?;
    for rec in prepared.run_all(&RunOptions::default())? {
        let m = &rec.metrics;
        println!(
            "{:<16} {:<10} RMS {:.4} m, after transient {:.4} m, effort {:.1} N²m²s",
            rec.name,
            rec.status.label(),
            m.pos_rms_m,
            m.pos_rms_after_transient_m.unwrap_or(f64::NAN),
            m.torque_effort_N2m2_s
        );
    }
    Ok(())
}
