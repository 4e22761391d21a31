//! The self-contained HTML report.
//!
//! One file, no network: CSS and JavaScript are inline, the figures are the SVG files of
//! [`write_figures`](crate::write_figures) embedded as `data:image/svg+xml;base64` images (an
//! SVG inside `<img>` cannot run scripts or restyle the page, and the file stays portable), and
//! the playback data is a compact JSON block. A Content-Security-Policy forbids every fetch.
//! All text that comes from the caller is HTML-escaped.
//!
//! Also the pieces the other pages (the envelope's, the sweep's) share with it: the style sheet,
//! HTML escaping and base64. The verdicts and comparisons shown come from
//! [`study`](crate::study), the figures from [`figures`](crate::figures) and the number format
//! from [`plot`](crate::plot); none of those modules uses this one.

use crate::figures::Figure;
use crate::plot::format_number;
use crate::study::{Comparison, Outcome, Verdict};
use crate::style::{self, Rgb};
use crate::{write_atomic, ReportError, Series};
use std::fmt::Write as _;
use std::fs;
use std::path::{Component, Path};
use wmr_sim::log::LogRow;

/// Samples per second of the playback data embedded in the report (positions are sampled,
/// not averaged: the first tick at or after each sample time).
pub const PLAYBACK_HZ: f64 = 25.0;

/// Most playback samples per series: longer runs are sampled more coarsely.
const MAX_PLAYBACK_SAMPLES: usize = 20_000;

pub(crate) const CSS: &str = include_str!("report.css");
const JS: &str = include_str!("report.js");

/// The whole report.
#[derive(Clone, Debug, Default)]
pub struct Report<'a> {
    /// Page title and heading.
    pub title: String,
    /// How the study was set up, common to every claim: the first paragraphs of the Setup
    /// section, before each verdict's distinct scope (plain text; blank lines separate
    /// paragraphs).
    pub summary: String,
    /// The claims of the seed paper and their outcomes.
    pub verdicts: Vec<Verdict>,
    /// The accuracy-against-effort figure of every scenario ([`crate::write_pareto`]).
    pub pareto: Option<Figure>,
    /// One section per scenario.
    pub scenarios: Vec<ScenarioReport<'a>>,
    /// The robustness envelope of an earlier `wmr envelope` run, when given: its outcome counts
    /// go on the first screen, its grid into a section one click from it.
    pub envelope: Option<Envelope>,
}

/// The robustness envelope (`wmr envelope`): each claim's outcome under each variant of the
/// study scenarios.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Envelope {
    /// Where it was read from and how it was run (plain text), e.g. `wmr-envelope (20
    /// replicates, seed 1)`.
    pub source: String,
    /// The variants' names, in order.
    pub variants: Vec<String>,
    /// Per claim id ([`Verdict::id`]): its outcome under each variant, in the order of
    /// `variants` (`None` where it was not judged).
    pub claims: Vec<(String, Vec<Option<Outcome>>)>,
    /// The claim × variant grid's SVG file, embedded when given.
    pub grid_svg: Option<std::path::PathBuf>,
}

/// One scenario's section.
#[derive(Clone, Debug, Default)]
pub struct ScenarioReport<'a> {
    /// Scenario name.
    pub name: String,
    /// What the scenario tests (plain text).
    pub description: String,
    /// The parameters, shown preformatted (e.g. the scenario's TOML).
    pub parameters: String,
    /// Where the simulated robot differs from the model the controllers use.
    pub differences: Vec<Difference>,
    /// Metrics, one row per run (computed by the caller).
    pub metrics: Table,
    /// How each run ended.
    pub runs: Vec<RunStatus>,
    /// Figures, normally from [`write_figures`](crate::write_figures); their SVG files are read
    /// and embedded.
    pub figures: Vec<Figure>,
    /// The logs, for the playback (positions only are embedded).
    pub series: Vec<Series<'a>>,
    /// Statistics across the replicates (one row per controller; computed by the caller).
    pub population: Table,
    /// Box plots across the replicates ([`crate::write_boxplots`]).
    pub boxplots: Option<Figure>,
    /// Each controller's error at the common effort budget (computed by the caller).
    pub budget: Table,
}

/// A parameter whose value differs between the simulated robot and the controllers' model.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Difference {
    /// Parameter name (with unit).
    pub key: String,
    /// Value in the simulated robot.
    pub robot: String,
    /// Value in the controllers' model.
    pub model: String,
}

/// A generic table of strings.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Table {
    /// Column headers.
    pub headers: Vec<String>,
    /// Rows; a short row is padded with empty cells. Cells that parse as numbers are
    /// right-aligned.
    pub rows: Vec<Vec<String>>,
}

/// How bad a run status is.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum StatusLevel {
    /// Completed normally.
    #[default]
    Ok,
    /// Completed with something worth a look (e.g. actuators saturated).
    Warning,
    /// Diverged, aborted or failed.
    Failed,
}

/// The outcome of one run.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RunStatus {
    /// Controller name.
    pub controller: String,
    /// Severity.
    pub level: StatusLevel,
    /// What happened, e.g. `completed, 120 000 ticks`.
    pub message: String,
}

