//! Fuzz harness for every reader of user input, and for running what they accept (issue 6;
//! `docs/fuzzing.md`).
//!
//! A proptest harness on stable Rust, run by `cargo test`: over arbitrary bytes, and over
//! *structure-aware* inputs — the built-in scenarios, valid weight files and valid CSVs, mutated
//! line by line and value by value (extreme numbers, unknown keys, multi-byte UTF-8, CRLF,
//! truncation…), which reach far deeper than random bytes. Each property: no panic (caught with
//! `catch_unwind` so the failing input is printed as a Rust literal), and an error is an `Err`
//! whose message is not empty and names the file; what is accepted must run (a few simulated
//! seconds at most) without a panic, ending `Completed` or `Diverged` with a finite time and a
//! cause.
//!
//! Cases per property: `WMR_FUZZ_CASES` (default [`DEFAULT_CASES`], a CI-sized run of a few
//! seconds per property); `WMR_FUZZ_CASES=100000 cargo test -p wmr-sim --test fuzz` is the long
//! run. Seeds are random per run; `PROPTEST_RNG_SEED=<u64>` fixes one. Failures are not
//! persisted: every crash found becomes a named test in `tests/regressions.rs`.

use proptest::prelude::*;
use proptest::sample::{select, Index};
use proptest::test_runner::{Config, TestCaseError};
use std::fmt::Debug;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;
use wmr_core::control::nn::NnWeights;
use wmr_core::control::{ControlInput, Controller};
use wmr_core::reference::{RefPoint, Reference};
use wmr_core::Pose;
use wmr_sim::error::InputError;
use wmr_sim::open_loop::OpenLoop;
use wmr_sim::run::{RunStatus, Setup};
use wmr_sim::runner::{Prepared, RunOptions};
use wmr_sim::sampled::SampledReference;
use wmr_sim::scenario::{self, LoadedScenario, BUILTIN};
use wmr_sim::spline::{EndCondition, WaypointSpline};
use wmr_sim::weights;

/// Cases per property when `WMR_FUZZ_CASES` is not set.
const DEFAULT_CASES: u32 = 2000;

/// The name scenario texts are parsed under; every error must name it.
const ORIGIN: &str = "fuzz.toml";

/// Proptest settings: `WMR_FUZZ_CASES × scale` cases (at least 1), no failure persistence.
fn config(scale: f64) -> Config {
    let n = std::env::var("WMR_FUZZ_CASES").ok().and_then(|s| s.trim().parse::<u32>().ok()).unwrap_or(DEFAULT_CASES);
    Config { cases: ((n as f64 * scale).round() as u32).max(1), failure_persistence: None, max_shrink_iters: 2048, ..Config::default() }
}

// ---------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------

/// Runs `f`, turning a panic into a test failure that shows the input.
fn no_panic<T>(what: &str, input: &dyn Debug, f: impl FnOnce() -> T) -> Result<T, TestCaseError> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|payload| {
        let msg = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "(non-string panic payload)".into());
        TestCaseError::fail(format!("{what} panicked: {msg}\n  input: {input:?}"))
    })
}

/// An error message must be non-empty and name its file.
fn check_message(what: &str, msg: &str, file: &str, input: &dyn Debug) -> Result<(), TestCaseError> {
    if msg.trim().is_empty() || !msg.contains(file) {
        return Err(TestCaseError::fail(format!("{what}: error message {msg:?} is empty or does not name {file:?}\n  input: {input:?}")));
    }
    Ok(())
}

/// Times at which references and playback are evaluated: ordinary, extreme and non-finite.
const TIMES: [f64; 14] = [0.0, -0.0, 0.5, 1.0, 1.5, 3.0, -1.0, 1e-300, 5e-324, 1e300, -1e300, f64::INFINITY, f64::NEG_INFINITY, f64::NAN];

fn eval_everywhere(r: &dyn Reference) -> Vec<RefPoint> {
    TIMES.iter().map(|&t| r.eval(t)).collect()
}

/// A scratch directory (under `target/tmp`) with the files the scenario snippets refer to
/// (`ref.csv`, `cmd.csv`, `w10.json`, `w3.json`); relative paths in fuzzed scenarios resolve
/// against it. Each file is written to a temporary name and renamed, so test processes running
/// at the same time never see a half-written one.
fn fixtures() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("wmr-fuzz");
        std::fs::create_dir_all(&dir).unwrap();
        let put = |name: &str, text: &str| {
            let tmp = dir.join(format!("{name}.{}.tmp", std::process::id()));
            std::fs::write(&tmp, text).unwrap();
            std::fs::rename(&tmp, dir.join(name)).unwrap();
        };
        put("ref.csv", "t,x,y,theta\n0,0,0,0\n1,0.5,0,0\n2,1,0.1,0.1\n3,1.5,0.3,0.3\n");
        put("cmd.csv", "t,left,right\n0,0.5,0.4\n0.5,-0.2,0.3\n1,0,0\n");
        for h in [10, 3] {
            put(&format!("w{h}.json"), &weights::to_json_string(&NnWeights::random(h, 0.5, h as u64), &weights::Meta::new()).unwrap());
        }
        dir
    })
}

/// A fresh file path in the scratch directory (tests run in parallel threads and processes).
fn scratch_file(ext: &str) -> PathBuf {
    static N: AtomicU64 = AtomicU64::new(0);
    fixtures().join(format!("case-{}-{}.{ext}", std::process::id(), N.fetch_add(1, Ordering::Relaxed)))
}

// ---------------------------------------------------------------------------------------------
// Mutations
// ---------------------------------------------------------------------------------------------

/// Numbers and other values substituted for numbers and values.
const VALUES: &[&str] = &[
    "0",
    "-1",
    "1",
    "1e308",
    "-1e308",
    "1.7976931348623157e308",
    "1e-308",
    "5e-324",
    "2.2250738585072014e-308",
    "nan",
    "-nan",
    "inf",
    "-inf",
    "+inf",
    "-0.0",
    "0.0001",
    "1e9",
    "1e12",
    "1e-12",
    "3",
    "64",
    "65",
    "10001",
    "4294967296",
    "2.3283064365386963e-10",
    "9007199254740993",
    "9223372036854775807",
    "-9223372036854775808",
    "18446744073709551615",
    "18446744073709551616",
    "1e400",
    "0x10",
    "0o7",
    "1_000",
    "00",
    "1.",
    ".5",
    "\"é\"",
    "\"日本\"",
    "\"🚀\"",
    "\"\"",
    "\"ref.csv\"",
    "\"cmd.csv\"",
    "\"w10.json\"",
    "\"w3.json\"",
    "\"/\"",
    "\"..\"",
    "\"voltage\"",
    "\"torque\"",
    "\"nn\"",
    "[]",
    "[1.0]",
    "[1.0, 2.0, 3.0, 4.0]",
    "[nan, inf]",
    "{}",
    "{ a = 1 }",
    "true",
    "1979-05-27T07:32:00Z",
    "'''x\ny'''",
];

/// Fragments spliced into the text at a random character position.
const FRAGMENTS: &[&str] = &[
    "é",
    "日本",
    "🚀",
    "\u{200b}",
    "\u{feff}",
    "\r\n",
    "\r",
    "\n",
    "\"",
    "'",
    "[",
    "]",
    "[[",
    "]]",
    "=",
    "#",
    ",",
    ".",
    "-",
    "e",
    "\0",
    "\t",
    "\\",
    "\\u0000",
    "'''",
    "\"\"\"",
    " = 1\n",
    "\né = \"日本\"\n",
];

/// Comment texts (valid in a TOML comment): multi-byte characters and TOML syntax.
const COMMENTS: &[&str] = &["é", "日本", "🚀", "\u{200b}", "ünï ß", "日本語のコメント 🚀é", "#", "=", "[x]", "\"", "'''"];

