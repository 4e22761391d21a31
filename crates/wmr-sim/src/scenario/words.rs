//! Words for every scenario key: what the messages say is expected at each key
//! ([`SCENARIO_WORDS`], looked up by [`scenario_words`]), and whether a key belongs to the schema
//! ([`is_scenario_key`]).

/// Words for the value expected at a scenario key (see [`Words`](crate::diag::Words); `model.*`
/// keys take those of `robot.*`, `model.motors.*` those of `motors.*`). Units as in
/// `docs/scenarios.md`.
pub fn scenario_words(key: &str) -> Option<&'static str> {
    let mapped;
    let key = if key == "model" || key == "model.motors" {
        key
    } else if let Some(rest) = key.strip_prefix("model.motors.") {
        mapped = format!("motors.{rest}");
        &mapped
    } else if let Some(rest) = key.strip_prefix("model.") {
        mapped = format!("robot.{rest}");
        &mapped
    } else {
        key
    };
    SCENARIO_WORDS.iter().find(|(k, _)| *k == key).map(|(_, w)| *w)
}

/// Whether `key` (as in an issue: `controller[1].gains.k4[0]`) is a key of the scenario
/// schema, whatever the entries' kinds, or an element of a list-valued key; any key under a
/// controller's `params` counts (the registered kind checks them).
pub fn is_scenario_key(key: &str) -> bool {
    let mut k = crate::diag::star(key);
    // A registered controller kind's parameters are its own schema (checked by the kind).
    if k.starts_with("controller[*].params.") || k.starts_with("controller[*].params[") {
        return true;
    }
    loop {
        if k.is_empty() {
            return false;
        }
        let known = |k: &str| {
            scenario_words(k).is_some()
                || SCENARIO_WORDS.iter().any(|(p, _)| {
                    let p = crate::diag::star(p);
                    p == k || (p.starts_with(k) && p[k.len()..].starts_with(['.', '[']))
                })
        };
        if known(&k) {
            return true;
        }
        match k.strip_suffix("[*]") {
            Some(rest) => k = rest.to_string(),
            None => return false,
        }
    }
}

