//! The RAMSETE nonlinear unicycle tracking law (as in WPILib).
//!
//! (Being written.)
