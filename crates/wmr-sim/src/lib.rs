//! # wmr-sim — simulation of wheeled mobile robots under tracking control
//!
//! The `std` layer over [`wmr_core`]: integrators ([`integrate`]), the closed-loop run
//! ([`run`], whose exact meaning is the model page's §8), scenario files ([`scenario`]) and their
//! editing by key path ([`edit`]), logs ([`log`]), metrics ([`metrics`]), reference trajectories
//! that need storage ([`spline`], [`sampled`]), logged-command playback ([`open_loop`]), and
//! offline training of the NN ([`train`], [`weights`]); sweeps and tuning ([`sweep`], [`tune`])
//! and the work estimates that guard every long job ([`work`]). Every file it reads or writes
//! goes through [`io`].
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod build;
pub mod diag;
pub mod disturbance;
pub mod edit;
pub mod error;
pub mod integrate;
pub mod io;
pub mod log;
pub mod metrics;
pub mod open_loop;
pub mod reference;
pub mod registry;
pub mod run;
pub mod runner;
pub mod sampled;
pub mod scenario;
pub mod spline;
pub mod study;
pub mod sweep;
pub mod train;
pub mod tune;
pub mod weights;
pub mod work;
