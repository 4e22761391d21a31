//! The population study's figures: box plots across replicates and the Pareto figure.

use crate::common;

use std::path::Path;
use wmr_report::style;
use wmr_report::{
    file_stem, pareto_optimal, write_boxplots, write_pareto, BoxStats, FigureKind, Front, MetricSamples, ParetoPanel, ParetoPoint,
};

/// All `<text>` contents of an SVG that must parse.
fn texts(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    doc.descendants().filter(|n| n.tag_name().name() == "text").map(|n| n.text().unwrap_or("").trim().to_string()).collect()
}

/// `(text, y)` of every `<text>`.
fn texts_y(path: &Path) -> Vec<(String, f64)> {
    let text = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    doc.descendants()
        .filter(|n| n.tag_name().name() == "text")
        .map(|n| (n.text().unwrap_or("").trim().to_string(), n.attribute("y").and_then(|v| v.parse().ok()).unwrap_or(f64::NAN)))
        .collect()
}

fn samples(label: &str, log: bool, groups: &[(&str, Vec<f64>)]) -> MetricSamples {
    MetricSamples { label: label.into(), log_scale: log, groups: groups.iter().map(|(c, v)| (c.to_string(), v.clone())).collect() }
}

fn ramp(n: usize, scale: f64) -> Vec<f64> {
    (1..=n).map(|k| scale * k as f64).collect()
}

#[test]
fn box_statistics_match_the_closed_form() {
    // 1..=10: type-7 quartiles at h = 9p → 3.25, 5.5, 7.75; IQR 4.5, fences −3.5 and 14.5.
    let b = BoxStats::of(&ramp(10, 1.0)).unwrap();
    assert_eq!(b.quartiles, [3.25, 5.5, 7.75]);
    assert_eq!(b.whiskers, [1.0, 10.0]);
    assert!(b.outliers.is_empty());
    assert_eq!(b.mean, 5.5);
    // An outlier on each side, non-finite values ignored.
    let mut v = ramp(10, 1.0);
    v.extend([-20.0, 40.0, f64::NAN, f64::INFINITY]);
    let b = BoxStats::of(&v).unwrap();
    assert_eq!(b.n, 12);
    assert_eq!(b.whiskers, [1.0, 10.0]);
    assert_eq!(b.outliers, vec![-20.0, 40.0]);
    assert!(BoxStats::of(&[f64::NAN]).is_none() && BoxStats::of(&[]).is_none());
    let one = BoxStats::of(&[2.0]).unwrap();
    assert_eq!((one.quartiles, one.whiskers), ([2.0; 3], [2.0; 2]));
}

#[test]
fn boxplots_are_written_with_every_label_and_log_axes_when_asked() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("figs");
    let groups =
        [("kinematic_pd", ramp(20, 0.001)), ("computed_torque", ramp(20, 0.002)), ("nn", ramp(20, 0.0005)), ("mine", ramp(20, 0.003))];
    let metrics = [samples("RMS error [m]", false, &groups), samples("effort [N²m²s]", true, &groups)];
    let fig = write_boxplots(&out, "circle", &metrics).unwrap().expect("a figure");
    assert_eq!(fig.kind, FigureKind::BoxPlots);
    assert_eq!(fig.svg, out.join("circle_boxplots.svg"));
    assert_eq!(fig.png, out.join("circle_boxplots.png"));
    assert!(fig.svg.is_file() && fig.png.is_file());
    assert_eq!(fig.series, vec!["kinematic_pd", "computed_torque", "nn", "mine"]);
    let t = texts(&fig.svg);
    for (c, _) in &groups {
        // Once per panel.
        assert_eq!(t.iter().filter(|x| *x == style::label(c)).count(), 2, "{c}: {t:?}");
    }
    assert!(t.iter().any(|x| x == "RMS error [m]") && t.iter().any(|x| x == "effort [N²m²s]"));
    // The log panel's ticks are powers of ten; the linear one's are plain decimals.
    assert!(t.iter().any(|x| x.starts_with("10⁻")), "{t:?}");
    assert!(t.iter().any(|x| x == "0.02" || x == "0.020"), "{t:?}");
    let img = common::decode_png(&fig.png);
    for colour in style::colours(fig.series.iter().map(String::as_str)) {
        assert!(img.count_near([colour.0, colour.1, colour.2], 0) > 100, "{}", colour.hex());
    }
    // A linear-only figure has no power-of-ten tick.
    let lin = write_boxplots(&out, "lin", &metrics[..1]).unwrap().unwrap();
    assert!(!texts(&lin.svg).iter().any(|x| x.contains("10⁻")));
}

