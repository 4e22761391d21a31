//! The module layering of every crate, checked by a tool instead of by review: no module cycle in
//! any crate, and no import against the layer direction that docs/layers.txt documents.
//!
//! A crate's modules are the top-level files and folders of its `src/` (`sweep/points.rs` belongs
//! to `sweep`; `lib.rs` and `main.rs` are the crate root). An edge `m -> t` is a `crate::t` path
//! (also `$crate::t`, a `t` inside `crate::{…}`, and a `super::…::t` that climbs to the crate root)
//! in m's non-test code: everything before a file's first top-level `#[cfg(test)]`, comments and string
//! literals left out. Std only, so that the check costs no dependency.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

/// Where the layer table lives, relative to the workspace root (named in the messages).
const TABLE_PATH: &str = "docs/layers.txt";

/// One `crate::to` reference in module `from`'s non-test code, at `file:line`.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Edge {
    from: String,
    to: String,
    file: PathBuf,
    line: usize,
}

/// One layer of a crate's table: its modules and the lower layers it may use (besides itself).
#[derive(Debug, Clone, PartialEq, Eq)]
struct Layer {
    name: String,
    uses: Vec<String>,
    modules: Vec<String>,
    /// The table's line that lists the layer (1-based), for the messages.
    line: usize,
}

/// The layer table: each listed crate's layers, lowest first.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
struct Table {
    crates: BTreeMap<String, Vec<Layer>>,
}

/// The token kinds the reference finder needs; everything else is `Other`.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Tok {
    Ident(String),
    PathSep,
    Open(char),
    Close(char),
    Other(char),
}

/// A token and the 1-based line it starts on.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Token {
    tok: Tok,
    line: usize,
}

