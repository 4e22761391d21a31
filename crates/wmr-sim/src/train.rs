//! Offline training of the NN inverse model (§7 (c); Fierro & Lewis 1998), with Adam
//! (Kingma & Ba 2015).
//!
//! The seed's NN controller starts from weights trained offline on logged data and keeps learning
//! online. What the network must represent is the inverse dynamics (§4, S-37)
//!
//! ```text
//! f(v_c, v̇_c, ν) = M̄ v̇_c + V̄(ω) v_c + F̄(ν)          (N, N·m)
//! ```
//!
//! evaluated at its input `x = (1, v_c, ω_c, v̇_c, ω̇_c, v, ω)`. A log does not contain `f` at the
//! commanded `v_c`, but on the *actual* motion the dynamics say `B̄τ = M̄ν̇ + V̄(ω)ν + F̄(ν)`
//! exactly, i.e. `f(ν, ν̇, ν) = B̄τ`. So every tick of a log gives one training pair
//! ([`samples_from_log`]):
//!
//! ```text
//! x = (1, ν, ν̇, ν),     y = B̄ τ        (v_c := ν, v̇_c := ν̇)
//! ```
//!
//! with `τ` the wheel torques applied over the tick and `ν̇` from differences of the logged `ν`
//! ([`Difference`]). The network is then fitted ([`train`]) by minimising the output-weighted
//! mean squared error
//!
//! ```text
//! L = (1/2N) Σₙ Σₒ λₒ (f̂ₒ(xₙ) − yₙₒ)²,     λₒ = 1/var(yₒ)   (OutputWeighting::InverseVariance)
//! ```
//!
//! over mini-batches with Adam; `L = 1` is the loss of predicting the mean, `L = 0` a perfect
//! fit. The hidden-layer weights start at [`NnWeights::random`] (the seed's untrained start)
//! and the output weights at the least-squares optimum for those hidden features. A held-out
//! validation set (whole contiguous blocks of samples, since neighbouring ticks are nearly
//! identical) measures generalisation and drives early stopping. `docs/training.md` explains the
//! choices and how to read a [`TrainReport`].
//!
//! Everything is deterministic: the same samples and settings (seed included) give bit-identical
//! weights (all randomness from [`SplitMix64`], all sums in a fixed order, no threads, and the
//! only transcendental functions — `exp` in the logistic, `cos` in the schedule — from `libm`, so
//! they do not depend on the platform's maths library).
//!
//! ```
//! use wmr_core::{control::nn::input_vector, dynamics, nalgebra::Vector2, params::RobotParams, rng::SplitMix64};
//! use wmr_sim::train::{train, Sample, TrainSettings};
//! use wmr_sim::weights;
//! // Pairs of the true inverse model (a log would give them through `samples_from_log`).
//! let robot = RobotParams::default();
//! let mut g = SplitMix64::new(1);
//! let samples: Vec<Sample> = (0..1000)
//!     .map(|_| {
//!         let nu = Vector2::new(g.uniform_in(-1.0, 1.0), g.uniform_in(-2.0, 2.0));
//!         let nu_dot = Vector2::new(g.uniform_in(-2.0, 2.0), g.uniform_in(-4.0, 4.0));
//!         let y = dynamics::generalised_force(&robot, nu, nu, nu_dot);
//!         Sample { x: input_vector(nu, nu_dot, nu), y: [y[0], y[1]] }
//!     })
//!     .collect();
//! let settings = TrainSettings { hidden: 12, epochs: 100, validation_block: 100, ..Default::default() };
//! let report = train(&samples, &settings).unwrap();
//! assert!(report.validation_rmse[0] < 0.05 * report.untrained_validation_rmse[0], "{report:?}");
//! let mut meta = report.meta(&settings);
//! meta.insert("trained_on".into(), "synthetic".into());
//! let text = weights::to_json_string(&report.weights, &meta).unwrap();
//! assert_eq!(weights::from_json_str("doc", &text).unwrap(), report.weights);
//! ```

use crate::log::LogRow;
use crate::weights::Meta;
use nalgebra::{DMatrix, Vector2};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use wmr_core::control::nn::{input_vector, NnWeights, MAX_HIDDEN, NN_INPUTS};
use wmr_core::params::RobotParams;
use wmr_core::rng::SplitMix64;

/// One training pair of the inverse model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Network input `x = (1, v_c, ω_c, v̇_c, ω̇_c, v, ω)` (–, m/s, rad/s, m/s², rad/s², m/s, rad/s).
    pub x: [f64; NN_INPUTS],
    /// Target generalised force `(F, T)`: force along the body x-axis (N) and yaw torque (N·m).
    pub y: [f64; 2],
}

/// How [`samples_from_log_with`] estimates `ν̇` (and at which `ν` it evaluates the input) for
/// the tick `[t_k, t_{k+1})`, over which the torque `τ_k` is held (zero-order hold, §8).
///
/// Integrating the dynamics over the tick gives, exactly,
/// `M̄ (ν_{k+1} − ν_k)/T = B̄τ_k − ⟨V̄ν + F̄⟩`, the bracket being the tick's mean of the
/// state-dependent forces. Writing `h(ν) = V̄(ω)ν + F̄(ν)`, the residual `y − f(x)` of each scheme
/// (how far the pair is from the true inverse model) is:
///
/// | scheme | `ν̇` | input at | residual | order |
/// |---|---|---|---|---|
/// | `Central` | `(ν_{k+1} − ν_{k−1})/(t_{k+1} − t_{k−1})` | `ν_k` | `B̄(τ_k − τ_{k−1})/2 + O(T²)` | O(T) for smooth τ, O(1) for a τ that jumps |
/// | `Forward` | `(ν_{k+1} − ν_k)/T` | `ν_k` | `⟨h⟩ − h(ν_k) ≈ (T/2) ḣ` | O(T) |
/// | `Midpoint` | `(ν_{k+1} − ν_k)/T` | `ν̄ = (ν_k + ν_{k+1})/2` | `⟨h⟩ − h(ν̄) = T²(ḧ/24 − h′(ν) ν̈/8) + O(T⁴)` | O(T²) |
///
/// The central difference straddles two ticks and so two different held torques; a feedback
/// controller changes its torque every tick, so it is the worst choice here. The forward
/// difference is the tick's exact mean acceleration under the held torque; evaluating the input
/// at the tick's mid-point velocity makes the pair second-order accurate (`⟨h⟩` is `h` at the
/// tick's middle to O(T²) by the midpoint rule, and `ν̄` is the middle velocity to O(T²) by the
/// trapezoidal rule).
/// The test `difference_schemes_error_orders` measures all three; `Midpoint` is the default.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Difference {
    /// Centred difference over two ticks at `ν_k` (skips the first and last rows).
    Central,
    /// Forward difference over the held tick at `ν_k` (skips the last row).
    Forward,
    /// Forward difference over the held tick at the mid-point velocity (skips the last row).
    #[default]
    Midpoint,
}

