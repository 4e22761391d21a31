//! Diagnostics for input files: TOML text to typed values, with messages that name the file,
//! the full key path, its line and column, the value as written and what was expected in words;
//! and the helpers that print messages safely.
//!
//! One module for every TOML reader (scenario, sweep, tune and training-settings files):
//!
//! - [`Document`] parses the text keeping the span of every key and value, so any key path —
//!   `controller[1].gains.k4[0]`, `disturbance[2]`, `model.motors.resistance` — maps to a line
//!   and column ([`Document::locate`]), whether the problem was found while deserialising or
//!   later by validation. A key absent from the file is located at its deepest ancestor that is
//!   present (the `[[controller]]` header of an entry whose default name collides).
//! - [`Document::deserialize`] runs serde over the document with a deserializer that tracks the
//!   key path, so a type error deep in a sub-table names its full path; that refuses extra
//!   elements in fixed-size arrays (`[f64; 3]` given six values — serde stops reading after the
//!   third and TOML's own deserializer never looks at the rest); and that suggests the nearest
//!   valid key for an unknown one ("did you mean `platform_mass`?", by edit distance).
//! - Internally tagged enums (`kind = "…"`) are declared with the crate-private `tagged_enum!`
//!   macro: serde's derive for them buffers the table and loses the key path (and the array
//!   check) inside; the macro reads `kind` first and deserialises the variant's fields straight
//!   from the document ([`deserialize_tagged`]).
//! - [`num`] prints floats compactly (shortest round trip; scientific outside 1e-5 … 1e15), and
//!   [`compact_numbers`] rewrites the long decimals of `f64`'s `Display` (`1e308` prints 309
//!   digits) in finished messages; [`printable`] and [`printable_text`] escape control and
//!   other non-printing characters (terminal escape sequences, bidi overrides) in names and
//!   messages before they reach a terminal.
//!
//! Expected types in words come from per-format tables ([`scenario_words`], [`SWEEP_WORDS`],
//! [`TUNE_WORDS`], [`TRAIN_WORDS`]), with the units of `docs/scenarios.md`; keys without an
//! entry get serde's expectation translated into words (`f64` → "a number").

use crate::error::{InputError, InputIssue};
use serde::de::{self, DeserializeOwned, DeserializeSeed, IntoDeserializer, Unexpected, Visitor};
use std::borrow::Cow;
use std::cell::RefCell;
use std::fmt;
use toml::de::{DeTable, DeValue};
use toml::Spanned;

// ---------------------------------------------------------------------------------------------
// Key paths
// ---------------------------------------------------------------------------------------------

/// One step of a key path: a table key or a 0-based array index.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Seg {
    /// A table key.
    Key(String),
    /// An array index.
    Index(usize),
}

/// Whether a key can be written bare in a key path (`[A-Za-z0-9_-]+`).
fn bare(k: &str) -> bool {
    !k.is_empty() && k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

/// Writes a key path: `controller[1].gains.k4[0]`; keys that are not bare are quoted
/// (`"odd key"`), with non-printing characters escaped.
pub fn key_path(segs: &[Seg]) -> String {
    let mut s = String::new();
    for seg in segs {
        match seg {
            Seg::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                if bare(k) {
                    s.push_str(k);
                } else {
                    s.push('"');
                    for c in k.chars() {
                        push_quoted_char(&mut s, c);
                    }
                    s.push('"');
                }
            }
            Seg::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

/// Pushes `c` as it appears inside a double-quoted string of a key path or a message: `"` and
/// `\` get a backslash, non-printing characters become `\u{..}` (what [`parse_key_path`] reads).
fn push_quoted_char(out: &mut String, c: char) {
    match c {
        '"' => out.push_str("\\\""),
        '\\' => out.push_str("\\\\"),
        c if needs_escape(c, false) => out.push_str(&format!("\\u{{{:x}}}", c as u32)),
        c => out.push(c),
    }
}

/// Parses a key path as [`key_path`] writes it; `None` if it is malformed.
pub fn parse_key_path(text: &str) -> Option<Vec<Seg>> {
    let mut segs = Vec::new();
    let mut chars = text.chars().peekable();
    let mut need_key = true;
    while let Some(&c) = chars.peek() {
        if need_key {
            if c == '"' {
                chars.next();
                let mut k = String::new();
                loop {
                    match chars.next()? {
                        '"' => break,
                        '\\' => match chars.next()? {
                            'u' => {
                                if chars.next()? != '{' {
                                    return None;
                                }
                                let mut hex = String::new();
                                loop {
                                    match chars.next()? {
                                        '}' => break,
                                        h => hex.push(h),
                                    }
                                }
                                k.push(char::from_u32(u32::from_str_radix(&hex, 16).ok()?)?);
                            }
                            e => k.push(e),
                        },
                        ch => k.push(ch),
                    }
                }
                segs.push(Seg::Key(k));
            } else {
                let mut k = String::new();
                while let Some(&ch) = chars.peek() {
                    if ch.is_ascii_alphanumeric() || ch == '_' || ch == '-' {
                        k.push(ch);
                        chars.next();
                    } else {
                        break;
                    }
                }
                if k.is_empty() {
                    return None;
                }
                segs.push(Seg::Key(k));
            }
            need_key = false;
        } else if c == '[' {
            chars.next();
            let mut n = String::new();
            loop {
                match chars.next()? {
                    ']' => break,
                    d if d.is_ascii_digit() => n.push(d),
                    _ => return None,
                }
            }
            segs.push(Seg::Index(n.parse().ok()?));
        } else if c == '.' {
            chars.next();
            need_key = true;
        } else {
            return None;
        }
    }
    if need_key && !segs.is_empty() {
        return None;
    }
    Some(segs)
}

// ---------------------------------------------------------------------------------------------
// The spanned document
// ---------------------------------------------------------------------------------------------

/// Words for the expected value at a key (see [`scenario_words`]): given the key path with the
/// index of every array-of-tables entry replaced by its `kind` (`controller[nn].gains.kv`) or by
/// nothing (`axis[].key`).
pub type Words = fn(&str) -> Option<&'static str>;

/// Parses `text` and deserialises it as `T`: every problem is an issue of `origin` with its
/// key path and line (the readers of sweep, tune and training-settings files).
pub fn from_str<T: DeserializeOwned>(text: &str, origin: &str, words: Words) -> Result<T, InputError> {
    let doc = Document::parse(text).map_err(|i| InputError::one(origin, i))?;
    doc.deserialize(words).map_err(|issues| InputError::Invalid { file: origin.to_string(), issues })
}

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

/// Looks `norm` up: exactly, then with every `[kind]` replaced by `[*]`.
fn lookup(words: Words, norm: &str) -> Option<&'static str> {
    words(norm).or_else(|| {
        let starred = star(norm);
        if starred != norm {
            words(&starred)
        } else {
            None
        }
    })
}

/// `a[x].b[]` → `a[*].b[*]`.
fn star(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut depth = 0;
    for c in s.chars() {
        match c {
            '[' => {
                depth += 1;
                out.push_str("[*");
            }
            ']' => {
                depth -= 1;
                out.push(']');
            }
            _ if depth > 0 => {}
            c => out.push(c),
        }
    }
    out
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

// ---------------------------------------------------------------------------------------------
// The deserializer
// ---------------------------------------------------------------------------------------------

/// The key path of a value being deserialised: a linked list through the call stack.
enum Node<'a> {
    Root,
    Key(&'a Node<'a>, &'a str),
    Index(&'a Node<'a>, usize),
}

impl Node<'_> {
    fn segs(&self) -> Vec<Seg> {
        let mut v = Vec::new();
        let mut n = self;
        loop {
            match n {
                Node::Root => break,
                Node::Key(p, k) => {
                    v.push(Seg::Key(k.to_string()));
                    n = p;
                }
                Node::Index(p, i) => {
                    v.push(Seg::Index(*i));
                    n = p;
                }
            }
        }
        v.reverse();
        v
    }
}

/// What went wrong, structured (serde's error constructors are overridden to keep it).
#[derive(Clone, Debug)]
enum Kind {
    Custom(String),
    Type { found: String, expected: String },
    Value { found: String, expected: String },
    Length { found: usize, expected: String },
    Extra { consumed: usize, found: usize },
    UnknownVariant { variant: String, expected: &'static [&'static str] },
    UnknownField { field: String, expected: &'static [&'static str] },
    MissingField(&'static str),
}

/// A deserialisation error with the key path where it happened.
#[derive(Clone, Debug)]
struct DeError {
    path: Option<Vec<Seg>>,
    kind: Kind,
}

impl DeError {
    fn new(kind: Kind) -> Self {
        Self { path: None, kind }
    }

    /// Records where the error happened, unless a deeper value already did.
    fn at(mut self, node: &Node<'_>) -> Self {
        if self.path.is_none() {
            self.path = Some(node.segs());
        }
        self
    }
}

impl fmt::Display for DeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(p) = &self.path {
            write!(f, "`{}`: ", key_path(p))?;
        }
        match &self.kind {
            Kind::Custom(m) => write!(f, "{m}"),
            Kind::Type { found, expected } | Kind::Value { found, expected } => write!(f, "{found}, expected {expected}"),
            Kind::Length { found, expected } => write!(f, "{found} elements, expected {expected}"),
            Kind::Extra { consumed, found } => write!(f, "{found} elements, expected {consumed}"),
            Kind::UnknownVariant { variant, expected } => write!(f, "unknown variant `{variant}`, expected one of {expected:?}"),
            Kind::UnknownField { field, expected } => write!(f, "unknown field `{field}`, expected one of {expected:?}"),
            Kind::MissingField(m) => write!(f, "missing field `{m}`"),
        }
    }
}

