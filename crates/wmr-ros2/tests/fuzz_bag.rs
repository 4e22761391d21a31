//! Fuzz harness of the rosbag2 MCAP reader behind `wmr identify --bag` and `wmr train --bag`
//! (`wmr_ros2::bag::read_training_rows`; issue 26; docs/fuzzing.md, "rosbag2 (MCAP) files").
//!
//! A proptest harness on stable Rust, run by `cargo test`, like `crates/wmr-sim/tests/fuzz.rs`
//! for the other readers: arbitrary bytes; the MCAP magic followed by records of every opcode
//! with lengths from a hostile set; and *structure-aware* mutations of valid bags written by
//! `bag::write_rows_with` in every layout (chunked or not, with or without CRCs, with other
//! topics): bit flips, truncations, record length fields set huge, zero or off by one, opcodes
//! changed, CRCs broken, records duplicated, message data replaced by random bytes, floats set to
//! 1e300, NaN, ±∞ and other extremes, random bytes spliced in. Each case is read with one of the
//! four velocity × torque sources. Checked: no panic (the reader turns a panic of its own into
//! an error that says so; that error fails the property too), every error names the file, and
//! what is accepted is finite, within the physical bounds of `wmr_sim::log::Logged`, and starts
//! at t = 0 with increasing times. Two more properties check correctness: a bag is refused after any single
//! bit flip under one of its CRCs, and random valid rows read back as
//! written.
//!
//! Cases per property: `WMR_FUZZ_CASES` (default [`DEFAULT_CASES`]; a quarter of it for the
//! round trip, whose every case syncs a file to disk); seeds random per run,
//! `PROPTEST_RNG_SEED=<u64>` fixes one. Failures are not persisted: a bug found becomes a named
//! test in `tests/bag_issue26.rs` (or a later issue's file).

use proptest::prelude::*;
use proptest::sample::{select, Index};
use proptest::test_runner::{Config, TestCaseError};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;
use wmr_core::params::RobotParams;
use wmr_ros2::bag::{self, BagTopics, TorqueSource, VelocitySource, WriteOptions};
use wmr_sim::log::{LogRow, Logged};

/// Cases per property when `WMR_FUZZ_CASES` is not set.
const DEFAULT_CASES: u32 = 2000;

/// Proptest settings: `WMR_FUZZ_CASES × scale` cases (at least 1), no failure persistence.
fn config(scale: f64) -> Config {
    let n = std::env::var("WMR_FUZZ_CASES").ok().and_then(|s| s.trim().parse::<u32>().ok()).unwrap_or(DEFAULT_CASES);
    Config { cases: ((n as f64 * scale).round() as u32).max(1), failure_persistence: None, max_shrink_iters: 2048, ..Config::default() }
}

const MAGIC: &[u8] = b"\x89MCAP0\r\n";

// ---------------------------------------------------------------------------------------------
// Files and checks
// ---------------------------------------------------------------------------------------------

fn scratch_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("wmr-fuzz-bag");
        std::fs::create_dir_all(&d).unwrap();
        d
    })
}

fn scratch_file() -> PathBuf {
    static N: AtomicU64 = AtomicU64::new(0);
    scratch_dir().join(format!("case-{}-{}.mcap", std::process::id(), N.fetch_add(1, Ordering::Relaxed)))
}

/// The four ways of reading a bag.
fn topics(source: u8) -> BagTopics {
    let velocity = if source & 1 == 0 { VelocitySource::Odometry } else { VelocitySource::JointStates };
    let torque = if source & 2 == 0 { TorqueSource::EffortTopic } else { TorqueSource::JointStates };
    BagTopics { velocity, torque, ..BagTopics::default() }
}

