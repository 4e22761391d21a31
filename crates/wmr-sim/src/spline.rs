//! TEMP stand-in
#![allow(missing_docs)]
use wmr_core::reference::{RefPoint, Reference};
#[derive(Clone, Debug)]
pub struct WaypointSpline;
#[derive(Debug, thiserror::Error)]
#[error("spline not available yet")]
pub struct SplineError;
impl WaypointSpline {
    pub fn new(_t: &[f64], _x: &[f64], _y: &[f64]) -> Result<Self, SplineError> {
        Err(SplineError)
    }
}
impl Reference for WaypointSpline {
    fn eval(&self, _t: f64) -> RefPoint {
        RefPoint::default()
    }
}
