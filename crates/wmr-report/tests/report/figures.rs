//! Figures: files, PNG content, SVG structure, decimation, hostile names and degenerate data.

use crate::common;

use std::collections::HashMap;
use std::path::Path;
use std::time::Instant;
use wmr_report::style::{self, Rgb};
use wmr_report::{file_stem, write_figures, write_figures_with, Figure, FigureKind, FigureOptions, LogRow, Series, MAX_POINTS_PER_SERIES};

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
    // The fixture's kinematic + PD is still 0.15 m off after the transient (the first 4 s),
    // visible at full scale: the trajectory gets no magnified panel. Velocity errors: two
    // panels and their zooms after the transient; posture errors: three and the log norm.
    let panels = |k: FigureKind| match k {
        FigureKind::Trajectory | FigureKind::Lyapunov => 1,
        FigureKind::VelocityErrors | FigureKind::PostureErrors => 4,
        FigureKind::NnWeights => 3,
        // Two fitted panels (lines cut where they leave the fitted axis) and the transient.
        FigureKind::Torques => 3,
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
            if matches!(f.kind, FigureKind::NnWeights | FigureKind::Torques) {
                // ‖V̂‖ and the transient's τ_L are dashed: many short polylines.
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
    assert_eq!(polyline_points(&k[&FigureKind::PostureErrors].svg, &unknown).len(), 1 + 4 * 2);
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

/// The y-axis tick labels of an SVG's panels, top to bottom, split where the labels' y pixel
/// jumps back up (a new panel).
fn texts_with_y(path: &Path) -> Vec<(String, f64, f64)> {
    let text = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    doc.descendants()
        .filter(|n| n.tag_name().name() == "text")
        .map(|n| {
            let x = n.attribute("x").and_then(|v| v.parse().ok()).unwrap_or(f64::NAN);
            let y = n.attribute("y").and_then(|v| v.parse().ok()).unwrap_or(f64::NAN);
            (n.text().unwrap_or("").trim().to_string(), x, y)
        })
        .collect()
}

#[test]
fn steady_state_views_zoom_log_and_magnify() {
    // One robot converging fast (errors ~1e-6 m after the transient): at full scale its path
    // lies on the reference, so the trajectory gets an "error ×k" panel.
    let runs = vec![("nn", common::circle_run(30.0, 100.0, 0.9, true)), ("computed_torque", common::circle_run(30.0, 100.0, 0.7, false))];
    let dir = tempfile::tempdir().unwrap();
    let figs = write_figures(dir.path(), "fast", &series(&runs)).unwrap();
    let k = by_kind(&figs);
    let traj = k[&FigureKind::Trajectory];
    let note = traj.notes.iter().find(|n| n.starts_with("error ×")).unwrap_or_else(|| panic!("no magnification: {:?}", traj.notes));
    let factor: f64 = note["error ×".len()..].split(':').next().unwrap().parse().unwrap();
    // The largest steady-state error (t ≥ 6 s, 20 % of 30 s), from the logs.
    let max_err = runs
        .iter()
        .flat_map(|(_, rows)| rows.iter().filter(|r| r.t >= 6.0))
        .map(|r| (r.pose[0] - r.ref_pose[0]).hypot(r.pose[1] - r.ref_pose[1]))
        .fold(0.0, f64::max);
    let size = 2.0 * common::RADIUS;
    // k·e is at most 5 % of the path's size and more than 2 % (a 1-2-5 step below 5 %).
    assert!(factor * max_err <= 0.05 * size * (1.0 + 1e-9) && factor * max_err > 0.02 * size, "k = {factor}, e = {max_err}");
    let first_digit = factor / 10f64.powf(factor.log10().floor());
    assert!([1.0, 2.0, 5.0].iter().any(|d| (first_digit - d).abs() < 1e-9), "k = {factor}");
    // Both panels draw each robot: one polyline each plus the legend swatch.
    let nn_colour = style::colours(["nn"])[0].hex();
    assert_eq!(polyline_points(&traj.svg, &nn_colour).len(), 3);
    let (_, texts) = svg_summary(&traj.svg);
    assert!(texts.iter().any(|t| t == "y [m], error magnified"), "{texts:?}");

    // Posture errors: the log panel of ‖(e_x, e_y)‖ with the transient's end marked.
    let (_, texts) = svg_summary(&k[&FigureKind::PostureErrors].svg);
    for want in ["‖(e_x, e_y)‖ [m], log", "transient end"] {
        assert!(texts.iter().any(|t| t == want), "missing {want:?}");
    }
    // Its ticks are powers of ten spanning the decades the error falls through.
    let ticks: Vec<String> = texts.iter().filter(|t| t.starts_with("10")).cloned().collect();
    assert!(ticks.len() >= 3, "{ticks:?}");

    // Velocity errors: zoom panels after the transient, whose own time axis starts there.
    let vel = k[&FigureKind::VelocityErrors];
    assert!(vel.notes.iter().any(|n| n.contains("t ≥ 6.000 s")), "{:?}", vel.notes);
    let (_, texts) = svg_summary(&vel.svg);
    assert!(texts.iter().any(|t| t == "e_v [m/s], zoom") && texts.iter().any(|t| t == "e_ω [rad/s], zoom"));
    // A zoomed axis has tick labels only from 6 s on: count "0" ticks per panel (only the
    // two full panels start at t = 0).
    let zeros = texts_with_y(&vel.svg).iter().filter(|(t, _, _)| t == "0").count();
    assert!(zeros >= 2, "{zeros}");

    // Torques: the big start is off the fitted axis, said so, and drawn on its own panel.
    let tq = k[&FigureKind::Torques];
    assert!(tq.notes.iter().any(|n| n.starts_with("τ_R axis fitted to t ≥ 6.000 s")), "{:?}", tq.notes);
    assert!(tq.notes.iter().any(|n| n.contains("at full range")), "{:?}", tq.notes);
}

#[test]
fn fitted_torque_axes_hold_the_steady_state_and_clip_the_rest() {
    let runs = vec![("computed_torque", common::circle_run(30.0, 100.0, 0.7, false))];
    let dir = tempfile::tempdir().unwrap();
    let figs = write_figures(dir.path(), "tq", &series(&runs)).unwrap();
    let tq = by_kind(&figs)[&FigureKind::Torques];
    let colour = style::colours(["computed_torque"])[0].hex();
    let lines = polyline_points(&tq.svg, &colour);
    // The first panel's solid lines (below the legend, above the second panel) stay inside
    // its plotting area: below the note drawn over the panel. (Unclipped, they would be
    // pinned to the panel's top edge, over the note.)
    let text = texts_with_y(&tq.svg);
    let note_y = text.iter().find(|(t, _, _)| t.starts_with("τ_R axis fitted")).unwrap().2;
    let next = text.iter().find(|(t, _, _)| t == "τ_L [N·m]").unwrap();
    let top_of_next_panel = next.2 - 150.0;
    let legend_y = text.iter().find(|(t, _, _)| t == "backstepping CT").unwrap().2;
    let first: Vec<&(f64, f64)> = lines.iter().flatten().filter(|p| p.1 > legend_y + 5.0 && p.1 < top_of_next_panel).collect();
    assert!(!first.is_empty());
    let lo = first.iter().fold(f64::MAX, |a, p| a.min(p.1));
    assert!(lo > note_y + 5.0, "a line reaches y = {lo} px, the note is at {note_y} px");
}

#[test]
fn transient_option_moves_the_zoom() {
    let runs = common::study(20.0, 100.0);
    let dir = tempfile::tempdir().unwrap();
    let figs = write_figures_with(dir.path(), "opt", &series(&runs), &FigureOptions { transient: Some(10.0) }).unwrap();
    let vel = by_kind(&figs)[&FigureKind::VelocityErrors];
    assert!(vel.notes.iter().any(|n| n.contains("t ≥ 10.00 s")), "{:?}", vel.notes);
    // No transient: no zoom panels, no fitted torques.
    let figs = write_figures_with(dir.path(), "none", &series(&runs), &FigureOptions { transient: Some(0.0) }).unwrap();
    assert!(figs.iter().all(|f| f.notes.iter().all(|n| !n.contains("zoom") && !n.contains("fitted"))));
}
