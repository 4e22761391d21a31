//! The library kinds are registered in the built-in registry.
use crate::common;

#[test]
fn library_kinds_are_builtin() {
    let r = wmr_sim::registry::Registry::builtin();
    for k in wmr_sim::kinds::LIBRARY_KINDS {
        assert!(r.contains(k), "{k} is not registered");
    }
    assert!(common::builtin_text("line").contains("line"));
}