/// Whether `c` may continue an identifier.
fn ident_char(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// Splits Rust source into tokens, leaving out whitespace, comments (line, doc and nested block
/// comments), string literals (plain, byte, C and raw, with any number of `#`s) and character
/// literals; a lifetime's quote is dropped and its name kept as an identifier.
fn tokens(text: &str) -> Vec<Token> {
    let s: Vec<char> = text.chars().collect();
    let at = |i: usize| s.get(i).copied().unwrap_or('\0');
    let mut out = Vec::new();
    let (mut i, mut line) = (0, 1);
    // Skips a quoted literal whose opening `"` is at `i`, honouring backslash escapes.
    let skip_quoted = |mut i: usize, line: &mut usize| {
        i += 1;
        while i < s.len() && s[i] != '"' {
            if s[i] == '\\' {
                i += 1;
            }
            if at(i) == '\n' {
                *line += 1;
            }
            i += 1;
        }
        i + 1
    };
    while i < s.len() {
        let c = s[i];
        if c == '\n' {
            line += 1;
            i += 1;
        } else if c.is_whitespace() {
            i += 1;
        } else if c == '/' && at(i + 1) == '/' {
            while i < s.len() && s[i] != '\n' {
                i += 1;
            }
        } else if c == '/' && at(i + 1) == '*' {
            let mut depth = 0;
            while i < s.len() {
                if s[i] == '/' && at(i + 1) == '*' {
                    depth += 1;
                    i += 2;
                } else if s[i] == '*' && at(i + 1) == '/' {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    if s[i] == '\n' {
                        line += 1;
                    }
                    i += 1;
                }
            }
        } else if c == '"' {
            i = skip_quoted(i, &mut line);
        } else if c == '\'' {
            if at(i + 1) == '\\' {
                // An escaped character literal: '\n', '\'', '\u{…}'.
                i += 3;
                while i < s.len() && s[i] != '\'' {
                    i += 1;
                }
                i += 1;
            } else if at(i + 2) == '\'' {
                if at(i + 1) == '\n' {
                    line += 1;
                }
                i += 3;
            } else {
                // A lifetime or a label: the name follows as an identifier.
                i += 1;
            }
        } else if ident_char(c) && !c.is_ascii_digit() {
            // A literal prefix (b"", c"", r"", br#""#, cr"", b'x') or a raw identifier (r#type)?
            let prefix = match (c, at(i + 1)) {
                ('b' | 'c', 'r') => 2,
                ('r', _) => 1,
                _ => 0,
            };
            if prefix > 0 && matches!(at(i + prefix), '"' | '#') {
                let mut j = i + prefix;
                let mut hashes = 0;
                while at(j) == '#' {
                    hashes += 1;
                    j += 1;
                }
                if at(j) == '"' {
                    // A raw string: ends at a `"` followed by as many `#`s.
                    j += 1;
                    loop {
                        if j >= s.len() {
                            break;
                        }
                        if s[j] == '"' && (1..=hashes).all(|k| at(j + k) == '#') {
                            j += 1 + hashes;
                            break;
                        }
                        if s[j] == '\n' {
                            line += 1;
                        }
                        j += 1;
                    }
                    i = j;
                    continue;
                }
                if c == 'r' && hashes == 1 && ident_char(at(j)) {
                    i = j; // r#ident: the identifier follows.
                    continue;
                }
            }
            if matches!(c, 'b' | 'c') && at(i + 1) == '"' {
                i = skip_quoted(i + 1, &mut line);
                continue;
            }
            if c == 'b' && at(i + 1) == '\'' {
                i += 1; // b'x': the character literal follows.
                continue;
            }
            let start = i;
            while i < s.len() && ident_char(s[i]) {
                i += 1;
            }
            out.push(Token { tok: Tok::Ident(s[start..i].iter().collect()), line });
        } else if c.is_ascii_digit() {
            while i < s.len() && ident_char(s[i]) {
                i += 1;
            }
            out.push(Token { tok: Tok::Other('0'), line });
        } else if c == ':' && at(i + 1) == ':' {
            out.push(Token { tok: Tok::PathSep, line });
            i += 2;
        } else {
            let tok = match c {
                '{' | '(' | '[' => Tok::Open(c),
                '}' | ')' | ']' => Tok::Close(c),
                _ => Tok::Other(c),
            };
            out.push(Token { tok, line });
            i += 1;
        }
    }
    out
}

/// Whether token `t` is the identifier `name`.
fn is_ident(t: Option<&Token>, name: &str) -> bool {
    matches!(t, Some(Token { tok: Tok::Ident(n), .. }) if n == name)
}

/// Whether token `t` is `tok`.
fn is(t: Option<&Token>, tok: &Tok) -> bool {
    t.is_some_and(|t| &t.tok == tok)
}

/// The tokens of a file's non-test code: those before its first top-level `#[cfg(test)]` (or
/// `#![cfg(test)]`) attribute, outside every brace; an attribute inside a comment or a string,
/// or one on a struct field or an item inside a block (`{ … #[cfg(test)] field … }`), does not
/// cut.
fn non_test(mut toks: Vec<Token>) -> Vec<Token> {
    let mut depth = 0usize;
    let mut cut = None;
    for i in 0..toks.len() {
        match &toks[i].tok {
            Tok::Open('{') => depth += 1,
            Tok::Close('}') => depth = depth.saturating_sub(1),
            _ => {}
        }
        let t = |k: usize| toks.get(i + k);
        let bang = usize::from(is(t(1), &Tok::Other('!')));
        if depth == 0
            && is(t(0), &Tok::Other('#'))
            && is(t(1 + bang), &Tok::Open('['))
            && is_ident(t(2 + bang), "cfg")
            && is(t(3 + bang), &Tok::Open('('))
            && is_ident(t(4 + bang), "test")
            && is(t(5 + bang), &Tok::Close(')'))
            && is(t(6 + bang), &Tok::Close(']'))
        {
            cut = Some(i);
            break;
        }
    }
    if let Some(cut) = cut {
        toks.truncate(cut);
    }
    toks
}

/// The crate-root names a path names at `toks[j..]` (just after `crate::`): the one identifier,
/// or the first identifier of each entry of a `{…}` group (`{a, b::c, d::{e, f}}` gives a, b, d;
/// `self` and globs name no module).
fn heads(toks: &[Token], j: usize) -> Vec<(String, usize)> {
    match toks.get(j).map(|t| &t.tok) {
        Some(Tok::Ident(n)) => vec![(n.clone(), toks[j].line)],
        Some(Tok::Open('{')) => {
            let mut out = Vec::new();
            let mut depth = 0;
            let mut entry_start = true;
            for t in &toks[j..] {
                match &t.tok {
                    Tok::Open(_) => {
                        depth += 1;
                        entry_start = depth == 1;
                        continue;
                    }
                    Tok::Close(_) => {
                        depth -= 1;
                        if depth == 0 {
                            break;
                        }
                    }
                    Tok::Other(',') if depth == 1 => {
                        entry_start = true;
                        continue;
                    }
                    Tok::Ident(n) if depth == 1 && entry_start && n != "self" => out.push((n.clone(), t.line)),
                    _ => {}
                }
                entry_start = false;
            }
            out
        }
        _ => Vec::new(),
    }
}

/// The crate-root names that code at module depth `file_depth` (1 for `src/m.rs` and
/// `src/m/mod.rs`, 2 for `src/m/x.rs`, …) names, with their lines: `crate::t` and `$crate::t`,
/// and `super::t`, `super::super::t`, … where the `super`s climb exactly to the crate root (inline
/// `mod name { … }` blocks count as one level each).
fn root_references(toks: &[Token], file_depth: usize) -> Vec<(String, usize)> {
    let mut out = Vec::new();
    let mut braces = 0usize;
    let mut inline_mods: Vec<usize> = Vec::new();
    let mut pending_mod = false;
    for (i, t) in toks.iter().enumerate() {
        let after_sep = i > 0 && toks[i - 1].tok == Tok::PathSep;
        match &t.tok {
            Tok::Open('{') => {
                braces += 1;
                if pending_mod {
                    inline_mods.push(braces);
                }
            }
            Tok::Close('}') => {
                if inline_mods.last() == Some(&braces) {
                    inline_mods.pop();
                }
                braces = braces.saturating_sub(1);
            }
            Tok::Ident(n) if n == "crate" && !after_sep && is(toks.get(i + 1), &Tok::PathSep) => {
                out.extend(heads(toks, i + 2));
            }
            Tok::Ident(n) if n == "super" && !after_sep => {
                let mut j = i;
                let mut ups = 0;
                while is_ident(toks.get(j), "super") && is(toks.get(j + 1), &Tok::PathSep) {
                    ups += 1;
                    j += 2;
                }
                if ups > 0 && ups == file_depth + inline_mods.len() {
                    out.extend(heads(toks, j));
                }
            }
            _ => {}
        }
        pending_mod = match &t.tok {
            Tok::Ident(n) if n == "mod" => false,
            Tok::Ident(_) => is_ident(i.checked_sub(1).and_then(|k| toks.get(k)), "mod"),
            _ => false,
        };
    }
    out
}

/// The module a file at `rel` (relative to `src/`) belongs to, and the file's module depth; `None`
/// for the crate root (`lib.rs`, `main.rs`), `src/bin/` (other crates) and files that are not Rust.
fn module_of(rel: &Path) -> Option<(String, usize)> {
    if rel.extension().is_none_or(|e| e != "rs") {
        return None;
    }
    let parts: Vec<String> = rel.iter().map(|p| p.to_string_lossy().into_owned()).collect();
    let first = parts.first()?;
    if parts.len() == 1 && (first == "lib.rs" || first == "main.rs") || parts.len() > 1 && first == "bin" {
        return None;
    }
    let depth = if parts.last().is_some_and(|l| l == "mod.rs") { parts.len() - 1 } else { parts.len() };
    Some((first.trim_end_matches(".rs").to_string(), depth))
}

/// The edges of one file's non-test code, for the file at `rel` under `src/` shown as `shown`;
/// none for the crate root. References to names that are not modules are kept (check drops them).
fn file_edges(rel: &Path, shown: &Path, text: &str) -> Vec<Edge> {
    let Some((from, depth)) = module_of(rel) else { return Vec::new() };
    let code = non_test(tokens(text));
    root_references(&code, depth).into_iter().map(|(to, line)| Edge { from: from.clone(), to, file: shown.to_path_buf(), line }).collect()
}

/// Every file under `dir`, relative to `dir`, in sorted order.
fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![PathBuf::new()];
    while let Some(rel) = stack.pop() {
        let entries = fs::read_dir(dir.join(&rel)).unwrap_or_else(|e| panic!("reading {}: {e}", dir.join(&rel).display()));
        for entry in entries {
            let entry = entry.unwrap_or_else(|e| panic!("reading {}: {e}", dir.join(&rel).display()));
            let path = rel.join(entry.file_name());
            if entry.file_type().is_ok_and(|t| t.is_dir()) {
                stack.push(path);
            } else {
                out.push(path);
            }
        }
    }
    out.sort();
    out
}

