//! Statistics of the population study: descriptive statistics of a metric over replicates, the
//! Student-t confidence interval of a paired mean difference, and the three-outcome decision of
//! a claim against a practical-significance margin.
//!
//! **Paired design.** Every controller of a study scenario runs on the same replicates (the
//! same drawn robot, reference, initial-pose offset, disturbance times and sizes, noise seed), so the comparison of two
//! controllers uses the per-replicate differences `dᵢ = aᵢ − bᵢ`, which removes the variation
//! the replicates share.
//!
//! **Interval.** The two-sided `1 − α` interval of the mean difference is
//! `d̄ ± t_{1−α/2, n−1} s_d / √n` (Student 1908; e.g. Montgomery & Runger, *Applied Statistics
//! and Probability for Engineers*, §10-4 "paired t"), with `s_d` the sample standard deviation
//! of the differences. The t quantile is computed here from the regularised incomplete beta
//! function (continued fraction, Lentz's method; Press et al., *Numerical Recipes* 3rd ed.
//! §6.4), to 1e-10.
//!
//! **Decision** ([`decide`]). A difference counts only if it exceeds the margin `m`:
//! - a *lower* claim ("a has a lower error than b") is reproduced when the whole interval lies
//!   below `−m`, refuted when it lies above `+m`, inconclusive otherwise;
//! - a *not-higher* claim ("a is not worse than b", non-inferiority) is reproduced when the
//!   whole interval lies below `+m`, refuted when it lies above `+m`, inconclusive otherwise.
//!
//! So an interval inside `(−m, m)` — a real but practically irrelevant difference — does not
//! decide a superiority claim, and a claim that rests on several comparisons uses intervals at
//! the Bonferroni level `1 − α/k` ([`bonferroni`]), so that "all reproduced" and "one refuted"
//! each hold at `1 − α` for the claim as a whole.
//!
//! **Failed runs count** ([`Completion`], [`decide_failures`]). A run that diverges is evidence
//! against the controller that ran it, not a missing value: dropping its pair would favour the
//! row that fails. So a comparison looks at the failures first. With `n` replicates, `s` of them
//! where only the subject failed and `o` where only the opponent failed:
//! - `s − o > share · n` (default share 5 %: two or more net failures of 20): **refuted** — a
//!   controller that fails where the other completes neither tracks better nor as well;
//! - `o − s > share · n`: **reproduced** — the opponent fails where the subject completes;
//! - otherwise the comparison is judged on the pairs where both completed, as above (fewer than
//!   two such pairs: inconclusive).
//!
//! Replicates where both failed, or whose scenario was invalid for both, carry no information on
//! the difference and count in neither `s` nor `o`. Every comparison reports these counts.

use serde::Serialize;

/// What a comparison asserts about the difference `a − b` of a metric where lower is better.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Claim {
    /// `a` is lower than `b` by more than the margin (superiority).
    #[default]
    Lower,
    /// `a` is not higher than `b` by more than the margin (non-inferiority).
    NotHigher,
}

/// The outcome of a claim.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Outcome {
    /// The interval clears the margin on the claim's side.
    Reproduced,
    /// The interval clears the margin on the other side.
    Refuted,
    /// Neither (or the numbers are missing).
    #[default]
    Inconclusive,
}

impl Outcome {
    /// `reproduced`, `refuted` or `inconclusive`.
    pub fn label(self) -> &'static str {
        match self {
            Outcome::Reproduced => "reproduced",
            Outcome::Refuted => "refuted",
            Outcome::Inconclusive => "inconclusive",
        }
    }

    /// The outcome of a claim that needs every one of `parts`: reproduced when all are, refuted
    /// when one is, inconclusive otherwise (and for no parts).
    pub fn all(parts: impl IntoIterator<Item = Outcome>) -> Outcome {
        let mut any = false;
        let mut all_reproduced = true;
        for p in parts {
            any = true;
            match p {
                Outcome::Refuted => return Outcome::Refuted,
                Outcome::Reproduced => {}
                Outcome::Inconclusive => all_reproduced = false,
            }
        }
        if any && all_reproduced {
            Outcome::Reproduced
        } else {
            Outcome::Inconclusive
        }
    }
}

