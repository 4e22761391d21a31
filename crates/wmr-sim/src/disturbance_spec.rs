//! The `[[disturbance]]` entries of a scenario file: their typed form ([`DisturbanceSpec`]),
//! its `kind` names and its validation. The schema layer: what a file may say. The build layer
//! turns each entry into the run's [`crate::disturbance::Disturbances`]
//! ([`crate::build::disturbances`]).
//!
//! Each entry acts only inside its window `[start, end)` (or at its `time`), so a run with and
//! without it is identical outside. Three ways they act, matching where they enter the loop:
//!
//! - **Wheel torques** (`torque_*`, `friction`) are added to the actuator torques inside the
//!   plant's right-hand side, evaluated at every RK4 stage time (§8 step 5): `τ̄_d = −B̄ τ_d`.
//! - **Events** (`velocity_jump`, `pose_jump`, `payload`) change the true state or plant at the
//!   first control tick at or after their `time`, before that tick's measurement.
//! - **Measurement** faults (`sensor_noise`, `delay`) change what the controller sees, not the
//!   plant.

use crate::error::InputIssue;
use crate::grid::SampleGrid;
use serde::Serialize;
use wmr_core::params::Friction;

fn inf() -> f64 {
    f64::INFINITY
}
fn zero() -> f64 {
    0.0
}
fn is_inf(x: &f64) -> bool {
    x.is_infinite()
}

crate::diag::tagged_enum! {
/// One `[[disturbance]]` entry, selected by `kind`.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
#[non_exhaustive]
pub enum DisturbanceSpec {
    /// Constant wheel torques `amplitude` (N·m, `[right, left]`) over `[start, end)`.
    TorqueStep {
        /// `[τ_R, τ_L]`, N·m.
        amplitude: [f64; 2],
        /// Window start, s. Default 0.
        #[serde(default = "zero")]
        start: f64,
        /// Window end, s. Default: end of run.
        #[serde(default = "inf", skip_serializing_if = "is_inf")]
        end: f64,
    },
    /// A rectangular pulse train: `amplitude` for the first `width` s of every `period` s,
    /// counted from `start`, inside `[start, end)`.
    TorquePulse {
        /// `[τ_R, τ_L]` during a pulse, N·m.
        amplitude: [f64; 2],
        /// Pulse period, s.
        period: f64,
        /// Pulse width, s (< period).
        width: f64,
        /// Window start, s. Default 0.
        #[serde(default = "zero")]
        start: f64,
        /// Window end, s. Default: end of run.
        #[serde(default = "inf", skip_serializing_if = "is_inf")]
        end: f64,
    },
    /// `amplitude · sin(2π frequency (t − start) + phase)` inside `[start, end)`.
    TorqueSine {
        /// `[τ_R, τ_L]` peak, N·m.
        amplitude: [f64; 2],
        /// Frequency, Hz.
        frequency: f64,
        /// Phase, rad. Default 0.
        #[serde(default)]
        phase: f64,
        /// Window start, s. Default 0.
        #[serde(default = "zero")]
        start: f64,
        /// Window end, s. Default: end of run.
        #[serde(default = "inf", skip_serializing_if = "is_inf")]
        end: f64,
    },
    /// Band-limited noise with standard deviation `std` (N·m per wheel): a random-phase
    /// multisine of 64 components with frequencies uniform in (0, bandwidth] Hz, a smooth,
    /// deterministic function of time (so every RK4 stage sees a consistent value).
    TorqueNoise {
        /// Standard deviation per wheel `[σ_R, σ_L]`, N·m.
        std: [f64; 2],
        /// Highest frequency, Hz.
        bandwidth: f64,
        /// Seed; absent: derived from `simulation.seed` and the entry's index.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        seed: Option<u64>,
        /// Window start, s. Default 0.
        #[serde(default = "zero")]
        start: f64,
        /// Window end, s. Default: end of run.
        #[serde(default = "inf", skip_serializing_if = "is_inf")]
        end: f64,
    },
    /// Unmodelled wheel friction (viscous + smoothed Coulomb, per wheel) over `[start, end)`,
    /// on top of `[robot.friction]` and unknown to the controllers.
    Friction {
        /// Viscous coefficient, N·m·s/rad. Default 0.
        #[serde(default)]
        viscous: f64,
        /// Coulomb level, N·m. Default 0.
        #[serde(default)]
        coulomb: f64,
        /// Smoothing speed, rad/s. Default 0.1.
        #[serde(default = "default_smoothing")]
        smoothing: f64,
        /// Window start, s. Default 0.
        #[serde(default = "zero")]
        start: f64,
        /// Window end, s. Default: end of run.
        #[serde(default = "inf", skip_serializing_if = "is_inf")]
        end: f64,
    },
    /// A sudden change of the body velocities (a wheel slip): `ν += delta` at `time`.
    VelocityJump {
        /// When, s.
        time: f64,
        /// `[Δv m/s, Δω rad/s]`.
        delta: [f64; 2],
    },
    /// A sudden change of the pose (a bump): `q += delta` (world frame) at `time`.
    PoseJump {
        /// When, s.
        time: f64,
        /// `[Δx m, Δy m, Δθ rad]`.
        delta: [f64; 3],
    },
    /// A payload placed on the platform at `time`: mass `mass` (kg) with its centre `offset` m
    /// ahead of A and inertia `inertia` (kg·m²) about its own centre. The platform's mass,
    /// centre of mass and inertia about C are updated by the parallel-axis theorem; ν is kept.
    Payload {
        /// When, s. Default 0 (present from the start).
        #[serde(default = "zero")]
        time: f64,
        /// Mass, kg.
        mass: f64,
        /// Position of its centre ahead of A, m. Default 0.
        #[serde(default)]
        offset: f64,
        /// Yaw inertia about its own centre, kg·m². Default 0 (a point mass).
        #[serde(default)]
        inertia: f64,
    },
    /// Gaussian white noise on the measured pose and velocities over `[start, end)`.
    SensorNoise {
        /// Standard deviations `[σ_x m, σ_y m, σ_θ rad]`. Default zeros.
        #[serde(default)]
        pose_std: [f64; 3],
        /// Standard deviations `[σ_v m/s, σ_ω rad/s]`. Default zeros.
        #[serde(default)]
        velocity_std: [f64; 2],
        /// Seed; absent: derived from `simulation.seed` and the entry's index.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        seed: Option<u64>,
        /// Window start, s. Default 0.
        #[serde(default = "zero")]
        start: f64,
        /// Window end, s. Default: end of run.
        #[serde(default = "inf", skip_serializing_if = "is_inf")]
        end: f64,
    },
    /// The controller sees the measurement of `ticks` control periods ago over `[start, end)`
    /// (before the run's first tick it sees the initial state).
    Delay {
        /// Delay in control ticks (1 ..= 10000).
        ticks: u32,
        /// Window start, s. Default 0.
        #[serde(default = "zero")]
        start: f64,
        /// Window end, s. Default: end of run.
        #[serde(default = "inf", skip_serializing_if = "is_inf")]
        end: f64,
    },
}
}

