//! Issue 26 (round 3 of hostile input), the rosbag2 MCAP reader of `wmr identify --bag` and
//! `wmr train --bag`: no file makes it panic (item 8), it reads regular files only and within a
//! size cap (item 9), it checks the CRCs a bag has and refuses values beyond the physical bounds
//! of a logged run (item 10), and a bag with many topics is read without a cost quadratic in
//! them (item 11). Every error names the file.

use std::path::{Path, PathBuf};
use wmr_core::params::RobotParams;
use wmr_ros2::bag::{self, BagTopics, TorqueSource, VelocitySource, WriteOptions};
use wmr_sim::log::LogRow;

/// A fresh scratch folder under Cargo's target/tmp.
fn scratch(tag: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("wmr-bag26-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// 40 ticks of 10 ms; the torque of row 7 is `tau7` (right wheel).
fn rows(tau7: f64) -> Vec<LogRow> {
    (0..40)
        .map(|k| {
            let t = k as f64 * 0.01;
            let right = if k == 7 { tau7 } else { 0.5 - t };
            LogRow { t, nu: [0.2 + 0.1 * t, 0.3 * t], torque: [right, 0.25 + t], ..LogRow::default() }
        })
        .collect()
}

/// A distinctive torque, found by its bytes in the file.
const MARK: f64 = 0.123_456_789;

fn write(path: &Path, rows: &[LogRow], options: &WriteOptions) {
    bag::write_rows_with(path, rows, &BagTopics::default(), &RobotParams::default(), options).unwrap();
}

fn read(path: &Path) -> Result<Vec<LogRow>, String> {
    read_with(path, &BagTopics::default())
}

fn read_with(path: &Path, topics: &BagTopics) -> Result<Vec<LogRow>, String> {
    bag::read_training_rows(path, topics, &RobotParams::default()).map_err(|e| e.to_string())
}

/// The error of reading `path`, which must name it and must not come from a panic.
fn refused(path: &Path) -> String {
    match read(path) {
        Ok(rows) => panic!("{}: {} rows accepted, expected an error", path.display(), rows.len()),
        Err(e) => {
            assert!(e.contains(&path.display().to_string()), "the error does not name the file: {e}");
            assert!(!e.contains("panic"), "{e}");
            e
        }
    }
}

/// Replaces the first occurrence of `from`'s bytes in the file by `to`'s (same length).
fn patch(path: &Path, from: f64, to: f64) {
    let mut b = std::fs::read(path).unwrap();
    let (f, t) = (from.to_le_bytes(), to.to_le_bytes());
    let at = b.windows(8).position(|w| w == f).expect("value in the file");
    b[at..at + 8].copy_from_slice(&t);
    std::fs::write(path, b).unwrap();
}

/// Issue 26, item 8: `printf '\x89MCAP0\r\n\x01\xff\xff\xff\xff\xff\xff\xff\xff' > c.mcap` made
/// `wmr identify --bag c.mcap` panic inside the mcap crate (exit code 101): a record length of
/// 2⁶⁴ − 1 after the magic overflowed `9 + len` in its reader, which then sliced past the end of
/// its buffer. The same for every opcode and for other lengths past the end of the file: an
/// error naming the file, no panic.
#[test]
fn issue26_8_17_byte_mcap_does_not_panic() {
    let d = scratch("17");
    let p = d.join("c.mcap");
    std::fs::write(&p, b"\x89MCAP0\r\n\x01\xff\xff\xff\xff\xff\xff\xff\xff").unwrap();
    let e = refused(&p);
    assert!(e.contains("record"), "{e}");
    for opcode in [0x01u8, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08, 0x09, 0x0a, 0x0b, 0x0c, 0x0d, 0x0e, 0x0f, 0x80, 0xff] {
        for len in [u64::MAX, u64::MAX - 8, u64::MAX - 9, 1 << 63, 1 << 40, 100] {
            let mut b = b"\x89MCAP0\r\n".to_vec();
            b.push(opcode);
            b.extend_from_slice(&len.to_le_bytes());
            b.extend_from_slice(&[0u8; 24]);
            std::fs::write(&p, &b).unwrap();
            refused(&p);
        }
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// Issue 26, item 9: the bag reader read with `std::fs::read`, so a FIFO blocked it forever (and
/// `/dev/zero` was read until memory ran out; tested through the CLI, under a memory limit, in
/// wmr-cli's tests/cli/bag_cli.rs). Like every other reader of wmr it now opens regular files
/// only, without blocking. (The reader runs in a thread so that, were it to block, the test
/// would fail instead of hanging.)
#[cfg(unix)]
#[test]
fn issue26_9_fifo_and_folder_are_refused_without_blocking() {
    let d = scratch("fifo");
    assert!(std::process::Command::new("mkfifo").arg(d.join("pipe.mcap")).status().unwrap().success());
    std::fs::create_dir_all(d.join("folder.mcap")).unwrap();
    for (name, needle) in [("pipe.mcap", "named pipe"), ("folder.mcap", "folder")] {
        let p = d.join(name);
        let (tx, rx) = std::sync::mpsc::channel();
        let q = p.clone();
        std::thread::spawn(move || tx.send(read(&q)).unwrap());
        let r = rx.recv_timeout(std::time::Duration::from_secs(60)).unwrap_or_else(|_| panic!("reading {name} blocked"));
        let e = r.map(|rows| rows.len()).unwrap_err();
        assert!(e.contains(&p.display().to_string()) && e.contains(needle), "{e}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// Issue 26, item 10: a chunk whose torque was corrupted was accepted (the mcap crate checks chunk
/// CRCs only when asked), and `wmr identify` exited 0 with m = 4·10²⁹⁷ kg. The chunk's CRC is
/// now checked: a corrupted torque is refused, 1e300 as well as a plausible 2.5 N m, naming the
/// file and the chunk.
#[test]
fn issue26_10_chunk_crc_is_checked() {
    for bad in [1e300, 2.5] {
        let e = corrupted("chunk-crc", WriteOptions::default(), bad);
        assert!(e.contains("chunk") && e.contains("CRC"), "{e}");
    }
}

/// The error of reading a bag written with `options` whose torque `MARK` (row 7) was then
/// overwritten with `bad` in the file.
fn corrupted(tag: &str, options: WriteOptions, bad: f64) -> String {
    let d = scratch(tag);
    let p = d.join(format!("{tag}.mcap"));
    write(&p, &rows(MARK), &options);
    assert_eq!(read(&p).unwrap()[7].torque[0], MARK);
    patch(&p, MARK, bad);
    let e = refused(&p);
    let _ = std::fs::remove_dir_all(&d);
    e
}

/// Issue 26, item 10: without chunks the data section's CRC (in the data end record) covers the
/// messages: a corrupted torque is refused.
#[test]
fn issue26_10_data_section_crc_is_checked() {
    let e = corrupted("data-crc", WriteOptions { chunked: false, ..WriteOptions::default() }, 2.5);
    assert!(e.contains("CRC") && e.to_lowercase().contains("data section"), "{e}");
}

/// Issue 26, item 10: a byte changed in the summary section (after the data end record, up to
/// the footer) is refused by the summary's CRC.
#[test]
fn issue26_10_summary_crc_is_checked() {
    let d = scratch("summary-crc");
    let p = d.join("summary.mcap");
    write(&p, &rows(MARK), &WriteOptions::default());
    let mut b = std::fs::read(&p).unwrap();
    // The footer (opcode, length, summary_start u64, summary_offset_start u64, crc u32), then the magic.
    let footer = b.len() - 8 - 29;
    assert_eq!(b[footer], 0x02);
    let summary_start = u64::from_le_bytes(b[footer + 9..footer + 17].try_into().unwrap()) as usize;
    assert!(summary_start > 0 && summary_start < footer);
    // The name of a schema repeated in the summary: a byte of text, no length changed.
    let at = summary_start + b[summary_start..footer].windows(4).position(|w| w == b"msg/").unwrap();
    b[at] = b'X';
    std::fs::write(&p, &b).unwrap();
    let e = refused(&p);
    assert!(e.contains("CRC") && e.to_lowercase().contains("summary"), "{e}");
    let _ = std::fs::remove_dir_all(&d);
}

/// A CRC of zero means "not computed" (MCAP's specification): a bag written without CRCs, as
/// rosbag2's `fastwrite` preset writes it, is read, and a corrupted but plausible value in it
/// cannot be seen.
#[test]
fn zero_crcs_are_not_checked() {
    let d = scratch("no-crc");
    let p = d.join("fast.mcap");
    write(&p, &rows(MARK), &WriteOptions::FASTWRITE);
    patch(&p, MARK, 2.5);
    assert_eq!(read(&p).unwrap()[7].torque[0], 2.5);
    let _ = std::fs::remove_dir_all(&d);
}

/// Issue 26, item 10: in a bag without CRCs, values beyond the physical bounds of a logged run
/// (|τ| ≤ 10⁶ N m, |v| ≤ 1000 m/s, |ω| ≤ 10⁴ rad/s: `wmr_sim::log::Logged`) are refused naming
/// the topic, the message's index and the value: an effort command, an odometry twist, a joint
/// state's effort, wheel speeds that make the body velocity absurd.
#[test]
fn issue26_10_absurd_values_are_refused_naming_the_message() {
    let d = scratch("absurd");
    let p = d.join("absurd.mcap");
    let topics = |velocity, torque| BagTopics { velocity, torque, ..BagTopics::default() };
    let cases: Vec<(Vec<LogRow>, BagTopics, &str, &str)> = vec![
        (rows(1e300), topics(VelocitySource::Odometry, TorqueSource::EffortTopic), "/effort_controller/commands message 7", "1e300"),
        (rows(-2e6), topics(VelocitySource::Odometry, TorqueSource::EffortTopic), "/effort_controller/commands message 7", "-2"),
        // A joint state reports the torque of the tick before it: row 7's in message 8.
        (rows(1e300), topics(VelocitySource::Odometry, TorqueSource::JointStates), "/joint_states message 8", "1e300"),
        (
            rows(MARK).into_iter().enumerate().map(|(k, r)| if k == 3 { LogRow { nu: [1e300, 0.0], ..r } } else { r }).collect(),
            topics(VelocitySource::Odometry, TorqueSource::EffortTopic),
            "/odom message 3",
            "1e300",
        ),
        (
            rows(MARK).into_iter().enumerate().map(|(k, r)| if k == 3 { LogRow { nu: [0.0, 2e4], ..r } } else { r }).collect(),
            topics(VelocitySource::Odometry, TorqueSource::EffortTopic),
            "/odom message 3",
            "20000",
        ),
        (
            rows(MARK).into_iter().enumerate().map(|(k, r)| if k == 3 { LogRow { nu: [1e200, 0.0], ..r } } else { r }).collect(),
            topics(VelocitySource::JointStates, TorqueSource::EffortTopic),
            "/joint_states message 3",
            "e200",
        ),
    ];
    for (rows, topics, place, value) in cases {
        write(&p, &rows, &WriteOptions::FASTWRITE);
        let e = match read_with(&p, &topics) {
            Ok(r) => panic!("{place}: {} rows accepted", r.len()),
            Err(e) => e,
        };
        assert!(e.contains("absurd.mcap") && e.contains(place) && e.contains(value) && e.contains("within"), "{place}: {e}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// Issue 26, item 11: the reader kept the topics it had seen in a list searched at every
/// message, quadratic in the number of topics (60 000 topics of one message each: 11.4 s, 95 %
/// of it in that search; docs/ros2.md §8). A bag with 60 000 other topics reads back its rows,
/// and the error for a missing topic counts the bag's topics and lists only a few of them (it
/// listed all 60 003, 700 kB of message).
#[test]
fn issue26_11_many_topics_error_lists_a_few_and_counts_the_rest() {
    let d = scratch("many");
    let p = d.join("many.mcap");
    let want = rows(MARK);
    write(&p, &want, &WriteOptions { other_topics: 60_000, ..WriteOptions::default() });
    let back = read(&p).unwrap();
    assert_eq!(back.len(), want.len());
    assert!(want.iter().zip(&back).all(|(a, b)| a.torque == b.torque && a.nu == b.nu));
    let e = read_with(&p, &BagTopics { odom: "/missing".into(), ..BagTopics::default() }).unwrap_err();
    assert!(e.contains("many.mcap") && e.contains("/missing") && e.contains("60003 topics"), "{}", &e[..e.len().min(2000)]);
    assert!(e.len() < 2000, "{} bytes of message", e.len());
    let _ = std::fs::remove_dir_all(&d);
}
