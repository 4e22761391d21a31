//! `wmr envelope`: the study's robustness envelope — which changes to the study scenarios flip
//! which verdict. Every variant ([`wmr_sim::envelope`]) runs the whole study pipeline of
//! `wmr compare` (training through the weights cache, the populations, the verdicts) on its
//! edited scenarios; the output is one row per (variant, claim) in `envelope.csv` and
//! `envelope.json`, a claim × variant grid (`figures/envelope.svg`/`.png`), `envelope.html` and
//! each variant's full verdicts (`verdicts/NAME.json`). docs/envelope.md.

use crate::{progress, show, CliError, Outcome};
use std::path::{Path, PathBuf};
use wmr_report::envelope as figure;
use wmr_sim::envelope::{self, Row, Variant};
use wmr_sim::experiment::{self, StudySettings};
use wmr_sim::io::{write_atomic, Existing, StagedDir};
use wmr_sim::registry::Registry;
use wmr_sim::runner::Prepared;
use wmr_sim::scenario::{self, LoadedScenario};
use wmr_sim::study;

/// The output folder when `--out` is not given.
const DEFAULT_OUT: &str = "wmr-envelope";

/// Arguments of `wmr envelope`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scenario files or built-in names (default: the seed study: study_line, study_eight,
    /// study_disturbed). Every variant edits each of them.
    scenarios: Vec<String>,
    /// A variants file (TOML, docs/envelope.md): its variants run after the built-in ones, or
    /// instead of them when it says `replace = true`.
    #[arg(long)]
    variants: Option<PathBuf>,
    /// Run only the variant of this name (repeat for several; built-in or from --variants), in
    /// the order given.
    #[arg(long = "variant", value_name = "NAME")]
    only: Vec<String>,
    /// Output folder [default: wmr-envelope]. Built aside and moved into place whole. The
    /// default folder replaces an earlier output of wmr there; a folder you name must be absent
    /// or empty unless --force.
    #[arg(long, short)]
    out: Option<PathBuf>,
    /// Replace an earlier output of wmr in the named folder; write into a non-empty folder wmr
    /// did not make.
    #[arg(long)]
    force: bool,
    /// Run even when the estimated work is above the limit (10^10 plant steps; docs/sweeps.md).
    #[arg(long)]
    allow_long: bool,
    /// Print nothing but errors (no table, no progress).
    #[arg(long, short)]
    quiet: bool,
    /// Cache folder for offline-trained NN weights (shared with `wmr compare`).
    #[arg(long, default_value = ".wmr-cache")]
    cache: PathBuf,
    /// Train the NN again even if cached weights exist.
    #[arg(long)]
    retrain: bool,
    /// Skip the grid figure (envelope.html then has none).
    #[arg(long)]
    no_figures: bool,
    /// Replicates per scenario (at least 2), as in `wmr compare`.
    #[arg(long, default_value_t = 20)]
    replicates: u64,
    /// Master seed of the replicates' draws.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Replicates per point of the gain sweeps (0: none; the verdicts do not use the sweeps,
    /// only the matched-effort notes of their summaries do).
    #[arg(long, default_value_t = 0)]
    sweep_replicates: u64,
    /// Worker threads (0: RAYON_NUM_THREADS, else every core). The output is the same for any
    /// number.
    #[arg(long, short = 'j', default_value_t = 0)]
    threads: usize,
}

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
    let settings =
        StudySettings { replicates: a.replicates, seed: a.seed, sweep_replicates: a.sweep_replicates, ..StudySettings::default() };
    // All input is read, edited and checked before anything is trained, run or written.
    let file = a.variants.as_deref().map(envelope::load_variants).transpose()?;
    let variants = envelope::select(file, &a.only)?;
    let mut loaded: Vec<LoadedScenario> = Vec::new();
    for n in &names {
        loaded.push(show::warned(scenario::load_any_with(n, registry)?));
    }
    study::check_names(&loaded)?;
    let mut edited: Vec<Vec<LoadedScenario>> = Vec::new();
    let mut steps = 0u64;
    let mut runs = 0u64;
    for v in &variants {
        let set: Vec<LoadedScenario> =
            loaded.iter().map(|s| envelope::apply(v, s).map(study::trained_as_absent)).collect::<Result<_, _>>()?;
        for s in &set {
            let p = Prepared::new(s.clone())?;
            let rows = p.controllers.len() as u64 + experiment::EXTRA_ROWS.len() as u64;
            let sweeps = settings.sweep_count() as u64 * settings.gain_scales.len() as u64 * p.controllers.len() as u64;
            let n = settings.replicates * rows + sweeps;
            steps = steps.saturating_add(p.plant_steps().saturating_mul(n));
            runs += n;
        }
        edited.push(set);
    }
    wmr_sim::work::check_plant_steps(
        "wmr envelope",
        steps,
        &format!("{runs} runs: {} variants of {} scenarios, {} replicates each", variants.len(), loaded.len(), settings.replicates),
        "lower --replicates, run fewer variants (--variant), or shorten the scenarios' simulation.duration",
        a.allow_long,
    )?;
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
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(crate::threads::resolve(Some(a.threads), u64::MAX, "replicate points", a.quiet))
        .build()?;
    let mut rows: Vec<Row> = Vec::new();
    let mut verdicts_of: Vec<Vec<experiment::Verdict>> = Vec::new();
    let mut setups: Vec<String> = Vec::new();
    for (k, (v, set)) in variants.iter().zip(edited).enumerate() {
        if !a.quiet {
            eprintln!("variant {}/{}: {} ({})", k + 1, variants.len(), v.name, show::name(&v.edits_text()));
        }
        let studied = experiment::prepare(set, &settings, &a.cache, a.retrain, &on_wait)?;
        let bar = progress::bar(0, "replicate points", a.quiet);
        let on_progress = |done: u64, total: u64| {
            bar.set_length(total);
            bar.set_position(done);
        };
        let studies = pool.install(|| experiment::run(&studied, &settings, &on_progress))?;
        bar.finish_and_clear();
        let verdicts = experiment::verdicts(&studies, &settings);
        let scenarios: Vec<&LoadedScenario> = studies.iter().map(|s| &s.scenario).collect();
        setups.push(experiment::grouped_setups(&scenarios).join("; "));
        rows.extend(envelope::rows(v, &verdicts, &settings));
        verdicts_of.push(verdicts);
    }

    let out_dir = StagedDir::prepare(&out, existing, "wmr envelope")?;
    let root = out_dir.path().to_path_buf();
    write_atomic(&root.join("envelope.csv"), envelope::csv(&rows).as_bytes())?;
    let json = serde_json::json!({
        "settings": settings,
        "scenarios": loaded.iter().map(|s| &s.scenario.name).collect::<Vec<_>>(),
        "variants": variants.iter().zip(&setups).map(|(v, s)| serde_json::json!({
            "name": v.name, "description": v.description, "edits": v.edits, "setup": s,
        })).collect::<Vec<_>>(),
        "rows": rows,
    });
    write_atomic(&root.join("envelope.json"), serde_json::to_string_pretty(&json)?.as_bytes())?;
    let vdir = out_dir.subdir("verdicts")?;
    for (v, verdicts) in variants.iter().zip(&verdicts_of) {
        write_atomic(&vdir.join(format!("{}.json", v.name)), serde_json::to_string_pretty(verdicts)?.as_bytes())?;
    }
    let claims = claim_ids(&rows);
    let grid_svg = if a.no_figures {
        None
    } else {
        let fig_dir = out_dir.subdir("figures")?;
        let (svg, _) = figure::write_grid(&fig_dir, "envelope", &grid(&variants, &claims, &rows, &settings))?;
        Some(svg)
    };
    figure::write_page(&root.join("envelope.html"), &page(&variants, &setups, &rows, &settings, grid_svg))?;
    out_dir.commit()?;
    if !a.quiet {
        print_table(&variants, &claims, &rows);
        println!("\nwrote {} in {:.1} s", out.display(), started.elapsed().as_secs_f64());
    }
    Ok(Outcome::Ok)
}

