//! `wmr tables`: the Markdown tables of a study's output folder (results, verdicts, every
//! comparison, and the robustness envelope), printed, written into marked blocks of a document,
//! or checked against them. docs/study.md's tables are made by it, and CI fails when the
//! committed ones differ from a fresh run of the default study (docs/study.md, "Regenerating").
//!
//! A block of a document is the text between `<!-- wmr tables: NAME -->` and
//! `<!-- /wmr tables -->`, each on a line of its own; `--update` replaces every block whose name
//! it knows and `--check` compares them. The tables come from the JSON files only
//! (`verdicts.json`, `statistics.json`, `envelope.json`), so any output folder of `wmr compare`
//! (and of `wmr envelope`) can be tabled.

use crate::{CliError, Outcome};
use serde_json::Value;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Arguments of `wmr tables`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output folder of `wmr compare` (holds verdicts.json and statistics.json).
    compare: PathBuf,
    /// Output folder of `wmr envelope` (holds envelope.json), for the `envelope` block.
    #[arg(long)]
    envelope: Option<PathBuf>,
    /// Replace the marked blocks of this Markdown file with fresh tables (atomic write).
    #[arg(long, conflicts_with = "check")]
    update: Option<PathBuf>,
    /// Compare the marked blocks of this Markdown file with fresh tables; exit 1 when one
    /// differs, naming it and its first differing line.
    #[arg(long)]
    check: Option<PathBuf>,
}

const OPEN: &str = "<!-- wmr tables: ";
const CLOSE: &str = "<!-- /wmr tables -->";

/// Runs `wmr tables`.
pub fn main(a: Args) -> Result<Outcome, CliError> {
    let blocks = blocks(&a.compare, a.envelope.as_deref())?;
    let Some(doc) = a.update.as_ref().or(a.check.as_ref()) else {
        for (name, text) in &blocks {
            println!("{OPEN}{name} -->\n{text}{CLOSE}\n");
        }
        return Ok(Outcome::Ok);
    };
    let old = std::fs::read_to_string(doc).map_err(|e| format!("{}: cannot read ({e})", doc.display()))?;
    let (new, replaced) = replace_blocks(&old, &blocks).map_err(|e| format!("{}: {e}", doc.display()))?;
    if replaced.is_empty() {
        return Err(format!("{}: no block `{OPEN}NAME -->` … `{CLOSE}` with a known name ({})", doc.display(), names(&blocks)).into());
    }
    if a.update.is_some() {
        if new != old {
            wmr_sim::io::write_atomic(doc, new.as_bytes()).map_err(|e| format!("{}: cannot write ({e})", doc.display()))?;
        }
        println!("{}: {} block(s) regenerated ({})", doc.display(), replaced.len(), replaced.join(", "));
        return Ok(Outcome::Ok);
    }
    match first_difference(&old, &new) {
        None => {
            println!("{}: {} block(s) agree with {} ({})", doc.display(), replaced.len(), a.compare.display(), replaced.join(", "));
            Ok(Outcome::Ok)
        }
        Some((line, was, now)) => {
            eprintln!(
                "{}:{line}: the committed table differs from a fresh run\n  committed: {was}\n  fresh:     {now}\n\
                 regenerate with `wmr tables {} --update {}`",
                doc.display(),
                a.compare.display(),
                doc.display()
            );
            Ok(Outcome::RunFailed)
        }
    }
}

fn names(blocks: &[(String, String)]) -> String {
    blocks.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>().join(", ")
}

