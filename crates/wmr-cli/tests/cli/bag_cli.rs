//! `wmr train --bag` and `wmr identify --bag` (feature `ros2`): a rosbag2 MCAP file written with
//! the mcap crate's writer (CDR messages on /odom, /joint_states, /effort_controller/commands) is
//! read as the same run as the CSV log it was made from, and gives the same result; a bag with a
//! bad value or without the topics is an error naming the file, the topic and the message.

use crate::wmr;
use std::path::{Path, PathBuf};
use wmr_ros2::bag::{self, BagTopics};

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Two logged runs of `wmr run` on excitation trajectories (study robot, ideal actuators, every
/// tick), and the bag of each.
fn logs(d: &Path) -> Vec<(PathBuf, PathBuf)> {
    let robot =
        "[robot]\nplatform_mass = 25.0\ncom_offset = 0.0788\nplatform_inertia = 0.5811\n[robot.friction]\nviscous = 0.04\ncoulomb = 0.15\n";
    let mut out = Vec::new();
    for name in ["excite_slalom", "excite_circle"] {
        let text = wmr_sim::study::EXCITATION.iter().find(|(n, _)| *n == name).unwrap().1;
        let text =
            format!("{}\n{robot}\n[[controller]]\nkind = \"kinematic_pd\"\n", text.replace("[[controller]]\nkind = \"kinematic_pd\"", ""));
        std::fs::write(d.join(format!("{name}.toml")), text).unwrap();
        let o = wmr(&["run", &format!("{name}.toml"), "--out", name, "-q"], d);
        assert!(o.status.success(), "{}", stderr(&o));
        let csv = std::fs::read_dir(d.join(name))
            .unwrap()
            .map(|e| e.unwrap().path())
            .find(|p| p.extension().is_some_and(|e| e == "csv"))
            .unwrap();
        let rows = wmr_sim::log::read_training_columns(&csv).unwrap();
        let mcap = d.join(format!("{name}.mcap"));
        bag::write_rows(&mcap, &rows, &BagTopics::default(), &wmr_core::params::RobotParams::default()).unwrap();
        // The bag reads back as the CSV's rows: the same t, ν and τ at every tick.
        let back = bag::read_training_rows(&mcap, &BagTopics::default(), &wmr_core::params::RobotParams::default()).unwrap();
        assert_eq!(back.len(), rows.len());
        for (a, b) in rows.iter().zip(&back) {
            assert!((a.t - b.t).abs() <= 1e-9 && a.nu == b.nu && a.torque == b.torque, "{a:?} vs {b:?}");
        }
        out.push((csv, mcap));
    }
    out
}

/// Every number of two JSON documents, side by side: equal to `rel` (strings and shapes exactly).
fn same_numbers(a: &serde_json::Value, b: &serde_json::Value, rel: f64, path: &str) {
    use serde_json::Value as V;
    match (a, b) {
        (V::Number(x), V::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!((x - y).abs() <= rel * x.abs().max(y.abs()).max(1e-12), "{path}: {x} vs {y}");
        }
        (V::Array(x), V::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{path}");
            for (i, (p, q)) in x.iter().zip(y).enumerate() {
                same_numbers(p, q, rel, &format!("{path}[{i}]"));
            }
        }
        (V::Object(x), V::Object(y)) => {
            for (k, v) in x {
                if k == "source" || k == "created" {
                    continue;
                }
                same_numbers(v, &y[k], rel, &format!("{path}.{k}"));
            }
        }
        _ => assert_eq!(a, b, "{path}"),
    }
}

#[test]
fn bags_train_and_identify_like_their_csv_logs() {
    let d = crate::TestDir::new("bag-cli");
    let l = logs(&d);
    let s = |p: &PathBuf| p.to_str().unwrap().to_string();
    // identify: the JSON reports agree (the bag's stamps are whole nanoseconds: t to 1e-9 s).
    let o = wmr(&["identify", &s(&l[0].0), &s(&l[1].0), "--json", "csv.json"], &d);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = wmr(&["identify", "--bag", &s(&l[0].1), &s(&l[1].1), "--json", "bag.json"], &d);
    assert!(o.status.success(), "{}", stderr(&o));
    let read = |n: &str| -> serde_json::Value { serde_json::from_str(&std::fs::read_to_string(d.join(n)).unwrap()).unwrap() };
    same_numbers(&read("csv.json"), &read("bag.json"), 1e-6, "identify");
    let report = read("bag.json");
    let m = &report["estimates"].as_array().unwrap().iter().find(|e| e["name"] == "m").unwrap()["value"];
    assert!((m.as_f64().unwrap() - 26.0).abs() < 0.5, "m = {m}");
    // train: the same weights (the last file is the validation run in both).
    let o = wmr(&["train", "--csv", &s(&l[0].0), &s(&l[1].0), "--epochs", "3", "-q", "--out", "w_csv.json"], &d);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = wmr(&["train", "--bag", &s(&l[0].1), &s(&l[1].1), "--epochs", "3", "-q", "--out", "w_bag.json"], &d);
    assert!(o.status.success(), "{}", stderr(&o));
    same_numbers(&read("w_csv.json"), &read("w_bag.json"), 1e-6, "weights");
    // --csv and --bag together: refused.
    let o = wmr(&["train", "--csv", &s(&l[0].0), "--bag", &s(&l[1].1), "--out", "w.json"], &d);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
fn bad_bags_are_errors_naming_file_topic_and_message() {
    let d = crate::TestDir::new("bag-cli-bad");
    let g = wmr_core::params::RobotParams::default();
    let rows: Vec<wmr_sim::log::LogRow> = (0..50)
        .map(|k| wmr_sim::log::LogRow {
            t: k as f64 * 0.01,
            nu: [0.1, 0.0],
            torque: [if k == 7 { f64::NAN } else { 0.2 }, 0.2],
            ..Default::default()
        })
        .collect();
    bag::write_rows(&d.join("nan.mcap"), &rows, &BagTopics::default(), &g).unwrap();
    let o = wmr(&["identify", "--bag", "nan.mcap"], &d);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("nan.mcap") && e.contains("/effort_controller/commands message 7") && e.contains("finite"), "{e}");
    // Other topic names: the message lists what the bag has.
    let topics = BagTopics { odom: "/robot/odom".into(), ..BagTopics::default() };
    bag::write_rows(&d.join("other.mcap"), &rows[..5], &topics, &g).unwrap();
    let o = wmr(&["identify", "--bag", "other.mcap"], &d);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("other.mcap") && e.contains("/odom") && e.contains("/robot/odom"), "{e}");
    let o = wmr(&["identify", "--bag", "other.mcap", "--bag-odom-topic", "/robot/odom"], &d);
    // Found now; five rows are too few to identify anything, which is a different error.
    assert!(!stderr(&o).contains("messages on /robot/odom"), "{}", stderr(&o));
    // Not an MCAP file.
    std::fs::write(d.join("junk.mcap"), b"not a bag").unwrap();
    let o = wmr(&["identify", "--bag", "junk.mcap"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("junk.mcap") && stderr(&o).contains("MCAP"), "{}", stderr(&o));
}

/// wmr under a memory limit (`ulimit -v`: 4 GiB of address space) and coreutils' `timeout`
/// (killed after 120 s, exit code 124), so that a reader that blocks or reads without bound fails
/// the test instead of hanging it or exhausting the machine.
#[cfg(unix)]
fn wmr_guarded(args: &[&str], cwd: &Path) -> std::process::Output {
    std::process::Command::new("timeout")
        .args(["120", "sh", "-c", "ulimit -v 4194304; exec \"$0\" \"$@\"", env!("CARGO_BIN_EXE_wmr")])
        .args(args)
        .current_dir(cwd)
        .stdin(std::process::Stdio::null())
        .output()
        .expect("run wmr")
}

/// Issue 26, item 8: a 17-byte file (the MCAP magic, an opcode, a record length of 2⁶⁴ − 1)
/// made `wmr identify --bag` and `wmr train --bag` panic inside the mcap crate (exit code 101).
/// Now an error naming the file and the record (exit code 2), no panic message, nothing written.
#[test]
fn issue26_8_17_byte_mcap_does_not_panic() {
    let d = crate::TestDir::new("bag-cli-17");
    std::fs::write(d.join("c.mcap"), b"\x89MCAP0\r\n\x01\xff\xff\xff\xff\xff\xff\xff\xff").unwrap();
    for args in [&["identify", "--bag", "c.mcap"][..], &["train", "--bag", "c.mcap", "c.mcap", "--out", "w.json"][..]] {
        let o = wmr(args, &d);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(e.contains("c.mcap") && e.contains("MCAP record 0") && !e.contains("panicked"), "{args:?}: {e}");
    }
    assert!(!d.join("w.json").exists());
}

/// Issue 26, item 9: `--bag` skipped the input checks of every other reader: a FIFO blocked it
/// forever, `/dev/zero` was read until memory ran out, and so was any file however large. It
/// reads regular files only, without blocking, and at most 16 GiB (the message says the cap and
/// how to keep only the topics wmr reads); exit code 2, nothing written. Run under a memory
/// limit and a watchdog: before the fix these ran out of memory or hung.
#[cfg(unix)]
#[test]
fn issue26_9_fifo_device_folder_and_oversized_bags_are_refused() {
    let d = crate::TestDir::new("bag-cli-devices");
    assert!(std::process::Command::new("mkfifo").arg(d.join("pipe.mcap")).status().unwrap().success());
    std::fs::create_dir_all(d.join("folder.mcap")).unwrap();
    // A sparse file one byte over the cap (no disk used).
    std::fs::File::create(d.join("big.mcap")).unwrap().set_len((16 << 30) + 1).unwrap();
    for (bag, needles) in [
        ("pipe.mcap", &["named pipe"][..]),
        ("/dev/zero", &["character device"][..]),
        ("folder.mcap", &["folder"][..]),
        ("big.mcap", &["16 GiB", "mcap filter"][..]),
    ] {
        for args in [&["identify", "--bag", bag, "--out", "m.toml"][..], &["train", "--bag", bag, bag, "--out", "w.json"][..]] {
            let o = wmr_guarded(args, &d);
            let e = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
            assert!(e.contains(bag) && needles.iter().all(|n| e.contains(n)), "{args:?}: {e}");
        }
    }
    assert!(!d.join("m.toml").exists() && !d.join("w.json").exists());
}

/// Issue 26, item 10: a torque corrupted to 1e300 inside a chunk was accepted, and `wmr identify`
/// exited 0 with m = 4·10²⁹⁷ kg. The chunk's CRC catches it: exit code 2 naming the file and the
/// chunk, neither --out nor --json written.
#[test]
fn issue26_10_corrupted_chunk_is_refused_and_nothing_is_written() {
    let d = crate::TestDir::new("bag-cli-crc");
    let l = logs(&d);
    let mut b = std::fs::read(&l[0].1).unwrap();
    let rows = wmr_sim::log::read_training_columns(&l[0].0).unwrap();
    // The first effort command of the bag whose right torque is row 100's.
    let tau = rows[100].torque[0].to_le_bytes();
    let at = b.windows(8).position(|w| w == tau).unwrap();
    b[at..at + 8].copy_from_slice(&1e300f64.to_le_bytes());
    std::fs::write(d.join("corrupt.mcap"), b).unwrap();
    let o = wmr(&["identify", "--bag", "corrupt.mcap", "--out", "m.toml", "--json", "r.json"], &d);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("corrupt.mcap") && e.contains("a chunk") && e.contains("CRC"), "{e}");
    assert!(!d.join("m.toml").exists() && !d.join("r.json").exists());
}
