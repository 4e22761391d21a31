//! Disturbances and model changes during a run (`[[disturbance]]` entries).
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
use nalgebra::Vector2;
use serde::Serialize;
use std::collections::VecDeque;
use wmr_core::kinematics::{self, Pose};
use wmr_core::params::{Friction, RobotParams};
use wmr_core::plant::{ix, PlantState};
use wmr_core::rng::{SplitMix64, Ziggurat};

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

impl DisturbanceSpec {
    /// The `kind` as written in files.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::TorqueStep { .. } => "torque_step",
            Self::TorquePulse { .. } => "torque_pulse",
            Self::TorqueSine { .. } => "torque_sine",
            Self::TorqueNoise { .. } => "torque_noise",
            Self::Friction { .. } => "friction",
            Self::VelocityJump { .. } => "velocity_jump",
            Self::PoseJump { .. } => "pose_jump",
            Self::Payload { .. } => "payload",
            Self::SensorNoise { .. } => "sensor_noise",
            Self::Delay { .. } => "delay",
        }
    }

    fn window(&self) -> Option<(f64, f64)> {
        match *self {
            Self::TorqueStep { start, end, .. }
            | Self::TorquePulse { start, end, .. }
            | Self::TorqueSine { start, end, .. }
            | Self::TorqueNoise { start, end, .. }
            | Self::Friction { start, end, .. }
            | Self::SensorNoise { start, end, .. }
            | Self::Delay { start, end, .. } => Some((start, end)),
            _ => None,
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
        if let Self::VelocityJump { time, .. } | Self::PoseJump { time, .. } | Self::Payload { time, .. } = self {
            if !(time.is_finite() && *time >= 0.0 && *time < duration) {
                issues.push(InputIssue::new(format!("{p}time"), time, format!("a time inside the run, in [0, {duration}) s")));
            }
        }
        if let Some((start, end)) = self.window() {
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
                if matches!(self, Self::SensorNoise { .. } | Self::Delay { .. }) {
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

/// The instants at which a run looks at its disturbances, computed exactly as the run loop
/// computes them: control ticks `t_k = k·T_c` (`k = 0 … ticks`, `T_c = plant_step × substeps`)
/// and, with RK4, the stage times of every plant step (`t₀`, `t₀ + h/2` and the left limit of
/// `t₀ + h`; see [`Disturbances::torque`]). Used by [`DisturbanceSpec::validate`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleGrid {
    /// Control period as the run uses it (`plant_step × substeps`), s.
    pub control_period: f64,
    /// Plant step h, s.
    pub plant_step: f64,
    /// Plant steps per control period (≥ 1).
    pub substeps: u64,
    /// Index N of the last tick (the run has ticks `0 … N`).
    pub ticks: u64,
    /// Whether the plant is integrated by fixed-step RK4 (then every stage time is known).
    pub rk4: bool,
}

impl SampleGrid {
    /// Time of tick `k`, as the run loop computes it.
    #[inline]
    pub fn tick(&self, k: u64) -> f64 {
        k as f64 * self.control_period
    }

    /// The index of the first tick at or after `t` (`ticks + 1` or more when there is none; 0
    /// for `t ≤ 0`).
    pub fn first_tick_at_or_after(&self, t: f64) -> u64 {
        if t.is_nan() || t == f64::INFINITY {
            return u64::MAX;
        }
        let mut k = (t / self.control_period).ceil().max(0.0) as u64;
        while k > 0 && self.tick(k - 1) >= t {
            k -= 1;
        }
        while self.tick(k) < t && k < u64::MAX {
            k += 1;
        }
        k
    }

    /// Whether an RK4 stage of some plant step of the run gates `[start, end)` open
    /// (`start ≥ 0` finite, `end > start`).
    pub fn stage_in(&self, start: f64, end: f64) -> bool {
        let (dt, h, n) = (self.control_period, self.plant_step, self.substeps.max(1));
        if end.min(self.tick(self.ticks)) - start >= h {
            return true; // every half-step of the run holds a stage time
        }
        // The step holding `start`, its neighbours, and the stage times the loop gates with.
        let k = ((start / dt).floor().max(0.0) as u64).min(self.ticks);
        let j = (((start - self.tick(k)) / h).floor().max(0.0) as u64).min(n - 1);
        let q = k.saturating_mul(n).saturating_add(j);
        for q in q.saturating_sub(1)..=q.saturating_add(2) {
            let (k, j) = (q / n, q % n);
            if k >= self.ticks {
                break; // no plant steps after the last tick
            }
            let t0 = self.tick(k) + j as f64 * h;
            let t1 = t0 + h;
            if [t0, t0 + 0.5 * h, t0 + h].iter().any(|&ts| in_window(gate(ts, t0, t1), start, end)) {
                return true;
            }
        }
        false
    }
}

/// Which wheel-torque disturbances a run has: it decides how the plant steppers evaluate them
/// (`crate::integrate::Rk4Plant`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TorqueKind {
    /// No `torque_*` or `friction` entry: the disturbance torque is zero.
    None,
    /// Only terms that depend on time alone (`torque_step`, `torque_pulse`, `torque_sine`,
    /// `torque_noise`): their value at a stage time can be cached.
    TimeOnly,
    /// A `friction` entry: the torque depends on the state at each stage.
    StateDependent,
}

impl TorqueKind {
    /// The kind of a run with these disturbance entries.
    pub fn of(specs: &[DisturbanceSpec]) -> Self {
        use DisturbanceSpec as D;
        if specs.iter().any(|d| matches!(d, D::Friction { .. })) {
            TorqueKind::StateDependent
        } else if specs
            .iter()
            .any(|d| matches!(d, D::TorqueStep { .. } | D::TorquePulse { .. } | D::TorqueSine { .. } | D::TorqueNoise { .. }))
        {
            TorqueKind::TimeOnly
        } else {
            TorqueKind::None
        }
    }
}

/// Where the on/off gates of windows and pulses are evaluated for RK4 stage time `t` of the
/// step `[t0, t1)`: `t` clamped into the step, its end replaced by the left limit.
#[inline]
fn gate(t: f64, t0: f64, t1: f64) -> f64 {
    if t >= t1 {
        t0 + (t1 - t0) * (1.0 - 1e-9)
    } else {
        t.max(t0)
    }
}

#[inline]
fn in_window(t: f64, start: f64, end: f64) -> bool {
    t >= start && t < end
}

/// A wheel-torque disturbance, ready to evaluate.
#[derive(Clone, Debug)]
enum TorqueTerm {
    Step { a: Vector2<f64>, start: f64, end: f64 },
    Pulse { a: Vector2<f64>, period: f64, width: f64, start: f64, end: f64 },
    Sine { a: Vector2<f64>, w: f64, phase: f64, start: f64, end: f64 },
    Noise { std: Vector2<f64>, comps: Vec<(f64, f64, f64)>, start: f64, end: f64 },
    Friction { f: Friction, start: f64, end: f64 },
}

/// Number of sinusoids in band-limited noise.
const NOISE_COMPONENTS: usize = 64;

impl TorqueTerm {
    #[inline]
    /// The term at time `t`; its window (and pulse) is tested at `gate` (see
    /// [`Disturbances::torque`]).
    fn eval(&self, t: f64, gate: f64, robot: &RobotParams, nu: Vector2<f64>) -> Vector2<f64> {
        match self {
            TorqueTerm::Step { a, start, end } => {
                if in_window(gate, *start, *end) {
                    *a
                } else {
                    Vector2::zeros()
                }
            }
            TorqueTerm::Pulse { a, period, width, start, end } => {
                if in_window(gate, *start, *end) && (gate - start).rem_euclid(*period) < *width {
                    *a
                } else {
                    Vector2::zeros()
                }
            }
            TorqueTerm::Sine { a, w, phase, start, end } => {
                if in_window(gate, *start, *end) {
                    a * (w * (t - start) + phase).sin()
                } else {
                    Vector2::zeros()
                }
            }
            TorqueTerm::Noise { std, comps, start, end } => {
                if !in_window(gate, *start, *end) {
                    return Vector2::zeros();
                }
                // Each wheel: Σ √(2/K) sin(ω_k t + φ_k) has unit variance (random phases).
                let mut s = Vector2::<f64>::zeros();
                for &(w, p_r, p_l) in comps {
                    s[0] += (w * t + p_r).sin();
                    s[1] += (w * t + p_l).sin();
                }
                let k = (2.0 / comps.len() as f64).sqrt();
                Vector2::new(std[0] * k * s[0], std[1] * k * s[1])
            }
            TorqueTerm::Friction { f, start, end } => {
                if in_window(gate, *start, *end) {
                    let phi = kinematics::wheel_speeds(robot, nu);
                    -Vector2::new(f.torque(phi[0]), f.torque(phi[1]))
                } else {
                    Vector2::zeros()
                }
            }
        }
    }
}

#[derive(Clone, Debug)]
enum Event {
    Velocity { time: f64, delta: Vector2<f64> },
    Pose { time: f64, delta: [f64; 3] },
    Payload { time: f64, mass: f64, offset: f64, inertia: f64 },
}

impl Event {
    fn time(&self) -> f64 {
        match *self {
            Event::Velocity { time, .. } | Event::Pose { time, .. } | Event::Payload { time, .. } => time,
        }
    }
}

#[derive(Clone, Debug)]
struct Noise {
    pose_std: [f64; 3],
    vel_std: [f64; 2],
    rng: SplitMix64,
    start: f64,
    end: f64,
}

/// The ziggurat's tables, computed once per process.
fn ziggurat() -> &'static Ziggurat {
    static TABLES: std::sync::OnceLock<Ziggurat> = std::sync::OnceLock::new();
    TABLES.get_or_init(Ziggurat::new)
}

impl Noise {
    /// The next standard normal of this entry's stream, by the ziggurat method ([`Ziggurat`]:
    /// one 64-bit draw and a compare for most values, where Box–Muller spent a `ln`, a `sqrt`
    /// and a `sincos` per pair).
    #[inline]
    fn normal(&mut self) -> f64 {
        ziggurat().sample(&mut self.rng)
    }
}

/// All disturbances of a run, ready to apply. Built once per run; allocates only when built.
#[derive(Clone, Debug, Default)]
pub struct Disturbances {
    torques: Vec<TorqueTerm>,
    events: Vec<Event>,
    next_event: usize,
    noise: Vec<Noise>,
    delays: Vec<(u32, f64, f64)>,
    history: VecDeque<(Pose, Vector2<f64>)>,
}

/// Adds a payload to the platform (parallel-axis theorem), returning the new parameters:
/// `m_c' = m_c + m_p`, `d' = (m_c d + m_p p)/m_c'`,
/// `I_c' = I_c + m_c (d − d')² + I_p + m_p (p − d')²`.
pub fn add_payload(robot: &RobotParams, mass: f64, offset: f64, inertia: f64) -> RobotParams {
    let mc = robot.platform_mass;
    let d = robot.com_offset;
    let m_new = mc + mass;
    let d_new = (mc * d + mass * offset) / m_new;
    let i_new = robot.platform_inertia + mc * (d - d_new).powi(2) + inertia + mass * (offset - d_new).powi(2);
    RobotParams { platform_mass: m_new, com_offset: d_new, platform_inertia: i_new, ..*robot }
}

impl Disturbances {
    /// Builds the run-time disturbances; random ones are seeded from `seed` and their index
    /// unless they carry their own seed.
    pub fn new(specs: &[DisturbanceSpec], seed: u64) -> Self {
        let mut d = Disturbances::default();
        let mut max_delay = 0;
        for (i, s) in specs.iter().enumerate() {
            let stream = |own: Option<u64>| own.map(SplitMix64::new).unwrap_or_else(|| SplitMix64::for_stream(seed, 1000 + i as u64));
            match s.clone() {
                DisturbanceSpec::TorqueStep { amplitude, start, end } => {
                    d.torques.push(TorqueTerm::Step { a: amplitude.into(), start, end })
                }
                DisturbanceSpec::TorquePulse { amplitude, period, width, start, end } => {
                    d.torques.push(TorqueTerm::Pulse { a: amplitude.into(), period, width, start, end })
                }
                DisturbanceSpec::TorqueSine { amplitude, frequency, phase, start, end } => {
                    d.torques.push(TorqueTerm::Sine { a: amplitude.into(), w: 2.0 * std::f64::consts::PI * frequency, phase, start, end })
                }
                DisturbanceSpec::TorqueNoise { std, bandwidth, seed: own, start, end } => {
                    let mut g = stream(own);
                    let tau = 2.0 * std::f64::consts::PI;
                    let comps = (0..NOISE_COMPONENTS)
                        .map(|_| (tau * bandwidth * (1.0 - g.uniform()), tau * g.uniform(), tau * g.uniform()))
                        .collect();
                    d.torques.push(TorqueTerm::Noise { std: std.into(), comps, start, end })
                }
                DisturbanceSpec::Friction { viscous, coulomb, smoothing, start, end } => {
                    d.torques.push(TorqueTerm::Friction { f: Friction { viscous, coulomb, smoothing }, start, end })
                }
                DisturbanceSpec::VelocityJump { time, delta } => d.events.push(Event::Velocity { time, delta: delta.into() }),
                DisturbanceSpec::PoseJump { time, delta } => d.events.push(Event::Pose { time, delta }),
                DisturbanceSpec::Payload { time, mass, offset, inertia } => d.events.push(Event::Payload { time, mass, offset, inertia }),
                DisturbanceSpec::SensorNoise { pose_std, velocity_std, seed: own, start, end } => {
                    d.noise.push(Noise { pose_std, vel_std: velocity_std, rng: stream(own), start, end })
                }
                DisturbanceSpec::Delay { ticks, start, end } => {
                    max_delay = max_delay.max(ticks);
                    d.delays.push((ticks, start, end));
                }
            }
        }
        // Stable sort: events at the same time apply in file order.
        d.events.sort_by(|a, b| a.time().total_cmp(&b.time()));
        d.history = VecDeque::with_capacity(max_delay as usize + 1);
        d
    }

    /// Whether there are any wheel-torque terms (lets the run loop skip their evaluation).
    pub fn has_torques(&self) -> bool {
        !self.torques.is_empty()
    }

    /// Total disturbance torque at the wheels at RK4 stage time `t` of the step `[t0, t1]`, N·m.
    ///
    /// Smooth parts (sine, noise, friction) are evaluated at `t`; the on/off gating of windows
    /// and pulses is evaluated at `t` clamped to `[t0, t1)`, so a window that opens or closes on a
    /// step boundary acts on exactly the steps inside it (the last stage of a step sees the
    /// left limit). Without this a window opening at `t1` would leak into the step before it.
    #[inline]
    pub fn torque(&self, t: f64, t0: f64, t1: f64, robot: &RobotParams, nu: Vector2<f64>) -> Vector2<f64> {
        let gate = gate(t, t0, t1);
        let mut s = Vector2::zeros();
        for term in &self.torques {
            s += term.eval(t, gate, robot, nu);
        }
        s
    }

    /// Applies the events due at tick time `t` (those with `time ≤ t` not yet applied, with a
    /// tolerance of `half_period · 1e-6`) to the true state and plant; `half_period = ∞` applies
    /// every pending event (the run's last tick). Returns whether anything changed.
    pub fn apply_events(&mut self, t: f64, half_period: f64, state: &mut PlantState, robot: &mut RobotParams) -> bool {
        let mut changed = false;
        // An event fires at the first tick at or after its time (with a half-period tolerance
        // against rounding of t_k = k T_c).
        while let Some(e) = self.events.get(self.next_event) {
            if e.time() > t + half_period * 1e-6 {
                break;
            }
            match *e {
                Event::Velocity { delta, .. } => {
                    state[ix::V] += delta[0];
                    state[ix::OMEGA] += delta[1];
                }
                Event::Pose { delta, .. } => {
                    state[ix::X] += delta[0];
                    state[ix::Y] += delta[1];
                    state[ix::THETA] += delta[2];
                }
                Event::Payload { mass, offset, inertia, .. } => *robot = add_payload(robot, mass, offset, inertia),
            }
            self.next_event += 1;
            changed = true;
        }
        changed
    }

    /// What the controller measures at tick time `t` given the true pose and velocities: sensor
    /// noise, then measurement delay.
    pub fn measure(&mut self, t: f64, pose: Pose, nu: Vector2<f64>) -> (Pose, Vector2<f64>) {
        let (mut p, mut n) = (pose, nu);
        for z in &mut self.noise {
            if in_window(t, z.start, z.end) {
                p.x += z.pose_std[0] * z.normal();
                p.y += z.pose_std[1] * z.normal();
                p.theta += z.pose_std[2] * z.normal();
                n[0] += z.vel_std[0] * z.normal();
                n[1] += z.vel_std[1] * z.normal();
            }
        }
        if self.delays.is_empty() {
            return (p, n);
        }
        let cap = self.history.capacity().max(1);
        if self.history.len() == cap {
            self.history.pop_front();
        }
        self.history.push_back((p, n));
        let k = self.delays.iter().filter(|(_, s, e)| in_window(t, *s, *e)).map(|(k, _, _)| *k as usize).max().unwrap_or(0);
        let idx = self.history.len().saturating_sub(1 + k);
        self.history[idx]
    }
}

/// Plant steps between exact re-evaluations of the torque-noise phasors (at the first control
/// tick at or after that many steps): bounds the rounding drift of the rotations.
const NOISE_ANCHOR_STEPS: u64 = 64;

/// The rotating phasors of one `torque_noise` term: per component `k`, `(sin, cos)` of
/// `ω_k t + φ_k` for each wheel at the current grid time, and the rotation by `ω_k h/2`.
#[derive(Clone, Debug, Default)]
struct NoisePhasors {
    /// `[sin_R, cos_R, sin_L, cos_L]` per component.
    phase: Vec<[f64; 4]>,
    /// `(cos δ_k, sin δ_k)`, `δ_k = ω_k h/2`.
    rot: Vec<(f64, f64)>,
}

impl NoisePhasors {
    /// `Σ_k sin(ω_k t + φ_k)` of each wheel at the current grid time.
    #[inline]
    fn sums(&self) -> Vector2<f64> {
        let (mut r, mut l) = (0.0, 0.0);
        for p in &self.phase {
            r += p[0];
            l += p[2];
        }
        Vector2::new(r, l)
    }

    /// Advances the grid time by `h/2`: `sin(a + δ) = sin a cos δ + cos a sin δ`,
    /// `cos(a + δ) = cos a cos δ − sin a sin δ`.
    #[inline]
    fn rotate(&mut self) {
        for (p, &(c, s)) in self.phase.iter_mut().zip(&self.rot) {
            *p = [p[0] * c + p[1] * s, p[1] * c - p[0] * s, p[2] * c + p[3] * s, p[3] * c - p[2] * s];
        }
    }
}

/// Whether `x.rem_euclid(period) < width` (`x ≥ 0`, `0 < width < period`): the pulse gate of
/// [`TorqueTerm::eval`], decided exactly without an `fmod` per call. `anchor = (x_a, r_a)` holds
/// an earlier argument and its exact remainder (`fmod` is exact); for `x ≥ x_a` less than a
/// period later the real remainder is `r_a + (x − x_a)` unless it wraps, and the floating-point
/// `r_a + (x − x_a)` is within `4·2⁻⁵³·period` of it. Outside a margin of `1e-12·period` around
/// `width` and `period` that decides the comparison; inside it (or for `x < x_a`, or a
/// non-finite anchor) the remainder is computed exactly and becomes the new anchor.
#[inline]
fn pulse_on(anchor: &mut (f64, f64), x: f64, period: f64, width: f64) -> bool {
    let (xa, ra) = *anchor;
    let d = x - xa;
    let eps = 1e-12 * period;
    if d >= 0.0 && d < period {
        let r = ra + d;
        if r + eps < width {
            return true;
        }
        if r - eps >= width && r + eps < period {
            return false;
        }
    }
    let r = x.rem_euclid(period);
    *anchor = (x, r);
    r < width
}

/// The time-only disturbance torques of a run at the RK4 stage times of each plant step, for
/// the fixed-step integrator: `stage_torques` gives the three values (at `t0`, `t0 + h/2`,
/// `t0 + h` of the step `[t0, t0 + h)`, gated as [`Disturbances::torque`] gates them) at once.
///
/// Every term but `torque_noise` is evaluated exactly as [`Disturbances::torque`] evaluates it
/// (same bits; the pulse gate decided by `pulse_on`, exactly). Band-limited noise is evaluated on the run's half-step grid by rotating phasors:
/// `sin(ω_k t + φ_k)` and `cos(ω_k t + φ_k)` are computed exactly (`sincos`) at a control tick,
/// then advanced by the rotation `δ_k = ω_k h/2` per half step (two complex multiplications per
/// component and plant step instead of three `sin` per component and wheel); the exact values are
/// recomputed at the first tick at least `NOISE_ANCHOR_STEPS` (64) plant steps after the last, so
/// the rounding drift stays below ~1e-14 of the amplitude. The value at a stage time is thus the
/// same multisine (same frequencies, phases, spectrum and variance), evaluated at the grid time
/// `t_a + m h/2` rather than at the floating-point stage time, which differs from it by rounding
/// only. Built by [`Disturbances::stage_torques`]; allocates only when built.
#[derive(Clone, Debug, Default)]
pub struct StageTorques {
    noise: Vec<NoisePhasors>,
    /// Per `torque_pulse` term, in order: an exact `(x, (x mod period))` from the last `fmod`.
    pulses: Vec<(f64, f64)>,
    /// Plant steps since the phasors were last computed exactly; `None`: never.
    since_anchor: Option<u64>,
}

impl Disturbances {
    /// The stage-time evaluator of this run's time-only torques for plant step `h` (s).
    pub fn stage_torques(&self, h: f64) -> StageTorques {
        let noise = self
            .torques
            .iter()
            .filter_map(|t| match t {
                TorqueTerm::Noise { comps, .. } => Some(NoisePhasors {
                    phase: vec![[0.0; 4]; comps.len()],
                    rot: comps.iter().map(|&(w, _, _)| libm::sincos(w * (0.5 * h))).map(|(s, c)| (c, s)).collect(),
                }),
                _ => None,
            })
            .collect();
        let pulses = self.torques.iter().filter(|t| matches!(t, TorqueTerm::Pulse { .. })).map(|_| (f64::NAN, f64::NAN)).collect();
        StageTorques { noise, pulses, since_anchor: None }
    }
}

impl StageTorques {
    /// Called at each control tick `t` before its plant steps: recomputes the noise phasors
    /// exactly at `t` on the first tick and once `NOISE_ANCHOR_STEPS` (64) steps have passed.
    #[inline]
    pub fn begin_period(&mut self, dist: &Disturbances, t: f64) {
        if self.noise.is_empty() || self.since_anchor.is_some_and(|n| n < NOISE_ANCHOR_STEPS) {
            return;
        }
        let mut i = 0;
        for term in &dist.torques {
            if let TorqueTerm::Noise { comps, .. } = term {
                for (p, &(w, p_r, p_l)) in self.noise[i].phase.iter_mut().zip(comps) {
                    let (sr, cr) = libm::sincos(w * t + p_r);
                    let (sl, cl) = libm::sincos(w * t + p_l);
                    *p = [sr, cr, sl, cl];
                }
                i += 1;
            }
        }
        self.since_anchor = Some(0);
    }

    /// The time-only torques at the three stage times `t0`, `t0 + h/2`, `t0 + h` of the plant
    /// step `[t0, t0 + h)` (N·m; the step's windows gated as in [`Disturbances::torque`]), and
    /// advances the phasors to `t0 + h`. Steps must follow each other on the grid, each period
    /// opened by [`begin_period`](Self::begin_period).
    #[inline]
    pub fn stage_torques(&mut self, dist: &Disturbances, t0: f64, h: f64, robot: &RobotParams) -> [Vector2<f64>; 3] {
        let t1 = t0 + h;
        let times = [t0, t0 + 0.5 * h, t0 + h];
        let mut out = [Vector2::zeros(); 3];
        let mut noise_sums = [Vector2::zeros(); 3];
        let (mut i, mut q) = (0, 0);
        for term in &dist.torques {
            match term {
                TorqueTerm::Pulse { a, period, width, start, end } => {
                    let anchor = &mut self.pulses[q];
                    q += 1;
                    for m in 0..3 {
                        let g = gate(times[m], t0, t1);
                        out[m] +=
                            if in_window(g, *start, *end) && pulse_on(anchor, g - start, *period, *width) { *a } else { Vector2::zeros() };
                    }
                }
                TorqueTerm::Noise { std, comps, start, end } => {
                    let ph = &mut self.noise[i];
                    noise_sums[0] = ph.sums();
                    ph.rotate();
                    noise_sums[1] = ph.sums();
                    ph.rotate();
                    noise_sums[2] = ph.sums();
                    i += 1;
                    let k = (2.0 / comps.len() as f64).sqrt();
                    for m in 0..3 {
                        out[m] += if in_window(gate(times[m], t0, t1), *start, *end) {
                            Vector2::new(std[0] * k * noise_sums[m][0], std[1] * k * noise_sums[m][1])
                        } else {
                            Vector2::zeros()
                        };
                    }
                }
                _ => {
                    for m in 0..3 {
                        out[m] += term.eval(times[m], gate(times[m], t0, t1), robot, Vector2::zeros());
                    }
                }
            }
        }
        if let Some(n) = &mut self.since_anchor {
            *n += 1;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn payload_parallel_axis() {
        let r = RobotParams::default();
        // A point payload at the platform's own centre of mass: d unchanged, I_c unchanged.
        let p = add_payload(&r, 10.0, r.com_offset, 0.0);
        assert!((p.com_offset - r.com_offset).abs() < 1e-15);
        assert!((p.platform_inertia - r.platform_inertia).abs() < 1e-15);
        assert_eq!(p.platform_mass, 27.0);
        // Yaw inertia about A is additive: I_A' = I_A + I_p + m_p p².
        let q = add_payload(&r, 4.0, -0.1, 0.02);
        assert!((q.yaw_inertia() - (r.yaw_inertia() + 0.02 + 4.0 * 0.01)).abs() < 1e-12);
    }

    #[test]
    fn band_limited_noise_has_requested_std() {
        let d = Disturbances::new(
            &[DisturbanceSpec::TorqueNoise { std: [0.5, 0.2], bandwidth: 5.0, seed: Some(3), start: 0.0, end: f64::INFINITY }],
            0,
        );
        let r = RobotParams::default();
        let n = 200_000;
        let (mut s0, mut s1) = (0.0, 0.0);
        for k in 0..n {
            let t = k as f64 * 0.01;
            let v = d.torque(t, t, t + 0.01, &r, Vector2::zeros());
            s0 += v[0] * v[0];
            s1 += v[1] * v[1];
        }
        let (sd0, sd1) = ((s0 / n as f64).sqrt(), (s1 / n as f64).sqrt());
        assert!((sd0 - 0.5).abs() < 0.03 && (sd1 - 0.2).abs() < 0.012, "{sd0} {sd1}");
    }

    /// The phasor evaluation of band-limited noise on the half-step grid is the multisine of
    /// `Disturbances::torque` to rounding (over 20 s at h = 1 ms, two plant steps per tick, a
    /// window opening mid-run, a sine term summed in), so it keeps the multisine's spectrum
    /// and variance (`band_limited_noise_has_requested_std`): its sample variance over the run
    /// is the direct evaluation's to 1e-9.
    #[test]
    fn stage_torque_noise_is_the_multisine_on_the_grid() {
        let specs = [
            DisturbanceSpec::TorqueNoise { std: [0.5, 0.2], bandwidth: 8.0, seed: Some(3), start: 0.0, end: f64::INFINITY },
            DisturbanceSpec::TorqueNoise { std: [0.1, 0.3], bandwidth: 2.0, seed: Some(4), start: 5.0005, end: 9.0 },
            DisturbanceSpec::TorqueSine { amplitude: [0.2, 0.1], frequency: 1.5, phase: 0.3, start: 0.0, end: f64::INFINITY },
        ];
        let d = Disturbances::new(&specs, 0);
        let r = RobotParams::default();
        let (h, n, ticks) = (0.001, 2u32, 10_000u64);
        let dt = h * n as f64;
        let mut g = d.stage_torques(h);
        let (mut worst, mut s2, mut s2_direct) = (0.0f64, [0.0; 2], [0.0; 2]);
        for k in 0..ticks {
            let t = k as f64 * dt;
            g.begin_period(&d, t);
            for j in 0..n {
                let t0 = t + j as f64 * h;
                let v = g.stage_torques(&d, t0, h, &r);
                for (m, ts) in [t0, t0 + 0.5 * h, t0 + h].into_iter().enumerate() {
                    let exact = d.torque(ts, t0, t0 + h, &r, Vector2::zeros());
                    worst = worst.max((v[m] - exact).amax());
                    for w in 0..2 {
                        s2[w] += v[m][w] * v[m][w];
                        s2_direct[w] += exact[w] * exact[w];
                    }
                }
            }
        }
        assert!(worst < 1e-11, "largest difference from the direct multisine {worst}");
        for w in 0..2 {
            assert!((s2[w] / s2_direct[w] - 1.0).abs() < 1e-9, "wheel {w}: {} vs {}", s2[w], s2_direct[w]);
        }
    }

    /// The anchored pulse gate decides `x.rem_euclid(period) < width` exactly: on dense grids
    /// through many periods (steps that do and do not divide the period, edges hit exactly),
    /// with jumps back and forward.
    #[test]
    fn pulse_gate_is_exact() {
        let mut g = SplitMix64::new(5);
        for (period, width) in [(4.0, 0.2), (0.3, 0.1), (1.0 / 3.0, 0.25), (0.001, 0.0004), (2.5, 2.4999999)] {
            let mut anchor = (f64::NAN, f64::NAN);
            for h in [1e-3, 5e-4, 1e-4 / 3.0, period / 8.0] {
                let n = ((10.0 * period / h) as u64).min(200_000);
                for k in 0..n {
                    let t0 = k as f64 * h;
                    for x in [t0, t0 + 0.5 * h, t0 + h * (1.0 - 1e-9)] {
                        assert_eq!(pulse_on(&mut anchor, x, period, width), x.rem_euclid(period) < width, "x {x} P {period} W {width}");
                    }
                }
            }
            for _ in 0..20_000 {
                let x = g.uniform_in(0.0, 20.0 * period);
                assert_eq!(pulse_on(&mut anchor, x, period, width), x.rem_euclid(period) < width);
                for edge in [width, period] {
                    let e = (x / period).floor() * period + edge;
                    for y in [e, f64::from_bits(e.to_bits() - 1), f64::from_bits(e.to_bits() + 1)] {
                        assert_eq!(pulse_on(&mut anchor, y, period, width), y.rem_euclid(period) < width, "edge {y}");
                    }
                }
            }
        }
    }

    /// Sensor noise draws its entry's stream of ziggurat normals, in order, five per tick; its
    /// samples have the requested standard deviations and no correlation between channels.
    #[test]
    fn sensor_noise_draws_its_stream_and_has_requested_std() {
        let std = [0.002, 0.003, 0.004, 0.005, 0.01];
        let spec = DisturbanceSpec::SensorNoise {
            pose_std: [std[0], std[1], std[2]],
            velocity_std: [std[3], std[4]],
            seed: Some(9),
            start: 0.0,
            end: f64::INFINITY,
        };
        let mut d = Disturbances::new(&[spec], 0);
        let mut g = SplitMix64::new(9);
        let mut expected = Vec::new();
        let n = 40_000;
        let zig = Ziggurat::new();
        while expected.len() < 5 * n {
            expected.push(zig.sample(&mut g));
        }
        let (mut s2, mut cross) = ([0.0; 5], 0.0);
        for k in 0..n {
            let (p, v) = d.measure(k as f64, Pose::new(0.0, 0.0, 0.0), Vector2::zeros());
            let z = [p.x, p.y, p.theta, v[0], v[1]];
            for i in 0..5 {
                assert_eq!(z[i].to_bits(), (std[i] * expected[5 * k + i]).to_bits(), "tick {k}, channel {i}");
                s2[i] += (z[i] / std[i]).powi(2);
            }
            cross += z[0] / std[0] * z[1] / std[1];
        }
        for (i, s) in s2.iter().enumerate() {
            let sd = (s / n as f64).sqrt();
            assert!((sd - 1.0).abs() < 0.02, "channel {i}: {sd}");
        }
        assert!((cross / n as f64).abs() < 0.02);
    }

    #[test]
    fn delay_returns_older_measurements() {
        let mut d = Disturbances::new(&[DisturbanceSpec::Delay { ticks: 3, start: 0.0, end: f64::INFINITY }], 0);
        for k in 0..10 {
            let (p, _) = d.measure(k as f64, Pose::new(k as f64, 0.0, 0.0), Vector2::zeros());
            assert_eq!(p.x, (k as f64 - 3.0).max(0.0));
        }
    }
}
