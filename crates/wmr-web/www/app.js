// The wmr playground (docs/playground.md). Plain JavaScript, no dependencies: the controls edit
// a scenario (wmr_web::Settings), the simulator thread (worker.js, wmr_web.wasm) runs it, and
// this file draws what came back. The page's state lives in the URL's fragment, so a link
// reproduces a setting; "Export scenario file" saves the file that ran.
"use strict";

// Tableau 10: distinct in colour and in lightness; one per controller entry, by its index.
const COLORS = ["#4e79a7", "#f28e2b", "#e15759", "#76b7b2", "#59a14f", "#edc948", "#b07aa1", "#ff9da7", "#9c755f", "#bab0ac"];
// The seed's three controllers: what a study scenario runs when no selection is given.
const SEED = ["kinematic_pd", "computed_torque", "nn"];
const KEEP = 600; // points per curve (the metrics use every logged row regardless)
const $ = (id) => document.getElementById(id);

// ---------------------------------------------------------------- the simulator thread

let worker = null;
let nextId = 1;
const waiting = new Map();

function startWorker() {
  worker = new Worker("worker.js");
  worker.onmessage = (e) => {
    const { id, text, ms, failed } = e.data;
    const done = waiting.get(id);
    waiting.delete(id);
    if (failed !== undefined) {
      // The module trapped: it cannot be used again. A fresh worker serves the next request.
      worker.terminate();
      startWorker();
      done.reject(new Error(`the simulator stopped (${failed}); it has been restarted`));
    } else {
      done.resolve({ reply: JSON.parse(text), ms });
    }
  };
}

function ask(request) {
  return new Promise((resolve, reject) => {
    const id = nextId++;
    waiting.set(id, { resolve, reject });
    worker.postMessage({ id, request });
  });
}

// ---------------------------------------------------------------- state and the URL

const state = defaults("study_line");
let builtins = [];
let described = null; // the describe reply of the current scenario
let last = null; // the last run reply
let running = false;
let dirty = false;
let loading = false; // a scenario is being described

function defaults(scenario) {
  return { scenario, toml: null, controllers: null, payloadMass: 0, payloadOffset: 0, viscous: null, coulomb: null, disturbances: true, learning: true, gains: [] };
}

function resetSettings() {
  Object.assign(state, defaults(state.scenario), { scenario: state.scenario, toml: state.toml });
}