/// Reads `bytes` as a bag file with the `source`-th way of reading: the rows, or the error.
/// Fails the property on a panic (caught here or turned into an error by the reader), on an
/// error that does not name the file, and on accepted rows that are not finite, beyond the
/// physical bounds, or not increasing from t = 0.
fn check(bytes: &[u8], source: u8) -> Result<Result<Vec<LogRow>, String>, TestCaseError> {
    let path = scratch_file();
    std::fs::write(&path, bytes).unwrap();
    let name = path.display().to_string();
    let r = std::panic::catch_unwind(|| bag::read_training_rows(&path, &topics(source), &RobotParams::default()));
    let _ = std::fs::remove_file(&path);
    let shown = || format!("source {source}, {} bytes: {:?}", bytes.len(), Shown(bytes));
    match r {
        Err(_) => Err(TestCaseError::fail(format!("read_training_rows panicked\n  input: {}", shown()))),
        Ok(Err(e)) => {
            let e = e.to_string();
            prop_assert!(e.contains(&name), "the error does not name the file: {e}\n  input: {}", shown());
            prop_assert!(!e.contains("panicked"), "the MCAP reader panicked: {e}\n  input: {}", shown());
            Ok(Err(e))
        }
        Ok(Ok(rows)) => {
            for (k, r) in rows.iter().enumerate() {
                let ok = r.t.is_finite()
                    && Logged::Speed.check(r.nu[0]).is_ok()
                    && Logged::YawRate.check(r.nu[1]).is_ok()
                    && r.torque.iter().all(|&x| Logged::Torque.check(x).is_ok());
                prop_assert!(ok, "row {k} accepted out of bounds: {r:?}\n  input: {}", shown());
                let increasing = if k == 0 { r.t == 0.0 } else { r.t > rows[k - 1].t };
                prop_assert!(increasing, "row {k}: t = {} after {:?}\n  input: {}", r.t, rows.get(k.wrapping_sub(1)).map(|p| p.t), shown());
            }
            Ok(Ok(rows))
        }
    }
}

/// With `WMR_FUZZ_STATS` set, prints every 1000 cases of `property` how many were accepted
/// (how deep the mutations reach).
fn stats(property: &'static str, accepted: bool) {
    use std::sync::Mutex;
    static COUNTS: Mutex<Vec<(&'static str, u64, u64)>> = Mutex::new(Vec::new());
    if std::env::var_os("WMR_FUZZ_STATS").is_none() {
        return;
    }
    let mut counts = COUNTS.lock().unwrap();
    let i = counts.iter().position(|c| c.0 == property).unwrap_or_else(|| {
        counts.push((property, 0, 0));
        counts.len() - 1
    });
    let c = &mut counts[i];
    c.1 += 1;
    c.2 += u64::from(accepted);
    if c.1.is_multiple_of(1000) {
        eprintln!("{property}: {} cases, {} accepted", c.1, c.2);
    }
}

/// Bytes as a Rust byte-string literal (for pasting a shrunk case into a test), cut after 4 kB.
struct Shown<'a>(&'a [u8]);

