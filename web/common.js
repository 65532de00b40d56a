// Shared by the pages: the bearer token (kept in sessionStorage: gone when the tab closes), API calls that
// send it, and the login form. No framework and no build step: the server serves these files as they are.

const TOKEN_KEY = "cuffguard.token";

export function token() {
  return sessionStorage.getItem(TOKEN_KEY);
}

export class ApiError extends Error {
  constructor(status, message) {
    super(message);
    this.status = status;
  }
}

// The words a clinician knows for the API's field names (others: the name with spaces)
const FIELD_WORDS = {
  overall_percent: "threshold",
  per_tendon_percent: "threshold per tendon",
  upper_arm_length_m: "upper arm length",
  body_mass_kg: "body mass",
  p_base_shoulder_m: "shoulder position",
  mode_ar_deg: "held axial rotation (AR)",
  mode_pe_deg: "held plane of elevation (PE)",
  mode_se_deg: "held shoulder elevation (SE)",
  ar_deg: "AR range",
  pe_deg: "PE range",
  se_deg: "SE range",
  k_high_pos: "stiffness in a zone",
  k_low_pos: "stiffness when safe",
  k_high_rot: "rotational stiffness in a zone",
  k_low_rot: "rotational stiffness when safe",
  duration_s: "duration",
  rate_hz: "control rate",
  map_id: "strain maps",
};

/** One entry of a 422's detail as a clinician reads it: the field in words, then the message. */
function fieldMessage(d) {
  const parts = (d.loc || []).filter((p) => typeof p === "string" && !["body", "query", "path"].includes(p));
  const msg = String(d.msg || "invalid");
  if (!parts.length) return msg;
  const name = parts[parts.length - 1];
  if (msg.startsWith(`${name}:`) || msg.startsWith(`${parts.join(".")}:`)) return msg; // the server named it
  return `${FIELD_WORDS[name] || name.replaceAll("_", " ")}: ${msg}`;
}

/** Call the API with the token: the JSON answer, or with `blob: true` the body as a Blob (a PNG, a file). Give
 * `json` for a JSON body or `body` for another (a FormData upload). ApiError with the server's message. */
export async function api(path, options = {}) {
  const { json, blob, ...init } = options;
  const headers = { ...(init.headers || {}) };
  if (token()) headers.Authorization = `Bearer ${token()}`;
  if (json !== undefined) {
    headers["Content-Type"] = "application/json";
    init.body = JSON.stringify(json);
  }
  const response = await fetch(path, { ...init, headers });
  if (!response.ok) {
    let message = `${response.status} ${response.statusText}`;
    try {
      const body = await response.json();
      if (body && typeof body.detail === "string") message = body.detail;
      else if (body && Array.isArray(body.detail)) message = body.detail.map(fieldMessage).join("; ");
    } catch (_) {
      /* not JSON: keep the status line */
    }
    if (response.status === 401) sessionStorage.removeItem(TOKEN_KEY);
    throw new ApiError(response.status, message);
  }
  if (blob) return response.blob();
  return response.status === 204 ? null : response.json();
}

const LOGIN_FORM = `
  <form>
    <h2>Log in</h2>
    <label for="username">User name</label>
    <input id="username" name="username" autocomplete="username" required>
    <label for="password">Password</label>
    <input id="password" name="password" type="password" autocomplete="current-password" required>
    <button type="submit">Log in</button>
    <p class="error" role="alert"></p>
  </form>`;

/** Show the login form in `box` until a login succeeds; resolves then. */
export function login(box) {
  if (!box.querySelector("form")) box.innerHTML = LOGIN_FORM;
  box.hidden = false;
  const form = box.querySelector("form");
  const error = box.querySelector(".error");
  return new Promise((resolve) => {
    form.onsubmit = async (event) => {
      event.preventDefault();
      error.textContent = "";
      const data = new FormData(form);
      try {
        const response = await fetch("/api/auth/token", { method: "POST", body: new URLSearchParams(data) });
        const body = await response.json();
        if (!response.ok) throw new Error(typeof body.detail === "string" ? body.detail : "login failed");
        sessionStorage.setItem(TOKEN_KEY, body.access_token);
        box.hidden = true;
        resolve();
      } catch (e) {
        error.textContent = e.message;
      }
    };
  });
}

export function logout() {
  sessionStorage.removeItem(TOKEN_KEY);
  location.reload();
}

/** Run `start` once logged in; a 401 later (expired token) shows the login again and restarts. */
export async function withLogin(box, start) {
  for (;;) {
    if (!token()) await login(box);
    try {
      await start();
      return;
    } catch (e) {
      if (!(e instanceof ApiError && e.status === 401)) throw e;
    }
  }
}
