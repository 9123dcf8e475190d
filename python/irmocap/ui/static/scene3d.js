// 3D view (three.js r111, world Z up, mm): markers (confirmed / ghost), models with their axes,
// every actor's skeleton with bones, in the actor's colour and with its name over its head, the
// capture volume and the cameras; joint labels on hover.
// Renders on demand (new frame, camera move), never in a busy loop.
//
// Framing: every preset view (orbit, front, side, top) puts every camera of the rig, the capture
// volume and the first markers seen inside the picture, and is made again for each new rig (a
// hello: another server, a calibration put to use) and on resizing -- until the user moves the
// view with the mouse; a preset button frames everything again. The cameras' names are page
// elements over the picture, placed at each camera's projected centre and moved apart where they
// would overlap (cameras in a row along the line of sight), so every camera's name stays readable.
"use strict";

const MAX_MARKERS = 512;
// Of the picture's half width and half height, the part the framed points may use (the rest: the
// camera names above their glyphs, the view buttons).
const FRAME_FILL = 0.8;
const LABEL_GAP_PX = 4;
// An actor's name stands this far above its highest joint (the head).
const ACTOR_LABEL_RISE_MM = 250;

class Scene3D {
  constructor(container, messageBox, tooltip) {
    this.container = container;
    this.tooltip = tooltip;
    this.ok = typeof THREE !== "undefined";
    if (!this.ok) {
      messageBox.hidden = false;
      messageBox.textContent = "three.js is not installed on the server (apt-get install libjs-three): no 3D view";
      return;
    }
    const width = container.clientWidth || 600, height = container.clientHeight || 360;
    this.renderer = new THREE.WebGLRenderer({ antialias: false, powerPreference: "low-power" });
    this.renderer.setPixelRatio(1);
    this.renderer.setSize(width, height);
    this.renderer.domElement.id = "scene-canvas";
    container.append(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x0c0e11);
    this.camera = new THREE.PerspectiveCamera(45, width / height, 10, 50000);
    this.camera.up.set(0, 0, 1);
    this.target = new THREE.Vector3(0, 0, 900);
    this.controls = new THREE.OrbitControls(this.camera, this.renderer.domElement);
    this.controls.target.copy(this.target);
    this.controls.addEventListener("change", () => this.render());
    this.controls.addEventListener("start", () => { this.userMoved = true; });  // the mouse takes over the framing
    this.userMoved = false;
    this.rigPoints = [];      // what every preset view frames: camera centres and the volume's corners
    this.markerPoints = [];   // the first markers seen (framed too)
    this.labels = document.createElement("div");
    this.labels.className = "scene-labels";
    container.append(this.labels);
    this.cameraLabels = [];   // {name, position (world, mm), element}
    this.scene.add(new THREE.AmbientLight(0xffffff, 0.7));
    const light = new THREE.DirectionalLight(0xffffff, 0.6);
    light.position.set(2000, -3000, 4000);
    this.scene.add(light);

    // Markers: one Points cloud with per-point colours (confirmed green, ghost orange).
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute("position", new THREE.BufferAttribute(new Float32Array(MAX_MARKERS * 3), 3));
    geometry.setAttribute("color", new THREE.BufferAttribute(new Float32Array(MAX_MARKERS * 3), 3));
    geometry.setDrawRange(0, 0);
    this.markers = new THREE.Points(geometry, new THREE.PointsMaterial({ size: 30, vertexColors: THREE.VertexColors }));
    this.scene.add(this.markers);

    this.models = new THREE.Group();
    this.scene.add(this.models);
    this.modelViews = {};
    this.modelMaterial = new THREE.MeshLambertMaterial({ color: 0x4fb3ff });
    this.predictedMaterial = new THREE.MeshLambertMaterial({ color: 0x556677 });
    this.modelMarker = new THREE.BoxBufferGeometry(18, 18, 18);
    this.skeleton = new THREE.Group();
    this.scene.add(this.skeleton);
    this.actors = [];       // per actor: {name, colour, joints (name -> mesh), bones (LineSegments), label}
    this.rigObjects = new THREE.Group();  // the capture volume and the cameras, from the hello
    this.scene.add(this.rigObjects);
    this.raycaster = new THREE.Raycaster();
    this.mouse = new THREE.Vector2();
    this.renderer.domElement.addEventListener("mousemove", (e) => this._hover(e));
    this.renderer.domElement.addEventListener("mouseleave", () => { this.tooltip.hidden = true; });
    new ResizeObserver(() => this.resize()).observe(container);
    this.setView("orbit");
  }

