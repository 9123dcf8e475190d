"""Who may use the studio, and where it may write.

The studio is a network service on the user's machine, and any web page in the user's browser can
send it requests (a form POST, a fetch, a WebSocket, DNS rebinding). So, as Jupyter does:

- a secret token made per launch and printed in the page's URL, required on every API call (header ``X-Irmocap-Token``, or ``?token=`` where a header cannot be set: the
  WebSocket and images) and on ``/ws``;
- the Host header must name the address the studio serves on (DNS rebinding points a foreign
  name at 127.0.0.1), and an Origin, where the browser sends one, must be the studio's own;
- POST bodies are JSON only with ``Content-Type: application/json`` (a "simple" cross-site form
  or text/plain POST needs no CORS preflight);
- every path a request names is confined to one folder (`confine_path`).

A non-loopback address is served only when asked for explicitly (``--allow-remote``): there the
token alone guards the studio, since the names it is reached by are the network's.
"""

from __future__ import annotations

import hmac
import ipaddress
import secrets
from pathlib import Path

from aiohttp import web

TOKEN_HEADER = "X-Irmocap-Token"
TOKEN_QUERY = "token"
LOOPBACK_NAMES = ("localhost", "127.0.0.1", "::1")
WILDCARD_HOSTS = ("0.0.0.0", "::", "")
# What the studio serves without the token: the page itself, its code and three.js (no data in
# them; the page finds its token in its address or its tab's storage, and says so when it has
# none). The Host and Origin checks still apply.
PUBLIC_PATHS = ("/",)
PUBLIC_PREFIXES = ("/static/", "/vendor/")

_FORBIDDEN_PAGE = """<!doctype html><meta charset="utf-8"><title>irmocap studio: token needed</title>
<body style="font-family: sans-serif; max-width: 40em; margin: 3em auto">
<h1>irmocap studio</h1>
<p>{reason}</p>
<p>Open the address that <code>irmocap ui</code> printed when it started: it carries
<code>?token=...</code>, the secret of this launch.</p></body>
"""


def new_token() -> str:
    """A per-launch secret (256 bits, URL-safe)."""
    return secrets.token_urlsafe(32)


def is_loopback(host: str) -> bool:
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def check_bind_address(host: str, allow_remote: bool) -> None:
    """A studio reachable from the network only when the user says so."""
    if not is_loopback(host) and not allow_remote:
        raise ValueError(f"--host {host or '(all addresses)'} serves the studio to the network: anyone who can reach "
                         "it and has the token controls the session and reads its files; add --allow-remote if "
                         "the network is yours, or keep the default 127.0.0.1")


def _split_host_header(value: str) -> tuple[str, int | None]:
    """'name:port', '[v6]:port', 'name' -> (name lower-cased without brackets, port or None)."""
    value = value.strip().lower()
    if value.startswith("["):
        name, _, rest = value[1:].partition("]")
        port_text = rest[1:] if rest.startswith(":") else ""
    else:
        name, _, port_text = value.partition(":") if value.count(":") == 1 else (value, "", "")
    try:
        port = int(port_text) if port_text else None
    except ValueError:
        return "", -1
    return name, port


