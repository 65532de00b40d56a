// The clinician dashboard: patients (list, new), one patient's threshold (set, history), zone preview, a new
// session (mode, stiffness, the simulated patient) and its sessions (patient view, pause, resume, stop, log,
// summary). Every action is a call of the REST API (/docs); errors show the server's message where they happen.

import { api, clinicZoneName, formatTime, logout, setClinicZone, token, withLogin } from "/web/common.js";
import { accountsPanel, ownPasswordForm } from "/web/accounts.js";
import { auditPanel } from "/web/audit.js";
import { registrationPanel, registrationText } from "/web/registration.js";
import { patientList } from "/web/patient_list.js";
import { showPatientHome } from "/web/patient_home.js";
import { plansPanel } from "/web/plans.js";
import { followSections } from "/web/sections_nav.js";

let options = null; // GET /api/options: the names and bounds the server validates with (applyOptions)
let selected = null; // the open patient's record

const $ = (selector, root = document) => root.querySelector(selector);
// the shoulder registration panel (web/registration.js): after an acceptance the profile is shown anew
const registration = registrationPanel($("#registration"), { onAccepted: (p) => openPatient(p.id) });
// the therapy plans of the open patient (web/plans.js), built from the options once they are loaded
const plans = plansPanel($("#plans"), { options: () => options });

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

/** Give `node` (a button) or every button in it an accessible name of its own: "Delete" -> "Delete session 3",
 * so that a screen reader's list of buttons tells the rows apart. The visible text is unchanged. */
