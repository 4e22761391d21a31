//! The `nn_gain_tuning` controller kind: backstepping computed torque whose gains adapt online
//! through an NN direct model — the controller the seed's conclusion announces
//! ([`wmr_core::control::gain_tuning`]; the design is wmr's, docs/model.md).
//!
//! ```toml
//! [[controller]]
//! kind = "nn_gain_tuning"
//! [controller.params.kinematic]   # the initial kx 1/s, ky 1/m², ktheta 1/m
//! kx = 2.0
//! [controller.params.tuning]      # k4 1/s, k_min, k_max, rate 1/s, leak 1/s, horizon s, tolerance m
//! k_max = [10.0, 100.0, 40.0, 50.0, 50.0]
//! [controller.params.identifier]  # rate, clip m/s², trust m/s², w_max, scale, seed
//! rate = 0.01
//! ```

use crate::registry::{BuildContext, ControllerKind, Registry};
use serde::{Deserialize, Serialize};
use wmr_core::control::gain_tuning::{IdentifierGains, NnGainTuning, TuningGains};
use wmr_core::control::KinematicLaw;
use wmr_core::params::{Validate, Violation};

/// `[controller.params]` of `kind = "nn_gain_tuning"`. Every key is optional.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GainTuningParams {
    /// The initial kinematic-law gains (`kx` 1/s, `ky` 1/m², `ktheta` 1/m); defaults 2, 16, 8.
    pub kinematic: KinematicLaw,
    /// The initial `k4` and how the gains adapt (box, rates, horizon, tolerance).
    pub tuning: TuningGains,
    /// The NN direct model (learning rate, clip, trust, weight bound, input scales, seed).
    pub identifier: IdentifierGains,
}

/// `prefix.` + `key`, as a `'static` key for [`Violation`] (the keys of the two sections).
fn section_key(prefix: &str, k: &'static str) -> &'static str {
    const TUNING: [(&str, &str); 16] = [
        ("k4[0]", "tuning.k4[0]"),
        ("k4[1]", "tuning.k4[1]"),
        ("k_min[0]", "tuning.k_min[0]"),
        ("k_min[1]", "tuning.k_min[1]"),
        ("k_min[2]", "tuning.k_min[2]"),
        ("k_min[3]", "tuning.k_min[3]"),
        ("k_min[4]", "tuning.k_min[4]"),
        ("k_max[0]", "tuning.k_max[0]"),
        ("k_max[1]", "tuning.k_max[1]"),
        ("k_max[2]", "tuning.k_max[2]"),
        ("k_max[3]", "tuning.k_max[3]"),
        ("k_max[4]", "tuning.k_max[4]"),
        ("rate", "tuning.rate"),
        ("leak", "tuning.leak"),
        ("horizon", "tuning.horizon"),
        ("tolerance", "tuning.tolerance"),
    ];
    const IDENTIFIER: [(&str, &str); 7] = [
        ("rate", "identifier.rate"),
        ("clip", "identifier.clip"),
        ("trust", "identifier.trust"),
        ("w_max", "identifier.w_max"),
        ("scale[0]", "identifier.scale[0]"),
        ("scale[1]", "identifier.scale[1]"),
        ("scale[2]", "identifier.scale[2]"),
    ];
    let table: &[(&str, &'static str)] = if prefix == "tuning" { &TUNING } else { &IDENTIFIER };
    table.iter().find(|(a, _)| *a == k).map_or(k, |(_, b)| b)
}

impl Validate for GainTuningParams {
    fn validate(&self, report: &mut dyn FnMut(Violation)) {
        self.kinematic.validate(&mut |v: Violation| report(Violation { key: super::kinematic_key(v.key), ..v }));
        self.tuning.validate(&mut |v: Violation| report(Violation { key: section_key("tuning", v.key), ..v }));
        self.identifier.validate(&mut |v: Violation| report(Violation { key: section_key("identifier", v.key), ..v }));
    }
}

/// The kind: `kind = "nn_gain_tuning"` in a scenario.
pub struct GainTuningKind;

impl ControllerKind for GainTuningKind {
    type Params = GainTuningParams;
    type Controller = NnGainTuning;

    fn kind(&self) -> &'static str {
        "nn_gain_tuning"
    }

    fn description(&self) -> &'static str {
        "computed torque whose kx, ky, kθ, K4 adapt online through an NN direct model (the seed's announced controller; wmr's design)"
    }

    fn build(&self, p: &GainTuningParams, ctx: &BuildContext<'_>) -> Result<NnGainTuning, String> {
        NnGainTuning::new(p.kinematic, p.tuning, p.identifier, *ctx.model).map_err(|e| {
            let k = &p.kinematic;
            format!("{e} (the initial gains are [{}, {}, {}, {}, {}])", k.kx, k.ky, k.ktheta, p.tuning.k4[0], p.tuning.k4[1])
        })
    }

    fn lyapunov_ky(&self, p: &GainTuningParams) -> Option<f64> {
        Some(p.kinematic.ky)
    }
}

/// Registers the kind.
pub(super) fn register(r: &mut Registry) {
    r.register(GainTuningKind).expect("`nn_gain_tuning` is a new, valid kind name");
}