/// Two rows that can be differenced: finite times and velocities, time strictly increasing.
fn usable(a: &LogRow, b: &LogRow) -> bool {
    let fin = |r: &LogRow| r.t.is_finite() && r.nu.iter().all(|x| x.is_finite());
    fin(a) && fin(b) && b.t > a.t
}

/// Training pairs from a logged run with the default [`Difference::Midpoint`] scheme: one
/// sample per tick `k` that has a successor, `y = B̄ τ_k` (`geometry.b_bar(torque)`; only
/// `wheel_radius` and `half_track` are read) and `x = input_vector(ν, ν̇, ν)`.
///
/// `rows` must be consecutive ticks of runs. Pairs of rows whose time does not increase (e.g.
/// where several logs were concatenated and the clock restarts), or that hold a non-finite
/// time, velocity or torque, give no sample, so concatenated logs are fine. Disturbance torques
/// are not in the log and act as noise on the target. `torque` must be what the wheels received
/// over the tick: exact with ideal actuators; with DC motors it is the value at the tick's start.
pub fn samples_from_log(rows: &[LogRow], geometry: &RobotParams) -> Vec<Sample> {
    samples_from_log_with(rows, geometry, Difference::default())
}

/// [`samples_from_log`] with a chosen difference scheme.
pub fn samples_from_log_with(rows: &[LogRow], geometry: &RobotParams, scheme: Difference) -> Vec<Sample> {
    let nu = |r: &LogRow| Vector2::new(r.nu[0], r.nu[1]);
    let mut out = Vec::with_capacity(rows.len());
    for k in 0..rows.len().saturating_sub(1) {
        let (r, next) = (&rows[k], &rows[k + 1]);
        if !usable(r, next) {
            continue;
        }
        let y = geometry.b_bar(Vector2::new(r.torque[0], r.torque[1]));
        let (at, nu_dot) = match scheme {
            Difference::Central => {
                if k == 0 || !usable(&rows[k - 1], r) {
                    continue;
                }
                let prev = &rows[k - 1];
                (nu(r), (nu(next) - nu(prev)) / (next.t - prev.t))
            }
            Difference::Forward => (nu(r), (nu(next) - nu(r)) / (next.t - r.t)),
            Difference::Midpoint => ((nu(r) + nu(next)) * 0.5, (nu(next) - nu(r)) / (next.t - r.t)),
        };
        let s = Sample { x: input_vector(at, nu_dot, at), y: [y[0], y[1]] };
        if s.x.iter().chain(&s.y).all(|v| v.is_finite()) {
            out.push(s);
        }
    }
    out
}

/// Per-output weights `λₒ` of the loss.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum OutputWeighting {
    /// `λₒ = 1/var(yₒ)` over the training set (1 for a constant output): both outputs count
    /// equally although the force (N) is typically ~10–30× the yaw torque (N·m). Default.
    #[default]
    InverseVariance,
    /// `λₒ = 1`: plain MSE in physical units (dominated by the force).
    Equal,
}

/// Settings of [`train`]. Defaults suit a few thousand samples of the default robot.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainSettings {
    /// Hidden-layer width `N_h`, `1..=MAX_HIDDEN`. Default 20 here; 10 (the NN controller's
    /// default width) in [`crate::study::study_train_settings`], which `wmr train` and
    /// `wmr compare` start from.
    pub hidden: usize,
    /// Most passes over the training set. Default 300.
    pub epochs: usize,
    /// Adam step size `α` for `V̂` (units of `V̂` per step; for `Ŵ` see `scale_output_steps`).
    /// Default 0.01.
    pub learning_rate: f64,
    /// Cosine annealing: the step size of epoch `e` (1-based) is `α (q + (1 − q)(1 + cos(π(e−1)/epochs))/2)`
    /// with `q` this fraction (1: constant step). Default 0.1.
    pub final_learning_rate_fraction: f64,
    /// Samples per mini-batch (the last batch of an epoch may be smaller). Default 32.
    pub batch_size: usize,
    /// Fraction of the blocks held out for validation, in (0, 1) ([`train`] only). Default 0.2.
    pub validation_fraction: f64,
    /// Length of a validation block, in samples ([`train`] only): whole contiguous blocks are
    /// held out, so the validation set is not just the training set shifted by one tick.
    /// Choose it longer than the log's correlation time. Default 200 (2 s at T_c = 10 ms).
    pub validation_block: usize,
    /// Seed of everything random: `V̂` (via `NnWeights::random(hidden, init_scale, seed)`),
    /// the split and the mini-batch order. Default 1.
    pub seed: u64,
    /// Initial `V̂` uniform in `[−init_scale, init_scale]`. Inputs are raw (the online controller
    /// feeds raw x): in the realistic box (|v| ≤ 1 m/s, |ω| ≤ 2 rad/s, |v̇| ≤ 2 m/s², |ω̇| ≤ 4
    /// rad/s²) `E‖x‖² ≈ 11`, so a pre-activation has standard deviation ≈ 1.9·init_scale. With 2
    /// (std ≈ 4) every unit is responsive on a slab of the box and saturated elsewhere: steep,
    /// varied features, which fit the Coulomb-friction ridges and the `v ω` term far better than
    /// near-linear units (0.5 or less; see `docs/training.md`). Default 2.
    pub init_scale: f64,
    /// L2 penalty `(weight_decay/2)(‖Ŵ‖² + ‖V̂‖²)` added to the loss (dimensionless per weight²,
    /// as the loss). Keeps weight norms — and with them the controller's robust term
    /// `K_Z‖Ẑ‖` — small. Default 0.
    pub weight_decay: f64,
    /// Start `Ŵ` at the least-squares fit for the initial hidden layer (else `Ŵ = 0`). Default true.
    pub least_squares_init: bool,
    /// Ridge of that least-squares fit, relative to the mean diagonal of `ΦᵀΦ` (Φ: hidden
    /// features). Default 1e-8; raise it if the fitted `Ŵ` is large.
    pub ridge: f64,
    /// Loss weights per output. Default inverse variance.
    pub output_weighting: OutputWeighting,
    /// Scale Adam's step for output `o`'s weights `Ŵ_{·o}` by the standard deviation of `yₒ`
    /// (N, N·m): Adam then moves `Ŵ` as it would the weights of a network with unit-variance
    /// outputs. Default true.
    pub scale_output_steps: bool,
    /// Early stopping: stop after this many epochs without a new best validation loss (the best
    /// weights are returned in any case); 0 never stops early. Default 100.
    pub patience: usize,
}

impl Default for TrainSettings {
    fn default() -> Self {
        Self {
            hidden: 20,
            epochs: 300,
            learning_rate: 0.01,
            final_learning_rate_fraction: 0.1,
            batch_size: 32,
            validation_fraction: 0.2,
            validation_block: 200,
            seed: 1,
            init_scale: 2.0,
            weight_decay: 0.0,
            least_squares_init: true,
            ridge: 1e-8,
            output_weighting: OutputWeighting::InverseVariance,
            scale_output_steps: true,
            patience: 100,
        }
    }
}

