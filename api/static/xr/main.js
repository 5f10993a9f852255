// MARS headset page (/xr/?mission=ID&token=TOKEN): the mission's guidance drawn on the real ground in a WebXR
// session (immersive-ar, else immersive-vr with a transparent background), walking posts the person's moves.
// See docs/xr.md. window.marsXr exposes the page's state for the browser tests and for the curious.
"use strict";
import * as THREE from "../vendor/three/three.module.js";
import { MissionStream } from "./stream.js";
import { GridScene } from "./scene.js";
import { HudPanel } from "./hud.js";
import { Placement } from "./placement.js";
import { WalkTracker, cellAt } from "./walk.js";
import { ActionPoster } from "./actions.js";

const params = new URLSearchParams(location.search);
const token = params.get("token") || localStorage.getItem("mars-token") || "";
if (params.get("token")) localStorage.setItem("mars-token", token);
const $ = (id) => document.getElementById(id);
const FRAMES = 2000;
const xr = {
  missionId: params.get("mission"), mayWrite: false, sessionMode: null, session: null, condition: null,
  person: null, personSeq: -1, walkMoves: [], frames: new Float64Array(FRAMES), frameCount: 0, pmfFrames: [],
  visible: { heatmap: false, path: false, arrows: 0, pin: false }, stream: null, poster: null, notice: "",
};
window.marsXr = xr;

const renderer = new THREE.WebGLRenderer({ antialias: false, alpha: true });
renderer.setClearColor(0x000000, 0);
renderer.xr.enabled = true;
renderer.domElement.className = "xr";
renderer.setPixelRatio(window.devicePixelRatio || 1);
renderer.setSize(window.innerWidth, window.innerHeight);
window.addEventListener("resize", () => { if (!renderer.xr.isPresenting) renderer.setSize(window.innerWidth, window.innerHeight); });
const scene = new THREE.Scene();
const camera = new THREE.PerspectiveCamera(70, 1, 0.05, 500);
scene.add(camera);
const reticle = new THREE.Mesh(new THREE.RingGeometry(0.08, 0.12, 32).rotateX(-Math.PI / 2),
  new THREE.MeshBasicMaterial({ color: 0xffffff, depthTest: false }));
reticle.renderOrder = 5;
scene.add(reticle);
let grid = null, placement = null, walker = null, refSpace = null, pendingPmf = null, pmfArrived = 0, pathDirty = false;
const hud = {
  alert: new HudPanel(camera, { y: 0.3, height: 0.09, colour: "#ffd24a", hold: 5000, fade: 1500 }),
  notice: new HudPanel(camera, { y: 0.21, height: 0.07, colour: "#ff8a7a", hold: 4000, fade: 1500 }),
  why: new HudPanel(camera, { y: -0.27, height: 0.2, colour: "#ffffff", hold: 6000, fade: 2000 }),
  status: new HudPanel(camera, { y: -0.42, height: 0.05, colour: "#cfe8ff", hold: Infinity, fade: 1 }),
};
xr.hud = hud;
const head = new THREE.Vector3(), forward = new THREE.Vector3();

function say(text, final) { $("status").textContent = text; $("status").className = "badge " + (final ? "lost" : text === "live" ? "live" : "lost"); }
function notice(text, kind) {
  xr.notice = text || "";
  $("notice").textContent = xr.notice;
  if (text) hud.notice.show([text], performance.now());
  if (kind === "refused") xr.lastRefusal = text;
}
function error(text) { $("error").textContent = text; }

