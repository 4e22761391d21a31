//! `--animation`: `wmr run` writes `<scenario>_animation.gif` beside its CSVs only when asked,
//! and a bad value is a usage error (exit code 2) that names the flag and the valid values.

use crate::wmr;
use std::path::{Path, PathBuf};

fn tmpdir(tag: &str) -> crate::TestDir {
    crate::TestDir::new(&format!("animation-{tag}"))
}

/// The built-in `line` scenario cut to 1 s.
fn short_line(dir: &Path) -> PathBuf {
    let shown = wmr(&["scenario", "show", "line"], dir);
    assert!(shown.status.success());
    let text = String::from_utf8_lossy(&shown.stdout).replace("duration = ", "duration = 1.0 # ");
    let file = dir.join("short_line.toml");
    std::fs::write(&file, text).unwrap();
    file
}

/// `(frames, width, height, delays)` of a GIF.
fn frames(path: &Path) -> (usize, u16, u16, Vec<u16>) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::Indexed);
    let mut d = opts.read_info(&bytes[..]).unwrap();
    let (w, h) = (d.width(), d.height());
    let mut delays = Vec::new();
    while let Some(f) = d.read_next_frame().unwrap() {
        delays.push(f.delay);
    }
    (delays.len(), w, h, delays)
}

#[test]
fn run_writes_the_animation_only_when_asked() {
    let dir = tmpdir("run");
    let file = short_line(&dir);
    let f = file.to_str().unwrap();
    let o = wmr(&["run", f, "--out", "plain", "--quiet"], &dir);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!dir.join("plain/line_animation.gif").exists(), "the default is no animation");

    let o = wmr(&["run", f, "--out", "anim", "--animation", "gif", "--animation-fps", "10"], &dir);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("line_animation.gif") && stdout.contains("11 frames at 10 fps"), "{stdout}");
    // 1 s at 10 fps and real time: frames at 0, 0.1, …, 1 s; 1/10 s each, the last held 2 s.
    let (n, w, h, delays) = frames(&dir.join("anim/line_animation.gif"));
    assert_eq!((n, w, h), (11, 960, 540));
    assert!(delays[..10].iter().all(|&d| d == 10), "{delays:?}");
    assert_eq!(delays[10], 200);
    // The CSVs are the same with and without the animation.
    for c in ["kinematic_pd", "computed_torque", "nn"] {
        let name = format!("line_{c}.csv");
        assert!(std::fs::read(dir.join("plain").join(&name)).unwrap() == std::fs::read(dir.join("anim").join(&name)).unwrap(), "{name}");
    }
    // Same input, same bytes.
    let o = wmr(&["run", f, "--out", "anim2", "--quiet", "--animation", "gif", "--animation-fps", "10"], &dir);
    assert!(o.status.success());
    assert!(std::fs::read(dir.join("anim/line_animation.gif")).unwrap() == std::fs::read(dir.join("anim2/line_animation.gif")).unwrap());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_animation_values_are_usage_errors() {
    let dir = tmpdir("bad");
    for (args, want) in [
        (&["run", "line", "--out", "o", "--animation", "mp4"][..], &["--animation", "mp4", "gif", "none"][..]),
        (&["compare", "--out", "o", "--animation", "avi"][..], &["--animation", "avi", "gif"][..]),
        (&["run", "line", "--out", "o", "--animation", "gif", "--animation-fps", "0"][..], &["--animation-fps", "0", "1..=50"][..]),
        (&["run", "line", "--out", "o", "--animation", "gif", "--animation-speed=-2"][..], &["--animation-speed", "-2", "> 0"][..]),
        (&["run", "line", "--out", "o", "--animation-max-seconds", "nan"][..], &["--animation-max-seconds", "nan", "> 0"][..]),
    ] {
        let o = wmr(args, &dir);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        for w in want {
            assert!(err.contains(w), "{args:?}: `{w}` missing from {err}");
        }
        assert!(!dir.join("o").exists(), "{args:?}: nothing is written");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
