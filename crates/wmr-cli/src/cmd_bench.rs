//! `wmr bench`: closed-loop steps per second of each controller on one core.
//!
//! Each controller of the scenario — every kind of the registry with its default parameters
//! when the scenario lists none, as the built-in `line` (the default) does — runs the whole
//! scenario (20 s at 1 kHz by default) on the calling thread, repeated until `--min-time` has passed. Without `--metrics`
//! nothing consumes the log rows, so none are built ([`wmr_sim::run::simulate_unlogged`]); with
//! it every row goes through the streaming metrics, as in a sweep. One line per controller:
//!
//! `bench NAME steps_per_s=… best_steps_per_s=… us_per_step=… ticks=… runs=… wall_s=… scenario=… actuators=… metrics=…`
//!
//! `steps_per_s` is the mean over the runs (control ticks; at 1 kHz with h = T_c one tick is one
//! RK4 plant step), `best_steps_per_s` that of the fastest run, `us_per_step` the mean wall time
//! of one closed-loop tick in µs (controller, plant and, with `--metrics`, the row's metrics: for
//! the `mpc` kind, essentially its QP solve).

use crate::{show, CliError, Outcome};
use std::hint::black_box;
use std::time::Instant;
use wmr_core::actuator::Actuator;
use wmr_core::control::Controller;
use wmr_sim::edit::{parse_table, scenario_table, set_value, KeyPath};
use wmr_sim::metrics::MetricsAccumulator;
use wmr_sim::registry::Registry;
use wmr_sim::runner::Prepared;

/// Arguments of `wmr bench`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scenario file or built-in name whose controllers are timed.
    #[arg(default_value = "line")]
    pub scenario: String,
    /// Simulated duration of each run, s (overrides the scenario's).
    #[arg(long, default_value_t = 20.0)]
    pub duration: f64,
    /// Only these controllers (names, comma-separated; default all of the scenario's).
    #[arg(long, value_delimiter = ',')]
    pub controllers: Vec<String>,
    /// Also compute each run's metrics from its log rows (what a sweep does per run).
    #[arg(long)]
    pub metrics: bool,
    /// Repeat each controller's run until at least this much wall time has passed, s.
    #[arg(long, default_value_t = 1.0)]
    pub min_time: f64,
    /// Run even when one run of every controller is above the work limit (10^10 plant steps;
    /// docs/sweeps.md).
    #[arg(long)]
    pub allow_long: bool,
    /// No progress bar (the result lines are printed in any case).
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn main(args: Args, registry: &Registry) -> Result<Outcome, CliError> {
    if !(args.duration.is_finite() && args.duration > 0.0) {
        return Err(format!("--duration {}: expected a finite number of seconds > 0", args.duration).into());
    }
    if !(args.min_time.is_finite() && args.min_time >= 0.0) {
        return Err(format!("--min-time {}: expected a finite number of seconds >= 0", args.min_time).into());
    }
    let loaded = show::warned(wmr_sim::scenario::load_any_with(&args.scenario, registry)?);
    let lists_controllers = !loaded.scenario.controllers.is_empty();
    let mut table = scenario_table(&loaded)?;
    set_value(&mut table, &KeyPath::parse("simulation.duration")?, toml_float(args.duration))?;
    let mut loaded = parse_table(&table, &loaded.origin, &loaded.base_dir.clone(), &loaded.registry)?;
    if !lists_controllers {
        loaded.scenario.controllers = wmr_sim::scenario::ControllerSpec::every_kind(&loaded.registry);
    }
    let name = show::name(&loaded.scenario.name).into_owned();
    let p = Prepared::new(loaded)?;
    let names: Vec<&str> = p.controllers.iter().map(|(s, _)| s.name()).collect();
    for c in &args.controllers {
        if !names.contains(&c.as_str()) {
            return Err(format!("--controllers: `{c}` is not a controller of {} (it has {})", args.scenario, names.join(", ")).into());
        }
    }
    let timed = p.controllers.iter().filter(|(s, _)| args.controllers.is_empty() || args.controllers.iter().any(|c| c == s.name())).count();
    wmr_sim::work::check_plant_steps(
        &format!("wmr bench {}", args.scenario),
        p.plant_steps().saturating_mul(timed as u64),
        &format!("at least one run of {timed} controllers × {} plant steps", p.plant_steps()),
        "lower --duration",
        args.allow_long,
    )?;
    // Between runs only: drawing never overlaps a timed run.
    let bar = crate::progress::bar(timed as u64, "controllers", args.quiet);
    let actuators = match p.setup.plant.actuator {
        Actuator::Ideal => "ideal",
        Actuator::Motor(_) => "dc_motor",
    };
    for (spec, ctrl) in &p.controllers {
        if !args.controllers.is_empty() && !args.controllers.iter().any(|c| c == spec.name()) {
            continue;
        }
        let observer = wmr_sim::build::observer(&p.loaded, spec);
        let settings = p.metrics_settings().with_signals(ctrl.signals());
        let mut runs = 0u64;
        let mut ticks_total = 0u64;
        let mut best = 0.0f64;
        let start = Instant::now();
        loop {
            let mut c = ctrl.clone();
            let t0 = Instant::now();
            let summary = if args.metrics {
                let mut acc = MetricsAccumulator::new(settings);
                let s = c.simulate(&p.setup, observer, |row| {
                    acc.push(row);
                    Ok::<(), std::convert::Infallible>(())
                });
                black_box(acc.finish());
                s.unwrap_or_else(|e| match e {})
            } else {
                c.simulate_unlogged(&p.setup)
            };
            let dt = t0.elapsed().as_secs_f64();
            black_box(&summary);
            best = best.max(summary.ticks as f64 / dt);
            runs += 1;
            ticks_total += summary.ticks;
            if start.elapsed().as_secs_f64() >= args.min_time {
                break;
            }
        }
        let wall = start.elapsed().as_secs_f64();
        bar.inc(1);
        bar.suspend(|| println!(
            "bench {} steps_per_s={:.0} best_steps_per_s={best:.0} us_per_step={:.3} ticks={} runs={runs} wall_s={wall:.4} scenario={name} actuators={actuators} metrics={}",
            show::name(spec.name()),
            ticks_total as f64 / wall,
            1e6 * wall / ticks_total as f64,
            p.setup.ticks,
            if args.metrics { "on" } else { "off" }
        ));
    }
    bar.finish_and_clear();
    Ok(Outcome::Ok)
}

fn toml_float(x: f64) -> wmr_sim::edit::TomlValue {
    wmr_sim::edit::TomlValue::Float(x)
}