/// The modules of the crate whose source is `src_dir`: each top-level `.rs` file (but `lib.rs`
/// and `main.rs`) and each top-level folder holding Rust files (but `bin`), by name, with its path
/// (the `.rs` file where a module has both).
fn modules(src_dir: &Path) -> BTreeMap<String, PathBuf> {
    let mut out = BTreeMap::new();
    for rel in files_under(src_dir) {
        if let Some((name, _)) = module_of(&rel) {
            let file = src_dir.join(format!("{name}.rs"));
            let path = if file.exists() { file } else { src_dir.join(&name) };
            out.insert(name, path);
        }
    }
    out
}

/// Every edge of the crate whose source is `src_dir`, in file then line order, each with its file
/// as `src_dir` joined with the file's path.
fn edges(src_dir: &Path) -> Vec<Edge> {
    let mut out = Vec::new();
    for rel in files_under(src_dir) {
        if module_of(&rel).is_some() {
            let path = src_dir.join(&rel);
            let text = fs::read_to_string(&path).unwrap_or_else(|e| panic!("reading {}: {e}", path.display()));
            out.extend(file_edges(&rel, &path, &text));
        }
    }
    out
}

/// Parses the layer table: `#` comment lines and blank lines aside, a crate line (a name at the
/// start of the line) and, indented under it, one line per layer, lowest first:
/// `name [uses lower …] : module …`. A `uses` must name a layer listed before it in the same crate;
/// layer and crate names must be unique. A module listed twice is left for `check` to report.
fn parse_table(text: &str) -> Result<Table, String> {
    let mut table = Table::default();
    let mut current: Option<String> = None;
    for (k, raw) in text.lines().enumerate() {
        let n = k + 1;
        let trimmed = raw.trim();
        if trimmed.is_empty() || trimmed.starts_with('#') {
            continue;
        }
        if !raw.starts_with(char::is_whitespace) {
            if trimmed.split_whitespace().count() != 1 || trimmed.contains(':') {
                return Err(format!("{TABLE_PATH}:{n}: a crate line is one crate name, not `{trimmed}`"));
            }
            if table.crates.insert(trimmed.to_string(), Vec::new()).is_some() {
                return Err(format!("{TABLE_PATH}:{n}: crate {trimmed} is listed twice"));
            }
            current = Some(trimmed.to_string());
            continue;
        }
        let Some(krate) = &current else {
            return Err(format!("{TABLE_PATH}:{n}: a layer line before any crate line"));
        };
        let Some((head, mods)) = trimmed.split_once(':') else {
            return Err(format!("{TABLE_PATH}:{n}: a layer line is `name [uses lower …] : module …`, not `{trimmed}`"));
        };
        let mut words = head.split_whitespace();
        let Some(name) = words.next() else { return Err(format!("{TABLE_PATH}:{n}: a layer without a name")) };
        let rest: Vec<&str> = words.collect();
        let uses = match rest.split_first() {
            None => Vec::new(),
            Some((&"uses", lower)) if !lower.is_empty() => lower.iter().map(|s| s.to_string()).collect(),
            _ => {
                return Err(format!("{TABLE_PATH}:{n}: after the layer name comes `uses` and one or more layers, not `{}`", rest.join(" ")))
            }
        };
        let layers = table.crates.get_mut(krate).expect("the current crate is in the table");
        if layers.iter().any(|l| l.name == name) {
            return Err(format!("{TABLE_PATH}:{n}: {krate} has two layers named {name}"));
        }
        if let Some(u) = uses.iter().find(|u| !layers.iter().any(|l| &l.name == *u)) {
            return Err(format!("{TABLE_PATH}:{n}: layer {name} uses {u}, which is not a layer of {krate} listed before it"));
        }
        let modules = mods.split_whitespace().map(str::to_string).collect();
        layers.push(Layer { name: name.to_string(), uses, modules, line: n });
    }
    Ok(table)
}

