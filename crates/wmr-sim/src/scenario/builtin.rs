//! The built-in scenarios embedded in the binary ([`BUILTIN`], [`STUDY`]), their lookup by name,
//! and loading a command-line argument that is a file path or a built-in name ([`load_any`]).

use super::{load_with, parse_with, LoadedScenario};
use crate::error::InputError;
use crate::registry::Registry;
use std::path::PathBuf;

/// Built-in scenarios, embedded in the binary: `(name, TOML text)`.
pub const BUILTIN: &[(&str, &str)] = &[
    ("line", include_str!("../../scenarios/line.toml")),
    ("circle", include_str!("../../scenarios/circle.toml")),
    ("figure_eight", include_str!("../../scenarios/figure_eight.toml")),
    ("motors", include_str!("../../scenarios/motors.toml")),
    ("waypoints", include_str!("../../scenarios/waypoints.toml")),
    ("study_line", include_str!("../../scenarios/study_line.toml")),
    ("study_eight", include_str!("../../scenarios/study_eight.toml")),
    ("study_disturbed", include_str!("../../scenarios/study_disturbed.toml")),
    ("study_trajectories", include_str!("../../scenarios/study_trajectories.toml")),
];

/// The built-in scenarios of the seed study (`wmr compare` with no arguments).
pub const STUDY: [&str; 3] = ["study_line", "study_eight", "study_disturbed"];

/// Loads a built-in scenario by name.
pub fn builtin(name: &str) -> Option<Result<LoadedScenario, InputError>> {
    builtin_with(name, &Registry::builtin())
}

/// Loads a built-in scenario by name, its controllers built with `registry`'s kinds.
pub fn builtin_with(name: &str, registry: &Registry) -> Option<Result<LoadedScenario, InputError>> {
    BUILTIN.iter().find(|(n, _)| *n == name).map(|(n, text)| parse_with(text, &format!("builtin:{n}"), PathBuf::from("."), registry))
}

/// Loads a scenario given on the command line: an existing file path, or a built-in name.
pub fn load_any(arg: &str) -> Result<LoadedScenario, InputError> {
    load_any_with(arg, &Registry::builtin())
}

/// [`load_any`] with the registry's controller kinds.
pub fn load_any_with(arg: &str, registry: &Registry) -> Result<LoadedScenario, InputError> {
    crate::error::file_or_builtin(
        arg,
        BUILTIN,
        "scenario",
        |p| load_with(p, registry),
        |text, origin| parse_with(text, origin, PathBuf::from("."), registry),
    )
}
