//! Forest plots and the report's first screen.
//!
//! - The numbers a forest plot carries are the comparisons' own, and each interval, point and
//!   margin band is drawn where one linear axis puts it (the SVG's `<metadata>` against its
//!   `<rect>`s).
//! - Headless Chromium (skipped without Chromium unless `WMR_REQUIRE_CHROMIUM=1`): at
//!   1280×800 the forest plot and every claim's outcome lie inside the first viewport; at
//!   390 px no element of the main text is wider than the viewport; the page prints to a PDF.
//!   A page made wrong on purpose fails the same checks.
//! - `default_report_first_screen` (ignored; `.ci/run` runs it on the smoke run's output with
//!   `WMR_DEFAULT_REPORT`): the same on the default `wmr compare` report, and every forest plot
//!   against its `verdicts.json`.

use crate::common;
use crate::report::{chromium_or_skip, console_lines, run_chromium};
use std::path::{Path, PathBuf};
use wmr_report::{
    outcome_colour, write_figures, write_forest, write_report, Claim, Comparison, ForestOptions, LogRow, Outcome, Report, ScenarioReport,
    Series, Verdict,
};

fn comparison(scenario: &str, opponent: &str, claim: Claim, diff: f64, half: f64, margin: f64, outcome: Outcome) -> Comparison {
    Comparison {
        scenario: scenario.into(),
        subject: "nn".into(),
        opponent: opponent.into(),
        claim,
        subject_mean: 0.02 + diff,
        opponent_mean: 0.02,
        diff_mean: diff,
        ci_low: diff - half,
        ci_high: diff + half,
        confidence: 0.99,
        margin,
        n: 20,
        replicates: 20,
        subject_completed: 20,
        opponent_completed: 20,
        outcome,
        ..Default::default()
    }
}

/// Six claims shaped like the default study's: one opponent on three scenarios; ten opponents
/// on three scenarios with every outcome, a comparison without an interval and one decided by
/// failures; non-inferiority ones.
pub fn verdicts() -> Vec<Verdict> {
    use Outcome::*;
    let scen = ["study_line", "study_eight", "study_disturbed"];
    let one = |id: &str, title: &str, claim: Claim, diffs: [f64; 3]| Verdict {
        id: id.into(),
        title: title.into(),
        claim: format!("{title}, in full"),
        outcome: Reproduced,
        evidence: "3 comparisons: reproduced 3".into(),
        setup: "`nn` against `computed_torque`.".into(),
        scope: "Scope: 20 replicates per scenario.".into(),
        comparisons: scen.iter().zip(diffs).map(|(s, d)| comparison(s, "computed_torque", claim, d, 2.5e-3, 2e-3, Reproduced)).collect(),
        forest: None,
    };
    let opponents = [
        "kinematic_pd",
        "computed_torque",
        "computed_torque_pi",
        "adaptive_computed_torque",
        "dynamic_feedback_linearization",
        "sliding_mode",
        "ramsete",
        "nn_gain_tuning",
        "mpc",
        "computed_torque_identified",
    ];
    let mut every = Vec::new();
    for (k, s) in scen.iter().enumerate() {
        for (j, o) in opponents.iter().enumerate() {
            let d = -0.02 + 0.003 * j as f64 + 0.004 * k as f64;
            let outcome = stats_outcome(d, 1.5e-3, 1e-3, Claim::Lower);
            every.push(comparison(s, o, Claim::Lower, d, 1.5e-3, 1e-3, outcome));
        }
    }
    every[4].ci_low = f64::NAN;
    every[4].ci_high = f64::NAN;
    every[4].outcome = Inconclusive;
    every[7].by_failures = true;
    every[7].outcome = Refuted;
    vec![
        one("claim_1", "1. NN vs computed torque (the paper's claim)", Claim::Lower, [-0.0207, -0.0158, -0.0312]),
        Verdict {
            id: "claim_1_extension".into(),
            title: "1 (extension). NN vs every other controller".into(),
            claim: "1 (extension), in full".into(),
            outcome: Refuted,
            evidence: "30 comparisons".into(),
            setup: "`nn` against every other row.".into(),
            scope: "Scope: 20 replicates per scenario.".into(),
            comparisons: every,
            forest: None,
        },
        one("claim_2_untrained", "2. An untrained NN is no worse than computed torque", Claim::NotHigher, [-0.02, -0.015, -0.03]),
        one("claim_2_other_robot", "2. An NN trained on the nominal robot is no worse", Claim::NotHigher, [-0.02, -0.015, -0.03]),
        Verdict {
            id: "claim_3a".into(),
            title: "3a. Online gain tuning beats the default gains".into(),
            outcome: Reproduced,
            scope: "Scope: 32 trajectories.".into(),
            comparisons: ["line", "circle", "figure_eight", "waypoints"]
                .iter()
                .map(|f| comparison(&format!("trajectories: {f}"), "computed_torque", Claim::Lower, -0.015, 4e-3, 2e-3, Reproduced))
                .collect(),
            ..Default::default()
        },
        Verdict {
            id: "claim_3b".into(),
            title: "3b. Online gain tuning is no worse than offline tuning".into(),
            outcome: Refuted,
            scope: "Scope: 32 trajectories.".into(),
            comparisons: ["line", "circle", "figure_eight", "waypoints"]
                .iter()
                .map(|f| comparison(&format!("trajectories: {f}"), "computed_torque_tuned", Claim::NotHigher, 4.5e-3, 1e-3, 1e-3, Refuted))
                .collect(),
            ..Default::default()
        },
    ]
}

