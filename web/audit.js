// The audit trail in the dashboard (clinicians with the admin right): GET /api/audit with its filters (patient,
// account, kind of action, a time span in the clinic's zone), newest first, times in the clinic's zone; the
// same entries as a CSV file (?format=csv) for the clinic's records.

import { api, clinicTimeToUtc, clinicZoneName, formatTime } from "/web/common.js";

const ACTION_WORDS = {
  "patient.create": "patient created",
  "patient.update": "profile changed",
  "patient.archive": "patient archived",
  "patient.restore": "patient restored",
  "patient.delete": "patient deleted",
  "threshold.set": "threshold set",
  "maps.import": "strain maps imported",
  "maps.delete": "strain maps deleted",
  "session.create": "session created",
  "session.delete": "session deleted",
  "session.start": "session started",
  "session.pause": "session paused",
  "session.resume": "session resumed",
  "session.stop": "session stopped",
  "session.threshold": "session threshold changed",
  "session.end": "session ended",
  "plan.create": "plan created",
  "plan.update": "plan changed",
  "plan.delete": "plan deleted",
  "user.create": "account created",
  "user.update": "account changed",
  "user.deactivate": "account deactivated",
  "user.reactivate": "account reactivated",
  "user.password_reset": "password reset by an admin",
  "user.password_change": "own password changed",
  login: "logged in",
  "login.failed": "failed login",
  "login.locked": "account locked (failed logins)",
  "login.unlocked": "lockout lifted",
};

function el(tag, text, attrs = {}) {
  const e = document.createElement(tag);
  if (text !== undefined && text !== null) e.textContent = text;
  Object.entries(attrs).forEach(([k, v]) => e.setAttribute(k, v));
  return e;
}

function valueText(v) {
  if (v === null || v === undefined) return "—";
  if (typeof v === "object") return JSON.stringify(v).replaceAll('"', "").replaceAll(",", ", ");
  return String(v);
}

/** The change in words: "notes: a → b; range_of_motion: … → …" (the changed fields), or the one value. */
export function changeText(old, now) {
  const isMap = (v) => v && typeof v === "object" && !Array.isArray(v);
  const fields = (m) => Object.entries(m).filter(([, v]) => v !== null && v !== "")
    .map(([k, v]) => `${k.replaceAll("_", " ")}: ${valueText(v)}`).join("; ");
  if (old === null && isMap(now)) return fields(now); // made: its values
  if (isMap(old) && now === null) return `removed (${fields(old)})`;
  if ((isMap(old) || old === null) && (isMap(now) || now === null) && (old || now)) {
    const keys = [...new Set([...Object.keys(old || {}), ...Object.keys(now || {})])];
    return keys.map((k) => `${k.replaceAll("_", " ")}: ${valueText(old && old[k])} → ${valueText(now && now[k])}`)
      .join("; ");
  }
  return `${valueText(old)} → ${valueText(now)}`;
}

function targetText(e) {
  const t = e.target;
  const name = t.type === "maps" ? "strain maps" : t.type;
  const id = t.id === null ? "" : ` ${t.id}`;
  const patient = e.patient_id !== null && !(t.type === "patient" && t.id === e.patient_id) ? ` (patient ${e.patient_id})` : "";
  if (t.type === "user") {
    const username = (e.detail && e.detail.username) || (e.new && e.new.username);
    return username ? `account ${username}` : `account${id}`;
  }
  return `${name}${id}${patient}`;
}

function detailText(e) {
  const d = e.detail || {};
  return Object.entries(d).filter(([k, v]) => k !== "username" && v !== "" && v !== null)
    .map(([k, v]) => `${k}: ${valueText(v)}`).join("; ");
}

/** The audit panel in `section`: its filter form, its table, its export button; `download(path, name)` saves a
 * file fetched with the token. */
export function auditPanel(section, { download }) {
  const form = section.querySelector("#audit-form");
  const tbody = section.querySelector("#audit tbody");
  const error = form.querySelector(".error");
  const count = section.querySelector("#audit-count");
  section.querySelectorAll("[data-clinic-zone]").forEach((e) => (e.textContent = clinicZoneName()));

  function query() {
    const data = new FormData(form);
    const q = new URLSearchParams();
    if (data.get("patient_id")) q.set("patient_id", data.get("patient_id"));
    if (data.get("user").trim()) q.set("user", data.get("user").trim());
    if (data.get("action")) q.set("action", data.get("action"));
    if (data.get("since")) q.set("since", clinicTimeToUtc(data.get("since")));
    if (data.get("until")) q.set("until", clinicTimeToUtc(data.get("until")));
    return q;
  }

  async function refresh() {
    error.textContent = "";
    let entries;
    try {
      entries = await api(`/api/audit?${query()}`);
    } catch (e) {
      error.textContent = e.message;
      return;
    }
    count.textContent = entries.length ? `${entries.length} entries, newest first` : "No entry matches.";
    tbody.replaceChildren(...entries.map((e) => {
      const tr = el("tr");
      const when = el("td");
      when.append(el("time", formatTime(e.when, { seconds: true }), { datetime: e.when }));
      tr.append(when);
      [e.who, ACTION_WORDS[e.action] || e.action, targetText(e), changeText(e.old, e.new), detailText(e)]
        .forEach((text) => tr.append(el("td", text)));
      tr.dataset.action = e.action;
      return tr;
    }));
  }

  form.onsubmit = (event) => {
    event.preventDefault();
    refresh();
  };
  section.querySelector("#audit-export").onclick = async (event) => {
    event.preventDefault();
    const q = query();
    q.set("format", "csv");
    q.set("limit", "5000");
    try {
      await download(`/api/audit?${q}`, "cuffguard-audit.csv");
    } catch (e) {
      error.textContent = e.message;
    }
  };
  return { refresh };
}
