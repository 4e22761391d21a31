//! The build layer: a validated scenario ([`crate::scenario`], the file format) turned into the
//! runtime objects the run loop ([`crate::run`]) works on — the [`Setup`] (plant, reference,
//! timing, disturbances), the controllers ([`AnyController`]) and their observers.
//!
//! This is the only place where the schema meets the loop: `run.rs` imports nothing of the
//! file format, so a library user can build a [`Setup`] in code ([`Setup::builder`]) and a
//! controller by hand, and call [`crate::run::simulate`] directly.

use crate::disturbance::Disturbances;
use crate::disturbance_spec::DisturbanceSpec;
use crate::error::{InputError, InputIssue};
use crate::open_loop::{Channel, OpenLoop};
use crate::reference::AnyReference;
use crate::registry::{BuildContext, DynController};
use crate::run::{LyapunovObserver, Setup};
use crate::scenario::{BuiltinSpec, ControllerSpec, IntegratorKind, LoadedScenario, OpenLoopInput, ReferenceSpec};
use crate::spline::waypoint_spline;
use nalgebra::Vector2;
use wmr_core::control::computed_torque::ComputedTorque;
use wmr_core::control::nn::{NnController, NnWeights};
use wmr_core::control::pd::KinematicPd;
use wmr_core::control::{Command, ControlInput, Controller, Signal};
use wmr_core::params::Friction;
use wmr_core::reference::{Circle, FigureEight, Line};
use wmr_core::rng::SplitMix64;

/// Builds the setup of a validated scenario (reads its reference CSV, if any), through
/// [`Setup::builder`]: the scenario's sections are the builder's settings.
pub fn setup(s: &LoadedScenario) -> Result<Setup, InputError> {
    let sc = &s.scenario;
    let sim = &sc.simulation;
    let substeps = sim.substeps().and_then(|n| u32::try_from(n).ok()).ok_or_else(|| {
        InputError::one(
            &s.origin,
            InputIssue::new(
                "simulation.control_period",
                sim.control_period,
                format!("a whole multiple of simulation.plant_step (at most {} of them)", crate::scenario::MAX_SUBSTEPS),
            ),
        )
    })?;
    let mut b = Setup::builder()
        .robot(sc.robot)
        .model(s.model)
        .reference(reference(s)?)
        .timing(sim.plant_step, sim.control_period, sim.duration)
        .log_every(sim.log_every)
        .bounds(sim.max_speed, sim.max_yaw_rate)
        .initial(sc.initial.pose, sc.initial.velocity)
        .disturbances(disturbances(&sc.disturbances, sim.seed))
        .velocity_loop(sim.velocity_loop);
    if let Some(m) = sc.motors {
        b = b.motors(m);
    }
    // Absent, the builder takes the true motors as the nominal ones, as the file does.
    if let Some(m) = s.model_motors {
        b = b.model_motors(m);
    }
    if let Some(l) = sim.torque_limit {
        b = b.torque_limit(l);
    }
    if sim.integrator == IntegratorKind::DormandPrince {
        b = b.dormand_prince(crate::integrate::DormandPrince {
            rtol: sim.rtol,
            atol: sim.atol,
            h_min: 1e-14 * sim.control_period.max(1.0),
            h_max: sim.control_period,
            max_steps: 100_000,
        });
    }
    // The scenario's validation checked every setting (with its file, key and line).
    Ok(b.build_unchecked(substeps))
}

/// The run's disturbances from a scenario's `[[disturbance]]` entries: each entry one term,
/// in file order; a random one draws from its own `seed`, or else from the stream
/// `1000 + index` of the scenario's `seed` (`SplitMix64::for_stream`).
pub fn disturbances(specs: &[DisturbanceSpec], seed: u64) -> Disturbances {
    let mut d = Disturbances::none();
    for (i, spec) in specs.iter().enumerate() {
        let stream = |own: Option<u64>| own.map(SplitMix64::new).unwrap_or_else(|| SplitMix64::for_stream(seed, 1000 + i as u64));
        match *spec {
            DisturbanceSpec::TorqueStep { amplitude, start, end } => d.torque_step(amplitude, start, end),
            DisturbanceSpec::TorquePulse { amplitude, period, width, start, end } => d.torque_pulse(amplitude, period, width, start, end),
            DisturbanceSpec::TorqueSine { amplitude, frequency, phase, start, end } => {
                d.torque_sine(amplitude, frequency, phase, start, end)
            }
            DisturbanceSpec::TorqueNoise { std, bandwidth, seed: own, start, end } => {
                d.torque_noise(std, bandwidth, stream(own), start, end)
            }
            DisturbanceSpec::Friction { viscous, coulomb, smoothing, start, end } => {
                d.friction(Friction { viscous, coulomb, smoothing }, start, end)
            }
            DisturbanceSpec::VelocityJump { time, delta } => d.velocity_jump(time, delta),
            DisturbanceSpec::PoseJump { time, delta } => d.pose_jump(time, delta),
            DisturbanceSpec::Payload { time, mass, offset, inertia } => d.payload(time, mass, offset, inertia),
            DisturbanceSpec::SensorNoise { pose_std, velocity_std, seed: own, start, end } => {
                d.sensor_noise(pose_std, velocity_std, stream(own), start, end)
            }
            DisturbanceSpec::Delay { ticks, start, end } => d.delay(ticks, start, end),
        };
    }
    d
}

