//! The sweep report (`wmr_report::sweep`) from hand-made runs files whose every value is known:
//! one heat-map cell per grid point, coloured in the order of the cell means (the smallest at
//! the low end of the scale, the largest at the high end), the worst runs in order with diverged
//! runs first, box plots for a Monte-Carlo axis, invalid points listed, user text escaped, and
//! a page whose embedded figures are XML-parseable SVG and that fetches nothing.

use std::fmt::Write as _;
use std::path::Path;
use wmr_report::sweep::{viridis, AxisRole, HEAT_METRIC, WORST_PER_CONTROLLER};
use wmr_report::{write_sweep_report, SweepReportSpec};
use wmr_sim::metrics::{Metrics, METRICS_COUNT};
use wmr_sim::sweep::RowStatus;

/// One row of a hand-made runs file.
struct Row {
    index: u64,
    replicate: u64,
    controller: String,
    params: Vec<String>,
    status: &'static str,
    pos_rms: f64,
}

/// A runs file: provenance, header, rows; every metric but `pos_rms_m` is 1 (empty for invalid
/// rows).
fn runs_file(path: &Path, axes: &[&str], points: u64, rpp: u64, rows: &[Row]) {
    let mut s = format!("# wmr-sweep v1 hash=0123456789abcdef points={points} rows_per_point={rpp} shard=0/1\n");
    let _ = writeln!(s, "index,replicate,seed,controller,{},status,{},message", axes.join(","), Metrics::CSV_HEADER);
    for r in rows {
        let _ = write!(s, "{},{},{},{},{},{}", r.index, r.replicate, 100 + r.replicate, r.controller, r.params.join(","), r.status);
        for name in Metrics::NAMES {
            s.push(',');
            if r.status != "invalid" {
                let v = if name == HEAT_METRIC { r.pos_rms } else { 1.0 };
                let _ = write!(s, "{v}");
            }
        }
        let msg = match r.status {
            "diverged" => "diverged at t = 0.5 s: non-finite state",
            "invalid" => "robot.platform_mass: expected > 0",
            _ => "",
        };
        let _ = writeln!(s, ",{msg}");
    }
    assert_eq!(s.lines().nth(2).unwrap().split(',').count(), 4 + axes.len() + 1 + METRICS_COUNT + 1);
    std::fs::write(path, s).unwrap();
}

/// `(x, y, width, height, fill)` of every filled `<rect>` of an SVG (which must parse).
fn rects(svg: &str) -> Vec<(f64, f64, f64, f64, String)> {
    let doc = roxmltree::Document::parse(svg).unwrap_or_else(|e| panic!("not XML: {e}"));
    let num = |n: &roxmltree::Node, a: &str| n.attribute(a).and_then(|v| v.parse::<f64>().ok()).unwrap_or(f64::NAN);
    doc.descendants()
        .filter(|n| n.tag_name().name() == "rect")
        .filter_map(|n| {
            let fill = n.attribute("fill")?.to_ascii_lowercase();
            (fill.starts_with('#')).then(|| (num(&n, "x"), num(&n, "y"), num(&n, "width"), num(&n, "height"), fill))
        })
        .collect()
}

fn texts(svg: &str) -> Vec<String> {
    let doc = roxmltree::Document::parse(svg).unwrap();
    doc.descendants().filter(|n| n.tag_name().name() == "text").map(|n| n.text().unwrap_or("").trim().to_string()).collect()
}

/// Position of a colour on the viridis map (the nearest of 1001 samples).
fn t_of(hex: &str) -> f64 {
    let c = |i: usize| u8::from_str_radix(&hex[i..i + 2], 16).unwrap();
    let (r, g, b) = (c(1), c(3), c(5));
    let d = |k: usize| {
        let v = viridis(k as f64 / 1000.0);
        (i32::from(v.0) - i32::from(r)).pow(2) + (i32::from(v.1) - i32::from(g)).pow(2) + (i32::from(v.2) - i32::from(b)).pow(2)
    };
    let best = (0..=1000).min_by_key(|&k| d(k)).unwrap();
    assert!(d(best) <= 3, "{hex} is not a viridis colour");
    best as f64 / 1000.0
}

