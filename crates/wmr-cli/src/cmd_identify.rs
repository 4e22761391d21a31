//! `wmr identify`: least-squares identification of the robot's dynamic parameters from logged
//! runs (`docs/identify.md`; the estimator is [`wmr_sim::identify::fit_with`]).

use crate::{show, CliError, Outcome};
use std::path::PathBuf;
use wmr_sim::identify::{self, IdentifySettings};
use wmr_sim::log::LogRow;
use wmr_sim::registry::Registry;
use wmr_sim::runner::{Prepared, RunOptions};
use wmr_sim::scenario;

/// Arguments of `wmr identify`.
///
/// Fits m, I, m_c d and each wheel's viscous and Coulomb friction by least squares, with 95 %
/// intervals and a fit-quality report (docs/identify.md). What is not fitted — wheel radius,
/// half track, wheel mass and inertias, and the Coulomb smoothing ε — comes from the `[model]`
/// of --robot (default: the built-in `study_line`).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Logged runs (CSV logs of `wmr run`: columns t_s, v_mps, omega_radps, tau_r_Nm, tau_l_Nm),
    /// every control tick (simulation.log_every = 1), with ideal actuators. None: identify from
    /// the built-in excitation runs on the TRUE robot ([robot]) of --robot.
    logs: Vec<PathBuf>,
    /// Logged runs as rosbag2 MCAP files (--bag and its --bag-* options; docs/ros2.md), after
    /// the CSV logs.
    #[command(flatten)]
    bags: crate::bag::BagArgs,
    /// Where to write the identified `[model]` table (TOML). Refused if it exists, unless --force.
    /// Absent: only the report is printed.
    #[arg(long, short)]
    out: Option<PathBuf>,
    /// Scenario file or built-in name whose `[model]` gives the geometry, the wheels' masses and
    /// inertias and the Coulomb smoothing ε (and, without LOGS, whose true robot is excited).
    #[arg(long, default_value = "study_line")]
    robot: String,
    /// Also write the full report (every estimate, interval, warning) as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Coulomb smoothing ε in rad/s (fixed in the fit; default: --robot's model.friction.smoothing).
    #[arg(long)]
    smoothing: Option<f64>,
    /// Length of the time blocks of the interval estimate, s (default 5; docs/identify.md).
    #[arg(long)]
    block_duration: Option<f64>,
    /// Overwrite existing output files.
    #[arg(long)]
    force: bool,
}

pub fn main(a: Args, registry: &Registry) -> Result<Outcome, CliError> {
    let mut settings = IdentifySettings { smoothing: a.smoothing, ..IdentifySettings::default() };
    if let Some(b) = a.block_duration {
        settings.block_duration = b;
    }
    // Outputs are checked before any work.
    for p in a.out.iter().chain(&a.json) {
        wmr_sim::io::check_output_file(p, a.force)?;
    }
    if let (Some(o), Some(j)) = (&a.out, &a.json) {
        if o == j {
            return Err(format!("--out and --json name the same file `{}`", o.display()).into());
        }
    }
    let target = show::warned(scenario::load_any_with(&a.robot, registry)?);
    let geometry = target.model;
    let (runs, source): (Vec<Vec<LogRow>>, String) = if a.logs.is_empty() && a.bags.bag.is_empty() {
        let mut runs = Vec::new();
        for s in wmr_sim::study::excitation_for(&target)? {
            let rec = Prepared::new(s)?.run(0, &RunOptions { csv_dir: None, keep_rows: Some(usize::MAX) })?;
            runs.push(rec.rows);
        }
        (runs, format!("the {} built-in excitation runs on the true robot of {}", wmr_sim::study::EXCITATION.len(), target.origin))
    } else {
        let mut runs = Vec::new();
        for (p, is_bag) in a.logs.iter().map(|p| (p, false)).chain(a.bags.bag.iter().map(|p| (p, true))) {
            let rows = if is_bag { a.bags.read(p, &geometry)? } else { wmr_sim::log::read_training_columns(p)? };
            if rows.len() < 2 {
                return Err(format!(
                    "{}: {} data row(s); a log needs consecutive ticks (at least 2 rows, many more to identify anything)",
                    p.display(),
                    rows.len()
                )
                .into());
            }
            runs.push(rows);
        }
        let names: Vec<String> = a.logs.iter().chain(&a.bags.bag).map(|p| p.display().to_string()).collect();
        (runs, format!("{} logged run(s): {}", names.len(), names.join(", ")))
    };
    let slices: Vec<&[LogRow]> = runs.iter().map(Vec::as_slice).collect();
    let id = identify::fit_with(&slices, &geometry, &settings).map_err(|e| format!("wmr identify ({}): {e}", show::name(&source)))?;
    println!(
        "identified from {}; geometry, wheel masses/inertias and ε from the [model] of {}",
        show::name(&source),
        show::name(&target.origin)
    );
    print!("{}", show::text(&id.report_text()));
    for w in &id.warnings {
        eprintln!("warning: {}", show::text(w));
    }
    // An absurd fit (corrupted or inconsistent logs) is an error, not a result: nothing is written.
    let absurd = id.implausible();
    if !absurd.is_empty() {
        return Err(format!(
            "wmr identify ({}): the identified model is not physical, so nothing is written: {} (check the logs: the torque \
             columns in N m, every tick of one robot with ideal actuators; docs/identify.md)",
            show::name(&source),
            absurd.join("; ")
        )
        .into());
    }
    let model = match &a.out {
        Some(p) => {
            let text = id.model_toml(&source);
            // Checked by the scenario parser before anything is written (a defect if it fails).
            identify::parse_model_toml(&text, &p.display().to_string())?;
            Some((p, text))
        }
        None => None,
    };
    if let Some(p) = &a.json {
        let mut v = serde_json::to_value(&id)?;
        if let Some(o) = v.as_object_mut() {
            o.insert("source".into(), serde_json::Value::from(source.clone()));
            o.insert("geometry_from".into(), serde_json::Value::from(target.origin.clone()));
        }
        write(p, serde_json::to_string_pretty(&v)?.as_bytes(), a.force)?;
        println!("wrote {}", p.display());
    }
    if let Some((p, text)) = model {
        write(p, text.as_bytes(), a.force)?;
        println!("wrote {}", p.display());
    }
    Ok(Outcome::Ok)
}

fn write(p: &std::path::Path, bytes: &[u8], force: bool) -> Result<(), CliError> {
    let r = if force { wmr_sim::io::write_atomic(p, bytes) } else { wmr_sim::io::write_new_atomic(p, bytes) };
    r.map_err(|e| format!("{}: cannot write: {e}", p.display()).into())
}
