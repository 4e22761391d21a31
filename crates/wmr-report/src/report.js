/* wmr report: playback of every controller's robot on the x–y plane.
 * No dependencies and no network. Data: the JSON block #wmr-data (see html.rs).
 * Controls: #scenario, #play, #speed, #scrub; readout: #time (its data-t attribute holds the
 * time in seconds). With the URL hash #autotest the page tests itself and writes the result
 * into #selftest (first word PASS or FAIL). */
(function () {
  'use strict';

  var $ = function (id) { return document.getElementById(id); };
  var canvas = $('playback');
  var playBtn = $('play');
  var speedSel = $('speed');
  var scrub = $('scrub');
  var timeOut = $('time');
  var durationOut = $('duration');
  var scenSel = $('scenario');
  var legend = $('playback-legend');
  var dataEl = $('wmr-data');
  var scenarios = [];
  try {
    scenarios = (JSON.parse(dataEl ? dataEl.textContent : '{}').scenarios) || [];
  } catch (e) {
    scenarios = [];
  }
  var ctx = canvas && canvas.getContext ? canvas.getContext('2d') : null;

  var st = { sc: null, view: null, t: 0, t0: 0, t1: 0, playing: false, last: 0, gen: 0 };

  function finite(v) { return typeof v === 'number' && isFinite(v); }

  /* Index of the last sample with ts[i] <= t, or -1. */
  function indexAt(ts, t) {
    var lo = 0, hi = ts.length - 1;
    if (hi < 0 || !(ts[0] <= t)) return -1;
    while (lo < hi) {
      var mid = (lo + hi + 1) >> 1;
      if (ts[mid] !== null && ts[mid] <= t) lo = mid; else hi = mid - 1;
    }
    return lo;
  }

  /* Position and heading at time t, interpolated between samples; null before the first. */
  function stateAt(p, t) {
    var i = indexAt(p.t, t);
    if (i < 0) return null;
    var x = p.x[i], y = p.y[i], th = p.th ? p.th[i] : null;
    if (!finite(x) || !finite(y)) return null;
    var j = i + 1;
    if (j < p.t.length && finite(p.t[j]) && p.t[j] > p.t[i] && finite(p.x[j]) && finite(p.y[j])) {
      var a = (t - p.t[i]) / (p.t[j] - p.t[i]);
      x += a * (p.x[j] - x);
      y += a * (p.y[j] - y);
      if (finite(th) && p.th && finite(p.th[j])) {
        var d = p.th[j] - th;
        d = Math.atan2(Math.sin(d), Math.cos(d));
        th += a * d;
      }
    }
    return { i: i, x: x, y: y, th: finite(th) ? th : 0 };
  }

  function extent(sc) {
    var e = { x0: Infinity, x1: -Infinity, y0: Infinity, y1: -Infinity, t0: Infinity, t1: -Infinity };
    function add(p) {
      if (!p) return;
      for (var i = 0; i < p.t.length; i++) {
        if (finite(p.t[i])) { e.t0 = Math.min(e.t0, p.t[i]); e.t1 = Math.max(e.t1, p.t[i]); }
        if (finite(p.x[i]) && finite(p.y[i])) {
          e.x0 = Math.min(e.x0, p.x[i]); e.x1 = Math.max(e.x1, p.x[i]);
          e.y0 = Math.min(e.y0, p.y[i]); e.y1 = Math.max(e.y1, p.y[i]);
        }
      }
    }
    add(sc.ref);
    sc.robots.forEach(add);
    if (!isFinite(e.x0)) { e.x0 = -1; e.x1 = 1; e.y0 = -1; e.y1 = 1; }
    if (!isFinite(e.t0)) { e.t0 = 0; e.t1 = 0; }
    var pad = 0.06 * Math.max(e.x1 - e.x0, e.y1 - e.y0, 0.2);
    e.x0 -= pad; e.x1 += pad; e.y0 -= pad; e.y1 += pad;
    return e;
  }

  function niceStep(span) {
    var raw = span / 8, p = Math.pow(10, Math.floor(Math.log(raw) / Math.LN10)), m = raw / p;
    return (m < 1.5 ? 1 : m < 3.5 ? 2 : m < 7.5 ? 5 : 10) * p;
  }

  function cssSize() {
    return { w: canvas.clientWidth || 960, h: canvas.clientHeight || 600 };
  }

  function resize() {
    if (!ctx) return;
    var parentW = (canvas.parentElement && canvas.parentElement.clientWidth) || 960;
    var w = Math.max(320, Math.min(parentW, 1100));
    var h = Math.round(Math.min(w * 0.62, Math.max(320, 0.72 * (window.innerHeight || 900))));
    var dpr = window.devicePixelRatio || 1;
    canvas.style.height = h + 'px';
    canvas.width = Math.round(w * dpr);
    canvas.height = Math.round(h * dpr);
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    draw();
  }

  function draw() {
    if (!ctx || !st.sc) return;
    var size = cssSize(), W = size.w, H = size.h, m = 36, v = st.view;
    var s = Math.min((W - 2 * m) / (v.x1 - v.x0), (H - 2 * m) / (v.y1 - v.y0));
    var cx = 0.5 * (v.x0 + v.x1), cy = 0.5 * (v.y0 + v.y1);
    var px = function (x) { return W / 2 + (x - cx) * s; };
    var py = function (y) { return H / 2 - (y - cy) * s; };
    ctx.clearRect(0, 0, W, H);
    ctx.fillStyle = '#fff';
    ctx.fillRect(0, 0, W, H);

    /* grid, 1-2-5 steps, labelled in metres */
    var step = niceStep(Math.max((W - 2 * m) / s, (H - 2 * m) / s));
    var gx0 = Math.ceil((cx - W / 2 / s) / step), gx1 = Math.floor((cx + W / 2 / s) / step);
    var gy0 = Math.ceil((cy - H / 2 / s) / step), gy1 = Math.floor((cy + H / 2 / s) / step);
    var dec = Math.max(0, -Math.floor(Math.log(step) / Math.LN10));
    ctx.lineWidth = 1;
    ctx.strokeStyle = '#ececec';
    ctx.fillStyle = '#888';
    ctx.font = '11px "DejaVu Sans", Verdana, sans-serif';
    for (var gx = gx0; gx <= gx1; gx++) {
      var X = Math.round(px(gx * step)) + 0.5;
      ctx.beginPath(); ctx.moveTo(X, 0); ctx.lineTo(X, H); ctx.stroke();
      ctx.fillText((gx * step).toFixed(dec), X + 3, H - 5);
    }
    for (var gy = gy0; gy <= gy1; gy++) {
      var Y = Math.round(py(gy * step)) + 0.5;
      ctx.beginPath(); ctx.moveTo(0, Y); ctx.lineTo(W, Y); ctx.stroke();
      ctx.fillText((gy * step).toFixed(dec), 4, Y - 3);
    }
    ctx.fillText('x [m] →   ↑ y [m]', W - 120, 14);

    function polyline(p, upto) {
      ctx.beginPath();
      var pen = false;
      for (var i = 0; i <= upto && i < p.t.length; i++) {
        if (!finite(p.x[i]) || !finite(p.y[i])) { pen = false; continue; }
        if (pen) ctx.lineTo(px(p.x[i]), py(p.y[i])); else ctx.moveTo(px(p.x[i]), py(p.y[i]));
        pen = true;
      }
      ctx.stroke();
    }

    var sc = st.sc;
    if (sc.ref) {
      ctx.save();
      ctx.setLineDash([7, 5]);
      ctx.strokeStyle = '#666666';
      ctx.lineWidth = 1.5;
      polyline(sc.ref, sc.ref.t.length - 1);
      ctx.restore();
    }
    sc.robots.forEach(function (r) {
      var now = stateAt(r, st.t);
      if (!now) return;
      ctx.strokeStyle = r.color;
      ctx.lineWidth = 2;
      polyline(r, now.i);
      if (finite(r.x[now.i]) && finite(r.y[now.i])) {
        ctx.beginPath();
        ctx.moveTo(px(r.x[now.i]), py(r.y[now.i]));
        ctx.lineTo(px(now.x), py(now.y));
        ctx.stroke();
      }
      ctx.save();
      ctx.translate(px(now.x), py(now.y));
      ctx.rotate(-now.th);
      ctx.beginPath();
      ctx.moveTo(13, 0); ctx.lineTo(-8, 7.5); ctx.lineTo(-8, -7.5); ctx.closePath();
      ctx.fillStyle = r.color;
      ctx.fill();
      ctx.lineWidth = 1.2;
      ctx.strokeStyle = '#222';
      ctx.stroke();
      ctx.restore();
    });
    if (sc.ref) {
      var ref = stateAt(sc.ref, st.t);
      if (ref) {
        ctx.beginPath();
        ctx.arc(px(ref.x), py(ref.y), 5.5, 0, 2 * Math.PI);
        ctx.lineWidth = 2;
        ctx.strokeStyle = '#444';
        ctx.stroke();
      }
    }
  }

  function setTime(t) {
    if (!finite(t)) t = st.t0;
    t = Math.min(Math.max(t, st.t0), st.t1);
    st.t = t;
    scrub.value = String(t);
    timeOut.textContent = t.toFixed(2) + ' s';
    timeOut.setAttribute('data-t', t.toFixed(3));
    draw();
  }

  function speed() {
    var v = parseFloat(speedSel.value);
    return finite(v) && v > 0 ? v : 1;
  }

  function pause() {
    st.playing = false;
    st.gen++;
    playBtn.textContent = 'Play';
    playBtn.setAttribute('aria-pressed', 'false');
  }

  function play() {
    if (!st.sc || st.t1 <= st.t0) return;
    if (st.t >= st.t1) setTime(st.t0);
    st.playing = true;
    st.last = window.performance.now();
    var gen = ++st.gen;
    playBtn.textContent = 'Pause';
    playBtn.setAttribute('aria-pressed', 'true');
    var frame = function () {
      if (!st.playing || gen !== st.gen) return;
      var now = window.performance.now();
      /* at most 0.5 s per frame, so a tab coming back from the background does not jump */
      var dt = Math.min(0.5, Math.max(0, (now - st.last) / 1000));
      st.last = now;
      var t = st.t + dt * speed();
      if (t >= st.t1) { setTime(st.t1); pause(); return; }
      setTime(t);
      schedule(frame);
    };
    schedule(frame);
  }

  /* Runs f on the next animation frame, or after 40 ms if no frame comes first (hidden or
   * headless pages, where requestAnimationFrame may not fire). Time is measured with
   * performance.now(), so the playback speed does not depend on which one fired. */
  function schedule(f) {
    var done = false;
    var once = function () { if (!done) { done = true; f(); } };
    window.requestAnimationFrame(once);
    window.setTimeout(once, 40);
  }

  function buildLegend() {
    while (legend.firstChild) legend.removeChild(legend.firstChild);
    var item = function (colour, text, dashed) {
      var li = document.createElement('span');
      var sw = document.createElement('span');
      sw.className = dashed ? 'swatch dashed' : 'swatch';
      if (dashed) sw.style.borderColor = colour; else sw.style.background = colour;
      li.appendChild(sw);
      li.appendChild(document.createTextNode(text));
      legend.appendChild(li);
    };
    if (st.sc.ref) item('#666666', 'reference', true);
    st.sc.robots.forEach(function (r) { item(r.color, r.label); });
  }

  function selectScenario(i) {
    pause();
    st.sc = scenarios[i] || scenarios[0];
    st.view = extent(st.sc);
    st.t0 = st.view.t0;
    st.t1 = st.view.t1;
    scrub.min = String(st.t0);
    scrub.max = String(st.t1);
    durationOut.textContent = st.t1.toFixed(2) + ' s';
    buildLegend();
    setTime(st.t0);
  }

  function readTime() { return parseFloat(timeOut.getAttribute('data-t')); }

  function selftest() {
    var out = $('selftest');
    var errs = window.__wmrErrors || [];
    var lines = [], ok = true;
    var check = function (name, cond, detail) {
      lines.push((cond ? 'ok   ' : 'FAIL ') + name + (detail ? ' (' + detail + ')' : ''));
      if (!cond) ok = false;
    };
    var finish = function () {
      check('no console errors', errs.length === 0, errs.join(' | '));
      out.textContent = (ok ? 'PASS' : 'FAIL') + ' t=' + readTime().toFixed(2) + '\n' + lines.join('\n');
      out.hidden = false;
      out.setAttribute('data-result', ok ? 'pass' : 'fail');
    };
    if (!ctx || scenarios.length === 0) { check('playback data present', false); finish(); return; }
    var t0 = readTime();
    playBtn.click();
    check('play starts playback', st.playing);
    window.setTimeout(function () {
      var t1 = readTime();
      check('time readout advances at 1x', t1 > t0 + 0.2, 't0=' + t0 + ' t1=' + t1);
      playBtn.click();
      check('pause stops playback', !st.playing);
      var mid = Math.round(0.5 * (st.t0 + st.t1) * 100) / 100;
      scrub.value = String(mid);
      scrub.dispatchEvent(new Event('input'));
      check('scrubber sets the time', Math.abs(readTime() - mid) < 0.011, 'want ' + mid + ' got ' + readTime());
      speedSel.value = '10';
      speedSel.dispatchEvent(new Event('change'));
      setTime(st.t0);
      var ta = readTime();
      playBtn.click();
      window.setTimeout(function () {
        var tb = readTime();
        var want = Math.min(2 * (t1 - t0), 0.9 * (st.t1 - ta));
        check('10x runs faster than 1x', tb - ta > want, 'advanced ' + (tb - ta).toFixed(2) + ' s in 0.5 s, want > ' + want.toFixed(2));
        pause();
        speedSel.value = '1';
        setTime(mid);
        finish();
      }, 500);
    }, 1000);
  }

  if (!ctx || scenarios.length === 0 || !playBtn || !scrub || !timeOut) {
    if (playBtn) playBtn.disabled = true;
    if (scrub) scrub.disabled = true;
    if (location.hash === '#autotest' && $('selftest')) selftest();
    return;
  }
  playBtn.addEventListener('click', function () { if (st.playing) pause(); else play(); });
  scrub.addEventListener('input', function () { setTime(parseFloat(scrub.value)); });
  scenSel.addEventListener('change', function () { selectScenario(parseInt(scenSel.value, 10) || 0); });
  window.addEventListener('resize', resize);
  selectScenario(0);
  resize();
  if (location.hash === '#autotest') selftest();
})();
