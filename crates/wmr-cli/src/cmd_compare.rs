//! `wmr compare`: the seed study — offline training of the NN, each scenario as a population of
//! paired replicates with every controller, the baselines and ablations, gain sweeps of accuracy
//! against effort, three-outcome verdicts, figures and a self-contained HTML report.

use crate::{progress, show, CliError, Outcome};
use rayon::prelude::*;
use std::io::Write;
use std::path::{Path, PathBuf};
use wmr_report as report;
use wmr_sim::experiment::{self, ScenarioStudy, StudySettings};
use wmr_sim::io::{csv_field, write_atomic, Existing, StagedDir};
use wmr_sim::metrics::Metrics;
use wmr_sim::population;
use wmr_sim::registry::Registry;
use wmr_sim::run::RunStatus;
use wmr_sim::runner::{Prepared, RunOptions, RunRecord};
use wmr_sim::scenario::{self, LoadedScenario};
use wmr_sim::stats::{self, Describe};
use wmr_sim::study::{self, ScenarioResult};
use wmr_sim::trajectories::{self, TrajectoryResult, TrajectorySet};

/// The output folder when `--out` is not given.
const DEFAULT_OUT: &str = "wmr-out";

/// Arguments of `wmr compare`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scenario files or built-in names (default: the seed study: study_line, study_eight,
    /// study_disturbed).
    scenarios: Vec<String>,
    /// Output folder [default: wmr-out]. Built aside and moved into place whole. The default
    /// folder replaces an earlier output of wmr there; a folder you name must be absent or empty
    /// unless --force.
    #[arg(long, short)]
    out: Option<PathBuf>,
    /// Replace an earlier output of wmr in the named folder; write into a non-empty folder wmr
    /// did not make.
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
    /// An earlier `wmr envelope` output folder: its claim × variant outcomes go into the
    /// report, one click from the first screen (docs/envelope.md).
    #[arg(long, value_name = "DIR")]
    envelope: Option<PathBuf>,
    /// Replicates per scenario (at least 2): each draws its true robot's unmodelled parts, the
    /// reference's size and speed, the start pose, the disturbance times and sizes and the
    /// noise seed (docs/study.md, "The population").
    #[arg(long, default_value_t = 20)]
    replicates: u64,
    /// Master seed of the replicates' draws.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Replicates per point of the gain sweeps (accuracy against effort; 0: no sweeps).
    #[arg(long, default_value_t = 3)]
    sweep_replicates: u64,
    /// Share of the replicates by which one controller's failed (diverged) runs must exceed
    /// the other's to decide a comparison against it (docs/study.md, "Failed runs count").
    #[arg(long, default_value_t = wmr_sim::stats::FAILURE_SHARE)]
    failure_share: f64,
    /// Leave out the study's extra rows (computed torque with an identified model, the NN's
    /// ablations and claim-2 variants).
    #[arg(long)]
    no_extra_rows: bool,
    /// Per-run CSV logs under runs/: `decimated` (at most 100 rows per simulated second),
    /// `full` (every logged row) or `none`. Metrics, figures and the report are the same with
    /// each: they come from the full-rate runs in memory (docs/output.md).
    #[arg(long, value_enum, default_value_t = Logs::Decimated)]
    logs: Logs,
    /// Claim 3's trajectory set: a set file or the built-in `trajectories` (docs/study.md,
    /// "Claim 3"). Runs by default when no scenarios are named, and whenever this is given.
    #[arg(long, value_name = "SET")]
    trajectories: Option<String>,
    /// Leave out claim 3's trajectory population.
    #[arg(long, conflicts_with = "trajectories")]
    no_trajectories: bool,
    #[command(flatten)]
    animation: crate::animation::AnimationArgs,
}

/// What `--logs` writes under `runs/`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Logs {
    /// No per-run CSV logs.
    None,
    /// Every k-th logged row, at most [`wmr_sim::runner::DECIMATED_LOG_HZ`] rows per simulated
    /// second, with a `# decimated: …` line after the header.
    #[default]
    Decimated,
    /// Every logged row.
    Full,
}

impl Logs {
    /// Which logged rows of `p`'s runs the CSVs keep (every `k`-th; [`wmr_sim::runner::CsvLogs::every`]),
    /// `None` for `--logs none`.
    fn every(self, p: &Prepared) -> Option<u64> {
        match self {
            Logs::None => None,
            Logs::Decimated => Some(p.decimation(wmr_sim::runner::DECIMATED_LOG_HZ)),
            Logs::Full => Some(1),
        }
    }

    /// The logs of a scenario's runs in `dir` (`None` for `--logs none`).
    fn csv(self, dir: &Path, p: &Prepared) -> Option<wmr_sim::runner::CsvLogs> {
        self.every(p).map(|every| wmr_sim::runner::CsvLogs { dir: dir.to_path_buf(), every })
    }
}