/// Standard base64 (with padding) back to bytes.
fn unbase64(s: &str) -> Vec<u8> {
    const A: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = Vec::new();
    let (mut acc, mut bits) = (0u32, 0);
    for b in s.bytes().filter(|b| *b != b'=') {
        acc = (acc << 6) | A.iter().position(|a| *a == b).expect("base64 digit") as u32;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
        }
    }
    out
}

/// The page fetches nothing, and every embedded image is a `data:` SVG that parses as XML.
fn check_page(html: &str) -> Vec<String> {
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert!(html.contains("Content-Security-Policy\" content=\"default-src 'none';"));
    assert!(!html.contains("http://") && !html.contains("https://"), "the page refers to the network");
    let mut svgs = Vec::new();
    for part in html.split("<img ").skip(1) {
        let src = part.split("src=\"").nth(1).unwrap().split('"').next().unwrap();
        let b64 = src.strip_prefix("data:image/svg+xml;base64,").unwrap_or_else(|| panic!("not a data: SVG: {}", &src[..40]));
        let svg = String::from_utf8(unbase64(b64)).unwrap();
        roxmltree::Document::parse(&svg).unwrap_or_else(|e| panic!("embedded SVG is not XML: {e}"));
        svgs.push(svg);
    }
    svgs
}

