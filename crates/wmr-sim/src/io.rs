//! Files in and out: the one module through which wmr reads user input and writes output.
//!
//! **Writing.** Every output file is written to a fresh temporary file in the destination
//! folder — created exclusively (`O_EXCL`) under an unpredictable name (`.NAME.XXXXXXXX.tmp`),
//! so a link planted at a predictable name is never followed — then flushed, synced to disk and
//! renamed over the final name ([`AtomicFile`], [`write_atomic`], [`write_new_atomic`]). A file
//! under its final name is therefore always whole; a failed write (disk full, a folder at the
//! destination) removes its temporary file. A symbolic link *at* an output path is refused, not
//! followed.
//!
//! **Folders.** Every command that writes a folder follows one rule (docs/output.md, "How files
//! are written"): wmr writes its marker [`OUTPUT_MARKER`] into every folder it makes; a folder
//! that holds it is wmr's own, which a later command may replace or write into, while a
//! non-empty folder without it is written into only with `--force` and never replaced, and a
//! symbolic link at the folder's name is refused. The folders of `wmr compare` and `wmr run` are
//! built aside and moved into place whole ([`StagedDir`]), without replacing what another
//! process put there meanwhile; those of `wmr sweep` are written into file by file
//! ([`OutDir::claim`]), since shards share them and a sweep resumes in them. A folder in use is
//! held under an advisory lock, so a second process gets a clear error instead of interleaving
//! files, and a command that fails before writing anything leaves no folder behind.
//!
//! **Names.** Names from scenario files become file names through [`sanitize`]; every output
//! path of one invocation is registered in an [`OutputNames`], which refuses two entries that
//! would land on the same file (after sanitising, and ignoring letter case, so the outcome is
//! the same on case-insensitive file systems).
//!
//! **Reading.** Inputs are opened with [`open_input`] / [`read_text`]: only regular files are
//! read (a FIFO, a device such as `/dev/zero`, or a folder is refused at once, and opening never
//! blocks), and every read is capped — [`MAX_TEXT_BYTES`] for TOML and JSON files,
//! [`MAX_CSV_BYTES`] and [`MAX_LINE_BYTES`] per line for CSV files — so a hostile or mistaken
//! input fails with a message instead of exhausting memory. Lengths found in the data are never
//! trusted for allocation.
//!
//! **Locks.** [`FileLock`] is an exclusive advisory lock (`flock`) on a lock file, for cache
//! entries that several processes may fill at once: the second waits, then finds the entry.
//!
//! Also here: the stable hash ([`fnv1a64`]) used for cache keys, sweep hashes and name suffixes,
//! and CSV field quoting ([`csv_field`], [`split_csv_line`]).

use std::borrow::Cow;
use std::collections::HashMap;
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufRead, BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};

// ---------------------------------------------------------------------------------------------
// Limits
// ---------------------------------------------------------------------------------------------

/// Largest TOML or JSON input accepted (scenario, sweep, tune, training settings, weight files):
/// 64 MiB.
pub const MAX_TEXT_BYTES: u64 = 64 << 20;

/// Largest CSV input accepted (reference poses, open-loop commands, training logs): 4 GiB —
/// twice the largest log `wmr run` writes without `--allow-large-logs`.
pub const MAX_CSV_BYTES: u64 = 4 << 30;

/// Longest line accepted in a CSV input: 1 MiB.
pub const MAX_LINE_BYTES: u64 = 1 << 20;

/// Longest sanitised name kept in a file name, characters (a hash suffix is added when a name
/// is cut or changed; see [`sanitize`]).
pub const MAX_STEM_CHARS: usize = 64;

// ---------------------------------------------------------------------------------------------
// Hashing, names, CSV fields
// ---------------------------------------------------------------------------------------------

/// 64-bit FNV-1a: a stable hash (unlike `std`'s, which may change between releases), for cache
/// keys, sweep hashes and file-name suffixes. Not cryptographic.
///
/// ```
/// assert_eq!(wmr_sim::io::fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
/// assert_eq!(wmr_sim::io::fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
/// ```
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325_u64, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3))
}

/// Turns a user-given name into a safe file-name stem made of `[A-Za-z0-9_-]` only, so a name
/// read from a scenario file can neither leave the output folder nor clash with another name:
///
/// - every other character (path separators, dots, spaces, markup, non-ASCII) becomes `_`, a
///   leading `-` becomes `_` (no name reads as a command-line option), an empty name becomes
///   `unnamed`, and names are cut at [`MAX_STEM_CHARS`] characters;
/// - when any of that changed the name, `-` and 8 hex digits of the original's [`fnv1a64`] are
///   appended, so names that differ only in replaced or cut characters (`"ctl.a"`, `"ctl_a"`)
///   still get different stems.
///
/// ```
/// use wmr_sim::io::sanitize;
/// assert_eq!(sanitize("computed_torque"), "computed_torque");
/// assert_ne!(sanitize("ctl.a"), sanitize("ctl_a"));
/// let s = sanitize("../../etc/passwd");
/// assert!(s.starts_with("______etc_passwd-") && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-'));
/// ```
pub fn sanitize(name: &str) -> String {
    let mut out: String =
        name.chars().take(MAX_STEM_CHARS).map(|c| if c.is_ascii_alphanumeric() || c == '_' || c == '-' { c } else { '_' }).collect();
    if out.starts_with('-') {
        out.replace_range(0..1, "_");
    }
    if out.is_empty() {
        out.push_str("unnamed");
    }
    if out != name {
        let h = fnv1a64(name.as_bytes());
        out.push_str(&format!("-{:08x}", (h ^ (h >> 32)) as u32));
    }
    out
}

/// A CSV field, quoted (RFC 4180) if it holds a comma, a quote or a line break.
///
/// ```
/// use wmr_sim::io::csv_field;
/// assert_eq!(csv_field("nn"), "nn");
/// assert_eq!(csv_field("a,\"b\""), "\"a,\"\"b\"\"\"");
/// ```
pub fn csv_field(s: &str) -> Cow<'_, str> {
    if s.contains([',', '"', '\n', '\r']) {
        Cow::Owned(format!("\"{}\"", s.replace('"', "\"\"")))
    } else {
        Cow::Borrowed(s)
    }
}

/// Splits one CSV line (no line break) into fields, undoing [`csv_field`]'s quoting.
///
/// ```
/// use wmr_sim::io::{csv_field, split_csv_line};
/// let line = format!("{},{}", csv_field("a,b"), csv_field("c"));
/// assert_eq!(split_csv_line(&line), ["a,b", "c"]);
/// ```
pub fn split_csv_line(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            (true, '"') => quoted = false,
            (false, '"') if cur.is_empty() => quoted = true,
            (false, ',') => out.push(std::mem::take(&mut cur)),
            (_, c) => cur.push(c),
        }
    }
    out.push(cur);
    out
}

/// Two entries of one invocation whose output files would be the same file.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{file} would be written for both {first} and {second}")]
pub struct NameCollision {
    /// The file name (as the second entry would have written it).
    pub file: String,
    /// The entry that claimed it first.
    pub first: String,
    /// The entry that claimed it again.
    pub second: String,
}

/// The output files of one invocation: every path is claimed before anything is written, and a
/// second claim of the same path is refused. Paths compare without regard to ASCII letter case,
/// so what is refused does not depend on the file system.
///
/// ```
/// use wmr_sim::io::OutputNames;
/// let mut names = OutputNames::default();
/// names.claim("runs/a_b_c.csv", "scenario `a`, controller `b_c`").unwrap();
/// let e = names.claim("runs/a_b_c.csv", "scenario `a_b`, controller `c`").unwrap_err();
/// assert_eq!(e.first, "scenario `a`, controller `b_c`");
/// assert!(names.claim("runs/A_B_C.csv", "scenario `A`, controller `B_C`").is_err());
/// ```
#[derive(Clone, Debug, Default)]
pub struct OutputNames {
    taken: HashMap<String, String>,
}

