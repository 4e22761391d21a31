//! The `computed_torque_pi` controller kind: the seed's backstepping computed torque with
//! integral action on the velocity error and anti-windup
//! ([`wmr_core::control::computed_torque_pi`]).
//!
//! ```toml
//! [[controller]]
//! kind = "computed_torque_pi"
//! [controller.params.kinematic]   # Kanayama's law: kx 1/s, ky 1/m², ktheta 1/m
//! kx = 2.0
//! [controller.params.gains]       # k4 1/s, ki 1/s², z_max (m, rad), torque_limit N·m, tracking_time s
//! ki = [25.0, 25.0]
//! torque_limit = 3.0
//! ```

use crate::registry::{BuildContext, ControllerKind, Registry};
use serde::{Deserialize, Serialize};
use wmr_core::control::computed_torque_pi::{ComputedTorquePi, CtPiGains};
use wmr_core::control::KinematicLaw;
use wmr_core::params::{Validate, Violation};

/// `[controller.params]` of `kind = "computed_torque_pi"`. Every key is optional.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CtPiParams {
    /// Kinematic-law gains (`kx` 1/s, `ky` 1/m², `ktheta` 1/m); defaults 2, 16, 8.
    pub kinematic: KinematicLaw,
    /// Velocity-loop gains and anti-windup (`k4` 1/s, `ki` 1/s², `z_max` (m, rad),
    /// `torque_limit` N·m, `tracking_time` s).
    pub gains: CtPiGains,
}

fn gains_key(k: &'static str) -> &'static str {
    match k {
        "k4[0]" => "gains.k4[0]",
        "k4[1]" => "gains.k4[1]",
        "ki[0]" => "gains.ki[0]",
        "ki[1]" => "gains.ki[1]",
        "z_max[0]" => "gains.z_max[0]",
        "z_max[1]" => "gains.z_max[1]",
        "torque_limit" => "gains.torque_limit",
        "tracking_time" => "gains.tracking_time",
        other => other,
    }
}

impl Validate for CtPiParams {
    fn validate(&self, report: &mut dyn FnMut(Violation)) {
        self.kinematic.validate(&mut |v: Violation| report(Violation { key: super::kinematic_key(v.key), ..v }));
        self.gains.validate(&mut |v: Violation| report(Violation { key: gains_key(v.key), ..v }));
    }
}

/// The kind: `kind = "computed_torque_pi"` in a scenario.
pub struct ComputedTorquePiKind;

impl ControllerKind for ComputedTorquePiKind {
    type Params = CtPiParams;
    type Controller = ComputedTorquePi;

    fn kind(&self) -> &'static str {
        "computed_torque_pi"
    }

    fn description(&self) -> &'static str {
        "backstepping computed torque + integral action on e_c, with clamping and back-calculation anti-windup"
    }

    fn build(&self, p: &CtPiParams, ctx: &BuildContext<'_>) -> Result<ComputedTorquePi, String> {
        Ok(ComputedTorquePi::new(p.kinematic, p.gains, *ctx.model))
    }

    fn lyapunov_ky(&self, p: &CtPiParams) -> Option<f64> {
        Some(p.kinematic.ky)
    }
}

/// Registers the kind.
pub(super) fn register(r: &mut Registry) {
    r.register(ComputedTorquePiKind).expect("`computed_torque_pi` is a new, valid kind name");
}