impl std::error::Error for DeError {}

fn unexpected(u: Unexpected<'_>) -> String {
    match u {
        Unexpected::Float(x) => format!("floating point {}", num(x)),
        Unexpected::Str(s) => format!("string {s:?}"),
        other => other.to_string(),
    }
}

impl de::Error for DeError {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        Self::new(Kind::Custom(msg.to_string()))
    }
    fn invalid_type(unexp: Unexpected<'_>, exp: &dyn de::Expected) -> Self {
        Self::new(Kind::Type { found: unexpected(unexp), expected: exp.to_string() })
    }
    fn invalid_value(unexp: Unexpected<'_>, exp: &dyn de::Expected) -> Self {
        Self::new(Kind::Value { found: unexpected(unexp), expected: exp.to_string() })
    }
    fn invalid_length(len: usize, exp: &dyn de::Expected) -> Self {
        Self::new(Kind::Length { found: len, expected: exp.to_string() })
    }
    fn unknown_variant(variant: &str, expected: &'static [&'static str]) -> Self {
        Self::new(Kind::UnknownVariant { variant: variant.to_string(), expected })
    }
    fn unknown_field(field: &str, expected: &'static [&'static str]) -> Self {
        Self::new(Kind::UnknownField { field: field.to_string(), expected })
    }
    fn missing_field(field: &'static str) -> Self {
        Self::new(Kind::MissingField(field))
    }
}

/// State shared by one deserialisation: extra array elements found (they do not stop it).
#[derive(Default)]
struct Ctx {
    extra: RefCell<Vec<DeError>>,
}

/// The struct name [`deserialize_tagged`] asks for: this deserializer then yields `kind` first.
const TAGGED: &str = "$wmr::diag::tagged";
const TAG: &str = "kind";

struct ValueDe<'a> {
    v: &'a DeValue<'a>,
    node: &'a Node<'a>,
    ctx: &'a Ctx,
    hide: &'a [&'a str],
}

fn integer<'de, V: Visitor<'de>>(i: &toml::de::DeInteger<'_>, visitor: V) -> Result<V::Value, DeError> {
    let (s, r) = (i.as_str(), i.radix());
    if let Ok(x) = i64::from_str_radix(s, r) {
        visitor.visit_i64(x)
    } else if let Ok(x) = u64::from_str_radix(s, r) {
        visitor.visit_u64(x)
    } else if let Ok(x) = i128::from_str_radix(s, r) {
        visitor.visit_i128(x)
    } else if let Ok(x) = u128::from_str_radix(s, r) {
        visitor.visit_u128(x)
    } else {
        Err(de::Error::custom("an integer that fits in 64 bits (this one overflows)"))
    }
}

