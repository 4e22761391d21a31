//! Renders the figures and the report of a synthetic study (three controllers converging onto
//! a circle, 120 s at 1 kHz) and prints how long each step took:
//!
//! ```text
//! cargo run --release -p wmr-report --example demo_report -- [OUT_DIR]
//! ```
//!
//! The data are made up (see `tests/common/mod.rs`); the metrics and the verdict are computed
//! from them the way a real caller would.

#[path = "../tests/common/mod.rs"]
mod common;

use std::path::PathBuf;
use std::time::Instant;
use wmr_report::{write_figures, write_report, LogRow, Outcome, Report, RunStatus, ScenarioReport, Series, StatusLevel, Table, Verdict};

fn rms(rows: &[LogRow], f: impl Fn(&LogRow) -> f64) -> f64 {
    (rows.iter().map(|r| f(r).powi(2)).sum::<f64>() / rows.len().max(1) as f64).sqrt()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args().nth(1).map_or_else(|| std::env::temp_dir().join("wmr-demo-report"), PathBuf::from);
    let runs = common::study(120.0, 1000.0);
    let series: Vec<Series> = runs.iter().map(|(c, rows)| Series { controller: c, rows, signals: common::signals_of(c) }).collect();

    let start = Instant::now();
    let figures = write_figures(&out, "circle", &series)?;
    let ms = start.elapsed().as_secs_f64() * 1e3;
    println!(
        "{} figures (SVG + PNG each), {} rows × {} series: {ms:.0} ms, {:.0} ms per figure",
        figures.len(),
        runs[0].1.len(),
        runs.len(),
        ms / figures.len() as f64
    );

    let rms_ey: Vec<f64> = runs.iter().map(|(_, rows)| rms(rows, |r| r.error[1])).collect();
    let metrics = Table {
        headers: ["controller", "RMS e_x [m]", "RMS e_y [m]", "RMS e_θ [rad]", "max |τ_R| [N·m]"].map(String::from).to_vec(),
        rows: runs
            .iter()
            .map(|(c, rows)| {
                let max_tau = rows.iter().map(|r| r.torque[0].abs()).fold(0.0, f64::max);
                vec![
                    c.to_string(),
                    format!("{:.4}", rms(rows, |r| r.error[0])),
                    format!("{:.4}", rms(rows, |r| r.error[1])),
                    format!("{:.4}", rms(rows, |r| r.error[2])),
                    format!("{max_tau:.3}"),
                ]
            })
            .collect(),
    };
    let nn_best = rms_ey[2] < rms_ey[0].min(rms_ey[1]);
    let report = Report {
        title: "wmr — demo report (synthetic data)".into(),
        summary: "Three made-up runs converging onto a circle of radius 1.5 m; they exercise the report, not the controllers.".into(),
        verdicts: vec![Verdict {
            claim: "The NN inverse-model controller tracks with the smallest lateral error".into(),
            outcome: if nn_best { Outcome::Reproduced } else { Outcome::Refuted },
            evidence: format!("RMS e_y: kinematic + PD {:.4} m, backstepping CT {:.4} m, NN {:.4} m", rms_ey[0], rms_ey[1], rms_ey[2]),
            ..Default::default()
        }],
        scenarios: vec![ScenarioReport {
            name: "circle".into(),
            description: "Circle, radius 1.5 m, 0.3 m/s; the robots start 0.5 m off the reference, heading 0.6 rad off.".into(),
            parameters: "[reference]\nkind = \"circle\"\nradius = 1.5      # m\nspeed = 0.3       # m/s\n\n[run]\nduration = 120.0  # s\nrate = 1000.0     # Hz\n".into(),
            metrics,
            runs: runs
                .iter()
                .map(|(c, rows)| RunStatus { controller: c.to_string(), level: StatusLevel::Ok, message: format!("completed, {} ticks", rows.len()) })
                .collect(),
            figures,
            series,
            ..Default::default()
        }],
        ..Default::default()
    };
    let start = Instant::now();
    let path = out.join("report.html");
    write_report(&path, &report)?;
    let size = std::fs::metadata(&path)?.len();
    println!("{}: {:.0} ms, {:.1} MB", path.display(), start.elapsed().as_secs_f64() * 1e3, size as f64 / 1e6);
    Ok(())
}
