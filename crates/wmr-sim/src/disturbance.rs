//! The disturbances of a run, ready to apply: the run layer's [`Disturbances`], built once per
//! setup (from a scenario's `[[disturbance]]` entries by [`crate::build::disturbances`], or in
//! code with its methods) and cloned fresh for every run.
//!
//! Each term acts only inside its window `[start, end)` (or at its `time`), so a run with and
//! without it is identical outside. Three ways they act, matching where they enter the loop,
//! and each has its own list in [`Disturbances`], so the loop asks the value what it needs:
//!
//! - **Wheel torques** (step, pulse, sine, band-limited noise, friction) are added to the
//!   actuator torques inside the plant's right-hand side, evaluated at every RK4 stage time
//!   (§8 step 5): `τ̄_d = −B̄ τ_d` ([`Disturbances::torque`], [`Disturbances::torque_kind`]).
//! - **Events** (velocity and pose jumps, payloads) change the true state or plant at the
//!   first control tick at or after their `time`, before that tick's measurement
//!   ([`Disturbances::apply_events`], [`Disturbances::has_events`]).
//! - **Measurement** faults (sensor noise, delay) change what the controller sees, not the
//!   plant ([`Disturbances::measure`], [`Disturbances::has_measurement`]).

use crate::grid::{gate, in_window};
use nalgebra::Vector2;
use std::collections::VecDeque;
use wmr_core::kinematics::{self, Pose};
use wmr_core::params::{Friction, RobotParams};
use wmr_core::plant::{ix, PlantState};
use wmr_core::rng::{SplitMix64, Ziggurat};