  setup(hello) {
    if (!this.ok) return;
    // A later hello (the server restarted, or the session now runs on a new rig) replaces what
    // the previous one built: no stale cameras or joints left in the scene.
    for (const group of [this.skeleton, this.rigObjects]) {
      group.traverse((o) => { if (o.geometry) o.geometry.dispose(); });
      while (group.children.length) group.remove(group.children[0]);
    }
    for (const actor of this.actors) actor.label.remove();
    this.jointNames = hello.joint_names;
    this.jointParents = hello.joint_parents;
    const sphere = new THREE.SphereBufferGeometry(28, 12, 8);
    const several = (hello.actors || []).length > 1;
    // A session without an actor keeps one (hidden) skeleton, as before there were several.
    const actors = (hello.actors || []).length ? hello.actors : [{ name: "", colour: "#ffe14f" }];
    this.actors = actors.map(({ name, colour }) => {
      const joints = {};
      for (const joint of this.jointNames) {
        const mesh = new THREE.Mesh(sphere, new THREE.MeshLambertMaterial({ color: new THREE.Color(colour) }));
        mesh.userData.joint = joint;
        mesh.userData.actor = several ? name : "";
        mesh.visible = false;
        this.skeleton.add(mesh);
        joints[joint] = mesh;
      }
      const boneGeometry = new THREE.BufferGeometry();
      boneGeometry.setAttribute("position", new THREE.BufferAttribute(new Float32Array(this.jointNames.length * 6), 3));
      // One actor: white bones as before; several: each one's bones in its colour.
      const bones = new THREE.LineSegments(boneGeometry,
                                           new THREE.LineBasicMaterial({ color: several ? new THREE.Color(colour) : 0xffffff }));
      this.skeleton.add(bones);
      const label = document.createElement("span");
      label.className = "actor-label";
      label.dataset.actor = name;
      label.textContent = name;
      label.style.color = colour;
      label.hidden = true;
      this.labels.append(label);
      return { name, colour, joints, bones, label, top: null };
    });
    this.rigPoints = [];
    this.markerPoints = [];
    this._addVolume(hello.cameras);
    this._addCameras(hello.cameras);
    // Look from the cameras' mean horizontal direction (the actor's front).
    const mean = new THREE.Vector3();
    for (const c of hello.cameras) mean.add(new THREE.Vector3(c.center_mm[0], c.center_mm[1], 0));
    this.front = mean.length() > 1 ? mean.normalize() : new THREE.Vector3(0, -1, 0);
    this.userMoved = false;  // a new rig: frame it, whatever the view was moved to
    this.setView(this.view || "orbit");
  }

  // The (first) actor's joint meshes by name.
  get joints() { return this.actors.length ? this.actors[0].joints : {}; }

  // Capture volume: the floor grid and a 2 x 2 x 2 m box around the origin (the thesis' volume),
  // enlarged to the cameras' footprint when they stand wider apart.
  _addVolume(cameras) {
    let half = 1000;
    for (const c of cameras) half = Math.max(half, Math.min(4000, 0.6 * Math.hypot(c.center_mm[0], c.center_mm[1])));
    const grid = new THREE.GridHelper(2 * half, 10, 0x335566, 0x223344);
    grid.rotation.x = Math.PI / 2;  // GridHelper lies in XZ; the world floor is XY
    this.rigObjects.add(grid);
    const box = new THREE.Box3(new THREE.Vector3(-1000, -1000, 0), new THREE.Vector3(1000, 1000, 2000));
    this.rigObjects.add(new THREE.Box3Helper(box, 0x3a6ea5));
    this.rigObjects.add(new THREE.AxesHelper(400));
    for (let k = 0; k < 8; k++) {
      this.rigPoints.push(new THREE.Vector3(k & 1 ? box.max.x : box.min.x, k & 2 ? box.max.y : box.min.y,
                                            k & 4 ? box.max.z : box.min.z));
    }
  }