/// Rows kept in memory per run for the figures and the playback (the metrics use every row,
/// whatever `--logs` writes).
const KEEP_ROWS: usize = 20_000;

pub fn main(a: Args, registry: &Registry) -> Result<Outcome, CliError> {
    let started = std::time::Instant::now();
    let names: Vec<String> =
        if a.scenarios.is_empty() { scenario::STUDY.iter().map(|s| s.to_string()).collect() } else { a.scenarios.clone() };
    if a.replicates < 2 {
        return Err(format!("--replicates {}: expected at least 2 (a paired interval needs two replicates)", a.replicates).into());
    }
    if i64::try_from(a.seed).is_err() {
        return Err(format!("--seed {}: expected a seed below 2^63", a.seed).into());
    }
    if !(0.0..1.0).contains(&a.failure_share) {
        return Err(format!("--failure-share {}: expected a share in [0, 1) of the replicates", a.failure_share).into());
    }
    // Read before the study runs, so a wrong folder fails at once.
    let envelope = a.envelope.as_deref().map(read_envelope).transpose().map_err(|e| format!("--envelope: {e}"))?;
    let settings = StudySettings {
        replicates: a.replicates,
        seed: a.seed,
        sweep_replicates: a.sweep_replicates,
        extra_rows: !a.no_extra_rows,
        failure_share: a.failure_share,
        ..StudySettings::default()
    };
    // All input is read and checked before anything is trained, run or written.
    let mut loaded: Vec<LoadedScenario> = Vec::new();
    for n in &names {
        loaded.push(study::trained_as_absent(show::warned(scenario::load_any_with(n, registry)?)));
    }
    study::check_names(&loaded)?;
    let claim3 = match (&a.trajectories, a.no_trajectories || !a.scenarios.is_empty()) {
        (Some(t), _) => Some(TrajectorySet::load_any(t, a.seed, registry)?),
        (None, false) => Some(TrajectorySet::load_any(trajectories::DEFAULT_SET, a.seed, registry)?),
        (None, true) => None,
    };
    let mut steps = 0u64;
    let mut runs = 0u64;
    for s in &loaded {
        let p = Prepared::new(s.clone())?;
        if let Some(every) = a.logs.every(&p) {
            p.check_log_size_every(a.allow_large_logs, every)?;
        }
        let rows = p.controllers.len() as u64 + if settings.extra_rows { experiment::EXTRA_ROWS.len() as u64 } else { 0 };
        let sweeps = settings.sweep_replicates.min(settings.replicates) * settings.gain_scales.len() as u64 * p.controllers.len() as u64;
        let n = p.controllers.len() as u64 + settings.replicates * rows + sweeps;
        steps = steps.saturating_add(p.plant_steps().saturating_mul(n));
        runs += n;
    }
    let (claim3_runs, claim3_steps) = claim3.as_ref().map_or(Ok((0, 0)), TrajectorySet::work)?;
    wmr_sim::work::check_plant_steps(
        "wmr compare",
        steps.saturating_add(claim3_steps),
        &format!(
            "{runs} runs of {} scenarios ({} replicates each, gain sweeps) and {claim3_runs} runs of claim 3's trajectories",
            loaded.len(),
            settings.replicates
        ),
        "lower --replicates or --sweep-replicates, or shorten the scenarios' simulation.duration",
        a.allow_long,
    )?;
    // The default folder is wmr's to replace (so the README's command runs twice); a folder the
    // user named needs --force for that, and a folder wmr did not make is never replaced.
    let out = a.out.clone().unwrap_or_else(|| PathBuf::from(DEFAULT_OUT));
    let existing = match (a.force, a.out.is_some()) {
        (true, _) => Existing::Force,
        (false, false) => Existing::ReplaceOwn,
        (false, true) => Existing::Refuse,
    };
    show::recovered(&out)?;
    StagedDir::check(&out, existing)?;

    let quiet = a.quiet;
    let on_wait = |p: &Path| {
        if !quiet {
            eprintln!("waiting for another wmr process that is training {} ...", p.display());
        }
    };
    let studied = experiment::prepare(loaded, &settings, &a.cache, a.retrain, &on_wait)?;
    let mut notes: Vec<String> = Vec::new();
    for n in studied.iter().flat_map(|s| &s.notes) {
        if !notes.contains(n) {
            notes.push(n.clone());
        }
    }
    if !a.quiet {
        for n in &notes {
            eprintln!("{}", show::text(n));
        }
    }
    // The scenarios as written, one logged run per controller: the figures and the playback.
    let showcase: Vec<Prepared> = studied
        .iter()
        .map(|s| {
            let mut l = s.main.clone();
            l.scenario.controllers.retain(|c| experiment::role_of(c.name()) == population::Role::Scenario);
            Prepared::new(l)
        })
        .collect::<Result<_, _>>()?;

    let out_dir = StagedDir::prepare(&out, existing, "wmr compare")?;
    let root = out_dir.path().to_path_buf();
    let runs_dir = if a.logs == Logs::None { None } else { Some(out_dir.subdir("runs")?) };
    let jobs: Vec<(usize, usize)> = showcase.iter().enumerate().flat_map(|(i, p)| (0..p.controllers.len()).map(move |j| (i, j))).collect();
    let opts: Vec<RunOptions> = showcase
        .iter()
        .map(|p| RunOptions { csv_dir: runs_dir.as_deref().and_then(|d| a.logs.csv(d, p)), keep_rows: Some(KEEP_ROWS) })
        .collect();
    // RAYON_NUM_THREADS (else every core), at most the documented cap.
    let pool = rayon::ThreadPoolBuilder::new().num_threads(crate::threads::resolve(None, u64::MAX, "runs", a.quiet)).build()?;
    let bar = progress::bar(jobs.len() as u64, "runs", a.quiet);
    let records: Vec<RunRecord> = pool.install(|| {
        jobs.par_iter()
            .map(|&(i, j)| {
                let r = showcase[i].run(j, &opts[i]);
                bar.inc(1);
                r
            })
            .collect::<Result<_, _>>()
    })?;
    bar.finish_and_clear();
    let mut it = records.into_iter();
    let results: Vec<ScenarioResult> = showcase
        .iter()
        .map(|p| ScenarioResult { scenario: p.loaded.clone(), runs: it.by_ref().take(p.controllers.len()).collect() })
        .collect();

    // The populations and the gain sweeps.
    let bar = progress::bar(0, "replicate points", a.quiet);
    let on_progress = |done: u64, total: u64| {
        bar.set_length(total);
        bar.set_position(done);
    };
    let studies = pool.install(|| experiment::run(&studied, &settings, &on_progress))?;
    bar.finish_and_clear();
    let mut verdicts = experiment::verdicts(&studies, &settings);
    // Claim 3: the trajectory population (its own replicates: one per trajectory).
    let trajectory_results = match &claim3 {
        Some(set) => {
            let bar = progress::bar(set.trajectories.len() as u64, "trajectories", a.quiet);
            let r = pool.install(|| trajectories::run(set, &|done, _| bar.set_position(done)));
            bar.finish_and_clear();
            verdicts.extend(trajectories::verdicts(set, &r, &settings));
            Some(r)
        }
        None => None,
    };

    write_metrics(&root, &results)?;
    write_population(&root, &studies)?;
    write_atomic(&root.join("verdicts.json"), serde_json::to_string_pretty(&verdicts)?.as_bytes())?;
    if let Some(r) = &trajectory_results {
        write_atomic(&root.join("trajectories.csv"), trajectories_csv(r).as_bytes())?;
    }
    if !a.quiet {
        print_population(&studies, &settings);
        if let (Some(set), Some(r)) = (&claim3, &trajectory_results) {
            print_trajectories(set, r);
        }
        println!();
        for v in &verdicts {
            println!("[{}] {}\n    {}", v.outcome.label().to_uppercase(), v.claim, show::name(&v.evidence.summary));
        }
        println!("\n{}", verdict_summary(&verdicts, &settings));
    }
    if !a.no_figures {
        let fig_dir = out_dir.subdir("figures")?;
        write_report(&root, &fig_dir, &results, &studies, &verdicts, &settings, PageExtras { notes: &notes, envelope })?;
    }
    results
        .iter()
        .try_for_each(|r| a.animation.write(&root.join("figures"), &out.join("figures"), &r.scenario.scenario.name, &r.runs, a.quiet))?;
    out_dir.commit()?;
    if !a.quiet {
        println!("\nwrote {} in {:.1} s", out.display(), started.elapsed().as_secs_f64());
    }
    let failed = results.iter().flat_map(|r| &r.runs).any(|r| matches!(r.status, RunStatus::Diverged { .. }));
    for r in results.iter().flat_map(|r| r.runs.iter().map(move |x| (r, x))) {
        if let RunStatus::Diverged { .. } = &r.1.status {
            eprintln!("run `{}` of `{}` {}", show::name(&r.1.name), show::name(&r.0.scenario.scenario.name), r.1.status);
        }
    }
    Ok(if failed { Outcome::RunFailed } else { Outcome::Ok })
}

