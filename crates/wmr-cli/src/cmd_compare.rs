//! `wmr compare`: the seed study — offline training of the NN, every scenario with every
//! controller, metrics, figures, verdicts and a self-contained HTML report.

use crate::{progress, show, CliError, Outcome};
use rayon::prelude::*;
use std::io::Write;
use std::path::{Path, PathBuf};
use wmr_report as report;
use wmr_sim::io::{check_out_dir, csv_field, write_atomic, OutDir};
use wmr_sim::metrics::Metrics;
use wmr_sim::registry::Registry;
use wmr_sim::run::RunStatus;
use wmr_sim::runner::{Prepared, RunOptions, RunRecord};
use wmr_sim::scenario::{self, LoadedScenario};
use wmr_sim::study::{self, ScenarioResult};

/// Arguments of `wmr compare`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scenario files or built-in names (default: the seed study: study_line, study_eight,
    /// study_disturbed).
    scenarios: Vec<String>,
    /// Output folder (must be absent or empty unless --force).
    #[arg(long, short, default_value = "wmr-out")]
    out: PathBuf,
    /// Write into an existing, non-empty output folder.
    #[arg(long)]
    force: bool,
    /// Write logs even when a scenario's would exceed 2 GB in all (raise simulation.log_every instead).
    #[arg(long)]
    allow_large_logs: bool,
    /// Run even when the estimated work is above the limit (10^10 plant steps; docs/sweeps.md).
    #[arg(long)]
    allow_long: bool,
    /// Print nothing but errors (no table, no progress bar).
    #[arg(long, short)]
    quiet: bool,
    /// Cache folder for offline-trained NN weights.
    #[arg(long, default_value = ".wmr-cache")]
    cache: PathBuf,
    /// Train the NN again even if cached weights exist.
    #[arg(long)]
    retrain: bool,
    /// Skip figures and the HTML report (CSV and metrics only).
    #[arg(long)]
    no_figures: bool,
}

/// Rows kept per run for figures and the playback (the CSV has them all).
const KEEP_ROWS: usize = 20_000;

pub fn main(a: Args, registry: &Registry) -> Result<Outcome, CliError> {
    let names: Vec<String> =
        if a.scenarios.is_empty() { scenario::STUDY.iter().map(|s| s.to_string()).collect() } else { a.scenarios.clone() };
    // All input is read and checked before anything is trained, run or written.
    let mut loaded: Vec<LoadedScenario> = Vec::new();
    for n in &names {
        loaded.push(show::warned(scenario::load_any_with(n, registry)?));
    }
    study::check_names(&loaded)?;
    let mut steps = 0u64;
    let mut runs = 0u64;
    for s in &loaded {
        let p = Prepared::new(s.clone())?;
        p.check_log_size(a.allow_large_logs)?;
        steps = steps.saturating_add(p.plant_steps().saturating_mul(p.controllers.len() as u64));
        runs += p.controllers.len() as u64;
    }
    wmr_sim::work::check_plant_steps(
        "wmr compare",
        steps,
        &format!("{runs} runs of {} scenarios", loaded.len()),
        "shorten the scenarios' simulation.duration",
        a.allow_long,
    )?;
    check_out_dir(&a.out, a.force)?;

    let settings = study::study_train_settings();
    let mut trained_notes = Vec::new();
    for s in loaded.iter_mut() {
        if study::needs_training(s) {
            let quiet = a.quiet;
            let on_wait = |p: &Path| {
                if !quiet {
                    eprintln!("waiting for another wmr process that is training {} ...", p.display());
                }
            };
            let t = study::trained_weights(s, &settings, &a.cache, a.retrain, &on_wait)?;
            let note = match &t.report {
                Some(r) => format!(
                    "NN trained offline for the robot of {} on {} samples of excitation runs: held-out RMSE {:.3} N / {:.3} N m (untrained {:.3} N / {:.3} N m) -> {}",
                    s.scenario.name,
                    r.n_train,
                    r.validation_rmse[0],
                    r.validation_rmse[1],
                    r.untrained_validation_rmse[0],
                    r.untrained_validation_rmse[1],
                    t.path.display()
                ),
                None => format!("NN: cached offline-trained weights {} (for the robot of {})", t.path.display(), s.scenario.name),
            };
            if !trained_notes.contains(&note) {
                if !a.quiet {
                    eprintln!("{}", show::text(&note));
                }
                trained_notes.push(note);
            }
            study::use_trained(s, &t);
        }
    }
    let prepared: Vec<Prepared> = loaded.into_iter().map(Prepared::new).collect::<Result<_, _>>()?;

    let mut out_dir = OutDir::prepare(&a.out, a.force)?;
    let runs_dir = out_dir.subdir("runs")?;
    let jobs: Vec<(usize, usize)> = prepared.iter().enumerate().flat_map(|(i, p)| (0..p.controllers.len()).map(move |j| (i, j))).collect();
    let bar = progress::bar(jobs.len() as u64, "runs", a.quiet);
    let opts = RunOptions { csv_dir: Some(runs_dir.clone()), keep_rows: Some(KEEP_ROWS) };
    // RAYON_NUM_THREADS (else every core), at most the runs there are and the documented cap.
    let pool = rayon::ThreadPoolBuilder::new().num_threads(crate::threads::resolve(None, jobs.len() as u64, "runs", a.quiet)).build()?;
    let records: Vec<RunRecord> = pool.install(|| {
        jobs.par_iter()
            .map(|&(i, j)| {
                let r = prepared[i].run(j, &opts);
                bar.inc(1);
                r
            })
            .collect::<Result<_, _>>()
    })?;
    bar.finish_and_clear();
    let mut it = records.into_iter();
    let results: Vec<ScenarioResult> = prepared
        .iter()
        .map(|p| ScenarioResult { scenario: p.loaded.clone(), runs: it.by_ref().take(p.controllers.len()).collect() })
        .collect();

    write_metrics(&a.out, &results)?;
    let verdicts = study::verdicts(&results);
    if !a.quiet {
        print_table(&results);
        println!();
        for v in &verdicts {
            let mark = match v.reproduced {
                Some(true) => "REPRODUCED",
                Some(false) => "NOT REPRODUCED",
                None => "UNDECIDED",
            };
            println!("[{mark}] {}\n    {}", v.claim, show::name(&v.evidence));
        }
    }
    if !a.no_figures {
        let fig_dir = out_dir.subdir("figures")?;
        write_report(&a.out, &fig_dir, &results, &verdicts, &trained_notes)?;
    }
    out_dir.keep();
    if !a.quiet {
        println!("\nwrote {}", a.out.display());
    }
    let failed = results.iter().flat_map(|r| &r.runs).any(|r| matches!(r.status, RunStatus::Diverged { .. }));
    for r in results.iter().flat_map(|r| r.runs.iter().map(move |x| (r, x))) {
        if let RunStatus::Diverged { .. } = &r.1.status {
            eprintln!("run `{}` of `{}` {}", show::name(&r.1.name), show::name(&r.0.scenario.scenario.name), r.1.status);
        }
    }
    Ok(if failed { Outcome::RunFailed } else { Outcome::Ok })
}

