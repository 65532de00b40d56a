// Therapy plans on the dashboard's patient page: the plans that apply to the open patient (clinic-wide and its
// own, GET /api/plans?patient_id=), create, edit (PUT replaces the whole plan), delete (asks first), and "Start
// session" from a plan in one click (POST /api/sessions with plan_id, then its start; the robot and maps are the
// New session form's). A plan sets the range of motion and threshold once, or per phase of weeks after surgery.
// Names and bounds come from GET /api/options; every error shows the server's message where it happened.

import { api } from "/web/common.js";

const ANGLES = ["ar", "pe", "se"];
const STIFFNESS = [
  ["k_high_pos", "Stiffness unsafe, N/m"], ["k_high_rot", "unsafe, Nm/rad"],
  ["k_low_pos", "safe, N/m"], ["k_low_rot", "safe, Nm/rad"],
];
const DAY_MS = 86400000;

function el(tag, text, attrs = {}) {
  const e = document.createElement(tag);
  if (text !== undefined && text !== null) e.textContent = text;
  Object.entries(attrs).forEach(([k, v]) => e.setAttribute(k, v));
  return e;
}

function labelled(text, input, attrs = {}) {
  const label = el("label", `${text} `, attrs);
  label.append(input);
  return label;
}

function numberInput(name, attrs = {}) {
  return el("input", null, { name, type: "number", step: "any", ...attrs });
}

const rangeText = (rom) => ANGLES.map((a) => `${a.toUpperCase()} ${rom[`${a}_deg`].low}..${rom[`${a}_deg`].high}°`).join(", ");
const thresholdText = (t) => `${t.overall_percent} %` +
  (Object.keys(t.per_tendon_percent || {}).length ? " (and per tendon)" : "");

/** "low, high" -> {low, high}; empty -> null; Error naming `what` otherwise. */
function parseRange(text, what) {
  const trimmed = String(text || "").trim();
  if (!trimmed) return null;
  const values = trimmed.split(/[ ,;]+/).filter(Boolean).map(Number);
  if (values.length !== 2 || values.some((v) => !Number.isFinite(v))) throw new Error(`${what}: two numbers, low and high, separated by a comma`);
  return { low: values[0], high: values[1] };
}

/** The range of motion from three "low, high" inputs: null if all are empty (the patient's own then). */
function readRange(root, prefix, what, required) {
  const rom = {};
  ANGLES.forEach((a) => (rom[`${a}_deg`] = parseRange(root.querySelector(`[name=${prefix}${a}]`).value, `${what}: ${a.toUpperCase()} range`)));
  const given = ANGLES.filter((a) => rom[`${a}_deg`] !== null);
  if (!given.length && !required) return null;
  if (given.length !== ANGLES.length) throw new Error(`${what}: give the AR, PE and SE ranges (or none of them)`);
  return rom;
}

