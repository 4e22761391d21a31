//! The `[reference]` section of a scenario file: its typed form ([`ReferenceSpec`]) and its
//! validation. The schema layer: what a file may say. The build layer turns it into the run's
//! [`crate::reference::AnyReference`] ([`crate::build::reference`]).

use crate::error::{check_finite_all, check_pos, InputIssue};
use serde::Serialize;
use std::path::{Path, PathBuf};

crate::diag::tagged_enum! {
/// `[reference]`: the trajectory to track (§6), selected by `kind`.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
#[non_exhaustive]
pub enum ReferenceSpec {
    /// A straight line at constant speed.
    Line {
        /// Position at t = 0, m. Default `[0, 0]`.
        #[serde(default)]
        start: [f64; 2],
        /// Direction, rad. Default 0.
        #[serde(default)]
        heading: f64,
        /// Speed, m/s. Default 0.5.
        #[serde(default = "default_speed")]
        speed: f64,
    },
    /// A circle at constant speed.
    Circle {
        /// Centre, m. Default `[0, 0]`.
        #[serde(default)]
        centre: [f64; 2],
        /// Radius, m. Default 2.
        #[serde(default = "default_radius")]
        radius: f64,
        /// Speed, m/s. Default 0.5.
        #[serde(default = "default_speed")]
        speed: f64,
        /// Polar angle of the start point about the centre, rad. Default −π/2 (start below the
        /// centre, heading +x when counter-clockwise).
        #[serde(default = "default_start_angle")]
        start_angle: f64,
        /// Direction of travel. Default false (counter-clockwise).
        #[serde(default)]
        clockwise: bool,
    },
    /// The figure-eight `x = c_x + A sin Ωt, y = c_y + (A/2) sin 2Ωt`.
    FigureEight {
        /// Centre, m. Default `[0, 0]`.
        #[serde(default)]
        centre: [f64; 2],
        /// Half-width A, m. Default 2.
        #[serde(default = "default_radius")]
        amplitude: f64,
        /// Ω, rad/s. Default 0.2.
        #[serde(default = "default_frequency")]
        frequency: f64,
    },
    /// Time-stamped waypoints `[[t s, x m, y m], …]` through a C² cubic spline.
    Waypoints {
        /// The waypoints, times strictly increasing.
        points: Vec<[f64; 3]>,
    },
    /// A CSV of sampled poses (`t,x,y[,theta]`), path relative to the scenario file.
    Csv {
        /// Path of the CSV file.
        path: PathBuf,
    },
}
}

fn default_speed() -> f64 {
    0.5
}
fn default_radius() -> f64 {
    2.0
}
fn default_frequency() -> f64 {
    0.2
}
fn default_start_angle() -> f64 {
    -core::f64::consts::FRAC_PI_2
}

impl Default for ReferenceSpec {
    fn default() -> Self {
        ReferenceSpec::Line { start: [0.0, 0.0], heading: 0.0, speed: default_speed() }
    }
}

impl ReferenceSpec {
    /// Reports every problem of the section (keys `reference.…`): finite positions and angles,
    /// positive sizes and speeds, waypoints that make a spline, a CSV file that exists
    /// (relative paths from `base_dir`, the scenario file's folder; its contents are checked
    /// when the build reads it).
    pub fn validate(&self, base_dir: &Path, issues: &mut Vec<InputIssue>) {
        match self {
            ReferenceSpec::Line { start, heading, speed } => {
                check_finite_all("reference.start", start, issues);
                check_finite_all("reference.heading", &[*heading], issues);
                check_pos("reference.speed".into(), *speed, issues);
            }
            ReferenceSpec::Circle { centre, radius, speed, start_angle, .. } => {
                check_finite_all("reference.centre", centre, issues);
                check_pos("reference.radius".into(), *radius, issues);
                check_pos("reference.speed".into(), *speed, issues);
                check_finite_all("reference.start_angle", &[*start_angle], issues);
            }
            ReferenceSpec::FigureEight { centre, amplitude, frequency } => {
                check_finite_all("reference.centre", centre, issues);
                check_pos("reference.amplitude".into(), *amplitude, issues);
                check_pos("reference.frequency".into(), *frequency, issues);
            }
            ReferenceSpec::Waypoints { points } => {
                if let Err(e) = crate::spline::waypoint_spline(points) {
                    issues.push(InputIssue { key: "reference.points".into(), value: None, expected: e.to_string(), line: None });
                }
            }
            ReferenceSpec::Csv { path } => {
                let full = if path.is_absolute() { path.clone() } else { base_dir.join(path) };
                if !full.is_file() {
                    issues.push(InputIssue::new(
                        "reference.path",
                        format!("\"{}\"", path.display()),
                        format!("an existing CSV file (looked for {})", full.display()),
                    ));
                }
            }
        }
    }
}
