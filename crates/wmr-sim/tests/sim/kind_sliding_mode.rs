//! Closed-loop tests of `kind = "sliding_mode"` on the built-in scenarios.
use crate::common;

use wmr_sim::runner::RunRecord;

const ENTRY: &str = "[[controller]]\nkind = \"sliding_mode\"\n";

/// Exact model, offset starts: after the transient (20 % of the run) the RMS position error
/// is below 1 cm (it is in fact far smaller: the surfaces obey the reaching law exactly).
#[test]
fn converges_on_line_circle_figure_eight() {
    for name in ["line", "circle", "figure_eight"] {
        let rec = common::run_builtin(name, "", ENTRY);
        let rms = rec.metrics.pos_rms_after_transient_m.expect("RMS after the transient");
        let peak = rec.rows.iter().map(|r| r.torque_cmd[0].abs().max(r.torque_cmd[1].abs())).fold(0.0, f64::max);
        println!("{name}: RMS after transient {rms:.3e} m, peak |τ| {peak:.1} N·m");
        assert!(rms < 1e-2, "{name}: RMS after transient {rms} m");
        // Both surfaces end inside their boundary layers.
        let n = rec.rows.len();
        for s in ["smc_sat1_1", "smc_sat2_1"] {
            let v = common::signal(&rec, s);
            assert!(v[n / 2..].iter().all(|x| x.abs() < 1.0), "{name}: {s} saturated after half the run");
        }
    }
}

/// Reversals of the commanded torque's direction of change (`Δτ_k Δτ_{k−1} < 0` with
/// `|Δτ| > 1e-6 N·m`) per tick, on either wheel, for `t ≥ t0`: a smooth torque reverses a
/// few times per period of the reference; a chattering one at almost every tick.
fn reversal_rate(rec: &RunRecord, t0: f64) -> f64 {
    let rows: Vec<_> = rec.rows.iter().filter(|r| r.t >= t0).collect();
    let mut reversals = 0usize;
    for w in rows.windows(3) {
        for i in 0..2 {
            let d1 = w[1].torque_cmd[i] - w[0].torque_cmd[i];
            let d2 = w[2].torque_cmd[i] - w[1].torque_cmd[i];
            if d1 * d2 < 0.0 && d1.abs() > 1e-6 && d2.abs() > 1e-6 {
                reversals += 1;
            }
        }
    }
    reversals as f64 / (2 * rows.len()) as f64
}

/// No chattering at 1 kHz with the default boundary layer, once on the surface: the
/// commanded torque is smooth. The same check with a layer 10⁷ times thinner (`sat` → `sgn`)
/// finds the torque switching at most ticks — the check can fail.
#[test]
fn boundary_layer_prevents_chattering() {
    for name in ["line", "figure_eight"] {
        let smooth = common::run_builtin(name, "", ENTRY);
        let t0 = smooth.rows.last().unwrap().t * 0.2;
        let rate = reversal_rate(&smooth, t0);
        let thin = common::run_builtin(name, "", &format!("{ENTRY}[controller.params]\nphi = [2e-9, 4e-9]\n"));
        let rate_thin = reversal_rate(&thin, t0);
        println!("{name}: torque reversals per tick after the transient: φ default {rate:.2e}, φ → 0 {rate_thin:.2e}");
        assert!(rate < 1e-3, "{name}: chattering with the default layer: {rate}");
        assert!(rate_thin > 0.2, "{name}: the thin layer should chatter: {rate_thin}");
    }
}

/// Unknown keys and bad values are reported with their key.
#[test]
fn bad_parameters_are_reported() {
    let text = format!("{}\n{ENTRY}[controller.params]\nphi = [0.0, 0.1]\n", common::builtin_text("line"));
    let err = wmr_sim::scenario::parse(&text, "t.toml", ".".into()).unwrap_err().to_string();
    assert!(err.contains("controller[0].params.phi[0]"), "{err}");
    let text = format!("{}\n{ENTRY}[controller.params]\nlambda = 1.0\n", common::builtin_text("line"));
    assert!(wmr_sim::scenario::parse(&text, "t.toml", ".".into()).is_err());
}
