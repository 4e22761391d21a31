// Drives the built playground in the system's headless Chromium (puppeteer-core; no browser is
// downloaded) and checks it against the CLI. Run by .ci/run after crates/wmr-web/build.sh:
//
//   WMR_BIN=target/release/wmr node crates/wmr-web/test/playground.mjs [PAGE_DIR] [ARTIFACT_DIR]
//
// PAGE_DIR defaults to target/playground, ARTIFACT_DIR to target/playground-test (the
// screenshot, and report.json with the timings and the bit-equality table of docs/playground.md).
// Fails (exit 1) on: a console error or uncaught exception, a failed request, a built-in scenario
// that does not run, a control that does not change the table, a metric that is not the CLI's
// bit for bit, an error message that is not the CLI's, a link that does not reproduce its
// setting, an exported file whose `wmr run` differs, or a page that does not load offline.
import { spawnSync } from "node:child_process";
import { createServer } from "node:http";
import { mkdirSync, mkdtempSync, readFileSync, writeFileSync, statSync, readdirSync } from "node:fs";
import { join, extname, resolve } from "node:path";
import { tmpdir } from "node:os";
import { gzipSync } from "node:zlib";
import puppeteer from "puppeteer-core";

const pageDir = resolve(process.argv[2] || "target/playground");
const artifacts = resolve(process.argv[3] || "target/playground-test");
const wmr = resolve(process.env.WMR_BIN || "target/release/wmr");
const chromium = process.env.CHROMIUM || "/usr/bin/chromium";
mkdirSync(artifacts, { recursive: true });

const failures = [];
const fail = (msg) => { failures.push(msg); console.error("FAIL: " + msg); };
const report = { checks: [], equality: [], timings: [], bundle: {} };
const check = (name) => { report.checks.push(name); console.log("ok: " + name); };

// ------------------------------------------------------------ a static server on loopback

const TYPES = { ".html": "text/html; charset=utf-8", ".js": "text/javascript", ".css": "text/css", ".wasm": "application/wasm" };
// Files served, but not sw.js: the browser checks the service worker's script for an update on
// each navigation from its own process, which the page's offline mode does not cover.
let served = 0;
const server = createServer((req, res) => {
  const path = decodeURIComponent(new URL(req.url, "http://x").pathname);
  const file = join(pageDir, path.endsWith("/") ? path + "index.html" : path);
  if (!file.startsWith(pageDir)) { res.writeHead(403).end(); return; }
  try {
    const body = readFileSync(file);
    if (!path.endsWith("/sw.js")) served++;
    res.writeHead(200, { "content-type": TYPES[extname(file)] || "application/octet-stream" }).end(body);
  } catch {
    res.writeHead(404).end("not found");
  }
});
await new Promise((r) => server.listen(0, "127.0.0.1", r));
const base = `http://127.0.0.1:${server.address().port}/`;

// The page's transfer size: every file it loads, gzip -9 as a server would send it.
for (const f of readdirSync(pageDir)) {
  const bytes = readFileSync(join(pageDir, f));
  report.bundle[f] = { bytes: bytes.length, gzip: gzipSync(bytes, { level: 9 }).length };
}

// ------------------------------------------------------------ the CLI's numbers

const work = mkdtempSync(join(tmpdir(), "wmr-playground-"));
function cli(args, cwd = work) {
  const r = spawnSync(wmr, args, { cwd, encoding: "utf8" });
  return { code: r.status, stdout: r.stdout, stderr: r.stderr };
}
function cliMetrics(scenarioArg, tag) {
  const out = join(work, tag);
  const r = cli(["run", scenarioArg, "--out", out, "--quiet", "--force"]);
  if (r.code !== 0) throw new Error(`wmr run ${scenarioArg}: exit ${r.code}: ${r.stderr}`);
  return JSON.parse(readFileSync(join(out, "metrics.json"), "utf8"));
}
// Same double, or both null (a NaN or undefined metric).
const same = (a, b) => (a === null && b === null) || (typeof a === "number" && Object.is(a, b));

