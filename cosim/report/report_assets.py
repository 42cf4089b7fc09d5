"""The style sheet and the script of ``cosim report`` pages, inlined into each page.

The script is a small SVG plotter written for these pages (no library, nothing fetched): it
reads the page's JSON (``<script id="cosim-data">``) and draws
- for a run: one panel per selected column against time, labelled with its unit; a drag in a
  panel zooms every panel to that time span, a double click zooms out, the pointer reads the
  values under it;
- for a sweep: one panel per selected metric against the chosen parameter (or metric), one line
  per value of the chosen grouping parameter; text parameters are placed as categories.
"""

CSS = """
body { font-family: system-ui, sans-serif; margin: 1.5em auto; max-width: 1150px; color: #222; }
h1 { font-size: 1.5em; margin-bottom: .2em; } h2 { font-size: 1.2em; margin-top: 1.6em; }
.status-ok { color: #2a7a2a; } .status-failed { color: #b22; }
table { border-collapse: collapse; font-size: .9em; }
td, th { border-bottom: 1px solid #ddd; padding: .2em .8em; text-align: left; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
pre { background: #f6f6f6; padding: .8em; overflow: auto; max-height: 28em; font-size: .85em; }
.picker { display: flex; flex-wrap: wrap; gap: .2em 1.2em; max-height: 12em; overflow: auto;
          border: 1px solid #ddd; padding: .5em; font-size: .9em; }
.controls { margin: .6em 0; font-size: .9em; } .controls select { margin-right: 1em; }
.panel { margin: .8em 0; } .panel h3 { font-size: .95em; margin: .2em 0; font-weight: 600; }
svg.plot { display: block; background: #fff; border: 1px solid #e4e4e4; user-select: none; }
svg.plot .grid { stroke: #eee; } svg.plot .axis { stroke: #888; }
svg.plot text { font-size: 11px; fill: #444; } svg.plot .series { fill: none; stroke-width: 1.6; }
svg.plot .readout { font-size: 12px; fill: #111; } svg.plot .cursor { stroke: #999; stroke-dasharray: 3 3; }
svg.plot .zoom { fill: rgba(80, 120, 220, .15); }
.note { color: #666; font-size: .85em; } .wide { overflow-x: auto; }
"""