impl<'de> de::Deserializer<'de> for ValueDe<'_> {
    type Error = DeError;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        let r = match self.v {
            DeValue::String(s) => visitor.visit_str(s),
            DeValue::Integer(i) => integer(i, visitor),
            DeValue::Float(f) => {
                // As TOML's own reader: `inf`/`nan` are numbers, an overflowing literal is not.
                match f.as_str().parse::<f64>() {
                    Ok(x) if x.is_finite() || f.as_str().contains("inf") || f.as_str().contains("nan") => visitor.visit_f64(x),
                    _ => Err(de::Error::custom("a number within ±1.8e308 (this one overflows)")),
                }
            }
            DeValue::Boolean(b) => visitor.visit_bool(*b),
            DeValue::Datetime(_) => Err(de::Error::invalid_type(Unexpected::Other("a date-time"), &visitor)),
            DeValue::Array(a) => {
                let mut seq = ArrayAccess { items: a, pos: 0, node: self.node, ctx: self.ctx };
                let v = visitor.visit_seq(&mut seq);
                if v.is_ok() && seq.pos < a.len() {
                    self.ctx.extra.borrow_mut().push(DeError::new(Kind::Extra { consumed: seq.pos, found: a.len() }).at(self.node));
                }
                v
            }
            DeValue::Table(t) => visitor.visit_map(TableAccess::new(t, self.node, self.ctx, self.hide, None)),
        };
        r.map_err(|e| e.at(self.node))
    }

    fn deserialize_option<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        let node = self.node;
        visitor.visit_some(self).map_err(|e| e.at(node))
    }

    fn deserialize_newtype_struct<V: Visitor<'de>>(self, _name: &'static str, visitor: V) -> Result<V::Value, DeError> {
        let node = self.node;
        visitor.visit_newtype_struct(self).map_err(|e| e.at(node))
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        name: &'static str,
        fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, DeError> {
        match self.v {
            DeValue::Table(t) if name == TAGGED => {
                visitor.visit_map(TableAccess::new(t, self.node, self.ctx, self.hide, fields.first().copied())).map_err(|e| e.at(self.node))
            }
            _ => self.deserialize_any(visitor),
        }
    }

    fn deserialize_enum<V: Visitor<'de>>(
        self,
        _name: &'static str,
        _variants: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, DeError> {
        let r = match self.v {
            DeValue::String(s) => visitor.visit_enum(de::value::StrDeserializer::<DeError>::new(s)),
            DeValue::Table(t) if t.len() == 1 => match t.iter().next() {
                Some((k, v)) => visitor.visit_enum(TableEnum { key: k.get_ref(), value: v.get_ref(), node: self.node, ctx: self.ctx }),
                None => Err(de::Error::invalid_type(Unexpected::Map, &visitor)),
            },
            other => Err(de::Error::invalid_type(unexpected_of(other), &visitor)),
        };
        r.map_err(|e| e.at(self.node))
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf unit unit_struct
        seq tuple tuple_struct map identifier ignored_any
    }
}

fn unexpected_of<'a>(v: &'a DeValue<'_>) -> Unexpected<'a> {
    match v {
        DeValue::String(s) => Unexpected::Str(s),
        DeValue::Integer(_) => Unexpected::Other("an integer"),
        DeValue::Float(_) => Unexpected::Other("a number"),
        DeValue::Boolean(b) => Unexpected::Bool(*b),
        DeValue::Datetime(_) => Unexpected::Other("a date-time"),
        DeValue::Array(_) => Unexpected::Seq,
        DeValue::Table(_) => Unexpected::Map,
    }
}

struct ArrayAccess<'a> {
    items: &'a [Spanned<DeValue<'a>>],
    pos: usize,
    node: &'a Node<'a>,
    ctx: &'a Ctx,
}

impl<'de> de::SeqAccess<'de> for ArrayAccess<'_> {
    type Error = DeError;

    fn next_element_seed<T: DeserializeSeed<'de>>(&mut self, seed: T) -> Result<Option<T::Value>, DeError> {
        let Some(item) = self.items.get(self.pos) else { return Ok(None) };
        let node = Node::Index(self.node, self.pos);
        self.pos += 1;
        seed.deserialize(ValueDe { v: item.get_ref(), node: &node, ctx: self.ctx, hide: &[] }).map(Some)
    }

    fn size_hint(&self) -> Option<usize> {
        Some(self.items.len() - self.pos.min(self.items.len()))
    }
}

struct TableAccess<'a> {
    entries: Vec<(&'a str, &'a DeValue<'a>)>,
    pos: usize,
    node: &'a Node<'a>,
    ctx: &'a Ctx,
}

impl<'a> TableAccess<'a> {
    /// The table's entries in key order, without `hide`, with `first` moved to the front.
    fn new(t: &'a DeTable<'a>, node: &'a Node<'a>, ctx: &'a Ctx, hide: &[&str], first: Option<&str>) -> Self {
        let mut entries: Vec<(&'a str, &'a DeValue<'a>)> =
            t.iter().map(|(k, v)| (&**k.get_ref(), v.get_ref())).filter(|(k, _)| !hide.contains(k)).collect();
        if let Some(i) = first.and_then(|f| entries.iter().position(|(k, _)| *k == f)) {
            let e = entries.remove(i);
            entries.insert(0, e);
        }
        Self { entries, pos: 0, node, ctx }
    }
}

impl<'de> de::MapAccess<'de> for TableAccess<'_> {
    type Error = DeError;

    fn next_key_seed<K: DeserializeSeed<'de>>(&mut self, seed: K) -> Result<Option<K::Value>, DeError> {
        let Some((k, _)) = self.entries.get(self.pos) else { return Ok(None) };
        let node = Node::Key(self.node, k);
        seed.deserialize(KeyDe { key: k }).map(Some).map_err(|e| e.at(&node))
    }

    fn next_value_seed<V: DeserializeSeed<'de>>(&mut self, seed: V) -> Result<V::Value, DeError> {
        let Some((k, v)) = self.entries.get(self.pos) else { return Err(de::Error::custom("a value after its key")) };
        self.pos += 1;
        let node = Node::Key(self.node, k);
        seed.deserialize(ValueDe { v, node: &node, ctx: self.ctx, hide: &[] })
    }

    fn size_hint(&self) -> Option<usize> {
        Some(self.entries.len() - self.pos.min(self.entries.len()))
    }
}

/// A table key, deserialised as a string (field names, variant names, map keys).
struct KeyDe<'a> {
    key: &'a str,
}

impl<'de> de::Deserializer<'de> for KeyDe<'_> {
    type Error = DeError;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        visitor.visit_str(self.key)
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf option unit unit_struct
        newtype_struct seq tuple tuple_struct map struct enum identifier ignored_any
    }
}

/// An enum written as a one-entry table `{ variant = value }`.
struct TableEnum<'a> {
    key: &'a str,
    value: &'a DeValue<'a>,
    node: &'a Node<'a>,
    ctx: &'a Ctx,
}

impl<'de, 'a> de::EnumAccess<'de> for TableEnum<'a> {
    type Error = DeError;
    type Variant = Self;

    fn variant_seed<V: DeserializeSeed<'de>>(self, seed: V) -> Result<(V::Value, Self), DeError> {
        let v = seed.deserialize(KeyDe { key: self.key })?;
        Ok((v, self))
    }
}

impl<'de> de::VariantAccess<'de> for TableEnum<'_> {
    type Error = DeError;

    fn unit_variant(self) -> Result<(), DeError> {
        match self.value {
            DeValue::Table(t) if t.is_empty() => Ok(()),
            other => Err(de::Error::invalid_type(unexpected_of(other), &"an empty table")),
        }
    }

    fn newtype_variant_seed<T: DeserializeSeed<'de>>(self, seed: T) -> Result<T::Value, DeError> {
        let node = Node::Key(self.node, self.key);
        seed.deserialize(ValueDe { v: self.value, node: &node, ctx: self.ctx, hide: &[] })
    }

    fn tuple_variant<V: Visitor<'de>>(self, _len: usize, visitor: V) -> Result<V::Value, DeError> {
        let node = Node::Key(self.node, self.key);
        de::Deserializer::deserialize_seq(ValueDe { v: self.value, node: &node, ctx: self.ctx, hide: &[] }, visitor)
    }

    fn struct_variant<V: Visitor<'de>>(self, _fields: &'static [&'static str], visitor: V) -> Result<V::Value, DeError> {
        let node = Node::Key(self.node, self.key);
        de::Deserializer::deserialize_map(ValueDe { v: self.value, node: &node, ctx: self.ctx, hide: &[] }, visitor)
    }
}

