// The page a patient's account lands on after logging in: a list of its own sessions (GET /api/sessions answers
// a patient account with its own patient's only), newest first, each with a link to its patient view. Large
// type, words rather than codes: read by the patient, maybe from the chair beside the robot.

import { api, formatTime } from "/web/common.js";

const STATUS_WORDS = {
  created: "not started yet",
  running: "running now",
  paused: "paused",
  stopping: "stopping",
  finished: "finished",
  failed: "ended early (a fault)",
  safe_state: "ended early (the robot held still for safety)",
};

function minutes(seconds) {
  if (seconds === null || seconds === undefined) return "";
  const m = Math.round(seconds / 60);
  return m >= 1 ? `${m} min` : `${Math.round(seconds)} s`;
}

/** The session list of the logged-in patient in `root` (the #for-patients section). */
export async function showPatientHome(root) {
  const [own, sessions] = await Promise.all([api("/api/patients"), api("/api/sessions")]);
  root.querySelector("#patient-greeting").textContent = own.length ? `Hello, ${own[0].name}` : "Hello";
  document.querySelector("header span").textContent = "your sessions"; // not the clinicians' dashboard
  const body = root.querySelector("#own-sessions tbody");
  const rows = sessions.slice().reverse().map((s) => {
    const tr = document.createElement("tr");
    tr.dataset.session = String(s.id);
    const when = formatTime(s.started_at || s.created_at); // in the clinic's time zone
    const active = ["running", "paused", "stopping"].includes(s.status);
    const length = s.summary ? minutes(s.summary.duration_s) : ""; // as it ran (not yet: nothing)
    const guided = s.summary && s.summary.guidance ? minutes(s.summary.guidance.time_guided_s) : "";
    const link = document.createElement("a");
    link.href = `/patient/${s.id}`;
    link.textContent = active ? "Watch now" : "Open";
    link.setAttribute("aria-label", `${link.textContent}: session ${s.id} of ${when}`);
    [String(s.id), when, STATUS_WORDS[s.status] || s.status, length, guided].forEach((text) => {
      const td = document.createElement("td");
      td.textContent = text;
      tr.append(td);
    });
    const td = document.createElement("td");
    td.append(link);
    tr.append(td);
    if (active) tr.classList.add("active");
    return tr;
  });
  body.replaceChildren(...rows);
  root.querySelector("#own-sessions").hidden = !rows.length;
  root.querySelector("#own-sessions-none").hidden = Boolean(rows.length);
}