// ---- the mission's state, from the stream --------------------------------------------------------------------
function setPerson(m, fromSeq) {
  if (!m || !m.person || fromSeq < xr.personSeq) return;
  xr.personSeq = fromSeq;
  xr.person = { row: m.person.row, col: m.person.col };
  if (grid) { grid.setPerson(xr.person); pathDirty = true; }
}
function applyCondition() {
  const s = xr.stream.state, cond = s.condition;
  xr.condition = cond;
  xr.visible.heatmap = cond !== "arrow" && !!s.pmf;
  grid.showHeatmap(xr.visible.heatmap);
  pathDirty = true;
}
function renderFacts(m) {
  hud.status.show(["Turn " + m.turn + " \u00b7 found " + (m.found || []).length + " of " + m.expected_targets +
    " \u00b7 detonations " + m.detonations + (m.status === "ended" ? " \u00b7 ended" : "")], performance.now());
  $("mission-name").textContent = (m.name || m.mission_id) + " (" + m.pacing + ", " + xr.condition + ")";
  const facts = [["turn", m.turn], ["person", "(" + m.person.row + ", " + m.person.col + ")"], ["actions", m.actions],
    ["found", (m.found || []).length + " of " + m.expected_targets], ["detonations", m.detonations],
    ["false acts", m.false_acts], ["status", m.status + (m.ended_reason ? ": " + m.ended_reason : "")]];
  $("facts").innerHTML = facts.map(([k, v]) => "<dt>" + k + "</dt><dd>" + String(v).replace(/[&<>]/g, "") + "</dd>").join("");
}
const handlers = {
  snapshot(d) {
    const g = d.mission.grid;
    if (grid.setGrid(g)) {
      placement.setGridSize(g.cols * g.cell_size_m, g.rows * g.cell_size_m);
      walker = new WalkTracker(g.rows, g.cols, g.cell_size_m);
      if (xr.area) grid.setWalls(xr.area.inside, xr.area.blocked);
    }
    xr.personSeq = -1;
    setPerson(d.mission, d.mission.last_event_seq);
    for (const v of d.drones || []) grid.setDrone(v);
    if (d.pmf) { pendingPmf = d.pmf; pmfArrived = xr.frameCount; }
    applyCondition();
    if (d.guidance) showWhy(d.guidance);
    renderFacts(d.mission);
  },
  pmf(d) { pendingPmf = d; pmfArrived = xr.frameCount; if (!xr.visible.heatmap) applyCondition(); },
  guidance(d) { pathDirty = true; showWhy(d); },
  mission(m) { setPerson(m, m.last_event_seq); renderFacts(m); if (m.status === "ended") notice("The round has ended: " + (m.ended_reason || "")); },
  vehicle(d) { grid.setDrone(d); },
  alert(a) {
    const what = a.kind === "likely_target" ? "Likely target" : "Less confident";
    hud.alert.show([what + " at (" + a.cell[0] + ", " + a.cell[1] + "): p=" + Number(a.probability).toFixed(2),
      a.cause || ""], performance.now());
    xr.lastAlert = a;
  },
  status(text, final) { say(text, final); if (final) error("Stream stopped: " + text); },
};
function showWhy(g) {
  if (xr.condition === "heatmap") return;
  const lines = (g.explanation || []).slice(0, 3);
  if (g.changed) lines.unshift("The path changed:");
  hud.why.show(lines, performance.now());
  xr.lastWhy = lines;
}

// ---- actions: walking and select ------------------------------------------------------------------------------
function post(action) {
  if (!xr.mayWrite) { notice("Watching only: this page was opened with the viewer token"); return; }
  xr.poster.post(action);
}
function walkStep() {
  const local = placement.toGrid(head), exp = xr.poster.expected(xr.person);
  const moves = walker.update(local.x, local.z, exp);
  for (const m of moves) { xr.walkMoves.push(m); post(m); }
  const synced = walker.synced(xr.poster.expected(xr.person));
  if (synced !== xr.synced) {
    xr.synced = synced;
    if (!synced && xr.person && xr.mayWrite) notice("Walk to the ringed cell (" + xr.person.row + ", " + xr.person.col + ")");
  }
}
function rayCell(frame, source) { // table-top: the cell the controller (or gaze, or tap) points at
  const pose = frame.getPose(source.targetRaySpace, refSpace);
  if (!pose) return null;
  const o = new THREE.Vector3().copy(pose.transform.position);
  const d = new THREE.Vector3(0, 0, -1).applyQuaternion(new THREE.Quaternion().copy(pose.transform.orientation));
  const y = grid.root.position.y, t = (y - o.y) / d.y;
  if (!(t > 0)) return null;
  const local = placement.toGrid(o.addScaledVector(d, t));
  return cellAt(local.x, local.z, grid.dims.size, grid.dims.rows, grid.dims.cols);
}
function onSelect(ev) {
  if (placement.select(ev.frame, refSpace, forward)) { notice(placement.instruction() || "Placed"); return; }
  const p = xr.person;
  if (!p) return;
  if (!xr.mayWrite) { post("act"); return; } // says why nothing is posted
  if (placement.mode === "table") {
    const cell = rayCell(ev.frame, ev.inputSource);
    if (!cell) { notice("Point at a cell of the grid"); return; }
    const dr = cell[0] - p.row, dc = cell[1] - p.col;
    const move = dr === 0 && dc === 0 ? "act" : dr === -1 && !dc ? "N" : dr === 1 && !dc ? "S" : dc === 1 && !dr ? "E" : dc === -1 && !dr ? "W" : null;
    if (!move) { notice("Select the ringed cell (act) or a cell next to it (move)"); return; }
    post(move);
  } else if (walker && walker.synced(xr.poster.expected(p))) {
    post("act");
  } else {
    notice("Walk to the ringed cell (" + p.row + ", " + p.col + ") to act there");
  }
}

