//! The `adaptive_ct` controller kind (being written).

/// Registers the kind.
pub(super) fn register(_: &mut crate::registry::Registry) {}
