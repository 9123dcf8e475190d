// 3D view (three.js r111, world Z up, mm): markers (confirmed / ghost), models with their axes,
// the skeleton with bones, the capture volume and the cameras; joint labels on hover.
// Renders on demand (new frame, camera move), never in a busy loop.
"use strict";

const MAX_MARKERS = 512;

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
    this.joints = {};       // name -> mesh
    this.bones = null;      // LineSegments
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
    this.joints = {};
    this.jointNames = hello.joint_names;
    this.jointParents = hello.joint_parents;
    const sphere = new THREE.SphereBufferGeometry(28, 12, 8);
    for (const name of this.jointNames) {
      const mesh = new THREE.Mesh(sphere, new THREE.MeshLambertMaterial({ color: 0xffe14f }));
      mesh.userData.joint = name;
      mesh.visible = false;
      this.skeleton.add(mesh);
      this.joints[name] = mesh;
    }
    const boneGeometry = new THREE.BufferGeometry();
    boneGeometry.setAttribute("position", new THREE.BufferAttribute(new Float32Array(this.jointNames.length * 6), 3));
    this.bones = new THREE.LineSegments(boneGeometry, new THREE.LineBasicMaterial({ color: 0xffffff }));
    this.skeleton.add(this.bones);
    this._addVolume(hello.cameras);
    this._addCameras(hello.cameras);
    // Look from the cameras' mean horizontal direction (the actor's front); fit them in view.
    const mean = new THREE.Vector3();
    let far = 2500;
    for (const c of hello.cameras) {
      mean.add(new THREE.Vector3(c.center_mm[0], c.center_mm[1], 0));
      far = Math.max(far, Math.hypot(c.center_mm[0], c.center_mm[1]));
    }
    if (mean.length() > 1) this.front = mean.normalize();
    this.viewDistance = Math.min(12000, 1.2 * far + 1500);
    this.setView(this.view || "orbit");
  }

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
  }

  // Each camera as a small pyramid pointing along its optical axis.
  _addCameras(cameras) {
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
      this.rigObjects.add(new THREE.LineSegments(geometry, new THREE.LineBasicMaterial({ color: 0x4fb3ff })));
      const label = this._label(c.name);
      label.position.copy(origin).add(new THREE.Vector3(0, 0, 120));
      label.userData.camera = c.name;
      this.rigObjects.add(label);
    }
  }

  _label(text) {
    const canvas = document.createElement("canvas");
    canvas.width = 128; canvas.height = 32;
    const ctx = canvas.getContext("2d");
    ctx.fillStyle = "#9cf"; ctx.font = "20px sans-serif"; ctx.fillText(text, 4, 22);
    const sprite = new THREE.Sprite(new THREE.SpriteMaterial({ map: new THREE.CanvasTexture(canvas), depthTest: false }));
    sprite.scale.set(400, 100, 1);
    return sprite;
  }

  // Front = from where the cameras are (the actor faces them in the thesis' set-up), side =
  // 90 degrees to it, top = from above; orbit = a three-quarter view. Mouse: orbit, zoom, pan.
  setView(name) {
    if (!this.ok) return;
    const t = this.target;
    const f = this.front || new THREE.Vector3(0, -1, 0);
    const side = new THREE.Vector3(-f.y, f.x, 0);
    const d = this.viewDistance || 5000;
    const offsets = {
      orbit: f.clone().multiplyScalar(0.75 * d).add(side.clone().multiplyScalar(0.55 * d)).add(new THREE.Vector3(0, 0, 0.45 * d)),
      front: f.clone().multiplyScalar(d),
      side: side.clone().multiplyScalar(d),
      top: new THREE.Vector3(f.x, f.y, 0).multiplyScalar(1).add(new THREE.Vector3(0, 0, d)),
    };
    this.camera.position.copy(t).add(offsets[name] || offsets.orbit);
    this.controls.target.copy(t);
    this.controls.update();
    this.view = name;
    this.render();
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

    // Skeleton: joints as spheres, bones between each joint and its parent.
    let set = 0;
    const bonePositions = this.bones ? this.bones.geometry.attributes.position : null;
    let b = 0;
    if (frame.skeleton) {
      const joints = frame.skeleton.joints;
      for (const name of this.jointNames) {
        const p = joints[name];
        const mesh = this.joints[name];
        mesh.visible = !!p;
        if (p) { mesh.position.set(p[0], p[1], p[2]); set++; }
      }
      this.jointNames.forEach((name, j) => {
        const parent = this.jointParents[j];
        const a = joints[name], c = parent ? joints[parent] : null;
        if (a && c) { bonePositions.setXYZ(b++, a[0], a[1], a[2]); bonePositions.setXYZ(b++, c[0], c[1], c[2]); }
      });
    } else {
      for (const name of this.jointNames || []) this.joints[name].visible = false;
    }
    if (bonePositions) {
      bonePositions.needsUpdate = true;
      this.bones.geometry.setDrawRange(0, b);
      this.bones.geometry.computeBoundingSphere();
    }
    if (!this.centred && n > 0) {  // centre the view on the first markers seen
      const c = new THREE.Vector3();
      for (let i = 0; i < n; i++) c.add(new THREE.Vector3(frame.markers3d[i][0], frame.markers3d[i][1], frame.markers3d[i][2]));
      c.divideScalar(n);
      this.target.set(c.x, c.y, Math.max(800, c.z));
      this.centred = true;
      this.setView(this.view);
    }
    this.container.dataset.frame = String(frame.index);
    this.container.dataset.joints = String(set);
    this.container.dataset.bones = String(b / 2);
    this.container.dataset.markers = String(n);
    if (immediate) this.renderer.render(this.scene, this.camera); else this.render();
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
    const visible = Object.values(this.joints).filter((m) => m.visible);
    const hit = this.raycaster.intersectObjects(visible)[0];
    if (!hit) { this.tooltip.hidden = true; return; }
    const p = hit.object.position;
    this.tooltip.hidden = false;
    this.tooltip.textContent = `${hit.object.userData.joint} (${p.x.toFixed(0)}, ${p.y.toFixed(0)}, ${p.z.toFixed(0)}) mm`;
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
    requestAnimationFrame(() => { this._queued = false; this.renderer.render(this.scene, this.camera); });
  }
}

window.Scene3D = Scene3D;
