//! The `ramsete` controller kind: the RAMSETE law of [`wmr_core::control::ramsete`] (WPILib's
//! form, gains `b`, `ζ`), a kinematic-level law whose velocity command `v_c` the simulator
//! tracks with the PD wheel loops (`simulation.velocity_loop`, as for `kinematic_pd`).

use crate::registry::{BuildContext, ControllerKind, Registry};
use serde::{Deserialize, Serialize};
use wmr_core::control::ramsete::{Ramsete, RamseteGains};
use wmr_core::params::{Validate, Violation};

/// `[controller.params]` of `kind = "ramsete"`. Every key is optional.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RamseteParams {
    /// `b`, rad²/m² (> 0): cross-track gain; natural frequency `v_r √b` of the
    /// linearised cross-track loop. Default 16 (WPILib's 2 is too slow at 0.5 m/s; see
    /// [`RamseteGains`]).
    pub b: f64,
    /// `ζ`, 1/rad (> 0): damping, `k = 2ζ √(ω_r² + b v_r²)`. Default 0.7 (WPILib).
    pub zeta: f64,
}

impl RamseteParams {
    /// The core gains.
    pub fn gains(&self) -> RamseteGains {
        RamseteGains { b: self.b, zeta: self.zeta }
    }
}

impl Default for RamseteParams {
    fn default() -> Self {
        let g = RamseteGains::default();
        Self { b: g.b, zeta: g.zeta }
    }
}

impl Validate for RamseteParams {
    fn validate(&self, report: &mut dyn FnMut(Violation)) {
        self.gains().validate(report);
    }
}

/// The kind: `kind = "ramsete"` in a scenario.
pub struct RamseteKind;

impl ControllerKind for RamseteKind {
    type Params = RamseteParams;
    type Controller = Ramsete;

    fn kind(&self) -> &'static str {
        "ramsete"
    }

    fn description(&self) -> &'static str {
        "RAMSETE unicycle tracking law (WPILib form: b, zeta) with the PD wheel loops"
    }

    fn build(&self, params: &RamseteParams, _: &BuildContext<'_>) -> Result<Ramsete, String> {
        Ok(Ramsete::new(params.gains()))
    }
}

/// Registers the kind.
pub(super) fn register(r: &mut Registry) {
    r.register(RamseteKind).expect("`ramsete` is a new, valid kind name");
}
