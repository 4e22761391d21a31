//! The playback GIF, decoded: frame count, size, delays, the robots moving along their paths,
//! the frame cap, determinism, file names and bad options.

use std::path::Path;
use wmr_report::animation::{self, AnimationOptions};
use wmr_report::style::{self, Rgb};
use wmr_report::{LogRow, Series};

/// A straight reference along +x at `speed` m/s from the origin; the robot drives parallel to
/// it at `offset` m to its left, heading along +x, for `duration` s logged at `hz`.
fn line_run(duration: f64, hz: f64, speed: f64, offset: f64) -> Vec<LogRow> {
    let n = (duration * hz).round() as usize;
    (0..=n)
        .map(|k| {
            let t = k as f64 / hz;
            LogRow { t, pose: [speed * t, offset, 0.0], ref_pose: [speed * t, 0.0, 0.0], ..Default::default() }
        })
        .collect()
}

fn series<'a>(runs: &'a [(&'static str, Vec<LogRow>)]) -> Vec<Series<'a>> {
    runs.iter().map(|(c, rows)| Series { controller: c, rows, signals: &[] }).collect()
}

/// A decoded GIF: the global palette, each frame's delay, and each frame as composed on the
/// screen (palette indices, disposal "keep" and transparency applied).
struct Decoded {
    width: usize,
    height: usize,
    palette: Vec<Rgb>,
    delays: Vec<u16>,
    screens: Vec<Vec<u8>>,
    infinite: bool,
}

fn decode(bytes: &[u8]) -> Decoded {
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::Indexed);
    let mut d = opts.read_info(bytes).expect("a GIF header");
    let (width, height) = (usize::from(d.width()), usize::from(d.height()));
    let palette: Vec<Rgb> = d.global_palette().expect("a global palette").chunks(3).map(|c| Rgb(c[0], c[1], c[2])).collect();
    let infinite = d.repeat() == gif::Repeat::Infinite;
    let mut screen = vec![0u8; width * height];
    let (mut delays, mut screens) = (Vec::new(), Vec::new());
    while let Some(f) = d.read_next_frame().expect("a valid frame") {
        assert!(f.palette.is_none(), "frames use the global palette");
        assert_eq!(f.dispose, gif::DisposalMethod::Keep);
        let (l, t, w, h) = (usize::from(f.left), usize::from(f.top), usize::from(f.width), usize::from(f.height));
        assert!(l + w <= width && t + h <= height, "frame rectangle inside the screen");
        for y in 0..h {
            for x in 0..w {
                let i = f.buffer[y * w + x];
                if Some(i) != f.transparent {
                    assert!(usize::from(i) < palette.len());
                    screen[(t + y) * width + l + x] = i;
                }
            }
        }
        delays.push(f.delay);
        screens.push(screen.clone());
    }
    Decoded { width, height, palette, delays, screens, infinite }
}

impl Decoded {
    /// The palette index of an exact colour.
    fn index_of(&self, c: Rgb) -> u8 {
        self.palette.iter().position(|p| *p == c).unwrap_or_else(|| panic!("{} is not in the palette", c.hex())) as u8
    }

    /// `(x, y)` of every pixel of palette index `i` in frame `k`.
    fn pixels(&self, k: usize, i: u8) -> Vec<(usize, usize)> {
        let s = &self.screens[k];
        (0..s.len()).filter(|&p| s[p] == i).map(|p| (p % self.width, p / self.width)).collect()
    }
}

fn colour_of(controller: &str) -> Rgb {
    style::colours([controller])[0]
}

/// 5 s at the defaults: 101 frames of 960 × 540, 1/20 s each, the last held 2 s, looping.
#[test]
fn frames_size_and_delays() {
    let runs = [("kinematic_pd", line_run(5.0, 100.0, 0.4, 0.3))];
    let a = animation::render("line", &series(&runs), &AnimationOptions::default()).unwrap().unwrap();
    assert_eq!((a.frames, a.fps, a.speed, a.size), (101, 20, 1.0, (960, 540)));
    let d = decode(&a.gif);
    assert_eq!((d.width, d.height), (960, 540));
    assert_eq!(d.screens.len(), 101);
    assert!(d.delays[..100].iter().all(|&x| x == 5), "{:?}", &d.delays[..100]);
    assert_eq!(d.delays[100], 200);
    assert!(d.infinite);
    // 30 fps: delays of 3 and 4 hundredths that add up to the run's 5 s (plus the hold).
    let o = AnimationOptions { fps: 30, hold: 0.0, size: (320, 240), ..Default::default() };
    let a = animation::render("line", &series(&runs), &o).unwrap().unwrap();
    let d = decode(&a.gif);
    assert_eq!(d.screens.len(), 151);
    assert!(d.delays.iter().all(|&x| x == 3 || x == 4));
    assert_eq!(d.delays[..150].iter().map(|&x| u32::from(x)).sum::<u32>(), 500);
}

/// On a straight reference along +x, each robot's pixels (trail and body, in its own colour)
/// move right frame after frame at the robot's constant speed, also between logged rows, and stay on its side of the
/// reference: the robot above it at +0.3 m above the one at −0.3 m.
#[test]
fn robots_move_along_their_paths() {
    // Logged at 2 Hz, drawn at 10 fps: between rows the robots are interpolated.
    let runs = [("kinematic_pd", line_run(4.0, 2.0, 0.5, 0.3)), ("computed_torque", line_run(4.0, 2.0, 0.5, -0.3))];
    let o = AnimationOptions { fps: 10, size: (640, 400), ..Default::default() };
    let a = animation::render("line", &series(&runs), &o).unwrap().unwrap();
    let d = decode(&a.gif);
    assert_eq!(d.screens.len(), 41);
    let (upper, lower) = (d.index_of(colour_of("kinematic_pd")), d.index_of(colour_of("computed_torque")));
    let mut fronts = Vec::new();
    let mut centroids = Vec::new();
    let mut heights = Vec::new();
    // The legend's swatches have the colours too: look below the title and legend rows.
    let plot = |p: &(usize, usize)| p.1 > 90;
    for k in 0..d.screens.len() {
        let up: Vec<(usize, usize)> = d.pixels(k, upper).into_iter().filter(plot).collect();
        let low: Vec<(usize, usize)> = d.pixels(k, lower).into_iter().filter(plot).collect();
        assert!(!up.is_empty() && !low.is_empty(), "frame {k}: a robot is missing");
        fronts.push(up.iter().map(|p| p.0).max().unwrap());
        centroids.push(up.iter().map(|p| p.0 as f64).sum::<f64>() / up.len() as f64);
        let mean_y = |v: &[(usize, usize)]| v.iter().map(|p| p.1 as f64).sum::<f64>() / v.len() as f64;
        heights.push((mean_y(&up), mean_y(&low)));
    }
    for k in 1..fronts.len() {
        assert!(fronts[k] > fronts[k - 1], "front of the robot did not advance at frame {k}: {fronts:?}");
        assert!(centroids[k] > centroids[k - 1], "centroid did not advance at frame {k}: {centroids:?}");
    }
    // Constant speed: equal steps of the front, to a pixel or two of rounding.
    let steps: Vec<i64> = fronts.windows(2).map(|w| w[1] as i64 - w[0] as i64).collect();
    let (lo, hi) = (*steps.iter().min().unwrap(), *steps.iter().max().unwrap());
    assert!(hi - lo <= 2, "uneven steps {steps:?}");
    // The robot at +0.3 m is drawn above (smaller pixel y) the one at −0.3 m, at a fixed height.
    for (k, (u, l)) in heights.iter().enumerate() {
        assert!(u + 20.0 < *l, "frame {k}: {u} vs {l}");
        assert!((u - heights[0].0).abs() < 4.0, "frame {k}: the upper robot drifted from y {} to {u}", heights[0].0);
    }
}

/// The heading turns the body: a robot facing +x is wider than tall with its nose to the right
/// (the triangle's centroid lies towards its base, left of its box's middle); one facing +y is
/// taller than wide with its nose up (pixel rows grow downwards).
#[test]
fn body_points_along_the_heading() {
    // `(width, height, centroid − box middle)` of the body, in pixels.
    let shape = |th: f64| {
        // Standing still, so the trail is empty and only the body has the colour.
        let rows: Vec<LogRow> =
            (0..=10).map(|k| LogRow { t: k as f64 * 0.1, pose: [0.0, 0.0, th], ref_pose: [f64::NAN; 3], ..Default::default() }).collect();
        let runs = [("nn", rows)];
        let o = AnimationOptions { fps: 10, ..Default::default() };
        let d = decode(&animation::render("still", &series(&runs), &o).unwrap().unwrap().gif);
        let px: Vec<(usize, usize)> = d.pixels(0, d.index_of(colour_of("nn"))).into_iter().filter(|p| p.1 > 70).collect();
        assert!(px.len() > 50, "the body is drawn: {} pixels", px.len());
        let range = |f: fn(&(usize, usize)) -> usize| {
            let (lo, hi) = (px.iter().map(f).min().unwrap() as f64, px.iter().map(f).max().unwrap() as f64);
            let mean = px.iter().map(f).sum::<usize>() as f64 / px.len() as f64;
            (hi - lo, mean - 0.5 * (lo + hi))
        };
        let ((w, cx), (h, cy)) = (range(|p| p.0), range(|p| p.1));
        (w, h, (cx, cy))
    };
    let (w, h, (cx, _)) = shape(0.0);
    assert!(w > h, "facing +x: {w} × {h}");
    assert!(cx < -1.0, "facing +x, the nose is on the right: centroid {cx} px from the middle");
    let (w, h, (_, cy)) = shape(std::f64::consts::FRAC_PI_2);
    assert!(h > w, "facing +y: {w} × {h}");
    assert!(cy > 1.0, "facing +y, the nose is at the top: centroid {cy} px from the middle");
}

/// A run longer than `max_duration` × speed is played faster, at a round speed, within the
/// frame cap.
#[test]
fn long_runs_are_capped() {
    let runs = [("kinematic_pd", line_run(10.0, 50.0, 0.5, 0.2))];
    let o = AnimationOptions { fps: 10, max_duration: 2.0, size: (320, 240), ..Default::default() };
    let a = animation::render("long", &series(&runs), &o).unwrap().unwrap();
    assert_eq!(a.speed, 5.0);
    assert_eq!(a.frames, 21);
    assert!(a.frames <= (o.max_duration * f64::from(o.fps)) as usize + 1);
    assert_eq!(decode(&a.gif).screens.len(), 21);
    // At a speed that fits, the requested one is kept.
    let o = AnimationOptions { speed: 8.0, ..o };
    assert_eq!(animation::render("long", &series(&runs), &o).unwrap().unwrap().speed, 8.0);
}

/// The same input gives the same bytes; a different input different ones.
#[test]
fn rendering_is_deterministic() {
    let runs = [("kinematic_pd", line_run(2.0, 100.0, 0.5, 0.3)), ("my_kind", line_run(2.0, 100.0, 0.4, -0.2))];
    let o = AnimationOptions { size: (400, 300), ..Default::default() };
    let a = animation::render("det", &series(&runs), &o).unwrap().unwrap();
    let b = animation::render("det", &series(&runs), &o).unwrap().unwrap();
    assert!(a.gif == b.gif, "two renders of the same runs differ");
    let other = [("kinematic_pd", line_run(2.0, 100.0, 0.5, 0.31)), ("my_kind", line_run(2.0, 100.0, 0.4, -0.2))];
    assert!(animation::render("det", &series(&other), &o).unwrap().unwrap().gif != a.gif);
}

/// `write` puts `<scenario>_animation.gif` in the folder, a hostile name stays inside it, and
/// nothing is written when there is nothing to draw.
#[test]
fn files_and_nothing_to_draw() {
    let dir = tempfile::tempdir().unwrap();
    let runs = [("kinematic_pd", line_run(1.0, 100.0, 0.5, 0.3))];
    let o = AnimationOptions { size: (320, 240), ..Default::default() };
    let (path, a) = animation::write(&dir.path().join("figures"), "line", &series(&runs), &o).unwrap().unwrap();
    assert_eq!(path, dir.path().join("figures/line_animation.gif"));
    assert_eq!(std::fs::read(&path).unwrap(), a.gif);
    let (path, _) = animation::write(dir.path(), "../../evil name", &series(&runs), &o).unwrap().unwrap();
    assert_eq!(path.parent(), Some(dir.path()));
    assert!(path.file_name().unwrap().to_str().unwrap().ends_with("_animation.gif"));

    let empty = tempfile::tempdir().unwrap();
    let nan = [("nn", vec![LogRow { t: 0.0, pose: [f64::NAN; 3], ref_pose: [f64::NAN; 3], ..Default::default() }])];
    for s in [series(&nan), Vec::new()] {
        assert!(animation::write(&empty.path().join("x"), "none", &s, &o).unwrap().is_none());
    }
    assert!(!Path::new(&empty.path().join("x")).exists(), "nothing to draw, nothing written");
}

/// A bad option is an error naming it and its range, not a panic or a file.
#[test]
fn bad_options_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let runs = [("kinematic_pd", line_run(1.0, 100.0, 0.5, 0.3))];
    for (o, want) in [
        (AnimationOptions { fps: 0, ..Default::default() }, "fps = 0"),
        (AnimationOptions { speed: 0.0, ..Default::default() }, "speed = 0"),
        (AnimationOptions { size: (10_000, 540), ..Default::default() }, "240 to 4096"),
    ] {
        let e = animation::write(dir.path(), "line", &series(&runs), &o).unwrap_err().to_string();
        assert!(e.contains(want) && e.contains("line_animation.gif"), "{e}");
    }
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}
