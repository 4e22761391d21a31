//! Metrics of one run, computed streaming from its log rows.
//!
//! A [`MetricsAccumulator`] takes the run's [`LogRow`]s one at a time ([`push`]), in increasing
//! time, and keeps only running sums and maxima: a fixed-size `Copy` struct, no allocation, so a
//! Monte-Carlo sweep never has to store a log. [`finish`] turns the sums into [`Metrics`].
//!
//! **Discretisation: left rectangles (zero-order hold).** Row `k` stands for the interval
//! `[t_k, t_{k+1})` over which its command was held (§8 of the model page), so every time
//! integral is `∫ f dt ≈ Σ_k f_k Δ_k` with `Δ_k = t_{k+1} − t_k` taken from the actual row
//! times, and the last row weighted by the control period `T_c` of the settings. Time-weighted
//! means (RMS, fractions) divide by `Σ_k Δ_k`. Times inside a run are measured from its first row,
//! `τ_k = t_k − t_0` (equal to `t_k` for simulated runs, which start at 0).
//!
//! The definitions, units and what `None` means are listed in `docs/metrics.md`; the field list of
//! [`Metrics`] (names and order of the CSV/JSON columns) is written once, in this file.
//!
//! [`push`]: MetricsAccumulator::push
//! [`finish`]: MetricsAccumulator::finish

use crate::log::LogRow;
use std::io::{self, Write};
use wmr_core::wrap_angle;

pub use crate::scoring::{MetricsSettings, DEFAULT_SETTLING_TOLERANCE, DEFAULT_STEADY_STATE_FRACTION, DEFAULT_TRANSIENT_FRACTION};

/// A metric's value as the optional number written to tables (`None`: undefined for this run).
trait MetricValue {
    fn value(&self) -> Option<f64>;
}

impl MetricValue for f64 {
    fn value(&self) -> Option<f64> {
        Some(*self)
    }
}

impl MetricValue for Option<f64> {
    fn value(&self) -> Option<f64> {
        *self
    }
}

