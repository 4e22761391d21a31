//! Least-squares identification of the dynamic parameters of the robot from logged runs
//! (`docs/identify.md`): [`fit`] / [`fit_with`] from logs to an [`Identification`].
//!
//! **Model** (MODEL.md §4). Solving the reduced dynamics `M̄ν̇ + V̄(ω)ν + F̄(ν) = B̄τ` for the wheel
//! torques (`B̄⁻¹ F̄ = τ_f`, since `F̄ = B̄ τ_f`) gives two equations per tick,
//!
//! ```text
//! τ_R = (r/2)[M̄₁₁ v̇ + M̄₂₂ ω̇/L + m_c d (−ω² + vω/L)] + b_R φ̇_R + c_R tanh(φ̇_R/ε)
//! τ_L = (r/2)[M̄₁₁ v̇ − M̄₂₂ ω̇/L + m_c d (−ω² − vω/L)] + b_L φ̇_L + c_L tanh(φ̇_L/ε)
//! ```
//!
//! with `φ̇_R = (v + Lω)/r`, `φ̇_L = (v − Lω)/r` (§3). With the Coulomb smoothing `ε` fixed they
//! are linear in `θ = (M̄₁₁, M̄₂₂, m_c d, b_R, c_R, b_L, c_L)`: `τ = Φ(ν, ν̇) θ` — the
//! inverse-dynamics identification model of Gautier & Khalil (Khalil & Dombre 2002, ch. 12),
//! whose seven columns are here the base parameters (none is a combination of the others).
//!
//! **Differencing** (as [`crate::train::Difference::Midpoint`]): tick `k` gives
//! `ν̇ ≈ (ν_{k+1} − ν_k)/T` paired with the torque `τ_k` held over it (zero-order hold, §8), and
//! each velocity-dependent column is its exact mean over the tick along the straight line from
//! `ν_k` to `ν_{k+1}`: the viscous columns the mid-point speed, the Coriolis columns
//! `(2 p_k q_k + p_k q_{k+1} + p_{k+1} q_k + 2 p_{k+1} q_{k+1})/6` for the products `ω²`, `vω`, the
//! Coulomb columns `ε (ln cosh(φ̇_{k+1}/ε) − ln cosh(φ̇_k/ε))/(φ̇_{k+1} − φ̇_k)`. What remains is
//! the curvature of `ν(t)` within the tick: O(T²). A tick in which a wheel's speed crosses the
//! smoothing zone faster than the tick resolves (a change of more than
//! [`UNRESOLVED_FRACTION`]·ε within 3ε of zero: a start from rest, a fast reversal) is left out
//! ([`Identification::unresolved`]): over it neither the straight line nor a plant's own RK4
//! step represent the friction impulse.
//!
//! *Issue 27 §6.* Before, the Coulomb column was `tanh` of the mid-point speed and such ticks
//! were kept. On a robot the tool had not seen (platform 23.5 kg, I_c 0.71 kg m², friction
//! 0.05 / 0.2, a 20-s figure-eight from rest, `kinematic_pd`) the first tick alone — the wheels
//! from 0 to 0.94 rad/s with ε = 0.1, where RK4's friction impulse is 10 % short of the exact
//! one — put a 0.03 N m error on one equation and biased m by −2.4·10⁻⁴ kg: the interval
//! [23.49960, 23.49992] of the platform mass missed 23.5, as did those of d and I_c. That error
//! does not scale as T² (the crossing takes one tick at any T), so the allowance below, then
//! `|θ̂_{2T} − θ̂_T|/3`, did not bound it. Now m_c = 23.499994 ∈ [23.49968, 23.50031]
//! (`docs/identify.md` §2).
//!
//! **Solution**: ordinary least squares on the stacked `2N × 7` system, columns scaled to unit
//! norm, by Householder QR (the normal equations would square the condition number); the SVD of
//! the 7×7 triangular factor gives the condition number and, for a rank-deficient regressor,
//! which parameters the logs do not excite ([`IdentifyError::NotExcited`]).
//!
//! **Intervals**: the samples of a log are strongly autocorrelated, so `σ²(ΦᵀΦ)⁻¹` would be far
//! too narrow. The covariance is the cluster (block) estimator of Bester, Conley & Hansen (2011)
//! with contiguous time blocks as clusters, and the critical value is Student's `t` with `G − 1`
//! degrees of freedom (`G` blocks). To it is added an allowance for the discretisation bias
//! (which no residual-based estimate sees, being a smooth error correlated with the regressor):
//! the fit is repeated at twice the step, and `|θ̂_{2T} − θ̂_T|` widens each interval. For a bias
//! `β T²` that is `3|β| T²`, three times Richardson's estimate `|θ̂_{2T} − θ̂_T|/3` of it; with
//! Richardson's estimate itself the truth sits at the edge of a noise-free interval, and over
//! random robots and runs the intervals of I_c covered it in 95.5 % of 400 cases, of the wheels'
//! viscous friction in 97 % (the bias is O(T²) only asymptotically: a fast torque change makes
//! the 2T fit's error more, never less, than 4 times the T fit's). With `|θ̂_{2T} − θ̂_T|`:
//! 98.75–100 % (test `identify_coverage`). Derived quantities (m, I, m_c, d, I_c) by the delta
//! method.

use crate::log::LogRow;
use nalgebra::{DMatrix, DVector, SMatrix, SVector};
use wmr_core::params::{Friction, RobotParams, Violation};

/// Number of regression parameters `θ = (M̄₁₁, M̄₂₂, m_c d, b_R, c_R, b_L, c_L)`.
pub const N_THETA: usize = 7;

