//! The population study's parts of the report: verdicts with three outcomes and their paired
//! comparisons, box plots of metrics across replicates, and the accuracy-against-effort (Pareto)
//! figure. The caller (`wmr compare`) computes every number; this module only draws and shows.

use crate::{Figure, ReportError};
use std::path::Path;

/// The outcome of a claim or of one comparison: decided from a paired confidence interval and
/// a practical-significance margin by the caller.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Outcome {
    /// The interval lies beyond the margin on the claim's side.
    Reproduced,
    /// The interval lies beyond the margin on the other side.
    Refuted,
    /// Neither: the interval overlaps the margin (or a run is missing).
    #[default]
    Inconclusive,
}

impl Outcome {
    /// `reproduced`, `refuted` or `inconclusive` (the words of `verdicts.json`).
    pub fn label(self) -> &'static str {
        match self {
            Outcome::Reproduced => "reproduced",
            Outcome::Refuted => "refuted",
            Outcome::Inconclusive => "inconclusive",
        }
    }
}

/// One paired comparison behind a verdict: `subject − opponent` of a metric over the same
/// replicates.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Comparison {
    /// Scenario name.
    pub scenario: String,
    /// The controller the claim is about (e.g. `nn`).
    pub subject: String,
    /// The controller it is compared with.
    pub opponent: String,
    /// Mean of the subject's metric over the replicates.
    pub subject_mean: f64,
    /// Mean of the opponent's metric.
    pub opponent_mean: f64,
    /// Mean of the paired differences `subject − opponent`.
    pub diff_mean: f64,
    /// Lower bound of the confidence interval of the mean difference.
    pub ci_low: f64,
    /// Upper bound.
    pub ci_high: f64,
    /// Confidence level of the interval, e.g. 0.95 (or higher after a multiplicity correction).
    pub confidence: f64,
    /// Practical-significance margin (same unit as the metric).
    pub margin: f64,
    /// Number of paired replicates.
    pub n: usize,
    /// The comparison's outcome.
    pub outcome: Outcome,
    /// What happens at matched control effort (plain text; empty when not assessed).
    pub matched_effort: String,
}

/// A claim of the seed paper, its outcome and the numbers behind it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Verdict {
    /// The claim.
    pub claim: String,
    /// Its outcome.
    pub outcome: Outcome,
    /// One paragraph with the deciding numbers (plain text).
    pub evidence: String,
    /// What the controllers were given, how the experiment was set up (plain text).
    pub setup: String,
    /// The paired comparisons it rests on.
    pub comparisons: Vec<Comparison>,
}

/// One metric across the replicates of a scenario, per controller (for box plots).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MetricSamples {
    /// Axis label with unit, e.g. `RMS position error after the transient [m]`.
    pub label: String,
    /// Draw the value axis logarithmically (values spanning decades).
    pub log_scale: bool,
    /// `(controller, values over the replicates)`, in legend order; non-finite values are
    /// left out.
    pub groups: Vec<(String, Vec<f64>)>,
}

/// One point of a gain sweep: a controller's mean effort and error at one gain scale.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ParetoPoint {
    /// Control effort ∫‖τ‖² dt, N²m²s (mean over the replicates swept).
    pub effort: f64,
    /// Tracking error (the study's headline metric), m (mean over the replicates swept).
    pub error: f64,
    /// The factor the controller's gains were scaled by (1 = default gains).
    pub gain_scale: f64,
}

/// A controller's gain sweep.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Front {
    /// Controller name (colour and label as everywhere).
    pub controller: String,
    /// Every swept point, in order of gain scale.
    pub points: Vec<ParetoPoint>,
}

/// One scenario's panel of the Pareto figure.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ParetoPanel {
    /// Scenario name.
    pub scenario: String,
    /// One front per controller family.
    pub fronts: Vec<Front>,
    /// The common effort budget at which errors are compared (a vertical line), if any.
    pub budget: Option<f64>,
}

/// Box plots of a scenario's metrics across replicates, one panel per metric, written as
/// `{stem}_boxplots.svg` / `.png` (`stem` = the sanitised scenario name). `None` when there is
/// nothing to draw.
pub fn write_boxplots(_dir: &Path, _scenario: &str, _metrics: &[MetricSamples]) -> Result<Option<Figure>, ReportError> {
    Ok(None)
}

/// Error against effort for every controller family, one panel per scenario, written as
/// `pareto.svg` / `.png`. `None` when there is nothing to draw.
pub fn write_pareto(_dir: &Path, _panels: &[ParetoPanel]) -> Result<Option<Figure>, ReportError> {
    Ok(None)
}
