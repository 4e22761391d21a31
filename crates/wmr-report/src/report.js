/* wmr report: playback of every controller's robot on the x–y plane.
 * No dependencies and no network. Data: the JSON block #wmr-data (see html.rs).
 * Controls: #scenario, #play, #speed, #scrub, #zoom-in, #zoom-out, #zoom-fit, #follow, the mouse
 * wheel (zoom around the pointer) and dragging (pan) on the canvas; readouts: #time (its data-t
 * attribute holds the time in seconds) and #zoom-level (data-zoom: the zoom factor). With the URL hash #autotest the page tests itself and writes the result
 * into #selftest (first word PASS or FAIL). */
/* The first screen's claims (#glance): each claim is a tab whose panel is its forest plot.
 * Only the selected panel is shown; without scripts (and in print) all are. Arrow keys, Home
 * and End move between the claims. With the URL hash #layout the page writes a JSON record of
 * its layout into #selftest (viewport, where the shown forest plot and every claim's outcome
 * lie, elements of the main text wider than the viewport, a tab switch, errors) for the
 * headless-browser test. */
(function () {
  var tabs = Array.prototype.slice.call(document.querySelectorAll('#glance [role="tab"]'));
  var panel = function (t) { return document.getElementById(t.getAttribute('aria-controls')); };
  function select(k, focus) {
    tabs.forEach(function (t, i) {
      var on = i === k;
      t.setAttribute('aria-selected', on ? 'true' : 'false');
      t.tabIndex = on ? 0 : -1;
      var p = panel(t);
      if (p) p.hidden = !on;
    });
    if (focus && tabs[k]) tabs[k].focus();
  }
  tabs.forEach(function (t, i) {
    t.addEventListener('click', function () { select(i, false); });
    t.addEventListener('keydown', function (ev) {
      var n = tabs.length, k = -1;
      if (ev.key === 'ArrowDown' || ev.key === 'ArrowRight') k = (i + 1) % n;
      else if (ev.key === 'ArrowUp' || ev.key === 'ArrowLeft') k = (i + n - 1) % n;
      else if (ev.key === 'Home') k = 0;
      else if (ev.key === 'End') k = n - 1;
      if (k >= 0) { ev.preventDefault(); select(k, true); }
    });
  });
  if (tabs.length) select(0, false);
  /* A link to a verdict also opens its comparisons, so they are one click from the first screen. */
  document.addEventListener('click', function (ev) {
    var a = ev.target && ev.target.closest ? ev.target.closest('a[href^="#verdict-"]') : null;
    var row = a ? document.getElementById(a.getAttribute('href').slice(1)) : null;
    var d = row && row.nextElementSibling ? row.nextElementSibling.querySelector('details') : null;
    if (d) d.open = true;
  });

  function layout() {
    var vw = window.innerWidth, vh = window.innerHeight;
    var box = function (el) {
      var r = el.getBoundingClientRect(), cs = getComputedStyle(el);
      return { left: r.left, top: r.top, right: r.right, bottom: r.bottom, width: r.width, height: r.height,
        shown: cs.display !== 'none' && cs.visibility !== 'hidden' && r.width > 0 && r.height > 0 };
    };
    var forests = Array.prototype.slice.call(document.querySelectorAll('figure.forest')).map(function (f) {
      var img = f.querySelector('img');
      var b = img ? box(img) : box(f);
      b.id = f.id; b.hidden = f.hidden; b.loaded = !!(img && img.complete && img.naturalWidth > 0);
      return b;
    });
    var claims = tabs.map(function (t) {
      var o = t.querySelector('.outcome');
      var b = box(o || t);
      b.id = t.id; b.text = (o || t).textContent;
      return b;
    });
    var wide = [];
    var all = document.querySelectorAll('body *');
    for (var i = 0; i < all.length; i++) {
      var el = all[i];
      if (el.closest('.scroll, pre, #selftest, script, style, head')) continue;
      var r = el.getBoundingClientRect();
      if (r.width === 0 && r.height === 0) continue;
      if (r.right > vw + 0.5 || r.left < -0.5) {
        wide.push(el.tagName.toLowerCase() + (el.id ? '#' + el.id : '') + (el.className && typeof el.className === 'string' ? '.' + el.className.split(' ').join('.') : '') + ' [' + Math.round(r.left) + ', ' + Math.round(r.right) + ']');
      }
    }
    var tabsOk = null;
    if (tabs.length > 1) {
      tabs[0].dispatchEvent(new KeyboardEvent('keydown', { key: 'ArrowDown', bubbles: true }));
      var p0 = panel(tabs[0]), p1 = panel(tabs[1]);
      tabsOk = tabs[1].getAttribute('aria-selected') === 'true' && p1 && !p1.hidden && p0 && p0.hidden && document.activeElement === tabs[1];
      select(0, false);
    }
    var link = document.querySelector('figure.forest a[href^="#verdict-"]');
    var opened = null;
    if (link) {
      var row = document.getElementById(link.getAttribute('href').slice(1));
      var d = row && row.nextElementSibling ? row.nextElementSibling.querySelector('details') : null;
      if (d) {
        link.click();
        opened = d.open;
        d.open = false;
        window.scrollTo(0, 0);
      }
    }
    return { vw: vw, vh: vh, evidence_opens: opened, scrollWidth: document.documentElement.scrollWidth, forests: forests, claims: claims, wide: wide,
      tabs: tabsOk, errors: (window.__wmrErrors || []).slice() };
  }
  if (location.hash === '#layout') {
    window.addEventListener('load', function () {
      /* A timer, not requestAnimationFrame: a headless browser need not paint a frame (an
       * <iframe>'s) before it dumps the DOM, but it runs due timers. getBoundingClientRect lays
       * the page out itself. */
      window.setTimeout(function () {
        var out = document.getElementById('selftest');
        if (!out) return;
        out.textContent = JSON.stringify(layout());
        out.setAttribute('data-result', 'layout');
        /* Inside a frame (a narrow test viewport), also to the page around it. */
        if (window.parent !== window) window.parent.postMessage({ wmrLayout: out.textContent }, '*');
      }, 0);
    });
  }
})();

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
  var zoomIn = $('zoom-in'), zoomOut = $('zoom-out'), zoomFit = $('zoom-fit'), zoomText = $('zoom-level');
  var followSel = $('follow');
  var dataEl = $('wmr-data');
  var scenarios = [];
  try {
    scenarios = (JSON.parse(dataEl ? dataEl.textContent : '{}').scenarios) || [];
  } catch (e) {
    scenarios = [];
  }
  var ctx = canvas && canvas.getContext ? canvas.getContext('2d') : null;

  /* view: the scenario's extent; zoom: factor on the fitted scale; centre: the panned centre
   * (null: the extent's); follow: index of the robot the view is centred on (-1: none);
   * shown: the centre and scale of the last frame drawn. */
  var ZOOM_MIN = 0.5, ZOOM_MAX = 1e5;
  var st = { sc: null, view: null, t: 0, t0: 0, t1: 0, playing: false, last: 0, gen: 0,
             zoom: 1, centre: null, follow: -1, shown: null, drag: null };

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
    var size = cssSize(), W = size.w, H = size.h, m = 36;
    var view = currentView(W, H, m), s = view.s, cx = view.cx, cy = view.cy;
    st.shown = view;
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

  /* Centre and scale (pixels per metre) of the view: the fitted scale times the zoom; centred
   * on the followed robot at the current time, else on the panned centre, else the extent's. */
  function currentView(W, H, m) {
    var v = st.view;
    var s = st.zoom * Math.min((W - 2 * m) / (v.x1 - v.x0), (H - 2 * m) / (v.y1 - v.y0));
    var c = st.centre || { x: 0.5 * (v.x0 + v.x1), y: 0.5 * (v.y0 + v.y1) };
    if (st.follow >= 0 && st.sc.robots[st.follow]) {
      var now = stateAt(st.sc.robots[st.follow], st.t);
      if (now) c = { x: now.x, y: now.y };
    }
    return { cx: c.x, cy: c.y, s: s, w: W, h: H };
  }

  function showZoom() {
    if (!zoomText) return;
    var z = st.zoom, txt = z >= 100 ? z.toFixed(0) : z >= 10 ? z.toFixed(1) : z.toFixed(2).replace(/\.?0+$/, '');
    zoomText.textContent = txt + '×';
    zoomText.setAttribute('data-zoom', String(z));
  }

  /* Multiplies the zoom by f, keeping the point under the canvas pixel (ax, ay) in place
   * (the centre when no anchor is given, or while following a robot). */
  function zoomBy(f, ax, ay) {
    if (!st.sc || !finite(f) || f <= 0) return;
    var z = Math.min(ZOOM_MAX, Math.max(ZOOM_MIN, st.zoom * f));
    var v = st.shown || currentView(cssSize().w, cssSize().h, 36);
    if (st.follow < 0 && finite(ax) && finite(ay)) {
      var wx = v.cx + (ax - v.w / 2) / v.s, wy = v.cy - (ay - v.h / 2) / v.s, s2 = v.s * z / st.zoom;
      st.centre = { x: wx - (ax - v.w / 2) / s2, y: wy + (ay - v.h / 2) / s2 };
    }
    st.zoom = z;
    showZoom();
    draw();
  }

  function setFollow(i) {
    st.follow = st.sc && st.sc.robots[i] ? i : -1;
    if (followSel) followSel.value = st.follow >= 0 ? String(st.follow) : '';
    if (st.follow < 0 && st.shown) st.centre = { x: st.shown.cx, y: st.shown.cy };
    draw();
  }

  function fit() {
    st.zoom = 1;
    st.centre = null;
    setFollow(-1);
    st.centre = null;
    showZoom();
    draw();
  }

  function canvasPoint(ev) {
    var r = canvas.getBoundingClientRect();
    return { x: ev.clientX - r.left, y: ev.clientY - r.top };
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
    if (followSel) {
      while (followSel.options.length > 1) followSel.remove(1);
      st.sc.robots.forEach(function (r, i) {
        var o = document.createElement('option');
        o.value = String(i);
        o.textContent = r.label;
        followSel.appendChild(o);
      });
    }
  }

  function selectScenario(i) {
    pause();
    st.sc = scenarios[i] || scenarios[0];
    st.view = extent(st.sc);
    st.zoom = 1;
    st.centre = null;
    st.follow = -1;
    st.shown = null;
    showZoom();
    st.t0 = st.view.t0;
    st.t1 = st.view.t1;
    scrub.min = String(st.t0);
    scrub.max = String(st.t1);
    durationOut.textContent = st.t1.toFixed(2) + ' s';
    buildLegend();
    setTime(st.t0);
  }

  function readTime() { return parseFloat(timeOut.getAttribute('data-t')); }

  function readZoom() { return zoomText ? parseFloat(zoomText.getAttribute('data-zoom')) : NaN; }

  /* Zoom buttons, the mouse wheel around the pointer, following a robot, and Fit. */
  function viewChecks(t, check) {
    check = check || viewChecks.check;
    zoomIn.click();
    check('zoom-in button doubles the zoom', Math.abs(readZoom() - 2) < 1e-9, 'zoom ' + readZoom());
    zoomOut.click();
    check('zoom-out button halves it', Math.abs(readZoom() - 1) < 1e-9, 'zoom ' + readZoom());
    var r = canvas.getBoundingClientRect();
    var ax = r.left + 0.25 * r.width, ay = r.top + 0.25 * r.height;
    var before = st.shown, wx = before.cx + (ax - r.left - before.w / 2) / before.s;
    var ev = new WheelEvent('wheel', { deltaY: -240, clientX: ax, clientY: ay, bubbles: true, cancelable: true });
    canvas.dispatchEvent(ev);
    var after = st.shown, wx2 = after.cx + (ax - r.left - after.w / 2) / after.s;
    check('mouse wheel zooms in', readZoom() > 1.2 && ev.defaultPrevented, 'zoom ' + readZoom());
    /* within 1.5 px (a relayout may change the canvas width by a pixel); without the anchor the
     * point would move by (1 − 1/zoom) of its distance from the centre, here ~100 px */
    check('wheel zoom keeps the point under the pointer', Math.abs(wx2 - wx) * after.s < 1.5,
      wx + ' -> ' + wx2 + ' m, ' + (Math.abs(wx2 - wx) * after.s).toFixed(2) + ' px');
    followSel.value = '0';
    followSel.dispatchEvent(new Event('change'));
    setTime(t);
    var now = stateAt(st.sc.robots[0], st.t);
    check('follow centres the view on the robot', now && Math.abs(st.shown.cx - now.x) < 1e-9 && Math.abs(st.shown.cy - now.y) < 1e-9,
      now ? 'centre ' + st.shown.cx + ',' + st.shown.cy + ' robot ' + now.x + ',' + now.y : 'robot has no position');
    setTime(st.t0 + 0.9 * (st.t1 - st.t0));
    now = stateAt(st.sc.robots[0], st.t);
    check('follow keeps following as time moves', now && Math.abs(st.shown.cx - now.x) < 1e-9, '');
    zoomFit.click();
    check('Fit resets zoom and follow', readZoom() === 1 && st.follow === -1 && followSel.value === '', 'zoom ' + readZoom());
    setTime(t);
  }

  function selftest() {
    var out = $('selftest');
    var errs = window.__wmrErrors || [];
    var lines = [], ok = true;
    var check = function (name, cond, detail) {
      lines.push((cond ? 'ok   ' : 'FAIL ') + name + (detail ? ' (' + detail + ')' : ''));
      if (!cond) ok = false;
    };
    viewChecks.check = check;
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
        viewChecks(mid);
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
  if (zoomIn) zoomIn.addEventListener('click', function () { zoomBy(2); });
  if (zoomOut) zoomOut.addEventListener('click', function () { zoomBy(0.5); });
  if (zoomFit) zoomFit.addEventListener('click', fit);
  if (followSel) followSel.addEventListener('change', function () { setFollow(followSel.value === '' ? -1 : parseInt(followSel.value, 10)); });
  canvas.addEventListener('wheel', function (ev) {
    ev.preventDefault();
    var p = canvasPoint(ev);
    /* deltaY of one wheel notch is about 100 (pixels) or 3 (lines): a notch zooms by about 1.35 */
    var d = ev.deltaMode === 1 ? 33 * ev.deltaY : ev.deltaMode === 2 ? 300 * ev.deltaY : ev.deltaY;
    zoomBy(Math.exp(-0.003 * Math.max(-300, Math.min(300, d))), p.x, p.y);
  }, { passive: false });
  canvas.addEventListener('pointerdown', function (ev) {
    if (!st.shown) return;
    st.drag = { x: ev.clientX, y: ev.clientY, cx: st.shown.cx, cy: st.shown.cy, s: st.shown.s };
    if (canvas.setPointerCapture) canvas.setPointerCapture(ev.pointerId);
  });
  canvas.addEventListener('pointermove', function (ev) {
    var d = st.drag;
    if (!d) return;
    if (st.follow >= 0 && Math.abs(ev.clientX - d.x) + Math.abs(ev.clientY - d.y) > 3) setFollow(-1);
    st.centre = { x: d.cx - (ev.clientX - d.x) / d.s, y: d.cy + (ev.clientY - d.y) / d.s };
    draw();
  });
  var endDrag = function () { st.drag = null; };
  canvas.addEventListener('pointerup', endDrag);
  canvas.addEventListener('pointercancel', endDrag);
  window.addEventListener('resize', resize);
  selectScenario(0);
  resize();
  if (location.hash === '#autotest') selftest();
})();