#[test]
fn boxplots_drop_what_they_cannot_draw() {
    let dir = tempfile::tempdir().unwrap();
    assert!(write_boxplots(dir.path(), "none", &[]).unwrap().is_none());
    let nan = samples("nan [m]", false, &[("nn", vec![f64::NAN; 5])]);
    let nonpositive = samples("log [m]", true, &[("nn", vec![0.0, -1.0])]);
    assert!(write_boxplots(dir.path(), "nan", &[nan.clone(), nonpositive.clone()]).unwrap().is_none());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "nothing written for nothing to draw");
    // A drawable panel beside them: one panel only, with notes on the dropped values.
    let mixed = samples("mixed [m]", true, &[("nn", vec![0.0, -1.0, 0.01, 0.02, f64::NAN]), ("computed_torque", vec![f64::NAN])]);
    let fig = write_boxplots(dir.path(), "some", &[nan, mixed]).unwrap().unwrap();
    let t = texts(&fig.svg);
    assert!(!t.iter().any(|x| x == "nan [m]") && t.iter().any(|x| x == "mixed [m]"));
    assert_eq!(fig.series, vec!["nn"]);
    assert!(fig.notes.iter().any(|n| n.contains("2 value(s) ≤ 0 not shown")), "{:?}", fig.notes);
    assert!(fig.notes.iter().any(|n| n.contains("no finite value for backstepping CT")), "{:?}", fig.notes);
}

#[test]
fn eighteen_controllers_keep_apart_labels() {
    let names: Vec<String> = style::KNOWN.iter().chain(&style::VARIANTS).map(|k| k.key.to_string()).chain(["extra".to_string()]).collect();
    assert_eq!(names.len(), 18);
    let groups: Vec<(&str, Vec<f64>)> = names.iter().enumerate().map(|(i, n)| (n.as_str(), ramp(10, 0.001 * (i + 1) as f64))).collect();
    let dir = tempfile::tempdir().unwrap();
    let fig = write_boxplots(dir.path(), "many", &[samples("RMS error [m]", false, &groups)]).unwrap().unwrap();
    let t = texts_y(&fig.svg);
    let mut ys: Vec<f64> = names.iter().map(|n| t.iter().find(|(x, _)| x == style::label(n)).unwrap_or_else(|| panic!("{n}")).1).collect();
    // In the given order, top to bottom, at least a 14 px font's height apart.
    assert!(ys.windows(2).all(|w| w[1] - w[0] >= 20.0), "{ys:?}");
    ys.dedup();
    assert_eq!(ys.len(), 18);
    // The variants' fixed labels.
    for want in
        ["CT (identified model)", "NN untrained", "NN trained on nominal robot", "NN offline only", "NN no robust term", "NN no e-mod"]
    {
        assert!(t.iter().any(|(x, _)| x == want), "{want}");
    }
}

fn sweep(controller: &str, effort: f64, error: f64) -> Front {
    let points = [0.25, 0.5, 1.0, 2.0, 4.0]
        .into_iter()
        .map(|g: f64| ParetoPoint { effort: effort * g, error: error / g.sqrt() + 1e-3 * g * g, gain_scale: g })
        .collect();
    Front { controller: controller.into(), points }
}

#[test]
fn pareto_optimal_points() {
    let p = |effort, error| ParetoPoint { effort, error, gain_scale: 1.0 };
    // Brute force against the definition on a grid of points.
    let pts: Vec<ParetoPoint> = (0..30).map(|k| p(((k * 7) % 11) as f64 + 1.0, ((k * 5) % 13) as f64 + 1.0)).collect();
    let opt = pareto_optimal(&pts);
    for (i, a) in pts.iter().enumerate() {
        let dominated = pts.iter().any(|b| b.effort <= a.effort && b.error <= a.error && (b.effort < a.effort || b.error < a.error));
        assert_eq!(opt[i], !dominated, "{a:?}");
    }
    assert!(opt.iter().any(|o| *o) && opt.iter().any(|o| !*o));
    assert_eq!(pareto_optimal(&[p(f64::NAN, 0.0), p(1.0, 1.0)]), vec![false, true]);
}

