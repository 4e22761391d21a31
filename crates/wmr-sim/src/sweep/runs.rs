//! The runs file of a shard: [`Shard`], running a shard into its file ([`run_to_file`]) through
//! a locked partial file that a rerun resumes, and the file's lines (provenance, header, rows).

use super::{PointResult, Sweep, DEFAULT_CHUNK, FORMAT_VERSION};
use crate::error::InputError;
use crate::io::csv_field;
use crate::metrics::{Metrics, METRICS_COUNT};
use crate::par::*;
use std::fmt::Write as _;
use std::fs::{self, File};
use std::io::{self, BufRead, BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// A share of a sweep's points: those with `index % count == index_of_shard`. 0-based, like
/// `SLURM_ARRAY_TASK_ID` (with `--array=0-(N-1)`) and Kubernetes' `JOB_COMPLETION_INDEX`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// This shard, `0 ≤ index < count`.
    pub index: u64,
    /// Number of shards (≥ 1).
    pub count: u64,
}

impl Shard {
    /// The whole sweep (shard 0 of 1).
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parses `I/N` (0-based `I < N`).
    pub fn parse(s: &str) -> Result<Self, String> {
        let bad = || format!("`{s}`: expected I/N with 0 <= I < N (0-based, e.g. 0/4 … 3/4)");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (i, n) = (i.trim().parse::<u64>().map_err(|_| bad())?, n.trim().parse::<u64>().map_err(|_| bad())?);
        if n == 0 || i >= n {
            return Err(bad());
        }
        Ok(Shard { index: i, count: n })
    }

    /// Number of points of a `points`-point sweep in this shard.
    pub fn len(&self, points: u64) -> u64 {
        if points > self.index {
            (points - self.index).div_ceil(self.count)
        } else {
            0
        }
    }

    /// Whether the shard has no points.
    pub fn is_empty(&self, points: u64) -> bool {
        self.len(points) == 0
    }

    /// The sweep index of this shard's `k`-th point.
    pub fn point(&self, k: u64) -> u64 {
        self.index + k * self.count
    }

    /// File name of this shard's runs: `runs.csv` for the whole sweep, else
    /// `runs.shard-I-of-N.csv`.
    pub fn file_name(&self) -> String {
        if *self == Shard::ALL {
            "runs.csv".into()
        } else {
            format!("runs.shard-{}-of-{}.csv", self.index, self.count)
        }
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// How to run a sweep.
#[derive(Clone, Copy, Debug)]
pub struct RunConfig {
    /// Which points.
    pub shard: Shard,
    /// Worker threads (0: rayon's default, `RAYON_NUM_THREADS` or the number of cores; one, the
    /// caller's, without the `parallel` feature).
    pub threads: usize,
    /// Points per chunk (rows of a chunk are held in memory, then written and flushed).
    pub chunk: usize,
    /// Discard an existing partial or complete file and start over.
    pub restart: bool,
}

impl Default for RunConfig {
    fn default() -> Self {
        Self { shard: Shard::ALL, threads: 0, chunk: DEFAULT_CHUNK, restart: false }
    }
}

/// What [`run_to_file`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct RunReport {
    /// The complete runs file.
    pub path: PathBuf,
    /// Points in this shard.
    pub points: u64,
    /// Points already done before this call (resumed from the partial file, or all of them if
    /// the file was already complete).
    pub already_done: u64,
    /// Whether the file was already complete (nothing ran).
    pub was_complete: bool,
}

/// Errors of a sweep that has started: output, or a partial file that does not belong to it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SweepError {
    /// Bad input.
    #[error(transparent)]
    Input(#[from] InputError),
    /// An existing file cannot be continued.
    #[error("{}: {reason}", path.display())]
    Conflict {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// A stop was requested ([`crate::runner::request_stop`]): the runs file keeps the points
    /// written before; the same command resumes from there.
    #[error("{}: stopped; the complete points are kept, and the same command resumes from there", .0.display())]
    Stopped(PathBuf),
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: io::Error,
    },
}

pub(super) fn io_err(path: &Path) -> impl Fn(io::Error) -> SweepError + '_ {
    move |source| SweepError::Io { path: path.to_path_buf(), source }
}

/// The partial file of a runs file: `NAME.partial` beside it.
pub fn partial_path(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_os_string();
    s.push(".partial");
    PathBuf::from(s)
}

/// Opens a runs file for reading (a regular file; lines capped at [`crate::io::MAX_LINE_BYTES`],
/// no cap on the total: runs files are streamed).
pub(super) fn open_runs(path: &Path) -> io::Result<crate::io::InputReader> {
    crate::io::open_input(path, u64::MAX, crate::io::MAX_LINE_BYTES)
}