/// Names of the regression parameters, in the order of `θ`.
pub const THETA_NAMES: [&str; N_THETA] =
    ["M_bar_11", "M_bar_22", "m_c_d", "friction.viscous_right", "friction.coulomb_right", "friction.viscous_left", "friction.coulomb_left"];

const THETA_UNITS: [&str; N_THETA] = ["kg", "kg m^2", "kg m", "N m s/rad", "N m", "N m s/rad", "N m"];

/// What each regression parameter needs from the logs (for [`IdentifyError::NotExcited`]).
const THETA_NEEDS: [&str; N_THETA] = [
    "forward acceleration",
    "yaw acceleration (turns that start and stop)",
    "turning while moving (v ω) and yaw rate (ω²)",
    "changes of the right wheel's speed",
    "the right wheel's speed near and away from zero, or several speeds",
    "changes of the left wheel's speed",
    "the left wheel's speed near and away from zero, or several speeds",
];

type Mat7 = SMatrix<f64, N_THETA, N_THETA>;
type Vec7 = SVector<f64, N_THETA>;

/// One identified parameter.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Estimate {
    /// Name as in scenario files where there is one (`platform_mass`, `friction.viscous`, …)
    /// or a derived name (`m`, `I`, `m_c_d`, `friction.viscous_right`, …).
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Point estimate.
    pub value: f64,
    /// Standard error.
    pub std_error: f64,
    /// 95 % confidence interval.
    pub ci95: [f64; 2],
    /// Allowance for the discretisation bias (`|θ̂_{2T} − θ̂_T|`, three times Richardson's estimate, through
    /// the delta method for derived quantities), same unit; included in `ci95`, which is
    /// `value ± (t·std_error + bias_allowance)`. Zero when the allowance is off.
    pub bias_allowance: f64,
}

impl Estimate {
    /// Whether the interval is wider than the value (the parameter is not determined, or is
    /// indistinguishable from zero).
    pub fn is_poorly_determined(&self) -> bool {
        0.5 * (self.ci95[1] - self.ci95[0]) > self.value.abs()
    }
}

/// The result of [`fit`].
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Identification {
    /// The identified model: the geometry and the wheels' masses and inertias of the given
    /// `geometry`, the fitted platform mass, inertia, centre-of-mass offset and friction.
    pub model: RobotParams,
    /// Every estimate with its interval.
    pub estimates: Vec<Estimate>,
    /// Samples used.
    pub samples: usize,
    /// Fit quality: residual RMS of the two wheel-torque equations (right, left), N·m.
    pub rmse: [f64; 2],
    /// Fraction of the torques' variance explained (right, left).
    pub r_squared: [f64; 2],
    /// Condition number of the regressor.
    pub condition_number: f64,
    /// Caveats (poor excitation, interval method, …).
    pub warnings: Vec<String>,
    /// The Coulomb smoothing `ε` the fit used (fixed, not fitted), rad/s.
    pub smoothing: f64,
    /// Number of time blocks `G` of the cluster covariance.
    pub blocks: usize,
    /// Length of those blocks, s.
    pub block_duration: f64,
    /// The critical value `t_{0.975, G−1}` of the intervals.
    pub t_critical: f64,
    /// Pairs of consecutive rows skipped (non-increasing time, e.g. where logs were
    /// concatenated, or non-finite values).
    pub skipped: usize,
    /// Pairs of consecutive rows left out because a wheel's speed crossed the Coulomb
    /// smoothing zone faster than the tick resolves (more than [`UNRESOLVED_FRACTION`]·ε in one
    /// tick within 3ε of zero; a start from rest is one): the friction impulse of such a tick is
    /// not what the model's integral over the tick gives (module docs).
    pub unresolved: usize,
    /// How the intervals were computed, in words.
    pub interval_method: String,
}

/// Why identification failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IdentifyError {
    /// Not returned (the skeleton's placeholder, kept so that code matching on it compiles).
    #[error("identification is not implemented yet")]
    NotImplemented,
    /// Too few usable pairs of consecutive rows.
    #[error("identification needs at least {needed} usable pairs of consecutive log rows, found {found} (rows need finite t_s, v_mps, omega_radps, tau_r_Nm, tau_l_Nm and increasing time)")]
    TooFewSamples {
        /// Usable pairs found.
        found: usize,
        /// Pairs needed.
        needed: usize,
    },
    /// The logs do not excite some parameters: the regressor is (nearly) rank-deficient.
    #[error("the logs do not excite {}: {detail}", parameters.join(", "))]
    NotExcited {
        /// The parameters that cannot be told apart (names of [`THETA_NAMES`]).
        parameters: Vec<String>,
        /// Condition number of the column-scaled regressor (infinite for a zero column).
        condition_number: f64,
        /// What is missing and what motion would excite it.
        detail: String,
    },
    /// The geometry (or the settings) cannot be used.
    #[error("{what}: `{key}` = {value}: expected {expected}")]
    Invalid {
        /// Which input (`geometry`, `settings`).
        what: &'static str,
        /// The key.
        key: String,
        /// Its value.
        value: f64,
        /// What was expected.
        expected: String,
    },
}

/// Settings of [`fit_with`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IdentifySettings {
    /// Coulomb smoothing `ε`, rad/s, held fixed in the fit (the model is linear in the other
    /// parameters only for fixed `ε`). `None`: the geometry's `friction.smoothing`.
    pub smoothing: Option<f64>,
    /// Length of the time blocks (clusters) of the covariance, s: longer than the correlation
    /// time of the residual (disturbances). Default 5.
    pub block_duration: f64,
    /// Fewest blocks: shorter logs get shorter blocks (with a warning). Default 10.
    pub min_blocks: usize,
    /// Largest accepted condition number of the column-scaled regressor; above it the fit
    /// fails with [`IdentifyError::NotExcited`]. Default 1e5.
    pub max_condition: f64,
    /// Widen the intervals by `|θ̂_{2T} − θ̂_T|`, a bound of the discretisation bias (three times
    /// Richardson's estimate of it; module docs). Default true.
    pub bias_allowance: bool,
}

