// Shared by the pages: the bearer token (kept in sessionStorage: gone when the tab closes), API calls that
// send it, and the login form. No framework and no build step: the server serves these files as they are.

const TOKEN_KEY = "cuffguard.token";

export function token() {
  return sessionStorage.getItem(TOKEN_KEY);
}

// The clinic's time zone (GET /api/options' clinic_timezone; CUFFGUARD_TIMEZONE): every time a page shows is in
// it; the API's times are UTC (ISO 8601), and so are the times the pages send.
let clinicZone = "UTC";

export function setClinicZone(zone) {
  clinicZone = zone || "UTC";
}

export function clinicZoneName() {
  return clinicZone;
}

function wallParts(date, seconds) {
  const format = new Intl.DateTimeFormat("en-GB", {
    timeZone: clinicZone, year: "numeric", month: "2-digit", day: "2-digit", hour: "2-digit", minute: "2-digit",
    second: seconds ? "2-digit" : undefined, hourCycle: "h23",
  });
  return Object.fromEntries(format.formatToParts(date).map((p) => [p.type, p.value]));
}

/** An API time (ISO 8601, UTC) as the clinic reads it, in its time zone: "2026-12-15 03:04" (with `seconds`:
 * "03:04:05"); "" for none. */
export function formatTime(iso, { seconds = false } = {}) {
  if (!iso) return "";
  const p = wallParts(new Date(iso), seconds);
  return `${p.year}-${p.month}-${p.day} ${p.hour}:${p.minute}${seconds ? `:${p.second}` : ""}`;
}

/** A wall time in the clinic's zone (an <input type="datetime-local"> value, "2026-12-15T09:30") as a UTC ISO
 * time for the API. */
export function clinicTimeToUtc(local) {
  const [date, time = "00:00"] = local.split("T");
  const [y, mo, d] = date.split("-").map(Number);
  const [h, mi] = time.split(":").map(Number);
  const wall = Date.UTC(y, mo - 1, d, h, mi);
  const offsetAt = (t) => {
    const p = wallParts(new Date(t), true);
    return Date.UTC(+p.year, +p.month - 1, +p.day, +p.hour, +p.minute, +p.second) - t;
  };
  let t = wall - offsetAt(wall);
  t = wall - offsetAt(t); // again at the instant found: right across a change of the zone's offset
  return new Date(t).toISOString();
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
  plan_id: "therapy plan",
  week_after_surgery: "week after surgery",
  record_number: "record number",
  date_of_birth: "date of birth",
  surgery_date: "surgery date",
  responsible_clinician_id: "responsible clinician",
  from_week: "from week",
  to_week: "to week",
};

/** One entry of a 422's detail as a clinician reads it: the field in words, then the message. */
function fieldMessage(d) {
  const parts = (d.loc || []).filter((p) => typeof p === "string" && !["body", "query", "path"].includes(p));
  const msg = String(d.msg || "invalid");
  if (!parts.length) return msg;
  const name = parts[parts.length - 1];
  const words = FIELD_WORDS[name] || name.replaceAll("_", " ");
  for (const named of [`${parts.join(".")}:`, `${name}:`]) {
    if (msg.startsWith(named)) return `${words}:${msg.slice(named.length)}`; // the server named it: in words
  }
  return `${words}: ${msg}`;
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

const CHANGE_FORM = `
  <form>
    <h2>Choose your own password</h2>
    <p>This account still has a temporary password (the one the server made, or one an administrator set). Choose
      your own to go on: at least 15 characters (a few unrelated words are easiest), not a common one.</p>
    <label for="new-password">New password</label>
    <input id="new-password" name="new_password" type="password" autocomplete="new-password" minlength="15" required>
    <label for="new-password-again">New password again</label>
    <input id="new-password-again" name="again" type="password" autocomplete="new-password" minlength="15" required>
    <button type="submit">Change password</button>
    <p class="error" role="alert"></p>
  </form>`;

/** The token for `credentials` (a FormData or URLSearchParams of username and password); Error with the reason. */
async function fetchToken(credentials) {
  const response = await fetch("/api/auth/token", { method: "POST", body: new URLSearchParams(credentials) });
  const body = await response.json();
  if (!response.ok) throw new Error(typeof body.detail === "string" ? body.detail : "login failed");
  return body;
}

/** An account that must replace its one-time password (the first start's): ask for a new one in `box`, change
 * it (PUT /api/users/me/password with the one-time login's token), then log in with it; resolves then. */
function changeOneTimePassword(box, username, current, oneTimeToken) {
  box.innerHTML = CHANGE_FORM;
  const form = box.querySelector("form");
  const error = box.querySelector(".error");
  return new Promise((resolve) => {
    form.onsubmit = async (event) => {
      event.preventDefault();
      error.textContent = "";
      const data = new FormData(form);
      if (data.get("new_password") !== data.get("again")) {
        error.textContent = "the two new passwords differ";
        return;
      }
      const change = { current_password: current, new_password: data.get("new_password") };
      const response = await fetch("/api/users/me/password", {
        method: "PUT",
        headers: { Authorization: `Bearer ${oneTimeToken}`, "Content-Type": "application/json" },
        body: JSON.stringify(change),
      });
      if (!response.ok) {
        const body = await response.json().catch(() => ({}));
        error.textContent = Array.isArray(body.detail) ? body.detail.map(fieldMessage).join("; ") : String(body.detail || response.status);
        return;
      }
      try {
        const body = await fetchToken({ username, password: change.new_password });
        sessionStorage.setItem(TOKEN_KEY, body.access_token);
        box.hidden = true;
        resolve();
      } catch (e) {
        error.textContent = e.message;
      }
    };
  });
}

/** Show the login form in `box` until a login succeeds (and a one-time password is replaced); resolves then. */
export function login(box) {
  if (!box.querySelector("#username")) box.innerHTML = LOGIN_FORM; // (not the change-password form)
  box.hidden = false;
  const form = box.querySelector("form");
  const error = box.querySelector(".error");
  return new Promise((resolve) => {
    form.onsubmit = async (event) => {
      event.preventDefault();
      error.textContent = "";
      const data = new FormData(form);
      try {
        const body = await fetchToken(data);
        if (body.must_change_password) {
          await changeOneTimePassword(box, data.get("username"), data.get("password"), body.access_token);
          resolve();
          return;
        }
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