/// A runs file opened for reading its rows: the provenance (first line) and the column names
/// (second line) read, the reader at the first row. What the summary ([`super::summarize`]) and
/// the sweep report read it through.
pub struct RunsFile {
    /// The first line.
    pub provenance: Provenance,
    /// The column names.
    pub header: Vec<String>,
    /// The rows, one per line.
    pub reader: crate::io::InputReader,
    path: PathBuf,
}

impl RunsFile {
    /// Opens `path` (a regular file, lines capped at [`crate::io::MAX_LINE_BYTES`]) and reads its
    /// two header lines; [`SweepError::Conflict`] if the first is not a provenance line.
    pub fn open(path: &Path) -> Result<Self, SweepError> {
        let mut reader = open_runs(path).map_err(io_err(path))?;
        let (mut l1, mut l2) = (String::new(), String::new());
        reader.read_line(&mut l1).map_err(io_err(path))?;
        reader.read_line(&mut l2).map_err(io_err(path))?;
        let provenance = Provenance::parse(l1.trim_end())
            .ok_or_else(|| SweepError::Conflict { path: path.to_path_buf(), reason: "is not a wmr sweep runs file (first line)".into() })?;
        let header = crate::io::split_csv_line(l2.trim_end_matches(['\n', '\r']));
        Ok(Self { provenance, header, reader, path: path.to_path_buf() })
    }

    /// The index of column `name`; [`SweepError::Conflict`] naming the file if it has none.
    pub fn column(&self, name: &str) -> Result<usize, SweepError> {
        self.header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| SweepError::Conflict { path: self.path.clone(), reason: format!("has no `{name}` column") })
    }
}

/// Reads the first line (without newline) of a file, if it has a complete one.
fn first_line(path: &Path) -> io::Result<Option<String>> {
    let mut r = open_runs(path)?;
    let mut l = String::new();
    r.read_line(&mut l)?;
    Ok(l.strip_suffix('\n').map(str::to_string))
}

/// Runs a shard of a sweep into `path` (a file in an existing folder), streaming rows in index
/// order, resuming from `path.partial` if it exists, and renaming it to `path` when complete.
///
/// - `path` exists and was written by this sweep and shard: nothing runs (`was_complete`).
/// - `path` or its partial file belongs to another sweep definition: [`SweepError::Conflict`]
///   (use `restart` to start over).
/// - A partial file of this sweep: its complete points are kept (a trailing partial point or
///   line is discarded) and the run continues from the first missing point.
///
/// `progress(done, total)` is called (from the worker threads) after every point with the
/// number of the shard's points computed so far.
pub fn run_to_file(sweep: &Sweep, path: &Path, cfg: &RunConfig, progress: &(dyn Fn(u64, u64) + Sync)) -> Result<RunReport, SweepError> {
    let shard = cfg.shard;
    let total = shard.len(sweep.points());
    let prov = sweep.provenance(shard);
    let header = sweep.header();
    let partial = partial_path(path);
    if cfg.restart {
        for p in [path, partial.as_path()] {
            match fs::remove_file(p) {
                Ok(()) => {}
                Err(e) if e.kind() == io::ErrorKind::NotFound => {}
                Err(e) => return Err(io_err(p)(e)),
            }
        }
    }
    // Neither file is ever written through a symbolic link (a planted link would send rows
    // outside the output folder, and leave `path` a link).
    for p in [path, partial.as_path()] {
        crate::io::check_destination(p).map_err(io_err(p))?;
    }
    let complete = || -> Result<Option<RunReport>, SweepError> {
        if !path.exists() {
            return Ok(None);
        }
        let first = first_line(path).map_err(io_err(path))?;
        if first.as_deref() == Some(prov.as_str()) {
            return Ok(Some(RunReport { path: path.to_path_buf(), points: total, already_done: total, was_complete: true }));
        }
        Err(SweepError::Conflict {
            path: path.to_path_buf(),
            reason: format!(
                "exists and was not written by this sweep and shard (its first line is {:?}, this sweep's is {prov:?}); remove it or use --force to run again",
                first.unwrap_or_default()
            ),
        })
    };
    if let Some(done) = complete()? {
        return Ok(done);
    }
    let rpp = sweep.rows_per_point();
    // The partial file is opened without following links (or created exclusively), and locked
    // for the whole run: a second process on the same shard and folder stops with a message.
    let (mut file, created) = match crate::io::open_existing_rw(&partial) {
        Ok(f) => (f, false),
        Err(e) if e.kind() == io::ErrorKind::NotFound => (crate::io::create_new(&partial).map_err(io_err(&partial))?, true),
        Err(e) => return Err(io_err(&partial)(e)),
    };
    if !crate::io::FileLock::try_on(&file).map_err(io_err(&partial))? {
        return Err(SweepError::Conflict {
            path: partial.clone(),
            reason: "is being written by another wmr process running this shard into this folder; wait for it to finish".into(),
        });
    }
    // Another process may have finished the shard between the check above and the lock.
    if let Some(done) = complete()? {
        if created {
            let _ = fs::remove_file(&partial);
        }
        return Ok(done);
    }
    let done = if created { None } else { resume(&mut file, &partial, &prov, &header, shard, rpp)? };
    let done = match done {
        Some(d) => d,
        None => {
            file.set_len(0).map_err(io_err(&partial))?;
            file.seek(SeekFrom::Start(0)).map_err(io_err(&partial))?;
            writeln!(file, "{prov}\n{header}").map_err(io_err(&partial))?;
            0
        }
    };
    let mut w = BufWriter::with_capacity(1 << 16, file);
    let pool = Pool::new(cfg.threads).map_err(|e| SweepError::Io { path: partial.clone(), source: io::Error::other(e) })?;
    let chunk = cfg.chunk.max(1) as u64;
    progress(done, total);
    let finished = std::sync::atomic::AtomicU64::new(done);
    let mut k = done;
    while k < total {
        let end = (k + chunk).min(total);
        let texts: Vec<String> = pool.install(|| {
            (k..end)
                .into_par_iter()
                .map(|j| {
                    let text = sweep.format_point(&sweep.run_point(shard.point(j)));
                    progress(finished.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1, total);
                    text
                })
                .collect()
        });
        // Runs stopped early by a stop request are not results: this chunk is not written.
        if crate::runner::stop_requested() {
            w.flush().map_err(io_err(&partial))?;
            return Err(SweepError::Stopped(partial));
        }
        for t in &texts {
            w.write_all(t.as_bytes()).map_err(io_err(&partial))?;
        }
        w.flush().map_err(io_err(&partial))?;
        k = end;
    }
    let f = w.into_inner().map_err(|e| io_err(&partial)(e.into_error()))?;
    f.sync_all().map_err(io_err(&partial))?;
    crate::io::check_destination(path).map_err(io_err(path))?;
    fs::rename(&partial, path).map_err(io_err(path))?;
    // std's File has no Drop on wasm32-unknown-unknown (which has no files): clippy's lint there.
    #[allow(clippy::drop_non_drop)]
    drop(f); // releases the lock, after the rename
    Ok(RunReport { path: path.to_path_buf(), points: total, already_done: done, was_complete: false })
}

