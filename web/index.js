// The clinician dashboard: patients (list, new), one patient's threshold (set, history), zone preview, a new
// session (mode, stiffness, the simulated patient) and its sessions (patient view, pause, resume, stop, log,
// summary). Every action is a call of the REST API (/docs); errors show the server's message where they happen.

import { api, logout, token, withLogin } from "/web/common.js";

const TENDONS = ["supraspinatus", "infraspinatus", "subscapularis", "teres_minor"];
let patients = [];
let selected = null; // the open patient's record

const $ = (selector, root = document) => root.querySelector(selector);

function el(tag, text, attrs = {}) {
  const e = document.createElement(tag);
  if (text !== undefined && text !== null) e.textContent = text;
  Object.entries(attrs).forEach(([k, v]) => e.setAttribute(k, v));
  return e;
}

function row(cells) {
  const tr = el("tr");
  cells.forEach((c) => {
    const td = el("td");
    if (c instanceof Node) td.append(c);
    else td.textContent = c;
    tr.append(td);
  });
  return tr;
}

/** A button that runs `action`, shows its error in `errorBox` (default: the page's), then refreshes. */
function button(text, action, errorBox = null) {
  const b = el("button", text, { type: "button" });
  b.onclick = () => run(b, action, errorBox);
  return b;
}

async function run(control, action, errorBox = null) {
  const box = errorBox || $("#error");
  control.disabled = true;
  box.textContent = "";
  try {
    await action();
  } catch (e) {
    box.textContent = e.message;
  } finally {
    control.disabled = false;
    refresh().catch((e) => ($("#error").textContent = e.message));
  }
}

/** Submit handler of a form: `action(FormData)`; errors in the form's own .error. */
function onSubmit(form, action) {
  form.onsubmit = (event) => {
    event.preventDefault();
    run($("button[type=submit]", form), () => action(new FormData(form)), $(".error", form));
  };
}

function numberOrNull(value) {
  return value === null || value === "" ? null : Number(value);
}

function thresholdText(t) {
  if (!t) return "none";
  const per = Object.entries(t.per_tendon_percent || {}).map(([k, v]) => `${k} ${v}`);
  return `${t.overall_percent} %${per.length ? ` (${per.join(", ")})` : ""}`;
}

// ---- patients ------------------------------------------------------------------------------------------
async function refreshPatients() {
  patients = await api("/api/patients");
  $("#patients tbody").replaceChildren(
    ...patients.map((p) =>
      row([String(p.id), p.name, p.affected_side, thresholdText(p.threshold), button("Open", () => openPatient(p.id))]),
    ),
  );
}

onSubmit($("#patient-form"), async (data) => {
  const p = data.get("p_base_shoulder_m").split(/[ ,;]+/).filter(Boolean).map(Number);
  if (p.length !== 3 || p.some((v) => !Number.isFinite(v))) throw new Error("shoulder position: three numbers x, y, z in m");
  const body = {
    name: data.get("name"),
    upper_arm_length_m: Number(data.get("upper_arm_length_m")),
    body_mass_kg: Number(data.get("body_mass_kg")),
    affected_side: data.get("affected_side"),
    p_base_shoulder_m: p,
    notes: data.get("notes") || "",
  };
  const overall = numberOrNull(data.get("overall_percent"));
  if (overall !== null) body.threshold = { overall_percent: overall };
  const created = await api("/api/patients", { method: "POST", json: body });
  $("#patient-form").reset();
  $("#new-patient").open = false;
  await refreshPatients();
  await openPatient(created.id);
});

// ---- one patient -----------------------------------------------------------------------------------------
async function openPatient(id) {
  selected = await api(`/api/patients/${id}`);
  const p = selected;
  $("#patient").hidden = false;
  $("#patient-title").textContent = `${p.name} (patient ${p.id})`;
  $("#patient-details").textContent =
    `${p.affected_side} shoulder; upper arm ${p.upper_arm_length_m} m; ${p.body_mass_kg} kg; shoulder at ` +
    `[${p.p_base_shoulder_m.join(", ")}] m in the robot frame. ${p.notes || ""}`;
  const form = $("#threshold-form");
  form.overall_percent.value = p.threshold ? p.threshold.overall_percent : "";
  TENDONS.forEach((t) => (form[t].value = (p.threshold && p.threshold.per_tendon_percent[t]) || ""));
  form.reason.value = "";
  fillEditForm(p);
  await Promise.all([refreshHistory(), refreshSessions(), refreshMaps()]);
  await preview().catch((e) => ($(".error", $("#zones-form")).textContent = e.message));
  $("#patient").scrollIntoView({ behavior: "instant", block: "start" });
}

