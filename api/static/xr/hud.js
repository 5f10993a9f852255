// Head-locked text panels (children of the camera, at arm's length) that fade out a few seconds after they change:
// alerts (paper takeaway T3), "why the path changed" (T4), and notices (refused actions, placement steps).
"use strict";
import * as THREE from "../vendor/three/three.module.js";

const PX = 1024;

export class HudPanel {
  // y: metres above the line of sight; hold/fade in ms (hold Infinity: stays)
  constructor(camera, { y, height, colour, hold, fade }) {
    Object.assign(this, { colour, hold, fade, shownAt: -Infinity, lines: [], opacity: 0 });
    this.canvas = document.createElement("canvas");
    this.canvas.width = PX; this.canvas.height = Math.round(PX * height / 0.5);
    this.texture = new THREE.CanvasTexture(this.canvas);
    this.texture.colorSpace = THREE.SRGBColorSpace;
    this.material = new THREE.MeshBasicMaterial({ map: this.texture, transparent: true, opacity: 0,
      depthTest: false, depthWrite: false });
    this.mesh = new THREE.Mesh(new THREE.PlaneGeometry(0.5, height), this.material);
    this.mesh.position.set(0, y, -0.7); // 0.7 m in front of the eyes: readable at arm's length
    this.mesh.renderOrder = 10;
    this.mesh.visible = false;
    camera.add(this.mesh);
  }

  show(lines, now) {
    const text = lines.filter(Boolean);
    if (!text.length) { this.lines = []; this.shownAt = -Infinity; return; }
    if (text.join("\n") !== this.lines.join("\n")) {
      this.lines = text;
      this.draw();
    }
    this.shownAt = now;
  }

  draw() {
    const ctx = this.canvas.getContext("2d"), w = this.canvas.width, h = this.canvas.height;
    ctx.clearRect(0, 0, w, h);
    ctx.fillStyle = "rgba(10, 8, 20, 0.72)";
    ctx.beginPath(); ctx.roundRect(0, 0, w, h, 28); ctx.fill();
    let size = 46, rows;
    for (;;) { // the largest font (down to 22 px) at which the wrapped lines fit the panel
      ctx.font = "600 " + size + "px sans-serif";
      rows = this.lines.flatMap((line) => wrap(ctx, line, w - 48));
      if (rows.length * size * 1.25 <= h - 24 || size <= 22) break;
      size -= 2;
    }
    ctx.fillStyle = this.colour; ctx.textBaseline = "top";
    rows.forEach((line, i) => ctx.fillText(fit(ctx, line, w - 48), 24, 12 + i * size * 1.25));
    this.texture.needsUpdate = true;
  }

  // per frame: only the opacity changes
  tick(now) {
    const age = now - this.shownAt;
    const o = age < this.hold ? 1 : Math.max(0, 1 - (age - this.hold) / this.fade);
    if (o !== this.opacity) { this.opacity = o; this.material.opacity = o; this.mesh.visible = o > 0; }
  }
}

function wrap(ctx, text, width) {
  const out = [];
  let line = "";
  for (const word of text.split(" ")) {
    const next = line ? line + " " + word : word;
    if (line && ctx.measureText(next).width > width) { out.push(line); line = word; } else line = next;
  }
  return line ? out.concat(line) : out;
}

function fit(ctx, text, width) {
  if (ctx.measureText(text).width <= width) return text;
  let s = text;
  while (s.length > 4 && ctx.measureText(s + "\u2026").width > width) s = s.slice(0, -1);
  return s + "\u2026";
}