/// Adam's first-moment decay β₁ (Kingma & Ba 2015).
pub const ADAM_BETA1: f64 = 0.9;
/// Adam's second-moment decay β₂.
pub const ADAM_BETA2: f64 = 0.999;
/// Adam's ε (added to `√v̂`).
pub const ADAM_EPSILON: f64 = 1e-8;

/// Why training could not start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TrainError {
    /// A stop was requested ([`crate::runner::request_stop`]) during training: no weights.
    #[error("training stopped by a stop request (no weights)")]
    Stopped,
    /// Not enough samples.
    #[error("too few {which} samples: {found}; need at least {needed}")]
    TooFewSamples {
        /// `all`, `training` or `validation`.
        which: &'static str,
        /// How many there are.
        found: usize,
        /// How many are needed.
        needed: usize,
    },
    /// A sample holds NaN or ±∞.
    #[error("{which} sample {index}: `{field}` is {value}; expected a finite number")]
    NonFinite {
        /// `all`, `training` or `validation`.
        which: &'static str,
        /// Index of the sample in the slice given.
        index: usize,
        /// `x[i]` or `y[o]`.
        field: String,
        /// The value.
        value: f64,
    },
    /// `hidden` is outside `1..=MAX_HIDDEN`.
    #[error("`hidden` is {found}; expected 1..={max}")]
    Hidden {
        /// The value.
        found: usize,
        /// `MAX_HIDDEN`.
        max: usize,
    },
    /// Another setting is out of range.
    #[error("setting `{key}` is {value}; expected {expected}")]
    Setting {
        /// The setting's name.
        key: &'static str,
        /// Its value.
        value: f64,
        /// What is allowed.
        expected: &'static str,
    },
}

impl TrainSettings {
    /// Reads a settings file (TOML with the keys of `docs/training.md`; absent keys keep their
    /// defaults) and checks it: every problem names the file, the key and its line.
    pub fn load(path: &std::path::Path) -> Result<Self, crate::error::InputError> {
        let text = crate::io::read_text(path).map_err(|e| crate::error::InputError::io(path, e))?;
        Self::parse(&text, &path.display().to_string())
    }

    /// [`load`](Self::load) with the keys the file leaves out taken from `base` instead of
    /// [`Default`] (`wmr train --settings` starts from [`crate::study::study_train_settings`],
    /// so `hidden` is 10 there, as without a file).
    pub fn load_over(path: &std::path::Path, base: &TrainSettings) -> Result<Self, crate::error::InputError> {
        let text = crate::io::read_text(path).map_err(|e| crate::error::InputError::io(path, e))?;
        Self::parse_over(&text, &path.display().to_string(), base)
    }

    /// [`parse`](Self::parse) with the keys the text leaves out taken from `base`.
    pub fn parse_over(text: &str, origin: &str, base: &TrainSettings) -> Result<Self, crate::error::InputError> {
        use crate::error::{InputError, InputIssue};
        // Checked (every problem located) as a file over the defaults, then its keys laid over `base`.
        let from_file = Self::parse(text, origin)?;
        let fail = |e: &dyn std::fmt::Display| {
            InputError::one(origin, InputIssue { key: String::new(), value: None, expected: e.to_string(), line: None })
        };
        let given: toml::Table = toml::from_str(text).map_err(|e| fail(&e))?;
        let file_table = toml::Table::try_from(from_file).map_err(|e| fail(&e))?;
        let mut merged = toml::Table::try_from(*base).map_err(|e| fail(&e))?;
        for k in given.keys() {
            if let Some(v) = file_table.get(k) {
                merged.insert(k.clone(), v.clone());
            }
        }
        let s: TrainSettings = merged.try_into().map_err(|e: toml::de::Error| fail(&e))?;
        s.validate().map_err(|e| fail(&e))?;
        Ok(s)
    }

    /// Parses and checks settings text; `origin` names it in messages.
    pub fn parse(text: &str, origin: &str) -> Result<Self, crate::error::InputError> {
        use crate::error::{InputError, InputIssue};
        let doc = crate::diag::Document::parse(text).map_err(|i| InputError::one(origin, i))?;
        let s: TrainSettings = doc.deserialize(train_words).map_err(|issues| InputError::Invalid { file: origin.to_string(), issues })?;
        let issue = match s.validate() {
            Ok(()) => return Ok(s),
            Err(TrainError::Hidden { found, max }) => InputIssue::new("hidden", found, format!("an integer in 1..={max}")),
            Err(TrainError::Setting { key, value, expected }) => InputIssue::new(key, crate::diag::num(value), expected),
            Err(e) => InputIssue { key: String::new(), value: None, expected: e.to_string(), line: None },
        };
        Err(InputError::Invalid { file: origin.to_string(), issues: doc.locate(vec![issue]) })
    }

    /// Checks every setting: `hidden` in `1..=MAX_HIDDEN`, `epochs`, `batch_size` and
    /// `validation_block` ≥ 1, `learning_rate` and `init_scale` finite and > 0, `weight_decay`
    /// and `ridge` finite and ≥ 0, `final_learning_rate_fraction` in [0, 1],
    /// `validation_fraction` in (0, 1).
    pub fn validate(&self) -> Result<(), TrainError> {
        if !(1..=MAX_HIDDEN).contains(&self.hidden) {
            return Err(TrainError::Hidden { found: self.hidden, max: MAX_HIDDEN });
        }
        let bad = |key, value, expected| Err(TrainError::Setting { key, value, expected });
        for (key, v) in [("epochs", self.epochs), ("batch_size", self.batch_size), ("validation_block", self.validation_block)] {
            if v == 0 {
                return bad(key, 0.0, "an integer >= 1");
            }
        }
        for (key, v) in [("learning_rate", self.learning_rate), ("init_scale", self.init_scale)] {
            if !(v.is_finite() && v > 0.0) {
                return bad(key, v, "a finite number > 0");
            }
        }
        for (key, v) in [("weight_decay", self.weight_decay), ("ridge", self.ridge)] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(key, v, "a finite number >= 0");
            }
        }
        let q = self.final_learning_rate_fraction;
        if !(0.0..=1.0).contains(&q) {
            return bad("final_learning_rate_fraction", q, "a number in [0, 1]");
        }
        if !(self.validation_fraction > 0.0 && self.validation_fraction < 1.0) {
            return bad("validation_fraction", self.validation_fraction, "a number in (0, 1)");
        }
        Ok(())
    }
}

/// How training ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum StopReason {
    /// All `epochs` were run.
    EpochLimit,
    /// `patience` epochs passed without a better validation loss.
    EarlyStopped,
    /// A loss or weight became non-finite (learning rate far too high); the best weights so far
    /// are returned.
    Diverged,
}