impl Default for IdentifySettings {
    fn default() -> Self {
        Self { smoothing: None, block_duration: 5.0, min_blocks: 10, max_condition: 1e5, bias_allowance: true }
    }
}

/// Below this R² (either wheel) [`fit`] warns that unlogged torques bias the estimates.
pub const R2_WARN: f64 = 0.99;

/// Largest platform mass ([`Identification::implausible`]), kg: 10⁶. The heaviest wheeled
/// vehicles, mining haul trucks, weigh under 10⁶ kg loaded; a fit beyond it comes from corrupted
/// or inconsistent logs (a torque column in the wrong unit, a log of another robot).
pub const MAX_PLATFORM_MASS: f64 = 1e6;

/// Largest platform yaw inertia, kg m²: 10⁸ (10⁶ kg spread evenly over a 30 m × 15 m
/// footprint has 9.4·10⁷ kg m²).
pub const MAX_PLATFORM_INERTIA: f64 = 1e8;

/// Largest centre-of-mass offset |d|, m: 100.
pub const MAX_COM_OFFSET: f64 = 100.0;

/// Fewest usable pairs [`fit`] accepts.
pub const MIN_SAMPLES: usize = 50;

/// Fits the dynamic parameters to logged runs (each a slice of consecutive ticks) with the
/// default [`IdentifySettings`].
///
/// `geometry` gives what is not fitted: `wheel_radius`, `half_track`, `wheel_mass`,
/// `wheel_spin_inertia`, `wheel_yaw_inertia` and the Coulomb smoothing `friction.smoothing`.
/// Each run's rows must be consecutive control ticks (`log_every = 1`) with the torques the
/// wheels received (ideal actuators); pairs whose time does not increase or that hold a
/// non-finite value are skipped, so concatenated logs are fine.
pub fn fit(runs: &[&[LogRow]], geometry: &RobotParams) -> Result<Identification, IdentifyError> {
    fit_with(runs, geometry, &IdentifySettings::default())
}

