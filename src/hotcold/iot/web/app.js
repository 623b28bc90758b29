// hotcold dashboard: plain JavaScript, no build step, nothing loaded from outside this Biospace.
// The token lives in sessionStorage and is sent as "Authorization: Bearer"; the live stream is
// read with fetch() streaming because EventSource cannot send that header.
"use strict";

const TOKEN_KEY = "hotcold.token";
const WINDOW_S = 120;          // plotted history [s]
const TRAIL_S = 60;            // floor-plan trails [s]
const HALL = { w: 35, h: 40 }; // the testbed hall, x by y [m]; the plan grows to fit

// What a vital sign is, its unit and its ranges: [lo, hi] normal, outside alarm range -> alarm.
const VITALS = [
  { key: "heart_rate_bpm", label: "Heart rate", unit: "bpm", digits: 0, ok: [50, 110], alarm: [40, 140] },
  { key: "spo2_pct", label: "SpO\u2082", unit: "%", digits: 0, ok: [94, 100.5], alarm: [90, 101] },
  { key: "body_temp_c", label: "Body temperature", unit: "\u00b0C", digits: 1, ok: [35.5, 37.8], alarm: [35.0, 38.5] },
  { key: "breathing_rate_bpm", label: "Breathing rate", unit: "/min", digits: 0, ok: [10, 24], alarm: [7, 30] },
  { key: "skin_conductance_us", label: "Skin conductance", unit: "\u00b5S", digits: 2 },
  { key: "skin_resistance_kohm", label: "Skin resistance", unit: "k\u03a9", digits: 0 },
  { key: "airflow", label: "Airflow", unit: "", digits: 2 },
  { key: "body_position", label: "Body position", unit: "", text: true },
];

const state = {
  token: sessionStorage.getItem(TOKEN_KEY),
  services: [], selected: null, abort: null, lastId: null,
  series: {}, rssi: [], dist: [], ecg: [], trail: { robot: [], target: [] },
  count: 0, lost: 0, lastSeq: null, times: [], alerts: [], alertState: {}, last: null, stale: false,
};

const $ = (id) => document.getElementById(id);
const el = (tag, cls, text) => { const e = document.createElement(tag); if (cls) e.className = cls; if (text !== undefined) e.textContent = text; return e; };

async function api(path) {
  const r = await fetch(path, { headers: { Authorization: "Bearer " + state.token }, cache: "no-store" });
  if (r.status === 401) { signOut("That token was not accepted."); throw new Error("unauthorized"); }
  if (!r.ok) throw new Error(path + ": HTTP " + r.status);
  return r.json();
}

// --- sign in / out -------------------------------------------------------------------------
$("login-form").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  state.token = $("token").value.trim();
  $("login-error").textContent = "";
  try {
    const h = await fetch("/health", { headers: { Authorization: "Bearer " + state.token } });
    if (h.status === 401) { $("login-error").textContent = "That token was not accepted."; return; }
    sessionStorage.setItem(TOKEN_KEY, state.token);
    start(await h.json());
  } catch (e) { $("login-error").textContent = "The Biospace does not answer."; }
});
$("logout").addEventListener("click", () => signOut(""));

function signOut(message) {
  sessionStorage.removeItem(TOKEN_KEY);
  state.token = null;
  if (state.abort) state.abort.abort();
  $("login").classList.remove("hidden");
  $("login-error").textContent = message;
  setConn("off", "offline");
}

function start(health) {
  $("login").classList.add("hidden");
  $("biospace-name").textContent = "\u00b7 Biospace " + health.biospace;
  refreshServices();
  setInterval(refreshServices, 2000);
}

function setConn(cls, text) { const c = $("conn"); c.className = "pill " + cls; c.textContent = text; }

