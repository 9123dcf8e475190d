// Talking to the studio's server: every API call and the WebSocket carry this launch's token,
// which arrives in the page's address (?token=..., printed by `irmocap ui`). It is kept in the
// tab's sessionStorage so a reload finds it, and taken out of the address bar (history, screen shares).
"use strict";

const STUDIO_TOKEN = (() => {
  const params = new URLSearchParams(location.search);
  const fromUrl = params.get("token");
  if (fromUrl) {
    sessionStorage.setItem("irmocap-token", fromUrl);
    params.delete("token");
    const rest = params.toString();
    history.replaceState(null, "", location.pathname + (rest ? `?${rest}` : "") + location.hash);
  }
  return fromUrl || sessionStorage.getItem("irmocap-token") || "";
})();

// Without the token (opened by hand, or the studio restarted with a new one) nothing works: say so.
function showAccessProblem(text) {
  let banner = document.getElementById("access-problem");
  if (!banner) {
    banner = document.createElement("div");
    banner.id = "access-problem";
    banner.setAttribute("role", "alert");
    banner.style.cssText = "position:fixed;top:0;left:0;right:0;z-index:1000;padding:1em;background:#7a1f1f;color:#fff;";
    document.body.prepend(banner);
  }
  banner.textContent = `${text} Open the address that irmocap ui printed when it started: it carries ?token=..., ` +
                       "the secret of this launch.";
}

// A URL with the token in its query: for what cannot send a header (WebSocket, <img>).
function withToken(url) {
  return `${url}${url.includes("?") ? "&" : "?"}token=${encodeURIComponent(STUDIO_TOKEN)}`;
}

function apiFetch(url, options = {}) {
  return fetch(url, { ...options, headers: { ...(options.headers || {}), "X-Irmocap-Token": STUDIO_TOKEN } });
}

async function postJSON(url, body) {
  const response = await apiFetch(url, { method: "POST", headers: { "Content-Type": "application/json" },
                                         body: JSON.stringify(body || {}) });
  let data = {};
  try { data = await response.json(); } catch (e) { data = { error: `HTTP ${response.status}` }; }
  return { ok: response.ok, status: response.status, data };
}