function toBase64Url(text) {
  const bytes = new TextEncoder().encode(text);
  let s = "";
  for (let i = 0; i < bytes.length; i += 0x8000) s += String.fromCharCode(...bytes.subarray(i, i + 0x8000));
  return btoa(s).replace(/\+/g, "-").replace(/\//g, "_").replace(/=+$/, "");
}

function fromBase64Url(b64) {
  const s = atob(b64.replace(/-/g, "+").replace(/_/g, "/"));
  return new TextDecoder().decode(Uint8Array.from(s, (c) => c.charCodeAt(0)));
}

function writeUrl() {
  const p = new URLSearchParams();
  if (state.toml !== null) p.set("toml", toBase64Url(state.toml));
  else p.set("s", state.scenario);
  if (state.controllers) p.set("c", state.controllers.join(","));
  if (state.payloadMass) p.set("pm", String(state.payloadMass));
  if (state.payloadOffset) p.set("po", String(state.payloadOffset));
  if (state.viscous !== null) p.set("fv", String(state.viscous));
  if (state.coulomb !== null) p.set("fc", String(state.coulomb));
  if (!state.disturbances) p.set("d", "0");
  if (!state.learning) p.set("l", "0");
  if (state.gains.length) p.set("g", JSON.stringify(state.gains));
  history.replaceState(null, "", "#" + p.toString());
}

function readUrl() {
  const p = new URLSearchParams(location.hash.slice(1));
  const num = (k) => (p.has(k) && Number.isFinite(Number(p.get(k))) ? Number(p.get(k)) : null);
  Object.assign(state, defaults(p.get("s") || "study_line"));
  if (p.has("toml")) {
    try {
      state.toml = fromBase64Url(p.get("toml"));
      state.scenario = "";
    } catch {
      showError("the link's scenario file (`toml=`) is not valid base64url text; the default scenario is shown");
    }
  }
  if (p.get("c")) state.controllers = p.get("c").split(",");
  state.payloadMass = num("pm") ?? 0;
  state.payloadOffset = num("po") ?? 0;
  state.viscous = num("fv");
  state.coulomb = num("fc");
  state.disturbances = p.get("d") !== "0";
  state.learning = p.get("l") !== "0";
  if (p.has("g")) {
    try {
      const g = JSON.parse(p.get("g"));
      if (Array.isArray(g)) state.gains = g.filter((e) => Array.isArray(e) && e.length === 3).map((e) => e.map(String));
    } catch {
      showError("the link's gains (`g=`) are not valid JSON; the scenario's gains are used");
    }
  }
}

function source() {
  return state.toml !== null ? { toml: state.toml, origin: "scenario.toml" } : { builtin: state.scenario };
}

function settings() {
  const s = { disturbances: state.disturbances, learning: state.learning };
  s.controllers = selectedControllers();
  if (state.payloadMass || state.payloadOffset) s.payload = { mass: state.payloadMass, offset: state.payloadOffset };
  if (state.viscous !== null) s.viscous = state.viscous;
  if (state.coulomb !== null) s.coulomb = state.coulomb;
  s.gains = state.gains.map(([controller, key, value]) => ({ controller, key, value }));
  return s;
}

function selectedControllers() {
  if (state.controllers) return state.controllers;
  const names = described ? described.controllers.map((c) => c.name) : [];
  const seed = names.filter((n) => SEED.includes(n));
  return seed.length === SEED.length ? seed : names;
}

// ---------------------------------------------------------------- messages

function showError(text) {
  const box = $("error");
  box.textContent = text;
  box.hidden = !text;
}

// ---------------------------------------------------------------- loading a scenario

async function loadScenario() {
  const sel = $("scenario");
  sel.value = state.toml !== null ? "" : state.scenario;
  const b = builtins.find((x) => x.name === state.scenario);
  if (state.toml === null && b) $("toml").value = b.toml;
  else if (state.toml !== null) $("toml").value = state.toml;
  loading = true;
  const { reply } = await ask({ op: "describe", ...source() }).finally(() => (loading = false));
  if (!reply.ok) {
    described = null;
    showError("error: " + reply.error);
    last = null;
    window.wmrPlayground.runs++;
    render();
    return;
  }
  described = reply;
  $("description").textContent = reply.description;
  buildControls();
  await run();
}

function colorOf(name) {
  const i = described ? described.controllers.findIndex((c) => c.name === name) : 0;
  return COLORS[(i < 0 ? 0 : i) % COLORS.length];
}

function fmtNumber(x) {
  return Number.isInteger(x) ? x.toFixed(1) : String(x);
}

function gainText(g) {
  return g.array ? g.value.map(fmtNumber).join(", ") : fmtNumber(g.value[0]);
}

// A gain field's text as a TOML literal, or null when it is not numbers.
function gainLiteral(text, array) {
  const parts = text.split(",").map((s) => s.trim());
  const nums = parts.map(Number);
  if (parts.some((s) => s === "") || nums.some((x) => !Number.isFinite(x))) return null;
  if (!array && nums.length !== 1) return null;
  const lit = nums.map(fmtNumber);
  return array ? `[${lit.join(", ")}]` : lit[0];
}

function buildControls() {
  const d = described;
  const chosen = selectedControllers();
  const list = $("controller-list");
  list.replaceChildren();
  for (const c of d.controllers) {
    const label = document.createElement("label");
    const box = document.createElement("input");
    box.type = "checkbox";
    box.value = c.name;
    box.checked = chosen.includes(c.name);
    box.addEventListener("change", () => {
      const on = [...list.querySelectorAll("input:checked")].map((x) => x.value);
      state.controllers = on;
      changed();
    });
    const sw = document.createElement("span");
    sw.className = "swatch";
    sw.style.background = colorOf(c.name);
    label.append(box, sw, c.name === c.kind ? c.name : `${c.name} (${c.kind})`);
    list.append(label);
  }
  const gains = $("gain-list");
  gains.replaceChildren();
  for (const c of d.controllers) {
    const det = document.createElement("details");
    det.className = "controller";
    const sum = document.createElement("summary");
    const sw = document.createElement("span");
    sw.className = "swatch";
    sw.style.background = colorOf(c.name);
    sum.append(sw, c.name);
    det.append(sum);
    for (const g of c.gains) {
      const row = document.createElement("div");
      row.className = "gain";
      const id = `gain-${c.name}-${g.key}`.replace(/[^A-Za-z0-9_-]/g, "_");
      const lab = document.createElement("label");
      lab.htmlFor = id;
      lab.textContent = g.key;
      const inp = document.createElement("input");
      inp.type = "text";
      inp.id = id;
      inp.inputMode = "decimal";
      const edit = state.gains.find(([n, k]) => n === c.name && k === g.key);
      inp.value = edit ? edit[2].replace(/^\[|\]$/g, "") : gainText(g);
      inp.addEventListener("change", () => {
        const lit = gainLiteral(inp.value, g.array);
        state.gains = state.gains.filter(([n, k]) => !(n === c.name && k === g.key));
        if (lit === null) {
          showError(`error: gain \`${g.key}\` of \`${c.name}\` = ${JSON.stringify(inp.value)}: expected ${g.array ? "numbers separated by commas" : "a number"}`);
          return;
        }
        if (lit !== (g.array ? `[${gainText(g)}]` : gainText(g))) state.gains.push([c.name, g.key, lit]);
        changed();
      });
      row.append(lab, inp);
      det.append(row);
    }
    gains.append(det);
  }
  const r = d.robot;
  setSlider("payload-mass", state.payloadMass);
  setSlider("payload-offset", state.payloadOffset);
  setSlider("viscous", state.viscous ?? r.viscous);
  setSlider("coulomb", state.coulomb ?? r.coulomb);
  $("robot-note").textContent =
    `The scenario's true robot: platform ${r.platform_mass} kg, centre of mass ${r.com_offset} m ahead of the axle, ` +
    `inertia ${r.platform_inertia} kg·m². A payload is a point mass added to it.`;
  $("disturbance-count").textContent = String(d.disturbances);
  $("disturbances").checked = state.disturbances;
  $("disturbances").disabled = d.disturbances === 0;
  $("learning").checked = state.learning;
  $("learning").disabled = !d.controllers.some((c) => c.kind === "nn");
}

function setSlider(id, v) {
  const s = $(id);
  if (Number(s.max) < v) s.max = String(v);
  s.value = String(v);
  $(id + "-out").textContent = String(v);
}

// ---------------------------------------------------------------- running

function changed() {
  writeUrl();
  run();
}

async function run() {
  if (!described) return;
  if (running) {
    dirty = true; // the latest state runs when this one is back
    return;
  }
  running = true;
  dirty = false;
  const request = { op: "run", ...source(), settings: settings(), keep: KEEP };
  try {
    const { reply, ms } = await ask(request);
    if (reply.ok) {
      last = reply;
      last.ms = ms;
      showError("");
    } else {
      showError("error: " + reply.error);
    }
  } catch (e) {
    showError("error: " + e.message);
  }
  running = false;
  window.wmrPlayground.runs++;
  render();
  if (dirty) run();
}

// ---------------------------------------------------------------- drawing

function css(name) {
  return getComputedStyle(document.documentElement).getPropertyValue(name).trim() || "#888";
}

function niceTicks(lo, hi, n) {
  if (!(hi > lo)) return [lo];
  const raw = (hi - lo) / n;
  const mag = Math.pow(10, Math.floor(Math.log10(raw)));
  const step = [1, 2, 5, 10].map((m) => m * mag).find((s) => s >= raw);
  const ticks = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) ticks.push(Math.abs(v) < step * 1e-9 ? 0 : v);
  return ticks;
}

