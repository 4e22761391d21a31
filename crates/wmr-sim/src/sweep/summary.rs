//! The summary of a runs file: per controller, run counts and statistics of every metric
//! ([`summarize`], [`Summary`]).

use super::runs::{io_err, RunsFile};
use super::{RowStatus, SweepError};
use crate::io::{csv_field, split_csv_line};
use crate::metrics::{Metrics, METRICS_COUNT};
use std::fmt::Write as _;
use std::io::BufRead;
use std::path::Path;

/// Statistics of one metric of one controller over its completed runs (non-finite and empty
/// values left out).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Stat {
    /// Number of values.
    pub n: u64,
    /// Mean.
    pub mean: f64,
    /// Median (p50).
    pub median: f64,
    /// 5th percentile.
    pub p5: f64,
    /// 95th percentile.
    pub p95: f64,
}

impl Stat {
    /// Statistics of `v` (sorted in place). Percentiles interpolate linearly between order
    /// statistics (Hyndman & Fan 1996 definition 7, numpy's default): `q(p) = x[⌊h⌋] + (h −
    /// ⌊h⌋)(x[⌊h⌋+1] − x[⌊h⌋])`, `h = (n − 1) p`. NaN for an empty set.
    pub fn of(v: &mut [f64]) -> Self {
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let q = |p: f64| {
            if n == 0 {
                return f64::NAN;
            }
            let h = (n - 1) as f64 * p;
            let lo = h.floor() as usize;
            let hi = (lo + 1).min(n - 1);
            v[lo] + (h - lo as f64) * (v[hi] - v[lo])
        };
        let mean = if n == 0 { f64::NAN } else { v.iter().sum::<f64>() / n as f64 };
        Stat { n: n as u64, mean, median: q(0.5), p5: q(0.05), p95: q(0.95) }
    }
}

/// The summary of one controller.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ControllerSummary {
    /// Controller (run) name.
    pub controller: String,
    /// Completed runs.
    pub completed: u64,
    /// Diverged runs.
    pub diverged: u64,
    /// Invalid runs.
    pub invalid: u64,
    /// Per metric (in [`Metrics::NAMES`] order): statistics over the completed runs.
    pub metrics: Vec<(String, Stat)>,
}

/// The summary of a runs file: per controller, counts and statistics of every metric.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Summary {
    /// Sweep hash (from the runs file).
    pub sweep_hash: String,
    /// Controllers in order of first appearance.
    pub controllers: Vec<ControllerSummary>,
}

/// Memory the summary may use for metric values at once; larger files take several passes.
const SUMMARY_BUDGET_BYTES: u64 = 64 << 20;

/// Summarises a runs file (complete or merged). Exact percentiles need the values, so metric
/// columns are read in as many passes over the file as keep them under 64 MiB at once.
pub fn summarize(path: &Path) -> Result<Summary, SweepError> {
    let bad = |reason: String| SweepError::Conflict { path: path.to_path_buf(), reason };
    let file = RunsFile::open(path)?;
    let col = |name: &str| file.column(name);
    let (c_ctrl, c_status) = (col("controller")?, col("status")?);
    let c_metrics: Vec<usize> = Metrics::NAMES.iter().map(|n| col(n)).collect::<Result<_, _>>()?;
    let (prov_hash, mut r) = (file.provenance.hash, file.reader);
    // Pass 0: counts.
    let mut order: Vec<String> = Vec::new();
    let mut counts: Vec<[u64; 3]> = Vec::new();
    let mut line = String::new();
    let mut completed_rows = 0u64;
    loop {
        line.clear();
        if r.read_line(&mut line).map_err(io_err(path))? == 0 {
            break;
        }
        let f = split_csv_line(line.trim_end_matches('\n'));
        let (Some(c), Some(s)) = (f.get(c_ctrl), f.get(c_status).and_then(|s| RowStatus::from_label(s))) else {
            return Err(bad(format!("has a malformed row: {}", line.trim_end())));
        };
        let k = match order.iter().position(|o| o == c) {
            Some(k) => k,
            None => {
                order.push(c.clone());
                counts.push([0; 3]);
                order.len() - 1
            }
        };
        counts[k][s as usize] += 1;
        completed_rows += u64::from(s == RowStatus::Completed);
    }
    let per_pass = (SUMMARY_BUDGET_BYTES / (8 * completed_rows.max(1))).clamp(1, METRICS_COUNT as u64) as usize;
    let mut stats: Vec<Vec<(String, Stat)>> = vec![Vec::new(); order.len()];
    for first in (0..METRICS_COUNT).step_by(per_pass) {
        let cols = first..(first + per_pass).min(METRICS_COUNT);
        let mut values: Vec<Vec<Vec<f64>>> = vec![vec![Vec::new(); cols.len()]; order.len()];
        let mut r = RunsFile::open(path)?.reader;
        loop {
            line.clear();
            if r.read_line(&mut line).map_err(io_err(path))? == 0 {
                break;
            }
            let f = split_csv_line(line.trim_end_matches('\n'));
            if f.get(c_status).map(String::as_str) != Some("completed") {
                continue;
            }
            let Some(k) = f.get(c_ctrl).and_then(|c| order.iter().position(|o| o == c)) else {
                return Err(bad("changed while it was being summarised".into()));
            };
            for (j, m) in cols.clone().enumerate() {
                if let Some(x) = f.get(c_metrics[m]).and_then(|s| s.parse::<f64>().ok()).filter(|x| x.is_finite()) {
                    values[k][j].push(x);
                }
            }
        }
        for (k, per_ctrl) in values.iter_mut().enumerate() {
            for (j, m) in cols.clone().enumerate() {
                stats[k].push((Metrics::NAMES[m].to_string(), Stat::of(&mut per_ctrl[j])));
            }
        }
    }
    let controllers = order
        .into_iter()
        .zip(counts)
        .zip(stats)
        .map(|((controller, [completed, diverged, invalid]), metrics)| ControllerSummary {
            controller,
            completed,
            diverged,
            invalid,
            metrics,
        })
        .collect();
    Ok(Summary { sweep_hash: prov_hash, controllers })
}

