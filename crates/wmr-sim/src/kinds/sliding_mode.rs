//! The `sliding_mode` controller kind: sliding surfaces on the body-frame errors with a
//! boundary layer, realised by computed torque (after Yang & Kim 1999),
//! [`wmr_core::control::sliding_mode`].

use crate::registry::{BuildContext, ControllerKind, Registry};
use serde::{Deserialize, Serialize};
use wmr_core::control::sliding_mode::{SlidingMode, SmcGains};
use wmr_core::params::{Validate, Violation};

/// `[controller.params]` of `kind = "sliding_mode"`: the law's gains, at the top level of the
/// table (`kx`, `ktheta`, `ky`, `q`, `p`, `phi`; every key optional).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct SmcParams(pub SmcGains);

impl Validate for SmcParams {
    fn validate(&self, report: &mut dyn FnMut(Violation)) {
        self.0.validate(report);
    }
}

/// The kind (marker type).
pub struct SlidingModeKind;

impl ControllerKind for SlidingModeKind {
    type Params = SmcParams;
    type Controller = SlidingMode;

    fn kind(&self) -> &'static str {
        "sliding_mode"
    }

    fn description(&self) -> &'static str {
        "sliding surfaces on the body-frame errors with a boundary layer, computed torque (after Yang & Kim 1999)"
    }

    fn build(&self, params: &SmcParams, ctx: &BuildContext<'_>) -> Result<SlidingMode, String> {
        Ok(SlidingMode::new(params.0, *ctx.model))
    }

    fn lyapunov_ky(&self, params: &SmcParams) -> Option<f64> {
        Some(params.0.ky)
    }
}

/// Registers the kind.
pub(super) fn register(r: &mut Registry) {
    r.register(SlidingModeKind).expect("`sliding_mode` is a new, valid kind name");
}