// --- services ------------------------------------------------------------------------------
async function refreshServices() {
  if (!state.token) return;
  let services;
  try { services = await api("/v1/services"); } catch (e) { setConn("off", "Biospace unreachable"); return; }
  state.services = services;
  const box = $("services");
  box.replaceChildren();
  if (!services.length) box.append(el("p", "muted", "No sensor-data service yet."));
  for (const s of services) {
    const card = el("div", "svc");
    const head = el("div", "svc-head");
    head.append(el("span", "svc-name", s.node_id));
    head.append(el("span", "pill " + (s.stale ? "stale" : "on"), s.stale ? "stale" : "live"));
    card.append(head);
    card.append(el("div", "svc-where", (s.local ? "hosted here" : "via federation") + " \u00b7 Biospace " + s.biospace));
    for (const t of s.things || []) {
      const b = el("button", "thing");
      b.append(el("span", "", t.name || t.id), el("span", "muted small", t.id));
      if (state.selected && state.selected.sid === s.id && state.selected.thing === t.id) b.classList.add("selected");
      b.addEventListener("click", () => select(s, t));
      card.append(b);
    }
    box.append(card);
  }
  if (!state.selected) {
    const s = services.find((x) => (x.things || []).length);
    if (s) select(s, s.things[0]);
  } else {
    const s = services.find((x) => x.id === state.selected.sid);
    if (s) setStale(s.stale);
  }
}

function select(service, thing) {
  if (state.abort) state.abort.abort();
  Object.assign(state, { selected: { sid: service.id, thing: thing.id }, series: {}, rssi: [], dist: [], ecg: [],
    trail: { robot: [], target: [] }, count: 0, lost: 0, lastSeq: null, times: [], lastId: null, last: null });
  $("subject").textContent = thing.name || thing.id;
  $("subject-meta").textContent = "service " + service.id + " \u00b7 node " + service.node_id;
  buildVitals();
  loadHistory().finally(follow);
  refreshServicesMarks();
}

function refreshServicesMarks() {
  document.querySelectorAll(".thing").forEach((b) => b.classList.remove("selected"));
}

const base = () => "/v1/services/" + encodeURIComponent(state.selected.sid);

async function loadHistory() {
  const since = Date.now() / 1000 - WINDOW_S;
  try {
    const body = await api(base() + "/things/" + encodeURIComponent(state.selected.thing) + "/observations?since=" + since + "&limit=1000");
    for (const o of body.items) ingest(o, false);
    setStale(body.stale);
    render();
  } catch (e) { /* the stream fills in */ }
}

// --- the live stream (fetch streaming, SSE format) -----------------------------------------
async function follow() {
  const sel = state.selected;
  while (state.token && state.selected === sel) {
    const ctrl = new AbortController();
    state.abort = ctrl;
    const headers = { Authorization: "Bearer " + state.token };
    if (state.lastId !== null) headers["Last-Event-ID"] = String(state.lastId);
    try {
      const r = await fetch(base() + "/stream?thing=" + encodeURIComponent(sel.thing), { headers, signal: ctrl.signal, cache: "no-store" });
      if (r.status === 401) { signOut("That token was not accepted."); return; }
      if (!r.ok || !r.body) throw new Error("HTTP " + r.status);
      setConn("on", "live stream");
      const reader = r.body.getReader();
      const dec = new TextDecoder();
      let buf = "";
      for (;;) {
        const { value, done } = await reader.read();
        if (done) break;
        buf += dec.decode(value, { stream: true });
        let i;
        while ((i = buf.indexOf("\n\n")) >= 0) {
          handleEvent(buf.slice(0, i));
          buf = buf.slice(i + 2);
        }
      }
    } catch (e) {
      if (ctrl.signal.aborted) return;
    }
    setConn("stale", "reconnecting\u2026");
    await new Promise((res) => setTimeout(res, 1000));
  }
}

function handleEvent(block) {
  let event = "message", data = "";
  for (const line of block.split("\n")) {
    if (line.startsWith("event:")) event = line.slice(6).trim();
    else if (line.startsWith("data:")) data += line.slice(5).trim();
  }
  if (!data) return;
  const obj = JSON.parse(data);
  if (event === "observation") { ingest(obj, true); render(); }
  else if (event === "status") setStale(obj.stale);
}

