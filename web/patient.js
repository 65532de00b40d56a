// The patient view: the strain map for the current axial rotation, the unsafe zones on it, the patient's
// position and the guiding reference, redrawn every animation frame from the latest telemetry message.
//
// Data: GET /api/sessions/{id}/view (maps and zones; fetched again when the telemetry's zones_version
// changes) and the WebSocket /api/sessions/{id}/live (50 messages/s). Angles in degrees, strain in percent.
// window.cuffguardView exposes counters (frames, messages, ...) for the browser tests and for debugging.

import { api, ApiError, token, withLogin } from "/web/common.js";
import { startTraces, traceStats } from "/web/traces.js";
import { foxglovePanel, planPanel } from "/web/session_panels.js";

const sessionId = Number(location.pathname.split("/").filter(Boolean).pop());
const canvas = document.getElementById("map");
const ctx = canvas.getContext("2d");
// The map fills the window (fitCanvas): drawn in CSS pixels of size W x H, at the screen's pixel ratio; sizes of
// text and markers scale with it (unit()), so that they read from 2 m on a large screen as on a laptop.
let W = canvas.width;
let H = canvas.height;
let MARGIN = { left: 56, right: 16, top: 16, bottom: 44 };
const unit = () => Math.max(1, Math.min(W, H) / 620);

function fitCanvas() {
  const box = canvas.parentElement.getBoundingClientRect();
  const top = canvas.getBoundingClientRect().top + window.scrollY;
  const legend = document.querySelector(".legend").getBoundingClientRect().height || 24;
  const w = Math.max(320, Math.floor(box.width));
  const h = Math.max(300, Math.floor(window.innerHeight - (top - window.scrollY) - legend - 24));
  if (w === W && h === H && canvas.width === Math.round(w * devicePixelRatio)) return;
  W = w;
  H = h;
  const dpr = window.devicePixelRatio || 1;
  canvas.width = Math.round(W * dpr);
  canvas.height = Math.round(H * dpr);
  canvas.style.width = `${W}px`;
  canvas.style.height = `${H}px`;
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  const u = unit();
  MARGIN = { left: Math.round(64 * u), right: Math.round(16 * u), top: Math.round(16 * u), bottom: Math.round(56 * u) };
}
const TRAIL_S = 2.0;
const ENDED = new Set(["finished", "stopped", "safe_state", "failed"]);

const stats = {
  frames: 0, messages: 0, mapIndex: null, lastMap: null, zonesDrawn: 0, alpha: null, state: null, ended: false,
  error: null,
  drawMs: [], // the last frames' drawing times (performance.now), for bench/web.py
  latencyMs: [], // control process -> first frame that shows a message (its wall_ns against Date.now())
  frameMs: [], // the last intervals between animation frames (the whole page's work, the traces' included)
};
const KEEP = 600;
let lastDrawn = null;
window.cuffguardView = stats;
let pushTrace = null; // the clinician's live traces (web/traces.js): started with the controls, never for a patient
// the clinician's plan and Foxglove panels (web/session_panels.js): shown with the controls, never for a patient
const foxglove = foxglovePanel(document.getElementById("foxglove-panel"), sessionId);
let clinicianPanels = false;

let view = null; // the SessionView
let zonesVersion = null;
let latest = null; // the newest telemetry message
let trail = []; // [{t, pe, se, map}]
let mapImages = new Map(); // map index -> offscreen canvas (one pixel per grid point)
let session = null;

// ---- colours: below the threshold blue -> teal -> pale yellow; above it orange -> deep red --------------
const BELOW = [[27, 58, 92], [44, 165, 141], [233, 227, 140]];
const ABOVE = [[242, 140, 40], [178, 24, 43]];

function mix(stops, t) {
  t = Math.min(Math.max(t, 0), 1) * (stops.length - 1);
  const i = Math.min(Math.floor(t), stops.length - 2);
  const f = t - i;
  return stops[i].map((c, k) => Math.round(c + (stops[i + 1][k] - c) * f));
}

function colour(strain, threshold, top) {
  if (strain === null || !Number.isFinite(strain)) return [90, 90, 90];
  if (strain <= threshold) return mix(BELOW, strain / threshold);
  return mix(ABOVE, (strain - threshold) / Math.max(top - threshold, 1e-6));
}