/** The panel in `root` (index.html #plans). options(): GET /api/options as the dashboard holds it. */
export function plansPanel(root, { options }) {
  const $ = (selector) => root.querySelector(selector);
  const form = $("#plan-form");
  const editor = $("#plan-editor");
  const listError = $("#plans-error");
  let patient = null;
  let plans = [];
  let editing = null; // the plan being edited, or null for a new one
  let built = false;

  function build() {
    // the form's inputs whose choices and bounds come from the options (once)
    const o = options();
    form.mode.replaceChildren(...o.modes.map((m) => el("option", m.replace("_", " "), { value: m })));
    ANGLES.forEach((a) => {
      const input = form[`mode_${a}_deg`];
      input.min = String(o.range_of_motion_deg[a].low);
      input.max = String(o.range_of_motion_deg[a].high);
    });
    STIFFNESS.forEach(([k]) => {
      form[k].min = String(o.stiffness[k].low);
      form[k].max = String(o.stiffness[k].high);
      form[k].placeholder = String(o.stiffness[k].default);
    });
    form.overall_percent.min = String(o.threshold_percent.low);
    form.overall_percent.max = String(o.threshold_percent.high);
    form.mode.onchange = showModeFields;
    form.querySelectorAll("[name=by]").forEach((r) => (r.onchange = showBy));
    $("#plan-add-phase").onclick = () => addPhase();
    $("#plan-cancel").onclick = () => resetForm();
    built = true;
  }

  function showModeFields() {
    form.querySelectorAll("[data-plan-mode]").forEach((l) => (l.hidden = l.dataset.planMode !== form.mode.value));
  }

  function byPhases() {
    return form.querySelector("[name=by][value=phases]").checked;
  }

  function showBy() {
    form.querySelectorAll("[data-by]").forEach((d) => (d.hidden = d.dataset.by !== (byPhases() ? "phases" : "once")));
  }

  /** One phase's inputs (a fieldset), filled from `phase` if given. */
  function addPhase(phase = null) {
    const list = $("#plan-phases");
    const n = list.children.length + 1;
    const box = el("fieldset", null, { class: "phase" });
    box.append(el("legend", `Phase ${n}`));
    const t = options().threshold_percent;
    box.append(
      labelled("Name", el("input", null, { name: "label", maxlength: "200", placeholder: "e.g. protection" })),
      labelled("From week", numberInput("from_week", { min: "0", max: "520", step: "1", required: "" })),
      labelled("to week", numberInput("to_week", { min: "0", max: "520", step: "1", required: "" })),
      labelled("Threshold, %", numberInput("phase_threshold", { min: String(t.low), max: String(t.high), step: "0.1", required: "" })),
      ...ANGLES.map((a) => labelled(`${a.toUpperCase()} range, °`, el("input", null, { name: `phase_${a}`, required: "", placeholder: "low, high" }))),
    );
    const remove = el("button", "Remove", { type: "button", "aria-label": `Remove phase ${n}` });
    remove.onclick = () => box.remove();
    box.append(remove);
    if (phase) {
      box.querySelector("[name=label]").value = phase.label;
      box.querySelector("[name=from_week]").value = String(phase.from_week);
      box.querySelector("[name=to_week]").value = String(phase.to_week);
      box.querySelector("[name=phase_threshold]").value = String(phase.threshold.overall_percent);
      ANGLES.forEach((a) => {
        const r = phase.range_of_motion[`${a}_deg`];
        box.querySelector(`[name=phase_${a}]`).value = `${r.low}, ${r.high}`;
      });
    }
    list.append(box);
  }

  function resetForm() {
    editing = null;
    form.reset();
    $("#plan-phases").replaceChildren();
    form.querySelector(".error").textContent = "";
    $("#plan-editor summary").textContent = "New plan";
    form.querySelector("button[type=submit]").textContent = "Save the plan";
    showModeFields();
    showBy();
  }

  function fill(plan) {
    resetForm();
    editing = plan;
    form.name.value = plan.name;
    form.scope.value = plan.patient_id === null ? "clinic" : "patient";
    form.mode.value = plan.mode;
    ANGLES.forEach((a) => (form[`mode_${a}_deg`].value = plan[`mode_${a}_deg`] ?? ""));
    STIFFNESS.forEach(([k]) => (form[k].value = plan.stiffness[k] ?? ""));
    form.duration_s.value = String(plan.duration_s);
    form.notes.value = plan.notes;
    form.querySelector(`[name=by][value=${plan.phases.length ? "phases" : "once"}]`).checked = true;
    form.overall_percent.value = plan.threshold ? String(plan.threshold.overall_percent) : "";
    ANGLES.forEach((a) => (form[`rom_${a}`].value = plan.range_of_motion
      ? `${plan.range_of_motion[`${a}_deg`].low}, ${plan.range_of_motion[`${a}_deg`].high}` : ""));
    plan.phases.forEach((p) => addPhase(p));
    $("#plan-editor summary").textContent = `Edit plan ${plan.id}: ${plan.name}`;
    form.querySelector("button[type=submit]").textContent = "Save the changes";
    showModeFields();
    showBy();
    editor.open = true;
    form.name.focus();
  }

  /** The API body of the form (PlanCreate / PlanUpdate). */
  function readForm() {
    const data = new FormData(form);
    const body = {
      name: data.get("name"),
      patient_id: data.get("scope") === "clinic" ? null : patient.id,
      mode: data.get("mode"),
      stiffness: {},
      duration_s: Number(data.get("duration_s")),
      notes: data.get("notes") || "",
      threshold: null,
      range_of_motion: null,
      phases: [],
    };
    const held = { fixed_ar: ["ar"], fixed_position: ["pe", "se"] }[body.mode] || [];
    held.forEach((a) => (body[`mode_${a}_deg`] = data.get(`mode_${a}_deg`) === "" ? null : Number(data.get(`mode_${a}_deg`))));
    STIFFNESS.forEach(([k]) => {
      if (data.get(k) !== "") body.stiffness[k] = Number(data.get(k));
    });
    if (byPhases()) {
      body.phases = [...$("#plan-phases").children].map((box, i) => ({
        label: box.querySelector("[name=label]").value,
        from_week: Number(box.querySelector("[name=from_week]").value),
        to_week: Number(box.querySelector("[name=to_week]").value),
        threshold: { overall_percent: Number(box.querySelector("[name=phase_threshold]").value) },
        range_of_motion: readRange(box, "phase_", `phase ${i + 1}`, true),
      }));
      if (!body.phases.length) throw new Error("phases: add at least one phase, or choose one range and threshold for the whole plan");
    } else {
      if (data.get("overall_percent") !== "") body.threshold = { overall_percent: Number(data.get("overall_percent")) };
      body.range_of_motion = readRange(form, "rom_", "the plan's range of motion", false);
    }
    return body;
  }

  form.onsubmit = async (event) => {
    event.preventDefault();
    const submit = form.querySelector("button[type=submit]");
    submit.disabled = true;
    form.querySelector(".error").textContent = "";
    try {
      const body = readForm();
      if (editing) await api(`/api/plans/${editing.id}`, { method: "PUT", json: body });
      else await api("/api/plans", { method: "POST", json: body });
      resetForm();
      editor.open = false;
      await refresh();
    } catch (e) {
      form.querySelector(".error").textContent = e.message;
    } finally {
      submit.disabled = false;
    }
  };

  /** The week after surgery today from the profile's surgery date (when the profile has one), else null. */
  function profileWeek() {
    if (!patient || !patient.surgery_date) return null;
    return Math.floor((Date.now() - Date.parse(`${patient.surgery_date}T00:00:00Z`)) / (7 * DAY_MS));
  }

  /** What a session from `plan` would take for range and threshold now (first, in bold), and its phases. */
  function appliesCell(plan) {
    const cell = el("td");
    if (!plan.phases.length) {
      cell.textContent = `${plan.threshold ? thresholdText(plan.threshold) : "the patient's threshold"}; ` +
        `${plan.range_of_motion ? rangeText(plan.range_of_motion) : "the patient's range"}`;
      return cell;
    }
    const typed = $("#plan-week").value;
    const week = typed !== "" ? Number(typed) : profileWeek();
    const phase = week === null ? plan.phases[0] : plan.phases.find((p) => p.from_week <= week && week <= p.to_week);
    const weeks = (p) => `weeks ${p.from_week}–${p.to_week}${p.label ? ` (${p.label})` : ""}`;
    const now = week === null ? "No week known: the first phase" : `Week ${week}`;
    cell.append(el("strong", phase ? `${now}, ${weeks(phase)}: ${thresholdText(phase.threshold)}; ${rangeText(phase.range_of_motion)}`
      : `Week ${week}: no phase of this plan (a session from it is refused)`));
    const list = el("ul", null, { class: "phases" });
    plan.phases.forEach((p) => list.append(el("li", `${weeks(p)}: ${thresholdText(p.threshold)}; ${rangeText(p.range_of_motion)}`)));
    cell.append(list);
    return cell;
  }

  function modeText(plan) {
    const held = ANGLES.filter((a) => plan[`mode_${a}_deg`] !== null).map((a) => `${a.toUpperCase()} ${plan[`mode_${a}_deg`]}°`);
    return plan.mode.replace("_", " ") + (held.length ? ` (held ${held.join(", ")})` : "");
  }

  function stiffnessText(plan) {
    const given = STIFFNESS.filter(([k]) => plan.stiffness[k] !== null && plan.stiffness[k] !== undefined);
    return `${plan.duration_s} s; ` + (given.length ? given.map(([k]) => `${k} ${plan.stiffness[k]}`).join(", ") : "default stiffness");
  }

  function action(text, what, run) {
    const b = el("button", text, { type: "button", "aria-label": `${text} ${what}` });
    b.onclick = async () => {
      b.disabled = true;
      listError.textContent = "";
      try {
        await run();
      } catch (e) {
        listError.textContent = e.message;
      } finally {
        b.disabled = false;
      }
    };
    return b;
  }

  /** Create a session from `plan` with the New session form's maps and robot, start it, open its screen. */
  async function startFrom(plan) {
    const sf = document.querySelector("#session-form");
    const body = { patient_id: patient.id, plan_id: plan.id, backend: sf.backend.value || "mujoco" };
    if (sf.map_id.value) body.map_id = Number(sf.map_id.value);
    if (body.backend === "mujoco") Object.assign(body, { scenario: sf.scenario.value, rate_hz: Number(sf.rate_hz.value), realtime: sf.realtime.checked });
    const week = $("#plan-week").value;
    if (week !== "" && plan.phases.length) body.week_after_surgery = Number(week);
    const created = await api("/api/sessions", { method: "POST", json: body });
    try {
      await api(`/api/sessions/${created.id}/start`, { method: "POST" });
    } catch (e) {
      throw new Error(`Session ${created.id} was created from plan “${plan.name}” but not started: ${e.message}`);
    }
    location.href = `/patient/${created.id}`;
  }

  function render() {
    $("#plans-table tbody").replaceChildren(
      ...plans.map((plan) => {
        const what = `plan ${plan.id}, ${plan.name}`;
        const actions = el("span");
        actions.append(
          action("Start session", what, () => startFrom(plan)),
          action("Edit", what, async () => fill(plan)),
          action("Delete", what, async () => {
            if (!window.confirm(`Delete the plan “${plan.name}”${plan.patient_id === null ? " (used by the whole clinic)" : ""}? ` +
              "Sessions made from it keep its name and what they took from it.")) return;
            await api(`/api/plans/${plan.id}`, { method: "DELETE" });
            await refresh();
          }),
        );
        const tr = el("tr", null, { "data-plan": String(plan.id) });
        [plan.name, plan.patient_id === null ? "whole clinic" : "this patient", modeText(plan)].forEach((t) => tr.append(el("td", t)));
        tr.append(appliesCell(plan), el("td", stiffnessText(plan)));
        const cell = el("td");
        cell.append(actions);
        tr.append(cell);
        return tr;
      }),
    );
    $("#plans-empty").hidden = plans.length > 0;
    const week = profileWeek();
    $("#plans-week-note").textContent = week !== null
      ? `Surgery on ${patient.surgery_date}: week ${week} after it today. A plan with phases uses that week, or the week you enter.`
      : "The profile has no surgery date: a plan with phases uses the week you enter here, or else its first phase " +
        "(the session says which).";
  }

  async function refresh() {
    if (!patient) return;
    const id = patient.id;
    const listed = await api(`/api/plans?patient_id=${id}`);
    if (!patient || patient.id !== id) return; // another patient opened meanwhile
    plans = listed;
    render();
  }

  $("#plan-week").oninput = () => render();

  /** Show the panel for patient `p` (another patient: the form and errors are cleared first). */
  async function show(p) {
    if (!built) build();
    if (!patient || patient.id !== p.id) {
      resetForm();
      editor.open = false;
      listError.textContent = "";
      $("#plan-week").value = "";
      plans = [];
      $("#plans-table tbody").replaceChildren();
    }
    patient = p;
    await refresh();
  }

  return { show };
}
