// What is drawn on the ground: the PMF heatmap (one texel per cell), cell lines, the path as arrows, the act-here
// pin, the drones (a marker on a stem above their cell) and the person's cell. Everything lives under `root`,
// whose frame is the grid's: x east along row 0 from the grid's origin (north-west) corner, z south, y up, metres.
// Updates change only what changed: the texels of changed cells, the arrows' instance matrices. All arrows are one
// instanced mesh (one draw call per eye): as one mesh each, a long path on a large grid cost a draw call per arrow
// per eye, most of an XR frame's JavaScript time (docs/benchmarks.md, "xr").
"use strict";
import * as THREE from "../vendor/three/three.module.js";
import { colourOf } from "./stream.js";

const ARROW = (() => { // a flat arrow from (0,0) to (1,0), shaft 0.12 wide
  const s = new THREE.Shape();
  s.moveTo(0.18, -0.06); s.lineTo(0.62, -0.06); s.lineTo(0.62, -0.17); s.lineTo(0.86, 0);
  s.lineTo(0.62, 0.17); s.lineTo(0.62, 0.06); s.lineTo(0.18, 0.06); s.closePath();
  const g = new THREE.ShapeGeometry(s);
  g.rotateX(-Math.PI / 2); // lie flat: shape y -> -z
  return g;
})();

function overlay(color, opacity = 1) {
  return new THREE.MeshBasicMaterial({ color, transparent: true, opacity, depthTest: false, // drawn in order
    depthWrite: false, side: THREE.DoubleSide });
}

export class GridScene {
  constructor(scene, colormap, opacity = 1) {
    this.colormap = colormap;
    this.opacity = Math.min(1, Math.max(0.1, Number(opacity) || 1));
    this.root = new THREE.Group();
    this.root.name = "grid";
    scene.add(this.root);
    this.dims = null;
    this.values = null; // the p drawn in each cell (Float64Array, NaN = nothing drawn yet)
    this.arrows = null; // the path's arrows: an InstancedMesh, grown when a path needs more
    this.arrowCount = 0;
    this.drones = new Map();
    this.arrowMat = overlay(0xffffff);
    this._m = new THREE.Matrix4(); this._p = new THREE.Vector3(); this._q = new THREE.Quaternion();
    this._s = new THREE.Vector3(); this._e = new THREE.Euler();
    this.changedLast = 0;
    this.rangeCells = 256;
    this.pendingTexels = 0; // texels written since the last upload, to go as sub-image updates
    this.lastUpload = null; // what the last upload of the heatmap sent: "whole", or how many texels
  }

  // (Re)build the cell-sized objects; only when the grid's shape changes (a new mission).
  setGrid(grid) {
    const key = grid.rows + "x" + grid.cols + "@" + grid.cell_size_m;
    if (this.dims && this.dims.key === key) return false;
    for (const child of [...this.root.children]) this.root.remove(child);
    if (this.arrows) this.arrows.dispose();
    this.arrows = null; this.arrowCount = 0; this.drones.clear(); this.walls = null;
    const { rows, cols } = grid, s = grid.cell_size_m;
    this.dims = { key, rows, cols, size: s };
    const data = new Uint8Array(rows * cols * 4);
    const tex = new THREE.DataTexture(data, cols, rows, THREE.RGBAFormat);
    tex.colorSpace = THREE.SRGBColorSpace;
    tex.magFilter = tex.minFilter = THREE.NearestFilter;
    tex.generateMipmaps = false;
    if (this.texture) this.texture.dispose();
    this.texture = tex;
    this.wholeTexture = true; this.pendingTexels = 0; // the first upload is the whole texture
    tex.onUpdate = () => { // three.js has sent the texture to the GPU (and cleared its ranges)
      this.lastUpload = this.wholeTexture ? "whole" : this.pendingTexels;
      this.wholeTexture = false; this.pendingTexels = 0;
    };
    this.values = new Float64Array(rows * cols).fill(NaN);
    const plane = new THREE.PlaneGeometry(cols * s, rows * s);
    plane.rotateX(-Math.PI / 2);
    plane.translate(cols * s / 2, 0, rows * s / 2);
    const see = this.opacity < 1; // see-through heatmap (?opacity=): the real floor shows through it
    this.heat = new THREE.Mesh(plane, new THREE.MeshBasicMaterial({ map: tex, side: THREE.DoubleSide,
      transparent: see, opacity: this.opacity, depthWrite: !see }));
    this.heat.renderOrder = 0;
    this.root.add(this.heat);
    // empty cells (arrow condition): a faint floor so the cells can be seen
    this.floor = new THREE.Mesh(plane, overlay(0x2a2633, 0.35));
    this.floor.renderOrder = 0;
    this.root.add(this.floor);
    const pts = [];
    for (let r = 0; r <= rows; r++) pts.push(0, 0, r * s, cols * s, 0, r * s);
    for (let c = 0; c <= cols; c++) pts.push(c * s, 0, 0, c * s, 0, rows * s);
    const lg = new THREE.BufferGeometry();
    lg.setAttribute("position", new THREE.Float32BufferAttribute(pts, 3));
    this.lines = new THREE.LineSegments(lg, new THREE.LineBasicMaterial({ color: 0x111111, transparent: true,
      opacity: 0.6, depthTest: false }));
    this.lines.renderOrder = 1;
    this.root.add(this.lines);
    this.person = new THREE.Mesh(new THREE.RingGeometry(0.3 * s, 0.4 * s, 40).rotateX(-Math.PI / 2),
      overlay(0xffffff));
    this.person.renderOrder = 3;
    this.root.add(this.person);
    this.pin = this.makePin(s);
    this.root.add(this.pin);
    return true;
  }

