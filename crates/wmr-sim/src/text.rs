//! Printing helpers for messages, the base every diagnostic is written with: floats printed
//! compactly ([`num`]: shortest round trip, scientific outside 1e-5 … 1e15) and the long
//! decimals of `f64`'s `Display` rewritten in finished messages ([`compact_numbers`]: `1e308`
//! prints 309 digits); control and other non-printing characters (terminal escape sequences,
//! bidi overrides, zero-width characters) escaped in names and messages before they reach a
//! terminal ([`printable`], [`printable_text`]); and the nearest valid name suggested for a
//! mistyped one, by edit distance ([`suggest`], [`one_of`]: "did you mean `platform_mass`?").
//!
//! A base module: it imports nothing else of the crate, so [`crate::error`] and every layer above
//! can print with it.

use std::borrow::Cow;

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

/// Pushes `c` as it appears inside a double-quoted string of a key path or a message: `"` and
/// `\` get a backslash, non-printing characters become `\u{..}` (what `diag::parse_key_path` reads).
pub(crate) fn push_quoted_char(out: &mut String, c: char) {
    match c {
        '"' => out.push_str("\\\""),
        '\\' => out.push_str("\\\\"),
        c if needs_escape(c, false) => out.push_str(&format!("\\u{{{:x}}}", c as u32)),
        c => out.push(c),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
