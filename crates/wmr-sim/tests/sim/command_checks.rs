//! The run loop's checks of every controller's command (issue 26, item 15), for any
//! implementation of `Controller` (a Rust one here): a non-finite command ends the run at its
//! tick with a cause that names the command, and a command the robot's actuators cannot take
//! (motor voltages without `[motors]`) is a fault, not silently something else.

use wmr_core::control::{Command, ControlInput, Controller};
use wmr_core::nalgebra::Vector2;
use wmr_sim::run::{simulate, simulate_unlogged, LyapunovObserver, RunStatus, RunSummary};

/// Commands `early` before t = 0.5 s and `late` from then on.
struct Scripted {
    early: Command,
    late: Command,
}

impl Controller for Scripted {
    fn step(&mut self, input: &ControlInput) -> Command {
        if input.t >= 0.5 {
            self.late
        } else {
            self.early
        }
    }
    fn reset(&mut self) {}
}

/// Built-in scenario `name` run for 1 s with `Scripted { early, late }`: the summary (the same
/// logged and unlogged) and the number of logged rows.
fn run(name: &str, early: Command, late: Command) -> (RunSummary, usize) {
    let mut s = wmr_sim::scenario::builtin(name).unwrap().unwrap();
    s.scenario.simulation.duration = 1.0;
    let setup = wmr_sim::build::setup(&s).unwrap();
    let mut rows = 0;
    let logged = simulate(&setup, &mut Scripted { early, late }, LyapunovObserver::none(), |_| {
        rows += 1;
        Ok::<(), ()>(())
    })
    .unwrap();
    // Compared as text: a NaN state is not equal to itself.
    let unlogged = simulate_unlogged(&setup, &mut Scripted { early, late });
    assert_eq!(format!("{unlogged:?}"), format!("{logged:?}"), "{name}: the unlogged run differs");
    (logged, rows)
}

fn diverged(s: &RunSummary) -> (f64, String, &[f64; 7]) {
    match &s.status {
        RunStatus::Diverged { t, cause, state } => (*t, cause.to_string(), state),
        other => panic!("expected a diverged run, got {other}"),
    }
}

/// A controller that returned NaN torques used to be reported a tick later as "state x is not
/// finite" (the plant integrated the NaN); voltages and velocities likewise. The run now stops
/// at the tick of the command, unlogged, with the command's kind, value and unit.
#[test]
fn issue26_item15_a_non_finite_command_from_a_rust_controller_is_named() {
    let zero = Vector2::zeros();
    let cases = [
        (
            "line",
            Command::Torque(zero),
            Command::Torque(Vector2::new(f64::NAN, 0.0)),
            "controller command torque [NaN, 0] N·m is not finite",
        ),
        (
            "line",
            Command::Velocity(Vector2::new(0.5, 0.0)),
            Command::Velocity(Vector2::new(0.5, f64::INFINITY)),
            "controller command velocity [0.5, inf] (m/s, rad/s) is not finite",
        ),
        (
            "motors",
            Command::Voltage(zero),
            Command::Voltage(Vector2::new(2.0, f64::NEG_INFINITY)),
            "controller command voltage [2, -inf] V is not finite",
        ),
    ];
    for (name, early, late, cause) in cases {
        let (summary, rows) = run(name, early, late);
        let (t, got, state) = diverged(&summary);
        assert_eq!(got, cause, "{name}");
        assert!((t - 0.5).abs() < 1e-12, "{name}: stopped at t = {t}");
        assert_eq!(rows, 500, "{name}: rows t = 0 … 0.499 s, the faulted tick unlogged");
        assert!(state.iter().all(|x| x.is_finite()), "{name}: the plant never integrated the command: {state:?}");
    }
}

/// `Command::Voltage` on a robot without motors used to be applied as wheel torques (1 V as
/// 1 N·m) and the run completed. Every (command, actuator) pair is now explicit: torques and
/// velocities run on both, voltages on motors only; on ideal actuators they stop the run at
/// t = 0.
#[test]
fn issue26_item15_a_voltage_command_without_motors_is_a_fault() {
    let volts = Command::Voltage(Vector2::new(1.0, 1.0));
    let (summary, rows) = run("line", volts, volts);
    let (t, cause, _) = diverged(&summary);
    assert_eq!((t, rows), (0.0, 0));
    assert!(cause.starts_with("controller commanded motor voltages [1, 1] V, but the robot has no [motors]: "), "{cause}");
    let fine = [Command::Torque(Vector2::new(0.1, 0.1)), Command::Velocity(Vector2::new(0.2, 0.0))];
    for (name, c) in [("line", fine[0]), ("line", fine[1]), ("motors", fine[0]), ("motors", fine[1]), ("motors", volts)] {
        let (summary, rows) = run(name, c, c);
        assert_eq!(summary.status, RunStatus::Completed, "{name} {c:?}");
        assert_eq!(rows, 1001);
    }
}
