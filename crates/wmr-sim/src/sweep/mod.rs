//! Parameter sweeps: a base scenario, axes over any scenario key (grids and random draws), a
//! number of seeds; runs in parallel, one CSV row per run, streamed to disk; resumable and
//! shardable (a Slurm array or a Kubernetes indexed Job runs one shard per task).
//!
//! The file format, the output columns, resume, shards and merge are documented in
//! `docs/sweeps.md`; this page is the reference of the API.
//!
//! **Points.** Grid axes (`values = [...]`) combine as a Cartesian product in file order, the
//! last grid axis varying fastest; each product cell is repeated `samples` times, and every
//! random axis (`dist = ...`) is drawn once per point. Point `i` is cell `i / samples`, sample
//! `i % samples`, and its random draws come from `SplitMix64::for_stream(seed, i)` (or
//! `for_stream(seed, sample)` with `common_random_numbers`), axis by axis in file order: a
//! point's parameters depend only on its index, never on the thread or shard that runs it.
//!
//! **Runs.** Each point is run `seeds` times (replicates; 1 if `seeds` is absent) for every
//! selected controller. With `seeds = N`, replicate `r` of point `i` runs with
//! `simulation.seed = for_stream(!seed, i·N + r).next_u64() >> 1` (63 bits, so it can be written
//! back into a TOML scenario); without `seeds` the base scenario's `simulation.seed` is kept.
//!
//! **Application.** A point is applied by editing the base scenario's TOML table (the base with
//! every default filled in and its controllers listed explicitly) by key path ([`crate::edit`])
//! and re-parsing it with [`scenario::parse`](crate::scenario::parse), so every value is
//! validated exactly as in a scenario file; a point that fails validation is recorded as
//! `invalid` rows with the message, never an abort.
//!
//! **Output.** Points are processed in chunks on a local rayon pool; each chunk's rows are
//! written in index order and flushed, so memory is bounded by the chunk (not by the number of
//! runs) and the file is byte-identical whatever the number of threads. The file lives under
//! `NAME.partial` until complete; rerunning the same sweep resumes from it.
//!
//! **Layout.** `sweep/file.rs` reads and checks the sweep file ([`Sweep`], [`Axis`], [`Draw`]);
//! `points.rs` enumerates the points, draws their values and seeds, and runs one
//! ([`Sweep::run_point`]); `runs.rs` writes a shard's runs file, resuming a partial one
//! ([`run_to_file`], [`Shard`]); `merge.rs` joins shard files ([`merge`]); `summary.rs`
//! summarises a runs file ([`summarize`]). The submodules are private: every public item is
//! re-exported here, so `wmr_sim::sweep::X` is its one path. A point's scenario is made with
//! the key-path editing of [`crate::edit`].

mod file;
mod merge;
mod points;
mod runs;
mod summary;

pub use crate::io::{csv_field, split_csv_line};
pub use file::{Axis, Draw, Sweep};
pub use merge::merge;
pub use points::{PointResult, RowStatus, RunRow, NORMAL_REACH};
pub use runs::{partial_path, run_to_file, Provenance, RunConfig, RunReport, RunsFile, Shard, SweepError};
pub use summary::{summarize, ControllerSummary, Stat, Summary};

/// Version of the runs-file layout, written in its first line.
pub const FORMAT_VERSION: u32 = 1;

/// Built-in example sweeps (`crates/wmr-sim/sweeps/`), embedded in the binary: `(name, TOML)`.
pub const EXAMPLES: &[(&str, &str)] = &[
    ("payload_mc", include_str!("../../sweeps/payload_mc.toml")),
    ("ct_gain_grid", include_str!("../../sweeps/ct_gain_grid.toml")),
    ("nn_width", include_str!("../../sweeps/nn_width.toml")),
];

/// Default number of points per chunk (rows of a chunk are held in memory, then written).
pub const DEFAULT_CHUNK: usize = 64;

/// Largest number of points a sweep may have.
pub const MAX_POINTS: u64 = 1 << 40;
