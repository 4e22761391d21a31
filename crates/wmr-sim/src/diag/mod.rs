//! Diagnostics for input files: TOML text to typed values, with messages that name the file,
//! the full key path, its line and column, the value as written and what was expected in words.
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
//! - The printing helpers of messages live in [`crate::text`] and are re-exported here: [`num`]
//!   prints floats compactly (shortest round trip; scientific outside 1e-5 … 1e15), and
//!   [`compact_numbers`] rewrites the long decimals of `f64`'s `Display` (`1e308` prints 309
//!   digits) in finished messages; [`printable`] and [`printable_text`] escape control and
//!   other non-printing characters (terminal escape sequences, bidi overrides) in names and
//!   messages before they reach a terminal.
//!
//! Expected types in words come from per-format tables kept beside the schema they describe
//! ([`scenario_words`](crate::scenario::scenario_words), `sweep`'s `SWEEP_WORDS`,
//! [`TUNE_WORDS`](crate::tune::TUNE_WORDS), [`TRAIN_WORDS`](crate::train::TRAIN_WORDS)), with
//! the units of `docs/scenarios.md`; keys without an entry get serde's expectation translated
//! into words (`f64` → "a number"). This module holds only the machinery ([`Words`]); it imports
//! none of the schemas.
//!
//! The parts: key paths (`path`), the spanned document (`document`), the path-tracking
//! deserializer (`de`), tagged enums (`tagged`) and the word lookup (`words`).

mod de;
mod document;
mod path;
mod tagged;
mod words;

pub use crate::text::{compact_numbers, num, one_of, printable, printable_text, suggest};
pub use document::{line_col, Document};
pub use path::{key_path, parse_key_path, Seg};
pub(crate) use tagged::tagged_enum;
pub use tagged::{deserialize_tagged, deserialize_tagged_or};
pub use words::Words;
pub(crate) use words::{star, table_words};

use crate::error::InputError;
use serde::de::DeserializeOwned;

/// Parses `text` and deserialises it as `T`: every problem is an issue of `origin` with its
/// key path and line (the readers of sweep, tune and training-settings files).
pub fn from_str<T: DeserializeOwned>(text: &str, origin: &str, words: Words) -> Result<T, InputError> {
    let doc = Document::parse(text).map_err(|i| InputError::one(origin, i))?;
    doc.deserialize(words).map_err(|issues| InputError::Invalid { file: origin.to_string(), issues })
}
