//! Editing scenario tables by key path: the scenario layer's editing API, shared by sweeps
//! ([`crate::sweep`]), tuning ([`crate::tune`]) and the CLI's benchmarks.
//!
//! A scenario is edited as its TOML table, never field by field in Rust: [`scenario_table`]
//! writes a loaded scenario out as a table with every default filled in and its controllers
//! listed explicitly (so every key of the schema can be addressed), [`set_value`] changes one
//! value in it, and [`parse_table`] parses and validates the result exactly as
//! [`scenario::parse`] does a file, so an edited scenario is checked by the same rules and gives
//! the same messages as one written by hand.
//!
//! **Key paths.** A [`KeyPath`] addresses one value of a scenario table, the way it is written
//! in a sweep's `[[axis]] key` or a tune file's `[[gain]] key`: table keys separated by dots,
//! each followed by any number of 0-based array indices, e.g. `robot.platform_mass`,
//! `controller[1].gains.k4[0]`, `disturbance[0].amplitude[1]`. The grammar is
//!
//! ```text
//! path  = step ('.' step)*
//! step  = name ('[' index ']')*
//! name  = [A-Za-z0-9_-]+
//! index = decimal digits (0-based)
//! ```
//!
//! Its steps are [`Seg`]s (a table key or an array index), the step type [`crate::diag`] uses
//! to locate key paths in files.
//!
//! ```
//! use wmr_sim::diag::Seg;
//! use wmr_sim::edit::KeyPath;
//!
//! let k = KeyPath::parse("controller[1].gains.k4[0]").unwrap();
//! assert_eq!(
//!     k.segments(),
//!     &[Seg::Key("controller".into()), Seg::Index(1), Seg::Key("gains".into()), Seg::Key("k4".into()), Seg::Index(0)]
//! );
//! assert_eq!(k.to_string(), "controller[1].gains.k4[0]");
//! // One path inside the other: setting both would overwrite one with the other.
//! assert!(KeyPath::parse("controller[1].gains").unwrap().overlaps(&k));
//! assert!(!KeyPath::parse("controller[1].gains.k4[1]").unwrap().overlaps(&k));
//! // Malformed paths say what is wrong.
//! assert_eq!(KeyPath::parse("robot..x").unwrap_err(), "`` is not a key name (letters, digits, `_`, `-`, then optional `[index]`)");
//! assert_eq!(KeyPath::parse("k4[x]").unwrap_err(), "`[x]` in `k4[x]` is not an index [0, 1, ...]");
//! ```
//!
//! **Editing.** [`get_value`] reads the value at a path, [`set_value`] writes one (creating
//! missing intermediate tables, never array entries):
//!
//! ```
//! use wmr_sim::edit::{get_value, parse_table, scenario_table, set_value, KeyPath, TomlValue};
//!
//! let line = wmr_sim::scenario::builtin("line").unwrap().unwrap();
//! let mut table = scenario_table(&line).unwrap();
//! let mass = KeyPath::parse("robot.platform_mass").unwrap();
//! set_value(&mut table, &mass, TomlValue::Float(12.5)).unwrap();
//! assert_eq!(get_value(&table, &mass).and_then(TomlValue::as_float), Some(12.5));
//!
//! // Parsed back with every check of a scenario file.
//! let heavier = parse_table(&table, "line, heavier", &line.base_dir, &line.registry).unwrap();
//! assert_eq!(heavier.scenario.robot.platform_mass, 12.5);
//!
//! // An index must address an existing entry, and the error says why it does not.
//! let e = set_value(&mut table, &KeyPath::parse("controller[9].name").unwrap(), "x".into()).unwrap_err();
//! assert!(e.starts_with("index 9 is out of range"), "{e}");
//! ```
//!
//! **Why not `diag`'s parser.** [`crate::diag`] reads key paths too
//! ([`parse_key_path`](crate::diag::parse_key_path)), with another grammar for another job: it
//! reads back the paths it writes into messages ([`key_path`](crate::diag::key_path)), so it
//! accepts quoted keys (`"odd key".x`, with `\"`, `\\` and `\u{..}` escapes) and the empty path,
//! and only answers whether a path is well formed (`None` when not: such a path is simply not
//! located). A `KeyPath` is what a user writes in a sweep or tune file: bare names only (every
//! key of the scenario schema is bare), an error saying what is wrong, and indices as Rust's
//! `usize` parser reads them (`k4[+1]` is `k4[1]`, which `diag` refuses). One parser for both
//! would change what one of them accepts or what it says, so the two parsers stay; the step
//! type, [`Seg`], is one.
//!
//! ```
//! use wmr_sim::diag::{parse_key_path, Seg};
//! use wmr_sim::edit::KeyPath;
//!
//! assert!(KeyPath::parse("\"odd key\".x").is_err() && parse_key_path("\"odd key\".x").is_some());
//! assert_eq!(KeyPath::parse("k4[+1]").unwrap().segments()[1], Seg::Index(1));
//! assert!(parse_key_path("k4[+1]").is_none());
//! ```
//!
//! Also here: [`load_relative`], which loads the scenario a sweep or tune file names, and the
//! crate's checks for files that edit scenarios by key path (overlapping keys, schema problems
//! worded for the key that caused them).

