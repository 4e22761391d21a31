//! The reference of a scenario, built from its `[reference]` section.

use crate::error::{InputError, InputIssue};
use crate::scenario::{LoadedScenario, ReferenceSpec};
use wmr_core::reference::{Circle, FigureEight, Line, PreparedLine, RefPoint, Reference};

/// Any reference a scenario can name, dispatched statically (no virtual call per tick).
#[derive(Clone, Debug)]
pub enum AnyReference {
    /// Straight line (its heading's sine and cosine computed once).
    Line(PreparedLine),
    /// Circle.
    Circle(Circle),
    /// Figure-eight.
    FigureEight(FigureEight),
    /// Waypoints through a C² spline.
    Spline(crate::spline::WaypointSpline),
    /// Sampled CSV poses through a C² spline.
    Sampled(crate::sampled::SampledReference),
}

impl Reference for AnyReference {
    // Always inlined into the run loop: as a call, its result came back through memory and
    // the loop stalled reading it (store-to-load forwarding of a 16-byte load from 8-byte
    // stores).
    #[inline(always)]
    fn eval(&self, t: f64) -> RefPoint {
        match self {
            AnyReference::Line(r) => r.eval(t),
            AnyReference::Circle(r) => r.eval(t),
            AnyReference::FigureEight(r) => r.eval(t),
            AnyReference::Spline(r) => r.eval(t),
            AnyReference::Sampled(r) => r.eval(t),
        }
    }
}

/// The C² spline through `[t, x, y]` waypoints.
pub fn waypoint_spline(points: &[[f64; 3]]) -> Result<crate::spline::WaypointSpline, crate::spline::SplineError> {
    let t: Vec<f64> = points.iter().map(|p| p[0]).collect();
    let x: Vec<f64> = points.iter().map(|p| p[1]).collect();
    let y: Vec<f64> = points.iter().map(|p| p[2]).collect();
    crate::spline::WaypointSpline::new(&t, &x, &y)
}

/// Builds the scenario's reference (reading its CSV, if any).
pub fn build(s: &LoadedScenario) -> Result<AnyReference, InputError> {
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
        ReferenceSpec::Csv { path } => {
            let full = s.resolve(path);
            AnyReference::Sampled(crate::sampled::SampledReference::from_csv_path(&full).map_err(|e| InputError::Data(e.to_string()))?)
        }
    })
}