// ---------------------------------------------------------------------------------------------
// Internally tagged enums
// ---------------------------------------------------------------------------------------------

/// Deserialises an internally tagged enum — a table with `kind = "variant"` and the variant's
/// fields — into `T`, the same enum derived *externally* tagged (what `tagged_enum!`
/// generates). With [`Document`]'s deserializer the table yields `kind` first and the fields
/// are read straight from the document, so key paths, spans and the array-length check carry
/// through; any other deserializer (`toml::from_str`, `toml::Value::try_into`) gets the same
/// result, with messages that stop at the entry.
pub fn deserialize_tagged<'de, D, T>(d: D) -> Result<T, D::Error>
where
    D: de::Deserializer<'de>,
    T: de::Deserialize<'de>,
{
    d.deserialize_struct(TAGGED, &[TAG], TaggedVisitor(std::marker::PhantomData))
}

struct TaggedVisitor<T>(std::marker::PhantomData<T>);

impl<'de, T: de::Deserialize<'de>> Visitor<'de> for TaggedVisitor<T> {
    type Value = T;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "a table with `{TAG}`")
    }

    fn visit_map<M: de::MapAccess<'de>>(self, map: M) -> Result<T, M::Error> {
        match visit_tagged::<M, T, Never>(map, false)? {
            Ok(t) => Ok(t),
            Err((_, never)) => match never {},
        }
    }
}

/// Never deserialised: the "other kinds" of a closed tagged enum.
enum Never {}

impl<'de> de::Deserialize<'de> for Never {
    fn deserialize<D: de::Deserializer<'de>>(_: D) -> Result<Self, D::Error> {
        Err(de::Error::custom("no other kind"))
    }
}

/// Like [`deserialize_tagged`], but a `kind` that is not one of `T`'s variants is not an error:
/// the entry's other keys are deserialised as `U` instead and returned with the kind
/// (`Err((kind, u))`), key paths and spans carrying through as for `T`. This is how scenario
/// files name controller kinds that a registry, not the schema, knows (`kind = "my_mpc"`).
pub fn deserialize_tagged_or<'de, D, T, U>(d: D) -> Result<Result<T, (String, U)>, D::Error>
where
    D: de::Deserializer<'de>,
    T: de::Deserialize<'de>,
    U: de::Deserialize<'de>,
{
    struct Open<T, U>(std::marker::PhantomData<(T, U)>);
    impl<'de, T: de::Deserialize<'de>, U: de::Deserialize<'de>> Visitor<'de> for Open<T, U> {
        type Value = Result<T, (String, U)>;
        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            write!(f, "a table with `{TAG}`")
        }
        fn visit_map<M: de::MapAccess<'de>>(self, map: M) -> Result<Self::Value, M::Error> {
            visit_tagged::<M, T, U>(map, true)
        }
    }
    d.deserialize_struct(TAGGED, &[TAG], Open::<T, U>(std::marker::PhantomData))
}

/// The body of both tagged visitors: reads `kind`, then the variant's fields as `T` (a kind
/// among `T`'s variants) or, when `open`, the other keys as `U`.
fn visit_tagged<'de, M, T, U>(mut map: M, open: bool) -> Result<Result<T, (String, U)>, M::Error>
where
    M: de::MapAccess<'de>,
    T: de::Deserialize<'de>,
    U: de::Deserialize<'de>,
{
    let mut rest = toml::Table::new();
    let mut kind = None;
    let variants = variants_of::<T>();
    let seed_variants: &'static [&'static str] = if open { &[] } else { variants };
    while let Some(key) = map.next_key::<String>()? {
        if key == TAG && kind.is_none() {
            // Checked here, as the value of `kind`, so an unknown one is reported at its key.
            let k: String = map.next_value_seed(KindSeed(seed_variants))?;
            if rest.is_empty() {
                // `kind` first: the remaining fields stream through the same map.
                if variants.contains(&k.as_str()) {
                    return T::deserialize(TaggedEnum { kind: k, map }).map(Ok);
                }
                return U::deserialize(de::value::MapAccessDeserializer::new(map)).map(|u| Err((k, u)));
            }
            kind = Some(k);
        } else {
            let v: toml::Value = map.next_value()?;
            rest.insert(key, v);
        }
    }
    let Some(kind) = kind else { return Err(de::Error::missing_field(TAG)) };
    // Another deserializer gave `kind` after other keys: the fields were buffered.
    if !variants.contains(&kind.as_str()) {
        return U::deserialize(toml::Value::Table(rest)).map(|u| Err((kind, u))).map_err(|e| de::Error::custom(e.message().trim()));
    }
    let mut outer = toml::Table::new();
    outer.insert(kind, toml::Value::Table(rest));
    T::deserialize(toml::Value::Table(outer)).map(Ok).map_err(|e| de::Error::custom(e.message().trim()))
}

/// The variant names of an enum `T` (what its derived `Deserialize` passes to
/// `deserialize_enum`), found by asking it to deserialise from a deserializer that only
/// records them.
fn variants_of<'de, T: de::Deserialize<'de>>() -> &'static [&'static str] {
    struct Probe<'a>(&'a std::cell::Cell<&'static [&'static str]>);
    impl<'de> de::Deserializer<'de> for Probe<'_> {
        type Error = de::value::Error;
        fn deserialize_any<V: Visitor<'de>>(self, _visitor: V) -> Result<V::Value, Self::Error> {
            Err(de::Error::custom("probe"))
        }
        fn deserialize_enum<V: Visitor<'de>>(
            self,
            _name: &'static str,
            variants: &'static [&'static str],
            _visitor: V,
        ) -> Result<V::Value, Self::Error> {
            self.0.set(variants);
            Err(de::Error::custom("probe"))
        }
        serde::forward_to_deserialize_any! {
            bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf option unit unit_struct
            newtype_struct seq tuple tuple_struct map struct identifier ignored_any
        }
    }
    let cell = std::cell::Cell::new(&[][..]);
    let _ = T::deserialize(Probe(&cell));
    cell.get()
}

/// The value of `kind`: a string naming one of `variants` (none listed: any string).
struct KindSeed(&'static [&'static str]);

impl<'de> DeserializeSeed<'de> for KindSeed {
    type Value = String;

    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<String, D::Error> {
        d.deserialize_str(self)
    }
}

impl<'de> Visitor<'de> for KindSeed {
    type Value = String;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "the name of a kind")
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<String, E> {
        if self.0.is_empty() || self.0.contains(&v) {
            Ok(v.to_string())
        } else {
            Err(E::unknown_variant(v, self.0))
        }
    }
}

