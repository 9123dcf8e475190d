// The MoCap panel: the thesis' MoCap window (SYSTEM.md §8) applied live to the running fitter.
// Every control sends only what it changed; the server validates, applies the new MocapConfig
// from the next frame and answers with the whole configuration, which the panel then shows.
// Several actors (irmocap ui --actor ...): the panel tunes one actor at a time, chosen in its
// actor selector (each actor's name in its colour); every request names that actor, and the
// panel shows that actor's configuration (each one's from its own .mocap).
"use strict";

const LIMB_ROWS = [
  ["shoulder_elbow_mm", "shoulder – elbow"], ["elbow_wrist_mm", "elbow – wrist"], ["hip_knee_mm", "hip – knee"],
  ["knee_ankle_mm", "knee – ankle"], ["ankle_foot_mm", "ankle – foot"], ["wrist_band_mm", "wrist band"],
];

class MocapPanel {
  constructor() {
    this.$ = (id) => document.getElementById(id);
    this.message = this.$("mocap-message");
    this.config = null;
    this.configs = {};        // every actor's configuration, by name (what the server last sent)
    this.actor = null;        // the actor the panel tunes
    this.configPaths = {};    // each actor's .mocap (where Load and Save start from)
    this.configVersion = -1;  // the server's count of configuration changes, of what is shown
    this.timers = {};
  }

  setup(hello) {
    const enabled = hello.has_actor;
    this.$("no-actor").hidden = enabled;
    this.$("mocap-panel").hidden = !enabled;
    if (!enabled) return;
    const actors = hello.actors || [];
    this.configPaths = { ...(hello.config_paths || {}) };
    if (!actors.some((a) => a.name === this.actor)) this.actor = actors.length ? actors[0].name : null;
    this._buildActorSelect(actors);
    this.$("config-path").value = this.configPaths[this.actor] || hello.config_path || "actor.mocap";
    // The RAW export holds one actor's skeleton: none for several actors.
    this.$("export-section").hidden = !hello.export_capacity;
    this.$("export-several").hidden = !!hello.export_capacity;
    this.$("export-capacity").textContent = String(hello.export_capacity);
    this.$("export-folder").textContent = hello.exports_dir;
    this.$("export-count").max = String(hello.export_capacity);
    if (!this.built) {  // once: a later hello (a new rig, a restarted server) keeps the controls
      this._buildDistances();
      this._wire();
      this.built = true;
    }
    this.configVersion = -1;  // a new server counts from 0
    this.showAll(hello.configs, hello.config_version);
  }

  // One option per actor, named and coloured as the 3D view draws it; hidden for one actor.
  _buildActorSelect(actors) {
    const select = this.$("actor-select");
    select.innerHTML = "";
    for (const a of actors) {
      const option = document.createElement("option");
      option.value = a.name;
      option.textContent = a.name;
      option.style.color = a.colour;
      select.append(option);
    }
    select.value = this.actor || "";
    this.colours = Object.fromEntries(actors.map((a) => [a.name, a.colour]));
    this.$("actor-row").hidden = actors.length < 2;
    this._markActor();
    if (!select.dataset.wired) {
      select.dataset.wired = "1";
      select.addEventListener("change", () => this.choose(select.value));
    }
  }

  _markActor() {
    const panel = this.$("mocap-panel");
    panel.dataset.actor = this.actor || "";
    this.$("actor-select").style.color = (this.colours || {})[this.actor] || "";
  }

  // The panel now tunes `actor`: its configuration and its .mocap in the controls.
  choose(actor) {
    for (const key of Object.keys(this.timers)) { clearTimeout(this.timers[key]); this.timers[key] = null; }
    this.configPaths[this.actor] = this.$("config-path").value;
    this.actor = actor;
    this.$("actor-select").value = actor;
    this.$("config-path").value = this.configPaths[actor] || `${actor}.mocap`;
    this._markActor();
    if (this.configs[actor]) this.show(this.configs[actor]);
    this.say(`tuning ${actor}`);
  }

