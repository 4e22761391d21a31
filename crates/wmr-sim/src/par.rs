//! Data parallelism behind the `parallel` feature (on by default): rayon's parallel iterators
//! and thread pools where the feature is on, the same calls run in order on the calling thread
//! where it is off (the WebAssembly build of `wmr-web`, which has no threads). Results never
//! depend on which: every parallel map in wmr collects in input order, and each item's work is
//! independent of the others (the thread-count determinism of docs/output.md).

#[cfg(feature = "parallel")]
pub(crate) use rayon::prelude::{IntoParallelIterator, IntoParallelRefIterator, ParallelIterator};

/// A thread pool of `threads` workers (0: rayon's default) that [`Pool::install`] runs work on.
#[cfg(feature = "parallel")]
pub(crate) struct Pool(rayon::ThreadPool);

#[cfg(feature = "parallel")]
impl Pool {
    /// A pool of `threads` workers (0: `RAYON_NUM_THREADS` or the number of cores).
    pub(crate) fn new(threads: usize) -> Result<Self, String> {
        rayon::ThreadPoolBuilder::new().num_threads(threads).build().map(Pool).map_err(|e| e.to_string())
    }

    /// Runs `f` with this pool as the current one (its parallel iterators run on its workers).
    pub(crate) fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        self.0.install(f)
    }
}

/// Sequential stand-ins for rayon's traits: `into_par_iter` is `into_iter`.
#[cfg(not(feature = "parallel"))]
pub(crate) trait IntoParallelIterator: IntoIterator + Sized {
    /// The items in order, on this thread.
    fn into_par_iter(self) -> Self::IntoIter {
        self.into_iter()
    }
}

#[cfg(not(feature = "parallel"))]
impl<I: IntoIterator> IntoParallelIterator for I {}

/// Sequential stand-in for rayon's `par_iter`: `iter` over a slice.
#[cfg(not(feature = "parallel"))]
pub(crate) trait IntoParallelRefIterator<T> {
    /// The slice's items in order, on this thread.
    fn par_iter(&self) -> std::slice::Iter<'_, T>;
}

#[cfg(not(feature = "parallel"))]
impl<T> IntoParallelRefIterator<T> for [T] {
    fn par_iter(&self) -> std::slice::Iter<'_, T> {
        self.iter()
    }
}

/// The sequential build's pool: work runs on the calling thread.
#[cfg(not(feature = "parallel"))]
pub(crate) struct Pool;

#[cfg(not(feature = "parallel"))]
impl Pool {
    /// The calling thread (`threads` is ignored: there is one).
    pub(crate) fn new(_threads: usize) -> Result<Self, String> {
        Ok(Pool)
    }

    /// Runs `f` on the calling thread.
    pub(crate) fn install<R>(&self, f: impl FnOnce() -> R) -> R {
        f()
    }
}
