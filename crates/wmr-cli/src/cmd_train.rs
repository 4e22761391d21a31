//! `wmr train`: offline training of the NN inverse model.

use crate::{show, CliError, Outcome};
use std::path::PathBuf;
use wmr_sim::registry::Registry;
use wmr_sim::scenario;
use wmr_sim::study;
use wmr_sim::train::{self, Sample, TrainSettings};

/// Arguments of `wmr train`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Train for this scenario's true robot, on the built-in excitation runs (default: the
    /// study's robot, `study_line`). With --csv or --bag: only its [model]'s geometry is used.
    #[arg(long, default_value = "study_line")]
    robot: String,
    /// Train on logged runs instead (CSV with columns t_s, v_mps, omega_radps, tau_r_Nm,
    /// tau_l_Nm, as written by `wmr run`); the last file is the validation set. Give at least two.
    #[arg(long, num_args = 1..)]
    csv: Vec<PathBuf>,
    /// Train on rosbag2 MCAP files instead (--bag and its --bag-* options; docs/ros2.md),
    /// like --csv: the last file is the validation set.
    #[command(flatten)]
    bags: crate::bag::BagArgs,
    /// Training settings (TOML with the keys of docs/training.md; keys it leaves out keep the
    /// values `wmr train` uses without it); flags below override it.
    #[arg(long)]
    settings: Option<PathBuf>,
    /// Hidden units N_h (default 10, the NN controller's default, with or without --settings).
    #[arg(long)]
    hidden: Option<usize>,
    /// Most epochs.
    #[arg(long)]
    epochs: Option<usize>,
    /// Seed of the initial weights, split and batch order.
    #[arg(long)]
    seed: Option<u64>,
    /// Output weight file (JSON, docs/weights.md). Refused if it exists, unless --force.
    #[arg(long, short)]
    out: PathBuf,
    /// Overwrite an existing output file.
    #[arg(long)]
    force: bool,
    /// Train even when epochs × samples × hidden units is above the limit (10^11; docs/training.md).
    #[arg(long)]
    allow_long: bool,
    /// Refuse weights whose validation RMSE of either output is above the untrained
    /// network's: write no weight file and exit with code 1 (without it: a warning, and the
    /// file is written).
    #[arg(long)]
    strict: bool,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
}

/// The outputs (0: force, 1: yaw torque) whose trained validation RMSE is above the untrained
/// network's.
fn worse_than_untrained(r: &train::TrainReport) -> Vec<usize> {
    (0..2).filter(|&o| r.validation_rmse[o] > r.untrained_validation_rmse[o] || r.validation_rmse[o].is_nan()).collect()
}

pub fn main(a: Args, registry: &Registry) -> Result<Outcome, CliError> {
    let mut settings = match &a.settings {
        Some(p) => TrainSettings::load_over(p, &study::study_train_settings())?,
        None => study::study_train_settings(),
    };
    settings.hidden = a.hidden.unwrap_or(settings.hidden);
    settings.epochs = a.epochs.unwrap_or(settings.epochs);
    settings.seed = a.seed.unwrap_or(settings.seed);
    settings.validate()?;
    // The output is checked before training (and written without replacing anything unless
    // --force: a file that appears meanwhile, from another process, is not overwritten).
    wmr_sim::io::check_output_file(&a.out, a.force)?;
    let (flag, files, bags) = match (a.csv.is_empty(), a.bags.bag.is_empty()) {
        (false, false) => return Err("give --csv or --bag, not both (the last file of the one list is the validation set)".into()),
        (true, false) => ("--bag", &a.bags.bag, true),
        _ => ("--csv", &a.csv, false),
    };
    let (training, validation, source): (Vec<Sample>, Vec<Sample>, String) = if files.is_empty() {
        let target = show::warned(scenario::load_any_with(&a.robot, registry)?);
        let (training, validation) = study::excitation_samples(&target)?;
        (training, validation, format!("built-in excitation runs on the robot of {}", target.origin))
    } else {
        if files.len() < 2 {
            return Err(format!("{flag} needs at least two files: training run(s), then the validation run").into());
        }
        let geometry = show::warned(scenario::load_any_with(&a.robot, registry)?).model;
        let mut sets = Vec::new();
        for p in files {
            let rows = if bags { a.bags.read(p, &geometry)? } else { wmr_sim::log::read_training_columns(p)? };
            sets.push(study::samples_from_rows(&rows, &geometry));
        }
        let (training, validation) = study::hold_out_last(sets);
        (training, validation, format!("{} logged run(s)", files.len()))
    };
    wmr_sim::work::check_training(
        "wmr train",
        settings.epochs as u64,
        (training.len() + validation.len()) as u64,
        settings.hidden as u64,
        a.allow_long,
    )?;
    let bar = crate::progress::bar(settings.epochs as u64, "epochs", a.quiet);
    let report = train::train_split_with_progress(&training, &validation, &settings, &mut |e, _| bar.set_position(e as u64))?;
    bar.finish_and_clear();
    let worse = worse_than_untrained(&report);
    let [uf, ut] = report.untrained_validation_rmse;
    let [vf, vt] = report.validation_rmse;
    let [tf, tt] = report.train_rmse;
    println!(
        "trained on {}: {} training, {} validation samples, {} epochs (best {})",
        show::name(&source),
        report.n_train,
        report.n_validation,
        report.epochs_run,
        report.best_epoch
    );
    println!("{:<28} {:>12} {:>14}", "RMSE", "force [N]", "yaw torque [N m]");
    println!("{:<28} {uf:>12.4} {ut:>14.4}", "untrained (validation)");
    println!("{:<28} {tf:>12.4} {tt:>14.4}", "trained (training)");
    println!("{:<28} {vf:>12.4} {vt:>14.4}", "trained (validation)");
    if !worse.is_empty() {
        let what: Vec<String> = worse
            .iter()
            .map(|&o| {
                let unit = ["N (force)", "N m (yaw torque)"][o];
                format!("{} {unit} against {}", report.validation_rmse[o], report.untrained_validation_rmse[o])
            })
            .collect();
        eprintln!(
            "warning: the trained network predicts the validation run worse than the untrained one (Ŵ = 0): validation RMSE {}; \
             the training data may not cover the validation run (docs/training.md)",
            what.join(", ")
        );
        if a.strict {
            eprintln!("--strict: {} not written", a.out.display());
            return Ok(Outcome::RunFailed);
        }
    }
    let mut meta = report.meta(&settings);
    meta.insert("trained_on".into(), serde_json::Value::from(source.clone()));
    if a.force {
        wmr_sim::weights::save(&a.out, &report.weights, &meta)?;
    } else {
        wmr_sim::weights::save_new(&a.out, &report.weights, &meta)?;
    }
    println!("wrote {}", a.out.display());
    Ok(Outcome::Ok)
}