async function refreshHistory() {
  if (!selected) return;
  const history = await api(`/api/patients/${selected.id}/threshold/history`);
  $("#threshold-history").replaceChildren(
    ...history.reverse().map((h) =>
      el("li", `${h.changed_at.replace("T", " ").slice(0, 16)} ${h.changed_by}: ${thresholdText(h.old)} → ` +
        `${thresholdText(h.new)}${h.reason ? ` (${h.reason})` : ""}`),
    ),
  );
}

onSubmit($("#threshold-form"), async (data) => {
  const per = {};
  TENDONS.forEach((t) => {
    const v = numberOrNull(data.get(t));
    if (v !== null) per[t] = v;
  });
  const body = { overall_percent: Number(data.get("overall_percent")), per_tendon_percent: per, reason: data.get("reason") };
  await api(`/api/patients/${selected.id}/threshold`, { method: "PUT", json: body });
  await openPatient(selected.id);
});

// ---- profile and range of motion ------------------------------------------------------------------------
function parseNumbers(text, count, what) {
  const values = String(text).split(/[ ,;]+/).filter(Boolean).map(Number);
  if (values.length !== count || values.some((v) => !Number.isFinite(v))) {
    throw new Error(`${what}: ${count} numbers, separated by commas`);
  }
  return values;
}

function fillEditForm(p) {
  const f = $("#edit-form");
  ["name", "upper_arm_length_m", "body_mass_kg", "affected_side", "notes"].forEach((k) => (f[k].value = p[k]));
  f.p_base_shoulder_m.value = p.p_base_shoulder_m.join(", ");
  ["ar_deg", "pe_deg", "se_deg"].forEach((k) => {
    const r = p.range_of_motion[k];
    f[k].value = `${r.low}, ${r.high}`;
  });
}

onSubmit($("#edit-form"), async (data) => {
  const range = (k, what) => {
    const [low, high] = parseNumbers(data.get(k), 2, what);
    return { low, high };
  };
  const body = {
    name: data.get("name"),
    upper_arm_length_m: Number(data.get("upper_arm_length_m")),
    body_mass_kg: Number(data.get("body_mass_kg")),
    affected_side: data.get("affected_side"),
    p_base_shoulder_m: parseNumbers(data.get("p_base_shoulder_m"), 3, "shoulder position"),
    range_of_motion: { ar_deg: range("ar_deg", "AR range"), pe_deg: range("pe_deg", "PE range"), se_deg: range("se_deg", "SE range") },
    notes: data.get("notes") || "",
  };
  await api(`/api/patients/${selected.id}`, { method: "PATCH", json: body });
  await openPatient(selected.id);
});

// ---- strain maps: the list, generation jobs (progress over the job's WebSocket), import ------------------
function axisText(a) {
  return `${a.first_deg}..${a.last_deg} step ${a.step_deg}`;
}

async function refreshMaps() {
  if (!selected) return;
  const maps = await api(`/api/patients/${selected.id}/maps`);
  $("#maps tbody").replaceChildren(
    ...maps.reverse().map((m) => {
      const actions = el("span");
      actions.append(
        button("Download", () => downloadFile(`/api/patients/${selected.id}/maps/${m.id}/file`, m.label || `maps-${m.id}.npz`)),
        button("Delete", () => api(`/api/patients/${selected.id}/maps/${m.id}`, { method: "DELETE" }).then(refreshMaps)),
      );
      return row([String(m.id), m.label, m.levels.map((l) => l.activation).join(", "),
        `AR ${axisText(m.grid.ar)}, PE ${axisText(m.grid.pe)}, SE ${axisText(m.grid.se)}`,
        String(m.levels.map((l) => l.invalid_poses).reduce((a, b) => Math.max(a, b), 0)),
        m.created_at.replace("T", " ").slice(0, 16), actions]);
    }),
  );
  const select = $("#session-form").map_id;
  select.replaceChildren(...maps.map((m) => el("option", `${m.id}: ${m.label}`, { value: String(m.id) })));
}

function followJob(job) {
  const box = $("#job");
  box.hidden = false;
  const show = (j) => {
    $("#job-progress").value = j.progress;
    $("#job-text").textContent = `job ${j.id}: ${j.status}, ${j.progress_done} of ${j.progress_total || "?"} poses` +
      (j.error ? ` (${j.error})` : "");
  };
  show(job);
  return new Promise((resolve) => {
    const scheme = location.protocol === "https:" ? "wss" : "ws";
    const ws = new WebSocket(`${scheme}://${location.host}/api/jobs/${job.id}/live?token=${encodeURIComponent(token())}`);
    let last = job;
    ws.onmessage = (event) => {
      last = JSON.parse(event.data);
      show(last);
    };
    ws.onclose = () => resolve(last);
  });
}

