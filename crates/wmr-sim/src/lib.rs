//! # wmr-sim — simulation of wheeled mobile robots under tracking control
//!
//! ## The front door
//!
//! The handful of types a library user needs are re-exported here, at the crate root, in three
//! groups; `use wmr_sim::prelude::*` ([`prelude`]) imports the ones a program names most, with
//! the `wmr_core` traits their methods need. Everything else stays in its module (the layers,
//! below), for the tools built on them.
//!
//! **(a) Load a scenario and run it** — a [`LoadedScenario`] (from a file, a built-in name or
//! TOML text: [`scenario::load_any`], [`scenario::builtin`], [`scenario::parse`]; or in code,
//! [`ScenarioBuilder`]) becomes a [`Prepared`] (every controller built, every input error
//! reported: [`InputError`]); each run gives a [`RunRecord`]: its [`RunStatus`], its
//! [`Metrics`] (computed with the scenario's [`MetricsSettings`]) and, as [`RunOptions`] ask,
//! kept [`LogRow`]s and CSV logs ([`CsvLogs`]); a batch fails with a [`RunError`].
//! `examples/quickstart.rs`:
//!
//! ```
//! use wmr_sim::{Prepared, RunOptions};
//!
//! let mut loaded = wmr_sim::scenario::builtin("line").expect("a built-in scenario")?;
//! loaded.scenario.simulation.duration = 2.0;
//! for rec in Prepared::new(loaded)?.run_all(&RunOptions::default())? {
//!     println!("{}: {}, RMS {:.4} m", rec.name, rec.status, rec.metrics.pos_rms_m);
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! **(b) Build a setup in code and run your own loop** — no scenario file: a [`Setup`] from
//! [`Setup::builder`] ([`SetupBuilder`], refused settings as a [`SetupError`]), with an
//! [`AnyReference`] (a `wmr_core::reference` line, circle or figure-eight, or a spline, in its
//! variant) and [`Disturbances`]; any `wmr_core` controller runs on it with [`simulate`] (each [`LogRow`] to
//! your closure; [`LyapunovObserver`] fills the V₁, V₂ columns) or [`simulate_unlogged`], which
//! give a [`RunSummary`]: [`RunStatus::Completed`], or [`RunStatus::Diverged`] with its
//! [`DivergeCause`]. A scenario's own objects come from [`build`] (`build::setup`,
//! `build::controller`). `examples/own_loop.rs`.
//!
//! **(c) Register a controller kind** — a [`ControllerKind`] (its typed `[controller.params]`
//! and how to build the controller from them and a [`BuildContext`]) added to a [`Registry`]
//! ([`Registry::register`], refusals as a [`RegistryError`]) may be named by a scenario loaded
//! with that registry ([`scenario::load_with`], [`scenario::parse_with`]) and runs like a
//! built-in kind everywhere; see [`registry`] and wmr-cli's `examples/custom_controller.rs`.
//!
//! ## The layers
//!
//! The `std` layers over [`wmr_core`] (`docs/architecture.md`; the table is `docs/layers.txt`,
//! checked against the imports by `tests/layers.rs`):
//!
//! - **base** — what every layer shares: input errors ([`error`]), every file read or written
//!   ([`io`]), safe printing ([`text`]), the C² spline ([`spline`]), a run's time grid
//!   ([`grid`]) and the metric settings (`scoring`, re-exported by [`metrics`]);
//! - **schema** — the file format, beside **run** and importing none of it: scenario files
//!   ([`scenario`], also built from tables or in code), their `[[disturbance]]` entries
//!   ([`disturbance_spec`]) and `[reference]` ([`scenario::ReferenceSpec`]), the controller
//!   kinds they may name ([`registry`]), the located diagnostics ([`diag`]) and editing by key
//!   path ([`edit`]);
//! - **run** — the closed loop of the model page's §8 ([`run`]) and its runtime objects,
//!   importing nothing of the file format: the setup ([`Setup`], made in code by
//!   [`Setup::builder`]), integrators and plant steppers ([`integrate`]), disturbances
//!   ([`disturbance`]), log rows ([`log`]), references ([`mod@reference`], [`sampled`]),
//!   logged-command playback ([`open_loop`]) and NN weight files ([`weights`]);
//! - **build** — a validated scenario into runtime objects: setup, disturbances, reference,
//!   controllers, observers ([`build`]), and the library's controller kinds ([`kinds`]);
//! - **study tools** — runs of a scenario ([`runner`]), metrics ([`metrics`]), the seed study
//!   ([`study`], [`experiment`], [`stats`], [`population`]) and its robustness envelope
//!   ([`envelope`]), claim 3's trajectory population ([`trajectories`]), identification
//!   ([`identify`]), sweeps ([`sweep`]), gain tuning ([`tune`]), offline training of the NN
//!   ([`train`]), the work estimates that guard every long job ([`work`]), and the MPC with both
//!   of its QP solvers on every QP, for the agreement tests and the solver benchmark
//!   ([`mpc_check`]).
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod build;
pub mod diag;
pub mod disturbance;
pub mod disturbance_spec;
pub mod edit;
pub mod envelope;
pub mod error;
pub mod experiment;
pub mod grid;
pub mod identify;
pub mod integrate;
pub mod io;
pub mod kinds;
pub mod log;
pub mod metrics;
#[cfg(feature = "clarabel")]
pub mod mpc_check;
pub mod open_loop;
pub(crate) mod par;
pub mod population;
pub mod reference;
pub(crate) mod reference_spec;
pub mod registry;
pub mod run;
pub mod runner;
pub mod sampled;
pub mod scenario;
pub(crate) mod scoring;
pub(crate) mod setup;
pub mod spline;
pub mod stats;
pub mod study;
pub mod sweep;
pub mod text;
pub mod train;
pub mod trajectories;
pub mod tune;
pub mod weights;
pub mod work;

// (a) Load a scenario and run it.
pub use error::InputError;
pub use metrics::{Metrics, MetricsSettings};
pub use runner::{CsvLogs, Prepared, RunError, RunOptions, RunRecord};
pub use scenario::{LoadedScenario, ScenarioBuilder};
// (b) Build a setup in code and run your own loop.
pub use disturbance::Disturbances;
pub use log::LogRow;
pub use reference::AnyReference;
pub use run::{simulate, simulate_unlogged, DivergeCause, LyapunovObserver, RunStatus, RunSummary, Setup, SetupBuilder, SetupError};
// (c) Register a controller kind.
pub use registry::{BuildContext, ControllerKind, Registry, RegistryError};

/// `use wmr_sim::prelude::*;`: what a program names most of the front door (groups (a)–(c) of
/// the [crate docs](crate); the error types, [`SetupBuilder`] (reached as `Setup::builder()`),
/// [`ScenarioBuilder`], [`CsvLogs`] and [`MetricsSettings`] stay at the root), and the
/// `wmr_core` traits that running or writing a controller needs
/// ([`Controller`](wmr_core::control::Controller), [`Reference`](wmr_core::reference::Reference)).
pub mod prelude {
    pub use crate::{
        simulate, simulate_unlogged, AnyReference, BuildContext, ControllerKind, Disturbances, DivergeCause, LoadedScenario, LogRow,
        LyapunovObserver, Metrics, Prepared, Registry, RunOptions, RunRecord, RunStatus, RunSummary, Setup,
    };
    #[doc(no_inline)]
    pub use wmr_core::control::Controller;
    #[doc(no_inline)]
    pub use wmr_core::reference::Reference;
}