  // Each camera as a small pyramid pointing along its optical axis, and its name over the picture.
  _addCameras(cameras) {
    for (const label of this.cameraLabels) label.element.remove();
    this.cameraLabels = [];
    for (const c of cameras) {
      const r = c.rotation;  // cam_from_world; its rows are the camera axes in world
      const origin = new THREE.Vector3(...c.center_mm);
      const axis = (row, s) => new THREE.Vector3(r[row][0], r[row][1], r[row][2]).multiplyScalar(s);
      const depth = 250, w = 250 * (c.width / 2) / c.fx, h = 250 * (c.height / 2) / c.fy;
      const corners = [[-1, -1], [1, -1], [1, 1], [-1, 1]].map(([sx, sy]) =>
        origin.clone().add(axis(2, depth)).add(axis(0, sx * w)).add(axis(1, sy * h)));
      const pts = [];
      for (let i = 0; i < 4; i++) { pts.push(origin, corners[i], corners[i], corners[(i + 1) % 4]); }
      const geometry = new THREE.BufferGeometry().setFromPoints(pts);
      const glyph = new THREE.LineSegments(geometry, new THREE.LineBasicMaterial({ color: 0x4fb3ff }));
      glyph.userData.camera = c.name;
      glyph.userData.center_mm = c.center_mm;
      this.rigObjects.add(glyph);
      this.rigPoints.push(origin.clone(), ...corners);
      const element = document.createElement("span");
      element.className = "camera-label";
      element.dataset.camera = c.name;
      element.textContent = c.name;
      this.labels.append(element);
      this.cameraLabels.push({ name: c.name, position: origin.clone(), element, size: null });
    }
  }

  // The cameras' names at their projected centres, just above them; a name that would overlap
  // one placed before moves below it (then above, if the picture ends). Hidden for a camera
  // outside the picture or behind the viewer (after the user moved the view).
  _placeLabels() {
    const width = this.container.clientWidth, height = this.container.clientHeight;
    const view = this.camera.matrixWorldInverse;
    // Each actor's name over its head (hidden while it has no joint, or out of the picture).
    for (const actor of this.actors) {
      const element = actor.label;
      let visible = !!actor.top && actor.top.clone().applyMatrix4(view).z < -this.camera.near;
      let x = 0, y = 0;
      if (visible) {
        const v = actor.top.clone().project(this.camera);
        x = (v.x + 1) / 2 * width; y = (1 - v.y) / 2 * height;
        visible = x >= 0 && x <= width && y >= 0 && y <= height;
      }
      if (element.hidden === visible) element.hidden = !visible;
      if (!visible) continue;
      const transform = `translate(${Math.round(x - element.offsetWidth / 2)}px, ${Math.round(y - element.offsetHeight)}px)`;
      if (element.style.transform !== transform) element.style.transform = transform;
    }
    const placed = [];
    const items = this.cameraLabels.map((label) => {
      const inView = label.position.clone().applyMatrix4(view).z < -this.camera.near;
      const v = label.position.clone().project(this.camera);
      return { label, inView, x: (v.x + 1) / 2 * width, y: (1 - v.y) / 2 * height };
    }).sort((a, b) => a.y - b.y || a.x - b.x);
    for (const { label, inView, x, y } of items) {
      const element = label.element;
      const visible = inView && x >= 0 && x <= width && y >= 0 && y <= height;
      if (element.hidden === visible) element.hidden = !visible;
      if (!visible) continue;
      if (!label.size || !label.size[0]) label.size = [element.offsetWidth, element.offsetHeight];
      const [w, h] = label.size;
      const left = Math.min(Math.max(0, x - w / 2), Math.max(0, width - w));
      let top = Math.min(Math.max(0, y - h - LABEL_GAP_PX), Math.max(0, height - h));
      const overlapping = (t) => placed.find((r) => left < r.right && r.left < left + w && t < r.bottom && r.top < t + h);
      for (let r = overlapping(top); r; r = overlapping(top)) top = r.bottom + 1;
      if (top + h > height) {  // no room below: from the top of the column down to the first free place
        top = 0;
        for (let r = overlapping(top); r; r = overlapping(top)) top = r.bottom + 1;
      }
      placed.push({ left, right: left + w, top, bottom: top + h });
      const transform = `translate(${Math.round(left)}px, ${Math.round(top)}px)`;
      if (element.style.transform !== transform) element.style.transform = transform;
    }
  }

  // Front = from where the cameras are (the actor faces them in the thesis' set-up), side =
  // 90 degrees to it, top = from above; orbit = a three-quarter view. Mouse: orbit, zoom, pan.
  // Each frames the rig, the volume and the first markers (see _frame).
  setView(name) {
    if (!this.ok) return;
    const f = this.front || new THREE.Vector3(0, -1, 0);
    const side = new THREE.Vector3(-f.y, f.x, 0);
    const directions = {
      orbit: f.clone().multiplyScalar(0.75).add(side.clone().multiplyScalar(0.55)).add(new THREE.Vector3(0, 0, 0.45)),
      front: f.clone(),
      side: side.clone(),
      top: new THREE.Vector3(f.x, f.y, 0).multiplyScalar(1e-3).add(new THREE.Vector3(0, 0, 1)),  // not straight down: Z is up
    };
    this.view = directions[name] ? name : "orbit";
    this.userMoved = false;
    this._frame(directions[this.view].normalize());
    this.render();
  }