/// Whole lines or sections inserted between lines: unknown keys, every section and kind, and
/// broken syntax.
const SNIPPETS: &[&str] = &[
    "bogus = 1",
    "é = 1",
    "\"日本\" = \"🚀\"",
    "name = \"🚀 ünïcødé 日本\"",
    "description = \"日本語 é 🚀\"",
    "[bogus]",
    "[robot.bogus]\nx = 1",
    "[[bogus]]",
    "[simulation]\nduration = 1.0",
    "[simulation]\ntorque_limit = 2.0\nlog_every = 7\nmax_speed = 1.0",
    "[simulation]\nplant_step = 0.0005\ncontrol_period = 0.002",
    "[model]\nplatform_mass = 12.0",
    "[model]\nmotors = 3",
    "[model.motors]\nresistance = 1.0",
    "[model.friction]\nviscous = 0.1",
    "[motors]\nresistance = 0.71\ngear_ratio = 38.3",
    "[motors]",
    "[robot]\ncom_offset = -0.1",
    "[robot.friction]\nviscous = 0.1\ncoulomb = 0.2",
    "[initial]\nvelocity = [0.5, 0.1]",
    "[reference]\nkind = \"waypoints\"\npoints = [[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [2.0, 2.0, 1.0]]",
    "[reference]\nkind = \"waypoints\"\npoints = [[0.0, 0.0, 0.0]]",
    "[reference]\nkind = \"csv\"\npath = \"ref.csv\"",
    "[reference]\nkind = \"csv\"\npath = \"cmd.csv\"",
    "[reference]\nkind = \"csv\"\npath = \"missing.csv\"",
    "[reference]\nkind = \"circle\"\nclockwise = true\nradius = 0.5",
    "[reference]\nkind = \"figure_eight\"\namplitude = 1.0\nfrequency = 1.0",
    "[reference]\nkind = \"spiral\"",
    "[[controller]]\nkind = \"kinematic_pd\"\nname = \"pd\"\n[controller.gains]\nkp = 10.0\nkd = 0.5\n[controller.kinematic]\nkx = 1.0",
    "[[controller]]\nkind = \"computed_torque\"\n[controller.gains]\nk4 = [5.0, 5.0]",
    "[[controller]]\nkind = \"nn\"\nname = \"nn_w\"\n[controller.network]\nhidden = 10\nweights = \"w10.json\"",
    "[[controller]]\nkind = \"nn\"\nname = \"nn_bad\"\n[controller.network]\nhidden = 10\nweights = \"w3.json\"",
    "[[controller]]\nkind = \"nn\"\nname = \"nn_r\"\n[controller.network]\nhidden = 3\ninit_scale = 0.5\nseed = 7\n[controller.gains]\nkz = 0.0",
    "[[controller]]\nkind = \"open_loop\"\npath = \"cmd.csv\"",
    "[[controller]]\nkind = \"open_loop\"\nname = \"ol_v\"\npath = \"cmd.csv\"\ninput = \"voltage\"",
    "[[controller]]\nkind = \"open_loop\"\npath = \"ref.csv\"",
    "[[controller]]\nkind = \"teleport\"",
    "[[controller]]\nkind = \"kinematic_pd\"\nname = \"日本\"",
    "[controller.gains]\nkp = 1.0",
    "[[disturbance]]\nkind = \"torque_step\"\namplitude = [1.0, -1.0]\nstart = 0.5\nend = 1.5",
    "[[disturbance]]\nkind = \"torque_pulse\"\namplitude = [2.0, 0.0]\nperiod = 0.4\nwidth = 0.1",
    "[[disturbance]]\nkind = \"torque_sine\"\namplitude = [0.5, 0.5]\nfrequency = 2.0\nphase = 1.0",
    "[[disturbance]]\nkind = \"torque_noise\"\nstd = [0.3, 0.3]\nbandwidth = 5.0\nseed = 3",
    "[[disturbance]]\nkind = \"friction\"\nviscous = 0.1\ncoulomb = 0.1",
    "[[disturbance]]\nkind = \"velocity_jump\"\ntime = 0.5\ndelta = [0.3, -1.0]",
    "[[disturbance]]\nkind = \"pose_jump\"\ntime = 0.2\ndelta = [0.1, 0.1, 3.0]",
    "[[disturbance]]\nkind = \"payload\"\ntime = 0.1\nmass = 5.0\noffset = 0.2\ninertia = 0.1",
    "[[disturbance]]\nkind = \"sensor_noise\"\npose_std = [0.01, 0.01, 0.01]\nvelocity_std = [0.1, 0.1]",
    "[[disturbance]]\nkind = \"delay\"\nticks = 30\nstart = 0.2",
    "[[disturbance]]\nkind = \"earthquake\"",
    "[[controller]",
    "kind = ",
    "= 1",
    "\"unterminated",
    "x = [1, 2",
    "[simulation]\n[simulation]",
    "a.b.c = 1",
    "inf = inf",
    "pose = [1e308, -1e308, nan]",
    "'''",
    "[initial\npose = [0, 0, 0]",
];

/// One structure-aware edit of a text.
#[derive(Clone, Debug)]
enum Op {
    /// Delete a line.
    Delete(Index),
    /// Duplicate a line.
    Duplicate(Index),
    /// Swap two lines.
    Swap(Index, Index),
    /// Replace the n-th number in the text.
    Number(Index, &'static str),
    /// Replace what follows the first `=` (or `:`/`,` for JSON/CSV) on a line.
    Value(Index, &'static str),
    /// Insert a snippet before a line.
    Insert(Index, &'static str),
    /// Insert a fragment at a character position.
    Splice(Index, &'static str),
    /// Cut the text at a character position.
    Truncate(Index),
    /// Append a comment to a line.
    Comment(Index, &'static str),
    /// Turn every `\n` into `\r\n`.
    Crlf,
}

fn op(snippets: &'static [&'static str]) -> impl Strategy<Value = Op> {
    prop_oneof![
        2 => any::<Index>().prop_map(Op::Delete),
        2 => any::<Index>().prop_map(Op::Duplicate),
        1 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Op::Swap(a, b)),
        6 => (any::<Index>(), select(VALUES)).prop_map(|(i, v)| Op::Number(i, v)),
        3 => (any::<Index>(), select(VALUES)).prop_map(|(i, v)| Op::Value(i, v)),
        4 => (any::<Index>(), select(snippets)).prop_map(|(i, s)| Op::Insert(i, s)),
        3 => (any::<Index>(), select(FRAGMENTS)).prop_map(|(i, s)| Op::Splice(i, s)),
        1 => any::<Index>().prop_map(Op::Truncate),
        2 => (any::<Index>(), select(FRAGMENTS)).prop_map(|(i, s)| Op::Comment(i, s)),
        2 => Just(Op::Crlf),
    ]
}

/// Byte ranges of the numbers in `text` (a digit run with sign, point and exponent).
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = b[i].is_ascii_digit() || (b[i] == b'-' && b.get(i + 1).is_some_and(u8::is_ascii_digit));
        let inside_word = i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_');
        if starts && !inside_word {
            let s = i;
            i += 1;
            while i < b.len() && (b[i].is_ascii_digit() || matches!(b[i], b'.' | b'e' | b'E' | b'_' | b'+' | b'-')) {
                i += 1;
            }
            out.push((s, i));
        } else {
            i += 1;
        }
    }
    out
}

/// A char boundary of `text` chosen by `i`.
fn char_pos(text: &str, i: &Index) -> usize {
    let n = text.chars().count();
    text.char_indices().map(|(p, _)| p).chain([text.len()]).nth(i.index(n + 1)).unwrap_or(text.len())
}

fn apply(text: &str, ops: &[Op], value_sep: char) -> String {
    let mut s = text.to_string();
    for o in ops {
        let mut lines: Vec<String> = s.split('\n').map(str::to_string).collect();
        let n = lines.len();
        match o {
            Op::Delete(i) => {
                lines.remove(i.index(n));
            }
            Op::Duplicate(i) => {
                let k = i.index(n);
                lines.insert(k, lines[k].clone());
            }
            Op::Swap(a, b) => lines.swap(a.index(n), b.index(n)),
            Op::Number(i, v) => {
                let nums = numbers(&s);
                if !nums.is_empty() {
                    let (a, b) = nums[i.index(nums.len())];
                    s.replace_range(a..b, v);
                }
                continue;
            }
            Op::Value(i, v) => {
                let l = &mut lines[i.index(n)];
                if let Some(p) = l.find(value_sep) {
                    l.truncate(p + 1);
                    l.push(' ');
                    l.push_str(v);
                }
            }
            Op::Insert(i, snippet) => lines.insert(i.index(n + 1), snippet.to_string()),
            Op::Comment(i, f) => {
                let l = &mut lines[i.index(n)];
                let cr = l.ends_with('\r');
                if cr {
                    l.pop();
                }
                l.push_str(" # ");
                l.push_str(f);
                if cr {
                    l.push('\r');
                }
            }
            Op::Splice(i, f) => {
                let p = char_pos(&s, i);
                s.insert_str(p, f);
                continue;
            }
            Op::Truncate(i) => {
                let p = char_pos(&s, i);
                s.truncate(p);
                continue;
            }
            Op::Crlf => {
                s = s.replace("\r\n", "\n").replace('\n', "\r\n");
                continue;
            }
        }
        s = lines.join("\n");
    }
    s
}

// ---------------------------------------------------------------------------------------------
// TOML-level edits (on the parsed document, so the result is still TOML)
// ---------------------------------------------------------------------------------------------

/// Every key of the scenario format, some unknown ones and some multi-byte ones.
const KEYS: &[&str] = &[
    "name",
    "description",
    "duration",
    "plant_step",
    "control_period",
    "log_every",
    "torque_limit",
    "max_speed",
    "max_yaw_rate",
    "seed",
    "platform_mass",
    "wheel_mass",
    "platform_inertia",
    "wheel_spin_inertia",
    "wheel_yaw_inertia",
    "com_offset",
    "half_track",
    "wheel_radius",
    "friction",
    "viscous",
    "coulomb",
    "smoothing",
    "resistance",
    "inductance",
    "torque_constant",
    "back_emf_constant",
    "gear_ratio",
    "efficiency",
    "voltage_limit",
    "pose",
    "velocity",
    "kind",
    "start",
    "heading",
    "speed",
    "centre",
    "radius",
    "start_angle",
    "clockwise",
    "amplitude",
    "frequency",
    "points",
    "path",
    "kx",
    "ky",
    "ktheta",
    "kp",
    "kd",
    "k4",
    "kv",
    "f",
    "g",
    "kappa",
    "kz",
    "zb",
    "hidden",
    "weights",
    "init_scale",
    "input",
    "period",
    "width",
    "phase",
    "std",
    "bandwidth",
    "time",
    "delta",
    "mass",
    "offset",
    "inertia",
    "pose_std",
    "velocity_std",
    "ticks",
    "end",
    "motors",
    "gains",
    "kinematic",
    "network",
    "model",
    "robot",
    "simulation",
    "initial",
    "reference",
    "controller",
    "disturbance",
    "bogus",
    "é",
    "日本",
    "🚀",
];

/// Values for TOML-level edits, as TOML; whole sections too.
const TOML_VALUES: &[&str] = &[
    "0",
    "-1",
    "1",
    "2",
    "0.5",
    "1.0",
    "1e308",
    "-1e308",
    "1e-308",
    "5e-324",
    "nan",
    "inf",
    "-inf",
    "-0.0",
    "1e12",
    "1e-12",
    "3",
    "64",
    "65",
    "10001",
    "4294967296",
    "2.3283064365386963e-10",
    "9223372036854775807",
    "-9223372036854775808",
    "\"é\"",
    "\"日本🚀\"",
    "\"\"",
    "\"ref.csv\"",
    "\"cmd.csv\"",
    "\"w10.json\"",
    "\"w3.json\"",
    "\"voltage\"",
    "\"torque\"",
    "\"line\"",
    "\"circle\"",
    "\"figure_eight\"",
    "\"waypoints\"",
    "\"csv\"",
    "\"kinematic_pd\"",
    "\"computed_torque\"",
    "\"nn\"",
    "\"open_loop\"",
    "\"torque_step\"",
    "\"delay\"",
    "\"payload\"",
    "[]",
    "[1.0]",
    "[0.0, 1.0]",
    "[1.0, 2.0, 3.0]",
    "[nan, inf]",
    "[1e308, -1e308, 5e-324]",
    "[[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]",
    "[[0.0, 0.0, 0.0], [0.0, 1.0, 1.0]]",
    "[[0.0, 0.0, 0.0], [5e-324, 1.0, 1.0]]",
    "[[-1e308, 0.0, 0.0], [1e308, 1.0, 1.0]]",
    "{}",
    "{ kx = 1e12 }",
    "{ kp = 1e300 }",
    "{ viscous = 1.0 }",
    "{ resistance = 1.0 }",
    "true",
    "1979-05-27T07:32:00Z",
    "[{ kind = \"kinematic_pd\" }, { kind = \"nn\", network = { hidden = 64 } }]",
    "[{ kind = \"delay\", ticks = 10000 }, { kind = \"payload\", mass = 1e308, time = 0.0 }]",
];

#[derive(Clone, Debug)]
enum Seg {
    Key(String),
    At(usize),
}

/// Paths to every value of the document (tables and arrays included), root excluded.
fn paths(v: &toml::Value, here: &mut Vec<Seg>, out: &mut Vec<Vec<Seg>>) {
    match v {
        toml::Value::Table(t) => {
            for (k, x) in t {
                here.push(Seg::Key(k.clone()));
                out.push(here.clone());
                paths(x, here, out);
                here.pop();
            }
        }
        toml::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                here.push(Seg::At(i));
                out.push(here.clone());
                paths(x, here, out);
                here.pop();
            }
        }
        _ => {}
    }
}