/// Strongly connected components of more than one node of the graph `adj` (Tarjan), each sorted,
/// in sorted order.
fn cycles(adj: &BTreeMap<&str, BTreeSet<&str>>) -> Vec<Vec<String>> {
    /// Tarjan's walk from `v`.
    fn visit<'a>(v: &'a str, adj: &BTreeMap<&'a str, BTreeSet<&'a str>>, st: &mut Walk<'a>) {
        st.index.insert(v, st.next);
        st.low.insert(v, st.next);
        st.next += 1;
        st.stack.push(v);
        for &w in adj.get(v).into_iter().flatten() {
            if !st.index.contains_key(w) {
                visit(w, adj, st);
                let lw = st.low[w];
                st.low.entry(v).and_modify(|l| *l = (*l).min(lw));
            } else if st.stack.contains(&w) {
                let iw = st.index[w];
                st.low.entry(v).and_modify(|l| *l = (*l).min(iw));
            }
        }
        if st.low[v] == st.index[v] {
            let mut comp = Vec::new();
            while let Some(w) = st.stack.pop() {
                comp.push(w.to_string());
                if w == v {
                    break;
                }
            }
            if comp.len() > 1 {
                comp.sort();
                st.comps.push(comp);
            }
        }
    }
    /// The walk's state.
    #[derive(Default)]
    struct Walk<'a> {
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        next: usize,
        comps: Vec<Vec<String>>,
    }
    let mut st = Walk::default();
    for &v in adj.keys() {
        if !st.index.contains_key(v) {
            visit(v, adj, &mut st);
        }
    }
    st.comps.sort();
    st.comps
}

/// `path:line` of an edge.
fn at(e: &Edge) -> String {
    format!("{}:{}", e.file.display(), e.line)
}