onSubmit($("#generate-form"), async (data) => {
  const step = Number(data.get("step"));
  const activations = String(data.get("activations")).split(/[ ,;]+/).filter(Boolean).map(Number);
  if (!activations.length || activations.some((a) => !(a >= 0 && a <= 1))) throw new Error("activation levels: numbers in 0..1");
  // the thesis's ranges in whole steps: 4 deg gives the reference grid (PE to 156, SE to 140), 6 deg the full ranges
  const stop = { 4: { pe: 156, se: 140 }, 6: { pe: 160, se: 144 } }[step];
  const body = {
    ar: { start_deg: -90, stop_deg: 90, step_deg: step },
    pe: { start_deg: -20, stop_deg: stop.pe, step_deg: step },
    se: { start_deg: 0, stop_deg: stop.se, step_deg: step },
    activations,
    scale_to_patient: data.get("scale") === "on",
    workers: Number(data.get("workers")),
  };
  const job = await api(`/api/patients/${selected.id}/maps/generate`, { method: "POST", json: body });
  const done = await followJob(job);
  if (done.status !== "succeeded") throw new Error(`job ${done.id} ${done.status}${done.error ? `: ${done.error}` : ""}`);
  await refreshMaps();
});

onSubmit($("#upload-form"), async (data) => {
  await api(`/api/patients/${selected.id}/maps`, { method: "POST", body: data });
  $("#upload-form").reset();
  await refreshMaps();
});

// ---- zone preview ----------------------------------------------------------------------------------------
async function preview() {
  if (!selected) return;
  const form = $("#zones-form");
  const ar = Number(form.ar.value);
  $("#zones-ar-value").textContent = `${ar}°`;
  const query = new URLSearchParams({ ar: String(ar) });
  if (form.threshold.value) query.set("threshold", form.threshold.value);
  const summaryQuery = new URLSearchParams(form.threshold.value ? { threshold: form.threshold.value } : {});
  const [zones, png] = await Promise.all([
    api(`/api/patients/${selected.id}/zones?${summaryQuery}`),
    api(`/api/patients/${selected.id}/zones.png?${query}`, { blob: true }),
  ]);
  const image = $("#zones-image");
  if (image.src) URL.revokeObjectURL(image.src);
  image.src = URL.createObjectURL(png);
  const map = zones.maps.reduce((best, m) => (Math.abs(m.ar_deg - ar) < Math.abs(best.ar_deg - ar) ? m : best), zones.maps[0]);
  $("#zones-summary").textContent =
    `${zones.zone_count} zones on the ${zones.maps.length} maps the range of motion reaches at ` +
    `${thresholdText(zones.threshold)}; ${map ? map.zones.length : 0} on the map at AR ${map ? map.ar_deg : ar}°.` +
    (zones.warning ? ` Warning: ${zones.warning}` : "");
}

onSubmit($("#zones-form"), () => preview());
$("#zones-form").ar.oninput = () => ($("#zones-ar-value").textContent = `${$("#zones-form").ar.value}°`);
$("#zones-form").ar.onchange = () => preview().catch((e) => ($(".error", $("#zones-form")).textContent = e.message));

// ---- sessions --------------------------------------------------------------------------------------------
function showModeFields() {
  const mode = $("#session-form").mode.value;
  document.querySelectorAll("#session-form [data-mode]").forEach((label) => (label.hidden = label.dataset.mode !== mode));
}
$("#session-form").mode.onchange = showModeFields;
showModeFields();

onSubmit($("#session-form"), async (data) => {
  const body = {
    patient_id: selected.id,
    map_id: numberOrNull(data.get("map_id")),
    mode: data.get("mode"),
    scenario: data.get("scenario"),
    duration_s: Number(data.get("duration_s")),
    rate_hz: Number(data.get("rate_hz")),
    realtime: data.get("realtime") === "on",
    stiffness: {},
  };
  if (body.mode === "fixed_ar") body.mode_ar_deg = Number(data.get("mode_ar_deg"));
  if (body.mode === "fixed_position") {
    body.mode_pe_deg = Number(data.get("mode_pe_deg"));
    body.mode_se_deg = Number(data.get("mode_se_deg"));
  }
  ["k_high_pos", "k_high_rot", "k_low_pos", "k_low_rot"].forEach((k) => {
    const v = numberOrNull(data.get(k));
    if (v !== null) body.stiffness[k] = v;
  });
  const created = await api("/api/sessions", { method: "POST", json: body });
  await api(`/api/sessions/${created.id}/start`, { method: "POST" });
  location.href = `/patient/${created.id}`;
});