  makePin(s) {
    const pin = new THREE.Group();
    const mat = new THREE.MeshBasicMaterial({ color: 0xff3b6b });
    const cone = new THREE.Mesh(new THREE.ConeGeometry(0.09 * s, 0.3 * s, 20), mat);
    cone.rotation.x = Math.PI; cone.position.y = 0.2 * s; // tip down, at 0.05 s above the ground
    const head = new THREE.Mesh(new THREE.SphereGeometry(0.1 * s, 20, 12), mat);
    head.position.y = 0.4 * s;
    const dot = new THREE.Mesh(new THREE.SphereGeometry(0.04 * s, 12, 8), new THREE.MeshBasicMaterial({ color: 0xffffff }));
    dot.position.set(0, 0.4 * s, 0.085 * s);
    pin.add(cone, head, dot);
    pin.renderOrder = 4; pin.visible = false; pin.name = "pin";
    return pin;
  }

  // Cells no one may enter (GET .../area): outside the search area grey, no-go red, in every condition. They are
  // resolved (p = 0) in the PMF, so without this they would look like cleared cells.
  setWalls(inside, blocked) {
    if (this.walls) { this.root.remove(this.walls); this.walls.dispose(); this.walls = null; }
    const { rows, cols, size: s } = this.dims, cells = [];
    for (let r = 0; r < rows; r++) for (let c = 0; c < cols; c++) {
      const out = inside && inside[r] && !inside[r][c], nogo = blocked && blocked[r] && blocked[r][c];
      if (out || nogo) cells.push([r, c, nogo ? 0xc0392b : 0x6b6b6b]);
    }
    this.wallCount = cells.length;
    if (!cells.length) return 0;
    const quad = new THREE.PlaneGeometry(s * 0.94, s * 0.94).rotateX(-Math.PI / 2);
    const m = new THREE.InstancedMesh(quad, overlay(0xffffff), cells.length);
    const at = new THREE.Matrix4(), colour = new THREE.Color();
    cells.forEach(([r, c, hex], i) => {
      const [x, z] = this.centre(r, c);
      m.setMatrixAt(i, at.makeTranslation(x, 0, z));
      m.setColorAt(i, colour.setHex(hex));
    });
    m.renderOrder = 1;
    this.walls = m;
    this.root.add(m);
    return cells.length;
  }

  centre(r, c) { const s = this.dims.size; return [(c + 0.5) * s, (r + 0.5) * s]; }

  // The PMF (rows x cols, row 0 north): writes the texels of the cells whose p changed. Returns how many. While
  // at most `rangeCells` texels wait for the GPU, they go as sub-image updates of those texels (a reading changes a
  // few cells); more (a snapshot, a new prior) as one upload of the whole texture. Texels written but not yet
  // uploaded (the heatmap hidden, two updates in one frame) stay in the next upload.
  updatePmf(p) {
    const { rows, cols } = this.dims, d = this.texture.image.data, v = this.values, cm = this.colormap;
    const tex = this.texture, limit = this.rangeCells;
    let changed = 0;
    for (let r = 0; r < rows; r++) {
      const row = p[r], base = (rows - 1 - r) * cols; // texture row 0 is the south edge
      for (let c = 0; c < cols; c++) {
        const x = row[c], i = r * cols + c;
        if (v[i] === x) continue;
        v[i] = x; changed++;
        const rgb = colourOf(cm, x), k = (base + c) * 4;
        d[k] = rgb[0]; d[k + 1] = rgb[1]; d[k + 2] = rgb[2]; d[k + 3] = 255;
        if (this.wholeTexture) continue;
        if (this.pendingTexels < limit) { tex.addUpdateRange(k, 4); this.pendingTexels++; }
        else { this.wholeTexture = true; tex.clearUpdateRanges(); } // no ranges: three.js uploads it all
      }
    }
    if (changed) tex.needsUpdate = true;
    this.changedLast = changed;
    return changed;
  }

