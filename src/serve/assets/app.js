// spillsense serve: the map page. Reads /api/meta, /api/series and /api/state, draws
// the field on a canvas and the fleet, plans, sources and gridlines on SVG above it,
// and follows /api/events (Server-Sent Events) when the run directory changes.
"use strict";

const $ = id => document.getElementById(id);
const FIELD_LABEL = {
  estimate: "estimate ĉ",
  std_error: "standard error √diag P₃",
  concentration: "true concentration c",
  chi3: "χ₃ = z − ẑ",
};
const ui = { meta: null, series: null, state: null, strategy: null, field: "estimate", charts: [], coast: null, busy: false, queued: null, playing: null };

async function getJSON(url) {
  const r = await fetch(url);
  const body = await r.json();
  if (!r.ok) throw new Error(body.error || r.statusText);
  return body;
}

// Colour maps: viridis (sequential) and a blue–white–red diverging map for χ₃.
const VIRIDIS = [[68, 1, 84], [72, 40, 120], [62, 74, 137], [49, 104, 142], [38, 130, 142], [31, 158, 137], [53, 183, 121], [110, 206, 88], [181, 222, 43], [253, 231, 37]];
const DIVERGING = [[33, 102, 172], [103, 169, 207], [209, 229, 240], [247, 247, 247], [253, 219, 199], [239, 138, 98], [178, 24, 43]];
function colour(map, u) {
  u = Math.min(1, Math.max(0, u));
  const x = u * (map.length - 1), i = Math.min(map.length - 2, Math.floor(x)), f = x - i;
  return map[i].map((a, k) => Math.round(a + f * (map[i + 1][k] - a)));
}

function geometry() {
  const [lx, ly] = ui.meta.extent_m;
  const W = $("heatmap").width, H = $("heatmap").height;
  const pad = 34, s = Math.min((W - 2 * pad) / lx, (H - 2 * pad) / ly);
  return { lx, ly, s, X: x => pad + x * s, Y: y => H - pad - y * s, pad, W, H };
}

// χ₃ is signed by definition: a diverging scale about 0. The concentrations (ĉ, c) and
// the standard error are non-negative quantities: a sequential scale from 0, and the
// negative values a scheme can undershoot to (the central scheme's ĉ) in one distinct
// colour named "below 0" beside the bar. A diverging scale would give those artefacts
// the visual weight of oil; the darkest colour of the sequential scale would read as
// "less than clean water". Values within 1 % of the maximum below 0 (the noise of a
// filter's update on clean water) are drawn as 0.
const BELOW_ZERO = [200, 200, 200], BELOW_ZERO_TOL = 0.01;
function fieldRange(values) {
  let lo = Math.min(...values), hi = Math.max(...values);
  if (ui.field === "chi3") { const a = Math.max(Math.abs(lo), Math.abs(hi)) || 1; return [-a, a]; }
  lo = 0;
  if (!(hi > lo)) hi = lo + 1;
  return [lo, hi];
}

// The field between nodes is bilinear, as the tents of (43); outside the outermost
// nodes it is held at the nearest node.
function drawField(values) {
  const cv = $("heatmap"), ctx = cv.getContext("2d"), g = geometry();
  const { nx, ny, h } = ui.meta.grid;
  ctx.clearRect(0, 0, cv.width, cv.height);
  if (!values) return;
  const [lo, hi] = fieldRange(values), map = ui.field === "chi3" ? DIVERGING : VIRIDIS;
  const cut = ui.field === "chi3" ? -Infinity : lo - BELOW_ZERO_TOL * (hi - lo);
  const x0 = Math.round(g.X(0)), x1 = Math.round(g.X(g.lx)), y0 = Math.round(g.Y(g.ly)), y1 = Math.round(g.Y(0));
  const img = ctx.createImageData(x1 - x0, y1 - y0);
  for (let py = 0; py < y1 - y0; py++) {
    const y = g.ly - (py + 0.5) / g.s;
    const fn = Math.min(ny - 1, Math.max(0, y / h - 1)), n0 = Math.min(ny - 2, Math.floor(fn)), wn = fn - n0;
    for (let px = 0; px < x1 - x0; px++) {
      const x = (px + 0.5) / g.s;
      const fm = Math.min(nx - 1, Math.max(0, x / h - 1)), m0 = Math.min(nx - 2, Math.floor(fm)), wm = fm - m0;
      const v = (1 - wm) * (1 - wn) * values[n0 * nx + m0] + wm * (1 - wn) * values[n0 * nx + m0 + 1]
        + (1 - wm) * wn * values[(n0 + 1) * nx + m0] + wm * wn * values[(n0 + 1) * nx + m0 + 1];
      const c = v < cut ? BELOW_ZERO : colour(map, (v - lo) / (hi - lo)), o = 4 * (py * (x1 - x0) + px);
      img.data[o] = c[0]; img.data[o + 1] = c[1]; img.data[o + 2] = c[2]; img.data[o + 3] = 255;
    }
  }
  ctx.putImageData(img, x0, y0);
  drawColourBar(lo, hi, map);
  const below = values.some(v => v < cut);
  $("below-zero").style.display = below ? "block" : "none";
  $("below-zero").firstChild.style.background = `rgb(${BELOW_ZERO.join(",")})`;
}