/// Checks crate `krate` (its `modules`, by name with their paths, and its `edges`) against `table`
/// and returns every problem, one line each, each starting with the crate's name, in this order:
/// (1) for a crate in the table, a module missing from the table, a module listed more than once, a
/// table module that does not exist; (2) an edge to a layer that is neither the importer's own nor
/// one of its `uses` (by importer, then imported module); (3) each module cycle (a strongly
/// connected component, also one inside a layer) with one edge of each of its modules. An edge
/// problem names the first reference's file:line (and the others of the same module pair). Edges to
/// names that are not modules, and a module's edges to itself, are ignored.
fn check(krate: &str, modules: &BTreeMap<String, PathBuf>, edges: &[Edge], table: &Table) -> Vec<String> {
    let mut out = Vec::new();
    // The first edge (in file and line order) of each importer -> imported pair, and its count.
    let mut sorted: Vec<&Edge> = edges.iter().filter(|e| e.from != e.to && modules.contains_key(&e.to)).collect();
    sorted.sort_by(|a, b| (&a.file, a.line).cmp(&(&b.file, b.line)));
    let mut all: BTreeMap<(&str, &str), Vec<&Edge>> = BTreeMap::new();
    for e in sorted {
        let refs = all.entry((e.from.as_str(), e.to.as_str())).or_default();
        if refs.last().is_none_or(|last| (&last.file, last.line) != (&e.file, e.line)) {
            refs.push(e); // One reference a line.
        }
    }
    let firsts: BTreeMap<(&str, &str), (&Edge, usize)> = all.iter().map(|(&k, es)| (k, (es[0], es.len()))).collect();
    let more = |n: usize| if n > 1 { format!(" (and {} more)", n - 1) } else { String::new() };

    if let Some(layers) = table.crates.get(krate) {
        let mut layer_of: BTreeMap<&str, Vec<&Layer>> = BTreeMap::new();
        for l in layers {
            for m in &l.modules {
                layer_of.entry(m.as_str()).or_default().push(l);
            }
        }
        for (m, path) in modules {
            if !layer_of.contains_key(m.as_str()) {
                out.push(format!("{krate}: module {m} ({}) is not in the layer table {TABLE_PATH}", path.display()));
            }
        }
        for (m, ls) in &layer_of {
            if ls.len() > 1 {
                let places: Vec<String> = ls.iter().map(|l| format!("{} at {TABLE_PATH}:{}", l.name, l.line)).collect();
                out.push(format!("{krate}: module {m} is listed {} times in the layer table (layers {})", ls.len(), places.join(", ")));
            }
            if !modules.contains_key(*m) {
                let l = ls[0];
                out.push(format!("{krate}: module {m} of layer {} ({TABLE_PATH}:{}) does not exist in the crate's src/", l.name, l.line));
            }
        }
        for (&(from, to), &(e, _)) in &firsts {
            let (Some(&[lf, ..]), Some(&[lt, ..])) = (layer_of.get(from).map(Vec::as_slice), layer_of.get(to).map(Vec::as_slice)) else {
                continue; // Reported above as missing from the table.
            };
            if lf.name != lt.name && !lf.uses.contains(&lt.name) {
                let may = if lf.uses.is_empty() { "no other layer".to_string() } else { format!("{} only", lf.uses.join(", ")) };
                let also = all[&(from, to)][1..].iter().map(|o| if o.file == e.file { format!(":{}", o.line) } else { at(o) });
                let also: Vec<String> = also.collect();
                let also = if also.is_empty() { String::new() } else { format!(" (also at {})", also.join(", ")) };
                out.push(format!("{krate}: {from} ({}) -> {to} ({}) at {}: {} may use {may}{also}", lf.name, lt.name, at(e), lf.name));
            }
        }
    }

    let mut adj: BTreeMap<&str, BTreeSet<&str>> = modules.keys().map(|m| (m.as_str(), BTreeSet::new())).collect();
    for &(from, to) in firsts.keys() {
        adj.entry(from).or_default().insert(to);
    }
    for comp in cycles(&adj) {
        let mut steps = Vec::new();
        for m in &comp {
            if let Some((&(_, to), &(e, n))) = firsts.iter().find(|((f, t), _)| f == m && comp.iter().any(|c| c == t)) {
                steps.push(format!("{m} -> {to} at {}{}", at(e), more(n)));
            }
        }
        out.push(format!("{krate}: cycle among {}: {}", comp.join(", "), steps.join("; ")));
    }
    out
}

