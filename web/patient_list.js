// The dashboard's patient list: search (name or record number), sort (name, surgery date, last session), filter
// (archived shown or not, the responsible clinician), every one a GET /api/patients query, kept in the page's
// address (?search=&sort=&archived=&clinician=) so that a reload keeps the view. Plain form controls: the
// keyboard and screen readers use them as they are; the count of patients shown is announced (role=status).

import { api, formatTime } from "/web/common.js";

const SEARCH_DELAY_MS = 250; // a search runs once the typing pauses

const $ = (selector, root = document) => root.querySelector(selector);

function cell(content) {
  const td = document.createElement("td");
  if (content instanceof Node) td.append(content);
  else td.textContent = content ?? "";
  return td;
}

/** The patient list in `root` (the Patients section): `openButton(patient)` makes a row's Open button.
 * `refresh()` lists anew with the current filters; `patients` is the list shown. */
export function patientList(root, { openButton }) {
  const form = $("#patient-filter", root);
  const count = $("#patients-count", root);
  const body = $("#patients tbody", root);
  const state = { patients: [] };
  let timer = null;
  let shownQuery = null;

  const params = new URLSearchParams(location.search);
  form.search.value = params.get("search") || "";
  if (params.get("sort")) form.sort.value = params.get("sort");
  form.archived.checked = params.get("archived") === "include";
  const wantedClinician = params.get("clinician") || "";

  function query() {
    const q = new URLSearchParams();
    const search = form.search.value.trim();
    if (search) q.set("search", search);
    if (form.sort.value !== "id") q.set("sort", form.sort.value);
    if (form.archived.checked) q.set("archived", "include");
    if (form.clinician_id.value) q.set("clinician_id", form.clinician_id.value);
    return q;
  }

  /** The filters in the address bar (without reloading), beside the other parameters (?patient=). */
  function remember(q) {
    const url = new URL(location.href);
    ["search", "sort", "archived", "clinician"].forEach((k) => url.searchParams.delete(k));
    q.forEach((v, k) => url.searchParams.set(k === "clinician_id" ? "clinician" : k, v));
    history.replaceState(null, "", url);
  }

  async function refresh() {
    const q = query();
    const patients = await api(`/api/patients${q.size ? `?${q}` : ""}`);
    state.patients = patients;
    remember(q);
    body.replaceChildren(
      ...patients.map((p) => {
        const tr = document.createElement("tr");
        const name = document.createElement("span");
        const text = document.createElement("span");
        text.className = "name";
        text.textContent = p.name;
        name.append(text);
        if (p.archived) {
          const tag = document.createElement("span");
          tag.className = "tag";
          tag.textContent = "archived";
          name.append(" ", tag);
          tr.classList.add("archived");
        }
        tr.append(
          cell(String(p.id)), cell(name), cell(p.record_number || ""), cell(p.date_of_birth || ""),
          cell(p.diagnosis || ""), cell(p.surgery_date || ""), cell(p.responsible_clinician || ""),
          cell(formatTime(p.last_session_at)), cell(openButton(p)),
        );
        tr.dataset.patient = String(p.id);
        return tr;
      }),
    );
    const key = q.toString();
    if (key !== shownQuery) {
      // announced only when the filters changed (the list is refreshed after every action too)
      shownQuery = key;
      const filtered = q.has("search") || q.has("clinician_id");
      count.textContent = patients.length
        ? `${patients.length} patient${patients.length === 1 ? "" : "s"}${filtered ? " found" : ""}` +
          (form.archived.checked ? ", archived ones included" : "")
        : filtered ? "No patient matches the search." : "No patients yet.";
    }
    return patients;
  }

  const refreshSoon = (delay) => {
    clearTimeout(timer);
    timer = setTimeout(() => refresh().catch((e) => (count.textContent = e.message)), delay);
  };
  form.search.oninput = () => refreshSoon(SEARCH_DELAY_MS);
  form.sort.onchange = form.archived.onchange = form.clinician_id.onchange = () => refreshSoon(0);
  form.onsubmit = (event) => {
    event.preventDefault(); // Enter in the search box: search now
    refreshSoon(0);
  };

  /** The responsible clinicians' choices (GET /api/clinicians), in the filter and in `selects` (the forms). */
  async function loadClinicians(selects) {
    const clinicians = await api("/api/clinicians");
    const options = (none) => [new Option(none, ""), ...clinicians.map((c) => new Option(c.username, String(c.id)))];
    form.clinician_id.replaceChildren(...options("anyone"));
    form.clinician_id.value = clinicians.some((c) => String(c.id) === wantedClinician) ? wantedClinician : "";
    selects.forEach((select) => select.replaceChildren(...options("none")));
    return clinicians;
  }

  return {
    refresh,
    loadClinicians,
    get patients() {
      return state.patients;
    },
  };
}