/// [`fit`] with explicit settings.
pub fn fit_with(runs: &[&[LogRow]], geometry: &RobotParams, settings: &IdentifySettings) -> Result<Identification, IdentifyError> {
    check_inputs(geometry, settings)?;
    let eps = settings.smoothing.unwrap_or(geometry.friction.smoothing);
    let g = Geometry { r: geometry.wheel_radius, l: geometry.half_track, eps };

    // The regression at the log's step.
    let fine = Regression::build(runs, &g, 1);
    let n = fine.ticks.len();
    if n < MIN_SAMPLES {
        return Err(IdentifyError::TooFewSamples { found: n, needed: MIN_SAMPLES });
    }
    let sol = fine.solve(settings.max_condition)?;
    let mut warnings = Vec::new();

    // Cluster (block) covariance, Bester, Conley & Hansen (2011).
    let total: f64 = fine.ticks.iter().map(|k| k.dt).sum();
    let mut block = settings.block_duration;
    if total / block < settings.min_blocks as f64 {
        block = total / settings.min_blocks as f64;
    }
    if block < 0.5 * settings.block_duration {
        warnings.push(format!(
            "the logs are short ({} s): the covariance uses {} blocks of {} s (fewer than {} blocks of the {} s asked for); intervals from short blocks can be too narrow when the residual is correlated over longer times",
            sig(total),
            settings.min_blocks,
            sig(block),
            settings.min_blocks,
            sig(settings.block_duration)
        ));
    }
    let blocks = fine.assign_blocks(block);
    let n_blocks = blocks.iter().copied().max().map_or(0, |b| b + 1);
    let resid = fine.residuals(&sol.theta);
    let mut scores = vec![Vec7::zeros(); n_blocks];
    for (i, &b) in blocks.iter().enumerate() {
        for e in 0..2 {
            let row = fine.x.row(2 * i + e).transpose();
            scores[b] += Vec7::from_iterator(row.iter().copied()) * resid[2 * i + e];
        }
    }
    let mut meat = Mat7::zeros();
    for s in &scores {
        meat += s * s.transpose();
    }
    let gg = n_blocks as f64;
    let small = if n_blocks > 1 { gg / (gg - 1.0) } else { 1.0 };
    let cov = sol.xtx_inv * meat * sol.xtx_inv * small;
    let t_crit = t975(n_blocks.saturating_sub(1).max(1));

    // Discretisation-bias allowance: the same fit at twice the step; for a bias O(T²) the
    // difference is three times the fine fit's bias (module docs).
    let bias = if settings.bias_allowance {
        let coarse = Regression::build(runs, &g, 2);
        match coarse.solve(f64::INFINITY) {
            Ok(c) if coarse.ticks.len() >= MIN_SAMPLES => c.theta - sol.theta,
            _ => {
                warnings.push("the fit at twice the step failed: no discretisation-bias allowance in the intervals".into());
                Vec7::zeros()
            }
        }
    } else {
        Vec7::zeros()
    };

    // Fit quality.
    let mut rmse = [0.0; 2];
    let mut r2 = [0.0; 2];
    for e in 0..2 {
        let y: Vec<f64> = (0..n).map(|i| fine.y[2 * i + e]).collect();
        let mean = y.iter().sum::<f64>() / n as f64;
        let sst: f64 = y.iter().map(|v| (v - mean).powi(2)).sum();
        let ssr: f64 = (0..n).map(|i| resid[2 * i + e].powi(2)).sum();
        rmse[e] = (ssr / n as f64).sqrt();
        r2[e] = if sst > 0.0 { 1.0 - ssr / sst } else { f64::NAN };
    }

    // Estimates: θ itself, then the physical parameters by the delta method.
    let est = |name: &str, unit: &str, value: f64, grad: Vec7| {
        let se = (grad.transpose() * cov * grad)[(0, 0)].max(0.0).sqrt();
        let allowance = grad.dot(&bias).abs();
        let half = t_crit * se + allowance;
        Estimate {
            name: name.into(),
            unit: unit.into(),
            value,
            std_error: se,
            ci95: [value - half, value + half],
            bias_allowance: allowance,
        }
    };
    let th = sol.theta;
    let unit = |j: usize| {
        let mut v = Vec7::zeros();
        v[j] = 1.0;
        v
    };
    let (r, l) = (geometry.wheel_radius, geometry.half_track);
    let (mw, iw, im) = (geometry.wheel_mass, geometry.wheel_spin_inertia, geometry.wheel_yaw_inertia);
    let m = th[0] - 2.0 * iw / (r * r);
    let big_i = th[1] - 2.0 * l * l * iw / (r * r);
    let mc = m - 2.0 * mw;
    let d = th[2] / mc;
    let ic = big_i - th[2] * th[2] / mc - 2.0 * mw * l * l - 2.0 * im;
    let mut estimates = Vec::new();
    estimates.push(est("m", "kg", m, unit(0)));
    estimates.push(est("I", "kg m^2", big_i, unit(1)));
    for j in 0..N_THETA {
        estimates.push(est(THETA_NAMES[j], THETA_UNITS[j], th[j], unit(j)));
    }
    estimates.push(est("platform_mass", "kg", mc, unit(0)));
    let mut gd = Vec7::zeros();
    gd[0] = -th[2] / (mc * mc);
    gd[2] = 1.0 / mc;
    estimates.push(est("com_offset", "m", d, gd));
    let mut gi = Vec7::zeros();
    gi[0] = th[2] * th[2] / (mc * mc);
    gi[1] = 1.0;
    gi[2] = -2.0 * th[2] / mc;
    estimates.push(est("platform_inertia", "kg m^2", ic, gi));
    estimates.push(est("friction.viscous", "N m s/rad", 0.5 * (th[3] + th[5]), (unit(3) + unit(5)) * 0.5));
    estimates.push(est("friction.coulomb", "N m", 0.5 * (th[4] + th[6]), (unit(4) + unit(6)) * 0.5));

    // Warnings.
    for e in &estimates {
        if e.is_poorly_determined() {
            warnings.push(format!(
                "{} = {} {} is poorly determined: its 95 % interval [{}, {}] is wider than its value (not excited by these logs, or indistinguishable from 0)",
                e.name,
                sig(e.value),
                e.unit,
                sig(e.ci95[0]),
                sig(e.ci95[1])
            ));
        }
    }
    let mut model = *geometry;
    model.friction = Friction { smoothing: eps, ..geometry.friction };
    model.platform_mass = mc;
    model.com_offset = d;
    model.platform_inertia = ic;
    if mc.is_nan() || mc <= 0.0 {
        warnings.push(format!(
            "the derived platform mass m_c = m − 2 m_w = {} kg is not positive: the model is not physical (check wheel_mass and the logs)",
            sig(mc)
        ));
    }
    if ic.is_nan() || ic <= 0.0 {
        warnings.push(format!(
            "the derived platform inertia I_c = I − m_c d² − 2 m_w L² − 2 I_m = {} kg m² is not positive: the model is not physical (check the wheel inertias and the logs)",
            sig(ic)
        ));
    }
    for (key, value, slot) in [
        ("friction.viscous", 0.5 * (th[3] + th[5]), &mut model.friction.viscous),
        ("friction.coulomb", 0.5 * (th[4] + th[6]), &mut model.friction.coulomb),
    ] {
        *slot = value.max(0.0);
        if value < 0.0 {
            warnings.push(format!("{key} = {} is negative; the model uses 0", sig(value)));
        }
    }
    if r2.iter().any(|&v| v < R2_WARN) {
        warnings.push(format!(
            "the model explains only {} / {} of the torques' variance (right/left): a torque the log does not hold (a disturbance, unmodelled friction, motor dynamics) acts on the wheels; in closed loop the motion responds to it, so it is correlated with the regressor and biases the estimates (the inertias towards zero) by an amount the intervals do not include",
            sig(r2[0]),
            sig(r2[1])
        ));
    }
    if fine.skipped > runs.len() {
        warnings.push(format!("{} pairs of consecutive rows were skipped (non-increasing time or non-finite values)", fine.skipped));
    }
    let interval_method = format!(
        "cluster covariance over {n_blocks} contiguous blocks of {} s (Bester, Conley & Hansen 2011), t({}) = {}{}; derived parameters by the delta method",
        sig(block),
        n_blocks.saturating_sub(1).max(1),
        sig(t_crit),
        if settings.bias_allowance { ", plus a discretisation-bias allowance |θ(2T) − θ(T)|" } else { "" }
    );
    Ok(Identification {
        model,
        estimates,
        samples: n,
        rmse,
        r_squared: r2,
        condition_number: sol.condition,
        warnings,
        smoothing: eps,
        blocks: n_blocks,
        block_duration: block,
        t_critical: t_crit,
        skipped: fine.skipped,
        unresolved: fine.unresolved,
        interval_method,
    })
}

