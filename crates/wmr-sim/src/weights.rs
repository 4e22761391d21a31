//! The JSON weight file of the NN inverse-model controller (§7 (c); Fierro & Lewis 1998).
//!
//! A weight file holds one [`NnWeights`] — the two-layer network `f̂ = Ŵᵀ σ̂`,
//! `σ̂ = (1, σ(V̂ᵀx))` — in a self-describing JSON object; the format is specified in
//! `docs/weights.md`:
//!
//! ```json
//! {
//!   "format": "wmr-nn-weights",
//!   "version": 1,
//!   "inputs": ["1", "v_c", "omega_c", "v_c_dot", "omega_c_dot", "v", "omega"],
//!   "hidden": 2,
//!   "activation": "logistic",
//!   "bias_unit": "first",
//!   "v": [
//!     [0.1, -0.2, 0.3, 0.0, 0.5, -0.6, 0.7],
//!     [-0.1, 0.2, -0.3, 0.4, -0.5, 0.6, -0.7]
//!   ],
//!   "w": [
//!     [1.5, -0.25],
//!     [30.0, 0.5],
//!     [-12.0, 2.0]
//!   ],
//!   "meta": {"trained_on": "runs/figure8.csv"}
//! }
//! ```
//!
//! `v[j][i]` is the weight from input `i` to hidden unit `j` (`hidden` rows of 7); `w[k][o]` the
//! weight from hidden-layer output `k` to network output `o` (force in N, yaw torque in N·m), with
//! `k = 0` the bias unit (`hidden + 1` rows of 2). `meta` is optional and free-form.
//!
//! Numbers are written with serde_json's shortest round-trip representation and read with its
//! exact (`float_roundtrip`) parser, so [`save`] then [`load`] gives bit-identical weights
//! (negative zero and subnormals included). [`save`] writes a fresh temporary file in the same
//! folder and renames it over `<path>`, so a crash never leaves a half-written file under the
//! final name.
//!
//! ```
//! use wmr_sim::weights::{from_json_str, to_json_string, Meta};
//! use wmr_core::control::nn::NnWeights;
//! let net = NnWeights::random(3, 0.5, 7);
//! let text = to_json_string(&net, &Meta::new()).unwrap();
//! assert_eq!(from_json_str("example", &text).unwrap(), net);
//! ```

use serde::Deserialize;
use serde_json::Value;
use std::io;
use std::path::Path;
use wmr_core::control::nn::{NnWeights, MAX_HIDDEN, NN_INPUTS};

/// Value of the `format` key.
pub const FORMAT: &str = "wmr-nn-weights";
/// The format version this module reads and writes.
pub const VERSION: u64 = 1;
/// Value of the `inputs` key: the network inputs in order, `x = (1, v_c, ω_c, v̇_c, ω̇_c, v, ω)`
/// (dimensionless, m/s, rad/s, m/s², rad/s², m/s, rad/s).
pub const INPUT_NAMES: [&str; NN_INPUTS] = ["1", "v_c", "omega_c", "v_c_dot", "omega_c_dot", "v", "omega"];
/// Value of the `activation` key: the logistic function `σ(z) = 1/(1 + e^{−z})`.
pub const ACTIVATION: &str = "logistic";
/// Value of the `bias_unit` key: row 0 of `w` belongs to the constant-1 bias unit.
pub const BIAS_UNIT: &str = "first";

/// The free-form `meta` object (e.g. `trained_on`, `train_rmse`); keys are written sorted.
pub type Meta = serde_json::Map<String, Value>;

/// Name used in errors of [`to_json_string`], which has no file.
const IN_MEMORY: &str = "(weights in memory)";

// The errors of weight files are defined in `crate::error` (a base module, so that `InputError`
// can wrap them without importing this one) and re-exported here, at their old path.
pub use crate::error::WeightsError;

/// The file as parsed, before checking (numbers kept as JSON values for precise messages).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    format: String,
    version: Value,
    inputs: Vec<String>,
    hidden: Value,
    activation: String,
    bias_unit: String,
    v: Vec<Vec<Value>>,
    w: Vec<Vec<Value>>,
    #[serde(default)]
    meta: Meta,
}