function tickLabel(v) {
  const a = Math.abs(v);
  return a !== 0 && (a < 1e-3 || a >= 1e5) ? v.toExponential(0) : String(Number(v.toPrecision(6)));
}

// A chart's frame: canvas set up for the device's pixels, a map from data to pixels, axes.
function frame(canvas, xr, yr, { xlabel, ylabel, equal = false, log = false }) {
  // Drawn at the size it is shown (CSS pixels × the device's ratio), in the aspect of its
  // width and height attributes, so that text is the same size in every chart.
  const dpr = window.devicePixelRatio || 1;
  const aspect = Number(canvas.dataset.h || (canvas.dataset.h = canvas.height)) / Number(canvas.dataset.w || (canvas.dataset.w = canvas.width));
  const W = canvas.clientWidth || Number(canvas.dataset.w);
  const H = Math.round(W * aspect);
  canvas.width = W * dpr;
  canvas.height = H * dpr;
  const g = canvas.getContext("2d");
  g.setTransform(dpr, 0, 0, dpr, 0, 0);
  g.clearRect(0, 0, W, H);
  const m = { l: 62, r: 12, t: 10, b: 38 };
  const pw = W - m.l - m.r;
  const ph = H - m.t - m.b;
  let [x0, x1] = xr;
  let [y0, y1] = yr;
  if (log) [y0, y1] = [Math.log10(y0), Math.log10(y1)];
  if (!(x1 > x0)) [x0, x1] = [x0 - 1, x0 + 1];
  if (!(y1 > y0)) [y0, y1] = [y0 - 1, y0 + 1];
  if (equal) {
    // The same metres per pixel on both axes, the ranges centred.
    const s = Math.max((x1 - x0) / pw, (y1 - y0) / ph);
    const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
    [x0, x1] = [cx - (s * pw) / 2, cx + (s * pw) / 2];
    [y0, y1] = [cy - (s * ph) / 2, cy + (s * ph) / 2];
  }
  const X = (x) => m.l + ((x - x0) / (x1 - x0)) * pw;
  const Y = (y) => m.t + ph - (((log ? Math.log10(Math.max(y, 1e-300)) : y) - y0) / (y1 - y0)) * ph;
  const fg = css("--fg"), line = css("--line"), muted = css("--muted");
  g.font = "12px system-ui, sans-serif";
  g.lineWidth = 1;
  g.strokeStyle = line;
  g.fillStyle = muted;
  g.textAlign = "center";
  g.textBaseline = "top";
  for (const t of niceTicks(x0, x1, 7)) {
    g.beginPath(); g.moveTo(X(t), m.t); g.lineTo(X(t), m.t + ph); g.stroke();
    g.fillText(tickLabel(t), X(t), m.t + ph + 4);
  }
  g.textAlign = "right";
  g.textBaseline = "middle";
  const yt = log ? niceTicks(Math.floor(y0), Math.ceil(y1), 6).filter((e) => Number.isInteger(e) && e >= y0 && e <= y1) : niceTicks(y0, y1, 5);
  for (const t of yt) {
    const py = log ? m.t + ph - ((t - y0) / (y1 - y0)) * ph : Y(t);
    g.beginPath(); g.moveTo(m.l, py); g.lineTo(m.l + pw, py); g.stroke();
    g.fillText(log ? `1e${t}` : tickLabel(t), m.l - 5, py);
  }
  g.fillStyle = fg;
  g.textAlign = "center";
  g.textBaseline = "bottom";
  g.fillText(xlabel, m.l + pw / 2, H - 2);
  g.save();
  g.translate(13, m.t + ph / 2);
  g.rotate(-Math.PI / 2);
  g.textBaseline = "middle";
  g.fillText(ylabel, 0, 0);
  g.restore();
  g.save();
  g.beginPath();
  g.rect(m.l, m.t, pw, ph);
  g.clip();
  return { g, X, Y, restore: () => g.restore() };
}

