//! The points of a sweep and their runs: point `i`'s axis values (grid coordinates and random
//! draws), the simulation seed of each replicate, the point's scenario, running it
//! ([`Sweep::run_point`]) into rows, and the work estimate of a shard's runs.

use super::{Draw, Shard, Sweep};
use crate::diag::Seg;
use crate::edit::{parse_table, set_value, KeyPath};
use crate::error::{InputError, InputIssue};
use crate::metrics::Metrics;
use crate::run::RunStatus;
use crate::runner::{Prepared, RunOptions};
use crate::scenario::LoadedScenario;
use wmr_core::rng::SplitMix64;

impl Sweep {
    /// The parameters of point `i` (`i < points()`): one value per axis.
    pub fn point(&self, i: u64) -> Vec<toml::Value> {
        let cell = i / self.samples;
        let sample = i % self.samples;
        let mut coords = vec![0u64; self.axes.len()];
        let mut rem = cell;
        for &(a, n) in self.grid.iter().rev() {
            coords[a] = rem % n;
            rem /= n;
        }
        let mut rng = SplitMix64::for_stream(self.seed, if self.common_random_numbers { sample } else { i });
        self.axes
            .iter()
            .enumerate()
            .map(|(j, a)| match &a.draw {
                Draw::Grid(v) => v[coords[j] as usize].clone(),
                Draw::Uniform { min, max } => a.value_of(uniform_between(&mut rng, *min, *max)),
                Draw::Normal { mean, std } => a.value_of(mean + std * rng.normal()),
                Draw::LogUniform { min, max } => a.value_of(uniform_between(&mut rng, min.ln(), max.ln()).exp().clamp(*min, *max)),
            })
            .collect()
    }

    /// Estimated work of the runs of `shard` ([`crate::work`]): `(runs, plant steps a run)`,
    /// runs = the shard's points × replicates × selected controllers. Plant steps a run are the
    /// base's ([`crate::work::plant_steps`]) or, when an axis sets `simulation.duration` or
    /// `simulation.plant_step`, about `E[duration] · E[1/plant_step]` over the axis' values
    /// (the mean over a grid's values, or over a distribution).
    pub fn work_estimate(&self, shard: Shard) -> (u64, u64) {
        let runs = shard.len(self.points).saturating_mul(self.rows_per_point());
        let sim = &self.base.scenario.simulation;
        let base_steps = crate::work::plant_steps(sim);
        let is = |k: &KeyPath, name: &str| k.segments() == [Seg::Key("simulation".into()), Seg::Key(name.into())];
        let mean_of = |name: &str, f: &dyn Fn(f64) -> f64, dist_mean: &dyn Fn(&Draw) -> Option<f64>| -> Option<f64> {
            let a = self.axes.iter().find(|a| a.keys.iter().any(|k| is(k, name)))?;
            match &a.draw {
                Draw::Grid(v) => {
                    let xs: Vec<f64> =
                        v.iter().filter_map(|x| x.as_float().or_else(|| x.as_integer().map(|i| i as f64))).filter(|x| *x > 0.0).collect();
                    (!xs.is_empty()).then(|| xs.iter().map(|&x| f(x)).sum::<f64>() / xs.len() as f64)
                }
                d => dist_mean(d),
            }
        };
        // E[duration] and E[1/plant_step] of the distributions (only positive values run).
        let duration = mean_of("duration", &|x| x, &|d| match *d {
            Draw::Uniform { min, max } => Some(0.5 * (min.max(0.0) + max.max(0.0))),
            Draw::LogUniform { min, max } => Some((max - min) / (max / min).ln()),
            Draw::Normal { mean, .. } => Some(mean.max(0.0)),
            Draw::Grid(_) => None,
        });
        let rate = mean_of("plant_step", &|x| 1.0 / x, &|d| match *d {
            Draw::Uniform { min, max } if min > 0.0 => Some((max / min).ln() / (max - min)),
            Draw::LogUniform { min, max } => Some((1.0 / min - 1.0 / max) / (max / min).ln()),
            Draw::Normal { mean, .. } if mean > 0.0 => Some(1.0 / mean),
            _ => None,
        });
        let steps = if duration.is_none() && rate.is_none() {
            base_steps
        } else {
            let e = duration.unwrap_or(sim.duration) * rate.unwrap_or(1.0 / sim.plant_step);
            if e.is_finite() {
                e.round().max(0.0) as u64
            } else {
                u64::MAX
            }
        };
        (runs, steps)
    }

