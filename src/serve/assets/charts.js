// Small SVG charts for spillsense serve: lines, ±2σ bands, dots, a time cursor.
"use strict";

const SVGNS = "http://www.w3.org/2000/svg";
const COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22"];

function el(name, attrs, parent) {
  const e = document.createElementNS(SVGNS, name);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}

function niceTicks(lo, hi, n) {
  if (!(hi > lo)) { hi = lo + 1; }
  const raw = (hi - lo) / Math.max(1, n);
  const p = Math.pow(10, Math.floor(Math.log10(raw)));
  const step = [1, 2, 5, 10].map(m => m * p).find(s => s >= raw) || 10 * p;
  const out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + 1e-9 * step; v += step) out.push(+v.toPrecision(12));
  return out;
}

function fmt(v) {
  if (v === 0) return "0";
  const a = Math.abs(v);
  if (a >= 1e4 || a < 1e-3) return v.toExponential(1);
  return +v.toPrecision(3) + "";
}

// spec: {xlabel, t: [...], x range, log, series: [{y: [...], color, dash, cls, band: [lo[], hi[]]}],
//        dots: [{x, y, color, title}], ylo, yhi}
function drawChart(svg, spec) {
  while (svg.firstChild) svg.removeChild(svg.firstChild);
  const W = +svg.getAttribute("width"), H = +svg.getAttribute("height");
  const m = { l: 56, r: 12, t: 8, b: 30 };
  const x0 = spec.xmin, x1 = spec.xmax > spec.xmin ? spec.xmax : spec.xmin + 1;
  const ys = [];
  for (const s of spec.series) for (const v of s.y) if (v !== null && isFinite(v) && (!spec.log || v > 0)) ys.push(v);
  for (const d of spec.dots || []) if (isFinite(d.y) && (!spec.log || d.y > 0)) ys.push(d.y);
  let lo = spec.ylo !== undefined ? spec.ylo : Math.min(...ys), hi = spec.yhi !== undefined ? spec.yhi : Math.max(...ys);
  if (!ys.length) { lo = spec.log ? 1e-3 : 0; hi = 1; }
  if (spec.log) { lo = Math.log10(lo); hi = Math.log10(hi); }
  if (!(hi > lo)) { hi = lo + (spec.log ? 1 : Math.abs(lo) || 1); }
  const pad = 0.06 * (hi - lo); lo -= pad; hi += pad;
  const X = v => m.l + (v - x0) / (x1 - x0) * (W - m.l - m.r);
  const Y = v => { const u = spec.log ? Math.log10(v) : v; return H - m.b - (u - lo) / (hi - lo) * (H - m.t - m.b); };
  const clipId = svg.id + "-clip";
  const defs = el("defs", {}, svg);
  el("rect", { x: m.l, y: m.t, width: W - m.l - m.r, height: H - m.t - m.b }, el("clipPath", { id: clipId }, defs));
  // Grid and axes.
  const yt = spec.log
    ? niceTicks(Math.floor(lo), Math.ceil(hi), 4).filter(v => Number.isInteger(v) && v >= lo && v <= hi).map(v => Math.pow(10, v))
    : niceTicks(lo, hi, 4);
  for (const v of yt) {
    el("line", { x1: m.l, x2: W - m.r, y1: Y(v), y2: Y(v), class: "grid" }, svg);
    el("text", { x: m.l - 6, y: Y(v) + 4, "text-anchor": "end" }, svg).textContent = fmt(v);
  }
  for (const v of niceTicks(x0, x1, 6)) {
    el("line", { x1: X(v), x2: X(v), y1: m.t, y2: H - m.b, class: "grid" }, svg);
    el("text", { x: X(v), y: H - m.b + 14, "text-anchor": "middle" }, svg).textContent = fmt(v);
  }
  el("text", { x: W - m.r, y: H - 3, "text-anchor": "end" }, svg).textContent = spec.xlabel || "t (s)";
  el("line", { x1: m.l, x2: m.l, y1: m.t, y2: H - m.b, class: "axis" }, svg);
  el("line", { x1: m.l, x2: W - m.r, y1: H - m.b, y2: H - m.b, class: "axis" }, svg);
  const g = el("g", { "clip-path": `url(#${clipId})` }, svg);
  const ok = v => v !== null && isFinite(v) && (!spec.log || v > 0);
  for (const s of spec.series) {
    if (s.band) {
      const up = [], dn = [];
      spec.t.forEach((t, i) => {
        const a = s.band[0][i], b = s.band[1][i];
        if (ok(a) && ok(b)) { up.push(`${X(t)},${Y(b)}`); dn.push(`${X(t)},${Y(a)}`); }
      });
      if (up.length) {
        el("polygon", { points: up.concat(dn.slice().reverse()).join(" "), fill: s.color, "fill-opacity": 0.1, stroke: "none", class: "band" }, g);
        for (const edge of [up, dn]) el("polyline", { points: edge.join(" "), fill: "none", stroke: s.color, "stroke-width": 0.8, "stroke-opacity": 0.6, class: "band-edge" }, g);
      }
    }
  }
  for (const s of spec.series) {
    const pts = [];
    spec.t.forEach((t, i) => { if (ok(s.y[i])) pts.push(`${X(t).toFixed(1)},${Y(s.y[i]).toFixed(1)}`); });
    const attrs = { points: pts.join(" "), fill: "none", stroke: s.color, "stroke-width": s.width || 2, class: s.cls || "line" };
    if (s.dash) attrs["stroke-dasharray"] = s.dash;
    if (s.data) for (const [k, v] of Object.entries(s.data)) attrs["data-" + k] = v;
    el("polyline", attrs, g);
  }
  for (const d of spec.dots || []) {
    if (!ok(d.y)) continue;
    const c = el("circle", { cx: X(d.x), cy: Y(d.y), r: 3.5, fill: d.color, class: "dot" }, g);
    el("title", {}, c).textContent = d.title;
  }
  const cursor = el("line", { y1: m.t, y2: H - m.b, class: "cursor" }, svg);
  // Legend, top right.
  let ly = m.t + 12;
  for (const s of spec.legend || []) {
    el("line", { x1: W - m.r - 150, x2: W - m.r - 130, y1: ly - 4, y2: ly - 4, stroke: s.color, "stroke-width": 2, "stroke-dasharray": s.dash || "" }, svg);
    el("text", { x: W - m.r - 126, y: ly }, svg).textContent = s.label;
    ly += 14;
  }
  return {
    setCursor(t) { cursor.setAttribute("x1", X(t)); cursor.setAttribute("x2", X(t)); },
    timeAt(px) { return x0 + (px - m.l) / (W - m.l - m.r) * (x1 - x0); },
  };
}