function drawColourBar(lo, hi, map) {
  const cb = $("colorbar"), ctx = cb.getContext("2d");
  for (let py = 0; py < cb.height; py++) {
    const c = colour(map, 1 - py / (cb.height - 1));
    ctx.fillStyle = `rgb(${c[0]},${c[1]},${c[2]})`;
    ctx.fillRect(0, py, cb.width, 1);
  }
  const unit = ui.meta.units.concentration;
  $("colorbar-title").textContent = `${FIELD_LABEL[ui.field]} (${unit})`;
  const ticks = $("colorbar-ticks");
  ticks.innerHTML = "";
  for (const v of niceTicks(lo, hi, 5)) {
    const sp = document.createElement("span");
    sp.style.top = `${(1 - (v - lo) / (hi - lo)) * cb.clientHeight}px`;
    sp.textContent = fmt(v);
    ticks.appendChild(sp);
  }
}

function poly(points, g, attrs, parent) {
  return el("polyline", Object.assign({ points: points.map(p => `${g.X(p[0]).toFixed(1)},${g.Y(p[1]).toFixed(1)}`).join(" "), fill: "none" }, attrs), parent);
}

function drawOverlay() {
  const svg = $("overlay"), g = geometry(), st = ui.state, meta = ui.meta;
  while (svg.firstChild) svg.removeChild(svg.firstChild);
  const defs = el("defs", {}, svg);
  el("rect", { x: g.X(0), y: g.Y(g.ly), width: g.lx * g.s, height: g.ly * g.s }, el("clipPath", { id: "dom" }, defs));
  const clip = el("g", { "clip-path": "url(#dom)" }, svg);
  // The planner's areas: area (m, n) is centred at (m D_xy, n D_xy).
  const { d_xy, count } = meta.areas, areas = el("g", { class: "areas", stroke: "#ffffff", "stroke-opacity": 0.35, "stroke-width": 1 }, clip);
  for (let m = 0; m <= count[0]; m++) el("line", { x1: g.X((m + 0.5) * d_xy), x2: g.X((m + 0.5) * d_xy), y1: g.Y(0.5 * d_xy), y2: g.Y((count[1] + 0.5) * d_xy) }, areas);
  for (let n = 0; n <= count[1]; n++) el("line", { y1: g.Y((n + 0.5) * d_xy), y2: g.Y((n + 0.5) * d_xy), x1: g.X(0.5 * d_xy), x2: g.X((count[0] + 0.5) * d_xy) }, areas);
  if (meta.graticule) {
    for (const [kind, lines] of [["lat", meta.graticule.lat], ["lon", meta.graticule.lon]])
      for (const l of lines) poly(l.points, g, { stroke: "#14213d", "stroke-opacity": 0.55, "stroke-width": 1, "stroke-dasharray": "4 3", class: "gridline-" + kind }, clip);
  }
  if (ui.coast) for (const l of ui.coast) poly(l, g, { stroke: "#5b3a1a", "stroke-width": 2, class: "coastline" }, clip);
  el("rect", { x: g.X(0), y: g.Y(g.ly), width: g.lx * g.s, height: g.ly * g.s, fill: "none", stroke: "#333", "stroke-width": 1 }, svg);
  drawAxes(svg, g);
  if (!st) return;
  for (const s of st.sources) {
    poly(s.track, g, { stroke: "#000", "stroke-width": 1.5, "stroke-dasharray": "2 3", class: "source-track" }, clip);
    const [x, y] = [g.X(s.position[0]), g.Y(s.position[1])];
    const m = el("g", { class: "source-marker" }, svg);
    el("polygon", { points: `${x},${y - 9} ${x + 8},${y} ${x},${y + 9} ${x - 8},${y}`, fill: "#111", stroke: "#fff", "stroke-width": 1.5 }, m);
    el("text", { x: x + 11, y: y - 8, class: "label" }, m).textContent = s.name;
  }
  if (st.plan) st.plan.centres.forEach((cs, i) => {
    const u = st.uavs[i]; if (!u) return;
    // UAVs may plan the same areas at different steps: offset each UAV's plan a little.
    const col = COLORS[i % COLORS.length], off = 4 * (i - (st.uavs.length - 1) / 2), r = 6 + 3 * (i % 3);
    const pg = el("g", { class: "plan", "data-uav": i + 1, transform: `translate(${off},${off})` }, clip);
    poly([u.position].concat(cs), g, { stroke: col, "stroke-width": 2.5, "stroke-dasharray": "6 4", "stroke-opacity": 0.95 }, pg);
    cs.forEach((c, k) => el("rect", { x: g.X(c[0]) - r, y: g.Y(c[1]) - r, width: 2 * r, height: 2 * r, fill: "none", stroke: col, "stroke-width": 2.5, opacity: 1 - 0.07 * k }, pg));
  });
  st.uavs.forEach((u, i) => {
    if (u.position[0] === null) return; // a live UAV not heard from yet
    const col = COLORS[i % COLORS.length];
    const keep = $("trail").value, ts = times();
    const trail = keep === "all" ? u.trail : u.trail.filter((_, j) => ts[j] >= st.t - +keep - 1e-9);
    poly(trail, g, { stroke: col, "stroke-width": 2.5, class: "trail", "stroke-linejoin": "round" }, clip);
    const m = el("g", { class: "uav-marker", "data-uav": u.id }, svg);
    el("circle", { cx: g.X(u.position[0]), cy: g.Y(u.position[1]), r: 9, fill: col, stroke: "#fff", "stroke-width": 2 }, m);
    el("text", { x: g.X(u.position[0]), y: g.Y(u.position[1]) + 4, "text-anchor": "middle", fill: "#fff", "font-weight": 700, style: "fill:#fff" }, m).textContent = u.id;
  });
}