function compareRuns(label, pageRuns, cliRuns, names) {
  let compared = 0;
  for (const name of names) {
    const p = pageRuns.find((r) => r.name === name);
    const c = cliRuns.find((r) => r.name === name);
    if (!p || !c) { fail(`${label}: controller ${name} missing (page: ${!!p}, CLI: ${!!c})`); continue; }
    const keys = Object.keys(c.metrics);
    const differ = keys.filter((k) => !same(p.metrics[k], c.metrics[k]));
    if (p.status !== c.status) differ.push(`status ${p.status} vs ${c.status}`);
    compared += keys.length;
    report.equality.push({ scenario: label, controller: name, metrics: keys.length, equal: keys.length - differ.length, pos_rms_m: c.metrics.pos_rms_m });
    if (differ.length) fail(`${label} ${name}: differ from wmr run in ${differ.map((k) => `${k} (page ${p.metrics[k]}, CLI ${c.metrics[k]})`).join(", ")}`);
  }
  return compared;
}

// ------------------------------------------------------------ the browser

const browser = await puppeteer.launch({
  executablePath: chromium,
  headless: true,
  args: ["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--no-first-run"],
});
try {
  const page = await browser.newPage();
  await page.setViewport({ width: 1280, height: 1000 });
  page.on("console", (m) => { if (m.type() === "error") fail(`console error: ${m.text()}`); });
  page.on("pageerror", (e) => fail(`uncaught exception: ${e.message}`));
  page.on("requestfailed", (r) => { if (!r.url().startsWith("blob:")) fail(`request failed: ${r.url()} ${r.failure()?.errorText}`); });
  page.on("response", (r) => { if (r.status() >= 400) fail(`HTTP ${r.status()}: ${r.url()}`); });

  const runs = () => page.evaluate(() => window.wmrPlayground.runs);
  // A run shown after the n-th, and none in flight or queued.
  const waitRun = async (after, p = page) =>
    p.waitForFunction((n) => window.wmrPlayground.runs > n && window.wmrPlayground.idle, { timeout: 120000 }, after);
  // A fresh page load at `hash` (not a navigation within the page), settled.
  const open = async (hash, p = page) => {
    await p.goto("about:blank");
    await p.goto(base + hash, { waitUntil: "load" });
    await waitRun(0, p);
  };
  const tableText = () => page.$eval("#table tbody", (b) => b.innerText);
  const errorText = () => page.$eval("#error", (e) => (e.hidden ? "" : e.textContent));
  const lastReply = () => page.evaluate(() => window.wmrPlayground.last);

  // First load: the default scenario runs.
  const t0 = Date.now();
  await page.goto(base, { waitUntil: "load" });
  await waitRun(0);
  report.timings.push({ what: "load and first run (study_line, the seed's three)", ms: Date.now() - t0 });
  const paint = await page.evaluate(() => performance.getEntriesByType("paint").map((e) => [e.name, e.startTime]));
  for (const [name, ms] of paint) report.timings.push({ what: name, ms });
  check("the page loads and runs the default scenario");

  // Every built-in scenario, from the menu.
  const names = await page.$$eval("#scenario option", (os) => os.map((o) => o.value).filter(Boolean));
  if (names.length < 9) fail(`only ${names.length} built-in scenarios in the menu`);
  for (const name of names) {
    const n = await runs();
    await page.select("#scenario", name);
    await waitRun(n);
    const reply = await lastReply();
    const err = await errorText();
    if (err) fail(`built-in ${name}: error shown: ${err}`);
    else if (!reply || reply.name !== name || !reply.runs.length) fail(`built-in ${name}: no runs`);
    else if ((await tableText()).split("\n").filter(Boolean).length !== reply.runs.length) fail(`built-in ${name}: the table does not list every run`);
  }
  check(`every built-in scenario loads and runs (${names.length})`);

  // Bit equality with wmr run: two study scenarios, every controller (the page's default runs
  // the seed's three; all ten are selected here), and the line.
  let compared = 0;
  for (const name of ["study_line", "study_disturbed", "line"]) {
    await open(`#s=${name}`);
    const described = await page.evaluate((s) => window.wmrPlayground.ask({ op: "describe", builtin: s }), name);
    const all = described.reply.controllers.map((c) => c.name);
    // Every controller, chosen through the link (c=...).
    await open(`#s=${name}&c=${all.join(",")}`);
    const reply = await lastReply();
    compared += compareRuns(name, reply.runs, cliMetrics(name, `cli-${name}`).runs, all);
    if (name === "study_line") {
      // The speed of the page: the seed's three on a 30 s study scenario, in the worker.
      for (const controllers of [["kinematic_pd", "computed_torque", "nn"], ["kinematic_pd"], ["computed_torque"], ["nn"], ["mpc"]]) {
        let best = Infinity;
        let steps = 0;
        for (let k = 0; k < 3; k++) {
          const r = await page.evaluate((c) => window.wmrPlayground.ask({ op: "run", builtin: "study_line", settings: { controllers: c }, keep: 600 }), controllers);
          best = Math.min(best, r.ms);
          steps = r.reply.runs.reduce((a, x) => a + x.plant_steps, 0);
        }
        report.timings.push({ what: `study_line run in the worker: ${controllers.join(", ")}`, controllers, ms: best, plant_steps: steps, steps_per_s: Math.round(steps / (best / 1000)) });
      }
    }
  }
  check(`the page's metrics equal wmr run's bit for bit (${compared} values, ${report.equality.length} runs)`);

  // A control, by keyboard: the payload slider, then the table changes.
  await open("#s=study_line");
  const before = await tableText();
  let n = await runs();
  await page.focus("#payload-mass");
  for (let k = 0; k < 10; k++) await page.keyboard.press("ArrowRight");
  await waitRun(n);
  if (!page.url().includes("pm=5")) fail(`after 10 × ArrowRight on the payload slider the link is ${page.url()}`);
  const after = await tableText();
  if (after === before) fail("moving the payload slider (keyboard, 10 × ArrowRight) did not change the table");
  else check("a control moved by keyboard (payload mass 0 → 5 kg) changes the table");

  // Switches: learning off freezes the NN's weights (‖Ŵ‖ constant).
  n = await runs();
  await page.click("#learning");
  await waitRun(n);
  const frozen = await lastReply();
  const nn = frozen.runs.find((r) => r.name === "nn");
  const w = nn ? nn.series.w_norm : [];
  if (!nn || !w.length || w.some((x) => x !== w[0])) fail("with NN learning off, ‖Ŵ‖ is not constant");
  else check("NN online learning off: ‖Ŵ‖ stays at its initial value");

  // The URL reproduces the setting, and the exported file runs in the CLI with the same numbers.
  const url = page.url();
  const shown = await lastReply();
  const exported = await page.evaluate(() => window.wmrPlayground.exportText());
  writeFileSync(join(work, "exported.toml"), exported);
  const page2 = await browser.newPage();
  page2.on("console", (m) => { if (m.type() === "error") fail(`console error (second page): ${m.text()}`); });
  await page2.goto(url, { waitUntil: "load" });
  await waitRun(0, page2);
  const again = await page2.evaluate(() => window.wmrPlayground.last);
  const names2 = shown.runs.map((r) => r.name);
  const before2 = failures.length;
  compareRuns("link", again.runs, shown.runs, names2);
  compareRuns("exported file", shown.runs, cliMetrics("exported.toml", "cli-exported").runs, names2);
  if (failures.length === before2) check("a link reproduces the setting, and its exported scenario file gives the same metrics in wmr run");
  await page2.close();

  // A bad file: the CLI's message, word for word.
  const bad = 'name = "bad"\n[robot]\nplatform_mass = -3.0\n[simulation]\nduraton = 3.0\n';
  writeFileSync(join(work, "scenario.toml"), bad);
  const cliErr = cli(["run", "scenario.toml", "--out", "bad-out"]).stderr.trim();
  await page.evaluate(() => { document.querySelector("#file").open = true; });
  await page.$eval("#toml", (t, text) => { t.value = text; }, bad);
  n = await runs();
  await page.click("#run-file");
  await waitRun(n);
  const pageErr = (await errorText()).trim();
  if (pageErr !== cliErr) fail(`the page's message for a bad file is not the CLI's:\n  page: ${pageErr}\n  CLI:  ${cliErr}`);
  else check(`a bad scenario file gets the CLI's message: ${pageErr.split("\n")[0].slice(0, 100)}…`);

  // A run that diverges: the table says so, and the message says when and in which state.
  const slow = 'name = "slow"\n[simulation]\nmax_speed = 0.2\n[[controller]]\nkind = "computed_torque"\n';
  await page.$eval("#toml", (t, text) => { t.value = text; }, slow);
  n = await runs();
  await page.click("#run-file");
  await waitRun(n);
  const status = await page.$eval("#table tbody tr", (tr) => [tr.className, tr.children[1].textContent]);
  const note = await page.$eval("#warnings", (p) => p.textContent);
  if (status[0] !== "diverged" || status[1] !== "diverged" || !/diverged at t = .* exceeds simulation\.max_speed = 0\.2 m\/s/.test(note)) {
    fail(`a diverging run is not shown as such: row ${status}, note ${note}`);
  } else check("a diverged run is marked in the table, with when and why below it");

  // A screenshot for people to look at: study_eight, the seed's three, mid-playback.
  await open("#s=study_eight");
  await page.$eval("#time", (s) => { s.value = String(Math.round(Number(s.max) * 0.6)); s.dispatchEvent(new Event("input")); });
  await page.screenshot({ path: join(artifacts, "playground.png") });
  check("screenshot written: " + join(artifacts, "playground.png"));

  // Offline: the service worker serves every file once the page has loaded.
  await page.evaluate(() => navigator.serviceWorker.ready);
  await page.reload({ waitUntil: "load" });
  await page.evaluate(() => navigator.serviceWorker.ready);
  const servedBefore = served;
  await page.setOfflineMode(true);
  await page.reload({ waitUntil: "load" });
  await waitRun(0);
  if (served !== servedBefore) fail(`offline reload still asked the server for ${served - servedBefore} files`);
  else check("offline: the page reloads and runs from the service worker's cache");
  await page.setOfflineMode(false);
} finally {
  await browser.close();
  server.close();
}

