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
    this.$("btn-calib-solve").disabled = true;
    const data = await this.act({ action: "calibrate" });
    this.$("btn-calib-solve").disabled = false;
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
    const panel = this.$("calib-collection");
    panel.hidden = !collection;
    this.$("btn-calib-stop").disabled = !(collection && collection.collecting);
    this.$("btn-calib-solve").disabled = !(collection && collection.frames > 0);
    this.$("btn-calib-collect").disabled = !!(collection && collection.collecting);
    const wizard = this.$("calibration");
    wizard.dataset.state = !collection ? "idle" : collection.collecting ? "collecting" : "collected";
    if (!collection) return;
    wizard.dataset.usable = String(collection.usable_frames);
    const progress = this.$("calib-progress");
    progress.max = collection.recommended_frames;
    progress.value = Math.min(collection.usable_frames, collection.recommended_frames);
    this.$("calib-progress-text").textContent =
      `${collection.usable_frames} frames seen by two or more cameras (of ${collection.frames}; ` +
      `${collection.recommended_frames}+ recommended)`;
    const grid = this.$("calib-cameras");
    if (grid.children.length !== collection.cameras.length) {
      grid.innerHTML = "";
      for (const cam of collection.cameras) {
        const box = document.createElement("div");
        box.className = "calib-camera";
        box.innerHTML = `<div class="calib-regions">${"<span></span>".repeat(9)}</div><div class="calib-caption"></div>`;
        box.dataset.camera = cam.name;
        grid.append(box);
      }
    }
    collection.cameras.forEach((cam, i) => {
      const box = grid.children[i];
      box.dataset.covered = String(cam.regions_covered);
      const cells = box.querySelectorAll(".calib-regions span");
      cam.regions.forEach((count, k) => {
        const covered = count >= collection.region_min_samples;
        cells[k].className = covered ? "covered" : count > 0 ? "few" : "";
        cells[k].title = `${count} samples`;
      });
      box.querySelector(".calib-caption").textContent = `${cam.name}: ${cam.regions_covered}/9 regions, ${cam.frames_seen} frames`;
    });
  }

  showReport(report) {
    const area = this.$("calib-report");
    area.hidden = !report;
    const key = report ? JSON.stringify([report.status, report.time_s, report.frames]) : null;
    if (key === this.reportShown) return;
    this.reportShown = key;
    if (!report) return;
    area.dataset.status = report.status;
    const rows = report.cameras.map((cam) =>
      `<tr><td>${cam.name}</td><td>${cam.frames_seen}</td><td>${cam.outliers}</td>` +
      `<td>${cam.rms_px.toFixed(3)}</td><td>${Math.round(cam.coverage_fraction * 9)}/9</td></tr>`).join("");
    const wand = report.wand.frames ?
      `<p>wand: ${report.wand.frames} frames, mean ${report.wand.mean_mm.toFixed(2)} mm, RMS error ` +
      `${report.wand.rms_error_mm.toFixed(2)} mm (max ${report.wand.max_error_mm.toFixed(2)})</p>` : "";
    area.innerHTML =
      `<p><b id="calib-status">${report.status}</b>: ${report.frames.used} of ${report.frames.total} frames used, ` +
      `rig in the frame of ${report.reference_camera} until the floor is set (below)</p>` +
      `<table class="calib-table"><thead><tr><th>camera</th><th>frames</th><th>outliers</th><th>rms px</th>` +
      `<th>regions</th></tr></thead><tbody>${rows}</tbody></table>${wand}` +
      `<ul id="calib-reasons">${report.reasons.map((r) => `<li></li>`).join("")}</ul>` +
      `<img id="calib-coverage" alt="where each camera saw the wand" src="${withToken(`/api/calibration/coverage.png?t=${Date.now()}`)}">`;
    area.querySelectorAll("#calib-reasons li").forEach((li, i) => { li.textContent = report.reasons[i]; });
  }
}

window.CalibrationWizard = CalibrationWizard;