function drawAxes(svg, g) {
  // Metres along the bottom and left edges.
  for (const v of niceTicks(0, g.lx, 5)) {
    el("line", { x1: g.X(v), x2: g.X(v), y1: g.Y(0), y2: g.Y(0) + 4, stroke: "#333" }, svg);
    el("text", { x: g.X(v), y: g.Y(0) + 16, "text-anchor": "middle" }, svg).textContent = v;
  }
  for (const v of niceTicks(0, g.ly, 5)) {
    el("line", { x1: g.X(0) - 4, x2: g.X(0), y1: g.Y(v), y2: g.Y(v), stroke: "#333" }, svg);
    el("text", { x: g.X(0) - 6, y: g.Y(v) + 4, "text-anchor": "end" }, svg).textContent = v;
  }
  el("text", { x: g.X(g.lx), y: g.Y(0) + 30, "text-anchor": "end" }, svg).textContent = "x east (m)";
  el("text", { x: g.X(0) - 6, y: g.Y(g.ly) - 10, "text-anchor": "start" }, svg).textContent = "y north (m)";
  // Scale bar, bottom left inside the domain.
  const target = g.lx / 5, p = Math.pow(10, Math.floor(Math.log10(target)));
  const len = [1, 2, 5].map(k => k * p).filter(v => v <= target).pop() || p;
  const sx = g.X(0) + 12, sy = g.Y(0) - 14, sb = el("g", { class: "scale-bar" }, svg);
  el("rect", { x: sx - 4, y: sy - 16, width: len * g.s + 8, height: 22, fill: "#fff", "fill-opacity": 0.8, rx: 3 }, sb);
  el("line", { x1: sx, x2: sx + len * g.s, y1: sy, y2: sy, stroke: "#000", "stroke-width": 3 }, sb);
  el("text", { x: sx + len * g.s / 2, y: sy - 4, "text-anchor": "middle" }, sb).textContent = len >= 1000 ? `${len / 1000} km` : `${len} m`;
  const gr = ui.meta.graticule;
  if (gr && ui.meta.geo) {
    const r = (ui.meta.geo.rotation_deg || 0) * Math.PI / 180, nx = Math.sin(r), ny = Math.cos(r);
    const cx = g.X(g.lx) - 22, cy = g.Y(g.ly) + 30, a = el("g", { class: "north" }, svg);
    el("line", { x1: cx, y1: cy, x2: cx + 18 * nx, y2: cy - 18 * ny, stroke: "#000", "stroke-width": 2 }, a);
    el("text", { x: cx + 26 * nx, y: cy - 26 * ny + 4, "text-anchor": "middle", class: "label" }, a).textContent = "N";
    const lab = (v, ns) => `${Math.abs(v).toFixed(Math.max(0, -Math.floor(Math.log10(gr.step_deg))))}°${v >= 0 ? ns[0] : ns[1]}`;
    for (const l of gr.lat) { const p0 = l.points.find(p => p[0] >= 0 && p[1] >= 0 && p[1] <= g.ly); if (p0 && g.Y(p0[1]) > g.Y(g.ly) + 40 && g.Y(p0[1]) < g.Y(0) - 36) el("text", { x: g.X(g.lx) - 4, y: g.Y(p0[1]) - 4, "text-anchor": "end", class: "gratlabel" }, svg).textContent = lab(l.value, "NS"); }
    for (const l of gr.lon) { const p0 = l.points.find(p => p[1] >= g.ly * 0.98 && p[0] >= 0 && p[0] <= g.lx); if (p0 && g.X(p0[0]) > g.X(0) + 30 && g.X(p0[0]) < g.X(g.lx) - 50) el("text", { x: g.X(p0[0]) + 3, y: g.Y(g.ly) + 14, "text-anchor": "start", class: "gratlabel" }, svg).textContent = lab(l.value, "EW"); }
  }
}