impl std::fmt::Debug for Shown<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let cut = &self.0[..self.0.len().min(4096)];
        write!(f, "b\"{}\"", cut.iter().flat_map(|b| std::ascii::escape_default(*b)).map(char::from).collect::<String>())?;
        if cut.len() < self.0.len() {
            write!(f, " (first 4096 bytes)")?;
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// Seeds: valid bags, and where their records are
// ---------------------------------------------------------------------------------------------

/// Rows of a short run: 12 ticks of 10 ms, every value moving, torques changing sign.
fn seed_rows() -> Vec<LogRow> {
    (0..12)
        .map(|k| {
            let t = k as f64 * 0.01;
            LogRow { t, nu: [0.3 + 0.5 * t, -0.2 + 2.0 * t], torque: [0.4 - 5.0 * t, -0.3 + 4.0 * t], ..LogRow::default() }
        })
        .collect()
}

/// A record of a seed: where it starts (its opcode), its opcode, and where its body is.
#[derive(Clone, Copy, Debug)]
struct Rec {
    at: usize,
    opcode: u8,
    body: usize,
    len: usize,
}

/// A valid bag and its records (top level, then inside chunks), and where its CRCs are.
struct Seed {
    bytes: Vec<u8>,
    /// The bytes a CRC covers, where any change must be detected: the whole file when every CRC
    /// is computed, the records of each chunk when only the chunks' are.
    protected: Vec<std::ops::Range<usize>>,
    top: Vec<Rec>,
    all: Vec<Rec>,
    crc_fields: Vec<usize>,
}

fn u64_at(b: &[u8], at: usize) -> usize {
    u64::from_le_bytes(b[at..at + 8].try_into().unwrap()) as usize
}

fn walk(b: &[u8], mut at: usize, end: usize, out: &mut Vec<Rec>) {
    while at + 9 <= end {
        let len = u64_at(b, at + 1);
        out.push(Rec { at, opcode: b[at], body: at + 9, len });
        if b[at] == 0x02 {
            break;
        }
        at += 9 + len;
    }
}

impl Seed {
    /// A bag written with `options`; without `data_crc`, its data end record's CRC is zeroed
    /// ("not computed"), so that only the chunks' CRCs guard the messages.
    fn new(options: WriteOptions, data_crc: bool) -> Self {
        let path = scratch_file();
        bag::write_rows_with(&path, &seed_rows(), &BagTopics::default(), &RobotParams::default(), &options).unwrap();
        let mut bytes = std::fs::read(&path).unwrap();
        let _ = std::fs::remove_file(&path);
        let mut top = Vec::new();
        walk(&bytes, MAGIC.len(), bytes.len() - MAGIC.len(), &mut top);
        let mut all = top.clone();
        let mut crc_fields = Vec::new();
        let mut chunks = Vec::new();
        for r in &top {
            match r.opcode {
                // Chunk: start, end, uncompressed size, CRC, compression (u32 length + text), records length, records.
                0x06 => {
                    crc_fields.push(r.body + 24);
                    let comp = u32::from_le_bytes(bytes[r.body + 28..r.body + 32].try_into().unwrap()) as usize;
                    let records = r.body + 32 + comp + 8;
                    let end = records + u64_at(&bytes, records - 8);
                    walk(&bytes, records, end, &mut all);
                    chunks.push(records..end);
                }
                0x0f if !data_crc => bytes[r.body..r.body + 4].fill(0),
                0x0f => crc_fields.push(r.body),
                0x02 => crc_fields.push(r.body + 16),
                _ => {}
            }
        }
        let protected = match (options.crcs, data_crc) {
            (false, _) => Vec::new(),
            (true, true) => std::iter::once(0..bytes.len()).collect(),
            (true, false) => chunks,
        };
        Self { bytes, protected, top, all, crc_fields }
    }

    /// Message records (their data starts 22 bytes into the body: channel, sequence, two times).
    fn messages(&self) -> Vec<Rec> {
        self.all.iter().copied().filter(|r| r.opcode == 0x05 && r.len >= 22).collect()
    }
}

fn seeds() -> &'static [Seed] {
    static SEEDS: OnceLock<Vec<Seed>> = OnceLock::new();
    SEEDS.get_or_init(|| {
        [
            (WriteOptions::default(), true),
            (WriteOptions::default(), false),
            (WriteOptions::FASTWRITE, true),
            (WriteOptions { crcs: false, ..WriteOptions::default() }, true),
            (WriteOptions { chunked: false, ..WriteOptions::default() }, true),
            (WriteOptions { other_topics: 3, ..WriteOptions::default() }, true),
            (WriteOptions { other_topics: 3, ..WriteOptions::FASTWRITE }, true),
        ]
        .into_iter()
        .map(|(options, data_crc)| Seed::new(options, data_crc))
        .collect()
    })
}

// ---------------------------------------------------------------------------------------------
// Mutations
// ---------------------------------------------------------------------------------------------

/// Record lengths that break readers: huge, wrapping `9 + len`, zero, one short or long.
#[derive(Clone, Copy, Debug)]
enum Len {
    Fixed(u64),
    Delta(i64),
}

fn lens() -> impl Strategy<Value = Len> {
    prop_oneof![
        3 => select(&[0u64, 1, 8, 9, 21, 22, u64::MAX, u64::MAX - 8, u64::MAX - 9, 1 << 63, 1 << 32, (1 << 32) - 1, 1 << 30][..]).prop_map(Len::Fixed),
        2 => select(&[-9i64, -2, -1, 1, 2, 9, 4096][..]).prop_map(Len::Delta),
        1 => any::<u64>().prop_map(Len::Fixed),
    ]
}

/// Floats written over message data.
const FLOATS: &[f64] =
    &[1e300, -1e300, f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 5e-324, -0.0, f64::MAX, f64::MIN_POSITIVE, 1e7, -2e6, 1000.5, 2e4, 1e16];

#[derive(Clone, Debug)]
enum Op {
    FlipBit(Index, u8),
    Truncate(Index),
    SetLength(Index, Len),
    SetOpcode(Index, u8),
    BreakCrc(Index, u32),
    Duplicate(Index),
    RandomData(Index, Vec<u8>),
    SetFloat(Index, Index, f64),
    Splice(Index, Vec<u8>),
}