fn get_mut<'a>(v: &'a mut toml::Value, path: &[Seg]) -> Option<&'a mut toml::Value> {
    path.iter().try_fold(v, |v, s| match (s, v) {
        (Seg::Key(k), toml::Value::Table(t)) => t.get_mut(k),
        (Seg::At(i), toml::Value::Array(a)) => a.get_mut(*i),
        _ => None,
    })
}

fn toml_value(s: &str) -> toml::Value {
    toml::from_str::<toml::Table>(&format!("x = {s}")).ok().and_then(|mut t| t.remove("x")).unwrap_or_else(|| s.into())
}

/// One edit of the parsed document.
#[derive(Clone, Debug)]
enum Edit {
    /// Replace a value.
    Set(Index, &'static str),
    /// Add (or replace) a key in a table (the root included).
    Add(Index, &'static str, &'static str),
    /// Remove a value.
    Remove(Index),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        5 => (any::<Index>(), select(TOML_VALUES)).prop_map(|(i, v)| Edit::Set(i, v)),
        3 => (any::<Index>(), select(KEYS), select(TOML_VALUES)).prop_map(|(i, k, v)| Edit::Add(i, k, v)),
        2 => any::<Index>().prop_map(Edit::Remove),
    ]
}

/// `text` with `edits` applied to its TOML document (unchanged if it is not TOML or the
/// result cannot be written back).
fn apply_edits(text: &str, edits: &[Edit]) -> String {
    let Ok(table) = toml::from_str::<toml::Table>(text) else {
        return text.to_string();
    };
    let mut doc = toml::Value::Table(table);
    for e in edits {
        let mut all = Vec::new();
        paths(&doc, &mut Vec::new(), &mut all);
        match e {
            Edit::Set(i, v) if !all.is_empty() => {
                if let Some(x) = get_mut(&mut doc, &all[i.index(all.len())]) {
                    *x = toml_value(v);
                }
            }
            Edit::Add(i, k, v) => {
                let mut tables: Vec<&Vec<Seg>> = all.iter().collect();
                let root = Vec::new();
                tables.push(&root);
                let p = tables[i.index(tables.len())].clone();
                if let Some(toml::Value::Table(t)) = get_mut(&mut doc, &p) {
                    t.insert(k.to_string(), toml_value(v));
                }
            }
            Edit::Remove(i) if !all.is_empty() => {
                let p = &all[i.index(all.len())];
                let (last, parent) = p.split_last().unwrap();
                match (get_mut(&mut doc, parent), last) {
                    (Some(toml::Value::Table(t)), Seg::Key(k)) => drop(t.remove(k)),
                    (Some(toml::Value::Array(a)), Seg::At(j)) => drop(a.remove(*j)),
                    _ => {}
                }
            }
            _ => {}
        }
    }
    toml::to_string(&doc).unwrap_or_else(|_| text.to_string())
}

// ---------------------------------------------------------------------------------------------
// Scenario checks
// ---------------------------------------------------------------------------------------------

/// Outcome counts of [`check_scenario`]: refused, accepted, accepted and simulated.
static OUTCOMES: [AtomicU64; 3] = [AtomicU64::new(0), AtomicU64::new(0), AtomicU64::new(0)];

/// With `WMR_FUZZ_STATS` set, prints the outcome counts every 1000 scenarios (how deep the
/// cases reach).
fn count(outcome: usize) {
    OUTCOMES[outcome].fetch_add(1, Ordering::Relaxed);
    let total: u64 = OUTCOMES[..2].iter().map(|c| c.load(Ordering::Relaxed)).sum();
    if outcome < 2 && total.is_multiple_of(1000) && std::env::var_os("WMR_FUZZ_STATS").is_some() {
        let [r, a, s] = [0, 1, 2].map(|i| OUTCOMES[i].load(Ordering::Relaxed));
        eprintln!("scenarios: {total} checked, {r} refused, {a} accepted, {s} simulated");
    }
}

/// Parses scenario text; checks the error, or runs what was accepted. Returns whether it parsed.
fn check_scenario(text: &str) -> Result<bool, TestCaseError> {
    let parsed = no_panic("scenario::parse", &text, || scenario::parse(text, ORIGIN, fixtures().to_path_buf()))?;
    match parsed {
        Err(e) => {
            let msg = no_panic("InputError::to_string", &text, || e.to_string())?;
            check_message("scenario::parse", &msg, ORIGIN, &text)?;
            if let InputError::Invalid { issues, .. } = &e {
                let lines: Vec<&str> = text.split('\n').collect();
                for it in issues {
                    if let Some((l, c)) = it.line {
                        let ok = l >= 1 && l <= lines.len() && c >= 1 && c <= lines[l - 1].len() + 1;
                        prop_assert!(ok, "issue {it:?} points outside the text ({} lines)\n  input: {text:?}", lines.len());
                    }
                }
            }
            count(0);
            Ok(false)
        }
        Ok(loaded) => {
            count(1);
            run_bounded(loaded, &text)?;
            Ok(true)
        }
    }
}

/// Most plant steps simulated per controller in a fuzz case.
const MAX_PLANT_STEPS: u64 = 20_000;

/// Builds and runs every controller of a validated scenario, shortened to at most
/// [`MAX_PLANT_STEPS`] plant steps (and 2000 ticks); checks the statuses and the reference.
fn run_bounded(mut loaded: LoadedScenario, input: &dyn Debug) -> Result<(), TestCaseError> {
    let sim = loaded.scenario.simulation.clone();
    let Some(sub) = sim.substeps() else {
        return Err(TestCaseError::fail(format!("validated scenario has no substeps: {sim:?}\n  input: {input:?}")));
    };
    // The run means what the file says: its control period and tick count.
    if let Ok(setup) = no_panic("Setup::new", input, || wmr_sim::build::setup(&loaded))? {
        let tc = setup.control_period();
        prop_assert!(
            u64::from(setup.substeps) == sub
                && setup.ticks == sim.ticks()
                && setup.ticks <= scenario::MAX_TICKS
                && (tc - sim.control_period).abs() <= 1e-9 * sim.control_period,
            "the run's substeps {} (T_c = {tc}), ticks {} differ from the file's {sub}, {} ({sim:?})\n  input: {input:?}",
            setup.substeps,
            setup.ticks,
            sim.ticks()
        );
    }
    if sub > MAX_PLANT_STEPS / 10 {
        return Ok(()); // too fine to simulate in a fuzz case
    }
    let max_ticks = (MAX_PLANT_STEPS / sub).min(2000);
    if sim.ticks() > max_ticks {
        loaded.scenario.simulation.duration = max_ticks as f64 * sim.control_period;
    }
    let prepared = no_panic("Prepared::new", input, || Prepared::new(loaded))?;
    let p = match prepared {
        Err(e) => {
            // Contents of referenced files are checked only here (e.g. a weight file's width).
            let msg = e.to_string();
            prop_assert!(!msg.trim().is_empty(), "empty error from Prepared::new\n  input: {input:?}");
            return Ok(());
        }
        Ok(p) => p,
    };
    no_panic("reference eval", input, || eval_everywhere(&p.setup.reference))?;
    let opts = RunOptions { csv_dir: None, keep_rows: Some(16) };
    count(2);
    let records = no_panic("Prepared::run_all", input, || p.run_all(&opts))?;
    let records = records.map_err(|e| TestCaseError::fail(format!("run failed: {e}\n  input: {input:?}")))?;
    for r in records {
        check_status(&r.status, input)?;
        no_panic("Metrics::write_csv_row", input, || r.metrics.write_csv_row(&mut Vec::new()))?.ok();
    }
    Ok(())
}

fn check_status(s: &RunStatus, input: &dyn Debug) -> Result<(), TestCaseError> {
    if let RunStatus::Diverged { t, cause, .. } = s {
        prop_assert!(t.is_finite() && !cause.to_string().trim().is_empty(), "bad divergence status {s:?}\n  input: {input:?}");
    }
    Ok(())
}

/// Token soup: random sequences of TOML-ish tokens.
const TOKENS: &[&str] = &[
    "\n",
    "\n",
    "\n",
    " ",
    "=",
    "[",
    "]",
    "[[",
    "]]",
    ".",
    ",",
    "\"",
    "#",
    "{",
    "}",
    "name",
    "kind",
    "simulation",
    "robot",
    "model",
    "motors",
    "initial",
    "reference",
    "controller",
    "disturbance",
    "gains",
    "kinematic",
    "network",
    "friction",
    "duration",
    "plant_step",
    "control_period",
    "points",
    "path",
    "pose",
    "\"line\"",
    "\"circle\"",
    "\"waypoints\"",
    "\"csv\"",
    "\"nn\"",
    "\"open_loop\"",
    "\"delay\"",
    "\"x\"",
    "é",
    "日本",
    "🚀",
    "1",
    "0",
    "-1",
    "1e308",
    "nan",
    "inf",
    "0.5",
    "true",
    "\r\n",
    "'",
];

