//! Bring your own controller: a user-written tracker, registered as a controller kind, run by
//! the whole `wmr` toolchain next to the built-in controllers.
//!
//! ```sh
//! cargo run --release -p wmr-cli --example custom_controller                 # compare → report
//! cargo run --release -p wmr-cli --example custom_controller -- OUT_DIR      # … into OUT_DIR
//! cargo run --release -p wmr-cli --example custom_controller -- sweep …      # any wmr command
//! ```
//!
//! Without arguments it writes a scenario that runs the study's three controllers and this one
//! side by side (on a robot with an unmodelled payload and friction), and runs
//! `wmr compare` on it: `metrics.csv`, the figures and `report.html` have a row, a colour and
//! lines for `integral_smc`, and a "controller signals" figure of its sliding surfaces. With a
//! command as its first argument it is the `wmr` CLI itself, with `integral_smc` registered.
//!
//! **The controller** — an integral sliding-mode velocity loop under Kanayama's kinematic law
//! (a textbook robust design, e.g. Utkin, Guldner & Shi, *Sliding Mode Control in
//! Electro-Mechanical Systems*, 2nd ed., 2009, ch. 7; not one of the study's three):
//!
//! - velocity command `v_c`, `v̇_c` from the kinematic law (seed S-19, S-20);
//! - velocity error `e_c = v_c − ν` and the integral sliding surface
//!   `s = e_c + Λ ∫₀ᵗ e_c dτ` (`Λ = diag(λ_v, λ_ω)`, 1/s);
//! - generalised force `τ̄ = M̂ (v̇_c + Λ e_c) + V̂(ω) ν + F̂(ν) + K sat(s / φ)` with the nominal
//!   model (hats), switching gains `K = diag(k_v N, k_ω N·m)` and boundary layers `φ`;
//!   wheel torques `τ = B̄⁻¹ τ̄`.
//!
//! With `M̄ ν̇ = τ̄ − V(ω)ν − F(ν) + d` the surface obeys `M̄ ṡ = −K sat(s/φ) + Δ`, where `Δ`
//! collects the model error and `d`: outside the layer `|s|` decreases when `K > |Δ|`;
//! inside it `s` settles at `φ Δ / K`, and because `s` contains `∫ e_c`, a constant `Δ` (a
//! payload, a friction offset) leaves no steady velocity error — what computed torque cannot do.

use serde::{Deserialize, Serialize};
use wmr_core::control::{Command, ControlInput, Controller, KinematicLaw, Signal};
use wmr_core::nalgebra::Vector2;
use wmr_core::params::{check_positive, RobotParams, Validate, Violation};
use wmr_sim::registry::{BuildContext, ControllerKind, Registry};

/// `[controller.params]` of `kind = "integral_smc"`. Every key is optional.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SmcParams {
    /// Kinematic-law gains (`kx` 1/s, `ky` 1/m², `ktheta` 1/m).
    pub kinematic: KinematicLaw,
    /// `Λ = diag(λ_v, λ_ω)`, 1/s: the surface's integral weight (and the sliding dynamics'
    /// bandwidth, `ė_c = −Λ e_c` on the surface). Default `[5, 5]`.
    pub lambda: [f64; 2],
    /// Switching gains `(k_v N, k_ω N·m)`: larger than the model error they must dominate.
    /// Default `[20, 5]`.
    pub k: [f64; 2],
    /// Boundary layers `(φ_v m/s, φ_ω rad/s)` of `sat(s/φ)` (no chattering inside). Default
    /// `[0.05, 0.1]`.
    pub phi: [f64; 2],
}

impl Default for SmcParams {
    fn default() -> Self {
        Self { kinematic: KinematicLaw::default(), lambda: [5.0, 5.0], k: [20.0, 5.0], phi: [0.05, 0.1] }
    }
}

impl Validate for SmcParams {
    fn validate(&self, report: &mut dyn FnMut(Violation)) {
        // The kinematic law's own keys, under `kinematic.`.
        self.kinematic.validate(&mut |v: Violation| {
            let key = match v.key {
                "kx" => "kinematic.kx",
                "ky" => "kinematic.ky",
                _ => "kinematic.ktheta",
            };
            report(Violation { key, ..v })
        });
        check_positive("lambda[0]", self.lambda[0], report);
        check_positive("lambda[1]", self.lambda[1], report);
        check_positive("k[0]", self.k[0], report);
        check_positive("k[1]", self.k[1], report);
        check_positive("phi[0]", self.phi[0], report);
        check_positive("phi[1]", self.phi[1], report);
    }
}

/// The integral sliding-mode controller (state: `∫ e_c`, and what the last step computed).
#[derive(Clone, Debug)]
pub struct IntegralSmc {
    params: SmcParams,
    model: RobotParams,
    integral: Vector2<f64>,
    v_c: Vector2<f64>,
    s: Vector2<f64>,
}

/// Its published signals: the two sliding surfaces.
const SIGNALS: [Signal; 2] = [
    Signal { name: "smc_s_v_mps", unit: "m/s", description: "sliding surface s_v = e_v + λ_v ∫e_v" },
    Signal { name: "smc_s_omega_radps", unit: "rad/s", description: "sliding surface s_ω = e_ω + λ_ω ∫e_ω" },
];

