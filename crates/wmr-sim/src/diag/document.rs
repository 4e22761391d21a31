//! The spanned document: TOML text parsed keeping the span of every key and value, so any key
//! path — `controller[1].gains.k4[0]`, `disturbance[2]`, `model.motors.resistance` — maps to a
//! line and column ([`Document::locate`]); deserialisation over it with the path-tracking
//! deserializer, each error turned into an issue with its key, line, the value as written
//! (rendered on one line, shortened) and what was expected in words.

use super::de::{Ctx, DeError, Kind, Node, TableAccess, ValueDe};
use super::path::{bare, key_path, parse_key_path, Seg};
use super::words::{lookup, Words};
use crate::error::InputIssue;
use crate::text::{one_of, push_quoted_char, suggest};
use serde::de::{self, DeserializeOwned};
use std::fmt;
use toml::de::{DeTable, DeValue};
use toml::Spanned;

/// A parsed TOML document that remembers where every key and value is written.
pub struct Document<'t> {
    text: &'t str,
    root: DeTable<'t>,
}

impl fmt::Debug for Document<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Document").field("len", &self.text.len()).finish_non_exhaustive()
    }
}

/// A value reached by a key path: the value and the span that locates it (the key's span for
/// a table entry, the value's own for an array element).
struct Found<'a, 't> {
    value: &'a DeValue<'t>,
    span: std::ops::Range<usize>,
}

impl<'t> Document<'t> {
    /// Parses TOML text; a syntax error is an issue with its line and column and no key.
    pub fn parse(text: &'t str) -> Result<Self, InputIssue> {
        match DeTable::parse(text) {
            Ok(root) => Ok(Self { text, root: root.into_inner() }),
            Err(e) => {
                let msg: Vec<&str> = e.message().lines().map(str::trim).filter(|l| !l.is_empty()).collect();
                let line = e.span().map(|s| line_col(text, s.start));
                Err(InputIssue { key: String::new(), value: None, expected: format!("valid TOML ({})", msg.join("; ")), line })
            }
        }
    }

