//! Closed-loop tests of `kind = "nn_gain_tuning"` through scenario files.
use crate::common;

use common::{builtin_text, run_builtin, signal};
use wmr_sim::run::RunStatus;

const ENTRY: &str = "[[controller]]\nkind = \"nn_gain_tuning\"\n";
const GAINS: [&str; 5] = ["gt_kx_1ps", "gt_ky_1pm2", "gt_ktheta_1pm", "gt_k4v_1ps", "gt_k4w_1ps"];

/// Converges on every built-in scenario (their own robot, model, disturbances and motors): the
/// run completes; with an exact model the final error is below 10 µm and the RMS after the
/// transient below 5 mm (the line's 2.9 mm: the approach lowers k_y, so it converges more slowly
/// than fixed gains); with the study's model error both stay below 1 cm, and under
/// study_disturbed's disturbances below 6 cm (computed torque there: 5.4 cm). Every logged gain
/// stays in the default box.
#[test]
fn converges_on_every_builtin_scenario() {
    let (lo, hi) = ([0.5, 4.0, 2.0, 4.0, 4.0], [10.0, 100.0, 40.0, 50.0, 50.0]);
    for (name, _) in wmr_sim::scenario::BUILTIN {
        let rec = run_builtin(name, "", ENTRY);
        assert!(matches!(rec.status, RunStatus::Completed), "{name}: {:?}", rec.status);
        let rms = rec.metrics.pos_rms_after_transient_m.expect("covers the transient");
        let (bound, final_bound) = match *name {
            "study_disturbed" => (0.06, 0.06),
            n if n.starts_with("study_") => (0.01, 0.01),
            _ => (5e-3, 1e-5),
        };
        let last = rec.rows.last().expect("rows kept");
        let fin = last.error[0].hypot(last.error[1]);
        println!("{name}: RMS after transient {rms:.3e} m, final {fin:.3e} m");
        assert!(rms < bound && fin < final_bound, "{name}: RMS {rms} m, final {fin} m");
        for (i, g) in GAINS.iter().enumerate() {
            let v = signal(&rec, g);
            assert!(v.iter().all(|x| (lo[i]..=hi[i]).contains(x)), "{name}: {g} left its box");
        }
    }
}

/// Bad parameters name their full key; initial gains outside the box are refused.
#[test]
fn bad_parameters_name_their_key() {
    let base = builtin_text("line");
    for (params, key) in [
        (
            "[controller.params.tuning]\nk_max = [1.0, 100.0, 40.0, 50.0, 50.0]\nk_min = [2.0, 4.0, 2.0, 4.0, 4.0]\n",
            "controller[0].params.tuning.k_max[0]",
        ),
        ("[controller.params.identifier]\nrate = 3.0\n", "controller[0].params.identifier.rate"),
        ("[controller.params.tuning]\nhorizon = -0.1\n", "controller[0].params.tuning.horizon"),
        ("[controller.params.kinematic]\nkx = 20.0\n", "controller[0].params"),
    ] {
        let text = format!("{base}\n{ENTRY}{params}");
        let e = wmr_sim::scenario::parse(&text, "gt.toml", ".".into())
            .and_then(wmr_sim::runner::Prepared::new)
            .map(|_| ())
            .unwrap_err()
            .to_string();
        assert!(e.contains(key), "{params}: {e}");
    }
}