async function downloadFile(path, name) {
  // the API needs the bearer token, which a plain link cannot send: fetch the file, then save the blob
  const url = URL.createObjectURL(await api(path, { blob: true }));
  el("a", "", { href: url, download: name }).click();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}

const download = (sessionId) => downloadFile(`/api/sessions/${sessionId}/log`, `cuffguard-session-${sessionId}.mcap`);

async function showSummary(sessionId) {
  const s = await api(`/api/sessions/${sessionId}/summary`);
  const torque = Object.entries(s.max_shoulder_torque_nm).map(([k, v]) => `${k} ${v.toFixed(2)}`).join(", ");
  const rom = Object.entries(s.range_of_motion_deg).map(([k, v]) => `${k} ${v.map((x) => x.toFixed(0)).join("..")}`).join(", ");
  const box = $("#summary");
  box.hidden = false;
  box.textContent = [
    `Session ${sessionId}${s.complete ? "" : " (so far)"}: ${s.duration_s.toFixed(1)} s, ${s.ticks} ticks, ` +
      `${s.deadline_misses} deadline misses, scheduling ${s.scheduling || "?"}`,
    `unsafe ${(100 * s.fraction_unsafe).toFixed(1)} % of the time (${s.time_unsafe_s.toFixed(1)} s); ` +
      `highest strain ${s.max_strain_percent.toFixed(2)} %`,
    `largest shoulder torques (Nm): ${torque}`,
    `range of motion covered (deg): ${rom}`,
    `safe-state entries: ${s.safe_state_entries.length ? s.safe_state_entries.join("; ") : "none"}; ` +
      `stopped by: ${s.stop_reason || "(running)"}`,
  ].join("\n");
}

let shownSessions = "";

async function refreshSessions() {
  if (!selected) return;
  const sessions = await api(`/api/sessions?patient_id=${selected.id}`);
  // re-render only on a change: a row replaced under the pointer loses the click (mousedown on the old
  // button, mouseup on the new one), which the 3 s refresh did to Pause and Stop
  const key = JSON.stringify([selected.id, sessions.map((s) => [s.id, s.status, s.reason, s.threshold])]);
  if (key === shownSessions) return;
  shownSessions = key;
  $("#sessions tbody").replaceChildren(
    ...sessions.reverse().map((s) => {
      const actions = el("span");
      actions.append(el("a", "patient view", { href: `/patient/${s.id}` }), " ");
      const post = (what) => () => api(`/api/sessions/${s.id}/${what}`, { method: "POST" });
      if (s.status === "running") actions.append(button("Pause", post("pause")));
      if (s.status === "paused") actions.append(button("Resume", post("resume")));
      if (["running", "paused"].includes(s.status)) actions.append(button("Stop", post("stop")));
      if (s.status !== "created") {
        actions.append(button("Download log", () => download(s.id)), button("Summary", () => showSummary(s.id)));
      }
      const tr = row([String(s.id), s.status + (s.reason ? `: ${s.reason}` : ""), s.mode, thresholdText(s.threshold),
        s.created_at.replace("T", " ").slice(0, 19), actions]);
      tr.dataset.session = String(s.id);
      return tr;
    }),
  );
}

async function refresh() {
  await refreshPatients();
  await refreshSessions();
}

async function start() {
  const me = await api("/api/users/me");
  $("#user").textContent = `${me.username} (${me.role})`;
  const out = $("#logout");
  out.hidden = false;
  out.onclick = logout;
  $("#main").hidden = false;
  if (me.role === "patient") {
    // a patient account reads only its own record and sessions: no dashboard, a pointer to its screen
    $("#clinician").hidden = true;
    $("#for-patients").hidden = false;
    const own = await api("/api/patients");
    $("#patient-greeting").textContent = own.length ? `Hello, ${own[0].name}` : "Hello";
    return;
  }
  await refreshPatients();
  const wanted = Number(new URLSearchParams(location.search).get("patient")) || (patients[0] && patients[0].id);
  if (wanted) await openPatient(wanted);
  setInterval(() => refreshSessions().catch((e) => ($("#error").textContent = e.message)), 3000);
}

withLogin($("#login"), start).catch((e) => {
  $("#error").textContent = e.message;
});
