//! Closed-loop tests of `kind = "dynamic_feedback_linearization"` on the built-in scenarios.
use crate::common;

const ENTRY: &str = "[[controller]]\nkind = \"dynamic_feedback_linearization\"\n";

/// Exact model, offset starts: the law is exact in theory, so after the transient (20 % of
/// the run) the RMS position error is below 1 mm.
#[test]
fn exact_on_line_circle_figure_eight() {
    for name in ["line", "circle", "figure_eight"] {
        let rec = common::run_builtin(name, "", ENTRY);
        let rms = rec.metrics.pos_rms_after_transient_m.expect("RMS after the transient");
        let last = rec.rows.last().unwrap();
        let final_err = (last.error[0].powi(2) + last.error[1].powi(2)).sqrt();
        let peak = rec.rows.iter().map(|r| r.torque_cmd[0].abs().max(r.torque_cmd[1].abs())).fold(0.0, f64::max);
        println!("{name}: RMS after transient {rms:.3e} m, final {final_err:.3e} m, peak |τ| {peak:.1} N·m");
        assert!(rms < 1e-3, "{name}: RMS after transient {rms} m");
        // The compensator has left its bound and tracks the reference speed.
        let xi = common::signal(&rec, "dfl_xi_mps");
        let bounded = common::signal(&rec, "dfl_bounded_1");
        let n = xi.len();
        assert!(bounded[n / 2..].iter().all(|&b| b == 0.0), "{name}: bound active after the transient");
        assert!(xi[n - 1] > 0.1, "{name}: ξ = {}", xi[n - 1]);
    }
}

/// The linearised input converges to the reference's acceleration `p̈_r` (the feedback terms
/// vanish): on the line, `p̈_r = 0`; on the circle of radius 2 m at 0.5 m/s, `|p̈_r| = v²/R`.
#[test]
fn linearised_input_tends_to_reference_acceleration() {
    let line = common::run_builtin("line", "", ENTRY);
    let (u1, u2) = (common::signal(&line, "dfl_u1_mps2"), common::signal(&line, "dfl_u2_mps2"));
    let n = u1.len();
    assert!(u1[n - 1].abs() < 1e-4 && u2[n - 1].abs() < 1e-4, "line: u = ({}, {})", u1[n - 1], u2[n - 1]);
    let circle = common::run_builtin("circle", "", ENTRY);
    let (u1, u2) = (common::signal(&circle, "dfl_u1_mps2"), common::signal(&circle, "dfl_u2_mps2"));
    let n = u1.len();
    let a = (u1[n - 1].powi(2) + u2[n - 1].powi(2)).sqrt();
    assert!((a - 0.5 * 0.5 / 2.0).abs() < 1e-4, "circle: |u| = {a}");
}

/// A compensator started at the singularity's bound (ξ₀ = xi_min, far below the reference
/// speed) still converges: the bound is a projection, not a fault.
#[test]
fn starts_at_the_bound_and_recovers() {
    let entry = format!("{ENTRY}[controller.params]\nxi0 = 0.05\n");
    let rec = common::run_builtin("line", "", &entry);
    let rms = rec.metrics.pos_rms_after_transient_m.expect("RMS after the transient");
    println!("line from xi0 = xi_min: RMS after transient {rms:.3e} m");
    assert!(rms < 1e-3, "RMS after transient {rms} m");
}

/// Unknown keys and bad values are reported with their key.
#[test]
fn bad_parameters_are_reported() {
    let text = format!("{}\n{ENTRY}[controller.params]\nkp = [4.0, -1.0]\n", common::builtin_text("line"));
    let err = wmr_sim::scenario::parse(&text, "t.toml", ".".into()).unwrap_err().to_string();
    assert!(err.contains("controller[0].params.kp[1]"), "{err}");
    let text = format!("{}\n{ENTRY}[controller.params]\nkq = 1.0\n", common::builtin_text("line"));
    assert!(wmr_sim::scenario::parse(&text, "t.toml", ".".into()).is_err());
}