pub(crate) fn read_json(path: &Path) -> Result<Value, CliError> {
    let text =
        std::fs::read_to_string(path).map_err(|e| format!("{}: cannot read ({e}); is it an output folder of wmr?", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: not the JSON wmr writes ({e})", path.display()).into())
}

/// The named blocks, in document order.
fn blocks(compare: &Path, envelope: Option<&Path>) -> Result<Vec<(String, String)>, CliError> {
    let verdicts = read_json(&compare.join("verdicts.json"))?;
    let stats = read_json(&compare.join("statistics.json"))?;
    let bad = |file: &str, what: &str| format!("{}: {what} (expected what wmr compare writes)", compare.join(file).display());
    let verdicts = verdicts.as_array().ok_or_else(|| bad("verdicts.json", "not a list of verdicts"))?;
    let stats = stats.as_array().ok_or_else(|| bad("statistics.json", "not a list of statistics rows"))?;
    let mut out = vec![
        ("results".to_string(), results(stats)),
        ("verdicts".to_string(), verdict_table(verdicts)),
        ("comparisons".to_string(), comparisons(verdicts)),
    ];
    if let Some(dir) = envelope {
        let env = read_json(&dir.join("envelope.json"))?;
        out.push(("envelope".to_string(), envelope_table(&env).map_err(|e| format!("{}: {e}", dir.join("envelope.json").display()))?));
    }
    Ok(out)
}

/// Three significant figures; scientific below 1e-3 (so micrometres do not read as 0).
fn num(x: Option<f64>) -> String {
    match x {
        None => "–".into(),
        Some(x) if !x.is_finite() => "–".into(),
        Some(0.0) => "0".into(),
        Some(x) if x.abs() < 1e-3 => format!("{x:.2e}"),
        Some(x) => {
            let digits = (2 - x.abs().log10().floor() as i32).max(0) as usize;
            format!("{x:.digits$}")
        }
    }
}

fn f(v: &Value, key: &str) -> Option<f64> {
    v.get(key).and_then(Value::as_f64)
}

fn s<'a>(v: &'a Value, key: &str) -> &'a str {
    v.get(key).and_then(Value::as_str).unwrap_or("")
}

/// Mean ± standard deviation of the headline metric and mean effort, per row and scenario.
fn results(stats: &[Value]) -> String {
    let headline = wmr_sim::experiment::HEADLINE;
    let effort = wmr_sim::experiment::EFFORT;
    let find = |sc: &str, c: &str, m: &str| {
        stats.iter().find(|r| s(r, "scenario") == sc && s(r, "controller") == c && s(r, "metric") == m).map(|r| &r["stats"])
    };
    grid("row", &distinct(stats, "controller"), &distinct(stats, "scenario"), |c, sc| match (find(sc, c, headline), find(sc, c, effort)) {
        (Some(e), Some(w)) if !e.is_null() => {
            format!("{} ± {} / {} (n = {})", num(f(e, "mean")), num(f(e, "std")), num(f(w, "mean")), f(e, "n").unwrap_or(0.0))
        }
        (Some(_), _) => "no completed run".into(),
        _ => "–".into(),
    })
}

/// The distinct values of `key` in `items`, in order of first appearance.
fn distinct<'a>(items: &'a [Value], key: &str) -> Vec<&'a str> {
    let mut out: Vec<&str> = Vec::new();
    for x in items {
        if !out.contains(&s(x, key)) {
            out.push(s(x, key));
        }
    }
    out
}

/// A Markdown table with one row per `rows` entry (first column `corner`) and one column per
/// `columns` entry (names in backticks), each cell `cell(row, column)`.
fn grid(corner: &str, rows: &[&str], columns: &[&str], cell: impl Fn(&str, &str) -> String) -> String {
    let mut t = format!("| {corner} |");
    for c in columns {
        let _ = write!(t, " `{c}` |");
    }
    t.push_str("\n|---|");
    t.push_str(&"---|".repeat(columns.len()));
    t.push('\n');
    for r in rows {
        let _ = write!(t, "| `{r}` |");
        for c in columns {
            let _ = write!(t, " {} |", cell(r, c));
        }
        t.push('\n');
    }
    t
}

fn outcome_word(o: &str) -> String {
    match o {
        "reproduced" => "**reproduced**".into(),
        "refuted" => "**refuted**".into(),
        other => other.into(),
    }
}