fn check_inputs(geometry: &RobotParams, settings: &IdentifySettings) -> Result<(), IdentifyError> {
    let mut first: Option<Violation> = None;
    geometry.validate(&mut |v| {
        first.get_or_insert(v);
    });
    if let Some(v) = first {
        return Err(IdentifyError::Invalid { what: "geometry", key: v.key.into(), value: v.value, expected: v.expected.into() });
    }
    let bad = |key: &str, value: f64, expected: &str| {
        Err(IdentifyError::Invalid { what: "settings", key: key.into(), value, expected: expected.into() })
    };
    if let Some(e) = settings.smoothing {
        if !(e.is_finite() && e > 0.0) {
            return bad("smoothing", e, "a finite number > 0 [rad/s]");
        }
    }
    if !(settings.block_duration.is_finite() && settings.block_duration > 0.0) {
        return bad("block_duration", settings.block_duration, "a finite number > 0 [s]");
    }
    if settings.min_blocks < 2 {
        return bad("min_blocks", settings.min_blocks as f64, "an integer >= 2");
    }
    if settings.max_condition.is_nan() || settings.max_condition <= 1.0 {
        return bad("max_condition", settings.max_condition, "a number > 1");
    }
    Ok(())
}

#[derive(Clone, Copy)]
struct Geometry {
    r: f64,
    l: f64,
    eps: f64,
}

/// One tick of the regression: its time, step, and where its run started (for blocks).
#[derive(Clone, Copy)]
struct Tick {
    t: f64,
    dt: f64,
    run: usize,
}

/// The stacked regression `y = X θ + e`: rows `2i` (right wheel) and `2i + 1` (left) for tick i.
struct Regression {
    x: DMatrix<f64>,
    y: DVector<f64>,
    ticks: Vec<Tick>,
    skipped: usize,
    unresolved: usize,
}

/// A tick in which a wheel's speed changes by more than this fraction of the Coulomb smoothing
/// ε, within 3ε of zero, is left out of the regression ([`Identification::unresolved`]).
pub const UNRESOLVED_FRACTION: f64 = 0.25;

/// Whether a wheel whose speed goes from `a` to `b` (rad/s) in one tick crosses the Coulomb
/// smoothing zone too fast for the tick to resolve it: it changes by more than
/// [`UNRESOLVED_FRACTION`]·ε and comes within 3ε of zero (changes sign, or starts or ends within
/// 3ε). Over such a tick `tanh(φ̇/ε)` is far from linear in time, so neither the straight-line
/// mean of the regressor nor a plant's own integration of the step (RK4 samples it at four
/// points) represent the friction impulse accurately: measured, the first tick of a start from
/// rest (φ̇ from 0 to 0.94 rad/s with ε = 0.1) has an RK4 friction impulse 10 % below the exact
/// one, and that one equation biased m by 10⁻⁵ relative — 30 standard errors.
fn unresolved(a: f64, b: f64, eps: f64) -> bool {
    (b - a).abs() > UNRESOLVED_FRACTION * eps && (a.signum() != b.signum() || a.abs().min(b.abs()) < 3.0 * eps)
}

/// The mean of `tanh(φ̇/ε)` over a tick in which `φ̇` goes linearly from `a` to `b`:
/// `ε (ln cosh(b/ε) − ln cosh(a/ε)) / (b − a)`. With `ln cosh x = |x| − ln 2 + ln(1 + e^{−2|x|})`
/// the difference is taken in two parts (the first exact, the second at most ln 2), so the
/// saturated wheel (|φ̇| ≫ ε) gets ±1 to rounding; for a change below 10⁻⁴ ε, the mid-point
/// expansion `tanh x̄ − tanh x̄ (1 − tanh² x̄) h²/12` (error O(h⁴)).
fn mean_tanh(a: f64, b: f64, eps: f64) -> f64 {
    let (xa, xb) = (a / eps, b / eps);
    let h = xb - xa;
    if h.abs() < 1e-4 {
        let t = libm::tanh(0.5 * (xa + xb));
        return t - t * (1.0 - t * t) * h * h / 12.0;
    }
    let tail = |x: f64| libm::log1p(libm::exp(-2.0 * x.abs()));
    ((xb.abs() - xa.abs()) + (tail(xb) - tail(xa))) / h
}

/// The mean of `p(s) q(s)` over `s ∈ [0, 1]` for `p`, `q` linear from `pa`, `qa` to `pb`, `qb`:
/// `(2 pa qa + pa qb + pb qa + 2 pb qb)/6` (exact; the mid-point product misses
/// `(pb − pa)(qb − qa)/12`).
fn mean_product(pa: f64, pb: f64, qa: f64, qb: f64) -> f64 {
    (2.0 * pa * qa + pa * qb + pb * qa + 2.0 * pb * qb) / 6.0
}

struct Solution {
    theta: Vec7,
    xtx_inv: Mat7,
    condition: f64,
}

fn finite_row(r: &LogRow) -> bool {
    r.t.is_finite() && r.nu.iter().chain(&r.torque).all(|x| x.is_finite())
}

