// The calibration wizard: collect a wand wave from the running session, see each camera's
// coverage fill in live (the nine image regions of the calibration report), calibrate, read the
// report's reasons, save the rig (and run the session on it). The server does the work (/api/calibration); this panel shows
// what the status stream says.
"use strict";

class CalibrationWizard {
  constructor() {
    this.$ = (id) => document.getElementById(id);
    this.message = this.$("calib-message");
    this.reportShown = null;
    this.$("btn-calib-collect").onclick = () => this.start();
    this.$("btn-calib-stop").onclick = () => this.act({ action: "stop" }, "collection stopped");
    this.$("btn-calib-clear").onclick = () => this.act({ action: "clear" }, "cleared");
    this.$("btn-calib-solve").onclick = () => this.calibrate();
    this.$("btn-calib-save").onclick = () => this.save(false);
    this.$("btn-floor-collect").onclick = () => this.startFloor();
    this.$("btn-floor-set").onclick = () => this.setFloor();
    this.$("btn-mask-learn").onclick = () => this.act({ action: "mask_start" }, "learning the mask: keep the volume empty");
    this.$("btn-mask-clear").onclick = () => this.act({ action: "mask_clear" }, "mask cleared");
    this.$("calib-single").onchange = () => { this.$("calib-wand-mm").disabled = this.$("calib-single").checked; };
  }

  say(text, isError) {
    this.message.textContent = text;
    this.message.style.color = isError ? "#f77" : "#fc6";
  }

  async act(body, note) {
    const { ok, data } = await postJSON("/api/calibration", body);
    if (!ok) { this.say(data.error, true); return null; }
    this.show(data);
    if (note) this.say(note);
    return data;
  }

  start() {
    const single = this.$("calib-single").checked;
    const wandMm = single ? 0 : Number(this.$("calib-wand-mm").value);
    if (!single && !(wandMm > 0)) { this.say("give the wand length in mm (or tick single marker)", true); return; }
    return this.act({ action: "start", wand_mm: wandMm },
      single ? "collecting: wave the marker through the whole volume" : "collecting: wave the wand through the whole volume");
  }

  startFloor() {
    const legs = ["floor-x-mm", "floor-y-mm", "floor-h-mm"].map((id) => Number(this.$(id).value));
    return this.act({ action: "floor_start", x_leg_mm: legs[0], y_leg_mm: legs[1], marker_height_mm: legs[2] },
      "collecting the L-frame: keep it still");
  }

  async setFloor() {
    this.say("setting the floor…");
    const data = await this.act({ action: "floor_set" });
    if (data && data.floor && data.floor.result) {
      const ok = data.floor.result.ok;
      this.say(ok ? "floor set: save the rig" : "the floor could not be set: see the reasons", !ok);
    }
  }

  async calibrate() {
    this.say("calibrating…");
    this.solving = true;
    this.$("btn-calib-solve").disabled = true;
    const data = await this.act({ action: "calibrate" });
    this.solving = false;
    this.showCollection(this.lastCollection);
    if (data && data.report) this.say(data.report.ok ? `calibrated: ${data.report.status}` : "the calibration failed: see the reasons", !data.report.ok);
  }

  async save(overwrite) {
    const path = this.$("calib-path").value;
    const use = this.$("calib-use").checked;
    const { ok, status, data } = await postJSON("/api/calibration", { action: "save", path, overwrite, use });
    if (status === 409 && data.exists) {
      if (window.confirm(`${data.path} exists. Overwrite it?`)) return this.save(true);
      this.say("not saved");
      return;
    }
    if (!ok) { this.say(data.error, true); return; }
    this.show(data);
    this.say(`rig saved to ${data.saved}` + (data.report ? " (report beside it)" : "") +
      (use ? "; the session runs on it now" : ""));
  }

  // From the status stream (while a collection exists) and from every action's answer.
  show(state) {
    if (!state) return;
    this.showCollection(state.collection);
    this.showReport(state.report);
    this.showFloor(state.floor);
    this.showMask(state.mask);
    const saveable = (state.report && state.report.ok) || (state.floor && state.floor.result && state.floor.result.ok) ||
      !!(state.mask && state.mask.cameras);
    this.$("calib-save-row").hidden = !saveable;
  }

