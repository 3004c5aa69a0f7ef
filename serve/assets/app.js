// The live demo's page: reads the server's Server-Sent Events (GET /events) and draws the
// road, the vehicles coloured by intention with their alarms, the followed vehicle's
// probabilities and the panel. Event types: see README "Live demo".
'use strict';

const COLOUR = { keep: '#8aa4c8', left: '#f0a030', right: '#d060f0' };
const NO_UPDATE = '#60646c';
const HISTORY = 600;        // updates kept per vehicle (60 s at the model's 0.1 s step)
const FORGET_S = 5;         // a vehicle not updated for this long is forgotten (unless followed)
const CAR = { length: 4.5, width: 1.8 };  // drawn size (m)
const BASELINE_DASH = { esn: [8, 4], lstm: [2, 3] };  // the SNN's curves are solid

const demo = {               // the page's state (also read by the browser test)
  road: null, truth: new Map(), vehicles: [], t: 0, history: new Map(), baselines: new Map(),
  selected: null, hits: [], drawn: 0, curvePoints: 0, updates: 0, droppedHere: 0, ended: false,
};
window.demo = demo;

const roadCanvas = document.getElementById('road');
const chartCanvas = document.getElementById('chart');
let dirty = true;

function status(text) { document.getElementById('status').textContent = text; }
function set(id, text) { document.getElementById(id).textContent = text; }

const events = new EventSource('/events');
events.onopen = () => status('live');
events.onerror = () => status(demo.ended ? 'stream ended · server gone' : 'reconnecting…');
events.onmessage = (e) => {           // an update record
  const u = JSON.parse(e.data);
  demo.updates += 1;
  let h = demo.history.get(u.vehicle);
  if (!h) { h = []; demo.history.set(u.vehicle, h); }
  h.push([u.t, u.p[0], u.p[1], u.p[2]]);
  if (h.length > HISTORY) h.splice(0, h.length - HISTORY);
  if (u.t > demo.t) demo.t = u.t;
  if (u.vehicle === demo.selected) dirty = true;
};
events.addEventListener('baselines', (e) => {  // the ESN's / LSTM's view of an update's window
  const b = JSON.parse(e.data);
  let m = demo.baselines.get(b.vehicle);
  if (!m) { m = {}; demo.baselines.set(b.vehicle, m); }
  for (const kind of Object.keys(BASELINE_DASH)) {
    if (!b[kind]) continue;
    const h = (m[kind] = m[kind] || []);
    h.push([b.t, ...b[kind]]);
    if (h.length > HISTORY) h.splice(0, h.length - HISTORY);
  }
  if (b.vehicle === demo.selected) dirty = true;
});
events.addEventListener('road', (e) => {   // a new recording: a new road and new vehicles
  demo.road = JSON.parse(e.data);
  demo.history.clear(); demo.baselines.clear(); demo.vehicles = []; demo.selected = null;
  dirty = true;
});
events.addEventListener('truth', (e) => {
  demo.truth = new Map();
  for (const c of JSON.parse(e.data).changes) {
    if (!demo.truth.has(c.vehicle)) demo.truth.set(c.vehicle, []);
    demo.truth.get(c.vehicle).push(c);
  }
});
events.addEventListener('frame', (e) => {
  const f = JSON.parse(e.data);
  demo.vehicles = f.vehicles; demo.t = Math.max(demo.t, f.t); dirty = true;
});
events.addEventListener('stats', (e) => panel(JSON.parse(e.data)));
events.addEventListener('dropped', (e) => {
  demo.droppedHere += JSON.parse(e.data).dropped; set('dropped-here', demo.droppedHere);
});
events.addEventListener('end', (e) => {
  const s = JSON.parse(e.data);
  demo.ended = true;
  status(`stream ended: ${s.counts.updates} updates of ${s.counts.vehicles} vehicles`);
});

const grouped = (x) => Math.round(x).toLocaleString('en-US');
function panel(s) {
  set('updates-per-s', grouped(s.updates_per_s));
  set('updates', grouped(s.updates));
  set('latency-p99', s.latency_p99_ns == null ? '–' : `${(s.latency_p99_ns / 1000).toFixed(2)} µs`);
  set('sops-per-s', grouped(s.sops_per_s));
  set('energy-preset', s.energy_preset);
  const e = s.energy_pj_per_update;
  set('energy-event', `${e.event.toFixed(1)} pJ`);
  set('energy-dense', `${e.dense.toFixed(1)} pJ (${(e.dense / e.event).toFixed(2)}× event-driven)`);
  set('false-alarms', s.false_alarms == null ? '–' : grouped(s.false_alarms));
  set('vehicles', grouped(s.vehicles));
  set('clients', grouped(s.clients));
  set('dropped', grouped(s.dropped));
}

