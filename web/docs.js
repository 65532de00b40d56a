// The REST API's docs (Swagger UI, served from the bundled swagger-ui package: no internet needed). The schema
// is for logged-in users (unless the server opens it, CUFFGUARD_PUBLIC_DOCS): without a token, or with one the
// server refuses, the page asks for a login first (common.js); the token then goes with the schema request and
// with every "Try it out". No inline script: the server's Content-Security-Policy allows none.
import { api, ApiError, token, withLogin } from "/web/common.js";

function render(spec) {
  window.ui = window.SwaggerUIBundle({
    spec,
    dom_id: "#swagger-ui",
    layout: "BaseLayout",
    deepLinking: true,
    presets: [window.SwaggerUIBundle.presets.apis, window.SwaggerUIBundle.SwaggerUIStandalonePreset],
    requestInterceptor: (request) => {
      if (token()) request.headers.Authorization = `Bearer ${token()}`;
      return request;
    },
  });
}

async function start() {
  render(await api("/openapi.json"));
}

try {
  await start(); // with the token of this tab, if any (or none when the docs are public)
} catch (e) {
  if (!(e instanceof ApiError && e.status === 401)) throw e;
  await withLogin(document.getElementById("login"), start);
}