#[test]
fn pareto_figure_has_panels_legend_budget_and_default_gains() {
    let dir = tempfile::tempdir().unwrap();
    let mut nn = sweep("nn", 80.0, 0.01);
    nn.points.push(ParetoPoint { effort: f64::NAN, error: 0.1, gain_scale: 8.0 });
    nn.points.push(ParetoPoint { effort: 10.0, error: 0.0, gain_scale: 0.1 });
    let panels = vec![
        ParetoPanel {
            scenario: "eight".into(),
            fronts: vec![sweep("computed_torque", 50.0, 0.02), nn],
            budget: Some(60.0),
            ..Default::default()
        },
        ParetoPanel { scenario: "line".into(), fronts: vec![sweep("kinematic_pd", 30.0, 0.03)], budget: None, ..Default::default() },
        ParetoPanel { scenario: "empty".into(), fronts: vec![Front { controller: "mpc".into(), points: vec![] }], ..Default::default() },
    ];
    let fig = write_pareto(dir.path(), &panels).unwrap().unwrap();
    assert_eq!(fig.kind, FigureKind::Pareto);
    assert_eq!(fig.svg, dir.path().join("pareto.svg"));
    assert!(fig.png.is_file());
    assert_eq!(fig.series, vec!["computed_torque", "nn", "kinematic_pd"]);
    let svg = std::fs::read_to_string(&fig.svg).unwrap();
    let t = texts(&fig.svg);
    for c in &fig.series {
        assert_eq!(t.iter().filter(|x| *x == style::label(c)).count(), 1, "legend once: {c}");
    }
    assert!(!t.iter().any(|x| x.contains("MPC")), "an empty front is not drawn");
    assert_eq!(t.iter().filter(|x| *x == "budget").count(), 1);
    assert!(t.iter().any(|x| x.starts_with("scenario: eight;")) && t.iter().any(|x| x == "scenario: line"), "{t:?}");
    assert!(!t.iter().any(|x| x.contains("scenario: empty")));
    assert_eq!(t.iter().filter(|x| x.starts_with("control effort")).count(), 2, "two panels");
    assert!(t.iter().any(|x| x.starts_with("10")), "log ticks: {t:?}");
    assert!(fig.notes.iter().any(|n| n.contains("2 point(s)")), "{:?}", fig.notes);
    // One black ring per front at gain scale 1, plus the legend's.
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let rings = doc
        .descendants()
        .filter(|n| n.tag_name().name() == "circle" && n.attribute("r") == Some("9") && n.attribute("stroke") == Some("#000000"))
        .count();
    assert_eq!(rings, 3 + 1);
    // Filled markers: the optimal points of each front in its colour.
    let ct = style::colours(["computed_torque"])[0].hex().to_ascii_uppercase();
    let filled_ct = doc
        .descendants()
        .filter(|n| n.tag_name().name() == "circle" && n.attribute("fill").is_some_and(|f| f.eq_ignore_ascii_case(&ct)))
        .count();
    let opt = pareto_optimal(&sweep("computed_torque", 50.0, 0.02).points).iter().filter(|o| **o).count();
    assert_eq!(filled_ct, opt + 1, "optimal points plus the legend's dot");
    assert!(write_pareto(dir.path(), &[]).unwrap().is_none());
    assert!(write_pareto(dir.path(), &panels[2..]).unwrap().is_none());
}

#[test]
fn hostile_strings_in_study_figures_are_text() {
    let evil = "<script>alert(1)</script>";
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let fig = write_boxplots(&out, "../../x", &[samples(evil, false, &[(evil, vec![1.0, 2.0])])]).unwrap().unwrap();
    assert_eq!(fig.svg.parent(), Some(out.as_path()));
    assert_eq!(fig.svg.file_stem().unwrap().to_str().unwrap(), file_stem("../../x", FigureKind::BoxPlots));
    let fig2 = write_pareto(&out, &[ParetoPanel { scenario: evil.into(), fronts: vec![sweep(evil, 1.0, 1.0)], ..Default::default() }])
        .unwrap()
        .unwrap();
    for f in [&fig, &fig2] {
        let svg = std::fs::read_to_string(&f.svg).unwrap();
        assert!(!svg.contains("<script>"));
        assert!(texts(&f.svg).iter().any(|t| t.contains(evil)), "the text is drawn, escaped");
    }
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}