impl OutputNames {
    /// Claims `file` (a path relative to the output folder) for `owner` (how messages name the
    /// entry that writes it).
    pub fn claim(&mut self, file: &str, owner: impl Into<String>) -> Result<(), NameCollision> {
        let owner = owner.into();
        match self.taken.entry(file.to_ascii_lowercase()) {
            std::collections::hash_map::Entry::Occupied(e) => {
                Err(NameCollision { file: file.to_string(), first: e.get().clone(), second: owner })
            }
            std::collections::hash_map::Entry::Vacant(e) => {
                e.insert(owner);
                Ok(())
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Writing
// ---------------------------------------------------------------------------------------------

fn error(kind: io::ErrorKind, msg: impl Into<String>) -> io::Error {
    io::Error::new(kind, msg.into())
}

/// Refuses an output path that is a symbolic link (dangling or not) or a folder; an absent
/// path or a regular file passes.
pub fn check_destination(dest: &Path) -> io::Result<()> {
    match fs::symlink_metadata(dest) {
        Ok(m) if m.file_type().is_symlink() => {
            Err(error(io::ErrorKind::InvalidInput, "is a symbolic link; wmr does not write through links (remove it)"))
        }
        Ok(m) if m.is_dir() => Err(error(io::ErrorKind::InvalidInput, "is a folder, expected a file name")),
        Ok(_) => Ok(()),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(e),
    }
}

/// The folder that holds `p`: its parent, or `.` for a bare name (and for a root).
fn parent_dir(p: &Path) -> &Path {
    p.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."))
}

/// Syncs a folder so that a rename inside it is durable (best effort: not every platform can).
fn sync_dir(dir: &Path) {
    let dir = if dir.as_os_str().is_empty() { Path::new(".") } else { dir };
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

/// A file being written: lives under a fresh temporary name in its destination folder until
/// [`AtomicFile::commit`] (or [`AtomicFile::commit_new`]) renames it into place. Dropped
/// without a commit — an error, a panic — it removes its temporary file.
pub struct AtomicFile {
    dest: PathBuf,
    writer: BufWriter<tempfile::NamedTempFile>,
}

impl AtomicFile {
    /// Starts writing `dest`: refuses a `dest` that is a symbolic link or a folder, and creates
    /// `.NAME.XXXXXXXX.tmp` exclusively in `dest`'s folder (which must exist).
    pub fn create(dest: &Path) -> io::Result<Self> {
        check_destination(dest)?;
        let name = dest.file_name().ok_or_else(|| error(io::ErrorKind::InvalidInput, "names no file"))?;
        let dir = parent_dir(dest);
        let prefix = format!(".{}.", name.to_string_lossy());
        let mut b = tempfile::Builder::new();
        b.prefix(&prefix).suffix(".tmp");
        // The permissions of an ordinary new file (0666 less the umask), not tempfile's 0600.
        #[cfg(unix)]
        b.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
        let tmp = b.tempfile_in(dir)?;
        Ok(Self { dest: dest.to_path_buf(), writer: BufWriter::with_capacity(1 << 16, tmp) })
    }

    /// The writer (buffered).
    pub fn writer(&mut self) -> &mut BufWriter<tempfile::NamedTempFile> {
        &mut self.writer
    }

    /// The final path.
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    fn finish(self) -> io::Result<(tempfile::NamedTempFile, PathBuf)> {
        let tmp = self.writer.into_inner().map_err(io::IntoInnerError::into_error)?;
        tmp.as_file().sync_all()?;
        check_destination(&self.dest)?;
        Ok((tmp, self.dest))
    }

    /// Flushes, syncs and renames the file into place, replacing a file already there.
    pub fn commit(self) -> io::Result<PathBuf> {
        let (tmp, dest) = self.finish()?;
        tmp.persist(&dest).map_err(|e| e.error)?;
        sync_dir(parent_dir(&dest));
        Ok(dest)
    }

    /// Like [`AtomicFile::commit`], but fails with [`io::ErrorKind::AlreadyExists`] if a file
    /// appeared at the destination meanwhile (another process wrote it): nothing is replaced.
    pub fn commit_new(self) -> io::Result<PathBuf> {
        let (tmp, dest) = self.finish()?;
        tmp.persist_noclobber(&dest).map_err(|e| {
            if e.error.kind() == io::ErrorKind::AlreadyExists {
                error(io::ErrorKind::AlreadyExists, "was created by another process while this one ran; nothing was replaced")
            } else {
                e.error
            }
        })?;
        sync_dir(parent_dir(&dest));
        Ok(dest)
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.writer.write(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.writer.flush()
    }
}

/// Writes a whole file atomically ([`AtomicFile::commit`]): replaces an existing file.
pub fn write_atomic(dest: &Path, bytes: &[u8]) -> io::Result<()> {
    let mut f = AtomicFile::create(dest)?;
    f.write_all(bytes)?;
    f.commit().map(|_| ())
}

/// Writes a whole file atomically, refusing to replace one ([`AtomicFile::commit_new`]): for
/// outputs that exist only with `--force`.
pub fn write_new_atomic(dest: &Path, bytes: &[u8]) -> io::Result<()> {
    let mut f = AtomicFile::create(dest)?;
    f.write_all(bytes)?;
    f.commit_new().map(|_| ())
}

/// Why an output folder cannot be used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OutputError {
    /// The folder holds an earlier output of wmr, and `--force` was not given.
    #[error("{}: holds an earlier output of wmr; use --force to replace it (or choose another folder)", .0.display())]
    Earlier(PathBuf),
    /// The folder is not empty and wmr did not make it (no marker), so it is not replaced.
    #[error("{}: output folder exists, is not empty and was not written by wmr (no {OUTPUT_MARKER} file): not replaced; choose another folder, or use --force to write into it", .0.display())]
    Foreign(PathBuf),
    /// An output file exists, and `--force` was not given.
    #[error("{}: exists; use --force to overwrite it", .0.display())]
    FileExists(PathBuf),
    /// Another process holds the folder's lock.
    #[error("{}: output folder is in use by another wmr process; wait for it to finish or choose another folder", .0.display())]
    Busy(PathBuf),
    /// While this command ran, another process put a folder at the output's name (another wmr
    /// command that finished first, or replaced the earlier output this one was to replace):
    /// it is not replaced, and this command's complete output was moved to `kept` instead.
    #[error("{}: another process wrote this folder while this command ran, so it was not replaced (--force replaces an output of wmr); this command's output is complete and was kept at {}", dest.display(), kept.display())]
    Raced {
        /// The output folder that was not replaced.
        dest: PathBuf,
        /// Where this command's output is.
        kept: PathBuf,
    },
    /// An I/O error.
    #[error("{}: {source}", path.display())]
    Io {
        /// The path.
        path: PathBuf,
        /// The error.
        source: io::Error,
    },
}

/// Checks, before any work, that one output file can be written at `path`: not a symbolic
/// link or a folder ([`check_destination`]), absent unless `force`, and in an existing folder.
/// Creates nothing. (Without `force`, write it with [`write_new_atomic`], so a file another
/// process writes meanwhile is not replaced either.)
pub fn check_output_file(path: &Path, force: bool) -> Result<(), OutputError> {
    check_destination(path).map_err(|source| OutputError::Io { path: path.to_path_buf(), source })?;
    if path.exists() && !force {
        return Err(OutputError::FileExists(path.to_path_buf()));
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty() && !d.is_dir()) {
        let source = error(io::ErrorKind::NotFound, "the output file's folder does not exist");
        return Err(OutputError::Io { path: dir.to_path_buf(), source });
    }
    Ok(())
}

/// The marker file wmr writes at the top of an output folder it made: a folder that holds it
/// is wmr's own output, which a later run may replace whole ([`StagedDir`]) or write into
/// ([`OutDir::claim`]).
pub const OUTPUT_MARKER: &str = ".wmr-output";

/// The first line of [`OUTPUT_MARKER`]'s text, by which the marker is recognised.
const MARKER_HEAD: &str = "wmr output folder";

/// Whether `dir` is an output folder wmr made: it holds a regular file [`OUTPUT_MARKER`]
/// (not a link) whose text starts with wmr's marker line.
pub fn is_wmr_output(dir: &Path) -> bool {
    let marker = dir.join(OUTPUT_MARKER);
    fs::symlink_metadata(&marker).is_ok_and(|m| m.is_file()) && read_text(&marker).is_ok_and(|t| t.starts_with(MARKER_HEAD))
}

/// Writes wmr's marker, naming `command`, into `dir`; one written meanwhile by another process
/// (a shard of the same sweep) is kept.
fn write_marker(dir: &Path, command: &str) -> Result<(), OutputError> {
    let text = format!(
        "{MARKER_HEAD}: written by `{command}` (wmr {}).\nA later run of wmr may replace this folder whole; delete this file to keep it from doing so.\n",
        env!("CARGO_PKG_VERSION")
    );
    match write_new_atomic(&dir.join(OUTPUT_MARKER), text.as_bytes()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == io::ErrorKind::AlreadyExists && is_wmr_output(dir) => Ok(()),
        Err(source) => Err(OutputError::Io { path: dir.to_path_buf(), source }),
    }
}

/// What is at an output folder's name, for the one rule of every command that writes a folder
/// (docs/output.md, "How files are written").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Found {
    /// Nothing, or an empty folder.
    Nothing,
    /// A folder that holds wmr's marker ([`is_wmr_output`]).
    Own,
    /// A non-empty folder without wmr's marker.
    Foreign,
}

/// Classifies what is at `dir`; a symbolic link (to a folder or not) or a file there is an
/// error. With `ignore_temporaries`, a folder that holds only hidden temporary files
/// (`.NAME.XXXXXX.tmp`, e.g. the marker another shard is writing this instant) counts as empty.
fn found(dir: &Path, ignore_temporaries: bool) -> Result<Found, OutputError> {
    let io_err = |source| OutputError::Io { path: dir.to_path_buf(), source };
    match fs::symlink_metadata(dir) {
        Ok(m) if m.file_type().is_symlink() => {
            Err(io_err(error(io::ErrorKind::InvalidInput, "is a symbolic link; wmr does not write through links (remove it)")))
        }
        Ok(m) if !m.is_dir() => Err(io_err(error(io::ErrorKind::InvalidInput, "exists and is not a folder"))),
        Ok(_) => {
            let temporary = |e: &fs::DirEntry| {
                let n = e.file_name();
                let n = n.to_string_lossy();
                n.starts_with('.') && n.ends_with(".tmp")
            };
            let mut occupied = false;
            for e in fs::read_dir(dir).map_err(io_err)? {
                if !(ignore_temporaries && temporary(&e.map_err(io_err)?)) {
                    occupied = true;
                    break;
                }
            }
            Ok(if !occupied {
                Found::Nothing
            } else if is_wmr_output(dir) {
                Found::Own
            } else {
                Found::Foreign
            })
        }
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(Found::Nothing),
        Err(e) => Err(io_err(e)),
    }
}

/// An output folder that a command writes into file by file (`wmr sweep`, `wmr sweep merge`,
/// `wmr sweep --point`), claimed under the rule of docs/output.md: created (with its parents)
/// when absent, and — if the command ends without [`OutDir::keep`] — the folders it created are
/// removed again when they are still empty, so a command refused after this point leaves
/// nothing behind. Locked only when asked ([`OutDir::lock`]): the shards of one sweep share a
/// folder and lock their runs files instead.
#[derive(Debug)]
pub struct OutDir {
    path: PathBuf,
    created: Vec<PathBuf>,
    keep: bool,
    _lock: Option<File>,
}

impl OutDir {
    /// Claims `dir` for `command` (e.g. `"wmr sweep"`): absent or empty, it is created and gets
    /// wmr's marker [`OUTPUT_MARKER`]; holding the marker (an output of wmr: the same sweep
    /// resumed, another shard of it), it is written into; a non-empty folder wmr did not make is
    /// refused ([`OutputError::Foreign`]) unless `force`, which writes into it as it is (no
    /// marker is added); a symbolic link or a file at the name is refused, with or without
    /// `force`. Files are written one by one, each atomically.
    pub fn claim(dir: &Path, force: bool, command: &str) -> Result<Self, OutputError> {
        let before = found(dir, true)?;
        if before == Found::Foreign && !force {
            return Err(OutputError::Foreign(dir.to_path_buf()));
        }
        let mut out = Self { path: dir.to_path_buf(), created: Vec::new(), keep: false, _lock: None };
        out.create_all(dir)?;
        // Checked again after creating: a link or a file may have been put there meanwhile.
        if found(dir, true)? == Found::Nothing {
            write_marker(dir, command)?;
        }
        Ok(out)
    }

    /// Takes the folder's exclusive lock for the rest of the command:
    /// [`OutputError::Busy`] if another process holds it.
    pub fn lock(&mut self) -> Result<(), OutputError> {
        self._lock = lock_dir(&self.path)?;
        Ok(())
    }

    /// Creates `dir` and its missing parents, remembering which were created (outermost first).
    fn create_all(&mut self, dir: &Path) -> Result<(), OutputError> {
        let mut missing = Vec::new();
        let mut p = Some(dir);
        while let Some(d) = p.filter(|d| !d.as_os_str().is_empty()) {
            match fs::symlink_metadata(d) {
                Ok(_) => break,
                Err(e) if e.kind() == io::ErrorKind::NotFound => missing.push(d.to_path_buf()),
                Err(source) => return Err(OutputError::Io { path: d.to_path_buf(), source }),
            }
            p = d.parent();
        }
        for d in missing.into_iter().rev() {
            match fs::create_dir(&d) {
                Ok(()) => self.created.push(d),
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists && d.is_dir() => {}
                Err(source) => return Err(OutputError::Io { path: d, source }),
            }
        }
        Ok(())
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Creates (if absent) and returns the sub-folder `name`.
    pub fn subdir(&mut self, name: &str) -> Result<PathBuf, OutputError> {
        let d = self.path.join(name);
        self.create_all(&d)?;
        Ok(d)
    }

    /// Keeps the folders even if they are empty (the command succeeded).
    pub fn keep(mut self) {
        self.keep = true;
    }
}

impl Drop for OutDir {
    fn drop(&mut self) {
        if !self.keep {
            // Only a folder left empty is removed; the marker this command wrote counts as empty.
            for d in self.created.iter().rev() {
                let only_marker = fs::read_dir(d).is_ok_and(|es| {
                    let names: Vec<_> = es.flatten().map(|e| e.file_name()).collect();
                    names.len() == 1 && names[0] == OUTPUT_MARKER
                });
                if only_marker {
                    let _ = fs::remove_file(d.join(OUTPUT_MARKER));
                }
                let _ = fs::remove_dir(d); // only succeeds on an empty folder
            }
        }
    }
}

/// What [`StagedDir`] does with an existing output folder.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Existing {
    /// Refuse any non-empty folder (the user named it and did not give `--force`).
    Refuse,
    /// Replace a folder that holds wmr's marker; refuse any other non-empty folder (the default
    /// output folder, which running the same command again must be able to replace).
    ReplaceOwn,
    /// Replace a folder that holds wmr's marker; write into any other folder (`--force`).
    Force,
}

/// How a [`StagedDir`] lands in place.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Landing {
    /// Renamed to the final name, which is absent or an empty folder.
    New,
    /// Exchanged with the earlier wmr output at the final name, which is then removed.
    Replace,
    /// No staging: files are written straight into an existing folder (`Existing::Force` on a
    /// folder wmr did not make).
    InPlace,
}

/// The suffix of the name under which the two-rename replacement keeps the earlier output
/// between its renames (`.NAME.wmr-new-XXXXXX-old`; [`StagedDir::recover`] looks for it).
const ASIDE_SUFFIX: &str = "-old";

/// A folder's identity (device, inode), to tell whether the folder at a name is still the one
/// seen earlier; `None` where the platform does not say.
fn identity(p: &Path) -> Option<(u64, u64)> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        fs::symlink_metadata(p).ok().map(|m| (m.dev(), m.ino()))
    }
    #[cfg(not(unix))]
    {
        let _ = p;
        None
    }
}

/// An earlier output that [`StagedDir::recover`] put back at its name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Recovered {
    /// The folder restored to the output's name (`.NAME.wmr-new-XXXXXX-old`).
    pub from: PathBuf,
    /// The new output that was being moved into place when the process stopped, complete,
    /// still under its hidden staging name (`.NAME.wmr-new-XXXXXX`), if it is there.
    pub unfinished: Option<PathBuf>,
}