function named(node, what) {
  const buttons = node instanceof HTMLButtonElement ? [node] : [...node.querySelectorAll("button")];
  buttons.forEach((b) => b.setAttribute("aria-label", `${b.textContent} ${what}`));
  return node;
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

/** Ask before a destructive or unusual action (the browser's own dialog: keyboard and screen-reader ready). */
function confirmed(question) {
  return window.confirm(question);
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
// the list with its search, sort and filters (web/patient_list.js)
const patientsView = patientList($("#clinician"), {
  openButton: (p) => named(button("Open", () => openPatient(p.id)), `patient ${p.id}, ${p.name}`),
});

async function refreshPatients() {
  await patientsView.refresh();
}

// The patient fields, once for both forms (new patient, edit): a field of the API's patient is added here only.
// kind: text | number (bounds: the key of its range in the options) | select (choices: the key of its list) |
// vector (count numbers) | range (low, high degrees; bounds from the options' range of motion).
const PATIENT_FIELDS = [
  { name: "name", label: "Name", kind: "text", maxlength: 200 },
  { name: "upper_arm_length_m", label: "Upper arm, m", kind: "number", step: 0.005, bounds: "upper_arm_length_m", initial: 0.3 },
  { name: "body_mass_kg", label: "Body mass, kg", kind: "number", step: 0.5, bounds: "body_mass_kg", initial: 75 },
  { name: "affected_side", label: "Treated side", kind: "select", choices: "affected_sides" },
  { name: "p_base_shoulder_m", label: "Shoulder in the robot frame x, y, z (m)", kind: "vector", count: 3,
    initial: "0, 0.9, 0.8", error: "shoulder position (x, y, z in m)" },
  { name: "ar_deg", label: "AR range, °", kind: "range", angle: "ar" },
  { name: "pe_deg", label: "PE range, °", kind: "range", angle: "pe" },
  { name: "se_deg", label: "SE range, °", kind: "range", angle: "se" },
  { name: "record_number", label: "Record number", kind: "text", maxlength: 40, optional: true, nullable: true },
  { name: "date_of_birth", label: "Date of birth", kind: "date", optional: true },
  { name: "surgery_date", label: "Surgery date", kind: "date", optional: true },
  { name: "responsible_clinician_id", label: "Responsible clinician", kind: "clinician", optional: true },
  { name: "diagnosis", label: "Diagnosis", kind: "text", maxlength: 300, optional: true, wide: true },
  { name: "notes", label: "Notes", kind: "text", maxlength: 10000, optional: true, wide: true },
];

function setBounds(input, bounds) {
  input.min = String(bounds.low);
  input.max = String(bounds.high);
}

/** The inputs of PATIENT_FIELDS at the start of `form`; `initial`: prefill (the new-patient form). */
function renderPatientFields(form, initial) {
  const labels = PATIENT_FIELDS.map((f) => {
    let input;
    if (f.kind === "select") {
      input = el("select", null, { name: f.name });
      options[f.choices].forEach((c) => input.append(el("option", c)));
    } else if (f.kind === "clinician") {
      input = el("select", null, { name: f.name, "data-clinicians": "" }); // choices: GET /api/clinicians
    } else {
      input = el("input", null, { name: f.name });
      if (f.kind === "text") input.maxLength = f.maxlength;
      if (f.kind === "date") input.type = "date";
      if (f.kind === "number") {
        Object.assign(input, { type: "number", step: String(f.step) });
        setBounds(input, options[f.bounds]);
      }
      if (f.kind === "range") {
        const r = options.range_of_motion_deg[f.angle];
        input.placeholder = `${r.low}, ${r.high}`;
        if (initial) input.value = input.placeholder;
      } else if (initial && f.initial !== undefined) input.value = String(f.initial);
    }
    input.required = !f.optional;
    const label = el("label", `${f.label} `, f.wide ? { class: "wide" } : {});
    label.append(input);
    return label;
  });
  form.prepend(...labels);
}

/** The API body of the patient fields of a submitted form (the ranges as range_of_motion). */
function readPatientFields(data) {
  const body = { range_of_motion: {} };
  PATIENT_FIELDS.forEach((f) => {
    const value = data.get(f.name);
    if (f.kind === "number") body[f.name] = Number(value);
    else if (f.kind === "date" || f.kind === "clinician" || f.nullable) {
      body[f.name] = value ? (f.kind === "clinician" ? Number(value) : String(value).trim()) : null; // "": none
    }
    else if (f.kind === "vector") body[f.name] = parseNumbers(value, f.count, f.error);
    else if (f.kind === "range") {
      const [low, high] = parseNumbers(value, 2, f.label);
      body.range_of_motion[f.name] = { low, high };
    } else body[f.name] = value || "";
  });
  return body;
}

function fillPatientFields(form, p) {
  PATIENT_FIELDS.forEach((f) => {
    if (f.kind === "vector") form[f.name].value = p[f.name].join(", ");
    else if (f.kind === "range") form[f.name].value = `${p.range_of_motion[f.name].low}, ${p.range_of_motion[f.name].high}`;
    else if (f.kind === "clinician") {
      const id = p[f.name] === null ? "" : String(p[f.name]);
      if (id && ![...form[f.name].options].some((o) => o.value === id)) {
        form[f.name].append(new Option(`${p.responsible_clinician} (no longer active)`, id)); // kept as it is
      }
      form[f.name].value = id;
    } else form[f.name].value = p[f.name] ?? "";
  });
}

const tendonLabel = (t) => t.charAt(0).toUpperCase() + t.slice(1).replace("_", " ");
const MODE_LABELS = {
  free: "free: all angles (thesis exp. 3)",
  fixed_ar: "axial rotation held (exp. 1)",
  fixed_position: "PE and SE held (exp. 2)",
  transparent: "transparent: no guidance (shoulder registration)",
}; // display text only: a mode without one shows its name

/** Everything the dashboard takes from GET /api/options: both patient forms, the per-tendon thresholds, and the
 * session form's modes, scenarios, held-angle and stiffness bounds. */
function applyOptions() {
  renderPatientFields($("#patient-form"), true);
  renderPatientFields($("#edit-form"), false);
  const reason = $("#threshold-form [name=reason]").closest("label");
  options.tendons.forEach((t) => {
    const label = el("label", `${tendonLabel(t)}, % `);
    label.append(el("input", null, { name: t, type: "number", step: "0.1", placeholder: "overall" }));
    reason.before(label);
  });
  const sf = $("#session-form");
  sf.mode.replaceChildren(...options.modes.map((m) => el("option", MODE_LABELS[m] || m, { value: m })));
  sf.scenario.replaceChildren(...options.scenarios.map((s) => el("option", s, { value: s })));
  sf.mode.value = options.session_defaults.mode;
  sf.scenario.value = options.session_defaults.scenario;
  // the backends this server offers (GET /api/options): the stand-in, and the robot over FRI where configured
  const fri = options.fri_robot;
  const backendLabels = { mujoco: "MuJoCo stand-in (simulated patient)", fri: fri && `KUKA robot over FRI (${fri.robot_host}:${fri.port})` };
  sf.backend.replaceChildren(...options.backends.map((b) => el("option", backendLabels[b] || b, { value: b })));
  sf.backend.value = "mujoco";
  $("#backend-note").textContent = fri
    ? `Sessions run on the MuJoCo stand-in with a simulated patient, or on the robot over FRI at ${fri.robot_host}:${fri.port}` +
      ` (${1000 / fri.send_period_ms} Hz, its send period): its robot application must be running, set up as docs/robot.md says.`
    : "Sessions run on the MuJoCo stand-in of the robot with a simulated patient (this server has no robot over FRI).";
  showBackendFields();
  ["ar", "pe", "se"].forEach((a) => setBounds(sf[`mode_${a}_deg`], options.range_of_motion_deg[a]));
  Object.entries(options.stiffness).forEach(([k, s]) => {
    setBounds(sf[k], s);
    sf[k].placeholder = String(s.default);
  });
  // every threshold input takes the clinical range the server checks (per tendon too)
  const thresholdInputs = [$("#patient-form").overall_percent, $("#zones-form").threshold, ...$("#threshold-form").querySelectorAll("input[type=number]")];
  thresholdInputs.forEach((input) => setBounds(input, options.threshold_percent));
  showModeFields();
}

onSubmit($("#patient-form"), async (data) => {
  const body = readPatientFields(data);
  const overall = numberOrNull(data.get("overall_percent"));
  if (overall !== null) body.threshold = { overall_percent: overall };
  const created = await api("/api/patients", { method: "POST", json: body });
  $("#patient-form").reset();
  $("#new-patient").open = false;
  await refreshPatients();
  await openPatient(created.id);
});

// ---- one patient -----------------------------------------------------------------------------------------
// ---- progress across sessions (GET /api/patients/{id}/progress and its chart) --------------------------------
let progressShownFor = "";

async function showProgress() {
  if (!selected) return;
  const patientId = selected.id;
  const entries = await api(`/api/patients/${patientId}/progress`);
  const key = JSON.stringify([patientId, entries.map((e) => e.session_id)]);
  if (key === progressShownFor) return; // redrawn only when a session has ended
  const png = entries.length ? await api(`/api/patients/${patientId}/progress.png`, { blob: true }) : null;
  if (!selected || selected.id !== patientId) return;
  progressShownFor = key;
  const image = $("#progress-image");
  if (image.src) URL.revokeObjectURL(image.src);
  image.hidden = !png;
  if (png) image.src = URL.createObjectURL(png);
  const last = entries[entries.length - 1];
  image.alt = last
    ? `Progress chart of ${entries.length} sessions; the last, session ${last.session_id}: range covered ` +
      Object.entries(last.range_covered_deg).map(([k, v]) => `${k} ${v[0].toFixed(0)} to ${v[1].toFixed(0)}°`).join(", ") +
      `, guided ${last.time_guided_s.toFixed(1)} s, peak strain ${last.peak_strain_percent.toFixed(2)} %`
    : "";
  $("#progress-text").textContent = entries.length
    ? `${entries.length} ended session${entries.length === 1 ? "" : "s"}: the range covered, the time guided (by strain ` +
      "zones and at range limits), the peak strain per tendon against the threshold, the guidance events."
    : "No ended session yet: the chart appears after the first one.";
  $("#progress-csv").hidden = $("#course-report").hidden = $("#course-pdf").hidden = !entries.length;
}

$("#progress-csv").onclick = () =>
  downloadFile(`/api/patients/${selected.id}/progress.csv`, `cuffguard-patient-${selected.id}-progress.csv`);
$("#course-report").onclick = () => openReport(`/api/patients/${selected.id}/report`);
$("#course-pdf").onclick = () =>
  downloadFile(`/api/patients/${selected.id}/report?format=pdf`, `cuffguard-patient-${selected.id}-report.pdf`);

/** A report page in a new tab: fetched with the token (a plain link cannot send it), shown from a blob. */
async function openReport(path) {
  const tab = window.open("", "_blank"); // opened now, in the click: a popup blocker lets it through
  let blob;
  try {
    blob = await api(path, { blob: true });
  } catch (e) {
    if (tab) tab.close();
    throw e;
  }
  const url = URL.createObjectURL(blob);
  if (tab) tab.location.href = url;
  else location.href = url;
  setTimeout(() => URL.revokeObjectURL(url), 60000);
}

/** Empty every panel that shows one patient's data (summary, zone preview, errors), before another opens. */
function clearPatientPanels() {
  const summary = $("#summary");
  summary.hidden = true;
  summary.textContent = "";
  clearPreview("");
  progressShownFor = "";
  $("#progress-image").hidden = true;
  document.querySelectorAll("#patient .error").forEach((box) => (box.textContent = ""));
  $("#job").hidden = true;
  shownSessions = "";
}

async function openPatient(id) {
  const p = await api(`/api/patients/${id}`);
  if (!selected || selected.id !== p.id) clearPatientPanels();
  selected = p;
  $("#patient").hidden = false;
  $("#patient-title").textContent = `${p.name} (patient ${p.id})`;
  $("#patient-details").textContent =
    `${p.affected_side} shoulder; upper arm ${p.upper_arm_length_m} m; ${p.body_mass_kg} kg; shoulder at ` +
    `[${p.p_base_shoulder_m.join(", ")}] m in the robot frame. ${p.notes || ""}`;
  $("#patient-identity").textContent = [
    p.record_number && `record number ${p.record_number}`, p.date_of_birth && `born ${p.date_of_birth}`,
    p.diagnosis, p.surgery_date && `surgery ${p.surgery_date}`,
    p.responsible_clinician && `responsible clinician ${p.responsible_clinician}`,
  ].filter(Boolean).join("; ");
  showArchived(p);
  const form = $("#threshold-form");
  form.overall_percent.value = p.threshold ? p.threshold.overall_percent : "";
  options.tendons.forEach((t) => (form[t].value = (p.threshold && p.threshold.per_tendon_percent[t]) || ""));
  form.reason.value = "";
  fillEditForm(p);
  await Promise.all([refreshHistory(), refreshSessions(), refreshMaps(), registration.show(p), plans.show(p)]);
  await showPreview();
  await showProgress().catch((e) => ($("#progress-text").textContent = `No progress chart: ${e.message}`));
  $("#patient").scrollIntoView({ behavior: "instant", block: "start" });
}

/** An archived patient's page: read-only (its forms' buttons off), Restore instead of Archive. */
function showArchived(p) {
  $("#archived-note").hidden = !p.archived;
  $("#archive-patient").hidden = p.archived;
  $("#restore-patient").hidden = !p.archived;
  document.querySelectorAll("#patient form button[type=submit]").forEach((b) => (b.disabled = p.archived));
}

$("#archive-patient").onclick = () =>
  run($("#archive-patient"), async () => {
    if (!confirmed(`Archive ${selected.name} (patient ${selected.id})? The record becomes read-only and no session ` +
      "can start; nothing is deleted, and it can be restored.")) return;
    await api(`/api/patients/${selected.id}/archive`, { method: "POST" });
    await openPatient(selected.id);
  });
$("#restore-patient").onclick = () =>
  run($("#restore-patient"), async () => {
    await api(`/api/patients/${selected.id}/restore`, { method: "POST" });
    await openPatient(selected.id);
  });

async function refreshHistory() {
  if (!selected) return;
  const history = await api(`/api/patients/${selected.id}/threshold/history`);
  $("#threshold-history").replaceChildren(
    ...history.reverse().map((h) =>
      el("li", `${formatTime(h.changed_at)} ${h.changed_by}: ${thresholdText(h.old)} → ` +
        `${thresholdText(h.new)}${h.reason ? ` (${h.reason})` : ""}`),
    ),
  );
}

onSubmit($("#threshold-form"), async (data) => {
  const per = {};
  options.tendons.forEach((t) => {
    const v = numberOrNull(data.get(t));
    if (v !== null) per[t] = v;
  });
  const body = { overall_percent: Number(data.get("overall_percent")), per_tendon_percent: per, reason: data.get("reason") };
  const warning = await noSafePoseWarning(body.overall_percent, per);
  if (warning && !confirmed(`${warning}\n\nSave this threshold anyway?`)) return;
  await api(`/api/patients/${selected.id}/threshold`, { method: "PUT", json: body });
  await openPatient(selected.id);
});

/** The zone preview's warning (e.g. no safe pose left within the range of motion) for a threshold about to be
 * saved; null when there is none or the patient has no maps to judge by. The preview takes one overall
 * value: with per-tendon values the lowest of all is checked (a per-tendon value can only lower the safe set). */
async function noSafePoseWarning(overall, perTendon) {
  const lowest = Math.min(overall, ...Object.values(perTendon));
  if (!Number.isFinite(lowest) || lowest <= 0) return null; // the server refuses it with its own message
  try {
    const zones = await api(`/api/patients/${selected.id}/zones?${new URLSearchParams({ threshold: String(lowest) })}`);
    return zones.warning || null;
  } catch (_) {
    return null; // no maps yet: nothing to judge by
  }
}

// ---- profile and range of motion ------------------------------------------------------------------------
function parseNumbers(text, count, what) {
  const values = String(text).split(/[ ,;]+/).filter(Boolean).map(Number);
  if (values.length !== count || values.some((v) => !Number.isFinite(v))) {
    throw new Error(`${what}: ${{ 2: "two", 3: "three" }[count] || count} numbers, separated by commas`);
  }
  return values;
}

function fillEditForm(p) {
  fillPatientFields($("#edit-form"), p);
}

onSubmit($("#edit-form"), async (data) => {
  const body = readPatientFields(data);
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
        button("Delete", async () => {
          if (!confirmed(`Delete strain maps ${m.id} (${m.label || "no label"})? Sessions that ran on them keep ` +
            "their logs, but no new session can use them.")) return;
          await api(`/api/patients/${selected.id}/maps/${m.id}`, { method: "DELETE" });
          await mapsChanged();
        }),
      );
      named(actions, `strain maps ${m.id}`);
      return row([String(m.id), m.label, m.levels.map((l) => l.activation).join(", "),
        `AR ${axisText(m.grid.ar)}, PE ${axisText(m.grid.pe)}, SE ${axisText(m.grid.se)}`,
        String(m.levels.map((l) => l.invalid_poses).reduce((a, b) => Math.max(a, b), 0)),
        formatTime(m.created_at), actions]);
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
  await mapsChanged();
});

onSubmit($("#upload-form"), async (data) => {
  await api(`/api/patients/${selected.id}/maps`, { method: "POST", body: data });
  $("#upload-form").reset();
  await mapsChanged();
});

/** After an import, a generation or a deletion: the list, the session form's choice and the preview. */
async function mapsChanged() {
  await refreshMaps();
  await showPreview();
}

// ---- zone preview ----------------------------------------------------------------------------------------
/** No preview on screen: no image, `text` as the summary (e.g. why there is none). */
function clearPreview(text) {
  const image = $("#zones-image");
  if (image.src) URL.revokeObjectURL(image.src);
  image.removeAttribute("src");
  image.hidden = true;
  $("#zones-summary").textContent = text;
  showPreviewWarning(null);
}

/** The warning beside the preview (no safe pose left, most of the range of motion unsafe), or none (""/null). */
function showPreviewWarning(text) {
  const box = $("#zones-warning");
  box.textContent = text ? `⚠ ${text[0].toUpperCase()}${text.slice(1)}.` : "";
  box.hidden = !text;
}

/** The preview of the open patient, or why there is none (no maps yet, no threshold) in its place. */
async function showPreview() {
  const box = $(".error", $("#zones-form"));
  box.textContent = "";
  try {
    await preview();
  } catch (e) {
    clearPreview("No zone preview: see the message below.");
    box.textContent = e.message;
  }
}

async function preview() {
  if (!selected) return;
  const patientId = selected.id;
  const form = $("#zones-form");
  const ar = Number(form.ar.value);
  $("#zones-ar-value").textContent = `${ar}°`;
  const query = new URLSearchParams({ ar: String(ar) });
  if (form.threshold.value) query.set("threshold", form.threshold.value);
  const summaryQuery = new URLSearchParams(form.threshold.value ? { threshold: form.threshold.value } : {});
  const [zones, png] = await Promise.all([
    api(`/api/patients/${patientId}/zones?${summaryQuery}`),
    api(`/api/patients/${patientId}/zones.png?${query}`, { blob: true }),
  ]);
  if (!selected || selected.id !== patientId) return; // another patient opened meanwhile: not theirs
  const image = $("#zones-image");
  if (image.src) URL.revokeObjectURL(image.src);
  image.src = URL.createObjectURL(png);
  image.hidden = false;
  image.alt = `Strain map of patient ${patientId} at AR ${ar}° with its unsafe zones`;
  const map = zones.maps.reduce((best, m) => (Math.abs(m.ar_deg - ar) < Math.abs(best.ar_deg - ar) ? m : best), zones.maps[0]);
  $("#zones-summary").textContent =
    `${zones.zone_count} zones on the ${zones.maps.length} maps the range of motion reaches at ` +
    `${thresholdText(zones.threshold)}; ${map ? map.zones.length : 0} on the map at AR ${map ? map.ar_deg : ar}°; ` +
    `${zones.safe_share_percent.toFixed(0)} % of the range of motion is safe.`;
  showPreviewWarning([zones.warning, zones.little_safe_warning].filter(Boolean).join("; "));
}

onSubmit($("#zones-form"), () => preview());  // an error shows in the form (onSubmit)
$("#zones-form").ar.oninput = () => ($("#zones-ar-value").textContent = `${$("#zones-form").ar.value}°`);
$("#zones-form").ar.onchange = () => showPreview();

// ---- sessions --------------------------------------------------------------------------------------------
function showModeFields() {
  const mode = $("#session-form").mode.value;
  document.querySelectorAll("#session-form [data-mode]").forEach((label) => (label.hidden = label.dataset.mode !== mode));
}
$("#session-form").mode.onchange = showModeFields;
/** The fields of the chosen backend only: scenario, rate and real time are the stand-in's (the robot sets its own). */
function showBackendFields() {
  const backend = $("#session-form").backend.value || "mujoco";
  document.querySelectorAll("#session-form [data-backend]").forEach((label) => (label.hidden = label.dataset.backend !== backend));
}
$("#session-form").backend.onchange = showBackendFields;
showModeFields();

onSubmit($("#session-form"), async (data) => {
  const body = {
    patient_id: selected.id,
    map_id: numberOrNull(data.get("map_id")),
    mode: data.get("mode"),
    backend: data.get("backend") || "mujoco",
    scenario: data.get("scenario"),
    duration_s: Number(data.get("duration_s")),
    rate_hz: Number(data.get("rate_hz")),
    realtime: data.get("realtime") === "on",
    stiffness: {},
  };
  if (body.backend !== "mujoco") ["scenario", "rate_hz", "realtime"].forEach((k) => delete body[k]); // the robot's own
  // the held angles of the chosen mode: the inputs of its labels (data-mode)
  document.querySelectorAll(`#session-form [data-mode="${body.mode}"] input`).forEach((i) => (body[i.name] = Number(i.value)));
  Object.keys(options.stiffness).forEach((k) => {
    const v = numberOrNull(data.get(k));
    if (v !== null) body.stiffness[k] = v;
  });
  const created = await api("/api/sessions", { method: "POST", json: body });
  try {
    await api(`/api/sessions/${created.id}/start`, { method: "POST" });
  } catch (e) {
    // it stays in the table, "created", with Start and Delete
    throw new Error(`Session ${created.id} was created but not started: ${e.message}`);
  }
  location.href = `/patient/${created.id}`;
});

async function downloadFile(path, name) {
  // the API needs the bearer token, which a plain link cannot send: fetch the file, then save the blob
  const url = URL.createObjectURL(await api(path, { blob: true }));
  el("a", "", { href: url, download: name }).click();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}

const download = (sessionId) => downloadFile(`/api/sessions/${sessionId}/log`, `cuffguard-session-${sessionId}.mcap`);

// The guidance in one line (the log's summary "guidance", controller/control/guidance_metrics.py).
function guidanceLine(g) {
  if (!g) return "guidance: (not in this log's summary)";
  if (!g.entries) return "guidance: no zone entered";
  const exit = g.first_exit_s === null ? "not out by the end" : `guided out at ${g.first_exit_s.toFixed(2)} s`;
  const count = (n, one, many) => `${n} ${n === 1 ? one : many}`;
  return `guidance: ${count(g.entries, "zone entry", "zone entries")}, ${count(g.exits, "guided exit", "guided exits")} ` +
    `(first entry at ${g.first_entry_s.toFixed(2)} s, ` +
    `${exit}); guided ${g.time_guided_s.toFixed(1)} s` +
    (g.time_in_zones_s === null || g.time_in_zones_s === undefined ? "" :
      ` (${g.time_in_zones_s.toFixed(1)} s by strain zones, ${g.time_at_range_limits_s.toFixed(1)} s at range limits)`) +
    `; deepest ${g.deepest_deg.toFixed(1)} deg past the safe reference; ` +
    `guiding torque up to ${g.peak_torque_nm.toFixed(1)} Nm`;
}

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
    // a shoulder registration (mode transparent) guides nowhere: its zone figures are no guidance
    s.registration ? `no guidance (a shoulder registration): ${s.guidance.entries} zone entries, none guided`
      : guidanceLine(s.guidance),
    `largest shoulder torques (Nm): ${torque}`,
    `range of motion covered (deg): ${rom}`,
    `safe-state entries: ${s.safe_state_entries.length ? s.safe_state_entries.join("; ") : "none"}; ` +
      `stopped by: ${s.stop_reason || "(running)"}`,
    ...(s.registration ? ["", registrationText(sessionId, s.registration)] : []),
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
      if (s.status === "created") {
        // never started (e.g. refused: the robot ran another session): start it now, or delete it
        actions.append(
          button("Start", async () => {
            await post("start")();
            location.href = `/patient/${s.id}`;
          }),
          button("Delete", async () => {
            if (!confirmed(`Delete session ${s.id}? It never started: it has no log.`)) return;
            await api(`/api/sessions/${s.id}`, { method: "DELETE" });
          }),
        );
      }
      if (s.status !== "created") {
        actions.append(button("Download log", () => download(s.id)), button("Summary", () => showSummary(s.id)));
      }
      if (["finished", "failed", "safe_state"].includes(s.status)) {
        actions.append(
          button("Report", () => openReport(`/api/sessions/${s.id}/report`)),
          button("PDF", () => downloadFile(`/api/sessions/${s.id}/report?format=pdf`, `cuffguard-session-${s.id}-report.pdf`)),
        );
      }
      named(actions, `session ${s.id}`);
      const tr = row([String(s.id), s.status + (s.reason ? `: ${s.reason}` : ""), s.mode, thresholdText(s.threshold),
        formatTime(s.created_at, { seconds: true }), actions]);
      tr.dataset.session = String(s.id);
      return tr;
    }),
  );
}

