//! Every command the documentation quotes still works.
//!
//! From the fenced shell blocks (untagged, `sh`, `bash`, `shell`, `console`) of README.md,
//! CONTRIBUTING.md and docs/*.md, every line that is a `wmr …` command (also written
//! `./target/release/wmr …` or `cargo run [--release] -p wmr-cli -- …`, after an optional `$ `
//! prompt) is parsed by the CLI's own clap parser (`wmr_cli::parse_args`). A trailing comment,
//! a redirection or pipe and what follows it are dropped, continuation lines are joined, and
//! nothing is expanded (`runs/*.csv` stays as written). A `cargo run/test/bench -p CRATE
//! --example/--test/--bench NAME` line must name a target that exists, and the arguments after
//! `--` of an example that is the wmr CLI (it calls `main_with` or `main_from`) are parsed too.
//! The commands whose inputs are all built in and that write nothing (`scenario list/show`,
//! `controller list`, `sweep … --check`) are run with the `wmr` binary and must exit 0.
//! Inline code spans `` `wmr SUB …` `` must name a subcommand that exists.
//!
//! A failure lists `file:line`, the command and clap's (or the binary's) message for each.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// The repository root (the workspace's README.md, docs/).
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").canonicalize().expect("repository root")
}

/// The documentation files: README.md, CONTRIBUTING.md and docs/*.md, in a fixed order.
fn doc_files(root: &Path) -> Vec<PathBuf> {
    let mut files = vec![root.join("README.md"), root.join("CONTRIBUTING.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root.join("docs"))
        .expect("docs/")
        .map(|e| e.expect("docs/ entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    docs.sort();
    files.extend(docs);
    files
}

/// A shell line quoted in a fenced block: its 1-based line number (the first, for joined
/// continuation lines) and its text.
#[derive(Debug, PartialEq)]
struct Quoted {
    line: usize,
    text: String,
}

/// The info strings of the fenced blocks whose lines are shell commands.
const SHELL_FENCES: &[&str] = &["", "sh", "bash", "shell", "console"];

/// The lines of the fenced shell blocks of a Markdown text, continuations (`\` at the end)
/// joined.
fn shell_lines(markdown: &str) -> Vec<Quoted> {
    let mut out = Vec::new();
    // Some(fence marker, is a shell block) while inside a fenced block.
    let mut fence: Option<(&str, bool)> = None;
    let mut pending: Option<Quoted> = None;
    for (i, raw) in markdown.lines().enumerate() {
        let trimmed = raw.trim_start();
        let marker = ["```", "~~~"].into_iter().find(|m| trimmed.starts_with(m));
        match (fence, marker) {
            (None, Some(m)) => {
                let info = trimmed.trim_start_matches(m).split_whitespace().next().unwrap_or("").to_ascii_lowercase();
                fence = Some((m, SHELL_FENCES.contains(&info.as_str())));
                continue;
            }
            (Some((open, _)), Some(m)) if m == open && trimmed.trim_start_matches(m).trim().is_empty() => {
                fence = None;
                out.extend(pending.take());
                continue;
            }
            _ => {}
        }
        if fence.is_none_or(|(_, shell)| !shell) {
            continue;
        }
        let (text, continues) = match raw.trim_end().strip_suffix('\\') {
            Some(head) => (head, true),
            None => (raw.trim_end(), false),
        };
        let quoted = match pending.take() {
            Some(mut q) => {
                q.text.push(' ');
                q.text.push_str(text.trim());
                q
            }
            None => Quoted { line: i + 1, text: text.trim().to_string() },
        };
        if continues {
            pending = Some(quoted);
        } else {
            out.push(quoted);
        }
    }
    out.extend(pending);
    out
}

/// Splits a shell line into words as a POSIX shell would, without expanding anything: quotes
/// group and are removed, a backslash escapes, and an unquoted `#` that starts a word (a
/// comment) or an unquoted `|`, `;`, `&`, `<`, `>` (a pipe, list or redirection) ends the first
/// command. A file-descriptor number right before a redirection (`2>`) is dropped.
fn words(line: &str) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    let mut word = String::new();
    let mut in_word = false;
    let mut chars = line.chars();
    while let Some(c) = chars.next() {
        match c {
            ' ' | '\t' => {
                if in_word {
                    out.push(std::mem::take(&mut word));
                    in_word = false;
                }
            }
            '#' if !in_word => break,
            '|' | ';' | '&' | '<' | '>' => {
                if in_word && !(matches!(c, '<' | '>') && word.chars().all(|d| d.is_ascii_digit())) {
                    out.push(std::mem::take(&mut word));
                }
                return Ok(out);
            }
            '\'' => {
                in_word = true;
                loop {
                    match chars.next() {
                        Some('\'') => break,
                        Some(q) => word.push(q),
                        None => return Err(format!("unterminated ' in `{line}`")),
                    }
                }
            }
            '"' => {
                in_word = true;
                loop {
                    match chars.next() {
                        Some('"') => break,
                        Some('\\') => word.extend(chars.next()),
                        Some(q) => word.push(q),
                        None => return Err(format!("unterminated \" in `{line}`")),
                    }
                }
            }
            '\\' => {
                in_word = true;
                word.extend(chars.next());
            }
            _ => {
                in_word = true;
                word.push(c);
            }
        }
    }
    if in_word {
        out.push(word);
    }
    Ok(out)
}

/// What a quoted line asks for.
#[derive(Debug, PartialEq)]
enum Invocation {
    /// The wmr command line with these arguments (without the program name).
    Wmr(Vec<String>),
    /// `cargo run/test/bench -p CRATE --example/--test/--bench NAME [-- ARGS]`.
    CargoTarget { krate: String, kind: &'static str, name: String, args: Vec<String> },
    /// Anything else (another program, `cargo test --workspace`, …): not checked.
    Other,
}

/// Classifies a line's words: leading `NAME=value` assignments and a `$ ` prompt are skipped.
fn invocation(mut w: &[String]) -> Invocation {
    if w.first().is_some_and(|s| s == "$") {
        w = &w[1..];
    }
    while w.first().is_some_and(|s| s.contains('=') && !s.starts_with('-')) {
        w = &w[1..];
    }
    let Some(program) = w.first() else { return Invocation::Other };
    if matches!(program.as_str(), "wmr" | "./target/release/wmr" | "target/release/wmr") {
        return Invocation::Wmr(w[1..].to_vec());
    }
    if program != "cargo" || !matches!(w.get(1).map(String::as_str), Some("run" | "test" | "bench")) {
        return Invocation::Other;
    }
    let split = w.iter().position(|s| s == "--").unwrap_or(w.len());
    let (cargo, args) = (&w[..split], w.get(split + 1..).unwrap_or(&[]).to_vec());
    let value = |flags: &[&str]| cargo.windows(2).find(|p| flags.contains(&p[0].as_str())).map(|p| p[1].clone());
    let krate = value(&["-p", "--package"]);
    let target = [("--example", "examples"), ("--test", "tests"), ("--bench", "benches")]
        .into_iter()
        .find_map(|(flag, kind)| value(&[flag]).map(|name| (kind, name)));
    match (krate, target) {
        (Some(krate), Some((kind, name))) => Invocation::CargoTarget { krate, kind, name, args },
        (Some(krate), None) if krate == "wmr-cli" && w[1] == "run" && split < w.len() => Invocation::Wmr(args),
        _ => Invocation::Other,
    }
}

/// The source of a cargo target, if it exists: `crates/CRATE/KIND/NAME.rs` or `…/NAME/main.rs`.
fn target_source(root: &Path, krate: &str, kind: &str, name: &str) -> Option<PathBuf> {
    let dir = root.join("crates").join(krate).join(kind);
    [dir.join(format!("{name}.rs")), dir.join(name).join("main.rs")].into_iter().find(|p| p.is_file())
}

/// Whether a command only reads built-in or existing inputs and writes nothing, so that the
/// test can run it: `scenario list|show`, `controller list`, or `--check`; every positional
/// argument that looks like a path must exist (relative to the repository root).
fn runnable(args: &[String], root: &Path) -> bool {
    let read_only = matches!(args.first().map(String::as_str), Some("scenario" | "controller")) || args.iter().any(|a| a == "--check");
    let looks_like_path = |a: &&String| !a.starts_with('-') && (a.contains('/') || a.contains('.'));
    read_only && args.iter().filter(looks_like_path).all(|a| root.join(a).exists())
}

/// Runs the `wmr` binary in the repository root; `Err` holds its exit status and stderr.
fn run_wmr(args: &[String], root: &Path) -> Result<(), String> {
    let out = Command::new(env!("CARGO_BIN_EXE_wmr"))
        .args(args)
        .current_dir(root)
        .stdin(Stdio::null())
        .output()
        .map_err(|e| format!("cannot start wmr: {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!("exited with {}: {}", out.status, String::from_utf8_lossy(&out.stderr).trim()))
    }
}

/// `wmr_cli::parse_args` on a command's arguments.
fn parse(args: &[String]) -> Result<(), String> {
    wmr_cli::parse_args(std::iter::once("wmr".to_string()).chain(args.iter().cloned()))
}

/// The inline code spans of a text that start with `wmr `, with their 1-based line.
fn inline_wmr_spans(markdown: &str) -> Vec<Quoted> {
    let mut out = Vec::new();
    let mut in_fence = false;
    for (i, line) in markdown.lines().enumerate() {
        let t = line.trim_start();
        if t.starts_with("```") || t.starts_with("~~~") {
            in_fence = !in_fence;
            continue;
        }
        if in_fence {
            continue;
        }
        // Spans are the odd pieces between single backticks.
        for span in line.split('`').skip(1).step_by(2) {
            if span.starts_with("wmr ") {
                out.push(Quoted { line: i + 1, text: span.to_string() });
            }
        }
    }
    out
}

/// What the check of all the documentation found.
#[derive(Default)]
struct Tally {
    parsed: usize,
    ran: usize,
    targets: usize,
    inline: usize,
    failures: Vec<String>,
}

fn check_docs(root: &Path) -> Tally {
    let mut tally = Tally::default();
    for path in doc_files(root) {
        let name = path.strip_prefix(root).unwrap_or(&path).display().to_string();
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) => {
                tally.failures.push(format!("{name}: cannot read: {e}"));
                continue;
            }
        };
        for q in shell_lines(&text) {
            let at = format!("{name}:{}: `{}`", q.line, q.text);
            let w = match words(&q.text) {
                Ok(w) => w,
                Err(e) => {
                    tally.failures.push(format!("{at}: {e}"));
                    continue;
                }
            };
            let wmr_args = match invocation(&w) {
                Invocation::Wmr(args) => args,
                Invocation::CargoTarget { krate, kind, name: target, args } => {
                    tally.targets += 1;
                    let Some(source) = target_source(root, &krate, kind, &target) else {
                        tally.failures.push(format!("{at}: crate `{krate}` has no target `{target}` in crates/{krate}/{kind}/"));
                        continue;
                    };
                    let src = std::fs::read_to_string(&source).unwrap_or_default();
                    if kind == "examples" && !args.is_empty() && (src.contains("main_with(") || src.contains("main_from(")) {
                        args
                    } else {
                        continue;
                    }
                }
                Invocation::Other => continue,
            };
            tally.parsed += 1;
            if let Err(e) = parse(&wmr_args) {
                tally.failures.push(format!("{at}: does not parse:\n{}", e.trim_end()));
                continue;
            }
            if runnable(&wmr_args, root) {
                tally.ran += 1;
                if let Err(e) = run_wmr(&wmr_args, root) {
                    tally.failures.push(format!("{at}: {e}"));
                }
            }
        }
        for q in inline_wmr_spans(&text) {
            // Up to two lower-case words after `wmr`, with `--help` appended: that parses when
            // the first is a subcommand and the second, for `scenario` and `controller`, one
            // of their actions (elsewhere a positional such as a built-in name, which passes).
            // Flags, file names, placeholders in capitals and what follows them are not
            // checked: an inline span is prose, not always a whole command.
            let w: Vec<String> = q.text.split_whitespace().skip(1).take(2).map(str::to_string).collect();
            let word_ok = |s: &String| {
                s.starts_with(|c: char| c.is_ascii_lowercase()) && s.chars().all(|c| c.is_ascii_lowercase() || c == '_' || c == '-')
            };
            let mut args: Vec<String> = w.iter().take_while(|s| word_ok(s)).cloned().collect();
            if args.is_empty() {
                continue;
            }
            tally.inline += 1;
            args.push("--help".into());
            if let Err(e) = parse(&args) {
                tally.failures.push(format!("{name}:{}: `{}`: no such subcommand:\n{}", q.line, q.text, e.trim_end()));
            }
        }
    }
    tally
}

#[test]
fn every_quoted_wmr_command_parses_and_the_built_in_ones_run() {
    let root = root();
    let tally = check_docs(&root);
    println!(
        "{} wmr commands parsed, {} of them run, {} cargo targets checked, {} inline spans",
        tally.parsed, tally.ran, tally.targets, tally.inline
    );
    assert!(tally.failures.is_empty(), "{} quoted command(s) fail:\n\n{}", tally.failures.len(), tally.failures.join("\n\n"));
    // The extractor must have found the README's tour and its examples, not silently nothing.
    assert!(tally.parsed >= 20, "only {} wmr commands found in the documentation", tally.parsed);
    assert!(tally.ran >= 4, "only {} built-in commands run", tally.ran);
    assert!(tally.targets >= 5, "only {} cargo targets found", tally.targets);
}

/// The extractor on a made-up page: what it finds, with which line, and what it leaves alone.
#[test]
fn the_extractor_finds_commands_in_shell_blocks_only() {
    let page = "\
text `wmr compare` and `wmr nosuch`
```sh
wmr run line --out runs/   # a comment
$ wmr scenario show line > my.toml
wmr sweep payload_mc \\
    --check
WMR_X=1 cargo run --release -p wmr-cli -- bench --min-time 2
cargo run --release -p wmr-sim --example quickstart
cargo test --workspace --release
```
```toml
wmr = 1
```
```rust
wmr run x
```
";
    let lines = shell_lines(page);
    let texts: Vec<&str> = lines.iter().map(|q| q.text.as_str()).collect();
    assert_eq!(lines.iter().map(|q| q.line).collect::<Vec<_>>(), [3, 4, 5, 7, 8, 9]);
    assert_eq!(texts[2], "wmr sweep payload_mc --check");
    let inv: Vec<Invocation> = lines.iter().map(|q| invocation(&words(&q.text).unwrap())).collect();
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    assert_eq!(inv[0], Invocation::Wmr(s(&["run", "line", "--out", "runs/"])));
    assert_eq!(inv[1], Invocation::Wmr(s(&["scenario", "show", "line"])));
    assert_eq!(inv[2], Invocation::Wmr(s(&["sweep", "payload_mc", "--check"])));
    assert_eq!(inv[3], Invocation::Wmr(s(&["bench", "--min-time", "2"])));
    assert_eq!(inv[4], Invocation::CargoTarget { krate: "wmr-sim".into(), kind: "examples", name: "quickstart".into(), args: vec![] });
    assert_eq!(inv[5], Invocation::Other);
    let spans: Vec<String> = inline_wmr_spans(page).into_iter().map(|q| q.text).collect();
    assert_eq!(spans, ["wmr compare", "wmr nosuch"]);
    assert_eq!(words("wmr identify 'a b.csv' x\\ y 2>/dev/null").unwrap(), s(&["wmr", "identify", "a b.csv", "x y"]));
}

/// The checks can fail: a wrong flag, a missing argument, an unknown subcommand, a missing
/// example and a built-in command that exits non-zero are each reported with their line.
#[test]
fn wrong_commands_are_reported_with_file_and_line() {
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    let e = parse(&s(&["compare", "--no-such-flag"])).unwrap_err();
    assert!(e.contains("--no-such-flag"), "{e}");
    assert!(parse(&s(&["run", "line"])).unwrap_err().contains("--out"));
    assert!(parse(&s(&["scenario", "lst", "--help"])).is_err());
    assert!(parse(&s(&["compare", "--help"])).is_ok());
    let root = root();
    assert!(target_source(&root, "wmr-sim", "examples", "quickstart").is_some());
    assert!(target_source(&root, "wmr-sim", "examples", "no_such_example").is_none());
    assert!(runnable(&s(&["scenario", "show", "no_such_scenario"]), &root));
    assert!(run_wmr(&s(&["scenario", "show", "no_such_scenario"]), &root).unwrap_err().contains("no_such_scenario"));
    assert!(!runnable(&s(&["sweep", "my_sweep.toml", "--check"]), &root), "a placeholder file is parsed, not run");
    assert!(!runnable(&s(&["run", "line", "--out", "x/"]), &root), "a command that writes is not run");

    // A page with one good and two bad commands: exactly the bad ones, with file:line.
    let dir = crate::TestDir::new("docs-commands");
    std::fs::create_dir_all(dir.join("docs")).unwrap();
    std::fs::create_dir_all(dir.join("crates")).unwrap();
    std::fs::write(dir.join("README.md"), "```sh\nwmr controller list\nwmr compare --replicate 3\n```\n").unwrap();
    std::fs::write(dir.join("CONTRIBUTING.md"), "x\n").unwrap();
    std::fs::write(dir.join("docs/a.md"), "\n```\ncargo run -p wmr-sim --example gone\n```\n").unwrap();
    let tally = check_docs(&dir);
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(tally.failures.len(), 2, "{:#?}", tally.failures);
    assert!(tally.failures[0].starts_with("README.md:3: `wmr compare --replicate 3`: does not parse"), "{}", tally.failures[0]);
    assert!(tally.failures[0].contains("--replicate"), "{}", tally.failures[0]);
    assert!(tally.failures[1].starts_with("docs/a.md:3:") && tally.failures[1].contains("gone"), "{}", tally.failures[1]);
    assert_eq!((tally.parsed, tally.ran), (2, 1));
}