// The native speed of the same work: wmr bench --metrics, same scenario and controllers.
const bench = cli(["bench", "study_line", "--duration", "30", "--controllers", "kinematic_pd,computed_torque,nn,mpc", "--metrics", "--min-time", "1", "--quiet"]);
report.native_bench = bench.stdout.trim().split("\n");
// wasm in Chromium over native, per controller: the page's best of three runs (plant steps per
// second of wall time, metrics and kept rows included) against wmr bench's best_steps_per_s.
report.ratio = {};
for (const line of report.native_bench) {
  const m = line.match(/^bench (\S+) .*best_steps_per_s=(\d+)/);
  const t = m && report.timings.find((x) => x.controllers && x.controllers.length === 1 && x.controllers[0] === m[1]);
  if (t) report.ratio[m[1]] = { wasm_steps_per_s: t.steps_per_s, native_steps_per_s: Number(m[2]), ratio: Number((t.steps_per_s / Number(m[2])).toFixed(3)) };
}
writeFileSync(join(artifacts, "report.json"), JSON.stringify(report, null, 2) + "\n");
console.log(JSON.stringify({ timings: report.timings, bundle: report.bundle, native: report.native_bench, ratio: report.ratio }, null, 2));
if (failures.length) {
  console.error(`${failures.length} failure(s)`);
  process.exit(1);
}
console.log(`playground test passed: ${report.checks.length} checks`);
