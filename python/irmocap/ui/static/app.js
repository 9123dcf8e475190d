// The studio page: one WebSocket of sampled frames and status, the session bar, and the views.
// window.studio exposes what the page last received (for people debugging, and the tests).
"use strict";

const $ = (id) => document.getElementById(id);

const studio = {
  hello: null,
  lastFrame: null,
  lastStatus: null,
  framesReceived: 0,
  cameras: new CameraViews($("cameras")),
  scene: new Scene3D($("scene"), $("scene-message"), $("joint-label")),
  mocap: new MocapPanel(),
  calibration: new CalibrationWizard(),
  seeking: false,
};
window.studio = studio;

function connect() {
  // /?hz=10 asks the server for fewer frames a second (a slow machine, a remote screen).
  if (!STUDIO_TOKEN) { showAccessProblem("This page has no token for the studio."); setState("disconnected"); return; }
  const hz = new URLSearchParams(location.search).get("hz");
  const ws = new WebSocket(withToken(`ws://${location.host}/ws${hz ? `?hz=${encodeURIComponent(hz)}` : ""}`));
  ws.onmessage = (event) => {
    const message = JSON.parse(event.data);
    if (message.type === "hello") onHello(message);
    else if (message.type === "frame") onFrame(message);
    else if (message.type === "status") onStatus(message);
    else if (message.type === "error") $("events").prepend(listItem(message.message));
  };
  ws.onclose = async () => {
    setState("disconnected");
    // A studio started again has a new token: this page's is refused (403), and retrying cannot help.
    const probe = await apiFetch("/api/state").catch(() => null);
    if (probe && probe.status === 403) { showAccessProblem("The studio refused this page's token."); return; }
    setTimeout(connect, 1000);
  };
}

function onHello(hello) {
  studio.hello = hello;
  studio.lastFrame = null;  // a new server counts its frames (seq) from 0
  studio.pending = null;
  document.title = `irmocap studio · ${hello.source}`;
  studio.cameras.setup(hello.cameras);
  studio.cameras.actorColours = (hello.actors || []).map((a) => a.colour);
  studio.scene.setup(hello);
  studio.mocap.setup(hello);
  const last = Math.max(0, (hello.frame_count || 1) - 1);
  $("seek").max = String(last);
  $("seek-frame").max = String(last);
  for (const id of ["seek", "seek-frame", "btn-seek", "btn-back"]) {
    $(id).disabled = !hello.seekable;
    if (!hello.seekable) $(id).title = "a live source cannot seek";
  }
  $("btn-record").disabled = !hello.recorder;
  onStatus(hello.status);
}

// A sampled frame: its images decode first, then everything the frame changes is painted in one
// animation frame (a frame that arrives meanwhile replaces one not painted yet).
async function onFrame(frame) {
  studio.framesReceived++;
  const images = await studio.cameras.decode(frame);
  if (studio.pending && studio.pending.frame.seq > frame.seq) return;  // a newer one is decoded already
  const queued = !!studio.pending;
  studio.pending = { frame, images };
  if (!queued) requestAnimationFrame(paintPending);
}

function paintPending() {
  if (!studio.pending) return;  // a new hello dropped it (drawn on the old rig)
  const { frame, images } = studio.pending;
  studio.pending = null;
  if (studio.lastFrame && studio.lastFrame.seq > frame.seq) return;
  studio.lastFrame = frame;
  studio.cameras.draw(frame, images);
  studio.scene.draw(frame, true);
  const index = $("frame-index");
  index.textContent = String(frame.index);
  index.dataset.frame = String(frame.index);
  // The skeleton line: the actor the MoCap panel tunes (the one actor's, or the chosen one's).
  const tuned = (frame.skeletons || []).find((s) => s.name === studio.mocap.actor) || frame.skeleton;
  setText("skeleton-status", tuned ? `${tuned.status}${tuned.complete ? ", complete" : ""}` : "no actor");
  setText("skeleton-joints", tuned ? String(tuned.num_set) : "–");
  // The slower widgets (seek bar, timings) follow at the status rate: every repaint costs.
  const now = performance.now();
  if (now - (studio.lastSlowUpdate || 0) < 250) return;
  studio.lastSlowUpdate = now;
  if (!studio.seeking) $("seek").value = String(frame.index);
  const body = $("timings").querySelector("tbody");
  const stages = [...Object.entries(frame.timings_ms), ["pipeline", frame.pipeline_ms]];
  if (body.rows.length !== stages.length) {
    body.innerHTML = "";
    for (const [stage] of stages) body.append(row(stage, ""));
  }
  stages.forEach(([, ms], i) => { body.rows[i].cells[1].textContent = ms.toFixed(3); });
}

// Changes the DOM only when the text changes (no needless layout and repaint).
function setText(id, text) {
  const el = $(id);
  if (el.textContent !== text) el.textContent = text;
}

