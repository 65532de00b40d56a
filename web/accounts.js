// Accounts in the dashboard: your own password (everyone), and for a clinician with the admin right the list of
// accounts, a new one, deactivate / reactivate (asked first), the admin right, a password reset (the account must
// change it at its next login). Each is a call of /api/users (docs/api.md); the audit trail records them.

import { api, formatTime } from "/web/common.js";

function el(tag, text, attrs = {}) {
  const e = document.createElement(tag);
  if (text !== undefined && text !== null) e.textContent = text;
  Object.entries(attrs).forEach(([k, v]) => e.setAttribute(k, v));
  return e;
}

async function guarded(control, errorBox, action) {
  control.disabled = true;
  errorBox.textContent = "";
  try {
    await action();
  } catch (e) {
    errorBox.textContent = e.message;
  } finally {
    control.disabled = false;
  }
}

/** The change-your-own-password form in `form` (current, new, new again): PUT /api/users/me/password; then the
 * page asks for a login with the new password (tokens from before stop working). */
export function ownPasswordForm(form, { onChanged }) {
  const error = form.querySelector(".error");
  const status = form.querySelector("[role=status]");
  form.onsubmit = (event) => {
    event.preventDefault();
    const data = new FormData(form);
    guarded(form.querySelector("button"), error, async () => {
      status.textContent = "";
      if (data.get("new_password") !== data.get("again")) throw new Error("the two new passwords differ");
      await api("/api/users/me/password", {
        method: "PUT",
        json: { current_password: data.get("current_password"), new_password: data.get("new_password") },
      });
      form.reset();
      status.textContent = "Your password is changed. Log in again with the new one.";
      onChanged();
    });
  };
}

const ROLE_WORDS = { clinician: "clinician", patient: "patient", service: "service (scripts)" };

function stateText(u) {
  if (!u.active) return "deactivated";
  return u.must_change_password ? "active, must choose a new password" : "active";
}

/** The accounts panel in `section` (its table, its new-account form, its reset form) for the admin `me`. */
export function accountsPanel(section, { me }) {
  const tbody = section.querySelector("#accounts tbody");
  const error = section.querySelector("#accounts-error");
  const createForm = section.querySelector("#account-form");
  const resetForm = section.querySelector("#reset-form");
  let resetting = null; // the account whose password the reset form sets

  function actionButton(text, label, action) {
    const b = el("button", text, { type: "button", "aria-label": label });
    b.onclick = () => guarded(b, error, async () => {
      await action();
      await refresh();
    });
    return b;
  }

  function actions(u) {
    const cell = el("td");
    if (u.id === me.id) {
      cell.append(el("span", "(you)", { class: "muted" }));
      return cell;
    }
    if (u.active) {
      cell.append(actionButton("Deactivate", `Deactivate ${u.username}`, async () => {
        const question = `Deactivate the account ${u.username}? It is logged out at once and cannot log in until` +
          " it is reactivated. Nothing else changes.";
        if (window.confirm(question)) await api(`/api/users/${u.id}`, { method: "PATCH", json: { active: false } });
      }));
    } else {
      cell.append(actionButton("Reactivate", `Reactivate ${u.username}`, async () => {
        if (window.confirm(`Reactivate the account ${u.username}? It can log in again.`)) {
          await api(`/api/users/${u.id}`, { method: "PATCH", json: { active: true } });
        }
      }));
    }
    const reset = el("button", "Reset password", { type: "button", "aria-label": `Reset password of ${u.username}` });
    reset.onclick = () => {
      resetting = u;
      resetForm.hidden = false;
      resetForm.querySelector("#reset-who").textContent = u.username;
      resetForm.querySelector("input[name=password]").focus();
    };
    cell.append(reset);
    if (u.role === "clinician") {
      const give = !u.is_admin;
      const text = give ? "Make admin" : "Remove admin";
      cell.append(actionButton(text, `${text} ${u.username}`, async () => {
          const question = give
            ? `Give ${u.username} the admin right (manage accounts, read the audit trail)?`
            : `Take the admin right from ${u.username}?`;
          if (window.confirm(question)) await api(`/api/users/${u.id}`, { method: "PATCH", json: { is_admin: give } });
        }));
    }
    return cell;
  }

  async function refresh() {
    const users = await api("/api/users");
    tbody.replaceChildren(...users.map((u) => {
      const tr = el("tr");
      const who = u.role === "patient" ? `${ROLE_WORDS[u.role]} (patient ${u.patient_id})` : ROLE_WORDS[u.role];
      [u.username, who, u.is_admin ? "yes" : "", stateText(u), formatTime(u.created_at)]
        .forEach((text) => tr.append(el("td", text)));
      if (!u.active) tr.classList.add("inactive");
      tr.append(actions(u));
      return tr;
    }));
  }

  const roleSelect = createForm.role;
  const patientLabel = createForm.querySelector("[data-for-role=patient]");
  const adminLabel = createForm.querySelector("[data-for-role=clinician]");
  const showRoleFields = () => {
    patientLabel.hidden = roleSelect.value !== "patient";
    adminLabel.hidden = roleSelect.value !== "clinician";
  };
  roleSelect.onchange = showRoleFields;
  showRoleFields();
  createForm.onsubmit = (event) => {
    event.preventDefault();
    const data = new FormData(createForm);
    const body = { username: data.get("username").trim(), role: data.get("role"), password: data.get("password") };
    if (body.role === "patient") body.patient_id = Number(data.get("patient_id"));
    if (body.role === "clinician") body.is_admin = data.get("is_admin") === "on";
    guarded(createForm.querySelector("button"), createForm.querySelector(".error"), async () => {
      await api("/api/users", { method: "POST", json: body });
      createForm.reset();
      showRoleFields();
      await refresh();
    });
  };
  resetForm.onsubmit = (event) => {
    event.preventDefault();
    const password = new FormData(resetForm).get("password");
    guarded(resetForm.querySelector("button[type=submit]"), resetForm.querySelector(".error"), async () => {
      await api(`/api/users/${resetting.id}`, { method: "PATCH", json: { password } });
      resetForm.reset();
      resetForm.hidden = true;
      await refresh();
    });
  };
  resetForm.querySelector("button[type=button]").onclick = () => {
    resetForm.reset();
    resetForm.hidden = true;
  };
  return { refresh };
}