/// One row per verdict: outcome, the count of each comparison outcome, what decided it.
fn verdict_table(verdicts: &[Value]) -> String {
    let mut t = String::from("| verdict | outcome | comparisons | deciding comparisons | failed runs |\n|---|---|---|---|---|\n");
    for v in verdicts {
        let comps = v["evidence"]["comparisons"].as_array().map_or(&[][..], Vec::as_slice);
        let outcome = s(v, "outcome");
        let count = |o: &str| comps.iter().filter(|c| s(c, "outcome") == o).count();
        // A refuted claim is decided by its refuted comparisons; a reproduced one by all; an
        // inconclusive one by those that are not reproduced.
        let deciding: Vec<String> = comps
            .iter()
            .filter(|c| match outcome {
                "refuted" => s(c, "outcome") == "refuted",
                "reproduced" => false,
                _ => s(c, "outcome") != "reproduced",
            })
            .map(|c| {
                let by = if s(c, "decided_by") == "failures" { ", by failed runs" } else { "" };
                format!("{} on {}{by}", s(c, "opponent"), s(c, "scenario"))
            })
            .collect();
        let deciding = if outcome == "reproduced" {
            "all".to_string()
        } else if deciding.is_empty() {
            "–".into()
        } else {
            deciding.join("; ")
        };
        let failed: usize = comps
            .iter()
            .map(|c| {
                let k = &c["completion"];
                (f(k, "subject_only_failed").unwrap_or(0.0)
                    + f(k, "opponent_only_failed").unwrap_or(0.0)
                    + f(k, "both_failed").unwrap_or(0.0)) as usize
            })
            .sum();
        let _ = writeln!(
            t,
            "| `{}` | {} | {}: {} reproduced, {} refuted, {} inconclusive | {deciding} | {} |",
            s(v, "id"),
            outcome_word(outcome),
            comps.len(),
            count("reproduced"),
            count("refuted"),
            count("inconclusive"),
            if failed == 0 { "none".to_string() } else { format!("{failed} replicate pairs with a failed run") }
        );
    }
    t
}

/// Every comparison of every verdict, with its interval, margin and completion counts.
fn comparisons(verdicts: &[Value]) -> String {
    let mut t = String::from(
        "| verdict | opponent | scenario | subject (m) | opponent (m) | difference, interval (m) | margin (m) | completed | outcome |\n\
         |---|---|---|---|---|---|---|---|---|\n",
    );
    for v in verdicts {
        for c in v["evidence"]["comparisons"].as_array().map_or(&[][..], Vec::as_slice) {
            let i = &c["interval"];
            let interval = if i.is_null() {
                "no pairs".to_string()
            } else {
                format!(
                    "{} [{}, {}] at {} %",
                    num(f(i, "diff")),
                    num(f(i, "low")),
                    num(f(i, "high")),
                    num(f(i, "confidence").map(|x| 100.0 * x))
                )
            };
            let k = &c["completion"];
            let n = f(k, "replicates").unwrap_or(0.0);
            let by = if s(c, "decided_by") == "failures" { " (by failed runs)" } else { "" };
            let _ = writeln!(
                t,
                "| `{}` | `{}` | `{}` | {} | {} | {interval} | {} | {}/{n} vs {}/{n} | {}{by} |",
                s(v, "id"),
                s(c, "opponent"),
                s(c, "scenario"),
                num(f(i, "mean_a")),
                num(f(i, "mean_b")),
                num(f(c, "margin")),
                f(k, "subject_completed").unwrap_or(0.0),
                f(k, "opponent_completed").unwrap_or(0.0),
                s(c, "outcome")
            );
        }
    }
    t
}