/// Positions an open partial file for appending after its last complete point and returns the
/// number of complete points; `None` if it is too short to hold even the header (it is then
/// rewritten). A trailing partial point or line is cut off.
fn resume(file: &mut File, partial: &Path, prov: &str, header: &str, shard: Shard, rpp: u64) -> Result<Option<u64>, SweepError> {
    let mut r = crate::io::InputReader::new(&*file, u64::MAX, crate::io::MAX_LINE_BYTES);
    let mut line = String::new();
    let mut offset: u64 = 0;
    let read = |r: &mut crate::io::InputReader<&File>, line: &mut String| -> Result<usize, SweepError> {
        line.clear();
        r.read_line(line).map_err(io_err(partial))
    };
    // Provenance and header.
    for expected in [prov, header] {
        let n = read(&mut r, &mut line)?;
        if !line.ends_with('\n') {
            return Ok(None); // killed before the header was complete: start over
        }
        if line.trim_end_matches('\n') != expected {
            return Err(SweepError::Conflict {
                path: partial.to_path_buf(),
                reason: format!(
                    "is a partial run of another sweep definition or shard (its line {:?} differs from this sweep's {expected:?}); remove it or use --force to start over",
                    line.trim_end()
                ),
            });
        }
        offset += n as u64;
    }
    let mut keep = offset;
    let mut done = 0u64;
    let mut in_point = 0u64;
    loop {
        let n = read(&mut r, &mut line)?;
        if n == 0 || !line.ends_with('\n') {
            break;
        }
        let idx = line.split(',').next().and_then(|s| s.parse::<u64>().ok());
        if idx != Some(shard.point(done)) {
            return Err(SweepError::Conflict {
                path: partial.to_path_buf(),
                reason: format!(
                    "row {} has index {:?}, expected {}: the file is damaged; remove it or use --force",
                    done * rpp + in_point + 1,
                    idx,
                    shard.point(done)
                ),
            });
        }
        offset += n as u64;
        in_point += 1;
        if in_point == rpp {
            done += 1;
            in_point = 0;
            keep = offset;
        }
    }
    drop(r);
    file.set_len(keep).map_err(io_err(partial))?;
    file.seek(SeekFrom::Start(keep)).map_err(io_err(partial))?;
    Ok(Some(done))
}

