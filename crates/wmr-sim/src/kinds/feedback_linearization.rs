//! The `dynamic_feedback_linearization` controller kind: dynamic feedback linearisation of the
//! unicycle's flat outputs (Oriolo, De Luca & Vendittelli 2002) through the computed-torque
//! velocity loop, [`wmr_core::control::feedback_linearization`].

use crate::registry::{BuildContext, ControllerKind, Registry};
use serde::{Deserialize, Serialize};
use wmr_core::control::feedback_linearization::{DflGains, DynamicFeedbackLinearization};
use wmr_core::params::{Validate, Violation};

/// `[controller.params]` of `kind = "dynamic_feedback_linearization"`: the law's gains, at the
/// top level of the table (`kp`, `kd`, `k4`, `xi0`, `xi_min`; every key optional).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct DflParams(pub DflGains);

impl Validate for DflParams {
    fn validate(&self, report: &mut dyn FnMut(Violation)) {
        self.0.validate(report);
    }
}

/// The kind (marker type).
pub struct DflKind;

impl ControllerKind for DflKind {
    type Params = DflParams;
    type Controller = DynamicFeedbackLinearization;

    fn kind(&self) -> &'static str {
        "dynamic_feedback_linearization"
    }

    fn description(&self) -> &'static str {
        "dynamic feedback linearisation of the flat outputs (x, y), computed-torque velocity loop (Oriolo, De Luca & Vendittelli 2002)"
    }

    fn build(&self, params: &DflParams, ctx: &BuildContext<'_>) -> Result<DynamicFeedbackLinearization, String> {
        Ok(DynamicFeedbackLinearization::new(params.0, *ctx.model))
    }
}

/// Registers the kind.
pub(super) fn register(r: &mut Registry) {
    r.register(DflKind).expect("`dynamic_feedback_linearization` is a new, valid kind name");
}