// ---- the frame loop --------------------------------------------------------------------------------------------
function onFrame(t, frame) {
  if (!frame) return;
  const t0 = performance.now();
  const pose = frame.getViewerPose(refSpace);
  if (pose) {
    head.copy(pose.transform.position);
    forward.set(0, 0, -1).applyQuaternion(new THREE.Quaternion().copy(pose.transform.orientation));
    forward.y = 0; forward.normalize();
    placement.update(frame, refSpace, head, forward);
    if (placement.placed && placement.mode === "ground" && walker) walkStep();
  }
  let changed = -1;
  if (pendingPmf && grid.dims) { changed = grid.updatePmf(pendingPmf.p); pendingPmf = null; }
  if (pathDirty && grid.dims) {
    pathDirty = false;
    const s = xr.stream.state, show = xr.condition !== "heatmap" && !!(s && s.guidance);
    const g = show ? s.guidance : {};
    xr.visible.arrows = grid.setPath(xr.person, g.path, g.act_cell, show);
    xr.visible.path = show;
    xr.visible.pin = grid.pin.visible;
  }
  grid.tick(t);
  for (const p of Object.values(hud)) p.tick(t0);
  renderer.render(scene, camera);
  const dt = performance.now() - t0;
  xr.frames[xr.frameCount++ % FRAMES] = dt;
  if (changed >= 0) xr.pmfFrames.push({ frame: xr.frameCount, arrived: pmfArrived, changed, ms: dt });
}

xr.cam = () => { const c = renderer.xr.getCamera().cameras[0]; return c ? [c.viewport.toArray(), renderer.xr.isPresenting] : null; };
xr.frameStats = (n) => {
  const k = Math.min(n || FRAMES, xr.frameCount, FRAMES), a = [];
  for (let i = 0; i < k; i++) a.push(xr.frames[(xr.frameCount - 1 - i) % FRAMES]);
  a.sort((x, y) => x - y);
  const q = (f) => a[Math.min(a.length - 1, Math.floor(f * a.length))];
  return { frames: a.length, median_ms: q(0.5), p99_ms: q(0.99), max_ms: a[a.length - 1] };
};
// The world position (floor frame, metres) of a point of a cell: where a controller is aimed in the tests.
xr.cellWorld = (row, col, fr = 0.5, fc = 0.5) => {
  const s = grid.dims.size;
  return grid.root.localToWorld(new THREE.Vector3((col + fc) * s, 0, (row + fr) * s)).toArray();
};
// Where a point of a cell (row + fr, col + fc) is on the page, in CSS pixels (for the tests' pixel checks).
xr.project = (row, col, fr = 0.5, fc = 0.5) => {
  const cam = renderer.xr.isPresenting ? renderer.xr.getCamera().cameras[0] : camera;
  const s = grid.dims.size, v = grid.root.localToWorld(new THREE.Vector3((col + fc) * s, 0, (row + fr) * s)).project(cam);
  const cv = renderer.domElement, rect = cv.getBoundingClientRect(), vp = cam.viewport;
  const w = cv.width, h = cv.height, px = vp ? vp.x + (v.x + 1) / 2 * vp.z : (v.x + 1) / 2 * w;
  const py = vp ? h - (vp.y + (v.y + 1) / 2 * vp.w) : (1 - v.y) / 2 * h;
  return [rect.left + px * rect.width / w, rect.top + py * rect.height / h];
};