/// The workspace root (this crate is crates/wmr-sim).
fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The real tree: every crate under crates/ follows docs/layers.txt (each module listed once,
/// each listed module present, no import against the layer direction) and has no module cycle;
/// panics with every problem found, one per line.
#[test]
fn workspace_modules_follow_the_layer_table() {
    let root = workspace_root();
    let text = fs::read_to_string(root.join(TABLE_PATH)).unwrap_or_else(|e| panic!("reading {TABLE_PATH}: {e}"));
    let table = parse_table(&text).unwrap_or_else(|e| panic!("{e}"));
    let mut problems = Vec::new();
    let mut crates = BTreeSet::new();
    let mut dirs: Vec<_> =
        fs::read_dir(root.join("crates")).expect("reading crates/").map(|e| e.expect("reading crates/").path()).collect();
    dirs.sort();
    for dir in dirs.iter().filter(|d| d.join("src").is_dir()) {
        let krate = dir.file_name().expect("a crate folder has a name").to_string_lossy().into_owned();
        let src = dir.join("src");
        let shown = |p: &Path| p.strip_prefix(&root).unwrap_or(p).to_path_buf();
        let mods: BTreeMap<String, PathBuf> = modules(&src).into_iter().map(|(m, p)| (m, shown(&p))).collect();
        let edges: Vec<Edge> = edges(&src).into_iter().map(|e| Edge { file: shown(&e.file), ..e }).collect();
        problems.extend(check(&krate, &mods, &edges, &table));
        crates.insert(krate);
    }
    for krate in table.crates.keys().filter(|c| !crates.contains(*c)) {
        problems.push(format!("{krate}: listed in {TABLE_PATH}, but crates/{krate}/src does not exist"));
    }
    assert!(
        problems.is_empty(),
        "{} module layering problems (modules: crates/*/src; layers: {TABLE_PATH}):\n{}",
        problems.len(),
        problems.join("\n")
    );
}

/// A synthetic crate from in-memory files (paths relative to `src/`): its modules and edges, the
/// files shown as `src/<path>`.
fn synthetic(files: &[(&str, &str)]) -> (BTreeMap<String, PathBuf>, Vec<Edge>) {
    let mut mods = BTreeMap::new();
    let mut edges = Vec::new();
    for (rel, text) in files {
        let rel = Path::new(rel);
        if let Some((m, _)) = module_of(rel) {
            mods.entry(m).or_insert_with(|| Path::new("src").join(rel.iter().next().expect("a path")));
        }
        edges.extend(file_edges(rel, &Path::new("src").join(rel), text));
    }
    (mods, edges)
}

/// The layers of the synthetic crate `demo`: base, then run and schema side by side, then study.
const DEMO_TABLE: &str = "\
# comment
demo
  base                     : a b
  run    uses base         : r
  schema uses base         : s
  study  uses base run schema: t
";

/// Checks synthetic `files` as crate `demo` against DEMO_TABLE.
fn check_demo(files: &[(&str, &str)]) -> Vec<String> {
    let (mods, edges) = synthetic(files);
    check("demo", &mods, &edges, &parse_table(DEMO_TABLE).expect("DEMO_TABLE parses"))
}

/// The clean synthetic crate, all four layers, downward and same-layer edges only.
const CLEAN: [(&str, &str); 6] = [
    ("lib.rs", "pub mod a; pub mod b; pub mod r; pub mod s; pub mod t; use crate::t::X;"),
    ("a.rs", "pub struct A;"),
    ("b.rs", "use crate::a::A;\npub use crate::Reexport;\n"),
    ("r.rs", "use crate::{a::A, b};\n"),
    ("s.rs", "pub(crate) use crate::b::B;\nfn f() -> crate::a::A { crate::a::A }\n"),
    ("t.rs", "use crate::{r, s::S};\nmacro_rules! m { () => { $crate::b::B } }\n"),
];

/// A clean synthetic crate passes: downward and same-layer edges, a root re-export, a root that
/// names a high module — no problem.
#[test]
fn a_clean_crate_passes() {
    assert_eq!(check_demo(&CLEAN), Vec::<String>::new());
}

/// The same clean crate read from a temporary folder passes too, and the folder walk finds a
/// folder module (`t/mod.rs` and `t/x.rs`), skips non-Rust files, and climbs `super::super::`.
#[test]
fn a_clean_crate_on_disk_passes() {
    let dir = std::env::temp_dir().join(format!("wmr-layers-test-{}", std::process::id()));
    let src = dir.join("src");
    fs::create_dir_all(src.join("t")).expect("creating the temporary crate");
    for (rel, text) in &CLEAN[..5] {
        fs::write(src.join(rel), text).expect("writing the temporary crate");
    }
    fs::write(src.join("t/mod.rs"), "mod x;\nuse crate::r::R;\n").expect("writing the temporary crate");
    fs::write(src.join("t/x.rs"), "use super::super::s::S;\n").expect("writing the temporary crate");
    fs::write(src.join("report.css"), "a { }").expect("writing the temporary crate");
    let (mods, found) = (modules(&src), edges(&src));
    fs::remove_dir_all(&dir).expect("removing the temporary crate");
    assert_eq!(mods.keys().collect::<Vec<_>>(), ["a", "b", "r", "s", "t"]);
    assert_eq!(mods["t"], src.join("t"));
    let t: Vec<(&str, usize)> = found.iter().filter(|e| e.from == "t").map(|e| (e.to.as_str(), e.line)).collect();
    assert_eq!(t, [("r", 2), ("s", 1)]);
    assert_eq!(check("demo", &mods, &found, &parse_table(DEMO_TABLE).expect("DEMO_TABLE parses")), Vec::<String>::new());
}

/// A planted cycle a -> b -> a (inside one layer) is reported with the modules and one edge of each.
#[test]
fn a_cycle_is_reported() {
    let mut files = CLEAN.to_vec();
    files[1] = ("a.rs", "pub struct A;\nfn f() { crate::b::g() }\n");
    assert_eq!(check_demo(&files), ["demo: cycle among a, b: a -> b at src/a.rs:2; b -> a at src/b.rs:1"]);
}

/// An upward import — a base module naming a study module — is reported with both layers, the
/// file:line of the reference (and of the others to the same module) and what the layer may use.
#[test]
fn an_upward_import_is_reported() {
    let files = [
        ("a.rs", "pub struct A;\nfn f() -> crate::t::T {\n    crate::t::T::new()\n}\n"),
        ("b.rs", "use crate::t;\n"),
        ("r.rs", ""),
        ("s.rs", ""),
        ("t/mod.rs", "pub struct T;\n"),
    ];
    assert_eq!(
        check_demo(&files),
        [
            "demo: a (base) -> t (study) at src/a.rs:2: base may use no other layer (also at :3)",
            "demo: b (base) -> t (study) at src/b.rs:1: base may use no other layer",
        ]
    );
}

/// A sideways import between side-by-side layers (run -> schema) is reported.
#[test]
fn a_sideways_import_is_reported() {
    let mut files = CLEAN.to_vec();
    files[3] = ("r.rs", "use crate::{a::A, b};\nstatic S: crate::s::S = crate::s::S;\nfn f() {\n    crate::s::g();\n}\n");
    assert_eq!(check_demo(&files), ["demo: r (run) -> s (schema) at src/r.rs:2: run may use base only (also at :4)"]);
}

/// Grouped imports count each group entry's first name (`use crate::{x, y::z, w::{u, v}}` gives
/// x, y and w), across lines, and `self` or a glob names no module.
#[test]
fn grouped_imports_count() {
    let (_, edges) = synthetic(&[("m.rs", "use crate::{\n    x,\n    y::z, w::{u, v}, self, *,\n};\nuse {crate::q, std::io};\n")]);
    let got: Vec<(&str, usize)> = edges.iter().map(|e| (e.to.as_str(), e.line)).collect();
    assert_eq!(got, [("x", 2), ("y", 3), ("w", 3), ("q", 5)]);
    let mut files = CLEAN.to_vec();
    files[3] = ("r.rs", "use crate::{a::A, s::S};\n");
    assert_eq!(check_demo(&files), ["demo: r (run) -> s (schema) at src/r.rs:1: run may use base only"]);
}

/// `crate::` inside comments (line, doc, nested block), string literals (plain, escaped, raw,
/// byte) and character literals does not count; lifetimes do not start a literal.
#[test]
fn comments_and_strings_do_not_count() {
    let text = r####"
// crate::t
/// crate::t
//! crate::t
/* crate::t /* nested crate::t */ crate::t */
const A: &str = "crate::t \" crate::t";
const B: &str = r#"crate::t " crate::t"#;
const C: &[u8] = br##"crate::t"# crate::t"##;
const D: &[u8] = b"crate::t";
const E: char = '"'; const F: &str = "crate::t";
fn g<'a>(x: &'a str) -> &'a str { let _ = '\''; x }
use crate::s::S;
"####;
    let (_, edges) = synthetic(&[("m.rs", text)]);
    let got: Vec<(&str, usize)> = edges.iter().map(|e| (e.to.as_str(), e.line)).collect();
    assert_eq!(got, [("s", 12)]);
    let mut files = CLEAN.to_vec();
    files[1] = ("a.rs", "/// Unlike [`crate::t::T`], …\npub struct A; // crate::t\nconst M: &str = \"crate::t::T\";\n");
    assert_eq!(check_demo(&files), Vec::<String>::new());
}