    /// Refuses a shard whose [`work_estimate`](Self::work_estimate) is more than
    /// [`crate::work::MAX_PLANT_STEPS`] plant steps, unless `allow` (`--allow-long`).
    pub fn check_work(&self, shard: Shard, what: &str, allow: bool) -> Result<(), crate::work::TooMuchWork> {
        let (runs, steps) = self.work_estimate(shard);
        crate::work::check_plant_steps(
            what,
            runs.saturating_mul(steps),
            &format!(
                "{} points × {} replicates × {} controllers = {runs} runs × about {steps} plant steps a run",
                shard.len(self.points),
                self.replicates(),
                self.controllers.len()
            ),
            "make the sweep smaller (fewer points, seeds or controllers, shorter runs), or split it with --shard I/N",
            allow,
        )
    }

    /// The simulation seed of replicate `r` of point `i` (`None`: the base scenario's own).
    pub fn run_seed(&self, i: u64, r: u64) -> Option<u64> {
        let n = self.seeds?;
        let stream = if self.common_random_numbers { i % self.samples } else { i };
        Some(SplitMix64::for_stream(!self.seed, stream.wrapping_mul(n).wrapping_add(r)).next_u64() >> 1)
    }

    /// The scenario of point `i`, validated (an error is the reason the point is invalid).
    pub fn scenario(&self, i: u64) -> Result<LoadedScenario, InputError> {
        let mut t = self.base_table.clone();
        for (a, v) in self.axes.iter().zip(self.point(i)) {
            for k in &a.keys {
                set_value(&mut t, k, v.clone()).map_err(|e| {
                    InputError::one(
                        format!("{} point {i}", self.origin),
                        InputIssue { key: k.to_string(), value: Some(v.to_string()), expected: e, line: None },
                    )
                })?;
            }
        }
        parse_table(&t, &format!("{} point {i}", self.origin), &self.base.base_dir, &self.base.registry)
    }

    /// Runs every replicate and selected controller of point `i`.
    pub fn run_point(&self, i: u64) -> PointResult {
        let params = self.point(i);
        let scenario = self.scenario(i);
        let mut rows = Vec::with_capacity(self.rows_per_point() as usize);
        for r in 0..self.replicates() {
            let seed = self.run_seed(i, r);
            let prepared = scenario.as_ref().map_err(|e| e.to_string()).and_then(|s| {
                let mut s = s.clone();
                if let Some(seed) = seed {
                    s.scenario.simulation.seed = seed;
                }
                Prepared::new(s).map_err(|e| e.to_string())
            });
            let seed_used = seed.unwrap_or(self.base.scenario.simulation.seed);
            match prepared {
                Err(msg) => {
                    for (_, name) in &self.controllers {
                        rows.push(RunRow {
                            replicate: r,
                            seed: seed_used,
                            controller: name.clone(),
                            status: RowStatus::Invalid,
                            metrics: None,
                            message: one_line(&msg),
                        });
                    }
                }
                Ok(p) => {
                    let seed_used = p.loaded.scenario.simulation.seed;
                    for (c, base_name) in &self.controllers {
                        let name = p.controllers.get(*c).map_or(base_name.clone(), |(s, _)| s.name().to_string());
                        let row = match p.controllers.get(*c).map(|_| p.run(*c, &RunOptions::default())) {
                            Some(Ok(rec)) => {
                                let (status, message) = match &rec.status {
                                    RunStatus::Completed => (RowStatus::Completed, String::new()),
                                    d @ RunStatus::Diverged { .. } => (RowStatus::Diverged, d.to_string()),
                                };
                                RunRow { replicate: r, seed: seed_used, controller: name, status, metrics: Some(rec.metrics), message }
                            }
                            Some(Err(e)) => RunRow {
                                replicate: r,
                                seed: seed_used,
                                controller: name,
                                status: RowStatus::Invalid,
                                metrics: None,
                                message: one_line(&e.to_string()),
                            },
                            None => RunRow {
                                replicate: r,
                                seed: seed_used,
                                controller: name,
                                status: RowStatus::Invalid,
                                metrics: None,
                                message: format!("the point's scenario has no controller {c}"),
                            },
                        };
                        rows.push(row);
                    }
                }
            }
        }
        PointResult { index: i, params, rows }
    }
}

