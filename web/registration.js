// The shoulder registration on the dashboard's patient page: run a registration session (mode transparent: the
// robot does not guide while the therapist moves the arm; on the stand-in the simulated patient's arm is swept),
// show its fit (the summary's "registration", docs/robot.md) and accept a good one into the profile
// (POST /api/patients/{id}/shoulder-registration). Every action is an API call; errors show the server's message.

import { api } from "/web/common.js";

const POLL_MS = 1000;
const ENDED = ["finished", "failed", "safe_state"];
const mm = (m) => `${(1000 * m).toFixed(2)} mm`;

/** The fit in lines of text (the same figures as `cuffguard robot register` prints). */
export function registrationText(sessionId, reg) {
  if (!reg.fit) return `Registration (session ${sessionId}): no shoulder fit. ${reg.error}`;
  const f = reg.fit;
  const lines = [
    `Registration (session ${sessionId}): shoulder centre [${f.centre_m.map((v) => v.toFixed(4)).join(", ")}] m ` +
      `in the robot frame, upper arm ${f.radius_m.toFixed(4)} m: ${f.verdict.toUpperCase()}`,
    `residual RMS ${mm(f.rms_m)} (largest ${mm(f.max_residual_m)}) over ${f.n_points} poses; spread ` +
      `${f.spread_deg[0].toFixed(0)} x ${f.spread_deg[1].toFixed(0)} deg; centre uncertainty ${mm(f.uncertainty_m)}`,
    ...f.reasons,
  ];
  if (reg.shoulder_shift_m !== null) {
    lines.push(`the profile's shoulder is ${mm(reg.shoulder_shift_m)} from it; the fitted upper arm differs by ` +
      `${mm(reg.upper_arm_length_change_m)} from the profile's`);
  }
  return lines.join("\n");
}

/** The panel in `root` (index.html #registration). onAccepted(patient): after an acceptance, with the new record. */
export function registrationPanel(root, { onAccepted }) {
  const $ = (selector) => root.querySelector(selector);
  const form = $("#registration-form");
  const accept = $("#registration-accept");
  const status = $("#registration-status");
  const result = $("#registration-result");
  let patient = null;
  let shown = null; // the session whose fit is shown
  let poll = null;

  function reset() {
    clearTimeout(poll);
    poll = null;
    shown = null;
    status.textContent = "";
    result.hidden = true;
    result.textContent = "";
    accept.hidden = true;
    root.querySelectorAll(".error").forEach((box) => (box.textContent = ""));
  }

  async function showResult(session) {
    const summary = await api(`/api/sessions/${session.id}/summary`);
    const reg = summary.registration;
    shown = session.id;
    result.hidden = false;
    result.textContent = reg ? registrationText(session.id, reg) : `Session ${session.id} has no registration.`;
    const good = session.status === "finished" && reg && reg.fit && reg.fit.verdict === "good";
    // already accepted: the profile holds the centre (rounded to 10 um, as the server stores it)
    const taken = good && reg.fit.centre_m.every((v, i) => Math.abs(v - patient.p_base_shoulder_m[i]) < 6e-6);
    accept.hidden = !good || taken;
    status.textContent = session.status !== "finished" ? `The registration session ended: ${session.status}` +
      (session.reason ? ` (${session.reason})` : "") : taken ? "This fit is the profile's shoulder." : "";
  }

  async function follow(sessionId) {
    const s = await api(`/api/sessions/${sessionId}`);
    if (!patient || s.patient_id !== patient.id) return;
    if (!ENDED.includes(s.status)) {
      status.textContent = `Registration session ${s.id} ${s.status}: move the patient's arm up and down and to ` +
        "the front and the side until it ends (the robot does not guide).";
      poll = setTimeout(() => follow(sessionId).catch((e) => ($(".error", form).textContent = e.message)), POLL_MS);
      return;
    }
    await showResult(s);
  }

  form.onsubmit = async (event) => {
    event.preventDefault();
    const button = $("button[type=submit]", form);
    button.disabled = true;
    $(".error", form).textContent = "";
    try {
      reset();
      // on the robot chosen under New session, with its rate and real-time choice on the stand-in
      const sf = document.querySelector("#session-form");
      const backend = (sf.backend && sf.backend.value) || "mujoco";
      const body = { patient_id: patient.id, mode: "transparent", duration_s: Number(new FormData(form).get("duration_s")) };
      if (backend === "mujoco") {
        Object.assign(body, { scenario: "registration", rate_hz: Number(sf.rate_hz.value), realtime: sf.realtime.checked });
      } else body.backend = backend;
      const s = await api("/api/sessions", { method: "POST", json: body });
      await api(`/api/sessions/${s.id}/start`, { method: "POST" });
      await follow(s.id);
    } catch (e) {
      $(".error", form).textContent = e.message;
    } finally {
      button.disabled = false;
    }
  };

  accept.onsubmit = async (event) => {
    event.preventDefault();
    const data = new FormData(accept);
    const button = $("button[type=submit]", accept);
    button.disabled = true;
    $(".error", accept).textContent = "";
    try {
      const a = await api(`/api/patients/${patient.id}/shoulder-registration`, {
        method: "POST",
        json: { session_id: shown, accept_upper_arm_length: data.get("accept_upper_arm_length") === "on",
          reason: data.get("reason") || "" },
      });
      accept.hidden = true;
      status.textContent = `Accepted: the shoulder is now at [${a.p_base_shoulder_m.join(", ")}] m ` +
        `(was [${a.previous_p_base_shoulder_m.join(", ")}]), upper arm ${a.upper_arm_length_m} m.`;
      patient = a.patient;
      await onAccepted(a.patient);
    } catch (e) {
      $(".error", accept).textContent = e.message;
    } finally {
      button.disabled = false;
    }
  };

  /** Show the panel for a patient: the newest registration session's result, or one still running. */
  async function show(p) {
    const same = patient && patient.id === p.id;
    patient = p;
    if (same) return;
    reset();
    const sessions = await api(`/api/sessions?patient_id=${p.id}`);
    const last = sessions.filter((s) => s.mode === "transparent" && s.status !== "created").pop();
    if (last) await follow(last.id);
  }

  return { show };
}