class AccessPolicy:
    """The token, the Host and Origin rules and the JSON rule, as an aiohttp middleware."""

    def __init__(self, token: str, bind_host: str, allow_remote: bool = False) -> None:
        if not token or len(token) < 16:
            raise ValueError("the studio's token must be at least 16 characters")
        check_bind_address(bind_host, allow_remote)
        self.token = token
        self.bind_host = bind_host
        # Names the Host header may carry: on a loopback address, the loopback names (DNS rebinding
        # gives a foreign name); on one named address, that address; on all addresses (remote
        # allowed), any name the network has for this machine, so only the token guards it.
        if is_loopback(bind_host):
            self.allowed_names: set[str] | None = {*LOOPBACK_NAMES, bind_host.lower().strip("[]")}
        elif bind_host in WILDCARD_HOSTS:
            self.allowed_names = None
        else:
            self.allowed_names = {bind_host.lower().strip("[]")}

    def _host_refusal(self, request: web.Request) -> str | None:
        header = request.headers.get("Host")
        if header is None:
            return "a request without a Host header"
        name, port = _split_host_header(header)
        local = request.transport.get_extra_info("sockname") if request.transport else None
        local_port = local[1] if local else None
        if port == -1 or (port is not None and local_port is not None and port != local_port):
            return f"Host {header!r} is not the port the studio serves on"
        if self.allowed_names is not None and name not in self.allowed_names:
            return f"Host {header!r} is not the address the studio serves on"
        return None

    def _origin_refusal(self, request: web.Request) -> str | None:
        origin = request.headers.get("Origin")
        if origin is None:
            return None  # not sent by a browser for its own same-origin GETs, nor by scripts
        if origin.lower() != f"http://{request.headers.get('Host', '').lower()}":
            return f"requests from {origin!r} (another site) are refused"
        return None

    def token_given(self, request: web.Request) -> bool:
        given = request.headers.get(TOKEN_HEADER) or request.query.get(TOKEN_QUERY, "")
        return hmac.compare_digest(given.encode(), self.token.encode())

    @web.middleware
    async def middleware(self, request: web.Request, handler):
        refusal = self._host_refusal(request) or self._origin_refusal(request)
        public = request.path in PUBLIC_PATHS or request.path.startswith(PUBLIC_PREFIXES)
        if refusal is None and not public and not self.token_given(request):
            refusal = "this request lacks the studio's token" if not (
                request.headers.get(TOKEN_HEADER) or request.query.get(TOKEN_QUERY)) else "the token is wrong"
        if refusal is not None:
            return _forbidden(request, refusal)
        if request.method == "POST" and request.content_type != "application/json":
            return web.json_response({"error": f"send JSON with Content-Type: application/json, not "
                                               f"{request.content_type!r}"}, status=415)
        response = await handler(request)
        # The token is in the page's URL: never hand it to another site, and never be framed.
        response.headers.setdefault("Referrer-Policy", "no-referrer")
        response.headers.setdefault("X-Frame-Options", "DENY")
        response.headers.setdefault("Content-Security-Policy", "frame-ancestors 'none'")
        return response


def _forbidden(request: web.Request, reason: str) -> web.Response:
    if request.path.startswith("/api/") or request.path == "/ws":
        return web.json_response({"error": f"forbidden: {reason}; use the address irmocap ui printed "
                                           "(it carries ?token=...)"}, status=403)
    return web.Response(text=_FORBIDDEN_PAGE.format(reason=reason.replace("<", "&lt;")), status=403,
                        content_type="text/html", headers={"Referrer-Policy": "no-referrer"})


def confine_path(workdir: Path, value: object, key: str = "path", suffix: str | None = None,
                 folder: str = "the studio's folder", option: str = "--workdir") -> Path:
    """The file a request names, inside `workdir`: a relative path without '..' or '~', which
    stays inside the folder once symlinks are followed. `suffix` is added when missing (before the
    check, so that the file actually written is the one checked). `folder` and `option` name the
    folder and the `irmocap ui` option that chooses it in the messages."""
    if not isinstance(value, str) or not value.strip():
        raise ValueError(f"give a file name ('{key}')")
    text = value.strip()
    where = f"a path inside {folder} {workdir}"
    if "\x00" in text:
        raise ValueError(f"{key} holds a NUL character: give {where}")
    relative = Path(text)
    if text.startswith("~") or relative.is_absolute() or text.startswith(("/", "\\")):
        raise ValueError(f"{text!r} is not inside {folder}: give {where} (no absolute path or '~'; "
                         f"start irmocap ui with {option} to write elsewhere)")
    if ".." in relative.parts:
        raise ValueError(f"{text!r} climbs out with '..': give {where}")
    if suffix is not None and relative.suffix != suffix:
        relative = relative.with_name(relative.name + suffix)
    root = workdir.resolve()
    resolved = (root / relative).resolve()
    if not resolved.is_relative_to(root):
        raise ValueError(f"{text!r} leads out of {folder} through a symlink: give {where}")
    return root / relative
