//! The trackers of the wider field, beyond the seed's three, and the controller the seed's conclusion
//! announces (`nn_gain_tuning`): each a controller kind registered
//! in [`Registry::builtin`](crate::registry::Registry::builtin), with its gains in the entry's
//! `[controller.params]` (docs/scenarios.md) and its equations and sources in docs/model.md.
//!
//! | kind | level | law |
//! |---|---|---|
//! | `computed_torque_pi` | torque | seed computed torque + integral action on `e_c` |
//! | `adaptive_computed_torque` | torque | backstepping with online estimates of the dynamic parameters |
//! | `dynamic_feedback_linearization` | torque | Oriolo, De Luca & Vendittelli 2002 on the flat outputs |
//! | `sliding_mode` | torque | sliding surfaces with a boundary layer (Yang & Kim 1999) |
//! | `ramsete` | velocity | the RAMSETE law (b, ζ) with the PD wheel loops |
//! | `mpc` | velocity | linear time-varying MPC on the error dynamics, a QP per tick (wmr-core's active set; clarabel as the reference) |
//! | `nn_gain_tuning` | torque | computed torque whose gains adapt online through an NN direct model (the seed's announced controller) |
//!
//! The laws themselves are in `wmr_core::control` (no_std), the MPC's QP solver too
//! (`wmr_core::qp`). Each file here is the kind's glue: parameters, validation, build
//! ([`crate::mpc_check`] runs the MPC with both of its QP solvers, for the agreement tests).

pub mod adaptive_ct;
pub mod computed_torque_pi;
pub mod feedback_linearization;
pub mod gain_tuning;
pub mod mpc;
pub mod ramsete;
pub mod sliding_mode;

use crate::registry::Registry;

/// `kinematic.` + a key of Kanayama's law (`wmr_core::control::KinematicLaw`), for the kinds
/// whose parameters nest it as `params.kinematic` (a `'static` key for
/// [`wmr_core::params::Violation`]).
pub(crate) fn kinematic_key(k: &'static str) -> &'static str {
    match k {
        "kx" => "kinematic.kx",
        "ky" => "kinematic.ky",
        "ktheta" => "kinematic.ktheta",
        other => other,
    }
}

/// The library's kinds, in the order they run and appear in legends (after the seed's three).
pub const LIBRARY_KINDS: [&str; 7] = [
    "computed_torque_pi",
    "adaptive_computed_torque",
    "dynamic_feedback_linearization",
    "sliding_mode",
    "ramsete",
    "mpc",
    "nn_gain_tuning",
];

impl Registry {
    /// Every kind that ships with wmr: the seed's ([`crate::registry::BUILTIN_KINDS`], whose
    /// parameters are the entry's own keys) and the library's trackers ([`LIBRARY_KINDS`],
    /// registered kinds with `[controller.params]`, in that order).
    pub fn builtin() -> Self {
        static LIBRARY: std::sync::OnceLock<Registry> = std::sync::OnceLock::new();
        LIBRARY
            .get_or_init(|| {
                let mut r = Registry::seed_only();
                computed_torque_pi::register(&mut r);
                adaptive_ct::register(&mut r);
                feedback_linearization::register(&mut r);
                sliding_mode::register(&mut r);
                ramsete::register(&mut r);
                mpc::register(&mut r);
                gain_tuning::register(&mut r);
                r.seal_library();
                r
            })
            .clone()
    }
}