  // Every actor's configuration (from a hello, an answer or the status); shows the chosen one's.
  showAll(configs, version) {
    if (!configs || !this.actor || !configs[this.actor]) return;
    if (version !== undefined && version < this.configVersion) return;
    this.configs = configs;
    this.show(configs[this.actor], version);
  }

  say(text, isError) {
    this.message.textContent = text;
    this.message.style.color = isError ? "#f77" : "#fc6";
  }

  _buildDistances() {
    const body = this.$("distances").querySelector("tbody");
    body.innerHTML = "";
    for (const [field, label] of LIMB_ROWS) {
      const row = document.createElement("tr");
      row.innerHTML = `<td>${label}</td>`;
      for (const side of ["left", "right"]) {
        const cell = document.createElement("td");
        const max = field === "wrist_band_mm" ? 150 : 700;
        cell.innerHTML = `<input type="range" min="0" max="${max}" step="1" id="dist-${side}-${field}"
                           data-side="${side}" data-field="${field}"><output></output>`;
        row.append(cell);
      }
      body.append(row);
    }
  }

  _wire() {
    const slider = (id, key) => {
      const input = this.$(id);
      input.addEventListener("input", () => {
        this.$(`${id}-out`).textContent = input.value;
        const value = Number(input.value);  // now: a configuration shown meanwhile resets the control
        this._debounced(key, () => this.change({ [key]: value }));
      });
    };
    slider("arm-accuracy", "arm_accuracy_mm");
    slider("leg-accuracy", "leg_accuracy_mm");
    document.querySelectorAll(".head-rot").forEach((input) => {
      input.addEventListener("input", () => {
        input.nextElementSibling.textContent = input.value;
        const angles = [...document.querySelectorAll(".head-rot")].map((i) => Number(i.value));
        this._debounced("head", () => this.change({ head_rotation_deg: angles }));
      });
    });
    this.$("distances").querySelectorAll("input[type=range]").forEach((input) => {
      input.addEventListener("input", () => {
        input.nextElementSibling.textContent = input.value;
        const { side, field } = input.dataset;
        const value = Number(input.value);
        this._debounced(`${side}.${field}`, () => this.change({ [side]: { [field]: value } }));
      });
    });
    this.$("btn-copy-lr").onclick = () => this.change({ right: { ...this.config.left } }, "left copied to right");
    this.$("btn-copy-rl").onclick = () => this.change({ left: { ...this.config.right } }, "right copied to left");
    this.$("btn-reset").onclick = () => this.reset();
    this.$("btn-load").onclick = () => this.load();
    this.$("btn-save").onclick = () => this.save(false);
    this.$("btn-params").onclick = () => this.showParameters();
    this.$("btn-params-close").onclick = () => this.$("params-dialog").close();
    this.$("btn-print").onclick = () => window.print();
    this.$("btn-export").onclick = () => this.exportData();
  }

  _debounced(key, fn) {
    clearTimeout(this.timers[key]);
    this.timers[key] = setTimeout(async () => { await fn(); this.timers[key] = null; }, 80);
  }

  // Shows a configuration in every control (one older than the one shown is dropped: a status
  // built before a change can arrive after the change's answer).
  show(config, version) {
    if (!config) return;
    if (version !== undefined) {
      if (version < this.configVersion) return;
      this.configVersion = version;
    }
    this.config = config;
    const set = (id, value) => { this.$(id).value = value; const out = this.$(`${id}-out`); if (out) out.textContent = value; };
    set("arm-accuracy", config.arm_accuracy_mm);
    set("leg-accuracy", config.leg_accuracy_mm);
    document.querySelectorAll(".head-rot").forEach((input) => {
      input.value = config.head_rotation_deg[Number(input.dataset.axis)];
      input.nextElementSibling.textContent = input.value;
    });
    for (const side of ["left", "right"]) {
      for (const [field] of LIMB_ROWS) {
        const input = this.$(`dist-${side}-${field}`);
        input.value = config[side][field];
        input.nextElementSibling.textContent = Number(config[side][field]).toFixed(0);
      }
    }
    document.body.dataset.armAccuracy = String(config.arm_accuracy_mm);
  }