/// The practical-significance margin: a difference counts only if it exceeds
/// `max(absolute, relative · |reference|)`, the reference being the opponent's mean.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Margin {
    /// Absolute part, in the metric's unit (m for errors). Default 1 mm.
    pub absolute: f64,
    /// Relative part, a fraction of the opponent's mean. Default 0.10.
    pub relative: f64,
}

impl Default for Margin {
    fn default() -> Self {
        Self { absolute: 1e-3, relative: 0.10 }
    }
}

impl Margin {
    /// The margin for an opponent whose mean is `reference`.
    pub fn of(&self, reference: f64) -> f64 {
        self.absolute.max(self.relative * reference.abs())
    }
}

/// Descriptive statistics of a sample.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Describe {
    /// Number of values.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (`n − 1` in the denominator; 0 for one value).
    pub std: f64,
    /// Median.
    pub median: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// 5th and 95th percentiles (linear interpolation between order statistics, Hyndman &
    /// Fan 1996 definition 7, numpy's default).
    pub p5: f64,
    /// See `p5`.
    pub p95: f64,
}

impl Describe {
    /// The statistics of the finite values of `values` (`None` when there are none).
    pub fn of(values: &[f64]) -> Option<Self> {
        let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let mean = v.iter().sum::<f64>() / n as f64;
        let std = if n > 1 { (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt() } else { 0.0 };
        Some(Self { n, mean, std, median: quantile(&v, 0.5), min: v[0], max: v[n - 1], p5: quantile(&v, 0.05), p95: quantile(&v, 0.95) })
    }
}

/// The `q` quantile (0 ≤ q ≤ 1) of non-empty sorted values: linear interpolation between order
/// statistics, `x[h]` at `h = (n − 1) q` (Hyndman & Fan 1996 definition 7; R's and NumPy's
/// default).
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * q;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// The confidence interval of a paired mean difference.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PairedInterval {
    /// Number of pairs.
    pub n: usize,
    /// Mean of `a`.
    pub mean_a: f64,
    /// Mean of `b`.
    pub mean_b: f64,
    /// Mean difference `a − b`.
    pub diff: f64,
    /// Standard deviation of the differences.
    pub std_diff: f64,
    /// Lower bound.
    pub low: f64,
    /// Upper bound.
    pub high: f64,
    /// Confidence level, e.g. 0.95.
    pub confidence: f64,
    /// Pairs where `a < b`.
    pub a_lower: usize,
}

/// The two-sided Student-t interval at `confidence` of the mean of `a − b` over the pairs where
/// both are finite. `None` with fewer than two such pairs.
pub fn paired_t(a: &[f64], b: &[f64], confidence: f64) -> Option<PairedInterval> {
    let pairs: Vec<(f64, f64)> = a.iter().zip(b).map(|(x, y)| (*x, *y)).filter(|(x, y)| x.is_finite() && y.is_finite()).collect();
    let n = pairs.len();
    if n < 2 || !(0.0..1.0).contains(&confidence) {
        return None;
    }
    let d: Vec<f64> = pairs.iter().map(|(x, y)| x - y).collect();
    let diff = d.iter().sum::<f64>() / n as f64;
    let std_diff = (d.iter().map(|x| (x - diff).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    let half = t_quantile(0.5 + confidence / 2.0, (n - 1) as f64) * std_diff / (n as f64).sqrt();
    Some(PairedInterval {
        n,
        mean_a: pairs.iter().map(|p| p.0).sum::<f64>() / n as f64,
        mean_b: pairs.iter().map(|p| p.1).sum::<f64>() / n as f64,
        diff,
        std_diff,
        low: diff - half,
        high: diff + half,
        confidence,
        a_lower: pairs.iter().filter(|(x, y)| x < y).count(),
    })
}

/// Default share of the replicates by which one controller's failures must exceed the other's
/// to decide a comparison (module docs).
pub const FAILURE_SHARE: f64 = 0.05;

/// How the runs of a paired comparison ended, per replicate.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Completion {
    /// Replicates.
    pub replicates: usize,
    /// Replicates the subject completed.
    pub subject_completed: usize,
    /// Replicates the opponent completed.
    pub opponent_completed: usize,
    /// Replicates where the subject failed (diverged) and the opponent completed.
    pub subject_only_failed: usize,
    /// Replicates where the opponent failed and the subject completed.
    pub opponent_only_failed: usize,
    /// Replicates where both failed.
    pub both_failed: usize,
}

/// How one run of a replicate ended, for [`Completion::of`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RunEnd {
    /// All ticks ran.
    Completed,
    /// The controller's run failed (diverged, or stopped by a limit of the scenario).
    Failed,
    /// The replicate's scenario was invalid: the run says nothing about the controller.
    NotRun,
}

