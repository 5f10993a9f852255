// Registering the grid to the world.
// Ground mode (real size): select 1 puts the grid's origin corner (the north-west corner of cell (0, 0)) at the
// reticle: where the runtime's hit-test meets the real floor, else the floor under the viewer's head. Select 2
// sets the heading: the grid's row 0 runs from the origin towards the reticle (point at, or stand on, the corner
// at the end of row 0). The heading dial turns the grid about its origin at any time. Kept for the session (on an
// anchor where the runtime has anchors); "place again" (the button, or the controller's squeeze) starts over.
// Table-top mode: select 1 puts the grid's centre, scaled to TABLE_M across, on the surface hit, else in front
// of the viewer at table height, north away from the viewer.
"use strict";
import * as THREE from "../vendor/three/three.module.js";

export const TABLE_M = 0.8;
const up = new THREE.Vector3(0, 1, 0);

export class Placement {
  constructor(root, reticle) {
    Object.assign(this, { root, reticle, mode: "ground", phase: "origin", origin: new THREE.Vector3(),
      heading: 0, dial: 0, scale: 1, hitSource: null, anchor: null, size: [1, 1], point: null });
    root.visible = false;
  }

  setMode(mode) { this.mode = mode === "table" ? "table" : "ground"; this.reset(); }
  setGridSize(w, d) { this.size = [w, d]; if (this.phase !== "origin") this.apply(); }
  reset() { this.phase = "origin"; this.root.visible = false; if (this.anchor && this.anchor.delete) this.anchor.delete(); this.anchor = null; }
  get placed() { return this.phase === "done"; }

  instruction() {
    if (this.phase === "origin") return this.mode === "table" ? "Select to put the grid on the table" :
      "Stand on (or look at) the grid's origin corner, select";
    if (this.phase === "heading") return "Stand on (or look at) the corner at the end of row 0, select";
    return null;
  }

  async startHitTest(session) {
    try {
      const viewer = await session.requestReferenceSpace("viewer");
      this.hitSource = await session.requestHitTestSource({ space: viewer });
    } catch (e) { this.hitSource = null; } // no hit-test: the floor under the viewer
  }

  // Per frame while placing: where the reticle is (a THREE.Vector3 on the floor or a surface).
  update(frame, refSpace, head, forward) {
    this.lastHit = null;
    if (this.phase === "done") { this.followAnchor(frame, refSpace); this.reticle.visible = false; return; }
    let p = null;
    if (this.hitSource) {
      const hits = frame.getHitTestResults(this.hitSource);
      if (hits.length) {
        const pose = hits[0].getPose(refSpace);
        if (pose) { p = new THREE.Vector3().copy(pose.transform.position); this.lastHit = hits[0]; }
      }
    }
    if (!p) {
      p = this.mode === "table"
        ? new THREE.Vector3(head.x + forward.x * 0.6, head.y - 0.45, head.z + forward.z * 0.6)
        : new THREE.Vector3(head.x, 0, head.z);
    }
    this.point = p;
    this.reticle.position.copy(p);
    this.reticle.visible = true;
    if (this.phase === "heading") { this.heading = headingTowards(this.origin, p, this.heading); this.apply(); }
  }

  // A select while placing; returns true when it was used for placing.
  select(frame, refSpace, forward) {
    if (this.phase === "done" || !this.point) return false;
    if (this.phase === "origin") {
      this.origin.copy(this.point);
      this.makeAnchor(frame, refSpace);
      if (this.mode === "table") {
        this.heading = Math.atan2(forward.x, forward.z) + Math.PI; // north (-z of the grid) away from the viewer
        this.scale = TABLE_M / Math.max(this.size[0], this.size[1]);
        this.phase = "done";
      } else {
        this.scale = 1;
        this.phase = "heading";
      }
    } else if (this.phase === "heading") {
      this.heading = headingTowards(this.origin, this.point, this.heading);
      this.phase = "done";
    }
    this.apply();
    return true;
  }

  makeAnchor(frame, refSpace) {
    const done = (a) => { this.anchor = a; };
    try {
      if (this.lastHit && this.lastHit.createAnchor) this.lastHit.createAnchor().then(done, () => {});
      else if (frame && frame.createAnchor) {
        frame.createAnchor(new XRRigidTransform(this.origin), refSpace).then(done, () => {});
      }
    } catch (e) { this.anchor = null; }
  }

  followAnchor(frame, refSpace) {
    if (!this.anchor || !this.anchor.anchorSpace || !frame) return;
    const pose = frame.getPose(this.anchor.anchorSpace, refSpace);
    if (pose) { this.origin.copy(pose.transform.position); this.apply(); }
  }

  apply() {
    const r = this.root, yaw = this.heading + this.dial;
    r.scale.setScalar(this.scale);
    r.quaternion.setFromAxisAngle(up, yaw);
    if (this.mode === "table") { // the placed point is the grid's centre
      const c = new THREE.Vector3(this.size[0] / 2, 0, this.size[1] / 2).multiplyScalar(this.scale).applyAxisAngle(up, yaw);
      r.position.copy(this.origin).sub(c);
    } else {
      r.position.copy(this.origin);
    }
    r.visible = true;
    r.updateMatrixWorld(true);
  }

  // A world point in the grid's frame (metres of the grid, before the table-top scale).
  toGrid(p) { return this.root.worldToLocal(p.clone()); }
}

// The yaw that points the grid's +x (row 0) from `o` towards `p`; `keep` when p is too close to tell.
export function headingTowards(o, p, keep) {
  const dx = p.x - o.x, dz = p.z - o.z;
  return Math.hypot(dx, dz) < 0.5 ? keep : Math.atan2(-dz, dx);
}