/// `kind` and the rest of the entry's map, as an externally tagged enum.
struct TaggedEnum<M> {
    kind: String,
    map: M,
}

impl<'de, M: de::MapAccess<'de>> de::Deserializer<'de> for TaggedEnum<M> {
    type Error = M::Error;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, M::Error> {
        visitor.visit_enum(self)
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf option unit unit_struct
        newtype_struct seq tuple tuple_struct map struct enum identifier ignored_any
    }
}

impl<'de, M: de::MapAccess<'de>> de::EnumAccess<'de> for TaggedEnum<M> {
    type Error = M::Error;
    type Variant = TaggedVariant<M>;

    fn variant_seed<V: DeserializeSeed<'de>>(self, seed: V) -> Result<(V::Value, TaggedVariant<M>), M::Error> {
        let v = seed.deserialize(<String as IntoDeserializer<'de, M::Error>>::into_deserializer(self.kind))?;
        Ok((v, TaggedVariant(self.map)))
    }
}

struct TaggedVariant<M>(M);

impl<'de, M: de::MapAccess<'de>> de::VariantAccess<'de> for TaggedVariant<M> {
    type Error = M::Error;

    fn unit_variant(mut self) -> Result<(), M::Error> {
        match self.0.next_key::<String>()? {
            None => Ok(()),
            Some(k) => Err(de::Error::unknown_field(&k, &[])),
        }
    }

    fn newtype_variant_seed<T: DeserializeSeed<'de>>(self, seed: T) -> Result<T::Value, M::Error> {
        seed.deserialize(de::value::MapAccessDeserializer::new(self.0))
    }

    fn tuple_variant<V: Visitor<'de>>(self, _len: usize, _visitor: V) -> Result<V::Value, M::Error> {
        Err(de::Error::custom("a table of named keys"))
    }

    fn struct_variant<V: Visitor<'de>>(self, _fields: &'static [&'static str], visitor: V) -> Result<V::Value, M::Error> {
        visitor.visit_map(self.0)
    }
}

/// Declares an enum stored as a table with `kind = "variant"` (serde's internally tagged
/// representation, `#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]`)
/// whose `Deserialize` keeps key paths inside the variant (see [`deserialize_tagged`]).
///
/// Write the enum as usual inside the macro, deriving `Serialize` (not `Deserialize`) with the
/// container attribute `#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]`
/// and only struct variants; field attributes (`default`, `skip_serializing_if`, docs) apply
/// to both directions. The macro also derives a private externally tagged copy of the enum
/// for the fields and converts it.
macro_rules! tagged_enum {
    (
        $(#[$meta:meta])*
        $vis:vis enum $name:ident {
            $(
                $(#[$vmeta:meta])*
                $variant:ident {
                    $(
                        $(#[$fmeta:meta])*
                        $field:ident : $fty:ty
                    ),* $(,)?
                }
            ),* $(,)?
        }
    ) => {
        $(#[$meta])*
        $vis enum $name {
            $(
                $(#[$vmeta])*
                $variant {
                    $(
                        $(#[$fmeta])*
                        $field: $fty,
                    )*
                },
            )*
        }

        // One private externally tagged copy of the enum, for both entry points.
        const _: () = {
            #[derive(::serde::Deserialize)]
            #[serde(rename_all = "snake_case", deny_unknown_fields)]
            enum Shadow {
                $(
                    $(#[$vmeta])*
                    $variant {
                        $(
                            $(#[$fmeta])*
                            $field: $fty,
                        )*
                    },
                )*
            }

            impl From<Shadow> for $name {
                fn from(shadow: Shadow) -> Self {
                    match shadow {
                        $( Shadow::$variant { $($field),* } => $name::$variant { $($field),* }, )*
                    }
                }
            }

            impl<'de> ::serde::Deserialize<'de> for $name {
                fn deserialize<D: ::serde::Deserializer<'de>>(d: D) -> ::core::result::Result<Self, D::Error> {
                    $crate::diag::deserialize_tagged::<D, Shadow>(d).map(Self::from)
                }
            }

            impl $name {
                /// Deserialises an entry whose `kind` may also name something other than a
                /// variant (see [`deserialize_tagged_or`](crate::diag::deserialize_tagged_or)).
                #[allow(dead_code)]
                pub(crate) fn deserialize_or<'de, D, U>(d: D) -> ::core::result::Result<::core::result::Result<Self, (String, U)>, D::Error>
                where
                    D: ::serde::Deserializer<'de>,
                    U: ::serde::Deserialize<'de>,
                {
                    Ok($crate::diag::deserialize_tagged_or::<D, Shadow, U>(d)?.map(Self::from))
                }
            }
        };
    };
}
pub(crate) use tagged_enum;

// ---------------------------------------------------------------------------------------------
// Suggestions
// ---------------------------------------------------------------------------------------------

/// Optimal-string-alignment distance (Levenshtein plus adjacent transpositions), by characters.
fn distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    let mut d = vec![vec![0usize; b.len() + 1]; a.len() + 1];
    for (i, row) in d.iter_mut().enumerate() {
        row[0] = i;
    }
    for (j, x) in d[0].iter_mut().enumerate() {
        *x = j;
    }
    for i in 1..=a.len() {
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut v = (d[i - 1][j] + 1).min(d[i][j - 1] + 1).min(d[i - 1][j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                v = v.min(d[i - 2][j - 2] + 1);
            }
            d[i][j] = v;
        }
    }
    d[a.len()][b.len()]
}

/// The expectation for a name that is not one of `valid` (a kind, a variant): `one of "a", "b"`,
/// with the nearest valid name suggested (`(did you mean "a"?)`).
pub fn one_of(typed: &str, valid: &[&str]) -> String {
    let hint = suggest(typed, valid).map_or(String::new(), |s| format!(" (did you mean \"{s}\"?)"));
    let list: Vec<String> = valid.iter().map(|v| format!("\"{v}\"")).collect();
    format!("one of {}{hint}", list.join(", "))
}

/// The valid name nearest to `typed`: within an edit distance of a third of its length (at
/// least 2, case ignored), or else one that has it as a `_`-separated part (`mass` →
/// `platform_mass`).
pub fn suggest<'a>(typed: &str, valid: &[&'a str]) -> Option<&'a str> {
    if typed.chars().count() > 64 {
        return None;
    }
    let t = typed.to_lowercase();
    let limit = (t.chars().count() / 3).max(2);
    let best = valid.iter().map(|v| (distance(&t, &v.to_lowercase()), *v)).filter(|(d, _)| *d <= limit).min_by_key(|(d, _)| *d);
    if let Some((_, v)) = best {
        return Some(v);
    }
    valid.iter().copied().find(|v| !t.is_empty() && v.split('_').any(|part| part == t))
}

// ---------------------------------------------------------------------------------------------
// Printing
// ---------------------------------------------------------------------------------------------

/// Whether `c` must not reach a terminal raw: control characters (C0, DEL, C1 — escape
/// sequences start with one), and invisible format characters that reorder or hide text (bidi
/// embeddings, overrides and isolates, zero-width characters, line/paragraph separators, the
/// BOM, tag characters). `keep_newlines` lets `\n` and `\t` through (multi-line messages).
fn needs_escape(c: char, keep_newlines: bool) -> bool {
    if keep_newlines && (c == '\n' || c == '\t') {
        return false;
    }
    c.is_control()
        || matches!(c as u32,
            0x00AD | 0x061C | 0x180E | 0x200B..=0x200F | 0x2028..=0x202E | 0x2060..=0x2064 | 0x2066..=0x206F
            | 0xFEFF | 0xFFF9..=0xFFFB | 0xE0000..=0xE007F)
}

fn escape(s: &str, keep_newlines: bool) -> Cow<'_, str> {
    if !s.chars().any(|c| needs_escape(c, keep_newlines)) {
        return Cow::Borrowed(s);
    }
    let mut out = String::with_capacity(s.len() + 8);
    for c in s.chars() {
        if needs_escape(c, keep_newlines) {
            out.push_str(&format!("\\u{{{:x}}}", c as u32));
        } else {
            out.push(c);
        }
    }
    Cow::Owned(out)
}

/// `s` safe to print on one line: every control or invisible format character (see the module
/// docs) becomes `\u{…}`, newlines and tabs included. For names in tables and messages.
pub fn printable(s: &str) -> Cow<'_, str> {
    escape(s, false)
}

/// As [`printable`], but keeps `\n` and `\t`: for whole (multi-line) messages.
pub fn printable_text(s: &str) -> Cow<'_, str> {
    escape(s, true)
}

