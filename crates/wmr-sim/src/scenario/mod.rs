//! Scenario files (TOML): the true robot, what the controllers believe, the reference, the
//! controllers to run side by side, disturbances, and the simulation settings.
//!
//! Every key, its unit and its default is documented in `docs/scenarios.md`. Parsing uses
//! `deny_unknown_fields` everywhere so a typo is an error, not a silently ignored key; defaults
//! are filled in; then [`LoadedScenario::validate`] checks every value and reports all problems at
//! once, each with file, key, value and expectation.
//!
//! The parts: the typed form of a file (`types`) and the words its messages use for each key
//! (`words`); loading text, files and tables (`load`) and building in code (`builder`);
//! validation (`validate`) and the unit-slip warnings (`lint`); the built-in scenarios
//! (`builtin`).

mod builder;
mod builtin;
mod lint;
mod load;
mod types;
mod validate;
mod words;

pub use crate::reference_spec::ReferenceSpec;
pub use builder::ScenarioBuilder;
pub use builtin::{builtin, builtin_with, load_any, load_any_with, BUILTIN, STUDY};
pub use lint::{COM_OFFSET_MAX, HALF_TRACK_RANGE, WHEEL_RADIUS_RANGE};
pub(crate) use load::merge;
pub use load::{check_table, check_table_with, from_scenario, from_table, load, load_with, parse, parse_with, LoadedScenario};
pub use types::{
    BuiltinSpec, ControllerSpec, CustomSpec, InitialSpec, IntegratorKind, MetricsSpec, NnInit, OpenLoopInput, Scenario, SimulationSpec,
};
pub use validate::{MAX_SUBSTEPS, MAX_TICKS};
pub use wmr_core::control::computed_torque::CtGains;
pub use words::{is_scenario_key, scenario_words, SCENARIO_WORDS};