function setStale(stale) {
  state.stale = !!stale;
  const f = $("freshness");
  if (state.last === null) { f.className = "pill off"; f.textContent = "no data"; return; }
  f.className = "pill " + (stale ? "stale" : "on");
  f.textContent = stale ? "node unreachable \u00b7 last known data" : "live";
}

// --- data ----------------------------------------------------------------------------------
function ingest(o, live) {
  if (state.lastId !== null && o.id <= state.lastId) return;
  state.lastId = o.id;
  state.last = o;
  state.count += 1;
  if (state.lastSeq !== null && o.seq > state.lastSeq + 1) state.lost += o.seq - state.lastSeq - 1;
  state.lastSeq = o.seq;
  const t = o.time;
  if (live) state.times.push(Date.now() / 1000);
  const r = o.readings || {};
  for (const v of VITALS) {
    if (v.text || typeof r[v.key] !== "number") continue;
    (state.series[v.key] = state.series[v.key] || []).push([t, r[v.key]]);
    if (live) checkAlert(v, r[v.key], t);
  }
  if (typeof o.rssi_dbm === "number") state.rssi.push([t, o.rssi_dbm]);
  if (Array.isArray(r.ecg_mv)) { state.ecg.push(...r.ecg_mv); state.ecg = state.ecg.slice(-600); }
  if (o.robot && o.target) state.dist.push([t, Math.hypot(o.robot.x - o.target.x, o.robot.y - o.target.y)]);
  if (o.robot) state.trail.robot.push([t, o.robot.x, o.robot.y]);
  if (o.target) state.trail.target.push([t, o.target.x, o.target.y]);
  const cut = t - WINDOW_S;
  for (const k in state.series) state.series[k] = state.series[k].filter((p) => p[0] >= cut);
  state.rssi = state.rssi.filter((p) => p[0] >= cut);
  state.dist = state.dist.filter((p) => p[0] >= cut);
  for (const k of ["robot", "target"]) state.trail[k] = state.trail[k].filter((p) => p[0] >= t - TRAIL_S);
  state.times = state.times.filter((x) => x >= Date.now() / 1000 - 10);
}

function level(v, x) {
  if (!v.ok) return "ok";
  if (x < v.alarm[0] || x > v.alarm[1]) return "alarm";
  if (x < v.ok[0] || x > v.ok[1]) return "warn";
  return "ok";
}

function checkAlert(v, x, t) {
  const lv = level(v, x);
  const before = state.alertState[v.key] || "ok";
  state.alertState[v.key] = lv;
  if (lv === before || lv === "ok") return;
  const when = new Date(t * 1000).toLocaleTimeString();
  const word = lv === "alarm" ? "ALARM" : "warning";
  state.alerts.unshift({ lv, text: when + " \u00b7 " + word + ": " + v.label + " " + x.toFixed(v.digits) + " " + v.unit });
  state.alerts = state.alerts.slice(0, 50);
  const ul = $("alerts");
  ul.replaceChildren(...state.alerts.map((a) => el("li", a.lv, a.text)));
  $("alert-count").textContent = String(state.alerts.length);
}

// --- drawing -------------------------------------------------------------------------------
function buildVitals() {
  const box = $("vitals");
  box.replaceChildren();
  for (const v of VITALS) {
    const card = el("div", "vital none");
    card.id = "v-" + v.key;
    const label = el("div", "vital-label");
    label.append(el("span", "", v.label), el("span", "range", v.ok ? v.ok[0] + "\u2013" + Math.floor(v.ok[1]) : ""));
    const value = el("div", "vital-value", "\u2014");
    value.append(el("span", "vital-unit", v.unit));
    card.append(label, value);
    if (!v.text) { const c = el("canvas"); c.height = 38; card.append(c); }
    box.append(card);
  }
}

