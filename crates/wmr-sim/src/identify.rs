//! Least-squares identification of the dynamic parameters of the robot (skeleton; filled in by
//! the identification work): `fit` from logged runs to an [`Identification`].

use crate::log::LogRow;
use wmr_core::params::RobotParams;

/// One identified parameter.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Estimate {
    /// Name as in scenario files where there is one (`platform_mass`, `friction.viscous`, …)
    /// or a derived name (`m`, `I`, `m_c_d`, `friction.viscous_right`, …).
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Point estimate.
    pub value: f64,
    /// Standard error.
    pub std_error: f64,
    /// 95 % confidence interval.
    pub ci95: [f64; 2],
}

/// The result of [`fit`].
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Identification {
    /// The identified model: the geometry and the wheels' masses and inertias of the given
    /// `geometry`, the fitted platform mass, inertia, centre-of-mass offset and friction.
    pub model: RobotParams,
    /// Every estimate with its interval.
    pub estimates: Vec<Estimate>,
    /// Samples used.
    pub samples: usize,
    /// Fit quality: residual RMS of the two wheel-torque equations (right, left), N·m.
    pub rmse: [f64; 2],
    /// Fraction of the torques' variance explained (right, left).
    pub r_squared: [f64; 2],
    /// Condition number of the regressor.
    pub condition_number: f64,
    /// Caveats (poor excitation, interval method, …).
    pub warnings: Vec<String>,
}

/// Why identification failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IdentifyError {
    /// Not implemented yet (skeleton).
    #[error("identification is not implemented yet")]
    NotImplemented,
}

/// Fits the dynamic parameters to logged runs (each a slice of consecutive ticks).
pub fn fit(_runs: &[&[LogRow]], _geometry: &RobotParams) -> Result<Identification, IdentifyError> {
    Err(IdentifyError::NotImplemented)
}
