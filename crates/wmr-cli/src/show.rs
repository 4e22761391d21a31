//! What the CLI prints that comes from input files: names and messages with control and other
//! non-printing characters escaped ([`wmr_sim::diag::printable`]), and unit-slip warnings.

use std::borrow::Cow;
use wmr_sim::error::InputWarning;
use wmr_sim::scenario::LoadedScenario;

/// A name (scenario, controller) safe to print on one line.
pub fn name(s: &str) -> Cow<'_, str> {
    wmr_sim::diag::printable(s)
}

/// A whole message or table safe to print (newlines kept).
pub fn text(s: &str) -> Cow<'_, str> {
    wmr_sim::diag::printable_text(s)
}

/// Prints each warning to stderr as `warning: FILE:LINE:COL: key `K` = V: …`.
pub fn warnings(ws: &[InputWarning]) {
    for w in ws {
        eprintln!("warning: {}", text(&w.to_string()));
    }
}

/// Prints a loaded scenario's warnings (once, where the command loads it) and passes it on.
pub fn warned(loaded: LoadedScenario) -> LoadedScenario {
    warnings(&loaded.warnings);
    loaded
}