use crate::diag::{Document, Seg};
use crate::error::{InputError, InputIssue};
use crate::registry::Registry;
use crate::scenario::{self, ControllerSpec, LoadedScenario};
use std::path::Path;

/// TOML values (re-exported for callers that edit scenario tables without depending on `toml`).
pub use toml::Value as TomlValue;

/// A dotted key path with array indices, e.g. `controller[1].gains.k4[0]`, `robot.platform_mass`,
/// `disturbance[0].amplitude[1]`.
///
/// Grammar: `name ('[' index ']')* ('.' name ('[' index ']')*)*`, names of ASCII letters, digits,
/// `_` and `-`, indices 0-based decimal.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct KeyPath {
    text: String,
    segments: Vec<Seg>,
}

impl KeyPath {
    /// Parses a key path; the error says what is wrong with it.
    pub fn parse(text: &str) -> Result<Self, String> {
        let mut segments = Vec::new();
        if text.is_empty() {
            return Err("an empty key".into());
        }
        for part in text.split('.') {
            let (name, mut rest) = match part.find('[') {
                Some(i) => (&part[..i], &part[i..]),
                None => (part, ""),
            };
            if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
                return Err(format!("`{part}` is not a key name (letters, digits, `_`, `-`, then optional `[index]`)"));
            }
            segments.push(Seg::Key(name.to_string()));
            while !rest.is_empty() {
                let close = rest.find(']').ok_or_else(|| format!("unclosed `[` in `{part}`"))?;
                let idx = rest[1..close]
                    .parse::<usize>()
                    .map_err(|_| format!("`{}` in `{part}` is not an index [0, 1, ...]", &rest[..=close]))?;
                segments.push(Seg::Index(idx));
                rest = &rest[close + 1..];
                if !rest.is_empty() && !rest.starts_with('[') {
                    return Err(format!("unexpected `{rest}` after an index in `{part}`"));
                }
            }
        }
        Ok(Self { text: text.to_string(), segments })
    }

    /// The path as written.
    pub fn as_str(&self) -> &str {
        &self.text
    }

    /// Its steps.
    pub fn segments(&self) -> &[Seg] {
        &self.segments
    }

    /// Whether the two paths address the same value or one lies inside the other: one's
    /// segments are a prefix of the other's (`robot` and `robot.platform_mass`,
    /// `controller[0].gains.k4` and `controller[0].gains.k4[1]`, or equal paths). Setting both
    /// would make one overwrite (part of) the other. `robot` and `robot_x`, or `k4[0]` and
    /// `k4[1]`, do not overlap.
    pub fn overlaps(&self, other: &KeyPath) -> bool {
        let n = self.segments.len().min(other.segments.len());
        self.segments[..n] == other.segments[..n]
    }

    /// Whether the path starts with the table key `name`.
    pub fn starts_with_key(&self, name: &str) -> bool {
        matches!(self.segments.first(), Some(Seg::Key(k)) if k == name)
    }
}

impl std::fmt::Display for KeyPath {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.text)
    }
}

/// The value at `path`, if present.
pub fn get_value<'a>(table: &'a toml::Table, path: &KeyPath) -> Option<&'a toml::Value> {
    let mut segs = path.segments.iter();
    let mut cur = match segs.next()? {
        Seg::Key(k) => table.get(k)?,
        Seg::Index(_) => return None,
    };
    for s in segs {
        cur = match (s, cur) {
            (Seg::Key(k), toml::Value::Table(t)) => t.get(k)?,
            (Seg::Index(i), toml::Value::Array(a)) => a.get(*i)?,
            _ => return None,
        };
    }
    Some(cur)
}

/// Removes the value at `path` (a table key or an existing array entry); `false` when it is not
/// there.
pub fn remove_value(table: &mut toml::Table, path: &KeyPath) -> bool {
    let Some((last, parent)) = path.segments.split_last() else { return false };
    let mut cur: Option<&mut toml::Value> = None;
    for s in parent {
        let next = match (s, cur) {
            (Seg::Key(k), None) => table.get_mut(k),
            (Seg::Key(k), Some(toml::Value::Table(t))) => t.get_mut(k),
            (Seg::Index(i), Some(toml::Value::Array(a))) => a.get_mut(*i),
            _ => None,
        };
        match next {
            Some(n) => cur = Some(n),
            None => return false,
        }
    }
    match (last, cur) {
        (Seg::Key(k), None) => table.remove(k).is_some(),
        (Seg::Key(k), Some(toml::Value::Table(t))) => t.remove(k).is_some(),
        (Seg::Index(i), Some(toml::Value::Array(a))) if *i < a.len() => {
            a.remove(*i);
            true
        }
        _ => false,
    }
}