/// A float for a message: the shortest text that reads back as the same number, in scientific
/// notation when its magnitude is below 1e-5 or at least 1e15 (`1e308`, not 309 digits).
pub fn num(x: f64) -> String {
    if x.is_nan() {
        return "NaN".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf".into() } else { "-inf".into() };
    }
    let a = x.abs();
    if a == 0.0 || (1e-5..1e15).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// Rewrites, in a finished message, the numbers that `f64`'s `Display` spells out at length:
/// a decimal with a fraction that [`num`] writes shorter (`0.0000001` → `1e-7`), or a run of
/// more than 20 digits (beyond any 64-bit integer: `1e308` as 309 digits). Integers that fit
/// 64 bits are left alone, as is everything inside words (`k4`, `v1.2`).
pub fn compact_numbers(s: &str) -> Cow<'_, str> {
    let b = s.as_bytes();
    let mut out = String::new();
    let mut last = 0;
    let mut i = 0;
    let word = |c: u8| c.is_ascii_alphanumeric() || c == b'_' || c == b'.';
    while i < b.len() {
        if !b[i].is_ascii_digit() || (i > 0 && word(b[i - 1])) {
            i += 1;
            continue;
        }
        let start = i;
        while i < b.len() && b[i].is_ascii_digit() {
            i += 1;
        }
        let mut frac = false;
        if i + 1 < b.len() && b[i] == b'.' && b[i + 1].is_ascii_digit() {
            frac = true;
            i += 1;
            while i < b.len() && b[i].is_ascii_digit() {
                i += 1;
            }
        }
        let mut exp = false;
        if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
            let mut j = i + 1;
            if j < b.len() && (b[j] == b'-' || b[j] == b'+') {
                j += 1;
            }
            if j < b.len() && b[j].is_ascii_digit() {
                while j < b.len() && b[j].is_ascii_digit() {
                    j += 1;
                }
                i = j;
                exp = true;
            }
        }
        if i < b.len() && (word(b[i]) || b[i] == b'.') {
            // Part of a longer token (a version, an identifier): leave it.
            while i < b.len() && (word(b[i]) || b[i] == b'.') {
                i += 1;
            }
            continue;
        }
        let token = &s[start..i];
        let long = !frac && !exp && token.len() > 20;
        if (frac && token.len() >= 9) || long {
            if let Ok(x) = token.parse::<f64>() {
                let short = num(x);
                if short.len() < token.len() {
                    out.push_str(&s[last..start]);
                    out.push_str(&short);
                    last = i;
                }
            }
        }
    }
    if last == 0 {
        Cow::Borrowed(s)
    } else {
        out.push_str(&s[last..]);
        Cow::Owned(out)
    }
}

// ---------------------------------------------------------------------------------------------
// Words for every key
// ---------------------------------------------------------------------------------------------

/// Words for the value expected at a scenario key (see [`Words`]; `model.*` keys take those of
/// `robot.*`, `model.motors.*` those of `motors.*`). Units as in `docs/scenarios.md`.
pub fn scenario_words(key: &str) -> Option<&'static str> {
    let mapped;
    let key = if key == "model" || key == "model.motors" {
        key
    } else if let Some(rest) = key.strip_prefix("model.motors.") {
        mapped = format!("motors.{rest}");
        &mapped
    } else if let Some(rest) = key.strip_prefix("model.") {
        mapped = format!("robot.{rest}");
        &mapped
    } else {
        key
    };
    SCENARIO_WORDS.iter().find(|(k, _)| *k == key).map(|(_, w)| *w)
}

/// Whether `key` (as in an issue: `controller[1].gains.k4[0]`) is a key of the scenario
/// schema, whatever the entries' kinds, or an element of a list-valued key; any key under a
/// controller's `params` counts (the registered kind checks them).
pub fn is_scenario_key(key: &str) -> bool {
    let mut k = star(key);
    // A registered controller kind's parameters are its own schema (checked by the kind).
    if k.starts_with("controller[*].params.") || k.starts_with("controller[*].params[") {
        return true;
    }
    loop {
        if k.is_empty() {
            return false;
        }
        let known = |k: &str| {
            scenario_words(k).is_some()
                || SCENARIO_WORDS.iter().any(|(p, _)| {
                    let p = star(p);
                    p == k || (p.starts_with(k) && p[k.len()..].starts_with(['.', '[']))
                })
        };
        if known(&k) {
            return true;
        }
        match k.strip_suffix("[*]") {
            Some(rest) => k = rest.to_string(),
            None => return false,
        }
    }
}