// ---------------------------------------------------------------------------------------------
// Scenario properties
// ---------------------------------------------------------------------------------------------

proptest! {
    #![proptest_config(config(1.0))]

    /// Arbitrary bytes (lossily decoded) never make the scenario parser panic.
    #[test]
    fn scenario_arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        check_scenario(&String::from_utf8_lossy(&bytes))?;
    }

    /// Random sequences of TOML tokens.
    #[test]
    fn scenario_token_soup(tokens in proptest::collection::vec(select(TOKENS), 0..80)) {
        check_scenario(&tokens.concat())?;
    }
}

/// Built-in scenario `which` with the `extra` sections appended, then the value `edits` and the
/// text `ops` applied.
fn mutated_builtin(which: usize, extra: &[&str], edits: &[Edit], ops: &[Op]) -> String {
    let mut text = BUILTIN[which].1.to_string();
    for e in extra {
        text.push('\n');
        text.push_str(e);
        text.push('\n');
    }
    let text = if edits.is_empty() { text } else { apply_edits(&text, edits) };
    apply(&text, ops, '=')
}

proptest! {
    #![proptest_config(config(2.0))]

    /// Built-in scenarios with extra sections and up to 6 edits: parse, and run what is valid.
    #[test]
    fn scenario_mutated_builtin(
        which in 0..BUILTIN.len(),
        extra in proptest::collection::vec(select(SNIPPETS), 0..3),
        edits in proptest::collection::vec(edit(), 0..4),
        ops in proptest::collection::vec(op(SNIPPETS), 0..4),
    ) {
        check_scenario(&mutated_builtin(which, &extra, &edits, &ops))?;
    }
}

proptest! {
    #![proptest_config(config(1.0))]

    /// Line endings do not matter: a TOML document with `\n` and the same with `\r\n` give the
    /// same verdict, with the same keys at the same lines (also a second route to byte-offset
    /// bugs in the error locator, since every line shifts by one byte more than the last).
    #[test]
    fn scenario_crlf_same_errors(
        which in 0..BUILTIN.len(),
        edits in proptest::collection::vec(edit(), 1..4),
        comments in proptest::collection::vec((any::<Index>(), select(COMMENTS)), 0..4),
    ) {
        let mut text = apply_edits(BUILTIN[which].1, &edits);
        let ops: Vec<Op> = comments.into_iter().map(|(i, f)| Op::Comment(i, f)).collect();
        text = apply(&text, &ops, '=');
        prop_assume!(!text.contains('\r') && toml::from_str::<toml::Table>(&text).is_ok());
        let crlf = text.replace('\n', "\r\n");
        let verdict = |t: &str| -> Result<Vec<(String, Option<usize>)>, TestCaseError> {
            let r = no_panic("scenario::parse", &t, || scenario::parse(t, ORIGIN, fixtures().to_path_buf()))?;
            Ok(match r {
                Ok(_) => Vec::new(),
                Err(InputError::Invalid { issues, .. }) => issues.into_iter().map(|i| (i.key, i.line.map(|l| l.0))).collect(),
                Err(e) => vec![(e.to_string(), None)],
            })
        };
        let (lf, cr) = (verdict(&text)?, verdict(&crlf)?);
        prop_assert_eq!(lf, cr, "LF and CRLF versions differ\n  input: {:?}", crlf);
    }
}

// ---------------------------------------------------------------------------------------------
// Random valid scenarios (the numerical side)
// ---------------------------------------------------------------------------------------------

fn log_uniform(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    (lo.ln()..hi.ln()).prop_map(f64::exp)
}

/// `[robot]`, optionally `[motors]` and `[model]`, in range.
fn robot_sections() -> impl Strategy<Value = String> {
    (
        (log_uniform(2.0, 200.0), log_uniform(0.05, 5.0), log_uniform(0.05, 10.0), -0.2..0.2f64),
        (log_uniform(0.05, 0.8), log_uniform(0.02, 0.4), log_uniform(1e-4, 0.05), 0.0..1.0f64),
        (0.0..0.3f64, 0.0..0.3f64),
        proptest::option::of((log_uniform(0.1, 5.0), 0.0..0.01f64, log_uniform(0.005, 0.1), log_uniform(5.0, 80.0), 0.5..=1.0f64)),
        proptest::option::of((log_uniform(0.5, 2.0), -0.1..0.1f64)),
    )
        .prop_map(|((mc, mw, ic, d), (l, r, iw, yaw_frac), (visc, coul), motors, model)| {
            let mut s = format!(
                "[robot]\nplatform_mass = {mc:?}\nwheel_mass = {mw:?}\nplatform_inertia = {ic:?}\ncom_offset = {d:?}\n\
                 half_track = {l:?}\nwheel_radius = {r:?}\nwheel_spin_inertia = {iw:?}\nwheel_yaw_inertia = {:?}\n\
                 [robot.friction]\nviscous = {visc:?}\ncoulomb = {coul:?}\n",
                iw * yaw_frac.max(1e-3)
            );
            if let Some((res, ind, k, n, eff)) = motors {
                s += &format!(
                    "[motors]\nresistance = {res:?}\ninductance = {ind:?}\ntorque_constant = {k:?}\nback_emf_constant = {k:?}\n\
                     gear_ratio = {n:?}\nefficiency = {eff:?}\nvoltage_limit = 24.0\n"
                );
            }
            if let Some((scale, dd)) = model {
                s += &format!("[model]\nplatform_mass = {:?}\ncom_offset = {:?}\n", mc * scale, d + dd);
            }
            s
        })
}

fn reference_section() -> impl Strategy<Value = String> {
    prop_oneof![
        (-5.0..5.0f64, -5.0..5.0f64, -4.0..4.0f64, log_uniform(0.01, 3.0))
            .prop_map(|(x, y, h, v)| format!("[reference]\nkind = \"line\"\nstart = [{x:?}, {y:?}]\nheading = {h:?}\nspeed = {v:?}\n")),
        (log_uniform(0.1, 10.0), log_uniform(0.01, 3.0), -4.0..4.0f64, any::<bool>()).prop_map(|(r, v, a, cw)| format!(
            "[reference]\nkind = \"circle\"\nradius = {r:?}\nspeed = {v:?}\nstart_angle = {a:?}\nclockwise = {cw}\n"
        )),
        (log_uniform(0.1, 10.0), log_uniform(0.01, 3.0))
            .prop_map(|(a, w)| format!("[reference]\nkind = \"figure_eight\"\namplitude = {a:?}\nfrequency = {w:?}\n")),
        proptest::collection::vec((log_uniform(0.01, 2.0), -3.0..3.0f64, -3.0..3.0f64), 2..8).prop_map(|pts| {
            let mut t = 0.0;
            let rows: Vec<String> = pts
                .iter()
                .enumerate()
                .map(|(i, (dt, x, y))| {
                    if i > 0 {
                        t += dt;
                    }
                    format!("[{t:?}, {x:?}, {y:?}]")
                })
                .collect();
            format!("[reference]\nkind = \"waypoints\"\npoints = [{}]\n", rows.join(", "))
        }),
        Just("[reference]\nkind = \"csv\"\npath = \"ref.csv\"\n".to_string()),
    ]
}

fn kinematic(lo: f64, hi: f64) -> impl Strategy<Value = String> {
    (log_uniform(lo, hi), log_uniform(lo, hi), log_uniform(lo, hi))
        .prop_map(|(kx, ky, kt)| format!("[controller.kinematic]\nkx = {kx:?}\nky = {ky:?}\nktheta = {kt:?}\n"))
}

/// One `[[controller]]` with gains drawn log-uniformly from `[lo, hi]`.
fn controller(lo: f64, hi: f64, with_open_loop: bool) -> BoxedStrategy<String> {
    let pd = (kinematic(lo, hi), log_uniform(lo, hi), log_uniform(lo, hi))
        .prop_map(|(k, kp, kd)| format!("[[controller]]\nkind = \"kinematic_pd\"\n{k}[controller.gains]\nkp = {kp:?}\nkd = {kd:?}\n"));
    let ct = (kinematic(lo, hi), log_uniform(lo, hi), log_uniform(lo, hi))
        .prop_map(|(k, a, b)| format!("[[controller]]\nkind = \"computed_torque\"\n{k}[controller.gains]\nk4 = [{a:?}, {b:?}]\n"));
    let nn = (kinematic(lo, hi), (log_uniform(lo, hi), log_uniform(lo, hi), log_uniform(1e-3, 100.0)), 1..=64usize, any::<u64>()).prop_map(
        |(k, (kv0, kv1, f), h, seed)| {
            format!(
                "[[controller]]\nkind = \"nn\"\n{k}[controller.gains]\nkv = [{kv0:?}, {kv1:?}]\nf = {f:?}\ng = {:?}\n\
                 [controller.network]\nhidden = {h}\nseed = {seed}\n",
                f / 10.0
            )
        },
    );
    if with_open_loop {
        prop_oneof![pd, ct, nn, Just("[[controller]]\nkind = \"open_loop\"\npath = \"cmd.csv\"\n".to_string())].boxed()
    } else {
        prop_oneof![pd, ct, nn].boxed()
    }
}

