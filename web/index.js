// The dashboard's first page: patients and sessions, a demo session started in one click (the MuJoCo
// stand-in), links to each session's patient view and log. Everything else is in the REST API (/docs).

import { api, logout, token, withLogin } from "/web/common.js";

function cell(row, content) {
  const td = document.createElement("td");
  if (content instanceof Node) td.append(content);
  else td.textContent = content;
  row.append(td);
}

function link(href, text) {
  const a = document.createElement("a");
  a.href = href;
  a.textContent = text;
  return a;
}

function button(text, action) {
  const b = document.createElement("button");
  b.textContent = text;
  b.onclick = async () => {
    b.disabled = true;
    document.getElementById("error").textContent = "";
    try {
      await action();
    } catch (e) {
      document.getElementById("error").textContent = e.message;
    } finally {
      b.disabled = false;
      refresh();
    }
  };
  return b;
}

async function download(sessionId) {
  // the log needs the bearer token, which a plain link cannot send: fetch it, then save the blob
  const response = await fetch(`/api/sessions/${sessionId}/log`, { headers: { Authorization: `Bearer ${token()}` } });
  if (!response.ok) throw new Error(`log of session ${sessionId}: ${response.status} ${response.statusText}`);
  const url = URL.createObjectURL(await response.blob());
  const a = link(url, "");
  a.download = `cuffguard-session-${sessionId}.mcap`;
  a.click();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}

async function startDemo(patient) {
  // the thesis's experiment 3 (all angles free), scripted, in real time at the thesis's 200 Hz
  const body = { patient_id: patient.id, scenario: "exp3", duration_s: 120, rate_hz: 200, realtime: true };
  const created = await api("/api/sessions", { method: "POST", json: body });
  await api(`/api/sessions/${created.id}/start`, { method: "POST" });
  location.href = `/patient/${created.id}`;
}

async function refresh() {
  const [patients, sessions] = await Promise.all([api("/api/patients"), api("/api/sessions")]);
  const pBody = document.querySelector("#patients tbody");
  pBody.replaceChildren(
    ...patients.map((p) => {
      const tr = document.createElement("tr");
      cell(tr, String(p.id));
      cell(tr, p.name);
      cell(tr, p.threshold ? `${p.threshold.overall_percent} %` : "none");
      cell(tr, p.threshold ? button("Start a simulated session", () => startDemo(p)) : "");
      return tr;
    }),
  );
  const sBody = document.querySelector("#sessions tbody");
  sBody.replaceChildren(
    ...sessions.reverse().map((s) => {
      const tr = document.createElement("tr");
      cell(tr, String(s.id));
      cell(tr, String(s.patient_id));
      cell(tr, s.status + (s.reason ? `: ${s.reason}` : ""));
      cell(tr, s.mode);
      cell(tr, s.created_at.replace("T", " ").slice(0, 19));
      const actions = document.createElement("span");
      actions.append(link(`/patient/${s.id}`, "patient view"), " ");
      if (s.status !== "created") actions.append(button("Download log", () => download(s.id)), " ");
      if (s.status === "running" || s.status === "paused") {
        actions.append(button("Stop", () => api(`/api/sessions/${s.id}/stop`, { method: "POST" })));
      }
      cell(tr, actions);
      return tr;
    }),
  );
}

async function start() {
  const me = await api("/api/users/me");
  document.getElementById("user").textContent = `${me.username} (${me.role})`;
  const out = document.getElementById("logout");
  out.hidden = false;
  out.onclick = logout;
  document.getElementById("main").hidden = false;
  await refresh();
  setInterval(() => refresh().catch((e) => (document.getElementById("error").textContent = e.message)), 3000);
}

withLogin(document.getElementById("login"), start).catch((e) => {
  document.getElementById("error").textContent = e.message;
});