/// Words for every scenario key (patterns: `[kind]` names the entry's kind, `[*]` any).
pub const SCENARIO_WORDS: &[(&str, &str)] = &[
    ("name", "a string (the scenario's name)"),
    ("description", "a string"),
    ("simulation", "a table ([simulation])"),
    ("simulation.duration", "a number of seconds [s]"),
    ("simulation.plant_step", "a number of seconds [s]"),
    ("simulation.control_period", "a number of seconds [s]"),
    ("simulation.log_every", "a whole number of control ticks >= 1"),
    ("simulation.torque_limit", "a number [N·m]"),
    ("simulation.max_speed", "a number [m/s]"),
    ("simulation.max_yaw_rate", "a number [rad/s]"),
    ("simulation.seed", "a whole number >= 0"),
    ("simulation.integrator", "\"rk4\" or \"dormand_prince\""),
    ("simulation.rtol", "a number (relative tolerance)"),
    ("simulation.atol", "a number (absolute tolerance)"),
    ("simulation.velocity_loop", "a table of wheel-speed PD gains (kp, kd)"),
    ("simulation.velocity_loop.kp", "a number [N·m·s/rad]"),
    ("simulation.velocity_loop.kd", "a number [N·m·s²/rad]"),
    ("robot", "a table of robot parameters ([robot])"),
    ("robot.platform_mass", "a number [kg]"),
    ("robot.wheel_mass", "a number [kg]"),
    ("robot.platform_inertia", "a number [kg·m²]"),
    ("robot.wheel_spin_inertia", "a number [kg·m²]"),
    ("robot.wheel_yaw_inertia", "a number [kg·m²]"),
    ("robot.com_offset", "a number [m]"),
    ("robot.half_track", "a number [m]"),
    ("robot.wheel_radius", "a number [m]"),
    ("robot.friction", "a table of friction coefficients"),
    ("robot.friction.viscous", "a number [N·m·s/rad]"),
    ("robot.friction.coulomb", "a number [N·m]"),
    ("robot.friction.smoothing", "a number [rad/s]"),
    ("motors", "a table of DC-motor parameters ([motors])"),
    ("motors.resistance", "a number [Ω]"),
    ("motors.inductance", "a number [H]"),
    ("motors.torque_constant", "a number [N·m/A]"),
    ("motors.back_emf_constant", "a number [V·s/rad]"),
    ("motors.gear_ratio", "a number (dimensionless)"),
    ("motors.efficiency", "a number in (0, 1]"),
    ("motors.voltage_limit", "a number [V]"),
    ("model", "a table of [robot] keys the controllers believe otherwise"),
    ("model.motors", "a table of [motors] keys the controllers believe otherwise"),
    ("initial", "a table ([initial])"),
    ("initial.pose", "a list of three numbers [m, m, rad]"),
    ("initial.velocity", "a list of two numbers [m/s, rad/s]"),
    ("reference", "a table ([reference]) with a `kind`"),
    ("reference.kind", "one of \"line\", \"circle\", \"figure_eight\", \"waypoints\", \"csv\""),
    ("reference.start", "a list of two numbers [m, m]"),
    ("reference.heading", "a number [rad]"),
    ("reference.speed", "a number [m/s]"),
    ("reference.centre", "a list of two numbers [m, m]"),
    ("reference.radius", "a number [m]"),
    ("reference.start_angle", "a number [rad]"),
    ("reference.clockwise", "true or false"),
    ("reference.amplitude", "a number [m]"),
    ("reference.frequency", "a number [rad/s]"),
    ("reference.points", "a list of waypoints [[t, x, y], …] in [s, m, m]"),
    ("reference.points[*]", "a list of three numbers [s, m, m]"),
    ("reference.path", "a CSV file path (a string)"),
    ("controller", "an array of [[controller]] tables"),
    ("controller[*]", "a [[controller]] table with a `kind`"),
    ("controller[*].kind", "one of \"kinematic_pd\", \"computed_torque\", \"nn\", \"open_loop\""),
    ("controller[*].name", "a string (the run's name)"),
    ("controller[*].params", "a table of the registered controller kind's parameters"),
    ("controller[*].kinematic", "a table of kinematic-law gains"),
    ("controller[*].kinematic.kx", "a number [1/s]"),
    ("controller[*].kinematic.ky", "a number [1/m²]"),
    ("controller[*].kinematic.ktheta", "a number [1/m]"),
    ("controller[*].gains", "a table of the controller's gains"),
    ("controller[kinematic_pd].gains.kp", "a number [N·m·s/rad]"),
    ("controller[kinematic_pd].gains.kd", "a number [N·m·s²/rad]"),
    ("controller[computed_torque].gains.k4", "a list of two numbers [1/s, 1/s]"),
    ("controller[nn].gains.kv", "a list of two numbers [N·s/m, N·m·s/rad]"),
    ("controller[nn].gains.f", "a number (learning rate of Ŵ)"),
    ("controller[nn].gains.g", "a number (learning rate of V̂)"),
    ("controller[nn].gains.kappa", "a number (e-modification rate)"),
    ("controller[nn].gains.kz", "a number [N·s/m]"),
    ("controller[nn].gains.zb", "a number (bound on the ideal weights' norm)"),
    ("controller[nn].network", "a table of network settings"),
    ("controller[nn].network.hidden", "a whole number in 1..=64"),
    ("controller[nn].network.weights", "a weight-file path (a string)"),
    ("controller[nn].network.init_scale", "a number"),
    ("controller[nn].network.seed", "a whole number >= 0"),
    ("controller[nn].tuning", "a table of gain-tuning settings (docs/scenarios.md)"),
    ("controller[nn].tuning.k4", "a list of two numbers [1/s] (not used by the NN)"),
    ("controller[nn].tuning.k_min", "a list of five numbers (kx, ky, ktheta, k4 v, k4 ω)"),
    ("controller[nn].tuning.k_max", "a list of five numbers (kx, ky, ktheta, k4 v, k4 ω)"),
    ("controller[nn].tuning.rate", "a number [1/s]"),
    ("controller[nn].tuning.leak", "a number [1/s]"),
    ("controller[nn].tuning.horizon", "a number [s]"),
    ("controller[nn].tuning.tolerance", "a number [m]"),
    ("controller[open_loop].path", "a CSV file path (a string)"),
    ("controller[open_loop].input", "\"torque\" or \"voltage\""),
    ("disturbance", "an array of [[disturbance]] tables"),
    ("disturbance[*]", "a [[disturbance]] table with a `kind`"),
    (
        "disturbance[*].kind",
        "one of \"torque_step\", \"torque_pulse\", \"torque_sine\", \"torque_noise\", \"friction\", \"velocity_jump\", \
         \"pose_jump\", \"payload\", \"sensor_noise\", \"delay\"",
    ),
    ("disturbance[*].start", "a number of seconds [s]"),
    ("disturbance[*].end", "a number of seconds [s]"),
    ("disturbance[*].time", "a number of seconds [s]"),
    ("disturbance[*].amplitude", "a list of two numbers [N·m, N·m]"),
    ("disturbance[*].period", "a number of seconds [s]"),
    ("disturbance[*].width", "a number of seconds [s]"),
    ("disturbance[*].frequency", "a number [Hz]"),
    ("disturbance[*].phase", "a number [rad]"),
    ("disturbance[*].std", "a list of two numbers [N·m, N·m]"),
    ("disturbance[*].bandwidth", "a number [Hz]"),
    ("disturbance[*].seed", "a whole number >= 0"),
    ("disturbance[*].viscous", "a number [N·m·s/rad]"),
    ("disturbance[*].coulomb", "a number [N·m]"),
    ("disturbance[*].smoothing", "a number [rad/s]"),
    ("disturbance[velocity_jump].delta", "a list of two numbers [m/s, rad/s]"),
    ("disturbance[pose_jump].delta", "a list of three numbers [m, m, rad]"),
    ("disturbance[*].mass", "a number [kg]"),
    ("disturbance[*].offset", "a number [m]"),
    ("disturbance[*].inertia", "a number [kg·m²]"),
    ("disturbance[*].pose_std", "a list of three numbers [m, m, rad]"),
    ("disturbance[*].velocity_std", "a list of two numbers [m/s, rad/s]"),
    ("disturbance[*].ticks", "a whole number of control ticks in 1..=10000"),
    ("metrics", "a table ([metrics])"),
    ("metrics.settling_tolerance", "a number [m]"),
    ("metrics.transient", "a number of seconds [s]"),
    ("metrics.steady_state_window", "a number of seconds [s]"),
];