  // Looks along -direction at the centre of what is framed, from the nearest distance at which
  // every framed point lies within FRAME_FILL of the picture's half width and half height.
  _frame(direction) {
    const points = [...this.rigPoints, ...this.markerPoints];
    const box = new THREE.Box3().setFromPoints(points.length ? points : [new THREE.Vector3(0, 0, 900)]);
    const target = box.getCenter(new THREE.Vector3());
    const camera = this.camera;
    camera.position.copy(target).add(direction);
    camera.lookAt(target);
    camera.updateMatrixWorld();
    const e = camera.matrixWorld.elements;  // columns: the view's right, up and backwards in world
    const right = new THREE.Vector3(e[0], e[1], e[2]), up = new THREE.Vector3(e[4], e[5], e[6]);
    const back = new THREE.Vector3(e[8], e[9], e[10]);
    const tanV = Math.tan((camera.fov / 2) * Math.PI / 180) * FRAME_FILL;
    const tanH = tanV * camera.aspect;
    let distance = 1500, reach = 0;
    for (const p of points) {
      const q = p.clone().sub(target);
      const toward = q.dot(back);  // how far the point stands out towards the viewer
      distance = Math.max(distance, toward + Math.abs(q.dot(right)) / tanH, toward + Math.abs(q.dot(up)) / tanV,
                          toward + 200);  // never at the viewer
      reach = Math.max(reach, q.length());
    }
    this.target.copy(target);
    camera.position.copy(target).add(direction.clone().multiplyScalar(distance));
    camera.near = Math.max(1, Math.min(100, 0.01 * distance));
    camera.far = distance + 2 * reach + 20000;  // the floor grid reaches beyond the volume
    camera.updateProjectionMatrix();
    this.controls.target.copy(target);
    this.controls.update();
    this.viewDistance = distance;
  }

  // Updates the scene to `frame`; renders now when called from an animation frame (immediate),
  // else at the next one.
  draw(frame, immediate) {
    if (!this.ok) return;
    const positions = this.markers.geometry.attributes.position;
    const colors = this.markers.geometry.attributes.color;
    const n = Math.min(frame.markers3d.length, MAX_MARKERS);
    for (let i = 0; i < n; i++) {
      const [x, y, z, status] = frame.markers3d[i];
      positions.setXYZ(i, x, y, z);
      if (status === 0) colors.setXYZ(i, 0.36, 1.0, 0.48);       // confirmed
      else if (status === 2) colors.setXYZ(i, 0.69, 0.49, 1.0);  // continued along one camera's ray
      else colors.setXYZ(i, 1.0, 0.69, 0.13);                    // ghost candidate
    }
    positions.needsUpdate = true; colors.needsUpdate = true;
    this.markers.geometry.setDrawRange(0, n);
    this.markers.geometry.computeBoundingSphere();

    // Models: axes at their pose, their markers as small boxes (predicted models dimmed).
    // Objects are made once per model and moved afterwards (no per-frame GPU allocations).
    const seen = new Set();
    for (const model of frame.models) {
      const view = this._modelView(model);
      seen.add(model.name);
      view.group.visible = model.found || model.predicted;
      if (!view.group.visible) continue;
      const r = model.rotation, t = model.translation_mm;
      view.axes.matrix.set(r[0][0], r[0][1], r[0][2], t[0], r[1][0], r[1][1], r[1][2], t[1],
                           r[2][0], r[2][1], r[2][2], t[2], 0, 0, 0, 1);
      view.axes.matrixWorldNeedsUpdate = true;
      model.markers_mm.forEach((p, k) => {
        const mesh = view.markers[k];
        if (!mesh) return;
        mesh.visible = !!p;
        if (p) mesh.position.set(p[0], p[1], p[2]);
        mesh.material = model.found ? this.modelMaterial : this.predictedMaterial;
      });
    }
    for (const [name, view] of Object.entries(this.modelViews)) if (!seen.has(name)) view.group.visible = false;

    // Every actor's skeleton: joints as spheres, bones between each joint and its parent.
    let set = 0, bonesDrawn = 0, actorsDrawn = 0;
    const skeletons = Object.fromEntries((frame.skeletons || []).map((s) => [s.name, s]));
    for (const actor of this.actors) {
      const skeleton = skeletons[actor.name];
      const joints = skeleton ? skeleton.joints : {};
      const bonePositions = actor.bones.geometry.attributes.position;
      let b = 0, shown = 0, top = null;
      for (const name of this.jointNames) {
        const p = joints[name];
        const mesh = actor.joints[name];
        mesh.visible = !!p;
        if (!p) continue;
        mesh.position.set(p[0], p[1], p[2]);
        shown++;
        if (!top || p[2] > top[2]) top = p;
      }
      this.jointNames.forEach((name, j) => {
        const parent = this.jointParents[j];
        const a = joints[name], c = parent ? joints[parent] : null;
        if (a && c) { bonePositions.setXYZ(b++, a[0], a[1], a[2]); bonePositions.setXYZ(b++, c[0], c[1], c[2]); }
      });
      bonePositions.needsUpdate = true;
      actor.bones.geometry.setDrawRange(0, b);
      actor.bones.geometry.computeBoundingSphere();
      actor.top = top ? new THREE.Vector3(top[0], top[1], top[2] + ACTOR_LABEL_RISE_MM) : null;
      actor.label.dataset.joints = String(shown);
      set += shown; bonesDrawn += b / 2; actorsDrawn += shown > 0;
    }
    if (!this.markerPoints.length && n > 0) {  // the first confirmed markers seen are framed too (not ghosts)
      for (let i = 0; i < n; i++) {
        const [x, y, z, status] = frame.markers3d[i];
        if (status === 0 && [x, y, z].every(Number.isFinite)) this.markerPoints.push(new THREE.Vector3(x, y, z));
      }
      if (this.markerPoints.length && !this.userMoved) this.setView(this.view);
    }
    this.container.dataset.frame = String(frame.index);
    this.container.dataset.joints = String(set);
    this.container.dataset.bones = String(bonesDrawn);
    this.container.dataset.actors = String(actorsDrawn);
    this.container.dataset.markers = String(n);
    if (immediate) this._renderNow(); else this.render();
  }