JS = r"""
(function () {
'use strict';
const data = JSON.parse(document.getElementById('cosim-data').textContent);
const NS = 'http://www.w3.org/2000/svg';
const COLORS = ['#1f77b4', '#d62728', '#2ca02c', '#ff7f0e', '#9467bd', '#8c564b', '#e377c2', '#17becf'];
function el(tag, attrs, parent) {
  const e = document.createElementNS(NS, tag);
  for (const k in attrs) e.setAttribute(k, attrs[k]);
  if (parent) parent.appendChild(e);
  return e;
}
function fmt(v) {
  if (v === null || v === undefined || Number.isNaN(v)) return '';
  const a = Math.abs(v);
  return (a !== 0 && (a < 1e-3 || a >= 1e5)) ? v.toExponential(2) : String(+v.toPrecision(4));
}
function scale(lo, hi, n) {            // a span widened when empty, and round ticks inside it
  if (!(hi > lo)) { const d = Math.abs(lo) || 1; lo -= 0.5 * d; hi += 0.5 * d; }
  const raw = (hi - lo) / n, mag = Math.pow(10, Math.floor(Math.log10(raw)));
  const step = [1, 2, 5, 10].map(m => m * mag).find(s => s >= raw);
  const ticks = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + 1e-9 * step; v += step) ticks.push(Math.abs(v) < 1e-9 * step ? 0 : v);
  return {lo: lo, hi: hi, ticks: ticks};
}
function extent(series, key, within) {
  let lo = Infinity, hi = -Infinity;
  for (const s of series) for (let i = 0; i < s.x.length; i++) {
    const v = s[key][i];
    if (v === null || !isFinite(v)) continue;
    if (within && (s.x[i] < within[0] || s.x[i] > within[1])) continue;
    if (v < lo) lo = v; if (v > hi) hi = v;
  }
  return lo === Infinity ? [0, 1] : [lo, hi];
}
function nearest(xs, x) {              // index of the value of sorted xs closest to x
  let a = 0, b = xs.length - 1;
  while (b - a > 1) { const m = (a + b) >> 1; if (xs[m] < x) a = m; else b = m; }
  return Math.abs(xs[a] - x) <= Math.abs(xs[b] - x) ? a : b;
}
// opts: {series: [{name, x, y}], xlabel, ylabel, markers, xcats, xlim, onzoom}
function plot(box, opts) {
  box.innerHTML = '';
  const W = Math.max(box.clientWidth, 400), H = opts.height || 240, m = {l: 72, r: 16, t: 12, b: 40};
  const svg = el('svg', {width: W, height: H, viewBox: '0 0 ' + W + ' ' + H, class: 'plot'}, box);
  let xr = opts.xlim || extent(opts.series, 'x');
  const yr = extent(opts.series, 'y', opts.xlim);
  if (opts.markers && !opts.xlim) { const w = 0.04 * ((xr[1] - xr[0]) || 1); xr = [xr[0] - w, xr[1] + w]; }
  const X = opts.xlim ? {lo: xr[0], hi: xr[1], ticks: scale(xr[0], xr[1], 8).ticks} : scale(xr[0], xr[1], 8);
  if (opts.xcats) { X.lo = -0.5; X.hi = opts.xcats.length - 0.5; X.ticks = opts.xcats.map((_, i) => i); }
  const pad = 0.04 * ((yr[1] - yr[0]) || Math.abs(yr[0]) || 1), Y = scale(yr[0] - pad, yr[1] + pad, 5);
  const pw = W - m.l - m.r, ph = H - m.t - m.b;
  const sx = v => m.l + (v - X.lo) / (X.hi - X.lo) * pw, sy = v => m.t + ph - (v - Y.lo) / (Y.hi - Y.lo) * ph;
  const clip = 'c' + Math.random().toString(36).slice(2);
  el('rect', {x: m.l, y: m.t, width: pw, height: ph}, el('clipPath', {id: clip}, el('defs', {}, svg)));
  for (const t of X.ticks) {
    el('line', {x1: sx(t), x2: sx(t), y1: m.t, y2: m.t + ph, class: 'grid'}, svg);
    el('text', {x: sx(t), y: m.t + ph + 14, 'text-anchor': 'middle'}, svg).textContent = opts.xcats ? opts.xcats[t] : fmt(t);
  }
  for (const t of Y.ticks) {
    el('line', {x1: m.l, x2: m.l + pw, y1: sy(t), y2: sy(t), class: 'grid'}, svg);
    el('text', {x: m.l - 6, y: sy(t) + 4, 'text-anchor': 'end'}, svg).textContent = fmt(t);
  }
  el('rect', {x: m.l, y: m.t, width: pw, height: ph, class: 'axis', fill: 'none'}, svg);
  el('text', {x: m.l + pw / 2, y: H - 6, 'text-anchor': 'middle'}, svg).textContent = opts.xlabel;
  el('text', {x: 14, y: m.t + ph / 2, 'text-anchor': 'middle', transform: 'rotate(-90 14 ' + (m.t + ph / 2) + ')'}, svg).textContent = opts.ylabel;
  const g = el('g', {'clip-path': 'url(#' + clip + ')'}, svg);
  opts.series.forEach((s, k) => {
    const color = COLORS[k % COLORS.length];
    let d = '', pen = 'M';
    for (let i = 0; i < s.x.length; i++) {
      if (s.y[i] === null || !isFinite(s.y[i])) { pen = 'M'; continue; }
      d += pen + sx(s.x[i]).toFixed(1) + ' ' + sy(s.y[i]).toFixed(1); pen = 'L';
      if (opts.markers) el('circle', {cx: sx(s.x[i]), cy: sy(s.y[i]), r: 3.5, fill: color}, g);
    }
    el('path', {d: d, stroke: color, class: 'series', 'data-name': s.name, 'data-points': s.x.length}, g);
    if (opts.series.length > 1) {
      el('text', {x: m.l + pw - 6, y: m.t + 14 + 14 * k, 'text-anchor': 'end', fill: color}, svg).textContent = s.name;
    }
  });
  const cursor = el('line', {y1: m.t, y2: m.t + ph, class: 'cursor', visibility: 'hidden'}, svg);
  const readout = el('text', {x: m.l + 6, y: m.t + 14, class: 'readout'}, svg);
  const zoom = el('rect', {y: m.t, height: ph, width: 0, class: 'zoom', visibility: 'hidden'}, svg);
  const hit = el('rect', {x: m.l, y: m.t, width: pw, height: ph, fill: 'transparent'}, svg);
  const xOf = ev => X.lo + (ev.clientX - svg.getBoundingClientRect().left - m.l) / pw * (X.hi - X.lo);
  let down = null;
  hit.addEventListener('mousemove', ev => {
    const x = xOf(ev), s0 = opts.series[0];
    if (!s0 || !s0.x.length) return;
    const i = nearest(s0.x, x);
    cursor.setAttribute('x1', sx(s0.x[i])); cursor.setAttribute('x2', sx(s0.x[i]));
    cursor.setAttribute('visibility', 'visible');
    const xs = opts.xcats ? opts.xcats[s0.x[i]] : fmt(s0.x[i]);
    readout.textContent = opts.xlabel.split(' ')[0] + ' = ' + xs + ':  ' +
      opts.series.map(s => s.name + ' = ' + fmt(s.y[nearest(s.x, s0.x[i])])).join(',  ');
    if (down !== null) {
      const a = Math.min(sx(down), sx(x)), b = Math.max(sx(down), sx(x));
      zoom.setAttribute('x', a); zoom.setAttribute('width', b - a); zoom.setAttribute('visibility', 'visible');
    }
  });
  hit.addEventListener('mouseleave', () => { cursor.setAttribute('visibility', 'hidden'); readout.textContent = ''; });
  if (opts.onzoom) {
    hit.addEventListener('mousedown', ev => { down = xOf(ev); });
    hit.addEventListener('mouseup', ev => {
      const x = xOf(ev), a = Math.min(down, x), b = Math.max(down, x);
      down = null; zoom.setAttribute('visibility', 'hidden');
      if ((b - a) / (X.hi - X.lo) > 0.01) opts.onzoom([a, b]);
    });
    hit.addEventListener('dblclick', () => opts.onzoom(null));
  }
  return svg;
}
function picker(box, names, checked, onchange) {
  const boxes = names.map(name => {
    const label = document.createElement('label'), cb = document.createElement('input');
    cb.type = 'checkbox'; cb.value = name; cb.checked = checked.includes(name);
    cb.addEventListener('change', onchange);
    label.appendChild(cb); label.appendChild(document.createTextNode(' ' + name)); box.appendChild(label);
    return cb;
  });
  return () => boxes.filter(b => b.checked).map(b => b.value);
}
function withUnit(name, unit) { return unit ? name + ' [' + (unit === '1' ? '-' : unit) + ']' : name; }
function runPage() {
  const cols = data.columns, time = data.time, state = {xlim: null};
  const byName = {}; cols.forEach(c => { byName[c.name] = c; });
  const panels = document.getElementById('panels');
  const chosen = picker(document.getElementById('picker'), cols.map(c => c.name), data.shown, draw);
  function draw() {
    panels.innerHTML = '';
    for (const name of chosen()) {
      const c = byName[name], div = document.createElement('div'), h = document.createElement('h3');
      div.className = 'panel'; h.textContent = withUnit(name, c.unit); div.appendChild(h);
      const box = document.createElement('div'); div.appendChild(box); panels.appendChild(div);
      plot(box, {series: [{name: name, x: time, y: c.values}], xlabel: 'time [s]', ylabel: withUnit(name.split('.').pop(), c.unit),
                 xlim: state.xlim, onzoom: r => { state.xlim = r; draw(); }});
    }
  }
  draw();
  window.addEventListener('resize', draw);
}
function sweepPage() {
  const rows = data.rows, xsel = document.getElementById('x'), gsel = document.getElementById('group');
  const option = (sel, v) => { const o = document.createElement('option'); o.value = v; o.textContent = v; sel.appendChild(o); };
  data.parameters.concat(data.metrics).forEach(v => option(xsel, v));
  option(gsel, '(none)'); data.parameters.forEach(v => option(gsel, v));
  if (data.parameters.length > 1) gsel.value = data.parameters[1];
  const panels = document.getElementById('panels');
  const chosen = picker(document.getElementById('picker'), data.metrics, data.shown, draw);
  xsel.addEventListener('change', draw); gsel.addEventListener('change', draw);
  function draw() {
    panels.innerHTML = '';
    const xk = xsel.value, gk = gsel.value === '(none)' ? null : gsel.value;
    const numeric = rows.every(r => typeof r[xk] === 'number' || r[xk] === null);
    const cats = numeric ? null : Array.from(new Set(rows.map(r => String(r[xk]))));
    const xv = r => numeric ? r[xk] : cats.indexOf(String(r[xk]));
    const groups = gk ? Array.from(new Set(rows.map(r => String(r[gk])))) : ['all runs'];
    for (const mk of chosen()) {
      const series = groups.map(g => {
        const rs = rows.filter(r => !gk || String(r[gk]) === g).filter(r => xv(r) !== null)
          .sort((a, b) => xv(a) - xv(b));
        return {name: gk ? gk + ' = ' + g : g, x: rs.map(xv), y: rs.map(r => typeof r[mk] === 'number' ? r[mk] : null)};
      });
      const div = document.createElement('div'), h = document.createElement('h3'), box = document.createElement('div');
      div.className = 'panel'; h.textContent = mk + ' vs ' + xk; div.appendChild(h); div.appendChild(box); panels.appendChild(div);
      plot(box, {series: series, xlabel: xk, ylabel: mk, markers: true, xcats: cats, height: 260});
    }
  }
  draw();
  window.addEventListener('resize', draw);
}
if (data.kind === 'run') runPage(); else sweepPage();
document.body.setAttribute('data-drawn', document.querySelectorAll('svg.plot path.series').length);
})();
"""
