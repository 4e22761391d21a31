//! TEMP stand-in
#![allow(missing_docs)]
use std::path::Path;
pub struct SampledReference;
impl SampledReference {
    pub fn from_csv_path(_p: &Path) -> Result<Self, crate::spline::SplineError> {
        Err(crate::spline::SplineError)
    }
    pub fn into_spline(self) -> crate::spline::WaypointSpline {
        crate::spline::WaypointSpline
    }
}
pub fn to_input_error(p: &Path, e: crate::spline::SplineError) -> crate::error::InputError {
    crate::error::InputError::one(p.display().to_string(), crate::error::InputIssue::new("", "", e.to_string()))
}
