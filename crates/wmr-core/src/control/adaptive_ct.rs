//! Adaptive backstepping computed torque (Fukao, Nakagawa & Adachi 2000).
//!
//! (Being written.)