/// The outcome of [`train`].
#[derive(Clone, Debug, PartialEq)]
pub struct TrainReport {
    /// The weights of the epoch with the lowest validation loss (epoch 0: after the
    /// least-squares initialisation, before any Adam step).
    pub weights: NnWeights,
    /// RMSE of `weights` on the training set, per output (N, N·m).
    pub train_rmse: [f64; 2],
    /// RMSE of `weights` on the validation set, per output (N, N·m).
    pub validation_rmse: [f64; 2],
    /// RMSE on the validation set of the untrained network `NnWeights::random(hidden,
    /// init_scale, seed)` (Ŵ = 0, so f̂ = 0: the RMS of the targets), the online controller's
    /// start without offline training (N, N·m).
    pub untrained_validation_rmse: [f64; 2],
    /// RMSE on the validation set after the least-squares initialisation of Ŵ, before Adam
    /// (equal to the untrained one when `least_squares_init` is off) (N, N·m).
    pub initial_validation_rmse: [f64; 2],
    /// The loss weights `λₒ` used (1/N², 1/(N·m)²).
    pub output_weights: [f64; 2],
    /// Number of Adam epochs run.
    pub epochs_run: usize,
    /// Epoch whose weights are returned (0 = before Adam).
    pub best_epoch: usize,
    /// How training ended.
    pub stop: StopReason,
    /// Training samples used.
    pub n_train: usize,
    /// Validation samples used.
    pub n_validation: usize,
    /// `(epoch, train_loss, validation_loss)` after each epoch, starting with epoch 0 (before
    /// Adam); losses are `L` above (dimensionless with inverse-variance weights; without the
    /// weight-decay term), each over the whole set at the epoch's final weights.
    pub history: Vec<(usize, f64, f64)>,
}

impl TrainReport {
    /// A `meta` object for the weight file: the RMSEs, epochs, sample counts and `settings`
    /// (add `trained_on` yourself).
    pub fn meta(&self, settings: &TrainSettings) -> Meta {
        let mut m = Meta::new();
        let pair = |a: [f64; 2]| Value::from(a.to_vec());
        m.insert("trained_by".into(), Value::from("wmr-sim train (Adam, Kingma & Ba 2015)"));
        m.insert("rmse_units".into(), Value::from(vec!["N", "N m"]));
        m.insert("train_rmse".into(), pair(self.train_rmse));
        m.insert("validation_rmse".into(), pair(self.validation_rmse));
        m.insert("untrained_validation_rmse".into(), pair(self.untrained_validation_rmse));
        m.insert("epochs_run".into(), Value::from(self.epochs_run));
        m.insert("best_epoch".into(), Value::from(self.best_epoch));
        m.insert("samples".into(), serde_json::json!({"train": self.n_train, "validation": self.n_validation}));
        if let Ok(s) = serde_json::to_value(settings) {
            m.insert("settings".into(), s);
        }
        m
    }
}

fn check_finite(which: &'static str, samples: &[Sample]) -> Result<(), TrainError> {
    for (index, s) in samples.iter().enumerate() {
        let bad = (s.x.iter().position(|v| !v.is_finite()).map(|i| (format!("x[{i}]"), s.x[i])))
            .or_else(|| s.y.iter().position(|v| !v.is_finite()).map(|o| (format!("y[{o}]"), s.y[o])));
        if let Some((field, value)) = bad {
            return Err(TrainError::NonFinite { which, index, field, value });
        }
    }
    Ok(())
}

/// The block split of [`train`]: indices of the training and validation samples among `n`.
/// Samples are cut into consecutive blocks of `validation_block`; a seeded random
/// `validation_fraction` of the blocks (at least one, and not all) is held out.
pub fn split_indices(n: usize, settings: &TrainSettings) -> (Vec<usize>, Vec<usize>) {
    let b = settings.validation_block.max(1);
    let nb = n.div_ceil(b);
    if nb < 2 {
        return ((0..n).collect(), Vec::new());
    }
    let nv = ((settings.validation_fraction * nb as f64).round() as usize).clamp(1, nb - 1);
    let mut blocks: Vec<usize> = (0..nb).collect();
    shuffle(&mut blocks, &mut SplitMix64::for_stream(settings.seed, 1));
    let mut held = vec![false; nb];
    for &k in &blocks[..nv] {
        held[k] = true;
    }
    (0..n).partition(|i| !held[i / b])
}

/// Fisher–Yates shuffle.
fn shuffle(a: &mut [usize], g: &mut SplitMix64) {
    for i in (1..a.len()).rev() {
        let j = (g.next_u64() % (i as u64 + 1)) as usize;
        a.swap(i, j);
    }
}

/// Trains on `samples`, holding out whole blocks for validation ([`split_indices`]).
///
/// Errors: invalid settings, a non-finite sample, fewer than two blocks or fewer than
/// `hidden + 1` training samples.
pub fn train(samples: &[Sample], settings: &TrainSettings) -> Result<TrainReport, TrainError> {
    settings.validate()?;
    check_finite("all", samples)?;
    let needed = settings.validation_block + 1;
    if samples.len() < needed {
        return Err(TrainError::TooFewSamples { which: "all", found: samples.len(), needed });
    }
    let (ti, vi) = split_indices(samples.len(), settings);
    let pick = |ix: &[usize]| ix.iter().map(|&i| samples[i]).collect::<Vec<_>>();
    train_split(&pick(&ti), &pick(&vi), settings)
}

/// Trains on `train`, validating on `validation` (e.g. whole runs held out);
/// `validation_fraction` and `validation_block` are not used.
pub fn train_split(train: &[Sample], validation: &[Sample], settings: &TrainSettings) -> Result<TrainReport, TrainError> {
    train_split_with_progress(train, validation, settings, &mut |_, _| {})
}

