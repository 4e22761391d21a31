//! Renders the figures and the report of a synthetic study (three controllers converging onto
//! a circle, 120 s at 1 kHz; 20 made-up replicates of four controllers for the box plots, the
//! paired comparisons and the verdicts; a made-up gain sweep for the Pareto figure) and prints
//! how long each step took:
//!
//! ```text
//! cargo run --release -p wmr-report --example demo_report -- [OUT_DIR]
//! ```
//!
//! The data are made up (see `tests/report/common.rs`); the metrics and the verdict are computed
//! from them the way a real caller would.

#[path = "../tests/report/common.rs"]
mod common;

use std::path::PathBuf;
use std::time::Instant;
use wmr_report::{
    format_number, write_boxplots, write_figures, write_forest, write_pareto, write_report, Claim, Comparison, ForestOptions, Front,
    LogRow, MetricSamples, Outcome, ParetoPanel, ParetoPoint, Report, RunStatus, ScenarioReport, Series, StatusLevel, Table, Verdict,
};

/// Replicates of the made-up population.
const N: usize = 20;
/// Student's t quantile t₀.₉₇₅ with N − 1 = 19 degrees of freedom (two-sided 95 %).
const T_975_19: f64 = 2.093;

/// A deterministic pseudo-random number in (0, 1) (a 64-bit LCG, Knuth's MMIX constants).
fn uniform(state: &mut u64) -> f64 {
    *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    ((*state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
}

/// A standard normal draw (Box–Muller).
fn normal(state: &mut u64) -> f64 {
    let (u, v) = (uniform(state), uniform(state));
    (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
}

/// The made-up population: per controller, N replicates of the RMS position error [m] that
/// share a per-replicate factor (the paired design's common draws).
fn population() -> Vec<(&'static str, Vec<f64>)> {
    let mut rng = 0x5eed_u64;
    let common: Vec<f64> = (0..N).map(|_| (0.25 * normal(&mut rng)).exp()).collect();
    [("kinematic_pd", 0.0236, 0.1), ("computed_torque", 0.0245, 0.1), ("nn", 0.0240, 0.12), ("nn_untrained", 0.0410, 0.3)]
        .into_iter()
        .map(|(c, median, spread)| (c, common.iter().map(|f| median * f * (spread * normal(&mut rng)).exp()).collect()))
        .collect()
}

/// A paired comparison `subject − opponent` with a t interval and the margin max(1 mm, 10 % of
/// the opponent's mean): reproduced when the interval lies below −margin (the subject is
/// better), refuted when above +margin, inconclusive otherwise.
fn compare(scenario: &str, subject: (&str, &[f64]), opponent: (&str, &[f64])) -> Comparison {
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let d: Vec<f64> = subject.1.iter().zip(opponent.1).map(|(a, b)| a - b).collect();
    let dm = mean(&d);
    let sd = (d.iter().map(|x| (x - dm).powi(2)).sum::<f64>() / (d.len() - 1) as f64).sqrt();
    let half = T_975_19 * sd / (d.len() as f64).sqrt();
    let margin = (0.1 * mean(opponent.1)).max(1e-3);
    let (lo, hi) = (dm - half, dm + half);
    let outcome = if hi < -margin {
        Outcome::Reproduced
    } else if lo > margin {
        Outcome::Refuted
    } else {
        Outcome::Inconclusive
    };
    Comparison {
        scenario: scenario.into(),
        subject: subject.0.into(),
        opponent: opponent.0.into(),
        subject_mean: mean(subject.1),
        opponent_mean: mean(opponent.1),
        diff_mean: dm,
        ci_low: lo,
        ci_high: hi,
        confidence: 0.95,
        margin,
        n: d.len(),
        replicates: d.len(),
        subject_completed: d.len(),
        opponent_completed: d.len(),
        by_failures: false,
        outcome,
        matched_effort: String::new(),
        claim: Claim::Lower,
    }
}

/// A made-up gain sweep: effort grows with the gain scale g as g^a, the error falls as g^−b.
fn front(controller: &str, effort: f64, error: f64, a: f64, b: f64) -> Front {
    let points = [0.25, 0.5, 1.0, 2.0, 4.0, 8.0]
        .into_iter()
        .map(|g: f64| ParetoPoint { effort: effort * g.powf(a), error: error * g.powf(-b) + 2e-4 * g * g, gain_scale: g })
        .collect();
    Front { controller: controller.into(), points }
}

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

    // The population study's parts.
    let start = Instant::now();
    let pop = population();
    let samples = vec![
        MetricSamples {
            label: "RMS position error after the transient [m]".into(),
            log_scale: false,
            groups: pop.iter().map(|(c, v)| (c.to_string(), v.clone())).collect(),
        },
        MetricSamples {
            label: "max position error [m], log".into(),
            log_scale: true,
            groups: pop.iter().map(|(c, v)| (c.to_string(), v.iter().map(|x| 3.0 * x * x / 0.02).collect())).collect(),
        },
    ];
    let boxplots = write_boxplots(&out, "circle", &samples)?;
    let fronts = vec![
        front("kinematic_pd", 40.0, 0.020, 1.0, 0.5),
        front("computed_torque", 55.0, 0.018, 1.2, 0.6),
        front("nn", 90.0, 0.012, 1.1, 0.4),
    ];
    let budget = 60.0;
    let pareto = write_pareto(
        &out,
        &[ParetoPanel { scenario: "circle".into(), fronts: fronts.clone(), budget: Some(budget), ..Default::default() }],
    )?;
    println!("box plots and Pareto figure: {:.0} ms", start.elapsed().as_secs_f64() * 1e3);
    let nn = &pop[2].1;
    let comparisons: Vec<Comparison> = pop.iter().filter(|(c, _)| *c != "nn").map(|(c, v)| compare("circle", ("nn", nn), (c, v))).collect();
    let claim_outcome = if comparisons.iter().all(|c| c.outcome == Outcome::Reproduced) {
        Outcome::Reproduced
    } else if comparisons.iter().any(|c| c.outcome == Outcome::Refuted) {
        Outcome::Refuted
    } else {
        Outcome::Inconclusive
    };
    let population_table = Table {
        headers: ["controller", "mean [m]", "median [m]", "std [m]", "n"].map(String::from).to_vec(),
        rows: pop
            .iter()
            .map(|(c, v)| {
                let mean = v.iter().sum::<f64>() / v.len() as f64;
                let mut s = v.clone();
                s.sort_by(f64::total_cmp);
                let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt();
                vec![c.to_string(), format_number(mean), format_number(0.5 * (s[N / 2 - 1] + s[N / 2])), format_number(sd), N.to_string()]
            })
            .collect(),
    };
    // Error at the budget: log–log interpolation along each front (sorted by effort).
    let at_budget = |f: &Front| -> Option<f64> {
        let mut p = f.points.clone();
        p.sort_by(|a, b| a.effort.total_cmp(&b.effort));
        p.windows(2).find(|w| w[0].effort <= budget && budget <= w[1].effort).map(|w| {
            let a = (budget.ln() - w[0].effort.ln()) / (w[1].effort.ln() - w[0].effort.ln());
            (w[0].error.ln() + a * (w[1].error.ln() - w[0].error.ln())).exp()
        })
    };
    let budget_table = Table {
        headers: ["controller", "error at the budget [m]"].map(String::from).to_vec(),
        rows: fronts.iter().map(|f| vec![f.controller.clone(), at_budget(f).map_or("outside the sweep".into(), format_number)]).collect(),
    };
    let report = Report {
        title: "wmr — demo report (synthetic data)".into(),
        summary: "Three made-up runs converging onto a circle of radius 1.5 m; they exercise the report, not the controllers.".into(),
        verdicts: vec![
            Verdict {
                claim: "The NN inverse-model controller tracks with the smallest lateral error (single runs)".into(),
                outcome: if nn_best { Outcome::Reproduced } else { Outcome::Refuted },
                evidence: format!(
                    "RMS e_y: kinematic + PD {} m, backstepping CT {} m, NN {} m",
                    format_number(rms_ey[0]),
                    format_number(rms_ey[1]),
                    format_number(rms_ey[2])
                ),
                setup: "One made-up run per controller.".into(),
                ..Default::default()
            },
            Verdict {
                claim: "The NN has a smaller RMS position error than every other controller (population)".into(),
                outcome: claim_outcome,
                evidence: format!(
                    "{} paired comparisons over {N} replicates; 95 % t intervals of the mean difference against a margin of max(1 mm, 10 %).",
                    comparisons.len()
                ),
                setup: "Made-up replicates sharing a per-replicate factor (paired design).".into(),
                comparisons,
                ..Default::default()
            },
        ],
        pareto,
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
            population: population_table,
            boxplots,
            budget: budget_table,
            ..Default::default()
        }],
        envelope: None,
    };
    // The forest plot of each verdict with comparisons: the report's first screen.
    let mut report = report;
    for (k, v) in report.verdicts.iter_mut().enumerate() {
        v.id = format!("claim_{}", k + 1);
        v.forest = write_forest(&out, &format!("forest_{}", v.id), &[&*v], &ForestOptions::default())?;
    }
    let start = Instant::now();
    let path = out.join("report.html");
    write_report(&path, &report)?;
    let size = std::fs::metadata(&path)?.len();
    println!("{}: {:.0} ms, {:.1} MB", path.display(), start.elapsed().as_secs_f64() * 1e3, size as f64 / 1e6);
    Ok(())
}