/// The claims' ids in order of first appearance.
fn claim_ids(rows: &[Row]) -> Vec<String> {
    let mut ids: Vec<String> = Vec::new();
    for r in rows {
        if !ids.contains(&r.claim) {
            ids.push(r.claim.clone());
        }
    }
    ids
}

fn row_of<'r>(rows: &'r [Row], variant: &str, claim: &str) -> Option<&'r Row> {
    rows.iter().find(|r| r.variant == variant && r.claim == claim)
}

/// `9/27`: the deciding comparisons of all, and the fewest completed replicates when a row has
/// failures.
fn cell_text(r: &Row) -> String {
    let mut s = format!("{}/{}", r.deciding.len(), r.comparisons);
    if r.comparisons_with_failures > 0 {
        s.push_str(&format!(", min {}/{} done", r.min_completed.unwrap_or(0), r.replicates));
    }
    s
}

fn grid(variants: &[Variant], claims: &[String], rows: &[Row], settings: &StudySettings) -> figure::Grid {
    figure::Grid {
        title: format!("Robustness envelope: the study's verdicts under each variant ({} replicates)", settings.replicates),
        claims: claims.to_vec(),
        variants: variants.iter().map(|v| v.name.clone()).collect(),
        cells: variants
            .iter()
            .map(|v| {
                claims.iter().map(|c| row_of(rows, &v.name, c).map(|r| figure::Cell { outcome: r.outcome, text: cell_text(r) })).collect()
            })
            .collect(),
        note: "n/m: comparisons with the claim's outcome / all comparisons of the claim (docs/envelope.md)".into(),
    }
}