/// The parsed first line of a runs file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Provenance {
    /// Sweep hash.
    pub hash: String,
    /// Points of the whole sweep.
    pub points: u64,
    /// Rows per point.
    pub rows_per_point: u64,
    /// Which shard the file holds.
    pub shard: Shard,
}

impl Provenance {
    /// Parses a provenance line as written by [`Sweep::provenance`].
    pub fn parse(line: &str) -> Option<Self> {
        let rest = line.strip_prefix(&format!("# wmr-sweep v{FORMAT_VERSION} "))?;
        let mut hash = None;
        let (mut points, mut rpp, mut shard) = (None, None, None);
        for kv in rest.split_whitespace() {
            let (k, v) = kv.split_once('=')?;
            match k {
                "hash" => hash = Some(v.to_string()),
                "points" => points = v.parse().ok(),
                "rows_per_point" => rpp = v.parse().ok(),
                "shard" => shard = Shard::parse(v).ok(),
                _ => return None,
            }
        }
        Some(Self { hash: hash?, points: points?, rows_per_point: rpp?, shard: shard? })
    }

    /// The line (without newline).
    pub fn line(&self) -> String {
        format!(
            "# wmr-sweep v{FORMAT_VERSION} hash={} points={} rows_per_point={} shard={}",
            self.hash, self.points, self.rows_per_point, self.shard
        )
    }
}

impl Sweep {
    /// The first line of every runs file of this sweep (without newline), e.g.
    /// `# wmr-sweep v1 hash=0123456789abcdef points=120 rows_per_point=6 shard=0/1`.
    pub fn provenance(&self, shard: Shard) -> String {
        format!(
            "# wmr-sweep v{FORMAT_VERSION} hash={} points={} rows_per_point={} shard={shard}",
            self.hash(),
            self.points,
            self.rows_per_point()
        )
    }

    /// The CSV header of the runs file (without newline):
    /// `index,replicate,seed,controller,<axis columns>,status,<metrics>,message`.
    pub fn header(&self) -> String {
        let mut h = String::from("index,replicate,seed,controller");
        for a in &self.axes {
            h.push(',');
            h.push_str(&csv_field(&a.column));
        }
        h.push_str(",status,");
        h.push_str(Metrics::CSV_HEADER);
        h.push_str(",message");
        h
    }

    /// The CSV lines of a point's rows (each ending with `\n`).
    pub fn format_point(&self, p: &PointResult) -> String {
        let mut params = String::new();
        for v in &p.params {
            params.push(',');
            params.push_str(&csv_field(&value_text(v)));
        }
        let mut s = String::new();
        for r in &p.rows {
            let _ = write!(s, "{},{},{},{}{params},{}", p.index, r.replicate, r.seed, csv_field(&r.controller), r.status.label());
            match &r.metrics {
                Some(m) => {
                    for (_, v) in m.fields() {
                        s.push(',');
                        if let Some(x) = v {
                            let _ = write!(s, "{x}");
                        }
                    }
                }
                None => s.push_str(&",".repeat(METRICS_COUNT)),
            }
            s.push(',');
            s.push_str(&csv_field(&r.message));
            s.push('\n');
        }
        s
    }
}

/// A parameter value as written in the runs file: numbers in shortest round-trip form, strings
/// as they are, anything else as inline TOML.
fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(x) => format!("{x}"),
        toml::Value::Integer(i) => format!("{i}"),
        toml::Value::String(s) => s.clone(),
        toml::Value::Boolean(b) => format!("{b}"),
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::split_csv_line;

    #[test]
    fn csv_fields_round_trip() {
        let fields = ["plain", "a,b", "say \"hi\"", "", "x\"", "[1, 2]"];
        let line: Vec<String> = fields.iter().map(|f| csv_field(f).into_owned()).collect();
        assert_eq!(split_csv_line(&line.join(",")), fields);
    }

    #[test]
    fn shards_partition_the_points() {
        let n = 10;
        let mut seen = vec![0; n as usize];
        for i in 0..3 {
            let s = Shard { index: i, count: 3 };
            for k in 0..s.len(n) {
                seen[s.point(k) as usize] += 1;
            }
        }
        assert!(seen.iter().all(|&c| c == 1));
        assert_eq!(Shard { index: 5, count: 8 }.len(3), 0);
        assert!(Shard::parse("3/3").is_err() && Shard::parse("1/0").is_err() && Shard::parse("x").is_err());
        assert_eq!(Shard::parse("2/4").unwrap(), Shard { index: 2, count: 4 });
    }
}
