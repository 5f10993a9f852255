// The person's actions from the headset: posted one at a time, in order, with the page's token. The person is
// not moved locally: the page draws the cell the service answers with (the response, then the stream).
// A refused action (422, 409, 403, ...) is reported and the moves queued behind it are dropped: they were meant
// from a cell the person is not in.
"use strict";
import { DELTA } from "./walk.js";

export class ActionPoster {
  constructor(missionId, token, handlers) {
    Object.assign(this, { missionId, token, handlers, queue: [], inflight: null, posted: [], refused: [] });
  }

  get pending() { return (this.inflight ? [this.inflight] : []).concat(this.queue); }

  // The cell the person will be in once the pending moves are done, from the service's cell.
  expected(person) {
    if (!person) return null;
    let r = person.row, c = person.col;
    for (const a of this.pending) if (DELTA[a]) { r += DELTA[a][0]; c += DELTA[a][1]; }
    return [r, c];
  }

  post(action) { this.queue.push(action); if (!this.inflight) this.pump(); }

  async pump() {
    while (this.queue.length) {
      const action = this.queue.shift();
      this.inflight = action;
      this.posted.push(action);
      let status = 0, body = {};
      try {
        const r = await fetch("/api/v1/missions/" + encodeURIComponent(this.missionId) + "/actions", {
          method: "POST", body: JSON.stringify({ action }),
          headers: { "Content-Type": "application/json", "Authorization": "Bearer " + this.token },
        });
        status = r.status;
        body = await r.json().catch(() => ({}));
      } catch (e) { body = { detail: String(e) }; }
      this.inflight = null;
      if (status >= 200 && status < 300) { this.handlers.done(action, body); continue; }
      const detail = typeof body.detail === "string" ? body.detail :
        Array.isArray(body.detail) && body.detail.length ? body.detail[0].msg : "no answer";
      const dropped = this.queue.splice(0);
      this.refused.push({ action, status, detail });
      this.handlers.refused(action, status || "network", detail, dropped);
    }
  }
}
