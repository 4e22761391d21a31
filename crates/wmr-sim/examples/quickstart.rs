//! Run a built-in scenario with all three controllers and print their metrics: the front door's
//! group (a), "load a scenario and run it" (the crate docs of `wmr_sim`).
//!
//! `cargo run --release -p wmr-sim --example quickstart`

use wmr_sim::{scenario, Prepared, RunOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // A built-in scenario (its TOML text is `scenario::BUILTIN`'s "line"), shortened, with a
    // 5 kg payload the controllers do not know about (robot ≠ model).
    let mut loaded = scenario::builtin("line").ok_or("no built-in line")??;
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