impl Summary {
    /// CSV: `controller,metric,completed,diverged,invalid,n,mean,median,p5,p95`, one line per
    /// controller and metric (empty statistics for metrics without values).
    pub fn to_csv(&self) -> String {
        let mut s = String::from("controller,metric,completed,diverged,invalid,n,mean,median,p5,p95\n");
        for c in &self.controllers {
            for (m, st) in &c.metrics {
                let _ = write!(s, "{},{m},{},{},{},{}", csv_field(&c.controller), c.completed, c.diverged, c.invalid, st.n);
                for x in [st.mean, st.median, st.p5, st.p95] {
                    s.push(',');
                    if st.n > 0 {
                        let _ = write!(s, "{x}");
                    }
                }
                s.push('\n');
            }
        }
        s
    }

    /// JSON: `{"sweep_hash": …, "controllers": [{"controller", "completed", "diverged",
    /// "invalid", "metrics": {NAME: {"n", "mean", "median", "p5", "p95"}}}]}` (null for no value).
    pub fn to_json(&self) -> String {
        let controllers: Vec<serde_json::Value> = self
            .controllers
            .iter()
            .map(|c| {
                let metrics: serde_json::Map<String, serde_json::Value> =
                    c.metrics.iter().map(|(m, st)| (m.clone(), serde_json::to_value(st).unwrap_or_default())).collect();
                serde_json::json!({
                    "controller": c.controller, "completed": c.completed, "diverged": c.diverged, "invalid": c.invalid,
                    "metrics": metrics,
                })
            })
            .collect();
        let v = serde_json::json!({ "sweep_hash": self.sweep_hash, "controllers": controllers });
        serde_json::to_string_pretty(&v).unwrap_or_default() + "\n"
    }

    /// An aligned plain-text table: a count line per controller, then the statistics of every
    /// metric that has values.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let w = self.controllers.iter().map(|c| c.controller.len()).max().unwrap_or(10).max(10);
        let _ = writeln!(s, "{:<w$}  {:>9}  {:>8}  {:>7}", "controller", "completed", "diverged", "invalid");
        for c in &self.controllers {
            let _ = writeln!(s, "{:<w$}  {:>9}  {:>8}  {:>7}", c.controller, c.completed, c.diverged, c.invalid);
        }
        let mw = Metrics::NAMES.iter().map(|n| n.len()).max().unwrap_or(10);
        for c in &self.controllers {
            let _ = writeln!(s, "\n{:<mw$}  {:>7}  {:>11}  {:>11}  {:>11}  {:>11}", c.controller, "n", "mean", "median", "p5", "p95");
            for (m, st) in c.metrics.iter().filter(|(_, st)| st.n > 0) {
                let _ = writeln!(
                    s,
                    "{m:<mw$}  {:>7}  {:>11}  {:>11}  {:>11}  {:>11}",
                    st.n,
                    sig(st.mean),
                    sig(st.median),
                    sig(st.p5),
                    sig(st.p95)
                );
            }
        }
        s
    }
}

/// Five significant digits, fixed or exponent form.
fn sig(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let e = x.abs().log10().floor();
    if (-3.0..6.0).contains(&e) {
        format!("{:.*}", (4.0 - e).max(0.0) as usize, x)
    } else {
        format!("{x:.4e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_follow_definition_7() {
        let mut v: Vec<f64> = (1..=11).map(f64::from).rev().collect();
        let s = Stat::of(&mut v);
        assert_eq!((s.n, s.mean, s.median), (11, 6.0, 6.0));
        assert!((s.p5 - 1.5).abs() < 1e-12 && (s.p95 - 10.5).abs() < 1e-12, "{s:?}");
        assert!(Stat::of(&mut []).median.is_nan());
    }
}