    /// The text the document was parsed from.
    pub fn text(&self) -> &'t str {
        self.text
    }

    /// Deserialises the whole document. Every problem found is an issue with its full key path
    /// and line: all extra array elements, plus the first other error (serde stops there).
    pub fn deserialize<T: DeserializeOwned>(&self, words: Words) -> Result<T, Vec<InputIssue>> {
        self.deserialize_table(&self.root, &[], &[], words)
    }

    /// Deserialises the table at `at` (absent: `Ok(None)`), ignoring its keys in `hide`; the
    /// issues' keys are full paths from the root.
    pub fn deserialize_at<T: DeserializeOwned>(&self, at: &str, hide: &[&str], words: Words) -> Result<Option<T>, Vec<InputIssue>> {
        let Some(segs) = parse_key_path(at) else { return Ok(None) };
        let Some(found) = self.find(&segs) else { return Ok(None) };
        match found.value {
            DeValue::Table(t) => self.deserialize_table(t, &segs, hide, words).map(Some),
            other => {
                let ctx = Ctx::default();
                let de = ValueDe { v: other, node: &Node::Root, ctx: &ctx, hide: &[] };
                let r = T::deserialize(de);
                self.finish(r, &ctx, &segs, words).map(Some)
            }
        }
    }

    fn deserialize_table<T: DeserializeOwned>(
        &self,
        t: &DeTable<'_>,
        prefix: &[Seg],
        hide: &[&str],
        words: Words,
    ) -> Result<T, Vec<InputIssue>> {
        let ctx = Ctx::default();
        let r = {
            let access = TableAccess::new(t, &Node::Root, &ctx, hide, None);
            T::deserialize(de::value::MapAccessDeserializer::new(access))
        };
        self.finish(r, &ctx, prefix, words)
    }

    fn finish<T>(&self, r: Result<T, DeError>, ctx: &Ctx, prefix: &[Seg], words: Words) -> Result<T, Vec<InputIssue>> {
        let mut errors = ctx.extra.take();
        let value = match r {
            Ok(v) => Some(v),
            Err(e) => {
                errors.push(e);
                None
            }
        };
        match value {
            Some(v) if errors.is_empty() => Ok(v),
            _ => Err(errors
                .into_iter()
                .map(|mut e| {
                    let mut full = prefix.to_vec();
                    full.extend(e.path.take().unwrap_or_default());
                    e.path = Some(full);
                    self.issue(&e, words)
                })
                .collect()),
        }
    }

    /// The value at a key path and the span that locates it.
    fn find(&self, segs: &[Seg]) -> Option<Found<'_, 't>> {
        let (depth, found) = self.walk(segs);
        if depth == segs.len() {
            found
        } else {
            None
        }
    }

    /// Follows `segs` as far as the document allows: how many segments matched, and what the
    /// last matched one reached (`None` when none matched).
    fn walk(&self, segs: &[Seg]) -> (usize, Option<Found<'_, 't>>) {
        let mut table: Option<&DeTable<'t>> = Some(&self.root);
        let mut array: Option<&[Spanned<DeValue<'t>>]> = None;
        let mut found = None;
        for (depth, seg) in segs.iter().enumerate() {
            let next: Option<Found<'_, 't>> = match (seg, table, array) {
                (Seg::Key(k), Some(t), _) => {
                    t.iter().find(|(key, _)| &**key.get_ref() == k.as_str()).map(|(key, v)| Found { value: v.get_ref(), span: key.span() })
                }
                (Seg::Index(i), _, Some(a)) => a.get(*i).map(|v| Found { value: v.get_ref(), span: v.span() }),
                _ => None,
            };
            let Some(f) = next else { return (depth, found) };
            table = None;
            array = None;
            match f.value {
                DeValue::Table(t) => table = Some(t),
                DeValue::Array(a) => array = Some(a),
                _ => {}
            }
            found = Some(f);
        }
        (segs.len(), found)
    }

    /// Whether the key path is written in the file (as a key, a table or an array element).
    pub fn contains(&self, key: &str) -> bool {
        parse_key_path(key).is_some_and(|segs| !segs.is_empty() && self.find(&segs).is_some())
    }

    /// The 1-based line and column of a key path: of the key itself (its table header for a
    /// table), of the element for an index; of its deepest ancestor in the file when the key is
    /// absent (a default value); `None` when nothing of it is written.
    pub fn line_of(&self, key: &str) -> Option<(usize, usize)> {
        let segs = parse_key_path(key)?;
        self.line_of_segs(&segs)
    }

    fn line_of_segs(&self, segs: &[Seg]) -> Option<(usize, usize)> {
        let (_, found) = self.walk(segs);
        found.map(|f| line_col(self.text, f.span.start))
    }

    /// Gives every issue without a line the line of its key ([`Document::line_of`]).
    pub fn locate(&self, mut issues: Vec<InputIssue>) -> Vec<InputIssue> {
        for it in issues.iter_mut().filter(|i| i.line.is_none() && !i.key.is_empty()) {
            it.line = self.line_of(&it.key);
        }
        issues
    }

    /// [`Document::locate`] for issues found in a sub-document written at `prefix` (an inline
    /// `[base]` scenario of a sweep file): their keys become full paths of this file.
    pub fn locate_under(&self, prefix: &str, mut issues: Vec<InputIssue>) -> Vec<InputIssue> {
        for it in &mut issues {
            it.key = if it.key.is_empty() { prefix.to_string() } else { format!("{prefix}.{}", it.key) };
            it.line = self.line_of(&it.key);
        }
        issues
    }

    /// The key path with array-of-tables indices replaced by the entry's `kind` (or nothing),
    /// as the word tables are keyed: `controller[nn].gains.kv`, `axis[].key`.
    fn normalized(&self, segs: &[Seg]) -> String {
        let mut s = String::new();
        for (i, seg) in segs.iter().enumerate() {
            match seg {
                Seg::Key(_) => {
                    if !s.is_empty() {
                        s.push('.');
                    }
                    s.push_str(&key_path(std::slice::from_ref(seg)));
                }
                Seg::Index(_) => {
                    let kind = self.find(&segs[..=i]).and_then(|f| match f.value {
                        DeValue::Table(t) => t.iter().find(|(k, _)| k.get_ref() == "kind").and_then(|(_, v)| v.get_ref().as_str()),
                        _ => None,
                    });
                    s.push('[');
                    s.push_str(kind.filter(|k| bare(k)).unwrap_or(""));
                    s.push(']');
                }
            }
        }
        s
    }

    /// Words for the value expected at `segs`.
    fn words_at(&self, segs: &[Seg], words: Words) -> Option<String> {
        let norm = self.normalized(segs);
        if let Some(w) = lookup(words, &norm) {
            return Some(w.to_string());
        }
        // An element of a list of numbers with units `[u0, u1, …]`: "a number [u_i]".
        if let Some((Seg::Index(i), parent)) = segs.split_last() {
            let pw = lookup(words, &self.normalized(parent)).filter(|w| w.starts_with("a list of"))?;
            let units = pw.rsplit_once('[').and_then(|(_, u)| u.strip_suffix(']'))?;
            let unit = units.split(',').map(str::trim).nth(*i)?;
            return Some(format!("a number [{unit}] (`{}` is {pw})", key_path(parent)));
        }
        None
    }

    /// The value at `segs` as written (canonical TOML, shortened), and its type in words.
    fn value_at(&self, segs: &[Seg]) -> Option<(String, &'static str)> {
        let f = self.find(segs)?;
        let mut s = String::new();
        render(f.value, &mut s, 60);
        Some((s, type_words(f.value)))
    }

    /// Turns a deserialisation error into an issue.
    fn issue(&self, e: &DeError, words: Words) -> InputIssue {
        let mut segs = e.path.clone().unwrap_or_default();
        if let Kind::MissingField(f) = &e.kind {
            segs.push(Seg::Key(f.to_string()));
        }
        let key = key_path(&segs);
        let line = self.line_of_segs(&segs);
        let written = self.value_at(&segs);
        let described = self.words_at(&segs, words);
        let (value, expected) = match &e.kind {
            Kind::Custom(msg) => (written.map(|w| w.0), described.map_or_else(|| msg.clone(), |d| format!("{d}; {msg}"))),
            Kind::Type { found, expected } => {
                let value = match written {
                    Some((w, t)) => format!("{w} ({t})"),
                    None => found.clone(),
                };
                (Some(value), described.unwrap_or_else(|| translate(expected)))
            }
            Kind::Value { found, expected } => {
                (Some(written.map_or_else(|| found.clone(), |w| w.0)), described.unwrap_or_else(|| translate(expected)))
            }
            Kind::Length { found, expected } => {
                let what = described.unwrap_or_else(|| translate(expected));
                (written.map(|w| w.0), format!("{what} (found {found} element{})", if *found == 1 { "" } else { "s" }))
            }
            Kind::Extra { consumed, found } => {
                let what = described.unwrap_or_else(|| format!("a list of {consumed} value{}", if *consumed == 1 { "" } else { "s" }));
                (written.map(|w| w.0), format!("{what} (found {found} elements)"))
            }
            Kind::UnknownVariant { variant, expected } => {
                (Some(written.map_or_else(|| format!("{variant:?}"), |w| w.0)), one_of(variant, expected))
            }
            Kind::UnknownField { field, expected } => {
                let hint = suggest(field, expected).map_or(String::new(), |s| format!(" (did you mean `{s}`?)"));
                let exp = if expected.is_empty() {
                    format!("no key here{hint}")
                } else {
                    let list: Vec<String> = expected.iter().map(|v| format!("`{v}`")).collect();
                    format!("a known key{hint}: one of {}", list.join(", "))
                };
                (None, exp)
            }
            Kind::MissingField(_) => {
                (None, described.map_or_else(|| "this key: it is required".to_string(), |d| format!("this key (it is required): {d}")))
            }
        };
        InputIssue { key, value, expected, line }
    }
}