// ---- geometry: PE to the right, SE up, the same pixels per degree on both axes ---------------------------
function frame() {
  const step = (a) => (a.length > 1 ? a[1] - a[0] : 4);
  const pe0 = view.pe_deg[0] - step(view.pe_deg) / 2;
  const pe1 = view.pe_deg[view.pe_deg.length - 1] + step(view.pe_deg) / 2;
  const se0 = view.se_deg[0] - step(view.se_deg) / 2;
  const se1 = view.se_deg[view.se_deg.length - 1] + step(view.se_deg) / 2;
  const w = W - MARGIN.left - MARGIN.right;
  const h = H - MARGIN.top - MARGIN.bottom;
  const s = Math.min(w / (pe1 - pe0), h / (se1 - se0));
  const left = MARGIN.left + (w - (pe1 - pe0) * s) / 2; // centred in the width it has
  const x = (pe) => left + (pe - pe0) * s;
  const y = (se) => MARGIN.top + (se1 - se) * s;
  return { pe0, pe1, se0, se1, s, x, y };
}

function threshold() {
  return view.threshold.overall_percent;
}

function mapImage(index) {
  if (mapImages.has(index)) return mapImages.get(index);
  const nPe = view.pe_deg.length;
  const nSe = view.se_deg.length;
  const off = document.createElement("canvas");
  off.width = nPe;
  off.height = nSe;
  const c = off.getContext("2d");
  const img = c.createImageData(nPe, nSe);
  const strain = view.strain_max[index];
  for (let j = 0; j < nPe; j++) {
    for (let k = 0; k < nSe; k++) {
      const [r, g, b] = colour(strain[j][k], threshold(), view.strain_top);
      const p = ((nSe - 1 - k) * nPe + j) * 4; // row 0 is the highest SE
      img.data[p] = r;
      img.data[p + 1] = g;
      img.data[p + 2] = b;
      img.data[p + 3] = 255;
    }
  }
  c.putImageData(img, 0, 0);
  mapImages.set(index, off);
  return off;
}

function drawEllipse(f, zone) {
  // inside: d^T A d < 1, A symmetric positive definite (degrees); semi-axes 1/sqrt(eigenvalues)
  const [[a, b], [, c]] = zone.A;
  const mean = (a + c) / 2;
  const root = Math.sqrt(((a - c) / 2) ** 2 + b * b);
  const l1 = mean + root;
  const l2 = Math.max(mean - root, 1e-12);
  const theta = 0.5 * Math.atan2(2 * b, a - c); // direction of the l1 eigenvector
  ctx.save();
  ctx.translate(f.x(zone.center[0]), f.y(zone.center[1]));
  ctx.scale(f.s, -f.s);
  ctx.rotate(theta);
  ctx.beginPath();
  ctx.ellipse(0, 0, 1 / Math.sqrt(l1), 1 / Math.sqrt(l2), 0, 0, 2 * Math.PI);
  ctx.restore();
  ctx.fillStyle = "rgba(230, 230, 230, 0.55)";
  ctx.fill();
  const u = unit();
  ctx.strokeStyle = "#000000"; // a black edge under the white dashes: visible on light and dark strain alike
  ctx.lineWidth = 4 * u;
  ctx.stroke();
  ctx.setLineDash([8 * u, 5 * u]);
  ctx.strokeStyle = "#ffffff";
  ctx.lineWidth = 2.5 * u;
  ctx.stroke();
  ctx.setLineDash([]);
}

function drawAxes(f) {
  const u = unit();
  ctx.fillStyle = "#c5d0db";
  ctx.strokeStyle = "rgba(255, 255, 255, 0.15)";
  ctx.font = `${Math.round(14 * u)}px system-ui, sans-serif`;
  ctx.textAlign = "center";
  for (let pe = Math.ceil(f.pe0 / 20) * 20; pe <= f.pe1; pe += 20) {
    ctx.fillText(`${pe}°`, f.x(pe), f.y(f.se0) + 18 * u);
  }
  ctx.fillText("plane of elevation", f.x((f.pe0 + f.pe1) / 2), f.y(f.se0) + 40 * u);
  ctx.textAlign = "right";
  for (let se = Math.ceil(f.se0 / 20) * 20; se <= f.se1; se += 20) {
    ctx.fillText(`${se}°`, f.x(f.pe0) - 6 * u, f.y(se) + 5 * u);
  }
  ctx.save();
  ctx.translate(f.x(f.pe0) - 48 * u, f.y((f.se0 + f.se1) / 2));
  ctx.rotate(-Math.PI / 2);
  ctx.textAlign = "center";
  ctx.fillText("shoulder elevation", 0, 0);
  ctx.restore();
}