fn default_smoothing() -> f64 {
    0.1
}

/// When an entry acts, as its validation checks it. [`DisturbanceSpec::timing`] places every
/// kind (an exhaustive match: a new kind is a compile error until it is placed).
#[derive(Clone, Copy, Debug)]
enum Timing {
    /// Wheel torques over the window `[start, end)`: at the RK4 stage times inside it.
    Stages { start: f64, end: f64 },
    /// A measurement fault over the window `[start, end)`: at the control ticks inside it.
    Ticks { start: f64, end: f64 },
    /// An event at `time`: at the first control tick at or after it.
    At { time: f64 },
}

impl DisturbanceSpec {
    /// The `kind` as written in files (one of [`Self::KINDS`], which `tagged_enum!` derives
    /// from the variants' names).
    pub fn kind(&self) -> &'static str {
        self.tagged_kind()
    }

    fn timing(&self) -> Timing {
        match *self {
            Self::TorqueStep { start, end, .. }
            | Self::TorquePulse { start, end, .. }
            | Self::TorqueSine { start, end, .. }
            | Self::TorqueNoise { start, end, .. }
            | Self::Friction { start, end, .. } => Timing::Stages { start, end },
            Self::SensorNoise { start, end, .. } | Self::Delay { start, end, .. } => Timing::Ticks { start, end },
            Self::VelocityJump { time, .. } | Self::PoseJump { time, .. } | Self::Payload { time, .. } => Timing::At { time },
        }
    }

    /// Reports every problem: finite values, non-negative levels, and a window (or time) inside
    /// the run `[0, duration]`. With the run's `grid` (absent when the time steps themselves are
    /// invalid), also that the entry will act: a `sensor_noise` or `delay` window must contain
    /// a control tick (they act at ticks only), and with RK4 a torque window must contain an
    /// RK4 stage time (a window narrower than half a plant step can fall between them). An
    /// event (`time` in `[0, duration)`) always fires: at the first tick at or after its time,
    /// the last tick included.
    pub fn validate(&self, p: &str, duration: f64, grid: Option<&SampleGrid>, issues: &mut Vec<InputIssue>) {
        let finite = |key: &str, xs: &[f64], issues: &mut Vec<InputIssue>| {
            for (i, x) in xs.iter().enumerate() {
                if !x.is_finite() {
                    let k = if xs.len() > 1 { format!("{p}{key}[{i}]") } else { format!("{p}{key}") };
                    issues.push(InputIssue::new(k, x, "a finite number"));
                }
            }
        };
        match self {
            Self::TorqueStep { amplitude, .. } => finite("amplitude", amplitude, issues),
            Self::TorquePulse { amplitude, period, width, .. } => {
                finite("amplitude", amplitude, issues);
                if !(period.is_finite() && *period > 0.0) {
                    issues.push(InputIssue::new(format!("{p}period"), period, "a finite number > 0"));
                } else if !(width.is_finite() && *width > 0.0 && width < period) {
                    issues.push(InputIssue::new(format!("{p}width"), width, format!("a number in (0, period = {period})")));
                }
            }
            Self::TorqueSine { amplitude, frequency, phase, .. } => {
                finite("amplitude", amplitude, issues);
                finite("phase", &[*phase], issues);
                if !(frequency.is_finite() && *frequency > 0.0) {
                    issues.push(InputIssue::new(format!("{p}frequency"), frequency, "a finite number > 0 (Hz)"));
                }
            }
            Self::TorqueNoise { std, bandwidth, .. } => {
                for (i, s) in std.iter().enumerate() {
                    if !(s.is_finite() && *s >= 0.0) {
                        issues.push(InputIssue::new(format!("{p}std[{i}]"), s, "a finite number >= 0"));
                    }
                }
                if !(bandwidth.is_finite() && *bandwidth > 0.0) {
                    issues.push(InputIssue::new(format!("{p}bandwidth"), bandwidth, "a finite number > 0 (Hz)"));
                }
            }
            Self::Friction { viscous, coulomb, smoothing, .. } => {
                let f = Friction { viscous: *viscous, coulomb: *coulomb, smoothing: *smoothing };
                f.validate(&mut |v| {
                    issues.push(InputIssue::new(format!("{p}{}", v.key.trim_start_matches("friction.")), v.value, v.expected))
                });
            }
            Self::VelocityJump { delta, .. } => finite("delta", delta, issues),
            Self::PoseJump { delta, .. } => finite("delta", delta, issues),
            Self::Payload { mass, offset, inertia, .. } => {
                if !(mass.is_finite() && *mass > 0.0) {
                    issues.push(InputIssue::new(format!("{p}mass"), mass, "a finite number > 0 (kg)"));
                }
                finite("offset", &[*offset], issues);
                if !(inertia.is_finite() && *inertia >= 0.0) {
                    issues.push(InputIssue::new(format!("{p}inertia"), inertia, "a finite number >= 0 (kg m^2)"));
                }
            }
            Self::SensorNoise { pose_std, velocity_std, .. } => {
                for (i, s) in pose_std.iter().chain(velocity_std).enumerate() {
                    if !(s.is_finite() && *s >= 0.0) {
                        let key = if i < 3 { format!("{p}pose_std[{i}]") } else { format!("{p}velocity_std[{}]", i - 3) };
                        issues.push(InputIssue::new(key, s, "a finite number >= 0"));
                    }
                }
            }
            Self::Delay { ticks, .. } => {
                if !(1..=10_000).contains(ticks) {
                    issues.push(InputIssue::new(format!("{p}ticks"), ticks, "an integer in 1..=10000"));
                }
            }
        }
        let timing = self.timing();
        if let Timing::At { time } = timing {
            if !(time.is_finite() && time >= 0.0 && time < duration) {
                issues.push(InputIssue::new(format!("{p}time"), time, format!("a time inside the run, in [0, {duration}) s")));
            }
        }
        if let Timing::Stages { start, end } | Timing::Ticks { start, end } = timing {
            if !(start.is_finite() && start >= 0.0 && start < duration) {
                issues.push(InputIssue::new(format!("{p}start"), start, format!("a time inside the run, in [0, {duration}) s")));
            } else if !(end > start && (end <= duration || end.is_infinite())) {
                issues.push(InputIssue::new(
                    format!("{p}end"),
                    end,
                    format!("a time in (start = {start}, {duration}] s (or absent: end of run)"),
                ));
            } else if let Some(g) = grid {
                let (key, value) = if end.is_finite() { (format!("{p}end"), end) } else { (format!("{p}start"), start) };
                let kind = self.kind();
                if matches!(timing, Timing::Ticks { .. }) {
                    let k = g.first_tick_at_or_after(start);
                    if !(k <= g.ticks && g.tick(k) < end) {
                        issues.push(InputIssue::new(
                            key,
                            value,
                            format!(
                                "a window [start, end) that contains a control tick: {kind} acts at ticks only (every {} s), \
                                 and the first tick at or after start = {start} s is at {} s, not before end = {end} s",
                                g.control_period,
                                g.tick(k)
                            ),
                        ));
                    }
                } else if g.rk4 && !g.stage_in(start, end) {
                    issues.push(InputIssue::new(
                        key,
                        value,
                        format!(
                            "a window [start, end) that contains an RK4 stage time: [{start}, {end}) s falls between two of them \
                             (they are plant_step/2 = {} s apart), so the {kind} would never act; widen it",
                            0.5 * g.plant_step
                        ),
                    ));
                }
            }
        }
    }
}
