//! Closed-loop tests of the `ramsete` kind on the exact model (built-in scenarios).

use crate::common;

use common::{rms_after, run_builtin, signal};

const ENTRY: &str = "[[controller]]\nkind = \"ramsete\"\n";

fn check(name: &str, duration: f64) -> f64 {
    let rec = run_builtin(name, "", ENTRY);
    assert_eq!(rec.status.label(), "completed", "{name}: {}", rec.status);
    let rms = rec.metrics.pos_rms_after_transient_m.expect("metric");
    // The metric is the RMS after 20 % of the run: the same as rms_after(0.2 T).
    let own = rms_after(&rec, 0.2 * duration);
    assert!((rms - own).abs() < 1e-3 * own.max(1e-9) + 1e-12, "{name}: metric {rms} vs {own}");
    println!("ramsete {name}: pos RMS after transient {rms:.3e} m");
    // The velocity command is logged, and its Lyapunov function ends far below where it started.
    let v = signal(&rec, "ramsete_lyapunov_rad2");
    assert!(v.last().unwrap() < &(1e-3 * v[0]), "{name}: V {} -> {}", v[0], v.last().unwrap());
    assert!(rec.rows.iter().all(|r| r.v_c[0].is_finite() && r.v_c[1].is_finite()));
    rms
}

#[test]
fn line_tracks_within_a_centimetre() {
    assert!(check("line", 20.0) < 0.01);
}

#[test]
fn circle_tracks_within_a_centimetre() {
    assert!(check("circle", 30.0) < 0.01);
}

#[test]
fn figure_eight_tracks_within_a_centimetre() {
    assert!(check("figure_eight", 40.0) < 0.01);
}

#[test]
fn bad_gains_are_reported_with_their_keys() {
    let text = format!("{}\n[[controller]]\nkind = \"ramsete\"\n[controller.params]\nb = -1.0\nzeta = 0.0\n", common::builtin_text("line"));
    let err = wmr_sim::scenario::parse(&text, "t.toml", ".".into()).unwrap_err().to_string();
    assert!(err.contains("params.b") && err.contains("params.zeta"), "{err}");
}