/// [`train_split`], calling `progress(epoch, epochs)` after every epoch (1-based; training may
/// stop before `epochs`, early or on divergence). The result does not depend on the callback.
pub fn train_split_with_progress(
    train: &[Sample],
    validation: &[Sample],
    settings: &TrainSettings,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<TrainReport, TrainError> {
    settings.validate()?;
    check_finite("training", train)?;
    check_finite("validation", validation)?;
    let h = settings.hidden;
    if train.len() < h + 1 {
        return Err(TrainError::TooFewSamples { which: "training", found: train.len(), needed: h + 1 });
    }
    if validation.is_empty() {
        return Err(TrainError::TooFewSamples { which: "validation", found: 0, needed: 1 });
    }
    let lambda = output_weights(train, settings.output_weighting);

    let mut net = NnWeights::random(h, settings.init_scale, settings.seed);
    let untrained_validation_rmse = evaluate(&net, validation, lambda).1;
    if settings.least_squares_init {
        least_squares_w(&mut net, train, settings.ridge);
    }
    let (mut train_loss, _) = evaluate(&net, train, lambda);
    let (mut best_loss, initial_validation_rmse) = evaluate(&net, validation, lambda);
    let mut history = vec![(0, train_loss, best_loss)];
    let mut best = net.clone();
    let (mut best_epoch, mut epochs_run, mut stop) = (0, 0, StopReason::EpochLimit);

    let sd = output_sd(train);
    let w_alpha = if settings.scale_output_steps {
        [settings.learning_rate * sd[0], settings.learning_rate * sd[1]]
    } else {
        [settings.learning_rate; 2]
    };
    let mut adam = Adam::new(h);
    let mut grad = NnWeights::zeros(h);
    let mut order: Vec<usize> = (0..train.len()).collect();
    let mut g = SplitMix64::for_stream(settings.seed, 2);
    for epoch in 1..=settings.epochs {
        if crate::runner::stop_requested() {
            return Err(TrainError::Stopped);
        }
        shuffle(&mut order, &mut g);
        let frac = settings.final_learning_rate_fraction;
        let c = frac + (1.0 - frac) * 0.5 * (1.0 + libm::cos(std::f64::consts::PI * (epoch - 1) as f64 / settings.epochs as f64));
        let w_alpha = [c * w_alpha[0], c * w_alpha[1]];
        for batch in order.chunks(settings.batch_size) {
            batch_gradient(&net, train, batch, lambda, &mut grad);
            adam.step(&mut net, &grad, c * settings.learning_rate, w_alpha, settings.weight_decay);
        }
        epochs_run = epoch;
        progress(epoch, settings.epochs);
        let val_loss;
        (train_loss, _) = evaluate(&net, train, lambda);
        (val_loss, _) = evaluate(&net, validation, lambda);
        history.push((epoch, train_loss, val_loss));
        if !(train_loss.is_finite() && val_loss.is_finite() && net.is_finite()) {
            stop = StopReason::Diverged;
            break;
        }
        if val_loss < best_loss {
            best_loss = val_loss;
            best.clone_from(&net);
            best_epoch = epoch;
        } else if settings.patience > 0 && epoch - best_epoch >= settings.patience {
            stop = StopReason::EarlyStopped;
            break;
        }
    }
    Ok(TrainReport {
        train_rmse: evaluate(&best, train, lambda).1,
        validation_rmse: evaluate(&best, validation, lambda).1,
        weights: best,
        untrained_validation_rmse,
        initial_validation_rmse,
        output_weights: lambda,
        epochs_run,
        best_epoch,
        stop,
        n_train: train.len(),
        n_validation: validation.len(),
        history,
    })
}

/// RMSE of `weights` on `samples`, per output (N, N·m); zeros for no samples.
pub fn rmse(weights: &NnWeights, samples: &[Sample]) -> [f64; 2] {
    evaluate(weights, samples, [1.0, 1.0]).1
}

/// Standard deviation of each target over `train` (1 for a constant output).
fn output_sd(train: &[Sample]) -> [f64; 2] {
    let n = train.len() as f64;
    let mut out = [1.0; 2];
    for (o, sd) in out.iter_mut().enumerate() {
        let mean = train.iter().map(|s| s.y[o]).sum::<f64>() / n;
        let var = train.iter().map(|s| (s.y[o] - mean) * (s.y[o] - mean)).sum::<f64>() / n;
        if var > 0.0 && var.is_finite() {
            *sd = var.sqrt();
        }
    }
    out
}

/// `λₒ` from the training targets.
fn output_weights(train: &[Sample], w: OutputWeighting) -> [f64; 2] {
    match w {
        OutputWeighting::Equal => [1.0, 1.0],
        OutputWeighting::InverseVariance => {
            let n = train.len() as f64;
            let mut out = [1.0; 2];
            for (o, l) in out.iter_mut().enumerate() {
                let mean = train.iter().map(|s| s.y[o]).sum::<f64>() / n;
                let var = train.iter().map(|s| (s.y[o] - mean) * (s.y[o] - mean)).sum::<f64>() / n;
                if var > 0.0 && (1.0 / var).is_finite() {
                    *l = 1.0 / var;
                }
            }
            out
        }
    }
}

/// Loss `L` (without weight decay) and per-output RMSE over `data`.
fn evaluate(net: &NnWeights, data: &[Sample], lambda: [f64; 2]) -> (f64, [f64; 2]) {
    let (mut sig, mut z) = ([0.0; MAX_HIDDEN], [0.0; MAX_HIDDEN]);
    let mut se = [0.0; 2];
    for s in data {
        let f = net.forward(&s.x, &mut sig, &mut z);
        for o in 0..2 {
            let e = f[o] - s.y[o];
            se[o] += e * e;
        }
    }
    let n = data.len().max(1) as f64;
    let loss = 0.5 * (lambda[0] * se[0] + lambda[1] * se[1]) / n;
    (loss, [(se[0] / n).sqrt(), (se[1] / n).sqrt()])
}

/// Loss `L` over the samples `batch` of `data` and its gradient (by back-propagation) into
/// `grad` (same layout as the weights).
///
/// With `eₒ = f̂ₒ − yₒ`, `gₒ = λₒ eₒ / B`: `∂L/∂Ŵ_{ko} = Σ gₒ σ̂_k`,
/// `∂L/∂V̂_{ji} = Σ (Σₒ Ŵ_{j+1,o} gₒ) σ_j (1 − σ_j) x_i`.
fn batch_gradient(net: &NnWeights, data: &[Sample], batch: &[usize], lambda: [f64; 2], grad: &mut NnWeights) -> f64 {
    let h = net.hidden;
    grad.hidden = h;
    for r in grad.v[..h].iter_mut() {
        *r = [0.0; NN_INPUTS];
    }
    for r in grad.w_rows_mut() {
        *r = [0.0; 2];
    }
    let (mut sig, mut z) = ([0.0; MAX_HIDDEN], [0.0; MAX_HIDDEN]);
    let scale = 1.0 / batch.len() as f64;
    let mut loss = 0.0;
    for &n in batch {
        let s = &data[n];
        let f = net.forward(&s.x, &mut sig, &mut z);
        let e = [f[0] - s.y[0], f[1] - s.y[1]];
        loss += lambda[0] * e[0] * e[0] + lambda[1] * e[1] * e[1];
        let g = [lambda[0] * e[0] * scale, lambda[1] * e[1] * scale];
        grad.w_bias[0] += g[0];
        grad.w_bias[1] += g[1];
        for (((&sj, gw), w), gv_row) in sig[..h].iter().zip(&mut grad.w_hidden[..h]).zip(&net.w_hidden[..h]).zip(&mut grad.v[..h]) {
            gw[0] += g[0] * sj;
            gw[1] += g[1] * sj;
            let d = (w[0] * g[0] + w[1] * g[1]) * sj * (1.0 - sj);
            for (gv, xi) in gv_row.iter_mut().zip(&s.x) {
                *gv += d * xi;
            }
        }
    }
    0.5 * loss * scale
}

/// The active weights (`V̂` rows `..hidden`, then `Ŵ` rows `..=hidden`) in a fixed order.
fn params_mut(n: &mut NnWeights) -> impl Iterator<Item = &mut f64> {
    let h = n.hidden;
    let (v, w_bias, w_hidden) = (&mut n.v, &mut n.w_bias, &mut n.w_hidden);
    v[..h].iter_mut().flatten().chain(w_bias.iter_mut()).chain(w_hidden[..h].iter_mut().flatten())
}

fn params(n: &NnWeights) -> impl Iterator<Item = &f64> {
    let h = n.hidden;
    n.v[..h].iter().flatten().chain(n.w_rows().flatten())
}

/// Adam's state (Kingma & Ba 2015, Algorithm 1): moment estimates in the weights' layout, and
/// `β₁ᵗ`, `β₂ᵗ` kept as running products (portable, unlike `powi`).
struct Adam {
    m: NnWeights,
    s: NnWeights,
    b1t: f64,
    b2t: f64,
}

impl Adam {
    fn new(hidden: usize) -> Self {
        Self { m: NnWeights::zeros(hidden), s: NnWeights::zeros(hidden), b1t: 1.0, b2t: 1.0 }
    }

    /// `θ ← θ − α m̂/(√ŝ + ε)` with `g = ∇L + weight_decay·θ`, `m ← β₁m + (1−β₁)g`,
    /// `s ← β₂s + (1−β₂)g²`, `m̂ = m/(1−β₁ᵗ)`, `ŝ = s/(1−β₂ᵗ)`.
    fn step(&mut self, net: &mut NnWeights, grad: &NnWeights, alpha: f64, w_alpha: [f64; 2], weight_decay: f64) {
        self.b1t *= ADAM_BETA1;
        self.b2t *= ADAM_BETA2;
        let (c1, c2) = (1.0 / (1.0 - self.b1t), 1.0 / (1.0 - self.b2t));
        let nv = net.hidden * NN_INPUTS;
        for (k, (((p, &g), m), s)) in
            params_mut(net).zip(params(grad)).zip(params_mut(&mut self.m)).zip(params_mut(&mut self.s)).enumerate()
        {
            let g = g + weight_decay * *p;
            *m = ADAM_BETA1 * *m + (1.0 - ADAM_BETA1) * g;
            *s = ADAM_BETA2 * *s + (1.0 - ADAM_BETA2) * g * g;
            let a = if k < nv { alpha } else { w_alpha[(k - nv) % 2] };
            *p -= a * (*m * c1) / ((*s * c2).sqrt() + ADAM_EPSILON);
        }
    }
}

/// Sets `Ŵ` to the ridge least-squares fit `(ΦᵀΦ + ρI)⁻¹ΦᵀY` on the hidden features
/// `Φₙ = σ̂(xₙ)` of the current `V̂` (each output separately, so `λ` does not matter), with
/// `ρ = ridge · tr(ΦᵀΦ)/(N_h+1)`. Leaves `Ŵ` as it was if the solve fails.
fn least_squares_w(net: &mut NnWeights, data: &[Sample], ridge: f64) {
    let p = net.hidden + 1;
    let mut a = DMatrix::<f64>::zeros(p, p);
    let mut b = DMatrix::<f64>::zeros(p, 2);
    let (mut sig, mut z) = ([0.0; MAX_HIDDEN], [0.0; MAX_HIDDEN]);
    for s in data {
        net.forward(&s.x, &mut sig, &mut z);
        // σ̂ = (1, σ(V̂ᵀx)): the bias unit, then the hidden units.
        let phi = |k: usize| if k == 0 { 1.0 } else { sig[k - 1] };
        for r in 0..p {
            for c in 0..=r {
                a[(r, c)] += phi(r) * phi(c);
            }
            b[(r, 0)] += phi(r) * s.y[0];
            b[(r, 1)] += phi(r) * s.y[1];
        }
    }
    let rho = ridge * a.trace() / p as f64;
    for r in 0..p {
        for c in 0..r {
            a[(c, r)] = a[(r, c)];
        }
        a[(r, r)] += rho;
    }
    if let Some(ch) = a.cholesky() {
        let x = ch.solve(&b);
        if x.iter().all(|v| v.is_finite()) {
            for k in 0..p {
                *net.w_row_mut(k) = [x[(k, 0)], x[(k, 1)]];
            }
        }
    }
}

/// Words for the keys of training-settings files (`docs/training.md`).
pub const TRAIN_WORDS: &[(&str, &str)] = &[
    ("hidden", "a whole number in 1..=64"),
    ("epochs", "a whole number >= 1"),
    ("learning_rate", "a number > 0"),
    ("final_learning_rate_fraction", "a number in [0, 1]"),
    ("batch_size", "a whole number >= 1"),
    ("validation_fraction", "a number in (0, 1)"),
    ("validation_block", "a whole number of samples >= 1"),
    ("seed", "a whole number >= 0"),
    ("init_scale", "a number > 0"),
    ("weight_decay", "a number >= 0"),
    ("least_squares_init", "true or false"),
    ("ridge", "a number >= 0"),
    ("output_weighting", "\"inverse_variance\" or \"equal\""),
    ("scale_output_steps", "true or false"),
    ("patience", "a whole number of epochs >= 0"),
];

/// [`Words`](crate::diag::Words) of training-settings files.
pub fn train_words(key: &str) -> Option<&'static str> {
    crate::diag::table_words(TRAIN_WORDS, key)
}

