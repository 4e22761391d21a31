//! The `adaptive_computed_torque` controller kind: backstepping computed torque with online
//! estimation of the five dynamic parameters that enter linearly (Fukao, Nakagawa & Adachi
//! 2000; [`wmr_core::control::adaptive_ct`]).
//!
//! ```toml
//! [[controller]]
//! kind = "adaptive_computed_torque"
//! [controller.params.kinematic]   # Kanayama's law: kx 1/s, ky 1/m², ktheta 1/m
//! ky = 16.0
//! [controller.params.gains]       # k4 1/s, gamma, theta_min, theta_max, cross_weight N/m
//! gamma = [50000.0, 300.0, 600.0, 0.04, 1.2]
//! ```
//!
//! The initial estimate is the nominal model's `θ = (M̄₁₁, M̄₂₂, m_c d, b, c)` (`[model]`).

use crate::registry::{BuildContext, ControllerKind, Registry};
use serde::{Deserialize, Serialize};
use wmr_core::control::adaptive_ct::{AdaptiveComputedTorque, AdaptiveGains};
use wmr_core::control::KinematicLaw;
use wmr_core::params::{Validate, Violation};

/// `[controller.params]` of `kind = "adaptive_computed_torque"`. Every key is optional.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AdaptiveCtParams {
    /// Kinematic-law gains (`kx` 1/s, `ky` 1/m², `ktheta` 1/m); defaults 2, 16, 8.
    pub kinematic: KinematicLaw,
    /// Velocity loop, adaptation gains and projection box (`k4` 1/s, `gamma`, `theta_min`,
    /// `theta_max`, `cross_weight` N/m).
    pub gains: AdaptiveGains,
}

fn gains_key(k: &'static str) -> &'static str {
    const KEYS: [(&str, &str); 18] = [
        ("k4[0]", "gains.k4[0]"),
        ("k4[1]", "gains.k4[1]"),
        ("gamma[0]", "gains.gamma[0]"),
        ("gamma[1]", "gains.gamma[1]"),
        ("gamma[2]", "gains.gamma[2]"),
        ("gamma[3]", "gains.gamma[3]"),
        ("gamma[4]", "gains.gamma[4]"),
        ("theta_min[0]", "gains.theta_min[0]"),
        ("theta_min[1]", "gains.theta_min[1]"),
        ("theta_min[2]", "gains.theta_min[2]"),
        ("theta_min[3]", "gains.theta_min[3]"),
        ("theta_min[4]", "gains.theta_min[4]"),
        ("theta_max[0]", "gains.theta_max[0]"),
        ("theta_max[1]", "gains.theta_max[1]"),
        ("theta_max[2]", "gains.theta_max[2]"),
        ("theta_max[3]", "gains.theta_max[3]"),
        ("theta_max[4]", "gains.theta_max[4]"),
        ("cross_weight", "gains.cross_weight"),
    ];
    KEYS.iter().find(|(a, _)| *a == k).map_or(k, |(_, b)| b)
}

impl Validate for AdaptiveCtParams {
    fn validate(&self, report: &mut dyn FnMut(Violation)) {
        self.kinematic.validate(&mut |v: Violation| report(Violation { key: super::kinematic_key(v.key), ..v }));
        self.gains.validate(&mut |v: Violation| report(Violation { key: gains_key(v.key), ..v }));
    }
}

/// The kind: `kind = "adaptive_computed_torque"` in a scenario.
pub struct AdaptiveCtKind;

impl ControllerKind for AdaptiveCtKind {
    type Params = AdaptiveCtParams;
    type Controller = AdaptiveComputedTorque;

    fn kind(&self) -> &'static str {
        "adaptive_computed_torque"
    }

    fn description(&self) -> &'static str {
        "backstepping computed torque with online estimates of M̄11, M̄22, m_c d, b, c (Fukao et al. 2000)"
    }

    fn build(&self, p: &AdaptiveCtParams, ctx: &BuildContext<'_>) -> Result<AdaptiveComputedTorque, String> {
        AdaptiveComputedTorque::new(p.kinematic, p.gains, *ctx.model).map_err(|e| {
            let th = wmr_core::control::adaptive_ct::theta_of(ctx.model);
            format!("gains.theta_min/theta_max: {e} (the model gives θ = {th:?})")
        })
    }

    fn lyapunov_ky(&self, p: &AdaptiveCtParams) -> Option<f64> {
        Some(p.kinematic.ky)
    }
}

/// Registers the kind.
pub(super) fn register(r: &mut Registry) {
    r.register(AdaptiveCtKind).expect("`adaptive_computed_torque` is a new, valid kind name");
}