impl Controller for IntegralSmc {
    fn step(&mut self, input: &ControlInput) -> Command {
        let p = &self.params;
        let k = p.kinematic.evaluate(&input.pose, input.nu, &input.reference);
        let e_c = k.v_c - input.nu;
        let lambda = Vector2::from(p.lambda);
        self.s = e_c + lambda.component_mul(&self.integral);
        let sat = |s: f64, phi: f64| (s / phi).clamp(-1.0, 1.0);
        let switching = Vector2::new(p.k[0] * sat(self.s[0], p.phi[0]), p.k[1] * sat(self.s[1], p.phi[1]));
        let u = k.v_c_dot + lambda.component_mul(&e_c);
        let tau_bar = wmr_core::dynamics::generalised_force(&self.model, input.nu, input.nu, u) + switching;
        // ∫ e_c by forward Euler over the control period.
        self.integral += e_c * input.dt;
        self.v_c = k.v_c;
        Command::Torque(self.model.b_bar_inv(tau_bar))
    }

    fn reset(&mut self) {
        self.integral = Vector2::zeros();
        self.v_c = Vector2::zeros();
        self.s = Vector2::zeros();
    }

    fn velocity_command(&self) -> Option<Vector2<f64>> {
        Some(self.v_c)
    }

    fn signals(&self) -> &[Signal] {
        &SIGNALS
    }

    fn read_signals(&self, out: &mut [f64]) {
        out.copy_from_slice(self.s.as_slice());
    }
}

/// The kind: `kind = "integral_smc"` in a scenario.
pub struct IntegralSmcKind;

impl ControllerKind for IntegralSmcKind {
    type Params = SmcParams;
    type Controller = IntegralSmc;

    fn kind(&self) -> &'static str {
        "integral_smc"
    }

    fn description(&self) -> &'static str {
        "integral sliding-mode velocity loop under the Kanayama law (example: crates/wmr-cli/examples/custom_controller.rs)"
    }

    fn build(&self, params: &SmcParams, ctx: &BuildContext<'_>) -> Result<IntegralSmc, String> {
        let z = Vector2::zeros();
        Ok(IntegralSmc { params: params.clone(), model: *ctx.model, integral: z, v_c: z, s: z })
    }

    fn lyapunov_ky(&self, params: &SmcParams) -> Option<f64> {
        Some(params.kinematic.ky)
    }
}

/// The built-in kinds plus `integral_smc`.
pub fn registry() -> Registry {
    let mut r = Registry::builtin();
    r.register(IntegralSmcKind).expect("`integral_smc` is a new, valid kind name");
    r
}

/// The comparison the example runs: the study's line scenario with an unmodelled payload and
/// friction (the controllers keep the nominal model), all three built-in controllers and the
/// new one.
pub const SCENARIO: &str = r#"
name = "smc_vs_study"
description = "The study's three controllers and a user-written integral sliding-mode controller on a robot with an unmodelled 4 kg payload and wheel friction."

[simulation]
duration = 20.0

[robot]
platform_mass = 21.0
[robot.friction]
viscous = 0.02
coulomb = 0.1

[model]
platform_mass = 17.0
[model.friction]
viscous = 0.0
coulomb = 0.0

[initial]
pose = [0.0, -0.5, 0.5]

[reference]
kind = "line"
speed = 0.5

[[controller]]
kind = "kinematic_pd"

[[controller]]
kind = "computed_torque"

[[controller]]
kind = "nn"

[[controller]]
kind = "integral_smc"
[controller.params]
lambda = [5.0, 5.0]
k = [20.0, 5.0]
"#;

#[allow(dead_code)] // also compiled into the tests, which do not call `main`
fn main() -> std::process::ExitCode {
    let registry = registry();
    let mut args: Vec<std::ffi::OsString> = std::env::args_os().collect();
    const COMMANDS: [&str; 13] =
        ["run", "compare", "train", "bench", "sweep", "tune", "scenario", "controller", "help", "--help", "-h", "--version", "-V"];
    let is_command = args.get(1).and_then(|a| a.to_str()).is_some_and(|a| COMMANDS.contains(&a));
    if !is_command {
        // `custom_controller [OUT_DIR]`: the comparison, into OUT_DIR (default
        // target/custom_controller).
        let out = args.get(1).map_or_else(|| std::path::PathBuf::from("target/custom_controller"), std::path::PathBuf::from);
        if let Err(e) = std::fs::create_dir_all(&out).and_then(|()| std::fs::write(out.join("smc_vs_study.toml"), SCENARIO)) {
            eprintln!("error: {}: {e}", out.display());
            return std::process::ExitCode::from(2);
        }
        args = ["custom_controller", "compare", "--force", "--out"].map(Into::into).to_vec();
        args.push(out.join("report").into());
        args.push(out.join("smc_vs_study.toml").into());
        let code = wmr_cli::main_from(args, &registry);
        println!("report: {}", out.join("report").join("report.html").display());
        return code;
    }
    wmr_cli::main_from(args, &registry)
}