/// An output folder built aside and moved into place whole: the files of a command go into a
/// fresh hidden sibling (`.NAME.wmr-new-XXXXXX`, same parent, so the move is a rename), which
/// [`StagedDir::commit`] renames to the final name — or, when the final name holds an earlier
/// output of wmr ([`is_wmr_output`]), exchanges with it atomically (`renameat2` with
/// `RENAME_EXCHANGE` on Linux; elsewhere, or where the file system cannot exchange, two renames
/// with the old folder restored if the second fails, and recovered by the next command if the
/// process stops between them: [`StagedDir::recover`]) and then removes the old one. So the
/// final name holds either the complete earlier output or the complete new one, never a mix,
/// and a command that fails or is refused after [`StagedDir::prepare`] leaves nothing (the
/// staging folder is removed on drop, and so are parents it created). A folder that wmr did not
/// make is never replaced: refused unless [`Existing::Force`], which writes into it in place
/// (files are still written atomically one by one).
///
/// **Concurrent commands.** A folder already at the name when the command starts is locked
/// until it ends, so a second command on it is refused at its start ([`OutputError::Busy`]).
/// Without `Existing::Force`, the commit replaces only what the command saw at its start: if
/// another process put a folder at the name meanwhile (it was absent, and another command
/// finished into it first; or the earlier output was replaced by another command), it is not
/// replaced, and this command's output is moved to the first free name `NAME-2`, `NAME-3`, …
/// ([`OutputError::Raced`]), so that neither study is lost.
///
/// The marker [`OUTPUT_MARKER`] is written into the new folder first; it names the command.
#[derive(Debug)]
pub struct StagedDir {
    dest: PathBuf,
    work: PathBuf,
    landing: Landing,
    existing: Existing,
    /// The identity of the earlier output when the command started (`Landing::Replace`).
    seen: Option<(u64, u64)>,
    committed: bool,
    parents: Option<OutDir>,
    _lock: Option<File>,
    /// Try the atomic exchange first (false only in tests of the two-rename fallback).
    atomic: bool,
    /// Stop between the two renames of the fallback, as a killed process would (tests only).
    #[cfg(test)]
    halt_between_renames: bool,
}