function drawRangeOfMotion(f) {
  const [peLo, peHi] = view.range_of_motion.pe_deg;
  const [seLo, seHi] = view.range_of_motion.se_deg;
  ctx.fillStyle = "rgba(0, 0, 0, 0.55)";
  ctx.beginPath();
  ctx.rect(f.x(f.pe0), f.y(f.se1), f.x(f.pe1) - f.x(f.pe0), f.y(f.se0) - f.y(f.se1));
  ctx.rect(f.x(Math.max(peLo, f.pe0)), f.y(Math.min(seHi, f.se1)), f.x(Math.min(peHi, f.pe1)) - f.x(Math.max(peLo, f.pe0)),
    f.y(Math.max(seLo, f.se0)) - f.y(Math.min(seHi, f.se1)));
  ctx.fill("evenodd"); // dims what the range of motion excludes
}

function keep(list, value) {
  list.push(value);
  if (list.length > KEEP) list.shift();
}

function draw() {
  const t0 = performance.now();
  drawFrame();
  keep(stats.drawMs, performance.now() - t0);
  if (latest && latest !== lastDrawn && latest.wall_ns) keep(stats.latencyMs, Date.now() - latest.wall_ns / 1e6);
  lastDrawn = latest;
}

function drawFrame() {
  stats.frames += 1;
  ctx.clearRect(0, 0, W, H);
  if (!view) return;
  const f = frame();
  const index = latest && Number.isInteger(latest.map_index) ? latest.map_index : nearestMap(latest && latest.alpha);
  stats.mapIndex = index;
  ctx.imageSmoothingEnabled = false;
  ctx.drawImage(mapImage(index), f.x(f.pe0), f.y(f.se1), f.x(f.pe1) - f.x(f.pe0), f.y(f.se0) - f.y(f.se1));
  drawRangeOfMotion(f);
  ctx.save();
  ctx.beginPath();
  ctx.rect(f.x(f.pe0), f.y(f.se1), f.x(f.pe1) - f.x(f.pe0), f.y(f.se0) - f.y(f.se1));
  ctx.clip(); // zones and the trail stay on the map
  const zones = view.zones[index] || [];
  zones.forEach((z) => drawEllipse(f, z));
  stats.zonesDrawn = zones.length;
  drawTrail(f, index);
  ctx.restore();
  drawAxes(f);
  if (latest && latest.alpha) drawPose(f, latest);
}

function nearestMap(alpha) {
  const ar = alpha ? alpha[0] : 0;
  let best = 0;
  view.ar_deg.forEach((a, i) => {
    if (Math.abs(a - ar) < Math.abs(view.ar_deg[best] - ar)) best = i;
  });
  return best;
}

function drawTrail(f, index) {
  const points = trail.filter((p) => p.map === index);
  if (points.length < 2) return;
  ctx.strokeStyle = "rgba(255, 255, 255, 0.6)";
  ctx.lineWidth = 3 * unit();
  ctx.beginPath();
  points.forEach((p, i) => (i ? ctx.lineTo(f.x(p.pe), f.y(p.se)) : ctx.moveTo(f.x(p.pe), f.y(p.se))));
  ctx.stroke();
}

/** Stroke the current path twice: a wide black line under a narrower coloured one (readable on any strain). */
function outlined(colour, width) {
  ctx.strokeStyle = "#000000";
  ctx.lineWidth = width + 4 * unit();
  ctx.stroke();
  ctx.strokeStyle = colour;
  ctx.lineWidth = width;
  ctx.stroke();
}