/// One `[[disturbance]]` of any kind, inside a run of `duration` s.
fn disturbance(duration: f64) -> impl Strategy<Value = String> {
    let amp = || (-3.0..3.0f64, -3.0..3.0f64);
    let start = move || 0.0..duration * 0.9;
    prop_oneof![
        (amp(), start()).prop_map(|((a, b), s)| format!("kind = \"torque_step\"\namplitude = [{a:?}, {b:?}]\nstart = {s:?}\n")),
        (amp(), log_uniform(0.01, 1.0), 0.01..0.99f64).prop_map(|((a, b), p, w)| format!(
            "kind = \"torque_pulse\"\namplitude = [{a:?}, {b:?}]\nperiod = {p:?}\nwidth = {:?}\n",
            p * w
        )),
        (amp(), log_uniform(0.01, 100.0), -4.0..4.0f64)
            .prop_map(|((a, b), f, ph)| format!("kind = \"torque_sine\"\namplitude = [{a:?}, {b:?}]\nfrequency = {f:?}\nphase = {ph:?}\n")),
        (0.0..1.0f64, 0.0..1.0f64, log_uniform(0.01, 100.0), any::<u64>())
            .prop_map(|(a, b, bw, seed)| format!("kind = \"torque_noise\"\nstd = [{a:?}, {b:?}]\nbandwidth = {bw:?}\nseed = {seed}\n")),
        (0.0..1.0f64, 0.0..1.0f64, log_uniform(0.001, 1.0))
            .prop_map(|(v, c, s)| format!("kind = \"friction\"\nviscous = {v:?}\ncoulomb = {c:?}\nsmoothing = {s:?}\n")),
        (start(), -1.0..1.0f64, -3.0..3.0f64)
            .prop_map(|(t, a, b)| format!("kind = \"velocity_jump\"\ntime = {t:?}\ndelta = [{a:?}, {b:?}]\n")),
        (start(), -1.0..1.0f64, -1.0..1.0f64, -4.0..4.0f64)
            .prop_map(|(t, a, b, c)| format!("kind = \"pose_jump\"\ntime = {t:?}\ndelta = [{a:?}, {b:?}, {c:?}]\n")),
        (start(), log_uniform(0.1, 50.0), -0.3..0.3f64, 0.0..0.5f64)
            .prop_map(|(t, m, o, i)| format!("kind = \"payload\"\ntime = {t:?}\nmass = {m:?}\noffset = {o:?}\ninertia = {i:?}\n")),
        (0.0..0.05f64, 0.0..0.2f64, any::<u64>()).prop_map(|(p, v, seed)| format!(
            "kind = \"sensor_noise\"\npose_std = [{p:?}, {p:?}, {p:?}]\nvelocity_std = [{v:?}, {v:?}]\nseed = {seed}\n"
        )),
        (1..=10_000u32, start()).prop_map(|(k, s)| format!("kind = \"delay\"\nticks = {k}\nstart = {s:?}\n")),
    ]
}

/// A whole valid scenario of at most 2 s, with controllers of gains in `[lo, hi]`.
fn valid_scenario(lo: f64, hi: f64, with_open_loop: bool) -> impl Strategy<Value = String> {
    (0.05..2.0f64, select(&[1e-3, 5e-4, 2e-3][..]), 1..=4u32, any::<u64>(), proptest::option::of(log_uniform(0.1, 100.0)))
        .prop_flat_map(move |(duration, h, n, seed, limit)| {
            // A whole number of control periods (validation refuses any other duration).
            let duration = (duration / (h * n as f64)).round().max(1.0) * (h * n as f64);
            (
                robot_sections(),
                (-1.0..1.0f64, -1.0..1.0f64, -4.0..4.0f64, -1.0..1.0f64, -1.0..1.0f64),
                reference_section(),
                proptest::collection::vec(controller(lo, hi, with_open_loop), 1..4),
                proptest::collection::vec(disturbance(duration), 0..4),
            )
                .prop_map(move |(robot, (x, y, th, v, w), reference, controllers, disturbances)| {
                    let mut s = format!(
                        "name = \"random\"\n[simulation]\nduration = {duration:?}\nplant_step = {h:?}\ncontrol_period = {:?}\nseed = {seed}\n",
                        h * n as f64
                    );
                    if let Some(l) = limit {
                        s += &format!("torque_limit = {l:?}\n");
                    }
                    s += &robot;
                    s += &format!("[initial]\npose = [{x:?}, {y:?}, {th:?}]\nvelocity = [{v:?}, {w:?}]\n");
                    s += &reference;
                    for (i, c) in controllers.iter().enumerate() {
                        s += &c.replacen('\n', &format!("\nname = \"c{i}\"\n"), 1);
                    }
                    for d in &disturbances {
                        s += "[[disturbance]]\n";
                        s += d;
                    }
                    s
                })
        })
}

proptest! {
    #![proptest_config(config(0.25))]

    /// Random valid scenarios (in-range robots, gains, references, disturbances) parse and run
    /// ≤ 2 s without a panic, ending completed or diverged with a finite time and a cause.
    #[test]
    fn random_valid_scenarios_run(text in valid_scenario(0.05, 500.0, true)) {
        let loaded = no_panic("scenario::parse", &text, || scenario::parse(&text, ORIGIN, fixtures().to_path_buf()))?;
        let loaded = loaded.map_err(|e| TestCaseError::fail(format!("a valid scenario was refused: {e}\n  input: {text:?}")))?;
        run_bounded(loaded, &text)?;
    }

    /// Absurd but valid gains (≥ 1e9) with the robot off the reference diverge: no panic, no hang.
    #[test]
    fn absurd_gains_diverge(text in valid_scenario(1e9, 1e300, false)) {
        let text = text.replace("torque_limit", "# torque_limit");
        let loaded = no_panic("scenario::parse", &text, || scenario::parse(&text, ORIGIN, fixtures().to_path_buf()))?;
        let mut loaded = loaded.map_err(|e| TestCaseError::fail(format!("a valid scenario was refused: {e}\n  input: {text:?}")))?;
        // Ideal actuators: DC motors saturate at their voltage limit, which legitimately keeps
        // a run with absurd gains bounded.
        loaded.scenario.initial.pose[1] += 0.5;
        (loaded.scenario.motors, loaded.model_motors) = (None, None);
        let p = no_panic("Prepared::new", &text, || Prepared::new(loaded))?;
        let p = p.map_err(|e| TestCaseError::fail(format!("{e}\n  input: {text:?}")))?;
        let records = no_panic("Prepared::run_all", &text, || p.run_all(&RunOptions::default()))?;
        for r in records.map_err(|e| TestCaseError::fail(format!("{e}")))? {
            check_status(&r.status, &text)?;
            prop_assert!(matches!(r.status, RunStatus::Diverged { .. }), "{} with absurd gains: {}\n  input: {text:?}", r.name, r.status);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Weight files
// ---------------------------------------------------------------------------------------------

fn check_weights(text: &str) -> Result<(), TestCaseError> {
    let r = no_panic("weights::from_json_str", &text, || weights::from_json_str("fuzz.json", text))?;
    match r {
        Err(e) => check_message("weights::from_json_str", &e.to_string(), "fuzz.json", &text),
        Ok(w) => {
            prop_assert!((1..=64).contains(&w.hidden), "accepted hidden = {}\n  input: {text:?}", w.hidden);
            let finite = w.v[..w.hidden].iter().flatten().chain(w.w_rows().flatten()).all(|x| x.is_finite());
            prop_assert!(finite, "accepted a non-finite weight\n  input: {text:?}");
            // What is accepted round-trips exactly.
            let back = weights::to_json_string(&w, &weights::Meta::new()).map_err(|e| TestCaseError::fail(e.to_string()))?;
            let again = weights::from_json_str("back.json", &back).map_err(|e| TestCaseError::fail(e.to_string()))?;
            prop_assert_eq!(again, w);
            Ok(())
        }
    }
}

/// JSON numbers and values substituted in weight files.
const JSON_VALUES: &[&str] = &[
    "0",
    "-0",
    "-0.0",
    "1e308",
    "-1e308",
    "1e309",
    "1e-400",
    "5e-324",
    "NaN",
    "Infinity",
    "-Infinity",
    "null",
    "true",
    "\"1\"",
    "[]",
    "{}",
    "18446744073709551616",
    "-9223372036854775809",
    "65",
    "0",
    "1.0",
    "2.5",
    "1e2",
    "\"é\"",
    "\"日本🚀\"",
    "[[1,2]]",
];
const JSON_SNIPPETS: &[&str] = &[
    "\"bogus\": 1,",
    "\"é\": \"日本\",",
    "\"meta\": {\"🚀\": [1, {\"a\": null}]},",
    "\"hidden\": 3,",
    "\"version\": 2,",
    "{",
    "}",
    "[",
    "]",
    ",",
    "\"",
    "[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[",
];

proptest! {
    #![proptest_config(config(1.0))]

    #[test]
    fn weights_arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        check_weights(&String::from_utf8_lossy(&bytes))?;
    }

    /// Valid weight files of any width, with up to 5 edits.
    #[test]
    fn weights_mutated(h in 1..=64usize, scale in log_uniform(1e-3, 1e3), seed in any::<u64>(), ops in proptest::collection::vec(prop_oneof![
        6 => (any::<Index>(), select(JSON_VALUES)).prop_map(|(i, v)| Op::Number(i, v)),
        2 => (any::<Index>(), select(JSON_VALUES)).prop_map(|(i, v)| Op::Value(i, v)),
        2 => any::<Index>().prop_map(Op::Delete),
        2 => any::<Index>().prop_map(Op::Duplicate),
        1 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Op::Swap(a, b)),
        2 => (any::<Index>(), select(JSON_SNIPPETS)).prop_map(|(i, s)| Op::Insert(i, s)),
        2 => (any::<Index>(), select(FRAGMENTS)).prop_map(|(i, s)| Op::Splice(i, s)),
        1 => any::<Index>().prop_map(Op::Truncate),
        1 => Just(Op::Crlf),
    ], 0..5)) {
        let mut meta = weights::Meta::new();
        meta.insert("trained_on".into(), "日本/🚀.csv".into());
        let text = weights::to_json_string(&NnWeights::random(h, scale, seed), &meta).unwrap();
        check_weights(&apply(&text, &ops, ':'))?;
    }
}

// ---------------------------------------------------------------------------------------------
// CSV readers
// ---------------------------------------------------------------------------------------------

fn check_open_loop(bytes: &[u8]) -> Result<(), TestCaseError> {
    let shown = String::from_utf8_lossy(bytes);
    let r =
        no_panic("OpenLoop::from_reader", &shown, || OpenLoop::from_reader("fuzz_cmd.csv", bytes, wmr_sim::open_loop::Channel::Torque))?;
    match r {
        Err(e) => check_message("OpenLoop::from_reader", &e.to_string(), "fuzz_cmd.csv", &shown),
        Ok(mut o) => no_panic("OpenLoop::value_at", &shown, || {
            for &t in TIMES.iter().chain(TIMES.iter().rev()) {
                o.value_at(t);
                let input =
                    ControlInput { t, dt: 1e-3, pose: Pose::new(0.0, 0.0, 0.0), nu: Default::default(), reference: RefPoint::default() };
                o.step(&input);
            }
        }),
    }
}

fn check_sampled(bytes: &[u8]) -> Result<(), TestCaseError> {
    let shown = String::from_utf8_lossy(bytes);
    let r = no_panic("SampledReference::from_reader", &shown, || SampledReference::from_reader("fuzz_ref.csv", bytes))?;
    match r {
        Err(e) => check_message("SampledReference::from_reader", &e.to_string(), "fuzz_ref.csv", &shown),
        Ok(s) => {
            let spline = s.spline();
            let (t0, t1) = (spline.start_time(), spline.end_time());
            let mut ts: Vec<f64> = TIMES.to_vec();
            ts.extend(spline.times());
            ts.extend([t0 + 0.5 * (t1 - t0), t0 - 1.0, t1 + 1.0]);
            no_panic("SampledReference::eval", &shown, || {
                ts.iter().for_each(|&t| {
                    std::hint::black_box(s.eval(t));
                })
            })
        }
    }
}

fn check_training(bytes: &[u8]) -> Result<(), TestCaseError> {
    let shown = String::from_utf8_lossy(bytes);
    let path = scratch_file("csv");
    std::fs::write(&path, bytes).unwrap();
    let r = no_panic("log::read_training_columns", &shown, || wmr_sim::log::read_training_columns(&path));
    let _ = std::fs::remove_file(&path);
    let name = path.file_name().unwrap().to_string_lossy().into_owned();
    match r? {
        Err(e) => check_message("log::read_training_columns", &e.to_string(), &name, &shown),
        Ok(rows) => {
            let finite = rows.iter().all(|r| [r.t, r.nu[0], r.nu[1], r.torque[0], r.torque[1]].iter().all(|x| x.is_finite()));
            prop_assert!(finite, "non-finite training row accepted\n  input: {shown:?}");
            Ok(())
        }
    }
}

/// CSV fields substituted into valid files.
const CSV_FIELDS: &[&str] = &[
    "",
    " ",
    "0",
    "-0",
    "-0.0",
    "1",
    "1e308",
    "-1e308",
    "1e309",
    "5e-324",
    "1e-320",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "infinity",
    "+1",
    "1e",
    "0x10",
    "1_000",
    "1,5",
    "é",
    "日本",
    "🚀",
    "\"1\"",
    "#",
    "1.7976931348623157e308",
    "9007199254740993",
];
const CSV_LINES: &[&str] = &[
    "",
    "# comment é",
    "t,x,y",
    "t,x,y,theta",
    "t,left,right",
    "t_s,v_mps,omega_radps,tau_r_Nm,tau_l_Nm",
    "\u{feff}t,x,y",
    "0,0,0",
    "0,0,0,0",
    "1e308,0,0",
    "-1e308,0,0",
    "5e-324,0,0",
    "1,1,1,1,1",
    ",,",
    "日本,🚀,é",
    "\r",
];

/// A valid CSV: `header`, then `rows` rows of `cols` numbers with increasing first column.
fn csv_text(header: &str, cols: usize, rows: &[(f64, Vec<f64>)]) -> String {
    let mut s = format!("{header}\n");
    let mut t = 0.0;
    for (dt, v) in rows {
        t += dt;
        let fields: Vec<String> = std::iter::once(t).chain(v.iter().copied()).take(cols).map(|x| format!("{x}")).collect();
        s += &fields.join(",");
        s.push('\n');
    }
    s
}

fn csv_rows() -> impl Strategy<Value = Vec<(f64, Vec<f64>)>> {
    proptest::collection::vec((log_uniform(1e-3, 2.0), proptest::collection::vec(-5.0..5.0f64, 5)), 1..12)
}

fn csv_ops() -> impl Strategy<Value = Vec<Op>> {
    proptest::collection::vec(
        prop_oneof![
            5 => (any::<Index>(), select(CSV_FIELDS)).prop_map(|(i, v)| Op::Number(i, v)),
            2 => (any::<Index>(), select(CSV_FIELDS)).prop_map(|(i, v)| Op::Value(i, v)),
            2 => any::<Index>().prop_map(Op::Delete),
            2 => any::<Index>().prop_map(Op::Duplicate),
            2 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Op::Swap(a, b)),
            2 => (any::<Index>(), select(CSV_LINES)).prop_map(|(i, s)| Op::Insert(i, s)),
            2 => (any::<Index>(), select(FRAGMENTS)).prop_map(|(i, s)| Op::Splice(i, s)),
            1 => any::<Index>().prop_map(Op::Truncate),
            1 => Just(Op::Crlf),
        ],
        0..5,
    )
}