function clockText(t) {
  let s = `t = ${t.toFixed(1)} s`;
  const st = ui.meta.geo && ui.meta.geo.start_time;
  if (st) { const d = new Date(Date.parse(st) + 1000 * t); if (!isNaN(d)) s += ` (${d.toISOString().slice(11, 19)} UTC)`; }
  return s;
}

function drawState() {
  const st = ui.state;
  drawField(st.fields ? st.fields[ui.field] : null);
  drawOverlay();
  $("clock").textContent = clockText(st.t);
  $("clock").dataset.t = st.t;
  const q = new URLSearchParams({ strategy: ui.strategy, t: st.t, field: ui.field });
  $("snapshot").href = `/api/snapshot.png?${q}`;
  $("snapshot").download = `spillsense-${ui.strategy}-${ui.field}-t${st.t}.png`;
  for (const c of ui.charts) c.setCursor(st.t);
  // A live run says each vehicle's state now: flying, waiting (heard but not armed in
  // a mode that follows its commands: not planned for) or lost.
  const live = st.uavs.some(u => u.status_now);
  const rows = [`<tr><th>UAV</th><th>x, y (m)</th>${ui.meta.geo ? "<th>lat, lon</th>" : ""}<th>next area</th>${live ? "<th>now</th>" : ""}</tr>`];
  st.uavs.forEach((u, i) => {
    const next = st.plan && st.plan.areas[i] && st.plan.areas[i][0];
    const ll = u.lat_lon ? `<td>${u.lat_lon[0].toFixed(5)}, ${u.lat_lon[1].toFixed(5)}</td>` : "";
    const now = live ? `<td class="status-${u.status_now || "unknown"}">${u.status_now || "not heard"}${u.mode_now ? ` (${u.mode_now})` : ""}</td>` : "";
    rows.push(`<tr><td style="color:${COLORS[i % COLORS.length]};font-weight:700">● ${u.id}</td><td>${u.position[0].toFixed(0)}, ${u.position[1].toFixed(0)}</td>${ll}<td>${next ? `(${next[0]}, ${next[1]})` : "–"}</td>${now}</tr>`);
  });
  const th = st.theta_hat.map((v, i) => `θ̂${i + 1} = ${v.toPrecision(3)} g/s`).join(", ");
  rows.push(`<tr><td colspan="4">${th}${st.plan ? `; plan of t = ${st.plan.t} s: ${st.plan.status}` : ""}; field of t = ${st.field_t} s</td></tr>`);
  $("fleet-table").innerHTML = rows.join("");
}