impl StagedDir {
    /// Checks that `dir` may receive the output under `existing`, creating nothing: the same
    /// errors as [`StagedDir::prepare`], for commands that check everything before any work.
    /// An earlier output that an interrupted replacement left aside is restored first
    /// ([`StagedDir::recover`]).
    pub fn check(dir: &Path, existing: Existing) -> Result<(), OutputError> {
        Self::landing(dir, existing).map(|_| ())
    }

    fn landing(dir: &Path, existing: Existing) -> Result<Landing, OutputError> {
        Self::recover(dir)?;
        match found(dir, false)? {
            Found::Nothing => Ok(Landing::New),
            Found::Own if existing == Existing::Refuse => Err(OutputError::Earlier(dir.to_path_buf())),
            Found::Own => Ok(Landing::Replace),
            Found::Foreign if existing == Existing::Force => Ok(Landing::InPlace),
            Found::Foreign => Err(OutputError::Foreign(dir.to_path_buf())),
        }
    }

    /// Restores an earlier output that a stopped replacement left aside. Where two folders
    /// cannot be exchanged atomically, the commit moves the earlier output to
    /// `.NAME.wmr-new-XXXXXX-old` before it moves the new one in: a process killed between the
    /// two renames leaves no folder at `NAME`. When `NAME` is absent and such a folder (holding
    /// wmr's marker) is beside it, it is renamed back to `NAME` (the most recently modified, if
    /// there are several) and returned; the new output stays under its hidden staging name.
    /// [`StagedDir::check`] and [`StagedDir::prepare`] call this first; a command calls it
    /// itself to tell the user.
    pub fn recover(dir: &Path) -> Result<Option<Recovered>, OutputError> {
        let io_err = |path: &Path, source| OutputError::Io { path: path.to_path_buf(), source };
        match fs::symlink_metadata(dir) {
            Err(e) if e.kind() == io::ErrorKind::NotFound => {}
            _ => return Ok(None),
        }
        let Some(name) = dir.file_name() else { return Ok(None) };
        let parent = parent_dir(dir);
        let prefix = format!(".{}.wmr-new-", name.to_string_lossy());
        let entries = match fs::read_dir(parent) {
            Ok(e) => e,
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(None),
            Err(source) => return Err(io_err(parent, source)),
        };
        let newest = entries
            .flatten()
            .filter(|e| {
                let n = e.file_name();
                let n = n.to_string_lossy();
                n.starts_with(&prefix) && n.ends_with(ASIDE_SUFFIX) && e.file_type().is_ok_and(|t| t.is_dir()) && is_wmr_output(&e.path())
            })
            .filter_map(|e| Some((e.metadata().ok()?.modified().ok()?, e.path())))
            .max();
        let Some((_, from)) = newest else { return Ok(None) };
        match fs::rename(&from, dir) {
            Ok(()) => {}
            // Another process restored it first.
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(None),
            Err(source) => return Err(io_err(dir, source)),
        }
        sync_dir(parent);
        let staged = from.to_string_lossy().strip_suffix(ASIDE_SUFFIX).map(PathBuf::from);
        Ok(Some(Recovered { from, unfinished: staged.filter(|p| p.is_dir()) }))
    }