/// Builds the scenario's reference (reading its CSV, if any).
pub fn reference(s: &LoadedScenario) -> Result<AnyReference, InputError> {
    Ok(match &s.scenario.reference {
        ReferenceSpec::Line { start, heading, speed } => {
            AnyReference::Line(Line { start: *start, heading: *heading, speed: *speed }.into())
        }
        ReferenceSpec::Circle { centre, radius, speed, start_angle, clockwise } => AnyReference::Circle(Circle {
            centre: *centre,
            radius: *radius,
            speed: *speed,
            start_angle: *start_angle,
            clockwise: *clockwise,
        }),
        ReferenceSpec::FigureEight { centre, amplitude, frequency } => {
            AnyReference::FigureEight(FigureEight { centre: *centre, amplitude: *amplitude, frequency: *frequency })
        }
        ReferenceSpec::Waypoints { points } => AnyReference::Spline(waypoint_spline(points).map_err(|e| {
            InputError::one(&s.origin, InputIssue { key: "reference.points".into(), value: None, expected: e.to_string(), line: None })
        })?),
        ReferenceSpec::Csv { path } => AnyReference::Sampled(crate::sampled::SampledReference::from_csv_path(&s.resolve(path))?),
    })
}

/// A controller built from a scenario entry: the built-in kinds dispatched statically (no
/// virtual call per tick), a registered kind behind a box.
#[derive(Clone, Debug)]
#[non_exhaustive]
pub enum AnyController {
    /// (a) Kinematic + PD.
    KinematicPd(KinematicPd),
    /// (b) Computed torque.
    ComputedTorque(ComputedTorque),
    /// (c) NN inverse model.
    Nn(Box<NnController>),
    /// Open-loop playback.
    OpenLoop(OpenLoop),
    /// A kind from a [`crate::registry::Registry`], or the NN with `[controller.tuning]`.
    Custom(Box<dyn DynController>),
}

/// Forwards one [`Controller`] method to the variant's controller.
macro_rules! dispatch {
    ($self:expr, $c:ident => $body:expr) => {
        match $self {
            AnyController::KinematicPd($c) => $body,
            AnyController::ComputedTorque($c) => $body,
            AnyController::Nn($c) => $body,
            AnyController::OpenLoop($c) => $body,
            AnyController::Custom($c) => $body,
        }
    };
}

impl Controller for AnyController {
    #[inline]
    fn step(&mut self, input: &ControlInput) -> Command {
        dispatch!(self, c => c.step(input))
    }
    fn reset(&mut self) {
        dispatch!(self, c => c.reset())
    }
    #[inline]
    fn velocity_command(&self) -> Option<Vector2<f64>> {
        dispatch!(self, c => c.velocity_command())
    }
    #[inline]
    fn signals(&self) -> &[Signal] {
        dispatch!(self, c => c.signals())
    }
    #[inline]
    fn read_signals(&self, out: &mut [f64]) {
        dispatch!(self, c => c.read_signals(out))
    }
    #[inline]
    fn fault(&self) -> Option<&'static str> {
        dispatch!(self, c => c.fault())
    }
}

/// The context a registered kind builds its controller in.
pub fn context(s: &LoadedScenario) -> BuildContext<'_> {
    BuildContext {
        model: &s.model,
        model_motors: s.model_motors.as_ref().or(s.scenario.motors.as_ref()),
        control_period: s.scenario.simulation.control_period,
        seed: s.scenario.simulation.seed,
        base_dir: &s.base_dir,
    }
}