async function showTime(t) {
  if (ui.busy) { ui.queued = t; return; }
  ui.busy = true;
  try {
    const q = new URLSearchParams({ strategy: ui.strategy });
    if (t !== null) q.set("t", t);
    ui.state = await getJSON(`/api/state?${q}`);
    drawState();
  } catch (e) { $("note").textContent = `error: ${e.message}`; }
  ui.busy = false;
  if (ui.queued !== null) { const n = ui.queued; ui.queued = null; showTime(n); }
}

function drawCharts() {
  const s = ui.series, t = s.t, x = { xmin: t[0], xmax: t[t.length - 1] };
  const theta = s.theta || [];
  const series = [], legend = [];
  const vals = [];
  s.theta_hat.forEach((y, i) => {
    const col = COLORS[i % COLORS.length], sd = s.theta_std[i] || [];
    const band = [y.map((v, k) => sd[k] === null || sd[k] === undefined ? null : v - 2 * sd[k]), y.map((v, k) => sd[k] === null || sd[k] === undefined ? null : v + 2 * sd[k])];
    series.push({ y, color: col, band, cls: "theta-line", data: { source: i + 1 } });
    legend.push({ label: `θ̂${i + 1} (${(ui.meta.source_names[i] || "")})`, color: col });
    vals.push(...y);
    if (theta[i] !== undefined) { series.push({ y: t.map(() => theta[i]), color: col, dash: "5 4", width: 1.5, cls: "theta-true" }); vals.push(theta[i]); }
  });
  // The range holds θ̂, θ and the ±2σ bands of the last fifth of the run (the early
  // bands, σ near the prior σ_θ, are clipped: they would flatten every line).
  const lo = Math.min(0, ...vals), hi = Math.max(...vals);
  let blo = lo, bhi = hi;
  const late = Math.floor(0.8 * t.length);
  for (const sr of series) if (sr.band) for (const b of sr.band) b.slice(late).forEach(v => { if (v !== null && isFinite(v)) { blo = Math.min(blo, v); bhi = Math.max(bhi, v); } });
  const legendHtml = l => l.map(x => `<b style="color:${x.color}">— ${x.label}</b>`).join(" ");
  $("legend-theta").innerHTML = legendHtml(legend);
  ui.charts = [drawChart($("chart-theta"), Object.assign({ t, series, ylo: blo, yhi: bhi }, x))];
  const err = [];
  if (s.theta_error_norm.some(v => v !== null)) err.push({ y: s.theta_error_norm, color: "#d62728", label: "‖θ − θ̂‖ (g/s)" });
  if (s.c_error_norm.some(v => v !== null)) err.push({ y: s.c_error_norm, color: "#1f77b4", label: `‖c − ĉ‖ (${ui.meta.units.concentration})` });
  $("legend-errors").innerHTML = legendHtml(err);
  ui.charts.push(drawChart($("chart-errors"), Object.assign({ t, log: true, series: err }, x)));
  const statusColour = st => st === "optimal" ? "#2ca02c" : st.startsWith("feasible") ? "#e8a317" : "#d62728";
  const dots = s.plans.map(p => ({ x: p.t, y: (p.cost_seconds || 0) + (p.plan_seconds || 0), color: statusColour(p.status), title: `t = ${p.t} s: ${p.status}` }));
  ui.charts.push(drawChart($("chart-plans"), Object.assign({ t, series: [], dots, ylo: 0 }, x)));
  for (const c of ui.charts) c.setCursor(ui.state ? ui.state.t : t[0]);
}

function times() { return ui.meta.strategies.find(s => s.name === ui.strategy).times; }