/// Code after a file's first `#[cfg(test)]` does not count; the attribute inside a comment or a
/// string does not cut.
#[test]
fn test_code_does_not_count() {
    let mut files = CLEAN.to_vec();
    files[1] = (
        "a.rs",
        "// see #[cfg(test)]\nconst S: &str = \"#[cfg(test)]\";\nuse crate::b::B;\n#[cfg(test)]\nmod tests {\n    use crate::t::T;\n}\n",
    );
    let (_, edges) = synthetic(&files[1..2]);
    assert_eq!(edges.iter().map(|e| (e.to.as_str(), e.line)).collect::<Vec<_>>(), [("b", 3)]);
    files[1].1 = "pub struct A;\n#[cfg(test)]\nmod tests {\n    use crate::t::T;\n}\n";
    assert_eq!(check_demo(&files), Vec::<String>::new());
    let (_, edges) = synthetic(&[("z.rs", "#![cfg(test)]\nuse crate::t::T;\n")]);
    assert!(edges.is_empty());
}

/// `super::t` from a file directly in src/ (or a folder's mod.rs) counts as `crate::t`; inside an
/// inline `mod x { … }` it names a sibling, not a module of the crate.
#[test]
fn super_from_the_top_counts() {
    let text = "use super::{r, s::S};\nmod inner {\n    use super::t;\n    use super::super::a;\n}\n";
    let (_, edges) = synthetic(&[("m.rs", text), ("n/mod.rs", "use super::b;\n"), ("n/k.rs", "use super::b;\n")]);
    let got: Vec<(&str, &str, usize)> = edges.iter().map(|e| (e.from.as_str(), e.to.as_str(), e.line)).collect();
    assert_eq!(got, [("m", "r", 1), ("m", "s", 1), ("m", "a", 4), ("n", "b", 1)]);
}