/// Writes `weights` and `meta` to `path` as a weight file, atomically ([`crate::io::AtomicFile`]):
/// the text goes to a fresh temporary file in the same folder, is synced to disk, and is then
/// renamed over `path` (a file there is replaced; a symbolic link there is refused). On
/// failure the temporary file is removed and `path` is untouched.
///
/// Errors: [`WeightsError::Value`] if `hidden` is outside `1..=MAX_HIDDEN`,
/// [`WeightsError::NonFinite`] if a weight is NaN or ±∞, [`WeightsError::Write`] on I/O failure.
pub fn save(path: impl AsRef<Path>, weights: &NnWeights, meta: &Meta) -> Result<(), WeightsError> {
    save_with(path.as_ref(), weights, meta, crate::io::write_atomic)
}

/// Like [`save`], but never replaces a file: fails (with an [`io::ErrorKind::AlreadyExists`]
/// source) if `path` exists when the file is committed — e.g. written meanwhile by another
/// process.
pub fn save_new(path: impl AsRef<Path>, weights: &NnWeights, meta: &Meta) -> Result<(), WeightsError> {
    save_with(path.as_ref(), weights, meta, crate::io::write_new_atomic)
}

fn save_with(path: &Path, weights: &NnWeights, meta: &Meta, write: fn(&Path, &[u8]) -> io::Result<()>) -> Result<(), WeightsError> {
    let file = path.display().to_string();
    let text = to_json_named(&file, weights, meta)?;
    write(path, text.as_bytes()).map_err(|source| WeightsError::Write { file, source })
}

/// Reads a weight file (its `meta` is discarded; see [`load_with_meta`]).
pub fn load(path: impl AsRef<Path>) -> Result<NnWeights, WeightsError> {
    load_with_meta(path).map(|(w, _)| w)
}

/// Reads a weight file and its `meta` object (empty when absent).
pub fn load_with_meta(path: impl AsRef<Path>) -> Result<(NnWeights, Meta), WeightsError> {
    let path = path.as_ref();
    let file = path.display().to_string();
    let text = crate::io::read_text(path).map_err(|source| WeightsError::Read { file: file.clone(), source })?;
    from_json_str_with_meta(&file, &text)
}

/// The text of a weight file (what [`save`] writes): one row of `v` or `w` per line.
pub fn to_json_string(weights: &NnWeights, meta: &Meta) -> Result<String, WeightsError> {
    to_json_named(IN_MEMORY, weights, meta)
}

/// Parses the text of a weight file; `name` (a file name, say) is used in error messages.
pub fn from_json_str(name: &str, text: &str) -> Result<NnWeights, WeightsError> {
    from_json_str_with_meta(name, text).map(|(w, _)| w)
}

/// Parses the text of a weight file and returns its `meta` too (empty when absent).
pub fn from_json_str_with_meta(name: &str, text: &str) -> Result<(NnWeights, Meta), WeightsError> {
    let raw: RawFile = serde_json::from_str(text).map_err(|e| {
        let (line, column) = (e.line(), e.column());
        // serde_json's message ends with its position, which the error's display puts first.
        let full = e.to_string();
        let message = full.strip_suffix(&format!(" at line {line} column {column}")).unwrap_or(&full).to_string();
        WeightsError::Json { file: name.to_string(), line, column, message }
    })?;
    check(name, raw)
}

/// `x` as written by serde_json (shortest representation that round-trips).
fn number(file: &str, key: impl FnOnce() -> String, x: f64) -> Result<String, WeightsError> {
    match serde_json::Number::from_f64(x) {
        Some(n) if x.is_finite() => Ok(n.to_string()),
        _ => Err(WeightsError::NonFinite { file: file.to_string(), key: key(), found: format!("{x}") }),
    }
}