function render() {
  const o = state.last;
  if (!o) return;
  const r = o.readings || {};
  for (const v of VITALS) {
    const card = $("v-" + v.key);
    if (!card) continue;
    const x = r[v.key];
    const value = card.querySelector(".vital-value");
    value.firstChild.nodeValue = x === undefined || x === null ? "\u2014" : v.text ? String(x) : x.toFixed(v.digits);
    card.className = "vital " + (typeof x === "number" ? level(v, x) : x ? "ok" : "none");
    const c = card.querySelector("canvas");
    if (c) spark(c, state.series[v.key] || [], v);
  }
  $("f-rssi").textContent = typeof o.rssi_dbm === "number" ? o.rssi_dbm.toFixed(1) + " dBm" : "\u2014";
  $("f-count").textContent = String(state.count);
  $("f-rate").textContent = state.times.length > 1 ? (state.times.length / 10).toFixed(1) + " /s" : "\u2014";
  $("f-seq").textContent = String(o.seq);
  $("f-lost").textContent = String(state.lost);
  $("f-lat").textContent = o.received && o.time ? Math.max(0, (o.received - o.time) * 1000).toFixed(0) + " ms" : "\u2014";
  $("f-pos").textContent = r.body_position || "\u2014";
  spark($("rssi"), state.rssi, { digits: 0, unit: "dBm", axis: true });
  spark($("dist"), state.dist, { digits: 0, unit: "m", axis: true, color: "#ff7b72" });
  drawEcg();
  drawFloor();
  setStale(state.stale);
}

function fit(canvas) {
  const dpr = window.devicePixelRatio || 1;
  const w = canvas.clientWidth, h = canvas.clientHeight || canvas.height;
  if (canvas.width !== Math.round(w * dpr)) { canvas.width = Math.round(w * dpr); canvas.height = Math.round(h * dpr); }
  const g = canvas.getContext("2d");
  g.setTransform(dpr, 0, 0, dpr, 0, 0);
  g.clearRect(0, 0, w, h);
  return [g, w, h];
}

function spark(canvas, pts, v) {
  const [g, w, h] = fit(canvas);
  if (pts.length < 2) return;
  const t1 = pts[pts.length - 1][0], t0 = t1 - WINDOW_S;
  let lo = Math.min(...pts.map((p) => p[1])), hi = Math.max(...pts.map((p) => p[1]));
  if (v.ok) { lo = Math.min(lo, v.ok[0]); hi = Math.max(hi, Math.min(v.ok[1], hi + (v.ok[1] - v.ok[0]))); }
  if (hi - lo < 1e-6) { hi += 1; lo -= 1; }
  const pad = 3, X = (t) => ((t - t0) / WINDOW_S) * w, Y = (y) => h - pad - ((y - lo) / (hi - lo)) * (h - 2 * pad);
  if (v.ok) {
    g.fillStyle = "#3fb95014";
    const a = Y(Math.min(v.ok[1], hi)), b = Y(Math.max(v.ok[0], lo));
    g.fillRect(0, a, w, b - a);
  }
  g.strokeStyle = v.color || "#4cc2ff"; g.lineWidth = 1.5; g.beginPath();
  pts.forEach((p, i) => (i ? g.lineTo(X(p[0]), Y(p[1])) : g.moveTo(X(p[0]), Y(p[1]))));
  g.stroke();
  if (v.axis) {
    g.fillStyle = "#8b98a5"; g.font = "10px sans-serif";
    g.fillText(hi.toFixed(0) + " " + v.unit, 2, 10); g.fillText(lo.toFixed(0) + " " + v.unit, 2, h - 2);
    g.textAlign = "right"; g.fillText("now", w - 2, h - 2); g.textAlign = "left";
  }
}

function drawEcg() {
  const c = $("ecg");
  const [g, w, h] = fit(c);
  g.strokeStyle = "#2a3541"; g.lineWidth = 1;
  for (let x = 0; x < w; x += 20) { g.beginPath(); g.moveTo(x, 0); g.lineTo(x, h); g.stroke(); }
  for (let y = 0; y < h; y += 20) { g.beginPath(); g.moveTo(0, y); g.lineTo(w, y); g.stroke(); }
  const s = state.ecg;
  if (s.length < 2) return;
  const lo = Math.min(...s, -0.5), hi = Math.max(...s, 1.2);
  g.strokeStyle = "#3fb950"; g.lineWidth = 1.6; g.beginPath();
  s.forEach((y, i) => { const X = (i / (s.length - 1)) * w, Y = h - 6 - ((y - lo) / (hi - lo)) * (h - 12); i ? g.lineTo(X, Y) : g.moveTo(X, Y); });
  g.stroke();
}