  _modelView(model) {
    let view = this.modelViews[model.name];
    if (view && view.markers.length === model.markers_mm.length) return view;
    if (view) this.models.remove(view.group);
    const group = new THREE.Group();
    const axes = new THREE.AxesHelper(150);
    axes.matrixAutoUpdate = false;
    group.add(axes);
    const markers = model.markers_mm.map(() => {
      const mesh = new THREE.Mesh(this.modelMarker, this.modelMaterial);
      group.add(mesh);
      return mesh;
    });
    this.models.add(group);
    view = { group, axes, markers };
    this.modelViews[model.name] = view;
    return view;
  }

  _hover(event) {
    const rect = this.renderer.domElement.getBoundingClientRect();
    this.mouse.x = ((event.clientX - rect.left) / rect.width) * 2 - 1;
    this.mouse.y = -((event.clientY - rect.top) / rect.height) * 2 + 1;
    this.raycaster.setFromCamera(this.mouse, this.camera);
    const visible = this.actors.flatMap((a) => Object.values(a.joints)).filter((m) => m.visible);
    const hit = this.raycaster.intersectObjects(visible)[0];
    if (!hit) { this.tooltip.hidden = true; return; }
    const p = hit.object.position;
    this.tooltip.hidden = false;
    const who = hit.object.userData.actor ? `${hit.object.userData.actor}: ` : "";
    this.tooltip.textContent = `${who}${hit.object.userData.joint} (${p.x.toFixed(0)}, ${p.y.toFixed(0)}, ${p.z.toFixed(0)}) mm`;
    this.tooltip.style.left = `${event.clientX - rect.left + 12}px`;
    this.tooltip.style.top = `${event.clientY - rect.top + 12}px`;
  }

  resize() {
    if (!this.ok) return;
    const width = this.container.clientWidth, height = this.container.clientHeight || 360;
    if (width < 2 || height < 2) return;
    this.renderer.setSize(width, height);
    this.camera.aspect = width / height;
    this.camera.updateProjectionMatrix();
    if (!this.userMoved && this.view) this.setView(this.view);  // framed for the new shape
    this.render();
  }

  // The picture as a PNG data URL (rendered now: the drawing buffer is not preserved between
  // frames, which saves a copy per frame).
  snapshot() {
    if (!this.ok) return "";
    this.renderer.render(this.scene, this.camera);
    return this.renderer.domElement.toDataURL("image/png");
  }

  render() {
    if (!this.ok || this._queued) return;
    this._queued = true;
    requestAnimationFrame(() => { this._queued = false; this._renderNow(); });
  }

  _renderNow() {
    this.renderer.render(this.scene, this.camera);
    this._placeLabels();
  }
}

window.Scene3D = Scene3D;