fn stats_outcome(d: f64, half: f64, margin: f64, claim: Claim) -> Outcome {
    wmr_sim::stats::decide(d - half, d + half, margin, claim)
}

/// One `<row>` of a forest plot's metadata: its attributes.
#[derive(Debug)]
struct MetaRow(std::collections::HashMap<String, String>);

impl MetaRow {
    fn s(&self, k: &str) -> &str {
        self.0.get(k).unwrap_or_else(|| panic!("metadata row has no {k}: {self:?}"))
    }
    fn f(&self, k: &str) -> f64 {
        self.s(k).parse().unwrap_or_else(|e| panic!("{k}={}: {e}", self.s(k)))
    }
    fn px(&self, k: &str) -> Option<f64> {
        let v: i64 = self.s(k).parse().unwrap();
        (v != i64::from(i32::MIN)).then_some(v as f64)
    }
}

struct ForestSvg {
    scale: f64,
    rows: Vec<MetaRow>,
    /// (x, y, width, height, fill) of every `<rect>`.
    rects: Vec<(f64, f64, f64, f64, String)>,
    size: (f64, f64),
}

fn read_forest(path: &Path) -> ForestSvg {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let doc = roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let root = doc.root_element();
    let num = |n: roxmltree::Node, k: &str| n.attribute(k).and_then(|v| v.parse::<f64>().ok()).unwrap_or(f64::NAN);
    let meta = root.children().find(|n| n.has_tag_name("metadata")).unwrap_or_else(|| panic!("{}: no <metadata>", path.display()));
    assert_eq!(meta.attribute("id"), Some("wmr-forest"));
    let scale = meta.children().find(|n| n.has_tag_name("axis")).map(|n| num(n, "scale")).unwrap();
    let rows = meta
        .children()
        .filter(|n| n.has_tag_name("row"))
        .map(|n| MetaRow(n.attributes().map(|a| (a.name().to_string(), a.value().to_string())).collect()))
        .collect();
    let rects = root
        .descendants()
        .filter(|n| n.has_tag_name("rect"))
        .map(|n| (num(n, "x"), num(n, "y"), num(n, "width"), num(n, "height"), n.attribute("fill").unwrap_or("").to_uppercase()))
        .collect();
    ForestSvg { scale, rows, rects, size: (num(root, "width"), num(root, "height")) }
}

fn same(a: f64, b: f64) -> bool {
    (a.is_nan() && b.is_nan()) || a == b || (a - b).abs() <= 2.0 * f64::EPSILON * a.abs().max(b.abs())
}