    /// Checks `dir` ([`StagedDir::check`]), creates its missing parents and the staging folder
    /// with the marker for `command` (e.g. `"wmr compare"`), locks a folder already at `dir`,
    /// and returns the folder to write into ([`StagedDir::path`]).
    pub fn prepare(dir: &Path, existing: Existing, command: &str) -> Result<Self, OutputError> {
        let landing = Self::landing(dir, existing)?;
        // What is there already (an empty folder, the earlier output, a folder written in
        // place) is locked: a second command on it is refused at its start, not at its end.
        let lock = if fs::symlink_metadata(dir).is_ok() { lock_dir(dir)? } else { None };
        let seen = if landing == Landing::Replace { identity(dir) } else { None };
        let staged = |work: PathBuf, parents: Option<OutDir>, lock: Option<File>| Self {
            dest: dir.to_path_buf(),
            work,
            landing,
            existing,
            seen,
            committed: false,
            parents,
            _lock: lock,
            atomic: true,
            #[cfg(test)]
            halt_between_renames: false,
        };
        if landing == Landing::InPlace {
            return Ok(staged(dir.to_path_buf(), None, lock));
        }
        let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).ok_or_else(|| OutputError::Io {
            path: dir.to_path_buf(),
            source: error(io::ErrorKind::InvalidInput, "expected a folder name (not `.`, `..` or a root)"),
        })?;
        let parent = parent_dir(dir);
        let mut parents = OutDir { path: parent.to_path_buf(), created: Vec::new(), keep: false, _lock: None };
        parents.create_all(parent)?;
        let work = tempfile::Builder::new()
            .prefix(&format!(".{name}.wmr-new-"))
            .tempdir_in(parent)
            .map_err(|source| OutputError::Io { path: parent.to_path_buf(), source })?
            .keep();
        // From here on, dropping it removes the staging folder (and only that).
        let staged = staged(work, Some(parents), lock);
        write_marker(&staged.work, command)?;
        Ok(staged)
    }

    /// The folder to write into now (the staging folder, or the final one when in place).
    pub fn path(&self) -> &Path {
        &self.work
    }

    /// The final folder.
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// Creates (if absent) and returns the sub-folder `name` of [`StagedDir::path`].
    pub fn subdir(&self, name: &str) -> Result<PathBuf, OutputError> {
        let d = self.work.join(name);
        match fs::create_dir(&d) {
            Ok(()) => Ok(d),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists && d.is_dir() => Ok(d),
            Err(source) => Err(OutputError::Io { path: d, source }),
        }
    }

    /// Moves the output into place (see the type's docs). On error the final name holds what
    /// it held before, and this command's output is either kept under another name
    /// ([`OutputError::Raced`]) or removed.
    pub fn commit(mut self) -> Result<(), OutputError> {
        match self.landing {
            Landing::InPlace => {}
            // A rename succeeds onto an absent name or an empty folder, and fails onto anything else.
            Landing::New => {
                if let Err(source) = fs::rename(&self.work, &self.dest) {
                    match found(&self.dest, false) {
                        Ok(Found::Own) if self.existing == Existing::Force => self.replace()?,
                        Ok(Found::Own | Found::Foreign) => return Err(self.keep_aside()),
                        _ => return Err(OutputError::Io { path: self.dest.clone(), source }),
                    }
                }
            }
            Landing::Replace => self.replace()?,
        }
        self.committed = true;
        if let Some(p) = self.parents.take() {
            p.keep();
        }
        sync_dir(parent_dir(&self.dest));
        Ok(())
    }

    /// Whether the earlier output, now at `at` after the first move, is the one this command
    /// saw at its start (any output of wmr, with `--force`).
    fn is_the_one_seen(&self, at: &Path) -> bool {
        self.existing == Existing::Force || identity(at) == self.seen
    }

    /// Swaps the staging folder with the earlier output at the final name, then removes the
    /// earlier output (now under the staging name) — unless it is not the output this command
    /// saw at its start: then it is put back, and this command's output kept aside.
    fn replace(&mut self) -> Result<(), OutputError> {
        if !is_wmr_output(&self.dest) {
            return Err(self.keep_aside());
        }
        if self.atomic && exchange_paths(&self.work, &self.dest) {
            if !self.is_the_one_seen(&self.work) {
                if exchange_paths(&self.work, &self.dest) {
                    return Err(self.keep_aside());
                }
                // Cannot swap back: this output stays in place; the other one must not be lost.
                let other = self.work.clone();
                self.committed = true;
                return Err(OutputError::Raced { dest: other, kept: self.dest.clone() });
            }
            let _ = fs::remove_dir_all(&self.work);
            return Ok(());
        }
        // Two renames: the earlier output aside, the new one in (the old one back on failure).
        // `.NAME.wmr-new-XXXXXX-old`: unique, as the staging name is; `recover` finds it.
        let mut aside = self.work.clone().into_os_string();
        aside.push(ASIDE_SUFFIX);
        let aside = PathBuf::from(aside);
        fs::rename(&self.dest, &aside).map_err(|source| OutputError::Io { path: self.dest.clone(), source })?;
        #[cfg(test)]
        if self.halt_between_renames {
            self.committed = true;
            return Ok(());
        }
        if !self.is_the_one_seen(&aside) {
            return match fs::rename(&aside, &self.dest) {
                Ok(()) => Err(self.keep_aside()),
                Err(source) => Err(OutputError::Io { path: aside, source }),
            };
        }
        if let Err(source) = fs::rename(&self.work, &self.dest) {
            let _ = fs::rename(&aside, &self.dest);
            return Err(OutputError::Io { path: self.dest.clone(), source });
        }
        let _ = fs::remove_dir_all(&aside);
        Ok(())
    }

    /// Moves this command's (complete) output to the first free name `NAME-2`, `NAME-3`, … beside
    /// the final one, and says so; where none can be had, it stays under its staging name.
    fn keep_aside(&mut self) -> OutputError {
        self.committed = true;
        let parent = parent_dir(&self.dest);
        let name = self.dest.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        for n in 2..1000 {
            let kept = parent.join(format!("{name}-{n}"));
            if fs::symlink_metadata(&kept).is_ok() {
                continue;
            }
            if fs::rename(&self.work, &kept).is_ok() {
                sync_dir(parent);
                return OutputError::Raced { dest: self.dest.clone(), kept };
            }
        }
        OutputError::Raced { dest: self.dest.clone(), kept: self.work.clone() }
    }
}

impl Drop for StagedDir {
    fn drop(&mut self) {
        if !self.committed && self.landing != Landing::InPlace {
            let _ = fs::remove_dir_all(&self.work);
        }
    }
}

/// Exchanges two paths atomically; false where the platform or file system cannot.
#[cfg(any(target_os = "linux", target_os = "android"))]
fn exchange_paths(a: &Path, b: &Path) -> bool {
    use rustix::fs::{renameat_with, RenameFlags, CWD};
    renameat_with(CWD, a, CWD, b, RenameFlags::EXCHANGE).is_ok()
}

/// Exchanges two paths atomically; false where the platform or file system cannot.
#[cfg(not(any(target_os = "linux", target_os = "android")))]
fn exchange_paths(_a: &Path, _b: &Path) -> bool {
    false
}

#[cfg(unix)]
fn lock_dir(dir: &Path) -> Result<Option<File>, OutputError> {
    let f = File::open(dir).map_err(|source| OutputError::Io { path: dir.to_path_buf(), source })?;
    match f.try_lock() {
        Ok(()) => Ok(Some(f)),
        Err(fs::TryLockError::WouldBlock) => Err(OutputError::Busy(dir.to_path_buf())),
        Err(fs::TryLockError::Error(source)) if source.kind() == io::ErrorKind::Unsupported => Ok(None),
        Err(fs::TryLockError::Error(source)) => Err(OutputError::Io { path: dir.to_path_buf(), source }),
    }
}

/// Folders cannot be opened as files here: output folders are not locked on this platform.
#[cfg(not(unix))]
fn lock_dir(_dir: &Path) -> Result<Option<File>, OutputError> {
    Ok(None)
}

/// Opens an existing file for reading and writing without following a symbolic link at `path`
/// (a link is an error), for files that are appended to in place (a sweep's partial file).
pub fn open_existing_rw(path: &Path) -> io::Result<File> {
    check_destination(path)?;
    let mut o = OpenOptions::new();
    o.read(true).write(true);
    no_follow(&mut o);
    let f = o.open(path)?;
    if !f.metadata()?.is_file() {
        return Err(error(io::ErrorKind::InvalidInput, "is not a regular file"));
    }
    Ok(f)
}

/// Creates a new file for writing; fails if anything (a file or a link, dangling or not) is
/// already at `path`.
pub fn create_new(path: &Path) -> io::Result<File> {
    OpenOptions::new().write(true).create_new(true).open(path)
}

#[cfg(unix)]
fn no_follow(o: &mut OpenOptions) {
    use std::os::unix::fs::OpenOptionsExt;
    o.custom_flags(libc::O_NOFOLLOW);
}

#[cfg(not(unix))]
fn no_follow(_o: &mut OpenOptions) {}

// ---------------------------------------------------------------------------------------------
// Locks
// ---------------------------------------------------------------------------------------------

/// An exclusive advisory lock on a lock file, held until dropped. The lock file is created if
/// absent (never through a link) and left in place.
#[derive(Debug)]
pub struct FileLock {
    _file: File,
}

impl FileLock {
    /// Takes the lock on `path`, waiting for another holder to release it; `on_wait` is called
    /// once, before waiting, when the lock is held elsewhere.
    pub fn acquire(path: &Path, on_wait: impl FnOnce()) -> io::Result<Self> {
        let mut o = OpenOptions::new();
        o.read(true).write(true).create(true).truncate(false);
        no_follow(&mut o);
        let f = o.open(path)?;
        match f.try_lock() {
            Ok(()) => {}
            Err(fs::TryLockError::WouldBlock) => {
                on_wait();
                f.lock()?;
            }
            Err(fs::TryLockError::Error(e)) if e.kind() == io::ErrorKind::Unsupported => {}
            Err(fs::TryLockError::Error(e)) => return Err(e),
        }
        Ok(Self { _file: f })
    }