/// Declares [`Metrics`] once and derives from the same list its column names, CSV header and
/// field values, so names and order cannot drift apart.
macro_rules! metrics_struct {
    (@header $first:ident $(, $rest:ident)*) => {
        concat!(stringify!($first) $(, ",", stringify!($rest))*)
    };
    ($(#[$sm:meta])* pub struct $name:ident { $( $(#[$fm:meta])* pub $f:ident : $t:ty, )+ }) => {
        $(#[$sm])*
        pub struct $name {
            $( $(#[$fm])* pub $f: $t, )+
        }

        /// Number of metrics (columns) in [`Metrics`].
        pub const METRICS_COUNT: usize = [$(stringify!($f)),+].len();

        impl $name {
            /// Column names, in output order (the field names, which are also the JSON keys).
            pub const NAMES: [&'static str; METRICS_COUNT] = [$(stringify!($f)),+];

            /// The CSV header: [`NAMES`](Self::NAMES) joined by commas (no newline).
            pub const CSV_HEADER: &'static str = metrics_struct!(@header $($f),+);

            /// `(name, value)` of every metric, in output order; `None` where the metric is
            /// undefined for this run (see each field).
            pub fn fields(&self) -> [(&'static str, Option<f64>); METRICS_COUNT] {
                [$((stringify!($f), MetricValue::value(&self.$f))),+]
            }
        }
    };
}

metrics_struct! {
    /// The metrics of one run (definitions, units and discretisation in `docs/metrics.md`).
    ///
    /// `e_p = √(e_x² + e_y²)` is the position error (m) of each row; integrals are left-rectangle
    /// sums `Σ f_k Δ_k`, RMS values `√(Σ f_k² Δ_k / Σ Δ_k)`, times relative to the first row.
    /// Non-finite errors are not hidden: a NaN error row makes the sums and maxima NaN.
    /// With no rows at all, integrals are 0 and RMS values, maxima and fractions NaN.
    #[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
    #[allow(non_snake_case)] // units keep their capitals (N·m), as in the log's CSV header
    pub struct Metrics {
        /// Time covered by the rows, `Σ Δ_k`, s (the duration, unless the run stopped early).
        pub logged_time_s: f64,
        /// RMS position error `√(Σ e_p² Δ / Σ Δ)`, m.
        pub pos_rms_m: f64,
        /// Largest position error `max_k e_p`, m.
        pub pos_max_m: f64,
        /// IAE `Σ e_p Δ`, m·s.
        pub pos_iae_m_s: f64,
        /// ISE `Σ e_p² Δ`, m²·s.
        pub pos_ise_m2_s: f64,
        /// ITAE `Σ τ_k e_p Δ` (τ_k = t_k − t_0), m·s².
        pub pos_itae_m_s2: f64,
        /// RMS position error over the rows with `τ_k ≥ transient`, m; `None` if there are none
        /// (the run stopped before the transient ended).
        pub pos_rms_after_transient_m: Option<f64>,
        /// Settling time, s: the `τ_k` of the first row of the final stretch of rows with
        /// `e_p ≤ settling_tolerance`; 0 if every row is inside; `None` if the last row is outside
        /// (never settles).
        pub settling_time_s: Option<f64>,
        /// Steady-state error: time-weighted mean of `e_p` over the final window, m; `None` if no
        /// row lies in the window (the run stopped early).
        pub ss_pos_mean_m: Option<f64>,
        /// Largest `e_p` over the final window, m; `None` as for `ss_pos_mean_m`.
        pub ss_pos_max_m: Option<f64>,
        /// RMS of the wrapped heading error `|e_θ|`, rad.
        pub heading_rms_rad: f64,
        /// Largest wrapped heading error `max_k |e_θ|`, rad (at most π).
        pub heading_max_rad: f64,
        /// RMS of the forward-speed component of `e_c = v_c − ν`, m/s, over the rows where it is
        /// not NaN; `None` if it is NaN on every row (open-loop runs).
        pub ec_v_rms_mps: Option<f64>,
        /// RMS of the yaw-rate component of `e_c`, rad/s; `None` as for `ec_v_rms_mps`.
        pub ec_omega_rms_radps: Option<f64>,
        /// Control effort `Σ (τ_R² + τ_L²) Δ`, N²·m²·s (delivered wheel torques).
        pub torque_effort_N2m2_s: f64,
        /// Peak wheel torque `max_k max(|τ_R|, |τ_L|)`, N·m.
        pub torque_peak_Nm: f64,
        /// Fraction of the logged time with the `saturated` flag set, `Σ_sat Δ / Σ Δ` (0–1).
        pub saturated_frac: f64,
        /// Fraction of the logged time with some `|τ_i| ≥ torque_limit` (0–1); `None` without a
        /// torque limit in the settings.
        pub torque_limit_frac: Option<f64>,
        /// Largest ‖Ŵ‖_F over the run; `None` if no row has NN diagnostics.
        pub nn_w_norm_max: Option<f64>,
        /// Largest ‖V̂‖_F over the run; `None` if no row has NN diagnostics.
        pub nn_v_norm_max: Option<f64>,
        /// Largest ‖Ẑ‖_F = √(‖Ŵ‖_F² + ‖V̂‖_F²) over the run (Ẑ = diag(Ŵ, V̂)); `None` if no row has
        /// NN diagnostics.
        pub nn_z_norm_max: Option<f64>,
    }
}

impl Metrics {
    /// The metrics of a whole log at once (a loop of [`MetricsAccumulator::push`]).
    pub fn from_rows<'a>(settings: MetricsSettings, rows: impl IntoIterator<Item = &'a LogRow>) -> Self {
        let mut acc = MetricsAccumulator::new(settings);
        for r in rows {
            acc.push(r);
        }
        acc.finish()
    }

    /// Writes the values as one CSV line under [`CSV_HEADER`](Self::CSV_HEADER), newline
    /// included: shortest round-trip form of each number, `NaN` for NaN, an empty field for `None`.
    pub fn write_csv_row(&self, out: &mut impl Write) -> io::Result<()> {
        for (i, (_, v)) in self.fields().iter().enumerate() {
            if i > 0 {
                out.write_all(b",")?;
            }
            if let Some(x) = v {
                write!(out, "{x}")?;
            }
        }
        out.write_all(b"\n")
    }
}

/// Maximum that propagates NaN (a diverged run must not be hidden; `f64::max` drops NaN).
#[inline]
fn max_nan(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// The integrands of one row, kept until the next row gives its interval `Δ_k`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Sample {
    /// Absolute tick time t_k, s.
    t: f64,
    /// τ_k = t_k − t_0, s.
    tau: f64,
    /// e_p, m.
    ep: f64,
    /// Wrapped e_θ, rad.
    eth: f64,
    /// τ_R² + τ_L², N²·m².
    torque_sq: f64,
    saturated: bool,
    at_limit: bool,
    ec: [f64; 2],
    after_transient: bool,
    in_window: bool,
}

/// A row's interval `Δ_k = t_{k+1} − t_k`: a whole number of row periods `T_c` when it is one
/// to 1e-6 relative (then `Δ_k = n T_c` exactly: the rows of a run are at `t_k = k T_c`, and
/// their differences carry the rounding of `t_k`, up to 4e-12 relative at t = 30 s,
/// T_c = 1 ms), else the difference as it is (hand-made logs).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Interval {
    /// The rectangle's width, s.
    dt: f64,
    /// `Some(n)` when `dt = n T_c`.
    periods: Option<u64>,
}

impl Interval {
    #[inline]
    fn of(dt: f64, period: f64) -> Self {
        let n = (dt / period).round();
        if (1.0..9.0e15).contains(&n) && (n * period - dt).abs() <= 1e-6 * n * period {
            Self { dt: n * period, periods: Some(n as u64) }
        } else {
            Self { dt, periods: None }
        }
    }
}

/// A sum of intervals: the whole row periods counted as an integer, so a time is `n T_c` (one
/// rounding) rather than a floating sum that drifts — 30 000 rows of 1 ms cover exactly 30 s,
/// not 30.000000000000004 s; other intervals are summed as they come.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Span {
    periods: u64,
    rest: f64,
}

impl Span {
    #[inline]
    fn add(&mut self, d: Interval) {
        match d.periods {
            Some(n) => self.periods += n,
            None => self.rest += d.dt,
        }
    }

    /// The time, s.
    #[inline]
    fn get(&self, period: f64) -> f64 {
        self.periods as f64 * period + self.rest
    }
}

/// Running left-rectangle sums (the times as [`Span`]s).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Sums {
    time: Span,
    iae: f64,
    ise: f64,
    itae: f64,
    heading_sq: f64,
    effort: f64,
    sat_time: Span,
    limit_time: Span,
    transient_time: Span,
    transient_ise: f64,
    window_time: Span,
    window_iae: f64,
    ec_time: [Span; 2],
    ec_sq: [f64; 2],
}

impl Sums {
    /// Adds one row's rectangle of width `d`.
    #[inline]
    fn add(&mut self, s: &Sample, d: Interval) {
        let dt = d.dt;
        self.time.add(d);
        self.iae += s.ep * dt;
        self.ise += s.ep * s.ep * dt;
        self.itae += s.tau * s.ep * dt;
        self.heading_sq += s.eth * s.eth * dt;
        self.effort += s.torque_sq * dt;
        if s.saturated {
            self.sat_time.add(d);
        }
        if s.at_limit {
            self.limit_time.add(d);
        }
        if s.after_transient {
            self.transient_time.add(d);
            self.transient_ise += s.ep * s.ep * dt;
        }
        if s.in_window {
            self.window_time.add(d);
            self.window_iae += s.ep * dt;
        }
        for i in 0..2 {
            if !s.ec[i].is_nan() {
                self.ec_time[i].add(d);
                self.ec_sq[i] += s.ec[i] * s.ec[i] * dt;
            }
        }
    }
}

/// Streaming computation of [`Metrics`]: [`push`](Self::push) every row of a run, in increasing
/// time, then [`finish`](Self::finish). Fixed size and `Copy`; `push` allocates nothing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetricsAccumulator {
    settings: MetricsSettings,
    /// τ from which a row counts as after the transient (snapped to the nearest tick).
    transient_from: f64,
    /// τ from which a row is in the steady-state window (snapped to the nearest tick).
    window_from: f64,
    rows: u64,
    t0: f64,
    /// The last row pushed, whose interval is not known yet.
    pending: Option<Sample>,
    sums: Sums,
    pos_max: f64,
    heading_max: f64,
    torque_peak: f64,
    window_rows: u64,
    window_max: f64,
    /// τ of the first row of the current stretch of rows inside the band; `None` while outside.
    settled_since: Option<f64>,
    nn_seen: bool,
    nn_w_max: f64,
    nn_v_max: f64,
    nn_z_max: f64,
}

impl MetricsAccumulator {
    /// An empty accumulator. Window boundaries are snapped to the nearest tick: a row belongs to
    /// a window starting at `τ_w` if `τ_k ≥ τ_w − T_c/2`, so rounding in the row times cannot
    /// move a tick in or out. Both windows keep at least the run's last tick
    /// (`τ = duration − T_c`): the steady-state window is at least `T_c` long and the transient
    /// ends at the latest on that tick.
    pub fn new(settings: MetricsSettings) -> Self {
        let (tc, d) = (settings.control_period, settings.duration);
        let half = 0.5 * tc;
        Self {
            settings,
            transient_from: settings.transient.min(d - tc) - half,
            window_from: d - settings.steady_state_window.max(tc) - half,
            rows: 0,
            t0: 0.0,
            pending: None,
            sums: Sums::default(),
            pos_max: 0.0,
            heading_max: 0.0,
            torque_peak: 0.0,
            window_rows: 0,
            window_max: 0.0,
            settled_since: None,
            nn_seen: false,
            nn_w_max: 0.0,
            nn_v_max: 0.0,
            nn_z_max: 0.0,
        }
    }

    /// The settings this accumulator was built with.
    pub fn settings(&self) -> &MetricsSettings {
        &self.settings
    }

    /// Number of rows pushed so far.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Forgets every row pushed (same settings), for reuse across runs.
    pub fn reset(&mut self) {
        *self = Self::new(self.settings);
    }

    /// Adds the next row of the run. Rows must come in increasing time; the previous row's
    /// rectangle is closed with `Δ = row.t − t_prev`.
    pub fn push(&mut self, row: &LogRow) {
        if self.rows == 0 {
            self.t0 = row.t;
        }
        if let Some(prev) = self.pending {
            let dt = row.t - prev.t;
            debug_assert!(dt > 0.0, "metrics rows must come in increasing time ({} then {})", prev.t, row.t);
            self.sums.add(&prev, Interval::of(dt, self.settings.control_period));
        }
        self.rows += 1;

        let tau = row.t - self.t0;
        let ep = libm::hypot(row.error[0], row.error[1]);
        let eth = wrap_angle(row.error[2]);
        let [tr, tl] = row.torque;
        let peak = max_nan(tr.abs(), tl.abs());
        let at_limit = self.settings.torque_limit.is_some_and(|l| tr.abs() >= l || tl.abs() >= l);
        let in_window = tau >= self.window_from;

        self.pos_max = max_nan(self.pos_max, ep);
        self.heading_max = max_nan(self.heading_max, eth.abs());
        self.torque_peak = max_nan(self.torque_peak, peak);
        if in_window {
            self.window_max = if self.window_rows == 0 { ep } else { max_nan(self.window_max, ep) };
            self.window_rows += 1;
        }
        // NaN compares false: a NaN error counts as outside the band.
        if ep <= self.settings.settling_tolerance {
            self.settled_since.get_or_insert(tau);
        } else {
            self.settled_since = None;
        }
        if let Some([iw, iv]) = self.settings.weight_norm_signals {
            if let (Some(w), Some(v)) = (row.signals.get(iw), row.signals.get(iv)) {
                self.nn_seen = true;
                self.nn_w_max = max_nan(self.nn_w_max, w);
                self.nn_v_max = max_nan(self.nn_v_max, v);
                self.nn_z_max = max_nan(self.nn_z_max, libm::hypot(w, v));
            }
        }

        self.pending = Some(Sample {
            t: row.t,
            tau,
            ep,
            eth,
            torque_sq: tr * tr + tl * tl,
            saturated: row.saturated,
            at_limit,
            ec: row.e_c,
            after_transient: tau >= self.transient_from,
            in_window,
        });
    }

    /// The metrics of the rows pushed so far, the last row weighted by the control period.
    /// Does not consume the accumulator (more rows may follow).
    pub fn finish(&self) -> Metrics {
        let mut s = self.sums;
        let tc = self.settings.control_period;
        if let Some(last) = &self.pending {
            s.add(last, Interval { dt: tc, periods: Some(1) });
        }
        let time = s.time.get(tc);
        let any = self.rows > 0;
        let nan_if_empty = |x: f64| if any { x } else { f64::NAN };
        let nn = |x: f64| self.nn_seen.then_some(x);
        let ec_rms = |i: usize| {
            let t = s.ec_time[i].get(tc);
            (t > 0.0).then(|| (s.ec_sq[i] / t).sqrt())
        };
        let (transient_time, window_time) = (s.transient_time.get(tc), s.window_time.get(tc));
        Metrics {
            logged_time_s: time,
            pos_rms_m: (s.ise / time).sqrt(),
            pos_max_m: nan_if_empty(self.pos_max),
            pos_iae_m_s: s.iae,
            pos_ise_m2_s: s.ise,
            pos_itae_m_s2: s.itae,
            pos_rms_after_transient_m: (transient_time > 0.0).then(|| (s.transient_ise / transient_time).sqrt()),
            settling_time_s: self.settled_since,
            ss_pos_mean_m: (self.window_rows > 0).then(|| s.window_iae / window_time),
            ss_pos_max_m: (self.window_rows > 0).then_some(self.window_max),
            heading_rms_rad: (s.heading_sq / time).sqrt(),
            heading_max_rad: nan_if_empty(self.heading_max),
            ec_v_rms_mps: ec_rms(0),
            ec_omega_rms_radps: ec_rms(1),
            torque_effort_N2m2_s: s.effort,
            torque_peak_Nm: nan_if_empty(self.torque_peak),
            saturated_frac: s.sat_time.get(tc) / time,
            torque_limit_frac: self.settings.torque_limit.map(|_| s.limit_time.get(tc) / time),
            nn_w_norm_max: nn(self.nn_w_max),
            nn_v_norm_max: nn(self.nn_v_max),
            nn_z_norm_max: nn(self.nn_z_max),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::log::SignalValues;
    use core::f64::consts::PI;
    use proptest::prelude::*;

    /// `n` rows at `t_k = k h`, each built by `f(k, t_k)`.
    fn rows(n: usize, h: f64, f: impl Fn(usize, f64) -> LogRow) -> Vec<LogRow> {
        (0..n).map(|k| LogRow { t: k as f64 * h, ..f(k, k as f64 * h) }).collect()
    }

    fn err(ex: f64, ey: f64) -> LogRow {
        LogRow { error: [ex, ey, 0.0], ..Default::default() }
    }

    #[track_caller]
    fn close(a: f64, b: f64, tol: f64) {
        assert!((a - b).abs() <= tol * (1.0 + b.abs()), "{a} vs {b}");
    }

    #[test]
    fn constant_error() {
        // e = (0.3, −0.4): e_p = 0.5 m over 100 ticks of 0.01 s.
        let (n, h) = (100, 0.01);
        let m = Metrics::from_rows(MetricsSettings::new(h, 1.0), &rows(n, h, |_, _| err(0.3, -0.4)));
        close(m.logged_time_s, 1.0, 1e-12);
        close(m.pos_rms_m, 0.5, 1e-12);
        close(m.pos_max_m, 0.5, 1e-12);
        close(m.pos_iae_m_s, 0.5, 1e-12);
        close(m.pos_ise_m2_s, 0.25, 1e-12);
        // ITAE = 0.5 Σ t_k h = 0.5 h² n(n−1)/2.
        close(m.pos_itae_m_s2, 0.5 * h * h * (n * (n - 1)) as f64 / 2.0, 1e-12);
        close(m.pos_rms_after_transient_m.unwrap(), 0.5, 1e-12);
        close(m.ss_pos_mean_m.unwrap(), 0.5, 1e-12);
        close(m.ss_pos_max_m.unwrap(), 0.5, 1e-12);
        assert_eq!(m.settling_time_s, None, "0.5 m never enters the 0.02 m band");
        assert_eq!((m.heading_rms_rad, m.heading_max_rad, m.torque_effort_N2m2_s, m.saturated_frac), (0.0, 0.0, 0.0, 0.0));
    }

    #[test]
    fn linear_ramp_matches_left_rectangle_sums() {
        // e_p = a t (e_x = 0.6 a t, e_y = 0.8 a t), t_k = k h, k = 0..n.
        let (a, h, n) = (0.3, 0.05, 200usize);
        let m = Metrics::from_rows(MetricsSettings::new(h, n as f64 * h), &rows(n, h, |_, t| err(0.6 * a * t, 0.8 * a * t)));
        let nf = n as f64;
        let sum_k = nf * (nf - 1.0) / 2.0; // Σ k
        let sum_k2 = (nf - 1.0) * nf * (2.0 * nf - 1.0) / 6.0; // Σ k²
        close(m.pos_iae_m_s, a * h * h * sum_k, 1e-12); // = a T (T − h)/2 (continuous: a T²/2)
        close(m.pos_ise_m2_s, a * a * h.powi(3) * sum_k2, 1e-12);
        close(m.pos_itae_m_s2, a * h.powi(3) * sum_k2, 1e-12);
        close(m.pos_rms_m, (a * a * h.powi(3) * sum_k2 / (nf * h)).sqrt(), 1e-12);
        close(m.pos_max_m, a * (nf - 1.0) * h, 1e-12);
        // After the transient (k ≥ 40): RMS² = a² h² Σ_{40}^{n−1} k² / (n − 40).
        let k2_after: f64 = (40..n).map(|k| (k * k) as f64).sum();
        close(m.pos_rms_after_transient_m.unwrap(), (a * a * h * h * k2_after / (nf - 40.0)).sqrt(), 1e-12);
        // Steady-state window: the last 20 ticks (k = 180..199), mean a h (180 + 199)/2.
        close(m.ss_pos_mean_m.unwrap(), a * h * (180.0 + 199.0) / 2.0, 1e-12);
        close(m.ss_pos_max_m.unwrap(), a * h * 199.0, 1e-12);
    }

    #[test]
    fn non_uniform_steps_use_left_rectangles_and_tc_for_the_last_row() {
        // Δ = 0.1, 0.2, 0.3, then T_c = 0.1 for the last row.
        let times = [0.0, 0.1, 0.3, 0.6];
        let ep = [1.0, 2.0, 3.0, 4.0];
        let mut acc = MetricsAccumulator::new(MetricsSettings::new(0.1, 0.7));
        for k in 0..4 {
            acc.push(&LogRow { t: times[k], error: [ep[k], 0.0, 0.0], saturated: k == 2, ..Default::default() });
        }
        let m = acc.finish();
        close(m.logged_time_s, 0.7, 1e-12);
        close(m.pos_iae_m_s, 1.0 * 0.1 + 2.0 * 0.2 + 3.0 * 0.3 + 4.0 * 0.1, 1e-12); // 1.8 (trapezoid: 2.05)
        close(m.pos_ise_m2_s, 1.0 * 0.1 + 4.0 * 0.2 + 9.0 * 0.3 + 16.0 * 0.1, 1e-12); // 5.2
        close(m.pos_itae_m_s2, 0.1 * 2.0 * 0.2 + 0.3 * 3.0 * 0.3 + 0.6 * 4.0 * 0.1, 1e-12);
        close(m.saturated_frac, 0.3 / 0.7, 1e-12);
        assert_eq!(acc.rows(), 4);
    }

    #[test]
    fn times_are_relative_to_the_first_row() {
        let (a, h, n) = (0.3, 0.05, 200usize);
        let s = MetricsSettings::new(h, n as f64 * h);
        let base = rows(n, h, |_, t| err(a * t, 0.0));
        let shifted: Vec<LogRow> = base.iter().map(|r| LogRow { t: r.t + 7.0, ..*r }).collect();
        let (m0, m1) = (Metrics::from_rows(s, &base), Metrics::from_rows(s, &shifted));
        close(m1.pos_itae_m_s2, m0.pos_itae_m_s2, 1e-9);
        close(m1.ss_pos_mean_m.unwrap(), m0.ss_pos_mean_m.unwrap(), 1e-12);
        close(m1.pos_rms_after_transient_m.unwrap(), m0.pos_rms_after_transient_m.unwrap(), 1e-12);
    }

    #[test]
    fn exponential_decay_settles_at_ln_20_within_one_tick() {
        let h = 0.01;
        let mut s = MetricsSettings::new(h, 6.0);
        s.settling_tolerance = 0.05;
        let m = Metrics::from_rows(s, &rows(600, h, |_, t| err((-t).exp(), 0.0)));
        let ts = m.settling_time_s.unwrap();
        assert!(ts >= 20f64.ln() && ts < 20f64.ln() + h, "{ts}");
        close(ts, 3.0, 1e-12); // first tick ≥ ln 20 = 2.9957
    }

    #[test]
    fn leaving_the_band_late_moves_settling_to_the_later_reentry() {
        let h = 0.01;
        let mut s = MetricsSettings::new(h, 6.0);
        s.settling_tolerance = 0.05;
        let r = rows(600, h, |k, t| err(if (350..380).contains(&k) { 0.1 } else { (-t).exp() }, 0.0));
        let m = Metrics::from_rows(s, &r);
        assert_eq!(m.settling_time_s, Some(r[380].t));
    }

    #[test]
    fn never_settling_is_none_and_settled_from_the_start_is_zero() {
        let h = 0.01;
        let mut s = MetricsSettings::new(h, 6.0);
        s.settling_tolerance = 0.05;
        // Decays, but the last row is outside again.
        let m = Metrics::from_rows(s, &rows(600, h, |k, t| err(if k == 599 { 0.1 } else { (-t).exp() }, 0.0)));
        assert_eq!(m.settling_time_s, None);
        // A persistent oscillation of 0.1 m.
        let m = Metrics::from_rows(s, &rows(600, h, |_, t| err(0.1 * t.cos(), 0.1 * t.sin())));
        assert_eq!(m.settling_time_s, None);
        // On the band's edge from the start (closed band).
        let m = Metrics::from_rows(s, &rows(600, h, |_, _| err(0.03, 0.04)));
        assert_eq!(m.settling_time_s, Some(0.0));
    }

    #[test]
    fn heading_error_is_wrapped() {
        // Raw e_θ: 0.5, 2π − 0.3 (→ −0.3), π + 0.1 (→ −π + 0.1), −2π + 0.5 (→ 0.5).
        let raw = [0.5, 2.0 * PI - 0.3, PI + 0.1, -2.0 * PI + 0.5];
        let h = 0.1;
        let r = rows(40, h, |k, _| LogRow { error: [0.0, 0.0, raw[k % 4]], ..Default::default() });
        let m = Metrics::from_rows(MetricsSettings::new(h, 4.0), &r);
        close(m.heading_max_rad, PI - 0.1, 1e-12);
        close(m.heading_rms_rad, ((0.25 + 0.09 + (PI - 0.1).powi(2) + 0.25) / 4.0).sqrt(), 1e-12);
    }

    #[test]
    fn torque_effort_peak_and_limit() {
        // 50 ticks at τ = (3, −4) N·m, then 50 at (1, 2), h = 0.02 s.
        let h = 0.02;
        let r = rows(100, h, |k, _| LogRow { torque: if k < 50 { [3.0, -4.0] } else { [1.0, 2.0] }, ..Default::default() });
        let mut s = MetricsSettings::new(h, 2.0);
        let m = Metrics::from_rows(s, &r);
        close(m.torque_effort_N2m2_s, 50.0 * 25.0 * h + 50.0 * 5.0 * h, 1e-12); // 30
        close(m.torque_peak_Nm, 4.0, 1e-15);
        assert_eq!(m.torque_limit_frac, None);
        s.torque_limit = Some(2.5);
        close(Metrics::from_rows(s, &r).torque_limit_frac.unwrap(), 0.5, 1e-12);
        s.torque_limit = Some(2.0); // |τ_L| = 2 is at the limit
        close(Metrics::from_rows(s, &r).torque_limit_frac.unwrap(), 1.0, 1e-12);
    }

    #[test]
    fn saturation_fraction_is_time_weighted() {
        let h = 0.01;
        let r = rows(100, h, |k, _| LogRow { saturated: k % 4 == 1, ..Default::default() });
        close(Metrics::from_rows(MetricsSettings::new(h, 1.0), &r).saturated_frac, 0.25, 1e-12);
    }

    #[test]
    fn nn_norm_maxima() {
        // Signals in the NN's order (w_norm first, v_norm second); a row without them is skipped.
        let d = |w: f64, v: f64| SignalValues::from_slice(&[w, v, 9.0]);
        let diags = [d(3.0, 4.0), SignalValues::default(), d(4.5, 0.0), d(0.0, 4.8), d(1.0, 1.0)];
        let h = 0.01;
        let r = rows(5, h, |k, _| LogRow { signals: diags[k], ..Default::default() });
        let nn = MetricsSettings::new(h, 0.05).with_signals(&wmr_core::control::nn::NN_SIGNALS);
        let m = Metrics::from_rows(nn, &r);
        close(m.nn_w_norm_max.unwrap(), 4.5, 1e-15);
        close(m.nn_v_norm_max.unwrap(), 4.8, 1e-15);
        close(m.nn_z_norm_max.unwrap(), 5.0, 1e-15);
        let m = Metrics::from_rows(MetricsSettings::new(h, 0.05), &rows(5, h, |_, _| LogRow::default()));
        assert_eq!((m.nn_w_norm_max, m.nn_v_norm_max, m.nn_z_norm_max), (None, None, None));
        // Signals present, but the settings do not say they are weight norms.
        let m = Metrics::from_rows(MetricsSettings::new(h, 0.05), &r);
        assert_eq!((m.nn_w_norm_max, m.nn_v_norm_max, m.nn_z_norm_max), (None, None, None));
    }

    #[test]
    fn nan_velocity_error_is_ignored_or_none() {
        let h = 0.01;
        let s = MetricsSettings::new(h, 1.0);
        let m = Metrics::from_rows(s, &rows(100, h, |_, _| LogRow { e_c: [f64::NAN; 2], ..Default::default() }));
        assert_eq!((m.ec_v_rms_mps, m.ec_omega_rms_radps), (None, None));
        // NaN on the first half, (0.1, −0.2) then: RMS over the finite rows only.
        let r = rows(100, h, |k, _| LogRow { e_c: if k < 50 { [f64::NAN; 2] } else { [0.1, -0.2] }, ..Default::default() });
        let m = Metrics::from_rows(s, &r);
        close(m.ec_v_rms_mps.unwrap(), 0.1, 1e-12);
        close(m.ec_omega_rms_radps.unwrap(), 0.2, 1e-12);
        // Components are independent.
        let m = Metrics::from_rows(s, &rows(10, h, |_, _| LogRow { e_c: [0.3, f64::NAN], ..Default::default() }));
        assert_eq!((m.ec_v_rms_mps.map(|x| (x - 0.3).abs() < 1e-12), m.ec_omega_rms_radps), (Some(true), None));
    }

    #[test]
    fn steady_state_window_and_transient() {
        // e_p = 1 for k < 20, 0.5 for 20 ≤ k < 90, 0.2 for k ≥ 90; 100 ticks of 0.01 s.
        let h = 0.01;
        let r = rows(100, h, |k, _| {
            err(
                if k < 20 {
                    1.0
                } else if k < 90 {
                    0.5
                } else {
                    0.2
                },
                0.0,
            )
        });
        let m = Metrics::from_rows(MetricsSettings::new(h, 1.0), &r);
        close(m.ss_pos_mean_m.unwrap(), 0.2, 1e-12);
        close(m.ss_pos_max_m.unwrap(), 0.2, 1e-12);
        close(m.pos_rms_after_transient_m.unwrap(), ((70.0 * 0.25 + 10.0 * 0.04) / 80.0f64).sqrt(), 1e-12);
        // A run that stops before its window: no steady-state error.
        let m = Metrics::from_rows(MetricsSettings::new(h, 1.0), &r[..50]);
        assert_eq!((m.ss_pos_mean_m, m.ss_pos_max_m), (None, None));
        assert!(m.pos_rms_after_transient_m.is_some());
        let m = Metrics::from_rows(MetricsSettings::new(h, 1.0), &r[..15]);
        assert_eq!(m.pos_rms_after_transient_m, None);
        // Windows shorter than a tick still hold the last tick (regression: a 1-row run had none).
        let s = MetricsSettings { steady_state_window: 0.001, transient: 0.999, ..MetricsSettings::new(h, 1.0) };
        let m = Metrics::from_rows(s, &r);
        close(m.ss_pos_mean_m.unwrap(), 0.2, 1e-12);
        close(m.pos_rms_after_transient_m.unwrap(), 0.2, 1e-12);
    }

    #[test]
    fn nan_errors_propagate() {
        let h = 0.01;
        let r = rows(100, h, |k, _| err(if k == 40 { f64::NAN } else { 0.01 }, 0.0));
        let m = Metrics::from_rows(MetricsSettings::new(h, 1.0), &r);
        assert!(m.pos_rms_m.is_nan() && m.pos_max_m.is_nan() && m.pos_iae_m_s.is_nan());
        close(m.settling_time_s.unwrap(), r[41].t, 1e-15); // NaN counts as outside the band
    }

    #[test]
    fn no_rows() {
        let acc = MetricsAccumulator::new(MetricsSettings::new(0.01, 1.0));
        let m = acc.finish();
        assert_eq!(m.logged_time_s, 0.0);
        assert!(m.pos_rms_m.is_nan() && m.pos_max_m.is_nan() && m.torque_peak_Nm.is_nan() && m.saturated_frac.is_nan());
        assert_eq!((m.settling_time_s, m.ss_pos_mean_m, m.pos_rms_after_transient_m, m.nn_z_norm_max), (None, None, None, None));
    }

    #[test]
    fn finish_does_not_consume_and_reset_forgets() {
        let h = 0.01;
        let r = rows(100, h, |_, _| err(0.3, 0.4));
        let mut acc = MetricsAccumulator::new(MetricsSettings::new(h, 1.0));
        for x in &r[..50] {
            acc.push(x);
        }
        close(acc.finish().logged_time_s, 0.5, 1e-12);
        for x in &r[50..] {
            acc.push(x);
        }
        assert_eq!(acc.finish(), Metrics::from_rows(*acc.settings(), &r));
        acc.reset();
        assert_eq!(acc, MetricsAccumulator::new(MetricsSettings::new(h, 1.0)));
    }

    #[test]
    fn names_header_fields_csv_and_json_agree() {
        let m = Metrics::from_rows(MetricsSettings::new(0.01, 1.0), &rows(100, 0.01, |_, t| err(t, 0.0)));
        assert_eq!(Metrics::CSV_HEADER.split(',').collect::<Vec<_>>(), Metrics::NAMES);
        assert_eq!(m.fields().map(|(n, _)| n), Metrics::NAMES);
        let mut buf = Vec::new();
        m.write_csv_row(&mut buf).unwrap();
        let line = String::from_utf8(buf).unwrap();
        let cells: Vec<&str> = line.trim_end().split(',').collect();
        assert_eq!(cells.len(), METRICS_COUNT);
        for ((_, v), c) in m.fields().iter().zip(&cells) {
            match v {
                Some(x) => assert_eq!(c.parse::<f64>().unwrap().to_bits(), x.to_bits()),
                None => assert!(c.is_empty()),
            }
        }
        // JSON keys are the same names, in the same order.
        let json = serde_json::to_string(&m).unwrap();
        let mut at = 0;
        for name in Metrics::NAMES {
            let pos = json[at..].find(&format!("\"{name}\":")).unwrap_or_else(|| panic!("{name} missing or out of order in {json}"));
            at += pos + 1;
        }
        assert_eq!(json.matches("\":").count(), METRICS_COUNT);
    }

    #[test]
    fn settings_defaults_and_validation() {
        let s = MetricsSettings::new(0.01, 50.0);
        assert_eq!((s.settling_tolerance, s.steady_state_window, s.transient, s.torque_limit), (0.02, 5.0, 10.0, None));
        let mut bad = Vec::new();
        s.validate(&mut |v| bad.push(v.key));
        assert!(bad.is_empty());
        let s = MetricsSettings { control_period: 0.0, steady_state_window: 60.0, transient: 50.0, torque_limit: Some(-1.0), ..s };
        s.validate(&mut |v| bad.push(v.key));
        assert_eq!(bad, ["control_period", "steady_state_window", "transient", "torque_limit"]);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// RMS ≤ max, IAE² ≤ T·ISE (Cauchy–Schwarz), window stats within the run's, and the
        /// settling time is exactly where the final in-band stretch starts.
        #[test]
        fn invariants(ep in proptest::collection::vec(0.0f64..0.05, 1..200)) {
            let h = 0.01;
            let r = rows(ep.len(), h, |k, _| err(ep[k], 0.0));
            let s = MetricsSettings::new(h, ep.len() as f64 * h);
            let m = Metrics::from_rows(s, &r);
            prop_assert!(m.pos_rms_m <= m.pos_max_m * (1.0 + 1e-12));
            prop_assert!(m.pos_iae_m_s.powi(2) <= m.logged_time_s * m.pos_ise_m2_s * (1.0 + 1e-12));
            let (mean, max) = (m.ss_pos_mean_m.unwrap(), m.ss_pos_max_m.unwrap());
            prop_assert!(mean <= max * (1.0 + 1e-12) && max <= m.pos_max_m);
            let inside = |k: usize| ep[k] <= s.settling_tolerance;
            match m.settling_time_s {
                None => prop_assert!(!inside(ep.len() - 1)),
                Some(ts) => {
                    let k0 = r.iter().position(|x| x.t == ts).unwrap();
                    prop_assert!((k0..ep.len()).all(inside));
                    prop_assert!(k0 == 0 || !inside(k0 - 1));
                }
            }
        }
    }
}