/// Checks the drawing of `svg` against its metadata: one linear axis (fitted on the first
/// row's interval ends) puts every point, interval end and margin edge within 1 px of where it
/// was drawn; each interval is a `<rect>` in its outcome's colour spanning it, each margin a
/// grey band spanning ±margin. Returns the number of rows checked.
fn check_drawing(svg: &ForestSvg, name: &str) -> usize {
    let s = svg.scale;
    // The axis from the two drawn values furthest apart (pixels are whole numbers).
    let mut drawn: Vec<(f64, f64)> = Vec::new();
    for r in &svg.rows {
        for (k, v) in [("x-low", r.f("low")), ("x-high", r.f("high")), ("x-margin-low", -r.f("margin")), ("x-margin-high", r.f("margin"))] {
            if let Some(px) = r.px(k) {
                drawn.push((s * v, px));
            }
        }
    }
    let lo = drawn.iter().copied().min_by(|p, q| p.0.total_cmp(&q.0)).expect("a drawn value");
    let hi = drawn.iter().copied().max_by(|p, q| p.0.total_cmp(&q.0)).unwrap();
    let b = (hi.1 - lo.1) / (hi.0 - lo.0);
    let a = lo.1 - b * lo.0;
    let at = |v: f64| a + b * s * v;
    for r in &svg.rows {
        let y = r.f("y");
        for (k, v) in [
            ("x-diff", r.f("diff")),
            ("x-low", r.f("low")),
            ("x-high", r.f("high")),
            ("x-margin-low", -r.f("margin")),
            ("x-margin-high", r.f("margin")),
        ] {
            if let Some(px) = r.px(k) {
                assert!(
                    (px - at(v)).abs() <= 1.5,
                    "{name}: {k} of {} vs {} drawn at {px}, the axis puts {v} at {}",
                    r.s("scenario"),
                    r.s("opponent"),
                    at(v)
                );
            }
        }
        if let (Some(lo), Some(hi)) = (r.px("x-low"), r.px("x-high")) {
            let colour = match r.s("outcome") {
                "reproduced" => outcome_colour(Outcome::Reproduced),
                "refuted" => outcome_colour(Outcome::Refuted),
                _ => outcome_colour(Outcome::Inconclusive),
            }
            .hex()
            .to_uppercase();
            let bar = svg.rects.iter().any(|(x, ry, w, h, fill)| {
                *fill == colour && (x - lo).abs() <= 1.0 && (x + w - hi).abs() <= 1.0 && (ry + h / 2.0 - y).abs() <= 2.0
            });
            assert!(bar, "{name}: no {colour} bar over [{lo}, {hi}] at y {y} for {} vs {}", r.s("scenario"), r.s("opponent"));
        }
        let (ml, mh) = (r.px("x-margin-low").unwrap(), r.px("x-margin-high").unwrap());
        let band = svg
            .rects
            .iter()
            .any(|(x, ry, w, h, fill)| fill == "#DDDDDD" && (x - ml).abs() <= 1.0 && (x + w - mh).abs() <= 1.0 && *ry <= y && ry + h >= y);
        assert!(band, "{name}: no margin band over [{ml}, {mh}] at y {y}");
    }
    svg.rows.len()
}

#[test]
fn forest_rows_equal_the_comparisons_and_are_drawn_where_the_axis_says() {
    let dir = tempfile::tempdir().unwrap();
    let vs = verdicts();
    for v in &vs {
        let f = write_forest(dir.path(), &format!("forest_{}", v.id), &[v], &ForestOptions::default()).unwrap().unwrap();
        assert_eq!(f.svg, dir.path().join(format!("forest_{}.svg", v.id)));
        let svg = read_forest(&f.svg);
        assert_eq!(svg.scale, 1e3);
        assert_eq!(svg.rows.len(), v.comparisons.len(), "{}", v.id);
        for (r, c) in svg.rows.iter().zip(&v.comparisons) {
            assert_eq!((r.s("group"), r.s("scenario"), r.s("opponent")), (v.id.as_str(), c.scenario.as_str(), c.opponent.as_str()));
            assert_eq!(r.s("outcome"), c.outcome.label());
            assert_eq!(r.s("claim"), if c.claim == Claim::NotHigher { "not_higher" } else { "lower" });
            for (k, want) in [("diff", c.diff_mean), ("low", c.ci_low), ("high", c.ci_high), ("margin", c.margin)] {
                assert!(same(r.f(k), want), "{}: {k} {} vs {want}", v.id, r.f(k));
            }
        }
        check_drawing(&svg, &v.id);
        let png = common::decode_png(&f.png);
        assert_eq!((png.width as f64, png.height as f64), svg.size);
        let o = outcome_colour(v.outcome);
        assert!(png.count_near([o.0, o.1, o.2], 8) > 50, "{}: the outcome's colour is hardly in the PNG", v.id);
    }
    // Every claim on one axis: rows in order, a heading per claim.
    let all: Vec<&Verdict> = vs.iter().collect();
    let f = write_forest(dir.path(), "forest", &all, &ForestOptions::default()).unwrap().unwrap();
    let svg = read_forest(&f.svg);
    assert_eq!(svg.rows.len(), vs.iter().map(|v| v.comparisons.len()).sum::<usize>());
    assert_eq!(check_drawing(&svg, "forest"), 47);
    assert!(
        f.notes.iter().any(|n| n.contains("without an interval")) && f.notes.iter().any(|n| n.contains("failed runs")),
        "{:?}",
        f.notes
    );
}