impl Completion {
    /// The counts of paired runs: `subject[i]` and `opponent[i]` are replicate `i`'s.
    pub fn of(subject: &[RunEnd], opponent: &[RunEnd]) -> Self {
        let mut c = Completion { replicates: subject.len().max(opponent.len()), ..Completion::default() };
        c.subject_completed = subject.iter().filter(|e| **e == RunEnd::Completed).count();
        c.opponent_completed = opponent.iter().filter(|e| **e == RunEnd::Completed).count();
        for (a, b) in subject.iter().zip(opponent) {
            match (a, b) {
                (RunEnd::Failed, RunEnd::Completed) => c.subject_only_failed += 1,
                (RunEnd::Completed, RunEnd::Failed) => c.opponent_only_failed += 1,
                (RunEnd::Failed, RunEnd::Failed) => c.both_failed += 1,
                _ => {}
            }
        }
        c
    }

    /// Whether any run of either controller failed.
    pub fn any_failed(&self) -> bool {
        self.subject_only_failed + self.opponent_only_failed + self.both_failed > 0
    }
}

/// What decided a comparison.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DecidedBy {
    /// One controller failed in more replicates than the other, by more than the share.
    Failures,
    /// The paired interval of the metric over the replicates both completed.
    Errors,
}

/// The outcome decided by the failures alone (module docs), or `None` when the net failures are
/// within `share` of the replicates and the errors of the completed pairs decide.
pub fn decide_failures(c: &Completion, share: f64) -> Option<Outcome> {
    let net = c.subject_only_failed as f64 - c.opponent_only_failed as f64;
    let limit = share * c.replicates as f64;
    if net > limit {
        Some(Outcome::Refuted)
    } else if -net > limit {
        Some(Outcome::Reproduced)
    } else {
        None
    }
}

/// The per-comparison confidence level that gives `family` for `k` comparisons (Bonferroni):
/// `1 − (1 − family)/k`.
pub fn bonferroni(family: f64, k: usize) -> f64 {
    1.0 - (1.0 - family) / k.max(1) as f64
}

/// The outcome of `claim` on the interval `[low, high]` of `a − b` with margin `margin` (module
/// docs).
pub fn decide(low: f64, high: f64, margin: f64, claim: Claim) -> Outcome {
    if !(low.is_finite() && high.is_finite() && margin.is_finite()) {
        return Outcome::Inconclusive;
    }
    let threshold = match claim {
        Claim::Lower => -margin,
        Claim::NotHigher => margin,
    };
    if high < threshold {
        Outcome::Reproduced
    } else if low > margin {
        Outcome::Refuted
    } else {
        Outcome::Inconclusive
    }
}