async function loadStrategy(follow) {
  const q = new URLSearchParams({ strategy: ui.strategy });
  ui.meta = await getJSON(`/api/meta?${q}`);
  ui.series = await getJSON(`/api/series?${q}`);
  const ts = times(), slider = $("time"), atEnd = +slider.value >= +slider.max;
  slider.max = Math.max(0, ts.length - 1);
  if (follow || atEnd) slider.value = slider.max;
  document.querySelectorAll("label.truth").forEach(l => {
    const on = ui.meta.fields.includes(l.querySelector("input").value);
    l.classList.toggle("disabled", !on); l.querySelector("input").disabled = !on;
  });
  if (!ui.meta.fields.includes(ui.field)) { ui.field = "estimate"; document.querySelector("input[value=estimate]").checked = true; }
  $("subtitle").textContent = `${ui.meta.scenario} · ${ui.meta.n_uavs} UAVs · ${ui.meta.grid.nx}×${ui.meta.grid.ny} nodes, h = ${ui.meta.grid.h} m · N_H = ${ui.meta.horizon_steps}, D_t = ${ui.meta.plan_period_s} s`;
  $("note").textContent = (ui.meta.reload_error ? `reload error (showing the previous state): ${ui.meta.reload_error}. ` : "")
    + `Fields every D_t = ${ui.meta.plan_period_s} s, bilinear between nodes; ±2σ from the information about θ through Ψ (prior σ_θ from the cost map). `
    + (ui.meta.geo ? "Dashed lines: latitude/longitude. " : "Local metres (no georeference). ") + `Run directory: ${ui.meta.dir}`;
  $("legend").innerHTML = `<span><i style="background:#333"></i>UAV trail (length: the menu by the clock)</span><span><i style="border-top:2px dashed #333;height:0"></i>plan: next ${ui.meta.horizon_steps} areas</span><span>◆ source (dotted: track)</span><span>white grid: planner areas (D_xy = ${ui.meta.areas.d_xy} m)</span>`;
  drawCharts();
  await showTime(ts.length ? ts[+slider.value] : null);
  document.body.dataset.ready = "1";
}

async function start() {
  const meta = await getJSON("/api/meta");
  const sel = $("strategy");
  for (const s of meta.strategies) { const o = document.createElement("option"); o.value = o.textContent = s.name; sel.appendChild(o); }
  const want = new URLSearchParams(location.search).get("strategy");
  ui.strategy = meta.strategies.some(s => s.name === want) ? want : meta.strategy;
  sel.value = ui.strategy;
  if (meta.coastline) ui.coast = (await getJSON("/api/coastline")).lines;
  sel.addEventListener("change", () => { ui.strategy = sel.value; loadStrategy(false); });
  document.querySelectorAll("input[name=field]").forEach(r => r.addEventListener("change", () => { ui.field = r.value; if (ui.state) drawState(); }));
  $("trail").addEventListener("change", () => { if (ui.state) drawOverlay(); });
  $("time").addEventListener("input", () => showTime(times()[+$("time").value]));
  $("play").addEventListener("click", () => {
    if (ui.playing) { clearInterval(ui.playing); ui.playing = null; $("play").textContent = "▶"; return; }
    $("play").textContent = "⏸";
    ui.playing = setInterval(() => {
      const s = $("time"); if (+s.value >= +s.max) s.value = 0; else s.value = +s.value + 1;
      showTime(times()[+s.value]);
    }, 120);
  });
  for (const id of ["chart-theta", "chart-errors", "chart-plans"]) $(id).addEventListener("click", ev => {
    const i = ["chart-theta", "chart-errors", "chart-plans"].indexOf(id), c = ui.charts[i]; if (!c) return;
    const t = c.timeAt(ev.offsetX), ts = times();
    let k = ts.findIndex(v => v >= t); if (k < 0) k = ts.length - 1;
    $("time").value = k; showTime(ts[k]);
  });
  await loadStrategy(true);
  const es = new EventSource("/api/events");
  es.addEventListener("hello", () => $("live").classList.add("on"));
  es.addEventListener("update", () => loadStrategy(false));
  es.onerror = () => $("live").classList.remove("on");
}

// A run directory that has no strategy yet (a `live` run starting): try again.
start().catch(e => { $("note").textContent = `error: ${e.message}; retrying`; setTimeout(() => location.reload(), 2000); });
