//! # wmr-sim — simulation of wheeled mobile robots under tracking control
//!
//! The `std` layers over [`wmr_core`], each using only those below it (`docs/architecture.md`):
//!
//! - **schema** — the file format: scenario files ([`scenario`], also built from tables or in
//!   code), the controller kinds they may name ([`registry`]), the located diagnostics
//!   ([`diag`], [`error`]), editing by key path ([`edit`]), and every file read or written
//!   ([`io`]);
//! - **build** — a validated scenario into runtime objects: setup, reference, controllers,
//!   observers ([`build`]);
//! - **run** — the closed loop of the model page's §8 ([`run`]), which imports nothing of the
//!   file format; integrators and plant steppers ([`integrate`]), disturbances
//!   ([`disturbance`]), log rows ([`log`]), stored references ([`mod@reference`], [`spline`],
//!   [`sampled`]) and logged-command playback ([`open_loop`]);
//! - **study tools** — runs of a scenario ([`runner`]), metrics ([`metrics`]), the seed study
//!   ([`study`]) and its robustness envelope ([`envelope`]), claim 3's trajectory population
//!   ([`trajectories`]), sweeps ([`sweep`]), gain tuning ([`tune`]), offline training of the NN
//!   ([`train`], [`weights`]), and the work estimates that guard every long job ([`work`]).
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
pub mod open_loop;
pub mod population;
pub mod reference;
pub mod reference_spec;
pub mod registry;
pub mod run;
pub mod runner;
pub mod sampled;
pub mod scenario;
pub mod scoring;
pub mod setup;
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