/// 3 × 2 grid (`a` rows, `b` columns), 2 replicates: pos_rms = 0.01·3^point·(1 + 0.1·replicate),
/// so cell means grow with the point index and span two decades (a log scale); point 3's
/// second replicate diverged with the smallest value of all, which must not enter its cell's
/// mean and must still come first among the worst runs.
#[test]
fn grid_heat_map_has_one_cell_per_point_coloured_in_order_and_worst_runs_are_ranked() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (["1.5", "2.5", "3.5"], ["10", "20"]);
    let mut rows = Vec::new();
    for p in 0..6u64 {
        for r in 0..2u64 {
            let diverged = p == 3 && r == 1;
            rows.push(Row {
                index: p,
                replicate: r,
                controller: "computed_torque".into(),
                params: vec![a[(p / 2) as usize].into(), b[(p % 2) as usize].into()],
                status: if diverged { "diverged" } else { "completed" },
                pos_rms: if diverged { 1e-4 } else { 0.01 * 3f64.powi(p as i32) * (1.0 + 0.1 * r as f64) },
            });
        }
    }
    let runs = dir.path().join("runs.csv");
    runs_file(&runs, &["a", "b"], 6, 2, &rows);
    for axes in [Some(vec![AxisRole::Grid, AxisRole::Grid]), None] {
        let spec = SweepReportSpec {
            title: "grid <test>".into(),
            axes: axes.clone(),
            rerun: Some("wmr sweep g.toml --point {point} --out o/points".into()),
            ..Default::default()
        };
        let rep = write_sweep_report(&runs, dir.path(), &spec).unwrap();
        assert_eq!(rep.inferred, axes.is_none());
        assert!(rep.axes.iter().all(|x| x.role == AxisRole::Grid), "{:?}", rep.axes);
        assert!(rep.boxplots.is_some(), "two replicates a point: distributions are drawn");
        // The cell means, from the rows.
        let mean = |p: u64| {
            let v: Vec<f64> = rows.iter().filter(|r| r.index == p && r.status == "completed").map(|r| r.pos_rms).collect();
            v.iter().sum::<f64>() / v.len() as f64
        };
        let hm = &rep.heatmaps[0];
        assert_eq!((hm.x_axis.as_str(), hm.y_axis.as_deref()), ("b", Some("a")));
        assert_eq!(hm.x_values, b);
        assert_eq!(hm.y_values, a);
        for c in &hm.cells {
            let p = (c.y * 2 + c.x) as u64;
            assert_eq!(c.mean, Some(mean(p)), "cell {c:?}");
            assert_eq!(c.diverged, u64::from(p == 3));
        }
        let scale = rep.scale.unwrap();
        assert!(scale.log && scale.lo == mean(0) && scale.hi == mean(5), "{scale:?}");
        // The figure: one big rectangle per cell, in the colour order of the means, the
        // smallest at the low end of viridis (bottom left: a = 1.5, b = 10), the largest at
        // the high end (top right).
        let (svg_path, png_path) = rep.heatmap_files.clone().unwrap();
        assert!(std::fs::metadata(&png_path).unwrap().len() > 1000);
        let svg = std::fs::read_to_string(&svg_path).unwrap();
        let cells: Vec<_> = rects(&svg).into_iter().filter(|r| r.2 >= 30.0 && r.3 >= 20.0 && r.4 != "#ffffff").collect();
        assert_eq!(cells.len(), 6, "{cells:?}");
        let xs = {
            let mut v: Vec<f64> = cells.iter().map(|c| c.0).collect();
            v.sort_by(f64::total_cmp);
            v.dedup();
            v
        };
        let ys = {
            let mut v: Vec<f64> = cells.iter().map(|c| c.1).collect();
            v.sort_by(f64::total_cmp);
            v.dedup();
            v
        };
        assert_eq!((xs.len(), ys.len()), (2, 3));
        let cell_of = |p: u64| {
            let (col, row) = ((p % 2) as usize, (p / 2) as usize);
            // Row 0 at the bottom: the largest y in SVG pixels.
            cells.iter().find(|c| c.0 == xs[col] && c.1 == ys[2 - row]).unwrap()
        };
        assert_eq!(cell_of(0).4, viridis(0.0).hex(), "the smallest mean is not at the low end");
        assert_eq!(cell_of(5).4, viridis(1.0).hex(), "the largest mean is not at the high end");
        let ts: Vec<f64> = (0..6).map(|p| t_of(&cell_of(p).4)).collect();
        assert!(ts.windows(2).all(|w| w[0] < w[1]), "colours not in the order of the means: {ts:?}");
        for p in 0..6 {
            let want = (mean(p) / mean(0)).ln() / (mean(5) / mean(0)).ln();
            assert!((ts[p as usize] - want).abs() < 0.01, "point {p}: t = {}, expected {want}", ts[p as usize]);
        }
        let t = texts(&svg);
        for label in a.iter().chain(&b).chain(&["a", "b"]) {
            assert!(t.iter().any(|x| x == label), "no axis label {label}: {t:?}");
        }
        assert!(t.iter().any(|x| x == "1 diverged"), "the cell with a diverged run does not say so");
        // The worst runs: the diverged one first, then the completed ones by pos_rms, largest first.
        let (name, worst) = &rep.worst[0];
        assert_eq!(name, "computed_torque");
        assert_eq!(worst.len(), WORST_PER_CONTROLLER);
        assert_eq!((worst[0].index, worst[0].replicate, worst[0].status), (3, 1, RowStatus::Diverged));
        let mut completed: Vec<&Row> = rows.iter().filter(|r| r.status == "completed").collect();
        completed.sort_by(|x, y| y.pos_rms.total_cmp(&x.pos_rms));
        for (w, r) in worst[1..].iter().zip(&completed) {
            assert_eq!((w.index, w.replicate, w.pos_rms_m), (r.index, r.replicate, r.pos_rms));
            assert_eq!(w.command.as_deref(), Some(format!("wmr sweep g.toml --point {} --out o/points", r.index).as_str()));
        }
        // The page.
        let html = std::fs::read_to_string(&rep.html).unwrap();
        let svgs = check_page(&html);
        assert_eq!(svgs.len(), 2, "heat map and box plots");
        assert_eq!(svgs[0], svg, "the embedded heat map is not the written file");
        assert!(html.contains("<title>grid &lt;test&gt;</title>") && !html.contains("<test>"));
        let first = html.find("data-point=\"3\" data-replicate=\"1\"").expect("the diverged run is listed");
        let second = html.find(&format!("data-point=\"{}\" data-replicate=\"{}\"", completed[0].index, completed[0].replicate)).unwrap();
        assert!(first < second, "the diverged run is not listed first");
        assert!(html[first..second].contains("diverged at t = 0.5 s"), "the diverged run is not flagged with its message");
        assert!(html.contains("<code class=\"rerun\">wmr sweep g.toml --point 3 --out o/points</code>"));
    }
}

