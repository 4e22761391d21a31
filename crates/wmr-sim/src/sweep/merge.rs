//! Merging the runs files of every shard of a sweep into the file the unsharded sweep would
//! have written.

use super::runs::{io_err, open_runs};
use super::{Provenance, Shard, SweepError};
use std::io::{BufRead, Read, Write};
use std::path::{Path, PathBuf};

/// Merges complete shard files into `out`, in the order (and bytes) the unsharded sweep would
/// have written: every shard `0..N` exactly once, all from the same sweep. Written atomically.
pub fn merge(out: &Path, shards: &[PathBuf]) -> Result<(), SweepError> {
    let conflict = |p: &Path, reason: String| SweepError::Conflict { path: p.to_path_buf(), reason };
    if shards.is_empty() {
        return Err(conflict(out, "no shard files to merge".into()));
    }
    let mut readers: Vec<Option<(PathBuf, crate::io::InputReader)>> = Vec::new();
    let mut first: Option<(Provenance, String)> = None;
    for p in shards {
        if p.as_os_str().to_string_lossy().ends_with(".partial") {
            return Err(conflict(p, "is an unfinished shard (.partial): run that shard again to complete it".into()));
        }
        let mut r = open_runs(p).map_err(io_err(p))?;
        let mut l1 = String::new();
        let mut l2 = String::new();
        r.read_line(&mut l1).map_err(io_err(p))?;
        r.read_line(&mut l2).map_err(io_err(p))?;
        let prov = Provenance::parse(l1.trim_end())
            .ok_or_else(|| conflict(p, format!("first line {:?} is not a wmr sweep runs-file line", l1.trim_end())))?;
        match &first {
            None => {
                if prov.shard.count > shards.len() as u64 {
                    return Err(conflict(
                        p,
                        format!(
                            "is shard {} of {}, but only {} shard files were given (give every shard file)",
                            prov.shard.index,
                            prov.shard.count,
                            shards.len()
                        ),
                    ));
                }
                readers = (0..prov.shard.count).map(|_| None).collect();
                first = Some((prov.clone(), l2.clone()));
            }
            Some((f, h)) => {
                if f.hash != prov.hash
                    || f.points != prov.points
                    || f.rows_per_point != prov.rows_per_point
                    || f.shard.count != prov.shard.count
                {
                    return Err(conflict(
                        p,
                        format!("belongs to another sweep or shard count ({}) than {} ({})", prov.line(), shards[0].display(), f.line()),
                    ));
                }
                if *h != l2 {
                    return Err(conflict(p, "has another CSV header than the first shard".into()));
                }
            }
        }
        let slot = &mut readers[prov.shard.index as usize];
        if slot.is_some() {
            return Err(conflict(p, format!("shard {} is given twice", prov.shard)));
        }
        *slot = Some((p.clone(), r));
    }
    let (prov, header) = first.expect("at least one shard");
    if let Some(missing) = readers.iter().position(Option::is_none) {
        return Err(conflict(out, format!("shard {missing}/{} is missing (give every shard file)", prov.shard.count)));
    }
    let mut readers: Vec<(PathBuf, crate::io::InputReader)> = readers.into_iter().flatten().collect();
    let mut f = crate::io::AtomicFile::create(out).map_err(io_err(out))?;
    let whole = Provenance { shard: Shard::ALL, ..prov.clone() };
    write!(f, "{}\n{header}", whole.line()).map_err(io_err(out))?;
    let n = prov.shard.count;
    let mut line = String::new();
    for i in 0..prov.points {
        let (p, r) = &mut readers[(i % n) as usize];
        for _ in 0..prov.rows_per_point {
            line.clear();
            let got = r.read_line(&mut line).map_err(io_err(p))?;
            let idx = line.split(',').next().and_then(|s| s.parse::<u64>().ok());
            if got == 0 || !line.ends_with('\n') || idx != Some(i) {
                return Err(conflict(p, format!("is incomplete or damaged: expected a row of point {i}")));
            }
            f.write_all(line.as_bytes()).map_err(io_err(out))?;
        }
    }
    for (p, r) in &mut readers {
        let mut rest = Vec::new();
        r.read_to_end(&mut rest).map_err(io_err(p))?;
        if !rest.is_empty() {
            return Err(conflict(p, "has rows beyond its share of the sweep".into()));
        }
    }
    f.commit().map_err(io_err(out))?;
    Ok(())
}