/// Sets the value at `path`, creating missing intermediate tables (so `robot.friction.viscous`
/// works on a base without `[robot.friction]`). Arrays are never created or extended: an index
/// must address an existing entry. The error says which part of the path failed and why.
pub fn set_value(table: &mut toml::Table, path: &KeyPath, value: toml::Value) -> Result<(), String> {
    fn go(t: &mut toml::Table, segs: &[Seg], value: toml::Value, walked: &str) -> Result<(), String> {
        let Some((Seg::Key(k), rest)) = segs.split_first() else {
            return Err("a key path must start with a key".into());
        };
        let here = if walked.is_empty() { k.clone() } else { format!("{walked}.{k}") };
        if rest.is_empty() {
            t.insert(k.clone(), value);
            return Ok(());
        }
        if !t.contains_key(k) {
            match rest[0] {
                Seg::Key(_) => {
                    t.insert(k.clone(), toml::Value::Table(toml::Table::new()));
                }
                Seg::Index(_) => return Err(format!("`{here}` is not in the base scenario, so it cannot be indexed")),
            }
        }
        let mut cur = t.get_mut(k).expect("present");
        let mut here = here;
        let mut rest = rest;
        // Walk indices, then recurse into a table for the next key.
        while let Some((Seg::Index(i), r)) = rest.split_first() {
            let arr = match cur {
                toml::Value::Array(a) => a,
                other => return Err(format!("`{here}` is a {}, not an array", other.type_str())),
            };
            let n = arr.len();
            let Some(elem) = arr.get_mut(*i) else {
                return Err(format!("index {i} is out of range: `{here}` has {n} entries in the base scenario"));
            };
            here = format!("{here}[{i}]");
            if r.is_empty() {
                *elem = value;
                return Ok(());
            }
            cur = elem;
            rest = r;
        }
        match cur {
            toml::Value::Table(sub) => go(sub, rest, value, &here),
            other => Err(format!("`{here}` is a {}, not a table", other.type_str())),
        }
    }
    go(table, &path.segments, value, "")
}

/// The full TOML table of a loaded scenario: every default filled in and the controllers listed
/// explicitly (the study's three when the file lists none), so every key of the schema can be
/// addressed. Parsing it back gives the same scenario.
pub fn scenario_table(loaded: &LoadedScenario) -> Result<toml::Table, InputError> {
    let mut sc = loaded.scenario.clone();
    if sc.controllers.is_empty() {
        sc.controllers = ControllerSpec::study_set();
    }
    // A registered kind's parameters with its defaults filled in, like a built-in entry's.
    for c in &mut sc.controllers {
        if let ControllerSpec::Custom(c) = c {
            if let Some(mut full) = loaded.registry.default_params(&c.kind) {
                scenario::merge(&mut full, std::mem::take(&mut c.params));
                c.params = full;
            }
        }
    }
    toml::Table::try_from(&sc).map_err(|e| {
        InputError::one(
            &loaded.origin,
            InputIssue {
                key: String::new(),
                value: None,
                expected: format!("a scenario that can be written back as TOML ({e})"),
                line: None,
            },
        )
    })
}

/// Parses and validates a scenario table (as [`scenario::parse`] does for a file), with the
/// registry's controller kinds, by [`scenario::from_table`] (no round trip through TOML text).
/// `origin` names it in messages and `base_dir` anchors its relative paths.
pub fn parse_table(table: &toml::Table, origin: &str, base_dir: &Path, registry: &Registry) -> Result<LoadedScenario, InputError> {
    scenario::from_table(table, origin, base_dir.to_path_buf(), registry)
}

/// Loads a scenario named in another file: a path relative to `dir` (if it exists or ends in
/// `.toml`), else a built-in name.
pub fn load_relative(arg: &str, dir: &Path, registry: &Registry) -> Result<LoadedScenario, InputError> {
    let p = Path::new(arg);
    let full = if p.is_absolute() { p.to_path_buf() } else { dir.join(p) };
    if full.exists() || arg.ends_with(".toml") {
        return scenario::load_with(&full, registry);
    }
    scenario::load_any_with(arg, registry)
}

/// Adds line numbers to issues from the key paths of `text` ([`Document::locate`]).
pub(crate) fn locate(text: &str, issues: Vec<InputIssue>) -> Vec<InputIssue> {
    match Document::parse(text) {
        Ok(doc) => doc.locate(issues),
        Err(_) => issues,
    }
}

