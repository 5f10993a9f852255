// MARS viewer: the stand-in for the headset. Plain JS, no build step.
// URL: /?mission=ID&token=TOKEN  (the token is kept in localStorage for the next visit).
// It draws the stream's state: the log-scaled heatmap (heatmap/combined), arrows and the act-here pin
// (arrow/combined), drones and the person, alerts and "why the path changed"; keys and buttons post actions.
"use strict";
(function () {
  const params = new URLSearchParams(location.search);
  const token = params.get("token") || localStorage.getItem("mars-token") || "";
  if (params.get("token")) localStorage.setItem("mars-token", token);
  const api = "/api/v1";
  const $ = (id) => document.getElementById(id);
  const canvas = $("grid"), ctx = canvas.getContext("2d");
  const view = {
    missionId: params.get("mission"), seq: 0, snapshot: null, colormap: null, ws: null, retryMs: 500,
    messages: 0, renders: 0,
  };
  window.marsViewer = view; // for tests and for the curious
  view.render = () => render(); // mars bench xr times one full redraw, the 2D frame the headset is compared with

  function headers() { return token ? { "Authorization": "Bearer " + token } : {}; }
  function showError(text) { $("error").textContent = text || ""; }
  function badge(text, kind) { const el = $("status"); el.textContent = text; el.className = "badge " + kind; }

  // ---- colour scale: the same stops and log range as the PNG (GET /api/v1/colormap) -------------------------
  function colourOf(p) {
    const cm = view.colormap; if (!cm) return "#333";
    const lo = Math.log10(cm.p_min), x = Math.min(1, Math.max(cm.p_min, p || 0));
    const t = (Math.log10(x) - lo) / (Math.log10(cm.p_max) - lo);
    const s = cm.stops;
    for (let i = 1; i < s.length; i++) {
      if (t <= s[i].at || i === s.length - 1) {
        const a = s[i - 1], b = s[i], f = Math.min(1, Math.max(0, (t - a.at) / (b.at - a.at)));
        const c = [0, 1, 2].map((k) => Math.round(a.rgb[k] + f * (b.rgb[k] - a.rgb[k])));
        return "rgb(" + c.join(",") + ")";
      }
    }
    return "#333";
  }
  function buildLegend() {
    const cm = view.colormap;
    const stops = cm.stops.slice().reverse().map((s) => "rgb(" + s.rgb.join(",") + ") " + ((1 - s.at) * 100) + "%");
    $("legend-bar").style.background = "linear-gradient(to bottom, " + stops.join(", ") + ")";
    const ticks = $("legend-ticks"); ticks.innerHTML = "";
    const lo = Math.log10(cm.p_min);
    for (const p of cm.ticks) {
      const t = (Math.log10(p) - lo) / (Math.log10(cm.p_max) - lo);
      const span = document.createElement("span");
      span.style.top = ((1 - t) * 100) + "%"; span.textContent = p >= 1 ? "1" : String(p);
      ticks.appendChild(span);
    }
  }

  // ---- state updates from the stream ------------------------------------------------------------------------
  function apply(msg) {
    view.messages++;
    if (msg.type === "ping") { send({ type: "pong", t_s: msg.data && msg.data.t_s }); return; }
    if (msg.type === "pong" || msg.type === "error") { if (msg.type === "error") showError(msg.data.detail); return; }
    if (typeof msg.seq === "number") view.seq = Math.max(view.seq, msg.seq);
    const snap = view.snapshot;
    if (msg.type === "snapshot") { view.snapshot = msg.data; }
    else if (!snap) { return; }
    else if (msg.type === "pmf") { snap.pmf = msg.data; }
    else if (msg.type === "guidance") { snap.guidance = msg.data; }
    else if (msg.type === "mission") { Object.assign(snap.mission, msg.data); }
    else if (msg.type === "vehicle") {
      const i = snap.drones.findIndex((d) => d.system_id === msg.data.system_id);
      if (i >= 0) snap.drones[i] = Object.assign(snap.drones[i], msg.data); else snap.drones.push(msg.data);
    } else if (msg.type === "alert") {
      snap.alerts = [msg.data].concat(snap.alerts || []).slice(0, 20);
      toast(msg.data); // paper takeaway T3: say so when a likely target appears or a confident cell drops
    }
    render();
  }

  // ---- drawing ----------------------------------------------------------------------------------------------
  function render() {
    const snap = view.snapshot; if (!snap) return;
    view.renders++;
    const m = snap.mission, rows = m.grid.rows, cols = m.grid.cols;
    const cell = Math.floor(Math.min(720 / cols, 480 / rows));
    if (canvas.width !== cols * cell || canvas.height !== rows * cell) {
      canvas.width = cols * cell; canvas.height = rows * cell;
    }
    const cx = (c) => (c + 0.5) * cell, cy = (r) => (r + 0.5) * cell;
    const cond = snap.condition;
    const showHeat = cond !== "arrow" && snap.pmf, showPath = cond !== "heatmap" && snap.guidance;
    // on a base map (map.js) the canvas is laid on the map: what is not drawn shows the map through
    if (view.mapMode) ctx.clearRect(0, 0, canvas.width, canvas.height);
    else { ctx.fillStyle = "#222"; ctx.fillRect(0, 0, canvas.width, canvas.height); }
    const inside = view.area && view.area.inside, blocked = view.area && view.area.blocked;
    let walls = 0;
    for (let r = 0; r < rows; r++) for (let c = 0; c < cols; c++) {
      const out = inside && !inside[r][c], nogo = blocked && blocked[r][c];
      if (out || nogo) { walls++; hatch(r, c, nogo ? "255,59,59" : "160,160,170", nogo); continue; }
      ctx.fillStyle = showHeat ? colourOf(snap.pmf.p[r][c]) : "#2a2633";
      ctx.fillRect(c * cell + 1, r * cell + 1, cell - 2, cell - 2);
    }
    canvas.dataset.walls = String(walls);
    // outside the area (grey) and no-go (red) cells: hatched, never coloured by the heatmap
    function hatch(r, c, rgb, strong) {
      const x = c * cell, y = r * cell;
      ctx.save(); ctx.beginPath(); ctx.rect(x, y, cell, cell); ctx.clip();
      ctx.fillStyle = "rgba(" + rgb + "," + (strong ? 0.25 : (view.mapMode ? 0.0 : 0.08)) + ")";
      ctx.fillRect(x, y, cell, cell);
      ctx.strokeStyle = "rgba(" + rgb + "," + (strong ? 0.95 : 0.7) + ")";
      ctx.lineWidth = Math.max(1.5, cell * 0.05);
      const step = Math.max(5, cell / 5);
      ctx.beginPath();
      for (let k = -cell; k < cell; k += step) { ctx.moveTo(x + k, y + cell); ctx.lineTo(x + k + cell, y); }
      ctx.stroke(); ctx.restore();
    }
    $("legend").classList.toggle("hidden", !showHeat);
    canvas.dataset.heatmap = showHeat ? "1" : "0";
    canvas.dataset.path = showPath ? "1" : "0";
    // resolved cells: found targets and detonations
    for (const f of (m.found || [])) mark(f, "\u2713", "#7CFC00");
    for (const f of (m.detonations_at || [])) mark(f, "\u2739", "#ff5a36");
    function mark(rc, glyph, colour) {
      ctx.fillStyle = colour; ctx.font = Math.round(cell * 0.4) + "px sans-serif";
      ctx.textAlign = "center"; ctx.textBaseline = "middle"; ctx.fillText(glyph, cx(rc[1]), cy(rc[0]));
    }
    // drones and their legs
    for (const d of snap.drones || []) {
      if (d.leg && d.leg.length) {
        ctx.strokeStyle = "rgba(120,200,255,0.7)"; ctx.setLineDash([4, 4]); ctx.lineWidth = 2; ctx.beginPath();
        ctx.moveTo(cx(d.col), cy(d.row));
        for (const [r, c] of d.leg) ctx.lineTo(cx(c), cy(r));
        ctx.stroke(); ctx.setLineDash([]);
      }
      ctx.fillStyle = d.link_state === "lost" ? "#a33" : "#5ab4ff";
      ctx.beginPath(); ctx.arc(cx(d.col), cy(d.row), cell * 0.22, 0, 2 * Math.PI); ctx.fill();
      ctx.fillStyle = "#000"; ctx.font = "bold " + Math.round(cell * 0.22) + "px sans-serif";
      ctx.textAlign = "center"; ctx.textBaseline = "middle"; ctx.fillText("D" + d.system_id, cx(d.col), cy(d.row));
    }
    // prescriptive guidance: arrows along the path, the pin where to act
    if (showPath) {
      const g = snap.guidance, p = m.person;
      let prev = [p.row, p.col];
      ctx.strokeStyle = "#fff"; ctx.fillStyle = "#fff"; ctx.lineWidth = Math.max(2, cell * 0.06);
      for (const step of g.path || []) { // the planner's path starts at the person's cell
        if (step.row === prev[0] && step.col === prev[1]) continue;
        arrow(prev, [step.row, step.col]); prev = [step.row, step.col];
      }
      if (g.act_cell) pin(g.act_cell.row, g.act_cell.col);
    }
    function arrow(a, b) {
      const x0 = cx(a[1]), y0 = cy(a[0]), x1 = cx(b[1]), y1 = cy(b[0]);
      const ang = Math.atan2(y1 - y0, x1 - x0), h = cell * 0.18;
      const xe = x1 - Math.cos(ang) * cell * 0.15, ye = y1 - Math.sin(ang) * cell * 0.15;
      ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(xe, ye); ctx.stroke();
      ctx.beginPath(); ctx.moveTo(xe, ye);
      ctx.lineTo(xe - h * Math.cos(ang - 0.5), ye - h * Math.sin(ang - 0.5));
      ctx.lineTo(xe - h * Math.cos(ang + 0.5), ye - h * Math.sin(ang + 0.5)); ctx.closePath(); ctx.fill();
    }
    function pin(r, c) {
      const x = cx(c), y = cy(r) - cell * 0.1, rad = cell * 0.16;
      ctx.fillStyle = "#ff3b6b"; ctx.beginPath(); ctx.arc(x, y - rad, rad, Math.PI, 0);
      ctx.lineTo(x, y + rad * 1.4); ctx.closePath(); ctx.fill();
      ctx.fillStyle = "#fff"; ctx.beginPath(); ctx.arc(x, y - rad, rad * 0.4, 0, 2 * Math.PI); ctx.fill();
    }
    // the person
    const p = m.person;
    ctx.strokeStyle = "#fff"; ctx.lineWidth = 3; ctx.strokeRect(p.col * cell + 3, p.row * cell + 3, cell - 6, cell - 6);
    ctx.fillStyle = "#fff"; ctx.beginPath(); ctx.arc(cx(p.col), cy(p.row), cell * 0.12, 0, 2 * Math.PI); ctx.fill();
    canvas.dataset.person = p.row + "," + p.col;
    renderPanel();
    if (view.onRender) view.onRender();
  }

  function renderPanel() {
    const snap = view.snapshot, m = snap.mission;
    $("mission-name").textContent = (m.name || m.mission_id) + " (" + m.pacing + ")";
    const status = $("status");
    status.textContent = m.status; status.className = "badge " + (m.status === "ended" ? "ended" : "live");
    $("condition").value = snap.condition;
    $("seq").textContent = "seq " + view.seq;
    document.body.dataset.seq = String(view.seq);
    const facts = [
      ["turn", m.turn], ["person", "(" + m.person.row + ", " + m.person.col + ")"],
      ["actions", m.actions], ["found", (m.found || []).length + " of " + m.expected_targets],
      ["detonations", (m.detonations_at || []).length], ["false acts", m.false_acts],
    ];
    // the study knows how many targets there are: say how many are left; in the field only the PMF's sum is known
    if (m.targets_left !== null && m.targets_left !== undefined) facts.push(["targets left", m.targets_left]);
    else if (snap.pmf) facts.push(["expected left (PMF sum)", Number(snap.pmf.expected_targets).toFixed(2)]);
    if (m.status === "ended") facts.push(["ended", m.ended_reason || ""]);
    // another server writes this mission (a shared store): watch here, act there, or take it over here
    const other = m.written_by || null;
    const notice = $("written-by");
    notice.hidden = !other;
    notice.textContent = other ? "Read-only on this server: server " + other + " writes this mission. Send moves " +
      "to that server, or take the mission over here (POST " + api + "/missions/" + m.mission_id + "/takeover)." : "";
    document.body.dataset.writtenBy = other || "";
    for (const el of document.querySelectorAll("#controls button, #condition")) el.disabled = !view.mayWrite || !!other;
    $("facts").innerHTML = facts.map(([k, v]) => "<dt>" + k + "</dt><dd>" + esc(v) + "</dd>").join("");
    const g = snap.guidance;
    $("changed").hidden = !(g && g.changed && g.turn > 0); // paper takeaway T4: a change is announced and explained
    const lines = g ? (g.explanation || []) : [];
    $("explanation").innerHTML = lines.map((l) => "<li>" + esc(l) + "</li>").join("") ||
      "<li class=muted>" + (snap.condition === "heatmap" ? "no path in the heatmap condition" : "no change") + "</li>";
    $("alerts").innerHTML = (snap.alerts || []).map((a) =>
      "<li class='" + esc(a.kind) + "'>" + esc(a.kind.replace(/[-_]/g, " ")) + " at (" + a.cell[0] + ", " + a.cell[1] +
      "), p=" + Number(a.probability).toFixed(2) + (a.cause ? ": " + esc(a.cause) : "") + "</li>").join("") ||
      "<li class=muted>none</li>";
  }
  let toastTimer = null;
  function toast(a) {
    const el = $("toast");
    el.textContent = (a.kind === "likely_target" ? "Likely target" : "Less confident") + " at (" + a.cell[0] +
      ", " + a.cell[1] + "): p=" + Number(a.probability).toFixed(2);
    el.hidden = false; clearTimeout(toastTimer); toastTimer = setTimeout(() => { el.hidden = true; }, 4000);
  }
  function esc(v) { return String(v).replace(/[&<>"']/g, (ch) => "&#" + ch.charCodeAt(0) + ";"); }

  // ---- stream -----------------------------------------------------------------------------------------------
  function send(obj) { if (view.ws && view.ws.readyState === 1) view.ws.send(JSON.stringify(obj)); }
  function connect() {
    const proto = location.protocol === "https:" ? "wss:" : "ws:";
    let url = proto + "//" + location.host + api + "/missions/" + encodeURIComponent(view.missionId) +
      "/stream?token=" + encodeURIComponent(token);
    if (view.snapshot && view.seq) url += "&since=" + view.seq;
    const ws = new WebSocket(url); view.ws = ws;
    ws.onopen = () => { view.retryMs = 500; showError(""); };
    ws.onmessage = (ev) => apply(JSON.parse(ev.data));
    ws.onclose = (ev) => {
      if (ev.code === 4401 || ev.code === 4403 || ev.code === 4404) { // refused for good: do not promise a retry
        badge(ev.code === 4404 ? "no such mission" : "refused", "lost"); showError(ev.reason || "stream refused");
        return;
      }
      badge("reconnecting", "lost");
      setTimeout(connect, view.retryMs); view.retryMs = Math.min(8000, view.retryMs * 2);
    };
  }

  // ---- actions ----------------------------------------------------------------------------------------------
  async function post(path, body) {
    const r = await fetch(api + "/missions/" + encodeURIComponent(view.missionId) + path, {
      method: "POST", headers: Object.assign({ "Content-Type": "application/json" }, headers()),
      body: JSON.stringify(body),
    });
    if (!r.ok) { const j = await r.json().catch(() => ({})); showError(r.status + ": " + (j.detail || r.statusText)); }
    else showError("");
    return r;
  }
  function act(action) {
    const m = view.snapshot && view.snapshot.mission;
    if (view.missionId && view.mayWrite && !(m && m.written_by)) post("/actions", { action: action });
  }
  const KEYS = { ArrowUp: "N", ArrowDown: "S", ArrowLeft: "W", ArrowRight: "E", w: "N", s: "S", a: "W", d: "E",
    W: "N", S: "S", A: "W", D: "E", " ": "act", Enter: "act" };
  document.addEventListener("keydown", (ev) => {
    if (ev.target && ev.target.tagName === "SELECT") return;
    const action = KEYS[ev.key]; if (!action) return;
    ev.preventDefault(); act(action);
  });
  for (const b of document.querySelectorAll("#controls button")) b.addEventListener("click", () => act(b.dataset.action));
  $("condition").addEventListener("change", (ev) => post("/commands", { command: "set_condition", value: ev.target.value }));

  // ---- start ------------------------------------------------------------------------------------------------
  async function start() {
    view.colormap = await (await fetch(api + "/colormap")).json();
    buildLegend();
    const who = await fetch(api + "/whoami", { headers: headers() });
    if (who.status === 401) badge("refused", "lost");
    view.mayWrite = who.ok && (await who.json()).may_write;
    if (!view.mayWrite) { // a viewer token watches: no moves, no condition switch
      for (const el of document.querySelectorAll("#controls button, #condition")) el.disabled = true;
      document.body.classList.add("read-only");
    }
    if (!view.missionId) {
      const r = await fetch(api + "/missions", { headers: headers() });
      if (!r.ok) {
        const j = await r.json().catch(() => ({}));
        badge(r.status === 401 || r.status === 403 ? "refused" : "error", "lost");
        showError(r.status + ": " + (j.detail || "")); return;
      }
      const list = (await r.json()).items;
      const running = list.filter((m) => m.status !== "ended");
      const pick = running.length ? running[running.length - 1] : list[list.length - 1];
      if (!pick) { badge("no mission", ""); showError("no missions yet: create one with POST /api/v1/missions"); return; }
      view.missionId = pick.mission_id;
    }
    const area = await fetch(api + "/missions/" + encodeURIComponent(view.missionId) + "/area", { headers: headers() });
    if (area.ok) view.area = await area.json();
    connect();
    setInterval(() => send({ type: "ping", t_s: Date.now() / 1000 }), 15000);
  }
  start();
})();
