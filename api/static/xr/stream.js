// The mission stream as docs/websocket.md describes it: a snapshot, then updates applied to it; a dropped stream
// reconnects with ?since=<last seq>; a refused token or an unknown mission is said once and not retried.
"use strict";

const REFUSED = { 4401: "the token was refused", 4403: "this token may not view that condition",
  4404: "no such mission", 4400: "bad stream request" };

export class MissionStream {
  // handlers: {snapshot(data, reason), pmf(data), guidance(data), mission(data), vehicle(data), alert(data),
  //            status(text, final)}
  constructor(missionId, token, handlers) {
    Object.assign(this, { missionId, token, handlers, seq: 0, state: null, ws: null, retryMs: 500,
      refused: null, connects: 0, messages: 0 });
  }

  url() {
    const proto = location.protocol === "https:" ? "wss:" : "ws:";
    let url = proto + "//" + location.host + "/api/v1/missions/" + encodeURIComponent(this.missionId) +
      "/stream?token=" + encodeURIComponent(this.token);
    if (this.state && this.seq) url += "&since=" + this.seq;
    if (this.condition) url += "&condition=" + encodeURIComponent(this.condition); // an operator's monitor
    return url;
  }

  connect() {
    const url = this.url();
    this.lastUrl = url;
    this.connects++;
    const ws = new WebSocket(url);
    this.ws = ws;
    ws.onopen = () => { this.retryMs = 500; this.handlers.status("live", false); };
    ws.onmessage = (ev) => this.apply(JSON.parse(ev.data));
    ws.onclose = (ev) => {
      if (this.ws !== ws) return;
      if (REFUSED[ev.code]) {
        this.refused = { code: ev.code, reason: ev.reason };
        this.handlers.status(REFUSED[ev.code] + " (" + ev.code + (ev.reason ? ": " + ev.reason : "") + ")", true);
        return;
      }
      this.handlers.status("reconnecting", false);
      setTimeout(() => this.connect(), this.retryMs);
      this.retryMs = Math.min(8000, this.retryMs * 2);
    };
  }

  send(obj) { if (this.ws && this.ws.readyState === 1) this.ws.send(JSON.stringify(obj)); }

  apply(msg) {
    this.messages++;
    const h = this.handlers;
    if (msg.type === "ping") { this.send({ type: "pong" }); return; }
    if (msg.type === "pong") return;
    if (msg.type === "error") { h.status("stream error: " + (msg.data && msg.data.detail), false); return; }
    if (typeof msg.seq === "number") this.seq = Math.max(this.seq, msg.seq);
    const s = this.state, d = msg.data;
    if (msg.type === "snapshot") { this.state = d; h.snapshot(d, d.reason); return; }
    if (!s) return;
    if (msg.type === "pmf") { s.pmf = d; h.pmf(d); }
    else if (msg.type === "guidance") { s.guidance = d; h.guidance(d); }
    else if (msg.type === "mission") { Object.assign(s.mission, d); h.mission(s.mission); }
    else if (msg.type === "vehicle") {
      const i = s.drones.findIndex((x) => x.system_id === d.system_id);
      if (i >= 0) Object.assign(s.drones[i], d); else s.drones.push(d);
      h.vehicle(d);
    } else if (msg.type === "alert") { s.alerts = [d].concat(s.alerts || []).slice(0, 20); h.alert(d); }
  }
}

// The log colour scale of GET /api/v1/colormap (the PNG's): p -> [r, g, b], 0..255; p = 0 is the darkest stop.
export function colourOf(cm, p) {
  const lo = Math.log10(cm.p_min), x = Math.min(cm.p_max, Math.max(cm.p_min, p || 0));
  const t = (Math.log10(x) - lo) / (Math.log10(cm.p_max) - lo), s = cm.stops;
  for (let i = 1; i < s.length; i++) {
    if (t <= s[i].at || i === s.length - 1) {
      const a = s[i - 1], b = s[i], f = Math.min(1, Math.max(0, (t - a.at) / (b.at - a.at)));
      return [0, 1, 2].map((k) => Math.round(a.rgb[k] + f * (b.rgb[k] - a.rgb[k])));
    }
  }
  return s[0].rgb.slice();
}