/// Which wheel-torque disturbances a run has: it decides how the plant steppers evaluate them
/// (`crate::integrate::Rk4Plant`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TorqueKind {
    /// No wheel-torque term: the disturbance torque is zero.
    None,
    /// Only terms that depend on time alone (step, pulse, sine, band-limited noise): their
    /// value at a stage time can be cached.
    TimeOnly,
    /// A term that depends on the state (friction): evaluated afresh at each stage.
    StateDependent,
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
    /// Whether the term depends on the state (then it cannot be cached per stage time).
    fn depends_on_state(&self) -> bool {
        match self {
            TorqueTerm::Step { .. } | TorqueTerm::Pulse { .. } | TorqueTerm::Sine { .. } | TorqueTerm::Noise { .. } => false,
            TorqueTerm::Friction { .. } => true,
        }
    }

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
                    a * libm::sin(w * (t - start) + phase)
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
                    s[0] += libm::sin(w * t + p_r);
                    s[1] += libm::sin(w * t + p_l);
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
    /// The last `history_len` measurements (the longest delay + 1).
    history: VecDeque<(Pose, Vector2<f64>)>,
    history_len: usize,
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
    /// No disturbance: add terms with the methods below (each returns `&mut Self`, so they
    /// chain). Windows are `[start, end)` in seconds (`end = f64::INFINITY`: to the end of the
    /// run); times are tick times, s.
    pub fn none() -> Self {
        Self::default()
    }

    /// Constant wheel torques `amplitude` (N·m, `[right, left]`) over `[start, end)`.
    pub fn torque_step(&mut self, amplitude: [f64; 2], start: f64, end: f64) -> &mut Self {
        self.torques.push(TorqueTerm::Step { a: amplitude.into(), start, end });
        self
    }

    /// A rectangular pulse train: `amplitude` (N·m) for the first `width` s of every `period`
    /// s, counted from `start`, inside `[start, end)`.
    pub fn torque_pulse(&mut self, amplitude: [f64; 2], period: f64, width: f64, start: f64, end: f64) -> &mut Self {
        self.torques.push(TorqueTerm::Pulse { a: amplitude.into(), period, width, start, end });
        self
    }

    /// `amplitude · sin(2π frequency (t − start) + phase)` (N·m, Hz, rad) inside `[start, end)`.
    pub fn torque_sine(&mut self, amplitude: [f64; 2], frequency: f64, phase: f64, start: f64, end: f64) -> &mut Self {
        self.torques.push(TorqueTerm::Sine { a: amplitude.into(), w: 2.0 * std::f64::consts::PI * frequency, phase, start, end });
        self
    }

    /// Band-limited noise with standard deviation `std` (N·m per wheel) inside `[start, end)`:
    /// a random-phase multisine of 64 components with frequencies uniform in (0, bandwidth] Hz
    /// and phases, drawn from `rng` (three uniforms per component).
    pub fn torque_noise(&mut self, std: [f64; 2], bandwidth: f64, mut rng: SplitMix64, start: f64, end: f64) -> &mut Self {
        let tau = 2.0 * std::f64::consts::PI;
        let comps =
            (0..NOISE_COMPONENTS).map(|_| (tau * bandwidth * (1.0 - rng.uniform()), tau * rng.uniform(), tau * rng.uniform())).collect();
        self.torques.push(TorqueTerm::Noise { std: std.into(), comps, start, end });
        self
    }

    /// Unmodelled wheel friction (per wheel, on top of the robot's own) over `[start, end)`.
    pub fn friction(&mut self, friction: Friction, start: f64, end: f64) -> &mut Self {
        self.torques.push(TorqueTerm::Friction { f: friction, start, end });
        self
    }

    /// A sudden change of the body velocities (a wheel slip): `ν += delta` (`[m/s, rad/s]`) at
    /// `time`.
    pub fn velocity_jump(&mut self, time: f64, delta: [f64; 2]) -> &mut Self {
        self.event(Event::Velocity { time, delta: delta.into() })
    }

    /// A sudden change of the pose (a bump): `q += delta` (`[m, m, rad]`, world frame) at `time`.
    pub fn pose_jump(&mut self, time: f64, delta: [f64; 3]) -> &mut Self {
        self.event(Event::Pose { time, delta })
    }

    /// A payload placed on the platform at `time`: `mass` kg, its centre `offset` m ahead of A,
    /// `inertia` kg·m² about its own centre ([`add_payload`]).
    pub fn payload(&mut self, time: f64, mass: f64, offset: f64, inertia: f64) -> &mut Self {
        self.event(Event::Payload { time, mass, offset, inertia })
    }

    /// Events in time order; a stable sort, so events at the same time apply in the order they
    /// were added (a file's order).
    fn event(&mut self, e: Event) -> &mut Self {
        self.events.push(e);
        self.events.sort_by(|a, b| a.time().total_cmp(&b.time()));
        self
    }

    /// Gaussian white noise on the measured pose (`pose_std`: m, m, rad) and velocities
    /// (`velocity_std`: m/s, rad/s) over `[start, end)`, five normals from `rng` per tick.
    pub fn sensor_noise(&mut self, pose_std: [f64; 3], velocity_std: [f64; 2], rng: SplitMix64, start: f64, end: f64) -> &mut Self {
        self.noise.push(Noise { pose_std, vel_std: velocity_std, rng, start, end });
        self
    }

    /// The controller sees the measurement of `ticks` control periods ago over `[start, end)`
    /// (before the run's first tick, the initial state).
    pub fn delay(&mut self, ticks: u32, start: f64, end: f64) -> &mut Self {
        self.delays.push((ticks, start, end));
        let longest = self.delays.iter().map(|d| d.0).max().unwrap_or(0) as usize;
        self.history = VecDeque::with_capacity(longest + 1);
        self.history_len = longest + 1;
        self
    }

    /// How the plant steppers must evaluate this run's wheel torques: not at all, once per
    /// stage time (time-only terms), or afresh at each stage (a term depends on the state).
    pub fn torque_kind(&self) -> TorqueKind {
        if self.torques.iter().any(TorqueTerm::depends_on_state) {
            TorqueKind::StateDependent
        } else if self.torques.is_empty() {
            TorqueKind::None
        } else {
            TorqueKind::TimeOnly
        }
    }

    /// Whether there are events ([`apply_events`](Self::apply_events) is the identity without).
    pub fn has_events(&self) -> bool {
        !self.events.is_empty()
    }

    /// Whether there is sensor noise or delay ([`measure`](Self::measure) is the identity
    /// without).
    pub fn has_measurement(&self) -> bool {
        !(self.noise.is_empty() && self.delays.is_empty())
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
        if self.history.len() == self.history_len {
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
                // Friction depends on the state: a run with it never comes here (`torque_kind`).
                TorqueTerm::Step { .. } | TorqueTerm::Sine { .. } | TorqueTerm::Friction { .. } => {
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
    use crate::build::disturbances;
    use crate::disturbance_spec::DisturbanceSpec;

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
        let d = disturbances(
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
        let d = disturbances(&specs, 0);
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
        let mut d = disturbances(&[spec], 0);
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
        let mut d = disturbances(&[DisturbanceSpec::Delay { ticks: 3, start: 0.0, end: f64::INFINITY }], 0);
        for k in 0..10 {
            let (p, _) = d.measure(k as f64, Pose::new(k as f64, 0.0, 0.0), Vector2::zeros());
            assert_eq!(p.x, (k as f64 - 3.0).max(0.0));
        }
    }
}
