//! Input errors: every message names the file, the key, the value and what was expected.
//! Long decimals in values and expectations are printed compactly ([`compact_numbers`]).
//!
//! A base module: every layer can report with it. The errors of weight files ([`WeightsError`])
//! are defined here, for [`InputError`] to wrap, and re-exported at their old path
//! `weights::WeightsError`. `sampled::SampledError` is still wrapped from its own module: it
//! holds a `spline::SplineError` and quotes the spline's and the sampler's constants, so it
//! cannot move down alone.

use crate::text::compact_numbers;
use std::fmt;
use std::io;
use std::path::{Path, PathBuf};

/// One problem found in an input file.
#[derive(Clone, Debug, PartialEq)]
pub struct InputIssue {
    /// Dotted key path inside the file (`robot.wheel_radius`, `controller[1].gains.kp`), or the
    /// CSV column; empty when the problem is with the file as a whole.
    pub key: String,
    /// The offending value as written (or as understood), if any.
    pub value: Option<String>,
    /// What was expected, in words.
    pub expected: String,
    /// 1-based line (and column) in the file, when known.
    pub line: Option<(usize, usize)>,
}

impl InputIssue {
    /// An issue about `key` with `value`, expecting `expected`.
    pub fn new(key: impl Into<String>, value: impl fmt::Display, expected: impl Into<String>) -> Self {
        Self { key: key.into(), value: Some(value.to_string()), expected: expected.into(), line: None }
    }
}

/// A value that is accepted but is probably not what was meant (a unit slip: an angle in
/// degrees, a length in millimetres). Never an error: the CLI prints it as `warning: …`.
#[derive(Clone, Debug, PartialEq)]
pub struct InputWarning {
    /// The file (or a built-in scenario's name).
    pub file: String,
    /// Dotted key path inside the file.
    pub key: String,
    /// The value, with its unit as the file's schema reads it (`30 rad`).
    pub value: String,
    /// What is odd about it and what was probably meant (`more than 2π; degrees? write 0.5236`).
    pub message: String,
    /// 1-based line and column in the file, when known.
    pub line: Option<(usize, usize)>,
}

impl fmt::Display for InputWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some((l, c)) = self.line {
            write!(f, ":{l}:{c}")?;
        }
        write!(f, ": key `{}` = {}: {}", self.key, compact_numbers(&self.value), compact_numbers(&self.message))
    }
}

/// Errors reading or checking user input (exit code 2 in the CLI).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum InputError {
    /// The file could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A weight file (`docs/weights.md`) that cannot be read or is invalid.
    #[error(transparent)]
    Weights(#[from] WeightsError),
    /// A sampled-reference CSV that cannot be read or is invalid.
    #[error(transparent)]
    Sampled(#[from] crate::sampled::SampledError),
    /// A built-in file that cannot be turned into a TOML table (a defect, reported as input).
    #[error("{file}: {message}")]
    Builtin {
        /// The built-in's name (`builtin:study_line`).
        file: String,
        /// What went wrong.
        message: String,
    },
    /// The file was read but is invalid; all problems found are listed.
    #[error("{}", format_issues(file, issues))]
    Invalid {
        /// The file (or a built-in scenario's name).
        file: String,
        /// Everything wrong with it.
        issues: Vec<InputIssue>,
    },
}

/// An input named on the command line: an existing file path (or any name ending in `.toml`)
/// is read with `load`; anything else is looked up among `builtins` (`(name, text)`) and parsed
/// with `parse(text, "builtin:NAME")`; an unknown name is an error that lists the built-ins.
/// `what` names the kind of input in that message (`"scenario"`, `"sweep"`, `"tune"`).
pub fn file_or_builtin<T>(
    arg: &str,
    builtins: &[(&str, &str)],
    what: &str,
    load: impl FnOnce(&std::path::Path) -> Result<T, InputError>,
    parse: impl FnOnce(&str, &str) -> Result<T, InputError>,
) -> Result<T, InputError> {
    let p = std::path::Path::new(arg);
    if p.exists() || arg.ends_with(".toml") {
        return load(p);
    }
    match builtins.iter().find(|(n, _)| *n == arg) {
        Some((n, text)) => parse(text, &format!("builtin:{n}")),
        None => {
            let names: Vec<&str> = builtins.iter().map(|(n, _)| *n).collect();
            Err(InputError::one(
                arg,
                InputIssue {
                    key: String::new(),
                    value: None,
                    expected: format!("a {what} file or a built-in {what} name ({})", names.join(", ")),
                    line: None,
                },
            ))
        }
    }
}

impl InputError {
    /// An [`InputError::Invalid`] with a single issue.
    pub fn one(file: impl Into<String>, issue: InputIssue) -> Self {
        Self::Invalid { file: file.into(), issues: vec![issue] }
    }

    /// An [`InputError::Io`] for `path`.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Self::Io { path: path.to_path_buf(), source }
    }
}

