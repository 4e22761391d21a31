//! wmr-sim's integration tests, one binary (one link, shared monomorphisations): one module per
//! topic. `tests/fuzz.rs` (the fuzz harness) and `tests/no_alloc.rs` (a counting global allocator)
//! stay binaries of their own.

mod command_checks;
mod common;
mod controllers;
mod disturbances;
mod firmware;
mod identify;
mod identify_coverage;
mod io_safety;
mod issue26_logs;
mod issue27_failures;
mod kind_adaptive_ct;
mod kind_computed_torque_pi;
mod kind_feedback_linearization;
mod kind_gain_tuning;
mod kind_mpc;
mod kind_ramsete;
mod kind_sliding_mode;
mod kind_smoke;
mod mpc_solvers;
mod physics;
mod regressions;
mod study;
mod study_population;
mod sweep;
mod time_ticks;

/// A scratch folder under Cargo's target/tmp for one test, removed when the test passes (kept,
/// for a look, when it panics). Dereferences to its path.
pub struct TestDir(std::path::PathBuf);

impl TestDir {
    /// A fresh, empty folder named `name` (plus the process id).
    pub fn new(name: &str) -> Self {
        let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        TestDir(d)
    }
}

impl std::ops::Deref for TestDir {
    type Target = std::path::Path;
    fn deref(&self) -> &std::path::Path {
        &self.0
    }
}

impl AsRef<std::path::Path> for TestDir {
    fn as_ref(&self) -> &std::path::Path {
        &self.0
    }
}

impl Drop for TestDir {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}