/// A Monte-Carlo sweep (one random axis, one draw per point) with two controllers, one with a
/// name full of markup, and an invalid point: no heat map, box plots per controller, the axis
/// inferred as random, the invalid point listed and kept out of the ranking.
#[test]
fn monte_carlo_sweep_gets_box_plots_and_lists_invalid_points() {
    let dir = tempfile::tempdir().unwrap();
    let mut rows = Vec::new();
    for p in 0..40u64 {
        for c in ["nn", "mine<script>"] {
            let x = 0.5 + 0.37 * p as f64;
            rows.push(Row {
                index: p,
                replicate: 0,
                controller: c.into(),
                params: vec![format!("{x}")],
                status: if p == 7 { "invalid" } else { "completed" },
                pos_rms: 0.001 * (1.0 + x) * if c == "nn" { 1.0 } else { 2.0 },
            });
        }
    }
    let runs = dir.path().join("runs.csv");
    runs_file(&runs, &["payload_kg"], 40, 2, &rows);
    let rep = write_sweep_report(&runs, dir.path(), &SweepReportSpec { title: "mc".into(), ..Default::default() }).unwrap();
    assert!(rep.inferred);
    assert_eq!(rep.axes[0].role, AxisRole::Random);
    assert!(rep.heatmaps.is_empty() && rep.heatmap_files.is_none());
    let f = rep.boxplots.clone().expect("box plots for a random axis");
    assert_eq!(f.series, vec!["nn".to_string(), "mine<script>".to_string()]);
    let svg = std::fs::read_to_string(&f.svg).unwrap();
    roxmltree::Document::parse(&svg).unwrap();
    for (_, worst) in &rep.worst {
        assert!(worst.iter().all(|w| w.index != 7 && w.command.is_none()));
        assert_eq!(worst[0].index, 39, "the largest pos_rms first");
        assert!(worst.windows(2).all(|w| w[0].pos_rms_m >= w[1].pos_rms_m));
    }
    let html = std::fs::read_to_string(&rep.html).unwrap();
    let svgs = check_page(&html);
    assert_eq!(svgs.len(), 1);
    assert!(html.contains("<li>point 7: robot.platform_mass: expected &gt; 0</li>"), "invalid point not listed");
    assert!(!html.contains("<script>") && html.contains("mine&lt;script&gt;"), "a controller name was not escaped");
    assert!(html.contains("inferred from the values"));
}

/// A damaged runs file is an error naming the file and the line, not a panic.
#[test]
fn a_damaged_runs_file_is_an_error_naming_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let runs = dir.path().join("runs.csv");
    let rows = [Row { index: 0, replicate: 0, controller: "nn".into(), params: vec!["1".into()], status: "completed", pos_rms: 0.1 }];
    runs_file(&runs, &["x"], 1, 1, &rows);
    let mut text = std::fs::read_to_string(&runs).unwrap();
    text.push_str("1,0,5,nn,oops\n");
    std::fs::write(&runs, text).unwrap();
    let e = write_sweep_report(&runs, dir.path(), &SweepReportSpec::default()).unwrap_err().to_string();
    assert!(e.contains("runs.csv") && e.contains("line 4"), "{e}");
    std::fs::write(&runs, "not a runs file\n").unwrap();
    let e = write_sweep_report(&runs, dir.path(), &SweepReportSpec::default()).unwrap_err().to_string();
    assert!(e.contains("is not a wmr sweep runs file"), "{e}");
    assert!(!dir.path().join("report.html").exists());
}
