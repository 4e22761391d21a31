//! The MPC's two QP solvers on the same QPs: every QP of the three study scenarios as written
//! (`study_line`, `study_eight`, `study_disturbed`; one run each, the MPC with its defaults, a
//! QP every tick: 150 000 QPs), each solved by wmr-core's active set (applied) and by clarabel
//! (compared), both timed on the same core, one after the other. Prints the per-solve times,
//! the iteration counts and the agreement, as docs/performance.md's table.
//!
//! ```text
//! taskset -c 0 cargo run --release -p wmr-sim --example mpc_solvers
//! ```
//!
//! The times are wall-clock (`Instant`) around each solve; the machine's load shows in the
//! tails (p99, worst).

use std::sync::{Arc, Mutex};
use wmr_sim::mpc_check::{record, QpLog, QpRecord, STUDY_SCENARIOS};

/// The `p`-quantile (nearest rank) of sorted `v`.
fn quantile(v: &[f64], p: f64) -> f64 {
    v[((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1]
}

fn row(name: &str, times: &mut [f64], iterations: &[u32]) {
    times.sort_by(f64::total_cmp);
    let mean_it = iterations.iter().map(|&i| f64::from(i)).sum::<f64>() / iterations.len() as f64;
    println!(
        "| {name} | {} | {:.2} | {:.2} | {:.1} | {mean_it:.2} | {} |",
        times.len(),
        1e6 * quantile(times, 0.5),
        1e6 * quantile(times, 0.99),
        1e6 * times[times.len() - 1],
        iterations.iter().max().unwrap_or(&0)
    );
}

fn main() -> Result<(), String> {
    let log: QpLog = Arc::new(Mutex::new(Vec::new()));
    record(&log, &STUDY_SCENARIOS, "")?;
    let recs: Vec<QpRecord> = log.lock().map_err(|e| e.to_string())?.clone();
    println!("| solver | QPs | median µs | p99 µs | worst µs | mean iterations | max iterations |");
    println!("|---|---|---|---|---|---|---|");
    let mut ta: Vec<f64> = recs.iter().map(|r| r.time_active_set).collect();
    let mut tc: Vec<f64> = recs.iter().map(|r| r.time_clarabel).collect();
    row("active set (wmr-core, warm-started)", &mut ta, &recs.iter().map(|r| r.iterations_active_set).collect::<Vec<_>>());
    row("clarabel 0.11 (interior point)", &mut tc, &recs.iter().map(|r| r.iterations_clarabel).collect::<Vec<_>>());
    let mut tb: Vec<f64> = recs.iter().map(|r| r.time_build).collect();
    row("building the QP (Γ, P, q, bounds)", &mut tb, &[0]);
    let median_ratio = quantile(&tc, 0.5) / quantile(&ta, 0.5);
    let mut diffs: Vec<f64> = recs.iter().map(|r| r.x_diff / (1.0 + r.x_norm)).collect();
    diffs.sort_by(f64::total_cmp);
    let with_active = recs.iter().filter(|r| r.active > 0).count();
    let worst_obj = recs.iter().map(|r| r.objective_diff / (1.0 + r.objective_diff.abs())).fold(f64::NEG_INFINITY, f64::max);
    println!();
    println!("median clarabel / active set: {median_ratio:.1}×");
    println!(
        "agreement: {} QPs, {} with a bound active; max|Δx|/(1+max|x|): median {:.1e}, p99 {:.1e}, worst {:.1e}; active set's objective − clarabel's: at most {:.1e} (relative)",
        recs.len(),
        with_active,
        quantile(&diffs, 0.5),
        quantile(&diffs, 0.99),
        diffs[diffs.len() - 1],
        worst_obj
    );
    Ok(())
}