fn opt(x: Option<f64>, digits: usize) -> String {
    x.map_or("-".into(), |v| format!("{v:.digits$}"))
}

/// The table's columns: a few headline metrics (all are in metrics.csv).
fn row(m: &Metrics) -> Vec<String> {
    vec![
        format!("{:.4}", m.pos_rms_m),
        opt(m.pos_rms_after_transient_m, 4),
        format!("{:.4}", m.pos_max_m),
        opt(m.settling_time_s, 2),
        format!("{:.4}", m.heading_rms_rad),
        format!("{:.1}", m.torque_effort_N2m2_s),
        format!("{:.2}", m.torque_peak_Nm),
    ]
}

const HEADERS: [&str; 7] =
    ["pos RMS [m]", "RMS after transient [m]", "pos max [m]", "settling [s]", "heading RMS [rad]", "effort [N2m2s]", "peak tau [N m]"];

fn table_rows(res: &ScenarioResult) -> Vec<Vec<String>> {
    res.runs
        .iter()
        .map(|r| {
            let mut v = vec![r.name.clone(), r.status.label().to_string()];
            match &r.status {
                RunStatus::Completed => v.extend(row(&r.metrics)),
                RunStatus::Diverged { t, cause, .. } => {
                    v.push(format!("diverged at t = {t:.3} s: {cause}"));
                    v.extend(std::iter::repeat_n(String::new(), HEADERS.len() - 1));
                }
                other => {
                    v.push(other.to_string());
                    v.extend(std::iter::repeat_n(String::new(), HEADERS.len() - 1));
                }
            }
            v
        })
        .collect()
}

fn print_table(results: &[ScenarioResult]) {
    let mut all: Vec<Vec<String>> = Vec::new();
    let mut head = vec!["scenario".to_string(), "controller".into(), "status".into()];
    head.extend(HEADERS.iter().map(|s| s.to_string()));
    all.push(head);
    for res in results {
        for r in table_rows(res) {
            let mut line = vec![show::name(&res.scenario.scenario.name).into_owned()];
            line.extend(r.iter().map(|c| show::name(c).into_owned()));
            all.push(line);
        }
    }
    let ncol = all[0].len();
    let widths: Vec<usize> = (0..ncol).map(|c| all.iter().map(|r| r.get(c).map_or(0, |s| s.chars().count())).max().unwrap_or(0)).collect();
    for (i, r) in all.iter().enumerate() {
        let cells: Vec<String> = r
            .iter()
            .enumerate()
            .map(|(c, s)| if c < 3 { format!("{s:<w$}", w = widths[c]) } else { format!("{s:>w$}", w = widths[c]) })
            .collect();
        println!("{}", cells.join("  ").trim_end());
        if i == 0 {
            println!("{}", widths.iter().map(|w| "-".repeat(*w)).collect::<Vec<_>>().join("  "));
        }
    }
}