impl Regression {
    /// Pairs rows `k` and `k + step`; the torque is the time-weighted mean of the torques held
    /// in between (exact for the integral of `B̄τ` under zero-order hold), the velocity-dependent
    /// columns the exact means over the pair of their values along the straight line from `ν_k`
    /// to `ν_{k+step}` ([`mean_tanh`], [`mean_product`]). A pair in which a wheel's speed
    /// changes by more than [`UNRESOLVED_FRACTION`]·ε in one tick within 3ε of zero is left out
    /// ([`Identification::unresolved`]).
    fn build(runs: &[&[LogRow]], g: &Geometry, step: usize) -> Self {
        let mut xs: Vec<[f64; N_THETA]> = Vec::new();
        let mut ys: Vec<f64> = Vec::new();
        let mut ticks = Vec::new();
        let mut skipped = 0;
        let mut unresolved_pairs = 0;
        let (r, l, eps) = (g.r, g.l, g.eps);
        let wheels = |nu: [f64; 2]| ((nu[0] + l * nu[1]) / r, (nu[0] - l * nu[1]) / r);
        for (run, rows) in runs.iter().enumerate() {
            let mut k = 0;
            while k + step < rows.len() {
                let w = &rows[k..=k + step];
                let ok = w.iter().all(finite_row) && w.windows(2).all(|p| p[1].t > p[0].t);
                if !ok {
                    skipped += 1;
                    k += 1;
                    continue;
                }
                if w.windows(2).any(|p| {
                    let ((ra, la), (rb, lb)) = (wheels(p[0].nu), wheels(p[1].nu));
                    unresolved(ra, rb, eps) || unresolved(la, lb, eps)
                }) {
                    unresolved_pairs += 1;
                    k += step;
                    continue;
                }
                let (a, b) = (&w[0], &w[step]);
                let dt = b.t - a.t;
                let mut tau = [0.0; 2];
                for p in w.windows(2) {
                    for (acc, held) in tau.iter_mut().zip(p[0].torque) {
                        *acc += held * (p[1].t - p[0].t) / dt;
                    }
                }
                let (vd, wd) = ((b.nu[0] - a.nu[0]) / dt, (b.nu[1] - a.nu[1]) / dt);
                let ([va, wa], [vb, wb]) = (a.nu, b.nu);
                let (w2, vw) = (mean_product(wa, wb, wa, wb), mean_product(va, vb, wa, wb));
                let ((ra, la), (rb, lb)) = (wheels(a.nu), wheels(b.nu));
                let (pr, pl) = (0.5 * (ra + rb), 0.5 * (la + lb));
                let right = [0.5 * r * vd, 0.5 * r * wd / l, 0.5 * r * (-w2 + vw / l), pr, mean_tanh(ra, rb, eps), 0.0, 0.0];
                let left = [0.5 * r * vd, -0.5 * r * wd / l, 0.5 * r * (-w2 - vw / l), 0.0, 0.0, pl, mean_tanh(la, lb, eps)];
                if right.iter().chain(&left).all(|x| x.is_finite()) {
                    xs.push(right);
                    xs.push(left);
                    ys.extend_from_slice(&tau);
                    ticks.push(Tick { t: a.t, dt, run });
                } else {
                    skipped += 1;
                }
                k += step;
            }
        }
        let x = DMatrix::from_fn(xs.len(), N_THETA, |i, j| xs[i][j]);
        Self { x, y: DVector::from_vec(ys), ticks, skipped, unresolved: unresolved_pairs }
    }

    /// OLS by Householder QR of the column-scaled regressor.
    fn solve(&self, max_condition: f64) -> Result<Solution, IdentifyError> {
        let norms: Vec<f64> = (0..N_THETA).map(|j| self.x.column(j).norm()).collect();
        let scale_max = norms.iter().copied().fold(0.0, f64::max);
        let zero: Vec<usize> =
            (0..N_THETA).filter(|&j| norms[j].is_nan() || norms[j] <= 1e-12 * scale_max.max(f64::MIN_POSITIVE)).collect();
        if !zero.is_empty() {
            let parameters: Vec<String> = zero.iter().map(|&j| THETA_NAMES[j].to_string()).collect();
            let needs: Vec<&str> = zero.iter().map(|&j| THETA_NEEDS[j]).collect();
            return Err(IdentifyError::NotExcited {
                parameters,
                condition_number: f64::INFINITY,
                detail: format!("their regressor columns are zero in every sample; log runs with {}", needs.join("; ")),
            });
        }
        let mut xs = self.x.clone();
        for (j, norm) in norms.iter().enumerate() {
            xs.column_mut(j).scale_mut(1.0 / norm);
        }
        let qr = xs.qr();
        let mut qty = self.y.clone();
        qr.q_tr_mul(&mut qty);
        let r_dyn = qr.r();
        let rr: Mat7 = Mat7::from_fn(|i, j| r_dyn[(i, j)]);
        let svd = rr.svd(false, true);
        let s = svd.singular_values;
        let (smax, smin) = (s.max(), s.min());
        let condition = if smin > 0.0 { smax / smin } else { f64::INFINITY };
        if condition.is_nan() || condition > max_condition {
            // The right singular vectors of the small singular values span the directions the
            // logs do not determine; name the parameters with large components there.
            let vt = svd.v_t.expect("asked for V");
            let mut weight = [0.0f64; N_THETA];
            for (i, &si) in s.iter().enumerate() {
                if si * max_condition < smax {
                    for j in 0..N_THETA {
                        weight[j] = weight[j].max(vt[(i, j)].abs());
                    }
                }
            }
            let idx: Vec<usize> = (0..N_THETA).filter(|&j| weight[j] > 0.3).collect();
            return Err(IdentifyError::NotExcited {
                parameters: idx.iter().map(|&j| THETA_NAMES[j].to_string()).collect(),
                condition_number: condition,
                detail: format!(
                    "the column-scaled regressor's condition number is {} (more than {}), so these parameters cannot be told apart; log runs with {}",
                    sig(condition),
                    sig(max_condition),
                    idx.iter().map(|&j| THETA_NEEDS[j]).collect::<Vec<_>>().join("; ")
                ),
            });
        }
        let z =
            rr.solve_upper_triangular(&SVector::<f64, N_THETA>::from_iterator(qty.rows(0, N_THETA).iter().copied())).ok_or_else(|| {
                IdentifyError::NotExcited {
                    parameters: THETA_NAMES.iter().map(|s| s.to_string()).collect(),
                    condition_number: condition,
                    detail: "singular regressor".into(),
                }
            })?;
        let dinv = Mat7::from_diagonal(&Vec7::from_iterator(norms.iter().map(|n| 1.0 / n)));
        let theta = dinv * z;
        let rinv = rr.try_inverse().unwrap_or_else(Mat7::zeros);
        let xtx_inv = dinv * rinv * rinv.transpose() * dinv;
        Ok(Solution { theta, xtx_inv, condition })
    }

