// Two panels of the clinician's session screen (the patient view, for clinician and service accounts), beside
// the traces: the therapy plan the session runs (its name, what the session took from it and the plan's phases,
// the session's own marked), and, while the session is served live to Foxglove (the session's foxglove_live,
// a server with --foxglove-live), the WebSocket address to type into Foxglove's connection dialog.
//
// Data: the session record (GET /api/sessions/{id}: plan, mode, duration_s, range_of_motion, foxglove_live) and
// the plan as it is now (GET /api/plans/{plan_id}); a plan changed or deleted since keeps what the session took.
// The telemetry says nothing about the plan: the session's phase is chosen once, at its creation.

import { api, ApiError } from "/web/common.js";

const ANGLES = ["ar", "pe", "se"];

function el(tag, text, attrs = {}) {
  const e = document.createElement(tag);
  if (text !== undefined && text !== null) e.textContent = text;
  Object.entries(attrs).forEach(([k, v]) => e.setAttribute(k, v));
  return e;
}

const rangeText = (rom) => ANGLES.map((a) => `${a.toUpperCase()} ${rom[`${a}_deg`].low}..${rom[`${a}_deg`].high}°`).join(", ");
const thresholdText = (t) => `${t.overall_percent} %` +
  (Object.keys(t.per_tendon_percent || {}).length
    ? ` (${Object.entries(t.per_tendon_percent).map(([k, v]) => `${k.replace("_", " ")} ${v} %`).join(", ")})` : "");
const weeksText = (p) => `Weeks ${p.from_week}–${p.to_week}${p.label ? ` (${p.label})` : ""}`;
const samePhase = (a, b) => a.from_week === b.from_week && a.to_week === b.to_week && a.label === b.label;
const MODE_WORDS = {
  free: "free: all angles",
  fixed_ar: "axial rotation held",
  fixed_position: "PE and SE held",
  transparent: "transparent: no guidance",
};

function modeText(s) {
  const held = ANGLES.filter((a) => s[`mode_${a}_deg`] !== null && s[`mode_${a}_deg`] !== undefined)
    .map((a) => `${a.toUpperCase()} ${s[`mode_${a}_deg`]}°`);
  return `${MODE_WORDS[s.mode] || s.mode}${held.length ? ` (${held.join(", ")})` : ""}`;
}

function minutesText(seconds) {
  return seconds >= 120 ? `${Math.round(seconds / 60)} min` : `${Math.round(seconds)} s`;
}

/** How the session's phase was chosen, in words (the record's week_source; its note, in the API's words, else). */
function chosenText(applied) {
  if (!applied.phase) return "One range and threshold for the whole plan (no phases).";
  const week = `Week ${applied.week} after surgery`;
  const how = {
    request: `${week}, as entered when the session was started.`,
    surgery_date: `${week}, counted from the surgery date in the profile when the session was made.`,
    first_phase: "The first phase: the profile has no surgery date and no week was entered.",
  }[applied.week_source];
  return how || `${applied.note}.`;
}

/** The plan panel in `root` (patient.html #plan-panel). window.cuffguardView.plan: what it shows, for the tests. */
export function planPanel(root, stats) {
  const $ = (selector) => root.querySelector(selector);

  /** Show the plan of `session` (hidden for a session not made from a plan). */
  async function show(session) {
    const applied = session.plan;
    root.hidden = !applied;
    if (!applied) return;
    document.getElementById("title").textContent = `Session ${session.id}, patient ${session.patient_id}, plan “${applied.name}”`;
    $("#plan-name").textContent = applied.name;
    $("#plan-runs").textContent = `${modeText(session)}, ${minutesText(session.duration_s)}` +
      (session.range_of_motion ? `; range of motion ${rangeText(session.range_of_motion)}` : "");
    let plan = null;
    let gone = "";
    try {
      plan = await api(`/api/plans/${applied.plan_id}`);
    } catch (e) {
      if (!(e instanceof ApiError && e.status === 404)) throw e;
      gone = "The plan has been deleted since; the session keeps what it took from it.";
    }
    const phases = plan ? plan.phases : applied.phase ? [applied.phase] : [];
    const current = applied.phase ? phases.findIndex((p) => samePhase(p, applied.phase)) : -1;
    const list = $("#plan-phases");
    list.replaceChildren(...phases.map((p, i) => {
      const item = el("li");
      if (i === current) {
        item.setAttribute("aria-current", "step");
        item.append(el("strong", "▶ This session: "));
      }
      item.append(`${weeksText(p)}: threshold ${thresholdText(p.threshold)}; ${rangeText(p.range_of_motion)}`);
      return item;
    }));
    list.hidden = !phases.length;
    let how = chosenText(applied);
    if (applied.phase && current < 0) {
      how += ` The plan has been changed since: this session runs ${weeksText(applied.phase).toLowerCase()}, ` +
        `threshold ${thresholdText(applied.phase.threshold)}; ${rangeText(applied.phase.range_of_motion)}.`;
    }
    if (plan && plan.name !== applied.name) how += ` The plan is now called “${plan.name}”.`;
    $("#plan-how").textContent = [how, gone].filter(Boolean).join(" ");
    stats.plan = { name: applied.name, phases: phases.length, current, deleted: !plan };
  }

  return { show };
}

// the names a browser lets a page on https open ws:// to (mixed content otherwise: refused by the browser)
const LOOPBACK = /^(localhost|127(\.\d{1,3}){3}|\[::1\])$/;

/** Which Foxglove apps can open the relay's address, for a page served as protocol//hostname: Foxglove's web app
 * (https://app.foxglove.dev, an origin the server allows by default) only where its https pages may open it, that
 * is wss://, or ws:// to this computer's own loopback address; and Chromium asks the user first whether that public
 * site may reach a server on the local network or loopback (docs/logs.md, "Live in Foxglove"). */
export function appsText(protocol, hostname) {
  if (protocol === "https:" || LOOPBACK.test(hostname)) {
    return "From Foxglove's web app (app.foxglove.dev; if the browser asks whether it may connect to devices on " +
      "your local network, allow it), its desktop app or a script.";
  }
  return "From Foxglove's desktop app or a script, not from its web app (app.foxglove.dev): this server is not " +
    "served over HTTPS, and browsers block a page on https from opening a ws:// address (ask for HTTPS, wss://).";
}

/** The Foxglove panel in `root` (patient.html #foxglove-panel): shown while the session is served live. */
export function foxglovePanel(root, sessionId) {
  function show(session) {
    root.hidden = !(session && session.foxglove_live);
    if (root.hidden) return;
    const scheme = location.protocol === "https:" ? "wss" : "ws";
    root.querySelector("#foxglove-address").textContent = `${scheme}://${location.host}/api/sessions/${sessionId}/foxglove`;
    root.querySelector("#foxglove-apps").textContent = appsText(location.protocol, location.hostname);
  }

  return { show };
}