  showHeatmap(on) { this.heat.visible = on; this.floor.visible = !on; }

  // Arrows from the person's cell along the path (cells {row, col}); the pin above the act-here cell.
  setPath(person, path, actCell, visible) {
    let n = 0;
    if (visible && person) {
      let prev = [person.row, person.col];
      for (const step of path || []) {
        if (step.row === prev[0] && step.col === prev[1]) continue;
        this.placeArrow(n++, prev, [step.row, step.col]);
        prev = [step.row, step.col];
      }
    }
    if (this.arrows) {
      this.arrows.count = n; this.arrows.visible = n > 0;
      this.arrows.instanceMatrix.clearUpdateRanges();
      if (n) this.arrows.instanceMatrix.addUpdateRange(0, n * 16); // only the arrows drawn go to the GPU
      this.arrows.instanceMatrix.needsUpdate = true;
    }
    this.arrowCount = n;
    this.pin.visible = !!(visible && actCell);
    if (this.pin.visible) { const [x, z] = this.centre(actCell.row, actCell.col); this.pin.position.set(x, 0, z); }
    this.pinBase = 0;
    return n;
  }

  // The i-th arrow's instance, from the centre of cell a to the centre of cell b (the mesh grows as needed).
  placeArrow(i, a, b) {
    let m = this.arrows;
    if (!m || i >= m.instanceMatrix.count) {
      const grown = new THREE.InstancedMesh(ARROW, this.arrowMat, Math.max(64, 2 * (m ? m.instanceMatrix.count : 0), i + 1));
      grown.instanceMatrix.setUsage(THREE.DynamicDrawUsage);
      grown.frustumCulled = false; // one bounding volume for the whole path: culling would save nothing
      grown.renderOrder = 2; grown.name = "arrows";
      if (m) { grown.instanceMatrix.array.set(m.instanceMatrix.array.subarray(0, i * 16)); this.root.remove(m); m.dispose(); }
      this.root.add(grown);
      this.arrows = m = grown;
    }
    const [x0, z0] = this.centre(a[0], a[1]), [x1, z1] = this.centre(b[0], b[1]);
    const len = Math.hypot(x1 - x0, z1 - z0);
    this._q.setFromEuler(this._e.set(0, Math.atan2(-(z1 - z0), x1 - x0), 0));
    m.setMatrixAt(i, this._m.compose(this._p.set(x0, 0.01, z0), this._q, this._s.set(len, 1, this.dims.size)));
  }

  setPerson(cell) {
    this.person.visible = !!cell;
    if (cell) { const [x, z] = this.centre(cell.row, cell.col); this.person.position.set(x, 0.005, z); }
  }

  // A drone: a sphere 0.6 cell sizes above its cell on a stem (red when its link is lost).
  setDrone(d) {
    const s = this.dims.size;
    let g = this.drones.get(d.system_id);
    if (!g) {
      g = new THREE.Group();
      const mat = new THREE.MeshBasicMaterial({ color: 0x5ab4ff });
      const body = new THREE.Mesh(new THREE.SphereGeometry(0.12 * s, 16, 10), mat);
      body.position.y = 0.6 * s;
      const stem = new THREE.Mesh(new THREE.CylinderGeometry(0.01 * s, 0.01 * s, 0.6 * s, 6), mat);
      stem.position.y = 0.3 * s;
      g.add(body, stem); g.userData.mat = mat; g.renderOrder = 4;
      this.drones.set(d.system_id, g); this.root.add(g);
    }
    g.userData.mat.color.set(d.link_state === "lost" ? 0xaa3333 : 0x5ab4ff);
    if (typeof d.row === "number") { const [x, z] = this.centre(d.row, d.col); g.position.set(x, 0, z); }
  }

  tick(t) { if (this.pin && this.pin.visible) this.pin.position.y = 0.03 * this.dims.size * (1 + Math.sin(t / 300)); }
}