/// Writes the report to `path` atomically (`path.tmp`, then renamed), creating the parent
/// folder if needed. See [`render_report`].
pub fn write_report(path: &Path, report: &Report) -> Result<(), ReportError> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        fs::create_dir_all(parent).map_err(|source| ReportError::CreateDir { path: parent.to_path_buf(), source })?;
    }
    let html = render_report(report, path.parent())?;
    write_atomic(path, html.as_bytes())
}

/// The report as an HTML string. Figures' SVG files are read and embedded; when `report_dir`
/// is given and a figure lies inside it, its caption also links to the SVG and PNG files by
/// relative path.
pub fn render_report(report: &Report, report_dir: Option<&Path>) -> Result<String, ReportError> {
    let mut h = String::with_capacity(1 << 20);
    let title = esc(&report.title);
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    h.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n");
    h.push_str(
        "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; style-src 'unsafe-inline'; \
         script-src 'unsafe-inline'; img-src data:\">\n",
    );
    h.push_str("<link rel=\"icon\" href=\"data:,\">\n");
    let _ = writeln!(h, "<title>{title}</title>");
    let _ = writeln!(h, "<style>\n{CSS}</style>");
    h.push_str(ERROR_HOOK);
    h.push_str("</head>\n<body>\n<header>\n");
    let _ = writeln!(h, "<h1>{title}</h1>");
    lede(&mut h, &report.verdicts);
    contents(&mut h, report);
    h.push_str("</header>\n<main>\n");
    glance(&mut h, &report.verdicts, report.envelope.as_ref(), report_dir)?;
    verdicts(&mut h, &report.verdicts);
    if let Some(e) = &report.envelope {
        envelope_section(&mut h, e, &report.verdicts)?;
    }
    setup_section(&mut h, report);
    if let Some(f) = &report.pareto {
        h.push_str(
            "<section id=\"pareto\">\n<h2>Accuracy against effort</h2>\n<p class=\"muted\">Each point is the mean of the gain \
             sweep's first replicates, without an interval: an indication of what more effort buys, not part of any verdict.</p>\n",
        );
        figure(&mut h, "pareto", f, report_dir)?;
        h.push_str("</section>\n");
    }
    playback_section(&mut h, report);
    for (i, sc) in report.scenarios.iter().enumerate() {
        scenario(&mut h, i, sc, report_dir)?;
    }
    colour_key(&mut h);
    h.push_str("</main>\n<pre id=\"selftest\" hidden>not run</pre>\n");
    h.push_str("<script type=\"application/json\" id=\"wmr-data\">");
    playback_json(&mut h, report);
    h.push_str("</script>\n");
    let _ = writeln!(h, "<script>\n{JS}</script>\n</body>\n</html>");
    Ok(h)
}

/// Collects errors for the self-test (`#autotest`): uncaught errors, failed resources, CSP
/// violations, rejected promises and `console.error`. Runs before anything else.
const ERROR_HOOK: &str = r#"<script>
(function () {
  if (location.hash !== '#autotest' && location.hash !== '#layout') return;
  var errs = window.__wmrErrors = [];
  window.addEventListener('error', function (ev) {
    var t = ev.target;
    if (t && t !== window && (t.src || t.href)) errs.push('resource failed: ' + (t.src || t.href));
    else errs.push('error: ' + ev.message + ' at line ' + ev.lineno);
  }, true);
  window.addEventListener('unhandledrejection', function (ev) { errs.push('unhandled rejection: ' + ev.reason); });
  document.addEventListener('securitypolicyviolation', function (ev) { errs.push('csp: ' + ev.violatedDirective + ' ' + ev.blockedURI); });
  var ce = console.error;
  console.error = function () { errs.push('console.error: ' + Array.prototype.join.call(arguments, ' ')); return ce.apply(console, arguments); };
})();
</script>
"#;

pub(crate) use crate::plot::esc;

fn paragraphs(h: &mut String, text: &str) {
    for p in text.split("\n\n").map(str::trim).filter(|p| !p.is_empty()) {
        let _ = writeln!(h, "<p>{}</p>", esc(p));
    }
}

/// One sentence under the title: how many claims, and how they came out.
fn lede(h: &mut String, verdicts: &[Verdict]) {
    if verdicts.is_empty() {
        h.push_str("<p class=\"lede\">No verdicts were given; the runs are below.</p>\n");
        return;
    }
    let count = |o: Outcome| verdicts.iter().filter(|v| v.outcome == o).count();
    let _ = writeln!(
        h,
        "<p class=\"lede\">What was found: of {} claim{}, <b>{} reproduced</b>, <b>{} refuted</b>, <b>{} inconclusive</b>. \
         Pick a claim to see its forest plot; the evidence is under <a href=\"#verdicts\">Verdicts</a> and the setup, \
         stated once, under <a href=\"#setup\">Setup</a>.</p>",
        verdicts.len(),
        if verdicts.len() == 1 { "" } else { "s" },
        count(Outcome::Reproduced),
        count(Outcome::Refuted),
        verdicts.len() - count(Outcome::Reproduced) - count(Outcome::Refuted)
    );
}