fn write_metrics(out: &Path, results: &[ScenarioResult]) -> Result<(), CliError> {
    let mut csv = Vec::new();
    writeln!(csv, "scenario,controller,kind,status,{}", Metrics::CSV_HEADER)?;
    let mut json = Vec::new();
    for res in results {
        for r in &res.runs {
            let name = &res.scenario.scenario.name;
            write!(csv, "{},{},{},{},", csv_field(name), csv_field(&r.name), r.kind, r.status.label())?;
            r.metrics.write_csv_row(&mut csv)?;
            let status = match &r.status {
                RunStatus::Completed => serde_json::json!({"status": "completed"}),
                RunStatus::Diverged { t, cause, state } => {
                    serde_json::json!({"status": "diverged", "t": t, "cause": cause, "state": state})
                }
                other => serde_json::json!({"status": other.label(), "message": other.to_string()}),
            };
            json.push(serde_json::json!({"scenario": name, "controller": r.name, "kind": r.kind, "status": status, "metrics": r.metrics}));
        }
    }
    write_atomic(&out.join("metrics.csv"), &csv)?;
    write_atomic(&out.join("metrics.json"), serde_json::to_string_pretty(&json)?.as_bytes())?;
    Ok(())
}

/// `key = robot value / model value` for every parameter where they differ.
fn differences(s: &LoadedScenario) -> Vec<report::Difference> {
    let flat = |v: toml::Table| -> Vec<(String, String)> {
        let mut out = Vec::new();
        for (k, v) in v {
            match v {
                toml::Value::Table(t) => out.extend(t.into_iter().map(|(k2, v2)| (format!("{k}.{k2}"), v2.to_string()))),
                other => out.push((k, other.to_string())),
            }
        }
        out
    };
    let mut d = Vec::new();
    let (Ok(r), Ok(m)) = (toml::Table::try_from(s.scenario.robot), toml::Table::try_from(s.model)) else { return d };
    for ((k, a), (_, b)) in flat(r).into_iter().zip(flat(m)) {
        if a != b {
            d.push(report::Difference { key: k, robot: a, model: b });
        }
    }
    if s.scenario.motors != s.model_motors {
        d.push(report::Difference {
            key: "motors".into(),
            robot: format!("{:?}", s.scenario.motors),
            model: format!("{:?}", s.model_motors),
        });
    }
    for (i, dist) in s.scenario.disturbances.iter().enumerate() {
        let text = toml::to_string(dist).unwrap_or_default().replace('\n', " ");
        d.push(report::Difference {
            key: format!("disturbance[{i}]"),
            robot: text.trim().to_string(),
            model: "(unknown to the controllers)".into(),
        });
    }
    d
}

fn write_report(
    out: &Path,
    fig_dir: &Path,
    results: &[ScenarioResult],
    verdicts: &[study::Verdict],
    notes: &[String],
) -> Result<(), CliError> {
    let mut scenarios = Vec::new();
    for res in results {
        let series: Vec<report::Series> =
            res.runs.iter().map(|r| report::Series { controller: &r.name, rows: &r.rows, signals: &r.signals }).collect();
        let figures = report::write_figures(fig_dir, &res.scenario.scenario.name, &series)?;
        let mut headers = vec!["controller".to_string(), "status".into()];
        headers.extend(HEADERS.iter().map(|s| s.to_string()));
        let runs = res
            .runs
            .iter()
            .map(|r| report::RunStatus {
                controller: r.name.clone(),
                level: if r.status == RunStatus::Completed { report::StatusLevel::Ok } else { report::StatusLevel::Failed },
                message: r.status.to_string(),
            })
            .collect();
        scenarios.push(report::ScenarioReport {
            name: res.scenario.scenario.name.clone(),
            description: res.scenario.scenario.description.clone(),
            parameters: toml::to_string(&res.scenario.scenario).unwrap_or_default(),
            differences: differences(&res.scenario),
            metrics: report::Table { headers, rows: table_rows(res) },
            runs,
            figures,
            series,
            ..Default::default()
        });
    }
    let rep = report::Report {
        title: "wmr: NN inverse-model vs backstepping computed torque vs kinematic + PD".into(),
        summary: format!(
            "Each scenario is run with every controller on a robot that differs from the controllers' nominal model as listed. \
             Metrics are defined in docs/metrics.md; 'after transient' excludes the first 20 % of each run. {}",
            notes.join(" ")
        ),
        verdicts: verdicts
            .iter()
            .map(|v| report::Verdict {
                claim: v.claim.clone(),
                outcome: match v.reproduced {
                    Some(true) => report::Outcome::Reproduced,
                    Some(false) => report::Outcome::Refuted,
                    None => report::Outcome::Inconclusive,
                },
                evidence: v.evidence.clone(),
                ..Default::default()
            })
            .collect(),
        scenarios,
        ..Default::default()
    };
    report::write_report(&out.join("report.html"), &rep)?;
    Ok(())
}