async function refresh() {
  await refreshPatients();
  await refreshSessions();
  await showProgress();
}

/** Accounts and the audit trail (web/accounts.js, web/audit.js): for a clinician with the admin right only. */
async function showAdminPanels(me) {
  $("#accounts-panel").hidden = false;
  $("#audit-panel").hidden = false;
  await accountsPanel($("#accounts-panel"), { me }).refresh();
  await auditPanel($("#audit-panel"), { download: downloadFile }).refresh();
}

async function start() {
  const me = await api("/api/users/me");
  $("#user").textContent = `${me.username} (${me.role})`;
  const out = $("#logout");
  out.hidden = false;
  out.onclick = logout;
  $("#main").hidden = false;
  followSections($("#dashboard-nav")); // each link shown while its section is (web/sections_nav.js)
  ownPasswordForm($("#own-password-form"), { onChanged: () => setTimeout(logout, 2500) });
  setClinicZone((await api("/api/options")).clinic_timezone); // the times shown: in the clinic's zone
  document.querySelectorAll("[data-clinic-zone]").forEach((e) => (e.textContent = clinicZoneName()));
  if (me.role === "patient") {
    // a patient account reads only its own record and sessions: no dashboard, a pointer to its screen
    $("#clinician").hidden = true;
    $("#for-patients").hidden = false;
    await showPatientHome($("#for-patients")); // the list of its own sessions (web/patient_home.js)
    return;
  }
  options = await api("/api/options");
  applyOptions();
  if (me.is_admin) await showAdminPanels(me);
  await patientsView.loadClinicians([...document.querySelectorAll("select[data-clinicians]")]);
  await refreshPatients();
  const first = patientsView.patients[0];
  const wanted = Number(new URLSearchParams(location.search).get("patient")) || (first && first.id);
  if (wanted) await openPatient(wanted);
  setInterval(() => refreshSessions().catch((e) => ($("#error").textContent = e.message)), 3000);
}

withLogin($("#login"), start).catch((e) => {
  $("#error").textContent = e.message;
});
