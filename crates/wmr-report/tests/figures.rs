//! Figures: files, PNG content, SVG structure, decimation, hostile names and degenerate data.

mod common;

use std::collections::HashMap;
use std::path::Path;
use std::time::Instant;
use wmr_report::style::{self, Rgb};
use wmr_report::{file_stem, write_figures, Figure, FigureKind, LogRow, Series, MAX_POINTS_PER_SERIES};

const WHITE: [u8; 3] = [255, 255, 255];

fn rgb(c: Rgb) -> [u8; 3] {
    [c.0, c.1, c.2]
}

fn series<'a>(runs: &'a [(&'static str, Vec<LogRow>)]) -> Vec<Series<'a>> {
    runs.iter().map(|(c, rows)| Series { controller: c, rows, signals: common::signals_of(c) }).collect()
}

fn by_kind(figs: &[Figure]) -> HashMap<FigureKind, &Figure> {
    figs.iter().map(|f| (f.kind, f)).collect()
}

/// Polylines per stroke colour (lower-case hex) and all text, of an SVG that must parse.
fn svg_summary(path: &Path) -> (HashMap<String, usize>, Vec<String>) {
    let text = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    let mut strokes = HashMap::new();
    let mut texts = Vec::new();
    for n in doc.descendants() {
        match n.tag_name().name() {
            "polyline" | "path" => *strokes.entry(n.attribute("stroke").unwrap_or("").to_ascii_lowercase()).or_insert(0) += 1,
            "text" => texts.push(n.text().unwrap_or("").trim().to_string()),
            _ => {}
        }
    }
    (strokes, texts)
}

#[test]
fn all_figures_are_written_with_sanitised_names() {
    let runs = common::study(20.0, 100.0);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("figs");
    let figs = write_figures(&out, "circle", &series(&runs)).unwrap();
    let kinds: Vec<FigureKind> = figs.iter().map(|f| f.kind).collect();
    // Every figure but the signals one: the study's controllers publish no signals beyond the NN's.
    let expected: Vec<FigureKind> = FigureKind::ALL.into_iter().filter(|k| *k != FigureKind::Signals).collect();
    assert_eq!(kinds, expected);
    for f in &figs {
        let stem = format!("circle_{}", f.kind.slug());
        assert_eq!(f.svg, out.join(format!("{stem}.svg")));
        assert_eq!(f.png, out.join(format!("{stem}.png")));
        assert!(f.svg.is_file() && f.png.is_file());
        assert!(f.title.starts_with("circle — "), "{}", f.title);
    }
    let k = by_kind(&figs);
    assert_eq!(k[&FigureKind::NnWeights].series, vec!["nn"]);
    assert_eq!(k[&FigureKind::Trajectory].series, vec!["kinematic_pd", "computed_torque", "nn"]);
    let leftovers: Vec<_> =
        std::fs::read_dir(&out).unwrap().filter_map(|e| e.ok()).filter(|e| e.path().extension().is_some_and(|x| x == "tmp")).collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}

#[test]
fn pngs_decode_and_show_every_series_and_text() {
    let runs = common::study(20.0, 100.0);
    let dir = tempfile::tempdir().unwrap();
    let figs = write_figures(dir.path(), "circle", &series(&runs)).unwrap();
    for f in &figs {
        let img = common::decode_png(&f.png);
        let name = f.png.display();
        assert!(img.width >= 800 && img.height >= 500, "{name}: {}×{}", img.width, img.height);
        // The plot area (below title and legend) is busy: grid, axes, lines, labels.
        let (w, h) = (img.width, img.height);
        let inked = img.count_not(WHITE, 0, 70, w, h);
        assert!(inked > w * h / 50, "{name}: only {inked} non-white pixels");
        assert!(img.distinct_colours(0, 0, w, h) > 40, "{name}: too few colours");
        // The title was rendered with the embedded font: dark antialiased pixels at the top.
        let title_ink = (0..32).flat_map(|y| (0..w).map(move |x| (x, y))).filter(|&(x, y)| img.at(x, y).iter().all(|&c| c < 120)).count();
        assert!(title_ink > 150, "{name}: title not drawn ({title_ink} dark pixels)");
        // Every drawn controller's colour appears (lines are drawn without antialiasing).
        for (c, colour) in f.series.iter().zip(style::colours(f.series.iter().map(String::as_str))) {
            let n = img.count_near(rgb(colour), 0);
            assert!(n > 200, "{name}: {c} ({}) has {n} pixels", colour.hex());
        }
    }
}

#[test]
fn svgs_parse_with_one_line_per_series_and_panel_and_a_legend() {
    let runs = common::study(20.0, 100.0);
    let dir = tempfile::tempdir().unwrap();
    let figs = write_figures(dir.path(), "circle", &series(&runs)).unwrap();
    // Panels per figure; each controller has one polyline per panel plus its legend swatch.
    let panels = |k: FigureKind| match k {
        FigureKind::Trajectory | FigureKind::Lyapunov => 1,
        FigureKind::VelocityErrors | FigureKind::Torques => 2,
        FigureKind::PostureErrors | FigureKind::NnWeights => 3,
        other => panic!("{other:?} is not drawn for the study's controllers"),
    };
    for f in &figs {
        let (strokes, texts) = svg_summary(&f.svg);
        let name = f.svg.display();
        for c in &f.series {
            assert!(texts.iter().any(|t| t == style::label(c)), "{name}: no legend label for {c}: {texts:?}");
        }
        let colours = style::colours(f.series.iter().map(String::as_str));
        for (c, colour) in f.series.iter().zip(colours) {
            let n = strokes.get(&colour.hex()).copied().unwrap_or(0);
            if f.kind == FigureKind::NnWeights {
                // ‖V̂‖ is dashed: many short polylines.
                assert!(n > panels(f.kind) + 1, "{name}: {c}: {n}");
            } else {
                assert_eq!(n, panels(f.kind) + 1, "{name}: {c}: {strokes:?}");
            }
        }
        for known in style::KNOWN {
            if !f.series.iter().any(|s| s == known.key) {
                assert!(!strokes.contains_key(&known.colour.hex()), "{name}: {} drawn but not listed", known.key);
            }
        }
        let fonts_ok = std::fs::read_to_string(&f.svg).unwrap().contains("font-family=\"DejaVu Sans, Verdana, sans-serif\"");
        assert!(fonts_ok, "{name}: SVG text must name a generic fallback family");
    }
    let traj = by_kind(&figs)[&FigureKind::Trajectory];
    let (strokes, texts) = svg_summary(&traj.svg);
    assert!(texts.iter().any(|t| t == "reference"));
    assert!(strokes.get(&style::REFERENCE.hex()).copied().unwrap_or(0) > 10, "reference is dashed");
    assert!(texts.iter().any(|t| t == "x [m]") && texts.iter().any(|t| t == "y [m]"));
    let (_, texts) = svg_summary(&by_kind(&figs)[&FigureKind::PostureErrors].svg);
    for unit in ["t [s]", "e_x [m]", "e_y [m]", "e_θ [rad]"] {
        assert!(texts.iter().any(|t| t == unit), "missing axis label {unit}");
    }
}

/// Pixel coordinates of the polyline with the given stroke in an SVG.
fn polyline_points(path: &Path, stroke: &str) -> Vec<Vec<(f64, f64)>> {
    let text = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    doc.descendants()
        .filter(|n| n.tag_name().name() == "polyline" && n.attribute("stroke").is_some_and(|s| s.eq_ignore_ascii_case(stroke)))
        .map(|n| {
            n.attribute("points")
                .unwrap_or("")
                .split_whitespace()
                .filter_map(|p| p.split_once(','))
                .map(|(x, y)| (x.parse().unwrap(), y.parse().unwrap()))
                .collect()
        })
        .collect()
}

#[test]
fn trajectory_has_equal_axis_scale() {
    // A reference circle of radius 1.5 m must come out round: same pixels per metre on x and y.
    let runs = vec![("nn", common::circle_run(70.0, 100.0, 0.9, true))];
    let dir = tempfile::tempdir().unwrap();
    let figs = write_figures(dir.path(), "round", &series(&runs)).unwrap();
    let traj = by_kind(&figs)[&FigureKind::Trajectory];
    // The robot's path over the last 35 s: converged, and more than one lap (31.4 s).
    let lines = polyline_points(&traj.svg, &style::KNOWN[2].colour.hex());
    let data = lines.iter().max_by_key(|l| l.len()).unwrap();
    let tail = &data[data.len() / 2..];
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in tail {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    let ratio = (x1 - x0) / (y1 - y0);
    assert!((ratio - 1.0).abs() < 0.02, "circle drawn {:.1} × {:.1} px", x1 - x0, y1 - y0);
}

#[test]
fn long_runs_are_decimated_and_fast() {
    // 120 s × 1 kHz, three controllers.
    let runs = common::study(120.0, 1000.0);
    let dir = tempfile::tempdir().unwrap();
    let start = Instant::now();
    let figs = write_figures(dir.path(), "long", &series(&runs)).unwrap();
    let per_figure = start.elapsed().as_secs_f64() / figs.len() as f64;
    eprintln!("{:.0} ms per figure (SVG + PNG), this profile", per_figure * 1e3);
    for f in &figs {
        for colour in style::colours(f.series.iter().map(String::as_str)) {
            for line in polyline_points(&f.svg, &colour.hex()) {
                assert!(line.len() <= MAX_POINTS_PER_SERIES, "{}: {} points", f.svg.display(), line.len());
            }
        }
    }
    // Generous bound: the test profile is optimised; release is several times faster.
    assert!(per_figure < 3.0, "{per_figure:.2} s per figure");
}

#[test]
fn gaps_open_loop_runs_and_missing_nn_data() {
    // Open-loop runs: e_c is NaN throughout; no NN data; a NaN hole in the middle of a pose.
    let mut rows = common::circle_run(10.0, 100.0, 0.5, false);
    for r in &mut rows {
        r.e_c = [f64::NAN; 2];
        r.v_c = [f64::NAN; 2];
    }
    for r in &mut rows[300..320] {
        r.pose[0] = f64::NAN;
        r.error = [f64::INFINITY; 3];
    }
    let runs = vec![("open_loop", rows)];
    let dir = tempfile::tempdir().unwrap();
    let figs = write_figures(dir.path(), "open", &series(&runs)).unwrap();
    let kinds: Vec<FigureKind> = figs.iter().map(|f| f.kind).collect();
    assert_eq!(kinds, vec![FigureKind::Trajectory, FigureKind::PostureErrors, FigureKind::Torques, FigureKind::Lyapunov]);
    // The hole splits the robot's path (and each error panel) into two polylines.
    let k = by_kind(&figs);
    let unknown = style::EXTRA[0].hex();
    assert_eq!(polyline_points(&k[&FigureKind::Trajectory].svg, &unknown).len(), 1 + 2);
    assert_eq!(polyline_points(&k[&FigureKind::PostureErrors].svg, &unknown).len(), 1 + 3 * 2);
}

#[test]
fn degenerate_inputs_do_not_panic() {
    let dir = tempfile::tempdir().unwrap();
    assert!(write_figures(dir.path(), "empty", &[]).unwrap().is_empty());
    let none: Vec<LogRow> = Vec::new();
    let one = vec![LogRow { t: 0.0, v1: 1.0, ..Default::default() }];
    let flat: Vec<LogRow> = (0..100).map(|k| LogRow { t: f64::from(k) * 0.01, ..Default::default() }).collect();
    let nan: Vec<LogRow> = (0..100).map(|_| LogRow { t: f64::NAN, pose: [f64::NAN; 3], ..Default::default() }).collect();
    let huge: Vec<LogRow> =
        (0..100).map(|k| LogRow { t: f64::from(k), pose: [1e300 * f64::from(k), -1e300, 0.0], v1: 1e300, ..Default::default() }).collect();
    let tiny: Vec<LogRow> = (0..100).map(|k| LogRow { t: f64::from(k), v1: 1e-300 * f64::from(k + 1), ..Default::default() }).collect();
    for rows in [&none, &one, &flat, &nan, &huge, &tiny] {
        let figs = write_figures(dir.path(), "odd", &[Series { controller: "x", rows, signals: &[] }]).unwrap();
        for f in &figs {
            assert!(f.svg.is_file() && f.png.is_file());
        }
    }
}

#[test]
fn hostile_scenario_names_stay_in_the_output_folder() {
    let runs = common::study(5.0, 50.0);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    for name in ["../../escape", "/etc/passwd", "a/b\\c", "<script>alert(1)</script>", "", "..", "con\0"] {
        let figs = write_figures(&out, name, &series(&runs)).unwrap();
        assert!(!figs.is_empty());
        for f in &figs {
            for p in [&f.svg, &f.png] {
                assert_eq!(p.parent(), Some(out.as_path()), "{name:?} -> {}", p.display());
                let stem = p.file_stem().unwrap().to_str().unwrap();
                assert_eq!(stem, file_stem(name, f.kind));
                assert!(stem.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-'), "{stem}");
            }
        }
        // The name is drawn as text, escaped in the SVG.
        let svg = std::fs::read_to_string(&figs[0].svg).unwrap();
        assert!(!svg.contains("<script>"));
        roxmltree::Document::parse(&svg).unwrap();
    }
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "nothing written outside out/");
}

#[test]
fn unknown_controllers_get_palette_colours_in_order() {
    let runs = vec![
        ("mine", common::circle_run(5.0, 50.0, 0.5, false)),
        ("nn", common::circle_run(5.0, 50.0, 0.9, true)),
        ("yours", common::circle_run(5.0, 50.0, 0.7, false)),
    ];
    let dir = tempfile::tempdir().unwrap();
    let figs = write_figures(dir.path(), "mixed", &series(&runs)).unwrap();
    let traj = by_kind(&figs)[&FigureKind::Trajectory];
    let img = common::decode_png(&traj.png);
    for colour in [style::EXTRA[0], style::KNOWN[2].colour, style::EXTRA[1]] {
        assert!(img.count_near(rgb(colour), 0) > 100, "{}", colour.hex());
    }
    let (_, texts) = svg_summary(&traj.svg);
    assert!(texts.iter().any(|t| t == "mine") && texts.iter().any(|t| t == "yours") && texts.iter().any(|t| t == "NN inverse model"));
}