function drawPose(f, m) {
  const [, pe, se] = m.alpha;
  const u = unit();
  const dot = 12 * u;
  if (m.unsafe && m.alpha_ref && !(session && session.mode === "transparent")) {  // no reference to show there
    const [, peRef, seRef] = m.alpha_ref;
    const ring = 22 * u; // larger than the dot: both stay visible when they are close
    ctx.beginPath();
    ctx.moveTo(f.x(pe), f.y(se));
    ctx.lineTo(f.x(peRef), f.y(seRef));
    outlined("#ffd54f", 4 * u);
    ctx.beginPath();
    ctx.arc(f.x(peRef), f.y(seRef), ring, 0, 2 * Math.PI);
    outlined("#ffd54f", 5 * u); // the guiding reference: the closest safe pose, a ring to move into
  }
  ctx.beginPath();
  if (m.unsafe) {
    // guided: a diamond, not only another colour
    ctx.moveTo(f.x(pe), f.y(se) - dot * 1.3);
    ctx.lineTo(f.x(pe) + dot * 1.3, f.y(se));
    ctx.lineTo(f.x(pe), f.y(se) + dot * 1.3);
    ctx.lineTo(f.x(pe) - dot * 1.3, f.y(se));
    ctx.closePath();
  } else ctx.arc(f.x(pe), f.y(se), dot, 0, 2 * Math.PI);
  ctx.fillStyle = m.unsafe ? "#ff7043" : "#ffffff";
  ctx.fill();
  ctx.strokeStyle = "#000000";
  ctx.lineWidth = 3 * u;
  ctx.stroke();
}

let lastFrame = null;
function loop(now) {
  if (lastFrame !== null) keep(stats.frameMs, now - lastFrame);
  lastFrame = now;
  draw();
  requestAnimationFrame(loop);
}

// ---- readouts ------------------------------------------------------------------------------------------
function setText(id, text) {
  const el = document.getElementById(id);
  if (el.textContent !== text) el.textContent = text;
}

function updateReadout(m) {
  const banner = document.getElementById("banner");
  if (stats.ended) return;
  if (m.alpha) {
    const index = Number.isInteger(m.map_index) ? m.map_index : nearestMap(m.alpha);
    stats.lastMap = index;
    setText("ar", `${m.alpha[0].toFixed(0)}° (map ${view.ar_deg[index]}°)`);
    setText("pe", `${m.alpha[1].toFixed(0)}°`);
    setText("se", `${m.alpha[2].toFixed(0)}°`);
  }
  if (Number.isFinite(m.strain)) setText("strain", `${m.strain.toFixed(2)} %`);
  // the state in words and a symbol, not by colour alone
  // a shoulder registration (mode transparent) never guides: say so, never "guiding you back"
  const registering = session && session.mode === "transparent";
  let text = registering ? "Shoulder registration: the robot does not guide; your arm is moved for you" : "✓ Safe: move freely";
  let kind = "safe";
  if (m.state === "paused") [text, kind] = ["❚❚ Paused", "stopped"];
  else if (m.state === "holding") [text, kind] = ["■ Holding still (safe state)", "stopped"];
  else if (m.state === "stopped") [text, kind] = ["■ Stopped", "stopped"];
  else if (m.unsafe && registering) [text, kind] = [`⚠ In an unsafe zone, not guided (shoulder registration)${reasonText(m.reason)}`, "unsafe"];
  else if (m.unsafe) [text, kind] = [`⚠ Guiding you back to a safe pose${reasonText(m.reason)}`, "unsafe"];
  banner.className = `banner ${kind}`;
  setText("banner", text);
}

const ANGLE_WORDS = { AR: "axial rotation", PE: "plane of elevation", SE: "shoulder elevation" };

/** Why the arm is guided (the telemetry's reason): the zone's tendon, or the range limit passed. */
function reasonText(reason) {
  if (!reason) return "";
  const parts = [];
  if (reason.zone && reason.tendon) parts.push(`strain zone: ${reason.tendon.replace("_", " ")}`);
  else if (reason.zone) parts.push("strain zone");
  (reason.range || []).forEach((r) =>
    parts.push(`range limit: ${ANGLE_WORDS[r.angle] || r.angle} ${r.side === "low" ? "below" : "above"} ${r.limit_deg}°`),
  );
  return parts.length ? ` (${parts.join("; ")})` : "";
}

function showEnded(row) {
  stats.ended = true;
  document.getElementById("controls").hidden = true; // nothing left to command
  foxglove.show(null); // its log now, not live
  const banner = document.getElementById("banner");
  banner.className = "banner stopped";
  banner.textContent = `Session ended: ${row.status}${row.reason ? ` (${row.reason})` : ""}`;
  setText("connection", "ended");
}

