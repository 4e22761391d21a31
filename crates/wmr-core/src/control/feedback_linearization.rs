//! Dynamic feedback linearisation of the unicycle (Oriolo, De Luca & Vendittelli 2002).
//!
//! (Being written.)