fn ops() -> impl Strategy<Value = Vec<Op>> {
    let bytes = || proptest::collection::vec(any::<u8>(), 0..64);
    prop::collection::vec(
        prop_oneof![
            3 => (any::<Index>(), 0..8u8).prop_map(|(i, b)| Op::FlipBit(i, b)),
            1 => any::<Index>().prop_map(Op::Truncate),
            3 => (any::<Index>(), lens()).prop_map(|(i, l)| Op::SetLength(i, l)),
            2 => (any::<Index>(), prop_oneof![select(&[0x00u8, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08, 0x0f, 0x10, 0x80, 0xff][..]), any::<u8>()]).prop_map(|(i, o)| Op::SetOpcode(i, o)),
            2 => (any::<Index>(), prop_oneof![Just(0u32), any::<u32>()]).prop_map(|(i, c)| Op::BreakCrc(i, c)),
            2 => any::<Index>().prop_map(Op::Duplicate),
            2 => (any::<Index>(), bytes()).prop_map(|(i, b)| Op::RandomData(i, b)),
            4 => (any::<Index>(), any::<Index>(), prop_oneof![select(FLOATS), any::<f64>()]).prop_map(|(m, at, x)| Op::SetFloat(m, at, x)),
            1 => (any::<Index>(), bytes()).prop_map(|(i, b)| Op::Splice(i, b)),
        ],
        1..5,
    )
}

/// Applies `ops` to a copy of the seed. Positions come from the seed's layout; after an op that
/// moves bytes (truncation, duplication, splice) they may point elsewhere or past the end, and
/// such an op is then applied where it lands or skipped.
fn mutate(seed: &Seed, ops: &[Op]) -> Vec<u8> {
    let mut b = seed.bytes.clone();
    let messages = seed.messages();
    for op in ops {
        match op {
            Op::FlipBit(i, bit) if !b.is_empty() => {
                let at = i.index(b.len());
                b[at] ^= 1 << bit;
            }
            Op::Truncate(i) => b.truncate(i.index(b.len() + 1)),
            Op::SetLength(i, l) => {
                let r = *i.get(&seed.all);
                if r.at + 9 <= b.len() {
                    let len = match *l {
                        Len::Fixed(x) => x,
                        Len::Delta(d) => (r.len as u64).wrapping_add_signed(d),
                    };
                    b[r.at + 1..r.at + 9].copy_from_slice(&len.to_le_bytes());
                }
            }
            Op::SetOpcode(i, o) => {
                let r = *i.get(&seed.all);
                if r.at < b.len() {
                    b[r.at] = *o;
                }
            }
            Op::BreakCrc(i, c) if !seed.crc_fields.is_empty() => {
                let at = *i.get(&seed.crc_fields);
                if at + 4 <= b.len() {
                    b[at..at + 4].copy_from_slice(&c.to_le_bytes());
                }
            }
            Op::Duplicate(i) => {
                let r = *i.get(&seed.top);
                if r.body + r.len <= b.len() {
                    let copy = b[r.at..r.body + r.len].to_vec();
                    b.splice(r.body + r.len..r.body + r.len, copy);
                }
            }
            Op::RandomData(i, data) if !messages.is_empty() => {
                let r = *i.get(&messages);
                let (start, end) = (r.body + 22, r.body + r.len);
                if end <= b.len() {
                    for (k, x) in (start..end).zip(data.iter().cycle()) {
                        b[k] = *x;
                    }
                }
            }
            Op::SetFloat(m, at, x) if !messages.is_empty() => {
                let r = *m.get(&messages);
                let (start, end) = (r.body + 22, r.body + r.len);
                if end <= b.len() && end - start >= 8 {
                    let k = start + at.index(end - start - 7);
                    b[k..k + 8].copy_from_slice(&x.to_le_bytes());
                }
            }
            Op::Splice(i, data) => {
                let at = i.index(b.len() + 1);
                b.splice(at..at, data.iter().copied());
            }
            _ => {}
        }
    }
    b
}

/// The magic, then records of any opcode with lengths from the hostile set and short bodies;
/// sometimes a footer and the end magic.
fn records() -> impl Strategy<Value = Vec<u8>> {
    let record = (
        prop_oneof![
            select(&[0x01u8, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08, 0x09, 0x0a, 0x0b, 0x0c, 0x0d, 0x0e, 0x0f, 0x80][..]),
            any::<u8>()
        ],
        prop_oneof![3 => Just(None), 2 => lens().prop_map(Some)],
        proptest::collection::vec(any::<u8>(), 0..48),
    );
    (proptest::collection::vec(record, 0..6), any::<bool>()).prop_map(|(recs, end)| {
        let mut b = MAGIC.to_vec();
        for (opcode, len, body) in recs {
            b.push(opcode);
            let len = match len {
                None => body.len() as u64,
                Some(Len::Fixed(x)) => x,
                Some(Len::Delta(d)) => (body.len() as u64).wrapping_add_signed(d),
            };
            b.extend_from_slice(&len.to_le_bytes());
            b.extend_from_slice(&body);
        }
        if end {
            b.push(0x02);
            b.extend_from_slice(&20u64.to_le_bytes());
            b.extend_from_slice(&[0u8; 20]);
            b.extend_from_slice(MAGIC);
        }
        b
    })
}