/// The first screen: each claim with its outcome (a tab), and the selected claim's forest plot.
/// Without scripts (and in print) every forest plot is shown, one under the other.
fn glance(h: &mut String, verdicts: &[Verdict], envelope: Option<&Envelope>, report_dir: Option<&Path>) -> Result<(), ReportError> {
    if verdicts.is_empty() {
        return Ok(());
    }
    h.push_str(
        "<section id=\"glance\" aria-label=\"The claims at a glance\">\n<div class=\"claims\" role=\"tablist\" aria-label=\"Claims\">\n",
    );
    for (k, v) in verdicts.iter().enumerate() {
        let (class, text) = outcome_cell(v.outcome);
        let title = v.heading();
        let count = |o: Outcome| v.comparisons.iter().filter(|c| c.outcome == o).count();
        let (pairs, replicates): (usize, usize) = v.comparisons.iter().fold((0, 0), |(a, b), c| (a + c.n, b + c.replicates));
        let mut runs = if replicates == 0 { String::new() } else { format!(" · {pairs}/{replicates} pairs completed") };
        if let Some(e) = envelope {
            match e.claims.iter().find(|(id, _)| *id == v.id) {
                Some((_, outcomes)) => {
                    let judged = outcomes.iter().flatten().count();
                    let same = outcomes.iter().flatten().filter(|o| **o == v.outcome).count();
                    let _ = write!(runs, " · envelope: {same}/{judged} variants agree");
                }
                None => runs.push_str(" · not in the envelope"),
            }
        }
        let _ = writeln!(
            h,
            "<button type=\"button\" role=\"tab\" class=\"claim\" id=\"claim-tab-{k}\" aria-controls=\"forest-{k}\" \
             aria-selected=\"{}\" tabindex=\"{}\"><span class=\"verdict {class} outcome\">{text}</span> \
             <span class=\"claim-title\">{}</span><span class=\"claim-meta\">{} reproduced, {} refuted, {} inconclusive \
             of {}{runs}</span></button>",
            k == 0,
            if k == 0 { 0 } else { -1 },
            esc(title),
            count(Outcome::Reproduced),
            count(Outcome::Refuted),
            count(Outcome::Inconclusive),
            v.comparisons.len(),
        );
    }
    match envelope {
        Some(e) => {
            let _ = writeln!(
                h,
                "<p class=\"claim-meta\">Robustness: <a href=\"#envelope\">the envelope</a> reruns the claims under {} variants of \
                 the study scenarios.</p>",
                e.variants.len()
            );
        }
        None => h.push_str(
            "<p class=\"claim-meta\">Robustness: not in this report. <code>wmr envelope</code> reruns the claims under variants of \
             the study scenarios; <code>wmr compare --envelope DIR</code> puts its outcomes here (docs/envelope.md).</p>\n",
        ),
    }
    h.push_str("</div>\n<div class=\"forests\">\n");
    for (k, v) in verdicts.iter().enumerate() {
        let _ = writeln!(h, "<figure class=\"forest\" id=\"forest-{k}\" role=\"tabpanel\" aria-labelledby=\"claim-tab-{k}\">");
        match &v.forest {
            Some(f) => {
                embed_svg(h, &f.svg, &f.title, false)?;
                let _ = write!(h, "\n<figcaption>{}", esc(f.kind.description()));
                figure_notes(h, f);
                let _ = write!(h, " <a href=\"#verdict-{k}\">Evidence and comparisons</a>");
                figure_links(h, f, report_dir, " · ");
                h.push_str("</figcaption>\n");
            }
            None => {
                let _ = writeln!(h, "<p class=\"muted\">No comparison to plot. <a href=\"#verdict-{k}\">Evidence</a></p>");
            }
        }
        h.push_str("</figure>\n");
    }
    h.push_str("</div>\n</section>\n");
    Ok(())
}

