//! Backstepping computed torque with integral action on the velocity error.
//!
//! (Being written.)
