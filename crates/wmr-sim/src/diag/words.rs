//! Words for expected values: the [`Words`] of a format (each format's table sits beside its
//! schema: `scenario::SCENARIO_WORDS`, `sweep`'s `SWEEP_WORDS`, `tune::TUNE_WORDS`,
//! `train::TRAIN_WORDS`), looked up by normalised key path with `[kind]` and `[*]` patterns.

/// Words for the expected value at a key (see
/// [`scenario_words`](crate::scenario::scenario_words)): given the key path with the index of
/// every array-of-tables entry replaced by its `kind` (`controller[nn].gains.kv`) or by nothing
/// (`axis[].key`).
pub type Words = fn(&str) -> Option<&'static str>;

/// The words of `key` in a table of `(key pattern, words)` pairs (what each format's [`Words`]
/// function looks up).
pub(crate) fn table_words(table: &'static [(&'static str, &'static str)], key: &str) -> Option<&'static str> {
    table.iter().find(|(k, _)| *k == key).map(|(_, w)| *w)
}

/// Looks `norm` up: exactly, then with every `[kind]` replaced by `[*]`.
pub(super) fn lookup(words: Words, norm: &str) -> Option<&'static str> {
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
pub(crate) fn star(s: &str) -> String {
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