function onStatus(status) {
  if (!status) return;
  studio.lastStatus = status;
  setState(status.state);
  setText("fps", status.fps.toFixed(0));
  setText("pipeline-ms", status.pipeline_ms_median == null ? "–" :
    `${status.pipeline_ms_median.toFixed(2)} (p90 ${status.pipeline_ms_p90.toFixed(2)})`);
  setText("dropped", String(status.source_dropped));
  setText("skipped", String(status.ui_skipped));
  const health = $("camera-health");
  const healthKey = JSON.stringify([status.cameras, status.rig_inconsistent]);
  if (health.dataset.key !== healthKey) {
    health.dataset.key = healthKey;
    health.innerHTML = "";
    for (const cam of status.cameras) {
      const dot = document.createElement("span");
      dot.className = `cam-dot${cam.healthy ? "" : " bad"}`;
      dot.textContent = cam.name;
      const problems = [];
      if (cam.dropped) problems.push(`${cam.dropped} frames without an image`);
      if (cam.moved) problems.push(cam.drift_note);
      dot.title = problems.length ? `${cam.name}: ${problems.join("; ")}` : `${cam.name}: every frame arrived`;
      if (cam.moved) dot.textContent = `${cam.name} moved`;
      health.append(dot);
    }
    if (status.rig_inconsistent) {
      const dot = document.createElement("span");
      dot.className = "cam-dot bad";
      dot.textContent = "rig inconsistent";
      dot.title = status.cameras.length === 2
        ? "the two cameras stopped agreeing: one of them moved (with two cameras it cannot be told which): calibrate again"
        : "the cameras stopped agreeing and no one camera explains it (more than one moved?): calibrate again";
      health.append(dot);
    }
  }
  const events = $("events");
  const eventsKey = JSON.stringify(status.events);
  if (events.dataset.key !== eventsKey) {
    events.dataset.key = eventsKey;
    events.innerHTML = "";
    for (const e of status.events.slice().reverse()) {
      events.append(listItem(`frame ${e.frame}: ${e.kind}${e.camera >= 0 ? ` (camera ${e.camera})` : ""} ${e.message}`));
    }
  }
  const speed = status.paced ? String(status.speed) : "max";
  if ([...$("speed").options].some((o) => o.value === speed) && document.activeElement !== $("speed")) $("speed").value = speed;
  studio.mocap.showCapture(status.capture);
  showRecording(status.recording);
  studio.mocap.showRunning(status.configs, status.config_version);
  if (status.calibration) studio.calibration.show(status.calibration);
}

// The Rec button shows whether a recording runs; the status line what it wrote.
function showRecording(recording) {
  const active = !!recording && !recording.finished;
  studio.recording = active;
  const button = $("btn-record");
  button.classList.toggle("recording", active);
  button.textContent = active ? "■ Stop rec" : "● Rec";
  const el = $("record-status");
  el.dataset.state = !recording ? "none" : recording.finished ? "finished" : "recording";
  setText("record-status", !recording ? "" :
    `${recording.finished ? "recorded" : "recording"} ${recording.written} frames` +
    (recording.dropped ? `, ${recording.dropped} dropped` : "") + ` → ${recording.folder}` +
    (recording.error ? ` (${recording.error})` : ""));
}

$("btn-record").onclick = async () => {
  let body = { action: "stop" };
  if (!studio.recording) {
    const path = window.prompt("Record from this frame on into the session folder:", "takes/take1");
    if (!path) return;
    body = { action: "start", path };
  }
  const { ok, data } = await postJSON("/api/record", body);
  if (!ok) { $("events").prepend(listItem(data.error)); setText("record-status", data.error); return; }
  showRecording(data.recording);
};

function setState(state) {
  const el = $("state");
  if (el.textContent === state) return;
  el.textContent = state;
  el.className = `state ${state}`;
  document.body.dataset.state = state;
}

function row(a, b) {
  const tr = document.createElement("tr");
  tr.innerHTML = `<td>${a}</td><td>${b}</td>`;
  return tr;
}

function listItem(text) {
  const li = document.createElement("li");
  li.textContent = text;
  return li;
}

async function transport(body) {
  const { ok, data } = await postJSON("/api/transport", body);
  studio.transportsDone = (studio.transportsDone || 0) + 1;  // answered requests (tests wait on it)
  document.body.dataset.transportsDone = String(studio.transportsDone);
  if (!ok) { $("events").prepend(listItem(data.error)); return; }
  onStatus(data);
}

function currentFrame() { return studio.lastFrame ? studio.lastFrame.index : 0; }

$("btn-start").onclick = () => transport({ action: "start" });
$("btn-stop").onclick = () => transport({ action: "stop" });
$("btn-play").onclick = () => transport({ action: "play" });
$("btn-pause").onclick = () => transport({ action: "pause" });
$("btn-step").onclick = () => transport({ action: "step", frames: 1 });
$("btn-back").onclick = async () => {
  await transport({ action: "pause" });
  await transport({ action: "seek", frame: Math.max(0, currentFrame() - 1) });
};
$("btn-seek").onclick = () => transport({ action: "seek", frame: Number($("seek-frame").value) });
$("seek-frame").addEventListener("keydown", (e) => { if (e.key === "Enter") $("btn-seek").click(); });
$("seek").addEventListener("input", () => { studio.seeking = true; $("seek-frame").value = $("seek").value; });
$("seek").addEventListener("change", async () => {
  await transport({ action: "seek", frame: Number($("seek").value) });
  studio.seeking = false;
});
$("speed").addEventListener("change", () => {
  const value = $("speed").value;
  transport(value === "max" ? { action: "speed", paced: false, speed: 1 } : { action: "speed", paced: true, speed: Number(value) });
});
document.querySelectorAll(".scene-buttons button").forEach((b) => { b.onclick = () => studio.scene.setView(b.dataset.view); });

connect();