// The roadways stacked top to bottom, each its own strip: lon → x, lat → y (left up).
function layout(width, height) {
  const ways = (demo.road ? demo.road.roadways : []).slice()
    .sort((a, b) => b.markings[b.markings.length - 1] - a.markings[a.markings.length - 1]);
  const gap = 28, margin = 16;
  const span = ways.reduce((s, w) => s + w.markings[w.markings.length - 1] - w.markings[0], 0);
  const sy = Math.min(14, (height - gap * (ways.length + 1)) / Math.max(span, 1));
  let top = gap;
  return ways.map((w) => {
    const lo = w.markings[0], hi = w.markings[w.markings.length - 1];
    const lon = w.lon || [0, 1];
    const sx = (width - 2 * margin) / Math.max(lon[1] - lon[0], 1);
    const y0 = top;
    const strip = { w, lo, hi, top: y0, sy, sx,
      y: (lat) => y0 + (hi - lat) * sy, x: (l) => margin + (l - lon[0]) * sx };
    top += (hi - lo) * sy + gap;
    return strip;
  });
}

function drawRoad() {
  const ctx = roadCanvas.getContext('2d');
  const W = roadCanvas.width, H = roadCanvas.height;
  ctx.clearRect(0, 0, W, H);
  const strips = layout(W, H);
  for (const s of strips) {
    ctx.fillStyle = '#2c3036';
    ctx.fillRect(0, s.top, W, (s.hi - s.lo) * s.sy);
    s.w.markings.forEach((m, i) => {
      const outer = i === 0 || i === s.w.markings.length - 1;
      ctx.strokeStyle = '#e8e8e8'; ctx.lineWidth = outer ? 2 : 1;
      ctx.setLineDash(outer ? [] : [12, 14]);
      ctx.beginPath(); ctx.moveTo(0, s.y(m)); ctx.lineTo(W, s.y(m)); ctx.stroke();
    });
    ctx.setLineDash([]);
  }
  demo.hits = [];
  let drawn = 0;
  for (const [name, lon, lat, label, alarm] of demo.vehicles) {
    const s = strips.find((st) => lat >= st.lo - 1 && lat <= st.hi + 1);
    if (!s) continue;
    // Drawn enlarged: the lateral scale is exaggerated, and the length keeps a car's shape.
    const h = Math.max(CAR.width * s.sy * 0.7, 4), w = Math.max(CAR.length * s.sx, 2.2 * h);
    const x = s.x(lon) - w / 2, y = s.y(lat) - h / 2;
    ctx.fillStyle = label ? COLOUR[label] : NO_UPDATE;
    ctx.fillRect(x, y, w, h);
    if (name === demo.selected) {
      ctx.strokeStyle = '#fff'; ctx.lineWidth = 2; ctx.strokeRect(x - 2, y - 2, w + 4, h + 4);
    }
    if (alarm) {                      // ▲ above for left, ▼ below for right
      const up = alarm === 'left', cx = x + w / 2, base = up ? y - 3 : y + h + 3;
      const tip = up ? base - 9 : base + 9;
      ctx.fillStyle = COLOUR[alarm];
      ctx.beginPath(); ctx.moveTo(cx - 6, base); ctx.lineTo(cx + 6, base); ctx.lineTo(cx, tip);
      ctx.closePath(); ctx.fill();
    }
    demo.hits.push({ name, x, y, w, h });
    drawn += 1;
  }
  demo.drawn = drawn;
}