/// Builds the controller of a scenario entry (reading its weight or command file, if any; a
/// registered kind through the scenario's registry).
pub fn controller(s: &LoadedScenario, spec: &ControllerSpec) -> Result<AnyController, InputError> {
    let b = match spec {
        ControllerSpec::Builtin(b) => b,
        ControllerSpec::Custom(c) => {
            // Registered kinds come only from the file's own list (the default set is built in).
            let index = s.scenario.controllers.iter().position(|x| x == spec).unwrap_or(0);
            let built = s.registry.build(&c.kind, &c.params, &context(s)).map_err(|e| {
                InputError::one(&s.origin, InputIssue { key: format!("controller[{index}].params"), value: None, expected: e, line: None })
            })?;
            let n = built.signals().len();
            if n > wmr_core::control::MAX_SIGNALS {
                return Err(InputError::one(
                    &s.origin,
                    InputIssue::new(
                        format!("controller[{index}].kind"),
                        format!("\"{}\"", c.kind),
                        format!("a controller with at most {} signals (it lists {n})", wmr_core::control::MAX_SIGNALS),
                    ),
                ));
            }
            return Ok(AnyController::Custom(built));
        }
    };
    Ok(match b {
        BuiltinSpec::KinematicPd { kinematic, gains, .. } => AnyController::KinematicPd(KinematicPd::new(*kinematic, *gains, s.model)),
        BuiltinSpec::ComputedTorque { kinematic, gains, .. } => {
            AnyController::ComputedTorque(ComputedTorque::new(*kinematic, *gains, s.model))
        }
        BuiltinSpec::Nn { kinematic, gains, network, tuning, .. } => {
            let w = match &network.weights {
                // The literal must have been replaced by a weight file before the build.
                Some(_) if network.wants_trained() => {
                    let index = s.scenario.controllers.iter().position(|x| x == spec).unwrap_or(0);
                    return Err(InputError::one(
                        &s.origin,
                        InputIssue::new(
                            format!("controller[{index}].network.weights"),
                            "\"trained\"",
                            "a weight file: \"trained\" is resolved to the offline weights by `wmr run`, `wmr sweep` and `wmr compare` \
                             (wmr_sim::study::resolve_trained) before the controller is built; a file named `trained` is given as `./trained`",
                        ),
                    ));
                }
                Some(p) => {
                    let path = s.resolve(p);
                    let w = crate::weights::load(&path)?;
                    if w.hidden != network.hidden {
                        return Err(InputError::one(
                            path.display().to_string(),
                            InputIssue::new(
                                "hidden",
                                w.hidden,
                                format!("the width the scenario asks for (network.hidden = {})", network.hidden),
                            ),
                        ));
                    }
                    w
                }
                None => NnWeights::random(network.hidden, network.init_scale, network.seed.unwrap_or(s.scenario.simulation.seed)),
            };
            let nn = NnController::new(*kinematic, *gains, s.model, w);
            match tuning {
                None => AnyController::Nn(Box::new(nn)),
                // The NN whose kinematic gains adapt (checked in the box by the validation).
                Some(t) => AnyController::Custom(Box::new(
                    wmr_core::control::gain_tuning::NnGainTuned::new(nn, **t, Default::default(), s.model).map_err(|e| {
                        let index = s.scenario.controllers.iter().position(|x| x == spec).unwrap_or(0);
                        InputError::one(&s.origin, InputIssue::new(format!("controller[{index}].tuning"), "", e))
                    })?,
                )),
            }
        }
        BuiltinSpec::OpenLoop { path, input, .. } => {
            let channel = match input {
                OpenLoopInput::Torque => Channel::Torque,
                OpenLoopInput::Voltage => Channel::Voltage,
            };
            AnyController::OpenLoop(OpenLoop::from_csv_path(&s.resolve(path), channel)?)
        }
    })
}

/// The observer of an entry's runs: V₁ with the `K_y` of the controller's kinematic law.
pub fn observer(s: &LoadedScenario, spec: &ControllerSpec) -> LyapunovObserver {
    LyapunovObserver::new(spec.lyapunov_ky(&s.registry))
}

impl AnyController {
    /// [`crate::run::simulate`] with the controller's own type: the kind is dispatched once
    /// per run, not once per tick, and each kind gets its own instantiation of the loop, into
    /// which its `step` is inlined (the same trajectory, bit for bit, as simulating the enum).
    pub fn simulate<S, E>(&mut self, setup: &Setup, observer: LyapunovObserver, sink: S) -> Result<crate::run::RunSummary, E>
    where
        S: FnMut(&crate::log::LogRow) -> Result<(), E>,
    {
        dispatch!(self, c => crate::run::simulate(setup, c, observer, sink))
    }

    /// [`crate::run::simulate_unlogged`] with the controller's own type (see
    /// [`simulate`](Self::simulate)).
    pub fn simulate_unlogged(&mut self, setup: &Setup) -> crate::run::RunSummary {
        dispatch!(self, c => crate::run::simulate_unlogged(setup, c))
    }
}