/// A draw uniform in `[lo, hi]` (finite bounds, `lo ≤ hi`), always finite and inside the
/// bounds: `lo + (hi − lo)·u` when the width is finite (the draws of every earlier version),
/// else `lo·(1 − u) + hi·u`, which cannot overflow (`hi − lo` does for bounds near ±f64::MAX);
/// rounding is clamped back into `[lo, hi]`.
fn uniform_between(rng: &mut SplitMix64, lo: f64, hi: f64) -> f64 {
    let u = rng.uniform();
    let w = hi - lo;
    let x = if w.is_finite() { lo + w * u } else { lo * (1.0 - u) + hi * u };
    x.clamp(lo, hi)
}

/// Largest |z| a Box–Muller draw ([`SplitMix64::normal`]) can reach: `√(−2 ln 2⁻⁵³) ≈ 8.57`,
/// rounded up. A normal axis is accepted only when `mean ± NORMAL_REACH·std` is finite.
pub const NORMAL_REACH: f64 = 9.0;

fn one_line(s: &str) -> String {
    s.lines().map(str::trim).filter(|l| !l.is_empty()).collect::<Vec<_>>().join("; ")
}

/// How a run of a sweep ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum RowStatus {
    /// All ticks ran.
    Completed,
    /// The run diverged (the message says when and why); metrics cover the rows up to it.
    Diverged,
    /// The point's scenario is invalid (the message says why); no metrics.
    Invalid,
}

impl RowStatus {
    /// `completed`, `diverged` or `invalid`.
    pub fn label(&self) -> &'static str {
        match self {
            RowStatus::Completed => "completed",
            RowStatus::Diverged => "diverged",
            RowStatus::Invalid => "invalid",
        }
    }

    /// Parses a label.
    pub fn from_label(s: &str) -> Option<Self> {
        match s {
            "completed" => Some(RowStatus::Completed),
            "diverged" => Some(RowStatus::Diverged),
            "invalid" => Some(RowStatus::Invalid),
            _ => None,
        }
    }
}

/// One run of a sweep point.
#[derive(Clone, Debug, PartialEq)]
pub struct RunRow {
    /// Replicate number, 0-based.
    pub replicate: u64,
    /// The `simulation.seed` it ran with.
    pub seed: u64,
    /// Controller (run) name.
    pub controller: String,
    /// How it ended.
    pub status: RowStatus,
    /// Its metrics (`None` for invalid points).
    pub metrics: Option<Metrics>,
    /// Why it diverged or is invalid; empty when completed.
    pub message: String,
}

/// Every run of one point.
#[derive(Clone, Debug, PartialEq)]
pub struct PointResult {
    /// Point index.
    pub index: u64,
    /// The value of each axis.
    pub params: Vec<toml::Value>,
    /// Rows in output order (replicate-major, then controllers).
    pub rows: Vec<RunRow>,
}