function polyline(g, X, Y, xs, ys, n = xs.length) {
  g.beginPath();
  let pen = false;
  for (let i = 0; i < n; i++) {
    if (!Number.isFinite(xs[i]) || !Number.isFinite(ys[i])) { pen = false; continue; }
    if (pen) g.lineTo(X(xs[i]), Y(ys[i]));
    else { g.moveTo(X(xs[i]), Y(ys[i])); pen = true; }
  }
  g.stroke();
}

function extent(arrays, positive = false) {
  let lo = Infinity, hi = -Infinity;
  for (const a of arrays) for (const v of a) if (Number.isFinite(v) && (!positive || v > 0)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
  return lo <= hi ? [lo, hi] : [0, 1];
}

function frameIndex() {
  return Number($("time").value);
}

function drawPaths() {
  const canvas = $("paths");
  const runs = last ? last.runs : [];
  if (!runs.length) { frame(canvas, [0, 1], [0, 1], { xlabel: "x [m]", ylabel: "y [m]", equal: true }).restore(); return; }
  const ref = runs[0].series;
  const xr = extent([ref.x_ref, ...runs.map((r) => r.series.x)]);
  const yr = extent([ref.y_ref, ...runs.map((r) => r.series.y)]);
  const pad = 0.05 * Math.max(xr[1] - xr[0], yr[1] - yr[0], 0.5);
  const { g, X, Y, restore } = frame(canvas, [xr[0] - pad, xr[1] + pad], [yr[0] - pad, yr[1] + pad], { xlabel: "x [m]", ylabel: "y [m]", equal: true });
  const k = frameIndex();
  g.setLineDash([5, 4]);
  g.strokeStyle = css("--muted");
  g.lineWidth = 1.5;
  polyline(g, X, Y, ref.x_ref, ref.y_ref);
  g.setLineDash([]);
  for (const r of runs) {
    const s = r.series;
    const n = Math.min(k + 1, s.t.length);
    g.strokeStyle = colorOf(r.name);
    g.lineWidth = 2;
    polyline(g, X, Y, s.x, s.y, n);
    if (n > 0) robot(g, X(s.x[n - 1]), Y(s.y[n - 1]), s.theta[n - 1], colorOf(r.name));
  }
  if (ref.t.length) {
    const n = Math.min(k, ref.t.length - 1);
    g.fillStyle = css("--fg");
    g.beginPath(); g.arc(X(ref.x_ref[n]), Y(ref.y_ref[n]), 3.5, 0, 2 * Math.PI); g.fill();
  }
  restore();
}

// A robot: a triangle pointing along its heading (y up on the page, so the angle flips).
function robot(g, px, py, theta, color) {
  if (!Number.isFinite(px) || !Number.isFinite(py)) return;
  g.save();
  g.translate(px, py);
  g.rotate(-theta);
  g.fillStyle = color;
  g.strokeStyle = css("--bg");
  g.lineWidth = 1;
  g.beginPath(); g.moveTo(11, 0); g.lineTo(-7, 6.5); g.lineTo(-7, -6.5); g.closePath(); g.fill(); g.stroke();
  g.restore();
}

function drawSeries(canvas, runs, pick, { ylabel, log = false }) {
  const ts = runs.map((r) => r.series.t);
  const ys = runs.map(pick);
  const tr = extent(ts);
  let yr = extent(ys, log);
  if (!log) yr = [Math.min(0, yr[0]), yr[1] * 1.05 || 1];
  const { g, X, Y, restore } = frame(canvas, tr, yr, { xlabel: "t [s]", ylabel, log });
  runs.forEach((r, i) => {
    g.strokeStyle = colorOf(r.name);
    g.lineWidth = 1.6;
    polyline(g, X, Y, ts[i], ys[i]);
  });
  const k = frameIndex();
  if (runs.length && runs[0].series.t.length) {
    const t = runs[0].series.t[Math.min(k, runs[0].series.t.length - 1)];
    g.strokeStyle = css("--fg");
    g.setLineDash([2, 3]);
    g.beginPath(); g.moveTo(X(t), 0); g.lineTo(X(t), 1e4); g.stroke();
    g.setLineDash([]);
  }
  restore();
}

function drawAll() {
  const runs = last ? last.runs : [];
  drawPaths();
  drawSeries($("error-plot"), runs, (r) => r.series.e_p, { ylabel: "position error e_p [m]", log: $("log-scale").checked });
  const nn = runs.filter((r) => r.series.w_norm);
  $("wnorm-figure").hidden = nn.length === 0;
  if (nn.length) drawSeries($("wnorm-plot"), nn, (r) => r.series.w_norm, { ylabel: "NN ‖Ŵ‖" });
  const t = runs.length && runs[0].series.t.length ? runs[0].series.t[Math.min(frameIndex(), runs[0].series.t.length - 1)] : 0;
  $("time-out").textContent = `t = ${t.toFixed(2)} s`;
}

// The table: wmr run's columns and digits (crates/wmr-cli/src/show.rs), the full value in the title.
const COLUMNS = [
  ["pos_rms_m", 4], ["pos_rms_after_transient_m", 4], ["pos_max_m", 4], ["settling_time_s", 2],
  ["heading_rms_rad", 4], ["torque_effort_N2m2_s", 1], ["torque_peak_Nm", 2],
];

function renderTable() {
  const body = $("table").tBodies[0];
  body.replaceChildren();
  for (const r of last ? last.runs : []) {
    const tr = document.createElement("tr");
    tr.dataset.controller = r.name;
    if (r.status !== "completed") tr.className = "diverged";
    const name = document.createElement("th");
    name.scope = "row";
    const sw = document.createElement("span");
    sw.className = "swatch";
    sw.style.background = colorOf(r.name);
    name.append(sw, r.name);
    const st = document.createElement("td");
    st.textContent = r.status;
    if (r.status !== "completed") st.title = r.message;
    tr.append(name, st);
    for (const [key, digits] of COLUMNS) {
      const td = document.createElement("td");
      const v = r.metrics[key];
      td.dataset.metric = key;
      if (r.status !== "completed") td.textContent = "n/a";
      else if (v === null || v === undefined) td.textContent = "-";
      else { td.textContent = v.toFixed(digits); td.title = String(v); }
      tr.append(td);
    }
    body.append(tr);
  }
  const diverged = (last ? last.runs : []).filter((r) => r.status !== "completed");
  const warn = (last ? last.warnings : []).map((w) => "warning: " + w);
  $("warnings").textContent = [...diverged.map((r) => `run \`${r.name}\` ${r.message}`), ...warn].join("\n");
}

function render() {
  const runs = last ? last.runs : [];
  const n = runs.length ? runs[0].series.t.length : 0;
  const slider = $("time");
  const atEnd = Number(slider.value) >= Number(slider.max);
  slider.max = String(Math.max(0, n - 1));
  if (atEnd || Number(slider.value) > n - 1) slider.value = slider.max;
  if (last) {
    const steps = runs.reduce((a, r) => a + r.plant_steps, 0);
    $("summary").textContent =
      `${last.name}: ${runs.length} controller${runs.length === 1 ? "" : "s"}, ${steps.toLocaleString("en")} plant steps in ` +
      `${last.ms.toFixed(0)} ms (${Math.round(steps / (last.ms / 1000)).toLocaleString("en")} steps/s, WebAssembly).`;
  }
  renderTable();
  drawAll();
  $("table").dataset.runs = String(window.wmrPlayground.runs);
}

// ---------------------------------------------------------------- playback

let playing = null;

function play() {
  if (playing) { stop(); return; }
  const slider = $("time");
  const max = Number(slider.max);
  if (max <= 0) return;
  if (Number(slider.value) >= max) slider.value = "0";
  const reduce = window.matchMedia && window.matchMedia("(prefers-reduced-motion: reduce)").matches;
  const seconds = reduce ? 0.01 : 8; // the whole run in 8 s of wall time
  let t0 = null;
  const from = Number(slider.value);
  $("play").textContent = "Pause";
  const tick = (now) => {
    if (t0 === null) t0 = now;
    const k = Math.min(max, from + Math.round(((now - t0) / 1000 / seconds) * max));
    slider.value = String(k);
    drawAll();
    if (k < max && playing) playing = requestAnimationFrame(tick);
    else stop();
  };
  playing = requestAnimationFrame(tick);
}

function stop() {
  if (playing) cancelAnimationFrame(playing);
  playing = null;
  $("play").textContent = "Play";
}

// ---------------------------------------------------------------- export

function exportText() {
  if (!last) return null;
  return `# Exported from the wmr playground: the scenario as it ran there (every default written out).\n` +
    `# Run it with: wmr run ${last.name}.toml --out ${last.name}_run\n` + last.scenario;
}

function download() {
  const text = exportText();
  if (text === null) return;
  const a = document.createElement("a");
  a.href = URL.createObjectURL(new Blob([text], { type: "application/toml" }));
  a.download = `${last.name}.toml`;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}

// ---------------------------------------------------------------- wiring

function slider(id, set) {
  const s = $(id);
  s.addEventListener("input", () => {
    $(id + "-out").textContent = s.value;
    set(Number(s.value));
    changed();
  });
}

function wire() {
  $("scenario").addEventListener("change", () => {
    const name = $("scenario").value;
    if (!name) return; // "pasted file": use "Run this file"
    Object.assign(state, defaults(name));
    writeUrl();
    loadScenario();
  });
  $("run-file").addEventListener("click", () => {
    Object.assign(state, defaults(""), { toml: $("toml").value });
    writeUrl();
    loadScenario();
  });
  slider("payload-mass", (v) => (state.payloadMass = v));
  slider("payload-offset", (v) => (state.payloadOffset = v));
  slider("viscous", (v) => (state.viscous = v));
  slider("coulomb", (v) => (state.coulomb = v));
  $("disturbances").addEventListener("change", () => { state.disturbances = $("disturbances").checked; changed(); });
  $("learning").addEventListener("change", () => { state.learning = $("learning").checked; changed(); });
  $("reset").addEventListener("click", () => { resetSettings(); writeUrl(); loadScenario(); });
  $("export").addEventListener("click", download);
  $("copy-link").addEventListener("click", async () => {
    try {
      await navigator.clipboard.writeText(location.href);
      $("link-note").textContent = "Link copied: it reproduces this setting.";
    } catch {
      $("link-note").textContent = "This page's address reproduces the setting: " + location.href;
    }
  });
  $("play").addEventListener("click", play);
  $("time").addEventListener("input", () => { stop(); drawAll(); });
  $("log-scale").addEventListener("change", drawAll);
  // A link followed within the page (the page's own replaceState fires no event).
  window.addEventListener("hashchange", () => {
    readUrl();
    loadScenario();
  });
  let resize = null;
  window.addEventListener("resize", () => { clearTimeout(resize); resize = setTimeout(drawAll, 100); });
}

async function main() {
  startWorker();
  wire();
  readUrl();
  drawAll();
  const { reply } = await ask({ op: "builtins" });
  builtins = reply.builtins;
  const sel = $("scenario");
  sel.replaceChildren();
  for (const b of builtins) {
    const o = document.createElement("option");
    o.value = b.name;
    o.textContent = b.name;
    o.title = b.description;
    sel.append(o);
  }
  const pasted = document.createElement("option");
  pasted.value = "";
  pasted.textContent = "(pasted file)";
  sel.append(pasted);
  $("loading").textContent = "";
  await loadScenario();
  if ("serviceWorker" in navigator && location.protocol.startsWith("http")) {
    navigator.serviceWorker.register("sw.js").catch(() => {});
  }
}

// For scripts and tests: the number of runs shown, whether one is in flight or queued, the last
// reply, the exported file, and the simulator itself.
window.wmrPlayground = { runs: 0, state, get last() { return last; }, get idle() { return !running && !dirty && !loading; }, exportText, ask };
window.wmrPlayground.ready = main().catch((e) => showError("error: the playground could not start: " + e.message));
