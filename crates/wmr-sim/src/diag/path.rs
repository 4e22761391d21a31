//! Key paths: the steps ([`Seg`]) of a path such as `controller[1].gains.k4[0]`, written by
//! [`key_path`] (keys that are not bare quoted, non-printing characters escaped) and read back
//! by [`parse_key_path`].

use crate::text::push_quoted_char;

/// One step of a key path: a table key or a 0-based array index.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Seg {
    /// A table key.
    Key(String),
    /// An array index.
    Index(usize),
}

/// Whether a key can be written bare in a key path (`[A-Za-z0-9_-]+`).
pub(super) fn bare(k: &str) -> bool {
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
}
