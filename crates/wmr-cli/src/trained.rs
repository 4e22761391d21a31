//! The offline-trained NN weights that `wmr run` and `wmr sweep` share with `wmr compare`: the
//! default cache folder and the resolution of `weights = "trained"` ([`resolve_nn_weights`]).

use crate::{show, CliError};
use std::path::Path;
use wmr_sim::scenario::LoadedScenario;
use wmr_sim::study;

/// The cache of offline-trained weights `wmr run` and `wmr sweep` share with `wmr compare`
/// (compare's default `--cache`), relative to the working directory.
pub(crate) const DEFAULT_CACHE: &str = ".wmr-cache";

/// For `wmr run` and `wmr sweep`: resolves `weights = "trained"` of `s`'s NN entries to the
/// offline weights `wmr compare` uses for the same scenario (trained for its true robot, or
/// read from `cache`; `wmr_sim::study::resolve_trained`), and prints to stderr, unless `quiet`,
/// what was done and a note for NN entries without `weights` (they start from Ŵ = 0).
pub(crate) fn resolve_nn_weights(s: &mut LoadedScenario, cache: &Path, quiet: bool) -> Result<(), CliError> {
    if !quiet {
        if let Some(n) = study::untrained_note(s) {
            eprintln!("{}", show::text(&n));
        }
    }
    let on_wait = |p: &Path| {
        if !quiet {
            eprintln!("waiting for another wmr process that is training {} ...", p.display());
        }
    };
    if let Some(t) = study::resolve_trained(s, cache, &on_wait)? {
        if !quiet {
            eprintln!("{}", show::text(&study::trained_note(&t)));
        }
    }
    Ok(())
}