  async change(changes, note) {
    const actor = this.actor;
    const { ok, data } = await postJSON("/api/config", { changes, actor });
    if (!ok) { this.say(data.error, true); if (this.config) this.show(this.config); return; }
    this.showAll(data.configs, data.config_version);
    this.say((note || `applied ${Object.keys(changes).join(", ")}`) + this._forWhom(actor));
  }

  _forWhom(actor) { return Object.keys(this.configs).length > 1 ? ` (${actor})` : ""; }

  async reset() {
    if (!window.confirm("Reset every MoCap parameter to its default? The current values are lost unless saved.")) {
      this.say("reset cancelled");
      return;
    }
    const actor = this.actor;
    const { ok, data } = await postJSON("/api/config/reset", { actor });
    if (!ok) { this.say(data.error, true); return; }
    this.showAll(data.configs, data.config_version);
    this.say("reset to the defaults" + this._forWhom(actor));
  }

  async load() {
    const actor = this.actor;
    const { ok, data } = await postJSON("/api/config/load", { path: this.$("config-path").value, actor });
    if (!ok) { this.say(data.error, true); return; }
    this.configPaths[actor] = data.path;
    this.showAll(data.configs, data.config_version);
    this.say(`loaded ${data.path}` + this._forWhom(actor));
  }

  async save(overwrite) {
    const path = this.$("config-path").value;
    const { ok, status, data } = await postJSON("/api/config/save", { path, overwrite, actor: this.actor });
    if (status === 409 && data.exists) {
      if (window.confirm(`${data.path} exists. Overwrite it?`)) return this.save(true);
      this.say("not saved");
      return;
    }
    if (!ok) { this.say(data.error, true); return; }
    this.say(`saved ${data.path}`);
  }

  async showParameters() {
    const response = await apiFetch(`/api/config/listing?actor=${encodeURIComponent(this.actor || "")}`);
    const text = await response.text();
    this.$("params-text").textContent = text;
    this.$("params-dialog").showModal();
  }

  // Into the exports folder the server names; an existing file is never replaced: the server
  // picks the next free numbered name and the panel says which file is written.
  async exportData() {
    const count = Number(this.$("export-count").value);
    const body = { path: this.$("export-path").value, count: Number.isInteger(count) ? count : -1 };
    const { ok, data } = await postJSON("/api/export", body);
    if (!ok) { this.say(data.error, true); return; }
    this.say(`exporting ${data.count} records to ${data.path}` +
      (data.renamed ? ` (${data.asked.split("/").pop()} exists: kept)` : ""));
  }

  // From the status stream: the running configurations (the chosen actor's shown unless a control
  // is being moved).
  showRunning(configs, version) {
    if (!configs || !this.actor || Object.values(this.timers).some((t) => t !== null)) return;
    if (version < this.configVersion) return;
    this.configs = configs;
    const config = configs[this.actor];
    if (!config) return;
    if (JSON.stringify(config) !== JSON.stringify(this.config)) this.show(config, version);
    else this.configVersion = version;
  }

  // From the status stream: the capture's progress.
  showCapture(capture) {
    if (!capture) return;
    const el = this.$("export-status");
    el.dataset.state = capture.state;
    el.dataset.path = capture.path || "";
    el.textContent = capture.state === "idle" ? "" :
      `${capture.state} ${capture.captured}/${capture.requested}` + (capture.path ? ` → ${capture.path}` : "") +
      (capture.error ? `: ${capture.error}` : "");
  }
}

window.MocapPanel = MocapPanel;
window.postJSON = postJSON;
