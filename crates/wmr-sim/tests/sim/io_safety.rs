//! Concurrent processes on one cache entry or one sweep shard (issue 9, item 3), at the library
//! level, where the "other process" can be held at a known point.

use std::path::Path;
use std::sync::mpsc::channel;
use std::time::Duration;
use wmr_sim::io::FileLock;
use wmr_sim::scenario;
use wmr_sim::study;
use wmr_sim::sweep::{self, RunConfig, Sweep, SweepError};

/// While another holder fills the cache entry, `trained_weights` waits for it and then uses what
/// it wrote instead of training again (and instead of failing to write the file).
#[test]
fn cache_entry_being_trained_elsewhere_is_waited_for_and_reused() {
    let dir = tempfile::tempdir().unwrap();
    let target = scenario::builtin("study_line").unwrap().unwrap();
    let settings = wmr_sim::train::TrainSettings { epochs: 2, ..study::study_train_settings() };
    let key = study::cache_key(&target, &settings);
    let entry = dir.path().join(format!("nn-{key}.json"));
    // The "other process" holds the entry's lock.
    let other = FileLock::acquire(&dir.path().join(format!("nn-{key}.lock")), || panic!("lock is free")).unwrap();
    let (tx, rx) = channel();
    let cache = dir.path().to_path_buf();
    let worker = std::thread::spawn(move || {
        let on_wait = move |p: &Path| tx.send(p.to_path_buf()).unwrap();
        study::trained_weights(&target, &settings, &cache, false, &on_wait).unwrap()
    });
    let waited_for = rx.recv_timeout(Duration::from_secs(120)).expect("trained_weights must wait for the lock");
    assert_eq!(waited_for, entry);
    // The other process finishes: it writes the entry, then releases the lock.
    let theirs = wmr_core::control::nn::NnWeights::random(10, 0.3, 99);
    wmr_sim::weights::save(&entry, &theirs, &Default::default()).unwrap();
    drop(other);
    let got = worker.join().unwrap();
    assert!(got.report.is_none(), "the entry was trained again instead of loaded");
    assert_eq!(got.weights, theirs);
}

fn tiny_sweep(dir: &Path) -> Sweep {
    let text = "[base]\nname = \"b\"\n[base.simulation]\nduration = 0.2\n[[base.controller]]\nkind = \"kinematic_pd\"\n\
                [[axis]]\nkey = \"robot.platform_mass\"\nvalues = [10.0, 11.0, 12.0, 13.0]\n";
    Sweep::parse(text, "tiny.toml", dir).unwrap()
}

/// A second run of the same shard into the same folder, while the first is still writing, stops
/// with a message instead of appending to the same partial file.
#[test]
fn shard_being_run_elsewhere_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let sw = tiny_sweep(dir.path());
    let path = dir.path().join("runs.csv");
    let (started_tx, started_rx) = channel();
    let (go_tx, go_rx) = channel::<()>();
    let go_rx = std::sync::Mutex::new(go_rx);
    let started_tx = std::sync::Mutex::new(started_tx);
    let cfg = RunConfig { threads: 1, chunk: 1, ..RunConfig::default() };
    std::thread::scope(|s| {
        let first = s.spawn(|| {
            // Pause the first run after its first point, with its partial file open and locked.
            let progress = |done: u64, _total: u64| {
                if done == 1 {
                    started_tx.lock().unwrap().send(()).unwrap();
                    go_rx.lock().unwrap().recv().unwrap();
                }
            };
            sweep::run_to_file(&sw, &path, &cfg, &progress)
        });
        started_rx.recv_timeout(Duration::from_secs(120)).expect("first run started");
        match sweep::run_to_file(&sw, &path, &cfg, &|_, _| {}) {
            Err(SweepError::Conflict { path: p, reason }) => {
                assert!(p.ends_with("runs.csv.partial"), "{p:?}");
                assert!(reason.contains("another wmr process"), "{reason}");
            }
            other => panic!("expected a conflict, got {other:?}"),
        }
        go_tx.send(()).unwrap();
        let report = first.join().unwrap().unwrap();
        assert_eq!(report.points, 4);
    });
    // The finished file is whole: provenance, header, one row per point.
    let text = std::fs::read_to_string(&path).unwrap();
    assert_eq!(text.lines().count(), 2 + 4, "{text}");
}