  showMask(mask) {
    const box = this.$("calib-mask");
    box.dataset.state = !mask ? "idle" : mask.collecting ? "collecting" : mask.cameras ? "learnt" : "failed";
    this.$("btn-mask-learn").disabled = !!(mask && mask.collecting);
    this.$("mask-progress").textContent = !mask ? "" : mask.collecting ?
      `${mask.frames} of ${mask.target_frames} frames` : mask.cameras ?
      `learnt from ${mask.frames} frames (${mask.empty_frames} empty): save the rig to use it` : "";
    const out = this.$("mask-result");
    const key = JSON.stringify(mask ? [mask.cameras, mask.error] : null);
    if (out.dataset.key === key) return;
    out.dataset.key = key;
    out.innerHTML = "";
    if (!mask || mask.collecting) return;
    if (mask.error) {
      const p = document.createElement("p");
      p.className = "message";
      p.style.color = "#f77";
      p.textContent = mask.error;
      out.append(p);
      return;
    }
    const table = document.createElement("table");
    table.className = "calib-table";
    table.id = "mask-table";
    table.innerHTML = "<thead><tr><th>camera</th><th>regions</th><th>masked</th><th>moving, unmasked</th></tr></thead><tbody></tbody>";
    for (const cam of mask.cameras) {
      const row = table.tBodies[0].insertRow();
      for (const text of [cam.name, String(cam.regions), `${cam.percent.toFixed(2)} %`, String(cam.moving_spots)]) {
        row.insertCell().textContent = text;
      }
    }
    out.append(table);
  }

  showFloor(floor) {
    const box = this.$("calib-floor");
    const collection = floor ? floor.collection : null;
    box.dataset.state = !floor ? "idle" : floor.result ? (floor.result.ok ? "set" : "failed")
      : collection.collecting ? "collecting" : "collected";
    this.$("btn-floor-set").disabled = !(collection && collection.frames > 0);
    this.$("floor-progress").textContent = collection ?
      `${collection.frames} frames, ${collection.usable_frames} with the three markers in two or more cameras (on ${floor.on})` : "";
    const result = floor ? floor.result : null;
    const out = this.$("floor-result");
    const key = JSON.stringify(result);
    if (out.dataset.key === key) return;
    out.dataset.key = key;
    out.innerHTML = "";
    if (!result) return;
    const p = document.createElement("p");
    p.id = "floor-summary";
    p.textContent = result.ok ?
      `floor set: legs ${result.x_leg_mm.toFixed(1)} and ${result.y_leg_mm.toFixed(1)} mm, corner ${result.corner_angle_deg.toFixed(2)}°` :
      "the floor could not be set";
    out.append(p);
    if (result.reasons.length) {
      const ul = document.createElement("ul");
      for (const reason of result.reasons) { const li = document.createElement("li"); li.textContent = reason; ul.append(li); }
      out.append(ul);
    }
  }

  showCollection(collection) {
    this.lastCollection = collection;
    const panel = this.$("calib-collection");
    panel.hidden = !collection;
    this.$("btn-calib-stop").disabled = !(collection && collection.collecting);
    // Calibrate waits for the frames the calibration needs (every camera's, seen by the server).
    const solve = this.$("btn-calib-solve");
    solve.disabled = this.solving || !(collection && collection.ready);
    solve.title = !collection ? "collect a wand wave first" :
      collection.ready ? "camera poses from the collected frames" : collection.waiting_for;
    this.$("btn-calib-collect").disabled = !!(collection && collection.collecting);
    const wizard = this.$("calibration");
    wizard.dataset.state = !collection ? "idle" : collection.collecting ? "collecting" : "collected";
    if (!collection) return;
    wizard.dataset.usable = String(collection.usable_frames);
    wizard.dataset.frames = String(collection.frames);
    const progress = this.$("calib-progress");
    // A replayed take has its own length: the bar fills when every frame of it is in; live, at
    // the recommended number of frames seen by two or more cameras.
    const [value, goal] = collection.take_frames ? [collection.frames, collection.take_frames]
      : [collection.usable_frames, collection.recommended_frames];
    progress.max = goal;
    progress.value = Math.min(value, goal);
    const of = collection.take_frames ?
      `of the take's ${collection.take_frames} frames, ${collection.frames} collected` +
      (collection.whole_take ? ": the whole take" : "") :
      `of ${collection.frames}; ${collection.recommended_frames}+ recommended`;
    this.$("calib-progress-text").textContent = `${collection.usable_frames} frames seen by two or more cameras (${of})`;
    const waiting = this.$("calib-waiting");
    waiting.textContent = collection.ready ? "" : collection.waiting_for;
    waiting.hidden = collection.ready;
    const grid = this.$("calib-cameras");
    if (grid.children.length !== collection.cameras.length) {
      grid.innerHTML = "";
      for (const cam of collection.cameras) grid.append(regionsBox(cam.name, false));
    }
    collection.cameras.forEach((cam, i) => {
      const box = grid.children[i];
      box.dataset.covered = String(cam.regions_covered);
      box.dataset.framesSeen = String(cam.frames_seen);
      paintRegions(box, cam.regions, collection.region_min_samples, "wand samples");
      box.querySelector(".calib-caption").textContent = `${cam.name}: ${cam.regions_covered}/9 regions, ${cam.frames_seen} frames`;
    });
    showLegend(this.$("calib-legend"), collection.region_min_samples, "wand samples seen by two or more cameras");
  }