/// `trajectories.csv`: claim 3's rows, one line per trajectory and row (errors in m, efforts in
/// N²m²s, the gains the row ran with or, for `nn_gain_tuning`, where they ended).
fn trajectories_csv(results: &[TrajectoryResult]) -> String {
    let mut out = String::from("trajectory,family,start_x_m,start_y_m,start_theta_rad,row,status,pos_rms_after_transient_m,torque_effort_N2m2_s,kx,ky,ktheta,k4v,k4w,tune_runs\n");
    let num = |x: Option<f64>| x.map_or(String::new(), |v| format!("{v:e}"));
    for r in results {
        for row in &r.rows {
            let g = row.gains.map_or(vec![String::new(); 5], |g| g.iter().map(|x| format!("{x:e}")).collect());
            let runs = if row.row == "computed_torque_tuned" { r.tune_runs.to_string() } else { String::new() };
            out.push_str(&format!(
                "{},{},{:e},{:e},{:e},{},{},{},{},{},{}\n",
                csv_field(&r.name),
                csv_field(&r.family),
                r.start[0],
                r.start[1],
                r.start[2],
                row.row,
                row.status,
                num(row.error),
                num(row.effort),
                g.join(","),
                runs
            ));
        }
    }
    out
}

/// Claim 3's rows on the terminal: the mean error of each row per family, and the offline
/// tuning's cost (runs and wall-clock seconds, which vary run to run).
fn print_trajectories(set: &TrajectorySet, results: &[TrajectoryResult]) {
    println!("\nclaim 3: {} trajectories; mean RMS after the transient [mm] per family", results.len());
    println!("{:<14} {:>16} {:>22} {:>15}", "family", "computed_torque", "computed_torque_tuned", "nn_gain_tuning");
    for f in set.families() {
        let rs: Vec<&TrajectoryResult> = results.iter().filter(|r| r.family == f).collect();
        let mean = |row: &str| {
            let v: Vec<f64> = rs.iter().filter_map(|r| r.rows.iter().find(|x| x.row == row).and_then(|x| x.error)).collect();
            let failed = rs.len() - v.len();
            let m = if v.is_empty() { "-".to_string() } else { format!("{:.2}", 1e3 * v.iter().sum::<f64>() / v.len() as f64) };
            if failed > 0 {
                format!("{m} ({failed} failed)")
            } else {
                m
            }
        };
        println!("{:<14} {:>16} {:>22} {:>15}", f, mean("computed_torque"), mean("computed_torque_tuned"), mean("nn_gain_tuning"));
    }
    let runs: usize = results.iter().map(|r| r.tune_runs).sum();
    let secs: f64 = results.iter().map(|r| r.tune_seconds).sum();
    println!(
        "offline tuning (the step claim 3 would remove): {runs} runs, {secs:.1} s of one core ({:.2} s per trajectory)",
        secs / results.len().max(1) as f64
    );
}