/// A module that the table does not list, a module listed twice, and a table module that does not
/// exist are each reported.
#[test]
fn table_and_tree_must_agree() {
    let mut files = CLEAN.to_vec();
    files.push(("extra/mod.rs", "use crate::t::T;\n"));
    let (mods, edges) = synthetic(&files);
    let table = parse_table(&DEMO_TABLE.replace(": a b", ": a b gone r")).expect("the table parses");
    assert_eq!(
        check("demo", &mods, &edges, &table),
        [
            "demo: module extra (src/extra) is not in the layer table docs/layers.txt",
            "demo: module gone of layer base (docs/layers.txt:3) does not exist in the crate's src/",
            "demo: module r is listed 2 times in the layer table (layers base at docs/layers.txt:3, run at docs/layers.txt:4)",
        ]
    );
}

/// A crate the table does not list is checked for cycles only.
#[test]
fn an_unlisted_crate_is_checked_for_cycles_only() {
    let (mods, edges) = synthetic(&[("p.rs", "use crate::q;"), ("q.rs", "use crate::{p};"), ("o.rs", "use crate::p;")]);
    assert_eq!(check("other", &mods, &edges, &Table::default()), ["other: cycle among p, q: p -> q at src/p.rs:1; q -> p at src/q.rs:1"]);
}

/// The table parser accepts the documented format and rejects a `uses` of a layer not listed
/// before, a duplicate layer, a layer line before any crate, and a layer line without `:`.
#[test]
fn the_table_parser_checks_its_format() {
    let t = parse_table(DEMO_TABLE).expect("DEMO_TABLE parses");
    let layers = &t.crates["demo"];
    assert_eq!(layers.iter().map(|l| l.name.as_str()).collect::<Vec<_>>(), ["base", "run", "schema", "study"]);
    assert_eq!(layers[3].uses, ["base", "run", "schema"]);
    assert_eq!(layers[3].modules, ["t"]);
    assert!(parse_table("demo\n  run uses base : r\n  base : a\n").unwrap_err().contains("not a layer of demo listed before it"));
    assert!(parse_table("demo\n  base : a\n  base : b\n").unwrap_err().contains("two layers named base"));
    assert!(parse_table("  base : a\n").unwrap_err().contains("before any crate"));
    assert!(parse_table("demo\n  base a\n").unwrap_err().contains("docs/layers.txt:2"));
    assert!(parse_table("demo\n  run base : a\n").is_err());
}

/// docs/architecture.md shows the layer table word for word: the fenced block after its
/// `<!-- layers.txt` marker is docs/layers.txt without its comment lines, so the picture a
/// reader sees is the table this file checks.
#[test]
fn architecture_page_shows_the_checked_table() {
    let root = workspace_root();
    let table = fs::read_to_string(root.join(TABLE_PATH)).unwrap_or_else(|e| panic!("reading {TABLE_PATH}: {e}"));
    let page = fs::read_to_string(root.join("docs/architecture.md")).unwrap_or_else(|e| panic!("reading docs/architecture.md: {e}"));
    let marker = page.find("<!-- layers.txt").expect("docs/architecture.md has no `<!-- layers.txt` marker before the layer table");
    let after = &page[marker..];
    let start = after.find("```text\n").expect("a ```text block after the marker") + "```text\n".len();
    let end = after[start..].find("```").expect("the block's closing fence") + start;
    let shown: Vec<&str> = after[start..end].lines().collect();
    let expected: Vec<&str> = table.lines().filter(|l| !l.starts_with('#')).collect();
    assert_eq!(
        shown, expected,
        "docs/architecture.md's layer table differs from {TABLE_PATH}: copy the table (without comments) into the page"
    );
}

/// A `#[cfg(test)]` on a struct field (inside braces) does not end the non-test code: the
/// `crate::` reference after the struct still counts (io.rs has such a field).
#[test]
fn a_test_only_field_does_not_cut_the_file() {
    let (_, edges) =
        synthetic(&[("a.rs", "pub struct S {\n    #[cfg(test)]\n    x: bool,\n}\nuse crate::b::B;\n"), ("b.rs", "pub struct B;\n")]);
    assert!(edges.iter().any(|e| e.from == "a" && e.to == "b"), "{edges:?}");
}