/// The envelope: one row per variant, one column per claim, from `envelope.json` (`rows` with
/// `variant`, `claim` and `outcome`).
fn envelope_table(env: &Value) -> Result<String, String> {
    let rows = env.get("rows").and_then(Value::as_array).ok_or("no `rows` list (expected what wmr envelope writes)")?;
    Ok(grid("variant", &distinct(rows, "variant"), &distinct(rows, "claim"), |v, c| {
        rows.iter().find(|r| s(r, "variant") == v && s(r, "claim") == c).map_or("–".to_string(), |r| {
            let deciding = r.get("deciding").and_then(Value::as_array).map_or(String::new(), |d| {
                let d: Vec<&str> = d.iter().filter_map(Value::as_str).collect();
                if d.is_empty() || s(r, "outcome") == "reproduced" {
                    String::new()
                } else {
                    format!(" ({})", d.join("; "))
                }
            });
            format!("{}{deciding}", outcome_word(s(r, "outcome")))
        })
    }))
}

/// `doc` with every known block's body replaced, and the names replaced.
fn replace_blocks(doc: &str, blocks: &[(String, String)]) -> Result<(String, Vec<String>), String> {
    let mut out = String::with_capacity(doc.len());
    let mut replaced = Vec::new();
    let mut lines = doc.split_inclusive('\n').enumerate();
    while let Some((k, line)) = lines.next() {
        out.push_str(line);
        let Some(name) = line.trim().strip_prefix(OPEN).and_then(|r| r.strip_suffix("-->")).map(str::trim) else { continue };
        let Some((_, body)) = blocks.iter().find(|(n, _)| n == name) else { continue };
        // Skip the old body up to the closing marker.
        let close = loop {
            match lines.next() {
                Some((_, l)) if l.trim() == CLOSE => break l,
                Some(_) => {}
                None => return Err(format!("line {}: block `{name}` has no closing `{CLOSE}`", k + 1)),
            }
        };
        out.push_str(body);
        out.push_str(close);
        replaced.push(name.to_string());
    }
    Ok((out, replaced))
}

/// The first line (1-based) where `a` and `b` differ, with both lines.
fn first_difference(a: &str, b: &str) -> Option<(usize, String, String)> {
    let (mut x, mut y) = (a.lines(), b.lines());
    for k in 1.. {
        match (x.next(), y.next()) {
            (None, None) => return None,
            (p, q) if p == q => {}
            (p, q) => return Some((k, p.unwrap_or("(end of file)").to_string(), q.unwrap_or("(end of file)").to_string())),
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_are_replaced_between_their_markers_only() {
        let doc = "intro\n<!-- wmr tables: results -->\nold\nold\n<!-- /wmr tables -->\nmiddle\n<!-- wmr tables: other -->\nkeep\n<!-- /wmr tables -->\n";
        let blocks = vec![("results".to_string(), "| new |\n".to_string())];
        let (new, names) = replace_blocks(doc, &blocks).unwrap();
        assert_eq!(names, ["results"]);
        assert_eq!(new, "intro\n<!-- wmr tables: results -->\n| new |\n<!-- /wmr tables -->\nmiddle\n<!-- wmr tables: other -->\nkeep\n<!-- /wmr tables -->\n");
        assert_eq!(replace_blocks(&new, &blocks).unwrap().0, new, "a fixed point");
        assert!(replace_blocks("<!-- wmr tables: results -->\nx\n", &blocks).unwrap_err().contains("no closing"));
        assert_eq!(first_difference(doc, &new).map(|d| d.0), Some(3));
        assert_eq!(first_difference(doc, doc), None);
    }

    #[test]
    fn numbers_keep_three_significant_figures() {
        assert_eq!(num(Some(0.020_734)), "0.0207");
        assert_eq!(num(Some(3.234e-6)), "3.23e-6");
        assert_eq!(num(Some(44.04)), "44.0");
        assert_eq!(num(Some(247.5)), "248");
        assert_eq!(num(Some(99.75)), "99.8");
        assert_eq!(num(None), "–");
        assert_eq!(num(Some(f64::NAN)), "–");
    }
}