/// 1-based (line, column) of a byte offset; the column counts characters.
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let mut end = offset.min(text.len());
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    let before = &text[..end];
    let line = before.matches('\n').count() + 1;
    let col = before.rfind('\n').map_or(before, |i| &before[i + 1..]).chars().count() + 1;
    (line, col)
}

fn type_words(v: &DeValue<'_>) -> &'static str {
    match v {
        DeValue::String(_) => "a string",
        DeValue::Integer(_) => "an integer",
        DeValue::Float(_) => "a number",
        DeValue::Boolean(_) => "a boolean",
        DeValue::Datetime(_) => "a date-time",
        DeValue::Array(_) => "a list",
        DeValue::Table(_) => "a table",
    }
}

/// Writes `v` as TOML on one line, cut after about `budget` characters.
fn render(v: &DeValue<'_>, out: &mut String, budget: usize) {
    if out.chars().count() > budget {
        return;
    }
    match v {
        DeValue::String(s) => {
            out.push('"');
            for c in s.chars() {
                push_quoted_char(out, c);
                if out.chars().count() > budget {
                    out.push('…');
                    return;
                }
            }
            out.push('"');
        }
        DeValue::Integer(i) => {
            let prefix = match i.radix() {
                2 => "0b",
                8 => "0o",
                16 => "0x",
                _ => "",
            };
            let (sign, digits) = match i.as_str().strip_prefix('-') {
                Some(d) => ("-", d),
                None => ("", i.as_str().strip_prefix('+').unwrap_or(i.as_str())),
            };
            out.push_str(sign);
            out.push_str(prefix);
            push_cut(out, digits, budget);
        }
        DeValue::Float(f) => push_cut(out, f.as_str(), budget),
        DeValue::Boolean(b) => out.push_str(if *b { "true" } else { "false" }),
        DeValue::Datetime(d) => out.push_str(&d.to_string()),
        DeValue::Array(a) => {
            out.push('[');
            for (i, x) in a.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                if out.chars().count() > budget {
                    out.push('…');
                    break;
                }
                render(x.get_ref(), out, budget);
            }
            out.push(']');
        }
        DeValue::Table(t) => {
            out.push('{');
            for (i, (k, x)) in t.iter().enumerate() {
                out.push_str(if i > 0 { ", " } else { " " });
                if out.chars().count() > budget {
                    out.push('…');
                    break;
                }
                out.push_str(&key_path(&[Seg::Key(k.get_ref().to_string())]));
                out.push_str(" = ");
                render(x.get_ref(), out, budget);
            }
            out.push_str(if t.is_empty() { "}" } else { " }" });
        }
    }
}