fn format_issues(file: &str, issues: &[InputIssue]) -> String {
    let mut s = String::new();
    for (i, it) in issues.iter().enumerate() {
        if i > 0 {
            s.push('\n');
        }
        s.push_str(file);
        if let Some((l, c)) = it.line {
            s.push_str(&format!(":{l}:{c}"));
        }
        s.push_str(": ");
        if !it.key.is_empty() {
            s.push_str(&format!("key `{}`", it.key));
            if let Some(v) = &it.value {
                s.push_str(&format!(" = {}", compact_numbers(v)));
            }
            s.push_str(": ");
        } else if let Some(v) = &it.value {
            s.push_str(&format!("{}: ", compact_numbers(v)));
        }
        s.push_str("expected ");
        s.push_str(&compact_numbers(&it.expected));
    }
    s
}

/// What can go wrong reading or writing a weight file ([`crate::weights`], which re-exports it).
/// Every variant names the file (`file`: the path as given, or the name passed to
/// [`from_json_str`](crate::weights::from_json_str)) and, where it applies, the key.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WeightsError {
    /// The file could not be read.
    #[error("{file}: cannot read the weight file: {source}")]
    Read {
        /// The file.
        file: String,
        /// The I/O error.
        source: io::Error,
    },
    /// The file (or its temporary file) could not be written or renamed into place.
    #[error("{file}: cannot write the weight file: {source}")]
    Write {
        /// The file.
        file: String,
        /// The I/O error.
        source: io::Error,
    },
    /// Not JSON, or not an object of the expected keys and types: syntax errors, missing keys,
    /// unknown keys, wrong types, and numbers too large for an f64 (serde_json's message).
    #[error("{file}: line {line}, column {column}: {message}")]
    Json {
        /// The file.
        file: String,
        /// 1-based line of the error (0 when serde_json gives none).
        line: usize,
        /// 1-based column of the error (0 when serde_json gives none).
        column: usize,
        /// serde_json's description.
        message: String,
    },
    /// A key holds a well-typed but wrong value (`format`, `version`, `inputs`, `activation`,
    /// `bias_unit`, `hidden`) or a number is not a number.
    #[error("{file}: `{key}` is {found}; expected {expected}")]
    Value {
        /// The file.
        file: String,
        /// The key, e.g. `version` or `w[3][1]`.
        key: String,
        /// What was found, as written in the file.
        found: String,
        /// What was expected, in words.
        expected: String,
    },
    /// `v` or `w` (or one of their rows, named `v[j]`/`w[k]`) has the wrong length.
    #[error("{file}: `{key}` has {found} {unit}; expected {expected} ({why})")]
    Shape {
        /// The file.
        file: String,
        /// `v`, `w`, `v[j]` or `w[k]`.
        key: String,
        /// Length found.
        found: usize,
        /// Length expected.
        expected: usize,
        /// `rows` or `numbers`.
        unit: &'static str,
        /// Why that length.
        why: String,
    },
    /// A weight is NaN or ±∞ (when saving), or `null` where a number belongs (when loading:
    /// JSON has no NaN/∞ and some writers put `null` in their place).
    #[error("{file}: `{key}` is {found}; expected a finite number")]
    NonFinite {
        /// The file.
        file: String,
        /// The entry, e.g. `v[2][5]`.
        key: String,
        /// What was found (`NaN`, `inf`, `null`).
        found: String,
    },
}
