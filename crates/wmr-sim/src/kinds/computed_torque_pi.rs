//! The `computed_torque_pi` controller kind (being written).

/// Registers the kind.
pub(super) fn register(_: &mut crate::registry::Registry) {}