function drawChart() {
  const ctx = chartCanvas.getContext('2d');
  const W = chartCanvas.width, H = chartCanvas.height, L = 50, R = 20, T = 14, B = 30;
  ctx.clearRect(0, 0, W, H);
  const h = demo.selected ? demo.history.get(demo.selected) || [] : [];
  demo.curvePoints = h.length;
  ctx.strokeStyle = '#555'; ctx.lineWidth = 1; ctx.strokeRect(L, T, W - L - R, H - T - B);
  ctx.fillStyle = '#99a'; ctx.font = '12px system-ui';
  ctx.fillText('1', L - 14, T + 10); ctx.fillText('0', L - 14, H - B);
  if (h.length === 0) return;
  const t0 = h[0][0], t1 = Math.max(h[h.length - 1][0], t0 + 10);
  const x = (t) => L + (t - t0) / (t1 - t0) * (W - L - R);
  const y = (p) => H - B - p * (H - T - B);
  ctx.fillText(`${t0.toFixed(1)} s`, L, H - 10);
  ctx.fillText(`${t1.toFixed(1)} s`, W - R - 50, H - 10);
  for (const c of demo.truth.get(demo.selected) || []) {
    for (const [t, name, dash] of [[c.t_s, `t_s ${c.direction}`, [5, 4]], [c.t_c, `t_c ${c.direction}`, []]]) {
      if (t < t0 || t > t1) continue;
      ctx.strokeStyle = COLOUR[c.direction]; ctx.setLineDash(dash);
      ctx.beginPath(); ctx.moveTo(x(t), T); ctx.lineTo(x(t), H - B); ctx.stroke();
      ctx.fillStyle = COLOUR[c.direction]; ctx.fillText(name, x(t) + 3, T + 12);
    }
  }
  const curves = [[h, [], 2]];
  const other = demo.baselines.get(demo.selected) || {};
  for (const [kind, dash] of Object.entries(BASELINE_DASH)) {
    if (other[kind]) curves.push([other[kind].filter((pt) => pt[0] >= t0), dash, 1.5]);
  }
  for (const [points, dash, width] of curves) {
    ctx.setLineDash(dash); ctx.lineWidth = width;
    ['keep', 'left', 'right'].forEach((label, k) => {
      ctx.strokeStyle = COLOUR[label];
      ctx.beginPath();
      points.forEach((pt, i) => (i ? ctx.lineTo : ctx.moveTo).call(ctx, x(pt[0]), y(pt[k + 1])));
      ctx.stroke();
    });
  }
  ctx.setLineDash([]);
  const kinds = Object.keys(other);
  if (kinds.length) {
    ctx.fillStyle = '#99a';
    ctx.fillText(`solid: SNN · ${kinds.map((k) => `${BASELINE_DASH[k][0] > 4 ? 'dashed' : 'dotted'}: ${k.toUpperCase()}`).join(' · ')}`, L + 8, H - B - 8);
  }
}

// Forgets vehicles that no longer update (the history stays bounded on long streams).
function forget() {
  for (const [name, h] of demo.history) {
    if (name !== demo.selected && h[h.length - 1][0] < demo.t - FORGET_S) {
      demo.history.delete(name); demo.baselines.delete(name);
    }
  }
}
setInterval(forget, 1000);

// Without a road (JSON lines on stdin carry no position the feed draws), the vehicles being
// updated are buttons, so that their curves can be followed too.
function listUnplaced() {
  const box = document.getElementById('unplaced');
  if (demo.road) { box.replaceChildren(); return; }   // a replay: every vehicle is on the road
  const names = [...demo.history.keys()].slice(0, 40);
  box.replaceChildren(...names.map((name) => {
    const b = document.createElement('button');
    b.textContent = name;
    b.onclick = () => follow(name);
    return b;
  }));
  if (names.length) box.prepend('not on the road: ');
}
setInterval(listUnplaced, 1000);

function follow(name) {
  demo.selected = name;
  const changes = (demo.truth.get(name) || [])
    .map((c) => `${c.direction}: t_s ${c.t_s.toFixed(1)} s, t_c ${c.t_c.toFixed(1)} s`).join('; ');
  set('chart-title', `vehicle ${name}: p(keep), p(left), p(right)` +
    (changes ? ` · lane changes ${changes}`
      : demo.road ? ' · no lane change in the recording' : ' · no ground truth on this stream'));
  dirty = true;
}

roadCanvas.addEventListener('click', (e) => {
  const r = roadCanvas.getBoundingClientRect();
  const px = (e.clientX - r.left) * roadCanvas.width / r.width;
  const py = (e.clientY - r.top) * roadCanvas.height / r.height;
  let best = null, bestD = 12;
  for (const v of demo.hits) {
    const dx = Math.max(v.x - px, 0, px - v.x - v.w), dy = Math.max(v.y - py, 0, py - v.y - v.h);
    const d = Math.hypot(dx, dy);
    if (d < bestD) { best = v; bestD = d; }
  }
  if (best) follow(best.name);
});

function paint() {
  if (dirty) { drawRoad(); drawChart(); dirty = false; }
  requestAnimationFrame(paint);
}
requestAnimationFrame(paint);
