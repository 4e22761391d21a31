//! Time is an integer tick times the step (issue 13): the run loop's `t_k = k T_c`, the logged
//! `t_s` column, and the metrics' times counted in whole periods — a 30 s run at 1 ms covers
//! exactly 30 s, not the 30.000000000000004 s a floating sum of the row intervals gives.

use std::path::{Path, PathBuf};
use wmr_sim::metrics::Metrics;
use wmr_sim::runner::{Prepared, RunOptions};

fn tmpdir(tag: &str) -> crate::TestDir {
    crate::TestDir::new(&format!("time-ticks-{tag}"))
}

/// The `t_s` column of a run's CSV, parsed.
fn times(csv: &Path) -> Vec<f64> {
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "t_s").expect("a t_s column");
    lines.filter(|l| !l.starts_with('#')).map(|l| l.split(',').nth(col).unwrap().parse::<f64>().unwrap()).collect()
}

/// The floating sum the metrics used to take: `Σ (t_{k+1} − t_k)` over the rows before the end,
/// plus the last row's period.
fn naive_sum(t: &[f64], dt: f64) -> f64 {
    t.windows(2).map(|w| w[1] - w[0]).sum::<f64>() + dt
}

#[test]
fn thirty_seconds_at_one_millisecond_is_exactly_thirty() {
    let dir = tmpdir("30s");
    for (every, tag) in [(1u64, "every1"), (7, "every7")] {
        let text = format!(
            "name = 't{tag}'\n[simulation]\nduration = 30.0\ncontrol_period = 0.001\nplant_step = 0.001\nlog_every = {every}\n\
             [[controller]]\nkind = 'kinematic_pd'\n"
        );
        let s = wmr_sim::scenario::parse(&text, "t.toml", PathBuf::from(".")).unwrap();
        let p = Prepared::new(s).unwrap();
        let rec = p.run(0, &RunOptions { csv_dir: Some(wmr_sim::runner::CsvLogs::full(dir.to_path_buf())), keep_rows: None }).unwrap();
        let dt = 0.001;
        // The metrics' time fields.
        let m = rec.metrics;
        if every == 1 {
            assert_eq!(m.logged_time_s, 30.0, "logged_time_s = {:?}", m.logged_time_s);
        } else {
            // Rows every 7 ms: 4286 rows before the end, each standing for 7 ms.
            assert_eq!(m.logged_time_s, 4286.0 * (0.001 * 7.0), "logged_time_s = {:?}", m.logged_time_s);
        }
        // metrics.csv-style output prints it in shortest round-trip form.
        let mut line = Vec::new();
        m.write_csv_row(&mut line).unwrap();
        let first = String::from_utf8(line).unwrap().split(',').next().unwrap().to_string();
        assert_eq!(first.parse::<f64>().unwrap(), m.logged_time_s);
        if every == 1 {
            assert_eq!(first, "30");
        }
        assert_eq!(Metrics::NAMES[0], "logged_time_s");
        // Every logged t_s is k·dt, parsed back exactly; the last is the duration.
        let t = times(rec.csv.as_deref().unwrap());
        assert_eq!(t.len() as u64, 30_000 / every + 1);
        for (i, &ti) in t.iter().enumerate() {
            let k = i as u64 * every;
            assert_eq!(ti.to_bits(), (k as f64 * dt).to_bits(), "row {i}: t_s = {ti:?}, expected {:?}", k as f64 * dt);
        }
        if every == 1 {
            assert_eq!(*t.last().unwrap(), 30.0);
            // The test can fail: the old floating sum of the intervals is not 30.
            let before_end: Vec<f64> = t.iter().copied().filter(|&x| x <= 30.0 - 0.5 * dt).collect();
            assert_ne!(naive_sum(&before_end, dt), 30.0);
        }
    }
}

/// The rectangle widths are whole periods too: with `T = N T_c` and ISE `= Σ e_p² T_c`,
/// `pos_rms_m² · T` equals ISE to rounding; a torque limit that clips most ticks gives a
/// saturated fraction of whole ticks over the run.
#[test]
fn fractions_and_integrals_use_whole_periods() {
    let text = "name = 'sat'\n[simulation]\nduration = 30.0\ncontrol_period = 0.001\nplant_step = 0.001\ntorque_limit = 1e-3\n\
                [[controller]]\nkind = 'computed_torque'\n";
    let s = wmr_sim::scenario::parse(text, "t.toml", PathBuf::from(".")).unwrap();
    let p = Prepared::new(s).unwrap();
    let rec = p.run(0, &RunOptions::default()).unwrap();
    let m = rec.metrics;
    assert_eq!(m.logged_time_s, 30.0);
    assert!(m.saturated_frac > 0.9, "{m:?}");
    let ticks = m.saturated_frac * 30_000.0;
    assert!((ticks - ticks.round()).abs() < 1e-9, "saturated for {ticks} ticks");
    let r = m.pos_rms_m * m.pos_rms_m * m.logged_time_s;
    assert!((r - m.pos_ise_m2_s).abs() <= 1e-13 * m.pos_ise_m2_s, "{r} vs {}", m.pos_ise_m2_s);
}
