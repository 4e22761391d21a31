//! `--animation`: the playback as an animated GIF beside a command's figures
//! ([`wmr_report::animation`]; docs/output.md).

use crate::{show, CliError};
use std::path::Path;
use wmr_report::animation::{self, AnimationOptions, MAX_FPS};
use wmr_report::Series;
use wmr_sim::runner::RunRecord;

/// Rows kept in memory per run for the animation by a command that keeps none otherwise
/// (`wmr run`): 5000 rows are a sample every 12 ms of a 60 s run, finer than the frames
/// (50 ms at 20 fps and real time).
const ROWS: usize = 5000;

/// The animation formats.
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Format {
    /// No animation.
    #[default]
    None,
    /// An animated GIF, `<scenario>_animation.gif`.
    Gif,
}

/// The animation flags of `wmr run` and `wmr compare`.
#[derive(clap::Args, Clone, Debug)]
pub struct AnimationArgs {
    /// Write the x–y playback as an animation: `gif` writes `<scenario>_animation.gif` beside the
    /// figures (docs/output.md).
    #[arg(long, value_enum, default_value_t = Format::None)]
    animation: Format,
    /// Frames per second of the animation (1 to 50).
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u32).range(1..=i64::from(MAX_FPS)))]
    animation_fps: u32,
    /// Playback speed: simulated seconds per second of animation.
    #[arg(long, default_value_t = 1.0, value_parser = positive)]
    animation_speed: f64,
    /// Longest animation, s: a longer run is played faster (which caps the frames at this × fps + 1).
    #[arg(long, default_value_t = 30.0, value_parser = positive)]
    animation_max_seconds: f64,
}

fn positive(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("`{s}`: expected a finite number > 0")),
    }
}

impl AnimationArgs {
    /// What [`wmr_sim::runner::RunOptions::keep_rows`] must be at least for the animation
    /// (`None`: no rows are needed).
    pub fn keep_rows(&self) -> Option<usize> {
        (self.animation != Format::None).then_some(ROWS)
    }

    /// Writes the animation of one scenario's runs into `dir` (nothing with `--animation none`,
    /// or when no run has a position to draw) and says so unless `quiet`.
    pub fn write(&self, dir: &Path, shown: &Path, scenario: &str, runs: &[RunRecord], quiet: bool) -> Result<(), CliError> {
        if self.animation == Format::None {
            return Ok(());
        }
        let options = AnimationOptions {
            fps: self.animation_fps,
            speed: self.animation_speed,
            max_duration: self.animation_max_seconds,
            ..AnimationOptions::default()
        };
        let series: Vec<Series> = runs.iter().map(|r| Series { controller: &r.name, rows: &r.rows, signals: &r.signals }).collect();
        if let Some((path, a)) = animation::write(dir, scenario, &series, &options)? {
            if !quiet {
                println!(
                    "animation {}: {} frames at {} fps, {}× real time, {:.1} MB",
                    show::name(&path.file_name().map_or(path.clone(), |n| shown.join(n)).display().to_string()),
                    a.frames,
                    a.fps,
                    a.speed,
                    a.gif.len() as f64 / 1e6
                );
            }
        }
        Ok(())
    }
}