fn to_json_named(file: &str, n: &NnWeights, meta: &Meta) -> Result<String, WeightsError> {
    if !(1..=MAX_HIDDEN).contains(&n.hidden) {
        return Err(WeightsError::Value {
            file: file.to_string(),
            key: "hidden".into(),
            found: n.hidden.to_string(),
            expected: format!("an integer in 1..={MAX_HIDDEN}"),
        });
    }
    let h = n.hidden;
    let inputs: Vec<String> = INPUT_NAMES.iter().map(|s| format!("\"{s}\"")).collect();
    let mut s = String::with_capacity(64 + 200 * h);
    s.push_str("{\n");
    s.push_str(&format!("  \"format\": \"{FORMAT}\",\n  \"version\": {VERSION},\n"));
    s.push_str(&format!("  \"inputs\": [{}],\n", inputs.join(", ")));
    s.push_str(&format!("  \"hidden\": {h},\n  \"activation\": \"{ACTIVATION}\",\n  \"bias_unit\": \"{BIAS_UNIT}\",\n"));
    let rows = |name: &str, rows: &[&[f64]]| -> Result<String, WeightsError> {
        let mut lines = Vec::with_capacity(rows.len());
        for (r, row) in rows.iter().enumerate() {
            let nums =
                row.iter().enumerate().map(|(c, &x)| number(file, || format!("{name}[{r}][{c}]"), x)).collect::<Result<Vec<_>, _>>()?;
            lines.push(format!("    [{}]", nums.join(", ")));
        }
        Ok(format!("  \"{name}\": [\n{}\n  ]", lines.join(",\n")))
    };
    let v: Vec<&[f64]> = n.v[..h].iter().map(|r| &r[..]).collect();
    let w: Vec<&[f64]> = n.w_rows().map(|r| &r[..]).collect();
    s.push_str(&rows("v", &v)?);
    s.push_str(",\n");
    s.push_str(&rows("w", &w)?);
    if !meta.is_empty() {
        // Serialising a `Value` cannot fail (its numbers are finite by construction).
        let m = serde_json::to_string_pretty(meta).unwrap_or_else(|_| "{}".into());
        s.push_str(",\n  \"meta\": ");
        s.push_str(&m.replace('\n', "\n  "));
    }
    s.push_str("\n}\n");
    Ok(s)
}

