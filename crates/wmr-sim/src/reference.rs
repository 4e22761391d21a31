//! The references a run can follow, dispatched statically ([`crate::build::reference`] builds
//! one from a scenario's `[reference]` section).

use wmr_core::reference::{Circle, FigureEight, Line, PreparedLine, RefPoint, Reference};

/// Each reference type is an [`AnyReference`] (for [`crate::setup::SetupBuilder::reference`]).
macro_rules! any_reference_from {
    ($($t:ty => $v:ident),* $(,)?) => {
        $(impl From<$t> for AnyReference {
            fn from(r: $t) -> Self {
                AnyReference::$v(r.into())
            }
        })*
    };
}

any_reference_from!(
    Line => Line,
    PreparedLine => Line,
    Circle => Circle,
    FigureEight => FigureEight,
    crate::spline::WaypointSpline => Spline,
    crate::sampled::SampledReference => Sampled,
);

/// Any reference a scenario can name, dispatched statically (no virtual call per tick).
#[derive(Clone, Debug)]
#[non_exhaustive]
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