function drawFloor() {
  const c = $("floor");
  const [g, w, h] = fit(c);
  const all = state.trail.robot.concat(state.trail.target);
  if (!all.length) {
    g.fillStyle = "#8b98a5"; g.font = "13px sans-serif";
    g.fillText("This node reports no positions.", 16, 24);
    return;
  }
  const W = Math.max(HALL.w, ...all.map((p) => p[1] + 2)), H = Math.max(HALL.h, ...all.map((p) => p[2] + 2));
  const s = Math.min((w - 40) / W, (h - 30) / H), ox = 30, oy = 10;
  const X = (x) => ox + x * s, Y = (y) => oy + y * s;
  g.fillStyle = "#131a21"; g.fillRect(X(0), Y(0), W * s, H * s);
  g.strokeStyle = "#223040"; g.lineWidth = 1; g.fillStyle = "#8b98a5"; g.font = "10px sans-serif";
  for (let x = 0; x <= W; x += 5) { g.beginPath(); g.moveTo(X(x), Y(0)); g.lineTo(X(x), Y(H)); g.stroke(); g.fillText(String(x), X(x) - 4, Y(H) + 12); }
  for (let y = 0; y <= H; y += 5) { g.beginPath(); g.moveTo(X(0), Y(y)); g.lineTo(X(W), Y(y)); g.stroke(); g.fillText(String(y), 4, Y(y) + 3); }
  g.strokeStyle = "#5a6b7d"; g.lineWidth = 2; g.strokeRect(X(0), Y(0), HALL.w * s, HALL.h * s);
  const trail = (pts, color) => {
    if (!pts.length) return;
    g.strokeStyle = color; g.globalAlpha = 0.55; g.lineWidth = 2; g.beginPath();
    pts.forEach((p, i) => (i ? g.lineTo(X(p[1]), Y(p[2])) : g.moveTo(X(p[1]), Y(p[2]))));
    g.stroke(); g.globalAlpha = 1;
    const p = pts[pts.length - 1];
    g.fillStyle = color; g.beginPath(); g.arc(X(p[1]), Y(p[2]), 7, 0, 2 * Math.PI); g.fill();
    g.strokeStyle = "#0f1419"; g.lineWidth = 2; g.stroke();
  };
  trail(state.trail.target, "#ff7b72");
  trail(state.trail.robot, "#4cc2ff");
  const rb = state.trail.robot.at(-1), tg = state.trail.target.at(-1);
  if (rb && tg) {
    const d = Math.hypot(rb[1] - tg[1], rb[2] - tg[2]);
    g.setLineDash([4, 4]); g.strokeStyle = "#e6edf3"; g.lineWidth = 1; g.beginPath();
    g.moveTo(X(rb[1]), Y(rb[2])); g.lineTo(X(tg[1]), Y(tg[2])); g.stroke(); g.setLineDash([]);
    g.fillStyle = "#e6edf3"; g.font = "bold 12px sans-serif";
    g.fillText(d.toFixed(1) + " m", (X(rb[1]) + X(tg[1])) / 2 + 6, (Y(rb[2]) + Y(tg[2])) / 2 - 6);
    $("distance").textContent = "robot \u2194 person: " + d.toFixed(1) + " m \u00b7 robot (" + rb[1].toFixed(1) + ", " + rb[2].toFixed(1) + ") \u00b7 person (" + tg[1].toFixed(1) + ", " + tg[2].toFixed(1) + ")";
  }
}

setInterval(() => { $("clock").textContent = new Date().toLocaleTimeString(); }, 1000);
if (state.token) {
  fetch("/health", { headers: { Authorization: "Bearer " + state.token } }).then(async (r) => {
    if (r.ok) start(await r.json()); else signOut("");
  }).catch(() => signOut("The Biospace does not answer."));
}