  showReport(report) {
    const area = this.$("calib-report");
    area.hidden = !report;
    const key = report ? JSON.stringify([report.status, report.time_s, report.frames]) : null;
    if (key === this.reportShown) return;
    this.reportShown = key;
    if (!report) return;
    area.dataset.status = report.status;
    // The table's regions and the picture come from the same counts with the same threshold.
    const min = report.region_min_samples;
    const covered = (cam) => cam.coverage.filter((n) => n >= min).length;
    const rows = report.cameras.map((cam) =>
      `<tr data-camera=""><td></td><td>${cam.frames_seen}</td><td>${cam.outliers}</td>` +
      `<td>${cam.rms_px.toFixed(3)}</td><td class="regions">${covered(cam)}/9</td></tr>`).join("");
    const wand = report.wand.frames ?
      `<p>wand: ${report.wand.frames} frames, mean ${report.wand.mean_mm.toFixed(2)} mm, RMS error ` +
      `${report.wand.rms_error_mm.toFixed(2)} mm (max ${report.wand.max_error_mm.toFixed(2)})</p>` : "";
    area.innerHTML =
      `<p><b id="calib-status">${report.status}</b>: ${report.frames.used} of ${report.frames.total} frames used, ` +
      `rig in the frame of <span id="calib-reference"></span> until the floor is set (below)</p>` +
      `<table class="calib-table" id="calib-report-table"><thead><tr><th>camera</th><th>frames</th><th>outliers</th>` +
      `<th>rms px</th><th>regions</th></tr></thead><tbody>${rows}</tbody></table>${wand}` +
      `<ul id="calib-reasons">${report.reasons.map(() => "<li></li>").join("")}</ul>` +
      `<div id="calib-coverage" class="coverage-picture" role="img" aria-label="where each camera saw the wand"></div>` +
      `<div id="calib-report-legend" class="calib-legend"></div>`;
    area.querySelector("#calib-reference").textContent = report.reference_camera;
    area.querySelectorAll("#calib-report-table tbody tr").forEach((tr, i) => {
      tr.dataset.camera = report.cameras[i].name;
      tr.cells[0].textContent = report.cameras[i].name;
    });
    area.querySelectorAll("#calib-reasons li").forEach((li, i) => { li.textContent = report.reasons[i]; });
    const picture = area.querySelector("#calib-coverage");
    for (const cam of report.cameras) {
      const box = regionsBox(cam.name, true);
      box.dataset.covered = String(covered(cam));
      paintRegions(box, cam.coverage, min, "used observations");
      box.querySelector(".calib-caption").textContent = `${cam.name}: ${covered(cam)}/9`;
      picture.append(box);
    }
    showLegend(area.querySelector("#calib-report-legend"), min, "wand observations the calibration used");
  }
}

// One camera's nine image regions (row-major from the top left, as the report counts them).
function regionsBox(name, withCounts) {
  const box = document.createElement("div");
  box.className = "calib-camera";
  box.dataset.camera = name;
  box.innerHTML = `<div class="calib-regions${withCounts ? " counts" : ""}">${"<span></span>".repeat(9)}</div>` +
    `<div class="calib-caption"></div>`;
  return box;
}

// Covered (the count the "k/9 regions" uses), a few samples, or none: the legend's three colours.
function regionClass(count, min) {
  return count >= min ? "covered" : count > 0 ? "few" : "none";
}

function paintRegions(box, counts, min, what) {
  const cells = box.querySelectorAll(".calib-regions span");
  counts.forEach((count, k) => {
    cells[k].className = regionClass(count, min);
    cells[k].dataset.count = String(count);
    cells[k].title = `${count} ${what}`;
    if (box.querySelector(".calib-regions.counts")) cells[k].textContent = String(count);
  });
}

function showLegend(element, min, what) {
  const key = `${min} ${what}`;
  if (element.dataset.key === key) return;
  element.dataset.key = key;
  element.innerHTML = "";
  const entries = [
    ["covered", `covered: ${min} or more ${what} (counted in k/9 regions)`],
    ["few", `${min > 2 ? `1 to ${min - 1}` : "1"}: too few to count as covered`],
    ["none", "none"],
  ];
  for (const [kind, text] of entries) {
    const item = document.createElement("span");
    item.className = "legend-item";
    item.dataset.kind = kind;
    item.innerHTML = `<span class="swatch ${kind}"></span>`;
    item.append(document.createTextNode(text));
    element.append(item);
  }
}

window.CalibrationWizard = CalibrationWizard;