/// `ln Γ(x)` for `x > 0` (Lanczos, g = 7, 9 terms; relative error below 1e-15).
fn ln_gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Γ(x)Γ(1−x) = π / sin(πx).
        return (std::f64::consts::PI / (std::f64::consts::PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = G[0];
    let t = x + 7.5;
    for (i, g) in G.iter().enumerate().skip(1) {
        a += g / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// The continued fraction of the incomplete beta function (Lentz's method).
fn beta_cf(a: f64, b: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..=300 {
        let m = m as f64;
        let m2 = 2.0 * m;
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        d = if d.abs() < TINY { TINY } else { d };
        c = 1.0 + aa / c;
        c = if c.abs() < TINY { TINY } else { c };
        d = 1.0 / d;
        h *= d * c;
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        d = if d.abs() < TINY { TINY } else { d };
        c = 1.0 + aa / c;
        c = if c.abs() < TINY { TINY } else { c };
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < 1e-15 {
            break;
        }
    }
    h
}

/// The regularised incomplete beta function `I_x(a, b)`.
fn inc_beta(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    if x < (a + 1.0) / (a + b + 2.0) {
        ln_front.exp() * beta_cf(a, b, x) / a
    } else {
        1.0 - ln_front.exp() * beta_cf(b, a, 1.0 - x) / b
    }
}

/// The CDF of Student's t distribution with `df` degrees of freedom at `t`.
pub fn t_cdf(t: f64, df: f64) -> f64 {
    let tail = 0.5 * inc_beta(df / 2.0, 0.5, df / (df + t * t));
    if t >= 0.0 {
        1.0 - tail
    } else {
        tail
    }
}

/// The `p` quantile of Student's t distribution with `df > 0` degrees of freedom (bisection on
/// [`t_cdf`] to 1e-12; `p` in (0, 1)).
pub fn t_quantile(p: f64, df: f64) -> f64 {
    if p == 0.5 {
        return 0.0;
    }
    if p < 0.5 {
        return -t_quantile(1.0 - p, df);
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    while t_cdf(hi, df) < p && hi < 1e12 {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if t_cdf(mid, df) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-12 * hi.max(1.0) {
            break;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Tabulated two-sided critical values (e.g. NIST/SEMATECH e-Handbook, Table 1.3.6.7.2).
    #[test]
    fn t_quantiles_match_tables() {
        for (p, df, want) in [
            (0.975, 1.0, 12.706_204_7),
            (0.975, 2.0, 4.302_652_7),
            (0.975, 5.0, 2.570_581_8),
            (0.975, 19.0, 2.093_024_1),
            (0.995, 10.0, 3.169_272_7),
            (0.95, 30.0, 1.697_260_9),
            (0.975, 1e6, 1.959_966_0),
        ] {
            let got = t_quantile(p, df);
            assert!((got - want).abs() < 2e-6 * want, "t({p}, {df}) = {got}, table {want}");
            assert!((t_cdf(got, df) - p).abs() < 1e-10);
            assert!((t_quantile(1.0 - p, df) + got).abs() < 1e-9);
        }
        // One degree of freedom is the Cauchy distribution: F(t) = 1/2 + atan(t)/π.
        for t in [-3.0, -0.5, 0.0, 0.7, 10.0] {
            assert!((t_cdf(t, 1.0) - (0.5 + f64::atan(t) / std::f64::consts::PI)).abs() < 1e-12);
        }
    }

    #[test]
    fn paired_interval_of_known_differences() {
        // d = 1, 2, 3, 4, 5: mean 3, s = √2.5, half width t(0.975, 4) s/√5 = 2.776445 · 0.707107.
        let a = [2.0, 4.0, 6.0, 8.0, 10.0];
        let b = [1.0, 2.0, 3.0, 4.0, 5.0];
        let ci = paired_t(&a, &b, 0.95).unwrap();
        assert_eq!(ci.n, 5);
        assert!((ci.diff - 3.0).abs() < 1e-12);
        let half = 2.776_445_1 * (2.5f64).sqrt() / 5f64.sqrt();
        assert!((ci.low - (3.0 - half)).abs() < 1e-6 && (ci.high - (3.0 + half)).abs() < 1e-6, "{ci:?}");
        assert_eq!(ci.a_lower, 0);
        // Non-finite pairs are dropped; fewer than two pairs give no interval.
        assert_eq!(paired_t(&[1.0, f64::NAN, 3.0], &[0.0, 1.0, 1.0], 0.95).unwrap().n, 2);
        assert!(paired_t(&[1.0], &[0.0], 0.95).is_none());
    }

    /// The interval covers the true mean difference at about its nominal rate (Monte-Carlo over
    /// normal differences with a fixed seed): 95 % ± 3 standard errors of a binomial over 4000.
    #[test]
    fn paired_interval_has_its_coverage() {
        let mut rng = wmr_core::rng::SplitMix64::new(7);
        let trials = 4000;
        let mut covered = 0;
        for _ in 0..trials {
            let a: Vec<f64> = (0..8).map(|_| 1.0 + 0.3 * rng.normal()).collect();
            let b: Vec<f64> = (0..8).map(|_| 0.0).collect();
            let ci = paired_t(&a, &b, 0.95).unwrap();
            covered += usize::from(ci.low <= 1.0 && 1.0 <= ci.high);
        }
        let rate = covered as f64 / trials as f64;
        let se = (0.95 * 0.05 / trials as f64).sqrt();
        assert!((rate - 0.95).abs() < 3.0 * se, "coverage {rate}");
    }

    #[test]
    fn decisions_need_the_margin() {
        let m = 1e-3;
        // Clearly lower, clearly higher, inside the margin, straddling it.
        assert_eq!(decide(-5e-3, -2e-3, m, Claim::Lower), Outcome::Reproduced);
        assert_eq!(decide(2e-3, 5e-3, m, Claim::Lower), Outcome::Refuted);
        assert_eq!(decide(-4e-4, -3e-4, m, Claim::Lower), Outcome::Inconclusive);
        assert_eq!(decide(-3e-3, -5e-4, m, Claim::Lower), Outcome::Inconclusive);
        // Non-inferiority: a tiny excess is fine, a large one refutes.
        assert_eq!(decide(-1e-4, 5e-4, m, Claim::NotHigher), Outcome::Reproduced);
        assert_eq!(decide(2e-3, 3e-3, m, Claim::NotHigher), Outcome::Refuted);
        assert_eq!(decide(5e-4, 2e-3, m, Claim::NotHigher), Outcome::Inconclusive);
        assert_eq!(decide(f64::NAN, 1.0, m, Claim::Lower), Outcome::Inconclusive);
        assert_eq!(Margin::default().of(0.0205), 0.00205);
        assert_eq!(Margin::default().of(2e-6), 1e-3);
        assert_eq!(Outcome::all([Outcome::Reproduced, Outcome::Reproduced]), Outcome::Reproduced);
        assert_eq!(Outcome::all([Outcome::Reproduced, Outcome::Inconclusive]), Outcome::Inconclusive);
        assert_eq!(Outcome::all([Outcome::Inconclusive, Outcome::Refuted]), Outcome::Refuted);
        assert_eq!(Outcome::all([]), Outcome::Inconclusive);
        assert!((bonferroni(0.95, 10) - 0.995).abs() < 1e-15);
    }

    /// A controller that fails where the other completes loses, whatever the errors of the pairs
    /// left; failures within the share leave the decision to the completed pairs.
    #[test]
    fn failures_decide_beyond_the_share() {
        use RunEnd::{Completed as C, Failed as F, NotRun as N};
        let all = |e: RunEnd| vec![e; 20];
        // The subject fails everywhere, the opponent nowhere: refuted.
        let c = Completion::of(&all(F), &all(C));
        assert_eq!((c.subject_completed, c.opponent_completed, c.subject_only_failed), (0, 20, 20));
        assert_eq!(decide_failures(&c, FAILURE_SHARE), Some(Outcome::Refuted));
        // 13 of 20 against none: refuted; reversed roles: reproduced.
        let mut s = all(C);
        s[..13].fill(F);
        assert_eq!(decide_failures(&Completion::of(&s, &all(C)), FAILURE_SHARE), Some(Outcome::Refuted));
        assert_eq!(decide_failures(&Completion::of(&all(C), &s), FAILURE_SHARE), Some(Outcome::Reproduced));
        // One failure of 20 is within 5 %; two are not.
        let mut one = all(C);
        one[3] = F;
        assert_eq!(decide_failures(&Completion::of(&one, &all(C)), FAILURE_SHARE), None);
        one[4] = F;
        assert_eq!(decide_failures(&Completion::of(&one, &all(C)), FAILURE_SHARE), Some(Outcome::Refuted));
        // Failures of both in the same replicates, or invalid replicates, decide nothing.
        let c = Completion::of(&s, &s);
        assert_eq!((c.both_failed, c.subject_only_failed, c.opponent_only_failed), (13, 0, 0));
        assert_eq!(decide_failures(&c, FAILURE_SHARE), None);
        assert_eq!(decide_failures(&Completion::of(&all(N), &all(C)), FAILURE_SHARE), None);
        // Net failures: 5 against 4 is within the share.
        let (mut a, mut b) = (all(C), all(C));
        a[..5].fill(F);
        b[10..14].fill(F);
        assert_eq!(decide_failures(&Completion::of(&a, &b), FAILURE_SHARE), None);
    }

    #[test]
    fn descriptive_statistics() {
        let d = Describe::of(&[3.0, 1.0, 2.0, f64::NAN, 4.0]).unwrap();
        assert_eq!((d.n, d.mean, d.median, d.min, d.max), (4, 2.5, 2.5, 1.0, 4.0));
        assert!((d.std - (5.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert!((d.p5 - 1.15).abs() < 1e-12 && (d.p95 - 3.85).abs() < 1e-12);
        assert!(Describe::of(&[f64::NAN]).is_none());
    }
}