#[cfg(test)]
mod tests_support {
    use super::*;
    use wmr_core::dynamics;
    use wmr_core::params::Friction;

    pub fn robot() -> RobotParams {
        RobotParams { friction: Friction { viscous: 0.02, coulomb: 0.1, smoothing: 1.0 }, ..Default::default() }
    }

    /// Samples of the true inverse model at random (ν, ν̇) in the realistic box.
    pub fn synthetic(n: usize, seed: u64) -> Vec<Sample> {
        let p = robot();
        let mut g = SplitMix64::new(seed);
        (0..n)
            .map(|_| {
                let nu = Vector2::new(g.uniform_in(-1.0, 1.0), g.uniform_in(-2.0, 2.0));
                let nu_dot = Vector2::new(g.uniform_in(-2.0, 2.0), g.uniform_in(-4.0, 4.0));
                let y = dynamics::generalised_force(&p, nu, nu, nu_dot);
                Sample { x: input_vector(nu, nu_dot, nu), y: [y[0], y[1]] }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::tests_support::*;
    use super::*;
    use wmr_core::dynamics;

    #[test]
    fn gradient_matches_central_differences() {
        let data = synthetic(40, 5);
        let mut net = NnWeights::random(5, 0.7, 9);
        let mut g = SplitMix64::new(3);
        for r in net.w_rows_mut() {
            *r = [g.uniform_in(-20.0, 20.0), g.uniform_in(-2.0, 2.0)];
        }
        let batch: Vec<usize> = (0..40).step_by(3).collect();
        let lambda = [1.0 / 400.0, 1.0 / 2.0];
        let mut grad = NnWeights::zeros(5);
        let loss = batch_gradient(&net, &data, &batch, lambda, &mut grad);
        let mut scratch = NnWeights::zeros(5);
        assert!((loss - evaluate(&net, &batch.iter().map(|&i| data[i]).collect::<Vec<_>>(), lambda).0).abs() < 1e-12 * loss);
        let analytic: Vec<f64> = params(&grad).copied().collect();
        let n_params = analytic.len();
        assert_eq!(n_params, 5 * 7 + 6 * 2);
        for (k, &ga) in analytic.iter().enumerate() {
            let eps = 1e-6;
            let mut at = |d: f64| {
                let mut pn = net.clone();
                *params_mut(&mut pn).nth(k).unwrap() += d;
                batch_gradient(&pn, &data, &batch, lambda, &mut scratch)
            };
            let gn = (at(eps) - at(-eps)) / (2.0 * eps);
            assert!((ga - gn).abs() <= 1e-6 * (1.0 + gn.abs()), "parameter {k}: backprop {ga}, central difference {gn}");
        }
    }

    #[test]
    fn learns_the_true_inverse_model() {
        let data = synthetic(3000, 21);
        let settings = TrainSettings { epochs: 200, ..Default::default() };
        let t0 = std::time::Instant::now();
        let r = train(&data, &settings).unwrap();
        let dt = t0.elapsed().as_secs_f64();
        eprintln!(
            "train {:?} val {:?} untrained {:?} ls-init {:?} epochs {} best {} {:?} ({:.1} ms/epoch) |W| {:.1} |V| {:.2}",
            r.train_rmse,
            r.validation_rmse,
            r.untrained_validation_rmse,
            r.initial_validation_rmse,
            r.epochs_run,
            r.best_epoch,
            r.stop,
            1e3 * dt / r.epochs_run.max(1) as f64,
            r.weights.w_norm2().sqrt(),
            r.weights.v_norm2().sqrt()
        );
        for o in 0..2 {
            assert!(
                r.validation_rmse[o] * 10.0 <= r.untrained_validation_rmse[o],
                "output {o}: held-out RMSE {} is not 10x below the untrained network's {}",
                r.validation_rmse[o],
                r.untrained_validation_rmse[o]
            );
        }
    }

    #[test]
    fn training_is_deterministic() {
        let data = synthetic(600, 4);
        let s = TrainSettings { hidden: 8, epochs: 20, validation_block: 50, ..Default::default() };
        let a = train(&data, &s).unwrap();
        let b = train(&data, &s).unwrap();
        let bits = |r: &TrainReport| params(&r.weights).map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a), bits(&b));
        assert_eq!(a, b, "same data and seed must give the same report, history included");
        let c = train(&data, &TrainSettings { seed: 2, ..s }).unwrap();
        assert_ne!(bits(&a), bits(&c), "another seed should give other weights");
    }

    #[test]
    fn split_holds_out_whole_blocks() {
        let s = TrainSettings { validation_block: 10, validation_fraction: 0.25, seed: 5, ..Default::default() };
        let (t, v) = split_indices(195, &s);
        assert_eq!(t.len() + v.len(), 195);
        let mut all: Vec<usize> = t.iter().chain(&v).copied().collect();
        all.sort_unstable();
        assert_eq!(all, (0..195).collect::<Vec<_>>());
        // 20 blocks, 5 held out, each whole.
        let blocks: std::collections::BTreeSet<usize> = v.iter().map(|i| i / 10).collect();
        assert_eq!(blocks.len(), 5);
        for b in &blocks {
            let n = v.iter().filter(|&&i| i / 10 == *b).count();
            assert_eq!(n, if *b == 19 { 5 } else { 10 });
        }
        assert_eq!(split_indices(195, &s), (t, v), "deterministic");
    }

    #[test]
    fn refuses_bad_input() {
        let data = synthetic(300, 1);
        let s = TrainSettings { hidden: 4, epochs: 2, validation_block: 20, ..Default::default() };
        assert!(train(&data, &s).is_ok());
        for h in [0, MAX_HIDDEN + 1] {
            assert_eq!(train(&data, &TrainSettings { hidden: h, ..s }).unwrap_err(), TrainError::Hidden { found: h, max: MAX_HIDDEN });
        }
        assert!(matches!(train(&data[..20], &s), Err(TrainError::TooFewSamples { which: "all", found: 20, needed: 21 })));
        assert!(matches!(
            train_split(&data[..4], &data[4..], &s),
            Err(TrainError::TooFewSamples { which: "training", found: 4, needed: 5 })
        ));
        assert!(matches!(train_split(&data, &[], &s), Err(TrainError::TooFewSamples { which: "validation", .. })));
        let mut bad = data.clone();
        bad[17].x[4] = f64::NAN;
        let e = train(&bad, &s).unwrap_err();
        assert!(matches!(&e, TrainError::NonFinite { which: "all", index: 17, field, .. } if field == "x[4]"), "{e:?}");
        bad[17].x[4] = 0.0;
        bad[3].y[1] = f64::INFINITY;
        let e = train_split(&data, &bad, &s).unwrap_err();
        assert_eq!(e.to_string(), "validation sample 3: `y[1]` is inf; expected a finite number");
        for (key, t) in [
            ("learning_rate", TrainSettings { learning_rate: 0.0, ..s }),
            ("validation_fraction", TrainSettings { validation_fraction: 1.0, ..s }),
            ("epochs", TrainSettings { epochs: 0, ..s }),
            ("batch_size", TrainSettings { batch_size: 0, ..s }),
            ("init_scale", TrainSettings { init_scale: f64::NAN, ..s }),
            ("weight_decay", TrainSettings { weight_decay: -1.0, ..s }),
        ] {
            assert!(matches!(train(&data, &t), Err(TrainError::Setting { key: k, .. }) if k == key), "{key}");
        }
    }

    #[test]
    fn divergence_is_an_outcome_not_an_error() {
        let data = synthetic(400, 2);
        let s = TrainSettings { hidden: 6, epochs: 30, learning_rate: 1e300, validation_block: 40, ..Default::default() };
        let r = train(&data, &s).unwrap();
        assert!(r.weights.is_finite());
        assert!(r.validation_rmse.iter().all(|x| x.is_finite()));
        assert!(r.validation_rmse[0] <= r.initial_validation_rmse[0] + 1e-9, "the best (here: initial) weights are kept");
        assert_eq!((r.stop, r.best_epoch, r.epochs_run), (StopReason::Diverged, 0, 1));
        assert_eq!(r.validation_rmse, r.initial_validation_rmse);
    }

    /// A run of the true plant: torque `tau(k, t)` held over each tick of `tc`, the body dynamics
    /// integrated by forward Euler with `sub` sub-steps per tick (fine enough to stand for the
    /// continuous plant).
    fn euler_log(tc: f64, ticks: usize, sub: usize, mut tau: impl FnMut(usize, f64, Vector2<f64>) -> Vector2<f64>) -> Vec<LogRow> {
        let p = robot();
        let h = tc / sub as f64;
        let mut nu = Vector2::new(0.2, -0.3);
        let mut rows = Vec::with_capacity(ticks + 1);
        for k in 0..=ticks {
            let t = k as f64 * tc;
            let u = tau(k, t, nu);
            rows.push(LogRow { t, nu: [nu[0], nu[1]], torque: [u[0], u[1]], ..Default::default() });
            for _ in 0..sub {
                nu += dynamics::acceleration(&p, nu, u, Vector2::zeros()) * h;
            }
        }
        rows
    }

    /// Largest |y − f(x)| per output, f the true inverse model on the diagonal v_c = ν.
    fn residual(samples: &[Sample]) -> [f64; 2] {
        let p = robot();
        let mut out = [0.0f64; 2];
        for s in samples {
            assert_eq!((s.x[0], s.x[1], s.x[2]), (1.0, s.x[5], s.x[6]), "v_c := ν");
            let nu = Vector2::new(s.x[5], s.x[6]);
            let f = dynamics::generalised_force(&p, nu, nu, Vector2::new(s.x[3], s.x[4]));
            for o in 0..2 {
                out[o] = out[o].max((s.y[o] - f[o]).abs());
            }
        }
        out
    }

    fn smooth_torque(t: f64) -> Vector2<f64> {
        Vector2::new(0.3 + (2.0 * t).sin(), 0.8 * (3.0 * t).cos())
    }

    /// The experiment behind the default scheme: residuals of the three schemes on a smooth and
    /// on a per-tick-jumping torque, at two control periods. Results (max |residual| in N over
    /// 2 s, T_c = 10 ms → 5 ms) are quoted in `docs/training.md`.
    #[test]
    fn difference_schemes_error_orders() {
        let p = robot();
        let schemes = [Difference::Central, Difference::Forward, Difference::Midpoint];
        let mut noise = SplitMix64::new(8);
        let jitter: Vec<Vector2<f64>> = (0..=400).map(|_| Vector2::new(noise.uniform_in(-0.3, 0.3), noise.uniform_in(-0.3, 0.3))).collect();
        let mut res = [[[0.0; 2]; 3]; 2]; // [period][scheme][smooth, jumpy] (force, N)
        for (pi, tc) in [0.01, 0.005].into_iter().enumerate() {
            let ticks = (2.0 / tc) as usize;
            let smooth = euler_log(tc, ticks, 2000, |_, t, _| smooth_torque(t));
            // Jumps of the same size at both periods: a fresh offset every 10 ms.
            let jumpy = euler_log(tc, ticks, 2000, |_, t, _| smooth_torque(t) + jitter[(t / 0.01 + 1e-9) as usize]);
            for (si, &sch) in schemes.iter().enumerate() {
                let a = samples_from_log_with(&smooth, &p, sch);
                let b = samples_from_log_with(&jumpy, &p, sch);
                assert_eq!(a.len(), if sch == Difference::Central { ticks - 1 } else { ticks });
                res[pi][si] = [residual(&a)[0], residual(&b)[0]];
            }
        }
        eprintln!("max |force residual| N [[smooth, jumpy]; central, forward, midpoint]: T=10ms {:?}; T=5ms {:?}", res[0], res[1]);
        let [c, f, m] = [0, 1, 2];
        for r in &res {
            // Smooth torque: both one-tick-accuracy schemes are first order and alike; the
            // midpoint pair is far better.
            assert!(50.0 * r[m][0] < r[f][0].min(r[c][0]), "{r:?}");
            // Jumping torque: central is off by the jump, the held-tick schemes are not.
            assert!(r[c][1] > 100.0 * r[m][1], "{r:?}");
        }
        let ratio = |s: usize, k: usize| res[0][s][k] / res[1][s][k];
        assert!((1.6..2.5).contains(&ratio(f, 0)) && (1.6..2.5).contains(&ratio(c, 0)), "first order: {} {}", ratio(f, 0), ratio(c, 0));
        assert!(ratio(m, 0) > 3.2 && ratio(m, 1) > 3.2, "midpoint second order: {} {}", ratio(m, 0), ratio(m, 1));
        assert!(ratio(c, 1) < 1.3, "central does not converge under jumps: {}", ratio(c, 1));
    }

    #[test]
    fn samples_from_log_recover_the_inverse_model() {
        let p = robot();
        let tc = 0.01;
        let rows = euler_log(tc, 300, 2000, |_, t, _| smooth_torque(t));
        let s = samples_from_log(&rows, &p);
        assert_eq!(s.len(), 300);
        let y_max = s.iter().map(|s| s.y[0].abs()).fold(0.0, f64::max);
        let r = residual(&s);
        // Midpoint rule: O(T²) residual, measured 9e-4 N and 1.4e-4 N·m at T_c = 10 ms against
        // targets of up to 14 N (a forward difference at ν_k leaves ~0.1 N).
        assert!(r[0] < 2e-3 && r[1] < 3e-4, "residual {r:?} (N, N·m); targets up to {y_max} N");
        assert_eq!(s[7].y, [p.b_bar(Vector2::from(rows[7].torque))[0], p.b_bar(Vector2::from(rows[7].torque))[1]]);
        // Concatenated logs: the seam (time going back) and a NaN torque give no sample.
        let mut two = rows.clone();
        two.extend(rows.iter().take(50));
        two[100].torque[1] = f64::NAN;
        assert_eq!(samples_from_log(&two, &p).len(), 300 + 49 - 1);
        assert!(samples_from_log(&rows[..1], &p).is_empty());
        assert!(samples_from_log(&[], &p).is_empty());
    }

    /// The whole pipeline: log two runs of a feedback-controlled robot, train on one, validate on
    /// the other (`train_split`), and check the network reproduces the applied force.
    #[test]
    fn trains_on_a_log_and_generalises_to_another_run() {
        let p = robot();
        let run = |seed: u64| {
            let mut g = SplitMix64::new(seed);
            let (a, b) = (g.uniform_in(0.5, 1.0), g.uniform_in(0.3, 0.6));
            euler_log(0.01, 3000, 10, move |_, t, nu| {
                let target = Vector2::new(0.7 * (a * t).sin(), 1.5 * (b * t).sin());
                let e = target - nu;
                let f = Vector2::new(40.0 * e[0] + g.uniform_in(-15.0, 15.0), 3.0 * e[1] + g.uniform_in(-1.5, 1.5));
                p.b_bar_inv(f)
            })
        };
        let train_set = samples_from_log(&run(1), &p);
        let val_set = samples_from_log(&run(2), &p);
        let s = TrainSettings { hidden: 12, epochs: 60, ..Default::default() };
        let r = train_split(&train_set, &val_set, &s).unwrap();
        eprintln!(
            "log: train {:?} val {:?} untrained {:?} epochs {}",
            r.train_rmse, r.validation_rmse, r.untrained_validation_rmse, r.epochs_run
        );
        for o in 0..2 {
            assert!(
                r.validation_rmse[o] * 10.0 <= r.untrained_validation_rmse[o],
                "output {o}: other run's RMSE {} vs untrained {}",
                r.validation_rmse[o],
                r.untrained_validation_rmse[o]
            );
        }
    }
}
