//! Sliding-mode tracking with a boundary layer (Yang & Kim 1999).
//!
//! (Being written.)
