//! Worker threads: `--threads N`, capped at [`max_threads`] and at the work there is.

/// The documented cap on worker threads, on a machine with fewer CPUs than this: 256.
///
/// Every run is single-threaded and CPU-bound, so threads beyond the machine's CPUs never make a
/// command faster; they only cost: idle rayon workers wake for every chunk of work, so on the
/// 2-core development machine a sweep of 20 000 very short runs took 0.66 s with 2 threads,
/// 1.4 s with 256, 6 s for 2000 runs with 1024, and (as reported) minutes with 20 000. 256 keeps that cost
/// small and is the hardware thread count of a 128-core SMT node.
pub const MAX_THREADS: usize = 256;

/// Most worker threads a command starts: [`MAX_THREADS`], or the CPUs available to the process
/// (`std::thread::available_parallelism`) when there are more.
pub fn max_threads() -> usize {
    MAX_THREADS.max(std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// The number of worker threads for `work` independent items (sweep points, scenarios of a
/// tuning evaluation): `requested` (`--threads`; `None` or 0: `RAYON_NUM_THREADS`, else every
/// core), at most [`max_threads`] and at most `work` (at least 1). When an explicit request is
/// lowered, a note says so on stderr (unless `quiet`). The output of every command is the same
/// for any thread count.
pub fn resolve(requested: Option<usize>, work: u64, what: &str, quiet: bool) -> usize {
    let explicit = requested.filter(|&n| n > 0);
    let wanted = explicit.unwrap_or_else(|| {
        std::env::var("RAYON_NUM_THREADS")
            .ok()
            .and_then(|s| s.trim().parse::<usize>().ok())
            .filter(|&n| n > 0)
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
    });
    let work = usize::try_from(work.max(1)).unwrap_or(usize::MAX);
    let max = max_threads();
    let n = wanted.min(max).min(work);
    if let Some(asked) = explicit.filter(|&a| a > n && !quiet) {
        if n == max {
            eprintln!("note: --threads {asked} is more than wmr's maximum of {max} worker threads (docs/sweeps.md); using {n}");
        } else {
            eprintln!("note: --threads {asked} is more than the {what} to run in parallel ({work}); using {n} worker thread(s)");
        }
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threads_are_capped_at_the_maximum_and_at_the_work() {
        assert_eq!(resolve(Some(20_000), 2, "points", true), 2);
        assert_eq!(resolve(Some(20_000), u64::MAX, "points", true), max_threads());
        assert!(max_threads() >= MAX_THREADS);
        assert_eq!(resolve(Some(3), 100, "points", true), 3);
        assert_eq!(resolve(Some(3), 0, "points", true), 1);
        assert!(resolve(None, 1, "points", true) == 1);
        assert!((1..=max_threads()).contains(&resolve(Some(0), 10_000, "points", true)));
    }
}