function drawLegend() {
  const legend = document.getElementById("legend");
  const c = legend.getContext("2d");
  const top = Math.max(view.strain_top, threshold() * 1.01);
  for (let x = 0; x < legend.width; x++) {
    const [r, g, b] = colour((x / (legend.width - 1)) * top, threshold(), top);
    c.fillStyle = `rgb(${r},${g},${b})`;
    c.fillRect(x, 0, 1, legend.height);
  }
  const tx = Math.round((threshold() / top) * (legend.width - 1));
  c.fillStyle = "#ffffff";
  c.fillRect(tx - 1, 0, 2, legend.height);
  setText("legend-text", `0 … ${top.toFixed(1)} %  (white mark: threshold ${threshold()} %)`);
  const per = view.threshold.per_tendon_percent || {};
  const extra = Object.entries(per).map(([t, v]) => `${t} ${v} %`).join(", ");
  setText("threshold", `${threshold()} %${extra ? ` (${extra})` : ""}`);
}

async function loadView() {
  view = await api(`/api/sessions/${sessionId}/view`);
  mapImages = new Map();
  drawLegend();
}

// ---- telemetry -----------------------------------------------------------------------------------------
function onMessage(m) {
  stats.messages += 1;
  stats.state = m.state;
  lastMessageAt = performance.now();
  if (stats.stale) {
    stats.stale = false;
    setText("connection", "live");
  }
  if (m.zones_version !== undefined && zonesVersion !== null && m.zones_version !== zonesVersion) {
    loadView().catch((e) => (stats.error = e.message)); // a threshold change: new zones
  }
  if (m.zones_version !== undefined) zonesVersion = m.zones_version;
  latest = m;
  stats.alpha = m.alpha || null;
  if (m.alpha) {
    const index = Number.isInteger(m.map_index) ? m.map_index : nearestMap(m.alpha);
    trail.push({ t: m.t, pe: m.alpha[1], se: m.alpha[2], map: index });
    while (trail.length && trail[0].t < m.t - TRAIL_S) trail.shift();
  }
  updateReadout(m);
  updateControls(m.state, true);
  if (stats.messages === 1 && clinicianPanels && session.status === "created") refreshSession(); // started since
  if (pushTrace) pushTrace(m);
}

// ---- no data: the control process sends 50 messages a second (paused and holding too). When they stop (a frozen
// control process, a lost relay) the last state must not stay on the screen as if live ("Safe", "Guiding").
const STALE_MS = 1000;
let lastMessageAt = null; // performance.now() of the newest message; null before the first
stats.stale = false;

function checkStale() {
  if (stats.ended || lastMessageAt === null) return;
  const ageMs = performance.now() - lastMessageAt;
  if (ageMs <= STALE_MS) return;
  stats.stale = true;
  const banner = document.getElementById("banner");
  banner.className = "banner unsafe";
  setText("banner", `⚠ No data from the robot for ${Math.floor(ageMs / 1000)} s: this screen is not up to date`);
  setText("connection", "no data");
}
setInterval(checkStale, 250);

// ---- the clinician's controls: Pause / Resume / Stop and the session's threshold (API calls, audited there) --
let controlsShown = false;

// A Pause or Resume the API took, until the telemetry shows the robot in that state: telemetry sent before the
// control process took the command must not flip the button back (a click on a button that just moved is lost).
let commanded = null; // { state, at } (performance.now(), ms)
const COMMAND_CONFIRM_MS = 3000;

function updateControls(state, fromTelemetry = false) {
  if (!controlsShown || stats.ended) return;
  if (fromTelemetry && commanded) {
    if (state !== commanded.state && performance.now() - commanded.at < COMMAND_CONFIRM_MS) return;
    commanded = null;
  }
  const paused = state === "paused";
  document.getElementById("pause").hidden = paused;
  document.getElementById("resume").hidden = !paused;
}

async function command(button, what) {
  const box = document.getElementById("controls-error");
  box.textContent = "";
  button.disabled = true;
  try {
    const row = await api(`/api/sessions/${sessionId}/${what}`, { method: "POST" });
    if (what !== "stop") commanded = { state: row.status, at: performance.now() };
    updateControls(row.status); // at once; the telemetry's state follows
  } catch (e) {
    box.textContent = `${what}: ${e.message}`;
  } finally {
    button.disabled = false;
  }
}