fn push_cut(out: &mut String, s: &str, budget: usize) {
    let room = budget.saturating_sub(out.chars().count()).max(8);
    if s.chars().count() > room {
        out.extend(s.chars().take(room));
        out.push('…');
    } else {
        out.push_str(s);
    }
}

/// serde's expectation (`f64`, `a sequence`, `an array of length 2`, `struct X`) in words.
fn translate(expected: &str) -> String {
    let e = expected.trim();
    let words = match e {
        "f64" | "f32" => "a number",
        "u64" | "usize" => "a whole number >= 0",
        "u32" => "a whole number in 0..=4294967295",
        "u16" => "a whole number in 0..=65535",
        "u8" => "a whole number in 0..=255",
        "i64" | "isize" | "i32" | "i16" | "i8" => "a whole number",
        "a boolean" | "bool" => "true or false",
        "a string" | "string" | "a borrowed string" => "a string",
        "path string" | "a borrowed path" => "a file path (a string)",
        "a sequence" => "a list",
        "a map" | "map" => "a table",
        "any valid TOML value" => "a TOML value",
        "a char" | "char" => "a single character",
        _ => "",
    };
    if !words.is_empty() {
        return words.to_string();
    }
    if let Some(n) = e.strip_prefix("an array of length ").and_then(|n| n.parse::<usize>().ok()) {
        return format!("a list of {n} value{}", if n == 1 { "" } else { "s" });
    }
    if e.starts_with("struct ") {
        return "a table".into();
    }
    if e.starts_with("enum ") || e == "variant identifier" {
        return "one of the names in the docs".into();
    }
    e.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::scenario_words;

    /// The word table covers the schema: every key of scenarios with every kind written out
    /// (all defaults filled in by serialising them) has words.
    #[test]
    fn every_scenario_key_has_words() {
        let disturbances = "[[disturbance]]\nkind='torque_step'\namplitude=[1,1]\n[[disturbance]]\nkind='torque_pulse'\namplitude=[1,1]\nperiod=1\nwidth=0.5\n\
            [[disturbance]]\nkind='torque_sine'\namplitude=[1,1]\nfrequency=1\n[[disturbance]]\nkind='torque_noise'\nstd=[1,1]\nbandwidth=1\nseed=3\n\
            [[disturbance]]\nkind='friction'\n[[disturbance]]\nkind='velocity_jump'\ntime=1\ndelta=[1,1]\n\
            [[disturbance]]\nkind='pose_jump'\ntime=1\ndelta=[1,1,1]\n[[disturbance]]\nkind='payload'\nmass=1\n\
            [[disturbance]]\nkind='sensor_noise'\nseed=2\n[[disturbance]]\nkind='delay'\nticks=1\nend=2\n";
        let controllers = "[[controller]]\nkind='kinematic_pd'\n[[controller]]\nkind='computed_torque'\n\
            [[controller]]\nkind='nn'\n[controller.network]\nweights='w.json'\nseed=1\n[[controller]]\nkind='open_loop'\npath='u.csv'\n";
        for reference in [
            "kind='line'",
            "kind='circle'",
            "kind='figure_eight'",
            "kind='waypoints'\npoints=[[0,0,0],[1,1,1]]",
            "kind='csv'\npath='r.csv'",
        ] {
            let text = format!(
                "name='a'\n[simulation]\ntorque_limit=1\n[motors]\n[model.motors]\n[metrics]\ntransient=1\nsettling_tolerance=1\nsteady_state_window=1\n\
                 [reference]\n{reference}\n{controllers}{disturbances}"
            );
            let sc: crate::scenario::Scenario = Document::parse(&text).unwrap().deserialize(scenario_words).unwrap();
            let full = toml::to_string(&sc).unwrap();
            let doc = Document::parse(&full).unwrap();
            let mut stack: Vec<(Vec<Seg>, &DeValue<'_>)> =
                doc.root.iter().map(|(k, v)| (vec![Seg::Key(k.get_ref().to_string())], v.get_ref())).collect();
            let mut checked = 0;
            while let Some((segs, v)) = stack.pop() {
                let element = matches!(segs.last(), Some(Seg::Index(_)));
                let list_element =
                    element && doc.words_at(&segs[..segs.len() - 1], scenario_words).is_some_and(|w| w.starts_with("a list of"));
                if !list_element {
                    assert!(
                        doc.words_at(&segs, scenario_words).is_some(),
                        "no words for `{}` ({})",
                        key_path(&segs),
                        doc.normalized(&segs)
                    );
                    checked += 1;
                }
                match v {
                    DeValue::Table(t) => stack.extend(t.iter().map(|(k, x)| {
                        let mut p = segs.clone();
                        p.push(Seg::Key(k.get_ref().to_string()));
                        (p, x.get_ref())
                    })),
                    DeValue::Array(a) => stack.extend(a.iter().enumerate().map(|(i, x)| {
                        let mut p = segs.clone();
                        p.push(Seg::Index(i));
                        (p, x.get_ref())
                    })),
                    _ => {}
                }
            }
            assert!(checked > 100, "{checked}");
        }
    }

    /// Every key path of a document, tables and list elements included.
    fn every_path(doc: &Document<'_>) -> Vec<Vec<Seg>> {
        let mut paths = Vec::new();
        let mut stack: Vec<(Vec<Seg>, &DeValue<'_>)> =
            doc.root.iter().map(|(k, v)| (vec![Seg::Key(k.get_ref().to_string())], v.get_ref())).collect();
        while let Some((segs, v)) = stack.pop() {
            match v {
                DeValue::Table(t) => stack.extend(t.iter().map(|(k, x)| {
                    let mut p = segs.clone();
                    p.push(Seg::Key(k.get_ref().to_string()));
                    (p, x.get_ref())
                })),
                DeValue::Array(a) => stack.extend(a.iter().enumerate().map(|(i, x)| {
                    let mut p = segs.clone();
                    p.push(Seg::Index(i));
                    (p, x.get_ref())
                })),
                _ => {}
            }
            paths.push(segs);
        }
        paths
    }

    /// The other direction of [`every_scenario_key_has_words`]: the word table names no key the
    /// schema lacks. Every pattern in `SCENARIO_WORDS` is a key path of some scenario with every
    /// kind, every optional table and a registered kind's `params` written out (all defaults
    /// filled in by serialising them), so the table cannot keep a key the types dropped.
    #[test]
    fn every_scenario_word_names_a_schema_key() {
        let disturbances = "[[disturbance]]\nkind='torque_step'\namplitude=[1,1]\n[[disturbance]]\nkind='torque_pulse'\namplitude=[1,1]\nperiod=1\nwidth=0.5\n\
            [[disturbance]]\nkind='torque_sine'\namplitude=[1,1]\nfrequency=1\n[[disturbance]]\nkind='torque_noise'\nstd=[1,1]\nbandwidth=1\nseed=3\n\
            [[disturbance]]\nkind='friction'\n[[disturbance]]\nkind='velocity_jump'\ntime=1\ndelta=[1,1]\n\
            [[disturbance]]\nkind='pose_jump'\ntime=1\ndelta=[1,1,1]\n[[disturbance]]\nkind='payload'\nmass=1\n\
            [[disturbance]]\nkind='sensor_noise'\nseed=2\n[[disturbance]]\nkind='delay'\nticks=1\nend=2\n";
        let controllers = "[[controller]]\nkind='kinematic_pd'\nname='pd'\n[[controller]]\nkind='computed_torque'\n\
            [[controller]]\nkind='nn'\n[controller.network]\nweights='w.json'\nseed=1\n[controller.tuning]\n\
            [[controller]]\nkind='open_loop'\npath='u.csv'\n[[controller]]\nkind='ramsete'\n[controller.params]\nb=2\n";
        let mut paths = std::collections::BTreeSet::new();
        for reference in [
            "kind='line'",
            "kind='circle'",
            "kind='figure_eight'",
            "kind='waypoints'\npoints=[[0,0,0],[1,1,1]]",
            "kind='csv'\npath='r.csv'",
        ] {
            let text = format!(
                "name='a'\ndescription='d'\n[simulation]\ntorque_limit=1\nmax_speed=1\nmax_yaw_rate=1\nseed=1\n[simulation.velocity_loop]\n\
                 [motors]\n[model.motors]\n[metrics]\ntransient=1\nsettling_tolerance=1\nsteady_state_window=1\n\
                 [reference]\n{reference}\n{controllers}{disturbances}"
            );
            let sc: crate::scenario::Scenario = Document::parse(&text).unwrap().deserialize(scenario_words).unwrap();
            let full = toml::to_string(&sc).unwrap();
            let doc = Document::parse(&full).unwrap();
            for segs in every_path(&doc) {
                let norm = doc.normalized(&segs);
                paths.insert(crate::diag::star(&norm));
                paths.insert(norm);
            }
        }
        let missing: Vec<&str> = crate::scenario::SCENARIO_WORDS.iter().map(|(k, _)| *k).filter(|k| !paths.contains(*k)).collect();
        assert!(missing.is_empty(), "words for keys no scenario has: {missing:?}\n(keys: {paths:?})");
    }

    #[test]
    fn lines_count_characters() {
        let t = "a = 1\r\n日本 = 2\nx";
        assert_eq!(line_col(t, 0), (1, 1));
        assert_eq!(line_col(t, t.find('=').unwrap()), (1, 3));
        let second = t.rfind('=').unwrap();
        assert_eq!(line_col(t, second), (2, 4));
        assert_eq!(line_col(t, t.len() + 10), (3, 2));
    }
}