/// Rows within the bounds, with increasing times on whole nanoseconds (as stamps hold them), at
/// least 2 µs apart (`write_rows` logs a tick's command 1 µs after its odometry).
fn valid_rows() -> impl Strategy<Value = Vec<LogRow>> {
    let value = |max: f64| prop_oneof![3 => -10.0..10.0f64, 1 => -max..max, 1 => Just(0.0)];
    proptest::collection::vec((2_000..50_000_000u64, value(1e3), value(1e4), value(1e6), value(1e6)), 2..20).prop_map(|rows| {
        let mut t_ns = 0u64;
        rows.into_iter()
            .enumerate()
            .map(|(k, (dt, v, w, tr, tl))| {
                if k > 0 {
                    t_ns += dt;
                }
                LogRow { t: t_ns as f64 * 1e-9, nu: [v, w], torque: [tr, tl], ..LogRow::default() }
            })
            .collect()
    })
}

proptest! {
    #![proptest_config(config(1.0))]

    /// Arbitrary bytes: an error naming the file, never a panic.
    #[test]
    fn bag_arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..512), source in 0..4u8) {
        stats("bag_arbitrary_bytes", check(&bytes, source)?.is_ok());
    }

    /// The magic, then records of every opcode with hostile lengths.
    #[test]
    fn bag_magic_then_records(bytes in records(), source in 0..4u8) {
        stats("bag_magic_then_records", check(&bytes, source)?.is_ok());
    }

    /// Valid bags of every layout, after 1–4 structure-aware mutations.
    #[test]
    fn bag_mutated(seed in any::<Index>(), ops in ops(), source in 0..4u8) {
        let seed = seed.get(seeds());
        stats("bag_mutated", check(&mutate(seed, &ops), source)?.is_ok());
    }

    /// One bit flipped where a CRC covers it — anywhere in a bag whose CRCs are all computed
    /// (data, chunks, summary, footer, magic), in a chunk's records when only the chunks' CRCs
    /// are: refused.
    #[test]
    fn bag_bit_flip_under_a_crc_is_refused(seed in any::<Index>(), at in any::<Index>(), bit in 0..8u8, source in 0..4u8) {
        let guarded: Vec<&Seed> = seeds().iter().filter(|s| !s.protected.is_empty()).collect();
        let seed = *seed.get(&guarded);
        let bytes: Vec<usize> = seed.protected.iter().flat_map(|r| r.clone()).collect();
        let k = *at.get(&bytes);
        let mut b = seed.bytes.clone();
        b[k] ^= 1 << bit;
        let r = check(&b, source)?;
        prop_assert!(r.is_err(), "byte {k} bit {bit} flipped under a CRC, and it was accepted");
    }

}

proptest! {
    // A quarter of the cases: each writes its bag through `AtomicFile`, which syncs it to disk.
    #![proptest_config(config(0.25))]

    /// Random valid rows, written in any layout, read back as written (t to the nanosecond;
    /// velocities from the odometry exactly, torques from the commands exactly).
    #[test]
    fn bag_round_trip(rows in valid_rows(), layout in 0..6usize) {
        let options = [
            WriteOptions::default(),
            WriteOptions::FASTWRITE,
            WriteOptions { crcs: false, ..WriteOptions::default() },
            WriteOptions { chunked: false, ..WriteOptions::default() },
            WriteOptions { other_topics: 2, ..WriteOptions::default() },
            WriteOptions { other_topics: 2, ..WriteOptions::FASTWRITE },
        ][layout];
        let path = scratch_file();
        bag::write_rows_with(&path, &rows, &BagTopics::default(), &RobotParams::default(), &options).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let _ = std::fs::remove_file(&path);
        let back = check(&bytes, 0)?;
        let back = back.map_err(|e| TestCaseError::fail(format!("a valid bag refused: {e}")))?;
        prop_assert_eq!(back.len(), rows.len());
        for (a, b) in rows.iter().zip(&back) {
            prop_assert!((a.t - b.t).abs() <= 1e-9 && a.nu == b.nu && a.torque == b.torque, "{:?} read back as {:?}", a, b);
        }
    }
}