/// The envelope: a claim × variant table of outcomes, and the grid figure when given.
fn envelope_section(h: &mut String, e: &Envelope, verdicts: &[Verdict]) -> Result<(), ReportError> {
    let _ = writeln!(
        h,
        "<section id=\"envelope\">\n<h2>Robustness envelope</h2>\n<p class=\"muted\">Each claim's outcome when the whole study \
         is rerun on a variant of the study scenarios (<code>wmr envelope</code>, docs/envelope.md), from {}.</p>",
        esc(&e.source)
    );
    h.push_str("<div class=\"scroll\"><table class=\"envelope\">\n<thead><tr><th>Claim</th>");
    for v in &e.variants {
        let _ = write!(h, "<th>{}</th>", esc(v));
    }
    h.push_str("</tr></thead>\n<tbody>\n");
    for (id, outcomes) in &e.claims {
        let name = verdicts.iter().find(|v| v.id == *id).map_or(id.as_str(), Verdict::heading);
        let _ = write!(h, "<tr><td>{}</td>", esc(name));
        for o in outcomes {
            match o {
                Some(o) => {
                    let (class, text) = outcome_cell(*o);
                    let _ = write!(h, "<td class=\"verdict {class}\">{text}</td>");
                }
                None => h.push_str("<td class=\"muted\">–</td>"),
            }
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</tbody>\n</table></div>\n");
    if let Some(svg) = &e.grid_svg {
        h.push_str("<figure id=\"fig-envelope\">");
        embed_svg(h, svg, "The robustness envelope: claims × variants", true)?;
        h.push_str("</figure>\n");
    }
    h.push_str("</section>\n");
    Ok(())
}

/// The setup, once: the report's summary, then each distinct scope the verdicts share, naming
/// the claims it applies to.
fn setup_section(h: &mut String, report: &Report) {
    let mut scopes: Vec<(&str, Vec<&Verdict>)> = Vec::new();
    for v in report.verdicts.iter().filter(|v| !v.scope.trim().is_empty()) {
        match scopes.iter_mut().find(|(s, _)| *s == v.scope.trim()) {
            Some((_, vs)) => vs.push(v),
            None => scopes.push((v.scope.trim(), vec![v])),
        }
    }
    if report.summary.trim().is_empty() && scopes.is_empty() {
        return;
    }
    h.push_str("<section id=\"setup\">\n<h2>Setup</h2>\n");
    paragraphs(h, &report.summary);
    for (scope, vs) in scopes {
        let names: Vec<String> = vs.iter().map(|v| esc(v.heading())).collect();
        let _ = writeln!(h, "<h3>For {}</h3>", names.join("; "));
        paragraphs(h, scope);
    }
    h.push_str("</section>\n");
}

fn contents(h: &mut String, report: &Report) {
    h.push_str("<nav><ol>\n<li><a href=\"#verdicts\">Verdicts</a></li>\n");
    if report.envelope.is_some() {
        h.push_str("<li><a href=\"#envelope\">Robustness envelope</a></li>\n");
    }
    h.push_str("<li><a href=\"#setup\">Setup</a></li>\n");
    if report.pareto.is_some() {
        h.push_str("<li><a href=\"#pareto\">Accuracy against effort</a></li>\n");
    }
    h.push_str("<li><a href=\"#playback-section\">Playback</a></li>\n");
    for (i, sc) in report.scenarios.iter().enumerate() {
        let _ = writeln!(h, "<li><a href=\"#scenario-{i}\">Scenario: {}</a></li>", esc(&sc.name));
    }
    h.push_str("<li><a href=\"#colour-key\">Colour key</a></li>\n</ol></nav>\n");
}

/// The class and the text of an outcome: a symbol and the word, so colour is not the only cue.
fn outcome_cell(o: Outcome) -> (&'static str, &'static str) {
    match o {
        Outcome::Reproduced => ("reproduced", "✓ reproduced"),
        Outcome::Refuted => ("refuted", "✗ refuted"),
        _ => ("inconclusive", "? inconclusive"),
    }
}

fn verdicts(h: &mut String, verdicts: &[Verdict]) {
    h.push_str("<section id=\"verdicts\">\n<h2>Verdicts</h2>\n");
    if verdicts.is_empty() {
        h.push_str("<p class=\"muted\">No verdicts were given.</p>\n</section>\n");
        return;
    }
    h.push_str(
        "<p class=\"muted\">Each claim is <b>reproduced</b> when the confidence interval of the paired difference lies beyond \
         the practical-significance margin on the claim's side, <b>refuted</b> when it lies beyond the margin on the other side, \
         and <b>inconclusive</b> otherwise. A failed (diverged) run counts against the controller that failed: when one \
         controller of a comparison fails in more replicates than the other, by more than the study's share of them, the \
         failures decide it; otherwise the interval over the replicates both completed does. The matched-effort column is an \
         indication from the gain sweeps' few replicates, without an interval, and no part of any verdict.</p>\n",
    );
    h.push_str("<table class=\"verdicts\">\n<thead><tr><th>Claim</th><th>Outcome</th><th>Evidence and setup</th></tr></thead>\n<tbody>\n");
    for (k, v) in verdicts.iter().enumerate() {
        let (class, text) = outcome_cell(v.outcome);
        let _ = write!(h, "<tr id=\"verdict-{k}\"><td>{}</td><td class=\"verdict {class}\">{text}</td><td>", esc(&v.claim));
        paragraphs(h, &v.evidence);
        if !v.setup.trim().is_empty() {
            h.push_str("<div class=\"setup\"><b>Compared.</b> ");
            paragraphs(h, &v.setup);
            h.push_str("</div>");
        }
        h.push_str("</td></tr>\n");
        if !v.comparisons.is_empty() {
            h.push_str("<tr class=\"comparisons\"><td colspan=\"3\">");
            comparisons(h, &v.comparisons);
            h.push_str("</td></tr>\n");
        }
    }
    h.push_str("</tbody>\n</table>\n</section>\n");
}

/// A verdict's paired comparisons, collapsed, with a count of each outcome in the summary.
fn comparisons(h: &mut String, cs: &[Comparison]) {
    let count = |o: Outcome| cs.iter().filter(|c| c.outcome == o).count();
    let _ = writeln!(
        h,
        "<details><summary>{} paired comparison{}: {} reproduced, {} refuted, {} inconclusive</summary>",
        cs.len(),
        if cs.len() == 1 { "" } else { "s" },
        count(Outcome::Reproduced),
        count(Outcome::Refuted),
        count(Outcome::Inconclusive)
    );
    h.push_str(
        "<div class=\"scroll\"><table class=\"comparison\">\n<thead><tr><th>Scenario</th><th>Subject</th><th>Opponent</th><th>Subject mean</th>\
         <th>Opponent mean</th><th>Mean difference</th><th>Confidence interval</th><th>Margin</th><th>Completed (subject, opponent)</th>\
         <th>n pairs</th><th>Outcome</th><th>At matched effort (indication, not a verdict)</th></tr></thead>\n<tbody>\n",
    );
    for c in cs {
        let (class, text) = outcome_cell(c.outcome);
        let n = |v: f64| format!("<td class=\"num\">{}</td>", esc(&format_number(v)));
        let conf = if c.confidence.is_finite() && c.confidence > 0.0 {
            format!("{} %: ", format_number(100.0 * c.confidence).trim_end_matches('0').trim_end_matches('.'))
        } else {
            String::new()
        };
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td>{}{}{}<td class=\"num\">{}[{}, {}]</td>{}<td class=\"num\">{} / {}, {} / {}</td>\
             <td class=\"num\">{}</td><td class=\"verdict {class}\">{text}{}</td><td>{}</td></tr>",
            esc(&c.scenario),
            esc(style::label(&c.subject)),
            esc(style::label(&c.opponent)),
            n(c.subject_mean),
            n(c.opponent_mean),
            n(c.diff_mean),
            esc(&conf),
            esc(&format_number(c.ci_low)),
            esc(&format_number(c.ci_high)),
            n(c.margin),
            c.subject_completed,
            c.replicates,
            c.opponent_completed,
            c.replicates,
            c.n,
            if c.by_failures { " (by failed runs)" } else { "" },
            esc(&c.matched_effort)
        );
    }
    h.push_str("</tbody>\n</table></div>\n</details>\n");
}

fn playback_section(h: &mut String, report: &Report) {
    h.push_str("<section id=\"playback-section\">\n<h2>Playback</h2>\n<div class=\"controls\">\n");
    h.push_str("<label>Scenario <select id=\"scenario\">");
    for (i, sc) in report.scenarios.iter().enumerate() {
        let _ = write!(h, "<option value=\"{i}\">{}</option>", esc(&sc.name));
    }
    h.push_str("</select></label>\n<button id=\"play\" type=\"button\" aria-pressed=\"false\">Play</button>\n");
    h.push_str("<label>Speed <select id=\"speed\">");
    for s in ["0.5", "1", "2", "5", "10"] {
        let sel = if s == "1" { " selected" } else { "" };
        let _ = write!(h, "<option value=\"{s}\"{sel}>{s}×</option>");
    }
    h.push_str("</select></label>\n");
    h.push_str("<input id=\"scrub\" type=\"range\" min=\"0\" max=\"0\" step=\"0.01\" value=\"0\" aria-label=\"time\">\n");
    h.push_str(
        "<span class=\"zoom\"><button id=\"zoom-out\" type=\"button\" aria-label=\"zoom out\">−</button>\
         <span id=\"zoom-level\" data-zoom=\"1\">1×</span>\
         <button id=\"zoom-in\" type=\"button\" aria-label=\"zoom in\">+</button>\
         <button id=\"zoom-fit\" type=\"button\">Fit</button></span>\n",
    );
    h.push_str("<label>Follow <select id=\"follow\"><option value=\"\">nothing</option></select></label>\n");
    h.push_str(
        "<span class=\"readout\"><span id=\"time\" data-t=\"0\">0.00 s</span> / <span id=\"duration\">0.00 s</span></span>\n</div>\n",
    );
    h.push_str("<div class=\"stage\"><canvas id=\"playback\" width=\"960\" height=\"600\">The playback needs a browser with canvas support.</canvas></div>\n");
    h.push_str("<div id=\"playback-legend\" class=\"legend\"></div>\n");
    h.push_str(
        "<p class=\"muted\">Point A of each robot (triangle, pointing along its heading) with its trail; the reference path is \
         dashed and the hollow circle is the reference point at the current time. Drag the slider to scrub. Zoom with the \
         buttons or the mouse wheel (around the pointer), drag to pan, and pick a robot under <i>Follow</i> to keep the view \
         centred on it; <i>Fit</i> shows everything again.</p>\n</section>\n",
    );
}

fn table(h: &mut String, class: &str, headers: &[String], rows: &[Vec<String>]) {
    let _ = writeln!(h, "<div class=\"scroll\"><table class=\"{class}\">");
    if !headers.is_empty() {
        h.push_str("<thead><tr>");
        for c in headers {
            let _ = write!(h, "<th>{}</th>", esc(c));
        }
        h.push_str("</tr></thead>\n");
    }
    h.push_str("<tbody>\n");
    for row in rows {
        h.push_str("<tr>");
        for i in 0..row.len().max(headers.len()) {
            let cell = row.get(i).map_or("", String::as_str);
            let num = cell.trim().parse::<f64>().is_ok();
            let _ = write!(h, "<td{}>{}</td>", if num { " class=\"num\"" } else { "" }, esc(cell));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</tbody>\n</table></div>\n");
}

fn scenario(h: &mut String, i: usize, sc: &ScenarioReport, report_dir: Option<&Path>) -> Result<(), ReportError> {
    let _ = writeln!(h, "<section class=\"scenario\" id=\"scenario-{i}\">\n<h2>Scenario: {}</h2>", esc(&sc.name));
    paragraphs(h, &sc.description);

    h.push_str("<h3>Runs</h3>\n");
    if sc.runs.is_empty() {
        h.push_str("<p class=\"muted\">No run statuses were given.</p>\n");
    } else {
        h.push_str("<ul class=\"runs\">\n");
        let colours = style::colours(sc.runs.iter().map(|r| r.controller.as_str()));
        for (r, c) in sc.runs.iter().zip(colours) {
            let (class, word) = match r.level {
                StatusLevel::Ok => ("ok", "ok"),
                StatusLevel::Warning => ("warning", "warning"),
                StatusLevel::Failed => ("failed", "failed"),
            };
            let _ = writeln!(
                h,
                "<li class=\"{class}\"><span class=\"swatch\" style=\"background:{}\"></span><b>{}</b> <span class=\"badge\">{word}</span> {}</li>",
                c.hex(),
                esc(&r.controller),
                esc(&r.message)
            );
        }
        h.push_str("</ul>\n");
    }

    h.push_str("<h3>Metrics</h3>\n");
    if sc.metrics.headers.is_empty() && sc.metrics.rows.is_empty() {
        h.push_str("<p class=\"muted\">No metrics were given.</p>\n");
    } else {
        table(h, "metrics", &sc.metrics.headers, &sc.metrics.rows);
    }

    if !(sc.population.headers.is_empty() && sc.population.rows.is_empty()) {
        h.push_str("<h3>Across the replicates</h3>\n");
        table(h, "population", &sc.population.headers, &sc.population.rows);
    }
    if let Some(f) = &sc.boxplots {
        figure(h, &i.to_string(), f, report_dir)?;
    }
    if !(sc.budget.headers.is_empty() && sc.budget.rows.is_empty()) {
        h.push_str("<h3>At the common effort budget (an indication: gain-sweep means, no interval)</h3>\n");
        table(h, "budget", &sc.budget.headers, &sc.budget.rows);
    }

    h.push_str("<h3>Robot vs model</h3>\n");
    if sc.differences.is_empty() {
        h.push_str("<p class=\"muted\">The controllers' model is the simulated robot.</p>\n");
    } else {
        let headers = ["Parameter", "Robot", "Model"].map(String::from);
        let rows: Vec<Vec<String>> = sc.differences.iter().map(|d| vec![d.key.clone(), d.robot.clone(), d.model.clone()]).collect();
        table(h, "differences", &headers, &rows);
    }

    h.push_str("<details><summary>Parameters</summary>\n<pre class=\"parameters\">");
    h.push_str(&esc(&sc.parameters));
    h.push_str("</pre>\n</details>\n");

    h.push_str("<h3>Figures</h3>\n");
    if sc.figures.is_empty() {
        h.push_str("<p class=\"muted\">No figures.</p>\n");
    }
    for f in &sc.figures {
        figure(h, &i.to_string(), f, report_dir)?;
    }
    h.push_str("</section>\n");
    Ok(())
}

fn figure(h: &mut String, i: &str, f: &Figure, report_dir: Option<&Path>) -> Result<(), ReportError> {
    let _ = writeln!(h, "<figure id=\"fig-{i}-{}\">", f.kind.slug());
    embed_svg(h, &f.svg, &f.title, true)?;
    h.push_str("\n<figcaption>");
    let _ = write!(h, "<b>{}.</b> {}", esc(&f.title), esc(f.kind.description()));
    figure_notes(h, f);
    if let Some(seed) = f.kind.seed_figures() {
        let _ = write!(h, " <span class=\"muted\">(seed {seed})</span>");
    }
    figure_links(h, f, report_dir, " ");
    h.push_str("</figcaption>\n</figure>\n");
    Ok(())
}

/// An `<img>` showing the SVG file `svg`, embedded as a `data:` URL; `lazy` for figures below
/// the first screen.
fn embed_svg(h: &mut String, svg: &Path, alt: &str, lazy: bool) -> Result<(), ReportError> {
    let bytes = fs::read(svg).map_err(|source| ReportError::ReadFigure { path: svg.to_path_buf(), source })?;
    let _ = write!(h, "<img {}alt=\"{}\" src=\"data:image/svg+xml;base64,", if lazy { "loading=\"lazy\" " } else { "" }, esc(alt));
    base64(h, &bytes);
    h.push_str("\">");
    Ok(())
}

/// A figure's notes, for its caption.
fn figure_notes(h: &mut String, f: &Figure) {
    for note in &f.notes {
        let _ = write!(h, " {}.", esc(note.trim_end_matches('.')));
    }
}

/// Links to a figure's SVG and PNG files, after `sep`, when they lie inside the report's folder.
fn figure_links(h: &mut String, f: &Figure, report_dir: Option<&Path>, sep: &str) {
    if let Some(dir) = report_dir {
        if let (Some(svg), Some(png)) = (relative_href(dir, &f.svg), relative_href(dir, &f.png)) {
            let _ = write!(h, "{sep}<a href=\"{}\">SVG</a> · <a href=\"{}\">PNG</a>", esc(&svg), esc(&png));
        }
    }
}

/// A relative URL from `dir` to `file` when `file` lies inside `dir` (no `..`), with every
/// byte outside `[A-Za-z0-9._~-]` percent-encoded per path segment.
fn relative_href(dir: &Path, file: &Path) -> Option<String> {
    let rel = file.strip_prefix(dir).ok()?;
    let mut segments = Vec::new();
    for c in rel.components() {
        let Component::Normal(s) = c else { return None };
        let mut seg = String::new();
        for b in s.to_str()?.bytes() {
            if b.is_ascii_alphanumeric() || b"._~-".contains(&b) {
                seg.push(char::from(b));
            } else {
                let _ = write!(seg, "%{b:02X}");
            }
        }
        segments.push(seg);
    }
    (!segments.is_empty()).then(|| segments.join("/"))
}

fn colour_key(h: &mut String) {
    h.push_str("<section id=\"colour-key\">\n<h2>Colour key</h2>\n<ul class=\"legend\">\n");
    for k in style::KNOWN.iter().chain(&style::VARIANTS) {
        let _ = writeln!(
            h,
            "<li><span class=\"swatch\" style=\"background:{}\"></span>{} <code>{}</code></li>",
            k.colour.hex(),
            esc(k.label),
            k.key
        );
    }
    let _ =
        writeln!(h, "<li><span class=\"swatch dashed\" style=\"border-color:{}\"></span>reference (dashed)</li>", style::REFERENCE.hex());
    h.push_str(
        "</ul>\n<p class=\"muted\">The first nine and the first other controller are chosen to stay apart for colour-blind \
         readers; the study's six variants (CT with an identified model, the NN ablations) by a smaller margin. Other controllers take \
         further colours in the order they appear in a scenario.</p>\n</section>\n",
    );
}

// ---------------------------------------------------------------------------------------------
// Playback data

/// `{"scenarios":[{"name":…,"ref":{"t":[…],"x":[…],"y":[…]}|null,"robots":[{"name":…,
/// "label":…,"color":"#rrggbb","t":[…],"x":[…],"y":[…],"th":[…]}]}]}`; non-finite numbers
/// are `null`. Strings are JSON-escaped with `<`, `>`, `&` as `\u00XX`, so the block cannot
/// close its `<script>` element.
fn playback_json(h: &mut String, report: &Report) {
    h.push_str("{\"scenarios\":[");
    for (i, sc) in report.scenarios.iter().enumerate() {
        if i > 0 {
            h.push(',');
        }
        h.push_str("{\"name\":");
        json_str(h, &sc.name);
        h.push_str(",\"ref\":");
        match sc.series.iter().find(|s| s.rows.iter().any(|r| r.ref_pose[0].is_finite() && r.ref_pose[1].is_finite())) {
            Some(s) => {
                h.push('{');
                json_fields(h, s.rows, &REF_FIELDS);
                h.push('}');
            }
            None => h.push_str("null"),
        }
        h.push_str(",\"robots\":[");
        let colours = style::colours(sc.series.iter().map(|s| s.controller));
        for (j, (s, c)) in sc.series.iter().zip(colours).enumerate() {
            if j > 0 {
                h.push(',');
            }
            robot_json(h, s, c);
        }
        h.push_str("]}");
    }
    h.push_str("]}");
}

fn robot_json(h: &mut String, s: &Series, colour: Rgb) {
    h.push_str("{\"name\":");
    json_str(h, s.controller);
    h.push_str(",\"label\":");
    json_str(h, style::label(s.controller));
    let _ = write!(h, ",\"color\":\"{}\",", colour.hex());
    json_fields(h, s.rows, &ROBOT_FIELDS);
    h.push('}');
}

/// A playback array: JSON key, value, decimals kept.
type Field = (&'static str, fn(&LogRow) -> f64, usize);

const REF_FIELDS: [Field; 3] = [("t", |r| r.t, 3), ("x", |r| r.ref_pose[0], 4), ("y", |r| r.ref_pose[1], 4)];
const ROBOT_FIELDS: [Field; 4] = [("t", |r| r.t, 3), ("x", |r| r.pose[0], 4), ("y", |r| r.pose[1], 4), ("th", |r| r.pose[2], 3)];

/// `"key":[…]` for each field, over the playback samples of `rows`.
fn json_fields(h: &mut String, rows: &[LogRow], fields: &[Field]) {
    let idx = sample(rows);
    for (i, (key, value, decimals)) in fields.iter().enumerate() {
        if i > 0 {
            h.push(',');
        }
        let _ = write!(h, "\"{key}\":[");
        for (j, &k) in idx.iter().enumerate() {
            if j > 0 {
                h.push(',');
            }
            json_num(h, value(&rows[k]), *decimals);
        }
        h.push(']');
    }
}

/// Indices of the rows kept for playback: the first row at or after each sample time
/// `t₀ + k/f` (f = [`PLAYBACK_HZ`], lowered for very long runs), plus the last row. Rows with
/// a non-finite time are skipped.
fn sample(rows: &[LogRow]) -> Vec<usize> {
    let finite: Vec<usize> = (0..rows.len()).filter(|&k| rows[k].t.is_finite()).collect();
    let (Some(&first), Some(&last)) = (finite.first(), finite.last()) else {
        return Vec::new();
    };
    let (t0, t1) = (rows[first].t, rows[last].t);
    let dt = (1.0 / PLAYBACK_HZ).max((t1 - t0) / MAX_PLAYBACK_SAMPLES as f64);
    let mut out = Vec::new();
    let mut next = t0;
    for &k in &finite {
        if rows[k].t >= next {
            out.push(k);
            next = rows[k].t + dt;
        }
    }
    if out.last() != Some(&last) {
        out.push(last);
    }
    out
}

/// A number with at most `decimals` decimals, trailing zeros trimmed; `null` if not finite.
fn json_num(h: &mut String, v: f64, decimals: usize) {
    if !v.is_finite() {
        h.push_str("null");
        return;
    }
    let mut s = format!("{v:.decimals$}");
    if s.contains('.') {
        let trimmed = s.trim_end_matches('0').trim_end_matches('.').len();
        s.truncate(trimmed);
    }
    if s == "-0" {
        s = "0".into();
    }
    h.push_str(&s);
}

fn json_str(h: &mut String, s: &str) {
    h.push('"');
    for c in s.chars() {
        match c {
            '"' => h.push_str("\\\""),
            '\\' => h.push_str("\\\\"),
            '\n' => h.push_str("\\n"),
            '\r' => h.push_str("\\r"),
            '\t' => h.push_str("\\t"),
            '<' | '>' | '&' | '\u{2028}' | '\u{2029}' => {
                let _ = write!(h, "\\u{:04x}", u32::from(c));
            }
            c if u32::from(c) < 0x20 => {
                let _ = write!(h, "\\u{:04x}", u32::from(c));
            }
            c => h.push(c),
        }
    }
    h.push('"');
}

/// Standard base64 with padding.
pub(crate) fn base64(h: &mut String, bytes: &[u8]) {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    h.reserve(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [chunk[0], chunk.get(1).copied().unwrap_or(0), chunk.get(2).copied().unwrap_or(0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for (k, shift) in [18, 12, 6, 0].into_iter().enumerate() {
            if k <= chunk.len() {
                h.push(char::from(A[(n >> shift) as usize & 63]));
            } else {
                h.push('=');
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escaping() {
        assert_eq!(esc("<script>alert('x')&\"</script>"), "&lt;script&gt;alert(&#39;x&#39;)&amp;&quot;&lt;/script&gt;");
        assert_eq!(esc("a\u{0}b\nc"), "a\u{fffd}b\nc");
        let mut s = String::new();
        json_str(&mut s, "</script><!--\"\\\n\u{2028}");
        assert_eq!(s, r#""\u003c/script\u003e\u003c!--\"\\\n\u2028""#);
    }

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (input, want) in
            [("", ""), ("f", "Zg=="), ("fo", "Zm8="), ("foo", "Zm9v"), ("foob", "Zm9vYg=="), ("fooba", "Zm9vYmE="), ("foobar", "Zm9vYmFy")]
        {
            let mut s = String::new();
            base64(&mut s, input.as_bytes());
            assert_eq!(s, want, "{input}");
        }
    }

    #[test]
    fn numbers() {
        let mut s = String::new();
        for v in [1.0, -0.00001, 0.12345, f64::NAN, f64::NEG_INFINITY, 120.5] {
            json_num(&mut s, v, 4);
            s.push(' ');
        }
        assert_eq!(s, "1 0 0.1235 null null 120.5 ");
    }

    #[test]
    fn playback_sampling_rate_and_last_row() {
        let rows: Vec<LogRow> = (0..=10_000).map(|k| LogRow { t: f64::from(k) * 1e-3, ..Default::default() }).collect();
        let idx = sample(&rows);
        assert_eq!(idx.first(), Some(&0));
        assert_eq!(idx.last(), Some(&10_000));
        assert!((250..=252).contains(&idx.len()), "{}", idx.len());
        let long: Vec<LogRow> = (0..=2_000_000).map(|k| LogRow { t: f64::from(k) * 1e-3, ..Default::default() }).collect();
        assert!(sample(&long).len() <= MAX_PLAYBACK_SAMPLES + 2);
        assert!(sample(&[LogRow { t: f64::NAN, ..Default::default() }]).is_empty());
    }

    #[test]
    fn hrefs_stay_inside_the_report_folder() {
        let d = Path::new("/out");
        assert_eq!(relative_href(d, Path::new("/out/a b.svg")).as_deref(), Some("a%20b.svg"));
        assert_eq!(relative_href(d, Path::new("/out/figs/x.png")).as_deref(), Some("figs/x.png"));
        assert_eq!(relative_href(d, Path::new("/elsewhere/x.png")), None);
        assert_eq!(relative_href(d, Path::new("/out/../x.png")), None);
    }
}