    /// Takes an exclusive lock on an open `file` itself, held until the file is closed: `false`
    /// if another process (or another open of the same file) holds it.
    pub fn try_on(file: &File) -> io::Result<bool> {
        match file.try_lock() {
            Ok(()) => Ok(true),
            Err(fs::TryLockError::WouldBlock) => Ok(false),
            Err(fs::TryLockError::Error(e)) if e.kind() == io::ErrorKind::Unsupported => Ok(true),
            Err(fs::TryLockError::Error(e)) => Err(e),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Reading
// ---------------------------------------------------------------------------------------------

/// What kind of non-regular file `m` is, in words.
fn describe(m: &fs::Metadata) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        let t = m.file_type();
        if t.is_fifo() {
            return "a named pipe (FIFO)";
        }
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if m.is_dir() {
        "a folder"
    } else {
        "not a regular file"
    }
}

/// Opens a regular file for reading without blocking on a FIFO, and checks what it opened.
fn open_regular(path: &Path) -> io::Result<File> {
    let mut o = OpenOptions::new();
    o.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        o.custom_flags(libc::O_NONBLOCK);
    }
    let f = o.open(path)?;
    let m = f.metadata()?;
    if !m.is_file() {
        return Err(error(io::ErrorKind::InvalidInput, format!("is {}, expected a regular file", describe(&m))));
    }
    Ok(f)
}

fn size_words(bytes: u64) -> String {
    if bytes >= 1 << 30 {
        format!("{} GiB", bytes >> 30)
    } else {
        format!("{} MiB", bytes >> 20)
    }
}

/// A buffered reader of an input that fails (with [`io::ErrorKind::InvalidData`]) once more
/// than its byte limit has been read, or once a line grows longer than its line limit — so no
/// reader of wmr's grows a buffer without bound, whatever the input holds.
pub struct InputReader<R: Read = File> {
    inner: BufReader<R>,
    read: u64,
    limit: u64,
    line: u64,
    max_line: u64,
}

impl<R: Read> InputReader<R> {
    /// Wraps `inner`: at most `limit` bytes, lines of at most `max_line` bytes.
    pub fn new(inner: R, limit: u64, max_line: u64) -> Self {
        Self { inner: BufReader::with_capacity(1 << 16, inner), read: 0, limit, line: 0, max_line }
    }

    fn check(&self) -> io::Result<()> {
        if self.read > self.limit {
            return Err(error(
                io::ErrorKind::InvalidData,
                format!("larger than {}, the most wmr reads from a file of this kind", size_words(self.limit)),
            ));
        }
        if self.line > self.max_line {
            return Err(error(
                io::ErrorKind::InvalidData,
                format!("has a line longer than {} (not a text file of this kind?)", size_words(self.max_line)),
            ));
        }
        Ok(())
    }
}

impl<R: Read> Read for InputReader<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let avail = self.fill_buf()?;
        let n = avail.len().min(buf.len());
        buf[..n].copy_from_slice(&avail[..n]);
        self.consume(n);
        Ok(n)
    }
}

impl<R: Read> BufRead for InputReader<R> {
    fn fill_buf(&mut self) -> io::Result<&[u8]> {
        self.check()?;
        self.inner.fill_buf()
    }

    fn consume(&mut self, n: usize) {
        let chunk = &self.inner.buffer()[..n.min(self.inner.buffer().len())];
        match chunk.iter().rposition(|&b| b == b'\n') {
            Some(i) => self.line = (chunk.len() - i - 1) as u64,
            None => self.line += chunk.len() as u64,
        }
        self.read += chunk.len() as u64;
        self.inner.consume(n);
    }
}

/// Opens an input file for streaming: a regular file only (see the module docs), read through
/// an [`InputReader`] that stops after `limit` bytes or at a line longer than `max_line` bytes.
pub fn open_input(path: &Path, limit: u64, max_line: u64) -> io::Result<InputReader> {
    Ok(InputReader::new(open_regular(path)?, limit, max_line))
}

/// Opens a CSV input ([`MAX_CSV_BYTES`], [`MAX_LINE_BYTES`] per line).
pub fn open_csv(path: &Path) -> io::Result<InputReader> {
    open_input(path, MAX_CSV_BYTES, MAX_LINE_BYTES)
}

