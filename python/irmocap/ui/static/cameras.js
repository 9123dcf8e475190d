// Camera views: each camera's (downscaled) image with the engine's results drawn over it.
// Coordinates from the server are full-resolution pixels; the canvas is the image's size.
"use strict";

const CAMERA_COLORS = {
  blob: "#39d0ff",          // detected 2D blob (circle)
  merged: "#ff4fd8",        // blob the detector flagged as two merged markers (double ring)
  mask: "rgba(90, 120, 255, 0.45)",  // static reflections the detector ignores (filled rectangles)
  confirmed: "#5dff7a",     // reprojected confirmed 3D marker (cross)
  ghost: "#ffb020",         // reprojected ghost candidate (dashed cross)
  predicted: "#b07cff",     // marker continued along one camera's ray from the prediction (cross)
  bone: "#ffffffcc",
  joint: "#ffe14f",
  axes: ["#ff5050", "#50ff50", "#5090ff"],
};

class CameraViews {
  constructor(container) {
    this.container = container;
    this.views = [];
  }

  setup(cameras) {
    this.container.innerHTML = "";
    this.views = cameras.map((camera, i) => {
      const box = document.createElement("div");
      box.className = "camera";
      const canvas = document.createElement("canvas");
      canvas.id = `camera-${i}`;
      canvas.dataset.camera = camera.name;
      canvas.dataset.frame = "-1";
      canvas.width = camera.width;
      canvas.height = camera.height;
      const caption = document.createElement("span");
      caption.className = "caption";
      caption.textContent = camera.name;
      box.append(canvas, caption);
      this.container.append(box);
      return { canvas, ctx: canvas.getContext("2d"), caption, camera, pending: null, image: new Image() };
    });
  }

  // Decodes the frame's images (off the main thread); resolves to one Image (or null) per camera.
  // The page then paints every view of the frame in the same animation frame (app.js): one
  // composite per sampled frame instead of one per camera image and one for the 3D view.
  async decode(frame) {
    return Promise.all(frame.cameras.map(async (cam) => {
      if (!cam.image) return null;
      const image = new Image();
      image.src = cam.image;
      try { await image.decode(); } catch (e) { return null; }  // a broken image: the overlay alone
      return image;
    }));
  }

  // Paints one frame with its decoded images (from decode()).
  draw(frame, images) {
    frame.cameras.forEach((cam, i) => {
      const view = this.views[i];
      if (view) this._paint(view, images ? images[i] : null, cam, frame.index);
    });
  }

  // The canvas has the sent image's size (full resolution / scale): 4x fewer pixels to paint
  // at the default scale; the overlay is drawn in full-resolution pixels through a transform.
  _paint(view, image, cam, index) {
    const { canvas, ctx } = view;
    const w = Math.round(cam.width / cam.scale), h = Math.round(cam.height / cam.scale);
    if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.imageSmoothingEnabled = false;
    ctx.fillStyle = "#000";
    ctx.fillRect(0, 0, w, h);
    if (image) ctx.drawImage(image, 0, 0, w, h);
    ctx.setTransform(1 / cam.scale, 0, 0, 1 / cam.scale, 0, 0);
    const mask = view.camera.mask || [];
    if (mask.length) {  // pixel rectangles, inclusive: a pixel's square spans its centre +- 0.5
      ctx.fillStyle = CAMERA_COLORS.mask;
      ctx.beginPath();
      for (const [x0, y0, x1, y1] of mask) ctx.rect(x0 - 0.5, y0 - 0.5, x1 - x0 + 1, y1 - y0 + 1);
      ctx.fill();
    }
    ctx.font = `${10 * cam.scale}px sans-serif`;
    const r = Math.max(4, cam.width / 110);
    ctx.lineWidth = Math.max(1, cam.scale * 0.9);
    // One path per kind of mark (a stroke per mark would cost a rasterisation pass each).
    // Skeleton bones and joints first, markers on top.
    const strokePath = (color, dash, build) => {
      ctx.strokeStyle = color;
      ctx.setLineDash(dash);
      ctx.beginPath();
      build();
      ctx.stroke();
    };
    // One actor: white bones; several: each actor's in its colour (this.actorColours, from the hello).
    const colours = this.actorColours || [];
    const owners = colours.length > 1 && cam.bone_actor ? [...new Set(cam.bone_actor)] : [null];
    const bonesByColour = {};
    for (const owner of owners) {
      const colour = owner === null ? CAMERA_COLORS.bone : colours[owner % colours.length];
      strokePath(colour, [], () => {
        cam.bones.forEach(([a, b], i) => {
          if (owner !== null && cam.bone_actor[i] !== owner) return;
          ctx.moveTo(a[0], a[1]); ctx.lineTo(b[0], b[1]);
          bonesByColour[colour] = (bonesByColour[colour] || 0) + 1;
        });
      });
    }
    view.canvas.dataset.bones = JSON.stringify(bonesByColour);  // bones drawn, by colour
    ctx.fillStyle = CAMERA_COLORS.joint;
    for (const [, x, y] of cam.joints) ctx.fillRect(x - r / 3, y - r / 3, (2 * r) / 3, (2 * r) / 3);
    for (let k = 0; k < 3; k++) {
      for (const found of [true, false]) {
        strokePath(CAMERA_COLORS.axes[k], found ? [] : [4, 3], () => {
          for (const axis of cam.axes) {
            if (axis.found !== found) continue;
            const o = axis.pixels[0], e = axis.pixels[k + 1];
            ctx.moveTo(o[0], o[1]); ctx.lineTo(e[0], e[1]);
          }
        });
      }
    }
    ctx.fillStyle = "#fff";
    for (const axis of cam.axes) ctx.fillText(axis.model, axis.pixels[0][0] + 4, axis.pixels[0][1] - 4);
    const circles = (merged, scale) => () => {
      for (const [x, y, m] of cam.blobs) {
        if (m !== merged) continue;
        ctx.moveTo(x + r * scale, y);
        ctx.arc(x, y, r * scale, 0, 2 * Math.PI);
      }
    };
    strokePath(CAMERA_COLORS.blob, [], circles(false, 1));
    strokePath(CAMERA_COLORS.merged, [], () => { circles(true, 1)(); circles(true, 1.6)(); });
    const crosses = (wanted) => () => {
      for (const [x, y, status] of cam.reprojected) {
        if (status !== wanted) continue;
        ctx.moveTo(x - r, y); ctx.lineTo(x + r, y); ctx.moveTo(x, y - r); ctx.lineTo(x, y + r);
      }
    };
    strokePath(CAMERA_COLORS.confirmed, [], crosses(0));  // statuses: MARKER_CONFIRMED, _AMBIGUOUS, _PREDICTED
    strokePath(CAMERA_COLORS.ghost, [2, 2], crosses(1));
    strokePath(CAMERA_COLORS.predicted, [], crosses(2));
    ctx.setLineDash([]);
    const caption = `${cam.name} · ${cam.blobs.length} blobs` + (cam.merged_blobs ? ` (${cam.merged_blobs} merged)` : "");
    if (view.caption.textContent !== caption) view.caption.textContent = caption;
    canvas.dataset.frame = String(index);
    canvas.dataset.masked = String(mask.length);
    canvas.dataset.blobs = String(cam.blobs.length);
    canvas.dataset.merged = String(cam.merged_blobs);
    canvas.dataset.reprojected = String(cam.reprojected.length);
  }
}

window.CameraViews = CameraViews;