proptest! {
    #![proptest_config(config(1.0))]

    #[test]
    fn csv_arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        check_open_loop(&bytes)?;
        check_sampled(&bytes)?;
        check_training(&bytes)?;
    }

    #[test]
    fn open_loop_csv_mutated(rows in csv_rows(), ops in csv_ops()) {
        check_open_loop(apply(&csv_text("t,left,right", 3, &rows), &ops, ',').as_bytes())?;
    }

    #[test]
    fn sampled_csv_mutated(theta in any::<bool>(), rows in csv_rows(), ops in csv_ops()) {
        let (header, cols) = if theta { ("t,x,y,theta", 4) } else { ("t,x,y", 3) };
        check_sampled(apply(&csv_text(header, cols, &rows), &ops, ',').as_bytes())?;
    }

    #[test]
    fn training_csv_mutated(rows in csv_rows(), ops in csv_ops()) {
        let text = csv_text("t_s,x_m,v_mps,omega_radps,tau_r_Nm,tau_l_Nm", 6, &rows);
        check_training(apply(&text, &ops, ',').as_bytes())?;
    }
}

// ---------------------------------------------------------------------------------------------
// Splines over arbitrary f64s
// ---------------------------------------------------------------------------------------------

/// Any f64, with the special values over-represented.
fn nasty_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => any::<f64>(),
        3 => -10.0..10.0f64,
        2 => select(&[
            0.0, -0.0, 1.0, -1.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY, f64::MAX, f64::MIN, f64::MIN_POSITIVE, 5e-324, -5e-324,
            1e308, -1e308, 1e-300, 1e16, 9007199254740993.0,
        ][..]),
    ]
}

/// Times that are increasing more often than not: cumulative sums of nasty steps.
fn times_from_steps(start: f64, steps: &[f64]) -> Vec<f64> {
    let mut t = start;
    std::iter::once(start)
        .chain(steps.iter().map(|d| {
            t += d.abs();
            t
        }))
        .collect()
}

fn end_condition() -> impl Strategy<Value = EndCondition> {
    prop_oneof![
        Just(EndCondition::NotAKnot),
        Just(EndCondition::Natural),
        (nasty_f64(), nasty_f64()).prop_map(|(a, b)| EndCondition::Clamped([a, b])),
    ]
}

proptest! {
    #![proptest_config(config(1.0))]

    /// Arbitrary f64 waypoints (NaN, ±∞, subnormals, huge, duplicates): `Err` or a spline that
    /// evaluates anywhere without a panic.
    #[test]
    fn spline_arbitrary_f64(
        increasing in any::<bool>(),
        start in nasty_f64(),
        ts in proptest::collection::vec(nasty_f64(), 0..10),
        xs in proptest::collection::vec(nasty_f64(), 0..10),
        ys in proptest::collection::vec(nasty_f64(), 0..10),
        same_len in any::<bool>(),
        a in end_condition(),
        b in end_condition(),
    ) {
        let mut t = if increasing { times_from_steps(start, &ts) } else { ts.clone() };
        let (mut x, mut y) = (xs.clone(), ys.clone());
        if same_len {
            let n = t.len();
            x.resize(n, 0.5);
            y.resize(n, -0.5);
        }
        t.truncate(t.len().max(x.len().min(y.len())));
        let input = (&t, &x, &y, a, b);
        let r = no_panic("WaypointSpline::with_end_conditions", &input, || WaypointSpline::with_end_conditions(&t, &x, &y, a, b))?;
        match r {
            Err(e) => prop_assert!(!e.to_string().is_empty()),
            Ok(s) => {
                let mut at: Vec<f64> = TIMES.to_vec();
                at.extend(&t);
                at.extend(t.windows(2).map(|w| 0.5 * w[0] + 0.5 * w[1]));
                no_panic("WaypointSpline::eval", &input, || at.iter().for_each(|&t| { std::hint::black_box((s.eval(t), s.flat(t))); }))?;
            }
        }
    }
}