/// Reads a whole TOML or JSON input as text ([`MAX_TEXT_BYTES`]; a regular file only).
pub fn read_text(path: &Path) -> io::Result<String> {
    let mut r = open_input(path, MAX_TEXT_BYTES, u64::MAX)?;
    let mut s = String::new();
    r.read_to_string(&mut s)?;
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn safe(s: &str) -> bool {
        !s.is_empty() && !s.starts_with('-') && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    }

    #[test]
    fn hostile_names_are_sanitised_and_distinct() {
        let long_a = format!("{}a", "x".repeat(200));
        let long_b = format!("{}b", "x".repeat(200));
        let names = [
            "../x",
            "..\\x",
            "a b",
            "a/b",
            "a_b",
            "a_b-",
            "",
            "-rf",
            ".",
            "..",
            "<script>alert(1)</script>",
            "θ",
            "a\0b",
            "ctl.a",
            "ctl_a",
            &long_a,
            &long_b,
        ];
        let stems: Vec<String> = names.iter().map(|n| sanitize(n)).collect();
        for s in &stems {
            assert!(safe(s), "{s:?}");
            assert!(s.chars().count() <= MAX_STEM_CHARS + 9, "{s:?}");
        }
        let mut sorted = stems.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), stems.len(), "{stems:?}");
        assert_eq!(sanitize("straight_line-2"), "straight_line-2");
    }

    #[test]
    fn uncommitted_file_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("a.csv");
        {
            let mut f = AtomicFile::create(&dest).unwrap();
            f.write_all(b"half").unwrap();
        }
        assert!(!dest.exists());
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 0);
        let mut f = AtomicFile::create(&dest).unwrap();
        f.write_all(b"whole").unwrap();
        f.commit().unwrap();
        assert_eq!(fs::read(&dest).unwrap(), b"whole");
        write_atomic(&dest, b"again").unwrap();
        assert_eq!(fs::read(&dest).unwrap(), b"again");
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[cfg(unix)]
    #[test]
    fn written_files_get_ordinary_permissions() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let plain = dir.path().join("plain");
        File::create(&plain).unwrap();
        let dest = dir.path().join("atomic");
        write_atomic(&dest, b"x").unwrap();
        let mode = |p: &Path| fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&dest), mode(&plain), "as File::create would make it (umask applied)");
    }

    #[test]
    fn commit_onto_a_folder_fails_and_leaves_no_temporary_file() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("a.csv");
        let mut f = AtomicFile::create(&dest).unwrap();
        f.write_all(b"data").unwrap();
        fs::create_dir(&dest).unwrap();
        fs::write(dest.join("inside"), b"x").unwrap();
        assert!(f.commit().is_err());
        let names: Vec<_> = fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names, ["a.csv"], "a temporary file was left behind");
        assert!(AtomicFile::create(&dest).is_err(), "a folder as the destination is refused up front");
    }

    #[test]
    fn new_file_commit_refuses_to_replace() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("w.json");
        let mut f = AtomicFile::create(&dest).unwrap();
        f.write_all(b"second").unwrap();
        fs::write(&dest, b"first").unwrap(); // another process got there first
        let e = f.commit_new().unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::AlreadyExists);
        assert_eq!(fs::read(&dest).unwrap(), b"first");
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[cfg(unix)]
    #[test]
    fn symlinks_at_output_and_temporary_names_are_not_followed() {
        let dir = tempfile::tempdir().unwrap();
        let victim = dir.path().join("victim.txt");
        fs::write(&victim, b"precious").unwrap();
        let dest = dir.path().join("w.json");
        // Every name an earlier version used for its temporary file.
        for planted in ["w.json.tmp", ".w.json.tmp", &format!(".w.json.{}.tmp", std::process::id())] {
            std::os::unix::fs::symlink(&victim, dir.path().join(planted)).unwrap();
        }
        write_atomic(&dest, b"weights").unwrap();
        assert_eq!(fs::read(&victim).unwrap(), b"precious");
        assert_eq!(fs::read(&dest).unwrap(), b"weights");
        // A link at the output path itself is refused, dangling or not.
        let link = dir.path().join("out.csv");
        std::os::unix::fs::symlink(&victim, &link).unwrap();
        let e = write_atomic(&link, b"x").unwrap_err();
        assert!(e.to_string().contains("symbolic link"), "{e}");
        let dangling = dir.path().join("dangling.csv");
        std::os::unix::fs::symlink(dir.path().join("nowhere"), &dangling).unwrap();
        assert!(write_atomic(&dangling, b"x").is_err());
        assert!(!dir.path().join("nowhere").exists());
        assert!(create_new(&dangling).is_err(), "create_new must not follow a dangling link");
        assert!(!dir.path().join("nowhere").exists());
        assert!(open_existing_rw(&link).is_err());
        assert_eq!(fs::read(&victim).unwrap(), b"precious");
    }

    #[test]
    fn output_folder_is_locked_and_removed_when_unused() {
        let base = tempfile::tempdir().unwrap();
        let dir = base.path().join("a/b");
        {
            let mut held = OutDir::claim(&dir, false, "wmr test").unwrap();
            held.lock().unwrap();
            assert!(dir.is_dir() && is_wmr_output(&dir));
            let mut second = OutDir::claim(&dir, false, "wmr test").unwrap();
            match second.lock() {
                Err(OutputError::Busy(p)) => assert_eq!(p, dir),
                other => panic!("expected Busy, got {other:?}"),
            }
        }
        assert!(!base.path().join("a").exists(), "folders created for a command that wrote nothing are removed, marker and all");
        let mut out = OutDir::claim(&dir, false, "wmr test").unwrap();
        let runs = out.subdir("runs").unwrap();
        fs::write(runs.join("x.csv"), b"1").unwrap();
        drop(out);
        assert!(runs.join("x.csv").is_file() && is_wmr_output(&dir), "folders with files are kept, with their marker");
        let out = OutDir::claim(&base.path().join("c"), false, "wmr test").unwrap();
        out.keep();
        assert!(base.path().join("c").is_dir(), "kept on success even when empty");
        // wmr's own folder is written into again (a sweep resumed, another shard).
        OutDir::claim(&dir, false, "wmr test").unwrap().keep();
        fs::write(base.path().join("file"), b"").unwrap();
        assert!(OutDir::claim(&base.path().join("file"), true, "wmr test").is_err());
    }

    /// Issue 26, item 16: `wmr sweep --out DIR` wrote its report, summary and figures into a
    /// non-empty folder wmr did not make, and through a symbolic link to a folder. Claimed
    /// folders follow compare's rule: a foreign folder only with --force (then as it is, no
    /// marker), a link never.
    #[test]
    fn issue26_claimed_folder_refuses_foreign_folders_and_links() {
        let base = tempfile::tempdir().unwrap();
        let mine = base.path().join("mine");
        fs::create_dir(&mine).unwrap();
        fs::write(mine.join("report.html"), "precious").unwrap();
        assert!(matches!(OutDir::claim(&mine, false, "wmr test"), Err(OutputError::Foreign(p)) if p == mine));
        let forced = OutDir::claim(&mine, true, "wmr test").unwrap();
        forced.keep();
        assert_eq!(names(&mine), ["report.html"], "--force writes into it as it is, adding no marker");
        // A folder with only another process's temporary file (a shard writing its marker) is
        // not someone else's.
        let racing = base.path().join("racing");
        fs::create_dir(&racing).unwrap();
        fs::write(racing.join(".wmr-output.a1B2c3.tmp"), "").unwrap();
        OutDir::claim(&racing, false, "wmr test").unwrap().keep();
        assert!(is_wmr_output(&racing));
        #[cfg(unix)]
        {
            let link = base.path().join("link");
            std::os::unix::fs::symlink(&racing, &link).unwrap();
            for force in [false, true] {
                let e = OutDir::claim(&link, force, "wmr test").unwrap_err();
                assert!(e.to_string().contains("symbolic link"), "{e}");
            }
        }
    }

    #[test]
    fn file_lock_is_exclusive_and_waits() {
        use std::sync::mpsc::channel;
        use std::time::Duration;
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("entry.lock");
        let first = FileLock::acquire(&p, || panic!("a free lock must not wait")).unwrap();
        let (tx, rx) = channel();
        let p2 = p.clone();
        let waiter = std::thread::spawn(move || {
            let tx2 = tx.clone();
            let _l = FileLock::acquire(&p2, move || tx2.send("waiting").unwrap()).unwrap();
            tx.send("acquired").unwrap();
        });
        // The second holder must find the lock taken (and say so) before it gets it.
        assert_eq!(rx.recv_timeout(Duration::from_secs(60)).unwrap(), "waiting");
        drop(first);
        assert_eq!(rx.recv_timeout(Duration::from_secs(60)).unwrap(), "acquired");
        waiter.join().unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn non_regular_inputs_are_refused_without_blocking() {
        let e = read_text(Path::new("/dev/zero")).unwrap_err();
        assert!(e.to_string().contains("character device"), "{e}");
        let dir = tempfile::tempdir().unwrap();
        let e = read_text(dir.path()).unwrap_err();
        assert!(e.to_string().contains("folder"), "{e}");
        let fifo = dir.path().join("pipe");
        let status = std::process::Command::new("mkfifo").arg(&fifo).status().unwrap();
        assert!(status.success());
        let e = read_text(&fifo).unwrap_err(); // would block forever if it opened the FIFO normally
        assert!(e.to_string().contains("named pipe"), "{e}");
    }

    #[test]
    fn reads_are_capped() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("big.csv");
        fs::write(&p, vec![b'1'; 5000]).unwrap();
        let mut s = String::new();
        let e = open_input(&p, 1 << 20, 1000).unwrap().read_to_string(&mut s).unwrap_err();
        assert!(e.to_string().contains("line longer"), "{e}");
        let mut s = String::new();
        let e = open_input(&p, 100, u64::MAX).unwrap().read_to_string(&mut s).unwrap_err();
        assert!(e.to_string().contains("larger than"), "{e}");
        fs::write(&p, "a,b\n".repeat(1000)).unwrap();
        let lines = open_input(&p, 1 << 20, 10).unwrap().lines().count();
        assert_eq!(lines, 1000, "short lines pass");
        assert_eq!(read_text(&p).unwrap().len(), 4000);
    }

    /// The names in `dir`, sorted.
    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        v.sort();
        v
    }

    #[test]
    fn staged_folder_lands_whole_and_replaces_only_wmr_output() {
        let root = tempfile::tempdir().unwrap();
        let out = root.path().join("nested/out");
        // New: invisible under its final name until the commit; parents created.
        let s = StagedDir::prepare(&out, Existing::Refuse, "wmr test").unwrap();
        fs::write(s.path().join("a.txt"), "one").unwrap();
        assert!(!out.exists(), "the output must not appear before the commit");
        s.commit().unwrap();
        assert_eq!(names(&out), [OUTPUT_MARKER, "a.txt"]);
        assert!(is_wmr_output(&out));
        assert_eq!(names(&root.path().join("nested")), ["out"], "no staging folder may be left");
        // A named folder holding wmr's output is refused without --force ...
        assert!(matches!(StagedDir::check(&out, Existing::Refuse), Err(OutputError::Earlier(_))));
        // ... and replaced whole otherwise: the old file is gone, not merged.
        let s = StagedDir::prepare(&out, Existing::ReplaceOwn, "wmr test").unwrap();
        fs::write(s.path().join("b.txt"), "two").unwrap();
        assert_eq!(fs::read_to_string(out.join("a.txt")).unwrap(), "one", "the earlier output stays until the commit");
        s.commit().unwrap();
        assert_eq!(names(&out), [OUTPUT_MARKER, "b.txt"]);
        assert_eq!(names(&root.path().join("nested")), ["out"]);
        // Dropped without a commit (an error, a kill): the earlier output is untouched.
        let s = StagedDir::prepare(&out, Existing::ReplaceOwn, "wmr test").unwrap();
        fs::write(s.path().join("c.txt"), "three").unwrap();
        drop(s);
        assert_eq!(names(&out), [OUTPUT_MARKER, "b.txt"]);
        assert_eq!(names(&root.path().join("nested")), ["out"]);
    }

    #[test]
    fn staged_folder_replaces_by_two_renames_where_it_cannot_exchange() {
        let root = tempfile::tempdir().unwrap();
        let out = root.path().join("out");
        let s = StagedDir::prepare(&out, Existing::Refuse, "wmr test").unwrap();
        fs::write(s.path().join("old.txt"), "old").unwrap();
        s.commit().unwrap();
        let mut s = StagedDir::prepare(&out, Existing::ReplaceOwn, "wmr test").unwrap();
        s.atomic = false;
        fs::write(s.path().join("new.txt"), "new").unwrap();
        s.commit().unwrap();
        assert_eq!(names(&out), [OUTPUT_MARKER, "new.txt"]);
        assert_eq!(names(root.path()), ["out"], "the old folder and the staging folder must be gone");
    }

    /// A staged output with one file `name` holding `text`, committed at `out`.
    fn land(out: &Path, existing: Existing, name: &str, text: &str) -> Result<(), OutputError> {
        let s = StagedDir::prepare(out, existing, "wmr test")?;
        fs::write(s.path().join(name), text).unwrap();
        s.commit()
    }

    /// Issue 26, item 17: compare B started before X existed, compare A then finished into X,
    /// and B replaced A's output at its end (both exited 0). The second to finish keeps its
    /// output beside (X-2) and says so, unless --force.
    #[test]
    fn issue26_a_study_that_finished_meanwhile_is_not_replaced() {
        for existing in [Existing::Refuse, Existing::ReplaceOwn] {
            let root = tempfile::tempdir().unwrap();
            let out = root.path().join("X");
            let b = StagedDir::prepare(&out, existing, "wmr test").unwrap();
            fs::write(b.path().join("b.txt"), "B").unwrap();
            land(&out, existing, "a.txt", "A").unwrap();
            match b.commit() {
                Err(OutputError::Raced { dest, kept }) => assert_eq!((dest, kept), (out.clone(), root.path().join("X-2"))),
                other => panic!("{existing:?}: expected Raced, got {other:?}"),
            }
            assert_eq!(names(&out), [OUTPUT_MARKER, "a.txt"], "{existing:?}: the study that finished first is kept");
            assert_eq!(names(&root.path().join("X-2")), [OUTPUT_MARKER, "b.txt"], "{existing:?}: and so is the second");
            assert_eq!(names(root.path()), ["X", "X-2"]);
        }
        // --force replaces it, as it replaces any output of wmr.
        let root = tempfile::tempdir().unwrap();
        let out = root.path().join("X");
        let b = StagedDir::prepare(&out, Existing::Force, "wmr test").unwrap();
        fs::write(b.path().join("b.txt"), "B").unwrap();
        land(&out, Existing::Refuse, "a.txt", "A").unwrap();
        b.commit().unwrap();
        assert_eq!(names(&out), [OUTPUT_MARKER, "b.txt"]);
        assert_eq!(names(root.path()), ["X"]);
    }

    /// Issue 26, item 17, with an earlier output at the name: it is locked from the start, so a
    /// second command is refused at once; and a replacement by a process that ignored the lock
    /// (a file system without locks) is not replaced again, atomically or by two renames.
    #[test]
    fn issue26_an_earlier_output_replaced_meanwhile_is_not_replaced_again() {
        for atomic in [true, false] {
            let root = tempfile::tempdir().unwrap();
            let out = root.path().join("X");
            land(&out, Existing::Refuse, "e.txt", "earlier").unwrap();
            let mut b = StagedDir::prepare(&out, Existing::ReplaceOwn, "wmr test").unwrap();
            b.atomic = atomic;
            fs::write(b.path().join("b.txt"), "B").unwrap();
            assert!(matches!(StagedDir::prepare(&out, Existing::ReplaceOwn, "wmr test"), Err(OutputError::Busy(_))));
            // Another process replaces the earlier output by hand, lock or no lock.
            fs::rename(&out, root.path().join("gone")).unwrap();
            fs::create_dir(&out).unwrap();
            write_marker(&out, "wmr other").unwrap();
            fs::write(out.join("a.txt"), "A").unwrap();
            assert!(matches!(b.commit(), Err(OutputError::Raced { .. })), "atomic {atomic}");
            assert_eq!(names(&out), [OUTPUT_MARKER, "a.txt"], "atomic {atomic}");
            assert_eq!(names(&root.path().join("X-2")), [OUTPUT_MARKER, "b.txt"], "atomic {atomic}");
            assert_eq!(names(root.path()), ["X", "X-2", "gone"], "atomic {atomic}: nothing else left");
        }
    }

    /// Issue 26, item 18: the two-rename fallback killed between its renames left no folder at
    /// the final name. The next command puts the earlier output back first.
    #[test]
    fn issue26_a_replacement_killed_between_its_two_renames_is_recovered() {
        let root = tempfile::tempdir().unwrap();
        let out = root.path().join("X");
        land(&out, Existing::Refuse, "e.txt", "earlier").unwrap();
        let mut b = StagedDir::prepare(&out, Existing::ReplaceOwn, "wmr test").unwrap();
        (b.atomic, b.halt_between_renames) = (false, true);
        fs::write(b.path().join("b.txt"), "B").unwrap();
        let work = b.path().to_path_buf();
        b.commit().unwrap();
        assert!(!out.exists(), "the test did not stop between the renames");
        let r = StagedDir::recover(&out).unwrap().expect("nothing recovered");
        assert_eq!(names(&out), [OUTPUT_MARKER, "e.txt"]);
        assert_eq!(r.unfinished.as_deref(), Some(work.as_path()), "the new output stays where it was");
        assert_eq!(fs::read_to_string(work.join("b.txt")).unwrap(), "B");
        assert_eq!(StagedDir::recover(&out).unwrap(), None, "nothing more to recover");
        // The next command recovers by itself, and then replaces as usual.
        let _ = fs::remove_dir_all(&work);
        let mut b = StagedDir::prepare(&out, Existing::ReplaceOwn, "wmr test").unwrap();
        (b.atomic, b.halt_between_renames) = (false, true);
        b.commit().unwrap();
        assert!(!out.exists());
        land(&out, Existing::ReplaceOwn, "c.txt", "C").unwrap();
        assert_eq!(names(&out), [OUTPUT_MARKER, "c.txt"]);
    }

    #[test]
    fn a_folder_wmr_did_not_make_is_never_replaced() {
        let root = tempfile::tempdir().unwrap();
        let out = root.path().join("mine");
        fs::create_dir(&out).unwrap();
        fs::write(out.join("thesis.tex"), "precious").unwrap();
        for e in [Existing::Refuse, Existing::ReplaceOwn] {
            assert!(matches!(StagedDir::check(&out, e), Err(OutputError::Foreign(_))), "{e:?}");
        }
        // A marker that is not wmr's text, or a link to one, does not count.
        fs::write(out.join(OUTPUT_MARKER), "something else\n").unwrap();
        assert!(!is_wmr_output(&out));
        #[cfg(unix)]
        {
            let real = root.path().join("real-marker");
            fs::write(&real, format!("{MARKER_HEAD}: forged\n")).unwrap();
            fs::remove_file(out.join(OUTPUT_MARKER)).unwrap();
            std::os::unix::fs::symlink(&real, out.join(OUTPUT_MARKER)).unwrap();
            assert!(!is_wmr_output(&out), "a linked marker must not count");
        }
        assert!(matches!(StagedDir::check(&out, Existing::ReplaceOwn), Err(OutputError::Foreign(_))));
        // --force writes into it in place and keeps what was there.
        let s = StagedDir::prepare(&out, Existing::Force, "wmr test").unwrap();
        assert_eq!(s.path(), out.as_path());
        fs::write(s.path().join("new.csv"), "x").unwrap();
        s.commit().unwrap();
        assert_eq!(fs::read_to_string(out.join("thesis.tex")).unwrap(), "precious");
        assert!(out.join("new.csv").is_file());
        // An empty folder, or a file or link at the name.
        let empty = root.path().join("empty");
        fs::create_dir(&empty).unwrap();
        StagedDir::prepare(&empty, Existing::Refuse, "wmr test").unwrap().commit().unwrap();
        assert!(is_wmr_output(&empty));
        let file = root.path().join("file");
        fs::write(&file, "x").unwrap();
        assert!(StagedDir::check(&file, Existing::Force).is_err());
    }
}