// ---- the session -----------------------------------------------------------------------------------------------
async function sessionMode() {
  if (!navigator.xr) return null;
  for (const mode of ["immersive-ar", "immersive-vr"]) {
    try { if (await navigator.xr.isSessionSupported(mode)) return mode; } catch (e) { /* try the next */ }
  }
  return null;
}
async function enter() {
  const init = { optionalFeatures: ["hit-test", "anchors", "dom-overlay", "hand-tracking"], domOverlay: { root: $("overlay") } };
  let session;
  try {
    session = await navigator.xr.requestSession(xr.sessionMode, { requiredFeatures: ["local-floor"], ...init });
    renderer.xr.setReferenceSpaceType("local-floor");
  } catch (e) {
    session = await navigator.xr.requestSession(xr.sessionMode, init);
    renderer.xr.setReferenceSpaceType("local");
  }
  await renderer.xr.setSession(session);
  refSpace = renderer.xr.getReferenceSpace();
  xr.session = session;
  document.body.classList.add("in-xr");
  session.addEventListener("select", onSelect);
  session.addEventListener("squeeze", () => { placement.reset(); notice(placement.instruction()); });
  session.addEventListener("end", () => { // a new session has a new reference space: place the grid again
    xr.session = null; placement.reset(); document.body.classList.remove("in-xr"); $("enter").disabled = false;
    notice("Session ended");
  });
  await placement.startHitTest(session);
  xr.hitTest = !!placement.hitSource;
  $("enter").disabled = true;
  notice(placement.instruction());
}

async function start() {
  const cm = await fetch("/api/v1/colormap");
  grid = new GridScene(scene, await cm.json(), params.get("opacity") || 1);
  placement = new Placement(grid.root, reticle);
  xr.grid = grid; xr.placement = placement;
  $("mode").addEventListener("change", (ev) => { placement.setMode(ev.target.value); notice(placement.instruction()); });
  $("dial").addEventListener("input", (ev) => { xr.setDial(Number(ev.target.value)); });
  $("replace").addEventListener("click", () => { placement.reset(); notice(placement.instruction()); });
  xr.setDial = (deg) => { placement.dial = deg * Math.PI / 180; $("dial-deg").textContent = deg + "\u00b0"; if (placement.phase !== "origin") placement.apply(); };
  const who = await fetch("/api/v1/whoami", { headers: { "Authorization": "Bearer " + token } });
  if (!who.ok) { error("The token was refused (" + who.status + "): open this page with ?token=<operator or viewer token>"); say("refused", true); return; }
  xr.mayWrite = !!(await who.json()).may_write;
  if (!xr.missionId) {
    const r = await fetch("/api/v1/missions", { headers: { "Authorization": "Bearer " + token } });
    const list = (await r.json()).items || [];
    const running = list.filter((m) => m.status !== "ended"), pick = running.length ? running[running.length - 1] : list[list.length - 1];
    if (!pick) { error("No missions yet: create one with POST /api/v1/missions, then reload"); return; }
    xr.missionId = pick.mission_id;
  }
  $("viewer-link").href = "/?mission=" + encodeURIComponent(xr.missionId) + "&token=" + encodeURIComponent(token);
  xr.poster = new ActionPoster(xr.missionId, token, {
    done(action, body) { if (body.mission) setPerson(body.mission, body.mission.last_event_seq); },
    refused(action, status, detail, dropped) {
      notice("Refused " + action + " (" + status + "): " + detail + (dropped.length ? "; dropped " + dropped.join(" ") : ""), "refused");
    },
  });
  if (!xr.mayWrite) notice("Watching only: this page was opened with the viewer token");
  const area = await fetch("/api/v1/missions/" + encodeURIComponent(xr.missionId) + "/area",
    { headers: { "Authorization": "Bearer " + token } });
  xr.area = area.ok ? await area.json() : null; // the masks are fixed for a mission's life
  xr.stream = new MissionStream(xr.missionId, token, handlers);
  xr.stream.condition = params.get("condition");
  xr.stream.connect();
  setInterval(() => xr.stream.send({ type: "ping", t_s: Date.now() / 1000 }), 15000);
  xr.sessionMode = await sessionMode();
  if (!xr.sessionMode) {
    const why = !window.isSecureContext ? "WebXR needs a secure page (https:// or localhost); see docs/xr.md" :
      "this browser has no WebXR headset session";
    const fb = $("fallback");
    fb.hidden = false;
    fb.innerHTML = "No headset view here: " + why + ". <a href='" + $("viewer-link").getAttribute("href") + "'>Open the 2D viewer</a>.";
    return;
  }
  document.body.appendChild(renderer.domElement);
  renderer.setAnimationLoop(onFrame);
  const btn = $("enter");
  btn.textContent = xr.sessionMode === "immersive-ar" ? "Enter AR" : "Enter VR (see-through)";
  btn.disabled = false;
  btn.addEventListener("click", () => enter().catch((e) => error("Could not start the headset session: " + e.message)));
}
start().catch((e) => error("The headset page failed to start: " + e.message));