/// The box-plot metrics: `(metric, label, log scale)`.
const BOX_METRICS: [(&str, &str, bool); 4] = [
    (experiment::HEADLINE, "RMS position error after the transient [m]", true),
    ("pos_max_m", "largest position error [m]", false),
    (experiment::EFFORT, "control effort Σ‖τ‖²·Δt [N²·m²·s]", true),
    ("torque_peak_Nm", "peak wheel torque [N·m]", false),
];

/// `replicates.csv` (every run of every replicate), `statistics.csv`/`.json` (per scenario,
/// controller and metric) and `pareto.csv` (the gain sweeps).
fn write_population(out: &Path, studies: &[ScenarioStudy]) -> Result<(), CliError> {
    let mut csv = Vec::new();
    writeln!(csv, "scenario,replicate,seed,controller,kind,role,status,{},message", Metrics::CSV_HEADER)?;
    for st in studies {
        let name = csv_field(&st.scenario.scenario.name);
        for a in &st.arms {
            let role = a.role.label();
            for (i, r) in a.rows.iter().enumerate() {
                write!(csv, "{name},{i},{},{},{},{role},{},", r.seed, csv_field(&a.name), csv_field(&a.kind), r.status.label())?;
                let values = r.metrics.map(|m| m.fields().map(|(_, v)| v));
                for k in 0..Metrics::NAMES.len() {
                    if k > 0 {
                        csv.push(b',');
                    }
                    if let Some(x) = values.and_then(|v| v[k]) {
                        write!(csv, "{x}")?;
                    }
                }
                writeln!(csv, ",{}", csv_field(&r.message))?;
            }
        }
    }
    write_atomic(&out.join("replicates.csv"), &csv)?;
    let mut csv = Vec::new();
    writeln!(csv, "scenario,controller,role,metric,n,mean,std,median,p5,p95,min,max")?;
    let mut json = Vec::new();
    for st in studies {
        for (a, metric, d) in experiment::statistics(st) {
            let role = a.role.label();
            let name = &st.scenario.scenario.name;
            match d {
                Some(d) => writeln!(
                    csv,
                    "{},{},{},{metric},{},{},{},{},{},{},{},{}",
                    csv_field(name),
                    csv_field(&a.name),
                    role,
                    d.n,
                    d.mean,
                    d.std,
                    d.median,
                    d.p5,
                    d.p95,
                    d.min,
                    d.max
                )?,
                None => writeln!(csv, "{},{},{},{metric},0,,,,,,,", csv_field(name), csv_field(&a.name), role)?,
            }
            json.push(serde_json::json!({"scenario": name, "controller": a.name, "role": role, "metric": metric, "stats": d}));
        }
    }
    write_atomic(&out.join("statistics.csv"), &csv)?;
    let mut csv = Vec::new();
    writeln!(csv, "scenario,controller,reference,metric,n,mean_diff,std_diff,ci95_low,ci95_high,controller_lower")?;
    for st in studies {
        let Some(reference) = experiment::reference_row(st) else { continue };
        for metric in Metrics::NAMES {
            for (a, i) in experiment::differences(st, reference, metric) {
                let head =
                    format!("{},{},{},{metric}", csv_field(&st.scenario.scenario.name), csv_field(&a.name), csv_field(&reference.name));
                match i {
                    Some(i) => writeln!(csv, "{head},{},{},{},{},{},{}", i.n, i.diff, i.std_diff, i.low, i.high, i.a_lower)?,
                    None => writeln!(csv, "{head},0,,,,,")?,
                }
            }
        }
    }
    write_atomic(&out.join("differences.csv"), &csv)?;
    write_atomic(&out.join("statistics.json"), serde_json::to_string_pretty(&json)?.as_bytes())?;
    let mut csv = Vec::new();
    writeln!(csv, "scenario,controller,kind,gain_scale,effort_N2m2_s,error_m,completed,replicates")?;
    for st in studies {
        for f in &st.fronts {
            for p in &f.points {
                writeln!(
                    csv,
                    "{},{},{},{},{},{},{},{}",
                    csv_field(&st.scenario.scenario.name),
                    csv_field(&f.controller),
                    f.kind,
                    p.gain_scale,
                    p.effort,
                    p.error,
                    p.completed,
                    p.replicates
                )?;
            }
        }
    }
    write_atomic(&out.join("pareto.csv"), &csv)?;
    Ok(())
}