/** The session record again (its status, whether it is served live): the Foxglove panel follows it. */
async function refreshSession() {
  session = await api(`/api/sessions/${sessionId}`);
  if (clinicianPanels && !stats.ended) foxglove.show(session);
  return session;
}

async function offerControls() {
  const me = await api("/api/users/me");
  if (!["clinician", "service"].includes(me.role)) return;
  clinicianPanels = true;
  planPanel(document.getElementById("plan-panel"), stats).show(session)
    .catch((e) => (document.getElementById("plan-how").textContent = `The plan could not be read: ${e.message}`));
  if (stats.ended) return;
  foxglove.show(session);
  controlsShown = true;
  document.getElementById("controls").hidden = false;
  stats.traces = traceStats;
  document.getElementById("main").classList.add("clinician"); // a compact readout beside the traces (traces.css)
  startTraces(document.getElementById("traces"), view)
    .then((push) => (pushTrace = push))
    .catch((e) => (traceStats.error = e.message));
  for (const what of ["stop", "pause", "resume"]) {
    const button = document.getElementById(what);
    button.onclick = () => command(button, what);
  }
  const form = document.getElementById("session-threshold-form");
  form.overall_percent.value = String(view.threshold.overall_percent);
  form.onsubmit = async (event) => {
    event.preventDefault();
    const box = document.getElementById("controls-error");
    box.textContent = "";
    const body = { overall_percent: Number(form.overall_percent.value), per_tendon_percent: view.threshold.per_tendon_percent || {} };
    try {
      await api(`/api/sessions/${sessionId}/threshold`, { method: "PUT", json: body });
    } catch (e) {
      box.textContent = `threshold: ${e.message}`;
    }
  };
  updateControls(session.status);
}

function connect() {
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  const ws = new WebSocket(`${scheme}://${location.host}/api/sessions/${sessionId}/live?token=${encodeURIComponent(token())}`);
  ws.onopen = () => setText("connection", "live");
  ws.onmessage = (event) => onMessage(JSON.parse(event.data));
  ws.onclose = async (event) => {
    setText("connection", "reconnecting…");
    try {
      await refreshSession();
    } catch (e) {
      stats.error = e.message;
      setText("connection", e.message);
      if (e instanceof ApiError && e.status === 401) location.reload();
      return;
    }
    if (ENDED.has(session.status)) {
      showEnded(session);
      return;
    }
    setTimeout(connect, event.code === 1008 ? 3000 : 500);
  };
}

// ---- the 3D strain-sphere view (viser, through the API: /api/sessions/ID/viewer/), shown on request ----------
async function offer3d() {
  const status = await api("/api/viewer");
  if (!status.available) return;
  const button = document.getElementById("show3d");
  const panel = document.getElementById("view3d");
  const show = (on) => {
    panel.hidden = !on;
    button.textContent = on ? "Hide the 3D view" : "Show the 3D view";
    const frame = document.getElementById("frame3d");
    // an iframe sends no Authorization header: the token goes once in the query, the server keeps it in a
    // cookie for this path (for the page's WebSocket)
    if (on && !frame.src) frame.src = `/api/sessions/${sessionId}/viewer/?token=${encodeURIComponent(token())}`;
    localStorage.setItem("cuffguard.show3d", on ? "1" : "");
  };
  button.hidden = false;
  button.onclick = () => show(panel.hidden);
  show(localStorage.getItem("cuffguard.show3d") === "1");
}

async function start() {
  session = await api(`/api/sessions/${sessionId}`);
  setText("title", `Session ${sessionId}, patient ${session.patient_id}`);
  document.getElementById("back").href = `/?patient=${session.patient_id}`;
  await loadView();
  document.getElementById("main").hidden = false;
  fitCanvas();
  window.addEventListener("resize", fitCanvas);
  setInterval(fitCanvas, 500); // the controls and a longer banner move the map down: fit it again
  requestAnimationFrame(loop);
  if (ENDED.has(session.status)) showEnded(session);
  else connect();
  offerControls().catch((e) => (stats.error = `controls: ${e.message}`));
  offer3d().catch((e) => (stats.error = `3D view: ${e.message}`));
}

withLogin(document.getElementById("login"), start).catch((e) => {
  stats.error = e.message;
  setText("connection", e.message);
});