/// A schema problem of a scenario table, for the message of the axis or gain that caused it.
pub(crate) fn schema_problem(e: &InputIssue) -> String {
    let value = e.value.as_ref().map_or(String::new(), |v| format!(" = {v}"));
    format!("`{}`{value}: expected {}", e.key, e.expected)
}

/// One issue per pair of overlapping key paths ([`KeyPath::overlaps`]) among the entries
/// `(index, keys)` of the `[[table]]` entries of a sweep or tune file `text`: on the later
/// entry's `key`, naming the earlier one with its `origin:line`.
pub(crate) fn overlap_issues(text: &str, origin: &str, table: &str, entries: &[(usize, &[KeyPath])]) -> Vec<InputIssue> {
    let mut out = Vec::new();
    let all: Vec<(usize, usize, &KeyPath)> =
        entries.iter().flat_map(|(i, keys)| keys.iter().enumerate().map(move |(j, k)| (*i, j, k))).collect();
    // Parsed once, and only to name lines (the file parsed before, so this succeeds).
    let doc = Document::parse(text).ok();
    for (b, &(ib, jb, kb)) in all.iter().enumerate() {
        let Some(&(ia, _, ka)) = all[..b].iter().find(|(_, _, ka)| ka.overlaps(kb)) else { continue };
        let inner = if ka.segments().len() >= kb.segments().len() { ka } else { kb };
        let key_of = |i: usize, j: usize, n: usize| if n > 1 { format!("{table}[{i}].key[{j}]") } else { format!("{table}[{i}].key") };
        let count = |i: usize| entries.iter().find(|(e, _)| *e == i).map_or(1, |(_, k)| k.len());
        let other = {
            let line = doc.as_ref().and_then(|d| d.line_of(&format!("{table}[{ia}].key")));
            let at = line.map_or(origin.to_string(), |(l, _)| format!("{origin}:{l}"));
            if ia == ib {
                format!("another key of the same {table} (\"{ka}\")")
            } else {
                format!("{table}[{ia}].key = \"{ka}\" ({at})")
            }
        };
        out.push(InputIssue::new(
            key_of(ib, jb, count(ib)),
            format!("\"{kb}\""),
            format!(
                "a key that does not overlap {other}: both would set `{inner}`, one overwriting the other, so the output \
                 would record a value that did not run"
            ),
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_paths_parse_and_reject() {
        let k = KeyPath::parse("controller[1].gains.k4[0]").unwrap();
        assert_eq!(
            k.segments(),
            &[Seg::Key("controller".into()), Seg::Index(1), Seg::Key("gains".into()), Seg::Key("k4".into()), Seg::Index(0)]
        );
        for bad in ["", "a..b", "a[", "a[x]", "a[1]b", ".a", "a.", "a b"] {
            assert!(KeyPath::parse(bad).is_err(), "{bad:?} accepted");
        }
    }

    #[test]
    fn set_value_creates_tables_but_not_array_entries() {
        let mut t: toml::Table = toml::from_str("a = [1, 2]\n[[c]]\nx = 1\n").unwrap();
        set_value(&mut t, &KeyPath::parse("r.f.v").unwrap(), 3.into()).unwrap();
        assert_eq!(t["r"]["f"]["v"].as_integer(), Some(3));
        set_value(&mut t, &KeyPath::parse("a[1]").unwrap(), 7.into()).unwrap();
        assert_eq!(t["a"][1].as_integer(), Some(7));
        set_value(&mut t, &KeyPath::parse("c[0].y").unwrap(), 5.into()).unwrap();
        assert_eq!(t["c"][0]["y"].as_integer(), Some(5));
        let e = set_value(&mut t, &KeyPath::parse("c[3].y").unwrap(), 5.into()).unwrap_err();
        assert!(e.contains("index 3") && e.contains("1 entries"), "{e}");
        assert!(set_value(&mut t, &KeyPath::parse("z[0]").unwrap(), 5.into()).is_err());
        assert!(set_value(&mut t, &KeyPath::parse("a.b").unwrap(), 5.into()).is_err());
    }

    #[test]
    fn scenario_table_round_trips() {
        for (name, _) in scenario::BUILTIN {
            let s = scenario::builtin(name).unwrap().unwrap();
            let t = scenario_table(&s).unwrap();
            let back = parse_table(&t, "x", Path::new("."), &Registry::builtin()).unwrap();
            assert_eq!(back.controllers(), s.controllers(), "{name}");
            assert_eq!(scenario_table(&back).unwrap(), t, "{name}: not a fixed point");
            let mut a = s.scenario.clone();
            a.controllers = s.controllers();
            assert_eq!(back.scenario, a, "{name}");
        }
    }
}