    fn residuals(&self, theta: &Vec7) -> DVector<f64> {
        let th = DVector::from_iterator(N_THETA, theta.iter().copied());
        &self.y - &self.x * th
    }

    /// Block index of each tick: contiguous spans of `len` seconds within each run (a new
    /// block also where the time goes back, i.e. a concatenated log restarts).
    fn assign_blocks(&self, len: f64) -> Vec<usize> {
        let mut out = Vec::with_capacity(self.ticks.len());
        let mut b = 0usize;
        let mut start: Option<(usize, f64)> = None;
        for k in &self.ticks {
            match start {
                Some((run, t0)) if run == k.run && k.t >= t0 && k.t - t0 < len => {}
                Some(_) => {
                    b += 1;
                    start = Some((k.run, k.t));
                }
                None => start = Some((k.run, k.t)),
            }
            out.push(b);
        }
        out
    }
}

/// `t_{0.975, df}`, the two-sided 95 % critical value of Student's t with `df` degrees of
/// freedom ([`crate::stats::t_quantile`]; infinite for `df = 0`).
pub fn t975(df: usize) -> f64 {
    if df == 0 {
        return f64::INFINITY;
    }
    crate::stats::t_quantile(0.975, df as f64)
}

/// Four significant figures, for messages (exponent form below 1e-3 and from 1e6).
fn sig(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    if x != 0.0 && (x.abs() < 1e-3 || x.abs() >= 1e6) {
        return format!("{x:.3e}");
    }
    let digits = if x == 0.0 { 0 } else { (3 - x.abs().log10().floor() as i32).max(0) as usize };
    format!("{x:.digits$}")
}

impl Identification {
    /// Why the identified model cannot be used, one reason each (empty when it can): an estimate
    /// that is not a finite number, a model that a scenario would refuse
    /// ([`RobotParams::validate`]: a platform mass or inertia that is not positive), or a
    /// platform mass, inertia or centre-of-mass offset beyond [`MAX_PLATFORM_MASS`],
    /// [`MAX_PLATFORM_INERTIA`], [`MAX_COM_OFFSET`]. `wmr identify` refuses such a fit (exit
    /// code 2, nothing written).
    pub fn implausible(&self) -> Vec<String> {
        let mut out: Vec<String> = self
            .estimates
            .iter()
            .filter(|e| !(e.value.is_finite() && e.std_error.is_finite()))
            .map(|e| format!("{} = {} ± {} {} (expected finite numbers)", e.name, e.value, e.std_error, e.unit))
            .collect();
        self.model.validate(&mut |v| out.push(format!("model.{} = {} (expected {})", v.key, sig(v.value), v.expected)));
        let m = &self.model;
        for (key, value, max, unit) in [
            ("platform_mass", m.platform_mass, MAX_PLATFORM_MASS, "kg"),
            ("platform_inertia", m.platform_inertia, MAX_PLATFORM_INERTIA, "kg m^2"),
            ("com_offset", m.com_offset, MAX_COM_OFFSET, "m"),
        ] {
            if value.abs() > max {
                out.push(format!(
                    "model.{key} = {} {unit} (expected at most {} {unit} in magnitude, beyond any wheeled robot)",
                    sig(value),
                    sig(max)
                ));
            }
        }
        out
    }

    /// The estimate called `name` (see [`Estimate::name`]).
    pub fn estimate(&self, name: &str) -> Option<&Estimate> {
        self.estimates.iter().find(|e| e.name == name)
    }