/// Words for every scenario key (patterns: `[kind]` names the entry's kind, `[*]` any).
pub const SCENARIO_WORDS: &[(&str, &str)] = &[
    ("name", "a string (the scenario's name)"),
    ("description", "a string"),
    ("simulation", "a table ([simulation])"),
    ("simulation.duration", "a number of seconds [s]"),
    ("simulation.plant_step", "a number of seconds [s]"),
    ("simulation.control_period", "a number of seconds [s]"),
    ("simulation.log_every", "a whole number of control ticks >= 1"),
    ("simulation.torque_limit", "a number [N·m]"),
    ("simulation.max_speed", "a number [m/s]"),
    ("simulation.max_yaw_rate", "a number [rad/s]"),
    ("simulation.seed", "a whole number >= 0"),
    ("simulation.integrator", "\"rk4\" or \"dormand_prince\""),
    ("simulation.rtol", "a number (relative tolerance)"),
    ("simulation.atol", "a number (absolute tolerance)"),
    ("simulation.velocity_loop", "a table of wheel-speed PD gains (kp, kd)"),
    ("simulation.velocity_loop.kp", "a number [N·m·s/rad]"),
    ("simulation.velocity_loop.kd", "a number [N·m·s²/rad]"),
    ("robot", "a table of robot parameters ([robot])"),
    ("robot.platform_mass", "a number [kg]"),
    ("robot.wheel_mass", "a number [kg]"),
    ("robot.platform_inertia", "a number [kg·m²]"),
    ("robot.wheel_spin_inertia", "a number [kg·m²]"),
    ("robot.wheel_yaw_inertia", "a number [kg·m²]"),
    ("robot.com_offset", "a number [m]"),
    ("robot.half_track", "a number [m]"),
    ("robot.wheel_radius", "a number [m]"),
    ("robot.friction", "a table of friction coefficients"),
    ("robot.friction.viscous", "a number [N·m·s/rad]"),
    ("robot.friction.coulomb", "a number [N·m]"),
    ("robot.friction.smoothing", "a number [rad/s]"),
    ("motors", "a table of DC-motor parameters ([motors])"),
    ("motors.resistance", "a number [Ω]"),
    ("motors.inductance", "a number [H]"),
    ("motors.torque_constant", "a number [N·m/A]"),
    ("motors.back_emf_constant", "a number [V·s/rad]"),
    ("motors.gear_ratio", "a number (dimensionless)"),
    ("motors.efficiency", "a number in (0, 1]"),
    ("motors.voltage_limit", "a number [V]"),
    ("model", "a table of [robot] keys the controllers believe otherwise"),
    ("model.motors", "a table of [motors] keys the controllers believe otherwise"),
    ("initial", "a table ([initial])"),
    ("initial.pose", "a list of three numbers [m, m, rad]"),
    ("initial.velocity", "a list of two numbers [m/s, rad/s]"),
    ("reference", "a table ([reference]) with a `kind`"),
    ("reference.kind", "one of \"line\", \"circle\", \"figure_eight\", \"waypoints\", \"csv\""),
    ("reference.start", "a list of two numbers [m, m]"),
    ("reference.heading", "a number [rad]"),
    ("reference.speed", "a number [m/s]"),
    ("reference.centre", "a list of two numbers [m, m]"),
    ("reference.radius", "a number [m]"),
    ("reference.start_angle", "a number [rad]"),
    ("reference.clockwise", "true or false"),
    ("reference.amplitude", "a number [m]"),
    ("reference.frequency", "a number [rad/s]"),
    ("reference.points", "a list of waypoints [[t, x, y], …] in [s, m, m]"),
    ("reference.points[*]", "a list of three numbers [s, m, m]"),
    ("reference.path", "a CSV file path (a string)"),
    ("controller", "an array of [[controller]] tables"),
    ("controller[*]", "a [[controller]] table with a `kind`"),
    ("controller[*].kind", "one of \"kinematic_pd\", \"computed_torque\", \"nn\", \"open_loop\""),
    ("controller[*].name", "a string (the run's name)"),
    ("controller[*].params", "a table of the registered controller kind's parameters"),
    ("controller[*].kinematic", "a table of kinematic-law gains"),
    ("controller[*].kinematic.kx", "a number [1/s]"),
    ("controller[*].kinematic.ky", "a number [1/m²]"),
    ("controller[*].kinematic.ktheta", "a number [1/m]"),
    ("controller[*].gains", "a table of the controller's gains"),
    ("controller[kinematic_pd].gains.kp", "a number [N·m·s/rad]"),
    ("controller[kinematic_pd].gains.kd", "a number [N·m·s²/rad]"),
    ("controller[computed_torque].gains.k4", "a list of two numbers [1/s, 1/s]"),
    ("controller[nn].gains.kv", "a list of two numbers [N·s/m, N·m·s/rad]"),
    ("controller[nn].gains.f", "a number (learning rate of Ŵ)"),
    ("controller[nn].gains.g", "a number (learning rate of V̂)"),
    ("controller[nn].gains.kappa", "a number (e-modification rate)"),
    ("controller[nn].gains.kz", "a number [N·s/m]"),
    ("controller[nn].gains.zb", "a number (bound on the ideal weights' norm)"),
    ("controller[nn].network", "a table of network settings"),
    ("controller[nn].network.hidden", "a whole number in 1..=64"),
    ("controller[nn].network.weights", "a weight-file path (a string)"),
    ("controller[nn].network.init_scale", "a number"),
    ("controller[nn].network.seed", "a whole number >= 0"),
    ("controller[nn].tuning", "a table of gain-tuning settings (docs/scenarios.md)"),
    ("controller[nn].tuning.k4", "a list of two numbers [1/s] (not used by the NN)"),
    ("controller[nn].tuning.k_min", "a list of five numbers (kx, ky, ktheta, k4 v, k4 ω)"),
    ("controller[nn].tuning.k_max", "a list of five numbers (kx, ky, ktheta, k4 v, k4 ω)"),
    ("controller[nn].tuning.rate", "a number [1/s]"),
    ("controller[nn].tuning.leak", "a number [1/s]"),
    ("controller[nn].tuning.horizon", "a number [s]"),
    ("controller[nn].tuning.tolerance", "a number [m]"),
    ("controller[open_loop].path", "a CSV file path (a string)"),
    ("controller[open_loop].input", "\"torque\" or \"voltage\""),
    ("disturbance", "an array of [[disturbance]] tables"),
    ("disturbance[*]", "a [[disturbance]] table with a `kind`"),
    (
        "disturbance[*].kind",
        "one of \"torque_step\", \"torque_pulse\", \"torque_sine\", \"torque_noise\", \"friction\", \"velocity_jump\", \
         \"pose_jump\", \"payload\", \"sensor_noise\", \"delay\"",
    ),
    ("disturbance[*].start", "a number of seconds [s]"),
    ("disturbance[*].end", "a number of seconds [s]"),
    ("disturbance[*].time", "a number of seconds [s]"),
    ("disturbance[*].amplitude", "a list of two numbers [N·m, N·m]"),
    ("disturbance[*].period", "a number of seconds [s]"),
    ("disturbance[*].width", "a number of seconds [s]"),
    ("disturbance[*].frequency", "a number [Hz]"),
    ("disturbance[*].phase", "a number [rad]"),
    ("disturbance[*].std", "a list of two numbers [N·m, N·m]"),
    ("disturbance[*].bandwidth", "a number [Hz]"),
    ("disturbance[*].seed", "a whole number >= 0"),
    ("disturbance[*].viscous", "a number [N·m·s/rad]"),
    ("disturbance[*].coulomb", "a number [N·m]"),
    ("disturbance[*].smoothing", "a number [rad/s]"),
    ("disturbance[velocity_jump].delta", "a list of two numbers [m/s, rad/s]"),
    ("disturbance[pose_jump].delta", "a list of three numbers [m, m, rad]"),
    ("disturbance[*].mass", "a number [kg]"),
    ("disturbance[*].offset", "a number [m]"),
    ("disturbance[*].inertia", "a number [kg·m²]"),
    ("disturbance[*].pose_std", "a list of three numbers [m, m, rad]"),
    ("disturbance[*].velocity_std", "a list of two numbers [m/s, rad/s]"),
    ("disturbance[*].ticks", "a whole number of control ticks in 1..=10000"),
    ("metrics", "a table ([metrics])"),
    ("metrics.settling_tolerance", "a number [m]"),
    ("metrics.transient", "a number of seconds [s]"),
    ("metrics.steady_state_window", "a number of seconds [s]"),
];