/// Checks the parsed file against the format and builds the weights.
fn check(file: &str, raw: RawFile) -> Result<(NnWeights, Meta), WeightsError> {
    let value_err =
        |key: &str, found: String, expected: String| WeightsError::Value { file: file.to_string(), key: key.to_string(), found, expected };
    let quoted = |s: &str| serde_json::to_string(s).unwrap_or_else(|_| s.to_string());
    if raw.format != FORMAT {
        return Err(value_err("format", quoted(&raw.format), format!("\"{FORMAT}\"")));
    }
    if raw.version.as_u64() != Some(VERSION) {
        return Err(value_err("version", raw.version.to_string(), format!("{VERSION} (the only version this program reads)")));
    }
    if raw.inputs.len() != NN_INPUTS || raw.inputs.iter().zip(INPUT_NAMES).any(|(a, b)| a != b) {
        let found = serde_json::to_string(&raw.inputs).unwrap_or_default();
        let expected = serde_json::to_string(&INPUT_NAMES).unwrap_or_default();
        return Err(value_err("inputs", found, format!("{expected} (the controller's input order)")));
    }
    if raw.activation != ACTIVATION {
        return Err(value_err("activation", quoted(&raw.activation), format!("\"{ACTIVATION}\" (σ(z) = 1/(1 + e^(−z)))")));
    }
    if raw.bias_unit != BIAS_UNIT {
        return Err(value_err("bias_unit", quoted(&raw.bias_unit), format!("\"{BIAS_UNIT}\" (row 0 of `w` is the bias unit)")));
    }
    let h = match raw.hidden.as_u64() {
        Some(h) if (1..=MAX_HIDDEN as u64).contains(&h) => h as usize,
        _ => return Err(value_err("hidden", raw.hidden.to_string(), format!("an integer in 1..={MAX_HIDDEN}"))),
    };
    let shape = |key: String, found: usize, expected: usize, unit: &'static str, why: String| WeightsError::Shape {
        file: file.to_string(),
        key,
        found,
        expected,
        unit,
        why,
    };
    let num = |key: String, x: &Value| -> Result<f64, WeightsError> {
        match x {
            Value::Number(n) => match n.as_f64() {
                Some(f) if f.is_finite() => Ok(f),
                _ => Err(WeightsError::NonFinite { file: file.to_string(), key, found: n.to_string() }),
            },
            Value::Null => Err(WeightsError::NonFinite { file: file.to_string(), key, found: "null".into() }),
            other => Err(value_err(&key, other.to_string(), "a finite number".into())),
        }
    };
    let mut n = NnWeights::zeros(h);
    if raw.v.len() != h {
        return Err(shape("v".into(), raw.v.len(), h, "rows", format!("one per hidden unit; `hidden` is {h}")));
    }
    for (j, row) in raw.v.iter().enumerate() {
        if row.len() != NN_INPUTS {
            return Err(shape(format!("v[{j}]"), row.len(), NN_INPUTS, "numbers", format!("one per input {}", INPUT_NAMES.join(", "))));
        }
        for (i, x) in row.iter().enumerate() {
            n.v[j][i] = num(format!("v[{j}][{i}]"), x)?;
        }
    }
    if raw.w.len() != h + 1 {
        return Err(shape("w".into(), raw.w.len(), h + 1, "rows", format!("the bias unit and one per hidden unit; `hidden` is {h}")));
    }
    for (k, row) in raw.w.iter().enumerate() {
        if row.len() != 2 {
            return Err(shape(format!("w[{k}]"), row.len(), 2, "numbers", "force (N) and yaw torque (N·m)".into()));
        }
        for (o, x) in row.iter().enumerate() {
            n.w_row_mut(k)[o] = num(format!("w[{k}][{o}]"), x)?;
        }
    }
    Ok((n, raw.meta))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs;
    use wmr_core::rng::SplitMix64;

    /// Random weights over many magnitudes, with the awkward values mixed in.
    fn awkward(hidden: usize, seed: u64) -> NnWeights {
        let mut g = SplitMix64::new(seed);
        let special = [-0.0, 0.0, f64::MIN_POSITIVE, 5e-324, -f64::MAX, f64::MAX, 0.1, 1.0 / 3.0, 2.0f64.sqrt(), 1e-300, -7e300];
        let mut n = NnWeights::zeros(hidden);
        let draw = |g: &mut SplitMix64| {
            if g.uniform() < 0.2 {
                special[(g.next_u64() % special.len() as u64) as usize]
            } else {
                let mag = 10f64.powf(g.uniform_in(-30.0, 30.0));
                // Full 53-bit mantissas: the values a naive decimal parser gets wrong.
                f64::from_bits(g.next_u64() >> 12 | (mag.to_bits() & 0xFFF0_0000_0000_0000)) * if g.uniform() < 0.5 { -1.0 } else { 1.0 }
            }
        };
        for r in n.v[..hidden].iter_mut() {
            for x in r.iter_mut() {
                *x = draw(&mut g);
            }
        }
        for r in n.w_rows_mut() {
            for x in r.iter_mut() {
                *x = draw(&mut g);
            }
        }
        n
    }

    fn bits(n: &NnWeights) -> Vec<u64> {
        n.v.iter().flatten().chain(&n.w_bias).chain(n.w_hidden.iter().flatten()).map(|x| x.to_bits()).collect()
    }

    #[test]
    fn round_trip_is_bit_exact() {
        for (seed, hidden) in [(1, 1), (2, 5), (3, 17), (4, MAX_HIDDEN)] {
            let n = awkward(hidden, seed);
            assert!(n.is_finite());
            let mut meta = Meta::new();
            meta.insert("trained_on".into(), Value::from("unit test"));
            meta.insert("train_rmse".into(), Value::from(vec![0.25, 0.0125]));
            let text = to_json_string(&n, &meta).unwrap();
            let (back, m) = from_json_str_with_meta("t", &text).unwrap();
            assert_eq!(back.hidden, hidden);
            assert_eq!(bits(&back), bits(&n), "seed {seed}:\n{text}");
            assert_eq!(m, meta);
            // And it is plain JSON any reader can take.
            let v: Value = serde_json::from_str(&text).unwrap();
            assert_eq!(v["format"], FORMAT);
        }
        // Negative zero survives specifically.
        let mut n = NnWeights::zeros(1);
        n.w_hidden[0][1] = -0.0;
        let back = from_json_str("t", &to_json_string(&n, &Meta::new()).unwrap()).unwrap();
        assert!(back.w_hidden[0][1].is_sign_negative());
    }

    #[test]
    fn file_round_trip_is_atomic_and_replaces() {
        let dir = std::env::temp_dir().join(format!("wmr-weights-test-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let path = dir.join("net.json");
        let a = awkward(8, 11);
        let b = NnWeights::random(3, 0.5, 2);
        save(&path, &a, &Meta::new()).unwrap();
        assert_eq!(bits(&load(&path).unwrap()), bits(&a));
        save(&path, &b, &Meta::new()).unwrap();
        assert_eq!(load(&path).unwrap(), b);
        let left: Vec<_> = fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(left, ["net.json"], "temporary file left behind");
        // save_new refuses to replace; save does.
        let e = save_new(&path, &a, &Meta::new()).unwrap_err();
        assert!(matches!(&e, WeightsError::Write { source, .. } if source.kind() == io::ErrorKind::AlreadyExists), "{e}");
        assert_eq!(load(&path).unwrap(), b);
        // A failed save (NaN weight) leaves the old file as it was.
        let mut bad = b.clone();
        bad.v[2][6] = f64::NAN;
        match save(&path, &bad, &Meta::new()) {
            Err(WeightsError::NonFinite { key, .. }) => assert_eq!(key, "v[2][6]"),
            other => panic!("{other:?}"),
        }
        assert_eq!(load(&path).unwrap(), b);
        // Writing into a missing directory fails cleanly and names the file.
        let missing = dir.join("no-such-dir").join("net.json");
        let e = save(&missing, &b, &Meta::new()).unwrap_err();
        assert!(matches!(e, WeightsError::Write { .. }) && e.to_string().contains("no-such-dir"), "{e}");
        let e = load(dir.join("absent.json")).unwrap_err();
        assert!(matches!(e, WeightsError::Read { .. }) && e.to_string().contains("absent.json"), "{e}");
        fs::remove_dir_all(&dir).unwrap();
    }

    /// A valid file's text with `edit` applied to its JSON value.
    fn edited(edit: impl FnOnce(&mut serde_json::Map<String, Value>)) -> String {
        let text = to_json_string(&NnWeights::random(2, 0.5, 1), &Meta::new()).unwrap();
        let mut v: Value = serde_json::from_str(&text).unwrap();
        edit(v.as_object_mut().unwrap());
        serde_json::to_string_pretty(&v).unwrap()
    }

    fn err(text: &str) -> WeightsError {
        from_json_str("bad.json", text).unwrap_err()
    }

    #[test]
    fn malformed_json_gives_line_and_column() {
        let text = "{\n  \"format\": \"wmr-nn-weights\",\n  \"version\": 1,,\n}";
        match err(text) {
            WeightsError::Json { file, line, column, .. } => {
                assert_eq!(file, "bad.json");
                assert_eq!((line, column), (3, 16));
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(err(text).to_string(), "bad.json: line 3, column 16: key must be a string");
        // Python's json writes bare NaN, which is not JSON.
        let base = to_json_string(&NnWeights::random(2, 0.5, 1), &Meta::new()).unwrap();
        let nan = base.replacen("[0.0, 0.0]", "[NaN, 0.0]", 1);
        assert!(matches!(err(&nan), WeightsError::Json { line: 13, column: 6, .. }), "{}", err(&nan));
        // A number too large for f64 is refused by the parser, with its position.
        let big = base.replacen("[0.0, 0.0]", "[1e400, 0.0]", 1);
        assert!(matches!(err(&big), WeightsError::Json { line: 13, .. }), "{}", err(&big));
    }

    #[test]
    fn unknown_and_missing_keys_are_refused() {
        let e = err(&edited(|o| {
            o.insert("hiden".into(), Value::from(3));
        }));
        assert!(matches!(e, WeightsError::Json { .. }) && e.to_string().contains("unknown field `hiden`"), "{e}");
        let e = err(&edited(|o| {
            o.remove("activation");
        }));
        assert!(e.to_string().contains("missing field `activation`"), "{e}");
    }

    #[test]
    fn wrong_format_version_and_header_values() {
        let cases: [(&str, Value); 6] = [
            ("format", Value::from("wmr-scenario")),
            ("version", Value::from(2)),
            ("inputs", serde_json::json!(["1", "v", "omega", "v_c_dot", "omega_c_dot", "v_c", "omega_c"])),
            ("activation", Value::from("tanh")),
            ("bias_unit", Value::from("last")),
            ("hidden", Value::from(2.5)),
        ];
        for (key, value) in cases {
            let shown = value.to_string();
            match err(&edited(|o| o[key] = value)) {
                WeightsError::Value { file, key: k, found, expected } => {
                    assert_eq!((file.as_str(), k.as_str(), found.as_str()), ("bad.json", key, shown.as_str()));
                    assert!(!expected.is_empty());
                }
                other => panic!("{key}: {other:?}"),
            }
        }
        let e = err(&edited(|o| o["version"] = Value::from(2)));
        assert_eq!(e.to_string(), "bad.json: `version` is 2; expected 1 (the only version this program reads)");
    }

    #[test]
    fn hidden_out_of_range() {
        for h in [0u64, MAX_HIDDEN as u64 + 1] {
            let e = err(&edited(|o| o["hidden"] = Value::from(h)));
            assert!(matches!(&e, WeightsError::Value { key, .. } if key == "hidden"), "{e:?}");
            assert!(e.to_string().contains(&format!("1..={MAX_HIDDEN}")), "{e}");
        }
        let mut n = NnWeights::zeros(1);
        n.hidden = 0;
        assert!(matches!(to_json_string(&n, &Meta::new()), Err(WeightsError::Value { .. })));
    }

    #[test]
    fn wrong_shapes_name_the_row() {
        // `v` with a missing row.
        let e = err(&edited(|o| {
            o["v"].as_array_mut().unwrap().pop();
        }));
        assert!(matches!(&e, WeightsError::Shape { key, found: 1, expected: 2, unit: "rows", .. } if key == "v"), "{e:?}");
        // Row 1 of `v` with 6 numbers.
        let e = err(&edited(|o| {
            o["v"][1].as_array_mut().unwrap().pop();
        }));
        assert!(matches!(&e, WeightsError::Shape { key, found: 6, expected: 7, .. } if key == "v[1]"), "{e:?}");
        assert_eq!(
            e.to_string(),
            "bad.json: `v[1]` has 6 numbers; expected 7 (one per input 1, v_c, omega_c, v_c_dot, omega_c_dot, v, omega)"
        );
        // `w` with hidden rows only (bias row forgotten).
        let e = err(&edited(|o| {
            o["w"].as_array_mut().unwrap().remove(0);
        }));
        assert!(matches!(&e, WeightsError::Shape { key, found: 2, expected: 3, .. } if key == "w"), "{e:?}");
        // Row 2 of `w` with three numbers.
        let e = err(&edited(|o| o["w"][2].as_array_mut().unwrap().push(Value::from(1.0))));
        assert!(matches!(&e, WeightsError::Shape { key, found: 3, expected: 2, .. } if key == "w[2]"), "{e:?}");
    }

    #[test]
    fn non_numbers_and_nulls() {
        let e = err(&edited(|o| o["w"][1][0] = Value::Null));
        assert!(matches!(&e, WeightsError::NonFinite { key, found, .. } if key == "w[1][0]" && found == "null"), "{e:?}");
        let e = err(&edited(|o| o["v"][0][3] = Value::from("0.5")));
        assert!(matches!(&e, WeightsError::Value { key, .. } if key == "v[0][3]"), "{e:?}");
        let mut n = NnWeights::zeros(2);
        n.w_bias[1] = f64::INFINITY;
        let e = to_json_string(&n, &Meta::new()).unwrap_err();
        assert_eq!(e.to_string(), "(weights in memory): `w[0][1]` is inf; expected a finite number");
    }

    /// The example of `docs/weights.md` is a valid file.
    #[test]
    fn documented_example_parses() {
        // Read at run time (not include_str!): the packaged crate has no docs/ folder to compile against.
        let doc = std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/weights.md")).unwrap();
        let doc = doc.as_str();
        let start = doc.find("```json\n").expect("docs/weights.md has a json example") + 8;
        let text = &doc[start..start + doc[start..].find("```").unwrap()];
        let (n, meta) = from_json_str_with_meta("docs/weights.md", text).unwrap();
        assert_eq!(n.hidden, 2);
        assert_eq!(n.v[1], [-0.1, 0.2, -0.3, 0.4, -0.5, 0.6, -0.7]);
        assert_eq!(n.w_rows().copied().collect::<Vec<_>>(), [[1.5, -0.25], [30.0, 0.5], [-12.0, 2.0]]);
        assert_eq!(meta["trained_on"], "runs/figure8.csv");
        // Hand check of the network the page defines, at one input.
        let x = [1.0, 0.5, 0.2, 0.1, -0.3, 0.4, 0.25];
        let s = |row: &[f64; NN_INPUTS]| 1.0 / (1.0 + (-row.iter().zip(&x).map(|(a, b)| a * b).sum::<f64>()).exp());
        let f = 1.5 + 30.0 * s(&n.v[0]) - 12.0 * s(&n.v[1]);
        assert!((n.eval(&x)[0] - f).abs() < 1e-12);
    }

    #[test]
    fn integers_are_accepted_as_numbers() {
        let text = r#"{"format":"wmr-nn-weights","version":1,"inputs":["1","v_c","omega_c","v_c_dot","omega_c_dot","v","omega"],
            "hidden":1,"activation":"logistic","bias_unit":"first","v":[[1,2,3,4,5,6,-7]],"w":[[0,1],[2,-3]]}"#;
        let n = from_json_str("hand.json", text).unwrap();
        assert_eq!(n.v[0], [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, -7.0]);
        assert_eq!(n.w_rows().copied().collect::<Vec<_>>(), [[0.0, 1.0], [2.0, -3.0]]);
    }
}