proptest! {
    #![proptest_config(config(1.0))]

    /// Moderate waypoints (steps 1 ms … 1000 s, coordinates within ±10⁶ m, any end condition
    /// with moderate velocities) give a spline that is finite everywhere, outside its span too.
    #[test]
    fn spline_moderate_values_are_finite(
        start in -1e3..1e3f64,
        pts in proptest::collection::vec((log_uniform(1e-3, 1e3), -1e6..1e6f64, -1e6..1e6f64), 2..12),
        ends in (0..3usize, 0..3usize, -1e3..1e3f64, -1e3..1e3f64),
    ) {
        let steps: Vec<f64> = pts[1..].iter().map(|p| p.0).collect();
        let t = times_from_steps(start, &steps);
        let x: Vec<f64> = pts.iter().map(|p| p.1).collect();
        let y: Vec<f64> = pts.iter().map(|p| p.2).collect();
        let cond = |k: usize| [EndCondition::NotAKnot, EndCondition::Natural, EndCondition::Clamped([ends.2, ends.3])][k];
        let (a, b) = (cond(ends.0), cond(ends.1));
        let input = (&t, &x, &y, a, b);
        let s = no_panic("WaypointSpline::with_end_conditions", &input, || WaypointSpline::with_end_conditions(&t, &x, &y, a, b))?;
        let s = s.map_err(|e| TestCaseError::fail(format!("refused: {e}\n  input: {input:?}")))?;
        let mut at: Vec<f64> = t.clone();
        at.extend(t.windows(2).map(|w| 0.5 * w[0] + 0.5 * w[1]));
        at.extend([t[0] - 1.0, t[t.len() - 1] + 1.0, -1e300, 1e300]);
        for &tt in &at {
            let r = s.eval(tt);
            let v = [r.pose.x, r.pose.y, r.pose.theta, r.v, r.omega, r.v_dot, r.omega_dot];
            prop_assert!(v.iter().all(|x| x.is_finite()), "non-finite reference {r:?} at t = {tt}\n  input: {input:?}");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Sweep axes (issue 9): overlapping key paths, random draws
// ---------------------------------------------------------------------------------------------

/// Every key path of the built-in `line` scenario's full table (as a sweep sees its base),
/// with the value there: tables by key, arrays by index. The scenario's `name` is left out (no
/// axis may set it).
fn base_paths() -> &'static (Vec<(String, toml::Value)>, LoadedScenario) {
    static PATHS: OnceLock<(Vec<(String, toml::Value)>, LoadedScenario)> = OnceLock::new();
    PATHS.get_or_init(|| {
        fn walk(prefix: &str, v: &toml::Value, out: &mut Vec<(String, toml::Value)>) {
            if !prefix.is_empty() {
                out.push((prefix.to_string(), v.clone()));
            }
            match v {
                toml::Value::Table(t) => {
                    for (k, x) in t {
                        walk(&if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") }, x, out);
                    }
                }
                toml::Value::Array(a) => {
                    for (i, x) in a.iter().enumerate() {
                        walk(&format!("{prefix}[{i}]"), x, out);
                    }
                }
                _ => {}
            }
        }
        let loaded = scenario::load_any("line").unwrap();
        let table = wmr_sim::edit::scenario_table(&loaded).unwrap();
        let mut out = Vec::new();
        walk("", &toml::Value::Table(table), &mut out);
        out.retain(|(k, _)| k != "name");
        (out, loaded)
    })
}

/// The prefixes of a key path, segment-wise (`a.b[1]` → `a`, `a.b`, `a.b[1]`).
fn path_prefixes(path: &str) -> Vec<String> {
    let mut out = Vec::new();
    for (i, c) in path.char_indices() {
        if c == '.' || c == '[' {
            out.push(path[..i].to_string());
        }
    }
    out.push(path.to_string());
    out
}

/// Whether two key paths overlap, segment-wise (one a prefix of the other, or equal): the
/// property's own statement of the rule `KeyPath::overlaps` implements.
fn paths_overlap(a: &str, b: &str) -> bool {
    let (a, b) = (wmr_sim::edit::KeyPath::parse(a).unwrap(), wmr_sim::edit::KeyPath::parse(b).unwrap());
    let n = a.segments().len().min(b.segments().len());
    a.segments()[..n] == b.segments()[..n]
}

/// A sweep over the `line` built-in: `others` non-overlapping axes plus the pair `(a, b)` at
/// positions `(ia, ib)`, every axis a one-value grid holding the base's own value at its key
/// (so every axis alone is valid).
fn overlap_sweep(pair: (&str, &str), others: &[&str], at: (usize, usize)) -> String {
    let values = &base_paths().0;
    let value_at = |k: &str| values.iter().find(|(p, _)| p == k).map(|(_, v)| v.clone()).unwrap();
    let mut keys: Vec<&str> = others.to_vec();
    let (ia, ib) = (at.0.min(keys.len()), at.1.min(keys.len() + 1));
    keys.insert(ia, pair.0);
    keys.insert(ib.max(ia + 1), pair.1);
    let mut s = String::from("base = 'line'\n");
    for (i, k) in keys.iter().enumerate() {
        let v = toml::Value::Array(vec![value_at(k)]);
        s += &format!("[[axis]]\nkey = \"{k}\"\nname = \"a{i}\"\nvalues = {v}\n");
    }
    s
}

proptest! {
    #![proptest_config(config(1.0))]

    /// Any two axes whose key paths overlap (equal, or one a segment-wise prefix of the other:
    /// `robot` / `robot.platform_mass`, `controller[1].gains.k4` / `…k4[0]`), among other
    /// axes that do not, make the sweep a bad-input error on the later one, naming the earlier
    /// one (its index, key and line).
    #[test]
    fn overlapping_sweep_axes_are_refused_naming_both(
        p in any::<Index>(), q in any::<Index>(), swap in any::<bool>(),
        others in proptest::collection::vec(any::<Index>(), 0..4), at in (0..5usize, 0..6usize),
    ) {
        let paths = &base_paths().0;
        let long = &paths[p.index(paths.len())].0;
        let prefixes = path_prefixes(long);
        let short = &prefixes[q.index(prefixes.len())];
        let (a, b) = if swap { (long.as_str(), short.as_str()) } else { (short.as_str(), long.as_str()) };
        prop_assert!(paths_overlap(a, b) && paths_overlap(b, a));
        let mut rest: Vec<&str> = Vec::new();
        for o in &others {
            let k = paths[o.index(paths.len())].0.as_str();
            if !paths_overlap(k, a) && !paths_overlap(k, b) && rest.iter().all(|r| !paths_overlap(r, k)) {
                rest.push(k);
            }
        }
        let text = overlap_sweep((a, b), &rest, at);
        let r = no_panic("Sweep::parse", &text, || wmr_sim::sweep::Sweep::parse(&text, "s.toml", Path::new(".")))?;
        let msg = match r {
            Ok(_) => return Err(TestCaseError::fail(format!("overlapping axes {a:?} and {b:?} accepted\n  input: {text:?}"))),
            Err(e) => e.to_string(),
        };
        let axes: Vec<&str> = text.lines().filter_map(|l| l.strip_prefix("key = \"")).map(|l| l.trim_end_matches('"')).collect();
        let later = axes.iter().rposition(|k| *k == b || *k == a).unwrap();
        let earlier = axes[..later].iter().position(|k| *k == a || *k == b).unwrap();
        prop_assert!(
            msg.contains(&format!("key `axis[{later}].key`")) && msg.contains(&format!("axis[{earlier}].key = \"{}\" (s.toml:", axes[earlier])),
            "the message does not name both axes {earlier} and {later}: {msg}\n  input: {text:?}"
        );
        prop_assert_eq!(msg.matches("overlap").count(), 1, "{}\n  input: {:?}", msg, text);
    }

    /// Random axes draw finite values inside their bounds, whatever the bounds (up to
    /// ±f64::MAX, subnormal, zero-width rejected): uniform and log-uniform within [min, max],
    /// normal finite (or the axis is refused with a message naming the file).
    #[test]
    fn random_sweep_axes_draw_finite_values_in_range(
        dist in 0..3usize, a in nasty_f64(), b in nasty_f64(), seed in any::<u64>(), crn in any::<bool>(),
    ) {
        let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
        let spec = match dist {
            0 => format!("dist = 'uniform'\nmin = {lo:?}\nmax = {hi:?}\n"),
            1 => format!("dist = 'log_uniform'\nmin = {lo:?}\nmax = {hi:?}\n"),
            _ => format!("dist = 'normal'\nmean = {a:?}\nstd = {:?}\n", b.abs()),
        };
        let spec = spec.replace("NaN", "nan");
        let text = format!("base = 'line'\nseed = {seed}\nsamples = 64\ncommon_random_numbers = {crn}\n[[axis]]\nkey = 'initial.pose[2]'\n{spec}");
        let r = no_panic("Sweep::parse", &text, || wmr_sim::sweep::Sweep::parse(&text, "s.toml", Path::new(".")))?;
        match r {
            Err(e) => check_message("Sweep::parse", &e.to_string(), "s.toml", &text)?,
            Ok(s) => {
                for i in 0..s.points() {
                    let v = no_panic("Sweep::point", &text, || s.point(i))?;
                    let x = v[0].as_float().unwrap_or(f64::NAN);
                    prop_assert!(x.is_finite(), "point {} drew {}\n  input: {:?}", i, x, text);
                    if dist < 2 {
                        prop_assert!(lo <= x && x <= hi, "point {} drew {} outside [{}, {}]\n  input: {:?}", i, x, lo, hi, text);
                    }
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Output names (issue 9, item 1)
// ---------------------------------------------------------------------------------------------

/// Names from a small alphabet rich in collisions: case, characters `sanitize` replaces, and now
/// and then a name longer than the 64 characters it keeps.
fn clashing_name() -> impl Strategy<Value = String> {
    let short =
        proptest::collection::vec(select(&["a", "A", "b", "_", ".", " ", "/", "-", "é", "\u{1b}"][..]), 0..6).prop_map(|v| v.concat());
    prop_oneof![4 => short.clone(), 1 => (short, 60..70usize).prop_map(|(s, n)| format!("{}{s}", "x".repeat(n)))]
}

proptest! {
    #![proptest_config(config(0.5))]

    /// `sanitize` gives safe stems, and different names never share one (its hash suffix keeps
    /// replaced and cut characters apart).
    #[test]
    fn sanitized_names_are_safe_and_distinct(a in clashing_name(), b in clashing_name()) {
        let (sa, sb) = (wmr_sim::io::sanitize(&a), wmr_sim::io::sanitize(&b));
        for s in [&sa, &sb] {
            prop_assert!(!s.is_empty() && !s.starts_with('-') && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-'), "{s:?}");
        }
        prop_assert!(a == b || sa != sb, "{a:?} and {b:?} both sanitise to {sa:?}");
    }

    /// Every output path of a comparison is unique (ignoring letter case) or the comparison is
    /// refused before anything runs, naming a file and the entry's key.
    #[test]
    fn comparison_output_names_are_unique_or_refused(
        scenarios in proptest::collection::vec((clashing_name(), proptest::collection::vec(clashing_name(), 1..4)), 1..4),
    ) {
        let mut loaded = Vec::new();
        for (i, (name, ctrls)) in scenarios.iter().enumerate() {
            let mut text = format!("name = {}\n", toml::Value::String(name.clone()));
            for c in ctrls {
                text.push_str(&format!("[[controller]]\nkind = \"kinematic_pd\"\nname = {}\n", toml::Value::String(c.clone())));
            }
            // Empty or duplicate names are the scenario's own validation errors: not this property.
            let Ok(s) = scenario::parse(&text, &format!("s{i}.toml"), PathBuf::from(".")) else { continue };
            loaded.push(s);
        }
        let result = no_panic("study::check_names", &scenarios, || wmr_sim::study::check_names(&loaded))?;
        let mut files: Vec<String> = loaded.iter().map(|s| format!("figures/{}", wmr_sim::io::sanitize(&s.scenario.name))).collect();
        for s in &loaded {
            files.extend(s.controllers().iter().map(|c| format!("runs/{}", wmr_sim::runner::csv_name(&s.scenario.name, c.name()))));
        }
        let mut lower: Vec<String> = files.iter().map(|f| f.to_ascii_lowercase()).collect();
        lower.sort();
        let unique = lower.windows(2).all(|w| w[0] != w[1]);
        match result {
            Ok(()) => prop_assert!(unique, "accepted colliding names: {files:?}"),
            Err(e) => {
                let msg = e.to_string();
                prop_assert!(!unique, "refused unique names: {msg}\n  files: {files:?}");
                prop_assert!(msg.contains(".toml") && (msg.contains("controller[") || msg.contains("key `name`")), "{msg}");
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Messages (issue 9): fixed-size arrays, and every error's key path and line
// ---------------------------------------------------------------------------------------------

/// A scenario in which every fixed-size array of the schema is written: the reference section
/// is added per case (`REFERENCE_ARRAYS`).
const ARRAYS_SCENARIO: &str = "name = \"arrays\"
[simulation]
duration = 1.0
[initial]
pose = [0.0, -0.5, 0.5]
velocity = [0.1, 0.0]
[[controller]]
kind = \"computed_torque\"
[controller.gains]
k4 = [10.0, 10.0]
[[controller]]
kind = \"nn\"
[controller.gains]
kv = [185.0, 6.7]
[[disturbance]]
kind = \"torque_step\"
amplitude = [0.1, 0.1]
[[disturbance]]
kind = \"torque_noise\"
std = [0.1, 0.1]
bandwidth = 5.0
[[disturbance]]
kind = \"velocity_jump\"
time = 0.5
delta = [0.1, 0.0]
[[disturbance]]
kind = \"pose_jump\"
time = 0.5
delta = [0.01, 0.0, 0.0]
[[disturbance]]
kind = \"sensor_noise\"
pose_std = [0.01, 0.01, 0.0]
velocity_std = [0.01, 0.0]
";

/// The fixed-size arrays of [`ARRAYS_SCENARIO`]: key path and length.
const FIXED_ARRAYS: &[(&str, usize)] = &[
    ("initial.pose", 3),
    ("initial.velocity", 2),
    ("controller[0].gains.k4", 2),
    ("controller[1].gains.kv", 2),
    ("disturbance[0].amplitude", 2),
    ("disturbance[1].std", 2),
    ("disturbance[2].delta", 2),
    ("disturbance[3].delta", 3),
    ("disturbance[4].pose_std", 3),
    ("disturbance[4].velocity_std", 2),
];

/// A reference section per kind with fixed-size arrays, and those arrays.
const REFERENCE_ARRAYS: &[(&str, &[(&str, usize)])] = &[
    ("[reference]\nkind = \"line\"\nstart = [0.0, 0.0]\n", &[("reference.start", 2)]),
    ("[reference]\nkind = \"circle\"\ncentre = [0.0, 2.0]\n", &[("reference.centre", 2)]),
    ("[reference]\nkind = \"figure_eight\"\ncentre = [1.0, 0.0]\n", &[("reference.centre", 2)]),
    (
        "[reference]\nkind = \"waypoints\"\npoints = [[0.0, 0.0, 0.0], [0.5, 0.2, 0.1], [1.0, 0.5, 0.3]]\n",
        &[("reference.points[0]", 3), ("reference.points[1]", 3), ("reference.points[2]", 3)],
    ),
];

/// Values for array elements past the expected length: anything, of any type.
const ELEMENTS: &[&str] =
    &["0", "-1.5", "99", "1e308", "nan", "\"junk\"", "true", "[1, 2]", "{ a = 1 }", "\"日本🚀\"", "-0.0", "1979-05-27"];

fn toml_path(key: &str) -> Vec<Seg> {
    wmr_sim::diag::parse_key_path(key)
        .expect("valid key path")
        .into_iter()
        .map(|s| match s {
            wmr_sim::diag::Seg::Key(k) => Seg::Key(k),
            wmr_sim::diag::Seg::Index(i) => Seg::At(i),
        })
        .collect()
}

proptest! {
    #![proptest_config(config(1.0))]

    /// Any fixed-size array given more or fewer elements (extra ones of any type) is refused
    /// with exactly one issue, which names that array's key path and the line of its key.
    #[test]
    fn fixed_arrays_of_wrong_length_are_errors_naming_the_key(
        reference in 0..REFERENCE_ARRAYS.len(),
        which in any::<Index>(),
        len in 0..8usize,
        numbers in proptest::collection::vec(-1e3..1e3f64, 9),
        extra in proptest::collection::vec(select(ELEMENTS), 9),
    ) {
        let (section, ref_arrays) = REFERENCE_ARRAYS[reference];
        let arrays: Vec<(&str, usize)> = FIXED_ARRAYS.iter().chain(ref_arrays.iter()).copied().collect();
        let (key, n) = arrays[which.index(arrays.len())];
        let len = if len >= n { len + 1 } else { len }; // any length in 0..=8 but n
        let elements: Vec<toml::Value> =
            (0..len).map(|i| if i < n { toml::Value::Float(numbers[i]) } else { toml_value(extra[i]) }).collect();
        let mut doc = toml::Value::Table(toml::from_str(&format!("{ARRAYS_SCENARIO}{section}")).expect("template parses"));
        *get_mut(&mut doc, &toml_path(key)).expect("the array exists") = toml::Value::Array(elements);
        let text = toml::to_string(&doc).expect("writes back");
        let r = no_panic("scenario::parse", &text, || scenario::parse(&text, ORIGIN, fixtures().to_path_buf()))?;
        let issues = match r {
            Err(InputError::Invalid { issues, .. }) => issues,
            Err(e) => return Err(TestCaseError::fail(format!("unexpected error {e}\n  input: {text:?}"))),
            Ok(_) => return Err(TestCaseError::fail(format!("{key} with {len} elements (not {n}) was accepted\n  input: {text:?}"))),
        };
        prop_assert_eq!(issues.len(), 1, "{:?}\n  input: {:?}", issues, text);
        prop_assert_eq!(&issues[0].key, key, "{:?}\n  input: {:?}", issues, text);
        let lines: Vec<&str> = text.split('\n').collect();
        let (l, c) = issues[0].line.ok_or_else(|| TestCaseError::fail(format!("no line: {issues:?}\n  input: {text:?}")))?;
        prop_assert!(l >= 1 && l <= lines.len() && c >= 1 && c <= lines[l - 1].len() + 1, "{:?} outside the text\n  input: {:?}", issues, text);
        if let Some(leaf) = key.rsplit('.').next().filter(|k| !k.contains('[')) {
            prop_assert!(lines[l - 1][c - 1..].starts_with(leaf), "line {} col {} is not the key `{}`\n  input: {:?}", l, c, leaf, text);
        }
    }
}

/// Every issue of a refused scenario names a key path that is written in the file or is a key
/// of the schema, and is located: at the key itself when it is written (the line shows it),
/// at its nearest written ancestor otherwise. Only a syntax error has no key.
fn check_issue_keys(text: &str) -> Result<(), TestCaseError> {
    use wmr_sim::diag::{self, Document};
    let r = no_panic("scenario::parse", &text, || scenario::parse(text, ORIGIN, fixtures().to_path_buf()))?;
    let Err(InputError::Invalid { issues, .. }) = r else { return Ok(()) };
    let lines: Vec<&str> = text.split('\n').collect();
    for it in &issues {
        if it.key.is_empty() {
            prop_assert!(toml::from_str::<toml::Table>(text).is_err(), "issue without a key in valid TOML: {it:?}\n  input: {text:?}");
            continue;
        }
        let doc =
            Document::parse(text).map_err(|e| TestCaseError::fail(format!("{e:?}: a keyed issue in invalid TOML\n  input: {text:?}")))?;
        let segs = diag::parse_key_path(&it.key)
            .ok_or_else(|| TestCaseError::fail(format!("issue key {:?} is not a key path\n  input: {text:?}", it.key)))?;
        let written = doc.contains(&it.key);
        prop_assert!(
            written || wmr_sim::scenario::is_scenario_key(&it.key),
            "issue key {:?} is neither in the file nor in the schema\n  input: {:?}",
            it.key,
            text
        );
        let ancestor = (1..segs.len()).any(|n| doc.contains(&diag::key_path(&segs[..n])));
        if written || ancestor {
            let (l, c) = it.line.ok_or_else(|| TestCaseError::fail(format!("{it:?} has no line\n  input: {text:?}")))?;
            prop_assert!(
                l >= 1 && l <= lines.len() && c >= 1 && c <= lines[l - 1].len() + 1,
                "{:?} outside the text\n  input: {:?}",
                it,
                text
            );
            if let (true, Some(diag::Seg::Key(name))) = (written, segs.last()) {
                if name.chars().all(|ch| ch.is_ascii_alphanumeric() || ch == '_') {
                    prop_assert!(
                        lines[l - 1].contains(name.as_str()),
                        "line {} does not show `{}`: {:?}\n  input: {:?}",
                        l,
                        name,
                        it,
                        text
                    );
                }
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(1.0))]

    /// Mutated built-in scenarios (as `scenario_mutated_builtin`, without running them): every
    /// issue's key and line are checked by [`check_issue_keys`].
    #[test]
    fn every_parse_error_names_a_key_in_the_file_or_the_schema_with_its_line(
        which in 0..BUILTIN.len(),
        extra in proptest::collection::vec(select(SNIPPETS), 0..3),
        edits in proptest::collection::vec(edit(), 0..4),
        ops in proptest::collection::vec(op(SNIPPETS), 0..3),
    ) {
        check_issue_keys(&mutated_builtin(which, &extra, &edits, &ops))?;
    }

    /// The same over random token sequences (syntax errors, odd keys, nesting).
    #[test]
    fn every_parse_error_of_token_soup_names_a_known_key(tokens in proptest::collection::vec(select(TOKENS), 0..80)) {
        check_issue_keys(&tokens.concat())?;
    }
}