fn table_words(table: &'static [(&'static str, &'static str)], key: &str) -> Option<&'static str> {
    table.iter().find(|(k, _)| *k == key).map(|(_, w)| *w)
}

/// Words for the keys of sweep files (`docs/sweeps.md`).
pub const SWEEP_WORDS: &[(&str, &str)] = &[
    ("base", "a built-in scenario name, a scenario file path, or a [base] table"),
    ("name", "a string"),
    ("description", "a string"),
    ("seed", "a whole number >= 0"),
    ("seeds", "a whole number in 1..=1000000"),
    ("samples", "a whole number >= 1"),
    ("common_random_numbers", "true or false"),
    ("controllers", "a list of controller names (strings)"),
    ("controllers[*]", "a controller name (a string)"),
    ("axis", "an array of [[axis]] tables"),
    ("axis[*]", "an [[axis]] table"),
    ("axis[*].key", "a scenario key (a string such as \"robot.platform_mass\") or a list of them"),
    ("axis[*].name", "a string (the column name)"),
    ("axis[*].values", "a list of values"),
    ("axis[*].dist", "\"uniform\", \"normal\" or \"log_uniform\""),
    ("axis[*].min", "a number"),
    ("axis[*].max", "a number"),
    ("axis[*].mean", "a number"),
    ("axis[*].std", "a number"),
    ("axis[*].integer", "true or false"),
];

/// [`Words`] of sweep files.
pub fn sweep_words(key: &str) -> Option<&'static str> {
    table_words(SWEEP_WORDS, key)
}

/// Words for the keys of tune files (`docs/sweeps.md`).
pub const TUNE_WORDS: &[(&str, &str)] = &[
    ("scenarios", "a list of scenario names or paths (strings)"),
    ("scenarios[*]", "a scenario name or path (a string)"),
    ("controller", "a controller name (a string)"),
    ("objective", "a metric name (a string) or a table of weights { metric = weight, … }"),
    ("aggregate", "\"mean\" or \"max\""),
    ("max_evals", "a whole number in 1..=1000000"),
    ("initial_step", "a number (a step in ln(gain))"),
    ("duration", "a number of seconds [s]"),
    ("xtol", "a number"),
    ("ftol", "a number"),
    ("gain", "an array of [[gain]] tables"),
    ("gain[*]", "a [[gain]] table"),
    ("gain[*].key", "a key inside the controller entry (a string such as \"gains.k4[0]\") or a list of them"),
    ("gain[*].start", "a number > 0"),
    ("gain[*].min", "a number > 0"),
    ("gain[*].max", "a number"),
];

/// [`Words`] of tune files.
pub fn tune_words(key: &str) -> Option<&'static str> {
    table_words(TUNE_WORDS, key)
}

/// Words for the keys of training-settings files (`docs/training.md`).
pub const TRAIN_WORDS: &[(&str, &str)] = &[
    ("hidden", "a whole number in 1..=64"),
    ("epochs", "a whole number >= 1"),
    ("learning_rate", "a number > 0"),
    ("final_learning_rate_fraction", "a number in [0, 1]"),
    ("batch_size", "a whole number >= 1"),
    ("validation_fraction", "a number in (0, 1)"),
    ("validation_block", "a whole number of samples >= 1"),
    ("seed", "a whole number >= 0"),
    ("init_scale", "a number > 0"),
    ("weight_decay", "a number >= 0"),
    ("least_squares_init", "true or false"),
    ("ridge", "a number >= 0"),
    ("output_weighting", "\"inverse_variance\" or \"equal\""),
    ("scale_output_steps", "true or false"),
    ("patience", "a whole number of epochs >= 0"),
];

/// [`Words`] of training-settings files.
pub fn train_words(key: &str) -> Option<&'static str> {
    table_words(TRAIN_WORDS, key)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_paths_round_trip() {
        for k in ["a", "controller[1].gains.k4[0]", "\"odd key\".x", "a[0][2]", "\"with \\\"quote\\\"\"", "\"\\u{1b}[2J\""] {
            let segs = parse_key_path(k).unwrap_or_else(|| panic!("{k}"));
            assert_eq!(key_path(&segs), k);
        }
        for bad in ["a.", ".a", "a[x]", "a b", "a[1", "\"open"] {
            assert!(parse_key_path(bad).is_none(), "{bad}");
        }
    }

    #[test]
    fn numbers_print_compactly() {
        assert_eq!(num(1e308), "1e308");
        assert_eq!(num(5e-324), "5e-324");
        assert_eq!(num(0.5), "0.5");
        assert_eq!(num(-30.0), "-30");
        assert_eq!(num(1e-7), "1e-7");
        assert_eq!(num(f64::MAX), "1.7976931348623157e308");
        let long = format!("key `x` = {}: expected at most {}", 1e308, 0.0000001);
        assert_eq!(compact_numbers(&long), "key `x` = 1e308: expected at most 1e-7");
        for keep in ["seed 18446744073709551615", "k4 = 0.5", "toml 0.25.21", "9007199254740992 periods", "x1.000000000001"] {
            assert_eq!(compact_numbers(keep), keep);
        }
    }

    #[test]
    fn control_characters_are_escaped() {
        assert_eq!(printable("a\u{1b}[2Jb"), "a\\u{1b}[2Jb");
        assert_eq!(printable("evil\u{202e}txt.exe"), "evil\\u{202e}txt.exe");
        assert_eq!(printable("two\nlines"), "two\\u{a}lines");
        assert_eq!(printable_text("two\nlines\u{7}"), "two\nlines\\u{7}");
        assert!(matches!(printable("plain ünïcødé 日本"), Cow::Borrowed(_)));
    }

    #[test]
    fn suggestions_are_nearest() {
        let keys = ["platform_mass", "wheel_mass", "wheel_radius", "half_track"];
        assert_eq!(suggest("platform_mas", &keys), Some("platform_mass"));
        assert_eq!(suggest("wheel_raduis", &keys), Some("wheel_radius"));
        assert_eq!(suggest("mass", &keys), Some("platform_mass"));
        assert_eq!(suggest("zzz", &keys), None);
    }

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
