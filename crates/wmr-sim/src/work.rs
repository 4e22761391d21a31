//! Work estimates: how much a command will compute, checked before it starts.
//!
//! A typo such as `duration = 2e6` (for 20 s), `samples = 1e6` or `epochs = 1e7` must not start
//! a job that runs for days. Every command that simulates or trains estimates its work first and
//! refuses, with the estimate and how to proceed, when it is above a documented limit, unless the
//! user passes `--allow-long` (`docs/sweeps.md`, "Limits").
//!
//! **Simulation work** is counted in plant steps: a run of `N` control ticks with `n` plant steps
//! per tick is `N·n` steps (about `duration / plant_step`; with Dormand–Prince the nominal count,
//! its adaptive steps are not known in advance), times the runs the command does (controllers,
//! points, replicates, evaluations). A closed-loop step costs 0.2–0.7 µs on one core
//! (`docs/performance.md`: 1.5–6·10⁶ steps/s), so [`MAX_PLANT_STEPS`] = 10¹⁰ steps is about
//! 1–2 core-hours: roughly half an hour to an hour on a two-core laptop, minutes on a
//! workstation. Sweeps count the points of their shard only, so a cluster job split with
//! `--shard` is checked per task.
//!
//! **Training work** is counted in sample evaluations of one hidden unit per epoch:
//! `epochs × (training + validation samples) × hidden units`. One such unit of work costs about
//! 25 ns (`docs/training.md`: 1.8 ms per epoch for 5400 samples at 10 hidden units), so
//! [`MAX_TRAINING_WORK`] = 10¹¹ is about 40 minutes on one core.

/// Largest estimated number of plant steps a command runs without `--allow-long` (10¹⁰: about
/// 1–2 core-hours at 1.5–6·10⁶ steps/s).
pub const MAX_PLANT_STEPS: u64 = 10_000_000_000;

/// Largest estimated training work, `epochs × samples × hidden units`, without `--allow-long`
/// (10¹¹: about 40 minutes on one core).
pub const MAX_TRAINING_WORK: u64 = 100_000_000_000;

/// Steps per second of one core used to turn an estimate into time in messages (a middle value
/// of `docs/performance.md`'s 1.5–6·10⁶).
pub const STEPS_PER_CORE_SECOND: f64 = 3e6;

/// A command's estimated work is above its limit.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct TooMuchWork {
    /// The estimate, in the limit's unit.
    pub estimate: u64,
    /// The limit it exceeds.
    pub limit: u64,
    /// The whole message: what, the estimate and how it was made, the limit, how to proceed.
    pub message: String,
}

/// Refuses simulation work of `steps` plant steps above [`MAX_PLANT_STEPS`] unless `allow`.
/// `what` names the job ("wmr sweep s.toml"), `detail` says how the estimate was made
/// ("200 points × 2 replicates × 3 controllers × 20000 steps a run"), `smaller` how to make it
/// smaller.
pub fn check_plant_steps(what: &str, steps: u64, detail: &str, smaller: &str, allow: bool) -> Result<(), TooMuchWork> {
    if allow || steps <= MAX_PLANT_STEPS {
        return Ok(());
    }
    let hours = steps as f64 / STEPS_PER_CORE_SECOND / 3600.0;
    Err(TooMuchWork {
        estimate: steps,
        limit: MAX_PLANT_STEPS,
        message: format!(
            "{what}: would simulate about {:.2e} plant steps ({detail}), about {} core-hours at {:.0e} steps/s per core; \
             the limit without --allow-long is {:.0e} steps. Pass --allow-long to run it anyway, or {smaller}",
            steps as f64,
            sig3(hours),
            STEPS_PER_CORE_SECOND,
            MAX_PLANT_STEPS as f64
        ),
    })
}

/// Refuses training work `epochs × samples × hidden` above [`MAX_TRAINING_WORK`] unless `allow`.
pub fn check_training(what: &str, epochs: u64, samples: u64, hidden: u64, allow: bool) -> Result<(), TooMuchWork> {
    let work = epochs.saturating_mul(samples).saturating_mul(hidden);
    if allow || work <= MAX_TRAINING_WORK {
        return Ok(());
    }
    Err(TooMuchWork {
        estimate: work,
        limit: MAX_TRAINING_WORK,
        message: format!(
            "{what}: would do about {:.2e} units of training work ({epochs} epochs × {samples} samples × {hidden} hidden units), \
             about {} hours on one core; the limit without --allow-long is {:.0e}. Pass --allow-long to train anyway, \
             or lower --epochs or --hidden, or train on fewer or shorter logs",
            work as f64,
            sig3(work as f64 * 25e-9 / 3600.0),
            MAX_TRAINING_WORK as f64
        ),
    })
}

/// Plant steps of one run of a scenario with this `[simulation]` section, the unit of
/// [`check_plant_steps`]: control ticks × plant steps per tick (the nominal count with
/// Dormand–Prince), the count
/// [`Prepared::plant_steps`](crate::runner::Prepared::plant_steps) gives once the scenario is
/// prepared. A section whose `control_period` is not a whole multiple of `plant_step` (which
/// does not prepare) counts one plant step a tick.
pub fn plant_steps(sim: &crate::scenario::SimulationSpec) -> u64 {
    sim.ticks().saturating_mul(sim.substeps().unwrap_or(1))
}

/// `x` to three significant digits, in plain notation.
fn sig3(x: f64) -> String {
    format!("{x:.2e}").parse::<f64>().map_or_else(|_| x.to_string(), |v| v.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_refuse_above_and_allow_below_or_with_the_flag() {
        assert!(check_plant_steps("x", MAX_PLANT_STEPS, "d", "s", false).is_ok());
        let e = check_plant_steps("wmr run big.toml", MAX_PLANT_STEPS + 1, "3 controllers × 1 steps", "shorten it", false).unwrap_err();
        assert!(e.message.contains("wmr run big.toml") && e.message.contains("--allow-long") && e.message.contains("shorten it"), "{e}");
        assert!(e.message.contains("1.00e10") && e.message.contains("1e10"), "{e}");
        assert!(check_plant_steps("x", u64::MAX, "d", "s", true).is_ok());
        assert!(check_training("t", 300, 10_000, 10, false).is_ok());
        let e = check_training("wmr train", 1_000_000, 1_000_000, 64, false).unwrap_err();
        assert!(e.message.contains("--allow-long") && e.message.contains("--epochs"), "{e}");
        assert!(check_training("t", u64::MAX, u64::MAX, 64, true).is_ok());
    }

    #[test]
    fn plant_steps_count_what_a_prepared_run_counts() {
        for (name, _) in crate::scenario::BUILTIN {
            let s = crate::scenario::builtin(name).unwrap().unwrap();
            let steps = plant_steps(&s.scenario.simulation);
            assert_eq!(steps, crate::runner::Prepared::new(s).unwrap().plant_steps(), "{name}");
        }
    }
}
