//! The HTML report: content, escaping, self-containment, and (with Chromium) the playback.

use crate::common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use wmr_report::style;
use wmr_report::{
    render_report, write_boxplots, write_figures, write_pareto, write_report, Comparison, Difference, Envelope, Front, LogRow,
    MetricSamples, Outcome, ParetoPanel, ParetoPoint, Report, RunStatus, ScenarioReport, Series, StatusLevel, Table, Verdict,
};

const HOSTILE: &str = "<script>alert(1)</script>";

fn scenario<'a>(name: &str, dir: &Path, runs: &'a [(&'static str, Vec<LogRow>)]) -> ScenarioReport<'a> {
    let series: Vec<Series> = runs.iter().map(|(c, rows)| Series { controller: c, rows, signals: common::signals_of(c) }).collect();
    let figures = write_figures(dir, name, &series).unwrap();
    ScenarioReport {
        name: name.to_string(),
        description: format!("A circle of radius {} m at {} m/s.\n\nSecond paragraph.", common::RADIUS, common::V_REF),
        parameters: "[reference]\nkind = \"circle\"\nradius = 1.5\n".into(),
        differences: vec![Difference { key: "platform_mass [kg]".into(), robot: "17.0".into(), model: "15.3".into() }],
        metrics: Table {
            headers: vec!["controller".into(), "RMS e_y [m]".into(), "max |τ| [N·m]".into()],
            rows: runs.iter().map(|(c, _)| vec![c.to_string(), "0.0123".into(), "2.5".into()]).collect(),
        },
        runs: vec![
            RunStatus { controller: "kinematic_pd".into(), level: StatusLevel::Ok, message: "completed".into() },
            RunStatus { controller: "computed_torque".into(), level: StatusLevel::Warning, message: "saturated 3 % of ticks".into() },
            RunStatus { controller: "nn".into(), level: StatusLevel::Failed, message: "diverged at t = 3 s".into() },
        ],
        figures,
        series,
        ..Default::default()
    }
}

fn comparison(opponent: &str, subject_mean: f64, opponent_mean: f64, outcome: Outcome) -> Comparison {
    let d = subject_mean - opponent_mean;
    Comparison {
        scenario: "circle".into(),
        subject: "nn".into(),
        opponent: opponent.into(),
        subject_mean,
        opponent_mean,
        diff_mean: d,
        ci_low: (1.2 * d).min(0.8 * d),
        ci_high: (1.2 * d).max(0.8 * d),
        confidence: 0.95,
        margin: 1e-3,
        n: 20,
        replicates: 20,
        subject_completed: 20,
        opponent_completed: 20,
        by_failures: false,
        outcome,
        matched_effort: "holds at 60 N²m²s".into(),
        ..Default::default()
    }
}

fn verdicts() -> Vec<Verdict> {
    vec![
        Verdict {
            id: "claim_a".into(),
            claim: "NN tracks better than backstepping".into(),
            outcome: Outcome::Reproduced,
            evidence: "RMS e_y 0.01 vs 0.02 m".into(),
            setup: "20 replicates, paired".into(),
            comparisons: vec![
                comparison("computed_torque", 0.01, 0.02, Outcome::Reproduced),
                comparison("kinematic_pd", 1.9e-7, 2.0e-6, Outcome::Inconclusive),
                Comparison { subject_completed: 7, by_failures: true, ..comparison("nn_untrained", 0.05, 0.01, Outcome::Refuted) },
            ],
            ..Default::default()
        },
        Verdict { claim: "NN rejects disturbances".into(), outcome: Outcome::Refuted, evidence: "no".into(), ..Default::default() },
        Verdict { claim: "weights settle".into(), outcome: Outcome::Inconclusive, evidence: "not run".into(), ..Default::default() },
    ]
}

#[test]
fn report_has_every_section_and_is_self_contained() {
    let runs = common::study(20.0, 100.0);
    let dir = tempfile::tempdir().unwrap();
    let mut first = scenario("circle", dir.path(), &runs);
    study_parts(&mut first, dir.path());
    let report = Report {
        title: "wmr study".into(),
        summary: "Synthetic data.".into(),
        verdicts: verdicts(),
        pareto: pareto(dir.path(), "circle"),
        scenarios: vec![first, scenario("circle_2", dir.path(), &runs)],
        envelope: Some(Envelope {
            source: "wmr-envelope (20 replicates, seed 1)".into(),
            variants: vec!["default".into(), "exact_model".into()],
            claims: vec![("claim_a".into(), vec![Some(Outcome::Reproduced), Some(Outcome::Refuted)])],
            grid_svg: None,
        }),
    };
    let path = dir.path().join("report.html");
    write_report(&path, &report).unwrap();
    assert!(!dir.path().join("report.html.tmp").exists());
    let html = std::fs::read_to_string(&path).unwrap();
    for needle in [
        "<title>wmr study</title>",
        "id=\"verdicts\"",
        "<td class=\"verdict reproduced\">✓ reproduced</td>",
        "<td class=\"verdict refuted\">✗ refuted</td>",
        "<td class=\"verdict inconclusive\">? inconclusive</td>",
        "<b>Compared.</b>",
        "20 replicates, paired",
        // The first screen: a tab per claim with its outcome, the setup stated once.
        "id=\"glance\"",
        "role=\"tab\" class=\"claim\" id=\"claim-tab-2\"",
        "<span class=\"verdict inconclusive outcome\">? inconclusive</span>",
        "What was found: of 3 claims, <b>1 reproduced</b>, <b>1 refuted</b>, <b>1 inconclusive</b>.",
        "<section id=\"setup\">",
        "<p>Synthetic data.</p>",
        // The envelope: counts on the first screen, the grid one click away.
        "envelope: 1/2 variants agree",
        "not in the envelope",
        "<a href=\"#envelope\">the envelope</a>",
        "<section id=\"envelope\">",
        "<th>exact_model</th>",
        "from wmr-envelope (20 replicates, seed 1).",
        "<details><summary>3 paired comparisons: 1 reproduced, 1 refuted, 1 inconclusive</summary>",
        // The comparison rows: labels, means, difference, interval, margin, completions, n,
        // outcome, effort.
        "<td>circle</td><td>NN inverse model</td><td>backstepping CT</td><td class=\"num\">0.01000</td><td class=\"num\">0.02000</td>\
         <td class=\"num\">-0.01000</td><td class=\"num\">95 %: [-0.01200, -0.008000]</td><td class=\"num\">0.001000</td><td class=\"num\">20 / 20, 20 / 20</td>\
         <td class=\"num\">20</td><td class=\"verdict reproduced\">✓ reproduced</td><td>holds at 60 N²m²s</td>",
        // Sub-millimetre means in scientific notation, never 0.0000.
        "<td class=\"num\">1.90e-7</td><td class=\"num\">2.00e-6</td><td class=\"num\">-1.81e-6</td><td class=\"num\">95 %: [-2.17e-6, -1.45e-6]</td>",
        "<td>NN untrained</td>",
        // A comparison decided by failed runs says so, with the completions.
        "<td class=\"num\">7 / 20, 20 / 20</td><td class=\"num\">20</td><td class=\"verdict refuted\">✗ refuted (by failed runs)</td>",
        "<h3>Across the replicates</h3>",
        "<th>mean [m]</th>",
        "<h3>At the common effort budget (an indication: gain-sweep means, no interval)</h3>",
        "<th>error at 60 N²m²s [m]</th>",
        "id=\"fig-0-boxplots\"",
        "id=\"pareto\"",
        "<a href=\"#pareto\">Accuracy against effort</a>",
        "id=\"fig-pareto-pareto\"",
        "href=\"pareto.svg\"",
        "id=\"zoom-in\"",
        "id=\"zoom-out\"",
        "id=\"zoom-fit\"",
        "id=\"follow\"",
        "<code>nn_no_emod</code>",
        "id=\"scenario-0\"",
        "id=\"scenario-1\"",
        "Scenario: circle_2",
        "<p>Second paragraph.</p>",
        "radius = 1.5",
        "platform_mass [kg]</td><td class=\"num\">17.0</td><td class=\"num\">15.3</td>",
        "<th>RMS e_y [m]</th>",
        "saturated 3 % of ticks",
        "class=\"failed\"",
        "id=\"play\"",
        "id=\"speed\"",
        "id=\"scrub\"",
        "id=\"time\"",
        "id=\"playback\"",
        "id=\"selftest\"",
        "data:image/svg+xml;base64,",
        "href=\"circle_trajectory.svg\"",
        "(seed Figs. 8, 11, 13)",
    ] {
        assert!(html.contains(needle), "missing {needle:?}");
    }
    for speed in ["0.5", "1", "2", "5", "10"] {
        assert!(html.contains(&format!("<option value=\"{speed}\"")), "speed {speed}");
    }
    // 2 scenarios × 6 figures, the box plots and the Pareto figure, all embedded.
    assert_eq!(html.matches("<img loading=\"lazy\"").count(), 12 + 2);
    // The Pareto section comes before the playback and the scenarios.
    assert!(html.find("id=\"pareto\"").unwrap() < html.find("id=\"playback-section\"").unwrap());
    // Each outcome word appears in the verdict table.
    for o in [Outcome::Reproduced, Outcome::Refuted, Outcome::Inconclusive] {
        assert!(html.contains(&format!("class=\"verdict {}\"", o.label())), "{o:?}");
    }
    // Same colours as the figures (the fixture runs the seed's three controllers).
    for k in &style::KNOWN[..3] {
        assert!(html.contains(&format!("\"color\":\"{}\"", k.colour.hex())), "{}", k.key);
    }
    // Nothing is fetched: no external URLs, scripts or stylesheets.
    for bad in ["src=\"http", "href=\"http", "<script src", "<link rel=\"stylesheet\"", "@import", "url(http"] {
        assert!(!html.contains(bad), "found {bad:?}");
    }
    assert!(html.contains("Content-Security-Policy"));
}

/// The population parts of a scenario: a statistics table, box plots and the budget table.
fn study_parts(sc: &mut ScenarioReport, dir: &Path) {
    sc.population = Table {
        headers: ["controller", "mean [m]", "CI low [m]", "CI high [m]"].map(String::from).to_vec(),
        rows: vec![vec!["nn".into(), "0.01000".into(), "0.009000".into(), "0.01100".into()]],
    };
    let metric = MetricSamples {
        label: "RMS error [m]".into(),
        log_scale: false,
        groups: vec![("nn".into(), vec![0.01, 0.012, 0.011]), ("computed_torque".into(), vec![0.02, 0.021, 0.019])],
    };
    sc.boxplots = write_boxplots(dir, &sc.name, &[metric]).unwrap();
    sc.budget = Table {
        headers: ["controller", "error at 60 N²m²s [m]"].map(String::from).to_vec(),
        rows: vec![vec!["nn".into(), "0.01200".into()]],
    };
}

fn pareto(dir: &Path, scenario: &str) -> Option<wmr_report::Figure> {
    let front = |c: &str| Front {
        controller: c.into(),
        points: [0.5, 1.0, 2.0].into_iter().map(|g| ParetoPoint { effort: 40.0 * g, error: 0.01 / g, gain_scale: g }).collect(),
    };
    write_pareto(
        dir,
        &[ParetoPanel {
            scenario: scenario.into(),
            fronts: vec![front("nn"), front("computed_torque")],
            budget: Some(60.0),
            ..Default::default()
        }],
    )
    .unwrap()
}

#[test]
fn text_from_scenarios_is_escaped() {
    let runs = common::study(5.0, 50.0);
    let dir = tempfile::tempdir().unwrap();
    let mut sc = scenario(HOSTILE, dir.path(), &runs);
    sc.description = format!("desc {HOSTILE}");
    sc.parameters = format!("name = \"{HOSTILE}\"\n</pre><script>alert(2)</script>");
    sc.differences.push(Difference { key: HOSTILE.into(), robot: "<b>r</b>".into(), model: "\"'&".into() });
    sc.metrics.headers.push(HOSTILE.into());
    sc.metrics.rows[0].push(HOSTILE.into());
    sc.runs[0].message = HOSTILE.into();
    sc.runs[1].controller = HOSTILE.into();
    let hostile_rows = runs[0].1.clone();
    sc.series.push(Series { controller: "</script><script>alert(3)</script>", rows: &hostile_rows, signals: &[] });
    study_parts(&mut sc, dir.path());
    sc.population.headers.push(HOSTILE.into());
    sc.population.rows[0].push("<img src=x onerror=alert(5)>".into());
    sc.budget.rows[0][0] = HOSTILE.into();
    let mut c = comparison(HOSTILE, 1.0, 2.0, Outcome::Refuted);
    c.scenario = "</td></tr></table><script>alert(6)</script>".into();
    c.subject = HOSTILE.into();
    c.matched_effort = "<img src=x onerror=alert(7)>".into();
    let report = Report {
        title: HOSTILE.into(),
        summary: HOSTILE.into(),
        verdicts: vec![Verdict {
            claim: HOSTILE.into(),
            outcome: Outcome::Inconclusive,
            evidence: "<img src=x onerror=alert(4)>".into(),
            setup: "</details><script>alert(8)</script>".into(),
            title: "<b onmouseover=alert(9)>".into(),
            scope: "</section><script>alert(10)</script>".into(),
            comparisons: vec![c],
            ..Default::default()
        }],
        pareto: pareto(dir.path(), HOSTILE),
        scenarios: vec![sc],
        envelope: Some(Envelope {
            source: HOSTILE.into(),
            variants: vec![HOSTILE.into()],
            claims: vec![(HOSTILE.into(), vec![None])],
            grid_svg: None,
        }),
    };
    let html = render_report(&report, Some(dir.path())).unwrap();
    assert!(html.contains("&lt;script&gt;alert(1)&lt;/script&gt;"));
    for raw in ["<script>alert", "<img src=x", "</pre><script>", "<b>r</b>", "</td></tr></table><script>", "</details><script>"] {
        assert!(!html.contains(raw), "raw {raw:?} in output");
    }
    // The playback JSON escapes '<' so the data block cannot close its script element.
    assert!(html.contains("\\u003c/script\\u003e\\u003cscript\\u003ealert(3)"));
    // Exactly our three script elements: error hook, data, player.
    assert_eq!(html.matches("<script").count(), 3);
    assert_eq!(html.matches("</script>").count(), 3);
}

#[test]
fn missing_figure_file_is_an_error_naming_it() {
    let runs = common::study(5.0, 50.0);
    let dir = tempfile::tempdir().unwrap();
    let mut sc = scenario("circle", dir.path(), &runs);
    sc.figures[0].svg = dir.path().join("gone.svg");
    let report = Report { scenarios: vec![sc], ..Default::default() };
    let err = write_report(&dir.path().join("r.html"), &report).unwrap_err();
    assert!(err.to_string().contains("gone.svg"), "{err}");
    assert!(!dir.path().join("r.html").exists() && !dir.path().join("r.html.tmp").exists());
}

#[test]
fn empty_report_renders() {
    let html = render_report(&Report::default(), None).unwrap();
    assert!(html.contains("No verdicts were given.") && html.contains("{\"scenarios\":[]}"));
}

// ---------------------------------------------------------------------------------------------
// Headless Chromium

/// The Chromium binary: `$WMR_CHROMIUM`, else the first of the usual names on `PATH`.
fn find_chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("WMR_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    ["chromium", "chromium-browser", "google-chrome", "google-chrome-stable", "chrome"]
        .iter()
        .flat_map(|name| std::env::split_paths(&path).map(move |dir| dir.join(name)))
        .find(|p| p.is_file())
}

/// Chromium, or `None` after printing why the test is skipped; panics if it is required
/// (`WMR_REQUIRE_CHROMIUM=1`) and absent.
pub fn chromium_or_skip() -> Option<PathBuf> {
    let found = find_chromium();
    if found.is_none() {
        assert!(
            std::env::var("WMR_REQUIRE_CHROMIUM").as_deref() != Ok("1"),
            "WMR_REQUIRE_CHROMIUM=1 but no Chromium found (set WMR_CHROMIUM or install chromium)"
        );
        eprintln!("SKIPPED: no Chromium on PATH (install chromium, or set WMR_CHROMIUM; WMR_REQUIRE_CHROMIUM=1 makes this a failure)");
    }
    found
}

/// Runs headless Chromium on `url` with `extra` arguments; returns (stdout, stderr).
pub fn run_chromium(chromium: &Path, profile: &Path, extra: &[&str], url: &str) -> (String, String) {
    let dir = tempfile::tempdir().unwrap();
    let (out_path, err_path) = (dir.path().join("stdout"), dir.path().join("stderr"));
    let mut child = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-extensions",
            "--hide-scrollbars",
            "--enable-logging=stderr",
            "--v=0",
            "--virtual-time-budget=5000",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(extra)
        .arg(url)
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out_path).unwrap())
        .stderr(std::fs::File::create(&err_path).unwrap())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {}: {e}", chromium.display()));
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let stderr = std::fs::read_to_string(&err_path).unwrap_or_default();
            assert!(status.success(), "chromium exited with {status}:\n{stderr}");
            return (std::fs::read_to_string(&out_path).unwrap_or_default(), stderr);
        }
        if start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("chromium did not finish within 120 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Console messages Chromium logged for our page (`--enable-logging=stderr`).
pub fn console_lines(stderr: &str) -> Vec<&str> {
    stderr.lines().filter(|l| l.contains(":CONSOLE") && l.contains("file://")).collect()
}

fn selftest_result(dom: &str) -> String {
    let start = dom.find("id=\"selftest\"").expect("no #selftest in the dumped DOM");
    let body = &dom[start..];
    let open = body.find('>').unwrap() + 1;
    let close = body.find("</pre>").unwrap();
    body[open..close].to_string()
}

fn write_study_report(dir: &Path, runs: &[(&'static str, Vec<LogRow>)]) -> PathBuf {
    let report = Report {
        title: "wmr playback test".into(),
        verdicts: verdicts(),
        scenarios: vec![scenario("circle", dir, runs)],
        ..Default::default()
    };
    let path = dir.join("report.html");
    write_report(&path, &report).unwrap();
    path
}

#[test]
fn chromium_plays_the_report_without_errors() {
    let Some(chromium) = chromium_or_skip() else { return };
    let runs = common::study(20.0, 100.0);
    let dir = tempfile::tempdir().unwrap();
    let path = write_study_report(dir.path(), &runs);
    let url = format!("file://{}#autotest", path.display());

    // 1. The page's self-test: play advances the time, pause, scrubber, 10× speed, no errors.
    let profile = tempfile::tempdir().unwrap();
    let (dom, stderr) = run_chromium(&chromium, profile.path(), &["--dump-dom"], &url);
    let result = selftest_result(&dom);
    assert!(result.starts_with("PASS"), "self-test failed:\n{result}\n--- chromium stderr ---\n{stderr}");
    let console = console_lines(&stderr);
    assert!(console.is_empty(), "console messages: {console:#?}");

    // 2. A screenshot: the page (header, claims, verdicts, controls, playback canvas) is drawn.
    //    The window is tall enough to hold the whole canvas below the verdicts.
    let shot = dir.path().join("shot.png");
    let profile = tempfile::tempdir().unwrap();
    let arg = format!("--screenshot={}", shot.display());
    let (_, stderr) = run_chromium(&chromium, profile.path(), &[&arg, "--window-size=1200,2400"], &url);
    assert!(shot.is_file(), "no screenshot written:\n{stderr}");
    let img = common::decode_png(&shot);
    assert_eq!((img.width, img.height), (1200, 2400));
    let inked = img.count_not([255, 255, 255], 0, 0, img.width, img.height);
    assert!(inked > img.width * img.height / 100, "screenshot nearly blank: {inked} non-white pixels");
    assert!(img.distinct_colours(0, 0, img.width, img.height) > 50);
    // The canvas shows the robots' trails in their colours (canvas lines are antialiased; the
    // fixture runs the seed's three controllers).
    for k in &style::KNOWN[..3] {
        let n = img.count_near([k.colour.0, k.colour.1, k.colour.2], 24);
        assert!(n > 30, "{} ({}) not visible in the playback: {n} pixels", k.key, k.colour.hex());
    }
}

#[test]
fn chromium_self_test_catches_script_errors() {
    // The negative control: a page whose script throws must fail its self-test, so a PASS
    // above means something.
    let Some(chromium) = chromium_or_skip() else { return };
    let runs = common::study(5.0, 50.0);
    let dir = tempfile::tempdir().unwrap();
    let path = write_study_report(dir.path(), &runs);
    let html = std::fs::read_to_string(&path).unwrap().replace("</body>", "<script>null.boom;</script></body>");
    std::fs::write(&path, html).unwrap();
    let profile = tempfile::tempdir().unwrap();
    let (dom, stderr) = run_chromium(&chromium, profile.path(), &["--dump-dom"], &format!("file://{}#autotest", path.display()));
    let result = selftest_result(&dom);
    assert!(result.starts_with("FAIL") && result.contains("boom"), "{result}");
    // ... and Chromium's own log shows it, so the console check above is not vacuous.
    assert!(console_lines(&stderr).iter().any(|l| l.contains("boom")), "chromium did not log the error:\n{stderr}");
}