/// The population table: per scenario and controller, the headline metric over the replicates.
fn population_rows(st: &ScenarioStudy) -> Vec<Vec<String>> {
    let reference = experiment::reference_row(st);
    st.arms
        .iter()
        .map(|a| {
            let mut v = vec![a.name.clone(), a.role.label().to_string(), format!("{}/{} completed", a.completed(), a.rows.len())];
            match Describe::of(&a.values(experiment::HEADLINE)) {
                Some(d) => v.extend([study::sig(d.mean), study::sig(d.std), study::sig(d.median), study::sig(d.p5), study::sig(d.p95)]),
                None => v.extend(std::iter::repeat_n("-".to_string(), 5)),
            }
            v.push(Describe::of(&a.values(experiment::EFFORT)).map_or("-".into(), |d| format!("{:.1}", d.mean)));
            v.push(match reference.filter(|r| r.name != a.name) {
                None => "-".into(),
                Some(r) => stats::paired_t(&a.values(experiment::HEADLINE), &r.values(experiment::HEADLINE), 0.95)
                    .map_or("-".into(), |i| format!("[{}, {}]", study::sig(i.low), study::sig(i.high))),
            });
            v
        })
        .collect()
}

const POPULATION_HEADERS: [&str; 9] =
    ["controller", "role", "runs", "mean [m]", "std [m]", "median [m]", "p5 [m]", "p95 [m]", "effort mean [N2m2s]"];

/// The population table's headers; the last column is the paired difference to the
/// scenario's reference row ([`experiment::reference_row`]).
fn population_headers(st: &ScenarioStudy) -> Vec<String> {
    let mut h: Vec<String> = POPULATION_HEADERS.iter().map(|s| s.to_string()).collect();
    let r = experiment::reference_row(st).map_or("-".to_string(), |r| r.name.clone());
    h.push(format!("minus {r}: 95 % CI [m]"));
    h
}