#[test]
fn a_misdrawn_row_is_caught() {
    // The negative control of the drawing check: move one interval's metadata by 5 px.
    let dir = tempfile::tempdir().unwrap();
    let v = &verdicts()[0];
    let f = write_forest(dir.path(), "forest_x", &[v], &ForestOptions::default()).unwrap().unwrap();
    let mut svg = read_forest(&f.svg);
    let x: i64 = svg.rows[1].s("x-high").parse().unwrap();
    svg.rows[1].0.insert("x-high".into(), (x + 5).to_string());
    let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| check_drawing(&svg, "moved")));
    assert!(caught.is_err(), "a 5 px error went unnoticed");
}

#[test]
fn forest_of_verdicts_without_comparisons_is_none() {
    let dir = tempfile::tempdir().unwrap();
    let v = Verdict { id: "empty".into(), ..Default::default() };
    assert!(write_forest(dir.path(), "forest_empty", &[&v], &ForestOptions::default()).unwrap().is_none());
    assert!(!dir.path().join("forest_empty.svg").exists());
}

// ---------------------------------------------------------------------------------------------
// The first screen, in Chromium

/// A report shaped like the default study's: six claims with their forest plots, one scenario.
fn write_synthetic_report(dir: &Path, runs: &[(&'static str, Vec<LogRow>)]) -> PathBuf {
    let fig = dir.join("figures");
    let mut vs = verdicts();
    for v in &mut vs {
        v.forest = write_forest(&fig, &format!("forest_{}", v.id), &[&*v], &ForestOptions::default()).unwrap();
    }
    let series: Vec<Series> = runs.iter().map(|(c, rows)| Series { controller: c, rows, signals: common::signals_of(c) }).collect();
    let figures = write_figures(&fig, "circle", &series).unwrap();
    let report = Report {
        title: "wmr: kinematic + PD vs backstepping CT vs NN inverse model and 7 other trackers".into(),
        summary: "Each scenario is a population of 20 replicates. ".repeat(12),
        verdicts: vs,
        scenarios: vec![ScenarioReport { name: "circle".into(), figures, series, ..Default::default() }],
        ..Default::default()
    };
    let path = dir.join("report.html");
    write_report(&path, &report).unwrap();
    path
}

/// The page's `#layout` record in a viewport of exactly `w`×`h`: the report in an `<iframe>` of
/// that size inside a larger window of a wrapper page, to which the report posts its record
/// (a headless window's own viewport is smaller than `--window-size` by an amount that varies,
/// and is at least 500 px wide).
fn layout(chromium: &Path, page: &Path, w: u32, h: u32) -> serde_json::Value {
    let profile = tempfile::tempdir().unwrap();
    let wrapper = page.with_file_name(format!("frame_{w}x{h}.html"));
    let name = page.file_name().unwrap().to_str().unwrap();
    std::fs::write(
        &wrapper,
        format!(
            "<!DOCTYPE html><html><head><meta charset=\"utf-8\"></head><body style=\"margin:0\">\
             <iframe src=\"{name}#layout\" style=\"display:block;width:{w}px;height:{h}px;border:0\"></iframe><pre id=\"selftest\"></pre>\
             <script>addEventListener('message', function (e) {{ if (e.data && e.data.wmrLayout) \
             document.getElementById('selftest').textContent = e.data.wmrLayout; }});</script></body></html>"
        ),
    )
    .unwrap();
    let size = format!("--window-size={},{}", w + 600, h + 400);
    let url = format!("file://{}", wrapper.display());
    let (dom, stderr) = run_chromium(chromium, profile.path(), &["--dump-dom", &size], &url);
    let start = dom.find("id=\"selftest\"").expect("no #selftest in the dumped DOM");
    let body = &dom[start..];
    let text = &body[body.find('>').unwrap() + 1..body.find("</pre>").unwrap()];
    let text = text.replace("&quot;", "\"").replace("&lt;", "<").replace("&gt;", ">").replace("&amp;", "&");
    let console = console_lines(&stderr);
    assert!(console.is_empty(), "console messages: {console:#?}");
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("no layout record ({e}):\n{text}\n--- chromium stderr ---\n{stderr}"))
}

fn inside(b: &serde_json::Value, vw: f64, vh: f64) -> bool {
    let g = |k: &str| b[k].as_f64().unwrap_or(f64::NAN);
    b["shown"] == true && g("left") >= -0.5 && g("top") >= -0.5 && g("right") <= vw + 0.5 && g("bottom") <= vh + 0.5
}

/// At 1280×800: one forest plot shown, loaded and inside the viewport; every claim's outcome
/// inside it and reading as an outcome; the tabs switch; no errors. Returns the problems.
fn first_screen_problems(l: &serde_json::Value, claims: usize) -> Vec<String> {
    let mut p = Vec::new();
    let (vw, vh) = (l["vw"].as_f64().unwrap(), l["vh"].as_f64().unwrap());
    if (vw, vh) != (1280.0, 800.0) {
        p.push(format!("viewport {vw}×{vh}, not 1280×800"));
    }
    let forests = l["forests"].as_array().unwrap();
    let shown: Vec<&serde_json::Value> = forests.iter().filter(|f| f["shown"] == true).collect();
    if shown.len() != 1 {
        p.push(format!("{} forest plots shown, want 1", shown.len()));
    }
    for f in shown {
        if f["loaded"] != true {
            p.push(format!("forest plot {} not loaded", f["id"]));
        }
        if !inside(f, vw, vh) {
            p.push(format!("forest plot {} outside the first viewport: {f}", f["id"]));
        }
    }
    let cs = l["claims"].as_array().unwrap();
    if cs.len() != claims {
        p.push(format!("{} claims on the first screen, want {claims}", cs.len()));
    }
    for c in cs {
        let t = c["text"].as_str().unwrap_or("");
        if !["reproduced", "refuted", "inconclusive"].iter().any(|w| t.contains(w)) {
            p.push(format!("claim {} shows no outcome: {t:?}", c["id"]));
        }
        if !inside(c, vw, vh) {
            p.push(format!("claim {}'s outcome outside the first viewport: {c}", c["id"]));
        }
    }
    if l["evidence_opens"] == false {
        p.push("the forest plot's evidence link did not open the claim's comparisons".into());
    }
    if claims > 1 && l["tabs"] != true {
        p.push("ArrowDown on the first claim did not show the second claim's forest plot".into());
    }
    if !l["errors"].as_array().unwrap().is_empty() {
        p.push(format!("errors: {}", l["errors"]));
    }
    p
}

/// At a phone's width: nothing of the main text wider than the viewport.
fn narrow_problems(l: &serde_json::Value, width: f64) -> Vec<String> {
    let mut p = Vec::new();
    if l["vw"].as_f64() != Some(width) {
        p.push(format!("viewport width {}, not {width}", l["vw"]));
    }
    if l["scrollWidth"].as_f64().unwrap_or(f64::INFINITY) > width {
        p.push(format!("the page scrolls sideways: scrollWidth {}", l["scrollWidth"]));
    }
    for w in l["wide"].as_array().unwrap() {
        p.push(format!("wider than the viewport: {w}"));
    }
    p
}

/// Prints `page` to a PDF; returns its bytes and page count.
fn print_pdf(chromium: &Path, page: &Path) -> (Vec<u8>, usize) {
    let dir = tempfile::tempdir().unwrap();
    let pdf = dir.path().join("report.pdf");
    let profile = tempfile::tempdir().unwrap();
    let arg = format!("--print-to-pdf={}", pdf.display());
    let (_, stderr) = run_chromium(chromium, profile.path(), &[&arg, "--no-pdf-header-footer"], &format!("file://{}", page.display()));
    let bytes = std::fs::read(&pdf).unwrap_or_else(|e| panic!("no PDF written ({e}):\n{stderr}"));
    let text = String::from_utf8_lossy(&bytes);
    let pages = text.matches("/Type /Page").count() - text.matches("/Type /Pages").count();
    (bytes, pages)
}

fn check_page(chromium: &Path, page: &Path, claims: usize) {
    let l = layout(chromium, page, 1280, 800);
    let p = first_screen_problems(&l, claims);
    assert!(p.is_empty(), "at 1280×800:\n{}", p.join("\n"));
    let l = layout(chromium, page, 390, 844);
    let p = narrow_problems(&l, 390.0);
    assert!(p.is_empty(), "at 390 px:\n{}", p.join("\n"));
    let (pdf, pages) = print_pdf(chromium, page);
    assert!(pdf.starts_with(b"%PDF-"), "not a PDF");
    assert!(pdf.len() > 50_000 && pages >= 3, "a thin PDF: {} bytes, {pages} pages", pdf.len());
}

#[test]
fn first_screen_shows_the_claims_and_the_forest_plot() {
    let Some(chromium) = chromium_or_skip() else { return };
    let runs = common::study(10.0, 50.0);
    let dir = tempfile::tempdir().unwrap();
    let page = write_synthetic_report(dir.path(), &runs);
    check_page(&chromium, &page, 6);
}

#[test]
fn first_screen_checks_catch_a_pushed_down_plot_and_a_wide_element() {
    // The negative control: a tall block before the claims, and a paragraph wider than a phone.
    let Some(chromium) = chromium_or_skip() else { return };
    let runs = common::study(5.0, 50.0);
    let dir = tempfile::tempdir().unwrap();
    let page = write_synthetic_report(dir.path(), &runs);
    let html = std::fs::read_to_string(&page).unwrap().replacen(
        "<main>\n",
        "<main>\n<div style=\"height:700px\"></div><p style=\"width:900px\">wide</p>\n",
        1,
    );
    std::fs::write(&page, html).unwrap();
    let p = first_screen_problems(&layout(&chromium, &page, 1280, 800), 6);
    assert!(p.iter().any(|s| s.contains("forest plot") && s.contains("outside")), "{p:?}");
    assert!(p.iter().any(|s| s.contains("outcome outside")), "{p:?}");
    let p = narrow_problems(&layout(&chromium, &page, 390, 844), 390.0);
    assert!(p.iter().any(|s| s.contains("wider than the viewport: \"p [")), "{p:?}");
}

#[test]
#[ignore = "needs the default `wmr compare` output in WMR_DEFAULT_REPORT: .ci/run runs it on the smoke run's"]
fn default_report_first_screen() {
    let dir = PathBuf::from(std::env::var_os("WMR_DEFAULT_REPORT").expect("set WMR_DEFAULT_REPORT to a `wmr compare` output folder"));
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.join("verdicts.json")).unwrap()).unwrap();
    let verdicts = json.as_array().unwrap();
    assert!(!verdicts.is_empty());
    // Every forest plot against verdicts.json (numbers equal to within 2 ulp: serde_json's
    // default float parser may round the last bit).
    let mut rows = 0;
    for v in verdicts {
        let id = v["id"].as_str().unwrap();
        let svg = read_forest(&dir.join("figures").join(format!("forest_{id}.svg")));
        let cs = v["evidence"]["comparisons"].as_array().unwrap();
        assert_eq!(svg.rows.len(), cs.len(), "{id}");
        for (r, c) in svg.rows.iter().zip(cs) {
            for k in ["scenario", "subject", "opponent", "claim", "outcome"] {
                assert_eq!(r.s(k), c[k].as_str().unwrap(), "{id}: {k}");
            }
            let i = &c["interval"];
            let n = |x: &serde_json::Value| x.as_f64().unwrap_or(f64::NAN);
            for (k, want) in [("diff", n(&i["diff"])), ("low", n(&i["low"])), ("high", n(&i["high"])), ("margin", n(&c["margin"]))] {
                assert!(
                    same(r.f(k), want),
                    "{id} {} vs {}: {k} drawn {} but verdicts.json has {want}",
                    r.s("scenario"),
                    r.s("opponent"),
                    r.f(k)
                );
            }
        }
        rows += check_drawing(&svg, id);
    }
    eprintln!("{} forest plots, {rows} rows: equal to verdicts.json and drawn on their axes", verdicts.len());
    let Some(chromium) = chromium_or_skip() else { return };
    check_page(&chromium, &dir.join("report.html"), verdicts.len());
}