fn page(variants: &[Variant], setups: &[String], rows: &[Row], settings: &StudySettings, grid_svg: Option<PathBuf>) -> figure::Page {
    let headers = ["variant", "claim", "outcome", "comparisons", "deciding comparisons", "min completed", "with failures"];
    figure::Page {
        title: "wmr: robustness envelope".into(),
        intro: format!(
            "Each variant edits every study scenario and runs the whole study of `wmr compare` on the result: {} replicates per \
             scenario (master seed {}), the same margin and confidence. A verdict's deciding comparisons are those whose outcome is \
             the verdict's.\n\nScenarios under each variant: {}",
            settings.replicates,
            settings.seed,
            variants.iter().zip(setups).map(|(v, s)| format!("{}: {s}", v.name)).collect::<Vec<_>>().join(". ")
        ),
        grid_svg,
        variants: variants.iter().map(|v| (v.name.clone(), v.description.clone(), v.edits_text())).collect(),
        headers: headers.iter().map(|s| s.to_string()).collect(),
        rows: rows
            .iter()
            .map(|r| {
                vec![
                    r.variant.clone(),
                    r.claim.clone(),
                    r.outcome.label().to_string(),
                    format!("{} (reproduced {}, refuted {}, inconclusive {})", r.comparisons, r.reproduced, r.refuted, r.inconclusive),
                    r.deciding.join(", "),
                    r.min_completed.map_or("-".into(), |m| format!("{m}/{}", r.replicates)),
                    r.comparisons_with_failures.to_string(),
                ]
            })
            .collect(),
    }
}

fn print_table(variants: &[Variant], claims: &[String], rows: &[Row]) {
    let mut all: Vec<Vec<String>> = Vec::new();
    let mut head = vec!["variant".to_string()];
    head.extend(claims.iter().map(|c| show::name(c).into_owned()));
    all.push(head);
    for v in variants {
        let mut line = vec![show::name(&v.name).into_owned()];
        for c in claims {
            line.push(row_of(rows, &v.name, c).map_or("-".into(), |r| format!("{} {}", r.outcome.label(), cell_text(r))));
        }
        all.push(line);
    }
    println!("Verdicts per variant (n/m: comparisons with the claim's outcome / all comparisons):");
    show::print_aligned(&all, 3);
}
