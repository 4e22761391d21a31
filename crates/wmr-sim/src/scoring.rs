//! How runs are scored: the settings of the metrics ([`MetricsSettings`]) and their defaults.
//! The schema's `[metrics]` section ([`crate::scenario::MetricsSpec`]) becomes these settings,
//! and [`crate::metrics`] computes the metrics of a run with them.

use wmr_core::params::{check_non_negative, check_positive, Violation};

/// Default settling band on the position error, m.
pub const DEFAULT_SETTLING_TOLERANCE: f64 = 0.02;
/// Default steady-state window, as a fraction of the run's duration (the last 10 %).
pub const DEFAULT_STEADY_STATE_FRACTION: f64 = 0.1;
/// Default learning transient excluded from `pos_rms_after_transient_m`, as a fraction of the
/// run's duration (the first 20 %).
pub const DEFAULT_TRANSIENT_FRACTION: f64 = 0.2;

/// What the metrics of a run need to know besides its rows.
///
/// Build it with [`MetricsSettings::new`] (which fills the documented defaults from the duration)
/// and override fields as needed; [`validate`](Self::validate) reports out-of-range values.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct MetricsSettings {
    /// Control period `T_c`, s: the weight of the last row (the interval its command was held).
    pub control_period: f64,
    /// Planned duration of the run, s (rows cover `[0, duration)` from the first row). Locates the
    /// steady-state window, which a streaming computation must know before the run ends.
    pub duration: f64,
    /// Settling band on the position error `e_p`, m. Default [`DEFAULT_SETTLING_TOLERANCE`]
    /// (0.02 m). The band is closed: `e_p ≤ tolerance` is inside.
    pub settling_tolerance: f64,
    /// Length of the final window used for the steady-state error, s: rows with
    /// `τ_k ≥ duration − steady_state_window`. Default [`DEFAULT_STEADY_STATE_FRACTION`] of the
    /// duration. Must lie in `(0, duration]`.
    pub steady_state_window: f64,
    /// Learning transient, s: `pos_rms_after_transient_m` uses the rows with `τ_k ≥ transient`.
    /// Default [`DEFAULT_TRANSIENT_FRACTION`] of the duration. Must lie in `[0, duration)`.
    pub transient: f64,
    /// Optional torque limit `τ_max`, N·m, for `torque_limit_frac` (the time some wheel's
    /// `|τ| ≥ τ_max`); useful to score ideal-actuator runs against a real motor's limit.
    /// Default `None` (the metric is then `None`).
    pub torque_limit: Option<f64>,
    /// Where the NN weight norms `‖Ŵ‖`, `‖V̂‖` are among a row's signals (the indices of the
    /// signals named `nn_w_norm` and `nn_v_norm`, [`MetricsSettings::with_signals`]); `None`:
    /// the controller publishes no weight norms and the `nn_*` metrics are `None`.
    #[serde(skip)]
    pub weight_norm_signals: Option<[usize; 2]>,
}

impl MetricsSettings {
    /// Settings for a run of `duration` s at control period `control_period` s, with the
    /// defaults: 0.02 m settling band, the last 10 % as steady-state window, the first 20 % as
    /// transient, no torque limit.
    pub fn new(control_period: f64, duration: f64) -> Self {
        Self {
            control_period,
            duration,
            settling_tolerance: DEFAULT_SETTLING_TOLERANCE,
            steady_state_window: DEFAULT_STEADY_STATE_FRACTION * duration,
            transient: DEFAULT_TRANSIENT_FRACTION * duration,
            torque_limit: None,
            weight_norm_signals: None,
        }
    }

    /// Whether a logged row at `t` s counts in the metrics. Row k stands for `[t_k, t_k + Δt)`
    /// (zero-order hold); the final row, at `t = duration`, would stand for time after the run,
    /// so the metrics cover exactly `[0, duration)`.
    #[inline]
    pub fn covers(&self, t: f64) -> bool {
        t <= self.duration - 0.5 * self.control_period
    }

    /// These settings for a controller that publishes `signals`: the `nn_*` metrics are taken
    /// from its signals `nn_w_norm` and `nn_v_norm`, if it has both (the NN controller, or any
    /// controller with weights that publishes them under those names).
    pub fn with_signals(mut self, signals: &[wmr_core::control::Signal]) -> Self {
        let at = |name: &str| signals.iter().position(|s| s.name == name);
        self.weight_norm_signals = at("nn_w_norm").zip(at("nn_v_norm")).map(|(w, v)| [w, v]);
        self
    }

    /// Reports every out-of-range setting (keys as the field names).
    pub fn validate(&self, report: &mut dyn FnMut(Violation)) {
        check_positive("control_period", self.control_period, report);
        check_positive("duration", self.duration, report);
        check_non_negative("settling_tolerance", self.settling_tolerance, report);
        let w = self.steady_state_window;
        if !(w.is_finite() && w > 0.0 && w <= self.duration) {
            report(Violation { key: "steady_state_window", value: w, expected: "a finite number in (0, duration]" });
        }
        let tr = self.transient;
        if !(tr.is_finite() && tr >= 0.0 && tr < self.duration) {
            report(Violation { key: "transient", value: tr, expected: "a finite number in [0, duration)" });
        }
        if let Some(l) = self.torque_limit {
            check_positive("torque_limit", l, report);
        }
    }
}
