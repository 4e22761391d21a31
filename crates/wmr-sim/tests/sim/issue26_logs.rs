//! Issue 26 (round 3 of hostile input), the CSV logs of `wmr identify` and `wmr train`: a log
//! that wmr itself marked `# decimated` is refused (it does not hold every tick), a needed
//! column written twice is refused naming both positions, and a value beyond the physical
//! bounds of a logged run is refused naming its line and column.

use std::path::{Path, PathBuf};
use wmr_sim::log::read_training_columns;
use wmr_sim::runner::{CsvLogs, Prepared, RunOptions};

/// A fresh scratch folder under Cargo's target/tmp.
fn scratch(tag: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("wmr-issue26-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The error reading `p`, or a failure that says how many rows were accepted.
fn refused(p: &Path) -> String {
    match read_training_columns(p) {
        Ok(rows) => panic!("{}: {} rows accepted, expected an error", p.display(), rows.len()),
        Err(e) => e.to_string(),
    }
}

/// The slalom excitation run (study robot, kinematic + PD, every tick at 1 kHz), 3 s of it,
/// logged by wmr's own runner into `dir` with `logs`; the CSV written.
fn slalom_log(dir: &Path, logs: impl Fn(&Prepared) -> CsvLogs) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let text = wmr_sim::study::EXCITATION.iter().find(|(n, _)| *n == "excite_slalom").unwrap().1;
    let mut s = wmr_sim::scenario::parse(text, "excite_slalom.toml", PathBuf::from(".")).unwrap();
    s.scenario.simulation.duration = 3.0;
    let p = Prepared::new(s).unwrap();
    let rec = p.run(0, &RunOptions { csv_dir: Some(logs(&p)), keep_rows: None }).unwrap();
    rec.csv.unwrap()
}

/// Issue 26, item 12: `wmr compare` writes decimated logs by default (every 10th tick, with a
/// `# decimated: …` line after the header); `wmr identify` read them as if they held every
/// tick and fitted m = 25.1 kg to an 18 kg robot. Both readers of logs difference consecutive
/// rows under the torque of the first (docs/identify.md §1, docs/training.md §2), so such a log
/// is refused, saying why and how to get a full one; the full log of the same run is accepted.
#[test]
fn issue26_12_decimated_log_is_refused() {
    let d = scratch("decimated");
    let full = slalom_log(&d.join("full"), |_| CsvLogs::full(d.join("full")));
    let decimated = slalom_log(&d.join("dec"), |p| CsvLogs::decimated(d.join("dec"), p));
    let rows = read_training_columns(&full).unwrap();
    assert_eq!(rows.len(), 3001);
    let text = std::fs::read_to_string(&decimated).unwrap();
    assert_eq!(text.lines().nth(1).map(|l| l.starts_with("# decimated")), Some(true), "wmr marks its decimated logs");
    let e = refused(&decimated);
    let name = decimated.display().to_string();
    assert!(e.starts_with(&format!("{name}:2:")), "names the file and the line of the comment: {e}");
    for needle in ["decimated", "every control tick", "wmr run", "--logs full"] {
        assert!(e.contains(needle), "{needle:?} missing from: {e}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// Issue 26, item 12: a needed column written twice was read from its first position, silently.
/// It is refused naming the column and both (1-based) positions.
#[test]
fn issue26_12_duplicated_column_is_refused_naming_both_positions() {
    let d = scratch("dup");
    let p = d.join("dup.csv");
    std::fs::write(&p, "t_s,v_mps,omega_radps,tau_r_Nm,tau_l_Nm,v_mps\n0,0.1,0,0.2,0.2,9\n0.001,0.1,0,0.2,0.2,9\n").unwrap();
    let e = refused(&p);
    assert!(e.contains("dup.csv:1:") && e.contains("v_mps"), "{e}");
    assert!(e.contains("columns 2 and 6"), "{e}");
    // A column the reader does not use may repeat (a controller's signals, say).
    std::fs::write(&p, "t_s,v_mps,omega_radps,tau_r_Nm,tau_l_Nm,x,x\n0,0.1,0,0.2,0.2,1,2\n").unwrap();
    assert_eq!(read_training_columns(&p).unwrap().len(), 1);
    let _ = std::fs::remove_dir_all(&d);
}

/// Issue 26, item 10: a torque of 1e300 N m (a corrupted value) was accepted and identified a
/// robot of 4·10²⁹⁷ kg. Values beyond the physical bounds of a logged run (|v| ≤ 1000 m/s,
/// |ω| ≤ 10⁴ rad/s, |τ| ≤ 10⁶ N m; docs/identify.md) are refused naming line, column and value;
/// the bounds themselves are accepted.
#[test]
fn issue26_10_absurd_log_values_are_refused() {
    let d = scratch("absurd");
    let p = d.join("absurd.csv");
    let header = "t_s,v_mps,omega_radps,tau_r_Nm,tau_l_Nm\n";
    for (row, col, needle) in [
        ("0.001,0.1,0,1e300,0.2", 4, "tau_r_Nm"),
        ("0.001,0.1,0,0.2,-1000001", 5, "tau_l_Nm"),
        ("0.001,1000.5,0,0.2,0.2", 2, "v_mps"),
        ("0.001,0.1,-1.5e4,0.2,0.2", 3, "omega_radps"),
    ] {
        std::fs::write(&p, format!("{header}0,0.1,0,0.2,0.2\n{row}\n")).unwrap();
        let e = refused(&p);
        assert!(e.contains(&format!("absurd.csv:3:{col}")) && e.contains(needle), "{row}: {e}");
    }
    std::fs::write(&p, format!("{header}0,1000,-10000,1e6,-1e6\n")).unwrap();
    assert_eq!(read_training_columns(&p).unwrap().len(), 1, "the bounds are accepted");
    let _ = std::fs::remove_dir_all(&d);
}