fn print_population(studies: &[ScenarioStudy], settings: &StudySettings) {
    println!(
        "RMS position error after the transient over {} replicates per scenario (master seed {}); effort = ∫‖τ‖²dt",
        settings.replicates, settings.seed
    );
    let mut all: Vec<Vec<String>> = Vec::new();
    let mut head = vec!["scenario".to_string()];
    head.extend(POPULATION_HEADERS.iter().map(|s| s.to_string()));
    let refs: Vec<&str> = studies.iter().filter_map(|s| experiment::reference_row(s).map(|r| r.name.as_str())).collect();
    let same = refs.windows(2).all(|w| w[0] == w[1]);
    head.push(match refs.first() {
        Some(r) if same => format!("minus {r}: 95 % CI [m]"),
        _ => "minus the reference row (nn, else computed_torque): 95 % CI [m]".into(),
    });
    all.push(head);
    for st in studies {
        for r in population_rows(st) {
            let mut line = vec![show::name(&st.scenario.scenario.name).into_owned()];
            line.extend(r.iter().map(|c| show::name(c).into_owned()));
            all.push(line);
        }
    }
    show::print_aligned(&all, 4);
    for st in studies {
        for a in &st.arms {
            let failed: Vec<(usize, &wmr_sim::sweep::RunRow)> =
                a.rows.iter().enumerate().filter(|(_, r)| r.status != wmr_sim::sweep::RowStatus::Completed).collect();
            if let Some((i, first)) = failed.first() {
                println!(
                    "{} on {}: {} of {} replicates did not complete (first, replicate {}, {}: {})",
                    show::name(&a.name),
                    show::name(&st.scenario.scenario.name),
                    failed.len(),
                    a.rows.len(),
                    i,
                    first.status.label(),
                    show::name(&first.message)
                );
            }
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
    studies: &[ScenarioStudy],
    verdicts: &[experiment::Verdict],
    settings: &StudySettings,
    extras: PageExtras,
) -> Result<(), CliError> {
    let PageExtras { notes, envelope } = extras;
    let mut scenarios = Vec::new();
    let mut panels = Vec::new();
    for (res, st) in results.iter().zip(studies) {
        let name = &res.scenario.scenario.name;
        let series: Vec<report::Series> =
            res.runs.iter().map(|r| report::Series { controller: &r.name, rows: &r.rows, signals: &r.signals }).collect();
        let figures = report::write_figures(fig_dir, name, &series)?;
        let mut headers = vec!["controller".to_string(), "status".into()];
        headers.extend(show::RUN_HEADERS.iter().map(|s| s.to_string()));
        // A run that did not complete: its metric cells are blank and its message is in the
        // run list (`runs`).
        let runs = res
            .runs
            .iter()
            .map(|r| report::RunStatus {
                controller: r.name.clone(),
                level: if r.status == RunStatus::Completed { report::StatusLevel::Ok } else { report::StatusLevel::Failed },
                message: r.status.to_string(),
            })
            .collect();
        let samples: Vec<report::MetricSamples> = BOX_METRICS
            .iter()
            .map(|(m, label, log)| report::MetricSamples {
                label: label.to_string(),
                log_scale: *log,
                groups: st.arms.iter().map(|a| (a.name.clone(), a.values(m))).collect(),
            })
            .collect();
        let boxplots = report::write_boxplots(fig_dir, name, &samples)?;
        let budget = experiment::budget(st, settings);
        panels.push(report::ParetoPanel {
            scenario: name.clone(),
            fronts: st
                .fronts
                .iter()
                .map(|f| report::Front {
                    controller: f.controller.clone(),
                    points: f
                        .points
                        .iter()
                        .filter(|p| p.completed == p.replicates && p.completed > 0)
                        .map(|p| report::ParetoPoint { effort: p.effort, error: p.error, gain_scale: p.gain_scale })
                        .collect(),
                })
                .collect(),
            budget,
            error_label: "RMS position error after the transient [m]".into(),
        });
        let budget_rows = match budget {
            None => Vec::new(),
            Some(b) => st
                .fronts
                .iter()
                .map(|f| {
                    let own = f.points.iter().find(|p| p.gain_scale == 1.0);
                    vec![
                        f.controller.clone(),
                        format!("{b:.1}"),
                        f.error_at(b).map_or("not reached".into(), report::format_number),
                        own.map_or("-".into(), |p| format!("{:.1}", p.effort)),
                        own.map_or("-".into(), |p| report::format_number(p.error)),
                    ]
                })
                .collect(),
        };
        scenarios.push(report::ScenarioReport {
            name: name.clone(),
            description: res.scenario.scenario.description.clone(),
            parameters: toml::to_string(&res.scenario.scenario).unwrap_or_default(),
            differences: differences(&res.scenario),
            metrics: report::Table { headers, rows: show::run_table(&res.runs) },
            runs,
            figures,
            series,
            population: report::Table { headers: population_headers(st), rows: population_rows(st) },
            boxplots,
            budget: report::Table {
                headers: ["controller", "budget [N2m2s]", "error at budget [m]", "own effort [N2m2s]", "own error [m]"]
                    .iter()
                    .map(|s| s.to_string())
                    .collect(),
                rows: budget_rows,
            },
        });
    }
    let pareto = report::write_pareto(fig_dir, &panels)?;
    let mut report_verdicts: Vec<report::Verdict> = verdicts
        .iter()
        .map(|v| {
            let (own, shared) = v.setup_parts();
            report::Verdict {
                id: v.id.clone(),
                title: v.title.clone(),
                claim: v.claim.clone(),
                outcome: v.outcome,
                evidence: v.evidence.summary.clone(),
                setup: own.to_string(),
                scope: shared.to_string(),
                forest: None,
                comparisons: v
                    .evidence
                    .comparisons
                    .iter()
                    .map(|c| {
                        let i = c.interval;
                        report::Comparison {
                            scenario: c.scenario.clone(),
                            subject: c.subject.clone(),
                            opponent: c.opponent.clone(),
                            claim: c.claim,
                            subject_mean: i.map_or(f64::NAN, |i| i.mean_a),
                            opponent_mean: i.map_or(f64::NAN, |i| i.mean_b),
                            diff_mean: i.map_or(f64::NAN, |i| i.diff),
                            ci_low: i.map_or(f64::NAN, |i| i.low),
                            ci_high: i.map_or(f64::NAN, |i| i.high),
                            confidence: i.map_or(v.evidence.confidence_each, |i| i.confidence),
                            margin: c.margin,
                            n: i.map_or(0, |i| i.n),
                            replicates: c.completion.replicates,
                            subject_completed: c.completion.subject_completed,
                            opponent_completed: c.completion.opponent_completed,
                            by_failures: c.decided_by == wmr_sim::stats::DecidedBy::Failures,
                            outcome: c.outcome,
                            matched_effort: c.matched_effort.as_ref().map_or(String::new(), |m| match m.opponent_error {
                                Some(e) => format!(
                                    "{}: at {:.1} N²m²s {} {} m vs {} m",
                                    m.result,
                                    m.budget,
                                    c.subject,
                                    study::sig(m.subject_error),
                                    study::sig(e)
                                ),
                                None => {
                                    format!("{} ({:.1} N²m²s is outside {}'s gain sweep)", m.result, m.budget, c.opponent)
                                }
                            }),
                        }
                    })
                    .collect(),
            }
        })
        .collect();
    // The forest plots: one per claim (the report's first screen), and one of every claim on a
    // common axis (`forest.svg`, the README's picture).
    let options = report::ForestOptions::default();
    for v in &mut report_verdicts {
        v.forest = report::write_forest(fig_dir, &format!("forest_{}", v.id), &[&*v], &options)?;
    }
    let all: Vec<&report::Verdict> = report_verdicts.iter().collect();
    report::write_forest(fig_dir, "forest", &all, &options)?;
    let rep = report::Report {
        title: title(results),
        summary: summary(studies, settings, notes),
        verdicts: report_verdicts,
        scenarios,
        pareto,
        envelope,
    };
    report::write_report(&out.join("report.html"), &rep)?;
    Ok(())
}

/// What the report shows besides the study: the notes for its setup, the envelope when given.
struct PageExtras<'a> {
    notes: &'a [String],
    envelope: Option<report::Envelope>,
}

/// An earlier `wmr envelope` output folder for the report: the outcomes of `envelope.json`'s
/// rows (`variant`, `claim`, `outcome`), and its grid figure when there is one.
fn read_envelope(dir: &Path) -> Result<report::Envelope, CliError> {
    let file = dir.join("envelope.json");
    let json = crate::cmd_tables::read_json(&file)?;
    let bad = |what: &str| -> CliError { format!("{}: {what} (expected what wmr envelope writes)", file.display()).into() };
    let rows = json.get("rows").and_then(serde_json::Value::as_array).ok_or_else(|| bad("no `rows` list"))?;
    let text = |r: &serde_json::Value, k: &str| r.get(k).and_then(serde_json::Value::as_str).map(str::to_string);
    let mut variants: Vec<String> = Vec::new();
    let mut cells: Vec<(String, String, stats::Outcome)> = Vec::new();
    for (k, r) in rows.iter().enumerate() {
        let (Some(variant), Some(claim), Some(outcome)) = (text(r, "variant"), text(r, "claim"), text(r, "outcome")) else {
            return Err(bad(&format!("row {k} lacks `variant`, `claim` or `outcome`")));
        };
        let outcome = match outcome.as_str() {
            "reproduced" => stats::Outcome::Reproduced,
            "refuted" => stats::Outcome::Refuted,
            "inconclusive" => stats::Outcome::Inconclusive,
            other => return Err(bad(&format!("row {k}: outcome {other:?}, not reproduced, refuted or inconclusive"))),
        };
        if !variants.contains(&variant) {
            variants.push(variant.clone());
        }
        cells.push((claim, variant, outcome));
    }
    let mut claims: Vec<(String, Vec<Option<stats::Outcome>>)> = Vec::new();
    for (claim, _, _) in &cells {
        if !claims.iter().any(|(c, _)| c == claim) {
            let outcomes = variants.iter().map(|v| cells.iter().find(|(c, w, _)| c == claim && w == v).map(|x| x.2)).collect();
            claims.push((claim.clone(), outcomes));
        }
    }
    let n = |k: &str| json.get("settings").and_then(|s| s.get(k)).and_then(serde_json::Value::as_u64);
    let run = match (n("replicates"), n("seed")) {
        (Some(r), Some(s)) => format!(" ({r} replicates, seed {s})"),
        _ => String::new(),
    };
    let grid = dir.join("figures").join("envelope.svg");
    Ok(report::Envelope { source: format!("{}{run}", dir.display()), variants, claims, grid_svg: grid.is_file().then_some(grid) })
}

/// The short summary `wmr compare` ends with: per claim its outcome, its short title and the
/// one or two comparisons that decided it ([`experiment::Verdict::deciding`]), differences in mm.
fn verdict_summary(verdicts: &[experiment::Verdict], settings: &StudySettings) -> String {
    use std::fmt::Write as _;
    let mut out = format!(
        "Summary: {} claims at {} % family-wise, margin max({} mm, {} % of the opponent's mean); details above, in verdicts.json \
         and report.html",
        verdicts.len(),
        100.0 * settings.confidence,
        1e3 * settings.margin.absolute,
        100.0 * settings.margin.relative
    );
    for v in verdicts {
        let _ = write!(out, "\n  {:<13} {}", v.outcome.label(), show::name(&v.title));
        let same = v.evidence.comparisons.iter().filter(|c| c.outcome == v.outcome).count();
        let n = v.evidence.comparisons.len();
        let (lead, shown) = match v.outcome {
            stats::Outcome::Reproduced => (format!("all {n} reproduced; the closest:"), 1),
            stats::Outcome::Refuted => (format!("refuted by {same} of {n}, the clearest:"), 2),
            _ => (format!("{same} of {n} inconclusive, the furthest from reproduced:"), 2),
        };
        let deciding = v.deciding();
        if deciding.is_empty() {
            let _ = write!(out, "\n  {:<13} no comparison", "");
            continue;
        }
        let _ = write!(out, "\n  {:<13} {lead}", "");
        for c in deciding.iter().take(shown) {
            let who = format!("{} − {} on {}", show::name(&c.subject), show::name(&c.opponent), show::name(&c.scenario));
            let what = match c.interval {
                Some(i) if c.decided_by == wmr_sim::stats::DecidedBy::Errors => {
                    format!("{:+.2} mm [{:+.2}, {:+.2}], margin {:.2} mm", 1e3 * i.diff, 1e3 * i.low, 1e3 * i.high, 1e3 * c.margin)
                }
                _ => format!(
                    "by failed runs ({} and {} of {} completed)",
                    c.completion.subject_completed, c.completion.opponent_completed, c.completion.replicates
                ),
            };
            let _ = write!(out, "\n  {:<15} {who}: {what}", "");
        }
    }
    out
}

/// The page title from the controllers that ran: the first three by their labels, and how
/// many more.
fn title(results: &[ScenarioResult]) -> String {
    let mut names: Vec<&str> = Vec::new();
    for r in results.iter().flat_map(|r| &r.runs) {
        if !names.contains(&r.name.as_str()) {
            names.push(&r.name);
        }
    }
    let labels: Vec<&str> = names.iter().map(|n| report::style::label(n)).collect();
    match labels.len() {
        0 => "wmr: no controllers ran".into(),
        1..=3 => format!("wmr: {}", labels.join(" vs ")),
        n => format!("wmr: {} and {} other trackers", labels[..3].join(" vs "), n - 3),
    }
}

/// The report's header: what was run, on which robots and models, from the scenarios as run.
fn summary(studies: &[ScenarioStudy], settings: &StudySettings, notes: &[String]) -> String {
    let scenarios: Vec<&LoadedScenario> = studies.iter().map(|s| &s.scenario).collect();
    let scen: Vec<String> = experiment::grouped_setups(&scenarios).into_iter().map(|g| format!("{g}.")).collect();
    format!(
        "Each scenario is a population of {} replicates (master seed {}) that draw the true robot's unmodelled parts (payload, \
         friction), the reference's size and speed, the start pose, the disturbance times and sizes and the noise seed; the \
         controllers' model and gains stay fixed, and every controller runs on the same replicates (a paired design). {}\n\n\
         A claim holds at {} % family-wise: each comparison's paired interval of the difference (Student t, Bonferroni over the \
         claim's comparisons) must clear a margin of max({} mm, {} % of the opponent's mean), and a controller that fails in more \
         replicates than the other, by more than {} % of them, loses the comparison. Metrics are defined in docs/metrics.md; 'after transient' excludes the first 20 % of each run; \
         the figures show the scenarios as written (one run each).\n\n{}",
        settings.replicates,
        settings.seed,
        scen.join(" "),
        100.0 * settings.confidence,
        1e3 * settings.margin.absolute,
        100.0 * settings.margin.relative,
        100.0 * settings.failure_share,
        notes.join(" ")
    )
}