    /// The identified model as a TOML `[model]` table (with `[model.friction]`), every key of
    /// [`RobotParams`], values written to round-trip exactly; intervals, the per-wheel friction
    /// and the fit quality in comments. `source` says what it was identified from (one line).
    /// Paste it into a scenario (or append it to one without a `[model]`).
    pub fn model_toml(&self, source: &str) -> String {
        let m = &self.model;
        let ci = |name: &str| {
            self.estimate(name)
                .map_or(String::new(), |e| format!("  95 % CI [{}, {}], std error {}", sig7(e.ci95[0]), sig7(e.ci95[1]), sig(e.std_error)))
        };
        let one_line = source.replace(['\n', '\r'], " ");
        let mut s = String::new();
        s.push_str(&format!("# Identified by `wmr identify` from {one_line}\n"));
        s.push_str(&format!(
            "# {} samples; residual RMS {} / {} N m (right/left), R² {} / {}, condition number {}\n",
            self.samples,
            sig(self.rmse[0]),
            sig(self.rmse[1]),
            r2_text(self.r_squared[0]),
            r2_text(self.r_squared[1]),
            sig(self.condition_number)
        ));
        s.push_str(&format!("# Intervals: {}\n", self.interval_method));
        for (name, e) in [("m", "m"), ("I", "I"), ("m_c d", "m_c_d")] {
            if let Some(est) = self.estimate(e) {
                s.push_str(&format!("# {name} = {} {}{}\n", sig7(est.value), est.unit, ci(e)));
            }
        }
        for w in &self.warnings {
            s.push_str(&format!("# warning: {}\n", w.replace(['\n', '\r'], " ")));
        }
        s.push_str("[model]\n");
        s.push_str(&format!("platform_mass = {:?}        # kg, identified;{}\n", m.platform_mass, ci("platform_mass")));
        s.push_str(&format!("wheel_mass = {:?}           # kg, given (not identified)\n", m.wheel_mass));
        s.push_str(&format!("platform_inertia = {:?}     # kg m^2 about C, identified;{}\n", m.platform_inertia, ci("platform_inertia")));
        s.push_str(&format!("wheel_spin_inertia = {:?}   # kg m^2, given\n", m.wheel_spin_inertia));
        s.push_str(&format!("wheel_yaw_inertia = {:?}    # kg m^2, given\n", m.wheel_yaw_inertia));
        s.push_str(&format!("com_offset = {:?}           # m, identified;{}\n", m.com_offset, ci("com_offset")));
        s.push_str(&format!("half_track = {:?}           # m, given\n", m.half_track));
        s.push_str(&format!("wheel_radius = {:?}         # m, given\n", m.wheel_radius));
        s.push_str("\n[model.friction]\n");
        let wheel =
            |n: &str| self.estimate(n).map_or(String::new(), |e| format!("{} [{}, {}]", sig7(e.value), sig7(e.ci95[0]), sig7(e.ci95[1])));
        s.push_str(&format!(
            "viscous = {:?}   # N m s/rad, mean of the wheels;{}; right {}, left {}\n",
            m.friction.viscous,
            ci("friction.viscous"),
            wheel("friction.viscous_right"),
            wheel("friction.viscous_left")
        ));
        s.push_str(&format!(
            "coulomb = {:?}   # N m, mean of the wheels;{}; right {}, left {}\n",
            m.friction.coulomb,
            ci("friction.coulomb"),
            wheel("friction.coulomb_right"),
            wheel("friction.coulomb_left")
        ));
        s.push_str(&format!("smoothing = {:?} # rad/s, fixed in the fit (not identified)\n", m.friction.smoothing));
        s
    }

    /// The fit-quality report as text (what `wmr identify` prints).
    pub fn report_text(&self) -> String {
        let mut s = String::new();
        s.push_str(&format!(
            "{} samples ({} equations), {} skipped pairs, {} left out (a wheel crossing the smoothing zone within a tick); Coulomb smoothing ε = {} rad/s (fixed)\n",
            self.samples,
            2 * self.samples,
            self.skipped,
            self.unresolved,
            sig(self.smoothing)
        ));
        s.push_str(&format!("residual RMS: right {} N m, left {} N m\n", sig(self.rmse[0]), sig(self.rmse[1])));
        s.push_str(&format!("R²: right {}, left {}\n", r2_text(self.r_squared[0]), r2_text(self.r_squared[1])));
        s.push_str(&format!("condition number (column-scaled regressor): {}\n", sig(self.condition_number)));
        s.push_str(&format!("intervals: {}\n\n", self.interval_method));
        s.push_str(&format!(
            "{:<24} {:>13} {:>11} {:>29} {:>10}  unit\n",
            "parameter", "value", "std error", "95 % interval", "bias allow."
        ));
        for e in &self.estimates {
            s.push_str(&format!(
                "{:<24} {:>13} {:>11} {:>29} {:>10}  {}\n",
                e.name,
                sig7(e.value),
                sig(e.std_error),
                format!("[{}, {}]", sig7(e.ci95[0]), sig7(e.ci95[1])),
                sig(e.bias_allowance),
                e.unit
            ));
        }
        if self.warnings.is_empty() {
            s.push_str("\nno warnings\n");
        } else {
            s.push_str("\nwarnings:\n");
            for w in &self.warnings {
                s.push_str(&format!("  - {w}\n"));
            }
        }
        s
    }
}

/// Seven significant figures (the estimates are often that precise).
fn sig7(x: f64) -> String {
    if !x.is_finite() || x == 0.0 {
        return format!("{x}");
    }
    if x.abs() < 1e-3 || x.abs() >= 1e7 {
        return format!("{x:.6e}");
    }
    let digits = (6 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.digits$}")
}

/// R² with enough digits to see how close to 1 it is.
fn r2_text(r2: f64) -> String {
    if r2.is_finite() && r2 > 0.999 {
        format!("1 − {}", sig(1.0 - r2))
    } else {
        sig(r2)
    }
}

/// Parses a `[model]` table written by [`Identification::model_toml`] (or any TOML whose only
/// table is `[model]`) into the model, through the scenario parser (so every check of scenario
/// files applies; `origin` names it in messages).
pub fn parse_model_toml(text: &str, origin: &str) -> Result<RobotParams, crate::error::InputError> {
    let scenario = format!("name = \"identified\"\n{text}");
    Ok(crate::scenario::parse(&scenario, origin, std::path::PathBuf::from("."))?.model)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t_quantiles_match_tables() {
        // Tabulated t_{0.975}: df 40 2.021075, 60 2.000298, 120 1.979930; and → 1.959964.
        for (df, t) in [(40, 2.021075), (60, 2.000298), (120, 1.979930), (100000, 1.959987)] {
            assert!((t975(df) - t).abs() < 2e-6, "df {df}: {} vs {t}", t975(df));
        }
        assert_eq!(t975(0), f64::INFINITY);
    }
}
